#include "op.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "alloc.h"
#include "io/json_io.h"

void meshd_params_init(meshd_params *p, const meshd_op *op)
{
    memset(p, 0, sizeof *p);
    p->op = op;
    for (size_t i = 0; i < op->param_count && i < MESHD_MAX_PARAMS; i++)
        p->value[i] = op->params[i].def;
}

static int find_param(const meshd_op *op, const char *name)
{
    for (size_t i = 0; i < op->param_count; i++)
        if (strcmp(op->params[i].name, name) == 0) return (int)i;
    return -1;
}

static meshd_status unknown_param(const meshd_params *p, const char *name, meshd_run *run)
{
    char known[256] = "";
    size_t len = 0;
    for (size_t i = 0; i < p->op->param_count && len < sizeof known; i++)
        len += (size_t)snprintf(known + len, sizeof known - len, "%s%s", i ? ", " : "",
                                p->op->params[i].name);
    return meshd_fail_param(run, MESHD_E_PARAM, name,
                            "unknown parameter '%s' for operation %s (parameters: %s)", name,
                            p->op->name, p->op->param_count ? known : "none");
}

static meshd_status bad_choice(const meshd_param_decl *d, const char *s, meshd_run *run)
{
    char list[256] = "";
    size_t len = 0;
    for (size_t i = 0; d->choices[i] && len < sizeof list; i++)
        len += (size_t)snprintf(list + len, sizeof list - len, "%s%s", i ? ", " : "",
                                d->choices[i]);
    return meshd_fail_param(run, MESHD_E_PARAM, d->name,
                            "parameter %s: '%.64s' is not one of %s", d->name, s, list);
}

static meshd_status list_too_long(const meshd_param_decl *d, meshd_run *run)
{
    return meshd_fail_param(run, MESHD_E_PARAM, d->name,
                            "parameter %s: more than %d numbers (the limit of all lists of one call)",
                            d->name, MESHD_MAX_LIST_VALUES);
}

/* A list's number k: finite and in range. */
static meshd_status check_list_number(const meshd_param_decl *d, size_t k, double x, meshd_run *run)
{
    if (!isfinite(x))
        return meshd_fail_param(run, MESHD_E_PARAM, d->name, "parameter %s: number %zu is not finite",
                                d->name, k + 1);
    if (x < d->min || x > d->max)
        return meshd_fail_param(run, MESHD_E_PARAM, d->name,
                                "parameter %s: number %zu = %g is out of range [%g, %g]", d->name,
                                k + 1, x, d->min, d->max);
    return MESHD_OK;
}

/* Check range and integrality, then store. */
static meshd_status store_number(meshd_params *p, int i, double x, meshd_run *run)
{
    const meshd_param_decl *d = &p->op->params[i];
    if (!isfinite(x))
        return meshd_fail_param(run, MESHD_E_PARAM, d->name, "parameter %s must be finite",
                                d->name);
    if (d->type == MESHD_PARAM_INT && x != floor(x))
        return meshd_fail_param(run, MESHD_E_PARAM, d->name,
                                "parameter %s must be an integer, got %g", d->name, x);
    if (x < d->min || x > d->max)
        return meshd_fail_param(run, MESHD_E_PARAM, d->name,
                                "parameter %s = %g is out of range [%g, %g]", d->name, x,
                                d->min, d->max);
    p->value[i] = x;
    p->given[i] = true;
    return MESHD_OK;
}

const char *meshd_param_type_name(meshd_param_type t)
{
    switch (t) {
    case MESHD_PARAM_INT: return "integer";
    case MESHD_PARAM_NUMBER: return "number";
    case MESHD_PARAM_BOOL: return "boolean";
    case MESHD_PARAM_ENUM: return "string";
    case MESHD_PARAM_LIST: return "array";
    }
    return "?";
}

meshd_status meshd_params_set_text(meshd_params *p, const char *name, const char *text,
                                   meshd_run *run)
{
    int i = find_param(p->op, name);
    if (i < 0) return unknown_param(p, name, run);
    const meshd_param_decl *d = &p->op->params[i];
    switch (d->type) {
    case MESHD_PARAM_INT:
    case MESHD_PARAM_NUMBER: {
        /* strtod is locale-dependent; the daemon and CLI never call setlocale, so the
         * decimal point is '.' as the contract says */
        char *end;
        errno = 0;
        double x = strtod(text, &end);
        if (end == text || *end != 0 || errno == ERANGE)
            return meshd_fail_param(run, MESHD_E_PARAM, name,
                                    "parameter %s: '%.64s' is not %s %s", name, text,
                                    d->type == MESHD_PARAM_INT ? "an" : "a", meshd_param_type_name(d->type));
        return store_number(p, i, x, run);
    }
    case MESHD_PARAM_BOOL: {
        static const char *yes[] = {"true", "1", "yes", "on"}, *no[] = {"false", "0", "no", "off"};
        for (int k = 0; k < 4; k++) {
            if (strcasecmp(text, yes[k]) == 0) return meshd_params_set_bool(p, name, true, run);
            if (strcasecmp(text, no[k]) == 0) return meshd_params_set_bool(p, name, false, run);
        }
        return meshd_fail_param(run, MESHD_E_PARAM, name,
                                "parameter %s: '%.64s' is not a boolean (true or false)", name,
                                text);
    }
    case MESHD_PARAM_ENUM:
        return meshd_params_set_string(p, name, text, run);
    case MESHD_PARAM_LIST: {
        /* numbers separated by commas (and spaces): "12,40, 7" */
        double v[MESHD_MAX_LIST_VALUES];
        size_t n = 0;
        for (const char *at = text;;) {
            while (*at == ' ') at++;
            if (!*at && n == 0) break; /* "" is the empty list */
            char *end;
            errno = 0;
            double x = strtod(at, &end);
            if (end == at || errno == ERANGE)
                return meshd_fail_param(run, MESHD_E_PARAM, name,
                                        "parameter %s: '%.64s' is not a list of numbers (number %zu "
                                        "is not a number; separate them by commas)",
                                        name, text, n + 1);
            if (n == MESHD_MAX_LIST_VALUES) return list_too_long(d, run);
            v[n++] = x;
            for (at = end; *at == ' '; at++) {}
            if (!*at) break;
            if (*at++ != ',')
                return meshd_fail_param(run, MESHD_E_PARAM, name,
                                        "parameter %s: '%.64s' is not a list of numbers (separate "
                                        "them by commas)",
                                        name, text);
        }
        return meshd_params_set_list(p, name, v, n, run);
    }
    }
    return meshd_fail(run, MESHD_E_INTERNAL, "parameter %s has no type", name);
}

static meshd_status wrong_type(const meshd_param_decl *d, const char *got, meshd_run *run)
{
    const char *want = meshd_param_type_name(d->type);
    return meshd_fail_param(run, MESHD_E_PARAM, d->name, "parameter %s must be %s %s, got %s %s",
                            d->name, strchr("aeiou", want[0]) ? "an" : "a", want,
                            strchr("aeiou", got[0]) ? "an" : "a", got);
}

meshd_status meshd_params_set_number(meshd_params *p, const char *name, double x, meshd_run *run)
{
    int i = find_param(p->op, name);
    if (i < 0) return unknown_param(p, name, run);
    const meshd_param_decl *d = &p->op->params[i];
    if (d->type != MESHD_PARAM_INT && d->type != MESHD_PARAM_NUMBER)
        return wrong_type(d, "number", run);
    return store_number(p, i, x, run);
}

meshd_status meshd_params_set_bool(meshd_params *p, const char *name, bool b, meshd_run *run)
{
    int i = find_param(p->op, name);
    if (i < 0) return unknown_param(p, name, run);
    const meshd_param_decl *d = &p->op->params[i];
    if (d->type != MESHD_PARAM_BOOL) return wrong_type(d, "boolean", run);
    p->value[i] = b ? 1 : 0;
    p->given[i] = true;
    return MESHD_OK;
}

meshd_status meshd_params_set_string(meshd_params *p, const char *name, const char *s,
                                     meshd_run *run)
{
    int i = find_param(p->op, name);
    if (i < 0) return unknown_param(p, name, run);
    const meshd_param_decl *d = &p->op->params[i];
    if (d->type != MESHD_PARAM_ENUM) return wrong_type(d, "string", run);
    for (int k = 0; d->choices[k]; k++)
        if (strcmp(d->choices[k], s) == 0) {
            p->value[i] = k;
            p->given[i] = true;
            return MESHD_OK;
        }
    return bad_choice(d, s, run);
}

meshd_status meshd_params_set_list(meshd_params *p, const char *name, const double *v, size_t n,
                                   meshd_run *run)
{
    int i = find_param(p->op, name);
    if (i < 0) return unknown_param(p, name, run);
    const meshd_param_decl *d = &p->op->params[i];
    if (d->type != MESHD_PARAM_LIST) return wrong_type(d, "array", run);
    for (size_t k = 0; k < n; k++) {
        meshd_status st = check_list_number(d, k, v[k], run);
        if (st) return st;
    }
    /* drop the list given before, then append: the lists stay packed */
    size_t old = p->list_count[i], at = p->list_start[i];
    if (old) {
        memmove(p->list + at, p->list + at + old, (p->list_used - at - old) * sizeof *p->list);
        for (size_t k = 0; k < p->op->param_count; k++)
            if (p->list_start[k] > at) p->list_start[k] -= old;
        p->list_used -= old;
    }
    p->list_count[i] = 0;
    if (n > MESHD_MAX_LIST_VALUES - p->list_used) return list_too_long(d, run);
    memcpy(p->list + p->list_used, v, n * sizeof *v);
    p->list_start[i] = p->list_used;
    p->list_count[i] = n;
    p->list_used += n;
    p->given[i] = true;
    return MESHD_OK;
}

double meshd_params_get(const meshd_params *p, const char *name)
{
    int i = find_param(p->op, name);
    return i < 0 ? NAN : p->value[i];
}

const char *meshd_params_choice(const meshd_params *p, const char *name)
{
    int i = find_param(p->op, name);
    if (i < 0 || p->op->params[i].type != MESHD_PARAM_ENUM) return "";
    return p->op->params[i].choices[(int)p->value[i]];
}

/* ---- the params structs ---- */

static void store_field(const meshd_param_decl *d, void *dst, double v)
{
    char *at = (char *)dst + d->offset;
    switch (d->ctype) {
    case MESHD_CTYPE_DOUBLE: *(double *)at = v; break;
    case MESHD_CTYPE_BOOL: *(bool *)at = v != 0; break;
    case MESHD_CTYPE_INT: *(int *)at = (int)v; break;
    case MESHD_CTYPE_UINT: *(unsigned *)at = (unsigned)v; break;
    case MESHD_CTYPE_LONG: *(long *)at = (long)v; break;
    case MESHD_CTYPE_SIZE: *(size_t *)at = (size_t)v; break;
    case MESHD_CTYPE_LIST: break; /* by meshd_params_fill */
    }
}

static double load_field(const meshd_param_decl *d, const void *src)
{
    const char *at = (const char *)src + d->offset;
    switch (d->ctype) {
    case MESHD_CTYPE_DOUBLE: return *(const double *)at;
    case MESHD_CTYPE_BOOL: return *(const bool *)at ? 1 : 0;
    case MESHD_CTYPE_INT: return *(const int *)at;
    case MESHD_CTYPE_UINT: return *(const unsigned *)at;
    case MESHD_CTYPE_LONG: return (double)*(const long *)at;
    case MESHD_CTYPE_SIZE: return (double)*(const size_t *)at;
    case MESHD_CTYPE_LIST: return 0;
    }
    return NAN;
}

void meshd_params_fill(const meshd_params *p, void *dst)
{
    memset(dst, 0, p->op->params_size);
    for (size_t i = 0; i < p->op->param_count; i++) {
        const meshd_param_decl *d = &p->op->params[i];
        if (d->ctype == MESHD_CTYPE_LIST)
            *(meshd_list *)((char *)dst + d->offset) =
                (meshd_list){p->list_count[i] ? p->list + p->list_start[i] : NULL, p->list_count[i]};
        else
            store_field(d, dst, p->value[i]);
    }
}

void meshd_op_defaults(const meshd_op *op, void *dst)
{
    meshd_params defaults;
    meshd_params_init(&defaults, op);
    meshd_params_fill(&defaults, dst);
}

meshd_status meshd_op_validate(const meshd_op *op, const void *params, meshd_run *run)
{
    meshd_params p;
    meshd_params_init(&p, op);
    for (size_t i = 0; i < op->param_count; i++) {
        const meshd_param_decl *d = &op->params[i];
        double v = load_field(d, params);
        meshd_status st = MESHD_OK;
        if (d->type == MESHD_PARAM_ENUM) {
            int n = 0;
            while (d->choices[n]) n++;
            if (!(v >= 0 && v < n))
                st = meshd_fail_param(run, MESHD_E_PARAM, d->name,
                                      "parameter %s: %g is not a choice (0..%d)", d->name, v, n - 1);
        } else if (d->type == MESHD_PARAM_LIST) {
            const meshd_list *l = (const meshd_list *)((const char *)params + d->offset);
            if (l->count && !l->values)
                st = meshd_fail_param(run, MESHD_E_PARAM, d->name,
                                      "parameter %s: %zu numbers and no array", d->name, l->count);
            for (size_t k = 0; !st && k < l->count; k++) st = check_list_number(d, k, l->values[k], run);
        } else if (d->type != MESHD_PARAM_BOOL) {
            st = store_number(&p, (int)i, v, run);
        }
        if (st) return st;
    }
    return op->check ? op->check(params, run) : MESHD_OK;
}

meshd_status meshd_op_check(const meshd_op *op, const meshd_params *params, meshd_run *run)
{
    if (!op->check) return MESHD_OK;
    _Alignas(max_align_t) unsigned char typed[MESHD_MAX_PARAMS_SIZE];
    if (op->params_size > sizeof typed)
        return meshd_fail(run, MESHD_E_INTERNAL, "%s: params struct too large", op->name);
    meshd_params_fill(params, typed);
    return op->check(typed, run);
}

static meshd_status op_run(const meshd_op *op, const meshd_mesh *in, const meshd_params *params,
                           meshd_mesh **out, meshd_stats *stats, unsigned char **png,
                           size_t *png_size, meshd_run *run)
{
    meshd_params defaults;
    if (!params) {
        meshd_params_init(&defaults, op);
        params = &defaults;
    }
    if (params->op != op)
        return meshd_fail(run, MESHD_E_INTERNAL, "parameters of %s given to %s",
                          params->op->name, op->name);
    if (in->face_count == 0)
        return meshd_fail(run, MESHD_E_INPUT, "the mesh has no faces");
    _Alignas(max_align_t) unsigned char typed[MESHD_MAX_PARAMS_SIZE];
    if (op->params_size > sizeof typed)
        return meshd_fail(run, MESHD_E_INTERNAL, "%s: params struct too large", op->name);
    meshd_params_fill(params, typed);
    meshd_status checked = op->check ? op->check(typed, run) : MESHD_OK;
    if (checked) return checked;
    double t0 = meshd_now();
    meshd_stats_set_str(stats, "operation", op->name);
    unsigned char *picture = NULL;
    size_t picture_size = 0;
    meshd_status st = png ? op->run_picture(in, typed, out, stats, &picture, &picture_size, run)
                          : op->run(in, typed, out, stats, run);
    if (st == MESHD_OK) meshd_stats_set_num(stats, "time_total_s", meshd_now() - t0);
    if (st == MESHD_OK && meshd_stats_status(stats, run)) {
        meshd_mesh_free(*out);
        *out = NULL;
        meshd_free(picture);
        return meshd_fail(run, MESHD_E_NOMEM, "out of memory for stats");
    }
    if (st == MESHD_OK && png) *png = picture, *png_size = picture_size;
    return st;
}

meshd_status meshd_op_run(const meshd_op *op, const meshd_mesh *in, const meshd_params *params,
                          meshd_mesh **out, meshd_stats *stats, meshd_run *run)
{
    return op_run(op, in, params, out, stats, NULL, NULL, run);
}

meshd_status meshd_op_run_picture(const meshd_op *op, const meshd_mesh *in,
                                  const meshd_params *params, meshd_mesh **out,
                                  meshd_stats *stats, unsigned char **png, size_t *png_size,
                                  meshd_run *run)
{
    if (!op->run_picture)
        return meshd_fail(run, MESHD_E_INTERNAL, "operation %s makes no picture", op->name);
    return op_run(op, in, params, out, stats, png, png_size, run);
}

/* ---- steps ---- */

struct step_progress {
    meshd_run *outer;
    size_t k, n;
    const char *name; /* the step's operation: the stage until the operation names one */
};

static void step_progress(void *user, double fraction, const char *stage)
{
    const struct step_progress *s = user;
    if (s->outer->progress)
        s->outer->progress(s->outer->progress_user, ((double)s->k + fraction) / (double)s->n, stage && *stage ? stage : s->name);
}

/* in's fields that out lacks, onto out, when out is in's mesh unchanged. */
static meshd_status carry_fields(const meshd_mesh *in, meshd_mesh *out, meshd_run *run)
{
    if (in->vertex_count != out->vertex_count || in->face_count != out->face_count ||
        memcmp(in->positions, out->positions, 3 * in->vertex_count * sizeof *in->positions) != 0 ||
        memcmp(in->faces, out->faces, 3 * in->face_count * sizeof *in->faces) != 0)
        return MESHD_OK;
    for (int per_face = 0; per_face < 2; per_face++) {
        const meshd_fields *fs = per_face ? &in->face_fields : &in->vertex_fields;
        size_t elems = per_face ? in->face_count : in->vertex_count;
        for (size_t i = 0; i < fs->count; i++) {
            const meshd_field *f = &fs->items[i];
            if (meshd_mesh_field(out, per_face, f->name)) continue;
            double *d = meshd_mesh_add_field(out, per_face, f->name, f->dims, run);
            if (!d) return MESHD_E_NOMEM;
            memcpy(d, f->data, elems * f->dims * sizeof *d);
        }
    }
    return MESHD_OK;
}

meshd_status meshd_steps_check(const meshd_op *const *ops, const meshd_params *params, size_t n,
                               meshd_run *run)
{
    for (size_t k = 0; k < n; k++) {
        meshd_status st = meshd_op_check(ops[k], &params[k], run);
        if (st) {
            meshd_step_prefix(run, k, n, ops[k]->name);
            return st;
        }
    }
    return MESHD_OK;
}

void meshd_step_prefix(meshd_run *run, size_t k, size_t n, const char *name)
{
    if (n > 1) meshd_run_prefix(run, "step %zu of %zu (%s)", k + 1, n, name);
}

/* Whether "STEP." (len bytes before the dot) names step k: its operation or its index. */
static bool names_step(const char *step, size_t len, const meshd_op *op, size_t k)
{
    char index[24];
    snprintf(index, sizeof index, "%zu", k + 1);
    return (strncmp(step, op->name, len) == 0 && op->name[len] == 0) ||
           (strncmp(step, index, len) == 0 && index[len] == 0);
}

meshd_status meshd_steps_set_text(const meshd_op *const *ops, meshd_params *params, size_t n,
                                  const char *name, const char *text, bool once, meshd_run *run)
{
    const char *dot = n > 1 ? strchr(name, '.') : NULL;
    const char *pname = dot ? dot + 1 : name;
    size_t picked = 0;
    for (size_t k = 0; k < n; k++) {
        int i = find_param(ops[k], pname);
        if (dot ? !names_step(name, (size_t)(dot - name), ops[k], k) : n > 1 && i < 0) continue;
        picked++;
        if (once && i >= 0 && params[k].given[i])
            return meshd_fail_param(run, MESHD_E_PARAM, pname, "parameter %s is given twice", name);
        meshd_status st = meshd_params_set_text(&params[k], pname, text, run);
        if (st) {
            meshd_step_prefix(run, k, n, ops[k]->name);
            return st;
        }
    }
    if (picked) return MESHD_OK;
    return meshd_fail_param(run, MESHD_E_PARAM, name,
                            dot ? "parameter %s: no such step in the pipeline"
                                : "parameter %s: no step of the pipeline has it",
                            name);
}

meshd_status meshd_steps_run(const meshd_step *steps, size_t n, const meshd_mesh *in,
                             meshd_mesh **out, meshd_stats *const *stats, unsigned char **png,
                             size_t *png_size, meshd_run *run)
{
    if (n == 0 || n > MESHD_MAX_STEPS)
        return meshd_fail(run, MESHD_E_PARAM, "%zu steps (1 to %d)", n, MESHD_MAX_STEPS);
    if (png) *png = NULL, *png_size = 0;
    const meshd_mesh *cur = in;
    meshd_mesh *owned = NULL;
    for (size_t k = 0; k < n; k++) {
        const meshd_op *op = steps[k].op;
        struct step_progress sp = {run, k, n, op->name};
        meshd_run r;
        meshd_run_init(&r);
        r.progress = step_progress, r.progress_user = &sp;
        r.cancel = run->cancel, r.deadline = run->deadline;
        r.cache = run->cache;
        r.cache_key = k == 0 ? run->cache_key : NULL; /* later inputs are no stored mesh */
        meshd_mesh *o = NULL;
        unsigned char *pic = NULL;
        size_t pic_size = 0;
        meshd_status st = png && op->run_picture
                              ? meshd_op_run_picture(op, cur, steps[k].params, &o, stats[k], &pic, &pic_size, &r)
                              : meshd_op_run(op, cur, steps[k].params, &o, stats[k], &r);
        if (st == MESHD_OK) st = carry_fields(cur, o, &r);
        if (st != MESHD_OK) {
            meshd_mesh_free(o);
            meshd_free(pic);
            meshd_mesh_free(owned);
            if (png) meshd_free(*png), *png = NULL, *png_size = 0;
            run->status = r.status ? r.status : st;
            snprintf(run->message, sizeof run->message, "%s", r.message);
            snprintf(run->param, sizeof run->param, "%s", r.param);
            run->line = r.line;
            meshd_step_prefix(run, k, n, op->name);
            return run->status;
        }
        if (pic) {
            meshd_free(*png);
            *png = pic, *png_size = pic_size;
        }
        meshd_mesh_free(owned);
        owned = o;
        cur = o;
    }
    *out = owned;
    return MESHD_OK;
}

/* A parameter value as JSON: the number, true/false, or the choice's name. */
void meshd_param_write_value(FILE *f, const meshd_param_decl *d, double v)
{
    if (d->type == MESHD_PARAM_BOOL)
        fputs(v != 0 ? "true" : "false", f);
    else if (d->type == MESHD_PARAM_LIST)
        fputs("[]", f);
    else if (d->type == MESHD_PARAM_ENUM)
        meshd_json_write_string(f, d->choices[(int)v]);
    else
        meshd_json_write_number(f, v);
}

void meshd_params_write_one(FILE *f, const meshd_params *p, size_t i)
{
    if (p->op->params[i].type != MESHD_PARAM_LIST) {
        meshd_param_write_value(f, &p->op->params[i], p->value[i]);
        return;
    }
    fputs("[", f);
    for (size_t k = 0; k < p->list_count[i]; k++) {
        if (k) fputs(", ", f);
        meshd_json_write_number(f, p->list[p->list_start[i] + k]);
    }
    fputs("]", f);
}

meshd_status meshd_params_write_json(FILE *f, const meshd_params *p, meshd_run *run)
{
    fputs("{", f);
    for (size_t i = 0; i < p->op->param_count; i++) {
        if (i) fputs(", ", f);
        meshd_json_write_string(f, p->op->params[i].name);
        fputs(": ", f);
        meshd_params_write_one(f, p, i);
    }
    fputs("}", f);
    if (ferror(f)) return meshd_fail(run, MESHD_E_IO, "writing parameters failed");
    return MESHD_OK;
}
