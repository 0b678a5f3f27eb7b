/* Navigator FMU in C: the LMS estimator on the potential-function map (thesis Eq. 2.11-2.15,
 * App. C.B to C.D), the port of auvnav/navigator.py (LmsNavigator,
 * surface_weights) and auvnav/potential.py (Potential, TablePotential, map_bounds).
 *
 *   V = F(B / lambda),  F(z) = tanh(z / 2),  grad V = F'(B / lambda) grad B / lambda
 *   s_hat = p_hat + pdot Ts + T s,  c = -mu V(s_hat) grad V(s_hat) (.) w,  p_hat += Ts (pdot + c)
 *
 * Modes: 0 velocity measured (Eq. 2.11), 1 acceleration measured (Eq. 2.12: a velocity estimate
 * driven by the measured acceleration, gain mu2). Weightings: 0 plain [1, 1], 1 wall orientation
 * from consecutive tips, 2 orientation of the modeled surface nearest to the tip. A ping with
 * range 0 only dead-reckons. A NaN on any input holds the estimate for the step (AN_HOLD_ON_NAN).
 *
 * table = true: V, dV/dx, dV/dy on a grid over map_bounds, interpolated bilinearly, analytic
 * outside it, as TablePotential. The grid is computed here with the C library's exp and tanh at
 * each node; the Python FMU computes it with numpy's vectorised exp and tanh, which differ from
 * them in the last bit at some nodes (numpy picks SIMD code by CPU), so table mode agrees with the
 * Python FMU to rounding (1e-12 and better), not bit for bit. The analytic mode is bit for bit.
 *
 * learn_map = true: map learning (auvnav/mapping.py, thesis Ch. VI.C) in learner.h over the
 * features and fits of learn_features.h, learn_fitting.h, learn_cluster.h; the learned branch
 * of the update (LmsNavigator._learning, _local) is an_learning below.
 */

#define AN_HOLD_ON_NAN 1                        /* the instance holds the state on a NaN input */
#define AN_STEP_RULE AN_STEP_REFUSE             /* one ping per step: the gains are per ping (sample_period) */
/* the border point holds its value until the first return (held("tip_x") of the Python slave),
 * also through Initialization Mode: its first value is what the slave declares, the start of x0, y0 */
#define AN_START_VALUES(v) ((v)->r[AN_R_border_x] = AN_START_R_x0, (v)->r[AN_R_border_y] = AN_START_R_y0)

#define AN_WEIGHT_PLAIN 0
#define AN_WEIGHT_WALL 1
#define AN_WEIGHT_SURFACE 2
#define AN_MODE_VELOCITY 0
#define AN_MODE_ACCELERATION 1
#define AN_TABLE_MAX_NODES 20000000.0

#include "learn_fitting.h"
#include "learn_features.h"
#include "learn_cluster.h"
#include "learner.h"

/* what the table is computed from: a table is reused only for the same key */
typedef struct {
    an_environment env;
    double lam, step, margin, px, py;
} an_table_key;

typedef struct {
    an_table_key key;
    double x0, y0, step;
    long nx, ny;
    double *v, *vx, *vy;                        /* row-major, index i ny + j */
} an_table;

typedef struct {
    an_environment map;
    double lam, mu, mu2;
    int weighting, mode, use_table;
    int inertial;                               /* bearing_frame 1: the bearing input is inertial */
    an_table_key table_key;
    int nlines, ncircles;
    double lines[AN_SLOTS * 4][3];              /* (a, b, c) of every straight surface */
    double circles[AN_SLOTS][3];
    double x, y, vx, vy;
    double tip_x, tip_y;
    int has_prev;
    double prev_x, prev_y;
    double correction;
    long long pings;                            /* updates so far (LmsNavigator.pings) */
    int learn;                                  /* learn_map: the learner is in an_dyn */
    double learned[LM_NSLOT_VALUES];            /* learned_count and the learned[i] slots (learned_slots) */
} an_model;

typedef struct {
    an_table *table;
    lm_learner *learn;                          /* map learning (learn_map), NULL until first needed */
} an_dyn;

/* the outputs learned_count, learned[i].kind/a/b/c/d/sigma/count in the order of learned_slots */
#define AN_LEARNED_SLOT(i) AN_R_learned_##i##__kind, AN_R_learned_##i##__a, AN_R_learned_##i##__b, \
    AN_R_learned_##i##__c, AN_R_learned_##i##__d, AN_R_learned_##i##__sigma, AN_R_learned_##i##__count
static const int AN_LEARNED_VARS[LM_NSLOT_VALUES] = {
    AN_R_learned_count, AN_LEARNED_SLOT(1), AN_LEARNED_SLOT(2), AN_LEARNED_SLOT(3), AN_LEARNED_SLOT(4),
    AN_LEARNED_SLOT(5), AN_LEARNED_SLOT(6), AN_LEARNED_SLOT(7), AN_LEARNED_SLOT(8)};

/* two keys are the same when every value is the same double, bit for bit */
static int an_same_double(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

static int an_key_equal(const an_table_key *p, const an_table_key *q)
{
    int i;
    if (p->env.n != q->env.n || !an_same_double(p->lam, q->lam) || !an_same_double(p->step, q->step)
        || !an_same_double(p->margin, q->margin) || !an_same_double(p->px, q->px) || !an_same_double(p->py, q->py))
        return 0;
    for (i = 0; i < p->env.n; i++) {
        const an_primitive *a = &p->env.p[i], *b = &q->env.p[i];
        if (p->env.slot[i] != q->env.slot[i] || a->kind != b->kind || !an_same_double(a->a, b->a)
            || !an_same_double(a->b, b->b) || !an_same_double(a->c, b->c) || !an_same_double(a->d, b->d))
            return 0;
    }
    return 1;
}

/* inf - inf computed at run time (a compiler folds the constant expression into a NaN of its own
 * choosing): the NaN the arithmetic makes, so every NaN of an overflowed estimate is the same NaN
 * and the order of a product's operands (free to the compiler) cannot change its sign */
static double an_arithmetic_nan(void)
{
    volatile double inf = INFINITY;
    return inf - inf;
}

/* ------------------------------------------------------------------ potential */

static void an_potential(const an_model *m, double x, double y, double *v, double *gx, double *gy)
{
    double b, bx, by, z, e, k;
    an_describing(&m->map, x, y, &b, &bx, &by);
    z = b / m->lam;
    e = exp(-fabs(z));
    k = 2.0 * e / ((1.0 + e) * (1.0 + e)) / m->lam;
    *v = tanh(0.5 * z);
    *gx = k * bx;
    *gy = k * by;
}

static void an_table_free(an_table *t)
{
    if (t) {
        free(t->v);
        free(t->vx);
        free(t->vy);
        free(t);
    }
}

/* map_bounds: what a table of the map must cover (Python's min/max semantics kept) */
static void an_map_bounds(const an_table_key *key, double *bx0, double *bx1, double *by0, double *by1)
{
    double lines[AN_SLOTS][3];
    double lo_x = 0, hi_x = 0, lo_y = 0, hi_y = 0;
    int nl = 0, nx = 0, ny = 0, i, j;
    const an_environment *env = &key->env;
#define AN_PUSH(arr_lo, arr_hi, count, value) do { double v_ = (value); \
        if ((count) == 0) { arr_lo = v_; arr_hi = v_; } \
        else { if (v_ < arr_lo) arr_lo = v_; if (v_ > arr_hi) arr_hi = v_; } (count)++; } while (0)
    for (i = 0; i < env->n; i++) {
        const an_primitive *p = &env->p[i];
        if (p->kind == AN_KIND_RECTANGLE || p->kind == AN_KIND_SEGMENT) {
            AN_PUSH(lo_x, hi_x, nx, p->a);
            AN_PUSH(lo_x, hi_x, nx, p->c);
            AN_PUSH(lo_y, hi_y, ny, p->b);
            AN_PUSH(lo_y, hi_y, ny, p->d);
        } else if (p->kind == AN_KIND_CIRCLE) {
            AN_PUSH(lo_x, hi_x, nx, p->a - p->c);
            AN_PUSH(lo_x, hi_x, nx, p->a + p->c);
            AN_PUSH(lo_y, hi_y, ny, p->b - p->c);
            AN_PUSH(lo_y, hi_y, ny, p->b + p->c);
        }
        if (p->kind == AN_KIND_LINE) {
            lines[nl][0] = p->a;
            lines[nl][1] = p->b;
            lines[nl][2] = p->c;
            nl++;
        } else if (p->kind == AN_KIND_SEGMENT) {
            lines[nl][0] = p->nx;
            lines[nl][1] = p->ny;
            lines[nl][2] = -(p->nx * p->a + p->ny * p->b);
            nl++;
        }
    }
    for (i = 0; i < nl; i++) {
        for (j = i + 1; j < nl; j++) {
            double a1 = lines[i][0], b1 = lines[i][1], c1 = lines[i][2];
            double a2 = lines[j][0], b2 = lines[j][1], c2 = lines[j][2];
            double det = a1 * b2 - a2 * b1;
            if (fabs(det) > 1e-12) {
                AN_PUSH(lo_x, hi_x, nx, (b1 * c2 - b2 * c1) / det);
                AN_PUSH(lo_y, hi_y, ny, (a2 * c1 - a1 * c2) / det);
            }
        }
    }
    AN_PUSH(lo_x, hi_x, nx, key->px);
    AN_PUSH(lo_y, hi_y, ny, key->py);
    for (i = 0; i < nl; i++) {
        double a = lines[i][0], b = lines[i][1], c = lines[i][2];
        double k = (a * key->px + b * key->py + c) / (a * a + b * b);
        AN_PUSH(lo_x, hi_x, nx, key->px - k * a);
        AN_PUSH(lo_y, hi_y, ny, key->py - k * b);
    }
#undef AN_PUSH
    *bx0 = lo_x - key->margin;
    *bx1 = hi_x + key->margin;
    *by0 = lo_y - key->margin;
    *by1 = hi_y + key->margin;
}

/* TablePotential.for_map: the checks, then V, dV/dx, dV/dy at every node */
static int an_table_build(an_instance *inst, const an_model *m, an_table **out)
{
    const an_table_key *key = &m->table_key;
    double x0, x1, y0, y1, nxd, nyd;
    long nx, ny, i, j;
    an_table *t;
    *out = NULL;
    if (!(isfinite(key->margin) && key->margin >= 0.0))
        return an_fail(inst, "table_margin must be >= 0, got %s", AN_REPR(key->margin));
    an_map_bounds(key, &x0, &x1, &y0, &y1);
    if (!(isfinite(key->step) && key->step > 0.0))
        return an_fail(inst, "table_step must be > 0, got %s", AN_REPR(key->step));
    if (!(isfinite(x0) && isfinite(x1) && isfinite(y0) && isfinite(y1)) || !(x1 > x0 && y1 > y0))
        return an_fail(inst, "table bounds must be finite with x1 > x0, y1 > y0, got (%s, %s, %s, %s)",
                       AN_REPR(x0), AN_REPR(x1), AN_REPR(y0), AN_REPR(y1));
    nxd = ceil((x1 - x0) / key->step) + 1.0;
    nyd = ceil((y1 - y0) / key->step) + 1.0;
    if (nxd * nyd > AN_TABLE_MAX_NODES)
        return an_fail(inst, "table_step %s ft gives a %.0f x %.0f table over (%s, %s, %s, %s): too large",
                       AN_REPR(key->step), nxd, nyd, AN_REPR(x0), AN_REPR(x1), AN_REPR(y0), AN_REPR(y1));
    nx = (long)nxd;
    ny = (long)nyd;
    t = (an_table *)calloc(1, sizeof *t);
    if (t) {
        t->v = (double *)malloc((size_t)(nx * ny) * sizeof(double));
        t->vx = (double *)malloc((size_t)(nx * ny) * sizeof(double));
        t->vy = (double *)malloc((size_t)(nx * ny) * sizeof(double));
    }
    if (!t || !t->v || !t->vx || !t->vy) {
        an_table_free(t);
        return an_fail(inst, "cannot allocate the %ld x %ld potential table", nx, ny);
    }
    t->key = *key;
    t->x0 = x0;
    t->y0 = y0;
    t->step = key->step;
    t->nx = nx;
    t->ny = ny;
    for (i = 0; i < nx; i++) {
        double gx = x0 + key->step * (double)i;
        for (j = 0; j < ny; j++) {
            double gy = y0 + key->step * (double)j;
            long k = i * ny + j;
            an_potential(m, gx, gy, &t->v[k], &t->vx[k], &t->vy[k]);
        }
    }
    *out = t;
    return AN_OK;
}

/* the table of m->table_key in d: the one there if it has that key, else built anew */
static int an_table_ensure(an_instance *inst, const an_model *m, an_dyn *d)
{
    an_table *t;
    if (d->table && an_key_equal(&d->table->key, &m->table_key))
        return AN_OK;
    an_table_free(d->table);
    d->table = NULL;
    if (an_table_build(inst, m, &t) != AN_OK)
        return AN_FAIL;
    d->table = t;
    return AN_OK;
}

/* V and its gradient at the tip: from the table (bilinear) or analytic */
static int an_value_and_gradient(an_instance *inst, const an_model *m, const an_table *t, double x, double y,
                                 double *v, double *gx, double *gy)
{
    double u, w, fi, fj, fu, fw, w00, w01, w10, w11;
    long k00, k10;
    if (!m->use_table || !t) {
        an_potential(m, x, y, v, gx, gy);
        return AN_OK;
    }
    u = (x - t->x0) / t->step;
    w = (y - t->y0) / t->step;
    /* int(math.floor(.)) raises on NaN and infinities, u first */
    if (isnan(u) || (!isinf(u) && isnan(w)))
        return an_fail(inst, "ValueError: cannot convert float NaN to integer (table lookup at %s, %s)",
                       AN_REPR(x), AN_REPR(y));
    if (isinf(u) || isinf(w))
        return an_fail(inst, "OverflowError: cannot convert float infinity to integer (table lookup at %s, %s)",
                       AN_REPR(x), AN_REPR(y));
    fi = floor(u);
    fj = floor(w);
    if (!(0.0 <= fi && fi < (double)(t->nx - 1) && 0.0 <= fj && fj < (double)(t->ny - 1))) {
        an_potential(m, x, y, v, gx, gy);
        return AN_OK;
    }
    fu = u - fi;
    fw = w - fj;
    k00 = (long)fi * t->ny + (long)fj;
    k10 = k00 + t->ny;
    w00 = (1.0 - fu) * (1.0 - fw);
    w01 = (1.0 - fu) * fw;
    w10 = fu * (1.0 - fw);
    w11 = fu * fw;
    *v = w00 * t->v[k00] + w01 * t->v[k00 + 1] + w10 * t->v[k10] + w11 * t->v[k10 + 1];
    *gx = w00 * t->vx[k00] + w01 * t->vx[k00 + 1] + w10 * t->vx[k10] + w11 * t->vx[k10 + 1];
    *gy = w00 * t->vy[k00] + w01 * t->vy[k00 + 1] + w10 * t->vy[k10] + w11 * t->vy[k10 + 1];
    return AN_OK;
}

/* ------------------------------------------------------------------ surface weights */

static void an_surface_lists(an_model *m)
{
    int i;
    m->nlines = 0;
    m->ncircles = 0;
    for (i = 0; i < m->map.n; i++) {
        const an_primitive *p = &m->map.p[i];
        double (*l)[3] = m->lines;
        switch (p->kind) {
        case AN_KIND_LINE:
            l[m->nlines][0] = p->a; l[m->nlines][1] = p->b; l[m->nlines][2] = p->c; m->nlines++;
            break;
        case AN_KIND_SEGMENT:
            l[m->nlines][0] = p->nx; l[m->nlines][1] = p->ny; l[m->nlines][2] = -(p->nx * p->a + p->ny * p->b);
            m->nlines++;
            break;
        case AN_KIND_RECTANGLE:
            l[m->nlines][0] = 1.0; l[m->nlines][1] = 0.0; l[m->nlines][2] = -p->a; m->nlines++;
            l[m->nlines][0] = 1.0; l[m->nlines][1] = 0.0; l[m->nlines][2] = -p->c; m->nlines++;
            l[m->nlines][0] = 0.0; l[m->nlines][1] = 1.0; l[m->nlines][2] = -p->b; m->nlines++;
            l[m->nlines][0] = 0.0; l[m->nlines][1] = 1.0; l[m->nlines][2] = -p->d; m->nlines++;
            break;
        case AN_KIND_CIRCLE:
            m->circles[m->ncircles][0] = p->a; m->circles[m->ncircles][1] = p->b; m->circles[m->ncircles][2] = p->c;
            m->ncircles++;
            break;
        default:
            break;
        }
    }
}

/* WEIGHT_SURFACE: [sin o, cos o] of the modeled surface nearest to (x, y) */
static void an_surface_weight(const an_model *m, double x, double y, double *wx, double *wy)
{
    double best = INFINITY;
    int i;
    *wx = 1.0;
    *wy = 1.0;
    for (i = 0; i < m->nlines; i++) {
        double a = m->lines[i][0], b = m->lines[i][1], c = m->lines[i][2];
        double n = py_hypot(a, b);
        double d = fabs(a * x + b * y + c) / n;
        if (d < best) {
            best = d;
            *wx = fabs(a) / n;
            *wy = fabs(b) / n;
        }
    }
    for (i = 0; i < m->ncircles; i++) {
        double d = fabs(py_hypot(x - m->circles[i][0], y - m->circles[i][1]) - m->circles[i][2]);
        if (d < best) {
            best = d;
            *wx = sin(AN_PI / 4);       /* _QUARTER = math.sin(math.pi / 4) */
            *wy = *wx;
        }
    }
}

/* ------------------------------------------------------------------ the learned branch */

/* LmsNavigator._local: learned feature j's local correction (a segment's, or a circle's before
 * its normalization is known) with mu, and with mu2 in mode 1 */
static void an_local(const an_model *m, const lm_learner *L, int j, double tx, double ty, double *cx, double *cy,
                     double *c2x, double *c2y)
{
    lm_correction(L, j, tx, ty, m->mu, cx, cy);
    if (m->mode == AN_MODE_ACCELERATION)
        lm_correction(L, j, tx, ty, m->mu2, c2x, c2y);
    else
        *c2x = *c2y = 0.0;
}

/* LmsNavigator._learning: (cx, cy, c2x, c2y) of a ping with a return, map learning on: the
 * chart's V and grad V at the tip (with learned features, B once for them and the product's),
 * the learner's observe, then the correction it calls for: none off the chart; the product map's
 * with the learned circles as factors (a ping a learned circle explains with the surface weights
 * [sin 45 deg, sin 45 deg]); a learned segment's (or a circle's before its normalization) local
 * correction; else the chart's */
static int an_learning(an_instance *inst, an_model *m, an_dyn *d, double rng, double tx, double ty, double ox,
                       double oy, double cb, double sb, double wx, double wy, double *cx, double *cy, double *c2x,
                       double *c2y)
{
    lm_learner *L = d->learn;
    double v, gx, gy, z = 0.0, zx = 0.0, zy = 0.0, e, g, k;
    int have_b = 0, j;
    *cx = *cy = *c2x = *c2y = 0.0;
    if (L->nfeat && !m->use_table) {            /* Potential's squash inlined, B kept */
        double zl;
        an_describing(&m->map, tx, ty, &z, &zx, &zy);
        have_b = 1;
        zl = z / m->lam;
        e = exp(-fabs(zl));
        g = 2.0 * e / ((1.0 + e) * (1.0 + e)) / m->lam;
        v = tanh(0.5 * zl);
        gx = g * zx;
        gy = g * zy;
    } else if (an_value_and_gradient(inst, m, d->table, tx, ty, &v, &gx, &gy) != AN_OK) {
        return AN_FAIL;
    }
    if (lm_observe(inst, L, m->pings, ox, oy, rng, tx, ty, v, gx, gy, cb, sb, &j) != AN_OK)
        return AN_FAIL;
    if (j == LM_OFF_CHART)                      /* off the chart, nothing to correct on */
        return AN_OK;
    if (j >= L->nfeat)                          /* an index made stale by the clustering after it */
        return an_fail(inst, "IndexError: list index out of range (learned feature %d of %d)", j, L->nfeat);
    if (j < 0 || L->features[j].kind == AN_KIND_CIRCLE) {
        const double (*fac)[4];
        int nf = lm_factors(L, &fac), q;
        if (nf) {
            double lam = m->lam;
            if (j >= 0 && m->weighting == AN_WEIGHT_SURFACE)
                wx = wy = sin(AN_PI / 4);
            if (!have_b)
                an_describing(&m->map, tx, ty, &z, &zx, &zy);
            for (q = 0; q < nf; q++) {          /* the product rule */
                double ex = tx - fac[q][0], ey = ty - fac[q][1], s2 = fac[q][3];
                double f = (ex * ex + ey * ey - fac[q][2]) / s2;
                zx = zx * f + z * 2.0 * ex / s2;
                zy = zy * f + z * 2.0 * ey / s2;
                z = z * f;
            }
            z /= lam;
            e = exp(-fabs(z));
            g = 2.0 * e / ((1.0 + e) * (1.0 + e)) / lam;
            v = tanh(0.5 * z);
            gx = g * zx;
            gy = g * zy;
        } else if (j >= 0) {
            an_local(m, L, j, tx, ty, cx, cy, c2x, c2y);
            return AN_OK;
        }
    } else {
        an_local(m, L, j, tx, ty, cx, cy, c2x, c2y);
        return AN_OK;
    }
    if (m->mode == AN_MODE_ACCELERATION) {
        double k2 = -m->mu2 * v;
        *c2x = k2 * gx * wx;
        *c2y = k2 * gy * wy;
    }
    k = -m->mu * v;
    *cx = k * gx * wx;
    *cy = k * gy * wy;
    return AN_OK;
}

/* ------------------------------------------------------------------ FMU hooks */

static void model_publish(const an_model *m, an_values *v)
{
    int i;
    for (i = 0; i < LM_NSLOT_VALUES; i++)       /* learned_slots: empty (zeros) without learning */
        v->r[AN_LEARNED_VARS[i]] = m->learned[i];
    v->r[AN_R_x] = m->x;
    v->r[AN_R_y] = m->y;
    v->r[AN_R_correction] = m->correction;
    v->r[AN_R_vx] = m->vx;
    v->r[AN_R_vy] = m->vy;
    an_publish_held(v, AN_R_border_x, m->tip_x);  /* the border point holds until the first return */
    an_publish_held(v, AN_R_border_y, m->tip_y);
}

static int model_setup(an_instance *inst, const an_values *v, an_model *m, an_dyn *d)
{
    static const an_slot_vars map_vars = AN_SLOT_VARS(map);
    static const char *const gain_names[2] = {"mu", "mu2"};
    static const char *const start_names[4] = {"x0", "y0", "vx0", "vy0"};
    int i;
    double gains[2], starts[4];

    memset(m, 0, sizeof *m);
    if (an_environment_from_values(inst, "map", v, &map_vars, &m->map) != AN_OK)
        return AN_FAIL;
    /* map learning (LmsNavigator.from_parameters: the MapLearner before the potential) */
    if (v->b[AN_B_learn_map]) {
        const double learn[13] = {
            v->r[AN_R_learn_gate], v->r[AN_R_learn_gate_range], (double)v->i[AN_I_learn_buffer],
            (double)v->i[AN_I_learn_memory], v->r[AN_R_learn_link], (double)v->i[AN_I_learn_min_points],
            (double)v->i[AN_I_learn_min_scans], v->r[AN_R_learn_spread], (double)v->i[AN_I_learn_scan_pings],
            v->r[AN_R_learn_radius_max], v->r[AN_R_learn_fit_tol], (double)v->i[AN_I_learn_warmup],
            (double)v->i[AN_I_learn_retire]};
        if (!d->learn && !(d->learn = (lm_learner *)calloc(1, sizeof *d->learn)))
            return an_fail(inst, "map learning: cannot allocate its %lu bytes", (unsigned long)sizeof *d->learn);
        if (lm_setup(inst, d->learn, &m->map, learn) != AN_OK)
            return AN_FAIL;
        m->learn = 1;
    }
    /* Potential */
    m->lam = v->r[AN_R_lambda];
    if (!(isfinite(m->lam) && m->lam > 0.0))
        return an_fail(inst, "lambda must be > 0, got %s", AN_REPR(m->lam));
    /* TablePotential.for_map; the model says it has a table only once it is built */
    m->use_table = 0;
    memset(&m->table_key, 0, sizeof m->table_key);
    if (v->b[AN_B_table]) {
        m->table_key.env = m->map;
        m->table_key.lam = m->lam;
        m->table_key.step = v->r[AN_R_table_step];
        m->table_key.margin = v->r[AN_R_table_margin];
        m->table_key.px = v->r[AN_R_x0];
        m->table_key.py = v->r[AN_R_y0];
        if (an_table_ensure(inst, m, d) != AN_OK)
            return AN_FAIL;
        m->use_table = 1;
    }
    /* LmsNavigator */
    m->mu = v->r[AN_R_mu];
    m->mu2 = v->r[AN_R_mu2];
    gains[0] = m->mu;
    gains[1] = m->mu2;
    for (i = 0; i < 2; i++)
        if (!(isfinite(gains[i]) && gains[i] >= 0.0))
            return an_fail(inst, "%s must be >= 0, got %s", gain_names[i], AN_REPR(gains[i]));
    m->weighting = v->i[AN_I_weighting];
    if (m->weighting != AN_WEIGHT_PLAIN && m->weighting != AN_WEIGHT_WALL && m->weighting != AN_WEIGHT_SURFACE)
        return an_fail(inst, "weighting must be 0 (plain), 1 (wall orientation) or 2 (surface orientation), got %d",
                       m->weighting);
    m->mode = v->i[AN_I_mode];
    if (v->i[AN_I_bearing_frame] != 0 && v->i[AN_I_bearing_frame] != 1)
        return an_fail(inst, "bearing_frame must be 0 (body axes) or 1 (inertial axes), got %d", v->i[AN_I_bearing_frame]);
    m->inertial = v->i[AN_I_bearing_frame] == 1;
    if (m->mode != AN_MODE_VELOCITY && m->mode != AN_MODE_ACCELERATION)
        return an_fail(inst, "mode must be 0 (velocity measured) or 1 (acceleration measured), got %d", m->mode);
    starts[0] = v->r[AN_R_x0];
    starts[1] = v->r[AN_R_y0];
    starts[2] = v->r[AN_R_vx0];
    starts[3] = v->r[AN_R_vy0];
    for (i = 0; i < 4; i++)
        if (!isfinite(starts[i]))
            return an_fail(inst, "%s must be finite, got %s", start_names[i], AN_REPR(starts[i]));
    if (m->weighting == AN_WEIGHT_SURFACE)
        an_surface_lists(m);
    m->x = starts[0];
    m->y = starts[1];
    m->vx = starts[2];
    m->vy = starts[3];
    m->tip_x = NAN;
    m->tip_y = NAN;
    m->has_prev = 0;
    m->correction = 0.0;
    return AN_OK;
}

static int model_step(an_instance *inst, an_values *v, an_model *m, an_dyn *d, double t, double dt)
{
    double rng = v->r[AN_R_range], bearing = v->r[AN_R_bearing];
    double speed = v->r[AN_R_speed], heading = v->r[AN_R_heading];
    double acceleration = v->r[AN_R_acceleration], acceleration_lateral = v->r[AN_R_acceleration_lateral];
    double h, ch, sh, vx, vy, cx = 0.0, cy = 0.0, c2x = 0.0, c2y = 0.0;
    (void)t;
    m->pings += 1;
    h = py_radians(heading);
    if (isinf(h))                               /* math.cos raises on an infinite angle */
        return an_fail(inst, "ValueError: math domain error (heading %s deg)", AN_REPR(heading));
    ch = cos(h);
    sh = sin(h);
    if (m->mode == AN_MODE_VELOCITY) {
        vx = speed * ch;
        vy = speed * sh;
    } else {
        vx = m->vx;
        vy = m->vy;
    }
    if (rng > 0.0) {
        double b = m->inertial ? py_radians(bearing) : h + py_radians(bearing), tx, ty, wx, wy, pv = 0.0, gx = 0.0,
               gy = 0.0, k, cb, sb, ox, oy;
        if (isinf(b))
            return an_fail(inst, "ValueError: math domain error (bearing %s deg)", AN_REPR(bearing));
        cb = cos(b);
        sb = sin(b);
        ox = m->x + vx * dt;                    /* the ping's dead-reckoned viewpoint */
        oy = m->y + vy * dt;
        tx = ox + rng * cb;
        ty = oy + rng * sb;
        m->tip_x = tx;
        m->tip_y = ty;
        if (m->weighting == AN_WEIGHT_WALL) {
            int had_prev = m->has_prev;
            double px = m->prev_x, py = m->prev_y;
            m->has_prev = 1;
            m->prev_x = tx;
            m->prev_y = ty;
            if (!had_prev) {
                wx = wy = 0.0;              /* the first return has no previous tip */
            } else {
                double a = py_atan2(fabs(ty - py), fabs(tx - px));
                if (isnan(a)) {             /* a NaN tip: the arithmetic's NaN (_ARITHMETIC_NAN) */
                    wx = wy = an_arithmetic_nan();
                } else {
                    wx = sin(a);
                    wy = cos(a);
                }
            }
        } else if (m->weighting == AN_WEIGHT_SURFACE) {
            an_surface_weight(m, tx, ty, &wx, &wy);
        } else {
            wx = wy = 1.0;
        }
        if (m->learn) {
            if (an_learning(inst, m, d, rng, tx, ty, ox, oy, cb, sb, wx, wy, &cx, &cy, &c2x, &c2y) != AN_OK)
                return AN_FAIL;
        } else {
            if (an_value_and_gradient(inst, m, d->table, tx, ty, &pv, &gx, &gy) != AN_OK)
                return AN_FAIL;
            if (m->mode == AN_MODE_ACCELERATION) {
                double k2 = -m->mu2 * pv;
                c2x = k2 * gx * wx;
                c2y = k2 * gy * wy;
            }
            k = -m->mu * pv;
            cx = k * gx * wx;
            cy = k * gy * wy;
        }
    }
    if (m->mode == AN_MODE_ACCELERATION) {
        double ax = acceleration * ch - acceleration_lateral * sh;
        double ay = acceleration * sh + acceleration_lateral * ch;
        vx = m->vx = vx + dt * (ax + c2x);
        vy = m->vy = vy + dt * (ay + c2y);
    } else {
        m->vx = vx;
        m->vy = vy;
    }
    m->correction = py_hypot(cx, cy);
    m->x += dt * (vx + cx);
    m->y += dt * (vy + cy);
    if (m->learn && d->learn->dirty) {
        lm_slots(d->learn, m->learned);
        d->learn->dirty = 0;
    }
    return AN_OK;
}

static void model_free(an_dyn *d)
{
    an_table_free(d->table);
    d->table = NULL;
    free(d->learn);
    d->learn = NULL;
}

/* the table is not part of an FMU state: it follows from the parameters, so a restored state
 * gets the table of its own parameters (rebuilt only if they differ from the current one's).
 * The learner is (learn_map): its evidence, features, border points and running means */
static size_t model_dyn_bytes(const an_model *m, const an_dyn *d)
{
    return m->learn && d->learn ? sizeof *d->learn : 0;
}
static void model_dyn_save(const an_model *m, const an_dyn *d, unsigned char *out)
{
    if (m->learn && d->learn)
        memcpy(out, d->learn, sizeof *d->learn);
}
static int model_dyn_load(an_instance *inst, const an_model *m, an_dyn *d, const unsigned char *in, size_t n)
{
    if (n != (m->learn ? sizeof(lm_learner) : 0))
        return an_fail(inst, "FMU state: unexpected %lu bytes of navigator data", (unsigned long)n);
    if (m->learn) {
        lm_learner *L = d->learn ? d->learn : (lm_learner *)malloc(sizeof *L);
        if (!L)
            return an_fail(inst, "FMU state: cannot allocate the map learner's %lu bytes", (unsigned long)n);
        d->learn = L;
        memcpy(L, in, n);
        if (!lm_valid(L))
            return an_fail(inst, "FMU state: the map learner's data is not valid");
        lm_restored(L);
    }
    return m->use_table ? an_table_ensure(inst, m, d) : AN_OK;
}

/* a state from a host (deserialized) must keep every count in range */
static int model_state_valid(const an_model *m)
{
    return m->map.n >= 0 && m->map.n <= AN_SLOTS && m->table_key.env.n >= 0 && m->table_key.env.n <= AN_SLOTS
           && m->nlines >= 0 && m->nlines <= AN_SLOTS * 4 && m->ncircles >= 0 && m->ncircles <= AN_SLOTS
           && (m->learn == 0 || m->learn == 1);
}
