/* meshd serve: start the store, the workers and the HTTP daemon; expire old results once
 * a second; on SIGTERM or SIGINT drain (ready fails first, new jobs are refused, queued
 * jobs are canceled, running jobs get a grace period) and exit 0. */
#include <malloc.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "http.h"
#include "jobs.h"
#include "log.h"
#include "metrics.h"
#include "problems.h"
#include "server.h"
#include "sparse.h"
#include "store.h"
#include "version.h"

#define MAX_GRACE_S 30.0

int serve_main(int argc, char **argv)
{
    struct server srv;
    memset(&srv, 0, sizeof srv);
    if (config_load(&srv.cfg, argc, argv)) return 2;
    if (problems_init()) {
        log_event("error", "startup", "detail=\"proto/problems.json is malformed\"");
        return 5;
    }
    /* signals are taken by sigtimedwait in this thread only: block them before any thread */
    sigset_t stop;
    sigemptyset(&stop);
    sigaddset(&stop, SIGTERM);
    sigaddset(&stop, SIGINT);
    pthread_sigmask(SIG_BLOCK, &stop, NULL);
    signal(SIGPIPE, SIG_IGN);

    /* page faults are expensive on VMs (about 10 us each here): let malloc keep and reuse
     * the memory of finished jobs instead of returning it to the kernel each time, up to a
     * bound so an idle daemon still gives back most of a large job's memory */
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 64 << 20);
    meshd_sparse_init();
    srv.started = meshd_now();
    int rc = 5;
    srv.metrics = metrics_create();
    srv.store = srv.metrics ? store_create(&srv.cfg) : NULL;
    srv.jobs = srv.store ? jobs_create(&srv) : NULL;
    if (!srv.jobs || http_start(&srv)) goto done;
    log_event("info", "started",
              "version=%s workers=%ld queue=%ld max_upload_mb=%ld max_vertices=%ld job_timeout_s=%g "
              "result_ttl_s=%g data_dir=\"%s\" auth=%s cors=\"%s\" blas=\"%s\"",
              MESHD_VERSION, srv.cfg.workers, srv.cfg.queue, srv.cfg.max_upload_mb,
              srv.cfg.max_vertices, srv.cfg.job_timeout, srv.cfg.result_ttl, srv.cfg.data_dir,
              srv.cfg.token[0] ? "bearer" : "none", srv.cfg.cors_origin, meshd_sparse_blas_name());

    int sig;
    for (;;) {
        struct timespec tick = {1, 0};
        sig = sigtimedwait(&stop, NULL, &tick);
        if (sig == SIGTERM || sig == SIGINT) break;
        double now = log_wall_now();
        jobs_expire(srv.jobs, now);
        store_expire(srv.store, now);
    }
    atomic_store(&srv.draining, 1);
    double grace = srv.cfg.job_timeout < MAX_GRACE_S ? srv.cfg.job_timeout : MAX_GRACE_S;
    log_event("info", "draining", "signal=%s grace_s=%g", sig == SIGTERM ? "SIGTERM" : "SIGINT", grace);
    jobs_drain(srv.jobs, grace);
    /* waiting /v1/process requests have been resumed; let them write their answers */
    struct timespec settle = {0, 200 * 1000 * 1000};
    nanosleep(&settle, NULL);
    http_quiesce(&srv);
    rc = 0;
done:
    http_stop(&srv);
    jobs_free(srv.jobs);
    store_free(srv.store);
    metrics_free(srv.metrics);
    problems_free();
    log_event("info", "stopped", "exit=%d", rc);
    return rc;
}
