/* The operation table: lookup, defaults, validation messages, JSON form, running. */
#include "testutil.h"

#include <string.h>

#include "ops.h"
#include "shapes.h"

static const meshd_op *curvature(void)
{
    const meshd_op *op = meshd_ops_find("curvature");
    assert_non_null(op);
    return op;
}

static void test_find_knows_curvature_and_not_others(void **state)
{
    (void)state;
    assert_non_null(meshd_ops_find("curvature"));
    assert_null(meshd_ops_find("frobnicate"));
    assert_null(meshd_ops_find(NULL));
    assert_true(meshd_ops_count() >= 1);
    assert_ptr_equal(meshd_ops_at(0), meshd_ops_find(meshd_ops_at(0)->name));
    assert_null(meshd_ops_at(meshd_ops_count()));
}

static void test_defaults_come_from_the_table(void **state)
{
    (void)state;
    meshd_params p;
    meshd_params_init(&p, curvature());
    assert_string_equal(meshd_params_choice(&p, "method"), "fit");
    assert_near(meshd_params_get(&p, "fit_rings"), 2, 0);
    assert_false(p.given[0]);
}

static void test_text_values_parse_by_type(void **state)
{
    (void)state;
    meshd_params p;
    meshd_params_init(&p, curvature());
    assert_int_equal(meshd_params_set_text(&p, "method", "cotan", NULL), MESHD_OK);
    assert_string_equal(meshd_params_choice(&p, "method"), "cotan");
    assert_int_equal(meshd_params_set_text(&p, "fit_rings", "3", NULL), MESHD_OK);
    assert_near(meshd_params_get(&p, "fit_rings"), 3, 0);
    assert_true(p.given[1]);
}

static void expect_error(meshd_status st, const meshd_run *run, const char *param,
                         const char *needle)
{
    assert_int_equal(st, MESHD_E_PARAM);
    assert_string_equal(run->param, param);
    if (!strstr(run->message, needle))
        fail_msg("message '%s' does not mention '%s'", run->message, needle);
}

static void test_errors_name_the_parameter_and_what_is_accepted(void **state)
{
    (void)state;
    meshd_params p;
    meshd_params_init(&p, curvature());
    meshd_run run;
    meshd_run_init(&run);
    expect_error(meshd_params_set_text(&p, "method", "quadric", &run), &run, "method", "cotan, fit");
    meshd_run_clear(&run);
    expect_error(meshd_params_set_text(&p, "fit_rings", "5", &run), &run, "fit_rings", "[1, 4]");
    meshd_run_clear(&run);
    expect_error(meshd_params_set_text(&p, "fit_rings", "2.5", &run), &run, "fit_rings", "integer");
    meshd_run_clear(&run);
    expect_error(meshd_params_set_text(&p, "fit_rings", "2x", &run), &run, "fit_rings", "not an integer");
    meshd_run_clear(&run);
    expect_error(meshd_params_set_text(&p, "fit_rings", "nan", &run), &run, "fit_rings", "finite");
    meshd_run_clear(&run);
    expect_error(meshd_params_set_text(&p, "smoothness", "1", &run), &run, "smoothness",
                 "parameters: method, fit_rings");
    meshd_run_clear(&run);
    /* typed setters: the JSON type must fit */
    expect_error(meshd_params_set_number(&p, "method", 1, &run), &run, "method", "must be a string");
    meshd_run_clear(&run);
    expect_error(meshd_params_set_string(&p, "fit_rings", "2", &run), &run, "fit_rings",
                 "must be an integer");
    meshd_run_clear(&run);
    expect_error(meshd_params_set_bool(&p, "fit_rings", true, &run), &run, "fit_rings", "boolean");
    /* nothing was changed by the failures */
    assert_string_equal(meshd_params_choice(&p, "method"), "fit");
    assert_near(meshd_params_get(&p, "fit_rings"), 2, 0);
}

static void test_json_table_lists_every_parameter(void **state)
{
    (void)state;
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    assert_int_equal(meshd_ops_write_json(f, NULL), MESHD_OK);
    fclose(f);
    assert_non_null(strstr(buf, "\"name\": \"curvature\""));
    assert_non_null(strstr(buf, "\"name\": \"fit_rings\", \"type\": \"integer\", \"default\": 2, "
                                "\"minimum\": 1, \"maximum\": 4"));
    assert_non_null(strstr(buf, "\"enum\": [\"cotan\", \"fit\"]"));
    free(buf);
}

static void test_run_adds_operation_and_total_time(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 2, NULL);
    meshd_stats *s = meshd_stats_create(NULL);
    meshd_mesh *out = NULL;
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_op_run(curvature(), in, NULL, &out, s, &run), MESHD_OK);
    assert_string_equal(meshd_stats_get(s, "operation")->text, "curvature");
    assert_true(meshd_stats_get(s, "time_total_s")->number >= 0);
    assert_non_null(meshd_mesh_field(out, false, "mean_curvature"));
    meshd_mesh_free(out);
    meshd_stats_free(s);
    meshd_mesh_free(in);
}

/* Every declaration fits its field: the C type matches the parameter type, the field lies
 * inside the params struct, the defaults pass the bounds, and a value set by name lands in
 * the field the declaration names (read back through the JSON form of the parameters). */
static void test_every_declaration_fills_its_own_field(void **state)
{
    (void)state;
    for (size_t i = 0; i < meshd_ops_count(); i++) {
        const meshd_op *op = meshd_ops_at(i);
        assert_true(op->params_size > 0 && op->params_size <= MESHD_MAX_PARAMS_SIZE);
        assert_true(op->param_count <= MESHD_MAX_PARAMS);
        _Alignas(max_align_t) unsigned char typed[MESHD_MAX_PARAMS_SIZE];
        meshd_op_defaults(op, typed);
        meshd_run run;
        meshd_run_init(&run);
        /* the defaults are in bounds; only a check between parameters may refuse them, for
         * an operation with a parameter no default can stand for (geodesic's sources) */
        meshd_status st = meshd_op_validate(op, typed, &run);
        if (st != MESHD_OK) {
            assert_int_equal(st, MESHD_E_PARAM);
            assert_non_null(op->check);
            assert_true(run.param[0] != 0);
        }
        for (size_t k = 0; k < op->param_count; k++) {
            const meshd_param_decl *d = &op->params[k];
            size_t size = d->ctype == MESHD_CTYPE_LIST ? sizeof(meshd_list)
                          : d->ctype == MESHD_CTYPE_DOUBLE || d->ctype == MESHD_CTYPE_LONG ||
                                  d->ctype == MESHD_CTYPE_SIZE ? 8
                          : d->ctype == MESHD_CTYPE_BOOL ? 1 : 4;
            assert_true(d->offset + size <= op->params_size);
            if (d->type == MESHD_PARAM_NUMBER) assert_int_equal(d->ctype, MESHD_CTYPE_DOUBLE);
            if (d->type == MESHD_PARAM_BOOL) assert_int_equal(d->ctype, MESHD_CTYPE_BOOL);
            if (d->type == MESHD_PARAM_INT || d->type == MESHD_PARAM_ENUM)
                assert_true(d->ctype != MESHD_CTYPE_DOUBLE && d->ctype != MESHD_CTYPE_BOOL);
            /* no two declarations share a field */
            for (size_t j = 0; j < k; j++) assert_true(op->params[j].offset != d->offset);
            assert_int_equal(d->type == MESHD_PARAM_LIST, d->ctype == MESHD_CTYPE_LIST);
            /* a value other than the default, set by name, is what the field holds */
            meshd_params p;
            meshd_params_init(&p, op);
            if (d->type == MESHD_PARAM_LIST) {
                double list[] = {d->min, d->max, d->max};
                assert_int_equal(meshd_params_set_list(&p, d->name, list, 3, &run), MESHD_OK);
                memset(typed, 0xa5, sizeof typed);
                meshd_params_fill(&p, typed);
                const meshd_list *l = (const meshd_list *)(typed + d->offset);
                assert_int_equal(l->count, 3);
                assert_memory_equal(l->values, list, sizeof list);
                continue;
            }
            double v = d->type == MESHD_PARAM_BOOL ? !d->def
                       : d->type == MESHD_PARAM_ENUM ? (d->def == 0 ? 1 : 0)
                       : d->max;
            p.value[k] = v;
            memset(typed, 0xa5, sizeof typed);
            meshd_params_fill(&p, typed);
            const unsigned char *at = typed + d->offset;
            double got = d->ctype == MESHD_CTYPE_DOUBLE ? *(const double *)at
                         : d->ctype == MESHD_CTYPE_BOOL ? *(const bool *)at
                         : d->ctype == MESHD_CTYPE_INT ? *(const int *)at
                         : d->ctype == MESHD_CTYPE_UINT ? *(const unsigned *)at
                         : d->ctype == MESHD_CTYPE_LONG ? (double)*(const long *)at
                                                        : (double)*(const size_t *)at;
            if (got != v) fail_msg("%s.%s: the field holds %g, set %g", op->name, d->name, got, v);
        }
    }
}

/* A struct filled by code is held to the same bounds as a request. */
static void test_validate_refuses_a_struct_out_of_bounds(void **state)
{
    (void)state;
    const meshd_op *op = curvature();
    _Alignas(max_align_t) unsigned char typed[MESHD_MAX_PARAMS_SIZE];
    meshd_op_defaults(op, typed);
    const meshd_param_decl *rings = &op->params[1];
    assert_string_equal(rings->name, "fit_rings");
    *(unsigned *)(typed + rings->offset) = 9;
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_op_validate(op, typed, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "fit_rings");
    assert_non_null(strstr(run.message, "out of range [1, 4]"));
}

/* A list parameter from text and JSON-like arrays: parsed, bounded, written back. */
static void test_list_parameters(void **state)
{
    (void)state;
    const meshd_op *op = meshd_ops_find("geodesic");
    assert_non_null(op);
    meshd_params p;
    meshd_params_init(&p, op);
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_params_set_text(&p, "sources", " 3, 17,40", &run), MESHD_OK);
    assert_int_equal(meshd_params_set_text(&p, "source_points", "1,2,3", &run), MESHD_OK);
    assert_int_equal(meshd_params_set_text(&p, "sources", "5,6", &run), MESHD_OK); /* replaces */
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    assert_int_equal(meshd_params_write_json(f, &p, &run), MESHD_OK);
    fclose(f);
    assert_non_null(strstr(text, "\"sources\": [5, 6], \"source_points\": [1, 2, 3]"));
    free(text);
    const char *bad[] = {"1,,2", "a", "1 2", "1,", "-1", "nan"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        meshd_run_init(&run);
        assert_int_equal(meshd_params_set_text(&p, "sources", bad[i], &run), MESHD_E_PARAM);
        assert_string_equal(run.param, "sources");
    }
    meshd_run_init(&run);
    assert_int_equal(meshd_params_set_text(&p, "sources", "", &run), MESHD_OK); /* empty */
    assert_int_equal(p.list_count[0], 0);
    /* all lists of a call share MESHD_MAX_LIST_VALUES numbers */
    static double many[MESHD_MAX_LIST_VALUES];
    assert_int_equal(meshd_params_set_list(&p, "source_points", many, MESHD_MAX_LIST_VALUES - 3, &run), MESHD_OK);
    assert_int_equal(meshd_params_set_list(&p, "sources", many, 3, &run), MESHD_OK);
    assert_int_equal(meshd_params_set_list(&p, "sources", many, 4, &run), MESHD_E_PARAM);
    assert_non_null(strstr(run.message, "more than 3072 numbers"));
    meshd_run_init(&run);
    assert_int_equal(meshd_params_set_number(&p, "sources", 3, &run), MESHD_E_PARAM);
    assert_non_null(strstr(run.message, "must be an array"));
}

/* ---- pipelines: meshd_steps_run ---- */

static void record_progress(void *user, double f, const char *stage)
{
    (void)stage;
    double *last = user;
    assert_true(f >= 0 && f <= 1 + 1e-12);
    last[0] = f > last[0] ? f : last[0];
    if (f < last[1]) last[2] = 1; /* went back */
    last[1] = f;
}

static void test_steps_carry_fields_only_where_the_mesh_is_unchanged(void **state)
{
    (void)state;
    meshd_mesh *in = meshd_shape_sphere(1, 2, NULL);
    const meshd_op *curv = meshd_ops_find("curvature"), *geo = meshd_ops_find("geodesic"),
                   *smooth = meshd_ops_find("smooth");
    meshd_params gp;
    meshd_params_init(&gp, geo);
    meshd_run run;
    meshd_run_init(&run);
    assert_int_equal(meshd_params_set_text(&gp, "sources", "0", &run), MESHD_OK);
    meshd_stats *st[3] = {meshd_stats_create(NULL), meshd_stats_create(NULL), meshd_stats_create(NULL)};
    double progress[3] = {0, 0, 0};
    run.progress = record_progress, run.progress_user = progress;
    /* curvature leaves the mesh as it was: its fields reach the end; smooth moves the
     * vertices: the curvature before it does not */
    meshd_step a[2] = {{curv, NULL}, {geo, &gp}};
    meshd_mesh *out = NULL;
    assert_int_equal(meshd_steps_run(a, 2, in, &out, st, NULL, NULL, &run), MESHD_OK);
    assert_non_null(meshd_mesh_field(out, false, "mean_curvature"));
    assert_non_null(meshd_mesh_field(out, false, "distance"));
    assert_true(progress[0] > 0.9 && progress[2] == 0);
    assert_string_equal(meshd_stats_get(st[0], "operation")->text, "curvature");
    assert_string_equal(meshd_stats_get(st[1], "operation")->text, "geodesic");
    meshd_mesh_free(out);
    meshd_step b[3] = {{curv, NULL}, {smooth, NULL}, {geo, &gp}};
    assert_int_equal(meshd_steps_run(b, 3, in, &out, st, NULL, NULL, &run), MESHD_OK);
    assert_null(meshd_mesh_field(out, false, "mean_curvature"));
    assert_non_null(meshd_mesh_field(out, false, "displacement")); /* geodesic kept smooth's mesh */
    assert_non_null(meshd_mesh_field(out, false, "distance"));
    meshd_mesh_free(out);
    /* a failing step is named, and nothing comes out */
    assert_int_equal(meshd_params_set_text(&gp, "sources", "99999", &run), MESHD_OK);
    out = NULL;
    meshd_run_init(&run);
    assert_int_not_equal(meshd_steps_run(a, 2, in, &out, st, NULL, NULL, &run), MESHD_OK);
    assert_null(out);
    assert_non_null(strstr(run.message, "step 2 of 2 (geodesic): "));
    assert_int_equal(meshd_steps_run(a, 0, in, &out, st, NULL, NULL, &run), MESHD_E_PARAM);
    for (int k = 0; k < 3; k++) meshd_stats_free(st[k]);
    meshd_mesh_free(in);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_steps_carry_fields_only_where_the_mesh_is_unchanged),
        cmocka_unit_test(test_find_knows_curvature_and_not_others),
        cmocka_unit_test(test_defaults_come_from_the_table),
        cmocka_unit_test(test_text_values_parse_by_type),
        cmocka_unit_test(test_errors_name_the_parameter_and_what_is_accepted),
        cmocka_unit_test(test_json_table_lists_every_parameter),
        cmocka_unit_test(test_run_adds_operation_and_total_time),
        cmocka_unit_test(test_every_declaration_fills_its_own_field),
        cmocka_unit_test(test_validate_refuses_a_struct_out_of_bounds),
        cmocka_unit_test(test_list_parameters),
    };
    return cmocka_run_group_tests_name("ops", tests, NULL, NULL);
}
