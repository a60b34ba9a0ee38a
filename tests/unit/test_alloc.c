/* Every allocation of a read + curvature run fails in turn: each failure is reported as
 * out of memory, the output is untouched, and nothing leaks (LeakSanitizer in the SAN
 * build checks the last part). */
#include "testutil.h"

#include <string.h>

#include "alloc.h"
#include "algo/curvature.h"
#include "io/obj.h"

static const char obj_text[] =
    "# a square pyramid with a quad base and texture coordinates\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\n"
    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n"
    "f 4/4 3/3 2/2 1/1\nf 1/1 2/2 5/5\nf 2/2 3/3 5/5\nf 3/3 4/4 5/5\nf 4/4 1/1 5/5\n";

static meshd_status read_and_curvature(meshd_curvature_method method, meshd_mesh **out,
                                       meshd_stats **stats_out, meshd_run *run)
{
    meshd_mesh *in = NULL;
    meshd_status st = meshd_obj_read(obj_text, strlen(obj_text), NULL, &in, run);
    if (st) return st;
    meshd_stats *stats = meshd_stats_create(run);
    if (!stats) {
        meshd_mesh_free(in);
        return MESHD_E_NOMEM;
    }
    meshd_curvature_params p;
    meshd_curvature_params_init(&p);
    p.method = method;
    st = meshd_curvature(in, &p, out, stats, run);
    meshd_mesh_free(in);
    if (st)
        meshd_stats_free(stats);
    else
        *stats_out = stats;
    return st;
}

static void test_each_allocation_failure_is_reported_cleanly(void **state)
{
    (void)state;
    for (int method = 0; method < 2; method++) {
        long n;
        for (n = 0; n < 10000; n++) {
            meshd_run run;
            meshd_run_init(&run);
            meshd_mesh *out = (meshd_mesh *)0x1;
            meshd_stats *stats = NULL;
            meshd_alloc_fail_at(n);
            meshd_status st = read_and_curvature(method, &out, &stats, &run);
            meshd_alloc_fail_at(-1);
            if (st == MESHD_OK) {
                meshd_mesh_free(out);
                meshd_stats_free(stats);
                break;
            }
            if (st != MESHD_E_NOMEM)
                fail_msg("allocation %ld: status %d (%s), expected out of memory", n, st,
                         run.message);
            assert_int_equal(run.status, MESHD_E_NOMEM);
            assert_ptr_equal(out, (meshd_mesh *)0x1);
        }
        print_message("%s: %ld allocations, each failure reported\n", method ? "fit" : "cotan", n);
        assert_true(n > 10 && n < 10000);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_each_allocation_failure_is_reported_cleanly),
    };
    return cmocka_run_group_tests_name("alloc", tests, NULL, NULL);
}
