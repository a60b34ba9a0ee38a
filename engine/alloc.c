#include "alloc.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

static _Thread_local long fail_at = -1;
static _Thread_local long attempts;

static int should_fail(void)
{
    long n = attempts++;
    return fail_at >= 0 && n >= fail_at;
}

/* Large arrays (a field of a big mesh) are aligned to 2 MiB and marked for transparent
 * huge pages: on virtual machines a page fault costs about 10 us, and touching a 300 MB
 * field page by page costs more than computing it. free() releases them as usual. */
#define HUGE_ALLOC (4u << 20)
#define HUGE_PAGE (2u << 20)

static void *big_alloc(size_t size)
{
    void *p = NULL;
    if (posix_memalign(&p, HUGE_PAGE, size)) return NULL;
#ifdef MADV_HUGEPAGE
    madvise(p, size, MADV_HUGEPAGE);
#endif
    return p;
}

void *meshd_malloc(size_t size)
{
    if (should_fail()) return NULL;
    if (size >= HUGE_ALLOC) return big_alloc(size);
    return malloc(size ? size : 1);
}

void *meshd_calloc(size_t count, size_t size)
{
    if (should_fail()) return NULL;
    if (count == 0 || size == 0) count = size = 1;
    if (count <= SIZE_MAX / size && count * size >= HUGE_ALLOC) {
        void *p = big_alloc(count * size);
        if (p) memset(p, 0, count * size);
        return p;
    }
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

bool meshd_array_reserve(void *pp, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap) return true;
    size_t nc = *cap ? *cap : 16;
    while (nc < need) {
        if (nc > SIZE_MAX / 2) return false;
        nc *= 2;
    }
    if (nc > SIZE_MAX / elem) return false;
    /* the pointer moves through memcpy so that one helper serves every element type */
    void *arr;
    memcpy(&arr, pp, sizeof arr);
    void *q = meshd_realloc(arr, nc * elem);
    if (!q) return false;
    memcpy(pp, &q, sizeof q);
    *cap = nc;
    return true;
}
