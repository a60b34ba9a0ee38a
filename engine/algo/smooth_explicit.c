#include "algo/smooth_explicit.h"

#include <math.h>
#include <string.h>

#include "alloc.h"

double meshd_smooth_taubin_mu(const meshd_smooth_params *p)
{
    return p->mu != 0 ? p->mu : 1.0 / (p->pass_band - 1.0 / p->lambda);
}

/* One step x <- x + factor L x on the free vertices, with w the row-normalized weights of
 * the current positions (each row sums to 1) and lx 3V scratch. */
static void step(meshd_smooth_state *s, const meshd_adjacency *adj, const double *w,
                 double factor, double *lx)
{
    size_t nv = s->mesh->vertex_count;
    for (size_t v = 0; v < nv; v++) {
        double sum[3] = {0, 0, 0};
        for (uint32_t k = adj->start[v]; k < adj->start[v + 1]; k++)
            for (int c = 0; c < 3; c++)
                sum[c] += w[k] * (s->x[3 * (size_t)adj->neighbor[k] + c] - s->x[3 * v + c]);
        for (int c = 0; c < 3; c++) lx[3 * v + c] = sum[c];
    }
    for (size_t v = 0; v < nv; v++) {
        if (s->fixed && s->fixed[v]) continue;
        for (int c = 0; c < 3; c++) s->x[3 * v + c] += factor * lx[3 * v + c];
    }
}

/* One step with the robust Laplacian of the current positions: its weights are an edge
 * list (intrinsic flips can join vertices that share no mesh edge), normalized per vertex
 * by their sum as the cotan ones are. lx 3V, wsum V scratch. */
static meshd_status robust_step(meshd_smooth_state *s, double factor, double *lx, double *wsum,
                                meshd_run *run)
{
    size_t nv = s->mesh->vertex_count;
    meshd_laplacian_edges e = {0};
    meshd_status st = meshd_laplacian_robust(s->mesh, s->x, &e, run);
    if (st) return st;
    memset(lx, 0, 3 * nv * sizeof *lx);
    memset(wsum, 0, nv * sizeof *wsum);
    for (size_t k = 0; k < e.count; k++) {
        size_t i = (size_t)e.i[k], j = (size_t)e.j[k];
        for (int c = 0; c < 3; c++) {
            double d = e.w[k] * (s->x[3 * j + c] - s->x[3 * i + c]);
            lx[3 * i + c] += d;
            lx[3 * j + c] -= d;
        }
        wsum[i] += e.w[k];
        wsum[j] += e.w[k];
    }
    meshd_laplacian_edges_free(&e);
    for (size_t v = 0; v < nv; v++) {
        if ((s->fixed && s->fixed[v]) || !(wsum[v] > 0)) continue;
        for (int c = 0; c < 3; c++) s->x[3 * v + c] += factor * lx[3 * v + c] / wsum[v];
    }
    return MESHD_OK;
}

meshd_status meshd_smooth_explicit(meshd_smooth_state *s, const meshd_smooth_params *p,
                                   meshd_run *run)
{
    const meshd_adjacency *adj = s->adj;
    size_t nv = s->mesh->vertex_count, slots = adj->start[nv];
    double *lx = meshd_malloc_array(nv ? nv : 1, 3 * sizeof(double));
    double *w = meshd_malloc_array((slots > nv ? slots : nv) + 1, sizeof(double));
    uint32_t *corner_slots = NULL;
    meshd_status st = MESHD_OK;
    if (!lx || !w) {
        st = meshd_fail(run, MESHD_E_NOMEM, "smooth: out of memory for %zu vertices", nv);
        goto done;
    }
    bool cotan = p->weights == MESHD_WEIGHTS_COTAN;
    /* cotan weights are rebuilt every step: look their slots up once */
    if (cotan && (st = meshd_adjacency_corner_slots(s->mesh, adj, &corner_slots, run))) goto done;
    /* cotan: each corner's cot clamped at 0, normalized by the row sum, so every step is a
     * convex combination like the umbrella (which it equals on a regular mesh) and
     * lambda <= 1 is stable at any triangle size. An area-normalized operator with one
     * global step is not: its stable step scales with the local edge length squared, and a
     * region of small triangles (spot's horns) blows up. */
    meshd_laplacian_options lo = {.weights = p->weights, .clamp = MESHD_CLAMP_EACH,
                                  .normalize_rows = true, .positions = s->x,
                                  .corner_slots = corner_slots};
    bool taubin = p->method == MESHD_SMOOTH_TAUBIN;
    double mu = meshd_smooth_taubin_mu(p);
    if (taubin) meshd_stats_set_num(s->stats, "mu", mu);
    /* an iteration is one step (laplacian) or two (taubin: lambda, then mu); each step is a
     * slice of the caller's stage, so the builder's polls within it keep the progress
     * growing */
    const double factor[2] = {p->lambda, mu};
    const unsigned nsteps = taubin ? 2 : 1, total = p->iterations * nsteps;
    meshd_run_scope scope = meshd_run_enter(run);
    for (unsigned k = 0; k < total && !st; k++) {
        meshd_run_substage(&scope, scope.stage, (double)k / total, (double)(k + 1) / total);
        if ((st = meshd_run_poll(run, 0, 1))) break;
        if (p->weights == MESHD_WEIGHTS_ROBUST) {
            if ((st = robust_step(s, factor[k % nsteps], lx, w, run))) break;
        } else {
            /* uniform weights do not depend on the positions: built once */
            if ((k == 0 || cotan) && (st = meshd_laplacian_edge_weights(s->mesh, adj, &lo, w, run))) break;
            step(s, adj, w, factor[k % nsteps], lx);
        }
        if (k % nsteps == nsteps - 1) s->iterations_run = k / nsteps + 1;
    }
    meshd_run_leave(&scope);
    if (st) goto done;
    for (size_t i = 0; i < 3 * nv; i++)
        if (!isfinite(s->x[i])) {
            st = meshd_fail(run, MESHD_E_SOLVER,
                            "explicit smoothing diverged (non-finite positions): lower lambda, "
                            "or use method=implicit, which is stable for any time step");
            goto done;
        }
    st = meshd_run_poll(run, p->iterations, p->iterations);
done:
    meshd_free(lx);
    meshd_free(w);
    meshd_free(corner_slots);
    return st;
}
