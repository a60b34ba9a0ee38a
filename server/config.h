/* config: the settings of `meshd serve`, one table (name, environment twin, type, bounds,
 * default, help). Environment first, then the command line overrides it. */
#ifndef MESHD_SERVER_CONFIG_H
#define MESHD_SERVER_CONFIG_H

#include <stddef.h>
#include <stdio.h>

struct config {
    char listen[256];        /* HOST:PORT */
    long workers;
    long queue;
    long max_upload_mb;
    long upload_budget_mb;   /* all request bodies in flight together */
    long max_vertices;
    long factor_cache_mb;    /* matrix factors kept per stored mesh */
    long max_stored_mb;      /* meshes held in memory (uploads and results) */
    long max_client_connections; /* open connections per client address, 0 = no limit */
    double job_timeout;      /* seconds */
    double drain_timeout;    /* seconds transfers in flight may take after SIGTERM */
    double result_ttl;       /* seconds */
    char data_dir[1024];     /* "" = memory store */
    char database[1024];     /* the cluster's PostgreSQL URL, "" = single mode */
    double lease;            /* seconds a replica's claim on a running job lasts unrenewed */
    long max_attempts;       /* claims of a job before a lost lease fails it */
    char token_file[1024];   /* "" = no auth */
    char cors_origin[256];   /* "" = no CORS */
    char allowed_hosts[1024]; /* Host names served besides localhost and IP literals; "*" any */
    char web_dir[1024];      /* the web viewer's files ("" = found beside the binary) */
    char token[256];         /* read from token_file */
};

/* Fill cfg from defaults, MESHD_* variables and argv (argv[0] is "serve").
 * Returns 0, or -1 after printing what is wrong (unknown flag, bad value, range). */
int config_load(struct config *cfg, int argc, char **argv)
    __attribute__((warn_unused_result));

/* Print the flags with their environment twins, defaults and help. */
void config_usage(FILE *f);

#endif
