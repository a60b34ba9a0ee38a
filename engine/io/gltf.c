/* gltf: the glTF 2.0 writer (see gltf.h).
 *
 * Two passes over the mesh: the first measures every attribute (min/max, which the JSON
 * declares before the binary data, and the values glTF cannot hold), the second streams
 * the binary buffer through outbuf.h, raw after the GLB chunk header or base64 inside the
 * .gltf's data: URI. The JSON itself is small and built in memory first (GLB needs its
 * length up front). */
#include "io/gltf.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "io/draco.h"
#include "io/json_io.h"
#include "io/outbuf.h"
#include "io/points.h"
#include "version.h"

#define MAX_ATTRS 512
#define DRACO_EXT "KHR_draco_mesh_compression"

enum source { S_POSITION, S_NORMAL, S_TEXCOORD, S_UV_FIELD, S_FIELD };

typedef struct attr {
    char semantic[96];
    enum source source;
    const meshd_field *field; /* S_NORMAL, S_UV_FIELD, S_FIELD */
    uint32_t comp, ncomp;     /* the components [comp, comp + ncomp) of the field */
    float min[4], max[4];
    size_t nonfinite;
    size_t offset;            /* in the binary buffer */
} attr;

typedef struct gltf {
    const meshd_mesh *m;
    meshd_points pts;       /* glTF's vertices */
    size_t npoints;         /* pts.count */
    attr a[MAX_ATTRS];
    size_t nattrs;
    /* KHR_draco_mesh_compression: the primitive's Draco bytes (NULL: plain accessors) and
     * the counts a decoder sees */
    unsigned char *drc;
    size_t drc_size, drc_points, drc_faces;
} gltf;

static size_t vertex_of(const gltf *g, size_t p)
{
    return meshd_points_vertex(&g->pts, p);
}

/* ---- the attributes ---- */

static bool normals_have_length(const meshd_field *f, size_t nv)
{
    for (size_t v = 0; v < nv; v++) {
        const double *n = f->data + 3 * v;
        double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (!(l > 1e-12) || !isfinite(l)) return false;
    }
    return true;
}

/* The value glTF gets for component k of point p (before the float32 check). */
static double value(const gltf *g, const attr *a, size_t p, uint32_t k)
{
    const meshd_mesh *m = g->m;
    size_t v = vertex_of(g, p);
    switch (a->source) {
    case S_POSITION: return m->positions[3 * v + k];
    case S_NORMAL: {
        const double *n = a->field->data + 3 * v;
        return n[k] / sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    }
    case S_TEXCOORD: {
        double t = m->texcoords[2 * (size_t)g->pts.texcoord[p] + k];
        return k == 1 ? 1 - t : t;
    }
    case S_UV_FIELD: {
        double t = a->field->data[2 * v + k];
        return k == 1 ? 1 - t : t;
    }
    case S_FIELD: break;
    }
    return a->field->data[(size_t)a->field->dims * v + a->comp + k];
}

/* value() as the float written: a value float cannot hold is 0 (counted in pass 1). */
static float stored(const gltf *g, const attr *a, size_t p, uint32_t k, bool *bad)
{
    double x = value(g, a, p, k);
    *bad = !(fabs(x) <= FLT_MAX);
    return *bad ? 0.0f : (float)x;
}

static bool semantic_taken(const gltf *g, const char *semantic)
{
    for (size_t i = 0; i < g->nattrs; i++)
        if (strcmp(g->a[i].semantic, semantic) == 0) return true;
    return false;
}

/* "_" + the name upper-cased, bytes outside [A-Z0-9_] as '_', unique among the attributes. */
static void custom_semantic(gltf *g, attr *a, const char *name, int component)
{
    size_t n = 0;
    a->semantic[n++] = '_';
    for (const char *c = name; *c && n < 64; c++) {
        char ch = *c >= 'a' && *c <= 'z' ? (char)(*c - 32) : *c;
        a->semantic[n++] = (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ? ch : '_';
    }
    a->semantic[n] = 0;
    if (component >= 0) snprintf(a->semantic + n, sizeof a->semantic - n, "_%d", component);
    char base[96];
    memcpy(base, a->semantic, sizeof base);
    for (int dup = 2; semantic_taken(g, a->semantic); dup++) /* "a b" and "a_b": both _A_B */
        snprintf(a->semantic, sizeof a->semantic, "%.80s_%d", base, dup);
}

static attr *add(gltf *g, enum source s, const char *semantic, const meshd_field *f, uint32_t comp,
                 uint32_t ncomp)
{
    if (g->nattrs == MAX_ATTRS) return NULL;
    attr *a = &g->a[g->nattrs];
    memset(a, 0, sizeof *a);
    a->source = s;
    a->field = f;
    a->comp = comp;
    a->ncomp = ncomp;
    if (semantic) snprintf(a->semantic, sizeof a->semantic, "%s", semantic);
    else custom_semantic(g, a, f->name, ncomp == 1 && f->dims > 4 ? (int)comp : -1);
    g->nattrs++;
    return a;
}

static meshd_status plan(gltf *g, meshd_run *run)
{
    const meshd_mesh *m = g->m;
    add(g, S_POSITION, "POSITION", NULL, 0, 3);
    const meshd_field *normal = meshd_mesh_field(m, false, "normal");
    bool as_normal = normal && normal->dims == 3 && normals_have_length(normal, m->vertex_count);
    if (as_normal) add(g, S_NORMAL, "NORMAL", normal, 0, 3);
    const meshd_field *uv = meshd_mesh_field(m, false, "uv");
    bool tc = m->texcoords && m->face_texcoords;
    bool uv_as_texcoord = !tc && uv && uv->dims == 2;
    if (tc) add(g, S_TEXCOORD, "TEXCOORD_0", NULL, 0, 2);
    if (uv_as_texcoord) add(g, S_UV_FIELD, "TEXCOORD_0", uv, 0, 2);
    for (size_t i = 0; i < m->vertex_fields.count; i++) {
        const meshd_field *f = &m->vertex_fields.items[i];
        if ((f == normal && as_normal) || (f == uv && uv_as_texcoord)) continue;
        for (uint32_t c = 0; c < f->dims; c += f->dims > 4 ? 1 : f->dims)
            if (!add(g, S_FIELD, NULL, f, c, f->dims > 4 ? 1 : f->dims))
                return meshd_fail(run, MESHD_E_INPUT, "glTF: more than %d attributes", MAX_ATTRS);
    }
    return MESHD_OK;
}

/* Pass 1: min, max and the values float cannot hold; offsets in the buffer. */
static meshd_status measure(gltf *g, size_t *total, meshd_run *run)
{
    size_t off = 3 * g->m->face_count * sizeof(uint32_t);
    meshd_status st;
    for (size_t i = 0; i < g->nattrs; i++) {
        attr *a = &g->a[i];
        for (uint32_t k = 0; k < a->ncomp; k++) a->min[k] = FLT_MAX, a->max[k] = -FLT_MAX;
        for (size_t p = 0; p < g->npoints; p++) {
            if ((p & 0xffff) == 0 && (st = meshd_run_poll(run, i * g->npoints + p, 2 * g->nattrs * g->npoints)))
                return st;
            for (uint32_t k = 0; k < a->ncomp; k++) {
                bool bad;
                float x = stored(g, a, p, k, &bad);
                a->nonfinite += bad;
                if (x < a->min[k]) a->min[k] = x;
                if (x > a->max[k]) a->max[k] = x;
            }
        }
        if (a->source == S_POSITION && a->nonfinite)
            return meshd_fail(run, MESHD_E_INPUT, "glTF: %zu vertex coordinates are not finite in float32",
                              a->nonfinite);
        a->offset = off;
        off += g->npoints * a->ncomp * sizeof(float);
    }
    *total = off;
    return MESHD_OK;
}

/* ---- the JSON ---- */

static const char *const type_of[] = {"", "SCALAR", "VEC2", "VEC3", "VEC4"};

static void floats(FILE *j, const float *x, uint32_t n)
{
    fputc('[', j);
    for (uint32_t k = 0; k < n; k++) fprintf(j, "%s%.17g", k ? "," : "", (double)x[k]);
    fputc(']', j);
}

/* The document; for .gltf without the closing of buffers[0] (the data: URI follows). */
static char *json_text(const gltf *g, size_t total, bool binary, size_t *len)
{
    char *text = NULL;
    FILE *j = open_memstream(&text, len);
    if (!j) return NULL;
    const meshd_mesh *m = g->m;
    fprintf(j, "{\"asset\":{\"version\":\"2.0\",\"generator\":\"meshd %s\"},", MESHD_VERSION);
    fprintf(j, "\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],");
    if (g->drc) fprintf(j, "\"extensionsUsed\":[\"%s\"],\"extensionsRequired\":[\"%s\"],", DRACO_EXT, DRACO_EXT);
    fprintf(j, "\"meshes\":[{\"primitives\":[{\"attributes\":{");
    for (size_t i = 0; i < g->nattrs; i++) fprintf(j, "%s\"%s\":%zu", i ? "," : "", g->a[i].semantic, i + 1);
    fprintf(j, "},\"indices\":0,\"mode\":4");
    if (g->drc) { /* the Draco attribute of each semantic: unique id i (meshd_draco_encode_points) */
        fprintf(j, ",\"extensions\":{\"%s\":{\"bufferView\":0,\"attributes\":{", DRACO_EXT);
        for (size_t i = 0; i < g->nattrs; i++) fprintf(j, "%s\"%s\":%zu", i ? "," : "", g->a[i].semantic, i);
        fprintf(j, "}}}");
    }
    fprintf(j, "}],\"extras\":{\"fields\":[");
    /* one entry per field, with the attributes that carry it */
    bool first = true;
    for (size_t i = 0; i < m->vertex_fields.count; i++) {
        const meshd_field *f = &m->vertex_fields.items[i];
        fprintf(j, "%s{\"name\":", first ? "" : ",");
        first = false;
        meshd_json_write_string(j, f->name);
        size_t nonfinite = 0, n = 0;
        fprintf(j, ",\"dims\":%u,\"attributes\":[", f->dims);
        for (size_t a = 0; a < g->nattrs; a++)
            if (g->a[a].field == f) {
                fprintf(j, "%s\"%s\"", n++ ? "," : "", g->a[a].semantic);
                nonfinite += g->a[a].nonfinite;
            }
        fprintf(j, "],\"min\":[");
        for (int pass = 0; pass < 2; pass++) {
            if (pass) fprintf(j, "],\"max\":[");
            size_t c = 0;
            for (size_t a = 0; a < g->nattrs; a++)
                if (g->a[a].field == f)
                    for (uint32_t k = 0; k < g->a[a].ncomp; k++)
                        fprintf(j, "%s%.17g", c++ ? "," : "", (double)(pass ? g->a[a].max[k] : g->a[a].min[k]));
        }
        fprintf(j, "],\"nonfinite\":%zu}", nonfinite);
    }
    fprintf(j, "],\"texcoord_origin\":\"top-left: v is 1 - v of the mesh's texture coordinates\"}}],");
    /* with Draco the accessors have no bufferView: their data is the decoded primitive's */
    const char *view = g->drc ? "" : "\"bufferView\":0,";
    fprintf(j, "\"accessors\":[{%s\"componentType\":5125,\"count\":%zu,\"type\":\"SCALAR\"}", view,
            3 * (g->drc ? g->drc_faces : m->face_count));
    for (size_t i = 0; i < g->nattrs; i++) {
        const attr *a = &g->a[i];
        fputs(",{", j);
        if (!g->drc) fprintf(j, "\"bufferView\":%zu,", i + 1);
        fprintf(j, "\"componentType\":5126,\"count\":%zu,\"type\":\"%s\",\"min\":",
                g->drc ? g->drc_points : g->npoints, type_of[a->ncomp]);
        floats(j, a->min, a->ncomp);
        fprintf(j, ",\"max\":");
        floats(j, a->max, a->ncomp);
        fputc('}', j);
    }
    if (g->drc) {
        fprintf(j, "],\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":%zu}", g->drc_size);
    } else {
        fprintf(j, "],\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":%zu,\"target\":34963}",
                3 * m->face_count * sizeof(uint32_t));
        for (size_t i = 0; i < g->nattrs; i++)
            fprintf(j, ",{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu,\"target\":34962}", g->a[i].offset,
                    g->npoints * g->a[i].ncomp * sizeof(float));
    }
    fprintf(j, "],\"buffers\":[{\"byteLength\":%zu", total);
    if (binary) fprintf(j, "}]}");
    else fprintf(j, ",\"uri\":\"data:application/octet-stream;base64,");
    if (fclose(j)) {
        free(text);
        return NULL;
    }
    return text;
}

/* ---- the binary buffer: raw, or base64 ---- */

typedef struct sink {
    meshd_outbuf *o;
    bool base64;
    unsigned char pend[3];
    int npend;
} sink;

static void b64_group(meshd_outbuf *o, const unsigned char *b, int n)
{
    static const char A[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    uint32_t v = (uint32_t)b[0] << 16 | (n > 1 ? (uint32_t)b[1] << 8 : 0) | (n > 2 ? b[2] : 0);
    char *p = meshd_outbuf_room(o, 4);
    p[0] = A[v >> 18 & 63];
    p[1] = A[v >> 12 & 63];
    p[2] = n > 1 ? A[v >> 6 & 63] : '=';
    p[3] = n > 2 ? A[v & 63] : '=';
    o->n += 4;
}


static void sink_end(sink *s)
{
    if (s->base64 && s->npend) b64_group(s->o, s->pend, s->npend);
    s->npend = 0;
}

static void sink_bytes(sink *s, const unsigned char *b, size_t n)
{
    if (!s->base64) {
        meshd_outbuf_bytes(s->o, b, n);
        return;
    }
    for (size_t i = 0; i < n; i++) {
        s->pend[s->npend++] = b[i];
        if (s->npend == 3) {
            b64_group(s->o, s->pend, 3);
            s->npend = 0;
        }
    }
}

static void sink_u32(sink *s, uint32_t u)
{
    unsigned char b[4] = {(unsigned char)u, (unsigned char)(u >> 8), (unsigned char)(u >> 16),
                          (unsigned char)(u >> 24)};
    sink_bytes(s, b, 4);
}

static meshd_status stream(const gltf *g, sink *s, meshd_run *run)
{
    const meshd_mesh *m = g->m;
    if (g->drc) {
        sink_bytes(s, g->drc, g->drc_size);
        sink_end(s);
        return MESHD_OK;
    }
    for (size_t c = 0; c < 3 * m->face_count; c++) sink_u32(s, meshd_points_corner(&g->pts, m, c));
    meshd_status st;
    for (size_t i = 0; i < g->nattrs; i++)
        for (size_t p = 0; p < g->npoints; p++) {
            if ((p & 0xffff) == 0 &&
                (st = meshd_run_poll(run, (g->nattrs + i) * g->npoints + p, 2 * g->nattrs * g->npoints)))
                return st;
            for (uint32_t k = 0; k < g->a[i].ncomp; k++) {
                bool bad;
                float x = stored(g, &g->a[i], p, k, &bad);
                uint32_t u;
                memcpy(&u, &x, sizeof u);
                sink_u32(s, u);
            }
        }
    sink_end(s);
    return MESHD_OK;
}

/* The primitive through Draco (KHR_draco_mesh_compression): the attributes as written,
 * encoded; the accessors then declare the decoded counts and ranges. */
static meshd_status compress(gltf *g, const meshd_draco_options *o, size_t *total, meshd_run *run)
{
    meshd_draco_point_attribute *da = meshd_calloc(g->nattrs, sizeof *da);
    float **values = meshd_calloc(g->nattrs, sizeof *values);
    meshd_status st = da && values ? MESHD_OK : meshd_fail(run, MESHD_E_NOMEM, "out of memory writing glTF");
    static const char *const draco_type[] = {[S_POSITION] = "POSITION", [S_NORMAL] = "NORMAL",
                                             [S_TEXCOORD] = "TEX_COORD", [S_UV_FIELD] = "TEX_COORD",
                                             [S_FIELD] = "GENERIC"};
    for (size_t i = 0; !st && i < g->nattrs; i++) {
        const attr *a = &g->a[i];
        if (!(values[i] = meshd_malloc_array(g->npoints, a->ncomp * sizeof(float)))) {
            st = meshd_fail(run, MESHD_E_NOMEM, "out of memory writing glTF");
            break;
        }
        for (size_t p = 0; p < g->npoints; p++)
            for (uint32_t k = 0; k < a->ncomp; k++) {
                bool bad;
                values[i][p * a->ncomp + k] = stored(g, a, p, k, &bad);
            }
        da[i] = (meshd_draco_point_attribute){.type = draco_type[a->source], .dims = a->ncomp, .values = values[i]};
    }
    const uint32_t *corners = g->pts.corner ? g->pts.corner : (const uint32_t *)g->m->faces;
    if (!st)
        st = meshd_draco_encode_points(g->npoints, corners, g->m->face_count, da, g->nattrs, o, &g->drc,
                                       &g->drc_size, &g->drc_points, &g->drc_faces, run);
    for (size_t i = 0; !st && i < g->nattrs; i++) {
        memcpy(g->a[i].min, da[i].min, sizeof da[i].min);
        memcpy(g->a[i].max, da[i].max, sizeof da[i].max);
    }
    *total = g->drc_size;
    for (size_t i = 0; values && i < g->nattrs; i++) meshd_free(values[i]);
    meshd_free(values);
    meshd_free(da);
    return st;
}

meshd_status meshd_gltf_write(FILE *f, const meshd_mesh *m, bool binary, const meshd_draco_options *draco,
                              meshd_run *run)
{
    if (m->face_count == 0) return meshd_fail(run, MESHD_E_INPUT, "glTF: the mesh has no faces");
    gltf *g = meshd_calloc(1, sizeof *g);
    char *mem = meshd_malloc(MESHD_OUTBUF_SIZE);
    char *json = NULL;
    meshd_status st = g && mem ? MESHD_OK : meshd_fail(run, MESHD_E_NOMEM, "out of memory writing glTF");
    if (g) g->m = m;
    size_t total = 0, jlen = 0;
    if (!st && !(st = meshd_points_make(m, &g->pts, run))) g->npoints = g->pts.count;
    if (!st) st = plan(g, run);
    if (!st) st = measure(g, &total, run);
    if (!st && draco) st = compress(g, draco, &total, run);
    if (!st && !(json = json_text(g, total, binary, &jlen)))
        st = meshd_fail(run, MESHD_E_NOMEM, "out of memory for the glTF JSON");
    size_t jpad = (4 - jlen % 4) % 4, bpad = (4 - total % 4) % 4;
    if (!st && binary && 12 + 8 + jlen + jpad + 8 + total + bpad > UINT32_MAX)
        st = meshd_fail(run, MESHD_E_INPUT, "glTF: %zu bytes do not fit a GLB (4 GiB at most); use gltf or drc",
                        total);
    if (!st) {
        meshd_outbuf ob;
        meshd_outbuf_init(&ob, f, mem, MESHD_OUTBUF_SIZE);
        sink s = {.o = &ob, .base64 = !binary};
        if (binary) {
            meshd_outbuf_u32le(&ob, 0x46546C67); /* "glTF" */
            meshd_outbuf_u32le(&ob, 2);
            meshd_outbuf_u32le(&ob, (uint32_t)(12 + 8 + jlen + jpad + 8 + total + bpad));
            meshd_outbuf_u32le(&ob, (uint32_t)(jlen + jpad));
            meshd_outbuf_u32le(&ob, 0x4E4F534A); /* "JSON" */
            meshd_outbuf_bytes(&ob, json, jlen);
            for (size_t i = 0; i < jpad; i++) meshd_outbuf_char(&ob, ' ');
            meshd_outbuf_u32le(&ob, (uint32_t)(total + bpad));
            meshd_outbuf_u32le(&ob, 0x004E4942); /* "BIN\0" */
        } else {
            meshd_outbuf_bytes(&ob, json, jlen);
        }
        st = stream(g, &s, run);
        if (binary)
            for (size_t i = 0; i < bpad; i++) meshd_outbuf_char(&ob, 0);
        else
            meshd_outbuf_str(&ob, "\"}]}\n");
        int err = meshd_outbuf_end(&ob);
        if (!st && err) st = meshd_fail(run, MESHD_E_IO, "writing glTF failed: %s", strerror(err));
    }
    free(json);
    if (g) {
        meshd_points_free(&g->pts);
        meshd_free(g->drc);
    }
    meshd_free(g);
    meshd_free(mem);
    return st;
}
