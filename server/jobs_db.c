#include "jobs_db.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "db.h"

void jobs_db_row_free(struct jobs_db_row *row)
{
    free(row->doc);
    free(row->error);
    row->doc = row->error = NULL;
}

/* Numbers as statement parameters: %.6f keeps microseconds of a wall-clock time. */
#define NUM(name, x) char name[40]; snprintf(name, sizeof name, "%.6f", (double)(x))
#define INT(name, x) char name[24]; snprintf(name, sizeof name, "%ld", (long)(x))

/* Only while this replica still holds the lease of that claim (the fence): $1 id, $2
 * owner, $3 attempt */
#define FENCED "WHERE id = $1 AND owner = $2 AND attempts = $3::int AND status = 'running' "

int jobs_db_insert(struct db *d, const char *id, const char *doc, const char *mesh, double created,
                   long max_attempts, long queue_cap)
{
    NUM(t, created);
    INT(attempts, max_attempts);
    INT(cap, queue_cap);
    const char *v[] = {id, doc, mesh, t, attempts, cap};
    long k = db_command(d, "queue job",
                     "INSERT INTO meshd_jobs (id, doc, mesh, status, created, max_attempts) "
                     "SELECT $1, $2, $3, 'queued', $4::float8, $5::int "
                     "WHERE (SELECT count(*) FROM meshd_jobs WHERE status = 'queued') < $6::int "
                     "RETURNING pg_notify('" JOBS_DB_QUEUE_CHANNEL "', '')",
                     6, v, NULL);
    return k < 0 ? -1 : k == 0;
}

static double num_at(PGresult *r, int row, int col)
{
    return PQgetisnull(r, row, col) ? 0 : atof(PQgetvalue(r, row, col));
}

static char *dup_at(PGresult *r, int row, int col)
{
    return PQgetisnull(r, row, col) ? NULL : strdup(PQgetvalue(r, row, col));
}

/* The columns every read returns, in this order */
#define ROW_COLUMNS "id, doc, status, progress, stage, started, finished, expires, error, attempts, cancel"

static int fill_row(PGresult *r, struct jobs_db_row *row)
{
    memset(row, 0, sizeof *row);
    snprintf(row->id, sizeof row->id, "%s", PQgetvalue(r, 0, 0));
    row->doc = dup_at(r, 0, 1);
    snprintf(row->status, sizeof row->status, "%s", PQgetvalue(r, 0, 2));
    row->progress = num_at(r, 0, 3);
    snprintf(row->stage, sizeof row->stage, "%s", PQgetvalue(r, 0, 4));
    row->started = num_at(r, 0, 5);
    row->finished = num_at(r, 0, 6);
    row->expires = num_at(r, 0, 7);
    row->error = dup_at(r, 0, 8);
    row->attempts = atoi(PQgetvalue(r, 0, 9));
    row->cancel = PQgetvalue(r, 0, 10)[0] == 't';
    if (!row->doc) {
        jobs_db_row_free(row);
        return -1;
    }
    return 1;
}

int jobs_db_claim(struct db *d, const char *owner, double lease_s, double now, struct jobs_db_row *row)
{
    NUM(lease, lease_s);
    NUM(t, now);
    const char *v[] = {owner, lease, t};
    PGresult *r = db_exec(d, "claim job",
                       "UPDATE meshd_jobs SET status = 'running', owner = $1, attempts = attempts + 1, "
                       "lease_until = now() + make_interval(secs => $2::float8), "
                       "started = coalesce(started, $3::float8), progress = 0, stage = 'starting' "
                       "WHERE id = (SELECT id FROM meshd_jobs WHERE status = 'queued' ORDER BY created "
                       "LIMIT 1 FOR UPDATE SKIP LOCKED) "
                       "RETURNING " ROW_COLUMNS ", pg_notify('" JOBS_DB_JOB_CHANNEL "', id)",
                       3, v, NULL, false);
    int got = !r ? -1 : PQntuples(r) == 1 ? fill_row(r, row) : 0;
    PQclear(r);
    return got;
}

int jobs_db_renew(struct db *d, const char *id, const char *owner, int attempt, double lease_s,
                  double progress, const char *stage, bool announce, bool *cancel)
{
    INT(a, attempt);
    NUM(lease, lease_s);
    NUM(p, progress);
    const char *v[] = {id, owner, a, lease, p, stage, announce ? "t" : "f"};
    PGresult *r = db_exec(d, "renew lease",
                       "UPDATE meshd_jobs SET lease_until = now() + make_interval(secs => $4::float8), "
                       "progress = $5::float8, stage = $6 " FENCED
                       "RETURNING cancel, CASE WHEN $7::bool THEN pg_notify('" JOBS_DB_JOB_CHANNEL "', id) END",
                       7, v, NULL, false);
    int ours = !r ? -1 : PQntuples(r) == 1;
    if (ours == 1) *cancel = PQgetvalue(r, 0, 0)[0] == 't';
    PQclear(r);
    return ours;
}

int jobs_db_finish(struct db *d, const char *id, const char *owner, int attempt, const char *status,
                   const char *doc, double finished, double expires, const char *error,
                   const unsigned char *png, size_t png_size)
{
    INT(a, attempt);
    NUM(f, finished);
    NUM(e, expires);
    const char *v[] = {id, owner, a, status, doc, f, e, error, (const char *)png};
    const int lens[] = {0, 0, 0, 0, 0, 0, 0, 0, png ? (int)png_size : 0};
    long k = db_command(d, "finish job",
                        "UPDATE meshd_jobs SET status = $4, doc = $5, finished = $6::float8, "
                        "expires = $7::float8, error = $8, picture = $9, owner = NULL, lease_until = NULL, "
                        "progress = CASE WHEN $4 = 'succeeded' THEN 1 ELSE progress END " FENCED
                        "RETURNING pg_notify('" JOBS_DB_JOB_CHANNEL "', id)",
                        9, v, lens);
    return k < 0 ? -1 : k == 1;
}

int jobs_db_release(struct db *d, const char *id, const char *owner, int attempt)
{
    INT(a, attempt);
    const char *v[] = {id, owner, a};
    long k = db_command(d, "release job",
                        "UPDATE meshd_jobs SET status = 'queued', owner = NULL, lease_until = NULL, "
                        "attempts = attempts - 1, progress = 0, stage = 'queued' " FENCED
                        "RETURNING pg_notify('" JOBS_DB_QUEUE_CHANNEL "', ''), pg_notify('" JOBS_DB_JOB_CHANNEL "', id)",
                        3, v, NULL);
    return k < 0 ? -1 : k == 1;
}

int jobs_db_cancel(struct db *d, const char *id, double now, double expires, const char *error)
{
    NUM(t, now);
    NUM(e, expires);
    const char *v[] = {id, t, e, error};
    long k = db_command(d, "cancel queued job",
                     "UPDATE meshd_jobs SET status = 'canceled', finished = $2::float8, "
                     "expires = $3::float8, error = $4 WHERE id = $1 AND status = 'queued' "
                     "RETURNING pg_notify('" JOBS_DB_JOB_CHANNEL "', id)",
                     4, v, NULL);
    if (k != 0) return k < 0 ? -1 : 0;
    k = db_command(d, "cancel running job",
                "UPDATE meshd_jobs SET cancel = true WHERE id = $1 AND status = 'running'", 1, v, NULL);
    if (k != 0) return k < 0 ? -1 : 1;
    PGresult *r = db_exec(d, "find job", "SELECT 1 FROM meshd_jobs WHERE id = $1", 1, v, NULL, false);
    int found = !r ? -1 : PQntuples(r) ? 3 : 2;
    PQclear(r);
    return found;
}

int jobs_db_fetch(struct db *d, const char *id, struct jobs_db_row *row)
{
    const char *v[] = {id};
    PGresult *r = db_exec(d, "read job", "SELECT " ROW_COLUMNS " FROM meshd_jobs WHERE id = $1", 1, v, NULL, false);
    int got = !r ? -1 : PQntuples(r) == 1 ? fill_row(r, row) : 0;
    PQclear(r);
    return got;
}

int jobs_db_picture(struct db *d, const char *id, unsigned char **png, size_t *size)
{
    const char *v[] = {id};
    PGresult *r = db_exec(d, "read picture", "SELECT picture FROM meshd_jobs WHERE id = $1 AND picture IS NOT NULL",
                       1, v, NULL, true);
    int got = !r ? -1 : PQntuples(r) == 1;
    if (got == 1) {
        *size = (size_t)PQgetlength(r, 0, 0);
        if ((*png = malloc(*size ? *size : 1)))
            memcpy(*png, PQgetvalue(r, 0, 0), *size);
        else
            got = -1;
    }
    PQclear(r);
    return got;
}

long jobs_db_recover(struct db *d, double now, double expires, const char *error)
{
    NUM(t, now);
    NUM(e, expires);
    const char *v[] = {t, e, error};
    /* SKIP LOCKED: two replicas recovering at once take different rows */
    return db_command(d, "recover jobs",
                   "WITH lost AS (SELECT id FROM meshd_jobs WHERE status = 'running' "
                   "AND lease_until < now() FOR UPDATE SKIP LOCKED) "
                   "UPDATE meshd_jobs j SET owner = NULL, lease_until = NULL, progress = 0, "
                   "status = CASE WHEN attempts >= max_attempts THEN 'failed' ELSE 'queued' END, "
                   "stage = CASE WHEN attempts >= max_attempts THEN stage ELSE 'queued' END, "
                   "finished = CASE WHEN attempts >= max_attempts THEN $1::float8 END, "
                   "expires = CASE WHEN attempts >= max_attempts THEN $2::float8 END, "
                   "error = CASE WHEN attempts >= max_attempts THEN $3 END "
                   "FROM lost WHERE j.id = lost.id "
                   "RETURNING pg_notify('" JOBS_DB_QUEUE_CHANNEL "', ''), pg_notify('" JOBS_DB_JOB_CHANNEL "', j.id)",
                   3, v, NULL);
}

int jobs_db_expire(struct db *d, double now)
{
    NUM(t, now);
    const char *v[] = {t};
    return db_command(d, "expire jobs", "DELETE FROM meshd_jobs WHERE expires < $1::float8", 1, v, NULL) < 0 ? -1 : 0;
}

int jobs_db_counts(struct db *d, size_t *queued, size_t *running)
{
    PGresult *r = db_exec(d, "count jobs",
                       "SELECT count(*) FILTER (WHERE status = 'queued'), "
                       "count(*) FILTER (WHERE status = 'running') FROM meshd_jobs "
                       "WHERE status IN ('queued', 'running')",
                       0, NULL, NULL, false);
    if (!r) return -1;
    *queued = (size_t)atol(PQgetvalue(r, 0, 0));
    *running = (size_t)atol(PQgetvalue(r, 0, 1));
    PQclear(r);
    return 0;
}
