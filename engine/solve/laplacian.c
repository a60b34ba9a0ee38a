#include "solve/laplacian.h"

#include <string.h>

#include "alloc.h"
#include "halfedge.h"
#include "vec3.h"

void meshd_vertex_geometry(const meshd_mesh *m, double *normal, double *area,
                           double *angle_sum, double *laplace)
{
    size_t nv = m->vertex_count;
    if (normal) memset(normal, 0, 3 * nv * sizeof(double));
    if (area) memset(area, 0, nv * sizeof(double));
    if (angle_sum) memset(angle_sum, 0, nv * sizeof(double));
    if (laplace) memset(laplace, 0, 3 * nv * sizeof(double));
    const double *x = m->positions;
    bool need_angles = normal || angle_sum; /* atan2 is most of the cost of a face */

    for (size_t f = 0; f < m->face_count; f++) {
        const int32_t *t = m->faces + 3 * f;
        const double *p[3] = {x + 3 * t[0], x + 3 * t[1], x + 3 * t[2]};
        /* e[k]: the side opposite corner k, from corner k+1 to corner k+2 */
        double e[3][3], l2[3];
        for (int k = 0; k < 3; k++) {
            meshd_sub3(e[k], p[(k + 2) % 3], p[(k + 1) % 3]);
            l2[k] = meshd_dot3(e[k], e[k]);
        }
        double n[3];
        meshd_cross3(n, e[1], e[2]); /* (p1 - p0) x (p2 - p0): twice the area vector */
        double dbl_area = sqrt(meshd_dot3(n, n));
        double cot[3], angle[3] = {0, 0, 0}, a2 = dbl_area * dbl_area;
        for (int k = 0; k < 3; k++) {
            /* corner k between sides to k+1 (= e[k+2]) and to k+2 (= -e[k+1]) */
            double d = -meshd_dot3(e[(k + 2) % 3], e[(k + 1) % 3]);
            /* guarded cot: 0 when |cross| <= 1e-15 |u||v| (compared squared: no sqrt) */
            cot[k] = a2 > 1e-30 * l2[(k + 2) % 3] * l2[(k + 1) % 3] ? d / dbl_area : 0.0;
            if (k < 2 && need_angles) angle[k] = atan2(dbl_area, d);
        }
        /* the angles of a triangle sum to pi: one atan2 fewer per face */
        if (need_angles) angle[2] = fmax(M_PI - angle[0] - angle[1], 0.0);
        if (area) {
            double A = 0.5 * dbl_area;
            int obtuse = -1;
            for (int k = 0; k < 3; k++)
                if (l2[k] > l2[(k + 1) % 3] + l2[(k + 2) % 3]) obtuse = k;
            for (int k = 0; k < 3; k++) {
                double a;
                if (obtuse < 0) /* Voronoi: the sides at corner k weighted by the opposite cots */
                    a = 0.125 * (l2[(k + 1) % 3] * cot[(k + 1) % 3] + l2[(k + 2) % 3] * cot[(k + 2) % 3]);
                else
                    a = obtuse == k ? 0.5 * A : 0.25 * A;
                area[t[k]] += a;
            }
        }
        for (int k = 0; k < 3; k++) {
            if (angle_sum) angle_sum[t[k]] += angle[k];
            if (normal && dbl_area > 0) {
                double w = angle[k] / dbl_area;
                for (int c = 0; c < 3; c++) normal[3 * t[k] + c] += w * n[c];
            }
            if (laplace) {
                /* side opposite k joins i = k+1 and j = k+2 with weight cot[k] / 2 */
                int32_t i = t[(k + 1) % 3], j = t[(k + 2) % 3];
                double w = 0.5 * cot[k];
                for (int c = 0; c < 3; c++) {
                    laplace[3 * i + c] += w * e[k][c];
                    laplace[3 * j + c] -= w * e[k][c];
                }
            }
        }
    }
    if (!normal) return;
    for (size_t v = 0; v < nv; v++) {
        double *nv3 = normal + 3 * v;
        double len = sqrt(meshd_dot3(nv3, nv3));
        if (len > 0 && isfinite(len)) {
            nv3[0] /= len, nv3[1] /= len, nv3[2] /= len;
        } else {
            nv3[0] = 0, nv3[1] = 0, nv3[2] = 1;
        }
    }
}


/* Area of a triangle from its side lengths (Kahan's stable Heron); 0 when they do not
 * make a triangle. */
double meshd_area_of_sides(double a, double b, double c)
{
    double t;
    if (a < b) t = a, a = b, b = t;
    if (a < c) t = a, a = c, c = t;
    if (b < c) t = b, b = c, c = t;
    double q = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
    return q > 0 ? 0.25 * sqrt(q) : 0;
}

/* The cotangent of the angle facing side a of the triangle with sides a, b, c (0 when they
 * make no triangle). */
double meshd_cot_of_sides(double a, double b, double c)
{
    double area = meshd_area_of_sides(a, b, c);
    return area > 0 ? (b * b + c * c - a * a) / (4 * area) : 0;
}

/* The margin every triangle is given in the triangle inequality: 1e-5 mean edge lengths. */
static double mollification_margin(double length_sum, size_t faces)
{
    return 1e-5 * (faces ? length_sum / (3.0 * (double)faces) : 1);
}

/* The least epsilon that, added to every edge length of m (positions x), leaves every
 * triangle that margin (0 when all already have it). */
static double mollification(const meshd_mesh *m, const double *x)
{
    double sum = 0, min_slack = INFINITY;
    for (size_t f = 0; f < m->face_count; f++) {
        const int32_t *t = m->faces + 3 * f;
        double l[3];
        for (int k = 0; k < 3; k++) l[k] = meshd_dist3(x + 3 * (size_t)t[(k + 1) % 3], x + 3 * (size_t)t[(k + 2) % 3]);
        sum += l[0] + l[1] + l[2];
        for (int k = 0; k < 3; k++) min_slack = fmin(min_slack, l[(k + 1) % 3] + l[(k + 2) % 3] - l[k]);
    }
    return m->face_count ? fmax(mollification_margin(sum, m->face_count) - min_slack, 0) : 0;
}

/* The cotangents of the corners of triangle (a, b, c), cot[0] at a, as meshd_cot_at gives
 * them (0 for a degenerate corner) but with the face's cross product and its square root
 * once for the three corners instead of once each: a third of the cost of rebuilding the
 * weights every explicit step. Equal to meshd_cot_at's up to rounding. */
static inline void face_cots(const double *a, const double *b, const double *c, double cot[3])
{
    double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2]; /* a -> b */
    double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2]; /* a -> c */
    double wx = c[0] - b[0], wy = c[1] - b[1], wz = c[2] - b[2]; /* b -> c */
    double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    double n2 = nx * nx + ny * ny + nz * nz, n = sqrt(n2);
    double lu = ux * ux + uy * uy + uz * uz, lv = vx * vx + vy * vy + vz * vz, lw = wx * wx + wy * wy + wz * wz;
    double da = ux * vx + uy * vy + uz * vz;    /* at a: (b - a) . (c - a) */
    double db = -(ux * wx + uy * wy + uz * wz); /* at b: (a - b) . (c - b) */
    double dc = vx * wx + vy * wy + vz * wz;    /* at c: (a - c) . (b - c) */
    /* meshd_cot_at's guard |cross| > 1e-15 |s||t|, squared */
    cot[0] = n2 > 1e-30 * lu * lv ? da / n : 0.0;
    cot[1] = n2 > 1e-30 * lu * lw ? db / n : 0.0;
    cot[2] = n2 > 1e-30 * lv * lw ? dc / n : 0.0;
}

meshd_status meshd_laplacian_edge_weights(const meshd_mesh *m, const meshd_adjacency *adj,
                                          const meshd_laplacian_options *o, double *w,
                                          meshd_run *run)
{
    size_t nv = m->vertex_count, nf = m->face_count, slots = adj->start[nv];
    const double *x = o->positions ? o->positions : m->positions;
    if (o->weights == MESHD_WEIGHTS_ROBUST)
        return meshd_fail(run, MESHD_E_INTERNAL, "robust weights are not on the adjacency's slots "
                                                 "(meshd_laplacian_robust gives their edge list)");
    bool cotan = o->weights == MESHD_WEIGHTS_COTAN;
    for (size_t s = 0; s < slots; s++) w[s] = cotan ? 0.0 : 1.0;
    if (cotan) {
        meshd_status st;
        bool each = o->clamp == MESHD_CLAMP_EACH;
        double eps = o->mollify ? mollification(m, x) : 0;
        for (size_t f = 0; f < nf; f++) {
            if ((f & 4095) == 0 && (st = meshd_run_poll(run, f, nf))) return st;
            const int32_t *t = m->faces + 3 * f;
            double len[3], cot[3]; /* len[k]: the side facing corner k; cot[k]: corner k's */
            if (o->mollify)
                for (int k = 0; k < 3; k++)
                    len[k] = meshd_dist3(x + 3 * (size_t)t[(k + 1) % 3], x + 3 * (size_t)t[(k + 2) % 3]) + eps;
            else
                face_cots(x + 3 * (size_t)t[0], x + 3 * (size_t)t[1], x + 3 * (size_t)t[2], cot);
            for (int k = 0; k < 3; k++) {
                /* the corner k + 2 faces the edge (i, j) */
                int32_t i = t[k], j = t[(k + 1) % 3];
                double c = 0.5 * (o->mollify ? meshd_cot_of_sides(len[(k + 2) % 3], len[k], len[(k + 1) % 3])
                                             : cot[(k + 2) % 3]);
                if (each && !(c > 0)) c = 0;
                const uint32_t *cs = o->corner_slots ? o->corner_slots + 6 * f + 2 * k : NULL;
                w[cs ? cs[0] : meshd_adjacency_slot(adj, i, j)] += c;
                w[cs ? cs[1] : meshd_adjacency_slot(adj, j, i)] += c;
            }
        }
        if (o->clamp == MESHD_CLAMP_SUM)
            for (size_t s = 0; s < slots; s++)
                if (!(w[s] > 0)) w[s] = 0;
    }
    if (o->normalize_rows)
        for (size_t v = 0; v < nv; v++) {
            double sum = 0;
            for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++) sum += w[s];
            size_t deg = adj->start[v + 1] - adj->start[v];
            for (uint32_t s = adj->start[v]; s < adj->start[v + 1]; s++)
                w[s] = sum > 0 && isfinite(sum) ? w[s] / sum : 1.0 / (double)deg;
        }
    return MESHD_OK;
}

static meshd_status robust_matrix(const meshd_mesh *m, const double *positions, meshd_sparse **out,
                                  meshd_run *run);

meshd_status meshd_laplacian_matrix(const meshd_mesh *m, const meshd_laplacian_options *o,
                                    meshd_sparse **out, meshd_run *run)
{
    if (o->normalize_rows)
        return meshd_fail(run, MESHD_E_INTERNAL, "Laplacian matrix: rows normalized (not symmetric)");
    if (o->weights == MESHD_WEIGHTS_ROBUST) return robust_matrix(m, o->positions, out, run);
    meshd_adjacency *adj = NULL;
    meshd_status st = meshd_adjacency_build(m, &adj, run);
    if (st) return st;
    size_t nv = m->vertex_count, slots = adj->start[nv];
    double *w = meshd_malloc_array(slots ? slots : 1, sizeof *w);
    meshd_triplets *t = w ? meshd_triplets_create(nv, nv, slots + nv, run) : NULL;
    if (!t) {
        st = meshd_fail(run, MESHD_E_NOMEM, "Laplacian matrix: out of memory for %zu vertices", nv);
        goto done;
    }
    if ((st = meshd_laplacian_edge_weights(m, adj, o, w, run))) goto done;
    for (size_t i = 0; i < nv; i++) {
        double diag = 0;
        for (uint32_t s = adj->start[i]; s < adj->start[i + 1]; s++) {
            diag -= w[s];
            /* a failed add is recorded in the list and reported by the conversion */
            if ((size_t)adj->neighbor[s] > i) (void)meshd_triplets_add(t, i, (size_t)adj->neighbor[s], w[s]);
        }
        (void)meshd_triplets_add(t, i, i, diag);
    }
    st = meshd_sparse_from_triplets_sym(t, out, run);
done:
    meshd_triplets_free(t);
    meshd_free(w);
    meshd_adjacency_free(adj);
    return st;
}

meshd_status meshd_mass_matrix(const meshd_mesh *m, meshd_sparse **out, meshd_run *run)
{
    double *area = meshd_malloc_array(m->vertex_count, sizeof(double));
    meshd_triplets *t = area ? meshd_triplets_create(m->vertex_count, m->vertex_count,
                                                     m->vertex_count, run) : NULL;
    meshd_status st = t ? MESHD_OK : meshd_fail(run, MESHD_E_NOMEM, "mass matrix: out of memory");
    if (!st) {
        meshd_vertex_geometry(m, NULL, area, NULL, NULL);
        for (size_t i = 0; i < m->vertex_count; i++)
            if (meshd_triplets_add(t, i, i, area[i])) break; /* reported by the conversion */
        st = meshd_sparse_from_triplets_sym(t, out, run);
    }
    meshd_triplets_free(t);
    meshd_free(area);
    return st;
}

/* ---- the robust Laplacian (Sharp and Crane 2020) ---- */

/* The intrinsic tufted cover: two oppositely oriented copies of every face (cover
 * triangle 2f + s), half-edge h = 3 T + k from corner k to corner k + 1 of triangle T,
 * glued so that every edge has exactly two sides; only lengths are kept. */
typedef struct cover {
    size_t nh;
    int32_t *vert;    /* tail vertex of each half-edge */
    int32_t *twin;
    double *len;
} cover;

static void cover_free(cover *c)
{
    meshd_free(c->vert), meshd_free(c->twin), meshd_free(c->len);
}

static inline size_t next_in(size_t h) { return h - h % 3 + (h % 3 + 1) % 3; }


/* The cotangent of the angle opposite half-edge h in its triangle. */
static double cot_opposite(const cover *c, size_t h)
{
    size_t h1 = next_in(h), h2 = next_in(h1);
    return meshd_cot_of_sides(c->len[h], c->len[h1], c->len[h2]);
}

/* The faces around the mesh edge of half-edges hs[0..k), sorted by their angle about the
 * edge (u, v), so that the cover glues each face to its geometric neighbour. */
static void sort_about_edge(const meshd_mesh *m, const double *x, int32_t u, int32_t v,
                            uint32_t *hs, size_t k)
{
    double d[3], e1[3] = {0, 0, 0}, e2[3], ang[64];
    meshd_sub3(d, x + 3 * (size_t)v, x + 3 * (size_t)u);
    double dl = sqrt(meshd_dot3(d, d));
    if (!(dl > 0) || k > 64) return;
    for (int i = 0; i < 3; i++) d[i] /= dl;
    for (size_t i = 0; i < k; i++) {
        size_t h = hs[i], f = h / 3;
        int32_t o = m->faces[3 * f + (h % 3 + 2) % 3];
        double r[3];
        meshd_sub3(r, x + 3 * (size_t)o, x + 3 * (size_t)u);
        double along = meshd_dot3(r, d);
        for (int j = 0; j < 3; j++) r[j] -= along * d[j];
        if (i == 0) {
            double rl = sqrt(meshd_dot3(r, r));
            if (!(rl > 0)) return;
            for (int j = 0; j < 3; j++) e1[j] = r[j] / rl;
            meshd_cross3(e2, d, e1);
        }
        ang[i] = atan2(meshd_dot3(r, e2), meshd_dot3(r, e1));
    }
    for (size_t i = 1; i < k; i++) { /* insertion sort: k is small */
        uint32_t hv = hs[i];
        double av = ang[i];
        size_t j = i;
        for (; j > 0 && ang[j - 1] > av; j--) ang[j] = ang[j - 1], hs[j] = hs[j - 1];
        ang[j] = av, hs[j] = hv;
    }
}

/* Build the tufted cover of m with mollified lengths: every length grows by the same
 * epsilon, the least that gives every triangle a margin of delta in the triangle
 * inequality (Sharp and Crane §4.5), so degenerate faces get a tiny positive area. */
static meshd_status build_cover(const meshd_mesh *m, const double *x, cover *c,
                                const meshd_run_scope *scope, meshd_run *run)
{
    size_t nf = m->face_count;
    meshd_halfedge *he = NULL;
    uint32_t *start = NULL, *list = NULL;
    meshd_run_substage(scope, scope->stage, 0, 0.4);
    meshd_status st = meshd_halfedge_build(m, &he, run);
    if (st) return st;
    meshd_run_substage(scope, scope->stage, 0.4, 0.6);
    c->nh = 6 * nf;
    c->vert = meshd_malloc_array(c->nh, sizeof *c->vert);
    c->twin = meshd_malloc_array(c->nh, sizeof *c->twin);
    c->len = meshd_malloc_array(c->nh, sizeof *c->len);
    start = meshd_calloc(he->edge_count + 1, sizeof *start);
    list = meshd_malloc_array(3 * nf, sizeof *list);
    if (!c->vert || !c->twin || !c->len || !start || !list) {
        st = meshd_fail(run, MESHD_E_NOMEM, "robust Laplacian: out of memory for %zu faces", nf);
        goto done;
    }
    /* lengths of the two copies, and the mollification */
    double sum = 0, min_slack = INFINITY;
    for (size_t f = 0; f < nf; f++) {
        const int32_t *t = m->faces + 3 * f;
        double l[3];
        for (int k = 0; k < 3; k++) {
            double e[3];
            meshd_sub3(e, x + 3 * (size_t)t[(k + 1) % 3], x + 3 * (size_t)t[k]);
            l[k] = sqrt(meshd_dot3(e, e));
            sum += l[k];
            /* copy 0: corners t0 t1 t2; copy 1: t0 t2 t1, whose half-edge 2 - k is the
             * reverse of half-edge k of copy 0 */
            c->vert[6 * f + k] = t[k];
            c->len[6 * f + k] = c->len[6 * f + 3 + 2 - k] = l[k];
            c->vert[6 * f + 3 + 2 - k] = t[(k + 1) % 3];
        }
        for (int k = 0; k < 3; k++) min_slack = fmin(min_slack, l[(k + 1) % 3] + l[(k + 2) % 3] - l[k]);
    }
    /* growing every length by eps grows every slack by eps */
    double delta = mollification_margin(sum, nf);
    double eps = nf ? fmax(delta - min_slack, 0) : 0;
    if (eps > 0)
        for (size_t h = 0; h < c->nh; h++) c->len[h] += eps;
    /* the original half-edges of each mesh edge, then the gluing around it */
    for (size_t h = 0; h < 3 * nf; h++) start[he->edge[h] + 1]++;
    for (size_t e = 0; e < he->edge_count; e++) start[e + 1] += start[e];
    for (size_t h = 0; h < 3 * nf; h++) list[start[he->edge[h]]++] = (uint32_t)h;
    for (size_t e = he->edge_count; e > 0; e--) start[e] = start[e - 1];
    start[0] = 0;
    for (size_t e = 0; e < he->edge_count; e++) {
        uint32_t *hs = list + start[e];
        size_t k = start[e + 1] - start[e];
        int32_t u = he->edge_vertices[2 * e], v = he->edge_vertices[2 * e + 1];
        if (k > 2) sort_about_edge(m, x, u, v, hs, k);
        /* P_i: face i's cover half-edge u -> v, Q_i: v -> u; P_i glues to Q_(i+1) */
        for (size_t i = 0; i < k; i++) {
            size_t a = hs[i], b = hs[(i + 1) % k];
            size_t fa = a / 3, ka = a % 3, fb = b / 3, kb = b % 3;
            size_t pa = m->faces[a] == u ? 6 * fa + ka : 6 * fa + 3 + 2 - ka;
            size_t qb = m->faces[b] == u ? 6 * fb + 3 + 2 - kb : 6 * fb + kb;
            c->twin[pa] = (int32_t)qb;
            c->twin[qb] = (int32_t)pa;
        }
        if ((e & 4095) == 0 && (st = meshd_run_poll(run, e, he->edge_count))) goto done;
    }
done:
    meshd_free(start);
    meshd_free(list);
    meshd_halfedge_free(he);
    return st;
}

/* Flip the edge of half-edge h (triangle a b c, its twin b a d) to the edge c d, keeping
 * the half-edges of each triangle in place. false (nothing changed) when the two sides are
 * one triangle or the quad's outer sides are glued into it. */
static bool flip(cover *c, size_t h)
{
    size_t t = (size_t)c->twin[h];
    size_t h1 = next_in(h), h2 = next_in(h1), t1 = next_in(t), t2 = next_in(t1);
    if (h / 3 == t / 3) return false;
    size_t outer[4] = {h1, h2, t1, t2};
    for (int i = 0; i < 4; i++) {
        size_t o = (size_t)c->twin[outer[i]];
        if (o / 3 == h / 3 || o / 3 == t / 3) return false;
    }
    int32_t a = c->vert[h], b = c->vert[t], cc = c->vert[h2], d = c->vert[t2];
    /* the new length: the quad laid out in the plane, a at 0, b on the x axis */
    double lab = c->len[h], lbc = c->len[h1], lca = c->len[h2], lad = c->len[t1], ldb = c->len[t2];
    double cx = (lab * lab + lca * lca - lbc * lbc) / (2 * lab);
    double cy = sqrt(fmax(lca * lca - cx * cx, 0));
    double dx = (lab * lab + lad * lad - ldb * ldb) / (2 * lab);
    double dy = -sqrt(fmax(lad * lad - dx * dx, 0));
    double lcd = sqrt((cx - dx) * (cx - dx) + (cy - dy) * (cy - dy));
    /* the moved sides: new h1 = old h2 (c->a), h2 = old t1 (a->d), t1 = old t2 (d->b),
     * t2 = old h1 (b->c) */
    int32_t tw[4] = {c->twin[h2], c->twin[t1], c->twin[t2], c->twin[h1]};
    double ln[4] = {lca, lad, ldb, lbc};
    int32_t vt[4] = {cc, a, d, b};
    size_t slot[4] = {h1, h2, t1, t2};
    for (int i = 0; i < 4; i++) {
        c->twin[slot[i]] = tw[i];
        c->twin[tw[i]] = (int32_t)slot[i];
        c->len[slot[i]] = ln[i];
        c->vert[slot[i]] = vt[i];
    }
    c->vert[h] = d, c->vert[t] = cc;
    c->len[h] = c->len[t] = lcd;
    return true;
}

/* Flip to an intrinsic Delaunay triangulation (cot a + cot b >= 0 on every edge), in sweeps
 * over all edges until one makes no flip (Delaunay flips terminate: Bobenko and Springborn
 * 2007); capped at 100 sweeps. *flips counts them. */
static meshd_status flip_to_delaunay(cover *c, size_t *flips, meshd_run *run)
{
    size_t done = 0;
    for (int sweep = 0; sweep < 100; sweep++) {
        size_t before = done;
        for (size_t h = 0; h < c->nh; h++) {
            size_t t = (size_t)c->twin[h];
            if (t < h) continue;
            if (cot_opposite(c, h) + cot_opposite(c, t) < -1e-12 && flip(c, h)) done++;
        }
        meshd_status st = meshd_run_poll(run, (size_t)sweep, 100);
        if (st) return st;
        if (done == before) break;
    }
    *flips = done;
    return MESHD_OK;
}

void meshd_laplacian_edges_free(meshd_laplacian_edges *e)
{
    if (!e) return;
    meshd_free(e->i), meshd_free(e->j), meshd_free(e->w), meshd_free(e->mass);
    memset(e, 0, sizeof *e);
}

/* The tufted cover of m flipped to intrinsic Delaunay: the cover (half-edges, then the
 * gluing) and the flips, each a part of the caller's stage, so that progress only grows. */
static meshd_status delaunay_cover(const meshd_mesh *m, const double *x, cover *c, size_t *flips,
                                   meshd_run *run)
{
    meshd_run_scope scope = meshd_run_enter(run);
    meshd_status st = build_cover(m, x, c, &scope, run);
    meshd_run_substage(&scope, scope.stage, 0.6, 1);
    if (!st) st = flip_to_delaunay(c, flips, run);
    meshd_run_leave(&scope);
    return st;
}

meshd_status meshd_intrinsic_build(const meshd_mesh *m, const double *positions, bool robust,
                                   meshd_intrinsic *out, meshd_run *run)
{
    const double *x = positions ? positions : m->positions;
    size_t nf = m->face_count;
    if (robust) {
        cover c = {0};
        size_t flips = 0;
        meshd_status st = delaunay_cover(m, x, &c, &flips, run);
        if (st) {
            cover_free(&c);
            return st;
        }
        meshd_free(c.twin);
        *out = (meshd_intrinsic){.count = c.nh / 3, .vert = c.vert, .len = c.len, .weight = 0.5,
                                 .flips = flips};
        return MESHD_OK;
    }
    meshd_intrinsic t = {.count = nf, .weight = 1};
    t.vert = meshd_malloc_array(3 * nf + 1, sizeof *t.vert);
    t.len = meshd_malloc_array(3 * nf + 1, sizeof *t.len);
    if (!t.vert || !t.len) {
        meshd_intrinsic_free(&t);
        return meshd_fail(run, MESHD_E_NOMEM, "intrinsic triangulation: out of memory for %zu faces", nf);
    }
    double eps = mollification(m, x);
    memcpy(t.vert, m->faces, 3 * nf * sizeof *t.vert);
    for (size_t f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++)
            t.len[3 * f + k] = meshd_dist3(x + 3 * (size_t)t.vert[3 * f + k],
                                           x + 3 * (size_t)t.vert[3 * f + (k + 1) % 3]) + eps;
    *out = t;
    return MESHD_OK;
}

void meshd_intrinsic_free(meshd_intrinsic *t)
{
    if (!t) return;
    meshd_free(t->vert), meshd_free(t->len);
    memset(t, 0, sizeof *t);
}

meshd_status meshd_laplacian_robust(const meshd_mesh *m, const double *positions,
                                    meshd_laplacian_edges *out, meshd_run *run)
{
    const double *x = positions ? positions : m->positions;
    size_t nv = m->vertex_count, nf = m->face_count;
    cover c = {0};
    meshd_laplacian_edges e = {0};
    size_t flips = 0;
    meshd_status st = delaunay_cover(m, x, &c, &flips, run);
    if (st) goto done;
    e.i = meshd_malloc_array(3 * nf + 1, sizeof *e.i);
    e.j = meshd_malloc_array(3 * nf + 1, sizeof *e.j);
    e.w = meshd_malloc_array(3 * nf + 1, sizeof *e.w);
    e.mass = meshd_calloc(nv ? nv : 1, sizeof *e.mass);
    if (!e.i || !e.j || !e.w || !e.mass) {
        st = meshd_fail(run, MESHD_E_NOMEM, "robust Laplacian: out of memory for %zu faces", nf);
        goto done;
    }
    /* each cover edge once; the cover counts every face twice, so weights and areas halve */
    for (size_t h = 0; h < c.nh; h++) {
        size_t t = (size_t)c.twin[h];
        if (t < h) continue;
        int32_t a = c.vert[h], b = c.vert[t];
        if (a == b) continue; /* a loop of the intrinsic triangulation moves nothing */
        double w = 0.25 * (cot_opposite(&c, h) + cot_opposite(&c, t));
        e.i[e.count] = a < b ? a : b;
        e.j[e.count] = a < b ? b : a;
        e.w[e.count++] = w > 0 ? w : 0;
    }
    for (size_t T = 0; T < c.nh / 3; T++) {
        double area = meshd_area_of_sides(c.len[3 * T], c.len[3 * T + 1], c.len[3 * T + 2]);
        for (int k = 0; k < 3; k++) e.mass[c.vert[3 * T + k]] += area / 6;
    }
    e.flips = flips;
    *out = e;
    e = (meshd_laplacian_edges){0};
done:
    meshd_laplacian_edges_free(&e);
    cover_free(&c);
    return st;
}

/* The robust Laplacian as a matrix (upper triangle): its edges, rows summing to zero. */
static meshd_status robust_matrix(const meshd_mesh *m, const double *positions, meshd_sparse **out,
                                  meshd_run *run)
{
    meshd_laplacian_edges e = {0};
    meshd_status st = meshd_laplacian_robust(m, positions, &e, run);
    if (st) return st;
    size_t nv = m->vertex_count;
    meshd_triplets *t = meshd_triplets_create(nv, nv, 3 * e.count + nv, run);
    if (!t) {
        meshd_laplacian_edges_free(&e);
        return MESHD_E_NOMEM; /* recorded in run */
    }
    /* a failed add is recorded in the list and reported by the conversion */
    for (size_t k = 0; k < e.count; k++) {
        (void)meshd_triplets_add(t, (size_t)e.i[k], (size_t)e.j[k], e.w[k]);
        (void)meshd_triplets_add(t, (size_t)e.i[k], (size_t)e.i[k], -e.w[k]);
        (void)meshd_triplets_add(t, (size_t)e.j[k], (size_t)e.j[k], -e.w[k]);
    }
    st = meshd_sparse_from_triplets_sym(t, out, run);
    meshd_triplets_free(t);
    meshd_laplacian_edges_free(&e);
    return st;
}
