/* jobs: the job table and the worker pool.
 *
 * A job moves queued -> running -> succeeded | failed | canceled, and every accepted job
 * reaches one of the final states. Workers run the operation through the engine's run
 * context: progress comes from its callback, DELETE sets its cancel flag, --job-timeout
 * is its deadline. Results are stored meshes. A caller can wait on a job through a
 * struct job_waiter (the HTTP side: a suspended /v1/process request): whoever ends the
 * job calls its resume. jobs knows nothing of HTTP. Finished jobs are
 * forgotten result_ttl seconds after they finished. With a data directory every state
 * change is written to DIR/jobs/ID.json, and a job found queued or running there at start
 * is failed as interrupted.
 *
 * In the cluster (--database) the jobs are rows of the database (jobs_db.h), shared by
 * every replica: a submit is a committed row, the workers claim rows (waking on NOTIFY,
 * polling each second otherwise), a pulse thread renews the leases of the jobs running
 * here and writes their progress, requeues jobs whose lease expired anywhere, and
 * refreshes the jobs followed here that run elsewhere. What this table holds of a job
 * that does not run here is a copy of its row, read again on each jobs_get. */
#ifndef MESHD_SERVER_JOBS_H
#define MESHD_SERVER_JOBS_H

#include <stdatomic.h>
#include <stdbool.h>

#include <cjson/cJSON.h>

#include "ops.h"
#include "problems.h"

struct server;
struct stored;

/* Someone waiting for a job to end. jobs calls suspend(ctx) when the wait begins (in
 * jobs_wait, on its caller's thread) and resume(ctx) once when the job reaches a final
 * state (on a worker, or the thread that cancels it), both under the job table's lock, so
 * a resume never overtakes its suspend; neither may call back into jobs. ctx identifies
 * the waiter (jobs_detach) and must stay valid until jobs_detach. */
struct job_waiter {
    void (*suspend)(void *ctx);
    void (*resume)(void *ctx);
    void *ctx;
};

/* Someone following a job (GET /v1/jobs/{id}/events): jobs_follow calls suspend(ctx)
 * when there is nothing new for it, and resume(ctx) comes when there is — the job's
 * status or stage changed, its progress moved by a hundredth, it ended — or when
 * JOBS_HEARTBEAT_S have passed (a follower sends keep-alives). Both under the job table's
 * lock; neither may call back into jobs; resume may come when ctx is not suspended. */
struct job_watch {
    void (*suspend)(void *ctx);
    void (*resume)(void *ctx);
    void *ctx;
    struct job_watch *next;       /* jobs' list of j's followers */
    bool linked;
};

/* The heartbeat's period (serve.c's tick); a follower silent for twice that sends a
 * keep-alive, so a stream is never quiet for much more than three periods. */
#define JOBS_HEARTBEAT_S 5

/* What a follower has seen of a job: its status, stage and progress in hundredths. */
struct job_seen {
    int status;                   /* enum job_status, -1 before the first event */
    char stage[32];               /* a copy: a job's stage buffer changes under it */
    int percent;
};

enum job_status { JOB_QUEUED, JOB_RUNNING, JOB_SUCCEEDED, JOB_FAILED, JOB_CANCELED };

/* One step of a job: an operation and its checked parameters. */
struct job_step {
    const meshd_op *op;
    meshd_params params;
};

struct job {
    char id[33];
    const meshd_op *op;            /* the operation (a pipeline: its first step) */
    meshd_params params;
    struct job_step *more;         /* a pipeline's further steps (nmore), else NULL */
    size_t nmore;
    char name[160];                /* op->name, or a pipeline's names joined by ',' */
    cJSON *step_stats;             /* a pipeline's [{operation, stats}], once succeeded */
    char mesh_id[33];
    struct stored *input;          /* held while queued or running */
    enum job_status status;
    double progress;
    const char *stage;             /* the engine's static stage names */
    char stage_buf[32];            /* the stage of a job loaded from disk */
    double created, started, finished, expires;   /* wall clock; 0 = not yet */
    atomic_int cancel;
    /* failure: a problem */
    bool failed;                   /* error_type and the rest are set */
    enum problem_type error_type;
    char error_detail[600], error_param[64];
    long error_line;
    /* success */
    char result_id[33];
    cJSON *result_fields, *result_draco, *stats; /* result_draco: {field: Draco attribute id} */
    bool has_picture;              /* the operation's picture (remesh: its importance map) */
    unsigned char *picture;        /* its PNG, NULL when only in the data dir (ID.png) */
    size_t picture_size;
    struct job_waiter waiter;      /* ctx NULL: nobody waits */
    struct job_watch *watchers;    /* its followers, each holding a reference */
    /* the cluster (--database) */
    int attempt;                   /* the claim this replica runs it under (the fence) */
    bool here;                     /* running on this replica (its row's lease is ours) */
    bool in_table;                 /* the table's entry of its id (else a run's leftover) */
    bool ending;                   /* its run has ended: the lease needs no more renewals */
    double renewed_at;             /* meshd_now() of the last renewal of the lease */
    double renewed_progress;       /* and what it wrote */
    const char *renewed_stage;
    int refs;
    struct job *next;
};

/* SUBMIT_NO_STORAGE: the job's record could not be written to the data dir (errno says
 * why); SUBMIT_STORE_FULL: its result could not be held (store_full); SUBMIT_NO_DATABASE:
 * the cluster's database is unreachable; the job was not accepted. */
enum submit_result { SUBMIT_OK, SUBMIT_QUEUE_FULL, SUBMIT_DRAINING, SUBMIT_NO_STORAGE, SUBMIT_STORE_FULL,
                     SUBMIT_NO_DATABASE };

/* Set params from a JSON object (a request's "params", a job record's), each value by its
 * JSON type; an array is a LIST parameter's numbers, nested arrays ([[x, y, z], ...])
 * flattened. 0, or -1 with run filled (naming the parameter). */
int jobs_params_from_json(meshd_params *p, const cJSON *obj, meshd_run *run);

/* Create the table (loading DIR/jobs when there is a data dir) and start the workers. */
struct jobs *jobs_create(struct server *srv)
    __attribute__((warn_unused_result));
/* Stop the workers (after jobs_drain) and free everything. */
void jobs_free(struct jobs *js);

/* Queue a job of nsteps steps (1: one operation; up to MESHD_MAX_STEPS: a pipeline) on
 * input (the reference is taken over, also when refused). The steps are copied. On SUBMIT_OK *out is a referenced job (release it, or jobs_detach it after
 * jobs_wait). */
enum submit_result jobs_submit(struct jobs *js, struct stored *input, const struct job_step *steps,
                               size_t nsteps, struct job **out)
    __attribute__((warn_unused_result));

/* The job of id, referenced; NULL when unknown or expired. */
struct job *jobs_get(struct jobs *js, const char *id)
    __attribute__((warn_unused_result));
void jobs_release(struct jobs *js, struct job *j);

/* Cancel: 0 a queued job canceled now, 1 a running job asked to stop, -1 unknown,
 * -2 already finished, -3 the database is unreachable. */
int jobs_cancel(struct jobs *js, const char *id)
    __attribute__((warn_unused_result));

/* The PNG of a succeeded job's picture (a copy to free), read from the data dir for a
 * job of an earlier run. 0, or -1 when the job has none (or its file is gone). */
int jobs_picture(struct jobs *js, struct job *j, unsigned char **png, size_t *size)
    __attribute__((warn_unused_result));

/* The job as JSON (the contract's job object). */
cJSON *jobs_describe(struct jobs *js, struct job *j)
    __attribute__((warn_unused_result));

/* Whether the job has reached a final state (under the table's lock). */
bool jobs_finished(struct jobs *js, struct job *j);

/* Wait for j unless it has already finished: registers w (copied; j has one waiter) and
 * calls w->suspend, then returns true; false when j has finished (nothing is called). */
bool jobs_wait(struct jobs *js, struct job *j, const struct job_waiter *w)
    __attribute__((warn_unused_result));

/* The waiter whose ctx is waiter_ctx is going away: forget it (when it is j's) and
 * release the caller's reference to j. */
void jobs_detach(struct jobs *js, struct job *j, const void *waiter_ctx);

/* For a follower w of j (the caller holds a reference to j): true with *seen updated
 * (and *final set when the job has ended) when the job has changed since *seen; false
 * when not, after linking w to j's followers and calling w->suspend. */
bool jobs_follow(struct jobs *js, struct job *j, struct job_watch *w, struct job_seen *seen, bool *final)
    __attribute__((warn_unused_result));

/* w follows j no more (unlinked when linked); the caller's reference stays its own. */
void jobs_unfollow(struct jobs *js, struct job *j, struct job_watch *w);

/* Resume every follower of every job: the heartbeat (serve.c's tick). */
void jobs_heartbeat(struct jobs *js);

/* Forget finished jobs past their expiry. */
void jobs_expire(struct jobs *js, double now);

/* Shutdown: cancel queued jobs, give running ones up to grace seconds, then cancel them
 * and wait for the workers to become idle. */
void jobs_drain(struct jobs *js, double grace);

/* Whether the cluster's database is unreachable (a job not found may exist). */
bool jobs_unreachable(struct jobs *js);

/* Queue depth, capacity, running jobs (in the cluster: the cluster's), jobs held. */
void jobs_counts(struct jobs *js, size_t *queued, size_t *capacity, size_t *running,
                 size_t *held);

const char *jobs_status_name(enum job_status s);

/* Seconds a refused client should wait: the queue's expected drain time, at least 1. */
double jobs_retry_after(struct jobs *js);

#endif
