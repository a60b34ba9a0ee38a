/* flatten: one disk to the plane, with the methods of parameterize (parameterize.h has the
 * formulas and the references). The operation cuts and splits the input into charts and
 * calls this on each; this file is the linear algebra of one chart. */
#ifndef MESHD_FLATTEN_H
#define MESHD_FLATTEN_H

#include <stddef.h>
#include <stdint.h>

#include "algo/parameterize_params.h"
#include "mesh.h"
#include "run.h"

/* What the solves did, summed over the disks flattened with the same report. */
typedef struct meshd_flatten_report {
    double t_assemble, t_factorize, t_solve;
    size_t factor_nnz;      /* entries of the Cholesky factors */
    size_t iterations;      /* lscm pinning=free: inverse iterations */
    size_t repaired;        /* lscm: folded triangles repaired */
    int32_t pins[2];        /* lscm: the pinned vertices of the last disk (-1: none) */
    size_t abf_steps;       /* abf: Newton steps */
    size_t abf_factorizations; /* abf: of the reduced system (the other steps reuse one) */
    size_t abf_damped;      /* abf: steps shortened to keep the angles valid */
    double abf_residual;    /* abf: the largest final KKT residual (radians) */
    size_t abf_fallbacks;   /* abf: disks laid out from their 3D angles (ABF++ did not converge) */
    double t_abf;           /* abf: seconds computing the angles */
} meshd_flatten_report;

/* Flatten the disk m into uv (2 per vertex, in the method's own scale; lscm turned so that
 * its smallest bounding rectangle is axis-aligned, the longer side along u).
 * pre: m is connected, manifold, consistently oriented, one boundary loop (loop: its nb
 *      vertices in the half-edges' direction), Euler characteristic 1; p valid, its
 *      pin_a / pin_b vertices of m or -1.
 * Progress: stages assemble, factorize and solve within the caller's current stage.
 * Returns MESHD_OK; MESHD_E_TOPOLOGY (boundary=square with fewer than 4 boundary
 * vertices), MESHD_E_SOLVER (a singular system; a solution that is not finite),
 * MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT. */
meshd_status meshd_flatten_disk(const meshd_mesh *m, const int32_t *loop, size_t nb,
                                const meshd_param_params *p, double *uv,
                                meshd_flatten_report *rep, meshd_run *run)
    __attribute__((warn_unused_result));

/* p relative to the directed line a -> b: > 0 on its left (twice the signed area of abp). */
static inline double meshd_uv_side(const double *a, const double *b, const double *p)
{
    return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
}

/* Twice the signed uv area of face f of m (uv: 2 per vertex): > 0 counter-clockwise. */
static inline double meshd_uv_area2(const meshd_mesh *m, const double *uv, size_t f)
{
    const int32_t *t = m->faces + 3 * f;
    return meshd_uv_side(uv + 2 * t[0], uv + 2 * t[1], uv + 2 * t[2]);
}

#endif
