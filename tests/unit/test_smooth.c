/* The smooth operation: explicit Laplacian and Taubin steps, and what every method shares
 * (fixed boundary, displacement field, stats, parameter checks, cancel, allocation). */
#include "testutil.h"

#include <string.h>

#include "alloc.h"
#include "shapes.h"
#include "algo/smooth.h"

/* Standard deviation of |x| over the vertices, relative to the mean. */
static double radius_spread(const meshd_mesh *m, double *mean_out)
{
    double sum = 0, sq = 0;
    for (size_t v = 0; v < m->vertex_count; v++) {
        const double *p = m->positions + 3 * v;
        double r = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        sum += r, sq += r * r;
    }
    double n = (double)m->vertex_count, mean = sum / n;
    if (mean_out) *mean_out = mean;
    return sqrt(fmax(sq / n - mean * mean, 0)) / mean;
}

static meshd_mesh *smooth(const meshd_mesh *in, const meshd_smooth_params *p, meshd_stats **stats)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_stats *s = meshd_stats_create(NULL);
    meshd_mesh *out = NULL;
    if (meshd_smooth(in, p, &out, s, &run)) fail_msg("smooth failed: %s", run.message);
    if (stats)
        *stats = s;
    else
        meshd_stats_free(s);
    return out;
}

/* Ten explicit iterations on a noisy sphere, both weights: the noise falls by a factor,
 * the volume changes within bounds (plain Laplacian shrinks, Taubin barely), and Taubin
 * reports its mu. One case per method, run as its own test (the state is the case). */
typedef struct explicit_case {
    const char *name;
    meshd_smooth_method method;
    double spread_factor;   /* the radius spread falls below before / spread_factor */
    double dv_lo, dv_hi;    /* volume_change_relative strictly between these */
    double mu;              /* the stat "mu" reported, NAN: not checked */
} explicit_case;

static const explicit_case explicit_cases[] = {
    {"laplacian", MESHD_SMOOTH_LAPLACIAN, 4, -INFINITY, -0.01, NAN}, /* it shrinks */
    /* within 2 % where plain Laplacian loses more */
    {"taubin", MESHD_SMOOTH_TAUBIN, 2.5, -0.02, 0.02, 1.0 / (0.1 - 2.0)},
};

static void test_explicit_smoothing_of_a_noisy_sphere(void **state)
{
    const explicit_case *c = *state;
    meshd_mesh *in = mesh_noisy_sphere(4, 0.02, 42);
    double before = radius_spread(in, NULL);
    for (int w = 0; w < 2; w++) {
        meshd_smooth_params p;
        meshd_smooth_params_init(&p);
        p.method = c->method;
        p.weights = w;
        p.iterations = 10;
        meshd_stats *s;
        meshd_mesh *out = smooth(in, &p, &s);
        double after = radius_spread(out, NULL);
        double dv = stat_number(s, "volume_change_relative");
        const char *weights = w ? "cotan" : "uniform";
        print_message("%s %s: radius spread %.4f -> %.4f, volume %+.3f%%\n", c->name, weights,
                      before, after, 100 * dv);
        if (!(after < before / c->spread_factor))
            fail_msg("%s %s: radius spread %.4f -> %.4f, not below 1/%g of it", c->name,
                     weights, before, after, c->spread_factor);
        if (!(dv > c->dv_lo && dv < c->dv_hi))
            fail_msg("%s %s: volume change %g outside (%g, %g)", c->name, weights, dv, c->dv_lo,
                     c->dv_hi);
        if (!isnan(c->mu)) assert_near(stat_number(s, "mu"), c->mu, 1e-12);
        meshd_stats_free(s);
        meshd_mesh_free(out);
    }
    meshd_mesh_free(in);
}

static void test_fixed_boundary_stays_and_noisy_plane_flattens(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_grid(20, NULL);
    uint64_t rng = 7;
    double zmax = 0;
    for (size_t v = 0; v < in->vertex_count; v++) {
        double x = in->positions[3 * v], y = in->positions[3 * v + 1];
        if (x > 0 && x < 1 && y > 0 && y < 1) in->positions[3 * v + 2] = 0.01 * (2 * meshd_shape_random(&rng) - 1);
        zmax = fmax(zmax, fabs(in->positions[3 * v + 2]));
    }
    for (int method = MESHD_SMOOTH_LAPLACIAN; method <= MESHD_SMOOTH_TAUBIN; method++) {
        meshd_smooth_params p;
        meshd_smooth_params_init(&p);
        p.method = method;
        p.iterations = 30;
        meshd_mesh *out = smooth(in, &p, NULL);
        const meshd_field *d = meshd_mesh_field(out, false, "displacement");
        assert_non_null(d);
        double after = 0;
        for (size_t v = 0; v < out->vertex_count; v++) {
            double x = in->positions[3 * v], y = in->positions[3 * v + 1];
            bool rim = x == 0 || x == 1 || y == 0 || y == 1;
            if (rim) /* boundary vertices do not move at all */
                for (int k = 0; k < 3; k++) assert_true(out->positions[3 * v + k] == in->positions[3 * v + k]);
            after = fmax(after, fabs(out->positions[3 * v + 2]));
            for (int k = 0; k < 3; k++)
                assert_near(d->data[3 * v + k], out->positions[3 * v + k] - in->positions[3 * v + k], 0);
        }
        print_message("%s: max |z| %.4f -> %.4f\n", method ? "taubin" : "laplacian", zmax, after);
        /* Taubin passes low frequencies by design: it flattens less in the max norm (on
         * this grid of right triangles the normalized cotan weights drop the diagonals,
         * cot 90 = 0: a 4-neighbour stencil) */
        assert_true(after < zmax / (method == MESHD_SMOOTH_TAUBIN ? 1.8 : 5));
        meshd_mesh_free(out);
    }
    meshd_mesh_free(in);
}

static void test_explicit_steps_blow_up_where_the_implicit_step_is_stable(void **state)
{
    (void)state;
    /* explicit cotan steps are only conditionally stable: on needle triangles a factor
     * that is fine on a regular mesh overshoots; the run must end in a clear error, never
     * with NaN in the output */
    meshd_mesh *in = meshd_shape_torus(1, 0.4, 48, 24, 0.38, true, 11, NULL);
    meshd_smooth_params p;
    meshd_smooth_params_init(&p);
    p.method = MESHD_SMOOTH_LAPLACIAN;
    p.lambda = 1;
    p.iterations = 10000;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *out = NULL;
    meshd_status st = meshd_smooth(in, &p, &out, NULL, &run);
    if (st == MESHD_OK) {
        for (size_t i = 0; i < 3 * out->vertex_count; i++) assert_true(isfinite(out->positions[i]));
        meshd_mesh_free(out);
    } else {
        assert_int_equal(st, MESHD_E_SOLVER);
        assert_non_null(strstr(run.message, "implicit"));
    }
    meshd_mesh_free(in);
}

/* Explicit cotan steps stay stable where triangles are much smaller than the mean (spot's
 * horns): with a global area-normalized step they blew up (8.9 % of the diagonal after 20
 * Taubin pairs, against 1.1 % for the umbrella). */
static void test_explicit_cotan_is_stable_on_small_triangles(void **state)
{
    (void)state;
    meshd_mesh *in = read_shared_mesh("spot.obj");
    if (!in) return;
    for (int method = MESHD_SMOOTH_LAPLACIAN; method <= MESHD_SMOOTH_TAUBIN; method++) {
        double got[2];
        for (int w = 0; w < 2; w++) {
            meshd_smooth_params p;
            meshd_smooth_params_init(&p);
            p.method = method;
            p.weights = w;
            p.iterations = 20;
            meshd_stats *s;
            meshd_mesh *out = smooth(in, &p, &s);
            got[w] = stat_number(s, "displacement_max_relative");
            meshd_stats_free(s);
            meshd_mesh_free(out);
        }
        print_message("%s: max displacement uniform %.4f, cotan %.4f\n",
                      method ? "taubin" : "laplacian", got[0], got[1]);
        assert_true(got[1] <= got[0]); /* cotan moves no more than the umbrella */
    }
    meshd_mesh_free(in);
}

static void test_taubin_rejects_mu_not_below_minus_lambda(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 1, NULL);
    meshd_smooth_params p;
    meshd_smooth_params_init(&p);
    p.method = MESHD_SMOOTH_TAUBIN;
    p.mu = -0.3; /* lambda 0.5 */
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *out = (meshd_mesh *)0x1;
    assert_int_equal(meshd_smooth(in, &p, &out, NULL, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "mu");
    assert_ptr_equal(out, (meshd_mesh *)0x1);
    meshd_mesh_free(in);
}

static void test_defaults_come_from_the_table(void **state)
{
    (void)state;
    meshd_smooth_params p;
    meshd_smooth_params_init(&p);
    assert_int_equal(p.method, MESHD_SMOOTH_IMPLICIT);
    assert_int_equal(p.weights, MESHD_WEIGHTS_COTAN);
    assert_true(p.fix_boundary && p.preserve_volume);
    assert_near(p.lambda, 0.5, 0);
    assert_near(p.pass_band, 0.1, 0);
}

static void test_cancel_stops_between_iterations(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 3, NULL);
    meshd_smooth_params p;
    meshd_smooth_params_init(&p);
    p.method = MESHD_SMOOTH_TAUBIN;
    p.iterations = 1000;
    atomic_int cancel = 1;
    meshd_run run;
    meshd_run_init(&run);
    run.cancel = &cancel;
    meshd_mesh *out = (meshd_mesh *)0x1;
    assert_int_equal(meshd_smooth(in, &p, &out, NULL, &run), MESHD_E_CANCELED);
    assert_ptr_equal(out, (meshd_mesh *)0x1);
    meshd_mesh_free(in);
}

static void test_each_allocation_failure_is_reported(void **state)
{
    (void)state;
    meshd_mesh *in = mesh_noisy_sphere(1, 0.02, 42);
    for (int method = MESHD_SMOOTH_LAPLACIAN; method <= MESHD_SMOOTH_TAUBIN; method++) {
        meshd_smooth_params p;
        meshd_smooth_params_init(&p);
        p.method = method;
        long n = assert_op_survives_allocation_failures(&meshd_op_smooth, in, &p, 10000);
        assert_true(n > 0 && n < 10000);
    }
    meshd_mesh_free(in);
}

static void test_degenerate_triangles_give_finite_output(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_grid(6, NULL);
    memcpy(in->positions + 3 * 8, in->positions + 3 * 9, 3 * sizeof(double));
    for (int method = MESHD_SMOOTH_LAPLACIAN; method <= MESHD_SMOOTH_TAUBIN; method++)
        for (int w = 0; w < 2; w++) {
            meshd_smooth_params p;
            meshd_smooth_params_init(&p);
            p.method = method;
            p.weights = w;
            meshd_mesh *out = smooth(in, &p, NULL);
            for (size_t i = 0; i < 3 * out->vertex_count; i++) assert_true(isfinite(out->positions[i]));
            meshd_mesh_free(out);
        }
    meshd_mesh_free(in);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        /* the explicit cases under the names they had as two tests */
        {"test_laplacian_smooths_and_shrinks_a_noisy_sphere", test_explicit_smoothing_of_a_noisy_sphere,
         NULL, NULL, (void *)&explicit_cases[0]},
        {"test_taubin_smooths_without_shrinking", test_explicit_smoothing_of_a_noisy_sphere, NULL,
         NULL, (void *)&explicit_cases[1]},
        cmocka_unit_test(test_fixed_boundary_stays_and_noisy_plane_flattens),
        cmocka_unit_test(test_explicit_steps_blow_up_where_the_implicit_step_is_stable),
        cmocka_unit_test(test_explicit_cotan_is_stable_on_small_triangles),
        cmocka_unit_test(test_taubin_rejects_mu_not_below_minus_lambda),
        cmocka_unit_test(test_defaults_come_from_the_table),
        cmocka_unit_test(test_cancel_stops_between_iterations),
        cmocka_unit_test(test_each_allocation_failure_is_reported),
        cmocka_unit_test(test_degenerate_triangles_give_finite_output),
    };
    return cmocka_run_group_tests_name("smooth", tests, NULL, NULL);
}
