/* Reflecting surfaces and their describing functions (thesis Eq. 2.4, 4.2-4.4), the C port of
 * auvnav/environment.py for the Sonar (ray casts against the true world) and the Navigator (the
 * describing function B of the modeled map and its gradient).
 *
 * A world or map is eight slots (kind, a, b, c, d): 0 empty, 1 line a x + b y + c = 0, 2 wall
 * segment (a, b)-(c, d), 3 circle centre (a, b) radius c, 4 rectangle (a, b)-(c, d).
 */

#define AN_SLOTS 8
#define AN_KIND_EMPTY 0
#define AN_KIND_LINE 1
#define AN_KIND_SEGMENT 2
#define AN_KIND_CIRCLE 3
#define AN_KIND_RECTANGLE 4

typedef struct {
    int kind;
    double a, b, c, d;
    double nx, ny;          /* segment: unit normal (Segment.normal) */
} an_primitive;

typedef struct {
    int n;                  /* primitives in slot order, empty slots left out */
    int slot[AN_SLOTS];     /* world slot (1..8) of each */
    an_primitive p[AN_SLOTS];
} an_environment;

/* Where the parameters of a world's or map's slots are in an_values: the Integer index of each
 * <prefix>[i].kind and the Real indices of its a, b, c, d (model_vars.h). AN_SLOT_VARS(map) or
 * AN_SLOT_VARS(world) fills one from the generated names, for an FMU that declares those slots:
 *   static const an_slot_vars map_vars = AN_SLOT_VARS(map);  */
typedef struct {
    int kind[AN_SLOTS];
    int coef[AN_SLOTS][4];
} an_slot_vars;

#define AN_SLOT_COEF_(p, i) {AN_R_##p##_##i##__a, AN_R_##p##_##i##__b, AN_R_##p##_##i##__c, AN_R_##p##_##i##__d}
#define AN_SLOT_VARS(p) { \
        {AN_I_##p##_1__kind, AN_I_##p##_2__kind, AN_I_##p##_3__kind, AN_I_##p##_4__kind, \
         AN_I_##p##_5__kind, AN_I_##p##_6__kind, AN_I_##p##_7__kind, AN_I_##p##_8__kind}, \
        {AN_SLOT_COEF_(p, 1), AN_SLOT_COEF_(p, 2), AN_SLOT_COEF_(p, 3), AN_SLOT_COEF_(p, 4), \
         AN_SLOT_COEF_(p, 5), AN_SLOT_COEF_(p, 6), AN_SLOT_COEF_(p, 7), AN_SLOT_COEF_(p, 8)}}

/* slots_from_parameters: kind and (a, b, c, d) of every slot as the parameters hold them */
AN_MAYBE_UNUSED static void an_slots_read(const an_values *v, const an_slot_vars *vars, int kind[AN_SLOTS],
                                          double coef[AN_SLOTS][4])
{
    int i, j;
    for (i = 0; i < AN_SLOTS; i++) {
        kind[i] = v->i[vars->kind[i]];
        for (j = 0; j < 4; j++)
            coef[i][j] = v->r[vars->coef[i][j]];
    }
}

AN_MAYBE_UNUSED static void an_segment_normal(an_primitive *s)
{
    double length = py_hypot(s->c - s->a, s->d - s->b);
    s->nx = -(s->d - s->b) / length;
    s->ny = (s->c - s->a) / length;
}

/* Environment.from_slots with make_primitive's checks; label is "world" or "map" */
AN_MAYBE_UNUSED static int an_environment_from_slots(an_instance *inst, const char *label, const int kind[AN_SLOTS],
                                                     const double coef[AN_SLOTS][4], an_environment *env)
{
    int i;
    env->n = 0;
    for (i = 0; i < AN_SLOTS; i++) {
        double a = coef[i][0], b = coef[i][1], c = coef[i][2], d = coef[i][3];
        an_primitive p;
        if (!(isfinite(a) && isfinite(b) && isfinite(c) && isfinite(d)))
            return an_fail(inst, "%s[%d]: a, b, c, d must be finite, got (%s, %s, %s, %s)", label, i + 1,
                           AN_REPR(a), AN_REPR(b), AN_REPR(c), AN_REPR(d));
        memset(&p, 0, sizeof p);
        p.kind = kind[i];
        p.a = a;
        p.b = b;
        p.c = c;
        p.d = d;
        switch (kind[i]) {
        case AN_KIND_EMPTY:
            continue;
        case AN_KIND_LINE:
            if (a == 0.0 && b == 0.0)
                return an_fail(inst, "%s[%d].a and %s[%d].b are both 0: not a line", label, i + 1, label, i + 1);
            break;
        case AN_KIND_SEGMENT:
            if (a == c && b == d)
                return an_fail(inst, "%s[%d]: segment endpoints coincide", label, i + 1);
            an_segment_normal(&p);
            break;
        case AN_KIND_CIRCLE:
            if (!(c > 0.0))
                return an_fail(inst, "%s[%d].c (radius) must be > 0, got %s", label, i + 1, AN_REPR(c));
            break;
        case AN_KIND_RECTANGLE:
            if (!(c > a && d > b))
                return an_fail(inst, "%s[%d]: rectangle needs c > a and d > b, got a=%s b=%s c=%s d=%s", label, i + 1,
                               AN_REPR(a), AN_REPR(b), AN_REPR(c), AN_REPR(d));
            break;
        default:
            return an_fail(inst, "%s[%d].kind must be 0 (empty), 1 (line), 2 (segment), 3 (circle) or 4 (rectangle), got %d",
                           label, i + 1, kind[i]);
        }
        env->slot[env->n] = i + 1;
        env->p[env->n++] = p;
    }
    return AN_OK;
}

/* Environment.from_parameters: the slots read from the parameters, then checked and built as
 * an_environment_from_slots does; label is "world" or "map", as the parameters' prefix */
AN_MAYBE_UNUSED static int an_environment_from_values(an_instance *inst, const char *label, const an_values *v,
                                                      const an_slot_vars *vars, an_environment *env)
{
    int kind[AN_SLOTS];
    double coef[AN_SLOTS][4];
    an_slots_read(v, vars, kind, coef);
    return an_environment_from_slots(inst, label, kind, (const double (*)[4])coef, env);
}

/* P(x, y) and its gradient for one primitive (the evaluate methods) */
AN_MAYBE_UNUSED static void an_primitive_evaluate(const an_primitive *p, double x, double y, double *v, double *vx, double *vy)
{
    switch (p->kind) {
    case AN_KIND_LINE:
        *v = p->a * x + p->b * y + p->c;
        *vx = p->a + 0.0 * x;
        *vy = p->b + 0.0 * y;
        break;
    case AN_KIND_SEGMENT:
        *v = p->nx * (x - p->a) + p->ny * (y - p->b);
        *vx = p->nx + 0.0 * x;
        *vy = p->ny + 0.0 * y;
        break;
    case AN_KIND_CIRCLE: {
        double ux = x - p->a, uy = y - p->b;
        *v = ux * ux + uy * uy - p->c * p->c;
        *vx = 2.0 * ux;
        *vy = 2.0 * uy;
        break;
    }
    default: { /* rectangle */
        double fx = (x - p->a) * (x - p->c);
        double fy = (y - p->b) * (y - p->d);
        *v = fx * fy;
        *vx = (2.0 * x - p->a - p->c) * fy;
        *vy = fx * (2.0 * y - p->b - p->d);
        break;
    }
    }
}

/* Environment.describing: B = prod P_i and its gradient by the running product rule (Eq. 4.2) */
AN_MAYBE_UNUSED static void an_describing(const an_environment *env, double x, double y, double *b, double *bx, double *by)
{
    double B = 1.0, Bx = 0.0, By = 0.0;
    int i;
    for (i = 0; i < env->n; i++) {
        double v, vx, vy;
        an_primitive_evaluate(&env->p[i], x, y, &v, &vx, &vy);
        Bx = Bx * v + B * vx;
        By = By * v + B * vy;
        B = B * v;
    }
    *b = B;
    *bx = Bx;
    *by = By;
}

/* ------------------------------------------------------------------ ray casts (the sonar) */

typedef struct {
    int kind;               /* line, segment or circle (a rectangle is cast as its four walls) */
    int code;               /* surface code: 10 slot + wall */
    double a, b, c, d;
} an_caster;

/* environment.ray_circle: the range along the unit beam (dx, dy) from (x, y) to the circle (cx, cy, r),
 * inf if none; no finiteness test, the Python arithmetic as it is (the rays' and the learner's) */
AN_MAYBE_UNUSED static double an_ray_circle(double x, double y, double dx, double dy, double cx, double cy, double r)
{
    double ux = x - cx, uy = y - cy;
    double half_b = dx * ux + dy * uy;
    double c = ux * ux + uy * uy - r * r;
    double disc = half_b * half_b - c, root, t;
    if (disc < 0.0)
        return INFINITY;
    root = sqrt(disc);
    t = -half_b - root;
    if (t > 0.0)
        return t;
    t = -half_b + root;
    return t > 0.0 ? t : INFINITY;
}

/* distance along the unit direction (dx, dy) to the surface, inf if none ahead; a ray from a
 * non-finite point or along a non-finite direction hits nothing (the Python arithmetic gives inf
 * or NaN there too, never a hit) */
AN_MAYBE_UNUSED static double an_ray(const an_caster *s, double x, double y, double dx, double dy)
{
    if (!(isfinite(x) && isfinite(y) && isfinite(dx) && isfinite(dy)))
        return INFINITY;
    if (s->kind == AN_KIND_LINE) {
        double den = s->a * dx + s->b * dy, t;
        if (den == 0.0)
            return INFINITY;
        t = -(s->a * x + s->b * y + s->c) / den;
        return t > 0.0 ? t : INFINITY;
    }
    if (s->kind == AN_KIND_SEGMENT) {
        double ex = s->c - s->a, ey = s->d - s->b, den = dx * ey - dy * ex, wx, wy, t, u;
        if (den == 0.0)
            return INFINITY;
        wx = s->a - x;
        wy = s->b - y;
        t = (wx * ey - wy * ex) / den;
        u = (wx * dy - wy * dx) / den;
        return (t > 0.0 && 0.0 <= u && u <= 1.0) ? t : INFINITY;
    }
    return an_ray_circle(x, y, dx, dy, s->a, s->b, s->c);      /* circle */
}

AN_MAYBE_UNUSED static void an_add_caster(an_caster *out, int *n, int kind, int code, double a, double b, double c, double d)
{
    an_caster *s = &out[(*n)++];
    s->kind = kind;
    s->code = code;
    s->a = a;
    s->b = b;
    s->c = c;
    s->d = d;
}

/* surface_casters: a rectangle's walls in the order bottom, right, top, left with the codes of
 * App. C.E's flags 4, 1, 2, 3; every other primitive one caster, code 10 slot */
AN_MAYBE_UNUSED static int an_surface_casters(const an_environment *env, an_caster out[AN_SLOTS * 4])
{
    int i, n = 0;
    for (i = 0; i < env->n; i++) {
        const an_primitive *p = &env->p[i];
        int base = 10 * env->slot[i];
        if (p->kind == AN_KIND_RECTANGLE) {
            an_add_caster(out, &n, AN_KIND_SEGMENT, base + 4, p->a, p->b, p->c, p->b);
            an_add_caster(out, &n, AN_KIND_SEGMENT, base + 1, p->c, p->b, p->c, p->d);
            an_add_caster(out, &n, AN_KIND_SEGMENT, base + 2, p->c, p->d, p->a, p->d);
            an_add_caster(out, &n, AN_KIND_SEGMENT, base + 3, p->a, p->d, p->a, p->b);
        } else {
            an_add_caster(out, &n, p->kind, base, p->a, p->b, p->c, p->d);
        }
    }
    return n;
}
