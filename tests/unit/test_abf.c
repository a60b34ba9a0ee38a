/* Tests of engine/algo/abf.c: ABF++'s angles satisfy the constraints they are solved under
 * (triangles sum to pi, interior vertices to 2 pi, the wheels close), a planar disk is its
 * own answer, and the angles are optimal: no planar layout of the disk, LSCM's included,
 * has a smaller ABF energy against the same targets. */
#include "testutil.h"

#include <math.h>
#include <string.h>

#include "algo/abf.h"
#include "algo/parameterize.h"
#include "alloc.h"
#include "halfedge.h"
#include "shapes.h"

/* A disk: the grid's vertices jittered, lifted onto z = amp sin(pi x) sin(pi y). */
static meshd_mesh *disk(unsigned n, double amp, double jitter)
{
    meshd_mesh *m = meshd_shape_grid(n, NULL);
    assert_non_null(m);
    uint64_t st = 11;
    for (size_t v = 0; v < m->vertex_count; v++) {
        double *p = m->positions + 3 * v;
        bool edge = p[0] == 0 || p[0] == 1 || p[1] == 0 || p[1] == 1;
        if (!edge)
            for (int c = 0; c < 2; c++) p[c] += jitter / n * (meshd_shape_random(&st) - 0.5);
        p[2] = amp * sin(M_PI * p[0]) * sin(M_PI * p[1]);
    }
    return m;
}

typedef struct solved {
    meshd_adjacency *adj;
    uint32_t *cstart, *corner;
    bool *boundary;
    double *alpha;
    meshd_abf_report rep;
} solved;

static void solve(const meshd_mesh *m, size_t max_steps, solved *s)
{
    memset(s, 0, sizeof *s);
    assert_int_equal(meshd_adjacency_build(m, &s->adj, NULL), MESHD_OK);
    assert_int_equal(meshd_vertex_corners(m, &s->cstart, &s->corner, NULL), MESHD_OK);
    s->boundary = calloc(m->vertex_count, sizeof(bool));
    for (size_t v = 0; v < m->vertex_count; v++)
        for (uint32_t i = s->adj->start[v]; i < s->adj->start[v + 1]; i++)
            if (s->adj->faces[i] == 1) s->boundary[v] = s->boundary[s->adj->neighbor[i]] = true;
    s->alpha = malloc(3 * m->face_count * sizeof(double));
    meshd_run run;
    meshd_run_init(&run);
    if (meshd_abf_angles(m, s->adj, s->cstart, s->corner, s->boundary, max_steps, s->alpha, &s->rep, &run))
        fail_msg("abf: %s", run.message);
}

static void solved_free(solved *s)
{
    meshd_adjacency_free(s->adj);
    meshd_free(s->cstart);
    meshd_free(s->corner);
    free(s->boundary);
    free(s->alpha);
}

/* The angle at corner k of triangle (a, b, c) given as 3 points of dims coordinates. */
static double corner_angle(const double *p, const double *q, const double *r, int dims)
{
    double e1[3] = {0}, e2[3] = {0};
    for (int i = 0; i < dims; i++) e1[i] = q[i] - p[i], e2[i] = r[i] - p[i];
    double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    return atan2(sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]);
}

/* The angles of a layout x (dims 3: the surface, 2: a uv map), 3 per face. */
static double *angles_of(const meshd_mesh *m, const double *x, int dims)
{
    double *a = malloc(3 * m->face_count * sizeof(double));
    for (size_t f = 0; f < m->face_count; f++)
        for (int k = 0; k < 3; k++) {
            const int32_t *t = m->faces + 3 * f;
            a[3 * f + k] = corner_angle(x + dims * t[k], x + dims * t[(k + 1) % 3], x + dims * t[(k + 2) % 3], dims);
        }
    return a;
}

/* ABF's targets as abf.h defines them: 3D angles clamped to [1, 179] degrees, scaled to
 * 2 pi around interior vertices. */
static double *targets(const meshd_mesh *m, const solved *s)
{
    double *b = angles_of(m, m->positions, 3);
    for (size_t c = 0; c < 3 * m->face_count; c++) b[c] = fmin(fmax(b[c], M_PI / 180), M_PI - M_PI / 180);
    for (size_t v = 0; v < m->vertex_count; v++) {
        if (s->boundary[v]) continue;
        double sum = 0;
        for (uint32_t i = s->cstart[v]; i < s->cstart[v + 1]; i++) sum += b[s->corner[i]];
        for (uint32_t i = s->cstart[v]; i < s->cstart[v + 1]; i++) b[s->corner[i]] *= 2 * M_PI / sum;
    }
    return b;
}

static double energy(const double *a, const double *b, size_t n)
{
    double e = 0;
    for (size_t c = 0; c < n; c++) e += (a[c] - b[c]) * (a[c] - b[c]) / (b[c] * b[c]);
    return e;
}

/* The constraints, largest violation. */
static double violation(const meshd_mesh *m, const solved *s)
{
    double worst = 0;
    for (size_t f = 0; f < m->face_count; f++)
        worst = fmax(worst, fabs(s->alpha[3 * f] + s->alpha[3 * f + 1] + s->alpha[3 * f + 2] - M_PI));
    for (size_t v = 0; v < m->vertex_count; v++) {
        if (s->boundary[v]) continue;
        double sum = 0, wheel = 0;
        for (uint32_t i = s->cstart[v]; i < s->cstart[v + 1]; i++) {
            uint32_t c = s->corner[i], f = c / 3, k = c % 3;
            sum += s->alpha[c];
            wheel += log(sin(s->alpha[3 * f + (k + 1) % 3])) - log(sin(s->alpha[3 * f + (k + 2) % 3]));
        }
        worst = fmax(worst, fmax(fabs(sum - 2 * M_PI), fabs(wheel)));
    }
    return worst;
}

static void test_planar_disk_is_its_own_answer(void **state)
{
    (void)state;
    meshd_mesh *m = disk(12, 0, 0.6);
    solved s;
    solve(m, 20, &s);
    assert_true(s.rep.converged);
    assert_int_equal(s.rep.iterations, 0);
    double *a3 = angles_of(m, m->positions, 3);
    for (size_t c = 0; c < 3 * m->face_count; c++) assert_near(s.alpha[c], a3[c], 1e-12);
    free(a3);
    solved_free(&s);
    meshd_mesh_free(m);
}

static void test_curved_disk_constraints_and_optimality(void **state)
{
    (void)state;
    for (int strong = 0; strong < 2; strong++) {
        meshd_mesh *m = disk(16, strong ? 1.2 : 0.3, 0.8);
        solved s;
        solve(m, 30, &s);
        print_message("amplitude %.1f: %zu steps, %zu factorizations, residual %.1e, energy %.4g\n",
                      strong ? 1.2 : 0.3, s.rep.iterations, s.rep.factorizations, s.rep.residual, s.rep.energy);
        assert_true(s.rep.converged && s.rep.iterations > 0 && s.rep.iterations < 30);
        assert_true(s.rep.factorizations >= 1 && s.rep.factorizations <= s.rep.iterations);
        assert_true(violation(m, &s) < 1e-8);
        double *b = targets(m, &s);
        assert_near(energy(s.alpha, b, 3 * m->face_count), s.rep.energy, 1e-9 * (1 + s.rep.energy));
        /* LSCM's layout is a planar triangulation of the same disk: its angles satisfy the
         * constraints, so they cannot beat the constrained minimum */
        meshd_param_params p;
        meshd_param_params_init(&p);
        p.cut = MESHD_CUT_NONE;
        p.split_charts = false;
        meshd_mesh *out = NULL;
        meshd_run run;
        meshd_run_init(&run);
        if (meshd_parameterize(m, &p, &out, NULL, &run)) fail_msg("lscm: %s", run.message);
        assert_int_equal(out->vertex_count, m->vertex_count);
        double *al = angles_of(out, meshd_mesh_field(out, false, "uv")->data, 2);
        double el = energy(al, b, 3 * m->face_count);
        print_message("  ABF energy %.6g, LSCM's angles %.6g\n", s.rep.energy, el);
        assert_true(s.rep.energy <= el);
        free(al);
        free(b);
        meshd_mesh_free(out);
        solved_free(&s);
        meshd_mesh_free(m);
    }
}

static void test_slivers_damped_steps(void **state)
{
    /* heavy jitter: obtuse slivers, where full Newton steps take angles out of (0, pi) */
    (void)state;
    meshd_mesh *m = disk(16, 1.2, 1.2);
    solved s;
    solve(m, 60, &s);
    print_message("slivers: %zu steps, %zu damped, residual %.1e\n", s.rep.iterations, s.rep.damped, s.rep.residual);
    assert_true(s.rep.converged);
    assert_true(s.rep.damped > 0);
    assert_true(violation(m, &s) < 1e-6);
    for (size_t c = 0; c < 3 * m->face_count; c++) assert_true(s.alpha[c] > 0 && s.alpha[c] < M_PI);
    solved_free(&s);
    meshd_mesh_free(m);
}

static void test_step_limit_is_reported_not_an_error(void **state)
{
    (void)state;
    meshd_mesh *m = disk(16, 1.2, 0.8);
    solved s;
    solve(m, 1, &s);
    assert_false(s.rep.converged);
    assert_int_equal(s.rep.iterations, 1);
    assert_true(s.rep.residual > 1e-9);
    solved_free(&s);
    /* the operation lays such a disk out from its 3D angles, and says so */
    meshd_param_params p;
    meshd_param_params_init(&p);
    p.method = MESHD_PARAM_ABF;
    p.abf_max_steps = 1;
    meshd_stats *st = meshd_stats_create(NULL);
    meshd_mesh *out = NULL;
    meshd_run run;
    meshd_run_init(&run);
    if (meshd_parameterize(m, &p, &out, st, &run)) fail_msg("abf: %s", run.message);
    assert_int_equal(stat_number(st, "abf_fallbacks"), stat_number(st, "charts"));
    assert_int_equal(stat_number(st, "flipped_triangles"), 0);
    meshd_stats_free(st);
    meshd_mesh_free(out);
    meshd_mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_planar_disk_is_its_own_answer),
        cmocka_unit_test(test_curved_disk_constraints_and_optimality),
        cmocka_unit_test(test_slivers_damped_steps),
        cmocka_unit_test(test_step_limit_is_reported_not_an_error),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
