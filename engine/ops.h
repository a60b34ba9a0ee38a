/* ops: the operation table, the single source of truth for every operation.
 *
 * The list of the engine's operations (op.h says what one is), above the algorithms that
 * declare them. From it come `meshd ops`, GET /v1/operations, the CLI's and the API's
 * lookup by name, and the check that proto/openapi.yaml lists the same parameters. */
#ifndef MESHD_OPS_H
#define MESHD_OPS_H

#include <stdio.h>

#include "op.h"

/* The table. */
size_t meshd_ops_count(void);
const meshd_op *meshd_ops_at(size_t i);
/* The operation of that name, or NULL. */
const meshd_op *meshd_ops_find(const char *name);

/* The operations of a pipeline written "OP1,OP2,..." (the CLI's first argument, HTTP's
 * ?operation=): *n of them into ops[MESHD_MAX_STEPS]. MESHD_E_PARAM naming "operation" for
 * an empty or unknown name or more than MESHD_MAX_STEPS. */
meshd_status meshd_steps_parse(const char *text, const meshd_op **ops, size_t *n, meshd_run *run)
    __attribute__((warn_unused_result));

/* The table as JSON: {"operations": [{"name", "summary", "params": [...], "fields": [...]}]}.
 * Written by one function so `meshd ops --json` and GET /v1/operations are the same. */
meshd_status meshd_ops_write_json(FILE *f, meshd_run *run) __attribute__((warn_unused_result));

#endif
