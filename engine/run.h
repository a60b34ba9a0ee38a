/* run: the context every long engine call takes.
 *
 * It carries a progress callback, a cancel flag that another thread may set, a deadline,
 * and the error slot (status code + message + where: input line or parameter name).
 * Engine functions return a meshd_status; on failure the details are in the run.
 * A NULL run is accepted everywhere (no progress, no cancel, errors not recorded). */
#ifndef MESHD_RUN_H
#define MESHD_RUN_H

#include <stdatomic.h>
#include <stddef.h>

/* Status codes. 0 is success; the numbers are never reused. */
typedef enum meshd_status {
    MESHD_OK = 0,
    MESHD_E_PARAM = 1,      /* bad parameter value or name (CLI exit 2, HTTP 400) */
    MESHD_E_INPUT = 2,      /* malformed or unsupported input file (exit 3, HTTP 400) */
    MESHD_E_TOPOLOGY = 3,   /* valid mesh the operation cannot process (exit 4, HTTP 422) */
    MESHD_E_SOLVER = 4,     /* numerical failure, e.g. matrix not positive definite (exit 4) */
    MESHD_E_NOMEM = 5,      /* allocation failed (exit 5, HTTP 500/503) */
    MESHD_E_IO = 6,         /* reading or writing a file failed (exit 3 on input) */
    MESHD_E_CANCELED = 7,   /* the cancel flag was set */
    MESHD_E_TIMEOUT = 8,    /* the deadline passed */
    MESHD_E_LIMIT = 9,      /* input over a configured limit (HTTP 413) */
    MESHD_E_INTERNAL = 10   /* a bug: an invariant did not hold (exit 5) */
} meshd_status;

/* Progress callback: fraction in [0, 1] over the whole call, never decreasing (a pass that
 * goes over its stage again reports the highest fraction so far), stage a short static
 * name. */
typedef void (*meshd_progress_fn)(void *user, double fraction, const char *stage);

typedef struct meshd_run {
    meshd_progress_fn progress;   /* may be NULL */
    void *progress_user;
    const atomic_int *cancel;     /* may be NULL; nonzero means stop */
    double deadline;              /* meshd_now() seconds; 0 means none */

    /* error slot, filled by meshd_fail*: the first failure wins */
    meshd_status status;
    char message[512];
    long line;                    /* input line (OBJ) or byte offset; 0 when not known */
    char param[64];               /* parameter name, "" when not about a parameter */

    /* progress mapping of the current stage: fraction = lo + (hi - lo) * local */
    double stage_lo, stage_hi;
    const char *stage;
    unsigned long polls;
    double reported;              /* the highest fraction reported: progress never goes back */
    /* work an operation may keep for the next call on the same input (cache.h): the cache,
     * and the key naming the input (the daemon's stored mesh id); NULL: nothing is kept */
    struct meshd_cache *cache;
    const char *cache_key;
} meshd_run;

/* Initialize a run with no callback, no cancel flag and no deadline. */
void meshd_run_init(meshd_run *run);

/* Record a failure (when none is recorded yet) and return code. printf-style message. */
meshd_status meshd_fail(meshd_run *run, meshd_status code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Same, with the input line where it was found. */
meshd_status meshd_fail_line(meshd_run *run, meshd_status code, long line, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* Same, naming the parameter at fault. */
meshd_status meshd_fail_param(meshd_run *run, meshd_status code, const char *param,
                              const char *fmt, ...) __attribute__((format(printf, 4, 5)));

/* Put "what: " before the recorded failure's message (where it happened, e.g. which piece
 * of a mesh); nothing when no failure is recorded. */
void meshd_run_prefix(meshd_run *run, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Clear the error slot (status back to MESHD_OK). */
void meshd_run_clear(meshd_run *run);

/* Enter a stage that covers [lo, hi] of the overall progress. */
void meshd_run_stage(meshd_run *run, const char *name, double lo, double hi);

/* Report progress done/total within the current stage and check cancel and deadline.
 * Cheap enough to call every element: it does real work only every 256 calls
 * and whenever done == 0 or done == total.
 * Returns MESHD_OK, or MESHD_E_CANCELED / MESHD_E_TIMEOUT (also recorded in run). */
meshd_status meshd_run_poll(meshd_run *run, size_t done, size_t total)
    __attribute__((warn_unused_result));

/* ---- progress helpers ----
 *
 * A function that splits its caller's stage into sub-stages saves it, enters parts of it,
 * and gives it back: the caller's progress mapping is as it was, and progress never runs
 * backwards (leaving does not report the stage's start again). */
typedef struct meshd_run_scope {
    meshd_run *run;
    const char *stage;
    double lo, hi;
} meshd_run_scope;

/* Save the caller's current stage ([0, 1] with a NULL run). */
meshd_run_scope meshd_run_enter(meshd_run *run);
/* Enter the sub-stage `name` covering the part [a, b] (fractions) of the saved stage. */
void meshd_run_substage(const meshd_run_scope *scope, const char *name, double a, double b);
/* Back to the saved stage. */
void meshd_run_leave(const meshd_run_scope *scope);

/* Progress over several passes whose total work is known up front: each pass adds its
 * units, so the fraction only grows. Start with {run, 0, total}. */
typedef struct meshd_run_ticks {
    meshd_run *run;
    size_t done, total;
} meshd_run_ticks;

/* Add n units and poll (meshd_run_poll: canceled / timed out are returned). Polls at 0 and
 * at the total always do real work, so even a small input sees the cancel flag. */
static inline meshd_status meshd_run_tick(meshd_run_ticks *t, size_t n)
{
    t->done += n;
    if (t->done > t->total) t->done = t->total;
    return meshd_run_poll(t->run, t->done, t->total);
}

/* Monotonic clock in seconds. */
double meshd_now(void);

/* A short English name of a status code ("canceled"). */
const char *meshd_status_name(meshd_status st);

#endif
