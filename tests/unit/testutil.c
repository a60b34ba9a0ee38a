/* Fixtures shared by the unit tests: see testutil.h. */
#include "testutil.h"

#include <string.h>

#include "alloc.h"
#include "halfedge.h"
#include "run.h"
#include "shapes.h"

/* ---- meshes built in code ------------------------------------------------------------ */

meshd_mesh *mesh_of(size_t nv, const double *pos, size_t nf, const int32_t *faces)
{
    meshd_mesh *m = meshd_mesh_create(nv, nf, NULL);
    assert_non_null(m);
    if (nv) memcpy(m->positions, pos, nv * 3 * sizeof(double));
    if (nf) memcpy(m->faces, faces, nf * 3 * sizeof(int32_t));
    return m;
}

meshd_mesh *mesh_triangle(void)
{
    static const double p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    static const int32_t f[] = {0, 1, 2};
    return MESH(p, f);
}

meshd_mesh *mesh_square(void)
{
    static const double p[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    static const int32_t f[] = {0, 1, 2, 0, 2, 3};
    return MESH(p, f);
}

meshd_mesh *mesh_tetrahedron(void)
{
    static const double p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    static const int32_t f[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    return MESH(p, f);
}

meshd_mesh *mesh_octahedron(void)
{
    static const double p[] = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
    static const int32_t f[] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4,
                                2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
    return MESH(p, f);
}

meshd_mesh *mesh_three_on_edge(void)
{
    static const double p[] = {0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1};
    static const int32_t f[] = {0, 1, 2, 1, 0, 3, 0, 1, 4};
    return MESH(p, f);
}

meshd_mesh *mesh_torus_grid(int nu, int nv, bool shuffle)
{
    int n = nu * nv;
    meshd_mesh *m = meshd_mesh_create((size_t)n, (size_t)(2 * n), NULL);
    assert_non_null(m);
    for (int k = 0; k < n; k++) {
        int i = k / nv, j = k % nv, r = shuffle ? (k * 7) % n : k;
        double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
        m->positions[3 * r] = (2 + 0.5 * cos(v)) * cos(u);
        m->positions[3 * r + 1] = (2 + 0.5 * cos(v)) * sin(u);
        m->positions[3 * r + 2] = 0.5 * sin(v);
    }
    for (int i = 0; i < nu; i++) {
        for (int j = 0; j < nv; j++) {
            int32_t q[4] = {i * nv + j, ((i + 1) % nu) * nv + j,
                            ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv};
            for (int c = 0; c < 4; c++)
                if (shuffle) q[c] = (q[c] * 7) % n;
            int32_t *f = m->faces + 6 * (i * nv + j);
            f[0] = q[0], f[1] = q[1], f[2] = q[2];
            f[3] = q[0], f[4] = q[2], f[5] = q[3];
        }
    }
    return m;
}

meshd_mesh *mesh_moebius(int n)
{
    meshd_mesh *m = meshd_mesh_create((size_t)(2 * n), (size_t)(2 * n), NULL);
    assert_non_null(m);
    for (int i = 0; i < n; i++) {
        double a = M_PI * i / n;   /* half a turn of the band over the strip */
        for (int s = 0; s < 2; s++) {
            double w = s ? -0.3 : 0.3;
            double *q = m->positions + 3 * (s * n + i);
            q[0] = (1 + w * cos(a)) * cos(2 * a);
            q[1] = (1 + w * cos(a)) * sin(2 * a);
            q[2] = w * sin(a);
        }
    }
    for (int i = 0; i < n; i++) {
        int32_t t0 = i, b0 = n + i, t1 = i + 1, b1 = n + i + 1;
        if (i == n - 1) t1 = n, b1 = 0;
        int32_t *f = m->faces + 6 * i;
        f[0] = t0, f[1] = b0, f[2] = b1;
        f[3] = t0, f[4] = b1, f[5] = t1;
    }
    return m;
}

meshd_mesh *mesh_join(meshd_mesh *a, meshd_mesh *b, double dx)
{
    meshd_mesh *m = meshd_mesh_create(a->vertex_count + b->vertex_count,
                                      a->face_count + b->face_count, NULL);
    assert_non_null(m);
    memcpy(m->positions, a->positions, a->vertex_count * 3 * sizeof(double));
    for (size_t i = 0; i < b->vertex_count; i++) {
        m->positions[3 * (a->vertex_count + i)] = b->positions[3 * i] + dx;
        m->positions[3 * (a->vertex_count + i) + 1] = b->positions[3 * i + 1];
        m->positions[3 * (a->vertex_count + i) + 2] = b->positions[3 * i + 2];
    }
    memcpy(m->faces, a->faces, a->face_count * 3 * sizeof(int32_t));
    for (size_t i = 0; i < 3 * b->face_count; i++)
        m->faces[3 * a->face_count + i] = b->faces[i] + (int32_t)a->vertex_count;
    meshd_mesh_free(a);
    meshd_mesh_free(b);
    return m;
}

meshd_mesh *mesh_noisy_sphere(unsigned subdivisions, double amp, uint64_t seed)
{
    meshd_mesh *m = meshd_shape_sphere(1, subdivisions, NULL);
    assert_non_null(m);
    uint64_t rng = seed;
    for (size_t v = 0; v < m->vertex_count; v++) {
        double f = 1 + amp * (2 * meshd_shape_random(&rng) - 1);
        for (int k = 0; k < 3; k++) m->positions[3 * v + k] *= f;
    }
    return m;
}

/* ---- meshes from files --------------------------------------------------------------- */

const char *shared_mesh(const char *name)
{
    static char path[512];
    const char *dir = getenv("MESHD_SHARED_MESHES");
    snprintf(path, sizeof path, "%s/%s", dir ? dir : "../shared/meshes", name);
    FILE *f = fopen(path, "rb");
    if (!f) {
        print_message("skipping: %s not found (../shared/meshes is absent)\n", path);
        return NULL;
    }
    fclose(f);
    return path;
}

meshd_mesh *read_shared_mesh(const char *name)
{
    const char *path = shared_mesh(name);
    if (!path) return NULL;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = NULL;
    if (meshd_io_read_file(path, MESHD_FORMAT_UNKNOWN, NULL, &m, &run))
        fail_msg("%s: %s", path, run.message);
    return m;
}

char *read_test_data(const char *name, size_t *len)
{
    char path[512];
    snprintf(path, sizeof path, "tests/data/%s", name);
    FILE *f = fopen(path, "rb");
    if (!f) fail_msg("%s not found (the tests run from the project root)", path);
    char *buf = NULL;
    size_t n = 0, cap = 0;
    for (;;) {
        if (n + 4096 + 1 > cap) {
            cap = 2 * cap + 4096 + 1;
            buf = realloc(buf, cap);
            assert_non_null(buf);
        }
        size_t got = fread(buf + n, 1, cap - n - 1, f);
        n += got;
        if (got == 0) break;
    }
    if (ferror(f)) fail_msg("%s: read error", path);
    fclose(f);
    buf[n] = 0;
    if (len) *len = n;
    return buf;
}

/* ---- checks -------------------------------------------------------------------------- */

double stat_number(const meshd_stats *s, const char *key)
{
    const meshd_stat *e = meshd_stats_get(s, key);
    if (!e) fail_msg("no stat %s", key);
    return e->number;
}

bool *boundary_flags(const meshd_mesh *m, size_t *count)
{
    meshd_adjacency *a = NULL;
    assert_int_equal(meshd_adjacency_build(m, &a, NULL), MESHD_OK);
    assert_non_null(a);
    bool *b = calloc(m->vertex_count ? m->vertex_count : 1, sizeof *b);
    assert_non_null(b);
    size_t n = 0;
    for (size_t v = 0; v < m->vertex_count; v++) {
        for (size_t k = a->start[v]; k < a->start[v + 1]; k++)
            if (a->faces[k] == 1) b[v] = true;
        n += b[v];
    }
    meshd_adjacency_free(a);
    if (count) *count = n;
    return b;
}

int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

void assert_same_double(double a, double b)
{
    uint64_t x, y;
    memcpy(&x, &a, 8);
    memcpy(&y, &b, 8);
    if (x != y) fail_msg("%.17g (0x%016llx) != %.17g (0x%016llx)", a, (unsigned long long)x, b,
                         (unsigned long long)y);
}

void progress_record(void *user, double fraction, const char *stage)
{
    (void)stage;
    progress_log *p = user;
    if (p->calls == 0) p->first = fraction;
    else if (fraction < p->last) p->backwards = true;
    p->last = fraction;
    if (++p->calls == p->cancel_at) atomic_store(&p->flag, 1);
}

meshd_mesh *run_op_or_fail(const meshd_op *op, const meshd_mesh *in, const void *params, meshd_stats **stats)
{
    meshd_run run;
    meshd_run_init(&run);
    meshd_stats *s = meshd_stats_create(NULL);
    meshd_mesh *out = NULL;
    if (op->run(in, params, &out, s, &run) != MESHD_OK) fail_msg("%s: %s", op->name, run.message);
    if (meshd_mesh_validate(out, &run) != MESHD_OK) fail_msg("%s: an invalid output: %s", op->name, run.message);
    if (stats)
        *stats = s;
    else
        meshd_stats_free(s);
    return out;
}

long assert_op_survives_allocation_failures(const meshd_op *op, const meshd_mesh *in,
                                            const void *params, long limit)
{
    long n;
    for (n = 0; n < limit; n++) {
        meshd_run run;
        meshd_run_init(&run);
        meshd_stats *s = meshd_stats_create(NULL);
        meshd_mesh *out = (meshd_mesh *)0x1;
        meshd_alloc_fail_at(n);
        meshd_status st = op->run(in, params, &out, s, &run);
        meshd_alloc_fail_at(-1);
        meshd_stats_free(s);
        if (st == MESHD_OK) {
            meshd_mesh_free(out);
            return n;
        }
        if (st != MESHD_E_NOMEM)
            fail_msg("%s, allocation %ld failing: %s (%s)", op->name, n, run.message, meshd_status_name(st));
        assert_ptr_equal(out, (meshd_mesh *)0x1);
    }
    fail_msg("%s: still failing after %ld allocations", op->name, limit);
    return n;
}
