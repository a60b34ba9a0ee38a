/* GET /v1/jobs/{id}/events: a job's progress as Server-Sent Events.
 *
 * The response is a stream (chunked) that MHD pulls from events_read. With nothing new to
 * say, the connection is suspended (jobs_follow) and costs no thread; the worker that moves
 * the job on resumes it, and so does the heartbeat, which keeps a quiet stream (a job long
 * in the queue) alive through proxies and notices a client that went away. Events:
 *   event: progress  data: {"id", "status", "stage", "progress"}  on every change of status
 *                    or stage and every hundredth of progress (coalesced: a slow reader
 *                    gets the latest, not a backlog)
 *   event: end       data: the job object (as GET /v1/jobs/{id}), once it has ended; then
 *                    the stream closes
 * and ": keepalive" comments after 10 s of silence (2 JOBS_HEARTBEAT_S). An EventSource
 * reconnects when a stream closes: one that comes back (Last-Event-ID) to a job that has
 * ended gets 204, which tells it to stop. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "jobs.h"
#include "reply.h"
#include "routes.h"
#include "router.h"

struct events {
    struct server *srv;
    struct job *job;              /* a reference, released with the stream */
    struct MHD_Connection *conn;
    struct job_watch watch;
    struct job_seen seen;
    bool suspended;               /* under the job table's lock (jobs_follow, the resumes) */
    bool ended;                   /* the end event is composed */
    double last_write;
    unsigned long seq;            /* the events' ids */
    char *buf;                    /* what is composed and not yet read: buf[off .. len) */
    size_t len, off;
};

static void events_suspend(void *ctx)
{
    struct events *e = ctx;
    e->suspended = true;
    MHD_suspend_connection(e->conn);
}

static void events_resume(void *ctx)
{
    struct events *e = ctx;
    if (!e->suspended) return;
    e->suspended = false;
    MHD_resume_connection(e->conn);
}

/* Append one event (its data a JSON value, freed) to the buffer. */
static bool compose(struct events *e, const char *name, cJSON *data)
{
    char *text = data ? cJSON_PrintUnformatted(data) : NULL;
    cJSON_Delete(data);
    if (!text) return false;
    size_t need = strlen(name) + strlen(text) + 64;
    char *b = realloc(e->buf, e->len + need);
    if (!b) {
        free(text);
        return false;
    }
    e->buf = b;
    const char *retry = e->seq == 0 ? "retry: 2000\n" : ""; /* reconnect after 2 s */
    e->seq++;
    e->len += (size_t)snprintf(b + e->len, need, "%sevent: %s\nid: %lu\ndata: %s\n\n", retry, name,
                               e->seq, text);
    free(text);
    return true;
}

static ssize_t events_read(void *cls, uint64_t pos, char *out, size_t max)
{
    (void)pos;
    struct events *e = cls;
    struct jobs *js = e->srv->jobs;
    if (e->off == e->len) {
        e->off = e->len = 0;
        if (e->ended) return MHD_CONTENT_READER_END_OF_STREAM;
        bool final = false;
        /* the daemon shuts down: a job that goes on (in the cluster, elsewhere) ends its
         * stream here; the client opens it again through another replica */
        if (atomic_load(&e->srv->draining) && !jobs_finished(js, e->job)) return MHD_CONTENT_READER_END_OF_STREAM;
        if (meshd_now() - e->last_write >= 2 * JOBS_HEARTBEAT_S) {
            static const char keepalive[] = ": keepalive\n\n";
            char *b = realloc(e->buf, sizeof keepalive);
            if (!b) return MHD_CONTENT_READER_END_WITH_ERROR;
            memcpy(b, keepalive, sizeof keepalive - 1);
            e->buf = b, e->len = sizeof keepalive - 1;
        } else if (jobs_follow(js, e->job, &e->watch, &e->seen, &final)) {
            cJSON *p = cJSON_CreateObject();
            cJSON_AddStringToObject(p, "id", e->job->id);
            cJSON_AddStringToObject(p, "status", jobs_status_name((enum job_status)e->seen.status));
            cJSON_AddStringToObject(p, "stage", e->seen.stage);
            cJSON_AddNumberToObject(p, "progress", e->seen.percent / 100.0);
            if (!compose(e, "progress", p) || (final && !compose(e, "end", jobs_describe(js, e->job))))
                return MHD_CONTENT_READER_END_WITH_ERROR;
            e->ended = final;
        } else {
            return 0; /* suspended: a resume calls again */
        }
    }
    size_t n = e->len - e->off < max ? e->len - e->off : max;
    memcpy(out, e->buf + e->off, n);
    e->off += n;
    e->last_write = meshd_now();
    return (ssize_t)n;
}

static void events_free(void *cls)
{
    struct events *e = cls;
    jobs_unfollow(e->srv->jobs, e->job, &e->watch);
    jobs_release(e->srv->jobs, e->job);
    free(e->buf);
    free(e);
}

enum MHD_Result routes_job_events(struct request *rq)
{
    struct job *j = jobs_get(rq->srv->jobs, rq->id);
    if (!j) return routes_job_missing(rq, rq->id);
    if (MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, "Last-Event-ID") && jobs_finished(rq->srv->jobs, j)) {
        jobs_release(rq->srv->jobs, j);
        return reply_empty(rq, MHD_HTTP_NO_CONTENT);
    }
    struct events *e = calloc(1, sizeof *e);
    struct MHD_Response *r = NULL;
    if (e) {
        *e = (struct events){.srv = rq->srv, .job = j, .conn = rq->conn, .seen = {.status = -1}};
        e->watch = (struct job_watch){events_suspend, events_resume, e, NULL, false};
        e->last_write = meshd_now();
        r = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 4096, events_read, e, events_free);
    }
    if (!r) {
        free(e);
        jobs_release(rq->srv->jobs, j);
        return MHD_NO;
    }
    reply_header(rq, "X-Accel-Buffering", "no"); /* nginx: pass each event on at once */
    return reply_stream(rq, MHD_HTTP_OK, "text/event-stream", r);
}
