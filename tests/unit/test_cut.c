/* Tests of cut.c: every cut is checked to be a disk (by topology.c: one component, one
 * boundary loop, chi 1, manifold, orientable), with faces in the input order and corner
 * order, source_vertex mapping every output vertex to an input vertex at the same position
 * and every output corner to the input corner, orientation kept, and the reported seam
 * matching the new boundary; on generated shapes (sphere, tetrahedron, torus plain and
 * with random diagonals, grid disk, cylinder, torus and sphere with holes, a sphere with
 * flipped faces), on the real meshes in ../shared/meshes (skipped when absent); seam
 * lengths against geometric bounds; errors (components, non-manifold edge and vertex,
 * non-orientable, no faces, unused vertex); fields carried; allocation failures, cancel,
 * deadline and progress. */
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "testutil.h"

#include "alloc.h"
#include "algo/cut.h"
#include "halfedge.h"
#include "mesh.h"
#include "run.h"
#include "shapes.h"
#include "topology.h"

/* ---- meshes built here ------------------------------------------------------------------ */

static meshd_mesh *sphere(unsigned s)
{
    meshd_mesh *m = meshd_shape_sphere(1, s, NULL);
    assert_non_null(m);
    return m;
}

static meshd_mesh *torus(unsigned nu, unsigned nv, double jitter, bool diagonals)
{
    meshd_mesh *m = meshd_shape_torus(2, 0.5, nu, nv, jitter, diagonals, 7, NULL);
    assert_non_null(m);
    return m;
}

/* m without the faces listed (their vertices stay in other faces) */
static meshd_mesh *without_faces(meshd_mesh *m, const size_t *drop, size_t n)
{
    meshd_mesh *r = meshd_mesh_create(m->vertex_count, m->face_count - n, NULL);
    assert_non_null(r);
    memcpy(r->positions, m->positions, m->vertex_count * 3 * sizeof(double));
    size_t k = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        bool skip_it = false;
        for (size_t i = 0; i < n; i++) skip_it |= drop[i] == f;
        if (skip_it) continue;
        memcpy(r->faces + 3 * k++, m->faces + 3 * f, 3 * sizeof(int32_t));
    }
    assert_int_equal(k, r->face_count);
    meshd_mesh_free(m);
    return r;
}

/* ---- checks ---------------------------------------------------------------------------- */

static double dist3(const double *a, const double *b)
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

static meshd_topology *facts(const meshd_mesh *m)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_topology *t = NULL;
    if (meshd_topology_compute(m, &t, &run)) fail_msg("topology failed: %s", run.message);
    return t;
}

static double boundary_length(const meshd_mesh *m, const meshd_topology *t)
{
    double sum = 0;
    for (size_t i = 0; i < t->boundary_loops; i++) {
        size_t s = t->loop_start[i], n = t->loop_start[i + 1] - s;
        for (size_t k = 0; k < n; k++)
            sum += dist3(m->positions + 3 * t->loop_vertices[s + k],
                         m->positions + 3 * t->loop_vertices[s + (k + 1) % n]);
    }
    return sum;
}

/* Whether every two-face edge of m is traversed both ways (consistent orientation). */
static bool consistently_oriented(const meshd_mesh *m)
{
    meshd_halfedge *he = NULL;
    assert_int_equal(meshd_halfedge_build(m, &he, NULL), MESHD_OK);
    assert_non_null(he);
    bool ok = true;
    for (size_t h = 0; h < 3 * m->face_count; h++)
        if (he->twin[h] >= 0 && m->faces[h] == m->faces[he->twin[h]]) ok = false;
    meshd_halfedge_free(he);
    return ok;
}

typedef struct cut_result {
    meshd_mesh *out;
    int32_t *src;
    size_t seam_edges;
    double seam_length;   /* (boundary length after - before) / 2 */
} cut_result;

/* Cut m and check everything the contract promises; the caller frees out and src. */
static cut_result cut_and_check(const meshd_mesh *m)
{
    meshd_run run;
    meshd_run_init(&run);
    cut_result r = {0};
    r.seam_edges = (size_t)-1;
    if (meshd_cut_to_disk(m, &r.out, &r.src, &r.seam_edges, &run)) fail_msg("cut failed: %s", run.message);
    assert_int_equal(run.status, MESHD_OK);
    assert_non_null(r.src);
    const meshd_mesh *o = r.out;
    assert_int_equal(meshd_mesh_validate(o, NULL), MESHD_OK);

    /* a disk */
    meshd_topology *t = facts(o);
    assert_int_equal(t->components, 1);
    assert_int_equal(t->boundary_loops, 1);
    assert_int_equal(t->euler_characteristic, 1);
    assert_int_equal(t->nonmanifold_edges, 0);
    assert_int_equal(t->nonmanifold_vertices, 0);
    assert_true(t->orientable);
    assert_true(t->genus_defined);
    assert_int_equal(t->genus, 0);

    /* the map back: the input vertices first, then duplicates at the same position */
    assert_true(o->vertex_count >= m->vertex_count);
    assert_int_equal(o->face_count, m->face_count);
    for (size_t v = 0; v < o->vertex_count; v++) {
        assert_true(r.src[v] >= 0 && (size_t)r.src[v] < m->vertex_count);
        if (v < m->vertex_count) assert_int_equal(r.src[v], (int32_t)v);
        for (int k = 0; k < 3; k++)
            assert_true(o->positions[3 * v + k] == m->positions[3 * (size_t)r.src[v] + k]);
    }
    /* face f is the input face f, corner by corner, and every vertex is used */
    uint8_t *used = calloc(o->vertex_count, 1);
    assert_non_null(used);
    for (size_t h = 0; h < 3 * m->face_count; h++) {
        assert_true(o->faces[h] >= 0 && (size_t)o->faces[h] < o->vertex_count);
        assert_int_equal(r.src[o->faces[h]], m->faces[h]);
        used[o->faces[h]] = 1;
    }
    for (size_t v = 0; v < o->vertex_count; v++) assert_true(used[v]);
    free(used);

    /* the seam: each cut edge is two boundary edges, so E grows by the seam count */
    meshd_topology *ti = facts(m);
    assert_int_equal(t->edges, ti->edges + r.seam_edges);
    r.seam_length = 0.5 * (boundary_length(o, t) - boundary_length(m, ti));
    assert_true(r.seam_length >= 0);
    if (consistently_oriented(m)) assert_true(consistently_oriented(o));
    assert_null(o->texcoords);
    meshd_topology_free(ti);
    meshd_topology_free(t);
    return r;
}

static void result_free(cut_result *r)
{
    meshd_mesh_free(r->out);
    meshd_free(r->src);
}

/* the cut of a disk is the disk: same vertices, same faces, identity map, no seam */
static void check_identity(const meshd_mesh *m, const cut_result *r)
{
    assert_int_equal(r->seam_edges, 0);
    assert_int_equal(r->out->vertex_count, m->vertex_count);
    assert_memory_equal(r->out->faces, m->faces, m->face_count * 3 * sizeof(int32_t));
    assert_memory_equal(r->out->positions, m->positions, m->vertex_count * 3 * sizeof(double));
}

/* ---- generated shapes ------------------------------------------------------------------- */

static void test_sphere_is_cut_along_a_long_shortest_path(void **state)
{
    (void)state;
    meshd_mesh *m = sphere(3);
    cut_result r = cut_and_check(m);
    /* a path: its inner vertices split in two, its ends not */
    assert_int_equal(r.out->vertex_count, m->vertex_count + r.seam_edges - 1);
    /* from a vertex far from the root to the farthest from it: nearly antipodal, and a
     * shortest path, so about half a great circle (pi) */
    assert_true(r.seam_length > 0.9 * M_PI);
    assert_true(r.seam_length < 1.25 * M_PI);
    result_free(&r);
    meshd_mesh_free(m);
}

static void test_tetrahedron_path_has_at_least_two_edges(void **state)
{
    (void)state;
    /* every two vertices are neighbours: one edge cannot be opened in an indexed mesh */
    meshd_mesh *m = mesh_tetrahedron();
    cut_result r = cut_and_check(m);
    assert_int_equal(r.seam_edges, 2);
    assert_int_equal(r.out->vertex_count, 5);
    result_free(&r);
    meshd_mesh_free(m);
}

/* On the torus R = 2, r = 0.5 the greedy loops are a meridian (2 pi r) and a longitude;
 * the root, nearest the centroid, is on the inner equator, whose longitude is the shortest
 * (2 pi (R - r)). Any two loops, a meridian and a longitude through one point, are at most
 * 2 pi (R + r) + 2 pi r; 10 % more allows for the zigzag of grid paths. */
static void check_torus_seam(const cut_result *r)
{
    const double R = 2, rr = 0.5;
    assert_true(r->seam_length >= 2 * M_PI * rr * 0.95);
    assert_true(r->seam_length <= 1.1 * (2 * M_PI * (R + rr) + 2 * M_PI * rr));
}

static void test_torus_is_cut_along_a_meridian_and_a_longitude(void **state)
{
    (void)state;
    meshd_mesh *m = torus(48, 16, 0, false);
    cut_result r = cut_and_check(m);
    check_torus_seam(&r);
    /* the inner equator (48 edges of 2 pi 1.5 / 48) and a meridian (16 edges) */
    assert_int_equal(r.seam_edges, 48 + 16);
    assert_near(r.seam_length, 48 * 2 * 1.5 * sin(M_PI / 48) + 16 * 2 * 0.5 * sin(M_PI / 16),
                1e-9);
    /* two loops crossing at one vertex: it splits in four, the other loop vertices in two */
    assert_int_equal(r.out->vertex_count, m->vertex_count + (48 + 16 - 2) + 3);
    result_free(&r);
    meshd_mesh_free(m);
}

static void test_torus_with_random_diagonals_and_jitter_has_a_short_seam(void **state)
{
    (void)state;
    meshd_mesh *ms[] = {torus(40, 20, 0, true), torus(40, 20, 0.4, true),
                        torus(7, 5, 0.3, true)};
    for (size_t i = 0; i < sizeof ms / sizeof ms[0]; i++) {
        cut_result r = cut_and_check(ms[i]);
        check_torus_seam(&r);
        result_free(&r);
        meshd_mesh_free(ms[i]);
    }
}

static void test_grid_disk_comes_back_unchanged(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_shape_grid(10, NULL);
    assert_non_null(m);
    cut_result r = cut_and_check(m);
    check_identity(m, &r);
    result_free(&r);
    meshd_mesh_free(m);
}

static void test_cylinder_is_cut_along_one_line_between_its_loops(void **state)
{
    (void)state;
    /* radius 1, height 2: the shortest path between the loops is a vertical line */
    meshd_mesh *m = meshd_shape_cylinder(1, 2, 24, 8, NULL);
    assert_non_null(m);
    cut_result r = cut_and_check(m);
    assert_int_equal(r.seam_edges, 8);
    assert_near(r.seam_length, 2, 1e-12);
    /* the line's 9 vertices split in two (the ends are boundary vertices) */
    assert_int_equal(r.out->vertex_count, m->vertex_count + 9);
    result_free(&r);
    meshd_mesh_free(m);
}

static void test_torus_with_a_hole_gets_two_loops_to_the_boundary(void **state)
{
    (void)state;
    /* genus 1, 1 boundary loop: 2g + b - 1 = 2 non-tree edges close the loops */
    size_t drop[] = {2 * (5 * 24 + 3)};
    meshd_mesh *m = without_faces(torus(24, 12, 0.2, true), drop, 1);
    cut_result r = cut_and_check(m);
    assert_true(r.seam_edges > 0);
    check_torus_seam(&r);
    result_free(&r);
    meshd_mesh_free(m);
}

static void test_sphere_with_three_holes_gets_two_joining_paths(void **state)
{
    (void)state;
    meshd_mesh *m = sphere(3);
    /* faces near three different vertices of the icosahedron */
    size_t drop[] = {0, 400, 1000};
    m = without_faces(m, drop, 3);
    meshd_topology *t = facts(m);
    assert_int_equal(t->boundary_loops, 3);
    meshd_topology_free(t);
    cut_result r = cut_and_check(m);
    assert_true(r.seam_edges >= 2);
    /* two shortest paths between holes on the unit sphere: at most two half circles */
    assert_true(r.seam_length <= 2 * M_PI);
    result_free(&r);
    meshd_mesh_free(m);
}

static void test_inconsistently_oriented_faces_are_kept_as_they_are(void **state)
{
    (void)state;
    /* orientable, but every seventh face flipped: the cut follows shared edges whatever
     * their direction, and keeps each face's corner order */
    meshd_mesh *m = torus(20, 10, 0, false);
    for (size_t f = 0; f < m->face_count; f += 7) {
        int32_t x = m->faces[3 * f + 1];
        m->faces[3 * f + 1] = m->faces[3 * f + 2];
        m->faces[3 * f + 2] = x;
    }
    cut_result r = cut_and_check(m);
    check_torus_seam(&r);
    result_free(&r);
    meshd_mesh_free(m);
}

static void test_fields_are_carried_and_texcoords_dropped(void **state)
{
    (void)state;
    meshd_mesh *m = torus(12, 6, 0, false);
    double *vf = meshd_mesh_add_field(m, false, "mark", 2, NULL);
    double *ff = meshd_mesh_add_field(m, true, "area", 1, NULL);
    assert_non_null(vf);
    assert_non_null(ff);
    for (size_t v = 0; v < m->vertex_count; v++) vf[2 * v] = (double)v, vf[2 * v + 1] = -1;
    for (size_t f = 0; f < m->face_count; f++) ff[f] = 0.5 * (double)f;
    m->texcoord_count = 1;
    m->texcoords = meshd_calloc(2, sizeof(double));
    m->face_texcoords = meshd_calloc(3 * m->face_count, sizeof(int32_t));
    assert_non_null(m->texcoords);
    assert_non_null(m->face_texcoords);
    cut_result r = cut_and_check(m);
    const meshd_field *g = meshd_mesh_field(r.out, false, "mark");
    const meshd_field *h = meshd_mesh_field(r.out, true, "area");
    assert_non_null(g);
    assert_non_null(h);
    assert_int_equal(g->dims, 2);
    for (size_t v = 0; v < r.out->vertex_count; v++) {
        assert_true(g->data[2 * v] == (double)r.src[v]);
        assert_true(g->data[2 * v + 1] == -1);
    }
    assert_memory_equal(h->data, ff, m->face_count * sizeof(double));
    assert_null(r.out->face_texcoords);
    result_free(&r);
    meshd_mesh_free(m);
}

static void test_seam_count_may_be_null(void **state)
{
    (void)state;
    meshd_mesh *m = sphere(1);
    int32_t *src = NULL;
    meshd_mesh *o = NULL;
    assert_int_equal(meshd_cut_to_disk(m, &o, &src, NULL, NULL), MESHD_OK);
    assert_non_null(o);
    assert_non_null(src);
    meshd_mesh_free(o);
    meshd_free(src);
    meshd_mesh_free(m);
}

/* ---- errors ---------------------------------------------------------------------------------- */

static void expect_topology_error(const meshd_mesh *m, const char *words)
{
    meshd_run run;
    meshd_run_init(&run);
    int32_t *src = (int32_t *)&run;   /* must stay untouched */
    size_t seam = 12345;
    {
        meshd_mesh *cut_out = NULL;
        assert_int_not_equal(meshd_cut_to_disk(m, &cut_out, &src, &seam, &run), MESHD_OK);
        assert_null(cut_out);
    }
    assert_int_equal(run.status, MESHD_E_TOPOLOGY);
    if (!strstr(run.message, words)) fail_msg("message \"%s\" lacks \"%s\"", run.message, words);
    assert_ptr_equal(src, (int32_t *)&run);
    assert_int_equal(seam, 12345);
}

static void test_two_components_are_refused(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_join(mesh_join(sphere(1), mesh_tetrahedron(), 3), mesh_tetrahedron(), 6);
    expect_topology_error(m, "mesh has 3 components; parameterize needs one");
    meshd_mesh_free(m);
    m = mesh_join(sphere(1), torus(6, 4, 0, false), 5);
    expect_topology_error(m, "mesh has 2 components");
    meshd_mesh_free(m);
}

static void test_nonmanifold_edge_is_refused(void **state)
{
    (void)state;
    static const double p[] = {0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1};
    static const int32_t f[] = {0, 1, 2, 1, 0, 3, 0, 1, 4};
    meshd_mesh *m = MESH(p, f);
    expect_topology_error(m, "mesh has 1 non-manifold edge (in more than two faces)");
    meshd_mesh_free(m);
}

static void test_nonmanifold_vertex_is_refused(void **state)
{
    (void)state;
    /* two tetrahedra sharing vertex 3 only: one component, one pinched vertex */
    static const double p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1,
                               1, 0, 1, 0, 1, 1, 0, 0, 2};
    static const int32_t f[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3,
                                3, 5, 4, 3, 4, 6, 3, 6, 5, 4, 5, 6};
    meshd_mesh *m = MESH(p, f);
    expect_topology_error(m, "mesh has 1 non-manifold vertex");
    meshd_mesh_free(m);
}

static void test_moebius_strip_is_refused_as_not_orientable(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_moebius(6);
    expect_topology_error(m, "not orientable");
    meshd_mesh_free(m);
}

static void test_no_faces_and_unused_vertices_are_refused(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_mesh_create(3, 0, NULL);
    assert_non_null(m);
    memset(m->positions, 0, 9 * sizeof(double));
    expect_topology_error(m, "no faces");
    meshd_mesh_free(m);
    static const double p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5};
    static const int32_t f[] = {0, 1, 2};
    m = MESH(p, f);
    expect_topology_error(m, "vertex 3 is in no face");
    meshd_mesh_free(m);
}

static void test_bad_index_or_coordinate_is_an_input_error(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_tetrahedron();
    m->faces[4] = 9;
    meshd_run run;
    meshd_run_init(&run);
    int32_t *src = NULL;
    {
        meshd_mesh *cut_out = NULL;
        assert_int_not_equal(meshd_cut_to_disk(m, &cut_out, &src, NULL, &run), MESHD_OK);
        assert_null(cut_out);
    }
    assert_int_equal(run.status, MESHD_E_INPUT);
    assert_null(src);
    meshd_mesh_free(m);
    /* a coordinate that is not finite */
    m = mesh_tetrahedron();
    m->positions[4] = INFINITY;
    meshd_run_init(&run);
    {
        meshd_mesh *cut_out = NULL;
        assert_int_not_equal(meshd_cut_to_disk(m, &cut_out, &src, NULL, &run), MESHD_OK);
        assert_null(cut_out);
    }
    assert_int_equal(run.status, MESHD_E_INPUT);
    assert_non_null(strstr(run.message, "finite"));
    meshd_mesh_free(m);
}

/* ---- failures and progress ------------------------------------------------------------------ */

static void test_allocation_failures_return_nomem_and_leak_nothing(void **state)
{
    (void)state;
    size_t drop[] = {10};
    meshd_mesh *ms[] = {without_faces(torus(12, 6, 0, true), drop, 1), sphere(2),
                        meshd_shape_grid(3, NULL)};
    assert_non_null(meshd_mesh_add_field(ms[0], false, "a", 3, NULL));
    assert_non_null(meshd_mesh_add_field(ms[0], true, "b", 1, NULL));
    for (size_t i = 0; i < sizeof ms / sizeof ms[0]; i++) {
        long n = 0;
        for (;; n++) {
            meshd_run run;
            meshd_run_init(&run);
            int32_t *src = NULL;
            meshd_alloc_fail_at(n);
            meshd_mesh *o = NULL;
            meshd_status st = meshd_cut_to_disk(ms[i], &o, &src, NULL, &run);
            meshd_alloc_fail_at(-1);
            assert_int_equal(st, run.status);
            if (o) {
                assert_int_equal(run.status, MESHD_OK);
                meshd_mesh_free(o);
                meshd_free(src);
                break;
            }
            assert_int_equal(run.status, MESHD_E_NOMEM);
            assert_null(src);
            assert_true(n < 1000);
        }
        assert_true(n > 20);   /* the loop did reach past the first allocations */
        meshd_mesh_free(ms[i]);
    }
}

static void test_cancel_flag_stops_with_canceled(void **state)
{
    (void)state;
    meshd_mesh *m = torus(12, 6, 0, false);
    atomic_int cancel = 1;
    meshd_run run;
    meshd_run_init(&run);
    run.cancel = &cancel;
    int32_t *src = NULL;
    {
        meshd_mesh *cut_out = NULL;
        assert_int_not_equal(meshd_cut_to_disk(m, &cut_out, &src, NULL, &run), MESHD_OK);
        assert_null(cut_out);
    }
    assert_int_equal(run.status, MESHD_E_CANCELED);
    assert_null(src);
    meshd_mesh_free(m);
}

static void test_passed_deadline_stops_with_timeout(void **state)
{
    (void)state;
    meshd_mesh *m = torus(12, 6, 0, false);
    meshd_run run;
    meshd_run_init(&run);
    run.deadline = meshd_now() - 1;
    int32_t *src = NULL;
    {
        meshd_mesh *cut_out = NULL;
        assert_int_not_equal(meshd_cut_to_disk(m, &cut_out, &src, NULL, &run), MESHD_OK);
        assert_null(cut_out);
    }
    assert_int_equal(run.status, MESHD_E_TIMEOUT);
    meshd_mesh_free(m);
}

static void test_progress_stays_in_the_callers_stage_and_never_goes_back(void **state)
{
    (void)state;
    meshd_mesh *m = torus(100, 80, 0, true);
    progress_log log = {0};
    meshd_run run;
    meshd_run_init(&run);
    run.progress = progress_record;
    run.progress_user = &log;
    meshd_run_stage(&run, "cut", 0.25, 0.75);
    int32_t *src = NULL;
    meshd_mesh *o = NULL;
    assert_int_equal(meshd_cut_to_disk(m, &o, &src, NULL, &run), MESHD_OK);
    assert_non_null(o);
    assert_false(log.backwards);
    assert_true(log.calls > 4);
    assert_near(log.first, 0.25, 1e-12);
    assert_near(log.last, 0.75, 1e-12);
    assert_near(run.stage_lo, 0.25, 0);
    assert_near(run.stage_hi, 0.75, 0);
    assert_string_equal(run.stage, "cut");
    meshd_mesh_free(o);
    meshd_free(src);
    meshd_mesh_free(m);
}

static void test_cancel_at_every_progress_report_frees_everything(void **state)
{
    (void)state;
    /* a sphere, so the genus-0 path (a second Dijkstra) is reached too */
    meshd_mesh *ms[] = {torus(30, 20, 0, true), sphere(3)};
    for (size_t i = 0; i < 2; i++) {
        size_t total = 0;
        for (size_t at = 1;; at++) {
            progress_log log = {0};
            log.cancel_at = at;
            meshd_run run;
            meshd_run_init(&run);
            run.progress = progress_record;
            run.progress_user = &log;
            run.cancel = &log.flag;
            int32_t *src = NULL;
            meshd_mesh *o = NULL;
            meshd_status st = meshd_cut_to_disk(ms[i], &o, &src, NULL, &run);
            assert_int_equal(st, run.status);
            if (o) {
                assert_true(at >= log.calls);
                total = log.calls;
                meshd_mesh_free(o);
                meshd_free(src);
                break;
            }
            assert_int_equal(run.status, MESHD_E_CANCELED);
            assert_null(src);
        }
        assert_true(total > 10);
        meshd_mesh_free(ms[i]);
    }
}

/* ---- real meshes ------------------------------------------------------------------------------ */

/* Cut a real mesh, check the disk, and bound the seam by a multiple of the bounding-box
 * diagonal (per loop or joining path: 2g + b - 1 of them, or the one genus-0 path). */
static void check_real(const char *name, long genus, size_t loops, double per_path)
{
    meshd_mesh *m = read_shared_mesh(name);
    if (!m) {
        skip();
        return;
    }
    double t0 = meshd_now();
    cut_result r = cut_and_check(m);
    double ms = 1e3 * (meshd_now() - t0);
    size_t paths = loops ? (size_t)(2 * genus) + loops - 1 : genus ? (size_t)(2 * genus) : 1;
    double diag = meshd_mesh_bbox_diagonal(m);
    print_message("%s: %zu vertices -> %zu, seam %zu edges, %.3g diagonals (%zu paths), "
                  "cut + checks %.0f ms\n", name, m->vertex_count, r.out->vertex_count,
                  r.seam_edges, r.seam_length / diag, paths, ms);
    if (genus == 0 && loops == 1) check_identity(m, &r);
    else assert_true(r.seam_edges > 0);
    assert_true(r.seam_length <= per_path * diag * (double)paths);
    result_free(&r);
    meshd_mesh_free(m);
}

static void test_real_spot(void **state) { (void)state; check_real("spot.obj", 0, 0, 1.5); }
static void test_real_armadillo(void **state) { (void)state; check_real("armadillo.obj", 0, 0, 1.5); }
static void test_real_fertility(void **state) { (void)state; check_real("fertility.obj", 4, 0, 1.5); }
static void test_real_bumpy_cube(void **state) { (void)state; check_real("bumpy-cube.obj", 0, 0, 1.5); }
static void test_real_stanford_bunny(void **state) { (void)state; check_real("stanford-bunny.obj", 0, 5, 1.5); }
static void test_real_camelhead_is_unchanged(void **state) { (void)state; check_real("camelhead.obj", 0, 1, 0); }

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere_is_cut_along_a_long_shortest_path),
        cmocka_unit_test(test_tetrahedron_path_has_at_least_two_edges),
        cmocka_unit_test(test_torus_is_cut_along_a_meridian_and_a_longitude),
        cmocka_unit_test(test_torus_with_random_diagonals_and_jitter_has_a_short_seam),
        cmocka_unit_test(test_grid_disk_comes_back_unchanged),
        cmocka_unit_test(test_cylinder_is_cut_along_one_line_between_its_loops),
        cmocka_unit_test(test_torus_with_a_hole_gets_two_loops_to_the_boundary),
        cmocka_unit_test(test_sphere_with_three_holes_gets_two_joining_paths),
        cmocka_unit_test(test_inconsistently_oriented_faces_are_kept_as_they_are),
        cmocka_unit_test(test_fields_are_carried_and_texcoords_dropped),
        cmocka_unit_test(test_seam_count_may_be_null),
        cmocka_unit_test(test_two_components_are_refused),
        cmocka_unit_test(test_nonmanifold_edge_is_refused),
        cmocka_unit_test(test_nonmanifold_vertex_is_refused),
        cmocka_unit_test(test_moebius_strip_is_refused_as_not_orientable),
        cmocka_unit_test(test_no_faces_and_unused_vertices_are_refused),
        cmocka_unit_test(test_bad_index_or_coordinate_is_an_input_error),
        cmocka_unit_test(test_allocation_failures_return_nomem_and_leak_nothing),
        cmocka_unit_test(test_cancel_flag_stops_with_canceled),
        cmocka_unit_test(test_passed_deadline_stops_with_timeout),
        cmocka_unit_test(test_progress_stays_in_the_callers_stage_and_never_goes_back),
        cmocka_unit_test(test_cancel_at_every_progress_report_frees_everything),
        cmocka_unit_test(test_real_spot),
        cmocka_unit_test(test_real_armadillo),
        cmocka_unit_test(test_real_fertility),
        cmocka_unit_test(test_real_bumpy_cube),
        cmocka_unit_test(test_real_stanford_bunny),
        cmocka_unit_test(test_real_camelhead_is_unchanged),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
