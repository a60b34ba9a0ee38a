"""The static route (server/routes_static.c): the web viewer's files at `/`.

A daemon with --web-dir on a small tree made here (files, a subdirectory, a hidden file,
a symlink out of the tree, a file next to the tree) is asked for every kind of path over
raw sockets, so that no client library normalizes `..` away first. Checks: Content-Type
per extension, 404 problem for a missing file, no path traversal in any spelling (the
file next to the tree and /etc/passwd never come back), no symlink followed out, no
hidden files, no directory listing, 405 with Allow for POST, HEAD, ETag/304, API routes
unaffected, and a daemon whose web directory has no bundle answers `/` with a 404 page
that says to run `make web`.

    python3 tests/api/test_static.py build/meshd

Stdlib only; closes with "static: N passed, N failed".
"""
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time

MESHD = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "build/meshd")
passed = failed = 0


def check(name, ok, detail=""):
    global passed, failed
    if ok:
        passed += 1
    else:
        failed += 1
    print(f"{'ok  ' if ok else 'FAIL'} {name}{'' if ok or not detail else ': ' + str(detail)}")


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def raw(port, method, path, headers=None):
    """(status, headers dict lower-cased, body) of one request sent byte for byte."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    lines = [f"{method} {path} HTTP/1.1", "Host: 127.0.0.1", "Connection: close"]
    lines += [f"{k}: {v}" for k, v in (headers or {}).items()]
    s.sendall(("\r\n".join(lines) + "\r\n\r\n").encode("latin-1"))
    data = b""
    while True:
        chunk = s.recv(65536)
        if not chunk:
            break
        data += chunk
    s.close()
    head, _, body = data.partition(b"\r\n\r\n")
    status_line, *header_lines = head.decode("latin-1").split("\r\n")
    hdrs = {}
    for h in header_lines:
        k, _, v = h.partition(":")
        hdrs[k.strip().lower()] = v.strip()
    return int(status_line.split()[1]), hdrs, body


SANITIZER_MARKS = (b"ERROR: AddressSanitizer", b"LeakSanitizer", b"runtime error:")


class Daemon:
    def __init__(self, *args):
        self.port = free_port()
        self.log = tempfile.TemporaryFile()
        self.p = subprocess.Popen([MESHD, "serve", "--listen", f"127.0.0.1:{self.port}",
                                   "--workers", "1", *args],
                                  stdout=subprocess.DEVNULL, stderr=self.log)
        for _ in range(200):
            try:
                if raw(self.port, "GET", "/v1/ready")[0] == 200:
                    return
            except OSError:
                time.sleep(0.025)
        raise RuntimeError("the daemon did not start: " + self.text().decode(errors="replace"))

    def text(self):
        self.log.seek(0)
        return self.log.read()

    def stop(self, label):
        self.p.terminate()
        try:
            rc = self.p.wait(10)
        except subprocess.TimeoutExpired:
            self.p.kill()
            rc = "killed"
        log = self.text()
        marks = [m.decode() for m in SANITIZER_MARKS if m in log]
        check(f"{label}: the daemon exits 0 on SIGTERM, no sanitizer report", rc == 0 and not marks,
              f"exit {rc} {marks}")


def is_problem_404(r):
    status, hdrs, body = r
    if status != 404 or hdrs.get("content-type") != "application/problem+json":
        return False
    try:
        return json.loads(body).get("type", "").endswith(":not-found")
    except ValueError:
        return False


def main():
    tmp = tempfile.mkdtemp(prefix="meshd-static-")
    web = os.path.join(tmp, "web")
    os.makedirs(os.path.join(web, "sub"))
    files = {"index.html": b"<!doctype html><title>viewer</title>", "app.js": b"console.log(1)",
             "style.css": b"body{}", "sub/data.json": b"{}", "app.js.map": b"{}",
             "icon.svg": b"<svg/>", "blob.bin": b"\0\1\2", ".hidden": b"hidden"}
    for name, data in files.items():
        with open(os.path.join(web, name), "wb") as f:
            f.write(data)
    with open(os.path.join(tmp, "secret.txt"), "wb") as f:
        f.write(b"SECRET-NEXT-TO-THE-TREE")
    os.symlink("/etc/passwd", os.path.join(web, "passwd"))
    os.symlink(tmp, os.path.join(web, "up"))          # a symlinked directory leading out
    d = Daemon("--web-dir", web)
    try:
        for path, ctype in [("/", "text/html; charset=utf-8"), ("/index.html", "text/html; charset=utf-8"),
                            ("/app.js", "text/javascript; charset=utf-8"), ("/style.css", "text/css; charset=utf-8"),
                            ("/sub/data.json", "application/json"), ("/app.js.map", "application/json"),
                            ("/icon.svg", "image/svg+xml"), ("/blob.bin", "application/octet-stream")]:
            status, hdrs, body = raw(d.port, "GET", path)
            name = "index.html" if path == "/" else path[1:]
            check(f"GET {path}: 200 {ctype}", status == 200 and hdrs.get("content-type") == ctype
                  and body == files[name], f"{status} {hdrs.get('content-type')}")
        status, hdrs, _ = raw(d.port, "GET", "/app.js")
        check("nosniff and revalidation headers", hdrs.get("x-content-type-options") == "nosniff"
              and hdrs.get("cache-control") == "no-cache" and hdrs.get("etag"), hdrs)
        etag = hdrs.get("etag", "")
        status, _, body = raw(d.port, "GET", "/app.js", {"If-None-Match": etag})
        check("If-None-Match: 304", status == 304 and body == b"", status)
        status, hdrs, body = raw(d.port, "HEAD", "/app.js")
        check("HEAD: 200, no body", status == 200 and body == b"", (status, body))
        check("missing file: 404 problem", is_problem_404(raw(d.port, "GET", "/nope.js")))
        tricks = ["/../secret.txt", "/..%2fsecret.txt", "/%2e%2e/secret.txt", "/%2e%2e%2fsecret.txt",
                  "/sub/../../secret.txt", "/sub/..%2f..%2fsecret.txt", "/./index.html", "//etc/passwd",
                  "/%2fetc%2fpasswd", "/..\\secret.txt", "/..%5csecret.txt",
                  "/passwd", "/up/secret.txt", "/up/../secret.txt", "/.hidden", "/sub/", "/sub",
                  "/%252e%252e/secret.txt", "/" + "a/" * 300 + "x", "/~/secret.txt",
                  "/../../../../../../etc/passwd", "/sub/%2e%2e/%2e%2e/%2e%2e/etc/passwd"]
        leaks = []
        for path in tricks:
            r = raw(d.port, "GET", path)
            if b"SECRET-NEXT" in r[2] or b"root:" in r[2]:
                leaks.append(path)
            elif not is_problem_404(r) and r[0] != 400:
                leaks.append(f"{path} -> {r[0]} {r[1].get('content-type')}")
        check(f"{len(tricks)} traversal, symlink, hidden and directory paths: 404, nothing leaks",
              not leaks, leaks)
        # libmicrohttpd decodes %00 and the path ends there: at most a file of the tree
        leaks = [p for p in ["/%00", "/index.html%00.js", "/%00/../secret.txt", "/sub%00/../../secret.txt"]
                 if any(m in raw(d.port, "GET", p)[2] for m in (b"SECRET-NEXT", b"root:"))]
        check("%00 in the path never reaches outside the tree", not leaks, leaks)
        status, hdrs, _ = raw(d.port, "POST", "/index.html", {"Content-Length": "0"})
        check("POST /index.html: 405 with Allow GET, HEAD", status == 405 and "GET" in hdrs.get("allow", "")
              and "POST" not in hdrs.get("allow", ""), (status, hdrs.get("allow")))
        check("API routes unaffected (/v1/nope is still no route)", is_problem_404(raw(d.port, "GET", "/v1/nope")))
        status, _, body = raw(d.port, "GET", "/v1/health")
        check("GET /v1/health still the API", status == 200 and b'"status"' in body, status)
    finally:
        d.stop("serving files")

    empty = os.path.join(tmp, "empty")
    os.makedirs(empty)
    for label, webdir in [("an empty --web-dir", empty), ("a missing --web-dir", os.path.join(tmp, "none"))]:
        d = Daemon("--web-dir", webdir)
        try:
            status, hdrs, body = raw(d.port, "GET", "/")
            check(f"{label}: / is a 404 page saying to run make web", status == 404
                  and hdrs.get("content-type", "").startswith("text/html") and b"make web" in body,
                  (status, hdrs.get("content-type"), body[:80]))
            check(f"{label}: /app.js is a 404 problem", is_problem_404(raw(d.port, "GET", "/app.js")))
        finally:
            d.stop(label)

    # MESHD_WEB_DIR is the flag's environment twin
    env_port = free_port()
    p = subprocess.Popen([MESHD, "serve", "--listen", f"127.0.0.1:{env_port}", "--workers", "1"],
                         env=dict(os.environ, MESHD_WEB_DIR=web), stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    try:
        r = None
        for _ in range(200):
            try:
                r = raw(env_port, "GET", "/app.js")
                break
            except OSError:
                time.sleep(0.025)
        check("MESHD_WEB_DIR sets the web directory", r is not None and r[0] == 200 and r[2] == files["app.js"])
    finally:
        p.terminate()
        p.wait(10)
    shutil.rmtree(tmp, ignore_errors=True)
    print(f"static: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
