// meshd's glTF output as the web reads it: every file through the Khronos glTF-Validator
// (npm gltf-validator: zero errors, zero warnings) and through three.js's GLTFLoader, which
// must find every field of the mesh as a custom attribute, named in the mesh's extras.
// The Draco-compressed files (KHR_draco_mesh_compression, --draco-gltf) are loaded the way
// a web page loads them: GLTFLoader with DRACOLoader in headless Chromium (Debian's
// chromium through playwright-core; skipped without them), its WebAssembly decoder in a
// worker, and compared with the uncompressed file.
//
// The meshes: a curvature result (normals, direction fields, integer fields), a mesh with
// per-corner texture coordinates (vertices split at the seams), a parameterization (the uv
// field as TEXCOORD_0), and a PLY with the awkward fields: a NaN, a value beyond float, 5
// dims, names that clash once upper-cased. Written by the CLI ($MESHD, else build/meshd;
// skipped without it), .glb and .gltf alike.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import validator from 'gltf-validator';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

// GLTFLoader reads the .gltf's data: URI through three's FileLoader, which reports progress
// with the browser's ProgressEvent; Node 20 has none
globalThis.ProgressEvent ??= class ProgressEvent extends Event {
  constructor(type, init = {}) {
    super(type);
    Object.assign(this, init);
  }
};

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..', '..');
const meshd = process.env.MESHD ? path.resolve(root, process.env.MESHD) : path.join(root, 'build', 'meshd');
const tmp = mkdtempSync(path.join(os.tmpdir(), 'meshd-gltf-'));
process.on('exit', () => rmSync(tmp, { recursive: true, force: true }));

function gridPly() {
  const n = 6;
  const v = [];
  for (let i = 0; i < n * n; i++) {
    const q = i === 3 ? 'nan' : String(1 + i / 10);
    const big = i === 4 ? '1e300' : '1';
    v.push(`${i % n} ${Math.floor(i / n)} 0 ${q} ${big} 1 2 3 4 5 ${i} ${-i}`);
  }
  const f = [];
  for (let y = 0; y + 1 < n; y++) {
    for (let x = 0; x + 1 < n; x++) {
      const a = y * n + x;
      f.push(`3 ${a} ${a + 1} ${a + n + 1}`, `3 ${a} ${a + n + 1} ${a + n}`);
    }
  }
  return ['ply', 'format ascii 1.0', `element vertex ${n * n}`, 'property double x', 'property double y',
    'property double z', 'property double q', 'property double big',
    ...[0, 1, 2, 3, 4].map((k) => `property double five_${k}`), 'property double a-b', 'property double a_b',
    `element face ${f.length}`, 'property list uchar int vertex_indices', 'end_header', ...v, ...f].join('\n') + '\n';
}

/** Run the CLI: `meshd process OP IN OUT`, and the mesh as JSON (its fields). */
function convert(op, input, out, params = []) {
  execFileSync(meshd, ['process', op, input, out, ...params.flatMap((p) => ['--param', p])], { stdio: 'pipe' });
  const json = path.join(tmp, `${path.basename(out)}.json`);
  execFileSync(meshd, ['process', op, input, json, ...params.flatMap((p) => ['--param', p])], { stdio: 'pipe' });
  return JSON.parse(readFileSync(json, 'utf8'));
}

async function validate(file) {
  const report = await validator.validateBytes(new Uint8Array(readFileSync(file)), { maxIssues: 100 });
  const bad = report.issues.messages.filter((m) => m.severity <= 1);
  assert.equal(bad.length, 0, `${path.basename(file)}: ${JSON.stringify(bad.slice(0, 5))}`);
  return report;
}

function load(file) {
  const data = readFileSync(file);
  const buf = data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength);
  return new Promise((resolve, reject) => new GLTFLoader().parse(file.endsWith('.glb') ? buf : data.toString('utf8'), '', resolve, reject));
}

/** The loaded mesh: one primitive, every field of ref as an attribute named in extras. */
async function check(file, ref, { points, texcoord }) {
  await validate(file);
  const gltf = await load(file);
  const meshes = [];
  gltf.scene.traverse((o) => { if (o.isMesh) meshes.push(o); });
  assert.equal(meshes.length, 1);
  const g = meshes[0].geometry;
  const pos = g.getAttribute('position');
  assert.equal(pos.count, points ?? ref.vertex_count, 'vertices');
  assert.equal(g.index.count, 3 * ref.face_count, 'indices');
  assert.equal(Boolean(g.getAttribute('uv')), texcoord, 'TEXCOORD_0');
  const extras = gltf.parser.json.meshes[0].extras;
  assert.deepEqual(extras.fields.map((f) => f.name), Object.keys(ref.fields), 'the fields in extras');
  for (const f of extras.fields) {
    assert.equal(f.dims, ref.fields[f.name].dims);
    for (const a of f.attributes) {
      // GLTFLoader names NORMAL normal, TEXCOORD_0 uv, and lower-cases the custom ones
      const name = a === 'NORMAL' ? 'normal' : a === 'TEXCOORD_0' ? 'uv' : a.toLowerCase();
      const att = g.getAttribute(name);
      assert.ok(att, `${f.name}: attribute ${a} loaded`);
      assert.equal(att.count, pos.count);
      for (let i = 0; i < att.array.length; i++) assert.ok(Number.isFinite(att.array[i]), `${a}[${i}] finite`);
    }
  }
  return { g, extras };
}

test('a curvature result: NORMAL, every field a custom attribute, valid as .glb and .gltf', async (t) => {
  if (!existsSync(meshd)) return t.skip(`no meshd binary at ${meshd}`);
  for (const ext of ['glb', 'gltf']) {
    const out = path.join(tmp, `curvature.${ext}`);
    const ref = convert('curvature', path.join(root, 'tests/data/octahedron.obj'), out);
    const { g, extras } = await check(out, ref, { texcoord: false });
    assert.ok(g.getAttribute('normal'), 'the normal field is NORMAL');
    const h = extras.fields.find((f) => f.name === 'mean_curvature');
    assert.deepEqual(h.attributes, ['_MEAN_CURVATURE']);
    const want = ref.fields.mean_curvature.data;
    const got = g.getAttribute('_mean_curvature').array;
    for (let i = 0; i < want.length; i++) assert.ok(Math.abs(got[i] - want[i]) <= 1e-6 * Math.abs(want[i]) + 1e-12);
  }
});

test('per-corner texture coordinates: vertices split at the seams, v flipped', async (t) => {
  if (!existsSync(meshd)) return t.skip(`no meshd binary at ${meshd}`);
  const input = path.join(root, 'tests/data/pyramid_uv.obj');
  const out = path.join(tmp, 'pyramid.glb');
  const ref = convert('curvature', input, out);
  const corners = new Set();
  for (let c = 0; c < ref.faces.length; c++) corners.add(`${ref.faces[c]}/${ref.face_texcoords[c]}`);
  const { g } = await check(out, ref, { points: corners.size, texcoord: true });
  const uv = g.getAttribute('uv');
  const tc = new Set();
  for (let t = 0; t < ref.texcoords.length / 2; t++) tc.add(`${ref.texcoords[2 * t]},${1 - ref.texcoords[2 * t + 1]}`);
  for (let p = 0; p < uv.count; p++) {
    const key = `${Math.fround(uv.getX(p))},${Math.fround(uv.getY(p))}`;
    assert.ok([...tc].some((k) => { const [u, v] = k.split(',').map(Number); return Math.fround(u) === Math.fround(uv.getX(p)) && Math.fround(v) === Math.fround(uv.getY(p)); }), `uv ${key} is a texture coordinate, v flipped`);
  }
});

test('a parameterization: the uv field is TEXCOORD_0', async (t) => {
  if (!existsSync(meshd)) return t.skip(`no meshd binary at ${meshd}`);
  const ply = path.join(tmp, 'grid.ply');
  writeFileSync(ply, gridPly());
  const out = path.join(tmp, 'param.glb');
  const ref = convert('parameterize', ply, out);
  const { extras } = await check(out, ref, { texcoord: true });
  assert.deepEqual(extras.fields.find((f) => f.name === 'uv').attributes, ['TEXCOORD_0']);
});

test('awkward fields: NaN and 1e300 written as 0 and counted, 5 dims split, clashing names kept apart', async (t) => {
  if (!existsSync(meshd)) return t.skip(`no meshd binary at ${meshd}`);
  const ply = path.join(tmp, 'awkward.ply');
  writeFileSync(ply, gridPly());
  const out = path.join(tmp, 'awkward.glb');
  const ref = convert('simplify', ply, out, ['target_ratio=1']); // carries the fields as they are
  const { g, extras } = await check(out, ref, { texcoord: false });
  const by = Object.fromEntries(extras.fields.map((f) => [f.name, f]));
  assert.equal(by.q.nonfinite, 1);
  assert.equal(by.big.nonfinite, 1);
  assert.equal(g.getAttribute('_q').array.filter((x) => x === 0).length, 1, 'the NaN, as 0');
  assert.deepEqual(by.five.attributes, ['_FIVE_0', '_FIVE_1', '_FIVE_2', '_FIVE_3', '_FIVE_4']);
  const clash = [...by['a-b'].attributes, ...by.a_b.attributes];
  assert.equal(new Set(clash).size, 2, `a-b and a_b: ${clash}`);
});

// ---- KHR_draco_mesh_compression, in the browser ----

const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';

/** The page's script: GLTFLoader + DRACOLoader (decoder files from /draco/), and
 *  window.loadGltf(url) giving every attribute of the one mesh as plain arrays. */
async function pageScript() {
  const { build } = await import('esbuild');
  const entry = `
    import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
    import { DRACOLoader } from 'three/examples/jsm/loaders/DRACOLoader.js';
    const draco = new DRACOLoader().setDecoderPath('/draco/');
    window.loadGltf = async (url) => {
      const gltf = await new GLTFLoader().setDRACOLoader(draco).loadAsync(url);
      let mesh;
      gltf.scene.traverse((o) => { if (o.isMesh) mesh = o; });
      const g = mesh.geometry, attributes = {};
      for (const [name, a] of Object.entries(g.attributes))
        attributes[name] = { itemSize: a.itemSize, count: a.count, values: Array.from(a.array) };
      return { indices: g.index.count, attributes, extras: gltf.parser.json.meshes[0].extras };
    };`;
  const out = await build({ stdin: { contents: entry, resolveDir: path.join(here, '..') }, bundle: true,
    write: false, format: 'esm', logLevel: 'silent' }); // esm: DRACOLoader uses import.meta.url
  return out.outputFiles[0].text;
}

/** Load each file in Chromium; resolves to { name: loaded } (null when Chromium is missing). */
async function loadInChromium(files) {
  if (!existsSync(CHROMIUM)) return null;
  let chromium;
  try { ({ chromium } = await import('playwright-core')); } catch { return null; }
  const script = await pageScript();
  const dracoDir = path.join(here, '..', 'node_modules/three/examples/jsm/libs/draco');
  const browser = await chromium.launch({ executablePath: CHROMIUM, headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking'] });
  try {
    const page = await browser.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    // one made-up origin, answered from here: the page, the decoder, the files
    await page.route('http://meshd.test/**', (route) => {
      const url = new URL(route.request().url());
      if (url.pathname === '/') return route.fulfill({ contentType: 'text/html', body: '<script type="module" src="/app.js"></script>' });
      if (url.pathname === '/app.js') return route.fulfill({ contentType: 'text/javascript', body: script });
      if (url.pathname.startsWith('/draco/')) {
        const f = path.join(dracoDir, path.basename(url.pathname));
        return route.fulfill({ contentType: f.endsWith('.wasm') ? 'application/wasm' : 'text/javascript', body: readFileSync(f) });
      }
      return route.fulfill({ contentType: 'model/gltf-binary', body: readFileSync(path.join(tmp, path.basename(url.pathname))) });
    });
    await page.goto('http://meshd.test/');
    await page.waitForFunction(() => typeof window.loadGltf === 'function');
    assert.deepEqual(errors, [], 'the page script runs');
    const loaded = {};
    for (const f of files) loaded[f] = await page.evaluate((u) => window.loadGltf(u), `/${f}`);
    assert.deepEqual(errors, [], 'no page errors');
    return loaded;
  } finally {
    await browser.close();
  }
}

/** Every value of every attribute component of a is within tol of one of b's, and the
 *  other way round: the same values up to quantization, whatever order (and merging of
 *  equal points) the Draco coder chose. */
function sameValues(a, b, tol, what) {
  assert.deepEqual(Object.keys(a.attributes).sort(), Object.keys(b.attributes).sort(), `${what}: attributes`);
  const nearest = (sorted, v) => { // distance from v to the closest value of sorted
    let lo = 0, hi = sorted.length - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (sorted[mid] <= v) lo = mid; else hi = mid; }
    return Math.min(Math.abs(sorted[lo] - v), Math.abs(sorted[hi] - v));
  };
  for (const [name, x] of Object.entries(a.attributes)) {
    const y = b.attributes[name];
    // Draco quantizes all components over the largest component's range: the span of all
    // the values bounds it
    const t = tol(name, Math.max(...x.values) - Math.min(...x.values), Math.max(...x.values.map(Math.abs)));
    for (let k = 0; k < x.itemSize; k++) {
      const xs = x.values.filter((_, i) => i % x.itemSize === k).sort((p, q) => p - q);
      const ys = y.values.filter((_, i) => i % y.itemSize === k).sort((p, q) => p - q);
      const worst = Math.max(...xs.map((v) => nearest(ys, v)), ...ys.map((v) => nearest(xs, v)));
      assert.ok(worst <= t, `${what}: ${name}[${k}] differs by ${worst} (tolerance ${t})`);
    }
  }
}

/** The extras' min/max of each field are those of the values loaded (for a Draco file,
 *  the decoded ones). */
function rangesInExtras(x, what) {
  for (const f of x.extras.fields) {
    const mins = [], maxs = [];
    for (const a of f.attributes) {
      const att = x.attributes[a === 'NORMAL' ? 'normal' : a === 'TEXCOORD_0' ? 'uv' : a.toLowerCase()];
      for (let k = 0; k < att.itemSize; k++) {
        const c = att.values.filter((_, i) => i % att.itemSize === k);
        mins.push(Math.min(...c));
        maxs.push(Math.max(...c));
      }
    }
    const same = (a, b) => a.length === b.length && a.every((v, i) => Math.fround(v) === b[i]); // -0 === 0
    assert.ok(same(f.min, mins) && same(f.max, maxs),
      `${what}: ${f.name}'s range in extras ${f.min}..${f.max}, loaded ${mins}..${maxs}`);
  }
}

test('KHR_draco_mesh_compression: GLTFLoader + DRACOLoader in Chromium load every field, within the quantization step', async (t) => {
  if (!existsSync(meshd)) return t.skip(`no meshd binary at ${meshd}`);
  const spot = path.join(root, '..', 'shared', 'meshes', 'spot.obj'); // texture seams; beside the checkout
  const inputs = [['octahedron', path.join(root, 'tests/data/octahedron.obj')], ['pyramid', path.join(root, 'tests/data/pyramid_uv.obj')]];
  if (existsSync(spot)) inputs.push(['spot', spot]);
  const files = [];
  for (const [name, input] of inputs) {
    for (const [tag, flags] of [['plain', []], ['draco', ['--draco-gltf', 'true']]]) {
      const out = path.join(tmp, `${name}-${tag}.glb`);
      execFileSync(meshd, ['process', 'curvature', input, out, ...flags], { stdio: 'pipe' });
      const report = await validate(out);
      if (tag === 'draco')
        assert.ok(report.issues.messages.some((m) => m.code === 'UNSUPPORTED_EXTENSION'), 'the validator sees the extension');
      files.push(`${name}-${tag}.glb`);
    }
  }
  const gltfFile = 'octahedron-draco.gltf'; // the .gltf container: the Draco bytes in its data: URI
  execFileSync(meshd, ['process', 'curvature', inputs[0][1], path.join(tmp, gltfFile), '--draco-gltf', 'true'], { stdio: 'pipe' });
  await validate(path.join(tmp, gltfFile));
  files.push(gltfFile);

  const loaded = await loadInChromium(files);
  if (!loaded) return t.skip(`no Chromium at ${CHROMIUM} or no playwright-core`);
  const step = 1 / ((1 << 14) - 1); // draco_qp 14, over each attribute's range
  for (const [name] of inputs) {
    const plain = loaded[`${name}-plain.glb`], draco = loaded[`${name}-draco.glb`];
    assert.equal(draco.indices, plain.indices, `${name}: indices`);
    // the same points, but where edgebreaker splits a vertex whose faces do not form one fan
    // (spot's texture seams leave 4 such points)
    const count = (x) => x.attributes.position.count;
    if (name === 'spot') assert.ok(count(draco) >= count(plain) && count(draco) < 1.01 * count(plain), `${name}: points`);
    else assert.equal(count(draco), count(plain), `${name}: points`);
    const names = (x) => x.extras.fields.map((f) => [f.name, f.dims, f.attributes, f.nonfinite]);
    assert.deepEqual(names(draco), names(plain), `${name}: the fields in extras`);
    for (const x of [plain, draco]) rangesInExtras(x, name);
    sameValues(plain, draco, (attr, span, largest) => {
      if (attr === 'normal') return 2e-3; // octahedral, 14 bits
      if (attr === 'uv' || attr === '_is_boundary') return 0; // texcoords and integers: exact
      return 0.51 * step * span + 1e-7 * Math.max(1, largest); // half a step, and float32
    }, name);
  }
  sameValues(loaded['octahedron-draco.glb'], loaded[gltfFile], () => 0, '.gltf against .glb');
});
