"""meshd_client: a stdlib-only Python client for the meshd HTTP API (docs/http.md).

    from meshd_client import Client, MeshdError
    c = Client("http://127.0.0.1:8080")
    mesh = c.process("spot.obj", "curvature", {"method": "cotan"})   # one round trip
    mesh.fields["mean_curvature"]          # a list, or a numpy array when numpy imports

    facts = c.upload("spot.obj")             # or step by step
    job = c.submit(facts, "smooth", {"method": "taubin", "iterations": 10})
    job = c.wait(job, timeout=60)            # raises MeshdError if it failed or was canceled
    mesh = c.result(job)                     # format="json" (parsed), "obj", "ply", "drc", "glb" (bytes)

Every error is a MeshdError carrying the problem object (RFC 9457: type, title, status,
detail, and param/line where they apply). The daemon's problems have types
"urn:meshd:problem:<slug>"; errors found by the client itself (no answer, a short
download, a wait that timed out, an answer that is not a problem) have types
"urn:meshd:client:<slug>" and status None.

Requests answered 429 or 503 with a Retry-After header (a full job queue) are retried
after that many seconds, up to `retries` times; wait() polls with a growing interval and
also honours a Retry-After on the job's answer. Downloads are checked against their
Content-Length: a body that ends early raises, it never comes back as a short result.

JSON results are parsed into a Mesh: vertices (V rows of 3), faces (F rows of 3), fields
({name: V values, or V rows of dims}), face_fields, texcoords, face_texcoords, stats. With
numpy importable (and numpy=True or None), these are numpy arrays: float64 (V, 3), int64
(F, 3), fields (V,) or (V, dims); without it, nested lists. Non-finite numbers (null in
the JSON form) become nan.

Stdlib only (urllib); written for Python 3.8 and later, tested on 3.11.
"""
import email.utils
import http.client
import io
import json
import math
import os
import time
import urllib.error
import urllib.parse
import urllib.request

try:  # optional: arrays instead of lists
    import numpy as _np
except ImportError:  # pragma: no cover - depends on the environment
    _np = None

__all__ = ["Client", "MeshdError", "Mesh", "Download", "PROBLEM_PREFIX", "CLIENT_PREFIX", "HAVE_NUMPY"]
__version__ = "0.1.0"

PROBLEM_PREFIX = "urn:meshd:problem:"
CLIENT_PREFIX = "urn:meshd:client:"
HAVE_NUMPY = _np is not None
FINISHED = ("succeeded", "failed", "canceled")

_CONTENT_TYPES = {"obj": "model/obj", "ply": "application/x-ply",
                  "drc": "application/x-draco", "json": "application/json"}


class MeshdError(Exception):
    """The one exception type of the client.

    problem: the problem object (dict) with at least type, title, status, detail.
    status, type, title, detail, param, line: its members (None when absent).
    slug: the type without its prefix ("invalid-parameter", "job-canceled", "timeout").
    job: the job object when the error is a job's (failed, canceled, wait timeout).
    retry_after: seconds from a Retry-After header, when the answer had one.
    """

    def __init__(self, problem, job=None, retry_after=None):
        self.problem = dict(problem)
        self.job = job
        self.retry_after = retry_after
        super().__init__(str(self))

    status = property(lambda self: self.problem.get("status"))
    type = property(lambda self: self.problem.get("type"))
    title = property(lambda self: self.problem.get("title"))
    detail = property(lambda self: self.problem.get("detail"))
    param = property(lambda self: self.problem.get("param"))
    line = property(lambda self: self.problem.get("line"))

    @property
    def slug(self):
        t = self.type or ""
        for prefix in (PROBLEM_PREFIX, CLIENT_PREFIX):
            if t.startswith(prefix):
                return t[len(prefix):]
        return t

    def __str__(self):
        head = self.title or self.type or "meshd error"
        if self.status is not None:
            head += f" ({self.status})"
        where = []
        if self.param is not None:
            where.append(f"param {self.param}")
        if self.line is not None:
            where.append(f"line {self.line}")
        if self.job is not None and self.job.get("id"):
            where.append(f"job {self.job['id']}")
        tail = f" [{', '.join(where)}]" if where else ""
        return f"{head}: {self.detail}{tail}" if self.detail else head + tail


def _client_error(slug, title, detail, **extra):
    return MeshdError({"type": CLIENT_PREFIX + slug, "title": title, "status": None,
                       "detail": detail}, **extra)


class Download(bytes):
    """A downloaded file's bytes, with .job (the id of the job that made it, when known)
    and .content_type."""

    def __new__(cls, data, job=None, content_type=None):
        self = super().__new__(cls, data)
        self.job = job
        self.content_type = content_type
        return self


class Mesh:
    """A mesh in the JSON form (engine/io/json_io.h), with arrays or lists.

    vertices: V rows [x, y, z]; faces: F rows [i, j, k] (0-based); fields: {name: array}
    (dims 1: V values; dims d > 1: V rows of d); dims: {name: d}; face_fields, face_dims:
    the same per face; texcoords: rows [u, v]; face_texcoords: F rows of 3; stats: dict;
    job: the id of the job that made it, when known."""

    def __init__(self, vertices, faces, fields=None, dims=None, face_fields=None,
                 face_dims=None, texcoords=None, face_texcoords=None, stats=None, job=None):
        self.vertices = vertices
        self.faces = faces
        self.fields = fields or {}
        self.dims = dims or {}
        self.face_fields = face_fields or {}
        self.face_dims = face_dims or {}
        self.texcoords = texcoords
        self.face_texcoords = face_texcoords
        self.stats = stats or {}
        self.job = job

    @property
    def vertex_count(self):
        return len(self.vertices)

    @property
    def face_count(self):
        return len(self.faces)

    def __repr__(self):
        return (f"Mesh({self.vertex_count} vertices, {self.face_count} faces, "
                f"fields {list(self.fields)})")

    @classmethod
    def from_json(cls, obj, numpy=None, job=None):
        """Build from the parsed JSON mesh form. numpy: True (required), False (lists),
        None (arrays when numpy imports)."""
        use_np = HAVE_NUMPY if numpy is None else bool(numpy)
        if use_np and not HAVE_NUMPY:
            raise ImportError("numpy=True but numpy cannot be imported")
        if not isinstance(obj, dict) or "vertices" not in obj or "faces" not in obj:
            raise _client_error("bad-response", "Not a JSON mesh",
                                "the answer has no vertices/faces members")
        v = obj.get("vertex_count", len(obj["vertices"]) // 3)
        f = obj.get("face_count", len(obj["faces"]) // 3)

        def shape(flat, rows, width, kind=float):
            if len(flat) != rows * width:
                raise _client_error("bad-response", "Inconsistent JSON mesh",
                                    f"{len(flat)} numbers where {rows} x {width} were expected")
            if use_np:  # None (a non-finite number) becomes nan in a float64 array
                a = _np.array(flat, dtype=_np.float64 if kind is float else _np.int64)
                return a if width == 1 else a.reshape(rows, width)
            if kind is float and None in flat:
                flat = [math.nan if x is None else x for x in flat]
            if width == 1:
                return list(flat)
            return [list(flat[i:i + width]) for i in range(0, len(flat), width)]

        def fieldset(src, rows):
            out, dims = {}, {}
            for name, fd in (src or {}).items():
                d = int(fd.get("dims", 1))
                out[name] = shape(fd.get("data", []), rows, d)
                dims[name] = d
            return out, dims

        fields, dims = fieldset(obj.get("fields"), v)
        face_fields, face_dims = fieldset(obj.get("face_fields"), f)
        tex = obj.get("texcoords")
        ftex = obj.get("face_texcoords")
        return cls(shape(obj["vertices"], v, 3), shape(obj["faces"], f, 3, int), fields, dims,
                   face_fields, face_dims,
                   shape(tex, len(tex) // 2, 2) if tex is not None else None,
                   shape(ftex, f, 3, int) if ftex is not None else None,
                   obj.get("stats") or {}, job)


def _retry_after_seconds(value):
    """Retry-After as delay-seconds or an HTTP-date; None when absent or unreadable."""
    if value is None:
        return None
    value = value.strip()
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(value)
        return max(0.0, when.timestamp() - time.time())
    except (TypeError, ValueError, IndexError, OverflowError):
        return None


def _id_of(x, what):
    if isinstance(x, dict):
        if "id" not in x:
            raise ValueError(f"{what}: the object has no id")
        return x["id"]
    if isinstance(x, str):
        return x
    raise TypeError(f"{what}: want an id or the object the API returned, got {type(x).__name__}")


class _SinkError(Exception):
    """Writing a download to the caller's file failed: its OSError, not a network error."""

    def __init__(self, error):
        super().__init__(error)
        self.error = error


class _Answer:
    def __init__(self, status, headers, body, url):
        self.status = status
        self.headers = headers  # http.client.HTTPMessage (case-insensitive get)
        self.body = body
        self.url = url

    def header(self, name):
        return self.headers.get(name) if self.headers is not None else None

    def json(self):
        try:
            return json.loads(self.body)
        except ValueError as e:
            raise _client_error("bad-response", "Answer is not JSON",
                                f"{self.url}: {e}: {self.body[:120]!r}") from None


class Client:
    """A meshd daemon's address. Thread-safe: every request opens its own connection.

    base_url: "http://HOST:PORT" (a path prefix is kept). token: the bearer token (or
    token_file: a file holding it). timeout: seconds for each request's connect and reads
    (POST /v1/process waits for the job: give it room). retries: how many times a 429/503
    answer with Retry-After is retried. max_retry_wait: the longest single wait for it.
    numpy: None (arrays when numpy imports), True, False (lists)."""

    def __init__(self, base_url="http://127.0.0.1:8080", token=None, token_file=None,
                 timeout=300.0, retries=3, max_retry_wait=60.0, numpy=None):
        self.base_url = base_url.rstrip("/")
        if token is None and token_file:
            with open(token_file, encoding="utf-8") as f:
                token = f.read().strip()
        self.token = token
        self.timeout = timeout
        self.retries = retries
        self.max_retry_wait = max_retry_wait
        self.numpy = numpy
        self.sleep = time.sleep  # replaceable, for tests and event loops

    # ---- transport ----

    def _request(self, method, path, body=None, headers=None, query=None, sink=None,
                 timeout=None, retries=None):
        """One API call with the Retry-After retries; returns an _Answer (2xx or 304) or
        raises MeshdError. body: bytes or a callable returning a fresh file object.
        sink: a binary file to stream a 2xx body into (its length is checked)."""
        url = self.base_url + path
        if query:
            url += "?" + urllib.parse.urlencode(query)
        retries = self.retries if retries is None else retries
        attempt = 0
        while True:
            ans = self._once(method, url, body, headers, sink, timeout)
            if 200 <= ans.status < 300 or ans.status == 304:
                return ans
            err = self._problem(ans)
            if (ans.status in (429, 503) and err.retry_after is not None
                    and attempt < retries):
                attempt += 1
                self.sleep(min(err.retry_after, self.max_retry_wait))
                continue
            raise err

    def _once(self, method, url, body, headers, sink, timeout):
        hdrs = {"Accept": "application/json, application/problem+json;q=0.9, */*;q=0.5",
                "User-Agent": f"meshd-client-python/{__version__}"}
        hdrs.update(headers or {})
        if self.token:
            hdrs["Authorization"] = f"Bearer {self.token}"
        data = body() if callable(body) else body
        if hasattr(data, "seek"):  # a file: send its length so the daemon can check it early
            pos = data.tell()
            data.seek(0, io.SEEK_END)
            hdrs["Content-Length"] = str(data.tell() - pos)
            data.seek(pos)
        req = urllib.request.Request(url, data=data, headers=hdrs, method=method)
        timeout = self.timeout if timeout is None else timeout
        try:
            try:
                resp = urllib.request.urlopen(req, timeout=timeout)
            except urllib.error.HTTPError as e:
                resp = e  # an error answer: its body is the problem
            with resp:
                ok = 200 <= resp.status < 300
                out = sink if (sink is not None and ok) else io.BytesIO()
                self._read_body(resp, out, url)
                return _Answer(resp.status, resp.headers,
                               None if out is sink else out.getvalue(), url)
        except MeshdError:
            raise
        except _SinkError as e:
            raise e.error from None
        except (http.client.IncompleteRead, ConnectionError) as e:
            raise _client_error("incomplete", "Download interrupted",
                                f"{method} {url}: the connection ended early ({e!r})") from None
        except (urllib.error.URLError, OSError, http.client.HTTPException) as e:
            reason = getattr(e, "reason", e)
            raise _client_error("connection", "No answer from meshd",
                                f"{method} {url}: {reason}") from None
        finally:
            if hasattr(data, "close"):
                data.close()

    @staticmethod
    def _read_body(resp, out, url):
        """Copy the body into out and check it against Content-Length (http.client's
        chunked reads already fail on a cut chunked body). Returns the byte count."""
        n = 0
        while True:
            chunk = resp.read(1 << 16)
            if not chunk:
                break
            try:
                out.write(chunk)
            except OSError as e:  # the caller's file, not the connection
                raise _SinkError(e) from None
            n += len(chunk)
        length = resp.headers.get("Content-Length")
        if length is not None and resp.headers.get("Content-Encoding") in (None, "identity"):
            try:
                want = int(length)
            except ValueError:
                want = None
            if want is not None and n != want:
                raise _client_error("incomplete", "Download interrupted",
                                    f"{url}: got {n} of the {want} bytes of Content-Length")
        return n

    @staticmethod
    def _problem(ans):
        retry = _retry_after_seconds(ans.header("Retry-After"))
        ctype = (ans.header("Content-Type") or "").split(";")[0].strip().lower()
        try:
            p = json.loads(ans.body) if ans.body else None
        except ValueError:
            p = None
        if isinstance(p, dict) and (ctype.endswith("+json") or ctype.endswith("/json")) \
                and ("type" in p or "title" in p):
            p.setdefault("status", ans.status)
            p.setdefault("title", "HTTP %d" % ans.status)
            p.setdefault("detail", "")
            job = ans.header("X-Meshd-Job")
            return MeshdError(p, retry_after=retry, job={"id": job} if job else None)
        text = (ans.body or b"")[:200].decode("utf-8", "replace").strip()
        return MeshdError({"type": CLIENT_PREFIX + "http-error", "status": ans.status,
                           "title": f"HTTP {ans.status} (not a problem answer)",
                           "detail": f"{ans.url}: {ctype or 'no content type'}: {text}"},
                          retry_after=retry)

    def _json(self, method, path, obj=None, key=None, **kw):
        body = None
        headers = _with_key({}, key)
        if obj is not None:
            body = json.dumps(obj).encode()
            headers["Content-Type"] = "application/json"
        return self._request(method, path, body=body, headers=headers, **kw)

    @staticmethod
    def _mesh_body(mesh, content_type):
        """(body, content type) for an upload: a path, bytes, str (file text) or a binary
        file object."""
        if isinstance(mesh, (bytes, bytearray, memoryview)):
            data = bytes(mesh)
            return data, content_type or _sniff(data)
        if isinstance(mesh, os.PathLike) or (isinstance(mesh, str) and "\n" not in mesh):
            path = os.fspath(mesh)
            ext = os.path.splitext(path)[1].lower().lstrip(".")
            open(path, "rb").close()  # a missing file fails here, not as a network error
            return (lambda: open(path, "rb")), content_type or _CONTENT_TYPES.get(
                ext, "application/octet-stream")
        if isinstance(mesh, str):
            return mesh.encode(), content_type or "model/obj"
        if hasattr(mesh, "read"):
            data = mesh.read()
            return data, content_type or _sniff(data)
        raise TypeError("mesh: want a path, bytes, str or a binary file object")

    def _download_to(self, out, method, path, **kw):
        """Stream a 2xx body into out (a binary file, or a path written through PATH.part
        and renamed only once the whole body has arrived). Returns out."""
        if hasattr(out, "write"):
            self._request(method, path, sink=out, **kw)
            return out
        tmp = f"{os.fspath(out)}.part"
        try:
            with open(tmp, "wb") as f:
                self._request(method, path, sink=f, **kw)
            os.replace(tmp, out)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        return out

    # ---- the API ----

    def health(self):
        """GET /v1/health: the daemon's state (workers, queue, ...)."""
        return self._json("GET", "/v1/health").json()

    def ready(self):
        """True when /v1/ready says the daemon accepts work, False when it answers 503."""
        try:
            self._json("GET", "/v1/ready", retries=0)
            return True
        except MeshdError as e:
            if e.status == 503:
                return False
            raise

    def operations(self):
        """GET /v1/operations: the list of operations with their params and fields."""
        return self._json("GET", "/v1/operations").json()["operations"]

    def upload(self, mesh, content_type=None, idempotency_key=None):
        """POST /v1/meshes. mesh: a path (OBJ, PLY, DRC by extension), bytes, the file's
        text, or a binary file object. Returns the mesh facts (with "id").
        idempotency_key (upload, submit, process): sent as Idempotency-Key; a retry with
        the same key gets the first answer again instead of a second mesh or job."""
        body, ctype = self._mesh_body(mesh, content_type)
        return self._request("POST", "/v1/meshes", body=body,
                             headers=_with_key({"Content-Type": ctype}, idempotency_key)).json()

    def mesh(self, mesh):
        """GET /v1/meshes/{id}: the facts of a stored mesh (id or facts dict)."""
        return self._json("GET", f"/v1/meshes/{_mesh_id(mesh)}").json()

    def delete_mesh(self, mesh):
        """DELETE /v1/meshes/{id}."""
        self._json("DELETE", f"/v1/meshes/{_mesh_id(mesh)}")

    def submit(self, mesh, operation, params=None, idempotency_key=None):
        """POST /v1/jobs. mesh: an id, the facts from upload(), or a succeeded job (its
        result is the input: jobs chain). operation: a name, or a pipeline: a list of
        steps, each a name, an (operation, params) pair or {"operation", "params"}, run in
        one job each on the previous step's output. params: {name: value}, JSON typed.
        Returns the job (status "queued" or later). A full queue (429) is retried after
        Retry-After."""
        body = {"mesh": _mesh_id(mesh)}
        if isinstance(operation, (list, tuple)):
            steps = []
            for st in operation:
                if isinstance(st, str):
                    st = {"operation": st}
                elif isinstance(st, (list, tuple)):
                    st = {"operation": st[0], "params": st[1]} if len(st) > 1 and st[1] else {"operation": st[0]}
                steps.append(st)
            body["steps"] = steps
        else:
            body["operation"] = operation
            if params:
                body["params"] = params
        return self._json("POST", "/v1/jobs", body, key=idempotency_key).json()

    def job(self, job):
        """GET /v1/jobs/{id}: the job now."""
        return self._json("GET", f"/v1/jobs/{_id_of(job, 'job')}").json()

    def cancel(self, job):
        """DELETE /v1/jobs/{id}: cancel a queued job (canceled at once) or a running one
        (canceled at its next progress point: wait() for it). Returns the job. A finished
        job raises MeshdError (409 conflict)."""
        return self._json("DELETE", f"/v1/jobs/{_id_of(job, 'job')}").json()

    def events(self, job, timeout=None):
        """GET /v1/jobs/{id}/events: the job's progress as it happens, an iterator of
        {"event", "data", "id"}: "progress" events (data: {"id", "status", "stage",
        "progress"}) and, last, one "end" event whose data is the job. None when the daemon
        answers other than with an event stream (one without the route: poll job()).
        timeout: seconds a read may wait (default: the client's; the daemon sends a
        keep-alive after 10 s of silence); a read past it raises socket.timeout (TimeoutError)."""
        url = f"{self.base_url}/v1/jobs/{_id_of(job, 'job')}/events"
        hdrs = {"Accept": "text/event-stream", "User-Agent": f"meshd-client-python/{__version__}"}
        if self.token:
            hdrs["Authorization"] = f"Bearer {self.token}"
        req = urllib.request.Request(url, headers=hdrs)
        try:
            resp = urllib.request.urlopen(req, timeout=self.timeout if timeout is None else timeout)
        except urllib.error.HTTPError as e:
            e.close()
            return None
        except (urllib.error.URLError, OSError, http.client.HTTPException) as e:
            raise _client_error("connection", "No answer from meshd",
                                f"GET {url}: {getattr(e, 'reason', e)}") from None
        if resp.headers.get_content_type() != "text/event-stream":
            resp.close()
            return None
        return _event_stream(resp, url)

    def wait(self, job, timeout=None, interval=0.05, max_interval=1.0, on_progress=None,
             stream=True):
        """Wait until the job ends; return it when it succeeded.

        A failed or canceled job raises MeshdError with the job's problem (job-canceled,
        job-timeout, unprocessable-mesh, ...) and the job in .job. timeout: seconds
        (None: no limit); past it, MeshdError "urn:meshd:client:timeout" (the job goes
        on: cancel() it if it is not wanted). It follows the job's event stream (events():
        on_progress gets {"id", "status", "stage", "progress"} per event) and polls where
        the daemon has none, where the stream is cut before the job's end (a cluster's
        replica died) or with stream=False: the interval grows from `interval` by
        half each poll up to `max_interval`, a Retry-After on an answer lengthens it, and
        on_progress(job) is called after every poll."""
        job_id = _id_of(job, "job")
        deadline = None if timeout is None else time.monotonic() + timeout
        if stream:
            last = None
            it = self.events(job_id, timeout=None if timeout is None else min(timeout, 30.0))
            try:
                for ev in it or ():
                    if ev["event"] == "end":
                        return _job_outcome(ev["data"])
                    last = ev["data"]
                    if on_progress is not None:
                        on_progress(last)
                    if deadline is not None and time.monotonic() >= deadline:
                        raise TimeoutError
            except TimeoutError:
                if deadline is None or time.monotonic() < deadline:
                    raise _client_error("connection", "Event stream went quiet",
                                        f"job {job_id}: no event nor keep-alive for 30 s") from None
                raise _wait_timeout(job_id, last, timeout) from None
            except MeshdError as e:
                # a stream cut (the replica serving it died, a proxy's timeout) is not the
                # job's end: polling, through any replica, takes over
                if e.slug != "incomplete":
                    raise
            finally:
                if it is not None:
                    it.close()
        delay = interval
        while True:
            ans = self._json("GET", f"/v1/jobs/{job_id}")
            j = ans.json()
            if on_progress is not None:
                on_progress(j)
            if j.get("status") in FINISHED:
                return _job_outcome(j)
            pause = delay
            ra = _retry_after_seconds(ans.header("Retry-After"))
            if ra is not None:
                pause = max(pause, min(ra, self.max_retry_wait))
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise _wait_timeout(job_id, j, timeout)
                pause = min(pause, left)
            self.sleep(pause)
            delay = min(delay * 1.5, max_interval)

    def result(self, source, format="json", out=None, numpy=None, raw=False, options=None):
        """Download a mesh: a succeeded job's result (job dict), a mesh id, or mesh facts.

        format: "json" (parsed into a Mesh, with the job's stats when given the job),
        "obj", "ply", "drc", "gltf", "glb" (the file's bytes, a Download). raw=True: the bytes for json
        too. out: a path or binary file to write the bytes to instead (any format; a path
        is written as PATH.part and renamed once complete; returns out). options: output
        options sent in the query, e.g. {"draco_qp": 0} (Draco quantization bits, 0 =
        lossless), "draco_cl" (compression level), "draco_vertex_id", "draco_gltf" (True:
        gltf/glb with KHR_draco_mesh_compression). A job that did not succeed raises
        MeshdError with its problem (it is never read as an empty result)."""
        job = None
        if isinstance(source, dict) and "status" in source and "operation" in source:
            job = _job_outcome(source)
            mesh_id = (job.get("result") or {}).get("mesh")
            if not mesh_id:
                raise _client_error("bad-response", "Job has no result",
                                    f"job {job.get('id')} succeeded without a result mesh")
        else:
            mesh_id = _mesh_id(source)
        path = f"/v1/meshes/{mesh_id}/data"
        query = dict(_text_params(options))
        if format:
            query["format"] = format
        if out is not None:
            return self._download_to(out, "GET", path, query=query)
        ans = self._request("GET", path, query=query)
        if format != "json" or raw:
            return Download(ans.body, job.get("id") if job else None, ans.header("Content-Type"))
        m = Mesh.from_json(ans.json(), numpy=self.numpy if numpy is None else numpy,
                           job=job.get("id") if job else None)
        if job and not m.stats:
            m.stats = (job.get("result") or {}).get("stats") or {}
        return m

    def picture(self, job, out=None):
        """GET /v1/jobs/{id}/picture: a succeeded job's picture (remesh: its importance map)
        as PNG bytes (a Download), or written to out (a path or binary file; returns out).
        A job without one raises MeshdError (404 not-found)."""
        job = _job_outcome(job) if isinstance(job, dict) and "status" in job else job
        path = f"/v1/jobs/{_id_of(job, 'job')}/picture"
        if out is not None:
            return self._download_to(out, "GET", path)
        ans = self._request("GET", path)
        return Download(ans.body, _id_of(job, "job"), ans.header("Content-Type"))

    def process(self, mesh, operation, params=None, format="json", out=None, numpy=None,
                timeout=None, raw=False, idempotency_key=None):
        """POST /v1/process: upload, run and download in one round trip.

        mesh: as for upload(). operation: a name, or a pipeline "smooth,remesh,curvature"
        (params then name a step's as "STEP.NAME": "smooth.iterations", "2.method").
        params: {name: value} (sent as text, typed by the daemon;
        the output options of result(), such as draco_qp, go here too).
        format: "json" (a Mesh with its stats and .job), "obj", "ply", "drc", "gltf", "glb" (bytes: a
        Download with .job), or None (the upload's format, as bytes). raw=True: the bytes
        for json too. out: write the bytes there instead (returns out). timeout: seconds
        for this request (default: the client's). A failed job
        raises MeshdError with its problem (its job id in .job["id"])."""
        query = {"operation": operation}
        if format:
            query["format"] = format
        query.update(_text_params(params))
        body, ctype = self._mesh_body(mesh, None)
        kw = dict(body=body, headers=_with_key({"Content-Type": ctype}, idempotency_key), query=query,
                  timeout=timeout)
        if out is not None:
            return self._download_to(out, "POST", "/v1/process", **kw)
        ans = self._request("POST", "/v1/process", **kw)
        job_id = ans.header("X-Meshd-Job")
        if format != "json" or raw:
            return Download(ans.body, job_id, ans.header("Content-Type"))
        return Mesh.from_json(ans.json(), numpy=self.numpy if numpy is None else numpy,
                              job=job_id)


def _wait_timeout(job_id, j, timeout):
    """The error of a wait() past its timeout, j the job's state last seen (or None)."""
    j = j or {}
    return _client_error("timeout", "Timed out waiting for the job",
                         f"job {job_id} is still {j.get('status')} (progress {j.get('progress')}, "
                         f"stage {j.get('stage')!r}) after {timeout} s", job=j or {"id": job_id})


def _with_key(headers, key):
    """headers with Idempotency-Key: key when there is one."""
    if key:
        headers["Idempotency-Key"] = key
    return headers


def _event_stream(resp, url):
    """The events of an open text/event-stream response, until its "end" event."""
    with resp:
        ev, data = {}, []
        while True:
            try:
                raw = resp.readline()
            except (http.client.IncompleteRead, ConnectionError) as e:
                raise _client_error("incomplete", "Event stream interrupted", f"GET {url}: {e!r}") from None
            if not raw:
                raise _client_error("incomplete", "Event stream interrupted",
                                    f"GET {url}: the stream ended before the job did")
            line = raw.decode("utf-8").rstrip("\r\n")
            if line:
                if not line.startswith(":"):
                    key, _, value = line.partition(":")
                    value = value[1:] if value.startswith(" ") else value
                    if key == "data":
                        data.append(value)
                    else:
                        ev[key] = value
                continue
            if data:  # a blank line ends an event
                try:
                    payload = json.loads("\n".join(data))
                except ValueError as e:
                    raise _client_error("bad-response", "Event is not JSON", f"GET {url}: {e}") from None
                out = {"event": ev.get("event", "message"), "data": payload, "id": ev.get("id")}
                yield out
                if out["event"] == "end":
                    return
            ev, data = {}, []


def _text_params(params):
    """Query parameters as text: booleans as true/false, lists (points nested or flat) as
    numbers separated by commas."""
    def flat(v):
        for x in v:
            if isinstance(x, (list, tuple)):
                yield from flat(x)
            else:
                yield x

    def text(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return ",".join(repr(x) if isinstance(x, float) else str(x) for x in flat(v))
        if hasattr(v, "tolist"):  # a numpy array
            return text(v.tolist())
        return str(v)
    return [(k, text(v)) for k, v in (params or {}).items()]


def _mesh_id(x):
    """The mesh id of an id, mesh facts, or a succeeded job (its result mesh)."""
    if isinstance(x, dict) and "status" in x and "operation" in x:
        j = _job_outcome(x)
        return (j.get("result") or {}).get("mesh")
    return _id_of(x, "mesh")


def _job_outcome(j):
    """The job if it succeeded; else MeshdError with its problem."""
    status = j.get("status")
    if status == "succeeded":
        return j
    if status in ("failed", "canceled"):
        p = j.get("error") or {}
        if not isinstance(p, dict) or not p:
            p = {"type": PROBLEM_PREFIX + ("job-canceled" if status == "canceled" else "internal"),
                 "title": f"Job {status}", "status": None,
                 "detail": f"job {j.get('id')} {status} without an error object"}
        return _raise(MeshdError(p, job=j))
    raise _client_error("not-finished", "Job has not finished",
                        f"job {j.get('id')} is {status}: wait() for it first", job=j)


def _raise(e):
    raise e


def _sniff(data):
    head = bytes(data[:16])
    if head.startswith(b"ply"):
        return "application/x-ply"
    if head.startswith(b"DRACO"):
        return "application/x-draco"
    return "application/octet-stream"
