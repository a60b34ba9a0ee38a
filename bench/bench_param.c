/* Parameterization benchmark: per method on camelhead, face and face subdivided to about
 * 1.6 M vertices: the stage times (assembly, factorization incl. the symbolic analysis,
 * solve, abf's angles (whose factorizations are in the factorize column too), total) and the quality figures (area-weighted mean of sigma1/sigma2, flipped
 * triangles). Medians of several runs.
 *
 * usage: bench_param MESH_DIR */
#include <stdio.h>
#include <sys/stat.h>

#include "bench_util.h"
#include "algo/parameterize.h"

#define RUNS 5

static const char *const methods[] = {"tutte", "shape_preserving", "mean_value", "harmonic", "lscm", "abf"};

static void bench(const meshd_mesh *m, const char *label, int runs)
{
    for (int method = 0; method <= MESHD_PARAM_ABF; method++) {
        double t[5][RUNS], distortion = 0, flips = 0, steps = 0;
        for (int i = 0; i < runs; i++) {
            meshd_param_params p;
            meshd_param_params_init(&p);
            p.method = (meshd_param_method)method;
            meshd_stats *s = meshd_stats_create(NULL);
            meshd_mesh *out = NULL;
            meshd_run run;
            meshd_run_init(&run);
            double t0 = meshd_now();
            if (meshd_parameterize(m, &p, &out, s, &run)) {
                printf("%-24s %-16s failed: %s\n", label, methods[method], run.message);
                meshd_stats_free(s);
                return;
            }
            t[3][i] = meshd_now() - t0;
            t[0][i] = stat_num(s, "time_assemble_s");
            t[1][i] = stat_num(s, "time_factorize_s");
            t[2][i] = stat_num(s, "time_solve_s");
            t[4][i] = method == MESHD_PARAM_ABF ? stat_num(s, "time_angles_s") : 0;
            steps = method == MESHD_PARAM_ABF ? stat_num(s, "abf_newton_steps") : 0;
            distortion = stat_num(s, "angle_distortion_mean");
            flips = stat_num(s, "flipped_triangles");
            meshd_mesh_free(out);
            meshd_stats_free(s);
        }
        printf("%-24s %9zu %-16s %9.1f %9.1f %7.1f %8.1f %8.1f %10.4f %6.0f %6.0f\n", label, m->vertex_count,
               methods[method], 1e3 * median(t[0], runs), 1e3 * median(t[1], runs),
               1e3 * median(t[2], runs), 1e3 * median(t[4], runs), 1e3 * median(t[3], runs), distortion,
               flips, steps);
        fflush(stdout);
    }
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : "../shared/meshes";
    printf("parameterization: medians of %d runs (3 on the subdivided face); times in ms; "
           "factorize includes the symbolic analysis\n", RUNS);
    printf("%-24s %9s %-16s %9s %9s %7s %8s %8s %10s %6s %6s\n", "mesh", "vertices", "method", "assemble",
           "factorize", "solve", "angles", "total", "sigma1/2", "flips", "steps");
    char path[1024];
    static const char *names[] = {"camelhead.obj", "face.obj"};
    for (size_t i = 0; i < 2; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        struct stat sb;
        if (stat(path, &sb) != 0) continue;
        meshd_mesh *m = read_or_die(path);
        bench(m, names[i], RUNS);
        if (i == 1) { /* face split 1-to-4 three times: 1.6 M vertices */
            for (int level = 0; level < 3; level++) {
                meshd_mesh *s = subdivide(m);
                meshd_mesh_free(m);
                m = s;
            }
            bench(m, "face x64 (subdiv)", 3);
        }
        meshd_mesh_free(m);
    }
    return 0;
}
