/* points: vertices split by texture coordinates (see points.h). */
#include "io/points.h"

#include <stdlib.h>
#include <string.h>

#include "alloc.h"

static int cmp_u64(const void *x, const void *y)
{
    uint64_t a = *(const uint64_t *)x, b = *(const uint64_t *)y;
    return a < b ? -1 : a > b;
}

void meshd_points_free(meshd_points *p)
{
    meshd_free(p->vertex);
    meshd_free(p->texcoord);
    meshd_free(p->corner);
    memset(p, 0, sizeof *p);
}

meshd_status meshd_points_make(const meshd_mesh *m, meshd_points *p, meshd_run *run)
{
    memset(p, 0, sizeof *p);
    const size_t nv = m->vertex_count, nc = 3 * m->face_count;
    const bool tc = m->texcoords && m->face_texcoords;
    p->count = nv;
    bool all_used = true;
    if (!tc) {
        char *used = meshd_calloc(nv ? nv : 1, 1);
        if (!used) return meshd_fail(run, MESHD_E_NOMEM, "out of memory for %zu vertices", nv);
        for (size_t c = 0; c < nc; c++) used[m->faces[c]] = 1;
        for (size_t v = 0; v < nv && all_used; v++) all_used = used[v];
        meshd_free(used);
    }
    if (!tc && all_used) return MESHD_OK; /* the points are the vertices */

    /* a key per corner, (vertex, texcoord); the distinct keys in order are the points */
    uint64_t *key = meshd_malloc_array(nc, sizeof *key), *sorted = meshd_malloc_array(nc, sizeof *sorted);
    meshd_status st = MESHD_OK;
    if (!key || !sorted) {
        st = meshd_fail(run, MESHD_E_NOMEM, "out of memory for %zu face corners", nc);
        goto done;
    }
    for (size_t c = 0; c < nc; c++) {
        int32_t t = tc ? m->face_texcoords[c] : 0;
        if (tc && (t < 0 || (size_t)t >= m->texcoord_count)) {
            st = meshd_fail(run, MESHD_E_INPUT, "corner %zu: texcoord %d out of range (%zu texcoords)", c, t,
                            m->texcoord_count);
            goto done;
        }
        key[c] = (uint64_t)(uint32_t)m->faces[c] << 32 | (uint32_t)t;
    }
    memcpy(sorted, key, nc * sizeof *key);
    qsort(sorted, nc, sizeof *sorted, cmp_u64);
    size_t np = 0;
    for (size_t c = 0; c < nc; c++)
        if (np == 0 || sorted[c] != sorted[np - 1]) sorted[np++] = sorted[c];
    p->vertex = meshd_malloc_array(np, sizeof *p->vertex);
    p->texcoord = tc ? meshd_malloc_array(np, sizeof *p->texcoord) : NULL;
    p->corner = meshd_malloc_array(nc, sizeof *p->corner);
    if (!p->vertex || (tc && !p->texcoord) || !p->corner) {
        meshd_points_free(p);
        st = meshd_fail(run, MESHD_E_NOMEM, "out of memory for %zu points", np);
        goto done;
    }
    for (size_t i = 0; i < np; i++) {
        p->vertex[i] = (uint32_t)(sorted[i] >> 32);
        if (tc) p->texcoord[i] = (uint32_t)sorted[i];
    }
    for (size_t c = 0; c < nc; c++) { /* binary search of the corner's key */
        size_t lo = 0, hi = np;
        while (hi - lo > 1) {
            size_t mid = (lo + hi) / 2;
            if (sorted[mid] <= key[c]) lo = mid;
            else hi = mid;
        }
        p->corner[c] = (uint32_t)lo;
    }
    p->count = np;
done:
    meshd_free(key);
    meshd_free(sorted);
    return st;
}
