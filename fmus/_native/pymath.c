/* Python's float arithmetic where it is not the C library's (CPython 3.11, Objects/floatobject.c
 * and Modules/mathmodule.c), so the components compute what the Python core computes, bit for bit.
 *
 *   py_radians(x)   math.radians: x * (pi / 180)
 *   py_mod(x, w)    x % w for floats: fmod, then the sign of the divisor
 *   py_hypot(x, y)  math.hypot: CPython's own vector norm (scaled, Veltkamp-Dekker squaring,
 *                   compensated sum, one correction of the square root), not libm's hypot
 *   py_atan2(y, x)  math.atan2: the special values first, then libm
 *   py_min(a, b)    min(a, b): a unless b < a
 *
 * math.sin, cos, exp, expm1, tanh, log1p and sqrt are libm's own: the C calls are the same.
 */

static const double AN_PI = 3.14159265358979323846;
static const double AN_DEG2RAD = 3.14159265358979323846 / 180.0;

AN_MAYBE_UNUSED static double py_radians(double deg) { return deg * AN_DEG2RAD; }

AN_MAYBE_UNUSED static double py_mod(double x, double w)
{
    double m = fmod(x, w);
    if (m != 0.0) {                     /* also NaN, as in CPython's "if (mod)" */
        if ((w < 0) != (m < 0))
            m += w;
    } else {
        m = copysign(0.0, w);
    }
    return m;
}

AN_MAYBE_UNUSED static double py_min(double a, double b) { return b < a ? b : a; }

AN_MAYBE_UNUSED static double py_atan2(double y, double x)
{
    if (isnan(x) || isnan(y))
        return NAN;
    if (isinf(y)) {
        if (isinf(x))
            return copysign(copysign(1.0, x) == 1.0 ? 0.25 * AN_PI : 0.75 * AN_PI, y);
        return copysign(0.5 * AN_PI, y);
    }
    if (isinf(x) || y == 0.0)
        return copysign(copysign(1.0, x) == 1.0 ? 0.0 : AN_PI, y);
    return atan2(y, x);
}

/* sqrt(a^2 + b^2) for a, b >= 0 finite, max = the larger, as CPython 3.11's vector_norm */
AN_MAYBE_UNUSED static double an_vector_norm2(double a, double b, double max)
{
    const double T27 = 134217729.0;     /* 2^27 + 1, the Veltkamp splitter */
    double vec[2], csum = 1.0, frac1 = 0.0, frac2 = 0.0, frac3 = 0.0;
    double x, t, hi, lo, h, scale, oldcsum;
    int max_e, i;

    vec[0] = a;
    vec[1] = b;
    frexp(max, &max_e);
    if (max_e >= -1023) {
        scale = ldexp(1.0, -max_e);
        for (i = 0; i < 2; i++) {
            x = vec[i] * scale;         /* lossless scaling */
            t = x * T27;
            hi = t - (t - x);
            lo = x - hi;
            x = hi * hi;
            oldcsum = csum;
            csum += x;
            frac1 += (oldcsum - csum) + x;
            x = 2.0 * hi * lo;
            oldcsum = csum;
            csum += x;
            frac2 += (oldcsum - csum) + x;
            frac3 += lo * lo;
        }
        h = sqrt(csum - 1.0 + (frac1 + frac2 + frac3));
        x = h;
        t = x * T27;
        hi = t - (t - x);
        lo = x - hi;
        x = -hi * hi;
        oldcsum = csum;
        csum += x;
        frac1 += (oldcsum - csum) + x;
        x = -2.0 * hi * lo;
        oldcsum = csum;
        csum += x;
        frac2 += (oldcsum - csum) + x;
        x = -lo * lo;
        oldcsum = csum;
        csum += x;
        frac3 += (oldcsum - csum) + x;
        x = csum - 1.0 + (frac1 + frac2 + frac3);
        return (h + x / (2.0 * h)) / scale;
    }
    /* max_e < -1023: ldexp(1.0, -max_e) would overflow, divide by max instead */
    for (i = 0; i < 2; i++) {
        x = vec[i] / max;
        x = x * x;
        oldcsum = csum;
        csum += x;
        frac1 += (oldcsum - csum) + x;
    }
    return max * sqrt(csum - 1.0 + frac1);
}

AN_MAYBE_UNUSED static double py_hypot(double x, double y)
{
    double a = fabs(x), b = fabs(y), max = 0.0;
    if (a > max)
        max = a;
    if (b > max)
        max = b;
    if (isinf(max))
        return max;
    if (isnan(a) || isnan(b))
        return NAN;
    if (max == 0.0)
        return max;
    return an_vector_norm2(a, b, max);
}

/* Python's repr() of a float: the shortest decimal that reads back to the same double, written
 * positionally for exponents -4..15 (with ".0" for whole numbers), else as d.ddde+XX; "inf", "nan" */
static const char *an_repr(char *buf, size_t n, double x)
{
    int prec, exponent = 0;
    char *e;
    if (isnan(x)) {
        snprintf(buf, n, "nan");
        return buf;
    }
    if (isinf(x)) {
        snprintf(buf, n, x > 0 ? "inf" : "-inf");
        return buf;
    }
    for (prec = 1; prec <= 17; prec++) {
        snprintf(buf, n, "%.*e", prec - 1, x);
        if (strtod(buf, NULL) == x)
            break;
    }
    e = strchr(buf, 'e');
    if (e)
        exponent = atoi(e + 1);
    if (x == 0.0 || (exponent >= -4 && exponent < 16)) {
        int decimals = prec - 1 - exponent;
        snprintf(buf, n, "%.*f", decimals > 0 ? decimals : 0, x);
        if (!strchr(buf, '.')) {
            size_t len = strlen(buf);
            if (len + 2 < n) {
                buf[len] = '.';
                buf[len + 1] = '0';
                buf[len + 2] = '\0';
            }
        }
    }
    return buf;
}
