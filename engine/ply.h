/* ply: binary little-endian PLY writer.
 *
 * Vertex properties: x y z (double), then every vertex field: a 3-dimensional "normal"
 * as nx ny nz, the others as float properties named <field> (dims 1) or <field>_0,
 * <field>_1, ... (dims > 1), so MeshLab-style tools read them as scalar quality/attributes.
 * Faces as `list uchar int vertex_indices`; when the mesh has per-corner texture
 * coordinates also `list uchar float texcoord` (u v per corner, MeshLab's wedge texcoords);
 * then every face field as float properties named the same way. Property names keep
 * [A-Za-z0-9_], other bytes become '_'. Output is little-endian on any host. */
#ifndef MESHD_PLY_H
#define MESHD_PLY_H

#include <stdio.h>

#include "mesh.h"
#include "run.h"

/* Write m as binary PLY. MESHD_E_IO when writing fails, MESHD_E_NOMEM when the 32 KiB
 * output buffer cannot be allocated, MESHD_E_CANCELED/TIMEOUT from run (output partial). */
meshd_status meshd_ply_write(FILE *f, const meshd_mesh *m, meshd_run *run);

#endif
