/* idempotency: the keys of the Idempotency-Key request header (POST /v1/meshes, /v1/jobs,
 * /v1/process), so that a client that retries a request whose answer it lost gets that
 * answer again instead of a second mesh or job.
 *
 * A key is bound to the first request that used it, by a fingerprint of the request
 * (method, path, query, Content-Type, body): while that request is being answered the key
 * is pending; once it is answered with a success the key holds the answer (the status,
 * the body or the job of /v1/process, the Location); an answer that is no success frees
 * the key, so a corrected request may use it again. Keys are held --result-ttl seconds
 * after their answer (as long as the results they name), in memory: a restart forgets
 * them. In the cluster (--database) they are rows of the database instead, so that a retry
 * answered by another replica finds the key; a key pending on a replica that died is free
 * again --job-timeout + IDEM_PENDING_S after its request began. idempotency knows nothing of HTTP. */
#ifndef MESHD_SERVER_IDEMPOTENCY_H
#define MESHD_SERVER_IDEMPOTENCY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define IDEM_KEY_MAX 255        /* characters of a key */
#define IDEM_MAX_KEYS 100000    /* keys held at once (in memory) */
#define IDEM_PENDING_S 600.0    /* the cluster: a pending key's lifetime beyond a job's */

struct idem;
struct db;

/* A success as the key holds it. */
struct idem_answer {
    unsigned status;
    char content_type[64];
    char location[80];
    char job[33];               /* /v1/process: the job whose result the answer is */
    char *body;                 /* malloc'ed (idem_begin's copy: the caller frees it) */
    size_t len;
};

enum idem_state {
    IDEM_NEW,                   /* the key is now pending for this request */
    IDEM_REPLAY,                /* the same request was answered: *answer is that answer */
    IDEM_REUSED,                /* the key belongs to another request */
    IDEM_PENDING,               /* the same request is still being answered */
    IDEM_FULL,                  /* IDEM_MAX_KEYS are held */
    IDEM_NOMEM,
    IDEM_UNREACHABLE            /* the cluster's database is unreachable */
};

/* db: the cluster's database (the keys are its rows; a pending one is free again after
 * pending_s), or NULL (in memory). */
struct idem *idem_create(struct db *db, double pending_s) __attribute__((warn_unused_result));
void idem_free(struct idem *t);

/* The fingerprint of a request: parts[0..n) hashed with their lengths. */
void idem_fingerprint(const void *const *parts, const size_t *lens, size_t n, uint64_t fp[2]);

/* Look key up for a request of fingerprint fp (at now, wall clock); on IDEM_REPLAY *answer
 * is a copy. */
enum idem_state idem_begin(struct idem *t, const char *key, const uint64_t fp[2], double now,
                           struct idem_answer *answer)
    __attribute__((warn_unused_result));

/* The pending key's request was answered with success a (copied); held until expires. */
void idem_finish(struct idem *t, const char *key, const struct idem_answer *a, double expires);

/* The pending key's request ended without a success: the key is free again. */
void idem_abandon(struct idem *t, const char *key);

/* Forget answered keys past their expiry. */
void idem_expire(struct idem *t, double now);

#endif
