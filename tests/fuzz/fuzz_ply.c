/* libFuzzer target for the PLY reader: parse the input; when it is a mesh, check it is
 * valid, write it back as PLY into memory and require that reading that gives the same
 * geometry bit for bit (positions are written as double) and the same field names and
 * dims, then write OBJ and JSON to /dev/null so the writers see every shape the reader can
 * produce. The limits keep one input from allocating more than a few hundred MB. */
#include <stdbool.h>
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

static void same_fields_or_trap(const meshd_fields *a, const meshd_fields *b)
{
    if (a->count != b->count) __builtin_trap();
    for (size_t i = 0; i < a->count; i++)
        if (strcmp(a->items[i].name, b->items[i].name) != 0 || a->items[i].dims != b->items[i].dims)
            __builtin_trap();
}

static void same_or_trap(const meshd_mesh *a, const meshd_mesh *b)
{
    if (a->vertex_count != b->vertex_count || a->face_count != b->face_count ||
        memcmp(a->positions, b->positions, a->vertex_count * 3 * sizeof(double)) != 0 ||
        memcmp(a->faces, b->faces, a->face_count * 3 * sizeof(int32_t)) != 0 ||
        !a->texcoords != !b->texcoords)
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
    if (meshd_ply_read(data, size, &limits, &m, &run) != MESHD_OK) {
        /* a failure always says what went wrong */
        if (run.status == MESHD_OK || run.message[0] == 0 || m) __builtin_trap();
        return 0;
    }
    if (meshd_mesh_validate(m, &run) != MESHD_OK || m->face_count == 0) __builtin_trap();

    char *bin = NULL;
    size_t len = 0;
    FILE *mem = open_memstream(&bin, &len);
    if (mem) {
        if (meshd_ply_write(mem, m, &run) != MESHD_OK) __builtin_trap();
        fclose(mem);
        meshd_mesh *r = NULL;
        if (meshd_ply_read(bin, len, NULL, &r, &run) != MESHD_OK) __builtin_trap();
        same_or_trap(m, r);
        /* field names that the writer's naming maps onto each other may regroup
         * ("a_0" next to a field "a" of 2 dims, "a#0" and "a_0"); compare names and dims
         * only when every name is plain [A-Za-z0-9] */
        bool plain = true;
        for (size_t i = 0; i < m->vertex_fields.count + m->face_fields.count; i++) {
            const meshd_field *fd = i < m->vertex_fields.count
                                        ? &m->vertex_fields.items[i]
                                        : &m->face_fields.items[i - m->vertex_fields.count];
            for (const char *c = fd->name; *c; c++)
                if (!((*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') || (*c >= '0' && *c <= '9')))
                    plain = false;   /* the writer turns other bytes into '_' */
            if (strcmp(fd->name, "nx") == 0 || strcmp(fd->name, "ny") == 0 ||
                strcmp(fd->name, "nz") == 0 || strcmp(fd->name, "normal") == 0)
                plain = false;
        }
        if (plain) {
            same_fields_or_trap(&m->vertex_fields, &r->vertex_fields);
            same_fields_or_trap(&m->face_fields, &r->face_fields);
        }
        meshd_mesh_free(r);
        free(bin);
    }
    if (meshd_obj_write(devnull, m, &run) != MESHD_OK) __builtin_trap();
    if (meshd_json_write(devnull, m, NULL, &run) != MESHD_OK) __builtin_trap();
    meshd_mesh_free(m);
    return 0;
}
