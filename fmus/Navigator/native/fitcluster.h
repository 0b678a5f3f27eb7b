/* A cluster of evidence as a learned feature: the C port of auvnav/promotion.py's _np_median,
 * _beam_centre and _fit_cluster (thesis Ch. VI.C; module docstring of auvnav/mapping.py, step 4),
 * with numpy's float64 operations where the Python uses numpy (np.hypot and np.arctan2 are the C
 * library's hypot and atan2, sums numpy's pairwise ones). Included after features.h. */
#ifndef AN_FITCLUSTER_H
#define AN_FITCLUSTER_H

/* the learner's values _fit_cluster reads (MapLearner.gate, gate_range, link, radius_max, fit_tol) */
typedef struct {
    double gate, gate_range, link, radius_max, fit_tol;
} an_learn_params;

/* _np_median(v): float(np.median(v)); v (n >= 1 values) is reordered */
static double an_np_median(double *v, int n);
/* _beam_centre(p, ranges, sig): p n rows of (x, y, viewpoint x, viewpoint y, ping) */
static int an_beam_centre(const double *p, const double *ranges, const double *sig, int n,
                          double *cx, double *cy, double *r0, double *sigma);
/* _fit_cluster(learner, p, ping): AN_FIT_OK with *out the feature, AN_FIT_NONE, AN_FIT_RAISE;
 * p is n rows of 5 values (x, y, viewpoint x, viewpoint y, ping), row-major as MapLearner.ev */
static int an_fit_cluster(const an_learn_params *lp, const an_chart *chart, const double *p, int n, long long ping,
                          an_feature *out);

#endif
