/* EkfNavigator FMU in C: the extended Kalman filter navigator, the port of auvnav/ekf.py
 * (EkfNavigator, first_hit, range_jacobian), operation for operation.
 *
 *   state s = [x, y, vx, vy]; predict s <- F s, P <- F P F^T + Q (constant velocity, white
 *   acceleration plus a position random walk); the velocimeter and compass as two scalar
 *   measurements along and across the measured heading; the sonar range along the beam against
 *   the first modeled surface the beam from the estimate hits (a wall: the ray-cast range,
 *   linearized by implicit differentiation; a buoy: a point target, two linear measurements
 *   gated jointly with 2 degrees of freedom; nothing: the tip's distance to the nearest surface,
 *   tip_fallback). Every update is scalar, Joseph form written out for the 4 states.
 *
 * Python's float ** is the C library's pow, which is not x * x in the last bit now and then, and
 * a compiler folds pow(x, 2.0) into x * x: an_pow keeps the call. math.erfc, math.log and
 * math.sqrt are the C library's. A NaN on any input holds the estimate for the step
 * (AN_HOLD_ON_NAN). Deterministic: no noise is drawn.
 */

#define AN_HOLD_ON_NAN 1                        /* the instance holds the state on a NaN input */
#define AN_STEP_RULE AN_STEP_REFUSE             /* one ping per step (sample_period) */
/* the border point holds its value until the first return (held("tip_x") of the Python slave):
 * its first value is what the slave declares, the start of x0, y0 */
#define AN_START_VALUES(v) ((v)->r[AN_R_border_x] = AN_START_R_x0, (v)->r[AN_R_border_y] = AN_START_R_y0)

#define AN_MAX_CASTERS (AN_SLOTS * 4)
#define AN_MIN_SPEED_SIGMA 1e-3     /* ft/s: keeps the along-track R > 0 when the vehicle stands still */
#define AN_MIN_GRAZING 1e-6         /* |g . d| / |g| below this: the beam grazes the surface */

typedef struct {
    an_primitive p;                 /* line, segment or circle (a rectangle as its four walls) */
    an_caster cast;                 /* the same surface for an_ray */
} an_surface;

typedef struct {
    int ncasters;
    an_surface casters[AN_MAX_CASTERS];
    double qv2, qp2, range_noise, angle_var, speed_noise, heading_sigma, gate, gate2;
    int inertial, tip_fallback;
    double s[4];
    double P[4][4];
    double tip_x, tip_y, correction, accepted, rejected, nis;
} an_model;

typedef struct {
    int unused;
} an_dyn;

/* x ** y of Python floats: the C library's pow, never folded into multiplications */
static double an_pow(double x, double y)
{
    volatile double yy = y;
    return pow(x, yy);
}

/* auvnav.angles.ssa: (a + 180) % 360 - 180 */
static double an_ssa(double a) { return py_mod(a + 180.0, 360.0) - 180.0; }

/* max(a, b) of Python: a unless b > a */
static double py_max(double a, double b) { return b > a ? b : a; }

static void an_add_surface(an_model *m, int kind, double a, double b, double c, double d)
{
    an_surface *s = &m->casters[m->ncasters++];
    int n = 0;
    memset(s, 0, sizeof *s);
    s->p.kind = kind;
    s->p.a = a;
    s->p.b = b;
    s->p.c = c;
    s->p.d = d;
    if (kind == AN_KIND_SEGMENT)
        an_segment_normal(&s->p);
    an_add_caster(&s->cast, &n, kind, 0, a, b, c, d);
}

/* _casters: rectangles as their four walls (Rectangle.walls), every other primitive itself */
static void an_ekf_casters(an_model *m, const an_environment *env)
{
    int i;
    m->ncasters = 0;
    for (i = 0; i < env->n; i++) {
        const an_primitive *p = &env->p[i];
        if (p->kind == AN_KIND_RECTANGLE) {
            an_add_surface(m, AN_KIND_SEGMENT, p->a, p->b, p->c, p->b);
            an_add_surface(m, AN_KIND_SEGMENT, p->c, p->b, p->c, p->d);
            an_add_surface(m, AN_KIND_SEGMENT, p->c, p->d, p->a, p->d);
            an_add_surface(m, AN_KIND_SEGMENT, p->a, p->d, p->a, p->b);
        } else {
            an_add_surface(m, p->kind, p->a, p->b, p->c, p->d);
        }
    }
}

/* ------------------------------------------------------------------ the filter */

static void an_predict(an_model *m, double dt)
{
    double *s = m->s, (*P)[4] = m->P;
    double p00 = P[0][0], p01 = P[0][1], p02 = P[0][2], p03 = P[0][3];
    double p11 = P[1][1], p12 = P[1][2], p13 = P[1][3];
    double p22 = P[2][2], p23 = P[2][3], p33 = P[3][3];
    double q = m->qv2, qpp, qpv, qvv, n00, n01, n11, n02, n03, n12, n13, n22, n23, n33;
    s[0] += dt * s[2];
    s[1] += dt * s[3];
    qpp = q * an_pow(dt, 3.0) / 3.0 + m->qp2 * dt;
    qpv = q * dt * dt / 2.0;
    qvv = q * dt;
    n00 = p00 + 2.0 * dt * p02 + dt * dt * p22 + qpp;
    n01 = p01 + dt * (p03 + p12) + dt * dt * p23;
    n11 = p11 + 2.0 * dt * p13 + dt * dt * p33 + qpp;
    n02 = p02 + dt * p22 + qpv;
    n03 = p03 + dt * p23;
    n12 = p12 + dt * p23;
    n13 = p13 + dt * p33 + qpv;
    n22 = p22 + qvv;
    n23 = p23;
    n33 = p33 + qvv;
    P[0][0] = n00; P[0][1] = n01; P[0][2] = n02; P[0][3] = n03;
    P[1][0] = n01; P[1][1] = n11; P[1][2] = n12; P[1][3] = n13;
    P[2][0] = n02; P[2][1] = n12; P[2][2] = n22; P[2][3] = n23;
    P[3][0] = n03; P[3][1] = n13; P[3][2] = n23; P[3][3] = n33;
}

/* scalar_update: z = h . s + noise of variance r, Joseph form written out; *ok 0 when gated out
 * (gate NULL: no gate). Division by a zero S raises in Python (ZeroDivisionError): refused. */
static int an_scalar_update(an_instance *inst, an_model *m, const double hv[4], double z, double r,
                            const double *gate, int *ok)
{
    double (*P)[4] = m->P, *s = m->s;
    double p00 = P[0][0], p01 = P[0][1], p02 = P[0][2], p03 = P[0][3];
    double p11 = P[1][1], p12 = P[1][2], p13 = P[1][3];
    double p22 = P[2][2], p23 = P[2][3], p33 = P[3][3];
    double h0 = hv[0], h1 = hv[1], h2 = hv[2], h3 = hv[3];
    double u0, u1, u2, u3, hu, S, nu, k0, k1, k2, k3, w0, w1, w2, w3;
    double n00, n01, n02, n03, n11, n12, n13, n22, n23, n33;
    *ok = 0;
    u0 = p00 * h0 + p01 * h1 + p02 * h2 + p03 * h3;
    u1 = p01 * h0 + p11 * h1 + p12 * h2 + p13 * h3;
    u2 = p02 * h0 + p12 * h1 + p22 * h2 + p23 * h3;
    u3 = p03 * h0 + p13 * h1 + p23 * h2 + p33 * h3;
    hu = h0 * u0 + h1 * u1 + h2 * u2 + h3 * u3;
    S = hu + r;
    nu = z - (h0 * s[0] + h1 * s[1] + h2 * s[2] + h3 * s[3]);
    if (S == 0.0)
        return an_fail(inst, "ZeroDivisionError: float division by zero (the innovation variance of a measurement is 0)");
    if (gate) {
        m->nis = nu * nu / S;
        if (!(m->nis <= *gate))
            return AN_OK;
    }
    k0 = u0 / S;
    k1 = u1 / S;
    k2 = u2 / S;
    k3 = u3 / S;
    s[0] += k0 * nu;
    s[1] += k1 * nu;
    s[2] += k2 * nu;
    s[3] += k3 * nu;
    w0 = u0 - k0 * hu;
    w1 = u1 - k1 * hu;
    w2 = u2 - k2 * hu;
    w3 = u3 - k3 * hu;
    n00 = p00 - k0 * u0 - w0 * k0 + r * k0 * k0;
    n01 = p01 - k0 * u1 - w0 * k1 + r * k0 * k1;
    n02 = p02 - k0 * u2 - w0 * k2 + r * k0 * k2;
    n03 = p03 - k0 * u3 - w0 * k3 + r * k0 * k3;
    n11 = p11 - k1 * u1 - w1 * k1 + r * k1 * k1;
    n12 = p12 - k1 * u2 - w1 * k2 + r * k1 * k2;
    n13 = p13 - k1 * u3 - w1 * k3 + r * k1 * k3;
    n22 = p22 - k2 * u2 - w2 * k2 + r * k2 * k2;
    n23 = p23 - k2 * u3 - w2 * k3 + r * k2 * k3;
    n33 = p33 - k3 * u3 - w3 * k3 + r * k3 * k3;
    P[0][0] = n00; P[0][1] = n01; P[0][2] = n02; P[0][3] = n03;
    P[1][0] = n01; P[1][1] = n11; P[1][2] = n12; P[1][3] = n13;
    P[2][0] = n02; P[2][1] = n12; P[2][2] = n22; P[2][3] = n23;
    P[3][0] = n03; P[3][1] = n13; P[3][2] = n23; P[3][3] = n33;
    *ok = 1;
    return AN_OK;
}

/* _range_update with range_jacobian: the range along the beam to a wall, linearized */
static int an_range_update(an_instance *inst, an_model *m, const an_surface *hit, double x, double y, double rng,
                           double rho, double dx, double dy, int *ok)
{
    double v, gx, gy, gd, jx, jy, jphi, sr, r, h[4];
    an_primitive_evaluate(&hit->p, x + rho * dx, y + rho * dy, &v, &gx, &gy);
    gd = gx * dx + gy * dy;
    if (fabs(gd) <= AN_MIN_GRAZING * py_hypot(gx, gy)) {    /* grazing: not differentiable here */
        m->nis = NAN;
        *ok = 0;
        return AN_OK;
    }
    jx = -gx / gd;
    jy = -gy / gd;
    jphi = -rho * (-gx * dy + gy * dx) / gd;
    sr = m->range_noise * rho;
    r = sr * sr + jphi * jphi * m->angle_var;
    h[0] = jx;
    h[1] = jy;
    h[2] = 0.0;
    h[3] = 0.0;
    return an_scalar_update(inst, m, h, rng - rho + jx * x + jy * y, r, &m->gate, ok);
}

/* _point_target_update: a return off a buoy, two measurements linear in p gated jointly */
static int an_point_target_update(an_instance *inst, an_model *m, const an_surface *c, double x, double y,
                                  double rng, double dx, double dy, int *ok)
{
    double (*P)[4] = m->P;
    double r = c->p.c, cx = c->p.a, cy = c->p.b, ex = -dy, ey = dx;
    double quarter_pi = AN_PI / 4.0, depth_var = 2.0 / 3.0 - an_pow(AN_PI, 2.0) / 16.0;
    double sr = m->range_noise * rng, r_along, r_across, z1, z2, s11, s22, s12, n1, n2, det, h[4];
    r_along = sr * sr + r * r * depth_var;
    r_across = r * r / 3.0 + rng * rng * m->angle_var;
    z1 = dx * cx + dy * cy - rng - r * quarter_pi;
    z2 = ex * cx + ey * cy;
    s11 = dx * (P[0][0] * dx + P[0][1] * dy) + dy * (P[1][0] * dx + P[1][1] * dy) + r_along;
    s22 = ex * (P[0][0] * ex + P[0][1] * ey) + ey * (P[1][0] * ex + P[1][1] * ey) + r_across;
    s12 = dx * (P[0][0] * ex + P[0][1] * ey) + dy * (P[1][0] * ex + P[1][1] * ey);
    n1 = z1 - (dx * x + dy * y);
    n2 = z2 - (ex * x + ey * y);
    det = s11 * s22 - s12 * s12;
    m->nis = det > 0 ? (n1 * n1 * s22 - 2.0 * n1 * n2 * s12 + n2 * n2 * s11) / det : INFINITY;
    *ok = 0;
    if (!(m->nis <= m->gate2))
        return AN_OK;
    h[0] = dx;
    h[1] = dy;
    h[2] = 0.0;
    h[3] = 0.0;
    if (an_scalar_update(inst, m, h, z1, r_along, NULL, ok) != AN_OK)
        return AN_FAIL;
    h[0] = ex;
    h[1] = ey;
    if (an_scalar_update(inst, m, h, z2, r_across, NULL, ok) != AN_OK)
        return AN_FAIL;
    *ok = 1;
    return AN_OK;
}

/* _tip_distance_update: the tip's signed distance to the straight surface nearest to it */
static int an_tip_distance_update(an_instance *inst, an_model *m, const an_surface *hit, double x, double y,
                                  double rng, double dx, double dy, int *ok)
{
    double v, gx, gy, g, nx, ny, dist, sr, sa, r, h[4];
    an_primitive_evaluate(&hit->p, x + rng * dx, y + rng * dy, &v, &gx, &gy);
    g = py_hypot(gx, gy);
    if (g == 0.0)       /* not reached: the nearest surface has g > 0 at the same point */
        return an_fail(inst, "ZeroDivisionError: float division by zero (a zero surface gradient at the tip)");
    nx = gx / g;
    ny = gy / g;
    dist = v / g;
    sr = m->range_noise * rng * (nx * dx + ny * dy);
    sa = rng * (-nx * dy + ny * dx);
    r = sr * sr + sa * sa * m->angle_var;
    h[0] = nx;
    h[1] = ny;
    h[2] = 0.0;
    h[3] = 0.0;
    return an_scalar_update(inst, m, h, nx * x + ny * y - dist, r, &m->gate, ok);
}

/* _nearest_to: the modeled surface nearest to (tx, ty), NULL when none is at a number < inf */
static const an_surface *an_nearest_to(const an_model *m, double tx, double ty)
{
    const an_surface *best = NULL;
    double best_d = INFINITY;
    int i;
    for (i = 0; i < m->ncasters; i++) {
        const an_surface *c = &m->casters[i];
        double d;
        if (c->p.kind == AN_KIND_CIRCLE) {
            d = fabs(py_hypot(tx - c->p.a, ty - c->p.b) - c->p.c);
        } else {
            double v, gx, gy, g;
            an_primitive_evaluate(&c->p, tx, ty, &v, &gx, &gy);
            g = py_hypot(gx, gy);
            d = g > 0.0 ? fabs(v) / g : INFINITY;
        }
        if (d < best_d) {
            best = c;
            best_d = d;
        }
    }
    return best;
}

/* ------------------------------------------------------------------ FMU hooks */

static void model_publish(const an_model *m, an_values *v)
{
    v->r[AN_R_x] = m->s[0];
    v->r[AN_R_y] = m->s[1];
    v->r[AN_R_correction] = m->correction;
    v->r[AN_R_position_sigma] = sqrt(py_max(m->P[0][0] + m->P[1][1], 0.0));
    v->r[AN_R_rejected] = m->rejected;
    an_publish_held(v, AN_R_border_x, m->tip_x);  /* the border point holds until the first return */
    an_publish_held(v, AN_R_border_y, m->tip_y);
}

static int model_setup(an_instance *inst, const an_values *v, an_model *m, an_dyn *d)
{
    static const an_slot_vars map_vars = AN_SLOT_VARS(map);
    /* the checks of EkfNavigator.__init__, in its order: 0 finite, 1 > 0, 2 >= 0 */
    static const struct { const char *name; int index, rule; } checks[11] = {
        {"x0", AN_R_x0, 0}, {"y0", AN_R_y0, 0}, {"sigma_p0", AN_R_sigma_p0, 1}, {"sigma_v0", AN_R_sigma_v0, 1},
        {"velocity_walk", AN_R_velocity_walk, 2}, {"position_walk", AN_R_position_walk, 2},
        {"range_noise", AN_R_range_noise, 1}, {"bearing_noise", AN_R_bearing_noise, 2},
        {"heading_noise", AN_R_heading_noise, 2}, {"speed_noise", AN_R_speed_noise, 2}, {"gate", AN_R_gate, 1}};
    static const char *const what[3] = {"finite", "> 0 and finite", ">= 0 and finite"};
    int i;
    double p0, v0, deg = AN_PI / 180.0;
    an_environment env;
    (void)d;
    memset(m, 0, sizeof *m);
    if (an_environment_from_values(inst, "map", v, &map_vars, &env) != AN_OK)
        return AN_FAIL;
    for (i = 0; i < 11; i++) {
        double x = v->r[checks[i].index];
        int good = isfinite(x) && (checks[i].rule == 0 || (checks[i].rule == 1 ? x > 0.0 : x >= 0.0));
        if (!good)
            return an_fail(inst, "%s must be %s, got %s", checks[i].name, what[checks[i].rule], AN_REPR(x));
    }
    if (env.n == 0)
        return an_fail(inst, "map: the modeled map has no surfaces (every map[i].kind is 0)");
    an_ekf_casters(m, &env);
    m->qv2 = an_pow(v->r[AN_R_velocity_walk], 2.0);
    m->qp2 = an_pow(v->r[AN_R_position_walk], 2.0);
    m->range_noise = v->r[AN_R_range_noise];
    m->angle_var = an_pow(v->r[AN_R_bearing_noise] * deg, 2.0) + an_pow(v->r[AN_R_heading_noise] * deg, 2.0);
    m->inertial = 0;
    m->speed_noise = v->r[AN_R_speed_noise];
    m->heading_sigma = v->r[AN_R_heading_noise] * deg;
    m->gate = v->r[AN_R_gate];
    /* the 2-dof threshold with the same tail probability as the 1-dof gate */
    m->gate2 = -2.0 * log(py_max(erfc(sqrt(m->gate / 2.0)), 1e-300));
    m->tip_fallback = v->b[AN_B_tip_fallback] != 0;
    m->s[0] = v->r[AN_R_x0];
    m->s[1] = v->r[AN_R_y0];
    m->s[2] = 0.0;
    m->s[3] = 0.0;
    p0 = an_pow(v->r[AN_R_sigma_p0], 2.0);
    v0 = an_pow(v->r[AN_R_sigma_v0], 2.0);
    memset(m->P, 0, sizeof m->P);
    m->P[0][0] = p0;
    m->P[1][1] = p0;
    m->P[2][2] = v0;
    m->P[3][3] = v0;
    m->tip_x = NAN;
    m->tip_y = NAN;
    m->correction = 0.0;
    m->accepted = 0.0;
    m->rejected = 0.0;
    m->nis = NAN;
    if (v->i[AN_I_bearing_frame] != 0 && v->i[AN_I_bearing_frame] != 1)
        return an_fail(inst, "bearing_frame must be 0 (body axes) or 1 (inertial axes), got %d", v->i[AN_I_bearing_frame]);
    if (v->i[AN_I_bearing_frame] == 1) {        /* an inertial bearing: the compass does not turn the beam */
        m->inertial = 1;
        m->angle_var = an_pow(v->r[AN_R_bearing_noise] * deg, 2.0);
    }
    return AN_OK;
}

/* EkfNavigator.update: predict, the velocimeter and compass, then the sonar range (if any) */
static int model_step(an_instance *inst, an_values *v, an_model *m, an_dyn *d, double t, double dt)
{
    double rng = v->r[AN_R_range], bearing = v->r[AN_R_bearing];
    double speed = v->r[AN_R_speed], heading = v->r[AN_R_heading];
    double deg = AN_PI / 180.0, th, c, sn, sig_along, sig_across, h[4], phi, x, y, dx, dy, rho = INFINITY;
    const an_surface *hit = NULL;
    int ok = 0, i;
    (void)d;
    (void)t;
    th = an_ssa(heading) * deg;
    c = cos(th);
    sn = sin(th);
    an_predict(m, dt);
    sig_along = py_max(m->speed_noise * fabs(speed), AN_MIN_SPEED_SIGMA);
    sig_across = py_max(fabs(speed) * m->heading_sigma, AN_MIN_SPEED_SIGMA);
    h[0] = 0.0;
    h[1] = 0.0;
    h[2] = c;
    h[3] = sn;
    if (an_scalar_update(inst, m, h, speed, sig_along * sig_along, NULL, &ok) != AN_OK)
        return AN_FAIL;
    h[2] = -sn;
    h[3] = c;
    if (an_scalar_update(inst, m, h, 0.0, sig_across * sig_across, NULL, &ok) != AN_OK)
        return AN_FAIL;
    m->correction = 0.0;
    if (!(rng > 0.0))
        return AN_OK;
    phi = an_ssa(m->inertial ? bearing : heading + bearing) * deg;
    x = m->s[0];
    y = m->s[1];
    m->tip_x = x + rng * cos(phi);
    m->tip_y = y + rng * sin(phi);
    dx = cos(phi);
    dy = sin(phi);
    for (i = 0; i < m->ncasters; i++) {         /* first_hit */
        double tt = an_ray(&m->casters[i].cast, x, y, dx, dy);
        if (tt < rho) {
            rho = tt;
            hit = &m->casters[i];
        }
    }
    if (!hit && m->tip_fallback)
        hit = an_nearest_to(m, x + rng * dx, y + rng * dy);
    ok = 0;
    if (!hit) {
        m->nis = NAN;
    } else if (hit->p.kind == AN_KIND_CIRCLE) {
        if (an_point_target_update(inst, m, hit, x, y, rng, dx, dy, &ok) != AN_OK)
            return AN_FAIL;
    } else if (rho < INFINITY) {
        if (an_range_update(inst, m, hit, x, y, rng, rho, dx, dy, &ok) != AN_OK)
            return AN_FAIL;
    } else {
        if (an_tip_distance_update(inst, m, hit, x, y, rng, dx, dy, &ok) != AN_OK)
            return AN_FAIL;
    }
    if (ok) {
        m->accepted += 1.0;
        m->correction = dt > 0 ? py_hypot(m->s[0] - x, m->s[1] - y) / dt : 0.0;
    } else {
        m->rejected += 1.0;
    }
    return AN_OK;
}

static void model_free(an_dyn *d) { (void)d; }

/* the whole state is in an_model */
static size_t model_dyn_bytes(const an_model *m, const an_dyn *d) { (void)m; (void)d; return 0; }
static void model_dyn_save(const an_model *m, const an_dyn *d, unsigned char *out) { (void)m; (void)d; (void)out; }
static int model_dyn_load(an_instance *inst, const an_model *m, an_dyn *d, const unsigned char *in, size_t n)
{
    (void)m;
    (void)d;
    (void)in;
    if (n != 0)
        return an_fail(inst, "FMU state: unexpected %lu bytes of filter data", (unsigned long)n);
    return AN_OK;
}

/* a state from a host (deserialized) must keep every count in range */
static int model_state_valid(const an_model *m)
{
    return m->ncasters >= 0 && m->ncasters <= AN_MAX_CASTERS;
}
