/* Helpers shared by the benchmarks: medians, reading a mesh or exiting, a stat by key, the
 * sampled Hausdorff distance, and 1-to-4 subdivision to make meshes of a million vertices
 * and more. */
#ifndef MESHD_BENCH_UTIL_H
#define MESHD_BENCH_UTIL_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "algo/quality.h"
#include "mesh.h"
#include "io/obj.h"
#include "stats.h"

static inline int bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The median of v[0..n) (v is sorted in place). */
static inline double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, bench_cmp_double);
    return v[n / 2];
}

/* Whether path exists; when not, the row "LABEL (missing, skipped)", LABEL padded to width. */
static inline bool bench_present(const char *path, const char *label, int width)
{
    struct stat sb;
    if (stat(path, &sb) == 0) return true;
    printf("%-*s (missing, skipped)\n", width, label);
    return false;
}

static inline meshd_mesh *read_or_die(const char *path)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    if (meshd_obj_read_file(path, NULL, &m, &run)) {
        fprintf(stderr, "bench: %s: %s (line %ld)\n", path, run.message, run.line);
        exit(1);
    }
    return m;
}

/* The symmetric sampled Hausdorff distance of a and b, relative to b's bbox diagonal. */
static inline double bench_hausdorff(const meshd_mesh *a, const meshd_mesh *b)
{
    double d1, d2, mean;
    if (meshd_quality_distance(a, b, &d1, &mean, NULL) || meshd_quality_distance(b, a, &d2, &mean, NULL)) {
        fprintf(stderr, "bench: out of memory measuring a distance\n");
        exit(1);
    }
    return (d1 > d2 ? d1 : d2) / meshd_mesh_bbox_diagonal(b);
}

/* A numeric stat, -1 when absent. */
static inline double stat_num(const meshd_stats *s, const char *key)
{
    const meshd_stat *e = meshd_stats_get(s, key);
    return e ? e->number : -1;
}

/* Split every triangle into four at its edge midpoints (shared midpoints, no smoothing). */
static inline meshd_mesh *subdivide(const meshd_mesh *m)
{
    size_t nv = m->vertex_count, nf = m->face_count;
    /* edge midpoints found through a hash of (min, max) vertex pairs */
    size_t cap = 1;
    while (cap < 4 * nf) cap <<= 1;
    int64_t *keys = malloc(cap * sizeof *keys);
    int32_t *vals = malloc(cap * sizeof *vals);
    memset(keys, 0xff, cap * sizeof *keys);
    meshd_mesh *s = meshd_mesh_create(nv + 3 * nf / 2 + nf, 4 * nf, NULL);
    memcpy(s->positions, m->positions, 3 * nv * sizeof(double));
    size_t next = nv;
    for (size_t f = 0; f < nf; f++) {
        int32_t c[3], *t = m->faces + 3 * f;
        for (int k = 0; k < 3; k++) {
            int32_t a = t[k], b = t[(k + 1) % 3], lo = a < b ? a : b, hi = a < b ? b : a;
            int64_t key = ((int64_t)lo << 32) | hi;
            size_t h = (size_t)((uint64_t)key * 0x9E3779B97F4A7C15ull >> 17) & (cap - 1);
            while (keys[h] != -1 && keys[h] != key) h = (h + 1) & (cap - 1);
            if (keys[h] == -1) {
                keys[h] = key;
                vals[h] = (int32_t)next;
                for (int d = 0; d < 3; d++)
                    s->positions[3 * next + d] = 0.5 * (m->positions[3 * a + d] + m->positions[3 * b + d]);
                next++;
            }
            c[k] = vals[h];
        }
        int32_t q[12] = {t[0], c[0], c[2], c[0], t[1], c[1], c[2], c[1], t[2], c[0], c[1], c[2]};
        memcpy(s->faces + 12 * f, q, sizeof q);
    }
    s->vertex_count = next;
    free(keys);
    free(vals);
    return s;
}

#endif
