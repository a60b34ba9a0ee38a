/* db: the PostgreSQL database of the cluster mode (`serve --database URL`), through libpq.
 *
 * Every replica started with the same URL shares its tables (the schema is created or
 * migrated at start, under an advisory lock so that replicas starting together do not
 * race). A libpq connection serves one thread at a time, so the daemon's threads take one
 * from a pool for each statement: no transaction stays open while a
 * job runs. A broken connection is reset on its next use, with a backoff (0.1 s doubling
 * to 5 s) during which db_exec fails fast; db_up says whether the last attempt reached
 * the database (GET /v1/ready). A listener thread keeps its own connection for LISTEN and
 * hands each NOTIFY (and each reconnection, after which notifications may have been
 * missed) to a callback. db knows nothing of jobs or meshes: jobs_db.c holds the job
 * queue's SQL, store.c the meshes'. */
#ifndef MESHD_SERVER_DB_H
#define MESHD_SERVER_DB_H

#include <stdbool.h>
#include <stddef.h>

#include <libpq-fe.h>

struct db;

/* What the listener hands on: channel and payload of a NOTIFY, or channel NULL after the
 * listener's connection was (re)established (everything may have been missed). */
typedef void db_notify_fn(void *user, const char *channel, const char *payload);

/* Connect (pool of at most pool connections; the first connection is waited for up to
 * 30 s, with the backoff), create or migrate the schema. NULL with a message in err when
 * the database cannot be reached or migrated. */
struct db *db_open(const char *url, size_t pool, char *err, size_t errlen)
    __attribute__((warn_unused_result));
/* Stop the listener, close every connection. */
void db_close(struct db *d);

/* Start the listener on channels (NULL-terminated), calling fn(user, ...) on its thread;
 * db_unlisten stops it (when it returns, fn is not running and will not be called). */
int db_listen(struct db *d, const char *const *channels, db_notify_fn *fn, void *user)
    __attribute__((warn_unused_result));
void db_unlisten(struct db *d);

/* Run one statement on a connection of the pool (waiting for a free one when all are in
 * use), with text parameters (binary ones where lens[i] > 0: a bytea) and results in text
 * (binary_result false) or binary. The result when it succeeded (tuples or command), else
 * NULL after logging what failed (what names the statement), with errno EAGAIN when the
 * database is unreachable, EIO when the statement failed. */
PGresult *db_exec(struct db *d, const char *what, const char *sql, int n, const char *const *values,
                  const int *lens, bool binary_result)
    __attribute__((warn_unused_result));

/* db_exec for a statement whose rows are not read: how many it changed (UPDATE, DELETE,
 * INSERT, RETURNING or not) or found (SELECT), or -1 with errno as db_exec's. */
long db_command(struct db *d, const char *what, const char *sql, int n, const char *const *values,
                const int *lens);

/* Whether the last use of a connection reached the database. */
bool db_up(struct db *d);

/* Connection failures (resets that did not connect) and successful reconnections so far. */
void db_counts(struct db *d, unsigned long *failures, unsigned long *reconnects);

#endif
