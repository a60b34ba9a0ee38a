#include "facts.h"

static int add_count(cJSON *o, const char *key, double value)
{
    return cJSON_AddNumberToObject(o, key, value) ? 0 : -1;
}

static int add_vec3(cJSON *o, const char *key, const double *v)
{
    cJSON *a = cJSON_CreateDoubleArray(v, 3);
    if (!a) return -1;
    cJSON_AddItemToObject(o, key, a);
    return 0;
}

cJSON *facts_json(const meshd_mesh *m, const meshd_topology *t)
{
    cJSON *o = cJSON_CreateObject();
    if (!o) return NULL;
    int bad = add_count(o, "vertices", (double)t->vertices) |
              add_count(o, "faces", (double)t->faces) |
              add_count(o, "edges", (double)t->edges) |
              add_count(o, "components", (double)t->components) |
              add_count(o, "boundary_loops", (double)t->boundary_loops) |
              add_count(o, "nonmanifold_edges", (double)t->nonmanifold_edges) |
              add_count(o, "nonmanifold_vertices", (double)t->nonmanifold_vertices) |
              add_count(o, "euler_characteristic", (double)t->euler_characteristic);
    if (t->genus_defined)
        bad |= add_count(o, "genus", (double)t->genus);
    else
        bad |= cJSON_AddNullToObject(o, "genus") ? 0 : -1;
    bad |= cJSON_AddBoolToObject(o, "orientable", t->orientable) ? 0 : -1;
    bad |= add_count(o, "degenerate_faces", (double)t->degenerate_faces) |
           add_count(o, "unreferenced_vertices", (double)m->unreferenced_vertices) |
           add_count(o, "polygons_triangulated", (double)m->polygons_triangulated) |
           add_count(o, "dropped_faces", (double)m->dropped_faces);
    bad |= cJSON_AddBoolToObject(o, "has_texcoords", m->texcoords != NULL) ? 0 : -1;
    bad |= add_vec3(o, "bbox_min", t->bbox_min) | add_vec3(o, "bbox_max", t->bbox_max);
    if (bad) {
        cJSON_Delete(o);
        return NULL;
    }
    return o;
}
