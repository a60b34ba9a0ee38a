#include "algo/pieces.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "unionfind.h"
#include "vec3.h"

/* The union-find's root is the smallest member: a face class is named by its lowest face
 * and a corner class (a wedge) by its lowest corner, which fixes every order below. */

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static void sort_u64(uint64_t *k, size_t n)
{
    if (n > 24) {
        qsort(k, n, sizeof *k, cmp_u64);
        return;
    }
    for (size_t i = 1; i < n; i++) {
        uint64_t x = k[i];
        size_t j = i;
        for (; j > 0 && k[j - 1] > x; j--) k[j] = k[j - 1];
        k[j] = x;
    }
}

static size_t next_corner(size_t c)
{
    return c % 3 == 2 ? c - 2 : c + 1;
}

typedef struct split {
    const meshd_mesh *m;
    size_t nc;              /* corners: 3 per face; corner c = 3 f + k is faces[c] */
    int32_t *face_parent;   /* face classes: the pieces */
    int32_t *corner_parent; /* corner classes: the wedges, one output vertex each */
    uint64_t *keys;         /* per corner, bucketed by the lower vertex of its edge */
    size_t *start;          /* vertex_count + 1: bucket starts (edges, then corners) */
    int32_t *corners;       /* corners of each vertex, in increasing order */
    int32_t *local;         /* per wedge root: its index in its piece */
    int32_t *piece;         /* per face root: its piece's index, -1 before */
    int32_t *wedges;        /* wedge roots in output order */
    size_t nwedges;
    int32_t *twin;          /* per corner: the other face's corner on its edge, -1 when open */
    uint8_t *flip;          /* per face: 1 when its corners are written in reverse order */
    int32_t *queue;         /* per face: the orientation walk */
} split;

static void split_free(split *s)
{
    meshd_free(s->face_parent);
    meshd_free(s->corner_parent);
    meshd_free(s->keys);
    meshd_free(s->start);
    meshd_free(s->corners);
    meshd_free(s->local);
    meshd_free(s->piece);
    meshd_free(s->wedges);
    meshd_free(s->twin);
    meshd_free(s->flip);
    meshd_free(s->queue);
}

/* Pair the half-edges of every edge with exactly two faces (in the same group, with
 * groups): twin[c] is the other face's corner on c's edge, or -1. */
static meshd_status pair_edges(split *s, const uint32_t *group, meshd_pieces *ps, meshd_run *run)
{
    const meshd_mesh *m = s->m;
    size_t nv = m->vertex_count, nc = s->nc;
    const int32_t *fv = m->faces;
    memset(s->start, 0, (nv + 1) * sizeof *s->start);
    for (size_t c = 0; c < nc; c++) {
        int32_t a = fv[c], b = fv[next_corner(c)];
        s->start[(a < b ? a : b) + 1]++;
        s->twin[c] = -1;
    }
    for (size_t v = 0; v < nv; v++) s->start[v + 1] += s->start[v];
    for (size_t c = 0; c < nc; c++) {
        int32_t a = fv[c], b = fv[next_corner(c)];
        int32_t lo = a < b ? a : b, hi = a < b ? b : a;
        s->keys[s->start[lo]++] = (uint64_t)(uint32_t)hi << 32 | (uint32_t)c;
    }
    for (size_t v = nv; v > 0; v--) s->start[v] = s->start[v - 1];
    s->start[0] = 0;
    meshd_status st;
    for (size_t v = 0; v < nv; v++) {
        uint64_t *k = s->keys + s->start[v];
        size_t n = s->start[v + 1] - s->start[v];
        sort_u64(k, n);
        for (size_t i = 0; i < n;) {
            size_t j = i + 1;
            while (j < n && k[j] >> 32 == k[i] >> 32) j++;
            if (j - i > 2) {
                ps->nonmanifold_edges++;
            } else if (j - i == 2) {
                int32_t c1 = (int32_t)(uint32_t)k[i], c2 = (int32_t)(uint32_t)k[i + 1];
                if (!group || group[c1 / 3] == group[c2 / 3]) s->twin[c1] = c2, s->twin[c2] = c1;
            }
            i = j;
        }
        if ((st = meshd_run_poll(run, v, nv))) return st;
    }
    return MESHD_OK;
}

/* Orient the faces consistently: a breadth-first walk over the paired edges gives each face
 * the orientation its neighbour implies; where two orientations meet (a Moebius band) the
 * edge is left open. Each component then keeps the orientation most of its faces have. */
static void orient(split *s, meshd_pieces *ps)
{
    const int32_t *fv = s->m->faces;
    size_t nf = s->m->face_count;
    for (size_t f = 0; f < nf; f++) s->flip[f] = 2; /* not reached yet */
    for (size_t root = 0; root < nf; root++) {
        if (s->flip[root] != 2) continue;
        size_t head = 0, tail = 0, flipped = 0;
        s->flip[root] = 0;
        s->queue[tail++] = (int32_t)root;
        while (head < tail) {
            int32_t f = s->queue[head++];
            for (int k = 0; k < 3; k++) {
                int32_t c = 3 * f + k, t = s->twin[c];
                if (t < 0) continue;
                /* same tail vertex: the faces run the edge the same way */
                uint8_t want = s->flip[f] ^ (fv[c] == fv[t]);
                int32_t g = t / 3;
                if (s->flip[g] == 2) {
                    s->flip[g] = want;
                    flipped += want;
                    s->queue[tail++] = g;
                } else if (s->flip[g] != want) {
                    s->twin[c] = s->twin[t] = -1;
                    ps->misoriented_edges++;
                }
            }
        }
        bool invert = 2 * flipped > tail;
        for (size_t i = 0; i < tail; i++) s->flip[s->queue[i]] ^= invert;
        ps->faces_reoriented += invert ? tail - flipped : flipped;
    }
}

/* Glue the faces across the paired edges: one face class per piece, one corner class per
 * wedge (the corners of one vertex on either side of the edge). */
static void glue(split *s)
{
    const int32_t *fv = s->m->faces;
    for (size_t c = 0; c < s->nc; c++) {
        int32_t t = s->twin[c];
        if (t < (int32_t)c) continue;
        meshd_uf_union(s->face_parent, (int32_t)c / 3, t / 3);
        bool same = fv[c] == fv[t];
        meshd_uf_union(s->corner_parent, (int32_t)c, same ? t : (int32_t)next_corner((size_t)t));
        meshd_uf_union(s->corner_parent, (int32_t)next_corner(c), same ? (int32_t)next_corner((size_t)t) : t);
    }
}

/* Number the pieces by their lowest face and the wedges by input vertex, then lowest
 * corner; count each piece's vertices and faces. */
static meshd_status number(split *s, meshd_pieces *ps, size_t **nverts, size_t **nfaces,
                           meshd_run *run)
{
    const meshd_mesh *m = s->m;
    size_t nv = m->vertex_count, nf = m->face_count;
    size_t npieces = 0;
    for (size_t f = 0; f < nf; f++) {
        int32_t r = meshd_uf_find(s->face_parent, (int32_t)f);
        if (s->piece[r] < 0) s->piece[r] = (int32_t)npieces++;
    }
    *nverts = meshd_calloc(npieces + 1, sizeof **nverts);
    *nfaces = meshd_calloc(npieces + 1, sizeof **nfaces);
    if (!*nverts || !*nfaces) return meshd_fail(run, MESHD_E_NOMEM, "pieces: out of memory");
    for (size_t f = 0; f < nf; f++) (*nfaces)[s->piece[meshd_uf_find(s->face_parent, (int32_t)f)]]++;
    memset(s->start, 0, (nv + 1) * sizeof *s->start);
    for (size_t c = 0; c < s->nc; c++) s->start[m->faces[c] + 1]++;
    for (size_t v = 0; v < nv; v++) s->start[v + 1] += s->start[v];
    for (size_t c = 0; c < s->nc; c++) s->corners[s->start[m->faces[c]]++] = (int32_t)c;
    for (size_t v = nv; v > 0; v--) s->start[v] = s->start[v - 1];
    s->start[0] = 0;
    size_t used = 0;
    for (size_t v = 0; v < nv; v++) {
        if (s->start[v] == s->start[v + 1]) ps->unused_vertices++;
        else used++;
        for (size_t i = s->start[v]; i < s->start[v + 1]; i++) {
            int32_t w = meshd_uf_find(s->corner_parent, s->corners[i]);
            if (s->local[w] >= 0) continue;
            int32_t p = s->piece[meshd_uf_find(s->face_parent, w / 3)];
            s->local[w] = (int32_t)(*nverts)[p]++;
            s->wedges[s->nwedges++] = w;
        }
    }
    ps->vertices_added = s->nwedges - used;
    ps->count = npieces;
    return MESHD_OK;
}

static meshd_status copy_fields(const meshd_fields *from, bool per_face, meshd_piece *pc,
                                meshd_run *run)
{
    const int32_t *src = per_face ? pc->source_face : pc->source_vertex;
    size_t n = per_face ? pc->mesh->face_count : pc->mesh->vertex_count;
    for (size_t i = 0; i < from->count; i++) {
        const meshd_field *f = &from->items[i];
        double *d = meshd_mesh_add_field(pc->mesh, per_face, f->name, f->dims, run);
        if (!d) return MESHD_E_NOMEM;
        for (size_t e = 0; e < n; e++)
            memcpy(d + (size_t)f->dims * e, f->data + (size_t)f->dims * (size_t)src[e],
                   f->dims * sizeof(double));
    }
    return MESHD_OK;
}

/* Make the piece meshes: positions and sources by wedge, faces in input order, fields. */
static meshd_status build(split *s, meshd_pieces *ps, const size_t *nverts, const size_t *nfaces,
                          meshd_run *run)
{
    const meshd_mesh *m = s->m;
    if (!(ps->items = meshd_calloc(ps->count + 1, sizeof *ps->items)))
        return meshd_fail(run, MESHD_E_NOMEM, "pieces: out of memory for %zu pieces", ps->count);
    for (size_t p = 0; p < ps->count; p++) {
        meshd_piece *pc = &ps->items[p];
        if (!(pc->mesh = meshd_mesh_create(nverts[p], nfaces[p], run))) return MESHD_E_NOMEM;
        pc->source_vertex = meshd_malloc_array(nverts[p] + 1, sizeof(int32_t));
        pc->source_face = meshd_malloc_array(nfaces[p] + 1, sizeof(int32_t));
        if (!pc->source_vertex || !pc->source_face)
            return meshd_fail(run, MESHD_E_NOMEM, "pieces: out of memory");
        pc->mesh->face_count = 0; /* filled below */
    }
    for (size_t i = 0; i < s->nwedges; i++) {
        int32_t w = s->wedges[i], v = m->faces[w];
        meshd_piece *pc = &ps->items[s->piece[meshd_uf_find(s->face_parent, w / 3)]];
        memcpy(pc->mesh->positions + 3 * (size_t)s->local[w], m->positions + 3 * (size_t)v,
               3 * sizeof(double));
        pc->source_vertex[s->local[w]] = v;
    }
    for (size_t f = 0; f < m->face_count; f++) {
        meshd_piece *pc = &ps->items[s->piece[meshd_uf_find(s->face_parent, (int32_t)f)]];
        size_t g = pc->mesh->face_count++;
        for (int k = 0; k < 3; k++) {
            int kk = s->flip[f] ? (3 - k) % 3 : k; /* reversed: corners 0, 2, 1 */
            pc->mesh->faces[3 * g + k] = s->local[meshd_uf_find(s->corner_parent, (int32_t)(3 * f + (size_t)kk))];
        }
        pc->source_face[g] = (int32_t)f;
        pc->area += meshd_triangle_area(m->positions + 3 * (size_t)m->faces[3 * f],
                                        m->positions + 3 * (size_t)m->faces[3 * f + 1],
                                        m->positions + 3 * (size_t)m->faces[3 * f + 2]);
    }
    meshd_status st;
    for (size_t p = 0; p < ps->count; p++)
        if ((st = copy_fields(&m->vertex_fields, false, &ps->items[p], run)) ||
            (st = copy_fields(&m->face_fields, true, &ps->items[p], run)))
            return st;
    return MESHD_OK;
}

meshd_status meshd_pieces_split(const meshd_mesh *m, const uint32_t *group, meshd_pieces **out,
                                meshd_run *run)
{
    size_t nv = m->vertex_count, nf = m->face_count;
    if (nf > (size_t)INT32_MAX / 3)
        return meshd_fail(run, MESHD_E_LIMIT, "pieces: %zu faces is more than %d", nf, INT32_MAX / 3);
    split s = {.m = m, .nc = 3 * nf};
    meshd_pieces *ps = meshd_calloc(1, sizeof *ps);
    size_t *nverts = NULL, *nfaces = NULL;
    s.face_parent = meshd_malloc_array(nf + 1, sizeof(int32_t));
    s.corner_parent = meshd_malloc_array(s.nc + 1, sizeof(int32_t));
    s.keys = meshd_malloc_array(s.nc + 1, sizeof(uint64_t));
    s.start = meshd_malloc_array(nv + 2, sizeof(size_t));
    s.corners = meshd_malloc_array(s.nc + 1, sizeof(int32_t));
    s.local = meshd_malloc_array(s.nc + 1, sizeof(int32_t));
    s.piece = meshd_malloc_array(nf + 1, sizeof(int32_t));
    s.wedges = meshd_malloc_array(s.nc + 1, sizeof(int32_t));
    s.twin = meshd_malloc_array(s.nc + 1, sizeof(int32_t));
    s.flip = meshd_malloc_array(nf + 1, 1);
    s.queue = meshd_malloc_array(nf + 1, sizeof(int32_t));
    meshd_status st;
    if (!ps || !s.face_parent || !s.corner_parent || !s.keys || !s.start || !s.corners ||
        !s.local || !s.piece || !s.wedges || !s.twin || !s.flip || !s.queue) {
        st = meshd_fail(run, MESHD_E_NOMEM, "pieces: out of memory for %zu faces", nf);
        goto done;
    }
    for (size_t f = 0; f < nf; f++) s.face_parent[f] = (int32_t)f, s.piece[f] = -1;
    for (size_t c = 0; c < s.nc; c++) s.corner_parent[c] = (int32_t)c, s.local[c] = -1;
    if ((st = pair_edges(&s, group, ps, run))) goto done;
    orient(&s, ps);
    glue(&s);
    if ((st = number(&s, ps, &nverts, &nfaces, run)) || (st = build(&s, ps, nverts, nfaces, run)))
        goto done;
    *out = ps;
    ps = NULL;
done:
    meshd_free(nverts);
    meshd_free(nfaces);
    split_free(&s);
    meshd_pieces_free(ps);
    return st;
}

void meshd_pieces_stats(const meshd_pieces *ps, meshd_stats *stats)
{
    meshd_stats_set_num(stats, "nonmanifold_edges_split", (double)ps->nonmanifold_edges);
    meshd_stats_set_num(stats, "misoriented_edges_split", (double)ps->misoriented_edges);
    meshd_stats_set_num(stats, "faces_reoriented", (double)ps->faces_reoriented);
    meshd_stats_set_num(stats, "nonmanifold_vertex_copies", (double)ps->vertices_added);
    meshd_stats_set_num(stats, "unused_vertices_dropped", (double)ps->unused_vertices);
}

void meshd_pieces_free(meshd_pieces *ps)
{
    if (!ps) return;
    for (size_t p = 0; p < ps->count && ps->items; p++) {
        meshd_mesh_free(ps->items[p].mesh);
        meshd_free(ps->items[p].source_vertex);
        meshd_free(ps->items[p].source_face);
    }
    meshd_free(ps->items);
    meshd_free(ps);
}
