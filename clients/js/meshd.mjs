// meshd.mjs: the meshd HTTP API (docs/http.md) from browsers and Node.js 20, on fetch.
//
//   import { Client, MeshdError } from './meshd.mjs';
//   const c = new Client('http://127.0.0.1:8080');
//   const mesh = await c.process(objBytes, 'curvature', { method: 'cotan' });
//   mesh.fields.mean_curvature.data;            // Float64Array, one value per vertex
//
//   const facts = await c.upload(objBytes);      // or step by step
//   let job = await c.submit(facts, 'smooth', { method: 'taubin', iterations: 10 });
//   job = await c.wait(job, { timeout: 60 });    // throws MeshdError if failed or canceled
//   const m = await c.result(job);               // format 'json' | 'drc' (decoded), 'obj' | 'ply' | 'gltf' | 'glb' (bytes)
//
// The same verbs as the Python client (clients/python): upload, submit, wait, result,
// process, cancel, plus job, mesh, deleteMesh, health, ready, operations. Times are in
// seconds, as in the API's Retry-After and the Python client.
//
// Errors: every failure is a MeshdError carrying the problem object (RFC 9457: type, title,
// status, detail, param/line where they apply). The daemon's types are
// "urn:meshd:problem:<slug>"; errors the client finds itself (no answer, a short download,
// a wait past its timeout, an answer that is not a problem, an undecodable Draco file) are
// "urn:meshd:client:<slug>" with status null. A failed or canceled job is always thrown,
// never returned as a result.
//
// Idempotency: upload, submit and process take { idempotencyKey }, sent as the
// Idempotency-Key header: a retry of the same call with the same key (after a lost
// answer) gets the first answer again instead of a second mesh or job.
//
// Retries: an answer 429 or 503 with Retry-After (a full job queue) is retried after that
// many seconds, up to `retries` times. wait() polls with a growing interval and honours a
// Retry-After on the job's answer too (where the daemon has no event stream: wait()
// follows GET /v1/jobs/{id}/events first). Downloads are checked against Content-Length.
//
// Meshes: { vertexCount, faceCount, vertices (3 per vertex), faces (Uint32Array, 3 per
// face, 0-based), fields: { name: { dims, data } } (data: a typed array of dims values per
// vertex), faceFields, texcoords, faceTexcoords, stats, job }. From JSON the numbers are
// Float64Array (nulls, i.e. non-finite values, become NaN). From Draco (format 'drc', with
// the npm draco3d decoder) they are Float32Array or Int32Array as encoded, and
// `vertexId` (Int32Array) maps each decoded point to the meshd vertex: Draco's edgebreaker
// may reorder the points and split non-manifold vertices, so vertexCount can be larger.
//
// Browsers: this file has no Node-only imports. Draco needs a decoder module: pass
// { draco } to the constructor as a decoder module, a promise of one, the draco3d
// package ({ createDecoderModule }), or a function returning a module; without it the
// client runs `import('draco3d')` on first use (Node, bundlers, import maps). A daemon
// serving another origin needs --cors-origin.

export const PROBLEM_PREFIX = 'urn:meshd:problem:';
export const CLIENT_PREFIX = 'urn:meshd:client:';
const FINISHED = new Set(['succeeded', 'failed', 'canceled']);
const CONTENT_TYPES = { obj: 'model/obj', ply: 'application/x-ply', drc: 'application/x-draco' };
const VERSION = '0.1.0';

/** The one error type of the client. `problem` is the problem object; `job` the job
 *  object when the error is a job's; `retryAfter` seconds from a Retry-After header. */
export class MeshdError extends Error {
  constructor(problem, { job = null, retryAfter = null, cause } = {}) {
    const p = { ...problem };
    super(describe(p, job), cause === undefined ? undefined : { cause });
    this.name = 'MeshdError';
    this.problem = p;
    this.job = job;
    this.retryAfter = retryAfter;
  }
  get status() { return this.problem.status ?? null; }
  get type() { return this.problem.type ?? null; }
  get title() { return this.problem.title ?? null; }
  get detail() { return this.problem.detail ?? null; }
  get param() { return this.problem.param ?? null; }
  get line() { return this.problem.line ?? null; }
  /** The type without its prefix: "invalid-parameter", "job-canceled", "timeout", ... */
  get slug() {
    const t = this.type || '';
    for (const p of [PROBLEM_PREFIX, CLIENT_PREFIX]) if (t.startsWith(p)) return t.slice(p.length);
    return t;
  }
}

function describe(p, job) {
  let head = p.title || p.type || 'meshd error';
  if (p.status != null) head += ` (${p.status})`;
  const where = [];
  if (p.param != null) where.push(`param ${p.param}`);
  if (p.line != null) where.push(`line ${p.line}`);
  if (job && job.id) where.push(`job ${job.id}`);
  const tail = where.length ? ` [${where.join(', ')}]` : '';
  return p.detail ? `${head}: ${p.detail}${tail}` : head + tail;
}

function clientError(slug, title, detail, extra = {}) {
  return new MeshdError({ type: CLIENT_PREFIX + slug, title, status: null, detail }, extra);
}

/** Retry-After as delay-seconds or an HTTP-date; null when absent or unreadable. */
export function retryAfterSeconds(value) {
  if (value == null) return null;
  const v = String(value).trim();
  if (/^\d+(\.\d+)?$/.test(v)) return Number(v);
  const t = Date.parse(v);
  return Number.isNaN(t) ? null : Math.max(0, (t - Date.now()) / 1000);
}

function sleepFor(seconds, signal) {
  return new Promise((resolve, reject) => {
    if (signal?.aborted) return reject(abortError(signal));
    const t = setTimeout(() => { signal?.removeEventListener('abort', onAbort); resolve(); },
      Math.max(0, seconds * 1000));
    function onAbort() { clearTimeout(t); reject(abortError(signal)); }
    signal?.addEventListener('abort', onAbort, { once: true });
  });
}

function abortError(signal) {
  return clientError('aborted', 'Request aborted', String(signal?.reason?.message ?? signal?.reason ?? 'aborted'));
}

/** An AbortController that follows the caller's signal (throws at once when it has
 *  aborted already); release() stops following it. */
function follow(signal) {
  if (signal?.aborted) throw abortError(signal);
  const ctl = new AbortController();
  const onAbort = () => ctl.abort(signal.reason);
  signal?.addEventListener('abort', onAbort, { once: true });
  return { ctl, release: () => signal?.removeEventListener('abort', onAbort) };
}

/** The error of a wait() past its timeout, j the job's state last seen. */
function waitTimeout(id, j, timeout) {
  return clientError('timeout', 'Timed out waiting for the job',
    `job ${id} is still ${j?.status ?? 'unseen'} (progress ${j?.progress}, stage ${JSON.stringify(j?.stage)}) after ${timeout} s`,
    { job: j ?? { id } });
}

function idOf(x, what) {
  if (typeof x === 'string') return x;
  if (x && typeof x === 'object' && typeof x.id === 'string') return x.id;
  throw new TypeError(`${what}: want an id or the object the API returned`);
}

function isJob(x) {
  return x && typeof x === 'object' && 'status' in x && 'operation' in x;
}

/** The job if it succeeded; else throws MeshdError with its problem. */
function jobOutcome(j) {
  if (j.status === 'succeeded') return j;
  if (j.status === 'failed' || j.status === 'canceled') {
    const p = (j.error && typeof j.error === 'object' && Object.keys(j.error).length) ? j.error : {
      type: PROBLEM_PREFIX + (j.status === 'canceled' ? 'job-canceled' : 'internal'),
      title: `Job ${j.status}`, status: null, detail: `job ${j.id} ${j.status} without an error object`,
    };
    throw new MeshdError(p, { job: j });
  }
  throw clientError('not-finished', 'Job has not finished', `job ${j.id} is ${j.status}: wait() for it first`, { job: j });
}

function meshIdOf(x) {
  if (isJob(x)) return jobOutcome(x).result?.mesh;
  return idOf(x, 'mesh');
}

function sniff(bytes) {
  const head = String.fromCharCode(...bytes.subarray(0, 5));
  if (head.startsWith('ply')) return 'application/x-ply';
  if (head === 'DRACO') return 'application/x-draco';
  return 'application/octet-stream';
}

/** An upload body and its content type: string (the file's text), ArrayBuffer, a typed
 *  array or DataView (Node's Buffer too), or a Blob/File (its type or name says the format). */
function meshBody(data, contentType) {
  if (typeof data === 'string') return [data, contentType || 'model/obj'];
  if (data instanceof ArrayBuffer) data = new Uint8Array(data);
  if (ArrayBuffer.isView(data)) {
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    return [bytes, contentType || sniff(bytes)];
  }
  if (typeof Blob !== 'undefined' && data instanceof Blob) {
    const ext = (data.name || '').toLowerCase().split('.').pop();
    return [data, contentType || CONTENT_TYPES[ext] || data.type || 'application/octet-stream'];
  }
  throw new TypeError('mesh: want a string, ArrayBuffer, typed array or Blob');
}

function floats(list, what) {
  if (!Array.isArray(list)) throw clientError('bad-response', 'Not a JSON mesh', `${what} is not an array`);
  const out = new Float64Array(list.length);
  for (let i = 0; i < list.length; i++) out[i] = list[i] === null ? NaN : list[i];
  return out;
}

function indices(list, what) {
  if (!Array.isArray(list)) throw clientError('bad-response', 'Not a JSON mesh', `${what} is not an array`);
  return Uint32Array.from(list);
}

function fieldSet(src, rows, what) {
  const out = {};
  for (const [name, f] of Object.entries(src || {})) {
    const dims = Number(f.dims ?? 1);
    const data = floats(f.data, `${what} ${name}`);
    if (data.length !== rows * dims) {
      throw clientError('bad-response', 'Inconsistent JSON mesh',
        `${what} ${name}: ${data.length} numbers for ${rows} x ${dims}`);
    }
    out[name] = { dims, data };
  }
  return out;
}

/** The JSON mesh form (engine/json_io.h) with typed arrays. */
export function meshFromJson(obj, job = null) {
  if (!obj || typeof obj !== 'object' || !('vertices' in obj) || !('faces' in obj)) {
    throw clientError('bad-response', 'Not a JSON mesh', 'the answer has no vertices/faces members');
  }
  const vertices = floats(obj.vertices, 'vertices');
  const faces = indices(obj.faces, 'faces');
  const vertexCount = obj.vertex_count ?? vertices.length / 3;
  const faceCount = obj.face_count ?? faces.length / 3;
  if (vertices.length !== 3 * vertexCount || faces.length !== 3 * faceCount) {
    throw clientError('bad-response', 'Inconsistent JSON mesh',
      `${vertices.length} coordinates for ${vertexCount} vertices, ${faces.length} indices for ${faceCount} faces`);
  }
  return {
    vertexCount, faceCount, vertices, faces,
    fields: fieldSet(obj.fields, vertexCount, 'field'),
    faceFields: fieldSet(obj.face_fields, faceCount, 'face field'),
    texcoords: obj.texcoords ? floats(obj.texcoords, 'texcoords') : null,
    faceTexcoords: obj.face_texcoords ? indices(obj.face_texcoords, 'face_texcoords') : null,
    stats: obj.stats || {},
    job,
  };
}

// ---- Draco ----

async function loadDraco(opt) {
  let m = typeof opt === 'function' && !opt.Decoder ? opt() : opt;
  m = await m;
  if (m == null) {
    let pkg;
    try {
      pkg = await import('draco3d');
    } catch (e) {
      throw clientError('no-draco', 'No Draco decoder',
        `format drc needs the draco3d decoder: pass { draco } to the Client (${e.message})`, { cause: e });
    }
    m = pkg.default ?? pkg;
  }
  if (m && typeof m.createDecoderModule === 'function' && !m.Decoder) m = await m.createDecoderModule({});
  if (!m || typeof m.Decoder !== 'function') {
    throw clientError('no-draco', 'No Draco decoder', 'the draco option is not a Draco decoder module');
  }
  return m;
}

const RESERVED = { position: 'vertices', texcoord: 'texcoords', vertex_id: 'vertexId' };

/** Decode Draco bytes into a mesh: position -> vertices, texcoord -> texcoords (per point;
 *  faceTexcoords = faces), vertex_id -> vertexId, every other attribute -> fields[name],
 *  names from the attributes' metadata entry `name`. M: a draco3d decoder module. */
export function meshFromDraco(M, bytes, job = null) {
  const decoder = new M.Decoder();
  const mesh = new M.Mesh();
  const querier = new M.MetadataQuerier();
  try {
    const arr = new Int8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    const status = decoder.DecodeArrayToMesh(arr, arr.byteLength, mesh);
    if (!status.ok() || mesh.ptr === 0) {
      throw clientError('bad-draco', 'Draco file cannot be decoded', status.error_msg());
    }
    const points = mesh.num_points();
    const faceCount = mesh.num_faces();
    const faces = copyOut(M, faceCount * 3, Uint32Array, 'HEAPU32',
      (n, ptr) => decoder.GetTrianglesUInt32Array(mesh, n, ptr));
    const out = {
      vertexCount: points, faceCount, vertices: null, faces, fields: {}, faceFields: {},
      texcoords: null, faceTexcoords: null, vertexId: null, stats: {}, job,
    };
    const fallback = { [M.POSITION]: 'position', [M.NORMAL]: 'normal', [M.TEX_COORD]: 'texcoord', [M.COLOR]: 'color' };
    for (let id = 0; id < mesh.num_attributes(); id++) {
      const att = decoder.GetAttribute(mesh, id);
      const md = decoder.GetAttributeMetadata(mesh, id);
      let name = md && md.ptr && querier.HasEntry(md, 'name') ? querier.GetStringEntry(md, 'name') : '';
      if (!name) {
        name = fallback[att.attribute_type()] ?? `generic_${att.unique_id()}`;
        if (name in RESERVED && out[RESERVED[name]]) name = `${name}_${att.unique_id()}`;
      }
      const dims = att.num_components();
      const data = attributeData(M, decoder, mesh, att, points * dims);
      if (name in RESERVED && !out[RESERVED[name]]) out[RESERVED[name]] = data;
      else out.fields[name in out.fields ? `${name}_${att.unique_id()}` : name] = { dims, data };
    }
    if (!out.vertices) throw clientError('bad-draco', 'Draco file cannot be decoded', 'no position attribute');
    if (out.texcoords) out.faceTexcoords = faces;
    return out;
  } finally {
    M.destroy(querier);
    M.destroy(mesh);
    M.destroy(decoder);
  }
}

function attributeData(M, decoder, mesh, att, n) {
  const t = att.data_type();
  const kinds = [
    [M.DT_FLOAT32, Float32Array, 'HEAPF32'], [M.DT_INT32, Int32Array, 'HEAP32'],
    [M.DT_UINT32, Uint32Array, 'HEAPU32'], [M.DT_INT16, Int16Array, 'HEAP16'],
    [M.DT_UINT16, Uint16Array, 'HEAPU16'], [M.DT_INT8, Int8Array, 'HEAP8'],
    [M.DT_UINT8, Uint8Array, 'HEAPU8'],
  ];
  const [dt, Type, heap] = kinds.find(([d]) => d === t) ?? kinds[0];
  return copyOut(M, n, Type, heap,
    (bytes, ptr) => decoder.GetAttributeDataArrayForAllPoints(mesh, att, dt, bytes, ptr));
}

function copyOut(M, n, Type, heap, fill) {
  const bytes = n * Type.BYTES_PER_ELEMENT;
  const ptr = M._malloc(Math.max(bytes, 4));
  try {
    if (!fill(bytes, ptr)) throw clientError('bad-draco', 'Draco file cannot be decoded', 'reading an attribute failed');
    return new Type(M[heap].buffer, ptr, n).slice(); // M[heap] after fill: memory may have grown
  } finally {
    M._free(ptr);
  }
}

// ---- the client ----

/** A meshd daemon's address.
 *  baseUrl: 'http://HOST:PORT' ('' for the page's own origin in a browser).
 *  options: token (bearer), retries (429/503 with Retry-After, default 3), maxRetryWait
 *  (seconds, 60), timeout (seconds per request, default 300; process() waits for its
 *  job), fetch (an implementation; default the global), draco (see the file header). */
export class Client {
  constructor(baseUrl = 'http://127.0.0.1:8080', options = {}) {
    this.baseUrl = String(baseUrl).replace(/\/+$/, '');
    this.token = options.token ?? null;
    this.retries = options.retries ?? 3;
    this.maxRetryWait = options.maxRetryWait ?? 60;
    this.timeout = options.timeout ?? 300;
    this.fetch = options.fetch ?? ((...a) => globalThis.fetch(...a));
    this.sleep = options.sleep ?? sleepFor; // (seconds, signal) => Promise: replaceable in tests
    this._draco = options.draco ?? null;
    this._dracoModule = null;
  }

  /** The Draco decoder module (loaded once). */
  draco() {
    this._dracoModule ??= loadDraco(this._draco).catch((e) => { this._dracoModule = null; throw e; });
    return this._dracoModule;
  }

  // ---- transport ----

  async _request(method, path, { body, contentType, query, signal, timeout, retries, idempotencyKey } = {}) {
    let url = this.baseUrl + path;
    if (query) url += '?' + new URLSearchParams(query).toString();
    retries ??= this.retries;
    for (let attempt = 0; ; attempt++) {
      const ans = await this._once(method, url, body, contentType, signal, timeout ?? this.timeout, idempotencyKey);
      if (ans.ok) return ans;
      const err = problemOf(ans);
      if ((ans.status === 429 || ans.status === 503) && err.retryAfter != null && attempt < retries) {
        await this.sleep(Math.min(err.retryAfter, this.maxRetryWait), signal);
        continue;
      }
      throw err;
    }
  }

  async _once(method, url, body, contentType, signal, timeout, idempotencyKey) {
    const headers = { Accept: 'application/json, application/problem+json;q=0.9, */*;q=0.5' };
    if (contentType) headers['Content-Type'] = contentType;
    if (idempotencyKey) headers['Idempotency-Key'] = idempotencyKey;
    if (this.token) headers.Authorization = `Bearer ${this.token}`;
    if (typeof process !== 'undefined' && process.versions?.node) headers['User-Agent'] = `meshd-client-js/${VERSION}`;
    const { ctl, release } = follow(signal);
    const timer = timeout ? setTimeout(() => ctl.abort(new Error(`no complete answer within ${timeout} s`)), timeout * 1000) : null;
    try {
      let res;
      try {
        res = await this.fetch(url, { method, headers, body, signal: ctl.signal });
      } catch (e) {
        if (signal?.aborted) throw abortError(signal);
        if (ctl.signal.aborted) throw clientError('connection', 'No answer from meshd', `${method} ${url}: ${ctl.signal.reason?.message}`, { cause: e });
        throw clientError('connection', 'No answer from meshd', `${method} ${url}: ${e.cause?.message ?? e.message}`, { cause: e });
      }
      let bytes;
      try {
        bytes = new Uint8Array(await res.arrayBuffer());
      } catch (e) {
        if (signal?.aborted) throw abortError(signal);
        const why = ctl.signal.aborted ? ctl.signal.reason?.message : (e.cause?.message ?? e.message);
        throw clientError('incomplete', 'Download interrupted',
          `${method} ${url}: the body did not arrive whole (${why})`, { cause: e });
      }
      const length = res.headers.get('Content-Length');
      const encoding = res.headers.get('Content-Encoding');
      if (length != null && (!encoding || encoding === 'identity') && method !== 'HEAD' && Number(length) !== bytes.byteLength) {
        throw clientError('incomplete', 'Download interrupted',
          `${method} ${url}: got ${bytes.byteLength} of the ${length} bytes of Content-Length`);
      }
      return { ok: res.ok, status: res.status, headers: res.headers, bytes, url };
    } finally {
      if (timer) clearTimeout(timer);
      release();
    }
  }

  async _json(method, path, obj, opts = {}) {
    const body = obj === undefined ? undefined : JSON.stringify(obj);
    const ans = await this._request(method, path, { ...opts, body, contentType: body ? 'application/json' : undefined });
    return ans.bytes.byteLength ? parseJson(ans) : null;
  }

  // ---- the API ----

  /** GET /v1/health. */
  health(opts) { return this._json('GET', '/v1/health', undefined, opts); }

  /** true when /v1/ready answers 200, false on 503 (draining or a full queue). */
  async ready(opts = {}) {
    try {
      await this._json('GET', '/v1/ready', undefined, { ...opts, retries: 0 });
      return true;
    } catch (e) {
      if (e instanceof MeshdError && e.status === 503) return false;
      throw e;
    }
  }

  /** GET /v1/operations: the operations with their params and fields. */
  async operations(opts) { return (await this._json('GET', '/v1/operations', undefined, opts)).operations; }

  /** POST /v1/meshes. data: the file as a string, ArrayBuffer, typed array or Blob/File.
   *  Returns the mesh facts (with id). */
  async upload(data, { contentType, signal, idempotencyKey } = {}) {
    const [body, ctype] = meshBody(data, contentType);
    return parseJson(await this._request('POST', '/v1/meshes', { body, contentType: ctype, signal, idempotencyKey }));
  }

  /** GET /v1/meshes/{id}: the facts of a stored mesh. */
  mesh(mesh, opts) { return this._json('GET', `/v1/meshes/${meshIdOf(mesh)}`, undefined, opts); }

  /** DELETE /v1/meshes/{id}. */
  async deleteMesh(mesh, opts) { await this._json('DELETE', `/v1/meshes/${meshIdOf(mesh)}`, undefined, opts); }

  /** POST /v1/jobs. mesh: an id, the facts from upload(), or a succeeded job (its result
   *  is the input). operation: a name, or a pipeline: an array of names or { operation,
   *  params } steps, run in one job. params: JSON typed. Returns the job. A 429 is retried
   *  after Retry-After. */
  submit(mesh, operation, params, opts) {
    const body = { mesh: meshIdOf(mesh) };
    if (Array.isArray(operation)) { // a pipeline: [name | { operation, params }], one job
      body.steps = operation.map((s) => (typeof s === 'string' ? { operation: s } : s));
    } else {
      body.operation = operation;
      if (params && Object.keys(params).length) body.params = params;
    }
    return this._json('POST', '/v1/jobs', body, opts);
  }

  /** GET /v1/jobs/{id}. */
  job(job, opts) { return this._json('GET', `/v1/jobs/${idOf(job, 'job')}`, undefined, opts); }

  /** DELETE /v1/jobs/{id}: cancel (queued: at once; running: at its next progress point).
   *  Returns the job; a finished job throws MeshdError 409 conflict. */
  cancel(job, opts) { return this._json('DELETE', `/v1/jobs/${idOf(job, 'job')}`, undefined, opts); }

  /** GET /v1/jobs/{id}/picture: a succeeded job's picture (remesh: its importance map),
   *  the PNG's bytes (Uint8Array with .job and .contentType). A job without one throws
   *  MeshdError 404. */
  async picture(job, { signal } = {}) {
    const id = idOf(job, 'job');
    const ans = await this._request('GET', `/v1/jobs/${id}/picture`, { signal });
    const bytes = ans.bytes;
    bytes.job = id;
    bytes.contentType = ans.headers.get('Content-Type');
    return bytes;
  }

  /** GET /v1/jobs/{id}/events: the job's progress as it happens, an async iterator of
   *  { event, data, id }: 'progress' events ({ id, status, stage, progress }) and, last,
   *  one 'end' event whose data is the job object. Breaking out of the loop closes the
   *  stream. null when the daemon answers other than with an event stream (one without
   *  the route: poll with job() instead). options: signal. */
  async events(job, { signal } = {}) {
    const id = idOf(job, 'job');
    const url = `${this.baseUrl}/v1/jobs/${id}/events`;
    const headers = { Accept: 'text/event-stream' };
    if (this.token) headers.Authorization = `Bearer ${this.token}`;
    const { ctl, release } = follow(signal);
    let res;
    try {
      res = await this.fetch(url, { headers, signal: ctl.signal });
    } catch (e) {
      release();
      if (signal?.aborted) throw abortError(signal);
      throw clientError('connection', 'No answer from meshd', `GET ${url}: ${e.cause?.message ?? e.message}`, { cause: e });
    }
    const ctype = (res.headers.get('Content-Type') || '').split(';')[0].trim();
    if (!res.ok || ctype !== 'text/event-stream' || !res.body) {
      ctl.abort();
      release();
      return null;
    }
    return (async function* stream() {
      const reader = res.body.getReader();
      const text = new TextDecoder();
      let buf = '';
      try {
        for (;;) {
          let chunk;
          try {
            chunk = await reader.read();
          } catch (e) {
            if (signal?.aborted) throw abortError(signal);
            throw clientError('incomplete', 'Event stream interrupted', `GET ${url}: ${e.cause?.message ?? e.message}`, { cause: e });
          }
          if (chunk.done) break;
          buf += text.decode(chunk.value, { stream: true });
          for (let k; (k = buf.indexOf('\n\n')) >= 0; buf = buf.slice(k + 2)) {
            const ev = parseEvent(buf.slice(0, k));
            if (!ev) continue;
            yield ev;
            if (ev.event === 'end') return;
          }
        }
        throw clientError('incomplete', 'Event stream interrupted', `GET ${url}: the stream ended before the job did`);
      } finally {
        ctl.abort();
        release();
      }
    })();
  }

  /** Wait until the job ends; resolve to it when it succeeded. A failed or canceled job
   *  throws MeshdError with the job's problem and .job. It follows the job's event stream
   *  (events()), and polls GET /v1/jobs/{id} where the daemon has none or with
   *  stream: false. options: timeout (seconds; past it MeshdError
   *  "urn:meshd:client:timeout", the job goes on), onProgress(state) (the job object when
   *  polling; { id, status, stage, progress } from the stream), signal; polling: interval
   *  (0.05 s, grows by half each poll) up to maxInterval (1 s). */
  async wait(job, options = {}) {
    const { timeout = null, onProgress, signal, stream = true } = options;
    const id = idOf(job, 'job');
    const t0 = Date.now();
    const { ctl, release } = follow(signal);
    let last = null;
    const timer = timeout != null ? setTimeout(() => ctl.abort(new Error('timeout')), timeout * 1000) : null;
    try {
      const events = stream ? await this.events(id, { signal: ctl.signal }) : null;
      if (events) {
        for await (const ev of events) {
          last = ev.data;
          if (ev.event === 'end') return jobOutcome(ev.data);
          if (onProgress) onProgress(ev.data);
        }
      }
    } catch (e) {
      // a stream cut (the replica serving it died, a proxy's timeout) is not the job's end:
      // polling, through any replica, takes over
      const cut = e instanceof MeshdError && e.slug === 'incomplete' && !ctl.signal.aborted;
      if (!cut) {
        if (!(ctl.signal.aborted && !signal?.aborted && e instanceof MeshdError && e.slug === 'aborted')) throw e;
        throw waitTimeout(id, last, timeout);
      }
    } finally {
      if (timer) clearTimeout(timer);
      release();
    }
    const left = timeout == null ? null : Math.max(0, timeout - (Date.now() - t0) / 1000);
    return this._poll(id, { ...options, timeout: left });
  }

  async _poll(id, { timeout = null, interval = 0.05, maxInterval = 1, onProgress, signal } = {}) {
    const t0 = Date.now();
    let delay = interval;
    for (;;) {
      const ans = await this._request('GET', `/v1/jobs/${id}`, { signal });
      const j = parseJson(ans);
      if (onProgress) onProgress(j);
      if (FINISHED.has(j.status)) return jobOutcome(j);
      let pause = delay;
      const ra = retryAfterSeconds(ans.headers.get('Retry-After'));
      if (ra != null) pause = Math.max(pause, Math.min(ra, this.maxRetryWait));
      if (timeout != null) {
        const left = timeout - (Date.now() - t0) / 1000;
        if (left <= 0) throw waitTimeout(id, j, timeout);
        pause = Math.min(pause, left);
      }
      await this.sleep(pause, signal);
      delay = Math.min(delay * 1.5, maxInterval);
    }
  }

  /** Download a mesh: a succeeded job's result (the job object), a mesh id, or facts.
   *  format 'json' (a mesh of typed arrays, with the job's stats when given the job),
   *  'drc' (decoded with draco3d into a mesh), 'obj', 'ply', 'gltf', 'glb' (Uint8Array of the file).
   *  raw: true for the bytes of json/drc too. options: output options for the query, e.g.
   *  { draco_qp: 0 } (lossless Draco), draco_cl, draco_vertex_id, draco_gltf (true: gltf/glb
   *  with KHR_draco_mesh_compression). A job that did not
   *  succeed throws. */
  async result(source, { format = 'json', raw = false, options, signal } = {}) {
    let job = null;
    let id;
    if (isJob(source)) {
      job = jobOutcome(source);
      id = job.result?.mesh;
      if (!id) throw clientError('bad-response', 'Job has no result', `job ${job.id} succeeded without a result mesh`);
    } else {
      id = meshIdOf(source);
    }
    const query = textParams(options);
    if (format) query.format = format;
    const ans = await this._request('GET', `/v1/meshes/${id}/data`, { query, signal });
    const m = await this._decode(ans, format, raw, job?.id ?? null);
    if (m && !ArrayBuffer.isView(m) && job && !Object.keys(m.stats).length) m.stats = job.result?.stats ?? {};
    return m;
  }

  /** POST /v1/process: upload, run, download in one round trip. data as for upload();
   *  operation a name or a pipeline 'smooth,remesh,curvature' (params then name one
   *  step's as 'STEP.NAME': 'smooth.iterations', '2.method'); params sent as text (typed by the daemon; the output options of result(), such as
   *  draco_qp, go here too); format as for result() (default json;
   *  null: the upload's format, as bytes). A failed job throws MeshdError with its problem
   *  (its id in .job.id). The answer's job id is in mesh.job (bytes: .job on the array). */
  async process(data, operation, params = {}, { format = 'json', raw = false, signal, timeout, idempotencyKey } = {}) {
    const [body, ctype] = meshBody(data);
    const query = { operation, ...textParams(params) };
    if (format) query.format = format;
    const ans = await this._request('POST', '/v1/process', { body, contentType: ctype, query, signal, timeout, idempotencyKey });
    return this._decode(ans, format, raw, ans.headers.get('X-Meshd-Job'));
  }

  async _decode(ans, format, raw, job) {
    if (!raw && format === 'json') return meshFromJson(parseJson(ans), job);
    if (!raw && format === 'drc') return meshFromDraco(await this.draco(), ans.bytes, job);
    const bytes = ans.bytes;
    bytes.job = job;
    bytes.contentType = ans.headers.get('Content-Type');
    return bytes;
  }
}

/** One event of a text/event-stream block: { event, data (JSON), id }, or null for a
 *  comment (a keep-alive) or a block without data. */
function parseEvent(block) {
  const ev = { event: 'message', data: '', id: null };
  let seen = false;
  for (const line of block.split('\n')) {
    if (!line || line.startsWith(':')) continue;
    const at = line.indexOf(':');
    const key = at < 0 ? line : line.slice(0, at);
    const value = at < 0 ? '' : line.slice(at + 1).replace(/^ /, '');
    if (key === 'event') ev.event = value;
    else if (key === 'data') { ev.data += (seen ? '\n' : '') + value; seen = true; }
    else if (key === 'id') ev.id = value;
  }
  if (!seen) return null;
  try {
    ev.data = JSON.parse(ev.data);
  } catch (e) {
    throw clientError('bad-response', 'Event is not JSON', `${ev.event}: ${e.message}`, { cause: e });
  }
  return ev;
}

function textParams(params) {
  const q = {};
  for (const [k, v] of Object.entries(params || {})) q[k] = String(v);
  return q;
}

function parseJson(ans) {
  try {
    return JSON.parse(new TextDecoder().decode(ans.bytes));
  } catch (e) {
    throw clientError('bad-response', 'Answer is not JSON', `${ans.url}: ${e.message}`, { cause: e });
  }
}

function problemOf(ans) {
  const retryAfter = retryAfterSeconds(ans.headers.get('Retry-After'));
  const ctype = (ans.headers.get('Content-Type') || '').split(';')[0].trim().toLowerCase();
  const jobId = ans.headers.get('X-Meshd-Job');
  let p = null;
  if (ctype.endsWith('+json') || ctype.endsWith('/json')) {
    try { p = JSON.parse(new TextDecoder().decode(ans.bytes)); } catch { p = null; }
  }
  if (p && typeof p === 'object' && ('type' in p || 'title' in p)) {
    p.status ??= ans.status;
    p.title ??= `HTTP ${ans.status}`;
    p.detail ??= '';
    return new MeshdError(p, { retryAfter, job: jobId ? { id: jobId } : null });
  }
  const text = new TextDecoder().decode(ans.bytes.subarray(0, 200)).trim();
  return new MeshdError({
    type: CLIENT_PREFIX + 'http-error', status: ans.status, title: `HTTP ${ans.status} (not a problem answer)`,
    detail: `${ans.url}: ${ctype || 'no content type'}: ${text}`,
  }, { retryAfter });
}
