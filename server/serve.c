/* meshd serve: start the store, the workers and the HTTP daemon; expire old results once
 * a second; on SIGTERM or SIGINT drain (ready fails first, new jobs are refused, queued
 * jobs are canceled, running jobs get a grace period) and exit 0. */
#include <errno.h>
#include <fcntl.h>
#include <malloc.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "db.h"
#include "http.h"
#include "idempotency.h"
#include "jobs.h"
#include "log.h"
#include "metrics.h"
#include "parse.h"
#include "problems.h"
#include "server.h"
#include "solve/sparse.h"
#include "store.h"
#include "version.h"

#define MAX_GRACE_S 30.0
#define PARSE_THREADS 2

/* SIGTERM/SIGINT may be delivered to any thread (libraries start threads before main), so
 * they are caught by a handler, not left to their default action: it records the signal
 * and wakes the main loop through a pipe. */
static volatile sig_atomic_t stop_signal;
static int wake_pipe[2] = {-1, -1};

static void on_stop_signal(int sig)
{
    int saved = errno;
    stop_signal = sig;
    if (wake_pipe[1] >= 0 && write(wake_pipe[1], "x", 1) < 0) {
        /* the pipe is full: the main loop is awake anyway */
    }
    errno = saved;
}

int serve_main(int argc, char **argv)
{
    struct server srv;
    memset(&srv, 0, sizeof srv);
    if (config_load(&srv.cfg, argc, argv)) return 2;
    if (problems_init()) {
        log_event("error", "startup", "detail=\"proto/problems.json is malformed\"");
        return 5;
    }
    if (pipe2(wake_pipe, O_CLOEXEC | O_NONBLOCK)) {
        log_event("error", "startup", "detail=\"cannot create a pipe\"");
        return 5;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
    /* 1000 connections, the data dir's files and the log need more than a shell's
     * default 1024 descriptors */
    struct rlimit nofile;
    if (getrlimit(RLIMIT_NOFILE, &nofile) == 0 && nofile.rlim_cur < nofile.rlim_max) {
        nofile.rlim_cur = nofile.rlim_max < 65536 ? nofile.rlim_max : 65536;
        setrlimit(RLIMIT_NOFILE, &nofile);
    }

    /* page faults are expensive on VMs (about 10 us each here): let malloc keep and reuse
     * the memory of finished jobs instead of returning it to the kernel each time, up to a
     * bound so an idle daemon still gives back most of a large job's memory */
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 64 << 20);
    /* one arena for every thread: malloc_trim, which the store calls when what it holds
     * drops by half, cannot shrink the top of glibc's per-thread arenas, and with one per
     * HTTP, parse and worker thread ~50 MB stayed resident after the store emptied (one
     * arena: back to the start; measured no slower with 2 workers, as the engine's large
     * arrays are few per job and small allocations go through the per-thread cache).
     * MALLOC_ARENA_MAX in the environment still decides. */
    if (!getenv("MALLOC_ARENA_MAX")) mallopt(M_ARENA_MAX, 1);
    meshd_sparse_init();
    srv.started = meshd_now();
    int rc = 5;
    srv.metrics = metrics_create();
    if (srv.metrics && srv.cfg.database[0]) {
        char err[512];
        /* a connection for each thread that may use one at a time */
        size_t pool = (size_t)srv.cfg.workers + PARSE_THREADS + HTTP_THREADS + 4; /* + pulse,
                                                               listener's reads, main loop, spare */
        if (!(srv.db = db_open(srv.cfg.database, pool, err, sizeof err))) {
            log_event("error", "startup", "detail=\"--database: %s\"", err);
            goto done;
        }
    }
    /* a pending key outlives the longest request it can belong to (a job's run and a wait) */
    srv.idem = srv.metrics && (srv.db || !srv.cfg.database[0])
                   ? idem_create(srv.db, srv.cfg.job_timeout + IDEM_PENDING_S) : NULL;
    srv.store = srv.idem ? store_create(&srv.cfg, srv.db) : NULL;
    srv.jobs = srv.store ? jobs_create(&srv) : NULL;
    srv.parsers = srv.jobs ? parsers_create(&srv, PARSE_THREADS) : NULL;
    if (!srv.parsers || http_start(&srv)) goto done;
    log_event("info", "started",
              "version=%s workers=%ld queue=%ld max_upload_mb=%ld max_vertices=%ld job_timeout_s=%g "
              "result_ttl_s=%g data_dir=\"%s\" cluster=%s auth=%s cors=\"%s\" blas=\"%s\"",
              MESHD_VERSION, srv.cfg.workers, srv.cfg.queue, srv.cfg.max_upload_mb,
              srv.cfg.max_vertices, srv.cfg.job_timeout, srv.cfg.result_ttl, srv.cfg.data_dir,
              srv.db ? "postgresql" : "none",
              srv.cfg.token[0] ? "bearer" : "none", srv.cfg.cors_origin, meshd_sparse_blas_name());

    double last_heartbeat = meshd_now(); /* monotonic: a clock step must not stop it */
    while (!stop_signal) {
        struct pollfd pfd = {.fd = wake_pipe[0], .events = POLLIN};
        poll(&pfd, 1, 1000);
        if (stop_signal) break;
        double now = log_wall_now();
        jobs_expire(srv.jobs, now);
        store_expire(srv.store, now);
        idem_expire(srv.idem, now);
        if (meshd_now() - last_heartbeat >= JOBS_HEARTBEAT_S) { /* the event streams' keep-alives */
            jobs_heartbeat(srv.jobs);
            last_heartbeat = meshd_now();
        }
    }
    int sig = stop_signal;
    atomic_store(&srv.draining, 1);
    double grace = srv.cfg.job_timeout < MAX_GRACE_S ? srv.cfg.job_timeout : MAX_GRACE_S;
    log_event("info", "draining", "signal=%s grace_s=%g", sig == SIGTERM ? "SIGTERM" : "SIGINT", grace);
    parsers_drain(srv.parsers);
    jobs_drain(srv.jobs, grace);
    /* the waiting /v1/process requests have been resumed: they, downloads and uploads in
     * flight finish (or get their 503) within --drain-timeout */
    http_drain(&srv, srv.cfg.drain_timeout);
    rc = 0;
done:
    if (srv.parsers) parsers_drain(srv.parsers); /* no request may stay suspended */
    http_stop(&srv);
    parsers_free(srv.parsers);
    jobs_free(srv.jobs);
    store_free(srv.store);
    db_close(srv.db);
    metrics_free(srv.metrics);
    idem_free(srv.idem);
    problems_free();
    close(wake_pipe[0]);
    close(wake_pipe[1]);
    log_event("info", "stopped", "exit=%d", rc);
    return rc;
}
