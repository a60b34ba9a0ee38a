#include "algo/geodesic.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "alloc.h"
#include "cache.h"
#include "halfedge.h"
#include "solve/laplacian.h"
#include "solve/sparse.h"
#include "unionfind.h"
#include "vec3.h"

/* ---- the operation table entry ---- */

static const char *const boundary_names[] = {"neumann", "dirichlet", "average", NULL};
static const char *const laplacian_names[] = {"robust", "cotan", NULL};

static const meshd_param_decl geodesic_params[] = {
    {MESHD_PARAM_FIELD(meshd_geodesic_params, sources), MESHD_PARAM_LIST,
     0, 0, 2147483647, NULL,
     "source vertices (0-based indices), e.g. 0,512"},
    {MESHD_PARAM_FIELD(meshd_geodesic_params, source_points), MESHD_PARAM_LIST,
     0, -1e300, 1e300, NULL,
     "source points x,y,z,... (JSON: [[x, y, z], ...]), each snapped to the nearest vertex on a face"},
    {MESHD_PARAM_FIELD(meshd_geodesic_params, time_factor), MESHD_PARAM_NUMBER,
     1, 1e-3, 1e4, NULL,
     "heat time t = time_factor h^2, h the mean edge length (larger: smoother, less accurate)"},
    {MESHD_PARAM_FIELD(meshd_geodesic_params, boundary), MESHD_PARAM_ENUM,
     MESHD_GEODESIC_NEUMANN, 0, 0, boundary_names,
     "boundary condition of the heat flow: neumann, dirichlet, or their average"},
    {MESHD_PARAM_FIELD(meshd_geodesic_params, laplacian), MESHD_PARAM_ENUM,
     MESHD_GEODESIC_ROBUST, 0, 0, laplacian_names,
     "operators on the robust Laplacian's intrinsic Delaunay triangulation, or on the mesh's faces"},
};

static const meshd_field_decl geodesic_fields[] = {
    {"distance", 1, "geodesic distance to the nearest source (0 at sources, -1 where none is reachable)", NULL},
};

static meshd_status check_params(const void *params, meshd_run *run)
{
    const meshd_geodesic_params *p = params;
    if (p->sources.count == 0 && p->source_points.count == 0)
        return meshd_fail_param(run, MESHD_E_PARAM, "sources",
                                "geodesic needs sources (vertex indices) or source_points (x, y, z "
                                "of each point)");
    for (size_t k = 0; k < p->sources.count; k++)
        if (p->sources.values[k] != floor(p->sources.values[k]))
            return meshd_fail_param(run, MESHD_E_PARAM, "sources",
                                    "parameter sources: number %zu = %g is not a vertex index", k + 1,
                                    p->sources.values[k]);
    if (p->source_points.count % 3)
        return meshd_fail_param(run, MESHD_E_PARAM, "source_points",
                                "parameter source_points: %zu numbers are not points (3 per point)",
                                p->source_points.count);
    return MESHD_OK;
}

static meshd_status run_op(const meshd_mesh *in, const void *params, meshd_mesh **out,
                           meshd_stats *stats, meshd_run *run)
{
    return meshd_geodesic(in, params, out, stats, run);
}

const meshd_op meshd_op_geodesic = {
    .name = "geodesic",
    .summary = "geodesic distance from source vertices or points by the heat method (Crane, "
               "Weischedel and Wardetzky 2013) on the robust Laplacian; factors reused per "
               "stored mesh",
    .params = geodesic_params,
    .param_count = sizeof geodesic_params / sizeof geodesic_params[0],
    .params_size = sizeof(meshd_geodesic_params),
    .fields = geodesic_fields,
    .field_count = sizeof geodesic_fields / sizeof geodesic_fields[0],
    .run = run_op,
    .check = check_params,
    .example = "source_points=0,0,0",
};

/* ---- the precomputation: operators and factors, independent of the sources ---- */

typedef struct factors {
    size_t nv;
    meshd_intrinsic tri;
    double *cot;           /* 3 per triangle: at corner k */
    double *area;          /* per triangle */
    int32_t *slot;         /* 3 per triangle: the matrix entry of the side opposite corner k
                            * (-1 for a loop) */
    int32_t *component;    /* per vertex; -1 on no triangle */
    size_t components;
    int32_t *root;         /* per component: its smallest vertex, fixed in the Poisson problem */
    uint8_t *on_boundary;  /* per vertex, when the boundary condition needs it */
    size_t boundary_vertices;
    double mean_edge, t;
    double time_intrinsic, time_operators, time_factorize; /* of the precomputation */
    meshd_sparse *heat;    /* M + t L, Neumann: for a Dirichlet source on the boundary */
    meshd_cholesky *heat_neumann, *heat_dirichlet, *poisson;
    size_t bytes;
} factors;

static void factors_free(void *obj)
{
    factors *f = obj;
    if (!f) return;
    meshd_intrinsic_free(&f->tri);
    meshd_free(f->cot), meshd_free(f->area), meshd_free(f->slot), meshd_free(f->component);
    meshd_free(f->root);
    meshd_free(f->on_boundary);
    meshd_sparse_free(f->heat);
    meshd_cholesky_free(f->heat_neumann), meshd_cholesky_free(f->heat_dirichlet);
    meshd_cholesky_free(f->poisson);
    meshd_free(f);
}

/* Angles' cotangents and areas of the intrinsic triangles. */
static void triangle_geometry(factors *f)
{
    for (size_t T = 0; T < f->tri.count; T++) {
        const double *l = f->tri.len + 3 * T;
        /* corner k faces the side from corner k+1 to k+2: len[(k+1) % 3] */
        for (int k = 0; k < 3; k++)
            f->cot[3 * T + k] = meshd_cot_of_sides(l[(k + 1) % 3], l[(k + 2) % 3], l[k]);
        f->area[T] = meshd_area_of_sides(l[0], l[1], l[2]);
    }
}

/* The upper-triangle pattern of the triangulation's Laplacian (every diagonal entry, each
 * side's pair once) as a compressed-column matrix, and each side's entry in it. */
static meshd_status build_pattern(factors *f, int64_t **colptr_out, int64_t **rowind_out,
                                  size_t *nnz_out, meshd_run *run)
{
    size_t nv = f->nv, nt = f->tri.count;
    int64_t *count = meshd_calloc(nv + 1, sizeof *count);
    int64_t *rows = meshd_malloc_array(3 * nt + nv + 1, sizeof *rows);
    int64_t *colptr = meshd_calloc(nv + 1, sizeof *colptr);
    if (!count || !rows || !colptr) {
        meshd_free(count), meshd_free(rows), meshd_free(colptr);
        return meshd_fail(run, MESHD_E_NOMEM, "geodesic: out of memory for the Laplacian of %zu triangles", nt);
    }
    /* bucket each side by its larger end (the column), then sort and merge each column */
    for (size_t h = 0; h < 3 * nt; h++) {
        int32_t a = f->tri.vert[3 * (h / 3) + (h % 3 + 1) % 3], b = f->tri.vert[3 * (h / 3) + (h % 3 + 2) % 3];
        if (a != b) count[(a > b ? a : b) + 1]++;
    }
    for (size_t v = 0; v < nv; v++) count[v + 1] += count[v] + 1; /* + the diagonal */
    for (size_t v = 0; v < nv; v++) rows[count[v + 1] - 1] = (int64_t)v;
    int64_t *fill = colptr; /* borrowed as the fill position of each column */
    for (size_t v = 0; v < nv; v++) fill[v] = count[v];
    for (size_t h = 0; h < 3 * nt; h++) {
        int32_t a = f->tri.vert[3 * (h / 3) + (h % 3 + 1) % 3], b = f->tri.vert[3 * (h / 3) + (h % 3 + 2) % 3];
        if (a != b) rows[fill[a > b ? a : b]++] = a < b ? a : b;
    }
    size_t nnz = 0;
    for (size_t v = 0; v < nv; v++) {
        int64_t lo = count[v], hi = count[v + 1];
        for (int64_t i = lo + 1; i < hi; i++) { /* insertion sort: a column is short */
            int64_t r = rows[i], j = i;
            for (; j > lo && rows[j - 1] > r; j--) rows[j] = rows[j - 1];
            rows[j] = r;
        }
        colptr[v] = (int64_t)nnz;
        for (int64_t i = lo; i < hi; i++)
            if (i == lo || rows[i] != rows[i - 1]) rows[nnz++] = rows[i];
    }
    colptr[nv] = (int64_t)nnz;
    meshd_free(count);
    /* each side's entry: a binary search in its column */
    for (size_t h = 0; h < 3 * nt; h++) {
        int32_t a = f->tri.vert[3 * (h / 3) + (h % 3 + 1) % 3], b = f->tri.vert[3 * (h / 3) + (h % 3 + 2) % 3];
        if (a == b) {
            f->slot[h] = -1;
            continue;
        }
        int64_t col = a > b ? a : b, row = a < b ? a : b, lo = colptr[col], hi = colptr[col + 1] - 1;
        while (lo < hi) {
            int64_t mid = (lo + hi) / 2;
            if (rows[mid] < row) lo = mid + 1; else hi = mid;
        }
        f->slot[h] = (int32_t)lo;
    }
    *colptr_out = colptr, *rowind_out = rows, *nnz_out = nnz;
    return MESHD_OK;
}

/* A symmetric matrix of the pattern with the given values (copied). */
static meshd_status pattern_matrix(size_t nv, const int64_t *colptr, const int64_t *rowind, size_t nnz,
                                   const double *values, meshd_sparse **out, meshd_run *run)
{
    meshd_csc csc;
    meshd_status st = meshd_sparse_create_csc(nv, nv, nnz, true, out, &csc, run);
    if (st) return st;
    memcpy(csc.colptr, colptr, (nv + 1) * sizeof *colptr);
    memcpy(csc.rowind, rowind, nnz * sizeof *rowind);
    memcpy(csc.values, values, nnz * sizeof *values);
    return MESHD_OK;
}

/* Rows and columns of the vertices fixed[] made those of the identity (values zero, the
 * pattern kept, so one analysis serves every matrix). */
static void fix_rows(size_t nv, const int64_t *colptr, const int64_t *rowind, double *values,
                     const uint8_t *fixed)
{
    for (size_t c = 0; c < nv; c++)
        for (int64_t k = colptr[c]; k < colptr[c + 1]; k++) {
            size_t r = (size_t)rowind[k];
            if (fixed[r] || fixed[c]) values[k] = r == c ? 1 : 0;
        }
}

/* The matrix of the pattern with these values factorized, into a copy of the analysis. */
static meshd_status factorize(const meshd_cholesky *analysis, size_t nv, const int64_t *colptr,
                              const int64_t *rowind, size_t nnz, const double *values,
                              meshd_cholesky **out, meshd_run *run)
{
    meshd_sparse *a = NULL;
    meshd_cholesky *ch = NULL;
    meshd_status st = pattern_matrix(nv, colptr, rowind, nnz, values, &a, run);
    if (!st) st = meshd_cholesky_copy(analysis, &ch, run);
    if (!st) st = meshd_cholesky_factorize(ch, a, run);
    meshd_sparse_free(a);
    if (st) {
        meshd_cholesky_free(ch);
        return st;
    }
    *out = ch;
    return MESHD_OK;
}

static meshd_status precompute(const meshd_mesh *m, const meshd_geodesic_params *p, factors **out,
                               meshd_run *run)
{
    size_t nv = m->vertex_count;
    factors *f = meshd_calloc(1, sizeof *f);
    int64_t *colptr = NULL, *rowind = NULL;
    double *lap = NULL, *val = NULL, *mass = NULL;
    uint8_t *fixed = NULL;
    int32_t *parent = NULL;
    meshd_cholesky *analysis = NULL;
    meshd_status st = MESHD_OK;
    if (!f) return meshd_fail(run, MESHD_E_NOMEM, "geodesic: out of memory");
    f->nv = nv;
    double t0 = meshd_now();
    meshd_run_stage(run, "laplacian", 0, 0.3);
    if ((st = meshd_intrinsic_build(m, NULL, p->laplacian == MESHD_GEODESIC_ROBUST, &f->tri, run)))
        goto done;
    size_t nt = f->tri.count, nnz = 0;
    double t1 = meshd_now();
    f->cot = meshd_malloc_array(3 * nt, sizeof *f->cot);
    f->area = meshd_malloc_array(nt, sizeof *f->area);
    f->slot = meshd_malloc_array(3 * nt, sizeof *f->slot);
    f->component = meshd_malloc_array(nv, sizeof *f->component);
    mass = meshd_calloc(nv, sizeof *mass);
    fixed = meshd_calloc(nv, 1);
    parent = meshd_malloc_array(nv, sizeof *parent);
    if (!f->cot || !f->area || !f->slot || !f->component || !mass || !fixed || !parent) {
        st = meshd_fail(run, MESHD_E_NOMEM, "geodesic: out of memory for %zu vertices", nv);
        goto done;
    }
    triangle_geometry(f);
    if ((st = build_pattern(f, &colptr, &rowind, &nnz, run))) goto done;
    lap = meshd_calloc(nnz, sizeof *lap);
    val = meshd_malloc_array(nnz, sizeof *val);
    if (!lap || !val) {
        st = meshd_fail(run, MESHD_E_NOMEM, "geodesic: out of memory for %zu matrix entries", nnz);
        goto done;
    }
    /* L (positive semidefinite): -w off the diagonal, the row sums on it; the lumped masses */
    double w = f->tri.weight;
    for (size_t T = 0; T < nt; T++) {
        const int32_t *v = f->tri.vert + 3 * T;
        for (int k = 0; k < 3; k++) {
            mass[v[k]] += w * f->area[T] / 3;
            int32_t s = f->slot[3 * T + k];
            if (s < 0) continue;
            double c = 0.5 * w * f->cot[3 * T + k];
            int32_t a = v[(k + 1) % 3], b = v[(k + 2) % 3];
            lap[s] -= c;
            lap[colptr[a + 1] - 1] += c, lap[colptr[b + 1] - 1] += c;
        }
    }
    /* components over the edges of positive weight: the Poisson problem's null space */
    double wsum = 0;
    size_t wn = 0;
    for (size_t c = 0; c < nv; c++)
        for (int64_t k = colptr[c]; k < colptr[c + 1] - 1; k++)
            if (-lap[k] > 0) wsum += -lap[k], wn++;
    double wmin = 1e-10 * (wn ? wsum / (double)wn : 1);
    for (size_t v = 0; v < nv; v++) parent[v] = (int32_t)v;
    for (size_t c = 0; c < nv; c++)
        for (int64_t k = colptr[c]; k < colptr[c + 1] - 1; k++)
            if (-lap[k] > wmin) meshd_uf_union(parent, (int32_t)rowind[k], (int32_t)c);
    for (size_t v = 0; v < nv; v++) f->component[v] = -1;
    for (size_t v = 0; v < nv; v++) {
        if (!(mass[v] > 0)) continue; /* on no triangle */
        int32_t r = meshd_uf_find(parent, (int32_t)v);
        if (f->component[r] < 0) f->component[r] = (int32_t)f->components++;
        f->component[v] = f->component[r];
    }
    if (!(f->root = meshd_malloc_array(f->components + 1, sizeof *f->root))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "geodesic: out of memory");
        goto done;
    }
    for (size_t v = 0; v < nv; v++)
        if (f->component[v] >= 0 && meshd_uf_find(parent, (int32_t)v) == (int32_t)v)
            f->root[f->component[v]] = (int32_t)v;
    f->mean_edge = meshd_mesh_mean_edge_length(m);
    f->t = p->time_factor * f->mean_edge * f->mean_edge;
    if (p->boundary != MESHD_GEODESIC_NEUMANN) {
        meshd_halfedge *he = NULL;
        if ((st = meshd_halfedge_build(m, &he, run))) goto done;
        if (!(f->on_boundary = meshd_calloc(nv, 1))) {
            meshd_halfedge_free(he);
            st = meshd_fail(run, MESHD_E_NOMEM, "geodesic: out of memory");
            goto done;
        }
        for (size_t e = 0; e < he->edge_count; e++)
            if (he->edge_faces[e] == 1)
                f->on_boundary[he->edge_vertices[2 * e]] = f->on_boundary[he->edge_vertices[2 * e + 1]] = 1;
        meshd_halfedge_free(he);
        for (size_t v = 0; v < nv; v++) f->boundary_vertices += f->on_boundary[v];
    }

    double t2 = meshd_now();
    meshd_run_stage(run, "factorize", 0.3, 0.8);
    /* the heat matrix M + t L; a vertex on no triangle gets the identity's row */
    for (size_t v = 0; v < nv; v++) fixed[v] = !(mass[v] > 0);
    for (size_t k = 0; k < nnz; k++) val[k] = f->t * lap[k];
    for (size_t v = 0; v < nv; v++) val[colptr[v + 1] - 1] += mass[v];
    fix_rows(nv, colptr, rowind, val, fixed);
    {
        /* the heat matrix is analyzed and factorized as it is, and kept where the
         * Dirichlet condition needs it */
        meshd_sparse *a = NULL;
        if ((st = pattern_matrix(nv, colptr, rowind, nnz, val, &a, run))) goto done;
        if (!(st = meshd_cholesky_analyze(a, &analysis, run)) &&
            !(st = meshd_cholesky_copy(analysis, &f->heat_neumann, run)))
            st = meshd_cholesky_factorize(f->heat_neumann, a, run);
        if (!st && f->on_boundary) f->heat = a;
        else meshd_sparse_free(a);
        if (st) goto done;
    }
    if (f->on_boundary) {
        for (size_t v = 0; v < nv; v++) fixed[v] = !(mass[v] > 0) || f->on_boundary[v];
        fix_rows(nv, colptr, rowind, val, fixed);
        if ((st = factorize(analysis, nv, colptr, rowind, nnz, val, &f->heat_dirichlet, run))) goto done;
    }
    /* the Poisson matrix L with the smallest vertex of each component fixed */
    memcpy(val, lap, nnz * sizeof *val);
    for (size_t v = 0; v < nv; v++) fixed[v] = !(mass[v] > 0);
    for (size_t c = 0; c < f->components; c++) fixed[f->root[c]] = 1;
    fix_rows(nv, colptr, rowind, val, fixed);
    if ((st = factorize(analysis, nv, colptr, rowind, nnz, val, &f->poisson, run))) goto done;

    f->time_intrinsic = t1 - t0, f->time_operators = t2 - t1, f->time_factorize = meshd_now() - t2;
    f->bytes = sizeof *f + nt * (3 * sizeof(int32_t) + 3 * sizeof(double)) /* tri */
               + nt * (3 * sizeof(double) + sizeof(double) + 3 * sizeof(int32_t)) + nv * (sizeof(int32_t) + 1)
               + meshd_cholesky_bytes(f->heat_neumann) + meshd_cholesky_bytes(f->poisson)
               + (f->heat_dirichlet ? meshd_cholesky_bytes(f->heat_dirichlet) : 0)
               + (f->heat ? nnz * (sizeof(double) + sizeof(int64_t)) : 0);
done:
    meshd_cholesky_free(analysis);
    meshd_free(colptr), meshd_free(rowind), meshd_free(lap), meshd_free(val), meshd_free(mass);
    meshd_free(fixed), meshd_free(parent);
    if (st) {
        factors_free(f);
        return st;
    }
    *out = f;
    return MESHD_OK;
}

/* ---- one query ---- */

/* The sources as vertex indices (in order, duplicates kept: harmless), checked. */
static meshd_status gather_sources(const meshd_mesh *m, const factors *f, const meshd_geodesic_params *p,
                                   int32_t *src, double *snap_max, meshd_run *run)
{
    size_t n = 0;
    for (size_t k = 0; k < p->sources.count; k++) {
        double v = p->sources.values[k];
        if (!(v < (double)m->vertex_count))
            return meshd_fail_param(run, MESHD_E_PARAM, "sources",
                                    "parameter sources: vertex %.0f is out of range (the mesh has %zu "
                                    "vertices, 0..%zu)",
                                    v, m->vertex_count, m->vertex_count - 1);
        if (f->component[(size_t)v] < 0)
            return meshd_fail_param(run, MESHD_E_PARAM, "sources",
                                    "parameter sources: vertex %.0f is on no face", v);
        src[n++] = (int32_t)v;
    }
    *snap_max = 0;
    for (size_t k = 0; k + 2 < p->source_points.count; k += 3) {
        const double *q = p->source_points.values + k;
        double best = INFINITY;
        int32_t bv = -1;
        for (size_t v = 0; v < m->vertex_count; v++) {
            if (f->component[v] < 0) continue;
            double d[3];
            meshd_sub3(d, m->positions + 3 * v, q);
            double d2 = meshd_dot3(d, d);
            if (d2 < best) best = d2, bv = (int32_t)v;
        }
        src[n++] = bv;
        *snap_max = fmax(*snap_max, sqrt(best));
    }
    return MESHD_OK;
}

/* X = -grad u / |grad u| on each triangle, and its divergence at the vertices into div. */
static void divergence(const factors *f, const double *u, double *div)
{
    memset(div, 0, f->nv * sizeof *div);
    double w = f->tri.weight;
    for (size_t T = 0; T < f->tri.count; T++) {
        if (!(f->area[T] > 0)) continue;
        const int32_t *v = f->tri.vert + 3 * T;
        const double *l = f->tri.len + 3 * T;
        /* the triangle in the plane: corner 0 at the origin, corner 1 on the x axis */
        double x2 = (l[0] * l[0] + l[2] * l[2] - l[1] * l[1]) / (2 * l[0]);
        double y2 = sqrt(fmax(l[2] * l[2] - x2 * x2, 0));
        double P[3][2] = {{0, 0}, {l[0], 0}, {x2, y2}};
        /* grad u = 1/(2A) sum_k u_k rot90(e_k), e_k the side facing corner k, counterclockwise */
        double g[2] = {0, 0};
        for (int k = 0; k < 3; k++) {
            const double *a = P[(k + 1) % 3], *b = P[(k + 2) % 3];
            double e[2] = {b[0] - a[0], b[1] - a[1]};
            g[0] += u[v[k]] * -e[1], g[1] += u[v[k]] * e[0];
        }
        double gl = sqrt(g[0] * g[0] + g[1] * g[1]);
        if (!(gl > 0)) continue;
        double X[2] = {-g[0] / gl, -g[1] / gl};
        /* div at corner k: 1/2 (cot at k+2 (e_{k,k+1} . X) + cot at k+1 (e_{k,k+2} . X)) */
        for (int k = 0; k < 3; k++) {
            const double *o = P[k], *a = P[(k + 1) % 3], *b = P[(k + 2) % 3];
            double ea = (a[0] - o[0]) * X[0] + (a[1] - o[1]) * X[1];
            double eb = (b[0] - o[0]) * X[0] + (b[1] - o[1]) * X[1];
            div[v[k]] += 0.5 * w * (f->cot[3 * T + (k + 2) % 3] * ea + f->cot[3 * T + (k + 1) % 3] * eb);
        }
    }
}

/* The distance from src[0..nsrc) into dist (-1 where unreachable). */
static meshd_status query(const factors *f, meshd_geodesic_boundary mode, const int32_t *src,
                          size_t nsrc, double *dist, double times[2], meshd_run *run)
{
    size_t nv = f->nv, nc = f->components;
    double *u = meshd_calloc(nv, sizeof *u), *b = meshd_calloc(nv, sizeof *b);
    double *ud = NULL, *y = NULL;
    double *shift = meshd_calloc(nc + 1, sizeof *shift);
    size_t *nshift = meshd_calloc(nc + 1, sizeof *nshift);
    meshd_status st = MESHD_OK;
    if (!u || !b || !shift || !nshift) {
        st = meshd_fail(run, MESHD_E_NOMEM, "geodesic: out of memory for %zu vertices", nv);
        goto done;
    }
    double t0 = meshd_now();
    meshd_run_stage(run, "heat", 0.8, 0.9);
    for (size_t k = 0; k < nsrc; k++) b[src[k]] = 1;
    if ((st = meshd_cholesky_solve(f->heat_neumann, b, 1, u, run))) goto done;
    if (mode != MESHD_GEODESIC_NEUMANN) {
        /* u = 0 on the boundary, but a source there keeps its Neumann heat: those fixed
         * values g move to the right-hand side, b - A g */
        ud = meshd_calloc(nv, sizeof *ud);
        y = meshd_calloc(nv, sizeof *y);
        if (!ud || !y) {
            st = meshd_fail(run, MESHD_E_NOMEM, "geodesic: out of memory for %zu vertices", nv);
            goto done;
        }
        bool fixed_source = false;
        for (size_t k = 0; k < nsrc; k++)
            if (f->on_boundary[src[k]]) ud[src[k]] = u[src[k]], fixed_source = true;
        if (fixed_source && (st = meshd_sparse_multiply(f->heat, false, ud, 1, y, run))) goto done;
        for (size_t v = 0; v < nv; v++) b[v] = f->on_boundary[v] ? ud[v] : b[v] - y[v];
        if ((st = meshd_cholesky_solve(f->heat_dirichlet, b, 1, ud, run))) goto done;
        for (size_t v = 0; v < nv; v++) u[v] = mode == MESHD_GEODESIC_DIRICHLET ? ud[v] : 0.5 * (u[v] + ud[v]);
    }
    double t1 = meshd_now();
    meshd_run_stage(run, "poisson", 0.9, 1);
    divergence(f, u, b);
    for (size_t v = 0; v < nv; v++) b[v] = -b[v];
    /* the fixed vertices (each component's root, a vertex on no face) stay at 0 */
    for (size_t v = 0; v < nv; v++)
        if (f->component[v] < 0) b[v] = 0;
    for (size_t c = 0; c < nc; c++) b[f->root[c]] = 0;
    if ((st = meshd_cholesky_solve(f->poisson, b, 1, dist, run))) goto done;
    /* each component shifted so that its sources are at 0 on average */
    for (size_t k = 0; k < nsrc; k++) {
        int32_t c = f->component[src[k]];
        shift[c] += dist[src[k]], nshift[c]++;
    }
    for (size_t v = 0; v < nv; v++) {
        int32_t c = f->component[v];
        dist[v] = c < 0 || !nshift[c] ? -1 : fmax(dist[v] - shift[c] / (double)nshift[c], 0);
    }
    for (size_t k = 0; k < nsrc; k++) dist[src[k]] = 0;
    times[0] = t1 - t0, times[1] = meshd_now() - t1;
done:
    meshd_free(u), meshd_free(b), meshd_free(ud), meshd_free(y), meshd_free(shift), meshd_free(nshift);
    return st;
}

/* The cache key of the factors: the input's key and what they depend on. */
static void factors_key(char *buf, size_t n, const char *input, const meshd_geodesic_params *p)
{
    snprintf(buf, n, "%s|geodesic|%s|%.17g|%s", input, laplacian_names[p->laplacian], p->time_factor,
             boundary_names[p->boundary]);
}

meshd_status meshd_geodesic(const meshd_mesh *in, const meshd_geodesic_params *p,
                            meshd_mesh **out, meshd_stats *stats, meshd_run *run)
{
    meshd_geodesic_params defaults;
    if (!p) {
        meshd_geodesic_params_init(&defaults);
        p = &defaults;
    }
    meshd_status st = meshd_op_validate(&meshd_op_geodesic, p, run);
    if (st) return st;
    if ((st = meshd_mesh_validate(in, run))) return st;
    double t0 = meshd_now();
    char key[512] = "";
    meshd_cache *cache = run ? run->cache : NULL;
    if (cache && run->cache_key) factors_key(key, sizeof key, run->cache_key, p);
    factors *f = key[0] ? meshd_cache_take(cache, key) : NULL;
    bool reused = f && f->nv == in->vertex_count;
    if (f && !reused) { /* not this mesh's: a key was reused for another input */
        factors_free(f);
        f = NULL;
    }
    meshd_mesh *res = NULL;
    int32_t *src = NULL;
    if (!f && (st = precompute(in, p, &f, run))) return st;
    double t_pre = meshd_now() - t0, times[2] = {0, 0}, snap = 0;
    size_t nsrc = p->sources.count + p->source_points.count / 3;
    if (!(src = meshd_malloc_array(nsrc, sizeof *src))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "geodesic: out of memory");
        goto done;
    }
    if ((st = gather_sources(in, f, p, src, &snap, run))) goto done;
    if (!(res = meshd_mesh_copy(in, run))) {
        st = MESHD_E_NOMEM;
        goto done;
    }
    double *dist = meshd_mesh_add_field(res, false, "distance", 1, run);
    if (!dist) {
        st = MESHD_E_NOMEM;
        goto done;
    }
    if ((st = query(f, p->boundary, src, nsrc, dist, times, run))) goto done;
    if (stats) {
        size_t unreachable = 0, reached = 0;
        double dmax = 0;
        uint8_t *seen = meshd_calloc(f->components + 1, 1);
        for (size_t v = 0; v < in->vertex_count; v++) {
            if (dist[v] < 0) unreachable++;
            dmax = fmax(dmax, dist[v]);
        }
        for (size_t k = 0; seen && k < nsrc; k++) {
            reached += !seen[f->component[src[k]]];
            seen[f->component[src[k]]] = 1;
        }
        meshd_free(seen);
        meshd_stats_set_str(stats, "laplacian", laplacian_names[p->laplacian]);
        meshd_stats_set_str(stats, "boundary", boundary_names[p->boundary]);
        meshd_stats_set_num(stats, "sources", (double)nsrc);
        if (p->source_points.count) meshd_stats_set_num(stats, "source_snap_max_distance", snap);
        meshd_stats_set_num(stats, "components", (double)f->components);
        meshd_stats_set_num(stats, "components_reached", (double)reached);
        meshd_stats_set_num(stats, "unreachable_vertices", (double)unreachable);
        meshd_stats_set_num(stats, "max_distance", dmax);
        meshd_stats_set_num(stats, "mean_edge_length", f->mean_edge);
        meshd_stats_set_num(stats, "t", f->t);
        if (p->laplacian == MESHD_GEODESIC_ROBUST)
            meshd_stats_set_num(stats, "intrinsic_flips", (double)f->tri.flips);
        if (p->boundary != MESHD_GEODESIC_NEUMANN)
            meshd_stats_set_num(stats, "boundary_vertices", (double)f->boundary_vertices);
        meshd_stats_set_num(stats, "factor_reused", reused);
        meshd_stats_set_num(stats, "factor_nnz", (double)(meshd_cholesky_factor_nnz(f->heat_neumann) +
                                                          meshd_cholesky_factor_nnz(f->poisson)));
        meshd_stats_set_num(stats, "factor_bytes", (double)f->bytes);
        /* one analysis, so every factorization has the same count */
        meshd_stats_set_num(stats, "factor_flops",
                            (f->heat_dirichlet ? 3 : 2) * meshd_cholesky_flops(f->poisson));
        meshd_stats_set_num(stats, reused ? "time_lookup_s" : "time_precompute_s", t_pre);
        if (!reused) {
            meshd_stats_set_num(stats, "time_intrinsic_s", f->time_intrinsic);
            meshd_stats_set_num(stats, "time_operators_s", f->time_operators);
            meshd_stats_set_num(stats, "time_factorize_s", f->time_factorize);
        }
        meshd_stats_set_num(stats, "time_heat_s", times[0]);
        meshd_stats_set_num(stats, "time_poisson_s", times[1]);
    }
done:
    meshd_free(src);
    if (key[0] && f) meshd_cache_put(cache, key, f, f->bytes, factors_free);
    else factors_free(f);
    if (st) {
        meshd_mesh_free(res);
        return st;
    }
    *out = res;
    return MESHD_OK;
}
