/* POST /v1/meshes, GET /v1/meshes/{id}, GET /v1/meshes/{id}/data, DELETE /v1/meshes/{id} */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "reply.h"
#include "router.h"
#include "routes.h"
#include "parse.h"
#include "store.h"

/* The format a Content-Type names: UNKNOWN means sniff; -1 means not a mesh type. */
static int media_format(const char *ct)
{
    if (!ct || !ct[0]) return MESHD_FORMAT_UNKNOWN;
    size_t n = strcspn(ct, "; ");
    static const struct { const char *type; int format; } types[] = {
        {"model/obj", MESHD_FORMAT_OBJ}, {"text/plain", MESHD_FORMAT_OBJ},
        {"application/x-tgif", MESHD_FORMAT_OBJ}, {"application/octet-stream", MESHD_FORMAT_UNKNOWN},
        /* curl --data-binary's default: sniff, so that the obvious command works */
        {"application/x-www-form-urlencoded", MESHD_FORMAT_UNKNOWN},
        {"application/x-ply", MESHD_FORMAT_PLY}, {"application/x-draco", MESHD_FORMAT_DRC},
    };
    for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
        if (strlen(types[i].type) == n && strncasecmp(ct, types[i].type, n) == 0) return types[i].format;
    return -1;
}

enum upload_state routes_upload(struct request *rq, struct stored **out, enum MHD_Result *ret)
{
    if (rq->parsing) { /* resumed by the parser */
        *ret = MHD_YES;
        if (!rq->parsed) return UPLOAD_PENDING;
        if (!rq->upload) {
            *ret = rq->upload_unreachable
                       ? routes_unreachable(rq)
                       : reply_run_error(rq, &rq->upload_error);
            return UPLOAD_FAILED;
        }
        *out = rq->upload;
        rq->upload = NULL;
        return UPLOAD_DONE;
    }
    const char *ct = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_TYPE);
    int format = media_format(ct);
    if (format < 0) {
        *ret = reply_problem(rq, PROBLEM_UNSUPPORTED_MEDIA_TYPE, NULL, 0,
                             "Content-Type '%.100s' is not a mesh type (model/obj, "
                             "application/x-ply, application/x-draco, application/octet-stream)", ct);
        return UPLOAD_FAILED;
    }
    if (format == MESHD_FORMAT_UNKNOWN) format = meshd_format_sniff(rq->body, rq->body_len);
    if (format != MESHD_FORMAT_UNKNOWN && !meshd_format_readable(format)) {
        *ret = reply_problem(rq, PROBLEM_UNSUPPORTED_MEDIA_TYPE, NULL, 0,
                             "%s uploads are not supported (OBJ, PLY and Draco are)", meshd_format_name(format));
        return UPLOAD_FAILED;
    }
    if (rq->body_len == 0) {
        *ret = reply_problem(rq, PROBLEM_INVALID_MESH, NULL, 0, "the request body is empty");
        return UPLOAD_FAILED;
    }
    rq->parsing = true;
    if (parsers_submit(rq->srv->parsers, rq, format)) {
        *ret = atomic_load(&rq->srv->draining)
                   ? reply_problem(rq, PROBLEM_SHUTTING_DOWN, NULL, 0, "the daemon is shutting down")
                   : reply_problem(rq, PROBLEM_OUT_OF_MEMORY, NULL, 0, "no memory to queue the upload");
        return UPLOAD_FAILED;
    }
    *ret = MHD_YES;
    return UPLOAD_PENDING;
}

enum MHD_Result routes_mesh_post(struct request *rq)
{
    enum MHD_Result ret = MHD_NO;
    struct stored *e = NULL;
    char replay[33];
    if (routes_idempotent(rq, &ret, replay)) return ret;
    if (routes_upload(rq, &e, &ret) != UPLOAD_DONE) return ret;
    char location[64];
    snprintf(location, sizeof location, "/v1/meshes/%s", e->id);
    reply_header(rq, MHD_HTTP_HEADER_LOCATION, location);
    cJSON *o = store_describe(e);
    store_release(rq->srv->store, e);
    return routes_reply_recorded(rq, MHD_HTTP_CREATED, o);
}

static enum MHD_Result not_found(struct request *rq)
{
    return routes_mesh_missing(rq, rq->id, NULL);
}

enum MHD_Result routes_mesh_get(struct request *rq)
{
    struct stored *e = store_get(rq->srv->store, rq->id, false);
    if (!e) return not_found(rq);
    cJSON *o = store_describe(e);
    store_release(rq->srv->store, e);
    return reply_json(rq, MHD_HTTP_OK, o);
}

struct write_query {
    meshd_write_options *o;
    meshd_run *run;
    int seen[4];
};

static enum MHD_Result each_write_option(void *cls, enum MHD_ValueKind kind, const char *key,
                                         const char *value)
{
    (void)kind;
    struct write_query *q = cls;
    if (q->run->status || strncmp(key, "draco_", 6) != 0) return MHD_YES;
    static const char *const names[] = {"draco_qp", "draco_cl", "draco_vertex_id", "draco_gltf"};
    for (int i = 0; i < 4; i++)
        if (strcmp(key, names[i]) == 0 && ++q->seen[i] > 1) {
            meshd_fail_param(q->run, MESHD_E_PARAM, key, "parameter %s is given twice", key);
            return MHD_YES;
        }
    if (meshd_write_options_set_text(q->o, key, value ? value : "", q->run) < 0)
        meshd_fail_param(q->run, MESHD_E_PARAM, key,
                         "unknown parameter %.40s (the Draco options are draco_qp, draco_cl, "
                         "draco_vertex_id, draco_gltf)", key);
    return MHD_YES;
}

meshd_status routes_write_options(struct request *rq, meshd_write_options *o, meshd_run *run)
{
    meshd_write_options_init(o);
    struct write_query q = {o, run, {0}};
    MHD_get_connection_values(rq->conn, MHD_GET_ARGUMENT_KIND, each_write_option, &q);
    return run->status;
}

meshd_format routes_output_format(struct request *rq, meshd_format fallback, enum MHD_Result *ret)
{
    const char *name = NULL;
    size_t len = 0;
    if (MHD_lookup_connection_value_n(rq->conn, MHD_GET_ARGUMENT_KIND, "format", 6, &name, &len) != MHD_YES)
        name = NULL;
    meshd_format f = name ? meshd_format_from_name(name) : fallback;
    if (name && strlen(name) != len) f = MESHD_FORMAT_UNKNOWN; /* "drc%00": not a name */
    if (!meshd_format_writable(f)) {
        if (!name) return MESHD_FORMAT_OBJ;
        *ret = reply_problem(rq, PROBLEM_INVALID_PARAMETER, "format", 0,
                             "format '%.32s' is not one of obj, ply, drc, json, gltf, glb", name);
        return MESHD_FORMAT_UNKNOWN;
    }
    return f;
}

enum MHD_Result routes_reply_mesh(struct request *rq, const struct stored *e,
                                  meshd_format format, const meshd_stats *stats)
{
    char *data = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&data, &len);
    if (!f) return reply_problem(rq, PROBLEM_OUT_OF_MEMORY, NULL, 0, "no memory to write the mesh");
    meshd_run run;
    meshd_run_init(&run);
    meshd_write_options wopts;
    if (routes_write_options(rq, &wopts, &run)) {
        fclose(f);
        free(data);
        return reply_run_error(rq, &run);
    }
    meshd_status st = meshd_io_write_opts(f, format, e->mesh, stats, &wopts, &run);
    if (fclose(f) && st == MESHD_OK) st = MESHD_E_NOMEM;
    if (st) {
        free(data);
        /* MESHD_E_INPUT: a mesh this format cannot hold (a Draco field of 300 components) */
        enum problem_type type = st == MESHD_E_NOMEM   ? PROBLEM_OUT_OF_MEMORY
                                 : st == MESHD_E_INPUT ? PROBLEM_UNPROCESSABLE_MESH
                                                       : PROBLEM_INTERNAL;
        return reply_problem(rq, type, NULL, 0, "writing the mesh failed: %s", run.message);
    }
    return reply_bytes(rq, MHD_HTTP_OK, meshd_format_media_type(format), data, len);
}

enum MHD_Result routes_mesh_data(struct request *rq)
{
    enum MHD_Result ret = MHD_NO;
    struct stored *e = store_get(rq->srv->store, rq->id, false);
    if (!e) return not_found(rq);
    meshd_format format = routes_output_format(rq, e->format, &ret);
    if (format == MESHD_FORMAT_UNKNOWN) {
        store_release(rq->srv->store, e);
        return ret;
    }
    meshd_run run;
    meshd_run_init(&run);
    meshd_write_options wopts;
    if (routes_write_options(rq, &wopts, &run)) {
        store_release(rq->srv->store, e);
        return reply_run_error(rq, &run);
    }
    char etag[96];
    const bool gltf = format == MESHD_FORMAT_GLTF || format == MESHD_FORMAT_GLB;
    if (format == MESHD_FORMAT_DRC) /* the bytes depend on the Draco options */
        snprintf(etag, sizeof etag, "\"%s-drc-q%d-c%d-v%d\"", e->id, wopts.draco.quantization_bits,
                 wopts.draco.compression_level, wopts.draco.vertex_id);
    else if (gltf && wopts.draco_gltf)
        snprintf(etag, sizeof etag, "\"%s-%s-draco-q%d-c%d\"", e->id, meshd_format_name(format),
                 wopts.draco.quantization_bits, wopts.draco.compression_level);
    else
        snprintf(etag, sizeof etag, "\"%s-%s\"", e->id, meshd_format_name(format));
    reply_header(rq, MHD_HTTP_HEADER_ETAG, etag);
    reply_header(rq, MHD_HTTP_HEADER_CACHE_CONTROL, "private, max-age=31536000, immutable");
    const char *inm = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_IF_NONE_MATCH);
    if (inm && strcmp(inm, etag) == 0) {
        store_release(rq->srv->store, e);
        return reply_empty(rq, MHD_HTTP_NOT_MODIFIED);
    }
    ret = routes_reply_mesh(rq, e, format, NULL);
    store_release(rq->srv->store, e);
    return ret;
}

enum MHD_Result routes_mesh_delete(struct request *rq)
{
    int r = store_delete(rq->srv->store, rq->id);
    if (r == -2) return routes_unreachable(rq);
    if (r) return not_found(rq);
    return reply_empty(rq, MHD_HTTP_NO_CONTENT);
}
