/* alloc: the one allocation wrapper of the engine.
 *
 * Every allocation in the engine (and CHOLMOD's, routed here by sparse.c) goes through
 * these functions, so that a test can make the N-th allocation fail and check that the
 * failure is reported cleanly and nothing leaks (the curl discipline).
 * The fault injection state is thread-local: one worker's test hook never touches
 * another thread's allocations. */
#ifndef MESHD_ALLOC_H
#define MESHD_ALLOC_H

#include <stdbool.h>
#include <stddef.h>

/* malloc/calloc/realloc/free with the usual contracts; meshd_free(NULL) does nothing. */
void *meshd_malloc(size_t size);
void *meshd_calloc(size_t count, size_t size);
void *meshd_realloc(void *p, size_t size);
void meshd_free(void *p);

/* An array of count elements of size bytes; NULL on overflow of count * size. */
void *meshd_malloc_array(size_t count, size_t size);

/* Make the array *pp (of any element type; pp is the address of the pointer) hold at
 * least need elements of elem bytes, growing its capacity *cap by doubling (from 16).
 * Returns false, with *pp and *cap unchanged, on allocation failure or overflow. */
bool meshd_array_reserve(void *pp, size_t *cap, size_t need, size_t elem);

/* Test hook: the allocation numbered n (0-based, counted from this call, on this thread)
 * and every later one fail; n < 0 turns injection off. */
void meshd_alloc_fail_at(long n);

/* Allocations attempted on this thread since the last meshd_alloc_fail_at call. */
long meshd_alloc_count(void);

#endif
