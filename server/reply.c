#include "reply.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "idempotency.h"

void reply_header(struct request *rq, const char *name, const char *value)
{
    if (rq->header_count == MAX_REPLY_HEADERS) return;
    char *store = rq->header_store[rq->header_count];
    snprintf(store, sizeof rq->header_store[0], "%s", value);
    rq->headers[rq->header_count][0] = name;
    rq->headers[rq->header_count][1] = store;
    rq->header_count++;
}

static enum MHD_Result queue(struct request *rq, unsigned status, const char *content_type,
                             struct MHD_Response *r, size_t len)
{
    if (!r) return MHD_NO;
    if (content_type) MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, content_type);
    bool immutable = false;
    for (size_t i = 0; i < rq->header_count; i++) {
        MHD_add_response_header(r, rq->headers[i][0], rq->headers[i][1]);
        immutable |= strcmp(rq->headers[i][0], MHD_HTTP_HEADER_CACHE_CONTROL) == 0;
    }
    if (!immutable) MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
    const char *origin = rq->srv->cfg.cors_origin;
    if (origin[0]) {
        MHD_add_response_header(r, MHD_HTTP_HEADER_ACCESS_CONTROL_ALLOW_ORIGIN, origin);
        MHD_add_response_header(r, MHD_HTTP_HEADER_VARY, "Origin");
        MHD_add_response_header(r, "Access-Control-Expose-Headers", REPLY_EXPOSED_HEADERS);
    }
    /* draining: no connection stays open for another request */
    if (atomic_load(&rq->srv->draining)) MHD_add_response_header(r, MHD_HTTP_HEADER_CONNECTION, "close");
    /* an answer that is no success frees the request's Idempotency-Key at once, so the
     * client's corrected retry can take it */
    if (rq->idem_pending && status / 100 != 2) {
        idem_abandon(rq->srv->idem, rq->idem_key);
        rq->idem_pending = false;
    }
    if (rq->defer_reply) { /* http.c queues it once the body is in */
        rq->deferred = r;
        rq->deferred_status = status;
        rq->status = status;
        rq->reply_bytes = len;
        return MHD_YES;
    }
    enum MHD_Result ret = MHD_queue_response(rq->conn, status, r);
    MHD_destroy_response(r);
    rq->status = status;
    rq->reply_bytes = len;
    rq->done = true;
    return ret;
}

enum MHD_Result reply_stream(struct request *rq, unsigned status, const char *content_type,
                             struct MHD_Response *r)
{
    return queue(rq, status, content_type, r, 0);
}

enum MHD_Result reply_bytes(struct request *rq, unsigned status, const char *content_type,
                            char *data, size_t len)
{
    struct MHD_Response *r =
        MHD_create_response_from_buffer_with_free_callback(len, data, free);
    if (!r) free(data);
    return queue(rq, status, content_type, r, len);
}

enum MHD_Result reply_empty(struct request *rq, unsigned status)
{
    struct MHD_Response *r = MHD_create_response_from_buffer(0, "", MHD_RESPMEM_PERSISTENT);
    return queue(rq, status, NULL, r, 0);
}

enum MHD_Result reply_json(struct request *rq, unsigned status, cJSON *body)
{
    if (!body) return reply_empty(rq, status);
    char *text = cJSON_PrintUnformatted(body);
    cJSON_Delete(body);
    if (!text) return MHD_NO;
    size_t len = strlen(text);
    return reply_bytes(rq, status, "application/json", text, len);
}

static enum MHD_Result reply_problem_body(struct request *rq, unsigned status,
                                          enum problem_type type, const char *detail,
                                          const char *param, long line)
{
    const struct problem *p = problems_get(type);
    cJSON *o = problems_object(type, detail, param, line, rq->path);
    if (o && status) cJSON_SetNumberValue(cJSON_GetObjectItem(o, "status"), status);
    if (!o) return MHD_NO;
    char *text = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    if (!text) return MHD_NO;
    size_t len = strlen(text);
    return reply_bytes(rq, status ? status : p->status, "application/problem+json", text, len);
}

enum MHD_Result reply_problem(struct request *rq, enum problem_type type, const char *param,
                              long line, const char *fmt, ...)
{
    char detail[600];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(detail, sizeof detail, fmt, ap);
    va_end(ap);
    return reply_problem_body(rq, 0, type, detail, param, line);
}

enum MHD_Result reply_problem_status(struct request *rq, unsigned status,
                                     enum problem_type type, const char *fmt, ...)
{
    char detail[600];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(detail, sizeof detail, fmt, ap);
    va_end(ap);
    return reply_problem_body(rq, status, type, detail, NULL, 0);
}

enum MHD_Result reply_run_error(struct request *rq, const meshd_run *run)
{
    /* engine messages name their line themselves; the problem also carries it as `line` */
    return reply_problem_body(rq, 0, problems_for_status(run->status), run->message, run->param,
                              run->line);
}
