/* Tests of topology.c: the mesh facts on small meshes built here (exact numbers, boundary
 * loop order), on the real meshes in ../shared/meshes (skipped when absent), failure paths
 * (allocation, cancel, deadline, bad input) and progress reporting. */
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "testutil.h"

#include "alloc.h"
#include "halfedge.h"
#include "mesh.h"
#include "io/obj.h"
#include "run.h"
#include "topology.h"

/* ---- meshes built in code ------------------------------------------------------------ */

/* unit cube, vertex x + 2y + 4z at (x, y, z), outward counter-clockwise */
static meshd_mesh *cube(void)
{
    double p[24];
    for (int v = 0; v < 8; v++) {
        p[3 * v] = v & 1;
        p[3 * v + 1] = (v >> 1) & 1;
        p[3 * v + 2] = (v >> 2) & 1;
    }
    static const int32_t f[] = {0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4,
                                2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5};
    return MESH(p, f);
}

/* centre 0, ring 1..n counter-clockwise, faces (0, i, i + 1) */
static meshd_mesh *disk_fan(int n)
{
    meshd_mesh *m = meshd_mesh_create((size_t)n + 1, (size_t)n, NULL);
    assert_non_null(m);
    m->positions[0] = m->positions[1] = m->positions[2] = 0;
    for (int i = 0; i < n; i++) {
        double a = 2 * M_PI * i / n;
        m->positions[3 * (i + 1)] = cos(a);
        m->positions[3 * (i + 1) + 1] = sin(a);
        m->positions[3 * (i + 1) + 2] = 0;
        m->faces[3 * i] = 0;
        m->faces[3 * i + 1] = i + 1;
        m->faces[3 * i + 2] = (i + 1) % n + 1;
    }
    return m;
}

/* two tetrahedra whose only common element is vertex 3 */
static meshd_mesh *two_tetrahedra_one_vertex(void)
{
    static const double p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1,
                               1, 0, 1, 0, 1, 1, 0, 0, 2};
    static const int32_t f[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3,
                                3, 5, 4, 3, 4, 6, 3, 6, 5, 4, 5, 6};
    return MESH(p, f);
}

/* two triangles touching at vertex 0 only: two boundary loops through one vertex */
static meshd_mesh *bowtie(void)
{
    static const double p[] = {0, 0, 0, 1, 1, 0, -1, 1, 0, -1, -1, 0, 1, -1, 0};
    static const int32_t f[] = {0, 1, 2, 0, 3, 4};
    return MESH(p, f);
}

/* a strip of five triangles whose two ends meet at vertex 0: one boundary loop that
 * passes vertex 0 twice */
static meshd_mesh *pinched_strip(void)
{
    static const double p[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 2, 0, 0, 2, 1, 0, 3, 0, 0};
    static const int32_t f[] = {0, 1, 2, 2, 1, 3, 2, 3, 4, 4, 3, 5, 4, 5, 0};
    return MESH(p, f);
}

/* ---- checks ---------------------------------------------------------------------------- */

static meshd_topology *facts(const meshd_mesh *m)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_topology *t = NULL;
    if (meshd_topology_compute(m, &t, &run)) fail_msg("topology failed: %s", run.message);
    assert_int_equal(run.status, MESHD_OK);
    return t;
}

typedef struct expect {
    size_t v, f, e, comps, loops, nm_edges, nm_vertices, degenerate;
    long chi;
    bool orientable, genus_defined;
    long genus;
} expect;

static void check_facts(const meshd_topology *t, expect x)
{
    assert_int_equal(t->vertices, x.v);
    assert_int_equal(t->faces, x.f);
    assert_int_equal(t->edges, x.e);
    assert_int_equal(t->components, x.comps);
    assert_int_equal(t->boundary_loops, x.loops);
    assert_int_equal(t->nonmanifold_edges, x.nm_edges);
    assert_int_equal(t->nonmanifold_vertices, x.nm_vertices);
    assert_int_equal(t->degenerate_faces, x.degenerate);
    assert_int_equal(t->euler_characteristic, x.chi);
    assert_int_equal(t->orientable, x.orientable);
    assert_int_equal(t->genus_defined, x.genus_defined);
    if (x.genus_defined) assert_int_equal(t->genus, x.genus);
}

static void check_loop(const meshd_topology *t, size_t i, const int32_t *want, size_t n)
{
    assert_true(i < t->boundary_loops);
    size_t len = t->loop_start[i + 1] - t->loop_start[i];
    assert_int_equal(len, n);
    for (size_t k = 0; k < n; k++) assert_int_equal(t->loop_vertices[t->loop_start[i] + k], want[k]);
}

#define CHECK_LOOP(t, i, ...)                                                   \
    do {                                                                        \
        static const int32_t want_[] = {__VA_ARGS__};                           \
        check_loop(t, i, want_, sizeof want_ / sizeof want_[0]);                \
    } while (0)

/* The loops use every boundary edge exactly once, consecutive loop vertices are joined by
 * a boundary edge, and a loop is closed by a boundary edge unless it ends at vertices of
 * a non-manifold edge. */
static void check_loops_cover_boundary(const meshd_mesh *m, const meshd_topology *t)
{
    meshd_halfedge *he = NULL;
    assert_int_equal(meshd_halfedge_build(m, &he, NULL), MESHD_OK);
    assert_non_null(he);
    meshd_adjacency *adj = NULL;
    assert_int_equal(meshd_adjacency_build(m, &adj, NULL), MESHD_OK);
    assert_non_null(adj);
    size_t nb = 0;
    for (size_t e = 0; e < he->edge_count; e++) nb += he->edge_faces[e] == 1;
    uint8_t *seen = calloc(he->edge_count + 1, 1);
    assert_non_null(seen);
    size_t used = 0;
    assert_int_equal(t->loop_start[0], 0);
    for (size_t i = 0; i < t->boundary_loops; i++) {
        size_t s = t->loop_start[i], n = t->loop_start[i + 1] - s;
        assert_true(n >= 2);
        for (size_t k = 0; k < n; k++) {
            int32_t a = t->loop_vertices[s + k], b = t->loop_vertices[s + (k + 1) % n];
            /* faces on edge (a, b) from the adjacency, 0 when not an edge */
            unsigned faces = 0;
            for (uint32_t j = adj->start[a]; j < adj->start[a + 1]; j++)
                if (adj->neighbor[j] == b) faces = adj->faces[j];
            if (k == n - 1 && faces > 2) continue;   /* closed through a non-manifold edge */
            assert_int_equal(faces, 1);
            /* find the edge id to check it is used once */
            for (size_t e = 0; e < he->edge_count; e++) {
                int32_t lo = a < b ? a : b, hi = a < b ? b : a;
                if (he->edge_vertices[2 * e] == lo && he->edge_vertices[2 * e + 1] == hi) {
                    assert_int_equal(seen[e], 0);
                    seen[e] = 1;
                    used++;
                }
            }
        }
    }
    assert_int_equal(used, nb);
    free(seen);
    meshd_adjacency_free(adj);
    meshd_halfedge_free(he);
}

static void check_bbox(const meshd_topology *t, const double lo[3], const double hi[3],
                       double tol)
{
    for (int k = 0; k < 3; k++) {
        assert_near(t->bbox_min[k], lo[k], tol);
        assert_near(t->bbox_max[k], hi[k], tol);
    }
}

/* ---- facts of generated meshes ----------------------------------------------------------- */

static void test_single_triangle_is_a_disk_with_one_loop(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_triangle();
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 3, .f = 1, .e = 3, .comps = 1, .loops = 1, .chi = 1,
                            .orientable = true, .genus_defined = true, .genus = 0});
    CHECK_LOOP(t, 0, 0, 1, 2);
    check_bbox(t, (double[]){0, 0, 0}, (double[]){1, 1, 0}, 0);
    check_loops_cover_boundary(m, t);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_tetrahedron_is_closed_genus_0(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_tetrahedron();
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 4, .f = 4, .e = 6, .comps = 1, .chi = 2, .orientable = true,
                            .genus_defined = true, .genus = 0});
    assert_int_equal(t->loop_start[0], 0);
    check_bbox(t, (double[]){0, 0, 0}, (double[]){1, 1, 1}, 0);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

/* One face of the octahedron turned over: still orientable, but its three edges are each
 * run the same way by both their faces; consistently oriented meshes count none. */
static void test_misoriented_edges_are_counted(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_octahedron();
    meshd_topology *t = facts(m);
    assert_int_equal(t->misoriented_edges, 0);
    meshd_topology_free(t);
    int32_t k = m->faces[1];
    m->faces[1] = m->faces[2];
    m->faces[2] = k;
    t = facts(m);
    assert_true(t->orientable);
    assert_int_equal(t->misoriented_edges, 3);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_octahedron_is_closed_genus_0(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_octahedron();
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 6, .f = 8, .e = 12, .comps = 1, .chi = 2, .orientable = true,
                            .genus_defined = true, .genus = 0});
    check_bbox(t, (double[]){-1, -1, -1}, (double[]){1, 1, 1}, 0);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_square_of_two_triangles_has_loop_0123(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_square();
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 4, .f = 2, .e = 5, .comps = 1, .loops = 1, .chi = 1,
                            .orientable = true, .genus_defined = true, .genus = 0});
    CHECK_LOOP(t, 0, 0, 1, 2, 3);
    check_loops_cover_boundary(m, t);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_cube_is_closed_genus_0(void **state)
{
    (void)state;
    meshd_mesh *m = cube();
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 8, .f = 12, .e = 18, .comps = 1, .chi = 2, .orientable = true,
                            .genus_defined = true, .genus = 0});
    check_bbox(t, (double[]){0, 0, 0}, (double[]){1, 1, 1}, 0);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_disk_fan_has_ring_as_its_loop(void **state)
{
    (void)state;
    meshd_mesh *m = disk_fan(6);
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 7, .f = 6, .e = 12, .comps = 1, .loops = 1, .chi = 1,
                            .orientable = true, .genus_defined = true, .genus = 0});
    CHECK_LOOP(t, 0, 1, 2, 3, 4, 5, 6);
    check_loops_cover_boundary(m, t);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_torus_grid_is_closed_genus_1(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_torus_grid(6, 4, false);
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 24, .f = 48, .e = 72, .comps = 1, .chi = 0, .orientable = true,
                            .genus_defined = true, .genus = 1});
    check_bbox(t, (double[]){-2.5, -2.5 * sin(M_PI / 3), -0.5},
               (double[]){2.5, 2.5 * sin(M_PI / 3), 0.5}, 1e-12);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_two_tetrahedra_sharing_a_vertex_make_it_nonmanifold(void **state)
{
    (void)state;
    meshd_mesh *m = two_tetrahedra_one_vertex();
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 7, .f = 8, .e = 12, .comps = 1, .nm_vertices = 1, .chi = 3,
                            .orientable = true, .genus_defined = false});
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_three_triangles_on_an_edge_make_it_nonmanifold(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_three_on_edge();
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 5, .f = 3, .e = 7, .comps = 1, .loops = 2, .nm_edges = 1,
                            .nm_vertices = 2, .chi = 1, .orientable = true,
                            .genus_defined = false});
    /* the first loop closes at its start vertex 1 through 0-3-1; the second cannot close
     * by boundary edges (it ends on the non-manifold edge 0-1) */
    CHECK_LOOP(t, 0, 1, 2, 0, 3);
    CHECK_LOOP(t, 1, 1, 4, 0);
    check_loops_cover_boundary(m, t);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_bowtie_has_two_loops_touching_at_a_vertex(void **state)
{
    (void)state;
    meshd_mesh *m = bowtie();
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 5, .f = 2, .e = 6, .comps = 1, .loops = 2, .nm_vertices = 1,
                            .chi = 1, .orientable = true, .genus_defined = false});
    CHECK_LOOP(t, 0, 0, 1, 2);
    CHECK_LOOP(t, 1, 0, 3, 4);
    check_loops_cover_boundary(m, t);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_pinched_strip_has_one_loop_through_the_pinch_twice(void **state)
{
    (void)state;
    meshd_mesh *m = pinched_strip();
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 6, .f = 5, .e = 11, .comps = 1, .loops = 1, .nm_vertices = 1,
                            .chi = 0, .orientable = true, .genus_defined = false});
    CHECK_LOOP(t, 0, 0, 1, 3, 5, 0, 4, 2);
    check_loops_cover_boundary(m, t);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_moebius_strip_is_not_orientable(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_moebius(5);
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 10, .f = 10, .e = 20, .comps = 1, .loops = 1, .chi = 0,
                            .orientable = false, .genus_defined = false});
    /* one loop over both sides of the band: bottom 5..9, then the top 0..4 */
    CHECK_LOOP(t, 0, 5, 6, 7, 8, 9, 0, 1, 2, 3, 4);
    check_loops_cover_boundary(m, t);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_zero_area_face_is_counted_degenerate(void **state)
{
    (void)state;
    /* two good triangles and, below them, the collinear face (0, 2, 1) */
    static const double p[] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 1, 1, 0};
    static const int32_t f[] = {0, 1, 3, 1, 2, 3, 0, 2, 1};
    meshd_mesh *m = MESH(p, f);
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 4, .f = 3, .e = 6, .comps = 1, .loops = 1, .degenerate = 1,
                            .chi = 1, .orientable = true, .genus_defined = true, .genus = 0});
    CHECK_LOOP(t, 0, 3, 0, 2);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_degenerate_threshold_is_relative_to_longest_edge(void **state)
{
    (void)state;
    /* separate triangles: a needle of height 1e-18 over a base of 1e-3 (|cross| = 1e-21
     * <= 1e-14 * 1e-6: degenerate), three coincident points and two coincident points
     * (zero area), a sliver of height 1e-9 over a base of 1 (not degenerate) and a tiny
     * but well-shaped triangle of size 1e-10 (not degenerate: the test is relative) */
    static const double p[] = {
        0, 0, 0,  1e-3, 0, 0,  5e-4, 1e-18, 0,
        5, 5, 5,  5, 5, 5,  5, 5, 5,
        7, 0, 0,  7, 0, 0,  8, 1, 0,
        10, 0, 0,  11, 0, 0,  10.5, 1e-9, 0,
        20, 0, 0,  20 + 1e-10, 0, 0,  20, 1e-10, 0,
    };
    static const int32_t f[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14};
    meshd_mesh *m = MESH(p, f);
    meshd_topology *t = facts(m);
    assert_int_equal(t->degenerate_faces, 3);
    assert_int_equal(t->components, 5);
    assert_int_equal(t->boundary_loops, 5);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_two_components_sum_genus_per_component(void **state)
{
    (void)state;
    /* torus (genus 1, closed) and a triangle (disk): chi = 1, b = 1, C = 2; the
     * one-component formula (2 - chi - b) / 2 would say 0 */
    meshd_mesh *m = mesh_join(mesh_torus_grid(6, 4, false), mesh_triangle(), 10);
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 27, .f = 49, .e = 75, .comps = 2, .loops = 1, .chi = 1,
                            .orientable = true, .genus_defined = true, .genus = 1});
    CHECK_LOOP(t, 0, 24, 25, 26);
    check_bbox(t, (double[]){-2.5, -2.5 * sin(M_PI / 3), -0.5},
               (double[]){11, 2.5 * sin(M_PI / 3), 0.5}, 1e-12);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_two_disjoint_tetrahedra_are_two_components(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_join(mesh_tetrahedron(), mesh_tetrahedron(), 3);
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 8, .f = 8, .e = 12, .comps = 2, .chi = 4, .orientable = true,
                            .genus_defined = true, .genus = 0});
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_unused_vertex_counts_in_chi_but_in_no_component(void **state)
{
    (void)state;
    static const double p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5};
    static const int32_t f[] = {0, 1, 2};
    meshd_mesh *m = MESH(p, f);
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 4, .f = 1, .e = 3, .comps = 1, .loops = 1, .chi = 2,
                            .orientable = true, .genus_defined = true, .genus = 0});
    check_bbox(t, (double[]){0, 0, 0}, (double[]){5, 5, 5}, 0);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_orientation_does_not_matter_for_orientability(void **state)
{
    (void)state;
    /* the cube with two faces flipped is still orientable (and still closed genus 0) */
    meshd_mesh *m = cube();
    for (int f = 0; f < 12; f += 5) {
        int32_t x = m->faces[3 * f + 1];
        m->faces[3 * f + 1] = m->faces[3 * f + 2];
        m->faces[3 * f + 2] = x;
    }
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.v = 8, .f = 12, .e = 18, .comps = 1, .chi = 2, .orientable = true,
                            .genus_defined = true, .genus = 0});
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

static void test_empty_mesh_has_zero_facts(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_mesh_create(0, 0, NULL);
    assert_non_null(m);
    meshd_topology *t = facts(m);
    check_facts(t, (expect){.orientable = true, .genus_defined = true, .genus = 0});
    assert_int_equal(t->loop_start[0], 0);
    check_bbox(t, (double[]){0, 0, 0}, (double[]){0, 0, 0}, 0);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

/* ---- failures and progress ------------------------------------------------------------------ */

static void test_bad_index_is_an_input_error(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_square();
    m->faces[4] = 7;
    meshd_run run;
    meshd_run_init(&run);
    {
        meshd_topology *t = NULL;
        assert_int_not_equal(meshd_topology_compute(m, &t, &run), MESHD_OK);
        assert_null(t);
    }
    assert_int_equal(run.status, MESHD_E_INPUT);
    assert_non_null(strstr(run.message, "face 1"));
    m->faces[4] = 0;   /* face (0, 0, 3) repeats a vertex */
    meshd_run_init(&run);
    {
        meshd_topology *t = NULL;
        assert_int_not_equal(meshd_topology_compute(m, &t, &run), MESHD_OK);
        assert_null(t);
    }
    assert_int_equal(run.status, MESHD_E_INPUT);
    meshd_mesh_free(m);
}

static void test_allocation_failures_return_nomem_and_leak_nothing(void **state)
{
    (void)state;
    meshd_mesh *ms[] = {mesh_join(mesh_torus_grid(6, 4, false), mesh_triangle(), 10),
                        mesh_three_on_edge(), mesh_moebius(5)};
    for (size_t i = 0; i < sizeof ms / sizeof ms[0]; i++) {
        long n = 0;
        for (;; n++) {
            meshd_run run;
            meshd_run_init(&run);
            meshd_alloc_fail_at(n);
            meshd_topology *t = NULL;
            meshd_status st = meshd_topology_compute(ms[i], &t, &run);
            meshd_alloc_fail_at(-1);
            assert_int_equal(st, run.status);
            if (t) {
                assert_int_equal(run.status, MESHD_OK);
                meshd_topology_free(t);
                break;
            }
            assert_int_equal(run.status, MESHD_E_NOMEM);
            assert_true(n < 1000);
        }
        assert_true(n > 10);   /* the loop did reach past the first allocations */
        meshd_mesh_free(ms[i]);
    }
}

static void test_cancel_flag_stops_with_canceled(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_torus_grid(6, 4, false);
    atomic_int cancel = 1;
    meshd_run run;
    meshd_run_init(&run);
    run.cancel = &cancel;
    {
        meshd_topology *t = NULL;
        assert_int_not_equal(meshd_topology_compute(m, &t, &run), MESHD_OK);
        assert_null(t);
    }
    assert_int_equal(run.status, MESHD_E_CANCELED);
    meshd_mesh_free(m);
}

static void test_passed_deadline_stops_with_timeout(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_torus_grid(6, 4, false);
    meshd_run run;
    meshd_run_init(&run);
    run.deadline = meshd_now() - 1;
    {
        meshd_topology *t = NULL;
        assert_int_not_equal(meshd_topology_compute(m, &t, &run), MESHD_OK);
        assert_null(t);
    }
    assert_int_equal(run.status, MESHD_E_TIMEOUT);
    meshd_mesh_free(m);
}

static void test_progress_stays_in_the_callers_stage_and_never_goes_back(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_torus_grid(100, 80, false);   /* 16,000 faces: several real polls per pass */
    progress_log log = {0};
    meshd_run run;
    meshd_run_init(&run);
    run.progress = progress_record;
    run.progress_user = &log;
    meshd_run_stage(&run, "facts", 0.25, 0.75);
    meshd_topology *t = NULL;
    assert_int_equal(meshd_topology_compute(m, &t, &run), MESHD_OK);
    assert_non_null(t);
    assert_false(log.backwards);
    assert_true(log.calls > 4);
    assert_near(log.first, 0.25, 1e-12);
    assert_near(log.last, 0.75, 1e-12);
    assert_near(run.stage_lo, 0.25, 0);
    assert_near(run.stage_hi, 0.75, 0);
    assert_string_equal(run.stage, "facts");
    check_facts(t, (expect){.v = 8000, .f = 16000, .e = 24000, .comps = 1, .chi = 0,
                            .orientable = true, .genus_defined = true, .genus = 1});
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

typedef struct cancel_after {
    size_t calls, at;
    atomic_int flag;
} cancel_after;

static void cancel_on_call(void *user, double fraction, const char *stage)
{
    (void)fraction;
    (void)stage;
    cancel_after *c = user;
    if (++c->calls == c->at) atomic_store(&c->flag, 1);
}

static void test_cancel_at_every_progress_report_frees_everything(void **state)
{
    (void)state;
    /* a torus and a disk, so that every pass, the boundary walk too, has work; the
     * cancel flag is raised from the n-th progress report, for every n until none is left */
    meshd_mesh *m = mesh_join(mesh_torus_grid(100, 80, false), disk_fan(8), 10);
    size_t total_calls = 0;
    for (size_t at = 1;; at++) {
        cancel_after c = {0, at, 0};
        meshd_run run;
        meshd_run_init(&run);
        run.progress = cancel_on_call;
        run.progress_user = &c;
        run.cancel = &c.flag;
        meshd_topology *t = NULL;
        meshd_status st = meshd_topology_compute(m, &t, &run);
        assert_int_equal(st, run.status);
        if (t) {
            assert_int_equal(run.status, MESHD_OK);
            /* only a flag raised by the very last report goes unseen */
            assert_true(at >= c.calls);
            total_calls = c.calls;
            meshd_topology_free(t);
            break;
        }
        assert_int_equal(run.status, MESHD_E_CANCELED);
    }
    assert_true(total_calls > 10);
    meshd_mesh_free(m);
}

/* ---- real meshes --------------------------------------------------------------------------- */

typedef struct real {
    const char *file;
    expect x;
    size_t boundary_edges;   /* total vertices of the loops (all loops close) */
} real;

static void check_real(const real *r)
{
    meshd_mesh *m = read_shared_mesh(r->file);
    if (!m) {
        skip();
        return;
    }
    meshd_topology *t = facts(m);
    check_facts(t, r->x);
    assert_int_equal(t->loop_start[t->boundary_loops], r->boundary_edges);
    check_loops_cover_boundary(m, t);
    double lo[3], hi[3];
    meshd_mesh_bbox(m, lo, hi);
    check_bbox(t, lo, hi, 0);
    meshd_topology_free(t);
    meshd_mesh_free(m);
}

/* Expected facts: the README table (V, F, components, loops, chi, non-manifold edges)
 * and, for the rest (edges, non-manifold vertices, boundary edges), an independent count
 * made while writing these tests. */
#define REAL(name, file_, V, F, E, C, B, NME, NMV, CHI, ORI, GD, G, BE)                  \
    static void test_real_##name##_facts(void **state)                                 \
    {                                                                                    \
        (void)state;                                                                     \
        static const real r = {file_,                                                    \
                               {.v = V, .f = F, .e = E, .comps = C, .loops = B,         \
                                .nm_edges = NME, .nm_vertices = NMV, .chi = CHI,        \
                                .orientable = ORI, .genus_defined = GD, .genus = G},    \
                               BE};                                                      \
        check_real(&r);                                                                  \
    }

REAL(stanford_bunny, "stanford-bunny.obj", 34834, 69451, 104288, 1, 5, 0, 0, -3, true, true, 0, 223)
REAL(armadillo, "armadillo.obj", 43243, 86482, 129723, 1, 0, 0, 0, 2, true, true, 0, 0)
REAL(spot, "spot.obj", 2930, 5856, 8784, 1, 0, 0, 0, 2, true, true, 0, 0)
REAL(bumpy_cube, "bumpy-cube.obj", 19970, 39936, 59904, 1, 0, 0, 0, 2, true, true, 0, 0)
REAL(fandisk, "fandisk.obj", 6475, 12946, 19419, 1, 0, 0, 0, 2, true, true, 0, 0)
REAL(fertility, "fertility.obj", 4494, 9000, 13500, 1, 0, 0, 0, -6, true, true, 4, 0)
REAL(camelhead, "camelhead.obj", 11381, 22704, 34084, 1, 1, 0, 0, 1, true, true, 0, 56)
REAL(face, "face.obj", 25905, 51712, 77616, 1, 1, 0, 0, 1, true, true, 0, 96)
REAL(camel_b, "camel_b.obj", 2032, 3576, 5607, 1, 1, 0, 0, 1, true, true, 0, 486)
REAL(alligator, "alligator.obj", 3208, 5981, 9188, 1, 1, 0, 0, 1, true, true, 0, 433)
REAL(woody, "woody.obj", 694, 1267, 1960, 1, 1, 0, 0, 1, true, true, 0, 119)
/* beast and suzanne: each non-manifold edge is the shared diagonal of two quads that
 * have two consecutive edges in common (a valence-2 vertex between them), which fan
 * triangulation turns into a pair of back-to-back triangles on a 4-face edge */
REAL(beast, "beast.obj", 32311, 64618, 96925, 1, 0, 2, 4, 4, true, false, 0, 0)
REAL(suzanne, "suzanne.obj", 507, 968, 1472, 3, 4, 1, 2, 3, true, false, 0, 42)

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_single_triangle_is_a_disk_with_one_loop),
        cmocka_unit_test(test_tetrahedron_is_closed_genus_0),
        cmocka_unit_test(test_octahedron_is_closed_genus_0),
        cmocka_unit_test(test_misoriented_edges_are_counted),
        cmocka_unit_test(test_square_of_two_triangles_has_loop_0123),
        cmocka_unit_test(test_cube_is_closed_genus_0),
        cmocka_unit_test(test_disk_fan_has_ring_as_its_loop),
        cmocka_unit_test(test_torus_grid_is_closed_genus_1),
        cmocka_unit_test(test_two_tetrahedra_sharing_a_vertex_make_it_nonmanifold),
        cmocka_unit_test(test_three_triangles_on_an_edge_make_it_nonmanifold),
        cmocka_unit_test(test_bowtie_has_two_loops_touching_at_a_vertex),
        cmocka_unit_test(test_pinched_strip_has_one_loop_through_the_pinch_twice),
        cmocka_unit_test(test_moebius_strip_is_not_orientable),
        cmocka_unit_test(test_zero_area_face_is_counted_degenerate),
        cmocka_unit_test(test_degenerate_threshold_is_relative_to_longest_edge),
        cmocka_unit_test(test_two_components_sum_genus_per_component),
        cmocka_unit_test(test_two_disjoint_tetrahedra_are_two_components),
        cmocka_unit_test(test_unused_vertex_counts_in_chi_but_in_no_component),
        cmocka_unit_test(test_orientation_does_not_matter_for_orientability),
        cmocka_unit_test(test_empty_mesh_has_zero_facts),
        cmocka_unit_test(test_bad_index_is_an_input_error),
        cmocka_unit_test(test_allocation_failures_return_nomem_and_leak_nothing),
        cmocka_unit_test(test_cancel_flag_stops_with_canceled),
        cmocka_unit_test(test_passed_deadline_stops_with_timeout),
        cmocka_unit_test(test_progress_stays_in_the_callers_stage_and_never_goes_back),
        cmocka_unit_test(test_cancel_at_every_progress_report_frees_everything),
        cmocka_unit_test(test_real_stanford_bunny_facts),
        cmocka_unit_test(test_real_armadillo_facts),
        cmocka_unit_test(test_real_spot_facts),
        cmocka_unit_test(test_real_bumpy_cube_facts),
        cmocka_unit_test(test_real_fandisk_facts),
        cmocka_unit_test(test_real_fertility_facts),
        cmocka_unit_test(test_real_camelhead_facts),
        cmocka_unit_test(test_real_face_facts),
        cmocka_unit_test(test_real_camel_b_facts),
        cmocka_unit_test(test_real_alligator_facts),
        cmocka_unit_test(test_real_woody_facts),
        cmocka_unit_test(test_real_beast_facts),
        cmocka_unit_test(test_real_suzanne_facts),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
