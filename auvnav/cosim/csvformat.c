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
 * column that matched last time: found, its text is copied. A column whose search found nothing
 * (a value of its own, an output) is not searched again for its next 63 changes. None of this
 * changes the text, only how often it is made.
 *
 * The digits are written eight at a time by multiplications (an_eight), and laid out by copies
 * of a fixed size that run past the text into room the caller leaves (AN_REPR_ROOM): no call to
 * memcpy of a variable length per value.
 */
#include "ryu/d2s.c"

#define AN_REPR_MAX 24      /* the longest repr of a double: '-2.2250738585072014e-308' */
#define AN_REPR_ROOM 40     /* bytes an_repr may write: fixed-size copies run past the text */

typedef struct {
    uint64_t bits;
    uint32_t len;           /* 0: nothing cached yet */
    int32_t twin;           /* 1 + the earlier column of the row that held this value last, 0: none */
    uint32_t alone;         /* changes left before the next search for a twin (one failed) */
    char text[AN_REPR_MAX];
} an_cell;

/* the 8 decimal digits of v < 10^8 (leading zeros kept) as 8 ASCII bytes in memory order, two
 * lanes of 4 digits split into pairs, then into digits, by multiplications (SWAR): v / 100 as
 * (v * 5243) >> 19 (exact below 43699), v / 10 as (v * 103) >> 10 (exact below 179) */
static inline void an_eight(uint32_t v, char *out)
{
    uint64_t x = (uint64_t)(v / 10000) | ((uint64_t)(v % 10000) << 32);
    uint64_t q = ((x * 5243) >> 19) & 0x0000007F0000007FULL;
    x = (x << 16) - q * 6553599;        /* per 32-bit lane: its first two digits low, its last two high */
    q = ((x * 103) >> 10) & 0x000F000F000F000FULL;
    x = (x << 8) - q * 2559;            /* per 16-bit lane: the tens low, the units high */
    x |= 0x3030303030303030ULL;
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    x = __builtin_bswap64(x);
#endif
    memcpy(out, &x, 8);
}

/* repr(f) into out (at least AN_REPR_ROOM bytes: the text, then bytes it may overwrite; no
 * terminating NUL); returns the text's length (at most AN_REPR_MAX). Static, so that it is
 * inlined into an_format_rows in the shared library too; an_repr is its exported name. */
static inline int an_repr_text(double f, char *out)
{
    const uint64_t bits = double_to_bits(f);
    const bool sign = (bits >> 63) != 0;
    const uint64_t mant = bits & ((1ull << DOUBLE_MANTISSA_BITS) - 1);
    const uint32_t expo = (uint32_t)((bits >> DOUBLE_MANTISSA_BITS) & ((1u << DOUBLE_EXPONENT_BITS) - 1));
    char digits[40], *p = out;
    const char *d;
    floating_decimal_64 v;
    uint64_t m, r;
    int n, decpt;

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
    /* all 17 places of m (< 10^17), leading zeros kept: its n digits are the last n of them */
    r = m % 100000000u;
    m /= 100000000u;
    digits[0] = (char)('0' + (int)(m / 100000000u));
    an_eight((uint32_t)(m % 100000000u), digits + 1);
    an_eight((uint32_t)r, digits + 9);
    d = digits + 17 - n;
    decpt = v.exponent + n;         /* the value is 0.d1d2...dn x 10^decpt */
    /* the copies below are of a fixed 16 or 17 bytes (no call), running past the text into
     * bytes that a later write, or the caller, overwrites */
    if (decpt <= -4 || decpt > 16) {
        int e = decpt - 1;
        *p++ = d[0];
        if (n > 1) {
            *p = '.';
            memcpy(p + 1, d + 1, 16);
            p += n;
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
    } else if (decpt <= 0) {        /* 0.ddd, 0.0ddd, 0.00ddd, 0.000ddd */
        memcpy(p, "0.000", 5);
        memcpy(p + 2 - decpt, d, 17);
        p += 2 - decpt + n;
    } else if (decpt < n) {         /* dd.ddd */
        memcpy(p, d, 16);
        memcpy(p + decpt + 1, d + decpt, 17);
        p[decpt] = '.';
        p += n + 1;
    } else {                        /* ddd00.0 */
        memcpy(p, d, 17);
        memcpy(p + n, "0000000000000000", 16);
        p[decpt] = '.';
        p[decpt + 1] = '0';
        p += decpt + 2;
    }
    return (int)(p - out);
}

int an_repr(double f, char *out)
{
    return an_repr_text(f, out);
}

/* bytes of one cached cell (the caller allocates width of them) */
size_t an_cell_size(void)
{
    return sizeof(an_cell);
}

/* bytes needed at most for n rows of width values: each value and its ',' or '\n', and the
 * room the last value's fixed-size copies run past it */
size_t an_format_capacity(long n, int width)
{
    return (size_t)n * (size_t)width * (AN_REPR_MAX + 1) + AN_REPR_ROOM;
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
                c->bits = bits;
                if (i < 0 || cache[i].bits != bits) {
                    i = j;
                    if (c->alone)           /* no twin the last time: not looked for again yet */
                        c->alone--;
                    else {
                        for (i = 0; i < j && double_to_bits(row[i]) != bits; i++)
                            ;
                        if (i == j)
                            c->alone = 63;
                    }
                }
                if (i < j) {                /* cache[i] holds this row's value of column i */
                    c->twin = i + 1;
                    c->len = cache[i].len;
                    memcpy(c->text, cache[i].text, AN_REPR_MAX);
                } else {                    /* written in place, then kept */
                    c->len = (uint32_t)an_repr_text(row[j], p);
                    memcpy(c->text, p, AN_REPR_MAX);
                    p += c->len;
                    *p++ = ',';
                    continue;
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
