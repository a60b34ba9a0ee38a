/* parameterize_params: the parameters of the operation "parameterize" (parameterize.h
 * describes them), below both the operation and the disk solvers (flatten.h), so neither
 * depends on the other's header. */
#ifndef MESHD_PARAMETERIZE_PARAMS_H
#define MESHD_PARAMETERIZE_PARAMS_H

#include <stdbool.h>

typedef enum {
    MESHD_PARAM_TUTTE,
    MESHD_PARAM_SHAPE_PRESERVING,
    MESHD_PARAM_MEAN_VALUE,
    MESHD_PARAM_HARMONIC,
    MESHD_PARAM_LSCM,
    MESHD_PARAM_ABF
} meshd_param_method;
typedef enum { MESHD_BOUNDARY_CIRCLE, MESHD_BOUNDARY_SQUARE } meshd_param_boundary;
typedef enum { MESHD_CUT_AUTO, MESHD_CUT_NONE } meshd_param_cut;
typedef enum { MESHD_PINNING_FARTHEST, MESHD_PINNING_FREE } meshd_param_pinning;

typedef struct meshd_param_params {
    meshd_param_method method;
    meshd_param_boundary boundary;  /* fixed-boundary methods */
    meshd_param_cut cut;
    meshd_param_pinning pinning;    /* lscm, abf (its layout is LSCM's) */
    long pin_a, pin_b;              /* lscm, abf: input vertex indices, -1 = from pinning */
    bool repair_flips;              /* lscm, abf */
    long abf_max_steps;             /* abf: Newton steps at most */
    bool split_charts;              /* split a chart whose map folds or overlaps itself */
    double max_area_shrink;         /* split a chart shrinking a triangle more; 0 = no limit */
    double padding;                 /* between packed charts, a share of the atlas side */
} meshd_param_params;

#endif
