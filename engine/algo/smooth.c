#include "algo/smooth.h"

#include <math.h>
#include <string.h>

#include "alloc.h"
#include "halfedge.h"
#include "solve/laplacian.h"
#include "vec3.h"

static const char *const method_names[] = {"laplacian", "taubin", "implicit", "lmo", NULL};
static const char *const weight_names[] = {"uniform", "cotan", NULL};
static const char *const lmo_mode_names[] = {"smooth", "shape", NULL};
static const char *const weighting_names[] = {"constant", "curvature", NULL};

static const meshd_param_decl smooth_params[] = {
    {"method", MESHD_PARAM_ENUM, MESHD_SMOOTH_IMPLICIT, 0, 0, method_names,
     "laplacian: explicit steps; taubin: lambda/mu steps that do not shrink; implicit: "
     "Desbrun et al. 1999 backward Euler; lmo: Nealen et al. 2006 least squares"},
    {"weights", MESHD_PARAM_ENUM, MESHD_WEIGHTS_COTAN, 0, 0, weight_names,
     "Laplacian weights: uniform (umbrella) or cotan"},
    {"iterations", MESHD_PARAM_INT, 5, 1, 10000, NULL,
     "steps (laplacian: steps; taubin: lambda/mu pairs; implicit: time steps; lmo: solves)"},
    {"fix_boundary", MESHD_PARAM_BOOL, 1, 0, 0, NULL, "boundary vertices stay where they are"},
    {"lambda", MESHD_PARAM_NUMBER, 0.5, 1e-6, 1, NULL,
     "laplacian, taubin: step factor (cotan steps use the cot weights, clamped at 0, "
     "normalized by their sum: the umbrella step on a regular mesh)"},
    {"mu", MESHD_PARAM_NUMBER, 0, -1, 0, NULL,
     "taubin: the shrink-compensating factor, < -lambda; 0 = from pass_band "
     "(1/lambda + 1/mu = pass_band)"},
    {"pass_band", MESHD_PARAM_NUMBER, 0.1, 1e-3, 0.999, NULL,
     "taubin: pass-band frequency k_pb used to choose mu (Taubin 1995)"},
    {"time_step", MESHD_PARAM_NUMBER, 1, 1e-6, 1e6, NULL,
     "implicit: h in units of the mean edge length squared (cotan); dimensionless (uniform)"},
    {"preserve_volume", MESHD_PARAM_BOOL, 1, 0, 0, NULL,
     "implicit: rescale a closed mesh to its original volume after each step"},
    {"lmo_mode", MESHD_PARAM_ENUM, MESHD_LMO_SMOOTH, 0, 0, lmo_mode_names,
     "lmo: smooth (L x = 0) or shape (L_uniform x = L_cot x0: better triangles, same surface)"},
    {"smoothness_weight", MESHD_PARAM_NUMBER, 1, 0, 1e6, NULL, "lmo: weight W_L of the Laplacian rows"},
    {"position_weight", MESHD_PARAM_NUMBER, 1, 1e-6, 1e6, NULL, "lmo: weight W_P of the positional rows"},
    {"position_weighting", MESHD_PARAM_ENUM, MESHD_POSITION_CONSTANT, 0, 0, weighting_names,
     "lmo: positional weights constant, or growing with |mean curvature| so features stay"},
};

static const meshd_field_decl smooth_fields[] = {
    {"displacement", 3, "new position minus old position"},
};

/* The algorithm's parameters from the table's resolved values. */
static void from_table(const meshd_params *params, meshd_smooth_params *out)
{
    *out = (meshd_smooth_params){
        .method = (meshd_smooth_method)meshd_params_get(params, "method"),
        .weights = (meshd_smooth_weights)meshd_params_get(params, "weights"),
        .iterations = (unsigned)meshd_params_get(params, "iterations"),
        .fix_boundary = meshd_params_get(params, "fix_boundary") != 0,
        .lambda = meshd_params_get(params, "lambda"),
        .mu = meshd_params_get(params, "mu"),
        .pass_band = meshd_params_get(params, "pass_band"),
        .time_step = meshd_params_get(params, "time_step"),
        .preserve_volume = meshd_params_get(params, "preserve_volume") != 0,
        .lmo_mode = (meshd_lmo_mode)meshd_params_get(params, "lmo_mode"),
        .smoothness_weight = meshd_params_get(params, "smoothness_weight"),
        .position_weight = meshd_params_get(params, "position_weight"),
        .position_weighting = (meshd_position_weighting)meshd_params_get(params, "position_weighting"),
    };
}

static meshd_status run_op(const meshd_mesh *in, const meshd_params *params, meshd_mesh **out,
                           meshd_stats *stats, meshd_run *run)
{
    meshd_smooth_params p;
    from_table(params, &p);
    return meshd_smooth(in, &p, out, stats, run);
}

static meshd_status check_params(const meshd_smooth_params *p, meshd_run *run);

static meshd_status check_op(const meshd_params *params, meshd_run *run)
{
    meshd_smooth_params p;
    from_table(params, &p);
    return check_params(&p, run);
}

const meshd_op meshd_op_smooth = {
    .name = "smooth",
    .summary = "smoothing: explicit Laplacian, Taubin lambda/mu, implicit fairing, Laplacian mesh optimization",
    .params = smooth_params,
    .param_count = sizeof smooth_params / sizeof smooth_params[0],
    .fields = smooth_fields,
    .field_count = sizeof smooth_fields / sizeof smooth_fields[0],
    .run = run_op,
    .check = check_op,
};

void meshd_smooth_params_init(meshd_smooth_params *p)
{
    meshd_params defaults;
    meshd_params_init(&defaults, &meshd_op_smooth);
    from_table(&defaults, p);
}

/* ---- shared helpers ---- */

meshd_mesh *meshd_smooth_with_positions(const meshd_mesh *m, const double *x, meshd_run *run)
{
    meshd_mesh *c = meshd_mesh_create(m->vertex_count, m->face_count, run);
    if (!c) return NULL;
    memcpy(c->positions, x, 3 * m->vertex_count * sizeof(double));
    memcpy(c->faces, m->faces, 3 * m->face_count * sizeof(int32_t));
    return c;
}

double meshd_smooth_volume(const meshd_mesh *m, const double *x)
{
    double v = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        const int32_t *t = m->faces + 3 * f;
        double c[3];
        meshd_cross3(c, x + 3 * t[1], x + 3 * t[2]);
        v += meshd_dot3(x + 3 * t[0], c);
    }
    return v / 6.0;
}

/* ---- explicit steps (Taubin 1995) ---- */

/* One step x <- x + factor L x on the free vertices. uniform: L x = mean of neighbours - x;
 * cotan: L x = sum_j w_ij (x_j - x_i) / sum_j w_ij with w_ij the cot weights clamped at 0
 * (the umbrella operator on a regular mesh, so lambda means the same for both weights).
 * lx: 3V scratch; wsum: V scratch. */
static void explicit_step(const meshd_smooth_state *s, const meshd_adjacency *adj,
                          meshd_smooth_weights weights, double factor, double *lx, double *wsum)
{
    const meshd_mesh *m = s->mesh;
    size_t nv = m->vertex_count;
    if (weights == MESHD_WEIGHTS_UNIFORM) {
        for (size_t v = 0; v < nv; v++) {
            uint32_t b = adj->start[v], e = adj->start[v + 1];
            double sum[3] = {0, 0, 0};
            for (uint32_t k = b; k < e; k++)
                for (int c = 0; c < 3; c++) sum[c] += s->x[3 * adj->neighbor[k] + c];
            for (int c = 0; c < 3; c++)
                lx[3 * v + c] = e > b ? sum[c] / (double)(e - b) - s->x[3 * v + c] : 0;
        }
    } else {
        /* cotan weights, each face's cot clamped at 0, normalized by their sum: a convex
         * combination of the neighbours like the umbrella (which it equals on a regular
         * mesh), so lambda <= 1 is stable at any triangle size. An area-normalized operator
         * with one global time step is not: its stable step scales with the local edge
         * length squared, and a region of small triangles (spot's horns) blows up. */
        memset(lx, 0, 3 * nv * sizeof(double));
        memset(wsum, 0, nv * sizeof(double));
        for (size_t f = 0; f < m->face_count; f++) {
            const int32_t *t = m->faces + 3 * f;
            for (int k = 0; k < 3; k++) {
                int32_t i = t[(k + 1) % 3], j = t[(k + 2) % 3];
                const double *xk = s->x + 3 * t[k], *xi = s->x + 3 * i, *xj = s->x + 3 * j;
                double w = fmax(meshd_cot_at(xk, xi, xj), 0); /* edge ij, opposite corner k */
                for (int c = 0; c < 3; c++) {
                    lx[3 * i + c] += w * (xj[c] - xi[c]);
                    lx[3 * j + c] += w * (xi[c] - xj[c]);
                }
                wsum[i] += w;
                wsum[j] += w;
            }
        }
        for (size_t v = 0; v < nv; v++) {
            uint32_t b = adj->start[v], e = adj->start[v + 1];
            if (wsum[v] > 0) {
                for (int c = 0; c < 3; c++) lx[3 * v + c] /= wsum[v];
            } else { /* every opposite angle obtuse: the umbrella */
                double sum[3] = {0, 0, 0};
                for (uint32_t k = b; k < e; k++)
                    for (int c = 0; c < 3; c++) sum[c] += s->x[3 * adj->neighbor[k] + c];
                for (int c = 0; c < 3; c++)
                    lx[3 * v + c] = e > b ? sum[c] / (double)(e - b) - s->x[3 * v + c] : 0;
            }
        }
    }
    for (size_t v = 0; v < nv; v++) {
        if (s->fixed && s->fixed[v]) continue;
        for (int c = 0; c < 3; c++) s->x[3 * v + c] += factor * lx[3 * v + c];
    }
}

static meshd_status smooth_explicit(meshd_smooth_state *s, const meshd_smooth_params *p,
                                    const meshd_adjacency *adj, meshd_run *run)
{
    size_t nv = s->mesh->vertex_count;
    double *lx = meshd_malloc_array(nv, 3 * sizeof(double));
    double *area = meshd_malloc_array(nv, sizeof(double));
    meshd_status st = MESHD_OK;
    if (!lx || !area) {
        st = meshd_fail(run, MESHD_E_NOMEM, "smooth: out of memory for %zu vertices", nv);
        goto done;
    }
    double mu = p->mu;
    if (p->method == MESHD_SMOOTH_TAUBIN && mu == 0) mu = 1.0 / (p->pass_band - 1.0 / p->lambda);
    if (s->stats && p->method == MESHD_SMOOTH_TAUBIN) meshd_stats_set_num(s->stats, "mu", mu);
    for (unsigned it = 0; it < p->iterations; it++) {
        if ((st = meshd_run_poll(run, it, p->iterations))) goto done;
        explicit_step(s, adj, p->weights, p->lambda, lx, area);
        if (p->method == MESHD_SMOOTH_TAUBIN) explicit_step(s, adj, p->weights, mu, lx, area);
        s->iterations_run = it + 1;
    }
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
    meshd_free(area);
    return st;
}

/* ---- the operation ---- */

static meshd_status check_params(const meshd_smooth_params *p, meshd_run *run)
{
    if (p->method == MESHD_SMOOTH_TAUBIN) {
        double mu = p->mu != 0 ? p->mu : 1.0 / (p->pass_band - 1.0 / p->lambda);
        if (p->mu == 0 && p->pass_band >= 1.0 / p->lambda)
            return meshd_fail_param(run, MESHD_E_PARAM, "pass_band",
                                    "pass_band %g must be below 1/lambda = %g", p->pass_band,
                                    1.0 / p->lambda);
        if (!(mu < -p->lambda))
            return meshd_fail_param(run, MESHD_E_PARAM, "mu",
                                    "mu = %g must be below -lambda = %g (Taubin: |mu| > lambda)",
                                    mu, -p->lambda);
    }
    return MESHD_OK;
}

meshd_status meshd_smooth(const meshd_mesh *in, const meshd_smooth_params *p, meshd_mesh **out,
                          meshd_stats *stats, meshd_run *run)
{
    meshd_smooth_params defaults;
    if (!p) {
        meshd_smooth_params_init(&defaults);
        p = &defaults;
    }
    meshd_status st = check_params(p, run);
    if (st) return st;
    size_t nv = in->vertex_count;
    double t0 = meshd_now();
    meshd_mesh *m = NULL;
    meshd_adjacency *adj = NULL;
    bool *fixed = NULL;
    meshd_smooth_state s = {.mesh = in, .stats = stats, .mean_edge = meshd_mesh_mean_edge_length(in)};

    /* the result: the input's connectivity and texture coordinates; its fields described the
     * old geometry and are not carried over */
    m = meshd_smooth_with_positions(in, in->positions, run);
    fixed = meshd_calloc(nv, sizeof(bool));
    if (!m || !fixed) {
        st = meshd_fail(run, MESHD_E_NOMEM, "smooth: out of memory for %zu vertices", nv);
        goto done;
    }
    if (in->texcoords) {
        m->texcoord_count = in->texcoord_count;
        m->texcoords = meshd_malloc_array(in->texcoord_count, 2 * sizeof(double));
        m->face_texcoords = meshd_malloc_array(in->face_count, 3 * sizeof(int32_t));
        if (!m->texcoords || !m->face_texcoords) {
            st = meshd_fail(run, MESHD_E_NOMEM, "smooth: out of memory for texture coordinates");
            goto done;
        }
        memcpy(m->texcoords, in->texcoords, in->texcoord_count * 2 * sizeof(double));
        memcpy(m->face_texcoords, in->face_texcoords, in->face_count * 3 * sizeof(int32_t));
    }
    s.x = m->positions;
    meshd_run_stage(run, "setup", 0.0, 0.05);
    if (!(adj = meshd_adjacency_build(in, run))) {
        st = run && run->status ? run->status : MESHD_E_NOMEM;
        goto done;
    }
    size_t nfixed = 0;
    bool closed = true;
    for (size_t v = 0; v < nv; v++)
        for (uint32_t e = adj->start[v]; e < adj->start[v + 1]; e++)
            if (adj->faces[e] == 1) {
                closed = false;
                if (p->fix_boundary && !fixed[v]) fixed[v] = true, nfixed++;
            }
    s.fixed = nfixed ? fixed : NULL;
    double volume_before = meshd_smooth_volume(in, in->positions);
    double t1 = meshd_now();

    meshd_run_stage(run, "smooth", 0.05, 1.0);
    switch (p->method) {
    case MESHD_SMOOTH_LAPLACIAN:
    case MESHD_SMOOTH_TAUBIN: st = smooth_explicit(&s, p, adj, run); break;
    case MESHD_SMOOTH_IMPLICIT: st = meshd_smooth_implicit(&s, p, run); break;
    case MESHD_SMOOTH_LMO: st = meshd_smooth_lmo(&s, p, run); break;
    }
    if (st) goto done;
    double t2 = meshd_now();

    double *disp = meshd_mesh_add_field(m, false, "displacement", 3, run);
    if (!disp) {
        st = MESHD_E_NOMEM;
        goto done;
    }
    double diag = meshd_mesh_bbox_diagonal(in), sum = 0, max = 0;
    for (size_t v = 0; v < nv; v++) {
        for (int c = 0; c < 3; c++) disp[3 * v + c] = m->positions[3 * v + c] - in->positions[3 * v + c];
        double d = sqrt(meshd_dot3(disp + 3 * v, disp + 3 * v));
        sum += d;
        max = fmax(max, d);
    }
    if (stats) {
        double volume_after = meshd_smooth_volume(m, m->positions);
        if (meshd_stats_set_str(stats, "method", method_names[p->method]) ||
            meshd_stats_set_str(stats, "weights", weight_names[p->weights]) ||
            meshd_stats_set_num(stats, "iterations_run", s.iterations_run) ||
            meshd_stats_set_num(stats, "fixed_vertices", (double)nfixed) ||
            meshd_stats_set_str(stats, "closed", closed ? "yes" : "no") ||
            meshd_stats_set_num(stats, "volume_before", volume_before) ||
            meshd_stats_set_num(stats, "volume_after", volume_after) ||
            meshd_stats_set_num(stats, "volume_change_relative",
                                volume_before != 0 ? (volume_after - volume_before) / fabs(volume_before) : 0) ||
            meshd_stats_set_num(stats, "displacement_mean_relative", diag > 0 ? sum / (double)nv / diag : 0) ||
            meshd_stats_set_num(stats, "displacement_max_relative", diag > 0 ? max / diag : 0) ||
            meshd_stats_set_num(stats, "time_setup_s", t1 - t0) ||
            meshd_stats_set_num(stats, "time_smooth_s", t2 - t1) ||
            meshd_stats_set_num(stats, "time_solver_s", s.solver_time)) {
            st = meshd_fail(run, MESHD_E_NOMEM, "smooth: out of memory for stats");
            goto done;
        }
    }
done:
    meshd_adjacency_free(adj);
    meshd_free(fixed);
    if (st == MESHD_OK)
        *out = m;
    else
        meshd_mesh_free(m);
    return st;
}
