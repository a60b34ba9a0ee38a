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

/* Area of the triangle a, b, c. */
static inline double meshd_triangle_area(const double *a, const double *b, const double *c)
{
    double u[3], v[3], w[3];
    meshd_sub3(u, b, a);
    meshd_sub3(v, c, a);
    meshd_cross3(w, u, v);
    return 0.5 * sqrt(meshd_dot3(w, w));
}

/* sin of the triangle's smallest angle (it is at most 60 degrees, so this orders triangles
 * as the smallest angle does): |cross| over the product of the two longest sides; 0 for a
 * degenerate one. */
static inline double meshd_sin_min_angle(const double *a, const double *b, const double *c)
{
    double u[3], v[3], w[3], x[3];
    meshd_sub3(u, b, a), meshd_sub3(v, c, a), meshd_sub3(w, c, b);
    double l0 = meshd_dot3(u, u), l1 = meshd_dot3(v, v), l2 = meshd_dot3(w, w);
    double lo = fmin(l0, fmin(l1, l2));
    double prod = lo == l0 ? l1 * l2 : lo == l1 ? l0 * l2 : l0 * l1;
    meshd_cross3(x, u, v);
    return prod > 0 ? sqrt(meshd_dot3(x, x)) / sqrt(prod) : 0;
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
