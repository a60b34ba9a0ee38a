// meshd's glTF output as the web reads it: every file through the Khronos glTF-Validator
// (npm gltf-validator: zero errors, zero warnings) and through three.js's GLTFLoader, which
// must find every field of the mesh as a custom attribute, named in the mesh's extras.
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
