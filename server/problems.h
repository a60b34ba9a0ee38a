/* problems: the RFC 9457 problem types, read from proto/problems.json (embedded at build
 * time, so the server and the clients read the same list). Code names a problem by its
 * slug ("queue-full"); an unknown slug is a bug and is answered as "internal". */
#ifndef MESHD_SERVER_PROBLEMS_H
#define MESHD_SERVER_PROBLEMS_H

#include "run.h"

struct problem {
    const char *slug;
    const char *title;
    unsigned status;
};

/* Parse the embedded list; 0, or -1 when it is malformed (a build bug). */
int problems_init(void);
void problems_free(void);

/* The problem of that slug ("internal" when unknown). */
const struct problem *problems_get(const char *slug);

/* The type URI of a problem: prefix + slug, into buf. */
void problems_type(const struct problem *p, char *buf, size_t n);

/* The slug for an engine status (invalid-parameter, invalid-mesh, mesh-too-large,
 * unprocessable-mesh, out-of-memory, job-canceled, job-timeout, internal). */
const char *problems_for_status(meshd_status st);

#endif
