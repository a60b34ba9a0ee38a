/* The discrete operators: per-vertex geometry and the Laplacian and mass matrices. */
#include "testutil.h"

#include <string.h>

#include "alloc.h"
#include "solve/laplacian.h"
#include "shapes.h"
#include "vec3.h"

/* x, y, z of the positions as three columns (column-major V x 3). */
static double *columns(const meshd_mesh *m)
{
    double *c = malloc(3 * m->vertex_count * sizeof(double));
    for (size_t v = 0; v < m->vertex_count; v++)
        for (int k = 0; k < 3; k++) c[k * m->vertex_count + v] = m->positions[3 * v + k];
    return c;
}

static double surface_area(const meshd_mesh *m)
{
    double total = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        const double *a = m->positions + 3 * m->faces[3 * f], *b = m->positions + 3 * m->faces[3 * f + 1],
                     *c = m->positions + 3 * m->faces[3 * f + 2];
        double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
        total += 0.5 * sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    }
    return total;
}

static void test_mixed_areas_sum_to_the_surface_area(void **state)
{
    (void)state;
    meshd_mesh *shapes[] = {meshd_shape_torus(1, 0.4, 40, 20, 0.35, true, 3, NULL),
                            meshd_shape_sphere(1, 3, NULL), meshd_shape_grid(7, NULL)};
    for (int i = 0; i < 3; i++) {
        meshd_mesh *m = shapes[i];
        double *area = malloc(m->vertex_count * sizeof(double)), total = 0;
        meshd_vertex_geometry(m, NULL, area, NULL, NULL);
        for (size_t v = 0; v < m->vertex_count; v++) {
            assert_true(area[v] > 0);
            total += area[v];
        }
        assert_near(total, surface_area(m), 1e-12 * total);
        free(area);
        meshd_mesh_free(m);
    }
}

static meshd_status cotan_matrix(const meshd_mesh *m, meshd_sparse **L, meshd_run *run)
{
    meshd_laplacian_options o = {.weights = MESHD_WEIGHTS_COTAN};
    return meshd_laplacian_matrix(m, &o, L, run);
}

static meshd_status uniform_matrix(const meshd_mesh *m, meshd_sparse **L, meshd_run *run)
{
    meshd_laplacian_options o = {.weights = MESHD_WEIGHTS_UNIFORM};
    return meshd_laplacian_matrix(m, &o, L, run);
}

/* The clamping rules on a mesh with obtuse triangles (a jittered torus): unclamped weights
 * are half the opposite cotangents summed (some negative); each-corner clamping is the sum
 * of the clamped halves; sum clamping is max(unclamped, 0); normalized rows sum to 1. */
static void test_edge_weights_follow_the_clamping_rules(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_torus(1, 0.4, 24, 12, 0.45, true, 3, NULL);
    meshd_adjacency *adj = NULL;
    assert_int_equal(meshd_adjacency_build(m, &adj, NULL), MESHD_OK);
    size_t nv = m->vertex_count, slots = adj->start[nv];
    double *none = calloc(slots, sizeof(double)), *each = calloc(slots, sizeof(double));
    double *sum = calloc(slots, sizeof(double)), *norm = calloc(slots, sizeof(double));
    double *want_each = calloc(slots, sizeof(double));
    meshd_laplacian_options o = {.weights = MESHD_WEIGHTS_COTAN};
    assert_int_equal(meshd_laplacian_edge_weights(m, adj, &o, none, NULL), MESHD_OK);
    o.clamp = MESHD_CLAMP_EACH;
    assert_int_equal(meshd_laplacian_edge_weights(m, adj, &o, each, NULL), MESHD_OK);
    o.clamp = MESHD_CLAMP_SUM;
    assert_int_equal(meshd_laplacian_edge_weights(m, adj, &o, sum, NULL), MESHD_OK);
    o.normalize_rows = true;
    assert_int_equal(meshd_laplacian_edge_weights(m, adj, &o, norm, NULL), MESHD_OK);
    /* the expected each-corner weights, from the corners' cotangents */
    for (size_t f = 0; f < m->face_count; f++)
        for (int k = 0; k < 3; k++) {
            int32_t i = m->faces[3 * f + k], j = m->faces[3 * f + (k + 1) % 3];
            int32_t l = m->faces[3 * f + (k + 2) % 3];
            double c = 0.5 * meshd_cot_at(m->positions + 3 * l, m->positions + 3 * i, m->positions + 3 * j);
            for (uint32_t s = adj->start[i]; s < adj->start[i + 1]; s++)
                if (adj->neighbor[s] == j) want_each[s] += fmax(c, 0);
            for (uint32_t s = adj->start[j]; s < adj->start[j + 1]; s++)
                if (adj->neighbor[s] == i) want_each[s] += fmax(c, 0);
        }
    size_t negative = 0;
    for (size_t s = 0; s < slots; s++) {
        if (none[s] < 0) negative++;
        assert_near(each[s], want_each[s], 1e-12);
        assert_near(sum[s], fmax(none[s], 0), 0);
        assert_true(each[s] >= sum[s] - 1e-15);
    }
    assert_true(negative > 0); /* the jitter makes obtuse pairs, or the test shows nothing */
    for (size_t v = 0; v < nv; v++) {
        double row = 0;
        for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) row += norm[s];
        assert_near(row, 1, 1e-12);
    }
    free(none), free(each), free(sum), free(norm), free(want_each);
    meshd_adjacency_free(adj);
    meshd_mesh_free(m);
}

static void test_cotan_matrix_matches_the_geometry_pass_and_is_a_laplacian(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_torus(1, 0.4, 48, 24, 0.35, true, 9, NULL);
    size_t n = m->vertex_count;
    meshd_sparse *L = NULL;
    assert_int_equal(cotan_matrix(m, &L, NULL), MESHD_OK);
    assert_true(meshd_sparse_is_symmetric(L));
    double *x = columns(m), *y = malloc(3 * n * sizeof(double));
    double *lap = malloc(3 * n * sizeof(double));
    assert_int_equal(meshd_sparse_multiply(L, false, x, 3, y, NULL), MESHD_OK);
    meshd_vertex_geometry(m, NULL, NULL, NULL, lap);
    for (size_t v = 0; v < n; v++)
        for (int k = 0; k < 3; k++) assert_near(y[k * n + v], lap[3 * v + k], 1e-12);
    /* rows sum to zero: L 1 = 0 */
    double *ones = malloc(n * sizeof(double)), *z = malloc(n * sizeof(double));
    for (size_t v = 0; v < n; v++) ones[v] = 1;
    assert_int_equal(meshd_sparse_multiply(L, false, ones, 1, z, NULL), MESHD_OK);
    for (size_t v = 0; v < n; v++) assert_near(z[v], 0, 1e-12);
    /* negative semidefinite on a Delaunay-ish surface: x^T L x <= 0 for the positions */
    double q = 0;
    for (size_t i = 0; i < 3 * n; i++) q += x[i] * y[i];
    assert_true(q < 0);
    free(x), free(y), free(lap), free(ones), free(z);
    meshd_sparse_free(L);
    meshd_mesh_free(m);
}

static void test_uniform_matrix_has_valence_on_the_diagonal(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_sphere(1, 0, NULL); /* icosahedron: valence 5 everywhere */
    meshd_sparse *L = NULL;
    assert_int_equal(uniform_matrix(m, &L, NULL), MESHD_OK);
    for (size_t i = 0; i < m->vertex_count; i++) assert_near(meshd_sparse_get(L, i, i), -5, 0);
    assert_near(meshd_sparse_get(L, 0, 11), 1, 0); /* an edge of the table */
    assert_near(meshd_sparse_get(L, 0, 3), 0, 0);  /* opposite vertices */
    meshd_sparse_free(L);
    meshd_mesh_free(m);
}

static void test_mass_matrix_trace_is_the_area(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_grid(9, NULL);
    meshd_sparse *M = NULL;
    assert_int_equal(meshd_mass_matrix(m, &M, NULL), MESHD_OK);
    double trace = 0;
    for (size_t i = 0; i < m->vertex_count; i++) trace += meshd_sparse_get(M, i, i);
    assert_near(trace, 1.0, 1e-12);
    assert_int_equal(meshd_sparse_nnz(M), m->vertex_count);
    meshd_sparse_free(M);
    meshd_mesh_free(m);
}

static void test_degenerate_faces_give_finite_matrices(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_grid(4, NULL);
    memcpy(m->positions + 3 * 6, m->positions + 3 * 7, 3 * sizeof(double)); /* two coincide */
    meshd_sparse *L = NULL;
    assert_int_equal(cotan_matrix(m, &L, NULL), MESHD_OK);
    for (size_t i = 0; i < m->vertex_count; i++)
        for (size_t j = 0; j < m->vertex_count; j++) assert_true(isfinite(meshd_sparse_get(L, i, j)));
    meshd_sparse_free(L);
    meshd_mesh_free(m);
}

static void test_each_allocation_failure_is_reported(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_sphere(1, 1, NULL);
    for (int which = 0; which < 3; which++) {
        long n;
        for (n = 0; n < 5000; n++) {
            meshd_run run;
            meshd_run_init(&run);
            meshd_sparse *A = (meshd_sparse *)0x1;
            meshd_alloc_fail_at(n);
            meshd_status st = which == 0 ? cotan_matrix(m, &A, &run)
                              : which == 1 ? uniform_matrix(m, &A, &run)
                                           : meshd_mass_matrix(m, &A, &run);
            meshd_alloc_fail_at(-1);
            if (st == MESHD_OK) {
                meshd_sparse_free(A);
                break;
            }
            assert_int_equal(st, MESHD_E_NOMEM);
            assert_int_equal(run.status, MESHD_E_NOMEM);
            assert_ptr_equal(A, (meshd_sparse *)0x1);
        }
        assert_true(n > 0 && n < 5000);
    }
    meshd_mesh_free(m);
}

/* ---- the robust Laplacian ---- */

/* The robust operator as a dense n x n matrix (off-diagonal weights, rows summing to 0). */
static double *robust_dense(const meshd_laplacian_edges *e, size_t n)
{
    double *L = calloc(n * n, sizeof(double));
    for (size_t k = 0; k < e->count; k++) {
        size_t i = (size_t)e->i[k], j = (size_t)e->j[k];
        L[i * n + j] += e->w[k], L[j * n + i] += e->w[k];
        L[i * n + i] -= e->w[k], L[j * n + j] -= e->w[k];
    }
    return L;
}

/* On a mesh that is already intrinsically Delaunay (an icosphere) it is the cotan
 * Laplacian, and its mass sums to the surface area. */
static void test_robust_equals_cotan_on_a_delaunay_mesh(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_sphere(1, 2, NULL);
    size_t n = m->vertex_count;
    meshd_laplacian_edges e = {0};
    assert_int_equal(meshd_laplacian_robust(m, NULL, &e, NULL), MESHD_OK);
    assert_int_equal(e.flips, 0);
    double *R = robust_dense(&e, n);
    meshd_sparse *L = NULL;
    assert_int_equal(cotan_matrix(m, &L, NULL), MESHD_OK);
    double worst = 0, area = 0, mass = 0;
    for (size_t i = 0; i < n; i++)
        for (size_t j = i; j < n; j++) worst = fmax(worst, fabs(R[i * n + j] - meshd_sparse_get(L, i, j)));
    double *a = calloc(n, sizeof(double));
    meshd_vertex_geometry(m, NULL, a, NULL, NULL);
    for (size_t v = 0; v < n; v++) area += a[v], mass += e.mass[v];
    /* no triangle needs mollifying here, so the weights are the same up to rounding */
    print_message("robust vs cotan on an icosphere: largest entry difference %.3g\n", worst);
    assert_true(worst < 1e-12);
    assert_near(mass / area, 1, 1e-4);
    free(a), free(R);
    meshd_sparse_free(L);
    meshd_laplacian_edges_free(&e);
    meshd_mesh_free(m);
}

/* |H| at each vertex from a Laplacian: |sum_j w_ij (x_j - x_i)| / (2 A_i), the RMS of its
 * error relative to the exact |H|; hx: the exact value at a point. */
static double rms_h_error(const meshd_mesh *m, const double *lx, const double *area,
                          double (*hx)(const double *))
{
    double sum = 0;
    for (size_t v = 0; v < m->vertex_count; v++) {
        double h = sqrt(meshd_dot3(lx + 3 * v, lx + 3 * v)) / (2 * area[v]), e = hx(m->positions + 3 * v);
        sum += (h - e) * (h - e) / (e * e);
    }
    return sqrt(sum / (double)m->vertex_count);
}

static double sphere_h(const double *p)
{
    (void)p;
    return 1;
}

static double torus_h(const double *p) /* R = 1, r = 0.4 */
{
    double v = atan2(p[2], sqrt(p[0] * p[0] + p[1] * p[1]) - 1);
    return fabs((1 + 0.8 * cos(v)) / (0.8 * (1 + 0.4 * cos(v))));
}

/* The accuracy of the robust Laplacian against the cotan one, as mean curvature |H| =
 * |L x| / 2A, on the analytic surfaces of the curvature tests (the README's table): the
 * same where the mesh is intrinsically Delaunay (sphere, regular torus: no flips), and the
 * intrinsic Delaunay flips are what makes it better on an irregular torus. With its own
 * mass (a third of the intrinsic triangles' areas) it is coarser pointwise than with the
 * mixed Voronoi areas. */
static void test_robust_accuracy_on_analytic_surfaces(void **state)
{
    (void)state;
    struct { const char *name; meshd_mesh *m; double (*h)(const double *); } cases[] = {
        {"sphere 2,562", meshd_shape_sphere(1, 4, NULL), sphere_h},
        {"sphere 10,242", meshd_shape_sphere(1, 5, NULL), sphere_h},
        {"regular torus 8,192", meshd_shape_torus(1, 0.4, 128, 64, 0, false, 3, NULL), torus_h},
        {"irregular torus 8,192", meshd_shape_torus(1, 0.4, 128, 64, 0.35, true, 7, NULL), torus_h},
        {"irregular torus 32,768", meshd_shape_torus(1, 0.4, 256, 128, 0.35, true, 7, NULL), torus_h},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        meshd_mesh *m = cases[c].m;
        size_t n = m->vertex_count;
        double *area = calloc(n, sizeof(double)), *lx = calloc(3 * n, sizeof(double));
        double *rx = calloc(3 * n, sizeof(double));
        meshd_vertex_geometry(m, NULL, area, NULL, lx);
        meshd_laplacian_edges e = {0};
        assert_int_equal(meshd_laplacian_robust(m, NULL, &e, NULL), MESHD_OK);
        for (size_t k = 0; k < e.count; k++)
            for (int d = 0; d < 3; d++) {
                double diff = e.w[k] * (m->positions[3 * e.j[k] + d] - m->positions[3 * e.i[k] + d]);
                rx[3 * e.i[k] + d] += diff;
                rx[3 * e.j[k] + d] -= diff;
            }
        double cot = rms_h_error(m, lx, area, cases[c].h);
        double rob = rms_h_error(m, rx, area, cases[c].h), rob_mass = rms_h_error(m, rx, e.mass, cases[c].h);
        print_message("%-24s flips %6zu  |H| rms error: cotan %7.4f%%  robust %7.4f%%  "
                      "robust with its mass %7.4f%%\n", cases[c].name, e.flips, 100 * cot,
                      100 * rob, 100 * rob_mass);
        if (e.flips == 0) assert_true(fabs(rob - cot) <= 1e-9);
        else assert_true(rob < cot);
        free(area), free(lx), free(rx);
        meshd_laplacian_edges_free(&e);
        meshd_mesh_free(m);
    }
}

/* Non-manifold fins (four triangles on one edge), a jittered torus with obtuse triangles
 * and a degenerate triangle: every weight is finite and non-negative (the maximum
 * principle), every mass positive, and the total mass is the area. */
static void test_robust_weights_are_never_negative(void **state)
{
    (void)state;
    static const double fin_pos[] = {0, 0, 0, 0, 0, 1, 1, 0, 0.5, -1, 0, 0.5, 0, 1, 0.5, 0, -1, 0.5,
                                     0, 0, 0.5};
    static const int32_t fin_faces[] = {0, 1, 2, 1, 0, 3, 0, 1, 4, 1, 0, 5, 2, 1, 6};
    meshd_mesh *ms[] = {mesh_of(7, fin_pos, 5, fin_faces),
                        meshd_shape_torus(1, 0.4, 24, 12, 0.45, true, 3, NULL),
                        meshd_shape_grid(4, NULL)};
    /* two vertices of the grid coincide: two zero-area triangles */
    memcpy(ms[2]->positions + 3 * 6, ms[2]->positions + 3 * 7, 3 * sizeof(double));
    for (size_t c = 0; c < 3; c++) {
        meshd_mesh *m = ms[c];
        meshd_laplacian_edges e = {0};
        assert_int_equal(meshd_laplacian_robust(m, NULL, &e, NULL), MESHD_OK);
        size_t negative_cotan = 0;
        for (size_t k = 0; k < e.count; k++) {
            assert_true(isfinite(e.w[k]));
            assert_true(e.w[k] >= 0);
        }
        double mass = 0, area = 0;
        for (size_t v = 0; v < m->vertex_count; v++) {
            assert_true(e.mass[v] > 0);
            mass += e.mass[v];
        }
        for (size_t f = 0; f < m->face_count; f++) {
            const int32_t *t = m->faces + 3 * f;
            double u[3], w[3], x[3];
            meshd_sub3(u, m->positions + 3 * t[1], m->positions + 3 * t[0]);
            meshd_sub3(w, m->positions + 3 * t[2], m->positions + 3 * t[0]);
            meshd_cross3(x, u, w);
            area += 0.5 * sqrt(meshd_dot3(x, x));
        }
        assert_near(mass / area, 1, 1e-3);
        if (c == 1) { /* the torus has obtuse pairs: cotan weights below 0, flips made */
            meshd_adjacency *adj = NULL;
            assert_int_equal(meshd_adjacency_build(m, &adj, NULL), MESHD_OK);
            double *w = calloc(adj->start[m->vertex_count], sizeof(double));
            meshd_laplacian_options o = {.weights = MESHD_WEIGHTS_COTAN};
            assert_int_equal(meshd_laplacian_edge_weights(m, adj, &o, w, NULL), MESHD_OK);
            for (size_t k = 0; k < adj->start[m->vertex_count]; k++) negative_cotan += w[k] < 0;
            print_message("jittered torus: %zu negative cotan weights, %zu intrinsic flips\n",
                          negative_cotan, e.flips);
            assert_true(negative_cotan > 0);
            assert_true(e.flips > 0);
            free(w);
            meshd_adjacency_free(adj);
        }
        meshd_laplacian_edges_free(&e);
        meshd_mesh_free(m);
    }
}

static void test_robust_allocation_failures_are_reported(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_torus(1, 0.4, 12, 8, 0.3, true, 5, NULL);
    long n;
    for (n = 0; n < 200; n++) {
        meshd_run run;
        meshd_run_init(&run);
        meshd_laplacian_edges e = {0};
        meshd_alloc_fail_at(n);
        meshd_status st = meshd_laplacian_robust(m, NULL, &e, &run);
        meshd_alloc_fail_at(-1);
        if (st == MESHD_OK) {
            meshd_laplacian_edges_free(&e);
            break;
        }
        assert_int_equal(st, MESHD_E_NOMEM);
        assert_null(e.w);
    }
    assert_true(n > 5 && n < 200);
    meshd_mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mixed_areas_sum_to_the_surface_area),
        cmocka_unit_test(test_cotan_matrix_matches_the_geometry_pass_and_is_a_laplacian),
        cmocka_unit_test(test_edge_weights_follow_the_clamping_rules),
        cmocka_unit_test(test_robust_equals_cotan_on_a_delaunay_mesh),
        cmocka_unit_test(test_robust_weights_are_never_negative),
        cmocka_unit_test(test_robust_accuracy_on_analytic_surfaces),
        cmocka_unit_test(test_robust_allocation_failures_are_reported),
        cmocka_unit_test(test_uniform_matrix_has_valence_on_the_diagonal),
        cmocka_unit_test(test_mass_matrix_trace_is_the_area),
        cmocka_unit_test(test_degenerate_faces_give_finite_matrices),
        cmocka_unit_test(test_each_allocation_failure_is_reported),
    };
    return cmocka_run_group_tests_name("laplacian", tests, NULL, NULL);
}
