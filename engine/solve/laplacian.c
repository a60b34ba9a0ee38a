#include "solve/laplacian.h"

#include <string.h>

#include "alloc.h"
#include "halfedge.h"
#include "vec3.h"

void meshd_vertex_geometry(const meshd_mesh *m, double *normal, double *area,
                           double *angle_sum, double *laplace)
{
    size_t nv = m->vertex_count;
    if (normal) memset(normal, 0, 3 * nv * sizeof(double));
    if (area) memset(area, 0, nv * sizeof(double));
    if (angle_sum) memset(angle_sum, 0, nv * sizeof(double));
    if (laplace) memset(laplace, 0, 3 * nv * sizeof(double));
    const double *x = m->positions;
    bool need_angles = normal || angle_sum; /* atan2 is most of the cost of a face */

    for (size_t f = 0; f < m->face_count; f++) {
        const int32_t *t = m->faces + 3 * f;
        const double *p[3] = {x + 3 * t[0], x + 3 * t[1], x + 3 * t[2]};
        /* e[k]: the side opposite corner k, from corner k+1 to corner k+2 */
        double e[3][3], l2[3];
        for (int k = 0; k < 3; k++) {
            meshd_sub3(e[k], p[(k + 2) % 3], p[(k + 1) % 3]);
            l2[k] = meshd_dot3(e[k], e[k]);
        }
        double n[3];
        meshd_cross3(n, e[1], e[2]); /* (p1 - p0) x (p2 - p0): twice the area vector */
        double dbl_area = sqrt(meshd_dot3(n, n));
        double cot[3], angle[3] = {0, 0, 0}, a2 = dbl_area * dbl_area;
        for (int k = 0; k < 3; k++) {
            /* corner k between sides to k+1 (= e[k+2]) and to k+2 (= -e[k+1]) */
            double d = -meshd_dot3(e[(k + 2) % 3], e[(k + 1) % 3]);
            /* guarded cot: 0 when |cross| <= 1e-15 |u||v| (compared squared: no sqrt) */
            cot[k] = a2 > 1e-30 * l2[(k + 2) % 3] * l2[(k + 1) % 3] ? d / dbl_area : 0.0;
            if (k < 2 && need_angles) angle[k] = atan2(dbl_area, d);
        }
        /* the angles of a triangle sum to pi: one atan2 fewer per face */
        if (need_angles) angle[2] = fmax(M_PI - angle[0] - angle[1], 0.0);
        if (area) {
            double A = 0.5 * dbl_area;
            int obtuse = -1;
            for (int k = 0; k < 3; k++)
                if (l2[k] > l2[(k + 1) % 3] + l2[(k + 2) % 3]) obtuse = k;
            for (int k = 0; k < 3; k++) {
                double a;
                if (obtuse < 0) /* Voronoi: the sides at corner k weighted by the opposite cots */
                    a = 0.125 * (l2[(k + 1) % 3] * cot[(k + 1) % 3] + l2[(k + 2) % 3] * cot[(k + 2) % 3]);
                else
                    a = obtuse == k ? 0.5 * A : 0.25 * A;
                area[t[k]] += a;
            }
        }
        for (int k = 0; k < 3; k++) {
            if (angle_sum) angle_sum[t[k]] += angle[k];
            if (normal && dbl_area > 0) {
                double w = angle[k] / dbl_area;
                for (int c = 0; c < 3; c++) normal[3 * t[k] + c] += w * n[c];
            }
            if (laplace) {
                /* side opposite k joins i = k+1 and j = k+2 with weight cot[k] / 2 */
                int32_t i = t[(k + 1) % 3], j = t[(k + 2) % 3];
                double w = 0.5 * cot[k];
                for (int c = 0; c < 3; c++) {
                    laplace[3 * i + c] += w * e[k][c];
                    laplace[3 * j + c] -= w * e[k][c];
                }
            }
        }
    }
    if (!normal) return;
    for (size_t v = 0; v < nv; v++) {
        double *nv3 = normal + 3 * v;
        double len = sqrt(meshd_dot3(nv3, nv3));
        if (len > 0 && isfinite(len)) {
            nv3[0] /= len, nv3[1] /= len, nv3[2] /= len;
        } else {
            nv3[0] = 0, nv3[1] = 0, nv3[2] = 1;
        }
    }
}


meshd_status meshd_laplacian_edge_weights(const meshd_mesh *m, const meshd_adjacency *adj,
                                          const meshd_laplacian_options *o, double *w,
                                          meshd_run *run)
{
    size_t nv = m->vertex_count, nf = m->face_count, slots = adj->start[nv];
    const double *x = o->positions ? o->positions : m->positions;
    bool cotan = o->weights == MESHD_WEIGHTS_COTAN;
    for (size_t s = 0; s < slots; s++) w[s] = cotan ? 0.0 : 1.0;
    if (cotan) {
        meshd_status st;
        bool each = o->clamp == MESHD_CLAMP_EACH;
        for (size_t f = 0; f < nf; f++) {
            if ((f & 4095) == 0 && (st = meshd_run_poll(run, f, nf))) return st;
            const int32_t *t = m->faces + 3 * f;
            for (int k = 0; k < 3; k++) {
                /* the corner at l faces the edge (i, j) */
                int32_t i = t[k], j = t[(k + 1) % 3], l = t[(k + 2) % 3];
                double c = 0.5 * meshd_cot_at(x + 3 * (size_t)l, x + 3 * (size_t)i, x + 3 * (size_t)j);
                if (each && !(c > 0)) c = 0;
                const uint32_t *cs = o->corner_slots ? o->corner_slots + 6 * f + 2 * k : NULL;
                w[cs ? cs[0] : meshd_adjacency_slot(adj, i, j)] += c;
                w[cs ? cs[1] : meshd_adjacency_slot(adj, j, i)] += c;
            }
        }
        if (o->clamp == MESHD_CLAMP_SUM)
            for (size_t s = 0; s < slots; s++)
                if (!(w[s] > 0)) w[s] = 0;
    }
    if (o->normalize_rows)
        for (size_t v = 0; v < nv; v++) {
            double sum = 0;
            for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) sum += w[s];
            size_t deg = adj->start[v + 1] - adj->start[v];
            for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++)
                w[s] = sum > 0 && isfinite(sum) ? w[s] / sum : 1.0 / (double)deg;
        }
    return MESHD_OK;
}

meshd_status meshd_laplacian_matrix(const meshd_mesh *m, const meshd_laplacian_options *o,
                                    meshd_sparse **out, meshd_run *run)
{
    if (o->normalize_rows)
        return meshd_fail(run, MESHD_E_INTERNAL, "Laplacian matrix: rows normalized (not symmetric)");
    meshd_adjacency *adj = NULL;
    meshd_status st = meshd_adjacency_build(m, &adj, run);
    if (st) return st;
    size_t nv = m->vertex_count, slots = adj->start[nv];
    double *w = meshd_malloc_array(slots ? slots : 1, sizeof *w);
    meshd_triplets *t = w ? meshd_triplets_create(nv, nv, slots + nv, run) : NULL;
    if (!t) {
        st = meshd_fail(run, MESHD_E_NOMEM, "Laplacian matrix: out of memory for %zu vertices", nv);
        goto done;
    }
    if ((st = meshd_laplacian_edge_weights(m, adj, o, w, run))) goto done;
    for (size_t i = 0; i < nv; i++) {
        double diag = 0;
        for (uint32_t s = adj->start[i]; s < adj->start[i + 1]; s++) {
            diag -= w[s];
            /* a failed add is recorded in the list and reported by the conversion */
            if ((size_t)adj->neighbor[s] > i) (void)meshd_triplets_add(t, i, (size_t)adj->neighbor[s], w[s]);
        }
        (void)meshd_triplets_add(t, i, i, diag);
    }
    st = meshd_sparse_from_triplets_sym(t, out, run);
done:
    meshd_triplets_free(t);
    meshd_free(w);
    meshd_adjacency_free(adj);
    return st;
}

meshd_status meshd_mass_matrix(const meshd_mesh *m, meshd_sparse **out, meshd_run *run)
{
    double *area = meshd_malloc_array(m->vertex_count, sizeof(double));
    meshd_triplets *t = area ? meshd_triplets_create(m->vertex_count, m->vertex_count,
                                                     m->vertex_count, run) : NULL;
    meshd_status st = t ? MESHD_OK : meshd_fail(run, MESHD_E_NOMEM, "mass matrix: out of memory");
    if (!st) {
        meshd_vertex_geometry(m, NULL, area, NULL, NULL);
        for (size_t i = 0; i < m->vertex_count; i++)
            if (meshd_triplets_add(t, i, i, area[i])) break; /* reported by the conversion */
        st = meshd_sparse_from_triplets_sym(t, out, run);
    }
    meshd_triplets_free(t);
    meshd_free(area);
    return st;
}
