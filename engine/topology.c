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
    meshd_run_ticks ticks;   /* progress over the passes after the half-edge build */
} ctx;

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

/* The state of one computation: the facts being filled, the connectivity, and every
 * temporary, all freed by work_free. */
typedef struct work {
    ctx c;                      /* mesh, half-edges, progress */
    meshd_topology *t;
    uint32_t *vdeg;             /* per vertex: faces around it */
    int32_t *vface;             /* per vertex: one of its faces */
    uint8_t *flag;              /* per vertex: non-manifold */
    int32_t *comp;              /* per vertex: its component, -1 in no face */
    uint8_t *rank;              /* union-find */
    int32_t *lab;
    long *cv, *ce, *cf, *cb;    /* per component: vertices, edges, faces, boundary loops */
    uint8_t *ori;               /* per face: orientation flag (2: not reached) */
    int32_t *queue;
    uint32_t *bstart, *bcur;    /* boundary half-edges per vertex (CSR) */
    int32_t *bhe;
    uint8_t *used;              /* per edge: walked */
} work;

static void work_free(work *w)
{
    meshd_halfedge_free((meshd_halfedge *)w->c.he);
    meshd_topology_free(w->t);
    meshd_free(w->vdeg), meshd_free(w->vface), meshd_free(w->flag);
    meshd_free(w->comp), meshd_free(w->rank), meshd_free(w->lab);
    meshd_free(w->cv), meshd_free(w->ce), meshd_free(w->cf), meshd_free(w->cb);
    meshd_free(w->ori), meshd_free(w->queue);
    meshd_free(w->bstart), meshd_free(w->bcur), meshd_free(w->bhe), meshd_free(w->used);
}

static meshd_status nomem(const work *w)
{
    return meshd_fail(w->c.run, MESHD_E_NOMEM, "topology: out of memory for %zu vertices, %zu faces",
                      w->c.m->vertex_count, w->c.m->face_count);
}

/* Faces per vertex, and one face of each. */
static meshd_status count_vertex_faces(work *w)
{
    const meshd_mesh *m = w->c.m;
    size_t nv = m->vertex_count, nh = 3 * m->face_count;
    w->vdeg = meshd_calloc(nv ? nv : 1, sizeof *w->vdeg);
    w->vface = meshd_malloc_array(nv, sizeof *w->vface);
    if (!w->vdeg || !w->vface) return nomem(w);
    for (size_t h = 0; h < nh; h++)
        if (w->vdeg[m->faces[h]]++ == 0) w->vface[m->faces[h]] = (int32_t)(h / 3);
    return meshd_run_tick(&w->c.ticks, nh);
}

/* Non-manifold edges, then vertices: on such an edge, or more than one fan. */
static meshd_status find_nonmanifold(work *w)
{
    const meshd_halfedge *he = w->c.he;
    size_t nv = w->c.m->vertex_count;
    meshd_topology *t = w->t;
    meshd_status st;
    if (!(w->flag = meshd_calloc(nv ? nv : 1, 1))) return nomem(w);
    for (size_t e = 0; e < he->edge_count; e++) {
        if (he->edge_faces[e] > 2) {
            t->nonmanifold_edges++;
            w->flag[he->edge_vertices[2 * e]] = 1;
            w->flag[he->edge_vertices[2 * e + 1]] = 1;
        }
    }
    if ((st = meshd_run_tick(&w->c.ticks, he->edge_count))) return st;
    for (size_t v = 0; v < nv; v++) {
        if (w->vdeg[v] && !w->flag[v] && fan_size(&w->c, (int32_t)v, (size_t)w->vface[v], w->vdeg[v]) < w->vdeg[v])
            w->flag[v] = 1;
        t->nonmanifold_vertices += w->flag[v];
        if ((st = meshd_run_tick(&w->c.ticks, 1))) return st;
    }
    return MESHD_OK;
}

static meshd_status count_degenerate(work *w)
{
    const meshd_mesh *m = w->c.m;
    const int32_t *fv = m->faces;
    const double *p = m->positions;
    for (size_t f = 0; f < m->face_count; f++) {
        if (degenerate(p + 3 * (size_t)fv[3 * f], p + 3 * (size_t)fv[3 * f + 1], p + 3 * (size_t)fv[3 * f + 2]))
            w->t->degenerate_faces++;
        meshd_status st = meshd_run_tick(&w->c.ticks, 1);
        if (st) return st;
    }
    return MESHD_OK;
}

/* Components: union-find over the vertices of each face, labelled by first face; then the
 * vertices, edges and faces of each. */
static meshd_status label_components(work *w)
{
    const meshd_mesh *m = w->c.m;
    const int32_t *fv = m->faces;
    size_t nv = m->vertex_count, nf = m->face_count;
    meshd_topology *t = w->t;
    int32_t *comp = w->comp = meshd_malloc_array(nv, sizeof *w->comp);
    w->rank = meshd_calloc(nv ? nv : 1, 1);
    int32_t *lab = w->lab = meshd_malloc_array(nv, sizeof *w->lab);
    if (!comp || !w->rank || !lab) return nomem(w);
    meshd_status st;
    for (size_t v = 0; v < nv; v++) {
        comp[v] = (int32_t)v;
        lab[v] = -1;
    }
    for (size_t f = 0; f < nf; f++) {
        unite(comp, w->rank, fv[3 * f], fv[3 * f + 1]);
        unite(comp, w->rank, fv[3 * f], fv[3 * f + 2]);
        if ((st = meshd_run_tick(&w->c.ticks, 1))) return st;
    }
    for (size_t v = 0; v < nv; v++) comp[v] = find(comp, (int32_t)v);   /* all roots now */
    for (size_t f = 0; f < nf; f++) {
        int32_t r = comp[fv[3 * f]];
        if (lab[r] < 0) lab[r] = (int32_t)t->components++;
    }
    for (size_t v = 0; v < nv; v++) comp[v] = w->vdeg[v] ? lab[comp[v]] : -1;
    if ((st = meshd_run_tick(&w->c.ticks, 2 * nv + nf))) return st;

    size_t nc = t->components ? t->components : 1;
    w->cv = meshd_calloc(nc, sizeof *w->cv);
    w->ce = meshd_calloc(nc, sizeof *w->ce);
    w->cf = meshd_calloc(nc, sizeof *w->cf);
    w->cb = meshd_calloc(nc, sizeof *w->cb);
    if (!w->cv || !w->ce || !w->cf || !w->cb) return nomem(w);
    for (size_t v = 0; v < nv; v++)
        if (comp[v] >= 0) w->cv[comp[v]]++;
    for (size_t e = 0; e < w->c.he->edge_count; e++) w->ce[comp[w->c.he->edge_vertices[2 * e]]]++;
    for (size_t f = 0; f < nf; f++) w->cf[comp[fv[3 * f]]]++;
    return MESHD_OK;
}

/* Orientability: BFS over faces through two-face edges; a twin running the same way as its
 * half-edge means the two faces must have opposite orientation flags. */
static meshd_status check_orientation(work *w)
{
    const int32_t *fv = w->c.m->faces;
    const meshd_halfedge *he = w->c.he;
    size_t nf = w->c.m->face_count;
    meshd_topology *t = w->t;
    uint8_t *ori = w->ori = meshd_malloc_array(nf, 1);
    int32_t *queue = w->queue = meshd_malloc_array(nf, sizeof *w->queue);
    if (!ori || !queue) return nomem(w);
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
            meshd_status st = meshd_run_tick(&w->c.ticks, 1);
            if (st) return st;
        }
    }
    return MESHD_OK;
}

/* Boundary half-edges per vertex (CSR), in half-edge order = edge id order. */
static meshd_status index_boundary(work *w, size_t nb)
{
    const int32_t *fv = w->c.m->faces;
    const meshd_halfedge *he = w->c.he;
    size_t nv = w->c.m->vertex_count, nh = 3 * w->c.m->face_count;
    meshd_topology *t = w->t;
    t->loop_start = meshd_malloc_array(nb + 1, sizeof *t->loop_start);
    t->loop_vertices = meshd_malloc_array(2 * nb, sizeof *t->loop_vertices);
    w->bstart = meshd_calloc(nv + 1, sizeof *w->bstart);
    w->bcur = meshd_malloc_array(nv + 1, sizeof *w->bcur);
    w->bhe = meshd_malloc_array(2 * nb, sizeof *w->bhe);
    w->used = meshd_calloc(he->edge_count ? he->edge_count : 1, 1);
    if (!t->loop_start || !t->loop_vertices || !w->bstart || !w->bcur || !w->bhe || !w->used)
        return nomem(w);
    for (size_t h = 0; h < nh; h++) {
        if (he->edge_faces[he->edge[h]] != 1) continue;
        w->bstart[fv[h] + 1]++;
        w->bstart[fv[next_he(h)] + 1]++;
    }
    for (size_t v = 0; v < nv; v++) w->bstart[v + 1] += w->bstart[v];
    memcpy(w->bcur, w->bstart, (nv + 1) * sizeof *w->bcur);
    for (size_t h = 0; h < nh; h++) {
        if (he->edge_faces[he->edge[h]] != 1) continue;
        w->bhe[w->bcur[fv[h]]++] = (int32_t)h;
        w->bhe[w->bcur[fv[next_he(h)]]++] = (int32_t)h;
    }
    memcpy(w->bcur, w->bstart, (nv + 1) * sizeof *w->bcur);   /* now: first maybe-unused entry */
    return meshd_run_tick(&w->c.ticks, nh);
}

/* The boundary loop through boundary half-edge hs, appended to the loop vertices. */
static void walk_loop(work *w, size_t hs, size_t *nlv)
{
    const int32_t *fv = w->c.m->faces;
    const meshd_halfedge *he = w->c.he;
    int32_t *lv = w->t->loop_vertices;
    uint8_t *used = w->used;
    const size_t s0 = *nlv;
    const int32_t a = fv[hs];
    int32_t v = fv[next_he(hs)];
    size_t prev = hs;
    bool closed = false;
    size_t fwd_len = 0;
    used[he->edge[hs]] = 1;
    lv[(*nlv)++] = a;
    /* forward, then (only if the walk got stuck) backward from a */
    for (int dir = 0; dir < 2 && !closed; dir++) {
        if (dir == 1) {
            prev = hs;
            v = a;
        }
        for (;;) {
            long r = turn(&w->c, prev, v, w->vdeg[v]);
            if (dir == 0 && v == a && (r < 0 || used[he->edge[r]])) {
                closed = true;
                break;
            }
            if (dir == 0) lv[(*nlv)++] = v;
            long nx = r >= 0 && !used[he->edge[r]] ? r : -1;
            if (nx < 0) {
                while (w->bcur[v] < w->bstart[v + 1] && used[he->edge[w->bhe[w->bcur[v]]]]) w->bcur[v]++;
                if (w->bcur[v] < w->bstart[v + 1]) nx = w->bhe[w->bcur[v]];
            }
            if (nx < 0) break;
            used[he->edge[nx]] = 1;
            v = fv[nx] == v ? fv[next_he((size_t)nx)] : fv[nx];
            prev = (size_t)nx;
            if (dir == 1) lv[(*nlv)++] = v;
        }
        if (dir == 0) fwd_len = *nlv - s0;
    }
    if (!closed) {   /* [a .. end][backward from a] -> [backward reversed][a .. end] */
        reverse(lv + s0, *nlv - s0);
        reverse(lv + *nlv - fwd_len, fwd_len);
    }
}

/* Boundary loops, counted per component too. */
static meshd_status walk_boundary(work *w)
{
    const int32_t *fv = w->c.m->faces;
    const meshd_halfedge *he = w->c.he;
    size_t nh = 3 * w->c.m->face_count, nb = 0;
    meshd_topology *t = w->t;
    meshd_status st;
    for (size_t e = 0; e < he->edge_count; e++) nb += he->edge_faces[e] == 1;
    if ((st = index_boundary(w, nb))) return st;
    size_t nlv = 0, nloops = 0;
    t->loop_start[0] = 0;
    for (size_t hs = 0; hs < nh; hs++) {
        if ((st = meshd_run_tick(&w->c.ticks, 1))) return st;
        if (he->edge_faces[he->edge[hs]] != 1 || w->used[he->edge[hs]]) continue;
        walk_loop(w, hs, &nlv);
        t->loop_start[++nloops] = nlv;
        w->cb[w->comp[fv[hs]]]++;
    }
    t->boundary_loops = nloops;
    /* give back the unused tails; a failed shrink keeps the larger, still valid block */
    size_t *ls = meshd_realloc(t->loop_start, (nloops + 1) * sizeof *ls);
    if (ls) t->loop_start = ls;
    int32_t *lvs = meshd_realloc(t->loop_vertices, (nlv ? nlv : 1) * sizeof *lvs);
    if (lvs) t->loop_vertices = lvs;
    return MESHD_OK;
}

/* Genus: the sum over components of (2 - chi_i - b_i) / 2, manifold and orientable only. */
static void count_genus(work *w)
{
    meshd_topology *t = w->t;
    t->genus_defined = t->nonmanifold_edges == 0 && t->nonmanifold_vertices == 0 && t->orientable;
    if (!t->genus_defined) return;
    for (size_t i = 0; i < t->components; i++)
        t->genus += (2 - (w->cv[i] - w->ce[i] + w->cf[i]) - w->cb[i]) / 2;
}

meshd_status meshd_topology_compute(const meshd_mesh *m, meshd_topology **out, meshd_run *run)
{
    const size_t nv = m->vertex_count, nf = m->face_count, nh = 3 * nf;
    work w = {.c = {.m = m, .run = run}};
    meshd_status st = MESHD_OK;
    /* the half-edge build takes the first half of the caller's stage, the passes the rest */
    meshd_run_scope scope = meshd_run_enter(run);
    if (!(w.t = meshd_calloc(1, sizeof *w.t))) {
        st = nomem(&w);
        goto done;
    }
    w.t->vertices = nv;
    w.t->faces = nf;
    meshd_mesh_bbox(m, w.t->bbox_min, w.t->bbox_max);
    meshd_halfedge *he = NULL;
    meshd_run_substage(&scope, scope.stage, 0, 0.5);
    if ((st = meshd_halfedge_build(m, &he, run))) goto done;
    meshd_run_substage(&scope, scope.stage, 0.5, 1);
    w.c.he = he;
    w.c.ticks = (meshd_run_ticks){run, 0, 3 * nh + he->edge_count + 3 * nv + 4 * nf};
    w.t->edges = he->edge_count;
    w.t->euler_characteristic = (long)nv - (long)he->edge_count + (long)nf;
    if ((st = count_vertex_faces(&w)) || (st = find_nonmanifold(&w)) || (st = count_degenerate(&w)) ||
        (st = label_components(&w)) || (st = check_orientation(&w)) || (st = walk_boundary(&w)))
        goto done;
    count_genus(&w);
    if ((st = meshd_run_tick(&w.c.ticks, w.c.ticks.total))) goto done;
    *out = w.t;
    w.t = NULL;
done:
    meshd_run_leave(&scope);
    work_free(&w);
    return st;
}
