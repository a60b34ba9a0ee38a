/* cut: cut a closed or bounded surface open into a topological disk, for parameterization.
 *
 * Method: tree-cotree (Eppstein 2003) with the greedy shortest loops of Erickson and
 * Whittlesey ("Greedy optimal homotopy and homology generators", SODA 2005):
 * 1. T: a shortest-path tree (Dijkstra on edge lengths) from the boundary (every boundary
 *    vertex a source at distance 0) or, on a closed mesh, from the vertex nearest the
 *    centroid of the vertices (lowest index on ties);
 * 2. C: a maximum spanning tree (Kruskal) of the dual graph over the interior edges not in
 *    T, weighted by d(u) + d(v) + |uv|, the length of the loop that edge uv closes with T;
 *    the 2g + b - 1 interior edges in neither T nor C close the shortest such loops
 *    (genus g, b boundary loops): the 2g handle loops and b - 1 paths joining the loops;
 * 3. the cut graph is every edge not in C (the boundary included); its dangling branches
 *    are pruned (an interior edge at a vertex of cut degree 1 is removed, repeatedly), so
 *    what is left is the boundary, the loops and the joining paths;
 * 4. a closed genus-0 mesh prunes to nothing: it is cut along the shortest path between
 *    two vertices far apart (a = farthest from the root, b = farthest from a), of at
 *    least two edges, so the map of the sphere has a long boundary to spread over;
 * 5. each vertex's fan is split into wedges at the cut edges, one output vertex per wedge.
 * The complement of the cut graph is a tree of triangles, hence an open disk, so the cut
 * mesh is a disk. O(V log V) time (Dijkstra; the dual tree's edges are radix-sorted, so
 * that part is linear): about 70 ms for a 43k-vertex mesh, 1 s for 1M vertices. Peak
 * memory about 250 bytes per vertex on top of the input and the output.
 * Loops of the greedy system all pass through the root (closed mesh) or end on the
 * boundary, so the seam is short but not the shortest cut graph (NP-hard, Erickson and
 * Har-Peled 2004). Error messages are worded for the parameterize operation, the user. */
#ifndef MESHD_CUT_H
#define MESHD_CUT_H

#include <stddef.h>
#include <stdint.h>

#include "mesh.h"
#include "run.h"

/* Cut a connected, manifold, orientable triangle mesh into a topological disk (one
 * boundary loop, Euler characteristic 1).
 * pre: every vertex is in a face; faces need not be consistently oriented (orientable is
 *      enough: the wedges are found through shared edges, whatever their direction).
 * in:            the mesh, borrowed, unchanged.
 * source_vertex: receives a new array (meshd_malloc; free with meshd_free) of the output's
 *                vertex_count entries: the input vertex of each output vertex.
 * seam_edges:    may be NULL; receives the number of interior input edges cut (each is
 *                two boundary edges of the output).
 * out:           receives a new mesh (meshd_mesh_free) with:
 * - faces in the input order, face f with the input face f's corners in the same order,
 *   each corner's index replaced by its wedge's vertex;
 * - vertices 0 .. in->vertex_count - 1 the input vertices in order (each keeps the wedge
 *   of its lowest-numbered corner), then one vertex per further wedge, in order of the
 *   lowest corner of the wedge; a disk comes back unchanged with the identity map;
 * - positions and every vertex field copied from the source vertex, face fields copied,
 *   texture coordinates dropped, the reader's counts kept.
 * Returns MESHD_OK; on failure (*out, *source_vertex and *seam_edges untouched, nothing
 * allocated) MESHD_E_TOPOLOGY and a message saying what the mesh is (no faces, a vertex in no
 * face, N components, N non-manifold edges, N non-manifold vertices, not orientable),
 * MESHD_E_INPUT (bad index, from the half-edge build; a coordinate not finite),
 * MESHD_E_LIMIT, MESHD_E_NOMEM, or
 * MESHD_E_CANCELED / MESHD_E_TIMEOUT (polled within the caller's stage, which is left as
 * it was). */
meshd_status meshd_cut_to_disk(const meshd_mesh *in, meshd_mesh **out, int32_t **source_vertex,
                               size_t *seam_edges, meshd_run *run) __attribute__((warn_unused_result));

#endif
