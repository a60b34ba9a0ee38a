/* Tests of engine/algo/simplify.c: quadric simplification keeps what its users rely on. */
#include "testutil.h"

#include <string.h>

#include "alloc.h"
#include "algo/simplify.h"
#include "shapes.h"
#include "topology.h"

static meshd_mesh *simplify(const meshd_mesh *in, const meshd_simplify_params *p, meshd_stats **stats)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_stats *s = meshd_stats_create(NULL);
    meshd_mesh *out = NULL;
    if (meshd_simplify(in, p, &out, s, &run) != MESHD_OK) fail_msg("simplify: %s", run.message);
    if (stats)
        *stats = s;
    else
        meshd_stats_free(s);
    return out;
}

static meshd_simplify_params ratio(double r)
{
    meshd_simplify_params p;
    meshd_simplify_params_init(&p);
    p.target_ratio = r;
    return p;
}

/* The facts that must not change: components, boundary loops, chi, manifoldness. */
static void assert_same_topology(const meshd_mesh *a, const meshd_mesh *b)
{
    meshd_topology *ta = NULL, *tb = NULL;
    assert_int_equal(meshd_topology_compute(a, &ta, NULL), MESHD_OK);
    assert_int_equal(meshd_topology_compute(b, &tb, NULL), MESHD_OK);
    assert_int_equal(tb->components, ta->components);
    assert_int_equal(tb->boundary_loops, ta->boundary_loops);
    assert_int_equal(tb->euler_characteristic, ta->euler_characteristic);
    assert_int_equal(tb->nonmanifold_edges, ta->nonmanifold_edges);
    assert_int_equal(tb->misoriented_edges, 0);
    meshd_topology_free(ta);
    meshd_topology_free(tb);
}

/* A plane stays the plane, its boundary the square's, and the target is met. */
static void test_plane_keeps_plane_and_boundary(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_grid(40, NULL); /* the unit square, z = 0 */
    meshd_simplify_params p = ratio(0.05);
    meshd_stats *s;
    meshd_mesh *out = simplify(in, &p, &s);
    print_message("plane: %zu -> %zu faces, max error %.3g\n", in->face_count, out->face_count,
                  stat_number(s, "max_error"));
    assert_true(out->face_count <= (size_t)(0.05 * (double)in->face_count + 0.5));
    assert_int_equal(stat_number(s, "target_reached"), 1);
    assert_same_topology(in, out);
    size_t nb = 0;
    bool *b = boundary_flags(out, &nb);
    for (size_t v = 0; v < out->vertex_count; v++) {
        const double *x = out->positions + 3 * v;
        assert_true(fabs(x[2]) < 1e-12);
        if (b[v]) /* on the square's sides */
            assert_true(fabs(x[0]) < 1e-12 || fabs(x[0] - 1) < 1e-12 || fabs(x[1]) < 1e-12 || fabs(x[1] - 1) < 1e-12);
    }
    /* the four corners survive */
    int corners = 0;
    for (size_t v = 0; v < out->vertex_count; v++) {
        const double *x = out->positions + 3 * v;
        corners += (fabs(x[0]) < 1e-12 || fabs(x[0] - 1) < 1e-12) && (fabs(x[1]) < 1e-12 || fabs(x[1] - 1) < 1e-12);
    }
    assert_int_equal(corners, 4);
    free(b);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

/* Closed surfaces of genus 0 and 1: the topology is kept, no face turns over (every normal
 * points away from the centre of the sphere), the volume stays close, the Hausdorff
 * distance is small and reported. */
static void test_closed_surfaces_keep_topology_and_orientation(void **state)
{
    (void)state;
    meshd_mesh *sphere = meshd_shape_sphere(1, 5, NULL); /* 20,480 faces */
    meshd_simplify_params p = ratio(0.02);
    meshd_stats *s;
    meshd_mesh *out = simplify(sphere, &p, &s);
    assert_same_topology(sphere, out);
    for (size_t f = 0; f < out->face_count; f++) {
        const int32_t *t = out->faces + 3 * f;
        const double *a = out->positions + 3 * t[0], *b = out->positions + 3 * t[1], *c = out->positions + 3 * t[2];
        double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
        double g[3] = {a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]};
        assert_true(n[0] * g[0] + n[1] * g[1] + n[2] * g[2] > 0);
    }
    double v0 = meshd_mesh_volume(sphere, NULL), v1 = meshd_mesh_volume(out, NULL);
    print_message("sphere: %zu -> %zu faces, volume %.4f -> %.4f, Hausdorff %.4f, min angle %.1f\n",
                  sphere->face_count, out->face_count, v0, v1, stat_number(s, "hausdorff"),
                  stat_number(s, "min_angle_deg"));
    assert_true(fabs(v1 / v0 - 1) < 0.02);
    assert_true(stat_number(s, "hausdorff") < 0.01);
    assert_true(stat_number(s, "min_angle_deg") > 1);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh *torus = meshd_shape_torus(1, 0.4, 96, 48, 0, false, 1, NULL);
    out = simplify(torus, &p, NULL);
    assert_same_topology(torus, out); /* genus 1 */
    assert_true(out->face_count < torus->face_count / 10);
    meshd_mesh_free(out);
    meshd_mesh_free(torus);
    meshd_mesh_free(sphere);
}

/* The fields go along: a linear field stays close to linear at the new positions. */
static void test_fields_are_carried(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 4, NULL);
    double *f = meshd_mesh_add_field(in, false, "height", 1, NULL);
    for (size_t v = 0; v < in->vertex_count; v++) f[v] = in->positions[3 * v + 2];
    meshd_simplify_params p = ratio(0.1);
    meshd_mesh *out = simplify(in, &p, NULL);
    const meshd_field *g = meshd_mesh_field(out, false, "height");
    assert_non_null(g);
    double worst = 0;
    for (size_t v = 0; v < out->vertex_count; v++) worst = fmax(worst, fabs(g->data[v] - out->positions[3 * v + 2]));
    print_message("height field, interpolated: worst difference %.4f of the radius\n", worst);
    assert_true(worst < 0.05);
    meshd_mesh_free(out);
    /* in the quadrics (Hoppe 1999) the new vertex takes the field's best value there:
     * closer to the height at its position; an id field keeps input values exactly */
    double *id = meshd_mesh_add_field(in, false, "source_vertex", 1, NULL);
    for (size_t v = 0; v < in->vertex_count; v++) id[v] = (double)v;
    p.attribute_weight = 0.1;
    meshd_stats *s;
    out = simplify(in, &p, &s);
    g = meshd_mesh_field(out, false, "height");
    const meshd_field *ids = meshd_mesh_field(out, false, "source_vertex");
    double worst_q = 0;
    for (size_t v = 0; v < out->vertex_count; v++) {
        worst_q = fmax(worst_q, fabs(g->data[v] - out->positions[3 * v + 2]));
        double k = ids->data[v];
        assert_true(k == floor(k) && k >= 0 && k < (double)in->vertex_count);
    }
    print_message("height field in the quadrics: worst difference %.4f, Hausdorff %.4f\n", worst_q,
                  stat_number(s, "hausdorff"));
    assert_true(worst_q < worst);
    assert_true(stat_number(s, "hausdorff") < 0.02);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

/* max_error stops early, and says so; an unreachable target is not an error. */
static void test_max_error_and_unreachable_targets(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 4, NULL);
    meshd_simplify_params p = ratio(0.01);
    p.max_error = 1e-3;
    meshd_stats *s;
    meshd_mesh *out = simplify(in, &p, &s);
    assert_int_equal(stat_number(s, "target_reached"), 0);
    assert_true(stat_number(s, "max_error") <= 1e-3);
    assert_true(out->face_count > 0.01 * (double)in->face_count);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    /* a tetrahedron cannot lose a face and stay a closed surface */
    meshd_mesh *tet = mesh_tetrahedron();
    p = ratio(0);
    out = simplify(tet, &p, &s);
    assert_int_equal(out->face_count, 4);
    assert_int_equal(stat_number(s, "target_reached"), 0);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(tet);
    meshd_mesh_free(in);
}

/* A part must not vanish through a vertex or a non-manifold edge: three triangles on one
 * edge (a fin) and two sharing only a vertex (a bowtie) keep every face even at target 0
 * (a collapse there would drop the triangles hanging on it). */
static void test_hanging_triangles_do_not_vanish(void **state)
{
    (void)state;
    double bow_pos[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0};
    int32_t bow_faces[6] = {0, 1, 2, 0, 3, 4};
    meshd_mesh *meshes[2] = {mesh_three_on_edge(), mesh_of(5, bow_pos, 2, bow_faces)};
    for (int i = 0; i < 2; i++) {
        meshd_simplify_params p = ratio(0);
        meshd_stats *s;
        meshd_mesh *out = simplify(meshes[i], &p, &s);
        assert_int_equal(out->face_count, meshes[i]->face_count);
        assert_int_equal(stat_number(s, "target_reached"), 0);
        meshd_stats_free(s);
        meshd_mesh_free(out);
        meshd_mesh_free(meshes[i]);
    }
}

/* Colours are measurements, not ids, even when integers (PLY uchar): they are interpolated
 * (or weighed), and stay within the input's range. */
static void test_integer_colours_are_interpolated(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 4, NULL);
    double *red = meshd_mesh_add_field(in, false, "red", 1, NULL);
    for (size_t v = 0; v < in->vertex_count; v++) red[v] = round(127.5 * (in->positions[3 * v] + 1));
    meshd_simplify_params p = ratio(0.05);
    meshd_mesh *out = simplify(in, &p, NULL);
    const meshd_field *r = meshd_mesh_field(out, false, "red");
    size_t fractional = 0;
    double worst = 0;
    for (size_t v = 0; v < out->vertex_count; v++) {
        assert_true(r->data[v] >= 0 && r->data[v] <= 255);
        fractional += r->data[v] != floor(r->data[v]);
        worst = fmax(worst, fabs(r->data[v] - 127.5 * (out->positions[3 * v] + 1)));
    }
    print_message("integer colour: %zu of %zu values interpolated, worst %.1f of 255\n", fractional,
                  out->vertex_count, worst);
    assert_true(fractional > 0);
    assert_true(worst < 10);
    meshd_mesh_free(out);
    meshd_mesh_free(in);
}

/* Several parts and a fin: each part simplified, the fin's edge kept, nothing lost. */
static void test_parts_and_non_manifold_edges(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_join(meshd_shape_sphere(1, 4, NULL), mesh_three_on_edge(), 4.0);
    m = mesh_join(m, meshd_shape_torus(1, 0.4, 48, 24, 0, false, 1, NULL), 8.0);
    meshd_simplify_params p = ratio(0.2);
    meshd_stats *s;
    meshd_mesh *out = simplify(m, &p, &s);
    assert_same_topology(m, out);
    assert_int_equal(stat_number(s, "target_reached"), 1);
    meshd_stats_free(s);
    meshd_mesh_free(out);
    meshd_mesh_free(m);
}

/* Every allocation failure is reported, nothing leaks, the output stays untouched. */
static void test_allocation_failures(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 2, NULL);
    meshd_simplify_params p = ratio(0.2);
    long n = assert_op_survives_allocation_failures(&meshd_op_simplify, in, &p, 100000);
    print_message("simplify: %ld allocations\n", n);
    assert_true(n > 10 && n < 100000);
    meshd_mesh_free(in);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plane_keeps_plane_and_boundary),
        cmocka_unit_test(test_closed_surfaces_keep_topology_and_orientation),
        cmocka_unit_test(test_fields_are_carried),
        cmocka_unit_test(test_max_error_and_unreachable_targets),
        cmocka_unit_test(test_hanging_triangles_do_not_vanish),
        cmocka_unit_test(test_integer_colours_are_interpolated),
        cmocka_unit_test(test_parts_and_non_manifold_edges),
        cmocka_unit_test(test_allocation_failures),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
