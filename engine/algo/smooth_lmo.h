/* smooth_lmo: Laplacian mesh optimization, the method "lmo" of the operation "smooth"
 * (Nealen, Igarashi, Sorkine, Alexa, "Laplacian mesh optimization", GRAPHITE 2006); see
 * smooth_lmo.c for the least-squares system. */
#ifndef MESHD_SMOOTH_LMO_H
#define MESHD_SMOOTH_LMO_H

#include "algo/smooth_params.h"

/* Laplacian mesh optimization on s->x. p: checked parameters (not NULL). Sets the stats
 * time_assemble_s, time_factorize_s, time_solve_s. Returns MESHD_OK, MESHD_E_SOLVER,
 * MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT; on failure s->x is as it was. */
meshd_status meshd_smooth_lmo(meshd_smooth_state *s, const meshd_smooth_params *p,
                              meshd_run *run) __attribute__((warn_unused_result));

#endif
