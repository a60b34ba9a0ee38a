/* Simplification to 10 % of the faces (default parameters) per shared mesh: time (setup +
 * collapses, medians of 3), the sampled Hausdorff distance to the input both ways, min
 * angle. With `--compare NAME RESULT.obj ...`, the same distance measured on another
 * simplifier's result of that mesh (an anchor: bench/anchors/openmesh_decimate.cc), so
 * both are measured alike, at that result's face count for meshd.
 *
 * usage: bench_simplify MESH_DIR [--compare MESH RESULT.obj]... */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "algo/quality.h"
#include "algo/simplify.h"
#include "bench_util.h"

#define RUNS 3

static void row(const char *label, const meshd_mesh *in, size_t target, const char *other)
{
    meshd_simplify_params p;
    meshd_simplify_params_init(&p);
    p.target_faces = target;
    p.measure_distance = false;
    double ms[RUNS];
    meshd_mesh *out = NULL;
    meshd_stats *s = NULL;
    for (int i = 0; i < RUNS; i++) {
        meshd_mesh_free(out);
        meshd_stats_free(s);
        s = meshd_stats_create(NULL);
        out = NULL;
        meshd_run run;
        meshd_run_init(&run);
        if (meshd_simplify(in, &p, &out, s, &run)) {
            fprintf(stderr, "bench_simplify: %s: %s\n", label, run.message);
            exit(1);
        }
        ms[i] = 1e3 * (stat_num(s, "time_setup_s") + stat_num(s, "time_collapse_s"));
    }
    meshd_tri_quality q;
    meshd_quality_triangles(out, &q);
    printf("%-20s %-10s %8zu %8zu %9.2f %%  %6.1f %9.1f\n", label, "meshd", in->face_count, out->face_count,
           100 * bench_hausdorff(out, in), q.min_angle_deg, median(ms, RUNS));
    if (other) {
        meshd_mesh *o = read_or_die(other);
        meshd_quality_triangles(o, &q);
        printf("%-20s %-10s %8zu %8zu %9.2f %%  %6.1f %9s\n", label, "compared", in->face_count, o->face_count,
               100 * bench_hausdorff(o, in), q.min_angle_deg, "-");
        meshd_mesh_free(o);
    }
    meshd_stats_free(s);
    meshd_mesh_free(out);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: bench_simplify MESH_DIR [--compare MESH RESULT.obj]...\n");
        return 2;
    }
    printf("simplify to 10 %% of the faces, default parameters; medians of %d runs, ms\n", RUNS);
    printf("%-20s %-10s %8s %8s %11s %7s %9s\n", "mesh", "by", "faces", "result", "Hausdorff", "min°", "ms");
    const char *meshes[] = {"stanford-bunny.obj", "face.obj", "fertility.obj", "armadillo.obj"};
    for (size_t i = 0; i < sizeof meshes / sizeof meshes[0]; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", argv[1], meshes[i]);
        if (!bench_present(path, meshes[i], 20)) continue;
        meshd_mesh *in = read_or_die(path);
        const char *other = NULL;
        for (int a = 2; a + 2 < argc; a += 3)
            if (strcmp(argv[a], "--compare") == 0 && strcmp(argv[a + 1], meshes[i]) == 0) other = argv[a + 2];
        size_t target = (size_t)(0.1 * (double)in->face_count + 0.5);
        if (other) { /* at the other's face count */
            meshd_mesh *o = read_or_die(other);
            target = o->face_count;
            meshd_mesh_free(o);
        }
        row(meshes[i], in, target, other);
        meshd_mesh_free(in);
    }
    /* a scan-sized mesh: armadillo split 1-to-4 three times (2.77 M vertices), to 1 % */
    char path[1024];
    snprintf(path, sizeof path, "%s/armadillo.obj", argv[1]);
    struct stat sb;
    if (!stat(path, &sb)) {
        meshd_mesh *m = read_or_die(path);
        for (int k = 0; k < 3; k++) {
            meshd_mesh *sub = subdivide(m);
            meshd_mesh_free(m);
            m = sub;
        }
        meshd_simplify_params p;
        meshd_simplify_params_init(&p);
        p.target_ratio = 0.01;
        p.measure_distance = false;
        meshd_stats *s = meshd_stats_create(NULL);
        meshd_mesh *out = NULL;
        meshd_run run;
        meshd_run_init(&run);
        if (meshd_simplify(m, &p, &out, s, &run)) {
            fprintf(stderr, "bench_simplify: armadillo x64: %s\n", run.message);
            return 1;
        }
        printf("%-20s %-10s %8zu %8zu %11s %7s %9.0f  (one run; setup %.0f ms)\n", "armadillo x64", "meshd",
               m->face_count, out->face_count, "-", "-",
               1e3 * (stat_num(s, "time_setup_s") + stat_num(s, "time_collapse_s")), 1e3 * stat_num(s, "time_setup_s"));
        meshd_stats_free(s);
        meshd_mesh_free(out);
        meshd_mesh_free(m);
    }
    return 0;
}
