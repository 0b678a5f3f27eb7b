/* The step loop of auvnav's master (auvnav/cosim/master.py) in C, for systems whose every FMU is
 * native (no Python inside): the same calls in the same order as the master's Python loop, on
 * the FMUs' own functions, without a Python frame per call.
 *
 * Per step k (t = t0 + k h): Jacobi copies every component's outputs first; then each component
 * in order sets its connected inputs (from this step's upstream outputs, Gauss-Seidel, or from the
 * copy, Jacobi), steps and gets its outputs. Row k + 1: the outputs of every component, then the
 * inputs set for this step, as the master records them. A set/get status >= Error or a doStep
 * status >= Discard (or an FMI 3 terminateSimulation request) ends the loop; the caller learns
 * which component and call failed at which step.
 */
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

typedef int (*an_set_real2)(void *, const unsigned int *, size_t, const double *);
typedef int (*an_get_real2)(void *, const unsigned int *, size_t, double *);
typedef int (*an_do_step2)(void *, double, double, int);
typedef int (*an_set_real3)(void *, const unsigned int *, size_t, const double *, size_t);
typedef int (*an_get_real3)(void *, const unsigned int *, size_t, double *, size_t);
typedef int (*an_do_step3)(void *, double, double, bool, bool *, bool *, bool *, double *);

typedef struct {
    void *instance;
    int fmi3;
    void *set_real, *do_step, *get_real;
    int n_in, n_out;
    const unsigned int *in_vr, *out_vr;
    const int *src_component, *src_output;  /* per input: which component's which output */
    double *in, *out, *prev;                /* n_in, n_out, n_out values */
} an_loop_component;

#define AN_CALL_SET 1
#define AN_CALL_STEP 2
#define AN_CALL_GET 3

/* returns the number of steps completed; on a failure *fail_component and *fail_call are set */
long an_step_loop(an_loop_component *c, int n, double t0, double h, long k0, long nsteps, int jacobi,
                  double *rows, int width, int *fail_component, int *fail_call)
{
    long k;
    int i, j;
    *fail_component = -1;
    *fail_call = 0;
    for (k = 0; k < nsteps; k++) {
        double t = t0 + (double)(k0 + k) * h, *row = rows + (size_t)k * (size_t)width;
        if (jacobi)
            for (i = 0; i < n; i++)
                memcpy(c[i].prev, c[i].out, (size_t)c[i].n_out * sizeof(double));
        for (i = 0; i < n; i++) {
            an_loop_component *x = &c[i];
            int status;
            if (x->n_in) {
                for (j = 0; j < x->n_in; j++) {
                    an_loop_component *src = &c[x->src_component[j]];
                    x->in[j] = (jacobi ? src->prev : src->out)[x->src_output[j]];
                }
                status = x->fmi3 ? ((an_set_real3)x->set_real)(x->instance, x->in_vr, (size_t)x->n_in, x->in,
                                                               (size_t)x->n_in)
                                 : ((an_set_real2)x->set_real)(x->instance, x->in_vr, (size_t)x->n_in, x->in);
                if (status >= 3) {
                    *fail_component = i;
                    *fail_call = AN_CALL_SET;
                    return k;
                }
            }
            if (x->fmi3) {
                bool event = false, terminate = false, early = false;
                double last = 0.0;
                status = ((an_do_step3)x->do_step)(x->instance, t, h, true, &event, &terminate, &early, &last);
                if (status == 0 && terminate)
                    status = 2;
            } else {
                status = ((an_do_step2)x->do_step)(x->instance, t, h, 1);
            }
            if (status >= 2) {
                *fail_component = i;
                *fail_call = AN_CALL_STEP;
                return k;
            }
            if (x->n_out) {
                status = x->fmi3 ? ((an_get_real3)x->get_real)(x->instance, x->out_vr, (size_t)x->n_out, x->out,
                                                               (size_t)x->n_out)
                                 : ((an_get_real2)x->get_real)(x->instance, x->out_vr, (size_t)x->n_out, x->out);
                if (status >= 3) {
                    *fail_component = i;
                    *fail_call = AN_CALL_GET;
                    return k;
                }
            }
        }
        j = 0;
        for (i = 0; i < n; i++) {
            memcpy(row + j, c[i].out, (size_t)c[i].n_out * sizeof(double));
            j += c[i].n_out;
        }
        for (i = 0; i < n; i++) {
            memcpy(row + j, c[i].in, (size_t)c[i].n_in * sizeof(double));
            j += c[i].n_in;
        }
    }
    return nsteps;
}
