#include "ops.h"

#include <string.h>

#include "algo/curvature.h"
#include "algo/geodesic.h"
#include "algo/parameterize.h"
#include "algo/remesh.h"
#include "algo/simplify.h"
#include "algo/smooth.h"
#include "io/json_io.h"

/* The operations, in the order they are listed. */
static const meshd_op *const table[] = {
    &meshd_op_curvature,
    &meshd_op_smooth,
    &meshd_op_parameterize,
    &meshd_op_remesh,
    &meshd_op_simplify,
    &meshd_op_geodesic,
};

size_t meshd_ops_count(void)
{
    return sizeof table / sizeof table[0];
}

const meshd_op *meshd_ops_at(size_t i)
{
    return i < meshd_ops_count() ? table[i] : NULL;
}

const meshd_op *meshd_ops_find(const char *name)
{
    if (!name) return NULL;
    for (size_t i = 0; i < meshd_ops_count(); i++)
        if (strcmp(table[i]->name, name) == 0) return table[i];
    return NULL;
}

/* "example": {"NAME": value}: op->example as the JSON a request would send. */
static meshd_status write_example(FILE *f, const meshd_op *op, meshd_run *run)
{
    const char *eq = strchr(op->example, '=');
    char name[64];
    if (!eq || (size_t)(eq - op->example) >= sizeof name)
        return meshd_fail(run, MESHD_E_INTERNAL, "%s: example '%s' is not NAME=VALUE", op->name, op->example);
    memcpy(name, op->example, (size_t)(eq - op->example));
    name[eq - op->example] = 0;
    meshd_params ex;
    meshd_params_init(&ex, op);
    if (meshd_params_set_text(&ex, name, eq + 1, run)) return MESHD_E_INTERNAL;
    fputs(",\n   \"example\": {", f);
    meshd_json_write_string(f, name);
    fputs(": ", f);
    for (size_t k = 0; k < op->param_count; k++)
        if (strcmp(op->params[k].name, name) == 0) meshd_params_write_one(f, &ex, k);
    fputs("}", f);
    return MESHD_OK;
}

meshd_status meshd_ops_write_json(FILE *f, meshd_run *run)
{
    fputs("{\"operations\": [", f);
    for (size_t i = 0; i < meshd_ops_count(); i++) {
        const meshd_op *op = table[i];
        fputs(i ? ",\n  {\"name\": " : "\n  {\"name\": ", f);
        meshd_json_write_string(f, op->name);
        fputs(", \"summary\": ", f);
        meshd_json_write_string(f, op->summary);
        fputs(",\n   \"params\": [", f);
        for (size_t k = 0; k < op->param_count; k++) {
            const meshd_param_decl *d = &op->params[k];
            fputs(k ? ",\n     {\"name\": " : "\n     {\"name\": ", f);
            meshd_json_write_string(f, d->name);
            fprintf(f, ", \"type\": \"%s\", \"default\": ", meshd_param_type_name(d->type));
            meshd_param_write_value(f, d, d->def);
            if (d->type == MESHD_PARAM_INT || d->type == MESHD_PARAM_NUMBER) {
                fputs(", \"minimum\": ", f);
                meshd_json_write_number(f, d->min);
                fputs(", \"maximum\": ", f);
                meshd_json_write_number(f, d->max);
            }
            if (d->type == MESHD_PARAM_LIST) {
                fputs(", \"items\": {\"type\": \"number\", \"minimum\": ", f);
                meshd_json_write_number(f, d->min);
                fputs(", \"maximum\": ", f);
                meshd_json_write_number(f, d->max);
                fputs("}", f);
            }
            if (d->type == MESHD_PARAM_ENUM) {
                fputs(", \"enum\": [", f);
                for (int c = 0; d->choices[c]; c++) {
                    if (c) fputs(", ", f);
                    meshd_json_write_string(f, d->choices[c]);
                }
                fputs("]", f);
            }
            fputs(", \"description\": ", f);
            meshd_json_write_string(f, d->description);
            fputs("}", f);
        }
        fputs("]", f);
        if (op->example && write_example(f, op, run)) return MESHD_E_INTERNAL;
        fputs(",\n   \"fields\": [", f);
        for (size_t k = 0; k < op->field_count; k++) {
            const meshd_field_decl *fd = &op->fields[k];
            fputs(k ? ",\n     {\"name\": " : "\n     {\"name\": ", f);
            meshd_json_write_string(f, fd->name);
            fprintf(f, ", \"dims\": %u, \"description\": ", fd->dims);
            meshd_json_write_string(f, fd->description);
            if (fd->methods) { /* ["a", "b"] from "a,b" */
                fputs(", \"methods\": [", f);
                for (const char *m = fd->methods; *m;) {
                    size_t len = strcspn(m, ",");
                    char name[64];
                    snprintf(name, sizeof name, "%.*s", (int)len, m);
                    if (m != fd->methods) fputs(", ", f);
                    meshd_json_write_string(f, name);
                    m += len + (m[len] == ',');
                }
                fputs("]", f);
            }
            fputs("}", f);
        }
        fputs("]}", f);
    }
    fputs("\n]}\n", f);
    if (ferror(f)) return meshd_fail(run, MESHD_E_IO, "writing the operation table failed");
    return MESHD_OK;
}

meshd_status meshd_steps_parse(const char *text, const meshd_op **ops, size_t *n, meshd_run *run)
{
    *n = 0;
    for (const char *p = text;;) {
        char name[64];
        size_t len = strcspn(p, ",");
        if (*n == MESHD_MAX_STEPS)
            return meshd_fail_param(run, MESHD_E_PARAM, "operation", "more than %d steps in '%.200s'",
                                    MESHD_MAX_STEPS, text);
        if (len < sizeof name) memcpy(name, p, len);
        name[len < sizeof name ? len : 0] = 0;
        if (!(ops[*n] = len < sizeof name ? meshd_ops_find(name) : NULL)) {
            char known[256] = "";
            for (size_t i = 0; i < meshd_ops_count(); i++)
                snprintf(known + strlen(known), sizeof known - strlen(known), "%s%s", i ? ", " : "",
                         meshd_ops_at(i)->name);
            return meshd_fail_param(run, MESHD_E_PARAM, "operation", "no operation '%.*s' (the operations: %s)",
                                    (int)(len < 64 ? len : 64), p, known);
        }
        ++*n;
        if (!p[len]) return MESHD_OK;
        p += len + 1;
    }
}
