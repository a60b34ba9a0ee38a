/* quality: measures of a triangle mesh and of its distance to another, for the stats of
 * the operations that change the triangles (remesh) and for tests. */
#ifndef MESHD_QUALITY_H
#define MESHD_QUALITY_H

#include <stddef.h>

#include "mesh.h"
#include "run.h"

/* Triangle quality of m: the smallest angle (degrees), the share of triangles with an
 * angle under 30 degrees, the share of all angles under 30 degrees, and the triangles whose
 * area is 0 up to rounding. */
typedef struct meshd_tri_quality {
    double min_angle_deg, tris_below_30, angles_below_30;
    size_t degenerate;
} meshd_tri_quality;
void meshd_quality_triangles(const meshd_mesh *m, meshd_tri_quality *q);

/* One-sided distances from the vertices and face centroids of a to the surface b: the
 * maximum and the mean. MESHD_E_NOMEM, MESHD_E_CANCELED, MESHD_E_TIMEOUT. */
meshd_status meshd_quality_distance(const meshd_mesh *a, const meshd_mesh *b, double *max_d,
                                    double *mean_d, meshd_run *run) __attribute__((warn_unused_result));

#endif
