/* isotropic: Botsch-Kobbelt remeshing of a manifold piece (see isotropic.h).
 *
 * The mesh is a half-edge structure with explicit twins (a collapse re-pairs the two
 * outer halves of each triangle it removes). Deleted elements are marked and dropped when
 * the result is written. Boundary half-edges have face -1; a boundary vertex keeps a
 * boundary half-edge as its outgoing one, so a walk around it starts at the boundary. */
#include "algo/isotropic.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "algo/curvature.h"
#include "halfedge.h"
#include "unionfind.h"
#include "vec3.h"

#define V_FEATURE 1   /* on a boundary or sharp edge */
#define V_CORNER 2    /* where features do not continue: never moves, never goes */
#define V_DEAD 4
#define MAX_RING 64   /* a vertex with more neighbours is left as it is */
#define MAX_VERTICES 20000000
#define SLIVER_SINE 0.0872    /* sin 5 degrees */
#define SMALL_SINE 0.2588     /* sin 15 degrees */
#define SIZING_SMOOTHING 5    /* passes over the input's curvature */
#define CHORD_ERROR 0.2       /* target lengths a collapse may move the surface at its vertex */
#define MIN_CREASE 3          /* target lengths: a shorter crease is scan noise, not a feature */

typedef struct hm {
    /* vertices */
    double *p;
    double *len;        /* target edge length at the vertex */
    int32_t *vh;        /* an outgoing half-edge (the boundary one on a boundary) */
    int32_t *hint;      /* the input triangle (feature segment) it was last projected on, or -1 */
    uint8_t *vflag;
    size_t nv, cv;
    /* half-edges */
    int32_t *to, *next, *prev, *twin, *hf;
    uint8_t *feat;      /* the edge is a boundary or sharp edge (both halves) */
    size_t nh, ch;
    /* faces */
    int32_t *fh;        /* -1: deleted */
    size_t nf, cf;
    bool failed;        /* an allocation failed */
} hm;

/* ---- growing arrays ---- */

/* The capacity for need elements: cap, or doubled from it (64 at first) until need fits. */
static size_t capacity(size_t cap, size_t need)
{
    size_t c = cap ? cap : 64;
    while (c < need) c *= 2;
    return c;
}

static bool resize(void *a, size_t count, size_t size)
{
    void *n = meshd_realloc(*(void **)a, count * size);
    if (!n) return false;
    *(void **)a = n;
    return true;
}

static int32_t new_vertex(hm *m, const double *p, double len, uint8_t flag)
{
    if (m->nv == m->cv) { /* every vertex array to one new capacity */
        size_t c = capacity(m->cv, m->nv + 1);
        if (!resize(&m->p, c, 3 * sizeof(double)) || !resize(&m->len, c, sizeof(double)) ||
            !resize(&m->vh, c, sizeof(int32_t)) || !resize(&m->hint, c, sizeof(int32_t)) ||
            !resize(&m->vflag, c, 1)) {
            m->failed = true;
            return -1;
        }
        m->cv = c;
    }
    int32_t v = (int32_t)m->nv++;
    memcpy(m->p + 3 * v, p, 3 * sizeof(double));
    m->len[v] = len;
    m->vh[v] = -1;
    m->hint[v] = -1;
    m->vflag[v] = flag;
    return v;
}

static int32_t new_halfedges(hm *m, size_t n)
{
    size_t need = m->nh + n;
    if (need > m->ch) {
        size_t c = capacity(m->ch, need);
        if (!resize(&m->to, c, sizeof(int32_t)) || !resize(&m->next, c, sizeof(int32_t)) ||
            !resize(&m->prev, c, sizeof(int32_t)) || !resize(&m->twin, c, sizeof(int32_t)) ||
            !resize(&m->hf, c, sizeof(int32_t)) || !resize(&m->feat, c, 1)) {
            m->failed = true;
            return -1;
        }
        m->ch = c;
    }
    int32_t h = (int32_t)m->nh;
    m->nh = need;
    /* dead until used (a split on the boundary uses 4 of its 6) */
    for (size_t i = (size_t)h; i < need; i++) m->feat[i] = 0, m->hf[i] = m->to[i] = m->twin[i] = m->next[i] = m->prev[i] = -1;
    return h;
}

static int32_t new_face(hm *m)
{
    if (m->nf == m->cf) {
        size_t c = capacity(m->cf, m->nf + 1);
        if (!resize(&m->fh, c, sizeof(int32_t))) {
            m->failed = true;
            return -1;
        }
        m->cf = c;
    }
    m->fh[m->nf] = -1; /* dead until used */
    return (int32_t)m->nf++;
}

static void hm_free(hm *m)
{
    meshd_free(m->p);
    meshd_free(m->len);
    meshd_free(m->vh);
    meshd_free(m->vflag);
    meshd_free(m->hint);
    meshd_free(m->to);
    meshd_free(m->next);
    meshd_free(m->prev);
    meshd_free(m->twin);
    meshd_free(m->hf);
    meshd_free(m->feat);
    meshd_free(m->fh);
}

/* ---- navigation ---- */

static inline int32_t from(const hm *m, int32_t h)
{
    return m->to[m->twin[h]];
}

static inline bool boundary_h(const hm *m, int32_t h)
{
    return m->hf[h] < 0;
}

static inline bool boundary_edge(const hm *m, int32_t h)
{
    return m->hf[h] < 0 || m->hf[m->twin[h]] < 0;
}

/* The next outgoing half-edge of the vertex around it. */
static inline int32_t rotate(const hm *m, int32_t h)
{
    return m->next[m->twin[h]];
}

/* The outgoing half-edges of v, at most MAX_RING; -1 when it has more. */
static int ring(const hm *m, int32_t v, int32_t *out)
{
    int32_t h = m->vh[v], h0 = h;
    int n = 0;
    if (h < 0) return 0;
    do {
        if (n == MAX_RING) return -1;
        out[n++] = h;
        h = rotate(m, h);
    } while (h != h0);
    return n;
}

static bool on_boundary(const hm *m, int32_t v)
{
    return m->vh[v] >= 0 && boundary_h(m, m->vh[v]);
}

/* Make v's outgoing half-edge its boundary one when it has one. */
static void adjust_outgoing(hm *m, int32_t v)
{
    int32_t hs[MAX_RING];
    int n = ring(m, v, hs);
    for (int i = 0; i < n; i++)
        if (boundary_h(m, hs[i])) {
            m->vh[v] = hs[i];
            return;
        }
}

static void face_normal(const hm *m, int32_t h, double *n)
{
    const double *a = m->p + 3 * from(m, h), *b = m->p + 3 * m->to[h], *c = m->p + 3 * m->to[m->next[h]];
    double e1[3], e2[3];
    meshd_sub3(e1, b, a);
    meshd_sub3(e2, c, a);
    meshd_cross3(n, e1, e2);
}

/* The normal of a vertex from its ring's k outgoing half-edges hs. */
static void vertex_normal(const hm *m, const int32_t *hs, int k, double *n)
{
    n[0] = n[1] = n[2] = 0;
    for (int i = 0; i < k; i++) {
        if (boundary_h(m, hs[i])) continue;
        double f[3];
        face_normal(m, hs[i], f);
        for (int c = 0; c < 3; c++) n[c] += f[c];
    }
    meshd_normalize3(n);
}

/* ---- building from the piece ---- */

typedef struct dedge {
    int32_t lo, hi, h;
} dedge;

static int cmp_dedge(const void *x, const void *y)
{
    const dedge *a = x, *b = y;
    if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
    if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
    return 0;
}

static meshd_status build(hm *m, const meshd_mesh *in, meshd_run *run)
{
    size_t nv = in->vertex_count, nf = in->face_count, nc = 3 * nf;
    for (size_t v = 0; v < nv; v++) new_vertex(m, in->positions + 3 * v, 0, 0);
    for (size_t f = 0; f < nf; f++) new_face(m);
    dedge *d = meshd_malloc_array(nc, sizeof *d);
    if (m->failed || !d || new_halfedges(m, nc) < 0) {
        meshd_free(d);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for %zu faces", nf);
    }
    for (size_t f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            int32_t h = (int32_t)(3 * f + k), a = in->faces[3 * f + k], b = in->faces[3 * f + (k + 1) % 3];
            m->to[h] = b;
            m->next[h] = (int32_t)(3 * f + (k + 1) % 3);
            m->prev[h] = (int32_t)(3 * f + (k + 2) % 3);
            m->hf[h] = (int32_t)f;
            m->twin[h] = -1;
            m->vh[a] = h;
            d[h] = (dedge){a < b ? a : b, a < b ? b : a, h};
        }
    for (size_t f = 0; f < nf; f++) m->fh[f] = (int32_t)(3 * f);
    qsort(d, nc, sizeof *d, cmp_dedge);
    size_t nb = 0;
    for (size_t i = 0; i < nc; i++) {
        if (i + 1 < nc && cmp_dedge(&d[i], &d[i + 1]) == 0) {
            m->twin[d[i].h] = d[i + 1].h;
            m->twin[d[i + 1].h] = d[i].h;
            i++;
        } else {
            nb++;
        }
    }
    meshd_free(d);
    /* boundary half-edges: the missing twins, linked along their loops */
    int32_t b0 = new_halfedges(m, nb);
    int32_t *bout = meshd_malloc_array(nv ? nv : 1, sizeof *bout);
    if (b0 < 0 || !bout) {
        meshd_free(bout);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for %zu boundary edges", nb);
    }
    int32_t b = b0;
    for (size_t h = 0; h < nc; h++) {
        if (m->twin[h] >= 0) continue;
        m->twin[h] = b;
        m->twin[b] = (int32_t)h;
        m->to[b] = m->to[m->prev[h]]; /* h: a -> b (a is its face's previous corner); b: b -> a */
        m->hf[b] = -1;
        m->feat[b] = m->feat[h] = 1;
        b++;
    }
    for (int32_t h = b0; h < b; h++) bout[from(m, h)] = h;
    for (int32_t h = b0; h < b; h++) {
        m->next[h] = bout[m->to[h]];
        m->prev[bout[m->to[h]]] = h;
    }
    for (int32_t h = b0; h < b; h++) m->vh[from(m, h)] = h;
    meshd_free(bout);
    return MESHD_OK;
}

/* ---- features ---- */

static double face_min_sine(const hm *m, int32_t h)
{
    return meshd_sin_min_angle(m->p + 3 * from(m, h), m->p + 3 * m->to[h], m->p + 3 * m->to[m->next[h]]);
}

/* The cosine of the angle between the normals of h's two faces; 1 (not sharp) where one
 * is a sliver, whose normal says little (beast's fans of needles made thousands of false
 * creases). */
static double dihedral_cos(const hm *m, int32_t h)
{
    double n1[3], n2[3];
    if (face_min_sine(m, h) < SLIVER_SINE || face_min_sine(m, m->twin[h]) < SLIVER_SINE) return 1;
    face_normal(m, h, n1);
    face_normal(m, m->twin[h], n2);
    if (meshd_normalize3(n1) || meshd_normalize3(n2)) return 1;
    return meshd_dot3(n1, n2);
}

/* Unmark the sharp edges of creases shorter than min_length in all (a crease: sharp edges
 * joined at their vertices). A scan's noise makes sharp edges one or a few at a time, and
 * each pinned the remesher into slivers (the bunny's smallest angle was 1.3 degrees, beast's
 * 0.4); a CAD part's creases run for many target lengths. Returns MESHD_E_NOMEM or OK. */
static meshd_status drop_short_creases(hm *m, double min_length)
{
    int32_t *root = meshd_malloc_array(m->nv, sizeof *root);
    double *length = meshd_calloc(m->nv, sizeof *length);
    meshd_status st = root && length ? MESHD_OK : MESHD_E_NOMEM;
    if (!st) {
        for (int32_t v = 0; v < (int32_t)m->nv; v++) root[v] = v;
        for (int32_t h = 0; h < (int32_t)m->nh; h++)
            if (h < m->twin[h] && m->feat[h] && !boundary_edge(m, h)) meshd_uf_union(root, from(m, h), m->to[h]);
        for (int32_t h = 0; h < (int32_t)m->nh; h++)
            if (h < m->twin[h] && m->feat[h] && !boundary_edge(m, h))
                length[meshd_uf_find(root, from(m, h))] += meshd_dist3(m->p + 3 * from(m, h), m->p + 3 * m->to[h]);
        for (int32_t h = 0; h < (int32_t)m->nh; h++)
            if (m->feat[h] && !boundary_edge(m, h) && length[meshd_uf_find(root, from(m, h))] < min_length)
                m->feat[h] = 0;
    }
    meshd_free(root);
    meshd_free(length);
    return st;
}

/* Mark sharp edges (but those of creases shorter than min_crease) and the feature and
 * corner vertices; the feature edges in *n. MESHD_E_NOMEM or OK. */
static meshd_status mark_features(hm *m, double feature_angle_deg, double min_crease, size_t *n,
                                  size_t *corners)
{
    double c = cos(feature_angle_deg * M_PI / 180);
    for (int32_t h = 0; h < (int32_t)m->nh; h++) {
        int32_t t = m->twin[h];
        if (h < t && !boundary_edge(m, h) && feature_angle_deg < 180 && dihedral_cos(m, h) < c)
            m->feat[h] = m->feat[t] = 1;
    }
    if (drop_short_creases(m, min_crease)) return MESHD_E_NOMEM;
    *n = 0;
    for (int32_t h = 0; h < (int32_t)m->nh; h++) *n += h < m->twin[h] && m->feat[h];
    *corners = 0;
    for (int32_t v = 0; v < (int32_t)m->nv; v++) {
        int32_t hs[MAX_RING];
        int k = ring(m, v, hs), nfeat = 0;
        for (int i = 0; i < k; i++) nfeat += m->feat[hs[i]];
        if (nfeat) m->vflag[v] |= V_FEATURE;
        if (k < 0 || (nfeat && nfeat != 2)) m->vflag[v] |= V_CORNER, ++*corners;
    }
    return MESHD_OK;
}

/* ---- the input surface: nearest points through a uniform grid ---- */

typedef struct surface {
    const meshd_mesh *m;
    const double *kappa;      /* adaptive: per input vertex, else NULL */
    double lo[3], cell;
    int32_t n[3];
    uint32_t *start;          /* per cell: triangles tri[start[c] .. start[c+1]) */
    int32_t *tri;
    double *sphere;           /* per input triangle: a bounding sphere (centre, radius) */
    uint32_t *sstart;         /* per cell: feature segments seg[sstart[c] .. ) */
    int32_t *seg;             /* 2 input vertices per segment, indices into segs */
    int32_t *segs;
    int32_t *line;            /* per segment: its line (segments joined at vertices of two) */
    size_t nsegs;
} surface;

static size_t cell_index(const surface *s, int32_t x, int32_t y, int32_t z)
{
    return ((size_t)z * (size_t)s->n[1] + (size_t)y) * (size_t)s->n[0] + (size_t)x;
}

static void cell_of(const surface *s, const double *p, int32_t *c)
{
    for (int k = 0; k < 3; k++) {
        double t = floor((p[k] - s->lo[k]) / s->cell);
        c[k] = t < 0 ? 0 : t >= s->n[k] ? s->n[k] - 1 : (int32_t)t;
    }
}

/* Bucket items (triangles: 3 vertices each; segments: 2) by the cells their boxes cover. */
static meshd_status bucket(const surface *s, const int32_t *items, size_t count, int per, uint32_t **start,
                           int32_t **list, meshd_run *run)
{
    size_t cells = (size_t)s->n[0] * s->n[1] * s->n[2];
    uint32_t *st = meshd_calloc(cells + 1, sizeof *st);
    if (!st) return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the search grid");
    for (int pass = 0; pass < 2; pass++) {
        for (size_t i = 0; i < count; i++) {
            int32_t lo[3] = {INT32_MAX, INT32_MAX, INT32_MAX}, hi[3] = {-1, -1, -1}, c[3];
            for (int k = 0; k < per; k++) {
                cell_of(s, s->m->positions + 3 * (size_t)items[per * i + k], c);
                for (int a = 0; a < 3; a++) lo[a] = c[a] < lo[a] ? c[a] : lo[a], hi[a] = c[a] > hi[a] ? c[a] : hi[a];
            }
            for (int32_t z = lo[2]; z <= hi[2]; z++)
                for (int32_t y = lo[1]; y <= hi[1]; y++)
                    for (int32_t x = lo[0]; x <= hi[0]; x++) {
                        size_t ci = cell_index(s, x, y, z);
                        if (pass == 0) st[ci + 1]++;
                        else (*list)[st[ci]++] = (int32_t)i;
                    }
        }
        if (pass == 0) {
            for (size_t c = 0; c < cells; c++) st[c + 1] += st[c];
            if (!(*list = meshd_malloc_array(st[cells] ? st[cells] : 1, sizeof **list))) {
                meshd_free(st);
                return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the search grid");
            }
        }
    }
    for (size_t c = cells; c > 0; c--) st[c] = st[c - 1]; /* the fill moved each start to the next */
    st[0] = 0;
    *start = st;
    return MESHD_OK;
}

static meshd_status surface_build(surface *s, const meshd_mesh *in, const hm *m, meshd_run *run)
{
    s->m = in;
    double hi[3] = {-DBL_MAX, -DBL_MAX, -DBL_MAX};
    for (int k = 0; k < 3; k++) s->lo[k] = DBL_MAX;
    for (size_t v = 0; v < in->vertex_count; v++)
        for (int k = 0; k < 3; k++) {
            s->lo[k] = fmin(s->lo[k], in->positions[3 * v + k]);
            hi[k] = fmax(hi[k], in->positions[3 * v + k]);
        }
    double ext[3], vol = 1;
    for (int k = 0; k < 3; k++) ext[k] = fmax(hi[k] - s->lo[k], 1e-12), vol *= ext[k];
    /* cells of two mean edge lengths: a few triangles in each cell the surface crosses */
    s->cell = fmax(2 * meshd_mesh_mean_edge_length(in), cbrt(vol) / 256);
    for (int k = 0; k < 3; k++) s->cell = fmax(s->cell, ext[k] / 256);
    for (;;) { /* at most 2 M cells */
        for (int k = 0; k < 3; k++) s->n[k] = (int32_t)fmin(256, fmax(1, ceil(ext[k] / s->cell)));
        if ((double)s->n[0] * s->n[1] * s->n[2] <= 2e6) break;
        s->cell *= 1.25;
    }
    meshd_status st = bucket(s, in->faces, in->face_count, 3, &s->start, &s->tri, run);
    if (st) return st;
    /* a triangle whose sphere is farther than the best point so far cannot be nearer:
     * most candidates of a query end at that test, not in closest_on_triangle */
    if (!(s->sphere = meshd_malloc_array(in->face_count, 4 * sizeof *s->sphere)))
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the input's triangles");
    for (size_t f = 0; f < in->face_count; f++) {
        double *c = s->sphere + 4 * f;
        const int32_t *t = in->faces + 3 * f;
        for (int k = 0; k < 3; k++)
            c[k] = (in->positions[3 * t[0] + k] + in->positions[3 * t[1] + k] + in->positions[3 * t[2] + k]) / 3;
        c[3] = 0;
        for (int j = 0; j < 3; j++) c[3] = fmax(c[3], meshd_dist3(c, in->positions + 3 * (size_t)t[j]));
    }
    /* the input's feature edges (the half-edge mesh was built from it: the first 3F
     * half-edges are its corners) */
    s->segs = meshd_malloc_array(2 * (m->nh / 2 + 1), sizeof *s->segs);
    if (!s->segs) return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the feature edges");
    for (int32_t h = 0; h < (int32_t)m->nh; h++)
        if (m->feat[h] && h < m->twin[h]) {
            s->segs[2 * s->nsegs] = from(m, h);
            s->segs[2 * s->nsegs + 1] = m->to[h];
            s->nsegs++;
        }
    /* the lines: segments joined at their vertices but at corners (mark_features flagged
     * the vertices where features do not continue; the half-edge mesh still has the input's
     * vertices) */
    int32_t *first = meshd_malloc_array(in->vertex_count + 1, sizeof *first);
    s->line = meshd_malloc_array(s->nsegs + 1, sizeof *s->line);
    if (!first || !s->line) {
        meshd_free(first);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the feature lines");
    }
    for (size_t v = 0; v < in->vertex_count; v++) first[v] = -1;
    for (size_t e = 0; e < s->nsegs; e++) s->line[e] = (int32_t)e;
    for (size_t e = 0; e < 2 * s->nsegs; e++) {
        int32_t v = s->segs[e];
        if (m->vflag[v] & V_CORNER) continue;
        if (first[v] < 0) first[v] = (int32_t)(e / 2);
        else meshd_uf_union(s->line, first[v], (int32_t)(e / 2));
    }
    for (size_t e = 0; e < s->nsegs; e++) s->line[e] = meshd_uf_find(s->line, (int32_t)e);
    meshd_free(first);
    return bucket(s, s->segs, s->nsegs, 2, &s->sstart, &s->seg, run);
}

static void surface_free(surface *s)
{
    meshd_free(s->start);
    meshd_free(s->tri);
    meshd_free(s->sphere);
    meshd_free(s->sstart);
    meshd_free(s->seg);
    meshd_free(s->segs);
    meshd_free(s->line);
}

/* The point of triangle abc nearest p, with its barycentric coordinates (Ericson 2005). */
static void closest_on_triangle(const double *p, const double *a, const double *b, const double *c, double *q,
                                double *w)
{
    double ab[3], ac[3], ap[3], bp[3], cp[3];
    meshd_sub3(ab, b, a);
    meshd_sub3(ac, c, a);
    meshd_sub3(ap, p, a);
    double d1 = meshd_dot3(ab, ap), d2 = meshd_dot3(ac, ap);
    double u, v;
    if (d1 <= 0 && d2 <= 0) { u = 0, v = 0; goto out; }
    meshd_sub3(bp, p, b);
    double d3 = meshd_dot3(ab, bp), d4 = meshd_dot3(ac, bp);
    if (d3 >= 0 && d4 <= d3) { u = 1, v = 0; goto out; }
    double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) { u = d1 / (d1 - d3), v = 0; goto out; }
    meshd_sub3(cp, p, c);
    double d5 = meshd_dot3(ab, cp), d6 = meshd_dot3(ac, cp);
    if (d6 >= 0 && d5 <= d6) { u = 0, v = 1; goto out; }
    double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) { u = 0, v = d2 / (d2 - d6); goto out; }
    double va = d3 * d6 - d5 * d4;
    if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
        double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        u = 1 - t, v = t;
        goto out;
    }
    double den = va + vb + vc;
    u = den != 0 ? vb / den : 0, v = den != 0 ? vc / den : 0;
out:
    w[0] = 1 - u - v, w[1] = u, w[2] = v;
    for (int k = 0; k < 3; k++) q[k] = w[0] * a[k] + w[1] * b[k] + w[2] * c[k];
}

/* The point of input element e (a feature segment when features, else a triangle) nearest
 * p, into cand, with its barycentric weights w over the element's vertices t. */
static void candidate(const surface *s, bool features, int32_t e, const double *p, double *cand, double *w,
                      const int32_t **t)
{
    *t = features ? s->segs + 2 * (size_t)e : s->m->faces + 3 * (size_t)e;
    const double *a = s->m->positions + 3 * (size_t)(*t)[0], *b = s->m->positions + 3 * (size_t)(*t)[1];
    if (features) {
        double ab[3], ap[3];
        meshd_sub3(ab, b, a);
        meshd_sub3(ap, p, a);
        double l = meshd_dot3(ab, ab), u = l > 0 ? meshd_dot3(ab, ap) / l : 0;
        u = u < 0 ? 0 : u > 1 ? 1 : u;
        for (int k = 0; k < 3; k++) cand[k] = a[k] + u * ab[k];
        w[0] = 1 - u, w[1] = u, w[2] = 0;
    } else {
        closest_on_triangle(p, a, b, s->m->positions + 3 * (size_t)(*t)[2], cand, w);
    }
}

/* The nearest point of the input to p (on its feature lines when features), into q, with
 * the sizing there; false when there is nothing to project on. *hint: the element p was
 * nearest last time (or -1), tried first, and the element found: a vertex moves little
 * between projections, so its old element makes the bound that prunes nearly every other
 * candidate (and ends the search in p's own cell). */
static bool nearest(const surface *s, const double *p, bool features, double *q, double *kappa, int32_t *hint)
{
    const uint32_t *start = features ? s->sstart : s->start;
    const int32_t *list = features ? s->seg : s->tri;
    size_t count = features ? s->nsegs : s->m->face_count;
    if (features && s->nsegs == 0) return false;
    int32_t c[3];
    cell_of(s, p, c);
    double best = DBL_MAX, margin = s->cell; /* p's distance to its cell's sides */
    int32_t found = -1;
    double bw[3] = {0, 0, 0};
    const int32_t *bt = NULL;
    if (*hint >= 0 && (size_t)*hint < count) {
        candidate(s, features, *hint, p, q, bw, &bt);
        best = meshd_dist3(p, q);
        found = *hint;
    }
    for (int k = 0; k < 3; k++) {
        double lo = s->lo[k] + c[k] * s->cell;
        margin = fmin(margin, fmax(0, fmin(p[k] - lo, lo + s->cell - p[k])));
    }
    int32_t maxr = s->n[0] > s->n[1] ? s->n[0] : s->n[1];
    maxr = maxr > s->n[2] ? maxr : s->n[2];
    for (int32_t r = 0; r <= maxr; r++) {
        /* the shell of cells at Chebyshev distance r */
        for (int32_t z = c[2] - r; z <= c[2] + r; z++) {
            if (z < 0 || z >= s->n[2]) continue;
            for (int32_t y = c[1] - r; y <= c[1] + r; y++) {
                if (y < 0 || y >= s->n[1]) continue;
                for (int32_t x = c[0] - r; x <= c[0] + r; x++) {
                    if (x < 0 || x >= s->n[0]) continue;
                    if (abs(x - c[0]) != r && abs(y - c[1]) != r && abs(z - c[2]) != r) continue;
                    size_t ci = cell_index(s, x, y, z);
                    for (uint32_t i = start[ci]; i < start[ci + 1]; i++) {
                        if (list[i] == found) continue;
                        if (!features) {
                            const double *sp = s->sphere + 4 * (size_t)list[i];
                            if (meshd_dist3(p, sp) - sp[3] >= best) continue;
                        }
                        double cand[3], w[3];
                        const int32_t *t;
                        candidate(s, features, list[i], p, cand, w, &t);
                        double d = meshd_dist3(p, cand);
                        if (d < best) {
                            best = d, found = list[i], bt = t;
                            memcpy(q, cand, sizeof cand);
                            memcpy(bw, w, sizeof w);
                        }
                    }
                }
            }
        }
        /* every cell within r of p's cell is searched: nothing nearer is farther out */
        if (best <= (double)r * s->cell + margin) break;
    }
    if (found < 0) return false;
    *hint = found;
    if (s->kappa) {
        *kappa = 0;
        for (int k = 0; k < (features ? 2 : 3); k++) *kappa += bw[k] * s->kappa[bt[k]];
    }
    return true;
}

/* ---- sizing ---- */

static double length_at(const meshd_isotropic_options *o, double kappa)
{
    if (!o->adaptive) return o->edge_length;
    double e = o->tolerance, l = o->max_edge_length;
    if (kappa > 1e-12) {
        double q = 6 * e / kappa - 3 * e * e;
        l = q > 0 ? sqrt(q) : o->min_edge_length;
    }
    return fmin(fmax(l, o->min_edge_length), o->max_edge_length);
}

static double edge_target(const hm *m, int32_t h)
{
    return 0.5 * (m->len[from(m, h)] + m->len[m->to[h]]);
}

static double edge_len(const hm *m, int32_t h)
{
    return meshd_dist3(m->p + 3 * from(m, h), m->p + 3 * m->to[h]);
}

/* Average x with its neighbours' (each vertex half its own, half theirs), passes times. */
static meshd_status smooth_per_vertex(const meshd_mesh *in, double *x, int passes, meshd_run *run)
{
    meshd_adjacency *adj = NULL;
    meshd_status st = meshd_adjacency_build(in, &adj, run);
    if (st) return st;
    double *y = meshd_malloc_array(in->vertex_count ? in->vertex_count : 1, sizeof *y);
    if (!y) {
        meshd_adjacency_free(adj);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the sizing");
    }
    for (int p = 0; p < passes; p++) {
        for (size_t v = 0; v < in->vertex_count; v++) {
            double sum = 0;
            uint32_t n = adj->start[v + 1] - adj->start[v];
            for (uint32_t i = adj->start[v]; i < adj->start[v + 1]; i++) sum += x[adj->neighbor[i]];
            y[v] = n ? 0.5 * x[v] + 0.5 * sum / n : x[v];
        }
        memcpy(x, y, in->vertex_count * sizeof *y);
    }
    meshd_free(y);
    meshd_adjacency_free(adj);
    return MESHD_OK;
}

/* ---- the operations ---- */

/* One side of a split: the half-edge x -> y, now first (x -> v) then second (v -> y), with
 * n and p its old next and previous. In a triangle (x, y, z) the side becomes (first, v -> z,
 * p) in face f_first and (second, n, z -> v) in face f_second, vz/zv the new diagonal; on the
 * boundary (face -1) first and second just follow each other in the loop. */
static void split_side(hm *m, int32_t first, int32_t second, int32_t n, int32_t p, int32_t face,
                       int32_t f_first, int32_t f_second, int32_t vz, int32_t zv)
{
    if (face < 0) {
        m->next[p] = first, m->prev[first] = p, m->next[first] = second, m->prev[second] = first;
        m->next[second] = n, m->prev[n] = second;
        m->hf[first] = m->hf[second] = -1;
        return;
    }
    int32_t v = m->to[first], z = m->to[n];
    m->twin[vz] = zv, m->twin[zv] = vz;
    m->to[vz] = z, m->to[zv] = v;
    m->next[first] = vz, m->next[vz] = p, m->next[p] = first;
    m->prev[vz] = first, m->prev[p] = vz, m->prev[first] = p;
    m->hf[first] = m->hf[vz] = m->hf[p] = f_first;
    m->fh[f_first] = first;
    m->next[second] = n, m->next[n] = zv, m->next[zv] = second;
    m->prev[n] = second, m->prev[zv] = n, m->prev[second] = zv;
    m->hf[second] = m->hf[n] = m->hf[zv] = f_second;
    m->fh[f_second] = second;
}

/* Split h's edge at its midpoint. */
static bool split(hm *m, int32_t h)
{
    int32_t o = m->twin[h], a = from(m, h), b = m->to[h];
    double mid[3];
    for (int k = 0; k < 3; k++) mid[k] = 0.5 * (m->p[3 * a + k] + m->p[3 * b + k]);
    uint8_t feat = m->feat[h];
    /* everything it may need first: a failed allocation leaves the mesh as it was (the
     * unused new elements dead) */
    int32_t v = new_vertex(m, mid, 0.5 * (m->len[a] + m->len[b]), feat ? V_FEATURE : 0);
    int32_t n0 = new_halfedges(m, 6), f1 = new_face(m), g1 = new_face(m);
    if (v < 0 || n0 < 0 || f1 < 0 || g1 < 0) return false;
    m->hint[v] = m->hint[a];
    int32_t h2 = n0, o2 = n0 + 1; /* v -> b, b -> v */
    m->twin[h2] = o2, m->twin[o2] = h2;
    m->to[h2] = b, m->to[o2] = v;
    m->feat[h2] = m->feat[o2] = feat;
    m->to[h] = v; /* h: a -> v, o: v -> a (its target a unchanged) */
    int32_t hn = m->next[h], hp = m->prev[h], on = m->next[o], op = m->prev[o];
    /* h (a -> b) is now h then h2; o (b -> a) is now o2 then o */
    split_side(m, h, h2, hn, hp, m->hf[h], m->hf[h], f1, n0 + 2, n0 + 3);
    split_side(m, o2, o, on, op, m->hf[o], g1, m->hf[o], n0 + 4, n0 + 5);
    if (m->vh[b] == o) m->vh[b] = o2;
    m->vh[v] = boundary_h(m, h2) ? h2 : boundary_h(m, o) ? o : h2;
    return true;
}

static int valence(const hm *m, int32_t v)
{
    int32_t hs[MAX_RING];
    return ring(m, v, hs);
}

/* Whether v and w are neighbours. */
static bool adjacent(const hm *m, int32_t v, int32_t w)
{
    int32_t hs[MAX_RING];
    int n = ring(m, v, hs);
    for (int i = 0; i < n; i++)
        if (m->to[hs[i]] == w) return true;
    return n < 0;
}

/* The smallest sine of an angle of triangle pqr. */
static double min_sine(const double *p, const double *q, const double *r)
{
    return meshd_sin_min_angle(p, q, r);
}

/* Whether collapsing a (h's origin) into b (its target) keeps the mesh a manifold of the
 * same topology, its features, its faces' orientation, and makes no edge over max_len. */
static bool collapse_ok(const hm *m, int32_t h, double max_len)
{
    int32_t o = m->twin[h], a = from(m, h), b = m->to[h];
    uint8_t fa = m->vflag[a];
    if (fa & V_CORNER) return false;
    /* a feature vertex goes only along its line; a free one into any neighbour */
    if ((fa & V_FEATURE) && !m->feat[h]) return false;
    /* the link condition: a's and b's common neighbours are the edge's opposite vertices */
    int32_t ha[MAX_RING], hb[MAX_RING];
    int na = ring(m, a, ha), nb = ring(m, b, hb);
    if (na < 0 || nb < 0) return false;
    int32_t c = boundary_h(m, h) ? -1 : m->to[m->next[h]], d = boundary_h(m, o) ? -1 : m->to[m->next[o]];
    for (int i = 0; i < na; i++) {
        int32_t x = m->to[ha[i]];
        if (x == b || x == c || x == d) continue;
        for (int j = 0; j < nb; j++)
            if (m->to[hb[j]] == x) return false;
    }
    /* the opposite vertices keep at least 3 neighbours (4 faces around an interior one's
     * removal would double a face) */
    if (c >= 0 && valence(m, c) <= 3) return false;
    if (d >= 0 && valence(m, d) <= 3) return false;
    if (c < 0 && d < 0) return false;
    /* b's new edges, and a's faces once a is at b: not turned over, not slivers, and a
     * itself within CHORD_ERROR of a target length from them (a thin tip, an ear's edge,
     * is a vertex the new faces pass far from: collapsing it cut camelhead's and
     * armadillo's tips, 2.2 % of the diagonal from the input against CGAL's 1.0 %) */
    const double *pb = m->p + 3 * b, *pa = m->p + 3 * a;
    double chord = DBL_MAX;
    for (int i = 0; i < na; i++) {
        int32_t x = m->to[ha[i]];
        if (x != b && meshd_dist3(pb, m->p + 3 * x) > max_len) return false;
        int32_t k = ha[i];
        if (boundary_h(m, k)) continue;
        int32_t y = m->to[m->next[k]];
        if (x == b || y == b) continue; /* the two faces that go */
        double n0[3], n1[3], e1[3], e2[3];
        face_normal(m, k, n0);
        meshd_sub3(e1, m->p + 3 * x, pb);
        meshd_sub3(e2, m->p + 3 * y, pb);
        meshd_cross3(n1, e1, e2);
        /* no face turned over (a tighter bound on the turn, 45 degrees, kept armadillo's
         * claws, 1.4 % of the diagonal from the input instead of 3.4 %, but left the
         * generated pinched cones and CAD slivers with 13-20 % of triangles under 30
         * degrees) */
        if (!(meshd_dot3(n0, n1) > 0)) return false;
        if (min_sine(pb, m->p + 3 * x, m->p + 3 * y) < 0.0175) return false; /* 1 degree */
        double q[3], w[3];
        closest_on_triangle(pa, pb, m->p + 3 * x, m->p + 3 * y, q, w);
        chord = fmin(chord, meshd_dist3(pa, q));
    }
    return (fa & V_FEATURE) || chord <= CHORD_ERROR * m->len[a];
}

static void delete_face_halfedges(hm *m, int32_t h)
{
    int32_t f = m->hf[h];
    m->fh[f] = -1;
    for (int i = 0; i < 3; i++) {
        m->to[h] = -1;
        h = m->next[h];
    }
}

/* Collapse a = from(h) into b = to(h) (collapse_ok holds). */
static void collapse(hm *m, int32_t h)
{
    int32_t o = m->twin[h], a = from(m, h), b = m->to[h];
    int32_t ha[MAX_RING];
    int na = ring(m, a, ha);
    for (int i = 0; i < na; i++) m->to[m->twin[ha[i]]] = b; /* a's incoming now reach b */
    /* each removed triangle's two outer half-edges become one edge; b keeps a half-edge
     * that survives (the boundary one where there is one) */
    int32_t c = -1, d = -1, keep = -1;
    if (!boundary_h(m, h)) {
        int32_t hn = m->next[h], hp = m->prev[h], t1 = m->twin[hn], t2 = m->twin[hp];
        c = m->to[hn];
        m->twin[t1] = t2, m->twin[t2] = t1;
        m->feat[t1] = m->feat[t2] = m->feat[hn] | m->feat[hp];
        m->vh[c] = t1; /* c -> b */
        keep = t2;     /* was a -> c, now b -> c */
        delete_face_halfedges(m, h);
    } else {
        int32_t x = m->prev[h], y = m->next[h];
        m->next[x] = y, m->prev[y] = x;
        keep = y;
        m->to[h] = -1;
    }
    if (!boundary_h(m, o)) {
        int32_t on = m->next[o], op = m->prev[o], t3 = m->twin[on], t4 = m->twin[op];
        d = m->to[on];
        m->twin[t3] = t4, m->twin[t4] = t3;
        m->feat[t3] = m->feat[t4] = m->feat[on] | m->feat[op];
        m->vh[d] = t3; /* was d -> a, now d -> b */
        if (keep < 0) keep = t4;
        delete_face_halfedges(m, o);
    } else {
        int32_t x = m->prev[o], y = m->next[o];
        m->next[x] = y, m->prev[y] = x;
        keep = y; /* was a -> ..., now b -> ...: on the boundary */
        m->to[o] = -1;
    }
    m->vh[b] = keep;
    m->vflag[a] = V_DEAD;
    m->vh[a] = -1;
    adjust_outgoing(m, b);
    if (c >= 0) adjust_outgoing(m, c);
    if (d >= 0) adjust_outgoing(m, d);
}

static bool flip_edge(hm *m, int32_t h);

/* Flip h's edge if that brings the valences nearer their ideal and folds nothing; val
 * holds every vertex's valence and follows the flip. */
static bool flip_if_better(hm *m, int32_t h, int32_t *val)
{
    int32_t o = m->twin[h];
    if (m->feat[h] || boundary_edge(m, h)) return false;
    int32_t a = from(m, h), b = m->to[h], c = m->to[m->next[h]], d = m->to[m->next[o]];
    if (c == d) return false;
    int va = val[a], vb = val[b], vc = val[c], vd = val[d];
    if (va > MAX_RING || vb > MAX_RING || vc > MAX_RING || vd > MAX_RING || va <= 3 || vb <= 3) return false;
    int ta = on_boundary(m, a) ? 4 : 6, tb = on_boundary(m, b) ? 4 : 6, tc = on_boundary(m, c) ? 4 : 6,
        td = on_boundary(m, d) ? 4 : 6;
    int before = abs(va - ta) + abs(vb - tb) + abs(vc - tc) + abs(vd - td);
    int after = abs(va - 1 - ta) + abs(vb - 1 - tb) + abs(vc + 1 - tc) + abs(vd + 1 - td);
    if (after >= before || adjacent(m, c, d) || !flip_edge(m, h)) return false;
    val[a]--, val[b]--, val[c]++, val[d]++;
    return true;
}

/* The valence flips of one iteration, over every edge in order; false when out of memory
 * (the valences are counted once, then kept by the flips: a ring walk per end of every
 * edge was a fifth of the remesher's time). */
static bool flip_for_valences(hm *m, size_t *flips)
{
    int32_t *val = meshd_calloc(m->nv, sizeof *val);
    if (!val) return false;
    for (int32_t h = 0; h < (int32_t)m->nh; h++)
        if (m->to[h] >= 0) val[from(m, h)]++;
    for (int32_t h = 0; h < (int32_t)m->nh; h++)
        if (m->to[h] >= 0 && h < m->twin[h]) *flips += flip_if_better(m, h, val);
    meshd_free(val);
    return true;
}

/* Flip h's edge (not a feature, not on the boundary, its new diagonal not an edge yet)
 * unless a new triangle would face away from the old pair or be a sliver. */
static bool flip_edge(hm *m, int32_t h)
{
    int32_t o = m->twin[h];
    int32_t a = from(m, h), b = m->to[h], c = m->to[m->next[h]], d = m->to[m->next[o]];
    /* the new triangles (c, a, d) and (d, b, c) must face the way the old ones did */
    double n0[3], n1[3], nn[3], e1[3], e2[3];
    face_normal(m, h, n0);
    face_normal(m, o, n1);
    for (int k = 0; k < 3; k++) n0[k] += n1[k];
    const double *pa = m->p + 3 * a, *pb = m->p + 3 * b, *pc = m->p + 3 * c, *pd = m->p + 3 * d;
    meshd_sub3(e1, pa, pc);
    meshd_sub3(e2, pd, pc);
    meshd_cross3(nn, e1, e2);
    if (meshd_dot3(nn, n0) <= 0 || min_sine(pc, pa, pd) < 0.0175) return false;
    meshd_sub3(e1, pb, pd);
    meshd_sub3(e2, pc, pd);
    meshd_cross3(nn, e1, e2);
    if (meshd_dot3(nn, n0) <= 0 || min_sine(pd, pb, pc) < 0.0175) return false;
    /* relink: h becomes d -> c in f0 = (c -> a, a -> d, d -> c); o becomes c -> d in
     * g = (b -> c, c -> d, d -> b) */
    int32_t hn = m->next[h], hp = m->prev[h], on = m->next[o], op = m->prev[o];
    int32_t f0 = m->hf[h], g = m->hf[o];
    m->to[h] = c, m->to[o] = d;
    m->next[hp] = on, m->prev[on] = hp, m->next[on] = h, m->prev[h] = on, m->next[h] = hp, m->prev[hp] = h;
    m->next[hn] = o, m->prev[o] = hn, m->next[o] = op, m->prev[op] = o, m->next[op] = hn, m->prev[hn] = op;
    m->hf[on] = f0, m->hf[hn] = g;
    m->fh[f0] = h, m->fh[g] = o;
    if (m->vh[a] == h) m->vh[a] = on;
    if (m->vh[b] == o) m->vh[b] = hn;
    return true;
}

/* The smaller of the two triangles' smallest sines, around h's edge as it is (flipped:
 * with the other diagonal). */
static double pair_min_sine(const hm *m, int32_t h, bool flipped)
{
    int32_t o = m->twin[h], a = from(m, h), b = m->to[h], c = m->to[m->next[h]], d = m->to[m->next[o]];
    const double *pa = m->p + 3 * a, *pb = m->p + 3 * b, *pc = m->p + 3 * c, *pd = m->p + 3 * d;
    if (flipped) return fmin(min_sine(pc, pa, pd), min_sine(pd, pb, pc));
    return fmin(min_sine(pa, pb, pc), min_sine(pb, pa, pd));
}

/* Flip h's edge where that raises the smaller minimum angle of its two triangles, between
 * triangles within 20 degrees of coplanar (a flip there hardly moves the surface). */
static bool flip_if_rounder(hm *m, int32_t h)
{
    int32_t o = m->twin[h];
    if (m->feat[h] || boundary_edge(m, h)) return false;
    int32_t c = m->to[m->next[h]], d = m->to[m->next[o]];
    if (c == d || adjacent(m, c, d) || valence(m, from(m, h)) <= 3 || valence(m, m->to[h]) <= 3) return false;
    double n0[3], n1[3];
    face_normal(m, h, n0);
    face_normal(m, o, n1);
    if (meshd_normalize3(n0) || meshd_normalize3(n1) || meshd_dot3(n0, n1) < cos(20 * M_PI / 180)) return false;
    if (pair_min_sine(m, h, true) <= pair_min_sine(m, h, false) * 1.01) return false;
    /* the valence flip's checks and relinking, with any valence change accepted */
    return flip_edge(m, h);
}

/* Triangles with an angle under 15 degrees: flip their longest edge where that rounds the
 * pair, else collapse their shortest one (the edge opposite the smallest angle) when the
 * collapse is allowed; returns the collapses. */
static size_t remove_slivers(hm *m)
{
    size_t n = 0;
    for (size_t f = 0; f < m->nf; f++) {
        int32_t h = m->fh[f];
        if (h < 0 || face_min_sine(m, h) >= SMALL_SINE) continue;
        int32_t e[3] = {h, m->next[h], m->next[m->next[h]]}, lo = e[0], hi = e[0];
        for (int k = 1; k < 3; k++) {
            if (edge_len(m, e[k]) < edge_len(m, lo)) lo = e[k];
            if (edge_len(m, e[k]) > edge_len(m, hi)) hi = e[k];
        }
        if (flip_if_rounder(m, hi)) continue;
        double t = edge_target(m, lo);
        if (collapse_ok(m, lo, 4.0 / 3.0 * t)) collapse(m, lo), n++;
        else if (collapse_ok(m, m->twin[lo], 4.0 / 3.0 * t)) collapse(m, m->twin[lo]), n++;
    }
    return n;
}

/* ---- one iteration ---- */

static size_t split_long(hm *m, size_t max_vertices)
{
    size_t n = 0, nh = m->nh;
    for (int32_t h = 0; h < (int32_t)nh; h++) {
        if (m->to[h] < 0 || h > m->twin[h]) continue;
        if (m->nv >= max_vertices) break;
        if (edge_len(m, h) > 4.0 / 3.0 * edge_target(m, h)) {
            if (!split(m, h)) return n;
            n++;
        }
    }
    return n;
}

static size_t collapse_short(hm *m)
{
    size_t n = 0, nh = m->nh;
    for (int32_t h = 0; h < (int32_t)nh; h++) {
        if (m->to[h] < 0 || h > m->twin[h]) continue;
        double t = edge_target(m, h);
        if (edge_len(m, h) >= 0.8 * t) continue;
        /* collapse the end that may go: a free vertex into a feature one, else either */
        int32_t o = m->twin[h], cand[2] = {h, o};
        if ((m->vflag[from(m, o)] & V_FEATURE) < (m->vflag[from(m, h)] & V_FEATURE)) cand[0] = o, cand[1] = h;
        for (int i = 0; i < 2; i++)
            if (collapse_ok(m, cand[i], 4.0 / 3.0 * t)) {
                collapse(m, cand[i]);
                n++;
                break;
            }
    }
    return n;
}

static size_t flip_all(hm *m, bool (*flip)(hm *, int32_t))
{
    size_t n = 0;
    for (int32_t h = 0; h < (int32_t)m->nh; h++) {
        if (m->to[h] < 0 || h > m->twin[h]) continue;
        n += flip(m, h);
    }
    return n;
}

/* Tangential relaxation (every target from the positions before the step) and projection. */
static meshd_status relax_and_project(hm *m, const surface *s, const meshd_isotropic_options *o, meshd_run *run)
{
    double *np = meshd_malloc_array(m->nv ? m->nv : 1, 3 * sizeof(double));
    if (!np) return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for %zu vertices", m->nv);
    for (int32_t v = 0; v < (int32_t)m->nv; v++) {
        double *q = np + 3 * v;
        memcpy(q, m->p + 3 * v, 3 * sizeof(double));
        /* feature vertices stay: moved along their lines, they made fandisk's worst
         * triangles (4.5 degrees against 18.4) */
        if (m->vflag[v] & (V_DEAD | V_CORNER | V_FEATURE)) continue;
        int32_t hs[MAX_RING];
        int k = ring(m, v, hs);
        if (k <= 0) continue;
        double c[3] = {0, 0, 0}, wsum = 0;
        for (int i = 0; i < k; i++) {
            int32_t w = m->to[hs[i]];
            double wt = o->adaptive ? m->len[w] : 1; /* longer edges where the target is long */
            for (int a = 0; a < 3; a++) c[a] += wt * m->p[3 * w + a];
            wsum += wt;
        }
        double n[3], d[3];
        vertex_normal(m, hs, k, n);
        for (int a = 0; a < 3; a++) d[a] = c[a] / wsum - q[a];
        double dn = meshd_dot3(d, n);
        for (int a = 0; a < 3; a++) q[a] += d[a] - dn * n[a];
    }
    /* every vertex at once (a move kept only where it turned no triangle over held back
     * the relaxation that removes slivers: the generated CAD slivers kept 12 % of their
     * triangles under 30 degrees instead of none) */
    for (int32_t v = 0; v < (int32_t)m->nv; v++) {
        if (m->vflag[v] & (V_DEAD | V_CORNER)) continue;
        double kappa = 0, q[3];
        bool feature = (m->vflag[v] & V_FEATURE) != 0;
        if (!nearest(s, np + 3 * v, feature, q, &kappa, &m->hint[v])) memcpy(q, np + 3 * v, sizeof q);
        memcpy(m->p + 3 * v, q, sizeof q);
        if (o->adaptive) m->len[v] = length_at(o, kappa);
    }
    meshd_free(np);
    return MESHD_OK;
}

/* The smallest sine of an angle of v's triangles (its ring's k half-edges hs), their
 * normals into n (3 per half-edge). With before (the normals before a move), -1 when a
 * triangle turned over against its normal there: a folded triangle can have good angles. */
static double ring_quality(const hm *m, const int32_t *hs, int k, const double *before, double *n)
{
    double sine = 1;
    for (int i = 0; i < k; i++) {
        if (boundary_h(m, hs[i])) continue;
        face_normal(m, hs[i], n + 3 * i);
        if (before && !(meshd_dot3(n + 3 * i, before + 3 * i) > 0)) return -1;
        sine = fmin(sine, face_min_sine(m, hs[i]));
    }
    return sine;
}

/* Put v at q (projected there from input element hint, at curvature kappa) if that raises
 * the smallest angle of its triangles (hs, k; before and n0 from ring_quality) and turns
 * none over; else leave it where it was. Returns whether it moved. */
static bool move_if_rounder(hm *m, const meshd_isotropic_options *o, int32_t v, const int32_t *hs, int k,
                            double before, const double *n0, const double *q, int32_t hint, double kappa)
{
    double old[3], n1[3 * MAX_RING], *p = m->p + 3 * v;
    memcpy(old, p, sizeof old);
    memcpy(p, q, sizeof old);
    if (ring_quality(m, hs, k, n0, n1) <= before) {
        memcpy(p, old, sizeof old);
        return false;
    }
    m->hint[v] = hint;
    if (o->adaptive) m->len[v] = length_at(o, kappa);
    return true;
}

/* Feature vertices slide along their lines, one at a time: each towards the middle of its
 * two neighbours there, projected back onto the input's features, where that raises the
 * smallest angle of its triangles. Moved with the others and unguarded, they made fandisk's
 * worst triangles (4.5 degrees against 18.4); never moved, the boundary's triangles were
 * face's worst (15 of its 18 under 32 degrees touched the boundary). A projection onto
 * another of the input's lines than the vertex's own (near a corner where two meet), or
 * farther from the middle than a quarter of the span, is not taken. */
static void slide_features(hm *m, const surface *s, const meshd_isotropic_options *o)
{
    for (int32_t v = 0; v < (int32_t)m->nv; v++) {
        if ((m->vflag[v] & (V_DEAD | V_CORNER)) || !(m->vflag[v] & V_FEATURE)) continue;
        int32_t hs[MAX_RING], ends[2];
        int k = ring(m, v, hs), ne = 0;
        for (int i = 0; i < k && ne < 3; i++)
            if (m->feat[hs[i]]) ends[ne < 2 ? ne : 1] = m->to[hs[i]], ne++;
        if (ne != 2) continue;
        const double *pa = m->p + 3 * ends[0], *pb = m->p + 3 * ends[1];
        double mid[3], q[3], kappa = 0;
        for (int c = 0; c < 3; c++) mid[c] = 0.5 * (pa[c] + pb[c]);
        int32_t own = m->hint[v], hint = own;
        if (!nearest(s, mid, true, q, &kappa, &hint) || meshd_dist3(q, mid) > 0.25 * meshd_dist3(pa, pb)) continue;
        if (own >= 0 && (size_t)own < s->nsegs && s->line[hint] != s->line[own]) continue;
        double n0[3 * MAX_RING];
        double before = ring_quality(m, hs, k, NULL, n0);
        move_if_rounder(m, o, v, hs, k, before, n0, q, hint, kappa);
    }
}

/* Move free vertex v where its triangles are rounder: to the mean of the apexes that would
 * make each of its triangles equilateral on its far edge (in the tangent plane, projected
 * back onto the input), where that raises the smallest angle of its triangles. The last
 * word's flips cannot reach a triangle whose short edge is its only flippable one (face's
 * worst, 28 degrees, sat on its boundary beside such edges). Returns whether it moved. */
static bool round_vertex(hm *m, const surface *s, const meshd_isotropic_options *o, int32_t v)
{
    if (m->vflag[v] & (V_DEAD | V_CORNER | V_FEATURE)) return false;
    int32_t hs[MAX_RING];
    int k = ring(m, v, hs);
    if (k < 3) return false;
    double n[3], c[3] = {0, 0, 0};
    vertex_normal(m, hs, k, n);
    const double *p = m->p + 3 * v;
    for (int i = 0; i < k; i++) {
        /* the face (v, x, y): apex over the edge x -> y, on v's side of it */
        const double *x = m->p + 3 * m->to[hs[i]], *y = m->p + 3 * m->to[m->next[hs[i]]];
        double e[3], side[3], apex[3];
        meshd_sub3(e, y, x);
        meshd_cross3(side, n, e); /* in the tangent plane, across the edge */
        double toward[3];
        meshd_sub3(toward, p, x);
        if (meshd_dot3(side, toward) < 0)
            for (int a = 0; a < 3; a++) side[a] = -side[a];
        if (meshd_normalize3(side)) return false;
        double h = 0.5 * sqrt(3.0) * sqrt(meshd_dot3(e, e));
        for (int a = 0; a < 3; a++) apex[a] = 0.5 * (x[a] + y[a]) + h * side[a], c[a] += apex[a] / k;
    }
    double d[3], from_p[3];
    meshd_sub3(d, c, p);
    double dn = meshd_dot3(d, n);
    for (int a = 0; a < 3; a++) d[a] -= dn * n[a];
    double n0[3 * MAX_RING];
    double before = ring_quality(m, hs, k, NULL, n0);
    memcpy(from_p, p, sizeof from_p);
    /* the whole way, else half, else a quarter */
    for (double t = 1; t > 0.2; t /= 2) {
        double target[3], q[3], kappa = 0;
        for (int a = 0; a < 3; a++) target[a] = from_p[a] + t * d[a];
        int32_t hint = m->hint[v];
        if (!nearest(s, target, false, q, &kappa, &hint)) return false;
        if (move_if_rounder(m, o, v, hs, k, before, n0, q, hint, kappa)) return true;
    }
    return false;
}

/* round_vertex on the free vertices of every triangle under 30 degrees; the moves made. */
static size_t round_small_angles(hm *m, const surface *s, const meshd_isotropic_options *o)
{
    size_t moved = 0;
    for (size_t f = 0; f < m->nf; f++) {
        int32_t h = m->fh[f];
        if (h < 0 || face_min_sine(m, h) >= 0.5) continue;
        for (int i = 0; i < 3; i++, h = m->next[h]) moved += round_vertex(m, s, o, m->to[h]);
    }
    return moved;
}

/* ---- the result ---- */

static meshd_status write_result(const hm *m, meshd_mesh **out, meshd_run *run)
{
    int32_t *renum = meshd_malloc_array(m->nv ? m->nv : 1, sizeof *renum);
    if (!renum) return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the result");
    size_t nv = 0, nf = 0;
    for (size_t v = 0; v < m->nv; v++) renum[v] = m->vflag[v] & V_DEAD || m->vh[v] < 0 ? -1 : (int32_t)nv++;
    for (size_t f = 0; f < m->nf; f++) nf += m->fh[f] >= 0;
    meshd_mesh *r = meshd_mesh_create(nv, nf, run);
    double *feat = r ? meshd_mesh_add_field(r, false, "feature", 1, run) : NULL;
    if (!feat) {
        meshd_free(renum);
        meshd_mesh_free(r);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the result");
    }
    for (size_t v = 0; v < m->nv; v++)
        if (renum[v] >= 0) {
            memcpy(r->positions + 3 * (size_t)renum[v], m->p + 3 * v, 3 * sizeof(double));
            feat[renum[v]] = (m->vflag[v] & V_FEATURE) ? 1 : 0;
        }
    size_t k = 0;
    for (size_t f = 0; f < m->nf; f++) {
        int32_t h = m->fh[f];
        if (h < 0) continue;
        for (int i = 0; i < 3; i++, h = m->next[h]) r->faces[3 * k + i] = renum[from(m, h)];
        k++;
    }
    meshd_free(renum);
    *out = r;
    return MESHD_OK;
}

meshd_status meshd_isotropic_remesh(const meshd_mesh *in, const meshd_isotropic_options *o,
                                    meshd_mesh **out, meshd_isotropic_report *rep, meshd_run *run)
{
    memset(rep, 0, sizeof *rep);
    hm m = {0};
    surface s = {0};
    double *kappa = NULL;
    meshd_mesh *curv = NULL;
    meshd_status st = build(&m, in, run);
    if (st) goto done;
    if (mark_features(&m, o->feature_angle_deg, MIN_CREASE * (o->adaptive ? o->min_edge_length : o->edge_length),
                      &rep->feature_edges, &rep->corners)) {
        st = meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the features");
        goto done;
    }
    if (o->adaptive) { /* the input's largest absolute principal curvature per vertex */
        meshd_curvature_params cp;
        meshd_curvature_params_init(&cp);
        if ((st = meshd_curvature(in, &cp, &curv, NULL, run))) goto done;
        const double *k1 = meshd_mesh_field(curv, false, "k_min")->data, *k2 = meshd_mesh_field(curv, false, "k_max")->data;
        if (!(kappa = meshd_malloc_array(in->vertex_count, sizeof *kappa))) {
            st = meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the curvature");
            goto done;
        }
        for (size_t v = 0; v < in->vertex_count; v++) {
            double k = fmax(fabs(k1[v]), fabs(k2[v]));
            kappa[v] = isfinite(k) ? k : 0;
        }
        /* smoothed over the input's neighbours: a scan's noisy curvature made neighbouring
         * targets differ several times, and the triangles between them slivers */
        if ((st = smooth_per_vertex(in, kappa, SIZING_SMOOTHING, run))) goto done;
        s.kappa = kappa;
    }
    for (size_t v = 0; v < m.nv; v++) m.len[v] = length_at(o, kappa ? kappa[v] : 0);
    if ((st = surface_build(&s, in, &m, run))) goto done;
    for (unsigned it = 0; it < o->iterations; it++) {
        if ((st = meshd_run_poll(run, it, o->iterations))) goto done;
        rep->splits += split_long(&m, MAX_VERTICES);
        if (m.failed) break;
        rep->collapses += collapse_short(&m);
        if (!flip_for_valences(&m, &rep->flips)) m.failed = true;
        if (m.failed) break;
        if ((st = relax_and_project(&m, &s, o, run))) goto done;
        slide_features(&m, &s, o);
    }
    /* the last word: flips that round the triangles, and the slivers left removed */
    for (int sweep = 0; sweep < 3 && !m.failed; sweep++) {
        size_t n = flip_all(&m, flip_if_rounder);
        rep->flips += n;
        size_t c = remove_slivers(&m);
        rep->collapses += c;
        size_t r = round_small_angles(&m, &s, o);
        if (!n && !c && !r) break;
    }
    if (m.failed) {
        st = meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory at %zu vertices", m.nv);
        goto done;
    }
    st = write_result(&m, out, run);
done:
    hm_free(&m);
    surface_free(&s);
    meshd_free(kappa);
    meshd_mesh_free(curv);
    return st;
}
