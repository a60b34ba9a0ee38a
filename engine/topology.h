/* topology: the facts of a mesh (DESIGN.md §2, "the mesh facts"), in O(V + F).
 *
 * Definitions:
 * - edges: distinct undirected edges; components: face-connected through shared vertices;
 *   a vertex that no face uses counts in `vertices` and in chi but is in no component;
 * - boundary loops: cycles of edges that have exactly one face, vertices in order; every
 *   such edge is in exactly one loop. A loop starts at the tail of its lowest-numbered
 *   boundary half-edge and follows that half-edge's direction. At a vertex with more than
 *   two boundary edges the walk stays in the fan it came from (it turns around the vertex
 *   through two-face edges to the next boundary edge), so two loops touching at a vertex
 *   are two loops and a loop passing a pinch vertex twice is one; where that turn meets a
 *   non-manifold edge it takes the unused boundary edge there with the smallest edge id
 *   and closes when back at its first vertex. Around a non-manifold edge with an odd face
 *   count a loop may not close by boundary edges: it is then one loop, extended both
 *   ways, whose last and first vertex are joined by a non-manifold edge;
 * - non-manifold edge: shared by more than two faces;
 * - non-manifold vertex: on a non-manifold edge, or whose faces form more than one fan
 *   (edge-connected around the vertex), e.g. the tip of two cones touching;
 * - orientable: the faces can be given orientations such that every two-face edge is
 *   traversed in opposite directions by its faces (non-manifold edges are not considered);
 * - Euler characteristic V - E + F; genus (2 C - chi - b) / 2 summed over components,
 *   i.e. the sum of (2 - chi_i - b_i) / 2 with chi_i and b_i per face component,
 *   defined only when the mesh is manifold (no non-manifold edges or vertices) and
 *   orientable; a single component is the usual case;
 * - degenerate face: area 0 up to rounding (|cross| <= 1e-14 * longest edge squared, the
 *   cross product taken at the corner opposite the longest edge; exact zeros included);
 * - bbox: over all vertices (zeros for an empty mesh). */
#ifndef MESHD_TOPOLOGY_H
#define MESHD_TOPOLOGY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "mesh.h"
#include "run.h"

typedef struct meshd_topology {
    size_t vertices, faces, edges;
    size_t components;
    size_t boundary_loops;
    size_t nonmanifold_edges, nonmanifold_vertices;
    size_t degenerate_faces;
    long euler_characteristic;
    bool orientable;           /* faces can be oriented consistently (per component) */
    size_t misoriented_edges;  /* two-face edges whose faces run it the same way (0: the
                                  faces are consistently oriented as given) */
    bool genus_defined;
    long genus;
    double bbox_min[3], bbox_max[3];
    /* boundary loop i has vertices loop_vertices[loop_start[i] .. loop_start[i+1]) */
    size_t *loop_start;        /* boundary_loops + 1 */
    int32_t *loop_vertices;
} meshd_topology;

/* Compute the facts of m (builds the half-edge connectivity, frees it before returning;
 * peak extra memory about 110 bytes per vertex). Progress is reported within the caller's
 * current stage, which is left as it was.
 * pre: any triangle mesh; indices are checked.
 * out: a new meshd_topology (free with meshd_topology_free), set only on success.
 * Returns MESHD_OK, MESHD_E_INPUT (index out of range or repeated in a face, naming the
 * face), MESHD_E_LIMIT, MESHD_E_NOMEM, MESHD_E_CANCELED or MESHD_E_TIMEOUT. */
meshd_status meshd_topology_compute(const meshd_mesh *m, meshd_topology **out, meshd_run *run)
    __attribute__((warn_unused_result));

/* Free t and its loop arrays; NULL does nothing. */
void meshd_topology_free(meshd_topology *t);

#endif
