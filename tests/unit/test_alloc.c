/* Every allocation of a read + curvature run fails in turn: each failure is reported as
 * out of memory, the output is untouched, and nothing leaks (LeakSanitizer in the SAN
 * build checks the last part). */
#include "testutil.h"

#include <string.h>

#include "alloc.h"
#include "algo/curvature.h"
#include "io/obj.h"

/* Reads the OBJ text (in memory: the file was read before counting) and computes its
 * curvature. */
static meshd_status read_and_curvature(const char *obj_text, size_t len,
                                       meshd_curvature_method method, meshd_mesh **out,
                                       meshd_stats **stats_out, meshd_run *run)
{
    meshd_mesh *in = NULL;
    meshd_status st = meshd_obj_read(obj_text, len, NULL, &in, run);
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
    /* a square pyramid with a quad base and texture coordinates */
    size_t len;
    char *obj_text = read_test_data("pyramid_uv.obj", &len);
    for (int method = 0; method < 2; method++) {
        long n;
        for (n = 0; n < 10000; n++) {
            meshd_run run;
            meshd_run_init(&run);
            meshd_mesh *out = (meshd_mesh *)0x1;
            meshd_stats *stats = NULL;
            meshd_alloc_fail_at(n);
            meshd_status st = read_and_curvature(obj_text, len, method, &out, &stats, &run);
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
    free(obj_text);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_each_allocation_failure_is_reported_cleanly),
    };
    return cmocka_run_group_tests_name("alloc", tests, NULL, NULL);
}
