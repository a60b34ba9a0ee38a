/* halfedge: mesh connectivity, built on demand in O(V + F).
 *
 * Two structures:
 * - meshd_adjacency: for each vertex, its neighbours (ascending) and, per neighbour, how
 *   many faces contain that edge (1: boundary, 2: interior, > 2: non-manifold). Small;
 *   what per-vertex operators need.
 * - meshd_halfedge: half-edge h = 3f + k is the directed edge faces[3f+k] ->
 *   faces[3f+(k+1)%3]; next(h) = 3f + (k+1)%3 is implicit; twin[h] is the other half-edge of
 *   the same edge when the edge has exactly two faces (whatever their orientation), else -1;
 *   edge[h] the undirected edge index. Edges are numbered in order of first appearance
 *   (scanning h = 0, 1, ...). About 84 bytes per vertex on a closed mesh.
 * Both builds are O(V + F) (counting sorts, no hashing; the adjacency also sorts each
 * vertex's own neighbour row, heapsort for a long one), check the indices (MESHD_E_INPUT naming the face when an index is out of range
 * or repeated within a face; MESHD_E_LIMIT beyond 357,913,941 faces), poll the run, and
 * on failure free everything, leave *out untouched and return the status (details in run). */
#ifndef MESHD_HALFEDGE_H
#define MESHD_HALFEDGE_H

#include <stddef.h>
#include <stdint.h>

#include "mesh.h"
#include "run.h"

typedef struct meshd_adjacency {
    size_t vertex_count;
    uint32_t *start;       /* vertex_count + 1 offsets into neighbor/faces */
    int32_t *neighbor;     /* neighbours of vertex v: neighbor[start[v] .. start[v+1]) */
    uint16_t *faces;       /* faces on edge (v, neighbor[i]), saturating at 65535 */
} meshd_adjacency;

/* The slot of neighbour j in the adjacency row of vertex i (rows are ascending): j's index
 * in neighbor[], or start[i + 1] when j is not a neighbour of i. O(log valence); a scan
 * for the usual short row (a mesh's rows hold about 6), whose branches predict better. */
static inline uint32_t meshd_adjacency_slot(const meshd_adjacency *a, int32_t i, int32_t j)
{
    uint32_t lo = a->start[i], hi = a->start[i + 1];
    if (hi - lo <= 12) {
        while (lo < hi && a->neighbor[lo] < j) lo++;
        return lo < hi && a->neighbor[lo] == j ? lo : hi;
    }
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (a->neighbor[mid] < j) lo = mid + 1; else hi = mid;
    }
    return lo < a->start[i + 1] && a->neighbor[lo] == j ? lo : a->start[i + 1];
}

/* The adjacency slots of every face corner's edge, for code that accumulates per edge face
 * by face many times (a Laplacian rebuilt every step): (*out)[6 f + 2 k] is the slot of
 * faces[3f + (k+1)%3] in the row of faces[3f + k], (*out)[6 f + 2 k + 1] the reverse.
 * A new array of 6 face_count entries (meshd_malloc; free with meshd_free).
 * pre: a is the adjacency of m. Returns MESHD_OK or MESHD_E_NOMEM. */
meshd_status meshd_adjacency_corner_slots(const meshd_mesh *m, const meshd_adjacency *a,
                                          uint32_t **out, meshd_run *run)
    __attribute__((warn_unused_result));

/* Build the adjacency of m into *out (indices are checked). A vertex in no face has an
 * empty row. About 40 bytes per vertex (68 at peak while building). Returns MESHD_OK,
 * MESHD_E_INPUT, MESHD_E_LIMIT, MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT. */
meshd_status meshd_adjacency_build(const meshd_mesh *m, meshd_adjacency **out, meshd_run *run)
    __attribute__((warn_unused_result));
/* NULL does nothing. */
void meshd_adjacency_free(meshd_adjacency *a);

typedef struct meshd_halfedge {
    size_t face_count;
    size_t edge_count;
    int32_t *twin;            /* 3 * face_count; -1 on boundary and non-manifold edges */
    int32_t *edge;            /* 3 * face_count; undirected edge index */
    int32_t *edge_vertices;   /* 2 * edge_count; endpoints, smaller first */
    uint32_t *edge_faces;     /* edge_count; faces on the edge */
} meshd_halfedge;

/* Build the half-edge connectivity of m into *out (indices are checked). Returns as
 * meshd_adjacency_build. */
meshd_status meshd_halfedge_build(const meshd_mesh *m, meshd_halfedge **out, meshd_run *run)
    __attribute__((warn_unused_result));
/* NULL does nothing. */
void meshd_halfedge_free(meshd_halfedge *h);

/* The corners of each vertex: corner[start[v] .. start[v+1]) are the corners h = 3 f + k
 * (ascending) with faces[h] = v, i.e. the faces around v as h / 3. Two new arrays
 * (meshd_malloc; free with meshd_free): *start (vertex_count + 1), *corner (3 face_count).
 * pre: valid indices, 3 face_count <= UINT32_MAX. MESHD_E_NOMEM (nothing left allocated). */
meshd_status meshd_vertex_corners(const meshd_mesh *m, uint32_t **start, uint32_t **corner,
                                  meshd_run *run) __attribute__((warn_unused_result));

#endif
