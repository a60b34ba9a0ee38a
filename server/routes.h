/* Helpers shared by the route handlers. */
#ifndef MESHD_SERVER_ROUTES_H
#define MESHD_SERVER_ROUTES_H

#include <cjson/cJSON.h>
#include <microhttpd.h>
#include <stdbool.h>

#include "io/io.h"
#include "jobs.h"
#include "request.h"
#include "stats.h"

struct stored;

/* The request body as a stored mesh (by Content-Type, sniffed for octet-stream), parsed
 * on the parse threads: the first call suspends the request (UPLOAD_PENDING, return *ret);
 * when it is resumed, a second call gives UPLOAD_DONE with the referenced entry in *out,
 * or UPLOAD_FAILED after replying with the error (return *ret). */
enum upload_state { UPLOAD_PENDING, UPLOAD_DONE, UPLOAD_FAILED };
enum upload_state routes_upload(struct request *rq, struct stored **out, enum MHD_Result *ret)
    __attribute__((warn_unused_result));

/* Reply with the mesh of e in format (stats are added to the JSON form when not NULL). */
enum MHD_Result routes_reply_mesh(struct request *rq, const struct stored *e,
                                  meshd_format format, const meshd_stats *stats)
    __attribute__((warn_unused_result));

/* The Draco output options of the request's query (draco_qp, draco_cl, draco_vertex_id;
 * each at most once) into o, from the defaults. MESHD_E_PARAM in run naming the option. */
meshd_status routes_write_options(struct request *rq, meshd_write_options *o, meshd_run *run)
    __attribute__((warn_unused_result));

/* The ?format= of the request, or fallback when absent; UNKNOWN after replying 400. */
meshd_format routes_output_format(struct request *rq, meshd_format fallback, enum MHD_Result *ret)
    __attribute__((warn_unused_result));

struct job;

/* Reply 429 (with Retry-After) or 503 for a refused submission. */
enum MHD_Result routes_queue_refusal(struct request *rq, enum submit_result r)
    __attribute__((warn_unused_result));

/* Add Location: /v1/jobs/{id} to the reply. */
void routes_job_location(struct request *rq, const struct job *j);

/* The answer for a job or mesh (param names where its id came from, NULL: the path) that
 * was not found: 404, or in the cluster 503 database-unavailable while the database is
 * unreachable (it may exist). */
enum MHD_Result routes_job_missing(struct request *rq, const char *id);
enum MHD_Result routes_mesh_missing(struct request *rq, const char *id, const char *param);

/* 503 database-unavailable with a Retry-After. */
enum MHD_Result routes_unreachable(struct request *rq);

/* The Idempotency-Key of a POST (routes_idempotency.c), checked on the request's first
 * call with its body in: true when the request has been answered here (*ret): a replay
 * of the key's answer, or a refusal (400 a bad key, 422 the key of another request, 409
 * its first request still being answered). false to go on: with the key pending for this
 * request, or, for a replay of /v1/process, replay_job naming the job whose result to
 * answer with (the route does). */
bool routes_idempotent(struct request *rq, enum MHD_Result *ret, char replay_job[33])
    __attribute__((warn_unused_result));

/* Reply with a JSON body (freed), held as the pending key's answer when a success. */
enum MHD_Result routes_reply_recorded(struct request *rq, unsigned status, cJSON *body)
    __attribute__((warn_unused_result));

/* /v1/process succeeded with job_id: the pending key's answer is that job's result. */
void routes_idempotency_job(struct request *rq, const char *job_id);

#endif
