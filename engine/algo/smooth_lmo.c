/* lmo: Laplacian mesh optimization (Nealen, Igarashi, Sorkine, Alexa, "Laplacian mesh
 * optimization", GRAPHITE 2006), the method "lmo" of the operation "smooth".
 *
 * Per coordinate, the least-squares problem
 *     min  W_L^2 |L x' - b|^2 + W_P^2 |D (x' - x0)|^2
 * i.e. [W_L L; W_P D] x' = [W_L b; W_P D x0] in the least-squares sense, with x0 the
 * positions at the start of the solve and D = diag(w_i) the positional weights.
 *
 * - smoothing mode: L is the row-normalized Laplacian chosen by `weights`, b = 0.
 *   uniform: (L x)_i = mean of the neighbours - x_i.
 *   cotan:   (L x)_i = sum_j w_ij (x_j - x_i) / sum_j w_ij with w_ij = max(cot a + cot b, 0).
 *     The clamp keeps every row a convex combination (negative weights across obtuse pairs
 *     make the system indefinite in spirit and amplify noise); a row whose weights are all
 *     zero (only degenerate or clamped edges) falls back to uniform weights.
 * - triangle-shape mode: L is the row-normalized uniform Laplacian, b = L_cot x0 with the
 *   row-normalized (clamped) cotan Laplacian of the current positions: asking the uniform
 *   Laplacian to reproduce the geometric one moves vertices tangentially toward regular
 *   triangles while the normal component (the shape) is kept.
 * Both normalized Laplacians are in units of length, like the positions, so W_L and W_P
 * are dimensionless and the result scales with the mesh.
 *
 * Positional weights: 1 (constant), or (curvature) w_i = 1 + 10 min(|H_i| e, 1) with H the
 * cotan mean curvature of the positions at the start of the call and e the mean edge length:
 * |H| e is scale-free (about the turning angle per edge), so a crease (|H| e >= 1) is held
 * 11 times as strongly as a flat region, whatever the size of the mesh; the clamp keeps one
 * spike from dominating.
 *
 * Fixed vertices are eliminated: only free vertices are unknowns, the fixed ones' columns
 * move to the right-hand side, so they stay exactly where they are.
 *
 * The matrix (L from the positions at the start of the call, D) is assembled and factored
 * once; each of the `iterations` solves only rebuilds the right-hand side from the current
 * positions (x0, and b in shape mode). */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "alloc.h"
#include "algo/curvature.h"
#include "halfedge.h"
#include "algo/smooth_lmo.h"
#include "solve/laplacian.h"
#include "solve/sparse.h"

/* Row-normalized weights per adjacency slot (solve/laplacian.h): uniform (1 / valence), or
 * the cotan weights of the positions x with each edge's sum clamped at 0, normalized by
 * their row sum (uniform where the sum is zero). */
static meshd_status normalized_weights(const meshd_mesh *m, const meshd_adjacency *a,
                                       const double *x, bool cotan, double *w, meshd_run *run)
{
    meshd_laplacian_options lo = {.weights = cotan ? MESHD_WEIGHTS_COTAN : MESHD_WEIGHTS_UNIFORM,
                                  .clamp = MESHD_CLAMP_SUM, .normalize_rows = true, .positions = x};
    return meshd_laplacian_edge_weights(m, a, &lo, w, run);
}

/* w_i = 1 + 10 min(|H_i| e, 1) from the cotan mean curvature of positions x. The curvature
 * module runs on a private copy of the run (same cancel flag and deadline, no progress
 * callback) so that its own stages do not move this method's progress. */
static meshd_status curvature_weights(const meshd_smooth_state *s, const double *x, double *d,
                                      meshd_run *run)
{
    meshd_status st = MESHD_OK;
    meshd_mesh *cur = NULL, *curv = NULL;
    meshd_run sub;
    meshd_run_init(&sub);
    if (run) {
        sub.cancel = run->cancel;
        sub.deadline = run->deadline;
    }
    if (!(cur = meshd_mesh_with_positions(s->mesh, x, &sub))) {
        st = sub.status != MESHD_OK ? sub.status : MESHD_E_NOMEM;
        goto done;
    }
    meshd_curvature_params cp;
    meshd_curvature_params_init(&cp);
    cp.method = MESHD_CURVATURE_COTAN;
    if ((st = meshd_curvature(cur, &cp, &curv, NULL, &sub)) != MESHD_OK) goto done;
    const meshd_field *h = meshd_mesh_field(curv, false, "mean_curvature");
    if (!h) {
        st = meshd_fail(&sub, MESHD_E_INTERNAL, "lmo: the curvature has no mean_curvature");
        goto done;
    }
    for (size_t v = 0; v < s->mesh->vertex_count; v++) {
        double k = fabs(h->data[v]) * s->mean_edge;
        d[v] = 1.0 + 10.0 * (k < 1.0 ? k : 1.0); /* a NaN H (never expected) gives 11 */
    }
done:
    if (st != MESHD_OK) meshd_fail(run, st, "lmo curvature weights: %s", sub.message);
    meshd_mesh_free(cur);
    meshd_mesh_free(curv);
    return st;
}

meshd_status meshd_smooth_lmo(meshd_smooth_state *s, const meshd_smooth_params *p,
                              meshd_run *run)
{
    meshd_status st = MESHD_OK;
    const meshd_mesh *m = s->mesh;
    size_t nv = m->vertex_count;
    meshd_adjacency *own_adj = NULL;
    const meshd_adjacency *adj = s->adj;
    double *wl = NULL, *wc = NULL, *d = NULL, *xw = NULL, *rhs = NULL, *sol = NULL;
    int32_t *col = NULL;
    size_t *row_vertex = NULL;
    meshd_triplets *t = NULL;
    meshd_sparse *A = NULL;
    meshd_lsq *ls = NULL;
    double t_assemble = 0, t_factor = 0, t_solve = 0, t0;

    const double WL = p->smoothness_weight, WP = p->position_weight;
    if (p->iterations == 0 || nv == 0) return MESHD_OK;

    /* the caller's stage, subdivided among this method's phases */
    meshd_run_scope scope = meshd_run_enter(run);
    unsigned done_iterations = 0;
    const bool shape = p->lmo_mode == MESHD_LMO_SHAPE;
    const bool cotan_l = !shape && p->weights == MESHD_WEIGHTS_COTAN;

    t0 = meshd_now();
    meshd_run_substage(&scope, "lmo assemble", 0, 0.15);
    if (!adj && (st = meshd_adjacency_build(m, &own_adj, run))) goto done;
    if (!adj) adj = own_adj;
    size_t slots = adj->start[nv];
    if (!(wl = meshd_malloc_array(slots ? slots : 1, sizeof *wl)) ||
        (shape && !(wc = meshd_malloc_array(slots ? slots : 1, sizeof *wc))) ||
        !(d = meshd_malloc_array(nv, sizeof *d)) ||
        !(xw = meshd_malloc_array(3 * nv, sizeof *xw)) ||
        !(col = meshd_malloc_array(nv, sizeof *col)) ||
        !(row_vertex = meshd_malloc_array(nv, sizeof *row_vertex))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "lmo: out of memory for %zu vertices", nv);
        goto done;
    }
    /* work on a copy: s->x changes only when every iteration succeeded */
    memcpy(xw, s->x, 3 * nv * sizeof *xw);

    size_t nfree = 0;
    for (size_t v = 0; v < nv; v++)
        col[v] = s->fixed && s->fixed[v] ? -1 : (int32_t)nfree++;
    if (nfree == 0) goto done; /* everything fixed: nothing moves */

    if ((st = normalized_weights(m, adj, xw, cotan_l, wl, run)) != MESHD_OK) goto done;
    for (size_t v = 0; v < nv; v++) d[v] = 1.0;
    if (p->position_weighting == MESHD_POSITION_CURVATURE &&
        (st = curvature_weights(s, xw, d, run)) != MESHD_OK)
        goto done;

    /* Laplacian rows: one per vertex with a neighbour and a free unknown in its row */
    size_t nl = 0, entries = 0;
    for (size_t v = 0; v < nv; v++) {
        size_t deg = adj->start[v + 1] - adj->start[v];
        bool any_free = deg > 0 && col[v] >= 0;
        for (size_t k = adj->start[v]; k < adj->start[v + 1] && !any_free; k++)
            any_free = col[adj->neighbor[k]] >= 0;
        if (any_free) {
            row_vertex[nl++] = v;
            entries += deg + 1;
        }
    }
    size_t nrow = nl + nfree;
    if (!(t = meshd_triplets_create(nrow, nfree, entries + nfree, run))) {
        st = MESHD_E_NOMEM;   /* recorded in run */
        goto done;
    }
    for (size_t r = 0; r < nl; r++) {
        if ((st = meshd_run_poll(run, r, nl)) != MESHD_OK) goto done;
        size_t v = row_vertex[r];
        if (col[v] >= 0) meshd_triplets_add(t, r, (size_t)col[v], -WL);
        for (size_t k = adj->start[v]; k < adj->start[v + 1]; k++) {
            int32_t j = adj->neighbor[k];
            if (col[j] >= 0) meshd_triplets_add(t, r, (size_t)col[j], WL * wl[k]);
        }
    }
    for (size_t v = 0; v < nv; v++)
        if (col[v] >= 0) meshd_triplets_add(t, nl + (size_t)col[v], (size_t)col[v], WP * d[v]);
    if ((st = meshd_sparse_from_triplets(t, &A, run)) != MESHD_OK) goto done;
    meshd_triplets_free(t);
    t = NULL;
    if (!(rhs = meshd_malloc_array(3 * nrow, sizeof *rhs)) ||
        !(sol = meshd_malloc_array(3 * nfree, sizeof *sol))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "lmo: out of memory for %zu equations", nrow);
        goto done;
    }
    t_assemble += meshd_now() - t0;

    /* Normal equations through CHOLMOD rather than SPQR: the positional rows make A^T A
     * (= W_L^2 L^T L + W_P^2 D^2) safely positive definite and well conditioned for the
     * moderate weights this method uses, its Cholesky factor is smaller and faster than a QR
     * of the tall A, and the one factor serves x, y, z and every iteration. */
    meshd_run_substage(&scope, "lmo factorize", 0.15, 0.5);
    t0 = meshd_now();
    st = meshd_lsq_factor(A, MESHD_LSQ_NORMAL, &ls, run);
    t_factor += meshd_now() - t0;
    if (st != MESHD_OK) goto done;

    for (unsigned it = 0; it < p->iterations; it++) {
        /* a slice per iteration: the shape weights' polls within it keep progress growing */
        meshd_run_substage(&scope, "lmo solve", 0.5 + 0.5 * it / p->iterations,
                           0.5 + 0.5 * (it + 1) / p->iterations);
        if ((st = meshd_run_poll(run, 0, 1)) != MESHD_OK) goto done;
        t0 = meshd_now();
        if (shape && (st = normalized_weights(m, adj, xw, true, wc, run)) != MESHD_OK) goto done;
        for (size_t r = 0; r < nl; r++) {
            size_t v = row_vertex[r];
            for (int c = 0; c < 3; c++) {
                double b = 0;
                if (shape) { /* b = L_cot x (current positions) */
                    b = -xw[3 * v + c];
                    for (size_t k = adj->start[v]; k < adj->start[v + 1]; k++)
                        b += wc[k] * xw[3 * (size_t)adj->neighbor[k] + c];
                }
                /* the fixed unknowns' columns, on the right-hand side */
                if (col[v] < 0) b += xw[3 * v + c];
                for (size_t k = adj->start[v]; k < adj->start[v + 1]; k++) {
                    int32_t j = adj->neighbor[k];
                    if (col[j] < 0) b -= wl[k] * xw[3 * (size_t)j + c];
                }
                rhs[c * nrow + r] = WL * b;
            }
        }
        for (size_t v = 0; v < nv; v++)
            if (col[v] >= 0)
                for (int c = 0; c < 3; c++)
                    rhs[c * nrow + nl + (size_t)col[v]] = WP * d[v] * xw[3 * v + c];
        t_assemble += meshd_now() - t0;

        t0 = meshd_now();
        st = meshd_lsq_solve(ls, rhs, 3, sol, run);
        t_solve += meshd_now() - t0;
        if (st != MESHD_OK) goto done;
        for (size_t v = 0; v < nv; v++) {
            if (col[v] < 0) continue;
            for (int c = 0; c < 3; c++) {
                double y = sol[c * nfree + (size_t)col[v]];
                if (!isfinite(y)) {
                    st = meshd_fail(run, MESHD_E_SOLVER,
                                    "lmo: non-finite position at vertex %zu in iteration %u", v,
                                    it + 1);
                    goto done;
                }
                xw[3 * v + c] = y;
            }
        }
        done_iterations++;
    }
    if ((st = meshd_run_poll(run, p->iterations, p->iterations)) != MESHD_OK) goto done;
    meshd_stats_set_num(s->stats, "time_assemble_s", t_assemble);
    meshd_stats_set_num(s->stats, "time_factorize_s", t_factor);
    meshd_stats_set_num(s->stats, "time_solve_s", t_solve);
    memcpy(s->x, xw, 3 * nv * sizeof *xw);
    s->iterations_run += done_iterations;

done:
    s->solver_time += t_factor + t_solve;
    meshd_run_leave(&scope);
    meshd_lsq_free(ls);
    meshd_sparse_free(A);
    meshd_triplets_free(t);
    meshd_free(sol);
    meshd_free(rhs);
    meshd_free(row_vertex);
    meshd_free(col);
    meshd_free(xw);
    meshd_free(d);
    meshd_free(wc);
    meshd_free(wl);
    meshd_adjacency_free(own_adj);
    return st;
}
