/* abf: ABF++ angles (see abf.h). Notation as in the paper: b1, b2, b3 the negated residuals
 * of the angles, the triangle constraints and the vertex (plan + wheel) constraints;
 * J1, J2 the constraints' Jacobians; Lambda the energy's diagonal Hessian 2 / beta^2. */
#include "algo/abf.h"

#include <math.h>
#include <string.h>

#include "alloc.h"
#include "solve/sparse.h"
#include "vec3.h"

#define MIN_ANGLE (M_PI / 180)       /* targets clamped to [1, 179] degrees */
#define TOLERANCE 1e-9               /* on the KKT residual's max norm, radians */
#define REUSE_GAIN 4
#define MAX_GROWTH 4                 /* of the residual in one step, else the step is halved */
#define MAX_HALVINGS 12
#define ACCEPTABLE 1e-6              /* a residual still usable when the steps run out */

typedef struct abf {
    const meshd_mesh *m;
    const meshd_adjacency *adj;
    size_t nf, nv, ni;
    int32_t *index;          /* per vertex: its interior number, -1 on the boundary */
    double *beta, *linv;     /* per corner: target, 1 / Lambda = beta^2 / 2 */
    double *alpha, *cot;     /* per corner */
    double *logsin;          /* per corner: log sin alpha, for the wheel constraints */
    double *lam1, *lam2;     /* multipliers: per face; per interior vertex (plan, wheel) */
    double *g, *c2;          /* the angle gradient of the Lagrangian; vertex constraints */
    double *blk, *dblk;      /* the reduced matrix: 2 x 2 blocks per adjacency slot, per vertex */
    double *rhs, *x;         /* 2 ni; x: the step of lam2 */
    double *da, *dl1;        /* the step of alpha, of lam1 */
    double *alpha0, *lam10, *lam20; /* the point the step starts from */
    uint32_t *slot;          /* per face pair (t, t+1): the slot of the higher vertex's column */
    meshd_sparse *a;
    meshd_csc csc;
    meshd_cholesky *ch;
} abf;

static const double *pos(const meshd_mesh *m, int32_t v)
{
    return m->positions + 3 * (size_t)v;
}

/* The 3D angle at corner k of face f. */
static double angle3(const meshd_mesh *m, size_t f, int k)
{
    const int32_t *t = m->faces + 3 * f;
    double e1[3], e2[3], n[3];
    meshd_sub3(e1, pos(m, t[(k + 1) % 3]), pos(m, t[k]));
    meshd_sub3(e2, pos(m, t[(k + 2) % 3]), pos(m, t[k]));
    meshd_cross3(n, e1, e2);
    return atan2(sqrt(meshd_dot3(n, n)), meshd_dot3(e1, e2));
}

static void targets(abf *s, const uint32_t *cstart, const uint32_t *corner)
{
    const meshd_mesh *m = s->m;
    for (size_t f = 0; f < s->nf; f++)
        for (int k = 0; k < 3; k++) {
            double b = angle3(m, f, k);
            s->beta[3 * f + k] = isfinite(b) ? fmin(fmax(b, MIN_ANGLE), M_PI - MIN_ANGLE) : M_PI / 3;
        }
    for (size_t v = 0; v < s->nv; v++) { /* interior: scaled to 2 pi */
        if (s->index[v] < 0 || cstart[v] == cstart[v + 1]) continue;
        double sum = 0;
        for (uint32_t i = cstart[v]; i < cstart[v + 1]; i++) sum += s->beta[corner[i]];
        for (uint32_t i = cstart[v]; i < cstart[v + 1]; i++) s->beta[corner[i]] *= 2 * M_PI / sum;
    }
    for (size_t c = 0; c < 3 * s->nf; c++) s->linv[c] = 0.5 * s->beta[c] * s->beta[c];
}

/* The reduced matrix's pattern: column pair (2J, 2J + 1) of interior vertex v holds rows of
 * its interior neighbours before it (the adjacency is sorted, and numbers follow vertex
 * order), then its own 2 x 2 block's upper triangle. */
static meshd_status make_pattern(abf *s, meshd_run *run)
{
    const meshd_adjacency *adj = s->adj;
    size_t nnz = 0;
    for (size_t v = 0; v < s->nv; v++) {
        if (s->index[v] < 0) continue;
        nnz += 3;
        for (uint32_t i = adj->start[v]; i < adj->start[v + 1]; i++)
            if (adj->neighbor[i] < (int32_t)v && s->index[adj->neighbor[i]] >= 0) nnz += 4;
    }
    meshd_status st = meshd_sparse_create_csc(2 * s->ni, 2 * s->ni, nnz, true, &s->a, &s->csc, run);
    if (st) return st;
    int64_t e = 0;
    for (size_t v = 0; v < s->nv; v++) {
        int32_t J = s->index[v];
        if (J < 0) continue;
        for (int b = 0; b < 2; b++) {
            s->csc.colptr[2 * J + b] = e;
            for (uint32_t i = adj->start[v]; i < adj->start[v + 1]; i++) {
                int32_t j = adj->neighbor[i], I = s->index[j];
                if (j >= (int32_t)v || I < 0) continue;
                s->csc.rowind[e++] = 2 * I;
                s->csc.rowind[e++] = 2 * I + 1;
            }
            s->csc.rowind[e++] = 2 * J;
            if (b) s->csc.rowind[e++] = 2 * J + 1;
        }
    }
    s->csc.colptr[2 * s->ni] = e;
    /* per face, the slot of each pair of its interior vertices in the higher one's column */
    for (size_t f = 0; f < s->nf; f++)
        for (int t = 0; t < 3; t++) {
            int32_t p = s->m->faces[3 * f + t], q = s->m->faces[3 * f + (t + 1) % 3];
            int32_t lo = p < q ? p : q, hi = p < q ? q : p;
            s->slot[3 * f + t] = meshd_adjacency_slot(s->adj, hi, lo);
        }
    return MESHD_OK;
}

/* The values in the pattern's order, from the blocks. */
static void fill_values(abf *s)
{
    const meshd_adjacency *adj = s->adj;
    int64_t e = 0;
    for (size_t v = 0; v < s->nv; v++) {
        int32_t J = s->index[v];
        if (J < 0) continue;
        const double *d = s->dblk + 4 * (size_t)J;
        for (int b = 0; b < 2; b++) {
            for (uint32_t i = adj->start[v]; i < adj->start[v + 1]; i++) {
                int32_t j = adj->neighbor[i];
                if (j >= (int32_t)v || s->index[j] < 0) continue;
                s->csc.values[e++] = s->blk[4 * i + b];     /* row 2I + 0 */
                s->csc.values[e++] = s->blk[4 * i + 2 + b]; /* row 2I + 1 */
            }
            s->csc.values[e++] = d[b];
            if (b) s->csc.values[e++] = d[3];
        }
    }
}

/* The residuals at alpha: g (the Lagrangian's angle gradient), the vertex constraints c2,
 * and the triangle ones returned through c1 (per face); the KKT max norm. */
static double residuals(abf *s, double *c1)
{
    const meshd_mesh *m = s->m;
    double r = 0;
    for (size_t c = 0; c < 3 * s->nf; c++) {
        s->cot[c] = 1 / tan(s->alpha[c]);
        s->logsin[c] = log(sin(s->alpha[c]));
    }
    memset(s->c2, 0, 2 * s->ni * sizeof(double));
    for (size_t J = 0; J < s->ni; J++) s->c2[2 * J] = -2 * M_PI;
    for (size_t f = 0; f < s->nf; f++) {
        const double *a = s->alpha + 3 * f;
        c1[f] = a[0] + a[1] + a[2] - M_PI;
        r = fmax(r, fabs(c1[f]));
        for (int t = 0; t < 3; t++) {
            int32_t J = s->index[m->faces[3 * f + t]];
            if (J < 0) continue;
            s->c2[2 * J] += a[t];
            s->c2[2 * J + 1] += s->logsin[3 * f + (t + 1) % 3] - s->logsin[3 * f + (t + 2) % 3];
        }
    }
    for (size_t i = 0; i < 2 * s->ni; i++) r = fmax(r, fabs(s->c2[i]));
    for (size_t f = 0; f < s->nf; f++)
        for (int k = 0; k < 3; k++) {
            size_t c = 3 * f + k;
            double g = (s->alpha[c] - s->beta[c]) / s->linv[c] + s->lam1[f];
            int32_t J0 = s->index[m->faces[3 * f + k]], Jn = s->index[m->faces[3 * f + (k + 2) % 3]],
                    Jp = s->index[m->faces[3 * f + (k + 1) % 3]];
            if (J0 >= 0) g += s->lam2[2 * J0];
            if (Jn >= 0) g += s->lam2[2 * Jn + 1] * s->cot[c]; /* c is next of the vertex before */
            if (Jp >= 0) g -= s->lam2[2 * Jp + 1] * s->cot[c]; /* c is prev of the vertex after */
            s->g[c] = g;
            r = fmax(r, fabs(g));
        }
    return r;
}

/* J2's 6 x 3 block of face f: rows 2t (vertex t's plan) and 2t + 1 (its wheel), zero for a
 * boundary vertex; columns the face's corners. */
static void face_jacobian(const abf *s, size_t f, double J2[6][3])
{
    memset(J2, 0, 6 * 3 * sizeof(double));
    for (int t = 0; t < 3; t++) {
        if (s->index[s->m->faces[3 * f + t]] < 0) continue;
        J2[2 * t][t] = 1;
        J2[2 * t + 1][(t + 1) % 3] = s->cot[3 * f + (t + 1) % 3];
        J2[2 * t + 1][(t + 2) % 3] = -s->cot[3 * f + (t + 2) % 3];
    }
}

/* What the assembly and the back-substitution both need of face f: its J2 block, Linv and
 * b1 per corner, their sum ls = J1 Linv J1^T, t = J1 Linv b1 - b2 (b2 = -c1), and the
 * interior numbers of its vertices. */
typedef struct face_terms {
    double J2[6][3], li[3], b1[3], ls, t;
    int32_t J[3];
} face_terms;

static void face_terms_of(const abf *s, size_t f, const double *c1, face_terms *ft)
{
    face_jacobian(s, f, ft->J2);
    ft->ls = 0, ft->t = c1[f];
    for (int k = 0; k < 3; k++) {
        ft->li[k] = s->linv[3 * f + k];
        ft->b1[k] = -s->g[3 * f + k];
        ft->ls += ft->li[k];
        ft->t += ft->li[k] * ft->b1[k];
        ft->J[k] = s->index[s->m->faces[3 * f + k]];
    }
}

/* One Newton step's direction: assemble the reduced system, solve it, and give the changes
 * of alpha (da), of the triangle multipliers (dl1) and of the vertex ones (x). c1: the
 * triangle constraints at alpha. */
static meshd_status step(abf *s, const double *c1, bool refactor, double *t_factorize, meshd_run *run)
{
    const meshd_mesh *m = s->m;
    if (refactor) {
        memset(s->blk, 0, 4 * (size_t)s->adj->start[s->nv] * sizeof(double));
        memset(s->dblk, 0, 4 * s->ni * sizeof(double));
    }
    for (size_t i = 0; i < 2 * s->ni; i++) s->rhs[i] = s->c2[i]; /* -b3 */
    for (size_t f = 0; f < s->nf; f++) {
        face_terms ft;
        face_terms_of(s, f, c1, &ft);
        const double(*J2)[3] = ft.J2, *li = ft.li, *b1 = ft.b1, ls = ft.ls, t = ft.t;
        const int32_t *J = ft.J;
        double js[6] = {0};
        for (int r = 0; r < 6; r++)
            for (int k = 0; k < 3; k++) js[r] += J2[r][k] * li[k];
        for (int r = 0; r < 6; r++) {
            if (J[r / 2] < 0) continue;
            double gr = -js[r] * t / ls;
            for (int k = 0; k < 3; k++) gr += J2[r][k] * li[k] * b1[k];
            s->rhs[2 * J[r / 2] + r % 2] += gr;
        }
        /* M_f = J2 Linv J2^T - js js^T / ls, into the blocks of the face's vertex pairs */
        for (int p = 0; refactor && p < 3; p++)
            for (int q = 0; q < 3; q++) {
                if (J[p] < 0 || J[q] < 0) continue;
                int32_t vp = m->faces[3 * f + p], vq = m->faces[3 * f + q];
                double *B;
                if (p == q) B = s->dblk + 4 * (size_t)J[p];
                else if (vp < vq) /* rows of vp, columns of vq: the slot of pair (p, q) */
                    B = s->blk + 4 * (size_t)s->slot[3 * f + ((q == (p + 1) % 3) ? p : q)];
                else continue; /* the lower triangle */
                for (int a = 0; a < 2; a++)
                    for (int b = 0; b < 2; b++) {
                        double x = -js[2 * p + a] * js[2 * q + b] / ls;
                        for (int k = 0; k < 3; k++) x += J2[2 * p + a][k] * li[k] * J2[2 * q + b][k];
                        B[2 * a + b] += x;
                    }
            }
    }
    double t0 = meshd_now();
    meshd_status st = MESHD_OK;
    if (refactor) {
        fill_values(s);
        if (!s->ch) st = meshd_cholesky_analyze(s->a, &s->ch, run);
        if (!st) st = meshd_cholesky_factorize(s->ch, s->a, run);
    }
    if (!st) st = meshd_cholesky_solve(s->ch, s->rhs, 1, s->x, run);
    *t_factorize += meshd_now() - t0;
    if (st) return st;
    /* back: the triangle multipliers, then the angles */
    for (size_t f = 0; f < s->nf; f++) {
        face_terms ft;
        face_terms_of(s, f, c1, &ft);
        const double(*J2)[3] = ft.J2, *li = ft.li, *b1 = ft.b1, ls = ft.ls;
        const int32_t *J = ft.J;
        double t = ft.t;
        double jx[3] = {0, 0, 0}; /* (J2^T dlam2) per corner */
        for (int r = 0; r < 6; r++) {
            if (J[r / 2] < 0) continue;
            double xr = s->x[2 * J[r / 2] + r % 2];
            for (int k = 0; k < 3; k++) jx[k] += J2[r][k] * xr;
        }
        for (int k = 0; k < 3; k++) t -= li[k] * jx[k];
        double dl1 = t / ls;
        s->dl1[f] = dl1;
        for (int k = 0; k < 3; k++) s->da[3 * f + k] = li[k] * (b1[k] - dl1 - jx[k]);
    }
    return MESHD_OK;
}

/* Move along the step (da, dl1, x) from the saved point by t. */
static void move(abf *s, double t)
{
    for (size_t c = 0; c < 3 * s->nf; c++) s->alpha[c] = s->alpha0[c] + t * s->da[c];
    for (size_t f = 0; f < s->nf; f++) s->lam1[f] = s->lam10[f] + t * s->dl1[f];
    for (size_t i = 0; i < 2 * s->ni; i++) s->lam2[i] = s->lam20[i] + t * s->x[i];
}

static bool angles_valid(const abf *s)
{
    for (size_t c = 0; c < 3 * s->nf; c++)
        if (!(s->alpha[c] > 0 && s->alpha[c] < M_PI)) return false;
    return true;
}

meshd_status meshd_abf_angles(const meshd_mesh *m, const meshd_adjacency *adj, const uint32_t *cstart,
                              const uint32_t *corner, const bool *boundary, size_t max_steps,
                              double *alpha, meshd_abf_report *rep, meshd_run *run)
{
    memset(rep, 0, sizeof *rep);
    abf s = {.m = m, .adj = adj, .nf = m->face_count, .nv = m->vertex_count};
    size_t nc = 3 * s.nf, slots = adj->start[s.nv];
    s.index = meshd_malloc_array(s.nv, sizeof *s.index);
    s.beta = meshd_malloc_array(nc, sizeof(double));
    s.linv = meshd_malloc_array(nc, sizeof(double));
    s.cot = meshd_malloc_array(nc, sizeof(double));
    s.logsin = meshd_malloc_array(nc, sizeof(double));
    s.g = meshd_malloc_array(nc, sizeof(double));
    s.lam1 = meshd_calloc(s.nf, sizeof(double));
    s.slot = meshd_malloc_array(nc, sizeof *s.slot);
    s.blk = meshd_malloc_array(slots ? 4 * (size_t)slots : 1, sizeof(double));
    double *c1 = meshd_malloc_array(s.nf, sizeof(double));
    meshd_status st = MESHD_OK;
    if (!s.index || !s.beta || !s.linv || !s.cot || !s.logsin || !s.g || !s.lam1 || !s.slot || !s.blk || !c1) {
        st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for the ABF++ angles");
        goto done;
    }
    for (size_t v = 0; v < s.nv; v++) s.index[v] = boundary[v] ? -1 : (int32_t)s.ni++;
    s.lam2 = meshd_calloc(2 * s.ni + 1, sizeof(double));
    s.c2 = meshd_malloc_array(2 * s.ni + 1, sizeof(double));
    s.dblk = meshd_malloc_array(4 * s.ni + 1, sizeof(double));
    s.rhs = meshd_malloc_array(2 * s.ni + 1, sizeof(double));
    s.x = meshd_malloc_array(2 * s.ni + 1, sizeof(double));
    s.lam20 = meshd_malloc_array(2 * s.ni + 1, sizeof(double));
    s.da = meshd_malloc_array(nc, sizeof(double));
    s.alpha0 = meshd_malloc_array(nc, sizeof(double));
    s.dl1 = meshd_malloc_array(s.nf, sizeof(double));
    s.lam10 = meshd_malloc_array(s.nf, sizeof(double));
    if (!s.lam2 || !s.c2 || !s.dblk || !s.rhs || !s.x || !s.lam20 || !s.da || !s.alpha0 || !s.dl1 || !s.lam10) {
        st = meshd_fail(run, MESHD_E_NOMEM, "parameterize: out of memory for the ABF++ system");
        goto done;
    }
    s.alpha = alpha;
    targets(&s, cstart, corner);
    memcpy(alpha, s.beta, nc * sizeof(double));
    if (s.ni > 0 && (st = make_pattern(&s, run))) goto done;
    double last = HUGE_VAL;
    rep->residual = residuals(&s, c1);
    for (;;) {
        if (!isfinite(rep->residual)) {
            st = meshd_fail(run, MESHD_E_SOLVER, "parameterize: the ABF++ angles are not finite after %zu steps",
                            rep->iterations);
            goto done;
        }
        if (rep->residual < TOLERANCE) {
            rep->converged = true;
            break;
        }
        if (rep->iterations == max_steps) {
            rep->converged = rep->residual < ACCEPTABLE;
            break;
        }
        if ((st = meshd_run_poll(run, rep->iterations, max_steps))) goto done;
        double r; /* the residual after this step, where the next one starts */
        if (s.ni == 0) { /* triangle constraints only: the diagonal system solves exactly */
            for (size_t f = 0; f < s.nf; f++) {
                double ls = s.linv[3 * f] + s.linv[3 * f + 1] + s.linv[3 * f + 2];
                for (int k = 0; k < 3; k++) s.alpha[3 * f + k] -= s.linv[3 * f + k] * c1[f] / ls;
            }
            r = residuals(&s, c1);
        } else {
            /* the reduced matrix changes little once the angles settle: its factor is kept
             * while a step still divides the residual by REUSE_GAIN (a chord step costs a
             * solve, a Newton step a factorization) */
            bool refactor = !s.ch || rep->residual > last / REUSE_GAIN;
            if ((st = step(&s, c1, refactor, &rep->t_factorize, run))) goto done;
            rep->factorizations += refactor;
            /* damped: a step is halved while it leaves (0, pi), or the residual grows more
             * than Newton's first steps do on the meshes here (x 2.3 on face); the check
             * that accepts a point leaves its residuals (cot, c1, g, c2) computed */
            memcpy(s.alpha0, s.alpha, nc * sizeof(double));
            memcpy(s.lam10, s.lam1, s.nf * sizeof(double));
            memcpy(s.lam20, s.lam2, 2 * s.ni * sizeof(double));
            double t = 1;
            for (int half = 0;; half++, t /= 2) {
                move(&s, t);
                if (half == MAX_HALVINGS) {
                    r = residuals(&s, c1);
                    break;
                }
                if (angles_valid(&s) && (r = residuals(&s, c1)) <= MAX_GROWTH * rep->residual) break;
            }
            rep->damped += t < 1;
        }
        last = rep->residual;
        rep->residual = r;
        rep->iterations++;
    }
    for (size_t c = 0; c < nc; c++) rep->energy += (alpha[c] - s.beta[c]) * (alpha[c] - s.beta[c]) / (s.beta[c] * s.beta[c]);
done:
    meshd_free(s.index);
    meshd_free(s.beta);
    meshd_free(s.linv);
    meshd_free(s.cot);
    meshd_free(s.logsin);
    meshd_free(s.g);
    meshd_free(s.lam1);
    meshd_free(s.lam2);
    meshd_free(s.c2);
    meshd_free(s.slot);
    meshd_free(s.blk);
    meshd_free(s.dblk);
    meshd_free(s.rhs);
    meshd_free(s.x);
    meshd_free(s.lam20);
    meshd_free(s.da);
    meshd_free(s.alpha0);
    meshd_free(s.dl1);
    meshd_free(s.lam10);
    meshd_free(c1);
    meshd_sparse_free(s.a);
    meshd_cholesky_free(s.ch);
    return st;
}
