/* geodesic: distance along the surface from source vertices by the heat method, the
 * operation "geodesic".
 *
 * Crane, Weischedel and Wardetzky, "Geodesics in Heat" (TOG 2013): heat flows from the
 * sources for a short time t, (M + t L) u = delta; its normalized gradient X = -grad u /
 * |grad u| points along the geodesics; the distance is the function whose gradient is
 * closest to X, L phi = -div X (L the positive semidefinite cotan Laplacian, M the lumped
 * masses), shifted so that the sources are at 0. t = time_factor h^2, h the mean edge
 * length (the paper's choice at time_factor 1).
 *
 * All operators live on one intrinsic triangulation (solve/laplacian.h): by default the
 * robust Laplacian's (the tufted cover flipped to intrinsic Delaunay, Sharp and Crane
 * 2020), which works on non-manifold, degenerate and obtuse meshes alike and gives the
 * paper's recommended Delaunay operator; laplacian=cotan takes the mesh's own faces.
 * Gradients and divergences are computed on the same triangles as the Laplacian.
 *
 * Boundaries (the paper, Section 3.2): neumann (zero flux, the natural condition),
 * dirichlet (u = 0 on the boundary; a source on it keeps its Neumann heat) or average
 * (their mean, which the paper finds most accurate near boundaries).
 *
 * Several components: the Poisson problem is solved with one vertex fixed per component
 * (connected by edges of positive weight); a component without a source has no distance:
 * its vertices get -1 (not NaN or infinity, which no mesh format or Draco quantization
 * keeps usefully), and unused vertices too; the stats count them.
 *
 * The two factorizations are the cost of a query; with a cache in the run (cache.h), they
 * are kept under the run's cache_key and the parameters they depend on (laplacian,
 * time_factor, boundary), so a second query on the same stored mesh costs solves only
 * (stat factor_reused). Sources do not enter the factors.
 *
 * Stats: sources, components, unreachable_vertices, max_distance, mean_edge_length, t,
 * intrinsic_flips, boundary_vertices, factor_reused, factor_nnz, and the times of the
 * precomputation, the heat solve, the Poisson solve. */
#ifndef MESHD_GEODESIC_H
#define MESHD_GEODESIC_H

#include "mesh.h"
#include "op.h"
#include "run.h"
#include "stats.h"

typedef enum meshd_geodesic_boundary {
    MESHD_GEODESIC_NEUMANN,
    MESHD_GEODESIC_DIRICHLET,
    MESHD_GEODESIC_AVERAGE
} meshd_geodesic_boundary;

typedef enum meshd_geodesic_laplacian {
    MESHD_GEODESIC_ROBUST,
    MESHD_GEODESIC_COTAN
} meshd_geodesic_laplacian;

typedef struct meshd_geodesic_params {
    meshd_list sources;         /* vertex indices */
    meshd_list source_points;   /* x, y, z of each point, snapped to the nearest used vertex */
    double time_factor;         /* t = time_factor h^2 */
    meshd_geodesic_boundary boundary;
    meshd_geodesic_laplacian laplacian;
} meshd_geodesic_params;

/* The operation table entry "geodesic". */
extern const meshd_op meshd_op_geodesic;

static inline void meshd_geodesic_params_init(meshd_geodesic_params *p)
{
    meshd_op_defaults(&meshd_op_geodesic, p);
}

/* The distance from the sources: a copy of `in` with the vertex field "distance" (>= 0,
 * 0 at the sources, -1 where no source can be reached); stats may be NULL.
 * Returns MESHD_OK, MESHD_E_PARAM (no source, a source out of range or on no face),
 * MESHD_E_INPUT (bad indices), MESHD_E_SOLVER, MESHD_E_NOMEM, MESHD_E_CANCELED,
 * MESHD_E_TIMEOUT; *out untouched on failure. */
meshd_status meshd_geodesic(const meshd_mesh *in, const meshd_geodesic_params *p,
                            meshd_mesh **out, meshd_stats *stats, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
