/* Tests of engine/algo/geodesic.c: heat-method distances against exact ones (sphere,
 * plane), on several components and non-manifold input, the parameter errors, and the
 * factors kept in a cache. */
#include "testutil.h"

#include <string.h>

#include "algo/geodesic.h"
#include "cache.h"
#include "shapes.h"
#include "vec3.h"

/* The distance field of a run of in with p (run may carry a cache); fails on error. */
static double *distance(const meshd_mesh *in, const meshd_geodesic_params *p, meshd_run *run,
                        meshd_stats **stats)
{
    meshd_run local;
    if (!run) {
        meshd_run_init(&local);
        run = &local;
    }
    meshd_stats *s = meshd_stats_create(NULL);
    meshd_mesh *out = NULL;
    if (meshd_geodesic(in, p, &out, s, run) != MESHD_OK) fail_msg("geodesic: %s", run->message);
    const meshd_field *f = meshd_mesh_field(out, false, "distance");
    assert_non_null(f);
    assert_int_equal(f->dims, 1);
    double *d = malloc(in->vertex_count * sizeof *d);
    memcpy(d, f->data, in->vertex_count * sizeof *d);
    meshd_mesh_free(out);
    if (stats) *stats = s; else meshd_stats_free(s);
    return d;
}

static meshd_geodesic_params from(const double *sources, size_t n)
{
    meshd_geodesic_params p;
    meshd_geodesic_params_init(&p);
    p.sources = (meshd_list){sources, n};
    return p;
}

/* Mean relative error of d against the exact distances exact(v), over the vertices not at
 * the source. */
static double mean_relative_error(const meshd_mesh *m, const double *d, int32_t src,
                                  double (*exact)(const double *, const double *))
{
    double sum = 0;
    size_t n = 0;
    for (size_t v = 0; v < m->vertex_count; v++) {
        double g = exact(m->positions + 3 * v, m->positions + 3 * (size_t)src);
        if (g < 1e-9) continue;
        sum += fabs(d[v] - g) / g;
        n++;
    }
    return sum / (double)n;
}

static double great_circle(const double *a, const double *b)
{
    double c = meshd_dot3(a, b) / sqrt(meshd_dot3(a, a) * meshd_dot3(b, b));
    return acos(c > 1 ? 1 : c < -1 ? -1 : c);
}

static double euclidean(const double *a, const double *b)
{
    return meshd_dist3(a, b);
}

/* On the unit sphere the distance is the great-circle angle: under 1 % mean relative error
 * at 40k vertices, falling with the resolution (the paper's t = h^2). */
static void test_sphere_great_circle_distance(void **state)
{
    (void)state;
    double prev = INFINITY, src[] = {0};
    for (unsigned sub = 4; sub <= 6; sub++) {
        meshd_mesh *m = meshd_shape_sphere(1, sub, NULL);
        meshd_geodesic_params p = from(src, 1);
        meshd_stats *s;
        double *d = distance(m, &p, NULL, &s);
        double err = mean_relative_error(m, d, 0, great_circle);
        print_message("sphere %zu vertices: mean relative error %.4f, max distance %.4f (pi)\n",
                      m->vertex_count, err, stat_number(s, "max_distance"));
        assert_true(err < prev);
        if (m->vertex_count > 40000) assert_true(err < 0.01);
        assert_near(stat_number(s, "max_distance"), M_PI, 0.05);
        assert_int_equal(stat_number(s, "unreachable_vertices"), 0);
        assert_same_double(d[0], 0);
        prev = err;
        free(d);
        meshd_stats_free(s);
        meshd_mesh_free(m);
    }
}

/* On a plane the distance is Euclidean (the square is convex); every boundary condition
 * gives it, Neumann (the default) best. */
static void test_plane_euclidean_distance(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_grid(100, NULL); /* the unit square */
    /* inner vertices moved by up to 0.3 of the spacing: a regular grid's right triangles
     * have cocircular pairs whose diagonals get no weight, and the distance the axes' */
    uint64_t rng = 5;
    for (size_t v = 0; v < m->vertex_count; v++) {
        double *x = m->positions + 3 * v;
        bool inner = x[0] > 1e-9 && x[0] < 1 - 1e-9 && x[1] > 1e-9 && x[1] < 1 - 1e-9;
        bool middle = fabs(x[0] - 0.5) < 1e-9 && fabs(x[1] - 0.5) < 1e-9;
        for (int k = 0; inner && !middle && k < 2; k++) x[k] += 0.006 * (meshd_shape_random(&rng) - 0.5);
    }
    int32_t center = -1;
    for (size_t v = 0; v < m->vertex_count; v++)
        if (fabs(m->positions[3 * v] - 0.5) < 1e-9 && fabs(m->positions[3 * v + 1] - 0.5) < 1e-9)
            center = (int32_t)v;
    assert_true(center >= 0);
    double src[] = {center}, err[3];
    for (int b = MESHD_GEODESIC_NEUMANN; b <= MESHD_GEODESIC_AVERAGE; b++) {
        meshd_geodesic_params p = from(src, 1);
        p.boundary = (meshd_geodesic_boundary)b;
        double *d = distance(m, &p, NULL, NULL);
        err[b] = mean_relative_error(m, d, center, euclidean);
        free(d);
    }
    print_message("plane: mean relative error neumann %.4f dirichlet %.4f average %.4f\n", err[0],
                  err[1], err[2]);
    assert_true(err[MESHD_GEODESIC_NEUMANN] < 0.01);
    assert_true(err[MESHD_GEODESIC_AVERAGE] < 0.015);
    assert_true(err[MESHD_GEODESIC_DIRICHLET] < 0.05);
    /* a source on the boundary: Dirichlet's u = 0 there turns the gradients towards the
     * boundary all along it (the paper's caveat), the average keeps half of Neumann's */
    double corner[] = {0};
    for (int b = MESHD_GEODESIC_NEUMANN; b <= MESHD_GEODESIC_AVERAGE; b++) {
        meshd_geodesic_params p = from(corner, 1);
        p.boundary = (meshd_geodesic_boundary)b;
        double *d = distance(m, &p, NULL, NULL);
        err[b] = mean_relative_error(m, d, 0, euclidean);
        for (size_t v = 0; v < m->vertex_count; v++) assert_true(isfinite(d[v]) && d[v] >= 0);
        free(d);
    }
    print_message("plane, source in a corner: mean relative error neumann %.4f dirichlet %.4f average %.4f\n",
                  err[0], err[1], err[2]);
    assert_true(err[MESHD_GEODESIC_NEUMANN] < 0.01);
    meshd_mesh_free(m);
}

/* Two spheres: a source on one leaves the other unreachable (-1), a source on each reaches
 * both; the cotan operators agree with the robust ones on a Delaunay mesh. */
static void test_components_and_laplacians(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_join(meshd_shape_sphere(1, 3, NULL), meshd_shape_sphere(1, 3, NULL), 3);
    size_t half = m->vertex_count / 2;
    double one[] = {0}, two[] = {0, (double)half};
    meshd_geodesic_params p = from(one, 1);
    meshd_stats *s;
    double *d = distance(m, &p, NULL, &s);
    assert_int_equal(stat_number(s, "components"), 2);
    assert_int_equal(stat_number(s, "components_reached"), 1);
    assert_int_equal(stat_number(s, "unreachable_vertices"), half);
    for (size_t v = 0; v < m->vertex_count; v++) {
        if (v < half) assert_true(d[v] >= 0);
        else assert_same_double(d[v], -1);
    }
    meshd_stats_free(s);
    p = from(two, 2);
    double *d2 = distance(m, &p, NULL, &s);
    assert_int_equal(stat_number(s, "unreachable_vertices"), 0);
    for (size_t v = 0; v < half; v++) {
        assert_near(d2[v], d[v], 1e-9); /* the other source changes nothing here */
        assert_near(d2[v + half], d[v], 1e-9);
    }
    meshd_stats_free(s);
    p = from(two, 2);
    p.laplacian = MESHD_GEODESIC_COTAN;
    double *d3 = distance(m, &p, NULL, NULL);
    for (size_t v = 0; v < m->vertex_count; v++) assert_near(d3[v], d2[v], 1e-6);
    free(d), free(d2), free(d3);
    meshd_mesh_free(m);
}

/* A fin (three faces on an edge), a vertex on no face, degenerate triangles: the distance
 * is finite, 0 at the source, -1 only where nothing reaches. */
static void test_messy_input(void **state)
{
    (void)state;
    static const double pos[] = {0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1,
                                 0.5, 0.5, 0, 0.5, 0.5, 0, 9, 9, 9};
    static const int32_t faces[] = {0, 1, 2, 1, 0, 3, 0, 1, 4, 0, 5, 6, 1, 2, 5};
    meshd_mesh *m = MESH(pos, faces); /* vertex 7 on no face, 5 = 6 on top of each other */
    double src[] = {2};
    meshd_geodesic_params p = from(src, 1);
    for (int l = 0; l < 2; l++) {
        p.laplacian = (meshd_geodesic_laplacian)l;
        meshd_stats *s;
        double *d = distance(m, &p, NULL, &s);
        for (size_t v = 0; v < 7; v++) assert_true(isfinite(d[v]) && d[v] >= 0);
        assert_same_double(d[2], 0);
        assert_same_double(d[7], -1);
        assert_true(d[3] > d[0]); /* across the fin's edge */
        assert_near(d[4], 2, 0.1); /* down to the edge 0-1 and up the fin: 1 + 1 */
        free(d);
        meshd_stats_free(s);
    }
    meshd_mesh_free(m);
}

/* source_points snap to the nearest vertex on a face: the same distances as its index. */
static void test_source_points_snap(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_sphere(1, 3, NULL);
    const double *x = m->positions + 3 * 17;
    double pt[] = {x[0] * 1.01, x[1] * 1.01, x[2] * 1.01}, idx[] = {17};
    meshd_geodesic_params a = from(idx, 1), b;
    meshd_geodesic_params_init(&b);
    b.source_points = (meshd_list){pt, 3};
    meshd_stats *s;
    double *da = distance(m, &a, NULL, NULL), *db = distance(m, &b, NULL, &s);
    for (size_t v = 0; v < m->vertex_count; v++) assert_same_double(db[v], da[v]);
    assert_near(stat_number(s, "source_snap_max_distance"), 0.01, 1e-9);
    free(da), free(db);
    meshd_stats_free(s);
    meshd_mesh_free(m);
}

static void expect_param_error(const meshd_mesh *m, const meshd_geodesic_params *p, const char *param,
                               const char *words)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *out = (meshd_mesh *)0x1;
    assert_int_equal(meshd_geodesic(m, p, &out, NULL, &run), MESHD_E_PARAM);
    assert_ptr_equal(out, (meshd_mesh *)0x1);
    assert_string_equal(run.param, param);
    if (!strstr(run.message, words)) fail_msg("'%s' does not say '%s'", run.message, words);
}

static void test_parameter_errors(void **state)
{
    (void)state;
    static const double pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5};
    static const int32_t faces[] = {0, 1, 2};
    meshd_mesh *m = MESH(pos, faces);
    meshd_geodesic_params p;
    meshd_geodesic_params_init(&p);
    expect_param_error(m, &p, "sources", "needs sources");
    double big[] = {4}, frac[] = {0.5}, unused[] = {3}, two[] = {1, 2};
    p = from(big, 1);
    expect_param_error(m, &p, "sources", "vertex 4 is out of range (the mesh has 4 vertices");
    p = from(frac, 1);
    expect_param_error(m, &p, "sources", "not a vertex index");
    p = from(unused, 1);
    expect_param_error(m, &p, "sources", "vertex 3 is on no face");
    meshd_geodesic_params_init(&p);
    p.source_points = (meshd_list){two, 2};
    expect_param_error(m, &p, "source_points", "3 per point");
    meshd_mesh_free(m);
}

/* With a cache in the run, the second query on the same key reuses the factors and gives
 * the same distances bit for bit; a parameter the factors depend on makes new ones; a
 * budget too small keeps nothing. */
static void test_factors_reused_from_cache(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_sphere(1, 4, NULL);
    meshd_cache *cache = meshd_cache_create(256u << 20);
    meshd_run run;
    meshd_run_init(&run);
    run.cache = cache;
    run.cache_key = "mesh-a";
    double s1[] = {5}, s2[] = {99, 1000};
    meshd_geodesic_params p = from(s1, 1);
    meshd_stats *s;
    double *ref = distance(m, &p, NULL, NULL);
    double *d1 = distance(m, &p, &run, &s);
    assert_int_equal(stat_number(s, "factor_reused"), 0);
    meshd_stats_free(s);
    double *d2 = distance(m, &p, &run, &s);
    assert_int_equal(stat_number(s, "factor_reused"), 1);
    meshd_stats_free(s);
    for (size_t v = 0; v < m->vertex_count; v++) {
        assert_same_double(d1[v], ref[v]);
        assert_same_double(d2[v], ref[v]);
    }
    p = from(s2, 2); /* other sources: the same factors */
    free(distance(m, &p, &run, &s));
    assert_int_equal(stat_number(s, "factor_reused"), 1);
    meshd_stats_free(s);
    p.time_factor = 2; /* another t: new factors, both kept */
    free(distance(m, &p, &run, &s));
    assert_int_equal(stat_number(s, "factor_reused"), 0);
    meshd_stats_free(s);
    meshd_cache_stats cs = meshd_cache_get_stats(cache);
    assert_int_equal(cs.entries, 2);
    assert_int_equal(cs.hits, 2);
    meshd_cache_drop_prefix(cache, "mesh-a|");
    assert_int_equal(meshd_cache_get_stats(cache).entries, 0);
    meshd_cache_free(cache);
    cache = meshd_cache_create(1000); /* smaller than any factor */
    run.cache = cache;
    free(distance(m, &p, &run, NULL));
    free(distance(m, &p, &run, &s));
    assert_int_equal(stat_number(s, "factor_reused"), 0);
    assert_int_equal(meshd_cache_get_stats(cache).entries, 0);
    meshd_stats_free(s);
    meshd_cache_free(cache);
    free(ref), free(d1), free(d2);
    meshd_mesh_free(m);
}

/* On the real meshes: every vertex reached (they are connected), |grad d| close to 1 (the
 * eikonal equation) on the faces away from the source, and d not under the straight-line
 * distance beyond the method's error (measured at worst: 3.9 % under it on the bunny,
 * 7.8 % on fandisk, whose long thin triangles make h a poor scale; 0.06 % of the
 * vertices 3 % under it on the bunny, 2 % on fandisk). */
static void test_real_meshes(void **state)
{
    (void)state;
    const char *names[] = {"stanford-bunny.obj", "fandisk.obj", "camelhead.obj"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        meshd_mesh *m = read_shared_mesh(names[i]);
        if (!m) continue;
        double src[] = {0};
        meshd_geodesic_params p = from(src, 1);
        meshd_stats *s;
        double *d = distance(m, &p, NULL, &s);
        double gsum = 0, asum = 0, dmax = stat_number(s, "max_distance");
        size_t below = 0;
        double ratio = INFINITY;
        for (size_t f = 0; f < m->face_count; f++) {
            const int32_t *t = m->faces + 3 * f;
            const double *a = m->positions + 3 * t[0], *b = m->positions + 3 * t[1], *c = m->positions + 3 * t[2];
            if (d[t[0]] < 0.1 * dmax) continue;
            double e1[3], e2[3], n[3];
            meshd_sub3(e1, b, a), meshd_sub3(e2, c, a), meshd_cross3(n, e1, e2);
            double area2 = sqrt(meshd_dot3(n, n));
            if (!(area2 > 0)) continue;
            /* grad d = ((d1 - d0) (n x e2) + (d2 - d0) (e1 x n)) / |n|^2 */
            double g[3], u[3], w[3];
            meshd_cross3(u, n, e2), meshd_cross3(w, e1, n);
            for (int k = 0; k < 3; k++)
                g[k] = ((d[t[1]] - d[t[0]]) * u[k] + (d[t[2]] - d[t[0]]) * w[k]) / (area2 * area2);
            gsum += 0.5 * area2 * sqrt(meshd_dot3(g, g));
            asum += 0.5 * area2;
        }
        for (size_t v = 0; v < m->vertex_count; v++) {
            double e = meshd_dist3(m->positions + 3 * v, m->positions);
            if (e > 0.05 * dmax && d[v] < 0.97 * e) below++;
            if (e > 0.05 * dmax) ratio = fmin(ratio, d[v] / e);
        }
        print_message("%s: max distance %.4g, mean |grad d| %.4f, %zu vertices under 0.97 of the straight line (least ratio %.4f)\n",
                      names[i], dmax, gsum / asum, below, ratio);
        assert_int_equal(stat_number(s, "unreachable_vertices"), 0);
        assert_near(gsum / asum, 1, 0.05);
        assert_true(below < m->vertex_count / 20);
        assert_true(ratio > 0.88);
        free(d);
        meshd_stats_free(s);
        meshd_mesh_free(m);
    }
}

static void test_allocation_failures(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_join(meshd_shape_sphere(1, 1, NULL), mesh_three_on_edge(), 3);
    double src[] = {0, 43};
    meshd_geodesic_params p = from(src, 2);
    p.boundary = MESHD_GEODESIC_AVERAGE;
    long n = assert_op_survives_allocation_failures(&meshd_op_geodesic, m, &p, 100000);
    print_message("geodesic: %ld allocations\n", n);
    assert_true(n > 10);
    meshd_mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere_great_circle_distance),
        cmocka_unit_test(test_plane_euclidean_distance),
        cmocka_unit_test(test_components_and_laplacians),
        cmocka_unit_test(test_messy_input),
        cmocka_unit_test(test_source_points_snap),
        cmocka_unit_test(test_parameter_errors),
        cmocka_unit_test(test_factors_reused_from_cache),
        cmocka_unit_test(test_real_meshes),
        cmocka_unit_test(test_allocation_failures),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
