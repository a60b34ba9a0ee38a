#include "algo/curvature.h"

#include <math.h>
#include <string.h>

#include "alloc.h"
#include "halfedge.h"
#include "solve/laplacian.h"
#include "vec3.h"

/* A neighbourhood larger than this (a vertex of huge valence) is cut at this many points,
 * taken ring by ring; the fit needs a dozen. */
#define MAX_FIT_POINTS 384

static const char *const method_names[] = {"cotan", "fit", NULL};
static const char *const weight_names[] = {"cotan", "robust", NULL};

static const meshd_param_decl curvature_params[] = {
    {MESHD_PARAM_FIELD(meshd_curvature_params, method), MESHD_PARAM_ENUM,
     MESHD_CURVATURE_FIT, 0, 0, method_names,
     "cotan: Meyer et al. 2002 discrete operators; fit: cubic jet fit, accurate on irregular "
     "triangulations such as scans"},
    {MESHD_PARAM_FIELD(meshd_curvature_params, fit_rings), MESHD_PARAM_INT, 2, 1, 4, NULL,
     "neighbourhood of the jet fit in rings of neighbours (grown until it holds enough "
     "points to fit)"},
    {MESHD_PARAM_FIELD(meshd_curvature_params, weights), MESHD_PARAM_ENUM,
     MESHD_CURVATURE_WEIGHTS_COTAN, 0, 0, weight_names,
     "method=cotan: the Laplacian whose mean curvature normal gives H: cotan (Meyer et al.) "
     "or robust (Sharp and Crane 2020: intrinsic Delaunay, mollified; the same on Delaunay "
     "meshes, closer on irregular ones)"},
};

static const meshd_field_decl curvature_fields[] = {
    {"normal", 3, "angle-weighted unit vertex normal, outward on oriented closed meshes", NULL},
    {"vertex_area", 1, "mixed Voronoi area (Meyer et al. 2002); the areas sum to the surface area", NULL},
    {"mean_curvature", 1, "H = (k_min + k_max)/2, positive on a sphere (1/r)", NULL},
    {"gaussian_curvature", 1, "K = k_min k_max; angle defect / area for method cotan", NULL},
    {"k_min", 1, "smaller principal curvature", NULL},
    {"k_max", 1, "larger principal curvature", NULL},
    {"dir_min", 3, "unit principal direction of k_min (sign arbitrary)", NULL},
    {"dir_max", 3, "unit principal direction of k_max, normal x dir_min", NULL},
    {"is_boundary", 1, "1 on a boundary vertex (an edge with one face), else 0", NULL},
};

static meshd_status run_op(const meshd_mesh *in, const void *params, meshd_mesh **out,
                           meshd_stats *stats, meshd_run *run)
{
    return meshd_curvature(in, params, out, stats, run);
}

const meshd_op meshd_op_curvature = {
    .name = "curvature",
    .summary = "normals, vertex areas, mean, Gaussian and principal curvatures and directions",
    .params = curvature_params,
    .param_count = sizeof curvature_params / sizeof curvature_params[0],
    .params_size = sizeof(meshd_curvature_params),
    .fields = curvature_fields,
    .field_count = sizeof curvature_fields / sizeof curvature_fields[0],
    .run = run_op,
};

/* ---- small dense algebra ---- */

/* An orthonormal tangent frame (t1, t2) of the unit normal n. */
static void tangent_frame(const double *n, double *t1, double *t2)
{
    double a[3] = {1, 0, 0};
    if (fabs(n[0]) > 0.6) a[0] = 0, a[1] = 1;
    double d = meshd_dot3(a, n);
    for (int k = 0; k < 3; k++) t1[k] = a[k] - d * n[k];
    meshd_normalize3(t1);
    meshd_cross3(t2, n, t1);
}

/* Solve the n x n symmetric positive definite system A c = b in place (Cholesky).
 * Returns -1 when a pivot is not clearly positive (the points do not determine the fit). */
static int solve_spd(double A[9][9], double *b, int n)
{
    double maxdiag = 0;
    for (int i = 0; i < n; i++) maxdiag = fmax(maxdiag, A[i][i]);
    if (!(maxdiag > 0)) return -1;
    for (int j = 0; j < n; j++) {
        double d = A[j][j];
        for (int k = 0; k < j; k++) d -= A[j][k] * A[j][k];
        if (!(d > 1e-11 * maxdiag)) return -1;
        d = sqrt(d);
        A[j][j] = d;
        for (int i = j + 1; i < n; i++) {
            double s = A[i][j];
            for (int k = 0; k < j; k++) s -= A[i][k] * A[j][k];
            A[i][j] = s / d;
        }
    }
    for (int i = 0; i < n; i++) { /* L y = b */
        double s = b[i];
        for (int k = 0; k < i; k++) s -= A[i][k] * b[k];
        b[i] = s / A[i][i];
    }
    for (int i = n - 1; i >= 0; i--) { /* L^T c = y */
        double s = b[i];
        for (int k = i + 1; k < n; k++) s -= A[k][i] * b[k];
        b[i] = s / A[i][i];
    }
    return 0;
}

/* ---- the fit ---- */

typedef struct shape {
    double H, K, kmin, kmax;
    double dmin[3];
} shape;

/* Curvatures and the k_min direction of the surface z = f(x, y) at the origin of the frame
 * (t1, t2, w), w pointing inward, from f's first and second derivatives. */
static void shape_from_derivatives(double fx, double fy, double fxx, double fxy, double fyy,
                                   const double *t1, const double *t2, const double *w,
                                   shape *s)
{
    double E = 1 + fx * fx, F = fx * fy, G = 1 + fy * fy;
    double W2 = 1 + fx * fx + fy * fy, W = sqrt(W2);
    double L = fxx / W, M = fxy / W, N = fyy / W;
    /* shape operator I^-1 II in the basis x_u = t1 + fx w, x_v = t2 + fy w */
    double S00 = (G * L - F * M) / W2, S01 = (G * M - F * N) / W2;
    double S10 = (E * M - F * L) / W2, S11 = (E * N - F * M) / W2;
    double H = 0.5 * (S00 + S11), K = S00 * S11 - S01 * S10;
    double disc = sqrt(fmax(H * H - K, 0));
    s->H = H;
    s->K = K;
    s->kmin = H - disc;
    s->kmax = H + disc;
    /* null vector of S - kmin I from the larger of its two rows */
    double a0 = S01, a1 = s->kmin - S00, b0 = s->kmin - S11, b1 = S10;
    double v0 = a0, v1 = a1;
    if (b0 * b0 + b1 * b1 > a0 * a0 + a1 * a1) v0 = b0, v1 = b1;
    if (!(v0 * v0 + v1 * v1 > 1e-24 * (H * H + 1e-300))) v0 = 1, v1 = 0; /* umbilic */
    for (int k = 0; k < 3; k++) s->dmin[k] = v0 * (t1[k] + fx * w[k]) + v1 * (t2[k] + fy * w[k]);
}

/* Least-squares fit of a height function over the frame (t1, t2, w) at x[c] to the points
 * nb[0..count) with nterms basis functions: 9 (cubic jet), 5 (quadric jet) or 3 (quadric
 * through the origin with zero gradient). Returns -1 when the points do not determine it. */
static int fit_jet(const double *x, int32_t c, const int32_t *nb, size_t count, int nterms,
                   const double *t1, const double *t2, const double *w, shape *s)
{
    const double *o = x + 3 * c;
    double h = 0;
    for (size_t i = 0; i < count; i++) {
        const double *q = x + 3 * nb[i];
        double d[3] = {q[0] - o[0], q[1] - o[1], q[2] - o[2]};
        h += sqrt(meshd_dot3(d, d));
    }
    if (!(h > 0)) return -1;
    h /= (double)count;
    double A[9][9] = {{0}}, b[9] = {0};
    for (size_t i = 0; i < count; i++) {
        const double *q = x + 3 * nb[i];
        double d[3] = {(q[0] - o[0]) / h, (q[1] - o[1]) / h, (q[2] - o[2]) / h};
        double X = meshd_dot3(d, t1), Y = meshd_dot3(d, t2), Z = meshd_dot3(d, w);
        double r[9];
        if (nterms == 3) {
            r[0] = X * X, r[1] = X * Y, r[2] = Y * Y;
        } else {
            r[0] = X, r[1] = Y, r[2] = X * X, r[3] = X * Y, r[4] = Y * Y;
            if (nterms == 9)
                r[5] = X * X * X, r[6] = X * X * Y, r[7] = X * Y * Y, r[8] = Y * Y * Y;
        }
        for (int j = 0; j < nterms; j++) {
            b[j] += r[j] * Z;
            for (int k = 0; k <= j; k++) A[j][k] += r[j] * r[k];
        }
    }
    for (int j = 0; j < nterms; j++)
        for (int k = j + 1; k < nterms; k++) A[j][k] = A[k][j];
    if (solve_spd(A, b, nterms)) return -1;
    if (nterms == 3)
        shape_from_derivatives(0, 0, 2 * b[0] / h, b[1] / h, 2 * b[2] / h, t1, t2, w, s);
    else
        shape_from_derivatives(b[0], b[1], 2 * b[2] / h, b[3] / h, 2 * b[4] / h, t1, t2, w, s);
    return isfinite(s->H) && isfinite(s->K) ? 0 : -1;
}

/* The vertices within `rings` rings of v (v excluded), ring by ring, at most
 * MAX_FIT_POINTS. stamp[u] == v + 1 marks u as taken for this v. */
static size_t gather_rings(const meshd_adjacency *adj, int32_t v, unsigned rings,
                           int32_t *stamp, int32_t *nb)
{
    size_t count = 0, ring_begin = 0;
    stamp[v] = v + 1;
    /* ring 1 */
    for (uint32_t e = adj->start[v]; e < adj->start[v + 1] && count < MAX_FIT_POINTS; e++) {
        int32_t u = adj->neighbor[e];
        if (stamp[u] != v + 1) stamp[u] = v + 1, nb[count++] = u;
    }
    for (unsigned r = 1; r < rings; r++) {
        size_t ring_end = count;
        for (size_t i = ring_begin; i < ring_end; i++) {
            int32_t a = nb[i];
            for (uint32_t e = adj->start[a]; e < adj->start[a + 1]; e++) {
                int32_t u = adj->neighbor[e];
                if (stamp[u] == v + 1) continue;
                if (count == MAX_FIT_POINTS) return count;
                stamp[u] = v + 1;
                nb[count++] = u;
            }
        }
        ring_begin = ring_end;
    }
    return count;
}

/* The jet fit at v: rings as asked, grown (up to 2 more) until the cubic has enough
 * points; lower degrees when it still cannot be fitted. */
static int fit_vertex(const meshd_mesh *m, const meshd_adjacency *adj, int32_t v,
                      unsigned rings, int32_t *stamp, int32_t *nb, const double *t1,
                      const double *t2, const double *w, shape *s)
{
    size_t count = gather_rings(adj, v, rings, stamp, nb);
    for (unsigned extra = 1; count < 16 && extra <= 2; extra++) {
        /* marks are per v: clear them by re-marking under another id is not possible,
         * so gather again from scratch with a fresh mark (v + 1 stays; reset the list) */
        for (size_t i = 0; i < count; i++) stamp[nb[i]] = -1;
        stamp[v] = -1;
        count = gather_rings(adj, v, rings + extra, stamp, nb);
    }
    if (count >= 12 && fit_jet(m->positions, v, nb, count, 9, t1, t2, w, s) == 0) return 0;
    if (count >= 6 && fit_jet(m->positions, v, nb, count, 5, t1, t2, w, s) == 0) return 1;
    if (count >= 3 && fit_jet(m->positions, v, nb, count, 3, t1, t2, w, s) == 0) return 1;
    return -1;
}

/* ---- the operation ---- */

typedef struct field_range {
    const char *name;
    const double *data;
} field_range;

static void add_stats(meshd_stats *stats, const meshd_mesh *m, const field_range *fr, size_t nfr)
{
    char key[96];
    for (size_t i = 0; i < nfr; i++) {
        double lo = INFINITY, hi = -INFINITY, sum = 0;
        for (size_t v = 0; v < m->vertex_count; v++) {
            double x = fr[i].data[v];
            lo = fmin(lo, x), hi = fmax(hi, x), sum += x;
        }
        snprintf(key, sizeof key, "%s_min", fr[i].name);
        meshd_stats_set_num(stats, key, lo);
        snprintf(key, sizeof key, "%s_mean", fr[i].name);
        meshd_stats_set_num(stats, key, sum / (double)m->vertex_count);
        snprintf(key, sizeof key, "%s_max", fr[i].name);
        meshd_stats_set_num(stats, key, hi);
    }
}

/* A_i Δx_i of the robust Laplacian (solve/laplacian.h) into lap (3 per vertex), replacing
 * the cotan one: the mean curvature normal of the intrinsic Delaunay triangulation. */
static meshd_status robust_laplace(const meshd_mesh *m, double *lap, size_t *flips, meshd_run *run)
{
    meshd_laplacian_edges e = {0};
    meshd_status st = meshd_laplacian_robust(m, NULL, &e, run);
    if (st) return st;
    memset(lap, 0, 3 * m->vertex_count * sizeof(double));
    for (size_t k = 0; k < e.count; k++)
        for (int d = 0; d < 3; d++) {
            double diff = e.w[k] * (m->positions[3 * (size_t)e.j[k] + (size_t)d] - m->positions[3 * (size_t)e.i[k] + (size_t)d]);
            lap[3 * (size_t)e.i[k] + (size_t)d] += diff;
            lap[3 * (size_t)e.j[k] + (size_t)d] -= diff;
        }
    *flips = e.flips;
    meshd_laplacian_edges_free(&e);
    return MESHD_OK;
}

meshd_status meshd_curvature(const meshd_mesh *in, const meshd_curvature_params *p,
                             meshd_mesh **out, meshd_stats *stats, meshd_run *run)
{
    meshd_curvature_params defaults;
    if (!p) {
        meshd_curvature_params_init(&defaults);
        p = &defaults;
    }
    meshd_status st = meshd_op_validate(&meshd_op_curvature, p, run);
    if (st) return st;
    meshd_adjacency *adj = NULL;
    int32_t *stamp = NULL;
    size_t nv = in->vertex_count, flips = 0;
    double t0 = meshd_now();

    meshd_mesh *m = meshd_mesh_copy(in, run);
    if (!m) return MESHD_E_NOMEM;
    double *normal = meshd_mesh_add_field(m, false, "normal", 3, run);
    double *area = meshd_mesh_add_field(m, false, "vertex_area", 1, run);
    double *H = meshd_mesh_add_field(m, false, "mean_curvature", 1, run);
    double *K = meshd_mesh_add_field(m, false, "gaussian_curvature", 1, run);
    double *kmin = meshd_mesh_add_field(m, false, "k_min", 1, run);
    double *kmax = meshd_mesh_add_field(m, false, "k_max", 1, run);
    double *dmin = meshd_mesh_add_field(m, false, "dir_min", 3, run);
    double *dmax = meshd_mesh_add_field(m, false, "dir_max", 3, run);
    double *boundary = meshd_mesh_add_field(m, false, "is_boundary", 1, run);
    if (!normal || !area || !H || !K || !kmin || !kmax || !dmin || !dmax || !boundary) {
        st = meshd_fail(run, MESHD_E_NOMEM, "curvature: out of memory for %zu vertices", nv);
        goto done;
    }

    /* The Laplacian of the positions and the angle sums live in dir_max and k_min until
     * the loop below overwrites them: vertex v reads its own entries before writing its
     * results there, and nothing else reads them (32 bytes per vertex not allocated, nor
     * faulted in, which on a VM costs more than computing them). */
    double *lap = dmax, *angle_sum = kmin;
    meshd_run_stage(run, "geometry", 0.0, 0.2);
    meshd_vertex_geometry(m, normal, area, angle_sum, lap);
    if (p->method == MESHD_CURVATURE_COTAN && p->weights == MESHD_CURVATURE_WEIGHTS_ROBUST &&
        (st = robust_laplace(m, lap, &flips, run)))
        goto done;
    double t1_geometry = meshd_now();
    if ((st = meshd_run_poll(run, 1, 1))) goto done;

    meshd_run_stage(run, "adjacency", 0.2, 0.3);
    if ((st = meshd_adjacency_build(m, &adj, run))) goto done;
    if (!(stamp = meshd_malloc_array(nv, sizeof(int32_t)))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "curvature: out of memory");
        goto done;
    }
    memset(stamp, 0xff, nv * sizeof(int32_t));
    size_t boundary_vertices = 0;
    double gauss_bonnet = 0;
    for (size_t v = 0; v < nv; v++) {
        bool b = false;
        for (uint32_t e = adj->start[v]; e < adj->start[v + 1]; e++) b |= adj->faces[e] == 1;
        boundary[v] = b;
        boundary_vertices += b;
        gauss_bonnet += (b ? M_PI : 2 * M_PI) - angle_sum[v];
    }
    double t2_adjacency = meshd_now();

    meshd_run_stage(run, "curvature", 0.3, 1.0);
    size_t fitted = 0, reduced = 0, unfitted = 0;
    int32_t nb[MAX_FIT_POINTS];
    for (size_t v = 0; v < nv; v++) {
        if ((v & 63) == 0 && (st = meshd_run_poll(run, v, nv))) goto done;
        const double *n = normal + 3 * v;
        double t1[3], t2[3], w[3] = {-n[0], -n[1], -n[2]};
        tangent_frame(w, t1, t2);
        shape s;
        bool use_fit = p->method == MESHD_CURVATURE_FIT || boundary[v] || !(area[v] > 0);
        if (use_fit) {
            int r = fit_vertex(m, adj, (int32_t)v, p->fit_rings, stamp, nb, t1, t2, w, &s);
            if (r < 0) {
                memset(&s, 0, sizeof s);
                memcpy(s.dmin, t1, sizeof t1);
                unfitted++;
            } else {
                fitted++;
                reduced += r;
            }
        } else {
            /* cotan values; the one-ring fit only gives the directions */
            double hv = -0.5 * meshd_dot3(lap + 3 * v, n) / area[v];
            double kv = (2 * M_PI - angle_sum[v]) / area[v];
            size_t count = gather_rings(adj, (int32_t)v, 1, stamp, nb);
            shape dir;
            if (fit_jet(m->positions, (int32_t)v, nb, count, 3, t1, t2, w, &dir))
                memcpy(dir.dmin, t1, sizeof t1);
            double disc = sqrt(fmax(hv * hv - kv, 0));
            s = (shape){.H = hv, .K = kv, .kmin = hv - disc, .kmax = hv + disc};
            memcpy(s.dmin, dir.dmin, sizeof dir.dmin);
        }
        /* the direction: tangent to the output normal, unit; dir_max completes the frame */
        double *a = dmin + 3 * v, *c = dmax + 3 * v;
        double d = meshd_dot3(s.dmin, n);
        for (int k = 0; k < 3; k++) a[k] = s.dmin[k] - d * n[k];
        if (meshd_normalize3(a)) memcpy(a, t1, sizeof t1);
        meshd_cross3(c, n, a);
        H[v] = s.H, K[v] = s.K, kmin[v] = s.kmin, kmax[v] = s.kmax;
    }
    if ((st = meshd_run_poll(run, nv, nv))) goto done;
    double t3_curvature = meshd_now();

    if (stats) {
        size_t edges = adj->start[nv] / 2;
        long chi = (long)nv - (long)edges + (long)m->face_count;
        double integral = 0;
        for (size_t v = 0; v < nv; v++) integral += K[v] * area[v];
        field_range fr[] = {{"mean_curvature", H},    {"gaussian_curvature", K},
                            {"k_min", kmin},          {"k_max", kmax},
                            {"vertex_area", area}};
        double expected = 2 * M_PI * (double)chi;
        meshd_stats_set_str(stats, "method", method_names[p->method]);
        if (p->method == MESHD_CURVATURE_COTAN) {
            meshd_stats_set_str(stats, "weights", weight_names[p->weights]);
            if (p->weights == MESHD_CURVATURE_WEIGHTS_ROBUST)
                meshd_stats_set_num(stats, "intrinsic_flips", (double)flips);
        }
        meshd_stats_set_str(stats, "conventions",
                            "H=(k_min+k_max)/2>0 on a sphere (H=1/r); K=k_min*k_max; "
                            "k_min<=k_max; normals angle-weighted, outward on oriented "
                            "closed meshes; dir_max=normal x dir_min; boundary vertices "
                            "use the jet fit");
        meshd_stats_set_num(stats, "vertices", (double)nv);
        meshd_stats_set_num(stats, "boundary_vertices", (double)boundary_vertices);
        meshd_stats_set_num(stats, "fitted_vertices", (double)fitted);
        meshd_stats_set_num(stats, "reduced_fit_vertices", (double)reduced);
        meshd_stats_set_num(stats, "unfitted_vertices", (double)unfitted);
        meshd_stats_set_num(stats, "euler_characteristic", (double)chi);
        meshd_stats_set_num(stats, "gauss_bonnet_sum", gauss_bonnet);
        meshd_stats_set_num(stats, "gauss_bonnet_2pi_chi", expected);
        meshd_stats_set_num(stats, "gauss_bonnet_relative_error",
                            fabs(gauss_bonnet - expected) / fmax(fabs(expected), 2 * M_PI));
        meshd_stats_set_num(stats, "integral_gaussian_curvature", integral);
        add_stats(stats, m, fr, sizeof fr / sizeof fr[0]);
        meshd_stats_set_num(stats, "time_geometry_s", t1_geometry - t0);
        meshd_stats_set_num(stats, "time_adjacency_s", t2_adjacency - t1_geometry);
        meshd_stats_set_num(stats, "time_curvature_s", t3_curvature - t2_adjacency);
    }
done:
    meshd_adjacency_free(adj);
    meshd_free(stamp);
    if (st == MESHD_OK)
        *out = m;
    else
        meshd_mesh_free(m);
    return st;
}
