/* sparse: sparse linear algebra of the engine, over SuiteSparse 5.12.
 *
 * One small module for every linear system the algorithms build:
 *   - meshd_triplets: (row, column, value) lists that assemble a matrix; duplicates are
 *     summed when converted.
 *   - meshd_sparse: an owned compressed-column (CSC) real matrix, general or symmetric
 *     (a symmetric matrix stores its upper triangle, as CHOLMOD prefers for stype > 0);
 *     products with dense blocks, transpose, A^T A, A + s B.
 *   - meshd_cholesky: CHOLMOD supernodal/simplicial LL^T of a symmetric positive definite
 *     matrix (Davis & Hager; Chen, Davis, Hager, Rajamanickam 2008): analyze the pattern
 *     once, factorize again for new values with the same pattern (several implicit
 *     fairing steps), solve several right-hand sides at once.
 *     Used for Tutte/harmonic parameterization, implicit fairing, normal equations.
 *   - meshd_lsq: min ||A x - b|| for a tall A of full column rank, by SPQR's multifrontal
 *     QR (Davis 2011) or by the normal equations A^T A x = A^T b through meshd_cholesky.
 *     Used for LSCM and Laplacian mesh optimization.
 *   - meshd_lu: UMFPACK's unsymmetric multifrontal LU (Davis 2004) for square
 *     unsymmetric systems (mean-value and shape-preserving parameterization).
 *
 * Orderings are fixed and never METIS (METIS aborts the process when it runs out of
 * memory): AMD with a weighted postorder for Cholesky and LU, COLAMD (or AMD on A^T A for
 * very tall A) for QR.
 *
 * Arrays: dense blocks are column-major, "n x k" means k columns of n doubles each,
 * column c at offset c * n. Indices are 0-based size_t.
 *
 * Errors: every function returns a meshd_status and puts the details in run (which may
 * be NULL). CHOLMOD, SPQR and UMFPACK never print; their errors come back as
 * MESHD_E_NOMEM (allocation failed, also inside SuiteSparse: its allocations go through
 * meshd_malloc), MESHD_E_SOLVER (not positive definite, singular, rank deficient,
 * non-finite result) or MESHD_E_INTERNAL (a precondition did not hold: a dimension
 * mismatch is a bug of the caller). A failed call leaves its outputs untouched and frees
 * what it allocated. Between phases (analyze, factorize, solve) the run is polled:
 * MESHD_E_CANCELED / MESHD_E_TIMEOUT. The polls do not move the progress fraction; the
 * calling algorithm owns the stage mapping.
 *
 * Threads: objects are not shared between threads; each object owns its cholmod_common,
 * so every worker thread builds and uses its own. The only process-wide state is the
 * once-only setup (SuiteSparse allocator and printf hooks, OpenBLAS limited to one thread
 * so that BLAS threads are not multiplied by the worker count). */
#ifndef MESHD_SPARSE_H
#define MESHD_SPARSE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "run.h"

typedef struct meshd_triplets meshd_triplets;
typedef struct meshd_sparse meshd_sparse;
typedef struct meshd_cholesky meshd_cholesky;
typedef struct meshd_lsq meshd_lsq;
typedef struct meshd_lu meshd_lu;

/* ---- setup and facts ------------------------------------------------------------- */

/* The once-only process setup: route SuiteSparse allocations through meshd_malloc and
 * friends, turn SuiteSparse printing off, limit OpenBLAS to one thread.
 * Optional: every function below calls it (thread-safe, pthread_once). The server may call
 * it before starting workers. Never fails. */
void meshd_sparse_init(void);

/* A short static string naming the BLAS that CHOLMOD's calls resolve to at run time,
 * e.g. "OpenBLAS 0.3.21 Haswell (1 thread)", or "reference BLAS (libblas.so.3)".
 * For the README, `meshd version` and stats. Never NULL. */
const char *meshd_sparse_blas_name(void);

/* ---- triplets -------------------------------------------------------------------- */

/* An empty triplet list for an nrow x ncol matrix.
 * pre: nrow, ncol <= UINT32_MAX (rows and columns are stored as 32-bit indices; else NULL
 *      with MESHD_E_LIMIT).
 * capacity_hint: entries to reserve (0 is fine; the list grows).
 * Returns the list, or NULL on allocation failure (MESHD_E_NOMEM in run). */
meshd_triplets *meshd_triplets_create(size_t nrow, size_t ncol, size_t capacity_hint,
                                      meshd_run *run);

/* Append entry (i, j) += x; entries with the same (i, j) are summed on conversion.
 * pre: i < nrow, j < ncol, x finite.
 * Returns MESHD_OK; MESHD_E_NOMEM when growing failed, MESHD_E_INTERNAL for an index
 * out of range, MESHD_E_SOLVER for a non-finite value. The first failure is also kept in
 * the list and reported again (with details) by meshd_sparse_from_triplets*, so a caller
 * may add many entries and check once at the conversion. */
meshd_status meshd_triplets_add(meshd_triplets *t, size_t i, size_t j, double x);

/* Entries added so far (duplicates counted). */
size_t meshd_triplets_count(const meshd_triplets *t);

/* Forget the entries (and a recorded failure), keep the capacity: assemble new values
 * for the same pattern without reallocating. */
void meshd_triplets_clear(meshd_triplets *t);

/* Free the list; NULL does nothing. */
void meshd_triplets_free(meshd_triplets *t);

/* ---- sparse matrices ------------------------------------------------------------- */

/* A general nrow x ncol CSC matrix from the triplets: duplicates summed in the order they
 * were added (deterministic), columns sorted, explicit zeros kept (so the pattern only
 * depends on the (i, j) added, which keeps refactorization patterns stable).
 * out: set to the new matrix on success.
 * Returns MESHD_OK, MESHD_E_NOMEM, or the failure recorded by meshd_triplets_add. */
meshd_status meshd_sparse_from_triplets(const meshd_triplets *t, meshd_sparse **out,
                                        meshd_run *run) __attribute__((warn_unused_result));

/* A symmetric matrix from the triplets: only entries with i <= j (upper triangle and
 * diagonal) are kept, entries with i > j are ignored, so the caller may add the full
 * symmetric matrix (both (i, j) and (j, i), as a Laplacian assembly does) or only its
 * upper triangle. The matrix is stored as its upper triangle (CHOLMOD stype = 1).
 * pre: nrow == ncol. Otherwise as meshd_sparse_from_triplets. */
meshd_status meshd_sparse_from_triplets_sym(const meshd_triplets *t, meshd_sparse **out,
                                            meshd_run *run) __attribute__((warn_unused_result));

/* The arrays of a compressed-column matrix, for a caller that knows its pattern. */
typedef struct meshd_csc {
    int64_t *colptr;   /* ncol + 1 offsets */
    int64_t *rowind;   /* row of each entry, ascending and unique within a column */
    double *values;
} meshd_csc;

/* An nrow x ncol matrix of nnz entries that the caller fills in place through *csc
 * (allocated zero: colptr, values): column j's entries are colptr[j] .. colptr[j+1], its
 * rows ascending and unique; a symmetric matrix holds its upper triangle only (row <=
 * column). Faster than triplets where the pattern is known (a mesh's adjacency).
 * Returns MESHD_OK, MESHD_E_NOMEM, MESHD_E_INTERNAL (symmetric and not square). */
meshd_status meshd_sparse_create_csc(size_t nrow, size_t ncol, size_t nnz, bool symmetric,
                                    meshd_sparse **out, meshd_csc *csc, meshd_run *run)
    __attribute__((warn_unused_result));

/* Free a matrix; NULL does nothing. */
void meshd_sparse_free(meshd_sparse *a);

/* Rows, columns, and stored entries (the upper triangle only, for a symmetric matrix). */
size_t meshd_sparse_nrow(const meshd_sparse *a);
size_t meshd_sparse_ncol(const meshd_sparse *a);
size_t meshd_sparse_nnz(const meshd_sparse *a);

/* True for a matrix stored as symmetric (from _sym, meshd_sparse_ata, or the sum of two
 * symmetric matrices). */
bool meshd_sparse_is_symmetric(const meshd_sparse *a);

/* The value of entry (i, j), 0 when not stored (a symmetric matrix answers for both
 * triangles). O(log column length). pre: i < nrow, j < ncol (else 0). */
double meshd_sparse_get(const meshd_sparse *a, size_t i, size_t j);

/* y = A x (transpose false) or y = A^T x (transpose true), for k columns at once.
 * x:   ncol x k (nrow x k when transposed), not modified; must not overlap y.
 * y:   nrow x k (ncol x k when transposed), overwritten on success.
 * Returns MESHD_OK, MESHD_E_NOMEM; y untouched on failure. */
meshd_status meshd_sparse_multiply(const meshd_sparse *a, bool transpose, const double *x,
                                   size_t k, double *y, meshd_run *run)
    __attribute__((warn_unused_result));

/* out = A^T (a symmetric matrix is its own transpose: out is a copy).
 * Returns MESHD_OK or MESHD_E_NOMEM; *out untouched on failure. */
meshd_status meshd_sparse_transpose(const meshd_sparse *a, meshd_sparse **out,
                                    meshd_run *run) __attribute__((warn_unused_result));

/* out = A^T A, symmetric (upper triangle stored), ncol x ncol: the normal equations
 * matrix of a least-squares problem. A may be general or symmetric.
 * Returns MESHD_OK or MESHD_E_NOMEM; *out untouched on failure. */
meshd_status meshd_sparse_ata(const meshd_sparse *a, meshd_sparse **out, meshd_run *run)
    __attribute__((warn_unused_result));

/* out = A + s B; symmetric when both are, general otherwise.
 * pre: same dimensions (else MESHD_E_INTERNAL); s finite.
 * The pattern of out is the union of both patterns (entries that cancel stay stored).
 * Returns MESHD_OK, MESHD_E_NOMEM, MESHD_E_INTERNAL; *out untouched on failure. */
meshd_status meshd_sparse_add(const meshd_sparse *a, double s, const meshd_sparse *b,
                              meshd_sparse **out, meshd_run *run)
    __attribute__((warn_unused_result));

/* ---- Cholesky (symmetric positive definite) -------------------------------------- */

/* Symbolic analysis of a symmetric matrix: AMD ordering with a weighted postorder of the
 * elimination tree (never METIS), supernodal or simplicial chosen by CHOLMOD.
 * pre: a symmetric (meshd_sparse_is_symmetric), n >= 1.
 * out: a new factor object with the pattern of a; meshd_cholesky_factorize gives values.
 * Returns MESHD_OK, MESHD_E_NOMEM, MESHD_E_INTERNAL (not symmetric), MESHD_E_CANCELED,
 * MESHD_E_TIMEOUT; *out untouched on failure. */
meshd_status meshd_cholesky_analyze(const meshd_sparse *a, meshd_cholesky **out,
                                    meshd_run *run) __attribute__((warn_unused_result));

/* Numeric factorization A = L L^T; call again with new values to refactorize.
 * pre: a has exactly the pattern analyzed (same dimensions, same stored entries; checked,
 *      MESHD_E_INTERNAL otherwise).
 * Returns MESHD_OK; MESHD_E_SOLVER when A is not positive definite (message names the
 * pivot) or numerically singular (pivot ratio min/max of L's squared diagonal below
 * 10 n eps, e.g. a Laplacian with no vertex pinned);
 * MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT. After a failure the object holds no
 * usable factor until a later factorize succeeds; it is still freed by _free. */
meshd_status meshd_cholesky_factorize(meshd_cholesky *ch, const meshd_sparse *a,
                                      meshd_run *run) __attribute__((warn_unused_result));

/* Solve A X = B for k right-hand sides at once.
 * pre: the last meshd_cholesky_factorize succeeded (else MESHD_E_INTERNAL).
 * b: n x k, not modified.  x: n x k, written on success (may be the same array as b).
 * Returns MESHD_OK, MESHD_E_NOMEM, MESHD_E_SOLVER (non-finite solution, e.g. from a
 * non-finite b), MESHD_E_CANCELED, MESHD_E_TIMEOUT; x untouched on failure. */
meshd_status meshd_cholesky_solve(meshd_cholesky *ch, const double *b, size_t k, double *x,
                                  meshd_run *run) __attribute__((warn_unused_result));

/* Order of the matrix, and nonzeros of L (0 before a successful factorize): for stats. */
size_t meshd_cholesky_n(const meshd_cholesky *ch);
size_t meshd_cholesky_factor_nnz(const meshd_cholesky *ch);

/* A copy of the object (its analysis, and its factor when it has one): two matrices of one
 * pattern analyzed once, each factorized into its own copy.
 * Returns MESHD_OK or MESHD_E_NOMEM; *out untouched on failure. */
meshd_status meshd_cholesky_copy(const meshd_cholesky *ch, meshd_cholesky **out, meshd_run *run)
    __attribute__((warn_unused_result));
/* The floating-point operations of one numeric factorization (CHOLMOD's count from the
 * analysis): what a factorization's time is measured against. */
double meshd_cholesky_flops(const meshd_cholesky *ch);
/* The memory the object holds, bytes (for caches that keep factors). */
size_t meshd_cholesky_bytes(const meshd_cholesky *ch);
/* Free the object; NULL does nothing. */
void meshd_cholesky_free(meshd_cholesky *ch);

/* ---- least squares --------------------------------------------------------------- */

/* How meshd_lsq solves min ||A x - b||.
 * MESHD_LSQ_QR (the default): SPQR's rank-revealing multifrontal QR, A E = Q R, then
 *   x = E R^-1 Q^T b. Backward stable: the error grows with cond(A). Use it by default,
 *   and always when the rows mix very different weights (soft constraints with large
 *   weights) or the conditioning is not known (LSCM on a badly shaped mesh).
 * MESHD_LSQ_NORMAL: Cholesky of A^T A, then x from A^T A x = A^T b. The error grows with
 *   cond(A)^2, but the factor is smaller and faster to compute and reuse; use it for
 *   well-conditioned systems solved many times (Laplacian mesh optimization with moderate
 *   positional weights), or when A^T A is wanted anyway. */
typedef enum meshd_lsq_method {
    MESHD_LSQ_QR = 0,
    MESHD_LSQ_NORMAL = 1
} meshd_lsq_method;

/* Factor a tall matrix for least squares.
 * pre: nrow >= ncol >= 1 (symmetric storage is accepted and expanded).
 * Returns MESHD_OK; MESHD_E_SOLVER when A is rank deficient (QR: rank estimate below
 * ncol; normal equations: A^T A not positive definite or numerically singular) or
 * underdetermined (nrow < ncol); MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT;
 * *out untouched on failure. */
meshd_status meshd_lsq_factor(const meshd_sparse *a, meshd_lsq_method method,
                              meshd_lsq **out, meshd_run *run) __attribute__((warn_unused_result));

/* The least-squares solutions of k right-hand sides at once.
 * b: nrow x k, not modified.  x: ncol x k, written on success (must not overlap b).
 * Returns MESHD_OK, MESHD_E_NOMEM, MESHD_E_SOLVER (non-finite solution),
 * MESHD_E_CANCELED, MESHD_E_TIMEOUT; x untouched on failure. */
meshd_status meshd_lsq_solve(meshd_lsq *ls, const double *b, size_t k, double *x,
                             meshd_run *run) __attribute__((warn_unused_result));

/* Free the object; NULL does nothing. */
void meshd_lsq_free(meshd_lsq *ls);

/* ---- LU (square unsymmetric) ----------------------------------------------------- */

/* UMFPACK LU factorization P R A Q = L U (row scaling R, AMD/COLAMD column ordering,
 * never METIS). The object keeps a copy of A for iterative refinement in the solves.
 * pre: a square, n >= 1 (general or symmetric storage).
 * Returns MESHD_OK; MESHD_E_SOLVER when A is singular (a zero pivot, or a pivot ratio
 * min/max |U_ii| below 10 n eps); MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT;
 * *out untouched on failure. */
meshd_status meshd_lu_factor(const meshd_sparse *a, meshd_lu **out, meshd_run *run)
    __attribute__((warn_unused_result));

/* Solve A X = B for k right-hand sides.
 * b: n x k, not modified.  x: n x k, written on success (may be the same array as b).
 * Returns MESHD_OK, MESHD_E_NOMEM, MESHD_E_SOLVER, MESHD_E_CANCELED, MESHD_E_TIMEOUT;
 * x untouched on failure. */
meshd_status meshd_lu_solve(meshd_lu *lu, const double *b, size_t k, double *x,
                            meshd_run *run) __attribute__((warn_unused_result));

/* Free the object; NULL does nothing. */
void meshd_lu_free(meshd_lu *lu);

#endif
