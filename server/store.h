/* store: the meshes the daemon holds (uploads and job results), by random 128-bit id.
 *
 * Entries are reference-counted: a job holds its input while it is queued or running, so
 * a DELETE or an expiry never frees a mesh in use. Meshes expire result_ttl seconds after
 * their last use. With a data directory, every mesh is also written there (DIR/meshes/
 * ID.mesh, a lossless binary form of the mesh with its fields, and ID.json, its facts) and
 * loaded again on demand after a restart.
 *
 * The meshes held in memory stay within --max-stored-mb: without a data dir, a mesh that
 * would pass it is refused (MESHD_E_IO: 507 insufficient-storage); with one, the least
 * recently used meshes nobody holds leave memory and are read back when asked for. When
 * what it holds drops by half, the store gives the freed memory back (malloc_trim).
 *
 * In the cluster (--database) every mesh is also a row of the database's meshes table,
 * written before store_put returns: its body there, or with a --data-dir (a directory
 * every replica shares) in the files as above. Any replica serves any mesh; what one
 * holds in memory is a cache checked against the table on each use, so DELETE and expiry
 * hold across replicas. */
#ifndef MESHD_SERVER_STORE_H
#define MESHD_SERVER_STORE_H

#include <stdbool.h>
#include <stddef.h>

#include <cjson/cJSON.h>

#include "io/io.h"
#include "mesh.h"
#include "run.h"

struct config;
struct db;

struct stored {
    char id[33];
    meshd_mesh *mesh;          /* NULL while only on disk */
    cJSON *facts;              /* the mesh facts (owned) */
    meshd_format format;       /* the format it came in (results: their input's) */
    size_t bytes;              /* size of the upload / of the result as stored */
    size_t memory;             /* bytes the mesh takes in memory */
    double created, expires;   /* wall clock */
    double used;               /* when it was last put or taken (eviction order) */
    char source_job[33];       /* "" for an upload */
    int refs;
    bool deleted;
    struct stored *next;
};

/* db: the cluster's database, or NULL (single mode). */
struct store *store_create(const struct config *cfg, struct db *db)
    __attribute__((warn_unused_result));
void store_free(struct store *s);

/* Add a mesh (ownership taken, also on failure): computes its facts, gives it an id.
 * Returns a referenced entry (release it), or NULL with the reason in run (and in the
 * cluster errno EAGAIN when the database could not store it). */
struct stored *store_put(struct store *s, meshd_mesh *mesh, meshd_format format, size_t bytes,
                         const char *source_job, meshd_run *run)
    __attribute__((warn_unused_result));

/* The entry of id with its mesh loaded and referenced; NULL when unknown, expired,
 * deleted, or (data dir) unreadable, and in the cluster with errno EAGAIN when the
 * database could not be asked. use: a job takes it, which pushes its expiry back
 * (reading it over HTTP does not). */
struct stored *store_get(struct store *s, const char *id, bool use)
    __attribute__((warn_unused_result));
void store_release(struct store *s, struct stored *e);

/* Delete id: 0, -1 when unknown, -2 when the database is unreachable. */
int store_delete(struct store *s, const char *id)
    __attribute__((warn_unused_result));

/* The facts of e plus id, format, bytes, fields, created_at, expires_at, source_job. */
cJSON *store_describe(const struct stored *e)
    __attribute__((warn_unused_result));

/* Forget what has expired. */
void store_expire(struct store *s, double now);

/* The cache of work kept per stored mesh between jobs (matrix factors), within
 * --factor-cache-mb: a job's run gets it with the mesh's id as cache_key; a mesh's entries
 * go when it is deleted or expires. */
struct meshd_cache *store_factor_cache(struct store *s);

/* Meshes held and the bytes they take in memory. */
void store_counts(struct store *s, size_t *meshes, size_t *bytes);

/* --max-stored-mb in bytes; and whether a new job should be refused because its result
 * could not be held (no data dir, the store at its budget). */
size_t store_budget(const struct store *s);
bool store_full(struct store *s);

/* Whether the store's database is unreachable (a mesh not found may exist). */
bool store_unreachable(struct store *s);

/* 32 random hex characters. */
void store_new_id(char id[33]);

/* Whether the n characters at s are an id: 32 lowercase hex characters (so also a safe
 * file name). */
bool store_is_id(const char *s, size_t n);

#endif
