/* problems: the RFC 9457 problem types, read from proto/problems.json (embedded at build
 * time, so the server and the clients read the same list). Code names a problem by its
 * enum problem_type constant (PROBLEM_QUEUE_FULL for "queue-full"), generated from the
 * same file (build/gen/problems_enum.h), so a misspelled problem does not compile. */
#ifndef MESHD_SERVER_PROBLEMS_H
#define MESHD_SERVER_PROBLEMS_H

#include <cjson/cJSON.h>

#include "problems_enum.h" /* generated from proto/problems.json: enum problem_type */
#include "run.h"

struct problem {
    const char *slug;
    const char *title;
    unsigned status;
};

/* Parse the embedded list; 0, or -1 when it is malformed or does not match the
 * generated enum (a build bug). */
int problems_init(void)
    __attribute__((warn_unused_result));
void problems_free(void);

/* The problem of that type (problems_init must have succeeded). */
const struct problem *problems_get(enum problem_type t);

/* The type whose slug is slug (a record read back from disk); PROBLEM_INTERNAL when none. */
enum problem_type problems_find(const char *slug);

/* The type URI of a problem: prefix + slug, into buf. */
void problems_type(const struct problem *p, char *buf, size_t n);

/* The problem for an engine status (invalid-parameter, invalid-mesh, mesh-too-large,
 * unprocessable-mesh, out-of-memory, insufficient-storage, job-canceled, job-timeout,
 * internal): the one table
 * from meshd_status to problem types. */
enum problem_type problems_for_status(meshd_status st);

/* A problem object (type, title, status, detail, then instance, param and line when not
 * NULL / not empty / > 0) as cJSON; detail NULL or "" means the title. NULL when out of
 * memory. */
cJSON *problems_object(enum problem_type t, const char *detail, const char *param, long line,
                       const char *instance)
    __attribute__((warn_unused_result));

#endif
