"""python3 -m meshd_client: the client's verbs from the command line.

    python3 -m meshd_client [--url URL] [--token-file FILE] COMMAND ...

    health | ops                              the daemon's state, the operation table
    upload FILE                               mesh facts (JSON) on stdout
    submit MESH_ID OPERATION [-p NAME=VALUE]  the job (JSON)
    wait JOB_ID [--timeout S]                 the finished job (JSON)
    result MESH_ID [--format F] [-o OUT]      the mesh (default: json to stdout)
    result --job JOB_ID [--format F] [-o OUT] a succeeded job's result
    cancel JOB_ID                             the job after the cancel request
    process OPERATION INPUT OUTPUT [-p NAME=VALUE]... [--format F]
                                              one round trip; the job's stats on stdout

URL defaults to $MESHD_URL or http://127.0.0.1:8080; the token comes from --token-file or
$MESHD_TOKEN. OUTPUT or OUT "-" is stdout; the format follows its extension unless given.
Exit codes, as for `meshd process`: 0 done, 2 bad usage or parameters, 3 the mesh was
refused (invalid, too large, unsupported type), 4 the job failed, was canceled or timed
out, 5 anything else (no answer, an interrupted download, a server error).
"""
import argparse
import json
import os
import sys

from . import Client, MeshdError


def _params(pairs):
    """NAME=VALUE pairs, the values typed as JSON where they parse (5, 0.5, true), else
    strings (cotan)."""
    out = {}
    for p in pairs or []:
        if "=" not in p:
            raise SystemExit(f"meshd_client: --param {p!r}: want NAME=VALUE")
        k, v = p.split("=", 1)
        try:
            out[k] = json.loads(v)
        except ValueError:
            out[k] = v
        if not isinstance(out[k], (int, float, bool, str)):
            out[k] = v
    return out


def _exit_code(e):
    slug = e.slug
    if slug in ("invalid-parameter", "unknown-operation", "bad-request", "invalid-json"):
        return 2
    if slug in ("invalid-mesh", "payload-too-large", "mesh-too-large",
                "unsupported-media-type"):
        return 3
    if e.job is not None or slug in ("unprocessable-mesh", "job-timeout", "job-canceled",
                                     "job-interrupted", "timeout"):
        return 4
    return 5


def _format_of(path, given):
    if given:
        return given
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    return ext if ext in ("obj", "ply", "json", "drc", "gltf", "glb") else None


def _print(obj):
    json.dump(obj, sys.stdout, indent=None if not sys.stdout.isatty() else 2)
    sys.stdout.write("\n")


def main(argv=None):
    # the meshd-client console script (pip install), or python3 -m meshd_client
    prog = os.path.basename(sys.argv[0]) if not sys.argv[0].endswith("__main__.py") else "python3 -m meshd_client"
    ap = argparse.ArgumentParser(prog=prog,
                                 description="meshd HTTP client (docs/http.md)")
    ap.add_argument("--url", default=os.environ.get("MESHD_URL", "http://127.0.0.1:8080"))
    ap.add_argument("--token-file")
    ap.add_argument("--timeout", type=float, default=300.0,
                    help="seconds for one request (process waits for the job)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("health")
    sub.add_parser("ops")
    s = sub.add_parser("upload")
    s.add_argument("file")
    s = sub.add_parser("submit")
    s.add_argument("mesh")
    s.add_argument("operation")
    s.add_argument("-p", "--param", action="append")
    s = sub.add_parser("wait")
    s.add_argument("job")
    s.add_argument("--timeout", dest="wait_timeout", type=float)
    s = sub.add_parser("result")
    s.add_argument("mesh", nargs="?")
    s.add_argument("--job")
    s.add_argument("--format")
    s.add_argument("-o", "--output", default="-")
    s = sub.add_parser("cancel")
    s.add_argument("job")
    s = sub.add_parser("process")
    s.add_argument("operation")
    s.add_argument("input")
    s.add_argument("output")
    s.add_argument("-p", "--param", action="append")
    s.add_argument("--format")
    a = ap.parse_args(argv)

    token = os.environ.get("MESHD_TOKEN") if not a.token_file else None
    c = Client(a.url, token=token, token_file=a.token_file, timeout=a.timeout)
    try:
        if a.cmd == "health":
            _print(c.health())
        elif a.cmd == "ops":
            _print({"operations": c.operations()})
        elif a.cmd == "upload":
            _print(c.upload(sys.stdin.buffer.read() if a.file == "-" else a.file))
        elif a.cmd == "submit":
            _print(c.submit(a.mesh, a.operation, _params(a.param)))
        elif a.cmd == "wait":
            _print(c.wait(a.job, timeout=a.wait_timeout))
        elif a.cmd == "cancel":
            _print(c.cancel(a.job))
        elif a.cmd == "result":
            if bool(a.mesh) == bool(a.job):
                ap.error("result: give MESH_ID or --job JOB_ID")
            src = c.job(a.job) if a.job else a.mesh
            fmt = _format_of(a.output, a.format) or "json"
            c.result(src, format=fmt, out=sys.stdout.buffer if a.output == "-" else a.output)
            sys.stdout.flush()
        elif a.cmd == "process":
            fmt = _format_of(a.output, a.format) or _format_of(a.input, None)
            if not fmt:
                ap.error("process: give --format (OUTPUT and INPUT have no known extension)")
            src = sys.stdin.buffer.read() if a.input == "-" else a.input
            if a.output == "-":
                c.process(src, a.operation, _params(a.param), format=fmt,
                          out=sys.stdout.buffer)
                sys.stdout.flush()
            else:
                data = c.process(src, a.operation, _params(a.param), format=fmt, raw=True)
                with open(a.output + ".part", "wb") as f:
                    f.write(data)
                os.replace(a.output + ".part", a.output)
                _print(((c.job(data.job) if data.job else {}).get("result") or {})
                       .get("stats", {}))
        return 0
    except MeshdError as e:
        sys.stderr.write(f"meshd_client: {e}\n")
        return _exit_code(e)
    except BrokenPipeError:  # stdout closed early (| head): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:
        sys.stderr.write(f"meshd_client: {e}\n")
        return 5


if __name__ == "__main__":
    sys.exit(main())
