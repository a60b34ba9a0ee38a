/* router: the route table and the central checks made before any handler runs:
 * path matching (ids must be 32 hex characters), bearer token, CORS preflight, 405 with
 * Allow, and whether the route takes a body. */
#ifndef MESHD_SERVER_ROUTER_H
#define MESHD_SERVER_ROUTER_H

#include <microhttpd.h>

#include "request.h"

typedef enum MHD_Result (*route_fn)(struct request *rq);

struct route {
    const char *pattern;      /* "/v1/jobs/{id}": also the metrics label */
    bool open;                /* no token needed (health, ready, metrics) */
    route_fn get, post, del;
};

/* Match rq->path against the table: sets rq->route (NULL for none) and rq->id. */
void router_match(struct request *rq);

/* The checks made on the headers alone, before the body is read: no route (404), no
 * token where one is needed (401), a method the route does not take (405). true when it
 * answered (*ret: the reply's result); a preflight (OPTIONS) is left to router_dispatch. */
bool router_refuse(struct request *rq, enum MHD_Result *ret);

/* Run the checks left once the body is in (a preflight, a body where the route takes
 * none) and the handler, for a complete request that router_refuse passed. */
enum MHD_Result router_dispatch(struct request *rq)
    __attribute__((warn_unused_result));

/* Whether the route accepts a body with this method (bodies elsewhere are refused). */
bool router_takes_body(const struct request *rq);

/* The route handlers (routes_*.c). */
enum MHD_Result routes_health(struct request *rq);
enum MHD_Result routes_ready(struct request *rq);
enum MHD_Result routes_metrics(struct request *rq);
enum MHD_Result routes_operations(struct request *rq);
enum MHD_Result routes_mesh_post(struct request *rq);
enum MHD_Result routes_mesh_get(struct request *rq);
enum MHD_Result routes_mesh_data(struct request *rq);
enum MHD_Result routes_mesh_delete(struct request *rq);
enum MHD_Result routes_job_post(struct request *rq);
enum MHD_Result routes_job_get(struct request *rq);
enum MHD_Result routes_job_picture(struct request *rq);
enum MHD_Result routes_job_events(struct request *rq);
enum MHD_Result routes_job_delete(struct request *rq);
enum MHD_Result routes_process(struct request *rq);
enum MHD_Result routes_static(struct request *rq);

#endif
