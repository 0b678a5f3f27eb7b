/* Random FMI call sequences and values against one FMU (FMI 2.0 or 3.0), in C99 with dlopen.
 *
 *   fuzz LIBRARY GUID 2|3 SEED ITERATIONS REALS INTS BOOLS [INPUTS [RESOURCES [STRINGS [VALUE ...]]]]
 *
 * RESOURCES: the FMU's unzipped resources folder ("-" for none; FMI 2 gets it as a file: URI);
 * STRINGS: the value references of its String variables, set now and then to one of the VALUEs
 * (the test passes hostile files: ping logs with long lines, NUL bytes, huge numbers, bad UTF-8,
 * no trailing newline, missing files, folders) or to NULL.
 *
 * REALS, INTS, BOOLS: comma-separated value references of the FMU's variables of each type ("-"
 * for none); INPUTS: its real inputs, set before most steps, to ordinary values and often to the
 * edges of double (+-inf, NaN, +-1e308, +-DBL_MAX, denormals). Up to three instances live at a time; each iteration picks one call (instantiate with
 * a right or wrong GUID, free, setup/enter/exit initialization, terminate, reset, set and get of
 * every type with valid, unknown and NULL references and awkward values, doStep with any time
 * and step, get/set/free/serialize/deserialize FMU state with good, damaged, truncated and random
 * buffers, debug logging with unknown categories, the functions the FMU does not provide). Every
 * call must return a status in OK..Error (never Fatal, never a crash; run under AddressSanitizer
 * and UBSan by the tests). At the end it prints how often each status came back and how many
 * steps succeeded, so the test can see the fuzzing reached the step mode.
 */
#define _POSIX_C_SOURCE 200809L
#include <sys/resource.h>
#include <dlfcn.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

#define MAX_VR 256
#define NINST 3
#define NSTATES 3

static uint64_t rng_state;
static unsigned long counts[6], steps_ok, inits_ok, messages;
static void *lib;
static int version;
static const char *guid;
static unsigned int reals[MAX_VR], ints[MAX_VR], bools[MAX_VR], inputs[MAX_VR];
static int nreals, nints, nbools, ninputs;
static unsigned int strings[MAX_VR];
/* FUZZ_TRUE (environment): Boolean VRs held true (set after every instantiation and reset, and
 * true whenever the fuzzer sets them), e.g. the Navigator's learn_map: every setup learns */
static unsigned int forced[MAX_VR];
static int nforced;
static int nstrings, nvalues;
static char **values;
static char resource_uri[4200], resource_path[4200];


static uint64_t next(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}

static int pick(int n) { return (int)(next() % (uint64_t)n); }

static int is_forced(unsigned int vr)
{
    int k;
    for (k = 0; k < nforced; k++)
        if (forced[k] == vr)
            return 1;
    return 0;
}

/* a String value: one of the VALUEs, sometimes another */
static const char *any_string(void)
{
    static const char *const other[] = {"", "a", "   ", "/", "/nonexistent/log.csv", "%s%n%%"};
    if (nvalues && pick(4))
        return values[pick(nvalues)];
    return other[pick((int)(sizeof other / sizeof other[0]))];
}

/* the edges of double: infinities, NaN, the huge values whose sums and squares overflow, the
 * denormals whose quotients do */
static const double edges[] = {INFINITY, -INFINITY, NAN, -NAN, 1e308, -1e308, DBL_MAX, -DBL_MAX, 1e300, -1e300,
                               DBL_MIN, -DBL_MIN, 2.2250738585072009e-308, -2.2250738585072009e-308, 5e-324,
                               -5e-324, 1e-300, -1e-300};

static double edge_real(void) { return edges[pick((int)(sizeof edges / sizeof edges[0]))]; }

static double any_real(void)
{
    static const double special[] = {0.0, -0.0, 1.0, -1.0, 0.5, 3.5, 12.0, 0.0225, 0.1, 400.0, 1e6, -1e6};
    int k = pick(50);
    if (k < 6)
        return special[pick((int)(sizeof special / sizeof special[0]))];
    if (k < 9)
        return pick(2) ? INFINITY : -INFINITY;
    if (k < 12)
        return NAN;
    if (k < 18)
        return edge_real();
    return ((double)(next() % 2000000) - 1000000.0) / 10000.0;
}

/* the value of an input before a step: mostly an ordinary one, now and then an edge */
static double step_input(void)
{
    int k = pick(10);
    if (k < 6)
        return ((double)pick(2000) - 1000.0) / 50.0;
    return k < 9 ? edge_real() : any_real();
}

/* an operation, by weight: weights[k] is how often operation k is picked */
static int weighted(const int *weights, int n)
{
    int total = 0, k, r;
    for (k = 0; k < n; k++)
        total += weights[k];
    r = pick(total);
    for (k = 0; k < n; k++) {
        if (r < weights[k])
            return k;
        r -= weights[k];
    }
    return n - 1;
}

/*                                 free setup enter enter exit term reset setR setR setI setB get step step step step
 *                                 getS setS ser  log  misc str  empty */
static const int WEIGHTS2[23] = {1, 3, 3, 3, 6, 2, 3, 3, 3, 3, 2, 4, 8, 8, 8, 8, 3, 3, 3, 2, 2, 1, 2};
/*                                 free enter enter exit term reset setR setR setI setB get step step step step
 *                                 getS setS ser  log  misc empty */
static const int WEIGHTS3[21] = {1, 3, 3, 6, 2, 3, 3, 3, 3, 2, 4, 8, 8, 8, 8, 3, 3, 3, 2, 2, 2};

static int any_int(void)
{
    static const int special[] = {0, 1, -1, 2, 3, 4, 5, 7, 400, 1000, 100000, -100000, INT_MIN};
    return pick(2) ? special[pick((int)(sizeof special / sizeof special[0]))] : pick(9) - 2;
}

static void check(int status, const char *call)
{
    if (status < 0 || status > 4) {
        fprintf(stderr, "fuzz: %s returned status %d\n", call, status);
        exit(3);
    }
    counts[status]++;
    if (status == 4) {
        fprintf(stderr, "fuzz: %s returned Fatal\n", call);
        exit(4);
    }
}

static void take_message(const char *message)
{
    if (!message) {
        fprintf(stderr, "fuzz: NULL log message\n");
        exit(5);
    }
    messages += strlen(message) > 0;
}

static void fuzz_log2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                 fmi2String message, ...)
{
    (void)env; (void)name; (void)status; (void)category;
    take_message(message);
}

static void fuzz_log3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env; (void)status; (void)category;
    take_message(message);
}

static void *need(const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "fuzz: no %s\n", name);
        exit(2);
    }
    return f;
}

static int parse_vrs(const char *s, unsigned int *out)
{
    int n = 0;
    if (!strcmp(s, "-"))
        return 0;
    while (*s && n < MAX_VR) {
        out[n++] = (unsigned int)strtoul(s, (char **)&s, 10);
        if (*s == ',')
            s++;
    }
    return n;
}

/* a random list of references of one type: valid ones, sometimes an unknown one */
static size_t refs(const unsigned int *pool, int npool, unsigned int *out)
{
    size_t n = (size_t)pick(4), k;
    for (k = 0; k < n; k++)
        out[k] = npool && pick(8) ? pool[pick(npool)] : (unsigned int)(pick(2) ? 99999 : pick(MAX_VR));
    return n;
}

/* the references set before a step: the inputs (when given) most of the time, any real else */
static size_t step_refs(unsigned int *out)
{
    size_t n, k;
    if (!ninputs || !pick(4))
        return refs(reals, nreals, out);
    n = (size_t)(1 + pick(ninputs < 4 ? ninputs : 4));
    for (k = 0; k < n; k++)
        out[k] = inputs[pick(ninputs)];
    return n;
}

/* ------------------------------------------------------------------ FMI 2 */

static const fmi2CallbackFunctions callbacks2 = {fuzz_log2, calloc, free, NULL, NULL};

typedef struct {
    fmi2Component c;
    fmi2FMUstate states[NSTATES];
} inst2;

static void fuzz2(long iterations)
{
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)need("fmi2Instantiate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)need("fmi2FreeInstance");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)need("fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)need("fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init = (fmi2ExitInitializationModeTYPE *)need("fmi2ExitInitializationMode");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)need("fmi2Terminate");
    fmi2ResetTYPE *reset = (fmi2ResetTYPE *)need("fmi2Reset");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)need("fmi2SetReal");
    fmi2SetIntegerTYPE *set_int = (fmi2SetIntegerTYPE *)need("fmi2SetInteger");
    fmi2SetBooleanTYPE *set_bool = (fmi2SetBooleanTYPE *)need("fmi2SetBoolean");
    fmi2SetStringTYPE *set_string = (fmi2SetStringTYPE *)need("fmi2SetString");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)need("fmi2GetReal");
    fmi2GetIntegerTYPE *get_int = (fmi2GetIntegerTYPE *)need("fmi2GetInteger");
    fmi2GetBooleanTYPE *get_bool = (fmi2GetBooleanTYPE *)need("fmi2GetBoolean");
    fmi2GetStringTYPE *get_string = (fmi2GetStringTYPE *)need("fmi2GetString");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)need("fmi2DoStep");
    fmi2GetFMUstateTYPE *get_state = (fmi2GetFMUstateTYPE *)need("fmi2GetFMUstate");
    fmi2SetFMUstateTYPE *set_state = (fmi2SetFMUstateTYPE *)need("fmi2SetFMUstate");
    fmi2FreeFMUstateTYPE *free_state = (fmi2FreeFMUstateTYPE *)need("fmi2FreeFMUstate");
    fmi2SerializedFMUstateSizeTYPE *state_size = (fmi2SerializedFMUstateSizeTYPE *)need("fmi2SerializedFMUstateSize");
    fmi2SerializeFMUstateTYPE *serialize = (fmi2SerializeFMUstateTYPE *)need("fmi2SerializeFMUstate");
    fmi2DeSerializeFMUstateTYPE *deserialize = (fmi2DeSerializeFMUstateTYPE *)need("fmi2DeSerializeFMUstate");
    fmi2SetDebugLoggingTYPE *debug = (fmi2SetDebugLoggingTYPE *)need("fmi2SetDebugLogging");
    fmi2GetDirectionalDerivativeTYPE *dd = (fmi2GetDirectionalDerivativeTYPE *)need("fmi2GetDirectionalDerivative");
    fmi2GetRealStatusTYPE *real_status = (fmi2GetRealStatusTYPE *)need("fmi2GetRealStatus");
    fmi2GetStatusTYPE *get_status = (fmi2GetStatusTYPE *)need("fmi2GetStatus");
    fmi2CancelStepTYPE *cancel = (fmi2CancelStepTYPE *)need("fmi2CancelStep");
    inst2 in[NINST];
    long it;
    memset(in, 0, sizeof in);
    for (it = 0; it < iterations; it++) {
        inst2 *x = &in[pick(NINST)];
        unsigned int vr[8];
        double rv[8];
        int iv[8], k;
        size_t n;
        if (!x->c) {
            int kind = pick(10);
            x->c = instantiate(kind == 0 ? NULL : "fuzzed", kind == 1 ? fmi2ModelExchange : fmi2CoSimulation,
                               kind == 2 ? "{not-the-guid}" : (kind == 3 ? NULL : guid),
                               resource_uri[0] && pick(8) ? resource_uri : "file:///nowhere",
                               kind == 4 ? NULL : &callbacks2, fmi2False, (fmi2Boolean)pick(2));
            if (x->c && kind <= 3 && kind != 0) {
                fprintf(stderr, "fuzz: fmi2Instantiate accepted a wrong GUID or type\n");
                exit(6);
            }
            if (x->c && nforced) {
                int ones[MAX_VR];
                for (k = 0; k < nforced; k++)
                    ones[k] = fmi2True;
                check(set_bool(x->c, forced, (size_t)nforced, ones), "fmi2SetBoolean");
            }
            continue;
        }
        switch (weighted(WEIGHTS2, 23)) {
        case 0:
            for (k = 0; k < NSTATES; k++)
                if (x->states[k])
                    check(free_state(x->c, &x->states[k]), "fmi2FreeFMUstate");
            free_instance(x->c);
            x->c = NULL;
            break;
        case 1:
            check(setup(x->c, (fmi2Boolean)pick(2), any_real(), pick(3) ? 0.0 : any_real(), (fmi2Boolean)pick(2),
                        any_real()), "fmi2SetupExperiment");
            break;
        case 2:
        case 3:
            check(enter(x->c), "fmi2EnterInitializationMode");
            break;
        case 4: {
            fmi2Status s = exit_init(x->c);
            check(s, "fmi2ExitInitializationMode");
            inits_ok += s == fmi2OK;
            break;
        }
        case 5:
            check(terminate(x->c), "fmi2Terminate");
            break;
        case 6:
            if (!pick(3)) {
                check(reset(x->c), "fmi2Reset");
                if (nforced) {
                    int ones[MAX_VR];
                    for (k = 0; k < nforced; k++)
                        ones[k] = fmi2True;
                    check(set_bool(x->c, forced, (size_t)nforced, ones), "fmi2SetBoolean");
                }
            }
            break;
        case 7:
        case 8:
            n = refs(reals, nreals, vr);
            for (k = 0; k < (int)n; k++)
                rv[k] = any_real();
            check(set_real(x->c, pick(10) ? vr : NULL, n, pick(10) ? rv : NULL), "fmi2SetReal");
            break;
        case 9:
            n = refs(ints, nints, vr);
            for (k = 0; k < (int)n; k++)
                iv[k] = any_int();
            check(set_int(x->c, vr, n, iv), "fmi2SetInteger");
            break;
        case 10:
            n = refs(bools, nbools, vr);
            for (k = 0; k < (int)n; k++)
                iv[k] = is_forced(vr[k]) ? fmi2True : pick(3) - 1;
            check(set_bool(x->c, vr, n, iv), "fmi2SetBoolean");
            break;
        case 11:
            n = refs(reals, nreals, vr);
            check(get_real(x->c, vr, n, pick(10) ? rv : NULL), "fmi2GetReal");
            n = refs(ints, nints, vr);
            check(get_int(x->c, vr, n, iv), "fmi2GetInteger");
            n = refs(bools, nbools, vr);
            check(get_bool(x->c, vr, n, iv), "fmi2GetBoolean");
            break;
        case 12:
        case 13:
        case 14:
        case 15: {
            double h = pick(4) ? 0.0225 : any_real(), t = pick(4) ? (double)pick(4000) * 0.0225 : any_real();
            fmi2Status s;
            n = step_refs(vr);
            for (k = 0; k < (int)n; k++)
                rv[k] = step_input();
            check(set_real(x->c, vr, n, rv), "fmi2SetReal");
            s = do_step(x->c, t, h, (fmi2Boolean)pick(2));
            check(s, "fmi2DoStep");
            steps_ok += s == fmi2OK;
            break;
        }
        case 16:
            k = pick(NSTATES);
            check(get_state(x->c, &x->states[k]), "fmi2GetFMUstate");
            break;
        case 17:
            k = pick(NSTATES);
            if (x->states[k])
                check(set_state(x->c, x->states[k]), "fmi2SetFMUstate");
            break;
        case 18:
            k = pick(NSTATES);
            if (x->states[k]) {
                size_t size = 0;
                unsigned char *buf;
                fmi2FMUstate copy = NULL;
                check(state_size(x->c, x->states[k], &size), "fmi2SerializedFMUstateSize");
                buf = (unsigned char *)malloc(size + 16);
                if (!buf)
                    break;
                check(serialize(x->c, x->states[k], (fmi2Byte *)buf, size), "fmi2SerializeFMUstate");
                switch (pick(4)) {
                case 0:
                    buf[pick((int)size)] ^= (unsigned char)(1 + pick(255));
                    break;
                case 1:
                    size = (size_t)pick((int)size);
                    break;
                case 2:
                    for (n = 0; n < size; n++)
                        buf[n] = (unsigned char)next();
                    break;
                default:
                    break;
                }
                check(deserialize(x->c, (const fmi2Byte *)buf, size, &copy), "fmi2DeSerializeFMUstate");
                if (copy) {
                    check(set_state(x->c, copy), "fmi2SetFMUstate");
                    check(free_state(x->c, &copy), "fmi2FreeFMUstate");
                }
                free(buf);
            }
            break;
        case 19: {
            const char *cats[3] = {"logAll", "logStatusError", pick(2) ? "noSuchCategory" : "logStatusWarning"};
            check(debug(x->c, (fmi2Boolean)pick(2), (size_t)pick(4), cats), "fmi2SetDebugLogging");
            break;
        }
        case 20: {
            fmi2Real r;
            fmi2Status st;
            check(real_status(x->c, fmi2LastSuccessfulTime, &r), "fmi2GetRealStatus");
            check(get_status(x->c, fmi2DoStepStatus, &st), "fmi2GetStatus");
            check(cancel(x->c), "fmi2CancelStep");
            check(dd(x->c, NULL, 0, NULL, 0, NULL, NULL), "fmi2GetDirectionalDerivative");
            break;
        }
        case 21: {
            fmi2String sv[2] = {"a", NULL};
            vr[0] = nstrings && pick(4) ? strings[pick(nstrings)] : (unsigned int)pick(MAX_VR);
            if (pick(8))
                sv[0] = any_string();
            else
                sv[0] = NULL;
            check(set_string(x->c, vr, (size_t)pick(2), sv), "fmi2SetString");
            check(get_string(x->c, vr, (size_t)pick(2), sv), "fmi2GetString");
            break;
        }
        default:
            check(set_real(x->c, NULL, 0, NULL), "fmi2SetReal");
            check(get_real(x->c, NULL, 0, NULL), "fmi2GetReal");
            break;
        }
    }
    for (it = 0; it < NINST; it++) {
        int k;
        if (!in[it].c)
            continue;
        for (k = 0; k < NSTATES; k++)
            if (in[it].states[k])
                free_state(in[it].c, &in[it].states[k]);
        free_instance(in[it].c);
    }
}

/* ------------------------------------------------------------------ FMI 3 */

typedef struct {
    fmi3Instance c;
    fmi3FMUState states[NSTATES];
} inst3;

static void fuzz3(long iterations)
{
    fmi3InstantiateCoSimulationTYPE *instantiate = (fmi3InstantiateCoSimulationTYPE *)need("fmi3InstantiateCoSimulation");
    fmi3FreeInstanceTYPE *free_instance = (fmi3FreeInstanceTYPE *)need("fmi3FreeInstance");
    fmi3EnterInitializationModeTYPE *enter = (fmi3EnterInitializationModeTYPE *)need("fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *exit_init = (fmi3ExitInitializationModeTYPE *)need("fmi3ExitInitializationMode");
    fmi3TerminateTYPE *terminate = (fmi3TerminateTYPE *)need("fmi3Terminate");
    fmi3ResetTYPE *reset = (fmi3ResetTYPE *)need("fmi3Reset");
    fmi3SetFloat64TYPE *set_real = (fmi3SetFloat64TYPE *)need("fmi3SetFloat64");
    fmi3SetInt32TYPE *set_int = (fmi3SetInt32TYPE *)need("fmi3SetInt32");
    fmi3SetBooleanTYPE *set_bool = (fmi3SetBooleanTYPE *)need("fmi3SetBoolean");
    fmi3GetFloat64TYPE *get_real = (fmi3GetFloat64TYPE *)need("fmi3GetFloat64");
    fmi3GetInt32TYPE *get_int = (fmi3GetInt32TYPE *)need("fmi3GetInt32");
    fmi3GetBooleanTYPE *get_bool = (fmi3GetBooleanTYPE *)need("fmi3GetBoolean");
    fmi3GetUInt64TYPE *get_u64 = (fmi3GetUInt64TYPE *)need("fmi3GetUInt64");
    fmi3SetStringTYPE *set_string = (fmi3SetStringTYPE *)need("fmi3SetString");
    fmi3GetStringTYPE *get_string = (fmi3GetStringTYPE *)need("fmi3GetString");
    fmi3DoStepTYPE *do_step = (fmi3DoStepTYPE *)need("fmi3DoStep");
    fmi3GetFMUStateTYPE *get_state = (fmi3GetFMUStateTYPE *)need("fmi3GetFMUState");
    fmi3SetFMUStateTYPE *set_state = (fmi3SetFMUStateTYPE *)need("fmi3SetFMUState");
    fmi3FreeFMUStateTYPE *free_state = (fmi3FreeFMUStateTYPE *)need("fmi3FreeFMUState");
    fmi3SerializedFMUStateSizeTYPE *state_size = (fmi3SerializedFMUStateSizeTYPE *)need("fmi3SerializedFMUStateSize");
    fmi3SerializeFMUStateTYPE *serialize = (fmi3SerializeFMUStateTYPE *)need("fmi3SerializeFMUState");
    fmi3DeserializeFMUStateTYPE *deserialize = (fmi3DeserializeFMUStateTYPE *)need("fmi3DeserializeFMUState");
    fmi3SetDebugLoggingTYPE *debug = (fmi3SetDebugLoggingTYPE *)need("fmi3SetDebugLogging");
    fmi3EnterEventModeTYPE *event = (fmi3EnterEventModeTYPE *)need("fmi3EnterEventMode");
    fmi3EnterConfigurationModeTYPE *config = (fmi3EnterConfigurationModeTYPE *)need("fmi3EnterConfigurationMode");
    fmi3EnterStepModeTYPE *step_mode = (fmi3EnterStepModeTYPE *)need("fmi3EnterStepMode");
    inst3 in[NINST];
    long it;
    memset(in, 0, sizeof in);
    for (it = 0; it < iterations; it++) {
        inst3 *x = &in[pick(NINST)];
        unsigned int vr[8];
        double rv[8];
        int iv[8], k;
        fmi3Boolean bv[8];
        size_t n;
        if (!x->c) {
            int kind = pick(10);
            x->c = instantiate(kind == 0 ? NULL : "fuzzed", kind == 2 ? "{not-the-token}" : (kind == 3 ? NULL : guid),
                               resource_path[0] && pick(8) ? resource_path : NULL, fmi3False, (fmi3Boolean)pick(2),
                               kind == 1, fmi3False, NULL, 0, NULL,
                               kind == 4 ? NULL : fuzz_log3, NULL);
            if (x->c && kind >= 1 && kind <= 3) {
                fprintf(stderr, "fuzz: fmi3InstantiateCoSimulation accepted a wrong token or event mode\n");
                exit(6);
            }
            if (x->c && nforced) {
                fmi3Boolean ones[MAX_VR];
                for (k = 0; k < nforced; k++)
                    ones[k] = fmi3True;
                check(set_bool(x->c, forced, (size_t)nforced, ones, (size_t)nforced), "fmi3SetBoolean");
            }
            continue;
        }
        switch (weighted(WEIGHTS3, 21)) {
        case 0:
            for (k = 0; k < NSTATES; k++)
                if (x->states[k])
                    check(free_state(x->c, &x->states[k]), "fmi3FreeFMUState");
            free_instance(x->c);
            x->c = NULL;
            break;
        case 1:
        case 2:
            check(enter(x->c, (fmi3Boolean)pick(2), any_real(), pick(3) ? 0.0 : any_real(), (fmi3Boolean)pick(2),
                        any_real()), "fmi3EnterInitializationMode");
            break;
        case 3: {
            fmi3Status s = exit_init(x->c);
            check(s, "fmi3ExitInitializationMode");
            inits_ok += s == fmi3OK;
            break;
        }
        case 4:
            check(terminate(x->c), "fmi3Terminate");
            break;
        case 5:
            if (!pick(3)) {
                check(reset(x->c), "fmi3Reset");
                if (nforced) {
                    fmi3Boolean ones[MAX_VR];
                    for (k = 0; k < nforced; k++)
                        ones[k] = fmi3True;
                    check(set_bool(x->c, forced, (size_t)nforced, ones, (size_t)nforced), "fmi3SetBoolean");
                }
            }
            break;
        case 6:
        case 7:
            n = refs(reals, nreals, vr);
            for (k = 0; k < (int)n; k++)
                rv[k] = any_real();
            check(set_real(x->c, pick(10) ? vr : NULL, n, pick(10) ? rv : NULL, pick(10) ? n : n + 1), "fmi3SetFloat64");
            break;
        case 8:
            n = refs(ints, nints, vr);
            for (k = 0; k < (int)n; k++)
                iv[k] = any_int();
            check(set_int(x->c, vr, n, (fmi3Int32 *)iv, n), "fmi3SetInt32");
            break;
        case 9:
            n = refs(bools, nbools, vr);
            for (k = 0; k < (int)n; k++)
                bv[k] = is_forced(vr[k]) || pick(2) ? fmi3True : fmi3False;
            check(set_bool(x->c, vr, n, bv, n), "fmi3SetBoolean");
            break;
        case 10:
            n = refs(reals, nreals, vr);
            check(get_real(x->c, vr, n, pick(10) ? rv : NULL, n), "fmi3GetFloat64");
            n = refs(ints, nints, vr);
            check(get_int(x->c, vr, n, (fmi3Int32 *)iv, n), "fmi3GetInt32");
            n = refs(bools, nbools, vr);
            check(get_bool(x->c, vr, n, bv, n), "fmi3GetBoolean");
            break;
        case 11:
        case 12:
        case 13:
        case 14: {
            double h = pick(4) ? 0.0225 : any_real(), t = pick(4) ? (double)pick(4000) * 0.0225 : any_real();
            fmi3Boolean event_needed, terminate_sim, early;
            fmi3Float64 last;
            fmi3Status s;
            n = step_refs(vr);
            for (k = 0; k < (int)n; k++)
                rv[k] = step_input();
            check(set_real(x->c, vr, n, rv, n), "fmi3SetFloat64");
            s = pick(8) ? do_step(x->c, t, h, fmi3True, &event_needed, &terminate_sim, &early, &last)
                        : do_step(x->c, t, h, fmi3False, NULL, NULL, NULL, NULL);
            check(s, "fmi3DoStep");
            steps_ok += s == fmi3OK;
            break;
        }
        case 15:
            k = pick(NSTATES);
            check(get_state(x->c, &x->states[k]), "fmi3GetFMUState");
            break;
        case 16:
            k = pick(NSTATES);
            if (x->states[k])
                check(set_state(x->c, x->states[k]), "fmi3SetFMUState");
            break;
        case 17:
            k = pick(NSTATES);
            if (x->states[k]) {
                size_t size = 0;
                unsigned char *buf;
                fmi3FMUState copy = NULL;
                check(state_size(x->c, x->states[k], &size), "fmi3SerializedFMUStateSize");
                buf = (unsigned char *)malloc(size + 16);
                if (!buf)
                    break;
                check(serialize(x->c, x->states[k], (fmi3Byte *)buf, size), "fmi3SerializeFMUState");
                switch (pick(4)) {
                case 0:
                    buf[pick((int)size)] ^= (unsigned char)(1 + pick(255));
                    break;
                case 1:
                    size = (size_t)pick((int)size);
                    break;
                case 2:
                    for (n = 0; n < size; n++)
                        buf[n] = (unsigned char)next();
                    break;
                default:
                    break;
                }
                check(deserialize(x->c, (const fmi3Byte *)buf, size, &copy), "fmi3DeserializeFMUState");
                if (copy) {
                    check(set_state(x->c, copy), "fmi3SetFMUState");
                    check(free_state(x->c, &copy), "fmi3FreeFMUState");
                }
                free(buf);
            }
            break;
        case 18: {
            const char *cats[3] = {"logAll", "logStatusError", pick(2) ? "noSuchCategory" : "logStatusWarning"};
            check(debug(x->c, (fmi3Boolean)pick(2), (size_t)pick(4), cats), "fmi3SetDebugLogging");
            break;
        }
        case 19: {
            fmi3UInt64 u[2];
            fmi3String sv[1] = {"a"};
            size_t ns = (size_t)pick(2);
            vr[0] = nstrings && pick(4) ? strings[pick(nstrings)] : (unsigned int)pick(MAX_VR);
            sv[0] = pick(8) ? any_string() : NULL;
            check(get_u64(x->c, vr, (size_t)pick(2), u, 1), "fmi3GetUInt64");
            check(set_string(x->c, vr, ns, sv, ns), "fmi3SetString");
            check(get_string(x->c, vr, ns, sv, ns), "fmi3GetString");
            check(event(x->c), "fmi3EnterEventMode");
            check(config(x->c), "fmi3EnterConfigurationMode");
            check(step_mode(x->c), "fmi3EnterStepMode");
            break;
        }
        default:
            check(set_real(x->c, NULL, 0, NULL, 0), "fmi3SetFloat64");
            check(get_real(x->c, NULL, 0, NULL, 0), "fmi3GetFloat64");
            break;
        }
    }
    for (it = 0; it < NINST; it++) {
        int k;
        if (!in[it].c)
            continue;
        for (k = 0; k < NSTATES; k++)
            if (in[it].states[k])
                free_state(in[it].c, &in[it].states[k]);
        free_instance(in[it].c);
    }
}

int main(int argc, char **argv)
{
    long iterations;
    if (argc < 9) {
        fprintf(stderr, "usage: fuzz LIBRARY GUID 2|3 SEED ITERATIONS REALS INTS BOOLS [INPUTS [RESOURCES [STRINGS "
                "[VALUE ...]]]]\n");
        return 2;
    }
    if (argc > 10 && strcmp(argv[10], "-") != 0) {
        snprintf(resource_uri, sizeof resource_uri, "file://%s", argv[10]);
        snprintf(resource_path, sizeof resource_path, "%s/", argv[10]);
    }
    nstrings = argc > 11 ? parse_vrs(argv[11], strings) : 0;
    nvalues = argc > 12 ? argc - 12 : 0;
    values = argv + 12;
#if !defined(__SANITIZE_ADDRESS__)
    {   /* 4 GB of address space: a huge parameter (a smoother window from a damaged state) makes
           malloc fail, which the FMU must survive, instead of swapping the machine to death */
        struct rlimit lim = {4UL << 30, 4UL << 30};
        setrlimit(RLIMIT_AS, &lim);
    }
#endif
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "fuzz: %s\n", dlerror());
        return 2;
    }
    guid = argv[2];
    version = atoi(argv[3]);
    rng_state = 0x9E3779B97F4A7C15ULL ^ strtoull(argv[4], NULL, 10);
    iterations = atol(argv[5]);
    nreals = parse_vrs(argv[6], reals);
    nints = parse_vrs(argv[7], ints);
    nbools = parse_vrs(argv[8], bools);
    ninputs = argc > 9 ? parse_vrs(argv[9], inputs) : 0;
    if (getenv("FUZZ_TRUE"))
        nforced = parse_vrs(getenv("FUZZ_TRUE"), forced);
    if (version == 3)
        fuzz3(iterations);
    else
        fuzz2(iterations);
    printf("ok %lu warning %lu discard %lu error %lu fatal %lu steps_ok %lu inits_ok %lu messages %lu\n", counts[0],
           counts[1], counts[2], counts[3], counts[4], steps_ok, inits_ok, messages);
    dlclose(lib);
    return 0;
}
