/* Remesh benchmark: per-stage times (medians of 3 runs, distance not measured) and the
 * quality figures (min angle, share of triangles under 30 degrees, Hausdorff distance,
 * vertex-count error; one run with the distance) for face and camelhead (disks) and
 * stanford-bunny (cut: 5 boundary loops) and bumpy-cube (closed), at 5k, 20k and 100k
 * vertices, uniform sampling (curvature_weight 0).
 *
 * usage: bench_remesh MESH_DIR [OUT_DIR]   (OUT_DIR: also write the 20k results as OBJ and
 *     their importance maps as PNG there, and bumpy-cube at 5k uniform and with
 *     curvature_weight 2: the README's figures, see tools/render_mesh.py) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "alloc.h"
#include "mesh.h"
#include "io/obj.h"
#include "algo/remesh.h"
#include "io/png.h"
#include "bench_util.h"

#define RUNS 3

static const char *const stages[] = {"parameterize", "importance", "sampling", "lloyd",
                                     "delaunay", "lift", "improve"};
#define NSTAGES 7

/* The remeshed mesh as STEM SUFFIX.obj and its importance map as STEM_importance.png, for
 * the README's pictures (best effort: a file that cannot be written is skipped). */
static void write_pictures(const char *stem, const char *suffix, const meshd_mesh *out,
                           const double *map, unsigned resolution)
{
    char path[1200];
    snprintf(path, sizeof path, "%s%s.obj", stem, suffix);
    FILE *fo = fopen(path, "w");
    if (fo) {
        meshd_status written = meshd_obj_write(fo, out, NULL);
        if (fclose(fo) || written) fprintf(stderr, "bench: writing %s failed\n", path);
    }
    unsigned char *png = NULL;
    size_t size = 0;
    if (meshd_png_map(map, resolution, resolution, &png, &size, NULL) == MESHD_OK) {
        snprintf(path, sizeof path, "%s_importance.png", stem);
        FILE *f = fopen(path, "wb");
        if (f) fwrite(png, 1, size, f), fclose(f);
        meshd_free(png);
    }
}

static void bench(const char *dir, const char *name, const char *out_dir)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s.obj", dir, name);
    if (!bench_present(path, name, 16)) return;
    meshd_mesh *in = read_or_die(path);
    size_t targets[3] = {5000, 20000, 100000};
    for (int k = 0; k < 3; k++) {
        double t[NSTAGES][RUNS], total[RUNS];
        meshd_remesh_params p;
        meshd_remesh_params_init(&p);
        p.target_vertices = targets[k];
        p.measure_distance = false;
        for (int r = 0; r < RUNS; r++) {
            meshd_stats *s = meshd_stats_create(NULL);
            meshd_mesh *out = NULL;
            meshd_run run;
            meshd_run_init(&run);
            double t0 = meshd_now();
            if (meshd_remesh(in, &p, &out, NULL, s, &run)) {
                printf("%-16s %6zu: failed: %s\n", name, targets[k], run.message);
                meshd_stats_free(s);
                goto next;
            }
            total[r] = meshd_now() - t0;
            for (int q = 0; q < NSTAGES; q++) {
                char key[64];
                snprintf(key, sizeof key, "time_%s_s", stages[q]);
                t[q][r] = stat_num(s, key);
            }
            meshd_mesh_free(out);
            meshd_stats_free(s);
        }
        /* quality, once, with the distance */
        p.measure_distance = true;
        meshd_stats *s = meshd_stats_create(NULL);
        meshd_mesh *out = NULL;
        double *map = NULL;
        meshd_run run;
        meshd_run_init(&run);
        if (meshd_remesh(in, &p, &out, &map, s, &run)) {
            printf("%-16s %6zu: failed: %s\n", name, targets[k], run.message);
            meshd_stats_free(s);
            continue;
        }
        printf("%-16s %6zu: %6zu v (%+.2f%%)  min angle %5.2f  <30: %.3f%%  hausdorff %.3f%%"
               "  total %6.0f ms:", name, targets[k], out->vertex_count,
               100 * stat_num(s, "vertex_count_error"), stat_num(s, "min_angle_deg"),
               100 * stat_num(s, "triangles_below_30_share"), 100 * stat_num(s, "hausdorff"),
               1000 * median(total, RUNS));
        for (int q = 0; q < NSTAGES; q++) printf(" %s %.0f", stages[q], 1000 * median(t[q], RUNS));
        printf("\n");
        if (out_dir && targets[k] == 20000) {
            char stem[1100];
            snprintf(stem, sizeof stem, "%s/remesh_%s", out_dir, name);
            write_pictures(stem, "_20k", out, map, p.resolution);
        }
        meshd_free(map);
        meshd_mesh_free(out);
        meshd_stats_free(s);
    next:;
    }
    meshd_mesh_free(in);
}

/* The README's curvature-weighted figure: bumpy-cube at 5k, uniform and weighted. */
static void figures(const char *dir, const char *out_dir)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/bumpy-cube.obj", dir);
    struct stat sb;
    if (stat(path, &sb)) return;
    meshd_mesh *in = read_or_die(path);
    for (int w = 0; w <= 2; w += 2) {
        meshd_remesh_params p;
        meshd_remesh_params_init(&p);
        p.target_vertices = 5000;
        p.curvature_weight = w;
        meshd_stats *s = meshd_stats_create(NULL);
        meshd_mesh *out = NULL;
        double *map = NULL;
        if (meshd_remesh(in, &p, &out, &map, s, NULL) == MESHD_OK) {
            printf("bumpy-cube 5000, curvature_weight %d: %zu v, min angle %.2f, <30: %.3f%%, "
                   "hausdorff %.3f%%\n", w, out->vertex_count, stat_num(s, "min_angle_deg"),
                   100 * stat_num(s, "triangles_below_30_share"), 100 * stat_num(s, "hausdorff"));
            char stem[1100];
            snprintf(stem, sizeof stem, "%s/remesh_bumpy-cube_w%d", out_dir, w);
            write_pictures(stem, "", out, map, p.resolution);
        }
        meshd_free(map);
        meshd_mesh_free(out);
        meshd_stats_free(s);
    }
    meshd_mesh_free(in);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: bench_remesh MESH_DIR [OUT_DIR]\n");
        return 2;
    }
    printf("remesh (importance, uniform; stage times in ms, medians of %d runs)\n", RUNS);
    const char *names[] = {"face", "camelhead", "stanford-bunny", "bumpy-cube"};
    for (int i = 0; i < 4; i++) bench(argv[1], names[i], argc > 2 ? argv[2] : NULL);
    if (argc > 2) figures(argv[1], argv[2]);
    return 0;
}
