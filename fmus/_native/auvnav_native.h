/* auvnav native FMUs: what the component files and the FMI glue share.
 *
 * Each FMU is ONE translation unit: the generated fmu.c includes model_vars.h (the variables of
 * the FMU's modelDescription.xml), the shared pieces (pymath.c, rng.c, environment.c), the
 * component (e.g. vehicle.c), the instance logic (instance.c) and the FMI 2 or FMI 3 glue.
 * Every function except the FMI API is static, so two auvnav FMUs in one process never bind to
 * each other's symbols, whatever flags a host loads them with.
 *
 * Floating point: the components repeat the Python core's operations in the same order; the
 * build uses -std=c99 -O2 -ffp-contract=off (no fused multiply-add, no reassociation). The
 * components compute in double only, so what matters of FLT_EVAL_METHOD (C99 5.2.4.2.2; C23 and
 * ISO/IEC TS 18661-3 for the values beyond 2) is whether it widens double arithmetic:
 *    0   every type in its own precision                            double as double: accepted
 *    1   float and double in double                                 double as double: accepted
 *    16, 32, 64   the types narrower than _Float16 / _Float32 / _Float64 in it, the others in
 *                 their own (16: gcc's value where AVX512-FP16 computes _Float16 natively)
 *                                                                   double as double: accepted
 *    33  up to _Float32x in _Float32x: accepted where _Float32x has double's format
 *    2, 65, 128, 129   double in long double / _Float64x / _Float128 / _Float128x: refused
 *    -1  indeterminable (e.g. clang's -ffast-math): refused
 * A refused value rounds differently from Python's doubles; AN_ALLOW_EXCESS_PRECISION builds
 * anyway. The guard reads AN_FLT_EVAL_METHOD (default FLT_EVAL_METHOD), so a test can try
 * every value.
 */
#ifndef AUVNAV_NATIVE_H
#define AUVNAV_NATIVE_H

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef AN_FLT_EVAL_METHOD
#if defined(FLT_EVAL_METHOD)
#define AN_FLT_EVAL_METHOD FLT_EVAL_METHOD
#elif defined(__FLT_EVAL_METHOD__)
#define AN_FLT_EVAL_METHOD __FLT_EVAL_METHOD__
#endif
#endif
#if defined(AN_FLT_EVAL_METHOD) && !defined(AN_ALLOW_EXCESS_PRECISION)
#if AN_FLT_EVAL_METHOD == 0 || AN_FLT_EVAL_METHOD == 1 || AN_FLT_EVAL_METHOD == 16 || AN_FLT_EVAL_METHOD == 32 \
    || AN_FLT_EVAL_METHOD == 64
/* double arithmetic in double */
#elif AN_FLT_EVAL_METHOD == 33 && defined(__FLT32X_MANT_DIG__) && defined(__FLT32X_MAX_EXP__) \
    && __FLT32X_MANT_DIG__ == DBL_MANT_DIG && __FLT32X_MAX_EXP__ == DBL_MAX_EXP
/* _Float32x is double */
#elif AN_FLT_EVAL_METHOD == 2
#error "FLT_EVAL_METHOD is 2: double arithmetic is evaluated in long double (x87 extended precision), so results would not equal the Python FMUs'; build for SSE2 (e.g. -msse2 -mfpmath=sse) or define AN_ALLOW_EXCESS_PRECISION"
#elif AN_FLT_EVAL_METHOD == 33 || AN_FLT_EVAL_METHOD == 65 || AN_FLT_EVAL_METHOD == 128 || AN_FLT_EVAL_METHOD == 129
#error "FLT_EVAL_METHOD is 33, 65, 128 or 129: double arithmetic is evaluated in a wider type (_Float32x, _Float64x, _Float128 or _Float128x), so results would not equal the Python FMUs'; build without it or define AN_ALLOW_EXCESS_PRECISION"
#elif AN_FLT_EVAL_METHOD == -1
#error "FLT_EVAL_METHOD is -1: the precision of double arithmetic is indeterminable (e.g. -ffast-math), so results would not equal the Python FMUs'; build without such flags or define AN_ALLOW_EXCESS_PRECISION"
#else
#error "FLT_EVAL_METHOD has a value this guard does not know (C99, C23 and TS 18661-3 define -1, 0, 1, 2, 16, 32, 33, 64, 65, 128, 129): it cannot tell whether double arithmetic is widened; define AN_ALLOW_EXCESS_PRECISION to build anyway"
#endif
#endif

/* shared functions a component may not use (no -Wunused-function warning for them) */
#if defined(__GNUC__) || defined(__clang__)
#define AN_MAYBE_UNUSED __attribute__((unused))
#else
#define AN_MAYBE_UNUSED
#endif

/* one variable of the model description (model_vars.h has the table) */
typedef struct {
    unsigned int vr;
    char type;          /* 'R' Real / Float64, 'I' Integer / Int32, 'B' Boolean, 'S' String */
    int index;          /* position in the type's value array */
    char causality;     /* 'p' parameter, 'i' input, 'o' output, 'n' independent (FMI 3 time) */
    char variability;   /* 'f' fixed, 't' tunable, 'd' discrete, 'c' continuous */
    const char *name;
    double start;
    int has_min;
    double min;
    int has_max;
    double max;
    const char *start_string;   /* 'S': the start value (FMI 2 start="", FMI 3 <Start value="">) */
} an_var;

#ifndef AN_NSTRING
#define AN_NSTRING 0
#endif
/* the longest String value, terminating NUL included (PATH_MAX on Linux): a longer one is
 * refused by fmi2SetString / fmi3SetString with Error, the value unchanged */
#define AN_STRING_MAX 4096

/* the values of every variable, by type (Strings inline, so an FMU state holds them) */
typedef struct {
    double r[AN_NREAL > 0 ? AN_NREAL : 1];
    int i[AN_NINT > 0 ? AN_NINT : 1];
    int b[AN_NBOOL > 0 ? AN_NBOOL : 1];
#if AN_NSTRING > 0
    char s[AN_NSTRING][AN_STRING_MAX];
#endif
} an_values;

typedef struct an_instance an_instance;

/* held(name) of the Python slaves (the navigators' border point): the Real output at index keeps
 * its last value while the component's value x is NaN */
AN_MAYBE_UNUSED static void an_publish_held(an_values *v, int index, double x)
{
    if (!isnan(x))
        v->r[index] = x;
}

#define AN_OK 0
#define AN_FAIL 3

/* a component's AN_STEP_RULE (instance.c): how doStep treats its sample_period parameter */
#define AN_STEP_REFUSE 1        /* only steps of one period, others refused */
#define AN_STEP_SUBSTEP 2       /* whole periods inside any step, the remainder carried */

/* Report why setup or a step failed (printf format); returns AN_FAIL. The instance logs it with
 * Error status where the FMI call fails. */
static int an_fail(an_instance *inst, const char *fmt, ...);
/* Log a warning (category logStatusWarning). */
static void an_warn(an_instance *inst, const char *fmt, ...);
/* Python's repr() of a float, as the core's error messages write values ("0.0", "1e-05", "nan"). */
static const char *an_repr(char *buf, size_t n, double x);
/* The start time of the experiment (fmi2SetupExperiment / fmi3EnterInitializationMode). */
AN_MAYBE_UNUSED static double an_start_time(const an_instance *inst);
/* The FMU's resources folder as a file system path (fmi2Instantiate's fmuResourceLocation, a
 * file: URI percent-decoded; fmi3Instantiate*'s resourcePath), "" when the host gave none. */
AN_MAYBE_UNUSED static const char *an_resources(const an_instance *inst);

#define AN_REPR(x) an_repr((char[40]){0}, 40, (x))

#endif
