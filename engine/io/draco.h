/* draco: Draco (.drc) reader and writer over Google's Draco library (Debian's
 * libdraco-dev 1.5.x), the only C++ in the project (engine/io/draco.cc), behind this C API.
 * No C++ exception crosses it: every one is caught and returned as a status.
 *
 * Writer. One Draco mesh whose attributes are, in this order (the order fixes their Draco
 * unique ids, which meshd_draco_layout gives without encoding anything):
 *   0        "position"  POSITION, float32 x3, quantized to `quantization_bits` (draco_qp)
 *   next     "texcoord"  TEX_COORD, float32 x2, when the mesh has per-corner texcoords;
 *                        lossless (the points are split where a vertex has several)
 *   next     each vertex field in the mesh's order (skipping one named like a reserved
 *            attribute: position, texcoord, vertex_id):
 *              "normal" (dims 3)  NORMAL, octahedral quantization to draco_qp bits
 *                                 (lossless float32 when a normal is not unit length);
 *              "uv" (dims 2)      TEX_COORD, lossless;
 *              any other          GENERIC: int32 and lossless when every value is an
 *                                 integer in int32 range (is_boundary, source_vertex, ...),
 *                                 else float32 quantized to draco_qp bits (lossless when a
 *                                 value is not finite)
 *   last     "vertex_id" GENERIC int32 x1, the vertex's index in the written mesh (when
 *            options->vertex_id), so a decoder can map its points back to the input.
 * Every attribute carries attribute metadata with the entry `name` = the name above, so a
 * client finds each field the same way (draco3d: GetAttributeIdByMetadataEntry(mesh,
 * "name", NAME), or GetAttributeByUniqueId with the id from meshd_draco_layout).
 * draco_qp 0 means no quantization anywhere (float32 values, exact to float precision).
 * Per-face fields are not carried (Draco attributes are per point).
 * Draco's edgebreaker coder (draco_cl >= 1) reorders the points and splits non-manifold
 * vertices in two, so the decoded vertex count may be larger and the order differs: the
 * fields travel as attributes of the same points, never as separate arrays, and vertex_id
 * maps each point back. draco_cl 0 uses the sequential coder, which keeps the order.
 *
 * Reader. Any Draco 2.x mesh (from meshd, the draco_encoder tool, glTF pipelines).
 * Vertices: in a file with a "vertex_id" attribute (meshd's), the distinct vertex_id values
 * that faces reference, in vertex_id order, so meshd reads back the mesh it wrote: same
 * vertex order, seams and non-manifold splits undone (vertex_id is not kept as a field);
 * in other files, the position attribute's values that faces reference, in value order
 * (draco_encoder splits points at texture seams but they share one position value, so the
 * mesh stays connected there). Faces in file order; the first TEX_COORD attribute not named
 * "uv" (by metadata) becomes the per-corner texcoords; every other attribute becomes a
 * vertex field (values as double) named by its metadata `name`, else "normal" for NORMAL,
 * "color" for COLOR, "<type>_<unique id>" otherwise (a repeated name gets "_<unique id>"
 * appended). Where a vertex has several points with different values of an attribute, the
 * first point's value is kept. */
#ifndef MESHD_DRACO_H
#define MESHD_DRACO_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "io/number.h"
#include "mesh.h"
#include "run.h"

#define MESHD_DRACO_QP_DEFAULT 14
/* libdraco 1.5's encoder sizes a table by 2^bits (bunny: 24 bits 1.9 s and 112 MB, 30 bits
 * 116 s and 4.2 GB); past 24 bits a step is finer than float32 over the bounding box, so
 * more bits buy nothing that draco_qp 0 (exact float32) does not give */
#define MESHD_DRACO_QP_MAX 24
#define MESHD_DRACO_CL_DEFAULT 7
#define MESHD_DRACO_CL_MAX 10

typedef struct meshd_draco_options {
    int quantization_bits;  /* draco_qp: 0 (no quantization) or 1..24; default 14 */
    int compression_level;  /* draco_cl: 0 (sequential, fastest) .. 10 (smallest); default 7 */
    bool vertex_id;         /* write the vertex_id attribute; default true */
} meshd_draco_options;

/* Fill o with the defaults above. */
void meshd_draco_options_init(meshd_draco_options *o);

/* Check the option values: MESHD_E_PARAM naming draco_qp or draco_cl when out of range. */
meshd_status meshd_draco_options_check(const meshd_draco_options *o, meshd_run *run)
    __attribute__((warn_unused_result));

/* One attribute of the written file. */
typedef struct meshd_draco_attribute {
    const char *name;   /* borrowed: a static string or the field's name in the mesh */
    uint32_t id;        /* Draco unique id (= attribute id in the decoded file) */
    const char *type;   /* "POSITION", "TEX_COORD", "NORMAL" or "GENERIC" */
    uint32_t dims;      /* components */
} meshd_draco_attribute;

/* The attributes meshd_draco_encode writes for m (with vertex_id last), whatever the
 * quantization and compression level. Writes up to cap entries to out (out may be NULL
 * when cap is 0) and returns how many there are. */
size_t meshd_draco_layout(const meshd_mesh *m, meshd_draco_attribute *out, size_t cap);

/* Parse a Draco file held in memory. limits may be NULL (max_vertices counts the
 * vertices, max_faces the faces). On success *out is a new mesh with at least one face,
 * as described above; unreferenced position values are dropped (unreferenced_vertices),
 * faces whose corners share a position value are dropped (dropped_faces).
 * Returns MESHD_OK; MESHD_E_INPUT with a "Draco: ..." message saying what and where (byte
 * offset): no DRACO magic, truncated header, unsupported version, a point cloud rather
 * than a mesh, corrupt or truncated data (with the offset the decoder had reached), no
 * position attribute, a position attribute without 3 components, NaN/inf coordinates
 * (naming the vertex), no faces; MESHD_E_LIMIT over a limit; MESHD_E_NOMEM;
 * MESHD_E_CANCELED / MESHD_E_TIMEOUT. On failure *out is untouched and nothing stays
 * allocated. */
meshd_status meshd_draco_read(const void *data, size_t size, const meshd_read_limits *limits,
                              meshd_mesh **out, meshd_run *run) __attribute__((warn_unused_result));

/* The file as a decoder that knows nothing of meshd sees it (three.js's DRACOLoader,
 * draco3d, draco_decoder): one vertex per Draco point, in point order, and every attribute
 * but position and the texcoords as a field, vertex_id included. For tests and tools;
 * otherwise as meshd_draco_read (no limits). */
meshd_status meshd_draco_read_points(const void *data, size_t size, meshd_mesh **out,
                                     meshd_run *run) __attribute__((warn_unused_result));

/* Encode m (a valid mesh with at least one face) with options o (NULL: defaults).
 * On success *data (from meshd_malloc, the caller frees it with meshd_free) holds *size
 * bytes. MESHD_E_PARAM for bad options, MESHD_E_INPUT when m has no faces or more than
 * INT32_MAX vertices, MESHD_E_NOMEM, MESHD_E_INTERNAL when Draco refuses (its message). */
meshd_status meshd_draco_encode(const meshd_mesh *m, const meshd_draco_options *o,
                                unsigned char **data, size_t *size, meshd_run *run)
    __attribute__((warn_unused_result));

/* One attribute of a glTF primitive for meshd_draco_encode_points. */
typedef struct meshd_draco_point_attribute {
    const char *type;     /* "POSITION", "NORMAL", "TEX_COORD" or "GENERIC" */
    uint32_t dims;        /* 1..4 */
    const float *values;  /* dims per point, finite */
    float min[4], max[4]; /* out: the range of the decoded values */
} meshd_draco_point_attribute;

/* A glTF primitive for KHR_draco_mesh_compression: npoints points, nfaces triangles of
 * point indices (corners, 3 per face) and the attributes, attribute i getting Draco unique
 * id i. Quantized by the writer's rules above (draco_qp: positions, unit normals and float
 * fields; texcoords and integer-valued fields exact), coded at draco_cl; vertex_id does not
 * apply (glTF's vertices are the points). The bytes are decoded again: *decoded_points and
 * *decoded_faces are the counts a loader sees (edgebreaker splits non-manifold vertices)
 * and each attribute's min/max the decoded range, which the accessors declare. Returns as
 * meshd_draco_encode. */
meshd_status meshd_draco_encode_points(size_t npoints, const uint32_t *corners, size_t nfaces,
                                       meshd_draco_point_attribute *attrs, size_t nattrs,
                                       const meshd_draco_options *o, unsigned char **data, size_t *size,
                                       size_t *decoded_points, size_t *decoded_faces, meshd_run *run)
    __attribute__((warn_unused_result));

/* meshd_draco_encode, then write the bytes to f (MESHD_E_IO when that fails). */
meshd_status meshd_draco_write(FILE *f, const meshd_mesh *m, const meshd_draco_options *o,
                               meshd_run *run) __attribute__((warn_unused_result));

#endif
