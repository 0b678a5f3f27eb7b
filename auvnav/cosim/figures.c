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
