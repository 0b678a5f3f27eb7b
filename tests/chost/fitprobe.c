/* The map learning's fits in C (fmus/Navigator/native/learn_fitting.h, learn_features.h, learn_cluster.h) as a
 * plain shared library, so tests/test_native_fitting.py can call them through ctypes and compare
 * them with auvnav/fitting.py, features.py and promotion.py bit for bit. Compiled at test time
 * with the FMUs' flags (and once with AddressSanitizer and UBSan). A feature crosses as an array
 * of FP_STATE doubles (fp_feature_put / fp_feature_get: the layout below). */

#define AN_NREAL 1
#define AN_NINT 1
#define AN_NBOOL 1
#include "auvnav_native.h"
#include "pymath.c"

struct an_instance {
    int unused;
};

static int an_fail(an_instance *inst, const char *fmt, ...)
{
    (void)inst;
    (void)fmt;
    return AN_FAIL;
}

AN_MAYBE_UNUSED static void an_warn(an_instance *inst, const char *fmt, ...)
{
    (void)inst;
    (void)fmt;
}

AN_MAYBE_UNUSED static double an_start_time(const an_instance *inst)
{
    (void)inst;
    return 0.0;
}

AN_MAYBE_UNUSED static const char *an_resources(const an_instance *inst)
{
    (void)inst;
    return "";
}

#include "environment.c"
#include "learn_fitting.h"
#include "learn_features.h"
#include "learn_cluster.h"

#if defined(__GNUC__)
#define PROBE __attribute__((visibility("default")))
#else
#define PROBE
#endif

/* a feature as doubles: kind a b c d sigma n noise count misses miss_first fresh first_ping
 * learned_ping fitted (15), px, py, pr (3 x AN_FEATURE_POINTS), ex ey l2 nx ny (5) */
#define FP_HEAD 15
#define FP_STATE (FP_HEAD + 3 * AN_FEATURE_POINTS + 5)

PROBE int fp_state_size(void) { return FP_STATE; }
PROBE int fp_feature_points(void) { return AN_FEATURE_POINTS; }

static void fp_get(const an_feature *f, double *s)
{
    s[0] = f->kind, s[1] = f->a, s[2] = f->b, s[3] = f->c, s[4] = f->d, s[5] = f->sigma, s[6] = f->n;
    s[7] = f->noise, s[8] = (double)f->count, s[9] = (double)f->misses, s[10] = (double)f->miss_first;
    s[11] = (double)f->fresh, s[12] = (double)f->first_ping, s[13] = (double)f->learned_ping;
    s[14] = f->fitted;
    memcpy(s + FP_HEAD, f->px, sizeof f->px);
    memcpy(s + FP_HEAD + AN_FEATURE_POINTS, f->py, sizeof f->py);
    memcpy(s + FP_HEAD + 2 * AN_FEATURE_POINTS, f->pr, sizeof f->pr);
    s[FP_STATE - 5] = f->ex, s[FP_STATE - 4] = f->ey, s[FP_STATE - 3] = f->l2, s[FP_STATE - 2] = f->nx;
    s[FP_STATE - 1] = f->ny;
}

/* Feature.from_state: AN_FIT_RAISE where _cache raises */
static int fp_put(an_feature *f, const double *s)
{
    memset(f, 0, sizeof *f);
    f->kind = (int)s[0], f->a = s[1], f->b = s[2], f->c = s[3], f->d = s[4], f->sigma = s[5], f->n = (int)s[6];
    f->noise = s[7], f->count = (long long)s[8], f->misses = (long long)s[9], f->miss_first = (long long)s[10];
    f->fresh = (long long)s[11], f->first_ping = (long long)s[12], f->learned_ping = (long long)s[13];
    f->fitted = (int)s[14];
    memcpy(f->px, s + FP_HEAD, sizeof f->px);
    memcpy(f->py, s + FP_HEAD + AN_FEATURE_POINTS, sizeof f->py);
    memcpy(f->pr, s + FP_HEAD + 2 * AN_FEATURE_POINTS, sizeof f->pr);
    return an_feature_cache(f);
}

PROBE int fp_sort(long n, double *v) { return an_pysort(v, n); }
PROBE double fp_median(int n, double *v) { return an_median(v, n); }
PROBE int fp_robust_scale(int n, const double *e, double *out) { return an_robust_scale(e, n, out); }
PROBE double fp_np_sum(long n, const double *a, long stride) { return an_np_sum(a, n, stride); }
PROBE double fp_np_mean(long n, const double *a, long stride) { return an_np_mean(a, n, stride); }
PROBE double fp_np_median(int n, double *v) { return an_np_median(v, n); }

PROBE void fp_sym2_eig(double sxx, double sxy, double syy, double *out)
{
    out[0] = an_sym2_eig(sxx, sxy, syy, &out[1], &out[2]);
}

/* out: cx cy r scale cov (row-major 9) */
PROBE int fp_fit_circle(int n, const double *x, const double *y, const double *start, int iterations,
                        const double *sigma, const double *radius_prior, double *out)
{
    an_circle_fit fit;
    int rc = an_fit_circle(x, y, n, start, iterations, sigma, radius_prior, &fit), i, j;
    if (rc == AN_FIT_OK) {
        out[0] = fit.cx, out[1] = fit.cy, out[2] = fit.r, out[3] = fit.scale;
        for (i = 0; i < 3; i++)
            for (j = 0; j < 3; j++)
                out[4 + 3 * i + j] = fit.cov[i][j];
    }
    return rc;
}

PROBE int fp_fit_segment(int n, const double *x, const double *y, const double *noise, double *out)
{
    an_segment_fit s;
    int rc = an_fit_segment(x, y, n, noise, &s);
    if (rc == AN_FIT_OK)
        out[0] = s.x1, out[1] = s.y1, out[2] = s.x2, out[3] = s.y2, out[4] = s.scale, out[5] = s.sigma;
    return rc;
}

PROBE int fp_circular_spread(int n, const double *a, double *out) { return an_circular_spread(a, n, out); }

PROBE int fp_sightings(int n, const double *pings, int stride, long scan_pings, int *out)
{
    return an_sightings(pings, stride, n, scan_pings, out);
}

PROBE int fp_components(int n, const double *x, const double *y, int stride, double link, int *labels, int *count)
{
    return an_components(x, y, stride, n, link, labels, count);
}

PROBE int fp_point_sigma(int n, const double *ranges, double noise, double *out)
{
    return an_point_sigma(ranges, n, noise, out);
}

PROBE double fp_centre_sigma(const double *cov)
{
    double c[3][3];
    memcpy(c, cov, sizeof c);
    return an_centre_sigma((const double (*)[3])c);
}

PROBE int fp_plausible_circle(int n, const double *x, const double *y, double cx, double cy, double r, double sigma,
                              double radius_max)
{
    return an_plausible_circle(x, y, n, cx, cy, r, sigma, radius_max);
}

PROBE double fp_arc_min(void) { return an_arc_min(); }

/* the chart of 8 slots (kind, a, b, c, d), as the Navigator's map: -1 when a slot is refused */
static int fp_chart(const int *kind, const double *coef, an_chart *chart)
{
    an_environment env;
    if (an_environment_from_slots(NULL, "map", kind, (const double (*)[4])coef, &env) != AN_OK)
        return -1;
    an_chart_casters(&env, chart);
    return 0;
}

PROBE int fp_chart_casters(const int *kind, const double *coef, char *kinds, double *v)
{
    an_chart chart;
    int i;
    if (fp_chart(kind, coef, &chart))
        return -1;
    for (i = 0; i < chart.n; i++) {
        kinds[i] = chart.c[i].kind;
        memcpy(v + 5 * i, chart.c[i].v, sizeof chart.c[i].v);
    }
    return chart.n;
}

/* chart_ray of m beams (ox, oy, dx, dy rows) and chart_distance of m points (ox, oy) */
PROBE int fp_chart_ray(const int *kind, const double *coef, int m, const double *beams, double *ray, double *dist)
{
    an_chart chart;
    int i;
    if (fp_chart(kind, coef, &chart))
        return -1;
    for (i = 0; i < m; i++) {
        const double *b = beams + 4 * i;
        ray[i] = an_chart_ray(&chart, b[0], b[1], b[2], b[3]);
        dist[i] = an_chart_distance(&chart, b[0], b[1]);
    }
    return 0;
}

PROBE int fp_feature_new(int kind, const double *params, double sigma, int n, const double *x, const double *y,
                         const double *ranges, double noise, long long first_ping, long long ping, double *state)
{
    an_feature f;
    int rc = an_feature_init(&f, kind, params[0], params[1], params[2], params[3], sigma, x, y, ranges, n, noise,
                             first_ping, ping);
    fp_get(&f, state);
    return rc;
}

/* the methods on m beams / points: ray (and central), distance, signed distance (d, nx, ny) */
PROBE int fp_feature_eval(const double *state, int m, const double *beams, double *out, int *central)
{
    an_feature f;
    int i;
    if (fp_put(&f, state) != AN_FIT_OK)
        return AN_FIT_RAISE;
    for (i = 0; i < m; i++) {
        const double *b = beams + 4 * i;
        double *o = out + 5 * i;
        o[0] = an_feature_ray(&f, b[0], b[1], b[2], b[3], &central[i]);
        o[1] = an_feature_distance(&f, b[0], b[1]);
        o[2] = an_feature_signed_distance(&f, b[0], b[1], &o[3], &o[4]);
    }
    return AN_FIT_OK;
}

PROBE int fp_feature_support(double *state, int m, const double *pts)
{
    an_feature f;
    int i;
    if (fp_put(&f, state) != AN_FIT_OK)
        return AN_FIT_RAISE;
    for (i = 0; i < m; i++)
        an_feature_support(&f, pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);
    fp_get(&f, state);
    return AN_FIT_OK;
}

PROBE int fp_feature_refit(double *state, double radius_max)
{
    an_feature f;
    int rc;
    if (fp_put(&f, state) != AN_FIT_OK)
        return AN_FIT_RAISE;
    rc = an_feature_refit(&f, radius_max);
    fp_get(&f, state);
    return rc;
}

PROBE int fp_feature_overlaps(const double *s1, const double *s2, double link)
{
    an_feature f, g;
    if (fp_put(&f, s1) != AN_FIT_OK || fp_put(&g, s2) != AN_FIT_OK)
        return AN_FIT_RAISE;
    return an_feature_overlaps(&f, &g, link);
}

PROBE void fp_feature_slots(const double *state, int *kind, double *v, long long *count)
{
    an_feature f;
    fp_put(&f, state);
    an_feature_slots(&f, kind, v, count);
}

PROBE int fp_beam_centre(int n, const double *p, const double *ranges, const double *sig, double *out)
{
    return an_beam_centre(p, ranges, sig, n, &out[0], &out[1], &out[2], &out[3]);
}

/* params: gate gate_range link radius_max fit_tol */
PROBE int fp_fit_cluster(const double *params, const int *kind, const double *coef, int n, const double *p,
                         long long ping, double *state)
{
    an_learn_params lp;
    an_chart chart;
    an_feature f;
    int rc;
    lp.gate = params[0], lp.gate_range = params[1], lp.link = params[2], lp.radius_max = params[3];
    lp.fit_tol = params[4];
    if (fp_chart(kind, coef, &chart))
        return -9;
    rc = an_fit_cluster(&lp, &chart, p, n, ping, &f);
    if (rc == AN_FIT_OK)
        fp_get(&f, state);
    return rc;
}

/* the cost of the fits without ctypes' call: reps calls in a loop (benchmarks/native_fitting.py) */
PROBE int fp_repeat_fit_circle(long reps, int n, const double *x, const double *y, const double *start,
                               int iterations, const double *sigma, const double *radius_prior, double *out)
{
    long k;
    int rc = AN_FIT_NONE;
    for (k = 0; k < reps; k++)
        rc = fp_fit_circle(n, x, y, start, iterations, sigma, radius_prior, out);
    return rc;
}

PROBE int fp_repeat_fit_cluster(long reps, const double *params, const int *kind, const double *coef, int n,
                                const double *p, long long ping, double *state)
{
    long k;
    int rc = AN_FIT_NONE;
    for (k = 0; k < reps; k++)
        rc = fp_fit_cluster(params, kind, coef, n, p, ping, state);
    return rc;
}

PROBE int fp_repeat_components(long reps, int n, const double *x, const double *y, double link, int *labels,
                               int *count)
{
    long k;
    int rc = AN_FIT_NONE;
    for (k = 0; k < reps; k++)
        rc = an_components(x, y, 1, n, link, labels, count);
    return rc;
}
