#include "http.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>

#include "idempotency.h"
#include "jobs.h"
#include "log.h"
#include "metrics.h"
#include "problems.h"
#include "reply.h"
#include "request.h"
#include "router.h"
#include "store.h"

#define CONNECTION_TIMEOUT_S 30
#define CONNECTION_MEMORY (64 * 1024)
#define LINGER_MAX (64u << 20) /* a refused body up to this is read before the answer */
#define MAX_QUERY_ARGS 100 /* an operation has ~20 parameters; MHD's pool holds ~900 */

/* ---- the slow-client watchdog ----
 * libmicrohttpd's connection timeout is an idle timeout: a client that sends one byte a
 * second never reaches it. Each connection is tracked here; one thread shuts down a
 * connection whose request headers have not all arrived SLOW_HEADERS_S after it started
 * waiting for them, or whose body arrives slower than SLOW_BODY_RATE bytes/s once it has
 * taken SLOW_BODY_S. */
#define SLOW_HEADERS_S 10.0
#define SLOW_BODY_S 20.0
#define SLOW_BODY_RATE 4096.0

/* Connection slots. MHD refuses connections past CONNECTION_LIMIT (and, per client
 * address, past --max-client-connections); so that idle or slow connections cannot take
 * them all, once CROWDED of them are open the watchdog cuts the ones that have waited for
 * their request headers longest (at least CROWDED_AGE_S), down to UNCROWDED: a probe or a
 * client with a request to send gets a slot. */
#define CONNECTION_LIMIT 1000
#define CROWDED 900
#define UNCROWDED 800
#define CROWDED_AGE_S 0.5

enum phase { WAIT_HEADERS, READ_BODY, BUSY };

struct tracked {
    int fd;
    enum phase phase;
    double since;
    size_t bytes;
    struct tracked *prev, *next;
};

struct http_watch {
    pthread_mutex_t lock;
    pthread_cond_t wake;
    struct tracked *list;         /* newest first */
    size_t count;
    bool stop;
    pthread_t thread;
};

static struct tracked *tracked_of(struct MHD_Connection *c)
{
    const union MHD_ConnectionInfo *ci = MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    return ci ? ci->socket_context : NULL;
}

static void track_phase(struct server *srv, struct MHD_Connection *c, enum phase phase, size_t add)
{
    struct tracked *t = tracked_of(c);
    if (!t || !srv->watch) return;
    pthread_mutex_lock(&srv->watch->lock);
    if (t->phase != phase) {
        t->phase = phase;
        t->since = meshd_now();
        t->bytes = 0;
    }
    t->bytes += add;
    pthread_mutex_unlock(&srv->watch->lock);
}

static void on_connection(void *cls, struct MHD_Connection *c, void **socket_context,
                          enum MHD_ConnectionNotificationCode code)
{
    struct server *srv = cls;
    struct http_watch *w = srv->watch;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        const union MHD_ConnectionInfo *ci = MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
        struct tracked *t = calloc(1, sizeof *t);
        if (!t || !ci) {
            free(t);
            return;
        }
        t->fd = ci->connect_fd;
        t->phase = WAIT_HEADERS;
        t->since = meshd_now();
        pthread_mutex_lock(&w->lock);
        t->next = w->list;
        if (w->list) w->list->prev = t;
        w->list = t;
        if (++w->count >= CROWDED) pthread_cond_signal(&w->wake);
        pthread_mutex_unlock(&w->lock);
        *socket_context = t;
    } else if (code == MHD_CONNECTION_NOTIFY_CLOSED && *socket_context) {
        struct tracked *t = *socket_context;
        pthread_mutex_lock(&w->lock);
        if (t->prev) t->prev->next = t->next; else w->list = t->next;
        if (t->next) t->next->prev = t->prev;
        w->count--;
        pthread_mutex_unlock(&w->lock);
        free(t);
        *socket_context = NULL;
    }
}

/* Crowded: cut the connections waiting longest for their headers (lock held). The list
 * is newest first; a connection's wait begins at its start or its previous request's end,
 * so the oldest entries are not always the longest waiting: take them by age. */
static void uncrowd(struct http_watch *w, double now)
{
    size_t open = 0, cut = 0;
    for (struct tracked *t = w->list; t; t = t->next) open += t->fd >= 0;
    while (open - cut > UNCROWDED) {
        struct tracked *longest = NULL;
        for (struct tracked *t = w->list; t; t = t->next)
            if (t->fd >= 0 && t->phase == WAIT_HEADERS && now - t->since >= CROWDED_AGE_S &&
                (!longest || t->since < longest->since))
                longest = t;
        if (!longest) break;
        shutdown(longest->fd, SHUT_RDWR);
        longest->fd = -1;
        cut++;
    }
    if (cut) log_event("warn", "connections crowded", "open=%zu cut=%zu waiting_for_headers", open, cut);
}

static void *watchdog(void *arg)
{
    struct http_watch *w = arg;
    pthread_mutex_lock(&w->lock);
    while (!w->stop) {
        struct timespec until;
        clock_gettime(CLOCK_REALTIME, &until);
        bool crowded = w->count >= CROWDED;
        until.tv_nsec += crowded ? 100000000L : 0; /* crowded: look again in 0.1 s */
        until.tv_sec += crowded ? until.tv_nsec / 1000000000L : 1;
        until.tv_nsec %= 1000000000L;
        pthread_cond_timedwait(&w->wake, &w->lock, &until);
        double now = meshd_now();
        if (w->count >= CROWDED) uncrowd(w, now);
        for (struct tracked *t = w->list; t; t = t->next) {
            double age = now - t->since;
            bool slow = (t->phase == WAIT_HEADERS && age > SLOW_HEADERS_S) ||
                        (t->phase == READ_BODY && age > SLOW_BODY_S && (double)t->bytes / age < SLOW_BODY_RATE);
            if (slow && t->fd >= 0) {
                log_event("warn", "slow client", "phase=%s age_s=%.1f bytes=%zu",
                          t->phase == WAIT_HEADERS ? "headers" : "body", age, t->bytes);
                shutdown(t->fd, SHUT_RDWR);
                t->fd = -1;
            }
        }
    }
    pthread_mutex_unlock(&w->lock);
    return NULL;
}

static size_t upload_limit(const struct server *srv)
{
    return (size_t)srv->cfg.max_upload_mb << 20;
}

/* ---- the memory of request bodies: all in flight together within --upload-budget-mb ---- */

static size_t upload_budget(const struct server *srv)
{
    size_t budget = (size_t)srv->cfg.upload_budget_mb << 20;
    return budget > upload_limit(srv) + 1 ? budget : upload_limit(srv) + 1;
}

/* Grow rq's reservation to bytes: false (nothing reserved) when the budget has no room. */
static bool body_reserve(struct request *rq, size_t bytes)
{
    if (bytes <= rq->body_reserved) return true;
    size_t more = bytes - rq->body_reserved;
    if (atomic_fetch_add(&rq->srv->body_bytes, more) + more > upload_budget(rq->srv)) {
        atomic_fetch_sub(&rq->srv->body_bytes, more);
        return false;
    }
    rq->body_reserved = bytes;
    return true;
}

void http_body_free(struct request *rq)
{
    free(rq->body);
    rq->body = NULL;
    rq->body_cap = 0;
    atomic_fetch_sub(&rq->srv->body_bytes, rq->body_reserved);
    rq->body_reserved = 0;
}

/* From now on the body is read and dropped, for why (answered when it ends). */
static void drop_body(struct request *rq, enum body_drop why)
{
    http_body_free(rq);
    rq->body_drop = why;
}

static enum MHD_Result uploads_busy(struct request *rq)
{
    reply_header(rq, MHD_HTTP_HEADER_RETRY_AFTER, "2");
    return reply_problem(rq, PROBLEM_UPLOADS_BUSY, NULL, 0,
                         "the uploads in flight take the memory they may (--upload-budget-mb %ld); retry after 2 s",
                         rq->srv->cfg.upload_budget_mb);
}

static enum MHD_Result too_large(struct request *rq)
{
    return reply_problem(rq, PROBLEM_PAYLOAD_TOO_LARGE, NULL, 0,
                         "request body over the upload limit of %ld MiB (--max-upload-mb)",
                         rq->srv->cfg.max_upload_mb);
}

/* Answer a request MHD has not parsed yet straight on its socket, and close it: for what
 * MHD would otherwise fail on without answering (no MHD response can be queued before the
 * request reaches on_request). */
static void refuse_unparsed(const struct server *srv, struct MHD_Connection *c,
                            enum problem_type type, const char *detail)
{
    const union MHD_ConnectionInfo *ci = MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
    cJSON *o = problems_object(type, detail, NULL, 0, NULL);
    char *body = o ? cJSON_PrintUnformatted(o) : NULL;
    cJSON_Delete(o);
    if (ci && body) {
        char cors[600] = "";
        if (srv->cfg.cors_origin[0])
            snprintf(cors, sizeof cors,
                     "Access-Control-Allow-Origin: %s\r\nVary: Origin\r\n"
                     "Access-Control-Expose-Headers: " REPLY_EXPOSED_HEADERS "\r\n",
                     srv->cfg.cors_origin);
        char head[1000];
        int n = snprintf(head, sizeof head,
                         "HTTP/1.1 %u %s\r\nContent-Type: application/problem+json\r\n"
                         "Cache-Control: no-store\r\n%sConnection: close\r\nContent-Length: %zu\r\n\r\n",
                         problems_get(type)->status, problems_get(type)->title, cors, strlen(body));
        /* a fresh connection's send buffer takes these few hundred bytes at once */
        if (send(ci->connect_fd, head, (size_t)n, MSG_NOSIGNAL | MSG_DONTWAIT) == n)
            (void)!send(ci->connect_fd, body, strlen(body), MSG_NOSIGNAL | MSG_DONTWAIT);
        shutdown(ci->connect_fd, SHUT_RDWR);
    }
    cJSON_free(body);
    struct tracked *t = tracked_of(c);
    if (t) t->fd = -1; /* nothing left for the watchdog to cut */
}

/* The raw request line's target, before MHD decodes it (MHD_OPTION_URI_LOG_CALLBACK): the
 * request is allocated here, so that what only the raw path shows is kept. An encoded
 * separator (%2F, %5C) or NUL (%00) in the path would reach a resource other than the
 * path's segments say once decoded; docs/http.md promises 404 for them. Too many query
 * arguments are refused here: MHD keeps each in the connection's memory pool, and past
 * ~900 of them (64 KiB) it fails to queue its own 431 and leaves the client waiting. */
static void *on_uri(void *cls, const char *uri, struct MHD_Connection *c)
{
    const struct server *srv = cls;
    struct request *rq = calloc(1, sizeof *rq);
    if (!rq) return NULL;
    const char *p = uri;
    for (; p && *p && *p != '?'; p++)
        if (p[0] == '%' && p[1] && p[2] &&
            ((p[1] == '2' && (p[2] == 'f' || p[2] == 'F')) || (p[1] == '5' && (p[2] == 'c' || p[2] == 'C')) ||
             (p[1] == '0' && p[2] == '0')))
            rq->encoded_separator = true;
    size_t args = p && *p == '?';
    for (; p && *p; p++) args += *p == '&' || *p == ';';
    if (args > MAX_QUERY_ARGS) {
        char detail[160];
        snprintf(detail, sizeof detail, "%zu query parameters, over the limit of %d", args, MAX_QUERY_ARGS);
        log_event("warn", "request refused", "status=414 detail=\"%s\"", detail);
        refuse_unparsed(srv, c, PROBLEM_URI_TOO_LONG, detail);
        rq->refused_unparsed = true;
    }
    return rq;
}

static struct request *request_create(struct server *srv, struct request *rq, struct MHD_Connection *c,
                                      const char *url, const char *method)
{
    if (!rq && !(rq = calloc(1, sizeof *rq))) return NULL;
    rq->srv = srv;
    atomic_fetch_add(&srv->in_flight, 1);
    rq->conn = c;
    rq->method = method;
    rq->started = meshd_now();
    snprintf(rq->path, sizeof rq->path, "%s", url);
    router_match(rq);
    return rq;
}

/* Everything that can be decided on the headers, before any body is read (and before a
 * 100 Continue): MHD_YES when the request goes on, else the refusal's result. */
static enum MHD_Result refuse_on_headers(struct request *rq, const char *url, const char *version,
                                         unsigned long long declared_length)
{
    if (strlen(url) >= sizeof rq->path)
        return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0, "path too long");
    if (rq->encoded_separator)
        return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0,
                             "no resource: the path has an encoded '/', '\\' or NUL");
    if (strcmp(version, MHD_HTTP_VERSION_1_0) != 0 &&
        !MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_HOST))
        return reply_problem(rq, PROBLEM_BAD_REQUEST, NULL, 0, "an HTTP/1.1 request needs a Host header");
    if (declared_length > upload_limit(rq->srv)) return too_large(rq);
    enum MHD_Result refused = MHD_YES;
    if (router_refuse(rq, &refused)) return refused;
    if (declared_length && !body_reserve(rq, declared_length + 1)) return uploads_busy(rq);
    return MHD_YES;
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *c, const char *url,
                                  const char *method, const char *version,
                                  const char *upload_data, size_t *upload_size, void **con_cls)
{
    struct server *srv = cls;
    struct request *rq = *con_cls;
    if (!rq || !rq->srv) {
        /* the headers are in: everything that can be decided on them is, before any body
         * is read (and before a 100 Continue) */
        if (rq && rq->refused_unparsed) return MHD_NO; /* answered by on_uri */
        if (!(rq = request_create(srv, rq, c, url, method))) return MHD_NO;
        *con_cls = rq;
        track_phase(srv, c, READ_BODY, 0);
        /* a refusal of a request with a body is answered before the body when the client
         * waits for it (Expect: 100-continue) or the body is large; else after the body has
         * been read and dropped: clients that send the whole body before they read
         * (Python's http.client) would see the connection closed under them instead */
        const char *cl = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_LENGTH);
        const char *te = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_TRANSFER_ENCODING);
        const char *expect = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_EXPECT);
        unsigned long long declared = cl ? strtoull(cl, NULL, 10) : 0;
        rq->defer_reply = (declared > 0 || te) && declared <= LINGER_MAX &&
                          !(expect && strcasecmp(expect, "100-continue") == 0);
        enum MHD_Result ret = refuse_on_headers(rq, url, version, declared);
        rq->defer_reply = false;
        if (rq->deferred) rq->body_drop = BODY_REFUSED;
        return ret;
    }
    if (rq->done) { /* a response is queued (e.g. a refusal at once): drop what still arrives */
        *upload_size = 0;
        return MHD_YES;
    }
    if (*upload_size) {
        size_t n = *upload_size;
        *upload_size = 0;
        track_phase(srv, c, READ_BODY, n);
        /* MHD cannot answer in the middle of a body: what is not kept is dropped (nothing
         * stored) and answered when the body ends. The drain overrides a budget refusal. */
        if ((rq->body_drop == BODY_KEPT || rq->body_drop == BODY_OVER_BUDGET) && atomic_load(&srv->draining))
            drop_body(rq, BODY_DRAINING);
        if (rq->body_drop == BODY_KEPT && rq->body_len + n > upload_limit(srv)) drop_body(rq, BODY_TOO_LARGE);
        if (rq->body_drop == BODY_KEPT && rq->body_len + n + 1 > rq->body_cap) {
            size_t cap = rq->body_cap ? rq->body_cap : 64 * 1024;
            while (cap < rq->body_len + n + 1) cap *= 2;
            if (rq->body_reserved >= rq->body_len + n + 1) cap = rq->body_reserved; /* Content-Length */
            if (cap > upload_limit(srv) + 1) cap = upload_limit(srv) + 1;
            if (!body_reserve(rq, cap)) {
                drop_body(rq, BODY_OVER_BUDGET); /* a chunked body past the budget */
            } else {
                char *b = realloc(rq->body, cap);
                if (!b) return reply_problem(rq, PROBLEM_OUT_OF_MEMORY, NULL, 0, "no memory for the body");
                rq->body = b;
                rq->body_cap = cap;
            }
        }
        if (rq->body_drop != BODY_KEPT) {
            /* a client that keeps sending far past what is read for nothing is cut off */
            rq->body_len += n;
            size_t most = rq->body_drop == BODY_REFUSED    ? LINGER_MAX
                          : rq->body_drop == BODY_TOO_LARGE ? 4 * upload_limit(srv) + (64u << 20)
                                                            : SIZE_MAX;
            return rq->body_len > most ? MHD_NO : MHD_YES;
        }
        memcpy(rq->body + rq->body_len, upload_data, n);
        rq->body_len += n;
        rq->body[rq->body_len] = 0;
        return MHD_YES;
    }
    track_phase(srv, c, BUSY, 0);
    switch (rq->body_drop) {
    case BODY_KEPT: break;
    case BODY_REFUSED: {
        struct MHD_Response *r = rq->deferred;
        rq->deferred = NULL;
        rq->done = true;
        enum MHD_Result ret = MHD_queue_response(c, rq->deferred_status, r);
        MHD_destroy_response(r);
        return ret;
    }
    case BODY_TOO_LARGE: return too_large(rq);
    case BODY_DRAINING:
        return reply_problem(rq, PROBLEM_SHUTTING_DOWN, NULL, 0,
                             "the daemon began shutting down while the body arrived; it was not kept");
    case BODY_OVER_BUDGET: return uploads_busy(rq);
    }
    return router_dispatch(rq);
}

static void on_completed(void *cls, struct MHD_Connection *c, void **con_cls,
                         enum MHD_RequestTerminationCode why)
{
    struct server *srv = cls;
    struct request *rq = *con_cls;
    if (!rq) return;
    *con_cls = NULL;
    if (!rq->srv) { /* allocated by on_uri, but the request never reached on_request (MHD
                     * refused it: a header too large, a malformed line) */
        free(rq);
        return;
    }
    const char *route = rq->route ? rq->route->pattern : "unmatched";
    unsigned status = rq->status;
    metrics_request(srv->metrics, route, rq->method, status);
    log_event("info", "request",
              "method=%s path=\"%.200s\" route=%s status=%u bytes=%zu body=%zu dur_ms=%.2f%s",
              rq->method, rq->path, route, status, rq->reply_bytes, rq->body_len,
              1e3 * (meshd_now() - rq->started),
              why == MHD_REQUEST_TERMINATED_COMPLETED_OK ? ""
              : why == MHD_REQUEST_TERMINATED_TIMEOUT_REACHED ? " end=timeout"
              : why == MHD_REQUEST_TERMINATED_CLIENT_ABORT ? " end=client-abort"
                                                            : " end=error");
    if (rq->deferred) MHD_destroy_response(rq->deferred); /* the client went away first */
    if (rq->job) jobs_detach(srv->jobs, rq->job, rq);
    if (rq->idem_pending) idem_abandon(srv->idem, rq->idem_key); /* answered without a success */
    if (rq->upload) store_release(srv->store, rq->upload);
    track_phase(srv, c, WAIT_HEADERS, 0); /* keep-alive: the next request's headers */
    http_body_free(rq);
    free(rq);
    atomic_fetch_sub(&srv->in_flight, 1);
}

static void mhd_log(void *cls, const char *fmt, va_list ap)
{
    (void)cls;
    char msg[512];
    vsnprintf(msg, sizeof msg, fmt, ap);
    size_t n = strlen(msg);
    while (n && (msg[n - 1] == '\n' || msg[n - 1] == '\r')) msg[--n] = 0;
    for (char *p = msg; *p; p++)
        if (*p == '"') *p = '\'';
    log_event("warn", "http", "detail=\"%s\"", msg);
}

/* HOST:PORT (HOST may be [v6]) into a socket address. */
static int parse_listen(const char *listen, struct sockaddr_storage *ss)
{
    char host[256];
    const char *colon = strrchr(listen, ':');
    if (!colon || colon == listen) return -1;
    size_t n = (size_t)(colon - listen);
    if (n >= sizeof host) return -1;
    memcpy(host, listen, n);
    host[n] = 0;
    if (host[0] == '[' && host[n - 1] == ']') {
        memmove(host, host + 1, n - 2);
        host[n - 2] = 0;
    }
    struct addrinfo hints = {.ai_family = AF_UNSPEC, .ai_socktype = SOCK_STREAM,
                             .ai_flags = AI_NUMERICSERV | AI_PASSIVE}, *res;
    if (getaddrinfo(host[0] ? host : NULL, colon + 1, &hints, &res)) return -1;
    memcpy(ss, res->ai_addr, res->ai_addrlen);
    freeaddrinfo(res);
    return 0;
}

int http_start(struct server *srv)
{
    struct sockaddr_storage ss;
    if (parse_listen(srv->cfg.listen, &ss)) {
        log_event("error", "listen", "listen=%s detail=\"not HOST:PORT\"", srv->cfg.listen);
        return -1;
    }
    struct http_watch *w = calloc(1, sizeof *w);
    if (!w) return -1;
    pthread_mutex_init(&w->lock, NULL);
    pthread_cond_init(&w->wake, NULL);
    if (pthread_create(&w->thread, NULL, watchdog, w)) {
        free(w);
        return -1;
    }
    srv->watch = w;
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_ALLOW_SUSPEND_RESUME |
                     MHD_USE_ERROR_LOG;
    if (ss.ss_family == AF_INET6) flags |= MHD_USE_IPv6;
    srv->mhd = MHD_start_daemon(
        flags, 0, NULL, NULL, on_request, srv, MHD_OPTION_EXTERNAL_LOGGER, mhd_log, NULL,
        MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&ss,
        MHD_OPTION_THREAD_POOL_SIZE, (unsigned)HTTP_THREADS, MHD_OPTION_CONNECTION_TIMEOUT,
        (unsigned)CONNECTION_TIMEOUT_S, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
        (size_t)CONNECTION_MEMORY, MHD_OPTION_CONNECTION_LIMIT, (unsigned)CONNECTION_LIMIT,
        MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)srv->cfg.max_client_connections,
        MHD_OPTION_URI_LOG_CALLBACK, on_uri, srv,
        MHD_OPTION_NOTIFY_COMPLETED, on_completed, srv, MHD_OPTION_NOTIFY_CONNECTION,
        on_connection, srv, MHD_OPTION_LISTENING_ADDRESS_REUSE, (unsigned)1, MHD_OPTION_END);
    if (!srv->mhd) {
        log_event("error", "listen", "listen=%s detail=\"cannot start the HTTP daemon\"",
                  srv->cfg.listen);
        return -1;
    }
    const union MHD_DaemonInfo *info = MHD_get_daemon_info(srv->mhd, MHD_DAEMON_INFO_BIND_PORT);
    log_event("info", "listening", "listen=%s port=%u", srv->cfg.listen,
              info ? (unsigned)info->port : 0u);
    return 0;
}

void http_drain(struct server *srv, double timeout)
{
    if (!srv->mhd) return;
    MHD_quiesce_daemon(srv->mhd);
    double until = meshd_now() + timeout;
    int left;
    while ((left = atomic_load(&srv->in_flight)) > 0 && meshd_now() < until) {
        struct timespec tick = {0, 20 * 1000 * 1000};
        nanosleep(&tick, NULL);
    }
    if (left > 0)
        log_event("warn", "drain timeout", "requests_cut=%d drain_timeout_s=%g", left, timeout);
}

void http_stop(struct server *srv)
{
    if (srv->mhd) MHD_stop_daemon(srv->mhd);
    srv->mhd = NULL;
    struct http_watch *w = srv->watch;
    if (!w) return;
    pthread_mutex_lock(&w->lock);
    w->stop = true;
    pthread_cond_signal(&w->wake);
    pthread_mutex_unlock(&w->lock);
    pthread_join(w->thread, NULL);
    while (w->list) {
        struct tracked *t = w->list;
        w->list = t->next;
        free(t);
    }
    pthread_cond_destroy(&w->wake);
    pthread_mutex_destroy(&w->lock);
    free(w);
    srv->watch = NULL;
}

void http_suspend(struct request *rq)
{
    rq->suspended = true;
    MHD_suspend_connection(rq->conn);
}

void http_resume(struct request *rq)
{
    if (!rq->suspended) return;
    rq->suspended = false;
    MHD_resume_connection(rq->conn);
}
