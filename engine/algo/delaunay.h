/* delaunay: constrained Delaunay triangulation of a planar point set inside one polygon.
 *
 * Method: incremental insertion in Morton (Z-order) order with a visibility walk and
 * Lawson flips (Lawson 1977; Guibas and Stolfi 1985), starting from a large enclosing
 * triangle; the constraint segments are then recovered by flipping the edges they cross
 * (Sloan 1993), and a final Lawson pass restores the constrained Delaunay property of every
 * unconstrained edge. The triangles outside the polygon are removed by a flood fill from
 * the enclosing triangle that does not cross constrained edges.
 * Predicates: orient2d and incircle are exact (Shewchuk 1997's static error filter, then
 * exact expansion arithmetic with FMA-based two-product when the filter cannot decide), so
 * the result is a valid triangulation whatever the input's degeneracies.
 * Why our own and not Qhull: Qhull computes unconstrained Delaunay triangulations only; the
 * seams of a remeshed closed surface must appear exactly as edges, which needs a constrained
 * triangulation, and the walk/flip structure below is what that needs anyway.
 * O(n log n) expected for well-spread points (sorting, short walks); memory about 60 bytes
 * per point. */
#ifndef MESHD_DELAUNAY_H
#define MESHD_DELAUNAY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "run.h"

/* Triangulate the points xy (2 per point, finite) inside the closed polygon given by the
 * constraint segments segs (2 point indices each; the segments must form the boundary of
 * one region, not crossing each other; a segment through another point is split there).
 * tris:      receives a new array (meshd_malloc) of 3 * *tri_count point indices, each
 *            triangle counter-clockwise.
 * Points that repeat an earlier point exactly are not inserted (the earlier one stands for
 * them, in segments too); points outside the polygon appear in no triangle.
 * Returns MESHD_OK, MESHD_E_INPUT (crossing segments), MESHD_E_NOMEM, MESHD_E_CANCELED,
 * MESHD_E_TIMEOUT; on failure *tris and *tri_count are untouched. Polls within the caller's
 * stage. */
meshd_status meshd_delaunay_constrained(const double *xy, size_t n, const int32_t *segs,
                                        size_t seg_count, int32_t **tris, size_t *tri_count,
                                        meshd_run *run) __attribute__((warn_unused_result));

/* The same triangulation kept, for moving the points (Lloyd): build it, then move every
 * point and get the new triangulation. A move that turns no triangle over is repaired by
 * Lawson flips (which reach the constrained Delaunay triangulation from any valid one),
 * in linear time; otherwise the points are triangulated afresh (*rebuilt true).
 * tris receives the inside triangles as meshd_delaunay_constrained gives them, each call.
 * xy of meshd_cdt_move holds the same n points. Errors as above; on failure of a move the
 * state may only be freed. */
typedef struct meshd_cdt meshd_cdt;
meshd_status meshd_cdt_build(const double *xy, size_t n, const int32_t *segs, size_t seg_count,
                             meshd_cdt **cdt, int32_t **tris, size_t *tri_count, meshd_run *run)
    __attribute__((warn_unused_result));
meshd_status meshd_cdt_move(meshd_cdt *cdt, const double *xy, int32_t **tris, size_t *tri_count,
                            bool *rebuilt, meshd_run *run) __attribute__((warn_unused_result));
/* NULL does nothing. */
void meshd_cdt_free(meshd_cdt *cdt);

/* Exact predicates, for tests: orient2d > 0 when a, b, c turn counter-clockwise; incircle
 * > 0 when d is inside the circle through the counter-clockwise a, b, c. */
double meshd_orient2d(const double *a, const double *b, const double *c);
double meshd_incircle(const double *a, const double *b, const double *c, const double *d);

#endif
