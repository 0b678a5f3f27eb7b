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
 * What of Python and numpy they compute with: learn_pyops.h.
 * Scratch memory is malloc'd per call (at most a few arrays of n doubles: n <= the learner's
 * buffer, 4096) and freed before the return; out of memory is AN_FIT_RAISE (MemoryError).
 */
#ifndef AN_FITTING_H
#define AN_FITTING_H

#include "learn_pyops.h"     /* sorted(), _median, max/min, **, numpy's sums and sort; AN_FIT_* */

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

/* _robust_scale(e): 1.4826 x the median absolute deviation; e is left unchanged. AN_FIT_RAISE
 * only when memory runs out. */
AN_MAYBE_UNUSED static int an_robust_scale(const double *e, int n, double *out);
/* _sym2_eig(sxx, sxy, syy): the largest eigenvalue, its unit eigenvector (vx, vy) */
AN_MAYBE_UNUSED static double an_sym2_eig(double sxx, double sxy, double syy, double *vx, double *vy);
/* fit_circle(x, y, start, iterations, sigma, radius_prior): start (3 values: cx, cy, r), sigma
 * (n values) and radius_prior (r0, s0) may be NULL (None) */
AN_MAYBE_UNUSED static int an_fit_circle(const double *x, const double *y, int n, const double *start, int iterations,
                         const double *sigma, const double *radius_prior, an_circle_fit *out);
/* fit_segment(x, y, noise): noise (n values) may be NULL */
AN_MAYBE_UNUSED static int an_fit_segment(const double *x, const double *y, int n, const double *noise, an_segment_fit *out);
/* _circular_spread(angles): the smallest arc (rad) that holds every angle */
AN_MAYBE_UNUSED static int an_circular_spread(const double *angles, int n, double *out);
/* _sightings(pings, scan_pings): pings[k * stride], k < n */
AN_MAYBE_UNUSED static int an_sightings(const double *pings, int stride, int n, long scan_pings, int *out);
/* _components(x, y, link): labels[k] of the points (x[k * stride], y[k * stride]), numbered as
 * np.unique(return_inverse=True) numbers them; *count the number of clusters */
AN_MAYBE_UNUSED static int an_components(const double *x, const double *y, int stride, int n, double link, int *labels, int *count);

/* _robust_scale with a scratch of n doubles */
AN_MAYBE_UNUSED static int an_robust_scale_in(const double *e, long n, double *tmp, double *out)
{
    double m;
    long k;
    if (an_median_of(e, n, tmp, &m) != AN_FIT_OK)
        return AN_FIT_RAISE;
    for (k = 0; k < n; k++)
        tmp[k] = fabs(e[k] - m);
    if (an_pysort(tmp, n) != AN_FIT_OK)
        return AN_FIT_RAISE;
    *out = 1.4826 * an_middle(tmp, n);
    return AN_FIT_OK;
}

AN_MAYBE_UNUSED static int an_robust_scale(const double *e, int n, double *out)
{
    double *tmp = an_scratch(n);
    int rc;
    if (!tmp)
        return AN_FIT_RAISE;
    rc = an_robust_scale_in(e, n, tmp, out);
    free(tmp);
    return rc;
}

/* _inv3(m): 0 when singular (det 0 or not finite) */
AN_MAYBE_UNUSED static int an_inv3(const double m[3][3], double out[3][3])
{
    double a = m[0][0], b = m[0][1], c = m[0][2], d = m[1][0], e = m[1][1], f = m[1][2];
    double g = m[2][0], h = m[2][1], i = m[2][2];
    double co0 = (e * i - f * h), co1 = -(d * i - f * g), co2 = (d * h - e * g);
    double det = a * co0 + b * co1 + c * co2, r;
    if (det == 0.0 || !isfinite(det))
        return 0;
    r = 1.0 / det;
    out[0][0] = co0 * r;
    out[0][1] = -(b * i - c * h) * r;
    out[0][2] = (b * f - c * e) * r;
    out[1][0] = co1 * r;
    out[1][1] = (a * i - c * g) * r;
    out[1][2] = -(a * f - c * d) * r;
    out[2][0] = co2 * r;
    out[2][1] = -(a * h - b * g) * r;
    out[2][2] = (a * e - b * d) * r;
    return 1;
}

AN_MAYBE_UNUSED static void an_mul3(const double m[3][3], const double v[3], double out[3])
{
    int k;
    for (k = 0; k < 3; k++)
        out[k] = m[k][0] * v[0] + m[k][1] * v[1] + m[k][2] * v[2];
}

AN_MAYBE_UNUSED static double an_sym2_eig(double sxx, double sxy, double syy, double *vx, double *vy)
{
    double half = 0.5 * (sxx - syy);
    double root = py_hypot(half, sxy);
    double lam = 0.5 * (sxx + syy) + root, ux, uy, n;
    if (root == 0.0) {
        *vx = 1.0;
        *vy = 0.0;
        return lam;
    }
    if (fabs(sxy) > 0.0) {
        ux = sxy;
        uy = lam - sxx;
    } else if (sxx >= syy) {
        ux = 1.0;
        uy = 0.0;
    } else {
        ux = 0.0;
        uy = 1.0;
    }
    n = py_hypot(ux, uy);
    *vx = ux / n;               /* n > 0: ux = sxy != 0, or a unit vector */
    *vy = uy / n;
    return lam;
}

/* _kasa(x, y, prior, rounds = 3) with a scratch of 3 n doubles: AN_FIT_OK and out[3], or
 * AN_FIT_NONE */
AN_MAYBE_UNUSED static int an_kasa(const double *x, const double *y, const double *prior, long n, double *work, double out[3])
{
    unsigned char *keep = (unsigned char *)(work + 2 * n);      /* n bytes in the third n doubles */
    double *e = work, *kept = work + n;
    long k, nkeep = n, m;
    int round, have = 0;
    for (k = 0; k < n; k++)
        keep[k] = 1;
    for (round = 0; round < 4; round++) {
        double sxx = 0.0, sxy = 0.0, sx = 0.0, syy = 0.0, sy = 0.0, s1 = 0.0, bx = 0.0, by = 0.0, b1 = 0.0;
        double mat[3][3], inv[3][3], rhs[3], sol[3], cx, cy, r2, med, scale, lim;
        int same = 1;
        if (nkeep < 3)
            break;
        for (k = 0; k < n; k++) {
            if (keep[k]) {
                double xk = x[k], yk = y[k], w = prior[k];
                double z = w * (xk * xk + yk * yk);
                sxx += w * xk * xk;
                sxy += w * xk * yk;
                sx += w * xk;
                syy += w * yk * yk;
                sy += w * yk;
                s1 += w;
                bx += z * xk;
                by += z * yk;
                b1 += z;
            }
        }
        mat[0][0] = sxx, mat[0][1] = sxy, mat[0][2] = sx;
        mat[1][0] = sxy, mat[1][1] = syy, mat[1][2] = sy;
        mat[2][0] = sx, mat[2][1] = sy, mat[2][2] = s1;
        if (!an_inv3((const double (*)[3])mat, inv))
            break;
        rhs[0] = bx, rhs[1] = by, rhs[2] = b1;
        an_mul3((const double (*)[3])inv, rhs, sol);
        cx = 0.5 * sol[0];
        cy = 0.5 * sol[1];
        r2 = sol[2] + cx * cx + cy * cy;
        if (!(isfinite(r2) && r2 > 0.0))
            break;
        out[0] = cx;
        out[1] = cy;
        out[2] = sqrt(r2);
        have = 1;
        for (k = 0; k < n; k++)
            e[k] = py_hypot(x[k] - cx, y[k] - cy) - out[2];
        for (k = 0, m = 0; k < n; k++)
            if (keep[k])
                kept[m++] = e[k];
        /* med = _median(kept); lim = 3 max(_robust_scale(kept), 1e-3): the scratch after e, kept
         * is the keep flags, so sort kept in place once for the median, then the deviations */
        if (an_pysort(kept, m) != AN_FIT_OK)
            return AN_FIT_RAISE;
        med = an_middle(kept, m);
        /* _robust_scale(kept) takes kept in its original order */
        for (k = 0, m = 0; k < n; k++)
            if (keep[k])
                kept[m++] = fabs(e[k] - med);
        if (an_pysort(kept, m) != AN_FIT_OK)
            return AN_FIT_RAISE;
        scale = 1.4826 * an_middle(kept, m);
        lim = 3.0 * an_pymax(scale, 1e-3);
        nkeep = 0;
        for (k = 0; k < n; k++) {
            unsigned char nk = fabs(e[k] - med) <= lim;
            if (nk != keep[k])
                same = 0;
            keep[k] = nk;
            nkeep += nk;
        }
        if (same)
            break;
    }
    return have ? AN_FIT_OK : AN_FIT_NONE;
}

/* _circle_residuals(x, y, cx, cy, r) into e, j1, j2 */
AN_MAYBE_UNUSED static void an_circle_residuals(const double *x, const double *y, long n, double cx, double cy, double r, double *e,
                                double *j1, double *j2)
{
    long k;
    for (k = 0; k < n; k++) {
        double ux = x[k] - cx, uy = y[k] - cy, rho = py_hypot(ux, uy);
        if (rho < 1e-12)
            rho = 1e-12;
        e[k] = rho - r;
        j1[k] = -ux / rho;
        j2[k] = -uy / rho;
    }
}

/* _circle_normal(e, j1, j2, w, wr, er): A (3 x 3) and g */
AN_MAYBE_UNUSED static void an_circle_normal(const double *e, const double *j1, const double *j2, const double *w, long n, double wr,
                             double er, double a[3][3], double g[3])
{
    double a11 = 0.0, a12 = 0.0, a13 = 0.0, a22 = 0.0, a23 = 0.0, a33 = 0.0, g1 = 0.0, g2 = 0.0, g3 = 0.0;
    long k;
    for (k = 0; k < n; k++) {
        double p = j1[k], q = j2[k], ek = e[k], wk = w[k];
        double wp = wk * p, wq = wk * q;
        a11 += wp * p;
        a12 += wp * q;
        a13 -= wp;
        a22 += wq * q;
        a23 -= wq;
        a33 += wk;
        g1 += wp * ek;
        g2 += wq * ek;
        g3 -= wk * ek;
    }
    a33 += wr;
    g3 += wr * er;
    a[0][0] = a11, a[0][1] = a12, a[0][2] = a13;
    a[1][0] = a12, a[1][1] = a22, a[1][2] = a23;
    a[2][0] = a13, a[2][1] = a23, a[2][2] = a33;
    g[0] = g1, g[1] = g2, g[2] = g3;
}

/* the scratch of an_fit_circle: 8 arrays of n doubles */
typedef struct {
    double *prior, *root, *w, *e, *j1, *j2, *en, *tmp;
} an_circle_work;

/* _irls_normal(x, y, root, prior, cx, cy, r, wr, er): A, g, with en and *lim in the work;
 * AN_FIT_RAISE where Python divides by zero (lim NaN, |en_k| = 0) */
AN_MAYBE_UNUSED static int an_irls_normal(const double *x, const double *y, long n, an_circle_work *wk, double cx, double cy, double r,
                          double wr, double er, double a[3][3], double g[3], double *lim)
{
    double m, mad;
    long k;
    for (k = 0; k < n; k++) {
        double ux = x[k] - cx, uy = y[k] - cy, rho = py_hypot(ux, uy), ek;
        if (rho < 1e-12)
            rho = 1e-12;
        ek = rho - r;
        wk->e[k] = ek;
        wk->j1[k] = -ux / rho;
        wk->j2[k] = -uy / rho;
        wk->en[k] = ek * wk->root[k];
    }
    if (an_median_of(wk->en, n, wk->tmp, &m) != AN_FIT_OK)
        return AN_FIT_RAISE;
    for (k = 0; k < n; k++)
        wk->tmp[k] = fabs(wk->en[k] - m);
    if (an_pysort(wk->tmp, n) != AN_FIT_OK)
        return AN_FIT_RAISE;
    mad = an_middle(wk->tmp, n);
    *lim = AN_HUBER * an_pymax(1.4826 * mad, 1e-3);
    for (k = 0; k < n; k++) {
        double aa = fabs(wk->en[k]);
        if (aa <= *lim) {
            wk->w[k] = 1.0 * wk->prior[k];
        } else {
            if (aa == 0.0)
                return AN_FIT_RAISE;    /* NaN / 0.0: ZeroDivisionError */
            wk->w[k] = (*lim / aa) * wk->prior[k];
        }
    }
    an_circle_normal(wk->e, wk->j1, wk->j2, wk->w, n, wr, er, a, g);
    return AN_FIT_OK;
}

AN_MAYBE_UNUSED static int an_fit_circle_in(const double *x, const double *y, long n, const double *start, int iterations,
                            const double *sigma, const double *radius_prior, an_circle_work *wk, an_circle_fit *out)
{
    double mean = 0.0, r0 = 0.0, wr = 0.0, cx, cy, r, lim = 0.0, s2, a[3][3], g[3], inv[3][3], step[3];
    long k;
    int it, have_en = 0, raise = 0, rc;
    for (k = 0; k < n; k++) {
        if (sigma) {
            double ss = sigma[k] * sigma[k];
            if (ss == 0.0)
                return AN_FIT_RAISE;    /* 1.0 / 0.0 */
            wk->prior[k] = 1.0 / ss;
        } else {
            wk->prior[k] = 1.0;
        }
    }
    for (k = 0; k < n; k++)
        mean += wk->prior[k];
    mean = mean / (double)n;
    if (mean == 0.0)
        return AN_FIT_RAISE;
    for (k = 0; k < n; k++)
        wk->prior[k] = wk->prior[k] / mean;
    if (radius_prior) {
        double den = an_pysquare(radius_prior[1], &raise) * mean;
        if (raise || den == 0.0)
            return AN_FIT_RAISE;
        r0 = radius_prior[0];
        wr = 1.0 / den;
    }
    for (k = 0; k < n; k++)
        wk->root[k] = sqrt(wk->prior[k]);
    if (start) {
        cx = start[0];
        cy = start[1];
        r = start[2];
    } else {
        double c[3] = {0.0, 0.0, 0.0};
        rc = an_kasa(x, y, wk->prior, n, wk->e, c);     /* e, j1, j2: its 3 n doubles */
        if (rc != AN_FIT_OK)
            return rc;
        cx = c[0];
        cy = c[1];
        r = c[2];
    }
    for (k = 0; k < n; k++)
        wk->w[k] = 1.0;
    for (it = 0; it < iterations; it++) {
        if (an_irls_normal(x, y, n, wk, cx, cy, r, wr, r - r0, a, g, &lim) != AN_FIT_OK)
            return AN_FIT_RAISE;
        have_en = 1;
        if (!an_inv3((const double (*)[3])a, inv))
            return AN_FIT_NONE;
        an_mul3((const double (*)[3])inv, g, step);
        cx = cx - step[0];
        cy = cy - step[1];
        r = r - step[2];
        if (!(isfinite(cx) && isfinite(cy) && isfinite(r)))
            return AN_FIT_NONE;
        if (an_pymax(an_pymax(fabs(step[0]), fabs(step[1])), fabs(step[2])) < AN_STEP_TOL)
            break;
    }
    if (have_en) {              /* the Huber weights of the last iteration */
        for (k = 0; k < n; k++) {
            double aa = fabs(wk->en[k]);
            wk->w[k] = (aa <= lim ? 1.0 : lim / an_pymax(aa, 1e-300)) * wk->prior[k];
        }
    }
    an_circle_residuals(x, y, n, cx, cy, r, wk->e, wk->j1, wk->j2);
    s2 = 0.0;
    for (k = 0; k < n; k++)
        s2 += wk->w[k] * wk->e[k] * wk->e[k];
    s2 = s2 / (double)(n - 3 > 1 ? n - 3 : 1);
    an_circle_normal(wk->e, wk->j1, wk->j2, wk->w, n, wr, r - r0, a, g);
    if (!an_inv3((const double (*)[3])a, inv))
        return AN_FIT_NONE;
    {
        int i, j;
        for (i = 0; i < 3; i++)
            for (j = 0; j < 3; j++)
                out->cov[i][j] = inv[i][j] * s2;
    }
    for (k = 0; k < n; k++)
        wk->en[k] = wk->e[k] * wk->root[k];
    if (an_robust_scale_in(wk->en, n, wk->tmp, &out->scale) != AN_FIT_OK)
        return AN_FIT_RAISE;
    out->cx = cx;
    out->cy = cy;
    out->r = fabs(r);
    return AN_FIT_OK;
}

AN_MAYBE_UNUSED static int an_fit_circle(const double *x, const double *y, int n, const double *start, int iterations,
                         const double *sigma, const double *radius_prior, an_circle_fit *out)
{
    an_circle_work wk;
    double *block;
    int rc;
    if (n < 3)
        return AN_FIT_NONE;
    block = an_scratch(8L * n);
    if (!block)
        return AN_FIT_RAISE;
    wk.prior = block;
    wk.root = block + n;
    wk.w = block + 2L * n;
    wk.e = block + 3L * n;
    wk.j1 = block + 4L * n;
    wk.j2 = block + 5L * n;
    wk.en = block + 6L * n;
    wk.tmp = block + 7L * n;
    rc = an_fit_circle_in(x, y, n, start, iterations, sigma, radius_prior, &wk, out);
    free(block);
    return rc;
}

AN_MAYBE_UNUSED static int an_fit_segment(const double *x, const double *y, int n, const double *noise, an_segment_fit *out)
{
    double mx = 0.0, my = 0.0, sxx = 0.0, sxy = 0.0, syy = 0.0, tx, ty, t0, t1, s2 = 0.0, tm = 0.0, ss = 0.0;
    double var_angle, half, *block, *dx, *dy, *t, *e, *tmp;
    long k;
    int raise = 0, rc;
    if (n < 2)
        return AN_FIT_NONE;
    block = an_scratch(5L * n);
    if (!block)
        return AN_FIT_RAISE;
    dx = block, dy = block + n, t = block + 2L * n, e = block + 3L * n, tmp = block + 4L * n;
    for (k = 0; k < n; k++)
        mx += x[k];
    for (k = 0; k < n; k++)
        my += y[k];
    mx = mx / n;
    my = my / n;
    for (k = 0; k < n; k++) {
        dx[k] = x[k] - mx;
        dy[k] = y[k] - my;
    }
    for (k = 0; k < n; k++)
        sxx += dx[k] * dx[k];
    for (k = 0; k < n; k++)
        sxy += dx[k] * dy[k];
    for (k = 0; k < n; k++)
        syy += dy[k] * dy[k];
    an_sym2_eig(sxx / n, sxy / n, syy / n, &tx, &ty);
    for (k = 0; k < n; k++) {
        t[k] = dx[k] * tx + dy[k] * ty;
        e[k] = -dx[k] * ty + dy[k] * tx;
    }
    t0 = t[0];
    t1 = t[0];
    for (k = 1; k < n; k++) {
        t0 = an_pymin(t0, t[k]);
        t1 = an_pymax(t1, t[k]);
    }
    if (t1 - t0 <= 0.0) {
        free(block);
        return AN_FIT_NONE;
    }
    for (k = 0; k < n; k++)
        s2 += e[k] * e[k];
    s2 = s2 / (double)(n - 2 > 1 ? n - 2 : 1);
    for (k = 0; k < n; k++)
        tm += t[k];
    tm = tm / n;
    for (k = 0; k < n; k++)
        ss += an_pysquare(t[k] - tm, &raise);
    var_angle = s2 / an_pymax(ss, 1e-12);
    half = an_pysquare(0.5 * (t1 - t0), &raise);
    out->sigma = sqrt(s2 / n + var_angle * half);
    if (raise) {
        free(block);
        return AN_FIT_RAISE;
    }
    if (noise) {
        for (k = 0; k < n; k++) {
            if (noise[k] == 0.0) {
                free(block);
                return AN_FIT_RAISE;
            }
            e[k] = e[k] / noise[k];
        }
    }
    rc = an_robust_scale_in(e, n, tmp, &out->scale);
    free(block);
    if (rc != AN_FIT_OK)
        return rc;
    out->x1 = mx + t0 * tx;
    out->y1 = my + t0 * ty;
    out->x2 = mx + t1 * tx;
    out->y2 = my + t1 * ty;
    return AN_FIT_OK;
}

/* wrap_2pi(a) of a numpy array: np.remainder(a, 2 pi), Python's float % */
AN_MAYBE_UNUSED static int an_circular_spread(const double *angles, int n, double *out)
{
    const double two_pi = 2.0 * 3.14159265358979323846;
    double *a, gmax;
    long k;
    if (n < 2) {
        *out = 0.0;
        return AN_FIT_OK;
    }
    a = an_scratch(n);
    if (!a)
        return AN_FIT_RAISE;
    for (k = 0; k < n; k++)
        a[k] = py_mod(angles[k], two_pi);
    if (an_np_sort(a, n) != AN_FIT_OK) {
        free(a);
        return AN_FIT_RAISE;
    }
    gmax = -INFINITY;
    for (k = 0; k < n; k++) {
        double gap = (k + 1 < n ? a[k + 1] : a[0] + two_pi) - a[k];
        if (isnan(gap) || isnan(gmax))
            gmax = NAN;
        else if (gap > gmax)
            gmax = gap;
    }
    free(a);
    *out = two_pi - gmax;
    return AN_FIT_OK;
}

AN_MAYBE_UNUSED static int an_sightings(const double *pings, int stride, int n, long scan_pings, int *out)
{
    double *p = an_scratch(n), half;
    long k, count = 0, q = scan_pings / 2;
    if (!p)
        return AN_FIT_RAISE;
    if (scan_pings % 2 != 0 && scan_pings < 0)
        q -= 1;                 /* Python's floor division */
    half = (double)q;
    for (k = 0; k < n; k++)
        p[k] = pings[k * stride];
    if (an_np_sort(p, n) != AN_FIT_OK) {
        free(p);
        return AN_FIT_RAISE;
    }
    for (k = 0; k + 1 < n; k++)
        if (p[k + 1] - p[k] > half)
            count++;
    free(p);
    *out = (int)(1 + count);
    return AN_FIT_OK;
}

/* _components: numpy's minimum-label propagation with pointer jumping, step for step (so also a
 * point not near itself, a NaN or infinite one, is what it is there: an IndexError) */
AN_MAYBE_UNUSED static int an_components(const double *x, const double *y, int stride, int n, double link, int *labels, int *count)
{
    long *lab, *nw, *root, i, j;
    double l2 = link * link;
    int rc = AN_FIT_OK;
    if (n <= 0) {
        *count = 0;
        return AN_FIT_OK;
    }
    lab = (long *)malloc(sizeof(long) * 3 * (size_t)n);
    if (!lab)
        return AN_FIT_RAISE;
    nw = lab + n;
    root = lab + 2L * n;
    for (i = 0; i < n; i++)
        lab[i] = i;
    for (;;) {
        int same = 1;
        for (i = 0; i < n; i++) {
            double xi = x[(long)i * stride], yi = y[(long)i * stride];
            long best = n;
            for (j = 0; j < n; j++) {
                double ddx = xi - x[(long)j * stride], ddy = yi - y[(long)j * stride];
                if (ddx * ddx + ddy * ddy <= l2 && lab[j] < best)
                    best = lab[j];
            }
            nw[i] = best;
        }
        for (;;) {              /* jump to the root */
            int settled = 1;
            for (i = 0; i < n; i++) {
                if (nw[i] >= n) {
                    rc = AN_FIT_RAISE;      /* new[new] with the label n: IndexError */
                    goto done;
                }
                root[i] = nw[nw[i]];
                if (root[i] != nw[i])
                    settled = 0;
            }
            if (settled)
                break;
            memcpy(nw, root, sizeof(long) * (size_t)n);
        }
        for (i = 0; i < n; i++)
            if (nw[i] != lab[i])
                same = 0;
        if (same)
            break;
        memcpy(lab, nw, sizeof(long) * (size_t)n);
    }
    /* np.unique(labels, return_inverse=True)[1]: the rank of each label among the distinct ones */
    for (i = 0; i < n; i++)
        root[i] = -1;
    for (i = 0; i < n; i++)
        root[lab[i]] = 0;
    j = 0;
    for (i = 0; i < n; i++)
        if (root[i] == 0)
            root[i] = j++;
    for (i = 0; i < n; i++)
        labels[i] = (int)root[lab[i]];
    *count = (int)j;
done:
    free(lab);
    return rc;
}

#endif
