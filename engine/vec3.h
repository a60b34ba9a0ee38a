/* vec3: the few 3-vector operations the geometry code shares (double[3] arrays). */
#ifndef MESHD_VEC3_H
#define MESHD_VEC3_H

#include <math.h>

static inline void meshd_sub3(double *r, const double *a, const double *b)
{
    r[0] = a[0] - b[0];
    r[1] = a[1] - b[1];
    r[2] = a[2] - b[2];
}

static inline double meshd_dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void meshd_cross3(double *r, const double *a, const double *b)
{
    r[0] = a[1] * b[2] - a[2] * b[1];
    r[1] = a[2] * b[0] - a[0] * b[2];
    r[2] = a[0] * b[1] - a[1] * b[0];
}

static inline double meshd_dist3(const double *a, const double *b)
{
    double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return sqrt(meshd_dot3(d, d));
}

/* Scale a to unit length; -1 (a unchanged) when its length is 0 or not finite. */
static inline int meshd_normalize3(double *a)
{
    double n = sqrt(meshd_dot3(a, a));
    if (!(n > 0) || !isfinite(n)) return -1;
    a[0] /= n, a[1] /= n, a[2] /= n;
    return 0;
}

#endif
