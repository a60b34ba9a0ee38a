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
 * bytes become U+FFFD, so the output is always valid JSON. */
#ifndef MESHD_JSON_IO_H
#define MESHD_JSON_IO_H

#include <stdio.h>

#include "mesh.h"
#include "run.h"
#include "stats.h"

/* Write m (with its fields) and stats (NULL: "stats": {}) as one JSON object and a
 * newline. MESHD_E_IO when writing fails, MESHD_E_NOMEM when the 32 KiB output buffer
 * cannot be allocated, MESHD_E_CANCELED/TIMEOUT from run (output partial). */
meshd_status meshd_json_write(FILE *f, const meshd_mesh *m, const meshd_stats *stats,
                              meshd_run *run);

/* Write stats alone (NULL: {}) as one flat JSON object (no trailing newline): keys in
 * insertion order, numbers or strings as values. MESHD_E_IO when writing fails. */
meshd_status meshd_json_write_stats(FILE *f, const meshd_stats *stats, meshd_run *run);

/* Write s as a JSON string literal (with the quotes). Returns 0, or -1 on a write error. */
int meshd_json_write_string(FILE *f, const char *s);

/* Write a double as JSON: shortest round-trip form, null when not finite. 0 or -1. */
int meshd_json_write_number(FILE *f, double x);

#endif
