#include "parse.h"

#include <errno.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdlib.h>

#include "http.h"
#include "request.h"
#include "store.h"

struct task {
    struct request *rq;
    meshd_format format;
    struct task *next;
};

struct parsers {
    struct server *srv;
    pthread_mutex_t lock;
    pthread_cond_t work;
    struct task *head, *tail;
    bool stopping, closed;
    size_t busy;
    pthread_cond_t idle;
    pthread_t *threads;
    size_t nthreads;
};

static void parse_one(struct parsers *p, struct request *rq, meshd_format format)
{
    meshd_run *run = &rq->upload_error;
    meshd_run_init(run);
    meshd_read_limits limits = {.max_vertices = (size_t)p->srv->cfg.max_vertices};
    meshd_mesh *m = NULL;
    struct stored *e = NULL;
    if (meshd_io_read(rq->body, rq->body_len, format, &limits, &m, run) == MESHD_OK) {
        size_t bytes = rq->body_len;
        /* the body is parsed: give its memory back before the mesh is stored */
        http_body_free(rq);
        errno = 0;
        e = store_put(p->srv->store, m, format == MESHD_FORMAT_UNKNOWN ? MESHD_FORMAT_OBJ : format,
                      bytes, NULL, run);
        rq->upload_unreachable = !e && errno == EAGAIN;
    }
    pthread_mutex_lock(&p->lock);
    rq->upload = e;
    rq->parsed = true;
    http_resume(rq);
    pthread_mutex_unlock(&p->lock);
}

static void *parser(void *arg)
{
    struct parsers *p = arg;
    pthread_mutex_lock(&p->lock);
    for (;;) {
        while (!p->head && !p->stopping) pthread_cond_wait(&p->work, &p->lock);
        struct task *t = p->head;
        if (!t) break;
        p->head = t->next;
        if (!p->head) p->tail = NULL;
        p->busy++;
        pthread_mutex_unlock(&p->lock);
        parse_one(p, t->rq, t->format);
        free(t);
        pthread_mutex_lock(&p->lock);
        if (--p->busy == 0 && !p->head) pthread_cond_broadcast(&p->idle);
    }
    pthread_mutex_unlock(&p->lock);
    return NULL;
}

struct parsers *parsers_create(struct server *srv, size_t threads)
{
    struct parsers *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    p->srv = srv;
    pthread_mutex_init(&p->lock, NULL);
    pthread_cond_init(&p->work, NULL);
    pthread_cond_init(&p->idle, NULL);
    p->threads = calloc(threads, sizeof *p->threads);
    if (!p->threads) {
        free(p);
        return NULL;
    }
    for (; p->nthreads < threads; p->nthreads++)
        if (pthread_create(&p->threads[p->nthreads], NULL, parser, p)) break;
    if (p->nthreads == 0) {
        parsers_free(p);
        return NULL;
    }
    return p;
}

void parsers_free(struct parsers *p)
{
    if (!p) return;
    pthread_mutex_lock(&p->lock);
    p->stopping = true;
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->lock);
    for (size_t i = 0; i < p->nthreads; i++) pthread_join(p->threads[i], NULL);
    pthread_cond_destroy(&p->work);
    pthread_cond_destroy(&p->idle);
    pthread_mutex_destroy(&p->lock);
    free(p->threads);
    free(p);
}

void parsers_drain(struct parsers *p)
{
    pthread_mutex_lock(&p->lock);
    p->closed = true;
    while (p->head || p->busy) pthread_cond_wait(&p->idle, &p->lock);
    pthread_mutex_unlock(&p->lock);
}

int parsers_submit(struct parsers *p, struct request *rq, meshd_format format)
{
    struct task *t = calloc(1, sizeof *t);
    pthread_mutex_lock(&p->lock);
    if (!t || p->closed) {
        pthread_mutex_unlock(&p->lock);
        free(t);
        return -1;
    }
    t->rq = rq;
    t->format = format;
    if (p->tail)
        p->tail->next = t;
    else
        p->head = t;
    p->tail = t;
    /* suspended before a parser can take the task (it needs this lock), so the resume
     * always comes after the suspend */
    http_suspend(rq);
    pthread_cond_signal(&p->work);
    pthread_mutex_unlock(&p->lock);
    return 0;
}
