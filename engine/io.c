#include "io.h"

#include <string.h>
#include <strings.h>

#include "json_io.h"
#include "ply.h"

static const struct {
    meshd_format format;
    const char *name, *ext, *media;
} formats[] = {
    {MESHD_FORMAT_OBJ, "obj", ".obj", "model/obj"},
    {MESHD_FORMAT_PLY, "ply", ".ply", "application/x-ply"},
    {MESHD_FORMAT_DRC, "drc", ".drc", "application/x-draco"},
    {MESHD_FORMAT_JSON, "json", ".json", "application/json"},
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
    return f == MESHD_FORMAT_OBJ || f == MESHD_FORMAT_PLY;
}

int meshd_format_writable(meshd_format f)
{
    return f == MESHD_FORMAT_OBJ || f == MESHD_FORMAT_PLY || f == MESHD_FORMAT_JSON;
}

static meshd_status unreadable(meshd_format f, meshd_run *run)
{
    if (f == MESHD_FORMAT_UNKNOWN)
        return meshd_fail(run, MESHD_E_INPUT, "not a mesh file meshd can read (OBJ or PLY expected)");
    return meshd_fail(run, MESHD_E_INPUT, "reading %s is not supported (OBJ and PLY are)",
                      meshd_format_name(f));
}

meshd_status meshd_io_read(const void *data, size_t size, meshd_format format,
                           const meshd_read_limits *limits, meshd_mesh **out, meshd_run *run)
{
    if (format == MESHD_FORMAT_UNKNOWN) format = meshd_format_sniff(data, size);
    if (format == MESHD_FORMAT_OBJ) return meshd_obj_read(data, size, limits, out, run);
    if (format == MESHD_FORMAT_PLY) return meshd_ply_read(data, size, limits, out, run);
    return unreadable(format, run);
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
    return unreadable(format, run);
}

meshd_status meshd_io_write(FILE *f, meshd_format format, const meshd_mesh *m,
                            const meshd_stats *stats, meshd_run *run)
{
    switch (format) {
    case MESHD_FORMAT_OBJ: return meshd_obj_write(f, m, run);
    case MESHD_FORMAT_PLY: return meshd_ply_write(f, m, run);
    case MESHD_FORMAT_JSON: return meshd_json_write(f, m, stats, run);
    default: return meshd_fail(run, MESHD_E_PARAM, "writing %s is not supported",
                               meshd_format_name(format));
    }
}
