#include "algo/parameterize.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "algo/cut.h"
#include "halfedge.h"
#include "solve/laplacian.h"
#include "solve/sparse.h"
#include "topology.h"
#include "vec3.h"

static const char *const method_names[] = {"tutte", "shape_preserving", "mean_value", "harmonic",
                                           "lscm", NULL};
static const char *const boundary_names[] = {"circle", "square", NULL};
static const char *const cut_names[] = {"auto", "none", NULL};
static const char *const pinning_names[] = {"farthest", "free", NULL};

static const meshd_param_decl param_params[] = {
    {MESHD_PARAM_FIELD(meshd_param_params, method), MESHD_PARAM_ENUM,
     MESHD_PARAM_LSCM, 0, 0, method_names,
     "tutte (uniform weights), shape_preserving (Floater 1997), mean_value (Floater 2003), "
     "harmonic (cotan): boundary fixed on a circle or square; lscm: free boundary, conformal "
     "(Levy et al. 2002)"},
    {MESHD_PARAM_FIELD(meshd_param_params, boundary), MESHD_PARAM_ENUM,
     MESHD_BOUNDARY_CIRCLE, 0, 0, boundary_names,
     "fixed-boundary methods: the boundary loop on the unit circle or square, by arc length"},
    {MESHD_PARAM_FIELD(meshd_param_params, cut), MESHD_PARAM_ENUM,
     MESHD_CUT_AUTO, 0, 0, cut_names,
     "auto: cut a closed or multiply-bounded surface into a disk along a short seam; "
     "none: refuse anything that is not a disk"},
    {MESHD_PARAM_FIELD(meshd_param_params, pinning), MESHD_PARAM_ENUM,
     MESHD_PINNING_FARTHEST, 0, 0, pinning_names,
     "lscm: farthest = the two boundary vertices farthest apart pinned (classic LSCM); free = "
     "no pins, the energy normalized over the boundary (Mullen et al. 2008; on a planar or "
     "developable disk any conformal map has zero energy, so it need not be a similarity)"},
    {MESHD_PARAM_FIELD(meshd_param_params, pin_a), MESHD_PARAM_INT,
     -1, -1, INT32_MAX, NULL,
     "lscm: first pinned vertex (input index), overriding pinning; -1 = none"},
    {MESHD_PARAM_FIELD(meshd_param_params, pin_b), MESHD_PARAM_INT,
     -1, -1, INT32_MAX, NULL,
     "lscm: second pinned vertex (input index), given with pin_a"},
    {MESHD_PARAM_FIELD(meshd_param_params, repair_flips), MESHD_PARAM_BOOL,
     1, 0, 0, NULL,
     "lscm: re-embed the neighbourhood of any folded triangle with convex weights"},
};

static const meshd_field_decl param_fields[] = {
    {"uv", 2, "texture coordinates in [0,1]^2 (aspect ratio kept)"},
    {"angle_distortion", 1, "sigma1/sigma2 of the triangles' Jacobians, area-weighted per vertex (1 = conformal)"},
    {"area_distortion", 1, "log of the normalized uv/3D area ratio, area-weighted per vertex (0 = kept)"},
    {"source_vertex", 1, "input vertex of each output vertex (vertices on a seam are duplicated)"},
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
               "harmonic, LSCM; seams cut automatically",
    .params = param_params,
    .param_count = sizeof param_params / sizeof param_params[0],
    .params_size = sizeof(meshd_param_params),
    .fields = param_fields,
    .field_count = sizeof param_fields / sizeof param_fields[0],
    .run = run_op,
    .check = check_pins,
};

/* ---- the disk being flattened ---- */

typedef struct disk {
    const meshd_mesh *m;
    const meshd_adjacency *adj; /* sorted neighbours; the linear systems' pattern */
    uint32_t *cstart;         /* the corners of vertex v: corner[cstart[v] .. cstart[v+1]) */
    uint32_t *corner;         /* corner h = 3 f + k is vertex faces[h] of face f */
    const int32_t *loop;      /* boundary vertices in order (the half-edges' direction) */
    size_t nb;
    int32_t *index;           /* per vertex: its unknown's number, -1 when fixed */
    size_t nfree;
    double *uv;               /* 2 per vertex: fixed values in, the solution out */
    /* solver figures for the stats */
    double t_assemble, t_factorize, t_solve;
    size_t factor_nnz;
    size_t iterations;        /* lscm free: inverse iterations */
    int32_t pins[2];          /* lscm: the pinned vertices (-1: none) */
    double *bw;               /* lscm free: lumped boundary lengths, per loop vertex */
    size_t repaired;          /* lscm: folded triangles repaired */
} disk;

static const double *pos(const meshd_mesh *m, int32_t v)
{
    return m->positions + 3 * (size_t)v;
}

static double dist3(const double *a, const double *b)
{
    double d[3];
    meshd_sub3(d, a, b);
    return sqrt(meshd_dot3(d, d));
}

/* tan(theta/2) of the angle at p0 of (p0, p1, p2): |u x v| / (|u||v| + u.v), stable at 0;
 * 0 for a degenerate corner. */
static double tan_half_at(const double *p0, const double *p1, const double *p2)
{
    double u[3], v[3], c[3];
    meshd_sub3(u, p1, p0);
    meshd_sub3(v, p2, p0);
    meshd_cross3(c, u, v);
    double den = sqrt(meshd_dot3(u, u) * meshd_dot3(v, v)) + meshd_dot3(u, v);
    double num = sqrt(meshd_dot3(c, c));
    return den > 1e-300 && num > 0 ? num / den : 0.0;
}

/* Boundary loop on the unit circle or square by 3D arc length. */
static meshd_status place_boundary(disk *d, meshd_param_boundary shape, meshd_run *run)
{
    size_t nb = d->nb;
    double *s = meshd_malloc_array(nb + 1, sizeof(double));
    if (!s) return meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for the boundary");
    s[0] = 0;
    for (size_t k = 0; k < nb; k++)
        s[k + 1] = s[k] + dist3(pos(d->m, d->loop[k]), pos(d->m, d->loop[(k + 1) % nb]));
    double total = s[nb];
    if (!(total > 0)) /* every boundary vertex at one point: spread by index */
        for (size_t k = 0; k <= nb; k++) s[k] = (double)k, total = (double)nb;
    if (shape == MESHD_BOUNDARY_CIRCLE) {
        for (size_t k = 0; k < nb; k++) {
            double a = 2 * M_PI * s[k] / total;
            d->uv[2 * d->loop[k]] = cos(a);
            d->uv[2 * d->loop[k] + 1] = sin(a);
        }
    } else {
        /* corners: the loop vertices nearest to a quarter, half and three quarters of the
         * length (loop vertex 0 is the first), at least one vertex apart */
        size_t corner[5] = {0, 0, 0, 0, nb};
        for (size_t c = 1; c < 4; c++) {
            double target = total * (double)c / 4;
            size_t k = corner[c - 1] + 1, last = nb - (4 - c); /* room for the corners after */
            while (k < last && s[k + 1] <= target) k++;
            if (k < last && target - s[k] > s[k + 1] - target) k++;
            corner[c] = k;
        }
        static const double square[5][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0, 0}};
        for (int c = 0; c < 4; c++) {
            double len = s[corner[c + 1]] - s[corner[c]];
            for (size_t k = corner[c]; k < corner[c + 1]; k++) {
                double t = len > 0 ? (s[k] - s[corner[c]]) / len
                                   : (double)(k - corner[c]) / (double)(corner[c + 1] - corner[c]);
                for (int j = 0; j < 2; j++)
                    d->uv[2 * d->loop[k] + j] = square[c][j] + t * (square[c + 1][j] - square[c][j]);
            }
        }
    }
    meshd_free(s);
    return MESHD_OK;
}

/* Floater's shape-preserving weights of interior vertex v (1997): the one-ring is flattened
 * by a geodesic polar map (lengths kept, angles scaled to sum to 2 pi); for each neighbour l
 * the triangle (q_l, q_r, q_r+1) holding v gives barycentric coordinates; the weights are
 * their mean. ring: the neighbours in order (d of them); lambda: d weights out. */
static void shape_preserving_weights(const meshd_mesh *m, int32_t v, const int32_t *ring,
                                     size_t d, double *q, double *lambda)
{
    const double *x = pos(m, v);
    double total = 0;
    for (size_t l = 0; l < d; l++) {
        double u[3], w[3], c[3];
        meshd_sub3(u, pos(m, ring[l]), x);
        meshd_sub3(w, pos(m, ring[(l + 1) % d]), x);
        meshd_cross3(c, u, w);
        double a = atan2(sqrt(meshd_dot3(c, c)), meshd_dot3(u, w));
        q[2 * l] = a; /* the angle for now */
        total += a;
    }
    double phi = 0;
    for (size_t l = 0; l < d; l++) {
        double a = q[2 * l], r = dist3(pos(m, ring[l]), x);
        q[2 * l] = r * cos(phi);
        q[2 * l + 1] = r * sin(phi);
        phi += total > 0 ? 2 * M_PI * a / total : 2 * M_PI / (double)d;
        lambda[l] = 0;
    }
    size_t used = 0;
    for (size_t l = 0; l < d; l++) {
        const double *A = q + 2 * l;
        for (size_t k = 1; k + 1 < d; k++) {
            size_t r = (l + k) % d, s = (l + k + 1) % d;
            const double *B = q + 2 * r, *C = q + 2 * s;
            double area = (B[0] - A[0]) * (C[1] - A[1]) - (B[1] - A[1]) * (C[0] - A[0]);
            if (!(fabs(area) > 1e-300)) continue;
            double ba = (B[0] * C[1] - B[1] * C[0]) / area;
            double bb = (C[0] * A[1] - C[1] * A[0]) / area;
            double bc = (A[0] * B[1] - A[1] * B[0]) / area;
            const double eps = -1e-12;
            if (ba >= eps && bb >= eps && bc >= eps) {
                lambda[l] += fmax(ba, 0);
                lambda[r] += fmax(bb, 0);
                lambda[s] += fmax(bc, 0);
                used++;
                break;
            }
        }
    }
    double sum = 0;
    for (size_t l = 0; l < d; l++) sum += lambda[l];
    for (size_t l = 0; l < d; l++) lambda[l] = used && sum > 0 ? lambda[l] / sum : 1.0 / (double)d;
}


/* The weights w_ij of a fixed-boundary method on the adjacency slots: w[s] for slot s =
 * (row i, neighbour j). Tutte 1, harmonic (cot a + cot b)/2, mean value from the corners at
 * i, shape-preserving from the ordered one-ring of each interior vertex. */
static meshd_status convex_weights(disk *d, meshd_param_method method, double *w, meshd_run *run);

/* A neighbour on top of the vertex (quantized input: Draco merges nearby positions) has
 * no direction: Floater's polar map and the mean-value angles break there (a singular
 * system, a fold), so such a vertex gets Tutte's uniform weights, convex like theirs. */
static void uniform_where_coincident(const disk *d, double *w)
{
    const meshd_adjacency *adj = d->adj;
    for (size_t v = 0; v < d->m->vertex_count; v++) {
        if (d->index[v] < 0) continue;
        double rmin = INFINITY, rmax = 0;
        for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) {
            double r = dist3(pos(d->m, (int32_t)v), pos(d->m, adj->neighbor[s]));
            rmin = fmin(rmin, r), rmax = fmax(rmax, r);
        }
        if (rmin > 1e-9 * rmax) continue;
        for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) w[s] = 1;
    }
}

static meshd_status fixed_weights(disk *d, meshd_param_method method, double *w, meshd_run *run)
{
    meshd_status st = convex_weights(d, method, w, run);
    if (!st && (method == MESHD_PARAM_SHAPE_PRESERVING || method == MESHD_PARAM_MEAN_VALUE))
        uniform_where_coincident(d, w);
    return st;
}

static meshd_status convex_weights(disk *d, meshd_param_method method, double *w, meshd_run *run)
{
    const meshd_mesh *m = d->m;
    const meshd_adjacency *adj = d->adj;
    size_t nv = m->vertex_count, nf = m->face_count;
    meshd_status st = MESHD_OK;
    if (method == MESHD_PARAM_TUTTE || method == MESHD_PARAM_HARMONIC) {
        meshd_laplacian_options lo = {
            .weights = method == MESHD_PARAM_TUTTE ? MESHD_WEIGHTS_UNIFORM : MESHD_WEIGHTS_COTAN};
        return meshd_laplacian_edge_weights(m, adj, &lo, w, run);
    }
    if (method == MESHD_PARAM_SHAPE_PRESERVING) {
        /* one-rings in order: after the corner (v, j, l) comes the corner (v, l, .); the
         * mesh is manifold and consistently oriented here */
        int32_t *ring = NULL;
        double *q = NULL, *lambda = NULL;
        size_t cap = 0, qcap = 0, lcap = 0;
        for (size_t v = 0; v < nv && !st; v++) {
            if (d->index[v] < 0) continue;
            uint32_t first = d->cstart[v], deg = d->cstart[v + 1] - first;
            if (!meshd_array_reserve(&ring, &cap, deg, sizeof(int32_t)) ||
                !meshd_array_reserve(&q, &qcap, 2 * deg, sizeof(double)) ||
                !meshd_array_reserve(&lambda, &lcap, deg, sizeof(double))) {
                st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for the one-rings");
                break;
            }
            uint32_t h = d->corner[first];
            for (uint32_t r = 0; r < deg && !st; r++) {
                int32_t l = m->faces[3 * (h / 3) + (h % 3 + 2) % 3];
                ring[r] = m->faces[3 * (h / 3) + (h % 3 + 1) % 3];
                uint32_t i = first;
                while (i < first + deg && m->faces[3 * (d->corner[i] / 3) + (d->corner[i] % 3 + 1) % 3] != l) i++;
                if (i == first + deg)
                    st = meshd_fail(run, MESHD_E_INTERNAL, "parameterize: the one-ring of interior vertex %zu is open", v);
                else
                    h = d->corner[i];
            }
            if (st) break;
            shape_preserving_weights(m, (int32_t)v, ring, deg, q, lambda);
            for (uint32_t r = 0; r < deg; r++) w[meshd_adjacency_slot(adj, (int32_t)v, ring[r])] += lambda[r];
            if ((v & 4095) == 0) st = meshd_run_poll(run, v, nv);
        }
        meshd_free(ring);
        meshd_free(q);
        meshd_free(lambda);
        return st;
    }
    for (size_t f = 0; f < nf; f++) {
        const int32_t *tri = m->faces + 3 * f;
        for (int k = 0; k < 3; k++) {
            int32_t i = tri[k], j = tri[(k + 1) % 3], l = tri[(k + 2) % 3];
            const double *pi = pos(m, i), *pj = pos(m, j), *pl = pos(m, l);
            /* mean value: the corner at i weighs its two edges */
            double th = tan_half_at(pi, pj, pl);
            double lj = dist3(pi, pj), ll = dist3(pi, pl);
            if (lj > 0) w[meshd_adjacency_slot(adj, i, j)] += th / lj;
            if (ll > 0) w[meshd_adjacency_slot(adj, i, l)] += th / ll;
        }
        if ((f & 4095) == 0 && (st = meshd_run_poll(run, f, nf))) return st;
    }
    return MESHD_OK;
}

/* The interior of a fixed-boundary map: rows sum_j w_ij (u_i - u_j) = 0 for the interior
 * vertices, boundary neighbours moved to the right-hand side, assembled straight into
 * compressed columns from the adjacency (column J = interior vertex v; its rows are v's
 * interior neighbours and v, ascending because unknowns are numbered in vertex order).
 * Symmetric weights keep the upper triangle for CHOLMOD; the others go to UMFPACK whole. */
static meshd_status solve_fixed(disk *d, meshd_param_method method, meshd_param_boundary shape,
                                meshd_run *run)
{
    const meshd_mesh *m = d->m;
    const meshd_adjacency *adj = d->adj;
    size_t nv = m->vertex_count;
    meshd_status st = place_boundary(d, shape, run);
    if (st) return st;
    size_t n = 0;
    for (size_t v = 0; v < nv; v++) d->index[v] = d->index[v] < 0 ? -1 : (int32_t)n++;
    d->nfree = n;
    if (n == 0) return MESHD_OK;

    double t0 = meshd_now();
    bool symmetric = method == MESHD_PARAM_TUTTE || method == MESHD_PARAM_HARMONIC;
    double *w = meshd_calloc(adj->start[nv] + 1, sizeof(double));
    double *rhs = meshd_calloc(2 * n, sizeof(double));
    double *x = meshd_malloc_array(2 * n, sizeof(double));
    meshd_sparse *a = NULL;
    meshd_cholesky *ch = NULL;
    meshd_lu *lu = NULL;
    if (!w || !rhs || !x) {
        st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for the linear system");
        goto done;
    }
    meshd_run_stage(run, "assemble", 0.15, 0.35);
    if ((st = fixed_weights(d, method, w, run))) goto done;
    size_t nnz = 0;
    for (size_t v = 0; v < nv; v++) {
        if (d->index[v] < 0) continue;
        nnz++;
        for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) {
            int32_t j = adj->neighbor[s];
            nnz += d->index[j] >= 0 && (!symmetric || j < (int32_t)v);
        }
    }
    meshd_csc A;
    if ((st = meshd_sparse_create_csc(n, n, nnz, symmetric, &a, &A, run))) goto done;
    int64_t e = 0;
    for (size_t v = 0; v < nv; v++) {
        int32_t col = d->index[v];
        if (col < 0) continue;
        A.colptr[col] = e;
        double diag = 0;
        for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) diag += w[s];
        bool placed = false;
        for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) {
            int32_t j = adj->neighbor[s], row = d->index[j];
            if (row < 0) { /* a boundary neighbour: row v's right-hand side */
                rhs[col] += w[s] * d->uv[2 * j];
                rhs[col + n] += w[s] * d->uv[2 * j + 1];
                continue;
            }
            if (symmetric && j > (int32_t)v) continue; /* the upper triangle only */
            if (!placed && j > (int32_t)v) {
                A.rowind[e] = col, A.values[e++] = diag;
                placed = true;
            }
            /* entry (row j, column v) = -w_jv: the weight in row j of its neighbour v */
            A.rowind[e] = row;
            A.values[e++] = -(symmetric ? w[s] : w[meshd_adjacency_slot(adj, j, (int32_t)v)]);
        }
        if (!placed) A.rowind[e] = col, A.values[e++] = diag;
    }
    A.colptr[n] = e;
    double t1 = meshd_now();
    d->t_assemble += t1 - t0;

    meshd_run_stage(run, "factorize", 0.35, 0.8);
    if (symmetric) {
        if ((st = meshd_cholesky_analyze(a, &ch, run)) || (st = meshd_cholesky_factorize(ch, a, run)))
            goto done;
        d->factor_nnz = meshd_cholesky_factor_nnz(ch);
    } else if ((st = meshd_lu_factor(a, &lu, run))) {
        goto done;
    }
    double t2 = meshd_now();
    d->t_factorize += t2 - t1;
    meshd_run_stage(run, "solve", 0.8, 0.9);
    st = symmetric ? meshd_cholesky_solve(ch, rhs, 2, x, run) : meshd_lu_solve(lu, rhs, 2, x, run);
    if (st) goto done;
    d->t_solve += meshd_now() - t2;
    for (size_t v = 0; v < nv; v++) {
        int32_t r = d->index[v];
        if (r < 0) continue;
        d->uv[2 * v] = x[r];
        d->uv[2 * v + 1] = x[r + n];
    }
done:
    meshd_sparse_free(a);
    meshd_cholesky_free(ch);
    meshd_lu_free(lu);
    meshd_free(w);
    meshd_free(rhs);
    meshd_free(x);
    return st;
}


/* The two boundary vertices farthest apart (exact up to 4096 boundary vertices, else the
 * best of a few double sweeps). */
static void farthest_pair(const disk *d, int32_t *pa, int32_t *pb)
{
    const meshd_mesh *m = d->m;
    size_t nb = d->nb, best_i = 0, best_j = nb > 1 ? nb / 2 : 0;
    double best = -1;
    if (nb <= 4096) {
        for (size_t i = 0; i < nb; i++)
            for (size_t j = i + 1; j < nb; j++) {
                double e = dist3(pos(m, d->loop[i]), pos(m, d->loop[j]));
                if (e > best) best = e, best_i = i, best_j = j;
            }
    } else {
        size_t from = 0;
        for (int sweep = 0; sweep < 4; sweep++) {
            size_t far = from;
            double fd = -1;
            for (size_t j = 0; j < nb; j++) {
                double e = dist3(pos(m, d->loop[from]), pos(m, d->loop[j]));
                if (e > fd) fd = e, far = j;
            }
            if (fd > best) best = fd, best_i = from, best_j = far;
            from = far;
        }
    }
    *pa = d->loop[best_i];
    *pb = d->loop[best_j];
}

/* B-centred boundary product: z = B_c X over the boundary (B the lumped boundary
 * lengths), written into the free rows of z; returns X' B_c X. */
static double boundary_product(const disk *d, const double *bw, const double *X, double *z)
{
    double mean[2] = {0, 0}, wsum = 0, norm = 0;
    for (size_t k = 0; k < d->nb; k++) {
        wsum += bw[k];
        for (int c = 0; c < 2; c++) mean[c] += bw[k] * X[2 * d->loop[k] + c];
    }
    for (int c = 0; c < 2; c++) mean[c] /= wsum;
    if (z) memset(z, 0, 2 * d->nfree * sizeof(double));
    for (size_t k = 0; k < d->nb; k++) {
        int32_t v = d->loop[k], r = d->index[v];
        for (int c = 0; c < 2; c++) {
            double y = X[2 * v + c] - mean[c];
            norm += bw[k] * y * y;
            if (z && r >= 0) z[2 * r + c] = bw[k] * y;
        }
    }
    return norm;
}

/* Pin-free LSCM (the spectral conformal map of Mullen, Tong, Alliez and Desbrun 2008):
 * minimize x'Qx / x'B_c x, B_c the centred lumped boundary mass, by inverse iteration
 * with the factor of Q (one vertex pinned at 0, which only removes the translations Q
 * does not see): x <- Q^-1 B_c x, normalized, until x moves less than 1e-9 of its size.
 * The result is the smallest non-trivial generalized eigenvector: the conformal map whose
 * boundary is spread out as much as the energy allows, with no pin to distort around.
 * z, y: 2 * nfree scratch. */
static meshd_status spectral_iterate(disk *d, meshd_cholesky *ch, double *z, double *y, meshd_run *run)
{
    const meshd_mesh *m = d->m;
    size_t nv = m->vertex_count;
    const double *bw = d->bw;
    double *prev = meshd_malloc_array(2 * nv, sizeof(double));
    if (!prev) return meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory");
    /* start: the positions on their two main axes (power iteration on the covariance) */
    double mean[3] = {0, 0, 0}, cov[9] = {0}, e[2][3] = {{1, 0.3, 0.1}, {0, 1, 0.2}};
    for (size_t v = 0; v < nv; v++) for (int c = 0; c < 3; c++) mean[c] += pos(m, v)[c] / (double)nv;
    for (size_t v = 0; v < nv; v++)
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) cov[3 * a + b] += (pos(m, v)[a] - mean[a]) * (pos(m, v)[b] - mean[b]);
    for (int k = 0; k < 2; k++)
        for (int it = 0; it < 100; it++) {
            double r[3] = {0, 0, 0};
            for (int a = 0; a < 3; a++) for (int b = 0; b < 3; b++) r[a] += cov[3 * a + b] * e[k][b];
            if (k == 1) { double dd = meshd_dot3(r, e[0]); for (int a = 0; a < 3; a++) r[a] -= dd * e[0][a]; }
            if (meshd_normalize3(r)) break;
            memcpy(e[k], r, sizeof r);
        }
    for (size_t v = 0; v < nv; v++)
        for (int k = 0; k < 2; k++) {
            double p[3];
            meshd_sub3(p, pos(m, v), mean);
            d->uv[2 * v + k] = meshd_dot3(p, e[k]);
        }
    meshd_status st = MESHD_OK;
    int it;
    for (it = 0; it < 200; it++) {
        boundary_product(d, bw, d->uv, z);
        if ((st = meshd_cholesky_solve(ch, z, 1, y, run))) break;
        memcpy(prev, d->uv, 2 * nv * sizeof(double));
        for (size_t v = 0; v < nv; v++) {
            int32_t r = d->index[v];
            d->uv[2 * v] = r < 0 ? 0 : y[2 * r];
            d->uv[2 * v + 1] = r < 0 ? 0 : y[2 * r + 1];
        }
        double s = 1 / sqrt(boundary_product(d, bw, d->uv, NULL));
        double diff = 0, size = 0;
        for (size_t i = 0; i < 2 * nv; i++) {
            d->uv[i] *= s;
            diff = fmax(diff, fabs(d->uv[i] - prev[i]));
            size = fmax(size, fabs(d->uv[i]));
        }
        if (diff < 1e-9 * size) break;
    }
    d->iterations = (size_t)it + 1;
    meshd_free(prev);
    return st;
}

/* LSCM: minimize E_D(u, v) - A(u, v) with two vertices pinned (or, pin-free, one). With
 * x = (u, v) and K the cotan stiffness matrix (K_ij = -(cot a + cot b)/2, rows summing to
 * 0), E_D = 1/2 (u'Ku + v'Kv) and the signed area A = 1/2 sum over boundary half-edges
 * i->j of (u_i v_j - u_j v_i), so the energy is 1/2 x' Q x with Q = [K, -M; M, K], M
 * antisymmetric on the boundary edges. Unknowns interleaved (u_i, v_i) in vertex order,
 * assembled straight into compressed columns from the adjacency: w[s] = -K_ij and
 * mq[s] = Q[u_i, v_j] on slot s = (row i, neighbour j). */
static meshd_status solve_lscm(disk *d, const meshd_param_params *p, meshd_run *run)
{
    const meshd_mesh *m = d->m;
    const meshd_adjacency *adj = d->adj;
    size_t nv = m->vertex_count;
    int32_t pa = (int32_t)p->pin_a, pb = (int32_t)p->pin_b;
    /* free: one vertex pinned at 0 only removes the translations */
    bool spectral = pa < 0 && p->pinning == MESHD_PINNING_FREE;
    if (pa < 0) farthest_pair(d, &pa, &pb);
    d->pins[0] = pa;
    d->pins[1] = spectral ? -1 : pb;
    for (size_t v = 0; v < nv; v++) d->index[v] = 0;
    d->index[pa] = -1;
    if (!spectral) d->index[pb] = -1;
    d->uv[2 * pa] = d->uv[2 * pa + 1] = 0;
    d->uv[2 * pb] = dist3(pos(m, pa), pos(m, pb));
    d->uv[2 * pb + 1] = 0;
    if (!(d->uv[2 * pb] > 0)) d->uv[2 * pb] = 1;
    size_t n = 0;
    for (size_t v = 0; v < nv; v++) d->index[v] = d->index[v] < 0 ? -1 : (int32_t)n++;
    d->nfree = n;
    if (n == 0) return MESHD_OK;

    double t0 = meshd_now();
    meshd_status st = MESHD_OK;
    size_t slots = adj->start[nv];
    double *w = meshd_calloc(slots + 1, sizeof(double));
    double *mq = meshd_calloc(slots + 1, sizeof(double));
    double *shift = meshd_calloc(nv, sizeof(double));
    double *rhs = meshd_calloc(2 * n, sizeof(double));
    double *x = meshd_malloc_array(2 * n, sizeof(double));
    meshd_sparse *a = NULL;
    meshd_cholesky *ch = NULL;
    if (!w || !mq || !shift || !rhs || !x) {
        st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for the linear system");
        goto done;
    }
    meshd_run_stage(run, "assemble", 0.15, 0.35);
    meshd_laplacian_options cotan = {.weights = MESHD_WEIGHTS_COTAN};
    if ((st = meshd_laplacian_edge_weights(m, adj, &cotan, w, run))) goto done;
    for (size_t k = 0; k < d->nb; k++) {
        /* -A has -1/2 (u_i v_j - u_j v_i) per boundary half-edge i -> j */
        int32_t i = d->loop[k], j = d->loop[(k + 1) % d->nb];
        mq[meshd_adjacency_slot(adj, i, j)] += -0.5;
        mq[meshd_adjacency_slot(adj, j, i)] += 0.5;
    }
    if (spectral) {
        /* lumped boundary mass B; a shift of 1e-7 B (Q's entries are cotangents, O(1))
         * keeps the factorization definite when Q is singular: on a planar disk every
         * similarity of the plane has zero energy */
        if (!(d->bw = meshd_malloc_array(d->nb, sizeof(double)))) {
            st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for the boundary");
            goto done;
        }
        double mean = 0;
        for (size_t k = 0; k < d->nb; k++) {
            const double *pk = pos(m, d->loop[k]);
            d->bw[k] = 0.5 * (dist3(pk, pos(m, d->loop[(k + 1) % d->nb])) +
                              dist3(pk, pos(m, d->loop[(k + d->nb - 1) % d->nb])));
            mean += d->bw[k] / (double)d->nb;
        }
        for (size_t k = 0; k < d->nb && mean > 0; k++) shift[d->loop[k]] = 1e-7 * d->bw[k] / mean;
    }
    /* columns 2J (u) and 2J+1 (v) of free vertex v: rows u_i and v_i of its free
     * neighbours before it, then the diagonal. The u-v couplings exist on boundary edges
     * only, and only those are stored: the pattern stays two copies of the mesh graph
     * joined along the boundary, whose factor is about twice a Laplacian's rather than the
     * four times of full 2 x 2 blocks. */
    size_t nnz = 0;
    for (size_t v = 0; v < nv; v++) {
        if (d->index[v] < 0) continue;
        nnz += 2;
        for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) {
            int32_t j = adj->neighbor[s];
            if (j < (int32_t)v && d->index[j] >= 0) nnz += adj->faces[s] == 1 ? 4 : 2;
        }
    }
    meshd_csc A;
    if ((st = meshd_sparse_create_csc(2 * n, 2 * n, nnz, true, &a, &A, run))) goto done;
    int64_t e = 0;
    for (size_t v = 0; v < nv; v++) {
        int32_t J = d->index[v];
        if (J < 0) continue;
        double diag = shift[v];
        for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) diag += w[s];
        for (int c = 0; c < 2; c++) {
            A.colptr[2 * J + c] = e;
            for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) {
                int32_t j = adj->neighbor[s], I = d->index[j];
                if (I < 0 || j > (int32_t)v) continue;
                /* u column: Q[u_i, u_v] = -w, Q[v_i, u_v] = Q[u_v, v_i] = mq(v, i);
                 * v column: Q[u_i, v_v] = mq(i, v), Q[v_i, v_v] = -w */
                bool boundary = adj->faces[s] == 1;
                if (c == 0 || boundary) {
                    A.rowind[e] = 2 * I;
                    A.values[e++] = c == 0 ? -w[s] : mq[meshd_adjacency_slot(adj, j, (int32_t)v)];
                }
                if (c == 1 || boundary) {
                    A.rowind[e] = 2 * I + 1;
                    A.values[e++] = c == 0 ? mq[s] : -w[s];
                }
            }
            A.rowind[e] = 2 * J + c;
            A.values[e++] = diag;
        }
        /* pinned neighbours to the right-hand side: rows u_v and v_v */
        for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) {
            int32_t j = adj->neighbor[s];
            if (d->index[j] >= 0) continue;
            const double *q = d->uv + 2 * j;
            rhs[2 * J] -= -w[s] * q[0] + mq[s] * q[1];      /* Q[u_v,u_j] u_j + Q[u_v,v_j] v_j */
            rhs[2 * J + 1] -= -mq[s] * q[0] - w[s] * q[1];  /* Q[v_v,u_j] = mq(j,v) = -mq(v,j) */
        }
    }
    A.colptr[2 * n] = e;
    double t1 = meshd_now();
    d->t_assemble += t1 - t0;
    meshd_run_stage(run, "factorize", 0.35, 0.8);
    if ((st = meshd_cholesky_analyze(a, &ch, run)) || (st = meshd_cholesky_factorize(ch, a, run)))
        goto done;
    d->factor_nnz = meshd_cholesky_factor_nnz(ch);
    double t2 = meshd_now();
    d->t_factorize += t2 - t1;
    meshd_run_stage(run, "solve", 0.8, 0.9);
    if (spectral) {
        st = spectral_iterate(d, ch, rhs, x, run);
        d->t_solve += meshd_now() - t2;
        goto done;
    }
    if ((st = meshd_cholesky_solve(ch, rhs, 1, x, run))) goto done;
    d->t_solve += meshd_now() - t2;
    for (size_t v = 0; v < nv; v++) {
        int32_t r = d->index[v];
        if (r < 0) continue;
        d->uv[2 * v] = x[2 * r];
        d->uv[2 * v + 1] = x[2 * r + 1];
    }
done:
    meshd_sparse_free(a);
    meshd_cholesky_free(ch);
    meshd_free(w);
    meshd_free(mq);
    meshd_free(shift);
    meshd_free(rhs);
    meshd_free(x);
    return st;
}

/* Twice the signed uv area of face f. */
static double uv_area2(const meshd_mesh *m, const double *uv, size_t f)
{
    const int32_t *t = m->faces + 3 * f;
    const double *a = uv + 2 * t[0], *b = uv + 2 * t[1], *c = uv + 2 * t[2];
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

static size_t count_folds(const meshd_mesh *m, const double *uv)
{
    size_t n = 0;
    for (size_t f = 0; f < m->face_count; f++) n += uv_area2(m, uv, f) < 0;
    return n;
}

/* p relative to the directed line a -> b: > 0 on its left. */
static double side(const double *a, const double *b, const double *p)
{
    return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
}

/* Clip the convex polygon in (n points) to the left of a -> b; returns the new count. */
static size_t clip_left(const double *in, size_t n, const double *a, const double *b, double *out)
{
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        const double *p = in + 2 * i, *q = in + 2 * ((i + 1) % n);
        double sp = side(a, b, p), sq = side(a, b, q);
        if (sp >= 0) out[2 * k] = p[0], out[2 * k + 1] = p[1], k++;
        if ((sp >= 0) != (sq >= 0)) {
            double t = sp / (sp - sq);
            out[2 * k] = p[0] + t * (q[0] - p[0]);
            out[2 * k + 1] = p[1] + t * (q[1] - p[1]);
            k++;
        }
    }
    return k;
}

typedef struct kernel_buf {
    double *data;    /* two polygons of up to deg + 5 points */
    size_t cap;
} kernel_buf;

/* Move vertex v into the kernel of its faces (the points from which every one of its
 * triangles has positive uv area), to the kernel's centroid; false (nothing moved) when
 * the kernel is empty or has no area, -1 when out of memory. The faces of v are corner[cstart[v] .. cstart[v+1]). */
static int move_into_kernel(const meshd_mesh *m, double *uv, int32_t v, const uint32_t *cstart,
                            const uint32_t *corner, kernel_buf *kb)
{
    size_t deg = cstart[v + 1] - cstart[v];
    if (!meshd_array_reserve(&kb->data, &kb->cap, 4 * (deg + 5), sizeof(double))) return -1;
    double *poly = kb->data, *next = kb->data + 2 * (deg + 5);
    /* start from a box around the neighbours (a boundary vertex's kernel is unbounded) */
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (uint32_t i = cstart[v]; i < cstart[v + 1]; i++)
        for (int c = 1; c < 3; c++) {
            uint32_t h = corner[i];
            const double *q = uv + 2 * m->faces[3 * (h / 3) + (h % 3 + c) % 3];
            for (int j = 0; j < 2; j++) lo[j] = fmin(lo[j], q[j]), hi[j] = fmax(hi[j], q[j]);
        }
    double pad = fmax(hi[0] - lo[0], hi[1] - lo[1]);
    double box[8] = {lo[0] - pad, lo[1] - pad, hi[0] + pad, lo[1] - pad,
                     hi[0] + pad, hi[1] + pad, lo[0] - pad, hi[1] + pad};
    memcpy(poly, box, sizeof box);
    size_t n = 4;
    for (uint32_t i = cstart[v]; i < cstart[v + 1] && n >= 3; i++) {
        uint32_t h = corner[i], f = h / 3, k = h % 3;
        const double *pj = uv + 2 * m->faces[3 * f + (k + 1) % 3];
        const double *pl = uv + 2 * m->faces[3 * f + (k + 2) % 3];
        n = clip_left(poly, n, pj, pl, next);
        double *t = poly;
        poly = next, next = t;
    }
    if (n < 3) return 0;
    double area = 0, cx = 0, cy = 0;
    for (size_t i = 0; i < n; i++) {
        const double *p = poly + 2 * i, *q = poly + 2 * ((i + 1) % n);
        double c = p[0] * q[1] - q[0] * p[1];
        area += c;
        cx += (p[0] + q[0]) * c;
        cy += (p[1] + q[1]) * c;
    }
    if (!(area > 1e-12 * pad * pad)) return 0;
    uv[2 * v] = cx / (3 * area);
    uv[2 * v + 1] = cy / (3 * area);
    return 1;
}

/* Folded triangles of a free-boundary map are unfolded locally: a vertex of a fold is moved
 * into the kernel of its one-ring (where all its triangles are positive), which unfolds
 * every triangle around it and changes no other, so the count of folds only goes down.
 * Conformal maps of long protrusions shrink them exponentially, and there a discrete LSCM
 * can fold a few slivers at the boundary; this removes them, moving only their vertices. */
static meshd_status repair_flips(disk *d, meshd_run *run)
{
    const meshd_mesh *m = d->m;
    size_t nf = m->face_count;
    size_t before = count_folds(m, d->uv);
    if (before == 0) return MESHD_OK;
    kernel_buf kb = {0};
    for (int pass = 0; pass < 10; pass++) {
        bool moved = false;
        for (size_t f = 0; f < nf; f++)
            for (int c = 0; c < 3 && uv_area2(m, d->uv, f) < 0; c++) {
                int r = move_into_kernel(m, d->uv, m->faces[3 * f + c], d->cstart, d->corner, &kb);
                if (r < 0) {
                    meshd_free(kb.data);
                    return meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory repairing folds");
                }
                moved |= r > 0;
            }
        if (!moved) break;
    }
    d->repaired = before - count_folds(m, d->uv);
    meshd_free(kb.data);
    return MESHD_OK;
}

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
        double e1[3], e2[3], c[3];
        meshd_sub3(e1, pos(m, t[1]), pos(m, t[0]));
        meshd_sub3(e2, pos(m, t[2]), pos(m, t[0]));
        meshd_cross3(c, e1, e2);
        total3 += 0.5 * sqrt(meshd_dot3(c, c));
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
                double d1 = side(C, D, A), d2 = side(C, D, B), d3 = side(A, B, C), d4 = side(A, B, D);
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

/* ---- the operation ---- */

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

/* Refuse what no method can flatten: several components, non-manifold, non-orientable. */
static meshd_status check_surface(const meshd_topology *t, meshd_run *run)
{
    char what[160];
    describe(t, what, sizeof what);
    if (t->faces == 0)
        return meshd_fail(run, MESHD_E_TOPOLOGY, "the mesh has no faces");
    if (t->components != 1)
        return meshd_fail(run, MESHD_E_TOPOLOGY,
                          "the mesh must be one connected surface; it has %s "
                          "(split it into components first)", what);
    if (t->nonmanifold_edges || t->nonmanifold_vertices)
        return meshd_fail(run, MESHD_E_TOPOLOGY,
                          "the mesh must be a manifold surface; it has %zu non-manifold "
                          "edges and %zu non-manifold vertices", t->nonmanifold_edges,
                          t->nonmanifold_vertices);
    if (!t->orientable)
        return meshd_fail(run, MESHD_E_TOPOLOGY,
                          "the mesh must be an orientable surface; this one (%s) is not", what);
    return MESHD_OK;
}

static int cmp_point(const void *a, const void *b)
{
    const double *p = a, *q = b;
    return p[0] < q[0] ? -1 : p[0] > q[0] ? 1 : p[1] < q[1] ? -1 : p[1] > q[1];
}

/* Turn a free-boundary layout so that its smallest-area bounding rectangle is axis-aligned,
 * the longer side along u: the texture square is used as fully as the shape allows. The
 * rectangle has a side on the convex hull of the boundary (Freeman and Shapira 1975); the
 * hull comes from Andrew's monotone chain, the sides are all tried (O(h^2), h hull points,
 * capped at 4096 by thinning the boundary). */
static meshd_status align_layout(disk *d, meshd_run *run)
{
    size_t nb = d->nb, step = nb > 4096 ? (nb + 4095) / 4096 : 1, n = 0;
    double *p = meshd_malloc_array(2 * (nb / step + 2), sizeof(double));
    double *h = meshd_malloc_array(4 * (nb / step + 2), sizeof(double));
    if (!p || !h) {
        meshd_free(p);
        meshd_free(h);
        return meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for the layout");
    }
    for (size_t k = 0; k < nb; k += step, n++) memcpy(p + 2 * n, d->uv + 2 * d->loop[k], 2 * sizeof(double));
    qsort(p, n, 2 * sizeof(double), cmp_point);
    size_t k = 0;
    for (int pass = 0; pass < 2; pass++) { /* lower hull, then upper hull */
        size_t base = k;
        for (size_t i = 0; i < n; i++) {
            const double *q = p + 2 * (pass ? n - 1 - i : i);
            while (k >= base + 2 && side(h + 2 * (k - 2), h + 2 * (k - 1), q) <= 0) k--;
            h[2 * k] = q[0], h[2 * k + 1] = q[1], k++;
        }
        k--; /* the last point starts the other chain */
    }
    double best = INFINITY, cosb = 1, sinb = 0;
    for (size_t i = 0; i < k; i++) {
        const double *a = h + 2 * i, *b = h + 2 * ((i + 1) % k);
        double dx = b[0] - a[0], dy = b[1] - a[1], len = hypot(dx, dy);
        if (!(len > 0)) continue;
        double c = dx / len, s = dy / len, lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
        for (size_t j = 0; j < k; j++) {
            double x = c * h[2 * j] + s * h[2 * j + 1], y = -s * h[2 * j] + c * h[2 * j + 1];
            lo[0] = fmin(lo[0], x), hi[0] = fmax(hi[0], x), lo[1] = fmin(lo[1], y), hi[1] = fmax(hi[1], y);
        }
        double area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        if (area < best * (1 - 1e-12)) {
            best = area, cosb = c, sinb = s;
            if (hi[1] - lo[1] > hi[0] - lo[0]) { /* landscape: turn a quarter more */
                double t = cosb;
                cosb = -sinb, sinb = t;
            }
        }
    }
    for (size_t v = 0; v < d->m->vertex_count; v++) {
        double x = d->uv[2 * v], y = d->uv[2 * v + 1];
        d->uv[2 * v] = cosb * x + sinb * y;
        d->uv[2 * v + 1] = -sinb * x + cosb * y;
    }
    meshd_free(p);
    meshd_free(h);
    return MESHD_OK;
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

    double t0 = meshd_now();
    meshd_mesh *work = NULL;     /* the disk: the cut mesh, or a copy of the input */
    int32_t *source = NULL;
    meshd_topology *topo = NULL;
    meshd_adjacency *adj = NULL;
    disk d = {0};
    size_t seam_edges = 0;
    double t_cut = 0;

    meshd_run_stage(run, "topology", 0.0, 0.05);
    if ((st = meshd_topology_compute(in, &topo, run))) goto done;
    if ((st = check_surface(topo, run))) goto done;
    bool is_disk = topo->boundary_loops == 1 && topo->euler_characteristic == 1;
    if (!is_disk) {
        char what[160];
        describe(topo, what, sizeof what);
        if (p->cut == MESHD_CUT_NONE) {
            st = meshd_fail(run, MESHD_E_TOPOLOGY,
                            "cut=none needs a disk (1 boundary loop, Euler characteristic 1); "
                            "this mesh has %s%s; use cut=auto to cut it open",
                            what, topo->boundary_loops == 0 ? " (a closed surface)" : "");
            goto done;
        }
        meshd_run_stage(run, "cut", 0.05, 0.12);
        double tc = meshd_now();
        if ((st = meshd_cut_to_disk(in, &work, &source, &seam_edges, run))) goto done;
        t_cut = meshd_now() - tc;
        meshd_topology_free(topo);
        topo = NULL;
        if ((st = meshd_topology_compute(work, &topo, run))) goto done;
        if (topo->boundary_loops != 1 || topo->euler_characteristic != 1) {
            st = meshd_fail(run, MESHD_E_INTERNAL, "parameterize: the seam did not make a disk");
            goto done;
        }
    } else {
        if (!(work = meshd_mesh_copy(in, run))) {   /* recorded in run */
            st = MESHD_E_NOMEM;
            goto done;
        }
    }
    /* the output's uv replace texture coordinates read from a file */
    meshd_free(work->texcoords);
    meshd_free(work->face_texcoords);
    work->texcoords = NULL;
    work->face_texcoords = NULL;
    work->texcoord_count = 0;

    size_t nv = work->vertex_count;
    if (topo->misoriented_edges) {
        st = meshd_fail(run, MESHD_E_TOPOLOGY,
                        "the faces must be consistently oriented; %zu edges have both their faces "
                        "running them the same way", topo->misoriented_edges);
        goto done;
    }
    d = (disk){.m = work, .loop = topo->loop_vertices, .nb = topo->loop_start[1]};
    if ((st = meshd_vertex_corners(work, &d.cstart, &d.corner, run))) goto done;
    if ((st = meshd_adjacency_build(work, &adj, run))) goto done;
    d.adj = adj;
    double t_topology = meshd_now() - t0 - t_cut;
    d.index = meshd_malloc_array(nv, sizeof(int32_t));
    d.uv = meshd_calloc(2 * nv, sizeof(double));
    if (!d.index || !d.uv) {
        st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for %zu vertices", nv);
        goto done;
    }
    if (p->method == MESHD_PARAM_LSCM) {
        st = solve_lscm(&d, p, run);
        if (!st && p->repair_flips) st = repair_flips(&d, run);
        if (!st) st = align_layout(&d, run);
    } else {
        if (p->boundary == MESHD_BOUNDARY_SQUARE && d.nb < 4) {
            st = meshd_fail_param(run, MESHD_E_TOPOLOGY, "boundary",
                                  "boundary=square needs 4 boundary vertices; this disk has %zu", d.nb);
            goto done;
        }
        for (size_t v = 0; v < nv; v++) d.index[v] = 0;
        for (size_t k = 0; k < d.nb; k++) d.index[d.loop[k]] = -1;
        st = solve_fixed(&d, p->method, p->boundary, run);
    }
    if (st) goto done;
    for (size_t i = 0; i < 2 * nv; i++)
        if (!isfinite(d.uv[i])) {
            st = meshd_fail(run, MESHD_E_SOLVER, "parameterize: the solution is not finite at vertex %zu", i / 2);
            goto done;
        }

    meshd_run_stage(run, "distortion", 0.9, 1.0);
    double t3 = meshd_now();
    double signed_area = 0;
    for (size_t f = 0; f < work->face_count; f++) signed_area += uv_area2(work, d.uv, f);
    normalize_uv(d.uv, nv, signed_area < 0);
    meshd_uv_quality quality;
    double *uv = meshd_mesh_add_field(work, false, "uv", 2, run);
    double *angle = meshd_mesh_add_field(work, false, "angle_distortion", 1, run);
    double *area = meshd_mesh_add_field(work, false, "area_distortion", 1, run);
    double *src = meshd_mesh_add_field(work, false, "source_vertex", 1, run);
    if (!uv || !angle || !area || !src) {
        st = MESHD_E_NOMEM;
        goto done;
    }
    memcpy(uv, d.uv, 2 * nv * sizeof(double));
    for (size_t v = 0; v < nv; v++) src[v] = source ? (double)source[v] : (double)v;
    if ((st = meshd_uv_measure(work, uv, &quality, angle, area, run))) goto done;
    size_t overlaps = 0;
    if ((st = meshd_uv_boundary_overlaps(uv, d.loop, d.nb, &overlaps, run))) goto done;
    double t_distortion = meshd_now() - t3;

    if (stats) {
        double boundary_length = 0;
        for (size_t k = 0; k < d.nb; k++)
            boundary_length += dist3(pos(work, d.loop[k]), pos(work, d.loop[(k + 1) % d.nb]));
        bool fixed = p->method != MESHD_PARAM_LSCM;
        meshd_stats_set_str(stats, "method", method_names[p->method]);
        meshd_stats_set_str(stats, "boundary", fixed ? boundary_names[p->boundary] : "free");
        meshd_stats_set_str(stats, "cut", is_disk ? "none needed" : "seam");
        meshd_stats_set_num(stats, "seam_edges", (double)seam_edges);
        meshd_stats_set_num(stats, "vertices", (double)nv);
        meshd_stats_set_num(stats, "vertices_added", (double)(nv - in->vertex_count));
        meshd_stats_set_num(stats, "boundary_vertices", (double)d.nb);
        meshd_stats_set_num(stats, "boundary_length", boundary_length);
        meshd_stats_set_num(stats, "flipped_triangles", (double)quality.flipped);
        meshd_stats_set_num(stats, "uv_degenerate_triangles", (double)quality.degenerate);
        meshd_stats_set_num(stats, "boundary_overlaps", (double)overlaps);
        meshd_stats_set_num(stats, "angle_distortion_mean", quality.angle_mean);
        meshd_stats_set_num(stats, "angle_distortion_max", quality.angle_max);
        meshd_stats_set_num(stats, "area_distortion_mean", quality.area_mean);
        meshd_stats_set_num(stats, "area_distortion_max", quality.area_max);
        meshd_stats_set_num(stats, "stretch_l2", quality.stretch_l2);
        meshd_stats_set_num(stats, "stretch_linf", quality.stretch_linf);
        if (!fixed) {
            meshd_stats_set_num(stats, "pin_a", d.pins[0]);
            meshd_stats_set_num(stats, "pin_b", d.pins[1]);
            meshd_stats_set_num(stats, "inverse_iterations", (double)d.iterations);
            meshd_stats_set_num(stats, "folds_repaired", (double)d.repaired);
        }
        meshd_stats_set_num(stats, "factor_nnz", (double)d.factor_nnz);
        meshd_stats_set_num(stats, "time_topology_s", t_topology);
        meshd_stats_set_num(stats, "time_cut_s", t_cut);
        meshd_stats_set_num(stats, "time_assemble_s", d.t_assemble);
        meshd_stats_set_num(stats, "time_factorize_s", d.t_factorize);
        meshd_stats_set_num(stats, "time_solve_s", d.t_solve);
        meshd_stats_set_num(stats, "time_solver_s", d.t_factorize + d.t_solve);
        meshd_stats_set_num(stats, "time_distortion_s", t_distortion);
    }
    goto done;
done:
    meshd_topology_free(topo);
    meshd_free(d.cstart);
    meshd_free(d.corner);
    meshd_adjacency_free(adj);
    meshd_free(d.index);
    meshd_free(d.uv);
    meshd_free(d.bw);
    meshd_free(source);
    if (st == MESHD_OK)
        *out = work;
    else
        meshd_mesh_free(work);
    return st;
}
