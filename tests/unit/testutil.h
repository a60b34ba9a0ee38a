/* Helpers shared by the unit tests (cmocka). */
#ifndef MESHD_TESTUTIL_H
#define MESHD_TESTUTIL_H

#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

#include "io/io.h"

/* cmocka's assert_float_equal compares as float: this one is for doubles, |a-b| <= tol. */
#define assert_near(a, b, tol)                                                              \
    do {                                                                                     \
        double a_ = (a), b_ = (b), t_ = (tol);                                               \
        if (!(fabs(a_ - b_) <= t_))                                                          \
            fail_msg("%s = %.17g, expected %s = %.17g within %.3g (off by %.3g)", #a, a_,    \
                     #b, b_, t_, fabs(a_ - b_));                                             \
    } while (0)

/* Path of a mesh in ../shared/meshes, or NULL (and a skip message) when it is absent. */
static inline const char *shared_mesh(const char *name)
{
    static char path[512];
    const char *dir = getenv("MESHD_SHARED_MESHES");
    snprintf(path, sizeof path, "%s/%s", dir ? dir : "../shared/meshes", name);
    FILE *f = fopen(path, "rb");
    if (!f) {
        print_message("skipping: %s not found (../shared/meshes is absent)\n", path);
        return NULL;
    }
    fclose(f);
    return path;
}

/* The mesh of that name in ../shared/meshes, read by its extension (OBJ, PLY, Draco), or
 * NULL (and a skip message) when it is absent; a mesh that does not read fails the test. */
static inline meshd_mesh *read_shared_mesh(const char *name)
{
    const char *path = shared_mesh(name);
    if (!path) return NULL;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    if (meshd_io_read_file(path, MESHD_FORMAT_UNKNOWN, NULL, &m, &run))
        fail_msg("%s: %s", path, run.message);
    return m;
}

#endif
