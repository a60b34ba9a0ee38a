/* json_io: the JSON mesh form (see json_io.h).
 *
 * Written through an own buffer (32 KiB for a mesh), numbers with number.c's
 * shortest round-trip formatter, strings escaped per RFC 8259 with invalid UTF-8 replaced
 * by U+FFFD so the output is always valid JSON. */
#include "io/json_io.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "alloc.h"
#include "io/number.h"

#define MESH_BUF ((size_t)1 << 15)

typedef struct outbuf {
    FILE *f;
    char *b;
    size_t cap, n;
    bool err;
} outbuf;

static void ob_flush(outbuf *o)
{
    if (o->n && !o->err && fwrite(o->b, 1, o->n, o->f) != o->n) o->err = true;
    o->n = 0;
}

/* Room for need bytes (need <= cap). */
static inline char *ob_room(outbuf *o, size_t need)
{
    if (o->n + need > o->cap) ob_flush(o);
    return o->b + o->n;
}

static void ob_bytes(outbuf *o, const char *p, size_t n)
{
    while (n > 0) {
        if (o->n == o->cap) ob_flush(o);
        size_t k = o->cap - o->n;
        if (k > n) k = n;
        memcpy(o->b + o->n, p, k);
        o->n += k;
        p += k;
        n -= k;
    }
}

static void ob_str(outbuf *o, const char *s)
{
    ob_bytes(o, s, strlen(s));
}

static inline void ob_char(outbuf *o, char c)
{
    *ob_room(o, 1) = c;
    o->n++;
}

static void ob_number(outbuf *o, double x)
{
    if (!isfinite(x)) {
        ob_bytes(o, "null", 4);
        return;
    }
    o->n += meshd_number_format(ob_room(o, MESHD_NUMBER_BUF), x);
}

static void ob_int(outbuf *o, int64_t v)
{
    char t[24];
    int n = 0;
    uint64_t u = v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v;
    do t[n++] = (char)('0' + u % 10); while ((u /= 10) != 0);
    if (v < 0) t[n++] = '-';
    char *p = ob_room(o, (size_t)n);
    for (int i = 0; i < n; i++) p[i] = t[n - 1 - i];
    o->n += (size_t)n;
}

/* Length of the valid UTF-8 sequence at p (RFC 3629: no overlongs, no surrogates, at most
 * U+10FFFF), 0 when it is not one. */
static size_t utf8_len(const unsigned char *p)
{
    unsigned c = p[0];
    unsigned lo = 0x80, hi = 0xbf;
    size_t n;
    if (c >= 0xc2 && c <= 0xdf) {
        n = 2;
    } else if (c >= 0xe0 && c <= 0xef) {
        n = 3;
        if (c == 0xe0) lo = 0xa0;
        if (c == 0xed) hi = 0x9f;
    } else if (c >= 0xf0 && c <= 0xf4) {
        n = 4;
        if (c == 0xf0) lo = 0x90;
        if (c == 0xf4) hi = 0x8f;
    } else {
        return 0;
    }
    if (p[1] < lo || p[1] > hi) return 0;
    for (size_t i = 2; i < n; i++)
        if (p[i] < 0x80 || p[i] > 0xbf) return 0;
    return n;
}

static void ob_string(outbuf *o, const char *s)
{
    static const char hex[] = "0123456789abcdef";
    const unsigned char *p = (const unsigned char *)s;
    ob_char(o, '"');
    while (*p) {
        unsigned c = *p;
        if (c >= 0x80) {
            size_t n = utf8_len(p);
            if (n) {
                ob_bytes(o, (const char *)p, n);
                p += n;
            } else {
                ob_str(o, "\\ufffd");
                p++;
            }
            continue;
        }
        p++;
        if (c == '"' || c == '\\') {
            char e[2] = {'\\', (char)c};
            ob_bytes(o, e, 2);
        } else if (c >= 0x20) {
            ob_char(o, (char)c);
        } else if (c == '\n') {
            ob_str(o, "\\n");
        } else if (c == '\t') {
            ob_str(o, "\\t");
        } else if (c == '\r') {
            ob_str(o, "\\r");
        } else if (c == '\b') {
            ob_str(o, "\\b");
        } else if (c == '\f') {
            ob_str(o, "\\f");
        } else {
            char e[6] = {'\\', 'u', '0', '0', hex[c >> 4], hex[c & 15]};
            ob_bytes(o, e, 6);
        }
    }
    ob_char(o, '"');
}

static void ob_stats(outbuf *o, const meshd_stats *stats)
{
    ob_char(o, '{');
    for (size_t i = 0; stats && i < stats->count; i++) {
        const meshd_stat *s = &stats->items[i];
        if (i) ob_str(o, ", ");
        ob_string(o, s->key);
        ob_str(o, ": ");
        if (s->text)
            ob_string(o, s->text);
        else
            ob_number(o, s->number);
    }
    ob_char(o, '}');
}

/* [x0,x1,...] of n doubles, polling run every element. */
static meshd_status ob_doubles(outbuf *o, const double *x, size_t n, meshd_run *run)
{
    ob_char(o, '[');
    for (size_t i = 0; i < n; i++) {
        meshd_status st = meshd_run_poll(run, i, n);
        if (st != MESHD_OK) return st;
        if (i) ob_char(o, ',');
        ob_number(o, x[i]);
    }
    ob_char(o, ']');
    return MESHD_OK;
}

static void ob_ints(outbuf *o, const int32_t *x, size_t n)
{
    ob_char(o, '[');
    for (size_t i = 0; i < n; i++) {
        if (i) ob_char(o, ',');
        ob_int(o, x[i]);
    }
    ob_char(o, ']');
}

/* {"name": {"dims": d, "data": [...]}, ...} for fields of elems elements each. */
static meshd_status ob_fields(outbuf *o, const meshd_fields *fs, size_t elems, meshd_run *run)
{
    ob_char(o, '{');
    for (size_t i = 0; i < fs->count; i++) {
        const meshd_field *fd = &fs->items[i];
        if (i) ob_str(o, ",\n  ");
        ob_string(o, fd->name);
        ob_str(o, ": {\"dims\": ");
        ob_int(o, fd->dims);
        ob_str(o, ", \"data\": ");
        meshd_status st = ob_doubles(o, fd->data, elems * fd->dims, run);
        if (st != MESHD_OK) return st;
        ob_char(o, '}');
    }
    ob_char(o, '}');
    return MESHD_OK;
}

static meshd_status finish(outbuf *o, meshd_status st, meshd_run *run)
{
    ob_flush(o);
    if (st == MESHD_OK && o->err)
        st = meshd_fail(run, MESHD_E_IO, "error writing JSON: %s", strerror(errno));
    return st;
}

meshd_status meshd_json_write(FILE *f, const meshd_mesh *m, const meshd_stats *stats,
                              meshd_run *run)
{
    char *mem = meshd_malloc(MESH_BUF);
    if (!mem) return meshd_fail(run, MESHD_E_NOMEM, "out of memory writing JSON");
    outbuf ob = {.f = f, .b = mem, .cap = MESH_BUF}, *o = &ob;
    meshd_status st;

    ob_str(o, "{\"vertex_count\": ");
    ob_int(o, (int64_t)m->vertex_count);
    ob_str(o, ", \"face_count\": ");
    ob_int(o, (int64_t)m->face_count);
    ob_str(o, ",\n \"vertices\": ");
    if ((st = ob_doubles(o, m->positions, 3 * m->vertex_count, run)) != MESHD_OK) goto out;
    ob_str(o, ",\n \"faces\": ");
    ob_ints(o, m->faces, 3 * m->face_count);
    if (m->texcoords && m->face_texcoords) {
        ob_str(o, ",\n \"texcoords\": ");
        if ((st = ob_doubles(o, m->texcoords, 2 * m->texcoord_count, run)) != MESHD_OK) goto out;
        ob_str(o, ",\n \"face_texcoords\": ");
        ob_ints(o, m->face_texcoords, 3 * m->face_count);
    }
    ob_str(o, ",\n \"fields\": ");
    if ((st = ob_fields(o, &m->vertex_fields, m->vertex_count, run)) != MESHD_OK) goto out;
    if (m->face_fields.count) {
        ob_str(o, ",\n \"face_fields\": ");
        if ((st = ob_fields(o, &m->face_fields, m->face_count, run)) != MESHD_OK) goto out;
    }
    ob_str(o, ",\n \"stats\": ");
    ob_stats(o, stats);
    ob_str(o, "}\n");
out:
    st = finish(o, st, run);
    if (st == MESHD_OK && (fflush(f) != 0 || ferror(f)))
        st = meshd_fail(run, MESHD_E_IO, "error writing JSON: %s", strerror(errno));
    meshd_free(mem);
    return st;
}

meshd_status meshd_json_write_stats(FILE *f, const meshd_stats *stats, meshd_run *run)
{
    char mem[1024];
    outbuf ob = {.f = f, .b = mem, .cap = sizeof mem};
    ob_stats(&ob, stats);
    return finish(&ob, MESHD_OK, run);
}

int meshd_json_write_string(FILE *f, const char *s)
{
    char mem[256];
    outbuf ob = {.f = f, .b = mem, .cap = sizeof mem};
    ob_string(&ob, s);
    ob_flush(&ob);
    return ob.err ? -1 : 0;
}

int meshd_json_write_number(FILE *f, double x)
{
    char mem[MESHD_NUMBER_BUF];
    outbuf ob = {.f = f, .b = mem, .cap = sizeof mem};
    ob_number(&ob, x);
    ob_flush(&ob);
    return ob.err ? -1 : 0;
}
