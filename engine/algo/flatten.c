/* flatten: the linear solvers of parameterize, on one disk (see flatten.h). */
#include "algo/flatten.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "algo/abf.h"
#include "alloc.h"
#include "halfedge.h"
#include "solve/laplacian.h"
#include "solve/sparse.h"
#include "vec3.h"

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
    size_t abf_steps, abf_factorizations, abf_damped;
    double abf_residual, t_abf;
    bool abf_fallback;        /* abf: laid out from the 3D angles */
    bool abf_layout;          /* abf: LSCM runs second, after the angles */
    meshd_run_scope scope;    /* the caller's stage, split into assemble, factorize, solve */
} disk;

static const double *pos(const meshd_mesh *m, int32_t v)
{
    return m->positions + 3 * (size_t)v;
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
        s[k + 1] = s[k] + meshd_dist3(pos(d->m, d->loop[k]), pos(d->m, d->loop[(k + 1) % nb]));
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
        double a = q[2 * l], r = meshd_dist3(pos(m, ring[l]), x);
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
            double r = meshd_dist3(pos(d->m, (int32_t)v), pos(d->m, adj->neighbor[s]));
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
            .weights = method == MESHD_PARAM_TUTTE ? MESHD_WEIGHTS_UNIFORM : MESHD_WEIGHTS_COTAN,
            .mollify = true};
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
            double lj = meshd_dist3(pi, pj), ll = meshd_dist3(pi, pl);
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
    meshd_run_substage(&d->scope, "assemble", 0, 0.25);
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

    meshd_run_substage(&d->scope, "factorize", 0.25, 0.85);
    if (symmetric) {
        if ((st = meshd_cholesky_analyze(a, &ch, run)) || (st = meshd_cholesky_factorize(ch, a, run)))
            goto done;
        d->factor_nnz = meshd_cholesky_factor_nnz(ch);
    } else if ((st = meshd_lu_factor(a, &lu, run))) {
        goto done;
    }
    double t2 = meshd_now();
    d->t_factorize += t2 - t1;
    meshd_run_substage(&d->scope, "solve", 0.85, 1);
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
                double e = meshd_dist3(pos(m, d->loop[i]), pos(m, d->loop[j]));
                if (e > best) best = e, best_i = i, best_j = j;
            }
    } else {
        size_t from = 0;
        for (int sweep = 0; sweep < 4; sweep++) {
            size_t far = from;
            double fd = -1;
            for (size_t j = 0; j < nb; j++) {
                double e = meshd_dist3(pos(m, d->loop[from]), pos(m, d->loop[j]));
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
/* LSCM's stages within the disk's share of progress: after ABF++'s angles (the first half)
 * when it lays those out. */
static void lscm_stage(const disk *d, const char *name, double a, double b)
{
    double from = d->abf_layout ? 0.5 : 0;
    meshd_run_substage(&d->scope, name, from + (1 - from) * a, from + (1 - from) * b);
}

/* The cotan weights of the triangles' angles (3 per face): w(i, j) = 1/2 sum of the
 * cotangents of the angles opposite edge ij, as meshd_laplacian_edge_weights gives them
 * for the 3D angles. */
static void angle_weights(const disk *d, const double *angles, double *w)
{
    const meshd_mesh *m = d->m;
    for (size_t f = 0; f < m->face_count; f++)
        for (int k = 0; k < 3; k++) {
            int32_t i = m->faces[3 * f + (k + 1) % 3], j = m->faces[3 * f + (k + 2) % 3];
            double c = 0.5 / tan(angles[3 * f + k]);
            w[meshd_adjacency_slot(d->adj, i, j)] += c;
            w[meshd_adjacency_slot(d->adj, j, i)] += c;
        }
}

/* LSCM; with angles (ABF++'s, 3 per face) the energy is that of the triangles with those
 * angles rather than the 3D ones (the paper's reconstruction). */
static meshd_status solve_lscm(disk *d, const meshd_param_params *p, const double *angles, meshd_run *run)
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
    d->uv[2 * pb] = meshd_dist3(pos(m, pa), pos(m, pb));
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
    lscm_stage(d, "assemble", 0, 0.25);
    /* mollified: needles (as quantization makes) keep the system definite */
    meshd_laplacian_options cotan = {.weights = MESHD_WEIGHTS_COTAN, .mollify = true};
    if (angles) angle_weights(d, angles, w);
    else if ((st = meshd_laplacian_edge_weights(m, adj, &cotan, w, run))) goto done;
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
            d->bw[k] = 0.5 * (meshd_dist3(pk, pos(m, d->loop[(k + 1) % d->nb])) +
                              meshd_dist3(pk, pos(m, d->loop[(k + d->nb - 1) % d->nb])));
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
    lscm_stage(d, "factorize", 0.25, 0.85);
    if ((st = meshd_cholesky_analyze(a, &ch, run)) || (st = meshd_cholesky_factorize(ch, a, run)))
        goto done;
    d->factor_nnz = meshd_cholesky_factor_nnz(ch);
    double t2 = meshd_now();
    d->t_factorize += t2 - t1;
    lscm_stage(d, "solve", 0.85, 1);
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

static size_t count_folds(const meshd_mesh *m, const double *uv)
{
    size_t n = 0;
    for (size_t f = 0; f < m->face_count; f++) n += meshd_uv_area2(m, uv, f) < 0;
    return n;
}


/* Clip the convex polygon in (n points) to the left of a -> b; returns the new count. */
static size_t clip_left(const double *in, size_t n, const double *a, const double *b, double *out)
{
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        const double *p = in + 2 * i, *q = in + 2 * ((i + 1) % n);
        double sp = meshd_uv_side(a, b, p), sq = meshd_uv_side(a, b, q);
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
            for (int c = 0; c < 3 && meshd_uv_area2(m, d->uv, f) < 0; c++) {
                int r = move_into_kernel(m, d->uv, m->faces[3 * f + c], d->cstart, d->corner, &kb);
                if (r < 0) {
                    meshd_free(kb.data);
                    return meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory repairing folds");
                }
                moved |= r > 0;
            }
        if (!moved) break;
    }
    size_t after = count_folds(m, d->uv);
    d->repaired = after < before ? before - after : 0;
    meshd_free(kb.data);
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
            while (k >= base + 2 && meshd_uv_side(h + 2 * (k - 2), h + 2 * (k - 1), q) <= 0) k--;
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


/* ABF++'s angles of the disk into *angles (3 per face), or NULL where they are not usable
 * (not converged, or an angle outside (0, pi)): the layout then takes the 3D angles, as
 * LSCM, and the disk is counted as a fallback. */
static meshd_status abf_angles(disk *d, const meshd_param_params *p, double **angles, meshd_run *run)
{
    const meshd_mesh *m = d->m;
    double t0 = meshd_now();
    double *a = meshd_malloc_array(3 * m->face_count, sizeof(double));
    bool *boundary = meshd_calloc(m->vertex_count, sizeof(bool));
    meshd_status st = a && boundary ? MESHD_OK
                                    : meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for the angles");
    for (size_t k = 0; !st && k < d->nb; k++) boundary[d->loop[k]] = true;
    meshd_abf_report r = {0};
    if (!st) {
        meshd_run_substage(&d->scope, "angles", 0, 0.5);
        st = meshd_abf_angles(m, d->adj, d->cstart, d->corner, boundary, (size_t)p->abf_max_steps, a, &r, run);
        if (st == MESHD_E_SOLVER) { /* a degenerate disk: its 3D angles */
            meshd_run_clear(run);
            st = MESHD_OK;
            r.converged = false;
        }
    }
    bool usable = !st && r.converged;
    for (size_t c = 0; usable && c < 3 * m->face_count; c++) usable = a[c] > 0 && a[c] < M_PI;
    d->abf_steps += r.iterations;
    d->abf_factorizations += r.factorizations;
    d->abf_damped += r.damped;
    d->abf_residual = fmax(d->abf_residual, r.residual);
    d->abf_fallback = !st && !usable;
    d->t_factorize += r.t_factorize;
    d->t_abf += meshd_now() - t0;
    meshd_free(boundary);
    if (usable) *angles = a;
    else meshd_free(a);
    return st;
}

meshd_status meshd_flatten_disk(const meshd_mesh *m, const int32_t *loop, size_t nb,
                                const meshd_param_params *p, double *uv,
                                meshd_flatten_report *rep, meshd_run *run)
{
    size_t nv = m->vertex_count;
    disk d = {.m = m, .loop = loop, .nb = nb, .pins = {-1, -1}, .scope = meshd_run_enter(run)};
    meshd_adjacency *adj = NULL;
    meshd_status st;
    if ((st = meshd_vertex_corners(m, &d.cstart, &d.corner, run))) goto done;
    if ((st = meshd_adjacency_build(m, &adj, run))) goto done;
    d.adj = adj;
    d.index = meshd_malloc_array(nv, sizeof(int32_t));
    d.uv = meshd_calloc(2 * nv, sizeof(double));
    if (!d.index || !d.uv) {
        st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for %zu vertices", nv);
        goto done;
    }
    if (p->method == MESHD_PARAM_ABF) {
        double *angles = NULL;
        d.abf_layout = true;
        st = abf_angles(&d, p, &angles, run);
        if (!st) st = solve_lscm(&d, p, angles, run);
        meshd_free(angles);
        if (!st && p->repair_flips) st = repair_flips(&d, run);
        if (!st) st = align_layout(&d, run);
    } else if (p->method == MESHD_PARAM_LSCM) {
        st = solve_lscm(&d, p, NULL, run);
        if (!st && p->repair_flips) st = repair_flips(&d, run);
        if (!st) st = align_layout(&d, run);
    } else {
        if (p->boundary == MESHD_BOUNDARY_SQUARE && nb < 4) {
            st = meshd_fail_param(run, MESHD_E_TOPOLOGY, "boundary",
                                  "boundary=square needs 4 boundary vertices; this disk has %zu", nb);
            goto done;
        }
        for (size_t v = 0; v < nv; v++) d.index[v] = 0;
        for (size_t k = 0; k < nb; k++) d.index[loop[k]] = -1;
        st = solve_fixed(&d, p->method, p->boundary, run);
    }
    if (st) goto done;
    for (size_t i = 0; i < 2 * nv; i++)
        if (!isfinite(d.uv[i])) {
            st = meshd_fail(run, MESHD_E_SOLVER, "parameterize: the solution is not finite at vertex %zu", i / 2);
            goto done;
        }
    memcpy(uv, d.uv, 2 * nv * sizeof(double));
    rep->t_assemble += d.t_assemble;
    rep->t_factorize += d.t_factorize;
    rep->t_solve += d.t_solve;
    rep->factor_nnz += d.factor_nnz;
    rep->iterations += d.iterations;
    rep->repaired += d.repaired;
    rep->abf_steps += d.abf_steps;
    rep->abf_factorizations += d.abf_factorizations;
    rep->abf_damped += d.abf_damped;
    rep->abf_residual = fmax(rep->abf_residual, d.abf_residual);
    rep->abf_fallbacks += d.abf_fallback;
    rep->t_abf += d.t_abf;
    rep->pins[0] = d.pins[0];
    rep->pins[1] = d.pins[1];
done:
    meshd_run_leave(&d.scope);
    meshd_free(d.cstart);
    meshd_free(d.corner);
    meshd_adjacency_free(adj);
    meshd_free(d.index);
    meshd_free(d.uv);
    meshd_free(d.bw);
    return st;
}
