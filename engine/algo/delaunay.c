#include "algo/delaunay.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "alloc.h"

/* ---- exact predicates ---- */

static inline void two_sum(double a, double b, double *x, double *y)
{
    double s = a + b, bv = s - a, av = s - bv;
    *x = s;
    *y = (a - av) + (b - bv);
}

static inline void two_prod(double a, double b, double *x, double *y)
{
    *x = a * b;
    *y = fma(a, b, -*x);
}

/* h = e + f for nonoverlapping expansions in increasing magnitude (merge, then a two-sum
 * sweep: Shewchuk's fast expansion sum with two_sum throughout); zeros dropped. h must
 * hold ne + nf numbers; tmp the same. Returns the length of h (>= 1). */
static int exp_sum(const double *e, int ne, const double *f, int nf, double *h, double *tmp)
{
    int i = 0, j = 0, k = 0;
    while (i < ne && j < nf) tmp[k++] = fabs(e[i]) <= fabs(f[j]) ? e[i++] : f[j++];
    while (i < ne) tmp[k++] = e[i++];
    while (j < nf) tmp[k++] = f[j++];
    double q = tmp[0];
    int n = 0;
    for (int m = 1; m < k; m++) {
        double s, r;
        two_sum(q, tmp[m], &s, &r);
        if (r != 0) h[n++] = r;
        q = s;
    }
    if (q != 0 || n == 0) h[n++] = q;
    return n;
}

/* h = e * b; h holds 2 ne numbers. */
static int exp_scale(const double *e, int ne, double b, double *h)
{
    double q, hh, p1, p0, s;
    int n = 0;
    two_prod(e[0], b, &q, &hh);
    if (hh != 0) h[n++] = hh;
    for (int i = 1; i < ne; i++) {
        two_prod(e[i], b, &p1, &p0);
        two_sum(q, p0, &s, &hh);
        if (hh != 0) h[n++] = hh;
        two_sum(p1, s, &q, &hh);
        if (hh != 0) h[n++] = hh;
    }
    if (q != 0 || n == 0) h[n++] = q;
    return n;
}

/* h = e * f; h holds 2 ne nf numbers; scratch 6 ne nf. */
static int exp_mul(const double *e, int ne, const double *f, int nf, double *h, double *scratch)
{
    double *part = scratch, *acc = scratch + 2 * ne, *tmp = acc + 2 * ne * nf;
    int na = 0;
    for (int j = 0; j < nf; j++) {
        int np = exp_scale(e, ne, f[j], part);
        if (na == 0) {
            memcpy(h, part, (size_t)np * sizeof *h);
            na = np;
        } else {
            memcpy(acc, h, (size_t)na * sizeof *h);
            na = exp_sum(acc, na, part, np, h, tmp);
        }
    }
    return na;
}

static double orient_exact(const double *a, const double *b, const double *c)
{
    double t[6][2], s1[4], s2[4], s3[8], s4[12], tmp[12];
    two_prod(a[0], b[1], &t[0][1], &t[0][0]);
    two_prod(-a[0], c[1], &t[1][1], &t[1][0]);
    two_prod(-c[0], b[1], &t[2][1], &t[2][0]);
    two_prod(-a[1], b[0], &t[3][1], &t[3][0]);
    two_prod(a[1], c[0], &t[4][1], &t[4][0]);
    two_prod(c[1], b[0], &t[5][1], &t[5][0]);
    int n1 = exp_sum(t[0], 2, t[1], 2, s1, tmp);
    int n2 = exp_sum(t[2], 2, t[3], 2, s2, tmp);
    int n3 = exp_sum(s1, n1, s2, n2, s3, tmp);
    int n4 = exp_sum(t[4], 2, t[5], 2, s1, tmp);
    int n = exp_sum(s3, n3, s1, n4, s4, tmp);
    return s4[n - 1];
}

double meshd_orient2d(const double *a, const double *b, const double *c)
{
    double l = (a[0] - c[0]) * (b[1] - c[1]), r = (a[1] - c[1]) * (b[0] - c[0]);
    double det = l - r;
    if (fabs(det) > 3.3306690738754716e-16 * (fabs(l) + fabs(r))) return det;
    return orient_exact(a, b, c);
}

/* x - y as a two-term expansion */
static void diff2(double x, double y, double *h)
{
    double s, r;
    two_sum(x, -y, &s, &r);
    h[0] = r;
    h[1] = s;
}

/* e*f - g*k for two-term expansions; h holds 16. */
static int cross_exp(const double *e, const double *f, const double *g, const double *k, double *h)
{
    double p[8], q[8], scratch[24], tmp[16];
    int np = exp_mul(e, 2, f, 2, p, scratch);
    int nq = exp_mul(g, 2, k, 2, q, scratch);
    for (int i = 0; i < nq; i++) q[i] = -q[i];
    return exp_sum(p, np, q, nq, h, tmp);
}

static double incircle_exact(const double *a, const double *b, const double *c, const double *d)
{
    double adx[2], ady[2], bdx[2], bdy[2], cdx[2], cdy[2];
    diff2(a[0], d[0], adx), diff2(a[1], d[1], ady);
    diff2(b[0], d[0], bdx), diff2(b[1], d[1], bdy);
    diff2(c[0], d[0], cdx), diff2(c[1], d[1], cdy);
    double lift[3][16], cr[3][16], term[3][512], scratch[1536], tmp[1536], s1[1024], s2[1536];
    int nl[3], nc[3], nt[3];
    const double *dx[3] = {adx, bdx, cdx}, *dy[3] = {ady, bdy, cdy};
    for (int i = 0; i < 3; i++) {
        const double *x = dx[i], *y = dy[i];
        /* x*x - (-y)*y = x^2 + y^2 */
        double ny[2] = {-y[0], -y[1]};
        nl[i] = cross_exp(x, x, ny, y, lift[i]);
        const double *x1 = dx[(i + 1) % 3], *y1 = dy[(i + 1) % 3];
        const double *x2 = dx[(i + 2) % 3], *y2 = dy[(i + 2) % 3];
        nc[i] = cross_exp(x1, y2, x2, y1, cr[i]);
        nt[i] = exp_mul(lift[i], nl[i], cr[i], nc[i], term[i], scratch);
    }
    int n1 = exp_sum(term[0], nt[0], term[1], nt[1], s1, tmp);
    int n2 = exp_sum(s1, n1, term[2], nt[2], s2, tmp);
    return s2[n2 - 1];
}

double meshd_incircle(const double *a, const double *b, const double *c, const double *d)
{
    double adx = a[0] - d[0], ady = a[1] - d[1];
    double bdx = b[0] - d[0], bdy = b[1] - d[1];
    double cdx = c[0] - d[0], cdy = c[1] - d[1];
    double bc1 = bdx * cdy, bc2 = cdx * bdy, ca1 = cdx * ady, ca2 = adx * cdy;
    double ab1 = adx * bdy, ab2 = bdx * ady;
    double al = adx * adx + ady * ady, bl = bdx * bdx + bdy * bdy, cl = cdx * cdx + cdy * cdy;
    double det = al * (bc1 - bc2) + bl * (ca1 - ca2) + cl * (ab1 - ab2);
    double perm = (fabs(bc1) + fabs(bc2)) * al + (fabs(ca1) + fabs(ca2)) * bl +
                  (fabs(ab1) + fabs(ab2)) * cl;
    if (fabs(det) > 1.1102230246251577e-15 * perm) return det;
    return incircle_exact(a, b, c, d);
}

/* ---- the triangulation ---- */

typedef struct cdt {
    double *p;       /* 2 per vertex: the points, then the 3 enclosing vertices */
    size_t nv;       /* points + 3 */
    int32_t *tv;     /* 3 per triangle, counter-clockwise */
    int32_t *tn;     /* 3 per triangle: the neighbour across the edge opposite corner i */
    uint8_t *tc;     /* per triangle: bit i = the edge opposite corner i is constrained */
    size_t nt;
    int32_t *vt;     /* per vertex: a triangle that has it, -1 before insertion */
    int32_t last;
    unsigned rot;
    /* work stacks */
    int32_t *stack;
    size_t stack_n, stack_cap;
} cdt;

static inline double orient_v(const cdt *c, int32_t a, int32_t b, int32_t d)
{
    return meshd_orient2d(c->p + 2 * a, c->p + 2 * b, c->p + 2 * d);
}

static inline int slot_of(const cdt *c, int32_t t, int32_t nb)
{
    const int32_t *n = c->tn + 3 * t;
    return n[0] == nb ? 0 : n[1] == nb ? 1 : 2;
}

static inline int corner_of(const cdt *c, int32_t t, int32_t v)
{
    const int32_t *w = c->tv + 3 * t;
    return w[0] == v ? 0 : w[1] == v ? 1 : 2;
}

static inline void set_tri(cdt *c, int32_t t, int32_t a, int32_t b, int32_t d, int32_t na,
                           int32_t nb, int32_t nd, uint8_t cons)
{
    int32_t *w = c->tv + 3 * t, *n = c->tn + 3 * t;
    w[0] = a, w[1] = b, w[2] = d;
    n[0] = na, n[1] = nb, n[2] = nd;
    c->tc[t] = cons;
    c->vt[a] = c->vt[b] = c->vt[d] = t;
}

static inline void relink(cdt *c, int32_t t, int32_t old, int32_t now)
{
    if (t < 0) return;
    c->tn[3 * t + slot_of(c, t, old)] = now;
}

static inline int cbit(const cdt *c, int32_t t, int i)
{
    return (c->tc[t] >> i) & 1;
}

/* Flip the edge opposite corner i of t. Afterwards t = (p, q, s) and u = (s, r, p), with
 * p = t's corner i, (q, r) the old edge and s the apex of the neighbour u. */
static void flip(cdt *c, int32_t t, int i)
{
    int32_t u = c->tn[3 * t + i];
    int j = slot_of(c, u, t);
    int32_t p = c->tv[3 * t + i], q = c->tv[3 * t + (i + 1) % 3], r = c->tv[3 * t + (i + 2) % 3];
    int32_t s = c->tv[3 * u + j];
    int32_t n_qs = c->tn[3 * u + (j + 1) % 3], n_pq = c->tn[3 * t + (i + 2) % 3];
    int32_t n_rp = c->tn[3 * t + (i + 1) % 3], n_sr = c->tn[3 * u + (j + 2) % 3];
    int c_qs = cbit(c, u, (j + 1) % 3), c_pq = cbit(c, t, (i + 2) % 3);
    int c_rp = cbit(c, t, (i + 1) % 3), c_sr = cbit(c, u, (j + 2) % 3);
    set_tri(c, t, p, q, s, n_qs, u, n_pq, (uint8_t)(c_qs | c_pq << 2));
    set_tri(c, u, s, r, p, n_rp, t, n_sr, (uint8_t)(c_rp | c_sr << 2));
    relink(c, n_qs, u, t);
    relink(c, n_rp, t, u);
}

static bool push(cdt *c, int32_t t, int i)
{
    if (!meshd_array_reserve(&c->stack, &c->stack_cap, c->stack_n + 1, sizeof *c->stack))
        return false;
    c->stack[c->stack_n++] = 3 * t + i;
    return true;
}

/* Flip non-Delaunay unconstrained edges from the stack until none is left. */
static bool legalize(cdt *c)
{
    while (c->stack_n) {
        int32_t e = c->stack[--c->stack_n], t = e / 3;
        int i = e % 3;
        int32_t u = c->tn[3 * t + i];
        if (u < 0 || cbit(c, t, i)) continue;
        int32_t s = c->tv[3 * u + slot_of(c, u, t)];
        const int32_t *w = c->tv + 3 * t;
        if (meshd_incircle(c->p + 2 * w[0], c->p + 2 * w[1], c->p + 2 * w[2], c->p + 2 * s) <= 0)
            continue;
        flip(c, t, i);
        if (!push(c, t, 0) || !push(c, t, 2) || !push(c, u, 0) || !push(c, u, 2)) return false;
    }
    return true;
}

/* The triangle containing point x, walking from c->last. where: -1 inside, 0..2 on the edge
 * opposite that corner, 3..5 on that corner's vertex. */
static int32_t locate(cdt *c, const double *x, int *where)
{
    int32_t t = c->last;
    size_t steps = 0;
    for (;;) {
        const int32_t *w = c->tv + 3 * t;
        int zero = 0, zi[3];
        int32_t next = -1;
        unsigned r = c->rot++;
        for (int k = 0; k < 3; k++) {
            int i = (int)((k + r) % 3);
            double o = meshd_orient2d(c->p + 2 * w[(i + 1) % 3], c->p + 2 * w[(i + 2) % 3], x);
            if (o < 0) {
                next = c->tn[3 * t + i];
                break;
            }
            if (o == 0) zi[zero++] = i;
        }
        if (next < 0) {
            *where = zero == 0 ? -1 : zero == 1 ? zi[0] : 3 + (3 - zi[0] - zi[1]);
            c->last = t;
            return t;
        }
        t = next;
        if (++steps > 4 * c->nt + 16) {
            /* cannot happen with exact predicates; a linear scan as a guard */
            for (size_t s = 0; s < c->nt; s++) {
                const int32_t *v = c->tv + 3 * s;
                int z = 0, zz[3], k;
                for (k = 0; k < 3; k++) {
                    double o = meshd_orient2d(c->p + 2 * v[(k + 1) % 3], c->p + 2 * v[(k + 2) % 3], x);
                    if (o < 0) break;
                    if (o == 0) zz[z++] = k;
                }
                if (k == 3) {
                    *where = z == 0 ? -1 : z == 1 ? zz[0] : 3 + (3 - zz[0] - zz[1]);
                    c->last = (int32_t)s;
                    return (int32_t)s;
                }
            }
            *where = -2;
            return -1;
        }
    }
}

/* Insert vertex v; returns the vertex it duplicates, v itself, or -1 on allocation failure. */
static int32_t insert(cdt *c, int32_t v)
{
    int where;
    int32_t t = locate(c, c->p + 2 * v, &where);
    if (t < 0) return -2;
    if (where >= 3) return c->tv[3 * t + where - 3];
    if (where < 0) {
        int32_t a = c->tv[3 * t], b = c->tv[3 * t + 1], d = c->tv[3 * t + 2];
        int32_t n0 = c->tn[3 * t], n1 = c->tn[3 * t + 1], n2 = c->tn[3 * t + 2];
        int32_t t1 = (int32_t)c->nt, t2 = (int32_t)c->nt + 1;
        c->nt += 2;
        set_tri(c, t, v, b, d, n0, t1, t2, 0);
        set_tri(c, t1, v, d, a, n1, t2, t, 0);
        set_tri(c, t2, v, a, b, n2, t, t1, 0);
        relink(c, n1, t, t1);
        relink(c, n2, t, t2);
        if (!push(c, t, 0) || !push(c, t1, 0) || !push(c, t2, 0)) return -1;
    } else {
        int i = where;
        int32_t a = c->tv[3 * t + i], b = c->tv[3 * t + (i + 1) % 3], d0 = c->tv[3 * t + (i + 2) % 3];
        int32_t u = c->tn[3 * t + i];
        int j = slot_of(c, u, t);
        int32_t dd = c->tv[3 * u + j];
        int32_t n_ca = c->tn[3 * t + (i + 1) % 3], n_ab = c->tn[3 * t + (i + 2) % 3];
        int32_t u_bd = c->tn[3 * u + (j + 1) % 3], u_dc = c->tn[3 * u + (j + 2) % 3];
        int32_t T2 = (int32_t)c->nt, U2 = (int32_t)c->nt + 1;
        c->nt += 2;
        /* edge b-d0 is split at v; d0 plays c of the notes: T1 = (v, d0, a) */
        set_tri(c, t, v, d0, a, n_ca, T2, u, 0);
        set_tri(c, T2, v, a, b, n_ab, U2, t, 0);
        set_tri(c, u, v, dd, d0, u_dc, t, U2, 0);
        set_tri(c, U2, v, b, dd, u_bd, u, T2, 0);
        relink(c, n_ab, t, T2);
        relink(c, u_bd, u, U2);
        if (!push(c, t, 0) || !push(c, T2, 0) || !push(c, u, 0) || !push(c, U2, 0)) return -1;
    }
    c->last = t;
    return legalize(c) ? v : -1;
}

/* The triangle and corner whose opposite edge is (x, y), or -1. */
static int32_t find_edge(const cdt *c, int32_t x, int32_t y, int *corner)
{
    int32_t t0 = c->vt[x], t = t0;
    do {
        int k = corner_of(c, t, x);
        const int32_t *w = c->tv + 3 * t;
        if (w[(k + 1) % 3] == y) {
            *corner = (k + 2) % 3;
            return t;
        }
        if (w[(k + 2) % 3] == y) {
            *corner = (k + 1) % 3;
            return t;
        }
        t = c->tn[3 * t + (k + 1) % 3]; /* across the edge (w[k+2], x) */
    } while (t != t0 && t >= 0);
    return -1;
}

static void mark(cdt *c, int32_t t, int i)
{
    c->tc[t] |= (uint8_t)(1 << i);
    int32_t u = c->tn[3 * t + i];
    if (u >= 0) c->tc[u] |= (uint8_t)(1 << slot_of(c, u, t));
}

typedef struct pairq {
    int32_t *e;   /* 2 per entry, ring */
    size_t head, n, cap;
} pairq;

static bool pq_push(pairq *q, int32_t x, int32_t y)
{
    if (q->n == q->cap) {
        size_t nc = q->cap ? 2 * q->cap : 64;
        int32_t *ne = meshd_malloc_array(2 * nc, sizeof *ne);
        if (!ne) return false;
        for (size_t i = 0; i < q->n; i++) {
            size_t k = (q->head + i) % q->cap;
            ne[2 * i] = q->e[2 * k], ne[2 * i + 1] = q->e[2 * k + 1];
        }
        meshd_free(q->e);
        q->e = ne, q->cap = nc, q->head = 0;
    }
    size_t k = (q->head + q->n) % q->cap;
    q->e[2 * k] = x, q->e[2 * k + 1] = y;
    q->n++;
    return true;
}

static void pq_pop(pairq *q, int32_t *x, int32_t *y)
{
    *x = q->e[2 * q->head], *y = q->e[2 * q->head + 1];
    q->head = (q->head + 1) % q->cap;
    q->n--;
}

/* Recover segment (a, b). */
static meshd_status constrain(cdt *c, int32_t a, int32_t b, pairq *q, meshd_run *run)
{
    for (int guard = 0; a != b; guard++) {
        if (guard > (int)c->nv) return meshd_fail(run, MESHD_E_INTERNAL, "constraint walk did not end");
        int k;
        int32_t t = find_edge(c, a, b, &k);
        if (t >= 0) {
            mark(c, t, k);
            return MESHD_OK;
        }
        /* the triangle around a that the segment leaves through */
        int32_t t0 = c->vt[a], L = -1, R = -1, stop = -1;
        t = t0;
        const double *pa = c->p + 2 * a, *pb = c->p + 2 * b;
        do {
            int ka = corner_of(c, t, a);
            int32_t qv = c->tv[3 * t + (ka + 1) % 3], rv = c->tv[3 * t + (ka + 2) % 3];
            double o1 = orient_v(c, a, qv, b), o2 = orient_v(c, a, rv, b);
            const double *pq = c->p + 2 * qv, *pr = c->p + 2 * rv;
            if (o1 == 0 && (pq[0] - pa[0]) * (pb[0] - pa[0]) + (pq[1] - pa[1]) * (pb[1] - pa[1]) > 0) {
                stop = qv;
                break;
            }
            if (o2 == 0 && (pr[0] - pa[0]) * (pb[0] - pa[0]) + (pr[1] - pa[1]) * (pb[1] - pa[1]) > 0) {
                stop = rv;
                break;
            }
            if (o1 > 0 && o2 < 0) {
                R = qv, L = rv;
                break;
            }
            t = c->tn[3 * t + (ka + 1) % 3];
        } while (t != t0 && t >= 0);
        if (stop >= 0) {
            /* a vertex on the segment: constrain (a, stop), then go on from there */
            int32_t ts = find_edge(c, a, stop, &k);
            if (ts < 0) return meshd_fail(run, MESHD_E_INTERNAL, "collinear vertex not adjacent");
            mark(c, ts, k);
            a = stop;
            continue;
        }
        if (L < 0) return meshd_fail(run, MESHD_E_INTERNAL, "constraint start not found");
        /* walk across the triangles the segment crosses, collecting the edges */
        q->head = q->n = 0;
        int32_t cur = t;
        for (;;) {
            int kc = corner_of(c, cur, L);
            /* the edge (L, R) of cur: find its slot */
            int slot = -1;
            for (int s = 0; s < 3; s++) {
                int32_t x = c->tv[3 * cur + (s + 1) % 3], y = c->tv[3 * cur + (s + 2) % 3];
                if ((x == L && y == R) || (x == R && y == L)) slot = s;
            }
            (void)kc;
            if (slot < 0) return meshd_fail(run, MESHD_E_INTERNAL, "constraint walk lost");
            if (cbit(c, cur, slot)) {
                return meshd_fail(run, MESHD_E_INPUT, "boundary segments cross each other");
            }
            if (!pq_push(q, L, R)) return meshd_fail(run, MESHD_E_NOMEM, "Delaunay: constraint queue");
            int32_t u = c->tn[3 * cur + slot];
            if (u < 0) return meshd_fail(run, MESHD_E_INTERNAL, "constraint walk left the hull");
            int32_t s = c->tv[3 * u + slot_of(c, u, cur)];
            if (s == b) break;
            double o = orient_v(c, a, b, s);
            if (o == 0) {
                stop = s;
                break;
            }
            if (o > 0) L = s;
            else R = s;
            cur = u;
        }
        /* flip the crossing edges away (Sloan) */
        int32_t end = stop >= 0 ? stop : b;
        size_t spins = 0;
        while (q->n) {
            int32_t x, y;
            pq_pop(q, &x, &y);
            int i;
            int32_t te = find_edge(c, x, y, &i);
            if (te < 0) return meshd_fail(run, MESHD_E_INTERNAL, "crossing edge vanished");
            int32_t u = c->tn[3 * te + i];
            int32_t pv = c->tv[3 * te + i], sv = c->tv[3 * u + slot_of(c, u, te)];
            double o1 = orient_v(c, pv, sv, x), o2 = orient_v(c, pv, sv, y);
            if (!((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0))) {
                if (!pq_push(q, x, y)) return meshd_fail(run, MESHD_E_NOMEM, "Delaunay: constraint queue");
                if (++spins > 64 * (q->n + 16) + 100000)
                    return meshd_fail(run, MESHD_E_INTERNAL, "constraint recovery did not converge");
                continue;
            }
            flip(c, te, i);
            if (pv != a && pv != end && sv != a && sv != end) {
                double s1 = orient_v(c, a, end, pv), s2 = orient_v(c, a, end, sv);
                if ((s1 > 0 && s2 < 0) || (s1 < 0 && s2 > 0))
                    if (!pq_push(q, pv, sv)) return meshd_fail(run, MESHD_E_NOMEM, "Delaunay: constraint queue");
            }
        }
        int32_t tf = find_edge(c, a, end, &k);
        if (tf < 0) return meshd_fail(run, MESHD_E_INTERNAL, "constraint not recovered");
        mark(c, tf, k);
        a = end;
    }
    return MESHD_OK;
}

static uint64_t spread16(uint64_t x)
{
    x &= 0xffff;
    x = (x | x << 8) & 0x00ff00ff;
    x = (x | x << 4) & 0x0f0f0f0f;
    x = (x | x << 2) & 0x33333333;
    x = (x | x << 1) & 0x55555555;
    return x;
}

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

/* The triangles inside the constrained polygon (flood fill from the enclosing corners). */
static meshd_status inside_triangles(cdt *cc, int32_t **tris, size_t *tri_count, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    uint8_t *outside = NULL;
    int32_t *outv = NULL;
    int32_t s0 = (int32_t)(cc->nv - 3);
    /* flood the outside from the enclosing triangle's corners */
    outside = meshd_calloc(cc->nt, 1);
    if (!outside) {
        st = meshd_fail(run, MESHD_E_NOMEM, "Delaunay: %zu triangles", cc->nt);
        goto done;
    }
    cc->stack_n = 0;
    for (size_t t = 0; t < cc->nt; t++) {
        const int32_t *w = cc->tv + 3 * t;
        if (w[0] >= s0 || w[1] >= s0 || w[2] >= s0) {
            outside[t] = 1;
            if (!push(cc, (int32_t)t, 0)) {
                st = meshd_fail(run, MESHD_E_NOMEM, "Delaunay: flood stack");
                goto done;
            }
        }
    }
    while (cc->stack_n) {
        int32_t t = cc->stack[--cc->stack_n] / 3;
        for (int i = 0; i < 3; i++) {
            int32_t u = cc->tn[3 * t + i];
            if (u < 0 || outside[u] || cbit(cc, t, i)) continue;
            outside[u] = 1;
            if (!push(cc, u, 0)) {
                st = meshd_fail(run, MESHD_E_NOMEM, "Delaunay: flood stack");
                goto done;
            }
        }
    }
    size_t m = 0;
    for (size_t t = 0; t < cc->nt; t++) m += !outside[t];
    outv = meshd_malloc_array(3 * (m ? m : 1), sizeof *outv);
    if (!outv) {
        st = meshd_fail(run, MESHD_E_NOMEM, "Delaunay: %zu output triangles", m);
        goto done;
    }
    m = 0;
    for (size_t t = 0; t < cc->nt; t++)
        if (!outside[t]) memcpy(outv + 3 * m++, cc->tv + 3 * t, 3 * sizeof *outv);
    *tris = outv;
    *tri_count = m;
    outv = NULL;
done:
    meshd_free(outv);
    meshd_free(outside);
    return st;
}

static meshd_status triangulate(const double *xy, size_t n, const int32_t *segs, size_t seg_count,
                                int32_t **tris, size_t *tri_count, cdt *keep, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    cdt c;
    memset(&c, 0, sizeof c);
    pairq q = {0};
    uint64_t *order = NULL;
    int32_t *alias = NULL;
    if (n < 3 || n > (size_t)INT32_MAX / 4)
        return meshd_fail(run, MESHD_E_INPUT, "Delaunay: %zu points", n);
    c.nv = n + 3;
    size_t tcap = 2 * c.nv;
    c.p = meshd_malloc_array(2 * c.nv, sizeof *c.p);
    c.tv = meshd_malloc_array(3 * tcap, sizeof *c.tv);
    c.tn = meshd_malloc_array(3 * tcap, sizeof *c.tn);
    c.tc = meshd_calloc(tcap, 1);
    c.vt = meshd_malloc_array(c.nv, sizeof *c.vt);
    order = meshd_malloc_array(n, sizeof *order);
    alias = meshd_malloc_array(n, sizeof *alias);
    if (!c.p || !c.tv || !c.tn || !c.tc || !c.vt || !order || !alias) {
        st = meshd_fail(run, MESHD_E_NOMEM, "Delaunay of %zu points", n);
        goto done;
    }
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 2; k++) {
            lo[k] = fmin(lo[k], xy[2 * i + k]);
            hi[k] = fmax(hi[k], xy[2 * i + k]);
        }
    memcpy(c.p, xy, 2 * n * sizeof *c.p);
    double D = fmax(hi[0] - lo[0], hi[1] - lo[1]);
    if (!(D > 0) || !isfinite(D)) {
        st = meshd_fail(run, MESHD_E_INPUT, "Delaunay: the points are all equal or not finite");
        goto done;
    }
    double cx = 0.5 * (lo[0] + hi[0]), cy = 0.5 * (lo[1] + hi[1]);
    int32_t s0 = (int32_t)n, s1 = s0 + 1, s2 = s0 + 2;
    c.p[2 * s0] = cx - 40 * D, c.p[2 * s0 + 1] = cy - 20 * D;
    c.p[2 * s1] = cx + 40 * D, c.p[2 * s1 + 1] = cy - 20 * D;
    c.p[2 * s2] = cx, c.p[2 * s2 + 1] = cy + 40 * D;
    for (size_t i = 0; i < c.nv; i++) c.vt[i] = -1;
    set_tri(&c, 0, s0, s1, s2, -1, -1, -1, 0);
    c.nt = 1;
    for (size_t i = 0; i < n; i++) {
        double u = (xy[2 * i] - lo[0]) / D, v = (xy[2 * i + 1] - lo[1]) / D;
        uint64_t qx = (uint64_t)fmin(65535, fmax(0, u * 65535)), qy = (uint64_t)fmin(65535, fmax(0, v * 65535));
        order[i] = (spread16(qx) | spread16(qy) << 1) << 32 | i;
    }
    qsort(order, n, sizeof *order, cmp_u64);
    for (size_t k = 0; k < n; k++) {
        if ((st = meshd_run_poll(run, k, 2 * n)) != MESHD_OK) goto done;
        int32_t v = (int32_t)(order[k] & 0xffffffffu);
        int32_t r = insert(&c, v);
        if (r == -1) {
            st = meshd_fail(run, MESHD_E_NOMEM, "Delaunay: flip stack");
            goto done;
        }
        if (r == -2) {
            st = meshd_fail(run, MESHD_E_INTERNAL, "Delaunay: point location failed");
            goto done;
        }
        alias[v] = r;
    }
    for (size_t k = 0; k < seg_count; k++) {
        if ((st = meshd_run_poll(run, n + k * n / (seg_count + 1), 2 * n)) != MESHD_OK) goto done;
        int32_t a = segs[2 * k], b = segs[2 * k + 1];
        if (a < 0 || b < 0 || (size_t)a >= n || (size_t)b >= n) {
            st = meshd_fail(run, MESHD_E_INPUT, "Delaunay: segment %zu has a bad index", k);
            goto done;
        }
        a = alias[a], b = alias[b];
        if (a != b && (st = constrain(&c, a, b, &q, run)) != MESHD_OK) goto done;
    }
    /* restore the Delaunay property of unconstrained edges */
    for (size_t t = 0; t < c.nt; t++)
        for (int i = 0; i < 3; i++)
            if (!push(&c, (int32_t)t, i)) {
                st = meshd_fail(run, MESHD_E_NOMEM, "Delaunay: flip stack");
                goto done;
            }
    if (!legalize(&c)) {
        st = meshd_fail(run, MESHD_E_NOMEM, "Delaunay: flip stack");
        goto done;
    }
    if ((st = inside_triangles(&c, tris, tri_count, run)) != MESHD_OK) goto done;
    if (keep) {
        *keep = c;
        memset(&c, 0, sizeof c);
    }
done:
    meshd_free(order);
    meshd_free(alias);
    meshd_free(q.e);
    meshd_free(c.stack);
    meshd_free(c.p);
    meshd_free(c.tv);
    meshd_free(c.tn);
    meshd_free(c.tc);
    meshd_free(c.vt);
    return st;
}

meshd_status meshd_delaunay_constrained(const double *xy, size_t n, const int32_t *segs,
                                        size_t seg_count, int32_t **tris, size_t *tri_count,
                                        meshd_run *run)
{
    return triangulate(xy, n, segs, seg_count, tris, tri_count, NULL, run);
}

struct meshd_cdt {
    cdt c;
    size_t n, seg_count;
    int32_t *segs;
};

static void cdt_release(cdt *c)
{
    meshd_free(c->stack), meshd_free(c->p), meshd_free(c->tv), meshd_free(c->tn);
    meshd_free(c->tc), meshd_free(c->vt);
    memset(c, 0, sizeof *c);
}

void meshd_cdt_free(meshd_cdt *d)
{
    if (!d) return;
    cdt_release(&d->c);
    meshd_free(d->segs);
    meshd_free(d);
}

meshd_status meshd_cdt_build(const double *xy, size_t n, const int32_t *segs, size_t seg_count,
                             meshd_cdt **out, int32_t **tris, size_t *tri_count, meshd_run *run)
{
    meshd_cdt *d = meshd_calloc(1, sizeof *d);
    if (!d) return meshd_fail(run, MESHD_E_NOMEM, "Delaunay: state");
    d->segs = meshd_malloc_array(2 * (seg_count ? seg_count : 1), sizeof *d->segs);
    if (!d->segs) {
        meshd_free(d);
        return meshd_fail(run, MESHD_E_NOMEM, "Delaunay: %zu segments", seg_count);
    }
    memcpy(d->segs, segs, 2 * seg_count * sizeof *segs);
    d->n = n, d->seg_count = seg_count;
    meshd_status st = triangulate(xy, n, segs, seg_count, tris, tri_count, &d->c, run);
    if (st != MESHD_OK) {
        meshd_cdt_free(d);
        return st;
    }
    *out = d;
    return MESHD_OK;
}

meshd_status meshd_cdt_move(meshd_cdt *d, const double *xy, int32_t **tris, size_t *tri_count,
                            bool *rebuilt, meshd_run *run)
{
    cdt *c = &d->c;
    memcpy(c->p, xy, 2 * d->n * sizeof *c->p);
    bool valid = true;
    for (size_t t = 0; t < c->nt && valid; t++) {
        const int32_t *w = c->tv + 3 * t;
        valid = meshd_orient2d(c->p + 2 * w[0], c->p + 2 * w[1], c->p + 2 * w[2]) > 0;
    }
    if (valid) {
        c->stack_n = 0;
        for (size_t t = 0; t < c->nt; t++)
            for (int i = 0; i < 3; i++)
                if (!push(c, (int32_t)t, i)) return meshd_fail(run, MESHD_E_NOMEM, "Delaunay: flip stack");
        if (!legalize(c)) return meshd_fail(run, MESHD_E_NOMEM, "Delaunay: flip stack");
        *rebuilt = false;
        return inside_triangles(c, tris, tri_count, run);
    }
    /* a triangle turned over: triangulate afresh */
    cdt fresh;
    memset(&fresh, 0, sizeof fresh);
    meshd_status st = triangulate(xy, d->n, d->segs, d->seg_count, tris, tri_count, &fresh, run);
    if (st != MESHD_OK) return st;
    cdt_release(c);
    *c = fresh;
    *rebuilt = true;
    return MESHD_OK;
}
