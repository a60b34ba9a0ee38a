#include "alloc.h"

#include <stdint.h>
#include <stdlib.h>

static _Thread_local long fail_at = -1;
static _Thread_local long attempts;

static int should_fail(void)
{
    long n = attempts++;
    return fail_at >= 0 && n >= fail_at;
}

void *meshd_malloc(size_t size)
{
    if (should_fail()) return NULL;
    return malloc(size ? size : 1);
}

void *meshd_calloc(size_t count, size_t size)
{
    if (should_fail()) return NULL;
    if (count == 0 || size == 0) count = size = 1;
    return calloc(count, size);
}

void *meshd_realloc(void *p, size_t size)
{
    if (should_fail()) return NULL;
    return realloc(p, size ? size : 1);
}

void meshd_free(void *p)
{
    free(p);
}

void *meshd_malloc_array(size_t count, size_t size)
{
    if (size && count > SIZE_MAX / size) return NULL;
    return meshd_malloc(count * size);
}

void meshd_alloc_fail_at(long n)
{
    fail_at = n;
    attempts = 0;
}

long meshd_alloc_count(void)
{
    return attempts;
}
