#include "laplacian.h"

#include <string.h>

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
        double cot[3], angle[3], a2 = dbl_area * dbl_area;
        for (int k = 0; k < 3; k++) {
            /* corner k between sides to k+1 (= e[k+2]) and to k+2 (= -e[k+1]) */
            double d = -meshd_dot3(e[(k + 2) % 3], e[(k + 1) % 3]);
            /* guarded cot: 0 when |cross| <= 1e-15 |u||v| (compared squared: no sqrt) */
            cot[k] = a2 > 1e-30 * l2[(k + 2) % 3] * l2[(k + 1) % 3] ? d / dbl_area : 0.0;
            if (k < 2) angle[k] = atan2(dbl_area, d);
        }
        /* the angles of a triangle sum to pi: one atan2 fewer per face */
        angle[2] = fmax(M_PI - angle[0] - angle[1], 0.0);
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
