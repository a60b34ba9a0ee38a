/* idempotency: see idempotency.h. A hash table of keys under one lock. */
#include "idempotency.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "db.h"

#define BUCKETS 4096

struct entry {
    char key[IDEM_KEY_MAX + 1];
    uint64_t fp[2];
    bool pending;
    double expires;             /* answered: when it is forgotten */
    struct idem_answer answer;
    struct entry *next;
};

struct idem {
    struct db *db;              /* the cluster: the keys are rows of meshd_idempotency */
    double pending_s;           /* and a pending one's lifetime */
    pthread_mutex_t lock;
    struct entry *bucket[BUCKETS];
    size_t count;
};

static uint64_t hash_key(const char *s)
{
    uint64_t h = 1469598103934665603ull;
    for (; *s; s++) h = (h ^ (unsigned char)*s) * 1099511628211ull;
    return h;
}

/* One byte into both halves of a fingerprint: FNV-1a, and an independent multiply-rotate
 * hash (a collision between two requests of one client's key is not a concern at 128
 * bits). */
static void mix(uint64_t fp[2], unsigned char c)
{
    fp[0] = (fp[0] ^ c) * 1099511628211ull;
    fp[1] = (fp[1] ^ c) * 0xff51afd7ed558ccdull;
    fp[1] = (fp[1] << 29) | (fp[1] >> 35);
}

void idem_fingerprint(const void *const *parts, const size_t *lens, size_t n, uint64_t fp[2])
{
    fp[0] = 1469598103934665603ull, fp[1] = 0x9e3779b97f4a7c15ull;
    for (size_t i = 0; i < n; i++) {
        const unsigned char *p = parts[i];
        for (size_t k = 0; k < lens[i]; k++) mix(fp, p[k]);
        /* the length ends each part: ("ab", "c") is not ("a", "bc") */
        for (int k = 0; k < 8; k++) mix(fp, (unsigned char)(lens[i] >> (8 * k)));
    }
}

struct idem *idem_create(struct db *db, double pending_s)
{
    struct idem *t = calloc(1, sizeof *t);
    if (t) pthread_mutex_init(&t->lock, NULL);
    if (t) t->db = db, t->pending_s = pending_s;
    return t;
}

/* ---- the cluster's keys: rows of meshd_idempotency ---- */

static enum idem_state begin_db(struct idem *t, const char *key, const uint64_t fp[2], double now,
                                struct idem_answer *answer)
{
    char fps[40], t_now[40], t_pending[40];
    snprintf(fps, sizeof fps, "%016llx%016llx", (unsigned long long)fp[0], (unsigned long long)fp[1]);
    snprintf(t_now, sizeof t_now, "%.6f", now);
    snprintf(t_pending, sizeof t_pending, "%.6f", now + t->pending_s);
    const char *v[] = {key, fps, t_pending, t_now};
    /* the key is this request's when its row is new; else the row says whose it is (a row
     * past its expiry is taken over) */
    long fresh = db_command(t->db, "claim idempotency key",
                            "INSERT INTO meshd_idempotency AS k (key, fingerprint, expires) VALUES ($1, $2, $3::float8) "
                            "ON CONFLICT (key) DO UPDATE SET fingerprint = $2, answered = false, expires = $3::float8, "
                            "status = NULL, content_type = NULL, location = NULL, job = NULL, body = NULL "
                            "WHERE k.expires < $4::float8",
                            4, v, NULL);
    if (fresh < 0) return IDEM_UNREACHABLE;
    if (fresh) return IDEM_NEW;
    PGresult *r = db_exec(t->db, "read idempotency key",
                          "SELECT fingerprint, answered, status, content_type, location, job, body "
                          "FROM meshd_idempotency WHERE key = $1", 1, v, NULL, false);
    if (!r) return IDEM_UNREACHABLE;
    enum idem_state st = IDEM_PENDING; /* gone meanwhile (abandoned): as good as pending */
    if (PQntuples(r) == 1 && strcmp(PQgetvalue(r, 0, 0), fps) != 0) {
        st = IDEM_REUSED;
    } else if (PQntuples(r) == 1 && PQgetvalue(r, 0, 1)[0] == 't') {
        memset(answer, 0, sizeof *answer);
        answer->status = (unsigned)atoi(PQgetvalue(r, 0, 2));
        snprintf(answer->content_type, sizeof answer->content_type, "%s", PQgetvalue(r, 0, 3));
        snprintf(answer->location, sizeof answer->location, "%s", PQgetvalue(r, 0, 4));
        snprintf(answer->job, sizeof answer->job, "%s", PQgetvalue(r, 0, 5));
        size_t len = 0;
        unsigned char *body = PQgetisnull(r, 0, 6) ? NULL : PQunescapeBytea((const unsigned char *)PQgetvalue(r, 0, 6), &len);
        if (body && len && (answer->body = malloc(len))) memcpy(answer->body, body, len), answer->len = len;
        st = body && len && !answer->body ? IDEM_NOMEM : IDEM_REPLAY;
        PQfreemem(body);
    }
    PQclear(r);
    return st;
}

static void finish_db(struct idem *t, const char *key, const struct idem_answer *a, double expires)
{
    char status[16], t_exp[40];
    snprintf(status, sizeof status, "%u", a->status);
    snprintf(t_exp, sizeof t_exp, "%.6f", expires);
    const char *v[] = {key, status, a->content_type, a->location, a->job, a->len ? a->body : NULL, t_exp};
    const int lens[] = {0, 0, 0, 0, 0, (int)a->len, 0};
    if (db_command(t->db, "answer idempotency key",
                   "UPDATE meshd_idempotency SET answered = true, status = $2::int, content_type = $3, "
                   "location = $4, job = $5, body = $6, expires = $7::float8 WHERE key = $1 AND NOT answered",
                   7, v, lens) < 0)
        idem_abandon(t, key); /* not held: a retry runs again, as without the key */
}

static void entry_free(struct entry *e)
{
    free(e->answer.body);
    free(e);
}

void idem_free(struct idem *t)
{
    if (!t) return;
    for (size_t b = 0; b < BUCKETS; b++)
        for (struct entry *e = t->bucket[b], *next; e; e = next) {
            next = e->next;
            entry_free(e);
        }
    pthread_mutex_destroy(&t->lock);
    free(t);
}

static struct entry **find(struct idem *t, const char *key)
{
    struct entry **p = &t->bucket[hash_key(key) % BUCKETS];
    while (*p && strcmp((*p)->key, key) != 0) p = &(*p)->next;
    return p;
}

enum idem_state idem_begin(struct idem *t, const char *key, const uint64_t fp[2], double now,
                           struct idem_answer *answer)
{
    if (t->db) return begin_db(t, key, fp, now, answer);
    enum idem_state st;
    pthread_mutex_lock(&t->lock);
    struct entry **p = find(t, key), *e = *p;
    if (e) {
        if (e->fp[0] != fp[0] || e->fp[1] != fp[1]) {
            st = IDEM_REUSED;
        } else if (e->pending) {
            st = IDEM_PENDING;
        } else {
            *answer = e->answer;
            answer->body = NULL;
            if (e->answer.len && !(answer->body = malloc(e->answer.len))) {
                st = IDEM_NOMEM;
            } else {
                if (e->answer.len) memcpy(answer->body, e->answer.body, e->answer.len);
                st = IDEM_REPLAY;
            }
        }
    } else if (t->count >= IDEM_MAX_KEYS) {
        st = IDEM_FULL;
    } else if (!(e = calloc(1, sizeof *e))) {
        st = IDEM_NOMEM;
    } else {
        strncpy(e->key, key, IDEM_KEY_MAX);
        e->fp[0] = fp[0], e->fp[1] = fp[1];
        e->pending = true;
        *p = e;
        t->count++;
        st = IDEM_NEW;
    }
    pthread_mutex_unlock(&t->lock);
    return st;
}

void idem_finish(struct idem *t, const char *key, const struct idem_answer *a, double expires)
{
    if (t->db) {
        finish_db(t, key, a, expires);
        return;
    }
    char *body = a->len ? malloc(a->len) : NULL;
    if (a->len && !body) { /* not held: a retry runs again, as without the key */
        idem_abandon(t, key);
        return;
    }
    if (body) memcpy(body, a->body, a->len);
    pthread_mutex_lock(&t->lock);
    struct entry *e = *find(t, key);
    if (e && e->pending) {
        e->answer = *a;
        e->answer.body = body;
        body = NULL;
        e->pending = false;
        e->expires = expires;
    }
    pthread_mutex_unlock(&t->lock);
    free(body);
}

void idem_abandon(struct idem *t, const char *key)
{
    if (t->db) {
        const char *v[] = {key};
        /* unreachable: the key frees itself when its pending lifetime ends */
        db_command(t->db, "free idempotency key", "DELETE FROM meshd_idempotency WHERE key = $1 AND NOT answered",
                   1, v, NULL);
        return;
    }
    pthread_mutex_lock(&t->lock);
    struct entry **p = find(t, key), *e = *p;
    if (e && e->pending) {
        *p = e->next;
        t->count--;
    } else {
        e = NULL;
    }
    pthread_mutex_unlock(&t->lock);
    if (e) entry_free(e);
}

void idem_expire(struct idem *t, double now)
{
    if (t->db) {
        char t_now[40];
        snprintf(t_now, sizeof t_now, "%.6f", now);
        const char *v[] = {t_now};
        /* unreachable: expired at the next tick */
        db_command(t->db, "expire idempotency keys", "DELETE FROM meshd_idempotency WHERE expires < $1::float8",
                   1, v, NULL);
        return;
    }
    struct entry *dead = NULL;
    pthread_mutex_lock(&t->lock);
    for (size_t b = 0; b < BUCKETS; b++)
        for (struct entry **p = &t->bucket[b]; *p;) {
            struct entry *e = *p;
            if (!e->pending && e->expires < now) {
                *p = e->next;
                t->count--;
                e->next = dead;
                dead = e;
            } else {
                p = &e->next;
            }
        }
    pthread_mutex_unlock(&t->lock);
    while (dead) {
        struct entry *next = dead->next;
        entry_free(dead);
        dead = next;
    }
}
