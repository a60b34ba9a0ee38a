/* metrics: counters and histograms, rendered in the Prometheus text format with the
 * gauges the caller collects (the /metrics route reads them from jobs and store). */
#ifndef MESHD_SERVER_METRICS_H
#define MESHD_SERVER_METRICS_H

#include <stdbool.h>
#include <stddef.h>

struct metrics;

/* The gauges of one rendering, read by the caller just before. */
struct metrics_gauges {
    size_t queue_depth;      /* jobs waiting for a worker */
    size_t queue_capacity;   /* jobs that may wait */
    size_t jobs_running;
    size_t meshes_stored;
    size_t stored_bytes;     /* memory the held meshes take */
    size_t stored_budget;    /* --max-stored-mb */
    /* the factor cache (cache.h) */
    size_t factor_entries, factor_bytes, factor_budget;
    unsigned long long factor_hits, factor_misses, factor_evictions;
    /* the cluster (--database): whether it is one, the database reached, its counters */
    bool cluster, database_up;
    unsigned long database_failures, database_reconnects;
};

struct metrics *metrics_create(void)
    __attribute__((warn_unused_result));
void metrics_free(struct metrics *m);

/* One request answered: route pattern (never a raw path), method, status (0: none). */
void metrics_request(struct metrics *m, const char *route, const char *method, unsigned status);
/* One job ended: operation, outcome (succeeded, failed, canceled), seconds it ran. */
void metrics_job(struct metrics *m, const char *operation, const char *outcome, double seconds);

/* The exposition text (malloc'ed, *len bytes) with the gauges g; NULL when out of memory. */
char *metrics_render(struct metrics *m, const struct metrics_gauges *g, size_t *len)
    __attribute__((warn_unused_result));

#endif
