/* smooth_explicit: the explicit methods "laplacian" and "taubin" of the operation "smooth"
 * (Taubin, "A signal processing approach to fair surface design", SIGGRAPH 1995).
 *
 * Steps x <- x + f L x on the free vertices, L the row-normalized Laplacian of the current
 * positions (solve/laplacian.h): uniform, (L x)_i = mean of the neighbours - x_i; or cotan
 * with each corner's cot clamped at 0, (L x)_i = sum_j w_ij (x_j - x_i) / sum_j w_ij, a
 * convex combination (the umbrella on a regular mesh, so lambda means the same for both),
 * stable for lambda <= 1 whatever the triangle sizes. laplacian: f = lambda each step;
 * taubin: lambda then mu < -lambda each iteration (mu from the pass band k_pb = 1/lambda +
 * 1/mu unless given), which does not shrink. */
#ifndef MESHD_SMOOTH_EXPLICIT_H
#define MESHD_SMOOTH_EXPLICIT_H

#include "algo/smooth_params.h"

/* The mu of a Taubin step: p->mu, or from the pass band when it is 0. */
double meshd_smooth_taubin_mu(const meshd_smooth_params *p);

/* Explicit steps on s->x (p->method laplacian or taubin; p checked; s->adj set, as
 * meshd_smooth does). Sets the stat "mu"
 * (taubin). Returns MESHD_OK, MESHD_E_SOLVER (positions diverged: non-finite),
 * MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT. */
meshd_status meshd_smooth_explicit(meshd_smooth_state *s, const meshd_smooth_params *p,
                                   meshd_run *run)
    __attribute__((warn_unused_result));

#endif
