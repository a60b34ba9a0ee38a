/* Many components: every operation, default parameters (remesh at one target for both),
 * on a mesh of 10,000 small closed parts and on one closed mesh of about the same size, so
 * a speed cliff with many pieces (one chart, one factorization, one importance map each)
 * shows as a ratio. Medians of 3 runs.
 *
 * usage: bench_pieces [PARTS] */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_util.h"
#include "ops.h"
#include "shapes.h"

#define RUNS 3

/* n copies of a 42-vertex sphere on a grid, one mesh. */
static meshd_mesh *parts(size_t n)
{
    meshd_mesh *one = meshd_shape_sphere(0.4, 1, NULL);
    meshd_mesh *m = one ? meshd_mesh_create(n * one->vertex_count, n * one->face_count, NULL) : NULL;
    if (!m) {
        fprintf(stderr, "bench_pieces: out of memory\n");
        exit(1);
    }
    size_t side = 1;
    while (side * side < n) side++;
    for (size_t k = 0; k < n; k++) {
        double dx = (double)(k % side), dy = (double)(k / side);
        for (size_t v = 0; v < one->vertex_count; v++) {
            double *p = m->positions + 3 * (k * one->vertex_count + v);
            const double *q = one->positions + 3 * v;
            p[0] = q[0] + dx, p[1] = q[1] + dy, p[2] = q[2];
        }
        for (size_t f = 0; f < 3 * one->face_count; f++)
            m->faces[3 * k * one->face_count + f] = one->faces[f] + (int32_t)(k * one->vertex_count);
    }
    meshd_mesh_free(one);
    return m;
}

/* The median time of op on m in ms (NAN on failure, with the message printed). */
static double time_op(const meshd_op *op, const meshd_mesh *m, const meshd_params *p, double *charts)
{
    double t[RUNS];
    for (int i = 0; i < RUNS; i++) {
        meshd_run run;
        meshd_run_init(&run);
        meshd_stats *s = meshd_stats_create(NULL);
        meshd_mesh *out = NULL;
        double t0 = meshd_now();
        meshd_status st = meshd_op_run(op, m, p, &out, s, &run);
        t[i] = 1e3 * (meshd_now() - t0);
        if (charts) *charts = stat_num(s, strcmp(op->name, "remesh") ? "charts" : "pieces");
        meshd_stats_free(s);
        meshd_mesh_free(out);
        if (st) {
            printf("  %s failed: %s\n", op->name, run.message);
            return -1;
        }
    }
    return median(t, RUNS);
}

int main(int argc, char **argv)
{
    size_t n = argc > 1 ? (size_t)atol(argv[1]) : 10000;
    meshd_mesh *many = parts(n);
    meshd_mesh *one = meshd_shape_sphere(1, 6, NULL); /* 40,962 vertices */
    while (one->vertex_count < many->vertex_count / 2) {
        meshd_mesh *finer = subdivide(one);
        meshd_mesh_free(one);
        one = finer;
    }
    printf("many components: %zu parts (%zu vertices, %zu faces) against one sphere (%zu vertices, "
           "%zu faces); medians of %d runs, ms; remesh at target_vertices = %zu for both\n",
           n, many->vertex_count, many->face_count, one->vertex_count, one->face_count, RUNS,
           many->vertex_count);
    printf("%-14s %-17s %10s %10s %10s %10s\n", "operation", "method", "parts", "one", "ratio/vertex", "charts");
    for (size_t i = 0; i < meshd_ops_count(); i++) {
        const meshd_op *op = meshd_ops_at(i);
        meshd_params p;
        meshd_params_init(&p, op);
        meshd_run run;
        meshd_run_init(&run);
        char target[32];
        snprintf(target, sizeof target, "%zu", many->vertex_count);
        if (!strcmp(op->name, "remesh") && meshd_params_set_text(&p, "target_vertices", target, &run)) {
            printf("  %s\n", run.message);
            continue;
        }
        double charts = 0;
        double a = time_op(op, many, &p, &charts), b = time_op(op, one, &p, NULL);
        double per = (a / (double)many->vertex_count) / (b / (double)one->vertex_count);
        printf("%-14s %-17s %10.0f %10.0f %10.2f %10.0f\n", op->name, "default", a, b, per, charts);
        fflush(stdout);
    }
    meshd_mesh_free(many);
    meshd_mesh_free(one);
    return 0;
}
