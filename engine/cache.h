/* cache: results of expensive precomputations (matrix factors) kept between calls on the
 * same input, within a memory budget, the least recently used evicted first.
 *
 * The daemon keeps one for its stored meshes (--factor-cache-mb) and puts it, with the
 * stored mesh's id, in each job's run (meshd_run.cache, .cache_key); an operation that can
 * reuse work (geodesic: its two factorizations) takes its entry under a key made of that id
 * and the parameters the work depends on. Thread-safe. An entry is taken out while it is
 * used, so two workers never share one: the second builds its own, and the last put wins. */
#ifndef MESHD_CACHE_H
#define MESHD_CACHE_H

#include <stddef.h>

typedef struct meshd_cache meshd_cache;

typedef struct meshd_cache_stats {
    size_t entries, bytes, budget;
    unsigned long long hits, misses, evictions;
} meshd_cache_stats;

/* An empty cache of budget bytes; NULL when out of memory. */
meshd_cache *meshd_cache_create(size_t budget);
/* Free every entry (with its free function) and the cache; NULL does nothing. */
void meshd_cache_free(meshd_cache *c);

/* The entry under key, taken out of the cache (the caller owns it, and puts it back when
 * done), or NULL (a miss). */
void *meshd_cache_take(meshd_cache *c, const char *key);
/* Keep obj (bytes large, freed with free_fn) under key as the most recently used entry,
 * replacing one already there; entries least recently used leave until the total fits the
 * budget. An object larger than the budget is freed at once. On allocation failure obj is
 * freed too: a cache may always forget. */
void meshd_cache_put(meshd_cache *c, const char *key, void *obj, size_t bytes,
                     void (*free_fn)(void *));
/* Free the entries whose key starts with prefix (a deleted mesh's). */
void meshd_cache_drop_prefix(meshd_cache *c, const char *prefix);

meshd_cache_stats meshd_cache_get_stats(meshd_cache *c);

#endif
