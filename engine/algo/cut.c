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

enum { FREE = 0, TREE = 1, COTREE = 2 };

typedef struct ctx {
    meshd_run *run;
    size_t done, total;
} ctx;

static meshd_status tick(ctx *c, size_t n)
{
    c->done += n;
    if (c->done > c->total) c->done = c->total;
    return meshd_run_poll(c->run, c->done, c->total);
}

static inline size_t next_he(size_t h) { return h - h % 3 + (h % 3 + 1) % 3; }

/* The corner of face f at vertex v (v must be a corner of f). */
static inline size_t corner_in(const int32_t *fv, size_t f, int32_t v)
{
    return 3 * f + (fv[3 * f] == v ? 0 : fv[3 * f + 1] == v ? 1 : 2);
}

/* Union-find with path halving; the root of a class is its smallest element. */
static inline int32_t uf_find(int32_t *p, int32_t x)
{
    while (p[x] != x) {
        p[x] = p[p[x]];
        x = p[x];
    }
    return x;
}

static inline void uf_union(int32_t *p, int32_t a, int32_t b)
{
    a = uf_find(p, a);
    b = uf_find(p, b);
    if (a < b) p[b] = a;
    else if (b < a) p[a] = b;
}

/* Join the corners on either side of the two-face edge of half-edge h (twin t). */
static inline void join_across(int32_t *p, const int32_t *fv, size_t h, size_t t)
{
    size_t g = t / 3, hn = next_he(h);
    uf_union(p, (int32_t)h, (int32_t)corner_in(fv, g, fv[h]));
    uf_union(p, (int32_t)hn, (int32_t)corner_in(fv, g, fv[hn]));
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
                             heap_entry *item, int32_t *pos, ctx *c)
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
        if ((st = tick(c, 1)) != MESHD_OK) return st;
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

meshd_mesh *meshd_cut_to_disk(const meshd_mesh *in, int32_t **source_vertex,
                              size_t *seam_edges, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    const size_t nv = in->vertex_count, nf = in->face_count, nh = 3 * nf;
    const int32_t *fv = in->faces;
    const double *P = in->positions;
    meshd_halfedge *he = NULL;
    meshd_mesh *out = NULL;
    int32_t *src = NULL;
    int32_t *cuf = NULL, *vuf = NULL, *edge_he = NULL, *parent = NULL, *pos = NULL,
            *vedges = NULL, *vnbr = NULL, *queue = NULL, *wedge = NULL;
    uint32_t *vstart = NULL, *deg = NULL;
    uint8_t *state = NULL, *cut = NULL, *onb = NULL, *ori = NULL;
    double *len = NULL, *dist = NULL;
    candidate *cand = NULL, *cand_tmp = NULL;
    uint32_t(*count)[2048] = NULL;
    heap_entry *item = NULL;

    /* the half-edge build takes the first fifth of the caller's stage */
    double lo = run ? run->stage_lo : 0, hi = run ? run->stage_hi : 1;
    double mid = lo + 0.2 * (hi - lo);
    const char *stage = run ? run->stage : "";

    if (nf == 0) {
        st = meshd_fail(run, MESHD_E_TOPOLOGY, "mesh has no faces; parameterize needs one "
                                               "connected surface");
        goto fail;
    }
    meshd_run_stage(run, stage, lo, mid);
    he = meshd_halfedge_build(in, run);
    meshd_run_stage(run, stage, mid, hi);
    if (!he) {
        st = run ? run->status : MESHD_E_NOMEM;
        goto fail;
    }
    const size_t ne = he->edge_count;
    ctx c = {run, 0, 4 * nh + 4 * ne + 3 * nv + nf};   /* the ticks of the passes below */

    /* ---- what the mesh is ---- */
    size_t nm_edges = 0;
    for (size_t e = 0; e < ne; e++) nm_edges += he->edge_faces[e] > 2;

    vuf = meshd_malloc_array(nv, sizeof *vuf);
    cuf = meshd_malloc_array(nh, sizeof *cuf);
    wedge = meshd_malloc_array(nv, sizeof *wedge);   /* per-vertex scratch */
    if (!vuf || !cuf || !wedge) goto nomem;

    for (size_t v = 0; v < nv; v++) vuf[v] = (int32_t)v, wedge[v] = 0;
    for (size_t f = 0; f < nf; f++) {
        wedge[fv[3 * f]] = wedge[fv[3 * f + 1]] = wedge[fv[3 * f + 2]] = 1;
        uf_union(vuf, fv[3 * f], fv[3 * f + 1]);
        uf_union(vuf, fv[3 * f], fv[3 * f + 2]);
        if ((st = tick(&c, 3)) != MESHD_OK) goto fail;
    }
    size_t components = 0;
    for (size_t v = 0; v < nv; v++) {
        if (!wedge[v]) {
            st = meshd_fail(run, MESHD_E_TOPOLOGY, "vertex %zu is in no face; parameterize "
                                                   "needs every vertex in a face", v);
            goto fail;
        }
        components += uf_find(vuf, (int32_t)v) == (int32_t)v;
    }
    if (components > 1) {
        st = meshd_fail(run, MESHD_E_TOPOLOGY, "mesh has %zu components; parameterize needs "
                                               "one", components);
        goto fail;
    }
    if (nm_edges) {
        st = meshd_fail(run, MESHD_E_TOPOLOGY, "mesh has %zu non-manifold edge%s (in more "
                                               "than two faces); parameterize needs a manifold "
                                               "mesh", nm_edges, nm_edges == 1 ? "" : "s");
        goto fail;
    }

    /* fans: corners joined across two-face edges; a vertex with two classes is pinched */
    for (size_t h = 0; h < nh; h++) cuf[h] = (int32_t)h;
    for (size_t h = 0; h < nh; h++) {
        int32_t t = he->twin[h];
        if (t > (int32_t)h) join_across(cuf, fv, h, (size_t)t);
        if ((st = tick(&c, 1)) != MESHD_OK) goto fail;
    }
    size_t nm_vertices = 0;
    for (size_t v = 0; v < nv; v++) wedge[v] = 0;
    for (size_t h = 0; h < nh; h++) {
        if (uf_find(cuf, (int32_t)h) != (int32_t)h) continue;
        if (wedge[fv[h]]++ == 1) nm_vertices++;
    }
    if (nm_vertices) {
        st = meshd_fail(run, MESHD_E_TOPOLOGY, "mesh has %zu non-manifold vert%s (where "
                                               "separate fans of faces meet); parameterize "
                                               "needs a manifold mesh", nm_vertices,
                        nm_vertices == 1 ? "ex" : "ices");
        goto fail;
    }

    /* orientability: a BFS over faces that gives each face a flip bit */
    ori = meshd_malloc_array(nf, 1);
    queue = meshd_malloc_array(nf > nv ? nf : nv, sizeof *queue);
    if (!ori || !queue) goto nomem;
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
                st = meshd_fail(run, MESHD_E_TOPOLOGY, "mesh is not orientable (like a "
                                                       "Moebius strip); parameterize needs an "
                                                       "orientable mesh");
                goto fail;
            }
        }
        if ((st = tick(&c, 1)) != MESHD_OK) goto fail;
    }

    /* ---- vertex graph: incident edges, lengths, boundary ---- */
    vstart = meshd_calloc(nv + 1, sizeof *vstart);
    vedges = meshd_malloc_array(2 * ne, sizeof *vedges);
    vnbr = meshd_malloc_array(2 * ne, sizeof *vnbr);
    len = meshd_malloc_array(ne, sizeof *len);
    edge_he = meshd_malloc_array(ne, sizeof *edge_he);
    onb = meshd_calloc(nv, 1);
    state = meshd_calloc(ne, 1);
    cut = meshd_calloc(ne, 1);
    if (!vstart || !vedges || !vnbr || !len || !edge_he || !onb || !state || !cut) goto nomem;
    const int32_t *ev = he->edge_vertices;
    size_t boundary_vertices = 0;
    for (size_t e = 0; e < ne; e++) {
        int32_t a = ev[2 * e], b = ev[2 * e + 1];
        vstart[a + 1]++;
        vstart[b + 1]++;
        double d[3] = {P[3 * a] - P[3 * b], P[3 * a + 1] - P[3 * b + 1],
                       P[3 * a + 2] - P[3 * b + 2]};
        len[e] = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (!isfinite(len[e])) {
            st = meshd_fail(run, MESHD_E_INPUT, "edge %ld-%ld has no finite length (vertex "
                                                "coordinates not finite or too large)",
                            (long)a, (long)b);
            goto fail;
        }
        edge_he[e] = -1;
        if (he->edge_faces[e] == 1) {
            boundary_vertices += !onb[a] + !onb[b];
            onb[a] = onb[b] = 1;
        }
    }
    for (size_t v = 0; v < nv; v++) vstart[v + 1] += vstart[v];
    {
        uint32_t *fill = (uint32_t *)wedge;   /* same size, free now */
        for (size_t v = 0; v < nv; v++) fill[v] = vstart[v];
        for (size_t e = 0; e < ne; e++) {
            int32_t a = ev[2 * e], b = ev[2 * e + 1];
            vnbr[fill[a]] = b;
            vedges[fill[a]++] = (int32_t)e;
            vnbr[fill[b]] = a;
            vedges[fill[b]++] = (int32_t)e;
        }
    }
    for (size_t h = 0; h < nh; h++)
        if (edge_he[he->edge[h]] < 0) edge_he[he->edge[h]] = (int32_t)h;
    if ((st = tick(&c, 2 * ne)) != MESHD_OK) goto fail;

    /* ---- T: shortest-path tree from the boundary, or from the vertex nearest the centroid */
    dist = meshd_malloc_array(nv, sizeof *dist);
    parent = meshd_malloc_array(nv, sizeof *parent);
    item = meshd_malloc_array(nv, sizeof *item);
    pos = meshd_malloc_array(nv, sizeof *pos);
    if (!dist || !parent || !item || !pos) goto nomem;
    size_t root = 0;
    if (boundary_vertices == 0) {
        double g[3] = {0, 0, 0}, best = DBL_MAX;
        for (size_t v = 0; v < nv; v++)
            for (int k = 0; k < 3; k++) g[k] += P[3 * v + k] / (double)nv;
        for (size_t v = 0; v < nv; v++) {
            double dx = P[3 * v] - g[0], dy = P[3 * v + 1] - g[1], dz = P[3 * v + 2] - g[2];
            double d2 = dx * dx + dy * dy + dz * dz;
            if (d2 < best) best = d2, root = v;
        }
    }
    for (size_t v = 0; v < nv; v++)
        dist[v] = (boundary_vertices ? onb[v] : v == root) ? 0 : DBL_MAX;
    graph gr = {vstart, vedges, vnbr, len};
    if ((st = dijkstra(&gr, nv, dist, parent, item, pos, &c)) != MESHD_OK) goto fail;
    for (size_t v = 0; v < nv; v++) {
        if (dist[v] == DBL_MAX) {
            st = meshd_fail(run, MESHD_E_INTERNAL, "cut: vertex %zu not reached", v);
            goto fail;
        }
        if (parent[v] >= 0) state[parent[v]] = TREE;
    }

    /* ---- C: maximum spanning tree of the dual over the other interior edges ---- */
    size_t ncand = 0;
    cand = meshd_malloc_array(ne, sizeof *cand);
    cand_tmp = meshd_malloc_array(ne, sizeof *cand_tmp);
    count = meshd_malloc_array(6, sizeof *count);
    if (!cand || !cand_tmp || !count) goto nomem;
    for (size_t e = 0; e < ne; e++) {
        if (he->edge_faces[e] != 2 || state[e] != FREE) continue;
        double key = dist[ev[2 * e]] + dist[ev[2 * e + 1]] + len[e];
        uint64_t bits;
        memcpy(&bits, &key, sizeof bits);
        cand[ncand].key = ~bits;
        cand[ncand++].edge = (int32_t)e;
    }
    radix_sort(cand, cand_tmp, ncand, count);
    if ((st = tick(&c, ne)) != MESHD_OK) goto fail;
    int32_t *fuf = vuf;   /* nf entries needed; reallocate when faces outnumber vertices */
    if (nf > nv) {
        meshd_free(vuf);
        vuf = fuf = meshd_malloc_array(nf, sizeof *fuf);
        if (!fuf) goto nomem;
    }
    for (size_t f = 0; f < nf; f++) fuf[f] = (int32_t)f;
    size_t cotree = 0;
    for (size_t i = 0; i < ncand; i++) {
        int32_t e = cand[i].edge, h = edge_he[e];
        int32_t a = uf_find(fuf, h / 3), b = uf_find(fuf, he->twin[h] / 3);
        if (a != b) {
            uf_union(fuf, a, b);
            state[e] = COTREE;
            cotree++;
        }
        if ((st = tick(&c, 1)) != MESHD_OK) goto fail;
    }
    meshd_free(cand);
    meshd_free(cand_tmp);
    meshd_free(count);
    cand = cand_tmp = NULL;
    count = NULL;
    if (cotree + 1 != nf) {
        st = meshd_fail(run, MESHD_E_INTERNAL, "cut: the dual tree spans %zu of %zu faces",
                        cotree + 1, nf);
        goto fail;
    }

    /* ---- the cut graph, pruned of its dangling branches ---- */
    deg = meshd_calloc(nv, sizeof *deg);
    if (!deg) goto nomem;
    for (size_t e = 0; e < ne; e++) {
        if (state[e] == COTREE) continue;
        cut[e] = 1;
        deg[ev[2 * e]]++;
        deg[ev[2 * e + 1]]++;
    }
    /* a boundary vertex has two boundary edges, so cut degree 1 means interior */
    size_t qt = 0;
    for (size_t v = 0; v < nv; v++)
        if (deg[v] == 1) queue[qt++] = (int32_t)v;
    for (size_t qh = 0; qh < qt; qh++) {
        int32_t v = queue[qh];
        if (deg[v] != 1) continue;
        for (uint32_t i = vstart[v]; i < vstart[v + 1]; i++) {
            int32_t e = vedges[i];
            if (!cut[e]) continue;
            int32_t u = ev[2 * e] == v ? ev[2 * e + 1] : ev[2 * e];
            cut[e] = 0;
            deg[v]--;
            if (--deg[u] == 1) queue[qt++] = u;
            break;
        }
        if ((st = tick(&c, 1)) != MESHD_OK) goto fail;
    }
    size_t seam = 0;
    for (size_t e = 0; e < ne; e++) seam += cut[e] && he->edge_faces[e] == 2;

    /* ---- closed genus 0: cut along a long shortest path ---- */
    if (seam == 0 && boundary_vertices == 0) {
        /* dist still holds the distances from the root */
        size_t a = root, b;
        for (size_t v = 0; v < nv; v++)
            if (dist[v] > dist[a]) a = v;
        for (size_t v = 0; v < nv; v++) dist[v] = v == a ? 0 : DBL_MAX;
        if ((st = dijkstra(&gr, nv, dist, parent, item, pos, &c)) != MESHD_OK) goto fail;
        b = a;
        for (size_t v = 0; v < nv; v++)
            if (dist[v] > dist[b]) b = v;
        for (int32_t v = (int32_t)b; parent[v] >= 0;) {
            int32_t e = parent[v];
            cut[e] = 1;
            seam++;
            v = ev[2 * e] == v ? ev[2 * e + 1] : ev[2 * e];
        }
        if (seam == 1) {
            /* one edge cannot be opened (its two sides would join the same two vertices):
             * go on from b to another neighbour */
            for (uint32_t i = vstart[b]; i < vstart[b + 1]; i++) {
                if (cut[vedges[i]]) continue;
                cut[vedges[i]] = 1;
                seam++;
                break;
            }
        }
        if (seam < 2) {
            st = meshd_fail(run, MESHD_E_INTERNAL, "cut: no path of two edges on a sphere");
            goto fail;
        }
    }

    /* ---- wedges: corners joined across the uncut interior edges ---- */
    for (size_t h = 0; h < nh; h++) cuf[h] = (int32_t)h;
    for (size_t h = 0; h < nh; h++) {
        int32_t t = he->twin[h];
        if (t > (int32_t)h && !cut[he->edge[h]]) join_across(cuf, fv, h, (size_t)t);
        if ((st = tick(&c, 1)) != MESHD_OK) goto fail;
    }
    /* number the classes in one pass: a parent always has a smaller index than its child
     * (unions hang the larger root under the smaller, halving moves to a grandparent), so
     * going up, a corner's parent is final already; cuf[h] becomes -1 - its output vertex,
     * and a vertex's first class (its lowest corner) keeps the vertex's index */
    uint8_t *taken = onb;   /* reused: nv bytes */
    memset(taken, 0, nv);
    size_t nout = nv;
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
            cuf[h] = -1 - (int32_t)nout++;
        }
    }
    /* the seam edges appear twice: one more edge each, the two sides on different vertex
     * pairs; then the result is a disk */
    for (size_t h = 0; h < nh; h++) {
        int32_t t = he->twin[h];
        if (t < (int32_t)h || !cut[he->edge[h]]) continue;
        int32_t a1 = cuf[h], b1 = cuf[next_he(h)], a2 = cuf[t], b2 = cuf[next_he((size_t)t)];
        if ((a1 == a2 && b1 == b2) || (a1 == b2 && b1 == a2)) {
            st = meshd_fail(run, MESHD_E_INTERNAL, "cut: seam edge %ld-%ld not opened",
                            (long)fv[h], (long)fv[next_he(h)]);
            goto fail;
        }
    }
    if ((long)nout - (long)(ne + seam) + (long)nf != 1) {
        st = meshd_fail(run, MESHD_E_INTERNAL, "cut: result has Euler characteristic %ld",
                        (long)nout - (long)(ne + seam) + (long)nf);
        goto fail;
    }

    /* ---- the output mesh ---- */
    out = meshd_mesh_create(nout, nf, run);
    src = meshd_malloc_array(nout, sizeof *src);
    if (!out || !src) goto nomem;
    out->unreferenced_vertices = in->unreferenced_vertices;
    out->polygons_triangulated = in->polygons_triangulated;
    out->dropped_faces = in->dropped_faces;
    for (size_t v = 0; v < nv; v++) src[v] = (int32_t)v;
    for (size_t h = 0; h < nh; h++) {
        out->faces[h] = -1 - cuf[h];
        src[out->faces[h]] = fv[h];
    }
    for (size_t v = 0; v < nout; v++)
        memcpy(out->positions + 3 * v, P + 3 * (size_t)src[v], 3 * sizeof(double));
    if ((st = tick(&c, nh)) != MESHD_OK) goto fail;
    for (size_t i = 0; i < in->vertex_fields.count; i++) {
        const meshd_field *fd = &in->vertex_fields.items[i];
        double *d = meshd_mesh_add_field(out, false, fd->name, fd->dims, run);
        if (!d) goto nomem;
        for (size_t v = 0; v < nout; v++)
            memcpy(d + v * fd->dims, fd->data + (size_t)src[v] * fd->dims,
                   fd->dims * sizeof(double));
    }
    for (size_t i = 0; i < in->face_fields.count; i++) {
        const meshd_field *fd = &in->face_fields.items[i];
        double *d = meshd_mesh_add_field(out, true, fd->name, fd->dims, run);
        if (!d) goto nomem;
        memcpy(d, fd->data, nf * fd->dims * sizeof(double));
    }
    if ((st = tick(&c, c.total)) != MESHD_OK) goto fail;

    *source_vertex = src;
    src = NULL;
    if (seam_edges) *seam_edges = seam;
    goto done;

nomem:
    st = meshd_fail(run, MESHD_E_NOMEM, "cut: out of memory for %zu vertices, %zu faces", nv,
                    nf);
fail:
    (void)st;
    meshd_mesh_free(out);
    out = NULL;
done:
    if (run) {   /* back to the caller's stage, without reporting progress backwards */
        run->stage = stage;
        run->stage_lo = lo;
        run->stage_hi = hi;
    }
    meshd_halfedge_free(he);
    meshd_free(src);
    meshd_free(cuf);
    meshd_free(vuf);
    meshd_free(wedge);
    meshd_free(edge_he);
    meshd_free(parent);
    meshd_free(item);
    meshd_free(pos);
    meshd_free(vedges);
    meshd_free(vnbr);
    meshd_free(queue);
    meshd_free(vstart);
    meshd_free(deg);
    meshd_free(state);
    meshd_free(cut);
    meshd_free(onb);
    meshd_free(ori);
    meshd_free(len);
    meshd_free(dist);
    meshd_free(cand);
    meshd_free(cand_tmp);
    meshd_free(count);
    return out;
}
