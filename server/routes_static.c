/* GET / and every other path outside /v1/: the web viewer's built files (clients/web,
 * `make web`) from --web-dir. Safe by construction: the path is checked segment by
 * segment (only [A-Za-z0-9._~-], no segment starting with '.', so no "..", no hidden
 * files), opened with O_NOFOLLOW, must be a regular file, and its real path must lie
 * under the real web directory (a symlinked directory cannot lead out). Anything else is
 * 404 not-found, the same answer as for a file that does not exist. When the directory
 * has no index.html, `/` answers 404 with a short page saying to run `make web`. */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "reply.h"
#include "router.h"

#define MAX_STATIC_BYTES (64u << 20)

static const struct {
    const char *ext, *type;
} types[] = {
    {".html", "text/html; charset=utf-8"},
    {".js", "text/javascript; charset=utf-8"},
    {".mjs", "text/javascript; charset=utf-8"},
    {".css", "text/css; charset=utf-8"},
    {".json", "application/json"},
    {".map", "application/json"},
    {".svg", "image/svg+xml"},
    {".png", "image/png"},
    {".jpg", "image/jpeg"},
    {".ico", "image/x-icon"},
    {".wasm", "application/wasm"},
    {".txt", "text/plain; charset=utf-8"},
    {".obj", "model/obj"},
};

static const char *content_type(const char *path)
{
    const char *dot = strrchr(path, '.');
    const char *slash = strrchr(path, '/');
    if (dot && (!slash || dot > slash))
        for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
            if (strcmp(dot, types[i].ext) == 0) return types[i].type;
    return "application/octet-stream";
}

/* Whether the decoded URL path names a file we may serve: "/" then segments of
 * [A-Za-z0-9._~-] that do not start with '.', separated by single slashes (a trailing
 * slash means the directory's index.html). */
static bool path_ok(const char *path)
{
    if (path[0] != '/') return false;
    const char *p = path + 1;
    bool segment_start = true;
    for (; *p; p++) {
        char ch = *p;
        if (ch == '/') {
            if (segment_start) return false;   /* "//" */
            segment_start = true;
            continue;
        }
        bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                  (ch >= '0' && ch <= '9') || ch == '_' || ch == '-' || ch == '~' || ch == '.';
        if (!ok || (segment_start && ch == '.')) return false;
        segment_start = false;
    }
    return true;
}

static enum MHD_Result not_built(struct request *rq, const char *dir)
{
    char *page = NULL;
    int n = asprintf(&page,
                     "<!doctype html><meta charset=utf-8><title>meshd</title>"
                     "<h1>meshd: the web viewer is not built</h1>"
                     "<p>There is no <code>index.html</code> in <code>%s</code>. Run "
                     "<code>make web</code> (it bundles <code>clients/web</code> next to the "
                     "binary), or start the daemon with <code>--web-dir DIR</code>.</p>"
                     "<p>The API is at <a href=\"/v1/health\">/v1/health</a>.</p>\n",
                     dir[0] ? dir : "(none)");
    if (n < 0) return reply_problem(rq, PROBLEM_INTERNAL, NULL, 0, "out of memory");
    return reply_bytes(rq, MHD_HTTP_NOT_FOUND, "text/html; charset=utf-8", page, (size_t)n);
}

enum MHD_Result routes_static(struct request *rq)
{
    const char *dir = rq->srv->cfg.web_dir;
    const char *path = rq->path;
    if (!path_ok(path)) return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0, "no file %s", path);

    char root[PATH_MAX];
    bool have_root = dir[0] && realpath(dir, root);
    if (!have_root) {
        if (strcmp(path, "/") == 0 || strcmp(path, "/index.html") == 0) return not_built(rq, dir);
        return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0, "no file %s (no web viewer in %s)", path,
                             dir[0] ? dir : "(none)");
    }

    char full[PATH_MAX];
    size_t len = strlen(path);
    int n = snprintf(full, sizeof full, "%s%s%s", root, path,
                     path[len - 1] == '/' ? "index.html" : "");
    if (n < 0 || (size_t)n >= sizeof full)
        return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0, "no file %s", path);

    int fd = open(full, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    struct stat st;
    char real[PATH_MAX];
    size_t rootlen = strlen(root);
    if (fd < 0 || fstat(fd, &st) || !S_ISREG(st.st_mode) || !realpath(full, real) ||
        strncmp(real, root, rootlen) != 0 || real[rootlen] != '/') {
        if (fd >= 0) close(fd);
        if (strcmp(path, "/") == 0) return not_built(rq, root);
        return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0, "no file %s", path);
    }
    if ((size_t)st.st_size > MAX_STATIC_BYTES) {
        close(fd);
        return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0, "%s is too large to serve", path);
    }

    /* revalidated on every load (the bundle's names carry no hash) */
    char etag[64];
    snprintf(etag, sizeof etag, "\"%llx-%llx\"", (unsigned long long)st.st_size,
             (unsigned long long)st.st_mtim.tv_sec * 1000000000ull + (unsigned long long)st.st_mtim.tv_nsec);
    reply_header(rq, MHD_HTTP_HEADER_ETAG, etag);
    reply_header(rq, MHD_HTTP_HEADER_CACHE_CONTROL, "no-cache");
    reply_header(rq, "X-Content-Type-Options", "nosniff");
    const char *inm = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND,
                                                  MHD_HTTP_HEADER_IF_NONE_MATCH);
    if (inm && strcmp(inm, etag) == 0) {
        close(fd);
        return reply_empty(rq, MHD_HTTP_NOT_MODIFIED);
    }

    size_t size = (size_t)st.st_size, got = 0;
    char *data = malloc(size ? size : 1);
    if (!data) {
        close(fd);
        return reply_problem(rq, PROBLEM_OUT_OF_MEMORY, NULL, 0, "no memory for %s", path);
    }
    while (got < size) {
        ssize_t r = read(fd, data + got, size - got);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) break;
        got += (size_t)r;
    }
    close(fd);
    if (got != size) {
        free(data);
        return reply_problem(rq, PROBLEM_INTERNAL, NULL, 0, "cannot read %s", path);
    }
    return reply_bytes(rq, MHD_HTTP_OK, content_type(full), data, size);
}
