#include "router.h"

#include <arpa/inet.h>
#include <string.h>
#include <strings.h>

#include "reply.h"
#include "store.h"

static const struct route routes[] = {
    {"/v1/health", true, routes_health, NULL, NULL},
    {"/v1/ready", true, routes_ready, NULL, NULL},
    {"/metrics", true, routes_metrics, NULL, NULL},
    {"/v1/operations", false, routes_operations, NULL, NULL},
    {"/v1/meshes", false, NULL, routes_mesh_post, NULL},
    {"/v1/meshes/{id}", false, routes_mesh_get, NULL, routes_mesh_delete},
    {"/v1/meshes/{id}/data", false, routes_mesh_data, NULL, NULL},
    {"/v1/jobs", false, NULL, routes_job_post, NULL},
    {"/v1/jobs/{id}", false, routes_job_get, NULL, routes_job_delete},
    {"/v1/jobs/{id}/picture", false, routes_job_picture, NULL, NULL},
    {"/v1/jobs/{id}/events", false, routes_job_events, NULL, NULL},
    {"/v1/process", false, NULL, routes_process, NULL},
    /* last: any other path outside /v1/ is a file of the web viewer (routes_static.c) */
    {"/{file}", true, routes_static, NULL, NULL},
};

/* Whether path matches pattern; the {id} segment must be an id and is copied to id. */
static bool match(const char *pattern, const char *path, char id[33])
{
    if (strcmp(pattern, "/{file}") == 0)
        return path[0] == '/' && strncmp(path, "/v1/", 4) != 0 && strcmp(path, "/v1") != 0;
    while (*pattern && *path) {
        if (strncmp(pattern, "{id}", 4) == 0) {
            const char *end = strchr(path, '/');
            size_t n = end ? (size_t)(end - path) : strlen(path);
            if (!store_is_id(path, n)) return false;
            memcpy(id, path, n);
            id[n] = 0;
            pattern += 4;
            path += n;
            continue;
        }
        if (*pattern++ != *path++) return false;
    }
    return *pattern == 0 && *path == 0;
}

void router_match(struct request *rq)
{
    rq->route = NULL;
    for (size_t i = 0; i < sizeof routes / sizeof routes[0]; i++)
        if (match(routes[i].pattern, rq->path, rq->id)) {
            rq->route = &routes[i];
            return;
        }
}

static void allow_list(const struct route *r, char *buf, size_t n)
{
    snprintf(buf, n, "%s%s%sOPTIONS", r->get ? "GET, HEAD, " : "", r->post ? "POST, " : "",
             r->del ? "DELETE, " : "");
}

static route_fn handler_for(const struct route *r, const char *method)
{
    if (strcmp(method, "GET") == 0 || strcmp(method, "HEAD") == 0) return r->get;
    if (strcmp(method, "POST") == 0) return r->post;
    if (strcmp(method, "DELETE") == 0) return r->del;
    return NULL;
}

bool router_takes_body(const struct request *rq)
{
    return rq->route && strcmp(rq->method, "POST") == 0 && rq->route->post;
}

/* Constant-time comparison of the presented token with the configured one. The scheme is
 * case-insensitive (RFC 7235: "bearer" is Bearer), one or more spaces after it. (A NUL in
 * the header line never reaches here: libmicrohttpd 0.9.75 ends the value there, so
 * "Bearer TOKEN<NUL>junk" is the right token; docs/http.md says so.) */
static bool token_ok(const struct request *rq)
{
    const char *auth = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND,
                                                   MHD_HTTP_HEADER_AUTHORIZATION);
    const char *want = rq->srv->cfg.token;
    if (!auth || strncasecmp(auth, "Bearer ", 7) != 0) return false;
    const char *got = auth + 7;
    while (*got == ' ') got++;
    size_t ng = strlen(got), nw = strlen(want);
    unsigned char diff = (unsigned char)(ng != nw);
    for (size_t i = 0; i < nw; i++) diff |= (unsigned char)(want[i] ^ (i < ng ? got[i] : 0));
    return diff == 0;
}

/* Whether a request that changes state may come from its Origin: none (not a browser), the
 * daemon's own (http:// and the Host it was asked by: the viewer it serves), or the
 * configured --cors-origin (any, for *). A page elsewhere can make a browser send a POST
 * with a text/plain or form body without a preflight, so CORS alone does not stop it. */
static bool origin_ok(const struct request *rq)
{
    if (strcmp(rq->method, "POST") != 0 && strcmp(rq->method, "DELETE") != 0) return true;
    const char *origin = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, "Origin");
    if (!origin) return true;
    const char *cors = rq->srv->cfg.cors_origin;
    if (cors[0] && (strcmp(cors, "*") == 0 || strcasecmp(cors, origin) == 0)) return true;
    const char *host = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_HOST);
    return host && strncasecmp(origin, "http://", 7) == 0 && strcasecmp(origin + 7, host) == 0;
}

/* Whether the n characters at name are among the comma-separated names of list. */
static bool listed(const char *list, const char *name, size_t n)
{
    for (const char *p = list; *p;) {
        size_t len = strcspn(p, ",");
        while (len && p[len - 1] == ' ') len--;
        if (len == n && strncasecmp(p, name, n) == 0) return true;
        p += strcspn(p, ",");
        while (*p == ',' || *p == ' ') p++;
    }
    return false;
}

/* DNS rebinding: a page whose name an attacker points at 127.0.0.1 reaches the daemon as
 * same-origin, with its own name in Host. So Host must be localhost, an IP address (what a
 * rebinding cannot produce), the --listen host or one of --allowed-hosts. */
static bool host_ok(const struct request *rq)
{
    const struct config *cfg = &rq->srv->cfg;
    const char *host = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_HOST);
    if (!host || strcmp(cfg->allowed_hosts, "*") == 0) return true; /* HTTP/1.0: checked before */
    char name[256];
    size_t n;
    if (host[0] == '[') { /* [v6]:port */
        n = strcspn(host + 1, "]");
        if (host[1 + n] != ']' || n >= sizeof name) return false;
        memcpy(name, host + 1, n);
        name[n] = 0;
        struct in6_addr a6;
        return inet_pton(AF_INET6, name, &a6) == 1;
    }
    n = strcspn(host, ":");
    if (n >= sizeof name) return false;
    memcpy(name, host, n);
    name[n] = 0;
    if (n && name[n - 1] == '.') name[--n] = 0;
    struct in_addr a4;
    if (inet_pton(AF_INET, name, &a4) == 1) return true;
    if (strcasecmp(name, "localhost") == 0 ||
        (n > 10 && strcasecmp(name + n - 10, ".localhost") == 0))
        return true;
    size_t listen_host = strcspn(cfg->listen, ":");
    if (listen_host == n && strncasecmp(cfg->listen, name, n) == 0) return true;
    return listed(cfg->allowed_hosts, name, n);
}

bool router_refuse(struct request *rq, enum MHD_Result *ret)
{
    if (!host_ok(rq)) {
        const char *host = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_HOST);
        *ret = reply_problem(rq, PROBLEM_MISDIRECTED_REQUEST, NULL, 0,
                             "this daemon does not serve the host '%.100s' (Host): it serves "
                             "localhost, IP addresses, the --listen host and --allowed-hosts",
                             host);
        return true;
    }
    const struct route *r = rq->route;
    if (!r) {
        *ret = reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0, "no route %s", rq->path);
        return true;
    }
    if (strcmp(rq->method, "OPTIONS") == 0) return false; /* a preflight carries no token */
    if (!origin_ok(rq)) {
        const char *origin = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, "Origin");
        *ret = reply_problem(rq, PROBLEM_FORBIDDEN_ORIGIN, NULL, 0,
                             "%s %s from the origin '%.100s', which is neither this daemon's nor "
                             "--cors-origin",
                             rq->method, r->pattern, origin);
        return true;
    }
    if (!r->open && rq->srv->cfg.token[0] && !token_ok(rq)) {
        reply_header(rq, MHD_HTTP_HEADER_WWW_AUTHENTICATE, "Bearer realm=\"meshd\"");
        *ret = reply_problem(rq, PROBLEM_UNAUTHORIZED, NULL, 0,
                             "this route needs an Authorization: Bearer token");
        return true;
    }
    if (!handler_for(r, rq->method)) {
        char allow[64];
        allow_list(r, allow, sizeof allow);
        reply_header(rq, MHD_HTTP_HEADER_ALLOW, allow);
        *ret = reply_problem(rq, PROBLEM_METHOD_NOT_ALLOWED, NULL, 0, "%s does not take %s (allowed: %s)",
                             r->pattern, rq->method, allow);
        return true;
    }
    return false;
}

enum MHD_Result router_dispatch(struct request *rq)
{
    const struct route *r = rq->route; /* router_refuse passed on the headers (http.c) */
    char allow[64];
    allow_list(r, allow, sizeof allow);
    if (strcmp(rq->method, "OPTIONS") == 0) {
        reply_header(rq, MHD_HTTP_HEADER_ALLOW, allow);
        if (rq->srv->cfg.cors_origin[0]) {
            reply_header(rq, "Access-Control-Allow-Methods", allow);
            /* If-None-Match: the conditional GET of mesh data the contract documents */
            reply_header(rq, "Access-Control-Allow-Headers", "Authorization, Content-Type, If-None-Match, Idempotency-Key");
            reply_header(rq, "Access-Control-Max-Age", "600");
        }
        return reply_empty(rq, MHD_HTTP_NO_CONTENT);
    }
    route_fn fn = handler_for(r, rq->method);
    if (rq->body_len && !router_takes_body(rq))
        return reply_problem(rq, PROBLEM_BAD_REQUEST, NULL, 0, "%s %s takes no request body",
                             rq->method, r->pattern);
    return fn(rq);
}
