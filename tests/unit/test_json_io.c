/* Tests of engine/json_io: the exact form for a small mesh, and for larger or stranger
 * input, output that a strict RFC 8259 parser written here accepts, with every number
 * reading back to the same double. */
#include <stdint.h>
#include <string.h>

#include "testutil.h"

#include "alloc.h"
#include "io/json_io.h"
#include "mesh.h"
#include "io/obj.h"
#include "run.h"
#include "stats.h"

/* ------------------------------------------------------------------ a strict JSON parser */

enum { J_NULL, J_BOOL, J_NUM, J_STR, J_ARR, J_OBJ };

typedef struct jv {
    int type;
    double num;
    char *str;            /* J_STR: decoded UTF-8 */
    size_t n;             /* J_ARR, J_OBJ: items */
    struct jv **items;
    char **keys;          /* J_OBJ */
} jv;

typedef struct jp {
    const char *p, *end;
    const char *err;
} jp;

static void ws(jp *j)
{
    while (j->p < j->end && (*j->p == ' ' || *j->p == '\t' || *j->p == '\n' || *j->p == '\r'))
        j->p++;
}

static jv *jnew(int type)
{
    jv *v = calloc(1, sizeof *v);
    assert_non_null(v);
    v->type = type;
    return v;
}

static void jfree(jv *v)
{
    if (!v) return;
    for (size_t i = 0; i < v->n; i++) {
        jfree(v->items[i]);
        if (v->keys) free(v->keys[i]);
    }
    free(v->items);
    free(v->keys);
    free(v->str);
    free(v);
}

static jv *parse_value(jp *j);

static void put_utf8(char **s, size_t *n, unsigned cp)
{
    char *o = *s + *n;
    if (cp < 0x80) {
        o[0] = (char)cp;
        *n += 1;
    } else if (cp < 0x800) {
        o[0] = (char)(0xc0 | cp >> 6);
        o[1] = (char)(0x80 | (cp & 63));
        *n += 2;
    } else if (cp < 0x10000) {
        o[0] = (char)(0xe0 | cp >> 12);
        o[1] = (char)(0x80 | ((cp >> 6) & 63));
        o[2] = (char)(0x80 | (cp & 63));
        *n += 3;
    } else {
        o[0] = (char)(0xf0 | cp >> 18);
        o[1] = (char)(0x80 | ((cp >> 12) & 63));
        o[2] = (char)(0x80 | ((cp >> 6) & 63));
        o[3] = (char)(0x80 | (cp & 63));
        *n += 4;
    }
}

static char *parse_string(jp *j)
{
    if (j->p >= j->end || *j->p != '"') return j->err = "expected string", NULL;
    j->p++;
    char *s = malloc((size_t)(j->end - j->p) * 2 + 8);
    assert_non_null(s);
    size_t n = 0;
    while (j->p < j->end && *j->p != '"') {
        unsigned char c = (unsigned char)*j->p++;
        if (c < 0x20) return free(s), j->err = "control byte in string", NULL;
        if (c != '\\') {
            s[n++] = (char)c;
            continue;
        }
        if (j->p >= j->end) break;
        char e = *j->p++;
        const char *simple = strchr("\"\\/bfnrt", e);
        if (simple && e) {
            static const char map[] = "\"\\/\b\f\n\r\t";
            s[n++] = map[simple - "\"\\/bfnrt"];
        } else if (e == 'u') {
            unsigned cp = 0;
            for (int k = 0; k < 4; k++) {
                if (j->p >= j->end) return free(s), j->err = "short \\u", NULL;
                char h = *j->p++;
                cp <<= 4;
                if (h >= '0' && h <= '9') cp |= (unsigned)(h - '0');
                else if (h >= 'a' && h <= 'f') cp |= (unsigned)(h - 'a' + 10);
                else if (h >= 'A' && h <= 'F') cp |= (unsigned)(h - 'A' + 10);
                else return free(s), j->err = "bad \\u", NULL;
            }
            put_utf8(&s, &n, cp);
        } else {
            return free(s), j->err = "bad escape", NULL;
        }
    }
    if (j->p >= j->end) return free(s), j->err = "unterminated string", NULL;
    j->p++;
    s[n] = 0;
    return s;
}

/* RFC 8259 number grammar: -? (0 | [1-9][0-9]*) (. [0-9]+)? ([eE] [+-]? [0-9]+)? */
static jv *parse_num(jp *j)
{
    const char *s = j->p, *p = s;
    if (p < j->end && *p == '-') p++;
    if (p < j->end && *p == '0') {
        p++;
    } else if (p < j->end && *p >= '1' && *p <= '9') {
        while (p < j->end && *p >= '0' && *p <= '9') p++;
    } else {
        return j->err = "bad number", NULL;
    }
    if (p < j->end && *p == '.') {
        p++;
        if (p >= j->end || *p < '0' || *p > '9') return j->err = "bad fraction", NULL;
        while (p < j->end && *p >= '0' && *p <= '9') p++;
    }
    if (p < j->end && (*p == 'e' || *p == 'E')) {
        p++;
        if (p < j->end && (*p == '+' || *p == '-')) p++;
        if (p >= j->end || *p < '0' || *p > '9') return j->err = "bad exponent", NULL;
        while (p < j->end && *p >= '0' && *p <= '9') p++;
    }
    char tmp[64];
    size_t len = (size_t)(p - s);
    if (len >= sizeof tmp) return j->err = "number too long", NULL;
    memcpy(tmp, s, len);
    tmp[len] = 0;
    jv *v = jnew(J_NUM);
    v->num = strtod(tmp, NULL);
    j->p = p;
    return v;
}

static void push(jv *v, jv *item, char *key)
{
    v->items = realloc(v->items, (v->n + 1) * sizeof *v->items);
    assert_non_null(v->items);
    if (v->type == J_OBJ) {
        v->keys = realloc(v->keys, (v->n + 1) * sizeof *v->keys);
        assert_non_null(v->keys);
        v->keys[v->n] = key;
    }
    v->items[v->n++] = item;
}

static jv *parse_value(jp *j)
{
    ws(j);
    if (j->p >= j->end) return j->err = "unexpected end", NULL;
    char c = *j->p;
    if (c == '{' || c == '[') {
        jv *v = jnew(c == '{' ? J_OBJ : J_ARR);
        j->p++;
        ws(j);
        if (j->p < j->end && *j->p == (c == '{' ? '}' : ']')) {
            j->p++;
            return v;
        }
        for (;;) {
            char *key = NULL;
            if (c == '{') {
                ws(j);
                if (!(key = parse_string(j))) return jfree(v), NULL;
                ws(j);
                if (j->p >= j->end || *j->p != ':') return free(key), jfree(v), j->err = "expected :", NULL;
                j->p++;
            }
            jv *item = parse_value(j);
            if (!item) return free(key), jfree(v), NULL;
            push(v, item, key);
            ws(j);
            if (j->p < j->end && *j->p == ',') {
                j->p++;
                continue;
            }
            if (j->p < j->end && *j->p == (c == '{' ? '}' : ']')) {
                j->p++;
                return v;
            }
            return jfree(v), j->err = "expected , or close", NULL;
        }
    }
    if (c == '"') {
        char *s = parse_string(j);
        if (!s) return NULL;
        jv *v = jnew(J_STR);
        v->str = s;
        return v;
    }
    if ((size_t)(j->end - j->p) >= 4 && !strncmp(j->p, "null", 4)) {
        j->p += 4;
        return jnew(J_NULL);
    }
    if ((size_t)(j->end - j->p) >= 4 && !strncmp(j->p, "true", 4)) {
        j->p += 4;
        return jnew(J_BOOL);
    }
    if ((size_t)(j->end - j->p) >= 5 && !strncmp(j->p, "false", 5)) {
        j->p += 5;
        return jnew(J_BOOL);
    }
    return parse_num(j);
}

/* The whole text must be one JSON value (plus whitespace). */
static jv *parse_json(const char *text, size_t len)
{
    jp j = {.p = text, .end = text + len};
    jv *v = parse_value(&j);
    if (v) {
        ws(&j);
        if (j.p != j.end) {
            jfree(v);
            v = NULL;
            j.err = "trailing data";
        }
    }
    if (!v) fail_msg("invalid JSON at byte %td (%s): %.60s", j.p - text, j.err, j.p);
    return v;
}

static const jv *get(const jv *o, const char *key)
{
    assert_int_equal(o->type, J_OBJ);
    for (size_t i = 0; i < o->n; i++)
        if (!strcmp(o->keys[i], key)) return o->items[i];
    fail_msg("no key %s", key);
    return NULL;
}

/* ------------------------------------------------------------------ helpers */

typedef struct mem {
    char *buf;
    size_t len;
    FILE *f;
} mem;

static void mem_open(mem *m)
{
    m->buf = NULL;
    m->f = open_memstream(&m->buf, &m->len);
    assert_non_null(m->f);
}

static void mem_close(mem *m)
{
    fclose(m->f);
}

/* ------------------------------------------------------------------ tests */

static void test_small_mesh_matches_the_documented_form(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_triangle();
    double *h = meshd_mesh_add_field(m, false, "mean_curvature", 1, NULL);
    double *n = meshd_mesh_add_field(m, false, "normal", 3, NULL);
    assert_true(h && n);
    h[1] = 0.5;
    h[2] = NAN;
    for (int v = 0; v < 3; v++) n[3 * v + 2] = 1;
    meshd_stats *s = meshd_stats_create(NULL);
    assert_non_null(s);
    assert_int_equal(meshd_stats_set_num(s, "time_total_s", 0.001), MESHD_OK);
    assert_int_equal(meshd_stats_set_str(s, "method", "cotan"), MESHD_OK);
    assert_int_equal(meshd_stats_set_num(s, "genus", INFINITY), MESHD_OK);
    mem b;
    mem_open(&b);
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_json_write(b.f, m, s, &run), MESHD_OK);
    mem_close(&b);
    const char *expect =
        "{\"vertex_count\": 3, \"face_count\": 1,\n"
        " \"vertices\": [0,0,0,1,0,0,0,1,0],\n"
        " \"faces\": [0,1,2],\n"
        " \"fields\": {\"mean_curvature\": {\"dims\": 1, \"data\": [0,0.5,null]},\n"
        "  \"normal\": {\"dims\": 3, \"data\": [0,0,1,0,0,1,0,0,1]}},\n"
        " \"stats\": {\"time_total_s\": 0.001, \"method\": \"cotan\", \"genus\": null}}\n";
    assert_string_equal(b.buf, expect);
    jfree(parse_json(b.buf, b.len));
    free(b.buf);
    meshd_stats_free(s);
    meshd_mesh_free(m);
}

static void test_null_stats_and_no_fields(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_triangle();
    mem b;
    mem_open(&b);
    assert_int_equal(meshd_json_write(b.f, m, NULL, NULL), MESHD_OK);
    mem_close(&b);
    assert_non_null(strstr(b.buf, "\"fields\": {},\n \"stats\": {}}\n"));
    jfree(parse_json(b.buf, b.len));
    free(b.buf);
    mem_open(&b);
    assert_int_equal(meshd_json_write_stats(b.f, NULL, NULL), MESHD_OK);
    mem_close(&b);
    assert_string_equal(b.buf, "{}");
    free(b.buf);
    meshd_mesh_free(m);
}

static void test_texcoords_and_face_fields_are_written(void **state)
{
    (void)state;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    const char *obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0.25\nf 1/1 2/2 3/1\n";
    assert_int_equal(meshd_obj_read(obj, strlen(obj), NULL, &m, &run), MESHD_OK);
    double *q = meshd_mesh_add_field(m, true, "quality", 2, NULL);
    assert_non_null(q);
    q[0] = 1.5;
    q[1] = -2;
    mem b;
    mem_open(&b);
    assert_int_equal(meshd_json_write(b.f, m, NULL, &run), MESHD_OK);
    mem_close(&b);
    assert_non_null(strstr(b.buf, " \"faces\": [0,1,2],\n \"texcoords\": [0,0,1,0.25],\n"
                                  " \"face_texcoords\": [0,1,0],\n \"fields\": {},\n"
                                  " \"face_fields\": {\"quality\": {\"dims\": 2, \"data\": [1.5,-2]}},\n"));
    jfree(parse_json(b.buf, b.len));
    free(b.buf);
    meshd_mesh_free(m);
}

static void test_strings_are_escaped(void **state)
{
    (void)state;
    static const struct { const char *in, *out; } cases[] = {
        {"plain", "\"plain\""},
        {"q\"b\\s/", "\"q\\\"b\\\\s/\""},
        {"\n\t\r\b\f\x01\x1f", "\"\\n\\t\\r\\b\\f\\u0001\\u001f\""},
        {"caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80", "\"caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80\""},
        {"bad \xff \xc3 \xed\xa0\x80 \xc0\xaf \xf4\x90\x80\x80 end",
         "\"bad \\ufffd \\ufffd \\ufffd\\ufffd\\ufffd \\ufffd\\ufffd \\ufffd\\ufffd\\ufffd\\ufffd end\""},
        {"", "\"\""},
    };
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        mem b;
        mem_open(&b);
        assert_int_equal(meshd_json_write_string(b.f, cases[i].in), 0);
        mem_close(&b);
        assert_string_equal(b.buf, cases[i].out);
        jv *v = parse_json(b.buf, b.len);
        assert_int_equal(v->type, J_STR);
        jfree(v);
        free(b.buf);
    }
    /* a long string goes through the small buffer in pieces */
    char *big = malloc(100001);
    assert_non_null(big);
    for (int i = 0; i < 100000; i++) big[i] = (char)(i % 50 == 0 ? '"' : 'a' + i % 26);
    big[100000] = 0;
    mem b;
    mem_open(&b);
    assert_int_equal(meshd_json_write_string(b.f, big), 0);
    mem_close(&b);
    jv *v = parse_json(b.buf, b.len);
    assert_string_equal(v->str, big);
    jfree(v);
    free(b.buf);
    free(big);
}

static void test_stats_keys_in_insertion_order(void **state)
{
    (void)state;
    meshd_stats *s = meshd_stats_create(NULL);
    assert_non_null(s);
    meshd_stats_set_num(s, "z", 1);
    meshd_stats_set_num(s, "a", -0.25);
    meshd_stats_set_str(s, "m", "x\"y");
    meshd_stats_set_num(s, "z", 2);   /* replaced in place */
    meshd_stats_set_num(s, "nan", NAN);
    mem b;
    mem_open(&b);
    assert_int_equal(meshd_json_write_stats(b.f, s, NULL), MESHD_OK);
    mem_close(&b);
    assert_string_equal(b.buf, "{\"z\": 2, \"a\": -0.25, \"m\": \"x\\\"y\", \"nan\": null}");
    free(b.buf);
    meshd_stats_free(s);
}

static void test_numbers_round_trip_and_are_valid_json(void **state)
{
    (void)state;
    const size_t nv = 5000;
    meshd_mesh *m = meshd_mesh_create(nv, 1, NULL);
    assert_non_null(m);
    uint64_t seed = 4242;
    for (size_t i = 0; i < 3 * nv; i++) {
        seed = seed * 6364136223846793005u + 1442695040888963407u;
        double x;
        uint64_t bits = seed;
        memcpy(&x, &bits, 8);
        if (i % 3 == 1) x = (double)(int64_t)(seed >> 20) * 1e-9;
        if (!isfinite(x)) x = 1e-300;
        m->positions[i] = x;
    }
    m->positions[0] = -0.0;
    m->positions[1] = 4.9406564584124654e-324;
    m->positions[2] = 1e21;
    m->faces[0] = 0;
    m->faces[1] = 1;
    m->faces[2] = 2;
    mem b;
    mem_open(&b);
    assert_int_equal(meshd_json_write(b.f, m, NULL, NULL), MESHD_OK);
    mem_close(&b);
    jv *v = parse_json(b.buf, b.len);
    const jv *verts = get(v, "vertices");
    assert_int_equal(verts->type, J_ARR);
    assert_int_equal(verts->n, 3 * nv);
    for (size_t i = 0; i < 3 * nv; i++) {
        assert_int_equal(verts->items[i]->type, J_NUM);
        uint64_t a, c;
        memcpy(&a, &verts->items[i]->num, 8);
        memcpy(&c, &m->positions[i], 8);
        if (a != c) fail_msg("vertex number %zu: %.17g read back as %.17g", i, m->positions[i],
                             verts->items[i]->num);
    }
    assert_near(get(v, "vertex_count")->num, (double)nv, 0);
    jfree(v);
    free(b.buf);
    meshd_mesh_free(m);
}

static void test_write_number_and_null(void **state)
{
    (void)state;
    static const struct { double x; const char *s; } cases[] = {
        {0.1, "0.1"}, {-0.0, "-0"}, {NAN, "null"}, {INFINITY, "null"}, {-INFINITY, "null"},
        {1e300, "1e300"}, {1.5e-7, "1.5e-7"}, {123, "123"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        mem b;
        mem_open(&b);
        assert_int_equal(meshd_json_write_number(b.f, cases[i].x), 0);
        mem_close(&b);
        assert_string_equal(b.buf, cases[i].s);
        jfree(parse_json(b.buf, b.len));
        free(b.buf);
    }
}

static void test_real_spot_is_valid_json(void **state)
{
    (void)state;
    meshd_mesh *m = read_shared_mesh("spot.obj");
    if (!m) return;
    meshd_run run;
    meshd_run_init(&run);
    mem b;
    mem_open(&b);
    assert_int_equal(meshd_json_write(b.f, m, NULL, &run), MESHD_OK);
    mem_close(&b);
    jv *v = parse_json(b.buf, b.len);
    assert_int_equal(get(v, "vertices")->n, 3 * 2930);
    assert_int_equal(get(v, "faces")->n, 3 * 5856);
    assert_int_equal(get(v, "texcoords")->n, 2 * m->texcoord_count);
    const jv *faces = get(v, "faces");
    for (size_t i = 0; i < faces->n; i++) assert_true(faces->items[i]->num == m->faces[i]);
    jfree(v);
    free(b.buf);
    meshd_mesh_free(m);
}

static void test_write_errors(void **state)
{
    (void)state;
    meshd_mesh *m = mesh_triangle();
    FILE *f = fopen("/dev/full", "w");
    if (f) {
        meshd_run run;
        meshd_run_init(&run);
        assert_int_equal(meshd_json_write(f, m, NULL, &run), MESHD_E_IO);
        fclose(f);
    }
    f = fopen("/dev/null", "w");
    assert_non_null(f);
    meshd_run run;
    meshd_run_init(&run);
    meshd_alloc_fail_at(0);
    meshd_status st = meshd_json_write(f, m, NULL, &run);
    meshd_alloc_fail_at(-1);
    assert_int_equal(st, MESHD_E_NOMEM);
    fclose(f);
    meshd_mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_small_mesh_matches_the_documented_form),
        cmocka_unit_test(test_null_stats_and_no_fields),
        cmocka_unit_test(test_texcoords_and_face_fields_are_written),
        cmocka_unit_test(test_strings_are_escaped),
        cmocka_unit_test(test_stats_keys_in_insertion_order),
        cmocka_unit_test(test_numbers_round_trip_and_are_valid_json),
        cmocka_unit_test(test_write_number_and_null),
        cmocka_unit_test(test_real_spot_is_valid_json),
        cmocka_unit_test(test_write_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
