#include "algo/parameterize.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "algo/cut.h"
#include "algo/flatten.h"
#include "algo/pieces.h"
#include "halfedge.h"
#include "topology.h"
#include "vec3.h"

static const double *pos(const meshd_mesh *m, int32_t v)
{
    return m->positions + 3 * (size_t)v;
}

/* 3D area of face f. */
static double area3(const meshd_mesh *m, size_t f)
{
    const int32_t *t = m->faces + 3 * f;
    return meshd_triangle_area(pos(m, t[0]), pos(m, t[1]), pos(m, t[2]));
}

static const char *const method_names[] = {"tutte", "shape_preserving", "mean_value", "harmonic",
                                           "lscm", "abf", NULL};

/* LSCM and ABF++ leave the boundary free (ABF++'s layout is LSCM's, on its angles). */
static bool free_boundary(meshd_param_method m)
{
    return m == MESHD_PARAM_LSCM || m == MESHD_PARAM_ABF;
}
static const char *const boundary_names[] = {"circle", "square", NULL};
static const char *const cut_names[] = {"auto", "none", NULL};
static const char *const pinning_names[] = {"farthest", "free", NULL};

static const meshd_param_decl param_params[] = {
    {MESHD_PARAM_FIELD(meshd_param_params, method), MESHD_PARAM_ENUM,
     MESHD_PARAM_LSCM, 0, 0, method_names,
     "tutte (uniform weights), shape_preserving (Floater 1997), mean_value (Floater 2003), "
     "harmonic (cotan): boundary fixed on a circle or square; lscm: free boundary, conformal "
     "(Levy et al. 2002); abf: free boundary, the angles of ABF++ (Sheffer et al. 2005) laid "
     "out by LSCM: less angle distortion on strongly curved surfaces"},
    {MESHD_PARAM_FIELD(meshd_param_params, boundary), MESHD_PARAM_ENUM,
     MESHD_BOUNDARY_CIRCLE, 0, 0, boundary_names,
     "fixed-boundary methods: the boundary loop on the unit circle or square, by arc length"},
    {MESHD_PARAM_FIELD(meshd_param_params, cut), MESHD_PARAM_ENUM,
     MESHD_CUT_AUTO, 0, 0, cut_names,
     "auto: cut a closed or multiply-bounded surface into a disk along a short seam; "
     "none: refuse anything that is not a disk"},
    {MESHD_PARAM_FIELD(meshd_param_params, pinning), MESHD_PARAM_ENUM,
     MESHD_PINNING_FARTHEST, 0, 0, pinning_names,
     "lscm, abf: farthest = the two boundary vertices farthest apart pinned (classic LSCM); free = "
     "no pins, the energy normalized over the boundary (Mullen et al. 2008; on a planar or "
     "developable disk any conformal map has zero energy, so it need not be a similarity)"},
    {MESHD_PARAM_FIELD(meshd_param_params, pin_a), MESHD_PARAM_INT,
     -1, -1, INT32_MAX, NULL,
     "lscm, abf: first pinned vertex (input index), overriding pinning; -1 = none"},
    {MESHD_PARAM_FIELD(meshd_param_params, pin_b), MESHD_PARAM_INT,
     -1, -1, INT32_MAX, NULL,
     "lscm, abf: second pinned vertex (input index), given with pin_a"},
    {MESHD_PARAM_FIELD(meshd_param_params, repair_flips), MESHD_PARAM_BOOL,
     1, 0, 0, NULL,
     "lscm, abf: re-embed the neighbourhood of any folded triangle with convex weights"},
    {MESHD_PARAM_FIELD(meshd_param_params, abf_max_steps), MESHD_PARAM_INT,
     20, 1, 200, NULL,
     "abf: Newton steps at most (each a sparse factorization); a chart not converged to "
     "1e-9 rad by then is laid out from its 3D angles, as lscm (stats: abf_fallbacks)"},
    {MESHD_PARAM_FIELD(meshd_param_params, split_charts), MESHD_PARAM_BOOL,
     1, 0, 0, NULL,
     "split a chart whose map folds or overlaps itself into smaller charts until each is "
     "one-to-one (false: one chart per component, folds and overlaps counted)"},
    {MESHD_PARAM_FIELD(meshd_param_params, max_area_shrink), MESHD_PARAM_NUMBER,
     0, 0, 1e15, NULL,
     "with split_charts: also split a chart where a triangle gets less than 1/max_area_shrink "
     "of its share of the surface in the chart's uv area (a conformal map shrinks "
     "protrusions exponentially; 1000 keeps the texel density within that factor); 0 = no "
     "limit"},
    {MESHD_PARAM_FIELD(meshd_param_params, padding), MESHD_PARAM_NUMBER,
     0.005, 0, 0.2, NULL,
     "gap between packed charts, as a share of the atlas side (0.005: 5 texels at 1024)"},
};

static const meshd_field_decl param_fields[] = {
    {"uv", 2, "texture coordinates in [0,1]^2 (aspect ratio kept)", NULL},
    {"angle_distortion", 1, "sigma1/sigma2 of the triangles' Jacobians, area-weighted per vertex (1 = conformal)", NULL},
    {"area_distortion", 1, "log of the normalized uv/3D area ratio, area-weighted per vertex (0 = kept)", NULL},
    {"source_vertex", 1, "input vertex of each output vertex (vertices on a seam are duplicated)", NULL},
    {"chart", 1, "the chart of each vertex, 0, 1, ... (one per part, more where a chart was split)", NULL},
};

static meshd_status check_pins(const void *params, meshd_run *run)
{
    const meshd_param_params *p = params;
    if ((p->pin_a < 0) != (p->pin_b < 0))
        return meshd_fail_param(run, MESHD_E_PARAM, p->pin_a < 0 ? "pin_a" : "pin_b",
                                "pin_a and pin_b are given together (or both left at -1)");
    if (p->pin_a >= 0 && p->pin_a == p->pin_b)
        return meshd_fail_param(run, MESHD_E_PARAM, "pin_b",
                                "pin_b = %ld is pin_a: the two pins must be different vertices",
                                p->pin_b);
    return MESHD_OK;
}

static meshd_status run_op(const meshd_mesh *in, const void *params, meshd_mesh **out,
                           meshd_stats *stats, meshd_run *run)
{
    return meshd_parameterize(in, params, out, stats, run);
}

const meshd_op meshd_op_parameterize = {
    .name = "parameterize",
    .summary = "flatten a surface to the plane: Tutte, Floater shape-preserving and mean-value, "
               "harmonic, LSCM, ABF++; seams cut automatically",
    .params = param_params,
    .param_count = sizeof param_params / sizeof param_params[0],
    .params_size = sizeof(meshd_param_params),
    .fields = param_fields,
    .field_count = sizeof param_fields / sizeof param_fields[0],
    .run = run_op,
    .check = check_pins,
};

/* ---- distortion ---- */

#define SIGMA_CAP 1e12
#define LOG_CAP 30.0

meshd_status meshd_uv_measure(const meshd_mesh *m, const double *uv, meshd_uv_quality *q,
                              double *angle_field, double *area_field, meshd_run *run)
{
    size_t nv = m->vertex_count, nf = m->face_count;
    double *weight = NULL;
    if (angle_field || area_field) {
        if (!(weight = meshd_calloc(nv ? nv : 1, sizeof(double))))
            return meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for distortion");
        if (angle_field) memset(angle_field, 0, nv * sizeof(double));
        if (area_field) memset(area_field, 0, nv * sizeof(double));
    }
    *q = (meshd_uv_quality){0};
    double total3 = 0, total_uv = 0;
    for (size_t f = 0; f < nf; f++) {
        const int32_t *t = m->faces + 3 * f;
        total3 += area3(m, f);
        const double *u0 = uv + 2 * t[0], *u1 = uv + 2 * t[1], *u2 = uv + 2 * t[2];
        double a = 0.5 * ((u1[0] - u0[0]) * (u2[1] - u0[1]) - (u1[1] - u0[1]) * (u2[0] - u0[0]));
        q->signed_area += a;
        total_uv += fabs(a);
    }
    double scale = total3 > 0 && total_uv > 0 ? sqrt(total_uv / total3) : 1; /* uv to surface area */
    double l2 = 0;
    for (size_t f = 0; f < nf; f++) {
        const int32_t *t = m->faces + 3 * f;
        const double *p0 = pos(m, t[0]);
        double e1[3], e2[3], c[3];
        meshd_sub3(e1, pos(m, t[1]), p0);
        meshd_sub3(e2, pos(m, t[2]), p0);
        meshd_cross3(c, e1, e2);
        double area3 = 0.5 * sqrt(meshd_dot3(c, c));
        double L1 = sqrt(meshd_dot3(e1, e1));
        const double *u0 = uv + 2 * t[0], *u1 = uv + 2 * t[1], *u2 = uv + 2 * t[2];
        double U1[2] = {u1[0] - u0[0], u1[1] - u0[1]}, U2[2] = {u2[0] - u0[0], u2[1] - u0[1]};
        double auv = 0.5 * (U1[0] * U2[1] - U1[1] * U2[0]);
        double longest = fmax(U1[0] * U1[0] + U1[1] * U1[1],
                              fmax(U2[0] * U2[0] + U2[1] * U2[1],
                                   (U2[0] - U1[0]) * (U2[0] - U1[0]) + (U2[1] - U1[1]) * (U2[1] - U1[1])));
        bool degenerate = !(fabs(auv) > 1e-14 * longest);
        if (degenerate)
            q->degenerate++;
        else if (auv < 0)
            q->flipped++;
        double angle = 1, logratio = 0;
        if (area3 > 0 && L1 > 0 && total3 > 0) {
            /* the triangle in its own frame: P1 = (L1, 0), P2 = (px, py) */
            double px = meshd_dot3(e2, e1) / L1, py = 2 * area3 / L1;
            double ja = U1[0] / L1, jc = U1[1] / L1;
            double jb = (U2[0] * L1 - U1[0] * px) / (L1 * py), jd = (U2[1] * L1 - U1[1] * px) / (L1 * py);
            double E = 0.5 * (ja + jd), F = 0.5 * (ja - jd), G = 0.5 * (jc + jb), H = 0.5 * (jc - jb);
            double Q = hypot(E, H), R = hypot(F, G);
            double s1 = Q + R, s2 = fabs(Q - R);
            angle = !degenerate && s2 > s1 / SIGMA_CAP ? s1 / s2 : SIGMA_CAP;
            /* stretch of the texture map uv -> surface, uv scaled to the surface's area */
            double big = !degenerate && s2 * scale > 1 / SIGMA_CAP ? 1 / (s2 / scale) : SIGMA_CAP;
            double small = s1 * scale > 1 / SIGMA_CAP ? 1 / (s1 / scale) : SIGMA_CAP;
            l2 += 0.5 * (big * big + small * small) * area3 / total3;
            q->stretch_linf = fmax(q->stretch_linf, big);
            double ratio = total_uv > 0 ? (fabs(auv) / total_uv) / (area3 / total3) : 0;
            logratio = ratio > 0 ? fmax(-LOG_CAP, fmin(LOG_CAP, log(ratio))) : -LOG_CAP;
            q->angle_mean += angle * area3 / total3;
            q->area_mean += fabs(logratio) * area3 / total3;
            q->angle_max = fmax(q->angle_max, angle);
            q->area_max = fmax(q->area_max, fabs(logratio));
        }
        if (weight)
            for (int k = 0; k < 3; k++) {
                double w = area3 > 0 ? area3 : 0;
                weight[t[k]] += w;
                if (angle_field) angle_field[t[k]] += w * angle;
                if (area_field) area_field[t[k]] += w * logratio;
            }
    }
    q->stretch_l2 = sqrt(l2);
    if (weight)
        for (size_t v = 0; v < nv; v++) {
            double w = weight[v];
            if (angle_field) angle_field[v] = w > 0 ? angle_field[v] / w : 1;
            if (area_field) area_field[v] = w > 0 ? area_field[v] / w : 0;
        }
    meshd_free(weight);
    return MESHD_OK;
}

/* Pairs of boundary edges of the layout that cross (edges sharing a vertex excepted): with
 * no folded triangle, 0 means the map is one-to-one; a positive count is a global overlap
 * (a protrusion's boundary laid over another part's), which texture mapping cannot use
 * either. uv in [0,1]^2; a uniform grid of about nb cells, each pair tested in the first
 * cell both edges cover, so each crossing is counted once. */
meshd_status meshd_uv_boundary_overlaps(const double *uv, const int32_t *loop, size_t nb,
                                        size_t *crossings, meshd_run *run)
{
    *crossings = 0;
    if (nb < 4) return MESHD_OK;
    size_t g = 1;
    while (g * g < nb) g++;
    uint32_t *count = meshd_calloc(g * g + 1, sizeof(uint32_t));
    uint32_t *box = meshd_malloc_array(nb, 4 * sizeof(uint32_t)); /* x0 y0 x1 y1 cells */
    uint32_t *item = NULL;
    meshd_status st = MESHD_OK;
    if (!count || !box) goto nomem;
    size_t total = 0;
    for (size_t k = 0; k < nb; k++) {
        const double *a = uv + 2 * loop[k], *b = uv + 2 * loop[(k + 1) % nb];
        for (int c = 0; c < 2; c++) {
            double lo = fmin(a[c], b[c]), hi = fmax(a[c], b[c]);
            box[4 * k + c] = (uint32_t)fmin((double)(g - 1), fmax(0.0, floor(lo * (double)g)));
            box[4 * k + 2 + c] = (uint32_t)fmin((double)(g - 1), fmax(0.0, floor(hi * (double)g)));
        }
        size_t cells = (size_t)(box[4 * k + 2] - box[4 * k] + 1) * (box[4 * k + 3] - box[4 * k + 1] + 1);
        if (cells > 4 * g) { /* a very long edge: test it against every edge instead */
            box[4 * k] = 0, box[4 * k + 1] = 0, box[4 * k + 2] = (uint32_t)g - 1, box[4 * k + 3] = (uint32_t)g - 1;
            cells = g * g;
        }
        total += cells;
        for (uint32_t y = box[4 * k + 1]; y <= box[4 * k + 3]; y++)
            for (uint32_t x = box[4 * k]; x <= box[4 * k + 2]; x++) count[y * g + x]++;
    }
    /* running ends, then filled from the ends: cell c is item[count[c] .. count[c+1]) */
    for (size_t c = 1; c < g * g; c++) count[c] += count[c - 1];
    count[g * g] = (uint32_t)total;
    if (!(item = meshd_malloc_array(total ? total : 1, sizeof(uint32_t)))) goto nomem;
    for (size_t k = nb; k-- > 0;)
        for (uint32_t y = box[4 * k + 1]; y <= box[4 * k + 3]; y++)
            for (uint32_t x = box[4 * k]; x <= box[4 * k + 2]; x++) item[--count[y * g + x]] = (uint32_t)k;
    for (size_t c = 0; c < g * g; c++) {
        uint32_t cx = (uint32_t)(c % g), cy = (uint32_t)(c / g);
        for (uint32_t p = count[c]; p < count[c + 1]; p++)
            for (uint32_t q = p + 1; q < count[c + 1]; q++) {
                uint32_t e = item[p], f = item[q];
                /* the first cell both cover */
                if (cx != (box[4 * e] > box[4 * f] ? box[4 * e] : box[4 * f]) ||
                    cy != (box[4 * e + 1] > box[4 * f + 1] ? box[4 * e + 1] : box[4 * f + 1]))
                    continue;
                int32_t a0 = loop[e], a1 = loop[(e + 1) % nb], b0 = loop[f], b1 = loop[(f + 1) % nb];
                if (a0 == b0 || a0 == b1 || a1 == b0 || a1 == b1) continue;
                const double *A = uv + 2 * a0, *B = uv + 2 * a1, *C = uv + 2 * b0, *D = uv + 2 * b1;
                double d1 = meshd_uv_side(C, D, A), d2 = meshd_uv_side(C, D, B), d3 = meshd_uv_side(A, B, C), d4 = meshd_uv_side(A, B, D);
                if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
                    (*crossings)++;
            }
        if ((c & 1023) == 0 && (st = meshd_run_poll(run, c, g * g))) goto done;
    }
    goto done;
nomem:
    st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory checking the boundary");
done:
    meshd_free(count);
    meshd_free(box);
    meshd_free(item);
    return st;
}


/* ---- the operation: pieces, charts, packing ---- */

/* One chart of the atlas: a disk and its map. */
typedef struct chart {
    meshd_mesh *m;          /* the disk, owned */
    int32_t *source;        /* per vertex: the input vertex */
    double *uv;             /* 2 per vertex, fitted into [0,1]^2 (longer side) */
    int32_t *loop;          /* the boundary, nb vertices */
    size_t nb;
    size_t overlaps;        /* crossing boundary edges (0 unless it could not be split) */
    double area3d, area_uv; /* area_uv in the fitted frame */
    double scale, offset[2];/* the packing: atlas uv = offset + scale * uv */
} chart;

typedef struct atlas {
    const meshd_mesh *in;
    const meshd_param_params *p;
    chart *charts;
    size_t count, cap;
    meshd_flatten_report rep;
    meshd_pieces *pieces;
    size_t seam_edges;      /* interior edges opened by the cuts to disks */
    size_t split_edges;     /* interior edges opened by splitting charts */
    size_t splits;          /* charts split because their map folded or overlapped */
    size_t solver_retries;  /* charts whose system was singular, split instead */
    size_t faces_total, faces_done;  /* progress: faces of the charts kept so far */
    double floor;                    /* progress reached */
    bool pins_used;
    int32_t pins[2];        /* the pinned input vertices of a one-chart lscm map */
    double t_topology, t_cut, t_pack;
    double packing_efficiency;
    meshd_run_scope scope;  /* the caller's stage, split into this operation's stages */
} atlas;

static void chart_free(chart *c)
{
    meshd_mesh_free(c->m);
    meshd_free(c->source);
    meshd_free(c->uv);
    meshd_free(c->loop);
}

static void atlas_free(atlas *A)
{
    for (size_t i = 0; i < A->count; i++) chart_free(&A->charts[i]);
    meshd_free(A->charts);
    meshd_pieces_free(A->pieces);
}

/* What a mesh is, for the refusal of a non-disk: "1 component, 0 boundary loops, genus 2". */
static void describe(const meshd_topology *t, char *buf, size_t len)
{
    int n = snprintf(buf, len, "%zu component%s, %zu boundary loop%s", t->components,
                     t->components == 1 ? "" : "s", t->boundary_loops,
                     t->boundary_loops == 1 ? "" : "s");
    if (n > 0 && (size_t)n < len) {
        if (t->genus_defined)
            snprintf(buf + n, len - (size_t)n, ", genus %ld", t->genus);
        else
            snprintf(buf + n, len - (size_t)n, ", Euler characteristic %ld", t->euler_characteristic);
    }
}

/* Mirror a clockwise layout, then fit it into [0,1]^2 keeping the aspect ratio. */
static void normalize_uv(double *uv, size_t nv, bool mirror)
{
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (size_t v = 0; v < nv; v++) {
        if (mirror) uv[2 * v] = -uv[2 * v];
        for (int c = 0; c < 2; c++) lo[c] = fmin(lo[c], uv[2 * v + c]), hi[c] = fmax(hi[c], uv[2 * v + c]);
    }
    double ext = fmax(hi[0] - lo[0], hi[1] - lo[1]);
    double s = ext > 0 ? 1 / ext : 1;
    for (size_t v = 0; v < nv; v++)
        for (int c = 0; c < 2; c++) uv[2 * v + c] = fmin(1.0, (uv[2 * v + c] - lo[c]) * s);
}

/* A single triangle needs no solver: laid out with its own edge lengths. */
static void layout_triangle(const meshd_mesh *m, double *uv)
{
    const int32_t *t = m->faces;
    double ab = meshd_dist3(pos(m, t[0]), pos(m, t[1])), ac = meshd_dist3(pos(m, t[0]), pos(m, t[2]));
    double bc = meshd_dist3(pos(m, t[1]), pos(m, t[2]));
    double x = ab > 0 ? (ab * ab + ac * ac - bc * bc) / (2 * ab) : 0;
    memset(uv, 0, 6 * sizeof(double));
    uv[2 * t[1]] = ab;
    uv[2 * t[2]] = x;
    uv[2 * t[2] + 1] = sqrt(fmax(0.0, ac * ac - x * x));
}

/* The caller's pins, when both are vertices of this chart: their local indices. */
static void local_pins(const atlas *A, const int32_t *source, size_t nv, long *pa, long *pb)
{
    *pa = *pb = -1;
    if (A->p->pin_a < 0) return;
    for (size_t v = nv; v-- > 0;) {
        if (source[v] == A->p->pin_a) *pa = (long)v;
        if (source[v] == A->p->pin_b) *pb = (long)v;
    }
    if (*pa < 0 || *pb < 0) *pa = *pb = -1;
}

static meshd_status chart_piece(atlas *A, meshd_mesh *m, int32_t *source, unsigned depth,
                                meshd_run *run);

/* The most any triangle of chart c shrinks: its share of the surface's area over its share
 * of the chart's uv area (triangles of no 3D area left out). */
static double area_shrink(const meshd_mesh *m, const chart *c)
{
    double worst = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        double a3 = area3(m, f) / c->area3d, au = 0.5 * fabs(meshd_uv_area2(m, c->uv, f)) / c->area_uv;
        if (a3 > 1e-12) worst = fmax(worst, au > 0 ? a3 / au : INFINITY);
    }
    return worst;
}

/* Splits in a row, at most: far more than any mesh needs (each halves a chart, about), and
 * a bound on the recursion's stack. */
#define MAX_SPLIT_DEPTH 64

/* Split a chart whose map is not one-to-one into two halves: the faces nearer (in steps
 * across edges) to one or the other of two faces far apart, a and b (the farthest from
 * face 0, and the farthest from a). Each half of a graph Voronoi split is connected, and
 * each is charted again (cut if it is not a disk). Takes m and source. */
static meshd_status split_chart(atlas *A, meshd_mesh *m, int32_t *source, unsigned depth,
                                meshd_run *run)
{
    size_t nf = m->face_count;
    meshd_halfedge *he = NULL;
    meshd_pieces *halves = NULL;
    uint32_t *dist[2] = {meshd_malloc_array(nf, sizeof(uint32_t)), meshd_malloc_array(nf, sizeof(uint32_t))};
    uint32_t *queue = meshd_malloc_array(nf, sizeof(uint32_t));
    meshd_status st;
    if (!dist[0] || !dist[1] || !queue) {
        st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory splitting a chart");
        goto done;
    }
    if ((st = meshd_halfedge_build(m, &he, run))) goto done;
    uint32_t seed = 0;
    for (int pass = 0; pass < 3; pass++) {
        uint32_t *d = dist[pass == 2];
        for (size_t f = 0; f < nf; f++) d[f] = UINT32_MAX;
        size_t head = 0, tail = 0;
        d[seed] = 0, queue[tail++] = seed;
        while (head < tail) {
            uint32_t f = queue[head++];
            for (int k = 0; k < 3; k++) {
                int32_t t = he->twin[3 * f + (uint32_t)k];
                if (t >= 0 && d[t / 3] == UINT32_MAX) d[t / 3] = d[f] + 1, queue[tail++] = (uint32_t)(t / 3);
            }
        }
        seed = queue[tail - 1]; /* the farthest face */
    }
    /* dist[0]: from a; dist[1]: from b. The group of a face: 1 when nearer to b. */
    size_t cut = 0;
    for (size_t f = 0; f < nf; f++) dist[1][f] = dist[1][f] < dist[0][f];
    for (size_t h = 0; h < 3 * nf; h++)
        cut += he->twin[h] > (int32_t)h && dist[1][h / 3] != dist[1][he->twin[h] / 3];
    if ((st = meshd_pieces_split(m, dist[1], &halves, run))) goto done;
    A->split_edges += cut;
    A->splits++;
    for (size_t i = 0; i < halves->count && !st; i++) {
        meshd_piece *pc = &halves->items[i];
        for (size_t v = 0; v < pc->mesh->vertex_count; v++) pc->source_vertex[v] = source[pc->source_vertex[v]];
        st = chart_piece(A, pc->mesh, pc->source_vertex, depth + 1, run);
        pc->mesh = NULL, pc->source_vertex = NULL; /* taken */
    }
done:
    meshd_free(dist[0]);
    meshd_free(dist[1]);
    meshd_free(queue);
    meshd_halfedge_free(he);
    meshd_pieces_free(halves);
    meshd_mesh_free(m);
    meshd_free(source);
    return st;
}

/* Cut a piece into a disk when it is not one, flatten it, and keep it as a chart if its
 * map is one-to-one; split it and chart the halves when not. Takes m and source. */
static meshd_status chart_piece(atlas *A, meshd_mesh *m, int32_t *source, unsigned depth,
                                meshd_run *run)
{
    const meshd_param_params *p = A->p;
    meshd_topology *topo = NULL;
    chart c = {.m = m, .source = source};
    meshd_status st;
    if ((st = meshd_topology_compute(m, &topo, run))) goto fail;
    if (topo->boundary_loops != 1 || topo->euler_characteristic != 1) {
        char what[160];
        describe(topo, what, sizeof what);
        if (p->cut == MESHD_CUT_NONE && depth == 0) { /* a split half is cut already */
            st = meshd_fail(run, MESHD_E_TOPOLOGY,
                            "cut=none needs a disk (1 boundary loop, Euler characteristic 1)%s; "
                            "this %s has %s%s; use cut=auto to cut it open",
                            A->pieces->count > 1 ? " for each component" : "",
                            A->pieces->count > 1 ? "component" : "mesh", what,
                            topo->boundary_loops == 0 ? " (a closed surface)" : "");
            goto fail;
        }
        double t0 = meshd_now();
        meshd_mesh *cm = NULL;
        int32_t *csrc = NULL;
        size_t seam = 0;
        if ((st = meshd_cut_to_disk(m, &cm, &csrc, &seam, run))) goto fail;
        for (size_t v = 0; v < cm->vertex_count; v++) csrc[v] = source[csrc[v]];
        meshd_mesh_free(m);
        meshd_free(source);
        c.m = m = cm, c.source = source = csrc;
        A->seam_edges += seam;
        meshd_topology_free(topo);
        topo = NULL;
        if ((st = meshd_topology_compute(m, &topo, run))) goto fail;
        if (topo->boundary_loops != 1 || topo->euler_characteristic != 1) {
            st = meshd_fail(run, MESHD_E_INTERNAL, "parameterize: the seam did not make a disk");
            goto fail;
        }
        A->t_cut += meshd_now() - t0;
    }
    size_t nv = m->vertex_count, nf = m->face_count;
    c.nb = topo->loop_start[1];
    c.loop = topo->loop_vertices;
    topo->loop_vertices = NULL; /* taken */
    if (!(c.uv = meshd_calloc(2 * nv, sizeof(double)))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for %zu vertices", nv);
        goto fail;
    }
    int32_t pins[2] = {-1, -1}; /* the input vertices lscm pinned here */
    long pa = -1, pb = -1;      /* the caller's pins, when both are in this chart */
    local_pins(A, source, nv, &pa, &pb);
    if (nf == 1) {
        layout_triangle(m, c.uv);
    } else {
        /* this chart's slice of the flatten stage; halves of a split chart get no new
         * slice (progress does not go back) */
        double lo = fmax(A->floor, 0.05 + 0.85 * (double)A->faces_done / (double)A->faces_total);
        double hi = fmax(lo, 0.05 + 0.85 * (double)(A->faces_done + nf) / (double)A->faces_total);
        meshd_run_substage(&A->scope, "flatten", lo, hi);
        A->floor = hi;
        meshd_param_params pp = *p;
        pp.pin_a = pa, pp.pin_b = pb;
        if (!free_boundary(pp.method) && pp.boundary == MESHD_BOUNDARY_SQUARE && c.nb < 4)
            pp.boundary = MESHD_BOUNDARY_CIRCLE; /* a 3-vertex boundary cannot take 4 corners */
        st = meshd_flatten_disk(m, c.loop, c.nb, &pp, c.uv, &A->rep, run);
        if (st == MESHD_E_SOLVER && p->split_charts && depth < MAX_SPLIT_DEPTH) {
            /* degenerate triangles can make a chart's system singular: smaller charts */
            meshd_run_clear(run);
            A->solver_retries++;
            meshd_topology_free(topo);
            meshd_free(c.uv);
            meshd_free(c.loop);
            return split_chart(A, m, source, depth, run);
        }
        if (st) goto fail;
        if (free_boundary(pp.method))
            for (int k = 0; k < 2; k++) pins[k] = A->rep.pins[k] >= 0 ? source[A->rep.pins[k]] : -1;
    }
    double signed_area = 0;
    for (size_t f = 0; f < nf; f++) signed_area += meshd_uv_area2(m, c.uv, f);
    normalize_uv(c.uv, nv, signed_area < 0);
    size_t flips = 0;
    for (size_t f = 0; f < nf; f++) {
        double a = meshd_uv_area2(m, c.uv, f);
        flips += a < 0;
        c.area_uv += 0.5 * fabs(a);
        c.area3d += area3(m, f);
    }
    if ((st = meshd_uv_boundary_overlaps(c.uv, c.loop, c.nb, &c.overlaps, run))) goto fail;
    meshd_topology_free(topo);
    topo = NULL;
    /* a chart that folds or overlaps itself, or shrinks a triangle's share of the texture
     * more than max_area_shrink, is split, down to single triangles at worst (each half is
     * smaller, so this ends) */
    if ((flips || c.overlaps || (p->max_area_shrink > 0 && area_shrink(m, &c) > p->max_area_shrink)) &&
        p->split_charts && nf > 1 && depth < MAX_SPLIT_DEPTH) {
        meshd_free(c.uv);
        meshd_free(c.loop);
        return split_chart(A, m, source, depth, run);
    }
    if (!meshd_array_reserve(&A->charts, &A->cap, A->count + 1, sizeof *A->charts)) {
        st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for the charts");
        goto fail;
    }
    A->charts[A->count++] = c;
    A->faces_done += nf;
    if (pa >= 0) A->pins_used = true; /* kept: the caller's pins are in one chart */
    if (pins[0] >= 0) A->pins[0] = pins[0], A->pins[1] = pins[1];
    return MESHD_OK;
fail:
    meshd_topology_free(topo);
    chart_free(&c);
    return st;
}

typedef struct box_order {
    double height;
    size_t chart;
} box_order;

static int cmp_height(const void *a, const void *b)
{
    const box_order *x = a, *y = b;
    return x->height > y->height ? -1 : x->height < y->height ? 1 : (x->chart > y->chart) - (x->chart < y->chart);
}

/* Shelf packing (next fit, by decreasing height) of the charts' boxes into a strip of width
 * W, gap g between boxes: sets each chart's offset, returns the larger side used. */
static double pack_shelves(atlas *A, const box_order *order, const double *w, const double *h,
                           double W, double g)
{
    double x = 0, y = 0, shelf = 0, width = 0;
    for (size_t i = 0; i < A->count; i++) {
        size_t k = order[i].chart;
        if (x > 0 && x + w[k] > W) {
            y += shelf + g;
            x = 0, shelf = 0;
        }
        A->charts[k].offset[0] = x;
        A->charts[k].offset[1] = y;
        x += w[k] + g;
        width = fmax(width, x - g);
        shelf = fmax(shelf, h[k]);
    }
    return fmax(width, y + shelf);
}

/* Pack the charts into [0,1]^2: each scaled to its 3D area (so texels are spread evenly
 * over the surface), boxes on shelves by decreasing height, the strip width the best of a
 * range around the square root of the total area, `padding` (of the atlas side) between
 * charts. One chart fills the square as it is. Sets scale and offset in atlas units. */
static meshd_status pack_charts(atlas *A, meshd_run *run)
{
    size_t n = A->count;
    if (n == 1) {
        A->charts[0].scale = 1;
        A->packing_efficiency = A->charts[0].area_uv;
        return MESHD_OK;
    }
    double *w = meshd_malloc_array(n, sizeof(double)), *h = meshd_malloc_array(n, sizeof(double));
    box_order *order = meshd_malloc_array(n, sizeof *order);
    if (!w || !h || !order) {
        meshd_free(w), meshd_free(h), meshd_free(order);
        return meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory packing %zu charts", n);
    }
    double total3d = 0, boxes = 0, widest = 0;
    size_t measured = 0;
    for (size_t k = 0; k < n; k++)
        if (A->charts[k].area3d > 0 && A->charts[k].area_uv > 0) total3d += A->charts[k].area3d, measured++;
    /* a chart without area (degenerate triangles only) gets a tiny box, not none */
    double tiny = measured ? 1e-3 * sqrt(total3d / (double)measured) : 1;
    for (size_t k = 0; k < n; k++) {
        chart *c = &A->charts[k];
        double ext[2] = {0, 0};
        for (size_t v = 0; v < c->m->vertex_count; v++)
            for (int j = 0; j < 2; j++) ext[j] = fmax(ext[j], c->uv[2 * v + j]);
        c->scale = c->area3d > 0 && c->area_uv > 0 ? sqrt(c->area3d / c->area_uv) : tiny;
        w[k] = c->scale * ext[0], h[k] = c->scale * ext[1];
        boxes += w[k] * h[k];
        widest = fmax(widest, w[k]);
        order[k] = (box_order){h[k], k};
    }
    qsort(order, n, sizeof *order, cmp_height);
    /* the gap is a share of the final side, which the gap changes: grow the side it is
     * taken from until the packing fits in it (then each gap is at least that share) */
    double guess = sqrt(boxes), side = guess;
    for (int round = 0; round < 16; round++) {
        double gap = A->p->padding * guess, best = INFINITY, best_W = widest;
        double base = sqrt(boxes + (double)n * gap * (sqrt(boxes / (double)n) + gap));
        for (int t = 0; t <= 24; t++) {
            double W = fmax(widest, base * (0.8 + 0.025 * t));
            double e = pack_shelves(A, order, w, h, W, gap);
            if (e < best) best = e, best_W = W;
        }
        side = pack_shelves(A, order, w, h, best_W, gap);
        if (side <= guess) break;
        guess = side * 1.01;
    }
    double inv = side > 0 ? 1 / side : 1, covered = 0;
    for (size_t k = 0; k < n; k++) {
        chart *c = &A->charts[k];
        c->scale *= inv;
        c->offset[0] *= inv, c->offset[1] *= inv;
        covered += c->area_uv * c->scale * c->scale;
    }
    A->packing_efficiency = covered;
    meshd_free(w), meshd_free(h), meshd_free(order);
    return MESHD_OK;
}

/* Copy the fields the charts carry (those of the input) into out, chart after chart. */
static meshd_status assemble_fields(const atlas *A, meshd_mesh *out, bool per_face, meshd_run *run)
{
    const meshd_fields *first = per_face ? &A->charts[0].m->face_fields : &A->charts[0].m->vertex_fields;
    for (size_t i = 0; i < first->count; i++) {
        const meshd_field *f = &first->items[i];
        double *d = meshd_mesh_add_field(out, per_face, f->name, f->dims, run);
        if (!d) return MESHD_E_NOMEM;
        for (size_t k = 0; k < A->count; k++) {
            const meshd_mesh *m = A->charts[k].m;
            const meshd_field *src = meshd_mesh_field(m, per_face, f->name);
            size_t n = (per_face ? m->face_count : m->vertex_count) * f->dims;
            memcpy(d, src->data, n * sizeof(double));
            d += n;
        }
    }
    return MESHD_OK;
}

/* The output mesh: the charts one after the other, uv placed by the packing. */
static meshd_status assemble(const atlas *A, meshd_mesh **out, meshd_run *run)
{
    size_t nv = 0, nf = 0;
    for (size_t k = 0; k < A->count; k++) nv += A->charts[k].m->vertex_count, nf += A->charts[k].m->face_count;
    meshd_mesh *m = meshd_mesh_create(nv, nf, run);
    if (!m) return MESHD_E_NOMEM;
    meshd_status st;
    if ((st = assemble_fields(A, m, false, run)) || (st = assemble_fields(A, m, true, run))) {
        meshd_mesh_free(m);
        return st;
    }
    double *uv = meshd_mesh_add_field(m, false, "uv", 2, run);
    bool distortion = meshd_mesh_add_field(m, false, "angle_distortion", 1, run) &&
                      meshd_mesh_add_field(m, false, "area_distortion", 1, run);
    double *src = meshd_mesh_add_field(m, false, "source_vertex", 1, run);
    double *id = meshd_mesh_add_field(m, false, "chart", 1, run);
    if (!uv || !distortion || !src || !id) {
        meshd_mesh_free(m);
        return MESHD_E_NOMEM;
    }
    size_t v0 = 0, f0 = 0;
    for (size_t k = 0; k < A->count; k++) {
        const chart *c = &A->charts[k];
        size_t n = c->m->vertex_count;
        memcpy(m->positions + 3 * v0, c->m->positions, 3 * n * sizeof(double));
        for (size_t f = 0; f < 3 * c->m->face_count; f++) m->faces[3 * f0 + f] = c->m->faces[f] + (int32_t)v0;
        for (size_t v = 0; v < n; v++) {
            for (int j = 0; j < 2; j++)
                uv[2 * (v0 + v) + j] = A->count == 1 ? c->uv[2 * v + j]
                                                     : fmin(1.0, c->offset[j] + c->scale * c->uv[2 * v + j]);
            src[v0 + v] = c->source[v];
            id[v0 + v] = (double)k;
        }
        v0 += n, f0 += c->m->face_count;
    }
    *out = m;
    return MESHD_OK;
}

/* The pieces (components, non-manifold spots split); cut=none takes them only as they are. */
static meshd_status stage_pieces(atlas *A, meshd_run *run)
{
    meshd_run_substage(&A->scope, "topology", 0.0, 0.05);
    double t0 = meshd_now();
    meshd_status st = meshd_pieces_split(A->in, NULL, &A->pieces, run);
    if (st) return st;
    const meshd_pieces *ps = A->pieces;
    if (ps->count == 0) return meshd_fail(run, MESHD_E_TOPOLOGY, "the mesh has no faces");
    if (A->p->cut == MESHD_CUT_NONE && (ps->nonmanifold_edges || ps->misoriented_edges || ps->vertices_added))
        return meshd_fail(run, MESHD_E_TOPOLOGY,
                          "cut=none takes the mesh as it is, and it is not an orientable manifold "
                          "surface: %zu non-manifold edges, %zu edges where no orientation of the "
                          "faces agrees (it is not orientable), %zu vertices where separate fans "
                          "of faces meet; use cut=auto to split it there",
                          ps->nonmanifold_edges, ps->misoriented_edges, ps->vertices_added);
    if (A->p->pin_a >= 0) {
        bool together = false; /* some piece has both (a pinch vertex is in several) */
        for (size_t i = 0; i < ps->count && !together; i++) {
            bool has[2] = {false, false};
            for (size_t v = 0; v < ps->items[i].mesh->vertex_count; v++)
                for (int k = 0; k < 2; k++)
                    has[k] |= ps->items[i].source_vertex[v] == (k ? A->p->pin_b : A->p->pin_a);
            together = has[0] && has[1];
        }
        if (!together)
            return meshd_fail_param(run, MESHD_E_PARAM, "pin_b",
                                    "pin_a = %ld and pin_b = %ld must be vertices of one component "
                                    "(the mesh has %zu)", A->p->pin_a, A->p->pin_b, ps->count);
    }
    for (size_t i = 0; i < ps->count; i++) A->faces_total += ps->items[i].mesh->face_count;
    A->t_topology = meshd_now() - t0;
    return MESHD_OK;
}

static meshd_status stage_charts(atlas *A, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    for (size_t i = 0; i < A->pieces->count && !st; i++) {
        meshd_piece *pc = &A->pieces->items[i];
        st = chart_piece(A, pc->mesh, pc->source_vertex, 0, run);
        pc->mesh = NULL, pc->source_vertex = NULL; /* taken */
    }
    return st;
}

static void write_stats(const atlas *A, const meshd_mesh *out, const meshd_uv_quality *q,
                        double t_distortion, meshd_stats *stats)
{
    const meshd_param_params *p = A->p;
    double boundary_length = 0;
    size_t nb = 0, overlaps = 0;
    for (size_t k = 0; k < A->count; k++) {
        const chart *c = &A->charts[k];
        for (size_t i = 0; i < c->nb; i++)
            boundary_length += meshd_dist3(pos(c->m, c->loop[i]), pos(c->m, c->loop[(i + 1) % c->nb]));
        nb += c->nb;
        overlaps += c->overlaps;
    }
    const meshd_pieces *ps = A->pieces;
    bool opened = A->seam_edges || A->splits || ps->count > 1 || ps->nonmanifold_edges ||
                  ps->misoriented_edges || ps->vertices_added;
    bool fixed = !free_boundary(p->method);
    meshd_stats_set_str(stats, "method", method_names[p->method]);
    meshd_stats_set_str(stats, "boundary", fixed ? boundary_names[p->boundary] : "free");
    meshd_stats_set_str(stats, "cut", opened ? "seam" : "none needed");
    meshd_stats_set_num(stats, "pieces", (double)ps->count);
    meshd_stats_set_num(stats, "charts", (double)A->count);
    meshd_stats_set_num(stats, "charts_split", (double)A->splits);
    meshd_stats_set_num(stats, "singular_charts_split", (double)A->solver_retries);
    meshd_stats_set_num(stats, "packing_efficiency", A->packing_efficiency);
    meshd_pieces_stats(ps, stats);
    meshd_stats_set_num(stats, "seam_edges", (double)(A->seam_edges + A->split_edges));
    meshd_stats_set_num(stats, "vertices", (double)out->vertex_count);
    meshd_stats_set_num(stats, "vertices_added", (double)out->vertex_count - (double)A->in->vertex_count);
    meshd_stats_set_num(stats, "boundary_vertices", (double)nb);
    meshd_stats_set_num(stats, "boundary_length", boundary_length);
    meshd_stats_set_num(stats, "flipped_triangles", (double)q->flipped);
    meshd_stats_set_num(stats, "uv_degenerate_triangles", (double)q->degenerate);
    meshd_stats_set_num(stats, "boundary_overlaps", (double)overlaps);
    meshd_stats_set_num(stats, "angle_distortion_mean", q->angle_mean);
    meshd_stats_set_num(stats, "angle_distortion_max", q->angle_max);
    meshd_stats_set_num(stats, "area_distortion_mean", q->area_mean);
    meshd_stats_set_num(stats, "area_distortion_max", q->area_max);
    meshd_stats_set_num(stats, "stretch_l2", q->stretch_l2);
    meshd_stats_set_num(stats, "stretch_linf", q->stretch_linf);
    if (!fixed) {
        if (A->count == 1) {
            meshd_stats_set_num(stats, "pin_a", A->pins[0]);
            meshd_stats_set_num(stats, "pin_b", A->pins[1]);
        }
        meshd_stats_set_num(stats, "inverse_iterations", (double)A->rep.iterations);
        meshd_stats_set_num(stats, "folds_repaired", (double)A->rep.repaired);
    }
    if (p->method == MESHD_PARAM_ABF) {
        meshd_stats_set_num(stats, "abf_newton_steps", (double)A->rep.abf_steps);
        meshd_stats_set_num(stats, "abf_factorizations", (double)A->rep.abf_factorizations);
        meshd_stats_set_num(stats, "abf_damped_steps", (double)A->rep.abf_damped);
        meshd_stats_set_num(stats, "abf_residual", A->rep.abf_residual);
        meshd_stats_set_num(stats, "abf_fallbacks", (double)A->rep.abf_fallbacks);
        meshd_stats_set_num(stats, "time_angles_s", A->rep.t_abf);
    }
    meshd_stats_set_num(stats, "factor_nnz", (double)A->rep.factor_nnz);
    meshd_stats_set_num(stats, "time_topology_s", A->t_topology);
    meshd_stats_set_num(stats, "time_cut_s", A->t_cut);
    meshd_stats_set_num(stats, "time_assemble_s", A->rep.t_assemble);
    meshd_stats_set_num(stats, "time_factorize_s", A->rep.t_factorize);
    meshd_stats_set_num(stats, "time_solve_s", A->rep.t_solve);
    meshd_stats_set_num(stats, "time_solver_s", A->rep.t_factorize + A->rep.t_solve);
    meshd_stats_set_num(stats, "time_pack_s", A->t_pack);
    meshd_stats_set_num(stats, "time_distortion_s", t_distortion);
}

meshd_status meshd_parameterize(const meshd_mesh *in, const meshd_param_params *p,
                                meshd_mesh **out, meshd_stats *stats, meshd_run *run)
{
    meshd_status st = meshd_op_validate(&meshd_op_parameterize, p, run);
    if (st) return st;
    if (p->pin_a >= 0 && ((size_t)p->pin_a >= in->vertex_count || (size_t)p->pin_b >= in->vertex_count))
        return meshd_fail_param(run, MESHD_E_PARAM, (size_t)p->pin_a >= in->vertex_count ? "pin_a" : "pin_b",
                                "%s = %ld is not a vertex (the mesh has %zu)",
                                (size_t)p->pin_a >= in->vertex_count ? "pin_a" : "pin_b",
                                (size_t)p->pin_a >= in->vertex_count ? p->pin_a : p->pin_b,
                                in->vertex_count);
    atlas A = {.in = in, .p = p, .pins = {-1, -1}, .scope = meshd_run_enter(run)};
    meshd_mesh *res = NULL;
    if ((st = stage_pieces(&A, run)) || (st = stage_charts(&A, run))) goto done;
    if (A.pins_used == false && p->pin_a >= 0) {
        st = meshd_fail_param(run, MESHD_E_PARAM, "pin_b",
                              "pin_a = %ld and pin_b = %ld ended in different charts (the chart "
                              "holding both folded or overlapped and was split; split_charts=false "
                              "keeps it)", p->pin_a, p->pin_b);
        goto done;
    }
    meshd_run_substage(&A.scope, "pack", 0.9, 0.92);
    double t0 = meshd_now();
    if ((st = pack_charts(&A, run)) || (st = assemble(&A, &res, run))) goto done;
    A.t_pack = meshd_now() - t0;
    meshd_run_substage(&A.scope, "distortion", 0.92, 1.0);
    double t1 = meshd_now();
    meshd_uv_quality quality;
    double *angle = meshd_mesh_field(res, false, "angle_distortion")->data;
    double *area = meshd_mesh_field(res, false, "area_distortion")->data;
    if ((st = meshd_uv_measure(res, meshd_mesh_field(res, false, "uv")->data, &quality, angle, area, run)))
        goto done;
    if (stats) write_stats(&A, res, &quality, meshd_now() - t1, stats);
    *out = res;
    res = NULL;
done:
    meshd_run_leave(&A.scope);
    meshd_mesh_free(res);
    atlas_free(&A);
    return st;
}
