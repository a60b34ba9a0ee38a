/* jobs_db: the cluster's job queue, the table meshd_jobs (the SQL of jobs.c's --database
 * mode). One short statement each; none leaves a transaction open.
 *
 * A row is a job: doc, its record (the job object as jobs.c writes it, with the times),
 * and the state machine in columns that override the record's: status, progress, stage,
 * started, finished, expires, error (a problem object), the attempts counted at each
 * claim, and the lease (owner, lease_until on the database's clock). A replica claims the
 * oldest queued job (FOR UPDATE SKIP LOCKED), renews its lease while it runs, and commits
 * the end only while the lease is still its own (the owner and the attempt match: fenced);
 * any replica puts a job whose lease expired back in the queue, or fails it after
 * max_attempts. Changes are announced on the channels below (NOTIFY: delivered when the
 * statement commits). Return values: -1 always means the database was unreachable or the
 * statement failed (logged by db.c). */
#ifndef MESHD_SERVER_JOBS_DB_H
#define MESHD_SERVER_JOBS_DB_H

#include <stdbool.h>
#include <stddef.h>

struct db;

#define JOBS_DB_QUEUE_CHANNEL "meshd_queue" /* a job was queued (payload: nothing) */
#define JOBS_DB_JOB_CHANNEL "meshd_job"     /* a job changed (payload: its id) */

/* A job's row as read. doc and error are malloc'ed (error NULL when none). */
struct jobs_db_row {
    char id[33];
    char *doc;
    char status[16];
    double progress;
    char stage[32];
    double started, finished, expires;   /* 0 when NULL */
    char *error;
    int attempts;
    bool cancel;                          /* a DELETE asked the running job to stop */
};
void jobs_db_row_free(struct jobs_db_row *row);

/* Queue a job unless queue_cap jobs are queued already: 0, 1 (the queue is full), -1. */
int jobs_db_insert(struct db *d, const char *id, const char *doc, const char *mesh, double created,
                   long max_attempts, long queue_cap);

/* Claim the oldest queued job for owner with a lease of lease_s: 1 (row filled), 0 (none), -1. */
int jobs_db_claim(struct db *d, const char *owner, double lease_s, double now, struct jobs_db_row *row);

/* Renew owner's lease on a job at attempt and write its progress (announced when
 * announce): 1 (still ours; *cancel: a DELETE asked it to stop), 0 (the lease is lost), -1. */
int jobs_db_renew(struct db *d, const char *id, const char *owner, int attempt, double lease_s,
                  double progress, const char *stage, bool announce, bool *cancel);

/* The end of a job, fenced: committed only while owner holds the lease at attempt.
 * error (a problem object's JSON) and png may be NULL. 1 committed, 0 fenced out, -1. */
int jobs_db_finish(struct db *d, const char *id, const char *owner, int attempt, const char *status,
                   const char *doc, double finished, double expires, const char *error,
                   const unsigned char *png, size_t png_size);

/* Give a job back to the queue (a replica shutting down), the attempt not counted: 1, 0, -1. */
int jobs_db_release(struct db *d, const char *id, const char *owner, int attempt);

/* Cancel: 0 a queued job canceled (error: its problem JSON), 1 a running job asked to stop,
 * 2 unknown, 3 already finished, -1. */
int jobs_db_cancel(struct db *d, const char *id, double now, double expires, const char *error);

/* The row of id: 1 (filled), 0 (no such job), -1. */
int jobs_db_fetch(struct db *d, const char *id, struct jobs_db_row *row);

/* A succeeded job's picture (malloc'ed): 1, 0 (none), -1. */
int jobs_db_picture(struct db *d, const char *id, unsigned char **png, size_t *size);

/* Requeue the running jobs whose lease expired, and fail (error, expires) those that have
 * had max_attempts: the jobs changed, or -1. */
long jobs_db_recover(struct db *d, double now, double expires, const char *error);

/* Delete the finished jobs past their expiry: 0, or -1. */
int jobs_db_expire(struct db *d, double now);

/* The cluster's queued and running jobs: 0, or -1. */
int jobs_db_counts(struct db *d, size_t *queued, size_t *running);

#endif
