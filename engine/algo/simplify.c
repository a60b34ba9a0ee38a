#include "algo/simplify.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "algo/quality.h"
#include "halfedge.h"
#include "vec3.h"

/* ---- the operation table entry ---- */

static const meshd_param_decl simplify_params[] = {
    {MESHD_PARAM_FIELD(meshd_simplify_params, target_faces), MESHD_PARAM_INT,
     0, 0, 1e9, NULL,
     "faces of the result; 0: target_ratio of the input's faces"},
    {MESHD_PARAM_FIELD(meshd_simplify_params, target_ratio), MESHD_PARAM_NUMBER,
     0.1, 0, 1, NULL,
     "share of the input's faces to keep, when target_faces is 0"},
    {MESHD_PARAM_FIELD(meshd_simplify_params, max_error), MESHD_PARAM_NUMBER,
     0, 0, 1, NULL,
     "stop before a collapse whose error (RMS distance to the planes it replaces) exceeds this "
     "share of the bounding-box diagonal; 0 = no limit"},
    {MESHD_PARAM_FIELD(meshd_simplify_params, preserve_boundary), MESHD_PARAM_BOOL,
     1, 0, 0, NULL,
     "boundary vertices move only along boundary edges; interior vertices collapse into them"},
    {MESHD_PARAM_FIELD(meshd_simplify_params, preserve_topology), MESHD_PARAM_BOOL,
     1, 0, 0, NULL,
     "refuse collapses that would change the topology (the link condition) or double a face"},
    {MESHD_PARAM_FIELD(meshd_simplify_params, attribute_weight), MESHD_PARAM_NUMBER,
     0, 0, 100, NULL,
     "weight of the per-vertex fields in the quadrics (Hoppe 1999): a field's whole range counts "
     "as this share of the bbox diagonal; 0 = geometry only, the fields interpolated"},
    {MESHD_PARAM_FIELD(meshd_simplify_params, measure_distance), MESHD_PARAM_BOOL,
     1, 0, 0, NULL,
     "compute the Hausdorff distance stats (sampled, both ways)"},
};

static meshd_status run_op(const meshd_mesh *in, const void *params, meshd_mesh **out,
                           meshd_stats *stats, meshd_run *run)
{
    return meshd_simplify(in, params, out, stats, run);
}

const meshd_op meshd_op_simplify = {
    .name = "simplify",
    .summary = "quadric error simplification (Garland and Heckbert 1997): edge collapses to "
               "target_faces or target_ratio, keeping boundaries, topology and orientation; "
               "fields carried",
    .params = simplify_params,
    .param_count = sizeof simplify_params / sizeof simplify_params[0],
    .params_size = sizeof(meshd_simplify_params),
    .fields = NULL,
    .field_count = 0,
    .run = run_op,
    .check = NULL,
};

/* ---- quadrics ---- */

/* The symmetric 4x4 sum of w (n.x + d)^2 over planes: xx xy xz xd yy yz yd zz zd dd; wsum the
 * summed weights, so that q(v) / wsum is a mean squared distance. */
typedef struct quadric {
    double q[10];
    double wsum;
} quadric;

static void quadric_add_plane(quadric *Q, const double n[3], double d, double w)
{
    double p[4] = {n[0], n[1], n[2], d};
    int k = 0;
    for (int i = 0; i < 4; i++)
        for (int j = i; j < 4; j++) Q->q[k++] += w * p[i] * p[j];
    Q->wsum += w;
}

static void quadric_sum(quadric *r, const quadric *a, const quadric *b)
{
    for (int k = 0; k < 10; k++) r->q[k] = a->q[k] + b->q[k];
    r->wsum = a->wsum + b->wsum;
}

/* The quadric's value at x over its summed plane weights: the mean squared distance to
 * the planes (with attributes in Q, their squared deviations too). */
static double quadric_eval(const quadric *Q, const double x[3])
{
    const double *q = Q->q;
    double v = q[0] * x[0] * x[0] + 2 * q[1] * x[0] * x[1] + 2 * q[2] * x[0] * x[2] + 2 * q[3] * x[0] +
               q[4] * x[1] * x[1] + 2 * q[5] * x[1] * x[2] + 2 * q[6] * x[1] + q[7] * x[2] * x[2] +
               2 * q[8] * x[2] + q[9];
    return Q->wsum > 0 ? fmax(v, 0) / Q->wsum : 0;
}

/* The minimizer of Q when its 3x3 part is well conditioned (relative determinant), by
 * Cramer's rule; false otherwise. */
static bool quadric_optimum(const quadric *Q, double x[3])
{
    const double *q = Q->q;
    double a = q[0], b = q[1], c = q[2], d = q[4], e = q[5], f = q[7];
    double A[3][3] = {{a, b, c}, {b, d, e}, {c, e, f}}, r[3] = {-q[3], -q[6], -q[8]};
    double det = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c);
    double scale = fabs(a) + fabs(d) + fabs(f);
    if (!(fabs(det) > 1e-9 * scale * scale * scale)) return false;
    for (int k = 0; k < 3; k++) {
        double M[3][3];
        memcpy(M, A, sizeof M);
        for (int i = 0; i < 3; i++) M[i][k] = r[i];
        x[k] = (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
                M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])) / det;
    }
    return isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]);
}

/* The attribute terms of a quadric (Hoppe, "New quadric metric for simplifying meshes with
 * appearance attributes", 1999): per vertex W (the faces' summed weight) and, per
 * attribute j, G_j (3) and D_j, the weighted sums of the face's attribute gradient and
 * offset (s_j = G_j . p + D_j on the face). The error at (p, s) is the plane part plus
 * sum_j (g_j . p + d_j - s_j)^2; minimized over s it leaves the quadric of p with
 * A - sum G G^T / W, b - sum D G / W, c - sum D^2 / W, which `reduce` returns. */
static void reduce(const quadric *Q, const double *qa, size_t m, quadric *R)
{
    *R = *Q;
    double W = qa ? qa[0] : 0;
    if (!(W > 0)) return;
    for (size_t j = 0; j < m; j++) {
        const double *g = qa + 1 + 4 * j, D = qa[4 + 4 * j];
        double p[4] = {g[0], g[1], g[2], D};
        int k = 0;
        for (int a = 0; a < 4; a++)
            for (int b = a; b < 4; b++) R->q[k++] -= p[a] * p[b] / W;
    }
}

/* ---- the state ---- */

typedef struct candidate {
    double cost;
    int32_t a, b;          /* b goes into a */
    uint32_t ver_a, ver_b; /* the vertices' versions when costed: stale otherwise */
} candidate;

typedef struct simp {
    const meshd_simplify_params *p;
    size_t nv, nf, alive_faces;
    double *x;             /* 3 per vertex, moved by collapses */
    int32_t *faces;        /* 3 per face, rewritten by collapses */
    uint8_t *dead_face, *dead_vertex;
    uint8_t *boundary;     /* on an edge of one face */
    uint8_t *pinned;       /* on an edge of three or more faces: does not move */
    uint8_t *refused;      /* a collapse at this vertex was refused: retried when its ring changes */
    quadric *Q;
    uint32_t *version;
    int32_t **vf;          /* per vertex: its faces (compacted as faces die) */
    uint32_t *vf_n, *vf_cap;
    uint32_t *stamp;       /* per vertex, for neighbour sets */
    uint32_t mark;
    candidate *heap;
    size_t heap_n, heap_cap;
    double *fields;        /* the vertex fields, one block per field, for interpolation */
    size_t field_stride;   /* numbers per vertex over all fields */
    double *attr_scale;    /* per field number: its weight in the quadrics (0: none) */
    uint8_t *integral;     /* per field number: an id (source_vertex, chart, ...): not averaged */
    double *lo, *hi;       /* per field number: the input's range (collapsed values stay in it) */
    double *normal0;       /* per face: the input's unit normal (0 when degenerate) */
    double *qa;            /* per vertex 1 + 4 field_stride attribute terms, or NULL */
    double *qa_tmp;        /* one vertex's worth, for a sum */
    double diag;
    double max_cost;       /* of the collapses made */
    size_t collapses, refused_topology, refused_boundary, refused_fold;
} simp;

static void simp_free(simp *s)
{
    meshd_free(s->x), meshd_free(s->faces), meshd_free(s->dead_face), meshd_free(s->dead_vertex);
    meshd_free(s->boundary), meshd_free(s->pinned), meshd_free(s->Q), meshd_free(s->version);
    meshd_free(s->refused);
    if (s->vf)
        for (size_t v = 0; v < s->nv; v++) meshd_free(s->vf[v]);
    meshd_free(s->vf), meshd_free(s->vf_n), meshd_free(s->vf_cap), meshd_free(s->stamp);
    meshd_free(s->heap), meshd_free(s->fields);
    meshd_free(s->attr_scale), meshd_free(s->qa), meshd_free(s->qa_tmp), meshd_free(s->integral);
    meshd_free(s->lo), meshd_free(s->hi), meshd_free(s->normal0);
}

static bool heap_push(simp *s, candidate c)
{
    if (!meshd_array_reserve(&s->heap, &s->heap_cap, s->heap_n + 1, sizeof *s->heap)) return false;
    size_t i = s->heap_n++;
    while (i > 0 && s->heap[(i - 1) / 2].cost > c.cost) {
        s->heap[i] = s->heap[(i - 1) / 2];
        i = (i - 1) / 2;
    }
    s->heap[i] = c;
    return true;
}

static candidate heap_pop(simp *s)
{
    candidate top = s->heap[0], last = s->heap[--s->heap_n];
    size_t i = 0;
    for (;;) {
        size_t c = 2 * i + 1;
        if (c >= s->heap_n) break;
        if (c + 1 < s->heap_n && s->heap[c + 1].cost < s->heap[c].cost) c++;
        if (s->heap[c].cost >= last.cost) break;
        s->heap[i] = s->heap[c];
        i = c;
    }
    if (s->heap_n > 0) s->heap[i] = last;
    return top;
}

static bool vf_add(simp *s, int32_t v, int32_t f)
{
    size_t cap = s->vf_cap[v];
    if (!meshd_array_reserve(&s->vf[v], &cap, s->vf_n[v] + 1, sizeof **s->vf)) return false;
    s->vf_cap[v] = (uint32_t)cap;
    s->vf[v][s->vf_n[v]++] = f;
    return true;
}

/* Drop v's dead faces from its list. */
static void vf_compact(simp *s, int32_t v)
{
    uint32_t n = 0;
    for (uint32_t i = 0; i < s->vf_n[v]; i++)
        if (!s->dead_face[s->vf[v][i]]) s->vf[v][n++] = s->vf[v][i];
    s->vf_n[v] = n;
}

/* A fresh pair of stamp values (mark - 1, mark), the stamps reset when they wrap. */
static uint32_t next_mark(simp *s)
{
    s->mark += 2;
    if (s->mark < 2) {
        memset(s->stamp, 0, s->nv * sizeof *s->stamp);
        s->mark = 2;
    }
    return s->mark;
}

static bool face_has(const simp *s, int32_t f, int32_t v)
{
    const int32_t *t = s->faces + 3 * (size_t)f;
    return t[0] == v || t[1] == v || t[2] == v;
}

/* Faces on edge (a, b) now. */
static size_t edge_faces(const simp *s, int32_t a, int32_t b)
{
    size_t n = 0;
    for (uint32_t i = 0; i < s->vf_n[a]; i++) {
        int32_t f = s->vf[a][i];
        n += !s->dead_face[f] && face_has(s, f, b);
    }
    return n;
}

/* Where the collapse of (a, b) puts the vertex, and which end stays (*keep), by the rules
 * of the header; false when the edge may not collapse. */
static bool placement(simp *s, int32_t a, int32_t b, double pos[3], int32_t *keep, double *cost)
{
    size_t ef = edge_faces(s, a, b);
    if (ef == 0 || ef > 2) return false;
    bool ba = s->boundary[a], bb = s->boundary[b];
    quadric Q, QS;
    quadric_sum(&QS, &s->Q[a], &s->Q[b]);
    if (s->qa) {
        size_t n = 1 + 4 * s->field_stride;
        for (size_t k = 0; k < n; k++) s->qa_tmp[k] = s->qa[a * n + k] + s->qa[b * n + k];
    }
    reduce(&QS, s->qa ? s->qa_tmp : NULL, s->field_stride, &Q);
    const double *xa = s->x + 3 * (size_t)a, *xb = s->x + 3 * (size_t)b;
    if (s->pinned[a] && s->pinned[b]) return false;
    int fixed = s->pinned[a] ? 0 : s->pinned[b] ? 1 : -1; /* the end that must stay, if any */
    if (s->p->preserve_boundary) {
        if (ba && bb && ef != 1) return false; /* an interior edge between two boundary vertices */
        if (ba != bb) {
            int want = ba ? 0 : 1;
            if (fixed >= 0 && fixed != want) return false;
            fixed = want;
        }
    }
    if (fixed >= 0) {
        *keep = fixed == 0 ? a : b;
        memcpy(pos, fixed == 0 ? xa : xb, 3 * sizeof(double));
        *cost = quadric_eval(&Q, pos);
        return true;
    }
    *keep = a;
    double mid[3] = {0.5 * (xa[0] + xb[0]), 0.5 * (xa[1] + xb[1]), 0.5 * (xa[2] + xb[2])};
    /* between two boundary vertices the vertex stays on the segment; elsewhere the optimum when it is
     * well defined (and not far away: within the edge's length of the midpoint) */
    if (!(ba && bb) && quadric_optimum(&Q, pos)) {
        double d[3], e[3];
        meshd_sub3(d, pos, mid), meshd_sub3(e, xb, xa);
        if (meshd_dot3(d, d) <= meshd_dot3(e, e)) {
            *cost = quadric_eval(&Q, pos);
            return true;
        }
    }
    const double *cands[3] = {xa, xb, mid};
    *cost = INFINITY;
    for (int k = 0; k < 3; k++) {
        double c = quadric_eval(&Q, cands[k]);
        if (c < *cost) *cost = c, memcpy(pos, cands[k], 3 * sizeof(double));
    }
    return true;
}

static bool push_edge(simp *s, int32_t a, int32_t b)
{
    double pos[3], cost;
    int32_t keep;
    if (!placement(s, a, b, pos, &keep, &cost)) return true;
    int32_t other = keep == a ? b : a;
    return heap_push(s, (candidate){cost, keep, other, s->version[keep], s->version[other]});
}

/* May b go into a at pos? The link condition, no doubled face, no fold, no new sliver. */
static bool collapse_ok(simp *s, int32_t a, int32_t b, const double pos[3])
{
    /* the link condition: the common neighbours are exactly the vertices opposite the edge */
    uint32_t common = next_mark(s), in_a = common - 1;
    for (uint32_t i = 0; i < s->vf_n[a]; i++) {
        const int32_t *t = s->faces + 3 * (size_t)s->vf[a][i];
        if (s->dead_face[s->vf[a][i]]) continue;
        for (int k = 0; k < 3; k++)
            if (t[k] != a) s->stamp[t[k]] = in_a;
    }
    size_t shared = 0, opposite = 0;
    for (uint32_t i = 0; i < s->vf_n[b]; i++) {
        int32_t f = s->vf[b][i];
        if (s->dead_face[f]) continue;
        const int32_t *t = s->faces + 3 * (size_t)f;
        bool on_edge = face_has(s, f, a);
        for (int k = 0; k < 3; k++) {
            int32_t w = t[k];
            if (w == a || w == b) continue;
            if (on_edge) opposite++;
            if (s->stamp[w] == in_a) s->stamp[w] = common, shared++;
        }
    }
    /* nor may a part vanish (a lone triangle, two triangles on this edge), nor an interior
     * edge between two boundary vertices pinch the surface */
    size_t rest = 0;
    for (int end = 0; end < 2; end++) {
        int32_t v = end ? b : a;
        for (uint32_t i = 0; i < s->vf_n[v]; i++) {
            int32_t f = s->vf[v][i];
            rest += !s->dead_face[f] && !(face_has(s, f, a) && face_has(s, f, b));
        }
    }
    if (s->p->preserve_topology &&
        (shared != opposite || rest == 0 || (s->boundary[a] && s->boundary[b] && opposite == 2))) {
        s->refused_topology++;
        return false;
    }
    /* the edge part: each edge (a, c), (b, c) to a vertex c opposite the edge merges into
     * one; it must keep a face (else a triangle hanging by that edge or a vertex vanishes)
     * and, where it had three or more, stay non-manifold */
    for (uint32_t i = 0; i < s->vf_n[b] && s->p->preserve_topology; i++) {
        int32_t f = s->vf[b][i];
        if (s->dead_face[f] || !face_has(s, f, a)) continue;
        const int32_t *t = s->faces + 3 * (size_t)f;
        for (int k = 0; k < 3; k++) {
            int32_t c = t[k];
            if (c == a || c == b) continue;
            size_t fa = edge_faces(s, a, c), fb = edge_faces(s, b, c), merged = fa + fb - 2;
            if (merged == 0 || ((fa > 2 || fb > 2) && merged < 3)) {
                s->refused_topology++;
                return false;
            }
        }
    }
    /* no face twice: a surviving face of b, with a for b, must not be a face of a */
    for (uint32_t i = 0; i < s->vf_n[b] && s->p->preserve_topology; i++) {
        int32_t f = s->vf[b][i];
        if (s->dead_face[f] || face_has(s, f, a)) continue;
        const int32_t *t = s->faces + 3 * (size_t)f;
        int32_t o[2], n = 0;
        for (int k = 0; k < 3; k++)
            if (t[k] != b) o[n++] = t[k];
        for (uint32_t j = 0; j < s->vf_n[a]; j++) {
            int32_t g = s->vf[a][j];
            if (!s->dead_face[g] && face_has(s, g, o[0]) && face_has(s, g, o[1])) {
                s->refused_topology++;
                return false;
            }
        }
    }
    /* the faces that stay: no fold, no new sliver */
    const double cos_fold = cos(80 * M_PI / 180), sin_sliver = sin(M_PI / 180);
    for (int end = 0; end < 2; end++) {
        int32_t v = end ? b : a;
        for (uint32_t i = 0; i < s->vf_n[v]; i++) {
            int32_t f = s->vf[v][i];
            if (s->dead_face[f] || (face_has(s, f, a) && face_has(s, f, b))) continue;
            const int32_t *t = s->faces + 3 * (size_t)f;
            const double *P[3], *Q[3];
            for (int k = 0; k < 3; k++) {
                P[k] = s->x + 3 * (size_t)t[k];
                Q[k] = t[k] == v ? pos : P[k];
            }
            double u[3], w[3], n0[3], n1[3];
            meshd_sub3(u, P[1], P[0]), meshd_sub3(w, P[2], P[0]), meshd_cross3(n0, u, w);
            meshd_sub3(u, Q[1], Q[0]), meshd_sub3(w, Q[2], Q[0]), meshd_cross3(n1, u, w);
            double l0 = sqrt(meshd_dot3(n0, n0)), l1 = sqrt(meshd_dot3(n1, n1));
            const double *n_in = s->normal0 + 3 * (size_t)f; /* the input face's unit normal */
            bool was = n_in[0] != 0 || n_in[1] != 0 || n_in[2] != 0;
            if (!(l1 > 0) || (l0 > 0 && meshd_dot3(n0, n1) < cos_fold * l0 * l1) ||
                (was && meshd_dot3(n_in, n1) < cos_fold * l1)) {
                s->refused_fold++;
                return false;
            }
            if (meshd_sin_min_angle(Q[0], Q[1], Q[2]) < sin_sliver && meshd_sin_min_angle(P[0], P[1], P[2]) >= sin_sliver) {
                s->refused_fold++;
                return false;
            }
        }
    }
    return true;
}

/* Collapse b into a at pos; re-cost a's edges. */
static bool collapse(simp *s, int32_t a, int32_t b, const double pos[3])
{
    const double *xa = s->x + 3 * (size_t)a, *xb = s->x + 3 * (size_t)b;
    double e[3], d[3];
    meshd_sub3(e, xb, xa), meshd_sub3(d, pos, xa);
    double ee = meshd_dot3(e, e), t = ee > 0 ? fmin(1, fmax(0, meshd_dot3(d, e) / ee)) : 0;
    size_t n = 1 + 4 * s->field_stride;
    if (s->qa)
        for (size_t k = 0; k < n; k++) s->qa[(size_t)a * n + k] += s->qa[(size_t)b * n + k];
    const double *qa = s->qa ? s->qa + (size_t)a * n : NULL;
    for (size_t k = 0; k < s->field_stride; k++) {
        double *fa = s->fields + (size_t)a * s->field_stride + k;
        if (s->integral[k]) continue; /* an id or a flag: the staying vertex's */
        if (qa && s->attr_scale[k] > 0 && qa[0] > 0) /* the quadric's best value at pos */
            *fa = (meshd_dot3(qa + 1 + 4 * k, pos) + qa[4 + 4 * k]) / qa[0] / s->attr_scale[k];
        else
            *fa += t * (s->fields[(size_t)b * s->field_stride + k] - *fa);
        *fa = fmin(s->hi[k], fmax(s->lo[k], *fa)); /* a colour stays a colour */
    }
    memcpy(s->x + 3 * (size_t)a, pos, 3 * sizeof(double));
    quadric_sum(&s->Q[a], &s->Q[a], &s->Q[b]);
    s->boundary[a] |= s->boundary[b];
    s->pinned[a] |= s->pinned[b];
    int32_t opposite[2] = {-1, -1}; /* the faces on the edge die: their third vertices */
    int nopp = 0;
    for (uint32_t i = 0; i < s->vf_n[b]; i++) {
        int32_t f = s->vf[b][i];
        if (s->dead_face[f]) continue;
        int32_t *tf = s->faces + 3 * (size_t)f;
        if (face_has(s, f, a)) {
            s->dead_face[f] = 1;
            s->alive_faces--;
            for (int k = 0; k < 3 && nopp < 2; k++)
                if (tf[k] != a && tf[k] != b) opposite[nopp++] = tf[k];
            continue;
        }
        for (int k = 0; k < 3; k++)
            if (tf[k] == b) tf[k] = a;
        if (!vf_add(s, a, f)) return false;
    }
    s->dead_vertex[b] = 1;
    s->vf_n[b] = 0;
    s->version[a]++, s->version[b]++;
    vf_compact(s, a);
    for (int k = 0; k < nopp; k++) vf_compact(s, opposite[k]); /* the only other dead entries */
    uint32_t seen = next_mark(s);
    for (uint32_t i = 0; i < s->vf_n[a]; i++) {
        const int32_t *tf = s->faces + 3 * (size_t)s->vf[a][i];
        for (int k = 0; k < 3; k++) {
            int32_t w = tf[k];
            if (w == a || s->stamp[w] == seen) continue;
            s->stamp[w] = seen;
            if (!push_edge(s, a, w)) return false;
        }
    }
    /* a collapse refused before at a vertex whose ring just changed may pass now */
    for (uint32_t i = 0; i < s->vf_n[a]; i++) {
        const int32_t *tf = s->faces + 3 * (size_t)s->vf[a][i];
        for (int k = 0; k < 3; k++) {
            int32_t w = tf[k];
            if (w == a || !s->refused[w]) continue;
            s->refused[w] = 0;
            uint32_t once = next_mark(s); /* each of w's edges once */
            for (uint32_t j = 0; j < s->vf_n[w]; j++) {
                const int32_t *tw = s->faces + 3 * (size_t)s->vf[w][j];
                for (int q = 0; q < 3; q++)
                    if (tw[q] != w && tw[q] != a && s->stamp[tw[q]] != once) {
                        s->stamp[tw[q]] = once;
                        if (!push_edge(s, w, tw[q])) return false;
                    }
            }
        }
    }
    s->collapses++;
    return true;
}

/* ---- setup and output ---- */

/* Solve the 4x4 system M x = r by Gaussian elimination with partial pivoting; false when
 * M is singular. */
static bool solve4(double M[4][4], double r[4], double x[4])
{
    int perm[4] = {0, 1, 2, 3};
    for (int c = 0; c < 4; c++) {
        int best = c;
        for (int i = c + 1; i < 4; i++)
            if (fabs(M[perm[i]][c]) > fabs(M[perm[best]][c])) best = i;
        int t = perm[c];
        perm[c] = perm[best], perm[best] = t;
        double pv = M[perm[c]][c];
        if (!(fabs(pv) > 1e-300)) return false;
        for (int i = c + 1; i < 4; i++) {
            double f = M[perm[i]][c] / pv;
            for (int k = c; k < 4; k++) M[perm[i]][k] -= f * M[perm[c]][k];
            r[perm[i]] -= f * r[perm[c]];
        }
    }
    for (int c = 3; c >= 0; c--) {
        double v = r[perm[c]];
        for (int k = c + 1; k < 4; k++) v -= M[perm[c]][k] * x[k];
        x[c] = v / M[perm[c]][c];
    }
    return isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]) && isfinite(x[3]);
}

/* The attribute terms: per face and field component, the gradient g (in the face's plane)
 * and offset d of the component's linear interpolant, added to the corners' quadrics. */
static meshd_status attribute_quadrics(simp *s, const meshd_mesh *in, meshd_run *run)
{
    size_t m = s->field_stride, n = 1 + 4 * m, nv = s->nv;
    s->attr_scale = meshd_calloc(m, sizeof(double));
    s->qa = meshd_calloc(nv * n + 1, sizeof(double));
    s->qa_tmp = meshd_calloc(n, sizeof(double));
    if (!s->attr_scale || !s->qa || !s->qa_tmp)
        return meshd_fail(run, MESHD_E_NOMEM, "simplify: out of memory for the attribute quadrics");
    for (size_t k = 0; k < m; k++) {
        bool finite = true; /* a component with a NaN or an infinity stays out */
        for (size_t v = 0; v < nv && finite; v++) finite = isfinite(s->fields[v * m + k]);
        if (finite && s->hi[k] > s->lo[k] && !s->integral[k])
            s->attr_scale[k] = s->p->attribute_weight * s->diag / (s->hi[k] - s->lo[k]);
    }
    for (size_t f = 0; f < s->nf; f++) {
        const int32_t *t = in->faces + 3 * f;
        const double *P[3] = {s->x + 3 * (size_t)t[0], s->x + 3 * (size_t)t[1], s->x + 3 * (size_t)t[2]};
        const double *nrm = s->normal0 + 3 * f; /* the plane's normal, from setup */
        double weight = meshd_triangle_area(P[0], P[1], P[2]);
        if (!(weight > 0)) continue;
        for (int c = 0; c < 3; c++) s->qa[(size_t)t[c] * n] += weight;
        for (size_t k = 0; k < m; k++) {
            if (!(s->attr_scale[k] > 0)) continue;
            double M[4][4], r[4], x[4];
            for (int i = 0; i < 3; i++) {
                M[i][0] = P[i][0], M[i][1] = P[i][1], M[i][2] = P[i][2], M[i][3] = 1;
                r[i] = s->attr_scale[k] * s->fields[(size_t)t[i] * m + k];
            }
            M[3][0] = nrm[0], M[3][1] = nrm[1], M[3][2] = nrm[2], M[3][3] = 0, r[3] = 0;
            if (!solve4(M, r, x)) continue;
            for (int c = 0; c < 3; c++) {
                quadric *Q = &s->Q[t[c]];
                double wsum = Q->wsum;
                quadric_add_plane(Q, x, x[3], weight); /* (g . p + d)^2, not a plane's weight */
                Q->wsum = wsum;
                double *qa = s->qa + (size_t)t[c] * n + 1 + 4 * k;
                for (int i = 0; i < 3; i++) qa[i] += weight * x[i];
                qa[3] += weight * x[3];
            }
        }
        if ((f & 4095) == 0) {
            meshd_status st = meshd_run_poll(run, f, s->nf);
            if (st) return st;
        }
    }
    return MESHD_OK;
}

/* Fields that name things rather than measure them: carried from the vertex that stays. */
static bool is_id_field(const char *name)
{
    static const char *const ids[] = {"source_vertex", "vertex_id", "chart", "is_boundary", NULL};
    for (int i = 0; ids[i]; i++)
        if (strcmp(name, ids[i]) == 0) return true;
    return false;
}

static meshd_status setup(simp *s, const meshd_mesh *in, meshd_run *run)
{
    size_t nv = s->nv = in->vertex_count, nf = s->nf = s->alive_faces = in->face_count;
    s->x = meshd_malloc_array(3 * nv + 1, sizeof(double));
    s->faces = meshd_malloc_array(3 * nf + 1, sizeof(int32_t));
    s->dead_face = meshd_calloc(nf + 1, 1);
    s->dead_vertex = meshd_calloc(nv + 1, 1);
    s->boundary = meshd_calloc(nv + 1, 1);
    s->pinned = meshd_calloc(nv + 1, 1);
    s->refused = meshd_calloc(nv + 1, 1);
    s->Q = meshd_calloc(nv + 1, sizeof *s->Q);
    s->version = meshd_calloc(nv + 1, sizeof *s->version);
    s->vf = meshd_calloc(nv + 1, sizeof *s->vf);
    s->vf_n = meshd_calloc(nv + 1, sizeof *s->vf_n);
    s->vf_cap = meshd_calloc(nv + 1, sizeof *s->vf_cap);
    s->stamp = meshd_calloc(nv + 1, sizeof *s->stamp);
    for (size_t i = 0; i < in->vertex_fields.count; i++) s->field_stride += in->vertex_fields.items[i].dims;
    s->fields = meshd_malloc_array(s->field_stride * nv + 1, sizeof(double));
    if (!s->x || !s->faces || !s->dead_face || !s->dead_vertex || !s->boundary || !s->pinned || !s->refused ||
        !s->Q || !s->version || !s->vf || !s->vf_n || !s->vf_cap || !s->stamp || !s->fields)
        return meshd_fail(run, MESHD_E_NOMEM, "simplify: out of memory for %zu vertices", nv);
    memcpy(s->x, in->positions, 3 * nv * sizeof(double));
    memcpy(s->faces, in->faces, 3 * nf * sizeof(int32_t));
    if (!(s->integral = meshd_malloc_array(s->field_stride + 1, 1)))
        return meshd_fail(run, MESHD_E_NOMEM, "simplify: out of memory for the fields");
    for (size_t v = 0, off = 0; v < nv; v++)
        for (size_t i = 0; i < in->vertex_fields.count; i++) {
            const meshd_field *f = &in->vertex_fields.items[i];
            memcpy(s->fields + off, f->data + f->dims * v, f->dims * sizeof(double));
            off += f->dims;
        }
    s->lo = meshd_malloc_array(s->field_stride + 1, sizeof(double));
    s->hi = meshd_malloc_array(s->field_stride + 1, sizeof(double));
    s->normal0 = meshd_calloc(3 * nf + 1, sizeof(double));
    if (!s->lo || !s->hi || !s->normal0) return meshd_fail(run, MESHD_E_NOMEM, "simplify: out of memory");
    for (size_t i = 0, k = 0; i < in->vertex_fields.count; i++) {
        bool id = is_id_field(in->vertex_fields.items[i].name);
        for (uint32_t d = 0; d < in->vertex_fields.items[i].dims; d++, k++) {
            s->integral[k] = id;
            s->lo[k] = INFINITY, s->hi[k] = -INFINITY;
            for (size_t v = 0; v < nv; v++) {
                double x = s->fields[v * s->field_stride + k];
                if (isfinite(x)) s->lo[k] = fmin(s->lo[k], x), s->hi[k] = fmax(s->hi[k], x);
            }
        }
    }
    /* each vertex's face list sized once, with room for a few collapses */
    for (size_t c = 0; c < 3 * nf; c++) s->vf_cap[in->faces[c]]++;
    for (size_t v = 0; v < nv; v++) {
        s->vf_cap[v] = 2 * s->vf_cap[v] + 4;
        if (!(s->vf[v] = meshd_malloc_array(s->vf_cap[v], sizeof **s->vf)))
            return meshd_fail(run, MESHD_E_NOMEM, "simplify: out of memory for %zu faces", nf);
    }
    for (size_t f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            int32_t v = in->faces[3 * f + (size_t)k];
            s->vf[v][s->vf_n[v]++] = (int32_t)f;
        }
    /* face planes, weighted by area */
    for (size_t f = 0; f < nf; f++) {
        const int32_t *t = in->faces + 3 * f;
        const double *A = s->x + 3 * (size_t)t[0], *B = s->x + 3 * (size_t)t[1], *C = s->x + 3 * (size_t)t[2];
        double u[3], w[3], n[3];
        meshd_sub3(u, B, A), meshd_sub3(w, C, A), meshd_cross3(n, u, w);
        double len = sqrt(meshd_dot3(n, n));
        if (!(len > 0)) continue;
        for (int k = 0; k < 3; k++) n[k] /= len;
        memcpy(s->normal0 + 3 * f, n, sizeof n);
        for (int k = 0; k < 3; k++) quadric_add_plane(&s->Q[t[k]], n, -meshd_dot3(n, A), 0.5 * len);
    }
    if (s->p->attribute_weight > 0 && s->field_stride > 0) {
        meshd_status ast = attribute_quadrics(s, in, run);
        if (ast) return ast;
    }
    /* edges: boundary planes, non-manifold pins, the first candidates */
    meshd_adjacency *adj = NULL;
    meshd_status st = meshd_adjacency_build(in, &adj, run);
    if (st) return st;
    for (size_t v = 0; v < nv; v++)
        for (uint32_t k = adj->start[v]; k < adj->start[v + 1]; k++) {
            int32_t w = adj->neighbor[k];
            if (adj->faces[k] == 1) s->boundary[v] = 1;
            if (adj->faces[k] > 2) s->pinned[v] = 1;
            if (adj->faces[k] != 1 || w < (int32_t)v) continue;
            /* the plane through the boundary edge perpendicular to its face, weight 100 */
            for (uint32_t i = 0; i < s->vf_n[v]; i++) {
                const int32_t *t = in->faces + 3 * (size_t)s->vf[v][i];
                if (t[0] != w && t[1] != w && t[2] != w) continue;
                const double *A = s->x + 3 * (size_t)t[0], *B = s->x + 3 * (size_t)t[1], *C = s->x + 3 * (size_t)t[2];
                double u[3], z[3], fn[3], e[3], n[3];
                meshd_sub3(u, B, A), meshd_sub3(z, C, A), meshd_cross3(fn, u, z);
                meshd_sub3(e, s->x + 3 * (size_t)w, s->x + 3 * v);
                meshd_cross3(n, e, fn);
                double len = sqrt(meshd_dot3(n, n)), el = sqrt(meshd_dot3(e, e));
                if (!(len > 0)) break;
                for (int c = 0; c < 3; c++) n[c] /= len;
                double d = -meshd_dot3(n, s->x + 3 * v);
                quadric_add_plane(&s->Q[v], n, d, 100 * el * el);
                quadric_add_plane(&s->Q[w], n, d, 100 * el * el);
                break;
            }
        }
    /* the edges, and room for the re-costed ones (a collapse pushes its vertex's valence) */
    if (!meshd_array_reserve(&s->heap, &s->heap_cap, 2 * (size_t)adj->start[nv] + 16, sizeof *s->heap))
        st = meshd_fail(run, MESHD_E_NOMEM, "simplify: out of memory for the edge heap");
    for (size_t v = 0; v < nv && !st; v++)
        for (uint32_t k = adj->start[v]; k < adj->start[v + 1]; k++) {
            int32_t w = adj->neighbor[k];
            if (w > (int32_t)v && !push_edge(s, (int32_t)v, w)) {
                st = meshd_fail(run, MESHD_E_NOMEM, "simplify: out of memory for the edge heap");
                break;
            }
        }
    meshd_adjacency_free(adj);
    return st;
}

/* The alive faces and the vertices they use, in order; the fields carried. */
static meshd_status output(const simp *s, const meshd_mesh *in, meshd_mesh **out, meshd_run *run)
{
    int32_t *index = meshd_malloc_array(s->nv + 1, sizeof(int32_t));
    if (!index) return meshd_fail(run, MESHD_E_NOMEM, "simplify: out of memory for the output");
    for (size_t v = 0; v < s->nv; v++) index[v] = -1;
    size_t nv = 0, nf = 0;
    for (size_t f = 0; f < s->nf; f++) {
        if (s->dead_face[f]) continue;
        nf++;
        for (int k = 0; k < 3; k++) {
            int32_t v = s->faces[3 * f + (size_t)k];
            if (index[v] < 0) index[v] = (int32_t)nv++;
        }
    }
    meshd_mesh *m = meshd_mesh_create(nv, nf, run);
    if (!m) {
        meshd_free(index);
        return MESHD_E_NOMEM;
    }
    size_t g = 0;
    for (size_t f = 0; f < s->nf; f++) {
        if (s->dead_face[f]) continue;
        for (int k = 0; k < 3; k++) m->faces[3 * g + (size_t)k] = index[s->faces[3 * f + (size_t)k]];
        g++;
    }
    for (size_t v = 0; v < s->nv; v++)
        if (index[v] >= 0) memcpy(m->positions + 3 * (size_t)index[v], s->x + 3 * v, 3 * sizeof(double));
    size_t off = 0;
    for (size_t i = 0; i < in->vertex_fields.count; i++) {
        const meshd_field *f = &in->vertex_fields.items[i];
        double *d = meshd_mesh_add_field(m, false, f->name, f->dims, run);
        if (!d) {
            meshd_free(index);
            meshd_mesh_free(m);
            return MESHD_E_NOMEM;
        }
        for (size_t v = 0; v < s->nv; v++)
            if (index[v] >= 0)
                memcpy(d + f->dims * (size_t)index[v], s->fields + v * s->field_stride + off, f->dims * sizeof(double));
        off += f->dims;
    }
    meshd_free(index);
    *out = m;
    return MESHD_OK;
}

meshd_status meshd_simplify(const meshd_mesh *in, const meshd_simplify_params *p, meshd_mesh **out,
                            meshd_stats *stats, meshd_run *run)
{
    meshd_simplify_params defaults;
    if (!p) {
        meshd_simplify_params_init(&defaults);
        p = &defaults;
    }
    meshd_status st = meshd_op_validate(&meshd_op_simplify, p, run);
    if (st) return st;
    if ((st = meshd_mesh_validate(in, run))) return st;
    double t0 = meshd_now();
    size_t target = p->target_faces ? p->target_faces : (size_t)(p->target_ratio * (double)in->face_count + 0.5);
    simp s = {.p = p, .diag = meshd_mesh_bbox_diagonal(in)};
    meshd_mesh *res = NULL;
    meshd_run_stage(run, "setup", 0, 0.1);
    if ((st = setup(&s, in, run))) goto done;
    double t_setup = meshd_now() - t0;
    meshd_run_stage(run, "collapse", 0.1, 0.8);
    double limit = p->max_error > 0 ? p->max_error * s.diag : INFINITY, limit2 = limit * limit;
    const char *stopped = "target";
    size_t start_faces = s.alive_faces, polls = 0;
    while (s.alive_faces > target) {
        if (s.heap_n == 0) {
            stopped = "no valid collapse";
            break;
        }
        if ((++polls & 255) == 0 &&
            (st = meshd_run_poll(run, start_faces - s.alive_faces, start_faces - (target < start_faces ? target : 0))))
            goto done;
        candidate c = heap_pop(&s);
        if (s.dead_vertex[c.a] || s.dead_vertex[c.b] || s.version[c.a] != c.ver_a || s.version[c.b] != c.ver_b)
            continue; /* stale */
        if (c.cost > limit2) {
            stopped = "max_error";
            break;
        }
        double pos[3], cost;
        int32_t keep;
        if (!placement(&s, c.a, c.b, pos, &keep, &cost)) {
            s.refused_boundary++;
            continue;
        }
        int32_t gone = keep == c.a ? c.b : c.a;
        if (!collapse_ok(&s, keep, gone, pos)) {
            s.refused[keep] = s.refused[gone] = 1;
            continue;
        }
        if (!collapse(&s, keep, gone, pos)) {
            st = meshd_fail(run, MESHD_E_NOMEM, "simplify: out of memory collapsing edges");
            goto done;
        }
        s.max_cost = fmax(s.max_cost, c.cost);
    }
    double t_collapse = meshd_now() - t0 - t_setup;
    if ((st = output(&s, in, &res, run))) goto done;
    if (stats) {
        meshd_tri_quality q;
        meshd_quality_triangles(res, &q);
        double dn = s.diag > 0 ? s.diag : 1, hin = NAN, hout = NAN, mout = NAN, min_ = NAN;
        double t1 = meshd_now();
        if (p->measure_distance) {
            meshd_run_stage(run, "distance", 0.8, 1.0);
            if ((st = meshd_quality_distance(res, in, &hout, &mout, run)) ||
                (st = meshd_quality_distance(in, res, &hin, &min_, run)))
                goto done;
        }
        meshd_stats_set_num(stats, "faces_before", (double)in->face_count);
        meshd_stats_set_num(stats, "faces", (double)res->face_count);
        meshd_stats_set_num(stats, "vertices_before", (double)in->vertex_count);
        meshd_stats_set_num(stats, "vertices", (double)res->vertex_count);
        meshd_stats_set_num(stats, "target_faces", (double)target);
        meshd_stats_set_num(stats, "target_reached", s.alive_faces <= target);
        meshd_stats_set_str(stats, "stopped_by", stopped);
        meshd_stats_set_num(stats, "collapses", (double)s.collapses);
        meshd_stats_set_num(stats, "max_error", sqrt(s.max_cost) / dn);
        meshd_stats_set_num(stats, "refused_topology", (double)s.refused_topology);
        meshd_stats_set_num(stats, "refused_fold", (double)s.refused_fold);
        meshd_stats_set_num(stats, "refused_boundary", (double)s.refused_boundary);
        meshd_stats_set_num(stats, "min_angle_deg", q.min_angle_deg);
        meshd_stats_set_num(stats, "triangles_below_30_share", q.tris_below_30);
        meshd_stats_set_num(stats, "degenerate_faces", (double)q.degenerate);
        meshd_stats_set_num(stats, "hausdorff_to_input", hout / dn);
        meshd_stats_set_num(stats, "hausdorff_from_input", hin / dn);
        meshd_stats_set_num(stats, "hausdorff", fmax(hin, hout) / dn);
        meshd_stats_set_num(stats, "mean_distance_to_input", mout / dn);
        meshd_stats_set_num(stats, "time_setup_s", t_setup);
        meshd_stats_set_num(stats, "time_collapse_s", t_collapse);
        meshd_stats_set_num(stats, "time_distance_s", meshd_now() - t1);
    }
    *out = res;
    res = NULL;
done:
    meshd_mesh_free(res);
    simp_free(&s);
    return st;
}
