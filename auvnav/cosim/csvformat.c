/* The rows of results.csv in C: every double as Python's repr(float) writes it, so a file written
 * here is byte for byte the one the Python writer (",".join(map(repr, row))) writes, and reads
 * back bit for bit with any correctly rounding reader (numpy, pandas, fmpy, float()).
 *
 * repr(x) is the shortest decimal that rounds back to x (CPython's dtoa mode 0: the fewest
 * significant digits, and of those the closest to x), laid out by CPython's 'r' format:
 * scientific when the decimal exponent is < -4 or >= 16 ('1e-05', '1.5e+16', at least two
 * exponent digits), else positional with at least one digit after the point ('0.0001', '123.0');
 * '-0.0', 'nan' (any NaN, whatever its sign), 'inf', '-inf'.
 *
 * The shortest digits come from Ryu (Ulf Adams, "Ryu: fast float-to-string conversion", PLDI
 * 2018), vendored unmodified in ryu/ with its licence (Apache-2.0 or BSL-1.0, ryu/README.md): a
 * proven shortest-digits algorithm is not something to hand-write. Its d2s.c is included into
 * this file (not compiled on its own) for its static d2d() and d2d_small_int(), which give the
 * digits and exponent before Ryu's own layout ('1E-5'); only CPython's layout is written here.
 *
 * an_format_rows keeps, per column, the last value's bits and text: many outputs are piecewise
 * constant, and a value with the bits of the previous row's is copied, not converted again. A
 * value that changed is looked for among the same row's earlier columns (the master's rows hold
 * each connected input beside the output it was set from, mostly the same value), first at the
 * column that matched last time: found, its text is copied.
 */
#include "ryu/d2s.c"

#define AN_REPR_MAX 24      /* the longest repr of a double: '-2.2250738585072014e-308' */

typedef struct {
    uint64_t bits;
    uint32_t len;           /* 0: nothing cached yet */
    int32_t twin;           /* 1 + the earlier column of the row that held this value last, 0: none */
    char text[AN_REPR_MAX];
} an_cell;

/* the olength decimal digits of output into result, two at a time (Ryu's to_chars without its
 * decimal point) */
static inline void an_digits(uint64_t output, const uint32_t olength, char *const result)
{
    uint32_t i = 0, output2;
    if ((output >> 32) != 0) {
        const uint64_t q = div1e8(output);
        uint32_t low = (uint32_t)output - 100000000 * (uint32_t)q;
        const uint32_t c = low % 10000, d = (low / 10000) % 10000;
        output = q;
        memcpy(result + olength - 2, DIGIT_TABLE + ((c % 100) << 1), 2);
        memcpy(result + olength - 4, DIGIT_TABLE + ((c / 100) << 1), 2);
        memcpy(result + olength - 6, DIGIT_TABLE + ((d % 100) << 1), 2);
        memcpy(result + olength - 8, DIGIT_TABLE + ((d / 100) << 1), 2);
        i = 8;
    }
    output2 = (uint32_t)output;
    while (output2 >= 10000) {
        const uint32_t c = output2 % 10000;
        output2 /= 10000;
        memcpy(result + olength - i - 2, DIGIT_TABLE + ((c % 100) << 1), 2);
        memcpy(result + olength - i - 4, DIGIT_TABLE + ((c / 100) << 1), 2);
        i += 4;
    }
    if (output2 >= 100) {
        const uint32_t c = (output2 % 100) << 1;
        output2 /= 100;
        memcpy(result + olength - i - 2, DIGIT_TABLE + c, 2);
        i += 2;
    }
    if (output2 >= 10)
        memcpy(result + olength - i - 2, DIGIT_TABLE + (output2 << 1), 2);
    else
        result[0] = (char)('0' + output2);
}

/* repr(f) into out (at least AN_REPR_MAX bytes, no terminating NUL); returns its length */
int an_repr(double f, char *out)
{
    const uint64_t bits = double_to_bits(f);
    const bool sign = (bits >> 63) != 0;
    const uint64_t mant = bits & ((1ull << DOUBLE_MANTISSA_BITS) - 1);
    const uint32_t expo = (uint32_t)((bits >> DOUBLE_MANTISSA_BITS) & ((1u << DOUBLE_EXPONENT_BITS) - 1));
    char digits[20], *p = out;
    floating_decimal_64 v;
    uint64_t m;
    int n, i, decpt;

    if (expo == (1u << DOUBLE_EXPONENT_BITS) - 1) {
        if (mant) {
            memcpy(out, "nan", 3);
            return 3;
        }
        if (sign)
            *p++ = '-';
        memcpy(p, "inf", 3);
        return (int)(p - out) + 3;
    }
    if (sign)
        *p++ = '-';
    if (expo == 0 && mant == 0) {
        memcpy(p, "0.0", 3);
        return (int)(p - out) + 3;
    }
    if (!d2d_small_int(mant, expo, &v))
        v = d2d(mant, expo);
    /* the shortest digits, without trailing zeros (a small integer's are still in its mantissa) */
    m = v.mantissa;
    for (;;) {
        const uint64_t q = div10(m);
        if ((uint32_t)m - 10 * (uint32_t)q != 0)
            break;
        m = q;
        v.exponent++;
    }
    n = (int)decimalLength17(m);
    an_digits(m, (uint32_t)n, digits);
    decpt = v.exponent + n;         /* the value is 0.d1d2...dn x 10^decpt */
    if (decpt <= -4 || decpt > 16) {
        int e = decpt - 1;
        *p++ = digits[0];
        if (n > 1) {
            *p++ = '.';
            memcpy(p, digits + 1, (size_t)(n - 1));
            p += n - 1;
        }
        *p++ = 'e';
        *p++ = e < 0 ? '-' : '+';
        if (e < 0)
            e = -e;
        if (e >= 100) {
            *p++ = (char)('0' + e / 100);
            e %= 100;
        }
        *p++ = (char)('0' + e / 10);
        *p++ = (char)('0' + e % 10);
    } else if (decpt <= 0) {
        *p++ = '0';
        *p++ = '.';
        for (i = decpt; i < 0; i++)
            *p++ = '0';
        memcpy(p, digits, (size_t)n);
        p += n;
    } else if (decpt < n) {
        memcpy(p, digits, (size_t)decpt);
        p += decpt;
        *p++ = '.';
        memcpy(p, digits + decpt, (size_t)(n - decpt));
        p += n - decpt;
    } else {
        memcpy(p, digits, (size_t)n);
        p += n;
        for (i = n; i < decpt; i++)
            *p++ = '0';
        *p++ = '.';
        *p++ = '0';
    }
    return (int)(p - out);
}

/* bytes needed at most for n rows of width values: each value and its ',' or '\n' */
size_t an_format_capacity(long n, int width)
{
    return (size_t)n * (size_t)width * (AN_REPR_MAX + 1);
}

/* The text of n rows of width doubles (row-major), values joined by ',' and each row ended by
 * '\n', into buf; cache holds width cells (zeroed before the first call, kept between calls).
 * Returns the bytes written, or -1 when cap < an_format_capacity(n, width). */
long an_format_rows(const double *rows, long n, int width, an_cell *cache, char *buf, size_t cap)
{
    char *p = buf;
    long k;
    int j;
    if (n <= 0 || width <= 0)
        return 0;
    if (cap < an_format_capacity(n, width))
        return -1;
    for (k = 0; k < n; k++) {
        const double *row = rows + (size_t)k * (size_t)width;
        for (j = 0; j < width; j++) {
            an_cell *c = &cache[j];
            const uint64_t bits = double_to_bits(row[j]);
            if (c->len == 0 || c->bits != bits) {
                int i = c->twin - 1;
                if (i < 0 || cache[i].bits != bits)
                    for (i = 0; i < j && double_to_bits(row[i]) != bits; i++)
                        ;
                c->bits = bits;
                if (i < j) {                    /* cache[i] holds this row's value of column i */
                    c->twin = i + 1;
                    c->len = cache[i].len;
                    memcpy(c->text, cache[i].text, AN_REPR_MAX);
                } else {
                    c->len = (uint32_t)an_repr(row[j], c->text);
                }
            }
            memcpy(p, c->text, AN_REPR_MAX);    /* a fixed-size copy; the tail is overwritten next */
            p += c->len;
            *p++ = ',';
        }
        p[-1] = '\n';
    }
    return (long)(p - buf);
}
