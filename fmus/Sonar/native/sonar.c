/* Sonar FMU in C: the scanning sonar (Tritech ST1000, thesis Appendix B), the port of
 * auvnav/sonar.py (ScanningSonar, SonarParameters, surface_casters).
 *
 * Each step pings the true world along the beam (vehicle heading + head angle), returns the range
 * to the first reflecting surface with noise rho (1 + sigma_r n) and the bearing head + sigma_b n
 * (body axes), then turns the head by scan_rate h. Nothing in [range_min, range_max]: range 0.
 * Reverberation (dropouts, false returns inside and beyond the walls) draws two uniforms a ping
 * from its own stream, and only when one of its probabilities is > 0. Streams 21, 22, 23.
 *
 * The vehicle's clearance from the true world (the port of auvnav/collision.py, ClearanceMonitor):
 * the distance from (x, y) to the nearest surface, and, once a step's straight move reaches one
 * (a ray cast along the move), minus the distance to the surface hit, at least 1e-12 ft.
 */

#define AN_STEP_RULE AN_STEP_REFUSE             /* one ping per step, the head turning scan_rate * sample_period */

#define AN_STREAM_RANGE 21
#define AN_STREAM_BEARING 22
#define AN_STREAM_REVERB 23

#define AN_TOUCH 1e-12                      /* clearance after a collision is at most minus this [ft] */

typedef struct {
    double range_min, range_max, scan_rate, head_start, range_sigma, bearing_sigma;
    double p_false_in, p_false_out, p_dropout;
    int reverberant;
    int inertial;                               /* bearing_frame 1: head and bearing in inertial axes */
    int ncasters;
    an_caster casters[AN_SLOTS * 4];
    an_pcg64 range_noise, bearing_noise, reverb;
    double head, range, bearing;
    int surface;
    /* ClearanceMonitor: per caster a segment's (ex, ey, 1 / |e|^2) or a line's 1 / |(a, b)| */
    double seg_ex[AN_SLOTS * 4], seg_ey[AN_SLOTS * 4], seg_inv[AN_SLOTS * 4], line_k[AN_SLOTS * 4];
    double clearance, px, py;
    int clearance_surface, hit, has_pos;
} an_model;

typedef struct {
    int unused;
} an_dyn;

static void model_publish(const an_model *m, an_values *v)
{
    v->r[AN_R_range] = m->range;
    v->r[AN_R_bearing] = m->bearing;
    v->r[AN_R_head] = m->head;
    v->r[AN_R_surface] = (double)m->surface;
    v->r[AN_R_clearance] = m->clearance;
    v->r[AN_R_clearance_surface] = (double)m->clearance_surface;
}

/* ------------------------------------------------------------------ clearance (auvnav/collision.py) */

/* Python's max(a, b) and min(a, b) of two floats (the first unless the second is larger / smaller) */
static double an_pymax(double a, double b) { return b > a ? b : a; }

/* collision.distance of a caster (a line, segment or circle) */
static double an_distance(const an_caster *s, double x, double y)
{
    if (s->kind == AN_KIND_LINE)
        return fabs(s->a * x + s->b * y + s->c) / py_hypot(s->a, s->b);
    if (s->kind == AN_KIND_SEGMENT) {
        double ex = s->c - s->a, ey = s->d - s->b, f;
        f = ((x - s->a) * ex + (y - s->b) * ey) / (ex * ex + ey * ey);
        f = py_min(an_pymax(f, 0.0), 1.0);
        return py_hypot(x - s->a - f * ex, y - s->b - f * ey);
    }
    return fabs(py_hypot(x - s->a, y - s->b) - s->c);
}

/* ClearanceMonitor.__init__: the constants of every caster */
static void an_clearance_init(an_model *m)
{
    int i;
    for (i = 0; i < m->ncasters; i++) {
        const an_caster *s = &m->casters[i];
        m->seg_ex[i] = m->seg_ey[i] = m->seg_inv[i] = m->line_k[i] = 0.0;
        if (s->kind == AN_KIND_SEGMENT) {
            m->seg_ex[i] = s->c - s->a;
            m->seg_ey[i] = s->d - s->b;
            m->seg_inv[i] = 1.0 / (pow(s->c - s->a, 2.0) + pow(s->d - s->b, 2.0));
        } else if (s->kind == AN_KIND_LINE) {
            m->line_k[i] = 1.0 / py_hypot(s->a, s->b);
        }
    }
    m->clearance = INFINITY;
    m->clearance_surface = 0;
    m->hit = 0;
    m->has_pos = 0;
}

/* ClearanceMonitor._nearest: the segments first (squared distances), then the lines and circles */
static void an_clearance_nearest(an_model *m, double x, double y)
{
    double best2 = INFINITY, best;
    int i, code = 0;
    for (i = 0; i < m->ncasters; i++) {
        const an_caster *s = &m->casters[i];
        double wx, wy, f, qx, qy, d2;
        if (s->kind != AN_KIND_SEGMENT)
            continue;
        wx = x - s->a;
        wy = y - s->b;
        f = (wx * m->seg_ex[i] + wy * m->seg_ey[i]) * m->seg_inv[i];
        if (f < 0.0)
            f = 0.0;
        else if (f > 1.0)
            f = 1.0;
        qx = wx - f * m->seg_ex[i];
        qy = wy - f * m->seg_ey[i];
        d2 = qx * qx + qy * qy;
        if (d2 < best2) {
            best2 = d2;
            code = s->code;
        }
    }
    best = sqrt(best2);
    for (i = 0; i < m->ncasters; i++) {
        const an_caster *s = &m->casters[i];
        double d;
        if (s->kind == AN_KIND_SEGMENT)
            continue;
        if (s->kind == AN_KIND_LINE)
            d = fabs(s->a * x + s->b * y + s->c) * m->line_k[i];
        else
            d = fabs(py_hypot(x - s->a, y - s->b) - s->c);
        if (d < best) {
            best = d;
            code = s->code;
        }
    }
    m->clearance = best;
    m->clearance_surface = code;
}

/* the caster of a surface code (ClearanceMonitor._by_code) */
static const an_caster *an_caster_of(const an_model *m, int code)
{
    int i;
    for (i = 0; i < m->ncasters; i++)
        if (m->casters[i].code == code)
            return &m->casters[i];
    return NULL;
}

/* ClearanceMonitor.start */
static void an_clearance_start(an_model *m, double x, double y)
{
    m->px = x;
    m->py = y;
    m->has_pos = 1;
    m->hit = 0;
    an_clearance_nearest(m, x, y);
}

/* ClearanceMonitor.update: the vehicle has moved in a straight line to (x, y) */
static void an_clearance_update(an_model *m, double x, double y)
{
    double x0, y0, dx, dy, move;
    if (!m->has_pos) {
        an_clearance_start(m, x, y);
        return;
    }
    x0 = m->px;
    y0 = m->py;
    m->px = x;
    m->py = y;
    if (m->hit) {
        const an_caster *s = an_caster_of(m, m->clearance_surface);     /* never NULL once hit */
        m->clearance = s ? -an_pymax(an_distance(s, x, y), AN_TOUCH) : -AN_TOUCH;
        return;
    }
    dx = x - x0;
    dy = y - y0;
    move = py_hypot(dx, dy);
    if (move > 0.0 && move >= m->clearance) {
        double ux = dx / move, uy = dy / move, best = INFINITY;
        int i, code = 0;
        for (i = 0; i < m->ncasters; i++) {
            double t = an_ray(&m->casters[i], x0, y0, ux, uy);
            if (t < best) {
                best = t;
                code = m->casters[i].code;
            }
        }
        if (code != 0 && best <= move) {    /* a surface was hit (none from a non-finite point) */
            m->hit = 1;
            m->clearance_surface = code;
            m->clearance = -an_pymax(an_distance(an_caster_of(m, code), x, y), AN_TOUCH);
            return;
        }
    }
    an_clearance_nearest(m, x, y);
}

static int model_setup(an_instance *inst, const an_values *v, an_model *m, an_dyn *d)
{
    static const an_slot_vars world_vars = AN_SLOT_VARS(world);
    static const char *const sigma_names[2] = {"range_noise", "bearing_noise"};
    static const char *const p_names[3] = {"p_false_in", "p_false_out", "p_dropout"};
    int i, seed = v->i[AN_I_seed];
    double sigmas[2], probabilities[3], total;
    an_environment world;
    (void)d;

    memset(m, 0, sizeof *m);
    if (an_environment_from_values(inst, "world", v, &world_vars, &world) != AN_OK)
        return AN_FAIL;
    m->range_min = v->r[AN_R_range_min];
    m->range_max = v->r[AN_R_range_max];
    m->scan_rate = v->r[AN_R_scan_rate];
    m->head_start = v->r[AN_R_head_start];
    m->range_sigma = v->r[AN_R_range_noise];
    m->bearing_sigma = v->r[AN_R_bearing_noise];
    m->p_false_in = v->r[AN_R_p_false_in];
    m->p_false_out = v->r[AN_R_p_false_out];
    m->p_dropout = v->r[AN_R_p_dropout];
    /* SonarParameters.check */
    if (!(0.0 <= m->range_min && m->range_min < m->range_max))
        return an_fail(inst, "range_min/range_max must satisfy 0 <= range_min < range_max, got %s, %s",
                       AN_REPR(m->range_min), AN_REPR(m->range_max));
    if (!isfinite(m->scan_rate))
        return an_fail(inst, "scan_rate must be finite, got %s", AN_REPR(m->scan_rate));
    sigmas[0] = m->range_sigma;
    sigmas[1] = m->bearing_sigma;
    for (i = 0; i < 2; i++)
        if (!(sigmas[i] >= 0.0))
            return an_fail(inst, "%s must be >= 0, got %s", sigma_names[i], AN_REPR(sigmas[i]));
    probabilities[0] = m->p_false_in;
    probabilities[1] = m->p_false_out;
    probabilities[2] = m->p_dropout;
    for (i = 0; i < 3; i++)
        if (!(0.0 <= probabilities[i] && probabilities[i] <= 1.0))
            return an_fail(inst, "%s must be a probability in [0, 1], got %s", p_names[i], AN_REPR(probabilities[i]));
    total = m->p_false_in + m->p_false_out + m->p_dropout;
    if (total > 1.0)
        return an_fail(inst, "p_false_in + p_false_out + p_dropout must be <= 1, got %s", AN_REPR(total));
    if (v->i[AN_I_bearing_frame] != 0 && v->i[AN_I_bearing_frame] != 1)
        return an_fail(inst, "bearing_frame must be 0 (body axes) or 1 (inertial axes), got %d", v->i[AN_I_bearing_frame]);
    m->inertial = v->i[AN_I_bearing_frame] == 1;
    m->reverberant = m->p_false_in > 0.0 || m->p_false_out > 0.0 || m->p_dropout > 0.0;
    m->head = py_mod(m->head_start, 360.0);
    if (seed < 0)
        return an_fail(inst, "seed must be a whole number >= 0, got %d", seed);
    an_pcg64_seed(&m->range_noise, (uint64_t)seed, AN_STREAM_RANGE);
    an_pcg64_seed(&m->bearing_noise, (uint64_t)seed, AN_STREAM_BEARING);
    an_pcg64_seed(&m->reverb, (uint64_t)seed, AN_STREAM_REVERB);
    m->ncasters = an_surface_casters(&world, m->casters);
    m->range = 0.0;
    m->bearing = m->head;
    m->surface = 0;
    an_clearance_init(m);
    an_clearance_start(m, v->r[AN_R_x], v->r[AN_R_y]);     /* ScanningSonar.locate */
    return AN_OK;
}

/* _reverberate: dropout, false return inside the walls or multipath beyond them */
static double an_reverberate(an_model *m, double rng, double rho)
{
    double u1 = an_uniform(&m->reverb);
    double u2 = an_uniform(&m->reverb);
    if (u1 < m->p_dropout)
        return 0.0;
    u1 -= m->p_dropout;
    if (u1 < m->p_false_in) {
        double top = py_min(rho, m->range_max);
        return m->range_min + u2 * (top - m->range_min);
    }
    u1 -= m->p_false_in;
    if (u1 < m->p_false_out && rng > 0.0) {
        double far = rho * (2.0 - u2);          /* in (rho, 2 rho] */
        return far <= m->range_max ? far : 0.0;
    }
    return rng;
}

static int model_step(an_instance *inst, an_values *v, an_model *m, an_dyn *d, double t, double h)
{
    double x = v->r[AN_R_x], y = v->r[AN_R_y], theta = v->r[AN_R_theta];
    double a, dx, dy, rho = INFINITY, n_r, n_b, rng;
    int i, code = 0;
    (void)d;
    (void)t;
    an_clearance_update(m, x, y);               /* the vehicle has moved to (x, y) */
    if (m->inertial)
        theta = 0.0;                            /* the head is in inertial axes: the beam is the head angle */
    /* cast: the beam's centre line against every surface, nearest first hit */
    a = py_radians(theta + m->head);
    if (isinf(a))                               /* math.cos raises on an infinite angle */
        return an_fail(inst, "ValueError: math domain error (beam angle %s deg)", AN_REPR(theta + m->head));
    dx = cos(a);
    dy = sin(a);
    for (i = 0; i < m->ncasters; i++) {
        double tt = an_ray(&m->casters[i], x, y, dx, dy);
        if (tt < rho) {
            rho = tt;
            code = m->casters[i].code;
        }
    }
    /* ping */
    n_r = an_normal(&m->range_noise);
    n_b = an_normal(&m->bearing_noise);
    if (m->range_min <= rho && rho <= m->range_max) {
        rng = rho * (1.0 + m->range_sigma * n_r);
    } else {
        rng = 0.0;
        code = 0;
    }
    if (m->reverberant)
        rng = an_reverberate(m, rng, rho);
    m->surface = code;
    m->range = rng;
    m->bearing = m->head + m->bearing_sigma * n_b;
    /* advance */
    m->head = py_mod(m->head + m->scan_rate * h, 360.0);
    return AN_OK;
}

static void model_free(an_dyn *d) { (void)d; }
static size_t model_dyn_bytes(const an_model *m, const an_dyn *d) { (void)m; (void)d; return 0; }
static void model_dyn_save(const an_model *m, const an_dyn *d, unsigned char *out) { (void)m; (void)d; (void)out; }
static int model_dyn_load(an_instance *inst, const an_model *m, an_dyn *d, const unsigned char *in, size_t n)
{
    (void)inst; (void)m; (void)d; (void)in;
    return n == 0 ? AN_OK : AN_FAIL;
}

/* a state from a host (deserialized) must keep every count in range */
static int model_state_valid(const an_model *m)
{
    if (!(m->ncasters >= 0 && m->ncasters <= AN_SLOTS * 4))
        return 0;
    /* after a hit the surface hit must be one of the casters */
    return !m->hit || an_caster_of(m, m->clearance_surface) != NULL;
}
