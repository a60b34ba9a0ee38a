// meshd's web viewer: upload a mesh, run an operation from a form generated from
// GET /v1/operations, follow the job, and look at the result (colour maps of its fields,
// reflection lines, iso-lines, before/after, a simplified mesh beside its input,
// wireframe, uv layout), its stats, and download it.
// Meshes travel as binary PLY and stay typed arrays from the network to the GPU buffers.
import { Viewer } from './viewer.js';
import { scaleFor, colorize, drawBar, fmt, scalarAt } from './colormap.js';
import { vertexNormals } from './ply.js';

const $ = (id) => document.getElementById(id);
// the downloads: a button each, its query, the file's extension
const DOWNLOADS = [
  { id: 'obj', label: 'OBJ', query: 'format=obj', ext: 'obj' },
  { id: 'ply', label: 'PLY', query: 'format=ply', ext: 'ply' },
  { id: 'json', label: 'JSON', query: 'format=json', ext: 'json' },
  { id: 'drc', label: 'DRC', query: 'format=drc', ext: 'drc' },
  { id: 'glb', label: 'GLB', query: 'format=glb', ext: 'glb' },
  { id: 'glb-draco', label: 'GLB · Draco', query: 'format=glb&draco_gltf=true', ext: 'glb',
    title: 'glTF with KHR_draco_mesh_compression (loaders need a Draco decoder)' },
];
const UPLOAD_TYPES = { obj: 'model/obj', ply: 'application/x-ply', drc: 'application/x-draco' };
// fields that are not worth a colour map (unit vectors), and the preferred first field
const NOT_COLOURED = /^(normal|dir_min|dir_max)$/;
const PREFERRED = ['distance', 'mean_curvature', 'angle_distortion', 'displacement', 'importance'];
// fields whose level sets are the point of looking (iso-lines on from the start)
const LEVEL_SETS = /^distance$/;

const state = {
  token: localStorage.getItem('meshd-token') || '',
  operations: [],
  input: null,      // {id, name, facts}
  inputMesh: null,  // {id, mesh}: the input loaded to stand beside a result
  job: null,        // the finished job shown
  mesh: null,       // the loaded mesh shown ({positions, index, normals, fields})
  fields: [],       // fields offered in the colour map select
  steps: [],        // a pipeline's first steps, {operation, params}: the form's operation runs last
  polling: null,
  stream: null, // the AbortController of the job's event stream
};

function setState(s) { document.body.dataset.state = s; }

// -- errors --------------------------------------------------------------------------
function showError(title, detail) {
  $('error-title').textContent = title;
  $('error-detail').textContent = detail || '';
  $('error').hidden = false;
  setState('error');
}
function clearError() { $('error').hidden = true; }
$('error-close').onclick = clearError;

function busy(text) {
  $('busy').hidden = !text;
  $('busy').textContent = text || '';
}

// -- the API -------------------------------------------------------------------------
class ApiError extends Error {
  constructor(message, status, problem) { super(message); this.status = status; this.problem = problem; }
}

// API paths resolve against the page, so the viewer works behind a reverse proxy that
// serves the daemon under a path prefix (https://host/meshd/ -> the daemon's /)
const apiUrl = (path) => new URL(path.replace(/^\//, ''), document.baseURI).href;

async function api(method, path, { body, type } = {}) {
  const headers = {};
  if (state.token) headers.Authorization = `Bearer ${state.token}`;
  if (type) headers['Content-Type'] = type;
  let r;
  try {
    r = await fetch(apiUrl(path), { method, headers, body });
  } catch (e) {
    throw new ApiError(`cannot reach the daemon (${e.message})`, 0, null);
  }
  if (!r.ok) {
    let problem = null;
    try { problem = await r.json(); } catch { /* not a problem body */ }
    const detail = (problem && (problem.detail || problem.title)) || `${r.status} ${r.statusText}`;
    throw new ApiError(detail, r.status, problem);
  }
  return r;
}
const getJson = async (path) => (await api('GET', path)).json();

function problemTitle(e, what) {
  const slug = e.problem && e.problem.type ? e.problem.type.split(':').pop() : '';
  return `${what}${e.status ? ` (${e.status}${slug ? ` ${slug}` : ''})` : ''}`;
}

// -- the mesh loader (a worker: download and parse off this thread) -------------------
const worker = new Worker('worker.js');
let loadSeq = 0;
const loads = new Map();
worker.onmessage = (ev) => {
  const { id, progress, stage, mesh, error } = ev.data;
  const l = loads.get(id);
  if (!l) return;
  if (mesh) { loads.delete(id); l.resolve(mesh); }
  else if (error) { loads.delete(id); l.reject(new Error(error)); }
  else l.progress(progress, stage);
};
function loadMesh(meshId, fields, label) {
  const id = ++loadSeq;
  busy(`${label}: downloading…`);
  return new Promise((resolve, reject) => {
    loads.set(id, {
      resolve, reject,
      progress: (p, stage) => busy(stage ? `${label}: ${stage}…` : `${label}: downloading ${Math.round(p * 100)} %`),
    });
    worker.postMessage({ id, url: apiUrl(`/v1/meshes/${meshId}/data?format=ply`), token: state.token, fields });
  }).finally(() => busy(''));
}

// -- the view -------------------------------------------------------------------------
const viewer = new Viewer($('canvas'));

function fieldLabel(f) { return f.dims === 1 ? f.name : `${f.name} |v|`; }

function showMesh(mesh, { job = null } = {}) {
  const t0 = performance.now();
  state.mesh = mesh;
  $('hint').hidden = true;
  viewer.setMesh(mesh);
  state.fields = mesh.fields.filter((f) => !NOT_COLOURED.test(f.name) && !(f.name === 'uv' && f.dims === 2));
  const sel = $('field');
  sel.replaceChildren(...state.fields.map((f, i) => new Option(fieldLabel(f), String(i))));
  let first = 0;
  for (const name of PREFERRED) {
    const k = state.fields.findIndex((f) => f.name === name);
    if (k >= 0) { first = k; break; }
  }
  sel.value = String(first);
  sel.disabled = state.fields.length === 0;

  const uv = mesh.fields.find((f) => f.name === 'uv' && f.dims === 2);
  viewer.setUv(uv ? uv.data : null);
  $('uv-toggle').hidden = !uv;
  $('uvlayout').checked = false;
  $('shading').querySelector('option[value=checker]').disabled = !uv;

  const disp = mesh.fields.find((f) => f.name === 'displacement' && f.dims === 3);
  if (disp) {
    const before = new Float32Array(mesh.positions.length);
    for (let i = 0; i < before.length; i++) before[i] = mesh.positions[i] - disp.data[i];
    viewer.setBefore(before, vertexNormals(before, mesh.index));
  }
  $('before-toggle').hidden = !disp;
  $('before').checked = false;

  $('shading').value = uv ? 'checker' : state.fields.length ? 'field' : 'plain';
  $('isolines').checked = state.fields.length > 0 && LEVEL_SETS.test(state.fields[first].name);
  $('wireframe').checked = false;
  $('beside-toggle').hidden = true;
  $('beside').checked = false;
  $('view-panel').hidden = false;
  applyShading();
  // what the load cost, for the test and the curious (window.meshd.timings)
  window.meshd.timings = { bytes: mesh.bytes, parse_ms: mesh.parseMs, show_ms: performance.now() - t0 };
  setState(job ? 'rendered' : 'ready');
}

function applyField() {
  const f = state.fields[Number($('field').value)];
  const legend = $('legend');
  if (!f || $('shading').value !== 'field') { legend.hidden = true; viewer.setIsolines(null, 0); return; }
  const scale = scaleFor(f, $('range').value === 'robust');
  viewer.setColors(colorize(f, scale, new Float32Array((f.data.length / f.dims) * 3)));
  if ($('isolines').checked) {
    const n = f.data.length / f.dims, t = new Float32Array(n), inv = 1 / (scale.hi - scale.lo);
    for (let i = 0; i < n; i++) t[i] = Math.min(Math.max((scalarAt(f.data, f.dims, i) - scale.lo) * inv, 0), 1);
    viewer.setIsolines(t, Number($('stripes').value));
  } else {
    viewer.setIsolines(null, 0);
  }
  drawBar($('legend-bar'), scale.map);
  $('legend-field').textContent = fieldLabel(f) + (scale.diverging ? ' (diverging, 0 at white)' : '');
  $('legend-lo').textContent = fmt(scale.lo);
  $('legend-hi').textContent = fmt(scale.hi);
  $('legend-mid').textContent = scale.diverging ? '0' : fmt((scale.lo + scale.hi) / 2);
  for (const [id, v] of [['legend-data-min', f.min], ['legend-data-max', f.max]]) {
    $(id).textContent = fmt(v);
    $(id).dataset.value = String(v);
  }
  const clamped = f.min < scale.lo || f.max > scale.hi;
  $('legend-clamp').textContent = clamped ? '(colours clamped to the bar)' : '';
  legend.dataset.field = f.name;
  legend.hidden = false;
}

function applyShading() {
  const mode = $('shading').value;
  viewer.setMode(mode);
  $('field').disabled = mode !== 'field' || state.fields.length === 0;
  $('range').disabled = mode !== 'field';
  $('isolines').disabled = mode !== 'field' || state.fields.length === 0;
  $('stripes').disabled = mode !== 'zebra' && !(mode === 'field' && $('isolines').checked);
  applyField();
}

$('shading').onchange = applyShading;
$('field').onchange = applyField;
$('range').onchange = applyField;
$('stripes').oninput = () => {
  viewer.setStripes(Number($('stripes').value));
  if ($('isolines').checked) applyField();
};
$('isolines').onchange = applyShading;
$('beside').onchange = () => showInputBeside($('beside').checked);
$('wireframe').onchange = () => viewer.setWireframe($('wireframe').checked);
$('before').onchange = () => {
  $('uvlayout').checked = false;
  viewer.setShape($('before').checked ? 'before' : 'after');
};
$('uvlayout').onchange = () => {
  $('before').checked = false;
  viewer.setShape($('uvlayout').checked ? 'uv' : 'after');
};

// -- stats and downloads --------------------------------------------------------------
// The stats of the job: one table, and for a pipeline each step's under its name.
function showStats(stats, steps) {
  const heading = (text) => {
    const tr = document.createElement('tr');
    const th = document.createElement('th');
    th.colSpan = 2;
    th.textContent = text;
    tr.append(th);
    return tr;
  };
  if (steps && steps.length > 1) {
    const rows = steps.flatMap((st, i) => [heading(`${i + 1} · ${st.operation}`), ...statRows(st.stats)]);
    $('stats').replaceChildren(...rows);
    $('stats-panel').hidden = false;
    return;
  }
  const rows = statRows(stats);
  $('stats').replaceChildren(...rows);
  $('stats-panel').hidden = rows.length === 0;
}

function statRows(stats) {
  return Object.entries(stats || {}).map(([k, v]) => {
    const tr = document.createElement('tr');
    const a = document.createElement('td');
    const b = document.createElement('td');
    a.textContent = k;
    b.textContent = typeof v === 'number' ? fmt(v) : typeof v === 'object' ? JSON.stringify(v) : String(v);
    if (typeof v === 'number') b.title = String(v);
    b.dataset.key = k;
    tr.append(a, b);
    return tr;
  });
}

// The job's picture (remesh: its importance map), when it has one.
async function showPicture(job) {
  const pic = job && job.result && job.result.picture;
  const img = $('picture');
  if (img.src) URL.revokeObjectURL(img.src);
  img.removeAttribute('src');
  $('picture-panel').hidden = !pic;
  if (!pic) return;
  $('picture-name').textContent = pic.name.charAt(0).toUpperCase() + pic.name.slice(1);
  try {
    img.src = URL.createObjectURL(await (await api('GET', pic.href)).blob());
  } catch (e) {
    $('picture-panel').hidden = true;
    showError(problemTitle(e, `The ${pic.name} did not load`), e.message);
  }
}

function showDownloads(meshId, base) {
  const buttons = DOWNLOADS.map((d) => {
    const b = document.createElement('button');
    b.type = 'button';
    b.className = 'secondary';
    b.textContent = d.label;
    if (d.title) b.title = d.title;
    b.dataset.format = d.id;
    b.onclick = async () => {
      b.disabled = true;
      try {
        const r = await api('GET', `/v1/meshes/${meshId}/data?${d.query}`);
        const url = URL.createObjectURL(await r.blob());
        const a = document.createElement('a');
        a.href = url;
        a.download = `${base}${d.id === 'glb-draco' ? '-draco' : ''}.${d.ext}`;
        document.body.append(a);
        a.click();
        a.remove();
        setTimeout(() => URL.revokeObjectURL(url), 10000);
      } catch (e) {
        showError(problemTitle(e, `Download as ${d.label} failed`), e.message);
      } finally {
        b.disabled = false;
      }
    };
    return b;
  });
  $('downloads').replaceChildren(...buttons);
  $('download-panel').hidden = false;
}

// -- upload ------------------------------------------------------------------------------
async function upload(file) {
  clearError();
  const ext = (file.name.split('.').pop() || '').toLowerCase();
  setState('uploading');
  busy(`uploading ${file.name}…`);
  let facts;
  try {
    const r = await api('POST', '/v1/meshes', { body: file, type: UPLOAD_TYPES[ext] || 'application/octet-stream' });
    facts = await r.json();
  } catch (e) {
    busy('');
    showError(problemTitle(e, `Upload of ${file.name} refused`), e.message + (e.problem && e.problem.line ? ` (line ${e.problem.line})` : ''));
    return;
  }
  busy('');
  state.input = { id: facts.id, name: file.name.replace(/\.[^.]*$/, ''), facts };
  state.job = null;
  const genus = facts.genus === null || facts.genus === undefined ? '–' : facts.genus;
  $('facts').textContent = `${file.name}: ${facts.vertices.toLocaleString()} vertices, ${facts.faces.toLocaleString()} faces, `
    + `${facts.components} component${facts.components === 1 ? '' : 's'}, genus ${genus}, ${facts.boundary_loops} boundary loop${facts.boundary_loops === 1 ? '' : 's'}`;
  $('facts').dataset.mesh = facts.id;
  $('run').disabled = state.operations.length === 0;
  $('stats-panel').hidden = true;
  showPicture(null);
  showDownloads(facts.id, state.input.name);
  try {
    showMesh(await loadMesh(facts.id, facts.fields || [], file.name));
  } catch (e) {
    showError(`Cannot show ${file.name}`, e.message);
  }
}

$('drop').onkeydown = (e) => { if (e.key === 'Enter' || e.key === ' ') { e.preventDefault(); $('file').click(); } };
$('file').onchange = () => { if ($('file').files[0]) upload($('file').files[0]); $('file').value = ''; };
window.addEventListener('dragover', (e) => { e.preventDefault(); document.body.classList.add('dragging'); });
window.addEventListener('dragleave', (e) => { if (!e.relatedTarget) document.body.classList.remove('dragging'); });
window.addEventListener('drop', (e) => {
  e.preventDefault();
  document.body.classList.remove('dragging');
  const f = e.dataTransfer && e.dataTransfer.files[0];
  if (f) upload(f);
});

// -- the operation form ------------------------------------------------------------------
function paramInput(p) {
  let el;
  if (p.type === 'boolean') {
    el = document.createElement('input');
    el.type = 'checkbox';
    el.checked = Boolean(p.default);
  } else if (p.enum) {
    el = document.createElement('select');
    for (const v of p.enum) el.append(new Option(String(v), String(v)));
    el.value = String(p.default);
  } else {
    el = document.createElement('input');
    if (p.type === 'integer' || p.type === 'number') {
      el.type = 'number';
      el.step = p.type === 'integer' ? '1' : 'any';
      if (p.minimum !== undefined) el.min = String(p.minimum);
      if (p.maximum !== undefined) el.max = String(p.maximum);
    } else el.type = 'text';
    el.value = p.default === undefined || p.default === null ? '' : String(p.default);
    if (p.type === 'array') el.placeholder = p.name === 'sources' ? 'vertex indices, or double-click the mesh' : 'numbers, comma separated';
  }
  el.name = p.name;
  el.id = `param-${p.name}`;
  el.title = p.description || '';
  return el;
}

function buildForm() {
  const op = state.operations.find((o) => o.name === $('operation').value);
  const form = $('params');
  form.replaceChildren();
  if (!op) return;
  $('op-summary').textContent = op.summary || '';
  for (const p of op.params) {
    const label = document.createElement('label');
    label.htmlFor = `param-${p.name}`;
    label.textContent = p.name;
    label.title = p.description || '';
    form.append(label, paramInput(p));
  }
}
$('operation').onchange = buildForm;

function formParams(op) {
  const params = {};
  for (const p of op.params) {
    const el = $(`param-${p.name}`);
    if (p.type === 'boolean') params[p.name] = el.checked;
    else if (p.enum || p.type === 'string') params[p.name] = el.value;
    else if (p.type === 'array') {
      if (el.value.trim() === '') continue;
      const xs = el.value.split(/[\s,]+/).filter(Boolean).map(Number);
      params[p.name] = xs.every(Number.isFinite) ? xs : el.value;   // the daemon says what is wrong
    }
    else if (el.value.trim() !== '') {
      const x = Number(el.value);
      params[p.name] = Number.isFinite(x) ? x : el.value;   // let the daemon say what is wrong
    }
  }
  return params;
}

// A double-click on the mesh adds the vertex under the pointer to the form's sources.
$('canvas').ondblclick = (e) => {
  const el = $('param-sources');
  if (!el) return;
  const v = viewer.pick(e.clientX, e.clientY);
  if (v < 0) return;
  el.value = el.value.trim() ? `${el.value.trim()}, ${v}` : String(v);
};

// -- a pipeline: steps added with "+ Step" run before the form's operation, in one job ------
const MAX_STEPS = 8; // the daemon's limit

function describeParams(params) {
  return Object.entries(params).map(([k, v]) => `${k}=${Array.isArray(v) ? v.join(',') : v}`).join(' ');
}

function showSteps() {
  const items = state.steps.map((st, i) => {
    const li = document.createElement('li');
    li.textContent = `${st.operation}${Object.keys(st.params).length ? ` (${describeParams(st.params)})` : ''}`;
    const x = document.createElement('button');
    x.type = 'button';
    x.textContent = '×';
    x.title = 'remove this step';
    x.setAttribute('aria-label', `remove step ${i + 1}`);
    x.onclick = () => { state.steps.splice(i, 1); showSteps(); };
    li.append(x);
    return li;
  });
  $('steps').replaceChildren(...items);
  $('pipeline').hidden = items.length === 0;
  $('add-step').disabled = state.operations.length === 0 || state.steps.length >= MAX_STEPS - 1;
}

$('add-step').onclick = () => {
  const op = state.operations.find((o) => o.name === $('operation').value);
  if (!op || state.steps.length >= MAX_STEPS - 1) return;
  // the parameters set away from their defaults (the daemon fills in the rest)
  const all = formParams(op), params = {};
  for (const p of op.params)
    if (p.name in all && JSON.stringify(all[p.name]) !== JSON.stringify(p.default)) params[p.name] = all[p.name];
  state.steps.push({ operation: op.name, params });
  showSteps();
};

// -- jobs -----------------------------------------------------------------------------------
function showProgress(job) {
  $('job').hidden = false;
  $('progress').value = job.progress || 0;
  $('stage').textContent = `${job.status}${job.stage ? ` · ${job.stage}` : ''} · ${Math.round((job.progress || 0) * 100)} %`;
}

function endJob() {
  clearTimeout(state.polling);
  state.polling = null;
  if (state.stream) state.stream.abort();
  state.stream = null;
  $('cancel').hidden = true;
  $('run').disabled = !state.input;
}

async function runJob() {
  const op = state.operations.find((o) => o.name === $('operation').value);
  if (!op || !state.input) return;
  clearError();
  $('run').disabled = true;
  setState('running');
  let job;
  const steps = [...state.steps, { operation: op.name, params: formParams(op) }];
  const what = steps.map((st) => st.operation).join(' → ');
  const body = steps.length > 1 ? { mesh: state.input.id, steps }
    : { mesh: state.input.id, operation: op.name, params: steps[0].params };
  try {
    const r = await api('POST', '/v1/jobs', { body: JSON.stringify(body), type: 'application/json' });
    job = await r.json();
  } catch (e) {
    endJob();
    const param = e.problem && e.problem.param;
    if (param && $(`param-${param}`)) $(`param-${param}`).focus();
    showError(problemTitle(e, `${what} refused`), e.message);
    return;
  }
  $('cancel').hidden = false;
  $('cancel').onclick = () => api('DELETE', `/v1/jobs/${job.id}`).catch((e) => showError('Cancel failed', e.message));
  showProgress(job);
  const finish = async (ended) => {
    endJob();
    if (ended.status !== 'succeeded') {
      const p = ended.error || {};
      const slug = p.type ? p.type.split(':').pop() : ended.status;
      showError(`${what} ${ended.status} (${slug})`, p.detail || p.title || '');
      return;
    }
    await showResult(ended);
  };
  // the job's event stream; polling where the daemon has none (or the stream breaks)
  const ended = await followJob(job, showProgress);
  if (ended === false) return; // given up (endJob)
  if (ended) return finish(ended);
  let delay = 100;
  const poll = async () => {
    try {
      job = await getJson(`/v1/jobs/${job.id}`);
    } catch (e) {
      endJob();
      showError(problemTitle(e, 'Lost the job'), e.message);
      return;
    }
    showProgress(job);
    if (job.status === 'queued' || job.status === 'running') {
      delay = Math.min(delay * 1.3, 500);
      state.polling = setTimeout(poll, delay);
      return;
    }
    await finish(job);
  };
  state.polling = setTimeout(poll, delay);
}

/* Follow GET /v1/jobs/{id}/events (fetch, not EventSource, which cannot send the token):
 * onState per progress event; the ended job, null when there is no stream to follow, false
 * when endJob gave it up. */
async function followJob(job, onState) {
  const headers = { Accept: 'text/event-stream' };
  if (state.token) headers.Authorization = `Bearer ${state.token}`;
  state.stream = new AbortController();
  const { signal } = state.stream;
  try {
    const r = await fetch(apiUrl(`/v1/jobs/${job.id}/events`), { headers, signal });
    if (!r.ok || !r.body || !(r.headers.get('Content-Type') || '').startsWith('text/event-stream')) return null;
    const reader = r.body.getReader();
    const text = new TextDecoder();
    let buf = '';
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return null;
      buf += text.decode(value, { stream: true });
      for (let k; (k = buf.indexOf('\n\n')) >= 0; buf = buf.slice(k + 2)) {
        const lines = buf.slice(0, k).split('\n');
        const name = (lines.find((l) => l.startsWith('event:')) || '').slice(6).trim();
        const data = lines.filter((l) => l.startsWith('data:')).map((l) => l.slice(5).trim()).join('\n');
        if (!data) continue; // a keep-alive
        const ev = JSON.parse(data);
        if (name === 'end') return ev;
        onState(ev);
      }
    }
  } catch {
    return signal.aborted ? false : null;
  } finally {
    if (state.stream && state.stream.signal === signal) state.stream = null;
  }
}
$('run').onclick = runJob;

async function showResult(job) {
  setState('loading');
  state.job = job;
  window.meshd.job = job;
  showStats(job.result.stats, job.result.steps);
  showPicture(job);
  const ops = job.operation.split(','); // a pipeline's operation: its steps' names
  showDownloads(job.result.mesh, `${state.input.name}-${ops.join('-')}`);
  try {
    const t0 = performance.now();
    const mesh = await loadMesh(job.result.mesh, job.result.fields || [], `${ops.join(' → ')} result`);
    const loadMs = performance.now() - t0;
    showMesh(mesh, { job });
    window.meshd.timings.load_ms = loadMs;
    if (ops[ops.length - 1] === 'simplify') {
      $('beside-toggle').hidden = false;
      $('beside').checked = true;
      await showInputBeside(true);
    }
  } catch (e) {
    showError(`Cannot show the ${ops.join(' → ')} result`, e.message);
  }
}

// The input mesh beside the result (a simplified mesh and what it came from).
async function showInputBeside(on) {
  if (!on || !state.input) { viewer.setCompanion(null); return; }
  try {
    if (!state.inputMesh || state.inputMesh.id !== state.input.id)
      state.inputMesh = { id: state.input.id, mesh: await loadMesh(state.input.id, [], 'the input') };
    viewer.setCompanion(state.inputMesh.mesh);
    document.body.dataset.beside = 'shown';
  } catch (e) {
    showError('Cannot show the input beside the result', e.message);
  }
}

// -- start ------------------------------------------------------------------------------------
$('token').value = state.token;
$('token-form').onsubmit = (e) => { e.preventDefault(); $('token').dispatchEvent(new Event('change')); };
$('token').onchange = () => {
  state.token = $('token').value.trim();
  localStorage.setItem('meshd-token', state.token);
  start();
};

async function start() {
  try {
    const h = await getJson('/v1/health');
    $('daemon').textContent = `v${h.version} · ${h.workers} worker${h.workers === 1 ? '' : 's'}`;
    const ops = await getJson('/v1/operations');
    state.operations = ops.operations || [];
    const sel = $('operation');
    sel.replaceChildren(...state.operations.map((o) => new Option(o.name, o.name)));
    sel.disabled = false;
    buildForm();
    showSteps();
    $('run').disabled = !state.input;
    clearError();
  } catch (e) {
    $('daemon').textContent = e.status === 401 ? 'needs a token' : 'not connected';
    if (e.status === 401) $('connection').open = true;
    showError(problemTitle(e, e.status ? 'The daemon refused the request' : 'The daemon did not answer'),
      e.message + (e.status === 401 ? ' — enter the token under Connection.' : ''));
  }
}

window.meshd = { state, viewer };
start();
