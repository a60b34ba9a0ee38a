/* Isotropic remeshing beside CGAL's: per shared mesh, at the input's mean edge length, the
 * default iterations (10) and feature angle (60), meshd's remesh method=isotropic (its
 * time_remesh_s: features, pieces, iterations; median of 3) and, when the anchor is given,
 * bench/anchors/cgal_remesh.cc on the same mesh with the same settings (its own time,
 * median of 3). Both results are measured here alike: vertices, min angle, share of
 * triangles under 30 degrees, the symmetric sampled Hausdorff distance to the input
 * (relative to its bounding-box diagonal).
 *
 * usage: bench_isotropic MESH_DIR [CGAL_REMESH OUT_DIR] */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include "algo/quality.h"
#include "algo/remesh.h"
#include "bench_util.h"

#define RUNS 3

static void row(const char *name, const char *who, const meshd_mesh *in, const meshd_mesh *out, double ms)
{
    meshd_tri_quality q;
    meshd_quality_triangles(out, &q);
    printf("%-16s %-6s %8zu %8zu %8.2f %8.3f %%  %8.3f %%  %9.0f\n", name, who, in->vertex_count,
           out->vertex_count, q.min_angle_deg, 100 * q.tris_below_30, 100 * bench_hausdorff(out, in), ms);
}

/* CGAL's remesher on the same mesh: its time (ms) and result, or a line saying why not. */
static void compare(const char *cgal, const char *out_dir, const char *path, const char *name,
                    const meshd_mesh *in, double length, unsigned iterations, double angle)
{
    char out_path[1200], cmd[4000], line[512];
    snprintf(out_path, sizeof out_path, "%s/cgal-isotropic-%s.obj", out_dir, name);
    /* CGAL runs for minutes on some scans (beast): a bound, reported as such */
    snprintf(cmd, sizeof cmd, "timeout 300 '%s' '%s' %.17g %u %g '%s'", cgal, path, length, iterations,
             angle, out_path);
    FILE *p = popen(cmd, "r");
    double ms = -1;
    while (p && fgets(line, sizeof line, p)) {
        const char *at = strstr(line, ": ");
        size_t nv;
        if (at && sscanf(at, ": %zu vertices, %lf ms", &nv, &ms) == 2) continue;
        fputs(line, stdout);
    }
    int rc = p ? pclose(p) : -1;
    if (rc != 0 || ms < 0) {
        printf("%-16s %-6s (no result: exit %d%s)\n", name, "cgal", rc,
               WEXITSTATUS(rc) == 124 ? ", over 300 s" : "");
        return;
    }
    meshd_mesh *o = read_or_die(out_path);
    row(name, "cgal", in, o, ms);
    meshd_mesh_free(o);
}

int main(int argc, char **argv)
{
    if (argc != 2 && argc != 4) {
        fprintf(stderr, "usage: bench_isotropic MESH_DIR [CGAL_REMESH OUT_DIR]\n");
        return 2;
    }
    const char *names[] = {"face", "camelhead", "stanford-bunny", "fertility", "bumpy-cube",
                           "fandisk", "armadillo", "beast"};
    printf("remesh method=isotropic at the mean input edge length, 10 iterations, feature angle 60%s\n",
           argc == 4 ? "; CGAL 5.5 isotropic_remeshing with the same settings" : "");
    printf("%-16s %-6s %8s %8s %8s %10s  %10s  %9s\n", "mesh", "", "in V", "out V", "min ang",
           "<30 deg", "hausdorff", "ms");
    for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s.obj", argv[1], names[i]);
        if (!bench_present(path, names[i], 16)) continue;
        meshd_mesh *in = read_or_die(path);
        meshd_remesh_params p;
        meshd_remesh_params_init(&p);
        p.method = MESHD_REMESH_ISOTROPIC;
        p.target_edge_length = meshd_mesh_mean_edge_length(in);
        p.measure_distance = false;
        double ms[RUNS];
        meshd_mesh *out = NULL;
        for (int r = 0; r < RUNS; r++) {
            meshd_mesh_free(out);
            out = NULL;
            meshd_stats *s = meshd_stats_create(NULL);
            meshd_run run;
            meshd_run_init(&run);
            if (meshd_remesh(in, &p, &out, NULL, s, &run)) {
                printf("%-16s %-6s failed: %s\n", names[i], "meshd", run.message);
                meshd_stats_free(s);
                break;
            }
            ms[r] = 1e3 * stat_num(s, "time_remesh_s");
            meshd_stats_free(s);
        }
        if (out) row(names[i], "meshd", in, out, median(ms, RUNS));
        meshd_mesh_free(out);
        if (argc == 4)
            compare(argv[2], argv[3], path, names[i], in, p.target_edge_length, p.iterations, p.feature_angle);
        meshd_mesh_free(in);
    }
    return 0;
}
