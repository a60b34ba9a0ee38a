/* ply: PLY reader (ascii and binary 1.0) and binary little-endian PLY writer. Ascii
 * values go through number.h's parser, with strtod_l in the "C" locale for the syntax only
 * the C library takes (hexadecimal, nan, inf); the writer goes through outbuf.h.
 *
 * Reader: `vertex` (x y z required, any scalar type) and `face` (a list named
 * vertex_indices or vertex_index) elements; other elements are skipped. Vertex properties
 * other than x y z become vertex fields with the writer's names recovered (nx ny nz ->
 * "normal", NAME_0 .. NAME_k -> NAME with k + 1 dims, else NAME with 1 dim); scalar face
 * properties become face fields the same way (copied to each triangle of a polygon); a
 * face list `texcoord` (u v per corner, MeshLab's wedge texcoords) becomes the mesh's
 * per-corner texcoords. So meshd_ply_write output reads back with its fields.
 *
 * Writer:
 *
 * Vertex properties: x y z (double), then every vertex field: a 3-dimensional "normal"
 * as nx ny nz, the others as float properties named <field> (dims 1) or <field>_0,
 * <field>_1, ... (dims > 1), so MeshLab-style tools read them as scalar quality/attributes.
 * Faces as `list uchar int vertex_indices`; when the mesh has per-corner texture
 * coordinates also `list uchar float texcoord` (u v per corner, MeshLab's wedge texcoords);
 * then every face field as float properties named the same way. Property names keep
 * [A-Za-z0-9_], other bytes become '_'. Output is little-endian on any host. */
#ifndef MESHD_PLY_H
#define MESHD_PLY_H

#include <stdio.h>

#include "io/number.h"
#include "mesh.h"
#include "run.h"

/* Parse a PLY file held in memory (format ascii, binary_little_endian or binary_big_endian
 * 1.0).
 * data:   the file's bytes; may be NULL when size is 0.
 * size:   their count.
 * limits: NULL for none (max_vertices counts the file's vertices, max_faces triangles
 *         after fanning and dropping; both capped at INT32_MAX).
 * out:    receives the new mesh on success; the caller frees it (meshd_mesh_free).
 * run:    progress, cancellation and the error slot.
 * On success *out is a new mesh with at least one face: vertices in file order
 * minus unreferenced ones (unreferenced_vertices), polygons fanned from their first corner
 * (polygons_triangulated), triangles that repeat a vertex dropped (dropped_faces), fields
 * and texcoords as above (texcoords only when every face has 2 values per corner).
 * Details:
 * - comment and obj_info lines are skipped; CRLF header lines are accepted; list
 *   properties of vertices and of skipped elements are walked over;
 * - ascii values are whitespace-separated tokens (line breaks are not significant),
 *   parsed locale-free; integer-typed ascii values must be integers in the type's range;
 * - before allocating, each element's declared count is checked against the bytes after
 *   the header (count x smallest encoding), so absurd counts fail at once.
 * Returns MESHD_OK; MESHD_E_INPUT with a "PLY: ..." message: header errors (bad magic,
 * unknown format or type, no x/y/z, no index list, counts that cannot fit) set run->line
 * to the header line; body errors (truncated, bad value, index out of range, fewer than 3
 * corners, NaN/inf coordinate) name the element and its byte offset in the message (run->line
 * 0); "no faces" when no triangle is left. MESHD_E_LIMIT over a limit; MESHD_E_NOMEM;
 * MESHD_E_CANCELED / MESHD_E_TIMEOUT (polled within the caller's stage, progress as the
 * fraction of bytes read). On failure *out is untouched and nothing stays allocated. */
meshd_status meshd_ply_read(const void *data, size_t size, const meshd_read_limits *limits,
                            meshd_mesh **out, meshd_run *run) __attribute__((warn_unused_result));

/* Read a PLY file: the whole file is read into memory (simpler than blocks for binary
 * bodies; the fit check needs the size anyway), then meshd_ply_read.
 * path:   the file.
 * limits, out, run: as for meshd_ply_read.
 * Same results, plus MESHD_E_IO when the file cannot be opened or read. */
meshd_status meshd_ply_read_file(const char *path, const meshd_read_limits *limits,
                                 meshd_mesh **out, meshd_run *run)
    __attribute__((warn_unused_result));

/* Write m as binary PLY (the layout above). pre: a valid mesh (meshd_mesh_validate).
 * f:   the destination, borrowed (flushed at the end, not closed).
 * m:   the mesh, with its fields and texcoords.
 * run: progress, cancellation and the error slot.
 * Returns MESHD_OK; MESHD_E_IO when writing fails (with the cause), MESHD_E_NOMEM when the
 * 32 KiB output buffer cannot be allocated, MESHD_E_CANCELED/TIMEOUT from run (output
 * partial). */
meshd_status meshd_ply_write(FILE *f, const meshd_mesh *m, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
