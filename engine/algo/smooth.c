#include "algo/smooth.h"

#include <math.h>
#include <string.h>

#include "alloc.h"
#include "algo/smooth_explicit.h"
#include "algo/smooth_implicit.h"
#include "algo/smooth_lmo.h"
#include "halfedge.h"
#include "vec3.h"

static const char *const method_names[] = {"laplacian", "taubin", "implicit", "lmo", NULL};
static const char *const weight_names[] = {"uniform", "cotan", "robust", NULL};
static const char *const lmo_mode_names[] = {"smooth", "shape", NULL};
static const char *const weighting_names[] = {"constant", "curvature", NULL};

static const meshd_param_decl smooth_params[] = {
    {MESHD_PARAM_FIELD(meshd_smooth_params, method), MESHD_PARAM_ENUM,
     MESHD_SMOOTH_IMPLICIT, 0, 0, method_names,
     "laplacian: explicit steps; taubin: lambda/mu steps that do not shrink; implicit: "
     "Desbrun et al. 1999 backward Euler; lmo: Nealen et al. 2006 least squares"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, weights), MESHD_PARAM_ENUM,
     MESHD_WEIGHTS_COTAN, 0, 0, weight_names,
     "Laplacian weights: uniform (umbrella), cotan, or robust (Sharp and Crane 2020: the "
     "intrinsic Delaunay cotan Laplacian of the tufted cover, never negative, on any mesh; "
     "laplacian, taubin and implicit)"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, iterations), MESHD_PARAM_INT,
     5, 1, 10000, NULL,
     "steps (laplacian: steps; taubin: lambda/mu pairs; implicit: time steps; lmo: solves)"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, fix_boundary), MESHD_PARAM_BOOL,
     1, 0, 0, NULL, "boundary vertices stay where they are"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, lambda), MESHD_PARAM_NUMBER,
     0.5, 1e-6, 1, NULL,
     "laplacian, taubin: step factor (cotan steps use the cot weights, clamped at 0, "
     "normalized by their sum: the umbrella step on a regular mesh)"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, mu), MESHD_PARAM_NUMBER,
     0, -1, 0, NULL,
     "taubin: the shrink-compensating factor, < -lambda; 0 = from pass_band "
     "(1/lambda + 1/mu = pass_band)"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, pass_band), MESHD_PARAM_NUMBER,
     0.1, 1e-3, 0.999, NULL,
     "taubin: pass-band frequency k_pb used to choose mu (Taubin 1995)"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, time_step), MESHD_PARAM_NUMBER,
     1, 1e-6, 1e6, NULL,
     "implicit: h in units of the mean edge length squared (cotan); dimensionless (uniform)"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, preserve_volume), MESHD_PARAM_BOOL,
     1, 0, 0, NULL,
     "implicit: rescale a closed mesh to its original volume after each step"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, lmo_mode), MESHD_PARAM_ENUM,
     MESHD_LMO_SMOOTH, 0, 0, lmo_mode_names,
     "lmo: smooth (L x = 0) or shape (L_uniform x = L_cot x0: better triangles, same surface)"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, smoothness_weight), MESHD_PARAM_NUMBER,
     1, 0, 1e6, NULL, "lmo: weight W_L of the Laplacian rows"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, position_weight), MESHD_PARAM_NUMBER,
     1, 1e-6, 1e6, NULL, "lmo: weight W_P of the positional rows"},
    {MESHD_PARAM_FIELD(meshd_smooth_params, position_weighting), MESHD_PARAM_ENUM,
     MESHD_POSITION_CONSTANT, 0, 0, weighting_names,
     "lmo: positional weights constant, or growing with |mean curvature| so features stay"},
};

static const meshd_field_decl smooth_fields[] = {
    {"displacement", 3, "new position minus old position", NULL},
};

static meshd_status check_params(const void *params, meshd_run *run);

static meshd_status run_op(const meshd_mesh *in, const void *params, meshd_mesh **out,
                           meshd_stats *stats, meshd_run *run)
{
    return meshd_smooth(in, params, out, stats, run);
}

const meshd_op meshd_op_smooth = {
    .name = "smooth",
    .summary = "smoothing: explicit Laplacian, Taubin lambda/mu, implicit fairing, Laplacian mesh optimization",
    .params = smooth_params,
    .param_count = sizeof smooth_params / sizeof smooth_params[0],
    .params_size = sizeof(meshd_smooth_params),
    .fields = smooth_fields,
    .field_count = sizeof smooth_fields / sizeof smooth_fields[0],
    .run = run_op,
    .check = check_params,
};

/* Taubin's mu below -lambda, from the pass band or as given. */
static meshd_status check_params(const void *params, meshd_run *run)
{
    const meshd_smooth_params *p = params;
    if (p->weights == MESHD_WEIGHTS_ROBUST && p->method == MESHD_SMOOTH_LMO)
        return meshd_fail_param(run, MESHD_E_PARAM, "weights",
                                "weights=robust is for methods laplacian, taubin and implicit; "
                                "lmo takes uniform or cotan");
    if (p->method == MESHD_SMOOTH_TAUBIN) {
        double mu = meshd_smooth_taubin_mu(p);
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
    meshd_status st = meshd_op_validate(&meshd_op_smooth, p, run);
    if (st) return st;
    size_t nv = in->vertex_count;
    double t0 = meshd_now();
    meshd_mesh *m = NULL;
    meshd_adjacency *adj = NULL;
    bool *fixed = NULL;
    meshd_smooth_state s = {.mesh = in, .stats = stats, .mean_edge = meshd_mesh_mean_edge_length(in)};

    /* the result: the input's connectivity and texture coordinates; its fields described the
     * old geometry and are not carried over */
    m = meshd_mesh_with_positions(in, in->positions, run);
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
    if ((st = meshd_adjacency_build(in, &adj, run))) goto done;
    size_t nfixed = 0;
    bool closed = true;
    for (size_t v = 0; v < nv; v++)
        for (uint32_t e = adj->start[v]; e < adj->start[v + 1]; e++)
            if (adj->faces[e] == 1) {
                closed = false;
                if (p->fix_boundary && !fixed[v]) fixed[v] = true, nfixed++;
            }
    s.fixed = nfixed ? fixed : NULL;
    s.adj = adj; /* built once for every method */
    double volume_before = meshd_mesh_volume(in, NULL);
    double t1 = meshd_now();

    meshd_run_stage(run, "smooth", 0.05, 1.0);
    switch (p->method) {
    case MESHD_SMOOTH_LAPLACIAN:
    case MESHD_SMOOTH_TAUBIN: st = meshd_smooth_explicit(&s, p, run); break;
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
    double volume_after = meshd_mesh_volume(m, NULL);
    meshd_stats_set_str(stats, "method", method_names[p->method]);
    meshd_stats_set_str(stats, "weights", weight_names[p->weights]);
    meshd_stats_set_num(stats, "iterations_run", s.iterations_run);
    meshd_stats_set_num(stats, "fixed_vertices", (double)nfixed);
    meshd_stats_set_str(stats, "closed", closed ? "yes" : "no");
    meshd_stats_set_num(stats, "volume_before", volume_before);
    meshd_stats_set_num(stats, "volume_after", volume_after);
    meshd_stats_set_num(stats, "volume_change_relative",
                        volume_before != 0 ? (volume_after - volume_before) / fabs(volume_before) : 0);
    meshd_stats_set_num(stats, "displacement_mean_relative", diag > 0 ? sum / (double)nv / diag : 0);
    meshd_stats_set_num(stats, "displacement_max_relative", diag > 0 ? max / diag : 0);
    meshd_stats_set_num(stats, "time_setup_s", t1 - t0);
    meshd_stats_set_num(stats, "time_smooth_s", t2 - t1);
    meshd_stats_set_num(stats, "time_solver_s", s.solver_time);
done:
    meshd_adjacency_free(adj);
    meshd_free(fixed);
    if (st == MESHD_OK)
        *out = m;
    else
        meshd_mesh_free(m);
    return st;
}
