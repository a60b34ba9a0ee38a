/* laplacian: the discrete differential operators of Meyer, Desbrun, Schröder and Barr,
 * "Discrete Differential-Geometry Operators for Triangulated 2-Manifolds" (2002).
 *
 * Conventions: cotangents are computed stably as dot / |cross| with a guarded denominator
 * (a degenerate corner gets cot 0, never inf or NaN); the mixed Voronoi area gives each
 * vertex its Voronoi share of non-obtuse triangles and A/2 (obtuse corner) or A/4 (other
 * corners) of obtuse ones, so the areas sum to the surface area; the cotan Laplacian of the
 * positions is  Δx_i = 1/(2 A_i) Σ_j (cot α_ij + cot β_ij)(x_j − x_i)  =  −2 H n. */
#ifndef MESHD_LAPLACIAN_H
#define MESHD_LAPLACIAN_H

#include <math.h>

#include <stdbool.h>

#include "halfedge.h"
#include "mesh.h"
#include "run.h"
#include "solve/sparse.h"

/* Cotangent of the angle at p0 of triangle (p0, p1, p2): dot / |cross|, 0 when the corner
 * is degenerate (|cross| below 1e-15 |u| |v|, or a zero-length side). */
static inline double meshd_cot_at(const double *p0, const double *p1, const double *p2)
{
    double u[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
    double v[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
    double c[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    double cross = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    double dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    double scale = sqrt((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
    if (!(cross > 1e-15 * scale)) return 0.0;
    return dot / cross;
}

/* One pass over the faces that accumulates, per vertex (each output may be NULL):
 *   normal     3 per vertex: angle-weighted unit normal (Thürmer and Wüthrich 1998);
 *              a vertex whose faces are all degenerate gets (0, 0, 1);
 *   area       mixed Voronoi area;
 *   angle_sum  sum of the corner angles (the angle defect is 2π − angle_sum inside);
 *   laplace    3 per vertex: ½ Σ_j (cot α_ij + cot β_ij)(x_j − x_i), i.e. A_i Δx_i.
 * Precondition: valid indices. Arrays hold vertex_count (or 3 x) doubles. */
void meshd_vertex_geometry(const meshd_mesh *m, double *normal, double *area,
                           double *angle_sum, double *laplace);

/* ---- the one Laplacian builder ----
 *
 * Every operation that needs Laplacian weights takes them from here (smoothing, fairing,
 * Laplacian mesh optimization, harmonic maps, LSCM), so the formula and its guards live in
 * one place and a more robust operator can replace it in this file alone. */

typedef enum meshd_laplacian_weights {
    MESHD_WEIGHTS_UNIFORM,   /* w_ij = 1 for each edge (graph Laplacian, umbrella) */
    MESHD_WEIGHTS_COTAN,     /* w_ij = ½ (cot α_ij + cot β_ij), the opposite angles */
    MESHD_WEIGHTS_ROBUST     /* the robust Laplacian below: an edge list of its own, not
                              * on the adjacency's slots */
} meshd_laplacian_weights;

typedef enum meshd_laplacian_clamp {
    MESHD_CLAMP_NONE,        /* the cotan weights as they are (negative across obtuse pairs) */
    MESHD_CLAMP_EACH,        /* ½ (max(cot α, 0) + max(cot β, 0)): each corner clamped */
    MESHD_CLAMP_SUM          /* max(½ (cot α + cot β), 0): the edge's sum clamped */
} meshd_laplacian_clamp;

typedef struct meshd_laplacian_options {
    meshd_laplacian_weights weights;
    meshd_laplacian_clamp clamp;   /* cotan only */
    bool mollify;                  /* cotan only: the cotangents of the side lengths all
                                    * grown by the least epsilon that leaves every triangle
                                    * a margin of 1e-5 mean edge lengths in the triangle
                                    * inequality (Sharp and Crane's intrinsic mollification,
                                    * below): needles and zero-area triangles get bounded
                                    * weights, each triangle a valid metric; epsilon is 0
                                    * (the weights those of the positions, up to rounding)
                                    * on a mesh without such triangles */
    bool normalize_rows;           /* divide each row by its sum: a convex combination of
                                    * the neighbours; a row whose sum is not positive gets
                                    * uniform weights 1 / valence */
    const double *positions;       /* 3 per vertex; NULL: the mesh's own */
    const uint32_t *corner_slots;  /* meshd_adjacency_corner_slots of the adjacency, for
                                    * callers that rebuild the weights often; NULL: the slots
                                    * are looked up (a binary search per corner) */
} meshd_laplacian_options;

/* The Laplacian's edge weights on the slots of the adjacency: w[s] for slot s = (row i,
 * neighbour adj->neighbor[s]), adj->start[vertex_count] doubles. Symmetric unless
 * normalize_rows. Cotan weights are accumulated face by face in face order with the
 * guarded cotangent above (a degenerate corner adds 0), so they are finite.
 * pre: adj is the adjacency of m. Returns MESHD_OK or MESHD_E_CANCELED / MESHD_E_TIMEOUT
 * (run polled per 4096 faces); w is then partial. */
meshd_status meshd_laplacian_edge_weights(const meshd_mesh *m, const meshd_adjacency *adj,
                                          const meshd_laplacian_options *o, double *w,
                                          meshd_run *run)
    __attribute__((warn_unused_result));

/* The Laplacian matrix of those weights (symmetric, stored as its upper triangle, for
 * CHOLMOD): L_ij = w_ij for each edge, L_ii = −Σ_j w_ij, so rows sum to zero and L is
 * negative semidefinite for non-negative weights. With the cotan weights (L x)_i = A_i Δx_i
 * with the Δ above. o->normalize_rows must be false (the matrix would not be symmetric).
 * Returns MESHD_OK, MESHD_E_INPUT (bad indices, from the adjacency), MESHD_E_NOMEM,
 * MESHD_E_CANCELED; *out untouched on failure. */
meshd_status meshd_laplacian_matrix(const meshd_mesh *m, const meshd_laplacian_options *o,
                                    meshd_sparse **out, meshd_run *run)
    __attribute__((warn_unused_result));

/* ---- the robust Laplacian ----
 *
 * Sharp and Crane, "A Laplacian for Nonmanifold Triangle Meshes" (SGP 2020): the cotan
 * Laplacian of an intrinsic Delaunay triangulation of the mesh's tufted cover (two copies
 * of every face, glued so every edge has two sides, non-manifold edges in the cyclic order
 * of their faces about the edge), with the edge lengths mollified (all grown by the least
 * epsilon that gives every triangle a margin of 1e-5 mean edge lengths). Its weights are
 * never negative on any triangle mesh, non-manifold, degenerate or obtuse, so
 * M - h L stays symmetric positive definite; on a mesh that is already intrinsically
 * Delaunay it is the cotan Laplacian. The flips can join vertices that share no mesh edge,
 * so it comes as an edge list, not on the adjacency's slots. */
typedef struct meshd_laplacian_edges {
    size_t count;
    int32_t *i, *j;      /* endpoints, i < j (a pair may repeat: the weights add) */
    double *w;           /* >= 0: L_ij = w, L_ii = -sum of the row */
    double *mass;        /* per vertex: lumped (barycentric) area of the intrinsic triangles */
    size_t flips;        /* intrinsic edge flips made */
} meshd_laplacian_edges;

/* The robust Laplacian of m with positions (3 per vertex; NULL: the mesh's own) into *out
 * (free with meshd_laplacian_edges_free). pre: valid indices. Returns MESHD_OK, MESHD_E_INPUT
 * (bad indices), MESHD_E_NOMEM, MESHD_E_CANCELED / MESHD_E_TIMEOUT; *out untouched on
 * failure. */
meshd_status meshd_laplacian_robust(const meshd_mesh *m, const double *positions,
                                    meshd_laplacian_edges *out, meshd_run *run)
    __attribute__((warn_unused_result));
/* Free the arrays of e and zero it; NULL does nothing. */
void meshd_laplacian_edges_free(meshd_laplacian_edges *e);

/* ---- intrinsic triangulations ----
 *
 * A triangulation of the mesh's vertices known by its edge lengths: the robust Laplacian's
 * (the tufted cover flipped to intrinsic Delaunay) or the mesh's own faces, both with the
 * mollified lengths above. An algorithm that needs operators besides the Laplacian's
 * weights (the gradient and divergence of the heat method) computes all of them on these
 * triangles, so that they agree with the Laplacian: the cotan weights of a triangulation's
 * triangles, times `weight`, are its Laplacian. A triangle may repeat a vertex (an
 * intrinsic triangulation can have loops); its lengths are a valid metric. */
typedef struct meshd_intrinsic {
    size_t count;          /* triangles */
    int32_t *vert;         /* 3 per triangle: its corners */
    double *len;           /* 3 per triangle: len[3 T + k] from corner k to corner k + 1 */
    double weight;         /* what each triangle counts for: 1/2 in the tufted cover (two
                            * copies of every face), 1 for the mesh's faces */
    size_t flips;          /* intrinsic edge flips made (robust) */
} meshd_intrinsic;

/* The robust Laplacian's triangulation (robust) or the mesh's faces (not robust), with
 * positions (3 per vertex; NULL: the mesh's own), into *out (free with
 * meshd_intrinsic_free). pre: valid indices. Returns MESHD_OK, MESHD_E_NOMEM,
 * MESHD_E_CANCELED / MESHD_E_TIMEOUT; *out untouched on failure. */
meshd_status meshd_intrinsic_build(const meshd_mesh *m, const double *positions, bool robust,
                                   meshd_intrinsic *out, meshd_run *run)
    __attribute__((warn_unused_result));
/* Free the arrays of t and zero it; NULL does nothing. */
void meshd_intrinsic_free(meshd_intrinsic *t);

/* The cotangent of the angle facing side a of a triangle with sides a, b, c: 0 when they
 * make no triangle. */
double meshd_cot_of_sides(double a, double b, double c);
/* The area of a triangle with sides a, b, c (Kahan's stable Heron): 0 when they make no
 * triangle. */
double meshd_area_of_sides(double a, double b, double c);

/* Mass matrix: the diagonal of mixed Voronoi areas A_i (its trace is the surface area).
 * pre: valid indices. Returns MESHD_OK or MESHD_E_NOMEM; *out untouched on failure. */
meshd_status meshd_mass_matrix(const meshd_mesh *m, meshd_sparse **out, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
