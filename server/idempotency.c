/* idempotency: see idempotency.h. A hash table of keys under one lock. */
#include "idempotency.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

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

struct idem *idem_create(void)
{
    struct idem *t = calloc(1, sizeof *t);
    if (t) pthread_mutex_init(&t->lock, NULL);
    return t;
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

enum idem_state idem_begin(struct idem *t, const char *key, const uint64_t fp[2], struct idem_answer *answer)
{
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
