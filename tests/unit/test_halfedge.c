/* Tests of halfedge.c: adjacency rows (sorted, symmetric, face counts), half-edge twins
 * and edge numbering on meshes built here, consistency on a real mesh, and the failure
 * paths (bad input, allocation, cancel). */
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

static int32_t tail(const meshd_mesh *m, size_t h) { return m->faces[h]; }
static int32_t head(const meshd_mesh *m, size_t h) { return m->faces[h - h % 3 + (h % 3 + 1) % 3]; }

/* faces on edge (a, b) according to the adjacency, 0 when a and b are not neighbours */
static unsigned adj_faces(const meshd_adjacency *a, int32_t u, int32_t w)
{
    for (uint32_t i = a->start[u]; i < a->start[u + 1]; i++)
        if (a->neighbor[i] == w) return a->faces[i];
    return 0;
}

/* Rows strictly ascending, symmetric with equal counts, and every face edge present with
 * the number of faces that really contain it (counted here by brute force). */
static void check_adjacency(const meshd_mesh *m, const meshd_adjacency *a)
{
    assert_int_equal(a->vertex_count, m->vertex_count);
    assert_int_equal(a->start[0], 0);
    for (size_t v = 0; v < m->vertex_count; v++) {
        for (uint32_t i = a->start[v]; i < a->start[v + 1]; i++) {
            int32_t w = a->neighbor[i];
            assert_true(w >= 0 && (size_t)w < m->vertex_count && (size_t)w != v);
            if (i > a->start[v]) assert_true(a->neighbor[i - 1] < w);
            assert_int_equal(adj_faces(a, w, (int32_t)v), a->faces[i]);
        }
    }
    for (size_t h = 0; h < 3 * m->face_count; h++) {
        int32_t u = tail(m, h), w = head(m, h);
        unsigned n = 0;
        for (size_t g = 0; g < 3 * m->face_count; g++) {
            int32_t x = tail(m, g), y = head(m, g);
            n += (x == u && y == w) || (x == w && y == u);
        }
        assert_int_equal(adj_faces(a, u, w), n > 65535 ? 65535 : n);
    }
}

/* Twins pair up exactly the two-face edges, edge ids agree with the endpoints, edges are
 * numbered in order of first appearance, and edge_faces counts the half-edges. */
static void check_halfedge(const meshd_mesh *m, const meshd_halfedge *he)
{
    const size_t nh = 3 * m->face_count;
    assert_int_equal(he->face_count, m->face_count);
    uint32_t *count = calloc(he->edge_count + 1, sizeof *count);
    assert_non_null(count);
    int32_t next_new = 0;
    for (size_t h = 0; h < nh; h++) {
        int32_t e = he->edge[h];
        assert_true(e >= 0 && (size_t)e < he->edge_count);
        if (e >= next_new) {
            assert_int_equal(e, next_new);   /* first appearance order */
            next_new++;
        }
        count[e]++;
        int32_t a = tail(m, h), b = head(m, h);
        assert_int_equal(he->edge_vertices[2 * e], a < b ? a : b);
        assert_int_equal(he->edge_vertices[2 * e + 1], a < b ? b : a);
    }
    assert_int_equal(next_new, he->edge_count);
    for (size_t e = 0; e < he->edge_count; e++) {
        assert_int_equal(count[e], he->edge_faces[e]);
        assert_true(he->edge_vertices[2 * e] < he->edge_vertices[2 * e + 1]);
    }
    for (size_t h = 0; h < nh; h++) {
        int32_t t = he->twin[h];
        if (he->edge_faces[he->edge[h]] == 2) {
            assert_true(t >= 0 && (size_t)t < nh && (size_t)t != h);
            assert_int_equal(he->twin[t], h);
            assert_int_equal(he->edge[t], he->edge[h]);
        } else {
            assert_int_equal(t, -1);
        }
    }
    free(count);
}

static void check_both(const meshd_mesh *m)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_adjacency *a = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, &run), MESHD_OK);
    meshd_halfedge *he = NULL;
    assert_int_equal(meshd_halfedge_build(m, &he, &run), MESHD_OK);
    assert_non_null(a);
    assert_non_null(he);
    check_adjacency(m, a);
    check_halfedge(m, he);
    /* the two structures agree: one adjacency entry per edge end, same face counts */
    assert_int_equal(a->start[m->vertex_count], 2 * he->edge_count);
    for (size_t e = 0; e < he->edge_count; e++) {
        unsigned n = he->edge_faces[e] > 65535 ? 65535 : he->edge_faces[e];
        assert_int_equal(adj_faces(a, he->edge_vertices[2 * e], he->edge_vertices[2 * e + 1]), n);
    }
    meshd_halfedge_free(he);
    meshd_adjacency_free(a);
}

/* ---- adjacency ----------------------------------------------------------------------------- */

/* The exact adjacency of a small mesh: rows (start), neighbours and face counts. One case
 * per mesh, each run as its own test (the state is the case). */
typedef struct adjacency_case {
    const char *name;
    meshd_mesh *(*mesh)(void);
    size_t rows;                 /* vertex count: start has rows + 1 entries */
    const uint32_t *start;
    const int32_t *neighbor;
    const uint16_t *faces;
} adjacency_case;

static const adjacency_case adjacency_cases[] = {
    /* the triangle: each vertex has the other two, on one face each */
    {"triangle", mesh_triangle, 3, (const uint32_t[]){0, 2, 4, 6},
     (const int32_t[]){1, 2, 0, 2, 0, 1}, (const uint16_t[]){1, 1, 1, 1, 1, 1}},
    /* the square: rows 0: 1 2 3 | 1: 0 2 | 2: 0 1 3 | 3: 0 2, the diagonal on two faces */
    {"square", mesh_square, 4, (const uint32_t[]){0, 3, 5, 8, 10},
     (const int32_t[]){1, 2, 3, 0, 2, 0, 1, 3, 0, 2},
     (const uint16_t[]){1, 2, 1, 1, 1, 2, 1, 1, 1, 1}},
};

static void test_adjacency_of_small_mesh_is_exact(void **state)
{
    const adjacency_case *c = *state;
    meshd_mesh *m = c->mesh();
    meshd_adjacency *a = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, NULL), MESHD_OK);
    assert_non_null(a);
    for (size_t i = 0; i <= c->rows; i++)
        if (a->start[i] != c->start[i])
            fail_msg("%s: start[%zu] = %u, expected %u", c->name, i, a->start[i], c->start[i]);
    for (uint32_t i = 0; i < c->start[c->rows]; i++)
        if (a->neighbor[i] != c->neighbor[i] || a->faces[i] != c->faces[i])
            fail_msg("%s: entry %u is neighbour %d on %u faces, expected %d on %u", c->name, i,
                     a->neighbor[i], a->faces[i], c->neighbor[i], c->faces[i]);
    meshd_adjacency_free(a);
    meshd_mesh_free(m);
}

static void test_adjacency_rows_are_sorted_and_symmetric_on_shuffled_torus(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_torus_grid(5, 6, true);
    meshd_adjacency *a = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, NULL), MESHD_OK);
    assert_non_null(a);
    check_adjacency(m, a);
    for (size_t v = 0; v < m->vertex_count; v++) {
        assert_int_equal(a->start[v + 1] - a->start[v], 6);   /* regular grid: valence 6 */
        for (uint32_t i = a->start[v]; i < a->start[v + 1]; i++) assert_int_equal(a->faces[i], 2);
    }
    meshd_adjacency_free(a);
    meshd_mesh_free(m);
}

static void test_adjacency_counts_three_faces_on_nonmanifold_edge(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_three_on_edge();
    meshd_adjacency *a = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, NULL), MESHD_OK);
    assert_non_null(a);
    check_adjacency(m, a);
    assert_int_equal(adj_faces(a, 0, 1), 3);
    assert_int_equal(adj_faces(a, 1, 0), 3);
    assert_int_equal(adj_faces(a, 0, 2), 1);
    assert_int_equal(adj_faces(a, 2, 3), 0);
    meshd_adjacency_free(a);
    meshd_mesh_free(m);
}

static void test_adjacency_face_count_saturates_at_65535(void **state)
{
    (void)state;
    const size_t n = 70000;   /* triangles (0, 1, k + 2) */
    meshd_mesh *m = meshd_mesh_create(n + 2, n, NULL);
    assert_non_null(m);
    memset(m->positions, 0, (n + 2) * 3 * sizeof(double));
    for (size_t k = 0; k < n; k++) {
        m->faces[3 * k] = 0;
        m->faces[3 * k + 1] = 1;
        m->faces[3 * k + 2] = (int32_t)(k + 2);
    }
    meshd_adjacency *a = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, NULL), MESHD_OK);
    assert_non_null(a);
    assert_int_equal(adj_faces(a, 0, 1), 65535);
    assert_int_equal(adj_faces(a, 1, 0), 65535);
    assert_int_equal(a->start[1] - a->start[0], n + 1);
    assert_int_equal(adj_faces(a, 0, 2), 1);
    assert_int_equal(a->start[n + 2], 2 * (2 * n + 1));
    for (int v = 0; v < 2; v++)   /* long rows, sorted by the heapsort path */
        for (uint32_t i = a->start[v] + 1; i < a->start[v + 1]; i++)
            assert_true(a->neighbor[i - 1] < a->neighbor[i]);
    meshd_halfedge *he = NULL;
    assert_int_equal(meshd_halfedge_build(m, &he, NULL), MESHD_OK);
    assert_non_null(he);
    assert_int_equal(he->edge_count, 2 * n + 1);
    assert_int_equal(he->edge_faces[0], n);   /* not saturated in the half-edge structure */
    meshd_halfedge_free(he);
    meshd_adjacency_free(a);
    meshd_mesh_free(m);
}

static void test_adjacency_sorts_the_long_row_of_a_large_fan(void **state)
{
    (void)state;
    /* centre 0 in 40 triangles (a row of 80 raw entries), ring numbered backwards */
    const int n = 40;
    meshd_mesh *m = meshd_mesh_create((size_t)n + 1, (size_t)n, NULL);
    assert_non_null(m);
    memset(m->positions, 0, (size_t)(n + 1) * 3 * sizeof(double));
    for (int i = 0; i < n; i++) {
        m->faces[3 * i] = 0;
        m->faces[3 * i + 1] = n - i;
        m->faces[3 * i + 2] = n - (i + 1) % n;
    }
    meshd_adjacency *a = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, NULL), MESHD_OK);
    assert_non_null(a);
    check_adjacency(m, a);
    assert_int_equal(a->start[1] - a->start[0], n);
    for (int i = 0; i < n; i++) {
        assert_int_equal(a->neighbor[i], i + 1);
        assert_int_equal(a->faces[i], 2);
    }
    meshd_adjacency_free(a);
    meshd_mesh_free(m);
}

static void test_adjacency_of_isolated_vertex_is_an_empty_row(void **state)
{
    (void)state;
    static const double p[] = {0, 0, 0, 9, 9, 9, 1, 0, 0, 0, 1, 0};
    static const int32_t f[] = {0, 2, 3};
    meshd_mesh *m = MESH(p, f);
    meshd_adjacency *a = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, NULL), MESHD_OK);
    assert_non_null(a);
    assert_int_equal(a->start[1], a->start[2]);
    check_adjacency(m, a);
    meshd_adjacency_free(a);
    meshd_mesh_free(m);
}

/* ---- half-edges ---------------------------------------------------------------------------- */

static void test_halfedge_numbers_edges_in_order_of_first_appearance(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_square();
    meshd_halfedge *he = NULL;
    assert_int_equal(meshd_halfedge_build(m, &he, NULL), MESHD_OK);
    assert_non_null(he);
    assert_int_equal(he->edge_count, 5);
    static const int32_t edge[] = {0, 1, 2, 2, 3, 4};
    static const int32_t twin[] = {-1, -1, 3, 2, -1, -1};
    static const int32_t ev[] = {0, 1, 1, 2, 0, 2, 2, 3, 0, 3};
    static const uint32_t ef[] = {1, 1, 2, 1, 1};
    for (int h = 0; h < 6; h++) {
        assert_int_equal(he->edge[h], edge[h]);
        assert_int_equal(he->twin[h], twin[h]);
    }
    for (int i = 0; i < 10; i++) assert_int_equal(he->edge_vertices[i], ev[i]);
    for (int e = 0; e < 5; e++) assert_int_equal(he->edge_faces[e], ef[e]);
    meshd_halfedge_free(he);
    meshd_mesh_free(m);
}

static void test_halfedge_twins_run_opposite_on_oriented_closed_meshes(void **state)
{
    (void)state;
    meshd_mesh *ms[] = {mesh_tetrahedron(), mesh_torus_grid(5, 6, false), mesh_torus_grid(4, 3, true)};
    for (size_t i = 0; i < 3; i++) {
        meshd_halfedge *he = NULL;
        assert_int_equal(meshd_halfedge_build(ms[i], &he, NULL), MESHD_OK);
        assert_non_null(he);
        check_halfedge(ms[i], he);
        assert_int_equal(2 * he->edge_count, 3 * ms[i]->face_count);   /* closed */
        for (size_t h = 0; h < 3 * ms[i]->face_count; h++) {
            int32_t t = he->twin[h];
            assert_true(t >= 0);
            assert_int_equal(tail(ms[i], (size_t)t), head(ms[i], h));
            assert_int_equal(head(ms[i], (size_t)t), tail(ms[i], h));
        }
        meshd_halfedge_free(he);
        meshd_mesh_free(ms[i]);
    }
}

static void test_halfedge_pairs_same_direction_twins_on_moebius_strip(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_moebius(5);
    meshd_halfedge *he = NULL;
    assert_int_equal(meshd_halfedge_build(m, &he, NULL), MESHD_OK);
    assert_non_null(he);
    check_halfedge(m, he);
    assert_int_equal(he->edge_count, 20);
    /* the glued edge 0-5: h0 = 0 -> 5 in face 0, and 0 -> 5 again in face 9 */
    assert_int_equal(he->twin[0], 28);
    assert_int_equal(tail(m, 28), 0);
    assert_int_equal(head(m, 28), 5);
    meshd_halfedge_free(he);
    meshd_mesh_free(m);
}

static void test_halfedge_nonmanifold_edge_has_no_twins(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_three_on_edge();
    meshd_halfedge *he = NULL;
    assert_int_equal(meshd_halfedge_build(m, &he, NULL), MESHD_OK);
    assert_non_null(he);
    check_halfedge(m, he);
    assert_int_equal(he->edge_count, 7);
    assert_int_equal(he->edge_faces[0], 3);
    for (int h = 0; h < 9; h++) assert_int_equal(he->twin[h], -1);
    assert_int_equal(he->edge[0], 0);
    assert_int_equal(he->edge[3], 0);
    assert_int_equal(he->edge[6], 0);
    meshd_halfedge_free(he);
    meshd_mesh_free(m);
}

static void test_adjacency_and_halfedge_agree_on_generated_meshes(void **state)
{
    (void)state;
    meshd_mesh *ms[] = {mesh_triangle(), mesh_square(), mesh_tetrahedron(), mesh_three_on_edge(),
                        mesh_moebius(5), mesh_torus_grid(5, 6, true)};
    for (size_t i = 0; i < sizeof ms / sizeof ms[0]; i++) {
        check_both(ms[i]);
        meshd_mesh_free(ms[i]);
    }
}

static void test_empty_mesh_builds_empty_structures(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_mesh_create(0, 0, NULL);
    assert_non_null(m);
    meshd_adjacency *a = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, NULL), MESHD_OK);
    meshd_halfedge *he = NULL;
    assert_int_equal(meshd_halfedge_build(m, &he, NULL), MESHD_OK);
    assert_non_null(a);
    assert_non_null(he);
    assert_int_equal(a->start[0], 0);
    assert_int_equal(he->edge_count, 0);
    meshd_halfedge_free(he);
    meshd_adjacency_free(a);
    meshd_adjacency_free(NULL);
    meshd_halfedge_free(NULL);
    meshd_mesh_free(m);
}

static void test_real_bunny_adjacency_and_halfedge_agree(void **state)
{
    (void)state;
    meshd_mesh *m = read_shared_mesh("stanford-bunny.obj");
    if (!m) skip();
    meshd_run run;
    meshd_run_init(&run);
    meshd_adjacency *a = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, &run), MESHD_OK);
    meshd_halfedge *he = NULL;
    assert_int_equal(meshd_halfedge_build(m, &he, &run), MESHD_OK);
    assert_non_null(a);
    assert_non_null(he);
    assert_int_equal(he->edge_count, 104288);
    assert_int_equal(a->start[m->vertex_count], 2 * 104288);
    size_t boundary = 0, sum = 0;
    for (size_t e = 0; e < he->edge_count; e++) {
        boundary += he->edge_faces[e] == 1;
        sum += he->edge_faces[e];
        assert_int_equal(adj_faces(a, he->edge_vertices[2 * e], he->edge_vertices[2 * e + 1]),
                         he->edge_faces[e]);
    }
    assert_int_equal(boundary, 223);
    assert_int_equal(sum, 3 * m->face_count);
    for (size_t v = 0; v < m->vertex_count; v++)
        for (uint32_t i = a->start[v] + 1; i < a->start[v + 1]; i++)
            assert_true(a->neighbor[i - 1] < a->neighbor[i]);
    for (size_t h = 0; h < 3 * m->face_count; h++)
        if (he->twin[h] >= 0) assert_int_equal(he->twin[he->twin[h]], h);
    meshd_halfedge_free(he);
    meshd_adjacency_free(a);
    meshd_mesh_free(m);
}

/* ---- failures ------------------------------------------------------------------------------ */

static void test_bad_indices_are_input_errors(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_square();
    int32_t bad[][3] = {{0, 2, 4}, {0, 2, -1}, {0, 2, 2}};
    for (int i = 0; i < 3; i++) {
        memcpy(m->faces + 3, bad[i], sizeof bad[i]);
        meshd_run run;
        meshd_run_init(&run);
        meshd_adjacency *a = NULL;
        meshd_halfedge *he = NULL;
        assert_int_equal(meshd_adjacency_build(m, &a, &run), MESHD_E_INPUT);
        assert_null(a);
        assert_int_equal(run.status, MESHD_E_INPUT);
        assert_non_null(strstr(run.message, "face 1"));
        meshd_run_init(&run);
        assert_int_equal(meshd_halfedge_build(m, &he, &run), MESHD_E_INPUT);
        assert_null(he);
        assert_int_equal(run.status, MESHD_E_INPUT);
    }
    meshd_mesh_free(m);
}

static void test_allocation_failures_return_nomem_and_leak_nothing(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_torus_grid(4, 3, true);
    for (int which = 0; which < 2; which++) {
        long n = 0;
        for (;; n++) {
            meshd_run run;
            meshd_run_init(&run);
            meshd_alloc_fail_at(n);
            meshd_halfedge *he = NULL;
            meshd_adjacency *a = NULL;
            meshd_status st = which ? meshd_halfedge_build(m, &he, &run)
                                    : meshd_adjacency_build(m, &a, &run);
            void *r = which ? (void *)he : (void *)a;
            meshd_alloc_fail_at(-1);
            assert_int_equal(st, run.status);
            if (r) {
                assert_int_equal(run.status, MESHD_OK);
                if (which) meshd_halfedge_free(r);
                else meshd_adjacency_free(r);
                break;
            }
            assert_int_equal(run.status, MESHD_E_NOMEM);
            assert_true(n < 100);
        }
        assert_true(n >= 5);
    }
    meshd_mesh_free(m);
}

static void test_cancel_flag_stops_both_builds(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_torus_grid(4, 3, false);
    atomic_int cancel = 1;
    meshd_run run;
    meshd_run_init(&run);
    run.cancel = &cancel;
    meshd_adjacency *a = NULL;
    meshd_halfedge *he = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, &run), MESHD_E_CANCELED);
    assert_null(a);
    meshd_run_init(&run);
    run.cancel = &cancel;
    assert_int_equal(meshd_halfedge_build(m, &he, &run), MESHD_E_CANCELED);
    assert_null(he);
    meshd_mesh_free(m);
}

/* Every corner is listed once, under its own vertex, ascending; a vertex in no face has an
 * empty row. */
static void test_vertex_corners_list_each_corner_under_its_vertex(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_torus_grid(7, 5, true);
    uint32_t *start = NULL, *corner = NULL;
    assert_true(m->face_count > 0);
    assert_int_equal(meshd_vertex_corners(m, &start, &corner, NULL), MESHD_OK);
    assert_int_equal(start[0], 0);
    assert_int_equal(start[m->vertex_count], 3 * m->face_count);
    for (size_t v = 0; v < m->vertex_count; v++) {
        uint32_t corners = 0;
        for (size_t h = 0; h < 3 * m->face_count; h++) corners += m->faces[h] == (int32_t)v;
        assert_int_equal(start[v + 1] - start[v], corners);
        for (uint32_t i = start[v]; i < start[v + 1]; i++) {
            assert_int_equal(m->faces[corner[i]], (int32_t)v);
            if (i > start[v]) assert_true(corner[i - 1] < corner[i]);
        }
    }
    meshd_free(start);
    meshd_free(corner);
    meshd_mesh_free(m);
    /* allocation failure: NOMEM, nothing allocated */
    meshd_mesh *t = mesh_triangle();
    meshd_run run;
    meshd_run_init(&run);
    meshd_alloc_fail_at(0);
    assert_int_equal(meshd_vertex_corners(t, &start, &corner, &run), MESHD_E_NOMEM);
    meshd_alloc_fail_at(-1);
    meshd_mesh_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        /* the exact small-mesh cases under the names they had as two tests */
        {"test_adjacency_of_triangle_has_two_boundary_neighbours_each",
         test_adjacency_of_small_mesh_is_exact, NULL, NULL, (void *)&adjacency_cases[0]},
        {"test_adjacency_of_square_counts_two_faces_on_the_diagonal",
         test_adjacency_of_small_mesh_is_exact, NULL, NULL, (void *)&adjacency_cases[1]},
        cmocka_unit_test(test_adjacency_rows_are_sorted_and_symmetric_on_shuffled_torus),
        cmocka_unit_test(test_adjacency_counts_three_faces_on_nonmanifold_edge),
        cmocka_unit_test(test_adjacency_face_count_saturates_at_65535),
        cmocka_unit_test(test_adjacency_sorts_the_long_row_of_a_large_fan),
        cmocka_unit_test(test_adjacency_of_isolated_vertex_is_an_empty_row),
        cmocka_unit_test(test_halfedge_numbers_edges_in_order_of_first_appearance),
        cmocka_unit_test(test_halfedge_twins_run_opposite_on_oriented_closed_meshes),
        cmocka_unit_test(test_halfedge_pairs_same_direction_twins_on_moebius_strip),
        cmocka_unit_test(test_halfedge_nonmanifold_edge_has_no_twins),
        cmocka_unit_test(test_adjacency_and_halfedge_agree_on_generated_meshes),
        cmocka_unit_test(test_empty_mesh_builds_empty_structures),
        cmocka_unit_test(test_real_bunny_adjacency_and_halfedge_agree),
        cmocka_unit_test(test_bad_indices_are_input_errors),
        cmocka_unit_test(test_allocation_failures_return_nomem_and_leak_nothing),
        cmocka_unit_test(test_cancel_flag_stops_both_builds),
        cmocka_unit_test(test_vertex_corners_list_each_corner_under_its_vertex),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
