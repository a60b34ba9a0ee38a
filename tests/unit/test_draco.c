/* Tests of engine/draco: the attribute layout (ids a client relies on), round trips that
 * check every field stays with its vertex through vertex_id (also across edgebreaker's
 * reordering and its split of non-manifold vertices), the precision promises (exact
 * integers, uv and texcoords; positions and float fields within one quantization step;
 * draco_qp 0 exact to float32; draco_cl 0 keeps the order), per-corner texcoords with a
 * seam, the files draco_encoder made in ../shared/meshes, every error with what and where
 * (bad magic, truncated header, versions, point clouds, no positions, every truncation,
 * corrupted bytes), the options, and allocation failures. */
#include <stdint.h>
#include <string.h>

#include "testutil.h"

#include "alloc.h"
#include "io/draco.h"
#include "io/io.h"
#include "mesh.h"
#include "shapes.h"
#include "topology.h"

/* ------------------------------------------------------------------ helpers */

static unsigned char *encode(const meshd_mesh *m, int qp, int cl, bool vertex_id, size_t *size)
{
    meshd_draco_options o;
    meshd_draco_options_init(&o);
    o.quantization_bits = qp;
    o.compression_level = cl;
    o.vertex_id = vertex_id;
    unsigned char *data = NULL;
    meshd_run run;
    meshd_run_init(&run);
    meshd_status st = meshd_draco_encode(m, &o, &data, size, &run);
    if (st) fail_msg("encode: %s", run.message);
    return data;
}

static meshd_mesh *decode(const unsigned char *data, size_t size)
{
    meshd_mesh *m = NULL;
    meshd_run run;
    meshd_run_init(&run);
    meshd_status st = meshd_draco_read(data, size, NULL, &m, &run);
    if (st) fail_msg("decode: %s", run.message);
    assert_int_equal(meshd_mesh_validate(m, &run), MESHD_OK);
    return m;
}

/* The file as a client decoder sees it: one vertex per Draco point, vertex_id a field. */
static meshd_mesh *decode_points(const unsigned char *data, size_t size)
{
    meshd_mesh *m = NULL;
    meshd_run run;
    meshd_run_init(&run);
    meshd_status st = meshd_draco_read_points(data, size, &m, &run);
    if (st) fail_msg("decode: %s", run.message);
    assert_int_equal(meshd_mesh_validate(m, &run), MESHD_OK);
    assert_non_null(meshd_mesh_field(m, false, "vertex_id"));
    return m;
}

/* 0, 1, ..., n-1 as doubles (the vertex_id of meshd's own reading). */
static double *iota(size_t n)
{
    double *x = malloc((n ? n : 1) * sizeof *x);
    for (size_t i = 0; i < n; i++) x[i] = (double)i;
    return x;
}

/* The decode error's status, and that its message contains want. */
static void decode_err(const void *data, size_t size, meshd_status want, const char *msg)
{
    meshd_mesh *m = NULL;
    meshd_run run;
    meshd_run_init(&run);
    meshd_status st = meshd_draco_read(data, size, NULL, &m, &run);
    if (st != want) fail_msg("status %d (want %d): %s", st, want, run.message);
    assert_null(m);
    if (msg && !strstr(run.message, msg)) fail_msg("message '%s' lacks '%s'", run.message, msg);
}

static double extent(const double *x, size_t n, size_t dims, size_t d)
{
    double lo = x[d], hi = x[d];
    for (size_t i = 0; i < n; i++) {
        if (x[dims * i + d] < lo) lo = x[dims * i + d];
        if (x[dims * i + d] > hi) hi = x[dims * i + d];
    }
    return hi - lo;
}

/* One quantization step of Draco's uniform quantizer over the largest extent. */
static double step(const double *x, size_t n, size_t dims, int qp)
{
    double r = 0;
    for (size_t d = 0; d < dims; d++)
        if (extent(x, n, dims, d) > r) r = extent(x, n, dims, d);
    return r / ((1 << qp) - 1) + 1e-6 * r;
}

/* A face as a canonical rotation (smallest index first, orientation kept). */
static void canon(const int32_t *f, int64_t out[3])
{
    int k = f[0] < f[1] ? (f[0] < f[2] ? 0 : 2) : (f[1] < f[2] ? 1 : 2);
    for (int i = 0; i < 3; i++) out[i] = f[(k + i) % 3];
}

static int cmp_face(const void *a, const void *b)
{
    const int64_t *x = a, *y = b;
    for (int i = 0; i < 3; i++)
        if (x[i] != y[i]) return x[i] < y[i] ? -1 : 1;
    return 0;
}

/* The faces of d, mapped through vid, are those of m (as sets, orientation kept). */
static void assert_same_faces(const meshd_mesh *m, const meshd_mesh *d, const double *vid)
{
    assert_int_equal(d->face_count, m->face_count);
    int64_t *a = malloc(m->face_count * sizeof(int64_t[3])), *b = malloc(d->face_count * sizeof(int64_t[3]));
    for (size_t f = 0; f < m->face_count; f++) {
        canon(m->faces + 3 * f, a + 3 * f);
        int32_t g[3];
        for (int k = 0; k < 3; k++) g[k] = (int32_t)vid[d->faces[3 * f + k]];
        canon(g, b + 3 * f);
    }
    qsort(a, m->face_count, sizeof(int64_t[3]), cmp_face);
    qsort(b, d->face_count, sizeof(int64_t[3]), cmp_face);
    assert_memory_equal(a, b, m->face_count * sizeof(int64_t[3]));
    free(a);
    free(b);
}

/* A sphere with a float field, an integer field, a unit normal and a uv field. */
static meshd_mesh *sphere_with_fields(unsigned sub)
{
    meshd_mesh *m = meshd_shape_sphere(2.0, sub, NULL);
    assert_non_null(m);
    double *h = meshd_mesh_add_field(m, false, "height", 1, NULL);
    double *sv = meshd_mesh_add_field(m, false, "source_vertex", 1, NULL);
    double *n = meshd_mesh_add_field(m, false, "normal", 3, NULL);
    double *uv = meshd_mesh_add_field(m, false, "uv", 2, NULL);
    for (size_t i = 0; i < m->vertex_count; i++) {
        const double *x = m->positions + 3 * i;
        h[i] = x[2] * x[2] - 0.3 * x[0];
        sv[i] = 1000.0 + 7.0 * (double)i;
        for (int k = 0; k < 3; k++) n[3 * i + k] = x[k] / 2.0;
        uv[2 * i] = 0.123456789 * x[0];
        uv[2 * i + 1] = 1e-7 * (double)i;
    }
    return m;
}

/* ------------------------------------------------------------------ layout */

static void test_layout_gives_position_first_fields_in_order_vertex_id_last(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(1);
    meshd_mesh_add_field(m, false, "vertex_id", 1, NULL); /* reserved: not written as a field */
    meshd_draco_attribute a[8];
    size_t n = meshd_draco_layout(m, a, 8);
    assert_int_equal(n, 6);
    const char *names[] = {"position", "height", "source_vertex", "normal", "uv", "vertex_id"};
    const char *types[] = {"POSITION", "GENERIC", "GENERIC", "NORMAL", "TEX_COORD", "GENERIC"};
    const unsigned dims[] = {3, 1, 1, 3, 2, 1};
    for (size_t i = 0; i < n; i++) {
        assert_string_equal(a[i].name, names[i]);
        assert_string_equal(a[i].type, types[i]);
        assert_int_equal(a[i].id, i);
        assert_int_equal(a[i].dims, dims[i]);
    }
    assert_int_equal(meshd_draco_layout(m, NULL, 0), 6);
    meshd_mesh_free(m);
}

/* ------------------------------------------------------------------ round trips */

static void check_round_trip(const meshd_mesh *m, int qp, int cl)
{
    size_t size;
    unsigned char *data = encode(m, qp, cl, true, &size);
    for (int view = 0; view < 2; view++) {
    /* view 0: a client's (points, vertex_id); view 1: meshd's (the mesh it wrote, in order) */
    meshd_mesh *d = view ? decode(data, size) : decode_points(data, size);
    const meshd_field *vidf = meshd_mesh_field(d, false, "vertex_id");
    assert_true(view ? vidf == NULL : vidf != NULL);
    double *own = view ? iota(d->vertex_count) : NULL;
    const double *vid = view ? own : vidf->data;
    assert_int_equal(d->vertex_count, m->vertex_count);   /* a manifold mesh: no split */
    const double ps = step(m->positions, m->vertex_count, 3, qp);
    const meshd_field *h = meshd_mesh_field(m, false, "height");
    const double hs = step(h->data, m->vertex_count, 1, qp);
    for (size_t i = 0; i < d->vertex_count; i++) {
        const double v = vid[i];
        assert_true(v >= 0 && v < (double)m->vertex_count && v == (double)(size_t)v);
        const size_t o = (size_t)v;
        for (int k = 0; k < 3; k++) assert_near(d->positions[3 * i + k], m->positions[3 * o + k], ps);
        assert_near(meshd_mesh_field(d, false, "height")->data[i], h->data[o], hs);
        /* integers and uv: exact */
        assert_true(meshd_mesh_field(d, false, "source_vertex")->data[i] ==
                    meshd_mesh_field(m, false, "source_vertex")->data[o]);
        for (int k = 0; k < 2; k++)
            assert_true(meshd_mesh_field(d, false, "uv")->data[2 * i + k] ==
                        (double)(float)meshd_mesh_field(m, false, "uv")->data[2 * o + k]);
        for (int k = 0; k < 3; k++)
            assert_near(meshd_mesh_field(d, false, "normal")->data[3 * i + k],
                        meshd_mesh_field(m, false, "normal")->data[3 * o + k], 2e-3);
    }
    assert_same_faces(m, d, vid);
    free(own);
    meshd_mesh_free(d);
    }
    meshd_free(data);
}

static void test_round_trip_keeps_every_field_with_its_vertex(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(3);
    check_round_trip(m, 14, 7);
    check_round_trip(m, 11, 10);
    check_round_trip(m, 20, 1);
    meshd_mesh_free(m);
}

static void test_edgebreaker_reorders_and_vertex_id_maps_back(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(3);
    size_t size;
    unsigned char *data = encode(m, 14, 7, true, &size);
    meshd_mesh *d = decode_points(data, size);
    const double *vid = meshd_mesh_field(d, false, "vertex_id")->data;
    size_t moved = 0;
    for (size_t i = 0; i < d->vertex_count; i++) moved += vid[i] != (double)i;
    assert_true(moved > d->vertex_count / 2); /* why vertex_id exists */
    meshd_mesh_free(d);
    meshd_free(data);
    meshd_mesh_free(m);
}

static void test_level_0_is_sequential_and_keeps_the_order(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(2);
    size_t size;
    unsigned char *data = encode(m, 14, 0, true, &size);
    meshd_mesh *d = decode_points(data, size);
    const double *vid = meshd_mesh_field(d, false, "vertex_id")->data;
    for (size_t i = 0; i < d->vertex_count; i++) assert_true(vid[i] == (double)i);
    for (size_t f = 0; f < 3 * m->face_count; f++) assert_int_equal(d->faces[f], m->faces[f]);
    meshd_mesh_free(d);
    meshd_free(data);
    meshd_mesh_free(m);
}

static void test_qp_0_is_exact_to_float32(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(2);
    size_t size;
    unsigned char *data = encode(m, 0, 7, true, &size);
    meshd_mesh *d = decode_points(data, size);
    const double *vid = meshd_mesh_field(d, false, "vertex_id")->data;
    const double *h0 = meshd_mesh_field(m, false, "height")->data;
    const double *h1 = meshd_mesh_field(d, false, "height")->data;
    const double *n0 = meshd_mesh_field(m, false, "normal")->data;
    const double *n1 = meshd_mesh_field(d, false, "normal")->data;
    for (size_t i = 0; i < d->vertex_count; i++) {
        size_t o = (size_t)vid[i];
        for (int k = 0; k < 3; k++) {
            assert_true(d->positions[3 * i + k] == (double)(float)m->positions[3 * o + k]);
            assert_true(n1[3 * i + k] == (double)(float)n0[3 * o + k]);
        }
        assert_true(h1[i] == (double)(float)h0[o]);
    }
    meshd_mesh_free(d);
    meshd_free(data);
    meshd_mesh_free(m);
}

static void test_values_near_float_max_are_stored_unquantized(void **state)
{
    /* a range over float's (from -3e38 to 3e38) crashed Draco's quantizer (a fuzzer find):
     * such attributes are written unquantized, exact to float32 */
    (void)state;
    meshd_mesh *m = sphere_with_fields(1);
    double *h = meshd_mesh_field(m, false, "height")->data;
    for (size_t i = 0; i < 3 * m->vertex_count; i++) m->positions[i] *= 1.5e38;
    for (size_t i = 0; i < m->vertex_count; i++) h[i] = i % 2 ? 3e38 : -3e38;
    size_t size;
    unsigned char *data = encode(m, MESHD_DRACO_QP_DEFAULT, MESHD_DRACO_CL_DEFAULT, true, &size);
    meshd_mesh *d = decode(data, size);
    assert_int_equal(d->vertex_count, m->vertex_count);
    const double *h1 = meshd_mesh_field(d, false, "height")->data;
    for (size_t i = 0; i < m->vertex_count; i++) {
        for (int k = 0; k < 3; k++)
            assert_true(d->positions[3 * i + k] == (double)(float)m->positions[3 * i + k]);
        assert_true(h1[i] == (double)(float)h[i]);
    }
    meshd_mesh_free(d);
    meshd_free(data);
    meshd_mesh_free(m);
}

static void test_wide_integer_fields_are_exact_and_cheap(void **state)
{
    /* libdraco's integer coder sizes a table by the largest residual: an id field up to 1e9
     * took 3.9 GB to write (a fuzzer find), values near 2^31 threw. Integers beyond 2^20 are
     * stored as float64: exact, in both coders, and a mesh of small ones stays int32 */
    (void)state;
    meshd_mesh *m = sphere_with_fields(2);
    double *id = meshd_mesh_add_field(m, false, "scan_id", 1, NULL);
    double *pair = meshd_mesh_add_field(m, false, "pair", 2, NULL);
    uint64_t x = 88172645463325252ull;
    for (size_t i = 0; i < m->vertex_count; i++) {
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        id[i] = (double)(x % 1000000000u);
        pair[2 * i] = i % 2 ? 2147483647.0 : -2147483648.0;
        pair[2 * i + 1] = (double)(1ull << 40) + (double)i;
    }
    for (int cl = 0; cl <= MESHD_DRACO_CL_MAX; cl += MESHD_DRACO_CL_DEFAULT) {
        size_t size;
        unsigned char *data = encode(m, MESHD_DRACO_QP_DEFAULT, cl, true, &size);
        /* well under the 8 bytes a value takes raw, times the values, plus the rest */
        assert_true(size < 64 * m->vertex_count);
        meshd_mesh *d = decode(data, size);
        assert_int_equal(d->vertex_count, m->vertex_count);
        const double *id1 = meshd_mesh_field(d, false, "scan_id")->data;
        const double *pair1 = meshd_mesh_field(d, false, "pair")->data;
        const double *sv = meshd_mesh_field(m, false, "source_vertex")->data;
        const double *sv1 = meshd_mesh_field(d, false, "source_vertex")->data;
        for (size_t i = 0; i < m->vertex_count; i++) {
            assert_true(id1[i] == id[i]);
            assert_true(pair1[2 * i] == pair[2 * i] && pair1[2 * i + 1] == pair[2 * i + 1]);
            assert_true(sv1[i] == sv[i]);
        }
        meshd_mesh_free(d);
        meshd_free(data);
    }
    meshd_mesh_free(m);
}

static void test_float64_positions_beyond_float32_are_refused(void **state)
{
    /* meshd writes float32 positions: a float64 1e300 read would be a mesh it cannot write */
    (void)state;
    size_t size;
    char *data = read_test_data("position_float64_1e300.drc", &size);
    decode_err(data, size, MESHD_E_INPUT, "vertex 1 (position value 1) is not finite in float32");
    free(data);
}

static void test_many_attributes_and_wide_fields(void **state)
{
    /* libdraco's edgebreaker writes undecodable files past 129 attributes and crashes past
     * ~255 (a fuzzer find, through glTF's one attribute per component): such meshes are
     * written with the sequential coder. A field of more components than a Draco attribute
     * holds (127, an int8_t) is refused by name; 256 crashed the encoder */
    (void)state;
    meshd_mesh *m = meshd_shape_sphere(1.0, 1, NULL);
    assert_non_null(m);
    char name[16];
    for (int i = 0; i < 300; i++) {
        snprintf(name, sizeof name, "f%d", i);
        double *x = meshd_mesh_add_field(m, false, name, 1, NULL);
        for (size_t v = 0; v < m->vertex_count; v++) x[v] = (double)(i + (int)v) + 0.5;
    }
    size_t size;
    unsigned char *data = encode(m, MESHD_DRACO_QP_DEFAULT, MESHD_DRACO_CL_DEFAULT, true, &size);
    meshd_mesh *d = decode(data, size);
    assert_int_equal(d->vertex_fields.count, 300);
    const double *x = meshd_mesh_field(d, false, "f299")->data;
    for (size_t v = 0; v < m->vertex_count; v++) assert_true(fabs(x[v] - (299.5 + (double)v)) < 1e-2);
    meshd_mesh_free(d);
    meshd_free(data);
    meshd_mesh_free(m);

    m = meshd_shape_sphere(1.0, 1, NULL);
    assert_non_null(m);
    assert_non_null(meshd_mesh_add_field(m, false, "wide", 256, NULL));
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_draco_encode(m, NULL, &data, &size, &run), MESHD_E_INPUT);
    assert_non_null(strstr(run.message, "field wide has 256 components, over the 127"));
    meshd_mesh_free(m);
}

static void test_bool_attributes_read_as_zero_or_one(void **state)
{
    /* a DT_BOOL attribute holds the file's bytes; Draco's own conversion loads them as
     * bool, undefined for any byte but 0 and 1 (a fuzzer find, this file has a 0x60) */
    (void)state;
    size_t size;
    char *data = read_test_data("bool_attribute_bytes.drc", &size);
    meshd_mesh *d = decode((unsigned char *)data, size);
    assert_int_equal(d->vertex_count, 4);
    for (size_t i = 0; i < 3 * d->vertex_count; i++)
        assert_true(d->positions[i] == 0 || d->positions[i] == 1);
    meshd_mesh_free(d);
    free(data);
}

static void test_vertices_no_face_uses_are_not_written(void **state)
{
    /* edgebreaker cannot carry them, and Draco's sequential decoder refuses more points
     * than 3 per face (a fuzzer find: level 0 wrote files nobody could read) */
    (void)state;
    meshd_mesh *m = meshd_mesh_create(5, 1, NULL);
    assert_non_null(m);
    const double x[15] = {0, 0, 0, 9, 9, 9, 1, 0, 0, 8, 8, 8, 0, 1, 0};
    memcpy(m->positions, x, sizeof x);
    m->faces[0] = 0, m->faces[1] = 2, m->faces[2] = 4;
    double *h = meshd_mesh_add_field(m, false, "height", 1, NULL);
    for (int i = 0; i < 5; i++) h[i] = 10 + i;
    for (int cl = 0; cl <= MESHD_DRACO_CL_MAX; cl += 7) {
        size_t size;
        unsigned char *data = encode(m, 0, cl, true, &size);
        meshd_mesh *d = decode(data, size);
        assert_int_equal(d->vertex_count, 3);
        assert_int_equal(d->face_count, 1);
        const double *h1 = meshd_mesh_field(d, false, "height")->data;
        assert_true(h1[0] == 10 && h1[1] == 12 && h1[2] == 14); /* the used ones, in order */
        assert_true(d->positions[3] == 1 && d->positions[7] == 1);
        meshd_mesh_free(d);
        meshd_free(data);
    }
    meshd_mesh_free(m);
}

static void test_a_vertex_only_dropped_faces_use_is_no_vertex(void **state)
{
    /* a face repeating a vertex is dropped; a vertex only such faces used goes with it */
    (void)state;
    size_t size;
    char *data = read_test_data("vertex_only_in_a_dropped_face.drc", &size);
    meshd_mesh *m = decode((const unsigned char *)data, size);
    assert_int_equal(m->vertex_count, 3);
    assert_int_equal(m->face_count, 1);
    assert_int_equal(m->dropped_faces, 1);
    assert_int_equal(m->unreferenced_vertices, 1);
    meshd_mesh_free(m);
    free(data);
}

static void test_without_vertex_id_there_is_no_such_field(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(1);
    size_t size;
    unsigned char *data = encode(m, 14, 7, false, &size);
    meshd_mesh *d = decode(data, size);
    assert_null(meshd_mesh_field(d, false, "vertex_id"));
    assert_int_equal(d->vertex_fields.count, 4);
    meshd_mesh_free(d);
    meshd_free(data);
    meshd_mesh_free(m);
}

/* Two tetrahedra sharing vertex 0: a non-manifold vertex (its faces form two fans). */
static meshd_mesh *two_tetrahedra(void)
{
    static const double p[] = {0, 0, 0,  1, 0, 0,  0, 1, 0,  0, 0, 1,
                               -1, 0, 0,  0, -1, 0,  0, 0, -1};
    static const int32_t f[] = {0, 2, 1,  0, 1, 3,  0, 3, 2,  1, 2, 3,
                                0, 4, 5,  0, 6, 4,  0, 5, 6,  4, 6, 5};
    meshd_mesh *m = meshd_mesh_create(7, 8, NULL);
    memcpy(m->positions, p, sizeof p);
    memcpy(m->faces, f, sizeof f);
    double *t = meshd_mesh_add_field(m, false, "tag", 1, NULL);
    double *c = meshd_mesh_add_field(m, false, "code", 1, NULL);
    for (size_t i = 0; i < 7; i++) t[i] = 0.25 * (double)i * (double)i, c[i] = 10.0 * (double)i;
    return m;
}

/* Three triangles on one edge (0 1): a non-manifold edge. */
static meshd_mesh *book(void)
{
    static const double p[] = {0, 0, 0,  0, 0, 1,  1, 0, 0,  -1, 0, 0,  0, 1, 0};
    static const int32_t f[] = {0, 1, 2,  1, 0, 3,  0, 1, 4};
    meshd_mesh *m = meshd_mesh_create(5, 3, NULL);
    memcpy(m->positions, p, sizeof p);
    memcpy(m->faces, f, sizeof f);
    double *t = meshd_mesh_add_field(m, false, "tag", 1, NULL);
    double *c = meshd_mesh_add_field(m, false, "code", 1, NULL);
    for (size_t i = 0; i < 5; i++) t[i] = 0.5 + (double)i / 3.0, c[i] = 3.0 * (double)i;
    return m;
}

static void check_nonmanifold(meshd_mesh *m)
{
    for (int cl = 0; cl <= 10; cl++) {
        size_t size;
        unsigned char *data = encode(m, 16, cl, true, &size);
        meshd_mesh *d = decode_points(data, size);
        const double *vid = meshd_mesh_field(d, false, "vertex_id")->data;
        const double *t0 = meshd_mesh_field(m, false, "tag")->data;
        const double *t1 = meshd_mesh_field(d, false, "tag")->data;
        const double *c0 = meshd_mesh_field(m, false, "code")->data;
        const double *c1 = meshd_mesh_field(d, false, "code")->data;
        assert_true(d->vertex_count >= m->vertex_count);
        bool *seen = calloc(m->vertex_count, 1);
        for (size_t i = 0; i < d->vertex_count; i++) {
            size_t o = (size_t)vid[i];
            assert_true(o < m->vertex_count);
            seen[o] = true;
            for (int k = 0; k < 3; k++) assert_near(d->positions[3 * i + k], m->positions[3 * o + k], 1e-4);
            assert_near(t1[i], t0[o], 1e-4);
            assert_true(c1[i] == c0[o]);
        }
        for (size_t o = 0; o < m->vertex_count; o++) assert_true(seen[o]);
        assert_same_faces(m, d, vid);
        free(seen);
        meshd_mesh_free(d);
        /* meshd's own reading joins the split points again: the input mesh, in order */
        d = decode(data, size);
        assert_int_equal(d->vertex_count, m->vertex_count);
        double *own = iota(d->vertex_count);
        assert_same_faces(m, d, own);
        for (size_t i = 0; i < d->vertex_count; i++) {
            assert_near(d->positions[3 * i], m->positions[3 * i], 1e-4);
            assert_true(meshd_mesh_field(d, false, "code")->data[i] == c0[i]);
        }
        free(own);
        meshd_mesh_free(d);
        meshd_free(data);
    }
}

static void test_nonmanifold_vertex_is_split_and_mapped_back(void **state)
{
    (void)state;
    meshd_mesh *m = two_tetrahedra();
    check_nonmanifold(m);
    /* edgebreaker (level 7) splits the shared vertex in two: 8 decoded vertices */
    size_t size;
    unsigned char *data = encode(m, 16, 7, true, &size);
    meshd_mesh *d = decode_points(data, size);
    assert_int_equal(d->vertex_count, 8);
    meshd_mesh_free(d);
    meshd_free(data);
    meshd_mesh_free(m);
}

static void test_nonmanifold_edge_survives_with_its_fields(void **state)
{
    (void)state;
    meshd_mesh *m = book();
    check_nonmanifold(m);
    meshd_mesh_free(m);
}

/* A unit square of two triangles with a texture seam along its diagonal: the corners of
 * vertices 0 and 2 have different texcoords in the two faces. */
static void test_texcoords_per_corner_with_a_seam(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_mesh_create(4, 2, NULL);
    static const double p[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    static const int32_t f[] = {0, 1, 2, 0, 2, 3};
    static const double tc[] = {0, 0, 0.5, 0, 0.5, 0.5, 0.6, 0.1, 0.9, 0.9, 0.1, 0.9};
    static const int32_t ftc[] = {0, 1, 2, 3, 4, 5};
    memcpy(m->positions, p, sizeof p);
    memcpy(m->faces, f, sizeof f);
    m->texcoord_count = 6;
    m->texcoords = meshd_malloc(sizeof tc);
    m->face_texcoords = meshd_malloc(sizeof ftc);
    memcpy(m->texcoords, tc, sizeof tc);
    memcpy(m->face_texcoords, ftc, sizeof ftc);
    double *w = meshd_mesh_add_field(m, false, "w", 1, NULL);
    for (int i = 0; i < 4; i++) w[i] = i + 0.5;
    meshd_draco_attribute a[4];
    assert_int_equal(meshd_draco_layout(m, a, 4), 4);
    assert_string_equal(a[1].name, "texcoord");
    assert_string_equal(a[1].type, "TEX_COORD");
    for (int cl = 0; cl <= 10; cl += 5) {
        size_t size;
        unsigned char *data = encode(m, 14, cl, true, &size);
        for (int view = 0; view < 2; view++) {
        meshd_mesh *d = view ? decode(data, size) : decode_points(data, size);
        /* meshd's reading keeps the 4 vertices; a client sees each side of the seam */
        if (view) assert_int_equal(d->vertex_count, 4);
        else assert_true(d->vertex_count >= 4 && d->vertex_count <= 6);
        assert_non_null(d->texcoords);
        double *own = view ? iota(d->vertex_count) : NULL;
        const double *vid = view ? own : meshd_mesh_field(d, false, "vertex_id")->data;
        const double *w1 = meshd_mesh_field(d, false, "w")->data;
        assert_same_faces(m, d, vid);
        /* each corner's texcoord: find the original corner with the same vertex and face */
        for (size_t fd = 0; fd < 2; fd++)
            for (int k = 0; k < 3; k++) {
                int32_t vo = (int32_t)vid[d->faces[3 * fd + k]];
                const double *t = d->texcoords + 2 * d->face_texcoords[3 * fd + k];
                bool found = false;
                for (int c = 0; c < 6; c++)
                    if (f[c] == vo && t[0] == (double)(float)tc[2 * ftc[c]] &&
                        t[1] == (double)(float)tc[2 * ftc[c] + 1])
                        found = true;
                assert_true(found);
            }
        for (size_t i = 0; i < d->vertex_count; i++) assert_near(w1[i], w[(size_t)vid[i]], 1e-3);
        free(own);
        meshd_mesh_free(d);
        }
        meshd_free(data);
    }
    meshd_mesh_free(m);
}

/* ------------------------------------------------------------------ files from draco_encoder */

static void test_draco_encoder_files_read_with_the_obj_counts(void **state)
{
    (void)state;
    meshd_mesh *b = read_shared_mesh("stanford-bunny.drc");
    if (!b) skip();
    assert_int_equal(b->vertex_count, 34834);
    assert_int_equal(b->face_count, 69451);
    assert_null(b->texcoords);
    meshd_mesh_free(b);
    meshd_mesh *s = read_shared_mesh("spot.drc");
    assert_non_null(s);
    /* draco_encoder split the points at texture seams; they share one position value */
    assert_int_equal(s->vertex_count, 2930);
    assert_int_equal(s->face_count, 5856);
    assert_non_null(s->texcoords);
    meshd_topology *t = NULL;
    assert_int_equal(meshd_topology_compute(s, &t, NULL), MESHD_OK);
    assert_int_equal(t->boundary_loops, 0);
    assert_int_equal(t->euler_characteristic, 2);
    meshd_topology_free(t);
    meshd_mesh_free(s);
    meshd_mesh *f = read_shared_mesh("face.drc");
    assert_int_equal(f->vertex_count, 25905);
    assert_int_equal(f->face_count, 51712);
    meshd_mesh_free(f);
}

/* ------------------------------------------------------------------ errors */

static void test_header_errors_say_what_and_where(void **state)
{
    (void)state;
    decode_err(NULL, 0, MESHD_E_INPUT, "no DRACO magic at byte 0");
    decode_err("PLY\n", 4, MESHD_E_INPUT, "no DRACO magic");
    decode_err("DRACO\2\2", 7, MESHD_E_INPUT, "truncated header at byte 7");
    decode_err("DRACO\7\0\1\1\0\0", 11, MESHD_E_INPUT, "unsupported bitstream version 7.0 at byte 5");
    decode_err("DRACO\2\2\0\0\0\0", 11, MESHD_E_INPUT, "point cloud, not a mesh");
    decode_err("DRACO\2\2\5\1\0\0", 11, MESHD_E_INPUT, "unknown encoder type 5");
    decode_err("DRACO\2\2\1\1\0\0", 11, MESHD_E_INPUT, "corrupt or truncated data");
}

static void test_every_truncation_is_a_clear_error(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(1);
    for (int cl = 0; cl <= 10; cl += 10) {
        size_t size;
        unsigned char *data = encode(m, 12, cl, true, &size);
        for (size_t n = 0; n < size; n++) {
            unsigned char *copy = malloc(n ? n : 1); /* exact size, so ASan sees any overread */
            memcpy(copy, data, n);
            meshd_mesh *d = NULL;
            meshd_run run;
            meshd_run_init(&run);
            meshd_status st = meshd_draco_read(copy, n, NULL, &d, &run);
            if (st == MESHD_OK) {
                /* a few trailing bytes may be padding the decoder does not need */
                assert_true(n > size - 8);
                meshd_mesh_free(d);
            } else {
                assert_int_equal(st, MESHD_E_INPUT);
                assert_true(strncmp(run.message, "Draco: ", 7) == 0);
            }
            free(copy);
        }
        meshd_free(data);
    }
    meshd_mesh_free(m);
}

static void test_corrupted_bytes_never_crash(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(1);
    size_t size;
    unsigned char *data = encode(m, 12, 7, true, &size);
    unsigned char *copy = malloc(size);
    uint64_t rng = 42;
    for (size_t i = 11; i < size; i++) {
        memcpy(copy, data, size);
        copy[i] ^= (unsigned char)(1 + (int)(meshd_shape_random(&rng) * 255));
        meshd_mesh *d = NULL;
        meshd_run run;
        meshd_run_init(&run);
        meshd_status st = meshd_draco_read(copy, size, NULL, &d, &run);
        if (st == MESHD_OK) {
            assert_int_equal(meshd_mesh_validate(d, &run), MESHD_OK);
            meshd_mesh_free(d);
        } else {
            assert_true(st == MESHD_E_INPUT || st == MESHD_E_LIMIT);
        }
    }
    free(copy);
    meshd_free(data);
    meshd_mesh_free(m);
}

/* The position attribute's descriptor in a sequential file (type 0 POSITION, float32 = 9,
 * 3 components, not normalized, unique id 0), patched to GENERIC (4): a mesh without
 * positions. */
static void test_a_mesh_without_positions_is_refused(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(1);
    size_t size;
    unsigned char *data = encode(m, 12, 0, false, &size);
    static const unsigned char desc[] = {0, 9, 3, 0, 0};
    bool patched = false;
    for (size_t i = 11; i + sizeof desc <= size && !patched; i++)
        if (memcmp(data + i, desc, sizeof desc) == 0) {
            data[i] = 4;
            patched = true;
        }
    assert_true(patched);
    decode_err(data, size, MESHD_E_INPUT, "no position attribute");
    meshd_free(data);
    meshd_mesh_free(m);
}

static void test_limits_are_checked(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(2);
    size_t size;
    unsigned char *data = encode(m, 12, 7, true, &size);
    meshd_read_limits lim = {.max_vertices = 100};
    meshd_mesh *d = NULL;
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_draco_read(data, size, &lim, &d, &run), MESHD_E_LIMIT);
    assert_non_null(strstr(run.message, "over the limit of 100"));
    meshd_free(data);
    meshd_mesh_free(m);
}

static void test_options_are_checked_naming_them(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(0);
    meshd_draco_options o;
    meshd_draco_options_init(&o);
    assert_int_equal(o.quantization_bits, 14);
    assert_int_equal(o.compression_level, 7);
    assert_true(o.vertex_id);
    unsigned char *data = NULL;
    size_t size = 0;
    meshd_run run;
    meshd_run_init(&run);
    o.quantization_bits = 25; /* libdraco's tables of 2^bits: 30 took 4 GB and 2 minutes */
    assert_int_equal(meshd_draco_encode(m, &o, &data, &size, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "draco_qp");
    assert_non_null(strstr(run.message, "0..24"));
    meshd_run_init(&run);
    o.quantization_bits = 14;
    o.compression_level = 11;
    assert_int_equal(meshd_draco_encode(m, &o, &data, &size, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "draco_cl");
    assert_null(data);

    meshd_write_options w;
    meshd_write_options_init(&w);
    meshd_run_init(&run);
    assert_int_equal(meshd_write_options_set_text(&w, "draco_qp", "9", &run), MESHD_OK);
    assert_int_equal(w.draco.quantization_bits, 9);
    assert_int_equal(meshd_write_options_set_text(&w, "draco_vertex_id", "off", &run), MESHD_OK);
    assert_false(w.draco.vertex_id);
    assert_int_equal(meshd_write_options_set_text(&w, "method", "x", &run), -1);
    assert_int_equal(meshd_write_options_set_text(&w, "draco_cl", "x7", &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "draco_cl");
    meshd_mesh_free(m);
}

static void test_io_reads_and_writes_drc_by_name_and_sniffing(void **state)
{
    (void)state;
    assert_true(meshd_format_readable(MESHD_FORMAT_DRC));
    assert_true(meshd_format_writable(MESHD_FORMAT_DRC));
    meshd_mesh *m = sphere_with_fields(1);
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_io_write(f, MESHD_FORMAT_DRC, m, NULL, &run), MESHD_OK);
    fclose(f);
    assert_int_equal(meshd_format_sniff(buf, len), MESHD_FORMAT_DRC);
    meshd_mesh *d = NULL;
    assert_int_equal(meshd_io_read(buf, len, MESHD_FORMAT_UNKNOWN, NULL, &d, &run), MESHD_OK);
    assert_int_equal(d->vertex_count, m->vertex_count);
    meshd_mesh_free(d);
    free(buf);
    meshd_mesh_free(m);
}

static void test_allocation_failures_leave_nothing_behind(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields(1);
    size_t size;
    unsigned char *data = encode(m, 12, 7, true, &size);
    for (long n = 0;; n++) {
        meshd_mesh *d = NULL;
        meshd_run run;
        meshd_run_init(&run);
        meshd_alloc_fail_at(n);
        meshd_status st = meshd_draco_read(data, size, NULL, &d, &run);
        meshd_alloc_fail_at(-1);
        if (st == MESHD_OK) {
            meshd_mesh_free(d);
            break;
        }
        assert_int_equal(st, MESHD_E_NOMEM);
        assert_null(d);
        assert_true(n < 1000);
    }
    for (long n = 0;; n++) {
        unsigned char *out = NULL;
        size_t osize = 0;
        meshd_run run;
        meshd_run_init(&run);
        meshd_alloc_fail_at(n);
        meshd_status st = meshd_draco_encode(m, NULL, &out, &osize, &run);
        meshd_alloc_fail_at(-1);
        if (st == MESHD_OK) {
            meshd_free(out);
            break;
        }
        assert_int_equal(st, MESHD_E_NOMEM);
        assert_null(out);
        assert_true(n < 1000);
    }
    meshd_free(data);
    meshd_mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_layout_gives_position_first_fields_in_order_vertex_id_last),
        cmocka_unit_test(test_round_trip_keeps_every_field_with_its_vertex),
        cmocka_unit_test(test_edgebreaker_reorders_and_vertex_id_maps_back),
        cmocka_unit_test(test_level_0_is_sequential_and_keeps_the_order),
        cmocka_unit_test(test_qp_0_is_exact_to_float32),
        cmocka_unit_test(test_values_near_float_max_are_stored_unquantized),
        cmocka_unit_test(test_wide_integer_fields_are_exact_and_cheap),
        cmocka_unit_test(test_float64_positions_beyond_float32_are_refused),
        cmocka_unit_test(test_bool_attributes_read_as_zero_or_one),
        cmocka_unit_test(test_many_attributes_and_wide_fields),
        cmocka_unit_test(test_vertices_no_face_uses_are_not_written),
        cmocka_unit_test(test_a_vertex_only_dropped_faces_use_is_no_vertex),
        cmocka_unit_test(test_without_vertex_id_there_is_no_such_field),
        cmocka_unit_test(test_nonmanifold_vertex_is_split_and_mapped_back),
        cmocka_unit_test(test_nonmanifold_edge_survives_with_its_fields),
        cmocka_unit_test(test_texcoords_per_corner_with_a_seam),
        cmocka_unit_test(test_draco_encoder_files_read_with_the_obj_counts),
        cmocka_unit_test(test_header_errors_say_what_and_where),
        cmocka_unit_test(test_every_truncation_is_a_clear_error),
        cmocka_unit_test(test_corrupted_bytes_never_crash),
        cmocka_unit_test(test_a_mesh_without_positions_is_refused),
        cmocka_unit_test(test_limits_are_checked),
        cmocka_unit_test(test_options_are_checked_naming_them),
        cmocka_unit_test(test_io_reads_and_writes_drc_by_name_and_sniffing),
        cmocka_unit_test(test_allocation_failures_leave_nothing_behind),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
