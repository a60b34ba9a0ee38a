/* Unit tests of engine/sparse: assembly, products, Cholesky, least squares, LU, error
 * routing (not positive definite, singular, canceled), allocation failures inside
 * SuiteSparse, threads, and a 100k-unknown grid system.
 *
 * MESHD_SPARSE_TIMING=N repeats the 100k factorize+solve N times and prints the median
 * (for a human; no timing is asserted). */
#include "testutil.h"

#include <dlfcn.h>
#include <pthread.h>
#include <stdatomic.h>
#include <string.h>

#include "alloc.h"
#include "run.h"
#include "solve/sparse.h"

/* ---- helpers --------------------------------------------------------------------- */

/* Graph Laplacian of a g x g grid (4-neighbours) plus shift * I, full symmetric triplets.
 * dirichlet: the diagonal is 4 everywhere (as if the grid had a fixed border), which makes
 * it positive definite even with shift = 0. */
/* A triplet list of n literal entries (row, column, value); fails the test when out of
 * memory. */
static meshd_triplets *triplets_of(size_t nrow, size_t ncol, const double (*e)[3], size_t n)
{
    meshd_triplets *t = meshd_triplets_create(nrow, ncol, n, NULL);
    assert_non_null(t);
    for (size_t k = 0; k < n; k++)
        assert_int_equal(meshd_triplets_add(t, (size_t)e[k][0], (size_t)e[k][1], e[k][2]), MESHD_OK);
    return t;
}

static meshd_triplets *grid(size_t g, double shift, bool dirichlet, meshd_run *run)
{
    size_t n = g * g;
    meshd_triplets *t = meshd_triplets_create(n, n, 5 * n, run);
    if (!t) return NULL;
    for (size_t r = 0; r < g; r++) {
        for (size_t c = 0; c < g; c++) {
            size_t v = r * g + c, deg = 0;
            size_t nb[4];
            if (r > 0) nb[deg++] = v - g;
            if (r + 1 < g) nb[deg++] = v + g;
            if (c > 0) nb[deg++] = v - 1;
            if (c + 1 < g) nb[deg++] = v + 1;
            for (size_t k = 0; k < deg; k++) meshd_triplets_add(t, v, nb[k], -1.0);
            meshd_triplets_add(t, v, v, (dirichlet ? 4.0 : (double)deg) + shift);
        }
    }
    return t;
}

/* y = (grid Laplacian + shift I) x, computed from the stencil (independent of sparse.c). */
static void grid_apply(size_t g, double shift, bool dirichlet, const double *x, double *y)
{
    for (size_t r = 0; r < g; r++) {
        for (size_t c = 0; c < g; c++) {
            size_t v = r * g + c, deg = 0;
            double s = 0;
            if (r > 0) s -= x[v - g], deg++;
            if (r + 1 < g) s -= x[v + g], deg++;
            if (c > 0) s -= x[v - 1], deg++;
            if (c + 1 < g) s -= x[v + 1], deg++;
            y[v] = s + ((dirichlet ? 4.0 : (double)deg) + shift) * x[v];
        }
    }
}

/* Tridiagonal 1D Poisson matrix (2, -1), n x n, full triplets. */
static meshd_triplets *poisson1d(size_t n, meshd_run *run)
{
    meshd_triplets *t = meshd_triplets_create(n, n, 3 * n, run);
    if (!t) return NULL;
    for (size_t i = 0; i < n; i++) {
        if (i > 0) meshd_triplets_add(t, i, i - 1, -1.0);
        meshd_triplets_add(t, i, i, 2.0);
        if (i + 1 < n) meshd_triplets_add(t, i, i + 1, -1.0);
    }
    return t;
}

/* Three known solution columns of length n. */
static void known_solution(size_t n, double *x)
{
    for (size_t i = 0; i < n; i++) {
        x[i] = sin(0.1 * (double)i) + 1.0;
        x[n + i] = (double)i / (double)n;
        x[2 * n + i] = (i % 3 == 0) ? -1.0 : 0.5;
    }
}

static double max_abs_diff(const double *a, const double *b, size_t n)
{
    double m = 0;
    for (size_t i = 0; i < n; i++)
        if (fabs(a[i] - b[i]) > m) m = fabs(a[i] - b[i]);
    return m;
}

static meshd_sparse *sym_from(meshd_triplets *t)
{
    meshd_sparse *a = NULL;
    assert_non_null(t);
    assert_int_equal(meshd_sparse_from_triplets_sym(t, &a, NULL), MESHD_OK);
    meshd_triplets_free(t);
    return a;
}

/* ---- triplets and matrices ------------------------------------------------------- */

static void test_triplets_duplicates_are_summed(void **state)
{
    (void)state;
    meshd_run run;
    meshd_run_init(&run);
    meshd_triplets *t = meshd_triplets_create(3, 4, 0, &run);
    assert_non_null(t);
    assert_int_equal(meshd_triplets_add(t, 0, 0, 1.0), MESHD_OK);
    assert_int_equal(meshd_triplets_add(t, 2, 3, 5.0), MESHD_OK);
    assert_int_equal(meshd_triplets_add(t, 0, 0, 2.0), MESHD_OK);
    assert_int_equal(meshd_triplets_add(t, 1, 0, 7.0), MESHD_OK);
    assert_int_equal(meshd_triplets_add(t, 0, 0, 3.5), MESHD_OK);
    assert_int_equal(meshd_triplets_add(t, 2, 3, -5.0), MESHD_OK); /* cancels: stays stored */
    for (int k = 0; k < 100; k++) /* grows past the initial capacity */
        assert_int_equal(meshd_triplets_add(t, 1, 2, 0.25), MESHD_OK);
    assert_int_equal(meshd_triplets_count(t), 106);
    meshd_sparse *a = NULL;
    assert_int_equal(meshd_sparse_from_triplets(t, &a, &run), MESHD_OK);
    assert_int_equal(meshd_sparse_nrow(a), 3);
    assert_int_equal(meshd_sparse_ncol(a), 4);
    assert_int_equal(meshd_sparse_nnz(a), 4);
    assert_false(meshd_sparse_is_symmetric(a));
    assert_near(meshd_sparse_get(a, 0, 0), 6.5, 0);
    assert_near(meshd_sparse_get(a, 1, 0), 7.0, 0);
    assert_near(meshd_sparse_get(a, 1, 2), 25.0, 1e-12);
    assert_near(meshd_sparse_get(a, 2, 3), 0.0, 0);
    assert_near(meshd_sparse_get(a, 0, 1), 0.0, 0);
    assert_near(meshd_sparse_get(a, 9, 9), 0.0, 0);
    meshd_sparse_free(a);

    /* clear keeps the object usable for a new assembly */
    meshd_triplets_clear(t);
    assert_int_equal(meshd_triplets_count(t), 0);
    assert_int_equal(meshd_triplets_add(t, 2, 1, 4.0), MESHD_OK);
    assert_int_equal(meshd_sparse_from_triplets(t, &a, &run), MESHD_OK);
    assert_int_equal(meshd_sparse_nnz(a), 1);
    meshd_sparse_free(a);
    meshd_triplets_free(t);
    meshd_triplets_free(NULL);
    meshd_sparse_free(NULL);
}

static void test_symmetric_conversion_keeps_upper_triangle(void **state)
{
    (void)state;
    /* the full symmetric matrix [[4,1,0],[1,5,2],[0,2,6]] with duplicates on both sides */
    meshd_triplets *t = meshd_triplets_create(3, 3, 4, NULL);
    assert_non_null(t);
    const size_t ij[][2] = {{0, 0}, {0, 1}, {1, 0}, {1, 1}, {1, 2}, {2, 1}, {2, 2}, {1, 1}};
    const double v[] = {4, 1, 1, 2, 2, 2, 6, 3};
    for (size_t k = 0; k < 8; k++) assert_int_equal(meshd_triplets_add(t, ij[k][0], ij[k][1], v[k]), 0);
    meshd_sparse *a = NULL;
    assert_int_equal(meshd_sparse_from_triplets_sym(t, &a, NULL), MESHD_OK);
    assert_true(meshd_sparse_is_symmetric(a));
    assert_int_equal(meshd_sparse_nnz(a), 5); /* upper triangle and diagonal */
    assert_near(meshd_sparse_get(a, 0, 1), 1.0, 0);
    assert_near(meshd_sparse_get(a, 1, 0), 1.0, 0);
    assert_near(meshd_sparse_get(a, 1, 1), 5.0, 0);
    assert_near(meshd_sparse_get(a, 2, 1), 2.0, 0);
    assert_near(meshd_sparse_get(a, 0, 2), 0.0, 0);

    /* a symmetric matrix multiplies with both triangles */
    double x[3] = {1, 2, 3}, y[3];
    assert_int_equal(meshd_sparse_multiply(a, false, x, 1, y, NULL), MESHD_OK);
    assert_near(y[0], 6, 1e-15);
    assert_near(y[1], 17, 1e-15);
    assert_near(y[2], 22, 1e-15);
    meshd_sparse_free(a);

    /* a non-square symmetric request is a caller bug */
    meshd_run run;
    meshd_run_init(&run);
    meshd_triplets *r = meshd_triplets_create(2, 3, 0, NULL);
    assert_non_null(r);
    a = NULL;
    assert_int_equal(meshd_sparse_from_triplets_sym(r, &a, &run), MESHD_E_INTERNAL);
    assert_null(a);
    meshd_triplets_free(r);
    meshd_triplets_free(t);
}

static void test_triplets_bad_entries_are_reported_at_conversion(void **state)
{
    (void)state;
    meshd_run run;
    meshd_run_init(&run);
    meshd_triplets *t = meshd_triplets_create(2, 2, 0, NULL);
    assert_non_null(t);
    assert_int_equal(meshd_triplets_add(t, 0, 0, 1.0), MESHD_OK);
    assert_int_equal(meshd_triplets_add(t, 2, 0, 1.0), MESHD_E_INTERNAL);
    assert_int_equal(meshd_triplets_add(t, 1, 1, 1.0), MESHD_E_INTERNAL); /* sticky */
    meshd_sparse *a = NULL;
    assert_int_equal(meshd_sparse_from_triplets(t, &a, &run), MESHD_E_INTERNAL);
    assert_null(a);
    assert_non_null(strstr(run.message, "(2, 0)"));

    meshd_triplets_clear(t);
    meshd_run_clear(&run);
    assert_int_equal(meshd_triplets_add(t, 1, 0, NAN), MESHD_E_SOLVER);
    assert_int_equal(meshd_sparse_from_triplets(t, &a, &run), MESHD_E_SOLVER);
    assert_null(a);
    assert_non_null(strstr(run.message, "not finite"));
    meshd_triplets_free(t);
}

/* A matrix filled in place through meshd_sparse_create_csc equals the same one from
 * triplets, entry by entry, general and symmetric. */
static void test_create_csc_matches_triplets(void **state)
{
    (void)state;
    /* the 1D Poisson matrix tridiag(-1, 2, -1) of order 5 */
    const size_t n = 5;
    for (int sym = 0; sym < 2; sym++) {
        meshd_sparse *a = NULL, *b = NULL;
        meshd_csc c;
        size_t nnz = sym ? 2 * n - 1 : 3 * n - 2;
        assert_int_equal(meshd_sparse_create_csc(n, n, nnz, sym, &a, &c, NULL), MESHD_OK);
        int64_t e = 0;
        for (size_t j = 0; j < n; j++) {
            c.colptr[j] = e;
            if (j > 0) c.rowind[e] = (int64_t)j - 1, c.values[e++] = -1;
            c.rowind[e] = (int64_t)j, c.values[e++] = 2;
            if (!sym && j + 1 < n) c.rowind[e] = (int64_t)j + 1, c.values[e++] = -1;
        }
        c.colptr[n] = e;
        assert_int_equal((size_t)e, nnz);
        meshd_triplets *t = meshd_triplets_create(n, n, 0, NULL);
        for (size_t i = 0; i < n; i++) {
            meshd_triplets_add(t, i, i, 2);
            if (i + 1 < n) meshd_triplets_add(t, i, i + 1, -1), meshd_triplets_add(t, i + 1, i, -1);
        }
        assert_int_equal(sym ? meshd_sparse_from_triplets_sym(t, &b, NULL) : meshd_sparse_from_triplets(t, &b, NULL), MESHD_OK);
        assert_int_equal(meshd_sparse_is_symmetric(a), sym);
        assert_int_equal(meshd_sparse_nnz(a), meshd_sparse_nnz(b));
        for (size_t i = 0; i < n; i++)
            for (size_t j = 0; j < n; j++) assert_near(meshd_sparse_get(a, i, j), meshd_sparse_get(b, i, j), 0);
        meshd_triplets_free(t);
        meshd_sparse_free(a);
        meshd_sparse_free(b);
    }
    meshd_sparse *a = NULL;
    meshd_csc c;
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_sparse_create_csc(3, 2, 1, true, &a, &c, &run), MESHD_E_INTERNAL);
    assert_null(a);
}

static void test_multiply_transpose_ata_and_add(void **state)
{
    (void)state;
    /* A = [[1,0,2],[0,3,0],[4,0,5],[0,6,0]] (4 x 3) */
    meshd_triplets *t = triplets_of(
        4, 3, (const double[][3]){{0, 0, 1}, {0, 2, 2}, {1, 1, 3}, {2, 0, 4}, {2, 2, 5}, {3, 1, 6}}, 6);
    meshd_sparse *a = NULL, *at = NULL, *ata = NULL, *sum = NULL;
    assert_int_equal(meshd_sparse_from_triplets(t, &a, NULL), MESHD_OK);
    meshd_triplets_free(t);

    /* two columns at once */
    double x[6] = {1, 1, 1, 1, -1, 2}, y[8];
    assert_int_equal(meshd_sparse_multiply(a, false, x, 2, y, NULL), MESHD_OK);
    const double ye[8] = {3, 3, 9, 6, 5, -3, 14, -6};
    assert_near(max_abs_diff(y, ye, 8), 0, 1e-15);
    double u[4] = {1, 2, 3, 4}, v[3];
    assert_int_equal(meshd_sparse_multiply(a, true, u, 1, v, NULL), MESHD_OK);
    assert_near(v[0], 13, 1e-15);
    assert_near(v[1], 30, 1e-15);
    assert_near(v[2], 17, 1e-15);

    assert_int_equal(meshd_sparse_transpose(a, &at, NULL), MESHD_OK);
    assert_int_equal(meshd_sparse_nrow(at), 3);
    assert_int_equal(meshd_sparse_ncol(at), 4);
    assert_near(meshd_sparse_get(at, 2, 0), 2, 0);
    assert_near(meshd_sparse_get(at, 1, 3), 6, 0);

    /* A^T A = [[17,0,22],[0,45,0],[22,0,29]] */
    assert_int_equal(meshd_sparse_ata(a, &ata, NULL), MESHD_OK);
    assert_true(meshd_sparse_is_symmetric(ata));
    assert_near(meshd_sparse_get(ata, 0, 0), 17, 0);
    assert_near(meshd_sparse_get(ata, 2, 0), 22, 0);
    assert_near(meshd_sparse_get(ata, 0, 2), 22, 0);
    assert_near(meshd_sparse_get(ata, 1, 1), 45, 0);
    assert_near(meshd_sparse_get(ata, 2, 2), 29, 0);
    assert_near(meshd_sparse_get(ata, 0, 1), 0, 0);

    /* symmetric + s * symmetric stays symmetric */
    assert_int_equal(meshd_sparse_add(ata, -2.0, ata, &sum, NULL), MESHD_OK);
    assert_true(meshd_sparse_is_symmetric(sum));
    assert_near(meshd_sparse_get(sum, 2, 0), -22, 0);
    assert_near(meshd_sparse_get(sum, 1, 1), -45, 0);
    meshd_sparse_free(sum);

    /* general + symmetric is general; dimension mismatch is a caller bug */
    meshd_triplets *d = meshd_triplets_create(3, 3, 3, NULL);
    assert_non_null(d);
    meshd_triplets_add(d, 0, 1, 10);
    meshd_sparse *g = NULL;
    assert_int_equal(meshd_sparse_from_triplets(d, &g, NULL), MESHD_OK);
    meshd_triplets_free(d);
    assert_int_equal(meshd_sparse_add(g, 0.5, ata, &sum, NULL), MESHD_OK);
    assert_false(meshd_sparse_is_symmetric(sum));
    assert_near(meshd_sparse_get(sum, 0, 1), 10, 0);
    assert_near(meshd_sparse_get(sum, 2, 0), 11, 0);
    assert_near(meshd_sparse_get(sum, 0, 2), 11, 0);
    meshd_sparse_free(sum);
    sum = NULL;
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_sparse_add(a, 1.0, ata, &sum, &run), MESHD_E_INTERNAL);
    assert_null(sum);

    meshd_sparse_free(g);
    meshd_sparse_free(a);
    meshd_sparse_free(at);
    meshd_sparse_free(ata);
}

/* ---- Cholesky -------------------------------------------------------------------- */

static void check_spd_solve(meshd_sparse *a, size_t n, void (*apply)(const double *, double *))
{
    double *xe = malloc(3 * n * sizeof *xe), *b = malloc(3 * n * sizeof *b);
    double *x = malloc(3 * n * sizeof *x);
    assert_non_null(xe);
    assert_non_null(b);
    assert_non_null(x);
    known_solution(n, xe);
    for (int c = 0; c < 3; c++) apply(xe + c * n, b + c * n);
    meshd_run run;
    meshd_run_init(&run);
    meshd_cholesky *ch = NULL;
    assert_int_equal(meshd_cholesky_analyze(a, &ch, &run), MESHD_OK);
    assert_int_equal(meshd_cholesky_factor_nnz(ch), 0);
    assert_int_equal(meshd_cholesky_factorize(ch, a, &run), MESHD_OK);
    assert_int_equal(meshd_cholesky_n(ch), n);
    assert_true(meshd_cholesky_factor_nnz(ch) >= n);
    assert_int_equal(meshd_cholesky_solve(ch, b, 3, x, &run), MESHD_OK);
    assert_near(max_abs_diff(x, xe, 3 * n), 0, 1e-12);
    /* in place: x may be b */
    assert_int_equal(meshd_cholesky_solve(ch, b, 3, b, &run), MESHD_OK);
    assert_near(max_abs_diff(b, xe, 3 * n), 0, 1e-12);
    meshd_cholesky_free(ch);
    free(xe);
    free(b);
    free(x);
}

enum { P1N = 60, G2 = 20 };
static void apply_p1(const double *x, double *y)
{
    for (size_t i = 0; i < P1N; i++)
        y[i] = 2 * x[i] - (i > 0 ? x[i - 1] : 0) - (i + 1 < P1N ? x[i + 1] : 0);
}
static void apply_g2(const double *x, double *y)
{
    grid_apply(G2, 0, true, x, y);
}

static void test_cholesky_poisson_three_rhs_known_solution(void **state)
{
    (void)state;
    meshd_sparse *a = sym_from(poisson1d(P1N, NULL));
    check_spd_solve(a, P1N, apply_p1);
    meshd_sparse_free(a);
    a = sym_from(grid(G2, 0, true, NULL));
    check_spd_solve(a, G2 * G2, apply_g2);
    meshd_sparse_free(a);
}

static void refactorize(size_t g)
{
    const size_t n = g * g;
    meshd_run run;
    meshd_run_init(&run);
    meshd_sparse *a1 = sym_from(grid(g, 0.5, false, NULL));
    meshd_sparse *a2 = sym_from(grid(g, 3.0, false, NULL));
    double *xe = malloc(3 * n * sizeof *xe), *b = malloc(3 * n * sizeof *b);
    double *x = malloc(3 * n * sizeof *x);
    assert_non_null(xe);
    assert_non_null(b);
    assert_non_null(x);
    known_solution(n, xe);

    meshd_cholesky *ch = NULL;
    assert_int_equal(meshd_cholesky_analyze(a1, &ch, &run), MESHD_OK);
    const double shifts[] = {0.5, 3.0, 0.5};
    meshd_sparse *mats[] = {a1, a2, a1};
    for (int step = 0; step < 3; step++) {
        for (int c = 0; c < 3; c++) grid_apply(g, shifts[step], false, xe + c * n, b + c * n);
        assert_int_equal(meshd_cholesky_factorize(ch, mats[step], &run), MESHD_OK);
        assert_int_equal(meshd_cholesky_solve(ch, b, 3, x, &run), MESHD_OK);
        assert_near(max_abs_diff(x, xe, 3 * n), 0, 1e-12);
    }

    /* another pattern is refused, and leaves no usable factor */
    meshd_sparse *other = sym_from(poisson1d(n, NULL));
    assert_int_equal(meshd_cholesky_factorize(ch, other, &run), MESHD_E_INTERNAL);
    assert_non_null(strstr(run.message, "pattern"));
    meshd_run_clear(&run);
    assert_int_equal(meshd_cholesky_solve(ch, b, 3, x, &run), MESHD_E_INTERNAL);
    meshd_sparse_free(other);

    meshd_cholesky_free(ch);
    meshd_cholesky_free(NULL);
    meshd_sparse_free(a1);
    meshd_sparse_free(a2);
    free(xe);
    free(b);
    free(x);
}

static void test_cholesky_refactorize_with_new_values(void **state)
{
    (void)state;
    refactorize(30); /* simplicial */
    refactorize(90); /* supernodal */
}

static void expect_not_posdef(meshd_sparse *a)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_cholesky *ch = NULL;
    assert_int_equal(meshd_cholesky_analyze(a, &ch, &run), MESHD_OK);
    assert_int_equal(meshd_cholesky_factorize(ch, a, &run), MESHD_E_SOLVER);
    assert_int_equal(run.status, MESHD_E_SOLVER);
    assert_non_null(strstr(run.message, "positive definite"));
    size_t n = meshd_sparse_nrow(a);
    double *b = calloc(n, sizeof *b);
    assert_non_null(b);
    b[0] = 12345;
    meshd_run_clear(&run);
    assert_int_equal(meshd_cholesky_solve(ch, b, 1, b, &run), MESHD_E_INTERNAL);
    assert_near(b[0], 12345, 0); /* untouched */
    free(b);
    meshd_cholesky_free(ch);
}

static void test_cholesky_not_positive_definite_is_solver_error(void **state)
{
    (void)state;
    /* [[1,2],[2,1]]: eigenvalues 3 and -1 (simplicial path) */
    meshd_triplets *t = triplets_of(2, 2, (const double[][3]){{0, 0, 1}, {0, 1, 2}, {1, 1, 1}}, 3);
    meshd_sparse *a = sym_from(t);
    expect_not_posdef(a);
    meshd_sparse_free(a);
    /* a grid Laplacian shifted by -3 I: indefinite, large enough for the supernodal path */
    a = sym_from(grid(80, -3.0, true, NULL));
    expect_not_posdef(a);
    meshd_sparse_free(a);
    /* the pure graph Laplacian is only semidefinite (constant null space) */
    a = sym_from(grid(40, 0.0, false, NULL));
    expect_not_posdef(a);
    meshd_sparse_free(a);
    /* a general (non-symmetric) matrix cannot be analyzed */
    meshd_triplets *u = poisson1d(5, NULL);
    meshd_sparse *g = NULL;
    assert_int_equal(meshd_sparse_from_triplets(u, &g, NULL), MESHD_OK);
    meshd_triplets_free(u);
    meshd_cholesky *ch = NULL;
    assert_int_equal(meshd_cholesky_analyze(g, &ch, NULL), MESHD_E_INTERNAL);
    assert_null(ch);
    meshd_sparse_free(g);
}

/* ---- least squares --------------------------------------------------------------- */

/* A tall (3n x n) sparse matrix of full column rank with mixed row weights:
 * rows 0..n-1 a weighted identity, n..2n-1 forward differences, 2n..3n-1 a skew stencil. */
static meshd_triplets *tall_triplets(size_t n, meshd_run *run)
{
    meshd_triplets *t = meshd_triplets_create(3 * n, n, 6 * n, run);
    if (!t) return NULL;
    for (size_t i = 0; i < n; i++) {
        meshd_triplets_add(t, i, i, 0.5 + (double)(i % 7));
        meshd_triplets_add(t, n + i, i, -1.0);
        meshd_triplets_add(t, n + i, (i + 1) % n, 1.0);
        meshd_triplets_add(t, 2 * n + i, (i * 5) % n, 2.0);
        meshd_triplets_add(t, 2 * n + i, (i * 5 + 3) % n, -0.75);
    }
    return t;
}

static meshd_sparse *tall(size_t n)
{
    meshd_triplets *t = tall_triplets(n, NULL);
    assert_non_null(t);
    meshd_sparse *a = NULL;
    assert_int_equal(meshd_sparse_from_triplets(t, &a, NULL), MESHD_OK);
    meshd_triplets_free(t);
    return a;
}

static void test_lsq_overdetermined_qr_and_normal_equations_agree(void **state)
{
    (void)state;
    const size_t n = 200, m = 3 * n;
    meshd_sparse *a = tall(n);
    double *xe = malloc(3 * n * sizeof *xe), *b = malloc(3 * m * sizeof *b);
    double *xq = malloc(3 * n * sizeof *xq), *xn = malloc(3 * n * sizeof *xn);
    assert_non_null(xe);
    assert_non_null(b);
    assert_non_null(xq);
    assert_non_null(xn);
    known_solution(n, xe);
    /* consistent right-hand sides: the exact solution is the least-squares one */
    assert_int_equal(meshd_sparse_multiply(a, false, xe, 3, b, NULL), MESHD_OK);

    meshd_run run;
    meshd_run_init(&run);
    meshd_lsq *qr = NULL, *ne = NULL;
    assert_int_equal(meshd_lsq_factor(a, MESHD_LSQ_QR, &qr, &run), MESHD_OK);
    assert_int_equal(meshd_lsq_factor(a, MESHD_LSQ_NORMAL, &ne, &run), MESHD_OK);
    assert_int_equal(meshd_lsq_solve(qr, b, 3, xq, &run), MESHD_OK);
    assert_int_equal(meshd_lsq_solve(ne, b, 3, xn, &run), MESHD_OK);
    assert_near(max_abs_diff(xq, xe, 3 * n), 0, 1e-10);
    assert_near(max_abs_diff(xn, xe, 3 * n), 0, 1e-10);
    assert_near(max_abs_diff(xq, xn, 3 * n), 0, 1e-10);

    /* inconsistent right-hand sides: both give the same minimizer, with A^T r = 0 */
    for (size_t i = 0; i < 3 * m; i++) b[i] += 0.3 * cos((double)i);
    assert_int_equal(meshd_lsq_solve(qr, b, 3, xq, &run), MESHD_OK);
    assert_int_equal(meshd_lsq_solve(ne, b, 3, xn, &run), MESHD_OK);
    assert_near(max_abs_diff(xq, xn, 3 * n), 0, 1e-10);
    double *r = malloc(3 * m * sizeof *r), *atr = malloc(3 * n * sizeof *atr);
    assert_non_null(r);
    assert_non_null(atr);
    assert_int_equal(meshd_sparse_multiply(a, false, xq, 3, r, NULL), MESHD_OK);
    for (size_t i = 0; i < 3 * m; i++) r[i] -= b[i];
    assert_int_equal(meshd_sparse_multiply(a, true, r, 3, atr, NULL), MESHD_OK);
    for (size_t i = 0; i < 3 * n; i++) assert_near(atr[i], 0, 1e-10);

    meshd_lsq_free(qr);
    meshd_lsq_free(ne);
    meshd_lsq_free(NULL);
    meshd_sparse_free(a);
    free(xe);
    free(b);
    free(xq);
    free(xn);
    free(r);
    free(atr);
}

static void test_lsq_rank_deficient_or_underdetermined_is_solver_error(void **state)
{
    (void)state;
    /* column 2 = column 0 + column 1 */
    meshd_triplets *t = meshd_triplets_create(5, 3, 15, NULL);
    assert_non_null(t);
    for (size_t i = 0; i < 5; i++) {
        double c0 = (double)i + 1, c1 = (double)(i * i) - 2;
        meshd_triplets_add(t, i, 0, c0);
        meshd_triplets_add(t, i, 1, c1);
        meshd_triplets_add(t, i, 2, c0 + c1);
    }
    meshd_sparse *a = NULL;
    assert_int_equal(meshd_sparse_from_triplets(t, &a, NULL), MESHD_OK);
    meshd_triplets_free(t);
    const meshd_lsq_method methods[] = {MESHD_LSQ_QR, MESHD_LSQ_NORMAL};
    for (int k = 0; k < 2; k++) {
        meshd_run run;
        meshd_run_init(&run);
        meshd_lsq *ls = NULL;
        assert_int_equal(meshd_lsq_factor(a, methods[k], &ls, &run), MESHD_E_SOLVER);
        assert_null(ls);
        assert_true(strstr(run.message, "rank") || strstr(run.message, "positive definite"));
    }
    meshd_sparse *at = NULL;
    assert_int_equal(meshd_sparse_transpose(a, &at, NULL), MESHD_OK);
    meshd_run run;
    meshd_run_init(&run);
    meshd_lsq *ls = NULL;
    assert_int_equal(meshd_lsq_factor(at, MESHD_LSQ_QR, &ls, &run), MESHD_E_SOLVER);
    assert_non_null(strstr(run.message, "underdetermined"));
    meshd_sparse_free(at);
    meshd_sparse_free(a);
}

/* ---- LU -------------------------------------------------------------------------- */

/* Convection-diffusion-like unsymmetric matrix: 4 on the diagonal, -1.5 left, -0.5 right,
 * -1 at distance 7 below; with far_upper also 0.25 at distance 7 above on every third row
 * (the nonzero pattern then unsymmetric too). */
static meshd_triplets *unsym_triplets(size_t n, bool far_upper, meshd_run *run)
{
    meshd_triplets *t = meshd_triplets_create(n, n, (far_upper ? 5 : 4) * n, run);
    if (!t) return NULL;
    for (size_t i = 0; i < n; i++) {
        meshd_triplets_add(t, i, i, 4.0);
        if (i > 0) meshd_triplets_add(t, i, i - 1, -1.5);
        if (i + 1 < n) meshd_triplets_add(t, i, i + 1, -0.5);
        if (i >= 7) meshd_triplets_add(t, i, i - 7, -1.0);
        if (far_upper && i % 3 == 0 && i + 7 < n) meshd_triplets_add(t, i, i + 7, 0.25);
    }
    return t;
}

static meshd_sparse *unsym(size_t n)
{
    meshd_triplets *t = unsym_triplets(n, true, NULL);
    assert_non_null(t);
    meshd_sparse *a = NULL;
    assert_int_equal(meshd_sparse_from_triplets(t, &a, NULL), MESHD_OK);
    meshd_triplets_free(t);
    return a;
}

static void test_lu_unsymmetric_three_rhs_known_solution(void **state)
{
    (void)state;
    const size_t n = 500;
    meshd_sparse *a = unsym(n);
    double *xe = malloc(3 * n * sizeof *xe), *b = malloc(3 * n * sizeof *b);
    double *x = malloc(3 * n * sizeof *x);
    assert_non_null(xe);
    assert_non_null(b);
    assert_non_null(x);
    known_solution(n, xe);
    assert_int_equal(meshd_sparse_multiply(a, false, xe, 3, b, NULL), MESHD_OK);
    meshd_run run;
    meshd_run_init(&run);
    meshd_lu *lu = NULL;
    assert_int_equal(meshd_lu_factor(a, &lu, &run), MESHD_OK);
    assert_int_equal(meshd_lu_solve(lu, b, 3, x, &run), MESHD_OK);
    assert_near(max_abs_diff(x, xe, 3 * n), 0, 1e-12);
    assert_int_equal(meshd_lu_solve(lu, b, 3, b, &run), MESHD_OK); /* in place */
    assert_near(max_abs_diff(b, xe, 3 * n), 0, 1e-12);
    meshd_lu_free(lu);
    meshd_lu_free(NULL);

    /* a symmetric-stored matrix works too (expanded to both triangles) */
    meshd_sparse *s = sym_from(poisson1d(P1N, NULL));
    double xs[3 * P1N], bs[3 * P1N], ys[3 * P1N];
    known_solution(P1N, xs);
    for (int c = 0; c < 3; c++) apply_p1(xs + c * P1N, bs + c * P1N);
    assert_int_equal(meshd_lu_factor(s, &lu, &run), MESHD_OK);
    assert_int_equal(meshd_lu_solve(lu, bs, 3, ys, &run), MESHD_OK);
    assert_near(max_abs_diff(ys, xs, 3 * P1N), 0, 1e-12);
    meshd_lu_free(lu);
    meshd_sparse_free(s);
    meshd_sparse_free(a);
    free(xe);
    free(b);
    free(x);
}

static void test_lu_singular_is_solver_error(void **state)
{
    (void)state;
    /* rows 0 and 2 equal: singular; and a structurally singular one (empty column) */
    for (int variant = 0; variant < 2; variant++) {
        meshd_triplets *t = triplets_of(3, 3, (const double[][3]){{0, 0, 1}, {0, 1, 2}, {1, 1, 3}}, 3);
        if (variant == 0) {
            meshd_triplets_add(t, 1, 2, 1);
            meshd_triplets_add(t, 2, 0, 1);
            meshd_triplets_add(t, 2, 1, 2);
        } else {
            meshd_triplets_add(t, 2, 1, 5); /* column 2 is empty */
        }
        meshd_sparse *a = NULL;
        assert_int_equal(meshd_sparse_from_triplets(t, &a, NULL), MESHD_OK);
        meshd_triplets_free(t);
        meshd_run run;
        meshd_run_init(&run);
        meshd_lu *lu = NULL;
        assert_int_equal(meshd_lu_factor(a, &lu, &run), MESHD_E_SOLVER);
        assert_null(lu);
        assert_non_null(strstr(run.message, "singular"));
        meshd_sparse_free(a);
    }
    /* the graph Laplacian with no vertex pinned: singular only up to roundoff pivots */
    meshd_triplets *t = grid(20, 0.0, false, NULL);
    assert_non_null(t);
    meshd_sparse *a = NULL;
    assert_int_equal(meshd_sparse_from_triplets(t, &a, NULL), MESHD_OK);
    meshd_triplets_free(t);
    meshd_run run;
    meshd_run_init(&run);
    meshd_lu *lu = NULL;
    assert_int_equal(meshd_lu_factor(a, &lu, &run), MESHD_E_SOLVER);
    assert_null(lu);
    assert_non_null(strstr(run.message, "singular"));
    meshd_sparse_free(a);
}

/* ---- cancel ---------------------------------------------------------------------- */

static int progress_calls;
static void count_progress(void *user, double fraction, const char *stage)
{
    (void)user;
    (void)fraction;
    (void)stage;
    progress_calls++;
}

static void test_canceled_run_returns_canceled_everywhere(void **state)
{
    (void)state;
    atomic_int cancel = 0;
    meshd_run run;
    meshd_run_init(&run);
    run.cancel = &cancel;
    run.progress = count_progress;
    progress_calls = 0;

    meshd_sparse *a = sym_from(grid(20, 1.0, false, NULL));
    meshd_sparse *u = unsym(100), *t = tall(50);
    size_t n = meshd_sparse_nrow(a);
    double *b = calloc(3 * n, sizeof *b), *x = calloc(3 * n, sizeof *x);
    assert_non_null(b);
    assert_non_null(x);
    for (size_t i = 0; i < 3 * n; i++) b[i] = 1;

    meshd_cholesky *ch = NULL;
    assert_int_equal(meshd_cholesky_analyze(a, &ch, &run), MESHD_OK);
    assert_int_equal(meshd_cholesky_factorize(ch, a, &run), MESHD_OK);
    meshd_lu *lu = NULL;
    assert_int_equal(meshd_lu_factor(u, &lu, &run), MESHD_OK);
    meshd_lsq *ls = NULL;
    assert_int_equal(meshd_lsq_factor(t, MESHD_LSQ_QR, &ls, &run), MESHD_OK);
    assert_int_equal(progress_calls, 0); /* the polls do not move the caller's progress */

    atomic_store(&cancel, 1);
    /* each phase: canceled, outputs untouched, nothing leaked */
    x[0] = 42;
    assert_int_equal(meshd_cholesky_solve(ch, b, 3, x, &run), MESHD_E_CANCELED);
    assert_near(x[0], 42, 0);
    assert_non_null(strstr(run.message, "canceled"));
    meshd_run_clear(&run);
    assert_int_equal(meshd_cholesky_factorize(ch, a, &run), MESHD_E_CANCELED);
    meshd_run_clear(&run);
    meshd_cholesky *ch2 = NULL;
    assert_int_equal(meshd_cholesky_analyze(a, &ch2, &run), MESHD_E_CANCELED);
    assert_null(ch2);
    meshd_run_clear(&run);
    assert_int_equal(meshd_lu_solve(lu, b, 3, x, &run), MESHD_E_CANCELED);
    meshd_run_clear(&run);
    meshd_lu *lu2 = NULL;
    assert_int_equal(meshd_lu_factor(u, &lu2, &run), MESHD_E_CANCELED);
    assert_null(lu2);
    meshd_run_clear(&run);
    assert_int_equal(meshd_lsq_solve(ls, b, 1, x, &run), MESHD_E_CANCELED);
    meshd_run_clear(&run);
    for (int method = 0; method < 2; method++) {
        meshd_lsq *ls2 = NULL;
        assert_int_equal(meshd_lsq_factor(t, (meshd_lsq_method)method, &ls2, &run),
                         MESHD_E_CANCELED);
        assert_null(ls2);
        meshd_run_clear(&run);
    }
    meshd_sparse *ata = NULL;
    assert_int_equal(meshd_sparse_ata(t, &ata, &run), MESHD_E_CANCELED);
    assert_null(ata);
    assert_near(x[0], 42, 0);
    assert_int_equal(progress_calls, 0);

    meshd_cholesky_free(ch);
    meshd_lu_free(lu);
    meshd_lsq_free(ls);
    meshd_sparse_free(a);
    meshd_sparse_free(u);
    meshd_sparse_free(t);
    free(b);
    free(x);
}

/* ---- allocation failures --------------------------------------------------------- */

/* One complete use of the module; every allocation it makes can be the one that fails.
 * The solve scenarios factor the matrix built by `matrix` (n unknowns) with `solver` and
 * solve for three known columns to within tol. */
enum { SOLVE_LU, SOLVE_LSQ_QR, SOLVE_LSQ_NORMAL };
typedef struct scenario {
    const char *name;
    meshd_status (*run)(meshd_run *run, const struct scenario *sc);
    meshd_triplets *(*matrix)(size_t n, meshd_run *run);
    size_t n;
    int solver;
    double tol;
} scenario;

static meshd_status scenario_cholesky(meshd_run *run, const scenario *sc)
{
    (void)sc;
    /* 80 x 80 grid: big enough for CHOLMOD's supernodal path (and so BLAS/LAPACK) */
    const size_t g = 80, n = g * g;
    meshd_status st = MESHD_OK;
    meshd_triplets *t = NULL;
    meshd_sparse *a = NULL;
    meshd_cholesky *ch = NULL;
    double *b = NULL, *x = NULL, *y = NULL;
    if (!(t = grid(g, 1.0, false, run))) return run->status;
    if ((st = meshd_sparse_from_triplets_sym(t, &a, run))) goto done;
    if ((st = meshd_cholesky_analyze(a, &ch, run))) goto done;
    if ((st = meshd_cholesky_factorize(ch, a, run))) goto done;
    b = meshd_malloc(3 * n * sizeof *b);
    x = meshd_malloc(3 * n * sizeof *x);
    y = meshd_malloc(3 * n * sizeof *y);
    if (!b || !x || !y) {
        st = meshd_fail(run, MESHD_E_NOMEM, "test buffers");
        goto done;
    }
    known_solution(n, x);
    for (int c = 0; c < 3; c++) grid_apply(g, 1.0, false, x + c * n, b + c * n);
    if ((st = meshd_cholesky_solve(ch, b, 3, y, run))) goto done;
    assert_near(max_abs_diff(x, y, 3 * n), 0, 1e-12);
    if ((st = meshd_cholesky_factorize(ch, a, run))) goto done; /* refactorize */
    if ((st = meshd_cholesky_solve(ch, b, 3, y, run))) goto done;
done:
    meshd_free(b);
    meshd_free(x);
    meshd_free(y);
    meshd_cholesky_free(ch);
    meshd_sparse_free(a);
    meshd_triplets_free(t);
    return st;
}

static meshd_status scenario_matrix_ops(meshd_run *run, const scenario *sc)
{
    (void)sc;
    meshd_status st = MESHD_OK;
    meshd_triplets *t = NULL;
    meshd_sparse *a = NULL, *at = NULL, *ata = NULL, *sum = NULL, *s = NULL;
    double x[3 * 60], y[3 * 180];
    for (size_t i = 0; i < 3 * 60; i++) x[i] = (double)i;
    if (!(t = grid(8, 2.0, false, run))) return run->status;
    if ((st = meshd_sparse_from_triplets(t, &a, run))) goto done;
    if ((st = meshd_sparse_from_triplets_sym(t, &s, run))) goto done;
    if ((st = meshd_sparse_transpose(a, &at, run))) goto done;
    if ((st = meshd_sparse_ata(a, &ata, run))) goto done;
    if ((st = meshd_sparse_add(ata, 0.5, s, &sum, run))) goto done;
    meshd_sparse_free(sum);
    sum = NULL;
    if ((st = meshd_sparse_add(a, 0.5, s, &sum, run))) goto done;
    if ((st = meshd_sparse_multiply(s, false, x, 3, y, run))) goto done;
    if ((st = meshd_sparse_multiply(a, true, x, 3, y, run))) goto done;
done:
    meshd_triplets_free(t);
    meshd_sparse_free(a);
    meshd_sparse_free(at);
    meshd_sparse_free(ata);
    meshd_sparse_free(sum);
    meshd_sparse_free(s);
    return st;
}

static meshd_triplets *band_triplets(size_t n, meshd_run *run)
{
    return unsym_triplets(n, false, run);
}

static meshd_status scenario_solve(meshd_run *run, const scenario *sc)
{
    const size_t n = sc->n;
    meshd_status st = MESHD_OK;
    meshd_triplets *t = NULL;
    meshd_sparse *a = NULL;
    meshd_lsq *ls = NULL;
    meshd_lu *lu = NULL;
    double *b = NULL, *x = NULL, *y = NULL;
    if (!(t = sc->matrix(n, run))) return run->status;
    if ((st = meshd_sparse_from_triplets(t, &a, run))) goto done;
    const size_t m = meshd_sparse_nrow(a);
    if (sc->solver == SOLVE_LU)
        st = meshd_lu_factor(a, &lu, run);
    else
        st = meshd_lsq_factor(a, sc->solver == SOLVE_LSQ_QR ? MESHD_LSQ_QR : MESHD_LSQ_NORMAL, &ls, run);
    if (st) goto done;
    b = meshd_malloc(3 * m * sizeof *b);
    x = meshd_malloc(3 * n * sizeof *x);
    y = meshd_malloc(3 * n * sizeof *y);
    if (!b || !x || !y) {
        st = meshd_fail(run, MESHD_E_NOMEM, "test buffers");
        goto done;
    }
    known_solution(n, x);
    if ((st = meshd_sparse_multiply(a, false, x, 3, b, run))) goto done;
    if ((st = lu ? meshd_lu_solve(lu, b, 3, y, run) : meshd_lsq_solve(ls, b, 3, y, run))) goto done;
    if (!(max_abs_diff(x, y, 3 * n) <= sc->tol))
        fail_msg("%s: solution off by %.3g (tolerance %.3g)", sc->name, max_abs_diff(x, y, 3 * n), sc->tol);
done:
    meshd_free(b);
    meshd_free(x);
    meshd_free(y);
    meshd_lsq_free(ls);
    meshd_lu_free(lu);
    meshd_sparse_free(a);
    meshd_triplets_free(t);
    return st;
}

static const scenario scenarios[] = {
    {"matrix ops", scenario_matrix_ops, NULL, 0, 0, 0},
    {"cholesky", scenario_cholesky, NULL, 0, 0, 0},
    {"lsq qr", scenario_solve, tall_triplets, 150, SOLVE_LSQ_QR, 1e-10},
    {"lsq normal", scenario_solve, tall_triplets, 150, SOLVE_LSQ_NORMAL, 1e-10},
    {"lu", scenario_solve, band_triplets, 300, SOLVE_LU, 1e-12},
};

/* Fail allocation 0, 1, 2, ... of the scenario until it succeeds: every failure must be
 * MESHD_E_NOMEM with a message (LeakSanitizer in the SAN build checks nothing leaks). */
static void fail_each_allocation(const scenario *sc)
{
    const char *name = sc->name;
    long n = 0, inside = 0;
    for (;; n++) {
        meshd_run run;
        meshd_run_init(&run);
        meshd_alloc_fail_at(n);
        meshd_status st = sc->run(&run, sc);
        long attempts = meshd_alloc_count();
        meshd_alloc_fail_at(-1);
        if (st == MESHD_OK) {
            assert_true(attempts <= n); /* nothing failed */
            break;
        }
        if (st != MESHD_E_NOMEM)
            fail_msg("%s: failing allocation %ld gave %s: %s", name, n, meshd_status_name(st),
                     run.message);
        assert_int_equal(run.status, MESHD_E_NOMEM);
        assert_true(run.message[0] != 0);
        /* failures inside SuiteSparse say so: its allocations do reach meshd_malloc */
        if (strstr(run.message, "[SuiteSparse status -2") || strstr(run.message, "[UMFPACK"))
            inside++;
        assert_true(n < 100000);
    }
    print_message("%s: %ld allocations (%ld inside SuiteSparse), each failure reported as "
                  "out of memory\n", name, n, inside);
    if (!(n > 5)) fail_msg("%s: only %ld allocations", name, n);
    if (!(inside > 0)) fail_msg("%s: no allocation inside SuiteSparse", name);
}

static void test_allocation_failures_are_nomem_and_leak_nothing(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof scenarios / sizeof scenarios[0]; i++)
        fail_each_allocation(&scenarios[i]);
}

/* ---- threads --------------------------------------------------------------------- */

struct job {
    double shift;          /* -3: indefinite */
    meshd_status status;
    char message[512];
    double error;
};

static void *run_job(void *arg)
{
    struct job *j = arg;
    const size_t g = 80, n = g * g; /* supernodal: BLAS runs in every thread */
    meshd_run run;
    meshd_run_init(&run);
    meshd_sparse *a = NULL;
    meshd_cholesky *ch = NULL;
    double *xe = malloc(3 * n * sizeof *xe), *b = malloc(3 * n * sizeof *b);
    double *x = malloc(3 * n * sizeof *x);
    known_solution(n, xe);
    for (int c = 0; c < 3; c++) grid_apply(g, j->shift, true, xe + c * n, b + c * n);
    for (int rep = 0; rep < 5; rep++) {
        meshd_triplets *t = grid(g, j->shift, true, &run);
        j->status = meshd_sparse_from_triplets_sym(t, &a, &run);
        meshd_triplets_free(t);
        if (!j->status) j->status = meshd_cholesky_analyze(a, &ch, &run);
        if (!j->status) j->status = meshd_cholesky_factorize(ch, a, &run);
        if (!j->status) j->status = meshd_cholesky_solve(ch, b, 3, x, &run);
        if (!j->status) j->error = max_abs_diff(x, xe, 3 * n);
        meshd_cholesky_free(ch);
        meshd_sparse_free(a);
        ch = NULL;
        a = NULL;
    }
    snprintf(j->message, sizeof j->message, "%s", run.message);
    free(xe);
    free(b);
    free(x);
    return NULL;
}

static void test_threads_solve_independently_with_their_own_errors(void **state)
{
    (void)state;
    struct job jobs[4] = {{.shift = 0.0}, {.shift = -3.0}, {.shift = 1.0}, {.shift = -3.0}};
    pthread_t th[4];
    for (int k = 0; k < 4; k++) assert_int_equal(pthread_create(&th[k], NULL, run_job, &jobs[k]), 0);
    for (int k = 0; k < 4; k++) pthread_join(th[k], NULL);
    for (int k = 0; k < 4; k++) {
        if (jobs[k].shift < 0) {
            assert_int_equal(jobs[k].status, MESHD_E_SOLVER);
            assert_non_null(strstr(jobs[k].message, "positive definite"));
        } else {
            assert_int_equal(jobs[k].status, MESHD_OK);
            assert_near(jobs[k].error, 0, 1e-11);
        }
    }
}

/* ---- BLAS and the big system ----------------------------------------------------- */

static void test_blas_is_openblas_single_threaded(void **state)
{
    (void)state;
    const char *name = meshd_sparse_blas_name();
    print_message("BLAS: %s\n", name);
    assert_non_null(strstr(name, "OpenBLAS"));
    assert_non_null(strstr(name, "(1 thread)"));
}

/* CHOLMOD's OpenMP regions bind to engine/solve/sparse.c's GOMP_parallel, which runs them
 * on the calling thread without libgomp's per-region system call (half the time of a
 * supernodal factorization when they went to libgomp). */
void GOMP_parallel(void (*body)(void *), void *data, unsigned num_threads, unsigned flags);

static void test_openmp_regions_bind_to_the_engine(void **state)
{
    (void)state;
    void *bound = dlsym(RTLD_DEFAULT, "GOMP_parallel");
    Dl_info info;
    assert_non_null(bound);
    assert_true(dladdr(bound, &info) && info.dli_fname);
    print_message("GOMP_parallel from %s\n", info.dli_fname);
    assert_ptr_equal(bound, (void *)GOMP_parallel);
}

static int thread_count(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    int n = -1;
    if (!f) return -1;
    while (fgets(line, sizeof line, f))
        if (sscanf(line, "Threads: %d", &n) == 1) break;
    fclose(f);
    return n;
}

/* In a fresh thread (OpenMP thread pools belong to the thread that opened them), count
 * the process's threads before and after a supernodal factorization and solve. */
static void *factorize_in_thread(void *arg)
{
    int *counts = arg;
    counts[0] = thread_count();
    meshd_sparse *a = sym_from(grid(80, 1.0, false, NULL)); /* supernodal */
    meshd_cholesky *ch = NULL;
    assert_int_equal(meshd_cholesky_analyze(a, &ch, NULL), MESHD_OK);
    assert_int_equal(meshd_cholesky_factorize(ch, a, NULL), MESHD_OK);
    double *b = calloc(3 * 6400, sizeof *b);
    assert_non_null(b);
    b[0] = 1;
    assert_int_equal(meshd_cholesky_solve(ch, b, 3, b, NULL), MESHD_OK);
    counts[1] = thread_count();
    free(b);
    meshd_cholesky_free(ch);
    meshd_sparse_free(a);
    return NULL;
}

static void test_factorization_stays_on_the_calling_thread(void **state)
{
    (void)state;
    meshd_sparse_init();
    if (thread_count() < 0) skip();
    int counts[2] = {0, 0};
    pthread_t th;
    assert_int_equal(pthread_create(&th, NULL, factorize_in_thread, counts), 0);
    pthread_join(th, NULL);
    assert_int_equal(counts[1], counts[0]);
}

static void test_grid_laplacian_100k_unknowns_residual(void **state)
{
    (void)state;
    const size_t g = 316, n = g * g; /* 99856 unknowns */
    double *b = malloc(3 * n * sizeof *b), *x = malloc(3 * n * sizeof *x);
    double *r = malloc(n * sizeof *r);
    assert_non_null(b);
    assert_non_null(x);
    assert_non_null(r);
    for (size_t i = 0; i < n; i++) {
        b[i] = 1.0;
        b[n + i] = sin(0.001 * (double)i);
        b[2 * n + i] = (double)(i % 17) - 8.0;
    }
    const char *env = getenv("MESHD_SPARSE_TIMING");
    int reps = env ? atoi(env) : 1;
    if (reps < 1) reps = 1;
    if (reps > 50) reps = 50;
    double t_asm[50], t_an[50], t_fac[50], t_sol[50], t_tot[50];
    size_t lnz = 0;
    for (int rep = 0; rep < reps; rep++) {
        meshd_run run;
        meshd_run_init(&run);
        double t0 = meshd_now();
        meshd_sparse *a = sym_from(grid(g, 1.0, false, &run));
        double t1 = meshd_now();
        meshd_cholesky *ch = NULL;
        assert_int_equal(meshd_cholesky_analyze(a, &ch, &run), MESHD_OK);
        double t2 = meshd_now();
        assert_int_equal(meshd_cholesky_factorize(ch, a, &run), MESHD_OK);
        double t3 = meshd_now();
        assert_int_equal(meshd_cholesky_solve(ch, b, 3, x, &run), MESHD_OK);
        double t4 = meshd_now();
        lnz = meshd_cholesky_factor_nnz(ch);
        t_asm[rep] = t1 - t0;
        t_an[rep] = t2 - t1;
        t_fac[rep] = t3 - t2;
        t_sol[rep] = t4 - t3;
        t_tot[rep] = t4 - t0;
        meshd_cholesky_free(ch);
        meshd_sparse_free(a);
    }
    for (int c = 0; c < 3; c++) {
        grid_apply(g, 1.0, false, x + c * n, r);
        double rn = 0, bn = 0;
        for (size_t i = 0; i < n; i++) {
            rn += (r[i] - b[c * n + i]) * (r[i] - b[c * n + i]);
            bn += b[c * n + i] * b[c * n + i];
        }
        assert_true(sqrt(rn) <= 1e-12 * sqrt(bn));
    }
    qsort(t_asm, (size_t)reps, sizeof(double), cmp_double);
    qsort(t_an, (size_t)reps, sizeof(double), cmp_double);
    qsort(t_fac, (size_t)reps, sizeof(double), cmp_double);
    qsort(t_sol, (size_t)reps, sizeof(double), cmp_double);
    qsort(t_tot, (size_t)reps, sizeof(double), cmp_double);
    int md = reps / 2;
    print_message("grid %zu unknowns, nnz(L) %zu, median of %d: assemble %.3fs analyze %.3fs "
                  "factorize %.3fs solve(3) %.3fs total %.3fs\n",
                  n, lnz, reps, t_asm[md], t_an[md], t_fac[md], t_sol[md], t_tot[md]);
    free(b);
    free(x);
    free(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_triplets_duplicates_are_summed),
        cmocka_unit_test(test_symmetric_conversion_keeps_upper_triangle),
        cmocka_unit_test(test_triplets_bad_entries_are_reported_at_conversion),
        cmocka_unit_test(test_create_csc_matches_triplets),
        cmocka_unit_test(test_multiply_transpose_ata_and_add),
        cmocka_unit_test(test_cholesky_poisson_three_rhs_known_solution),
        cmocka_unit_test(test_cholesky_refactorize_with_new_values),
        cmocka_unit_test(test_cholesky_not_positive_definite_is_solver_error),
        cmocka_unit_test(test_lsq_overdetermined_qr_and_normal_equations_agree),
        cmocka_unit_test(test_lsq_rank_deficient_or_underdetermined_is_solver_error),
        cmocka_unit_test(test_lu_unsymmetric_three_rhs_known_solution),
        cmocka_unit_test(test_lu_singular_is_solver_error),
        cmocka_unit_test(test_canceled_run_returns_canceled_everywhere),
        cmocka_unit_test(test_allocation_failures_are_nomem_and_leak_nothing),
        cmocka_unit_test(test_threads_solve_independently_with_their_own_errors),
        cmocka_unit_test(test_blas_is_openblas_single_threaded),
        cmocka_unit_test(test_factorization_stays_on_the_calling_thread),
        cmocka_unit_test(test_openmp_regions_bind_to_the_engine),
        cmocka_unit_test(test_grid_laplacian_100k_unknowns_residual),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
