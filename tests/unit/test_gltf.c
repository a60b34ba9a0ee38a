/* Tests of engine/io/gltf: the GLB container (header, chunk lengths and alignment, the
 * buffer's size from the attributes written), the .gltf's base64 data: URI, the attribute
 * plan (NORMAL, TEXCOORD_0 from the uv field, custom _NAME attributes), and the failures:
 * no faces, a write error, allocation failures. The files' validity by the Khronos
 * validator and three.js's loading are clients/web/test/gltf.test.mjs. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "testutil.h"

#include "alloc.h"
#include "io/draco.h"
#include "io/gltf.h"
#include "io/io.h"
#include "mesh.h"
#include "shapes.h"

static meshd_mesh *sphere_with_fields(void)
{
    meshd_mesh *m = meshd_shape_sphere(1.0, 1, NULL);
    assert_non_null(m);
    double *n = meshd_mesh_add_field(m, false, "normal", 3, NULL);
    double *uv = meshd_mesh_add_field(m, false, "uv", 2, NULL);
    double *h = meshd_mesh_add_field(m, false, "mean curvature", 1, NULL);
    for (size_t v = 0; v < m->vertex_count; v++) {
        for (int k = 0; k < 3; k++) n[3 * v + k] = 2 * m->positions[3 * v + k]; /* not unit: normalized */
        uv[2 * v] = m->positions[3 * v];
        uv[2 * v + 1] = m->positions[3 * v + 1];
        h[v] = (double)v;
    }
    return m;
}

static char *write_gltf_draco(const meshd_mesh *m, bool binary, const meshd_draco_options *draco, size_t *len)
{
    char *buf = NULL;
    FILE *f = open_memstream(&buf, len);
    assert_non_null(f);
    meshd_run run;
    meshd_run_init(&run);
    meshd_status st = meshd_gltf_write(f, m, binary, draco, &run);
    fclose(f);
    if (st) fail_msg("gltf write: %s", run.message);
    return buf;
}

static char *write_gltf(const meshd_mesh *m, bool binary, size_t *len)
{
    return write_gltf_draco(m, binary, NULL, len);
}

static uint32_t u32(const char *p)
{
    const unsigned char *b = (const unsigned char *)p;
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

static void test_glb_container_and_attributes(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields();
    size_t len;
    char *glb = write_gltf(m, true, &len);
    assert_int_equal(u32(glb), 0x46546C67);
    assert_int_equal(u32(glb + 4), 2);
    assert_int_equal(u32(glb + 8), len);
    uint32_t jlen = u32(glb + 12);
    assert_int_equal(u32(glb + 16), 0x4E4F534A);
    assert_int_equal(jlen % 4, 0);
    char *json = strndup(glb + 20, jlen);
    assert_non_null(strstr(json, "\"attributes\":{\"POSITION\":1,\"NORMAL\":2,\"TEXCOORD_0\":3,\"_MEAN_CURVATURE\":4}"));
    assert_non_null(strstr(json, "{\"name\":\"mean curvature\",\"dims\":1,\"attributes\":[\"_MEAN_CURVATURE\"]"));
    const char *bin = glb + 20 + jlen;
    size_t nv = m->vertex_count, nf = m->face_count, want = 12 * nf + 4 * nv * (3 + 3 + 2 + 1);
    assert_int_equal(u32(bin), (want + 3) / 4 * 4);
    assert_int_equal(u32(bin + 4), 0x004E4942);
    assert_int_equal(20 + jlen + 8 + u32(bin), len);
    /* the first index, the first normal normalized, the first uv with v flipped */
    const char *data = bin + 8;
    assert_int_equal(u32(data), (uint32_t)m->faces[0]);
    float n0[3], t0[2];
    memcpy(n0, data + 12 * nf + 12 * nv, sizeof n0);
    double l = sqrt(n0[0] * n0[0] + n0[1] * n0[1] + n0[2] * n0[2]);
    assert_true(fabs(l - 1) < 1e-6);
    memcpy(t0, data + 12 * nf + 24 * nv, sizeof t0);
    assert_true(t0[0] == (float)m->positions[0] && t0[1] == (float)(1 - m->positions[1]));
    free(json);
    free(glb);
    meshd_mesh_free(m);
}

static void test_gltf_embeds_the_buffer_as_base64(void **state)
{
    (void)state;
    meshd_mesh *m = sphere_with_fields();
    size_t len, blen;
    char *text = write_gltf(m, false, &len);
    char *glb = write_gltf(m, true, &blen);
    const char *uri = strstr(text, "\"uri\":\"data:application/octet-stream;base64,");
    assert_non_null(uri);
    const char *b64 = strchr(uri + 6, ',') + 1;
    size_t total = u32(glb + 20 + u32(glb + 12)); /* the GLB's BIN chunk: 4-byte values, no padding */
    size_t nb64 = strcspn(b64, "\"");
    assert_int_equal(nb64, 4 * ((total + 2) / 3));
    assert_non_null(strstr(text, "\"buffers\":[{\"byteLength\":"));
    assert_string_equal(b64 + nb64, "\"}]}\n");
    free(text);
    free(glb);
    meshd_mesh_free(m);
}

/* The count of accessor i in the JSON. */
static size_t accessor_count(const char *json, int i)
{
    const char *p = strstr(json, "\"accessors\":[");
    for (int k = 0; p && k <= i; k++) p = strstr(p + 1, "\"count\":");
    assert_non_null(p);
    return (size_t)strtoul(p + 8, NULL, 10);
}

static void test_draco_primitive_decodes_to_the_mesh(void **state)
{
    /* KHR_draco_mesh_compression: the bufferView is a Draco mesh whose attribute i is the
     * primitive's i-th; decoded, every point is a vertex of the input (its mean curvature
     * here is its index, an integer field and so exact) within the quantization step */
    (void)state;
    meshd_mesh *m = sphere_with_fields();
    meshd_draco_options o;
    meshd_draco_options_init(&o);
    size_t len;
    char *glb = write_gltf_draco(m, true, &o, &len);
    assert_int_equal(u32(glb + 8), len);
    uint32_t jlen = u32(glb + 12);
    char *json = strndup(glb + 20, jlen);
    assert_non_null(strstr(json, "\"extensionsRequired\":[\"KHR_draco_mesh_compression\"]"));
    assert_non_null(strstr(json, "\"KHR_draco_mesh_compression\":{\"bufferView\":0,\"attributes\":"
                                 "{\"POSITION\":0,\"NORMAL\":1,\"TEXCOORD_0\":2,\"_MEAN_CURVATURE\":3}}"));
    assert_null(strstr(json, "\"target\"")); /* one view, the Draco bytes */
    const char *bin = glb + 20 + jlen;
    const size_t size = u32(bin);
    assert_true(size < 12 * m->face_count); /* smaller than the indices alone, uncompressed */

    meshd_mesh *d = NULL;
    meshd_run run;
    meshd_run_init(&run);
    if (meshd_draco_read_points(bin + 8, size, &d, &run)) fail_msg("decode: %s", run.message);
    assert_int_equal(accessor_count(json, 0), 3 * d->face_count);
    assert_int_equal(accessor_count(json, 1), d->vertex_count);
    assert_int_equal(d->face_count, m->face_count);
    const meshd_field *h = meshd_mesh_field(d, false, "generic_3"), *n = meshd_mesh_field(d, false, "normal");
    assert_non_null(h);
    assert_non_null(n);
    const double step = 2.0 / ((1 << MESHD_DRACO_QP_DEFAULT) - 1); /* the sphere spans [-1, 1] */
    for (size_t p = 0; p < d->vertex_count; p++) {
        const size_t v = (size_t)h->data[p];
        assert_true(v < m->vertex_count && h->data[p] == (double)v);
        for (int k = 0; k < 3; k++) {
            assert_true(fabs(d->positions[3 * p + k] - m->positions[3 * v + k]) <= step);
            assert_true(fabs(n->data[3 * p + k] - m->positions[3 * v + k]) < 1e-2); /* unit sphere */
        }
    }
    meshd_mesh_free(d);
    free(json);
    free(glb);
    meshd_mesh_free(m);
}

static void test_draco_primitive_with_many_attributes(void **state)
{
    /* glTF splits a field of more than 4 components into one attribute each: 200 of them,
     * past what Draco's edgebreaker carries, still decode (the sequential coder) */
    (void)state;
    meshd_mesh *m = sphere_with_fields();
    double *w = meshd_mesh_add_field(m, false, "wide", 200, NULL);
    for (size_t i = 0; i < 200 * m->vertex_count; i++) w[i] = (double)(i % 997);
    meshd_draco_options o;
    meshd_draco_options_init(&o);
    size_t len;
    char *glb = write_gltf_draco(m, true, &o, &len);
    const char *bin = glb + 20 + u32(glb + 12);
    meshd_mesh *d = NULL;
    meshd_run run;
    meshd_run_init(&run);
    if (meshd_draco_read_points(bin + 8, u32(bin), &d, &run)) fail_msg("decode: %s", run.message);
    assert_int_equal(d->vertex_fields.count, 1 + 1 + 200); /* normal, mean curvature, wide */
    meshd_mesh_free(d);
    free(glb);
    meshd_mesh_free(m);
}

static void test_failures_say_what(void **state)
{
    (void)state;
    meshd_mesh *m = meshd_mesh_create(3, 0, NULL);
    meshd_run run;
    meshd_run_init(&run);
    FILE *f = fopen("/dev/null", "wb");
    assert_int_equal(meshd_gltf_write(f, m, true, NULL, &run), MESHD_E_INPUT);
    assert_non_null(strstr(run.message, "no faces"));
    fclose(f);
    meshd_mesh_free(m);
    m = sphere_with_fields();
    f = fopen("/dev/full", "wb");
    if (f) {
        meshd_run_init(&run);
        assert_int_equal(meshd_gltf_write(f, m, true, NULL, &run), MESHD_E_IO);
        assert_non_null(strstr(run.message, "writing glTF failed"));
        fclose(f);
    }
    meshd_draco_options o;
    meshd_draco_options_init(&o);
    for (int draco = 0; draco < 2; draco++)
        for (long n = 0;; n++) {
            f = fopen("/dev/null", "wb");
            meshd_run_init(&run);
            meshd_alloc_fail_at(n);
            meshd_status st = meshd_gltf_write(f, m, n % 2, draco ? &o : NULL, &run);
            meshd_alloc_fail_at(-1);
            fclose(f);
            if (st == MESHD_OK) break;
            assert_int_equal(st, MESHD_E_NOMEM);
            assert_true(n < 100);
        }
    o.quantization_bits = 31; /* out of range */
    meshd_run_init(&run);
    f = fopen("/dev/null", "wb");
    assert_int_equal(meshd_gltf_write(f, m, true, &o, &run), MESHD_E_PARAM);
    assert_string_equal(run.param, "draco_qp");
    fclose(f);
    meshd_mesh_free(m);
}

static void test_io_knows_gltf_and_glb(void **state)
{
    (void)state;
    assert_int_equal(meshd_format_from_name("glb"), MESHD_FORMAT_GLB);
    assert_int_equal(meshd_format_from_path("out.GLTF"), MESHD_FORMAT_GLTF);
    assert_string_equal(meshd_format_media_type(MESHD_FORMAT_GLB), "model/gltf-binary");
    assert_true(meshd_format_writable(MESHD_FORMAT_GLTF) && !meshd_format_readable(MESHD_FORMAT_GLB));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_glb_container_and_attributes),
        cmocka_unit_test(test_gltf_embeds_the_buffer_as_base64),
        cmocka_unit_test(test_draco_primitive_decodes_to_the_mesh),
        cmocka_unit_test(test_draco_primitive_with_many_attributes),
        cmocka_unit_test(test_failures_say_what),
        cmocka_unit_test(test_io_knows_gltf_and_glb),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
