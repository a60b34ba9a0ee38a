/* io: mesh formats by name, extension and content, one entry point to read and one to
 * write, and the writers' output options. The CLI and the server both go through here, so
 * a format is added in one place; the formats themselves live in obj, ply, draco, gltf and
 * json_io, the numbers and read limits they share in number, their buffered writer in
 * outbuf. */
#ifndef MESHD_IO_H
#define MESHD_IO_H

#include <stddef.h>
#include <stdio.h>

#include "io/draco.h"
#include "io/number.h"
#include "mesh.h"
#include "run.h"
#include "stats.h"

typedef enum meshd_format {
    MESHD_FORMAT_UNKNOWN = 0,
    MESHD_FORMAT_OBJ,
    MESHD_FORMAT_PLY,
    MESHD_FORMAT_DRC,
    MESHD_FORMAT_JSON,
    MESHD_FORMAT_GLTF, /* glTF 2.0, JSON with the buffer embedded (output only) */
    MESHD_FORMAT_GLB   /* glTF 2.0, binary (output only) */
} meshd_format;

/* "obj", "ply", "drc", "json", "gltf", "glb" (also "draco"); UNKNOWN otherwise. */
meshd_format meshd_format_from_name(const char *name);
/* The format of a path's extension (case-insensitive); UNKNOWN otherwise. */
meshd_format meshd_format_from_path(const char *path);
/* The format the bytes look like: Draco by its "DRACO" magic, PLY by "ply\n", OBJ when
 * the start is text; UNKNOWN otherwise. */
meshd_format meshd_format_sniff(const void *data, size_t size);
/* "obj", "ply", "drc", "json", "gltf", "glb", or "unknown". */
const char *meshd_format_name(meshd_format f);
/* The media type of a format ("model/obj", ...). */
const char *meshd_format_media_type(meshd_format f);

/* Whether the engine can read / write this format. */
int meshd_format_readable(meshd_format f);
int meshd_format_writable(meshd_format f);

/* Read a mesh from memory in the given format (UNKNOWN: sniffed). */
meshd_status meshd_io_read(const void *data, size_t size, meshd_format format,
                           const meshd_read_limits *limits, meshd_mesh **out, meshd_run *run)
    __attribute__((warn_unused_result));
/* Read a mesh file; format UNKNOWN means by extension, then by content. */
meshd_status meshd_io_read_file(const char *path, meshd_format format,
                                const meshd_read_limits *limits, meshd_mesh **out,
                                meshd_run *run) __attribute__((warn_unused_result));
/* Write a mesh (with its fields; stats for JSON only, may be NULL) in the given format. */
meshd_status meshd_io_write(FILE *f, meshd_format format, const meshd_mesh *m,
                            const meshd_stats *stats, meshd_run *run)
    __attribute__((warn_unused_result));

/* Output options of the writers, all about Draco: CLI --draco-qp/--draco-cl/
 * --draco-vertex-id/--draco-gltf, HTTP ?draco_qp=&draco_cl=&draco_vertex_id=&draco_gltf=. */
typedef struct meshd_write_options {
    meshd_draco_options draco;
    bool draco_gltf; /* gltf/glb: the primitive as KHR_draco_mesh_compression; default false */
} meshd_write_options;

/* Fill o with the defaults (meshd_draco_options_init). */
void meshd_write_options_init(meshd_write_options *o);

/* Set an output option from text: "draco_qp", "draco_cl" (integers), "draco_vertex_id" or
 * "draco_gltf" (true/false/1/0). Returns -1 when name is not an output option (nothing recorded),
 * else MESHD_OK or MESHD_E_PARAM naming the option (not a number, out of range). */
int meshd_write_options_set_text(meshd_write_options *o, const char *name, const char *text,
                                 meshd_run *run);

/* meshd_io_write with output options (NULL: defaults). */
meshd_status meshd_io_write_opts(FILE *f, meshd_format format, const meshd_mesh *m,
                                 const meshd_stats *stats, const meshd_write_options *opts,
                                 meshd_run *run) __attribute__((warn_unused_result));

#endif
