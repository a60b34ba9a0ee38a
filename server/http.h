/* http: the libmicrohttpd daemon and the per-request state.
 *
 * One internal polling thread pool on epoll; request bodies are streamed into a buffer
 * with the upload limit checked from Content-Length on the first call and again as each
 * chunk arrives (413 as soon as it is passed); connections time out; long requests
 * (/v1/process) are suspended while their job runs and resumed by the worker that ends it.
 * The HTTP threads parse uploads and format replies; they never run an operation. */
#ifndef MESHD_SERVER_HTTP_H
#define MESHD_SERVER_HTTP_H

#include <stdbool.h>
#include <stddef.h>

#include <microhttpd.h>

#include "run.h"
#include "server.h"

#define MAX_PATH_PARTS 8
#define MAX_REPLY_HEADERS 8

struct route;
struct job;
struct stored;

struct request {
    struct server *srv;
    struct MHD_Connection *conn;
    const char *method;           /* borrowed from MHD */
    char path[512];               /* decoded by MHD (no query) */
    const struct route *route;    /* matched route, NULL when none */
    char id[33];                  /* the {id} of the path, when the route has one */
    double started;               /* meshd_now() at the first call */

    /* body */
    char *body;
    size_t body_len, body_cap;
    bool body_too_large;          /* limit passed: the rest is read and dropped */

    /* reply */
    unsigned status;              /* 0 until a response is queued */
    size_t reply_bytes;
    const char *headers[MAX_REPLY_HEADERS][2];  /* extra headers for the next reply */
    char header_store[MAX_REPLY_HEADERS][160];
    size_t header_count;

    /* an upload being parsed (parse.c): its result, or the reason it failed */
    bool parsing, parsed;
    struct stored *upload;
    meshd_run upload_error;

    /* /v1/process: the job it waits for (a reference), and whether it is suspended */
    struct job *job;
    bool suspended;
    bool done;                    /* the response has been queued */
};

/* Start the daemon on cfg->listen. 0, or -1 after logging why. */
int http_start(struct server *srv);
/* Stop accepting connections (before draining). */
void http_quiesce(struct server *srv);
/* Stop the daemon (all suspended connections must have been resumed). */
void http_stop(struct server *srv);

/* Suspend rq's connection (from its handler) / resume it (from any thread). */
void http_suspend(struct request *rq);
void http_resume(struct request *rq);

#endif
