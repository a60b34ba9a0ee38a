/* Implicit fairing (engine/algo/smooth_implicit.c), driven through meshd_smooth_implicit
 * on a hand-built meshd_smooth_state: smoothing, volume, fixed vertices, stability,
 * cancel, allocation failures, degenerate triangles. */
#include "testutil.h"

#include <stdatomic.h>
#include <stdbool.h>
#include <string.h>

#include "alloc.h"
#include "halfedge.h"
#include "shapes.h"
#include "algo/smooth.h"
#include "algo/smooth_implicit.h"

/* The state of one method call: positions copied from m, the given fixed flags. */
typedef struct fixture {
    meshd_smooth_state s;
    meshd_stats *stats;
    meshd_run run;
} fixture;

static void fixture_init(fixture *f, const meshd_mesh *m, const bool *fixed)
{
    memset(f, 0, sizeof *f);
    f->s.mesh = m;
    f->s.x = malloc(3 * m->vertex_count * sizeof(double));
    memcpy(f->s.x, m->positions, 3 * m->vertex_count * sizeof(double));
    f->s.fixed = fixed;
    f->stats = meshd_stats_create(NULL);
    f->s.stats = f->stats;
    f->s.mean_edge = meshd_mesh_mean_edge_length(m);
    meshd_run_init(&f->run);
}

static void fixture_free(fixture *f)
{
    free(f->s.x);
    meshd_stats_free(f->stats);
}

static meshd_smooth_params implicit_params(meshd_laplacian_weights w, unsigned iterations,
                                           double time_step, bool preserve_volume)
{
    meshd_smooth_params p;
    meshd_smooth_params_init(&p);
    p.method = MESHD_SMOOTH_IMPLICIT;
    p.weights = w;
    p.iterations = iterations;
    p.time_step = time_step;
    p.preserve_volume = preserve_volume;
    return p;
}

/* Standard deviation of the distance to the vertex centroid, relative to its mean: the
 * noise, independent of the size (curvature flow also shrinks the sphere). */
static double radius_spread(size_t nv, const double *x)
{
    double c[3] = {0, 0, 0}, sum = 0, sq = 0;
    for (size_t v = 0; v < nv; v++)
        for (int k = 0; k < 3; k++) c[k] += x[3 * v + k] / (double)nv;
    for (size_t v = 0; v < nv; v++) {
        double d[3] = {x[3 * v] - c[0], x[3 * v + 1] - c[1], x[3 * v + 2] - c[2]};
        double r = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        sum += r, sq += r * r;
    }
    double mean = sum / (double)nv;
    return sqrt(fmax(sq / (double)nv - mean * mean, 0)) / mean;
}

static double volume_of(const meshd_mesh *m, const double *x)
{
    return meshd_mesh_volume(m, x);
}

static bool all_finite(size_t n, const double *x)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) return false;
    return true;
}

/* The n x n grid with z noise of +-amp on the interior vertices (the boundary stays flat,
 * so that the faired surface is the plane). */
static meshd_mesh *noisy_grid(unsigned n, double amp, const bool **fixed_out)
{
    meshd_mesh *m = meshd_shape_grid(n, NULL);
    bool *fixed = boundary_flags(m, NULL);
    uint64_t rng = 11;
    for (size_t v = 0; v < m->vertex_count; v++)
        if (!fixed[v]) m->positions[3 * v + 2] = amp * (2 * meshd_shape_random(&rng) - 1);
    *fixed_out = fixed;
    return m;
}

static double max_abs_z(size_t nv, const double *x)
{
    double z = 0;
    for (size_t v = 0; v < nv; v++) z = fmax(z, fabs(x[3 * v + 2]));
    return z;
}

static void test_cotan_fairing_removes_noise_from_a_sphere_and_keeps_its_volume(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_noisy_sphere(4, 0.02, 7);
    size_t nv = m->vertex_count;
    double spread0 = radius_spread(nv, m->positions), v0 = volume_of(m, m->positions);
    for (int keep = 0; keep < 2; keep++) {
        fixture f;
        fixture_init(&f, m, NULL);
        meshd_smooth_params p = implicit_params(MESHD_WEIGHTS_COTAN, 3, 2, keep);
        assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_OK);
        double spread = radius_spread(nv, f.s.x), v = volume_of(m, f.s.x);
        print_message("cotan %s: radius spread %.5f -> %.5f, volume %+.4f%%, solver %.3f ms\n",
                      keep ? "preserving volume" : "free", spread0, spread, 100 * (v - v0) / v0,
                      1e3 * f.s.solver_time);
        assert_int_equal(f.s.iterations_run, 3);
        assert_true(spread < spread0 / 3);
        if (keep) {
            assert_near(v, v0, 1e-3 * v0);
            const meshd_stat *e = meshd_stats_get(f.stats, "volume_preserved");
            assert_non_null(e);
            assert_string_equal(e->text, "yes");
        } else {
            assert_true(v < 0.9 * v0); /* curvature flow shrinks a sphere */
        }
        const char *keys[] = {"time_analyze_s", "time_factorize_s", "time_solve_s", "factor_nnz"};
        for (int k = 0; k < 4; k++) assert_non_null(meshd_stats_get(f.stats, keys[k]));
        assert_true(meshd_stats_get(f.stats, "factor_nnz")->number >= (double)nv);
        assert_true(f.s.solver_time > 0);
        fixture_free(&f);
    }
    meshd_mesh_free(m);
}

static void test_uniform_fairing_removes_noise_from_a_sphere(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_noisy_sphere(4, 0.02, 7);
    size_t nv = m->vertex_count;
    double spread0 = radius_spread(nv, m->positions), v0 = volume_of(m, m->positions);
    for (int keep = 0; keep < 2; keep++) {
        fixture f;
        fixture_init(&f, m, NULL);
        meshd_smooth_params p = implicit_params(MESHD_WEIGHTS_UNIFORM, 3, 1, keep);
        assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_OK);
        double spread = radius_spread(nv, f.s.x), v = volume_of(m, f.s.x);
        print_message("uniform %s: radius spread %.5f -> %.5f, volume %+.4f%%\n",
                      keep ? "preserving volume" : "free", spread0, spread, 100 * (v - v0) / v0);
        assert_true(spread < spread0 / 3);
        if (keep)
            assert_near(v, v0, 1e-3 * v0);
        else
            assert_true(v < v0);
        fixture_free(&f);
    }
    meshd_mesh_free(m);
}

static void test_fairing_flattens_a_noisy_grid_and_fixed_boundary_vertices_stay_exactly(void **state)
{
    (void)state;
    const bool *fixed;
    meshd_mesh *m = noisy_grid(16, 0.05, &fixed);
    size_t nv = m->vertex_count;
    double z0 = max_abs_z(nv, m->positions);
    for (int w = 0; w < 2; w++) {
        fixture f;
        fixture_init(&f, m, fixed);
        /* preserve_volume on an open mesh is skipped, and says so */
        meshd_smooth_params p = implicit_params(w ? MESHD_WEIGHTS_COTAN : MESHD_WEIGHTS_UNIFORM, 5, 5, true);
        assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_OK);
        double z = max_abs_z(nv, f.s.x);
        print_message("grid %s: max |z| %.5f -> %.5f\n", w ? "cotan" : "uniform", z0, z);
        assert_true(z < z0 / 5);
        size_t nfixed = 0;
        for (size_t v = 0; v < nv; v++)
            if (fixed[v]) {
                nfixed++;
                assert_memory_equal(f.s.x + 3 * v, m->positions + 3 * v, 3 * sizeof(double));
            }
        assert_int_equal(nfixed, 4 * 16);
        const meshd_stat *e = meshd_stats_get(f.stats, "volume_preserved");
        assert_non_null(e);
        assert_string_equal(e->text, "no (open mesh)");
        fixture_free(&f);
    }
    free((void *)fixed);
    meshd_mesh_free(m);
}

/* Backward Euler is unconditionally stable: one step of 10^4 mean edge lengths squared
 * contracts the sphere towards its centroid but stays finite. The explicit method with a
 * step that large diverges (lambda > 1 amplifies the highest frequencies every step; the
 * lead's test_smooth.c covers that side). */
static void test_a_huge_time_step_stays_finite(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_noisy_sphere(3, 0.02, 7);
    size_t nv = m->vertex_count;
    double r0 = cbrt(volume_of(m, m->positions));
    for (int w = 0; w < 2; w++)
        for (int keep = 0; keep < 2; keep++) {
            fixture f;
            fixture_init(&f, m, NULL);
            meshd_smooth_params p = implicit_params(w ? MESHD_WEIGHTS_COTAN : MESHD_WEIGHTS_UNIFORM, 1, 1e4, keep);
            assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_OK);
            assert_true(all_finite(3 * nv, f.s.x));
            double bound = 0;
            for (size_t i = 0; i < 3 * nv; i++) bound = fmax(bound, fabs(f.s.x[i]));
            assert_true(bound < 2 * r0); /* no blow-up: nothing moves far out */
            fixture_free(&f);
        }
    meshd_mesh_free(m);
}

static void test_a_set_cancel_flag_returns_canceled_and_leaves_the_positions(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_noisy_sphere(3, 0.02, 7);
    for (int w = 0; w < 2; w++) {
        fixture f;
        fixture_init(&f, m, NULL);
        atomic_int cancel = 1;
        f.run.cancel = &cancel;
        meshd_smooth_params p = implicit_params(w ? MESHD_WEIGHTS_COTAN : MESHD_WEIGHTS_UNIFORM, 3, 1, true);
        assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_E_CANCELED);
        assert_int_equal(f.run.status, MESHD_E_CANCELED);
        assert_int_equal(f.s.iterations_run, 0);
        assert_memory_equal(f.s.x, m->positions, 3 * m->vertex_count * sizeof(double));
        fixture_free(&f);
    }
    meshd_mesh_free(m);
}

/* Cancel after the first step (from the progress callback): x goes back to the input. */
static void cancel_in_second_step(void *user, double fraction, const char *stage)
{
    (void)fraction;
    atomic_int *cancel = user;
    if (strcmp(stage, "implicit fairing: solve") == 0 && ++cancel[1] == 2) atomic_store(&cancel[0], 1);
}

static void test_a_cancel_in_a_later_step_restores_the_input_positions(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_noisy_sphere(3, 0.02, 7);
    fixture f;
    fixture_init(&f, m, NULL);
    atomic_int flags[2] = {0, 0};
    f.run.cancel = &flags[0];
    f.run.progress = cancel_in_second_step;
    f.run.progress_user = flags;
    meshd_smooth_params p = implicit_params(MESHD_WEIGHTS_COTAN, 3, 1, false);
    assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_E_CANCELED);
    assert_memory_equal(f.s.x, m->positions, 3 * m->vertex_count * sizeof(double));
    assert_int_equal(f.s.iterations_run, 0);
    fixture_free(&f);
    meshd_mesh_free(m);
}

static void test_progress_grows_steadily_within_the_callers_stage(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_noisy_sphere(2, 0.02, 7);
    fixture f;
    fixture_init(&f, m, NULL);
    meshd_run_stage(&f.run, "smooth", 0.2, 0.9);
    progress_log pr = {0};
    f.run.progress = progress_record;
    f.run.progress_user = &pr;
    meshd_smooth_params p = implicit_params(MESHD_WEIGHTS_COTAN, 4, 1, false);
    assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_OK);
    /* never back, and within the caller's stage [0.2, 0.9] from the first report to the last */
    assert_false(pr.backwards);
    assert_true(pr.first >= 0.2 - 1e-12);
    assert_true(pr.calls >= 4 * 3); /* several reports per step */
    assert_near(pr.last, 0.9, 1e-12);
    /* the caller's stage is left as it was */
    assert_string_equal(f.run.stage, "smooth");
    assert_near(f.run.stage_lo, 0.2, 0);
    assert_near(f.run.stage_hi, 0.9, 0);
    fixture_free(&f);
    meshd_mesh_free(m);
}

static void test_every_allocation_failure_is_reported_without_leaks(void **state)
{
    (void)state;
    const bool *fixed;
    meshd_mesh *sphere = mesh_noisy_sphere(1, 0.02, 7), *grid = noisy_grid(4, 0.05, &fixed);
    for (int c = 0; c < 3; c++) {
        /* cotan with volume on a closed mesh; uniform and cotan with a fixed boundary */
        const meshd_mesh *m = c == 0 ? sphere : grid;
        meshd_laplacian_weights w = c == 1 ? MESHD_WEIGHTS_UNIFORM : MESHD_WEIGHTS_COTAN;
        meshd_smooth_params p = implicit_params(w, 2, 1, true);
        long n;
        for (n = 0; n < 100000; n++) {
            fixture f;
            fixture_init(&f, m, c ? fixed : NULL);
            meshd_alloc_fail_at(n);
            meshd_status st = meshd_smooth_implicit(&f.s, &p, &f.run);
            meshd_alloc_fail_at(-1);
            if (st == MESHD_OK) {
                assert_true(all_finite(3 * m->vertex_count, f.s.x));
                fixture_free(&f);
                break;
            }
            if (st != MESHD_E_NOMEM && st != MESHD_E_SOLVER)
                fail_msg("allocation %ld failing gave %s: %s", n, meshd_status_name(st), f.run.message);
            assert_int_equal(f.run.status, st);
            assert_memory_equal(f.s.x, m->positions, 3 * m->vertex_count * sizeof(double));
            fixture_free(&f);
        }
        print_message("case %d: succeeded once %ld allocations could succeed\n", c, n);
        assert_true(n > 5 && n < 100000);
    }
    free((void *)fixed);
    meshd_mesh_free(sphere);
    meshd_mesh_free(grid);
}

/* Two coincident vertices (a collapsed interior edge) make two zero-area triangles: their
 * cotangents are guarded to 0 and their areas are 0, the system stays positive definite. */
static void test_coincident_vertices_give_finite_output(void **state)
{
    (void)state;
    const bool *boundary;
    meshd_mesh *m = noisy_grid(8, 0.05, &boundary);
    size_t v = 4 * 9 + 4; /* interior vertex (4, 4), onto its neighbour (5, 4) */
    memcpy(m->positions + 3 * v, m->positions + 3 * (v + 1), 3 * sizeof(double));
    for (int w = 0; w < 2; w++)
        for (int fix = 0; fix < 2; fix++) {
            fixture f;
            fixture_init(&f, m, fix ? boundary : NULL);
            meshd_smooth_params p = implicit_params(w ? MESHD_WEIGHTS_COTAN : MESHD_WEIGHTS_UNIFORM, 3, 2, false);
            meshd_status st = meshd_smooth_implicit(&f.s, &p, &f.run);
            if (st) fail_msg("%s", f.run.message);
            assert_true(all_finite(3 * m->vertex_count, f.s.x));
            fixture_free(&f);
        }
    free((void *)boundary);
    meshd_mesh_free(m);
}

static void test_all_vertices_fixed_or_no_iterations_change_nothing(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_noisy_sphere(2, 0.02, 7);
    bool *all = malloc(m->vertex_count);
    memset(all, 1, m->vertex_count);
    for (int c = 0; c < 2; c++) {
        fixture f;
        fixture_init(&f, m, c ? NULL : all);
        meshd_smooth_params p = implicit_params(MESHD_WEIGHTS_COTAN, c ? 0 : 3, 1, true);
        assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_OK);
        assert_memory_equal(f.s.x, m->positions, 3 * m->vertex_count * sizeof(double));
        assert_int_equal(f.s.iterations_run, 0);
        fixture_free(&f);
    }
    free(all);
    meshd_mesh_free(m);
}

/* The robust operator smooths like the cotan one where both work: on the noisy sphere it
 * removes the noise as well and, with preserve_volume, keeps the volume. */
static void test_robust_fairing_removes_noise_like_cotan(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_noisy_sphere(4, 0.02, 7);
    size_t nv = m->vertex_count;
    double spread0 = radius_spread(nv, m->positions), v0 = volume_of(m, m->positions), spread[2];
    for (int w = 0; w < 2; w++) {
        fixture f;
        fixture_init(&f, m, NULL);
        meshd_smooth_params p = implicit_params(w ? MESHD_WEIGHTS_ROBUST : MESHD_WEIGHTS_COTAN, 3, 2, true);
        assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_OK);
        spread[w] = radius_spread(nv, f.s.x);
        assert_near(volume_of(m, f.s.x), v0, 1e-3 * v0);
        const meshd_stat *e = meshd_stats_get(f.stats, "laplacian");
        assert_non_null(e);
        assert_string_equal(e->text, w ? "robust" : "cotan");
        fixture_free(&f);
    }
    print_message("radius spread %.5f -> cotan %.5f, robust %.5f\n", spread0, spread[0], spread[1]);
    assert_true(spread[1] < spread0 / 3);
    assert_near(spread[1], spread[0], 0.2 * spread[0]);
    meshd_mesh_free(m);
}

/* A jittered grid with a free boundary under large steps: the cotan system stops being
 * positive definite (obtuse slivers), then the mesh collapses toward a point; the steps go
 * on with the robust operator, then with the input's, all finite, and the stats say so. */
static void test_fairing_copes_when_the_cotan_system_degenerates(void **state)
{
    (void)state;
    unsigned n = 20;
    meshd_mesh *m = meshd_shape_grid(n + 1, NULL);
    uint64_t rng = 3;
    bool *boundary = boundary_flags(m, NULL);
    for (size_t v = 0; v < m->vertex_count; v++) {
        if (boundary[v]) continue;
        for (int c = 0; c < 2; c++) m->positions[3 * v + c] += 0.9 / n * (meshd_shape_random(&rng) - 0.5);
        m->positions[3 * v + 2] = 0.04 * (meshd_shape_random(&rng) - 0.5);
    }
    free(boundary);
    fixture f;
    fixture_init(&f, m, NULL);
    meshd_smooth_params p = implicit_params(MESHD_WEIGHTS_COTAN, 10, 10, false);
    assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_OK);
    assert_int_equal(f.s.iterations_run, 10);
    assert_true(all_finite(3 * m->vertex_count, f.s.x));
    const meshd_stat *e = meshd_stats_get(f.stats, "laplacian");
    assert_non_null(e);
    print_message("laplacian: %s\n", e->text);
    assert_non_null(strstr(e->text, "robust from step"));
    fixture_free(&f);
    meshd_mesh_free(m);
}

/* Non-manifold fins (four triangles on one edge): cotan and robust fairing both run and
 * stay finite. */
static void test_fairing_runs_on_a_nonmanifold_fin(void **state)
{
    (void)state;
    static const double pos[] = {0, 0, 0, 0, 0, 1, 1, 0, 0.5, -1, 0, 0.5, 0, 1, 0.5, 0, -1, 0.5};
    static const int32_t faces[] = {0, 1, 2, 1, 0, 3, 0, 1, 4, 1, 0, 5};
    meshd_mesh *m = mesh_of(6, pos, 4, faces);
    for (int w = 0; w < 2; w++) {
        fixture f;
        fixture_init(&f, m, NULL);
        meshd_smooth_params p = implicit_params(w ? MESHD_WEIGHTS_ROBUST : MESHD_WEIGHTS_COTAN, 3, 1, false);
        assert_int_equal(meshd_smooth_implicit(&f.s, &p, &f.run), MESHD_OK);
        assert_true(all_finite(3 * m->vertex_count, f.s.x));
        fixture_free(&f);
    }
    meshd_mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cotan_fairing_removes_noise_from_a_sphere_and_keeps_its_volume),
        cmocka_unit_test(test_uniform_fairing_removes_noise_from_a_sphere),
        cmocka_unit_test(test_fairing_flattens_a_noisy_grid_and_fixed_boundary_vertices_stay_exactly),
        cmocka_unit_test(test_a_huge_time_step_stays_finite),
        cmocka_unit_test(test_a_set_cancel_flag_returns_canceled_and_leaves_the_positions),
        cmocka_unit_test(test_a_cancel_in_a_later_step_restores_the_input_positions),
        cmocka_unit_test(test_progress_grows_steadily_within_the_callers_stage),
        cmocka_unit_test(test_every_allocation_failure_is_reported_without_leaks),
        cmocka_unit_test(test_coincident_vertices_give_finite_output),
        cmocka_unit_test(test_all_vertices_fixed_or_no_iterations_change_nothing),
        cmocka_unit_test(test_robust_fairing_removes_noise_like_cotan),
        cmocka_unit_test(test_fairing_copes_when_the_cotan_system_degenerates),
        cmocka_unit_test(test_fairing_runs_on_a_nonmanifold_fin),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
