/* Unit tests of engine/algo/smooth_lmo.c (Laplacian mesh optimization, the "lmo" method
 * of smooth): smoothing a noisy sphere, triangle-shape optimization on a jittered torus,
 * fixed vertices, curvature-weighted positions, cancel, allocation failures, degenerate
 * faces.
 *
 * MESHD_LMO_TIMING=N times N lmo solves on ../shared/meshes/stanford-bunny.obj and
 * prints the median. */
#include "testutil.h"

#include <stdatomic.h>
#include <string.h>

#include "alloc.h"
#include "halfedge.h"
#include "io/obj.h"
#include "shapes.h"
#include "algo/smooth.h"
#include "algo/smooth_lmo.h"

typedef struct lmo_case {
    const meshd_mesh *mesh;
    double *x;
    bool *fixed;
    meshd_smooth_state s;
} lmo_case;

static void case_init(lmo_case *c, const meshd_mesh *m, const double *x, bool *fixed)
{
    c->mesh = m;
    c->x = malloc(3 * m->vertex_count * sizeof *c->x);
    assert_non_null(c->x);
    memcpy(c->x, x ? x : m->positions, 3 * m->vertex_count * sizeof *c->x);
    c->fixed = fixed;
    memset(&c->s, 0, sizeof c->s);
    c->s.mesh = m;
    c->s.x = c->x;
    c->s.fixed = fixed;
    c->s.mean_edge = meshd_mesh_mean_edge_length(m);
}

static void case_free(lmo_case *c)
{
    free(c->x);
}

static meshd_smooth_params lmo_params(meshd_lmo_mode mode, meshd_laplacian_weights w,
                                      unsigned iterations)
{
    meshd_smooth_params p;
    meshd_smooth_params_init(&p);
    p.method = MESHD_SMOOTH_LMO;
    p.lmo_mode = mode;
    p.weights = w;
    p.iterations = iterations;
    return p;
}

static void lmo_ok(lmo_case *c, const meshd_smooth_params *p)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_status st = meshd_smooth_lmo(&c->s, p, &run);
    if (st) fail_msg("lmo failed (%s): %s", meshd_status_name(st), run.message);
}

static void assert_all_finite(const double *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) fail_msg("coordinate %zu of vertex %zu is not finite", i % 3, i / 3);
}

static double radius_stddev(const double *x, size_t nv)
{
    double sum = 0, sum2 = 0;
    for (size_t v = 0; v < nv; v++) {
        double r = sqrt(x[3 * v] * x[3 * v] + x[3 * v + 1] * x[3 * v + 1] + x[3 * v + 2] * x[3 * v + 2]);
        sum += r;
        sum2 += r * r;
    }
    double mean = sum / (double)nv;
    return sqrt(fmax(sum2 / (double)nv - mean * mean, 0));
}

/* The sphere of radius 1 with radial noise of +-2% (fixed seed), in x. */
static void noisy_sphere(const meshd_mesh *m, double *x, uint64_t seed)
{
    for (size_t v = 0; v < m->vertex_count; v++) {
        double f = 1 + 0.02 * (2 * meshd_shape_random(&seed) - 1);
        for (int c = 0; c < 3; c++) x[3 * v + c] = m->positions[3 * v + c] * f;
    }
}

static void test_smooth_mode_denoises_sphere_and_keeps_volume(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_sphere(1, 4, NULL);
    assert_non_null(m);
    double *noisy = malloc(3 * m->vertex_count * sizeof *noisy);
    assert_non_null(noisy);
    noisy_sphere(m, noisy, 42);
    double sd0 = radius_stddev(noisy, m->vertex_count);
    double vol0 = meshd_mesh_volume(m, noisy);
    for (int w = 0; w < 2; w++) {
        lmo_case c;
        case_init(&c, m, noisy, NULL);
        meshd_stats *stats = meshd_stats_create(NULL);
        c.s.stats = stats;
        meshd_smooth_params p =
            lmo_params(MESHD_LMO_SMOOTH, w ? MESHD_WEIGHTS_COTAN : MESHD_WEIGHTS_UNIFORM, 3);
        lmo_ok(&c, &p);
        double sd = radius_stddev(c.x, m->vertex_count);
        double vol = meshd_mesh_volume(m, c.x);
        print_message("smooth mode (%s): radius std-dev %.5f -> %.5f (%.1fx), volume %+.3f%%\n",
                      w ? "cotan" : "uniform", sd0, sd, sd0 / sd, 100 * (vol / vol0 - 1));
        assert_true(sd < sd0 / 2);
        assert_near(vol / vol0, 1, 0.03);
        assert_int_equal(c.s.iterations_run, 3);
        assert_true(c.s.solver_time > 0);
        assert_non_null(meshd_stats_get(stats, "time_assemble_s"));
        assert_non_null(meshd_stats_get(stats, "time_factorize_s"));
        assert_non_null(meshd_stats_get(stats, "time_solve_s"));
        meshd_stats_free(stats);
        case_free(&c);
    }
    free(noisy);
    meshd_mesh_free(m);
}

/* Smallest corner angle (degrees) over the faces, and the share of corners below 30°. */
static void angle_stats(const meshd_mesh *m, const double *x, double *min_deg, double *below30)
{
    double mn = 180;
    size_t below = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        const int32_t *t = m->faces + 3 * f;
        for (int k = 0; k < 3; k++) {
            const double *a = x + 3 * t[k], *b = x + 3 * t[(k + 1) % 3], *c = x + 3 * t[(k + 2) % 3];
            double u[3], v[3], dot = 0, uu = 0, vv = 0;
            for (int i = 0; i < 3; i++) {
                u[i] = b[i] - a[i];
                v[i] = c[i] - a[i];
                dot += u[i] * v[i];
                uu += u[i] * u[i];
                vv += v[i] * v[i];
            }
            double ang = acos(fmax(-1, fmin(1, dot / sqrt(uu * vv)))) * 180 / M_PI;
            if (ang < mn) mn = ang;
            below += ang < 30;
        }
    }
    *min_deg = mn;
    *below30 = (double)below / (double)(3 * m->face_count);
}

static double torus_distance(const double *p, double R, double r)
{
    double q = sqrt(p[0] * p[0] + p[1] * p[1]) - R;
    return fabs(sqrt(q * q + p[2] * p[2]) - r);
}

static void test_shape_mode_raises_min_angle_and_stays_on_torus(void **state)
{
    (void)state;
    const double R = 1, r = 0.4;
    meshd_mesh *m = meshd_shape_torus(R, r, 64, 32, 0.4, true, 7, NULL);
    assert_non_null(m);
    lmo_case c;
    case_init(&c, m, NULL, NULL);
    double min0, below0, min1, below1;
    angle_stats(m, m->positions, &min0, &below0);
    /* one solve, as in the paper (W_L = W_P = 1): measured min angle 13.2 -> 20.3 degrees,
     * angles below 30 degrees 8.6% -> 2.7%, max move 0.32 and max distance to the torus 0.018
     * mean edges. Repeated solves improve the angles a little more but drift off the surface
     * (0.06 mean edges after 5, 0.11 after 10). */
    meshd_smooth_params p = lmo_params(MESHD_LMO_SHAPE, MESHD_WEIGHTS_COTAN, 1);
    lmo_ok(&c, &p);
    angle_stats(m, c.x, &min1, &below1);
    double maxmove = 0, maxdist = 0;
    for (size_t v = 0; v < m->vertex_count; v++) {
        double d2 = 0;
        for (int k = 0; k < 3; k++)
            d2 += (c.x[3 * v + k] - m->positions[3 * v + k]) * (c.x[3 * v + k] - m->positions[3 * v + k]);
        maxmove = fmax(maxmove, sqrt(d2));
        maxdist = fmax(maxdist, torus_distance(c.x + 3 * v, R, r));
    }
    print_message("shape mode: min angle %.2f -> %.2f deg, angles < 30 deg %.1f%% -> %.1f%%, "
                  "max move %.3f mean edges, max distance to the torus %.2e (%.3f mean edges)\n",
                  min0, min1, 100 * below0, 100 * below1, maxmove / c.s.mean_edge, maxdist,
                  maxdist / c.s.mean_edge);
    assert_true(min1 > min0 + 5);
    assert_true(below1 < below0 / 2);
    assert_true(maxmove < 0.5 * c.s.mean_edge);
    assert_true(maxdist < 0.03 * c.s.mean_edge);
    case_free(&c);
    meshd_mesh_free(m);
}

static void test_fixed_boundary_vertices_stay_exactly(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_grid(16, NULL);
    assert_non_null(m);
    uint64_t seed = 3;
    double *noisy = malloc(3 * m->vertex_count * sizeof *noisy);
    assert_non_null(noisy);
    memcpy(noisy, m->positions, 3 * m->vertex_count * sizeof *noisy);
    for (size_t v = 0; v < m->vertex_count; v++)
        noisy[3 * v + 2] = 0.02 * (2 * meshd_shape_random(&seed) - 1);
    size_t nb;
    bool *fixed = boundary_flags(m, &nb);
    assert_int_equal(nb, 4 * 16);
    for (int mode = 0; mode < 2; mode++) {
        lmo_case c;
        case_init(&c, m, noisy, fixed);
        meshd_smooth_params p =
            lmo_params(mode ? MESHD_LMO_SHAPE : MESHD_LMO_SMOOTH, MESHD_WEIGHTS_COTAN, 3);
        lmo_ok(&c, &p);
        double rms0 = 0, rms1 = 0;
        for (size_t v = 0; v < m->vertex_count; v++) {
            if (fixed[v]) {
                for (int k = 0; k < 3; k++)
                    if (c.x[3 * v + k] != noisy[3 * v + k])
                        fail_msg("fixed vertex %zu moved (coordinate %d)", v, k);
            } else {
                rms0 += noisy[3 * v + 2] * noisy[3 * v + 2];
                rms1 += c.x[3 * v + 2] * c.x[3 * v + 2];
            }
        }
        if (mode == 0) assert_true(rms1 < rms0 / 4); /* and the interior got smoother */
        case_free(&c);
    }
    free(fixed);
    free(noisy);
    meshd_mesh_free(m);
}

static void test_all_fixed_changes_nothing(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_grid(4, NULL);
    assert_non_null(m);
    bool *fixed = malloc(m->vertex_count * sizeof *fixed);
    assert_non_null(fixed);
    for (size_t v = 0; v < m->vertex_count; v++) fixed[v] = true;
    lmo_case c;
    case_init(&c, m, NULL, fixed);
    meshd_smooth_params p = lmo_params(MESHD_LMO_SMOOTH, MESHD_WEIGHTS_UNIFORM, 2);
    lmo_ok(&c, &p);
    assert_memory_equal(c.x, m->positions, 3 * m->vertex_count * sizeof *c.x);
    case_free(&c);
    free(fixed);
    meshd_mesh_free(m);
}

/* A cube: the icosphere pushed out to |x|_inf = 1. Its edges and corners have large |H|. */
static meshd_mesh *cube(void)
{
    meshd_mesh *m = meshd_shape_sphere(1, 3, NULL);
    assert_non_null(m);
    for (size_t v = 0; v < m->vertex_count; v++) {
        double *p = m->positions + 3 * v;
        double s = fmax(fabs(p[0]), fmax(fabs(p[1]), fabs(p[2])));
        for (int k = 0; k < 3; k++) p[k] /= s;
    }
    return m;
}

static void test_curvature_weighting_keeps_cube_edges_better(void **state)
{
    (void)state;
    meshd_mesh *m = cube();
    double disp[2] = {0, 0};
    size_t count = 0;
    for (int w = 0; w < 2; w++) {
        lmo_case c;
        case_init(&c, m, NULL, NULL);
        meshd_smooth_params p = lmo_params(MESHD_LMO_SMOOTH, MESHD_WEIGHTS_COTAN, 3);
        p.position_weighting = w ? MESHD_POSITION_CURVATURE : MESHD_POSITION_CONSTANT;
        lmo_ok(&c, &p);
        count = 0;
        for (size_t v = 0; v < m->vertex_count; v++) {
            const double *q = m->positions + 3 * v;
            int near = (fabs(q[0]) > 0.95) + (fabs(q[1]) > 0.95) + (fabs(q[2]) > 0.95);
            if (near < 2) continue; /* only the vertices on or next to an edge of the cube */
            double d2 = 0;
            for (int k = 0; k < 3; k++) d2 += (c.x[3 * v + k] - q[k]) * (c.x[3 * v + k] - q[k]);
            disp[w] += sqrt(d2);
            count++;
        }
        case_free(&c);
    }
    assert_true(count > 20);
    print_message("cube edges (%zu vertices): mean displacement %.4f constant, %.4f curvature\n",
                  count, disp[0] / (double)count, disp[1] / (double)count);
    assert_true(disp[1] < 0.5 * disp[0]);
    meshd_mesh_free(m);
}

static void test_cancel_returns_canceled_and_leaves_positions(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_sphere(1, 2, NULL);
    assert_non_null(m);
    lmo_case c;
    case_init(&c, m, NULL, NULL);
    atomic_int flag = 1;
    meshd_run run;
    meshd_run_init(&run);
    run.cancel = &flag;
    meshd_smooth_params p = lmo_params(MESHD_LMO_SHAPE, MESHD_WEIGHTS_COTAN, 2);
    p.position_weighting = MESHD_POSITION_CURVATURE;
    assert_int_equal(meshd_smooth_lmo(&c.s, &p, &run), MESHD_E_CANCELED);
    assert_int_equal(run.status, MESHD_E_CANCELED);
    assert_memory_equal(c.x, m->positions, 3 * m->vertex_count * sizeof *c.x);
    case_free(&c);
    meshd_mesh_free(m);
}

static void test_bad_weights_are_param_errors(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_sphere(1, 1, NULL);
    assert_non_null(m);
    meshd_smooth_params p = lmo_params(MESHD_LMO_SMOOTH, MESHD_WEIGHTS_UNIFORM, 1);
    p.position_weight = -1;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *out = NULL;
    assert_int_equal(meshd_smooth(m, &p, &out, NULL, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "position_weight");
    p.position_weight = 1;
    p.smoothness_weight = NAN;
    meshd_run_init(&run);
    assert_int_equal(meshd_smooth(m, &p, &out, NULL, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "smoothness_weight");
    assert_null(out);
    meshd_mesh_free(m);
}

static void test_allocation_failures_return_nomem_without_leaks(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_sphere(1, 1, NULL);
    assert_non_null(m);
    for (int mode = 0; mode < 2; mode++) {
        long n;
        for (n = 0; n < 20000; n++) {
            lmo_case c;
            case_init(&c, m, NULL, NULL);
            meshd_stats *stats = meshd_stats_create(NULL);
            assert_non_null(stats);
            c.s.stats = stats;
            meshd_smooth_params p =
                lmo_params(mode ? MESHD_LMO_SHAPE : MESHD_LMO_SMOOTH, MESHD_WEIGHTS_COTAN, 2);
            p.position_weighting = mode ? MESHD_POSITION_CURVATURE : MESHD_POSITION_CONSTANT;
            meshd_run run;
            meshd_run_init(&run);
            meshd_alloc_fail_at(n);
            meshd_status st = meshd_smooth_lmo(&c.s, &p, &run);
            meshd_alloc_fail_at(-1);
            bool ok = st == MESHD_OK;
            if (!ok) {
                if (st != MESHD_E_NOMEM && st != MESHD_E_SOLVER)
                    fail_msg("allocation %ld failed: %s (%s)", n, meshd_status_name(st), run.message);
                assert_int_equal(run.status, st);
                assert_memory_equal(c.x, m->positions, 3 * m->vertex_count * sizeof *c.x);
                assert_int_equal(c.s.iterations_run, 0);
            }
            meshd_stats_free(stats);
            case_free(&c);
            if (ok) break;
        }
        print_message("mode %d: succeeded after %ld failed allocations\n", mode, n);
        assert_true(n > 5 && n < 20000);
    }
    meshd_mesh_free(m);
}

static void test_degenerate_triangles_give_finite_output(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_grid(6, NULL);
    assert_non_null(m);
    /* vertex 8 onto vertex 9 (zero-length edge), vertex 15 onto the segment 14-21 (zero-area
     * faces), and row 3 squeezed onto row 4 (a strip of zero-area faces) */
    double *x = m->positions;
    memcpy(x + 3 * 8, x + 3 * 9, 3 * sizeof *x);
    for (int k = 0; k < 3; k++) x[3 * 15 + k] = 0.5 * (x[3 * 14 + k] + x[3 * 21 + k]);
    for (int i = 0; i < 7; i++) x[3 * (21 + i) + 1] = x[3 * (28 + i) + 1];
    for (int mode = 0; mode < 2; mode++)
        for (int w = 0; w < 2; w++) {
            lmo_case c;
            case_init(&c, m, NULL, NULL);
            meshd_smooth_params p = lmo_params(mode ? MESHD_LMO_SHAPE : MESHD_LMO_SMOOTH,
                                               w ? MESHD_WEIGHTS_COTAN : MESHD_WEIGHTS_UNIFORM, 3);
            p.position_weighting = w ? MESHD_POSITION_CURVATURE : MESHD_POSITION_CONSTANT;
            lmo_ok(&c, &p);
            assert_all_finite(c.x, 3 * m->vertex_count);
            case_free(&c);
        }
    meshd_mesh_free(m);
}

/* Not a check: with MESHD_LMO_TIMING=N, the median of N lmo solves on the bunny. */
static void test_bunny_timing(void **state)
{
    (void)state;
    const char *env = getenv("MESHD_LMO_TIMING");
    meshd_mesh *m = env ? read_shared_mesh("stanford-bunny.obj") : NULL;
    if (!m) {
        skip();
        return;
    }
    int n = atoi(env);
    if (n < 1) n = 1;
    if (n > 50) n = 50;
    double t[4][50];
    static const char *keys[3] = {"time_assemble_s", "time_factorize_s", "time_solve_s"};
    for (int mode = 0; mode < 2; mode++) {
        for (int i = 0; i < n; i++) {
            lmo_case c;
            case_init(&c, m, NULL, NULL);
            meshd_stats *stats = meshd_stats_create(NULL);
            c.s.stats = stats;
            meshd_smooth_params p = lmo_params(mode ? MESHD_LMO_SHAPE : MESHD_LMO_SMOOTH,
                                               MESHD_WEIGHTS_COTAN, 1);
            double t0 = meshd_now();
            lmo_ok(&c, &p);
            t[0][i] = meshd_now() - t0;
            for (int k = 0; k < 3; k++) t[k + 1][i] = meshd_stats_get(stats, keys[k])->number;
            meshd_stats_free(stats);
            case_free(&c);
        }
        for (int k = 0; k < 4; k++) qsort(t[k], (size_t)n, sizeof *t[k], cmp_double);
        print_message("bunny (%zu vertices), lmo %s, 1 solve: median %.1f ms of %d "
                      "(assemble %.1f, factorize %.1f, solve %.1f)\n",
                      m->vertex_count, mode ? "shape" : "smooth", 1e3 * t[0][n / 2], n,
                      1e3 * t[1][n / 2], 1e3 * t[2][n / 2], 1e3 * t[3][n / 2]);
    }
    meshd_mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_smooth_mode_denoises_sphere_and_keeps_volume),
        cmocka_unit_test(test_shape_mode_raises_min_angle_and_stays_on_torus),
        cmocka_unit_test(test_fixed_boundary_vertices_stay_exactly),
        cmocka_unit_test(test_all_fixed_changes_nothing),
        cmocka_unit_test(test_curvature_weighting_keeps_cube_edges_better),
        cmocka_unit_test(test_cancel_returns_canceled_and_leaves_positions),
        cmocka_unit_test(test_bad_weights_are_param_errors),
        cmocka_unit_test(test_allocation_failures_return_nomem_without_leaks),
        cmocka_unit_test(test_degenerate_triangles_give_finite_output),
        cmocka_unit_test(test_bunny_timing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
