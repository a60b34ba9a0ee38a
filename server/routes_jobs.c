/* POST /v1/jobs, GET /v1/jobs/{id}, DELETE /v1/jobs/{id} */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "jobs.h"
#include "reply.h"
#include "router.h"
#include "routes.h"
#include "store.h"

enum MHD_Result routes_queue_refusal(struct request *rq, enum submit_result r)
{
    if (r == SUBMIT_DRAINING)
        return reply_problem(rq, PROBLEM_SHUTTING_DOWN, NULL, 0, "the daemon is shutting down; no new jobs");
    if (r == SUBMIT_STORE_FULL) {
        size_t meshes, bytes;
        store_counts(rq->srv->store, &meshes, &bytes);
        return reply_problem(rq, PROBLEM_INSUFFICIENT_STORAGE, NULL, 0,
                             "the store is full: %zu meshes take %.1f MiB, --max-stored-mb is %zu; "
                             "delete meshes or let them expire", meshes, bytes / 1048576.0,
                             store_budget(rq->srv->store) >> 20);
    }
    if (r == SUBMIT_NO_DATABASE) return routes_unreachable(rq);
    if (r == SUBMIT_NO_STORAGE)
        return reply_problem(rq, PROBLEM_INSUFFICIENT_STORAGE, NULL, 0,
                             "the data directory cannot store the job: %s", strerror(errno));
    char retry[32];
    snprintf(retry, sizeof retry, "%.0f", jobs_retry_after(rq->srv->jobs));
    reply_header(rq, MHD_HTTP_HEADER_RETRY_AFTER, retry);
    return reply_problem(rq, PROBLEM_QUEUE_FULL, NULL, 0,
                         "the job queue is full (%ld waiting); retry after %s s",
                         rq->srv->cfg.queue, retry);
}

enum MHD_Result routes_unreachable(struct request *rq)
{
    reply_header(rq, MHD_HTTP_HEADER_RETRY_AFTER, "2");
    return reply_problem(rq, PROBLEM_DATABASE_UNAVAILABLE, NULL, 0,
                         "the cluster's database is unreachable; the replicas reconnect, retry shortly");
}

enum MHD_Result routes_job_missing(struct request *rq, const char *id)
{
    if (jobs_unreachable(rq->srv->jobs)) return routes_unreachable(rq);
    return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0, "no job %.64s (unknown or expired)", id);
}

enum MHD_Result routes_mesh_missing(struct request *rq, const char *id, const char *param)
{
    if (store_unreachable(rq->srv->store)) return routes_unreachable(rq);
    return reply_problem(rq, PROBLEM_NOT_FOUND, param, 0, "no mesh %s%.64s%s (unknown, deleted or expired)",
                         param ? "'" : "", id, param ? "'" : "");
}

void routes_job_location(struct request *rq, const struct job *j)
{
    char location[64];
    snprintf(location, sizeof location, "/v1/jobs/%s", j->id);
    reply_header(rq, MHD_HTTP_HEADER_LOCATION, location);
}

/* The first key that appears twice in an object of o (at any depth), or NULL: cJSON keeps
 * both, and which one a lookup finds is not what the sender may have meant. */
static const char *duplicate_key(const cJSON *o)
{
    const cJSON *a, *b;
    cJSON_ArrayForEach(a, o) {
        if (cJSON_IsObject(o) && a->string)
            for (b = a->next; b; b = b->next)
                if (b->string && strcmp(a->string, b->string) == 0) return a->string;
        const char *d = cJSON_IsObject(a) || cJSON_IsArray(a) ? duplicate_key(a) : NULL;
        if (d) return d;
    }
    return NULL;
}

enum MHD_Result routes_job_post(struct request *rq)
{
    enum MHD_Result idem_ret;
    char replay[33];
    if (routes_idempotent(rq, &idem_ret, replay)) return idem_ret;
    const char *ct = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_TYPE);
    /* the media type exactly (application/jsonx is another one), parameters allowed */
    if (ct && (strncasecmp(ct, "application/json", 16) != 0 || (ct[16] && !strchr("; \t", ct[16]))))
        return reply_problem(rq, PROBLEM_UNSUPPORTED_MEDIA_TYPE, NULL, 0,
                             "POST /v1/jobs takes application/json, not '%.100s'", ct);
    /* a NUL would cut a string short (a mesh id, a parameter name) without an error */
    const char *nul = rq->body ? memchr(rq->body, 0, rq->body_len) : NULL;
    if (nul)
        return reply_problem(rq, PROBLEM_INVALID_JSON, NULL, 0, "a NUL byte at byte %ld of the body",
                             (long)(nul - rq->body));
    for (size_t i = 0; rq->body && i + 6 <= rq->body_len; i++)
        if (rq->body[i] == '\\' && (rq->body[i + 1] == 'u' || rq->body[i + 1] == 'U') &&
            strncmp(rq->body + i + 2, "0000", 4) == 0)
            return reply_problem(rq, PROBLEM_INVALID_JSON, NULL, 0,
                                 "a \\u0000 (NUL) in a string at byte %zu: no member may hold one", i);
        else if (rq->body[i] == '\\')
            i++; /* an escaped character: \\u0000 is not an escape of u */
    const char *end = NULL;
    cJSON *body = rq->body ? cJSON_ParseWithLengthOpts(rq->body, rq->body_len, &end, 0) : NULL;
    if (body) {
        size_t at = (size_t)(end - rq->body);
        while (at < rq->body_len && strchr(" \t\r\n", rq->body[at])) at++;
        const char *dup = duplicate_key(body);
        if (at < rq->body_len || dup) {
            char key[65] = "";
            if (dup) snprintf(key, sizeof key, "%s", dup); /* it lives in the tree */
            cJSON_Delete(body);
            if (dup)
                return reply_problem(rq, PROBLEM_INVALID_JSON, NULL, 0, "the key '%s' appears twice", key);
            return reply_problem(rq, PROBLEM_INVALID_JSON, NULL, 0,
                                 "%zu bytes after the JSON value, from byte %zu", rq->body_len - at, at);
        }
    }
    if (!body) {
        if (!rq->body_len)
            return reply_problem(rq, PROBLEM_INVALID_JSON, NULL, 0,
                                 "the body is empty: expected {\"mesh\", \"operation\", \"params\"}");
        return reply_problem(rq, PROBLEM_INVALID_JSON, NULL, 0, "the body is not valid JSON (near byte %ld)",
                             end ? (long)(end - rq->body) : 0L);
    }
    enum MHD_Result ret;
    const cJSON *v;
    struct job_step *steps = NULL;
    if (!cJSON_IsObject(body)) {
        ret = reply_problem(rq, PROBLEM_BAD_REQUEST, NULL, 0, "the body must be a JSON object");
        goto done;
    }
    cJSON_ArrayForEach(v, body)
        if (strcmp(v->string, "mesh") && strcmp(v->string, "operation") && strcmp(v->string, "params") &&
            strcmp(v->string, "steps")) {
            ret = reply_problem(rq, PROBLEM_BAD_REQUEST, v->string, 0,
                                "unknown member '%.64s' (expected mesh, operation, params, or mesh, steps)",
                                v->string);
            goto done;
        }
    const cJSON *mesh = cJSON_GetObjectItemCaseSensitive(body, "mesh");
    const cJSON *list = cJSON_GetObjectItemCaseSensitive(body, "steps");
    if (!cJSON_IsString(mesh)) {
        ret = reply_problem(rq, PROBLEM_BAD_REQUEST, "mesh", 0,
                            "expected {\"mesh\": string, \"operation\": string, \"params\": object} or "
                            "{\"mesh\": string, \"steps\": [{\"operation\", \"params\"}, ...]}");
        goto done;
    }
    /* one operation, or a pipeline of steps: each checked before anything is queued */
    if (list && (cJSON_GetObjectItemCaseSensitive(body, "operation") || cJSON_GetObjectItemCaseSensitive(body, "params") ||
                 !cJSON_IsArray(list) || cJSON_GetArraySize(list) < 1 || cJSON_GetArraySize(list) > MESHD_MAX_STEPS)) {
        ret = reply_problem(rq, PROBLEM_BAD_REQUEST, "steps", 0,
                            "steps is an array of 1 to %d {\"operation\", \"params\"} objects, instead of "
                            "operation and params", MESHD_MAX_STEPS);
        goto done;
    }
    size_t n = list ? (size_t)cJSON_GetArraySize(list) : 1;
    steps = calloc(n, sizeof *steps);
    if (!steps) {
        ret = reply_problem(rq, PROBLEM_OUT_OF_MEMORY, NULL, 0, "no memory for the job");
        goto done;
    }
    for (size_t k = 0; k < n; k++) {
        const cJSON *st = list ? cJSON_GetArrayItem(list, (int)k) : body;
        const cJSON *opname = cJSON_IsObject(st) ? cJSON_GetObjectItemCaseSensitive(st, "operation") : NULL;
        const cJSON *params = cJSON_IsObject(st) ? cJSON_GetObjectItemCaseSensitive(st, "params") : NULL;
        const char *bad = NULL;
        if (list && cJSON_IsObject(st))
            cJSON_ArrayForEach(v, st) if (strcmp(v->string, "operation") && strcmp(v->string, "params")) bad = v->string;
        char where[64] = "";
        if (list) snprintf(where, sizeof where, "step %zu of %zu: ", k + 1, n);
        if (!cJSON_IsString(opname) || (params && !cJSON_IsObject(params)) || bad) {
            ret = reply_problem(rq, PROBLEM_BAD_REQUEST, list ? "steps" : !cJSON_IsString(opname) ? "operation" : "params", 0,
                                "%sexpected {\"operation\": string, \"params\": object}%s%.64s%s", where,
                                bad ? " (unknown member '" : "", bad ? bad : "", bad ? "')" : "");
            goto done;
        }
        const meshd_op *op = meshd_ops_find(opname->valuestring);
        if (!op) {
            ret = reply_problem(rq, PROBLEM_UNKNOWN_OPERATION, list ? "steps" : "operation", 0,
                                "%sno operation '%.64s' (see GET /v1/operations)", where, opname->valuestring);
            goto done;
        }
        steps[k].op = op;
        meshd_params_init(&steps[k].params, op);
        meshd_run run;
        meshd_run_init(&run);
        if ((params && jobs_params_from_json(&steps[k].params, params, &run)) ||
            meshd_op_check(op, &steps[k].params, &run)) {
            meshd_step_prefix(&run, k, n, op->name);
            ret = reply_run_error(rq, &run);
            goto done;
        }
    }
    struct stored *input = store_get(rq->srv->store, mesh->valuestring, true);
    if (!input) {
        ret = routes_mesh_missing(rq, mesh->valuestring, "mesh");
        goto done;
    }
    struct job *j = NULL;
    enum submit_result r = jobs_submit(rq->srv->jobs, input, steps, n, &j);
    if (r != SUBMIT_OK) {
        ret = routes_queue_refusal(rq, r);
        goto done;
    }
    routes_job_location(rq, j);
    ret = routes_reply_recorded(rq, MHD_HTTP_ACCEPTED, jobs_describe(rq->srv->jobs, j));
    jobs_release(rq->srv->jobs, j);
done:
    free(steps);
    cJSON_Delete(body);
    return ret;
}

enum MHD_Result routes_job_get(struct request *rq)
{
    struct job *j = jobs_get(rq->srv->jobs, rq->id);
    if (!j) return routes_job_missing(rq, rq->id);
    cJSON *o = jobs_describe(rq->srv->jobs, j);
    jobs_release(rq->srv->jobs, j);
    return reply_json(rq, MHD_HTTP_OK, o);
}

enum MHD_Result routes_job_picture(struct request *rq)
{
    struct job *j = jobs_get(rq->srv->jobs, rq->id);
    if (!j) return routes_job_missing(rq, rq->id);
    unsigned char *png = NULL;
    size_t size = 0;
    int r = jobs_picture(rq->srv->jobs, j, &png, &size);
    char op[160]; /* the name lives in the job */
    snprintf(op, sizeof op, "%s", j->name);
    jobs_release(rq->srv->jobs, j);
    if (r)
        return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0,
                             "job %s has no picture (only a succeeded %s job that makes one has it)", rq->id,
                             op);
    reply_header(rq, MHD_HTTP_HEADER_CACHE_CONTROL, "private, max-age=31536000, immutable");
    return reply_bytes(rq, MHD_HTTP_OK, "image/png", (char *)png, size);
}

enum MHD_Result routes_job_delete(struct request *rq)
{
    int r = jobs_cancel(rq->srv->jobs, rq->id);
    if (r == -1) return routes_job_missing(rq, rq->id);
    if (r == -3) return routes_unreachable(rq);
    if (r == -2) return reply_problem(rq, PROBLEM_CONFLICT, NULL, 0, "job %s has already finished", rq->id);
    struct job *j = jobs_get(rq->srv->jobs, rq->id);
    if (!j) return reply_empty(rq, MHD_HTTP_NO_CONTENT);
    cJSON *o = jobs_describe(rq->srv->jobs, j);
    jobs_release(rq->srv->jobs, j);
    return reply_json(rq, r == 0 ? MHD_HTTP_OK : MHD_HTTP_ACCEPTED, o);
}
