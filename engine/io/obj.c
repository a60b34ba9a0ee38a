/* obj: Wavefront OBJ reader and writer (see obj.h).
 *
 * The reader is one pass over the text in blocks. A block always ends right after a
 * newline that ends a statement (one not escaped by a backslash), so the statement parser
 * needs no bounds checks: every scan stops at that newline. From memory, everything up to
 * the data's last such newline is one block parsed in place (no copy); from a file, blocks
 * of BLOCK_SIZE bytes are read and the partial statement at the end of each is carried
 * over to the next. The final unterminated statement is copied with a newline appended.
 * (128 KiB blocks: at this size glibc serves the buffer from its heap instead of a fresh
 * mmap on every call, and touching fresh pages costs more than a few more read calls.)
 *
 * Numbers go through the locale-free parser of number.c, which needs a token to end at
 * a byte ends_token accepts; the blocks guarantee one (the newline). The writer prints
 * through the shared buffered writer (outbuf.c) with number.c's shortest round-trip
 * formatter.
 *
 * Faces are resolved as they are read; a positive index may refer to a vertex defined
 * later, so such forward references are remembered (only those that could be the first
 * failure: a later face needs an entry only when it reaches further than every earlier
 * one) and checked once the vertex count is known, reporting the face's line. */
#include "io/obj.h"

#include <errno.h>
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

#define BLOCK_SIZE ((size_t)1 << 17)       /* bytes read from a file at a time */
#define MAX_STATEMENT ((size_t)64 << 20)   /* longest statement (with continuations) */
#define POLL_EVERY 16                      /* statements between progress/cancel polls */
#define MAX_INDEX INT32_MAX                /* vertices, texcoords and faces are int32 */

/* ---------------------------------------------------------------- tokens */

static inline bool is_digit(unsigned char c)
{
    return (unsigned)(c - '0') < 10u;
}

/* Bytes that never occur in a text OBJ file: C0 controls other than whitespace, DEL. */
static inline bool is_binary(unsigned char c)
{
    return (c < 0x20 && c != '\t' && c != '\n' && c != '\r' && c != '\v' && c != '\f') ||
           c == 0x7f;
}

/* Bytes that may follow a number or an index: whitespace, a comment, a continuation
 * backslash, or a NUL (which the caller then reports as binary data); the number parser's
 * own rule, so that a coordinate and an index end alike. */
static inline bool ends_token(unsigned char c)
{
    return meshd_number_ends(c);
}

/* [+-]digits as an OBJ index. Returns the position after it, or NULL without digits.
 * Values beyond the int32 range are clamped just past it so they stay detectable. */
static inline const char *parse_index(const char *p, int64_t *v)
{
    bool neg = *p == '-';
    if (neg || *p == '+') p++;
    if (!is_digit((unsigned char)*p)) return NULL;
    int64_t x = 0;
    for (; is_digit((unsigned char)*p); p++)
        if (x <= MAX_INDEX) x = 10 * x + (*p - '0');
    *v = neg ? -x : x;
    return p;
}

/* ---------------------------------------------------------------- parser state */

typedef struct fwd_ref {
    long line;        /* line of the face */
    int64_t index;    /* largest 1-based index the face used beyond the count so far */
} fwd_ref;

typedef struct fwd_list {
    fwd_ref *items;
    size_t count, cap;
} fwd_list;

typedef struct parser {
    meshd_run *run;
    size_t max_vertices, max_faces;   /* effective limits */
    bool user_vlimit, user_flimit;    /* the limit came from the caller */
    long line;                        /* line where the current statement starts */
    long cont;                        /* continuation lines inside it so far */
    unsigned long statements;
    size_t done_bytes, total_bytes;   /* progress: bytes before the current block */
    const char *block;                /* start of the current block */

    double *pos;                      /* 3 per vertex */
    size_t nv, cap_v;
    double *tc;                       /* 2 per vt, stored only while keep_tex */
    size_t nt, cap_t;                 /* nt counts every vt line */
    int32_t *tri;                     /* 3 per triangle, 0-based */
    size_t nf, cap_f;
    int32_t *ftc;                     /* 3 per triangle while keep_tex */
    size_t cap_ftc;
    bool keep_tex;                    /* every face so far had a vt on every corner */
    size_t polygons, dropped;
    fwd_list fv, ft;                  /* forward references to v and vt */
    meshd_status st;
} parser;

static void parser_free(parser *P)
{
    meshd_free(P->pos);
    meshd_free(P->tc);
    meshd_free(P->tri);
    meshd_free(P->ftc);
    meshd_free(P->fv.items);
    meshd_free(P->ft.items);
    P->pos = P->tc = NULL;
    P->tri = P->ftc = NULL;
    P->fv.items = P->ft.items = NULL;
}

/* Record a failure at the current statement's line ("line N: ..."); returns NULL so that
 * parse functions can `return failf(...)`. */
static const char *failf(parser *P, meshd_status code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static const char *failf(parser *P, meshd_status code, const char *fmt, ...)
{
    char msg[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    P->st = meshd_fail_line(P->run, code, P->line, "line %ld: %s", P->line, msg);
    return NULL;
}

static const char *fail_nomem(parser *P)
{
    return failf(P, MESHD_E_NOMEM, "out of memory reading OBJ (%zu vertices, %zu faces so far)",
                 P->nv, P->nf);
}

static const char *fail_binary(parser *P, unsigned char c)
{
    return failf(P, MESHD_E_INPUT, "not a text OBJ file (byte 0x%02x)", c);
}

/* The token at p for a message: up to ends_token, at most cap - 4 bytes, then "...". */
static void token_text(char *dst, size_t cap, const char *p)
{
    size_t n = 0;
    while (!ends_token((unsigned char)p[n]) && !is_binary((unsigned char)p[n]) && n + 4 < cap) {
        dst[n] = p[n];
        n++;
    }
    if (!ends_token((unsigned char)p[n]) && !is_binary((unsigned char)p[n])) {
        memcpy(dst + n, "...", 3);
        n += 3;
    }
    dst[n] = 0;
}

/* A malformed token at p: binary data when it holds a control byte, else what/kind. */
static const char *token_error(parser *P, const char *p, const char *what, const char *kind)
{
    for (const char *q = p;; q++) {
        if (is_binary((unsigned char)*q)) return fail_binary(P, (unsigned char)*q);
        if (ends_token((unsigned char)*q)) break;
    }
    char tok[40];
    token_text(tok, sizeof tok, p);
    return failf(P, MESHD_E_INPUT, "%s '%s' %s", what, tok, kind);
}

static const char *number_error(parser *P, const char *p, meshd_number_status ns,
                                const char *what)
{
    return token_error(P, p, what,
                       ns == MESHD_NUMBER_NONFINITE ? "is not a finite number" : "is not a number");
}

/* ---------------------------------------------------------------- statements */

/* Skip blanks and line continuations (a backslash right before the newline). */
static inline const char *skip_blank(parser *P, const char *p)
{
    for (;;) {
        unsigned char c = (unsigned char)*p;
        if (c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f') {
            p++;
        } else if (c == '\\' && p[1] == '\n') {
            p += 2;
            P->cont++;
        } else if (c == '\\' && p[1] == '\r' && p[2] == '\n') {
            p += 3;
            P->cont++;
        } else {
            return p;
        }
    }
}

/* Skip the rest of the statement (comments, ignored values, unknown statements) up to and
 * including its newline, checking that it is text. Advances the line count. */
static const char *end_statement(parser *P, const char *p)
{
    for (;;) {
        unsigned char c = (unsigned char)*p;
        if (c == '\n') {
            P->line += 1 + P->cont;
            P->cont = 0;
            return p + 1;
        }
        if (c == '\\' && p[1] == '\n') {
            p += 2;
            P->cont++;
        } else if (c == '\\' && p[1] == '\r' && p[2] == '\n') {
            p += 3;
            P->cont++;
        } else if (is_binary(c)) {
            return fail_binary(P, c);
        } else {
            p++;
        }
    }
}

static const char *parse_vertex(parser *P, const char *p)
{
    double xyz[3];
    for (int k = 0; k < 3; k++) {
        p = skip_blank(P, p);
        if (*p == '\n' || *p == '#')
            return failf(P, MESHD_E_INPUT, "vertex has %d coordinate%s, expected 3", k,
                         k == 1 ? "" : "s");
        meshd_number_status ns;
        const char *q = meshd_number_parse(p, &xyz[k], &ns);
        if (ns != MESHD_NUMBER_OK) return number_error(P, p, ns, "vertex coordinate");
        p = q;
    }
    if (P->nv >= P->max_vertices) {
        if (P->user_vlimit)
            return failf(P, MESHD_E_LIMIT, "more than %zu vertices (the max_vertices limit)",
                         P->max_vertices);
        return failf(P, MESHD_E_LIMIT, "more than %d vertices (int32 indices)", MAX_INDEX);
    }
    if (!meshd_array_reserve(&P->pos, &P->cap_v, P->nv + 1, 3 * sizeof(double))) return fail_nomem(P);
    memcpy(P->pos + 3 * P->nv, xyz, sizeof xyz);
    P->nv++;
    return end_statement(P, p);   /* w, or r g b colours, are ignored */
}

static const char *parse_texcoord(parser *P, const char *p)
{
    double uv[2] = {0, 0};
    for (int k = 0; k < 2; k++) {
        p = skip_blank(P, p);
        if (*p == '\n' || *p == '#') {
            if (k == 0) return failf(P, MESHD_E_INPUT, "texture coordinate has no u value");
            break;   /* v is optional */
        }
        meshd_number_status ns;
        const char *q = meshd_number_parse(p, &uv[k], &ns);
        if (ns != MESHD_NUMBER_OK) return number_error(P, p, ns, "texture coordinate");
        p = q;
    }
    if (P->nt >= MAX_INDEX)
        return failf(P, MESHD_E_LIMIT, "more than %d texture coordinates (int32 indices)",
                     MAX_INDEX);
    if (P->keep_tex) {
        if (!meshd_array_reserve(&P->tc, &P->cap_t, P->nt + 1, 2 * sizeof(double))) return fail_nomem(P);
        memcpy(P->tc + 2 * P->nt, uv, sizeof uv);
    }
    P->nt++;
    return end_statement(P, p);
}

/* A face without vt on every corner: texture coordinates are dropped for the whole mesh. */
static void drop_tex(parser *P)
{
    meshd_free(P->tc);
    meshd_free(P->ftc);
    P->tc = NULL;
    P->ftc = NULL;
    P->cap_t = P->cap_ftc = 0;
    P->keep_tex = false;
}

/* Digits of an index token for a message. */
static void index_text(char *dst, size_t cap, const char *p)
{
    size_t n = 0;
    if (*p == '-' || *p == '+') dst[n++] = *p++;
    while (is_digit((unsigned char)*p) && n + 4 < cap) dst[n++] = *p++;
    if (is_digit((unsigned char)*p)) {
        memcpy(dst + n, "...", 3);
        n += 3;
    }
    dst[n] = 0;
}

/* Turn a 1-based (or negative, relative) OBJ index into a 0-based one. Indices beyond
 * the count so far are forward references, checked at the end (largest kept in *fwd).
 * false when the index can never be valid (failure recorded). */
static bool resolve(parser *P, int64_t raw, const char *tok, bool tex, int64_t *fwd,
                    int32_t *out)
{
    size_t count = tex ? P->nt : P->nv;
    const char *what = tex ? "texture index" : "face index";
    if (raw == 0) {
        failf(P, MESHD_E_INPUT, "%s 0 is invalid (OBJ indices start at 1)", what);
        return false;
    }
    if (raw > MAX_INDEX || raw < -(int64_t)MAX_INDEX) {
        char t[40];
        index_text(t, sizeof t, tok);
        failf(P, MESHD_E_INPUT, "%s %s is out of range (more than %d)", what, t, MAX_INDEX);
        return false;
    }
    if (raw < 0) {
        if ((uint64_t)-raw > count) {
            failf(P, MESHD_E_INPUT, "%s %lld out of range (%zu %s before this line)", what,
                  (long long)raw, count, tex ? "texture coordinates" : "vertices");
            return false;
        }
        *out = (int32_t)((int64_t)count + raw);
    } else {
        if ((uint64_t)raw > count && raw > *fwd) *fwd = raw;
        *out = (int32_t)(raw - 1);
    }
    return true;
}

static bool note_forward(parser *P, fwd_list *l, int64_t index)
{
    /* a face reaching no further than an earlier one can never be the first failure */
    if (l->count && l->items[l->count - 1].index >= index) return true;
    if (!meshd_array_reserve(&l->items, &l->cap, l->count + 1, sizeof *l->items)) {
        fail_nomem(P);
        return false;
    }
    l->items[l->count++] = (fwd_ref){.line = P->line, .index = index};
    return true;
}

/* Add triangle (a, b, c) with texcoords (ta, tb, tc) unless it repeats a vertex. */
static bool emit(parser *P, int32_t a, int32_t b, int32_t c, int32_t ta, int32_t tb, int32_t tc)
{
    if (a == b || b == c || a == c) {
        P->dropped++;
        return true;
    }
    if (P->nf >= P->max_faces) {
        if (P->user_flimit)
            failf(P, MESHD_E_LIMIT, "more than %zu triangles (the max_faces limit)", P->max_faces);
        else
            failf(P, MESHD_E_LIMIT, "more than %d triangles (int32 indices)", MAX_INDEX);
        return false;
    }
    if (!meshd_array_reserve(&P->tri, &P->cap_f, P->nf + 1, 3 * sizeof(int32_t))) {
        fail_nomem(P);
        return false;
    }
    int32_t *t = P->tri + 3 * P->nf;
    t[0] = a;
    t[1] = b;
    t[2] = c;
    if (P->keep_tex) {
        if (!meshd_array_reserve(&P->ftc, &P->cap_ftc, P->nf + 1, 3 * sizeof(int32_t))) {
            fail_nomem(P);
            return false;
        }
        t = P->ftc + 3 * P->nf;
        t[0] = ta;
        t[1] = tb;
        t[2] = tc;
    }
    P->nf++;
    return true;
}

static const char *corner_error(parser *P, const char *tok)
{
    return token_error(P, tok, "face corner", "is malformed (expected v, v/vt, v//vn or v/vt/vn)");
}

/* f v1[/vt1[/vn1]] v2... : polygons are fanned from the first corner. */
static const char *parse_face(parser *P, const char *p)
{
    int32_t v0 = 0, vp = 0, t0 = -1, tp = -1;
    size_t corners = 0;
    int64_t fwd_v = 0, fwd_t = 0;
    for (;;) {
        p = skip_blank(P, p);
        if (*p == '\n' || *p == '#') break;
        const char *tok = p;
        int64_t raw;
        int32_t vi, ti = -1;
        const char *q = parse_index(p, &raw);
        if (!q) return corner_error(P, tok);
        if (!resolve(P, raw, p, false, &fwd_v, &vi)) return NULL;
        p = q;
        if (*p == '/') {
            p++;
            if (*p != '/' && !ends_token((unsigned char)*p)) {
                q = parse_index(p, &raw);
                if (!q) return corner_error(P, tok);
                if (!resolve(P, raw, p, true, &fwd_t, &ti)) return NULL;
                p = q;
            }
            if (*p == '/') {
                p++;
                if (!ends_token((unsigned char)*p)) {
                    q = parse_index(p, &raw);   /* vn: syntax only, normals are not kept */
                    if (!q) return corner_error(P, tok);
                    p = q;
                }
            }
        }
        if (!ends_token((unsigned char)*p)) return corner_error(P, tok);
        if (ti < 0 && P->keep_tex) drop_tex(P);
        corners++;
        if (corners == 1) {
            v0 = vi;
            t0 = ti;
        } else if (corners >= 3 && !emit(P, v0, vp, vi, t0, tp, ti)) {
            return NULL;
        }
        vp = vi;
        tp = ti;
    }
    if (corners < 3)
        return failf(P, MESHD_E_INPUT, "face has %zu corner%s, at least 3 needed", corners,
                     corners == 1 ? "" : "s");
    if (corners > 3) P->polygons++;
    if (fwd_v && !note_forward(P, &P->fv, fwd_v)) return NULL;
    if (fwd_t && !note_forward(P, &P->ft, fwd_t)) return NULL;
    return end_statement(P, p);
}

/* Parse the complete statements in [p, end); end[-1] is a statement-ending newline. */
static meshd_status parse_block(parser *P, const char *p, const char *end)
{
    P->block = p;
    while (p < end) {
        if (++P->statements % POLL_EVERY == 0) {
            meshd_status st = meshd_run_poll(P->run, P->done_bytes + (size_t)(p - P->block),
                                             P->total_bytes);
            if (st != MESHD_OK) return P->st = st;
        }
        const char *s = skip_blank(P, p);
        unsigned char c = (unsigned char)s[0];
        if (c == 'v') {
            unsigned char d = (unsigned char)s[1];
            if (ends_token(d) && d != '\0')
                p = parse_vertex(P, s + 1);
            else if (d == 't' && ends_token((unsigned char)s[2]) && s[2] != '\0')
                p = parse_texcoord(P, s + 2);
            else
                p = end_statement(P, s);   /* vn, vp, ... */
        } else if (c == 'f' && ends_token((unsigned char)s[1]) && s[1] != '\0') {
            p = parse_face(P, s + 1);
        } else if (c == '\n') {
            P->line += 1 + P->cont;
            P->cont = 0;
            p = s + 1;
        } else {
            p = end_statement(P, s);       /* comments, o g s usemtl mtllib l p ... */
        }
        if (!p) return P->st;
    }
    return MESHD_OK;
}

/* ---------------------------------------------------------------- blocks */

/* Whether the newline at b[i] is escaped by a backslash (a line continuation). */
static bool escaped(const char *b, size_t i)
{
    if (i >= 1 && b[i - 1] == '\\') return true;
    return i >= 2 && b[i - 1] == '\r' && b[i - 2] == '\\';
}

/* Length of the prefix of b that ends with a statement-ending newline; 0 when none. */
static size_t find_cut(const char *b, size_t len)
{
    for (size_t i = len; i > 0; i--)
        if (b[i - 1] == '\n' && !escaped(b, i - 1)) return i;
    return 0;
}

/* Rank of each referenced vertex among the referenced ones, from a bitmap: word w of the
 * bitmap holds vertices 64w .. 64w+63, before[w] counts the set bits in earlier words. */
static inline int32_t vertex_rank(const uint64_t *bits, const uint32_t *before, int32_t v)
{
    uint64_t w = bits[v >> 6] & ((UINT64_C(2) << (v & 63)) - 1);
    return (int32_t)(before[v >> 6] + (uint32_t)__builtin_popcountll(w)) - 1;
}

/* The parsed arrays become the mesh: unreferenced vertices are dropped (order kept). */
static meshd_status finish(parser *P, meshd_mesh **out)
{
    if (P->nf == 0) {
        if (P->dropped)
            return meshd_fail(P->run, MESHD_E_INPUT,
                              "no faces: all %zu triangles repeat a vertex", P->dropped);
        return meshd_fail(P->run, MESHD_E_INPUT, "no faces (%zu vertices)", P->nv);
    }
    const fwd_ref *bv = NULL, *bt = NULL;
    for (size_t i = 0; i < P->fv.count && !bv; i++)
        if ((uint64_t)P->fv.items[i].index > P->nv) bv = &P->fv.items[i];
    for (size_t i = 0; i < P->ft.count && !bt; i++)
        if ((uint64_t)P->ft.items[i].index > P->nt) bt = &P->ft.items[i];
    if (bv && (!bt || bv->line <= bt->line))
        return meshd_fail_line(P->run, MESHD_E_INPUT, bv->line,
                               "line %ld: face index %lld out of range (%zu vertices)", bv->line,
                               (long long)bv->index, P->nv);
    if (bt)
        return meshd_fail_line(P->run, MESHD_E_INPUT, bt->line,
                               "line %ld: texture index %lld out of range (%zu texture "
                               "coordinates)",
                               bt->line, (long long)bt->index, P->nt);

    size_t words = (P->nv + 63) / 64;
    meshd_mesh *m = meshd_calloc(1, sizeof *m);
    uint64_t *bits = meshd_calloc(words, sizeof *bits);
    if (!m || !bits) {
        meshd_free(m);
        meshd_free(bits);
        return meshd_fail(P->run, MESHD_E_NOMEM, "out of memory reading OBJ (%zu vertices)",
                          P->nv);
    }
    for (size_t i = 0; i < 3 * P->nf; i++)
        bits[(uint32_t)P->tri[i] >> 6] |= UINT64_C(1) << (P->tri[i] & 63);
    size_t used = 0;
    for (size_t w = 0; w < words; w++) used += (size_t)__builtin_popcountll(bits[w]);
    if (used < P->nv) {
        /* new index = rank among the referenced vertices: set bits before it in the
         * bitmap, from one prefix count per 64 vertices (0.06 bytes per vertex) */
        uint32_t *before = meshd_malloc_array(words, sizeof *before);
        if (!before) {
            meshd_free(m);
            meshd_free(bits);
            return meshd_fail(P->run, MESHD_E_NOMEM, "out of memory reading OBJ (%zu vertices)",
                              P->nv);
        }
        uint32_t acc = 0;
        for (size_t w = 0; w < words; w++) {
            before[w] = acc;
            acc += (uint32_t)__builtin_popcountll(bits[w]);
        }
        size_t k = 0;
        for (size_t v = 0; v < P->nv; v++)
            if (bits[v >> 6] >> (v & 63) & 1) {
                if (k != v) memcpy(P->pos + 3 * k, P->pos + 3 * v, 3 * sizeof(double));
                k++;
            }
        for (size_t i = 0; i < 3 * P->nf; i++) P->tri[i] = vertex_rank(bits, before, P->tri[i]);
        meshd_free(before);
    }
    meshd_free(bits);

    m->vertex_count = used;
    m->face_count = P->nf;
    m->unreferenced_vertices = P->nv - used;
    m->polygons_triangulated = P->polygons;
    m->dropped_faces = P->dropped;
    /* give the doubling slack back; a failed shrink keeps the larger block */
    double *pos = meshd_realloc(P->pos, used * 3 * sizeof(double));
    m->positions = pos ? pos : P->pos;
    int32_t *tri = meshd_realloc(P->tri, P->nf * 3 * sizeof(int32_t));
    m->faces = tri ? tri : P->tri;
    P->pos = NULL;
    P->tri = NULL;
    if (P->keep_tex) {
        m->texcoord_count = P->nt;
        double *tc = meshd_realloc(P->tc, P->nt * 2 * sizeof(double));
        m->texcoords = tc ? tc : P->tc;
        int32_t *ftc = meshd_realloc(P->ftc, P->nf * 3 * sizeof(int32_t));
        m->face_texcoords = ftc ? ftc : P->ftc;
        P->tc = NULL;
        P->ftc = NULL;
    }
    *out = m;
    return MESHD_OK;
}

/* Parse the last, unterminated statement tail[0..n): copied with a newline appended (and
 * a trailing continuation backslash removed) so that it ends like every other block. */
static meshd_status parse_tail(parser *P, const char *tail, size_t n)
{
    if (n == 0) return MESHD_OK;
    if (n > MAX_STATEMENT) {
        for (size_t i = 0; i < n; i++)
            if (is_binary((unsigned char)tail[i])) {
                fail_binary(P, (unsigned char)tail[i]);
                return P->st;
            }
        failf(P, MESHD_E_LIMIT, "statement longer than %zu MiB", MAX_STATEMENT >> 20);
        return P->st;
    }
    char *b = meshd_malloc(n + 1);
    if (!b) {
        fail_nomem(P);
        return P->st;
    }
    memcpy(b, tail, n);
    if (b[n - 1] == '\\')
        b[n - 1] = ' ';
    else if (n >= 2 && b[n - 1] == '\r' && b[n - 2] == '\\')
        b[n - 2] = ' ';
    else if (b[n - 1] == '\n')   /* "\\\n" at the very end: the newline is escaped */
        b[n - 2 - (n >= 3 && b[n - 2] == '\r')] = ' ';
    b[n] = '\n';
    meshd_status st = parse_block(P, b, b + n + 1);
    meshd_free(b);
    return st;
}

/* Memory: every complete statement is parsed in place (the data's last statement-ending
 * newline is the block's end), only the unterminated tail is copied. */
static meshd_status read_memory(parser *P, const char *data, size_t size)
{
    size_t start = 0;
    if (size >= 3 && memcmp(data, "\xEF\xBB\xBF", 3) == 0) start = 3;
    P->done_bytes = start;
    size_t cut = start + find_cut(data + start, size - start);
    meshd_status st = parse_block(P, data + start, data + cut);
    if (st != MESHD_OK) return st;
    P->done_bytes = cut;
    return parse_tail(P, data + cut, size - cut);
}

/* File: BLOCK_SIZE bytes at a time; the statement cut at the end of a block is carried
 * over to the next; a statement longer than a block grows the buffer. */
static meshd_status read_blocks(parser *P, FILE *f, const char *name)
{
    size_t cap = BLOCK_SIZE;
    if (P->total_bytes > 0 && P->total_bytes < cap) cap = P->total_bytes + 1;
    if (cap < 64) cap = 64;
    char *buf = meshd_malloc(cap);
    if (!buf) {
        fail_nomem(P);
        return P->st;
    }
    meshd_status st = MESHD_OK;
    size_t len = 0;
    bool eof = false, bom_checked = false;
    for (;;) {
        if (!eof) {
            size_t want = cap - len, n = fread(buf + len, 1, want, f);
            if (n < want) {
                if (ferror(f)) {
                    st = meshd_fail(P->run, MESHD_E_IO, "error reading %s: %s", name,
                                    strerror(errno));
                    goto done;
                }
                eof = true;
            }
            len += n;
        }
        if (!bom_checked && (len >= 3 || eof)) {
            bom_checked = true;
            if (len >= 3 && memcmp(buf, "\xEF\xBB\xBF", 3) == 0) {
                memmove(buf, buf + 3, len - 3);
                len -= 3;
                P->done_bytes += 3;
            }
        }
        size_t cut = find_cut(buf, len);
        if (cut > 0) {
            if ((st = parse_block(P, buf, buf + cut)) != MESHD_OK) goto done;
            P->done_bytes += cut;
            memmove(buf, buf + cut, len - cut);
            len -= cut;
        }
        if (eof) {
            st = parse_tail(P, buf, len);
            goto done;
        }
        if (cut == 0 && len == cap) {
            /* one statement fills the buffer: binary data, or a huge polygon */
            for (size_t i = 0; i < len; i++)
                if (is_binary((unsigned char)buf[i])) {
                    fail_binary(P, (unsigned char)buf[i]);
                    st = P->st;
                    goto done;
                }
            if (cap >= MAX_STATEMENT) {
                failf(P, MESHD_E_LIMIT, "statement longer than %zu MiB", MAX_STATEMENT >> 20);
                st = P->st;
                goto done;
            }
            char *nb = meshd_realloc(buf, 2 * cap);
            if (!nb) {
                fail_nomem(P);
                st = P->st;
                goto done;
            }
            buf = nb;
            cap *= 2;
        }
    }
done:
    meshd_free(buf);
    return st;
}

/* Either data/size (f NULL) or the file f. */
static meshd_status read_obj(const char *data, size_t size, FILE *f, size_t total,
                             const char *name, const meshd_read_limits *limits,
                             meshd_mesh **out, meshd_run *run)
{
    parser P = {.run = run, .line = 1, .keep_tex = true, .total_bytes = total};
    P.max_vertices = P.max_faces = MAX_INDEX;
    if (limits && limits->max_vertices && limits->max_vertices < P.max_vertices) {
        P.max_vertices = limits->max_vertices;
        P.user_vlimit = true;
    }
    if (limits && limits->max_faces && limits->max_faces < P.max_faces) {
        P.max_faces = limits->max_faces;
        P.user_flimit = true;
    }
    meshd_status st = meshd_run_poll(run, 0, total);
    if (st == MESHD_OK) st = f ? read_blocks(&P, f, name) : read_memory(&P, data, size);
    if (st == MESHD_OK) st = meshd_run_poll(run, total, total);
    if (st == MESHD_OK) st = finish(&P, out);
    parser_free(&P);
    return st;
}

meshd_status meshd_obj_read(const char *data, size_t size, const meshd_read_limits *limits,
                            meshd_mesh **out, meshd_run *run)
{
    if (!data) size = 0;
    return read_obj(data ? data : "", size, NULL, size, "OBJ data", limits, out, run);
}

meshd_status meshd_obj_read_file(const char *path, const meshd_read_limits *limits,
                                 meshd_mesh **out, meshd_run *run)
{
    FILE *f = fopen(path, "rb");
    if (!f) return meshd_fail(run, MESHD_E_IO, "cannot open %s: %s", path, strerror(errno));
    struct stat sb;
    size_t total = 0;
    if (fstat(fileno(f), &sb) == 0 && S_ISREG(sb.st_mode) && sb.st_size > 0)
        total = (size_t)sb.st_size;
    meshd_status st = read_obj(NULL, 0, f, total, path, limits, out, run);
    fclose(f);
    return st;
}


/* ---------------------------------------------------------------- writer */

/* A number for vt/vn lines: non-finite values (which OBJ cannot carry) become 0. */
static void put_attr(meshd_outbuf *o, double x)
{
    meshd_outbuf_number(o, isfinite(x) ? x : 0.0);
}

meshd_status meshd_obj_write(FILE *f, const meshd_mesh *m, meshd_run *run)
{
    char *mem = meshd_malloc(MESHD_OUTBUF_SIZE);
    if (!mem) return meshd_fail(run, MESHD_E_NOMEM, "out of memory writing OBJ");
    meshd_outbuf ob, *o = &ob;
    meshd_outbuf_init(o, f, mem, MESHD_OUTBUF_SIZE);
    meshd_status st = MESHD_OK;
    const meshd_field *uv = meshd_mesh_field(m, false, "uv");
    if (uv && uv->dims != 2) uv = NULL;
    const meshd_field *nf = meshd_mesh_field(m, false, "normal");
    if (nf && nf->dims != 3) nf = NULL;
    /* a "uv" field is the newer parameterization: it wins over texcoords read from a file */
    bool corner_tex = !uv && m->texcoords && m->face_texcoords;
    size_t total = m->vertex_count + m->face_count, done = 0;

    meshd_outbuf_str(o, "# meshd: ");
    meshd_outbuf_uint(o, m->vertex_count);
    meshd_outbuf_str(o, " vertices, ");
    meshd_outbuf_uint(o, m->face_count);
    meshd_outbuf_str(o, " triangles\n");
    for (size_t v = 0; v < m->vertex_count; v++, done++) {
        if ((st = meshd_run_poll(run, done, total)) != MESHD_OK) goto out;
        const double *x = m->positions + 3 * v;
        meshd_outbuf_str(o, "v ");
        meshd_outbuf_number(o, x[0]);
        meshd_outbuf_char(o, ' ');
        meshd_outbuf_number(o, x[1]);
        meshd_outbuf_char(o, ' ');
        meshd_outbuf_number(o, x[2]);
        meshd_outbuf_char(o, '\n');
    }
    if (uv || corner_tex) {
        size_t nt = uv ? m->vertex_count : m->texcoord_count;
        const double *t = uv ? uv->data : m->texcoords;
        for (size_t i = 0; i < nt; i++) {
            meshd_outbuf_str(o, "vt ");
            put_attr(o, t[2 * i]);
            meshd_outbuf_char(o, ' ');
            put_attr(o, t[2 * i + 1]);
            meshd_outbuf_char(o, '\n');
        }
    }
    if (nf) {
        for (size_t v = 0; v < m->vertex_count; v++) {
            const double *n = nf->data + 3 * v;
            meshd_outbuf_str(o, "vn ");
            put_attr(o, n[0]);
            meshd_outbuf_char(o, ' ');
            put_attr(o, n[1]);
            meshd_outbuf_char(o, ' ');
            put_attr(o, n[2]);
            meshd_outbuf_char(o, '\n');
        }
    }
    for (size_t fi = 0; fi < m->face_count; fi++, done++) {
        if ((st = meshd_run_poll(run, done, total)) != MESHD_OK) goto out;
        meshd_outbuf_char(o, 'f');
        for (int k = 0; k < 3; k++) {
            uint64_t v = (uint64_t)m->faces[3 * fi + k] + 1;
            meshd_outbuf_char(o, ' ');
            meshd_outbuf_uint(o, v);
            if (uv || corner_tex) {
                meshd_outbuf_char(o, '/');
                meshd_outbuf_uint(o, uv ? v : (uint64_t)m->face_texcoords[3 * fi + k] + 1);
            }
            if (nf) {
                meshd_outbuf_str(o, (uv || corner_tex) ? "/" : "//");
                meshd_outbuf_uint(o, v);
            }
        }
        meshd_outbuf_char(o, '\n');
    }
    int err = meshd_outbuf_end(o);
    if (err) st = meshd_fail(run, MESHD_E_IO, "error writing OBJ: %s", strerror(err));
out:
    /* canceled: what is still buffered is dropped */
    meshd_free(mem);
    return st;
}
