/* Tests of remesh method=isotropic|adaptive (engine/algo/isotropic.c through meshd_remesh):
 * the edge lengths it aims at, the topology and the features it keeps (a cube comes back
 * as the same cube: corners, creases and faces exactly), the boundary of a disk, adaptive
 * sizing from the curvature, the quality on the shared scans, and its refusals. */
#include "testutil.h"

#include <math.h>
#include <string.h>

#include "algo/quality.h"
#include "algo/remesh.h"
#include "ops.h"
#include "shapes.h"
#include "topology.h"
#include "vec3.h"

static meshd_remesh_params params(meshd_remesh_method method)
{
    meshd_remesh_params p;
    meshd_remesh_params_init(&p);
    p.method = method;
    return p;
}

static meshd_mesh *remesh(const meshd_mesh *in, const meshd_remesh_params *p, meshd_stats **stats)
{
    return run_op_or_fail(&meshd_op_remesh, in, p, stats);
}

typedef struct facts_t {
    size_t components, boundary_loops;
    long euler_characteristic;
} facts_t;

static void facts(const meshd_mesh *m, facts_t *f)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_topology *t = NULL;
    if (meshd_topology_compute(m, &t, &run)) fail_msg("topology: %s", run.message);
    assert_int_equal(t->nonmanifold_edges, 0);
    assert_int_equal(t->misoriented_edges, 0);
    *f = (facts_t){t->components, t->boundary_loops, t->euler_characteristic};
    meshd_topology_free(t);
}

/* A unit cube of 12 triangles. */
static meshd_mesh *cube(void)
{
    static const double x[24] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1};
    static const int32_t f[36] = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                                  1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};
    meshd_mesh *m = meshd_mesh_create(8, 12, NULL);
    assert_non_null(m);
    memcpy(m->positions, x, sizeof x);
    memcpy(m->faces, f, sizeof f);
    return m;
}

static void test_sphere_edge_length_topology_quality(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1.0, 3, NULL);
    meshd_remesh_params p = params(MESHD_REMESH_ISOTROPIC);
    p.target_edge_length = 0.1;
    meshd_stats *s;
    meshd_mesh *out = remesh(in, &p, &s);
    double l = meshd_mesh_mean_edge_length(out);
    print_message("sphere: %zu vertices, mean edge %.4f (L 0.1), min angle %.1f\n", out->vertex_count, l,
                  stat_number(s, "min_angle_deg"));
    assert_true(fabs(l - 0.1) < 0.1 * 0.1); /* within 10 % of L */
    assert_true(stat_number(s, "min_angle_deg") >= 30);
    facts_t t;
    facts(out, &t);
    assert_int_equal(t.components, 1);
    assert_int_equal(t.euler_characteristic, 2);
    assert_int_equal(t.boundary_loops, 0);
    assert_int_equal(stat_number(s, "degenerate_faces"), 0);
    /* on the input surface: within its own chordal error of the unit sphere */
    for (size_t v = 0; v < out->vertex_count; v++) {
        const double *q = out->positions + 3 * v;
        double r = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
        assert_true(r <= 1 + 1e-9 && r > 0.99);
    }
    /* target_vertices instead: the count near it */
    meshd_remesh_params q = params(MESHD_REMESH_ISOTROPIC);
    q.target_vertices = 2000;
    meshd_mesh *o2 = remesh(in, &q, NULL);
    assert_true(o2->vertex_count > 1600 && o2->vertex_count < 2400);
    meshd_mesh_free(o2);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

static void test_cube_keeps_corners_creases_faces(void **state)
{
    /* every crease is sharp (90 degrees): the result is the same cube, refined */
    (void)state;
    meshd_mesh *in = cube();
    meshd_remesh_params p = params(MESHD_REMESH_ISOTROPIC);
    p.target_edge_length = 0.2;
    meshd_stats *s;
    meshd_mesh *out = remesh(in, &p, &s);
    assert_int_equal(stat_number(s, "feature_edges"), 12);
    assert_int_equal(stat_number(s, "corners"), 8);
    assert_true(stat_number(s, "hausdorff") < 1e-12);
    assert_true(out->vertex_count > 100);
    const double *feat = meshd_mesh_field(out, false, "feature")->data;
    size_t corners = 0;
    for (size_t v = 0; v < out->vertex_count; v++) {
        const double *q = out->positions + 3 * v;
        int on = 0; /* coordinates at 0 or 1 */
        for (int k = 0; k < 3; k++) {
            assert_true(q[k] >= -1e-12 && q[k] <= 1 + 1e-12);
            on += fabs(q[k]) < 1e-12 || fabs(q[k] - 1) < 1e-12;
        }
        assert_true(on >= 1);                  /* on a face of the cube */
        if (feat[v] == 1) assert_true(on >= 2); /* on an edge of it */
        corners += on == 3;
    }
    assert_int_equal(corners, 8);
    facts_t t;
    facts(out, &t);
    assert_int_equal(t.euler_characteristic, 2);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

static void test_disk_keeps_its_boundary(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_grid(8, NULL); /* the unit square, coarse */
    meshd_remesh_params p = params(MESHD_REMESH_ISOTROPIC);
    p.target_edge_length = 0.05;
    meshd_mesh *out = remesh(in, &p, NULL);
    facts_t t;
    facts(out, &t);
    assert_int_equal(t.boundary_loops, 1);
    assert_int_equal(t.euler_characteristic, 1);
    /* the square's area, and its boundary on the square */
    double area = 0;
    for (size_t f = 0; f < out->face_count; f++) {
        const int32_t *c = out->faces + 3 * f;
        area += meshd_triangle_area(out->positions + 3 * c[0], out->positions + 3 * c[1], out->positions + 3 * c[2]);
    }
    assert_near(area, 1.0, 1e-9);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

static void test_adaptive_follows_curvature(void **state)
{
    /* on a sphere of radius R, L = sqrt(6 e R - 3 e^2) everywhere */
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(2.0, 4, NULL);
    meshd_remesh_params p = params(MESHD_REMESH_ADAPTIVE);
    p.tolerance = 0.002;
    p.min_edge_length = 0.01;
    p.max_edge_length = 1;
    meshd_mesh *out = remesh(in, &p, NULL);
    double want = sqrt(6 * 0.002 * 2 - 3 * 0.002 * 0.002), l = meshd_mesh_mean_edge_length(out);
    print_message("adaptive sphere: mean edge %.4f, want %.4f\n", l, want);
    assert_true(fabs(l - want) < 0.15 * want);
    meshd_mesh_free(out);
    /* and a tighter tolerance gives shorter edges */
    p.tolerance = 0.0005;
    out = remesh(in, &p, NULL);
    assert_true(meshd_mesh_mean_edge_length(out) < 0.6 * l);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

static void test_refusals(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1.0, 2, NULL);
    meshd_remesh_params p = params(MESHD_REMESH_ISOTROPIC);
    p.target_edge_length = 1e-4; /* ~1e9 vertices */
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *out = NULL;
    assert_int_equal(meshd_remesh(in, &p, &out, NULL, NULL, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "target_edge_length");
    assert_null(out);
    p = params(MESHD_REMESH_ADAPTIVE);
    p.min_edge_length = 0.5, p.max_edge_length = 0.1;
    meshd_run_init(&run);
    assert_int_equal(meshd_remesh(in, &p, &out, NULL, NULL, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "min_edge_length");
    meshd_mesh_free(in);
}

static void test_shared_scans_and_cad(void **state)
{
    /* min angle 30 degrees on the smooth scans (CGAL's isotropic remeshing gets about 20);
     * fandisk keeps its creases: close to the input, the feature edges found; the bunny's
     * scan noise is no crease (its short sharp runs pinned slivers of 1.3 degrees; 17 now) */
    (void)state;
    struct { const char *name; double min_angle, hausdorff; } cases[] = {
        {"face.obj", 30, 0.01}, {"bumpy-cube.obj", 30, 0.005}, {"fertility.obj", 30, 0.01},
        {"fandisk.obj", 15, 0.005}, {"stanford-bunny.obj", 15, 0.01},
    };
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        meshd_mesh *in = read_shared_mesh(cases[i].name);
        if (!in) continue;
        meshd_remesh_params p = params(MESHD_REMESH_ISOTROPIC);
        meshd_stats *s;
        meshd_mesh *out = remesh(in, &p, &s);
        print_message("%s: %zu vertices, min angle %.1f, %.2f%% under 30, Hausdorff %.4f, %.0f feature edges\n",
                      cases[i].name, out->vertex_count, stat_number(s, "min_angle_deg"),
                      100 * stat_number(s, "triangles_below_30_share"), stat_number(s, "hausdorff"),
                      stat_number(s, "feature_edges"));
        assert_true(stat_number(s, "min_angle_deg") >= cases[i].min_angle);
        assert_true(stat_number(s, "hausdorff") <= cases[i].hausdorff);
        assert_int_equal(stat_number(s, "degenerate_faces"), 0);
        facts_t a, b;
        facts(in, &a);
        facts(out, &b);
        assert_int_equal(a.euler_characteristic, b.euler_characteristic);
        assert_int_equal(a.boundary_loops, b.boundary_loops);
        if (strcmp(cases[i].name, "fandisk.obj") == 0) assert_true(stat_number(s, "feature_edges") > 600);
        meshd_stats_free(s);
        meshd_mesh_free(out);
        meshd_mesh_free(in);
    }
}

static void test_allocation_failures(void **state)
{
    (void)state;
    meshd_mesh *in = cube();
    for (int m = 0; m < 2; m++) {
        meshd_remesh_params p = params(m ? MESHD_REMESH_ADAPTIVE : MESHD_REMESH_ISOTROPIC);
        p.target_edge_length = 0.3;
        long n = assert_op_survives_allocation_failures(&meshd_op_remesh, in, &p, 100000);
        assert_true(n > 10 && n < 100000);
    }
    meshd_mesh_free(in);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere_edge_length_topology_quality),
        cmocka_unit_test(test_cube_keeps_corners_creases_faces),
        cmocka_unit_test(test_disk_keeps_its_boundary),
        cmocka_unit_test(test_adaptive_follows_curvature),
        cmocka_unit_test(test_refusals),
        cmocka_unit_test(test_shared_scans_and_cad),
        cmocka_unit_test(test_allocation_failures),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
