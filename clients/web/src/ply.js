// Binary PLY (as `GET /v1/meshes/{id}/data?format=ply` writes it) straight into typed
// arrays: positions (Float32Array, 3 per vertex), triangle indices (Uint32Array), and one
// Float32Array per vertex field. No per-vertex objects, so a million vertices parse in a
// few hundred milliseconds (in the worker, off the page's thread).

const TYPES = {
  char: [1, 'getInt8'], int8: [1, 'getInt8'],
  uchar: [1, 'getUint8'], uint8: [1, 'getUint8'],
  short: [2, 'getInt16'], int16: [2, 'getInt16'],
  ushort: [2, 'getUint16'], uint16: [2, 'getUint16'],
  int: [4, 'getInt32'], int32: [4, 'getInt32'],
  uint: [4, 'getUint32'], uint32: [4, 'getUint32'],
  float: [4, 'getFloat32'], float32: [4, 'getFloat32'],
  double: [8, 'getFloat64'], float64: [8, 'getFloat64'],
};

function type(name) {
  const t = TYPES[name];
  if (!t) throw new Error(`PLY: unknown property type '${name}'`);
  return { size: t[0], get: t[1] };
}

function parseHeader(bytes) {
  // the header is ASCII and ends with "end_header\n"
  const limit = Math.min(bytes.length, 1 << 16);
  let text = '';
  for (let i = 0; i < limit; i++) text += String.fromCharCode(bytes[i]);
  const end = text.indexOf('end_header');
  if (!text.startsWith('ply') || end < 0) throw new Error('not a PLY file');
  let body = text.indexOf('\n', end) + 1;
  const elements = [];
  let format = null;
  for (const line of text.slice(0, end).split(/\r?\n/)) {
    const w = line.trim().split(/\s+/);
    if (w[0] === 'format') format = w[1];
    else if (w[0] === 'element') elements.push({ name: w[1], count: Number(w[2]), props: [] });
    else if (w[0] === 'property') {
      const el = elements[elements.length - 1];
      if (w[1] === 'list') el.props.push({ name: w[4], list: true, count: type(w[2]), item: type(w[3]) });
      else el.props.push({ name: w[2], list: false, item: type(w[1]) });
    }
  }
  if (format !== 'binary_little_endian' && format !== 'binary_big_endian')
    throw new Error(`PLY: format '${format}' is not supported here (binary only)`);
  return { format, elements, body };
}

// Group the vertex properties into fields: nx ny nz is `normal`, s t the `uv` field (the
// names the daemon writes it as), name_0..name_k one field of k+1 dims (a name the daemon
// lists as a field stays a scalar field).
function groupFields(names, known) {
  const fields = [];
  const byName = new Map();
  for (const n of names) {
    if (n === 'x' || n === 'y' || n === 'z') continue;
    let base = n, comp = 0;
    const m = /^(.*)_(\d+)$/.exec(n);
    if (n === 'nx' || n === 'ny' || n === 'nz') { base = 'normal'; comp = 'xyz'.indexOf(n[1]); }
    else if ((n === 's' || n === 't') && !known.has(n)) { base = 'uv'; comp = n === 's' ? 0 : 1; }
    else if (m && !known.has(n)) { base = m[1]; comp = Number(m[2]); }
    let f = byName.get(base);
    if (!f) { f = { name: base, props: [] }; byName.set(base, f); fields.push(f); }
    f.props[comp] = n;
  }
  return fields.filter((f) => f.props.every(Boolean));
}

// -> {vertexCount, faceCount, positions, index, fields: [{name, dims, data, min, max}]}
export function parsePly(buffer, knownFields = []) {
  const bytes = new Uint8Array(buffer);
  const { format, elements, body } = parseHeader(bytes);
  const le = format === 'binary_little_endian';
  const dv = new DataView(buffer);
  let off = body;
  let positions = null, index = null, vertexCount = 0, faceCount = 0;
  const columns = new Map();
  let fields = [];
  for (const el of elements) {
    if (el.name === 'vertex' && !el.props.some((p) => p.list)) {
      vertexCount = el.count;
      const n = el.count;
      const offsets = [];
      let stride = 0;
      for (const p of el.props) { offsets.push(stride); stride += p.item.size; }
      if (off + stride * n > bytes.length) throw new Error('PLY: truncated vertex data');
      positions = new Float32Array(3 * n);
      el.props.forEach((p, k) => {
        const axis = ['x', 'y', 'z'].indexOf(p.name);
        const get = dv[p.item.get].bind(dv);
        let o = off + offsets[k];
        if (axis >= 0) {
          for (let i = 0; i < n; i++, o += stride) positions[3 * i + axis] = get(o, le);
        } else {
          const col = new Float32Array(n);
          for (let i = 0; i < n; i++, o += stride) col[i] = get(o, le);
          columns.set(p.name, col);
        }
      });
      off += stride * n;
      fields = groupFields(el.props.map((p) => p.name), new Set(knownFields));
    } else if (el.name === 'face') {
      faceCount = el.count;
      let tris = new Uint32Array(3 * el.count);
      let t = 0;
      for (let f = 0; f < el.count; f++) {
        for (const p of el.props) {
          if (!p.list) { off += p.item.size; continue; }
          const c = dv[p.count.get](off, le);
          off += p.count.size;
          if (p.name !== 'vertex_indices' && p.name !== 'vertex_index') { off += c * p.item.size; continue; }
          const get = p.item.get;
          const a = dv[get](off, le);
          for (let k = 2; k < c; k++) {
            if (t + 3 > tris.length) {
              const grown = new Uint32Array(tris.length * 2);
              grown.set(tris);
              tris = grown;
            }
            tris[t++] = a;
            tris[t++] = dv[get](off + (k - 1) * p.item.size, le);
            tris[t++] = dv[get](off + k * p.item.size, le);
          }
          off += c * p.item.size;
        }
      }
      index = t === tris.length ? tris : tris.slice(0, t);
      faceCount = t / 3;
    } else {
      throw new Error(`PLY: unexpected element '${el.name}'`);
    }
  }
  if (!positions || !index) throw new Error('PLY: no vertices or no faces');
  const out = fields.map((f) => {
    const dims = f.props.length;
    let data;
    if (dims === 1) data = columns.get(f.props[0]);
    else {
      data = new Float32Array(dims * vertexCount);
      f.props.forEach((name, c) => {
        const col = columns.get(name);
        for (let i = 0; i < vertexCount; i++) data[dims * i + c] = col[i];
      });
    }
    return { name: f.name, dims, data, ...range(data, dims) };
  });
  return { vertexCount, faceCount, positions, index, fields: out };
}

// min/max of a scalar field, or of the length of a vector field
export function range(data, dims) {
  let min = Infinity, max = -Infinity;
  const n = data.length / dims;
  for (let i = 0; i < n; i++) {
    let v;
    if (dims === 1) v = data[i];
    else {
      let s = 0;
      for (let c = 0; c < dims; c++) s += data[dims * i + c] ** 2;
      v = Math.sqrt(s);
    }
    if (v < min) min = v;
    if (v > max) max = v;
  }
  return { min, max };
}

// Area-weighted vertex normals (unnormalized face cross products summed, then normalized).
export function vertexNormals(positions, index) {
  const nrm = new Float32Array(positions.length);
  const p = positions;
  for (let t = 0; t < index.length; t += 3) {
    const a = 3 * index[t], b = 3 * index[t + 1], c = 3 * index[t + 2];
    const ux = p[b] - p[a], uy = p[b + 1] - p[a + 1], uz = p[b + 2] - p[a + 2];
    const vx = p[c] - p[a], vy = p[c + 1] - p[a + 1], vz = p[c + 2] - p[a + 2];
    const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    nrm[a] += nx; nrm[a + 1] += ny; nrm[a + 2] += nz;
    nrm[b] += nx; nrm[b + 1] += ny; nrm[b + 2] += nz;
    nrm[c] += nx; nrm[c + 1] += ny; nrm[c + 2] += nz;
  }
  for (let i = 0; i < nrm.length; i += 3) {
    const l = Math.hypot(nrm[i], nrm[i + 1], nrm[i + 2]) || 1;
    nrm[i] /= l; nrm[i + 1] /= l; nrm[i + 2] /= l;
  }
  return nrm;
}
