/* shapes: analytic surfaces, triangulated, for tests and benchmarks.
 *
 * All are consistently oriented with outward normals (counter-clockwise faces seen from
 * outside). Randomness (jitter, diagonals) comes from a fixed-seed generator, so a shape
 * is the same on every machine. */
#ifndef MESHD_SHAPES_H
#define MESHD_SHAPES_H

#include <stdbool.h>
#include <stdint.h>

#include "mesh.h"
#include "run.h"

/* Icosphere of the given radius: the icosahedron with each face split in four
 * `subdivisions` times, new vertices projected to the sphere (10 * 4^s + 2 vertices). */
meshd_mesh *meshd_shape_sphere(double radius, unsigned subdivisions, meshd_run *run);

/* Torus ((R + r cos v) cos u, (R + r cos v) sin u, r sin v) sampled on an nu x nv grid of
 * (u, v). jitter in [0, 0.4] moves each vertex by up to jitter/2 of a grid step in u and v
 * (staying on the surface); random_diagonals splits each quad along a random diagonal
 * instead of always the same one. seed selects the randomness. */
meshd_mesh *meshd_shape_torus(double R, double r, unsigned nu, unsigned nv, double jitter,
                              bool random_diagonals, uint64_t seed, meshd_run *run);

/* Open cylinder of radius r and height h around the z axis, nu around and nz along,
 * with two boundary loops (z = 0 and z = h). */
meshd_mesh *meshd_shape_cylinder(double r, double h, unsigned nu, unsigned nz, meshd_run *run);

/* Flat square [0,1]^2 in the z = 0 plane on an n x n grid of quads: a disk. */
meshd_mesh *meshd_shape_grid(unsigned n, meshd_run *run);

/* A deterministic pseudo-random generator (splitmix64) for tests: uniform in [0, 1). */
double meshd_shape_random(uint64_t *state);

#endif
