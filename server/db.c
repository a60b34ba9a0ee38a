#include "db.h"

#include <errno.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "log.h"
#include "run.h"

#define BACKOFF_MIN_S 0.1
#define BACKOFF_MAX_S 5.0
#define MAX_POOL 300
#define START_WAIT_S 30.0
/* pg_advisory_xact_lock's key for the schema migration: any constant, the same in every
 * replica ("meshd" in ASCII) */
#define MIGRATION_LOCK 0x6d65736864

/* The schema, one step per version: a database at version v gets steps v.. applied.
 * Times the daemon writes are its wall clock in seconds (as the job records); leases use
 * the database's own clock (now()), so replicas' clocks need not agree for recovery. */
static const char *const migrations[] = {
    /* 1: meshes (meta: the store's record of the mesh; body: its lossless binary form, NULL
     * when it is in the shared directory), jobs (doc: the job record; the columns after it
     * are its state machine, which override the record's), Idempotency-Keys */
    "CREATE TABLE meshd_meshes ("
    "  id text PRIMARY KEY, meta text NOT NULL, body bytea, expires double precision NOT NULL);"
    /* EXTERNAL: out of line, not compressed (pglz takes longer than the transfer, and a
     * mesh's doubles hardly compress) */
    "ALTER TABLE meshd_meshes ALTER COLUMN body SET STORAGE EXTERNAL;"
    "CREATE INDEX meshd_meshes_expiry ON meshd_meshes (expires);"
    "CREATE TABLE meshd_jobs ("
    "  id text PRIMARY KEY, doc text NOT NULL, mesh text NOT NULL,"
    "  status text NOT NULL, progress double precision NOT NULL DEFAULT 0,"
    "  stage text NOT NULL DEFAULT 'queued', created double precision NOT NULL,"
    "  started double precision, finished double precision, expires double precision,"
    "  error text, picture bytea, attempts integer NOT NULL DEFAULT 0,"
    "  max_attempts integer NOT NULL, owner text, lease_until timestamptz,"
    "  cancel boolean NOT NULL DEFAULT false);"
    "CREATE INDEX meshd_jobs_queue ON meshd_jobs (created) WHERE status = 'queued';"
    "CREATE INDEX meshd_jobs_leases ON meshd_jobs (lease_until) WHERE status = 'running';"
    "CREATE INDEX meshd_jobs_expiry ON meshd_jobs (expires);"
    "CREATE TABLE meshd_idempotency ("
    "  key text PRIMARY KEY, fingerprint text NOT NULL, answered boolean NOT NULL DEFAULT false,"
    "  status integer, content_type text, location text, job text, body bytea,"
    "  expires double precision NOT NULL);",
};
#define SCHEMA_VERSION ((int)(sizeof migrations / sizeof migrations[0]))

struct slot {
    PGconn *c;
    bool busy;
    unsigned long epoch;          /* d->epoch when it connected */
};

struct db {
    char url[1024];
    pthread_mutex_t lock;
    pthread_cond_t freed;
    struct slot slots[MAX_POOL];
    size_t pool;
    double retry_at, backoff;     /* meshd_now() before which a broken connection is not retried */
    unsigned long epoch;          /* counts connection failures: a connection older than the
                                   * last failure is reset before use (a server restart ends
                                   * them all, and libpq finds out only on their next use) */
    atomic_bool up;
    atomic_ulong failures, reconnects;
    /* the listener */
    pthread_t listener;
    bool listening;
    atomic_bool stop;
    const char *const *channels;
    db_notify_fn *notify;
    void *user;
};

static void quiet(void *arg, const char *message)
{
    (void)arg, (void)message;
}

static PGconn *connect_to(const char *url)
{
    /* before the URL, so that the URL's own settings win: give up connecting after 3 s,
     * notice a lost host within ~10 s, and never wait on a lock for more than 10 s */
    const char *keys[] = {"connect_timeout", "application_name", "keepalives_idle",
                          "keepalives_interval", "keepalives_count", "options", "dbname", NULL};
    const char *vals[] = {"3", "meshd", "5", "2", "3", "-c statement_timeout=10000", url, NULL};
    PGconn *c = PQconnectdbParams(keys, vals, 1);
    if (c) PQsetNoticeProcessor(c, quiet, NULL); /* the server's NOTICEs are no news to a user */
    return c;
}

static void one_line(char *s)
{
    for (char *p = s; *p; p++)
        if (*p == '\n' || *p == '"') *p = ' ';
    size_t n = strlen(s);
    while (n && s[n - 1] == ' ') s[--n] = 0;
}

/* ---- the schema ---- */

static int exec_simple(PGconn *c, const char *sql, char *err, size_t errlen)
{
    PGresult *r = PQexec(c, sql);
    ExecStatusType st = PQresultStatus(r);
    int ok = st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK;
    if (!ok) snprintf(err, errlen, "%s", PQresultErrorMessage(r));
    PQclear(r);
    return ok ? 0 : -1;
}

static int migrate(PGconn *c, char *err, size_t errlen)
{
    char sql[160];
    if (exec_simple(c, "BEGIN", err, errlen)) return -1;
    snprintf(sql, sizeof sql, "SELECT pg_advisory_xact_lock(%lld)", (long long)MIGRATION_LOCK);
    if (exec_simple(c, sql, err, errlen) ||
        exec_simple(c, "CREATE TABLE IF NOT EXISTS meshd_schema (version integer NOT NULL)", err, errlen))
        goto fail;
    PGresult *r = PQexec(c, "SELECT version FROM meshd_schema");
    if (PQresultStatus(r) != PGRES_TUPLES_OK) {
        snprintf(err, errlen, "%s", PQresultErrorMessage(r));
        PQclear(r);
        goto fail;
    }
    int version = PQntuples(r) ? atoi(PQgetvalue(r, 0, 0)) : -1;
    PQclear(r);
    if (version < 0 && exec_simple(c, "INSERT INTO meshd_schema VALUES (0)", err, errlen)) goto fail;
    if (version < 0) version = 0;
    if (version > SCHEMA_VERSION) {
        snprintf(err, errlen, "the database's schema is version %d, newer than this meshd's (%d): "
                 "upgrade this replica", version, SCHEMA_VERSION);
        goto fail;
    }
    for (int v = version; v < SCHEMA_VERSION; v++) {
        snprintf(sql, sizeof sql, "UPDATE meshd_schema SET version = %d", v + 1);
        if (exec_simple(c, migrations[v], err, errlen) || exec_simple(c, sql, err, errlen)) goto fail;
        log_event("info", "database migrated", "version=%d", v + 1);
    }
    return exec_simple(c, "COMMIT", err, errlen);
fail:
    exec_simple(c, "ROLLBACK", (char[256]){0}, 256);
    return -1;
}

struct db *db_open(const char *url, size_t pool, char *err, size_t errlen)
{
    struct db *d = calloc(1, sizeof *d);
    if (!d || strlen(url) >= sizeof d->url) {
        snprintf(err, errlen, d ? "the database URL is longer than %zu characters" : "out of memory",
                 sizeof d->url - 1);
        free(d);
        return NULL;
    }
    snprintf(d->url, sizeof d->url, "%s", url);
    d->pool = pool < 1 ? 1 : pool > MAX_POOL ? MAX_POOL : pool;
    d->backoff = BACKOFF_MIN_S;
    pthread_mutex_init(&d->lock, NULL);
    pthread_cond_init(&d->freed, NULL);
    /* a replica may start before its database (a host booting, a compose project): wait
     * for it, with the backoff, up to START_WAIT_S */
    PGconn *c = connect_to(d->url);
    double give_up = meshd_now() + START_WAIT_S, backoff = BACKOFF_MIN_S;
    while (PQstatus(c) != CONNECTION_OK && meshd_now() + backoff < give_up) {
        char msg[300];
        snprintf(msg, sizeof msg, "%s", PQerrorMessage(c));
        one_line(msg);
        log_event("warn", "database not reachable yet", "retry_in_s=%g detail=\"%s\"", backoff, msg);
        PQfinish(c);
        usleep((useconds_t)(backoff * 1e6));
        backoff = backoff * 2 > BACKOFF_MAX_S ? BACKOFF_MAX_S : backoff * 2;
        c = connect_to(d->url);
    }
    if (PQstatus(c) != CONNECTION_OK) {
        snprintf(err, errlen, "cannot connect (for %.0f s): %s", START_WAIT_S, PQerrorMessage(c));
        one_line(err);
        PQfinish(c);
        db_close(d);
        return NULL;
    }
    if (migrate(c, err, errlen)) {
        one_line(err);
        PQfinish(c);
        db_close(d);
        return NULL;
    }
    d->slots[0].c = c;
    atomic_store(&d->up, true);
    return d;
}

void db_unlisten(struct db *d)
{
    if (!d->listening) return;
    atomic_store(&d->stop, true);
    pthread_join(d->listener, NULL);
    d->listening = false;
}

void db_close(struct db *d)
{
    if (!d) return;
    db_unlisten(d);
    for (size_t i = 0; i < MAX_POOL; i++) PQfinish(d->slots[i].c);
    pthread_cond_destroy(&d->freed);
    pthread_mutex_destroy(&d->lock);
    free(d);
}

/* ---- the pool ---- */

/* A connection failed to (re)connect: back off (lock held). */
static void failed(struct db *d, PGconn *c)
{
    char msg[300];
    snprintf(msg, sizeof msg, "%s", c ? PQerrorMessage(c) : "out of memory");
    one_line(msg);
    if (atomic_exchange(&d->up, false)) log_event("error", "database unreachable", "detail=\"%s\"", msg);
    atomic_fetch_add(&d->failures, 1);
    d->epoch++;
    d->retry_at = meshd_now() + d->backoff;
    d->backoff = d->backoff * 2 > BACKOFF_MAX_S ? BACKOFF_MAX_S : d->backoff * 2;
}

static void reached(struct db *d)
{
    if (!atomic_exchange(&d->up, true)) {
        log_event("info", "database reachable again", "failures=%lu", atomic_load(&d->failures));
        atomic_fetch_add(&d->reconnects, 1);
    }
}

/* A connection for this thread's next statement; NULL with errno EAGAIN when the database
 * is unreachable (waits for a free one when all are in use). Give it back with release. */
static PGconn *acquire(struct db *d)
{
    pthread_mutex_lock(&d->lock);
    struct slot *s = NULL;
    for (;;) {
        /* a free connection that works, else a free one to (re)connect */
        for (size_t i = 0; i < d->pool && !s; i++)
            if (!d->slots[i].busy && d->slots[i].c && PQstatus(d->slots[i].c) == CONNECTION_OK &&
                d->slots[i].epoch == d->epoch)
                s = &d->slots[i];
        for (size_t i = 0; i < d->pool && !s; i++)
            if (!d->slots[i].busy) s = &d->slots[i];
        if (s) break;
        pthread_cond_wait(&d->freed, &d->lock);
    }
    s->busy = true;
    bool broken = !s->c || PQstatus(s->c) != CONNECTION_OK || s->epoch != d->epoch;
    if (broken && meshd_now() < d->retry_at) {
        s->busy = false;
        pthread_cond_signal(&d->freed);
        pthread_mutex_unlock(&d->lock);
        errno = EAGAIN;
        return NULL;
    }
    pthread_mutex_unlock(&d->lock);
    if (broken) { /* connect outside the lock: it may take up to connect_timeout */
        if (s->c)
            PQreset(s->c);
        else
            s->c = connect_to(d->url);
        pthread_mutex_lock(&d->lock);
        if (PQstatus(s->c) != CONNECTION_OK) {
            failed(d, s->c);
            s->busy = false;
            pthread_cond_signal(&d->freed);
            pthread_mutex_unlock(&d->lock);
            errno = EAGAIN;
            return NULL;
        }
        d->backoff = BACKOFF_MIN_S;
        s->epoch = d->epoch;
        reached(d);
        pthread_mutex_unlock(&d->lock);
    }
    return s->c;
}

static void release(struct db *d, PGconn *c)
{
    if (!c) return;
    pthread_mutex_lock(&d->lock);
    for (size_t i = 0; i < d->pool; i++)
        if (d->slots[i].c == c) d->slots[i].busy = false;
    pthread_cond_signal(&d->freed);
    pthread_mutex_unlock(&d->lock);
}

/* db_exec on the connection c. */
static PGresult *exec_on(struct db *d, PGconn *c, const char *what, const char *sql, int n,
                         const char *const *values, const int *lens, bool binary_result)
{
    int formats[16] = {0};
    for (int i = 0; lens && i < n && i < 16; i++) formats[i] = lens[i] > 0;
    PGresult *r = PQexecParams(c, sql, n, NULL, values, lens, lens ? formats : NULL, binary_result);
    ExecStatusType st = PQresultStatus(r);
    if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) {
        reached(d);
        return r;
    }
    char msg[300];
    snprintf(msg, sizeof msg, "%s", r ? PQresultErrorMessage(r) : PQerrorMessage(c));
    one_line(msg);
    PQclear(r);
    if (PQstatus(c) != CONNECTION_OK) {
        pthread_mutex_lock(&d->lock);
        failed(d, c);
        pthread_mutex_unlock(&d->lock);
        errno = EAGAIN;
    } else {
        log_event("error", "database statement", "what=\"%s\" detail=\"%s\"", what, msg);
        errno = EIO;
    }
    return NULL;
}

PGresult *db_exec(struct db *d, const char *what, const char *sql, int n, const char *const *values,
                  const int *lens, bool binary_result)
{
    PGconn *c = acquire(d);
    PGresult *r = c ? exec_on(d, c, what, sql, n, values, lens, binary_result) : NULL;
    int err = errno;
    release(d, c);
    errno = err;
    return r;
}

long db_command(struct db *d, const char *what, const char *sql, int n, const char *const *values,
                const int *lens)
{
    PGresult *r = db_exec(d, what, sql, n, values, lens, false);
    long k = r ? atol(PQcmdTuples(r)) : -1;
    int err = errno;
    PQclear(r);
    errno = err;
    return k;
}

bool db_up(struct db *d)
{
    return atomic_load(&d->up);
}

void db_counts(struct db *d, unsigned long *failures, unsigned long *reconnects)
{
    *failures = atomic_load(&d->failures);
    *reconnects = atomic_load(&d->reconnects);
}

/* ---- the listener ---- */

static PGconn *listen_connect(struct db *d)
{
    PGconn *c = connect_to(d->url);
    for (size_t i = 0; PQstatus(c) == CONNECTION_OK && d->channels[i]; i++) {
        char *name = PQescapeIdentifier(c, d->channels[i], strlen(d->channels[i]));
        char sql[128];
        snprintf(sql, sizeof sql, "LISTEN %s", name ? name : "\"\"");
        PQfreemem(name);
        PGresult *r = PQexec(c, sql);
        if (PQresultStatus(r) != PGRES_COMMAND_OK) {
            PQfinish(c);
            c = NULL;
        }
        PQclear(r);
    }
    if (c && PQstatus(c) == CONNECTION_OK) return c;
    PQfinish(c);
    return NULL;
}

static void *listener(void *arg)
{
    struct db *d = arg;
    PGconn *c = NULL;
    double backoff = BACKOFF_MIN_S, retry_at = 0;
    while (!atomic_load(&d->stop)) {
        if (!c || PQstatus(c) != CONNECTION_OK) {
            PQfinish(c);
            c = NULL;
            if (meshd_now() < retry_at) {
                usleep(100000);
                continue;
            }
            if (!(c = listen_connect(d))) {
                retry_at = meshd_now() + backoff;
                backoff = backoff * 2 > BACKOFF_MAX_S ? BACKOFF_MAX_S : backoff * 2;
                continue;
            }
            backoff = BACKOFF_MIN_S;
            d->notify(d->user, NULL, NULL); /* anything sent while away was missed */
        }
        struct pollfd pfd = {.fd = PQsocket(c), .events = POLLIN};
        if (poll(&pfd, 1, 250) <= 0) continue;
        if (!PQconsumeInput(c)) continue; /* the connection broke: reconnect above */
        PGnotify *n;
        while ((n = PQnotifies(c))) {
            d->notify(d->user, n->relname, n->extra);
            PQfreemem(n);
        }
    }
    PQfinish(c);
    return NULL;
}

int db_listen(struct db *d, const char *const *channels, db_notify_fn *fn, void *user)
{
    d->channels = channels;
    d->notify = fn;
    d->user = user;
    if (pthread_create(&d->listener, NULL, listener, d)) return -1;
    d->listening = true;
    return 0;
}
