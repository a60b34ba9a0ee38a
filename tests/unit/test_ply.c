/* Tests of engine/ply: the writer (the header a MeshLab-style reader expects, and the binary
 * body read back by a small PLY parser written here), and the reader (round trips through
 * the writer, ascii, big-endian and MeshLab-style files written inline, every error with
 * its line or offset, huge declared counts, allocation failures). */
#include <stdint.h>
#include <string.h>

#include "testutil.h"

#include <time.h>

#include "alloc.h"
#include "io/io.h"
#include "mesh.h"
#include "io/obj.h"
#include "io/ply.h"
#include "run.h"

/* ------------------------------------------------------------------ a small PLY reader */

enum { T_UCHAR, T_INT, T_FLOAT, T_DOUBLE };

typedef struct prop {
    char name[64];
    int type;        /* scalar type, or the item type of a list */
    bool list;       /* list uchar <type> */
} prop;

typedef struct element {
    char name[64];
    size_t count;
    prop props[64];
    int nprops;
    double *values;   /* count x (scalar props + for lists: len then items, max 8) */
    int stride;
} element;

typedef struct ply {
    char header[4096];
    element el[4];
    int nel;
} ply;

static int type_of(const char *t)
{
    if (!strcmp(t, "uchar")) return T_UCHAR;
    if (!strcmp(t, "int")) return T_INT;
    if (!strcmp(t, "float")) return T_FLOAT;
    if (!strcmp(t, "double")) return T_DOUBLE;
    fail_msg("unknown PLY type %s", t);
    return -1;
}

static double read_value(const unsigned char **p, const unsigned char *end, int type)
{
    static const size_t size[] = {1, 4, 4, 8};
    assert_true(*p + size[type] <= end);
    uint64_t u = 0;
    for (size_t i = 0; i < size[type]; i++) u |= (uint64_t)(*p)[i] << (8 * i);
    *p += size[type];
    switch (type) {
    case T_UCHAR: return (double)u;
    case T_INT: return (double)(int32_t)(uint32_t)u;
    case T_FLOAT: {
        uint32_t w = (uint32_t)u;
        float f;
        memcpy(&f, &w, 4);
        return f;
    }
    default: {
        double d;
        memcpy(&d, &u, 8);
        return d;
    }
    }
}

/* Parse data (a whole PLY file) into p; every check is an assertion. */
static void ply_parse(ply *p, const char *data, size_t len)
{
    memset(p, 0, sizeof *p);
    const char *end_h = strstr(data, "end_header\n");
    assert_non_null(end_h);
    size_t hlen = (size_t)(end_h - data) + strlen("end_header\n");
    assert_true(hlen < sizeof p->header);
    memcpy(p->header, data, hlen);
    char *save = NULL, *line = strtok_r(p->header, "\n", &save);
    assert_string_equal(line, "ply");
    line = strtok_r(NULL, "\n", &save);
    assert_string_equal(line, "format binary_little_endian 1.0");
    element *cur = NULL;
    while ((line = strtok_r(NULL, "\n", &save)) != NULL) {
        char a[64], b[64], c[64], d[64];
        if (!strncmp(line, "comment ", 8)) continue;
        if (!strcmp(line, "end_header")) break;
        if (sscanf(line, "element %63s %63s", a, b) == 2) {
            assert_true(p->nel < 4);
            cur = &p->el[p->nel++];
            snprintf(cur->name, sizeof cur->name, "%s", a);
            cur->count = strtoul(b, NULL, 10);
        } else if (sscanf(line, "property list %63s %63s %63s", a, b, c) == 3) {
            assert_non_null(cur);
            assert_string_equal(a, "uchar");
            prop *pr = &cur->props[cur->nprops++];
            pr->list = true;
            pr->type = type_of(b);
            snprintf(pr->name, sizeof pr->name, "%s", c);
        } else if (sscanf(line, "property %63s %63s", a, d) == 2) {
            assert_non_null(cur);
            prop *pr = &cur->props[cur->nprops++];
            pr->type = type_of(a);
            snprintf(pr->name, sizeof pr->name, "%s", d);
        } else {
            fail_msg("unexpected header line '%s'", line);
        }
    }
    const unsigned char *q = (const unsigned char *)data + hlen, *end = (const unsigned char *)data + len;
    for (int e = 0; e < p->nel; e++) {
        element *el = &p->el[e];
        el->stride = 0;
        for (int i = 0; i < el->nprops; i++) el->stride += el->props[i].list ? 9 : 1;
        el->values = calloc(el->count ? el->count : 1, (size_t)el->stride * sizeof(double));
        assert_non_null(el->values);
        for (size_t r = 0; r < el->count; r++) {
            double *out = el->values + r * (size_t)el->stride;
            for (int i = 0; i < el->nprops; i++) {
                const prop *pr = &el->props[i];
                if (pr->list) {
                    int n = (int)read_value(&q, end, T_UCHAR);
                    assert_true(n <= 8);
                    *out++ = n;
                    for (int k = 0; k < 8; k++) *out++ = k < n ? read_value(&q, end, pr->type) : 0;
                } else {
                    *out++ = read_value(&q, end, pr->type);
                }
            }
        }
    }
    assert_ptr_equal(q, end);   /* nothing left over */
}

static void ply_free(ply *p)
{
    for (int e = 0; e < p->nel; e++) free(p->el[e].values);
}

/* Column of property name in element e (list: its length column), or -1. */
static int column(const element *el, const char *name)
{
    int col = 0;
    for (int i = 0; i < el->nprops; i++) {
        if (!strcmp(el->props[i].name, name)) return col;
        col += el->props[i].list ? 9 : 1;
    }
    return -1;
}

static char *write_ply(const meshd_mesh *m, size_t *len)
{
    char *buf = NULL;
    FILE *f = open_memstream(&buf, len);
    assert_non_null(f);
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_ply_write(f, m, &run), MESHD_OK);
    fclose(f);
    return buf;
}

/* A tetrahedron with texcoords and fields of each kind. */
static meshd_mesh *tetra(void)
{
    meshd_mesh *m = meshd_mesh_create(4, 4, NULL);
    assert_non_null(m);
    const double pos[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1.0 / 3.0};
    const int32_t faces[12] = {0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2};
    memcpy(m->positions, pos, sizeof pos);
    memcpy(m->faces, faces, sizeof faces);
    return m;
}

/* ------------------------------------------------------------------ tests */

static void test_header_lists_positions_and_faces(void **state)
{
    (void)state;
    meshd_mesh *m = tetra();
    size_t len;
    char *buf = write_ply(m, &len);
    const char *expect = "ply\nformat binary_little_endian 1.0\ncomment meshd\n"
                         "element vertex 4\nproperty double x\nproperty double y\n"
                         "property double z\nelement face 4\n"
                         "property list uchar int vertex_indices\nend_header\n";
    assert_true(len == strlen(expect) + 4 * 24 + 4 * 13);
    assert_memory_equal(buf, expect, strlen(expect));
    ply p;
    ply_parse(&p, buf, len);
    assert_int_equal(p.nel, 2);
    assert_string_equal(p.el[0].name, "vertex");
    assert_string_equal(p.el[1].name, "face");
    for (size_t v = 0; v < 4; v++)
        for (int k = 0; k < 3; k++)
            assert_true(p.el[0].values[v * 3 + (size_t)k] == m->positions[3 * v + (size_t)k]);
    for (size_t f = 0; f < 4; f++) {
        const double *row = p.el[1].values + f * 9;
        assert_true(row[0] == 3);
        for (int k = 0; k < 3; k++) assert_true(row[1 + k] == m->faces[3 * f + (size_t)k]);
    }
    ply_free(&p);
    free(buf);
    meshd_mesh_free(m);
}

static void test_fields_become_float_properties(void **state)
{
    (void)state;
    meshd_mesh *m = tetra();
    double *n = meshd_mesh_add_field(m, false, "normal", 3, NULL);
    double *h = meshd_mesh_add_field(m, false, "mean_curvature", 1, NULL);
    double *dir = meshd_mesh_add_field(m, false, "dir_min", 3, NULL);
    double *odd = meshd_mesh_add_field(m, false, "a b/c", 2, NULL);
    double *fq = meshd_mesh_add_field(m, true, "quality", 1, NULL);
    assert_true(n && h && dir && odd && fq);
    for (int v = 0; v < 4; v++) {
        for (int k = 0; k < 3; k++) {
            n[3 * v + k] = v + 0.25 * k;
            dir[3 * v + k] = -v - 0.5 * k;
        }
        h[v] = v == 2 ? NAN : 1.0 / (v + 1);
        odd[2 * v] = 10 + v;
        odd[2 * v + 1] = 20 + v;
        fq[v] = 100 + v;
    }
    size_t len;
    char *buf = write_ply(m, &len);
    assert_non_null(strstr(buf, "property double z\nproperty float nx\nproperty float ny\n"
                                "property float nz\nproperty float mean_curvature\n"
                                "property float dir_min_0\nproperty float dir_min_1\n"
                                "property float dir_min_2\nproperty float a_b_c_0\n"
                                "property float a_b_c_1\nelement face 4\n"
                                "property list uchar int vertex_indices\n"
                                "property float quality\nend_header\n"));
    ply p;
    ply_parse(&p, buf, len);
    const element *ve = &p.el[0], *fe = &p.el[1];
    int cn = column(ve, "nx"), ch = column(ve, "mean_curvature"), cd = column(ve, "dir_min_1"),
        co = column(ve, "a_b_c_1"), cq = column(fe, "quality");
    assert_true(cn == 3 && ch == 6 && cd == 8 && co == 11 && cq == 9);
    for (int v = 0; v < 4; v++) {
        const double *row = ve->values + v * ve->stride;
        assert_true(row[cn + 2] == (float)n[3 * v + 2]);
        if (v == 2)
            assert_true(isnan(row[ch]));
        else
            assert_true(row[ch] == (float)h[v]);
        assert_true(row[cd] == (float)dir[3 * v + 1]);
        assert_true(row[co] == 20 + v);
        assert_true(fe->values[v * fe->stride + cq] == 100 + v);
    }
    ply_free(&p);
    free(buf);
    meshd_mesh_free(m);
}

static void test_texcoords_are_a_face_list(void **state)
{
    (void)state;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    const char *obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 0.5 0.25\n"
                      "f 1/1 2/2 3/3\nf 2/4 4/2 3/3\n";
    assert_int_equal(meshd_obj_read(obj, strlen(obj), NULL, &m, &run), MESHD_OK);
    size_t len;
    char *buf = write_ply(m, &len);
    assert_non_null(strstr(buf, "property list uchar int vertex_indices\n"
                                "property list uchar float texcoord\nend_header\n"));
    ply p;
    ply_parse(&p, buf, len);
    const element *fe = &p.el[1];
    int ct = column(fe, "texcoord");
    assert_int_equal(ct, 9);
    const double *row = fe->values + 1 * fe->stride + ct;
    assert_true(row[0] == 6);
    assert_true(row[1] == 0.5 && row[2] == 0.25);   /* corner 0 of face 1: vt 4 */
    assert_true(row[3] == 1 && row[4] == 0);
    ply_free(&p);
    free(buf);
    meshd_mesh_free(m);
}

static void test_real_bunny_round_trips_through_ply(void **state)
{
    (void)state;
    meshd_mesh *m = read_shared_mesh("stanford-bunny.obj");
    if (!m) return;
    size_t len;
    char *buf = write_ply(m, &len);
    ply p;
    ply_parse(&p, buf, len);
    assert_int_equal(p.el[0].count, 34834);
    assert_int_equal(p.el[1].count, 69451);
    assert_memory_equal(p.el[0].values, m->positions, 3 * m->vertex_count * sizeof(double));
    for (size_t f = 0; f < m->face_count; f++)
        for (int k = 0; k < 3; k++)
            assert_true(p.el[1].values[9 * f + 1 + (size_t)k] == m->faces[3 * f + (size_t)k]);
    ply_free(&p);
    free(buf);
    meshd_mesh_free(m);
}

static void test_write_error_is_io(void **state)
{
    (void)state;
    FILE *f = fopen("/dev/full", "w");
    if (!f) {
        print_message("skipping: /dev/full not available\n");
        return;
    }
    meshd_mesh *m = tetra();
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_ply_write(f, m, &run), MESHD_E_IO);
    fclose(f);
    meshd_mesh_free(m);
}

static void test_alloc_failure_is_nomem(void **state)
{
    (void)state;
    meshd_mesh *m = tetra();
    FILE *f = fopen("/dev/null", "w");
    assert_non_null(f);
    meshd_run run;
    meshd_run_init(&run);
    meshd_alloc_fail_at(0);
    meshd_status st = meshd_ply_write(f, m, &run);
    meshd_alloc_fail_at(-1);
    assert_int_equal(st, MESHD_E_NOMEM);
    fclose(f);
    meshd_mesh_free(m);
}

/* ------------------------------------------------------------------ reader tests */

/* A growing byte buffer to write binary PLY bodies inline. */
typedef struct bytes {
    unsigned char b[4096];
    size_t n;
} bytes;

static void b_str(bytes *o, const char *s)
{
    size_t k = strlen(s);
    assert_true(o->n + k <= sizeof o->b);
    memcpy(o->b + o->n, s, k);
    o->n += k;
}

/* An n-byte integer (or the bits of a float/double) in little- or big-endian order. */
static void b_int(bytes *o, uint64_t u, int n, bool be)
{
    assert_true(o->n + (size_t)n <= sizeof o->b);
    for (int i = 0; i < n; i++) o->b[o->n + (size_t)(be ? n - 1 - i : i)] = (unsigned char)(u >> (8 * i));
    o->n += (size_t)n;
}

static void b_f32(bytes *o, float f, bool be)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    b_int(o, u, 4, be);
}

static void b_f64(bytes *o, double d, bool be)
{
    uint64_t u;
    memcpy(&u, &d, 8);
    b_int(o, u, 8, be);
}

static meshd_mesh *read_ok(const void *data, size_t len)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    meshd_status st = meshd_ply_read(data, len, NULL, &m, &run);
    if (st != MESHD_OK) fail_msg("read failed (%d): line %ld: %s", st, run.line, run.message);
    assert_non_null(m);
    assert_int_equal(meshd_mesh_validate(m, &run), MESHD_OK);
    return m;
}

/* Reading fails with status st, run.line == line, and a message containing want. */
static void read_err(const void *data, size_t len, const meshd_read_limits *lim, meshd_status st,
                     long line, const char *want)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    meshd_status got = meshd_ply_read(data, len, lim, &m, &run);
    if (got != st || run.line != line || !strstr(run.message, want))
        fail_msg("expected status %d line %ld '%s', got %d line %ld '%s'", st, line, want, got,
                 run.line, run.message);
    assert_null(m);
}

static void read_err_s(const char *text, meshd_status st, long line, const char *want)
{
    read_err(text, strlen(text), NULL, st, line, want);
}

static void test_read_round_trip_keeps_geometry_fields_and_texcoords(void **state)
{
    (void)state;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    const char *obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0.1\nvt 0 0\nvt 1 0\nvt 0 1\nvt 0.5 0.25\n"
                      "f 1/1 2/2 3/3\nf 2/4 4/2 3/3\n";
    assert_int_equal(meshd_obj_read(obj, strlen(obj), NULL, &m, &run), MESHD_OK);
    double *n = meshd_mesh_add_field(m, false, "normal", 3, NULL);
    double *h = meshd_mesh_add_field(m, false, "mean_curvature", 1, NULL);
    double *dir = meshd_mesh_add_field(m, false, "dir_min", 3, NULL);
    double *fq = meshd_mesh_add_field(m, true, "quality", 1, NULL);
    assert_true(n && h && dir && fq);
    for (int v = 0; v < 4; v++) {
        for (int k = 0; k < 3; k++) {
            n[3 * v + k] = v + 0.1 * k;
            dir[3 * v + k] = -v - 1.0 / (k + 3);
        }
        h[v] = 1.0 / (v + 3);
    }
    fq[0] = 0.3;
    fq[1] = -7;
    size_t len;
    char *buf = write_ply(m, &len);
    meshd_mesh *r = read_ok(buf, len);
    assert_int_equal(r->vertex_count, 4);
    assert_int_equal(r->face_count, 2);
    assert_memory_equal(r->positions, m->positions, 12 * sizeof(double));
    assert_memory_equal(r->faces, m->faces, 6 * sizeof(int32_t));
    assert_int_equal(r->vertex_fields.count, 3);
    const char *names[] = {"normal", "mean_curvature", "dir_min"};
    for (int i = 0; i < 3; i++) {
        const meshd_field *a = meshd_mesh_field(m, false, names[i]), *b = meshd_mesh_field(r, false, names[i]);
        assert_non_null(b);
        assert_string_equal(r->vertex_fields.items[i].name, names[i]);   /* order kept */
        assert_int_equal(b->dims, a->dims);
        for (size_t j = 0; j < 4 * a->dims; j++) assert_true(b->data[j] == (double)(float)a->data[j]);
    }
    const meshd_field *q = meshd_mesh_field(r, true, "quality");
    assert_non_null(q);
    assert_true(q->dims == 1 && q->data[0] == (double)0.3f && q->data[1] == -7);
    assert_non_null(r->texcoords);
    assert_non_null(r->face_texcoords);
    for (size_t f = 0; f < 2; f++)
        for (int k = 0; k < 3; k++) {
            const double *a = m->texcoords + 2 * m->face_texcoords[3 * f + (size_t)k];
            const double *b = r->texcoords + 2 * r->face_texcoords[3 * f + (size_t)k];
            assert_true(a[0] == b[0] && a[1] == b[1]);   /* these values are exact floats */
        }
    assert_int_equal(r->unreferenced_vertices + r->dropped_faces + r->polygons_triangulated, 0);
    meshd_mesh_free(r);
    free(buf);
    meshd_mesh_free(m);
}

static const char ascii_ply[] =
    "ply\r\n"
    "format ascii 1.0\n"
    "comment made by hand\n"
    "obj_info nothing\n"
    "element vertex 6\n"
    "property float x\nproperty float y\nproperty float z\n"
    "property double w\n"
    "property list uchar int junk\n"
    "element face 3\n"
    "property uchar flags\n"
    "property list uchar uint vertex_index\n"
    "end_header\n"
    "0 0 0 10 0\n"
    "1 0 0 11 2 5 6\n"
    "9 9 9 12 0\n"     /* unreferenced */
    "1 1 0 13 0\n"
    "0 1 -2.5e-1 14 1 7\n"
    "0.5 0.5 1 15 0\n"
    "1 4 0 1 3 4\n"   /* a quad: two triangles */
    "2 3 0 1 1\n"     /* repeats a vertex: dropped */
    "3\n3 0 1 5\n";   /* values may span lines */

static void test_uv_is_written_as_s_t_and_read_back_from_every_spelling(void **state)
{
    /* Blender, assimp and three.js's PLYLoader take s t (or u v) as texture coordinates;
     * uv_0 uv_1 they dropped (a parameterize result came without its uv) */
    (void)state;
    meshd_mesh *m = tetra();
    double *uv = meshd_mesh_add_field(m, false, "uv", 2, NULL);
    for (int i = 0; i < 8; i++) uv[i] = 0.125 * i;
    size_t len;
    char *buf = write_ply(m, &len);
    assert_non_null(strstr(buf, "property double z\nproperty float s\nproperty float t\nelement face"));
    meshd_mesh *r = read_ok(buf, len);
    const meshd_field *f = meshd_mesh_field(r, false, "uv");
    assert_true(f && f->dims == 2 && f->data[7] == 0.875);
    meshd_mesh_free(r);
    free(buf);
    meshd_mesh_free(m);
    const char *spellings[][2] = {{"u", "v"}, {"texture_u", "texture_v"}, {"uv_0", "uv_1"}};
    for (int k = 0; k < 3; k++) {
        char text[600];
        snprintf(text, sizeof text,
                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 "property float z\nproperty float %s\nproperty float %s\nelement face 1\n"
                 "property list uchar int vertex_indices\nend_header\n"
                 "0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 0.5\n3 0 1 2\n",
                 spellings[k][0], spellings[k][1]);
        r = read_ok(text, strlen(text));
        f = meshd_mesh_field(r, false, "uv");
        assert_true(f && f->dims == 2 && f->data[2] == 1 && f->data[5] == 0.5);
        assert_int_equal(r->vertex_fields.count, 1);
        meshd_mesh_free(r);
    }
}

static void test_read_ascii_polygons_dropped_and_unreferenced(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok(ascii_ply, strlen(ascii_ply));
    assert_int_equal(m->vertex_count, 5);
    assert_int_equal(m->face_count, 3);
    assert_int_equal(m->unreferenced_vertices, 1);
    assert_int_equal(m->polygons_triangulated, 1);
    assert_int_equal(m->dropped_faces, 1);
    const int32_t faces[9] = {0, 1, 2, 0, 2, 3, 0, 1, 4};   /* renumbered without vertex 2 */
    assert_memory_equal(m->faces, faces, sizeof faces);
    assert_true(m->positions[3 * 3 + 2] == -0.25);
    const meshd_field *w = meshd_mesh_field(m, false, "w");
    assert_true(w && w->dims == 1);
    const double want_w[5] = {10, 11, 13, 14, 15};
    assert_memory_equal(w->data, want_w, sizeof want_w);
    const meshd_field *fl = meshd_mesh_field(m, true, "flags");
    assert_true(fl && fl->data[0] == 1 && fl->data[1] == 1 && fl->data[2] == 3);
    assert_null(m->texcoords);
    meshd_mesh_free(m);
}

/* Ascii values are read by the shared number parser (number.h) and, for what it does not
 * take, by strtod in the "C" locale: hexadecimal floats, nan and inf (fine in fields, not
 * in coordinates) and integer-valued counts like 3.0 and 3e0 are accepted as ever; a token
 * with bytes after the number is still a bad value. */
static void test_read_ascii_values_beyond_plain_decimals(void **state)
{
    (void)state;
    const char *h = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nproperty double q\nelement face 1\n"
                    "property list uchar int vertex_indices\nend_header\n";
    char buf[512];
    snprintf(buf, sizeof buf, "%s0 0 0 nan\n0x1p0 0 0 -Infinity\n0 1 0 0x1.8p1\n3.0 0 1 2\n", h);
    meshd_mesh *m = read_ok(buf, strlen(buf));
    assert_true(m->positions[3] == 1.0);
    const meshd_field *q = meshd_mesh_field(m, false, "q");
    assert_true(q && isnan(q->data[0]) && q->data[1] == -INFINITY && q->data[2] == 3.0);
    meshd_mesh_free(m);
    snprintf(buf, sizeof buf, "%s0 0 0 1e400\n1 0 0 .5\n0 1 0 5.\n3e0 0 1 2\n", h);
    m = read_ok(buf, strlen(buf));
    q = meshd_mesh_field(m, false, "q");
    assert_true(q && q->data[0] == INFINITY && q->data[1] == 0.5 && q->data[2] == 5.0);
    meshd_mesh_free(m);
    static const char *bad[] = {"1#", "1\\\\", "1.5e", "1,5", "--1"};
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        char want[64];
        snprintf(buf, sizeof buf, "%s0 0 0 0\n1 0 0 %s\n0 1 0 0\n3 0 1 2\n", h, bad[i]);
        snprintf(want, sizeof want, "vertex 1: bad value '%s'", bad[i]);
        read_err_s(buf, MESHD_E_INPUT, 0, want);
    }
}

static void test_read_big_endian_mixed_types(void **state)
{
    (void)state;
    bytes o = {.n = 0};
    b_str(&o, "ply\nformat binary_big_endian 1.0\nelement vertex 4\n"
              "property float64 x\nproperty int16 y\nproperty int8 z\n"
              "property ushort t_0\nproperty ushort t_1\nproperty uint32 t_3\n"
              "element face 2\nproperty list ushort uint vertex_indices\n"
              "property list int float texcoord\nend_header\n");
    const double x[4] = {0.125, 1, -3, 1e300};
    for (int v = 0; v < 4; v++) {
        b_f64(&o, x[v], true);
        b_int(&o, (uint16_t)(int16_t)(-v * 1000), 2, true);
        b_int(&o, (uint8_t)(int8_t)(v - 2), 1, true);
        b_int(&o, 60000u + (unsigned)v, 2, true);
        b_int(&o, (unsigned)v, 2, true);
        b_int(&o, 4000000000u, 4, true);
    }
    b_int(&o, 3, 2, true);
    for (int k = 0; k < 3; k++) b_int(&o, (uint64_t)k, 4, true);
    b_int(&o, 6, 4, true);
    for (int k = 0; k < 6; k++) b_f32(&o, 0.25f * (float)k, true);
    b_int(&o, 3, 2, true);
    for (int k = 1; k < 4; k++) b_int(&o, (uint64_t)k, 4, true);
    b_int(&o, 6, 4, true);
    for (int k = 0; k < 6; k++) b_f32(&o, -0.5f * (float)k, true);
    meshd_mesh *m = read_ok(o.b, o.n);
    assert_int_equal(m->vertex_count, 4);
    assert_int_equal(m->face_count, 2);
    for (int v = 0; v < 4; v++) {
        assert_true(m->positions[3 * v] == x[v]);
        assert_true(m->positions[3 * v + 1] == -v * 1000);
        assert_true(m->positions[3 * v + 2] == v - 2);
    }
    /* t_0 t_1 -> t (2 dims); t_3 does not continue the run: its own field */
    const meshd_field *t = meshd_mesh_field(m, false, "t"), *t3 = meshd_mesh_field(m, false, "t_3");
    assert_true(t && t->dims == 2 && t->data[2] == 60001 && t->data[3] == 1);
    assert_true(t3 && t3->dims == 1 && t3->data[3] == 4000000000.0);
    assert_int_equal(m->texcoord_count, 6);
    assert_true(m->texcoords[2 * m->face_texcoords[5]] == -2);   /* face 1, corner 2: u = -0.5 * 4 */
    assert_true(m->texcoords[2 * m->face_texcoords[5] + 1] == -2.5);
    meshd_mesh_free(m);
}

static void test_read_meshlab_colors_and_extra_elements(void **state)
{
    (void)state;
    bytes o = {.n = 0};
    b_str(&o, "ply\nformat binary_little_endian 1.0\ncomment VCGLIB generated\n"
              "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
              "property float nx\nproperty float ny\nproperty float nz\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\n"
              "property uchar alpha\n"
              "element face 2\nproperty list uchar int vertex_indices\n"
              "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
              "element material 2\nproperty list uint double values\nproperty uchar id\n"
              "end_header\n");
    for (int v = 0; v < 4; v++) {
        b_f32(&o, (float)(v & 1), false);
        b_f32(&o, (float)(v >> 1), false);
        b_f32(&o, 0, false);
        for (int k = 0; k < 3; k++) b_f32(&o, k == 2 ? 1.0f : 0.0f, false);
        for (int k = 0; k < 4; k++) b_int(&o, (uint64_t)(50 * v + k), 1, false);
    }
    const int f[6] = {0, 1, 2, 1, 3, 2};
    for (int i = 0; i < 2; i++) {
        b_int(&o, 3, 1, false);
        for (int k = 0; k < 3; k++) b_int(&o, (uint32_t)f[3 * i + k], 4, false);
    }
    b_int(&o, 0, 4, false);
    b_int(&o, 1, 4, false);
    b_int(&o, 2, 4, false);
    b_f64(&o, 1.5, false);
    b_f64(&o, 2.5, false);
    b_int(&o, 7, 1, false);
    b_int(&o, 0, 4, false);
    b_int(&o, 8, 1, false);
    meshd_mesh *m = read_ok(o.b, o.n);
    assert_int_equal(m->vertex_count, 4);
    assert_int_equal(m->face_count, 2);
    assert_memory_equal(m->faces, f, sizeof f);
    const char *names[] = {"normal", "red", "green", "blue", "alpha"};
    assert_int_equal(m->vertex_fields.count, 5);
    for (int i = 0; i < 5; i++) assert_string_equal(m->vertex_fields.items[i].name, names[i]);
    assert_int_equal(meshd_mesh_field(m, false, "normal")->dims, 3);
    assert_true(meshd_mesh_field(m, false, "blue")->data[3] == 152);
    meshd_mesh_free(m);

    /* a truncated skipped element is still an error */
    read_err(o.b, o.n - 1, NULL, MESHD_E_INPUT, 0, "truncated: material 1 of 2");
}

#define HDR "ply\nformat ascii 1.0\n"
#define XYZ "property float x\nproperty float y\nproperty float z\n"
#define FACE "element face 1\nproperty list uchar int vertex_indices\n"
#define TRI "0 0 0\n1 0 0\n0 1 0\n"

static void test_read_errors_name_line_or_offset(void **state)
{
    (void)state;
    /* header errors: run->line is the header line */
    read_err_s("plx\nformat ascii 1.0\n", MESHD_E_INPUT, 1, "not a PLY file");
    read_err_s("", MESHD_E_INPUT, 1, "not a PLY file");
    read_err_s("ply\nformat ascii 2.0\nend_header\n", MESHD_E_INPUT, 2, "unknown format");
    read_err_s("ply\nformat binary_middle_endian 1.0\nend_header\n", MESHD_E_INPUT, 2, "unknown format");
    read_err_s(HDR "element vertex 3\nproperty float x\nproperty quad y\n", MESHD_E_INPUT, 5,
               "unknown type 'quad'");
    read_err_s(HDR "element vertex 3\nproperty list float int x\n", MESHD_E_INPUT, 4,
               "not an integer type");
    read_err_s(HDR "property float x\n", MESHD_E_INPUT, 3, "property before any element");
    read_err_s(HDR "element vertex 3\nproperty float x\nproperty float y\n" FACE "end_header\n" TRI
               "3 0 1 2\n", MESHD_E_INPUT, 3, "no z property");
    read_err_s(HDR "element vertex 3\n" XYZ "element face 1\nproperty int vertex_indices\n"
               "end_header\n" TRI "3 0 1 2\n", MESHD_E_INPUT, 7, "no vertex_indices list");
    read_err_s(HDR "element vertex 3\n" XYZ "end_header\n" TRI, MESHD_E_INPUT, 3, "no faces");
    read_err_s(HDR FACE "end_header\n3 0 1 2\n", MESHD_E_INPUT, 5, "no vertex element");
    read_err_s(HDR "element vertex 3\n" XYZ FACE, MESHD_E_INPUT, 8, "no end_header");
    read_err_s(HDR "element vertex 3x\n", MESHD_E_INPUT, 3, "bad element count");
    read_err_s(HDR "bogus line\n", MESHD_E_INPUT, 3, "unknown header line");
    /* declared counts that cannot fit the body: the element's line */
    read_err_s(HDR "element vertex 30\n" XYZ FACE "end_header\n" TRI "3 0 1 2\n", MESHD_E_INPUT,
               3, "declares 30 elements");
    read_err_s(HDR "element vertex 3\n" XYZ "element face 3\nproperty list uchar int vertex_indices\n"
               "end_header\n" TRI "3 0 1 2\n", MESHD_E_INPUT, 7, "declares 3 elements");

    /* body errors: the offset in the message */
    const char *h = HDR "element vertex 3\n" XYZ FACE "end_header\n";
    size_t hl = strlen(h);
    char buf[512], want[128];
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", h);
    snprintf(want, sizeof want, "vertex index 3 out of range (3 vertices) (offset %zu)", hl + 24);
    read_err_s(buf, MESHD_E_INPUT, 0, want);
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", h);
    read_err_s(buf, MESHD_E_INPUT, 0, "vertex index -1 out of range");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", h);
    snprintf(want, sizeof want, "vertex 1 has a non-finite coordinate (offset %zu)", hl + 6);
    read_err_s(buf, MESHD_E_INPUT, 0, want);
    snprintf(buf, sizeof buf, "%s0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n", h);
    read_err_s(buf, MESHD_E_INPUT, 0, "non-finite");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n2 0 1 2 2\n", h);
    snprintf(want, sizeof want, "face 0 has 2 corners (at least 3 needed) (offset %zu)", hl + 18);
    read_err_s(buf, MESHD_E_INPUT, 0, want);
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1 2.5\n", h);
    read_err_s(buf, MESHD_E_INPUT, 0, "face 0: bad value '2.5'");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0x 0\n0 1 0\n3 0 1 2\n", h);
    read_err_s(buf, MESHD_E_INPUT, 0, "vertex 1: bad value '0x'");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1 1\n", h);
    read_err_s(buf, MESHD_E_INPUT, 0, "no faces: all 1 triangles repeat a vertex");

    /* binary truncation: the element that runs past the end, and where it starts */
    bytes o = {.n = 0};
    b_str(&o, "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\n"
              "property double y\nproperty double z\nelement face 1\n"
              "property list uchar int vertex_indices\nend_header\n");
    size_t body = o.n;
    for (int i = 0; i < 9; i++) b_f64(&o, i, false);
    b_int(&o, 3, 1, false);
    for (int k = 0; k < 3; k++) b_int(&o, (uint64_t)k, 4, false);
    meshd_mesh_free(read_ok(o.b, o.n));
    snprintf(want, sizeof want, "PLY: truncated: face 0 of 1 ends past the end of the file (offset %zu)",
             body + 72);
    /* one byte short: the fit check passes only when the list count says more */
    o.b[body + 72] = 4;
    read_err(o.b, o.n, NULL, MESHD_E_INPUT, 0, want);
    o.b[body + 72] = 3;
    read_err(o.b, body + 80, NULL, MESHD_E_INPUT, 7, "element face declares 1 elements");
    read_err(o.b, body + 50, NULL, MESHD_E_INPUT, 3, "element vertex declares 3 elements");
    /* a NaN double coordinate */
    double nan = NAN;
    memcpy(o.b + body + 8, &nan, 8);
    read_err(o.b, o.n, NULL, MESHD_E_INPUT, 0, "vertex 0 has a non-finite coordinate");
    /* a huge list count in a binary face */
    memcpy(o.b + body + 8, &(double){1}, 8);
    o.b[body + 72] = 200;
    read_err(o.b, o.n, NULL, MESHD_E_INPUT, 0, "truncated: face 0 of 1");
}

static void test_read_limits(void **state)
{
    (void)state;
    meshd_read_limits lim = {.max_vertices = 5};
    read_err(ascii_ply, strlen(ascii_ply), &lim, MESHD_E_LIMIT, 5, "max_vertices");
    lim = (meshd_read_limits){.max_faces = 2};
    read_err(ascii_ply, strlen(ascii_ply), &lim, MESHD_E_LIMIT, 0, "more than 2 triangles");
    lim = (meshd_read_limits){.max_vertices = 6, .max_faces = 3};
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    assert_int_equal(meshd_ply_read(ascii_ply, strlen(ascii_ply), &lim, &m, &run), MESHD_OK);
    meshd_mesh_free(m);
}

static void test_read_huge_declared_count_fails_fast(void **state)
{
    (void)state;
    const char *t[] = {
        "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n" XYZ FACE "end_header\n"
        "\1\2\3\4\5\6\7\10\11\12\13\14",
        HDR "element vertex 4000000000\n" XYZ FACE "end_header\n" TRI "3 0 1 2\n",
        HDR "element vertex 3\n" XYZ FACE "element junk 18446744073709551615\nproperty char a\n"
        "end_header\n" TRI "3 0 1 2\n",
        HDR "element vertex 3\n" XYZ FACE "element junk 99999999999999999999\n",
    };
    const long lines[] = {3, 3, 9, 9};
    for (int i = 0; i < 4; i++) {
        double t0 = meshd_now();
        meshd_alloc_fail_at(-1);
        read_err(t[i], strlen(t[i]), NULL, MESHD_E_INPUT, lines[i], i < 3 ? "declares" : "bad element count");
        assert_true(meshd_alloc_count() <= 10);   /* the reader state and header arrays only */
        assert_true(meshd_now() - t0 < 0.1);
    }
}

static void alloc_loop(const void *data, size_t len)
{
    meshd_mesh *m = NULL;
    for (long n = 0;; n++) {
        meshd_run run;
        meshd_run_init(&run);
        meshd_alloc_fail_at(n);
        meshd_status st = meshd_ply_read(data, len, NULL, &m, &run);
        meshd_alloc_fail_at(-1);
        if (st == MESHD_OK) break;
        if (st != MESHD_E_NOMEM) fail_msg("allocation %ld failing gave %d: %s", n, st, run.message);
        assert_null(m);
        assert_true(n < 10000);
    }
    assert_non_null(m);
    meshd_mesh_free(m);
}

static void test_read_alloc_failures_are_nomem(void **state)
{
    (void)state;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    const char *obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                      "f 1/1 2/2 3/3\nf 2/2 4/1 3/3\n";
    assert_int_equal(meshd_obj_read(obj, strlen(obj), NULL, &m, &run), MESHD_OK);
    assert_non_null(meshd_mesh_add_field(m, false, "normal", 3, NULL));
    assert_non_null(meshd_mesh_add_field(m, false, "k", 1, NULL));
    assert_non_null(meshd_mesh_add_field(m, true, "q", 2, NULL));
    size_t len;
    char *buf = write_ply(m, &len);
    alloc_loop(buf, len);
    alloc_loop(ascii_ply, strlen(ascii_ply));
    free(buf);
    meshd_mesh_free(m);
}

static void test_read_io_dispatch_and_file(void **state)
{
    (void)state;
    assert_true(meshd_format_readable(MESHD_FORMAT_PLY));
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    assert_int_equal(meshd_io_read(ascii_ply, strlen(ascii_ply), MESHD_FORMAT_UNKNOWN, NULL, &m, &run),
                     MESHD_OK);
    assert_int_equal(m->face_count, 3);
    meshd_mesh_free(m);
    m = NULL;
    char path[] = "/tmp/test_ply_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "wb");
    assert_non_null(f);
    fwrite(ascii_ply, 1, strlen(ascii_ply), f);
    fclose(f);
    /* no .ply extension: sniffed by content */
    assert_int_equal(meshd_io_read_file(path, MESHD_FORMAT_UNKNOWN, NULL, &m, &run), MESHD_OK);
    assert_int_equal(m->vertex_count, 5);
    meshd_mesh_free(m);
    m = NULL;
    assert_int_equal(meshd_ply_read_file(path, NULL, &m, &run), MESHD_OK);
    meshd_mesh_free(m);
    m = NULL;
    remove(path);
    assert_int_equal(meshd_ply_read_file(path, NULL, &m, &run), MESHD_E_IO);
    assert_null(m);
}

static void test_read_real_bunny_back_from_ply(void **state)
{
    (void)state;
    meshd_mesh *m = read_shared_mesh("stanford-bunny.obj");
    if (!m) return;
    size_t len;
    char *buf = write_ply(m, &len);
    meshd_mesh *r = read_ok(buf, len);
    assert_int_equal(r->vertex_count, m->vertex_count);
    assert_int_equal(r->face_count, m->face_count);
    assert_memory_equal(r->positions, m->positions, 3 * m->vertex_count * sizeof(double));
    assert_memory_equal(r->faces, m->faces, 3 * m->face_count * sizeof(int32_t));
    meshd_mesh_free(r);
    free(buf);
    meshd_mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_header_lists_positions_and_faces),
        cmocka_unit_test(test_fields_become_float_properties),
        cmocka_unit_test(test_uv_is_written_as_s_t_and_read_back_from_every_spelling),
        cmocka_unit_test(test_texcoords_are_a_face_list),
        cmocka_unit_test(test_real_bunny_round_trips_through_ply),
        cmocka_unit_test(test_write_error_is_io),
        cmocka_unit_test(test_alloc_failure_is_nomem),
        cmocka_unit_test(test_read_round_trip_keeps_geometry_fields_and_texcoords),
        cmocka_unit_test(test_read_ascii_polygons_dropped_and_unreferenced),
        cmocka_unit_test(test_read_ascii_values_beyond_plain_decimals),
        cmocka_unit_test(test_read_big_endian_mixed_types),
        cmocka_unit_test(test_read_meshlab_colors_and_extra_elements),
        cmocka_unit_test(test_read_errors_name_line_or_offset),
        cmocka_unit_test(test_read_limits),
        cmocka_unit_test(test_read_huge_declared_count_fails_fast),
        cmocka_unit_test(test_read_alloc_failures_are_nomem),
        cmocka_unit_test(test_read_io_dispatch_and_file),
        cmocka_unit_test(test_read_real_bunny_back_from_ply),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
