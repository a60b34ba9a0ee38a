/* libFuzzer target for the Draco reader: decode the input; when it is a mesh, check it is
 * valid, encode it with the sequential coder and no quantization (draco_cl 0, draco_qp 0)
 * and require that reading that back gives the same vertex and face counts and the same
 * faces in the same order (vertex_id restores the order), then encode it with the
 * defaults (edgebreaker, quantized) and require that this decodes too, so the writer sees
 * every shape the reader can produce (but a field wider than a Draco attribute the writer
 * makes, which it refuses); and write it as a GLB with Draco
 * (KHR_draco_mesh_compression), which must succeed. A failure must say what went wrong and
 * leave nothing allocated. The limits keep one input from allocating more than a few hundred MB. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "io/draco.h"
#include "io/gltf.h"
#include "mesh.h"
#include "run.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* A field of more components than the writer puts in one Draco attribute (127; a file
 * can declare up to 255): refused on writing, by name. */
static bool has_wide_field(const meshd_mesh *m)
{
    for (size_t i = 0; i < m->vertex_fields.count; i++)
        if (m->vertex_fields.items[i].dims > 127) return true;
    return false;
}

static meshd_mesh *reencode_or_trap(const meshd_mesh *m, int qp, int cl)
{
    meshd_draco_options o;
    meshd_draco_options_init(&o);
    o.quantization_bits = qp;
    o.compression_level = cl;
    unsigned char *bytes = NULL;
    size_t len = 0;
    meshd_run run;
    meshd_run_init(&run);
    meshd_status st = meshd_draco_encode(m, &o, &bytes, &len, &run);
    if (st == MESHD_E_NOMEM || (st == MESHD_E_INPUT && has_wide_field(m))) return NULL;
    if (st != MESHD_OK) __builtin_trap();
    meshd_mesh *r = NULL;
    if (meshd_draco_read(bytes, len, NULL, &r, &run) != MESHD_OK) __builtin_trap();
    meshd_free(bytes);
    return r;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    meshd_read_limits limits = {.max_vertices = 1000000, .max_faces = 4000000};
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    if (meshd_draco_read(data, size, &limits, &m, &run) != MESHD_OK) {
        if (run.status == MESHD_OK || run.message[0] == 0 || m) __builtin_trap();
        return 0;
    }
    if (meshd_mesh_validate(m, &run) != MESHD_OK || m->face_count == 0) __builtin_trap();

    meshd_mesh *r = reencode_or_trap(m, 0, 0);
    if (r) {
        if (r->vertex_count != m->vertex_count || r->face_count != m->face_count ||
            memcmp(r->faces, m->faces, m->face_count * 3 * sizeof(int32_t)) != 0 ||
            !r->texcoords != !m->texcoords)
            __builtin_trap();
        meshd_mesh_free(r);
    }
    r = reencode_or_trap(m, MESHD_DRACO_QP_DEFAULT, MESHD_DRACO_CL_DEFAULT);
    if (r && (r->vertex_count != m->vertex_count || r->face_count != m->face_count)) __builtin_trap();
    meshd_mesh_free(r);
    static FILE *devnull;
    if (!devnull && !(devnull = fopen("/dev/null", "wb"))) __builtin_trap();
    meshd_draco_options o;
    meshd_draco_options_init(&o);
    meshd_status st = meshd_gltf_write(devnull, m, true, &o, &run);
    if (st != MESHD_OK && st != MESHD_E_NOMEM) {
        fprintf(stderr, "glTF with Draco: %s\n", run.message);
        __builtin_trap();
    }
    meshd_mesh_free(m);
    return 0;
}
