/* Robust fits and clustering for the map learning: the C port of auvnav/fitting.py (thesis
 * Ch. VI.C; the equations in auvnav/mapping.py), operation for operation, with the few numpy
 * reductions the learning uses (numpy's pairwise sum, np.sort's NaN-last order).
 *
 * Included by navigator.c after pymath.c and environment.c (it uses py_hypot). Every function is
 * static. The fits return an AN_FIT_* status:
 *   AN_FIT_OK     a result (the Python function returned a value)
 *   AN_FIT_NONE   the Python function returned None
 *   AN_FIT_RAISE  the Python function raises (ZeroDivisionError, OverflowError of float **,
 *                 IndexError of _components on a non-finite point, MemoryError): the caller fails
 *                 the step as the Python FMU does
 * Python's sum() of floats is CPython 3.11's (plain accumulation from 0.0), sorted() is a stable
 * sort (CPython's binary insertion sort where a NaN makes the order algorithm-dependent).
 */
#ifndef AN_FITTING_H
#define AN_FITTING_H

#define AN_FIT_OK 1
#define AN_FIT_NONE 0
#define AN_FIT_RAISE (-1)

/* fitting.HUBER, fitting.STEP_TOL */
#define AN_HUBER 1.345
#define AN_STEP_TOL 1e-4

/* fit_circle's result: (cx, cy, |r|, scale, cov 3x3) */
typedef struct {
    double cx, cy, r, scale;
    double cov[3][3];
} an_circle_fit;

/* fit_segment's result: (x1, y1, x2, y2, scale, sigma) */
typedef struct {
    double x1, y1, x2, y2, scale, sigma;
} an_segment_fit;

/* _median(v) of the n values (sorted() then the middle one or the two middle ones' sum halved);
 * v is sorted in place. n >= 1. */
static double an_median(double *v, int n);
/* _robust_scale(e): 1.4826 x the median absolute deviation; e is left unchanged. AN_FIT_RAISE
 * only when memory runs out. */
static int an_robust_scale(const double *e, int n, double *out);
/* _sym2_eig(sxx, sxy, syy): the largest eigenvalue, its unit eigenvector (vx, vy) */
static double an_sym2_eig(double sxx, double sxy, double syy, double *vx, double *vy);
/* fit_circle(x, y, start, iterations, sigma, radius_prior): start (3 values: cx, cy, r), sigma
 * (n values) and radius_prior (r0, s0) may be NULL (None) */
static int an_fit_circle(const double *x, const double *y, int n, const double *start, int iterations,
                         const double *sigma, const double *radius_prior, an_circle_fit *out);
/* fit_segment(x, y, noise): noise (n values) may be NULL */
static int an_fit_segment(const double *x, const double *y, int n, const double *noise, an_segment_fit *out);
/* _circular_spread(angles): the smallest arc (rad) that holds every angle */
static int an_circular_spread(const double *angles, int n, double *out);
/* _sightings(pings, scan_pings): pings[k * stride], k < n */
static int an_sightings(const double *pings, int stride, int n, long scan_pings, int *out);
/* _components(x, y, link): labels[k] of the points (x[k * stride], y[k * stride]), numbered as
 * np.unique(return_inverse=True) numbers them; *count the number of clusters */
static int an_components(const double *x, const double *y, int stride, int n, double link, int *labels, int *count);

/* numpy's float64 reductions: np.add.reduce (pairwise summation) and mean over a[k * stride] */
static double an_np_sum(const double *a, long n, long stride);
static double an_np_mean(const double *a, long n, long stride);

#endif
