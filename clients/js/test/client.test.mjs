// Tests of the JavaScript client (clients/js/meshd.mjs) against real daemons, with Node's
// test runner: `npm test` in clients/js (or `node --test test/`). The daemon binary is
// $MESHD (relative to the repository root, as `make test` passes it) or build/meshd.
// Each group starts `meshd serve` on a free 127.0.0.1 port; tiny local HTTP servers
// misbehave on purpose (short bodies, Retry-After, non-problem errors). Tests that need
// ../shared/meshes skip when it is absent.
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { existsSync, readFileSync, mkdtempSync, writeFileSync, rmSync } from 'node:fs';
import { createServer } from 'node:http';
import { createServer as createNetServer } from 'node:net';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

import { Client, MeshdError, meshFromDraco, retryAfterSeconds } from '../meshd.mjs';

const HERE = dirname(fileURLToPath(import.meta.url));
const ROOT = resolve(HERE, '..', '..', '..');
const MESHD = resolve(ROOT, process.env.MESHD || 'build/meshd');
const SHARED = process.env.MESHD_SHARED_MESHES || resolve(ROOT, '..', 'shared', 'meshes');
const TMP = mkdtempSync(join(tmpdir(), 'meshd-jsclient-'));
const HEX32 = /^[0-9a-f]{32}$/;
const PROBLEMS = Object.fromEntries(JSON.parse(readFileSync(join(ROOT, 'proto', 'problems.json'), 'utf8'))
  .problems.map((p) => [p.slug, p.title]));

// the closed octahedron of tests/data (6 vertices, 8 faces)
const OCTAHEDRON = readFileSync(join(ROOT, 'tests', 'data', 'octahedron.obj'), 'utf8');

// smooth, taubin, 10000 λ/μ pairs on a 4608-vertex torus: ~10 s of work with progress
// all along, so it is running (and cancelable) for as long as a test needs
const SLOW = ['smooth', { method: 'taubin', iterations: 10000 }];

function torus(n = 48, m = 24, R = 1, r = 0.4) {
  const lines = [`# torus ${n} x ${m}`];
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < m; j++) {
      const u = (2 * Math.PI * i) / n;
      const v = (2 * Math.PI * j) / m;
      lines.push(`v ${((R + r * Math.cos(v)) * Math.cos(u)).toFixed(6)} ${((R + r * Math.cos(v)) * Math.sin(u)).toFixed(6)} ${(r * Math.sin(v)).toFixed(6)}`);
    }
  }
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < m; j++) {
      const a = i * m + j + 1; const b = ((i + 1) % n) * m + j + 1;
      const c = ((i + 1) % n) * m + ((j + 1) % m) + 1; const d = i * m + ((j + 1) % m) + 1;
      lines.push(`f ${a} ${b} ${c}`, `f ${a} ${c} ${d}`);
    }
  }
  return lines.join('\n') + '\n';
}
const BIG_TORUS = torus(96, 48);

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function freePort() {
  return new Promise((res, rej) => {
    const s = createNetServer();
    s.once('error', rej);
    s.listen(0, '127.0.0.1', () => { const { port } = s.address(); s.close(() => res(port)); });
  });
}

/** `meshd serve` on a free loopback port. */
class Daemon {
  constructor(name, args = [], token = null) { Object.assign(this, { name, args, token, proc: null, stderr: '' }); }

  async start() {
    if (!existsSync(MESHD)) throw new Error(`${MESHD} does not exist: build it (make) or set MESHD`);
    this.port = await freePort();
    this.url = `http://127.0.0.1:${this.port}`;
    const args = ['serve', '--listen', `127.0.0.1:${this.port}`, ...this.args];
    if (this.token) {
      const path = join(TMP, `${this.name}.token`);
      writeFileSync(path, this.token + '\n');
      args.push('--token-file', path);
    }
    this.proc = spawn(MESHD, args, { cwd: ROOT, stdio: ['ignore', 'ignore', 'pipe'] });
    this.proc.stderr.on('data', (d) => { this.stderr = (this.stderr + d).slice(-20000); });
    this.exit = new Promise((r) => this.proc.once('exit', (code, sig) => r({ code, sig })));
    const probe = new Client(this.url, { retries: 0, timeout: 2 });
    const deadline = Date.now() + 20000;
    for (;;) {
      if (this.proc.exitCode !== null) throw new Error(`daemon ${this.name} exited ${this.proc.exitCode}: ${this.stderr.slice(-800)}`);
      try { if (await probe.ready()) return this; } catch { /* not yet listening */ }
      if (Date.now() > deadline) throw new Error(`daemon ${this.name}: /v1/ready not 200 within 20 s`);
      await sleep(50);
    }
  }

  client(opts = {}) { return new Client(this.url, { token: this.token, ...opts }); }

  async stop() {
    if (!this.proc) return;
    this.proc.kill('SIGTERM');
    const timer = setTimeout(() => this.proc.kill('SIGKILL'), 40000);
    const { code, sig } = await this.exit;
    clearTimeout(timer);
    this.proc = null;
    assert.equal(code, 0, `daemon ${this.name} exited ${code} ${sig ?? ''} after SIGTERM: ${this.stderr.slice(-800)}`);
    assert.doesNotMatch(this.stderr, /AddressSanitizer|LeakSanitizer|runtime error:/, `daemon ${this.name}: sanitizer report`);
  }
}

/** fn() must reject with a MeshdError; returns it. */
async function rejects(fn, where) {
  let got;
  try {
    got = await fn();
  } catch (e) {
    assert.ok(e instanceof MeshdError, `${where}: threw ${e?.name}: ${e?.message}, not a MeshdError`);
    assert.ok(e instanceof Error, `${where}: MeshdError is an Error`);
    return e;
  }
  assert.fail(`${where}: resolved to ${String(got).slice(0, 200)} instead of throwing MeshdError`);
}

/** e carries the daemon's problem `slug` with its documented members, and says them. */
function expectProblem(e, status, slug, where, param) {
  assert.equal(e.status, status, `${where}: status (${JSON.stringify(e.problem)})`);
  assert.equal(e.type, `urn:meshd:problem:${slug}`, `${where}: type`);
  assert.equal(e.slug, slug, `${where}: slug`);
  assert.equal(e.title, PROBLEMS[slug], `${where}: title`);
  assert.ok(typeof e.detail === 'string' && e.detail, `${where}: no detail in ${JSON.stringify(e.problem)}`);
  assert.ok(e.message.includes(e.title) && e.message.includes(e.detail), `${where}: message ${e.message} does not say the title and detail`);
  if (param !== undefined) assert.equal(e.param, param, `${where}: param`);
}

async function waitRunning(c, job) {
  const deadline = Date.now() + 20000;
  for (;;) {
    const j = await c.job(job);
    if (j.status !== 'queued') return j;
    assert.ok(Date.now() < deadline, `job ${j.id} still queued after 20 s`);
    await sleep(20);
  }
}

const cancelQuietly = (c, job) => c.cancel(job).catch(() => {});

function shared(name, t) {
  const path = join(SHARED, name);
  if (!existsSync(path)) { t.skip(`${path} not found (../shared/meshes is absent)`); return null; }
  return path;
}

/** A local HTTP server; handler(req, res, body) answers. */
async function fakeServer(handler) {
  const seen = [];
  const srv = createServer((req, res) => {
    const chunks = [];
    req.on('data', (c) => chunks.push(c));
    req.on('end', () => { seen.push({ method: req.method, url: req.url, at: Date.now() }); handler(req, res, Buffer.concat(chunks)); });
  });
  await new Promise((r) => srv.listen(0, '127.0.0.1', r));
  return { url: `http://127.0.0.1:${srv.address().port}`, seen, close: () => new Promise((r) => { srv.closeAllConnections(); srv.close(r); }) };
}

/** Claim `length` bytes, send `cut` of body, then drop the connection. */
function lie(res, status, body, ctype, length, cut, headers = {}) {
  res.writeHead(status, { 'Content-Type': ctype, 'Content-Length': String(length), ...headers });
  res.write(body.subarray(0, cut), () => res.socket.destroy());
}

const fakeJob = (status, extra = {}) => JSON.stringify({
  id: 'ab'.repeat(16), status, operation: 'curvature', mesh: 'cd'.repeat(16), params: {},
  progress: 0.5, stage: 'curvature', error: null, result: null, ...extra,
});

const queueFull = (status) => JSON.stringify({ type: 'urn:meshd:problem:queue-full', status, title: 'Job queue is full', detail: 'full' });

// ---- the module itself ----

test('meshd.mjs imports nothing at top level (loads in a browser as-is)', () => {
  const src = readFileSync(join(HERE, '..', 'meshd.mjs'), 'utf8');
  assert.doesNotMatch(src, /^\s*import\s[^(]/m, 'a static import');
  assert.doesNotMatch(src, /\brequire\s*\(/, 'require()');
  assert.doesNotMatch(src, /['"]node:/, 'a node: module');
});

test('Retry-After: seconds and HTTP dates', () => {
  assert.equal(retryAfterSeconds('3'), 3);
  assert.equal(retryAfterSeconds(null), null);
  assert.equal(retryAfterSeconds('soon'), null);
  const d = retryAfterSeconds(new Date(Date.now() + 5000).toUTCString());
  assert.ok(d > 3 && d <= 5, `an HTTP date 5 s ahead: ${d}`);
});

test('Draco: decodes a stored .drc with draco3d', async (t) => {
  const path = shared('spot.drc', t);
  if (!path) return;
  const draco3d = (await import('draco3d')).default;
  const M = await draco3d.createDecoderModule({});
  const m = meshFromDraco(M, new Uint8Array(readFileSync(path)));
  assert.equal(m.faceCount, 5856);
  assert.ok(m.vertices instanceof Float32Array && m.vertices.length === 3 * m.vertexCount);
  assert.ok(m.faces instanceof Uint32Array && m.faces.length === 3 * 5856);
  assert.ok(m.faces.every((i) => i < m.vertexCount), 'face indices in range');
  const e = await rejects(async () => meshFromDraco(M, new Uint8Array(100)), 'garbage');
  assert.equal(e.slug, 'bad-draco');
});

test('Draco: attributes are found by their metadata name (encoded here with draco3d)', async () => {
  const draco3d = (await import('draco3d')).default;
  const E = await draco3d.createEncoderModule({});
  const M = await draco3d.createDecoderModule({});
  // the octahedron as meshd writes it: position, fields by name, vertex_id last
  const pos = new Float32Array([1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1]);
  const faces = new Uint32Array([0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5]);
  const h = new Float32Array([1.5, 2.5, 3.5, 4.5, 5.5, 6.5]);
  const boundary = new Int32Array([0, 1, 0, 1, 0, 1]);
  const ids = new Int32Array([0, 1, 2, 3, 4, 5]);
  const mesh = new E.Mesh();
  const b = new E.MeshBuilder();
  const mb = new E.MetadataBuilder();
  b.AddFacesToMesh(mesh, 8, faces);
  const named = (id, name) => { const md = new E.Metadata(); mb.AddStringEntry(md, 'name', name); b.SetMetadataForAttribute(mesh, id, md); };
  named(b.AddFloatAttribute(mesh, E.POSITION, 6, 3, pos), 'position');
  named(b.AddFloatAttribute(mesh, E.GENERIC, 6, 1, h), 'mean_curvature');
  named(b.AddInt32Attribute(mesh, E.GENERIC, 6, 1, boundary), 'is_boundary');
  named(b.AddInt32Attribute(mesh, E.GENERIC, 6, 1, ids), 'vertex_id');
  const enc = new E.Encoder();
  const out = new E.DracoInt8Array();
  const n = enc.EncodeMeshToDracoBuffer(mesh, out);
  assert.ok(n > 0, 'draco3d encoded the test mesh');
  const bytes = new Uint8Array(n);
  for (let i = 0; i < n; i++) bytes[i] = out.GetValue(i) & 0xff;
  for (const o of [out, enc, mb, b, mesh]) E.destroy(o);

  const m = meshFromDraco(M, bytes, 'ab'.repeat(16));
  assert.equal(m.job, 'ab'.repeat(16));
  assert.equal(m.faceCount, 8); assert.equal(m.vertexCount, 6);
  assert.deepEqual(Object.keys(m.fields).sort(), ['is_boundary', 'mean_curvature']);
  assert.ok(m.fields.mean_curvature.data instanceof Float32Array && m.fields.mean_curvature.dims === 1);
  assert.ok(m.fields.is_boundary.data instanceof Int32Array);
  assert.ok(m.vertexId instanceof Int32Array);
  for (let p = 0; p < 6; p++) {
    const v = m.vertexId[p]; // edgebreaker reorders: map each point back
    assert.ok(Math.abs(m.fields.mean_curvature.data[p] - h[v]) < 1e-3, `mean_curvature of vertex ${v}`);
    assert.equal(m.fields.is_boundary.data[p], boundary[v], `is_boundary of vertex ${v}`);
    for (let k = 0; k < 3; k++) assert.ok(Math.abs(m.vertices[3 * p + k] - pos[3 * v + k]) < 1e-3, `position of vertex ${v}`);
  }
});

test('Draco: the decoder option takes a module, a promise, the package, a function, or nothing', async () => {
  const draco3d = (await import('draco3d')).default;
  const M = await draco3d.createDecoderModule({});
  for (const [what, opt] of [['a module', M], ['a promise', Promise.resolve(M)], ['the package', draco3d],
    ['a function', () => draco3d.createDecoderModule({})], ['nothing (import)', undefined]]) {
    const got = await new Client('http://meshd.invalid', { draco: opt }).draco();
    assert.equal(typeof got.Decoder, 'function', what);
  }
  const e = await rejects(() => new Client('http://meshd.invalid', { draco: {} }).draco(), 'not a decoder');
  assert.equal(e.slug, 'no-draco');
});

// ---- a real daemon ----

describe('against meshd serve', () => {
  const MAIN = new Daemon('main', ['--workers', '2', '--queue', '16']);
  before(() => MAIN.start());
  after(() => MAIN.stop());

  test('upload, submit, wait, result (JSON into typed arrays)', async () => {
    const c = MAIN.client();
    const facts = await c.upload(OCTAHEDRON);
    assert.match(facts.id, HEX32);
    assert.equal(facts.vertices, 6); assert.equal(facts.faces, 8); assert.equal(facts.genus, 0);
    const job = await c.submit(facts, 'curvature', { method: 'cotan' });
    assert.match(job.id, HEX32);
    assert.deepEqual(job.params, { method: 'cotan', fit_rings: 2, weights: 'cotan' });
    const done = await c.wait(job, { timeout: 30 });
    assert.equal(done.status, 'succeeded');
    const m = await c.result(done);
    assert.equal(m.vertexCount, 6); assert.equal(m.faceCount, 8); assert.equal(m.job, done.id);
    assert.ok(m.vertices instanceof Float64Array && m.faces instanceof Uint32Array);
    assert.deepEqual([...m.vertices.subarray(0, 3)], [1, 0, 0]);
    assert.deepEqual([...m.faces.subarray(0, 3)], [0, 2, 4], '0-based, in file order');
    const { normal, vertex_area: area, gaussian_curvature: K } = m.fields;
    assert.equal(normal.dims, 3); assert.equal(K.dims, 1);
    assert.ok(normal.data instanceof Float64Array && normal.data.length === 18);
    for (let v = 0; v < 6; v++) {
      let dot = 0;
      for (let k = 0; k < 3; k++) dot += m.vertices[3 * v + k] * normal.data[3 * v + k];
      assert.ok(dot > 0.99, `normal of vertex ${v} is not outward (${dot})`);
    }
    let total = 0;
    for (let v = 0; v < 6; v++) total += K.data[v] * area.data[v];
    assert.ok(Math.abs(total - 4 * Math.PI) < 1e-9, `Gauss-Bonnet: sum K*A = ${total}, want 4 pi`);
    assert.equal(m.stats.method, 'cotan');
    assert.ok(Math.abs(m.stats.gauss_bonnet_sum - 4 * Math.PI) < 1e-9);
  });

  test('spot.obj: chained jobs, every format', async (t) => {
    const path = shared('spot.obj', t);
    if (!path) return;
    const c = MAIN.client();
    const facts = await c.upload(new Blob([readFileSync(path)]));
    assert.equal(facts.vertices, 2930); assert.equal(facts.faces, 5856); assert.equal(facts.format, 'obj');
    const curv = await c.wait(await c.submit(facts, 'curvature'), { timeout: 60 });
    assert.equal(curv.params.method, 'fit');
    const smooth = await c.wait(await c.submit(curv, 'smooth', { method: 'taubin', iterations: 3 }), { timeout: 60 });
    assert.equal(smooth.mesh, curv.result.mesh, 'the smooth job takes the curvature result');
    const m = await c.result(curv);
    assert.equal(m.fields.mean_curvature.data.length, 2930);
    assert.ok(m.fields.mean_curvature.data.every(Number.isFinite));
    const ply = await c.result(smooth, { format: 'ply' });
    assert.ok(ply instanceof Uint8Array);
    const head = new TextDecoder().decode(ply.subarray(0, 400));
    assert.match(head, /^ply\nformat binary_little_endian 1\.0\n/);
    assert.match(head, /element vertex 2930\n/); assert.match(head, /element face 5856\n/);
    const obj = new TextDecoder().decode(await c.result(curv, { format: 'obj' }));
    assert.equal(obj.split('\n').filter((l) => l.startsWith('v ')).length, 2930);
    assert.equal(obj.split('\n').filter((l) => l.startsWith('f ')).length, 5856);
  });

  test('result formats: obj, ply (sizes add up), raw json', async () => {
    const c = MAIN.client();
    const job = await c.wait(await c.submit(await c.upload(OCTAHEDRON), 'curvature'), { timeout: 30 });
    const obj = new TextDecoder().decode(await c.result(job, { format: 'obj' }));
    assert.equal(obj.match(/^v /gm).length, 6); assert.equal(obj.match(/^f /gm).length, 8);
    assert.equal(obj.match(/^vn /gm).length, 6);
    const ply = await c.result(job, { format: 'ply' });
    assert.equal(ply.job, job.id);
    const text = new TextDecoder('latin1').decode(ply);
    const end = text.indexOf('end_header\n') + 'end_header\n'.length;
    const size = { float: 4, double: 8, uchar: 1, int: 4, uint: 4 };
    const props = text.slice(0, end).split('\n').filter((l) => l.startsWith('property ') && !l.startsWith('property list'));
    const vbytes = props.reduce((s, l) => s + size[l.split(' ')[1]], 0);
    assert.equal(ply.length - end, 6 * vbytes + 8 * 13, 'PLY body = the header\'s vertex and face records');
    const raw = await c.result(job, { format: 'json', raw: true });
    const doc = JSON.parse(new TextDecoder().decode(raw));
    assert.equal(doc.vertex_count, 6); assert.ok('mean_curvature' in doc.fields);
  });

  test('process: one round trip, typed params as text', async () => {
    const c = MAIN.client();
    const m = await c.process(OCTAHEDRON, 'curvature', { method: 'cotan' });
    assert.equal(m.vertexCount, 6); assert.match(m.job, HEX32); assert.equal(m.stats.method, 'cotan');
    const job = await c.job(m.job);
    assert.equal(job.status, 'succeeded'); assert.equal(job.params.method, 'cotan');
    const s = await c.process(new TextEncoder().encode(torus()), 'smooth',
      { method: 'laplacian', fix_boundary: false, iterations: 2, lambda: 0.25 });
    const p = (await c.job(s.job)).params;
    assert.equal(p.fix_boundary, false); assert.equal(p.iterations, 2); assert.equal(p.lambda, 0.25);
    assert.deepEqual(Object.keys(s.fields), ['displacement']); assert.equal(s.fields.displacement.dims, 3);
    const ply = await c.process(OCTAHEDRON, 'curvature', {}, { format: 'ply' });
    assert.equal(new TextDecoder().decode(ply.subarray(0, 4)), 'ply\n'); assert.match(ply.job, HEX32);
    // lists as text: geodesic sources, and points nested as [[x, y, z]]
    const g = await c.process(OCTAHEDRON, 'geodesic', { sources: [0, 1], source_points: [[0, 0, -1]] });
    const gp = (await c.job(g.job)).params;
    assert.deepEqual(gp.sources, [0, 1]); assert.deepEqual(gp.source_points, [0, 0, -1]);
    const d = g.fields.distance.data;
    assert.equal(d[0], 0); assert.equal(d[1], 0); assert.equal(d[5], 0);
  });

  test('picture: a remesh job\'s importance map as PNG; none for curvature', async () => {
    const c = MAIN.client();
    const job = await c.wait(await c.submit(await c.upload(OCTAHEDRON), 'remesh', { target_vertices: 200 }), { timeout: 60 });
    assert.equal(job.result.picture.type, 'image/png');
    const png = await c.picture(job);
    assert.deepEqual([...png.subarray(0, 4)], [0x89, 0x50, 0x4e, 0x47]);
    assert.equal(png.contentType, 'image/png');
    const other = await c.wait(await c.submit(await c.upload(OCTAHEDRON), 'curvature'), { timeout: 30 });
    await assert.rejects(c.picture(other), (e) => e instanceof MeshdError && e.status === 404);
  });

  test('a pipeline in one job: steps as names or { operation, params }', async () => {
    const c = MAIN.client();
    const job = await c.wait(await c.submit(await c.upload(OCTAHEDRON), ['curvature', { operation: 'geodesic', params: { sources: [0] } }]),
      { timeout: 60 });
    assert.equal(job.operation, 'curvature,geodesic');
    assert.deepEqual(job.result.steps.map((s) => s.operation), ['curvature', 'geodesic']);
    const m = await c.result(job);
    assert.ok(m.fields.mean_curvature && m.fields.distance);
    // and in one round trip: the operations joined by commas, STEP.NAME for one step's
    const p = await c.process(OCTAHEDRON, 'curvature,geodesic', { 'geodesic.sources': [0], '1.method': 'cotan' });
    const pj = await c.job(p.job);
    assert.equal(pj.operation, 'curvature,geodesic');
    assert.equal(pj.steps[0].params.method, 'cotan');
    assert.ok(p.fields.mean_curvature && p.fields.distance);
  });

  test('problems throw MeshdError with title, detail, status', async () => {
    const c = MAIN.client();
    const mesh = await c.upload(OCTAHEDRON);
    let e = await rejects(() => c.submit(mesh, 'curvature', { fit_rings: 9 }), 'fit_rings=9');
    expectProblem(e, 400, 'invalid-parameter', 'submit fit_rings=9', 'fit_rings');
    assert.match(e.detail, /fit_rings.*\[1, 4\]/);
    assert.equal(e.problem.instance, '/v1/jobs');
    e = await rejects(() => c.process(OCTAHEDRON, 'curvature', { method: 'quadric' }), 'quadric');
    expectProblem(e, 400, 'invalid-parameter', 'process method=quadric', 'method');
    e = await rejects(() => c.submit(mesh, 'unfold'), 'unknown operation');
    expectProblem(e, 400, 'unknown-operation', 'submit unfold');
    e = await rejects(() => c.upload('v 0 0 0\nv 1 0 0\nf 1 2 3\n'), 'bad OBJ');
    expectProblem(e, 400, 'invalid-mesh', 'upload a bad OBJ');
    assert.equal(e.line, 3);
    e = await rejects(() => c.job('0'.repeat(32)), 'unknown job');
    expectProblem(e, 404, 'not-found', 'GET an unknown job');
    e = await rejects(() => c.result('e'.repeat(32), { format: 'obj' }), 'unknown mesh');
    expectProblem(e, 404, 'not-found', 'result of an unknown mesh');
    e = await rejects(() => c.result(mesh, { format: 'stl' }), 'format=stl');
    expectProblem(e, 400, 'invalid-parameter', 'format=stl', 'format');
    assert.equal(e.retryAfter, null);
  });

  test('cancel a running job: wait and result throw job-canceled', async () => {
    const c = MAIN.client();
    const job = await c.submit(await c.upload(BIG_TORUS), ...SLOW);
    try {
      assert.equal((await waitRunning(c, job)).status, 'running');
      const after = await c.cancel(job);
      assert.equal(after.id, job.id); assert.ok(['running', 'canceled'].includes(after.status), after.status);
      const t0 = Date.now();
      const e = await rejects(() => c.wait(job, { timeout: 20 }), 'wait on a canceled job');
      assert.ok(Date.now() - t0 < 10000, 'the cancel took over 10 s');
      expectProblem(e, 409, 'job-canceled', 'wait on a canceled job');
      assert.equal(e.job.status, 'canceled'); assert.equal(e.job.id, job.id);
      expectProblem(await rejects(() => c.result(e.job), 'result'), 409, 'job-canceled', 'result of a canceled job');
      assert.equal((await rejects(() => c.submit(e.job, 'curvature'), 'chain')).slug, 'job-canceled');
      expectProblem(await rejects(() => c.cancel(job), 'cancel again'), 409, 'conflict', 'cancel a canceled job');
    } finally {
      await cancelQuietly(c, job);
    }
  });

  test('events(): progress as it happens, then the job; wait() follows the stream', async () => {
    const c = MAIN.client();
    const job = await c.submit(await c.upload(BIG_TORUS), 'smooth', { method: 'taubin', iterations: 1500 });
    const seen = [];
    for await (const ev of await c.events(job)) seen.push(ev);
    const last = seen.pop();
    assert.equal(last.event, 'end'); assert.equal(last.data.id, job.id); assert.equal(last.data.status, 'succeeded');
    assert.deepEqual(last.data, await c.job(job), 'the end event is the job');
    assert.ok(seen.every((e) => e.event === 'progress' && e.data.id === job.id), 'progress events before it');
    const running = seen.filter((e) => e.data.status === 'running');
    assert.ok(running.length >= 5, `${running.length} progress events while running`);
    for (let i = 1; i < running.length; i++) assert.ok(running[i].data.progress >= running[i - 1].data.progress, 'in order');
    assert.deepEqual(seen.map((e) => Number(e.id)), seen.map((_, i) => i + 1), 'ids 1, 2, ...');

    const again = await c.submit(last.data, 'smooth', { method: 'taubin', iterations: 1500 });
    const states = [];
    const done = await c.wait(again, { timeout: 60, onProgress: (p) => states.push(p) });
    assert.equal(done.status, 'succeeded'); assert.equal(done.id, again.id);
    assert.ok(states.length >= 5 && states.every((p) => 'progress' in p && 'stage' in p), `${states.length} states`);
  });

  test('idempotencyKey: a retried upload, submit and process get the first answer', async () => {
    const c = MAIN.client();
    const key = `js-${Date.now()}-${Math.random()}`;
    const a = await c.upload(OCTAHEDRON, { idempotencyKey: `${key}-u` });
    const b = await c.upload(OCTAHEDRON, { idempotencyKey: `${key}-u` });
    assert.equal(b.id, a.id, 'the same mesh');
    const j1 = await c.submit(a, 'curvature', {}, { idempotencyKey: `${key}-j` });
    const j2 = await c.submit(a, 'curvature', {}, { idempotencyKey: `${key}-j` });
    assert.equal(j2.id, j1.id, 'the same job');
    const e = await rejects(() => c.submit(a, 'smooth', {}, { idempotencyKey: `${key}-j` }), 'another job under the key');
    expectProblem(e, 422, 'idempotency-key-reused', 'the key of another request');
    const p1 = await c.process(OCTAHEDRON, 'curvature', {}, { idempotencyKey: `${key}-p` });
    const p2 = await c.process(OCTAHEDRON, 'curvature', {}, { idempotencyKey: `${key}-p` });
    assert.equal(p2.job, p1.job, 'the same job behind both answers');
    await c.wait(j1, { timeout: 30 });
  });

  test('a daemon without the event stream: events() is null, wait() polls', async () => {
    let polls = 0;
    const s = await fakeServer((req, res) => {
      if (req.url.endsWith('/events')) {
        res.writeHead(404, { 'Content-Type': 'application/problem+json' });
        res.end(JSON.stringify({ type: 'urn:meshd:problem:not-found', status: 404, title: 'Not found', detail: 'no route' }));
        return;
      }
      polls++;
      res.writeHead(200, { 'Content-Type': 'application/json' });
      res.end(fakeJob(polls < 3 ? 'running' : 'succeeded', polls < 3 ? {} : { progress: 1 }));
    });
    try {
      const c = new Client(s.url, { timeout: 5, sleep: async () => {} });
      assert.equal(await c.events('ab'.repeat(16)), null);
      const j = await c.wait('ab'.repeat(16));
      assert.equal(j.status, 'succeeded'); assert.equal(polls, 3);
    } finally {
      await s.close();
    }
  });

  test('wait timeout throws and leaves the job running', async () => {
    const c = MAIN.client();
    const job = await c.submit(await c.upload(BIG_TORUS), ...SLOW);
    try {
      const polls = [];
      const t0 = Date.now();
      const e = await rejects(() => c.wait(job, { timeout: 0.6, stream: false, onProgress: (j) => polls.push(j) }), 'wait 0.6 s');
      const took = (Date.now() - t0) / 1000;
      assert.equal(e.type, 'urn:meshd:client:timeout'); assert.equal(e.status, null);
      assert.match(e.detail, /0\.6 s/);
      assert.ok(took >= 0.55 && took < 3, `wait({timeout: 0.6}) took ${took} s`);
      assert.ok(['queued', 'running'].includes(e.job.status), e.job.status);
      assert.ok(polls.length >= 3 && polls.length <= 20, `${polls.length} polls in 0.6 s`);
      assert.ok(['queued', 'running'].includes((await c.job(job)).status), 'the job goes on');
    } finally {
      await cancelQuietly(c, job);
    }
  });

  test('Draco results (format=drc) decode into the same mesh and fields', async (t) => {
    const c = MAIN.client();
    const json = await c.process(OCTAHEDRON, 'curvature', { method: 'cotan' });
    let m;
    try {
      m = await c.process(OCTAHEDRON, 'curvature', { method: 'cotan' }, { format: 'drc' });
    } catch (e) {
      if (e instanceof MeshdError && e.param === 'format') {
        t.skip(`this meshd does not write Draco yet (${e.message})`);
        return;
      }
      throw e;
    }
    assert.match(m.job, HEX32);
    assert.equal(m.faceCount, 8);
    assert.ok(m.vertices instanceof Float32Array);
    assert.deepEqual(Object.keys(m.fields).sort(), Object.keys(json.fields).sort(), 'the same fields, by their metadata names');
    assert.ok(m.vertexId instanceof Int32Array && m.vertexId.length === m.vertexCount, 'vertex_id maps the points back');
    for (const [name, f] of Object.entries(json.fields)) {
      const d = m.fields[name];
      assert.equal(d.dims, f.dims, name);
      for (let p = 0; p < m.vertexCount; p++) {
        const v = m.vertexId[p];
        for (let k = 0; k < f.dims; k++) {
          const want = f.data[v * f.dims + k];
          assert.ok(Math.abs(d.data[p * f.dims + k] - want) <= 1e-3 * Math.max(1, Math.abs(want)),
            `${name}[${v}][${k}] = ${d.data[p * f.dims + k]}, JSON says ${want}`);
        }
        for (let k = 0; k < 3; k++) assert.ok(Math.abs(m.vertices[3 * p + k] - json.vertices[3 * v + k]) < 1e-3, 'position');
      }
    }
    assert.ok(m.fields.is_boundary.data instanceof Int32Array, 'an integer field stays integer');
    // the same result again, lossless (draco_qp=0): float32-exact, through result()
    const job = await c.job(m.job);
    const exact = await c.result(job, { format: 'drc', options: { draco_qp: 0 } });
    assert.equal(exact.job, job.id);
    const h = json.fields.mean_curvature.data;
    for (let p = 0; p < exact.vertexCount; p++) {
      const v = exact.vertexId[p];
      assert.equal(exact.fields.mean_curvature.data[p], Math.fround(h[v]), `lossless mean_curvature of vertex ${v}`);
    }
    const raw = await c.result(job, { format: 'drc', raw: true });
    assert.equal(new TextDecoder().decode(raw.subarray(0, 5)), 'DRACO');
    const bad = await rejects(() => c.result(job, { format: 'drc', options: { draco_qp: 99 } }), 'draco_qp=99');
    expectProblem(bad, 400, 'invalid-parameter', 'draco_qp=99', 'draco_qp');
  });

  test('a .drc upload (sniffed) runs like any mesh', async (t) => {
    const path = shared('spot.drc', t);
    if (!path) return;
    const c = MAIN.client();
    let facts;
    try {
      facts = await c.upload(readFileSync(path));
    } catch (e) {
      if (e instanceof MeshdError && e.status === 415) { t.skip(`this meshd does not read Draco yet (${e.message})`); return; }
      throw e;
    }
    assert.equal(facts.format, 'drc'); assert.equal(facts.faces, 5856);
    const m = await c.result(await c.wait(await c.submit(facts, 'curvature'), { timeout: 60 }), { format: 'drc' });
    assert.equal(m.faceCount, 5856);
    assert.ok(m.fields.mean_curvature.data instanceof Float32Array);
    assert.ok(m.fields.mean_curvature.data.every(Number.isFinite));
  });
});

describe('a daemon with one worker, one queue slot, a 2 s job timeout and a token', () => {
  const TIGHT = new Daemon('tight', ['--workers', '1', '--queue', '1', '--job-timeout', '2'], 's3cret-token');
  before(() => TIGHT.start());
  after(() => TIGHT.stop());

  test('a failed job throws job-timeout from wait, result and process', async () => {
    const c = TIGHT.client();
    const job = await c.submit(await c.upload(BIG_TORUS), ...SLOW);
    const e = await rejects(() => c.wait(job, { timeout: 30 }), 'wait');
    expectProblem(e, 504, 'job-timeout', 'wait on a timed-out job');
    assert.equal(e.job.status, 'failed'); assert.equal(e.job.result, null);
    expectProblem(await rejects(() => c.result(e.job), 'result'), 504, 'job-timeout', 'result of a failed job');
    const p = await rejects(() => c.process(BIG_TORUS, ...SLOW), 'process');
    expectProblem(p, 504, 'job-timeout', 'process over --job-timeout');
    assert.match(p.job.id, HEX32);
    assert.equal((await c.job(p.job)).status, 'failed');
  });

  test('the token is sent; without it, 401 unauthorized', async () => {
    const c = TIGHT.client();
    assert.equal((await c.upload(OCTAHEDRON)).vertices, 6);
    expectProblem(await rejects(() => new Client(TIGHT.url).upload(OCTAHEDRON), 'no token'), 401, 'unauthorized', 'no token');
    expectProblem(await rejects(() => new Client(TIGHT.url, { token: 'wrong' }).operations(), 'wrong'), 401, 'unauthorized', 'wrong token');
  });

  test('a full queue: 429 with Retry-After, honoured before the retry', async () => {
    const c = TIGHT.client();
    const mesh = await c.upload(BIG_TORUS);
    const running = await c.submit(mesh, ...SLOW);
    let queued = null;
    try {
      await waitRunning(c, running);
      queued = await c.submit(mesh, 'curvature');
      assert.equal(queued.status, 'queued');
      assert.equal(await c.ready(), false);
      const e = await rejects(() => TIGHT.client({ retries: 0 }).submit(mesh, 'curvature'), 'queue full');
      expectProblem(e, 429, 'queue-full', 'submit with a full queue');
      assert.ok(e.retryAfter >= 1, `retryAfter ${e.retryAfter}`);
      const sleeps = [];
      const r = TIGHT.client({ retries: 3, sleep: (s) => { sleeps.push(s); return sleep(s * 1000); } });
      setTimeout(() => { cancelQuietly(c, queued); cancelQuietly(c, running); }, 300);
      const t0 = Date.now();
      const job = await r.submit(mesh, 'curvature');
      const took = (Date.now() - t0) / 1000;
      assert.match(job.id, HEX32);
      assert.equal(sleeps[0], e.retryAfter, `slept ${sleeps}; Retry-After said ${e.retryAfter}`);
      assert.ok(took >= e.retryAfter - 0.05, `retried after ${took} s, before Retry-After ${e.retryAfter} s`);
      assert.equal((await r.wait(job, { timeout: 30 })).status, 'succeeded');
    } finally {
      await cancelQuietly(c, running);
      if (queued) await cancelQuietly(c, queued);
    }
  });
});

// ---- a real browser ----

const BROWSER_PAGE = `<!doctype html><html><body><pre id="out">pending</pre>
<script type="module">
import { Client, MeshdError } from './meshd.mjs';
const out = document.getElementById('out');
try {
  const c = new Client(new URLSearchParams(location.search).get('daemon'));
  const m = await c.process(${JSON.stringify(OCTAHEDRON)}, 'curvature', { method: 'cotan' });
  let err = null;
  try { await c.submit(await c.upload(${JSON.stringify(OCTAHEDRON)}), 'curvature', { fit_rings: 9 }); }
  catch (e) { err = e instanceof MeshdError ? [e.status, e.slug, e.param] : String(e); }
  out.textContent = JSON.stringify({ vertices: m.vertexCount, typed: m.fields.mean_curvature.data.constructor.name, job: m.job, err });
} catch (e) { out.textContent = 'ERROR ' + e.message; }
</script></body></html>`;

describe('in headless Chromium (the module as-is, against a daemon with --cors-origin)', () => {
  const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
  let page = null;
  let daemon = null;
  before(async () => {
    if (!existsSync(CHROMIUM)) return;
    const src = readFileSync(join(HERE, '..', 'meshd.mjs'));
    page = await fakeServer((req, res) => {
      const js = req.url.startsWith('/meshd.mjs');
      res.writeHead(200, { 'Content-Type': js ? 'text/javascript' : 'text/html' });
      res.end(js ? src : BROWSER_PAGE);
    });
    daemon = new Daemon('cors', ['--workers', '1', '--cors-origin', page.url]);
    await daemon.start();
  });
  after(async () => { if (page) await page.close(); if (daemon) await daemon.stop(); });

  test('process() and a problem, from a page on another origin', async (t) => {
    if (!page) { t.skip(`${CHROMIUM} not found`); return; }
    const url = `${page.url}/page.html?daemon=${encodeURIComponent(daemon.url)}`;
    const chrome = spawn(CHROMIUM, ['--headless=new', '--no-sandbox', '--disable-gpu', `--user-data-dir=${join(TMP, 'chromium')}`,
      '--virtual-time-budget=20000', '--dump-dom', url], { stdio: ['ignore', 'pipe', 'ignore'] });
    let dom = '';
    chrome.stdout.on('data', (d) => { dom += d; });
    const killer = setTimeout(() => chrome.kill('SIGKILL'), 90000);
    await new Promise((r) => chrome.once('exit', r));
    clearTimeout(killer);
    const text = (dom.match(/<pre id="out">([^<]*)<\/pre>/) || [])[1];
    assert.ok(text && text !== 'pending', `the page did not finish: ${dom.slice(0, 300)}`);
    assert.doesNotMatch(text, /^ERROR/, text);
    const got = JSON.parse(text.replace(/&quot;/g, '"').replace(/&amp;/g, '&'));
    assert.equal(got.vertices, 6);
    assert.equal(got.typed, 'Float64Array');
    assert.match(got.job, HEX32, 'X-Meshd-Job is readable cross-origin');
    assert.deepEqual(got.err, [400, 'invalid-parameter', 'fit_rings']);
  });
});

// ---- misbehaving servers ----

describe('against misbehaving HTTP servers', () => {
  test('a body shorter than its Content-Length is an error, not a short result', async () => {
    const body = Buffer.concat([Buffer.from('ply\nformat binary_little_endian 1.0\n'), Buffer.alloc(500)]);
    const s = await fakeServer((req, res) => {
      if (req.url.includes('/data')) lie(res, 200, body, 'application/x-ply', body.length + 1000, body.length);
      else lie(res, 200, body, 'application/json', 4096, 100, { 'X-Meshd-Job': 'ab'.repeat(16) });
    });
    try {
      const c = new Client(s.url, { timeout: 5 });
      const e = await rejects(() => c.result('cd'.repeat(16), { format: 'ply' }), 'short PLY');
      assert.equal(e.type, 'urn:meshd:client:incomplete'); assert.equal(e.status, null);
      assert.equal((await rejects(() => c.result('cd'.repeat(16)), 'short JSON')).slug, 'incomplete');
      assert.equal((await rejects(() => c.process(OCTAHEDRON, 'curvature'), 'short process')).slug, 'incomplete');
    } finally {
      await s.close();
    }
  });

  test('a fetch that ends quietly short of Content-Length is caught by the length check', async () => {
    // a fetch implementation (or a proxy) that does not raise on a short body itself
    const short = async () => new Response(new Uint8Array(10), { status: 200, headers: { 'Content-Type': 'model/obj', 'Content-Length': '100' } });
    const c = new Client('http://meshd.invalid', { fetch: short });
    const e = await rejects(() => c.result('cd'.repeat(16), { format: 'obj' }), 'quietly short');
    assert.equal(e.slug, 'incomplete');
    assert.match(e.detail, /got 10 of the 100 bytes/);
  });

  test('a chunked body cut before its last chunk is an error', async () => {
    const s = await fakeServer((req, res) => {
      res.writeHead(200, { 'Content-Type': 'model/obj' });
      res.write('v 0 0 0\nv 1 0 0\n', () => res.socket.destroy());
    });
    try {
      const e = await rejects(() => new Client(s.url, { timeout: 5 }).result('cd'.repeat(16), { format: 'obj' }), 'cut chunks');
      assert.equal(e.slug, 'incomplete');
    } finally {
      await s.close();
    }
  });

  test('503 and 429 with Retry-After (seconds, HTTP date) are retried after it', async () => {
    let n = 0;
    const s = await fakeServer((req, res) => {
      n++;
      if (n === 1) {
        res.writeHead(503, { 'Content-Type': 'application/problem+json', 'Retry-After': '1' }); res.end(queueFull(503));
      } else if (n === 2) {
        res.writeHead(429, { 'Content-Type': 'application/problem+json', 'Retry-After': new Date(Date.now() + 2000).toUTCString() });
        res.end(queueFull(429));
      } else {
        res.writeHead(202, { 'Content-Type': 'application/json' }); res.end(fakeJob('queued'));
      }
    });
    try {
      const sleeps = [];
      const c = new Client(s.url, { timeout: 5, sleep: async (x) => { sleeps.push(x); } });
      assert.equal((await c.submit('cd'.repeat(16), 'curvature')).status, 'queued');
      assert.equal(n, 3);
      assert.equal(sleeps[0], 1);
      assert.ok(sleeps[1] > 0.5 && sleeps[1] <= 2, `HTTP date 2 s ahead -> slept ${sleeps[1]}`);
      n = 0;
      const none = new Client(s.url, { timeout: 5, retries: 0 });
      const e = await rejects(() => none.submit('cd'.repeat(16), 'curvature'), 'no retries');
      assert.equal(e.status, 503); assert.equal(e.retryAfter, 1); assert.equal(e.slug, 'queue-full');
    } finally {
      await s.close();
    }
  });

  test('wait honours Retry-After on job polls and throws a failed job', async () => {
    let n = 0;
    const s = await fakeServer((req, res) => {
      n++;
      if (n < 3) {
        res.writeHead(200, { 'Content-Type': 'application/json', 'Retry-After': '0.5' }); res.end(fakeJob('running'));
      } else {
        res.writeHead(200, { 'Content-Type': 'application/json' });
        res.end(fakeJob('failed', { error: { type: 'urn:meshd:problem:unprocessable-mesh', status: 422, title: PROBLEMS['unprocessable-mesh'], detail: 'no faces left' } }));
      }
    });
    try {
      const sleeps = [];
      const c = new Client(s.url, { timeout: 5, sleep: async (x) => { sleeps.push(x); } });
      const e = await rejects(() => c.wait('ab'.repeat(16), { stream: false }), 'failed job');
      assert.deepEqual(sleeps, [0.5, 0.5]);
      expectProblem(e, 422, 'unprocessable-mesh', 'wait on a failed job');
      assert.equal(e.job.status, 'failed');
    } finally {
      await s.close();
    }
  });

  test('a non-problem error answer and no daemon at all are MeshdErrors', async () => {
    const s = await fakeServer((req, res) => { res.writeHead(502, { 'Content-Type': 'text/html' }); res.end('<html>bad gateway</html>'); });
    try {
      const e = await rejects(() => new Client(s.url, { timeout: 5 }).health(), '502');
      assert.equal(e.status, 502); assert.equal(e.slug, 'http-error'); assert.match(e.detail, /bad gateway/);
    } finally {
      await s.close();
    }
    const e = await rejects(async () => new Client(`http://127.0.0.1:${await freePort()}`, { timeout: 2 }).health(), 'nothing listening');
    assert.equal(e.slug, 'connection'); assert.equal(e.status, null);
  });
});

after(() => rmSync(TMP, { recursive: true, force: true }));
