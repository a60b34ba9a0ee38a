/* stats: the flat record of numbers and short strings an operation returns.
 *
 * Keys are kept in insertion order (so JSON output is deterministic); setting a key twice
 * replaces its value. Non-finite numbers are stored as given; writers print them as null. */
#ifndef MESHD_STATS_H
#define MESHD_STATS_H

#include <stdbool.h>
#include <stddef.h>

#include "run.h"

typedef struct meshd_stat {
    char *key;
    char *text;      /* NULL for a number */
    double number;
} meshd_stat;

typedef struct meshd_stats {
    size_t count, cap;
    meshd_stat *items;
    bool failed;     /* sticky: a set ran out of memory (the entry is missing) */
} meshd_stats;

meshd_stats *meshd_stats_create(meshd_run *run);
void meshd_stats_free(meshd_stats *s);

/* Set key to a number or a string (copied). s may be NULL (nothing is recorded). An
 * allocation failure sets s->failed and returns MESHD_E_NOMEM; algorithms set their stats
 * and leave the check to whoever owns them (meshd_stats_status, called by meshd_op_run),
 * instead of a branch per entry. */
meshd_status meshd_stats_set_num(meshd_stats *s, const char *key, double value);
meshd_status meshd_stats_set_str(meshd_stats *s, const char *key, const char *text);

/* MESHD_OK, or MESHD_E_NOMEM recorded in run when a set failed ("out of memory for stats"). */
meshd_status meshd_stats_status(const meshd_stats *s, meshd_run *run)
    __attribute__((warn_unused_result));

/* The entry of that key, or NULL. */
const meshd_stat *meshd_stats_get(const meshd_stats *s, const char *key);

#endif
