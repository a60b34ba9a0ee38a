/* json_io: the JSON mesh form of DESIGN.md §3.
 *
 * {"vertex_count": V, "face_count": F, "vertices": [flat xyz], "faces": [flat ijk],
 *  "fields": {"name": {"dims": d, "data": [flat]}, ...}, "stats": {...}}
 * Keys in that order; when the mesh has per-corner texture coordinates, "texcoords"
 * ([flat uv], texcoord_count pairs) and "face_texcoords" ([flat], 3 per face, indices into
 * texcoords) follow "faces"; when it has face fields, "face_fields" (same form, dims x
 * face_count numbers) follows "fields". Fields are in insertion order.
 * Numbers are printed with the shortest form that round-trips (meshd_number_format);
 * non-finite numbers are printed as null. Strings are escaped per RFC 8259; invalid UTF-8
 * bytes become U+FFFD, so the output is always valid JSON. Also the JSON pieces the
 * operation table and the CLI print (stats, strings, numbers). Written through outbuf.h. */
#ifndef MESHD_JSON_IO_H
#define MESHD_JSON_IO_H

#include <stdio.h>

#include "mesh.h"
#include "run.h"
#include "stats.h"

/* Write m (with its fields) and stats as one JSON object and a newline.
 * f:     the destination, borrowed (flushed at the end, not closed).
 * m:     the mesh.
 * stats: NULL for "stats": {}.
 * run:   progress, cancellation and the error slot.
 * Returns MESHD_OK; MESHD_E_IO when writing fails (with the cause), MESHD_E_NOMEM when the
 * 32 KiB output buffer cannot be allocated, MESHD_E_CANCELED/TIMEOUT from run (output
 * partial: what was buffered is still written). */
meshd_status meshd_json_write(FILE *f, const meshd_mesh *m, const meshd_stats *stats,
                              meshd_run *run) __attribute__((warn_unused_result));

/* Write stats alone as one flat JSON object (no trailing newline): keys in insertion
 * order, numbers or strings as values.
 * f:     the destination, borrowed (not flushed: the caller goes on writing).
 * stats: NULL for {}.
 * run:   the error slot.
 * Returns MESHD_OK, or MESHD_E_IO when writing fails. */
meshd_status meshd_json_write_stats(FILE *f, const meshd_stats *stats, meshd_run *run)
    __attribute__((warn_unused_result));

/* Write s as a JSON string literal (with the quotes).
 * f: the destination, borrowed (not flushed).
 * s: a NUL-terminated string, any bytes.
 * Returns 0, or -1 on a write error. */
int meshd_json_write_string(FILE *f, const char *s);

/* Write a double as JSON: shortest round-trip form, null when not finite.
 * f: the destination, borrowed (not flushed).
 * x: any double.
 * Returns 0, or -1 on a write error. */
int meshd_json_write_number(FILE *f, double x);

#endif
