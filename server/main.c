/* meshd: the command line (DESIGN.md §4).
 *
 *   meshd process OPERATION INPUT OUTPUT [--param NAME=VALUE]... [--stats FILE] [--format FMT]
 *   meshd info    INPUT [--format FMT]
 *   meshd ops     [--json]
 *   meshd version
 *
 *   meshd serve   [flags]   (server/serve.c)
 *
 * Exit codes: 0 done, 2 bad usage or parameters, 3 bad input mesh, 4 operation failed on a
 * valid mesh, 5 internal error (including out of memory and failing to write the output). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "alloc.h"
#include "facts.h"
#include "io/io.h"
#include "io/json_io.h"
#include "ops.h"
#include "server.h"
#include "solve/sparse.h"
#include "topology.h"
#include "version.h"

enum { EXIT_DONE = 0, EXIT_USAGE = 2, EXIT_INPUT = 3, EXIT_FAILED = 4, EXIT_INTERNAL = 5 };

/* The usage of each command (`meshd CMD --help` prints its own; `meshd --help` all). */
static const char serve_usage[] =
    "  meshd serve   [--listen HOST:PORT] [--workers N] [--queue N] [--max-upload-mb N]\n"
    "                [--upload-budget-mb N] [--max-vertices N] [--job-timeout S]\n"
    "                [--drain-timeout S] [--result-ttl S] [--data-dir DIR]\n"
    "                [--token-file FILE] [--cors-origin ORIGIN]\n"
    "                [--allowed-hosts LIST] [--web-dir DIR] [--max-client-connections N]\n"
    "                [--max-stored-mb N] [--factor-cache-mb N]\n"
    "                [--database URL] [--lease S] [--max-attempts N]   (each has a MESHD_* twin)\n";
static const char process_usage[] =
    "  meshd process OPERATION[,OPERATION...] INPUT OUTPUT [--param [STEP.]NAME=VALUE]...\n"
    "                [--stats FILE]   (a pipeline: each step on the previous one's output)\n"
    "                [--importance-png FILE]   (remesh: its importance map as a PNG)\n"
    "                [--format obj|ply|drc|json|gltf|glb] [--draco-qp N] [--draco-cl N]\n"
    "                [--draco-vertex-id true|false] [--draco-gltf true|false]\n"
    "                (meshd process OPERATION --help: that operation's parameters)\n";
static const char info_usage[] = "  meshd info    INPUT [--format obj|ply|drc]\n";
static const char ops_usage[] = "  meshd ops     [--json]\n";
static const char version_usage[] = "  meshd version\n";
static const char formats_text[] =
    "Formats follow the file extension (input .obj .ply .drc; output .obj .ply .drc .json\n"
    ".gltf .glb);\n"
    "'-' is stdin/stdout, with --format naming the format there (stdin is sniffed without\n"
    "it). --draco-* set the Draco output: quantization bits (0: none, default 14), compression\n"
    "level 0..10 (default 7), the vertex_id attribute (default true); --draco-gltf true\n"
    "compresses a .gltf/.glb with KHR_draco_mesh_compression at those settings.\n"
    "`process` prints its stats as one JSON object on stdout (to --stats FILE when\n"
    "OUTPUT is '-').\n";

static void print_usage(FILE *f)
{
    fprintf(f, "usage:\n%s%s%s%s%s%s", serve_usage, process_usage, info_usage, ops_usage,
            version_usage, formats_text);
}

static int usage(const char *fmt, const char *arg)
{
    if (fmt) {
        fprintf(stderr, "meshd: ");
        fprintf(stderr, fmt, arg);
        fprintf(stderr, "\n");
    }
    print_usage(stderr);
    return EXIT_USAGE;
}

/* The exit code of an engine status. */
static int exit_code(meshd_status st)
{
    switch (st) {
    case MESHD_OK: return EXIT_DONE;
    case MESHD_E_PARAM: return EXIT_USAGE;
    case MESHD_E_INPUT:
    case MESHD_E_IO:
    case MESHD_E_LIMIT: return EXIT_INPUT;
    case MESHD_E_TOPOLOGY:
    case MESHD_E_SOLVER:
    case MESHD_E_CANCELED:
    case MESHD_E_TIMEOUT: return EXIT_FAILED;
    case MESHD_E_NOMEM:
    case MESHD_E_INTERNAL: return EXIT_INTERNAL;
    }
    return EXIT_INTERNAL;
}

/* Print the run's error as "meshd: WHAT: message" and return its exit code. */
static int report(const char *what, const meshd_run *run)
{
    /* engine messages name their input line themselves */
    fprintf(stderr, "meshd: %s: %s\n", what, run->message[0] ? run->message
                                                              : meshd_status_name(run->status));
    return exit_code(run->status);
}

/* Read all of stdin into memory. */
static char *slurp_stdin(size_t *size)
{
    size_t cap = 1 << 20, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        size_t got = fread(buf + n, 1, cap - n, stdin);
        n += got;
        if (got == 0) break;
        if (n == cap) {
            char *bigger = realloc(buf, cap *= 2);
            if (!bigger) free(buf);
            buf = bigger;
        }
    }
    *size = n;
    return buf;
}

static meshd_status read_input(const char *path, meshd_format format, meshd_mesh **out,
                               meshd_run *run)
{
    if (strcmp(path, "-") != 0) return meshd_io_read_file(path, format, NULL, out, run);
    size_t size;
    char *data = slurp_stdin(&size);
    if (!data) return meshd_fail(run, MESHD_E_NOMEM, "out of memory reading stdin");
    meshd_status st = meshd_io_read(data, size, format, NULL, out, run);
    free(data);
    return st;
}

static int cmd_process(int argc, char **argv)
{
    if (argc < 4) return usage("process needs OPERATION INPUT OUTPUT", NULL);
    /* OPERATION, or a pipeline OP1,OP2,...: each step runs on the previous one's output */
    const meshd_op *ops[MESHD_MAX_STEPS];
    size_t n = 0;
    meshd_run run;
    meshd_run_init(&run);
    if (meshd_steps_parse(argv[1], ops, &n, &run)) return usage("%s", run.message);
    const meshd_op *op = ops[n - 1];
    bool makes_picture = false;
    for (size_t k = 0; k < n; k++) makes_picture |= ops[k]->run_picture != NULL;
    const char *in_path = argv[2], *out_path = argv[3], *stats_path = NULL, *png_path = NULL;
    meshd_format format = MESHD_FORMAT_UNKNOWN;
    static meshd_params params[MESHD_MAX_STEPS]; /* 25 KB each; one command per process */
    meshd_stats *step_stats[MESHD_MAX_STEPS] = {0};
    for (size_t k = 0; k < n; k++) meshd_params_init(&params[k], ops[k]);
    meshd_write_options wopts;
    meshd_write_options_init(&wopts);

    for (int i = 4; i < argc; i++) {
        const char *a = argv[i], *val = NULL;
        if (strncmp(a, "--param=", 8) == 0) {
            val = a + 8;
        } else if (strcmp(a, "--param") == 0 && i + 1 < argc) {
            val = argv[++i];
        } else if (strcmp(a, "--stats") == 0 && i + 1 < argc) {
            stats_path = argv[++i];
            continue;
        } else if (strcmp(a, "--importance-png") == 0 && i + 1 < argc) {
            if (!makes_picture)
                return usage("--importance-png: operation %s makes no importance map (remesh does)",
                             op->name);
            png_path = argv[++i];
            continue;
        } else if (strcmp(a, "--format") == 0 && i + 1 < argc) {
            format = meshd_format_from_name(argv[++i]);
            if (format == MESHD_FORMAT_UNKNOWN) return usage("unknown format '%s'", argv[i]);
            continue;
        } else if (strncmp(a, "--draco-", 8) == 0 && strlen(a) < 32 && i + 1 < argc) {
            char opt[32]; /* --draco-qp -> draco_qp */
            snprintf(opt, sizeof opt, "%s", a + 2);
            for (char *c = opt; *c; c++) if (*c == '-') *c = '_';
            int r = meshd_write_options_set_text(&wopts, opt, argv[++i], &run);
            if (r < 0) return usage("unexpected argument '%s'", a);
            if (r) return report("parameter", &run);
            continue;
        } else {
            return usage("unexpected argument '%s'", a);
        }
        char name[64];
        const char *eq = strchr(val, '=');
        if (!eq || eq == val || (size_t)(eq - val) >= sizeof name)
            return usage("--param takes NAME=VALUE, got '%s'", val);
        memcpy(name, val, (size_t)(eq - val));
        name[eq - val] = 0;
        /* a pipeline: STEP.NAME (an operation's name or a 1-based index) picks the steps;
         * a plain NAME goes to every step that has that parameter; the last one given wins */
        if (meshd_steps_set_text(ops, params, n, name, eq + 1, false, &run)) return report("parameter", &run);
    }

    if (meshd_steps_check(ops, params, n, &run)) return report("parameter", &run);
    bool out_stdout = strcmp(out_path, "-") == 0;
    meshd_format out_format = out_stdout ? format : meshd_format_from_path(out_path);
    if (out_format == MESHD_FORMAT_UNKNOWN)
        return usage(out_stdout ? "output to stdout needs --format" :
                                  "cannot tell the output format of '%s' (use .obj, .ply, .drc or .json)",
                     out_path);
    if (!meshd_format_writable(out_format))
        return usage("writing %s is not supported", meshd_format_name(out_format));
    meshd_format in_format = strcmp(in_path, "-") == 0 && !out_stdout ? format : MESHD_FORMAT_UNKNOWN;

    meshd_mesh *in = NULL, *result = NULL;
    int rc = EXIT_DONE;
    for (size_t k = 0; k < n; k++)
        if (!(step_stats[k] = meshd_stats_create(&run))) {
            rc = report("process", &run);
            goto done;
        }
    meshd_stats *stats = step_stats[n - 1]; /* the result's: the last step's */
    if (read_input(in_path, in_format, &in, &run)) {
        rc = report(in_path, &run);
        goto done;
    }
    unsigned char *png = NULL;
    size_t png_size = 0;
    meshd_step steps[MESHD_MAX_STEPS];
    for (size_t k = 0; k < n; k++) steps[k] = (meshd_step){ops[k], &params[k]};
    if (meshd_steps_run(steps, n, in, &result, step_stats, png_path ? &png : NULL, &png_size, &run)) {
        rc = report(n > 1 ? "pipeline" : op->name, &run);
        goto done;
    }
    if (png_path && !png) { /* remesh draws its importance map with method=importance only */
        fprintf(stderr, "meshd: --importance-png: this run made no importance map (remesh makes one "
                        "with method=importance)\n");
        rc = EXIT_USAGE;
        goto done;
    }
    if (png_path) {
        FILE *pf = fopen(png_path, "wb");
        bool written = pf && fwrite(png, 1, png_size, pf) == png_size;
        if (pf && fclose(pf) != 0) written = false;
        meshd_free(png);
        if (!written) {
            fprintf(stderr, "meshd: cannot write %s: %s\n", png_path, strerror(errno));
            rc = EXIT_INTERNAL;
            goto done;
        }
    }
    FILE *f = out_stdout ? stdout : fopen(out_path, "wb");
    if (!f) {
        fprintf(stderr, "meshd: cannot write %s: %s\n", out_path, strerror(errno));
        rc = EXIT_INTERNAL;
        goto done;
    }
    meshd_status st = meshd_io_write_opts(f, out_format, result, stats, &wopts, &run);
    if ((out_stdout ? fflush(f) : fclose(f)) != 0 && st == MESHD_OK)
        st = meshd_fail(&run, MESHD_E_IO, "writing %s failed: %s", out_path, strerror(errno));
    if (st) {
        rc = report(out_path, &run);
        /* a failed write is not a bad input: a result the format cannot hold (MESHD_E_INPUT
         * from a writer) is a failure on this mesh, a write error an internal one */
        if (rc == EXIT_INPUT) rc = st == MESHD_E_IO ? EXIT_INTERNAL : EXIT_FAILED;
        goto done;
    }
    FILE *sf = stats_path ? fopen(stats_path, "w") : out_stdout ? NULL : stdout;
    if (stats_path && !sf) {
        fprintf(stderr, "meshd: cannot write %s: %s\n", stats_path, strerror(errno));
        rc = EXIT_INTERNAL;
        goto done;
    }
    if (sf) { /* a pipeline: {"steps": [each step's stats]} */
        meshd_status written = MESHD_OK;
        if (n > 1) fputs("{\"steps\": [", sf);
        for (size_t k = n > 1 ? 0 : n - 1; k < n && !written; k++) {
            if (k && n > 1) fputs(", ", sf);
            written = meshd_json_write_stats(sf, step_stats[k], &run);
        }
        if (n > 1) fputs("]}", sf);
        fputc('\n', sf);
        if ((sf != stdout ? fclose(sf) : fflush(sf)) || written) {
            fprintf(stderr, "meshd: writing the stats to %s failed: %s\n",
                    stats_path ? stats_path : "stdout", strerror(errno));
            rc = EXIT_INTERNAL;
        }
    }
done:
    meshd_mesh_free(in);
    meshd_mesh_free(result);
    for (size_t k = 0; k < n; k++) meshd_stats_free(step_stats[k]);
    return rc;
}

static int cmd_info(int argc, char **argv)
{
    if (argc < 2) return usage("info needs INPUT", NULL);
    meshd_format format = MESHD_FORMAT_UNKNOWN;
    for (int i = 2; i < argc; i++) {
        if (strcmp(argv[i], "--format") == 0 && i + 1 < argc) {
            format = meshd_format_from_name(argv[++i]);
            if (format == MESHD_FORMAT_UNKNOWN) return usage("unknown format '%s'", argv[i]);
        } else {
            return usage("unexpected argument '%s'", argv[i]);
        }
    }
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    if (read_input(argv[1], format, &m, &run)) return report(argv[1], &run);
    meshd_topology *t = NULL;
    if (meshd_topology_compute(m, &t, &run)) {
        meshd_mesh_free(m);
        return report(argv[1], &run);
    }
    cJSON *o = facts_json(m, t);
    char *text = o ? cJSON_Print(o) : NULL;
    int rc = EXIT_DONE;
    if (text)
        puts(text);
    else
        rc = usage("out of memory", NULL), rc = EXIT_INTERNAL;
    cJSON_free(text);
    cJSON_Delete(o);
    meshd_topology_free(t);
    meshd_mesh_free(m);
    return rc;
}

static const char *type_label(const meshd_param_decl *d, char *buf, size_t n)
{
    switch (d->type) {
    case MESHD_PARAM_INT: snprintf(buf, n, "int %g..%g, default %g", d->min, d->max, d->def); break;
    case MESHD_PARAM_NUMBER: snprintf(buf, n, "number %g..%g, default %g", d->min, d->max, d->def); break;
    case MESHD_PARAM_BOOL: snprintf(buf, n, "bool, default %s", d->def ? "true" : "false"); break;
    case MESHD_PARAM_LIST: snprintf(buf, n, "list of numbers %g..%g, e.g. 3,17,40", d->min, d->max); break;
    case MESHD_PARAM_ENUM: {
        size_t len = 0;
        for (int c = 0; d->choices[c] && len < n; c++)
            len += (size_t)snprintf(buf + len, n - len, "%s%s", c ? "|" : "", d->choices[c]);
        if (len < n) snprintf(buf + len, n - len, ", default %s", d->choices[(int)d->def]);
        break;
    }
    }
    return buf;
}

/* One operation as `meshd ops` lists it: its summary, its parameters, its fields. */
static void print_op(const meshd_op *op)
{
    printf("%s — %s\n", op->name, op->summary);
    char buf[256];
    for (size_t k = 0; k < op->param_count; k++)
        printf("  %-18s %s\n  %-18s   %s\n", op->params[k].name,
               type_label(&op->params[k], buf, sizeof buf), "", op->params[k].description);
    printf("  fields:");
    for (size_t k = 0; k < op->field_count; k++)
        if (op->fields[k].dims > 1) printf(" %s(%u)", op->fields[k].name, (unsigned)op->fields[k].dims);
        else printf(" %s", op->fields[k].name);
    printf("\n");
}

static int cmd_ops(int argc, char **argv)
{
    bool json = argc > 1 && strcmp(argv[1], "--json") == 0;
    if (argc > 2 || (argc == 2 && !json)) return usage("ops takes only --json", NULL);
    meshd_run run;
    meshd_run_init(&run);
    if (json) return meshd_ops_write_json(stdout, &run) ? report("ops", &run) : EXIT_DONE;
    for (size_t i = 0; i < meshd_ops_count(); i++) print_op(meshd_ops_at(i));
    return EXIT_DONE;
}

static int cmd_version(int argc, char **argv)
{
    (void)argv;
    if (argc > 1) return usage("version takes no arguments", NULL);
    printf("meshd %s (BLAS: %s)\n", MESHD_VERSION, meshd_sparse_blas_name());
    return EXIT_DONE;
}

static const struct {
    const char *name;
    int (*run)(int argc, char **argv);
} commands[] = {
    {"serve", serve_main},
    {"process", cmd_process},
    {"info", cmd_info},
    {"ops", cmd_ops},
    {"version", cmd_version},
};

/* `meshd CMD ... --help`: that command's usage (serve: every flag with its environment
 * twin and default; process OPERATION: the operation's parameters), exit 0. */
static int command_help(int argc, char **argv)
{
    const char *cmd = argv[1];
    if (strcmp(cmd, "serve") == 0) {
        printf("usage:\n%s", serve_usage);
        config_usage(stdout);
    } else if (strcmp(cmd, "process") == 0) {
        const meshd_op *op = argc > 2 ? meshd_ops_find(argv[2]) : NULL;
        if (op) {
            print_op(op);
            printf("(--param NAME=VALUE for each; meshd process --help for the rest)\n");
        } else {
            printf("usage:\n%s%s", process_usage, formats_text);
            printf("operations:");
            for (size_t i = 0; i < meshd_ops_count(); i++) printf(" %s", meshd_ops_at(i)->name);
            printf("\n");
        }
    } else if (strcmp(cmd, "info") == 0) {
        printf("usage:\n%s", info_usage);
    } else if (strcmp(cmd, "ops") == 0) {
        printf("usage:\n%s", ops_usage);
    } else if (strcmp(cmd, "version") == 0) {
        printf("usage:\n%s", version_usage);
    } else {
        return usage("unknown command '%s'", cmd);
    }
    return EXIT_DONE;
}

int main(int argc, char **argv)
{
    if (argc < 2) return usage(NULL, NULL);
    if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
        strcmp(argv[1], "help") == 0) {
        print_usage(stdout);
        return EXIT_DONE;
    }
    if (strcmp(argv[1], "--version") == 0) return cmd_version(1, argv + 1);
    for (int i = 2; i < argc; i++)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) return command_help(argc, argv);
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (strcmp(argv[1], commands[i].name) == 0) return commands[i].run(argc - 1, argv + 1);
    return usage("unknown command '%s'", argv[1]);
}
