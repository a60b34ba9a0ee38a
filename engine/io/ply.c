/* ply: PLY reader and binary little-endian PLY writer (see ply.h); the writer first, the
 * reader below.
 *
 * Layout written (through the shared buffered writer, outbuf.h):
 *   ply / format binary_little_endian 1.0 / comment meshd
 *   element vertex V: double x y z, then per vertex field float properties
 *     ("normal" of 3 dims as nx ny nz, "uv" of 2 as s t: the names other readers take
 *     for texture coordinates; dims 1 as <name>, else <name>_0 .. <name>_{d-1})
 *   element face F: list uchar int vertex_indices, then, when the mesh has per-corner
 *     texture coordinates, list uchar float texcoord (u0 v0 u1 v1 u2 v2, MeshLab's wedge
 *     texcoords), then per face field float properties named like the vertex ones.
 *   end_header
 * Property names keep [A-Za-z0-9_] and turn every other byte into '_'. Values are written
 * byte by byte in little-endian order, so the output is the same on any host. */
#include "io/ply.h"

#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "alloc.h"
#include "io/number.h"
#include "io/outbuf.h"

/* A property name: the field name with bytes outside [A-Za-z0-9_] turned into '_'. */
static void put_name(meshd_outbuf *o, const char *name)
{
    if (!*name) meshd_outbuf_char(o, '_');
    for (const char *c = name; *c; c++) {
        char ch = *c;
        bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                  ch == '_';
        meshd_outbuf_char(o, ok ? ch : '_');
    }
}

/* The header lines of one field's float properties. */
static void field_properties(meshd_outbuf *o, const meshd_field *fd, bool vertex)
{
    if (vertex && fd->dims == 3 && strcmp(fd->name, "normal") == 0) {
        meshd_outbuf_str(o, "property float nx\nproperty float ny\nproperty float nz\n");
        return;
    }
    /* the names Blender, assimp and three.js read as per-vertex texture coordinates */
    if (vertex && fd->dims == 2 && strcmp(fd->name, "uv") == 0) {
        meshd_outbuf_str(o, "property float s\nproperty float t\n");
        return;
    }
    for (uint32_t d = 0; d < fd->dims; d++) {
        meshd_outbuf_str(o, "property float ");
        put_name(o, fd->name);
        if (fd->dims > 1) {
            meshd_outbuf_str(o, "_");
            meshd_outbuf_uint(o, d);
        }
        meshd_outbuf_str(o, "\n");
    }
}

meshd_status meshd_ply_write(FILE *f, const meshd_mesh *m, meshd_run *run)
{
    char *mem = meshd_malloc(MESHD_OUTBUF_SIZE);
    if (!mem) return meshd_fail(run, MESHD_E_NOMEM, "out of memory writing PLY");
    meshd_outbuf ob, *o = &ob;
    meshd_outbuf_init(o, f, mem, MESHD_OUTBUF_SIZE);
    meshd_status st = MESHD_OK;
    const meshd_fields *vf = &m->vertex_fields, *ff = &m->face_fields;
    bool tex = m->texcoords && m->face_texcoords;
    size_t total = m->vertex_count + m->face_count;

    meshd_outbuf_str(o, "ply\nformat binary_little_endian 1.0\ncomment meshd\nelement vertex ");
    meshd_outbuf_uint(o, m->vertex_count);
    meshd_outbuf_str(o, "\nproperty double x\nproperty double y\nproperty double z\n");
    for (size_t i = 0; i < vf->count; i++) field_properties(o, &vf->items[i], true);
    meshd_outbuf_str(o, "element face ");
    meshd_outbuf_uint(o, m->face_count);
    meshd_outbuf_str(o, "\nproperty list uchar int vertex_indices\n");
    if (tex) meshd_outbuf_str(o, "property list uchar float texcoord\n");
    for (size_t i = 0; i < ff->count; i++) field_properties(o, &ff->items[i], false);
    meshd_outbuf_str(o, "end_header\n");

    for (size_t v = 0; v < m->vertex_count; v++) {
        if ((st = meshd_run_poll(run, v, total)) != MESHD_OK) goto out;
        for (int k = 0; k < 3; k++) meshd_outbuf_f64le(o, m->positions[3 * v + k]);
        for (size_t i = 0; i < vf->count; i++) {
            const meshd_field *fd = &vf->items[i];
            const double *x = fd->data + (size_t)fd->dims * v;
            for (uint32_t d = 0; d < fd->dims; d++) meshd_outbuf_f32le(o, x[d]);
        }
    }
    for (size_t fi = 0; fi < m->face_count; fi++) {
        if ((st = meshd_run_poll(run, m->vertex_count + fi, total)) != MESHD_OK) goto out;
        meshd_outbuf_char(o, 3);
        for (int k = 0; k < 3; k++) meshd_outbuf_u32le(o, (uint32_t)m->faces[3 * fi + k]);
        if (tex) {
            meshd_outbuf_char(o, 6);
            for (int k = 0; k < 3; k++) {
                const double *t = m->texcoords + 2 * (size_t)m->face_texcoords[3 * fi + k];
                meshd_outbuf_f32le(o, t[0]);
                meshd_outbuf_f32le(o, t[1]);
            }
        }
        for (size_t i = 0; i < ff->count; i++) {
            const meshd_field *fd = &ff->items[i];
            const double *x = fd->data + (size_t)fd->dims * fi;
            for (uint32_t d = 0; d < fd->dims; d++) meshd_outbuf_f32le(o, x[d]);
        }
    }
    int err = meshd_outbuf_end(o);
    if (err) st = meshd_fail(run, MESHD_E_IO, "error writing PLY: %s", strerror(err));
out:
    /* canceled: what is still buffered is dropped */
    meshd_free(mem);
    return st;
}

/* ================================================================ reader (see ply.h)
 *
 * The header is parsed into elements and properties; each property gets a role (x, y, z,
 * a field column, the face index list, the texcoord list, or skipped). Before anything
 * large is allocated, every element's count is checked against the bytes after the header
 * (count x the smallest encoding one element can have), so a file declaring billions of
 * elements fails at once. The body is then read element by element with one value reader
 * for the three encodings; faces are fanned and checked as they are read, and at the end
 * unreferenced vertices are dropped and the field columns become mesh fields. */

#define MAX_ELEMENTS 64
#define MAX_PROPS 1024      /* per element */
#define NAME_CAP 64

typedef enum ptype { PT_NONE, PT_I8, PT_U8, PT_I16, PT_U16, PT_I32, PT_U32, PT_F32, PT_F64 } ptype;
static const unsigned char type_size[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
static const struct {
    const char *name;
    ptype t;
} type_names[] = {
    {"char", PT_I8},    {"uchar", PT_U8},   {"short", PT_I16},   {"ushort", PT_U16},
    {"int", PT_I32},    {"uint", PT_U32},   {"float", PT_F32},   {"double", PT_F64},
    {"int8", PT_I8},    {"uint8", PT_U8},   {"int16", PT_I16},   {"uint16", PT_U16},
    {"int32", PT_I32},  {"uint32", PT_U32}, {"float32", PT_F32}, {"float64", PT_F64},
};

enum { R_SKIP, R_X, R_Y, R_Z, R_FIELD, R_INDICES, R_TEXCOORD };
enum { F_ASCII, F_LE, F_BE };

typedef struct pprop {
    char name[NAME_CAP];
    ptype type;        /* scalar type, or the item type of a list */
    ptype count_type;  /* type of a list's count; PT_NONE for a scalar */
    int role;
    uint32_t col;      /* R_FIELD: column in the element's field row */
} pprop;

typedef struct group {
    char name[NAME_CAP];
    uint32_t col, dims;   /* columns [col, col + dims) of the field row */
} group;

typedef struct pelem {
    char name[NAME_CAP];
    uint64_t count;
    long line;
    pprop *props;
    size_t nprops, cap;
    uint32_t ncols;       /* field columns */
    group *groups;
    size_t ngroups;
} pelem;

typedef struct reader {
    meshd_run *run;
    const unsigned char *base, *p, *end;
    int format;
    locale_t loc;
    size_t max_vertices, max_faces;
    bool user_vlimit, user_flimit;
    pelem el[MAX_ELEMENTS];
    size_t nel;
    pelem *ve, *fe;
    long end_line;        /* the end_header line */
    bool bad_syntax;      /* a value read failed on syntax, not on truncation */
    const unsigned char *at;   /* where the last value read starts */
    char token[NAME_CAP];

    size_t nv;
    double *pos;          /* 3 per vertex */
    double *vrow;         /* ve->ncols per vertex */
    int32_t *tri;         /* 3 per triangle */
    double *frow;         /* fe->ncols per triangle */
    int32_t *ftc;         /* 3 per triangle while keep_tex */
    size_t nf, cap_f;
    double *tc;           /* 2 per face corner while keep_tex */
    size_t ntc, cap_tc;
    bool keep_tex;
    size_t polygons, dropped;
    int64_t *corners;     /* one face's indices */
    size_t cap_corners;
    double *ftex;         /* one face's texcoord list */
    size_t nftex, cap_ftex;
    double *face_vals;    /* one face's field columns */
} reader;

static meshd_status nomem(reader *R)
{
    return meshd_fail(R->run, MESHD_E_NOMEM, "PLY: out of memory (%zu vertices, %zu triangles)",
                      R->nv, R->nf);
}

static meshd_status header_fail(meshd_run *run, long line, meshd_status code, const char *fmt,
                                ...) __attribute__((format(printf, 4, 5)));
static meshd_status header_fail(meshd_run *run, long line, meshd_status code, const char *fmt,
                                ...)
{
    char msg[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return meshd_fail_line(run, code, line, "PLY: line %ld: %s", line, msg);
}

static size_t offset(const reader *R, const unsigned char *p)
{
    return (size_t)(p - R->base);
}

/* ---------------------------------------------------------------- header */

/* The next whitespace-separated word of a header line into w (cap bytes); false at the
 * end of the line or when the word does not fit. */
static bool next_word(const char **s, const char *end, char *w, size_t cap, bool *toolong)
{
    const char *p = *s;
    while (p < end && (*p == ' ' || *p == '\t')) p++;
    const char *b = p;
    while (p < end && *p != ' ' && *p != '\t') p++;
    *s = p;
    if (p == b) return false;
    if ((size_t)(p - b) >= cap) {
        if (toolong) *toolong = true;
        return false;
    }
    memcpy(w, b, (size_t)(p - b));
    w[p - b] = 0;
    return true;
}

static ptype type_of(const char *w)
{
    for (size_t i = 0; i < sizeof type_names / sizeof type_names[0]; i++)
        if (strcmp(w, type_names[i].name) == 0) return type_names[i].t;
    return PT_NONE;
}

static bool is_int_type(ptype t)
{
    return t != PT_F32 && t != PT_F64 && t != PT_NONE;
}

static meshd_status add_prop(reader *R, pelem *e, const pprop *pr, long line)
{
    if (e->nprops >= MAX_PROPS)
        return header_fail(R->run, line, MESHD_E_INPUT, "element %s has more than %d properties",
                           e->name, MAX_PROPS);
    if (e->nprops == e->cap) {
        size_t cap = e->cap ? 2 * e->cap : 8;
        pprop *q = meshd_realloc(e->props, cap * sizeof *q);
        if (!q) return nomem(R);
        e->props = q;
        e->cap = cap;
    }
    e->props[e->nprops++] = *pr;
    return MESHD_OK;
}

/* Parse the header; R->p is left at the first body byte. */
static meshd_status parse_header(reader *R)
{
    const char *s = (const char *)R->base, *end = (const char *)R->end;
    long line = 0;
    bool have_format = false;
    pelem *cur = NULL;
    for (;;) {
        line++;
        if (s >= end && line > 1)
            return header_fail(R->run, line - 1, MESHD_E_INPUT,
                               "the header has no end_header line");
        const char *nl = s < end ? memchr(s, '\n', (size_t)(end - s)) : NULL;
        const char *le = nl ? nl : end, *next = nl ? nl + 1 : end;
        if (le > s && le[-1] == '\r') le--;
        const char *q = s;
        char w[NAME_CAP], a[NAME_CAP], b[NAME_CAP], c[NAME_CAP];
        bool toolong = false;
        if (line == 1) {
            if (le - s != 3 || memcmp(s, "ply", 3) != 0)
                return header_fail(R->run, 1, MESHD_E_INPUT, "not a PLY file (no 'ply' line)");
            s = next;
            continue;
        }
        for (const char *t = s; t < le; t++)
            if ((unsigned char)*t < 0x20 && *t != '\t')
                return header_fail(R->run, line, MESHD_E_INPUT,
                                   "control byte 0x%02x in the header", (unsigned char)*t);
        if (!next_word(&q, le, w, sizeof w, &toolong)) {
            if (toolong)
                return header_fail(R->run, line, MESHD_E_INPUT, "header word too long");
            s = next;   /* blank line */
            continue;
        }
        if (strcmp(w, "comment") == 0 || strcmp(w, "obj_info") == 0) {
            s = next;
            continue;
        }
        if (strcmp(w, "end_header") == 0) {
            if (!have_format)
                return header_fail(R->run, line, MESHD_E_INPUT, "no format line");
            if (!nl)   /* the header must end with a newline */
                return header_fail(R->run, line, MESHD_E_INPUT, "end_header without a newline");
            R->p = (const unsigned char *)next;
            R->end_line = line;
            return MESHD_OK;
        }
        if (strcmp(w, "format") == 0) {
            bool ok = next_word(&q, le, a, sizeof a, NULL) && next_word(&q, le, b, sizeof b, NULL) &&
                      !next_word(&q, le, c, sizeof c, NULL);
            if (ok && strcmp(a, "ascii") == 0) R->format = F_ASCII;
            else if (ok && strcmp(a, "binary_little_endian") == 0) R->format = F_LE;
            else if (ok && strcmp(a, "binary_big_endian") == 0) R->format = F_BE;
            else ok = false;
            if (!ok || strcmp(b, "1.0") != 0 || have_format)
                return header_fail(R->run, line, MESHD_E_INPUT,
                                   "unknown format line (ascii, binary_little_endian or "
                                   "binary_big_endian 1.0 expected)");
            have_format = true;
        } else if (strcmp(w, "element") == 0) {
            if (!next_word(&q, le, a, sizeof a, NULL) || !next_word(&q, le, b, sizeof b, NULL) ||
                next_word(&q, le, c, sizeof c, NULL))
                return header_fail(R->run, line, MESHD_E_INPUT,
                                   "malformed element line (element NAME COUNT expected)");
            uint64_t n = 0;
            for (const char *d = b; *d; d++) {
                if (*d < '0' || *d > '9' || n > (UINT64_MAX - (uint64_t)(*d - '0')) / 10)
                    return header_fail(R->run, line, MESHD_E_INPUT, "bad element count '%s'", b);
                n = 10 * n + (uint64_t)(*d - '0');
            }
            if (R->nel == MAX_ELEMENTS)
                return header_fail(R->run, line, MESHD_E_INPUT, "more than %d elements",
                                   MAX_ELEMENTS);
            for (size_t i = 0; i < R->nel; i++)
                if (strcmp(R->el[i].name, a) == 0)
                    return header_fail(R->run, line, MESHD_E_INPUT, "two elements named %s", a);
            cur = &R->el[R->nel++];
            memcpy(cur->name, a, sizeof a);
            cur->count = n;
            cur->line = line;
            if (strcmp(a, "vertex") == 0) R->ve = cur;
            if (strcmp(a, "face") == 0) R->fe = cur;
        } else if (strcmp(w, "property") == 0) {
            if (!cur)
                return header_fail(R->run, line, MESHD_E_INPUT, "property before any element");
            pprop pr = {.role = R_SKIP};
            if (!next_word(&q, le, a, sizeof a, NULL))
                return header_fail(R->run, line, MESHD_E_INPUT, "malformed property line");
            if (strcmp(a, "list") == 0) {
                if (!next_word(&q, le, a, sizeof a, NULL) || !next_word(&q, le, b, sizeof b, NULL))
                    return header_fail(R->run, line, MESHD_E_INPUT,
                                       "malformed list property (property list COUNT_TYPE "
                                       "ITEM_TYPE NAME expected)");
                if ((pr.count_type = type_of(a)) == PT_NONE || (pr.type = type_of(b)) == PT_NONE)
                    return header_fail(R->run, line, MESHD_E_INPUT, "unknown type '%s'",
                                       type_of(a) == PT_NONE ? a : b);
                if (!is_int_type(pr.count_type))
                    return header_fail(R->run, line, MESHD_E_INPUT,
                                       "list count type %s is not an integer type", a);
            } else if ((pr.type = type_of(a)) == PT_NONE) {
                return header_fail(R->run, line, MESHD_E_INPUT, "unknown type '%s'", a);
            }
            toolong = false;
            if (!next_word(&q, le, pr.name, sizeof pr.name, &toolong) && toolong)
                return header_fail(R->run, line, MESHD_E_INPUT,
                                   "property name too long (%d bytes at most)", NAME_CAP - 1);
            if (!pr.name[0] || next_word(&q, le, c, sizeof c, NULL))
                return header_fail(R->run, line, MESHD_E_INPUT, "malformed property line");
            meshd_status st = add_prop(R, cur, &pr, line);
            if (st != MESHD_OK) return st;
        } else {
            return header_fail(R->run, line, MESHD_E_INPUT, "unknown header line '%s'", w);
        }
        s = next;
    }
}

/* ---------------------------------------------------------------- roles and fields */

/* Whether name is base_k for base of length bl ("" base not allowed) */
static bool is_component(const char *name, const char *base, size_t bl, uint32_t k)
{
    if (strncmp(name, base, bl) != 0 || name[bl] != '_') return false;
    char num[16];
    snprintf(num, sizeof num, "%u", (unsigned)k);
    return strcmp(name + bl + 1, num) == 0;
}

static bool prop_named(const pelem *e, const char *name)
{
    for (size_t i = 0; i < e->nprops; i++)
        if (strcmp(e->props[i].name, name) == 0) return true;
    return false;
}

/* s t, u v, texture_u texture_v (or _s _t): per-vertex texture coordinates, the field uv. */
static bool is_uv_pair(const char *a, const char *b)
{
    static const char *const pairs[][2] = {{"s", "t"}, {"u", "v"}, {"texture_u", "texture_v"},
                                           {"texture_s", "texture_t"}};
    for (size_t i = 0; i < sizeof pairs / sizeof pairs[0]; i++)
        if (strcmp(a, pairs[i][0]) == 0 && strcmp(b, pairs[i][1]) == 0) return true;
    return false;
}

/* Group the element's field columns into fields, recovering the writer's names: nx ny nz
 * -> normal and s t (u v, texture_u texture_v) -> uv (vertex only), NAME_0 .. NAME_k -> NAME (k + 1 dims), else NAME (1 dim). A
 * group whose name another property or group already has stays split into its columns. */
static meshd_status make_groups(reader *R, pelem *e, bool vertex)
{
    pprop **fp = meshd_malloc_array(e->ncols ? e->ncols : 1, sizeof *fp);
    e->groups = meshd_malloc_array(e->ncols ? e->ncols : 1, sizeof *e->groups);
    if (!fp || !e->groups) {
        meshd_free(fp);
        return nomem(R);
    }
    for (size_t i = 0; i < e->nprops; i++)
        if (e->props[i].role == R_FIELD) fp[e->props[i].col] = &e->props[i];
    e->ngroups = 0;
    for (uint32_t c = 0; c < e->ncols;) {
        group *g = &e->groups[e->ngroups++];
        const char *n = fp[c]->name;
        g->col = c;
        g->dims = 1;
        memcpy(g->name, n, NAME_CAP);
        size_t bl = strlen(n);
        if (vertex && strcmp(n, "nx") == 0 && c + 2 < e->ncols &&
            strcmp(fp[c + 1]->name, "ny") == 0 && strcmp(fp[c + 2]->name, "nz") == 0) {
            snprintf(g->name, NAME_CAP, "normal");
            g->dims = 3;
        } else if (vertex && c + 1 < e->ncols && is_uv_pair(n, fp[c + 1]->name)) {
            snprintf(g->name, NAME_CAP, "uv");
            g->dims = 2;
        } else if (bl > 2 && is_component(n, n, bl - 2, 0)) {
            bl -= 2;
            while (c + g->dims < e->ncols && is_component(fp[c + g->dims]->name, n, bl, g->dims))
                g->dims++;
            if (g->dims > 1) g->name[bl] = 0;
        }
        bool clash = g->dims > 1 && prop_named(e, g->name);
        for (size_t k = 0; k + 1 < e->ngroups && !clash; k++)
            clash = strcmp(e->groups[k].name, g->name) == 0;
        if (clash) {
            memcpy(g->name, n, NAME_CAP);
            g->dims = 1;
        }
        /* property names may repeat (the writer maps "a#0" and "a_0" to the same name):
         * the later field gets the column number appended so that both are kept */
        clash = false;
        for (size_t k = 0; k + 1 < e->ngroups && !clash; k++)
            clash = strcmp(e->groups[k].name, g->name) == 0;
        if (clash) {
            size_t len = strlen(g->name);
            if (len > NAME_CAP - 12) len = NAME_CAP - 12;
            snprintf(g->name + len, NAME_CAP - len, "#%u", (unsigned)c);
        }
        c += g->dims;
    }
    meshd_free(fp);
    return MESHD_OK;
}

/* Roles of the properties, the checks the header alone allows, and the fit check. */
static meshd_status plan(reader *R)
{
    meshd_status st;
    if (!R->ve)
        return header_fail(R->run, R->end_line, MESHD_E_INPUT, "no vertex element");
    if (!R->fe)
        return header_fail(R->run, R->ve->line, MESHD_E_INPUT, "no faces (no face element)");
    pelem *v = R->ve, *f = R->fe;
    for (size_t i = 0; i < v->nprops; i++) {
        pprop *pr = &v->props[i];
        if (pr->count_type != PT_NONE) continue;
        if (strcmp(pr->name, "x") == 0) pr->role = R_X;
        else if (strcmp(pr->name, "y") == 0) pr->role = R_Y;
        else if (strcmp(pr->name, "z") == 0) pr->role = R_Z;
        else {
            pr->role = R_FIELD;
            pr->col = v->ncols++;
        }
    }
    for (int r = R_X; r <= R_Z; r++) {
        bool found = false;
        for (size_t i = 0; i < v->nprops; i++) found |= v->props[i].role == r;
        if (!found)
            return header_fail(R->run, v->line, MESHD_E_INPUT,
                               "the vertex element has no %c property", "xyz"[r - R_X]);
    }
    bool indices = false, tex = false;
    for (size_t i = 0; i < f->nprops; i++) {
        pprop *pr = &f->props[i];
        bool named = strcmp(pr->name, "vertex_indices") == 0 || strcmp(pr->name, "vertex_index") == 0;
        if (pr->count_type != PT_NONE && named && !indices) {
            if (!is_int_type(pr->type))
                return header_fail(R->run, f->line, MESHD_E_INPUT,
                                   "face %s has a non-integer item type", pr->name);
            pr->role = R_INDICES;
            indices = true;
        } else if (pr->count_type != PT_NONE && strcmp(pr->name, "texcoord") == 0 && !tex) {
            pr->role = R_TEXCOORD;
            tex = true;
        } else if (pr->count_type == PT_NONE) {
            pr->role = R_FIELD;
            pr->col = f->ncols++;
        }
    }
    if (!indices)
        return header_fail(R->run, f->line, MESHD_E_INPUT,
                           "the face element has no vertex_indices list");
    R->keep_tex = tex;
    if ((st = make_groups(R, v, true)) != MESHD_OK) return st;
    if ((st = make_groups(R, f, false)) != MESHD_OK) return st;

    /* every element needs at least min bytes: binary the value sizes (3 indices per face),
     * ascii one digit and one separator per value (the last separator may be missing) */
    size_t avail = (size_t)(R->end - R->p) + (R->format == F_ASCII);
    size_t used = 0;
    for (size_t e = 0; e < R->nel; e++) {
        const pelem *el = &R->el[e];
        uint64_t min = 0;
        for (size_t i = 0; i < el->nprops; i++) {
            const pprop *pr = &el->props[i];
            uint64_t items = pr->role == R_INDICES ? 3 : 0;
            if (R->format == F_ASCII)
                min += 2 * (pr->count_type != PT_NONE) + 2 * items + 2 * (pr->count_type == PT_NONE);
            else if (pr->count_type != PT_NONE)
                min += type_size[pr->count_type] + items * type_size[pr->type];
            else
                min += type_size[pr->type];
        }
        if (min > 0 && el->count > (avail - used) / min)
            return header_fail(R->run, el->line, MESHD_E_INPUT,
                               "element %s declares %llu elements: more than the %zu bytes "
                               "after the header can hold",
                               el->name, (unsigned long long)el->count, (size_t)(R->end - R->p));
        used += (size_t)(el->count * min);
    }
    if (v->count > R->max_vertices)
        return header_fail(R->run, v->line, MESHD_E_LIMIT, "%llu vertices: more than %zu (%s)",
                           (unsigned long long)v->count, R->max_vertices,
                           R->user_vlimit ? "the max_vertices limit" : "int32 indices");
    return MESHD_OK;
}

/* ---------------------------------------------------------------- values */

static void skip_space(reader *R)
{
    const unsigned char *p = R->p, *end = R->end;
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r' || *p == '\v' ||
                       *p == '\f'))
        p++;
    R->p = p;
}

/* One value of type t. false when the data ends first, or (R->bad_syntax) when an ascii
 * token is not a number of that type. */
static bool get_value(reader *R, ptype t, double *out)
{
    R->at = R->p;
    if (R->format != F_ASCII) {
        size_t n = type_size[t];
        if ((size_t)(R->end - R->p) < n) return false;
        uint64_t u = 0;
        for (size_t i = 0; i < n; i++) {
            size_t k = R->format == F_LE ? n - 1 - i : i;
            u = (u << 8) | R->p[k];
        }
        R->p += n;
        switch (t) {
        case PT_I8: *out = (int8_t)(uint8_t)u; break;
        case PT_U8: *out = (uint8_t)u; break;
        case PT_I16: *out = (int16_t)(uint16_t)u; break;
        case PT_U16: *out = (uint16_t)u; break;
        case PT_I32: *out = (int32_t)(uint32_t)u; break;
        case PT_U32: *out = (uint32_t)u; break;
        case PT_F32: {
            uint32_t w = (uint32_t)u;
            float fl;
            memcpy(&fl, &w, sizeof fl);
            *out = fl;
            break;
        }
        default: {
            double d;
            memcpy(&d, &u, sizeof d);
            *out = d;
        }
        }
        return true;
    }
    skip_space(R);
    const unsigned char *p = R->p, *end = R->end;
    R->at = p;
    if (p == end) return false;
    const unsigned char *b = p;
    while (p < end && *p > ' ' && *p != 0x7f) p++;
    size_t n = (size_t)(p - b);
    R->bad_syntax = true;
    size_t keep = n < sizeof R->token ? n : sizeof R->token - 1;
    memcpy(R->token, b, keep);
    R->token[keep] = 0;
    if (n == 0 || n >= sizeof R->token) return false;
    /* the shared parser (number.h) first; strtod_l in the "C" locale for what it does not
     * take and PLY has always accepted here: hexadecimal, nan, inf, beyond the double
     * range. Both give the correctly rounded double, so the value is the same either way. */
    double x;
    meshd_number_status ns;
    const char *q = meshd_number_parse(R->token, &x, &ns);
    if (ns != MESHD_NUMBER_OK || q != R->token + n) {
        char *e;
        x = R->loc ? strtod_l(R->token, &e, R->loc) : strtod(R->token, &e);
        if (*e != 0) return false;
    }
    if (is_int_type(t)) {
        static const double lo[] = {0, -128, 0, -32768, 0, -2147483648.0, 0};
        static const double hi[] = {0, 127, 255, 32767, 65535, 2147483647.0, 4294967295.0};
        if (!(x >= lo[t] && x <= hi[t]) || x != floor(x)) return false;
    }
    R->bad_syntax = false;
    R->p = p;
    *out = x;
    return true;
}

/* The failure of a value read inside element e, number i, that started at start. */
static meshd_status value_fail(reader *R, const pelem *e, uint64_t i, const unsigned char *start)
{
    if (R->bad_syntax)
        return meshd_fail(R->run, MESHD_E_INPUT, "PLY: %s %llu: bad value '%s' (offset %zu)",
                          e->name, (unsigned long long)i, R->token, offset(R, R->at));
    return meshd_fail(R->run, MESHD_E_INPUT,
                      "PLY: truncated: %s %llu of %llu ends past the end of the file "
                      "(offset %zu)",
                      e->name, (unsigned long long)i, (unsigned long long)e->count,
                      offset(R, start));
}

/* A list's count: a non-negative integer whose items can still fit in the data. */
static bool get_count(reader *R, const pprop *pr, uint64_t *n)
{
    double x;
    if (!get_value(R, pr->count_type, &x)) return false;
    if (x < 0) {
        R->bad_syntax = true;
        snprintf(R->token, sizeof R->token, "%.0f", x);
        return false;
    }
    *n = (uint64_t)x;
    size_t left = (size_t)(R->end - R->p);
    uint64_t min = R->format == F_ASCII ? 2 : type_size[pr->type];
    if (*n > 0 && *n - 1 > left / min) return false;   /* truncated */
    return true;
}

/* ---------------------------------------------------------------- body */

static meshd_status read_vertex(reader *R, const pelem *e, uint64_t i)
{
    const unsigned char *start = R->p;
    double *pos = R->pos + 3 * i, *row = R->vrow ? R->vrow + (size_t)e->ncols * i : NULL;
    for (size_t k = 0; k < e->nprops; k++) {
        const pprop *pr = &e->props[k];
        double x;
        if (pr->count_type != PT_NONE) {
            uint64_t n;
            if (!get_count(R, pr, &n)) return value_fail(R, e, i, start);
            for (uint64_t j = 0; j < n; j++)
                if (!get_value(R, pr->type, &x)) return value_fail(R, e, i, start);
            continue;
        }
        if (!get_value(R, pr->type, &x)) return value_fail(R, e, i, start);
        if (pr->role == R_FIELD) row[pr->col] = x;
        else pos[pr->role - R_X] = x;
    }
    for (int k = 0; k < 3; k++)
        if (!isfinite(pos[k]))
            return meshd_fail(R->run, MESHD_E_INPUT,
                              "PLY: vertex %llu has a non-finite coordinate (offset %zu)",
                              (unsigned long long)i, offset(R, start));
    return MESHD_OK;
}

static meshd_status emit(reader *R, int32_t a, int32_t b, int32_t c, size_t t0, int ka, int kb,
                         int kc)
{
    if (a == b || b == c || a == c) {
        R->dropped++;
        return MESHD_OK;
    }
    if (R->nf >= R->max_faces)
        return meshd_fail(R->run, MESHD_E_LIMIT, "PLY: more than %zu triangles (%s)",
                          R->max_faces,
                          R->user_flimit ? "the max_faces limit" : "int32 indices");
    size_t cap = R->cap_f, nc = R->fe->ncols;
    if (R->nf == cap) {
        size_t want = cap ? 2 * cap : 256;
        size_t c1 = cap, c2 = cap, c3 = cap;
        if (!meshd_array_reserve(&R->tri, &c1, want, 3 * sizeof(int32_t)) ||
            (nc && !meshd_array_reserve(&R->frow, &c2, want, nc * sizeof(double))) ||
            (R->keep_tex && !meshd_array_reserve(&R->ftc, &c3, want, 3 * sizeof(int32_t))))
            return nomem(R);
        R->cap_f = want;
    }
    int32_t *t = R->tri + 3 * R->nf;
    t[0] = a;
    t[1] = b;
    t[2] = c;
    if (nc) memcpy(R->frow + nc * R->nf, R->face_vals, nc * sizeof(double));
    if (R->keep_tex) {
        t = R->ftc + 3 * R->nf;
        t[0] = (int32_t)(t0 + (size_t)ka);
        t[1] = (int32_t)(t0 + (size_t)kb);
        t[2] = (int32_t)(t0 + (size_t)kc);
    }
    R->nf++;
    return MESHD_OK;
}

static meshd_status read_face(reader *R, const pelem *e, uint64_t i)
{
    const unsigned char *start = R->p;
    size_t ncorners = 0;
    bool have_tex = false;
    for (size_t k = 0; k < e->nprops; k++) {
        const pprop *pr = &e->props[k];
        double x;
        if (pr->count_type == PT_NONE) {
            if (!get_value(R, pr->type, &x)) return value_fail(R, e, i, start);
            R->face_vals[pr->col] = x;
            continue;
        }
        uint64_t n;
        if (!get_count(R, pr, &n)) return value_fail(R, e, i, start);
        const unsigned char *at = R->at;
        if (pr->role == R_INDICES) {
            if (n < 3)
                return meshd_fail(R->run, MESHD_E_INPUT,
                                  "PLY: face %llu has %llu corners (at least 3 needed) "
                                  "(offset %zu)",
                                  (unsigned long long)i, (unsigned long long)n, offset(R, at));
            if (!meshd_array_reserve(&R->corners, &R->cap_corners, (size_t)n, sizeof *R->corners))
                return nomem(R);
            for (uint64_t j = 0; j < n; j++) {
                if (!get_value(R, pr->type, &x)) return value_fail(R, e, i, start);
                at = R->at;
                if (x < 0 || x >= (double)R->nv)
                    return meshd_fail(R->run, MESHD_E_INPUT,
                                      "PLY: face %llu: vertex index %.0f out of range (%zu "
                                      "vertices) (offset %zu)",
                                      (unsigned long long)i, x, R->nv, offset(R, at));
                R->corners[j] = (int64_t)x;
            }
            ncorners = (size_t)n;
        } else if (pr->role == R_TEXCOORD) {
            if (!meshd_array_reserve(&R->ftex, &R->cap_ftex, (size_t)n, sizeof *R->ftex)) return nomem(R);
            for (uint64_t j = 0; j < n; j++)
                if (!get_value(R, pr->type, &R->ftex[j])) return value_fail(R, e, i, start);
            R->nftex = (size_t)n;
            have_tex = true;
        } else {
            for (uint64_t j = 0; j < n; j++)
                if (!get_value(R, pr->type, &x)) return value_fail(R, e, i, start);
        }
    }
    /* per-corner texcoords are kept only when every face has u v for each corner */
    if (R->keep_tex && (!have_tex || R->nftex != 2 * ncorners || R->ntc + ncorners > INT32_MAX))
        R->keep_tex = false;
    size_t t0 = R->ntc;
    if (R->keep_tex) {
        if (!meshd_array_reserve(&R->tc, &R->cap_tc, 2 * (R->ntc + ncorners), sizeof *R->tc)) return nomem(R);
        memcpy(R->tc + 2 * R->ntc, R->ftex, 2 * ncorners * sizeof(double));
        R->ntc += ncorners;
    }
    if (ncorners > 3) R->polygons++;
    for (size_t k = 1; k + 1 < ncorners; k++) {
        meshd_status st = emit(R, (int32_t)R->corners[0], (int32_t)R->corners[k],
                               (int32_t)R->corners[k + 1], t0, 0, (int)k, (int)k + 1);
        if (st != MESHD_OK) return st;
    }
    return MESHD_OK;
}

static meshd_status read_body(reader *R)
{
    size_t total = (size_t)(R->end - R->base);
    meshd_status st = MESHD_OK;
    for (size_t e = 0; e < R->nel; e++) {
        const pelem *el = &R->el[e];
        if (el->nprops == 0) continue;
        for (uint64_t i = 0; i < el->count; i++) {
            if ((i & 63) == 0 && (st = meshd_run_poll(R->run, offset(R, R->p), total)) != MESHD_OK)
                return st;
            if (R->format == F_ASCII) skip_space(R);   /* offsets name the first value */
            if (el == R->ve) {
                st = read_vertex(R, el, i);
            } else if (el == R->fe) {
                st = read_face(R, el, i);
            } else {
                const unsigned char *start = R->p;
                for (size_t k = 0; k < el->nprops && st == MESHD_OK; k++) {
                    const pprop *pr = &el->props[k];
                    uint64_t n = 1;
                    double x;
                    if (pr->count_type != PT_NONE && !get_count(R, pr, &n))
                        return value_fail(R, el, i, start);
                    if (R->format != F_ASCII) {   /* get_count checked that the items fit */
                        if ((size_t)(R->end - R->p) < n * type_size[pr->type])
                            return value_fail(R, el, i, start);
                        R->p += n * type_size[pr->type];
                        continue;
                    }
                    for (uint64_t j = 0; j < n; j++)
                        if (!get_value(R, pr->type, &x)) return value_fail(R, el, i, start);
                }
            }
            if (st != MESHD_OK) return st;
        }
    }
    return meshd_run_poll(R->run, total, total);
}

/* ---------------------------------------------------------------- result */

static meshd_status add_fields(reader *R, meshd_mesh *m, const pelem *e, bool per_face,
                               const double *rows, size_t count)
{
    for (size_t g = 0; g < e->ngroups; g++) {
        const group *gr = &e->groups[g];
        double *d = meshd_mesh_add_field(m, per_face, gr->name, gr->dims, NULL);
        if (!d) return nomem(R);
        for (size_t i = 0; i < count; i++)
            memcpy(d + (size_t)gr->dims * i, rows + (size_t)e->ncols * i + gr->col,
                   gr->dims * sizeof(double));
    }
    return MESHD_OK;
}

static meshd_status finish(reader *R, meshd_mesh **out)
{
    if (R->nf == 0) {
        if (R->dropped)
            return meshd_fail(R->run, MESHD_E_INPUT,
                              "PLY: no faces: all %zu triangles repeat a vertex", R->dropped);
        return meshd_fail(R->run, MESHD_E_INPUT, "PLY: no faces (%zu vertices)", R->nv);
    }
    int32_t *remap = meshd_malloc_array(R->nv, sizeof *remap);
    meshd_mesh *m = meshd_calloc(1, sizeof *m);
    meshd_status st = MESHD_OK;
    if (!remap || !m) {
        st = nomem(R);
        goto done;
    }
    for (size_t v = 0; v < R->nv; v++) remap[v] = -1;
    for (size_t i = 0; i < 3 * R->nf; i++) remap[R->tri[i]] = 0;
    size_t used = 0, nc = R->ve->ncols;
    for (size_t v = 0; v < R->nv; v++) {
        if (remap[v] < 0) continue;
        if (used != v) {
            memcpy(R->pos + 3 * used, R->pos + 3 * v, 3 * sizeof(double));
            if (nc) memcpy(R->vrow + nc * used, R->vrow + nc * v, nc * sizeof(double));
        }
        remap[v] = (int32_t)used++;
    }
    for (size_t i = 0; i < 3 * R->nf; i++) R->tri[i] = remap[R->tri[i]];
    m->vertex_count = used;
    m->face_count = R->nf;
    m->unreferenced_vertices = R->nv - used;
    m->polygons_triangulated = R->polygons;
    m->dropped_faces = R->dropped;
    if ((st = add_fields(R, m, R->ve, false, R->vrow, used)) != MESHD_OK ||
        (st = add_fields(R, m, R->fe, true, R->frow, R->nf)) != MESHD_OK)
        goto done;
    m->positions = R->pos;
    m->faces = R->tri;
    R->pos = NULL;
    R->tri = NULL;
    if (R->keep_tex) {
        m->texcoord_count = R->ntc;
        m->texcoords = R->tc;
        m->face_texcoords = R->ftc;
        R->tc = NULL;
        R->ftc = NULL;
    }
    *out = m;
    m = NULL;
done:
    meshd_mesh_free(m);
    meshd_free(remap);
    return st;
}

static void reader_free(reader *R)
{
    for (size_t e = 0; e < R->nel; e++) {
        meshd_free(R->el[e].props);
        meshd_free(R->el[e].groups);
    }
    meshd_free(R->pos);
    meshd_free(R->vrow);
    meshd_free(R->tri);
    meshd_free(R->frow);
    meshd_free(R->ftc);
    meshd_free(R->tc);
    meshd_free(R->corners);
    meshd_free(R->ftex);
    meshd_free(R->face_vals);
    if (R->loc) freelocale(R->loc);
}

meshd_status meshd_ply_read(const void *data, size_t size, const meshd_read_limits *limits,
                            meshd_mesh **out, meshd_run *run)
{
    reader *R = meshd_calloc(1, sizeof *R);
    if (!R) return meshd_fail(run, MESHD_E_NOMEM, "PLY: out of memory");
    R->run = run;
    R->base = R->p = data ? data : (const void *)"";
    R->end = R->base + (data ? size : 0);
    R->max_vertices = R->max_faces = INT32_MAX;
    if (limits && limits->max_vertices && limits->max_vertices < R->max_vertices) {
        R->max_vertices = limits->max_vertices;
        R->user_vlimit = true;
    }
    if (limits && limits->max_faces && limits->max_faces < R->max_faces) {
        R->max_faces = limits->max_faces;
        R->user_flimit = true;
    }
    meshd_status st = meshd_run_poll(run, 0, size);
    if (st == MESHD_OK) st = parse_header(R);
    if (st == MESHD_OK) st = plan(R);
    if (st != MESHD_OK) goto done;
    if (R->format == F_ASCII && !(R->loc = newlocale(LC_ALL_MASK, "C", (locale_t)0))) {
        st = nomem(R);
        goto done;
    }
    /* the fit check bounds these by the file size */
    R->nv = (size_t)R->ve->count;
    size_t vc = R->ve->ncols, fc = R->fe->ncols;
    R->pos = meshd_malloc_array(R->nv ? R->nv : 1, 3 * sizeof(double));
    R->vrow = vc ? meshd_malloc_array(R->nv ? R->nv : 1, vc * sizeof(double)) : NULL;
    R->face_vals = meshd_calloc(fc ? fc : 1, sizeof(double));
    if (!R->pos || (vc && !R->vrow) || !R->face_vals) {
        st = nomem(R);
        goto done;
    }
    if ((st = read_body(R)) == MESHD_OK) st = finish(R, out);
done:
    reader_free(R);
    meshd_free(R);
    return st;
}

meshd_status meshd_ply_read_file(const char *path, const meshd_read_limits *limits,
                                 meshd_mesh **out, meshd_run *run)
{
    FILE *f = fopen(path, "rb");
    if (!f) return meshd_fail(run, MESHD_E_IO, "cannot open %s: %s", path, strerror(errno));
    meshd_status st = MESHD_OK;
    struct stat sb;
    size_t cap = 1 << 16, len = 0;
    if (fstat(fileno(f), &sb) == 0 && S_ISREG(sb.st_mode) && sb.st_size > 0)
        cap = (size_t)sb.st_size + 1;   /* + 1: the read that sees the end */
    unsigned char *buf = meshd_malloc(cap);
    if (!buf) {
        st = meshd_fail(run, MESHD_E_NOMEM, "PLY: out of memory reading %s", path);
        goto done;
    }
    for (;;) {
        size_t n = fread(buf + len, 1, cap - len, f);
        len += n;
        if (len < cap) {
            if (ferror(f)) {
                st = meshd_fail(run, MESHD_E_IO, "error reading %s: %s", path, strerror(errno));
                goto done;
            }
            break;
        }
        unsigned char *nb = cap <= SIZE_MAX / 2 ? meshd_realloc(buf, 2 * cap) : NULL;
        if (!nb) {
            st = meshd_fail(run, MESHD_E_NOMEM, "PLY: out of memory reading %s", path);
            goto done;
        }
        buf = nb;
        cap *= 2;
    }
    st = meshd_ply_read(buf, len, limits, out, run);
done:
    meshd_free(buf);
    fclose(f);
    return st;
}
