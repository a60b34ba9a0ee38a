/* ply: binary little-endian PLY writer (see ply.h).
 *
 * Layout written:
 *   ply / format binary_little_endian 1.0 / comment meshd
 *   element vertex V: double x y z, then per vertex field float properties
 *     ("normal" of 3 dims as nx ny nz, dims 1 as <name>, else <name>_0 .. <name>_{d-1})
 *   element face F: list uchar int vertex_indices, then, when the mesh has per-corner
 *     texture coordinates, list uchar float texcoord (u0 v0 u1 v1 u2 v2, MeshLab's wedge
 *     texcoords), then per face field float properties named like the vertex ones.
 *   end_header
 * Property names keep [A-Za-z0-9_] and turn every other byte into '_'. Values are written
 * byte by byte in little-endian order, so the output is the same on any host. */
#include "ply.h"

#include <errno.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "alloc.h"

typedef struct outbuf {
    FILE *f;
    size_t n;
    bool err;
    unsigned char b[1 << 15];
} outbuf;

static void ob_flush(outbuf *o)
{
    if (o->n && !o->err && fwrite(o->b, 1, o->n, o->f) != o->n) o->err = true;
    o->n = 0;
}

static inline unsigned char *ob_room(outbuf *o, size_t need)
{
    if (o->n + need > sizeof o->b) ob_flush(o);
    return o->b + o->n;
}

static void ob_bytes(outbuf *o, const void *p, size_t n)
{
    while (n > 0) {
        size_t k = sizeof o->b - o->n;
        if (k == 0) {
            ob_flush(o);
            k = sizeof o->b;
        }
        if (k > n) k = n;
        memcpy(o->b + o->n, p, k);
        o->n += k;
        p = (const unsigned char *)p + k;
        n -= k;
    }
}

static void ob_str(outbuf *o, const char *s)
{
    ob_bytes(o, s, strlen(s));
}

static inline void put_u32(outbuf *o, uint32_t u)
{
    unsigned char *p = ob_room(o, 4);
    p[0] = (unsigned char)u;
    p[1] = (unsigned char)(u >> 8);
    p[2] = (unsigned char)(u >> 16);
    p[3] = (unsigned char)(u >> 24);
    o->n += 4;
}

static inline void put_u64(outbuf *o, uint64_t u)
{
    unsigned char *p = ob_room(o, 8);
    for (int i = 0; i < 8; i++) p[i] = (unsigned char)(u >> (8 * i));
    o->n += 8;
}

static inline void put_f64(outbuf *o, double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    put_u64(o, u);
}

static inline void put_f32(outbuf *o, double x)
{
    float f = (float)x;
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    put_u32(o, u);
}

static void ob_uint(outbuf *o, uint64_t u)
{
    char t[24];
    int n = 0;
    do t[n++] = (char)('0' + u % 10); while ((u /= 10) != 0);
    while (n) ob_bytes(o, &t[--n], 1);
}

/* A property name: the field name with bytes outside [A-Za-z0-9_] turned into '_'. */
static void ob_name(outbuf *o, const char *name)
{
    if (!*name) ob_str(o, "_");
    for (const char *c = name; *c; c++) {
        char ch = *c;
        bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                  ch == '_';
        ob_bytes(o, ok ? &ch : "_", 1);
    }
}

/* The header lines of one field's float properties. */
static void field_properties(outbuf *o, const meshd_field *fd, bool vertex)
{
    if (vertex && fd->dims == 3 && strcmp(fd->name, "normal") == 0) {
        ob_str(o, "property float nx\nproperty float ny\nproperty float nz\n");
        return;
    }
    for (uint32_t d = 0; d < fd->dims; d++) {
        ob_str(o, "property float ");
        ob_name(o, fd->name);
        if (fd->dims > 1) {
            ob_str(o, "_");
            ob_uint(o, d);
        }
        ob_str(o, "\n");
    }
}

meshd_status meshd_ply_write(FILE *f, const meshd_mesh *m, meshd_run *run)
{
    outbuf *o = meshd_malloc(sizeof *o);   /* 32 KiB: not on a worker thread's stack */
    if (!o) return meshd_fail(run, MESHD_E_NOMEM, "out of memory writing PLY");
    o->f = f;
    o->n = 0;
    o->err = false;
    meshd_status st = MESHD_OK;
    const meshd_fields *vf = &m->vertex_fields, *ff = &m->face_fields;
    bool tex = m->texcoords && m->face_texcoords;
    size_t total = m->vertex_count + m->face_count;

    ob_str(o, "ply\nformat binary_little_endian 1.0\ncomment meshd\nelement vertex ");
    ob_uint(o, m->vertex_count);
    ob_str(o, "\nproperty double x\nproperty double y\nproperty double z\n");
    for (size_t i = 0; i < vf->count; i++) field_properties(o, &vf->items[i], true);
    ob_str(o, "element face ");
    ob_uint(o, m->face_count);
    ob_str(o, "\nproperty list uchar int vertex_indices\n");
    if (tex) ob_str(o, "property list uchar float texcoord\n");
    for (size_t i = 0; i < ff->count; i++) field_properties(o, &ff->items[i], false);
    ob_str(o, "end_header\n");

    for (size_t v = 0; v < m->vertex_count; v++) {
        if ((st = meshd_run_poll(run, v, total)) != MESHD_OK) goto out;
        for (int k = 0; k < 3; k++) put_f64(o, m->positions[3 * v + k]);
        for (size_t i = 0; i < vf->count; i++) {
            const meshd_field *fd = &vf->items[i];
            const double *x = fd->data + (size_t)fd->dims * v;
            for (uint32_t d = 0; d < fd->dims; d++) put_f32(o, x[d]);
        }
    }
    for (size_t fi = 0; fi < m->face_count; fi++) {
        if ((st = meshd_run_poll(run, m->vertex_count + fi, total)) != MESHD_OK) goto out;
        *ob_room(o, 1) = 3;
        o->n++;
        for (int k = 0; k < 3; k++) put_u32(o, (uint32_t)m->faces[3 * fi + k]);
        if (tex) {
            *ob_room(o, 1) = 6;
            o->n++;
            for (int k = 0; k < 3; k++) {
                const double *t = m->texcoords + 2 * (size_t)m->face_texcoords[3 * fi + k];
                put_f32(o, t[0]);
                put_f32(o, t[1]);
            }
        }
        for (size_t i = 0; i < ff->count; i++) {
            const meshd_field *fd = &ff->items[i];
            const double *x = fd->data + (size_t)fd->dims * fi;
            for (uint32_t d = 0; d < fd->dims; d++) put_f32(o, x[d]);
        }
    }
    ob_flush(o);
    if (o->err || fflush(f) != 0 || ferror(f))
        st = meshd_fail(run, MESHD_E_IO, "error writing PLY: %s", strerror(errno));
out:
    meshd_free(o);
    return st;
}
