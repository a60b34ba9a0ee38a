/* smooth_params: the parameters of the operation "smooth" and the state its dispatcher
 * (smooth.c) hands each method (smooth_explicit, smooth_implicit, smooth_lmo): the types
 * both sides share, below both, so the methods do not depend on the dispatcher. */
#ifndef MESHD_SMOOTH_PARAMS_H
#define MESHD_SMOOTH_PARAMS_H

#include <stdbool.h>

#include "mesh.h"
#include "solve/laplacian.h"
#include "stats.h"

typedef enum { MESHD_SMOOTH_LAPLACIAN, MESHD_SMOOTH_TAUBIN, MESHD_SMOOTH_IMPLICIT, MESHD_SMOOTH_LMO } meshd_smooth_method;
typedef enum { MESHD_LMO_SMOOTH, MESHD_LMO_SHAPE } meshd_lmo_mode;
typedef enum { MESHD_POSITION_CONSTANT, MESHD_POSITION_CURVATURE } meshd_position_weighting;

typedef struct meshd_smooth_params {
    meshd_smooth_method method;
    meshd_laplacian_weights weights;
    unsigned iterations;
    bool fix_boundary;
    double lambda;            /* laplacian, taubin */
    double mu;                /* taubin; 0 = from pass_band */
    double pass_band;         /* taubin */
    double time_step;         /* implicit, in units of the mean edge length squared */
    bool preserve_volume;     /* implicit (closed meshes) */
    meshd_lmo_mode lmo_mode;  /* lmo */
    double smoothness_weight; /* lmo: W_L */
    double position_weight;   /* lmo: W_P */
    meshd_position_weighting position_weighting; /* lmo */
} meshd_smooth_params;

/* What a method gets from the dispatcher: the positions to update in place (3 per vertex,
 * interleaved), which vertices are fixed (NULL: none), and the stats to add its own
 * entries to. Each method (smooth_explicit.h, smooth_implicit.h, smooth_lmo.h) takes
 * this state and parameters already checked against the table. */
typedef struct meshd_smooth_state {
    const meshd_mesh *mesh;   /* the input (connectivity and original positions) */
    double *x;                /* current positions, 3 * vertex_count, updated in place */
    const bool *fixed;        /* vertex_count, or NULL */
    const meshd_adjacency *adj; /* the input's (NULL: implicit and lmo build their own) */
    meshd_stats *stats;       /* may be NULL */
    double mean_edge;         /* of the input */
    double solver_time;       /* seconds in CHOLMOD (analyze + factorize + solve), summed */
    unsigned iterations_run;
} meshd_smooth_state;

#endif
