/* Guidance FMU in C: path, line-of-sight following, sliding-mode heading autopilot, speed loop and
 * safe-heading obstacle avoidance (thesis Ch. VI.C), the port of auvnav/guidance.py (Guidance,
 * build_path, path_radius), auvnav/path.py (Leg, Turn, Path, polyline, lawnmower, turning_radius),
 * auvnav/los.py (LineOfSight), auvnav/autopilot.py (SlidingModeHeading, SpeedLoop),
 * auvnav/avoidance.py (SafeHeadingAvoidance, PlannedPath), auvnav/clearance.py and
 * auvnav/mission.py (check_mission), operation for operation.
 *
 * A NaN on any input holds the command for the step (the rate observer still advances) with the
 * Python FMU's warning ("command held"); the hold of the avoidance (no safe heading) is logged
 * when it starts (Warning) and when it ends (logAll), as the Python slave's _note_hold.
 * The path and its clearance table follow from the parameters: they are rebuilt from them (not
 * part of the FMU state), as the Navigator's table.
 */

#define AN_STEP_RULE AN_STEP_REFUSE             /* one command per period: the rate observer assumes it */

#define AN_WAYPOINTS 8
#define AN_LEARNED 8
#define AN_MIN_LENGTH 1e-9
#define AN_PATH_SPACING 0.1
#define AN_GRID_STEP 3.0
#define AN_GRID_N 59                            /* int(round(180 / GRID_STEP)) - 1 */
#define AN_GRID (2 * AN_GRID_N + 1)
#define AN_REFINE 6
#define AN_SIDE_HOLD 90.0
#define AN_KEEP_MARGIN 0.2
#define AN_HEAD_ON_DEG 11.5
#define AN_EPS 1e-9
#define AN_ON_PATH_HEADING 45.0                 /* ON_PATH_HEADING of auvnav/guidance.py */
#define AN_MAX_POINTS 20000000.0                /* the most path points (0.1 ft apart) the native twin plans */
#define AN_NSURF (AN_SLOTS * 4)
#define AN_NPARAM_R AN_R_x                      /* the Real parameters come first */

/* the offsets below assume the description's order of the slots */
typedef char an_check_wp[(AN_R_wp_8__y == AN_R_wp_1__x + 15) ? 1 : -1];
typedef char an_check_map[(AN_R_map_8__d == AN_R_map_1__a + 31 && AN_I_map_8__kind == AN_I_map_1__kind + 7) ? 1 : -1];
typedef char an_check_learned[(AN_R_learned_8__d == AN_R_learned_1__kind + 39) ? 1 : -1];
typedef char an_check_params[(AN_R_sample_period < AN_R_x && AN_R_safety_distance < AN_R_x) ? 1 : -1];

static const double AN_RAD2DEG = 180.0 / 3.14159265358979323846;
static double py_degrees(double x) { return x * AN_RAD2DEG; }
static double an_ssa(double a) { return py_mod(a + 180.0, 360.0) - 180.0; }
/* Python's max(a, b) / min(a, b): the first unless the second is larger / smaller */
static double an_max2(double a, double b) { return b > a ? b : a; }
static double an_min2(double a, double b) { return b < a ? b : a; }

/* logging with OK status, category logAll (the slave's info()); defined in instance.c */
static void an_log(an_instance *inst, int status, const char *category, const char *message);

/* ------------------------------------------------------------------ the path (auvnav/path.py) */

typedef struct {
    int leg;
    double x1, y1, x2, y2, ux, uy, heading;     /* Leg */
    double cx, cy, radius, start, sweep;        /* Turn */
    int dir;
    double length;
} an_elem;

/* a surface of auvnav/clearance.py: a line, segment or circle, and its label */
typedef struct {
    int kind;
    double a, b, c, d, nx, ny;                  /* segment: its normal (Segment.normal) */
    int label;                                  /* 10 primitive + wall (1..4), or 1000 + learned slot */
} an_surf;

/* what the parameters give (rebuilt from them, never part of the FMU state) */
typedef struct {
    double key_r[AN_NPARAM_R];
    int key_i[AN_NINT], key_b[AN_NBOOL];
    int valid;                                  /* built, checked and tabled for its key */
    long nel, npts, k_h;
    an_elem *el;
    double *offsets;
    double *px, *py, *ahead;                    /* the clearance table (PlannedPath), npts 0 without */
} an_plan;

typedef struct {
    an_plan *plan;
} an_dyn;

typedef struct {
    double key_r[AN_NPARAM_R];                  /* the parameters of the plan */
    int key_i[AN_NINT], key_b[AN_NBOOL];
    /* path */
    double path_length;
    int closed;
    /* los */
    double lookahead, cruise;
    long element, laps;
    int complete;
    double los_heading, los_rate, los_cross, los_along;
    /* autopilot */
    double a2, b2, lam, eta, phi, limit, rate, sigma, coef_e, coef_g, coef_h;
    int has_h;
    /* the turns entered along the rate response (TurnEntry, ramp_turns) */
    int ramp;
    double entry_dist, entry_rate, entry_ahead, entry_turn;
    /* speed loop */
    double a1, b1, kp, ki, rpm_max, integral;
    int saturated;
    /* avoidance */
    double ds, keep, sin_avoid, radius, lag, reach, horizon, entry;
    int has_plan;
    int ncharted, nlearned;
    an_surf charted[AN_NSURF], learned[AN_LEARNED];
    int key_n;
    double key[AN_LEARNED][5];
    int has_key;
    double distance, weight;
    int side, holding, held, side_of, acting, nearest;
    /* guidance */
    double rudder, rpm, heading_command;
    /* the outputs of the latest _diagnostics (rate_estimate also after a hold) */
    double o_cross, o_element, o_on_leg, o_progress, o_distance, o_weight, o_rate, o_complete, o_holding;
    long nel;
    int held_since;                             /* 0 not holding, 1 since initialization, 2 since held_t */
    double held_t;
    unsigned long nan_warnings;
} an_model;

static const char *const AN_WALL_NAMES[4] = {"bottom (y = y1)", "right (x = x2)", "top (y = y2)", "left (x = x1)"};

static void an_label(int label, char *buf, size_t n)
{
    if (label == 0)
        snprintf(buf, n, "%s", "");
    else if (label >= 1000)
        snprintf(buf, n, "learned[%d]", label - 1000);
    else if (label % 10)
        snprintf(buf, n, "map[%d] %s", label / 10, AN_WALL_NAMES[label % 10 - 1]);
    else
        snprintf(buf, n, "map[%d]", label / 10);
}

static void an_leg(an_elem *e, double x1, double y1, double x2, double y2)
{
    memset(e, 0, sizeof *e);
    e->leg = 1;
    e->x1 = x1;
    e->y1 = y1;
    e->x2 = x2;
    e->y2 = y2;
    e->length = py_hypot(x2 - x1, y2 - y1);
    e->ux = (x2 - x1) / e->length;
    e->uy = (y2 - y1) / e->length;
    e->heading = py_degrees(py_atan2(y2 - y1, x2 - x1));
}

static void an_turn(an_elem *e, double cx, double cy, double radius, double start, double sweep)
{
    memset(e, 0, sizeof *e);
    e->cx = cx;
    e->cy = cy;
    e->radius = radius;
    e->start = start;
    e->sweep = sweep;
    e->dir = sweep > 0 ? 1 : -1;
    e->length = radius * py_radians(fabs(sweep));
}

/* locate: along, cross, tangent heading, turn direction */
static void an_locate(const an_elem *e, double x, double y, double *along, double *cross, double *tangent, int *turn)
{
    if (e->leg) {
        double dx = x - e->x1, dy = y - e->y1;
        *along = dx * e->ux + dy * e->uy;
        *cross = e->ux * dy - e->uy * dx;
        *tangent = e->heading;
        *turn = 0;
    } else {
        double d = (double)e->dir;
        double angle = py_degrees(py_atan2(y - e->cy, x - e->cx));
        double swept = an_ssa(angle - e->start) * d;
        double rho = py_hypot(x - e->cx, y - e->cy);
        *along = e->radius * py_radians(swept);
        *tangent = e->start + d * swept + d * 90.0;
        *cross = d * (e->radius - rho);
        *turn = e->dir;
    }
}

static int an_point(an_instance *inst, const an_elem *e, double s, double *x, double *y)
{
    if (e->leg) {
        *x = e->x1 + s * e->ux;
        *y = e->y1 + s * e->uy;
    } else {
        double a = py_radians(e->start + (double)e->dir * py_degrees(s / e->radius));
        if (isinf(a))
            return an_fail(inst, "ValueError: math domain error (a turn's point at %s deg)", AN_REPR(a));
        *x = e->cx + e->radius * cos(a);
        *y = e->cy + e->radius * sin(a);
    }
    return AN_OK;
}

static int an_end(an_instance *inst, const an_elem *e, double *x, double *y)
{
    if (e->leg) {
        *x = e->x2;
        *y = e->y2;
        return AN_OK;
    }
    return an_point(inst, e, e->length, x, y);
}

/* Path.ahead: the heading change [deg] over dist ft of path ahead of along ft into element k, and the
 * element where it ends (-1 past the end of an open path) */
static double an_path_ahead(const an_plan *p, int closed, long k, double along, double dist, long *out)
{
    long i, n = p->nel;
    double turned = 0.0, left = dist, pos = along;
    for (i = 0; i < n + 1; i++) {
        const an_elem *e = &p->el[k];
        double avail = e->length - pos;
        if (!e->leg)
            turned += (double)e->dir * py_degrees(an_min2(avail, left) / e->radius);
        if (left < avail) {
            *out = k;
            return turned;
        }
        left -= avail;
        pos = 0.0;
        k++;
        if (k == n) {
            if (!closed) {
                *out = -1;
                return turned;
            }
            k = 0;
        }
    }
    *out = k;
    return turned;
}

static const char *an_pt(char *buf, size_t n, double x, double y)
{
    char a[40], b[40];
    snprintf(buf, n, "(%s, %s)", an_repr(a, sizeof a, x), an_repr(b, sizeof b, y));
    return buf;
}

/* polyline: the path through the corner points, every corner rounded by a turn of radius */
static int an_polyline(an_instance *inst, const double *px, const double *py, long n, double radius, int closed,
                       an_plan *p)
{
    long i, nel = 0;
    double *cut = NULL;
    an_elem *turns = NULL, *el = NULL;
    int *has_turn = NULL, rc = AN_OK;
    char buf[100];
    if (n < 2)
        return an_fail(inst, "a path needs at least 2 points, got %ld", n);
    if (!(isfinite(radius) && radius > 0.0))
        return an_fail(inst, "turning radius must be > 0, got %s", AN_REPR(radius));
    for (i = 0; i < n - 1 + closed; i++) {
        long j = (i + 1) % n;
        if (py_hypot(px[j] - px[i], py[j] - py[i]) < AN_MIN_LENGTH)
            return an_fail(inst, "path points %ld and %ld coincide at %s", i + 1, j + 1,
                           an_pt(buf, sizeof buf, px[i], py[i]));
    }
    cut = (double *)calloc((size_t)n, sizeof *cut);
    turns = (an_elem *)calloc((size_t)n, sizeof *turns);
    has_turn = (int *)calloc((size_t)n, sizeof *has_turn);
    el = (an_elem *)calloc((size_t)(2 * n + 1), sizeof *el);
    if (!cut || !turns || !has_turn || !el) {
        rc = an_fail(inst, "cannot allocate a path of %ld points", n);
        goto done;
    }
    for (i = closed ? 0 : 1; i < (closed ? n : n - 1); i++) {
        long i0 = (i - 1 + n) % n, i2 = (i + 1) % n;
        double h_in = py_atan2(py[i] - py[i0], px[i] - px[i0]);
        double h_out = py_atan2(py[i2] - py[i], px[i2] - px[i]);
        double delta = an_ssa(py_degrees(h_out - h_in)), t, tx, ty, cx, cy, d;
        if (fabs(delta) < 1e-9)
            continue;
        if (fabs(fabs(delta) - 180.0) < 1e-6) {
            rc = an_fail(inst, "path point %ld %s: the path turns back on itself (180 deg)", i + 1,
                         an_pt(buf, sizeof buf, px[i], py[i]));
            goto done;
        }
        t = radius * tan(py_radians(fabs(delta)) / 2.0);
        d = delta > 0 ? 1.0 : -1.0;
        tx = px[i] - t * cos(h_in);
        ty = py[i] - t * sin(h_in);
        cx = tx - d * radius * sin(h_in);
        cy = ty + d * radius * cos(h_in);
        an_turn(&turns[i], cx, cy, radius, py_degrees(py_atan2(ty - cy, tx - cx)), delta);
        has_turn[i] = 1;
        cut[i] = t;
    }
    for (i = 0; i < (closed ? n : n - 1); i++) {
        long j = (i + 1) % n;
        double ax = px[i], ay = py[i], bx = px[j], by = py[j];
        double length = py_hypot(bx - ax, by - ay), s0 = cut[i], s1 = length - cut[j], ux, uy;
        if (s1 < s0 - 1e-9 * an_max2(1.0, length)) {
            rc = an_fail(inst, "path leg %ld-%ld (%.3g ft) is too short for turns of radius %.3g ft at both ends "
                         "(needs %.3g ft)", i + 1, j + 1, length, radius, cut[i] + cut[j]);
            goto done;
        }
        ux = (bx - ax) / length;
        uy = (by - ay) / length;
        if (s1 - s0 > AN_MIN_LENGTH)
            an_leg(&el[nel++], ax + s0 * ux, ay + s0 * uy, ax + s1 * ux, ay + s1 * uy);
        if (has_turn[j] && (closed || j < n - 1))
            el[nel++] = turns[j];
    }
    if (nel == 0) {
        rc = an_fail(inst, "a path needs at least one element");
        goto done;
    }
    p->el = el;
    p->nel = nel;
    el = NULL;
done:
    free(cut);
    free(turns);
    free(has_turn);
    free(el);
    return rc;
}

static int an_lawnmower(an_instance *inst, double x0, double y0, double heading, double length, double spacing,
                        int legs, double radius, int closed, an_plan *p)
{
    static const char *const names[3] = {"x0", "y0", "heading"};
    double values[3], h, ux, uy, nx, ny, *px, *py;
    long k, n;
    int i, rc;
    values[0] = x0;
    values[1] = y0;
    values[2] = heading;
    for (i = 0; i < 3; i++)
        if (!isfinite(values[i]))
            return an_fail(inst, "survey %s must be finite, got %s", names[i], AN_REPR(values[i]));
    if (!(isfinite(length) && length > 0.0))
        return an_fail(inst, "survey leg length must be > 0, got %s", AN_REPR(length));
    if (legs < 1)
        return an_fail(inst, "survey legs must be a whole number >= 1, got %d", legs);
    if (legs > 1 && !(isfinite(spacing) && spacing > 0.0))
        return an_fail(inst, "survey spacing must be > 0, got %s", AN_REPR(spacing));
    if (legs > 1 && spacing < 2.0 * radius - 1e-12)
        return an_fail(inst, "survey spacing %g ft is less than twice the turning radius %.3f ft: the vehicle cannot "
                       "turn from one leg to the next", spacing, radius);
    if (closed && legs % 2)
        return an_fail(inst, "a repeating survey needs an even number of legs (the return leg runs along the start "
                       "side), got %d", legs);
    if (closed && legs < 2)
        return an_fail(inst, "a repeating survey needs at least 2 legs");
    if ((double)legs * 2.0 > AN_MAX_POINTS / 10.0)
        return an_fail(inst, "survey_legs %d: more legs than the native Guidance plans (at most %.0f)", legs,
                       AN_MAX_POINTS / 20.0);
    h = py_radians(heading);
    ux = cos(h);
    uy = sin(h);
    nx = -uy;
    ny = ux;
    n = 2L * legs;
    px = (double *)malloc((size_t)n * sizeof *px);
    py = (double *)malloc((size_t)n * sizeof *py);
    if (!px || !py) {
        free(px);
        free(py);
        return an_fail(inst, "cannot allocate a survey of %d legs", legs);
    }
    for (k = 0; k < legs; k++) {
        double bx = x0 + (double)k * spacing * nx, by = y0 + (double)k * spacing * ny;
        double ex = bx + length * ux, ey = by + length * uy;
        int even = k % 2 == 0;
        px[2 * k] = even ? bx : ex;
        py[2 * k] = even ? by : ey;
        px[2 * k + 1] = even ? ex : bx;
        py[2 * k + 1] = even ? ey : by;
    }
    if (closed) {
        double back = spacing / 2.0;
        if (back < radius - 1e-12) {
            free(px);
            free(py);
            return an_fail(inst, "survey spacing / 2 = %g ft, the return leg's offset, is less than the turning "
                           "radius %.3f ft", back, radius);
        }
        px[n - 1] = px[n - 1] - back * ux;
        py[n - 1] = py[n - 1] - back * uy;
        px[0] = px[0] - back * ux;
        py[0] = py[0] - back * uy;
    }
    rc = an_polyline(inst, px, py, n, radius, closed, p);
    free(px);
    free(py);
    return rc;
}

/* turning_radius */
static int an_turning_radius(an_instance *inst, double speed, double a2, double b2, double rudder, double *out)
{
    double rate = py_radians(fabs(b2 * rudder / a2));
    if (!(rate > 0.0))
        return an_fail(inst, "a turn needs a rudder angle and b2 != 0, got rudder %s deg, b2 %s", AN_REPR(rudder),
                       AN_REPR(b2));
    *out = fabs(speed) / rate;
    return AN_OK;
}

/* path_radius: the checks, then the radius the path is planned with */
static int an_path_radius(an_instance *inst, const an_values *v, double *out)
{
    double speed = v->r[AN_R_cruise_speed], turn = v->r[AN_R_turn_rudder], limit = v->r[AN_R_rudder_limit];
    double a2 = v->r[AN_R_a2];
    if (!(isfinite(speed) && speed > 0.0))
        return an_fail(inst, "cruise_speed must be > 0, got %s", AN_REPR(speed));
    if (!(isfinite(limit) && limit > 0.0))
        return an_fail(inst, "rudder_limit must be > 0, got %s", AN_REPR(limit));
    if (!(0.0 < turn && turn <= limit))
        return an_fail(inst, "turn_rudder must be in (0, rudder_limit = %g] deg, got %s", limit, AN_REPR(turn));
    if (!(isfinite(a2) && a2 > 0.0))
        return an_fail(inst, "a2 must be > 0, got %s", AN_REPR(a2));
    return an_turning_radius(inst, speed, a2, v->r[AN_R_b2], turn, out);
}

/* build_path */
static int an_build_path(an_instance *inst, const an_values *v, an_plan *p)
{
    double radius, px[AN_WAYPOINTS], py[AN_WAYPOINTS];
    int closed = v->b[AN_B_repeat] != 0, kind = v->i[AN_I_path], n, i;
    char a[40], b[40];
    if (an_path_radius(inst, v, &radius) != AN_OK)
        return AN_FAIL;
    if (kind == 1)
        return an_lawnmower(inst, v->r[AN_R_survey_x0], v->r[AN_R_survey_y0], v->r[AN_R_survey_heading],
                            v->r[AN_R_survey_length], v->r[AN_R_survey_spacing], v->i[AN_I_survey_legs], radius,
                            closed, p);
    if (kind == 0) {
        n = v->i[AN_I_waypoints];
        if (!(2 <= n && n <= AN_WAYPOINTS))
            return an_fail(inst, "waypoints must be a whole number in 2..%d, got %d", AN_WAYPOINTS, n);
        for (i = 0; i < n; i++) {
            px[i] = v->r[AN_R_wp_1__x + 2 * i];
            py[i] = v->r[AN_R_wp_1__x + 2 * i + 1];
            if (!(isfinite(px[i]) && isfinite(py[i])))
                return an_fail(inst, "wp[%d].x, wp[%d].y must be finite, got (%s, %s)", i + 1, i + 1,
                               an_repr(a, sizeof a, px[i]), an_repr(b, sizeof b, py[i]));
        }
        return an_polyline(inst, px, py, n, radius, closed, p);
    }
    return an_fail(inst, "path must be 0 (waypoints) or 1 (lawnmower survey), got %d", kind);
}

/* ------------------------------------------------------------------ distances (auvnav/clearance.py) */

static void an_surf_normal(an_surf *s)
{
    double length = py_hypot(s->c - s->a, s->d - s->b);
    s->nx = -(s->d - s->b) / length;
    s->ny = (s->c - s->a) / length;
}

static void an_distance(const an_surf *p, double x, double y, double *d, double *nx, double *ny)
{
    if (p->kind == AN_KIND_LINE) {
        double g = py_hypot(p->a, p->b), s = (p->a * x + p->b * y + p->c) / g, sign = s >= 0.0 ? 1.0 : -1.0;
        *d = fabs(s);
        *nx = sign * p->a / g;
        *ny = sign * p->b / g;
    } else if (p->kind == AN_KIND_SEGMENT) {
        double ex = p->c - p->a, ey = p->d - p->b, t, dx, dy, dd;
        t = ((x - p->a) * ex + (y - p->b) * ey) / (ex * ex + ey * ey);
        t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
        dx = x - (p->a + t * ex);
        dy = y - (p->b + t * ey);
        dd = py_hypot(dx, dy);
        if (dd > 0.0) {
            *d = dd;
            *nx = dx / dd;
            *ny = dy / dd;
        } else {
            *d = 0.0;
            *nx = p->nx;
            *ny = p->ny;
        }
    } else {
        double ux = x - p->a, uy = y - p->b, rho = py_hypot(ux, uy), sign;
        if (rho == 0.0) {
            *d = p->c;
            *nx = 1.0;
            *ny = 0.0;
            return;
        }
        sign = rho >= p->c ? 1.0 : -1.0;
        *d = fabs(rho - p->c);
        *nx = sign * ux / rho;
        *ny = sign * uy / rho;
    }
}

/* nearest(items, x, y)[0] */
static double an_nearest(const an_surf *s, int n, double x, double y)
{
    double best = INFINITY, d, nx, ny;
    int i;
    for (i = 0; i < n; i++) {
        an_distance(&s[i], x, y, &d, &nx, &ny);
        if (d < best)
            best = d;
    }
    return best;
}

static int an_inside(const an_primitive *p, double x, double y)
{
    if (p->kind == AN_KIND_CIRCLE)
        return py_hypot(x - p->a, y - p->b) <= p->c;
    if (p->kind == AN_KIND_RECTANGLE)
        return !(p->a < x && x < p->c && p->b < y && y < p->d);
    return 0;
}

static double an_side(double ax, double ay, double bx, double by, double cx, double cy)
{
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

static int an_crosses(const an_primitive *p, double x1, double y1, double x2, double y2)
{
    if (p->kind == AN_KIND_LINE) {
        double s1 = p->a * x1 + p->b * y1 + p->c, s2 = p->a * x2 + p->b * y2 + p->c;
        return (s1 > 0.0) != (s2 > 0.0) || s1 == 0.0 || s2 == 0.0;
    }
    if (p->kind == AN_KIND_SEGMENT) {
        double d1 = an_side(p->a, p->b, p->c, p->d, x1, y1), d2 = an_side(p->a, p->b, p->c, p->d, x2, y2);
        double d3 = an_side(x1, y1, x2, y2, p->a, p->b), d4 = an_side(x1, y1, x2, y2, p->c, p->d);
        return (d1 > 0.0) != (d2 > 0.0) && (d3 > 0.0) != (d4 > 0.0);
    }
    return 0;
}

/* ------------------------------------------------------------------ the mission (auvnav/mission.py) */

static const char *an_num(char *buf, size_t n, double v)
{
    snprintf(buf, n, "%g", v);
    return buf;
}

/* collision.describe_line */
static void an_describe_line(char *out, size_t n, double a, double b, double c)
{
    char k1[40], k2[40], k3[40], ta[60], tb[60];
    if (b == 0.0) {
        snprintf(out, n, "x = %s", an_num(k1, sizeof k1, -c / a));
        return;
    }
    if (a == 0.0) {
        snprintf(out, n, "y = %s", an_num(k1, sizeof k1, -c / b));
        return;
    }
    if (fabs(a) == 1.0)
        snprintf(ta, sizeof ta, "x");
    else
        snprintf(ta, sizeof ta, "%s x", an_num(k1, sizeof k1, fabs(a)));
    if (fabs(b) == 1.0)
        snprintf(tb, sizeof tb, "y");
    else
        snprintf(tb, sizeof tb, "%s y", an_num(k2, sizeof k2, fabs(b)));
    snprintf(out, n, "%s%s%s%s = %s", a < 0 ? "-" : "", ta, b < 0 ? " - " : " + ", tb, an_num(k3, sizeof k3, -c));
}

static void an_where(char *out, size_t n, const an_primitive *p)
{
    if (p->kind == AN_KIND_RECTANGLE) {
        snprintf(out, n, "the pool (%g..%g x %g..%g ft)", p->a, p->c, p->b, p->d);
    } else if (p->kind == AN_KIND_CIRCLE) {
        snprintf(out, n, "the circle at (%g, %g) ft, r = %g ft", p->a, p->b, p->c);
    } else if (p->kind == AN_KIND_LINE) {
        char line[200];
        an_describe_line(line, sizeof line, p->a, p->b, p->c);
        snprintf(out, n, "the wall %s", line);
    } else {
        snprintf(out, n, "the wall (%g, %g)-(%g, %g) ft", p->a, p->b, p->c, p->d);
    }
}

/* _samples(path, 0.1), PlannedPath's points too */
static int an_samples(an_instance *inst, an_plan *p)
{
    long i, k, n = 0, m;
    double total = 1.0;
    for (i = 0; i < p->nel; i++) {
        double q = ceil(p->el[i].length / AN_PATH_SPACING);
        if (isnan(q))
            return an_fail(inst, "ValueError: cannot convert float NaN to integer (path element %ld of length %s)",
                           i, AN_REPR(p->el[i].length));
        if (isinf(q))
            return an_fail(inst, "OverflowError: cannot convert float infinity to integer (path element %ld of "
                           "length %s)", i, AN_REPR(p->el[i].length));
        total += q > 1.0 ? q : 1.0;
        if (total > AN_MAX_POINTS)
            return an_fail(inst, "the planned path is too long for the native Guidance: more than %.0f points "
                           "%g ft apart", AN_MAX_POINTS, AN_PATH_SPACING);
    }
    n = (long)total;
    p->px = (double *)malloc((size_t)n * sizeof(double));
    p->py = (double *)malloc((size_t)n * sizeof(double));
    if (!p->px || !p->py)
        return an_fail(inst, "cannot allocate the %ld points of the planned path", n);
    m = 0;
    for (i = 0; i < p->nel; i++) {
        const an_elem *e = &p->el[i];
        double q = ceil(e->length / AN_PATH_SPACING);
        long cnt = q > 1.0 ? (long)q : 1;
        for (k = 0; k < cnt; k++) {
            if (an_point(inst, e, e->length * (double)k / (double)cnt, &p->px[m], &p->py[m]) != AN_OK)
                return AN_FAIL;
            m++;
        }
    }
    if (an_end(inst, &p->el[p->nel - 1], &p->px[m], &p->py[m]) != AN_OK)
        return AN_FAIL;
    p->npts = m + 1;
    return AN_OK;
}

static int an_check_mission(an_instance *inst, const an_values *v, an_plan *p, const an_environment *world, double ds)
{
    char where[300], what[600], a[40], b[40];
    int i, k;
    long j;
    for (i = 0; i < world->n; i++) {
        const an_primitive *q = &world->p[i];
        if (q->kind == AN_KIND_RECTANGLE) {
            double narrow = an_min2(q->c - q->a, q->d - q->b);
            if (narrow <= 2.0 * ds) {
                an_where(where, sizeof where, q);
                return an_fail(inst, "safety_distance %g ft: map[%d], %s, is %g ft across, so no point in it keeps "
                               "the safety distance from both walls (needs a safety distance below %g ft)", ds, i + 1,
                               where, narrow, narrow / 2.0);
            }
        }
    }
    if (v->i[AN_I_path] == 0) {
        int n = v->i[AN_I_waypoints], legs[AN_WAYPOINTS + 1][2], nlegs = 0;
        for (k = 0; k < n; k++) {
            double x = v->r[AN_R_wp_1__x + 2 * k], y = v->r[AN_R_wp_1__x + 2 * k + 1];
            for (i = 0; i < world->n; i++) {
                if (an_inside(&world->p[i], x, y)) {
                    an_where(where, sizeof where, &world->p[i]);
                    return an_fail(inst, "wp[%d] (%g, %g) ft lies %s map[%d], %s: the mission cannot be flown", k + 1,
                                   x, y, world->p[i].kind == AN_KIND_RECTANGLE ? "outside" : "inside", i + 1, where);
                }
            }
        }
        for (k = 1; k < n; k++) {
            legs[nlegs][0] = k;
            legs[nlegs++][1] = k + 1;
        }
        if (v->b[AN_B_repeat]) {
            legs[nlegs][0] = n;
            legs[nlegs++][1] = 1;
        }
        for (k = 0; k < nlegs; k++) {
            int s = legs[k][0], e = legs[k][1];
            double x1 = v->r[AN_R_wp_1__x + 2 * (s - 1)], y1 = v->r[AN_R_wp_1__x + 2 * (s - 1) + 1];
            double x2 = v->r[AN_R_wp_1__x + 2 * (e - 1)], y2 = v->r[AN_R_wp_1__x + 2 * (e - 1) + 1];
            for (i = 0; i < world->n; i++) {
                const an_primitive *q = &world->p[i];
                if ((q->kind == AN_KIND_LINE || q->kind == AN_KIND_SEGMENT) && an_crosses(q, x1, y1, x2, y2)) {
                    an_where(where, sizeof where, q);
                    return an_fail(inst, "the leg wp[%d]-wp[%d] (%g, %g)-(%g, %g) ft crosses map[%d], %s: the path "
                                   "runs through a wall", s, e, x1, y1, x2, y2, i + 1, where);
                }
            }
        }
        snprintf(what, sizeof what, "the planned path");
    } else {
        snprintf(what, sizeof what, "the lawnmower survey (survey_x0 %s, survey_y0 %s ft, survey_heading %g deg, %d legs "
                 "(survey_legs) of %g ft (survey_length), %g ft apart (survey_spacing))",
                 an_num(a, sizeof a, v->r[AN_R_survey_x0]), an_num(b, sizeof b, v->r[AN_R_survey_y0]),
                 v->r[AN_R_survey_heading], v->i[AN_I_survey_legs], v->r[AN_R_survey_length],
                 v->r[AN_R_survey_spacing]);
    }
    if (an_samples(inst, p) != AN_OK)
        return AN_FAIL;
    for (j = 0; j < p->npts; j++) {
        for (i = 0; i < world->n; i++) {
            const an_primitive *q = &world->p[i];
            if (q->kind == AN_KIND_RECTANGLE && an_inside(q, p->px[j], p->py[j])) {
                an_where(where, sizeof where, q);
                return an_fail(inst, "%s reaches (%.2f, %.2f) ft, outside map[%d], %s", what, p->px[j], p->py[j],
                               i + 1, where);
            }
        }
    }
    if (v->i[AN_I_path] == 1) {
        for (j = 0; j + 1 < p->npts; j++) {
            for (i = 0; i < world->n; i++) {
                const an_primitive *q = &world->p[i];
                if ((q->kind == AN_KIND_LINE || q->kind == AN_KIND_SEGMENT)
                    && an_crosses(q, p->px[j], p->py[j], p->px[j + 1], p->py[j + 1])) {
                    an_where(where, sizeof where, q);
                    return an_fail(inst, "%s crosses map[%d], %s, at (%.2f, %.2f) ft", what, i + 1, where, p->px[j],
                                   p->py[j]);
                }
            }
        }
    }
    if (!isfinite(ds))
        return an_fail(inst, "safety_distance must be finite, got %s", AN_REPR(ds));
    return AN_OK;
}

/* PlannedPath: from each point the smallest charted distance over the horizon ahead */
static int an_planned_path(an_instance *inst, an_model *m, an_plan *p)
{
    double q = ceil(m->horizon / AN_PATH_SPACING), *clear, *ext;
    long n = p->npts, k_h, next, j, *window, head, tail;
    if (isnan(q))
        return an_fail(inst, "ValueError: cannot convert float NaN to integer (the avoidance's horizon %s ft)",
                       AN_REPR(m->horizon));
    if (isinf(q))
        return an_fail(inst, "OverflowError: cannot convert float infinity to integer (the avoidance's horizon %s ft)",
                       AN_REPR(m->horizon));
    if (q + 1.0 > AN_MAX_POINTS)
        return an_fail(inst, "the avoidance's horizon %s ft is too long for the native Guidance: more than %.0f "
                       "points %g ft apart", AN_REPR(m->horizon), AN_MAX_POINTS, AN_PATH_SPACING);
    k_h = (long)q + 1;
    next = n + (m->closed ? (k_h < n ? k_h : n) : k_h);
    clear = (double *)malloc((size_t)next * sizeof *clear);
    ext = clear;
    window = (long *)malloc((size_t)next * sizeof *window);
    p->ahead = (double *)malloc((size_t)n * sizeof(double));
    if (!clear || !window || !p->ahead) {
        free(clear);
        free(window);
        return an_fail(inst, "cannot allocate the clearance table of %ld points", n);
    }
    for (j = 0; j < n; j++)
        clear[j] = an_nearest(m->charted, m->ncharted, p->px[j], p->py[j]);
    for (j = n; j < next; j++)
        ext[j] = m->closed ? clear[j - n] : clear[n - 1];
    /* _window_min(ext, k_h), right to left, with a deque of indices window[head..tail) */
    head = tail = 0;
    for (j = next - 1; j >= 0; j--) {
        while (tail > head && ext[window[tail - 1]] >= ext[j])
            tail--;
        window[tail++] = j;
        while (window[head] > j + k_h)
            head++;
        if (j < n)
            p->ahead[j] = ext[window[head]];
    }
    free(clear);
    free(window);
    p->k_h = k_h;
    return AN_OK;
}

/* PlannedPath.clear: the path from s over the horizon keeps ds from the charted and learned surfaces */
static int an_path_clear(an_instance *inst, const an_model *m, const an_plan *p, double s, int *out)
{
    double q = s / AN_PATH_SPACING;
    long k, j, n = p->npts;
    if (isnan(q))
        return an_fail(inst, "ValueError: cannot convert float NaN to integer (progress %s ft)", AN_REPR(s));
    if (isinf(q))
        return an_fail(inst, "OverflowError: cannot convert float infinity to integer (progress %s ft)", AN_REPR(s));
    k = q >= (double)(n - 1) ? n - 1 : (q < 1.0 ? 0 : (long)q);
    *out = 0;
    if (p->ahead[k] < m->ds)
        return AN_OK;
    if (m->nlearned) {
        for (j = k; j < k + p->k_h + 1; j++) {
            if (j >= n && !m->closed)
                break;
            if (an_nearest(m->learned, m->nlearned, p->px[j % n], p->py[j % n]) < m->ds)
                return AN_OK;
        }
    }
    *out = 1;
    return AN_OK;
}

/* PlannedPath.bearing */
static int an_bearing(an_instance *inst, const an_plan *p, int closed, double x, double y, double progress,
                      double *out)
{
    double q = progress / AN_PATH_SPACING, t;
    long n = p->npts, k;
    if (isnan(q))
        return an_fail(inst, "ValueError: cannot convert float NaN to integer (progress %s ft)", AN_REPR(progress));
    if (isinf(q))
        return an_fail(inst, "OverflowError: cannot convert float infinity to integer (progress %s ft)",
                       AN_REPR(progress));
    t = trunc(q);
    if (closed) {
        double r = py_mod(t, (double)n);        /* exact: (int(q) + k_h) % n */
        k = ((long)r + p->k_h % n) % n;
    } else {
        double kk = t + (double)p->k_h;
        k = kk >= (double)(n - 1) ? n - 1 : (long)kk;
        if (k < 0)                              /* a negative index counts from the end */
            k += n;
    }
    *out = py_degrees(py_atan2(p->py[k] - y, p->px[k] - x));
    return AN_OK;
}

/* ------------------------------------------------------------------ the safe-heading search */

typedef struct {
    double d, nx, ny;
    int label;
} an_near;

static double an_violation(const an_model *m, const an_near *near, int n, double ux, double uy, double px, double py)
{
    double ds = m->keep, worst = 0.0;
    int i;
    for (i = 0; i < n; i++) {
        double nx = near[i].nx, ny = near[i].ny, c = ux * nx + uy * ny, v;
        double mm = near[i].d - ds + an_min2(0.0, px * nx + py * ny);
        if (mm >= 0.0) {
            double cos_g;
            if (c >= 0.0)
                continue;
            cos_g = sqrt(an_max2(0.0, 1.0 - c * c));
            v = m->radius * (1.0 - cos_g) - m->lag * c - mm;
        } else {
            v = m->sin_avoid * an_min2(1.0, -2.0 * mm / ds) - c;
        }
        if (v > worst)
            worst = v;
    }
    return worst;
}

/* bad(delta_deg) of _search; ca, sa the cos and sin of hv + radians(delta_deg) */
static double an_bad(const an_model *m, const an_near *near, int n, double delta, double ca, double sa, double ch,
                     double sh)
{
    double s;
    if (delta == 0.0 || m->radius == 0.0)
        return an_violation(m, near, n, ca, sa, 0.0, 0.0);
    s = delta > 0.0 ? m->radius : -m->radius;
    if (m->entry != 0.0)                        /* entered L later, on the vehicle's heading */
        return an_violation(m, near, n, ca, sa, s * (sa - sh) + m->entry * ch, s * (ch - ca) + m->entry * sh);
    return an_violation(m, near, n, ca, sa, s * (sa - sh), s * (ch - ca));
}

static double an_bad_at(const an_model *m, const an_near *near, int n, double hv, double delta, double ch, double sh)
{
    double a = hv + py_radians(delta);
    return an_bad(m, near, n, delta, cos(a), sin(a), ch, sh);
}

static void an_reach(const an_model *m, const an_near *near, int n, double hv, const double *ca, const double *sa,
                     int sweep, int *reach)
{
    double limit = m->keep + (sweep ? m->reach : 0.0), inner[AN_NSURF + AN_LEARNED][3];
    int ni = 0, i, k, step;
    for (i = 0; i < n; i++) {
        if (near[i].d < limit) {
            inner[ni][0] = near[i].nx;
            inner[ni][1] = near[i].ny;
            inner[ni][2] = an_min2(0.0, cos(hv) * near[i].nx + sin(hv) * near[i].ny) - AN_EPS;
            ni++;
        }
    }
    for (k = 0; k < AN_GRID; k++)
        reach[k] = 0;
    reach[AN_GRID_N] = 1;
    for (step = 1; step >= -1; step -= 2) {
        k = AN_GRID_N;
        while (0 <= k + step && k + step < AN_GRID) {
            int ok = 1;
            for (i = 0; i < ni && ok; i++)
                ok = ca[k + step] * inner[i][0] + sa[k + step] * inner[i][1] >= inner[i][2];
            if (!ok)
                break;
            k += step;
            reach[k] = 1;
        }
    }
}

static int an_side_of(double delta, double threat)
{
    double off = an_ssa(delta - threat);
    return fabs(off) < AN_HEAD_ON_DEG ? 0 : (off > 0.0 ? 1 : -1);
}

static int an_pick(an_model *m, const an_near *near, int n, double heading, double vehicle_heading, int has_ahead,
                   double ahead, const double *grid, const int *cands, int nc, double want)
{
    double hd = py_radians(heading), chd = cos(hd), shd = sin(hd), best = 0.0, threat, c1 = 0.0, c2 = 0.0;
    int i, i0 = 0, prefer, k = -1, side;
    for (i = 0; i < n; i++) {
        double v = an_violation(m, &near[i], 1, chd, shd, 0.0, 0.0);
        if (i == 0 || v > best) {
            best = v;
            i0 = i;
        }
    }
    threat = an_ssa(py_degrees(py_atan2(-near[i0].ny, -near[i0].nx)) - vehicle_heading);
    prefer = m->side_of == near[i0].label ? m->side : 0;
    if (!prefer)
        prefer = an_side_of(0.0, threat);
    if (!prefer && has_ahead)
        prefer = an_side_of(ahead - vehicle_heading, threat);
    for (i = 0; i < nc; i++) {
        int j = cands[i], s = an_side_of(grid[j], threat);
        double off = fabs(an_ssa(grid[j] - want));
        double k1 = off + ((prefer == 0 || s == 0 || s == prefer) ? 0.0 : AN_SIDE_HOLD), k2 = fabs(grid[j]);
        if (k < 0 || k1 < c1 || (k1 == c1 && k2 < c2)) {
            k = j;
            c1 = k1;
            c2 = k2;
        }
    }
    side = an_side_of(grid[k], threat);
    m->side = side ? side : prefer;
    m->side_of = near[i0].label;
    return k;
}

static int an_search(an_instance *inst, an_model *m, const an_near *near, int n, double heading,
                     double vehicle_heading, int has_ahead, double ahead, double *out)
{
    double hv = py_radians(vehicle_heading), ch, sh, grid[AN_GRID], ca[AN_GRID], sa[AN_GRID], viol[AN_GRID];
    double want, q, lo, hi;
    int reach[AN_GRID], cands[AN_GRID], nc = 0, k, any = 0, kw, toward, i;
    if (isinf(hv))
        return an_fail(inst, "ValueError: math domain error (heading %s deg)", AN_REPR(vehicle_heading));
    ch = cos(hv);
    sh = sin(hv);
    for (k = 0; k < AN_GRID; k++) {
        double a;
        grid[k] = (double)(k - AN_GRID_N) * AN_GRID_STEP;
        a = hv + py_radians(grid[k]);
        ca[k] = cos(a);
        sa[k] = sin(a);
        viol[k] = an_bad(m, near, n, grid[k], ca[k], sa[k], ch, sh);
    }
    an_reach(m, near, n, hv, ca, sa, 1, reach);
    for (k = 0; k < AN_GRID; k++)
        any = any || (reach[k] && viol[k] <= AN_EPS);
    if (!any)
        an_reach(m, near, n, hv, ca, sa, 0, reach);
    want = an_ssa(heading - vehicle_heading);
    q = want / AN_GRID_STEP;
    if (isnan(q))
        return an_fail(inst, "ValueError: cannot convert float NaN to integer (desired heading %s deg)",
                       AN_REPR(heading));
    kw = q >= (double)AN_GRID_N ? 2 * AN_GRID_N : (q <= -(double)AN_GRID_N ? 0 : AN_GRID_N + (int)q);
    if (an_bad_at(m, near, n, hv, want, ch, sh) <= AN_EPS && reach[kw] && !(m->held && viol[AN_GRID_N] > AN_EPS)) {
        m->side = 0;
        m->held = 0;
        *out = heading;
        return AN_OK;
    }
    m->acting = 1;
    for (k = 0; k < AN_GRID; k++)
        if (reach[k] && viol[k] <= AN_EPS)
            cands[nc++] = k;
    if (!nc || (m->held && viol[AN_GRID_N] > AN_EPS)) {
        int best = 0;
        m->holding = m->held = 1;
        for (k = 1; k < AN_GRID; k++)
            if (viol[k] < viol[best] || (viol[k] == viol[best] && fabs(grid[k]) < fabs(grid[best])))
                best = k;
        *out = vehicle_heading + grid[best];
        return AN_OK;
    }
    m->held = 0;
    k = an_pick(m, near, n, heading, vehicle_heading, has_ahead, ahead, grid, cands, nc, want);
    toward = grid[k] > want ? 1 : -1;
    lo = grid[k];
    hi = fabs(lo - want) < AN_GRID_STEP ? want : lo - (double)toward * AN_GRID_STEP;
    for (i = 0; i < AN_REFINE; i++) {
        double mid = 0.5 * (lo + hi);
        if (an_bad_at(m, near, n, hv, mid, ch, sh) <= AN_EPS)
            lo = mid;
        else
            hi = mid;
    }
    *out = vehicle_heading + lo;
    return AN_OK;
}

/* measure: distance, nearest, weight; the surfaces within keep + reach */
static int an_measure(an_model *m, double x, double y, an_near *near)
{
    double dmin = INFINITY, d, nx, ny;
    int label = 0, nn = 0, i;
    for (i = 0; i < m->ncharted + m->nlearned; i++) {
        const an_surf *s = i < m->ncharted ? &m->charted[i] : &m->learned[i - m->ncharted];
        an_distance(s, x, y, &d, &nx, &ny);
        if (d < dmin) {
            dmin = d;
            label = s->label;
        }
        if (d < m->keep + m->reach) {
            near[nn].d = d;
            near[nn].nx = nx;
            near[nn].ny = ny;
            near[nn].label = s->label;
            nn++;
        }
    }
    m->distance = dmin;
    m->nearest = label;
    m->weight = m->ds > 0.0 ? an_max2(0.0, 1.0 - dmin / m->ds) : 0.0;
    m->holding = m->acting = 0;
    return nn;
}

static int an_adjust(an_instance *inst, an_model *m, const an_plan *p, double x, double y, double heading,
                     double vehicle_heading, double progress, double cross_track, double *out)
{
    an_near near[AN_NSURF + AN_LEARNED];
    int n = an_measure(m, x, y, near), clear = 0;
    double ahead = 0.0;
    m->holding = m->acting = 0;
    if (!n || m->ds <= 0.0) {
        m->side = 0;
        m->held = 0;
        *out = heading;
        return AN_OK;
    }
    if (m->distance >= m->ds && fabs(cross_track) < m->lookahead) {
        if (m->has_plan && an_path_clear(inst, m, p, progress, &clear) != AN_OK)
            return AN_FAIL;
        if (clear && !m->held) {
            m->side = 0;
            *out = heading;
            return AN_OK;
        }
    }
    if (m->has_plan && an_bearing(inst, p, m->closed, x, y, progress, &ahead) != AN_OK)
        return AN_FAIL;
    return an_search(inst, m, near, n, heading, vehicle_heading, m->has_plan, ahead, out);
}

/* avoidance.set_learned: the first count slots (kinds 2 and 3; slots that describe no surface skipped) */
static int an_set_learned(an_instance *inst, an_model *m, const an_values *v)
{
    double count = v->r[AN_R_learned_count], key[AN_LEARNED][5];
    int n, i, j, same;
    if (isnan(count))
        return an_fail(inst, "ValueError: cannot convert float NaN to integer (learned_count)");
    if (isinf(count))
        return an_fail(inst, "OverflowError: cannot convert float infinity to integer (learned_count)");
    n = count >= (double)AN_LEARNED ? AN_LEARNED : (count <= -1.0 ? 0 : (int)count);
    if (n < 0)
        n = 0;
    for (i = 0; i < n; i++)
        for (j = 0; j < 5; j++)
            key[i][j] = v->r[AN_R_learned_1__kind + 5 * i + j];
    same = m->has_key && m->key_n == n;
    for (i = 0; i < n && same; i++)
        for (j = 0; j < 5 && same; j++)
            same = key[i][j] == m->key[i][j];
    if (same)
        return AN_OK;
    m->has_key = 1;
    m->key_n = n;
    memcpy(m->key, key, sizeof key);
    m->nlearned = 0;
    for (i = 0; i < n; i++) {
        double kind = key[i][0], a = key[i][1], b = key[i][2], c = key[i][3], d = key[i][4];
        an_surf *s;
        if (isnan(kind))
            return an_fail(inst, "ValueError: cannot convert float NaN to integer (learned[%d].kind)", i + 1);
        if (isinf(kind))
            return an_fail(inst, "OverflowError: cannot convert float infinity to integer (learned[%d].kind)", i + 1);
        if (!(kind >= 2.0 && kind < 4.0))      /* int(kind) in (2, 3) */
            continue;
        if (!(isfinite(a) && isfinite(b) && isfinite(c) && isfinite(d)))
            continue;
        s = &m->learned[m->nlearned];
        memset(s, 0, sizeof *s);
        s->a = a;
        s->b = b;
        s->c = c;
        s->d = d;
        s->label = 1000 + i + 1;
        if ((int)kind == AN_KIND_SEGMENT) {
            if (a == c && b == d)
                continue;
            s->kind = AN_KIND_SEGMENT;
            an_surf_normal(s);
        } else {
            if (!(c > 0.0))
                continue;
            s->kind = AN_KIND_CIRCLE;
        }
        m->nlearned++;
    }
    return AN_OK;
}

/* ------------------------------------------------------------------ guidance (auvnav/guidance.py) */

/* LineOfSight.update */
static double an_los_update(an_model *m, const an_plan *p, double x, double y)
{
    long i, n = p->nel;
    double along = 0.0, cross = 0.0, tangent = 0.0;
    int turn = 0;
    const an_elem *e = &p->el[m->element];
    for (i = 0; i < n + 1; i++) {
        e = &p->el[m->element];
        an_locate(e, x, y, &along, &cross, &tangent, &turn);
        if (along < e->length || m->complete)
            break;
        if (m->element + 1 < n) {
            m->element++;
        } else if (m->closed) {
            m->element = 0;
            m->laps++;
        } else {
            m->complete = 1;
            break;
        }
    }
    m->los_along = along;
    m->los_cross = cross;
    m->los_heading = tangent - py_degrees(py_atan2(cross, m->lookahead));
    m->los_rate = turn ? (double)turn * py_degrees(m->cruise / e->radius) : 0.0;
    return m->los_heading;
}

static double an_autopilot_command(an_model *m, double heading, double psi_cmd, double rate_d, double rate_dot)
{
    double err = an_ssa(heading - psi_cmd), r_err = m->rate - rate_d, sigma = r_err + m->lam * err, delta, u;
    m->sigma = sigma;
    u = m->a2 * m->rate - m->lam * r_err;
    if (rate_dot != 0.0)
        u += rate_dot;
    delta = (u - m->eta * tanh(sigma / m->phi)) / m->b2;
    return an_min2(an_max2(delta, -m->limit), m->limit);
}

/* TurnEntry.turn_to: (r_d, r_d') of a turn through delta deg still to go */
static void an_entry_turn_to(an_model *m, double delta, double *rate, double *rate_dot)
{
    double ahead = 0.0;
    if (fabs(delta) > fabs(m->entry_rate) / m->a2)
        ahead = delta > 0.0 ? m->entry_turn : -m->entry_turn;
    m->entry_ahead = ahead;
    *rate = m->entry_rate;
    *rate_dot = m->a2 * (ahead - m->entry_rate);
}

/* TurnEntry.update: (lead, r_d, r_d') at along ft (clipped) into the element */
static double an_entry_update(an_model *m, const an_plan *p, long element, double along, double *rate, double *rate_dot)
{
    long k;
    double turned = an_path_ahead(p, m->closed, element, along, m->entry_dist, &k), ahead = 0.0;
    if (k >= 0) {
        const an_elem *e = &p->el[k];
        if (!e->leg)
            ahead = (double)e->dir * py_degrees(m->cruise / e->radius);
    }
    m->entry_ahead = ahead;
    *rate = m->entry_rate;
    *rate_dot = m->a2 * (ahead - m->entry_rate);
    return turned - m->entry_rate / m->a2;
}

static void an_propagate(an_model *m, double h, double rudder)
{
    if (!m->has_h || h != m->coef_h) {
        m->coef_e = exp(-m->a2 * h);
        m->coef_g = -expm1(-m->a2 * h) / m->a2;
        m->coef_h = h;
        m->has_h = 1;
    }
    m->rate = m->coef_e * m->rate + m->coef_g * m->b2 * rudder;
    if (m->ramp)                                /* TurnEntry.propagate */
        m->entry_rate = m->coef_e * m->entry_rate + m->coef_g * m->a2 * m->entry_ahead;
}

static double an_speed_command(an_model *m, double speed_d, double speed)
{
    double ff = m->a1 * speed_d / m->b1;
    double rpm = ff * (1.0 + (m->kp * (speed_d - speed) + m->ki * m->integral) / speed_d);
    m->saturated = !(0.0 < rpm && rpm < m->rpm_max);
    return an_min2(an_max2(rpm, 0.0), m->rpm_max);
}

/* Guidance._diagnostics */
static void an_diagnostics(an_model *m, const an_plan *p)
{
    const an_elem *e = &p->el[m->element];
    double along = an_min2(an_max2(m->los_along, 0.0), e->length);
    m->o_cross = m->los_cross;
    m->o_element = (double)m->element;
    m->o_on_leg = e->leg ? 1.0 : 0.0;
    m->o_progress = (double)m->laps * m->path_length + p->offsets[m->element] + along;
    m->o_distance = m->distance;
    m->o_weight = m->weight;
    m->o_rate = m->rate;
    m->o_complete = m->complete ? 1.0 : 0.0;
    m->o_holding = m->holding ? 1.0 : 0.0;
}

static int an_command(an_instance *inst, an_model *m, const an_plan *p, double x, double y, double heading, double speed)
{
    double wanted = an_los_update(m, p, x, y), lap, safe, rate, rate_dot = 0.0, along;
    int on_path;
    const an_elem *e;
    if (m->complete) {
        an_near near[AN_NSURF + AN_LEARNED];
        m->heading_command = heading;
        m->rudder = 0.0;
        m->rpm = 0.0;
        an_measure(m, x, y, near);
        m->weight = 0.0;
        an_diagnostics(m, p);
        return AN_OK;
    }
    e = &p->el[m->element];
    along = an_min2(an_max2(m->los_along, 0.0), e->length);
    lap = p->offsets[m->element] + along;
    rate = m->los_rate;
    on_path = 0;
    if (m->ramp && fabs(m->los_cross) < m->lookahead) {   /* the path's turns, along the rate response */
        double r_d, r_dot, lead = an_entry_update(m, p, m->element, along, &r_d, &r_dot);
        if (fabs(an_ssa(wanted + lead - heading)) < AN_ON_PATH_HEADING) {
            on_path = 1;
            wanted += lead;
            rate = r_d;
            rate_dot = r_dot;
        }
    }
    if (an_adjust(inst, m, p, x, y, wanted, heading, lap, m->los_cross, &safe) != AN_OK)
        return AN_FAIL;
    if (m->ramp && !(on_path && safe == wanted))
        an_entry_turn_to(m, an_ssa(safe - heading), &rate, &rate_dot);   /* any other turn, the same way */
    else if (safe != wanted)
        rate = 0.0;
    m->heading_command = heading + an_ssa(safe - heading);
    m->rudder = an_autopilot_command(m, heading, safe, rate, rate_dot);
    rate = an_speed_command(m, m->cruise, speed);
    m->rpm = m->holding ? 0.0 : rate;
    an_diagnostics(m, p);
    return AN_OK;
}

/* _note_hold: log the start and the end of a hold; at_init: at initialization, else at time t */
static void an_note_hold(an_instance *inst, an_model *m, const an_values *v, int at_init, double t)
{
    char when[80], since[80], label[80], msg[600];
    if (at_init)
        snprintf(when, sizeof when, "at initialization");
    else
        snprintf(when, sizeof when, "t = %.4f s", t);
    if (m->holding && !m->held_since) {
        m->held_since = at_init ? 1 : 2;
        m->held_t = t;
        an_label(m->nearest, label, sizeof label);
        an_warn(inst, "%s: no heading keeps the safety distance %g ft at (%.2f, %.2f) ft (%.2f ft from %s); holding: "
                "rpm 0 until one does", when, m->ds, v->r[AN_R_x], v->r[AN_R_y], m->distance, label);
    } else if (!m->holding && m->held_since) {
        if (m->held_since == 1)
            snprintf(since, sizeof since, "initialization");
        else
            snprintf(since, sizeof since, "t = %.4f s", m->held_t);
        m->held_since = 0;
        snprintf(msg, sizeof msg, "%s: a safe heading again after holding since %s; mission resumed", when, since);
        an_log(inst, 0, "logAll", msg);      /* OK status */
    }
}

/* ------------------------------------------------------------------ FMU hooks */

static void model_publish(const an_model *m, an_values *v)
{
    v->r[AN_R_rudder_command] = m->rudder;
    v->r[AN_R_rpm_command] = m->rpm;
    v->r[AN_R_heading_command] = m->heading_command;
    v->r[AN_R_cross_track] = m->o_cross;
    v->r[AN_R_element] = m->o_element;
    v->r[AN_R_on_leg] = m->o_on_leg;
    v->r[AN_R_progress] = m->o_progress;
    v->r[AN_R_surface_distance] = m->o_distance;
    v->r[AN_R_avoidance] = m->o_weight;
    v->r[AN_R_rate_estimate] = m->o_rate;
    v->r[AN_R_complete] = m->o_complete;
    v->r[AN_R_holding] = m->o_holding;
}

static void an_plan_free(an_plan *p)
{
    if (p) {
        free(p->el);
        free(p->offsets);
        free(p->px);
        free(p->py);
        free(p->ahead);
        free(p);
    }
}

static int an_plan_matches(const an_plan *p, const an_model *m)
{
    return p && p->valid && memcmp(p->key_r, m->key_r, sizeof p->key_r) == 0
           && memcmp(p->key_i, m->key_i, sizeof p->key_i) == 0 && memcmp(p->key_b, m->key_b, sizeof p->key_b) == 0;
}

/* Guidance.from_parameters after the path: the other checks, in the Python order */
static int an_from_parameters(an_instance *inst, an_model *m, const an_values *v, an_dyn *d)
{
    static const char *const ap_names[5] = {"a2", "sm_lambda", "sm_eta", "sm_phi", "rudder_limit"};
    int kinds[AN_SLOTS], i, j;
    double coef[AN_SLOTS][4], radius, speed = v->r[AN_R_cruise_speed], ap[5], rpm0, reaching;
    an_environment world;
    an_plan *p = NULL;
    if (an_path_radius(inst, v, &radius) != AN_OK)
        return AN_FAIL;
    m->a1 = v->r[AN_R_a1];
    m->b1 = v->r[AN_R_b1];
    if (!(isfinite(m->b1) && m->b1 > 0.0 && isfinite(m->a1) && m->a1 > 0.0))
        return an_fail(inst, "a1 and b1 must be > 0, got %s, %s", AN_REPR(m->a1), AN_REPR(m->b1));
    rpm0 = m->a1 * speed / m->b1;
    if (rpm0 > v->r[AN_R_rpm_max])
        return an_fail(inst, "cruise_speed %g ft/s needs %.0f rpm, more than rpm_max %g", speed, rpm0,
                       v->r[AN_R_rpm_max]);
    memcpy(m->key_r, v->r, sizeof m->key_r);
    memcpy(m->key_i, v->i, sizeof m->key_i);
    memcpy(m->key_b, v->b, sizeof m->key_b);
    m->closed = v->b[AN_B_repeat] != 0;
    m->ds = v->r[AN_R_safety_distance];
    /* build_path (reused when the parameters are those of the plan already built) */
    if (!an_plan_matches(d->plan, m)) {
        an_plan_free(d->plan);
        d->plan = p = (an_plan *)calloc(1, sizeof *p);
        if (!p)
            return an_fail(inst, "cannot allocate the planned path");
        if (an_build_path(inst, v, p) != AN_OK)
            return AN_FAIL;
    }
    p = d->plan;
    m->lookahead = v->r[AN_R_lookahead];
    m->cruise = speed;
    if (!(isfinite(m->lookahead) && m->lookahead > 0.0))
        return an_fail(inst, "lookahead must be > 0, got %s", AN_REPR(m->lookahead));
    ap[0] = m->a2 = v->r[AN_R_a2];
    ap[1] = m->lam = v->r[AN_R_sm_lambda];
    ap[2] = m->eta = v->r[AN_R_sm_eta];
    ap[3] = m->phi = v->r[AN_R_sm_phi];
    ap[4] = m->limit = v->r[AN_R_rudder_limit];
    for (i = 0; i < 5; i++)
        if (!(isfinite(ap[i]) && ap[i] > 0.0))
            return an_fail(inst, "%s must be > 0, got %s", ap_names[i], AN_REPR(ap[i]));
    m->b2 = v->r[AN_R_b2];
    if (!(isfinite(m->b2) && m->b2 != 0.0))
        return an_fail(inst, "b2 must be finite and non-zero (the rudder must turn the vehicle), got %s",
                       AN_REPR(m->b2));
    reaching = m->a2 * m->eta / (m->lam * fabs(m->b2));   /* SlidingModeHeading.reaching_rudder */
    m->ramp = v->b[AN_B_ramp_turns] != 0;
    if (m->ramp) {                              /* check_budget */
        double turn = v->r[AN_R_turn_rudder];
        if (turn + reaching > m->limit)
            return an_fail(inst, "ramp_turns: turn_rudder %g deg + the reaching term's %g deg (a2 sm_eta / (sm_lambda "
                           "|b2|)) = %g deg exceed rudder_limit %g deg: the turns would reach the rudder limit (lower "
                           "sm_eta or turn_rudder; a path whose turns need more turn_rudder than rudder_limit - %g deg "
                           "cannot be flown inside the budget)", turn, reaching, turn + reaching, m->limit, reaching);
        m->entry_dist = speed / m->a2;
        m->entry_turn = fabs(m->b2 * turn / m->a2);
        m->entry_rate = 0.0;
        m->entry_ahead = 0.0;
    }
    m->rate = v->r[AN_R_r0];
    m->kp = v->r[AN_R_speed_kp];
    m->ki = v->r[AN_R_speed_ki];
    m->rpm_max = v->r[AN_R_rpm_max];
    if (!(isfinite(m->a1) && m->a1 > 0.0))
        return an_fail(inst, "a1 must be > 0, got %s", AN_REPR(m->a1));
    if (!(isfinite(m->b1) && m->b1 > 0.0))
        return an_fail(inst, "b1 must be > 0 (more rpm, more speed), got %s", AN_REPR(m->b1));
    if (!(isfinite(m->kp) && m->kp >= 0.0))
        return an_fail(inst, "speed_kp must be >= 0, got %s", AN_REPR(m->kp));
    if (!(isfinite(m->ki) && m->ki >= 0.0))
        return an_fail(inst, "speed_ki must be >= 0, got %s", AN_REPR(m->ki));
    if (!(isfinite(m->rpm_max) && m->rpm_max > 0.0))
        return an_fail(inst, "rpm_max must be > 0, got %s", AN_REPR(m->rpm_max));
    for (i = 0; i < AN_SLOTS; i++) {
        kinds[i] = v->i[AN_I_map_1__kind + i];
        for (j = 0; j < 4; j++)
            coef[i][j] = v->r[AN_R_map_1__a + 4 * i + j];
    }
    if (an_environment_from_slots(inst, "map", kinds, coef, &world) != AN_OK)
        return AN_FAIL;
    if (!p->offsets) {
        double total = 0.0;
        p->offsets = (double *)malloc((size_t)p->nel * sizeof(double));
        if (!p->offsets)
            return an_fail(inst, "cannot allocate the planned path");
        for (i = 0; i < p->nel; i++) {
            p->offsets[i] = total;
            total += p->el[i].length;
        }
    }
    m->path_length = 0.0;
    for (i = 0; i < p->nel; i++)
        m->path_length += p->el[i].length;
    m->nel = p->nel;
    if (!p->valid && m->ds > 0.0 && an_check_mission(inst, v, p, &world, m->ds) != AN_OK)
        return AN_FAIL;
    /* the avoidance's turns: off a planned turn the law holds at most a2 eta / (lambda |b2|), turns
     * entered along the rate response (ramp_turns) turn_rudder more */
    if (an_turning_radius(inst, speed, m->a2, m->b2, an_min2(m->limit, reaching + (m->ramp ? v->r[AN_R_turn_rudder] : 0.0)),
                          &m->radius) != AN_OK)
        return AN_FAIL;
    /* SafeHeadingAvoidance */
    if (!(isfinite(m->ds) && m->ds >= 0.0))
        return an_fail(inst, "safety_distance must be >= 0, got %s", AN_REPR(m->ds));
    {
        double angle = v->r[AN_R_avoid_angle];
        if (!(isfinite(angle) && 0.0 <= angle && angle <= 90.0))
            return an_fail(inst, "avoid_angle must be in [0, 90] deg, got %s", AN_REPR(angle));
        m->sin_avoid = sin(py_radians(angle));
    }
    m->keep = (1.0 + AN_KEEP_MARGIN) * m->ds;
    m->lag = speed / m->a2;
    m->entry = m->ramp ? speed / m->a2 : 0.0;   /* ramp_turns: a turn's arc begins L on */
    m->reach = m->radius + m->lag;
    m->ncharted = 0;
    for (i = 0; i < world.n; i++) {
        const an_primitive *q = &world.p[i];
        if (q->kind == AN_KIND_RECTANGLE) {
            double w[4][4] = {{q->a, q->b, q->c, q->b}, {q->c, q->b, q->c, q->d}, {q->c, q->d, q->a, q->d},
                              {q->a, q->d, q->a, q->b}};
            for (j = 0; j < 4; j++) {
                an_surf *s = &m->charted[m->ncharted++];
                memset(s, 0, sizeof *s);
                s->kind = AN_KIND_SEGMENT;
                s->a = w[j][0];
                s->b = w[j][1];
                s->c = w[j][2];
                s->d = w[j][3];
                an_surf_normal(s);
                s->label = 10 * (i + 1) + j + 1;
            }
        } else {
            an_surf *s = &m->charted[m->ncharted++];
            memset(s, 0, sizeof *s);
            s->kind = q->kind;
            s->a = q->a;
            s->b = q->b;
            s->c = q->c;
            s->d = q->d;
            if (q->kind == AN_KIND_SEGMENT)
                an_surf_normal(s);
            s->label = 10 * (i + 1);
        }
    }
    m->horizon = m->lookahead + 2.0 * m->reach + m->ds;
    m->has_plan = m->ds > 0.0;
    if (m->has_plan && !p->ahead && an_planned_path(inst, m, p) != AN_OK)
        return AN_FAIL;
    memcpy(p->key_r, m->key_r, sizeof p->key_r);
    memcpy(p->key_i, m->key_i, sizeof p->key_i);
    memcpy(p->key_b, m->key_b, sizeof p->key_b);
    p->valid = 1;
    m->distance = INFINITY;
    return AN_OK;
}

static int model_setup(an_instance *inst, const an_values *v, an_model *m, an_dyn *d)
{
    unsigned long warnings = m->nan_warnings;
    memset(m, 0, sizeof *m);
    m->nan_warnings = warnings;
    if (an_from_parameters(inst, m, v, d) != AN_OK)
        return AN_FAIL;
    if (an_set_learned(inst, m, v) != AN_OK)
        return AN_FAIL;
    if (an_command(inst, m, d->plan, v->r[AN_R_x], v->r[AN_R_y], v->r[AN_R_heading], v->r[AN_R_speed]) != AN_OK)
        return AN_FAIL;
    m->held_since = 0;
    an_note_hold(inst, m, v, 1, 0.0);
    return AN_OK;
}

/* a NaN Real input: the names, as SlaveBase.nan_inputs */
static int an_guidance_nan(const an_values *v, char *names, size_t n)
{
    int k, found = 0;
    size_t used = 0;
    names[0] = '\0';
    for (k = 0; k < AN_NVARS; k++) {
        const an_var *var = &AN_VARS[k];
        if (var->causality == 'i' && var->type == 'R' && isnan(v->r[var->index])) {
            int w = snprintf(names + used, n - used, "%s%s", found ? ", " : "", var->name);
            if (w > 0 && (size_t)w < n - used)
                used += (size_t)w;
            found = 1;
        }
    }
    return found;
}

static int model_step(an_instance *inst, an_values *v, an_model *m, an_dyn *d, double t, double h)
{
    char names[2048];
    if (an_guidance_nan(v, names, sizeof names)) {
        unsigned long n = ++m->nan_warnings;
        if (n <= 10 || n % 1000 == 0)
            an_warn(inst, "t = %.4f s: NaN input %s; command held (warning %lu)", t, names, n);
        an_propagate(m, h, m->rudder);          /* Guidance.hold */
        m->o_rate = m->rate;
        return AN_OK;
    }
    if (an_set_learned(inst, m, v) != AN_OK)
        return AN_FAIL;
    an_propagate(m, h, m->rudder);              /* Guidance.step */
    if (!(m->complete || m->holding) && !m->saturated)
        m->integral += (m->cruise - v->r[AN_R_speed]) * h;
    if (an_command(inst, m, d->plan, v->r[AN_R_x], v->r[AN_R_y], v->r[AN_R_heading], v->r[AN_R_speed]) != AN_OK)
        return AN_FAIL;
    an_note_hold(inst, m, v, 0, t + h);
    return AN_OK;
}

static void model_free(an_dyn *d)
{
    an_plan_free(d->plan);
    d->plan = NULL;
}

/* the plan is not part of an FMU state: it follows from the parameters (the key in the model) */
static size_t model_dyn_bytes(const an_model *m, const an_dyn *d) { (void)m; (void)d; return 0; }
static void model_dyn_save(const an_model *m, const an_dyn *d, unsigned char *out) { (void)m; (void)d; (void)out; }
static int model_dyn_load(an_instance *inst, const an_model *m, an_dyn *d, const unsigned char *in, size_t n)
{
    an_values v;
    an_model tmp;
    (void)in;
    if (n != 0)
        return an_fail(inst, "FMU state: unexpected %lu bytes of guidance data", (unsigned long)n);
    if (m->nel == 0 || an_plan_matches(d->plan, m))  /* no plan (a state before setup), or the same */
        return d->plan && m->nel && m->element >= d->plan->nel ? an_fail(inst, "FMU state: element out of range") : AN_OK;
    memset(&v, 0, sizeof v);
    memcpy(v.r, m->key_r, sizeof m->key_r);
    memcpy(v.i, m->key_i, sizeof m->key_i);
    memcpy(v.b, m->key_b, sizeof m->key_b);
    tmp = *m;
    if (an_from_parameters(inst, &tmp, &v, d) != AN_OK)
        return AN_FAIL;
    if (m->element >= d->plan->nel)
        return an_fail(inst, "FMU state: element out of range");
    return AN_OK;
}

/* a state from a host (deserialized) must keep every count and index in range */
static int model_state_valid(const an_model *m)
{
    return m->ncharted >= 0 && m->ncharted <= AN_NSURF && m->nlearned >= 0 && m->nlearned <= AN_LEARNED
           && m->key_n >= 0 && m->key_n <= AN_LEARNED && m->element >= 0 && m->laps >= 0;
}
