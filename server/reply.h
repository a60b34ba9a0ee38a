/* reply: the only code that builds responses. Every reply carries the common headers
 * (Cache-Control, CORS when configured) and records status and size for the log. */
#ifndef MESHD_SERVER_REPLY_H
#define MESHD_SERVER_REPLY_H

#include <cjson/cJSON.h>
#include <microhttpd.h>

#include "problems.h"
#include "request.h"
#include "run.h"

/* Add a header to the reply about to be made (copied). */
void reply_header(struct request *rq, const char *name, const char *value);

/* Reply with a JSON body (takes ownership of body, which may be NULL for no body). */
/* The headers a browser may read with --cors-origin (every answer carries the list). */
#define REPLY_EXPOSED_HEADERS "Location, Retry-After, ETag, X-Meshd-Job, Idempotent-Replayed"

enum MHD_Result reply_json(struct request *rq, unsigned status, cJSON *body)
    __attribute__((warn_unused_result));

/* Reply with bytes (takes ownership of data, a malloc'ed buffer). */
enum MHD_Result reply_bytes(struct request *rq, unsigned status, const char *content_type,
                            char *data, size_t len)
    __attribute__((warn_unused_result));

/* Reply with an empty body. */
/* Reply with a response MHD pulls from a callback (a stream), with the usual headers. */
enum MHD_Result reply_stream(struct request *rq, unsigned status, const char *content_type,
                             struct MHD_Response *r) __attribute__((warn_unused_result));

enum MHD_Result reply_empty(struct request *rq, unsigned status)
    __attribute__((warn_unused_result));

/* Reply with a problem of that type; param and line when not NULL / > 0. */
enum MHD_Result reply_problem(struct request *rq, enum problem_type type, const char *param,
                              long line, const char *fmt, ...)
    __attribute__((format(printf, 5, 6), warn_unused_result));

/* Same, answered with another status than the problem type's (GET /v1/ready: 503 with
 * the type queue-full). */
enum MHD_Result reply_problem_status(struct request *rq, unsigned status,
                                     enum problem_type type, const char *fmt, ...)
    __attribute__((format(printf, 4, 5), warn_unused_result));

/* Reply with the problem of an engine failure (status, message, line, param). */
enum MHD_Result reply_run_error(struct request *rq, const meshd_run *run)
    __attribute__((warn_unused_result));

#endif
