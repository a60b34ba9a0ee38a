/* parse: the threads that turn upload bodies into stored meshes.
 *
 * Reading a mesh (and computing its facts) is engine work: a large upload takes a good
 * part of a second. The HTTP threads only move bytes, so an upload's handler hands the
 * body to these threads and suspends its connection; the parser that finishes resumes
 * it, and the handler runs again with rq->upload (or rq->upload_error) set. */
#ifndef MESHD_SERVER_PARSE_H
#define MESHD_SERVER_PARSE_H

#include <stddef.h>

#include "io/io.h"

struct server;
struct request;

struct parsers *parsers_create(struct server *srv, size_t threads)
    __attribute__((warn_unused_result));
/* Shutdown: refuse new uploads and wait until the queued ones are parsed (and their
 * requests resumed). */
void parsers_drain(struct parsers *p);
/* Stop the threads and free (after the HTTP daemon has stopped). */
void parsers_free(struct parsers *p);

/* Queue rq's body for parsing as format (UNKNOWN: sniffed) and suspend rq: 0, or -1 when
 * draining or out of memory (rq is not suspended). */
int parsers_submit(struct parsers *p, struct request *rq, meshd_format format)
    __attribute__((warn_unused_result));

#endif
