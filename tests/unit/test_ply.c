/* Tests of engine/ply: the header a MeshLab-style reader expects, and the binary body read
 * back by a small PLY parser written here. */
#include <stdint.h>
#include <string.h>

#include "testutil.h"

#include "alloc.h"
#include "mesh.h"
#include "obj.h"
#include "ply.h"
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
    const char *path = shared_mesh("stanford-bunny.obj");
    if (!path) return;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    assert_int_equal(meshd_obj_read_file(path, NULL, &m, &run), MESHD_OK);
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_header_lists_positions_and_faces),
        cmocka_unit_test(test_fields_become_float_properties),
        cmocka_unit_test(test_texcoords_are_a_face_list),
        cmocka_unit_test(test_real_bunny_round_trips_through_ply),
        cmocka_unit_test(test_write_error_is_io),
        cmocka_unit_test(test_alloc_failure_is_nomem),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
