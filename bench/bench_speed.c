/* The speed table: per operation, meshd's time (meshd_op_run on a parsed mesh, the call a
 * warm daemon's worker makes, with the daemon's malloc settings; median of 7 after a
 * warm-up), its target, and the anchor library's time in the same run (bench/anchors:
 * CGAL 5.5 and OpenMesh 9 programs, same mesh, in-process timing, when built) with the
 * ratio anchor / meshd. Large meshes are in bench_engine and bench_param.
 *
 * usage: bench_speed MESH_DIR [ANCHOR_DIR]   (ANCHOR_DIR holds cgal_ops, openmesh_smooth,
 *                                             cgal_remesh; a missing one is a "-") */
#include <malloc.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "bench_util.h"
#include "op.h"
#include "ops.h"
#include "run.h"
#include "vec3.h"

#define RUNS 7

typedef struct row {
    const char *label, *mesh, *op;
    const char *params[3][2]; /* name, value */
    double target_ms;
    const char *anchor;      /* program in ANCHOR_DIR, or NULL */
    const char *anchor_op;   /* its operation; for cgal_remesh, NULL (isotropic to 25k) */
    const char *anchor_name;
} row;

static const row rows[] = {
    {"curvature, cotan, all fields", "stanford-bunny", "curvature", {{"method", "cotan"}}, 10, NULL, NULL, NULL},
    {"curvature, jet fit", "stanford-bunny", "curvature", {{"method", "fit"}}, 20, NULL, NULL, NULL},
    {"10 explicit cotan steps", "stanford-bunny", "smooth",
     {{"method", "laplacian"}, {"weights", "cotan"}, {"iterations", "10"}}, 15, "openmesh_smooth", "explicit_cotan",
     "OpenMesh (normal component)"},
    {"10 explicit uniform steps", "stanford-bunny", "smooth",
     {{"method", "laplacian"}, {"weights", "uniform"}, {"iterations", "10"}}, 8, "openmesh_smooth", "explicit_uniform",
     "OpenMesh"},
    {"one implicit fairing step", "stanford-bunny", "smooth", {{"method", "implicit"}, {"iterations", "1"}}, 50,
     "cgal_ops", "implicit_step", "CGAL smooth_shape"},
    {"harmonic map", "face", "parameterize", {{"method", "harmonic"}}, 40, "cgal_ops", "harmonic", "CGAL DCM"},
    {"LSCM", "face", "parameterize", {{"method", "lscm"}}, 80, "cgal_ops", "lscm", "CGAL LSCM"},
    {"ABF++", "face", "parameterize", {{"method", "abf"}}, 300, NULL, NULL, NULL},
    {"remesh to 25k vertices", "face", "remesh", {{"target_vertices", "25000"}}, 300, "cgal_remesh", NULL,
     "CGAL isotropic"},
    {"remesh to 25k vertices", "stanford-bunny", "remesh", {{"target_vertices", "25000"}}, 350, "cgal_remesh", NULL,
     "CGAL isotropic"},
};

static double meshd_ms(const meshd_mesh *m, const row *r)
{
    const meshd_op *op = meshd_ops_find(r->op);
    if (!op) {
        fprintf(stderr, "bench_speed: no operation %s\n", r->op);
        exit(1);
    }
    meshd_params p;
    meshd_run run;
    meshd_run_init(&run);
    meshd_params_init(&p, op);
    for (int i = 0; i < 3 && r->params[i][0]; i++) {
        if (meshd_params_set_text(&p, r->params[i][0], r->params[i][1], &run)) {
            fprintf(stderr, "bench_speed: %s\n", run.message);
            exit(1);
        }
    }
    double t[RUNS];
    for (int i = -1; i < RUNS; i++) {
        meshd_mesh *out = NULL;
        meshd_run_init(&run);
        double t0 = meshd_now();
        if (meshd_op_run(op, m, &p, &out, NULL, &run)) {
            fprintf(stderr, "bench_speed: %s on %s: %s\n", r->op, r->mesh, run.message);
            exit(1);
        }
        if (i >= 0) t[i] = 1000 * (meshd_now() - t0);
        meshd_mesh_free(out);
    }
    return median(t, RUNS);
}

/* The anchor's time, ms, or -1 (not built, or it failed: its output says why). */
static double anchor_ms(const char *dir, const row *r, const char *path, const meshd_mesh *m)
{
    char prog[1200], cmd[3000], line[512];
    snprintf(prog, sizeof prog, "%s/%s", dir, r->anchor);
    if (access(prog, X_OK)) return -1;
    if (r->anchor_op) {
        snprintf(cmd, sizeof cmd, "'%s' %s '%s'", prog, r->anchor_op, path);
    } else {
        /* isotropic remeshing at the edge length of an equilateral mesh of 25k vertices
         * (2N triangles of area sqrt(3)/4 L^2), 10 iterations, features at 60 degrees */
        double area = 0;
        for (size_t f = 0; f < m->face_count; f++) {
            const int32_t *t = m->faces + 3 * f;
            area += meshd_triangle_area(m->positions + 3 * t[0], m->positions + 3 * t[1], m->positions + 3 * t[2]);
        }
        snprintf(cmd, sizeof cmd, "timeout 300 '%s' '%s' %.17g 10 60 '%s/cgal-speed-%s.obj'", prog, path,
                 sqrt(2 * area / (sqrt(3.0) * 25000)), dir, r->mesh);
    }
    FILE *p = popen(cmd, "r");
    double ms = -1;
    while (p && fgets(line, sizeof line, p)) {
        char who[32], what[64];
        double x;
        size_t nv;
        const char *at = strstr(line, ": ");
        if (sscanf(line, "%31s %63s %lf", who, what, &x) == 3 && r->anchor_op && !strcmp(what, r->anchor_op)) ms = x;
        else if (!r->anchor_op && at && sscanf(at, ": %zu vertices, %lf ms", &nv, &x) == 2) ms = x;
    }
    if (p && pclose(p) != 0) ms = -1;
    return ms;
}

int main(int argc, char **argv)
{
    if (argc != 2 && argc != 3) {
        fprintf(stderr, "usage: bench_speed MESH_DIR [ANCHOR_DIR]\n");
        return 2;
    }
    /* the daemon's settings (server/serve.c): finished jobs' memory is reused, not faulted in
     * again, which is what a warm daemon's job sees */
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 64 << 20);
    printf("speed: meshd_op_run in-process (a warm daemon's job), median of %d runs, ms; anchors in "
           "the same run; ratio = anchor / meshd\n",
           RUNS);
    printf("%-30s %-15s %9s %8s %5s | %-28s %9s %7s\n", "operation", "mesh", "meshd", "target", "met",
           "anchor", "anchor", "ratio");
    for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++) {
        const row *r = &rows[i];
        char path[1100];
        snprintf(path, sizeof path, "%s/%s.obj", argv[1], r->mesh);
        if (!bench_present(path, r->label, 30)) continue;
        meshd_mesh *m = read_or_die(path);
        double ms = meshd_ms(m, r);
        printf("%-30s %-15s %9.1f %8.0f %5s |", r->label, r->mesh, ms, r->target_ms, ms <= r->target_ms ? "yes" : "no");
        double a = r->anchor && argc == 3 ? anchor_ms(argv[2], r, path, m) : -1;
        if (a > 0) printf(" %-28s %9.1f %6.1fx\n", r->anchor_name, a, a / ms);
        else printf(" %-28s %9s %7s\n", r->anchor ? r->anchor_name : "-", "-", "-");
        fflush(stdout);
        meshd_mesh_free(m);
    }
    return 0;
}
