/* libFuzzer target for the OBJ reader: parse the input; when it is a mesh, check it is
 * valid, write it back as OBJ into memory and require that reading that gives the same mesh
 * bit for bit (the writer's shortest numbers against the reader's parser), then write PLY
 * and JSON to /dev/null so the writers see every shape the reader can produce.
 * The limits keep one input from allocating more than a few hundred MB. */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/json_io.h"
#include "mesh.h"
#include "io/obj.h"
#include "io/ply.h"
#include "run.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void same_or_trap(const meshd_mesh *a, const meshd_mesh *b)
{
    if (a->vertex_count != b->vertex_count || a->face_count != b->face_count ||
        memcmp(a->positions, b->positions, a->vertex_count * 3 * sizeof(double)) != 0 ||
        memcmp(a->faces, b->faces, a->face_count * 3 * sizeof(int32_t)) != 0 ||
        a->texcoord_count != b->texcoord_count || !a->texcoords != !b->texcoords)
        __builtin_trap();
    if (a->texcoords &&
        (memcmp(a->texcoords, b->texcoords, a->texcoord_count * 2 * sizeof(double)) != 0 ||
         memcmp(a->face_texcoords, b->face_texcoords, a->face_count * 3 * sizeof(int32_t)) != 0))
        __builtin_trap();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static FILE *devnull;
    if (!devnull && !(devnull = fopen("/dev/null", "w"))) return 0;
    meshd_read_limits limits = {.max_vertices = 1000000, .max_faces = 4000000};
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    if (meshd_obj_read((const char *)data, size, &limits, &m, &run) != MESHD_OK) {
        /* a failure always says what went wrong */
        if (run.status == MESHD_OK || run.message[0] == 0) __builtin_trap();
        return 0;
    }
    if (meshd_mesh_validate(m, &run) != MESHD_OK || m->face_count == 0) __builtin_trap();

    char *text = NULL;
    size_t len = 0;
    FILE *mem = open_memstream(&text, &len);
    if (mem) {
        if (meshd_obj_write(mem, m, &run) != MESHD_OK) __builtin_trap();
        fclose(mem);
        meshd_mesh *r = NULL;
        if (meshd_obj_read(text, len, NULL, &r, &run) != MESHD_OK) __builtin_trap();
        same_or_trap(m, r);
        meshd_mesh_free(r);
        free(text);
    }
    if (meshd_ply_write(devnull, m, &run) != MESHD_OK) __builtin_trap();
    if (meshd_json_write(devnull, m, NULL, &run) != MESHD_OK) __builtin_trap();
    meshd_mesh_free(m);
    return 0;
}
