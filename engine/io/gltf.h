/* gltf: glTF 2.0 output, as one .gltf JSON file (its buffer a base64 data: URI) or one
 * binary .glb, for the web frontends that load glTF first (three.js GLTFLoader, Babylon,
 * model-viewer, Cesium).
 *
 * One scene, one node, one mesh, one triangle primitive:
 *   indices     UNSIGNED_INT, 3 per face
 *   POSITION    float VEC3 (with its min/max, as the spec requires)
 *   NORMAL      float VEC3 from the `normal` field, normalized (when every normal has a
 *               length; else the field is a custom attribute like the others)
 *   TEXCOORD_0  float VEC2 from the per-corner texture coordinates (vertices are split
 *               where one has several), else from the `uv` field; v is flipped (1 - v):
 *               glTF's origin is the image's top left, OBJ's its bottom left
 *   _NAME       every other vertex field as a custom attribute (the spec's leading
 *               underscore; the name upper-cased, bytes outside [A-Z0-9_] as '_'), float
 *               SCALAR/VEC2/VEC3/VEC4 by its dims (more dims: one SCALAR per component,
 *               _NAME_0, _NAME_1, ...)
 * The mesh's extras list the fields: {"fields": [{"name", "attribute" (or "attributes"),
 * "dims", "min", "max", "nonfinite"}]}; a value that is not finite in float32 (NaN, inf,
 * beyond 3.4e38), which glTF accessors may not hold, is written as 0 and counted in
 * "nonfinite". Face fields are not carried (glTF attributes belong to vertices), nor the
 * vertices no face uses.
 *
 * With Draco options, the primitive is KHR_draco_mesh_compression (required by the file):
 * its attributes and indices coded by libdraco at draco_qp/draco_cl (meshd_draco_encode_points),
 * the accessors without buffer views declaring the decoded counts and ranges. */
#ifndef MESHD_IO_GLTF_H
#define MESHD_IO_GLTF_H

#include <stdbool.h>
#include <stdio.h>

#include "io/draco.h"
#include "mesh.h"
#include "run.h"

/* Write m as glTF 2.0: binary (GLB) when binary, else JSON with an embedded buffer; the
 * primitive Draco-compressed with those options when draco is not NULL.
 * Returns MESHD_OK; MESHD_E_IO when writing fails, MESHD_E_INPUT for a mesh glTF cannot
 * hold (no faces, a GLB over 4 GiB), MESHD_E_PARAM for Draco options out of range,
 * MESHD_E_NOMEM, MESHD_E_CANCELED/TIMEOUT from run. */
meshd_status meshd_gltf_write(FILE *f, const meshd_mesh *m, bool binary, const meshd_draco_options *draco,
                              meshd_run *run)
    __attribute__((warn_unused_result));

#endif
