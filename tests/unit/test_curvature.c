/* Curvature against exact values on analytic surfaces, invariants on real meshes. */
#include "testutil.h"

#include <string.h>

#include "algo/curvature.h"
#include "io/obj.h"
#include "shapes.h"

static const double R = 1.0, r = 0.4; /* the torus of the tests */

static meshd_mesh *curvature_of(meshd_mesh *in, meshd_curvature_method method,
                                meshd_stats **stats_out)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_curvature_params p;
    meshd_curvature_params_init(&p);
    p.method = method;
    meshd_stats *stats = meshd_stats_create(&run);
    meshd_mesh *out = NULL;
    meshd_status st = meshd_curvature(in, &p, &out, stats, &run);
    if (st) fail_msg("curvature failed: %s", run.message);
    if (stats_out)
        *stats_out = stats;
    else
        meshd_stats_free(stats);
    return out;
}

static const double *field(const meshd_mesh *m, const char *name)
{
    const meshd_field *f = meshd_mesh_field(m, false, name);
    assert_non_null(f);
    return f->data;
}

/* The torus parameter v of a point, and the exact H and K there. */
static void torus_exact(const double *p, double *H, double *K)
{
    double v = atan2(p[2], sqrt(p[0] * p[0] + p[1] * p[1]) - R);
    *K = cos(v) / (r * (R + r * cos(v)));
    *H = (R + 2 * r * cos(v)) / (2 * r * (R + r * cos(v)));
}

/* RMS over the vertices of the relative error of H (or K when use_k, relative to the
 * largest |K| since K crosses zero). */
static double torus_rms_error(const meshd_mesh *m, int use_k)
{
    const double *H = field(m, "mean_curvature"), *K = field(m, "gaussian_curvature");
    double sum = 0, kscale = 1 / (r * (R - r));
    for (size_t v = 0; v < m->vertex_count; v++) {
        double h, k;
        torus_exact(m->positions + 3 * v, &h, &k);
        double e = use_k ? (K[v] - k) / kscale : (H[v] - h) / h;
        sum += e * e;
    }
    return sqrt(sum / (double)m->vertex_count);
}

static void assert_all_finite(const meshd_mesh *m)
{
    for (size_t i = 0; i < m->vertex_fields.count; i++) {
        const meshd_field *f = &m->vertex_fields.items[i];
        for (size_t k = 0; k < m->vertex_count * f->dims; k++)
            if (!isfinite(f->data[k]))
                fail_msg("field %s is not finite at vertex %zu", f->name, k / f->dims);
    }
}

static void test_sphere_exact_values_both_methods(void **state)
{
    (void)state;
    const double radius = 2.0;
    for (int method = 0; method < 2; method++) {
        double prev = INFINITY;
        for (unsigned s = 3; s <= 6; s++) {
            meshd_mesh *in = meshd_shape_sphere(radius, s, NULL);
            meshd_mesh *m = curvature_of(in, method, NULL);
            const double *H = field(m, "mean_curvature"), *K = field(m, "gaussian_curvature");
            const double *n = field(m, "normal"), *kmin = field(m, "k_min");
            const double *kmax = field(m, "k_max");
            double err = 0;
            for (size_t v = 0; v < m->vertex_count; v++) {
                err = fmax(err, fabs(H[v] * radius - 1));
                err = fmax(err, fabs(K[v] * radius * radius - 1));
                assert_true(kmin[v] <= kmax[v]);
                /* outward normals */
                const double *p = m->positions + 3 * v;
                assert_true(n[3 * v] * p[0] + n[3 * v + 1] * p[1] + n[3 * v + 2] * p[2] > 0.99 * radius);
            }
            print_message("sphere %s subdiv %u (%zu vertices): max relative error %.2e\n",
                          method ? "fit" : "cotan", s, m->vertex_count, err);
            assert_true(err < prev); /* shrinks under refinement */
            prev = err;
            meshd_mesh_free(in);
            meshd_mesh_free(m);
        }
        assert_true(prev < 2e-3);
    }
}

static void test_torus_regular_cotan_textbook_accuracy(void **state)
{
    (void)state;
    double prev = INFINITY;
    unsigned sizes[][2] = {{64, 32}, {128, 64}, {256, 128}};
    for (int i = 0; i < 3; i++) {
        meshd_mesh *in = meshd_shape_torus(R, r, sizes[i][0], sizes[i][1], 0, false, 1, NULL);
        meshd_mesh *m = curvature_of(in, MESHD_CURVATURE_COTAN, NULL);
        double eh = torus_rms_error(m, 0), ek = torus_rms_error(m, 1);
        print_message("regular torus %zu vertices, cotan: H %.4f%%, K %.4f%%\n",
                      m->vertex_count, 100 * eh, 100 * ek);
        assert_true(eh < prev);
        prev = eh;
        if (m->vertex_count == 8192) assert_true(eh < 0.001); /* textbook: 0.034 % */
        meshd_mesh_free(in);
        meshd_mesh_free(m);
    }
}

/* method=cotan, weights=robust: H from the intrinsic Delaunay Laplacian. The same as cotan
 * on a regular torus (intrinsically Delaunay), closer on an irregular one; K and with it
 * Gauss-Bonnet unchanged. */
static void test_cotan_robust_weights(void **state)
{
    (void)state;
    for (int irregular = 0; irregular < 2; irregular++) {
        meshd_mesh *in = meshd_shape_torus(R, r, 128, 64, irregular ? 0.35 : 0, irregular, 7, NULL);
        meshd_curvature_params p;
        meshd_curvature_params_init(&p);
        p.method = MESHD_CURVATURE_COTAN;
        meshd_mesh *cot = NULL, *rob = NULL;
        meshd_stats *s = meshd_stats_create(NULL);
        assert_int_equal(meshd_curvature(in, &p, &cot, NULL, NULL), MESHD_OK);
        p.weights = MESHD_CURVATURE_WEIGHTS_ROBUST;
        assert_int_equal(meshd_curvature(in, &p, &rob, s, NULL), MESHD_OK);
        double ec = torus_rms_error(cot, 0), er = torus_rms_error(rob, 0);
        print_message("%s torus: H rms error cotan %.3f%%, robust %.3f%% (%.0f intrinsic flips)\n",
                      irregular ? "irregular" : "regular", 100 * ec, 100 * er, stat_number(s, "intrinsic_flips"));
        if (irregular) {
            assert_true(er < 0.85 * ec);
        } else {
            assert_int_equal(stat_number(s, "intrinsic_flips"), 0);
            assert_true(fabs(er - ec) < 1e-9);
        }
        const double *kc = field(cot, "gaussian_curvature"), *kr = field(rob, "gaussian_curvature");
        for (size_t v = 0; v < in->vertex_count; v++) assert_true(kc[v] == kr[v]);
        assert_all_finite(rob);
        meshd_stats_free(s);
        meshd_mesh_free(cot), meshd_mesh_free(rob), meshd_mesh_free(in);
    }
}

static void test_torus_irregular_fit_converges(void **state)
{
    (void)state;
    /* jittered vertices and random diagonals: where the cotan formula does not converge */
    struct { unsigned nu, nv; double fit_bound; } cases[] = {{128, 64, 0.02}, {256, 128, 0.005}};
    for (int i = 0; i < 2; i++) {
        meshd_mesh *in = meshd_shape_torus(R, r, cases[i].nu, cases[i].nv, 0.35, true, 7, NULL);
        meshd_mesh *fit = curvature_of(in, MESHD_CURVATURE_FIT, NULL);
        meshd_mesh *cot = curvature_of(in, MESHD_CURVATURE_COTAN, NULL);
        double ef = torus_rms_error(fit, 0), ec = torus_rms_error(cot, 0);
        double ekf = torus_rms_error(fit, 1);
        print_message("irregular torus %zu vertices: H rms error fit %.3f%%, cotan %.3f%%; "
                      "K fit %.3f%%\n", in->vertex_count, 100 * ef, 100 * ec, 100 * ekf);
        assert_true(ef < cases[i].fit_bound);
        assert_true(ekf < 2 * cases[i].fit_bound);
        assert_true(ec > 3 * ef); /* the reason for method=fit */
        meshd_mesh_free(in);
        meshd_mesh_free(fit);
        meshd_mesh_free(cot);
    }
}

static void test_torus_directions_follow_parameter_lines(void **state)
{
    (void)state;
    for (int irregular = 0; irregular < 2; irregular++) {
        meshd_mesh *in = meshd_shape_torus(R, r, 128, 64, irregular ? 0.35 : 0, irregular, 3, NULL);
        for (int method = 0; method < 2; method++) {
            meshd_mesh *m = curvature_of(in, method, NULL);
            const double *dmax = field(m, "dir_max"), *dmin = field(m, "dir_min");
            size_t aligned = 0;
            for (size_t v = 0; v < m->vertex_count; v++) {
                const double *p = m->positions + 3 * v;
                double u = atan2(p[1], p[0]);
                double tv = atan2(p[2], sqrt(p[0] * p[0] + p[1] * p[1]) - R);
                /* k_max = 1/r along the tube's circle (the v direction); k_min along u */
                double ev[3] = {-sin(tv) * cos(u), -sin(tv) * sin(u), cos(tv)};
                double eu[3] = {-sin(u), cos(u), 0};
                double cmax = fabs(dmax[3 * v] * ev[0] + dmax[3 * v + 1] * ev[1] + dmax[3 * v + 2] * ev[2]);
                double cmin = fabs(dmin[3 * v] * eu[0] + dmin[3 * v + 1] * eu[1] + dmin[3 * v + 2] * eu[2]);
                aligned += cmax > 0.98 && cmin > 0.98;
            }
            double share = (double)aligned / (double)m->vertex_count;
            print_message("torus %s, %s: %.1f%% of directions within 11 degrees\n",
                          irregular ? "irregular" : "regular", method ? "fit" : "cotan",
                          100 * share);
            assert_true(share > (irregular && method == 0 ? 0.80 : 0.99));
            meshd_mesh_free(m);
        }
        meshd_mesh_free(in);
    }
}

static void test_torus_gauss_bonnet_is_zero(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_torus(R, r, 64, 32, 0.3, true, 5, NULL);
    meshd_stats *s;
    meshd_mesh *m = curvature_of(in, MESHD_CURVATURE_COTAN, &s);
    assert_near(stat_number(s, "euler_characteristic"), 0, 0);
    assert_near(stat_number(s, "gauss_bonnet_sum"), 0, 1e-9);
    meshd_stats_free(s);
    meshd_mesh_free(m);
    meshd_mesh_free(in);
}

static void test_cylinder_flat_gaussian_and_boundary_flag(void **state)
{
    (void)state;
    const double radius = 0.5;
    meshd_mesh *in = meshd_shape_cylinder(radius, 2.0, 96, 64, NULL);
    for (int method = 0; method < 2; method++) {
        meshd_stats *s;
        meshd_mesh *m = curvature_of(in, method, &s);
        const double *H = field(m, "mean_curvature"), *K = field(m, "gaussian_curvature");
        const double *b = field(m, "is_boundary");
        size_t nb = 0;
        double eh[2] = {0, 0}, ek[2] = {0, 0}; /* interior, boundary */
        for (size_t v = 0; v < m->vertex_count; v++) {
            double z = m->positions[3 * v + 2];
            int on_rim = z == 0 || z == 2.0;
            assert_int_equal((int)b[v], on_rim);
            nb += on_rim;
            eh[on_rim] = fmax(eh[on_rim], fabs(H[v] * 2 * radius - 1));
            ek[on_rim] = fmax(ek[on_rim], fabs(K[v]) * radius * radius);
        }
        print_message("cylinder %s: max |H/H* - 1| %.2e inside, %.2e on the boundary; "
                      "max |K| r^2 %.2e inside, %.2e on the boundary\n",
                      method ? "fit" : "cotan", eh[0], eh[1], ek[0], ek[1]);
        assert_int_equal(nb, 2 * 96);
        /* cotan is exact on this regular grid; the fit is near the rim one-sided too */
        double inside = method == MESHD_CURVATURE_COTAN ? 1e-9 : 1e-2;
        assert_true(eh[0] < inside && ek[0] < inside);
        /* one-sided fits at the rim: still close, never NaN */
        assert_true(eh[1] < 3e-2 && ek[1] < 3e-2);
        /* Gauss-Bonnet with the boundary angle defect: chi = 0 for the open cylinder */
        assert_near(stat_number(s, "gauss_bonnet_sum"), 0, 1e-9);
        meshd_stats_free(s);
        meshd_mesh_free(m);
    }
    meshd_mesh_free(in);
}

static void test_plane_has_zero_curvature_everywhere(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_grid(12, NULL);
    for (int method = 0; method < 2; method++) {
        meshd_mesh *m = curvature_of(in, method, NULL);
        const double *H = field(m, "mean_curvature"), *K = field(m, "gaussian_curvature");
        const double *n = field(m, "normal"), *a = field(m, "vertex_area");
        double total = 0;
        for (size_t v = 0; v < m->vertex_count; v++) {
            assert_near(H[v], 0, 1e-9);
            assert_near(K[v], 0, 1e-9);
            assert_near(n[3 * v + 2], 1, 1e-12);
            total += a[v];
        }
        assert_near(total, 1.0, 1e-12); /* mixed areas sum to the surface area */
        meshd_mesh_free(m);
    }
    meshd_mesh_free(in);
}

static void test_degenerate_faces_give_finite_fields(void **state)
{
    (void)state;
    /* a grid with a collapsed vertex (two coincident points), a needle and a zero-area
     * face made of three collinear points */
    meshd_mesh *in = meshd_shape_grid(6, NULL);
    in->positions[3 * 8] = in->positions[3 * 9];       /* vertex 8 onto vertex 9 */
    in->positions[3 * 8 + 1] = in->positions[3 * 9 + 1];
    in->positions[3 * 16 + 1] = in->positions[3 * 17 + 1] + 1e-300; /* needle */
    /* three collinear vertices: put vertex 24 on the segment 23-25 */
    in->positions[3 * 24 + 1] = in->positions[3 * 23 + 1];
    for (int method = 0; method < 2; method++) {
        meshd_mesh *m = curvature_of(in, method, NULL);
        assert_all_finite(m);
        meshd_mesh_free(m);
    }
    meshd_mesh_free(in);
}

static void test_cancel_stops_and_leaves_output_untouched(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_torus(R, r, 64, 32, 0, false, 1, NULL);
    atomic_int cancel = 1;
    meshd_run run;
    meshd_run_init(&run);
    run.cancel = &cancel;
    meshd_mesh *out = (meshd_mesh *)0x1;
    assert_int_equal(meshd_curvature(in, NULL, &out, NULL, &run), MESHD_E_CANCELED);
    assert_ptr_equal(out, (meshd_mesh *)0x1);
    assert_int_equal(run.status, MESHD_E_CANCELED);
    meshd_mesh_free(in);
}

static void record_progress(void *user, double fraction, const char *stage)
{
    (void)stage;
    double *last = user;
    assert_true(fraction >= *last - 1e-12); /* never goes back */
    assert_true(fraction <= 1.0);
    *last = fraction;
}

static void test_progress_is_monotone_and_reaches_one(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 5, NULL);
    double last = 0;
    meshd_run run;
    meshd_run_init(&run);
    run.progress = record_progress;
    run.progress_user = &last;
    meshd_mesh *out = NULL;
    assert_int_equal(meshd_curvature(in, NULL, &out, NULL, &run), MESHD_OK);
    assert_near(last, 1.0, 1e-12);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

/* Real meshes: Gauss-Bonnet to rounding on every closed (and bordered) manifold one, and
 * no NaN anywhere on any of them, including the non-manifold ones. */
static void test_real_meshes_gauss_bonnet_and_finite(void **state)
{
    (void)state;
    static const char *names[] = {"armadillo.obj", "spot.obj", "bumpy-cube.obj", "fandisk.obj",
                                  "fertility.obj", "stanford-bunny.obj", "camelhead.obj",
                                  "face.obj", "camel_b.obj", "alligator.obj", "woody.obj",
                                  "beast.obj", "suzanne.obj"};
    static const int manifold[] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        meshd_mesh *in = read_shared_mesh(names[i]);
        if (!in) skip();
        for (int method = 0; method < 2; method++) {
            meshd_stats *s;
            meshd_mesh *m = curvature_of(in, method, &s);
            assert_all_finite(m);
            if (manifold[i]) {
                double got = stat_number(s, "gauss_bonnet_sum");
                double want = stat_number(s, "gauss_bonnet_2pi_chi");
                if (!(fabs(got - want) <= 1e-9 * fmax(fabs(want), 2 * M_PI)))
                    fail_msg("%s: Gauss-Bonnet sum %.15g, 2 pi chi %.15g", names[i], got, want);
            }
            meshd_stats_free(s);
            meshd_mesh_free(m);
        }
        meshd_mesh_free(in);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere_exact_values_both_methods),
        cmocka_unit_test(test_torus_regular_cotan_textbook_accuracy),
        cmocka_unit_test(test_torus_irregular_fit_converges),
        cmocka_unit_test(test_cotan_robust_weights),
        cmocka_unit_test(test_torus_directions_follow_parameter_lines),
        cmocka_unit_test(test_torus_gauss_bonnet_is_zero),
        cmocka_unit_test(test_cylinder_flat_gaussian_and_boundary_flag),
        cmocka_unit_test(test_plane_has_zero_curvature_everywhere),
        cmocka_unit_test(test_degenerate_faces_give_finite_fields),
        cmocka_unit_test(test_cancel_stops_and_leaves_output_untouched),
        cmocka_unit_test(test_progress_is_monotone_and_reaches_one),
        cmocka_unit_test(test_real_meshes_gauss_bonnet_and_finite),
    };
    return cmocka_run_group_tests_name("curvature", tests, NULL, NULL);
}
