/* Tests of engine/remesh: the guarantees of the remesh operation (importance-map
 * remeshing): vertex count near the target, topology kept (closed inputs come back closed,
 * seams stitched), a plane stays a plane, curvature weighting concentrates vertices where
 * |H| is high, the Hausdorff distance falls as the target grows, triangle quality on the
 * shared scans, no NaN, clean failure on bad parameters, cancel and every allocation. */
#include "testutil.h"

#include <stdatomic.h>
#include <stdbool.h>
#include <string.h>

#include "alloc.h"
#include "ops.h"
#include "algo/remesh.h"
#include "io/png.h"
#include "shapes.h"
#include "topology.h"

static meshd_remesh_params params(size_t target)
{
    meshd_remesh_params p;
    meshd_remesh_params_init(&p);
    p.target_vertices = target;
    return p;
}

static meshd_mesh *remesh(const meshd_mesh *in, const meshd_remesh_params *p, meshd_stats **stats)
{
    return run_op_or_fail(&meshd_op_remesh, in, p, stats);
}

/* Output is a manifold with the topology of the input (components, loops, chi), finite,
 * without degenerate triangles, every field finite. */
static void assert_same_topology(const meshd_mesh *in, const meshd_mesh *out)
{
    meshd_topology *a = NULL, *b = NULL;
    assert_int_equal(meshd_topology_compute(in, &a, NULL), MESHD_OK);
    assert_int_equal(meshd_topology_compute(out, &b, NULL), MESHD_OK);
    assert_non_null(a);
    assert_non_null(b);
    assert_int_equal(b->nonmanifold_edges, 0);
    assert_int_equal(b->nonmanifold_vertices, 0);
    assert_int_equal(b->components, a->components);
    assert_int_equal(b->boundary_loops, a->boundary_loops);
    assert_int_equal(b->euler_characteristic, a->euler_characteristic);
    assert_true(b->orientable);
    assert_int_equal(b->degenerate_faces, 0);
    meshd_topology_free(a);
    meshd_topology_free(b);
    for (size_t i = 0; i < 3 * out->vertex_count; i++) assert_true(isfinite(out->positions[i]));
    for (size_t k = 0; k < out->vertex_fields.count; k++) {
        const meshd_field *f = &out->vertex_fields.items[k];
        for (size_t i = 0; i < f->dims * out->vertex_count; i++)
            if (!isfinite(f->data[i])) fail_msg("field %s[%zu] is not finite", f->name, i);
    }
}

static void assert_count_near(const meshd_mesh *out, size_t target)
{
    double err = fabs((double)out->vertex_count - (double)target) / (double)target;
    if (err > 0.05) fail_msg("%zu vertices for a target of %zu", out->vertex_count, target);
}

/* outward orientation kept: the signed volume of a closed output has the input's sign */
static double signed_volume(const meshd_mesh *m)
{
    double v = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        const double *a = m->positions + 3 * m->faces[3 * f], *b = m->positions + 3 * m->faces[3 * f + 1],
                     *c = m->positions + 3 * m->faces[3 * f + 2];
        v += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
              a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
    }
    return v;
}

/* A jittered planar grid remeshes to a planar disk: z = 0 exactly, boundary on the square,
 * the count near the target, good triangles. */
static void test_plane_stays_plane(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_grid(40, NULL);
    uint64_t seed = 7;
    for (size_t v = 0; v < in->vertex_count; v++) {
        double *p = in->positions + 3 * v;
        if (p[0] > 0 && p[0] < 1 && p[1] > 0 && p[1] < 1) {
            p[0] += 0.3 / 40 * (meshd_shape_random(&seed) - 0.5);
            p[1] += 0.3 / 40 * (meshd_shape_random(&seed) - 0.5);
        }
    }
    meshd_remesh_params p = params(1500);
    meshd_stats *s;
    meshd_mesh *out = remesh(in, &p, &s);
    assert_same_topology(in, out);
    assert_count_near(out, 1500);
    for (size_t v = 0; v < out->vertex_count; v++) {
        const double *q = out->positions + 3 * v;
        assert_true(q[2] == 0);
        assert_true(q[0] >= -1e-12 && q[0] <= 1 + 1e-12 && q[1] >= -1e-12 && q[1] <= 1 + 1e-12);
    }
    print_message("plane: %zu vertices, min angle %.2f, %.4f%% under 30\n", out->vertex_count,
                  stat_number(s, "min_angle_deg"), 100 * stat_number(s, "triangles_below_30_share"));
    assert_true(stat_number(s, "min_angle_deg") >= 20);
    assert_true(stat_number(s, "triangles_below_30_share") < 0.01);
    assert_true(stat_number(s, "hausdorff") < 1e-9);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

/* Closed and multiply-bounded inputs: the seam is stitched, so the output is closed (or has
 * the input's loops) with the same chi, consistently oriented the same way. */
static void test_closed_and_cut_topologies(void **state)
{
    (void)state;
    meshd_mesh *shapes[3] = {
        meshd_shape_sphere(1, 4, NULL),
        meshd_shape_torus(1, 0.4, 64, 24, 0.2, true, 5, NULL),
        meshd_shape_cylinder(0.5, 1.5, 48, 24, NULL),
    };
    const char *names[3] = {"sphere", "torus", "cylinder"};
    for (int k = 0; k < 3; k++) {
        meshd_remesh_params p = params(2000);
        meshd_stats *s;
        meshd_mesh *out = remesh(shapes[k], &p, &s);
        print_message("%s: %zu vertices, seam %g edges, min angle %.2f, %.3f%% under 30, "
                      "hausdorff %.4f%%\n", names[k], out->vertex_count, stat_number(s, "seam_edges"),
                      stat_number(s, "min_angle_deg"), 100 * stat_number(s, "triangles_below_30_share"),
                      100 * stat_number(s, "hausdorff"));
        assert_same_topology(shapes[k], out);
        assert_count_near(out, 2000);
        assert_true(stat_number(s, "min_angle_deg") >= 20);
        assert_true(stat_number(s, "triangles_below_30_share") < 0.02);
        if (k < 2) assert_true(signed_volume(out) * signed_volume(shapes[k]) > 0);
        if (k == 0)
            for (size_t v = 0; v < out->vertex_count; v++) {
                const double *q = out->positions + 3 * v;
                assert_near(sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]), 1, 2e-3);
            }
        meshd_stats_free(s);
        meshd_mesh_free(out);
        meshd_mesh_free(shapes[k]);
    }
}

/* A bumpy height field z = a sin(kx) sin(ky) over the unit square; |H| analytic. */
static double bump_z(double x, double y) { return 0.04 * sin(12 * x) * sin(12 * y); }
static double bump_absH(double x, double y)
{
    double a = 0.04, k = 12;
    double zx = a * k * cos(k * x) * sin(k * y), zy = a * k * sin(k * x) * cos(k * y);
    double zxx = -a * k * k * sin(k * x) * sin(k * y), zyy = zxx;
    double zxy = a * k * k * cos(k * x) * cos(k * y);
    double num = (1 + zy * zy) * zxx - 2 * zx * zy * zxy + (1 + zx * zx) * zyy;
    return fabs(num) / (2 * pow(1 + zx * zx + zy * zy, 1.5));
}

/* Share of the output's vertices where |H| is above the median of |H| over the surface. */
static double share_high_curvature(const meshd_mesh *m, double threshold)
{
    size_t n = 0;
    for (size_t v = 0; v < m->vertex_count; v++) {
        const double *q = m->positions + 3 * v;
        n += bump_absH(q[0], q[1]) > threshold;
    }
    return (double)n / (double)m->vertex_count;
}

static void test_curvature_weight_concentrates(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_grid(100, NULL);
    for (size_t v = 0; v < in->vertex_count; v++) {
        double *q = in->positions + 3 * v;
        q[2] = bump_z(q[0], q[1]);
    }
    /* the threshold: the median of |H| over the faces (equal areas in xy) */
    double *hs = malloc(in->face_count * sizeof *hs);
    for (size_t f = 0; f < in->face_count; f++) {
        double x = 0, y = 0;
        for (int k = 0; k < 3; k++) x += in->positions[3 * in->faces[3 * f + k]] / 3, y += in->positions[3 * in->faces[3 * f + k] + 1] / 3;
        hs[f] = bump_absH(x, y);
    }
    qsort(hs, in->face_count, sizeof *hs, cmp_double);
    double thr = hs[in->face_count / 2];
    free(hs);
    meshd_remesh_params p = params(3000);
    meshd_stats *su, *sw;
    meshd_mesh *u = remesh(in, &p, &su);
    p.curvature_weight = 3;
    p.curvature = MESHD_REMESH_CURV_MEAN;
    meshd_mesh *w = remesh(in, &p, &sw);
    double hu = share_high_curvature(u, thr), hw = share_high_curvature(w, thr);
    print_message("bumps: share of vertices where |H| > median: uniform %.3f, weighted %.3f; "
                  "weighted min angle %.2f, %.3f%% under 30\n", hu, hw, stat_number(sw, "min_angle_deg"),
                  100 * stat_number(sw, "triangles_below_30_share"));
    assert_true(hu > 0.40 && hu < 0.60);
    assert_true(hw > hu + 0.08);
    assert_count_near(u, 3000);
    assert_count_near(w, 3000);
    assert_same_topology(in, w);
    /* the density varies smoothly here: the same quality bounds */
    assert_true(stat_number(sw, "min_angle_deg") >= 20);
    assert_true(stat_number(sw, "triangles_below_30_share") < 0.01);
    /* the importance field is the requested relative density: higher where |H| is */
    const meshd_field *imp = meshd_mesh_field(w, false, "importance");
    assert_non_null(imp);
    double hi_sum = 0, lo_sum = 0;
    size_t hi_n = 0, lo_n = 0;
    for (size_t v = 0; v < w->vertex_count; v++) {
        const double *q = w->positions + 3 * v;
        if (bump_absH(q[0], q[1]) > thr) hi_sum += imp->data[v], hi_n++;
        else lo_sum += imp->data[v], lo_n++;
    }
    assert_true(hi_sum / hi_n > 1.5 * lo_sum / lo_n);
    meshd_stats_free(su), meshd_stats_free(sw);
    meshd_mesh_free(u), meshd_mesh_free(w), meshd_mesh_free(in);
}

/* On bumpy-cube, curvature weighting puts more vertices per area where |H| is high. */
static void test_curvature_weight_bumpy_cube(void **state)
{
    (void)state;
    meshd_mesh *in = read_shared_mesh("bumpy-cube.obj");
    if (!in) return;
    meshd_remesh_params p = params(4000);
    p.measure_distance = false;
    meshd_stats *su, *sw;
    meshd_mesh *u = remesh(in, &p, &su);
    p.curvature_weight = 2;
    meshd_mesh *w = remesh(in, &p, &sw);
    assert_same_topology(in, u);
    assert_same_topology(in, w);
    /* the importance field of the weighted run marks where c is high; compare the two
     * runs' vertex counts over the region the weighted run marks above its mean (1) */
    const meshd_field *imp = meshd_mesh_field(w, false, "importance");
    size_t whigh = 0;
    for (size_t v = 0; v < w->vertex_count; v++) whigh += imp->data[v] > 1.5;
    /* the uniform run's vertices in the same region: nearest weighted vertex's importance */
    size_t uhigh = 0;
    for (size_t v = 0; v < u->vertex_count; v++) {
        const double *q = u->positions + 3 * v;
        double best = INFINITY;
        size_t bi = 0;
        for (size_t k = 0; k < w->vertex_count; k++) {
            const double *r = w->positions + 3 * k;
            double d = (q[0] - r[0]) * (q[0] - r[0]) + (q[1] - r[1]) * (q[1] - r[1]) + (q[2] - r[2]) * (q[2] - r[2]);
            if (d < best) best = d, bi = k;
        }
        uhigh += imp->data[bi] > 1.5;
    }
    print_message("bumpy-cube: vertices where the weighted importance > 1.5: uniform %zu, weighted %zu\n",
                  uhigh, whigh);
    assert_true((double)whigh > 1.3 * (double)uhigh);
    meshd_stats_free(su), meshd_stats_free(sw);
    meshd_mesh_free(u), meshd_mesh_free(w), meshd_mesh_free(in);
}

/* The distance to the input falls as the target grows. */
static void test_hausdorff_falls_with_target(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_torus(1, 0.4, 96, 40, 0.1, false, 2, NULL);
    double prev = INFINITY;
    size_t targets[3] = {400, 1600, 6400};
    for (int k = 0; k < 3; k++) {
        meshd_remesh_params p = params(targets[k]);
        meshd_stats *s;
        meshd_mesh *out = remesh(in, &p, &s);
        double h = stat_number(s, "hausdorff");
        print_message("torus at %zu: hausdorff %.5f of the diagonal\n", targets[k], h);
        assert_true(h < prev);
        assert_true(h < 0.05);
        prev = h;
        meshd_stats_free(s);
        meshd_mesh_free(out);
    }
    meshd_mesh_free(in);
}

/* The bounds on the scans, uniform sampling at 10k vertices: min angle >= 20,
 * under 1 % of triangles with an angle below 30, Hausdorff under 1 % of the diagonal, the
 * count within 5 %, the topology kept, and better triangles than the input's. */
static void test_quality_on_scans(void **state)
{
    (void)state;
    const char *names[] = {"face.obj", "stanford-bunny.obj", "spot.obj"};
    for (int k = 0; k < 3; k++) {
        meshd_mesh *in = read_shared_mesh(names[k]);
        if (!in) continue;
        meshd_remesh_params p = params(10000);
        meshd_stats *s;
        meshd_mesh *out = remesh(in, &p, &s);
        print_message("%s: %zu vertices, min angle %.2f (input %.2f), %.3f%% under 30 (input "
                      "%.1f%%), hausdorff %.3f%%, %.2f s\n", names[k], out->vertex_count,
                      stat_number(s, "min_angle_deg"), stat_number(s, "input_min_angle_deg"),
                      100 * stat_number(s, "triangles_below_30_share"),
                      100 * stat_number(s, "input_triangles_below_30_share"),
                      100 * stat_number(s, "hausdorff"),
                      stat_number(s, "time_parameterize_s") + stat_number(s, "time_importance_s") +
                          stat_number(s, "time_sampling_s") + stat_number(s, "time_lloyd_s") +
                          stat_number(s, "time_delaunay_s") + stat_number(s, "time_lift_s") +
                          stat_number(s, "time_improve_s"));
        assert_same_topology(in, out);
        assert_count_near(out, 10000);
        assert_true(stat_number(s, "min_angle_deg") >= 20);
        assert_true(stat_number(s, "triangles_below_30_share") < 0.01);
        assert_true(stat_number(s, "hausdorff") < 0.01);
        assert_true(stat_number(s, "min_angle_deg") > stat_number(s, "input_min_angle_deg"));
        assert_true(stat_number(s, "triangles_below_30_share") < stat_number(s, "input_triangles_below_30_share"));
        meshd_stats_free(s);
        meshd_mesh_free(out);
        meshd_mesh_free(in);
    }
}

/* The map picture: a PNG with the right header and size. */
static void test_importance_png(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 3, NULL);
    meshd_remesh_params p = params(500);
    p.resolution = 64;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *out = NULL;
    double *map = NULL;
    assert_int_equal(meshd_remesh(in, &p, &out, &map, NULL, &run), MESHD_OK);
    double sum = 0;
    for (size_t i = 0; i < 64 * 64; i++) {
        assert_true(map[i] >= 0 && isfinite(map[i]));
        sum += map[i];
    }
    /* the map holds the interior vertex budget */
    assert_true(sum > 300 && sum <= 500);
    unsigned char *png = NULL;
    size_t size = 0;
    assert_int_equal(meshd_png_map(map, 64, 64, &png, &size, &run), MESHD_OK);
    assert_memory_equal(png, "\x89PNG\r\n\x1a\n", 8);
    assert_memory_equal(png + 12, "IHDR", 4);
    assert_int_equal(png[19], 64);
    assert_true(size > 64 * 64 * 3);
    assert_memory_equal(png + size - 8, "IEND", 4);
    meshd_free(png);
    meshd_free(map);
    meshd_mesh_free(out);
    /* two spheres: the map is still resolution^2 pixels (the larger piece's, resampled from
     * its share of the pixels), holding about that piece's interior budget */
    meshd_mesh *two = mesh_join(in, meshd_shape_sphere(0.5, 3, NULL), 3.0);
    map = NULL;
    assert_int_equal(meshd_remesh(two, &p, &out, &map, NULL, &run), MESHD_OK);
    sum = 0;
    for (size_t i = 0; i < 64 * 64; i++) {
        assert_true(map[i] >= 0 && isfinite(map[i]));
        sum += map[i];
    }
    print_message("two spheres: the larger one's map holds %.0f of its 400 vertices\n", sum);
    assert_true(sum > 250 && sum <= 400);
    meshd_free(map);
    meshd_mesh_free(out);
    meshd_mesh_free(two);
}

/* Several pieces in one job: each remeshed with its share of the budget by area, keeping
 * its topology; a piece too small for its share is kept as it is and counted. */
static void test_pieces_each_remeshed(void **state)
{
    (void)state;
    meshd_mesh *grid = meshd_shape_grid(24, NULL); /* a square of side 4: about the torus' area */
    for (size_t k = 0; k < 3 * grid->vertex_count; k++) grid->positions[k] *= 4;
    meshd_mesh *torus = meshd_shape_torus(1, 0.4, 48, 24, 0, false, 1, NULL); /* closed, genus 1 */
    meshd_mesh *m = mesh_join(mesh_join(grid, torus, 3.0), mesh_triangle(), 7.0);
    for (size_t k = 0; k < 9; k++) m->positions[3 * (m->vertex_count - 3) + k] *= 0.01; /* tiny */
    meshd_remesh_params p = params(3000);
    meshd_stats *s;
    meshd_mesh *out = remesh(m, &p, &s);
    assert_int_equal(stat_number(s, "pieces"), 3);
    assert_int_equal(stat_number(s, "pieces_kept"), 1);
    assert_int_equal(stat_number(s, "faces_kept"), 1);
    assert_same_topology(m, out);
    double n = (double)out->vertex_count;
    print_message("3 pieces: %.0f vertices, min angle %.1f\n", n, stat_number(s, "min_angle_deg"));
    assert_true(fabs(n - 3000) < 0.05 * 3000);
    assert_true(stat_number(s, "min_angle_deg") >= 20);
    assert_true(stat_number(s, "hausdorff") < 0.01);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(m);
    /* a big pillow of two faces back to back (closed, no volume) cannot be remeshed with its
     * topology: as a handful of faces it is kept as it is, and the rest remeshed */
    double pos[9] = {0, 0, 0, 4, 0, 0, 0, 4, 0};
    int32_t faces[6] = {0, 1, 2, 0, 2, 1};
    meshd_mesh *grid2 = meshd_shape_grid(24, NULL);
    for (size_t k = 0; k < 3 * grid2->vertex_count; k++) grid2->positions[k] *= 4;
    m = mesh_join(grid2, mesh_of(3, pos, 2, faces), 6.0);
    out = remesh(m, &p, &s);
    assert_int_equal(stat_number(s, "pieces"), 2);
    assert_int_equal(stat_number(s, "pieces_kept"), 1);
    assert_int_equal(stat_number(s, "faces_kept"), 2);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(m);
}

/* Bad parameters name the parameter; refused topologies say why; *out untouched. */
static void test_refusals(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 2, NULL);
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *out = (meshd_mesh *)0x1;
    meshd_remesh_params p = params(10);
    assert_int_equal(meshd_remesh(in, &p, &out, NULL, NULL, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "target_vertices");
    meshd_run_init(&run);
    p = params(500);
    p.resolution = 3;
    assert_int_equal(meshd_remesh(in, &p, &out, NULL, NULL, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "resolution");
    assert_ptr_equal(out, (meshd_mesh *)0x1);
    /* five triangles apart: each would get 20 vertices, too few to keep a shape */
    meshd_mesh *five = mesh_triangle();
    for (int i = 0; i < 4; i++) five = mesh_join(five, mesh_triangle(), 3.0);
    meshd_run_init(&run);
    p = params(100);
    assert_int_equal(meshd_remesh(five, &p, &out, NULL, NULL, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "target_vertices");
    print_message("five triangles: %s\n", run.message);
    assert_ptr_equal(out, (meshd_mesh *)0x1);
    meshd_mesh_free(five);
    /* the operation table: defaults and the bounds of the declaration */
    const meshd_op *op = meshd_ops_find("remesh");
    assert_non_null(op);
    meshd_params t;
    meshd_params_init(&t, op);
    assert_string_equal(meshd_params_choice(&t, "curvature"), "total");
    assert_near(meshd_params_get(&t, "curvature_weight"), 0, 0);
    meshd_run_init(&run);
    assert_int_equal(meshd_params_set_text(&t, "target_vertices", "50", &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "target_vertices");
    meshd_mesh_free(in);
}

static void test_cancel(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 3, NULL);
    meshd_run run;
    meshd_run_init(&run);
    atomic_int cancel = 1;
    run.cancel = &cancel;
    meshd_mesh *out = (meshd_mesh *)0x1;
    meshd_remesh_params p = params(500);
    assert_int_equal(meshd_remesh(in, &p, &out, NULL, NULL, &run), MESHD_E_CANCELED);
    assert_ptr_equal(out, (meshd_mesh *)0x1);
    meshd_mesh_free(in);
}

/* Every allocation failure gives MESHD_E_NOMEM with *out untouched (the leak check is the
 * sanitizer build's), on a closed input (cut, seam) with curvature weighting. */
static void test_allocation_failures(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 2, NULL);
    meshd_remesh_params p = params(200);
    p.curvature_weight = 1;
    p.resolution = 64;
    p.lloyd_iterations = 2;
    long n;
    for (n = 0; n < 200000; n++) {
        meshd_run run;
        meshd_run_init(&run);
        meshd_stats *s = meshd_stats_create(NULL);
        meshd_mesh *out = (meshd_mesh *)0x1;
        double *map = (double *)0x1;
        meshd_alloc_fail_at(n);
        meshd_status st = meshd_remesh(in, &p, &out, &map, s, &run);
        meshd_alloc_fail_at(-1);
        meshd_stats_free(s);
        if (st == MESHD_OK) {
            meshd_mesh_free(out);
            meshd_free(map);
            break;
        }
        if (st != MESHD_E_NOMEM) fail_msg("allocation %ld: %s (%s)", n, run.message, meshd_status_name(st));
        assert_ptr_equal(out, (meshd_mesh *)0x1);
        assert_ptr_equal(map, (double *)0x1);
    }
    print_message("remesh: %ld allocations\n", n);
    assert_true(n > 20 && n < 200000);
    meshd_mesh_free(in);
}

/* A wavy square with ten one-cell holes: LSCM of the cut disk overlaps itself where a seam
 * meets a hole. Remesh then lays it out over the charts parameterize splits it into, the
 * seams between them shared: the result keeps the 11 loops. (It was once refused, and
 * before that an "internal error" saying "18446744073709551615 boundary segments still
 * cross".) */
static void test_a_map_that_overlaps_itself_is_remeshed_over_charts(void **state)
{
    (void)state;
    const int n = 40;
    double *pos = malloc(3 * (size_t)(n + 1) * (n + 1) * sizeof(double));
    int32_t *faces = malloc(6 * (size_t)n * n * sizeof(int32_t));
    for (int i = 0; i <= n; i++)
        for (int j = 0; j <= n; j++) {
            double *p = pos + 3 * (i * (n + 1) + j);
            p[0] = (double)i / n, p[1] = (double)j / n, p[2] = 0.01 * ((i * 7 + j * 3) % 5);
        }
    size_t nf = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            bool hole = false;
            for (int h = 0; h < 10; h++) {
                int hx = 6 + 8 * (h / 3), hy = 6 + 8 * (h % 3);
                hole |= i == hx && j == hy;
            }
            if (hole) continue;
            int32_t a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
            int32_t t[6] = {a, c, d, a, d, b};
            memcpy(faces + 3 * nf, t, sizeof t);
            nf += 2;
        }
    meshd_mesh *in = mesh_of((size_t)(n + 1) * (n + 1), pos, nf, faces);
    free(pos), free(faces);
    meshd_remesh_params p = params(2000);
    meshd_run run;
    meshd_run_init(&run);
    meshd_stats *s = meshd_stats_create(NULL);
    meshd_mesh *out = NULL;
    if (meshd_remesh(in, &p, &out, NULL, s, &run) != MESHD_OK) fail_msg("remesh: %s", run.message);
    assert_same_topology(in, out);
    print_message("ten holes: %.0f charts, %zu vertices, min angle %.1f, %.2f%% under 30, "
                  "Hausdorff %.3f%%\n", stat_number(s, "charts"), out->vertex_count,
                  stat_number(s, "min_angle_deg"), 100 * stat_number(s, "triangles_below_30_share"),
                  100 * stat_number(s, "hausdorff"));
    /* 2,000 vertices over a dozen charts' seams: below the bar of the clean meshes (measured
     * 15 degrees, 1.4 % under 30, Hausdorff 1.4 %), asserted with a margin */
    assert_true(stat_number(s, "charts") > 1);
    assert_true(stat_number(s, "min_angle_deg") > 10);
    assert_true(stat_number(s, "triangles_below_30_share") < 0.03);
    assert_true(stat_number(s, "hausdorff") < 0.03);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plane_stays_plane),
        cmocka_unit_test(test_closed_and_cut_topologies),
        cmocka_unit_test(test_curvature_weight_concentrates),
        cmocka_unit_test(test_curvature_weight_bumpy_cube),
        cmocka_unit_test(test_hausdorff_falls_with_target),
        cmocka_unit_test(test_quality_on_scans),
        cmocka_unit_test(test_importance_png),
        cmocka_unit_test(test_refusals),
        cmocka_unit_test(test_pieces_each_remeshed),
        cmocka_unit_test(test_cancel),
        cmocka_unit_test(test_allocation_failures),
        cmocka_unit_test(test_a_map_that_overlaps_itself_is_remeshed_over_charts),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
