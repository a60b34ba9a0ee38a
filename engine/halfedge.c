/* halfedge: adjacency and half-edge connectivity in O(V + F), no hashing, no global sort.
 *
 * Adjacency: every face (a, b, c) puts b and c into the row of a (and so on), rows laid
 * out by a counting sort over the vertices; each short row is then sorted on its own, so
 * equal entries are adjacent and their run length is the number of faces on the edge.
 * The raw rows are compacted in place and the array shrunk: the result costs 4 bytes per
 * vertex and 6 per edge end, about 40 bytes per vertex on a closed mesh (E = 3V).
 *
 * Half-edges: bucket the half-edges by their smaller endpoint (counting sort), group each
 * bucket by the larger endpoint with a stamped per-vertex slot (O(1) per half-edge), then
 * renumber the groups in order of first appearance. */
#include "halfedge.h"

#include <string.h>

#include "alloc.h"

/* Checks shared by both builds: sizes that fit the index types, indices in range and
 * distinct within a face (the reader guarantees this; code-built meshes may not). */
static meshd_status check_mesh(const meshd_mesh *m, const char *what, meshd_run *run)
{
    if (m->face_count > (size_t)INT32_MAX / 6 || m->vertex_count > (size_t)INT32_MAX)
        return meshd_fail(run, MESHD_E_LIMIT, "%s: %zu vertices, %zu faces is over the limit",
                          what, m->vertex_count, m->face_count);
    const int32_t *fv = m->faces;
    for (size_t f = 0; f < m->face_count; f++) {
        int32_t a = fv[3 * f], b = fv[3 * f + 1], c = fv[3 * f + 2];
        for (int k = 0; k < 3; k++) {
            int32_t i = fv[3 * f + k];
            if (i < 0 || (size_t)i >= m->vertex_count)
                return meshd_fail(run, MESHD_E_INPUT,
                                  "%s: face %zu has vertex index %ld, out of range for %zu "
                                  "vertices", what, f, (long)i, m->vertex_count);
        }
        if (a == b || b == c || a == c)
            return meshd_fail(run, MESHD_E_INPUT, "%s: face %zu repeats a vertex", what, f);
    }
    return MESHD_OK;
}

void meshd_adjacency_free(meshd_adjacency *a)
{
    if (!a) return;
    meshd_free(a->start);
    meshd_free(a->neighbor);
    meshd_free(a->faces);
    meshd_free(a);
}

static void sift_down(int32_t *x, size_t r, size_t n)
{
    for (size_t c; (c = 2 * r + 1) < n; r = c) {
        if (c + 1 < n && x[c + 1] > x[c]) c++;
        if (x[r] >= x[c]) return;
        int32_t t = x[r];
        x[r] = x[c];
        x[c] = t;
    }
}

/* Sort a row of neighbours: insertion sort for the usual short rows, heapsort (in place,
 * O(n log n)) for a rare long one, so that a vertex in a huge fan stays cheap. */
static void sort_row(int32_t *x, size_t n)
{
    if (n <= 32) {
        for (size_t i = 1; i < n; i++) {
            int32_t v = x[i];
            size_t j = i;
            for (; j > 0 && x[j - 1] > v; j--) x[j] = x[j - 1];
            x[j] = v;
        }
        return;
    }
    for (size_t k = n / 2; k > 0; k--) sift_down(x, k - 1, n);
    for (size_t end = n - 1; end > 0; end--) {
        int32_t t = x[0];
        x[0] = x[end];
        x[end] = t;
        sift_down(x, 0, end);
    }
}

meshd_status meshd_adjacency_build(const meshd_mesh *m, meshd_adjacency **out, meshd_run *run)
{
    meshd_status st;
    const size_t nv = m->vertex_count, nf = m->face_count;
    const int32_t *fv = m->faces;
    uint32_t *cursor = NULL;
    meshd_run_ticks w = {run, 0, 9 * nf + 4 * nv};

    if ((st = check_mesh(m, "adjacency", run)) != MESHD_OK) return st;
    if ((st = meshd_run_tick(&w, 0)) != MESHD_OK) return st;
    meshd_adjacency *a = meshd_calloc(1, sizeof *a);
    if (!a) goto nomem;
    a->vertex_count = nv;
    a->start = meshd_calloc(nv + 1, sizeof *a->start);
    cursor = meshd_malloc_array(nv + 1, sizeof *cursor);
    a->neighbor = meshd_malloc_array(6 * nf, sizeof *a->neighbor);
    if (!a->start || !cursor || !a->neighbor) goto nomem;

    /* raw rows (CSR): each face puts its two other corners into the row of a corner */
    for (size_t i = 0; i < 3 * nf; i++) a->start[fv[i] + 1] += 2;
    for (size_t v = 0; v < nv; v++) a->start[v + 1] += a->start[v];
    memcpy(cursor, a->start, (nv + 1) * sizeof *cursor);
    for (size_t f = 0; f < nf; f++) {
        const int32_t *t = fv + 3 * f;
        for (int k = 0; k < 3; k++) {
            a->neighbor[cursor[t[k]]++] = t[(k + 1) % 3];
            a->neighbor[cursor[t[k]]++] = t[(k + 2) % 3];
        }
        if ((st = meshd_run_tick(&w, 3)) != MESHD_OK) goto fail;
    }
    for (size_t v = 0; v < nv; v++) {
        sort_row(a->neighbor + a->start[v], a->start[v + 1] - a->start[v]);
        if ((st = meshd_run_tick(&w, 1)) != MESHD_OK) goto fail;
    }

    /* equal neighbours are adjacent now; their run length is the face count of the edge.
     * Distinct neighbours per row: cursor[v + 1] becomes the new offsets */
    cursor[0] = 0;
    for (size_t v = 0; v < nv; v++) {
        uint32_t n = 0;
        for (uint32_t i = a->start[v]; i < a->start[v + 1]; i++)
            if (i == a->start[v] || a->neighbor[i] != a->neighbor[i - 1]) n++;
        cursor[v + 1] = cursor[v] + n;
        if ((st = meshd_run_tick(&w, 1)) != MESHD_OK) goto fail;
    }
    size_t total = cursor[nv];
    a->faces = meshd_malloc_array(total, sizeof *a->faces);
    if (!a->faces) goto nomem;

    /* compact in place (the write position never passes the read position) */
    uint32_t put = 0;
    for (size_t v = 0; v < nv; v++) {
        uint32_t i = a->start[v], end = a->start[v + 1];
        while (i < end) {
            uint32_t j = i + 1;
            while (j < end && a->neighbor[j] == a->neighbor[i]) j++;
            a->neighbor[put] = a->neighbor[i];
            a->faces[put] = (uint16_t)(j - i > 65535 ? 65535 : j - i);
            put++;
            i = j;
        }
        if ((st = meshd_run_tick(&w, 2 + end - a->start[v])) != MESHD_OK) goto fail;
    }
    memcpy(a->start, cursor, (nv + 1) * sizeof *cursor);
    meshd_free(cursor);
    cursor = NULL;
    /* give back the raw part; a failed shrink keeps the larger block, which is still valid */
    int32_t *shrunk = meshd_realloc(a->neighbor, (total ? total : 1) * sizeof *a->neighbor);
    if (shrunk) a->neighbor = shrunk;
    if ((st = meshd_run_tick(&w, w.total)) != MESHD_OK) goto fail;
    *out = a;
    return MESHD_OK;

nomem:
    st = meshd_fail(run, MESHD_E_NOMEM, "adjacency: out of memory for %zu vertices, %zu faces", nv, nf);
fail:
    meshd_free(cursor);
    meshd_adjacency_free(a);
    return st;
}

meshd_status meshd_adjacency_corner_slots(const meshd_mesh *m, const meshd_adjacency *a,
                                          uint32_t **out, meshd_run *run)
{
    size_t nf = m->face_count;
    uint32_t *slots = meshd_malloc_array(nf ? 6 * nf : 1, sizeof *slots);
    if (!slots) return meshd_fail(run, MESHD_E_NOMEM, "corner slots of %zu faces", nf);
    for (size_t f = 0; f < nf; f++) {
        const int32_t *t = m->faces + 3 * f;
        for (int k = 0; k < 3; k++) {
            int32_t i = t[k], j = t[(k + 1) % 3];
            slots[6 * f + 2 * k] = meshd_adjacency_slot(a, i, j);
            slots[6 * f + 2 * k + 1] = meshd_adjacency_slot(a, j, i);
        }
    }
    *out = slots;
    return MESHD_OK;
}

void meshd_halfedge_free(meshd_halfedge *h)
{
    if (!h) return;
    meshd_free(h->twin);
    meshd_free(h->edge);
    meshd_free(h->edge_vertices);
    meshd_free(h->edge_faces);
    meshd_free(h);
}

meshd_status meshd_halfedge_build(const meshd_mesh *m, meshd_halfedge **out, meshd_run *run)
{
    meshd_status st;
    const size_t nv = m->vertex_count, nf = m->face_count, nh = 3 * nf;
    const int32_t *fv = m->faces;
    uint32_t *bucket = NULL;
    int32_t *stamp = NULL, *slot = NULL, *remap = NULL;
    meshd_run_ticks w = {run, 0, 5 * nh};

    if ((st = check_mesh(m, "half-edges", run)) != MESHD_OK) return st;
    if ((st = meshd_run_tick(&w, 0)) != MESHD_OK) return st;
    meshd_halfedge *he = meshd_calloc(1, sizeof *he);
    if (!he) goto nomem;
    he->face_count = nf;
    he->twin = meshd_malloc_array(nh, sizeof *he->twin);
    he->edge = meshd_malloc_array(nh, sizeof *he->edge);
    bucket = meshd_calloc(nv + 1, sizeof *bucket);
    stamp = meshd_malloc_array(nv, sizeof *stamp);
    slot = meshd_malloc_array(nv, sizeof *slot);
    if (!he->twin || !he->edge || !bucket || !stamp || !slot) goto nomem;

    /* counting sort of the half-edges by smaller endpoint; the order goes into twin[] */
    for (size_t h = 0; h < nh; h++) {
        int32_t a = fv[h], b = fv[h - h % 3 + (h % 3 + 1) % 3];
        bucket[(a < b ? a : b) + 1]++;
    }
    if ((st = meshd_run_tick(&w, nh)) != MESHD_OK) goto fail;
    for (size_t v = 0; v < nv; v++) bucket[v + 1] += bucket[v];
    for (size_t h = 0; h < nh; h++) {
        int32_t a = fv[h], b = fv[h - h % 3 + (h % 3 + 1) % 3];
        he->twin[bucket[a < b ? a : b]++] = (int32_t)h;
        if ((st = meshd_run_tick(&w, 1)) != MESHD_OK) goto fail;
    }
    /* bucket[v] is now the end of v's bucket, i.e. the start of v + 1's */

    /* group each bucket by the larger endpoint; the group number goes into edge[] */
    int32_t groups = 0;
    for (size_t v = 0; v < nv; v++) stamp[v] = -1;
    for (size_t v = 0, i = 0; v < nv; v++) {
        for (; i < bucket[v]; i++) {
            size_t h = (size_t)he->twin[i];
            int32_t a = fv[h], b = fv[h - h % 3 + (h % 3 + 1) % 3];
            int32_t hi = a < b ? b : a;
            if (stamp[hi] != (int32_t)v) {
                stamp[hi] = (int32_t)v;
                slot[hi] = groups++;
            }
            he->edge[h] = slot[hi];
            if ((st = meshd_run_tick(&w, 1)) != MESHD_OK) goto fail;
        }
    }
    meshd_free(bucket);
    bucket = NULL;
    meshd_free(stamp);
    stamp = NULL;
    meshd_free(slot);
    slot = NULL;

    const size_t ne = (size_t)groups;
    he->edge_count = ne;
    remap = meshd_malloc_array(ne, sizeof *remap);
    he->edge_vertices = meshd_malloc_array(2 * ne, sizeof *he->edge_vertices);
    he->edge_faces = meshd_calloc(ne, sizeof *he->edge_faces);
    if (!remap || !he->edge_vertices || !he->edge_faces) goto nomem;

    /* number edges in order of first appearance */
    for (size_t e = 0; e < ne; e++) remap[e] = -1;
    int32_t next = 0;
    for (size_t h = 0; h < nh; h++) {
        int32_t g = he->edge[h];
        if (remap[g] < 0) {
            int32_t a = fv[h], b = fv[h - h % 3 + (h % 3 + 1) % 3];
            remap[g] = next;
            he->edge_vertices[2 * next] = a < b ? a : b;
            he->edge_vertices[2 * next + 1] = a < b ? b : a;
            next++;
        }
        he->edge[h] = remap[g];
        he->edge_faces[remap[g]]++;   /* a face has an edge once: half-edges = faces */
        he->twin[h] = -1;
        if ((st = meshd_run_tick(&w, 1)) != MESHD_OK) goto fail;
    }

    /* twins of two-face edges; remap now holds the first half-edge of each edge */
    for (size_t e = 0; e < ne; e++) remap[e] = -1;
    for (size_t h = 0; h < nh; h++) {
        int32_t e = he->edge[h];
        if (he->edge_faces[e] == 2) {
            if (remap[e] < 0) {
                remap[e] = (int32_t)h;
            } else {
                he->twin[h] = remap[e];
                he->twin[remap[e]] = (int32_t)h;
            }
        }
        if ((st = meshd_run_tick(&w, 1)) != MESHD_OK) goto fail;
    }
    meshd_free(remap);
    remap = NULL;
    if ((st = meshd_run_tick(&w, w.total)) != MESHD_OK) goto fail;
    *out = he;
    return MESHD_OK;

nomem:
    st = meshd_fail(run, MESHD_E_NOMEM, "half-edges: out of memory for %zu vertices, %zu faces", nv,
               nf);
fail:
    meshd_free(bucket);
    meshd_free(stamp);
    meshd_free(slot);
    meshd_free(remap);
    meshd_halfedge_free(he);
    return st;
}

meshd_status meshd_vertex_corners(const meshd_mesh *m, uint32_t **start, uint32_t **corner,
                                  meshd_run *run)
{
    size_t nv = m->vertex_count, nc = 3 * m->face_count;
    uint32_t *st = meshd_calloc(nv + 1, sizeof *st);
    uint32_t *co = meshd_malloc_array(nc ? nc : 1, sizeof *co);
    if (!st || !co) {
        meshd_free(st);
        meshd_free(co);
        return meshd_fail(run, MESHD_E_NOMEM, "out of memory for the corners of %zu vertices", nv);
    }
    /* counts, running ends, then filled from the ends (so each row comes out ascending) */
    for (size_t h = 0; h < nc; h++) st[m->faces[h]]++;
    for (size_t v = 1; v < nv; v++) st[v] += st[v - 1];
    st[nv] = (uint32_t)nc;
    for (size_t h = nc; h-- > 0;) co[--st[m->faces[h]]] = (uint32_t)h;
    *start = st;
    *corner = co;
    return MESHD_OK;
}
