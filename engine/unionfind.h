/* unionfind: disjoint sets over 0..n-1 in an int32 array (p[x] = x to start), with path
 * halving; the root of a class is its smallest member, so that a class is named by its
 * lowest element and every order built on the roots is fixed by the input. */
#ifndef MESHD_UNIONFIND_H
#define MESHD_UNIONFIND_H

#include <stdint.h>

static inline int32_t meshd_uf_find(int32_t *p, int32_t x)
{
    while (p[x] != x) {
        p[x] = p[p[x]];
        x = p[x];
    }
    return x;
}

static inline void meshd_uf_union(int32_t *p, int32_t a, int32_t b)
{
    a = meshd_uf_find(p, a);
    b = meshd_uf_find(p, b);
    if (a < b) p[b] = a;
    else if (b < a) p[a] = b;
}

#endif
