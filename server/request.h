/* request: the state of one HTTP request, from its first byte to its completion. http.c
 * creates and frees it; the router, the route handlers and reply read and fill it. It
 * depends on nothing of those, so each of them can include it without including the
 * others. */
#ifndef MESHD_SERVER_REQUEST_H
#define MESHD_SERVER_REQUEST_H

#include <stdbool.h>
#include <stddef.h>

#include "run.h"
#include "server.h"

#define MAX_PATH_PARTS 8
#define MAX_REPLY_HEADERS 8

struct MHD_Connection;
struct MHD_Response;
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
    bool encoded_separator;       /* the raw path has %2F, %5C or %00: never a resource */
    bool refused_unparsed;        /* answered on the socket before MHD parsed it (http.c) */
    double started;               /* meshd_now() at the first call */

    /* body */
    char *body;
    size_t body_len, body_cap;
    /* why the body is read and dropped instead of kept (answered when it ends): the
     * refusal decided on the headers (deferred below), over --max-upload-mb (413), the
     * drain began (503), over --upload-budget-mb (503) */
    enum body_drop { BODY_KEPT, BODY_REFUSED, BODY_TOO_LARGE, BODY_DRAINING, BODY_OVER_BUDGET } body_drop;
    size_t body_reserved;         /* this body's share of srv->body_bytes */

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
    bool upload_unreachable;      /* the cluster: the database could not store the upload */

    /* Idempotency-Key (routes_idempotency.c): checked; the key pending for this request */
    bool idem_checked, idem_pending;
    char idem_key[256];

    /* /v1/process: the job it waits for (a reference), and whether it is suspended */
    struct job *job;
    bool suspended;
    bool done;                    /* the response has been queued */

    /* a refusal decided on the headers while a body follows: kept until the body has been
     * read (and dropped), so that a client that sends it all before reading can read it */
    bool defer_reply;             /* set by http.c around the header checks */
    struct MHD_Response *deferred;
    unsigned deferred_status;
};

#endif
