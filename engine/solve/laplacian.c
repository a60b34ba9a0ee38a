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

/* Add w to (i, j) and (j, i) and -w to both diagonals: one edge of a Laplacian. */
static meshd_status add_edge(meshd_triplets *t, int32_t i, int32_t j, double w)
{
    meshd_status st = meshd_triplets_add(t, (size_t)i, (size_t)j, w);
    if (!st) st = meshd_triplets_add(t, (size_t)j, (size_t)i, w);
    if (!st) st = meshd_triplets_add(t, (size_t)i, (size_t)i, -w);
    if (!st) st = meshd_triplets_add(t, (size_t)j, (size_t)j, -w);
    return st;
}

meshd_status meshd_laplacian_cotan_matrix(const meshd_mesh *m, meshd_sparse **out,
                                          meshd_run *run)
{
    meshd_status st = MESHD_OK;
    meshd_triplets *t = meshd_triplets_create(m->vertex_count, m->vertex_count,
                                              12 * m->face_count, run);
    if (!t) return MESHD_E_NOMEM;
    const double *x = m->positions;
    for (size_t f = 0; f < m->face_count; f++) {
        if ((st = meshd_run_poll(run, f, m->face_count))) goto done;
        const int32_t *v = m->faces + 3 * f;
        for (int k = 0; k < 3; k++) {
            int32_t a = v[k], b = v[(k + 1) % 3], c = v[(k + 2) % 3];
            /* the corner at a faces the edge bc; a failed add is reported by the conversion */
            if (add_edge(t, b, c, 0.5 * meshd_cot_at(x + 3 * a, x + 3 * b, x + 3 * c))) goto convert;
        }
    }
convert:
    st = meshd_sparse_from_triplets_sym(t, out, run);
done:
    meshd_triplets_free(t);
    return st;
}

meshd_status meshd_laplacian_uniform_matrix(const meshd_mesh *m, meshd_sparse **out,
                                            meshd_run *run)
{
    meshd_adjacency *adj = meshd_adjacency_build(m, run);
    if (!adj) return run && run->status ? run->status : MESHD_E_NOMEM;
    meshd_status st = MESHD_OK;
    meshd_triplets *t = meshd_triplets_create(m->vertex_count, m->vertex_count,
                                              2 * (size_t)adj->start[m->vertex_count], run);
    if (!t) st = MESHD_E_NOMEM; /* recorded in run by meshd_triplets_create */
    bool failed = false; /* a failed add is reported by the conversion */
    for (size_t i = 0; t && i < m->vertex_count && !failed; i++)
        for (uint32_t e = adj->start[i]; e < adj->start[i + 1] && !failed; e++)
            if ((size_t)adj->neighbor[e] > i) failed = add_edge(t, (int32_t)i, adj->neighbor[e], 1.0);
    if (t) st = meshd_sparse_from_triplets_sym(t, out, run);
    meshd_triplets_free(t);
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
