/* simplify: mesh simplification by quadric error metrics, the operation "simplify".
 *
 * Garland and Heckbert, "Surface Simplification Using Quadric Error Metrics" (SIGGRAPH
 * 1997): each vertex carries the quadric of the planes of its faces (area-weighted and
 * normalized, so that v^T Q v is the mean squared distance of v to those planes); the edge
 * whose collapse costs least is collapsed, to the point minimizing the summed quadric of
 * its two ends when that 3x3 system is well conditioned, else to the better of the ends and
 * the midpoint; the cost is kept in a heap with lazily dropped stale entries. Boundary
 * edges add the plane through the edge perpendicular to its face (weight 100), so the
 * boundary keeps its shape.
 *
 * A collapse is refused when it would
 * - change the topology (preserve_topology): the ends must share exactly the vertices
 *   opposite the edge (the link condition), each edge they merge into must keep a face
 *   (a triangle hanging by a vertex or a fin's edge does not vanish) and stay non-manifold
 *   where it was, no face may end up twice, no part vanish;
 * - move the boundary (preserve_boundary): a boundary vertex only collapses along a
 *   boundary edge, and an interior vertex into a boundary one (which stays where it is);
 *   an interior edge between two boundary vertices is never collapsed;
 * - flip or fold a face (its normal turning by more than 80 degrees from before the
 *   collapse or from the input's), or make one degenerate (its smallest angle under 1
 *   degree where it was not already).
 * Edges of three or more faces are never collapsed, and their vertices stay where they
 * are: non-manifold spots are kept as they are.
 * Per-vertex fields of the input are carried over, interpolated along each collapsed edge
 * at the new position's parameter; with attribute_weight > 0 they take part in the
 * quadrics instead (Hoppe, "New quadric metric for simplifying meshes with appearance
 * attributes", 1999: each face adds, per field component, the squared difference from the
 * field's linear interpolant over the face, the component scaled so that its whole range
 * counts as attribute_weight bbox diagonals), so collapses avoid where the fields vary and
 * the new vertex gets the quadric's best values, kept within the field's input range. The
 * fields that name things rather than measure them (source_vertex, vertex_id, chart,
 * is_boundary) are neither interpolated nor weighed: the vertex that stays keeps its
 * value. Texture coordinates per face corner are dropped.
 *
 * A collapse refused at a vertex is tried again when that vertex's ring changes.
 * Stats: faces and vertices before and after, target_faces, target_reached (0/1, and why it
 * stopped: "target", "max_error", "no valid collapse"), collapses, max_error (the largest
 * sqrt of a performed collapse's cost, relative to the bbox diagonal: an RMS distance to
 * the planes it replaces, the fields' weighed deviations included when attribute_weight is
 * set), refused_topology, refused_fold, refused_boundary,
 * min angle, the Hausdorff distance to the input both ways (sampled, relative to the
 * diagonal) and the times. */
#ifndef MESHD_SIMPLIFY_H
#define MESHD_SIMPLIFY_H

#include <stdbool.h>
#include <stddef.h>

#include "mesh.h"
#include "op.h"
#include "run.h"
#include "stats.h"

typedef struct meshd_simplify_params {
    size_t target_faces;     /* faces of the result; 0: target_ratio of the input's */
    double target_ratio;     /* used when target_faces is 0 */
    double max_error;        /* stop before a collapse costing more (relative to the bbox
                                diagonal); 0 = no limit */
    bool preserve_boundary;
    bool preserve_topology;
    double attribute_weight; /* the fields in the quadrics (Hoppe 1999); 0 = interpolated */
    bool measure_distance;   /* the Hausdorff stats */
} meshd_simplify_params;

/* The operation table entry "simplify". */
extern const meshd_op meshd_op_simplify;

static inline void meshd_simplify_params_init(meshd_simplify_params *p)
{
    meshd_op_defaults(&meshd_op_simplify, p);
}

/* Simplify `in` into a new mesh *out (the input's vertex fields carried); stats may be NULL.
 * Returns MESHD_OK (also when the target cannot be reached: the stats say how far it got),
 * MESHD_E_PARAM, MESHD_E_INPUT (bad indices), MESHD_E_LIMIT, MESHD_E_NOMEM,
 * MESHD_E_CANCELED, MESHD_E_TIMEOUT; *out untouched on failure. */
meshd_status meshd_simplify(const meshd_mesh *in, const meshd_simplify_params *p, meshd_mesh **out,
                            meshd_stats *stats, meshd_run *run) __attribute__((warn_unused_result));

#endif
