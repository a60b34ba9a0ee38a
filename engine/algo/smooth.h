/* smooth: mesh smoothing, the operation "smooth": the dispatcher (smooth.c) over the
 * methods, each in its own file (smooth_explicit.c, smooth_implicit.c, smooth_lmo.c).
 *
 * Methods:
 * - laplacian: explicit steps x <- x + lambda L x (Taubin 1995, §2): uniform weights
 *   (L x)_i = mean of the neighbours - x_i, or cotan weights normalized by their sum,
 *   (L x)_i = sum_j w_ij (x_j - x_i) / sum_j w_ij, w_ij = max(cot a, 0) + max(cot b, 0): a
 *   convex combination, stable for lambda <= 1 whatever the triangle sizes.
 * - taubin: alternating steps with lambda > 0 and mu < -lambda (Taubin, "A signal
 *   processing approach to fair surface design", SIGGRAPH 1995), mu from the pass-band
 *   frequency k_pb = 1/lambda + 1/mu unless given: the low frequencies pass, the high ones
 *   are damped, and a sphere does not shrink as under plain Laplacian smoothing.
 * - implicit: backward Euler (M - h L) x' = M x (Desbrun, Meyer, Schröder, Barr,
 *   "Implicit fairing of irregular meshes using diffusion and curvature flow", SIGGRAPH
 *   1999) with the cotan L and mixed-area M rebuilt each step (analyzed once, factorized
 *   per step), h = time_step x (mean edge length)^2; or the graph Laplacian with
 *   M = diag(valence), h = time_step (dimensionless), factorized once; x, y, z solved
 *   together; preserve_volume rescales a closed mesh about its centroid to its volume.
 * - lmo: Laplacian mesh optimization (Nealen, Igarashi, Sorkine, Alexa, "Laplacian mesh
 *   optimization", GRAPHITE 2006): least squares over [W_L L; W_P] x = [W_L b; W_P x0],
 *   smoothing mode b = 0, triangle-shape mode L = L_uniform and b = L_cot x0 (which
 *   improves triangle shapes while keeping the surface); positional weights constant or
 *   growing with the curvature so features stay.
 * Every method: fix_boundary keeps boundary vertices where they are; the output has the
 * field "displacement" (3) = x' - x; stats give iterations, volume before and after,
 * mean and max displacement relative to the bbox diagonal, time per stage, solver time. */
#ifndef MESHD_SMOOTH_H
#define MESHD_SMOOTH_H

#include <stdbool.h>

#include "algo/smooth_params.h"
#include "mesh.h"
#include "op.h"
#include "run.h"
#include "stats.h"

/* The operation table entry "smooth". */
extern const meshd_op meshd_op_smooth;

/* Defaults (those of the operation table). */
static inline void meshd_smooth_params_init(meshd_smooth_params *p)
{
    meshd_op_defaults(&meshd_op_smooth, p);
}

/* Smooth `in` into a new mesh with the field "displacement".
 * pre: valid triangle mesh. p: NULL for defaults. stats may be NULL.
 * Returns MESHD_OK, MESHD_E_PARAM (out of the table's bounds, or inconsistent, e.g.
 * mu >= -lambda), MESHD_E_SOLVER (a system CHOLMOD cannot factor), MESHD_E_NOMEM,
 * MESHD_E_CANCELED, MESHD_E_TIMEOUT; *out untouched on failure. */
meshd_status meshd_smooth(const meshd_mesh *in, const meshd_smooth_params *p, meshd_mesh **out,
                          meshd_stats *stats, meshd_run *run) __attribute__((warn_unused_result));

#endif
