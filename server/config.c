#include "config.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum kind { STRING, INTEGER, SECONDS };

static const struct setting {
    const char *flag, *env;
    enum kind kind;
    size_t offset, size;   /* of the target field in struct config */
    const char *def;
    double min, max;
    const char *help;
} settings[] = {
#define S(field) offsetof(struct config, field), sizeof(((struct config *)0)->field)
    {"--listen", "MESHD_LISTEN", STRING, S(listen), "127.0.0.1:8080", 0, 0, "HOST:PORT to listen on"},
    {"--workers", "MESHD_WORKERS", INTEGER, S(workers), "0", 0, 256, "worker threads (0 = CPU count)"},
    {"--queue", "MESHD_QUEUE", INTEGER, S(queue), "64", 1, 1000000, "jobs waiting beyond the running ones"},
    {"--max-upload-mb", "MESHD_MAX_UPLOAD_MB", INTEGER, S(max_upload_mb), "256", 1, 65536, "largest request body, MiB"},
    {"--upload-budget-mb", "MESHD_UPLOAD_BUDGET_MB", INTEGER, S(upload_budget_mb), "1024", 1, 1048576, "memory for all request bodies in flight together, MiB (at least --max-upload-mb); past it 503 uploads-busy with Retry-After"},
    {"--max-vertices", "MESHD_MAX_VERTICES", INTEGER, S(max_vertices), "20000000", 3, 2000000000, "largest mesh, vertices"},
    {"--max-client-connections", "MESHD_MAX_CLIENT_CONNECTIONS", INTEGER, S(max_client_connections), "128", 0, 1000, "connections one client address may hold open (of 1000 in all); 0 = no limit (behind a proxy all clients share its address)"},
    {"--max-stored-mb", "MESHD_MAX_STORED_MB", INTEGER, S(max_stored_mb), "4096", 1, 1048576, "memory for the meshes held (uploads and results), MiB: over it uploads and jobs are 507; with --data-dir the least recently used leave memory instead and are read back when used"},
    {"--factor-cache-mb", "MESHD_FACTOR_CACHE_MB", INTEGER, S(factor_cache_mb), "512", 0, 1048576, "memory for matrix factors kept between jobs on one stored mesh (geodesic), MiB; 0 = none"},
    {"--job-timeout", "MESHD_JOB_TIMEOUT", SECONDS, S(job_timeout), "300", 0.01, 86400, "seconds a job may run"},
    {"--drain-timeout", "MESHD_DRAIN_TIMEOUT", SECONDS, S(drain_timeout), "30", 0, 3600, "seconds the answers in flight at a SIGTERM may take to finish (after the running jobs)"},
    {"--result-ttl", "MESHD_RESULT_TTL", SECONDS, S(result_ttl), "3600", 0.5, 31536000, "seconds meshes and finished jobs are kept"},
    {"--data-dir", "MESHD_DATA_DIR", STRING, S(data_dir), "", 0, 0, "keep meshes and jobs on disk here (survive restarts)"},
    {"--database", "MESHD_DATABASE", STRING, S(database), "", 0, 0, "the cluster: PostgreSQL URL (postgresql://USER@HOST:PORT/DB) every replica shares for jobs, meshes and results; empty = one process alone"},
    {"--lease", "MESHD_LEASE", SECONDS, S(lease), "10", 1, 3600, "the cluster: seconds a replica's claim on a running job lasts without renewal (renewed every third of it); a replica lost for longer has its jobs run again elsewhere"},
    {"--max-attempts", "MESHD_MAX_ATTEMPTS", INTEGER, S(max_attempts), "3", 1, 100, "the cluster: claims of a job whose replica is lost before it is failed (job-lost)"},
    {"--token-file", "MESHD_TOKEN_FILE", STRING, S(token_file), "", 0, 0, "file holding the bearer token clients must send"},
    {"--cors-origin", "MESHD_CORS_ORIGIN", STRING, S(cors_origin), "", 0, 0, "origin allowed by CORS (or *)"},
    {"--allowed-hosts", "MESHD_ALLOWED_HOSTS", STRING, S(allowed_hosts), "", 0, 0, "comma-separated host names requests may name in Host, besides localhost, IP addresses and the --listen host (* = any): against DNS rebinding"},
    {"--web-dir", "MESHD_WEB_DIR", STRING, S(web_dir), "", 0, 0, "the web viewer's files, served at / (default: web/ beside the binary, else ../share/meshd/web)"},
#undef S
};
#define NSETTINGS (sizeof settings / sizeof settings[0])

static int set(struct config *cfg, const struct setting *s, const char *value, const char *from)
{
    char *field = (char *)cfg + s->offset;
    if (s->kind == STRING) {
        if (strlen(value) >= s->size) {
            fprintf(stderr, "meshd: %s %s: longer than %zu characters\n", from, s->flag, s->size - 1);
            return -1;
        }
        memcpy(field, value, strlen(value) + 1);
        return 0;
    }
    char *end;
    errno = 0;
    double x = strtod(value, &end);
    if (end == value || *end || errno || (s->kind == INTEGER && x != (double)(long)x)) {
        fprintf(stderr, "meshd: %s %s: '%s' is not %s\n", from, s->flag, value,
                s->kind == INTEGER ? "an integer" : "a number of seconds");
        return -1;
    }
    if (x < s->min || x > s->max) {
        fprintf(stderr, "meshd: %s %s = %s is out of range [%g, %g]\n", from, s->flag, value,
                s->min, s->max);
        return -1;
    }
    if (s->kind == INTEGER)
        *(long *)field = (long)x;
    else
        *(double *)field = x;
    return 0;
}

static int read_token(struct config *cfg)
{
    FILE *f = fopen(cfg->token_file, "r");
    if (!f) {
        fprintf(stderr, "meshd: --token-file %s: %s\n", cfg->token_file, strerror(errno));
        return -1;
    }
    size_t n = fread(cfg->token, 1, sizeof cfg->token - 1, f);
    fclose(f);
    cfg->token[n] = 0;
    while (n && (cfg->token[n - 1] == '\n' || cfg->token[n - 1] == '\r' || cfg->token[n - 1] == ' '))
        cfg->token[--n] = 0;
    if (n == 0) {
        fprintf(stderr, "meshd: --token-file %s is empty\n", cfg->token_file);
        return -1;
    }
    return 0;
}

/* No --web-dir: the bundle `make web` puts beside the binary (build/meshd, build/web),
 * else the installed layout (/usr/local/bin/meshd, /usr/local/share/meshd/web); when
 * neither has an index.html, the first, so that `/` says where it looked. */
static void default_web_dir(struct config *cfg)
{
    char exe[960];   /* leaves room for the suffixes in cfg->web_dir */
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n <= 0) return;
    exe[n] = 0;
    char *slash = strrchr(exe, '/');
    if (!slash) return;
    *slash = 0;
    const char *candidates[] = {"/web", "/../share/meshd/web"};
    for (size_t i = 0; i < 2; i++) {
        char index[1100];
        snprintf(index, sizeof index, "%s%s/index.html", exe, candidates[i]);
        if (access(index, R_OK) == 0) {
            snprintf(cfg->web_dir, sizeof cfg->web_dir, "%s%s", exe, candidates[i]);
            return;
        }
    }
    snprintf(cfg->web_dir, sizeof cfg->web_dir, "%s/web", exe);
}

int config_load(struct config *cfg, int argc, char **argv)
{
    memset(cfg, 0, sizeof *cfg);
    for (size_t i = 0; i < NSETTINGS; i++)
        if (set(cfg, &settings[i], settings[i].def, "default")) return -1;
    for (size_t i = 0; i < NSETTINGS; i++) {
        const char *v = getenv(settings[i].env);
        if (v && set(cfg, &settings[i], v, settings[i].env)) return -1;
    }
    for (int a = 1; a < argc; a++) {
        const char *arg = argv[a], *value = NULL;
        const struct setting *s = NULL;
        for (size_t i = 0; i < NSETTINGS && !s; i++) {
            size_t n = strlen(settings[i].flag);
            if (strncmp(arg, settings[i].flag, n) == 0 && (arg[n] == 0 || arg[n] == '=')) {
                s = &settings[i];
                value = arg[n] == '=' ? arg + n + 1 : NULL;
            }
        }
        if (!s) {
            fprintf(stderr, "meshd: serve: unknown flag '%s'\n", arg);
            config_usage(stderr);
            return -1;
        }
        if (!value) {
            if (a + 1 >= argc) {
                fprintf(stderr, "meshd: serve: %s needs a value\n", arg);
                return -1;
            }
            value = argv[++a];
        }
        if (set(cfg, s, value, "flag")) return -1;
    }
    const char *colon = strrchr(cfg->listen, ':');
    char *end = NULL;
    long port = colon ? strtol(colon + 1, &end, 10) : -1;
    if (!colon || colon == cfg->listen || !end || *end || end == colon + 1 || port < 0 || port > 65535) {
        fprintf(stderr, "meshd: serve: --listen '%s' is not HOST:PORT (e.g. 127.0.0.1:8080)\n",
                cfg->listen);
        return -1;
    }
    if (cfg->workers == 0) {
        long n = sysconf(_SC_NPROCESSORS_ONLN);
        cfg->workers = n > 0 ? n : 1;
    }
    if (cfg->token_file[0] && read_token(cfg)) return -1;
    if (!cfg->web_dir[0]) default_web_dir(cfg);
    return 0;
}

void config_usage(FILE *f)
{
    fprintf(f, "meshd serve flags (environment twin, default):\n");
    for (size_t i = 0; i < NSETTINGS; i++)
        fprintf(f, "  %-16s %-20s %-16s %s\n", settings[i].flag, settings[i].env,
                settings[i].def[0] ? settings[i].def : "(none)", settings[i].help);
}
