/* POST /v1/process?operation=NAME&format=FMT&PARAM=VALUE...: upload, run, wait, answer
 * (operation=OP1,OP2,... with STEP.PARAM=VALUE: a pipeline, as the CLI's).
 * The request is suspended while its job runs (no worker and no HTTP thread is held) and
 * resumed by the worker that ends the job; the handler then runs again and replies. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "http.h"
#include "jobs.h"
#include "reply.h"
#include "router.h"
#include "routes.h"
#include "store.h"

struct query {
    const meshd_op **ops;
    meshd_params *params; /* one per step */
    size_t n;
    meshd_run *run;
    bool failed;
    int seen[2]; /* operation, format */
};

static enum MHD_Result each_arg(void *cls, enum MHD_ValueKind kind, const char *key, const char *value)
{
    (void)kind;
    struct query *q = cls;
    if (q->failed) return MHD_YES;
    if (strcmp(key, "operation") == 0 || strcmp(key, "format") == 0) {
        if (++q->seen[strcmp(key, "format") == 0] > 1) {
            meshd_fail_param(q->run, MESHD_E_PARAM, key, "parameter %s is given twice", key);
            q->failed = true;
        }
        return MHD_YES;
    }
    if (strncmp(key, "draco_", 6) == 0) return MHD_YES; /* output options: routes_write_options */
    /* NAME, or STEP.NAME in a pipeline, as the CLI's --param; each parameter once */
    if (meshd_steps_set_text(q->ops, q->params, q->n, key, value ? value : "", true, q->run)) q->failed = true;
    return MHD_YES;
}

/* Build a meshd_stats from the job's stats JSON, for the JSON form of the result. */
static meshd_stats *stats_from_json(const cJSON *o)
{
    meshd_stats *s = meshd_stats_create(NULL);
    const cJSON *v;
    cJSON_ArrayForEach(v, o) {
        if (cJSON_IsString(v)) meshd_stats_set_str(s, v->string, v->valuestring);
        if (cJSON_IsNumber(v)) meshd_stats_set_num(s, v->string, v->valuedouble);
    }
    return s;
}

/* The request as the job's waiter: suspended while the job runs, resumed when it ends. */
static void suspend_request(void *rq)
{
    http_suspend(rq);
}

static void resume_request(void *rq)
{
    http_resume(rq);
}

/* The job has ended: answer with its result or its problem. */
static enum MHD_Result answer(struct request *rq)
{
    struct job *j = rq->job;
    char format_name[16] = "";
    const char *fmt = MHD_lookup_connection_value(rq->conn, MHD_GET_ARGUMENT_KIND, "format");
    snprintf(format_name, sizeof format_name, "%s", fmt ? fmt : "");
    reply_header(rq, "X-Meshd-Job", j->id);
    routes_job_location(rq, j);
    if (!jobs_finished(rq->srv->jobs, j)) /* the cluster: this replica shuts down, the job goes on */
        return reply_problem(rq, PROBLEM_SHUTTING_DOWN, NULL, 0,
                             "this replica is shutting down; the job goes on in the cluster: "
                             "follow its Location (or retry with the same Idempotency-Key)");
    if (j->status != JOB_SUCCEEDED) {
        enum problem_type type = j->failed ? j->error_type : PROBLEM_INTERNAL;
        if (j->status == JOB_CANCELED && atomic_load(&rq->srv->draining)) type = PROBLEM_SHUTTING_DOWN;
        return reply_problem(rq, type, j->error_param, j->error_line, "%s", j->error_detail);
    }
    struct stored *e = store_get(rq->srv->store, j->result_id, false);
    if (!e && store_unreachable(rq->srv->store)) return routes_unreachable(rq);
    if (!e) return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0, "the result mesh has expired");
    enum MHD_Result ret = MHD_NO;
    meshd_format format = routes_output_format(rq, e->format, &ret);
    if (format != MESHD_FORMAT_UNKNOWN) {
        meshd_stats *stats = format == MESHD_FORMAT_JSON ? stats_from_json(j->stats) : NULL;
        ret = routes_reply_mesh(rq, e, format, stats);
        meshd_stats_free(stats);
        /* a retry with the key gets this result again (a result the format could not
         * hold was a failure, which freed the key) */
        if (ret == MHD_YES && rq->status / 100 == 2) routes_idempotency_job(rq, j->id);
    }
    store_release(rq->srv->store, e);
    return ret;
}

enum MHD_Result routes_process(struct request *rq)
{
    if (rq->job) return answer(rq); /* resumed: the job has ended */

    /* ?operation=NAME, or a pipeline OP1,OP2,... (each step on the previous one's output) */
    const char *opname = MHD_lookup_connection_value(rq->conn, MHD_GET_ARGUMENT_KIND, "operation");
    if (!opname)
        return reply_problem(rq, PROBLEM_INVALID_PARAMETER, "operation", 0,
                             "missing ?operation= (see GET /v1/operations)");
    meshd_run run;
    meshd_run_init(&run);
    const meshd_op *ops[MESHD_MAX_STEPS];
    size_t n = 0;
    if (meshd_steps_parse(opname, ops, &n, &run)) /* too many steps, or a name not in the table */
        return reply_problem(rq, n == MESHD_MAX_STEPS ? PROBLEM_INVALID_PARAMETER : PROBLEM_UNKNOWN_OPERATION,
                             "operation", 0, "%s", run.message);
    enum MHD_Result fret = MHD_NO;
    if (routes_output_format(rq, MESHD_FORMAT_OBJ, &fret) == MESHD_FORMAT_UNKNOWN) return fret;
    struct job_step *steps = calloc(n, sizeof *steps); /* 25 KB of parameters each */
    meshd_params *params = calloc(n, sizeof *params);
    if (!steps || !params) {
        free(steps);
        free(params);
        return reply_problem(rq, PROBLEM_OUT_OF_MEMORY, NULL, 0, "no memory for the job");
    }
    for (size_t k = 0; k < n; k++) meshd_params_init(&params[k], ops[k]);
    struct query q = {ops, params, n, &run, false, {0, 0}};
    MHD_get_connection_values(rq->conn, MHD_GET_ARGUMENT_KIND, each_arg, &q);
    if (!q.failed && meshd_steps_check(ops, params, n, &run)) q.failed = true;
    meshd_write_options wopts;
    if (q.failed || routes_write_options(rq, &wopts, &run)) {
        free(steps);
        free(params);
        return reply_run_error(rq, &run);
    }
    for (size_t k = 0; k < n; k++) steps[k] = (struct job_step){ops[k], params[k]};
    free(params);

    enum MHD_Result ret = MHD_NO;
    char replay[33];
    if (routes_idempotent(rq, &ret, replay)) {
        free(steps);
        return ret;
    }
    if (replay[0]) { /* the key's first request succeeded: its job's result again */
        free(steps);
        if (!(rq->job = jobs_get(rq->srv->jobs, replay))) {
            if (jobs_unreachable(rq->srv->jobs)) return routes_unreachable(rq);
            return reply_problem(rq, PROBLEM_NOT_FOUND, NULL, 0, "the job %s of this Idempotency-Key has expired",
                                 replay);
        }
        /* still running (the first request's connection was lost; in the cluster, its
         * replica): wait for it as the first request did */
        struct job_waiter w = {suspend_request, resume_request, rq};
        if (jobs_wait(rq->srv->jobs, rq->job, &w)) return MHD_YES;
        return answer(rq);
    }
    struct stored *input = NULL;
    if (routes_upload(rq, &input, &ret) != UPLOAD_DONE) {
        free(steps);
        return ret;
    }
    struct job *j = NULL;
    enum submit_result r = jobs_submit(rq->srv->jobs, input, steps, n, &j);
    free(steps);
    if (r != SUBMIT_OK) return routes_queue_refusal(rq, r);
    rq->job = j; /* our reference, given back (jobs_detach) when the request completes */
    struct job_waiter w = {suspend_request, resume_request, rq};
    if (jobs_wait(rq->srv->jobs, j, &w)) return MHD_YES;
    return answer(rq);
}
