/* The figures of merit of a sweep's run (auvnav/cosim/cfigures.py) in one pass each over the
 * recorded columns, the same numbers as auvnav.metrics.run_summary bit for bit:
 *
 * - the position error hypot(x_est - x_true, y_est - y_true) (numpy's np.hypot is the C library's
 *   hypot, as here);
 * - RMS figures: the exact sum of the squares rounded once, as math.fsum rounds it (Shewchuk's
 *   partials, the algorithm of CPython's math_fsum, with its half-even correction, its NaN and
 *   inf handling and its "intermediate overflow": the caller makes that inf, as metrics.rms does);
 * - the largest error (NaN once one is NaN, as np.max), the convergence time;
 * - the settling time on the trailing running median from a running count of the window's values
 *   above the threshold; a window of even length with exactly half its values above has the median
 *   (lo + hi) / 2 of its two middle values, the largest value at or below the threshold and the
 *   smallest above it, as np.median computes it.
 *
 * Compiled with -ffp-contract=off: no fused multiply-add, every operation rounded as numpy's. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#define AN_PARTIALS 128

/* status of an_fsum_squares */
#define AN_SUM_OK 0
#define AN_SUM_OVERFLOW 1   /* math.fsum raises OverflowError ("intermediate overflow") */
#define AN_SUM_INVALID 2    /* math.fsum raises ValueError (-inf + inf): not for squares */
#define AN_SUM_PARTIALS 3   /* more partials than kept here: the caller sums in Python */

typedef struct {
    double p[AN_PARTIALS];
    int n;
    double special, inf;
    int status;
} an_fsum;

static void fsum_init(an_fsum *s)
{
    s->n = 0;
    s->special = 0.0;
    s->inf = 0.0;
    s->status = AN_SUM_OK;
}

static void fsum_add(an_fsum *s, double x)
{
    int i, j;
    double xsave = x, y, t, hi, yr, lo;
    if (s->status != AN_SUM_OK)
        return;
    for (i = j = 0; j < s->n; j++) {
        y = s->p[j];
        if (fabs(x) < fabs(y)) {
            t = x;
            x = y;
            y = t;
        }
        hi = x + y;
        yr = hi - x;
        lo = y - yr;
        if (lo != 0.0)
            s->p[i++] = lo;
        x = hi;
    }
    s->n = i;
    if (x != 0.0) {
        if (!isfinite(x)) {
            if (isfinite(xsave)) {
                s->status = AN_SUM_OVERFLOW;
                return;
            }
            if (isinf(xsave))
                s->inf += xsave;
            s->special += xsave;
            s->n = 0;
        } else if (s->n >= AN_PARTIALS) {
            s->status = AN_SUM_PARTIALS;
        } else {
            s->p[s->n++] = x;
        }
    }
}

static double fsum_value(an_fsum *s)
{
    int n = s->n;
    double hi, lo = 0.0, x, y, yr;
    if (s->status != AN_SUM_OK)
        return NAN;
    if (s->special != 0.0 || isnan(s->special)) {
        if (isnan(s->inf))
            s->status = AN_SUM_INVALID;
        return s->special;
    }
    hi = 0.0;
    if (n > 0) {
        hi = s->p[--n];
        while (n > 0) {
            x = hi;
            y = s->p[--n];
            hi = x + y;
            yr = hi - x;
            lo = y - yr;
            if (lo != 0.0)
                break;
        }
        if (n > 0 && ((lo < 0.0 && s->p[n - 1] < 0.0) || (lo > 0.0 && s->p[n - 1] > 0.0))) {
            y = lo * 2.0;
            x = hi + y;
            yr = x - hi;
            if (y == yr)
                hi = x;
        }
    }
    return hi;
}

/* The exact sum of n finite values rounded once,
 * by error-free extraction (Rump, Ogita and Oishi's accurate summation): each pass splits every
 * value at a power of two sigma >= (n + 2) max |v| (the low parts may be negative), where the high parts add up exactly in any
 * order, and keeps the low parts; once they are all 0 the exact pass sums go to the partials,
 * whose rounding is math.fsum's. v is overwritten. 0 when it needs more passes than kept, or the
 * values are too large or too small for sigma (the caller takes the partials). */
static int extract_sum(double *v, int64_t n, double *sum)
{
    int bits = 0, pass, e;
    int64_t i;
    an_fsum s;
    while (((int64_t)1 << bits) < n + 2)
        bits++;
    fsum_init(&s);
    for (pass = 0; pass < 8; pass++) {
        double top = 0.0, sigma, part = 0.0;
        for (i = 0; i < n; i++)
            if (fabs(v[i]) > top)
                top = fabs(v[i]);
        if (top == 0.0) {
            *sum = fsum_value(&s);
            return s.status == AN_SUM_OK;
        }
        frexp(top, &e);                              /* top < 2**e */
        if (e + bits > 1000 || e < -900)
            return 0;
        sigma = ldexp(1.0, e + bits);
        for (i = 0; i < n; i++) {
            double high = (sigma + v[i]) - sigma;
            v[i] -= high;
            part += high;
        }
        fsum_add(&s, part);
    }
    return 0;
}

/* math.fsum of v[i] * v[i] over the i with t[i] >= tmin (t NULL: every i); *count how many. */
int an_fsum_squares(const double *v, const double *t, double tmin, int64_t n, double *sum, int64_t *count)
{
    an_fsum s;
    int64_t i, k = 0;
    int finite = 1;
    double *sq = malloc((size_t)(n > 0 ? n : 1) * sizeof(double));
    if (sq != NULL) {
        for (i = 0; i < n; i++) {
            if (t != NULL && !(t[i] >= tmin))
                continue;
            sq[k] = v[i] * v[i];
            finite &= isfinite(sq[k]) != 0;
            k++;
        }
        if (finite && extract_sum(sq, k, sum)) {
            free(sq);
            *count = k;
            return AN_SUM_OK;
        }
        free(sq);
    }
    k = 0;
    fsum_init(&s);
    for (i = 0; i < n; i++) {
        if (t != NULL && !(t[i] >= tmin))
            continue;
        fsum_add(&s, v[i] * v[i]);
        k++;
        if (s.status != AN_SUM_OK)
            break;
    }
    *sum = fsum_value(&s);
    *count = k;
    return s.status;
}

/* The RMS of v over t >= tmin as auvnav.metrics.rms_after gives it: NaN for no sample, inf when
 * the exact sum overflows; a status other than AN_SUM_OK/AN_SUM_OVERFLOW: the caller's Python. */
static int rms_after(const double *v, const double *t, double tmin, int64_t n, double *out)
{
    double sum;
    int64_t k;
    int status = an_fsum_squares(v, t, tmin, n, &sum, &k);
    if (status == AN_SUM_OVERFLOW) {
        *out = INFINITY;
        return AN_SUM_OK;
    }
    if (status != AN_SUM_OK)
        return status;
    if (k == 0) {
        *out = NAN;
        return AN_SUM_OK;
    }
    *out = sqrt(sum / (double)k);
    return AN_SUM_OK;
}

int an_rms_after(const double *v, const double *t, double tmin, int64_t n, double *out)
{
    return rms_after(v, t, tmin, n, out);
}

/* the time after the last sample flagged (t[0] if none, NaN if it is the last one) */
static double convergence(const double *t, const unsigned char *above, int64_t n)
{
    int64_t i;
    for (i = n - 1; i >= 0; i--)
        if (above[i])
            break;
    if (i < 0)
        return t[0];
    if (i == n - 1)
        return NAN;
    return t[i + 1];
}

/* per sample, whether the trailing running median of w values (before the start e[0] repeated)
 * is not <= threshold (above it, or NaN) */
static void median_above(const double *e, int64_t n, int64_t w, double threshold, unsigned char *above)
{
    int64_t i, j, k = 0, k_nan = 0;
    for (i = 0; i < n; i++) {
        /* the window of sample i: padded[i .. i + w - 1], padded[m] = e[m - (w - 1)] (e[0] before
         * the start); from sample i - 1's, e[i] came in and padded[i - 1] left */
        if (i == 0) {
            k = (e[0] > threshold) ? w : 0;
            k_nan = isnan(e[0]) ? w : 0;
        } else {
            double out = (i - w >= 0) ? e[i - w] : e[0];
            k += (e[i] > threshold) - (out > threshold);
            k_nan += (isnan(e[i]) != 0) - (isnan(out) != 0);
        }
        if (k_nan > 0) {
            above[i] = 1;
        } else if (w % 2) {
            above[i] = k >= (w + 1) / 2;
        } else if (k >= w / 2 + 1) {
            above[i] = 1;
        } else if (k == w / 2) {                        /* the two middle values either side */
            double lo = -INFINITY, hi = INFINITY;
            for (j = i - w + 1; j <= i; j++) {
                double v = e[j < 0 ? 0 : j];
                if (v > threshold) {
                    if (v < hi)
                        hi = v;
                } else if (v > lo) {
                    lo = v;
                }
            }
            above[i] = !((lo + hi) / 2.0 <= threshold);
        } else {
            above[i] = 0;
        }
    }
}

/* The navigation figures of auvnav.metrics.summary from the true and estimated tracks (n >= 1):
 * out = start error, RMS after 1 scan (t >= late1), after 2 scans (t >= late2), final error, the
 * largest error after 1 scan, the convergence time, the settling time (window w samples). e and
 * flags are n doubles and n bytes of workspace. Returns AN_SUM_OK, else the caller's Python. */
int an_nav_figures(const double *t, const double *xt, const double *yt, const double *xe, const double *ye,
                   int64_t n, int64_t w, double late1, double late2, double threshold, double *e,
                   unsigned char *flags, double *out)
{
    int64_t i;
    int status;
    double top = NAN;
    int any_late = 0, nan_late = 0;
    if (n < 1 || w < 1)
        return -1;
    for (i = 0; i < n; i++)
        e[i] = hypot(xe[i] - xt[i], ye[i] - yt[i]);
    out[0] = e[0];
    out[3] = e[n - 1];
    if ((status = rms_after(e, t, late1, n, &out[1])) != AN_SUM_OK)
        return status;
    if ((status = rms_after(e, t, late2, n, &out[2])) != AN_SUM_OK)
        return status;
    for (i = 0; i < n; i++) {
        if (!(t[i] >= late1))
            continue;
        if (isnan(e[i]))
            nan_late = 1;
        else if (!any_late || e[i] > top)
            top = e[i];
        any_late = 1;
    }
    out[4] = (!any_late || nan_late) ? NAN : top;
    for (i = 0; i < n; i++)
        flags[i] = !(e[i] <= threshold);
    out[5] = convergence(t, flags, n);
    median_above(e, n, w, threshold, flags);
    out[6] = convergence(t, flags, n);
    return AN_SUM_OK;
}

/* np.interp(x, xp, fp) at one x for xp strictly increasing (n >= 2): fp[0] left of xp, fp[n - 1]
 * right of it and at its last point, fp[j] at xp[j], else slope (x - xp[j]) + fp[j] with
 * slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]) (the other end where that is NaN), as numpy's
 * arr_interp computes it. */
static double interp(double x, const double *xp, const double *fp, int64_t n, int64_t *guess)
{
    int64_t lo, hi, j = *guess;
    double slope, y;
    if (isnan(x))
        return x;
    if (x > xp[n - 1])
        return fp[n - 1];
    if (x < xp[0])
        return fp[0];
    if (j >= 0 && j < n - 1 && xp[j] <= x)            /* from the last answer: a few steps on */
        while (j < n - 2 && j < *guess + 4 && !(x < xp[j + 1]))
            j++;
    if (!(j >= 0 && j < n - 1 && xp[j] <= x && x < xp[j + 1])) {
        lo = 0;                                          /* xp[lo] <= x < xp[hi] or x == xp[n - 1] */
        hi = n - 1;
        if (x == xp[n - 1])
            return fp[n - 1];
        while (hi - lo > 1) {
            int64_t mid = lo + (hi - lo) / 2;
            if (xp[mid] <= x)
                lo = mid;
            else
                hi = mid;
        }
        j = lo;
    }
    *guess = j;
    if (xp[j] == x)
        return fp[j];
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
    y = slope * (x - xp[j]) + fp[j];
    if (isnan(y)) {
        y = slope * (x - xp[j + 1]) + fp[j + 1];
        if (isnan(y) && fp[j] == fp[j + 1])
            y = fp[j];
    }
    return y;
}

/* The RMS over t >= tmin of auvnav.metrics.aligned_error: |(xe, ye) - the true track at tref| (the
 * track linearly interpolated in time, np.interp), NaN where tref is NaN or later than t. t must
 * increase strictly (else -1: the caller's numpy). */
int an_aligned_rms(const double *t, const double *xt, const double *yt, const double *xe, const double *ye,
                   const double *tref, int64_t n, double tmin, double *out)
{
    int64_t i, k = 0, gx = 0, gy = 0;
    double *d;
    int status;
    if (n < 2)
        return -1;
    for (i = 1; i < n; i++)
        if (!(t[i] > t[i - 1]))
            return -1;
    d = malloc((size_t)n * sizeof(double));
    if (d == NULL)
        return -1;
    for (i = 0; i < n; i++) {
        double px, py;
        if (!(t[i] >= tmin))
            continue;
        px = interp(tref[i], t, xt, n, &gx);
        py = interp(tref[i], t, yt, n, &gy);
        d[k++] = (tref[i] <= t[i]) ? hypot(xe[i] - px, ye[i] - py) : NAN;
    }
    status = rms_after(d, NULL, 0.0, k, out);
    free(d);
    return status;
}

#include "nearest.c"

#define AN_FAR 4            /* a smoothed estimate far outside the track's grid: the caller's numpy */

/* The RMS over t >= late of the distance from each smoothed estimate to the nearest point of the
 * track's grid (auvnav/cosim/nearest.py), every late estimate finite (the caller checks): the
 * smoothed track distance of a run shorter than its window. d is n doubles of workspace. */
static int track_rms(const double *t, const double *xs, const double *ys, int64_t n, double late,
                     const double *px, const double *py, const int64_t *cell_start, int64_t nx, int64_t ny,
                     double x0, double y0, double s, double reach, double *d, double *out)
{
    int64_t i = 0, k;
    while (i < n && !(t[i] >= late))
        i++;
    k = n - i;
    if (k == 0 || px == NULL) {
        *out = NAN;
        return AN_SUM_OK;
    }
    an_nearest_d2(px, py, cell_start, nx, ny, x0, y0, s, reach, xs + i, ys + i, k, d);
    for (i = 0; i < k; i++) {
        if (d[i] < 0.0)
            return AN_FAR;
        d[i] = sqrt(d[i]);
    }
    return rms_after(d, NULL, 0.0, k, out);
}

/* Every figure of a sweep's run (auvnav.cosim.runrow.sweep_figures): out[0..6] those of
 * an_nav_figures, out[7] the smoothed track distance's RMS (xs NULL: no smoother, NaN; px NULL:
 * no finite track point, NaN), out[8] the time-aligned smoothed RMS (tref NULL: NaN). work is 2 n
 * doubles, flags n bytes. */
int an_sweep_figures(const double *t, const double *xt, const double *yt, const double *xe, const double *ye,
                     const double *xs, const double *ys, const double *tref, int64_t n, int64_t w, double late1,
                     double late2, double threshold, const double *px, const double *py,
                     const int64_t *cell_start, int64_t nx, int64_t ny, double x0, double y0, double s,
                     double reach, double *work, unsigned char *flags, double *out)
{
    int status = an_nav_figures(t, xt, yt, xe, ye, n, w, late1, late2, threshold, work, flags, out);
    out[7] = out[8] = NAN;
    if (status != AN_SUM_OK || xs == NULL)
        return status;
    status = track_rms(t, xs, ys, n, late1, px, py, cell_start, nx, ny, x0, y0, s, reach, work + n, &out[7]);
    if (status != AN_SUM_OK || tref == NULL)
        return status;
    return an_aligned_rms(t, xt, yt, xs, ys, tref, n, late1, &out[8]);
}
