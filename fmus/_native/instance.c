/* One FMU instance: its values, the component's state, the mode it is in, logging, variable
 * access by value reference and FMU states. What the FMI 2 and FMI 3 glue share; each glue
 * supplies an_emit (the host's logger) and maps its calls and statuses onto these functions.
 *
 * Behaviour (the same in FMI 2 and FMI 3):
 *  - Outputs are right whenever a host may read them: in Initialization Mode a read after any
 *    set computes the component's initial state from the current parameters and inputs (the
 *    same setup exitInitializationMode runs), so outputs follow the parameters before any step.
 *  - exitInitializationMode refuses parameters outside the model description's min/max, NaN
 *    parameters and whatever the component's own checks refuse (lambda > 0, ...): Error status,
 *    the reason logged with category logStatusError. Errors are logged even with logging off.
 *  - A failed setup or step is sticky: every later doStep is refused with the reason, until
 *    fmi*Reset or a FMU state from before the failure is set.
 *  - A NaN on an input of a component that holds on NaN (the navigator) holds its state for the
 *    step and logs a warning (the first ten, then one in a thousand), as SlaveBase.nan_inputs.
 *  - An infinite Real input (any component) refuses the doStep with Discard and the reason
 *    logged (Error category), before anything is computed: the state stays as it was, the
 *    refusal is not sticky, and a later doStep with finite inputs goes on from that state, as
 *    SlaveBase.do_step.
 *  - The communication step, as SlaveBase.do_step with the sample_period parameter: a component
 *    with AN_STEP_RULE AN_STEP_REFUSE (canHandleVariableCommunicationStepSize="false") takes only
 *    doSteps within AN_STEP_TOLERANCE of sample_period and hands the component the nominal period;
 *    any other step is refused with Error, the reason (naming sample_period) logged, and the
 *    refusal is sticky. AN_STEP_SUBSTEP advances whole periods inside a doStep of any size and
 *    carries the remainder: tick k at t_first + k sample_period, t_first the time of the first
 *    doStep, ticks done floor((t + h - t_first) / sample_period + 1e-6); the outputs show the
 *    state after the last whole tick. (period, ticks, t_first) are part of the FMU state. A doStep
 *    that would advance more than AN_MAX_TICKS periods is refused.
 *  - Calls in the wrong mode, unknown value references and NULL arrays are refused with Error and
 *    a logged reason; nothing a host passes can crash the instance. Variables are read from
 *    Initialization Mode on (FMI 2.0 4.2.4, FMI 3.0 the same): a get in Instantiated is refused.
 */

/* |h - sample_period| [s] a refusing component still takes as one period (hosts that count time
 * in integer nanoseconds hand over h off by about 1e-14 s), SlaveBase's STEP_TOLERANCE */
#define AN_STEP_TOLERANCE 1e-9
/* the most periods one doStep may advance (AN_STEP_SUBSTEP): 10^7, 62 hours of 0.0225 s pings and
 * about a second of work; a longer doStep (the Python FMU would spend hours in it) is refused */
#define AN_MAX_TICKS 1e7

#if defined(AN_STEP_RULE) && !defined(AN_R_sample_period)
#error "a component with AN_STEP_RULE needs the sample_period parameter in its model description"
#endif

typedef void (*an_fnptr)(void);

#define AN_MODE_INSTANTIATED 0
#define AN_MODE_INIT 1
#define AN_MODE_STEP 2
#define AN_MODE_TERMINATED 3
#define AN_MODE_FAILED 4

#define AN_STATUS_OK 0
#define AN_STATUS_WARNING 1
#define AN_STATUS_DISCARD 2
#define AN_STATUS_ERROR 3
#define AN_STATUS_FATAL 4

#define AN_NCATEGORIES 5
static const char *const AN_CATEGORIES[AN_NCATEGORIES] = {
    "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"};

/* the longest message (a longer one is cut): a Playback's refusal names its log file and line */
#define AN_MESSAGE 4096

struct an_instance {
    char *name;
    char *resources;                /* the resources folder, a path ("" if the host gave none) */
    void *host_env;
    an_fnptr host_logger;
    int logging_on;
    int category_on[AN_NCATEGORIES];
    int mode;
    double time, start_time, stop_time;
    int dirty;                      /* a value was set in Initialization Mode since the last setup */
    int setup_ok;                   /* the last setup succeeded (the outputs are its) */
    unsigned long nan_warnings;
    char failure[AN_MESSAGE];       /* why the last setup or step failed */
    double period;                  /* sample_period at the last setup (AN_STEP_RULE) */
    long long ticks;                /* whole periods done (AN_STEP_SUBSTEP) */
    int has_t_first;
    double t_first;                 /* time of the first doStep (AN_STEP_SUBSTEP) */
    int n_real_in;                  /* the Real inputs' positions in v.r, for the per-step scans */
    int real_in[AN_NVARS > 0 ? AN_NVARS : 1];
    an_values v;
    an_model m;
    an_dyn d;
};

static void an_emit(an_instance *inst, int status, const char *category, const char *message);

static const char *an_mode_name(int mode)
{
    static const char *const names[] = {"Instantiated", "Initialization Mode", "Step Mode", "Terminated",
                                        "failed (after an error)"};
    return mode >= 0 && mode <= AN_MODE_FAILED ? names[mode] : "unknown";
}

/* ------------------------------------------------------------------ logging */

static int an_category_index(const char *category)
{
    int k;
    for (k = 0; k < AN_NCATEGORIES; k++)
        if (category && strcmp(category, AN_CATEGORIES[k]) == 0)
            return k;
    return -1;
}

/* the host's logger formats like printf: double every '%' */
static void an_log(an_instance *inst, int status, const char *category, const char *message)
{
    char escaped[2 * AN_MESSAGE + 1];
    size_t i, j = 0;
    int k = an_category_index(category);
    if (!inst || !inst->host_logger)
        return;
    if (status < AN_STATUS_ERROR) {
        if (!inst->logging_on || (k >= 0 && !inst->category_on[k] && !inst->category_on[4]))
            return;
    }
    for (i = 0; message[i] && j + 2 < sizeof escaped; i++) {
        if (message[i] == '%')
            escaped[j++] = '%';
        escaped[j++] = message[i];
    }
    escaped[j] = '\0';
    an_emit(inst, status, category, escaped);
}

static void an_logv(an_instance *inst, int status, const char *category, const char *fmt, va_list ap)
{
    char message[AN_MESSAGE];
    vsnprintf(message, sizeof message, fmt, ap);
    an_log(inst, status, category, message);
}

static void an_error(an_instance *inst, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    an_logv(inst, AN_STATUS_ERROR, "logStatusError", fmt, ap);
    va_end(ap);
}

AN_MAYBE_UNUSED static void an_warn(an_instance *inst, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    an_logv(inst, AN_STATUS_WARNING, "logStatusWarning", fmt, ap);
    va_end(ap);
}

static int an_fail(an_instance *inst, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(inst->failure, sizeof inst->failure, fmt, ap);
    va_end(ap);
    return AN_FAIL;
}

static int an_set_debug_logging(an_instance *inst, int on, size_t n, const char *const categories[])
{
    size_t i;
    int k;
    if (n > 0 && !categories) {
        an_error(inst, "%s: SetDebugLogging: %lu categories but no array", inst->name, (unsigned long)n);
        return AN_STATUS_ERROR;
    }
    for (i = 0; i < n; i++) {
        if (an_category_index(categories[i]) < 0) {
            an_error(inst, "%s: SetDebugLogging: unknown log category '%s' (known: logStatusWarning, "
                     "logStatusDiscard, logStatusError, logStatusFatal, logAll)", inst->name,
                     categories[i] ? categories[i] : "(null)");
            return AN_STATUS_ERROR;
        }
    }
    inst->logging_on = on;
    for (k = 0; k < AN_NCATEGORIES; k++)
        inst->category_on[k] = n == 0;
    for (i = 0; i < n; i++)
        inst->category_on[an_category_index(categories[i])] = 1;
    return AN_STATUS_OK;
}

/* ------------------------------------------------------------------ life cycle */

static void an_values_start(an_values *v)
{
    int k;
    memset(v, 0, sizeof *v);
    for (k = 0; k < AN_NVARS; k++) {
        const an_var *var = &AN_VARS[k];
        if (var->type == 'R')
            v->r[var->index] = var->start;
        else if (var->type == 'I')
            v->i[var->index] = (int)var->start;
#if AN_NSTRING > 0
        else if (var->type == 'S')
            snprintf(v->s[var->index], AN_STRING_MAX, "%s", var->start_string ? var->start_string : "");
#endif
        else
            v->b[var->index] = var->start != 0.0;
    }
#ifdef AN_START_VALUES
    AN_START_VALUES(v);     /* outputs the setup may leave as they are (the component says which) */
#endif
}

static an_instance *an_new(const char *name, int logging_on, void *env, an_fnptr logger)
{
    an_instance *inst = (an_instance *)calloc(1, sizeof *inst);
    size_t n;
    int k;
    if (!inst)
        return NULL;
    if (!name)
        name = "";
    n = strlen(name) + 1;
    inst->name = (char *)malloc(n);
    if (!inst->name) {
        free(inst);
        return NULL;
    }
    memcpy(inst->name, name, n);
    for (k = 0; k < AN_NVARS; k++)
        if (AN_VARS[k].causality == 'i' && AN_VARS[k].type == 'R')
            inst->real_in[inst->n_real_in++] = AN_VARS[k].index;
    inst->host_env = env;
    inst->host_logger = logger;
    an_set_debug_logging(inst, logging_on, 0, NULL);
    an_values_start(&inst->v);
    inst->mode = AN_MODE_INSTANTIATED;
    inst->dirty = 1;
    return inst;
}

static void an_reset(an_instance *inst)
{
    model_free(&inst->d);
    memset(&inst->d, 0, sizeof inst->d);
    memset(&inst->m, 0, sizeof inst->m);
    an_values_start(&inst->v);
    inst->mode = AN_MODE_INSTANTIATED;
    inst->time = inst->start_time = inst->stop_time = 0.0;
    inst->dirty = 1;
    inst->setup_ok = 0;
    inst->nan_warnings = 0;
    inst->failure[0] = '\0';
    inst->period = 0.0;
    inst->ticks = 0;
    inst->has_t_first = 0;
    inst->t_first = 0.0;
}

static void an_delete(an_instance *inst)
{
    if (!inst)
        return;
    model_free(&inst->d);
    free(inst->resources);
    free(inst->name);
    free(inst);
}

/* refuse a call outside the modes it is allowed in (a bit mask of modes) */
static int an_allowed(an_instance *inst, const char *call, int modes)
{
    if (modes & (1 << inst->mode))
        return 1;
    if (inst->mode == AN_MODE_FAILED)
        an_error(inst, "%s: %s refused: the instance failed earlier: %s", inst->name, call, inst->failure);
    else
        an_error(inst, "%s: %s is not allowed in %s", inst->name, call, an_mode_name(inst->mode));
    return 0;
}

#define AN_IN(mode) (1 << (mode))

/* ------------------------------------------------------------------ setup */

/* the model description's min/max and no NaN, for every parameter */
static int an_check_parameters(an_instance *inst)
{
    int k;
    for (k = 0; k < AN_NVARS; k++) {
        const an_var *var = &AN_VARS[k];
        double value;
        if (var->causality != 'p' || var->type == 'B' || var->type == 'S')
            continue;
        value = var->type == 'R' ? inst->v.r[var->index] : (double)inst->v.i[var->index];
        if (isnan(value))
            return an_fail(inst, "parameter %s is NaN: a number is expected", var->name);
        if (var->has_min && value < var->min) {
            if (var->type == 'I')
                return an_fail(inst, "parameter %s = %d is below its minimum %d (modelDescription.xml)", var->name,
                               inst->v.i[var->index], (int)var->min);
            return an_fail(inst, "parameter %s = %s is below its minimum %s (modelDescription.xml)", var->name,
                           AN_REPR(value), AN_REPR(var->min));
        }
        if (var->has_max && value > var->max) {
            if (var->type == 'I')
                return an_fail(inst, "parameter %s = %d is above its maximum %d (modelDescription.xml)", var->name,
                               inst->v.i[var->index], (int)var->max);
            return an_fail(inst, "parameter %s = %s is above its maximum %s (modelDescription.xml)", var->name,
                           AN_REPR(value), AN_REPR(var->max));
        }
    }
    return AN_OK;
}

/* build the component from the current values; on success the outputs are its initial ones */
static int an_setup(an_instance *inst)
{
    int rc;
    inst->failure[0] = '\0';
    rc = an_check_parameters(inst);
#ifdef AN_STEP_RULE
    if (rc == AN_OK) {                          /* SlaveBase.setup: the period before the core */
        double period = inst->v.r[AN_R_sample_period];
        if (!(isfinite(period) && period > 0.0))
            rc = an_fail(inst, "sample_period must be > 0 s, got %s", AN_REPR(period));
        else
            inst->period = period;
        inst->ticks = 0;
        inst->has_t_first = 0;
        inst->t_first = 0.0;
    }
#endif
    if (rc == AN_OK)
        rc = model_setup(inst, &inst->v, &inst->m, &inst->d);
    if (rc == AN_OK)
        model_publish(&inst->m, &inst->v);
    inst->setup_ok = rc == AN_OK;
    inst->dirty = 0;
    return rc;
}

/* in Initialization Mode, before a read: the outputs of the current parameters and inputs */
static void an_refresh(an_instance *inst)
{
    if (inst->mode == AN_MODE_INIT && inst->dirty)
        an_setup(inst);
}

AN_MAYBE_UNUSED static double an_start_time(const an_instance *inst)
{
    return inst->start_time;
}

AN_MAYBE_UNUSED static const char *an_resources(const an_instance *inst)
{
    return inst->resources ? inst->resources : "";
}

static int an_hex(int c)
{
    return c >= '0' && c <= '9' ? c - '0' : (c >= 'a' && c <= 'f' ? c - 'a' + 10 : (c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1));
}

/* keep the resources folder: FMI 2 a URI (file:///path, file://localhost/path or file:/path,
 * percent-decoded; another scheme or host gives ""), FMI 3 a path as it is; 0 out of memory */
static int an_set_resources(an_instance *inst, const char *location, int uri)
{
    size_t n = location ? strlen(location) : 0, i, j = 0;
    const char *p = location ? location : "";
    char *out;
    if (uri) {
        if (strncmp(p, "file:", 5) != 0) {
            p = "";
        } else {
            p += 5;
            if (strncmp(p, "//", 2) == 0) {
                p += 2;
                if (strncmp(p, "localhost/", 10) == 0)
                    p += 9;
                else if (*p != '/')
                    p = "";             /* a host other than this one */
            }
        }
        n = strlen(p);
    }
    out = (char *)malloc(n + 1);
    if (!out)
        return 0;
    for (i = 0; i < n; i++) {
        if (uri && p[i] == '%' && an_hex(p[i + 1]) >= 0 && an_hex(p[i + 2]) >= 0) {
            out[j++] = (char)(an_hex(p[i + 1]) * 16 + an_hex(p[i + 2]));
            i += 2;
        } else {
            out[j++] = p[i];
        }
    }
    out[j] = '\0';
    free(inst->resources);
    inst->resources = out;
    return 1;
}

static int an_enter_initialization(an_instance *inst, double start, int stop_defined, double stop)
{
    if (!an_allowed(inst, "EnterInitializationMode", AN_IN(AN_MODE_INSTANTIATED)))
        return AN_STATUS_ERROR;
    inst->start_time = start;
    inst->stop_time = stop_defined ? stop : INFINITY;
    inst->time = start;
    inst->mode = AN_MODE_INIT;
    inst->dirty = 1;
    return AN_STATUS_OK;
}

static int an_exit_initialization(an_instance *inst)
{
    if (!an_allowed(inst, "ExitInitializationMode", AN_IN(AN_MODE_INIT)))
        return AN_STATUS_ERROR;
    if (an_setup(inst) != AN_OK) {
        char reason[AN_MESSAGE];
        memcpy(reason, inst->failure, sizeof reason);
        snprintf(inst->failure, sizeof inst->failure, "setup failed at exitInitializationMode: %.4000s", reason);
        an_error(inst, "%s: %s", inst->name, inst->failure);
        inst->mode = AN_MODE_FAILED;
        return AN_STATUS_ERROR;
    }
    inst->mode = AN_MODE_STEP;
    return AN_STATUS_OK;
}

/* the names of the NaN Real inputs, or 0 */
AN_MAYBE_UNUSED static int an_nan_inputs(an_instance *inst, char *names, size_t n)
{
    int k, found = 0;
    size_t used = 0;
    names[0] = '\0';
    for (k = 0; k < inst->n_real_in && !isnan(inst->v.r[inst->real_in[k]]); k++)
        ;
    if (k == inst->n_real_in)
        return 0;           /* none: the usual step, without walking the whole table */
    for (k = 0; k < AN_NVARS; k++) {
        const an_var *var = &AN_VARS[k];
        if (var->causality == 'i' && var->type == 'R' && isnan(inst->v.r[var->index])) {
            int w = snprintf(names + used, n - used, "%s%s", found ? ", " : "", var->name);
            if (w > 0 && (size_t)w < n - used)
                used += (size_t)w;
            found = 1;
        }
    }
    return found;
}

/* "name = value, ..." of the infinite Real inputs, or 0 (SlaveBase.infinite_inputs) */
static int an_infinite_inputs(an_instance *inst, char *names, size_t n)
{
    int k, found = 0;
    size_t used = 0;
    names[0] = '\0';
    for (k = 0; k < inst->n_real_in && !isinf(inst->v.r[inst->real_in[k]]); k++)
        ;
    if (k == inst->n_real_in)
        return 0;           /* none: the usual step, without walking the whole table */
    for (k = 0; k < AN_NVARS; k++) {
        const an_var *var = &AN_VARS[k];
        if (var->causality == 'i' && var->type == 'R' && isinf(inst->v.r[var->index])) {
            int w = snprintf(names + used, n - used, "%s%s = %s", found ? ", " : "", var->name,
                             AN_REPR(inst->v.r[var->index]));
            if (w > 0 && (size_t)w < n - used)
                used += (size_t)w;
            found = 1;
        }
    }
    return found;
}

/* one step of the component from t to t + h inside the doStep (t_call, h_call): the NaN hold,
 * the component's step and its outputs; the status of the doStep so far */
static int an_tick(an_instance *inst, double t, double h, double t_call, double h_call)
{
    int rc;
#ifdef AN_HOLD_ON_NAN
    {
        char names[AN_MESSAGE];
        if (an_nan_inputs(inst, names, sizeof names)) {
            unsigned long n = ++inst->nan_warnings;
            if (n <= 10 || n % 1000 == 0) {
                an_warn(inst, "t = %.4f s: NaN input %s; estimate held (warning %lu)", t, names, n);
                return inst->logging_on ? AN_STATUS_WARNING : AN_STATUS_OK;
            }
            return AN_STATUS_OK;
        }
    }
#endif
    rc = model_step(inst, &inst->v, &inst->m, &inst->d, t, h);
    if (rc != AN_OK) {
        char reason[AN_MESSAGE / 2];
        snprintf(reason, sizeof reason, "%.500s", inst->failure);
        if (t == t_call && h == h_call)
            snprintf(inst->failure, sizeof inst->failure, "step failed at t=%.9g (h=%.9g): %s", t, h, reason);
        else
            snprintf(inst->failure, sizeof inst->failure, "step failed at t=%.9g (period %.9g inside the doStep "
                     "at t=%.9g, h=%.9g): %s", t, h, t_call, h_call, reason);
        an_error(inst, "%s: %s", inst->name, inst->failure);
        inst->mode = AN_MODE_FAILED;
        return AN_STATUS_ERROR;
    }
    model_publish(&inst->m, &inst->v);
    return AN_STATUS_OK;
}

static int an_do_step(an_instance *inst, double t, double h)
{
    int rc;
    if (!an_allowed(inst, "DoStep", AN_IN(AN_MODE_STEP)))
        return AN_STATUS_ERROR;
    if (!(h > 0.0) || !isfinite(h) || !isfinite(t)) {
        an_error(inst, "%s: DoStep at t = %s with step %s refused: the communication step must be a finite "
                 "number > 0 and the time finite", inst->name, AN_REPR(t), AN_REPR(h));
        return AN_STATUS_ERROR;
    }
    {
        /* an infinite input: Discard, the state untouched (a later finite step goes on from it) */
        char names[AN_MESSAGE / 2];
        if (an_infinite_inputs(inst, names, sizeof names)) {
            an_error(inst, "%s: DoStep at t = %s refused: infinite input %s (a finite number is expected); the "
                     "state stays as it was at t = %s", inst->name, AN_REPR(t), names, AN_REPR(t));
            return AN_STATUS_DISCARD;
        }
    }
#if defined(AN_STEP_RULE) && AN_STEP_RULE == AN_STEP_REFUSE
    if (fabs(h - inst->period) > AN_STEP_TOLERANCE) {
        snprintf(inst->failure, sizeof inst->failure, "doStep at t=%.9g with communication step %.9g s refused: "
                 "%s takes one sample every sample_period = %.9g s (canHandleVariableCommunicationStepSize = "
                 "false); step the system at %.9g s, or set sample_period to the step", t, h, AN_MODEL_NAME,
                 inst->period, inst->period);
        an_error(inst, "%s: %s", inst->name, inst->failure);
        inst->mode = AN_MODE_FAILED;
        return AN_STATUS_ERROR;
    }
    rc = an_tick(inst, t, inst->period, t, h);
#elif defined(AN_STEP_RULE) && AN_STEP_RULE == AN_STEP_SUBSTEP
    {
        double target;
        int worst = AN_STATUS_OK;
        if (!inst->has_t_first) {
            inst->t_first = t;
            inst->has_t_first = 1;
        }
        target = floor((t + h - inst->t_first) / inst->period + 1e-6);
        if (!(target - (double)inst->ticks <= AN_MAX_TICKS)) {
            snprintf(inst->failure, sizeof inst->failure, "doStep at t=%.9g with communication step %.9g s "
                     "refused: it would advance %.6g periods of sample_period = %.9g s from the %lld done, at most "
                     "%.0f a doStep", t, h, target - (double)inst->ticks, inst->period, inst->ticks, AN_MAX_TICKS);
            an_error(inst, "%s: %s", inst->name, inst->failure);
            inst->mode = AN_MODE_FAILED;
            return AN_STATUS_ERROR;
        }
        while ((double)inst->ticks < target) {
            double tick = inst->t_first + (double)inst->ticks * inst->period;
            rc = an_tick(inst, tick, inst->period, t, h);
            inst->ticks++;
            if (rc >= AN_STATUS_ERROR)
                return rc;
            if (rc > worst)
                worst = rc;
        }
        rc = worst;
    }
#else
    rc = an_tick(inst, t, h, t, h);
#endif
    if (rc < AN_STATUS_ERROR)
        inst->time = t + h;
    return rc;
}

static int an_terminate(an_instance *inst)
{
    if (!an_allowed(inst, "Terminate", AN_IN(AN_MODE_STEP) | AN_IN(AN_MODE_FAILED) | AN_IN(AN_MODE_TERMINATED)))
        return AN_STATUS_ERROR;
    inst->mode = AN_MODE_TERMINATED;
    return AN_STATUS_OK;
}

/* ------------------------------------------------------------------ variables */

static const an_var *an_lookup(unsigned int vr, char type)
{
    int pos = -1;
    if (vr > AN_MAXVR)
        return NULL;
    if (type == 'R')
        pos = AN_VR_REAL[vr];
    else if (type == 'I')
        pos = AN_VR_INT[vr];
    else if (type == 'B')
        pos = AN_VR_BOOL[vr];
    else if (type == 'S')
        pos = AN_VR_STRING[vr];
    return pos >= 0 ? &AN_VARS[pos] : NULL;
}

static const char *an_type_name(char type, int fmi3)
{
    if (type == 'R')
        return fmi3 ? "Float64" : "Real";
    if (type == 'I')
        return fmi3 ? "Int32" : "Integer";
    if (type == 'S')
        return "String";
    return "Boolean";
}

/* check the arrays and every reference before touching a value */
static int an_check_refs(an_instance *inst, const char *call, const unsigned int vr[], size_t nvr, const void *values,
                         char type, int fmi3)
{
    size_t k;
    if (nvr == 0)
        return 1;
    if (!vr || !values) {
        an_error(inst, "%s: %s: %lu value references but a NULL array", inst->name, call, (unsigned long)nvr);
        return 0;
    }
    for (k = 0; k < nvr; k++) {
        if (!an_lookup(vr[k], type)) {
            an_error(inst, "%s: %s: valueReference %u is not a %s variable of this FMU", inst->name, call, vr[k],
                     an_type_name(type, fmi3));
            return 0;
        }
    }
    return 1;
}

static int an_get(an_instance *inst, const char *call, const unsigned int vr[], size_t nvr, void *values, char type,
                  int fmi3)
{
    size_t k;
    if (inst->mode == AN_MODE_INSTANTIATED && nvr > 0) {
        an_error(inst, "%s: %s is not allowed in Instantiated: variables are read from Initialization Mode on "
                 "(FMI %s)", inst->name, call, fmi3 ? "3.0" : "2.0 section 4.2.4");
        return AN_STATUS_ERROR;
    }
    if (!an_check_refs(inst, call, vr, nvr, values, type, fmi3))
        return AN_STATUS_ERROR;
    an_refresh(inst);
    for (k = 0; k < nvr; k++) {
        const an_var *var = an_lookup(vr[k], type);
        if (type == 'R') {
#ifdef AN_R_time
            if (var->causality == 'n')
                inst->v.r[var->index] = inst->time;
#endif
            ((double *)values)[k] = inst->v.r[var->index];
        } else if (type == 'I') {
            ((int *)values)[k] = inst->v.i[var->index];
#if AN_NSTRING > 0
        } else if (type == 'S') {         /* valid until the next call of the instance */
            ((const char **)values)[k] = inst->v.s[var->index];
#endif
        } else {
            ((int *)values)[k] = inst->v.b[var->index];
        }
    }
    return AN_STATUS_OK;
}

static int an_set(an_instance *inst, const char *call, const unsigned int vr[], size_t nvr, const void *values,
                  char type, int fmi3)
{
    size_t k;
    if (!an_check_refs(inst, call, vr, nvr, values, type, fmi3))
        return AN_STATUS_ERROR;
    for (k = 0; k < nvr; k++) {
        const an_var *var = an_lookup(vr[k], type);
        int ok;
        if (var->causality == 'p')
            ok = inst->mode == AN_MODE_INSTANTIATED || inst->mode == AN_MODE_INIT
                 || (var->variability == 't' && inst->mode == AN_MODE_STEP);
        else if (var->causality == 'i')
            ok = inst->mode == AN_MODE_INSTANTIATED || inst->mode == AN_MODE_INIT || inst->mode == AN_MODE_STEP;
        else {
            an_error(inst, "%s: %s: %s is an %s: only parameters and inputs can be set", inst->name, call, var->name,
                     var->causality == 'o' ? "output" : "independent variable");
            return AN_STATUS_ERROR;
        }
        if (!ok) {
            if (inst->mode == AN_MODE_FAILED)
                an_error(inst, "%s: %s refused: the instance failed earlier: %s", inst->name, call, inst->failure);
            else
                an_error(inst, "%s: %s: %s %s cannot be set in %s%s", inst->name, call,
                         var->causality == 'p' ? "the fixed parameter" : "the input", var->name,
                         an_mode_name(inst->mode),
                         var->causality == 'p' ? " (only before exitInitializationMode)" : "");
            return AN_STATUS_ERROR;
        }
        if (type == 'S') {
            const char *text = ((const char *const *)values)[k];
            if (!text) {
                an_error(inst, "%s: %s: %s: a NULL string (a String value is expected)", inst->name, call, var->name);
                return AN_STATUS_ERROR;
            }
            if (strlen(text) >= AN_STRING_MAX) {
                an_error(inst, "%s: %s: %s: a string of %lu bytes, at most %d are taken", inst->name, call,
                         var->name, (unsigned long)strlen(text), AN_STRING_MAX - 1);
                return AN_STATUS_ERROR;
            }
        }
    }
    for (k = 0; k < nvr; k++) {
        const an_var *var = an_lookup(vr[k], type);
        if (type == 'R')
            inst->v.r[var->index] = ((const double *)values)[k];
#if AN_NSTRING > 0
        else if (type == 'S')
            memmove(inst->v.s[var->index], ((const char *const *)values)[k],
                   strlen(((const char *const *)values)[k]) + 1);
#endif
        else if (type == 'I')
            inst->v.i[var->index] = ((const int *)values)[k];
        else
            inst->v.b[var->index] = ((const int *)values)[k] != 0;
    }
    if (nvr > 0 && inst->mode != AN_MODE_STEP)
        inst->dirty = 1;
    return AN_STATUS_OK;
}

/* ------------------------------------------------------------------ FMU states */

#define AN_STATE_MAGIC 0x4e565541u          /* "AUVN" */
#define AN_STATE_VERSION 2u

typedef struct {
    uint32_t magic, version;
    uint64_t token;                         /* hash of the GUID: a state fits one FMU build */
    uint64_t fixed_size, dyn_size;
} an_state_header;

typedef struct {
    int mode;
    double time, start_time, stop_time;
    int dirty, setup_ok;
    unsigned long nan_warnings;
    char failure[AN_MESSAGE];
    double period;
    long long ticks;
    int has_t_first;
    double t_first;
    an_values v;
    an_model m;
} an_state_fixed;

/* the instance's own part of a state from a host (deserialized) must be one it could be in */
static int an_fixed_valid(const an_state_fixed *f)
{
#if AN_NSTRING > 0
    int k;
    for (k = 0; k < AN_NSTRING; k++)
        if (!memchr(f->v.s[k], '\0', AN_STRING_MAX))
            return 0;
#endif
    if (f->mode < AN_MODE_INSTANTIATED || f->mode > AN_MODE_FAILED || f->ticks < 0)
        return 0;
#ifdef AN_STEP_RULE
    if (f->mode == AN_MODE_STEP && !(isfinite(f->period) && f->period > 0.0))
        return 0;
    if (f->has_t_first && !isfinite(f->t_first))
        return 0;
#endif
    return model_state_valid(&f->m);
}

typedef struct {
    an_state_fixed fixed;
    size_t dyn_size;
    unsigned char *dyn;
} an_state;

static uint64_t an_token(void)
{
    uint64_t h = 1469598103934665603ULL;    /* FNV-1a of the GUID */
    const char *s = AN_GUID;
    while (*s)
        h = (h ^ (unsigned char)*s++) * 1099511628211ULL;
    return h ^ (uint64_t)sizeof(an_state_fixed);
}

static int an_get_state(an_instance *inst, void **state)
{
    an_state *s;
    size_t n;
    if (!state) {
        an_error(inst, "%s: GetFMUState: NULL pointer for the state", inst->name);
        return AN_STATUS_ERROR;
    }
    s = (an_state *)*state;
    if (!s) {
        s = (an_state *)calloc(1, sizeof *s);
        if (!s) {
            an_error(inst, "%s: GetFMUState: out of memory", inst->name);
            return AN_STATUS_ERROR;
        }
    }
    n = model_dyn_bytes(&inst->m, &inst->d);
    if (n != s->dyn_size || !s->dyn) {
        unsigned char *dyn = n ? (unsigned char *)malloc(n) : NULL;
        if (n && !dyn) {
            if (!*state)
                free(s);
            an_error(inst, "%s: GetFMUState: out of memory for %lu bytes", inst->name, (unsigned long)n);
            return AN_STATUS_ERROR;
        }
        free(s->dyn);
        s->dyn = dyn;
        s->dyn_size = n;
    }
    memset(&s->fixed, 0, sizeof s->fixed);
    s->fixed.mode = inst->mode;
    s->fixed.time = inst->time;
    s->fixed.start_time = inst->start_time;
    s->fixed.stop_time = inst->stop_time;
    s->fixed.dirty = inst->dirty;
    s->fixed.setup_ok = inst->setup_ok;
    s->fixed.nan_warnings = inst->nan_warnings;
    memcpy(s->fixed.failure, inst->failure, sizeof s->fixed.failure);
    s->fixed.period = inst->period;
    s->fixed.ticks = inst->ticks;
    s->fixed.has_t_first = inst->has_t_first;
    s->fixed.t_first = inst->t_first;
    s->fixed.v = inst->v;
    s->fixed.m = inst->m;
    if (n)
        model_dyn_save(&inst->m, &inst->d, s->dyn);
    *state = s;
    return AN_STATUS_OK;
}

static int an_set_state(an_instance *inst, const void *state)
{
    const an_state *s = (const an_state *)state;
    if (!s) {
        an_error(inst, "%s: SetFMUState: NULL state", inst->name);
        return AN_STATUS_ERROR;
    }
    if (!an_fixed_valid(&s->fixed)) {
        an_error(inst, "%s: SetFMUState: not a state of this FMU", inst->name);
        return AN_STATUS_ERROR;
    }
    inst->m = s->fixed.m;
    if (model_dyn_load(inst, &inst->m, &inst->d, s->dyn, s->dyn_size) != AN_OK) {
        an_error(inst, "%s: SetFMUState failed: %s", inst->name, inst->failure);
        an_reset(inst);
        return AN_STATUS_ERROR;
    }
    inst->mode = s->fixed.mode;
    inst->time = s->fixed.time;
    inst->start_time = s->fixed.start_time;
    inst->stop_time = s->fixed.stop_time;
    inst->dirty = s->fixed.dirty;
    inst->setup_ok = s->fixed.setup_ok;
    inst->nan_warnings = s->fixed.nan_warnings;
    memcpy(inst->failure, s->fixed.failure, sizeof inst->failure);
    inst->failure[sizeof inst->failure - 1] = '\0';
    inst->period = s->fixed.period;
    inst->ticks = s->fixed.ticks;
    inst->has_t_first = s->fixed.has_t_first;
    inst->t_first = s->fixed.t_first;
    inst->v = s->fixed.v;
    return AN_STATUS_OK;
}

static void an_free_state(void **state)
{
    if (state && *state) {
        an_state *s = (an_state *)*state;
        free(s->dyn);
        free(s);
        *state = NULL;
    }
}

static size_t an_serialized_size(const an_state *s)
{
    return sizeof(an_state_header) + sizeof(an_state_fixed) + s->dyn_size;
}

static int an_serialized_state_size(an_instance *inst, const void *state, size_t *size)
{
    if (!state || !size) {
        an_error(inst, "%s: SerializedFMUStateSize: NULL state or size pointer", inst->name);
        return AN_STATUS_ERROR;
    }
    *size = an_serialized_size((const an_state *)state);
    return AN_STATUS_OK;
}

static int an_serialize_state(an_instance *inst, const void *state, unsigned char *out, size_t size)
{
    const an_state *s = (const an_state *)state;
    an_state_header h;
    if (!s || !out) {
        an_error(inst, "%s: SerializeFMUState: NULL state or buffer", inst->name);
        return AN_STATUS_ERROR;
    }
    if (size < an_serialized_size(s)) {
        an_error(inst, "%s: SerializeFMUState: buffer of %lu bytes, %lu needed", inst->name, (unsigned long)size,
                 (unsigned long)an_serialized_size(s));
        return AN_STATUS_ERROR;
    }
    h.magic = AN_STATE_MAGIC;
    h.version = AN_STATE_VERSION;
    h.token = an_token();
    h.fixed_size = sizeof(an_state_fixed);
    h.dyn_size = s->dyn_size;
    memcpy(out, &h, sizeof h);
    memcpy(out + sizeof h, &s->fixed, sizeof s->fixed);
    if (s->dyn_size)
        memcpy(out + sizeof h + sizeof s->fixed, s->dyn, s->dyn_size);
    return AN_STATUS_OK;
}

static int an_deserialize_state(an_instance *inst, const unsigned char *in, size_t size, void **state)
{
    an_state_header h;
    an_state *s;
    if (!in || !state) {
        an_error(inst, "%s: DeserializeFMUState: NULL buffer or state pointer", inst->name);
        return AN_STATUS_ERROR;
    }
    if (size < sizeof h) {
        an_error(inst, "%s: DeserializeFMUState: %lu bytes are not an FMU state of %s", inst->name,
                 (unsigned long)size, AN_MODEL_NAME);
        return AN_STATUS_ERROR;
    }
    memcpy(&h, in, sizeof h);
    if (h.magic != AN_STATE_MAGIC || h.version != AN_STATE_VERSION || h.token != an_token()
        || h.fixed_size != sizeof(an_state_fixed) || h.dyn_size > size
        || size != sizeof h + sizeof(an_state_fixed) + h.dyn_size) {
        an_error(inst, "%s: DeserializeFMUState: not an FMU state of this %s FMU (other build, or damaged)",
                 inst->name, AN_MODEL_NAME);
        return AN_STATUS_ERROR;
    }
    s = (an_state *)calloc(1, sizeof *s);
    if (!s || (h.dyn_size && !(s->dyn = (unsigned char *)malloc((size_t)h.dyn_size)))) {
        free(s);
        an_error(inst, "%s: DeserializeFMUState: out of memory", inst->name);
        return AN_STATUS_ERROR;
    }
    memcpy(&s->fixed, in + sizeof h, sizeof s->fixed);
    s->fixed.failure[sizeof s->fixed.failure - 1] = '\0';
    s->dyn_size = (size_t)h.dyn_size;
    if (s->dyn_size)
        memcpy(s->dyn, in + sizeof h + sizeof s->fixed, s->dyn_size);
    if (!an_fixed_valid(&s->fixed)) {
        free(s->dyn);
        free(s);
        an_error(inst, "%s: DeserializeFMUState: the state's contents are not valid for %s", inst->name,
                 AN_MODEL_NAME);
        return AN_STATUS_ERROR;
    }
    if (*state)
        an_free_state(state);
    *state = s;
    return AN_STATUS_OK;
}
