/* Tests of engine/algo/delaunay.c: the exact predicates (orient2d, incircle) and the
 * constrained Delaunay triangulation remesh builds its output with. */
#include "testutil.h"

#include <stdbool.h>
#include <string.h>

#include "alloc.h"
#include "algo/delaunay.h"
#include "run.h"

/* The predicates are exact: points on a line through tiny steps, cocircular grid points. */
static void test_delaunay_predicates(void **state)
{
    (void)state;
    double a[2] = {0.5, 0.5}, b[2] = {12, 12}, c[2] = {24, 24};
    assert_true(meshd_orient2d(a, b, c) == 0);
    double c2[2] = {24, nextafter(24, 25)};
    assert_true(meshd_orient2d(a, b, c2) > 0);
    double p[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    assert_true(meshd_incircle(p[0], p[1], p[2], p[3]) == 0);
    double q[2] = {0, nextafter(1, 0)};
    assert_true(meshd_incircle(p[0], p[1], p[2], q) > 0);
}

/* A constrained triangulation of an L-shaped polygon with a cocircular grid inside: every
 * triangle counter-clockwise and inside, the boundary edges present, the count Euler's. */
static void test_delaunay_constrained_L(void **state)
{
    (void)state;
    /* boundary of the L, ccw, with points every 0.1 */
    double xy[2 * 2000];
    size_t n = 0;
    const double corner[6][2] = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
    for (int k = 0; k < 6; k++) {
        const double *u = corner[k], *v = corner[(k + 1) % 6];
        double len = fabs(v[0] - u[0]) + fabs(v[1] - u[1]);
        int steps = (int)(len * 10 + 0.5);
        for (int i = 0; i < steps; i++) {
            xy[2 * n] = u[0] + (v[0] - u[0]) * i / steps;
            xy[2 * n + 1] = u[1] + (v[1] - u[1]) * i / steps;
            n++;
        }
    }
    size_t nb = n;
    int32_t segs[2 * 200];
    for (size_t i = 0; i < nb; i++) segs[2 * i] = (int32_t)i, segs[2 * i + 1] = (int32_t)((i + 1) % nb);
    /* interior grid (cocircular quadruples everywhere) plus points outside the L */
    for (int i = 1; i < 20; i++)
        for (int j = 1; j < 20; j++) {
            double x = i * 0.1 + 0.05, y = j * 0.1 + 0.05;
            xy[2 * n] = x, xy[2 * n + 1] = y;
            n++;
        }
    size_t inside = 0;
    for (size_t i = nb; i < n; i++) inside += xy[2 * i] < 1 || xy[2 * i + 1] < 1;
    int32_t *tris = NULL;
    size_t nt = 0;
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_delaunay_constrained(xy, n, segs, nb, &tris, &nt, &run), MESHD_OK);
    /* a simple polygon with nb vertices and `inside` interior points: 2 inside + nb - 2 */
    assert_int_equal(nt, 2 * inside + nb - 2);
    for (size_t t = 0; t < nt; t++) {
        const double *A = xy + 2 * tris[3 * t], *B = xy + 2 * tris[3 * t + 1], *C = xy + 2 * tris[3 * t + 2];
        assert_true(meshd_orient2d(A, B, C) > 0);
        double gx = (A[0] + B[0] + C[0]) / 3, gy = (A[1] + B[1] + C[1]) / 3;
        assert_true(gx > 0 && gy > 0 && gx < 2 && gy < 2 && (gx < 1 || gy < 1));
    }
    /* every boundary segment is an edge */
    for (size_t i = 0; i < nb; i++) {
        bool found = false;
        for (size_t t = 0; t < nt && !found; t++)
            for (int k = 0; k < 3; k++)
                found |= tris[3 * t + k] == segs[2 * i] && tris[3 * t + (k + 1) % 3] == segs[2 * i + 1];
        assert_true(found);
    }
    meshd_free(tris);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_delaunay_predicates),
        cmocka_unit_test(test_delaunay_constrained_L),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
