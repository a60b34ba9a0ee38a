/* abf: the angles of a disk's flattening by ABF++ (Sheffer, Levy, Mogilnitsky and
 * Bogomyakov 2005, "ABF++: fast and robust angle based flattening", ACM TOG 24(2)).
 *
 * Unknowns: the 3F corner angles alpha. Targets beta: the 3D angles, scaled at each interior
 * vertex to sum to 2 pi (boundary vertices keep theirs), clamped to [1 degree, 179 degrees].
 * Minimized: the relative angle error  E = sum_c (alpha_c - beta_c)^2 / beta_c^2  under
 *   - triangle:  alpha sums to pi in each face (F constraints);
 *   - vertex:    alpha sums to 2 pi around each interior vertex;
 *   - wheel:     sum log sin alpha(next) - sum log sin alpha(prev) = 0 around each interior
 *                vertex (the sine law: the spokes' lengths close up), next/prev the corners
 *                after and before the vertex in each face.
 * By Newton steps on the Lagrangian with the energy's diagonal Hessian (the paper's
 * approximation), each solved through the paper's reduction: the triangle block is
 * diagonal and eliminated, then the vertex and wheel multipliers solve one sparse SPD
 * system of 2 x interior vertices (the mesh's adjacency in 2 x 2 blocks, CHOLMOD: the
 * pattern analyzed once; the factor reused while a step divides the residual by 4). A step
 * is halved while it takes an angle out of (0, pi) or grows the residual more than 4 times
 * (slivers made the full steps diverge on beast). Converged: the KKT residual under 1e-9
 * rad, or under 1e-6 when the steps run out.
 *
 * The angles are what LSCM then lays out (flatten.c: the cotan weights of these angles
 * instead of the 3D ones, the paper's reconstruction). */
#ifndef MESHD_ABF_H
#define MESHD_ABF_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "halfedge.h"
#include "mesh.h"
#include "run.h"

typedef struct meshd_abf_report {
    size_t iterations;    /* Newton steps taken */
    size_t factorizations; /* of the reduced matrix: the other steps reuse the last factor */
    double residual;      /* the KKT residual's max norm at the end (angles in radians) */
    double energy;        /* E at the end */
    bool converged;       /* residual under 1e-9 within the step limit, or under 1e-6 at it */
    size_t damped;        /* steps shortened (halved until the angles stay in (0, pi) and the
                             residual grows at most 4 times) */
    double t_factorize;   /* seconds in CHOLMOD (analysis and factorizations) */
} meshd_abf_report;

/* The ABF++ angles of the disk m: alpha (3 per face, corner k of face f at 3 f + k).
 * pre: m connected, manifold, consistently oriented, one boundary loop (boundary[v] true
 *      for its vertices), at least one face; adj its adjacency; cstart/corner its vertex
 *      corners (halfedge.h). max_steps >= 1.
 * A disk without interior vertices needs no step (the targets are the answer). Not
 * converging is not an error: the report says so and alpha holds the last step (the
 * caller decides). Returns MESHD_OK; MESHD_E_SOLVER (the reduced system is not positive
 * definite: constraints dependent on a degenerate mesh), MESHD_E_NOMEM, MESHD_E_CANCELED,
 * MESHD_E_TIMEOUT. */
meshd_status meshd_abf_angles(const meshd_mesh *m, const meshd_adjacency *adj, const uint32_t *cstart,
                              const uint32_t *corner, const bool *boundary, size_t max_steps,
                              double *alpha, meshd_abf_report *rep, meshd_run *run)
    __attribute__((warn_unused_result));

#endif
