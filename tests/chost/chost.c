/* A small FMI 2.0 co-simulation host in C99: loads FMUs with dlopen, couples them as auvnav's
 * master does in Jacobi mode and writes the same results.csv (time, every output, every input).
 *
 *   chost PLAN RESULTS.csv [--profile] [--exit return|_exit]
 *
 * PLAN (written by tests/test_chost.py from an SSP system and the FMUs' modelDescription.xml):
 *
 *   start 0          stop 72        step 0.0225      steps 3200
 *   component NAME LIBRARY RESOURCE_URI GUID        one per FMU, upstream first
 *   param R|I|B VR VALUE                            parameters of the last component
 *   param S VR TEXT                                 a String parameter: the rest of the line (may be empty)
 *   output VR COLUMN                                a recorded output of the last component
 *   input VR SOURCE_COMPONENT SOURCE_OUTPUT COLUMN  a connected input (indices, 0-based)
 *
 * Initialization, component by component in that order: fmi2SetupExperiment,
 * fmi2EnterInitializationMode, the parameters, the inputs from the upstream components'
 * initialized outputs (a feedback input keeps its start value), fmi2ExitInitializationMode,
 * fmi2GetReal of the outputs. Each step: every
 * component's inputs from the outputs of the previous communication point (every coupling one
 * step late), fmi2DoStep, fmi2GetReal. Row k: time k * step, the outputs, then the inputs set for
 * that step (row 0: those the first step sets, from the initialized outputs).
 *
 * stderr gets the FMUs' log messages and, at the end, "loop_seconds S", "libpython_loaded yes|no"
 * (from /proc/self/maps) and with --profile "fmu_seconds NAME S" (time inside each FMU's calls).
 *
 * Ending the process: FMUs that run Python (pythonfmu) need the host to preload libpython and
 * find the Python packages (LD_PRELOAD, PYTHONHOME, PYTHONPATH: see tests/chost/README.md). Such
 * a process aborts in exit() after pythonfmu finalized the interpreter (a destructor of numpy's
 * bundled libraries runs after that); --exit _exit ends with _exit(status) once the results are
 * written and flushed, which every host holding a numpy-using pythonfmu FMU has to do.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define MAX_COMPONENTS 16
#define MAX_PORTS 128
#define MAX_PARAMS 256

typedef struct {
    char type;
    unsigned int vr;
    double value;
    char *text;             /* type 'S' */
} param_t;

typedef struct {
    char name[128], lib[4096], resources[4096], guid[256];
    void *handle;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2SetStringTYPE *set_string;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    int nparams, nout, nin;
    param_t params[MAX_PARAMS];
    fmi2ValueReference out_vr[MAX_PORTS], in_vr[MAX_PORTS];
    int in_src_comp[MAX_PORTS], in_src_out[MAX_PORTS];
    char out_col[MAX_PORTS][160], in_col[MAX_PORTS][160];
    double out[MAX_PORTS], prev[MAX_PORTS], in[MAX_PORTS];
    double seconds;
} component_t;

static component_t comps[MAX_COMPONENTS];
static int ncomps;
static double t_start, t_stop, h;
static long nsteps;
static int profile, unload;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    static const char *const names[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
    va_list ap;
    (void)env;
    fprintf(stderr, "%s: %s [%s]: ", status >= 0 && status <= 5 ? names[status] : "?", name ? name : "?",
            category ? category : "");
    va_start(ap, message);
    vfprintf(stderr, message ? message : "", ap);
    va_end(ap);
    fputc('\n', stderr);
}

static void *calloc_cb(size_t n, size_t size) { return calloc(n, size); }
static void free_cb(void *p) { free(p); }

static const fmi2CallbackFunctions callbacks = {logger, calloc_cb, free_cb, NULL, NULL};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void die(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("chost: ", stderr);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    exit(2);
}

static void *sym(component_t *c, const char *name)
{
    void *f = dlsym(c->handle, name);
    if (!f)
        die("%s: %s has no %s", c->name, c->lib, name);
    return f;
}

static void read_plan(const char *path)
{
    char line[16384], word[64];
    FILE *f = fopen(path, "r");
    if (!f)
        die("cannot open the plan %s", path);
    while (fgets(line, sizeof line, f)) {
        component_t *c = ncomps ? &comps[ncomps - 1] : NULL;
        if (sscanf(line, "%63s", word) != 1 || word[0] == '#')
            continue;
        if (!strcmp(word, "start"))
            sscanf(line, "%*s %lf", &t_start);
        else if (!strcmp(word, "stop"))
            sscanf(line, "%*s %lf", &t_stop);
        else if (!strcmp(word, "step"))
            sscanf(line, "%*s %lf", &h);
        else if (!strcmp(word, "steps"))
            sscanf(line, "%*s %ld", &nsteps);
        else if (!strcmp(word, "component")) {
            if (ncomps == MAX_COMPONENTS)
                die("more than %d components", MAX_COMPONENTS);
            c = &comps[ncomps++];
            if (sscanf(line, "%*s %127s %4095s %4095s %255s", c->name, c->lib, c->resources, c->guid) != 4)
                die("bad line: %s", line);
        } else if (!c) {
            die("'%s' before the first component", word);
        } else if (!strcmp(word, "param")) {
            param_t *p = &c->params[c->nparams];
            int used = 0;
            if (c->nparams == MAX_PARAMS || sscanf(line, "%*s %c %u%n", &p->type, &p->vr, &used) != 2)
                die("bad line: %s", line);
            if (p->type == 'S') {
                char *text = line + used, *end;
                if (*text == ' ')
                    text++;
                end = text + strcspn(text, "\r\n");
                *end = '\0';
                p->text = (char *)malloc(strlen(text) + 1);
                if (!p->text)
                    die("out of memory");
                strcpy(p->text, text);
            } else if (sscanf(line + used, "%lf", &p->value) != 1) {
                die("bad line: %s", line);
            }
            c->nparams++;
        } else if (!strcmp(word, "output")) {
            if (c->nout == MAX_PORTS || sscanf(line, "%*s %u %159s", &c->out_vr[c->nout], c->out_col[c->nout]) != 2)
                die("bad line: %s", line);
            c->nout++;
        } else if (!strcmp(word, "input")) {
            int k = c->nin;
            if (k == MAX_PORTS || sscanf(line, "%*s %u %d %d %159s", &c->in_vr[k], &c->in_src_comp[k],
                                         &c->in_src_out[k], c->in_col[k]) != 4)
                die("bad line: %s", line);
            c->nin++;
        } else {
            die("unknown plan line: %s", line);
        }
    }
    fclose(f);
    if (!(h > 0) || nsteps < 1 || !ncomps)
        die("the plan needs step > 0, steps >= 1 and a component");
}

static void load(component_t *c)
{
    c->handle = dlopen(c->lib, RTLD_NOW | RTLD_LOCAL);
    if (!c->handle)
        die("%s: dlopen failed: %s", c->name, dlerror());
    c->instantiate = (fmi2InstantiateTYPE *)sym(c, "fmi2Instantiate");
    c->free_instance = (fmi2FreeInstanceTYPE *)sym(c, "fmi2FreeInstance");
    c->setup_experiment = (fmi2SetupExperimentTYPE *)sym(c, "fmi2SetupExperiment");
    c->enter_init = (fmi2EnterInitializationModeTYPE *)sym(c, "fmi2EnterInitializationMode");
    c->exit_init = (fmi2ExitInitializationModeTYPE *)sym(c, "fmi2ExitInitializationMode");
    c->terminate = (fmi2TerminateTYPE *)sym(c, "fmi2Terminate");
    c->set_real = (fmi2SetRealTYPE *)sym(c, "fmi2SetReal");
    c->set_integer = (fmi2SetIntegerTYPE *)sym(c, "fmi2SetInteger");
    c->set_boolean = (fmi2SetBooleanTYPE *)sym(c, "fmi2SetBoolean");
    c->set_string = (fmi2SetStringTYPE *)sym(c, "fmi2SetString");
    c->get_real = (fmi2GetRealTYPE *)sym(c, "fmi2GetReal");
    c->do_step = (fmi2DoStepTYPE *)sym(c, "fmi2DoStep");
}

static void check(component_t *c, fmi2Status status, const char *call, long step)
{
    if (status == fmi2OK || status == fmi2Warning)
        return;
    fprintf(stderr, "chost: %s: %s failed (status %d) at step %ld\n", c->name, call, (int)status, step);
    fflush(stdout);
    fflush(stderr);
    _exit(1);
}

static void set_inputs(component_t *c, int from_prev)
{
    int k;
    for (k = 0; k < c->nin; k++) {
        component_t *src = &comps[c->in_src_comp[k]];
        c->in[k] = from_prev ? src->prev[c->in_src_out[k]] : src->out[c->in_src_out[k]];
    }
}

static int libpython_loaded(void)
{
    char line[4096];
    int found = 0;
    FILE *f = fopen("/proc/self/maps", "r");
    if (!f)
        return -1;
    while (fgets(line, sizeof line, f))
        if (strstr(line, "libpython"))
            found = 1;
    fclose(f);
    return found;
}

int main(int argc, char **argv)
{
    const char *exit_mode = "return";
    double *rows, loop0, loop1;
    long step;
    int i, k, a, width = 0;
    FILE *out;

    if (argc < 3)
        die("usage: chost PLAN RESULTS.csv [--profile] [--exit return|_exit]");
    for (a = 3; a < argc; a++) {
        if (!strcmp(argv[a], "--profile"))
            profile = 1;
        else if (!strcmp(argv[a], "--dlclose"))
            unload = 1;
        else if (!strcmp(argv[a], "--exit") && a + 1 < argc)
            exit_mode = argv[++a];
        else
            die("unknown option %s", argv[a]);
    }
    read_plan(argv[1]);
    for (i = 0; i < ncomps; i++) {
        component_t *c = &comps[i];
        load(c);
        c->c = c->instantiate(c->name, fmi2CoSimulation, c->guid, c->resources, &callbacks, fmi2False, fmi2True);
        if (!c->c)
            die("%s: fmi2Instantiate returned NULL", c->name);
        width += c->nout + c->nin;
    }
    /* initialization, upstream first */
    for (i = 0; i < ncomps; i++) {
        component_t *c = &comps[i];
        check(c, c->setup_experiment(c->c, fmi2False, 0.0, t_start, fmi2True, t_stop), "fmi2SetupExperiment", 0);
        check(c, c->enter_init(c->c), "fmi2EnterInitializationMode", 0);
        for (k = 0; k < c->nparams; k++) {
            param_t *p = &c->params[k];
            if (p->type == 'R') {
                check(c, c->set_real(c->c, &p->vr, 1, &p->value), "fmi2SetReal", 0);
            } else if (p->type == 'I') {
                fmi2Integer v = (fmi2Integer)p->value;
                check(c, c->set_integer(c->c, &p->vr, 1, &v), "fmi2SetInteger", 0);
            } else if (p->type == 'S') {
                fmi2String v = p->text;
                check(c, c->set_string(c->c, &p->vr, 1, &v), "fmi2SetString", 0);
            } else {
                fmi2Boolean v = p->value != 0.0;
                check(c, c->set_boolean(c->c, &p->vr, 1, &v), "fmi2SetBoolean", 0);
            }
        }
        /* inputs from the components initialized before this one; a feedback input (its source
         * comes later in the order, as in a closed loop) keeps its start value until the first step */
        set_inputs(c, 0);
        for (k = 0; k < c->nin; k++)
            if (c->in_src_comp[k] < i)
                check(c, c->set_real(c->c, &c->in_vr[k], 1, &c->in[k]), "fmi2SetReal", 0);
        check(c, c->exit_init(c->c), "fmi2ExitInitializationMode", 0);
        if (c->nout)
            check(c, c->get_real(c->c, c->out_vr, (size_t)c->nout, c->out), "fmi2GetReal", 0);
    }
    rows = (double *)malloc((size_t)(nsteps + 1) * (size_t)(width + 1) * sizeof(double));
    if (!rows)
        die("out of memory for %ld rows", nsteps + 1);
#define ROW(s) (rows + (size_t)(s) * (size_t)(width + 1))
    /* row 0 records the inputs the first step sets: every source's initialized output */
    for (i = 0; i < ncomps; i++)
        set_inputs(&comps[i], 0);
    {
        double *r = ROW(0);
        int j = 0;
        r[j++] = t_start;
        for (i = 0; i < ncomps; i++)
            for (k = 0; k < comps[i].nout; k++)
                r[j++] = comps[i].out[k];
        for (i = 0; i < ncomps; i++)
            for (k = 0; k < comps[i].nin; k++)
                r[j++] = comps[i].in[k];
    }
    /* the step loop: Jacobi */
    loop0 = now();
    for (step = 0; step < nsteps; step++) {
        double t = t_start + (double)step * h, *r;
        int j = 0;
        for (i = 0; i < ncomps; i++)
            memcpy(comps[i].prev, comps[i].out, (size_t)comps[i].nout * sizeof(double));
        for (i = 0; i < ncomps; i++) {
            component_t *c = &comps[i];
            double t0 = profile ? now() : 0.0;
            set_inputs(c, 1);
            if (c->nin)
                check(c, c->set_real(c->c, c->in_vr, (size_t)c->nin, c->in), "fmi2SetReal", step + 1);
            check(c, c->do_step(c->c, t, h, fmi2True), "fmi2DoStep", step + 1);
            if (c->nout)
                check(c, c->get_real(c->c, c->out_vr, (size_t)c->nout, c->out), "fmi2GetReal", step + 1);
            if (profile)
                c->seconds += now() - t0;
        }
        r = ROW(step + 1);
        r[j++] = t_start + (double)(step + 1) * h;
        for (i = 0; i < ncomps; i++)
            for (k = 0; k < comps[i].nout; k++)
                r[j++] = comps[i].out[k];
        for (i = 0; i < ncomps; i++)
            for (k = 0; k < comps[i].nin; k++)
                r[j++] = comps[i].in[k];
    }
    loop1 = now();
    for (i = 0; i < ncomps; i++) {
        comps[i].terminate(comps[i].c);
        comps[i].free_instance(comps[i].c);
    }
    if (unload)
        for (i = ncomps - 1; i >= 0; i--)
            dlclose(comps[i].handle);
    out = fopen(argv[2], "w");
    if (!out)
        die("cannot write %s", argv[2]);
    fputs("time", out);
    for (i = 0; i < ncomps; i++)
        for (k = 0; k < comps[i].nout; k++)
            fprintf(out, ",%s", comps[i].out_col[k]);
    for (i = 0; i < ncomps; i++)
        for (k = 0; k < comps[i].nin; k++)
            fprintf(out, ",%s", comps[i].in_col[k]);
    fputc('\n', out);
    for (step = 0; step <= nsteps; step++) {
        double *r = ROW(step);
        int j;
        fprintf(out, "%.17g", r[0]);
        for (j = 1; j <= width; j++)
            fprintf(out, ",%.17g", r[j]);
        fputc('\n', out);
    }
    fclose(out);
    free(rows);
    fprintf(stderr, "loop_seconds %.9f\n", loop1 - loop0);
    fprintf(stderr, "libpython_loaded %s\n", libpython_loaded() == 1 ? "yes" : "no");
    if (profile)
        for (i = 0; i < ncomps; i++)
            fprintf(stderr, "fmu_seconds %s %.9f\n", comps[i].name, comps[i].seconds);
    fflush(stdout);
    fflush(stderr);
    if (!strcmp(exit_mode, "_exit"))
        _exit(0);
    return 0;
}
