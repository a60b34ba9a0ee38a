/* GET /v1/health, GET /v1/ready, GET /metrics, GET /v1/operations */
#include <stdio.h>
#include <stdlib.h>

#include "cache.h"
#include "db.h"
#include "jobs.h"
#include "metrics.h"
#include "ops.h"
#include "reply.h"
#include "router.h"
#include "store.h"
#include "version.h"

enum MHD_Result routes_health(struct request *rq)
{
    struct server *srv = rq->srv;
    size_t queued, capacity, running, held, meshes, bytes;
    jobs_counts(srv->jobs, &queued, &capacity, &running, &held);
    store_counts(srv->store, &meshes, &bytes);
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "status", "ok");
    cJSON_AddStringToObject(o, "version", MESHD_VERSION);
    cJSON_AddNumberToObject(o, "workers", (double)srv->cfg.workers);
    cJSON_AddNumberToObject(o, "queue_depth", (double)queued);
    cJSON_AddNumberToObject(o, "queue_capacity", (double)capacity);
    cJSON_AddNumberToObject(o, "jobs_running", (double)running);
    cJSON_AddNumberToObject(o, "jobs_held", (double)held);
    cJSON_AddNumberToObject(o, "meshes_stored", (double)meshes);
    cJSON_AddNumberToObject(o, "bytes_stored", (double)bytes);
    cJSON_AddNumberToObject(o, "uptime_s", meshd_now() - srv->started);
    cJSON_AddBoolToObject(o, "draining", atomic_load(&srv->draining));
    /* the cluster: whether this replica reaches the database; queue_depth is the cluster's */
    if (srv->db) cJSON_AddStringToObject(o, "database", db_up(srv->db) ? "up" : "unreachable");
    else cJSON_AddNullToObject(o, "database");
    return reply_json(rq, MHD_HTTP_OK, o);
}

enum MHD_Result routes_ready(struct request *rq)
{
    struct server *srv = rq->srv;
    if (atomic_load(&srv->draining))
        return reply_problem(rq, PROBLEM_SHUTTING_DOWN, NULL, 0, "the daemon is draining");
    if (srv->db && !db_up(srv->db))
        return reply_problem(rq, PROBLEM_DATABASE_UNAVAILABLE, NULL, 0,
                             "not ready: the cluster's database is unreachable (reconnecting)");
    size_t queued, capacity, running, held;
    jobs_counts(srv->jobs, &queued, &capacity, &running, &held);
    if (queued >= capacity) {
        char retry[32];
        snprintf(retry, sizeof retry, "%.0f", jobs_retry_after(srv->jobs));
        reply_header(rq, MHD_HTTP_HEADER_RETRY_AFTER, retry);
        return reply_problem_status(rq, MHD_HTTP_SERVICE_UNAVAILABLE, PROBLEM_QUEUE_FULL,
                                    "not ready: the job queue is full (%zu waiting)", queued);
    }
    cJSON *o = cJSON_CreateObject();
    cJSON_AddBoolToObject(o, "ready", 1);
    return reply_json(rq, MHD_HTTP_OK, o);
}

enum MHD_Result routes_metrics(struct request *rq)
{
    struct server *srv = rq->srv;
    struct metrics_gauges g;
    size_t held;
    jobs_counts(srv->jobs, &g.queue_depth, &g.queue_capacity, &g.jobs_running, &held);
    store_counts(srv->store, &g.meshes_stored, &g.stored_bytes);
    g.stored_budget = store_budget(srv->store);
    meshd_cache_stats cs = meshd_cache_get_stats(store_factor_cache(srv->store));
    g.factor_entries = cs.entries, g.factor_bytes = cs.bytes, g.factor_budget = cs.budget;
    g.factor_hits = cs.hits, g.factor_misses = cs.misses, g.factor_evictions = cs.evictions;
    g.cluster = srv->db != NULL;
    g.database_up = srv->db && db_up(srv->db);
    g.database_failures = g.database_reconnects = 0;
    if (srv->db) db_counts(srv->db, &g.database_failures, &g.database_reconnects);
    size_t len = 0;
    char *text = metrics_render(srv->metrics, &g, &len);
    if (!text) return reply_problem(rq, PROBLEM_INTERNAL, NULL, 0, "cannot render the metrics");
    return reply_bytes(rq, MHD_HTTP_OK, "text/plain; version=0.0.4; charset=utf-8", text, len);
}

enum MHD_Result routes_operations(struct request *rq)
{
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    if (!f) return reply_problem(rq, PROBLEM_INTERNAL, NULL, 0, "out of memory");
    meshd_status st = meshd_ops_write_json(f, NULL);
    fclose(f);
    if (st) {
        free(text);
        return reply_problem(rq, PROBLEM_INTERNAL, NULL, 0, "cannot write the operation table");
    }
    return reply_bytes(rq, MHD_HTTP_OK, "application/json", text, len);
}
