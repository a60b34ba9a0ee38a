// Interop: a meshd format=drc result read with the npm draco3d decoder, the one web
// frontends use (three.js's DRACOLoader wraps it), and nothing of meshd's own code.
//
// It starts a daemon ($MESHD, else ../../build/meshd; skipped when there is none), runs
// curvature through POST /v1/process with format=drc and with format=json, and checks that
// every field of the job's result is found by name (attribute metadata entry "name") and by
// the Draco unique id the job lists in result.draco_attributes (what DRACOLoader's
// attributeIDs takes), that the ids agree, and that every point's values are the JSON
// result's values of the vertex its vertex_id names: exact for integer fields and the
// vertex ids, within one quantization step for positions and float fields, within the
// octahedral error for normals. Also a draco_encoder file (../shared/meshes/spot.drc,
// skipped when absent) through curvature with its texture coordinates.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { existsSync, readFileSync } from 'node:fs';
import net from 'node:net';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import draco3d from 'draco3d';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..', '..');
const meshd = process.env.MESHD ? path.resolve(root, process.env.MESHD) : path.join(root, 'build', 'meshd');
const shared = process.env.MESHD_SHARED_MESHES ?? path.resolve(root, '..', 'shared', 'meshes');
const QP = 12;

let daemon = null;
let base = null;
let M = null;

function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

before(async () => {
  M = await draco3d.createDecoderModule({});
  if (!existsSync(meshd)) return;
  const port = await freePort();
  base = `http://127.0.0.1:${port}`;
  daemon = spawn(meshd, ['serve', '--listen', `127.0.0.1:${port}`, '--workers', '2'], { stdio: 'ignore' });
  for (let i = 0; i < 100; i++) {
    try {
      if ((await fetch(`${base}/v1/health`)).ok) return;
    } catch { /* not up yet */ }
    await new Promise((r) => setTimeout(r, 50));
  }
  throw new Error('the daemon did not start');
});

after(async () => {
  if (!daemon) return;
  const done = new Promise((r) => daemon.once('exit', r));
  daemon.kill('SIGTERM');
  await done;
});

/** A UV sphere (radius 2, open at nothing: poles joined) as OBJ text. */
function sphereObj(n = 16) {
  const v = ['v 0 0 2'];
  for (let i = 1; i < n; i++) {
    const th = (Math.PI * i) / n;
    for (let j = 0; j < 2 * n; j++) {
      const ph = (Math.PI * j) / n;
      v.push(`v ${2 * Math.sin(th) * Math.cos(ph)} ${2 * Math.sin(th) * Math.sin(ph)} ${2 * Math.cos(th)}`);
    }
  }
  v.push('v 0 0 -2');
  const ring = (i, j) => 2 + (i - 1) * 2 * n + (j % (2 * n));
  const last = 2 + (n - 1) * 2 * n;
  const f = [];
  for (let j = 0; j < 2 * n; j++) {
    f.push(`f 1 ${ring(1, j)} ${ring(1, j + 1)}`, `f ${last} ${ring(n - 1, j + 1)} ${ring(n - 1, j)}`);
  }
  for (let i = 1; i < n - 1; i++) {
    for (let j = 0; j < 2 * n; j++) {
      f.push(`f ${ring(i, j)} ${ring(i + 1, j)} ${ring(i + 1, j + 1)}`, `f ${ring(i, j)} ${ring(i + 1, j + 1)} ${ring(i, j + 1)}`);
    }
  }
  return [...v, ...f].join('\n') + '\n';
}

async function processAs(body, contentType, format, extra = '') {
  const r = await fetch(`${base}/v1/process?operation=curvature&format=${format}${extra}`, {
    method: 'POST', body, headers: { 'Content-Type': contentType },
  });
  assert.equal(r.status, 200, await r.clone().text());
  const job = await (await fetch(`${base}/v1/jobs/${r.headers.get('x-meshd-job')}`)).json();
  return { bytes: new Uint8Array(await r.arrayBuffer()), job, type: r.headers.get('content-type') };
}

/** Every point's values of one attribute, as floats (draco3d converts any stored type). */
function floats(decoder, mesh, att) {
  const n = mesh.num_points() * att.num_components();
  const ptr = M._malloc(n * 4);
  try {
    assert.ok(decoder.GetAttributeDataArrayForAllPoints(mesh, att, M.DT_FLOAT32, n * 4, ptr));
    return new Float32Array(M.HEAPF32.buffer, ptr, n).slice();
  } finally {
    M._free(ptr);
  }
}

/** Decode as a frontend would and check every field against the JSON result. */
function checkAgainstJson(bytes, job, ref) {
  const decoder = new M.Decoder();
  const mesh = new M.Mesh();
  const querier = new M.MetadataQuerier();
  try {
    const arr = new Int8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    const buffer = new M.DecoderBuffer();
    buffer.Init(arr, arr.byteLength);
    assert.equal(decoder.GetEncodedGeometryType(buffer), M.TRIANGULAR_MESH);
    M.destroy(buffer);
    const status = decoder.DecodeArrayToMesh(arr, arr.byteLength, mesh);
    assert.ok(status.ok(), status.error_msg());
    assert.equal(mesh.num_faces(), ref.face_count);
    const ids = job.result.draco_attributes;
    assert.deepEqual(Object.keys(ids), ['position', ...(ids.texcoord !== undefined ? ['texcoord'] : []),
      ...job.result.fields, 'vertex_id']);

    // every attribute: by name (metadata) and by the job's unique id, the same one
    const byName = {};
    for (const name of Object.keys(ids)) {
      const id = decoder.GetAttributeIdByMetadataEntry(mesh, 'name', name);
      assert.ok(id >= 0, `attribute ${name} found by its metadata name`);
      const att = decoder.GetAttribute(mesh, id);
      assert.equal(att.unique_id(), ids[name], `${name}: unique id ${att.unique_id()} = the job's ${ids[name]}`);
      const same = decoder.GetAttributeByUniqueId(mesh, ids[name]);
      assert.equal(same.num_components(), att.num_components());
      const md = decoder.GetAttributeMetadata(mesh, id);
      assert.equal(querier.GetStringEntry(md, 'name'), name);
      byName[name] = { att, data: floats(decoder, mesh, att), dims: att.num_components() };
    }
    // three.js's default lookup by type finds the positions too
    assert.equal(decoder.GetAttributeId(mesh, M.POSITION), ids.position);

    const points = mesh.num_points();
    const vid = byName.vertex_id.data;
    const nv = ref.vertex_count;
    const seen = new Uint8Array(nv);
    for (let p = 0; p < points; p++) {
      assert.ok(Number.isInteger(vid[p]) && vid[p] >= 0 && vid[p] < nv, `vertex_id of point ${p}: ${vid[p]}`);
      seen[vid[p]] = 1;
    }
    assert.equal(seen.reduce((a, b) => a + b, 0), nv, 'every vertex has a point');

    const step = (x, dims) => {
      let r = 0;
      for (let d = 0; d < dims; d++) {
        let lo = Infinity; let hi = -Infinity;
        for (let i = d; i < x.length; i += dims) { lo = Math.min(lo, x[i]); hi = Math.max(hi, x[i]); }
        r = Math.max(r, hi - lo);
      }
      return (r / ((1 << QP) - 1)) * 1.01 + 1e-6 * (r + 1);
    };
    const compare = (name, got, want, dims, tol) => {
      for (let p = 0; p < points; p++) {
        for (let k = 0; k < dims; k++) {
          const g = got[p * dims + k]; const w = want[vid[p] * dims + k];
          if (!(Math.abs(g - w) <= tol)) assert.fail(`${name}[point ${p} = vertex ${vid[p]}][${k}] = ${g}, JSON ${w} (tol ${tol})`);
        }
      }
    };
    compare('position', byName.position.data, ref.vertices, 3, step(ref.vertices, 3));
    for (const name of job.result.fields) {
      const { dims, data } = ref.fields[name];
      assert.equal(byName[name].dims, dims, `${name} dims`);
      const exact = data.every((x) => Number.isInteger(x));
      const tol = exact ? 0 : name === 'normal' ? 2e-3 : step(data, dims);
      compare(name, byName[name].data, data, dims, tol);
      if (exact) assert.equal(byName[name].att.data_type(), M.DT_INT32, `${name} is stored exactly as int32`);
    }
    return { points, byName };
  } finally {
    M.destroy(querier);
    M.destroy(mesh);
    M.destroy(decoder);
  }
}

test('a curvature result in Draco carries every field, found by name and by id', async (t) => {
  if (!daemon) return t.skip(`no meshd binary at ${meshd}`);
  const obj = sphereObj();
  const drc = await processAs(obj, 'model/obj', 'drc', `&draco_qp=${QP}`);
  assert.equal(drc.type, 'application/x-draco');
  const json = await processAs(obj, 'model/obj', 'json');
  const ref = JSON.parse(new TextDecoder().decode(json.bytes));
  assert.deepEqual(drc.job.result.fields, json.job.result.fields);
  for (const f of ['normal', 'mean_curvature', 'gaussian_curvature', 'k_min', 'k_max', 'dir_min', 'dir_max', 'is_boundary', 'vertex_area']) {
    assert.ok(drc.job.result.fields.includes(f), `field ${f}`);
  }
  const { byName } = checkAgainstJson(drc.bytes, drc.job, ref);
  // a sphere of radius 2: H = 1/2 at every point, to the fit's accuracy
  const h = byName.mean_curvature.data;
  assert.ok(h.every((x) => Math.abs(x - 0.5) < 0.05), 'mean curvature of a sphere of radius 2');
});

test('a draco_encoder file goes through curvature and comes back with its texcoords', async (t) => {
  if (!daemon) return t.skip(`no meshd binary at ${meshd}`);
  const spot = path.join(shared, 'spot.drc');
  if (!existsSync(spot)) return t.skip(`${spot} not found (../shared/meshes is absent)`);
  const body = readFileSync(spot);
  const drc = await processAs(body, 'application/x-draco', 'drc', `&draco_qp=${QP}`);
  const json = await processAs(body, 'application/x-draco', 'json');
  const ref = JSON.parse(new TextDecoder().decode(json.bytes));
  assert.equal(ref.vertex_count, 2930);
  assert.equal(drc.job.result.draco_attributes.texcoord, 1);
  const { byName, points } = checkAgainstJson(drc.bytes, drc.job, ref);
  assert.ok(points >= ref.vertex_count, 'points split at texture seams, never merged');
  assert.equal(byName.texcoord.dims, 2);
});

test('a field with an outlier keeps its ordinary values at the default quantization', async (t) => {
  // issue 19: a capped angle_distortion of 1e12 on one degenerate uv triangle put the other
  // 25,901 values of face.drc's result on 4 quantization levels: such a field is exact now
  if (!daemon) return t.skip(`no meshd binary at ${meshd}`);
  const n = 40;
  const verts = [];
  for (let i = 0; i < n * n; i++) {
    const q = i === 7 ? 1e12 : 1 + 0.001 * i;
    verts.push(`${i % n} ${Math.floor(i / n)} 0 ${q}`);
  }
  const faces = [];
  for (let y = 0; y + 1 < n; y++) {
    for (let x = 0; x + 1 < n; x++) {
      const a = y * n + x;
      faces.push(`3 ${a} ${a + 1} ${a + n + 1}`, `3 ${a} ${a + n + 1} ${a + n}`);
    }
  }
  const ply = ['ply', 'format ascii 1.0', `element vertex ${n * n}`, 'property float x', 'property float y',
    'property float z', 'property float q', `element face ${faces.length}`,
    'property list uchar int vertex_indices', 'end_header', ...verts, ...faces].join('\n') + '\n';
  const up = await fetch(`${base}/v1/meshes`, { method: 'POST', body: ply, headers: { 'Content-Type': 'application/x-ply' } });
  assert.equal(up.status, 201, await up.clone().text());
  const { id } = await up.json();
  const r = await fetch(`${base}/v1/meshes/${id}/data?format=drc`);
  assert.equal(r.status, 200);
  const bytes = new Int8Array(await r.arrayBuffer());
  const decoder = new M.Decoder();
  const mesh = new M.Mesh();
  try {
    assert.ok(decoder.DecodeArrayToMesh(bytes, bytes.byteLength, mesh).ok());
    const q = floats(decoder, mesh, decoder.GetAttribute(mesh, decoder.GetAttributeIdByMetadataEntry(mesh, 'name', 'q')));
    const vid = floats(decoder, mesh, decoder.GetAttribute(mesh, decoder.GetAttributeIdByMetadataEntry(mesh, 'name', 'vertex_id')));
    for (let p = 0; p < mesh.num_points(); p++) {
      const want = vid[p] === 7 ? 1e12 : 1 + 0.001 * vid[p];
      assert.ok(Math.abs(q[p] - want) <= 1e-6 * want, `q of vertex ${vid[p]}: ${q[p]}, want ${want}`);
    }
    assert.equal(new Set(q).size, n * n, 'every value distinct');
  } finally {
    M.destroy(mesh);
    M.destroy(decoder);
  }
});

test('a corrupt Draco upload is a 400 problem naming Draco', async (t) => {
  if (!daemon) return t.skip(`no meshd binary at ${meshd}`);
  const { bytes } = await processAs(sphereObj(6), 'model/obj', 'drc');
  const r = await fetch(`${base}/v1/meshes`, {
    method: 'POST', body: bytes.slice(0, bytes.length >> 1), headers: { 'Content-Type': 'application/x-draco' },
  });
  assert.equal(r.status, 400);
  const p = await r.json();
  assert.equal(p.type, 'urn:meshd:problem:invalid-mesh');
  assert.match(p.detail, /^Draco: /);
  // and the draco3d decoder agrees that the file is broken
  const decoder = new M.Decoder();
  const mesh = new M.Mesh();
  const half = new Int8Array(bytes.buffer, 0, bytes.length >> 1);
  assert.equal(decoder.DecodeArrayToMesh(half, half.byteLength, mesh).ok(), false);
  M.destroy(mesh);
  M.destroy(decoder);
});
