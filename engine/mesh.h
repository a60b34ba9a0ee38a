/* mesh: the triangle mesh of the engine, with named per-vertex and per-face fields.
 *
 * Positions are double (3 per vertex), faces are int32 vertex indices (3 per face,
 * counter-clockwise seen from outside for an outward orientation). Texture coordinates
 * read from OBJ `vt` are kept per face corner, as OBJ has them (a vertex on a texture
 * seam has several). Fields are dense arrays of double, `dims` numbers per element,
 * kept in insertion order so output is deterministic. */
#ifndef MESHD_MESH_H
#define MESHD_MESH_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "run.h"

typedef struct meshd_field {
    char *name;        /* owned, NUL-terminated */
    uint32_t dims;     /* numbers per element, >= 1 */
    double *data;      /* dims * element count, owned */
} meshd_field;

typedef struct meshd_fields {
    size_t count, cap;
    meshd_field *items;
} meshd_fields;

typedef struct meshd_mesh {
    size_t vertex_count;
    size_t face_count;
    double *positions;          /* 3 * vertex_count */
    int32_t *faces;             /* 3 * face_count */

    /* texture coordinates per face corner (from OBJ vt); NULL when absent */
    size_t texcoord_count;
    double *texcoords;          /* 2 * texcoord_count */
    int32_t *face_texcoords;    /* 3 * face_count indices into texcoords */

    meshd_fields vertex_fields; /* elements are vertices */
    meshd_fields face_fields;   /* elements are faces */

    /* what the reader did (reported in the mesh facts) */
    size_t unreferenced_vertices;  /* dropped */
    size_t polygons_triangulated;  /* polygons with more than 3 corners, fanned */
    size_t dropped_faces;          /* faces with a repeated vertex index, dropped */
} meshd_mesh;

/* A mesh with room for nv vertices and nf faces (positions and faces uninitialized,
 * no texcoords, no fields). Returns NULL on allocation failure (recorded in run). */
meshd_mesh *meshd_mesh_create(size_t nv, size_t nf, meshd_run *run);

/* Free a mesh and everything it owns; NULL does nothing. */
void meshd_mesh_free(meshd_mesh *m);

/* A deep copy (geometry, texcoords and fields); NULL on allocation failure. */
meshd_mesh *meshd_mesh_copy(const meshd_mesh *m, meshd_run *run);

/* The connectivity of m with positions x (3 per vertex) instead of its own: no
 * texcoords, no fields. NULL on allocation failure (in run). */
meshd_mesh *meshd_mesh_with_positions(const meshd_mesh *m, const double *x, meshd_run *run);

/* Enclosed volume of m with positions x (NULL: its own), by the divergence theorem:
 * meaningful for closed, consistently oriented meshes (positive when outward). */
double meshd_mesh_volume(const meshd_mesh *m, const double *x);

/* Add a zero-filled field of dims numbers per vertex (per_face = false) or per face,
 * replacing one of the same name. Returns its data, or NULL on failure (in run). */
double *meshd_mesh_add_field(meshd_mesh *m, bool per_face, const char *name, uint32_t dims,
                             meshd_run *run);

/* The field of that name, or NULL. */
const meshd_field *meshd_mesh_field(const meshd_mesh *m, bool per_face, const char *name);

/* Axis-aligned bounding box; zeros for an empty mesh. */
void meshd_mesh_bbox(const meshd_mesh *m, double min[3], double max[3]);

/* Length of the bounding-box diagonal (0 for an empty mesh). */
double meshd_mesh_bbox_diagonal(const meshd_mesh *m);

/* Mean length of the face edges (each interior edge counted twice); 0 without faces. */
double meshd_mesh_mean_edge_length(const meshd_mesh *m);

/* Check a mesh built by code rather than read from a file: indices in range, no repeated
 * index in a face, finite coordinates. MESHD_E_INPUT naming the face or vertex. */
meshd_status meshd_mesh_validate(const meshd_mesh *m, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
