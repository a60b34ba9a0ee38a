#include "algo/quality.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "vec3.h"


static void tri_angles(const double *a, const double *b, const double *c, double *ang, double *area)
{
    const double *P[3] = {a, b, c};
    double l2[3];
    for (int k = 0; k < 3; k++) {
        double d[3];
        meshd_sub3(d, P[(k + 2) % 3], P[(k + 1) % 3]);
        l2[k] = meshd_dot3(d, d); /* opposite corner k */
    }
    for (int k = 0; k < 3; k++) {
        double u[3], v[3], w[3];
        meshd_sub3(u, P[(k + 1) % 3], P[k]);
        meshd_sub3(v, P[(k + 2) % 3], P[k]);
        meshd_cross3(w, u, v);
        ang[k] = atan2(sqrt(meshd_dot3(w, w)), meshd_dot3(u, v)) * (180 / M_PI);
    }
    *area = meshd_triangle_area(a, b, c);
    (void)l2;
}

void meshd_quality_triangles(const meshd_mesh *m, meshd_tri_quality *q)
{
    q->min_angle_deg = 180;
    size_t below_t = 0, below_a = 0;
    q->degenerate = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        const int32_t *t = m->faces + 3 * f;
        const double *a = m->positions + 3 * t[0], *b = m->positions + 3 * t[1], *c = m->positions + 3 * t[2];
        double ang[3], area;
        tri_angles(a, b, c, ang, &area);
        double lmax = 0;
        for (int k = 0; k < 3; k++) {
            double d[3];
            meshd_sub3(d, m->positions + 3 * t[(k + 1) % 3], m->positions + 3 * t[k]);
            lmax = fmax(lmax, meshd_dot3(d, d));
        }
        if (!(2 * area > 1e-14 * lmax)) q->degenerate++;
        double mn = fmin(ang[0], fmin(ang[1], ang[2]));
        q->min_angle_deg = fmin(q->min_angle_deg, mn);
        below_t += mn < 30;
        for (int k = 0; k < 3; k++) below_a += ang[k] < 30;
    }
    q->tris_below_30 = m->face_count ? (double)below_t / (double)m->face_count : 0;
    q->angles_below_30 = m->face_count ? (double)below_a / (3.0 * (double)m->face_count) : 0;
    if (m->face_count == 0) q->min_angle_deg = 0;
}

/* closest point on triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5) */
static double dist2_tri(const double *p, const double *a, const double *b, const double *c)
{
    double ab[3], ac[3], ap[3], bp[3], cp[3], q[3];
    meshd_sub3(ab, b, a), meshd_sub3(ac, c, a), meshd_sub3(ap, p, a);
    double d1 = meshd_dot3(ab, ap), d2 = meshd_dot3(ac, ap);
#define RET(X) do { meshd_sub3(q, p, X); return meshd_dot3(q, q); } while (0)
    if (d1 <= 0 && d2 <= 0) RET(a);
    meshd_sub3(bp, p, b);
    double d3 = meshd_dot3(ab, bp), d4 = meshd_dot3(ac, bp);
    if (d3 >= 0 && d4 <= d3) RET(b);
    double vc = d1 * d4 - d3 * d2;
    double x[3];
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        double v = d1 / (d1 - d3);
        for (int k = 0; k < 3; k++) x[k] = a[k] + v * ab[k];
        RET(x);
    }
    meshd_sub3(cp, p, c);
    double d5 = meshd_dot3(ab, cp), d6 = meshd_dot3(ac, cp);
    if (d6 >= 0 && d5 <= d6) RET(c);
    double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        double w = d2 / (d2 - d6);
        for (int k = 0; k < 3; k++) x[k] = a[k] + w * ac[k];
        RET(x);
    }
    double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        for (int k = 0; k < 3; k++) x[k] = b[k] + w * (c[k] - b[k]);
        RET(x);
    }
    double den = va + vb + vc;
    if (!(fabs(den) > 0)) RET(a);
    double v = vb / den, w = vc / den;
    for (int k = 0; k < 3; k++) x[k] = a[k] + ab[k] * v + ac[k] * w;
    RET(x);
#undef RET
}

meshd_status meshd_quality_distance(const meshd_mesh *a, const meshd_mesh *b, double *max_d,
                                   double *mean_d, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    double lo[3], hi[3];
    meshd_mesh_bbox(b, lo, hi);
    double ext = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
    if (!(ext > 0)) ext = 1;
    /* cells of about two mean edge lengths (a surface fills a thin layer of the box), at
     * most 128 a side */
    double cell = fmax(2 * meshd_mesh_mean_edge_length(b), ext / 128);
    if (!(cell > 0)) cell = ext;
    long g[3];
    for (int k = 0; k < 3; k++) g[k] = (long)fmin(128, fmax(1, ceil((hi[k] - lo[k]) / cell)));
    size_t cells = (size_t)(g[0] * g[1] * g[2]);
    uint32_t *start = meshd_calloc(cells + 1, sizeof *start);
    int32_t *items = NULL;
    uint32_t *stamp = meshd_calloc(b->face_count, sizeof *stamp);
    if (!start || !stamp) {
        st = meshd_fail(run, MESHD_E_NOMEM, "remesh: distance grid");
        goto done;
    }
#define CELL(p, k) (long)fmin(g[k] - 1, fmax(0, floor(((p)[k] - lo[k]) / cell)))
    for (int pass = 0; pass < 2; pass++) {
        for (size_t f = 0; f < b->face_count; f++) {
            const int32_t *t = b->faces + 3 * f;
            long c0[3], c1[3];
            for (int k = 0; k < 3; k++) {
                double mn = fmin(b->positions[3 * t[0] + k], fmin(b->positions[3 * t[1] + k], b->positions[3 * t[2] + k]));
                double mx = fmax(b->positions[3 * t[0] + k], fmax(b->positions[3 * t[1] + k], b->positions[3 * t[2] + k]));
                double pmn[3] = {mn, mn, mn}, pmx[3] = {mx, mx, mx};
                c0[k] = CELL(pmn, k), c1[k] = CELL(pmx, k);
            }
            for (long z = c0[2]; z <= c1[2]; z++)
                for (long y = c0[1]; y <= c1[1]; y++)
                    for (long x = c0[0]; x <= c1[0]; x++) {
                        size_t c = (size_t)((z * g[1] + y) * g[0] + x);
                        if (pass == 0) start[c + 1]++;
                        else items[start[c]++] = (int32_t)f;
                    }
        }
        if (pass == 0) {
            for (size_t c = 0; c < cells; c++) start[c + 1] += start[c];
            items = meshd_malloc_array(start[cells] ? start[cells] : 1, sizeof *items);
            if (!items) {
                st = meshd_fail(run, MESHD_E_NOMEM, "remesh: distance grid");
                goto done;
            }
        } else {
            for (size_t c = cells; c > 0; c--) start[c] = start[c - 1];
            start[0] = 0;
        }
    }
    double mx = 0, sum = 0;
    size_t ns = a->vertex_count + a->face_count;
    uint32_t query = 0;
    for (size_t s = 0; s < ns; s++) {
        if ((st = meshd_run_poll(run, s, ns)) != MESHD_OK) goto done;
        double p[3];
        if (s < a->vertex_count) {
            memcpy(p, a->positions + 3 * s, sizeof p);
        } else {
            const int32_t *t = a->faces + 3 * (s - a->vertex_count);
            for (int k = 0; k < 3; k++)
                p[k] = (a->positions[3 * t[0] + k] + a->positions[3 * t[1] + k] + a->positions[3 * t[2] + k]) / 3;
        }
        if (++query == 0) {
            memset(stamp, 0, b->face_count * sizeof *stamp);
            query = 1;
        }
        long c[3] = {CELL(p, 0), CELL(p, 1), CELL(p, 2)};
        double best = INFINITY;
        for (long rr = 0;; rr++) {
            for (long z = c[2] - rr; z <= c[2] + rr; z++)
                for (long y = c[1] - rr; y <= c[1] + rr; y++)
                    for (long x = c[0] - rr; x <= c[0] + rr; x++) {
                        if (labs(z - c[2]) != rr && labs(y - c[1]) != rr && labs(x - c[0]) != rr) continue;
                        if (x < 0 || y < 0 || z < 0 || x >= g[0] || y >= g[1] || z >= g[2]) continue;
                        size_t cc = (size_t)((z * g[1] + y) * g[0] + x);
                        for (uint32_t i = start[cc]; i < start[cc + 1]; i++) {
                            int32_t f = items[i];
                            if (stamp[f] == query) continue;
                            stamp[f] = query;
                            const int32_t *t = b->faces + 3 * f;
                            double d2 = dist2_tri(p, b->positions + 3 * t[0], b->positions + 3 * t[1],
                                                  b->positions + 3 * t[2]);
                            if (d2 < best) best = d2;
                        }
                    }
            /* every triangle not yet seen lies outside the searched block of cells */
            double reach = INFINITY;
            for (int k = 0; k < 3; k++) {
                double blo = lo[k] + (double)(c[k] - rr) * cell, bhi = lo[k] + (double)(c[k] + rr + 1) * cell;
                if (c[k] - rr > 0) reach = fmin(reach, p[k] - blo);
                if (c[k] + rr + 1 < g[k]) reach = fmin(reach, bhi - p[k]);
            }
            if (reach < 0) reach = 0;
            if (best <= reach * reach) break;
            if (rr > g[0] + g[1] + g[2]) break;
        }
        double d = sqrt(best);
        mx = fmax(mx, d);
        sum += d;
    }
#undef CELL
    *max_d = mx;
    *mean_d = ns ? sum / (double)ns : 0;
done:
    meshd_free(start), meshd_free(items), meshd_free(stamp);
    return st;
}
