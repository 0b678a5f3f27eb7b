/* auvnav native FMUs: what the component files and the FMI glue share.
 *
 * Each FMU is ONE translation unit: the generated fmu.c includes model_vars.h (the variables of
 * the FMU's modelDescription.xml), the shared pieces (pymath.c, rng.c, environment.c), the
 * component (e.g. vehicle.c), the instance logic (instance.c) and the FMI 2 or FMI 3 glue.
 * Every function except the FMI API is static, so two auvnav FMUs in one process never bind to
 * each other's symbols, whatever flags a host loads them with.
 *
 * Floating point: the components repeat the Python core's operations in the same order; the
 * build uses -std=c99 -O2 -ffp-contract=off (no fused multiply-add, no reassociation). A
 * platform that evaluates doubles in extended precision (x87, FLT_EVAL_METHOD != 0) would
 * round differently, so it is refused unless AN_ALLOW_EXCESS_PRECISION is defined.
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

#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD != 0 && !defined(AN_ALLOW_EXCESS_PRECISION)
#error "doubles are evaluated in extended precision here (FLT_EVAL_METHOD != 0): results would not equal the Python FMUs; build for SSE2 (e.g. -msse2 -mfpmath=sse) or define AN_ALLOW_EXCESS_PRECISION"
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
    char type;          /* 'R' Real / Float64, 'I' Integer / Int32, 'B' Boolean */
    int index;          /* position in the type's value array */
    char causality;     /* 'p' parameter, 'i' input, 'o' output, 'n' independent (FMI 3 time) */
    char variability;   /* 'f' fixed, 't' tunable, 'd' discrete, 'c' continuous */
    const char *name;
    double start;
    int has_min;
    double min;
    int has_max;
    double max;
} an_var;

/* the values of every variable, by type */
typedef struct {
    double r[AN_NREAL > 0 ? AN_NREAL : 1];
    int i[AN_NINT > 0 ? AN_NINT : 1];
    int b[AN_NBOOL > 0 ? AN_NBOOL : 1];
} an_values;

typedef struct an_instance an_instance;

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

#define AN_REPR(x) an_repr((char[40]){0}, 40, (x))

#endif
