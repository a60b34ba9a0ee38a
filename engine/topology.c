/* topology: the facts of a mesh, in O(V + F) over the half-edge connectivity.
 *
 * The definitions (what counts as a loop, a fan, a component) are in topology.h.
 * Passes: per-vertex face counts; non-manifold edges, then a fan walk per vertex;
 * degenerate faces; union-find over the vertices of each face for components, with
 * per-component V, E, F and loop counts for the genus; a BFS over faces through twins
 * for orientability; and the boundary walk over a per-vertex list of boundary half-edges.
 * Every temporary is freed on the one cleanup path. */
#include "topology.h"

#include <math.h>
#include <string.h>

#include "alloc.h"
#include "halfedge.h"

typedef struct ctx {
    const meshd_mesh *m;
    const meshd_halfedge *he;
    meshd_run *run;
    size_t done, total;   /* progress over the passes after the half-edge build */
} ctx;

static meshd_status tick(ctx *c, size_t n)
{
    c->done += n;
    if (c->done > c->total) c->done = c->total;
    return meshd_run_poll(c->run, c->done, c->total);
}

static inline size_t next_he(size_t h) { return h - h % 3 + (h % 3 + 1) % 3; }

/* The other half-edge of h's face that touches v (v must be a corner of that face). */
static size_t other_at(const int32_t *fv, size_t h, int32_t v)
{
    size_t f3 = h - h % 3;
    size_t k = fv[f3] == v ? 0 : fv[f3 + 1] == v ? 1 : 2;
    size_t out = f3 + k, in = f3 + (k + 2) % 3;
    return h == out ? in : out;
}

/* Faces reached from face f0 around v through two-face edges (v on no non-manifold edge). */
static size_t fan_size(const ctx *c, int32_t v, size_t f0, size_t deg)
{
    const int32_t *fv = c->m->faces, *twin = c->he->twin;
    size_t f3 = 3 * f0;
    size_t h_out = f3 + (fv[f3] == v ? 0 : fv[f3 + 1] == v ? 1 : 2);
    size_t count = 1;
    for (int dir = 0; dir < 2; dir++) {
        size_t h = dir == 0 ? h_out : other_at(fv, h_out, v);
        for (;;) {
            int32_t t = twin[h];
            if (t < 0) break;                              /* boundary: try the other way */
            if ((size_t)t / 3 == f0) return count;         /* closed fan */
            if (++count > deg) return count;               /* cannot happen; stay finite */
            h = other_at(fv, (size_t)t, v);
        }
    }
    return count;
}

/* From boundary half-edge h at v, turn around v (through two-face edges) to the next
 * boundary half-edge of the same fan; -1 when the turn meets a non-manifold edge. */
static long turn(const ctx *c, size_t h, int32_t v, size_t deg)
{
    const int32_t *fv = c->m->faces;
    for (size_t steps = 0; steps <= deg; steps++) {
        h = other_at(fv, h, v);
        uint32_t n = c->he->edge_faces[c->he->edge[h]];
        if (n == 1) return (long)h;
        if (n != 2) return -1;
        h = (size_t)c->he->twin[h];
    }
    return -1;
}

static void reverse(int32_t *a, size_t n)
{
    for (size_t i = 0; i < n / 2; i++) {
        int32_t x = a[i];
        a[i] = a[n - 1 - i];
        a[n - 1 - i] = x;
    }
}

static int32_t find(int32_t *parent, int32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

static void unite(int32_t *parent, uint8_t *rank, int32_t a, int32_t b)
{
    a = find(parent, a);
    b = find(parent, b);
    if (a == b) return;
    if (rank[a] < rank[b]) {
        int32_t x = a;
        a = b;
        b = x;
    }
    parent[b] = a;
    if (rank[a] == rank[b]) rank[a]++;
}

/* |cross| <= 1e-14 * (longest edge)^2, the cross product taken at the corner opposite the
 * longest edge (its two edges are the shortest, which keeps rounding smallest). */
static bool degenerate(const double *p0, const double *p1, const double *p2)
{
    const double *q[3] = {p0, p1, p2};
    double l2[3];
    for (int k = 0; k < 3; k++) {   /* l2[k]: squared length of the edge opposite corner k */
        const double *a = q[(k + 1) % 3], *b = q[(k + 2) % 3];
        double dx = b[0] - a[0], dy = b[1] - a[1], dz = b[2] - a[2];
        l2[k] = dx * dx + dy * dy + dz * dz;
    }
    int k = l2[0] >= l2[1] ? (l2[0] >= l2[2] ? 0 : 2) : (l2[1] >= l2[2] ? 1 : 2);
    const double *o = q[k], *a = q[(k + 1) % 3], *b = q[(k + 2) % 3];
    double u[3] = {a[0] - o[0], a[1] - o[1], a[2] - o[2]};
    double w[3] = {b[0] - o[0], b[1] - o[1], b[2] - o[2]};
    double cx = u[1] * w[2] - u[2] * w[1];
    double cy = u[2] * w[0] - u[0] * w[2];
    double cz = u[0] * w[1] - u[1] * w[0];
    double cross = sqrt(cx * cx + cy * cy + cz * cz);
    return cross == 0.0 || cross <= 1e-14 * l2[k];
}

void meshd_topology_free(meshd_topology *t)
{
    if (!t) return;
    meshd_free(t->loop_start);
    meshd_free(t->loop_vertices);
    meshd_free(t);
}

meshd_topology *meshd_topology_compute(const meshd_mesh *m, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    const size_t nv = m->vertex_count, nf = m->face_count, nh = 3 * nf;
    const int32_t *fv = m->faces;
    meshd_halfedge *he = NULL;
    uint32_t *vdeg = NULL, *bstart = NULL, *bcur = NULL;
    int32_t *vface = NULL, *comp = NULL, *lab = NULL, *queue = NULL, *bhe = NULL;
    uint8_t *flag = NULL, *rank = NULL, *ori = NULL, *used = NULL;
    long *cv = NULL, *ce = NULL, *cf = NULL, *cb = NULL;

    /* the half-edge build takes the first half of the caller's stage, the rest the second */
    double lo = run ? run->stage_lo : 0, hi = run ? run->stage_hi : 1, mid = lo + 0.5 * (hi - lo);
    const char *stage = run ? run->stage : "";

    meshd_topology *t = meshd_calloc(1, sizeof *t);
    if (!t) goto nomem;
    t->vertices = nv;
    t->faces = nf;
    meshd_mesh_bbox(m, t->bbox_min, t->bbox_max);

    meshd_run_stage(run, stage, lo, mid);
    he = meshd_halfedge_build(m, run);
    if (!he) goto fail;
    meshd_run_stage(run, stage, mid, hi);
    const size_t ne = he->edge_count;
    t->edges = ne;
    t->euler_characteristic = (long)nv - (long)ne + (long)nf;
    ctx c = {m, he, run, 0, 3 * nh + ne + 3 * nv + 4 * nf};

    vdeg = meshd_calloc(nv ? nv : 1, sizeof *vdeg);
    vface = meshd_malloc_array(nv, sizeof *vface);
    flag = meshd_calloc(nv ? nv : 1, 1);
    if (!vdeg || !vface || !flag) goto nomem;

    for (size_t h = 0; h < nh; h++)
        if (vdeg[fv[h]]++ == 0) vface[fv[h]] = (int32_t)(h / 3);
    if ((st = tick(&c, nh)) != MESHD_OK) goto fail;

    /* non-manifold edges, then vertices: on such an edge, or more than one fan */
    for (size_t e = 0; e < ne; e++) {
        if (he->edge_faces[e] > 2) {
            t->nonmanifold_edges++;
            flag[he->edge_vertices[2 * e]] = 1;
            flag[he->edge_vertices[2 * e + 1]] = 1;
        }
    }
    if ((st = tick(&c, ne)) != MESHD_OK) goto fail;
    for (size_t v = 0; v < nv; v++) {
        if (vdeg[v] && !flag[v] && fan_size(&c, (int32_t)v, (size_t)vface[v], vdeg[v]) < vdeg[v])
            flag[v] = 1;
        t->nonmanifold_vertices += flag[v];
        if ((st = tick(&c, 1)) != MESHD_OK) goto fail;
    }
    meshd_free(flag);
    flag = NULL;

    const double *p = m->positions;
    for (size_t f = 0; f < nf; f++) {
        if (degenerate(p + 3 * (size_t)fv[3 * f], p + 3 * (size_t)fv[3 * f + 1],
                       p + 3 * (size_t)fv[3 * f + 2]))
            t->degenerate_faces++;
        if ((st = tick(&c, 1)) != MESHD_OK) goto fail;
    }

    /* components: union-find over the vertices of each face, labelled by first face */
    comp = meshd_malloc_array(nv, sizeof *comp);
    rank = meshd_calloc(nv ? nv : 1, 1);
    lab = meshd_malloc_array(nv, sizeof *lab);
    if (!comp || !rank || !lab) goto nomem;
    for (size_t v = 0; v < nv; v++) {
        comp[v] = (int32_t)v;
        lab[v] = -1;
    }
    for (size_t f = 0; f < nf; f++) {
        unite(comp, rank, fv[3 * f], fv[3 * f + 1]);
        unite(comp, rank, fv[3 * f], fv[3 * f + 2]);
        if ((st = tick(&c, 1)) != MESHD_OK) goto fail;
    }
    meshd_free(rank);
    rank = NULL;
    for (size_t v = 0; v < nv; v++) comp[v] = find(comp, (int32_t)v);   /* all roots now */
    for (size_t f = 0; f < nf; f++) {
        int32_t r = comp[fv[3 * f]];
        if (lab[r] < 0) lab[r] = (int32_t)t->components++;
    }
    for (size_t v = 0; v < nv; v++) comp[v] = vdeg[v] ? lab[comp[v]] : -1;
    meshd_free(lab);
    lab = NULL;
    if ((st = tick(&c, 2 * nv + nf)) != MESHD_OK) goto fail;

    const size_t nc = t->components;
    cv = meshd_calloc(nc ? nc : 1, sizeof *cv);
    ce = meshd_calloc(nc ? nc : 1, sizeof *ce);
    cf = meshd_calloc(nc ? nc : 1, sizeof *cf);
    cb = meshd_calloc(nc ? nc : 1, sizeof *cb);
    if (!cv || !ce || !cf || !cb) goto nomem;
    for (size_t v = 0; v < nv; v++)
        if (comp[v] >= 0) cv[comp[v]]++;
    for (size_t e = 0; e < ne; e++) ce[comp[he->edge_vertices[2 * e]]]++;
    for (size_t f = 0; f < nf; f++) cf[comp[fv[3 * f]]]++;

    /* orientability: BFS over faces through two-face edges; a twin running the same way
     * as its half-edge means the two faces must have opposite orientation flags */
    ori = meshd_malloc_array(nf, 1);
    queue = meshd_malloc_array(nf, sizeof *queue);
    if (!ori || !queue) goto nomem;
    memset(ori, 2, nf);
    t->orientable = true;
    for (size_t s = 0; s < nf; s++) {
        if (ori[s] != 2) continue;
        size_t qh = 0, qt = 0;
        ori[s] = 0;
        queue[qt++] = (int32_t)s;
        while (qh < qt) {
            size_t g = (size_t)queue[qh++];
            for (size_t h = 3 * g; h < 3 * g + 3; h++) {
                int32_t tw = he->twin[h];
                if (tw < 0) continue;
                size_t n = (size_t)tw / 3;
                if (fv[tw] == fv[h] && (size_t)tw > h) t->misoriented_edges++;
                uint8_t want = fv[tw] == fv[h] ? (uint8_t)(1 - ori[g]) : ori[g];
                if (ori[n] == 2) {
                    ori[n] = want;
                    queue[qt++] = (int32_t)n;
                } else if (ori[n] != want) {
                    t->orientable = false;
                }
            }
            if ((st = tick(&c, 1)) != MESHD_OK) goto fail;
        }
    }
    meshd_free(ori);
    ori = NULL;
    meshd_free(queue);
    queue = NULL;

    /* boundary loops */
    size_t nb = 0;
    for (size_t e = 0; e < ne; e++) nb += he->edge_faces[e] == 1;
    t->loop_start = meshd_malloc_array(nb + 1, sizeof *t->loop_start);
    t->loop_vertices = meshd_malloc_array(2 * nb, sizeof *t->loop_vertices);
    bstart = meshd_calloc(nv + 1, sizeof *bstart);
    bcur = meshd_malloc_array(nv + 1, sizeof *bcur);
    bhe = meshd_malloc_array(2 * nb, sizeof *bhe);
    used = meshd_calloc(ne ? ne : 1, 1);
    if (!t->loop_start || !t->loop_vertices || !bstart || !bcur || !bhe || !used) goto nomem;

    /* boundary half-edges per vertex (CSR), in half-edge order = edge id order */
    for (size_t h = 0; h < nh; h++) {
        if (he->edge_faces[he->edge[h]] != 1) continue;
        bstart[fv[h] + 1]++;
        bstart[fv[next_he(h)] + 1]++;
    }
    for (size_t v = 0; v < nv; v++) bstart[v + 1] += bstart[v];
    memcpy(bcur, bstart, (nv + 1) * sizeof *bcur);
    for (size_t h = 0; h < nh; h++) {
        if (he->edge_faces[he->edge[h]] != 1) continue;
        bhe[bcur[fv[h]]++] = (int32_t)h;
        bhe[bcur[fv[next_he(h)]]++] = (int32_t)h;
    }
    memcpy(bcur, bstart, (nv + 1) * sizeof *bcur);   /* now: first maybe-unused entry */
    if ((st = tick(&c, nh)) != MESHD_OK) goto fail;

    int32_t *lv = t->loop_vertices;
    size_t nlv = 0, nloops = 0;
    t->loop_start[0] = 0;
    for (size_t hs = 0; hs < nh; hs++) {
        if ((st = tick(&c, 1)) != MESHD_OK) goto fail;
        if (he->edge_faces[he->edge[hs]] != 1 || used[he->edge[hs]]) continue;
        const size_t s0 = nlv;
        const int32_t a = fv[hs];
        int32_t v = fv[next_he(hs)];
        size_t prev = hs;
        bool closed = false;
        size_t fwd_len = 0;
        used[he->edge[hs]] = 1;
        lv[nlv++] = a;
        /* forward, then (only if the walk got stuck) backward from a */
        for (int dir = 0; dir < 2 && !closed; dir++) {
            if (dir == 1) {
                prev = hs;
                v = a;
            }
            for (;;) {
                long r = turn(&c, prev, v, vdeg[v]);
                if (dir == 0 && v == a && (r < 0 || used[he->edge[r]])) {
                    closed = true;
                    break;
                }
                if (dir == 0) lv[nlv++] = v;
                long nx = r >= 0 && !used[he->edge[r]] ? r : -1;
                if (nx < 0) {
                    while (bcur[v] < bstart[v + 1] && used[he->edge[bhe[bcur[v]]]]) bcur[v]++;
                    if (bcur[v] < bstart[v + 1]) nx = bhe[bcur[v]];
                }
                if (nx < 0) break;
                used[he->edge[nx]] = 1;
                v = fv[nx] == v ? fv[next_he((size_t)nx)] : fv[nx];
                prev = (size_t)nx;
                if (dir == 1) lv[nlv++] = v;
            }
            if (dir == 0) fwd_len = nlv - s0;
        }
        if (!closed) {   /* [a .. end][backward from a] -> [backward reversed][a .. end] */
            reverse(lv + s0, nlv - s0);
            reverse(lv + nlv - fwd_len, fwd_len);
        }
        t->loop_start[++nloops] = nlv;
        cb[comp[a]]++;
    }
    t->boundary_loops = nloops;

    /* genus: sum over components of (2 - chi_i - b_i) / 2, manifold and orientable only */
    t->genus_defined = t->nonmanifold_edges == 0 && t->nonmanifold_vertices == 0 && t->orientable;
    if (t->genus_defined) {
        for (size_t i = 0; i < nc; i++) t->genus += (2 - (cv[i] - ce[i] + cf[i]) - cb[i]) / 2;
    }

    if ((st = tick(&c, c.total)) != MESHD_OK) goto fail;

    /* give back the unused tails; a failed shrink keeps the larger, still valid block */
    size_t *ls = meshd_realloc(t->loop_start, (nloops + 1) * sizeof *ls);
    if (ls) t->loop_start = ls;
    int32_t *lvs = meshd_realloc(t->loop_vertices, (nlv ? nlv : 1) * sizeof *lvs);
    if (lvs) t->loop_vertices = lvs;
    goto done;

nomem:
    st = meshd_fail(run, MESHD_E_NOMEM, "topology: out of memory for %zu vertices, %zu faces",
                    nv, nf);
fail:
    meshd_topology_free(t);
    t = NULL;
done:
    if (run) {   /* back to the caller's stage, without reporting progress backwards */
        run->stage = stage;
        run->stage_lo = lo;
        run->stage_hi = hi;
    }
    meshd_halfedge_free(he);
    meshd_free(vdeg);
    meshd_free(vface);
    meshd_free(flag);
    meshd_free(comp);
    meshd_free(lab);
    meshd_free(rank);
    meshd_free(ori);
    meshd_free(queue);
    meshd_free(bstart);
    meshd_free(bcur);
    meshd_free(bhe);
    meshd_free(used);
    meshd_free(cv);
    meshd_free(ce);
    meshd_free(cf);
    meshd_free(cb);
    return t;
}
