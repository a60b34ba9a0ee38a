#include "shapes.h"

#include <math.h>
#include <string.h>

#include "alloc.h"

double meshd_shape_random(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

static void normalize_to(double *p, double radius)
{
    double n = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    for (int k = 0; k < 3; k++) p[k] *= radius / n;
}

/* Midpoint of edge (a, b) in the open-addressing table, created on first use. */
static int32_t midpoint(meshd_mesh *m, int64_t *keys, int32_t *vals, size_t mask, size_t *nv,
                        int32_t a, int32_t b, double radius)
{
    int32_t lo = a < b ? a : b, hi = a < b ? b : a;
    int64_t key = ((int64_t)lo << 32) | (int64_t)hi;
    size_t h = (size_t)((uint64_t)key * 0x9E3779B97F4A7C15ull >> 20) & mask;
    while (keys[h] != -1) {
        if (keys[h] == key) return vals[h];
        h = (h + 1) & mask;
    }
    int32_t v = (int32_t)(*nv)++;
    for (int k = 0; k < 3; k++)
        m->positions[3 * v + k] = 0.5 * (m->positions[3 * a + k] + m->positions[3 * b + k]);
    normalize_to(m->positions + 3 * v, radius);
    keys[h] = key;
    vals[h] = v;
    return v;
}

meshd_mesh *meshd_shape_sphere(double radius, unsigned subdivisions, meshd_run *run)
{
    static const int32_t ico_faces[60] = {0, 11, 5, 0, 5,  1, 0, 1, 7, 0, 7,  10, 0, 10, 11,
                                          1, 5,  9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8,
                                          3, 9,  4, 3, 4,  2, 3, 2, 6, 3, 6,  8, 3, 8,  9,
                                          4, 9,  5, 2, 4,  11, 6, 2, 10, 8, 6, 7, 9, 8, 1};
    if (subdivisions > 9) {
        meshd_fail(run, MESHD_E_PARAM, "sphere: at most 9 subdivisions");
        return NULL;
    }
    size_t final_v = 10 * ((size_t)1 << (2 * subdivisions)) + 2;
    size_t final_f = 20 * ((size_t)1 << (2 * subdivisions));
    meshd_mesh *m = meshd_mesh_create(final_v, final_f, run);
    int32_t *tmp = meshd_malloc_array(final_f, 3 * sizeof(int32_t));
    size_t cap = 1;
    while (cap < 4 * final_v) cap <<= 1;
    int64_t *keys = meshd_malloc_array(cap, sizeof *keys);
    int32_t *vals = meshd_malloc_array(cap, sizeof *vals);
    if (!m || !tmp || !keys || !vals) {
        meshd_mesh_free(m);
        m = NULL;
        meshd_fail(run, MESHD_E_NOMEM, "sphere: out of memory");
        goto done;
    }
    double t = (1.0 + sqrt(5.0)) / 2.0;
    const double ico_v[36] = {-1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0, 0, -1, t, 0, 1, t,
                              0, -1, -t, 0, 1, -t, t, 0, -1, t, 0, 1, -t, 0, -1, -t, 0, 1};
    memcpy(m->positions, ico_v, sizeof ico_v);
    for (int v = 0; v < 12; v++) normalize_to(m->positions + 3 * v, radius);
    memcpy(m->faces, ico_faces, sizeof ico_faces);
    size_t nv = 12, nf = 20;
    for (unsigned s = 0; s < subdivisions; s++) {
        memset(keys, 0xff, cap * sizeof *keys);
        size_t out = 0;
        for (size_t f = 0; f < nf; f++) {
            int32_t a = m->faces[3 * f], b = m->faces[3 * f + 1], c = m->faces[3 * f + 2];
            int32_t ab = midpoint(m, keys, vals, cap - 1, &nv, a, b, radius);
            int32_t bc = midpoint(m, keys, vals, cap - 1, &nv, b, c, radius);
            int32_t ca = midpoint(m, keys, vals, cap - 1, &nv, c, a, radius);
            int32_t quad[12] = {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca};
            memcpy(tmp + 3 * out, quad, sizeof quad);
            out += 4;
        }
        nf = out;
        memcpy(m->faces, tmp, nf * 3 * sizeof(int32_t));
    }
done:
    meshd_free(tmp);
    meshd_free(keys);
    meshd_free(vals);
    return m;
}

/* Faces of an nu x nv grid of quads, vertex (i, j) at index j * stride + i mod wraps. */
static void grid_faces(meshd_mesh *m, unsigned nu, unsigned nv, bool wrap_u, bool wrap_v,
                       bool random_diagonals, uint64_t *rng)
{
    unsigned su = wrap_u ? nu : nu + 1;
    unsigned qu = nu, qv = wrap_v ? nv : nv - 1;
    size_t f = 0;
    for (unsigned j = 0; j < qv; j++)
        for (unsigned i = 0; i < qu; i++) {
            unsigned i1 = wrap_u ? (i + 1) % nu : i + 1;
            unsigned j1 = wrap_v ? (j + 1) % nv : j + 1;
            int32_t a = (int32_t)(j * su + i), b = (int32_t)(j * su + i1);
            int32_t c = (int32_t)(j1 * su + i1), d = (int32_t)(j1 * su + i);
            bool flip = random_diagonals && meshd_shape_random(rng) < 0.5;
            int32_t t[6] = {a, b, c, a, c, d};
            int32_t s[6] = {a, b, d, b, c, d};
            memcpy(m->faces + 3 * f, flip ? s : t, sizeof t);
            f += 2;
        }
}

meshd_mesh *meshd_shape_torus(double R, double r, unsigned nu, unsigned nv, double jitter,
                              bool random_diagonals, uint64_t seed, meshd_run *run)
{
    if (nu < 3 || nv < 3) {
        meshd_fail(run, MESHD_E_PARAM, "torus: at least a 3 x 3 grid");
        return NULL;
    }
    meshd_mesh *m = meshd_mesh_create((size_t)nu * nv, 2 * (size_t)nu * nv, run);
    if (!m) return NULL;
    uint64_t rng = seed;
    for (unsigned j = 0; j < nv; j++)
        for (unsigned i = 0; i < nu; i++) {
            double du = jitter * (meshd_shape_random(&rng) - 0.5);
            double dv = jitter * (meshd_shape_random(&rng) - 0.5);
            double u = 2 * M_PI * (i + du) / nu, v = 2 * M_PI * (j + dv) / nv;
            double *p = m->positions + 3 * ((size_t)j * nu + i);
            p[0] = (R + r * cos(v)) * cos(u);
            p[1] = (R + r * cos(v)) * sin(u);
            p[2] = r * sin(v);
        }
    grid_faces(m, nu, nv, true, true, random_diagonals, &rng);
    return m;
}

meshd_mesh *meshd_shape_cylinder(double r, double h, unsigned nu, unsigned nz, meshd_run *run)
{
    if (nu < 3 || nz < 1) {
        meshd_fail(run, MESHD_E_PARAM, "cylinder: at least 3 around and 1 along");
        return NULL;
    }
    meshd_mesh *m = meshd_mesh_create((size_t)nu * (nz + 1), 2 * (size_t)nu * nz, run);
    if (!m) return NULL;
    for (unsigned j = 0; j <= nz; j++)
        for (unsigned i = 0; i < nu; i++) {
            double u = 2 * M_PI * i / nu;
            double *p = m->positions + 3 * ((size_t)j * nu + i);
            p[0] = r * cos(u);
            p[1] = r * sin(u);
            p[2] = h * j / nz;
        }
    grid_faces(m, nu, nz + 1, true, false, false, NULL);
    return m;
}

meshd_mesh *meshd_shape_grid(unsigned n, meshd_run *run)
{
    if (n < 1) {
        meshd_fail(run, MESHD_E_PARAM, "grid: at least 1 x 1");
        return NULL;
    }
    meshd_mesh *m = meshd_mesh_create((size_t)(n + 1) * (n + 1), 2 * (size_t)n * n, run);
    if (!m) return NULL;
    for (unsigned j = 0; j <= n; j++)
        for (unsigned i = 0; i <= n; i++) {
            double *p = m->positions + 3 * ((size_t)j * (n + 1) + i);
            p[0] = (double)i / n;
            p[1] = (double)j / n;
            p[2] = 0;
        }
    grid_faces(m, n, n + 1, false, false, false, NULL);
    return m;
}
