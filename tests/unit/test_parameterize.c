/* Tests of engine/algo/parameterize.c: the guarantees of the parameterize operation. */
#include "testutil.h"

#include <string.h>

#include "alloc.h"
#include "ops.h"
#include "algo/parameterize.h"
#include "shapes.h"
#include "topology.h"

static meshd_param_params params(meshd_param_method method)
{
    meshd_param_params p;
    meshd_param_params_init(&p);
    p.method = method;
    return p;
}

/* Parameterize or fail the test; stats kept in *stats when given. */
static meshd_mesh *flatten(const meshd_mesh *in, const meshd_param_params *p, meshd_stats **stats)
{
    return run_op_or_fail(&meshd_op_parameterize, in, p, stats);
}

static const double *uv_of(const meshd_mesh *m)
{
    const meshd_field *f = meshd_mesh_field(m, false, "uv");
    assert_non_null(f);
    assert_int_equal(f->dims, 2);
    return f->data;
}

/* Folded triangles counted here, from the output alone. */
static size_t count_flips(const meshd_mesh *m)
{
    const double *uv = uv_of(m);
    size_t n = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        const int32_t *t = m->faces + 3 * f;
        const double *a = uv + 2 * t[0], *b = uv + 2 * t[1], *c = uv + 2 * t[2];
        n += (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) < 0;
    }
    return n;
}

/* Crossing pairs of boundary edges, by testing every pair (edges with one face, oriented
 * as their face runs them). */
static size_t brute_overlaps(const meshd_mesh *m)
{
    const double *uv = uv_of(m);
    meshd_run run;
    meshd_run_init(&run);
    meshd_topology *t = NULL;
    assert_int_equal(meshd_topology_compute(m, &t, &run), MESHD_OK);
    assert_non_null(t);
    size_t nb = t->loop_start[1], n = 0;
    const int32_t *loop = t->loop_vertices;
    for (size_t e = 0; e < nb; e++)
        for (size_t f = e + 1; f < nb; f++) {
            int32_t a0 = loop[e], a1 = loop[(e + 1) % nb], b0 = loop[f], b1 = loop[(f + 1) % nb];
            if (a0 == b0 || a0 == b1 || a1 == b0 || a1 == b1) continue;
            const double *A = uv + 2 * a0, *B = uv + 2 * a1, *C = uv + 2 * b0, *D = uv + 2 * b1;
#define SIDE(P, Q, R) (((Q)[0] - (P)[0]) * ((R)[1] - (P)[1]) - ((Q)[1] - (P)[1]) * ((R)[0] - (P)[0]))
            double d1 = SIDE(C, D, A), d2 = SIDE(C, D, B), d3 = SIDE(A, B, C), d4 = SIDE(A, B, D);
#undef SIDE
            n += ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
        }
    meshd_topology_free(t);
    return n;
}

/* Every uv finite, inside [0,1]^2, the longer side spanning it. */
static void assert_uv_normalized(const meshd_mesh *m)
{
    const double *uv = uv_of(m);
    double hi[2] = {0, 0};
    for (size_t i = 0; i < 2 * m->vertex_count; i++) {
        if (!isfinite(uv[i]) || uv[i] < 0 || uv[i] > 1) fail_msg("uv[%zu] = %g", i, uv[i]);
        hi[i % 2] = fmax(hi[i % 2], uv[i]);
    }
    assert_near(fmax(hi[0], hi[1]), 1.0, 1e-12);
}

/* The flat grid, jittered (irregular, still planar) with random diagonals. */
static meshd_mesh *planar_disk(unsigned n, double jitter, uint64_t seed)
{
    meshd_mesh *m = meshd_shape_grid(n, NULL);
    uint64_t st = seed;
    for (size_t v = 0; v < m->vertex_count; v++) {
        double *p = m->positions + 3 * v;
        bool edge = p[0] == 0 || p[0] == 1 || p[1] == 0 || p[1] == 1;
        if (!edge)
            for (int c = 0; c < 2; c++) p[c] += jitter / n * (meshd_shape_random(&st) - 0.5);
        p[0] *= 2; /* not a square: the aspect ratio must survive */
    }
    return m;
}

/* A curved disk: the grid lifted onto a bump, z = 0.4 sin(pi x) sin(pi y). */
static meshd_mesh *bumpy_disk(unsigned n, double jitter)
{
    meshd_mesh *m = planar_disk(n, jitter, 7);
    for (size_t v = 0; v < m->vertex_count; v++) {
        double *p = m->positions + 3 * v;
        p[2] = 0.4 * sin(M_PI * p[0] / 2) * sin(M_PI * p[1]);
    }
    return m;
}

/* harmonic, lscm and abf reproduce a planar mesh up to a similarity: every triangle
 * conformal and every edge scaled by one factor. */
static void test_planar_similarity(void **state)
{
    (void)state;
    meshd_mesh *in = planar_disk(24, 0.6, 1);
    meshd_param_method methods[] = {MESHD_PARAM_LSCM, MESHD_PARAM_ABF, MESHD_PARAM_HARMONIC};
    for (size_t i = 0; i < 3; i++) {
        meshd_param_params p = params(methods[i]);
        meshd_stats *s;
        meshd_mesh *out = flatten(in, &p, &s);
        if (methods[i] != MESHD_PARAM_HARMONIC) {
            assert_near(stat_number(s, "angle_distortion_mean"), 1.0, 1e-9);
            assert_near(stat_number(s, "angle_distortion_max"), 1.0, 1e-7);
            assert_near(stat_number(s, "area_distortion_max"), 0.0, 1e-7);
            /* one scale for every edge */
            const double *uv = uv_of(out);
            double lo = INFINITY, hi = 0;
            for (size_t f = 0; f < out->face_count; f++)
                for (int k = 0; k < 3; k++) {
                    int32_t a = out->faces[3 * f + k], b = out->faces[3 * f + (k + 1) % 3];
                    double l3 = hypot(in->positions[3 * a] - in->positions[3 * b],
                                      in->positions[3 * a + 1] - in->positions[3 * b + 1]);
                    double l2 = hypot(uv[2 * a] - uv[2 * b], uv[2 * a + 1] - uv[2 * b + 1]);
                    lo = fmin(lo, l2 / l3), hi = fmax(hi, l2 / l3);
                }
            assert_near(hi / lo, 1.0, 1e-7);
            /* the 2 x 1 rectangle turned back square to the axes: longer side to [0,1] */
            assert_near(lo, 0.5, 1e-7);
        } else {
            /* harmonic with the boundary on a circle: not a similarity of a rectangle, but
             * the interior is conformal where the boundary lets it; it must not fold */
            assert_int_equal(count_flips(out), 0);
        }
        assert_int_equal(stat_number(s, "flipped_triangles"), 0);
        assert_uv_normalized(out);
        meshd_stats_free(s);
        meshd_mesh_free(out);
    }
    meshd_mesh_free(in);
}

/* Convex weights on a convex boundary: an embedding, on generated disks (regular,
 * irregular and curved) with both boundary shapes. */
static void test_convex_weights_no_flips_generated(void **state)
{
    (void)state;
    meshd_mesh *disks[] = {planar_disk(20, 0, 1), planar_disk(20, 0.8, 2), bumpy_disk(30, 0.8)};
    meshd_param_method methods[] = {MESHD_PARAM_TUTTE, MESHD_PARAM_SHAPE_PRESERVING, MESHD_PARAM_MEAN_VALUE};
    for (size_t d = 0; d < 3; d++)
        for (size_t i = 0; i < 3; i++)
            for (int b = 0; b < 2; b++) {
                meshd_param_params p = params(methods[i]);
                p.boundary = b ? MESHD_BOUNDARY_SQUARE : MESHD_BOUNDARY_CIRCLE;
                meshd_stats *s;
                meshd_mesh *out = flatten(disks[d], &p, &s);
                assert_int_equal(count_flips(out), 0);
                assert_int_equal(stat_number(s, "flipped_triangles"), 0);
                assert_uv_normalized(out);
                meshd_stats_free(s);
                meshd_mesh_free(out);
            }
    for (size_t d = 0; d < 3; d++) meshd_mesh_free(disks[d]);
}

/* The boundary lands on the circle or the square, spaced by arc length. */
static void test_boundary_shapes(void **state)
{
    (void)state;
    meshd_mesh *in = bumpy_disk(16, 0.5);
    meshd_run run;
    meshd_run_init(&run);
    meshd_topology *t = NULL;
    assert_int_equal(meshd_topology_compute(in, &t, &run), MESHD_OK);
    assert_non_null(t);
    for (int b = 0; b < 2; b++) {
        meshd_param_params p = params(MESHD_PARAM_TUTTE);
        p.boundary = b ? MESHD_BOUNDARY_SQUARE : MESHD_BOUNDARY_CIRCLE;
        meshd_mesh *out = flatten(in, &p, NULL);
        const double *uv = uv_of(out);
        for (size_t k = 0; k < t->loop_start[1]; k++) {
            const double *q = uv + 2 * t->loop_vertices[k];
            if (b) {
                double to_side = fmin(fmin(q[0], 1 - q[0]), fmin(q[1], 1 - q[1]));
                assert_near(to_side, 0.0, 1e-12);
            } else {
                assert_near(hypot(q[0] - 0.5, q[1] - 0.5), 0.5, 1e-12);
            }
        }
        meshd_mesh_free(out);
    }
    meshd_topology_free(t);
    meshd_mesh_free(in);
}

/* Every disk mesh of ../shared/meshes: the convex-weight methods and LSCM never fold. */
static void test_shared_disks_no_flips(void **state)
{
    (void)state;
    /* face.drc: Draco's quantization put a few vertices on one point (Floater's polar map
     * once gave them a singular system there) */
    const char *names[] = {"camelhead.obj", "face.obj", "camel_b.obj", "alligator.obj", "woody.obj",
                           "face.drc"};
    meshd_param_method methods[] = {MESHD_PARAM_TUTTE, MESHD_PARAM_SHAPE_PRESERVING,
                                    MESHD_PARAM_MEAN_VALUE, MESHD_PARAM_LSCM, MESHD_PARAM_ABF};
    for (size_t n = 0; n < 6; n++) {
        meshd_mesh *in = read_shared_mesh(names[n]);
        if (!in) continue;
        for (size_t i = 0; i < 5; i++) {
            meshd_param_params p = params(methods[i]);
            meshd_stats *s;
            meshd_mesh *out = flatten(in, &p, &s);
            if (count_flips(out) != 0) fail_msg("%s, method %zu: %zu flips", names[n], i, count_flips(out));
            assert_int_equal(stat_number(s, "flipped_triangles"), 0);
            /* one-to-one: a convex boundary cannot overlap itself, and an LSCM chart that
             * overlaps (camel_b's legs) is split until none does */
            assert_int_equal(stat_number(s, "boundary_overlaps"), 0);
            bool free_boundary = methods[i] == MESHD_PARAM_LSCM || methods[i] == MESHD_PARAM_ABF;
            if (free_boundary && stat_number(s, "charts") > 1) {
                /* cut=none splits a chart that overlaps too: the halves are cut already */
                meshd_param_params q = p;
                q.cut = MESHD_CUT_NONE;
                meshd_stats *s2;
                meshd_mesh *o2 = flatten(in, &q, &s2);
                assert_int_equal(stat_number(s2, "boundary_overlaps"), 0);
                assert_int_equal(count_flips(o2), 0);
                meshd_stats_free(s2);
                meshd_mesh_free(o2);
            }
            if (stat_number(s, "charts") == 1) {
                assert_int_equal(brute_overlaps(out), 0);
                assert_int_equal(out->vertex_count, in->vertex_count);
            } else {
                print_message("%s, method %zu: %.0f charts\n", names[n], i, stat_number(s, "charts"));
                assert_true(free_boundary);
            }
            assert_uv_normalized(out);
            meshd_stats_free(s);
            meshd_mesh_free(out);
        }
        meshd_mesh_free(in);
    }
}

/* The quality anchors of the issue (CGAL 5.5, same measure): LSCM <= 1.08 on camelhead and
 * <= 1.05 on face; harmonic no worse than CGAL's 1.084 and 1.034; LSCM below Tutte. */
static void test_distortion_anchors(void **state)
{
    (void)state;
    struct { const char *name; double lscm, harmonic; } cases[] = {
        {"camelhead.obj", 1.08, 1.0845},
        {"face.obj", 1.05, 1.0345},
    };
    for (size_t c = 0; c < 2; c++) {
        meshd_mesh *in = read_shared_mesh(cases[c].name);
        if (!in) continue;
        double got[3];
        meshd_param_method methods[] = {MESHD_PARAM_LSCM, MESHD_PARAM_HARMONIC, MESHD_PARAM_TUTTE};
        for (int i = 0; i < 3; i++) {
            meshd_param_params p = params(methods[i]);
            meshd_stats *s;
            meshd_mesh *out = flatten(in, &p, &s);
            got[i] = stat_number(s, "angle_distortion_mean");
            meshd_stats_free(s);
            meshd_mesh_free(out);
        }
        print_message("%s: lscm %.4f harmonic %.4f tutte %.4f\n", cases[c].name, got[0], got[1], got[2]);
        assert_true(got[0] <= cases[c].lscm);
        assert_true(got[1] <= cases[c].harmonic);
        assert_true(got[0] < got[2]);
        meshd_mesh_free(in);
    }
}

/* ABF++ against LSCM, the same measures (area-weighted sigma1/sigma2, stretch L2), on the
 * shared disks: level on the mean where LSCM is already near conformal (face, camelhead:
 * within 0.1 %), clearly better on camel_b, whose LSCM map folds and overlaps into 17
 * charts with a triangle at sigma ratio 30; every ABF++ chart converged. */
static void test_abf_against_lscm(void **state)
{
    (void)state;
    const char *names[] = {"camelhead.obj", "face.obj", "camel_b.obj", "alligator.obj", "woody.obj"};
    for (size_t n = 0; n < 5; n++) {
        meshd_mesh *in = read_shared_mesh(names[n]);
        if (!in) continue;
        double mean[2], max[2], stretch[2], charts[2];
        for (int i = 0; i < 2; i++) {
            meshd_param_params p = params(i ? MESHD_PARAM_ABF : MESHD_PARAM_LSCM);
            meshd_stats *s;
            meshd_mesh *out = flatten(in, &p, &s);
            mean[i] = stat_number(s, "angle_distortion_mean");
            max[i] = stat_number(s, "angle_distortion_max");
            stretch[i] = stat_number(s, "stretch_l2");
            charts[i] = stat_number(s, "charts");
            if (i) {
                assert_int_equal(stat_number(s, "abf_fallbacks"), 0);
                assert_true(stat_number(s, "abf_residual") < 1e-9);
            }
            meshd_stats_free(s);
            meshd_mesh_free(out);
        }
        print_message("%s: lscm %.5f (max %.3f, stretch %.3f, %.0f charts), abf %.5f (max %.3f, stretch %.3f, "
                      "%.0f charts)\n", names[n], mean[0], max[0], stretch[0], charts[0], mean[1], max[1],
                      stretch[1], charts[1]);
        assert_true(mean[1] <= 1.001 * mean[0]);
        assert_true(stretch[1] <= 1.01 * stretch[0]);
        if (strcmp(names[n], "camel_b.obj") == 0)
            assert_true(mean[1] < mean[0] && max[1] < 0.2 * max[0] && stretch[1] < 0.7 * stretch[0] &&
                        charts[1] < charts[0]);
        meshd_mesh_free(in);
    }
}

/* Harmonic weights can be negative: a chart that folds is split until none does; with
 * split_charts=false whatever folds is counted, the same as a recount. */
static void test_harmonic_flips_reported(void **state)
{
    (void)state;
    meshd_mesh *in = bumpy_disk(12, 1.9); /* heavy jitter: obtuse triangles */
    meshd_param_params p = params(MESHD_PARAM_HARMONIC);
    p.split_charts = false;
    meshd_stats *s;
    meshd_mesh *out = flatten(in, &p, &s);
    size_t folds = count_flips(out);
    assert_true(folds > 0);
    assert_int_equal((size_t)stat_number(s, "flipped_triangles"), folds);
    assert_int_equal(stat_number(s, "charts"), 1);
    assert_uv_normalized(out);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    p.split_charts = true;
    /* the halves of a split chart are solved again: progress still only goes forward */
    progress_log log = {.first = -1};
    meshd_run run;
    meshd_run_init(&run);
    run.progress = progress_record;
    run.progress_user = &log;
    out = NULL;
    s = meshd_stats_create(NULL);
    assert_int_equal(meshd_parameterize(in, &p, &out, s, &run), MESHD_OK);
    assert_false(log.backwards);
    assert_true(log.last > 0.9);
    print_message("harmonic: %zu folds in one chart, %.0f charts without\n", folds, stat_number(s, "charts"));
    assert_int_equal(count_flips(out), 0);
    assert_int_equal(stat_number(s, "flipped_triangles"), 0);
    assert_true(stat_number(s, "charts") > 1);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

/* Per-vertex fields: the distortion fields are per vertex and sensible; source_vertex is
 * the identity on a disk; OBJ texcoords of the input are replaced. */
static void test_fields(void **state)
{
    (void)state;
    meshd_mesh *in = bumpy_disk(10, 0.3);
    meshd_param_params p = params(MESHD_PARAM_TUTTE);
    meshd_mesh *out = flatten(in, &p, NULL);
    const meshd_field *angle = meshd_mesh_field(out, false, "angle_distortion");
    const meshd_field *area = meshd_mesh_field(out, false, "area_distortion");
    const meshd_field *src = meshd_mesh_field(out, false, "source_vertex");
    assert_non_null(angle);
    assert_non_null(area);
    assert_non_null(src);
    for (size_t v = 0; v < out->vertex_count; v++) {
        assert_true(angle->data[v] >= 1.0 && isfinite(angle->data[v]));
        assert_true(isfinite(area->data[v]));
        assert_near(src->data[v], (double)v, 0);
    }
    assert_null(out->texcoords);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

/* The caller's pins are the ones used. */
static void test_given_pins(void **state)
{
    (void)state;
    meshd_mesh *in = bumpy_disk(10, 0.3);
    meshd_param_params p = params(MESHD_PARAM_LSCM);
    p.pin_a = 0;
    p.pin_b = 10;
    meshd_stats *s;
    meshd_mesh *out = flatten(in, &p, &s);
    assert_int_equal(stat_number(s, "pin_a"), 0);
    assert_int_equal(stat_number(s, "pin_b"), 10);
    assert_int_equal(count_flips(out), 0);
    assert_true(stat_number(s, "angle_distortion_mean") < 1.05);
    meshd_stats_free(s);
    meshd_mesh_free(out);

    meshd_run run;
    meshd_run_init(&run);
    p.pin_b = 1000000;
    out = NULL;
    assert_int_equal(meshd_parameterize(in, &p, &out, NULL, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "pin_b");
    assert_non_null(strstr(run.message, "not a vertex"));
    assert_null(out);
    meshd_run_init(&run);
    p.pin_b = -1;
    assert_int_equal(meshd_parameterize(in, &p, &out, NULL, &run), MESHD_E_PARAM);
    meshd_mesh_free(in);
}

/* The free (pin-free) formulation also flattens without folds. */
static void test_free_pinning(void **state)
{
    (void)state;
    meshd_mesh *in = bumpy_disk(20, 0.5);
    meshd_param_params p = params(MESHD_PARAM_LSCM);
    p.pinning = MESHD_PINNING_FREE;
    meshd_stats *s;
    meshd_mesh *out = flatten(in, &p, &s);
    assert_int_equal(count_flips(out), 0);
    assert_true(stat_number(s, "angle_distortion_mean") < 1.05);
    assert_int_equal(stat_number(s, "pin_b"), -1);
    assert_uv_normalized(out);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

/* Two copies of a disk side by side. */
static meshd_mesh *two_components(void)
{
    meshd_mesh *a = meshd_shape_grid(4, NULL);
    meshd_mesh *m = meshd_mesh_create(2 * a->vertex_count, 2 * a->face_count, NULL);
    for (size_t i = 0; i < 2; i++) {
        for (size_t v = 0; v < a->vertex_count; v++)
            for (int c = 0; c < 3; c++)
                m->positions[3 * (v + i * a->vertex_count) + c] = a->positions[3 * v + c] + (c == 0 ? 2.0 * i : 0);
        for (size_t f = 0; f < 3 * a->face_count; f++)
            m->faces[f + i * 3 * a->face_count] = a->faces[f] + (int32_t)(i * a->vertex_count);
    }
    meshd_mesh_free(a);
    return m;
}

/* What cannot be flattened is refused with what the mesh is. */
static void test_refusals(void **state)
{
    (void)state;
    meshd_run run;
    meshd_mesh *out = NULL;

    meshd_mesh *sphere = meshd_shape_sphere(1, 2, NULL);
    meshd_param_params p = params(MESHD_PARAM_LSCM);
    p.cut = MESHD_CUT_NONE;
    meshd_run_init(&run);
    assert_int_equal(meshd_parameterize(sphere, &p, &out, NULL, &run), MESHD_E_TOPOLOGY);
    assert_non_null(strstr(run.message, "0 boundary loops"));
    assert_non_null(strstr(run.message, "genus 0"));
    assert_null(out);
    meshd_mesh_free(sphere);

    /* one face turned over: orientable, not oriented: turned back, even with cut=none */
    meshd_mesh *grid = meshd_shape_grid(4, NULL);
    int32_t t = grid->faces[3 * 5 + 1];
    grid->faces[3 * 5 + 1] = grid->faces[3 * 5 + 2];
    grid->faces[3 * 5 + 2] = t;
    meshd_stats *s;
    out = flatten(grid, &p, &s);
    assert_int_equal(stat_number(s, "faces_reoriented"), 1);
    assert_int_equal(stat_number(s, "charts"), 1);
    assert_int_equal(count_flips(out), 0);
    assert_int_equal(out->faces[3 * 5 + 1], grid->faces[3 * 5 + 2]); /* corners 0, 2, 1 */
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(grid);

    /* a Moebius band cannot be oriented: cut=none refuses it, cut=auto cuts it there */
    meshd_mesh *band = mesh_moebius(12);
    meshd_run_init(&run);
    out = NULL;
    assert_int_equal(meshd_parameterize(band, &p, &out, NULL, &run), MESHD_E_TOPOLOGY);
    assert_non_null(strstr(run.message, "orientable"));
    assert_null(out);
    p.cut = MESHD_CUT_AUTO;
    out = flatten(band, &p, &s);
    assert_int_equal(stat_number(s, "misoriented_edges_split"), 1);
    assert_int_equal(stat_number(s, "charts"), 1);
    assert_int_equal(count_flips(out), 0);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(band);
}

/* The charts of an atlas: each in [0,1]^2, scaled to its 3D area, apart by the padding. */
static void assert_packed(const meshd_mesh *out, size_t charts, double padding)
{
    const double *uv = uv_of(out);
    const meshd_field *id = meshd_mesh_field(out, false, "chart");
    assert_non_null(id);
    double lo[64][2], hi[64][2], a3[64] = {0}, auv[64] = {0};
    assert_true(charts <= 64);
    for (size_t k = 0; k < charts; k++) lo[k][0] = lo[k][1] = INFINITY, hi[k][0] = hi[k][1] = -INFINITY;
    for (size_t v = 0; v < out->vertex_count; v++) {
        size_t k = (size_t)id->data[v];
        assert_true(k < charts);
        for (int c = 0; c < 2; c++) {
            assert_true(uv[2 * v + c] >= 0 && uv[2 * v + c] <= 1);
            lo[k][c] = fmin(lo[k][c], uv[2 * v + c]), hi[k][c] = fmax(hi[k][c], uv[2 * v + c]);
        }
    }
    for (size_t f = 0; f < out->face_count; f++) {
        const int32_t *t = out->faces + 3 * f;
        size_t k = (size_t)id->data[t[0]];
        assert_true(id->data[t[1]] == (double)k && id->data[t[2]] == (double)k); /* faces stay in a chart */
        const double *a = uv + 2 * t[0], *b = uv + 2 * t[1], *c = uv + 2 * t[2];
        auv[k] += 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
        const double *p = out->positions + 3 * t[0], *q = out->positions + 3 * t[1], *r = out->positions + 3 * t[2];
        double e[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]}, g[3] = {r[0] - p[0], r[1] - p[1], r[2] - p[2]};
        double n[3] = {e[1] * g[2] - e[2] * g[1], e[2] * g[0] - e[0] * g[2], e[0] * g[1] - e[1] * g[0]};
        a3[k] += 0.5 * sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    }
    for (size_t i = 0; i < charts; i++) {
        for (size_t j = i + 1; j < charts; j++) { /* boxes apart by the padding on one axis */
            double gap = fmax(fmax(lo[j][0] - hi[i][0], lo[i][0] - hi[j][0]),
                              fmax(lo[j][1] - hi[i][1], lo[i][1] - hi[j][1]));
            assert_true(gap >= padding * (1 - 1e-9));
        }
        /* texel density: uv area per 3D area the same in every chart */
        assert_true(fabs(auv[i] / a3[i] - auv[0] / a3[0]) <= 1e-9 * auv[0] / a3[0]);
    }
}

/* max_area_shrink: a conformal map of the bunny shrinks its ears' triangles by e^19 as one
 * chart; asked to keep every triangle within a factor 1000 of its share, the atlas splits
 * until it does, still one-to-one, and the stretch falls. */
static void test_max_area_shrink_splits_charts(void **state)
{
    (void)state;
    meshd_mesh *in = read_shared_mesh("stanford-bunny.obj");
    if (!in) return;
    meshd_param_params p = params(MESHD_PARAM_LSCM);
    meshd_stats *s1, *s2;
    meshd_mesh *one = flatten(in, &p, &s1);
    p.max_area_shrink = 1000;
    meshd_mesh *atlas = flatten(in, &p, &s2);
    print_message("bunny: %.0f chart, stretch %.3g; max_area_shrink 1000: %.0f charts, stretch %.3g\n",
                  stat_number(s1, "charts"), stat_number(s1, "stretch_l2"), stat_number(s2, "charts"),
                  stat_number(s2, "stretch_l2"));
    assert_true(stat_number(s2, "charts") > 1);
    assert_true(stat_number(s2, "stretch_l2") < stat_number(s1, "stretch_l2") / 10);
    assert_int_equal(stat_number(s2, "flipped_triangles"), 0);
    assert_int_equal(stat_number(s2, "boundary_overlaps"), 0);
    assert_packed(atlas, (size_t)stat_number(s2, "charts"), p.padding);
    meshd_stats_free(s1), meshd_stats_free(s2);
    meshd_mesh_free(one), meshd_mesh_free(atlas), meshd_mesh_free(in);
}

/* Several components: one chart each, packed into [0,1]^2 without overlap. */
static void test_components_packed(void **state)
{
    (void)state;
    meshd_mesh *three = mesh_join(two_components(), meshd_shape_sphere(1, 2, NULL), 5.0);
    /* two disks and a closed sphere */
    meshd_param_params p = params(MESHD_PARAM_LSCM);
    meshd_stats *s;
    meshd_mesh *out = flatten(three, &p, &s);
    assert_int_equal(stat_number(s, "pieces"), 3);
    assert_int_equal(stat_number(s, "charts"), 3);
    assert_int_equal(stat_number(s, "flipped_triangles"), 0);
    assert_int_equal(stat_number(s, "boundary_overlaps"), 0);
    double eff = stat_number(s, "packing_efficiency");
    print_message("3 charts: packing efficiency %.3f\n", eff);
    assert_true(eff > 0.3 && eff <= 1);
    assert_packed(out, 3, p.padding);
    /* source_vertex maps every output vertex to the input vertex at its position */
    const meshd_field *src = meshd_mesh_field(out, false, "source_vertex");
    for (size_t v = 0; v < out->vertex_count; v++)
        assert_memory_equal(out->positions + 3 * v, three->positions + 3 * (size_t)src->data[v], 3 * sizeof(double));
    meshd_stats_free(s);
    meshd_mesh_free(out);
    /* the fixed-boundary methods and cut=none on the two disks */
    p = params(MESHD_PARAM_MEAN_VALUE);
    p.cut = MESHD_CUT_NONE;
    p.padding = 0.05;
    meshd_mesh *two = two_components();
    out = flatten(two, &p, &s);
    assert_int_equal(stat_number(s, "charts"), 2);
    assert_packed(out, 2, 0.05);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(two);
    meshd_mesh_free(three);
}

/* Non-manifold spots: a fin (three faces on one edge) and a bowtie (two fans at a vertex)
 * are split into manifold charts, with the copies counted. */
static void test_nonmanifold_split(void **state)
{
    (void)state;
    meshd_mesh *fin = mesh_three_on_edge();
    double bow_pos[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0};
    int32_t bow_faces[6] = {0, 1, 2, 0, 3, 4};
    meshd_mesh *bow = mesh_of(5, bow_pos, 2, bow_faces);
    meshd_mesh *m = mesh_join(fin, bow, 4.0);
    meshd_param_params p = params(MESHD_PARAM_LSCM);
    meshd_stats *s;
    meshd_mesh *out = flatten(m, &p, &s);
    assert_int_equal(stat_number(s, "nonmanifold_edges_split"), 1);
    /* the fin's edge ends are in three pieces each, the bow's tip in two */
    assert_int_equal(stat_number(s, "nonmanifold_vertex_copies"), 2 + 2 + 1);
    assert_int_equal(stat_number(s, "charts"), 5);
    assert_int_equal(count_flips(out), 0);
    assert_packed(out, 5, p.padding);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    p.cut = MESHD_CUT_NONE; /* refused: taken as it is, it is not a manifold */
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_parameterize(m, &p, &out, NULL, &run), MESHD_E_TOPOLOGY);
    assert_non_null(strstr(run.message, "1 non-manifold edges"));
    meshd_mesh_free(m);
}

/* cut = auto: closed surfaces of genus 0 and 4 and a multiply-bounded scan come out as one
 * disk with a source map, unfolded by LSCM. */
static void test_cut_auto(void **state)
{
    (void)state;
    const char *names[] = {"spot.obj", "fertility.obj", "bumpy-cube.obj", "armadillo.obj", "stanford-bunny.obj"};
    meshd_mesh *torus = meshd_shape_torus(1, 0.4, 40, 16, 0.2, true, 3, NULL);
    for (size_t n = 0; n <= 5; n++) {
        meshd_mesh *in = n < 5 ? read_shared_mesh(names[n]) : torus;
        if (!in) continue;
        meshd_param_params p = params(MESHD_PARAM_LSCM);
        meshd_stats *s;
        meshd_mesh *out = flatten(in, &p, &s);
        meshd_run run;
        meshd_run_init(&run);
        meshd_topology *t = NULL;
        assert_int_equal(meshd_topology_compute(out, &t, &run), MESHD_OK);
        assert_non_null(t);
        assert_int_equal(t->components, 1);
        assert_int_equal(t->boundary_loops, 1);
        assert_int_equal(t->euler_characteristic, 1);
        assert_true(out->vertex_count > in->vertex_count);
        const meshd_field *src = meshd_mesh_field(out, false, "source_vertex");
        assert_non_null(src);
        for (size_t v = 0; v < out->vertex_count; v++) {
            size_t w = (size_t)src->data[v];
            assert_true(w < in->vertex_count);
            assert_memory_equal(out->positions + 3 * v, in->positions + 3 * w, 3 * sizeof(double));
        }
        size_t flips = count_flips(out);
        print_message("%s: %zu vertices added, %g seam edges, %zu flips, distortion %.4f\n",
                      n < 5 ? names[n] : "torus", out->vertex_count - in->vertex_count,
                      stat_number(s, "seam_edges"), flips, stat_number(s, "angle_distortion_mean"));
        assert_int_equal(flips, 0);
        assert_uv_normalized(out);
        meshd_topology_free(t);
        meshd_stats_free(s);
        meshd_mesh_free(out);
        meshd_mesh_free(in);
    }
}

/* Every allocation failing in turn: MESHD_E_NOMEM, nothing written, nothing leaked. */
static void test_allocation_failures(void **state)
{
    (void)state;
    meshd_mesh *disk = bumpy_disk(6, 0.3);
    meshd_mesh *sphere = meshd_shape_sphere(1, 1, NULL);
    meshd_param_method methods[] = {MESHD_PARAM_TUTTE, MESHD_PARAM_SHAPE_PRESERVING,
                                    MESHD_PARAM_MEAN_VALUE, MESHD_PARAM_LSCM, MESHD_PARAM_LSCM,
                                    MESHD_PARAM_ABF};
    for (size_t i = 0; i < 6; i++) {
        meshd_param_params p = params(methods[i]);
        if (i == 4) p.pinning = MESHD_PINNING_FREE;
        const meshd_mesh *in = i == 3 ? sphere : disk;
        long n = assert_op_survives_allocation_failures(&meshd_op_parameterize, in, &p, 100000);
        assert_true(n > 10 && n < 100000);
    }
    meshd_mesh_free(disk);
    meshd_mesh_free(sphere);
}

/* The operation table entry: defaults and the pin check. */
static void test_op_table(void **state)
{
    (void)state;
    const meshd_op *op = meshd_ops_find("parameterize");
    assert_non_null(op);
    meshd_params t;
    meshd_params_init(&t, op);
    assert_string_equal(meshd_params_choice(&t, "method"), "lscm");
    assert_string_equal(meshd_params_choice(&t, "boundary"), "circle");
    assert_string_equal(meshd_params_choice(&t, "cut"), "auto");
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_params_set_text(&t, "pin_a", "3", &run), MESHD_OK);
    assert_int_equal(meshd_op_check(op, &t, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "pin_b");
    meshd_run_init(&run);
    assert_int_equal(meshd_params_set_text(&t, "pin_b", "3", &run), MESHD_OK);
    assert_int_equal(meshd_op_check(op, &t, &run), MESHD_E_PARAM);
    meshd_run_init(&run);
    assert_int_equal(meshd_params_set_text(&t, "method", "conformal", &run), MESHD_E_PARAM);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_planar_similarity),
        cmocka_unit_test(test_convex_weights_no_flips_generated),
        cmocka_unit_test(test_boundary_shapes),
        cmocka_unit_test(test_shared_disks_no_flips),
        cmocka_unit_test(test_distortion_anchors),
        cmocka_unit_test(test_abf_against_lscm),
        cmocka_unit_test(test_harmonic_flips_reported),
        cmocka_unit_test(test_fields),
        cmocka_unit_test(test_given_pins),
        cmocka_unit_test(test_free_pinning),
        cmocka_unit_test(test_refusals),
        cmocka_unit_test(test_components_packed),
        cmocka_unit_test(test_max_area_shrink_splits_charts),
        cmocka_unit_test(test_nonmanifold_split),
        cmocka_unit_test(test_cut_auto),
        cmocka_unit_test(test_allocation_failures),
        cmocka_unit_test(test_op_table),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
