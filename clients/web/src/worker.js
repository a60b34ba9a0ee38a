// The mesh loader, off the page's thread: download a mesh as binary PLY, parse it into
// typed arrays, add vertex normals when the mesh has none, and hand the arrays over
// (transferred, not copied).
import { parsePly, vertexNormals } from './ply.js';

self.onmessage = async (ev) => {
  const { id, url, token, fields } = ev.data;
  try {
    const headers = token ? { Authorization: `Bearer ${token}` } : {};
    const r = await fetch(url, { headers });
    if (!r.ok) {
      let detail = `${r.status} ${r.statusText}`;
      try { const p = await r.json(); detail = p.detail || p.title || detail; } catch { /* not JSON */ }
      throw new Error(detail);
    }
    const total = Number(r.headers.get('Content-Length')) || 0;
    let buffer;
    if (r.body && total) {
      // read into one buffer, reporting progress
      const bytes = new Uint8Array(total);
      const reader = r.body.getReader();
      let got = 0, last = 0;
      for (;;) {
        const { done, value } = await reader.read();
        if (done) break;
        bytes.set(value, got);
        got += value.length;
        if (got - last > (1 << 20)) { last = got; self.postMessage({ id, progress: got / total }); }
      }
      buffer = bytes.buffer;
    } else {
      buffer = await r.arrayBuffer();
    }
    self.postMessage({ id, progress: 1, stage: 'parsing' });
    const t0 = performance.now();
    const mesh = parsePly(buffer, fields || []);
    let normal = mesh.fields.find((f) => f.name === 'normal' && f.dims === 3);
    mesh.normals = normal ? normal.data : vertexNormals(mesh.positions, mesh.index);
    mesh.bytes = buffer.byteLength;
    mesh.parseMs = performance.now() - t0;
    const transfer = [mesh.positions.buffer, mesh.index.buffer];
    if (!normal) transfer.push(mesh.normals.buffer);
    for (const f of mesh.fields) if (!transfer.includes(f.data.buffer)) transfer.push(f.data.buffer);
    self.postMessage({ id, mesh }, transfer);
  } catch (e) {
    self.postMessage({ id, error: e.message || String(e) });
  }
};
