/* Learned features and the chart's ray cast for the map learning: the C port of
 * auvnav/features.py (thesis Ch. VI.C; the equations in auvnav/mapping.py), operation for
 * operation. Included by navigator.c after environment.c and fitting.h.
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
    double px[AN_FEATURE_POINTS], py[AN_FEATURE_POINTS], pr[AN_FEATURE_POINTS];
    double noise;
    long long count, misses, miss_first, fresh, first_ping, learned_ping;
    double ex, ey, l2, nx, ny;      /* segment only (_cache): c - a, d - b, ex^2 + ey^2, unit normal */
} an_feature;

static void an_chart_casters(const an_environment *env, an_chart *out);
/* chart_ray(casters, ox, oy, dx, dy): range to the first charted surface (inf if none) */
static double an_chart_ray(const an_chart *chart, double ox, double oy, double dx, double dy);
/* chart_distance(casters, x, y) */
static double an_chart_distance(const an_chart *chart, double x, double y);
/* point_sigma(ranges, noise) into out[n]; AN_FIT_RAISE where Python's ** overflows */
static int an_point_sigma(const double *ranges, int n, double noise, double *out);
/* _centre_sigma(cov) */
static double an_centre_sigma(const double cov[3][3]);
/* plausible_circle(x, y, cx, cy, r, sigma, radius_max): 1 or 0 (AN_FIT_RAISE: no memory) */
static int an_plausible_circle(const double *x, const double *y, int n, double cx, double cy, double r, double sigma,
                               double radius_max);
/* math.radians(30.0) */
static double an_arc_min(void);

/* Feature(kind, (a, b, c, d), sigma, x, y, ranges, noise, first_ping, ping): the last
 * AN_FEATURE_POINTS of the n points kept, count = n. AN_FIT_RAISE where Python raises (a segment
 * of zero length: ZeroDivisionError in _cache) */
static int an_feature_init(an_feature *f, int kind, double a, double b, double c, double d, double sigma,
                           const double *x, const double *y, const double *ranges, int n, double noise,
                           long long first_ping, long long ping);
/* Feature._cache(): AN_FIT_RAISE on a segment of zero length */
static int an_feature_cache(an_feature *f);
/* Feature.ray: the range along the beam (inf if none); *central whether it crosses centrally */
static double an_feature_ray(const an_feature *f, double ox, double oy, double dx, double dy, int *central);
static double an_feature_distance(const an_feature *f, double x, double y);
/* Feature.signed_distance: d, and its unit gradient (*nx, *ny) */
static double an_feature_signed_distance(const an_feature *f, double x, double y, double *nx, double *ny);
static void an_feature_support(an_feature *f, double x, double y, double rng);
/* Feature.refit(radius_max): 1 refitted, 0 kept its values, AN_FIT_RAISE */
static int an_feature_refit(an_feature *f, double radius_max);
static int an_feature_overlaps(const an_feature *f, const an_feature *g, double link);
/* Feature.slots(): (kind, a, b, c, d or 0, sigma, count): v[0..4] = a, b, c, d', sigma */
static void an_feature_slots(const an_feature *f, int *kind, double v[5], long long *count);

#endif
