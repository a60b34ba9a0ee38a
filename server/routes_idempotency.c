/* The Idempotency-Key header of POST /v1/meshes, /v1/jobs and /v1/process (the HTTP side
 * of idempotency.h): checked once a request's body is in, its success recorded as it is
 * answered (a JSON body, or the job of /v1/process), the key freed by http.c when the
 * request ends without one. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "idempotency.h"
#include "log.h"
#include "reply.h"
#include "routes.h"

#define IDEM_HEADER "Idempotency-Key"

struct query_text {
    char *s;
    size_t len, cap;
    bool failed;
};

static enum MHD_Result each_query(void *cls, enum MHD_ValueKind kind, const char *key, const char *value)
{
    (void)kind;
    struct query_text *q = cls;
    const char *parts[2] = {key, value ? value : ""};
    for (int i = 0; i < 2 && !q->failed; i++) {
        size_t n = strlen(parts[i]) + 1; /* with its NUL: ("a=", "b") is not ("a", "=b") */
        if (q->len + n > q->cap) {
            size_t cap = 2 * (q->len + n) + 64;
            char *s = realloc(q->s, cap);
            if (!s) {
                q->failed = true;
                break;
            }
            q->s = s, q->cap = cap;
        }
        memcpy(q->s + q->len, parts[i], n);
        q->len += n;
    }
    return MHD_YES;
}

bool routes_idempotent(struct request *rq, enum MHD_Result *ret, char replay_job[33])
{
    replay_job[0] = 0;
    if (rq->idem_checked) return false;
    rq->idem_checked = true;
    const char *key = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, IDEM_HEADER);
    if (!key) return false;
    size_t n = strlen(key);
    bool visible = n >= 1 && n <= IDEM_KEY_MAX;
    for (size_t i = 0; visible && i < n; i++) visible = key[i] > 0x20 && key[i] < 0x7f;
    if (!visible) {
        *ret = reply_problem(rq, PROBLEM_BAD_REQUEST, NULL, 0,
                             IDEM_HEADER ": want 1 to %d visible ASCII characters; got %zu bytes",
                             IDEM_KEY_MAX, n);
        return true;
    }
    struct query_text q = {0};
    MHD_get_connection_values(rq->conn, MHD_GET_ARGUMENT_KIND, each_query, &q);
    const char *ct = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_TYPE);
    const void *parts[] = {rq->method, rq->path, q.s ? q.s : "", ct ? ct : "", rq->body ? rq->body : ""};
    const size_t lens[] = {strlen(rq->method), strlen(rq->path), q.len, ct ? strlen(ct) : 0, rq->body_len};
    uint64_t fp[2];
    idem_fingerprint(parts, lens, 5, fp);
    free(q.s);
    struct idem_answer a;
    enum idem_state st = q.failed ? IDEM_NOMEM : idem_begin(rq->srv->idem, key, fp, log_wall_now(), &a);
    switch (st) {
    case IDEM_NEW:
        snprintf(rq->idem_key, sizeof rq->idem_key, "%s", key);
        rq->idem_pending = true;
        return false;
    case IDEM_REPLAY:
        reply_header(rq, "Idempotent-Replayed", "true");
        if (a.job[0]) { /* /v1/process: its route answers with the job's result again */
            snprintf(replay_job, 33, "%s", a.job);
            return false;
        }
        if (a.location[0]) reply_header(rq, MHD_HTTP_HEADER_LOCATION, a.location);
        *ret = reply_bytes(rq, a.status, a.content_type, a.body ? a.body : strdup(""), a.len);
        return true;
    case IDEM_REUSED:
        *ret = reply_problem(rq, PROBLEM_IDEMPOTENCY_KEY_REUSED, NULL, 0,
                             IDEM_HEADER " %.80s%s was used for another request (another method, path, "
                             "query, Content-Type or body); a new request needs a new key",
                             key, n > 80 ? "..." : "");
        return true;
    case IDEM_PENDING:
        *ret = reply_problem(rq, PROBLEM_CONFLICT, NULL, 0,
                             "the first request with " IDEM_HEADER " %.80s%s is still being answered; "
                             "retry when it has been", key, n > 80 ? "..." : "");
        return true;
    case IDEM_FULL:
        *ret = reply_problem(rq, PROBLEM_INSUFFICIENT_STORAGE, NULL, 0,
                             "%d idempotency keys are held (until --result-ttl after their answers); "
                             "retry later or without " IDEM_HEADER, IDEM_MAX_KEYS);
        return true;
    case IDEM_UNREACHABLE:
        *ret = routes_unreachable(rq);
        return true;
    case IDEM_NOMEM:
    default:
        *ret = reply_problem(rq, PROBLEM_OUT_OF_MEMORY, NULL, 0, "no memory for the " IDEM_HEADER);
        return true;
    }
}

static void answered(struct request *rq, struct idem_answer *a)
{
    for (size_t i = 0; i < rq->header_count; i++)
        if (strcasecmp(rq->headers[i][0], MHD_HTTP_HEADER_LOCATION) == 0)
            snprintf(a->location, sizeof a->location, "%s", rq->headers[i][1]);
    idem_finish(rq->srv->idem, rq->idem_key, a, log_wall_now() + rq->srv->cfg.result_ttl);
    rq->idem_pending = false;
}

enum MHD_Result routes_reply_recorded(struct request *rq, unsigned status, cJSON *body)
{
    char *text = body ? cJSON_PrintUnformatted(body) : NULL;
    cJSON_Delete(body);
    if (!text) return MHD_NO;
    size_t len = strlen(text);
    if (rq->idem_pending && status / 100 == 2) {
        struct idem_answer a = {.status = status, .content_type = "application/json", .body = text, .len = len};
        answered(rq, &a);
    }
    return reply_bytes(rq, status, "application/json", text, len);
}

void routes_idempotency_job(struct request *rq, const char *job_id)
{
    if (!rq->idem_pending) return;
    struct idem_answer a = {.status = MHD_HTTP_OK};
    snprintf(a.job, sizeof a.job, "%s", job_id);
    answered(rq, &a);
}
