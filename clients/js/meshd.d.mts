// Types of meshd.mjs, the meshd HTTP client (docs/http.md), for TypeScript users.
// The objects the daemon answers (mesh facts, jobs, problems, the operation table) are
// typed loosely here: proto/openapi.yaml is their contract.

export const PROBLEM_PREFIX: 'urn:meshd:problem:';
export const CLIENT_PREFIX: 'urn:meshd:client:';

/** An RFC 9457 problem: the daemon's (type urn:meshd:problem:<slug>) or the client's own. */
export interface Problem {
  type: string;
  title: string;
  status: number | null;
  detail?: string;
  instance?: string;
  param?: string;
  line?: number;
  [key: string]: unknown;
}

/** The one error type: every failure, a failed or canceled job included. */
export class MeshdError extends Error {
  constructor(problem: Problem, options?: { job?: Job | null; retryAfter?: number | null; cause?: unknown });
  readonly problem: Problem;
  readonly job: Job | null;
  readonly retryAfter: number | null;
  readonly status: number | null;
  readonly type: string | null;
  readonly title: string | null;
  readonly detail: string | null;
  readonly param: string | null;
  readonly line: number | null;
  /** The slug of the type ("queue-full"), without its prefix. */
  readonly slug: string | null;
}

/** A per-vertex (or per-face) field: dims values per element. */
export interface Field {
  dims: number;
  data: Float64Array | Float32Array | Int32Array;
}

/** A mesh from the JSON form (Float64Array numbers) or from Draco (as encoded). */
export interface Mesh {
  vertexCount: number;
  faceCount: number;
  vertices: Float64Array | Float32Array;
  faces: Uint32Array;
  fields: Record<string, Field>;
  faceFields: Record<string, Field>;
  texcoords: Float64Array | Float32Array | null;
  faceTexcoords: Uint32Array | null;
  stats: Record<string, unknown>;
  /** The job that made it (its id for /v1/process), when known. */
  job: Job | string | null;
  /** Draco only: the meshd vertex of each decoded point. */
  vertexId?: Int32Array;
}

/** The file's bytes (formats obj, ply, gltf, glb, or raw json/drc), with the answer's job. */
export type MeshBytes = Uint8Array & { job: string | null; contentType: string | null };

/** A job as GET /v1/jobs/{id} answers it. */
export interface Job {
  id: string;
  status: 'queued' | 'running' | 'succeeded' | 'failed' | 'canceled';
  operation: string;
  mesh: string;
  params: Record<string, unknown>;
  progress: number;
  stage: string;
  result: { mesh: string; fields: string[]; stats: Record<string, unknown>; [key: string]: unknown } | null;
  error: Problem | null;
  [key: string]: unknown;
}

/** A job's state in a 'progress' event. */
export interface JobProgress {
  id: string;
  status: Job['status'];
  stage: string;
  progress: number;
}

/** One event of GET /v1/jobs/{id}/events. */
export type JobEvent =
  | { event: 'progress'; data: JobProgress; id: string | null }
  | { event: 'end'; data: Job; id: string | null };

/** The facts of a stored mesh (POST /v1/meshes, GET /v1/meshes/{id}). */
export interface MeshFacts {
  id: string;
  [key: string]: unknown;
}

export interface Step {
  operation: string;
  params?: Record<string, ParamValue>;
}

export type MeshData = string | ArrayBuffer | ArrayBufferView | Blob;
export type MeshRef = string | MeshFacts | Job;
export type Format = 'json' | 'drc' | 'obj' | 'ply' | 'gltf' | 'glb' | null;
export type ParamValue = string | number | boolean | number[] | number[][];

export interface RequestOptions {
  signal?: AbortSignal;
}

/** The options of the POSTs: idempotencyKey is sent as Idempotency-Key (a retry with it
 *  gets the first answer again instead of a second mesh or job). */
export interface PostOptions extends RequestOptions {
  idempotencyKey?: string;
}

export interface ClientOptions {
  /** The bearer token of a daemon run with --token-file. */
  token?: string | null;
  /** Retries of an answer 429/503 with Retry-After (default 3). */
  retries?: number;
  /** The longest Retry-After honoured, seconds (default 60). */
  maxRetryWait?: number;
  /** Seconds a request may take (default 300). */
  timeout?: number;
  fetch?: typeof fetch;
  sleep?: (seconds: number, signal?: AbortSignal) => Promise<void>;
  /** A Draco decoder module, a promise of one, the draco3d package, or a function returning one. */
  draco?: unknown;
}

export class Client {
  constructor(baseUrl?: string, options?: ClientOptions);
  readonly baseUrl: string;
  token: string | null;
  /** The Draco decoder module, loaded once. */
  draco(): Promise<unknown>;
  health(opts?: RequestOptions): Promise<Record<string, unknown>>;
  /** true when GET /v1/ready is 200, false on 503 (draining or a full queue). */
  ready(opts?: RequestOptions): Promise<boolean>;
  operations(opts?: RequestOptions): Promise<Array<Record<string, unknown>>>;
  upload(data: MeshData, opts?: PostOptions & { contentType?: string }): Promise<MeshFacts>;
  mesh(mesh: MeshRef, opts?: RequestOptions): Promise<MeshFacts>;
  deleteMesh(mesh: MeshRef, opts?: RequestOptions): Promise<void>;
  /** One operation, or a pipeline: steps run in one job, each on the previous one's output. */
  submit(mesh: MeshRef, operation: string | Array<string | Step>, params?: Record<string, ParamValue>, opts?: PostOptions): Promise<Job>;
  job(job: Job | string, opts?: RequestOptions): Promise<Job>;
  /** Cancel (a finished job throws MeshdError 409 conflict). */
  cancel(job: Job | string, opts?: RequestOptions): Promise<Job>;
  /** A succeeded job's picture (remesh: its importance map) as PNG bytes. */
  picture(job: Job | string, opts?: RequestOptions): Promise<MeshBytes>;
  /** GET /v1/jobs/{id}/events: 'progress' events, then one 'end' event with the job; null
   *  when the daemon has no event stream. */
  events(job: Job | string, opts?: { signal?: AbortSignal }): Promise<AsyncIterableIterator<JobEvent> | null>;
  /** Follows the job's events (polls where there are none, or with stream: false) until
   *  it ends; throws MeshdError when it failed or was canceled. */
  wait(job: Job | string, opts?: {
    timeout?: number | null; interval?: number; maxInterval?: number; stream?: boolean;
    onProgress?: (state: JobProgress | Job) => void; signal?: AbortSignal;
  }): Promise<Job>;
  result(source: MeshRef, opts?: { format?: Format; raw?: boolean; options?: Record<string, ParamValue>; signal?: AbortSignal }): Promise<Mesh | MeshBytes>;
  /** POST /v1/process: upload, run and download in one round trip. */
  process(data: MeshData, operation: string, params?: Record<string, ParamValue>,
    opts?: PostOptions & { format?: Format; raw?: boolean; timeout?: number }): Promise<Mesh | MeshBytes>;
}

/** Seconds of a Retry-After header value (seconds or an HTTP date), or null. */
export function retryAfterSeconds(value: string | null): number | null;
export function meshFromJson(obj: Record<string, unknown>, job?: Job | string | null): Mesh;
export function meshFromDraco(M: unknown, bytes: Uint8Array, job?: Job | string | null): Mesh;
