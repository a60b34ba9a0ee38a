/* Tests of engine/io/obj: OBJ syntax, errors with their lines, the block reader, the
 * writer, allocation failures, and the real meshes (the number parser and formatter it
 * uses are tested in test_number.c). */
#include <errno.h>
#include <stdatomic.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "testutil.h"

#include "alloc.h"
#include "mesh.h"
#include "io/obj.h"
#include "run.h"

/* ------------------------------------------------------------------ helpers */

static meshd_mesh *read_ok_limits(const char *text, const meshd_read_limits *lim)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    meshd_status st = meshd_obj_read(text, strlen(text), lim, &m, &run);
    if (st != MESHD_OK) fail_msg("read failed (%s): %s", meshd_status_name(st), run.message);
    assert_non_null(m);
    return m;
}

static meshd_mesh *read_ok(const char *text)
{
    return read_ok_limits(text, NULL);
}

/* Read text expecting failure st at line (0: no line), with needle in the message. */
static void read_fails_limits(const char *text, size_t len, const meshd_read_limits *lim,
                              meshd_status st, long line, const char *needle)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = (meshd_mesh *)&run;   /* must stay untouched */
    meshd_status got = meshd_obj_read(text, len, lim, &m, &run);
    if (got != st)
        fail_msg("expected %s, got %s: %s", meshd_status_name(st), meshd_status_name(got),
                 run.message);
    assert_ptr_equal(m, (meshd_mesh *)&run);
    assert_int_equal(run.status, st);
    if (run.line != line) fail_msg("expected line %ld, got %ld: %s", line, run.line, run.message);
    if (!strstr(run.message, needle))
        fail_msg("message '%s' does not contain '%s'", run.message, needle);
    if (line > 0) {
        char prefix[32];
        snprintf(prefix, sizeof prefix, "line %ld: ", line);
        if (strncmp(run.message, prefix, strlen(prefix)) != 0)
            fail_msg("message '%s' does not start with '%s'", run.message, prefix);
    }
}

static void read_fails(const char *text, meshd_status st, long line, const char *needle)
{
    read_fails_limits(text, strlen(text), NULL, st, line, needle);
}

static void assert_face(const meshd_mesh *m, size_t f, int a, int b, int c)
{
    assert_true(f < m->face_count);
    const int32_t *t = m->faces + 3 * f;
    if (t[0] != a || t[1] != b || t[2] != c)
        fail_msg("face %zu is (%d %d %d), expected (%d %d %d)", f, t[0], t[1], t[2], a, b, c);
}


/* A growable text buffer for generated OBJ files. */
typedef struct text {
    char *s;
    size_t n, cap;
} text;

static void text_add(text *t, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void text_add(text *t, const char *fmt, ...)
{
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int k = vsnprintf(t->s ? t->s + t->n : NULL, t->s ? t->cap - t->n : 0, fmt, ap);
        va_end(ap);
        if (t->s && (size_t)k < t->cap - t->n) {
            t->n += (size_t)k;
            return;
        }
        t->cap = 2 * (t->cap + (size_t)k + 64);
        t->s = realloc(t->s, t->cap);
        assert_non_null(t->s);
    }
}

static char *write_temp(const char *data, size_t len)
{
    static char path[64];
    snprintf(path, sizeof path, "/tmp/meshd-test-obj-XXXXXX");
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    assert_true(write(fd, data, len) == (ssize_t)len);
    close(fd);
    return path;
}

static meshd_mesh *read_file_ok(const char *path)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    meshd_status st = meshd_obj_read_file(path, NULL, &m, &run);
    if (st != MESHD_OK) fail_msg("read %s failed: %s", path, run.message);
    return m;
}

/* Two meshes are the same: counts, bits of every position, faces, texcoords, facts. */
static void assert_same_mesh(const meshd_mesh *a, const meshd_mesh *b)
{
    assert_int_equal(a->vertex_count, b->vertex_count);
    assert_int_equal(a->face_count, b->face_count);
    assert_memory_equal(a->positions, b->positions, a->vertex_count * 3 * sizeof(double));
    assert_memory_equal(a->faces, b->faces, a->face_count * 3 * sizeof(int32_t));
    assert_int_equal(a->texcoord_count, b->texcoord_count);
    assert_int_equal(a->texcoords == NULL, b->texcoords == NULL);
    if (a->texcoords) {
        assert_memory_equal(a->texcoords, b->texcoords, a->texcoord_count * 2 * sizeof(double));
        assert_memory_equal(a->face_texcoords, b->face_texcoords,
                            a->face_count * 3 * sizeof(int32_t));
    }
    assert_int_equal(a->unreferenced_vertices, b->unreferenced_vertices);
    assert_int_equal(a->polygons_triangulated, b->polygons_triangulated);
    assert_int_equal(a->dropped_faces, b->dropped_faces);
}

/* ------------------------------------------------------------------ syntax */

static void test_reads_one_triangle(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_int_equal(m->vertex_count, 3);
    assert_int_equal(m->face_count, 1);
    assert_face(m, 0, 0, 1, 2);
    assert_near(m->positions[3], 1.0, 0);
    assert_near(m->positions[7], 1.0, 0);
    assert_null(m->texcoords);
    assert_int_equal(m->unreferenced_vertices, 0);
    assert_int_equal(m->polygons_triangulated, 0);
    assert_int_equal(m->dropped_faces, 0);
    meshd_mesh_free(m);
}

static void test_vertex_w_and_colours_are_ignored(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 1 2 3 1.0\nv 4 5 6 0.5 0.25 1\nv 7 8 9 # comment\nf 1 2 3\n");
    assert_int_equal(m->vertex_count, 3);
    assert_near(m->positions[3 * 1 + 2], 6.0, 0);
    assert_near(m->positions[3 * 2 + 0], 7.0, 0);
    meshd_mesh_free(m);
}

static void test_face_syntaxes_v_vt_vn_all_read(void **state)
{
    (void)state;
    const char *head = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
                       "vn 0 0 1\n";
    static const char *faces[] = {"f 1 2 3\nf 2 4 3\n", "f 1/1 2/2 3/3\nf 2/2 4/4 3/3\n",
                                  "f 1//1 2//1 3//1\nf 2//1 4//1 3//1\n",
                                  "f 1/1/1 2/2/1 3/3/1\nf 2/2/1 4/4/1 3/3/1\n"};
    for (int i = 0; i < 4; i++) {
        char buf[512];
        snprintf(buf, sizeof buf, "%s%s", head, faces[i]);
        meshd_mesh *m = read_ok(buf);
        assert_int_equal(m->vertex_count, 4);
        assert_int_equal(m->face_count, 2);
        assert_face(m, 0, 0, 1, 2);
        assert_face(m, 1, 1, 3, 2);
        bool has_vt = i == 1 || i == 3;
        assert_int_equal(m->texcoords != NULL, has_vt);
        if (has_vt) {
            assert_int_equal(m->texcoord_count, 4);
            assert_int_equal(m->face_texcoords[3], 1);
            assert_int_equal(m->face_texcoords[4], 3);
            assert_near(m->texcoords[2 * 3 + 0], 1.0, 0);
        }
        meshd_mesh_free(m);
    }
}

static void test_negative_indices_are_relative(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf -3 -1 -2\n"
                            "vt 0 0\nvt 1 1\nvt 1 0\nf 1/-3 2/-1 3/-2\n");
    assert_int_equal(m->face_count, 3);
    assert_face(m, 0, 0, 1, 2);
    assert_face(m, 1, 1, 3, 2);
    assert_face(m, 2, 0, 1, 2);
    assert_null(m->texcoords);   /* the first faces had no vt */
    meshd_mesh_free(m);
}

static void test_polygons_are_fanned_and_counted(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\n"
                            "f 1 2 3 4\nf 1 2 3 4 5\nf 1 2 3\n");
    assert_int_equal(m->face_count, 2 + 3 + 1);
    assert_int_equal(m->polygons_triangulated, 2);
    assert_face(m, 0, 0, 1, 2);
    assert_face(m, 1, 0, 2, 3);
    assert_face(m, 2, 0, 1, 2);
    assert_face(m, 3, 0, 2, 3);
    assert_face(m, 4, 0, 3, 4);
    meshd_mesh_free(m);
}

static void test_comments_blank_lines_and_tabs(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("# header\n\n   \n\tv\t0 0 0\nv  1\t0   0   \n# mid\nv 0 1 0#x\n"
                            "\n\t f\t1  2\t3 # trailing\n#end");
    assert_int_equal(m->vertex_count, 3);
    assert_int_equal(m->face_count, 1);
    meshd_mesh_free(m);
}

static void test_crlf_line_endings(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nvt 0.5 0.5\r\n\r\n"
                            "f 1/1 2/1 3/1\r\n");
    assert_int_equal(m->face_count, 1);
    assert_int_equal(m->texcoord_count, 1);
    assert_near(m->positions[3], 1.0, 0);
    meshd_mesh_free(m);
    /* and the line of an error counts CRLF lines */
    read_fails("v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 0\r\n", MESHD_E_INPUT, 4, "index 0");
}

static void test_backslash_continues_a_line(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 \\\n 0 0\nv 0 1 0\nf 1 \\\r\n 2 \\\n 3\n");
    assert_int_equal(m->vertex_count, 3);
    assert_int_equal(m->face_count, 1);
    assert_near(m->positions[3], 1.0, 0);
    meshd_mesh_free(m);
    /* the next statement's line counts the continued lines; an error in a continued
     * statement names the line where the statement starts */
    read_fails("v 0 0 0\nv 1 \\\n 0 0\nv 0 1 0\nf 1 2 \\\n x\n", MESHD_E_INPUT, 5, "'x'");
    read_fails("v 0 0 \\\n 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", MESHD_E_INPUT, 5, "index 9");
}

static void test_unknown_statements_are_skipped(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("mtllib a.mtl\no thing\ng group\ns 1\nusemtl red\nv 0 0 0\n"
                            "vn 0 0 1\nvp 0.5\nv 1 0 0\nv 0 1 0\nl 1 2\np 1\ncstype bspline\n"
                            "f 1 2 3\nfo 1 2 3\nvx 1 2 3\n");
    assert_int_equal(m->vertex_count, 3);
    assert_int_equal(m->face_count, 1);
    meshd_mesh_free(m);
}

static void test_face_repeating_a_vertex_is_dropped(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 2 3\nf 2 4 -2\n");
    assert_int_equal(m->face_count, 2);
    assert_int_equal(m->dropped_faces, 1);
    assert_face(m, 1, 1, 3, 2);
    meshd_mesh_free(m);
}

static void test_polygon_drops_only_degenerate_fan_triangles(void **state)
{
    (void)state;
    /* fan of 1 2 3 1 4: (1 2 3) (1 3 1) (1 1 4) -> the last two repeat vertex 1 */
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 1 4\nf 1 3 3 4\n");
    assert_int_equal(m->face_count, 2);
    assert_int_equal(m->dropped_faces, 3);
    assert_int_equal(m->polygons_triangulated, 2);
    assert_face(m, 0, 0, 1, 2);
    assert_face(m, 1, 0, 2, 3);
    meshd_mesh_free(m);
}

static void test_unreferenced_vertices_are_dropped_in_order(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 9 9 9\nv 0 0 0\nv 8 8 8\nv 1 0 0\nv 0 1 0\nv 7 7 7\n"
                            "f 2 4 5\nf 5 4 2\n");
    assert_int_equal(m->vertex_count, 3);
    assert_int_equal(m->unreferenced_vertices, 3);
    assert_face(m, 0, 0, 1, 2);
    assert_face(m, 1, 2, 1, 0);
    assert_near(m->positions[0], 0.0, 0);
    assert_near(m->positions[3], 1.0, 0);
    assert_near(m->positions[7], 1.0, 0);
    meshd_mesh_free(m);
}

static void test_vertex_only_used_by_a_dropped_face_is_unreferenced(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nf 1 2 3\nf 4 4 1\n");
    assert_int_equal(m->vertex_count, 3);
    assert_int_equal(m->unreferenced_vertices, 1);
    assert_int_equal(m->dropped_faces, 1);
    meshd_mesh_free(m);
}

static void test_faces_may_refer_to_later_vertices(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("f 1 2 3\nf 3 2 4\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n");
    assert_int_equal(m->vertex_count, 4);
    assert_int_equal(m->face_count, 2);
    assert_face(m, 1, 2, 1, 3);
    meshd_mesh_free(m);
}

static void test_texcoords_kept_when_every_corner_has_vt(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                            "vt 1 1\nvt 0.25\nf 1/1 2/2 3/3 4/4\nf 4/5 3/2 2/1\n");
    assert_non_null(m->texcoords);
    assert_non_null(m->face_texcoords);
    assert_int_equal(m->texcoord_count, 5);
    assert_int_equal(m->face_count, 3);
    int32_t expect[9] = {0, 1, 2, 0, 2, 3, 4, 1, 0};
    assert_memory_equal(m->face_texcoords, expect, sizeof expect);
    assert_near(m->texcoords[8], 0.25, 0);
    assert_near(m->texcoords[9], 0.0, 0);   /* v defaults to 0 */
    meshd_mesh_free(m);
}

static void test_texcoords_dropped_when_a_face_lacks_vt(void **state)
{
    (void)state;
    static const char *cases[] = {
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 3 2 1\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1 2 3\nf 3/1 2/1 1/1\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3//1\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3\n",
    };
    for (int i = 0; i < 4; i++) {
        meshd_mesh *m = read_ok(cases[i]);
        assert_null(m->texcoords);
        assert_null(m->face_texcoords);
        assert_int_equal(m->texcoord_count, 0);
        meshd_mesh_free(m);
    }
}

static void test_last_line_without_newline(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3");
    assert_int_equal(m->face_count, 1);
    meshd_mesh_free(m);
    m = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\\");
    assert_int_equal(m->face_count, 1);
    meshd_mesh_free(m);
    m = read_ok("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0.5");
    assert_near(m->positions[8], 0.5, 0);
    meshd_mesh_free(m);
}

static void test_input_ending_in_a_continuation(void **state)
{
    (void)state;
    static const char *cases[] = {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 \\\n",
                                  "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\\\r\n",
                                  "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n3",
                                  "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\\\r"};
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        meshd_mesh *m = read_ok(cases[i]);
        assert_int_equal(m->face_count, 1);
        meshd_mesh_free(m);
        char *path = write_temp(cases[i], strlen(cases[i]));
        m = read_file_ok(path);
        assert_int_equal(m->face_count, 1);
        meshd_mesh_free(m);
        unlink(path);
    }
}

/* The reader parses memory in place: with buffers of exactly size bytes (no NUL after
 * them), the sanitizer build would catch any read past the end. */
static void test_memory_input_is_not_read_past_its_size(void **state)
{
    (void)state;
    static const char *cases[] = {
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0.5", "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 1e",
        "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 na", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\\",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 # c", "v", "f", "#", "\\", "\r", "\xEF\xBB",
        "\xEF\xBB\xBF", "v 1 2 3\\\n", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\\\r\n",
    };
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        size_t n = strlen(cases[i]);
        for (size_t len = 0; len <= n; len++) {   /* every prefix, too */
            char *exact = malloc(len ? len : 1);
            assert_non_null(exact);
            memcpy(exact, cases[i], len);
            meshd_run run;
            meshd_run_init(&run);
            meshd_mesh *m = NULL;
            meshd_status st = meshd_obj_read(exact, len, NULL, &m, &run);
            assert_true(st == MESHD_OK || st == MESHD_E_INPUT);
            meshd_mesh_free(m);
            free(exact);
        }
    }
}

static void test_utf8_byte_order_mark_is_skipped(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_int_equal(m->vertex_count, 3);
    meshd_mesh_free(m);
}

static void test_non_ascii_text_in_names_and_comments_is_fine(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("# caf\xc3\xa9\no K\xc3\xb6rper\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                            "f 1 2 3\n");
    assert_int_equal(m->face_count, 1);
    meshd_mesh_free(m);
}

/* ------------------------------------------------------------------ errors */

static const char *tri3 = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

static void test_error_malformed_number_names_line(void **state)
{
    (void)state;
    read_fails("v 0 0 0\nv 1 0 0\nv 0 1.2.3 0\nf 1 2 3\n", MESHD_E_INPUT, 3,
               "vertex coordinate '1.2.3' is not a number");
    read_fails("v 0 0 0\nv 1 x 0\n", MESHD_E_INPUT, 2, "'x' is not a number");
    read_fails("v 0 0 0\nv 1e 0 0\n", MESHD_E_INPUT, 2, "'1e' is not a number");
    read_fails("v 0 0 0\nv 1 0 0,5\n", MESHD_E_INPUT, 2, "'0,5' is not a number");
    read_fails("v - 0 0\n", MESHD_E_INPUT, 1, "'-' is not a number");
    read_fails("v 0x10 0 0\n", MESHD_E_INPUT, 1, "'0x10' is not a number");
    read_fails("v 1 2 3\nvt abc\n", MESHD_E_INPUT, 2, "texture coordinate 'abc' is not a number");
}

static void test_error_nan_and_inf_coordinates(void **state)
{
    (void)state;
    read_fails("# x\n\nv 0 0 0\nv 1 0 0\n\n\nv nan 0 0\n", MESHD_E_INPUT, 7,
               "vertex coordinate 'nan' is not a finite number");
    read_fails("v 0 -inf 0\n", MESHD_E_INPUT, 1, "'-inf' is not a finite number");
    read_fails("v 0 0 Infinity\n", MESHD_E_INPUT, 1, "'Infinity' is not a finite number");
    read_fails("v 0 0 NaN(0x1)\n", MESHD_E_INPUT, 1, "is not a finite number");
    read_fails("v 0 1e999 0\n", MESHD_E_INPUT, 1, "'1e999' is not a finite number");
    read_fails("v 0 0 0\nvt inf 0\n", MESHD_E_INPUT, 2, "texture coordinate 'inf'");
}

static void test_error_vertex_with_too_few_coordinates(void **state)
{
    (void)state;
    read_fails("v 0 0 0\nv 1 2\n", MESHD_E_INPUT, 2, "vertex has 2 coordinates, expected 3");
    read_fails("v\n", MESHD_E_INPUT, 1, "vertex has 0 coordinates");
    read_fails("v 1 # 2 3\n", MESHD_E_INPUT, 1, "vertex has 1 coordinate,");
    read_fails("v 1 2 3\nvt\n", MESHD_E_INPUT, 2, "texture coordinate has no u value");
}

static void test_error_index_zero(void **state)
{
    (void)state;
    char buf[256];
    snprintf(buf, sizeof buf, "%s\n\n\n\n\n\nf 1 2 3\n# a\nf 0 1 2\n", tri3);
    read_fails(buf, MESHD_E_INPUT, 12, "line 12: face index 0 is invalid (OBJ indices start at 1)");
    snprintf(buf, sizeof buf, "%svt 0 0\nf 1/0 2/1 3/1\n", tri3);
    read_fails(buf, MESHD_E_INPUT, 5, "texture index 0 is invalid");
}

static void test_error_index_out_of_range_names_the_face_line(void **state)
{
    (void)state;
    read_fails("v 0 0 0\nv 1 0 0\nf 1 2 9\nv 0 1 0\nv 1 1 0\nv 2 2 2\nv 3 3 3\nv 4 4 4\n"
               "v 5 5 5\nf 1 2 3\n",
               MESHD_E_INPUT, 3, "line 3: face index 9 out of range (8 vertices)");
    /* the first bad face wins even when a later one reaches further */
    read_fails("f 1 2 5\nf 1 2 3\nf 1 2 7\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n", MESHD_E_INPUT,
               1, "face index 5 out of range (4 vertices)");
    read_fails("f 1 2 3\nf 1 2 7\nf 1 2 6\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n", MESHD_E_INPUT,
               2, "face index 7 out of range");
    char buf[256];
    snprintf(buf, sizeof buf, "%svt 0 0\nf 1/1 2/2 3/1\n", tri3);
    read_fails(buf, MESHD_E_INPUT, 5, "texture index 2 out of range (1 texture coordinates)");
}

static void test_error_relative_index_out_of_range(void **state)
{
    (void)state;
    read_fails("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", MESHD_E_INPUT, 4,
               "face index -4 out of range (3 vertices before this line)");
    read_fails("f -1 -2 -3\n", MESHD_E_INPUT, 1, "face index -1 out of range");
}

static void test_error_huge_index_does_not_overflow(void **state)
{
    (void)state;
    char buf[256];
    snprintf(buf, sizeof buf, "%sf 1 2 99999999999999999999999999\n", tri3);
    read_fails(buf, MESHD_E_INPUT, 4, "face index 99999999999999999999999999 is out of range");
    snprintf(buf, sizeof buf, "%sf 1 2 2147483648\n", tri3);
    read_fails(buf, MESHD_E_INPUT, 4, "2147483648 is out of range (more than 2147483647)");
    snprintf(buf, sizeof buf, "%sf 1 2 -2147483649\n", tri3);
    read_fails(buf, MESHD_E_INPUT, 4, "is out of range");
    snprintf(buf, sizeof buf, "%sf 1 2 2147483647\n", tri3);
    read_fails(buf, MESHD_E_INPUT, 4, "face index 2147483647 out of range (3 vertices)");
}

static void test_error_face_with_too_few_corners(void **state)
{
    (void)state;
    char buf[256];
    snprintf(buf, sizeof buf, "%sf 1 2\n", tri3);
    read_fails(buf, MESHD_E_INPUT, 4, "face has 2 corners, at least 3 needed");
    snprintf(buf, sizeof buf, "%sf\n", tri3);
    read_fails(buf, MESHD_E_INPUT, 4, "face has 0 corners");
    snprintf(buf, sizeof buf, "%sf 1 # 2 3\n", tri3);
    read_fails(buf, MESHD_E_INPUT, 4, "face has 1 corner,");
}

static void test_error_malformed_face_corner(void **state)
{
    (void)state;
    static const char *bad[] = {"f 1 2 x\n", "f 1 2 3a\n", "f 1 2 /3\n", "f 1 2 3/1/1/1\n",
                                "f 1 2 3.0\n", "f 1 2 3/x\n", "f 1 2 --3\n"};
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        char buf[256];
        snprintf(buf, sizeof buf, "%svt 0 0\n%s", tri3, bad[i]);
        read_fails(buf, MESHD_E_INPUT, 5, "face corner");
    }
}

static void test_error_binary_data_is_not_a_text_obj(void **state)
{
    (void)state;
    static const char nul[] = "v 0 0 0\nv 1 0 0\nv 0 1\0 0\nf 1 2 3\n";
    read_fails_limits(nul, sizeof nul - 1, NULL, MESHD_E_INPUT, 3, "not a text OBJ file (byte 0x00)");
    static const char ctl[] = "v 0 0 0\n# comment \x01 here\n";
    read_fails_limits(ctl, sizeof ctl - 1, NULL, MESHD_E_INPUT, 2, "not a text OBJ file (byte 0x01)");
    static const char start[] = "\x7f" "ELF\x02\x01\x01\0\0\0";
    read_fails_limits(start, sizeof start - 1, NULL, MESHD_E_INPUT, 1, "not a text OBJ file");
    static const char inface[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\x1b\n";
    read_fails_limits(inface, sizeof inface - 1, NULL, MESHD_E_INPUT, 4, "not a text OBJ file (byte 0x1b)");
    static const char unknown[] = "v 0 0 0\nxyz \x02\x03\n";
    read_fails_limits(unknown, sizeof unknown - 1, NULL, MESHD_E_INPUT, 2, "not a text OBJ file");
}

static void test_error_no_faces(void **state)
{
    (void)state;
    read_fails("", MESHD_E_INPUT, 0, "no faces");
    read_fails("# only a comment\n", MESHD_E_INPUT, 0, "no faces");
    read_fails("v 0 0 0\nv 1 0 0\nv 0 1 0\n", MESHD_E_INPUT, 0, "no faces (3 vertices)");
    read_fails("v 0 0 0\nv 1 0 0\nf 1 1 2\nf 2 2 2 2\n", MESHD_E_INPUT, 0,
               "no faces: all 3 triangles repeat a vertex");
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    assert_int_equal(meshd_obj_read(NULL, 0, NULL, &m, &run), MESHD_E_INPUT);
    assert_null(m);
}

static void test_error_max_vertices_limit(void **state)
{
    (void)state;
    meshd_read_limits lim = {.max_vertices = 3};
    meshd_mesh *m = read_ok_limits("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", &lim);
    meshd_mesh_free(m);
    const char *t = "v 0 0 0\nv 1 0 0\nv 0 1 0\n# more\nv 1 1 0\nf 1 2 3\n";
    read_fails_limits(t, strlen(t), &lim, MESHD_E_LIMIT, 5, "more than 3 vertices (the max_vertices limit)");
}

static void test_error_max_faces_limit_counts_triangles(void **state)
{
    (void)state;
    meshd_read_limits lim = {.max_faces = 2};
    meshd_mesh *m = read_ok_limits("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", &lim);
    meshd_mesh_free(m);
    const char *t = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 2 2\nf 1 2 3\nf 1 3 4 5\n";
    read_fails_limits(t, strlen(t), &lim, MESHD_E_LIMIT, 7, "more than 2 triangles (the max_faces limit)");
}

static void test_error_first_error_wins(void **state)
{
    (void)state;
    read_fails("v 0 0 0\nv 1 x 0\nv nan 0 0\nf 0 1 2\n", MESHD_E_INPUT, 2, "'x'");
}

static void test_canceled_read_returns_canceled(void **state)
{
    (void)state;
    atomic_int cancel = 1;
    meshd_run run;
    meshd_run_init(&run);
    run.cancel = &cancel;
    meshd_mesh *m = NULL;
    const char *t = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    assert_int_equal(meshd_obj_read(t, strlen(t), NULL, &m, &run), MESHD_E_CANCELED);
    assert_null(m);
}

/* ------------------------------------------------------------------ files and blocks */

/* A generated OBJ a few MiB long, with CRLF, comments, continuations, polygons, negative
 * indices and vt, so that block boundaries fall inside every kind of statement. */
static text big_obj(int rows)
{
    text t = {0};
    text_add(&t, "# generated grid\r\n");
    for (int i = 0; i < rows; i++)
        for (int j = 0; j < 100; j++) {
            if ((i * 100 + j) % 7 == 0)
                text_add(&t, "v %.17g \\\n %.9g %d\r\n", i * 0.1 + j * 1e-7, j * 0.3, i % 5);
            else
                text_add(&t, "v %.17g %.9g %d\n", i * 0.1 + j * 1e-7, j * 0.3, i % 5);
            text_add(&t, "vt %.6f %.6f\n", i / (double)rows, j / 100.0);
        }
    for (int i = 0; i + 1 < rows; i++)
        for (int j = 0; j + 1 < 100; j++) {
            int a = i * 100 + j + 1, b = a + 1, c = a + 101, d = a + 100;
            if (j % 3 == 0)
                text_add(&t, "f %d/%d %d/%d %d/%d %d/%d # quad\n", a, a, b, b, c, c, d, d);
            else
                text_add(&t, "f %d/%d %d/%d \\\r\n %d/%d\nf %d/%d %d/%d %d/%d\n", a, a, b, b, c,
                         c, a, a, c, c, d, d);
        }
    text_add(&t, "f -1/-1 -2/-2 -101/-101");   /* no final newline */
    return t;
}

static void test_file_reader_matches_memory_reader_across_blocks(void **state)
{
    (void)state;
    text t = big_obj(400);
    assert_true(t.n > (size_t)3 << 20);
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *a = NULL;
    assert_int_equal(meshd_obj_read(t.s, t.n, NULL, &a, &run), MESHD_OK);
    assert_int_equal(a->vertex_count, 40000);
    assert_int_equal(a->face_count, 2 * 399 * 99 + 1);
    assert_int_equal(a->polygons_triangulated, 399 * 33);
    assert_non_null(a->texcoords);
    char *path = write_temp(t.s, t.n);
    meshd_mesh *b = read_file_ok(path);
    assert_same_mesh(a, b);
    unlink(path);
    meshd_mesh_free(a);
    meshd_mesh_free(b);
    free(t.s);
}

static void test_file_error_line_is_right_after_many_blocks(void **state)
{
    (void)state;
    text t = big_obj(300);
    long lines = 1;
    for (size_t i = 0; i < t.n; i++) lines += t.s[i] == '\n';
    text_add(&t, "\nv 1 2 oops\n");
    char *path = write_temp(t.s, t.n);
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    assert_int_equal(meshd_obj_read_file(path, NULL, &m, &run), MESHD_E_INPUT);
    assert_int_equal(run.line, lines + 1);
    assert_non_null(strstr(run.message, "'oops'"));
    meshd_run_init(&run);
    assert_int_equal(meshd_obj_read(t.s, t.n, NULL, &m, &run), MESHD_E_INPUT);
    assert_int_equal(run.line, lines + 1);
    assert_null(m);
    unlink(path);
    free(t.s);
}

static void test_file_statement_longer_than_a_block(void **state)
{
    (void)state;
    /* one polygon of 400,000 corners (~3 MiB on one line, continued halfway) */
    const int n = 400000;
    text t = {0};
    for (int i = 0; i < n; i++) text_add(&t, "v %d %d 0\n", i % 1000, i / 1000);
    text_add(&t, "f");
    for (int i = 0; i < n; i++) text_add(&t, i == n / 2 ? " %d \\\n" : " %d", i + 1);
    text_add(&t, "\n");
    char *path = write_temp(t.s, t.n);
    meshd_mesh *m = read_file_ok(path);
    assert_int_equal(m->face_count, (size_t)n - 2);
    assert_int_equal(m->polygons_triangulated, 1);
    assert_face(m, (size_t)n - 3, 0, n - 2, n - 1);
    meshd_mesh_free(m);
    unlink(path);
    free(t.s);
}

static void test_file_binary_block_without_newline(void **state)
{
    (void)state;
    size_t n = (size_t)3 << 20;
    char *junk = malloc(n);
    assert_non_null(junk);
    memcpy(junk, "v 0 0 0\n", 8);
    for (size_t i = 8; i < n; i++) junk[i] = (char)(i % 9 == 0 ? 0x01 : 'a' + i % 26);
    char *path = write_temp(junk, n);
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    assert_int_equal(meshd_obj_read_file(path, NULL, &m, &run), MESHD_E_INPUT);
    assert_int_equal(run.line, 2);
    assert_non_null(strstr(run.message, "not a text OBJ file"));
    unlink(path);
    free(junk);
}

static void test_file_missing_is_an_io_error(void **state)
{
    (void)state;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    assert_int_equal(meshd_obj_read_file("/nonexistent/x.obj", NULL, &m, &run), MESHD_E_IO);
    assert_null(m);
    assert_non_null(strstr(run.message, "/nonexistent/x.obj"));
}

/* ------------------------------------------------------------------ writer */

static meshd_mesh *write_and_read(const meshd_mesh *m, char **out_text, size_t *out_len)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    assert_non_null(f);
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_obj_write(f, m, &run), MESHD_OK);
    fclose(f);
    meshd_mesh *r = NULL;
    meshd_run_init(&run);
    if (meshd_obj_read(buf, len, NULL, &r, &run) != MESHD_OK)
        fail_msg("re-read failed: %s\n%s", run.message, buf);
    if (out_text) {
        *out_text = buf;
        *out_len = len;
    } else {
        free(buf);
    }
    return r;
}

static void test_write_read_round_trip_is_bit_exact(void **state)
{
    (void)state;
    const size_t nv = 3000;
    meshd_mesh *m = meshd_mesh_create(nv, nv / 3, NULL);
    assert_non_null(m);
    uint64_t seed = 12345;
    for (size_t i = 0; i < 3 * nv; i++) {
        seed = seed * 6364136223846793005u + 1442695040888963407u;
        double x;
        switch (i % 6) {
        case 0: {   /* any finite double */
            uint64_t bits = seed;
            memcpy(&x, &bits, 8);
            if (!isfinite(x)) x = -0.0;
            break;
        }
        case 1: x = (double)(seed >> 11) * 0x1p-53; break;
        case 2: x = round((double)(seed >> 40) - 8e6) / 1e6; break;   /* 6-decimal data */
        case 3: x = 1.0 / (double)((seed >> 20) | 1); break;
        case 4: x = ldexp((double)(seed >> 11), (int)(seed % 2000) - 1074); break;
        default: x = i % 12 == 5 ? 0.1 * (double)i : -(double)(seed >> 44); break;
        }
        m->positions[i] = x;
    }
    m->positions[0] = 4.9406564584124654e-324;
    m->positions[1] = 1.7976931348623157e308;
    m->positions[2] = -2.2250738585072014e-308;
    for (size_t f = 0; f < nv / 3; f++)
        for (int k = 0; k < 3; k++) m->faces[3 * f + k] = (int32_t)(3 * f + (size_t)(2 - k));
    meshd_mesh *r = write_and_read(m, NULL, NULL);
    assert_same_mesh(m, r);
    meshd_mesh_free(m);
    meshd_mesh_free(r);
}

static void test_write_texcoords_and_normals(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                            "vt 1 1\nvt 0.5 0.5\nf 1/1 2/2 3/3\nf 2/5 4/4 3/3\n");
    double *n = meshd_mesh_add_field(m, false, "normal", 3, NULL);
    assert_non_null(n);
    for (int v = 0; v < 4; v++) n[3 * v + 2] = 1;
    n[2] = NAN;   /* OBJ cannot carry it: written as 0 */
    char *txt;
    size_t len;
    meshd_mesh *r = write_and_read(m, &txt, &len);
    assert_non_null(strstr(txt, "\nvt 0.5 0.5\n"));
    assert_non_null(strstr(txt, "\nvn 0 0 0\nvn 0 0 1\n"));
    assert_non_null(strstr(txt, "\nf 2/5/2 4/4/4 3/3/3\n"));
    assert_same_mesh(m, r);
    free(txt);
    meshd_mesh_free(r);
    /* a "uv" vertex field wins over the texcoords: vt per vertex, f v/v */
    double *uv = meshd_mesh_add_field(m, false, "uv", 2, NULL);
    assert_non_null(uv);
    for (int v = 0; v < 4; v++) uv[2 * v] = 0.25 * v;
    r = write_and_read(m, &txt, &len);
    assert_non_null(strstr(txt, "\nvt 0.75 0\n"));
    assert_non_null(strstr(txt, "\nf 2/2/2 4/4/4 3/3/3\n"));
    assert_int_equal(r->texcoord_count, 4);
    assert_near(r->texcoords[2 * r->face_texcoords[4]], 0.75, 0);
    free(txt);
    meshd_mesh_free(r);
    /* normals alone: f v//vn */
    meshd_mesh *p = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_non_null(meshd_mesh_add_field(p, false, "normal", 3, NULL));
    r = write_and_read(p, &txt, &len);
    assert_non_null(strstr(txt, "\nf 1//1 2//2 3//3\n"));
    free(txt);
    meshd_mesh_free(r);
    meshd_mesh_free(p);
    meshd_mesh_free(m);
}

static void test_write_reports_io_errors(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    FILE *f = fopen("/dev/full", "w");
    if (!f) {
        print_message("skipping: /dev/full not available\n");
        meshd_mesh_free(m);
        return;
    }
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_obj_write(f, m, &run), MESHD_E_IO);
    fclose(f);
    meshd_mesh_free(m);
}

/* ------------------------------------------------------------------ allocation failures */

static void alloc_failures(bool from_file)
{
    const char *t = "# small\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 9 9 9\nvt 0 0\nvt 1 0\n"
                    "vt 0 1\nf 1/1 2/2 3/3 4/1\nf 4/1 3/3 2/2\nf 1/1 1/1 2/2\n";
    char *path = from_file ? write_temp(t, strlen(t)) : NULL;
    long n = 0;
    for (;; n++) {
        meshd_run run;
        meshd_run_init(&run);
        meshd_mesh *m = (meshd_mesh *)&run;
        meshd_alloc_fail_at(n);
        meshd_status st = from_file ? meshd_obj_read_file(path, NULL, &m, &run)
                                    : meshd_obj_read(t, strlen(t), NULL, &m, &run);
        meshd_alloc_fail_at(-1);
        if (st == MESHD_OK) {
            assert_int_equal(m->face_count, 3);
            assert_non_null(m->texcoords);
            meshd_mesh_free(m);
            break;
        }
        if (st != MESHD_E_NOMEM)
            fail_msg("allocation %ld failing gave %s: %s", n, meshd_status_name(st), run.message);
        assert_ptr_equal(m, (meshd_mesh *)&run);
        assert_true(n < 1000);
    }
    assert_true(n >= 5);   /* buffer, positions, vt, faces, face vt, mesh, ... */
    if (path) unlink(path);
}

static void test_alloc_failure_reading_memory_is_nomem(void **state)
{
    (void)state;
    alloc_failures(false);
}

static void test_alloc_failure_reading_file_is_nomem(void **state)
{
    (void)state;
    alloc_failures(true);
}

static void test_alloc_failure_writing_is_nomem(void **state)
{
    (void)state;
    meshd_mesh *m = read_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    FILE *f = fopen("/dev/null", "w");
    assert_non_null(f);
    meshd_run run;
    meshd_run_init(&run);
    meshd_alloc_fail_at(0);
    meshd_status st = meshd_obj_write(f, m, &run);
    meshd_alloc_fail_at(-1);
    assert_int_equal(st, MESHD_E_NOMEM);
    fclose(f);
    meshd_mesh_free(m);
}

/* ------------------------------------------------------------------ real meshes */

static meshd_mesh *read_shared(const char *name)
{
    const char *path = shared_mesh(name);
    if (!path) return NULL;
    return read_file_ok(path);
}

static void test_real_stanford_bunny(void **state)
{
    (void)state;
    meshd_mesh *m = read_shared("stanford-bunny.obj");
    if (!m) return;
    assert_int_equal(m->vertex_count, 34834);
    assert_int_equal(m->unreferenced_vertices, 1113);
    assert_int_equal(m->face_count, 69451);
    assert_int_equal(m->polygons_triangulated, 0);
    assert_null(m->texcoords);
    assert_same_double(m->positions[0], -0.037830);
    assert_same_double(m->positions[1], 0.127940);
    assert_same_double(m->positions[2], 0.004475);
    assert_int_equal(meshd_mesh_validate(m, NULL), MESHD_OK);
    meshd_mesh *r = write_and_read(m, NULL, NULL);
    assert_int_equal(r->unreferenced_vertices, 0);
    r->unreferenced_vertices = m->unreferenced_vertices;
    assert_same_mesh(m, r);
    meshd_mesh_free(r);
    meshd_mesh_free(m);
}

static void test_real_spot_has_texcoords(void **state)
{
    (void)state;
    meshd_mesh *m = read_shared("spot.obj");
    if (!m) return;
    assert_int_equal(m->vertex_count, 2930);
    assert_int_equal(m->face_count, 5856);
    assert_non_null(m->texcoords);
    assert_int_equal(m->texcoord_count, 3225);
    assert_same_double(m->positions[0], 0.348799);
    for (size_t i = 0; i < 3 * m->face_count; i++)
        assert_true(m->face_texcoords[i] >= 0 && (size_t)m->face_texcoords[i] < m->texcoord_count);
    meshd_mesh *r = write_and_read(m, NULL, NULL);
    assert_same_mesh(m, r);
    meshd_mesh_free(r);
    meshd_mesh_free(m);
}

static void test_real_beast_polygons(void **state)
{
    (void)state;
    meshd_mesh *m = read_shared("beast.obj");
    if (!m) return;
    assert_int_equal(m->vertex_count, 32311);
    assert_int_equal(m->face_count, 64618);
    assert_true(m->polygons_triangulated > 0);
    assert_int_equal(m->polygons_triangulated, 32364 - 124);
    assert_int_equal(m->dropped_faces, 0);
    assert_int_equal(meshd_mesh_validate(m, NULL), MESHD_OK);
    meshd_mesh_free(m);
}

static void test_real_suzanne(void **state)
{
    (void)state;
    meshd_mesh *m = read_shared("suzanne.obj");
    if (!m) return;
    assert_int_equal(m->vertex_count, 507);
    assert_int_equal(m->face_count, 968);
    assert_int_equal(m->polygons_triangulated, 468);
    assert_null(m->texcoords);
    meshd_mesh_free(m);
}

static void test_real_meshes_all_read_and_validate(void **state)
{
    (void)state;
    static const char *names[] = {"alligator.obj", "armadillo.obj", "bumpy-cube.obj",
                                  "camel_b.obj", "camelhead.obj", "face.obj", "fandisk.obj",
                                  "fertility.obj", "woody.obj"};
    static const size_t counts[][2] = {{3208, 5981},   {43243, 86482}, {19970, 39936},
                                       {2032, 3576},   {11381, 22704}, {25905, 51712},
                                       {6475, 12946},  {4494, 9000},   {694, 1267}};
    for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
        meshd_mesh *m = read_shared(names[i]);
        if (!m) return;
        if (m->vertex_count != counts[i][0] || m->face_count != counts[i][1])
            fail_msg("%s: %zu vertices, %zu faces", names[i], m->vertex_count, m->face_count);
        assert_int_equal(meshd_mesh_validate(m, NULL), MESHD_OK);
        meshd_mesh_free(m);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_reads_one_triangle),
        cmocka_unit_test(test_vertex_w_and_colours_are_ignored),
        cmocka_unit_test(test_face_syntaxes_v_vt_vn_all_read),
        cmocka_unit_test(test_negative_indices_are_relative),
        cmocka_unit_test(test_polygons_are_fanned_and_counted),
        cmocka_unit_test(test_comments_blank_lines_and_tabs),
        cmocka_unit_test(test_crlf_line_endings),
        cmocka_unit_test(test_backslash_continues_a_line),
        cmocka_unit_test(test_unknown_statements_are_skipped),
        cmocka_unit_test(test_face_repeating_a_vertex_is_dropped),
        cmocka_unit_test(test_polygon_drops_only_degenerate_fan_triangles),
        cmocka_unit_test(test_unreferenced_vertices_are_dropped_in_order),
        cmocka_unit_test(test_vertex_only_used_by_a_dropped_face_is_unreferenced),
        cmocka_unit_test(test_faces_may_refer_to_later_vertices),
        cmocka_unit_test(test_texcoords_kept_when_every_corner_has_vt),
        cmocka_unit_test(test_texcoords_dropped_when_a_face_lacks_vt),
        cmocka_unit_test(test_last_line_without_newline),
        cmocka_unit_test(test_input_ending_in_a_continuation),
        cmocka_unit_test(test_memory_input_is_not_read_past_its_size),
        cmocka_unit_test(test_utf8_byte_order_mark_is_skipped),
        cmocka_unit_test(test_non_ascii_text_in_names_and_comments_is_fine),
        cmocka_unit_test(test_error_malformed_number_names_line),
        cmocka_unit_test(test_error_nan_and_inf_coordinates),
        cmocka_unit_test(test_error_vertex_with_too_few_coordinates),
        cmocka_unit_test(test_error_index_zero),
        cmocka_unit_test(test_error_index_out_of_range_names_the_face_line),
        cmocka_unit_test(test_error_relative_index_out_of_range),
        cmocka_unit_test(test_error_huge_index_does_not_overflow),
        cmocka_unit_test(test_error_face_with_too_few_corners),
        cmocka_unit_test(test_error_malformed_face_corner),
        cmocka_unit_test(test_error_binary_data_is_not_a_text_obj),
        cmocka_unit_test(test_error_no_faces),
        cmocka_unit_test(test_error_max_vertices_limit),
        cmocka_unit_test(test_error_max_faces_limit_counts_triangles),
        cmocka_unit_test(test_error_first_error_wins),
        cmocka_unit_test(test_canceled_read_returns_canceled),
        cmocka_unit_test(test_file_reader_matches_memory_reader_across_blocks),
        cmocka_unit_test(test_file_error_line_is_right_after_many_blocks),
        cmocka_unit_test(test_file_statement_longer_than_a_block),
        cmocka_unit_test(test_file_binary_block_without_newline),
        cmocka_unit_test(test_file_missing_is_an_io_error),
        cmocka_unit_test(test_write_read_round_trip_is_bit_exact),
        cmocka_unit_test(test_write_texcoords_and_normals),
        cmocka_unit_test(test_write_reports_io_errors),
        cmocka_unit_test(test_alloc_failure_reading_memory_is_nomem),
        cmocka_unit_test(test_alloc_failure_reading_file_is_nomem),
        cmocka_unit_test(test_alloc_failure_writing_is_nomem),
        cmocka_unit_test(test_real_stanford_bunny),
        cmocka_unit_test(test_real_spot_has_texcoords),
        cmocka_unit_test(test_real_beast_polygons),
        cmocka_unit_test(test_real_suzanne),
        cmocka_unit_test(test_real_meshes_all_read_and_validate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
