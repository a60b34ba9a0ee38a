#include "metrics.h"

#include <pthread.h>
#include <stdio.h>
#include <unistd.h>
#include <stdlib.h>
#include <string.h>

#define MAX_SERIES 256
static const double buckets[] = {0.001, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 300};
#define NBUCKETS (sizeof buckets / sizeof buckets[0])

struct request_series {
    const char *route;   /* static strings: route patterns and MHD's method names */
    char method[16];
    unsigned status;
    unsigned long count;
};

/* the operation label is copied: a pipeline's name lives in its job, which expires */
struct job_series {
    char operation[160];
    const char *outcome;       /* a static status name */
    unsigned long count;
};

struct duration_series {
    char operation[160];
    unsigned long bucket[NBUCKETS + 1];
    double sum;
    unsigned long count;
};

struct metrics {
    pthread_mutex_t lock;
    struct request_series req[MAX_SERIES];
    size_t nreq;
    struct job_series job[MAX_SERIES];
    size_t njob;
    struct duration_series dur[64];
    size_t ndur;
};

struct metrics *metrics_create(void)
{
    struct metrics *m = calloc(1, sizeof *m);
    if (m) pthread_mutex_init(&m->lock, NULL);
    return m;
}

void metrics_free(struct metrics *m)
{
    if (!m) return;
    pthread_mutex_destroy(&m->lock);
    free(m);
}

static const char *known_method(const char *method)
{
    static const char *methods[] = {"GET", "HEAD", "POST", "PUT", "DELETE", "OPTIONS", "PATCH"};
    for (size_t i = 0; i < sizeof methods / sizeof methods[0]; i++)
        if (strcmp(method, methods[i]) == 0) return methods[i];
    return "other";
}

void metrics_request(struct metrics *m, const char *route, const char *method, unsigned status)
{
    method = known_method(method);
    pthread_mutex_lock(&m->lock);
    size_t i;
    for (i = 0; i < m->nreq; i++)
        if (m->req[i].route == route && strcmp(m->req[i].method, method) == 0 &&
            m->req[i].status == status)
            break;
    if (i == m->nreq && m->nreq < MAX_SERIES) {
        m->req[i].route = route;
        snprintf(m->req[i].method, sizeof m->req[i].method, "%s", method);
        m->req[i].status = status;
        m->nreq++;
    }
    if (i < m->nreq) m->req[i].count++;
    pthread_mutex_unlock(&m->lock);
}

void metrics_job(struct metrics *m, const char *operation, const char *outcome, double seconds)
{
    pthread_mutex_lock(&m->lock);
    size_t i;
    for (i = 0; i < m->njob; i++)
        if (strcmp(m->job[i].operation, operation) == 0 && strcmp(m->job[i].outcome, outcome) == 0)
            break;
    if (i == m->njob && m->njob < MAX_SERIES) {
        struct job_series *js = &m->job[m->njob++];
        snprintf(js->operation, sizeof js->operation, "%s", operation);
        js->outcome = outcome;
        js->count = 0;
    }
    if (i < m->njob) m->job[i].count++;
    for (i = 0; i < m->ndur; i++)
        if (strcmp(m->dur[i].operation, operation) == 0) break;
    if (i == m->ndur && m->ndur < 64)
        snprintf(m->dur[m->ndur++].operation, sizeof m->dur[0].operation, "%s", operation);
    if (i < m->ndur) {
        struct duration_series *d = &m->dur[i];
        size_t b = 0;
        while (b < NBUCKETS && seconds > buckets[b]) b++;
        d->bucket[b]++;
        d->sum += seconds;
        d->count++;
    }
    pthread_mutex_unlock(&m->lock);
}

char *metrics_render(struct metrics *m, const struct metrics_gauges *g, size_t *len)
{
    char *text = NULL;
    FILE *f = open_memstream(&text, len);
    if (!f) return NULL;
    pthread_mutex_lock(&m->lock);
    fprintf(f, "# HELP meshd_http_requests_total HTTP requests, by route pattern, method and status (aborted: the client left first).\n"
               "# TYPE meshd_http_requests_total counter\n");
    for (size_t i = 0; i < m->nreq; i++) {
        char status[16] = "aborted"; /* the client went away before an answer */
        if (m->req[i].status) snprintf(status, sizeof status, "%u", m->req[i].status);
        fprintf(f, "meshd_http_requests_total{route=\"%s\",method=\"%s\",status=\"%s\"} %lu\n",
                m->req[i].route, m->req[i].method, status, m->req[i].count);
    }
    fprintf(f, "# HELP meshd_jobs_total Jobs ended, by operation and outcome.\n"
               "# TYPE meshd_jobs_total counter\n");
    for (size_t i = 0; i < m->njob; i++)
        fprintf(f, "meshd_jobs_total{operation=\"%s\",outcome=\"%s\"} %lu\n", m->job[i].operation,
                m->job[i].outcome, m->job[i].count);
    fprintf(f, "# HELP meshd_job_duration_seconds Time jobs ran, by operation.\n"
               "# TYPE meshd_job_duration_seconds histogram\n");
    for (size_t i = 0; i < m->ndur; i++) {
        const struct duration_series *d = &m->dur[i];
        unsigned long cum = 0;
        for (size_t b = 0; b < NBUCKETS; b++) {
            cum += d->bucket[b];
            fprintf(f, "meshd_job_duration_seconds_bucket{operation=\"%s\",le=\"%g\"} %lu\n",
                    d->operation, buckets[b], cum);
        }
        fprintf(f, "meshd_job_duration_seconds_bucket{operation=\"%s\",le=\"+Inf\"} %lu\n",
                d->operation, d->count);
        fprintf(f, "meshd_job_duration_seconds_sum{operation=\"%s\"} %.6f\n", d->operation, d->sum);
        fprintf(f, "meshd_job_duration_seconds_count{operation=\"%s\"} %lu\n", d->operation, d->count);
    }
    pthread_mutex_unlock(&m->lock);
    fprintf(f, "# HELP meshd_queue_depth Jobs waiting for a worker.\n# TYPE meshd_queue_depth gauge\n"
               "meshd_queue_depth %zu\n", g->queue_depth);
    fprintf(f, "# HELP meshd_queue_capacity Jobs that may wait.\n# TYPE meshd_queue_capacity gauge\n"
               "meshd_queue_capacity %zu\n", g->queue_capacity);
    fprintf(f, "# HELP meshd_jobs_running Jobs running now.\n# TYPE meshd_jobs_running gauge\n"
               "meshd_jobs_running %zu\n", g->jobs_running);
    fprintf(f, "# HELP meshd_meshes_stored Meshes held.\n# TYPE meshd_meshes_stored gauge\n"
               "meshd_meshes_stored %zu\n", g->meshes_stored);
    fprintf(f, "# HELP meshd_stored_bytes Memory the held meshes take.\n# TYPE meshd_stored_bytes gauge\n"
               "meshd_stored_bytes %zu\n", g->stored_bytes);
    fprintf(f, "# HELP meshd_stored_budget_bytes --max-stored-mb.\n# TYPE meshd_stored_budget_bytes gauge\n"
               "meshd_stored_budget_bytes %zu\n", g->stored_budget);
    long pages = 0, resident = 0;
    FILE *statm = fopen("/proc/self/statm", "r");
    if (statm && fscanf(statm, "%ld %ld", &pages, &resident) == 2)
        fprintf(f, "# HELP process_resident_memory_bytes Resident memory of the daemon.\n"
                   "# TYPE process_resident_memory_bytes gauge\nprocess_resident_memory_bytes %ld\n",
                resident * sysconf(_SC_PAGESIZE));
    if (statm) fclose(statm);
    fprintf(f, "# HELP meshd_factor_cache_entries Precomputations (matrix factors) kept for stored meshes.\n"
               "# TYPE meshd_factor_cache_entries gauge\nmeshd_factor_cache_entries %zu\n", g->factor_entries);
    fprintf(f, "# HELP meshd_factor_cache_bytes Memory they take.\n# TYPE meshd_factor_cache_bytes gauge\n"
               "meshd_factor_cache_bytes %zu\n", g->factor_bytes);
    fprintf(f, "# HELP meshd_factor_cache_budget_bytes --factor-cache-mb.\n"
               "# TYPE meshd_factor_cache_budget_bytes gauge\nmeshd_factor_cache_budget_bytes %zu\n",
            g->factor_budget);
    fprintf(f, "# HELP meshd_factor_cache_lookups_total Lookups, by result (hit: a job reused the factors).\n"
               "# TYPE meshd_factor_cache_lookups_total counter\n"
               "meshd_factor_cache_lookups_total{result=\"hit\"} %llu\n"
               "meshd_factor_cache_lookups_total{result=\"miss\"} %llu\n",
            g->factor_hits, g->factor_misses);
    fprintf(f, "# HELP meshd_factor_cache_evictions_total Entries evicted to stay within the budget.\n"
               "# TYPE meshd_factor_cache_evictions_total counter\nmeshd_factor_cache_evictions_total %llu\n",
            g->factor_evictions);
    if (g->cluster)
        fprintf(f, "# HELP meshd_database_up Whether this replica reaches the cluster's database.\n"
                   "# TYPE meshd_database_up gauge\nmeshd_database_up %d\n"
                   "# HELP meshd_database_failures_total Connections to the database that failed.\n"
                   "# TYPE meshd_database_failures_total counter\nmeshd_database_failures_total %lu\n"
                   "# HELP meshd_database_reconnects_total Times the database was reached again after a failure.\n"
                   "# TYPE meshd_database_reconnects_total counter\nmeshd_database_reconnects_total %lu\n",
                g->database_up, g->database_failures, g->database_reconnects);
    fclose(f);
    return text;
}
