/* Draco benchmark: encode and decode time and size of meshd's Draco writer and reader on
 * stanford-bunny and armadillo, geometry only (at draco_encoder's defaults -qp 11 -cl 7 and
 * at meshd's, qp 14 cl 7) and with the curvature result's fields (meshd's defaults), next
 * to Debian's draco_encoder / draco_decoder tools on the same meshes (their own "ms to
 * encode/decode" and the wall time of the whole command, OBJ parsing and writing included).
 * Figures are medians of RUNS runs; meshd's are in-process (encode: mesh to bytes; decode:
 * bytes to a meshd mesh).
 *
 * usage: bench_draco MESH_DIR [TMP_DIR]  */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "alloc.h"
#include "bench_util.h"
#include "io/draco.h"
#include "io/obj.h"
#include "ops.h"
#include "stats.h"

#define RUNS 7

static void die(const char *what, const meshd_run *run)
{
    fprintf(stderr, "bench_draco: %s: %s\n", what, run->message);
    exit(1);
}

struct figures {
    size_t bytes;
    double encode_ms, decode_ms;
};

static struct figures measure(const meshd_mesh *m, int qp, int cl, bool vertex_id)
{
    meshd_draco_options o;
    meshd_draco_options_init(&o);
    o.vertex_id = vertex_id;
    o.quantization_bits = qp;
    o.compression_level = cl;
    double enc[RUNS], dec[RUNS];
    struct figures r = {0, 0, 0};
    for (int i = 0; i < RUNS; i++) {
        meshd_run run;
        meshd_run_init(&run);
        unsigned char *data = NULL;
        size_t size = 0;
        double t0 = meshd_now();
        if (meshd_draco_encode(m, &o, &data, &size, &run)) die("encode", &run);
        enc[i] = 1e3 * (meshd_now() - t0);
        meshd_mesh *d = NULL;
        t0 = meshd_now();
        if (meshd_draco_read(data, size, NULL, &d, &run)) die("decode", &run);
        dec[i] = 1e3 * (meshd_now() - t0);
        r.bytes = size;
        meshd_mesh_free(d);
        meshd_free(data);
    }
    r.encode_ms = median(enc, RUNS);
    r.decode_ms = median(dec, RUNS);
    return r;
}

/* Run a command, return its wall time in ms and the number after `marker` in its output
 * (the tool's own "(N ms to encode)"), or -1. */
static double run_tool(const char *cmd, const char *marker, double *self_ms)
{
    double t0 = meshd_now();
    FILE *p = popen(cmd, "r");
    if (!p) return -1;
    char line[1024];
    *self_ms = -1;
    while (fgets(line, sizeof line, p)) {
        char *at = strstr(line, "(");
        if (at && strstr(line, marker)) *self_ms = atof(at + 1);
    }
    int rc = pclose(p);
    double wall = 1e3 * (meshd_now() - t0);
    return rc == 0 ? wall : -1;
}

static size_t file_size(const char *path)
{
    struct stat sb;
    return stat(path, &sb) ? 0 : (size_t)sb.st_size;
}

static void tool_row(const char *name, const char *obj, const char *tmp, int qp)
{
    char drc[1024], out[1024], cmd[4096];
    snprintf(drc, sizeof drc, "%s/bench_draco_%s_q%d.drc", tmp, name, qp);
    snprintf(out, sizeof out, "%s/bench_draco_%s_q%d.obj", tmp, name, qp);
    double ew[RUNS], es[RUNS], dw[RUNS], ds[RUNS];
    for (int i = 0; i < RUNS; i++) {
        snprintf(cmd, sizeof cmd, "draco_encoder -i '%s' -o '%s' -qp %d -cl 7 2>&1", obj, drc, qp);
        ew[i] = run_tool(cmd, "ms to encode", &es[i]);
        snprintf(cmd, sizeof cmd, "draco_decoder -i '%s' -o '%s' 2>&1", drc, out);
        dw[i] = run_tool(cmd, "ms to decode", &ds[i]);
        if (ew[i] < 0 || dw[i] < 0) {
            printf("| %s | draco_encoder/decoder -qp %d -cl 7 | failed | | | | |\n", name, qp);
            return;
        }
    }
    printf("| %s | draco_encoder/draco_decoder -qp %d -cl 7 (geometry) | %zu | %.1f | %.1f | %.1f | %.1f |\n",
           name, qp, file_size(drc), median(es, RUNS), median(ew, RUNS), median(ds, RUNS), median(dw, RUNS));
    unlink(drc);
    unlink(out);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: bench_draco MESH_DIR [TMP_DIR]\n");
        return 2;
    }
    const char *dir = argv[1], *tmp = argc > 2 ? argv[2] : "/tmp";
    const char *names[] = {"stanford-bunny", "armadillo"};
    int have_tools = system("command -v draco_encoder >/dev/null 2>&1 && command -v draco_decoder >/dev/null 2>&1") == 0;
    printf("Draco (medians of %d runs; meshd in-process, the tools' own time and the command's wall time)\n\n", RUNS);
    printf("| mesh | coder | bytes | encode ms | encode wall ms | decode ms | decode wall ms |\n");
    printf("|---|---|---|---|---|---|---|\n");
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s.obj", dir, names[k]);
        if (access(path, R_OK) != 0) {
            printf("| %s | (missing: %s) | | | | | |\n", names[k], path);
            continue;
        }
        meshd_run run;
        meshd_run_init(&run);
        meshd_mesh *m = NULL;
        if (meshd_obj_read_file(path, NULL, &m, &run)) die(path, &run);
        struct figures g11n = measure(m, 11, 7, false), g11 = measure(m, 11, 7, true),
                       g14 = measure(m, 14, 7, true), g0 = measure(m, 0, 0, true);
        printf("| %s | meshd qp 11 cl 7 (geometry, no vertex_id) | %zu | %.1f | | %.1f | |\n", names[k],
               g11n.bytes, g11n.encode_ms, g11n.decode_ms);
        printf("| %s | meshd qp 11 cl 7 (geometry + vertex_id) | %zu | %.1f | | %.1f | |\n", names[k],
               g11.bytes, g11.encode_ms, g11.decode_ms);
        printf("| %s | meshd qp 14 cl 7 (geometry + vertex_id) | %zu | %.1f | | %.1f | |\n", names[k],
               g14.bytes, g14.encode_ms, g14.decode_ms);
        printf("| %s | meshd qp 0 cl 0 (float32, sequential) | %zu | %.1f | | %.1f | |\n", names[k],
               g0.bytes, g0.encode_ms, g0.decode_ms);

        const meshd_op *op = meshd_ops_find("curvature");
        meshd_stats *stats = meshd_stats_create(&run);
        meshd_mesh *c = NULL;
        if (!op || !stats || meshd_op_run(op, m, NULL, &c, stats, &run)) die("curvature", &run);
        struct figures f14 = measure(c, 14, 7, true), f11 = measure(c, 11, 10, true);
        printf("| %s | meshd qp 14 cl 7, curvature result (%zu fields) | %zu | %.1f | | %.1f | |\n", names[k],
               c->vertex_fields.count, f14.bytes, f14.encode_ms, f14.decode_ms);
        printf("| %s | meshd qp 11 cl 10, curvature result | %zu | %.1f | | %.1f | |\n", names[k],
               f11.bytes, f11.encode_ms, f11.decode_ms);
        if (have_tools) {
            tool_row(names[k], path, tmp, 11);
            tool_row(names[k], path, tmp, 14);
        }
        meshd_mesh_free(c);
        meshd_stats_free(stats);
        meshd_mesh_free(m);
    }
    if (!have_tools) printf("\n(draco_encoder/draco_decoder not installed: Debian package draco)\n");
    return 0;
}
