/* sparse: CHOLMOD / SPQR / UMFPACK behind one small API (see sparse.h).
 *
 * Error routing: CHOLMOD's error handler has no user pointer, so it records the first
 * error (and the first warning) of the current call in a thread-local slot, which each
 * wrapper clears before calling into SuiteSparse and reads afterwards, together with
 * Common->status and the return value, to fill the run's error slot with the wrapper's
 * context. Warnings that matter (not positive definite, rank deficient) are checked
 * explicitly on the results (L->minor, the SPQR rank estimate), never inferred from the
 * handler. Nothing in here prints: Common->print = 0 and SuiteSparse_config.printf_func
 * is NULL.
 *
 * Commons: each factor object owns its cholmod_common (its workspace survives between
 * factorize and solve). Matrix operations (conversion, products, transpose, add, free)
 * use a short-lived cholmod_common on the stack, which allocates nothing until used. */
#include "solve/sparse.h"

#include <dlfcn.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <SuiteSparseQR_C.h>
#include <cholmod.h>
#include <umfpack.h>

#include "alloc.h"

typedef SuiteSparse_long ss_long;

/* OpenBLAS entry points (libopenblas is linked; its cblas.h is not on the include path
 * without clashing with the reference one, so declare them here). */
extern void openblas_set_num_threads(int num_threads);
extern int openblas_get_num_threads(void);
extern char *openblas_get_config(void);
extern char *openblas_get_corename(void);

/* ---- once-only setup ------------------------------------------------------------- */

static pthread_once_t setup_once = PTHREAD_ONCE_INIT;
static char blas_name[128] = "unknown BLAS";

/* Name the library that a call to dgemm_ from CHOLMOD resolves to (the global symbol
 * scope, the same lookup CHOLMOD's PLT does). */
static void describe_blas(void)
{
    void *f = dlsym(RTLD_DEFAULT, "dgemm_");
    Dl_info info;
    if (!f || !dladdr(f, &info) || !info.dli_fname) return;
    char real[PATH_MAX];
    const char *path = realpath(info.dli_fname, real) ? real : info.dli_fname;
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    if (strstr(path, "openblas")) {
        /* openblas_get_config(): "OpenBLAS 0.3.21 NO_AFFINITY Haswell MAX_THREADS=64" */
        char version[32] = "";
        const char *cfg = openblas_get_config();
        if (cfg && strncmp(cfg, "OpenBLAS ", 9) == 0) sscanf(cfg + 9, "%31s", version);
        const char *core = openblas_get_corename();
        int threads = openblas_get_num_threads();
        snprintf(blas_name, sizeof blas_name, "OpenBLAS %s %s (%d thread%s)", version,
                 core ? core : "", threads, threads == 1 ? "" : "s");
    } else if (strstr(path, "/blas/")) {
        snprintf(blas_name, sizeof blas_name, "reference BLAS (%.64s)", base);
    } else {
        snprintf(blas_name, sizeof blas_name, "BLAS from %.64s", base);
    }
}

static void setup(void)
{
    /* SuiteSparse 5.12 reads these on every allocation; set once, before any use. */
    SuiteSparse_config.malloc_func = meshd_malloc;
    SuiteSparse_config.calloc_func = meshd_calloc;
    SuiteSparse_config.realloc_func = meshd_realloc;
    SuiteSparse_config.free_func = meshd_free;
    SuiteSparse_config.printf_func = NULL;
    /* Worker threads each run their own solves: BLAS threads would multiply. */
    openblas_set_num_threads(1);
    describe_blas();
}

void meshd_sparse_init(void)
{
    pthread_once(&setup_once, setup);
}

/* CHOLMOD 3.0 (SuiteSparse 5.12 as Debian builds it) opens an OpenMP region of 4 threads
 * (its compiled-in CHOLMOD_OMP_NUM_THREADS, which omp_set_num_threads does not override)
 * several times per supernode of a supernodal factorization. meshd wants none of those
 * threads: each worker runs its own solves. Limiting libgomp (max-active-levels 0) keeps
 * the regions on the calling thread but still costs a futex system call per region —
 * 160,000 of them for ABF++ on face, half of every supernodal factorization's time.
 * So meshd defines GOMP_parallel, the entry point GCC compiles `#pragma omp parallel` to:
 * the dynamic linker binds libcholmod's call to the executable's definition before
 * libgomp's, and the region's body runs here, on the calling thread, outside any team.
 * CHOLMOD's regions are all `parallel for` with static schedules (it imports only
 * GOMP_parallel, omp_get_num_threads and omp_get_thread_num), whose bodies ask the team
 * size and, with no team, get 1 thread number 0: the whole loop, in order, as a serial
 * build of CHOLMOD runs it. Outputs are byte-identical; tests/unit/test_sparse.c checks
 * that the binding holds and that no thread is started. */
void GOMP_parallel(void (*body)(void *), void *data, unsigned num_threads, unsigned flags);
void GOMP_parallel(void (*body)(void *), void *data, unsigned num_threads, unsigned flags)
{
    (void)num_threads;
    (void)flags;
    body(data);
}

const char *meshd_sparse_blas_name(void)
{
    meshd_sparse_init();
    return blas_name;
}

/* ---- error routing --------------------------------------------------------------- */

static _Thread_local struct {
    int status;        /* first error (< 0), else first warning (> 0), else 0 */
    char message[192];
} ss_err;

static void on_cholmod_error(int status, const char *file, int line, const char *message)
{
    if (ss_err.status < 0 || (ss_err.status > 0 && status > 0)) return;
    const char *base = file ? strrchr(file, '/') : NULL;
    base = base ? base + 1 : (file ? file : "?");
    snprintf(ss_err.message, sizeof ss_err.message, "%s (%s:%d)", message ? message : "",
             base, line);
    ss_err.status = status;
}

static void ss_reset(void)
{
    ss_err.status = 0;
    ss_err.message[0] = 0;
}

static void ss_start(cholmod_common *c)
{
    meshd_sparse_init();
    cholmod_l_start(c);
    c->print = 0;
    c->error_handler = on_cholmod_error;
    /* AMD only, never METIS (it aborts the process when malloc fails). */
    c->nmethods = 1;
    c->method[0].ordering = CHOLMOD_AMD;
    c->postorder = 1;
    c->quick_return_if_not_posdef = 1;
    /* LL^T also when simplicial (the default LDL^T accepts indefinite matrices) */
    c->final_ll = 1;
    c->useGPU = 0;
    c->SPQR_nthreads = 1;
}

/* Record the failure of a CHOLMOD/SPQR call in run, with the wrapper's context. */
static meshd_status ss_fail(meshd_run *run, const cholmod_common *c, const char *what)
{
    int s = ss_err.status < 0 ? ss_err.status : c->status;
    meshd_status code;
    const char *why;
    switch (s) {
    case CHOLMOD_OUT_OF_MEMORY: code = MESHD_E_NOMEM; why = "out of memory"; break;
    case CHOLMOD_TOO_LARGE: code = MESHD_E_NOMEM; why = "problem too large"; break;
    case CHOLMOD_INVALID: code = MESHD_E_INTERNAL; why = "invalid input"; break;
    case CHOLMOD_NOT_INSTALLED: code = MESHD_E_INTERNAL; why = "method not installed"; break;
    case CHOLMOD_OK: code = MESHD_E_INTERNAL; why = "failed without a status"; break;
    default: code = MESHD_E_SOLVER; why = "solver failure"; break;
    }
    return meshd_fail(run, code, "%s: %s [SuiteSparse status %d: %s]", what, why, s,
                      ss_err.message[0] ? ss_err.message : "no message");
}

/* Check cancel and deadline between phases without moving the caller's progress. */
static meshd_status poll_run(meshd_run *run)
{
    if (!run) return MESHD_OK;
    meshd_progress_fn saved = run->progress;
    run->progress = NULL;
    meshd_status st = meshd_run_poll(run, 0, 1);
    run->progress = saved;
    return st;
}

/* ---- helpers --------------------------------------------------------------------- */

static cholmod_dense dense_view(const double *x, size_t nrow, size_t ncol)
{
    cholmod_dense d;
    memset(&d, 0, sizeof d);
    d.nrow = nrow;
    d.ncol = ncol;
    d.nzmax = nrow * ncol;
    d.d = nrow;
    d.x = (void *)x; /* CHOLMOD takes inputs as non-const; it does not write them */
    d.xtype = CHOLMOD_REAL;
    d.dtype = CHOLMOD_DOUBLE;
    return d;
}

static bool all_finite(const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return false;
    return true;
}

/* The smallest pivot ratio (min |pivot| / max |pivot|: UMFPACK's rcond, CHOLMOD's
 * cholmod_rcond) accepted as nonsingular for an n x n matrix. Measured on grid Laplacians
 * from 25 to 90000 unknowns: singular ones leave roundoff pivots with a ratio of about
 * 0.1 n eps (1.5e-12 at n = 90000); nonsingular ones, even with 1000:1 weights, stay
 * above 1e-4. 10 n eps sits between with a wide margin on both sides. */
static double min_pivot_ratio(size_t n)
{
    return 10.0 * (double)n * DBL_EPSILON;
}

/* n * k doubles without overflow of the byte count. */
static bool block_fits(size_t n, size_t k)
{
    return k == 0 || n <= SIZE_MAX / sizeof(double) / k;
}

/* ---- triplets -------------------------------------------------------------------- */

struct meshd_triplets {
    size_t nrow, ncol;
    size_t count, cap;
    uint32_t *row, *col;
    double *val;
    meshd_status status;   /* first failure of _add, sticky until _clear */
    char message[160];
};

meshd_triplets *meshd_triplets_create(size_t nrow, size_t ncol, size_t capacity_hint,
                                      meshd_run *run)
{
    if (nrow > UINT32_MAX || ncol > UINT32_MAX) {
        meshd_fail(run, MESHD_E_LIMIT, "triplets: %zu x %zu matrix is too large", nrow, ncol);
        return NULL;
    }
    meshd_triplets *t = meshd_calloc(1, sizeof *t);
    if (!t) goto nomem;
    t->nrow = nrow;
    t->ncol = ncol;
    if (capacity_hint < 16) capacity_hint = 16;
    t->row = meshd_malloc_array(capacity_hint, sizeof *t->row);
    t->col = meshd_malloc_array(capacity_hint, sizeof *t->col);
    t->val = meshd_malloc_array(capacity_hint, sizeof *t->val);
    if (!t->row || !t->col || !t->val) goto nomem;
    t->cap = capacity_hint;
    return t;
nomem:
    meshd_triplets_free(t);
    meshd_fail(run, MESHD_E_NOMEM, "triplets: out of memory for %zu entries", capacity_hint);
    return NULL;
}

static meshd_status triplets_record(meshd_triplets *t, meshd_status code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static meshd_status triplets_record(meshd_triplets *t, meshd_status code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(t->message, sizeof t->message, fmt, ap);
    va_end(ap);
    t->status = code;
    return code;
}

static bool triplets_grow(meshd_triplets *t)
{
    if (t->cap > SIZE_MAX / 2 / sizeof(double)) return false;
    size_t cap = 2 * t->cap;
    /* the arrays may end up larger than cap on a partial failure: harmless */
    uint32_t *r = meshd_realloc(t->row, cap * sizeof *r);
    if (!r) return false;
    t->row = r;
    uint32_t *c = meshd_realloc(t->col, cap * sizeof *c);
    if (!c) return false;
    t->col = c;
    double *v = meshd_realloc(t->val, cap * sizeof *v);
    if (!v) return false;
    t->val = v;
    t->cap = cap;
    return true;
}

meshd_status meshd_triplets_add(meshd_triplets *t, size_t i, size_t j, double x)
{
    if (t->status != MESHD_OK) return t->status;
    if (i >= t->nrow || j >= t->ncol)
        return triplets_record(t, MESHD_E_INTERNAL, "entry (%zu, %zu) = %g is outside the matrix",
                               i, j, x);
    if (!isfinite(x))
        return triplets_record(t, MESHD_E_SOLVER, "entry (%zu, %zu) is not finite (%g)", i, j, x);
    if (t->count == t->cap && !triplets_grow(t))
        return triplets_record(t, MESHD_E_NOMEM, "out of memory growing past %zu entries",
                               t->count);
    t->row[t->count] = (uint32_t)i;
    t->col[t->count] = (uint32_t)j;
    t->val[t->count] = x;
    t->count++;
    return MESHD_OK;
}

size_t meshd_triplets_count(const meshd_triplets *t)
{
    return t->count;
}

void meshd_triplets_clear(meshd_triplets *t)
{
    t->count = 0;
    t->status = MESHD_OK;
    t->message[0] = 0;
}

void meshd_triplets_free(meshd_triplets *t)
{
    if (!t) return;
    meshd_free(t->row);
    meshd_free(t->col);
    meshd_free(t->val);
    meshd_free(t);
}

/* ---- sparse matrices ------------------------------------------------------------- */

struct meshd_sparse {
    cholmod_sparse *m; /* packed, sorted, real, CHOLMOD_LONG; stype 0 or 1 (upper) */
};

/* Wrap a CHOLMOD matrix (taking ownership, also on failure). */
static meshd_status wrap(cholmod_sparse *m, cholmod_common *c, meshd_sparse **out,
                         meshd_run *run, const char *what)
{
    meshd_sparse *a = meshd_malloc(sizeof *a);
    if (!a) {
        cholmod_l_free_sparse(&m, c);
        return meshd_fail(run, MESHD_E_NOMEM, "%s: out of memory", what);
    }
    a->m = m;
    *out = a;
    return MESHD_OK;
}

/* A copy with both triangles stored (stype 0). */
static cholmod_sparse *copy_general(cholmod_sparse *m, cholmod_common *c)
{
    return m->stype ? cholmod_l_copy(m, 0, 1, c) : cholmod_l_copy_sparse(m, c);
}

/* Triplets to CSC: bucket by row (stable, so duplicates keep their insertion order), then
 * sweep the rows in order into the columns, so each column comes out sorted and the
 * duplicates of an entry arrive one after another and are summed in place. */
static meshd_status convert(const meshd_triplets *t, int stype, meshd_sparse **out,
                            meshd_run *run, const char *what)
{
    meshd_status st = MESHD_OK;
    cholmod_common c;
    cholmod_sparse *m = NULL;
    size_t *rowptr = NULL, *mark = NULL, *next = NULL;
    uint32_t *bcol = NULL;
    double *bval = NULL;
    ss_start(&c);

    if (t->status != MESHD_OK) {
        st = meshd_fail(run, t->status, "%s: %s", what, t->message);
        goto done;
    }
    if (stype && t->nrow != t->ncol) {
        st = meshd_fail(run, MESHD_E_INTERNAL, "%s: a symmetric matrix must be square (%zu x %zu)",
                        what, t->nrow, t->ncol);
        goto done;
    }
    if ((st = poll_run(run)) != MESHD_OK) goto done;

    size_t nrow = t->nrow, ncol = t->ncol, kept = 0;
    for (size_t e = 0; e < t->count; e++)
        if (!stype || t->row[e] <= t->col[e]) kept++;

    rowptr = meshd_calloc(nrow + 1, sizeof *rowptr);
    mark = meshd_calloc(ncol + 1, sizeof *mark);
    next = meshd_calloc(ncol + 1, sizeof *next);
    bcol = meshd_malloc_array(kept, sizeof *bcol);
    bval = meshd_malloc_array(kept, sizeof *bval);
    if (!rowptr || !mark || !next || !bcol || !bval) {
        st = meshd_fail(run, MESHD_E_NOMEM, "%s: out of memory for %zu entries", what, kept);
        goto done;
    }

    for (size_t e = 0; e < t->count; e++)
        if (!stype || t->row[e] <= t->col[e]) rowptr[t->row[e] + 1]++;
    for (size_t i = 0; i < nrow; i++) rowptr[i + 1] += rowptr[i];
    for (size_t e = 0; e < t->count; e++) {
        if (stype && t->row[e] > t->col[e]) continue;
        size_t pos = rowptr[t->row[e]]++;
        bcol[pos] = t->col[e];
        bval[pos] = t->val[e];
    }
    /* rowptr[i] is now the end of row i (= start of row i + 1) */

    /* distinct entries per column; mark[j] = 1 + the last row seen in column j */
    size_t unique = 0;
    for (size_t i = 0, p = 0; i < nrow; i++) {
        for (; p < rowptr[i]; p++) {
            size_t j = bcol[p];
            if (mark[j] != i + 1) {
                mark[j] = i + 1;
                next[j]++;
                unique++;
            }
        }
    }

    ss_reset();
    m = cholmod_l_allocate_sparse(nrow, ncol, unique, 1, 1, stype, CHOLMOD_REAL, &c);
    if (!m) {
        st = ss_fail(run, &c, what);
        goto done;
    }
    ss_long *mp = m->p, *mi = m->i;
    double *mx = m->x;
    mp[0] = 0;
    for (size_t j = 0; j < ncol; j++) {
        mp[j + 1] = mp[j] + (ss_long)next[j];
        next[j] = (size_t)mp[j];
        mark[j] = 0;
    }
    for (size_t i = 0, p = 0; i < nrow; i++) {
        for (; p < rowptr[i]; p++) {
            size_t j = bcol[p];
            if (mark[j] != i + 1) {
                mark[j] = i + 1;
                mi[next[j]] = (ss_long)i;
                mx[next[j]] = bval[p];
                next[j]++;
            } else {
                mx[next[j] - 1] += bval[p];
            }
        }
    }
    st = wrap(m, &c, out, run, what);
    m = NULL;

done:
    cholmod_l_free_sparse(&m, &c);
    meshd_free(rowptr);
    meshd_free(mark);
    meshd_free(next);
    meshd_free(bcol);
    meshd_free(bval);
    cholmod_l_finish(&c);
    return st;
}

meshd_status meshd_sparse_create_csc(size_t nrow, size_t ncol, size_t nnz, bool symmetric,
                                    meshd_sparse **out, meshd_csc *csc, meshd_run *run)
{
    _Static_assert(sizeof(ss_long) == sizeof(int64_t), "CHOLMOD_LONG indices are 64-bit");
    if (symmetric && nrow != ncol)
        return meshd_fail(run, MESHD_E_INTERNAL, "sparse matrix: a symmetric matrix must be square (%zu x %zu)",
                          nrow, ncol);
    cholmod_common c;
    ss_start(&c);
    ss_reset();
    cholmod_sparse *m = cholmod_l_allocate_sparse(nrow, ncol, nnz, 1, 1, symmetric ? 1 : 0,
                                                  CHOLMOD_REAL, &c);
    meshd_status st;
    if (!m) {
        st = ss_fail(run, &c, "sparse matrix");
    } else {
        memset(m->p, 0, (ncol + 1) * sizeof(ss_long));
        memset(m->x, 0, nnz * sizeof(double));
        *csc = (meshd_csc){.colptr = m->p, .rowind = m->i, .values = m->x};
        st = wrap(m, &c, out, run, "sparse matrix");
    }
    cholmod_l_finish(&c);
    return st;
}

meshd_status meshd_sparse_from_triplets(const meshd_triplets *t, meshd_sparse **out,
                                        meshd_run *run)
{
    return convert(t, 0, out, run, "sparse matrix from triplets");
}

meshd_status meshd_sparse_from_triplets_sym(const meshd_triplets *t, meshd_sparse **out,
                                            meshd_run *run)
{
    return convert(t, 1, out, run, "symmetric sparse matrix from triplets");
}

void meshd_sparse_free(meshd_sparse *a)
{
    if (!a) return;
    cholmod_common c;
    ss_start(&c);
    cholmod_l_free_sparse(&a->m, &c);
    cholmod_l_finish(&c);
    meshd_free(a);
}

size_t meshd_sparse_nrow(const meshd_sparse *a)
{
    return a->m->nrow;
}

size_t meshd_sparse_ncol(const meshd_sparse *a)
{
    return a->m->ncol;
}

size_t meshd_sparse_nnz(const meshd_sparse *a)
{
    return (size_t)((const ss_long *)a->m->p)[a->m->ncol];
}

bool meshd_sparse_is_symmetric(const meshd_sparse *a)
{
    return a->m->stype != 0;
}

double meshd_sparse_get(const meshd_sparse *a, size_t i, size_t j)
{
    const cholmod_sparse *m = a->m;
    if (i >= m->nrow || j >= m->ncol) return 0;
    if (m->stype > 0 && i > j) {
        size_t s = i;
        i = j;
        j = s;
    }
    const ss_long *mp = m->p, *mi = m->i;
    const double *mx = m->x;
    ss_long lo = mp[j], hi = mp[j + 1];
    while (lo < hi) {
        ss_long mid = lo + (hi - lo) / 2;
        if ((size_t)mi[mid] < i) lo = mid + 1;
        else hi = mid;
    }
    return lo < mp[j + 1] && (size_t)mi[lo] == i ? mx[lo] : 0;
}

meshd_status meshd_sparse_multiply(const meshd_sparse *a, bool transpose, const double *x,
                                   size_t k, double *y, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    size_t nx = transpose ? a->m->nrow : a->m->ncol;
    size_t ny = transpose ? a->m->ncol : a->m->nrow;
    double *tmp = NULL;
    cholmod_common c;
    ss_start(&c);
    if (k == 0 || ny == 0) goto done;
    if (!block_fits(nx, k) || !block_fits(ny, k) ||
        !(tmp = meshd_calloc(ny * k, sizeof *tmp))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "sparse multiply: out of memory for %zu x %zu",
                        ny, k);
        goto done;
    }
    cholmod_dense xv = dense_view(x, nx, k), yv = dense_view(tmp, ny, k);
    double one[2] = {1, 0}, zero[2] = {0, 0};
    ss_reset();
    if (!cholmod_l_sdmult(a->m, transpose, one, zero, &xv, &yv, &c)) {
        st = ss_fail(run, &c, "sparse multiply");
        goto done;
    }
    memcpy(y, tmp, ny * k * sizeof *y);
done:
    meshd_free(tmp);
    cholmod_l_finish(&c);
    return st;
}

meshd_status meshd_sparse_transpose(const meshd_sparse *a, meshd_sparse **out,
                                    meshd_run *run)
{
    meshd_status st;
    cholmod_common c;
    ss_start(&c);
    ss_reset();
    cholmod_sparse *r = a->m->stype ? cholmod_l_copy_sparse(a->m, &c)
                                    : cholmod_l_transpose(a->m, 1, &c);
    if (r) st = wrap(r, &c, out, run, "sparse transpose");
    else st = ss_fail(run, &c, "sparse transpose");
    cholmod_l_finish(&c);
    return st;
}

meshd_status meshd_sparse_ata(const meshd_sparse *a, meshd_sparse **out, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    cholmod_sparse *full = NULL, *at = NULL, *r = NULL;
    cholmod_common c;
    ss_start(&c);
    if ((st = poll_run(run)) != MESHD_OK) goto done;
    ss_reset();
    cholmod_sparse *g = a->m;
    if (g->stype && !(g = full = cholmod_l_copy(a->m, 0, 1, &c))) goto fail;
    if (!(at = cholmod_l_transpose(g, 1, &c))) goto fail;
    /* stype 1: CHOLMOD keeps only the upper triangle of the product */
    if (!(r = cholmod_l_ssmult(at, g, 1, 1, 1, &c))) goto fail;
    st = wrap(r, &c, out, run, "A^T A");
    r = NULL;
    goto done;
fail:
    st = ss_fail(run, &c, "A^T A");
done:
    cholmod_l_free_sparse(&full, &c);
    cholmod_l_free_sparse(&at, &c);
    cholmod_l_free_sparse(&r, &c);
    cholmod_l_finish(&c);
    return st;
}

meshd_status meshd_sparse_add(const meshd_sparse *a, double s, const meshd_sparse *b,
                              meshd_sparse **out, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    cholmod_sparse *fa = NULL, *fb = NULL, *r = NULL;
    cholmod_common c;
    ss_start(&c);
    if (a->m->nrow != b->m->nrow || a->m->ncol != b->m->ncol) {
        st = meshd_fail(run, MESHD_E_INTERNAL, "sparse add: %zu x %zu plus %zu x %zu",
                        a->m->nrow, a->m->ncol, b->m->nrow, b->m->ncol);
        goto done;
    }
    if (!isfinite(s)) {
        st = meshd_fail(run, MESHD_E_INTERNAL, "sparse add: scale %g is not finite", s);
        goto done;
    }
    ss_reset();
    cholmod_sparse *ma = a->m, *mb = b->m;
    if (ma->stype != mb->stype) {
        /* mixed storage: add the full matrices */
        if (ma->stype && !(ma = fa = copy_general(a->m, &c))) goto fail;
        if (mb->stype && !(mb = fb = copy_general(b->m, &c))) goto fail;
    }
    double alpha[2] = {1, 0}, beta[2] = {s, 0};
    if (!(r = cholmod_l_add(ma, mb, alpha, beta, 1, 1, &c))) goto fail;
    st = wrap(r, &c, out, run, "sparse add");
    r = NULL;
    goto done;
fail:
    st = ss_fail(run, &c, "sparse add");
done:
    cholmod_l_free_sparse(&fa, &c);
    cholmod_l_free_sparse(&fb, &c);
    cholmod_l_free_sparse(&r, &c);
    cholmod_l_finish(&c);
    return st;
}

/* FNV-1a over the pattern: refactorization must see the pattern it analyzed. */
static uint64_t pattern_hash(const cholmod_sparse *m)
{
    uint64_t h = 1469598103934665603ull;
    const ss_long *mp = m->p, *mi = m->i;
    size_t nnz = (size_t)mp[m->ncol];
    h = (h ^ (uint64_t)m->nrow) * 1099511628211ull;
    h = (h ^ (uint64_t)(m->stype + 2)) * 1099511628211ull;
    for (size_t j = 0; j <= m->ncol; j++) h = (h ^ (uint64_t)mp[j]) * 1099511628211ull;
    for (size_t p = 0; p < nnz; p++) h = (h ^ (uint64_t)mi[p]) * 1099511628211ull;
    return h;
}

/* ---- Cholesky -------------------------------------------------------------------- */

struct meshd_cholesky {
    cholmod_common c;
    cholmod_factor *L;
    size_t n, nnz;
    uint64_t pattern;
    double flops;     /* of one numeric factorization, from the analysis */
    bool factored;
    const char *what; /* context for messages: "Cholesky" or the least-squares path */
};

static meshd_status cholesky_analyze(const meshd_sparse *a, const char *what,
                                     meshd_cholesky **out, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    meshd_cholesky *ch = NULL;
    if (!a->m->stype || a->m->nrow != a->m->ncol || a->m->nrow == 0) {
        st = meshd_fail(run, MESHD_E_INTERNAL,
                        "%s: needs a non-empty matrix stored as symmetric (%zu x %zu, %s)", what,
                        a->m->nrow, a->m->ncol, a->m->stype ? "symmetric" : "general");
        goto done;
    }
    if ((st = poll_run(run)) != MESHD_OK) goto done;
    if (!(ch = meshd_calloc(1, sizeof *ch))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "%s: out of memory", what);
        goto done;
    }
    ss_start(&ch->c);
    ch->n = a->m->nrow;
    ch->nnz = meshd_sparse_nnz(a);
    ch->pattern = pattern_hash(a->m);
    ch->what = what;
    ss_reset();
    if (!(ch->L = cholmod_l_analyze(a->m, &ch->c))) {
        st = ss_fail(run, &ch->c, what);
        goto done;
    }
    ch->flops = ch->c.fl;
    *out = ch;
    ch = NULL;
done:
    meshd_cholesky_free(ch);
    return st;
}

meshd_status meshd_cholesky_analyze(const meshd_sparse *a, meshd_cholesky **out,
                                    meshd_run *run)
{
    return cholesky_analyze(a, "Cholesky", out, run);
}

meshd_status meshd_cholesky_factorize(meshd_cholesky *ch, const meshd_sparse *a,
                                      meshd_run *run)
{
    meshd_status st;
    const char *what = ch->what;
    ch->factored = false;
    if (a->m->nrow != ch->n || a->m->ncol != ch->n || meshd_sparse_nnz(a) != ch->nnz ||
        pattern_hash(a->m) != ch->pattern) {
        return meshd_fail(run, MESHD_E_INTERNAL,
                          "%s factorize: the matrix (%zu x %zu, %zu entries) does not have the "
                          "analyzed pattern (%zu x %zu, %zu entries)",
                          what, a->m->nrow, a->m->ncol, meshd_sparse_nnz(a), ch->n, ch->n, ch->nnz);
    }
    if ((st = poll_run(run)) != MESHD_OK) return st;
    ss_reset();
    int ok = cholmod_l_factorize(a->m, ch->L, &ch->c);
    if (!ok || ch->c.status < CHOLMOD_OK) return ss_fail(run, &ch->c, what);
    if (ch->c.status == CHOLMOD_NOT_POSDEF || (size_t)ch->L->minor < ch->n) {
        return meshd_fail(run, MESHD_E_SOLVER,
                          "%s: the matrix is not positive definite (the factorization broke "
                          "down at pivot %zu of %zu)",
                          what, (size_t)ch->L->minor + 1, ch->n);
    }
    double rcond = cholmod_l_rcond(ch->L, &ch->c);
    if (!(rcond >= min_pivot_ratio(ch->n))) {
        return meshd_fail(run, MESHD_E_SOLVER,
                          "%s: the matrix is numerically singular, not positive definite "
                          "(pivot ratio %.3g)",
                          what, rcond);
    }
    ch->factored = true;
    return MESHD_OK;
}

meshd_status meshd_cholesky_solve(meshd_cholesky *ch, const double *b, size_t k, double *x,
                                  meshd_run *run)
{
    meshd_status st = MESHD_OK;
    cholmod_dense *xd = NULL;
    if (!ch->factored)
        return meshd_fail(run, MESHD_E_INTERNAL, "%s solve: no valid factorization", ch->what);
    if (k == 0) return MESHD_OK;
    if (!block_fits(ch->n, k))
        return meshd_fail(run, MESHD_E_NOMEM, "%s solve: %zu x %zu is too large", ch->what,
                          ch->n, k);
    if ((st = poll_run(run)) != MESHD_OK) return st;
    cholmod_dense bv = dense_view(b, ch->n, k);
    ss_reset();
    if (!(xd = cholmod_l_solve(CHOLMOD_A, ch->L, &bv, &ch->c))) {
        st = ss_fail(run, &ch->c, ch->what);
        goto done;
    }
    if (!all_finite(xd->x, ch->n * k)) {
        st = meshd_fail(run, MESHD_E_SOLVER, "%s solve: the solution is not finite", ch->what);
        goto done;
    }
    memcpy(x, xd->x, ch->n * k * sizeof *x);
done:
    cholmod_l_free_dense(&xd, &ch->c);
    return st;
}

size_t meshd_cholesky_n(const meshd_cholesky *ch)
{
    return ch->n;
}

size_t meshd_cholesky_factor_nnz(const meshd_cholesky *ch)
{
    if (!ch->factored) return 0;
    const cholmod_factor *L = ch->L;
    if (L->is_super) return L->xsize; /* includes the zeros of supernodal amalgamation */
    const ss_long *lnz = L->nz;
    size_t total = 0;
    for (size_t j = 0; j < L->n; j++) total += (size_t)lnz[j];
    return total;
}

meshd_status meshd_cholesky_copy(const meshd_cholesky *ch, meshd_cholesky **out, meshd_run *run)
{
    meshd_cholesky *cp = meshd_calloc(1, sizeof *cp);
    if (!cp) return meshd_fail(run, MESHD_E_NOMEM, "%s: out of memory for a copy", ch->what);
    ss_start(&cp->c);
    cp->n = ch->n, cp->nnz = ch->nnz, cp->pattern = ch->pattern, cp->what = ch->what;
    cp->flops = ch->flops;
    cp->factored = ch->factored;
    ss_reset();
    /* cholmod_l_copy_factor does not modify its input */
    if (!(cp->L = cholmod_l_copy_factor((cholmod_factor *)ch->L, &cp->c))) {
        meshd_status st = ss_fail(run, &cp->c, ch->what);
        meshd_cholesky_free(cp);
        return st;
    }
    *out = cp;
    return MESHD_OK;
}

double meshd_cholesky_flops(const meshd_cholesky *ch)
{
    return ch->flops;
}

size_t meshd_cholesky_bytes(const meshd_cholesky *ch)
{
    const cholmod_factor *L = ch->L;
    size_t b = sizeof *ch + 4 * L->n * sizeof(ss_long); /* perm, column counts and the like */
    if (L->is_super)
        b += L->xsize * sizeof(double) + L->ssize * sizeof(ss_long) + 3 * L->nsuper * sizeof(ss_long);
    else
        b += L->nzmax * (sizeof(double) + sizeof(ss_long)) + 4 * L->n * sizeof(ss_long);
    return b;
}

void meshd_cholesky_free(meshd_cholesky *ch)
{
    if (!ch) return;
    cholmod_l_free_factor(&ch->L, &ch->c);
    cholmod_l_finish(&ch->c);
    meshd_free(ch);
}

/* ---- least squares --------------------------------------------------------------- */

struct meshd_lsq {
    meshd_lsq_method method;
    size_t m, n;
    cholmod_common c;                  /* QR */
    SuiteSparseQR_C_factorization *qr; /* QR */
    meshd_sparse *a;                   /* normal equations: copy of A for A^T b */
    meshd_cholesky *ch;                /* normal equations: factor of A^T A */
};

static meshd_status lsq_factor_qr(meshd_lsq *ls, const meshd_sparse *a, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    cholmod_sparse *full = NULL;
    cholmod_sparse *m = a->m;
    ss_reset();
    if (m->stype && !(m = full = copy_general(a->m, &ls->c))) {
        st = ss_fail(run, &ls->c, "least squares (QR)");
        goto done;
    }
    /* SPQR's default strategy minus METIS: COLAMD on A, or AMD on A^T A when very tall */
    int ordering = ls->m <= 2 * ls->n ? SPQR_ORDERING_COLAMD : SPQR_ORDERING_AMD;
    if (!(ls->qr = SuiteSparseQR_C_factorize(ordering, SPQR_DEFAULT_TOL, m, &ls->c))) {
        st = ss_fail(run, &ls->c, "least squares (QR)");
        goto done;
    }
    ss_long rank = ls->c.SPQR_istat[4];
    if (rank < (ss_long)ls->n) {
        st = meshd_fail(run, MESHD_E_SOLVER,
                        "least squares (QR): the matrix is rank deficient (rank estimate %ld of "
                        "%zu columns)",
                        (long)rank, ls->n);
        goto done;
    }
done:
    cholmod_l_free_sparse(&full, &ls->c);
    return st;
}

static meshd_status lsq_factor_normal(meshd_lsq *ls, const meshd_sparse *a, meshd_run *run)
{
    static const char what[] = "least squares (normal equations A^T A)";
    meshd_status st;
    meshd_sparse *ata = NULL;
    cholmod_sparse *copy = NULL;
    ss_reset();
    if (!(copy = copy_general(a->m, &ls->c))) {
        st = ss_fail(run, &ls->c, what);
        goto done;
    }
    if ((st = wrap(copy, &ls->c, &ls->a, run, what)) != MESHD_OK) goto done;
    if ((st = meshd_sparse_ata(a, &ata, run)) != MESHD_OK) goto done;
    if ((st = cholesky_analyze(ata, what, &ls->ch, run)) != MESHD_OK) goto done;
    st = meshd_cholesky_factorize(ls->ch, ata, run);
done:
    meshd_sparse_free(ata);
    return st;
}

meshd_status meshd_lsq_factor(const meshd_sparse *a, meshd_lsq_method method,
                              meshd_lsq **out, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    meshd_lsq *ls = NULL;
    size_t m = a->m->nrow, n = a->m->ncol;
    if (method != MESHD_LSQ_QR && method != MESHD_LSQ_NORMAL) {
        st = meshd_fail(run, MESHD_E_INTERNAL, "least squares: unknown method %d", (int)method);
        goto done;
    }
    if (n == 0) {
        st = meshd_fail(run, MESHD_E_INTERNAL, "least squares: no unknowns");
        goto done;
    }
    if (m < n) {
        st = meshd_fail(run, MESHD_E_SOLVER,
                        "least squares: underdetermined system (%zu equations, %zu unknowns)", m,
                        n);
        goto done;
    }
    if ((st = poll_run(run)) != MESHD_OK) goto done;
    if (!(ls = meshd_calloc(1, sizeof *ls))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "least squares: out of memory");
        goto done;
    }
    ss_start(&ls->c);
    ls->method = method;
    ls->m = m;
    ls->n = n;
    st = method == MESHD_LSQ_QR ? lsq_factor_qr(ls, a, run) : lsq_factor_normal(ls, a, run);
    if (st != MESHD_OK) goto done;
    *out = ls;
    ls = NULL;
done:
    meshd_lsq_free(ls);
    return st;
}

meshd_status meshd_lsq_solve(meshd_lsq *ls, const double *b, size_t k, double *x,
                             meshd_run *run)
{
    meshd_status st = MESHD_OK;
    cholmod_dense *qtb = NULL, *xd = NULL;
    double *atb = NULL;
    if (k == 0) return MESHD_OK;
    if (!block_fits(ls->m, k))
        return meshd_fail(run, MESHD_E_NOMEM, "least squares solve: %zu x %zu is too large",
                          ls->m, k);
    if ((st = poll_run(run)) != MESHD_OK) return st;
    if (ls->method == MESHD_LSQ_NORMAL) {
        if (!(atb = meshd_malloc_array(ls->n * k, sizeof *atb))) {
            st = meshd_fail(run, MESHD_E_NOMEM, "least squares solve: out of memory");
            goto done;
        }
        if ((st = meshd_sparse_multiply(ls->a, true, b, k, atb, run)) != MESHD_OK) goto done;
        st = meshd_cholesky_solve(ls->ch, atb, k, x, run);
        goto done;
    }
    cholmod_dense bv = dense_view(b, ls->m, k);
    ss_reset();
    if (!(qtb = SuiteSparseQR_C_qmult(SPQR_QTX, ls->qr, &bv, &ls->c)) ||
        !(xd = SuiteSparseQR_C_solve(SPQR_RETX_EQUALS_B, ls->qr, qtb, &ls->c))) {
        st = ss_fail(run, &ls->c, "least squares (QR) solve");
        goto done;
    }
    if (!all_finite(xd->x, ls->n * k)) {
        st = meshd_fail(run, MESHD_E_SOLVER, "least squares (QR) solve: the solution is not finite");
        goto done;
    }
    memcpy(x, xd->x, ls->n * k * sizeof *x);
done:
    meshd_free(atb);
    cholmod_l_free_dense(&qtb, &ls->c);
    cholmod_l_free_dense(&xd, &ls->c);
    return st;
}

void meshd_lsq_free(meshd_lsq *ls)
{
    if (!ls) return;
    if (ls->qr) SuiteSparseQR_C_free(&ls->qr, &ls->c);
    meshd_sparse_free(ls->a);
    meshd_cholesky_free(ls->ch);
    cholmod_l_finish(&ls->c);
    meshd_free(ls);
}

/* ---- LU -------------------------------------------------------------------------- */

struct meshd_lu {
    size_t n;
    meshd_sparse *a; /* general copy of A: UMFPACK's iterative refinement needs it */
    void *numeric;
    double control[UMFPACK_CONTROL];
    double info[UMFPACK_INFO];
};

static meshd_status umf_fail(meshd_run *run, ss_long status, const char *what)
{
    switch (status) {
    case UMFPACK_ERROR_out_of_memory:
        return meshd_fail(run, MESHD_E_NOMEM, "%s: out of memory [UMFPACK status %ld]", what,
                          (long)status);
    case UMFPACK_WARNING_singular_matrix:
        return meshd_fail(run, MESHD_E_SOLVER, "%s: the matrix is singular", what);
    default:
        return meshd_fail(run, MESHD_E_INTERNAL, "%s: UMFPACK failed with status %ld", what,
                          (long)status);
    }
}

meshd_status meshd_lu_factor(const meshd_sparse *a, meshd_lu **out, meshd_run *run)
{
    meshd_status st = MESHD_OK;
    meshd_lu *lu = NULL;
    void *symbolic = NULL;
    cholmod_common c;
    ss_start(&c);
    size_t n = a->m->nrow;
    if (n != a->m->ncol || n == 0) {
        st = meshd_fail(run, MESHD_E_INTERNAL, "LU: needs a non-empty square matrix (%zu x %zu)",
                        n, a->m->ncol);
        goto done;
    }
    if ((st = poll_run(run)) != MESHD_OK) goto done;
    if (!(lu = meshd_calloc(1, sizeof *lu))) {
        st = meshd_fail(run, MESHD_E_NOMEM, "LU: out of memory");
        goto done;
    }
    lu->n = n;
    ss_reset();
    cholmod_sparse *copy = copy_general(a->m, &c);
    if (!copy) {
        st = ss_fail(run, &c, "LU");
        goto done;
    }
    if ((st = wrap(copy, &c, &lu->a, run, "LU")) != MESHD_OK) goto done;

    umfpack_dl_defaults(lu->control);
    lu->control[UMFPACK_PRL] = 0;
    lu->control[UMFPACK_ORDERING] = UMFPACK_ORDERING_AMD; /* the default may try METIS */
    const ss_long *ap = lu->a->m->p, *ai = lu->a->m->i;
    const double *ax = lu->a->m->x;
    ss_long s = umfpack_dl_symbolic((ss_long)n, (ss_long)n, ap, ai, ax, &symbolic, lu->control,
                                    lu->info);
    if (s != UMFPACK_OK) {
        st = umf_fail(run, s, "LU analyze");
        goto done;
    }
    if ((st = poll_run(run)) != MESHD_OK) goto done;
    s = umfpack_dl_numeric(ap, ai, ax, symbolic, &lu->numeric, lu->control, lu->info);
    if (s != UMFPACK_OK) {
        st = umf_fail(run, s, "LU factorize");
        goto done;
    }
    double rcond = lu->info[UMFPACK_RCOND];
    if (!(rcond >= min_pivot_ratio(n))) {
        st = meshd_fail(run, MESHD_E_SOLVER,
                        "LU: the matrix is numerically singular (pivot ratio %.3g)", rcond);
        goto done;
    }
    *out = lu;
    lu = NULL;
done:
    if (symbolic) umfpack_dl_free_symbolic(&symbolic);
    meshd_lu_free(lu);
    cholmod_l_finish(&c);
    return st;
}

meshd_status meshd_lu_solve(meshd_lu *lu, const double *b, size_t k, double *x,
                            meshd_run *run)
{
    meshd_status st = MESHD_OK;
    size_t n = lu->n;
    double *tmp = NULL, *w = NULL;
    ss_long *wi = NULL;
    if (k == 0) return MESHD_OK;
    if (!block_fits(n, k) || !block_fits(n, 5))
        return meshd_fail(run, MESHD_E_NOMEM, "LU solve: %zu x %zu is too large", n, k);
    if ((st = poll_run(run)) != MESHD_OK) return st;
    tmp = meshd_malloc_array(n * k, sizeof *tmp);
    w = meshd_malloc_array(5 * n, sizeof *w);
    wi = meshd_malloc_array(n, sizeof *wi);
    if (!tmp || !w || !wi) {
        st = meshd_fail(run, MESHD_E_NOMEM, "LU solve: out of memory");
        goto done;
    }
    const ss_long *ap = lu->a->m->p, *ai = lu->a->m->i;
    const double *ax = lu->a->m->x;
    for (size_t col = 0; col < k; col++) {
        ss_long s = umfpack_dl_wsolve(UMFPACK_A, ap, ai, ax, tmp + col * n, b + col * n,
                                      lu->numeric, lu->control, lu->info, wi, w);
        if (s != UMFPACK_OK) {
            st = umf_fail(run, s, "LU solve");
            goto done;
        }
    }
    if (!all_finite(tmp, n * k)) {
        st = meshd_fail(run, MESHD_E_SOLVER, "LU solve: the solution is not finite");
        goto done;
    }
    memcpy(x, tmp, n * k * sizeof *x);
done:
    meshd_free(tmp);
    meshd_free(w);
    meshd_free(wi);
    return st;
}

void meshd_lu_free(meshd_lu *lu)
{
    if (!lu) return;
    if (lu->numeric) umfpack_dl_free_numeric(&lu->numeric);
    meshd_sparse_free(lu->a);
    meshd_free(lu);
}
