/* smooth_implicit: implicit fairing, the method "implicit" of the operation "smooth"
 * (Desbrun, Meyer, Schröder, Barr, "Implicit fairing of irregular meshes using diffusion
 * and curvature flow", SIGGRAPH 1999); see smooth_implicit.c for the system. */
#ifndef MESHD_SMOOTH_IMPLICIT_H
#define MESHD_SMOOTH_IMPLICIT_H

#include "algo/smooth_params.h"

/* Implicit fairing steps on s->x. p: checked parameters (not NULL). Sets the stats
 * time_analyze_s, time_factorize_s, time_solve_s, factor_nnz, volume_preserved.
 * Returns MESHD_OK, MESHD_E_SOLVER, MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT; on
 * failure s->x and s->iterations_run are as they were. */
meshd_status meshd_smooth_implicit(meshd_smooth_state *s, const meshd_smooth_params *p,
                                   meshd_run *run) __attribute__((warn_unused_result));

#endif
