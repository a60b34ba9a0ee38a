/* io: format names, extensions and sniffing, and the one read/write dispatch over the
 * OBJ, PLY, Draco, glTF and JSON modules (see io.h). */
#include "io/io.h"

#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "alloc.h"
#include "io/gltf.h"
#include "io/json_io.h"
#include "io/obj.h"
#include "io/ply.h"

static const struct {
    meshd_format format;
    const char *name, *ext, *media;
} formats[] = {
    {MESHD_FORMAT_OBJ, "obj", ".obj", "model/obj"},
    {MESHD_FORMAT_PLY, "ply", ".ply", "application/x-ply"},
    {MESHD_FORMAT_DRC, "drc", ".drc", "application/x-draco"},
    {MESHD_FORMAT_JSON, "json", ".json", "application/json"},
    {MESHD_FORMAT_GLTF, "gltf", ".gltf", "model/gltf+json"},
    {MESHD_FORMAT_GLB, "glb", ".glb", "model/gltf-binary"},
};
#define NFORMATS (sizeof formats / sizeof formats[0])

meshd_format meshd_format_from_name(const char *name)
{
    if (!name) return MESHD_FORMAT_UNKNOWN;
    if (strcasecmp(name, "draco") == 0) return MESHD_FORMAT_DRC;
    for (size_t i = 0; i < NFORMATS; i++)
        if (strcasecmp(name, formats[i].name) == 0) return formats[i].format;
    return MESHD_FORMAT_UNKNOWN;
}

meshd_format meshd_format_from_path(const char *path)
{
    const char *dot = strrchr(path, '.');
    if (!dot || strchr(dot, '/')) return MESHD_FORMAT_UNKNOWN;
    for (size_t i = 0; i < NFORMATS; i++)
        if (strcasecmp(dot, formats[i].ext) == 0) return formats[i].format;
    return MESHD_FORMAT_UNKNOWN;
}

meshd_format meshd_format_sniff(const void *data, size_t size)
{
    const unsigned char *b = data;
    if (size >= 5 && memcmp(b, "DRACO", 5) == 0) return MESHD_FORMAT_DRC;
    if (size >= 4 && memcmp(b, "ply", 3) == 0 && (b[3] == '\n' || b[3] == '\r'))
        return MESHD_FORMAT_PLY;
    /* text: OBJ statements start with a letter or '#', after optional blank space */
    size_t i = 0;
    while (i < size && (b[i] == ' ' || b[i] == '\t' || b[i] == '\r' || b[i] == '\n')) i++;
    if (i < size && (b[i] == '#' || (b[i] >= 'a' && b[i] <= 'z'))) return MESHD_FORMAT_OBJ;
    return MESHD_FORMAT_UNKNOWN;
}

const char *meshd_format_name(meshd_format f)
{
    for (size_t i = 0; i < NFORMATS; i++)
        if (formats[i].format == f) return formats[i].name;
    return "unknown";
}

const char *meshd_format_media_type(meshd_format f)
{
    for (size_t i = 0; i < NFORMATS; i++)
        if (formats[i].format == f) return formats[i].media;
    return "application/octet-stream";
}

int meshd_format_readable(meshd_format f)
{
    return f == MESHD_FORMAT_OBJ || f == MESHD_FORMAT_PLY || f == MESHD_FORMAT_DRC;
}

int meshd_format_writable(meshd_format f)
{
    return f == MESHD_FORMAT_OBJ || f == MESHD_FORMAT_PLY || f == MESHD_FORMAT_DRC ||
           f == MESHD_FORMAT_JSON || f == MESHD_FORMAT_GLTF || f == MESHD_FORMAT_GLB;
}

static meshd_status unreadable(meshd_format f, meshd_run *run)
{
    if (f == MESHD_FORMAT_UNKNOWN)
        return meshd_fail(run, MESHD_E_INPUT, "not a mesh file meshd can read (OBJ, PLY or Draco expected)");
    return meshd_fail(run, MESHD_E_INPUT, "reading %s is not supported (OBJ, PLY and Draco are)",
                      meshd_format_name(f));
}

meshd_status meshd_io_read(const void *data, size_t size, meshd_format format,
                           const meshd_read_limits *limits, meshd_mesh **out, meshd_run *run)
{
    if (format == MESHD_FORMAT_UNKNOWN) format = meshd_format_sniff(data, size);
    if (format == MESHD_FORMAT_OBJ) return meshd_obj_read(data, size, limits, out, run);
    if (format == MESHD_FORMAT_PLY) return meshd_ply_read(data, size, limits, out, run);
    if (format == MESHD_FORMAT_DRC) return meshd_draco_read(data, size, limits, out, run);
    return unreadable(format, run);
}

/* A Draco file is decoded from memory in one call: read it whole. */
static meshd_status read_draco_file(const char *path, const meshd_read_limits *limits,
                                    meshd_mesh **out, meshd_run *run)
{
    FILE *f = fopen(path, "rb");
    if (!f) return meshd_fail(run, MESHD_E_IO, "cannot open %s", path);
    meshd_status st = MESHD_OK;
    size_t cap = 1 << 16, n = 0;
    unsigned char *data = meshd_malloc(cap);
    while (data) {
        n += fread(data + n, 1, cap - n, f);
        if (n < cap) break;
        unsigned char *bigger = meshd_realloc(data, cap *= 2);
        if (!bigger) meshd_free(data);
        data = bigger;
    }
    if (!data) st = meshd_fail(run, MESHD_E_NOMEM, "reading %s: out of memory", path);
    else if (ferror(f)) st = meshd_fail(run, MESHD_E_IO, "reading %s failed", path);
    fclose(f);
    if (st == MESHD_OK) st = meshd_draco_read(data, n, limits, out, run);
    meshd_free(data);
    return st;
}

meshd_status meshd_io_read_file(const char *path, meshd_format format,
                                const meshd_read_limits *limits, meshd_mesh **out,
                                meshd_run *run)
{
    if (format == MESHD_FORMAT_UNKNOWN) format = meshd_format_from_path(path);
    if (format == MESHD_FORMAT_UNKNOWN) {
        unsigned char head[64];
        FILE *f = fopen(path, "rb");
        if (!f) return meshd_fail(run, MESHD_E_IO, "cannot open %s", path);
        size_t n = fread(head, 1, sizeof head, f);
        fclose(f);
        format = meshd_format_sniff(head, n);
    }
    if (format == MESHD_FORMAT_OBJ) return meshd_obj_read_file(path, limits, out, run);
    if (format == MESHD_FORMAT_PLY) return meshd_ply_read_file(path, limits, out, run);
    if (format == MESHD_FORMAT_DRC) return read_draco_file(path, limits, out, run);
    return unreadable(format, run);
}

void meshd_write_options_init(meshd_write_options *o)
{
    meshd_draco_options_init(&o->draco);
    o->draco_gltf = false;
}

int meshd_write_options_set_text(meshd_write_options *o, const char *name, const char *text,
                                 meshd_run *run)
{
    bool *flag = strcmp(name, "draco_vertex_id") == 0 ? &o->draco.vertex_id
                 : strcmp(name, "draco_gltf") == 0    ? &o->draco_gltf
                                                      : NULL;
    if (flag) {
        static const char *const yes[] = {"true", "1", "yes", "on"}, *const no[] = {"false", "0", "no", "off"};
        for (int i = 0; i < 4; i++) {
            if (strcasecmp(text, yes[i]) == 0) return *flag = true, MESHD_OK;
            if (strcasecmp(text, no[i]) == 0) return *flag = false, MESHD_OK;
        }
        return meshd_fail_param(run, MESHD_E_PARAM, name, "parameter %s: '%.32s' is not a boolean",
                                name, text);
    }
    int *target = strcmp(name, "draco_qp") == 0 ? &o->draco.quantization_bits
                  : strcmp(name, "draco_cl") == 0 ? &o->draco.compression_level : NULL;
    if (!target) return -1;
    char *end;
    long v = strtol(text, &end, 10);
    if (end == text || *end || v < -1000 || v > 1000)
        return meshd_fail_param(run, MESHD_E_PARAM, name, "parameter %s: '%.32s' is not an integer",
                                name, text);
    *target = (int)v;
    return meshd_draco_options_check(&o->draco, run);
}

meshd_status meshd_io_write(FILE *f, meshd_format format, const meshd_mesh *m,
                            const meshd_stats *stats, meshd_run *run)
{
    return meshd_io_write_opts(f, format, m, stats, NULL, run);
}

meshd_status meshd_io_write_opts(FILE *f, meshd_format format, const meshd_mesh *m,
                                 const meshd_stats *stats, const meshd_write_options *opts,
                                 meshd_run *run)
{
    const meshd_draco_options *gltf_draco = opts && opts->draco_gltf ? &opts->draco : NULL;
    switch (format) {
    case MESHD_FORMAT_DRC: return meshd_draco_write(f, m, opts ? &opts->draco : NULL, run);
    case MESHD_FORMAT_OBJ: return meshd_obj_write(f, m, run);
    case MESHD_FORMAT_PLY: return meshd_ply_write(f, m, run);
    case MESHD_FORMAT_JSON: return meshd_json_write(f, m, stats, run);
    case MESHD_FORMAT_GLTF: return meshd_gltf_write(f, m, false, gltf_draco, run);
    case MESHD_FORMAT_GLB: return meshd_gltf_write(f, m, true, gltf_draco, run);
    default: return meshd_fail(run, MESHD_E_PARAM, "writing %s is not supported",
                               meshd_format_name(format));
    }
}
