#include "algo/remesh.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "algo/curvature.h"
#include "algo/delaunay.h"
#include "algo/isotropic.h"
#include "halfedge.h"
#include "algo/parameterize.h"
#include "algo/pieces.h"
#include "algo/quality.h"
#include "io/png.h"
#include "topology.h"
#include "vec3.h"

/* ---- the operation table entry ---- */

static const char *const curvature_names[] = {"total", "mean", NULL};
static const char *const method_names[] = {"importance", "isotropic", "adaptive", NULL};

static const meshd_param_decl remesh_params[] = {
    {MESHD_PARAM_FIELD(meshd_remesh_params, method), MESHD_PARAM_ENUM,
     MESHD_REMESH_IMPORTANCE, 0, 0, method_names,
     "importance: importance-map sampling of a parameterization (Alliez et al. 2002), the "
     "vertex count to a few percent; isotropic: edge splits, collapses, flips and tangential "
     "relaxation to one edge length (Botsch and Kobbelt 2004), sharp edges and boundaries "
     "kept; adaptive: the same with the edge length following the curvature (a chordal "
     "error tolerance, as the PMP library)"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, target_vertices), MESHD_PARAM_INT,
     5000, 100, 5000000, NULL,
     "vertices of the result (importance: within a few percent; isotropic: through the edge "
     "length that gives it, unless target_edge_length is set)"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, target_edge_length), MESHD_PARAM_NUMBER,
     0, 0, 1e15, NULL,
     "isotropic, adaptive: the edge length L in model units; 0 = the length of an equilateral "
     "mesh of target_vertices over the surface's area"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, iterations), MESHD_PARAM_INT,
     10, 1, 100, NULL,
     "isotropic, adaptive: rounds of split, collapse, flip, relax and project"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, feature_angle), MESHD_PARAM_NUMBER,
     60, 0, 180, NULL,
     "isotropic, adaptive: edges whose faces meet at a dihedral angle over this (degrees) "
     "are sharp and kept, with the boundary (not beside a sliver, whose normal is noise); "
     "180 = none"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, tolerance), MESHD_PARAM_NUMBER,
     0, 0, 1e15, NULL,
     "adaptive: the chordal error e an edge may have, L = sqrt(6 e / k - 3 e^2) at curvature k "
     "(model units); 0 = L / 50"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, min_edge_length), MESHD_PARAM_NUMBER,
     0, 0, 1e15, NULL,
     "adaptive: the shortest target edge length; 0 = L / 5"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, max_edge_length), MESHD_PARAM_NUMBER,
     0, 0, 1e15, NULL,
     "adaptive: the longest target edge length (where the surface is flat); 0 = L"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, curvature_weight), MESHD_PARAM_NUMBER,
     0, 0, 100, NULL,
     "density on the surface proportional to 1 + w * min(c / c_mean, curvature_clamp); "
     "0 = uniform sampling of the surface"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, curvature), MESHD_PARAM_ENUM,
     MESHD_REMESH_CURV_TOTAL, 0, 0, curvature_names,
     "the curvature magnitude c: total = |k_min| + |k_max|, mean = |H| (cotan operators)"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, curvature_clamp), MESHD_PARAM_NUMBER,
     10, 1, 1000, NULL,
     "cap of c / c_mean, so that a few sharp vertices do not take the whole budget"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, filter_radius), MESHD_PARAM_NUMBER,
     2, 0, 64, NULL,
     "Gaussian smoothing of the curvature term of the importance map: sigma in map pixels"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, resolution), MESHD_PARAM_INT,
     512, 64, 4096, NULL,
     "importance map pixels per side of the uv square"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, lloyd_iterations), MESHD_PARAM_INT,
     12, 0, 200, NULL,
     "density-weighted Lloyd relaxation steps of the samples in the uv plane"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, flips), MESHD_PARAM_BOOL,
     1, 0, 0, NULL,
     "final pass: 3D edge flips that raise the smaller minimum angle of two nearly coplanar "
     "triangles (where the conformal map is locally far from conformal)"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, relax_iterations), MESHD_PARAM_INT,
     3, 0, 50, NULL,
     "final pass: tangential relaxation steps in 3D (each vertex towards its density-weighted "
     "centroid, kept on the input through the uv map, only where the smallest angle improves)"},
    {MESHD_PARAM_FIELD(meshd_remesh_params, measure_distance), MESHD_PARAM_BOOL,
     1, 0, 0, NULL,
     "compute the Hausdorff distance stats (sampled, both ways)"},
};

static const meshd_field_decl remesh_fields[] = {
    {"importance", 1, "requested relative vertex density on the surface (area-weighted mean 1)", "importance"},
    {"uv", 2, "position in the parameterization the samples were placed in", "importance"},
    {"feature", 1, "1 on vertices of the boundary and of sharp edges", "isotropic,adaptive"},
};

static meshd_status run_op(const meshd_mesh *in, const void *params, meshd_mesh **out,
                           meshd_stats *stats, meshd_run *run)
{
    return meshd_remesh(in, params, out, NULL, stats, run);
}

/* The run with the importance map as a PNG (log colour scale, black outside the domain). */
static meshd_status run_picture(const meshd_mesh *in, const void *params, meshd_mesh **out,
                                meshd_stats *stats, unsigned char **png, size_t *png_size,
                                meshd_run *run)
{
    const meshd_remesh_params *p = params;
    double *map = NULL;
    meshd_mesh *m = NULL;
    if (p->method != MESHD_REMESH_IMPORTANCE) { /* no map, no picture */
        *png = NULL, *png_size = 0;
        return meshd_remesh(in, p, out, NULL, stats, run);
    }
    meshd_status st = meshd_remesh(in, p, &m, &map, stats, run);
    if (st) return st;
    st = meshd_png_map(map, p->resolution, p->resolution, png, png_size, run);
    meshd_free(map);
    if (st)
        meshd_mesh_free(m);
    else
        *out = m;
    return st;
}

const meshd_op meshd_op_remesh = {
    .name = "remesh",
    .summary = "remeshing: importance-map (Alliez et al. 2002: LSCM, importance map, sampling, "
               "Lloyd, Delaunay, lift), isotropic and curvature-adaptive edge remeshing (Botsch "
               "and Kobbelt 2004) keeping sharp edges",
    .params = remesh_params,
    .param_count = sizeof remesh_params / sizeof remesh_params[0],
    .params_size = sizeof(meshd_remesh_params),
    .fields = remesh_fields,
    .field_count = sizeof remesh_fields / sizeof remesh_fields[0],
    .run = run_op,
    .check = NULL,
    .run_picture = run_picture,
    .picture_name = "importance map",
};

/* ---- small helpers ---- */

static uint64_t rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static double rng_unit(uint64_t *s)
{
    return (double)(rng_next(s) >> 11) * (1.0 / 9007199254740992.0);
}

static double tri_area2(const double *a, const double *b, const double *c)
{
    return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

/* ---- point location in the uv triangles: a uniform grid over [0,1]^2 ---- */

typedef struct locator {
    const double *uv;
    const int32_t *faces;
    size_t nf;
    unsigned g;
    uint32_t *start;   /* g*g + 1 */
    int32_t *items;
} locator;

static void locator_free(locator *L)
{
    meshd_free(L->start);
    meshd_free(L->items);
}

static void cell_range(const locator *L, double lo, double hi, unsigned *a, unsigned *b)
{
    double g = L->g;
    long x = (long)floor(lo * g), y = (long)floor(hi * g);
    if (x < 0) x = 0;
    if (y >= (long)L->g) y = (long)L->g - 1;
    if (x >= (long)L->g) x = (long)L->g - 1;
    if (y < 0) y = 0;
    *a = (unsigned)x, *b = (unsigned)y;
}

static meshd_status locator_build(locator *L, const meshd_mesh *m, const double *uv, meshd_run *run)
{
    memset(L, 0, sizeof *L);
    L->uv = uv, L->faces = m->faces, L->nf = m->face_count;
    double gg = ceil(sqrt((double)m->face_count / 2.0));
    L->g = (unsigned)fmin(2048, fmax(1, gg));
    size_t cells = (size_t)L->g * L->g;
    L->start = meshd_calloc(cells + 1, sizeof *L->start);
    if (!L->start) return meshd_fail(run, MESHD_E_NOMEM, "remesh: uv grid of %zu cells", cells);
    for (int pass = 0; pass < 2; pass++) {
        for (size_t f = 0; f < m->face_count; f++) {
            const int32_t *t = m->faces + 3 * f;
            double lo[2], hi[2];
            for (int k = 0; k < 2; k++) {
                lo[k] = fmin(uv[2 * t[0] + k], fmin(uv[2 * t[1] + k], uv[2 * t[2] + k]));
                hi[k] = fmax(uv[2 * t[0] + k], fmax(uv[2 * t[1] + k], uv[2 * t[2] + k]));
            }
            unsigned x0, x1, y0, y1;
            cell_range(L, lo[0], hi[0], &x0, &x1);
            cell_range(L, lo[1], hi[1], &y0, &y1);
            for (unsigned y = y0; y <= y1; y++)
                for (unsigned x = x0; x <= x1; x++) {
                    size_t c = (size_t)y * L->g + x;
                    if (pass == 0) L->start[c + 1]++;
                    else L->items[L->start[c]++] = (int32_t)f;
                }
        }
        if (pass == 0) {
            for (size_t c = 0; c < cells; c++) L->start[c + 1] += L->start[c];
            L->items = meshd_malloc_array(L->start[cells] ? L->start[cells] : 1, sizeof *L->items);
            if (!L->items) return meshd_fail(run, MESHD_E_NOMEM, "remesh: uv grid entries");
        } else {
            for (size_t c = cells; c > 0; c--) L->start[c] = L->start[c - 1];
            L->start[0] = 0;
        }
    }
    return MESHD_OK;
}

/* The smallest barycentric coordinate of p in uv triangle f (bary filled); -inf when the
 * triangle is degenerate in uv. */
static double bary_uv(const locator *L, int32_t f, const double *p, double *b)
{
    const int32_t *t = L->faces + 3 * f;
    const double *a = L->uv + 2 * t[0], *c1 = L->uv + 2 * t[1], *c2 = L->uv + 2 * t[2];
    double A = tri_area2(a, c1, c2);
    if (!(fabs(A) > 1e-300)) return -INFINITY;
    b[0] = tri_area2(p, c1, c2) / A;
    b[1] = tri_area2(a, p, c2) / A;
    b[2] = 1 - b[0] - b[1];
    return fmin(b[0], fmin(b[1], b[2]));
}

/* The uv triangle containing p (tolerance 1e-9 in barycentric terms), hint first; -1. */
static int32_t locate_uv(const locator *L, const double *p, int32_t hint, double *bary)
{
    double b[3];
    if (hint >= 0 && bary_uv(L, hint, p, b) >= -1e-9) {
        memcpy(bary, b, sizeof b);
        return hint;
    }
    if (!(p[0] >= -1e-9 && p[0] <= 1 + 1e-9 && p[1] >= -1e-9 && p[1] <= 1 + 1e-9)) return -1;
    unsigned x, y, x1, y1;
    cell_range(L, p[0], p[0], &x, &x1);
    cell_range(L, p[1], p[1], &y, &y1);
    size_t c = (size_t)y * L->g + x;
    int32_t best = -1;
    double bestv = -1e-9;
    for (uint32_t i = L->start[c]; i < L->start[c + 1]; i++) {
        int32_t f = L->items[i];
        double v = bary_uv(L, f, p, b);
        if (v >= bestv) {
            bestv = v, best = f;
            memcpy(bary, b, sizeof b);
            if (v >= 0) break;
        }
    }
    return best;
}

/* ---- rasters ---- */

/* Normalized Gaussian convolution: out = G*(w v) / G*w where G*w > 0, else fallback. */
static meshd_status smooth_normalized(const double *val, const double *w, unsigned R, double sigma,
                                      double fallback, double *out, meshd_run *run)
{
    size_t n = (size_t)R * R;
    int rad = (int)ceil(3 * sigma);
    double *k = meshd_malloc_array((size_t)(2 * rad + 1), sizeof *k);
    double *a = meshd_malloc_array(2 * n, sizeof *a);
    double *b = meshd_malloc_array(2 * n, sizeof *b);
    if (!k || !a || !b) {
        meshd_free(k), meshd_free(a), meshd_free(b);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: smoothing a %ux%u map", R, R);
    }
    for (int i = -rad; i <= rad; i++) k[i + rad] = sigma > 0 ? exp(-0.5 * i * i / (sigma * sigma)) : 1;
    for (size_t i = 0; i < n; i++) a[2 * i] = w[i] * val[i], a[2 * i + 1] = w[i];
    /* rows then columns, the (w v, w) pairs together */
    for (unsigned y = 0; y < R; y++)
        for (unsigned x = 0; x < R; x++) {
            double s0 = 0, s1 = 0;
            for (int i = -rad; i <= rad; i++) {
                long xx = (long)x + i;
                if (xx < 0 || xx >= (long)R) continue;
                size_t q = (size_t)y * R + (size_t)xx;
                s0 += k[i + rad] * a[2 * q], s1 += k[i + rad] * a[2 * q + 1];
            }
            b[2 * ((size_t)y * R + x)] = s0, b[2 * ((size_t)y * R + x) + 1] = s1;
        }
    for (unsigned y = 0; y < R; y++)
        for (unsigned x = 0; x < R; x++) {
            double s0 = 0, s1 = 0;
            for (int i = -rad; i <= rad; i++) {
                long yy = (long)y + i;
                if (yy < 0 || yy >= (long)R) continue;
                size_t q = (size_t)yy * R + x;
                s0 += k[i + rad] * b[2 * q], s1 += k[i + rad] * b[2 * q + 1];
            }
            out[(size_t)y * R + x] = s1 > 1e-300 ? s0 / s1 : fallback;
        }
    meshd_free(k), meshd_free(a), meshd_free(b);
    return MESHD_OK;
}

/* bilinear lookup at uv p of an R x R raster of pixel-centre values */
static double bilinear(const double *r, unsigned R, const double *p)
{
    double x = p[0] * R - 0.5, y = p[1] * R - 0.5;
    x = fmin(fmax(x, 0), R - 1), y = fmin(fmax(y, 0), R - 1);
    unsigned x0 = (unsigned)x, y0 = (unsigned)y;
    unsigned x1 = x0 + 1 < R ? x0 + 1 : x0, y1 = y0 + 1 < R ? y0 + 1 : y0;
    double fx = x - x0, fy = y - y0;
    return (1 - fy) * ((1 - fx) * r[(size_t)y0 * R + x0] + fx * r[(size_t)y0 * R + x1]) +
           fy * ((1 - fx) * r[(size_t)y1 * R + x0] + fx * r[(size_t)y1 * R + x1]);
}

typedef struct deposit {
    int32_t pixel;
    int32_t tri;      /* >= 0: the whole triangle (small); -1 - tri: the pixel's centre */
    double share;     /* of the triangle */
} deposit;

/* ---- the state of one run ---- */

typedef struct rm {
    const meshd_remesh_params *p;
    meshd_mesh *cm;             /* the cut, parameterized mesh */
    const double *uv;           /* cm's uv field */
    int32_t *src;               /* cut vertex -> input vertex */
    size_t nv_in;
    locator loc;
    double *logsig;             /* per cut vertex: log area stretch */
    double *a3;                 /* per face: 3D area */
    double *s_face;             /* per face: smoothed curvature factor s */
    double *s_map;              /* R x R smoothed s */
    double *h_map;              /* R x R halftone counts */
    deposit *dep;
    size_t ndep, dep_cap;
    uint32_t *dep_start;        /* R*R + 1 */
    double K;                   /* surface density per unit 3D area (per unit s) */
    double s_mean;
    unsigned R;
    /* samples */
    double *pts;                /* 2 per sample: boundary first (nb), then interior */
    size_t nb, npts, pts_cap, aux_cap;
    int32_t *pt_tri;            /* interior: located cut triangle (hint), boundary: -1 */
    double *pt_lambda;          /* uv density at the sample */
    int32_t *bid;               /* boundary sample -> output vertex */
    int32_t *segs;
    double *bpos;               /* 3 per boundary output vertex */
    double *bimp;               /* per boundary output vertex: s there */
    size_t nbid, bpos_cap, bimp_cap;
    /* boundary pieces left out where the input's boundary overlaps itself in uv: open
     * intervals of positions of a loop (lo, hi, loop) */
    double *excl;
    size_t nexcl, excl_cap;
    uint8_t *chain_twin;        /* per chain: a seam (two traversals) */
    /* the cut mesh's boundary loops (one per chart): loop l is at the global positions
     * lstart[l] .. lstart[l+1] of the loops' vertices, its polygon points are
     * pstart[l] .. pstart[l+1] of pts */
    size_t nloops;
    size_t *lstart, *pstart;
    size_t excised;
    bool bdens_ready;           /* pt_lambda of the boundary samples computed */
    uint8_t *refine;            /* per cut vertex (+1): a boundary vertex made a sample */
    /* the triangulation in uv and its lift */
    meshd_cdt *cdt;
    int32_t *tris;              /* 3 per triangle: sample indices, then output vertices */
    size_t nt;
    meshd_mesh *res;            /* the output */
    int32_t *vtri;              /* per output vertex: the cut triangle under it, -1 boundary */
    /* for the stats */
    double flipped, seam_edges;
    size_t refined_chains, resampled, delaunay_rebuilds, collapsed, flips, moves;
    size_t subdivisions;        /* midpoint refinements of a coarse input */
    size_t collapses;           /* needles collapsed */
    size_t charts;              /* of the parameterization */
    double t_param, t_map, t_sample, t_lloyd, t_tri, t_lift, t_improve, t_dist;
    meshd_run_scope scope;      /* the stage this piece runs in, split into the stages */
} rm;

/* the uv density at p located in cut triangle f with barycentrics b */
static double lambda_at(const rm *r, int32_t f, const double *b, const double *p)
{
    const int32_t *t = r->cm->faces + 3 * f;
    double ls = b[0] * r->logsig[t[0]] + b[1] * r->logsig[t[1]] + b[2] * r->logsig[t[2]];
    return r->K * bilinear(r->s_map, r->R, p) * exp(ls);
}

/* per-vertex log stretch: 3D-area-weighted mean of log(A3/Auv) over the vertex's
 * triangles, then smoothed twice (face average of vertex values, vertex average of face
 * values). Degenerate uv triangles are skipped. */
static meshd_status stretch_field(rm *r, meshd_run *run)
{
    const meshd_mesh *m = r->cm;
    size_t nv = m->vertex_count, nf = m->face_count;
    double *w = meshd_calloc(nv, sizeof *w);
    double *fv = meshd_malloc_array(nf, sizeof *fv);
    r->logsig = meshd_calloc(nv, sizeof *r->logsig);
    r->a3 = meshd_malloc_array(nf, sizeof *r->a3);
    if (!w || !fv || !r->logsig || !r->a3) {
        meshd_free(w), meshd_free(fv);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: stretch of %zu vertices", nv);
    }
    double total3 = 0, totaluv = 0;
    for (size_t f = 0; f < nf; f++) {
        const int32_t *t = m->faces + 3 * f;
        r->a3[f] = meshd_triangle_area(m->positions + 3 * t[0], m->positions + 3 * t[1], m->positions + 3 * t[2]);
        total3 += r->a3[f];
        totaluv += fabs(tri_area2(r->uv + 2 * t[0], r->uv + 2 * t[1], r->uv + 2 * t[2]));
    }
    double mean_ratio = totaluv > 0 ? total3 / totaluv : 1;
    for (size_t f = 0; f < nf; f++) {
        const int32_t *t = m->faces + 3 * f;
        double auv = tri_area2(r->uv + 2 * t[0], r->uv + 2 * t[1], r->uv + 2 * t[2]);
        double ratio = auv > 0 && r->a3[f] > 0 ? r->a3[f] / auv : NAN;
        fv[f] = isfinite(ratio) ? log(ratio) : NAN;
    }
    for (int pass = 0; pass < 3; pass++) {
        memset(w, 0, nv * sizeof *w);
        memset(r->logsig, 0, nv * sizeof *r->logsig);
        for (size_t f = 0; f < nf; f++) {
            if (!isfinite(fv[f])) continue;
            double a = r->a3[f] > 0 ? r->a3[f] : 1e-300;
            for (int k = 0; k < 3; k++) {
                int32_t v = m->faces[3 * f + k];
                r->logsig[v] += a * fv[f];
                w[v] += a;
            }
        }
        for (size_t v = 0; v < nv; v++) r->logsig[v] = w[v] > 0 ? r->logsig[v] / w[v] : log(mean_ratio);
        if (pass == 2) break;
        for (size_t f = 0; f < nf; f++) {
            const int32_t *t = m->faces + 3 * f;
            fv[f] = (r->logsig[t[0]] + r->logsig[t[1]] + r->logsig[t[2]]) / 3;
        }
    }
    meshd_free(w), meshd_free(fv);
    return MESHD_OK;
}

/* Deposits of every cut triangle into the pixels (see the header), sorted by pixel. */
static meshd_status make_deposits(rm *r, meshd_run *run)
{
    const meshd_mesh *m = r->cm;
    unsigned R = r->R;
    meshd_status st;
    for (size_t f = 0; f < m->face_count; f++) {
        if ((st = meshd_run_poll(run, f, m->face_count)) != MESHD_OK) return st;
        const int32_t *t = m->faces + 3 * f;
        const double *a = r->uv + 2 * t[0], *b = r->uv + 2 * t[1], *c = r->uv + 2 * t[2];
        double lo[2], hi[2];
        for (int k = 0; k < 2; k++) {
            lo[k] = fmin(a[k], fmin(b[k], c[k]));
            hi[k] = fmax(a[k], fmax(b[k], c[k]));
        }
        long x0 = (long)floor(lo[0] * R - 0.5) + 1, x1 = (long)floor(hi[0] * R - 0.5);
        long y0 = (long)floor(lo[1] * R - 0.5) + 1, y1 = (long)floor(hi[1] * R - 0.5);
        x0 = x0 < 0 ? 0 : x0, y0 = y0 < 0 ? 0 : y0;
        x1 = x1 >= (long)R ? (long)R - 1 : x1, y1 = y1 >= (long)R ? (long)R - 1 : y1;
        double A = tri_area2(a, b, c);
        size_t count = 0, first = r->ndep;
        if (x0 <= x1 && y0 <= y1 && fabs(A) > 0) {
            for (long y = y0; y <= y1; y++)
                for (long x = x0; x <= x1; x++) {
                    double pc[2] = {(x + 0.5) / R, (y + 0.5) / R};
                    double b0 = tri_area2(pc, b, c) / A, b1 = tri_area2(a, pc, c) / A;
                    if (b0 < 0 || b1 < 0 || b0 + b1 > 1) continue;
                    if (!meshd_array_reserve(&r->dep, &r->dep_cap, r->ndep + 1, sizeof *r->dep))
                        return meshd_fail(run, MESHD_E_NOMEM, "remesh: map deposits");
                    r->dep[r->ndep++] = (deposit){(int32_t)(y * R + x), -1 - (int32_t)f, 0};
                    count++;
                }
        }
        if (count == 0) {
            double g[2] = {(a[0] + b[0] + c[0]) / 3, (a[1] + b[1] + c[1]) / 3};
            long x = (long)fmin(R - 1, fmax(0, floor(g[0] * R)));
            long y = (long)fmin(R - 1, fmax(0, floor(g[1] * R)));
            if (!meshd_array_reserve(&r->dep, &r->dep_cap, r->ndep + 1, sizeof *r->dep))
                return meshd_fail(run, MESHD_E_NOMEM, "remesh: map deposits");
            r->dep[r->ndep++] = (deposit){(int32_t)(y * R + x), (int32_t)f, 1};
        } else {
            for (size_t i = first; i < r->ndep; i++) r->dep[i].share = 1.0 / (double)count;
        }
    }
    /* counting sort by pixel */
    size_t n = (size_t)R * R;
    r->dep_start = meshd_calloc(n + 1, sizeof *r->dep_start);
    deposit *sorted = meshd_malloc_array(r->ndep ? r->ndep : 1, sizeof *sorted);
    if (!r->dep_start || !sorted) {
        meshd_free(sorted);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: map deposits");
    }
    for (size_t i = 0; i < r->ndep; i++) r->dep_start[r->dep[i].pixel + 1]++;
    for (size_t i = 0; i < n; i++) r->dep_start[i + 1] += r->dep_start[i];
    for (size_t i = 0; i < r->ndep; i++) sorted[r->dep_start[r->dep[i].pixel]++] = r->dep[i];
    for (size_t i = n; i > 0; i--) r->dep_start[i] = r->dep_start[i - 1];
    r->dep_start[0] = 0;
    meshd_free(r->dep);
    r->dep = sorted;
    r->dep_cap = r->ndep;
    return MESHD_OK;
}

/* the curvature factor s per face and on the map; K */
static meshd_status importance(rm *r, const meshd_mesh *in, meshd_run *run)
{
    const meshd_mesh *m = r->cm;
    unsigned R = r->R;
    size_t n = (size_t)R * R;
    meshd_status st = MESHD_OK;
    double *cv = NULL, *cw = NULL, *cs = NULL, *cvert = NULL;
    meshd_mesh *curv = NULL;
    r->s_map = meshd_malloc_array(n, sizeof *r->s_map);
    r->s_face = meshd_malloc_array(m->face_count, sizeof *r->s_face);
    r->h_map = meshd_calloc(n, sizeof *r->h_map);
    if (!r->s_map || !r->s_face || !r->h_map)
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: %ux%u importance map", R, R);
    double total3 = 0;
    for (size_t f = 0; f < m->face_count; f++) total3 += r->a3[f];
    if (!(total3 > 0)) return meshd_fail(run, MESHD_E_TOPOLOGY, "remesh: the surface has no area");
    if (r->p->curvature_weight > 0) {
        meshd_curvature_params cp;
        meshd_curvature_params_init(&cp);
        cp.method = MESHD_CURVATURE_COTAN;
        if ((st = meshd_curvature(in, &cp, &curv, NULL, run)) != MESHD_OK) goto done;
        const meshd_field *kmin = meshd_mesh_field(curv, false, "k_min");
        const meshd_field *kmax = meshd_mesh_field(curv, false, "k_max");
        const meshd_field *H = meshd_mesh_field(curv, false, "mean_curvature");
        if (!kmin || !kmax || !H) {
            st = meshd_fail(run, MESHD_E_INTERNAL, "remesh: curvature fields missing");
            goto done;
        }
        cvert = meshd_malloc_array(m->vertex_count, sizeof *cvert);
        cv = meshd_calloc(n, sizeof *cv);
        cw = meshd_calloc(n, sizeof *cw);
        cs = meshd_malloc_array(n, sizeof *cs);
        if (!cvert || !cv || !cw || !cs) {
            st = meshd_fail(run, MESHD_E_NOMEM, "remesh: curvature map");
            goto done;
        }
        for (size_t v = 0; v < m->vertex_count; v++) {
            int32_t s = r->src[v];
            double c = r->p->curvature == MESHD_REMESH_CURV_MEAN
                           ? fabs(H->data[s])
                           : fabs(kmin->data[s]) + fabs(kmax->data[s]);
            cvert[v] = isfinite(c) ? c : 0;
        }
        double cmean = 0;
        for (size_t f = 0; f < m->face_count; f++) {
            const int32_t *t = m->faces + 3 * f;
            cmean += r->a3[f] * (cvert[t[0]] + cvert[t[1]] + cvert[t[2]]) / 3;
        }
        cmean /= total3;
        if (!(cmean > 0)) cmean = 1;
        for (size_t i = 0; i < r->ndep; i++) {
            const deposit *d = &r->dep[i];
            int32_t f = d->tri >= 0 ? d->tri : -1 - d->tri;
            const int32_t *t = m->faces + 3 * f;
            double c = (cvert[t[0]] + cvert[t[1]] + cvert[t[2]]) / (3 * cmean);
            double w = d->share * r->a3[f];
            cv[d->pixel] += w * fmin(c, r->p->curvature_clamp);
            cw[d->pixel] += w;
        }
        for (size_t i = 0; i < n; i++) cs[i] = cw[i] > 0 ? cv[i] / cw[i] : 0;
        for (size_t i = 0; i < n; i++) cw[i] = cw[i] > 0 ? 1 : 0;
        if ((st = smooth_normalized(cs, cw, R, r->p->filter_radius, 1, r->s_map, run)) != MESHD_OK)
            goto done;
        for (size_t i = 0; i < n; i++) r->s_map[i] = 1 + r->p->curvature_weight * r->s_map[i];
    } else {
        for (size_t i = 0; i < n; i++) r->s_map[i] = 1;
    }
    double total_s = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        const int32_t *t = m->faces + 3 * f;
        double g[2] = {(r->uv[2 * t[0]] + r->uv[2 * t[1]] + r->uv[2 * t[2]]) / 3,
                       (r->uv[2 * t[0] + 1] + r->uv[2 * t[1] + 1] + r->uv[2 * t[2] + 1]) / 3};
        r->s_face[f] = bilinear(r->s_map, R, g);
        total_s += r->a3[f] * r->s_face[f];
    }
    r->K = (double)r->p->target_vertices / total_s;
    r->s_mean = total_s / total3;
done:
    meshd_mesh_free(curv);
    meshd_free(cv), meshd_free(cw), meshd_free(cs), meshd_free(cvert);
    return st;
}

/* ---- boundary samples ---- */

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static uint64_t edge_key(int32_t a, int32_t b)
{
    uint32_t lo = (uint32_t)(a < b ? a : b), hi = (uint32_t)(a < b ? b : a);
    return (uint64_t)lo << 32 | hi;
}

/* position of key in the sorted unique array */
static size_t key_index(const uint64_t *keys, size_t n, uint64_t k)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (keys[mid] < k) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

static bool add_point(rm *r, const double *uv, double lambda, int32_t tri)
{
    if (!meshd_array_reserve(&r->pts, &r->pts_cap, 2 * (r->npts + 1), sizeof *r->pts)) return false;
    if (r->aux_cap < r->pts_cap / 2) {
        size_t cap = r->pts_cap / 2;
        int32_t *a = meshd_realloc(r->pt_tri, cap * sizeof *a);
        if (!a) return false;
        r->pt_tri = a;
        double *b = meshd_realloc(r->pt_lambda, cap * sizeof *b);
        if (!b) return false;
        r->pt_lambda = b;
        int32_t *c = meshd_realloc(r->bid, cap * sizeof *c);
        if (!c) return false;
        r->bid = c;
        r->aux_cap = cap;
    }
    r->pts[2 * r->npts] = uv[0], r->pts[2 * r->npts + 1] = uv[1];
    r->pt_tri[r->npts] = tri;
    r->pt_lambda[r->npts] = lambda;
    r->bid[r->npts] = -1;
    r->npts++;
    return true;
}

static int32_t new_bvertex(rm *r, const double *pos, double s)
{
    if (!meshd_array_reserve(&r->bpos, &r->bpos_cap, 3 * (r->nbid + 1), sizeof *r->bpos)) return -1;
    if (r->bimp_cap < r->bpos_cap / 3) {
        double *a = meshd_realloc(r->bimp, r->bpos_cap / 3 * sizeof *a);
        if (!a) return -1;
        r->bimp = a;
        r->bimp_cap = r->bpos_cap / 3;
    }
    memcpy(r->bpos + 3 * r->nbid, pos, 3 * sizeof *pos);
    r->bimp[r->nbid] = s;
    return (int32_t)r->nbid++;
}

/* The length of loop l, in positions. */
static inline size_t loop_len(const rm *r, size_t l)
{
    return r->lstart[l + 1] - r->lstart[l];
}

/* The global position of offset k along loop l (any k: taken mod the loop's length). */
static inline size_t lpos(const rm *r, size_t l, size_t k)
{
    return r->lstart[l] + k % loop_len(r, l);
}

/* The loop of polygon point i. */
static size_t point_loop(const rm *r, size_t i)
{
    size_t lo = 0, hi = r->nloops; /* the last l with pstart[l] <= i */
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (r->pstart[mid] <= i) lo = mid;
        else hi = mid;
    }
    return lo;
}

/* Is position pos of loop l (lstart[l] + an offset that may run past the loop's length) in
 * a stretch of that loop left out? */
static bool excluded(const rm *r, size_t l, double pos)
{
    double L = (double)loop_len(r, l);
    for (size_t i = 0; i < r->nexcl; i++) {
        if (r->excl[3 * i + 2] != (double)l) continue;
        for (int w = -1; w <= 1; w++) {
            double x = pos + w * L;
            if (x > r->excl[3 * i] && x < r->excl[3 * i + 1]) return true;
        }
    }
    return false;
}

typedef struct trav {
    size_t loop;           /* on this loop, */
    size_t k0, len;        /* its offsets k0 .. k0 + len (edges), cyclic */
    uint64_t chain;        /* (first edge index, last edge index) sorted */
    bool forward;
    size_t cs, cn;         /* the chain's samples in csamp: start, count */
    size_t chain_index;
} trav;

typedef struct csample {
    size_t j;              /* edge of the forward traversal */
    double t;
    int32_t id;
} csample;

static int cmp_trav_chain(const void *a, const void *b)
{
    const trav *x = *(trav *const *)a, *y = *(trav *const *)b;
    if (x->chain != y->chain) return x->chain < y->chain ? -1 : 1;
    return (int)y->forward - (int)x->forward;
}

/* The state of one boundary sampling: the cut mesh's boundary loop, its chains between
 * branch points (traversals: a seam's chain is traversed twice), the samples of each
 * chain; boundary_work_free is the only cleanup. */
typedef struct boundary_work {
    rm *r;
    const meshd_mesh *m;
    meshd_topology *topo;
    const int32_t *loop;        /* the cut vertices of the loops, one after the other */
    size_t L;                   /* all loops' positions */
    uint64_t *keys;             /* the input edges of the loop, sorted, distinct */
    size_t nk;
    int32_t *deg;               /* per input vertex: its boundary edges (-1: a node by decree) */
    int32_t *node_id;           /* per input vertex: its output vertex when a node */
    trav *tv;                   /* traversals in loop order */
    trav **byc;                 /* the same, by chain */
    size_t ntv, nchain;
    csample *cs;
    size_t ncs, cs_cap;
    double *cum;                /* per chain vertex: the integral of ds / h */
    size_t cum_cap;
} boundary_work;

static void boundary_work_free(boundary_work *b)
{
    meshd_topology_free(b->topo);
    meshd_free(b->keys), meshd_free(b->deg), meshd_free(b->node_id), meshd_free(b->tv);
    meshd_free(b->byc), meshd_free(b->cs), meshd_free(b->cum);
}

/* The cut vertex at offset k of loop l (any k: taken mod the loop's length). */
static inline int32_t loop_vertex(const boundary_work *b, size_t l, size_t k)
{
    return b->loop[lpos(b->r, l, k)];
}

/* Its input vertex. */
static inline int32_t loop_src(const boundary_work *b, size_t l, size_t k)
{
    return b->r->src[loop_vertex(b, l, k)];
}

static meshd_status boundary_nomem(const boundary_work *b, meshd_run *run)
{
    return meshd_fail(run, MESHD_E_NOMEM, "remesh: boundary samples of loops of %zu", b->L);
}

/* The loops split into traversals between nodes (input vertices on other than two boundary
 * edges of all the loops: where seams meet the boundary or each other), grouped by chain:
 * a seam, within one chart or between two, is one chain traversed twice. */
static meshd_status find_chains(boundary_work *b, meshd_run *run)
{
    rm *r = b->r;
    meshd_status st = meshd_topology_compute(b->m, &b->topo, run);
    if (st) return st;
    size_t nl = b->topo->boundary_loops;
    if (nl == 0) return meshd_fail(run, MESHD_E_INTERNAL, "remesh: the cut mesh has no boundary");
    meshd_free(r->lstart);
    if (!(r->lstart = meshd_malloc_array(nl + 1, sizeof *r->lstart))) return boundary_nomem(b, run);
    memcpy(r->lstart, b->topo->loop_start, (nl + 1) * sizeof *r->lstart);
    r->nloops = nl;
    b->loop = b->topo->loop_vertices;
    size_t L = b->L = r->lstart[nl];
    b->keys = meshd_malloc_array(L, sizeof *b->keys);
    b->deg = meshd_calloc(r->nv_in, sizeof *b->deg);
    b->node_id = meshd_malloc_array(r->nv_in, sizeof *b->node_id);
    b->tv = meshd_malloc_array(L, sizeof *b->tv);
    b->byc = meshd_malloc_array(L, sizeof *b->byc);
    r->chain_twin = meshd_calloc(L, 1);
    if (!b->keys || !b->deg || !b->node_id || !b->tv || !b->byc || !r->chain_twin)
        return boundary_nomem(b, run);
    for (size_t l = 0, n = 0; l < nl; l++)
        for (size_t k = 0; k < loop_len(r, l); k++) b->keys[n++] = edge_key(loop_src(b, l, k), loop_src(b, l, k + 1));
    qsort(b->keys, L, sizeof *b->keys, cmp_u64);
    for (size_t k = 0; k < L; k++)
        if (b->nk == 0 || b->keys[k] != b->keys[b->nk - 1]) b->keys[b->nk++] = b->keys[k];
    for (size_t k = 0; k < b->nk; k++) {
        b->deg[b->keys[k] >> 32]++;
        b->deg[b->keys[k] & 0xffffffffu]++;
    }
    for (size_t v = 0; v < r->nv_in; v++) b->node_id[v] = -1;
    for (size_t l = 0; l < nl; l++) {
        size_t len = loop_len(r, l), k_start = SIZE_MAX;
        for (size_t k = 0; k < len; k++)
            if (b->deg[loop_src(b, l, k)] != 2) {
                k_start = k;
                break;
            }
        if (k_start == SIZE_MAX) {
            /* a node by decree: the loop has no branch point. Where it is the seam between
             * two charts both loops must decree the same vertex: the lowest input one (one
             * loop keeps its first vertex, as always) */
            k_start = 0;
            if (nl > 1)
                for (size_t k = 1; k < len; k++)
                    if (loop_src(b, l, k) < loop_src(b, l, k_start)) k_start = k;
            b->deg[loop_src(b, l, k_start)] = -1;
        }
        /* traversals between node occurrences */
        for (size_t i = 0; i < len;) {
            size_t k0 = k_start + i, n = 1;
            while (b->deg[loop_src(b, l, k0 + n)] == 2) n++;
            size_t e0 = key_index(b->keys, b->nk, edge_key(loop_src(b, l, k0), loop_src(b, l, k0 + 1)));
            size_t e1 = key_index(b->keys, b->nk, edge_key(loop_src(b, l, k0 + n - 1), loop_src(b, l, k0 + n)));
            trav *t = &b->tv[b->ntv++];
            t->loop = l, t->k0 = k0, t->len = n;
            t->chain = (uint64_t)(e0 < e1 ? e0 : e1) << 32 | (e0 < e1 ? e1 : e0);
            t->forward = e0 < e1 || (e0 == e1 && loop_src(b, l, k0) < loop_src(b, l, k0 + n));
            t->cs = t->cn = 0;
            i += n;
        }
    }
    for (size_t i = 0; i < b->ntv; i++) b->byc[i] = &b->tv[i];
    qsort(b->byc, b->ntv, sizeof *b->byc, cmp_trav_chain);
    return MESHD_OK;
}

/* The integral of ds / h along traversal t into b->cum (t->len + 1 values), h the edge of
 * an equilateral triangulation of the density at the cut vertices. */
static meshd_status chain_integral(boundary_work *b, const trav *t, meshd_run *run)
{
    const rm *r = b->r;
    if (!meshd_array_reserve(&b->cum, &b->cum_cap, t->len + 1, sizeof *b->cum))
        return boundary_nomem(b, run);
    b->cum[0] = 0;
    double hprev = 0;
    for (size_t j = 0; j <= t->len; j++) {
        int32_t cvtx = loop_vertex(b, t->loop, t->k0 + j);
        double s = bilinear(r->s_map, r->R, r->uv + 2 * cvtx);
        double rho = r->K * s;
        double h = sqrt(2.0 / (sqrt(3.0) * rho));
        if (j > 0) {
            const double *pa = b->m->positions + 3 * loop_vertex(b, t->loop, t->k0 + j - 1);
            const double *pb = b->m->positions + 3 * cvtx;
            double d[3];
            meshd_sub3(d, pb, pa);
            b->cum[j] = b->cum[j - 1] + sqrt(meshd_dot3(d, d)) * 0.5 * (1 / hprev + 1 / h);
        }
        hprev = h;
    }
    return MESHD_OK;
}

/* A new boundary vertex at parameter tt of the loop edge j of traversal t, recorded as the
 * chain's next sample. */
static meshd_status add_chain_sample(boundary_work *b, const trav *t, size_t j, double tt,
                                     meshd_run *run)
{
    rm *r = b->r;
    if (!meshd_array_reserve(&b->cs, &b->cs_cap, b->ncs + 1, sizeof *b->cs)) return boundary_nomem(b, run);
    const int32_t va = loop_vertex(b, t->loop, t->k0 + j), vb = loop_vertex(b, t->loop, t->k0 + j + 1);
    const double *pa = b->m->positions + 3 * va, *pb = b->m->positions + 3 * vb;
    double pos[3];
    for (int k = 0; k < 3; k++) pos[k] = pa[k] + tt * (pb[k] - pa[k]);
    const double *ua = r->uv + 2 * va, *ub = r->uv + 2 * vb;
    double u[2] = {ua[0] + tt * (ub[0] - ua[0]), ua[1] + tt * (ub[1] - ua[1])};
    int32_t id = new_bvertex(r, pos, bilinear(r->s_map, r->R, u));
    if (id < 0) return boundary_nomem(b, run);
    b->cs[b->ncs++] = (csample){j, tt, id};
    return MESHD_OK;
}

/* The samples of one chain, on its traversal t (rev: the seam's other traversal, or NULL):
 * regular samples at equal steps of the integral, merged with the forced input vertices
 * (refinement where the polygon crossed itself); a regular sample closer than half a step
 * to a forced one is left out. */
static meshd_status sample_chain(boundary_work *b, trav *t, const trav *rev, const uint8_t *forced,
                                 meshd_run *run)
{
    meshd_status st = chain_integral(b, t, run);
    if (st) return st;
    const double *cum = b->cum;
    const rm *r = b->r;
    bool closed = loop_src(b, t->loop, t->k0) == loop_src(b, t->loop, t->k0 + t->len);
    size_t nseg = (size_t)fmax(1, floor(cum[t->len] + 0.5));
    size_t minseg = closed ? 3 : (rev ? 2 : 1);
    if (nseg < minseg) nseg = minseg;
    t->cs = b->ncs;
    size_t j = 0, jf = 1, q = 1;
    double step = cum[t->len] / (double)nseg;
    for (;;) {
        while (jf < t->len && !(forced[lpos(r, t->loop, t->k0 + jf)] ||
                                (rev && forced[lpos(r, rev->loop, rev->k0 + t->len - jf)])))
            jf++;
        double target = q < nseg ? step * (double)q : INFINITY;
        double tt;
        if (jf < t->len && cum[jf] <= target) {
            j = jf, tt = 0;
            if (fabs(target - cum[jf]) < 0.5 * step) q++;
            jf++;
            double next = q < nseg ? step * (double)q : INFINITY;
            while (q < nseg && fabs(next - cum[j]) < 0.5 * step) next = step * (double)++q;
        } else if (q < nseg) {
            if (jf < t->len && fabs(cum[jf] - target) < 0.5 * step) {
                q++;
                continue;
            }
            while (j + 1 < t->len && cum[j + 1] < target) j++;
            double span = cum[j + 1] - cum[j];
            tt = span > 0 ? (target - cum[j]) / span : 0.5;
            tt = fmin(fmax(tt, 0), 1);
            q++;
        } else {
            break;
        }
        if ((st = add_chain_sample(b, t, j, tt, run))) return st;
    }
    t->cn = b->ncs - t->cs;
    return MESHD_OK;
}

/* Sample each chain once, on its first traversal in chain order (the forward one when
 * there are two); the other traversal shares its samples. */
static meshd_status sample_chains(boundary_work *b, const uint8_t *forced, meshd_run *run)
{
    for (size_t i = 0; i < b->ntv; i++) {
        trav *t = b->byc[i];
        if (i > 0 && b->byc[i - 1]->chain == t->chain) {
            t->cs = b->byc[i - 1]->cs, t->cn = b->byc[i - 1]->cn;
            t->chain_index = b->byc[i - 1]->chain_index;
            t->forward = false;
            continue;
        }
        t->forward = true;
        t->chain_index = b->nchain++;
        bool twin = i + 1 < b->ntv && b->byc[i + 1]->chain == t->chain;
        b->r->chain_twin[t->chain_index] = twin;
        meshd_status st = sample_chain(b, t, twin ? b->byc[i + 1] : NULL, forced, run);
        if (st) return st;
    }
    return MESHD_OK;
}

/* The uv polygon in loop order (r->pts, r->bid; pt_lambda holds, until the densities are
 * computed, the sample's position along the loop, for the crossing check), and its
 * segments. */
static meshd_status boundary_polygon(boundary_work *b, meshd_run *run)
{
    rm *r = b->r;
    meshd_free(r->pstart);
    if (!(r->pstart = meshd_calloc(r->nloops + 1, sizeof *r->pstart))) return boundary_nomem(b, run);
    for (size_t i = 0; i < b->ntv; i++) {
        trav *t = &b->tv[i];
        size_t l = t->loop;
        if (i == 0 || b->tv[i - 1].loop != l) r->pstart[l] = r->npts; /* traversals in loop order */
        double base = (double)r->lstart[l];
        int32_t c0 = loop_vertex(b, l, t->k0), s0 = loop_src(b, l, t->k0);
        if (b->node_id[s0] < 0) {
            b->node_id[s0] = new_bvertex(r, b->m->positions + 3 * c0, bilinear(r->s_map, r->R, r->uv + 2 * c0));
            if (b->node_id[s0] < 0) return boundary_nomem(b, run);
        }
        if (!excluded(r, l, base + (double)t->k0)) {
            if (!add_point(r, r->uv + 2 * c0, base + (double)t->k0, -1 - (int32_t)t->chain_index))
                return boundary_nomem(b, run);
            r->bid[r->npts - 1] = b->node_id[s0];
        }
        for (size_t q = 0; q < t->cn; q++) {
            const csample *c = &b->cs[t->cs + (t->forward ? q : t->cn - 1 - q)];
            size_t j = t->forward ? c->j : t->len - 1 - c->j;
            double tt = t->forward ? c->t : 1 - c->t;
            const double *ua = r->uv + 2 * loop_vertex(b, l, t->k0 + j), *ub = r->uv + 2 * loop_vertex(b, l, t->k0 + j + 1);
            double u[2] = {ua[0] + tt * (ub[0] - ua[0]), ua[1] + tt * (ub[1] - ua[1])};
            double at = base + (double)(t->k0 + j) + tt;
            if (excluded(r, l, at)) continue;
            if (!add_point(r, u, at, -1 - (int32_t)t->chain_index)) return boundary_nomem(b, run);
            r->bid[r->npts - 1] = c->id;
        }
        if (i + 1 == b->ntv || b->tv[i + 1].loop != l) r->pstart[l + 1] = r->npts;
    }
    r->nb = r->npts;
    r->segs = meshd_malloc_array(2 * r->nb + 1, sizeof *r->segs);
    if (!r->segs) return boundary_nomem(b, run);
    /* each loop's points a closed polygon */
    for (size_t l = 0; l < r->nloops; l++)
        for (size_t i = r->pstart[l]; i < r->pstart[l + 1]; i++) {
            r->segs[2 * i] = (int32_t)i;
            r->segs[2 * i + 1] = (int32_t)(i + 1 < r->pstart[l + 1] ? i + 1 : r->pstart[l]);
        }
    return MESHD_OK;
}

/* Samples on the boundary and the seams, shared by a seam's two sides: the loop's chains
 * found, each sampled at the spacing of the density, and the uv polygon built.
 * forced: per position of the cut mesh's boundary loop, 1 when that input vertex must be a
 * sample (refinement); r->pt_tri is -1 - chain for boundary samples. */
static meshd_status boundary_samples(rm *r, const uint8_t *forced, size_t *chain_count,
                                     meshd_run *run)
{
    boundary_work b = {.r = r, .m = r->cm};
    meshd_free(r->chain_twin);
    r->chain_twin = NULL;
    meshd_status st;
    if (!(st = find_chains(&b, run)) && !(st = sample_chains(&b, forced, run)) &&
        !(st = boundary_polygon(&b, run))) {
        *chain_count = b.nchain;
    }
    boundary_work_free(&b);
    return st;
}

/* Mark as forced the input boundary vertices inside every segment of the sample polygon
 * that crosses or touches another segment; *bad counts the segments that got a new forced
 * vertex. A uniform grid over the segments' boxes. */
static meshd_status polygon_crossings(rm *r, uint8_t *forced, size_t *bad, meshd_run *run)
{
    size_t nb = r->nb;
    const int32_t *next = r->segs + 1; /* next[2 i]: the point after i on its loop */
    *bad = 0;
    unsigned g = (unsigned)fmin(1024, fmax(1, ceil(sqrt((double)nb))));
    size_t cells = (size_t)g * g;
    uint32_t *start = meshd_calloc(cells + 1, sizeof *start);
    int32_t *items = NULL;
    uint8_t *hit = meshd_calloc(nb, 1);
    size_t *pairs = NULL, npairs = 0, pairs_cap = 0;
    if (!start || !hit) {
        meshd_free(start), meshd_free(hit);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: boundary check");
    }
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (size_t i = 0; i < nb; i++)
        for (int k = 0; k < 2; k++) lo[k] = fmin(lo[k], r->pts[2 * i + k]), hi[k] = fmax(hi[k], r->pts[2 * i + k]);
    double span = fmax(hi[0] - lo[0], hi[1] - lo[1]);
    if (!(span > 0)) span = 1;
#define GC(x, k) (unsigned)fmin(g - 1, fmax(0, floor(((x) - lo[k]) / span * g)))
    for (int pass = 0; pass < 2; pass++) {
        for (size_t i = 0; i < nb; i++) {
            const double *a = r->pts + 2 * i, *b = r->pts + 2 * next[2 * i];
            unsigned x0 = GC(fmin(a[0], b[0]), 0), x1 = GC(fmax(a[0], b[0]), 0);
            unsigned y0 = GC(fmin(a[1], b[1]), 1), y1 = GC(fmax(a[1], b[1]), 1);
            for (unsigned y = y0; y <= y1; y++)
                for (unsigned x = x0; x <= x1; x++) {
                    size_t c = (size_t)y * g + x;
                    if (pass == 0) start[c + 1]++;
                    else items[start[c]++] = (int32_t)i;
                }
        }
        if (pass == 0) {
            for (size_t c = 0; c < cells; c++) start[c + 1] += start[c];
            items = meshd_malloc_array(start[cells] ? start[cells] : 1, sizeof *items);
            if (!items) {
                meshd_free(start), meshd_free(hit);
                return meshd_fail(run, MESHD_E_NOMEM, "remesh: boundary check");
            }
        } else {
            for (size_t c = cells; c > 0; c--) start[c] = start[c - 1];
            start[0] = 0;
        }
    }
#undef GC
    for (size_t c = 0; c < cells; c++)
        for (uint32_t p = start[c]; p < start[c + 1]; p++)
            for (uint32_t q = p + 1; q < start[c + 1]; q++) {
                size_t i = (size_t)items[p], j = (size_t)items[q];
                size_t ni = (size_t)next[2 * i], nj = (size_t)next[2 * j];
                if (i == j || ni == j || nj == i) {
                    /* neighbours: only a fold-back (the shared point between, collinear
                     * overlapping) counts */
                    size_t s = ni == j ? i : j, t = s == i ? j : i;
                    const double *a = r->pts + 2 * s, *m = r->pts + 2 * t, *b = r->pts + 2 * next[2 * t];
                    if (i != j && meshd_orient2d(a, m, b) == 0 &&
                        (a[0] - m[0]) * (b[0] - m[0]) + (a[1] - m[1]) * (b[1] - m[1]) > 0)
                        hit[i] = hit[j] = 1;
                    continue;
                }
                const double *a = r->pts + 2 * i, *b = r->pts + 2 * ni;
                const double *c2 = r->pts + 2 * j, *d = r->pts + 2 * nj;
                double o1 = meshd_orient2d(a, b, c2), o2 = meshd_orient2d(a, b, d);
                double o3 = meshd_orient2d(c2, d, a), o4 = meshd_orient2d(c2, d, b);
                bool cross = ((o1 >= 0 && o2 <= 0) || (o1 <= 0 && o2 >= 0)) &&
                             ((o3 >= 0 && o4 <= 0) || (o3 <= 0 && o4 >= 0));
                if (cross && o1 == 0 && o2 == 0) {
                    /* collinear: overlapping boxes on the line */
                    cross = fmax(fmin(a[0], b[0]), fmin(c2[0], d[0])) <= fmin(fmax(a[0], b[0]), fmax(c2[0], d[0])) &&
                            fmax(fmin(a[1], b[1]), fmin(c2[1], d[1])) <= fmin(fmax(a[1], b[1]), fmax(c2[1], d[1]));
                }
                if (cross) {
                    hit[i] = hit[j] = 1;
                    if (!meshd_array_reserve(&pairs, &pairs_cap, 2 * (npairs + 1), sizeof *pairs)) {
                        meshd_free(start), meshd_free(items), meshd_free(hit);
                        return meshd_fail(run, MESHD_E_NOMEM, "remesh: boundary check");
                    }
                    pairs[2 * npairs] = i < j ? i : j, pairs[2 * npairs + 1] = i < j ? j : i;
                    npairs++;
                }
            }
    /* hit[i] = 2: the segment got a new forced vertex */
    for (size_t i = 0; i < nb; i++)
        if (hit[i]) {
            size_t l = point_loop(r, i), n = (size_t)next[2 * i], L = loop_len(r, l), base = r->lstart[l];
            double a = r->pt_lambda[i], b = n > i ? r->pt_lambda[n] : r->pt_lambda[n] + (double)L;
            bool any = false;
            for (double k = floor(a) + 1; k < b; k++) {
                size_t kk = base + ((size_t)k - base) % L;
                if (!forced[kk]) forced[kk] = 1, any = true;
            }
            if (any) hit[i] = 2;
            *bad += any;
        }
    /* two segments on input boundary edges that cross: the input's boundary itself
     * overlaps in uv; the shorter stretch of the polygon between them is left out (only
     * on a boundary that is not a seam, whose two sides must match) */
    for (size_t q = 0; q < npairs; q++) {
        size_t i = pairs[2 * q], j = pairs[2 * q + 1];
        if (hit[i] == 2 || hit[j] == 2) continue;
        size_t l = point_loop(r, i);
        if (point_loop(r, j) != l) { /* two charts' boundaries: not a stretch of one loop */
            *bad = SIZE_MAX;
            break;
        }
        size_t ps = r->pstart[l], np = r->pstart[l + 1] - ps, L = loop_len(r, l);
        size_t from = i - ps, to = j - ps; /* drop from+1 .. to, offsets in the loop's points */
        if (to - from > np / 2) from = j - ps, to = i - ps + np;
        bool seam = false;
        for (size_t k = from + 1; k <= to; k++) seam |= r->chain_twin[-1 - r->pt_tri[ps + k % np]] != 0;
        if (seam) {
            *bad = SIZE_MAX;
            break;
        }
        double elo = r->pt_lambda[ps + from % np], ehi = r->pt_lambda[ps + (to + 1) % np];
        if (from % np > (to + 1) % np || ehi <= elo) ehi += (double)L;
        if (!meshd_array_reserve(&r->excl, &r->excl_cap, 3 * (r->nexcl + 1), sizeof *r->excl)) {
            meshd_free(start), meshd_free(items), meshd_free(hit), meshd_free(pairs);
            return meshd_fail(run, MESHD_E_NOMEM, "remesh: boundary check");
        }
        r->excl[3 * r->nexcl] = elo, r->excl[3 * r->nexcl + 1] = ehi, r->excl[3 * r->nexcl + 2] = (double)l;
        r->nexcl++;
        r->excised += to - from;
        (*bad)++;
        break; /* one at a time: the others may be gone with it */
    }
    meshd_free(pairs);
    meshd_free(start), meshd_free(items), meshd_free(hit);
    return MESHD_OK;
}

/* ---- halftoning ---- */

static meshd_status halftone(rm *r, size_t budget, meshd_run *run)
{
    unsigned R = r->R;
    size_t n = (size_t)R * R;
    meshd_status st;
    double *err = meshd_malloc_array(n, sizeof *err);
    if (!err) return meshd_fail(run, MESHD_E_NOMEM, "remesh: halftoning");
    /* the counts: each deposit's share of K * s * A3, scaled to the interior budget */
    double total = 0;
    for (size_t i = 0; i < r->ndep; i++) {
        const deposit *d = &r->dep[i];
        int32_t f = d->tri >= 0 ? d->tri : -1 - d->tri;
        double v = d->share * r->a3[f] * r->s_face[f];
        r->h_map[d->pixel] += v;
        total += v;
    }
    double scale = total > 0 ? (double)budget / total : 0;
    for (size_t i = 0; i < n; i++) r->h_map[i] *= scale, err[i] = r->h_map[i];
    uint64_t seed = 0x5eed5eedULL;
    double carry = 0;
    static const int dx[4] = {1, -1, 0, 1}, dy[4] = {0, 1, 1, 1};
    static const double wt[4] = {7.0 / 16, 3.0 / 16, 5.0 / 16, 1.0 / 16};
    for (unsigned y = 0; y < R; y++) {
        if ((st = meshd_run_poll(run, y, R)) != MESHD_OK) goto done;
        int dir = (y & 1) ? -1 : 1;
        for (unsigned xi = 0; xi < R; xi++) {
            unsigned x = dir > 0 ? xi : R - 1 - xi;
            size_t pix = (size_t)y * R + x;
            if (r->dep_start[pix] == r->dep_start[pix + 1]) continue;
            double v = err[pix] + carry;
            carry = 0;
            double kf = floor(v + 0.5);
            if (kf < 0) kf = 0;
            double e = v - kf;
            double wsum = 0;
            size_t nbr[4];
            bool ok[4];
            for (int k = 0; k < 4; k++) {
                long xx = (long)x + dir * dx[k], yy = (long)y + dy[k];
                ok[k] = xx >= 0 && xx < (long)R && yy < (long)R;
                if (ok[k]) {
                    nbr[k] = (size_t)yy * R + (size_t)xx;
                    ok[k] = r->dep_start[nbr[k]] != r->dep_start[nbr[k] + 1];
                }
                if (ok[k]) wsum += wt[k];
            }
            if (wsum > 0) {
                for (int k = 0; k < 4; k++)
                    if (ok[k]) err[nbr[k]] += e * wt[k] / wsum;
            } else {
                carry = e;
            }
            /* place kf samples in the pixel's deposits, stratified by mass */
            size_t kk = (size_t)kf;
            if (kk == 0) continue;
            uint32_t d0 = r->dep_start[pix], d1 = r->dep_start[pix + 1];
            double mass = 0;
            for (uint32_t i = d0; i < d1; i++) {
                int32_t f = r->dep[i].tri >= 0 ? r->dep[i].tri : -1 - r->dep[i].tri;
                mass += r->dep[i].share * r->a3[f] * r->s_face[f];
            }
            uint32_t i = d0;
            double acc = 0;
            for (size_t q = 0; q < kk; q++) {
                double target = mass * ((double)q + 0.5 + 0.8 * (rng_unit(&seed) - 0.5)) / (double)kk;
                for (;;) {
                    int32_t f = r->dep[i].tri >= 0 ? r->dep[i].tri : -1 - r->dep[i].tri;
                    double mi = r->dep[i].share * r->a3[f] * r->s_face[f];
                    if (acc + mi >= target || i + 1 == d1) break;
                    acc += mi;
                    i++;
                }
                const deposit *d = &r->dep[i];
                double u[2];
                int32_t f;
                if (d->tri >= 0) {
                    f = d->tri;
                    const int32_t *t = r->cm->faces + 3 * f;
                    double r1 = sqrt(rng_unit(&seed)), r2 = rng_unit(&seed);
                    double b0 = 1 - r1, b1 = r1 * (1 - r2), b2 = r1 * r2;
                    for (int k = 0; k < 2; k++)
                        u[k] = b0 * r->uv[2 * t[0] + k] + b1 * r->uv[2 * t[1] + k] + b2 * r->uv[2 * t[2] + k];
                } else {
                    f = -1 - d->tri;
                    u[0] = (x + 0.5 + 0.9 * (rng_unit(&seed) - 0.5)) / R;
                    u[1] = (y + 0.5 + 0.9 * (rng_unit(&seed) - 0.5)) / R;
                    double b[3];
                    int32_t g = locate_uv(&r->loc, u, f, b);
                    if (g < 0) u[0] = (x + 0.5) / R, u[1] = (y + 0.5) / R;
                    else f = g;
                }
                if (!add_point(r, u, 0, f)) {
                    st = meshd_fail(run, MESHD_E_NOMEM, "remesh: samples");
                    goto done;
                }
            }
        }
    }
    st = MESHD_OK;
done:
    meshd_free(err);
    return st;
}

/* ---- Lloyd ---- */

/* The point that splits triangle abc into the three vertices' cells: the circumcentre when
 * the triangle is not obtuse (the Voronoi cells), else the midpoint of the longest edge
 * (Meyer et al. 2002's mixed areas), so that every cell stays inside its triangles and
 * hence inside the domain (Lloyd on cells clipped to the domain). */
static void cell_centre(const double *a, const double *b, const double *c, double *o)
{
    const double *P[3] = {a, b, c};
    for (int k = 0; k < 3; k++) {
        const double *x = P[k], *y = P[(k + 1) % 3], *z = P[(k + 2) % 3];
        if ((y[0] - x[0]) * (z[0] - x[0]) + (y[1] - x[1]) * (z[1] - x[1]) < 0) {
            o[0] = 0.5 * (y[0] + z[0]), o[1] = 0.5 * (y[1] + z[1]);
            return;
        }
    }
    double bx = b[0] - a[0], by = b[1] - a[1], cx = c[0] - a[0], cy = c[1] - a[1];
    double d = 2 * (bx * cy - by * cx);
    double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
    o[0] = a[0] + (cy * b2 - by * c2) / d;
    o[1] = a[1] + (bx * c2 - cx * b2) / d;
    if (!isfinite(o[0]) || !isfinite(o[1]))
        o[0] = (a[0] + b[0] + c[0]) / 3, o[1] = (a[1] + b[1] + c[1]) / 3;
}

/* density lambda at every sample; interior samples not located are marked (pt_tri -2) */
static void sample_densities(rm *r)
{
    for (size_t i = 0; i < r->npts; i++) {
        const double *p = r->pts + 2 * i;
        if (i < r->nb) {
            if (r->bdens_ready) continue; /* boundary samples do not move */
            double b[3];
            int32_t f = locate_uv(&r->loc, p, -1, b);
            if (f >= 0) r->pt_lambda[i] = lambda_at(r, f, b, p);
            else r->pt_lambda[i] = r->K * bilinear(r->s_map, r->R, p);
            continue;
        }
        double b[3];
        int32_t f = locate_uv(&r->loc, p, r->pt_tri[i] >= 0 ? r->pt_tri[i] : -1, b);
        r->pt_tri[i] = f >= 0 ? f : -2;
        r->pt_lambda[i] = f >= 0 ? lambda_at(r, f, b, p) : 0;
    }
    r->bdens_ready = true;
}

/* One Lloyd step over triangulation tris. */
static meshd_status lloyd_step(rm *r, const int32_t *tris, size_t nt, meshd_run *run)
{
    size_t n = r->npts;
    double *acc = meshd_calloc(3 * n, sizeof *acc);
    if (!acc) return meshd_fail(run, MESHD_E_NOMEM, "remesh: Lloyd of %zu samples", n);
    for (size_t t = 0; t < nt; t++) {
        const int32_t *v = tris + 3 * t;
        const double *P[3] = {r->pts + 2 * v[0], r->pts + 2 * v[1], r->pts + 2 * v[2]};
        double A = tri_area2(P[0], P[1], P[2]);
        if (!(A > 0)) continue;
        double f[3];
        for (int k = 0; k < 3; k++) f[k] = r->pt_lambda[v[k]] * r->pt_lambda[v[k]];
        double o[2];
        cell_centre(P[0], P[1], P[2], o);
        for (int k = 0; k < 3; k++) {
            const double *a = P[k], *b = P[(k + 1) % 3], *c = P[(k + 2) % 3];
            double mab[2] = {0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])};
            double mca[2] = {0.5 * (a[0] + c[0]), 0.5 * (a[1] + c[1])};
            const double *piece[2][3] = {{a, mab, o}, {a, o, mca}};
            for (int q = 0; q < 2; q++) {
                double pa = tri_area2(piece[q][0], piece[q][1], piece[q][2]);
                double g[2] = {(piece[q][0][0] + piece[q][1][0] + piece[q][2][0]) / 3,
                               (piece[q][0][1] + piece[q][1][1] + piece[q][2][1]) / 3};
                /* density at g, linear over the triangle (barycentrics w.r.t. P) */
                double b0 = tri_area2(g, P[1], P[2]) / A, b1 = tri_area2(P[0], g, P[2]) / A;
                double dens = b0 * f[0] + b1 * f[1] + (1 - b0 - b1) * f[2];
                double fmn = fmin(f[0], fmin(f[1], f[2]));
                if (!(dens >= fmn)) dens = fmn;
                double w = pa * dens;
                double *ac = acc + 3 * v[k];
                ac[0] += w, ac[1] += w * g[0], ac[2] += w * g[1];
            }
        }
    }
    /* samples in no triangle (outside the polygon, or repeating another) stay where they
     * are and out of the output */
    for (size_t i = r->nb; i < n; i++) {
        double *ac = acc + 3 * i;
        if (!(ac[0] > 0)) continue;
        double np[2] = {ac[1] / ac[0], ac[2] / ac[0]};
        double b[3];
        if (isfinite(np[0]) && isfinite(np[1])) {
            int32_t f = locate_uv(&r->loc, np, r->pt_tri[i] >= 0 ? r->pt_tri[i] : -1, b);
            if (f >= 0) {
                r->pts[2 * i] = np[0], r->pts[2 * i + 1] = np[1];
                r->pt_tri[i] = f;
            }
        }
    }
    meshd_free(acc);
    return MESHD_OK;
}

/* ---- the final 3D pass: edge flips ---- */

static void face_normal(const double *a, const double *b, const double *c, double *n)
{
    double u[3], v[3];
    meshd_sub3(u, b, a);
    meshd_sub3(v, c, a);
    meshd_cross3(n, u, v);
    meshd_normalize3(n);
}

/* Is there a half-edge from c to d? Rotates around c through the twins (both ways). */
static bool has_edge(const meshd_mesh *m, const int32_t *twin, int32_t h0, int32_t c, int32_t d)
{
    /* h0: a half-edge leaving c */
    (void)c;
    for (int dir = 0; dir < 2; dir++) {
        int32_t h = h0;
        for (int guard = 0; guard < 1024; guard++) {
            int32_t f = h / 3, k = h % 3;
            if (m->faces[3 * f + (k + 1) % 3] == d || m->faces[3 * f + (k + 2) % 3] == d) return true;
            /* next around c: dir 0 through the edge entering c in f, dir 1 through h itself */
            int32_t e = dir == 0 ? 3 * f + (k + 2) % 3 : h;
            int32_t t = twin[e];
            if (t < 0) break;
            int32_t nf = t / 3, nk = t % 3;
            h = dir == 0 ? t : 3 * nf + (nk + 1) % 3;
            if (h == h0) return false;
        }
    }
    return false;
}

/* Flip interior edges whose flip raises the smaller minimum angle of their two triangles,
 * only between triangles within 20 degrees of coplanar (the surface is not changed
 * visibly), never creating an edge that exists. Positions are unchanged. */
static meshd_status flip_pass(meshd_mesh *m, size_t *flips, meshd_run *run)
{
    meshd_halfedge *he = NULL;
    meshd_status st = meshd_halfedge_build(m, &he, run);
    if (st) return st;
    int32_t *twin = he->twin;
    const double cos_limit = cos(20 * M_PI / 180);
    size_t nh = 3 * m->face_count;
    for (int pass = 0; pass < 4; pass++) {
        size_t done = 0;
        for (size_t h = 0; h < nh; h++) {
            if ((st = meshd_run_poll(run, h, nh)) != MESHD_OK) goto out;
            int32_t t = twin[h];
            if (t < 0 || (size_t)t < h) continue;
            int32_t f = (int32_t)h / 3, k = (int32_t)h % 3, g = t / 3, j = t % 3;
            int32_t a = m->faces[3 * f + k], b = m->faces[3 * f + (k + 1) % 3], c = m->faces[3 * f + (k + 2) % 3];
            int32_t d = m->faces[3 * g + (j + 2) % 3];
            if (m->faces[3 * g + j] != b || m->faces[3 * g + (j + 1) % 3] != a || c == d) continue;
            const double *A = m->positions + 3 * a, *B = m->positions + 3 * b, *C = m->positions + 3 * c,
                         *D = m->positions + 3 * d;
            double before = fmin(meshd_sin_min_angle(A, B, C), meshd_sin_min_angle(B, A, D));
            double after = fmin(meshd_sin_min_angle(C, D, B), meshd_sin_min_angle(D, C, A));
            if (!(after > before + 1e-9)) continue;
            double n1[3], n2[3], n3[3], n4[3];
            face_normal(A, B, C, n1), face_normal(B, A, D, n2);
            face_normal(C, D, B, n3), face_normal(D, C, A, n4);
            if (meshd_dot3(n1, n2) < cos_limit || meshd_dot3(n3, n1) < cos_limit ||
                meshd_dot3(n4, n1) < cos_limit || meshd_dot3(n3, n2) < cos_limit ||
                meshd_dot3(n4, n2) < cos_limit)
                continue;
            if (has_edge(m, twin, 3 * f + (k + 2) % 3, c, d)) continue;
            /* f = (c, d, b), g = (d, c, a); the edge c-d is corner 0 -> 1 of both */
            int32_t t_bc = twin[3 * f + (k + 1) % 3], t_ca = twin[3 * f + (k + 2) % 3];
            int32_t t_ad = twin[3 * g + (j + 1) % 3], t_db = twin[3 * g + (j + 2) % 3];
            m->faces[3 * f] = c, m->faces[3 * f + 1] = d, m->faces[3 * f + 2] = b;
            m->faces[3 * g] = d, m->faces[3 * g + 1] = c, m->faces[3 * g + 2] = a;
            /* half-edges: f: c->d (0), d->b (1), b->c (2); g: d->c (0), c->a (1), a->d (2) */
            int32_t hf[3] = {3 * f, 3 * f + 1, 3 * f + 2}, hg[3] = {3 * g, 3 * g + 1, 3 * g + 2};
            twin[hf[0]] = hg[0], twin[hg[0]] = hf[0];
            twin[hf[1]] = t_db;
            if (t_db >= 0) twin[t_db] = hf[1];
            twin[hf[2]] = t_bc;
            if (t_bc >= 0) twin[t_bc] = hf[2];
            twin[hg[1]] = t_ca;
            if (t_ca >= 0) twin[t_ca] = hg[1];
            twin[hg[2]] = t_ad;
            if (t_ad >= 0) twin[t_ad] = hg[2];
            done++;
        }
        *flips += done;
        if (done == 0) break;
    }
out:
    meshd_halfedge_free(he);
    return st;
}

/* Drop the faces marked dead and the vertices into[] maps elsewhere (into[v] = v: kept),
 * renumbering the rest in order; vertex fields and vtri follow. */
static meshd_status compact_after_collapses(meshd_mesh *m, int32_t *vtri, const int32_t *into,
                                            const uint8_t *dead, meshd_run *run)
{
    size_t nv = m->vertex_count, nf = m->face_count, kept = 0, faces = 0;
    int32_t *index = meshd_malloc_array(nv + 1, sizeof(int32_t));
    if (!index) return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory collapsing needles");
    for (size_t v = 0; v < nv; v++) {
        index[v] = into[v] == (int32_t)v ? (int32_t)kept : -1;
        if (index[v] < 0) continue;
        memmove(m->positions + 3 * kept, m->positions + 3 * v, 3 * sizeof(double));
        for (size_t i = 0; i < m->vertex_fields.count; i++) {
            meshd_field *f = &m->vertex_fields.items[i];
            memmove(f->data + f->dims * kept, f->data + f->dims * v, f->dims * sizeof(double));
        }
        vtri[kept] = vtri[v];
        kept++;
    }
    for (size_t f = 0; f < nf; f++) {
        if (dead[f]) continue;
        for (int k = 0; k < 3; k++) m->faces[3 * faces + (size_t)k] = index[m->faces[3 * f + (size_t)k]];
        faces++;
    }
    m->vertex_count = kept;
    m->face_count = faces;
    meshd_free(index);
    return MESHD_OK;
}

/* Does the boundary run straight through vertex a towards its boundary neighbour b: a has
 * exactly two boundary edges, and its other boundary neighbour, a and b are within 10
 * degrees of a line? */
static bool straight_boundary(const meshd_mesh *m, const meshd_halfedge *he, const uint32_t *start,
                              const uint32_t *ring, int32_t a, int32_t b)
{
    int32_t other = -1;
    int n = 0;
    for (uint32_t q = start[a]; q < start[a + 1]; q++) {
        uint32_t c = ring[q], base = c - c % 3;
        /* the boundary edges of this face at a: a -> next, and prev -> a */
        uint32_t out = c, in = base + (c % 3 + 2) % 3;
        int32_t nb[2] = {m->faces[base + (c % 3 + 1) % 3], m->faces[in]};
        uint32_t hs[2] = {out, in};
        for (int e = 0; e < 2; e++)
            if (he->twin[hs[e]] < 0) {
                n++;
                if (nb[e] != b) other = nb[e];
            }
    }
    if (n != 2 || other < 0) return false;
    const double *A = m->positions + 3 * a, *B = m->positions + 3 * b, *O = m->positions + 3 * other;
    double u[3], v[3];
    meshd_sub3(u, B, A), meshd_sub3(v, O, A);
    double nu = sqrt(meshd_dot3(u, u)), nv = sqrt(meshd_dot3(v, v));
    return nu > 0 && nv > 0 && meshd_dot3(u, v) / (nu * nv) < -cos(10 * M_PI / 180);
}

/* Needles the flips and the relaxation leave (a short edge between two long ones, where a
 * seam meets a strongly shrunk part of the map) are collapsed: in each triangle whose
 * smallest angle is under 20 degrees, the shortest edge, one endpoint removed into the
 * other, which stays where it is (on the input surface). Only an endpoint off the boundary
 * goes, or one on a straight run of the boundary along a boundary edge; the endpoints must
 * share exactly the vertices opposite the edge (the link condition: the topology is kept); no triangle around may turn by more than 60 degrees;
 * and the smallest angle there must rise. Each pass touches a neighbourhood once; up to
 * four passes. */
static meshd_status collapse_needles(meshd_mesh *m, int32_t *vtri, size_t *collapses, meshd_run *run)
{
    const double sin_limit = sin(20 * M_PI / 180), cos_turn = cos(60 * M_PI / 180);
    meshd_status st = MESHD_OK;
    for (int pass = 0; pass < 4 && !st; pass++) {
        size_t nv = m->vertex_count, nf = m->face_count, done = 0;
        meshd_halfedge *he = NULL;
        uint32_t *start = NULL, *ring = NULL;
        int32_t *into = meshd_malloc_array(nv + 1, sizeof(int32_t));
        uint32_t *stamp = meshd_calloc(nv + 1, sizeof(uint32_t));
        uint8_t *locked = meshd_calloc(nv + 1, 1), *boundary = meshd_calloc(nv + 1, 1);
        uint8_t *dead = meshd_calloc(nf + 1, 1);
        if (!into || !stamp || !locked || !boundary || !dead) {
            st = meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory collapsing needles");
            goto next;
        }
        if ((st = meshd_halfedge_build(m, &he, run)) || (st = meshd_vertex_corners(m, &start, &ring, run)))
            goto next;
        for (size_t v = 0; v < nv; v++) into[v] = (int32_t)v;
        for (size_t h = 0; h < 3 * nf; h++)
            if (he->twin[h] < 0)
                boundary[m->faces[h]] = boundary[m->faces[h - h % 3 + (h % 3 + 1) % 3]] = 1;
        uint32_t mark = 0;
        for (size_t f = 0; f < nf && !st; f++) {
            const int32_t *t = m->faces + 3 * f;
            const double *P[3] = {m->positions + 3 * t[0], m->positions + 3 * t[1], m->positions + 3 * t[2]};
            if (dead[f] || locked[t[0]] || locked[t[1]] || locked[t[2]] ||
                meshd_sin_min_angle(P[0], P[1], P[2]) >= sin_limit)
                continue;
            /* the shortest edge, corner k -> k+1 */
            int k = 0;
            double best = INFINITY;
            for (int e = 0; e < 3; e++) {
                double l = meshd_dist3(P[e], P[(e + 1) % 3]);
                if (l < best) best = l, k = e;
            }
            int32_t h = (int32_t)(3 * f) + k;
            bool on_boundary = he->twin[h] < 0;
            int32_t ends[2] = {t[k], t[(k + 1) % 3]};
            int32_t opp[2] = {t[(k + 2) % 3],
                              on_boundary ? -1 : m->faces[3 * (he->twin[h] / 3) + (he->twin[h] % 3 + 2) % 3]};
            for (int which = 0; which < 2; which++) {
                int32_t a = ends[which], b = ends[1 - which]; /* a goes into b */
                /* off the boundary; or along it, where the boundary runs straight on through
                 * a (its other boundary neighbour, b and a within 10 degrees of a line), so
                 * the boundary keeps its shape */
                if (boundary[a] && !(on_boundary && straight_boundary(m, he, start, ring, a, b)))
                    continue;
                /* link condition */
                mark++;
                for (uint32_t q = start[b]; q < start[b + 1]; q++) {
                    uint32_t c = ring[q];
                    stamp[m->faces[c - c % 3 + (c % 3 + 1) % 3]] = mark;
                    stamp[m->faces[c - c % 3 + (c % 3 + 2) % 3]] = mark;
                }
                size_t common = 0;
                bool other = false;
                for (uint32_t q = start[a]; q < start[a + 1]; q++) {
                    uint32_t c = ring[q];
                    for (int j = 1; j < 3; j++) {
                        int32_t w = m->faces[c - c % 3 + (c % 3 + (uint32_t)j) % 3];
                        if (w == b || stamp[w] != mark) continue;
                        stamp[w] = 0; /* count each once */
                        if (w == opp[0] || w == opp[1]) common++;
                        else other = true;
                    }
                }
                if (other || common != (on_boundary ? 1u : 2u)) continue;
                /* the triangles around a before and after */
                double before = INFINITY, after = INFINITY;
                bool turned = false;
                for (uint32_t q = start[a]; q < start[a + 1] && !turned; q++) {
                    uint32_t c = ring[q], g = c / 3;
                    const int32_t *u = m->faces + 3 * g;
                    const double *Q[3] = {m->positions + 3 * u[0], m->positions + 3 * u[1], m->positions + 3 * u[2]};
                    before = fmin(before, meshd_sin_min_angle(Q[0], Q[1], Q[2]));
                    if (u[0] == b || u[1] == b || u[2] == b) continue; /* goes away */
                    const double *R[3] = {Q[0], Q[1], Q[2]};
                    R[c % 3] = m->positions + 3 * b;
                    double n0[3], n1[3];
                    face_normal(Q[0], Q[1], Q[2], n0);
                    face_normal(R[0], R[1], R[2], n1);
                    turned = meshd_dot3(n0, n1) < cos_turn;
                    after = fmin(after, meshd_sin_min_angle(R[0], R[1], R[2]));
                }
                if (turned || !(after > before)) continue;
                for (uint32_t q = start[a]; q < start[a + 1]; q++) {
                    uint32_t c = ring[q], g = c / 3;
                    int32_t *u = m->faces + 3 * g;
                    if (u[0] == b || u[1] == b || u[2] == b) dead[g] = 1;
                    else u[c % 3] = b;
                }
                into[a] = b;
                /* lock the neighbourhood: the corner lists are stale there until the next pass */
                for (int e = 0; e < 2; e++)
                    for (uint32_t q = start[ends[e]]; q < start[ends[e] + 1]; q++) {
                        uint32_t c = ring[q];
                        for (int j = 0; j < 3; j++) locked[m->faces[c - c % 3 + (uint32_t)j]] = 1;
                    }
                locked[a] = locked[b] = 1;
                done++;
                break;
            }
            if ((f & 1023) == 0) st = meshd_run_poll(run, f, nf);
        }
        if (!st && done) st = compact_after_collapses(m, vtri, into, dead, run);
        *collapses += done;
    next:
        meshd_halfedge_free(he);
        meshd_free(start), meshd_free(ring), meshd_free(into), meshd_free(stamp);
        meshd_free(locked), meshd_free(boundary), meshd_free(dead);
        if (!done) break;
    }
    return st;
}

/* Tangential relaxation on the input surface: each vertex that is not a boundary or seam
 * sample moves towards the weighted centroid of its triangles' centroids (weights: 3D area
 * times the squared mean importance of the corners, the Lloyd density), the step mapped to
 * uv through the Jacobian of the input triangle under the vertex, so that the vertex stays
 * exactly on the input surface (located and lifted again). A move is kept only when the
 * smallest angle around the vertex does not decrease and no triangle there turns over. */
static meshd_status relax_pass(meshd_mesh *m, const rm *r, int32_t *vtri, unsigned iterations,
                               size_t *moves, meshd_run *run)
{
    size_t nv = m->vertex_count;
    meshd_field *fi = (meshd_field *)meshd_mesh_field(m, false, "importance");
    meshd_field *fu = (meshd_field *)meshd_mesh_field(m, false, "uv");
    if (!fi || !fu) return meshd_fail(run, MESHD_E_NOMEM, "remesh: relaxation of %zu vertices", nv);
    uint32_t *start, *ring; /* the corners of each vertex: its faces are ring[q] / 3 */
    meshd_status cs = meshd_vertex_corners(m, &start, &ring, run);
    if (cs) return cs;
    meshd_status st = MESHD_OK;
    for (unsigned it = 0; it < iterations; it++) {
        for (size_t v = 0; v < nv; v++) {
            if ((st = meshd_run_poll(run, v, nv)) != MESHD_OK) goto out;
            if (vtri[v] < 0) continue;
            double *x = m->positions + 3 * v;
            double acc[3] = {0, 0, 0}, W = 0, n[3] = {0, 0, 0}, before = 1;
            for (uint32_t q = start[v]; q < start[v + 1]; q++) {
                const int32_t *t = m->faces + 3 * (ring[q] / 3);
                const double *A = m->positions + 3 * t[0], *B = m->positions + 3 * t[1], *C = m->positions + 3 * t[2];
                double u[3], w[3], c[3];
                meshd_sub3(u, B, A), meshd_sub3(w, C, A), meshd_cross3(c, u, w);
                double area = 0.5 * sqrt(meshd_dot3(c, c));
                double imp = (fi->data[t[0]] + fi->data[t[1]] + fi->data[t[2]]) / 3;
                double wt = area * imp * imp;
                for (int k = 0; k < 3; k++) acc[k] += wt * (A[k] + B[k] + C[k]) / 3, n[k] += c[k];
                W += wt;
                before = fmin(before, meshd_sin_min_angle(A, B, C));
            }
            if (!(W > 0) || meshd_normalize3(n)) continue;
            double d[3];
            for (int k = 0; k < 3; k++) d[k] = acc[k] / W - x[k];
            double dn = meshd_dot3(d, n);
            for (int k = 0; k < 3; k++) d[k] -= dn * n[k];
            /* the step in uv: least squares through the Jacobian of the input triangle */
            const int32_t *ct = r->cm->faces + 3 * vtri[v];
            const double *P0 = r->cm->positions + 3 * ct[0], *P1 = r->cm->positions + 3 * ct[1],
                         *P2 = r->cm->positions + 3 * ct[2];
            const double *U0 = r->uv + 2 * ct[0], *U1 = r->uv + 2 * ct[1], *U2 = r->uv + 2 * ct[2];
            double E1[3], E2[3];
            meshd_sub3(E1, P1, P0), meshd_sub3(E2, P2, P0);
            double e1[2] = {U1[0] - U0[0], U1[1] - U0[1]}, e2[2] = {U2[0] - U0[0], U2[1] - U0[1]};
            double det = e1[0] * e2[1] - e1[1] * e2[0];
            if (!(fabs(det) > 0)) continue;
            /* J = [E1 E2] inv([e1 e2]); columns Ju, Jv */
            double iu[2] = {e2[1] / det, -e1[1] / det}, iv[2] = {-e2[0] / det, e1[0] / det};
            double Ju[3], Jv[3];
            for (int k = 0; k < 3; k++) Ju[k] = E1[k] * iu[0] + E2[k] * iu[1], Jv[k] = E1[k] * iv[0] + E2[k] * iv[1];
            double a11 = meshd_dot3(Ju, Ju), a12 = meshd_dot3(Ju, Jv), a22 = meshd_dot3(Jv, Jv);
            double b1 = meshd_dot3(Ju, d), b2 = meshd_dot3(Jv, d), dd = a11 * a22 - a12 * a12;
            if (!(dd > 0)) continue;
            double nu[2] = {fu->data[2 * v] + (a22 * b1 - a12 * b2) / dd,
                            fu->data[2 * v + 1] + (a11 * b2 - a12 * b1) / dd};
            double bary[3];
            int32_t g = locate_uv(&r->loc, nu, vtri[v], bary);
            if (g < 0) continue;
            const int32_t *gt = r->cm->faces + 3 * g;
            double old[3] = {x[0], x[1], x[2]}, np[3];
            for (int k = 0; k < 3; k++)
                np[k] = bary[0] * r->cm->positions[3 * gt[0] + k] + bary[1] * r->cm->positions[3 * gt[1] + k] +
                        bary[2] * r->cm->positions[3 * gt[2] + k];
            double nold[64][3];
            bool ok = start[v + 1] - start[v] <= 64;
            for (uint32_t q = start[v]; ok && q < start[v + 1]; q++) {
                const int32_t *t = m->faces + 3 * (ring[q] / 3);
                face_normal(m->positions + 3 * t[0], m->positions + 3 * t[1], m->positions + 3 * t[2], nold[q - start[v]]);
            }
            if (!ok) continue;
            memcpy(x, np, sizeof np);
            double after = 1;
            for (uint32_t q = start[v]; ok && q < start[v + 1]; q++) {
                const int32_t *t = m->faces + 3 * (ring[q] / 3);
                const double *A = m->positions + 3 * t[0], *B = m->positions + 3 * t[1], *C = m->positions + 3 * t[2];
                double nn[3];
                face_normal(A, B, C, nn);
                if (meshd_dot3(nn, nold[q - start[v]]) < 0.5) ok = false;
                after = fmin(after, meshd_sin_min_angle(A, B, C));
            }
            if (!ok || after < before) {
                memcpy(x, old, sizeof old);
                continue;
            }
            fu->data[2 * v] = nu[0], fu->data[2 * v + 1] = nu[1];
            vtri[v] = g;
            (*moves)++;
        }
    }
out:
    meshd_free(start), meshd_free(ring);
    return st;
}

/* ---- the stages of the operation ---- */

static void rm_free(rm *r)
{
    meshd_mesh_free(r->cm);
    meshd_free(r->src);
    locator_free(&r->loc);
    meshd_free(r->logsig), meshd_free(r->a3), meshd_free(r->s_face), meshd_free(r->s_map);
    meshd_free(r->h_map), meshd_free(r->dep), meshd_free(r->dep_start);
    meshd_free(r->pts), meshd_free(r->pt_tri), meshd_free(r->pt_lambda), meshd_free(r->bid);
    meshd_free(r->segs), meshd_free(r->bpos), meshd_free(r->bimp);
    meshd_free(r->excl), meshd_free(r->chain_twin), meshd_free(r->lstart), meshd_free(r->pstart);
    meshd_free(r->refine), meshd_free(r->tris), meshd_free(r->vtri);
    meshd_cdt_free(r->cdt);
    meshd_mesh_free(r->res);
}

/* 1. LSCM with automatic seams: r->cm, its uv and the source vertices. One chart, unless
 * that chart overlaps itself (a free boundary lets strongly shrunk protrusions cross:
 * camel_b's legs): then the atlas of charts that parameterize splits it into, the seams
 * between charts sampled like any seam, shared by their two sides. */
static meshd_status stage_parameterize(rm *r, const meshd_mesh *in, meshd_run *run)
{
    double t0 = meshd_now();
    meshd_run_substage(&r->scope, "parameterize", 0, 0.3);
    meshd_param_params pp;
    meshd_param_params_init(&pp);
    pp.method = MESHD_PARAM_LSCM;
    pp.cut = MESHD_CUT_AUTO;
    pp.split_charts = false;
    meshd_stats *pstats = meshd_stats_create(run);
    if (!pstats) return meshd_fail(run, MESHD_E_NOMEM, "remesh: stats");
    meshd_status st = meshd_parameterize(in, &pp, &r->cm, pstats, run);
    const meshd_stat *e = st ? NULL : meshd_stats_get(pstats, "boundary_overlaps");
    if (e && e->number > 0) {
        meshd_mesh_free(r->cm);
        r->cm = NULL;
        pp.split_charts = true;
        st = meshd_parameterize(in, &pp, &r->cm, pstats, run);
    }
    if (st == MESHD_OK) {
        e = meshd_stats_get(pstats, "flipped_triangles");
        r->flipped = e ? e->number : 0;
        e = meshd_stats_get(pstats, "seam_edges");
        r->seam_edges = e ? e->number : 0;
        e = meshd_stats_get(pstats, "charts");
        r->charts = e ? (size_t)e->number : 1;
    }
    meshd_stats_free(pstats);
    if (st) return st;
    const meshd_field *uvf = meshd_mesh_field(r->cm, false, "uv");
    const meshd_field *svf = meshd_mesh_field(r->cm, false, "source_vertex");
    if (!uvf || !svf) return meshd_fail(run, MESHD_E_INTERNAL, "remesh: parameterize gave no uv/source_vertex");
    r->uv = uvf->data;
    if (!(r->src = meshd_malloc_array(r->cm->vertex_count, sizeof *r->src)))
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: source map");
    for (size_t v = 0; v < r->cm->vertex_count; v++) r->src[v] = (int32_t)svf->data[v];
    r->t_param = meshd_now() - t0;
    return MESHD_OK;
}

/* 2. The importance map over the uv square. */
static meshd_status stage_importance(rm *r, const meshd_mesh *in, meshd_run *run)
{
    double t0 = meshd_now();
    meshd_run_substage(&r->scope, "importance map", 0.3, 0.4);
    meshd_status st;
    if ((st = stretch_field(r, run)) || (st = locator_build(&r->loc, r->cm, r->uv, run)) ||
        (st = make_deposits(r, run)) || (st = importance(r, in, run)))
        return st;
    r->t_map = meshd_now() - t0;
    return MESHD_OK;
}

/* 3. Boundary and seam samples. Where segments of the sample polygon cross (thin slits,
 * strongly shrunk parts), the input boundary vertices they span become samples too, until
 * the polygon is simple: at worst it is the input's boundary in uv, which is. */
static meshd_status stage_boundary(rm *r, meshd_run *run)
{
    double t0 = meshd_now();
    meshd_run_substage(&r->scope, "sampling", 0.4, 0.5);
    if (!(r->refine = meshd_calloc(r->cm->vertex_count + 1, 1)))
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: boundary refinement");
    for (int attempt = 0;; attempt++) {
        size_t nchains = 0, bad = 0;
        r->npts = r->nb = r->nbid = 0;
        r->bdens_ready = false;
        meshd_free(r->segs);
        r->segs = NULL;
        meshd_status st;
        if ((st = boundary_samples(r, r->refine, &nchains, run)) ||
            (st = polygon_crossings(r, r->refine, &bad, run)))
            return st;
        if (bad == 0) break;
        /* SIZE_MAX: the input's boundary overlaps itself in uv where a seam meets it, and a
         * seam's two sides cannot be left out; a valid mesh remesh cannot do (yet), not a bug */
        if (bad == SIZE_MAX || attempt == 200)
            return meshd_fail(run, MESHD_E_TOPOLOGY,
                              "the conformal map of this mesh overlaps itself in the plane %s "
                              "(cut open along %.0f seam edges), and remesh lays a surface out "
                              "as one chart: close its small holes, or split it into parts and "
                              "remesh those",
                              bad == SIZE_MAX ? "where a seam meets the boundary" : "along its boundary",
                              r->seam_edges);
        r->refined_chains += bad;
    }
    r->t_sample = meshd_now() - t0;
    return MESHD_OK;
}

/* Halftone `budget` interior samples, relax them (Lloyd) and triangulate; *got: the
 * vertices the triangulation uses. */
static meshd_status sample_and_triangulate(rm *r, double budget, size_t *got, meshd_run *run)
{
    const meshd_remesh_params *p = r->p;
    double ts = meshd_now();
    r->npts = r->nb;
    memset(r->h_map, 0, (size_t)r->R * r->R * sizeof *r->h_map);
    meshd_status st = halftone(r, (size_t)(budget + 0.5), run);
    if (st) return st;
    r->t_sample += meshd_now() - ts;
    for (unsigned it = 0;; it++) {
        meshd_run_substage(&r->scope, "lloyd", 0.5 + 0.3 * it / (p->lloyd_iterations + 1.0),
                        0.5 + 0.3 * (it + 1) / (p->lloyd_iterations + 1.0));
        double ta = meshd_now();
        meshd_free(r->tris);
        r->tris = NULL;
        bool rebuilt = true;
        if (it == 0) {
            meshd_cdt_free(r->cdt);
            r->cdt = NULL;
            st = meshd_cdt_build(r->pts, r->npts, r->segs, r->nb, &r->cdt, &r->tris, &r->nt, run);
        } else {
            st = meshd_cdt_move(r->cdt, r->pts, &r->tris, &r->nt, &rebuilt, run);
        }
        if (st == MESHD_E_INPUT)
            return meshd_fail(run, MESHD_E_INTERNAL, "remesh: the boundary polygon crosses itself");
        if (st) return st;
        r->delaunay_rebuilds += rebuilt;
        r->t_tri += meshd_now() - ta;
        if (it == p->lloyd_iterations) break;
        sample_densities(r);
        if ((st = lloyd_step(r, r->tris, r->nt, run)) || (st = meshd_run_poll(run, 1, 1))) return st;
    }
    uint8_t *used = meshd_calloc(r->npts, 1);
    if (!used) return meshd_fail(run, MESHD_E_NOMEM, "remesh: %zu samples", r->npts);
    for (size_t i = 0; i < 3 * r->nt; i++) used[r->tris[i]] = 1;
    *got = r->nbid;
    for (size_t i = r->nb; i < r->npts; i++) *got += used[i];
    meshd_free(used);
    return MESHD_OK;
}

/* 3b. interior samples, 4. Lloyd, 5. triangulate. Samples that end outside the
 * triangulated polygon are lost, so when the count misses the target by more than 1 % the
 * budget is scaled by the miss and the interior is sampled again (twice at most). */
static meshd_status stage_interior(rm *r, meshd_run *run)
{
    const meshd_remesh_params *p = r->p;
    double budget = p->target_vertices > r->nbid ? (double)(p->target_vertices - r->nbid) : 0;
    double t_sample0 = r->t_sample, best_miss = INFINITY, best_budget = budget;
    bool redo = false;
    double t0 = meshd_now();
    for (int attempt = 0;; attempt++) {
        size_t got = 0;
        meshd_status st = sample_and_triangulate(r, budget, &got, run);
        if (st) return st;
        double want = (double)p->target_vertices, miss = fabs((double)got - want);
        if (redo) break;
        if (miss < best_miss) best_miss = miss, best_budget = budget;
        if (miss <= 0.01 * want || got <= r->nbid || budget <= 0) break;
        if (attempt == 2) {
            /* the count is not monotonic in the budget here: the best one again
             * (deterministic, so the same result) */
            if (best_budget == budget) break;
            budget = best_budget;
            redo = true;
            continue;
        }
        budget *= fmin(2, fmax(0.5, budget / (double)(got - r->nbid)));
        r->resampled++;
    }
    r->t_lloyd = meshd_now() - t0 - r->t_tri - (r->t_sample - t_sample0);
    if (r->nt == 0) return meshd_fail(run, MESHD_E_INTERNAL, "remesh: the triangulation is empty");
    return MESHD_OK;
}

/* The lifted samples: 3D positions, uv, importance and the cut triangle of each sample
 * vertex (before faces collapsed by stitching drop out). */
typedef struct lifted {
    int32_t *vid, *remap, *otri;
    double *pos, *uvo, *imp;
} lifted;

static void lifted_free(lifted *l)
{
    meshd_free(l->vid), meshd_free(l->remap), meshd_free(l->otri);
    meshd_free(l->pos), meshd_free(l->uvo), meshd_free(l->imp);
}

/* Interior samples located in the uv triangles and interpolated; boundary samples lie on
 * input edges already. */
static void lift_samples(const rm *r, lifted *l)
{
    memcpy(l->pos, r->bpos, 3 * r->nbid * sizeof *l->pos);
    for (size_t i = 0; i < r->nbid; i++) l->imp[i] = r->bimp[i] / r->s_mean, l->otri[i] = -1;
    for (size_t i = 0; i < r->nb; i++) {
        l->vid[i] = r->bid[i];
        l->uvo[2 * r->bid[i]] = r->pts[2 * i], l->uvo[2 * r->bid[i] + 1] = r->pts[2 * i + 1];
    }
    for (size_t i = r->nb; i < r->npts; i++) {
        int32_t o = (int32_t)(r->nbid + i - r->nb);
        l->vid[i] = o;
        const double *u = r->pts + 2 * i;
        double b[3];
        int32_t f = locate_uv(&r->loc, u, r->pt_tri[i] >= 0 ? r->pt_tri[i] : -1, b);
        if (f < 0) {
            /* not in the domain (cannot happen for a sample in a triangle): nearest
             * boundary-free fallback, the hint triangle's centroid */
            f = r->pt_tri[i] >= 0 ? r->pt_tri[i] : 0;
            b[0] = b[1] = b[2] = 1.0 / 3;
        }
        l->otri[o] = f;
        b[0] = fmax(b[0], 0), b[1] = fmax(b[1], 0), b[2] = fmax(b[2], 0);
        double bs = b[0] + b[1] + b[2];
        const int32_t *t = r->cm->faces + 3 * f;
        const double *x = r->cm->positions;
        for (int k = 0; k < 3; k++)
            l->pos[3 * o + k] = (b[0] * x[3 * t[0] + k] + b[1] * x[3 * t[1] + k] + b[2] * x[3 * t[2] + k]) / bs;
        l->uvo[2 * o] = u[0], l->uvo[2 * o + 1] = u[1];
        l->imp[o] = bilinear(r->s_map, r->R, u) / r->s_mean;
    }
}

/* 6. Lift: the output mesh r->res from the triangulation, with the fields importance and
 * uv, dropping faces that stitching collapsed and the vertices no face uses. */
static meshd_status stage_lift(rm *r, meshd_run *run)
{
    double t0 = meshd_now();
    meshd_run_substage(&r->scope, "lift", 0.8, 0.85);
    meshd_status st = MESHD_OK;
    size_t ni = r->npts - r->nb, nv = r->nbid + ni;
    lifted l = {
        .vid = meshd_malloc_array(r->npts, sizeof(int32_t)),
        .remap = meshd_malloc_array(nv, sizeof(int32_t)),
        .otri = meshd_malloc_array(nv, sizeof(int32_t)),
        .pos = meshd_malloc_array(3 * nv, sizeof(double)),
        .uvo = meshd_malloc_array(2 * nv, sizeof(double)),
        .imp = meshd_malloc_array(nv, sizeof(double)),
    };
    if (!l.vid || !l.remap || !l.otri || !l.pos || !l.uvo || !l.imp) {
        st = meshd_fail(run, MESHD_E_NOMEM, "remesh: output of %zu vertices", nv);
        goto done;
    }
    lift_samples(r, &l);
    for (size_t v = 0; v < nv; v++) l.remap[v] = -1;
    size_t nf = 0;
    int32_t *tris = r->tris;
    for (size_t t = 0; t < r->nt; t++) {
        int32_t a = l.vid[tris[3 * t]], b = l.vid[tris[3 * t + 1]], c = l.vid[tris[3 * t + 2]];
        if (a == b || b == c || a == c) {
            r->collapsed++;
            continue;
        }
        tris[3 * nf] = a, tris[3 * nf + 1] = b, tris[3 * nf + 2] = c;
        nf++;
    }
    size_t used = 0;
    for (size_t i = 0; i < 3 * nf; i++)
        if (l.remap[tris[i]] < 0) l.remap[tris[i]] = (int32_t)used++;
    r->res = meshd_mesh_create(used, nf, run);
    double *fi = r->res ? meshd_mesh_add_field(r->res, false, "importance", 1, run) : NULL;
    double *fu = fi ? meshd_mesh_add_field(r->res, false, "uv", 2, run) : NULL;
    r->vtri = meshd_malloc_array(used ? used : 1, sizeof *r->vtri);
    if (!fu || !r->vtri) {
        st = meshd_fail(run, MESHD_E_NOMEM, "remesh: output mesh");
        goto done;
    }
    for (size_t v = 0; v < nv; v++) {
        int32_t o = l.remap[v];
        if (o < 0) continue;
        memcpy(r->res->positions + 3 * o, l.pos + 3 * v, 3 * sizeof(double));
        fi[o] = l.imp[v];
        r->vtri[o] = l.otri[v];
        fu[2 * o] = l.uvo[2 * v], fu[2 * o + 1] = l.uvo[2 * v + 1];
    }
    for (size_t i = 0; i < 3 * nf; i++) r->res->faces[i] = l.remap[tris[i]];
    r->t_lift = meshd_now() - t0;
done:
    lifted_free(&l);
    return st;
}

/* 7. 3D clean-up: flips, tangential relaxation, flips again, then (with flips) the needles
 * collapsed and the flips once more. */
static meshd_status stage_improve(rm *r, meshd_run *run)
{
    const meshd_remesh_params *p = r->p;
    double t0 = meshd_now();
    if (!p->flips && !p->relax_iterations) return MESHD_OK;
    meshd_status st;
    if (p->flips && (st = flip_pass(r->res, &r->flips, run))) return st;
    if (p->relax_iterations && (st = relax_pass(r->res, r, r->vtri, p->relax_iterations, &r->moves, run)))
        return st;
    if (p->flips && p->relax_iterations && (st = flip_pass(r->res, &r->flips, run))) return st;
    size_t before = r->collapses;
    if (p->flips && (st = collapse_needles(r->res, r->vtri, &r->collapses, run))) return st;
    if (r->collapses > before && (st = flip_pass(r->res, &r->flips, run))) return st;
    r->t_improve = meshd_now() - t0;
    return MESHD_OK;
}

/* The contract: a manifold with the input's topology. A seam that did not stitch (too few
 * samples for a long seam: armadillo at 2,000 vertices; coarse inputs did before they were
 * refined first) is reported rather than returned, with the advice. */
static meshd_status stage_check(rm *r, const meshd_mesh *in, meshd_run *run)
{
    double t0 = meshd_now();
    meshd_topology *ta = NULL, *tb = NULL;
    meshd_status st = meshd_topology_compute(in, &ta, run);
    if (!st) st = meshd_topology_compute(r->res, &tb, run);
    if (!st && !(tb->nonmanifold_edges == 0 && tb->nonmanifold_vertices == 0 &&
                 tb->components == ta->components && tb->boundary_loops == ta->boundary_loops &&
                 tb->euler_characteristic == ta->euler_characteristic))
        st = meshd_fail(run, MESHD_E_TOPOLOGY,
                        "the result is not a manifold of the input's topology (%zu non-manifold "
                        "edges, chi %ld instead of %ld, %zu boundary loops instead of %zu): the "
                        "samples are too sparse for the seams of this mesh: raise target_vertices",
                        tb->nonmanifold_edges, tb->euler_characteristic,
                        ta->euler_characteristic, tb->boundary_loops, ta->boundary_loops);
    meshd_topology_free(ta);
    meshd_topology_free(tb);
    r->t_lift += meshd_now() - t0;
    return st;
}

/* The stats: counts, triangle quality of both meshes, the Hausdorff distances, times. */
/* The result's triangle quality against the input's, and (measure) the distances between
 * them relative to the input's bbox diagonal: the stats every method gives. */
static meshd_status quality_stats(const meshd_mesh *res, const meshd_mesh *in, bool measure, meshd_stats *stats,
                                  double *t_dist, meshd_run *run)
{
    meshd_tri_quality q, qin;
    meshd_quality_triangles(res, &q);
    meshd_quality_triangles(in, &qin);
    double diag = meshd_mesh_bbox_diagonal(in), dn = diag > 0 ? diag : 1;
    double hin = NAN, hout = NAN, min_ = NAN, mout = NAN;
    double t0 = meshd_now();
    if (measure) {
        meshd_status st;
        if ((st = meshd_quality_distance(res, in, &hout, &mout, run)) ||
            (st = meshd_quality_distance(in, res, &hin, &min_, run)))
            return st;
    }
    *t_dist = meshd_now() - t0;
    meshd_stats_set_num(stats, "vertices", (double)res->vertex_count);
    meshd_stats_set_num(stats, "faces", (double)res->face_count);
    meshd_stats_set_num(stats, "min_angle_deg", q.min_angle_deg);
    meshd_stats_set_num(stats, "triangles_below_30_share", q.tris_below_30);
    meshd_stats_set_num(stats, "angles_below_30_share", q.angles_below_30);
    meshd_stats_set_num(stats, "degenerate_faces", (double)q.degenerate);
    meshd_stats_set_num(stats, "input_min_angle_deg", qin.min_angle_deg);
    meshd_stats_set_num(stats, "input_triangles_below_30_share", qin.tris_below_30);
    meshd_stats_set_num(stats, "hausdorff_to_input", hout / dn);
    meshd_stats_set_num(stats, "hausdorff_from_input", hin / dn);
    meshd_stats_set_num(stats, "hausdorff", fmax(hin, hout) / dn);
    meshd_stats_set_num(stats, "mean_distance_to_input", mout / dn);
    return MESHD_OK;
}

static meshd_status stage_stats(rm *r, const meshd_mesh *in, meshd_stats *stats, meshd_run *run)
{
    const meshd_remesh_params *p = r->p;
    const meshd_mesh *res = r->res;
    meshd_run_substage(&r->scope, "distance", 0.9, 1.0);
    meshd_status st = quality_stats(res, in, p->measure_distance, stats, &r->t_dist, run);
    if (st) return st;
    meshd_stats_set_str(stats, "method", "importance");
    meshd_stats_set_num(stats, "target_vertices", (double)p->target_vertices);
    meshd_stats_set_num(stats, "vertex_count_error",
                        ((double)res->vertex_count - (double)p->target_vertices) / (double)p->target_vertices);
    meshd_stats_set_num(stats, "boundary_vertices", (double)r->nbid);
    meshd_stats_set_num(stats, "seam_edges", r->seam_edges);
    meshd_stats_set_num(stats, "input_subdivisions", (double)r->subdivisions);
    meshd_stats_set_num(stats, "boundary_segments_refined", (double)r->refined_chains);
    meshd_stats_set_num(stats, "boundary_samples_excised", (double)r->excised);
    meshd_stats_set_num(stats, "resampled", (double)r->resampled);
    meshd_stats_set_num(stats, "delaunay_rebuilds", (double)r->delaunay_rebuilds);
    meshd_stats_set_num(stats, "uv_flipped_triangles", r->flipped);
    meshd_stats_set_num(stats, "collapsed_triangles", (double)r->collapsed);
    meshd_stats_set_num(stats, "edge_flips", (double)r->flips);
    meshd_stats_set_num(stats, "relax_moves", (double)r->moves);
    meshd_stats_set_num(stats, "needles_collapsed", (double)r->collapses);
    meshd_stats_set_num(stats, "charts", (double)r->charts);
    meshd_stats_set_num(stats, "time_parameterize_s", r->t_param);
    meshd_stats_set_num(stats, "time_importance_s", r->t_map);
    meshd_stats_set_num(stats, "time_sampling_s", r->t_sample);
    meshd_stats_set_num(stats, "time_lloyd_s", r->t_lloyd);
    meshd_stats_set_num(stats, "time_delaunay_s", r->t_tri);
    meshd_stats_set_num(stats, "time_lift_s", r->t_lift);
    meshd_stats_set_num(stats, "time_improve_s", r->t_improve);
    meshd_stats_set_num(stats, "time_distance_s", r->t_dist);
    return MESHD_OK;
}

/* Split every triangle into four at its edge midpoints: the same surface, four times the
 * triangles. *out: a new mesh without fields. */
static meshd_status subdivide_midpoints(const meshd_mesh *in, meshd_mesh **out, meshd_run *run)
{
    meshd_halfedge *he = NULL;
    meshd_status st = meshd_halfedge_build(in, &he, run);
    if (st) return st;
    size_t nv = in->vertex_count, nf = in->face_count;
    meshd_mesh *m = meshd_mesh_create(nv + he->edge_count, 4 * nf, run);
    if (!m) {
        meshd_halfedge_free(he);
        return MESHD_E_NOMEM;
    }
    memcpy(m->positions, in->positions, 3 * nv * sizeof(double));
    for (size_t e = 0; e < he->edge_count; e++)
        for (int c = 0; c < 3; c++)
            m->positions[3 * (nv + e) + (size_t)c] = 0.5 * (in->positions[3 * (size_t)he->edge_vertices[2 * e] + (size_t)c] +
                                                           in->positions[3 * (size_t)he->edge_vertices[2 * e + 1] + (size_t)c]);
    for (size_t f = 0; f < nf; f++) {
        const int32_t *t = in->faces + 3 * f;
        /* mid[k]: the midpoint of edge t[k] -> t[k+1] */
        int32_t mid[3] = {(int32_t)nv + he->edge[3 * f], (int32_t)nv + he->edge[3 * f + 1],
                          (int32_t)nv + he->edge[3 * f + 2]};
        int32_t *o = m->faces + 12 * f;
        int32_t sub[12] = {t[0], mid[0], mid[2], t[1], mid[1], mid[0], t[2], mid[2], mid[1],
                           mid[0], mid[1], mid[2]};
        memcpy(o, sub, sizeof sub);
    }
    meshd_halfedge_free(he);
    *out = m;
    return MESHD_OK;
}

/* An input with fewer faces than this many per target vertex is refined first: the
 * parameterization of a coarse mesh is too coarse for the seams and the lift (a cone of 80
 * faces remeshed to 2,500 vertices did not stitch). Refining at midpoints keeps the
 * surface exactly. */
#define FACES_PER_TARGET_VERTEX 2

/* Remesh one connected, manifold piece (all of the input when it is one) into r->res. */
static meshd_status remesh_piece(rm *r, const meshd_mesh *in, const meshd_remesh_params *p,
                                 meshd_run *run)
{
    *r = (rm){.p = p, .R = p->resolution, .scope = meshd_run_enter(run)};
    meshd_mesh *fine = NULL;
    meshd_status st = MESHD_OK;
    while (!st && in->face_count < FACES_PER_TARGET_VERTEX * p->target_vertices) {
        meshd_mesh *next = NULL;
        if ((st = subdivide_midpoints(in, &next, run))) break;
        meshd_mesh_free(fine);
        in = fine = next;
        r->subdivisions++;
    }
    r->nv_in = in->vertex_count;
    if (!st) st = stage_parameterize(r, in, run);
    if (!st) st = stage_importance(r, in, run);
    if (!st) st = stage_boundary(r, run);
    if (!st) st = stage_interior(r, run);
    if (!st) st = stage_lift(r, run);
    if (!st) st = stage_improve(r, run);
    if (!st) st = stage_check(r, in, run);
    meshd_mesh_free(fine);
    meshd_run_leave(&r->scope);
    return st;
}

/* The counters and times of the pieces, summed for the stats. */
static void add_counts(rm *sum, const rm *r)
{
    sum->nbid += r->nbid;
    if (r->subdivisions > sum->subdivisions) sum->subdivisions = r->subdivisions;
    sum->seam_edges += r->seam_edges;
    sum->refined_chains += r->refined_chains;
    sum->excised += r->excised;
    sum->resampled += r->resampled;
    sum->delaunay_rebuilds += r->delaunay_rebuilds;
    sum->flipped += r->flipped;
    sum->collapsed += r->collapsed;
    sum->flips += r->flips;
    sum->moves += r->moves;
    sum->collapses += r->collapses;
    sum->charts += r->charts;
    sum->t_param += r->t_param, sum->t_map += r->t_map, sum->t_sample += r->t_sample;
    sum->t_lloyd += r->t_lloyd, sum->t_tri += r->t_tri, sum->t_lift += r->t_lift;
    sum->t_improve += r->t_improve;
}

/* Pieces with fewer vertices than this in their share of the budget are kept as they are:
 * a handful of samples cannot keep a piece's shape, let alone its topology. */
#define MIN_PIECE_VERTICES 24
/* A piece of fewer faces that cannot be remeshed with its topology is kept as it is too. */
#define MIN_PIECE_FACES 8
/* the smallest importance map of a piece, pixels per side: below the parameter's bound of
 * 64, which is for a whole mesh; 64 for a piece of 42 vertices overshot the count by 10 %
 * and had 30 times the share of triangles under 30 degrees that 16 has */
#define MIN_PIECE_RESOLUTION 16

typedef struct remeshed {
    meshd_pieces *pieces;
    meshd_mesh **res;   /* per piece: its remesh, or NULL when kept */
    size_t kept, kept_faces;
    unsigned map_resolution; /* of map: the largest piece's, at its share of the pixels */
    double *map;
} remeshed;

/* Each piece with its share of the vertex budget by area, in its slice of the progress. */
static meshd_status remesh_pieces(remeshed *rs, rm *sum, const meshd_remesh_params *p, meshd_run *run)
{
    const meshd_pieces *ps = rs->pieces;
    double total = 0, done = 0;
    for (size_t i = 0; i < ps->count; i++) total += ps->items[i].area;
    if (!(rs->res = meshd_calloc(ps->count + 1, sizeof *rs->res)))
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for %zu pieces", ps->count);
    meshd_run_scope scope = meshd_run_enter(run);
    meshd_status st = MESHD_OK;
    double best = -1;
    for (size_t i = 0; i < ps->count && !st; i++) {
        const meshd_piece *pc = &ps->items[i];
        double share = total > 0 ? pc->area / total : 1.0 / (double)ps->count;
        meshd_remesh_params pp = *p;
        pp.target_vertices = (size_t)(share * (double)p->target_vertices + 0.5);
        /* the map keeps its pixels per vertex: a piece with a 1 % share gets a tenth of
         * the side (a 512^2 map for 50 vertices was most of the time of a small piece) */
        if (ps->count > 1) {
            pp.resolution = (unsigned)fmax(MIN_PIECE_RESOLUTION, ceil(p->resolution * sqrt(share)));
            pp.filter_radius = p->filter_radius * pp.resolution / p->resolution; /* the same blur */
        }
        meshd_run_substage(&scope, "remesh piece", 0.9 * done, 0.9 * (done + share));
        done += share;
        if (pp.target_vertices < MIN_PIECE_VERTICES) {
            rs->kept++;
            rs->kept_faces += pc->mesh->face_count;
            continue;
        }
        rm r;
        st = remesh_piece(&r, pc->mesh, &pp, run);
        if (st == MESHD_E_TOPOLOGY && ps->count > 1 && pc->mesh->face_count < MIN_PIECE_FACES) {
            /* a handful of faces that will not remesh (two faces back to back: a closed
             * surface without volume) is kept as it is, like a tiny piece */
            meshd_run_clear(run);
            st = MESHD_OK;
            rs->kept++;
            rs->kept_faces += pc->mesh->face_count;
            rm_free(&r);
            continue;
        }
        if (st == MESHD_E_TOPOLOGY && ps->count > 1)
            meshd_run_prefix(run, "piece %zu of %zu (%zu faces, %.0f%% of the area)", i + 1,
                              ps->count, pc->mesh->face_count, 100 * share);
        if (!st) {
            add_counts(sum, &r);
            rs->res[i] = r.res;
            r.res = NULL;
            if (share > best) {
                best = share;
                meshd_free(rs->map);
                rs->map = r.h_map;
                rs->map_resolution = r.R;
                r.h_map = NULL;
            }
        }
        rm_free(&r);
    }
    meshd_run_leave(&scope);
    return st;
}

/* The output: the remeshed pieces, then the kept ones (importance 0 and uv 0 on those). */
static meshd_status assemble(const remeshed *rs, meshd_mesh **out, meshd_run *run)
{
    const meshd_pieces *ps = rs->pieces;
    size_t nv = 0, nf = 0;
    for (size_t pass = 0; pass < 2; pass++)
        for (size_t i = 0; i < ps->count; i++) {
            const meshd_mesh *m = pass == 0 ? rs->res[i] : rs->res[i] ? NULL : ps->items[i].mesh;
            if (m) nv += m->vertex_count, nf += m->face_count;
        }
    meshd_mesh *res = meshd_mesh_create(nv, nf, run);
    double *fi = res ? meshd_mesh_add_field(res, false, "importance", 1, run) : NULL;
    double *fu = fi ? meshd_mesh_add_field(res, false, "uv", 2, run) : NULL;
    if (!fu) {
        meshd_mesh_free(res);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: output mesh");
    }
    size_t v0 = 0, f0 = 0;
    for (size_t pass = 0; pass < 2; pass++)
        for (size_t i = 0; i < ps->count; i++) {
            const meshd_mesh *m = pass == 0 ? rs->res[i] : rs->res[i] ? NULL : ps->items[i].mesh;
            if (!m) continue;
            memcpy(res->positions + 3 * v0, m->positions, 3 * m->vertex_count * sizeof(double));
            for (size_t k = 0; k < 3 * m->face_count; k++) res->faces[3 * f0 + k] = m->faces[k] + (int32_t)v0;
            if (pass == 0) {
                memcpy(fi + v0, meshd_mesh_field(m, false, "importance")->data, m->vertex_count * sizeof(double));
                memcpy(fu + 2 * v0, meshd_mesh_field(m, false, "uv")->data, 2 * m->vertex_count * sizeof(double));
            }
            v0 += m->vertex_count, f0 += m->face_count;
        }
    *out = res;
    return MESHD_OK;
}

/* The importance map as remesh.h promises it, resolution^2 pixels: the largest piece's,
 * which has fewer pixels when there are several pieces, resampled (nearest pixel, counts
 * scaled by the pixel areas so that they stay vertices per pixel). */
static meshd_status importance_at_resolution(remeshed *rs, unsigned R, double **out, meshd_run *run)
{
    unsigned r = rs->map_resolution;
    if (r == R) {
        *out = rs->map;
        rs->map = NULL;
        return MESHD_OK;
    }
    double *map = meshd_malloc_array((size_t)R * R, sizeof *map);
    if (!map) return meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for the importance map");
    double scale = (double)r * r / ((double)R * R);
    for (size_t y = 0; y < R; y++)
        for (size_t x = 0; x < R; x++)
            map[y * R + x] = scale * rs->map[(y * r / R) * r + x * r / R];
    *out = map;
    return MESHD_OK;
}

/* ---- methods isotropic and adaptive: edge remeshing of each piece (isotropic.h) ---- */

/* The pieces' results, one after the other, with the feature field. */
static meshd_status join_pieces(meshd_mesh *const *res, size_t n, meshd_mesh **out, meshd_run *run)
{
    if (n == 1) {
        *out = res[0];
        return MESHD_OK;
    }
    size_t nv = 0, nf = 0;
    for (size_t i = 0; i < n; i++) nv += res[i]->vertex_count, nf += res[i]->face_count;
    meshd_mesh *r = meshd_mesh_create(nv, nf, run);
    double *feat = r ? meshd_mesh_add_field(r, false, "feature", 1, run) : NULL;
    if (!feat) {
        meshd_mesh_free(r);
        return meshd_fail(run, MESHD_E_NOMEM, "remesh: output mesh");
    }
    size_t v0 = 0, f0 = 0;
    for (size_t i = 0; i < n; i++) {
        const meshd_mesh *m = res[i];
        memcpy(r->positions + 3 * v0, m->positions, 3 * m->vertex_count * sizeof(double));
        memcpy(feat + v0, meshd_mesh_field(m, false, "feature")->data, m->vertex_count * sizeof(double));
        for (size_t k = 0; k < 3 * m->face_count; k++) r->faces[3 * f0 + k] = m->faces[k] + (int32_t)v0;
        v0 += m->vertex_count, f0 += m->face_count;
    }
    *out = r;
    return MESHD_OK;
}

static meshd_status remesh_edges(const meshd_mesh *in, const meshd_remesh_params *p, meshd_mesh **out,
                                 meshd_stats *stats, meshd_run *run)
{
    double t0 = meshd_now();
    meshd_run_scope scope = meshd_run_enter(run);
    meshd_pieces *ps = NULL;
    meshd_mesh **res = NULL, *joined = NULL;
    meshd_isotropic_report sum = {0};
    meshd_status st;
    meshd_run_substage(&scope, "topology", 0, 0.02);
    if ((st = meshd_pieces_split(in, NULL, &ps, run))) goto done;
    if (ps->count == 0) {
        st = meshd_fail(run, MESHD_E_TOPOLOGY, "the mesh has no faces");
        goto done;
    }
    double area = 0;
    for (size_t i = 0; i < ps->count; i++) area += ps->items[i].area;
    /* an equilateral mesh of N vertices has 2N triangles of area sqrt(3)/4 L^2 */
    double L = p->target_edge_length > 0 ? p->target_edge_length
                                          : sqrt(2 * area / (sqrt(3.0) * (double)p->target_vertices));
    if (!(L > 0) || !isfinite(L)) {
        st = meshd_fail(run, MESHD_E_TOPOLOGY, "the mesh has no area to remesh");
        goto done;
    }
    meshd_isotropic_options o = {.adaptive = p->method == MESHD_REMESH_ADAPTIVE, .edge_length = L,
                                 .feature_angle_deg = p->feature_angle, .iterations = p->iterations};
    o.tolerance = p->tolerance > 0 ? p->tolerance : L / 50;
    o.min_edge_length = p->min_edge_length > 0 ? p->min_edge_length : L / 5;
    o.max_edge_length = p->max_edge_length > 0 ? p->max_edge_length : L;
    if (o.adaptive && o.min_edge_length > o.max_edge_length) {
        st = meshd_fail_param(run, MESHD_E_PARAM, "min_edge_length",
                              "min_edge_length = %g is over max_edge_length = %g", o.min_edge_length,
                              o.max_edge_length);
        goto done;
    }
    double shortest = o.adaptive ? o.min_edge_length : L;
    double worst = 2 * area / (sqrt(3.0) * shortest * shortest); /* vertices if all were that short */
    if (!o.adaptive && worst > 5e6) {
        st = meshd_fail_param(run, MESHD_E_PARAM, "target_edge_length",
                              "target_edge_length = %g would make about %.3g vertices on this surface, over "
                              "the limit of 5e6", L, worst);
        goto done;
    }
    if (!(res = meshd_calloc(ps->count, sizeof *res))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for %zu pieces", ps->count);
        goto done;
    }
    double done_area = 0;
    size_t kept = 0;
    for (size_t i = 0; i < ps->count; i++) {
        double share = area > 0 ? ps->items[i].area / area : 1.0 / (double)ps->count;
        meshd_run_substage(&scope, "remesh piece", 0.02 + 0.88 * done_area, 0.02 + 0.88 * (done_area + share));
        done_area += share;
        meshd_isotropic_report r;
        const meshd_mesh *pm = ps->items[i].mesh;
        if (pm->face_count < 4) { /* two faces back to back (a closed surface without volume): as it is */
            if (!(res[i] = meshd_mesh_copy(pm, run)) || !meshd_mesh_add_field(res[i], false, "feature", 1, run)) {
                st = meshd_fail(run, MESHD_E_NOMEM, "remesh: out of memory for a piece");
                goto done;
            }
            kept++;
            continue;
        }
        if ((st = meshd_isotropic_remesh(pm, &o, &res[i], &r, run))) goto done;
        sum.splits += r.splits, sum.collapses += r.collapses, sum.flips += r.flips;
        sum.feature_edges += r.feature_edges, sum.corners += r.corners;
    }
    if ((st = join_pieces(res, ps->count, &joined, run))) goto done;
    if (ps->count == 1) res[0] = NULL; /* joined is it */
    if (stats) {
        double t_dist = 0;
        meshd_run_substage(&scope, "distance", 0.9, 1.0);
        if ((st = quality_stats(joined, in, p->measure_distance, stats, &t_dist, run))) goto done;
        meshd_stats_set_str(stats, "method", p->method == MESHD_REMESH_ADAPTIVE ? "adaptive" : "isotropic");
        meshd_stats_set_num(stats, "target_edge_length", L);
        if (o.adaptive) {
            meshd_stats_set_num(stats, "tolerance", o.tolerance);
            meshd_stats_set_num(stats, "min_edge_length", o.min_edge_length);
            meshd_stats_set_num(stats, "max_edge_length", o.max_edge_length);
        }
        meshd_stats_set_num(stats, "iterations", (double)p->iterations);
        meshd_stats_set_num(stats, "splits", (double)sum.splits);
        meshd_stats_set_num(stats, "collapses", (double)sum.collapses);
        meshd_stats_set_num(stats, "edge_flips", (double)sum.flips);
        meshd_stats_set_num(stats, "feature_edges", (double)sum.feature_edges);
        meshd_stats_set_num(stats, "corners", (double)sum.corners);
        meshd_stats_set_num(stats, "pieces", (double)ps->count);
        meshd_stats_set_num(stats, "pieces_kept", (double)kept);
        meshd_pieces_stats(ps, stats);
        meshd_stats_set_num(stats, "time_distance_s", t_dist);
        meshd_stats_set_num(stats, "time_remesh_s", meshd_now() - t0 - t_dist);
    }
    *out = joined;
    joined = NULL;
done:
    meshd_run_leave(&scope);
    if (res)
        for (size_t i = 0; i < ps->count; i++) meshd_mesh_free(res[i]);
    meshd_free(res);
    meshd_mesh_free(joined);
    meshd_pieces_free(ps);
    return st;
}

meshd_status meshd_remesh(const meshd_mesh *in, const meshd_remesh_params *p, meshd_mesh **out,
                          double **importance_map, meshd_stats *stats, meshd_run *run)
{
    meshd_remesh_params defaults;
    if (!p) {
        meshd_remesh_params_init(&defaults);
        p = &defaults;
    }
    meshd_status st = meshd_op_validate(&meshd_op_remesh, p, run);
    if (st) return st;
    if (p->method != MESHD_REMESH_IMPORTANCE) {
        if (importance_map) *importance_map = NULL;
        return remesh_edges(in, p, out, stats, run);
    }
    rm sum = {.p = p, .R = p->resolution, .nv_in = in->vertex_count, .scope = meshd_run_enter(run)};
    remeshed rs = {0};
    meshd_run_substage(&sum.scope, "topology", 0, 0.02);
    if ((st = meshd_pieces_split(in, NULL, &rs.pieces, run))) goto done;
    if (rs.pieces->count == 0) {
        st = meshd_fail(run, MESHD_E_TOPOLOGY, "the mesh has no faces");
        goto done;
    }
    meshd_run_substage(&sum.scope, "remesh", 0.02, 1.0);
    if ((st = remesh_pieces(&rs, &sum, p, run))) goto done;
    if (rs.kept == rs.pieces->count) {
        st = meshd_fail_param(run, MESHD_E_PARAM, "target_vertices",
                              "target_vertices = %zu is too few for this mesh: none of its %zu pieces "
                              "could be remeshed (each needs %d vertices of the budget; a piece of a "
                              "handful of faces that does not remesh is kept as it is)",
                              p->target_vertices, rs.pieces->count, MIN_PIECE_VERTICES);
        goto done;
    }
    if (rs.pieces->count == 1) {
        sum.res = rs.res[0];
        rs.res[0] = NULL;
    } else if ((st = assemble(&rs, &sum.res, run))) {
        goto done;
    }
    if (stats) {
        if ((st = stage_stats(&sum, in, stats, run))) goto done;
        meshd_stats_set_num(stats, "pieces", (double)rs.pieces->count);
        meshd_stats_set_num(stats, "pieces_kept", (double)rs.kept);
        meshd_stats_set_num(stats, "faces_kept", (double)rs.kept_faces);
        meshd_pieces_stats(rs.pieces, stats);
    }
    if (importance_map && (st = importance_at_resolution(&rs, p->resolution, importance_map, run)))
        goto done;
    *out = sum.res;
    sum.res = NULL;
done:
    meshd_run_leave(&sum.scope);
    if (rs.res)
        for (size_t i = 0; i < rs.pieces->count; i++) meshd_mesh_free(rs.res[i]);
    meshd_free(rs.res);
    meshd_free(rs.map);
    meshd_pieces_free(rs.pieces);
    meshd_mesh_free(sum.res);
    return st;
}
