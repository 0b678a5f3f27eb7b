/* One block of the pool chain for the plain-C floor (benchmarks/c_chain): the twin's own sources
 * (the native FMU's sources/, unpacked) compiled without the FMI glue, with per-step functions
 * that take and give plain doubles. Compiled once per model with -DFLOOR_<MODEL> and
 * -I<that FMU's sources>; the same includes in the same order as the FMU's fmu.c, so the same
 * arithmetic (and the same flags: -std=c99 -O2 -ffp-contract=off).
 *
 * Per block, three ways in:
 *   floor_<m>_step   the component's step (model_step + model_publish, the navigator's NaN
 *                    hold) on its inputs as doubles, its connected outputs as doubles: no FMI,
 *                    no value references, no instance checks;
 *   floor_<m>_dostep the instance's doStep (an_do_step: the infinite/NaN input scans over the
 *                    variable table, the step rule) on inputs written into its value array, no
 *                    FMI glue (no fmi2SetReal/fmi2GetReal, no value-reference lookup);
 *   floor_<m>_scan   the doStep's input scans alone (to measure what they cost);
 *   floor_<m>_new / _set / _init: instantiate, set a parameter by name, initialize (setup time).
 */
#if defined(__clang__) || !defined(__GNUC__)
#pragma STDC FP_CONTRACT OFF
#endif
#include "guid.h"
#include "model_vars.h"
#include "pymath.c"
#include "rng.c"
#include "environment.c"
#include FLOOR_COMPONENT
#include "instance.c"

#define FLOOR_API __attribute__((visibility("default")))

static void an_emit(an_instance *inst, int status, const char *category, const char *message)
{
    (void)inst; (void)status; (void)category; (void)message;
}

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define F(name) CAT(FLOOR_PREFIX, name)

FLOOR_API an_instance *F(_new)(const char *name, double t0, double stop)
{
    an_instance *inst = an_new(name, 0, NULL, NULL);
    if (inst && an_enter_initialization(inst, t0, 1, stop) != AN_STATUS_OK) {
        an_delete(inst);
        return NULL;
    }
    return inst;
}

/* set a variable by name (parameters before init, inputs before init): 0 ok, -1 unknown name */
FLOOR_API int F(_set)(an_instance *inst, const char *name, double value)
{
    int k;
    for (k = 0; k < AN_NVARS; k++) {
        const an_var *var = &AN_VARS[k];
        if (strcmp(var->name, name) != 0)
            continue;
        if (var->type == 'R')
            inst->v.r[var->index] = value;
        else if (var->type == 'I')
            inst->v.i[var->index] = (int)value;
        else if (var->type == 'B')
            inst->v.b[var->index] = value != 0.0;
        else
            return -1;
        inst->dirty = 1;
        return 0;
    }
    return -1;
}

/* the index of a Real variable in the value array, -1 if there is none of that name */
FLOOR_API int F(_real_index)(const char *name)
{
    int k;
    for (k = 0; k < AN_NVARS; k++)
        if (AN_VARS[k].type == 'R' && strcmp(AN_VARS[k].name, name) == 0)
            return AN_VARS[k].index;
    return -1;
}

FLOOR_API double *F(_reals)(an_instance *inst) { return inst->v.r; }

/* exitInitializationMode: 0 ok, else the failure in inst's message */
FLOOR_API int F(_init)(an_instance *inst) { return an_exit_initialization(inst); }
FLOOR_API const char *F(_failure)(an_instance *inst) { return inst->failure; }
FLOOR_API void F(_free)(an_instance *inst) { an_delete(inst); }

/* the instance's input scans alone (what an_do_step and an_tick look for before a step: an
 * infinite input, and a NaN one where the component holds on NaN): nonzero when one is found */
FLOOR_API int F(_scan)(an_instance *inst)
{
    char names[AN_MESSAGE];
    int found = an_infinite_inputs(inst, names, sizeof names / 2);
#ifdef AN_HOLD_ON_NAN
    found |= an_nan_inputs(inst, names, sizeof names) << 1;
#endif
    return found;
}

/* the instance's doStep, inputs already in its value array */
FLOOR_API int F(_dostep)(an_instance *inst, double t, double h) { return an_do_step(inst, t, h); }

/* the component's own step: what an_tick does on a good step, without the instance around it */
static inline int floor_tick(an_instance *inst, double t)
{
    int rc = model_step(inst, &inst->v, &inst->m, &inst->d, t, inst->period);
    model_publish(&inst->m, &inst->v);
    return rc;
}

#if defined(FLOOR_VEHICLE)
/* out: x, y, theta, speed_measured, heading_measured */
FLOOR_API int floor_vehicle_step(an_instance *inst, double t, double *out)
{
    const double *r = inst->v.r;
    int rc = floor_tick(inst, t);
    out[0] = r[AN_R_x];
    out[1] = r[AN_R_y];
    out[2] = r[AN_R_theta];
    out[3] = r[AN_R_speed_measured];
    out[4] = r[AN_R_heading_measured];
    return rc;
}
#elif defined(FLOOR_SONAR)
/* out: range, bearing */
FLOOR_API int floor_sonar_step(an_instance *inst, double t, double x, double y, double theta, double *out)
{
    double *r = inst->v.r;
    int rc;
    r[AN_R_x] = x;
    r[AN_R_y] = y;
    r[AN_R_theta] = theta;
    rc = floor_tick(inst, t);
    out[0] = r[AN_R_range];
    out[1] = r[AN_R_bearing];
    return rc;
}
#elif defined(FLOOR_NAVIGATOR)
/* out: x, y; a NaN input holds the estimate for the step (AN_HOLD_ON_NAN, SlaveBase.nan_inputs) */
FLOOR_API int floor_navigator_step(an_instance *inst, double t, double range, double bearing, double speed,
                                   double heading, double *out)
{
    double *r = inst->v.r;
    int rc = AN_OK;
    r[AN_R_range] = range;
    r[AN_R_bearing] = bearing;
    r[AN_R_speed] = speed;
    r[AN_R_heading] = heading;
    if (!(isnan(range) || isnan(bearing) || isnan(speed) || isnan(heading)))
        rc = floor_tick(inst, t);
    out[0] = r[AN_R_x];
    out[1] = r[AN_R_y];
    return rc;
}
#elif defined(FLOOR_SMOOTHER)
/* out: x, y */
FLOOR_API int floor_smoother_step(an_instance *inst, double t, double x_in, double y_in, double *out)
{
    double *r = inst->v.r;
    int rc;
    r[AN_R_x_in] = x_in;
    r[AN_R_y_in] = y_in;
    rc = floor_tick(inst, t);
    out[0] = r[AN_R_x];
    out[1] = r[AN_R_y];
    return rc;
}
#else
#error "define one of FLOOR_VEHICLE, FLOOR_SONAR, FLOOR_NAVIGATOR, FLOOR_SMOOTHER"
#endif
