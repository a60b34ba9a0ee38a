/* op: what an operation is. Its declaration (name, summary, parameters tied to the fields
 * of its own params struct, fields it produces, run function), the resolved parameter values
 * of one call (parsed from text or JSON, bounds checked), and running it. The algorithms
 * declare themselves with it; the table of all operations is ops.h, above them. */
#ifndef MESHD_OP_H
#define MESHD_OP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include "mesh.h"
#include "run.h"
#include "stats.h"

#define MESHD_MAX_PARAMS 24

typedef enum meshd_param_type {
    MESHD_PARAM_INT,      /* integer in [min, max] */
    MESHD_PARAM_NUMBER,   /* finite double in [min, max] */
    MESHD_PARAM_BOOL,     /* true/false (CLI also 1/0, yes/no, on/off) */
    MESHD_PARAM_ENUM,     /* one of choices */
    MESHD_PARAM_LIST      /* a list of finite numbers, each in [min, max] (CLI "1,2,3",
                           * JSON an array, nested arrays such as points flattened) */
} meshd_param_type;

/* A LIST parameter's value in an operation's params struct: count numbers. Filled from a
 * meshd_params, values points into it (valid while it lives); a library caller points it
 * at its own array. */
typedef struct meshd_list {
    const double *values;
    size_t count;
} meshd_list;

/* Room for the numbers of all LIST parameters of one call together. */
#define MESHD_MAX_LIST_VALUES 3072

/* How a parameter is stored in its operation's params struct (from the field's C type). */
typedef enum meshd_param_ctype {
    MESHD_CTYPE_DOUBLE,
    MESHD_CTYPE_BOOL,
    MESHD_CTYPE_INT,        /* int */
    MESHD_CTYPE_UINT,       /* unsigned, and enums (gcc gives an enum without negative
                             * constants the type unsigned int) */
    MESHD_CTYPE_LONG,
    MESHD_CTYPE_SIZE,
    MESHD_CTYPE_LIST        /* meshd_list */
} meshd_param_ctype;

/* The name, offset and storage of field F of struct S, which a declaration starts with:
 * {MESHD_PARAM_FIELD(S, F), TYPE, default, min, max, choices, description}. The parameter
 * is named after its field, so the two cannot drift apart, and a field that does not exist
 * or has another C type does not compile. */
#define MESHD_PARAM_FIELD(S, F)                                                            \
    #F, offsetof(S, F),                                                                    \
        _Generic(((S *)0)->F, double: MESHD_CTYPE_DOUBLE, bool: MESHD_CTYPE_BOOL,          \
                 int: MESHD_CTYPE_INT, unsigned: MESHD_CTYPE_UINT, long: MESHD_CTYPE_LONG, \
                 size_t: MESHD_CTYPE_SIZE, meshd_list: MESHD_CTYPE_LIST)

/* One parameter of an operation: its name, type, where it lives in the operation's params
 * struct, default, bounds, choices and description. This one declaration fills the
 * struct, checks the bounds (from text, JSON, or a struct a library caller filled), and
 * documents the parameter (`meshd ops`, GET /v1/operations, openapi.yaml). */
typedef struct meshd_param_decl {
    const char *name;             /* the field's name */
    size_t offset;                /* of the field in the params struct */
    meshd_param_ctype ctype;      /* its C type: DOUBLE for NUMBER, BOOL for BOOL */
    meshd_param_type type;
    double def;                   /* default: the value, 0/1 for bool, index for enum; a
                                   * list's default is empty */
    double min, max;              /* inclusive bounds for INT and NUMBER, and for each
                                   * number of a LIST */
    const char *const *choices;   /* NULL-terminated, for ENUM */
    const char *description;      /* one line, with the unit for lengths and times */
} meshd_param_decl;

typedef struct meshd_field_decl {
    const char *name;
    unsigned dims;
    const char *description;
    const char *methods; /* NULL: every method makes it; else those that do, "a,b" */
} meshd_field_decl;

struct meshd_params;

/* Run an operation: read `in` (borrowed) with `params`, the operation's own params struct
 * (meshd_smooth_params for smooth, ...), filled and checked from the table; write a new
 * mesh with the result fields to *out (only on success) and entries to stats. */
typedef meshd_status (*meshd_op_fn)(const meshd_mesh *in, const void *params, meshd_mesh **out,
                                    meshd_stats *stats, meshd_run *run);

typedef struct meshd_op {
    const char *name;
    const char *summary;
    const meshd_param_decl *params;
    size_t param_count;
    size_t params_size;           /* sizeof the operation's params struct */
    const meshd_field_decl *fields;
    size_t field_count;
    meshd_op_fn run;
    /* Checks between parameters that one range cannot say (e.g. Taubin's mu < -lambda), on
     * the operation's params struct; NULL when there are none. MESHD_E_PARAM naming the
     * parameter. */
    meshd_status (*check)(const void *params, meshd_run *run);
    /* The run, also returning a PNG picture of it (*png: meshd_malloc, *png_size bytes),
     * for operations that have one to show (remesh: its importance map); else NULL.
     * picture_name says what the picture is ("importance map"). */
    meshd_status (*run_picture)(const meshd_mesh *in, const void *params, meshd_mesh **out,
                                meshd_stats *stats, unsigned char **png, size_t *png_size,
                                meshd_run *run);
    const char *picture_name;
    /* NULL, or a parameter (NAME=VALUE, as CLI text) with which the operation runs on any
     * mesh, for one whose defaults it refuses (geodesic needs a source): what tools that
     * run every operation add, listed as "example" in `meshd ops --json` */
    const char *example;
} meshd_op;

/* Room for any operation's params struct (checked against params_size by the tests). */
#define MESHD_MAX_PARAMS_SIZE 256

/* Resolved parameter values of one call, aligned with op->params. */
typedef struct meshd_params {
    const meshd_op *op;
    double value[MESHD_MAX_PARAMS];
    bool given[MESHD_MAX_PARAMS];   /* set explicitly rather than defaulted */
    /* LIST values: parameter i's numbers are list[list_start[i] .. + list_count[i]] */
    size_t list_start[MESHD_MAX_PARAMS], list_count[MESHD_MAX_PARAMS];
    size_t list_used;
    double list[MESHD_MAX_LIST_VALUES];
} meshd_params;

/* Fill p with op's defaults. */
void meshd_params_init(meshd_params *p, const meshd_op *op);

/* Set a parameter from text (CLI --param NAME=VALUE, query strings): parsed by its type.
 * MESHD_E_PARAM naming the parameter: unknown name (listing the known ones), not a
 * number/integer/boolean, out of range (giving the range), not one of the choices
 * (listing them). */
meshd_status meshd_params_set_text(meshd_params *p, const char *name, const char *text,
                                   meshd_run *run) __attribute__((warn_unused_result));

/* Set a parameter from a typed value (a JSON number, boolean or string): the JSON type
 * must fit the parameter's (number for INT/NUMBER, boolean for BOOL, string for ENUM),
 * else MESHD_E_PARAM "wrong type". */
meshd_status meshd_params_set_number(meshd_params *p, const char *name, double x, meshd_run *run)
    __attribute__((warn_unused_result));
meshd_status meshd_params_set_bool(meshd_params *p, const char *name, bool b, meshd_run *run)
    __attribute__((warn_unused_result));
meshd_status meshd_params_set_string(meshd_params *p, const char *name, const char *s,
                                     meshd_run *run) __attribute__((warn_unused_result));

/* Set a LIST parameter from n numbers (a JSON array): each finite and in the declared
 * range, all lists of the call together at most MESHD_MAX_LIST_VALUES numbers (else
 * MESHD_E_LIMIT naming the parameter). A list given again replaces the earlier one. */
meshd_status meshd_params_set_list(meshd_params *p, const char *name, const double *v, size_t n,
                                   meshd_run *run) __attribute__((warn_unused_result));

/* The value of a parameter by name (the enum index for ENUM); the name must be declared. */
double meshd_params_get(const meshd_params *p, const char *name);
/* The choice name of an ENUM parameter. */
const char *meshd_params_choice(const meshd_params *p, const char *name);

/* Fill the operation's params struct (op->params_size bytes at dst) from resolved values. */
void meshd_params_fill(const meshd_params *p, void *dst);

/* Fill the operation's params struct at dst with the table's defaults: what each
 * operation's meshd_<op>_params_init does. */
void meshd_op_defaults(const meshd_op *op, void *dst);

/* Validate the parameters as a whole (op->check), before a job is queued or run. */
meshd_status meshd_op_check(const meshd_op *op, const meshd_params *params, meshd_run *run)
    __attribute__((warn_unused_result));

/* Validate a params struct a library caller filled: every field within its declared bounds
 * and choices (the same messages as for text), then op->check. The algorithms' entry
 * points call it, so a struct from code is held to the table as strictly as a request. */
meshd_status meshd_op_validate(const meshd_op *op, const void *params, meshd_run *run)
    __attribute__((warn_unused_result));

/* Run op on in with params (NULL: defaults), adding "operation" and "time_total_s" to the
 * stats. The engine's entry point for the CLI and the workers. */
meshd_status meshd_op_run(const meshd_op *op, const meshd_mesh *in, const meshd_params *params,
                          meshd_mesh **out, meshd_stats *stats, meshd_run *run)
    __attribute__((warn_unused_result));
/* The same, with the operation's picture (op->run_picture must not be NULL): *png and
 * *png_size are set only on success. */
meshd_status meshd_op_run_picture(const meshd_op *op, const meshd_mesh *in,
                                  const meshd_params *params, meshd_mesh **out,
                                  meshd_stats *stats, unsigned char **png, size_t *png_size,
                                  meshd_run *run) __attribute__((warn_unused_result));

/* ---- several operations in one call: a pipeline (smooth, then remesh, then curvature) ---- */

#define MESHD_MAX_STEPS 8

typedef struct meshd_step {
    const meshd_op *op;
    const meshd_params *params;   /* NULL: the defaults */
} meshd_step;

/* Run n steps (1..MESHD_MAX_STEPS), each on the previous one's output, the first on in.
 * stats[k] (created by the caller) gets step k's stats. Progress: step k of n spans
 * [k/n, (k+1)/n] of the run. A failure's message starts "step K of N (NAME): " (n > 1), and
 * nothing is returned. The result has the last step's fields, and an earlier step's fields
 * that a later step's output lacks when that step left the mesh as it was (same vertex
 * positions and faces: curvature then geodesic keeps both; smooth moves the vertices, so
 * curvature before it is not carried). png (may be NULL): the picture of the last step
 * that makes one (remesh: its importance map), *png NULL when none does. */
/* Name step k (0-based) of n in the recorded failure: "step K of N (NAME): ..." (n > 1;
 * nothing for one operation). The one wording of a pipeline's errors, for the CLI and
 * the daemon's checks too. */
void meshd_step_prefix(meshd_run *run, size_t k, size_t n, const char *name);

/* Set a parameter of a pipeline's steps from text (the CLI's --param, HTTP's query):
 * "STEP.NAME" sets NAME of the step STEP names (its operation or its 1-based index), a plain
 * NAME every step that has it (with one step, that step, which says when it has no NAME).
 * once: a parameter already given in a step it picks is MESHD_E_PARAM "given twice".
 * MESHD_E_PARAM naming the parameter when no step is picked; a value a step refuses is its
 * message with the step's prefix (meshd_step_prefix). */
meshd_status meshd_steps_set_text(const meshd_op *const *ops, meshd_params *params, size_t n,
                                  const char *name, const char *text, bool once, meshd_run *run)
    __attribute__((warn_unused_result));

/* meshd_op_check of each step of a pipeline; the first refusal with its step's prefix. */
meshd_status meshd_steps_check(const meshd_op *const *ops, const meshd_params *params, size_t n,
                               meshd_run *run) __attribute__((warn_unused_result));

meshd_status meshd_steps_run(const meshd_step *steps, size_t n, const meshd_mesh *in,
                             meshd_mesh **out, meshd_stats *const *stats, unsigned char **png,
                             size_t *png_size, meshd_run *run) __attribute__((warn_unused_result));

/* The JSON type name of a parameter type ("integer", "number", "boolean", "string"). */
const char *meshd_param_type_name(meshd_param_type t);

/* A parameter value as JSON: the number, true/false, or the choice's name (a LIST's value
 * is written by meshd_params_write_one; here, its default: []). */
void meshd_param_write_value(FILE *f, const meshd_param_decl *d, double v);

/* Parameter i's resolved value as JSON: meshd_param_write_value's, a list as an array. */
void meshd_params_write_one(FILE *f, const meshd_params *p, size_t i);

/* Write resolved params as a JSON object {"name": value, ...} (enums by name). */
meshd_status meshd_params_write_json(FILE *f, const meshd_params *p, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
