/* json_io: the JSON mesh form (see json_io.h).
 *
 * Written through the shared buffered writer (outbuf.h; 32 KiB for a mesh, a small stack
 * buffer for a string, a number or stats), numbers with number.h's shortest round-trip
 * formatter (null when not finite), strings escaped per RFC 8259 with invalid UTF-8
 * replaced by U+FFFD so the output is always valid JSON. */
#include "io/json_io.h"

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "alloc.h"
#include "io/number.h"
#include "io/outbuf.h"

/* A JSON number: non-finite values (which JSON cannot carry) become null. */
static void put_number(meshd_outbuf *o, double x)
{
    if (!isfinite(x)) {
        meshd_outbuf_bytes(o, "null", 4);
        return;
    }
    meshd_outbuf_number(o, x);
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

static void put_string(meshd_outbuf *o, const char *s)
{
    static const char hex[] = "0123456789abcdef";
    const unsigned char *p = (const unsigned char *)s;
    meshd_outbuf_char(o, '"');
    while (*p) {
        unsigned c = *p;
        if (c >= 0x80) {
            size_t n = utf8_len(p);
            if (n) {
                meshd_outbuf_bytes(o, (const char *)p, n);
                p += n;
            } else {
                meshd_outbuf_str(o, "\\ufffd");
                p++;
            }
            continue;
        }
        p++;
        if (c == '"' || c == '\\') {
            char e[2] = {'\\', (char)c};
            meshd_outbuf_bytes(o, e, 2);
        } else if (c >= 0x20) {
            meshd_outbuf_char(o, (char)c);
        } else if (c == '\n') {
            meshd_outbuf_str(o, "\\n");
        } else if (c == '\t') {
            meshd_outbuf_str(o, "\\t");
        } else if (c == '\r') {
            meshd_outbuf_str(o, "\\r");
        } else if (c == '\b') {
            meshd_outbuf_str(o, "\\b");
        } else if (c == '\f') {
            meshd_outbuf_str(o, "\\f");
        } else {
            char e[6] = {'\\', 'u', '0', '0', hex[c >> 4], hex[c & 15]};
            meshd_outbuf_bytes(o, e, 6);
        }
    }
    meshd_outbuf_char(o, '"');
}

static void put_stats(meshd_outbuf *o, const meshd_stats *stats)
{
    meshd_outbuf_char(o, '{');
    for (size_t i = 0; stats && i < stats->count; i++) {
        const meshd_stat *s = &stats->items[i];
        if (i) meshd_outbuf_str(o, ", ");
        put_string(o, s->key);
        meshd_outbuf_str(o, ": ");
        if (s->text)
            put_string(o, s->text);
        else
            put_number(o, s->number);
    }
    meshd_outbuf_char(o, '}');
}

/* [x0,x1,...] of n doubles, polling run every element. */
static meshd_status put_doubles(meshd_outbuf *o, const double *x, size_t n, meshd_run *run)
{
    meshd_outbuf_char(o, '[');
    for (size_t i = 0; i < n; i++) {
        meshd_status st = meshd_run_poll(run, i, n);
        if (st != MESHD_OK) return st;
        if (i) meshd_outbuf_char(o, ',');
        put_number(o, x[i]);
    }
    meshd_outbuf_char(o, ']');
    return MESHD_OK;
}

static void put_ints(meshd_outbuf *o, const int32_t *x, size_t n)
{
    meshd_outbuf_char(o, '[');
    for (size_t i = 0; i < n; i++) {
        if (i) meshd_outbuf_char(o, ',');
        meshd_outbuf_int(o, x[i]);
    }
    meshd_outbuf_char(o, ']');
}

/* {"name": {"dims": d, "data": [...]}, ...} for fields of elems elements each. */
static meshd_status put_fields(meshd_outbuf *o, const meshd_fields *fs, size_t elems,
                               meshd_run *run)
{
    meshd_outbuf_char(o, '{');
    for (size_t i = 0; i < fs->count; i++) {
        const meshd_field *fd = &fs->items[i];
        if (i) meshd_outbuf_str(o, ",\n  ");
        put_string(o, fd->name);
        meshd_outbuf_str(o, ": {\"dims\": ");
        meshd_outbuf_int(o, fd->dims);
        meshd_outbuf_str(o, ", \"data\": ");
        meshd_status st = put_doubles(o, fd->data, elems * fd->dims, run);
        if (st != MESHD_OK) return st;
        meshd_outbuf_char(o, '}');
    }
    meshd_outbuf_char(o, '}');
    return MESHD_OK;
}

meshd_status meshd_json_write(FILE *f, const meshd_mesh *m, const meshd_stats *stats,
                              meshd_run *run)
{
    char *mem = meshd_malloc(MESHD_OUTBUF_SIZE);
    if (!mem) return meshd_fail(run, MESHD_E_NOMEM, "out of memory writing JSON");
    meshd_outbuf ob, *o = &ob;
    meshd_outbuf_init(o, f, mem, MESHD_OUTBUF_SIZE);
    meshd_status st;

    meshd_outbuf_str(o, "{\"vertex_count\": ");
    meshd_outbuf_int(o, (int64_t)m->vertex_count);
    meshd_outbuf_str(o, ", \"face_count\": ");
    meshd_outbuf_int(o, (int64_t)m->face_count);
    meshd_outbuf_str(o, ",\n \"vertices\": ");
    if ((st = put_doubles(o, m->positions, 3 * m->vertex_count, run)) != MESHD_OK) goto out;
    meshd_outbuf_str(o, ",\n \"faces\": ");
    put_ints(o, m->faces, 3 * m->face_count);
    if (m->texcoords && m->face_texcoords) {
        meshd_outbuf_str(o, ",\n \"texcoords\": ");
        if ((st = put_doubles(o, m->texcoords, 2 * m->texcoord_count, run)) != MESHD_OK) goto out;
        meshd_outbuf_str(o, ",\n \"face_texcoords\": ");
        put_ints(o, m->face_texcoords, 3 * m->face_count);
    }
    meshd_outbuf_str(o, ",\n \"fields\": ");
    if ((st = put_fields(o, &m->vertex_fields, m->vertex_count, run)) != MESHD_OK) goto out;
    if (m->face_fields.count) {
        meshd_outbuf_str(o, ",\n \"face_fields\": ");
        if ((st = put_fields(o, &m->face_fields, m->face_count, run)) != MESHD_OK) goto out;
    }
    meshd_outbuf_str(o, ",\n \"stats\": ");
    put_stats(o, stats);
    meshd_outbuf_str(o, "}\n");
out:
    if (st == MESHD_OK) {
        int err = meshd_outbuf_end(o);
        if (err) st = meshd_fail(run, MESHD_E_IO, "error writing JSON: %s", strerror(err));
    } else {
        meshd_outbuf_flush(o);   /* canceled: what is buffered still goes out */
    }
    meshd_free(mem);
    return st;
}

meshd_status meshd_json_write_stats(FILE *f, const meshd_stats *stats, meshd_run *run)
{
    char mem[1024];
    meshd_outbuf ob;
    meshd_outbuf_init(&ob, f, mem, sizeof mem);
    put_stats(&ob, stats);
    meshd_outbuf_flush(&ob);   /* no fflush: the caller goes on writing to f */
    if (ob.error) return meshd_fail(run, MESHD_E_IO, "error writing JSON: %s", strerror(ob.error));
    return MESHD_OK;
}

int meshd_json_write_string(FILE *f, const char *s)
{
    char mem[256];
    meshd_outbuf ob;
    meshd_outbuf_init(&ob, f, mem, sizeof mem);
    put_string(&ob, s);
    meshd_outbuf_flush(&ob);
    return ob.error ? -1 : 0;
}

int meshd_json_write_number(FILE *f, double x)
{
    char mem[MESHD_NUMBER_BUF];
    meshd_outbuf ob;
    meshd_outbuf_init(&ob, f, mem, sizeof mem);
    put_number(&ob, x);
    meshd_outbuf_flush(&ob);
    return ob.error ? -1 : 0;
}
