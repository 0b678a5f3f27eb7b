/* The shared pieces of the native FMUs (fmus/_native/pymath.c, rng.c) as a plain shared library,
 * so tests/test_native_core.py can call them through ctypes and compare them with Python and
 * numpy value by value. Compiled at test time with the FMUs' flags. */

#define AN_NREAL 1
#define AN_NINT 1
#define AN_NBOOL 1
#include "auvnav_native.h"
#include "pymath.c"
#include "rng.c"

struct an_instance {
    int unused;
};

static int an_fail(an_instance *inst, const char *fmt, ...)
{
    (void)inst;
    (void)fmt;
    return AN_FAIL;
}

static void an_warn(an_instance *inst, const char *fmt, ...)
{
    (void)inst;
    (void)fmt;
}

#if defined(__GNUC__)
#define PROBE __attribute__((visibility("default")))
#else
#define PROBE
#endif

/* n samples of default_rng([seed, stream]).standard_normal() */
PROBE void probe_normals(unsigned long long seed, unsigned long long stream, long n, double *out)
{
    an_pcg64 g;
    long k;
    an_pcg64_seed(&g, seed, stream);
    for (k = 0; k < n; k++)
        out[k] = an_normal(&g);
}

/* n samples of default_rng([seed, stream]).random() */
PROBE void probe_uniforms(unsigned long long seed, unsigned long long stream, long n, double *out)
{
    an_pcg64 g;
    long k;
    an_pcg64_seed(&g, seed, stream);
    for (k = 0; k < n; k++)
        out[k] = an_uniform(&g);
}

/* n raw 64-bit outputs of PCG64 seeded by SeedSequence([seed, stream]) */
PROBE void probe_raw(unsigned long long seed, unsigned long long stream, long n, unsigned long long *out)
{
    an_pcg64 g;
    long k;
    an_pcg64_seed(&g, seed, stream);
    for (k = 0; k < n; k++)
        out[k] = an_pcg64_next(&g);
}

PROBE void probe_hypot(long n, const double *x, const double *y, double *out)
{
    long k;
    for (k = 0; k < n; k++)
        out[k] = py_hypot(x[k], y[k]);
}

PROBE void probe_mod(long n, const double *x, const double *w, double *out)
{
    long k;
    for (k = 0; k < n; k++)
        out[k] = py_mod(x[k], w[k]);
}

PROBE void probe_atan2(long n, const double *y, const double *x, double *out)
{
    long k;
    for (k = 0; k < n; k++)
        out[k] = py_atan2(y[k], x[k]);
}

PROBE void probe_radians(long n, const double *x, double *out)
{
    long k;
    for (k = 0; k < n; k++)
        out[k] = py_radians(x[k]);
}

PROBE const char *probe_repr(double x, char *buf, long n) { return an_repr(buf, (size_t)n, x); }
