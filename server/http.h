/* http: the libmicrohttpd daemon.
 *
 * One internal polling thread pool on epoll; request bodies are streamed into a buffer
 * with the upload limit checked from Content-Length on the first call and again as each
 * chunk arrives (413 as soon as it is passed); connections time out; long requests
 * (/v1/process) are suspended while their job runs and resumed by the worker that ends it.
 * The HTTP threads parse uploads and format replies; they never run an operation.
 * The per-request state is struct request (request.h); the router dispatches it. */
#ifndef MESHD_SERVER_HTTP_H
#define MESHD_SERVER_HTTP_H

#include "server.h"

struct request;

/* The HTTP threads (libmicrohttpd's thread pool). */
#define HTTP_THREADS 4

/* Start the daemon on cfg->listen. 0, or -1 after logging why. */
int http_start(struct server *srv)
    __attribute__((warn_unused_result));
/* After SIGTERM and the jobs' drain: stop accepting connections and wait until the
 * requests in flight (answers being sent, bodies being received: those are answered 503)
 * have completed, at most timeout seconds. */
void http_drain(struct server *srv, double timeout);
/* Stop the daemon (all suspended connections must have been resumed). */
void http_stop(struct server *srv);

/* Free rq's body and give its memory back to the upload budget (--upload-budget-mb). */
void http_body_free(struct request *rq);

/* Suspend rq's connection (from its handler) / resume it (from any thread). */
void http_suspend(struct request *rq);
void http_resume(struct request *rq);

#endif
