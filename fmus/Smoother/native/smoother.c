/* Smoother FMU in C: the one-scan moving average of the estimate (thesis Appendix D, FILTXY.m),
 * the port of auvnav/smoother.py (MovingAverage, TrackSmoother):
 *
 *   y[n] = y[n-1] + (x[n] - x[n-N]) / N     on both coordinates,
 *
 * the window filled with the input at initialization (the navigator's initial estimate, as
 * FILTXY.m fills it with phat(:, 1)).
 */

#define AN_STEP_RULE AN_STEP_REFUSE             /* the window counts samples: one per step (sample_period) */

/* the longest window: 2^24 samples (104 hours of pings, 256 MB for the two); a longer one is
 * refused rather than have the host's memory thrash (the Python core has no such limit) */
#define AN_MAX_WINDOW 16777216

typedef struct {
    int window, index;
    double x, y;
} an_model;

typedef struct {
    double *bx, *by;        /* the window of each coordinate, 'window' samples */
    int capacity;
} an_dyn;

static void model_publish(const an_model *m, an_values *v)
{
    v->r[AN_R_x] = m->x;
    v->r[AN_R_y] = m->y;
}

static int an_window_alloc(an_instance *inst, an_dyn *d, int window)
{
    if (d->capacity == window && d->bx && d->by)
        return AN_OK;
    free(d->bx);
    free(d->by);
    d->capacity = 0;
    d->bx = (double *)malloc((size_t)window * sizeof(double));
    d->by = (double *)malloc((size_t)window * sizeof(double));
    if (!d->bx || !d->by) {
        free(d->bx);
        free(d->by);
        d->bx = d->by = NULL;
        return an_fail(inst, "window = %d: cannot allocate the window", window);
    }
    d->capacity = window;
    return AN_OK;
}

static int model_setup(an_instance *inst, const an_values *v, an_model *m, an_dyn *d)
{
    int window = v->i[AN_I_window], k;
    double x0 = v->r[AN_R_x_in], y0 = v->r[AN_R_y_in];
    memset(m, 0, sizeof *m);
    if (window < 1)
        return an_fail(inst, "window must be >= 1, got %d", window);
    if (window > AN_MAX_WINDOW)
        return an_fail(inst, "window = %d is too long: at most %d samples (%.0f hours of 0.0225 s pings)", window,
                       AN_MAX_WINDOW, AN_MAX_WINDOW * 0.0225 / 3600.0);
    if (an_window_alloc(inst, d, window) != AN_OK)
        return AN_FAIL;
    for (k = 0; k < window; k++) {
        d->bx[k] = x0;
        d->by[k] = y0;
    }
    m->window = window;
    m->index = 0;
    m->x = x0;
    m->y = y0;
    return AN_OK;
}

static int model_step(an_instance *inst, an_values *v, an_model *m, an_dyn *d, double t, double h)
{
    double x = v->r[AN_R_x_in], y = v->r[AN_R_y_in];
    double old_x = d->bx[m->index], old_y = d->by[m->index];
    (void)inst;
    (void)t;
    (void)h;
    d->bx[m->index] = x;
    d->by[m->index] = y;
    m->index = (m->index + 1) % m->window;
    m->x += (x - old_x) / (double)m->window;
    m->y += (y - old_y) / (double)m->window;
    return AN_OK;
}

static void model_free(an_dyn *d)
{
    free(d->bx);
    free(d->by);
    d->bx = d->by = NULL;
    d->capacity = 0;
}

/* FMU state: the two windows */
static size_t model_dyn_bytes(const an_model *m, const an_dyn *d)
{
    (void)d;
    return 2u * (size_t)m->window * sizeof(double);
}

static void model_dyn_save(const an_model *m, const an_dyn *d, unsigned char *out)
{
    size_t n = (size_t)m->window * sizeof(double);
    if (n) {
        memcpy(out, d->bx, n);
        memcpy(out + n, d->by, n);
    }
}

static int model_dyn_load(an_instance *inst, const an_model *m, an_dyn *d, const unsigned char *in, size_t n)
{
    size_t half = (size_t)m->window * sizeof(double);
    if (m->window < 0 || m->window > AN_MAX_WINDOW || n != 2 * half || (m->window > 0 && (m->index < 0 || m->index >= m->window)))
        return an_fail(inst, "FMU state: the smoother window does not match (%lu bytes for window %d)",
                       (unsigned long)n, m->window);
    if (m->window == 0) {                       /* a state saved before initialization */
        model_free(d);
        return AN_OK;
    }
    if (an_window_alloc(inst, d, m->window) != AN_OK)
        return AN_FAIL;
    memcpy(d->bx, in, half);
    memcpy(d->by, in + half, half);
    return AN_OK;
}

/* a state from a host (deserialized) must keep every count in range */
static int model_state_valid(const an_model *m)
{
    return m->window >= 0 && m->window <= AN_MAX_WINDOW && (m->window == 0 ? m->index == 0 : (m->index >= 0 && m->index < m->window));
}
