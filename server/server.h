/* server: the daemon's parts, passed explicitly (no globals). */
#ifndef MESHD_SERVER_SERVER_H
#define MESHD_SERVER_SERVER_H

#include <stdatomic.h>

#include "config.h"

struct MHD_Daemon;
struct store;
struct jobs;
struct metrics;
struct http_watch;
struct parsers;
struct idem;
struct db;

struct server {
    struct config cfg;
    struct MHD_Daemon *mhd;
    struct store *store;
    struct jobs *jobs;
    struct parsers *parsers;   /* upload parsing threads */
    struct metrics *metrics;
    struct idem *idem;         /* the Idempotency-Keys (idempotency.c) */
    struct db *db;             /* the cluster's database (--database), NULL alone */
    struct http_watch *watch;  /* the slow-client watchdog (http.c) */
    atomic_int draining;      /* SIGTERM received: not ready, no new jobs */
    atomic_int in_flight;     /* requests begun and not completed (http.c) */
    atomic_size_t body_bytes; /* memory reserved for the request bodies in flight (http.c) */
    double started;           /* meshd_now() at start */
};

/* `meshd serve`: run the daemon until SIGTERM/SIGINT; returns the exit code. */
int serve_main(int argc, char **argv);

#endif
