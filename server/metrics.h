/* metrics: counters and histograms, rendered in the Prometheus text format. */
#ifndef MESHD_SERVER_METRICS_H
#define MESHD_SERVER_METRICS_H

#include <stddef.h>

struct server;
struct metrics;

struct metrics *metrics_create(void);
void metrics_free(struct metrics *m);

/* One request answered: route pattern (never a raw path), method, status (0: none). */
void metrics_request(struct metrics *m, const char *route, const char *method, unsigned status);
/* One job ended: operation, outcome (succeeded, failed, canceled), seconds it ran. */
void metrics_job(struct metrics *m, const char *operation, const char *outcome, double seconds);

/* The exposition text (malloc'ed), gauges read from srv. */
char *metrics_render(struct metrics *m, struct server *srv, size_t *len);

#endif
