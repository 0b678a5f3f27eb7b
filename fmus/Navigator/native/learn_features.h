/* Learned features and the chart's ray cast for the map learning: the C port of
 * auvnav/features.py (thesis Ch. VI.C; the equations in auvnav/mapping.py), operation for
 * operation. Included by navigator.c after environment.c and learn_fitting.h.
 *
 * an_feature is plain data (no pointers): an FMU state copies it with memcpy; after copying
 * values into one from elsewhere, an_feature_cache() restores the segment's cached values
 * (Feature.from_state).
 */
#ifndef AN_FEATURES_H
#define AN_FEATURES_H

/* features.FEATURE_POINTS, SLOTS, RADIUS_PRIOR, SIGMA_MAX, CENTROID_SLACK (ARC_MIN: an_arc_min()) */
#define AN_FEATURE_POINTS 160
#define AN_LEARN_SLOTS 8
#define AN_RADIUS_PRIOR_R0 0.3
#define AN_RADIUS_PRIOR_S0 0.15
#define AN_SIGMA_MAX 0.25
#define AN_CENTROID_SLACK 0.3

/* one caster of _chart_casters: 'l' (a, b, c, hypot(a, b)), 's' (x1, y1, ex, ey, ex^2 + ey^2),
 * 'c' (cx, cy, r) in v[] */
typedef struct {
    char kind;
    double v[5];
} an_chart_caster;

/* _chart_casters(environment): a rectangle as its four walls (bottom, right, top, left) */
typedef struct {
    int n;
    an_chart_caster c[AN_SLOTS * 4];
} an_chart;

/* Feature: a learned circle (kind AN_KIND_CIRCLE: centre (a, b), radius c) or wall segment
 * (AN_KIND_SEGMENT: (a, b)-(c, d)) with its kept points: px, py, pr hold n <= AN_FEATURE_POINTS
 * values in the order of the Python lists (a ring once full: support() writes at count % 160) */
typedef struct {
    int kind;
    double a, b, c, d;
    double sigma;
    int n;
    int fitted;                     /* the kept points the values were fitted on (the latest fit's) */
    double px[AN_FEATURE_POINTS], py[AN_FEATURE_POINTS], pr[AN_FEATURE_POINTS];
    double noise;
    long long count, misses, miss_first, fresh, first_ping, learned_ping;
    double ex, ey, l2, nx, ny;      /* segment only (_cache): c - a, d - b, ex^2 + ey^2, unit normal */
} an_feature;

AN_MAYBE_UNUSED static void an_chart_casters(const an_environment *env, an_chart *out);
/* chart_ray(casters, ox, oy, dx, dy): range to the first charted surface (inf if none) */
AN_MAYBE_UNUSED static double an_chart_ray(const an_chart *chart, double ox, double oy, double dx, double dy);
/* chart_distance(casters, x, y) */
AN_MAYBE_UNUSED static double an_chart_distance(const an_chart *chart, double x, double y);
/* point_sigma(ranges, noise) into out[n]; AN_FIT_RAISE where Python's ** overflows */
AN_MAYBE_UNUSED static int an_point_sigma(const double *ranges, int n, double noise, double *out);
/* _centre_sigma(cov) */
AN_MAYBE_UNUSED static double an_centre_sigma(const double cov[3][3]);
/* plausible_circle(x, y, cx, cy, r, sigma, radius_max): 1 or 0 (AN_FIT_RAISE: no memory) */
AN_MAYBE_UNUSED static int an_plausible_circle(const double *x, const double *y, int n, double cx, double cy, double r, double sigma,
                               double radius_max);
/* math.radians(30.0) */
AN_MAYBE_UNUSED static double an_arc_min(void);

/* Feature(kind, (a, b, c, d), sigma, x, y, ranges, noise, first_ping, ping): the last
 * AN_FEATURE_POINTS of the n points kept, count = n. AN_FIT_RAISE where Python raises (a segment
 * of zero length: ZeroDivisionError in _cache) */
AN_MAYBE_UNUSED static int an_feature_init(an_feature *f, int kind, double a, double b, double c, double d, double sigma,
                           const double *x, const double *y, const double *ranges, int n, double noise,
                           long long first_ping, long long ping);
/* Feature._cache(): AN_FIT_RAISE on a segment of zero length */
AN_MAYBE_UNUSED static int an_feature_cache(an_feature *f);
/* Feature.ray: the range along the beam (inf if none); *central whether it crosses centrally */
AN_MAYBE_UNUSED static double an_feature_ray(const an_feature *f, double ox, double oy, double dx, double dy, int *central);
AN_MAYBE_UNUSED static double an_feature_distance(const an_feature *f, double x, double y);
/* Feature.signed_distance: d, and its unit gradient (*nx, *ny) */
AN_MAYBE_UNUSED static double an_feature_signed_distance(const an_feature *f, double x, double y, double *nx, double *ny);
AN_MAYBE_UNUSED static void an_feature_support(an_feature *f, double x, double y, double rng);
/* Feature.refit(radius_max): 1 refitted, 0 kept its values, AN_FIT_RAISE */
AN_MAYBE_UNUSED static int an_feature_refit(an_feature *f, double radius_max);
AN_MAYBE_UNUSED static int an_feature_overlaps(const an_feature *f, const an_feature *g, double link);
/* Feature.slots(): (kind, a, b, c, d or 0, sigma, count): v[0..4] = a, b, c, d', sigma */
AN_MAYBE_UNUSED static void an_feature_slots(const an_feature *f, int *kind, double v[5], long long *count);

/* ------------------------------------------------------------------ the chart */

AN_MAYBE_UNUSED static void an_chart_add(an_chart *out, char kind, double v0, double v1, double v2, double v3, double v4)
{
    an_chart_caster *c = &out->c[out->n++];
    c->kind = kind;
    c->v[0] = v0;
    c->v[1] = v1;
    c->v[2] = v2;
    c->v[3] = v3;
    c->v[4] = v4;
}

AN_MAYBE_UNUSED static void an_chart_segment(an_chart *out, double x1, double y1, double x2, double y2)
{
    double ex = x2 - x1, ey = y2 - y1;
    an_chart_add(out, 's', x1, y1, ex, ey, ex * ex + ey * ey);
}

AN_MAYBE_UNUSED static void an_chart_casters(const an_environment *env, an_chart *out)
{
    int i;
    out->n = 0;
    for (i = 0; i < env->n; i++) {
        const an_primitive *p = &env->p[i];
        switch (p->kind) {
        case AN_KIND_RECTANGLE:     /* Rectangle.walls(): bottom, right, top, left */
            an_chart_segment(out, p->a, p->b, p->c, p->b);
            an_chart_segment(out, p->c, p->b, p->c, p->d);
            an_chart_segment(out, p->c, p->d, p->a, p->d);
            an_chart_segment(out, p->a, p->d, p->a, p->b);
            break;
        case AN_KIND_LINE:
            an_chart_add(out, 'l', p->a, p->b, p->c, py_hypot(p->a, p->b), 0.0);
            break;
        case AN_KIND_SEGMENT:
            an_chart_segment(out, p->a, p->b, p->c, p->d);
            break;
        case AN_KIND_CIRCLE:
            an_chart_add(out, 'c', p->a, p->b, p->c, 0.0, 0.0);
            break;
        default:
            break;
        }
    }
}

AN_MAYBE_UNUSED static double an_chart_ray(const an_chart *chart, double ox, double oy, double dx, double dy)
{
    double best = INFINITY;
    int i;
    for (i = 0; i < chart->n; i++) {
        const an_chart_caster *c = &chart->c[i];
        double t;
        if (c->kind == 's') {
            double ex = c->v[2], ey = c->v[3], den = dx * ey - dy * ex, wx, wy;
            if (den == 0.0)
                continue;
            wx = c->v[0] - ox;
            wy = c->v[1] - oy;
            t = (wx * ey - wy * ex) / den;
            if (0.0 < t && t < best) {
                double u = (wx * dy - wy * dx) / den;
                if (0.0 <= u && u <= 1.0)
                    best = t;
            }
            continue;
        }
        if (c->kind == 'l') {
            double den = c->v[0] * dx + c->v[1] * dy;
            t = den != 0.0 ? -(c->v[0] * ox + c->v[1] * oy + c->v[2]) / den : INFINITY;
            if (t <= 0.0)
                t = INFINITY;
        } else {
            t = an_ray_circle(ox, oy, dx, dy, c->v[0], c->v[1], c->v[2]);
        }
        if (t < best)
            best = t;
    }
    return best;
}

/* _segment_distance (l2 > 0: a chart's or a feature's segment) */
AN_MAYBE_UNUSED static double an_segment_distance(double x, double y, double x1, double y1, double ex, double ey, double l2)
{
    double u = ((x - x1) * ex + (y - y1) * ey) / l2;
    u = u < 0.0 ? 0.0 : (u > 1.0 ? 1.0 : u);
    return py_hypot(x - x1 - u * ex, y - y1 - u * ey);
}

AN_MAYBE_UNUSED static double an_chart_distance(const an_chart *chart, double x, double y)
{
    double best = INFINITY;
    int i;
    for (i = 0; i < chart->n; i++) {
        const an_chart_caster *c = &chart->c[i];
        double d;
        if (c->kind == 's')
            d = an_segment_distance(x, y, c->v[0], c->v[1], c->v[2], c->v[3], c->v[4]);
        else if (c->kind == 'l')
            d = fabs(c->v[0] * x + c->v[1] * y + c->v[2]) / c->v[3];
        else
            d = fabs(py_hypot(x - c->v[0], y - c->v[1]) - c->v[2]);
        if (d < best)
            best = d;
    }
    return best;
}

/* ------------------------------------------------------------------ plausibility, noise */

AN_MAYBE_UNUSED static double an_arc_min(void) { return py_radians(30.0); }

AN_MAYBE_UNUSED static int an_point_sigma(const double *ranges, int n, double noise, double *out)
{
    int raise = 0, k;
    double base = an_pysquare(0.03, &raise);
    for (k = 0; k < n; k++)
        out[k] = sqrt(base + an_pysquare(noise * ranges[k], &raise));
    return raise ? AN_FIT_RAISE : AN_FIT_OK;
}

AN_MAYBE_UNUSED static double an_centre_sigma(const double cov[3][3])
{
    double vx, vy;
    double lam = an_sym2_eig(cov[0][0], 0.5 * (cov[0][1] + cov[1][0]), cov[1][1], &vx, &vy);
    return sqrt(an_pymax(lam, 0.0));
}

AN_MAYBE_UNUSED static int an_plausible_circle(const double *x, const double *y, int n, double cx, double cy, double r, double sigma,
                               double radius_max)
{
    double *ang, spread;
    int k, rc;
    if (!(0.0 < r && r <= radius_max && sigma <= AN_SIGMA_MAX))
        return 0;
    if (py_hypot(an_np_mean(x, n, 1) - cx, an_np_mean(y, n, 1) - cy) > r + AN_CENTROID_SLACK)
        return 0;
    ang = an_scratch(n);
    if (!ang)
        return AN_FIT_RAISE;
    for (k = 0; k < n; k++)
        ang[k] = atan2(y[k] - cy, x[k] - cx);        /* np.arctan2: the C library's atan2 */
    rc = an_circular_spread(ang, n, &spread);
    free(ang);
    if (rc != AN_FIT_OK)
        return rc;
    return spread >= an_arc_min();
}

/* ------------------------------------------------------------------ learned features */

AN_MAYBE_UNUSED static int an_feature_cache(an_feature *f)
{
    if (f->kind == AN_KIND_SEGMENT) {
        double nn;
        f->ex = f->c - f->a;
        f->ey = f->d - f->b;
        f->l2 = f->ex * f->ex + f->ey * f->ey;
        nn = sqrt(f->l2);
        if (nn == 0.0)
            return AN_FIT_RAISE;        /* -ey / 0.0: ZeroDivisionError */
        f->nx = -f->ey / nn;
        f->ny = f->ex / nn;
    }
    return AN_FIT_OK;
}

AN_MAYBE_UNUSED static int an_feature_init(an_feature *f, int kind, double a, double b, double c, double d, double sigma,
                           const double *x, const double *y, const double *ranges, int n, double noise,
                           long long first_ping, long long ping)
{
    int skip = n > AN_FEATURE_POINTS ? n - AN_FEATURE_POINTS : 0;
    memset(f, 0, sizeof *f);
    f->kind = kind;
    f->a = a;
    f->b = b;
    f->c = c;
    f->d = d;
    f->sigma = sigma;
    f->n = n - skip;
    f->fitted = f->n;
    memcpy(f->px, x + skip, sizeof(double) * (size_t)f->n);
    memcpy(f->py, y + skip, sizeof(double) * (size_t)f->n);
    memcpy(f->pr, ranges + skip, sizeof(double) * (size_t)f->n);
    f->noise = noise;
    f->count = n;
    f->misses = 0;
    f->miss_first = -1;
    f->fresh = 0;
    f->first_ping = first_ping;
    f->learned_ping = ping;
    return an_feature_cache(f);
}

AN_MAYBE_UNUSED static double an_feature_ray(const an_feature *f, double ox, double oy, double dx, double dy, int *central)
{
    if (f->kind == AN_KIND_CIRCLE) {
        double t, off;
        if (py_hypot(ox - f->a, oy - f->b) <= f->c) {
            *central = 0;           /* the viewpoint inside the learned circle predicts nothing */
            return INFINITY;
        }
        t = an_ray_circle(ox, oy, dx, dy, f->a, f->b, f->c);
        if (t == INFINITY) {
            *central = 0;
            return t;
        }
        off = fabs((f->a - ox) * dy - (f->b - oy) * dx);
        *central = off < 0.5 * f->c;
        return t;
    } else {                        /* _ray_segment */
        double den = dx * f->ey - dy * f->ex, wx, wy, t, u;
        if (den == 0.0) {
            *central = 0;           /* u = 0.0 */
            return INFINITY;
        }
        wx = f->a - ox;
        wy = f->b - oy;
        t = (wx * f->ey - wy * f->ex) / den;
        u = (wx * dy - wy * dx) / den;
        *central = 0.15 <= u && u <= 0.85;
        return (t > 0.0 && 0.0 <= u && u <= 1.0) ? t : INFINITY;
    }
}

AN_MAYBE_UNUSED static double an_feature_distance(const an_feature *f, double x, double y)
{
    if (f->kind == AN_KIND_CIRCLE)
        return fabs(py_hypot(x - f->a, y - f->b) - f->c);
    return an_segment_distance(x, y, f->a, f->b, f->ex, f->ey, f->l2);
}

AN_MAYBE_UNUSED static double an_feature_signed_distance(const an_feature *f, double x, double y, double *nx, double *ny)
{
    if (f->kind == AN_KIND_CIRCLE) {
        double ux = x - f->a, uy = y - f->b, rho = py_hypot(ux, uy);
        if (rho == 0.0) {
            *nx = 0.0;
            *ny = 0.0;
            return -f->c;
        }
        *nx = ux / rho;
        *ny = uy / rho;
        return rho - f->c;
    }
    *nx = f->nx;
    *ny = f->ny;
    return f->nx * (x - f->a) + f->ny * (y - f->b);
}

AN_MAYBE_UNUSED static void an_feature_support(an_feature *f, double x, double y, double rng)
{
    f->count += 1;
    f->misses = 0;
    f->fresh += 1;
    if (f->n < AN_FEATURE_POINTS) {
        f->px[f->n] = x;
        f->py[f->n] = y;
        f->pr[f->n] = rng;
        f->n++;
    } else {
        long long k = f->count % AN_FEATURE_POINTS;     /* count >= 1: C's % is Python's */
        f->px[k] = x;
        f->py[k] = y;
        f->pr[k] = rng;
    }
}

AN_MAYBE_UNUSED static int an_feature_refit(an_feature *f, double radius_max)
{
    f->fresh = 0;
    if (f->kind == AN_KIND_CIRCLE) {
        static const double radius_prior[2] = {AN_RADIUS_PRIOR_R0, AN_RADIUS_PRIOR_S0};
        double sig[AN_FEATURE_POINTS], start[3];
        int attempt, values_first;
        if (an_point_sigma(f->pr, f->n, f->noise, sig) != AN_FIT_OK)
            return AN_FIT_RAISE;
        start[0] = f->a;
        start[1] = f->b;
        start[2] = f->c;
        /* from its values when they were fitted on half the kept points or more, else afresh
         * (Kasa) first; the other start if that fit fails or is not plausible */
        values_first = 2 * f->fitted >= f->n;
        for (attempt = 0; attempt < 2; attempt++) {
            an_circle_fit fit;
            double sigma;
            int rc = an_fit_circle(f->px, f->py, f->n, (attempt == 0) == values_first ? start : NULL, 12, sig,
                                   radius_prior, &fit);
            if (rc == AN_FIT_RAISE)
                return rc;
            if (rc == AN_FIT_NONE)
                continue;
            sigma = an_centre_sigma((const double (*)[3])fit.cov);
            rc = an_plausible_circle(f->px, f->py, f->n, fit.cx, fit.cy, fit.r, sigma, radius_max);
            if (rc == AN_FIT_RAISE)
                return rc;
            if (rc) {
                f->a = fit.cx;
                f->b = fit.cy;
                f->c = fit.r;
                f->sigma = sigma;
                f->fitted = f->n;
                return 1;
            }
        }
        return 0;
    } else {
        an_segment_fit fit;
        int rc = an_fit_segment(f->px, f->py, f->n, NULL, &fit);
        if (rc != AN_FIT_OK)
            return rc == AN_FIT_RAISE ? rc : 0;
        f->a = fit.x1;
        f->b = fit.y1;
        f->c = fit.x2;
        f->d = fit.y2;
        f->sigma = fit.sigma;
        f->fitted = f->n;
        return an_feature_cache(f) == AN_FIT_OK ? 1 : AN_FIT_RAISE;
    }
}

AN_MAYBE_UNUSED static int an_feature_overlaps(const an_feature *f, const an_feature *g, double link)
{
    double ends[3][2], best;
    int k;
    if (f->kind != g->kind)
        return 0;
    if (f->kind == AN_KIND_CIRCLE)
        return py_hypot(f->a - g->a, f->b - g->b) < f->c + g->c + link;
    if (fabs(f->nx * g->ny - f->ny * g->nx) > sin(py_radians(15.0)))
        return 0;
    ends[0][0] = g->a, ends[0][1] = g->b;
    ends[1][0] = g->c, ends[1][1] = g->d;
    ends[2][0] = 0.5 * (g->a + g->c), ends[2][1] = 0.5 * (g->b + g->d);
    best = an_feature_distance(f, ends[0][0], ends[0][1]);
    for (k = 1; k < 3; k++)
        best = an_pymin(best, an_feature_distance(f, ends[k][0], ends[k][1]));
    return best < link;
}

AN_MAYBE_UNUSED static void an_feature_slots(const an_feature *f, int *kind, double v[5], long long *count)
{
    *kind = f->kind;
    v[0] = f->a;
    v[1] = f->b;
    v[2] = f->c;
    v[3] = f->kind == AN_KIND_SEGMENT ? f->d : 0.0;
    v[4] = f->sigma;
    *count = f->count;
}

#endif
