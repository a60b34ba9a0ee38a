/* smooth_implicit: implicit fairing, the method "implicit" of the operation "smooth".
 *
 * Desbrun, Meyer, Schröder, Barr, "Implicit fairing of irregular meshes using diffusion
 * and curvature flow", SIGGRAPH 1999: backward Euler steps  (M - h L) x' = M x.
 * - cotan weights: L the cotan Laplacian and M the mixed Voronoi areas, both of the
 *   current positions (curvature flow, §5), rebuilt every step; the pattern never
 *   changes, so the system is analyzed once and refactorized per step;
 *   h = time_step * mean_edge^2.
 * - uniform weights: L the graph Laplacian and M = diag(valence), so that M^-1 L is the
 *   umbrella operator (§4) and h = time_step is dimensionless; factorized once.
 * - robust weights: L the robust Laplacian of the current positions (solve/laplacian.h,
 *   Sharp and Crane 2020) and M its lumped areas; its weights are never negative, so the
 *   system is positive definite on any mesh. Its pattern follows the intrinsic flips, so
 *   every step is analyzed anew. With cotan weights, a step whose system is not positive
 *   definite (the mesh degenerated under the flow: non-manifold spots, slivers) is redone
 *   with the robust operator, and so are the steps after it; the stat "laplacian" says so.
 * Fixed vertices (and vertices in no face, which no Laplacian moves) are eliminated: the
 * unknowns are the free vertices, renumbered in order, and the fixed ones' columns go to
 * the right-hand side, so the system stays symmetric positive definite.
 * The weights and mixed areas come from solve/laplacian.h for the current positions; the
 * eliminated system is assembled here from them, without extracting blocks of L. */
#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <string.h>

#include "alloc.h"
#include "halfedge.h"
#include "algo/smooth_implicit.h"
#include "solve/laplacian.h"

struct fairing {
    const meshd_mesh *m;
    const meshd_adjacency *adj;
    const double *x;          /* current positions, interleaved */
    double *w;                /* cotan: Laplacian weights per adjacency slot */
    uint32_t *corner_slots;   /* the slots of each face corner's edge (cotan) */
    size_t nv, nfree;
    int32_t *index;           /* nv: free index, or -1 for a fixed (eliminated) vertex */
    double h;
    double *mass;             /* nv: mixed areas (cotan) or valences (uniform) */
    double *b;                /* nfree x 3, column-major */
    meshd_triplets *t;        /* the system, upper triangle */
    meshd_laplacian_edges frozen; /* the input's robust operator, once the mesh collapsed */
};

/* The edge (i, j) with weight w of h L: into A = M - h L (free-free and diagonal parts)
 * and, when one end is fixed, its column into the right-hand side (b may be NULL). */
static void couple(struct fairing *fw, int32_t i, int32_t j, double hw, double *b)
{
    int32_t fi = fw->index[i], fj = fw->index[j];
    size_t n = fw->nfree;
    /* a failed add is recorded in the list and reported by the conversion */
    if (fi >= 0) {
        meshd_triplets_add(fw->t, (size_t)fi, (size_t)fi, hw);
        if (fj < 0 && b)
            for (int c = 0; c < 3; c++) b[c * n + (size_t)fi] += hw * fw->x[3 * (size_t)j + c];
    }
    if (fj >= 0) {
        meshd_triplets_add(fw->t, (size_t)fj, (size_t)fj, hw);
        if (fi < 0 && b)
            for (int c = 0; c < 3; c++) b[c * n + (size_t)fj] += hw * fw->x[3 * (size_t)i + c];
    }
    if (fi >= 0 && fj >= 0)
        meshd_triplets_add(fw->t, (size_t)(fi < fj ? fi : fj), (size_t)(fi < fj ? fj : fi), -hw);
}

/* The mass part of the system and of the right-hand side: A_ii = M_ii, b_i = M_ii x_i. */
static void add_mass(struct fairing *fw, double *b)
{
    for (size_t v = 0; v < fw->nv; v++) {
        int32_t fv = fw->index[v];
        if (fv < 0) continue;
        meshd_triplets_add(fw->t, (size_t)fv, (size_t)fv, fw->mass[v]);
        if (b)
            for (int c = 0; c < 3; c++) b[c * fw->nfree + (size_t)fv] = fw->mass[v] * fw->x[3 * v + c];
    }
}

/* The cotan system of the current positions and its right-hand side. The entries added
 * depend only on the edges and the fixed set (zeros are stored too), so the pattern is
 * the same every step. */
static meshd_status assemble_cotan(struct fairing *fw, meshd_sparse **a, meshd_run *run)
{
    const meshd_mesh *m = fw->m;
    const meshd_adjacency *adj = fw->adj;
    meshd_mesh view = *m; /* borrowed connectivity, current positions; never freed */
    view.positions = (double *)fw->x;
    meshd_vertex_geometry(&view, NULL, fw->mass, NULL, NULL);
    meshd_laplacian_options lo = {.weights = MESHD_WEIGHTS_COTAN, .positions = fw->x,
                                  .corner_slots = fw->corner_slots};
    meshd_status st = meshd_laplacian_edge_weights(m, adj, &lo, fw->w, run);
    if (st) return st;
    meshd_triplets_clear(fw->t);
    add_mass(fw, fw->b);
    for (size_t v = 0; v < fw->nv; v++)
        for (uint32_t e = adj->start[v]; e < adj->start[v + 1]; e++)
            if ((size_t)adj->neighbor[e] > v) couple(fw, (int32_t)v, adj->neighbor[e], fw->h * fw->w[e], fw->b);
    return meshd_sparse_from_triplets_sym(fw->t, a, run);
}

/* The robust system of the current positions and its right-hand side: masses and weights
 * of the intrinsic Delaunay cover. */
static meshd_status assemble_robust(struct fairing *fw, meshd_sparse **a, meshd_run *run)
{
    meshd_laplacian_edges e = {0};
    meshd_status st = meshd_laplacian_robust(fw->m, fw->x, &e, run);
    if (st) return st;
    memcpy(fw->mass, e.mass, fw->nv * sizeof *fw->mass);
    meshd_triplets_clear(fw->t);
    add_mass(fw, fw->b);
    for (size_t k = 0; k < e.count; k++) couple(fw, e.i[k], e.j[k], fw->h * e.w[k], fw->b);
    meshd_laplacian_edges_free(&e);
    return meshd_sparse_from_triplets_sym(fw->t, a, run);
}

/* The system of the input's robust operator (once): its masses and weights, fixed. */
static meshd_status assemble_frozen(struct fairing *fw, meshd_sparse **a, meshd_run *run)
{
    const meshd_laplacian_edges *e = &fw->frozen;
    memcpy(fw->mass, e->mass, fw->nv * sizeof *fw->mass);
    meshd_triplets_clear(fw->t);
    add_mass(fw, NULL);
    for (size_t k = 0; k < e->count; k++) couple(fw, e->i[k], e->j[k], fw->h * e->w[k], NULL);
    return meshd_sparse_from_triplets_sym(fw->t, a, run);
}

/* Its right-hand side of the current positions: M x + h (columns of the fixed). */
static void rhs_frozen(struct fairing *fw)
{
    const meshd_laplacian_edges *e = &fw->frozen;
    size_t n = fw->nfree;
    for (size_t v = 0; v < fw->nv; v++) {
        int32_t fv = fw->index[v];
        if (fv >= 0)
            for (int c = 0; c < 3; c++) fw->b[c * n + (size_t)fv] = fw->mass[v] * fw->x[3 * v + c];
    }
    for (size_t k = 0; k < e->count; k++) {
        int32_t fi = fw->index[e->i[k]], fj = fw->index[e->j[k]];
        double hw = fw->h * e->w[k];
        if (fi >= 0 && fj < 0)
            for (int c = 0; c < 3; c++) fw->b[c * n + (size_t)fi] += hw * fw->x[3 * (size_t)e->j[k] + c];
        if (fj >= 0 && fi < 0)
            for (int c = 0; c < 3; c++) fw->b[c * n + (size_t)fj] += hw * fw->x[3 * (size_t)e->i[k] + c];
    }
}

/* The uniform system (once): A = D - h L_graph on the free vertices. */
static meshd_status assemble_uniform(struct fairing *fw, const meshd_adjacency *adj,
                                     meshd_sparse **a, meshd_run *run)
{
    meshd_triplets_clear(fw->t);
    add_mass(fw, NULL);
    for (size_t v = 0; v < fw->nv; v++) {
        meshd_status st = meshd_run_poll(run, v, fw->nv);
        if (st) return st;
        for (uint32_t e = adj->start[v]; e < adj->start[v + 1]; e++)
            if ((size_t)adj->neighbor[e] > v) couple(fw, (int32_t)v, adj->neighbor[e], fw->h, NULL);
    }
    return meshd_sparse_from_triplets_sym(fw->t, a, run);
}

/* The uniform right-hand side of the current positions: D x + h (columns of the fixed). */
static void rhs_uniform(struct fairing *fw, const meshd_adjacency *adj)
{
    size_t n = fw->nfree;
    for (size_t v = 0; v < fw->nv; v++) {
        int32_t fv = fw->index[v];
        if (fv < 0) continue;
        for (int c = 0; c < 3; c++) fw->b[c * n + (size_t)fv] = fw->mass[v] * fw->x[3 * v + c];
        for (uint32_t e = adj->start[v]; e < adj->start[v + 1]; e++) {
            size_t j = (size_t)adj->neighbor[e];
            if (fw->index[j] < 0)
                for (int c = 0; c < 3; c++) fw->b[c * n + (size_t)fv] += fw->h * fw->x[3 * j + c];
        }
    }
}

/* Scale x about its vertex centroid so that the enclosed volume is v0 again; fixed
 * vertices stay where they are. Returns false (x untouched) when the volume vanished,
 * changed sign or fell below 1/8 of v0 in one step (a coarse mesh collapsing toward a
 * sheet): scaling that back would blow the mesh up rather than restore its shape. */
static bool rescale_volume(const struct fairing *fw, double *x, double v0)
{
    double v = meshd_mesh_volume(fw->m, x);
    double ratio = v0 / v;
    if (!(ratio > 0) || !isfinite(ratio) || ratio > 8) return false;
    double scale = cbrt(ratio), centroid[3] = {0, 0, 0};
    for (size_t i = 0; i < fw->nv; i++)
        for (int c = 0; c < 3; c++) centroid[c] += x[3 * i + c];
    for (int c = 0; c < 3; c++) centroid[c] /= (double)fw->nv;
    for (size_t i = 0; i < fw->nv; i++)
        if (fw->index[i] >= 0)
            for (int c = 0; c < 3; c++) x[3 * i + c] = centroid[c] + scale * (x[3 * i + c] - centroid[c]);
    return true;
}

/* Enter the part [a, b] of step `it` of n within the caller's stage. */
static void step_stage(const meshd_run_scope *scope, const char *name, unsigned it, unsigned n,
                       double a, double b)
{
    meshd_run_substage(scope, name, (it + a) / n, (it + b) / n);
}

/* Implicit fairing steps on s->x (see smooth.h and the comment at the top).
 * On failure s->x and s->iterations_run are restored (a copy of x is kept for that). */
meshd_status meshd_smooth_implicit(meshd_smooth_state *s, const meshd_smooth_params *p,
                                   meshd_run *run)
{
    const meshd_mesh *m = s->mesh;
    size_t nv = m->vertex_count;
    bool cotan = p->weights == MESHD_WEIGHTS_COTAN, robust = p->weights == MESHD_WEIGHTS_ROBUST;
    enum { MODE_UNIFORM, MODE_COTAN, MODE_ROBUST, MODE_FROZEN } mode =
        cotan ? MODE_COTAN : robust ? MODE_ROBUST : MODE_UNIFORM;
    unsigned robust_from = 0, frozen_from = 0;  /* the steps the fallbacks took over, 1-based */
    if (p->iterations == 0 || nv == 0) return MESHD_OK;

    /* the caller's stage, which is split over the steps and restored at the end */
    meshd_run_scope scope = meshd_run_enter(run);
    meshd_status st = MESHD_OK;
    struct fairing fw = {.m = m, .x = s->x, .nv = nv};
    meshd_adjacency *own_adj = NULL;
    const meshd_adjacency *adj = s->adj;
    meshd_sparse *a = NULL;
    meshd_cholesky *ch = NULL;
    double *backup = NULL, *sol = NULL;
    unsigned iterations_before = s->iterations_run;
    double t_analyze = 0, t_factorize = 0, t_solve = 0, t;
    bool closed = true, rescaled = true;

    step_stage(&scope, "implicit fairing: setup", 0, p->iterations, 0, 0.1);
    if (!adj && (st = meshd_adjacency_build(m, &own_adj, run))) goto done;
    if (!adj) adj = own_adj;
    fw.adj = adj;
    fw.index = meshd_malloc_array(nv, sizeof(int32_t));
    fw.mass = meshd_malloc_array(nv, sizeof(double));
    if (cotan) fw.w = meshd_malloc_array(adj->start[nv] ? adj->start[nv] : 1, sizeof(double));
    backup = meshd_malloc_array(nv, 3 * sizeof(double));
    if (!fw.index || !fw.mass || (cotan && !fw.w) || !backup) {
        st = meshd_fail(run, MESHD_E_NOMEM, "implicit fairing: out of memory for %zu vertices", nv);
        goto done;
    }
    memcpy(backup, s->x, nv * 3 * sizeof(double));
    for (size_t v = 0; v < nv; v++) {
        uint32_t deg = adj->start[v + 1] - adj->start[v];
        bool pinned = (s->fixed && s->fixed[v]) || deg == 0;
        fw.index[v] = pinned ? -1 : (int32_t)fw.nfree++;
        fw.mass[v] = deg; /* the uniform mass; the cotan one is set per step */
        for (uint32_t e = adj->start[v]; e < adj->start[v + 1]; e++)
            if (adj->faces[e] == 1) closed = false;
    }
    if (fw.nfree == 0) goto done; /* everything fixed: nothing moves */
    if (cotan && (st = meshd_adjacency_corner_slots(m, adj, &fw.corner_slots, run))) goto done;
    fw.h = cotan || robust ? p->time_step * s->mean_edge * s->mean_edge : p->time_step;
    fw.b = meshd_malloc_array(fw.nfree, 3 * sizeof(double));
    sol = meshd_malloc_array(fw.nfree, 3 * sizeof(double));
    if (!fw.b || !sol) {
        st = meshd_fail(run, MESHD_E_NOMEM, "implicit fairing: out of memory for %zu unknowns", fw.nfree);
        goto done;
    }
    /* per edge: one off-diagonal entry and two diagonal ones, plus the masses */
    size_t hint = 3 * (size_t)adj->start[nv] / 2 + nv;
    if (!(fw.t = meshd_triplets_create(fw.nfree, fw.nfree, hint, run))) {
        st = MESHD_E_NOMEM;
        goto done;
    }
    double v0 = p->preserve_volume && closed ? meshd_mesh_volume(m, s->x) : 0;

    for (unsigned it = 0; it < p->iterations; it++) {
        /* the system of this step: assembled, analyzed (once, or every step for the
         * robust operator, whose pattern follows its flips), factorized. A cotan system
         * that is not positive definite is replaced by the robust one, for good; a robust
         * one that still is not (the mesh collapsed: an open mesh with a free boundary
         * shrinking to a point) by the robust operator of the input, fixed from then on,
         * which is a plain linear heat flow and always positive definite. */
        while (mode == MODE_COTAN || mode == MODE_ROBUST || it == 0 || !a) {
            step_stage(&scope, "implicit fairing: assemble", it, p->iterations, it ? 0 : 0.1, 0.5);
            if ((st = meshd_run_poll(run, 0, 1))) goto done;
            meshd_sparse_free(a);
            a = NULL;
            st = mode == MODE_ROBUST ? assemble_robust(&fw, &a, run)
                 : mode == MODE_COTAN ? assemble_cotan(&fw, &a, run)
                 : mode == MODE_FROZEN ? assemble_frozen(&fw, &a, run)
                                       : assemble_uniform(&fw, adj, &a, run);
            if (st) goto done;
            step_stage(&scope, "implicit fairing: factorize", it, p->iterations, 0.5, 0.8);
            if (mode == MODE_ROBUST || mode == MODE_FROZEN) {
                meshd_cholesky_free(ch);
                ch = NULL;
            }
            if (!ch) {
                t = meshd_now();
                st = meshd_cholesky_analyze(a, &ch, run);
                t_analyze += meshd_now() - t;
                if (st) goto done;
            }
            t = meshd_now();
            st = meshd_cholesky_factorize(ch, a, run);
            t_factorize += meshd_now() - t;
            if (st == MESHD_E_SOLVER && (mode == MODE_COTAN || mode == MODE_ROBUST)) {
                meshd_run_clear(run);
                if (mode == MODE_COTAN) {
                    mode = MODE_ROBUST;
                    robust_from = it + 1;
                } else {
                    if ((st = meshd_laplacian_robust(m, m->positions, &fw.frozen, run))) goto done;
                    mode = MODE_FROZEN;
                    frozen_from = it + 1;
                }
                meshd_sparse_free(a);
                a = NULL;
                continue;
            }
            if (st) goto done;
            break;
        }
        if (mode == MODE_UNIFORM) rhs_uniform(&fw, adj);
        if (mode == MODE_FROZEN) rhs_frozen(&fw);
        step_stage(&scope, "implicit fairing: solve", it, p->iterations, 0.8, 1.0);
        if ((st = meshd_run_poll(run, 0, 1))) goto done;
        t = meshd_now();
        st = meshd_cholesky_solve(ch, fw.b, 3, sol, run);
        t_solve += meshd_now() - t;
        if (st) goto done;
        for (size_t v = 0; v < nv; v++) {
            int32_t fv = fw.index[v];
            if (fv >= 0)
                for (int c = 0; c < 3; c++) s->x[3 * v + c] = sol[(size_t)c * fw.nfree + (size_t)fv];
        }
        if (p->preserve_volume && closed && !rescale_volume(&fw, s->x, v0)) rescaled = false;
        for (size_t i = 0; i < 3 * nv; i++)
            if (!isfinite(s->x[i])) {
                st = meshd_fail(run, MESHD_E_SOLVER,
                                "implicit step %u produced non-finite positions (degenerate triangles?)",
                                it + 1);
                goto done;
            }
        s->iterations_run = iterations_before + it + 1;
        /* the mesh collapsed (a coarse closed mesh under curvature flow): further steps would
         * only factor a singular system; keep what there is and say so in the stats */
        if (!rescaled) break;
        if ((st = meshd_run_poll(run, 1, 1))) goto done;
    }
    const char *preserved = !closed ? "no (open mesh)" : rescaled ? "yes" : "no (the volume collapsed: stopped early)";
    if (p->preserve_volume) meshd_stats_set_str(s->stats, "volume_preserved", preserved);
    if (p->weights != MESHD_WEIGHTS_UNIFORM) {
        char what[200];
        int n = snprintf(what, sizeof what, "%s", p->weights == MESHD_WEIGHTS_COTAN ? "cotan" : "robust");
        if (robust_from)
            n += snprintf(what + n, sizeof what - (size_t)n, ", robust from step %u (the cotan "
                          "system was not positive definite)", robust_from);
        if (frozen_from)
            snprintf(what + n, sizeof what - (size_t)n, ", the input's robust operator from step "
                     "%u (the mesh collapsed)", frozen_from);
        meshd_stats_set_str(s->stats, "laplacian", what);
    }
    meshd_stats_set_num(s->stats, "time_analyze_s", t_analyze);
    meshd_stats_set_num(s->stats, "time_factorize_s", t_factorize);
    meshd_stats_set_num(s->stats, "time_solve_s", t_solve);
    meshd_stats_set_num(s->stats, "factor_nnz", (double)meshd_cholesky_factor_nnz(ch));
done:
    s->solver_time += t_analyze + t_factorize + t_solve;
    if (st && backup) {
        memcpy(s->x, backup, nv * 3 * sizeof(double));
        s->iterations_run = iterations_before;
    }
    meshd_run_leave(&scope);
    meshd_triplets_free(fw.t);
    meshd_free(fw.w);
    meshd_free(fw.corner_slots);
    meshd_laplacian_edges_free(&fw.frozen);
    meshd_sparse_free(a);
    meshd_cholesky_free(ch);
    meshd_adjacency_free(own_adj);
    meshd_free(fw.index);
    meshd_free(fw.mass);
    meshd_free(fw.b);
    meshd_free(sol);
    meshd_free(backup);
    return st;
}
