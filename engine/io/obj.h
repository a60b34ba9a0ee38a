/* obj: Wavefront OBJ reader and writer.
 *
 * Reader: `v` (x y z, optional w or colour ignored), `vt`, `f` with any of v, v/vt, v//vn,
 * v/vt/vn (negative = relative indices), polygons fan-triangulated, comments, blank lines,
 * CRLF, line continuations; unknown statements (vn, o, g, s, usemtl, mtllib, l, p, ...) are
 * skipped. Vertices no face references are dropped (counted in unreferenced_vertices);
 * faces that repeat a vertex are dropped (counted in dropped_faces). `vt` are kept per
 * face corner when every face gives them. Every error names its line: bad numbers, NaN or
 * inf coordinates, index 0 or out of range, too few corners, binary data, limits.
 * Read in large blocks (the upload path); numbers by number.h's locale-free parser.
 *
 * Writer: v, vt, vn and f lines (below), numbers in number.h's shortest round-trip form,
 * through the shared buffered writer (outbuf.h). */
#ifndef MESHD_OBJ_H
#define MESHD_OBJ_H

#include <stddef.h>
#include <stdio.h>

#include "io/number.h"
#include "mesh.h"
#include "run.h"

/* Parse OBJ text from memory, in place (only the last, unterminated line is copied).
 * data:   the text, size bytes, need not be NUL-terminated; may be NULL when size is 0.
 * size:   its length in bytes.
 * limits: NULL for none (meshd_read_limits).
 * out:    receives the new mesh on success; the caller frees it (meshd_mesh_free).
 * run:    progress, cancellation and the error slot.
 * On success *out is a new mesh with at least one face, vertices in
 * file order minus the unreferenced ones, triangles in file order (a polygon's fan in
 * corner order: (c0 c1 c2) (c0 c2 c3) ...), and the counts unreferenced_vertices,
 * polygons_triangulated (faces with more than 3 corners) and dropped_faces (triangles,
 * including fan triangles, that repeat a vertex index). When kept, texcoords holds every
 * vt of the file in order and face_texcoords indexes it per corner.
 * Details:
 * - a backslash right before a newline continues the statement on the next line; errors
 *   name the line where the statement starts (1-based, CRLF counts as one newline);
 * - a UTF-8 byte order mark at the start is skipped; bytes >= 0x80 are fine in names and
 *   comments; C0 control bytes other than whitespace, and DEL, mean "not a text OBJ file";
 * - vn indices in faces are checked for syntax only (normals are not kept);
 * - max_vertices counts v lines as read; max_faces counts triangles after fanning and
 *   dropping; both are capped at INT32_MAX (int32 indices), as are vt lines.
 * Returns MESHD_OK; MESHD_E_INPUT with run->line and a "line N: ..." message (or line 0
 * for "no faces"); MESHD_E_LIMIT naming the limit and the line; MESHD_E_NOMEM;
 * MESHD_E_CANCELED / MESHD_E_TIMEOUT (polled within the caller's current stage, with
 * progress as the fraction of bytes read). On failure *out is untouched and nothing is
 * left allocated. */
meshd_status meshd_obj_read(const char *data, size_t size, const meshd_read_limits *limits,
                            meshd_mesh **out, meshd_run *run) __attribute__((warn_unused_result));

/* Parse an OBJ file, reading it in 128 KiB blocks (never the whole file in memory at
 * once; one statement may grow the block up to 64 MiB, beyond that MESHD_E_LIMIT).
 * path:   the file.
 * limits, out, run: as for meshd_obj_read.
 * Same results as meshd_obj_read, plus MESHD_E_IO when the file cannot be opened or read. */
meshd_status meshd_obj_read_file(const char *path, const meshd_read_limits *limits,
                                 meshd_mesh **out, meshd_run *run)
    __attribute__((warn_unused_result));

/* Write the mesh as OBJ: a "# meshd" comment, v lines (shortest round-trip numbers, see
 * meshd_number_format: reading the file back gives the same doubles), vt lines and
 * f v/vt when the mesh has texcoords or a 2-dimensional "uv" vertex field (the field wins
 * when both exist: one vt per vertex), vn from a 3-dimensional "normal" vertex field (one
 * per vertex), then f lines (1-based). Non-finite vt/vn values are written as 0. Other
 * fields cannot be carried by OBJ. pre: a valid mesh (meshd_mesh_validate).
 * f:   the destination, borrowed (flushed at the end, not closed).
 * m:   the mesh.
 * run: progress, cancellation and the error slot.
 * Returns MESHD_OK; MESHD_E_IO when writing fails (with the cause), MESHD_E_NOMEM when the
 * 32 KiB output buffer cannot be allocated, MESHD_E_CANCELED / MESHD_E_TIMEOUT from run
 * (the output is then partial). */
meshd_status meshd_obj_write(FILE *f, const meshd_mesh *m, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
