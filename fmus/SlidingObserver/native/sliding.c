/* SlidingObserver FMU in C: the 2-D sliding-mode observer (thesis Ch. V, Eq. 5.7-5.9, App. C.E),
 * the port of auvnav/sliding.py (map_walls, SlidingObserver2D):
 *
 *   e1 = x_hat - (X_w - s_x),  x_hat += dt (vx_hat - k1 sign(e1)),  vx_hat += dt (-k2 sign(e1))
 *
 * for a return off a wall x = X_w (the y pair the same for a wall y = Y_w); the pair no return
 * corrects dead-reckons (dead_reckoning 1: on the measured velocity component, 0: on its held
 * estimate). The wall is the first the beam from the estimate meets in the map (wall_source 0) or
 * the one with the sonar's surface code (wall_source 1). A NaN on any input holds the estimate for
 * the step (AN_HOLD_ON_NAN).
 */

#define AN_HOLD_ON_NAN 1                        /* the instance holds the state on a NaN input */
#define AN_STEP_RULE AN_STEP_REFUSE             /* one ping per step (sample_period) */
/* the border point holds its value until the first return (held("tip_x") of the Python slave):
 * its first value is what the slave declares, the start of x0, y0 */
#define AN_START_VALUES(v) ((v)->r[AN_R_border_x] = AN_START_R_x0, (v)->r[AN_R_border_y] = AN_START_R_y0)

#define AN_AXIS_X 0
#define AN_AXIS_Y 1
#define AN_WALL_INFERRED 0
#define AN_WALL_FROM_SONAR 1
#define AN_DR_HELD 0
#define AN_DR_MEASURED 1
#define AN_MAX_WALLS (AN_SLOTS * 4)

typedef struct {
    int code;           /* 10 slot + wall, as the sonar's surface code */
    int axis;
    double coordinate;  /* x of a wall x = X_w, y of a wall y = Y_w */
    an_caster caster;   /* its ray cast (a line or a segment) */
} an_wall;

typedef struct {
    int nwalls;
    an_wall walls[AN_MAX_WALLS];
    double k1, k2;
    int wall_source, dead_reckoning;
    double x, vx, y, vy;
    double tip_x, tip_y;
    double wall, e1, correction;
} an_model;

typedef struct {
    int unused;
} an_dyn;

static double an_sign(double e) { return e > 0.0 ? 1.0 : (e < 0.0 ? -1.0 : 0.0); }

/* round(x) of a float: to the nearest integer, ties to even (exact: x - floor(x) is exact) */
static double py_round(double x)
{
    double r = floor(x), diff = x - r;
    if (diff > 0.5 || (diff == 0.5 && fmod(r, 2.0) != 0.0))
        r += 1.0;
    return r;
}

static void an_add_wall(an_model *m, int code, int axis, double coordinate, int kind, double a, double b, double c,
                        double d)
{
    an_wall *w = &m->walls[m->nwalls];
    int n = 0;
    w->code = code;
    w->axis = axis;
    w->coordinate = coordinate;
    an_add_caster(&w->caster, &n, kind, code, a, b, c, d);
    m->nwalls++;
}

/* map_walls with make_primitive's checks, slot by slot in order (an empty slot is skipped
 * before any check, as map_walls does) */
static int an_map_walls(an_instance *inst, const an_values *v, an_model *m)
{
    static const an_slot_vars map_vars = AN_SLOT_VARS(map);
    static const char *const need = "the sliding-mode observer needs axis-parallel walls "
                                    "(a rectangle, a line x = c or y = c, an axis-parallel segment), got";
    int kinds[AN_SLOTS], i;
    double coef[AN_SLOTS][4];
    an_slots_read(v, &map_vars, kinds, coef);
    m->nwalls = 0;
    for (i = 0; i < AN_SLOTS; i++) {
        int kind = kinds[i], slot = i + 1, base = 10 * slot;
        double a = coef[i][0], b = coef[i][1], c = coef[i][2], d = coef[i][3];
        if (kind == AN_KIND_EMPTY)
            continue;
        if (!(isfinite(a) && isfinite(b) && isfinite(c) && isfinite(d)))
            return an_fail(inst, "map[%d]: a, b, c, d must be finite, got (%s, %s, %s, %s)", slot, AN_REPR(a),
                           AN_REPR(b), AN_REPR(c), AN_REPR(d));
        switch (kind) {
        case AN_KIND_LINE:
            if (a == 0.0 && b == 0.0)
                return an_fail(inst, "map[%d].a and map[%d].b are both 0: not a line", slot, slot);
            if (b == 0.0)
                an_add_wall(m, base, AN_AXIS_X, -c / a, AN_KIND_LINE, a, b, c, d);
            else if (a == 0.0)
                an_add_wall(m, base, AN_AXIS_Y, -c / b, AN_KIND_LINE, a, b, c, d);
            else
                return an_fail(inst, "map[%d]: %s Line(a=%s, b=%s, c=%s)", slot, need, AN_REPR(a), AN_REPR(b),
                               AN_REPR(c));
            break;
        case AN_KIND_SEGMENT:
            if (a == c && b == d)
                return an_fail(inst, "map[%d]: segment endpoints coincide", slot);
            if (a == c)
                an_add_wall(m, base, AN_AXIS_X, a, AN_KIND_SEGMENT, a, b, c, d);
            else if (b == d)
                an_add_wall(m, base, AN_AXIS_Y, b, AN_KIND_SEGMENT, a, b, c, d);
            else
                return an_fail(inst, "map[%d]: %s Segment(x1=%s, y1=%s, x2=%s, y2=%s)", slot, need, AN_REPR(a),
                               AN_REPR(b), AN_REPR(c), AN_REPR(d));
            break;
        case AN_KIND_CIRCLE:
            if (!(c > 0.0))
                return an_fail(inst, "map[%d].c (radius) must be > 0, got %s", slot, AN_REPR(c));
            return an_fail(inst, "map[%d]: %s Circle(cx=%s, cy=%s, r=%s)", slot, need, AN_REPR(a), AN_REPR(b),
                           AN_REPR(c));
        case AN_KIND_RECTANGLE:
            if (!(c > a && d > b))
                return an_fail(inst, "map[%d]: rectangle needs c > a and d > b, got a=%s b=%s c=%s d=%s", slot,
                               AN_REPR(a), AN_REPR(b), AN_REPR(c), AN_REPR(d));
            /* Rectangle.walls() with RECTANGLE_WALL_CODES: bottom 4, right 1, top 2, left 3 */
            an_add_wall(m, base + 4, AN_AXIS_Y, b, AN_KIND_SEGMENT, a, b, c, b);
            an_add_wall(m, base + 1, AN_AXIS_X, c, AN_KIND_SEGMENT, c, b, c, d);
            an_add_wall(m, base + 2, AN_AXIS_Y, d, AN_KIND_SEGMENT, c, d, a, d);
            an_add_wall(m, base + 3, AN_AXIS_X, a, AN_KIND_SEGMENT, a, d, a, b);
            break;
        default:
            return an_fail(inst, "map[%d].kind must be 0 (empty), 1 (line), 2 (segment), 3 (circle) or 4 (rectangle), "
                           "got %d", slot, kind);
        }
    }
    if (m->nwalls == 0)
        return an_fail(inst, "map: no wall in the map (the sliding-mode observer needs at least one)");
    return AN_OK;
}

/* ------------------------------------------------------------------ FMU hooks */

static void model_publish(const an_model *m, an_values *v)
{
    v->r[AN_R_x] = m->x;
    v->r[AN_R_y] = m->y;
    v->r[AN_R_vx] = m->vx;
    v->r[AN_R_vy] = m->vy;
    v->r[AN_R_correction] = m->correction;
    v->r[AN_R_e1] = m->e1;
    v->r[AN_R_wall] = m->wall;
    an_publish_held(v, AN_R_border_x, m->tip_x);  /* the border point holds until the first return */
    an_publish_held(v, AN_R_border_y, m->tip_y);
}

static int model_setup(an_instance *inst, const an_values *v, an_model *m, an_dyn *d)
{
    static const char *const gain_names[2] = {"k1", "k2"};
    static const char *const start_names[4] = {"x0", "y0", "vx0", "vy0"};
    double gains[2], starts[4];
    int i;
    (void)d;
    memset(m, 0, sizeof *m);
    if (an_map_walls(inst, v, m) != AN_OK)
        return AN_FAIL;
    gains[0] = v->r[AN_R_k1];
    gains[1] = v->r[AN_R_k2];
    for (i = 0; i < 2; i++)
        if (!(isfinite(gains[i]) && gains[i] >= 0.0))
            return an_fail(inst, "%s must be >= 0, got %s", gain_names[i], AN_REPR(gains[i]));
    m->wall_source = v->i[AN_I_wall_source];
    if (m->wall_source != AN_WALL_INFERRED && m->wall_source != AN_WALL_FROM_SONAR)
        return an_fail(inst, "wall_source must be 0 (inferred from the estimate) or 1 (the sonar's surface code), "
                       "got %d", m->wall_source);
    m->dead_reckoning = v->i[AN_I_dead_reckoning];
    if (m->dead_reckoning != AN_DR_HELD && m->dead_reckoning != AN_DR_MEASURED)
        return an_fail(inst, "dead_reckoning must be 0 (held velocity estimate, App. C.E) or 1 (measured velocity), "
                       "got %d", m->dead_reckoning);
    starts[0] = v->r[AN_R_x0];
    starts[1] = v->r[AN_R_y0];
    starts[2] = v->r[AN_R_vx0];
    starts[3] = v->r[AN_R_vy0];
    for (i = 0; i < 4; i++)
        if (!isfinite(starts[i]))
            return an_fail(inst, "%s must be finite, got %s", start_names[i], AN_REPR(starts[i]));
    m->k1 = gains[0];
    m->k2 = gains[1];
    m->x = starts[0];
    m->vx = starts[2];
    m->y = starts[1];
    m->vy = starts[3];
    m->tip_x = NAN;
    m->tip_y = NAN;
    m->wall = 0.0;
    m->e1 = 0.0;
    m->correction = 0.0;
    return AN_OK;
}

static void an_coast_x(an_model *m, double vm, double dt)
{
    if (m->dead_reckoning == AN_DR_MEASURED)
        m->vx = vm;
    m->x += dt * m->vx;
}

static void an_coast_y(an_model *m, double vm, double dt)
{
    if (m->dead_reckoning == AN_DR_MEASURED)
        m->vy = vm;
    m->y += dt * m->vy;
}

/* SlidingObserver2D.update */
static int model_step(an_instance *inst, an_values *v, an_model *m, an_dyn *d, double t, double dt)
{
    double rng = v->r[AN_R_range], bearing = v->r[AN_R_bearing];
    double speed = v->r[AN_R_speed], heading = v->r[AN_R_heading], surface = v->r[AN_R_surface];
    double h, vmx, vmy, sx = 0.0, sy = 0.0, s;
    const an_wall *wall = NULL;
    int i;
    (void)d;
    (void)t;
    h = py_radians(heading);
    if (isinf(h))                               /* math.cos raises on an infinite angle */
        return an_fail(inst, "ValueError: math domain error (heading %s deg)", AN_REPR(heading));
    vmx = speed * cos(h);
    vmy = speed * sin(h);
    if (rng > 0.0) {
        double b = h + py_radians(bearing), dx, dy;
        if (isinf(b))
            return an_fail(inst, "ValueError: math domain error (bearing %s deg)", AN_REPR(bearing));
        dx = cos(b);
        dy = sin(b);
        sx = rng * dx;
        sy = rng * dy;
        m->tip_x = m->x + sx;
        m->tip_y = m->y + sy;
        if (m->wall_source == AN_WALL_FROM_SONAR) {
            double code = py_round(surface);    /* self._by_code.get(int(round(surface))) */
            for (i = 0; i < m->nwalls; i++)
                if ((double)m->walls[i].code == code)
                    wall = &m->walls[i];
        } else {                                /* identify: the first wall along the beam */
            double best = INFINITY;
            for (i = 0; i < m->nwalls; i++) {
                double tt = an_ray(&m->walls[i].caster, m->x, m->y, dx, dy);
                if (tt < best) {
                    best = tt;
                    wall = &m->walls[i];
                }
            }
        }
    }
    if (wall && wall->axis == AN_AXIS_X) {
        m->e1 = m->x - (wall->coordinate - sx);
        s = an_sign(m->e1);
        m->x += dt * (m->vx - m->k1 * s);
        m->vx += dt * (-m->k2 * s);
        an_coast_y(m, vmy, dt);
        m->correction = m->k1 * fabs(s);
    } else if (wall) {
        m->e1 = m->y - (wall->coordinate - sy);
        s = an_sign(m->e1);
        m->y += dt * (m->vy - m->k1 * s);
        m->vy += dt * (-m->k2 * s);
        an_coast_x(m, vmx, dt);
        m->correction = m->k1 * fabs(s);
    } else {
        an_coast_x(m, vmx, dt);
        an_coast_y(m, vmy, dt);
        m->correction = 0.0;
    }
    m->wall = wall ? (double)wall->code : 0.0;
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
        return an_fail(inst, "FMU state: unexpected %lu bytes of observer data", (unsigned long)n);
    return AN_OK;
}

/* a state from a host (deserialized) must keep every count in range */
static int model_state_valid(const an_model *m)
{
    return m->nwalls >= 0 && m->nwalls <= AN_MAX_WALLS;
}
