/* Engine benchmark: OBJ read time and throughput, curvature stage times for both methods,
 * and peak memory per vertex of read + curvature, per mesh; plus a mesh of over a million
 * vertices made by subdividing armadillo. Figures are medians of several runs.
 *
 * usage: bench_engine MESH_DIR [TMP_DIR]  */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "algo/curvature.h"
#include "mesh.h"
#include "io/obj.h"
#include "algo/smooth.h"
#include "solve/sparse.h"
#include "bench_util.h"

#define RUNS 7

/* Peak resident memory of read + curvature (fit) in a child, minus the child's baseline,
 * per vertex. */
static double bytes_per_vertex(const char *path, size_t vertices)
{
    int fd[2];
    if (pipe(fd)) return -1;
    pid_t pid = fork();
    if (pid == 0) {
        struct rusage before, after;
        getrusage(RUSAGE_SELF, &before);
        meshd_mesh *m = read_or_die(path), *out = NULL;
        if (meshd_curvature(m, NULL, &out, NULL, NULL)) _exit(1);
        getrusage(RUSAGE_SELF, &after);
        double delta = 1024.0 * (double)(after.ru_maxrss - before.ru_maxrss);
        if (write(fd[1], &delta, sizeof delta) != sizeof delta) _exit(1);
        _exit(0);
    }
    double delta = -1;
    if (read(fd[0], &delta, sizeof delta) != sizeof delta) delta = -1;
    waitpid(pid, NULL, 0);
    close(fd[0]);
    close(fd[1]);
    return delta / (double)vertices;
}

static void bench_mesh(const char *path, const char *label)
{
    struct stat sb;
    if (stat(path, &sb)) {
        printf("%-22s (missing, skipped)\n", label);
        return;
    }
    double read_t[RUNS];
    meshd_mesh *m = NULL;
    for (int i = 0; i < RUNS; i++) {
        meshd_mesh_free(m);
        double t0 = meshd_now();
        m = read_or_die(path);
        read_t[i] = meshd_now() - t0;
    }
    double rt = median(read_t, RUNS);
    double stage[2][4][RUNS]; /* method x (geometry, adjacency, curvature, total) x run */
    for (int method = 0; method < 2; method++)
        for (int i = 0; i < RUNS; i++) {
            meshd_curvature_params p;
            meshd_curvature_params_init(&p);
            p.method = method;
            meshd_stats *s = meshd_stats_create(NULL);
            meshd_mesh *out = NULL;
            double t0 = meshd_now();
            if (meshd_curvature(m, &p, &out, s, NULL)) {
                fprintf(stderr, "bench: curvature failed\n");
                exit(1);
            }
            stage[method][3][i] = meshd_now() - t0;
            stage[method][0][i] = stat_num(s, "time_geometry_s");
            stage[method][1][i] = stat_num(s, "time_adjacency_s");
            stage[method][2][i] = stat_num(s, "time_curvature_s");
            meshd_mesh_free(out);
            meshd_stats_free(s);
        }
    double bpv = bytes_per_vertex(path, m->vertex_count);
    printf("%-22s %9zu %8.2f %7.0f", label, m->vertex_count, 1e3 * rt,
           (double)sb.st_size / rt / 1e6);
    for (int method = 0; method < 2; method++)
        printf(" | %6.2f %6.2f %6.2f %7.2f", 1e3 * median(stage[method][0], RUNS),
               1e3 * median(stage[method][1], RUNS), 1e3 * median(stage[method][2], RUNS),
               1e3 * median(stage[method][3], RUNS));
    printf(" | %5.0f\n", bpv);
    fflush(stdout);
    meshd_mesh_free(m);
}

/* Smoothing: per method, the median time per iteration; for implicit also the CHOLMOD
 * phases (analyze once, factorize and solve per step) from the stats. */
static void bench_smooth(const meshd_mesh *m, const char *label, int runs)
{
    static const char *names[] = {"laplacian", "taubin", "implicit", "lmo"};
    printf("%-22s %9zu", label, m->vertex_count);
    double phases[3][RUNS];
    for (int method = 0; method < 4; method++) {
        double per_it[RUNS];
        for (int i = 0; i < runs; i++) {
            meshd_smooth_params p;
            meshd_smooth_params_init(&p);
            p.method = method;
            p.iterations = method <= MESHD_SMOOTH_TAUBIN ? 10 : 2;
            meshd_stats *s = meshd_stats_create(NULL);
            meshd_mesh *out = NULL;
            meshd_run run;
            meshd_run_init(&run);
            if (meshd_smooth(m, &p, &out, s, &run)) {
                printf(" | %s failed: %s\n", names[method], run.message);
                meshd_stats_free(s);
                return;
            }
            per_it[i] = stat_num(s, "time_smooth_s") / stat_num(s, "iterations_run");
            if (method == MESHD_SMOOTH_IMPLICIT) {
                phases[0][i] = stat_num(s, "time_analyze_s");
                phases[1][i] = stat_num(s, "time_factorize_s") / stat_num(s, "iterations_run");
                phases[2][i] = stat_num(s, "time_solve_s") / stat_num(s, "iterations_run");
            }
            meshd_mesh_free(out);
            meshd_stats_free(s);
        }
        printf(" | %s %8.2f", names[method], 1e3 * median(per_it, runs));
    }
    printf(" | implicit analyze %.2f factorize %.2f solve %.2f\n", 1e3 * median(phases[0], runs),
           1e3 * median(phases[1], runs), 1e3 * median(phases[2], runs));
    fflush(stdout);
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : "../shared/meshes";
    const char *tmp = argc > 2 ? argv[2] : "/tmp";
    static const char *names[] = {"spot.obj", "fandisk.obj", "camelhead.obj", "face.obj",
                                  "stanford-bunny.obj", "armadillo.obj"};
    printf("meshd engine benchmark: medians of %d runs; times in ms; BLAS %s\n", RUNS,
           meshd_sparse_blas_name());
    printf("%-22s %9s %8s %7s | %-30s | %-30s | %5s\n", "mesh", "vertices", "read", "MB/s",
           "cotan: geom   adj  curv  total", "fit:   geom   adj  curv  total", "B/vtx");
    char path[1024];
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        bench_mesh(path, names[i]);
    }
    /* over a million vertices: armadillo split 1-to-4 three times (2.77 M vertices) */
    snprintf(path, sizeof path, "%s/armadillo.obj", dir);
    struct stat sb;
    if (stat(path, &sb) == 0) {
        meshd_mesh *m = read_or_die(path);
        for (int level = 0; level < 3; level++) {
            meshd_mesh *s = subdivide(m);
            meshd_mesh_free(m);
            m = s;
        }
        char big[1024];
        snprintf(big, sizeof big, "%s/meshd-bench-armadillo-x64.obj", tmp);
        FILE *f = fopen(big, "wb");
        if (!f || meshd_obj_write(f, m, NULL) || fclose(f)) {
            fprintf(stderr, "bench: cannot write %s\n", big);
            return 1;
        }
        meshd_mesh_free(m);
        bench_mesh(big, "armadillo x64 (subdiv)");
        unlink(big);
    }
    printf("\nsmoothing, ms per iteration (10 explicit iterations, 2 implicit steps / lmo solves; "
           "default parameters, cotan weights)\n");
    snprintf(path, sizeof path, "%s/stanford-bunny.obj", dir);
    struct stat bst;
    if (stat(path, &bst) == 0) {
        meshd_mesh *m = read_or_die(path);
        bench_smooth(m, "stanford-bunny.obj", RUNS);
        meshd_mesh_free(m);
        snprintf(path, sizeof path, "%s/armadillo.obj", dir);
        m = read_or_die(path);
        for (int level = 0; level < 2; level++) {
            meshd_mesh *sub = subdivide(m);
            meshd_mesh_free(m);
            m = sub;
        }
        bench_smooth(m, "armadillo x16 (subdiv)", 3);
        meshd_mesh_free(m);
    }
    printf("\n");
    return 0;
}
