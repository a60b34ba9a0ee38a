/* Geodesic distance (heat method): the precomputation (intrinsic triangulation, operators,
 * factorizations) of a first query, and a second query on the same mesh that reuses the
 * factors from a cache as the daemon does, split into its heat and Poisson solves; per
 * shared mesh, medians of several runs, ms.
 *
 * usage: bench_geodesic MESH_DIR */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "algo/geodesic.h"
#include "bench_util.h"
#include "cache.h"

#define RUNS 5

/* One query; *ms its wall time. */
static meshd_stats *run_once(const meshd_mesh *m, const meshd_geodesic_params *p, meshd_run *run,
                             double *ms)
{
    meshd_stats *s = meshd_stats_create(NULL);
    meshd_mesh *out = NULL;
    double t0 = meshd_now();
    meshd_status st = meshd_geodesic(m, p, &out, s, run);
    *ms = 1e3 * (meshd_now() - t0);
    if (st) {
        fprintf(stderr, "bench_geodesic: %s\n", run->message);
        exit(1);
    }
    meshd_mesh_free(out);
    return s;
}

static void bench_mesh(const char *dir, const char *name)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    if (!bench_present(path, name, 20)) return;
    meshd_mesh *m = read_or_die(path);
    double src[] = {0};
    meshd_geodesic_params p;
    meshd_geodesic_params_init(&p);
    p.sources = (meshd_list){src, 1};
    double first[RUNS], intrinsic[RUNS], ops[RUNS], fact[RUNS], again[RUNS], heat[RUNS], poisson[RUNS];
    double nnz = 0, mb = 0;
    for (int i = 0; i < RUNS; i++) {
        meshd_cache *cache = meshd_cache_create((size_t)1 << 32);
        meshd_run run;
        meshd_run_init(&run);
        run.cache = cache;
        run.cache_key = "bench";
        meshd_stats *s = run_once(m, &p, &run, &first[i]);
        intrinsic[i] = 1e3 * stat_num(s, "time_intrinsic_s");
        ops[i] = 1e3 * stat_num(s, "time_operators_s");
        fact[i] = 1e3 * stat_num(s, "time_factorize_s");
        nnz = stat_num(s, "factor_nnz"), mb = stat_num(s, "factor_bytes") / (1 << 20);
        meshd_stats_free(s);
        src[0] = (double)(m->vertex_count / 2); /* another source: the same factors */
        s = run_once(m, &p, &run, &again[i]);
        if (stat_num(s, "factor_reused") != 1) {
            fprintf(stderr, "bench_geodesic: %s: the factors were not reused\n", name);
            exit(1);
        }
        heat[i] = 1e3 * stat_num(s, "time_heat_s");
        poisson[i] = 1e3 * stat_num(s, "time_poisson_s");
        meshd_stats_free(s);
        src[0] = 0;
        meshd_cache_free(cache);
    }
    printf("%-20s %8zu %9.1f %9.1f %9.1f %9.1f %9.2f %8.2f %8.2f %10.0f %7.1f\n", name, m->vertex_count,
           median(first, RUNS), median(intrinsic, RUNS), median(ops, RUNS), median(fact, RUNS),
           median(again, RUNS), median(heat, RUNS), median(poisson, RUNS), nnz, mb);
    meshd_mesh_free(m);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: bench_geodesic MESH_DIR\n");
        return 2;
    }
    printf("geodesic (heat method, robust Laplacian, Neumann), medians of %d runs, ms\n", RUNS);
    printf("%-20s %8s %9s %9s %9s %9s %9s %8s %8s %10s %7s\n", "mesh", "vertices", "first", "intrinsic",
           "operators", "factorize", "reused", "heat", "poisson", "factor_nnz", "MiB");
    const char *meshes[] = {"spot.obj", "fandisk.obj", "stanford-bunny.obj", "face.obj", "armadillo.obj"};
    for (size_t i = 0; i < sizeof meshes / sizeof meshes[0]; i++) bench_mesh(argv[1], meshes[i]);
    return 0;
}
