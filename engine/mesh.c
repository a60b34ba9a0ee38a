#include "mesh.h"

#include <math.h>
#include <string.h>

#include "alloc.h"
#include "vec3.h"

meshd_mesh *meshd_mesh_create(size_t nv, size_t nf, meshd_run *run)
{
    meshd_mesh *m = meshd_calloc(1, sizeof *m);
    if (!m) goto nomem;
    m->vertex_count = nv;
    m->face_count = nf;
    m->positions = meshd_malloc_array(nv, 3 * sizeof(double));
    m->faces = meshd_malloc_array(nf, 3 * sizeof(int32_t));
    if (!m->positions || !m->faces) goto nomem;
    return m;
nomem:
    meshd_mesh_free(m);
    meshd_fail(run, MESHD_E_NOMEM, "out of memory for a mesh of %zu vertices, %zu faces", nv, nf);
    return NULL;
}

static void fields_free(meshd_fields *fs)
{
    for (size_t i = 0; i < fs->count; i++) {
        meshd_free(fs->items[i].name);
        meshd_free(fs->items[i].data);
    }
    meshd_free(fs->items);
    memset(fs, 0, sizeof *fs);
}

void meshd_mesh_free(meshd_mesh *m)
{
    if (!m) return;
    meshd_free(m->positions);
    meshd_free(m->faces);
    meshd_free(m->texcoords);
    meshd_free(m->face_texcoords);
    fields_free(&m->vertex_fields);
    fields_free(&m->face_fields);
    meshd_free(m);
}

static void *dup_bytes(const void *p, size_t n)
{
    if (!p) return NULL;
    void *q = meshd_malloc(n);
    if (q) memcpy(q, p, n);
    return q;
}

static int fields_copy(meshd_fields *dst, const meshd_fields *src, size_t elems)
{
    memset(dst, 0, sizeof *dst);
    if (src->count == 0) return 0;
    dst->items = meshd_calloc(src->count, sizeof *dst->items);
    if (!dst->items) return -1;
    dst->cap = src->count;
    for (size_t i = 0; i < src->count; i++) {
        const meshd_field *f = &src->items[i];
        meshd_field *g = &dst->items[i];
        g->dims = f->dims;
        g->name = dup_bytes(f->name, strlen(f->name) + 1);
        g->data = dup_bytes(f->data, elems * f->dims * sizeof(double));
        dst->count = i + 1;
        if (!g->name || !g->data) return -1;
    }
    return 0;
}

meshd_mesh *meshd_mesh_copy(const meshd_mesh *m, meshd_run *run)
{
    meshd_mesh *c = meshd_mesh_create(m->vertex_count, m->face_count, run);
    if (!c) return NULL;
    memcpy(c->positions, m->positions, m->vertex_count * 3 * sizeof(double));
    memcpy(c->faces, m->faces, m->face_count * 3 * sizeof(int32_t));
    c->unreferenced_vertices = m->unreferenced_vertices;
    c->polygons_triangulated = m->polygons_triangulated;
    c->dropped_faces = m->dropped_faces;
    if (m->texcoords) {
        c->texcoord_count = m->texcoord_count;
        c->texcoords = dup_bytes(m->texcoords, m->texcoord_count * 2 * sizeof(double));
        c->face_texcoords = dup_bytes(m->face_texcoords, m->face_count * 3 * sizeof(int32_t));
        if (!c->texcoords || !c->face_texcoords) goto nomem;
    }
    if (fields_copy(&c->vertex_fields, &m->vertex_fields, m->vertex_count) ||
        fields_copy(&c->face_fields, &m->face_fields, m->face_count))
        goto nomem;
    return c;
nomem:
    meshd_mesh_free(c);
    meshd_fail(run, MESHD_E_NOMEM, "out of memory copying a mesh of %zu vertices",
               m->vertex_count);
    return NULL;
}

double *meshd_mesh_add_field(meshd_mesh *m, bool per_face, const char *name, uint32_t dims,
                             meshd_run *run)
{
    meshd_fields *fs = per_face ? &m->face_fields : &m->vertex_fields;
    size_t elems = per_face ? m->face_count : m->vertex_count;
    if (dims == 0) {
        meshd_fail(run, MESHD_E_INTERNAL, "field %s: zero dimensions", name);
        return NULL;
    }
    double *data = meshd_calloc(elems ? elems : 1, dims * sizeof(double));
    if (!data) goto nomem;
    for (size_t i = 0; i < fs->count; i++) {
        if (strcmp(fs->items[i].name, name) == 0) {
            meshd_free(fs->items[i].data);
            fs->items[i].data = data;
            fs->items[i].dims = dims;
            return data;
        }
    }
    if (fs->count == fs->cap) {
        size_t cap = fs->cap ? 2 * fs->cap : 8;
        meshd_field *items = meshd_realloc(fs->items, cap * sizeof *items);
        if (!items) goto nomem;
        fs->items = items;
        fs->cap = cap;
    }
    char *copy = dup_bytes(name, strlen(name) + 1);
    if (!copy) goto nomem;
    fs->items[fs->count++] = (meshd_field){.name = copy, .dims = dims, .data = data};
    return data;
nomem:
    meshd_free(data);
    meshd_fail(run, MESHD_E_NOMEM, "out of memory for field %s (%zu x %u)", name, elems, dims);
    return NULL;
}

const meshd_field *meshd_mesh_field(const meshd_mesh *m, bool per_face, const char *name)
{
    const meshd_fields *fs = per_face ? &m->face_fields : &m->vertex_fields;
    for (size_t i = 0; i < fs->count; i++)
        if (strcmp(fs->items[i].name, name) == 0) return &fs->items[i];
    return NULL;
}

void meshd_mesh_bbox(const meshd_mesh *m, double min[3], double max[3])
{
    for (int k = 0; k < 3; k++) min[k] = max[k] = 0;
    if (m->vertex_count == 0) return;
    for (int k = 0; k < 3; k++) min[k] = max[k] = m->positions[k];
    for (size_t v = 1; v < m->vertex_count; v++)
        for (int k = 0; k < 3; k++) {
            double x = m->positions[3 * v + k];
            if (x < min[k]) min[k] = x;
            if (x > max[k]) max[k] = x;
        }
}

double meshd_mesh_bbox_diagonal(const meshd_mesh *m)
{
    double lo[3], hi[3];
    meshd_mesh_bbox(m, lo, hi);
    return sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

double meshd_mesh_mean_edge_length(const meshd_mesh *m)
{
    if (m->face_count == 0) return 0;
    double sum = 0;
    for (size_t f = 0; f < m->face_count; f++)
        for (int k = 0; k < 3; k++) {
            const double *a = m->positions + 3 * m->faces[3 * f + k];
            const double *b = m->positions + 3 * m->faces[3 * f + (k + 1) % 3];
            double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
            sum += sqrt(dx * dx + dy * dy + dz * dz);
        }
    return sum / (3.0 * (double)m->face_count);
}

meshd_status meshd_mesh_validate(const meshd_mesh *m, meshd_run *run)
{
    if (m->vertex_count > INT32_MAX)
        return meshd_fail(run, MESHD_E_LIMIT, "%zu vertices: more than int32 indices address",
                          m->vertex_count);
    for (size_t v = 0; v < 3 * m->vertex_count; v++)
        if (!isfinite(m->positions[v]))
            return meshd_fail(run, MESHD_E_INPUT, "vertex %zu has a non-finite coordinate", v / 3);
    for (size_t f = 0; f < m->face_count; f++) {
        const int32_t *t = m->faces + 3 * f;
        for (int k = 0; k < 3; k++)
            if (t[k] < 0 || (size_t)t[k] >= m->vertex_count)
                return meshd_fail(run, MESHD_E_INPUT, "face %zu: vertex index %d out of range",
                                  f, (int)t[k]);
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
            return meshd_fail(run, MESHD_E_INPUT, "face %zu repeats a vertex", f);
    }
    return MESHD_OK;
}

meshd_mesh *meshd_mesh_with_positions(const meshd_mesh *m, const double *x, meshd_run *run)
{
    meshd_mesh *c = meshd_mesh_create(m->vertex_count, m->face_count, run);
    if (!c) return NULL;
    memcpy(c->positions, x, 3 * m->vertex_count * sizeof(double));
    memcpy(c->faces, m->faces, 3 * m->face_count * sizeof(int32_t));
    return c;
}

double meshd_mesh_volume(const meshd_mesh *m, const double *x)
{
    if (!x) x = m->positions;
    double v = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        const int32_t *t = m->faces + 3 * f;
        double c[3];
        meshd_cross3(c, x + 3 * t[1], x + 3 * t[2]);
        v += meshd_dot3(x + 3 * t[0], c);
    }
    return v / 6.0;
}
