/* points: the vertices of a mesh as the writers whose attributes belong to vertices see
 * them (Draco, glTF): a vertex with several texture coordinates becomes one point per
 * distinct (vertex, texcoord) pair, so each point has one value of every attribute.
 *
 * Only the vertices faces use are points (Draco's coders cannot carry the others, and a
 * glTF vertex no triangle uses is never drawn). Points are ordered by (vertex, texcoord),
 * so the vertex order is kept. */
#ifndef MESHD_IO_POINTS_H
#define MESHD_IO_POINTS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "mesh.h"
#include "run.h"

typedef struct meshd_points {
    size_t count;
    uint32_t *vertex;       /* the vertex of each point; NULL: point p is vertex p */
    uint32_t *texcoord;     /* the texcoord of each point; NULL without per-corner texcoords */
    uint32_t *corner;       /* the point of each face corner; NULL: corner c is faces[c] */
} meshd_points;

/* The points of m. MESHD_E_INPUT for a corner's texcoord out of range, MESHD_E_NOMEM;
 * on failure p holds nothing to free. */
meshd_status meshd_points_make(const meshd_mesh *m, meshd_points *p, meshd_run *run)
    __attribute__((warn_unused_result));

void meshd_points_free(meshd_points *p);

static inline size_t meshd_points_vertex(const meshd_points *p, size_t i)
{
    return p->vertex ? p->vertex[i] : i;
}

static inline uint32_t meshd_points_corner(const meshd_points *p, const meshd_mesh *m, size_t c)
{
    return p->corner ? p->corner[c] : (uint32_t)m->faces[c];
}

#endif
