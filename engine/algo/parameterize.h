/* parameterize: surface parameterization, the operation "parameterize".
 *
 * Flattens a disk-like surface to the plane. Methods:
 * - fixed boundary (the boundary loop on a circle or a square, placed by 3D arc length; the
 *   interior solves  sum_j w_ij (u_j - u_i) = 0  with the boundary substituted):
 *     tutte             w_ij = 1 (Tutte 1963), symmetric: CHOLMOD;
 *     shape_preserving  Floater 1997: barycentric weights from a geodesic polar map of each
 *                       one-ring, averaged over its triangles; unsymmetric: UMFPACK LU;
 *     mean_value        Floater 2003: w_ij = (tan(a/2) + tan(b/2)) / |x_j - x_i|, a and b
 *                       the angles at i beside edge ij; unsymmetric: UMFPACK LU;
 *     harmonic          w_ij = (cot a + cot b) / 2, the opposite angles (Pinkall and Polthier
 *                       1993; Eck et al. 1995); symmetric: CHOLMOD. Weights can be negative
 *                       on obtuse meshes, so triangles can fold: they are counted, not hidden.
 *   With convex weights (the first three) and a convex boundary the map is an embedding
 *   (Tutte; Floater): no flipped triangles.
 * - lscm (the default): least-squares conformal maps (Levy, Petitjean, Ray, Maillot 2002),
 *   free boundary. The energy is assembled as E_D - A (Dirichlet energy minus the signed uv
 *   area, equal to the LSCM energy for linear triangles; Desbrun, Meyer, Alliez 2002) and
 *   minimized with two vertices pinned, by CHOLMOD on the interleaved (u, v) unknowns.
 *   The pins are the caller's (pin_a, pin_b) or, by default, the two boundary vertices
 *   farthest apart in 3D, which spreads the pinning over the longest extent of the surface
 *   (pins close together are what folds LSCM maps).
 * - abf: ABF++ (Sheffer, Levy, Mogilnitsky, Bogomyakov 2005; abf.h): the corner angles that
 *   minimize the relative angle error under the planarity constraints, laid out by LSCM on
 *   those angles (the paper's reconstruction); the same pins, repair and alignment. A
 *   chart that does not converge within abf_max_steps is laid out from its 3D angles, as
 *   lscm (counted: abf_fallbacks).
 *
 * Topology: a connected, manifold, consistently oriented surface. A disk is parameterized
 * as it is; anything else with cut = auto is first cut into a disk (cut.h) and the output
 * is the cut mesh, with vertices duplicated along the seam; cut = none refuses it
 * (MESHD_E_TOPOLOGY, the message says what the mesh is).
 *
 * Output: the (cut) mesh with per-vertex fields
 *   uv               (2) normalized into [0,1]^2 keeping the aspect ratio (the longer side
 *                    spans [0,1], both start at 0); oriented so that the total signed uv area
 *                    is positive (a clockwise-oriented mesh is mirrored, not inside out);
 *   angle_distortion (1) sigma1/sigma2 of each triangle's Jacobian (1 = conformal), averaged
 *                    per vertex weighted by 3D triangle area;
 *   area_distortion  (1) log((A_uv / total A_uv) / (A_3d / total A_3d)) per triangle, averaged
 *                    the same way (0 = area preserved up to the global scale);
 *   source_vertex    (1) the input vertex each output vertex comes from (identity on disks).
 * Per-triangle values on a degenerate uv triangle are capped (1e12 for sigma ratios, +-30 for
 * logs) so output stays finite; such triangles are counted in uv_degenerate_triangles.
 * Stats: flipped_triangles (negative signed uv area), uv_degenerate_triangles,
 * boundary_overlaps (crossing pairs of boundary edges: a global overlap), area-weighted
 * mean and max of both distortions, stretch_l2 and stretch_linf (Sander, Snyder, Gortler,
 * Hoppe 2001, with uv scaled to the surface area, so 1 is ideal), boundary_length,
 * seam_edges, and times per stage (topology, cut, assemble, factorize, solve, distortion). */
#ifndef MESHD_PARAM_H
#define MESHD_PARAM_H

#include <stdbool.h>
#include <stdint.h>

#include "algo/parameterize_params.h"
#include "mesh.h"
#include "op.h"
#include "run.h"
#include "stats.h"

/* The operation table entry "parameterize". */
extern const meshd_op meshd_op_parameterize;

/* Defaults (those of the operation table). */
static inline void meshd_param_params_init(meshd_param_params *p)
{
    meshd_op_defaults(&meshd_op_parameterize, p);
}

/* Parameterize `in` into a new mesh *out with the fields above; stats may be NULL.
 * Returns MESHD_OK; MESHD_E_TOPOLOGY (several components, non-manifold, inconsistently
 * oriented, or not a disk with cut = none), MESHD_E_PARAM (a pin that is not a vertex),
 * MESHD_E_SOLVER, MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT; *out untouched on
 * failure. */
meshd_status meshd_parameterize(const meshd_mesh *in, const meshd_param_params *p,
                                meshd_mesh **out, meshd_stats *stats, meshd_run *run)
    __attribute__((warn_unused_result));

/* The distortion of a uv map of m (uv: 2 per vertex), for the stats and for tests. */
typedef struct meshd_uv_quality {
    size_t flipped;                 /* triangles with negative signed uv area */
    size_t degenerate;              /* uv area 0 up to rounding */
    double angle_mean, angle_max;   /* sigma1/sigma2, mean weighted by 3D area */
    double area_mean, area_max;     /* |log area ratio|, mean weighted by 3D area */
    double stretch_l2, stretch_linf;
    double signed_area;             /* total signed uv area */
} meshd_uv_quality;

/* Measure uv on m; when angle_field / area_field are not NULL they get the per-vertex
 * averages (vertex_count doubles each). Returns MESHD_OK or MESHD_E_NOMEM. */
meshd_status meshd_uv_measure(const meshd_mesh *m, const double *uv, meshd_uv_quality *q,
                              double *angle_field, double *area_field, meshd_run *run)
    __attribute__((warn_unused_result));

/* Pairs of crossing boundary edges of a layout in [0,1]^2 (loop: the boundary's nb vertices
 * in order): 0 with no flipped triangle means one-to-one. MESHD_E_NOMEM. */
meshd_status meshd_uv_boundary_overlaps(const double *uv, const int32_t *loop, size_t nb,
                                        size_t *crossings, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
