/* isotropic: edge-based remeshing of one manifold piece, remesh method=isotropic|adaptive
 * (Botsch and Kobbelt 2004, "A remeshing approach to multiresolution modeling"; the
 * adaptive sizing of Dunyach, Vanderhaeghe, Barthe and Botsch 2013 as the PMP library has it).
 *
 * Each iteration, with a target edge length L(x):
 *   1. split every edge longer than 4/3 L at its midpoint;
 *   2. collapse every edge shorter than 4/5 L into one end, unless that makes an edge
 *      longer than 4/3 L, breaks the link condition (the topology), turns a face over or
 *      leaves a triangle with an angle under 1 degree;
 *   3. flip edges that bring the four vertices' valences closer to 6 (4 on a boundary);
 *   4. move every free vertex towards the centroid of its neighbours, within its tangent plane;
 *   5. project every vertex back onto the input surface (its nearest point, through a
 *      uniform grid over the input triangles).
 * Boundaries and sharp edges (dihedral angle over feature_angle) are features: they are
 * split along themselves only, collapsed only along themselves, never flipped, their
 * vertices move only by splits and are projected onto the input's feature lines; a vertex
 * where features do not continue (a corner: other than two feature edges) never moves and
 * never goes. So a CAD part keeps its creases and every piece its topology.
 * L: isotropic, one length (target_edge_length, or the length that gives target_vertices
 * on the piece's area); adaptive, per point L = sqrt(6 e / k - 3 e^2) with k the input's
 * largest absolute principal curvature there (curvature.h, interpolated where the point
 * projects) and e = tolerance, the chordal error a circle of curvature k allows, clamped
 * to [min_edge_length, max_edge_length]. */
#ifndef MESHD_ISOTROPIC_H
#define MESHD_ISOTROPIC_H

#include <stdbool.h>
#include <stddef.h>

#include "mesh.h"
#include "run.h"

typedef struct meshd_isotropic_options {
    bool adaptive;
    double edge_length;          /* isotropic: L; adaptive: the default of the bounds */
    double tolerance;            /* adaptive: e */
    double min_edge_length, max_edge_length; /* adaptive bounds */
    double feature_angle_deg;    /* dihedral angle over which an edge is sharp; 180: none */
    unsigned iterations;
} meshd_isotropic_options;

typedef struct meshd_isotropic_report {
    size_t splits, collapses, flips;
    size_t feature_edges;        /* of the input (boundary edges included) */
    size_t corners;              /* vertices that never move */
} meshd_isotropic_report;

/* Remesh the piece m (connected or not, manifold, consistently oriented, no unused
 * vertices) into *out, with a field "feature" (1 on boundary and sharp-edge vertices).
 * Returns MESHD_OK, MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT (polled within the
 * caller's stage, which it splits into its iterations). */
meshd_status meshd_isotropic_remesh(const meshd_mesh *m, const meshd_isotropic_options *o,
                                    meshd_mesh **out, meshd_isotropic_report *rep, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
