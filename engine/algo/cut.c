/* cut: tree-cotree cut graph with greedy shortest loops, then vertex splitting by wedges.
 * The method and its guarantees are in cut.h. Passes after the half-edge build:
 * components (union-find over the vertices of each face), fans (union-find over corners
 * joined across two-face edges: one class per vertex, else non-manifold), orientability
 * (BFS over faces), Dijkstra from the sources, Kruskal over the dual, pruning, the
 * genus-0 path, wedges (the corner union-find again, without the cut edges) and the
 * output. Every temporary is freed on the one cleanup path. */
#include "algo/cut.h"

#include <float.h>
#include <stdbool.h>
#include <math.h>
#include <string.h>

#include "alloc.h"
#include "halfedge.h"
#include "unionfind.h"

enum { FREE = 0, TREE = 1, COTREE = 2 };


static inline size_t next_he(size_t h) { return h - h % 3 + (h % 3 + 1) % 3; }

/* The corner of face f at vertex v (v must be a corner of f). */
static inline size_t corner_in(const int32_t *fv, size_t f, int32_t v)
{
    return 3 * f + (fv[3 * f] == v ? 0 : fv[3 * f + 1] == v ? 1 : 2);
}

/* Join the corners on either side of the two-face edge of half-edge h (twin t). */
static inline void join_across(int32_t *p, const int32_t *fv, size_t h, size_t t)
{
    size_t g = t / 3, hn = next_he(h);
    meshd_uf_union(p, (int32_t)h, (int32_t)corner_in(fv, g, fv[h]));
    meshd_uf_union(p, (int32_t)hn, (int32_t)corner_in(fv, g, fv[hn]));
}

/* ---- Dijkstra over the vertex graph ------------------------------------------------------ */

typedef struct graph {
    const uint32_t *start;      /* nv + 1 offsets into edges and nbr */
    const int32_t *edges;       /* incident edge ids */
    const int32_t *nbr;         /* the other end of each */
    const double *len;          /* per edge */
} graph;

/* A binary min-heap of (distance, vertex), ties by vertex so the tree is deterministic;
 * the key is kept in the entry, so sifting stays within the heap array. */
typedef struct heap_entry {
    double key;
    int32_t v;
} heap_entry;

typedef struct heap {
    heap_entry *item;
    int32_t *pos;    /* position of a vertex in item; -1 not queued, -2 settled */
    size_t n;
} heap;

static inline bool before(heap_entry a, heap_entry b)
{
    return a.key < b.key || (a.key == b.key && a.v < b.v);
}

static void heap_up(heap *h, size_t i)
{
    heap_entry x = h->item[i];
    while (i > 0) {
        size_t p = (i - 1) / 2;
        if (!before(x, h->item[p])) break;
        h->item[i] = h->item[p];
        h->pos[h->item[i].v] = (int32_t)i;
        i = p;
    }
    h->item[i] = x;
    h->pos[x.v] = (int32_t)i;
}

static void heap_down(heap *h, size_t i)
{
    heap_entry x = h->item[i];
    for (;;) {
        size_t c = 2 * i + 1;
        if (c >= h->n) break;
        if (c + 1 < h->n && before(h->item[c + 1], h->item[c])) c++;
        if (!before(h->item[c], x)) break;
        h->item[i] = h->item[c];
        h->pos[h->item[i].v] = (int32_t)i;
        i = c;
    }
    h->item[i] = x;
    h->pos[x.v] = (int32_t)i;
}

/* Shortest distances from the vertices with dist 0 (others must be DBL_MAX), parent[v] the
 * edge to v's parent (-1 for sources and unreached vertices). */
static meshd_status dijkstra(const graph *g, size_t nv, double *dist, int32_t *parent,
                             heap_entry *item, int32_t *pos, meshd_run_ticks *c)
{
    meshd_status st;
    heap h = {item, pos, 0};
    for (size_t v = 0; v < nv; v++) {
        parent[v] = -1;
        pos[v] = -1;
        if (dist[v] == 0) {
            item[h.n] = (heap_entry){0, (int32_t)v};
            pos[v] = (int32_t)h.n++;
        }
    }
    /* all sources have key 0: in index order they are already a heap */
    while (h.n > 0) {
        int32_t v = h.item[0].v;
        double dv = h.item[0].key;
        pos[v] = -2;
        if (--h.n > 0) {
            h.item[0] = h.item[h.n];
            heap_down(&h, 0);
        }
        for (uint32_t i = g->start[v]; i < g->start[v + 1]; i++) {
            int32_t u = g->nbr[i];
            if (pos[u] == -2) continue;
            int32_t e = g->edges[i];
            double d = dv + g->len[e];
            if (d < dist[u]) {
                dist[u] = d;
                parent[u] = e;
                if (pos[u] < 0) pos[u] = (int32_t)h.n++;
                h.item[pos[u]] = (heap_entry){d, u};
                heap_up(&h, (size_t)pos[u]);
            }
        }
        if ((st = meshd_run_tick(c, 1)) != MESHD_OK) return st;
    }
    return MESHD_OK;
}

/* ---- Kruskal ------------------------------------------------------------------------------ */

typedef struct candidate {
    uint64_t key;   /* ~ the bits of a non-negative double: ascending key = longest first */
    int32_t edge;
} candidate;

/* Sort by key, stable (LSD radix, six 11-bit digits), so equal keys stay in edge order and
 * the tree does not depend on the sort; tmp holds n entries. */
static void radix_sort(candidate *x, candidate *tmp, size_t n, uint32_t (*count)[2048])
{
    memset(count, 0, 6 * sizeof *count);
    for (size_t i = 0; i < n; i++)
        for (int d = 0; d < 6; d++) count[d][(x[i].key >> (11 * d)) & 2047]++;
    for (int d = 0; d < 6; d++) {
        uint32_t *cd = count[d], sum = 0;
        if (n && cd[(x[0].key >> (11 * d)) & 2047] == n) continue;   /* one digit value */
        for (int k = 0; k < 2048; k++) {
            uint32_t c = cd[k];
            cd[k] = sum;
            sum += c;
        }
        for (size_t i = 0; i < n; i++) tmp[cd[(x[i].key >> (11 * d)) & 2047]++] = x[i];
        memcpy(x, tmp, n * sizeof *x);
    }
}

/* ---- the cut --------------------------------------------------------------------------------- */

/* The state of one cut: the input, its connectivity, every temporary and the output, all
 * freed by cutter_free. */
typedef struct cutter {
    const meshd_mesh *in;
    meshd_halfedge *he;
    meshd_run_ticks c;          /* progress over the passes after the half-edge build */
    int32_t *vuf;               /* union-find over vertices, then over faces */
    int32_t *cuf;               /* union-find over corners (fans, then wedges) */
    int32_t *wedge;             /* per-vertex scratch */
    uint8_t *ori;               /* per face: orientation bit */
    int32_t *queue;             /* max(nf, nv) */
    /* the vertex graph */
    uint32_t *vstart;           /* nv + 1 offsets into vedges and vnbr */
    int32_t *vedges, *vnbr;
    double *len;                /* per edge */
    int32_t *edge_he;           /* per edge: its first half-edge */
    uint8_t *onb;               /* per vertex: on the boundary */
    size_t boundary_vertices;
    /* the trees */
    double *dist;
    int32_t *parent, *pos;
    heap_entry *item;
    size_t root;
    uint8_t *state;             /* per edge: FREE, TREE or COTREE */
    candidate *cand, *cand_tmp;
    uint32_t (*count)[2048];
    uint8_t *cut;               /* per edge: on the seam */
    uint32_t *deg;
    size_t seam, nout;
    /* the result */
    meshd_mesh *out;
    int32_t *src;
} cutter;

static void cutter_free(cutter *k)
{
    meshd_halfedge_free(k->he);
    meshd_free(k->vuf), meshd_free(k->cuf), meshd_free(k->wedge), meshd_free(k->ori);
    meshd_free(k->queue), meshd_free(k->vstart), meshd_free(k->vedges), meshd_free(k->vnbr);
    meshd_free(k->len), meshd_free(k->edge_he), meshd_free(k->onb), meshd_free(k->dist);
    meshd_free(k->parent), meshd_free(k->pos), meshd_free(k->item), meshd_free(k->state);
    meshd_free(k->cand), meshd_free(k->cand_tmp), meshd_free(k->count), meshd_free(k->cut);
    meshd_free(k->deg);
    meshd_mesh_free(k->out);
    meshd_free(k->src);
}

static meshd_status nomem(const cutter *k)
{
    return meshd_fail(k->c.run, MESHD_E_NOMEM, "cut: out of memory for %zu vertices, %zu faces",
                      k->in->vertex_count, k->in->face_count);
}

/* One connected, manifold, orientable surface with every vertex in a face, or
 * MESHD_E_TOPOLOGY saying what the mesh is. */
static meshd_status check_surface(cutter *k)
{
    const meshd_mesh *in = k->in;
    const meshd_halfedge *he = k->he;
    const size_t nv = in->vertex_count, nf = in->face_count, nh = 3 * nf, ne = he->edge_count;
    const int32_t *fv = in->faces;
    meshd_run *run = k->c.run;
    meshd_status st;
    size_t nm_edges = 0;
    for (size_t e = 0; e < ne; e++) nm_edges += he->edge_faces[e] > 2;

    int32_t *vuf = k->vuf = meshd_malloc_array(nv, sizeof *k->vuf);
    int32_t *cuf = k->cuf = meshd_malloc_array(nh, sizeof *k->cuf);
    int32_t *wedge = k->wedge = meshd_malloc_array(nv, sizeof *k->wedge);
    if (!vuf || !cuf || !wedge) return nomem(k);
    for (size_t v = 0; v < nv; v++) vuf[v] = (int32_t)v, wedge[v] = 0;
    for (size_t f = 0; f < nf; f++) {
        wedge[fv[3 * f]] = wedge[fv[3 * f + 1]] = wedge[fv[3 * f + 2]] = 1;
        meshd_uf_union(vuf, fv[3 * f], fv[3 * f + 1]);
        meshd_uf_union(vuf, fv[3 * f], fv[3 * f + 2]);
        if ((st = meshd_run_tick(&k->c, 3)) != MESHD_OK) return st;
    }
    size_t components = 0;
    for (size_t v = 0; v < nv; v++) {
        if (!wedge[v])
            return meshd_fail(run, MESHD_E_TOPOLOGY, "vertex %zu is in no face; parameterize "
                                                     "needs every vertex in a face", v);
        components += meshd_uf_find(vuf, (int32_t)v) == (int32_t)v;
    }
    if (components > 1)
        return meshd_fail(run, MESHD_E_TOPOLOGY, "mesh has %zu components; parameterize needs "
                                                 "one", components);
    if (nm_edges)
        return meshd_fail(run, MESHD_E_TOPOLOGY, "mesh has %zu non-manifold edge%s (in more "
                                                 "than two faces); parameterize needs a manifold "
                                                 "mesh", nm_edges, nm_edges == 1 ? "" : "s");

    /* fans: corners joined across two-face edges; a vertex with two classes is pinched */
    for (size_t h = 0; h < nh; h++) cuf[h] = (int32_t)h;
    for (size_t h = 0; h < nh; h++) {
        int32_t t = he->twin[h];
        if (t > (int32_t)h) join_across(cuf, fv, h, (size_t)t);
        if ((st = meshd_run_tick(&k->c, 1)) != MESHD_OK) return st;
    }
    size_t nm_vertices = 0;
    for (size_t v = 0; v < nv; v++) wedge[v] = 0;
    for (size_t h = 0; h < nh; h++) {
        if (meshd_uf_find(cuf, (int32_t)h) != (int32_t)h) continue;
        if (wedge[fv[h]]++ == 1) nm_vertices++;
    }
    if (nm_vertices)
        return meshd_fail(run, MESHD_E_TOPOLOGY, "mesh has %zu non-manifold vert%s (where "
                                                 "separate fans of faces meet); parameterize "
                                                 "needs a manifold mesh", nm_vertices,
                          nm_vertices == 1 ? "ex" : "ices");

    /* orientability: a BFS over faces that gives each face a flip bit */
    uint8_t *ori = k->ori = meshd_malloc_array(nf, 1);
    int32_t *queue = k->queue = meshd_malloc_array(nf > nv ? nf : nv, sizeof *k->queue);
    if (!ori || !queue) return nomem(k);
    memset(ori, 2, nf);   /* 2: not reached yet */
    ori[0] = 0;
    queue[0] = 0;
    for (size_t qh = 0, qt = 1; qh < qt; qh++) {
        size_t f = (size_t)queue[qh];
        for (size_t h = 3 * f; h < 3 * f + 3; h++) {
            int32_t t = he->twin[h];
            if (t < 0) continue;
            size_t g = (size_t)t / 3;
            /* both half-edges leaving the same vertex: the faces disagree */
            uint8_t want = ori[f] ^ (uint8_t)(fv[h] == fv[t]);
            if (ori[g] == 2) {
                ori[g] = want;
                queue[qt++] = (int32_t)g;
            } else if (ori[g] != want) {
                return meshd_fail(run, MESHD_E_TOPOLOGY, "mesh is not orientable (like a "
                                                         "Moebius strip); parameterize needs an "
                                                         "orientable mesh");
            }
        }
        if ((st = meshd_run_tick(&k->c, 1)) != MESHD_OK) return st;
    }
    return MESHD_OK;
}

/* The vertex graph: incident edges, lengths, the boundary. */
static meshd_status build_graph(cutter *k)
{
    const meshd_halfedge *he = k->he;
    const size_t nv = k->in->vertex_count, nh = 3 * k->in->face_count, ne = he->edge_count;
    const double *P = k->in->positions;
    k->vstart = meshd_calloc(nv + 1, sizeof *k->vstart);
    k->vedges = meshd_malloc_array(2 * ne, sizeof *k->vedges);
    k->vnbr = meshd_malloc_array(2 * ne, sizeof *k->vnbr);
    k->len = meshd_malloc_array(ne, sizeof *k->len);
    k->edge_he = meshd_malloc_array(ne, sizeof *k->edge_he);
    k->onb = meshd_calloc(nv, 1);
    k->state = meshd_calloc(ne, 1);
    k->cut = meshd_calloc(ne, 1);
    if (!k->vstart || !k->vedges || !k->vnbr || !k->len || !k->edge_he || !k->onb || !k->state || !k->cut)
        return nomem(k);
    const int32_t *ev = he->edge_vertices;
    for (size_t e = 0; e < ne; e++) {
        int32_t a = ev[2 * e], b = ev[2 * e + 1];
        k->vstart[a + 1]++;
        k->vstart[b + 1]++;
        double d[3] = {P[3 * a] - P[3 * b], P[3 * a + 1] - P[3 * b + 1], P[3 * a + 2] - P[3 * b + 2]};
        k->len[e] = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (!isfinite(k->len[e]))
            return meshd_fail(k->c.run, MESHD_E_INPUT, "edge %ld-%ld has no finite length (vertex "
                                                       "coordinates not finite or too large)",
                              (long)a, (long)b);
        k->edge_he[e] = -1;
        if (he->edge_faces[e] == 1) {
            k->boundary_vertices += !k->onb[a] + !k->onb[b];
            k->onb[a] = k->onb[b] = 1;
        }
    }
    for (size_t v = 0; v < nv; v++) k->vstart[v + 1] += k->vstart[v];
    uint32_t *fill = (uint32_t *)k->wedge;   /* same size, free now */
    for (size_t v = 0; v < nv; v++) fill[v] = k->vstart[v];
    for (size_t e = 0; e < ne; e++) {
        int32_t a = ev[2 * e], b = ev[2 * e + 1];
        k->vnbr[fill[a]] = b;
        k->vedges[fill[a]++] = (int32_t)e;
        k->vnbr[fill[b]] = a;
        k->vedges[fill[b]++] = (int32_t)e;
    }
    for (size_t h = 0; h < nh; h++)
        if (k->edge_he[he->edge[h]] < 0) k->edge_he[he->edge[h]] = (int32_t)h;
    return meshd_run_tick(&k->c, 2 * ne);
}

/* T: the shortest-path tree from the boundary, or from the vertex nearest the centroid. */
static meshd_status shortest_path_tree(cutter *k)
{
    const size_t nv = k->in->vertex_count;
    const double *P = k->in->positions;
    k->dist = meshd_malloc_array(nv, sizeof *k->dist);
    k->parent = meshd_malloc_array(nv, sizeof *k->parent);
    k->item = meshd_malloc_array(nv, sizeof *k->item);
    k->pos = meshd_malloc_array(nv, sizeof *k->pos);
    if (!k->dist || !k->parent || !k->item || !k->pos) return nomem(k);
    if (k->boundary_vertices == 0) {
        double g[3] = {0, 0, 0}, best = DBL_MAX;
        for (size_t v = 0; v < nv; v++)
            for (int i = 0; i < 3; i++) g[i] += P[3 * v + i] / (double)nv;
        for (size_t v = 0; v < nv; v++) {
            double dx = P[3 * v] - g[0], dy = P[3 * v + 1] - g[1], dz = P[3 * v + 2] - g[2];
            double d2 = dx * dx + dy * dy + dz * dz;
            if (d2 < best) best = d2, k->root = v;
        }
    }
    for (size_t v = 0; v < nv; v++)
        k->dist[v] = (k->boundary_vertices ? k->onb[v] : v == k->root) ? 0 : DBL_MAX;
    graph gr = {k->vstart, k->vedges, k->vnbr, k->len};
    meshd_status st = dijkstra(&gr, nv, k->dist, k->parent, k->item, k->pos, &k->c);
    if (st) return st;
    for (size_t v = 0; v < nv; v++) {
        if (k->dist[v] == DBL_MAX) return meshd_fail(k->c.run, MESHD_E_INTERNAL, "cut: vertex %zu not reached", v);
        if (k->parent[v] >= 0) k->state[k->parent[v]] = TREE;
    }
    return MESHD_OK;
}

/* C: the maximum spanning tree of the dual over the other interior edges, weighted by the
 * length of the loop each edge closes with T. */
static meshd_status dual_tree(cutter *k)
{
    const meshd_halfedge *he = k->he;
    const size_t nv = k->in->vertex_count, nf = k->in->face_count, ne = he->edge_count;
    const int32_t *ev = he->edge_vertices;
    meshd_status st;
    size_t ncand = 0;
    k->cand = meshd_malloc_array(ne, sizeof *k->cand);
    k->cand_tmp = meshd_malloc_array(ne, sizeof *k->cand_tmp);
    k->count = meshd_malloc_array(6, sizeof *k->count);
    if (!k->cand || !k->cand_tmp || !k->count) return nomem(k);
    for (size_t e = 0; e < ne; e++) {
        if (he->edge_faces[e] != 2 || k->state[e] != FREE) continue;
        double key = k->dist[ev[2 * e]] + k->dist[ev[2 * e + 1]] + k->len[e];
        uint64_t bits;
        memcpy(&bits, &key, sizeof bits);
        k->cand[ncand].key = ~bits;
        k->cand[ncand++].edge = (int32_t)e;
    }
    radix_sort(k->cand, k->cand_tmp, ncand, k->count);
    if ((st = meshd_run_tick(&k->c, ne)) != MESHD_OK) return st;
    if (nf > nv) {   /* the vertex union-find becomes the face one: nf entries */
        meshd_free(k->vuf);
        if (!(k->vuf = meshd_malloc_array(nf, sizeof *k->vuf))) return nomem(k);
    }
    int32_t *fuf = k->vuf;
    for (size_t f = 0; f < nf; f++) fuf[f] = (int32_t)f;
    size_t cotree = 0;
    for (size_t i = 0; i < ncand; i++) {
        int32_t e = k->cand[i].edge, h = k->edge_he[e];
        int32_t a = meshd_uf_find(fuf, h / 3), b = meshd_uf_find(fuf, he->twin[h] / 3);
        if (a != b) {
            meshd_uf_union(fuf, a, b);
            k->state[e] = COTREE;
            cotree++;
        }
        if ((st = meshd_run_tick(&k->c, 1)) != MESHD_OK) return st;
    }
    if (cotree + 1 != nf)
        return meshd_fail(k->c.run, MESHD_E_INTERNAL, "cut: the dual tree spans %zu of %zu faces",
                          cotree + 1, nf);
    return MESHD_OK;
}

/* The cut graph (edges in neither tree), pruned of its dangling branches. */
static meshd_status prune_cut(cutter *k)
{
    const meshd_halfedge *he = k->he;
    const size_t nv = k->in->vertex_count, ne = he->edge_count;
    const int32_t *ev = he->edge_vertices;
    if (!(k->deg = meshd_calloc(nv, sizeof *k->deg))) return nomem(k);
    for (size_t e = 0; e < ne; e++) {
        if (k->state[e] == COTREE) continue;
        k->cut[e] = 1;
        k->deg[ev[2 * e]]++;
        k->deg[ev[2 * e + 1]]++;
    }
    /* a boundary vertex has two boundary edges, so cut degree 1 means interior */
    size_t qt = 0;
    for (size_t v = 0; v < nv; v++)
        if (k->deg[v] == 1) k->queue[qt++] = (int32_t)v;
    for (size_t qh = 0; qh < qt; qh++) {
        int32_t v = k->queue[qh];
        if (k->deg[v] != 1) continue;
        for (uint32_t i = k->vstart[v]; i < k->vstart[v + 1]; i++) {
            int32_t e = k->vedges[i];
            if (!k->cut[e]) continue;
            int32_t u = ev[2 * e] == v ? ev[2 * e + 1] : ev[2 * e];
            k->cut[e] = 0;
            k->deg[v]--;
            if (--k->deg[u] == 1) k->queue[qt++] = u;
            break;
        }
        meshd_status st = meshd_run_tick(&k->c, 1);
        if (st) return st;
    }
    for (size_t e = 0; e < ne; e++) k->seam += k->cut[e] && he->edge_faces[e] == 2;
    return MESHD_OK;
}

/* A closed genus-0 surface has no loops to cut: cut it along a long shortest path. */
static meshd_status sphere_seam(cutter *k)
{
    if (k->seam != 0 || k->boundary_vertices != 0) return MESHD_OK;
    const size_t nv = k->in->vertex_count;
    const int32_t *ev = k->he->edge_vertices;
    double *dist = k->dist;
    int32_t *parent = k->parent;
    /* dist still holds the distances from the root */
    size_t a = k->root, b;
    for (size_t v = 0; v < nv; v++)
        if (dist[v] > dist[a]) a = v;
    for (size_t v = 0; v < nv; v++) dist[v] = v == a ? 0 : DBL_MAX;
    graph gr = {k->vstart, k->vedges, k->vnbr, k->len};
    meshd_status st = dijkstra(&gr, nv, dist, parent, k->item, k->pos, &k->c);
    if (st) return st;
    b = a;
    for (size_t v = 0; v < nv; v++)
        if (dist[v] > dist[b]) b = v;
    for (int32_t v = (int32_t)b; parent[v] >= 0;) {
        int32_t e = parent[v];
        k->cut[e] = 1;
        k->seam++;
        v = ev[2 * e] == v ? ev[2 * e + 1] : ev[2 * e];
    }
    if (k->seam == 1) {
        /* one edge cannot be opened (its two sides would join the same two vertices): go on
         * from b to another neighbour */
        for (uint32_t i = k->vstart[b]; i < k->vstart[b + 1]; i++) {
            if (k->cut[k->vedges[i]]) continue;
            k->cut[k->vedges[i]] = 1;
            k->seam++;
            break;
        }
    }
    if (k->seam < 2) return meshd_fail(k->c.run, MESHD_E_INTERNAL, "cut: no path of two edges on a sphere");
    return MESHD_OK;
}

/* Wedges: corners joined across the uncut interior edges, numbered as output vertices
 * (cuf[h] = -1 - the output vertex of corner h); checks that the result is a disk. */
static meshd_status number_wedges(cutter *k)
{
    const meshd_halfedge *he = k->he;
    const size_t nv = k->in->vertex_count, nf = k->in->face_count, nh = 3 * nf;
    const int32_t *fv = k->in->faces;
    int32_t *cuf = k->cuf;
    meshd_run *run = k->c.run;
    for (size_t h = 0; h < nh; h++) cuf[h] = (int32_t)h;
    for (size_t h = 0; h < nh; h++) {
        int32_t t = he->twin[h];
        if (t > (int32_t)h && !k->cut[he->edge[h]]) join_across(cuf, fv, h, (size_t)t);
        meshd_status st = meshd_run_tick(&k->c, 1);
        if (st) return st;
    }
    /* number the classes in one pass: a parent always has a smaller index than its child
     * (unions hang the larger root under the smaller, halving moves to a grandparent), so
     * going up, a corner's parent is final already; a vertex's first class (its lowest
     * corner) keeps the vertex's index */
    uint8_t *taken = k->onb;   /* reused: nv bytes */
    memset(taken, 0, nv);
    k->nout = nv;
    for (size_t h = 0; h < nh; h++) {
        if (cuf[h] != (int32_t)h) {
            cuf[h] = cuf[cuf[h]];
            continue;
        }
        int32_t v = fv[h];
        if (!taken[v]) {
            taken[v] = 1;
            cuf[h] = -1 - v;
        } else {
            cuf[h] = -1 - (int32_t)k->nout++;
        }
    }
    /* the seam edges appear twice: one more edge each, the two sides on different vertex
     * pairs; then the result is a disk */
    for (size_t h = 0; h < nh; h++) {
        int32_t t = he->twin[h];
        if (t < (int32_t)h || !k->cut[he->edge[h]]) continue;
        int32_t a1 = cuf[h], b1 = cuf[next_he(h)], a2 = cuf[t], b2 = cuf[next_he((size_t)t)];
        if ((a1 == a2 && b1 == b2) || (a1 == b2 && b1 == a2))
            return meshd_fail(run, MESHD_E_INTERNAL, "cut: seam edge %ld-%ld not opened",
                              (long)fv[h], (long)fv[next_he(h)]);
    }
    long chi = (long)k->nout - (long)(he->edge_count + k->seam) + (long)nf;
    if (chi != 1) return meshd_fail(run, MESHD_E_INTERNAL, "cut: result has Euler characteristic %ld", chi);
    return MESHD_OK;
}

/* The output mesh: positions and fields copied from each wedge's source vertex. */
static meshd_status build_output(cutter *k)
{
    const meshd_mesh *in = k->in;
    const size_t nv = in->vertex_count, nf = in->face_count, nh = 3 * nf, nout = k->nout;
    meshd_run *run = k->c.run;
    k->out = meshd_mesh_create(nout, nf, run);
    k->src = meshd_malloc_array(nout, sizeof *k->src);
    if (!k->out || !k->src) return nomem(k);
    meshd_mesh *out = k->out;
    int32_t *src = k->src;
    out->unreferenced_vertices = in->unreferenced_vertices;
    out->polygons_triangulated = in->polygons_triangulated;
    out->dropped_faces = in->dropped_faces;
    for (size_t v = 0; v < nv; v++) src[v] = (int32_t)v;
    for (size_t h = 0; h < nh; h++) {
        out->faces[h] = -1 - k->cuf[h];
        src[out->faces[h]] = in->faces[h];
    }
    for (size_t v = 0; v < nout; v++)
        memcpy(out->positions + 3 * v, in->positions + 3 * (size_t)src[v], 3 * sizeof(double));
    meshd_status st = meshd_run_tick(&k->c, nh);
    if (st) return st;
    for (size_t i = 0; i < in->vertex_fields.count; i++) {
        const meshd_field *fd = &in->vertex_fields.items[i];
        double *d = meshd_mesh_add_field(out, false, fd->name, fd->dims, run);
        if (!d) return nomem(k);
        for (size_t v = 0; v < nout; v++)
            memcpy(d + v * fd->dims, fd->data + (size_t)src[v] * fd->dims, fd->dims * sizeof(double));
    }
    for (size_t i = 0; i < in->face_fields.count; i++) {
        const meshd_field *fd = &in->face_fields.items[i];
        double *d = meshd_mesh_add_field(out, true, fd->name, fd->dims, run);
        if (!d) return nomem(k);
        memcpy(d, fd->data, nf * fd->dims * sizeof(double));
    }
    return meshd_run_tick(&k->c, k->c.total);
}

meshd_status meshd_cut_to_disk(const meshd_mesh *in, meshd_mesh **out, int32_t **source_vertex,
                               size_t *seam_edges, meshd_run *run)
{
    const size_t nv = in->vertex_count, nf = in->face_count, nh = 3 * nf;
    cutter k = {.in = in, .c = {run, 0, 0}};
    if (nf == 0)
        return meshd_fail(run, MESHD_E_TOPOLOGY, "mesh has no faces; parameterize needs one "
                                                 "connected surface");
    /* the half-edge build takes the first fifth of the caller's stage */
    meshd_run_scope scope = meshd_run_enter(run);
    meshd_run_substage(&scope, scope.stage, 0, 0.2);
    meshd_status st = meshd_halfedge_build(in, &k.he, run);
    if (st) goto done;
    meshd_run_substage(&scope, scope.stage, 0.2, 1);
    const size_t ne = k.he->edge_count;
    k.c.total = 4 * nh + 4 * ne + 3 * nv + nf;   /* the ticks of the passes below */
    if ((st = check_surface(&k)) || (st = build_graph(&k)) || (st = shortest_path_tree(&k)) ||
        (st = dual_tree(&k)) || (st = prune_cut(&k)) || (st = sphere_seam(&k)) ||
        (st = number_wedges(&k)) || (st = build_output(&k)))
        goto done;
    *out = k.out;
    *source_vertex = k.src;
    k.out = NULL;
    k.src = NULL;
    if (seam_edges) *seam_edges = k.seam;
done:
    meshd_run_leave(&scope);
    cutter_free(&k);
    return st;
}
