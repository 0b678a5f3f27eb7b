/* Python's and numpy's operations that the map learning's fits compute with (learn_fitting.h),
 * reproduced bit for bit; included by learn_fitting.h. The statuses of the fits:
 *   AN_FIT_OK     a result (the Python function returned a value)
 *   AN_FIT_NONE   the Python function returned None
 *   AN_FIT_RAISE  the Python function raises (ZeroDivisionError, OverflowError of float **,
 *                 IndexError of _components on a non-finite point, MemoryError): the caller fails
 *                 the step as the Python FMU does
 *
 * What the Python computes with, reproduced here:
 *   sum() of floats     CPython 3.11's: plain accumulation from 0.0 (3.12 made it compensated:
 *                       a Python 3.12 learner computes other bits, and this port would follow it)
 *   sorted(), _median   CPython 3.11's list.sort itself (count_run, binary insertion, powersort's
 *                       merge order, galloping): with a NaN, where < is no order, the permutation,
 *                       so the median, is the one Python gets (tests/test_native_fitting.py)
 *   x ** 2              the C library's pow, OverflowError where a finite x overflows
 *   max(a, b), min      Python's: a unless b beats it (a NaN first wins)
 *   numpy               np.add.reduce / mean: the identity 0.0 plus numpy's pairwise sum (8
 *                       accumulators, blocks of 128); np.sort: NaNs last; np.remainder: Python's
 *                       float %; np.hypot, np.arctan2: the C library's hypot and atan2. numpy
 *                       built with AVX512-SKX replaces arctan2 by SVML's (not libm's last bit):
 *                       on such a CPU the Python learner's own bits change, as for the table mode
 *                       (fmus/_native/README.md)
 */
#ifndef AN_PYOPS_H
#define AN_PYOPS_H

#define AN_FIT_OK 1
#define AN_FIT_NONE 0
#define AN_FIT_RAISE (-1)

/* numpy's float64 reductions: np.add.reduce (pairwise summation) and mean over a[k * stride] */
AN_MAYBE_UNUSED static double an_np_sum(const double *a, long n, long stride);
AN_MAYBE_UNUSED static double an_np_mean(const double *a, long n, long stride);

/* _median(v) of the n values (sorted() then the middle one or the two middle ones' sum halved);
 * v is sorted in place. n >= 1. NaN when memory runs out (n >= 64 only). */
AN_MAYBE_UNUSED static double an_median(double *v, int n);

/* ------------------------------------------------------------------ helpers */

/* Python's max(a, b) and min(a, b) of floats: a unless b beats it (so a NaN first wins) */
AN_MAYBE_UNUSED static double an_pymax(double a, double b) { return b > a ? b : a; }
AN_MAYBE_UNUSED static double an_pymin(double a, double b) { return b < a ? b : a; }

/* x ** 2.0 of Python floats: the C library's pow (never folded into x * x); *raise set where
 * CPython raises OverflowError (a finite x whose square overflows) */
AN_MAYBE_UNUSED static double an_pysquare(double x, int *raise)
{
    volatile double two = 2.0;
    double r = pow(x, two);
    if (isinf(r) && isfinite(x))
        *raise = 1;
    return r;
}

/* n doubles of scratch (NULL when out of memory); free with free() */
AN_MAYBE_UNUSED static double *an_scratch(long n) { return (double *)malloc(sizeof(double) * (size_t)(n > 0 ? n : 1)); }

/* CPython's binarysort: the sort of lists shorter than 64 (and of the runs of longer ones),
 * with its comparisons (<), so the order with NaNs is CPython's */
AN_MAYBE_UNUSED static void an_binarysort(double *lo, long n, long start)
{
    long s;
    if (start == 0)
        start = 1;
    for (s = start; s < n; s++) {
        long l = 0, r = s, q;
        double pivot = lo[s];
        do {
            long m = l + ((r - l) >> 1);
            if (pivot < lo[m])
                r = m;
            else
                l = m + 1;
        } while (l < r);
        for (q = s; q > l; q--)
            lo[q] = lo[q - 1];
        lo[l] = pivot;
    }
}

/* CPython 3.11's list.sort (Objects/listobject.c: count_run, binarysort, powersort's merge
 * order, gallop_left/right, merge_lo/hi) on doubles with <, so that a list with NaNs, where <
 * is no order, ends in the same permutation as sorted() leaves it */
#define AN_MIN_GALLOP 7
typedef struct {
    long base, len;
    int power;
} an_run;

typedef struct {
    double *keys;
    double *tmp;
    long n;
    int min_gallop;
    int nruns;
    an_run runs[90];
} an_msort;

AN_MAYBE_UNUSED static long an_gallop_left(double key, const double *a, long n, long hint)
{
    long ofs = 1, lastofs = 0, k;
    a += hint;
    if (*a < key) {
        const long maxofs = n - hint;
        while (ofs < maxofs) {
            if (a[ofs] < key) {
                lastofs = ofs;
                ofs = (ofs << 1) + 1;
            } else
                break;
        }
        if (ofs > maxofs)
            ofs = maxofs;
        lastofs += hint;
        ofs += hint;
    } else {
        const long maxofs = hint + 1;
        while (ofs < maxofs) {
            if (*(a - ofs) < key)
                break;
            lastofs = ofs;
            ofs = (ofs << 1) + 1;
        }
        if (ofs > maxofs)
            ofs = maxofs;
        k = lastofs;
        lastofs = hint - ofs;
        ofs = hint - k;
    }
    a -= hint;
    ++lastofs;
    while (lastofs < ofs) {
        long m = lastofs + ((ofs - lastofs) >> 1);
        if (a[m] < key)
            lastofs = m + 1;
        else
            ofs = m;
    }
    return ofs;
}

AN_MAYBE_UNUSED static long an_gallop_right(double key, const double *a, long n, long hint)
{
    long ofs = 1, lastofs = 0, k;
    a += hint;
    if (key < *a) {
        const long maxofs = hint + 1;
        while (ofs < maxofs) {
            if (key < *(a - ofs)) {
                lastofs = ofs;
                ofs = (ofs << 1) + 1;
            } else
                break;
        }
        if (ofs > maxofs)
            ofs = maxofs;
        k = lastofs;
        lastofs = hint - ofs;
        ofs = hint - k;
    } else {
        const long maxofs = n - hint;
        while (ofs < maxofs) {
            if (key < a[ofs])
                break;
            lastofs = ofs;
            ofs = (ofs << 1) + 1;
        }
        if (ofs > maxofs)
            ofs = maxofs;
        lastofs += hint;
        ofs += hint;
    }
    a -= hint;
    ++lastofs;
    while (lastofs < ofs) {
        long m = lastofs + ((ofs - lastofs) >> 1);
        if (key < a[m])
            ofs = m;
        else
            lastofs = m + 1;
    }
    return ofs;
}

/* merge the na values at a with the nb at b = a + na, na <= nb */
AN_MAYBE_UNUSED static void an_merge_lo(an_msort *ms, double *pa, long na, double *pb, long nb)
{
    double *dest = pa, *a = ms->tmp, *b = pb;
    long k;
    int min_gallop;
    memcpy(ms->tmp, pa, sizeof(double) * (size_t)na);
    *dest++ = *b++;
    --nb;
    if (nb == 0)
        goto succeed;
    if (na == 1)
        goto copyb;
    min_gallop = ms->min_gallop;
    for (;;) {
        long acount = 0, bcount = 0;
        for (;;) {
            if (b[0] < a[0]) {
                *dest++ = *b++;
                ++bcount;
                acount = 0;
                --nb;
                if (nb == 0)
                    goto succeed;
                if (bcount >= min_gallop)
                    break;
            } else {
                *dest++ = *a++;
                ++acount;
                bcount = 0;
                --na;
                if (na == 1)
                    goto copyb;
                if (acount >= min_gallop)
                    break;
            }
        }
        ++min_gallop;
        do {
            min_gallop -= min_gallop > 1;
            ms->min_gallop = min_gallop;
            k = an_gallop_right(b[0], a, na, 0);
            acount = k;
            if (k) {
                memcpy(dest, a, sizeof(double) * (size_t)k);
                dest += k;
                a += k;
                na -= k;
                if (na == 1)
                    goto copyb;
                if (na == 0)
                    goto succeed;
            }
            *dest++ = *b++;
            --nb;
            if (nb == 0)
                goto succeed;
            k = an_gallop_left(a[0], b, nb, 0);
            bcount = k;
            if (k) {
                memmove(dest, b, sizeof(double) * (size_t)k);
                dest += k;
                b += k;
                nb -= k;
                if (nb == 0)
                    goto succeed;
            }
            *dest++ = *a++;
            --na;
            if (na == 1)
                goto copyb;
        } while (acount >= AN_MIN_GALLOP || bcount >= AN_MIN_GALLOP);
        ++min_gallop;
        ms->min_gallop = min_gallop;
    }
succeed:
    if (na)
        memcpy(dest, a, sizeof(double) * (size_t)na);
    return;
copyb:
    memmove(dest, b, sizeof(double) * (size_t)nb);
    dest[nb] = a[0];
}

/* merge the na values at a with the nb at b = a + na, na >= nb */
AN_MAYBE_UNUSED static void an_merge_hi(an_msort *ms, double *pa, long na, double *pb, long nb)
{
    double *dest, *a, *b, *basea = pa, *baseb = ms->tmp;
    long k;
    int min_gallop;
    dest = pb + nb - 1;
    memcpy(ms->tmp, pb, sizeof(double) * (size_t)nb);
    b = ms->tmp + nb - 1;
    a = pa + na - 1;
    *dest-- = *a--;
    --na;
    if (na == 0)
        goto succeed;
    if (nb == 1)
        goto copya;
    min_gallop = ms->min_gallop;
    for (;;) {
        long acount = 0, bcount = 0;
        for (;;) {
            if (b[0] < a[0]) {
                *dest-- = *a--;
                ++acount;
                bcount = 0;
                --na;
                if (na == 0)
                    goto succeed;
                if (acount >= min_gallop)
                    break;
            } else {
                *dest-- = *b--;
                ++bcount;
                acount = 0;
                --nb;
                if (nb == 1)
                    goto copya;
                if (bcount >= min_gallop)
                    break;
            }
        }
        ++min_gallop;
        do {
            min_gallop -= min_gallop > 1;
            ms->min_gallop = min_gallop;
            k = an_gallop_right(b[0], basea, na, na - 1);
            k = na - k;
            acount = k;
            if (k) {
                dest -= k;
                a -= k;
                memmove(dest + 1, a + 1, sizeof(double) * (size_t)k);
                na -= k;
                if (na == 0)
                    goto succeed;
            }
            *dest-- = *b--;
            --nb;
            if (nb == 1)
                goto copya;
            k = an_gallop_left(a[0], baseb, nb, nb - 1);
            k = nb - k;
            bcount = k;
            if (k) {
                dest -= k;
                b -= k;
                memcpy(dest + 1, b + 1, sizeof(double) * (size_t)k);
                nb -= k;
                if (nb == 1)
                    goto copya;
                if (nb == 0)
                    goto succeed;
            }
            *dest-- = *a--;
            --na;
            if (na == 0)
                goto succeed;
        } while (acount >= AN_MIN_GALLOP || bcount >= AN_MIN_GALLOP);
        ++min_gallop;
        ms->min_gallop = min_gallop;
    }
succeed:
    if (nb)
        memcpy(dest - (nb - 1), baseb, sizeof(double) * (size_t)nb);
    return;
copya:
    memmove(dest + 1 - na, a + 1 - na, sizeof(double) * (size_t)na);
    dest -= na;
    a -= na;
    dest[0] = b[0];
}

AN_MAYBE_UNUSED static void an_merge_at(an_msort *ms, int i)
{
    double *a = ms->keys + ms->runs[i].base, *b = ms->keys + ms->runs[i + 1].base;
    long na = ms->runs[i].len, nb = ms->runs[i + 1].len, k;
    ms->runs[i].len = na + nb;
    if (i == ms->nruns - 3)
        ms->runs[i + 1] = ms->runs[i + 2];
    --ms->nruns;
    k = an_gallop_right(*b, a, na, 0);
    a += k;
    na -= k;
    if (na == 0)
        return;
    nb = an_gallop_left(a[na - 1], b, nb, nb - 1);
    if (nb <= 0)
        return;
    if (na <= nb)
        an_merge_lo(ms, a, na, b, nb);
    else
        an_merge_hi(ms, a, na, b, nb);
}

AN_MAYBE_UNUSED static int an_powerloop(long s1, long n1, long n2, long n)
{
    int result = 0;
    long a = 2 * s1 + n1, b = a + n1 + n2;
    for (;;) {
        ++result;
        if (a >= n) {
            a -= n;
            b -= n;
        } else if (b >= n) {
            break;
        }
        a <<= 1;
        b <<= 1;
    }
    return result;
}

AN_MAYBE_UNUSED static int an_timsort(double *v, long n)
{
    an_msort ms;
    long lo = 0, remaining = n, minrun, r = 0, m = n;
    if (n < 2)
        return AN_FIT_OK;
    ms.keys = v;
    ms.n = n;
    ms.min_gallop = AN_MIN_GALLOP;
    ms.nruns = 0;
    ms.tmp = NULL;
    if (n >= 64) {              /* shorter: one run, extended to the whole list, no merge */
        ms.tmp = an_scratch(n / 2 + 1);
        if (!ms.tmp)
            return AN_FIT_RAISE;
    }
    while (m >= 64) {
        r |= m & 1;
        m >>= 1;
    }
    minrun = m + r;
    do {
        long len = 2, k;
        int descending = 0;
        /* count_run */
        if (remaining == 1)
            len = 1;
        else if (v[lo + 1] < v[lo]) {
            descending = 1;
            for (k = lo + 2; k < lo + remaining && v[k] < v[k - 1]; k++)
                len++;
        } else {
            for (k = lo + 2; k < lo + remaining && !(v[k] < v[k - 1]); k++)
                len++;
        }
        if (descending) {
            long i = lo, j = lo + len - 1;
            for (; i < j; i++, j--) {
                double t = v[i];
                v[i] = v[j];
                v[j] = t;
            }
        }
        if (len < minrun) {
            long force = remaining <= minrun ? remaining : minrun;
            an_binarysort(v + lo, force, len);
            len = force;
        }
        if (ms.nruns) {         /* found_new_run */
            an_run *p = ms.runs;
            int power = an_powerloop(p[ms.nruns - 1].base, p[ms.nruns - 1].len, len, n);
            while (ms.nruns > 1 && p[ms.nruns - 2].power > power)
                an_merge_at(&ms, ms.nruns - 2);
            p[ms.nruns - 1].power = power;
        }
        ms.runs[ms.nruns].base = lo;
        ms.runs[ms.nruns].len = len;
        ms.runs[ms.nruns].power = 0;
        ms.nruns++;
        lo += len;
        remaining -= len;
    } while (remaining);
    while (ms.nruns > 1) {      /* merge_force_collapse */
        int i = ms.nruns - 2;
        if (i > 0 && ms.runs[i - 1].len < ms.runs[i + 1].len)
            --i;
        an_merge_at(&ms, i);
    }
    free(ms.tmp);
    return AN_FIT_OK;
}

/* sorted(v) in place (CPython's list.sort); AN_FIT_RAISE when out of memory */
AN_MAYBE_UNUSED static int an_pysort(double *v, long n) { return an_timsort(v, n); }

/* the middle of n >= 1 sorted values (_median's rule) */
AN_MAYBE_UNUSED static double an_middle(const double *s, long n)
{
    long m = n / 2;
    return n % 2 ? s[m] : 0.5 * (s[m - 1] + s[m]);
}

AN_MAYBE_UNUSED static double an_median(double *v, int n)
{
    if (an_pysort(v, n) != AN_FIT_OK)
        return NAN;
    return an_middle(v, n);
}

/* _median(v) of a copy: AN_FIT_RAISE when out of memory */
AN_MAYBE_UNUSED static int an_median_of(const double *v, long n, double *tmp, double *out)
{
    memcpy(tmp, v, sizeof(double) * (size_t)n);
    if (an_pysort(tmp, n) != AN_FIT_OK)
        return AN_FIT_RAISE;
    *out = an_middle(tmp, n);
    return AN_FIT_OK;
}

/* ------------------------------------------------------------------ numpy's float64 pieces */

/* numpy's pairwise_sum (umath loops: 8 accumulators in blocks of at most 128, halves above) */
AN_MAYBE_UNUSED static double an_pairwise_sum(const double *a, long n, long stride)
{
    if (n < 8) {
        double res = 0.0;
        long i;
        for (i = 0; i < n; i++)
            res += a[i * stride];
        return res;
    } else if (n <= 128) {
        double r[8], res;
        long i, j;
        for (j = 0; j < 8; j++)
            r[j] = a[j * stride];
        for (i = 8; i < n - (n % 8); i += 8)
            for (j = 0; j < 8; j++)
                r[j] += a[(i + j) * stride];
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++)
            res += a[i * stride];
        return res;
    } else {
        long n2 = n / 2;
        n2 -= n2 % 8;
        return an_pairwise_sum(a, n2, stride) + an_pairwise_sum(a + n2 * stride, n - n2, stride);
    }
}

/* np.add.reduce of a float64 array: the identity 0.0, plus the pairwise sum of all values */
AN_MAYBE_UNUSED static double an_np_sum(const double *a, long n, long stride) { return 0.0 + an_pairwise_sum(a, n, stride); }

AN_MAYBE_UNUSED static double an_np_mean(const double *a, long n, long stride) { return an_np_sum(a, n, stride) / (double)n; }

/* np.sort's order: NaNs last, the others ascending (+0.0 and -0.0 in either order: no caller
 * tells them apart) */
AN_MAYBE_UNUSED static int an_np_sort(double *v, long n)
{
    long k, m = 0, nan = 0;
    for (k = 0; k < n; k++) {
        if (isnan(v[k]))
            nan++;
        else
            v[m++] = v[k];
    }
    for (k = m; k < n; k++)
        v[k] = NAN;
    return an_pysort(v, m);
}

#endif
