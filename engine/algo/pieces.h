/* pieces: a triangle mesh split into connected, manifold, consistently oriented pieces.
 *
 * The operations that need a surface (parameterize, remesh) take any mesh through this:
 * every mesh-repair tool does the same. Faces are glued across each edge that has exactly
 * two faces, and oriented consistently (a face turned over is turned back: the orientation
 * most faces of a piece have wins); every other edge is cut open:
 * - an edge with more than two faces (a fin, a volumetric mesh's inner wall) is glued to
 *   none of them (where the faces stay joined through both end vertices' fans, as a fin's
 *   two surface faces on a closed box, the output still has the edge, between two faces);
 * - where no orientation agrees (a Moebius band) the edge that closes the loop is cut;
 * - a vertex whose faces form several fans (a pinch, two cones touching at the tip) gets
 *   one copy per fan.
 * A piece is then a face-connected set of glued faces. Vertices in no face are in no piece.
 * O(V + F) time (each vertex's edges are sorted, a short insertion sort or qsort); about
 * 100 bytes per face and 8 per vertex of work memory besides the pieces. */
#ifndef MESHD_PIECES_H
#define MESHD_PIECES_H

#include <stddef.h>
#include <stdint.h>

#include "mesh.h"
#include "run.h"
#include "stats.h"

typedef struct meshd_piece {
    meshd_mesh *mesh;        /* positions, faces, vertex and face fields of the input's */
    int32_t *source_vertex;  /* per piece vertex: the input vertex */
    int32_t *source_face;    /* per piece face: the input face */
    double area;             /* 3D surface area */
} meshd_piece;

typedef struct meshd_pieces {
    size_t count;
    meshd_piece *items;       /* in the order of their lowest input face */
    size_t vertices_added;    /* vertex copies beyond one per used input vertex */
    size_t nonmanifold_edges; /* edges with more than two faces, cut open */
    size_t misoriented_edges; /* two-face edges cut open because no orientation agrees */
    size_t faces_reoriented;  /* faces whose corners were reversed to match their piece */
    size_t unused_vertices;   /* vertices in no face, left out */
} meshd_pieces;

/* Split m into pieces.
 * group: NULL, or one number per face: faces of different groups are never glued (a
 *        caller's own cut, e.g. a chart split in two).
 * out:   a new meshd_pieces (meshd_pieces_free), set only on success. Within a piece the
 *        faces keep the input order (a reoriented face as corners 0, 2, 1) and the
 *        vertices are in input order (copies of one vertex by their lowest corner), so a
 *        connected, manifold, oriented mesh without unused vertices comes back as one piece
 *        equal to it, with identity maps.
 * Texture coordinates are dropped. Returns MESHD_OK, MESHD_E_NOMEM, MESHD_E_LIMIT (more
 * than INT32_MAX / 3 faces), MESHD_E_CANCELED, MESHD_E_TIMEOUT (polled within the caller's
 * stage). pre: m passes meshd_mesh_validate. */
meshd_status meshd_pieces_split(const meshd_mesh *m, const uint32_t *group, meshd_pieces **out,
                                meshd_run *run) __attribute__((warn_unused_result));

/* What the split did, into stats (the same keys for every operation that splits):
 * nonmanifold_edges_split, misoriented_edges_split, faces_reoriented,
 * nonmanifold_vertex_copies, unused_vertices_dropped. */
void meshd_pieces_stats(const meshd_pieces *p, meshd_stats *stats);

/* Free the pieces and everything they own; NULL does nothing. */
void meshd_pieces_free(meshd_pieces *p);

#endif
