/* remesh: the operation "remesh": importance-map remeshing (method "importance", below)
 * and edge-based isotropic and curvature-adaptive remeshing (methods "isotropic" and
 * "adaptive", isotropic.h: on each manifold piece, boundaries and sharp edges kept; fields
 * feature; the same quality and distance stats).
 *
 * Alliez, Meyer and Desbrun, "Interactive geometry remeshing" (SIGGRAPH 2002), with the
 * density-weighted Lloyd relaxation of Alliez, Colin de Verdière, Devillers and Isenburg,
 * "Isotropic surface remeshing" (SMI 2003):
 * 1. parameterize: LSCM (parameterize.h, conformal, so isotropic triangles in the plane lift to
 *    isotropic triangles on the surface), with cut = auto for closed or multiply-bounded
 *    input (the surface is cut into a disk along a seam);
 * 2. importance map over the uv square, `resolution` pixels a side: the number of vertices
 *    each pixel should receive, rho(u) = K * s(u) * sigma(u) per unit uv area, with
 *      sigma = A_3d / A_uv   the area stretch: integrated exactly, each input triangle's
 *                            3D area is deposited into the pixels it covers (a triangle
 *                            smaller than a pixel into the pixel of its centroid), so a
 *                            uniform s gives a uniform density on the surface, however
 *                            much the conformal map shrinks a protrusion;
 *      s = 1 + curvature_weight * min(c / c_mean, curvature_clamp)   the curvature term,
 *                            c = |k_min| + |k_max| (curvature = total) or |H| (mean) of
 *                            the cotan operators (curvature.h), c_mean its area-weighted
 *                            mean, rasterized and smoothed by a Gaussian of filter_radius
 *                            pixels (normalized over the covered pixels);
 *      K                     so that the map integrates to the interior vertex budget;
 *    the per-vertex stretch used where a density is needed at a point (boundary spacing,
 *    Lloyd) is the 3D-area-weighted geometric mean over the vertex's triangles, smoothed
 *    twice over the mesh, interpolated in the uv triangle: resolution-independent;
 * 3. halftoning: serpentine Floyd-Steinberg error diffusion of the pixel counts (errors
 *    diffused only between covered pixels, so the count is kept to a sample or two); a
 *    pixel that gets k samples places them inside its own input triangles in proportion to
 *    their 3D area (uniform barycentric samples), so dense, shrunk regions are sampled
 *    analytically rather than at pixel resolution. Boundary samples: the boundary and the
 *    seam are split into chains between their branch points, each chain sampled in 3D by
 *    arc length with spacing h = sqrt(2 / (sqrt(3) rho_3d)) (the edge of an equilateral
 *    triangulation of that vertex density); a seam's samples are shared by its two sides;
 * 4. Lloyd: lloyd_iterations steps moving each interior sample to the centroid of its
 *    Voronoi cell in the uv plane under the density rho^2 (a centroidal Voronoi
 *    tessellation of density f has point density f^(1/2) in 2D), cells from the
 *    constrained Delaunay triangulation, clipped to its triangles (the circumcentre, or
 *    the longest edge's midpoint for an obtuse triangle), boundary samples fixed; the
 *    triangulation is kept between steps and repaired by flips (delaunay.h);
 * 5. constrained Delaunay triangulation of the samples in the uv plane (delaunay.h), the
 *    boundary polygon as constraints;
 * 6. lift: each interior sample located in the input's uv triangles (a uniform grid) and
 *    interpolated barycentrically; boundary samples are on input edges already. Seam
 *    samples being shared, a closed input gives a closed output of the same genus.
 *
 * 7. flips (optional, the default): interior edges are flipped in 3D where that raises the
 *    smaller minimum angle of their two triangles, between triangles within 20 degrees of
 *    coplanar: this removes the few bad triangles where LSCM is locally far from
 *    conformal (the uv triangle is good, its lift is not); positions are unchanged;
 *    then relax_iterations steps of tangential relaxation: each vertex that is not on the
 *    boundary or seam moves towards the density-weighted centroid of its triangles, the
 *    step mapped to uv through the Jacobian of the input triangle under it (so it stays on
 *    the input), kept only where the smallest angle around it does not decrease; then the
 *    flips again.
 *
 * Topology: what parameterize accepts (connected, manifold, oriented; a disk or cut = auto).
 * Output: the new mesh with fields importance (the map at each vertex, normalized so that
 * its area-weighted mean over the input surface is 1: the relative density requested
 * there) and uv (the vertex's position in the parameterization; a seam vertex takes one
 * side's). Stats: vertex and face counts, target error, boundary/interior samples, min
 * angle, share of triangles with an angle under 30 degrees and share of angles under 30,
 * degenerate faces, Hausdorff distances (one-sided both ways and symmetric, over the
 * vertices and face centroids of each mesh, relative to the input's bbox diagonal),
 * parameterization facts, and times per stage. */
#ifndef MESHD_REMESH_H
#define MESHD_REMESH_H

#include <stdbool.h>
#include <stddef.h>

#include "mesh.h"
#include "op.h"
#include "run.h"
#include "stats.h"

typedef enum { MESHD_REMESH_CURV_TOTAL, MESHD_REMESH_CURV_MEAN } meshd_remesh_curvature;
typedef enum { MESHD_REMESH_IMPORTANCE, MESHD_REMESH_ISOTROPIC, MESHD_REMESH_ADAPTIVE } meshd_remesh_method;

typedef struct meshd_remesh_params {
    meshd_remesh_method method;      /* importance (above), isotropic or adaptive (isotropic.h) */
    size_t target_vertices;          /* vertices of the result, about */
    double target_edge_length;       /* isotropic, adaptive: L; 0 = from target_vertices */
    unsigned iterations;             /* isotropic, adaptive */
    double feature_angle;            /* isotropic, adaptive: degrees; 180 = no sharp edges */
    double tolerance;                /* adaptive: chordal error; 0 = L / 50 */
    double min_edge_length, max_edge_length; /* adaptive; 0 = L / 5 and L */
    double curvature_weight;         /* 0 = uniform density on the surface */
    meshd_remesh_curvature curvature;
    double curvature_clamp;          /* c / c_mean capped at this */
    double filter_radius;            /* Gaussian sigma, pixels of the map */
    unsigned resolution;             /* map pixels per side */
    unsigned lloyd_iterations;
    bool flips;                      /* final 3D edge flips */
    unsigned relax_iterations;       /* final tangential relaxation steps */
    bool measure_distance;           /* Hausdorff stats */
} meshd_remesh_params;

/* The operation table entry "remesh". */
extern const meshd_op meshd_op_remesh;

/* Defaults (those of the operation table). */
static inline void meshd_remesh_params_init(meshd_remesh_params *p)
{
    meshd_op_defaults(&meshd_op_remesh, p);
}

/* Remesh `in` into a new mesh *out (fields importance, uv); stats may be NULL.
 * importance: NULL, or receives a new array (meshd_malloc) of resolution^2 doubles, row 0
 *             at v = 0: the map in vertices per pixel (0 outside the domain), for pictures;
 *             NULL with methods isotropic and adaptive, which make no map.
 * Returns MESHD_OK; MESHD_E_TOPOLOGY (what parameterize refuses), MESHD_E_PARAM,
 * MESHD_E_SOLVER, MESHD_E_INTERNAL (the triangulation failed: a bug), MESHD_E_NOMEM,
 * MESHD_E_CANCELED, MESHD_E_TIMEOUT; on failure *out and *importance are untouched. */
meshd_status meshd_remesh(const meshd_mesh *in, const meshd_remesh_params *p, meshd_mesh **out,
                          double **importance, meshd_stats *stats, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
