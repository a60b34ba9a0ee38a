/* curvature: per-vertex normals, areas, mean, Gaussian and principal curvatures and
 * principal directions of a triangle mesh.
 *
 * method "cotan": the discrete operators of Meyer, Desbrun, Schröder and Barr (2002):
 *   H = −½ (Δx · n) with the cotan Laplacian over the mixed Voronoi area, K = angle defect
 *   (2π − Σθ) / A, k_min,max = H ∓ sqrt(max(H² − K, 0)); directions from a least-squares
 *   fit of the second fundamental form over the one-ring (z = a x² + b xy + c y² in the
 *   tangent frame). Exact in the limit on regular triangulations, not on irregular ones.
 *   weights "robust": Δx from the robust Laplacian (solve/laplacian.h: the cotan Laplacian
 *   of the intrinsic Delaunay triangulation of the mollified tufted cover) over the same
 *   mixed areas: the same on an intrinsically Delaunay mesh, closer on irregular ones (an
 *   irregular torus: 7.7 % RMS error of H against 9.9 %); K stays the angle defect.
 * method "fit": a cubic jet fit (Cazals and Pouget, "Estimating differential quantities
 *   using polynomial fitting of osculating jets", 2003): per vertex, the height function
 *   z = Σ c_ij x^i y^j (1 ≤ i + j ≤ 3) is fitted by least squares to the vertices of the
 *   fit_rings-ring neighbourhood in the frame of the vertex normal; H, K, k_min, k_max and
 *   the directions are those of the fitted surface at the vertex (first and second
 *   fundamental forms of the jet, its gradient included). It converges on irregular
 *   triangulations (error O(h²)).
 *
 * Conventions (both methods): normals are angle-weighted and point outward on consistently
 * oriented closed meshes (counter-clockwise faces); H = (k_min + k_max)/2 > 0 on a sphere
 * (H = 1/r); K = k_min k_max; k_min ≤ k_max; dir_min, dir_max unit tangent vectors (a line
 * field: the sign is arbitrary) with dir_max = normal × dir_min.
 * Boundary vertices (on an edge with one face): is_boundary = 1; the cotan formulas do not
 * define H and K there (the one-ring is open), so both methods use the jet fit there; the
 * Gauss–Bonnet check of the stats uses the boundary angle defect π − Σθ at those vertices.
 * Degenerate faces add nothing (cot 0, area 0); a vertex left with zero area also uses the
 * fit; a vertex whose neighbourhood cannot be fitted (fewer than 3 neighbours in general
 * position) gets zero curvature and the frame of its normal. No output is ever NaN. */
#ifndef MESHD_CURVATURE_H
#define MESHD_CURVATURE_H

#include "mesh.h"
#include "op.h"
#include "run.h"
#include "stats.h"

typedef enum meshd_curvature_method {
    MESHD_CURVATURE_COTAN = 0,
    MESHD_CURVATURE_FIT = 1
} meshd_curvature_method;

typedef enum meshd_curvature_weights {
    MESHD_CURVATURE_WEIGHTS_COTAN,
    MESHD_CURVATURE_WEIGHTS_ROBUST
} meshd_curvature_weights;

typedef struct meshd_curvature_params {
    meshd_curvature_method method;
    meshd_curvature_weights weights; /* method=cotan: the Laplacian H comes from */
    unsigned fit_rings;   /* rings of neighbours the fit uses, 1..4 */
} meshd_curvature_params;

/* The operation table entry "curvature". */
extern const meshd_op meshd_op_curvature;

/* Defaults (those of the operation table). */
static inline void meshd_curvature_params_init(meshd_curvature_params *p)
{
    meshd_op_defaults(&meshd_op_curvature, p);
}

/* Compute the curvature fields of `in` into a copy of it.
 * pre: valid triangle mesh with at least one face.
 * p:   NULL for defaults.
 * out: new mesh = in + fields normal(3) vertex_area mean_curvature gaussian_curvature k_min
 *      k_max dir_min(3) dir_max(3) is_boundary.
 * stats: method, conventions, Gauss–Bonnet sum and 2πχ, min/mean/max per scalar field,
 *      time per stage. May be NULL.
 * Returns MESHD_OK, MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT; on failure *out is
 * untouched. */
meshd_status meshd_curvature(const meshd_mesh *in, const meshd_curvature_params *p,
                             meshd_mesh **out, meshd_stats *stats, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
