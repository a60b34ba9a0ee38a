/* Fixtures shared by the unit tests (cmocka), in the manner of the PMP library's
 * tests/helpers.h: small meshes built in code, the shared and tests/data meshes, and the
 * checks several suites make. testutil.c is linked into every test binary.
 *
 * Builders fail the test (assert) instead of returning NULL; the caller frees what they
 * return. Paths under tests/data are relative to the project root, where tests/run.sh and
 * `make test-unit` run the binaries. */
#ifndef MESHD_TESTUTIL_H
#define MESHD_TESTUTIL_H

#include <math.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

#include "io/io.h"
#include "mesh.h"
#include "op.h"
#include "stats.h"

/* cmocka's assert_float_equal compares as float: this one is for doubles, |a-b| <= tol. */
#define assert_near(a, b, tol)                                                              \
    do {                                                                                     \
        double a_ = (a), b_ = (b), t_ = (tol);                                               \
        if (!(fabs(a_ - b_) <= t_))                                                          \
            fail_msg("%s = %.17g, expected %s = %.17g within %.3g (off by %.3g)", #a, a_,    \
                     #b, b_, t_, fabs(a_ - b_));                                             \
    } while (0)

/* ---- meshes built in code ------------------------------------------------------------ */

/* A mesh with nv positions (3 doubles each) and nf faces (3 indices each), copied. */
meshd_mesh *mesh_of(size_t nv, const double *pos, size_t nf, const int32_t *faces);

/* mesh_of over two static arrays, counting their elements. */
#define MESH(pos, faces) \
    mesh_of(sizeof(pos) / sizeof(double) / 3, pos, sizeof(faces) / sizeof(int32_t) / 3, faces)

/* (0,0,0), (1,0,0), (0,1,0): one face. */
meshd_mesh *mesh_triangle(void);
/* The unit square in z = 0, two faces (0,1,2), (0,2,3). */
meshd_mesh *mesh_square(void);
/* The corner tetrahedron (origin and the three unit points), outward. */
meshd_mesh *mesh_tetrahedron(void);
/* The octahedron of the six unit points, outward (+-x, +-y, +-z in that order). */
meshd_mesh *mesh_octahedron(void);
/* Three triangles on the edge 0-1: a non-manifold edge. */
meshd_mesh *mesh_three_on_edge(void);
/* An nu x nv grid wrapped both ways on a torus (R = 2, r = 0.5), vertex i * nv + j, two
 * triangles (a, b, c), (a, c, d) per cell. shuffle renames vertex k to (7 k) mod nu nv, so
 * that neighbour rows are not built in order by accident (nu nv coprime with 7). */
meshd_mesh *mesh_torus_grid(int nu, int nv, bool shuffle);
/* Moebius strip of n quads: top t_i = i, bottom b_i = n + i, the last quad glued back
 * with top and bottom swapped. */
meshd_mesh *mesh_moebius(int n);
/* a and b side by side as one mesh (b's indices shifted, b moved by dx); frees a and b. */
meshd_mesh *mesh_join(meshd_mesh *a, meshd_mesh *b, double dx);
/* The unit icosphere (meshd_shape_sphere) with radial noise of +-amp from seed. */
meshd_mesh *mesh_noisy_sphere(unsigned subdivisions, double amp, uint64_t seed);

/* ---- meshes from files --------------------------------------------------------------- */

/* Path of a mesh in ../shared/meshes (MESHD_SHARED_MESHES overrides), or NULL (and a skip
 * message) when it is absent. */
const char *shared_mesh(const char *name);
/* The mesh of that name in ../shared/meshes, read by its extension (OBJ, PLY, Draco), or
 * NULL (and a skip message) when it is absent; a mesh that does not read fails the test. */
meshd_mesh *read_shared_mesh(const char *name);
/* The bytes of tests/data/<name>, NUL-terminated (*len without the NUL, len may be NULL);
 * a missing file fails the test. Free with free(). */
char *read_test_data(const char *name, size_t *len);

/* ---- checks -------------------------------------------------------------------------- */

/* The number of stat key, failing the test when there is none. */
double stat_number(const meshd_stats *s, const char *key);
/* Per-vertex flags of the vertices on an edge with one face; *count (may be NULL) gets
 * how many. Free with free(). */
bool *boundary_flags(const meshd_mesh *m, size_t *count);
/* qsort comparator of doubles, ascending. */
int cmp_double(const void *a, const void *b);
/* Fails unless a and b are the same double, bit for bit (so -0 != 0 and NaNs compare). */
void assert_same_double(double a, double b);

/* Run op on in with its params struct (op->run), or fail the test with the run's message;
 * the output must pass meshd_mesh_validate. stats: NULL, or receives the run's stats (the
 * caller frees them). */
meshd_mesh *run_op_or_fail(const meshd_op *op, const meshd_mesh *in, const void *params, meshd_stats **stats);

/* Run op on in with its params struct (op->run), failing allocation n for n = 0, 1, ...
 * until a run succeeds (before limit): every failed run must answer MESHD_E_NOMEM and
 * leave its output untouched (and free what it took: the sanitizer build checks).
 * Returns the n at which the run succeeded. */
long assert_op_survives_allocation_failures(const meshd_op *op, const meshd_mesh *in,
                                            const void *params, long limit);

/* ---- progress ------------------------------------------------------------------------ */

/* What a run's progress callback reported: the first and last fractions, how many calls,
 * whether a fraction ever went back; raises flag at call number cancel_at (0: never), so
 * a test can cancel from the n-th report (set run.cancel = &log.flag). */
typedef struct progress_log {
    double first, last;
    size_t calls;
    bool backwards;
    size_t cancel_at;
    atomic_int flag;
} progress_log;
/* The progress callback that fills a progress_log (user). */
void progress_record(void *user, double fraction, const char *stage);

#endif
