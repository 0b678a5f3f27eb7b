/* A cluster of evidence as a learned feature: the C port of auvnav/promotion.py's _np_median,
 * _beam_centre and _fit_cluster (thesis Ch. VI.C; module docstring of auvnav/mapping.py, step 4),
 * with numpy's float64 operations where the Python uses numpy (np.hypot and np.arctan2 are the C
 * library's hypot and atan2, sums numpy's pairwise ones). Included after learn_features.h. */
#ifndef AN_FITCLUSTER_H
#define AN_FITCLUSTER_H

/* the learner's values _fit_cluster reads (MapLearner.gate, gate_range, link, radius_max, fit_tol) */
typedef struct {
    double gate, gate_range, link, radius_max, fit_tol;
} an_learn_params;

/* _np_median(v): float(np.median(v)); v (n >= 1 values) is reordered */
AN_MAYBE_UNUSED static double an_np_median(double *v, int n);
/* _beam_centre(p, ranges, sig): p n rows of (x, y, viewpoint x, viewpoint y, ping) */
AN_MAYBE_UNUSED static int an_beam_centre(const double *p, const double *ranges, const double *sig, int n,
                          double *cx, double *cy, double *r0, double *sigma);
/* _fit_cluster(learner, p, ping): AN_FIT_OK with *out the feature, AN_FIT_NONE, AN_FIT_RAISE;
 * p is n rows of 5 values (x, y, viewpoint x, viewpoint y, ping), row-major as MapLearner.ev */
AN_MAYBE_UNUSED static int an_fit_cluster(const an_learn_params *lp, const an_chart *chart, const double *p, int n, long long ping,
                          an_feature *out);

AN_MAYBE_UNUSED static double an_np_median(double *v, int n)
{
    int k;
    for (k = 0; k < n; k++)
        if (isnan(v[k]))
            return NAN;         /* np.median of an array with a NaN */
    return an_median(v, n);
}

AN_MAYBE_UNUSED static int an_beam_centre_in(const double *p, const double *ranges, const double *sig, long n, double *w, double *qx,
                             double *qy, double *tmp, double *cx, double *cy, double *r0, double *sigma)
{
    const double rr = AN_RADIUS_PRIOR_R0;
    double sw, s2;
    long k;
    for (k = 0; k < n; k++) {
        const double *row = p + 5 * k;
        double ux = (row[0] - row[2]) / ranges[k], uy = (row[1] - row[3]) / ranges[k];
        w[k] = 1.0 / (sig[k] * sig[k]);
        qx[k] = row[0] + rr * ux;
        qy[k] = row[1] + rr * uy;
    }
    sw = an_np_sum(w, n, 1);
    if (sw == 0.0)
        return AN_FIT_RAISE;    /* float / 0.0 */
    for (k = 0; k < n; k++)
        tmp[k] = w[k] * qx[k];
    *cx = an_np_sum(tmp, n, 1) / sw;
    for (k = 0; k < n; k++)
        tmp[k] = w[k] * qy[k];
    *cy = an_np_sum(tmp, n, 1) / sw;
    for (k = 0; k < n; k++) {
        double ax = qx[k] - *cx, ay = qy[k] - *cy;
        tmp[k] = w[k] * (ax * ax + ay * ay);
    }
    s2 = an_np_sum(tmp, n, 1) / (double)(n - 1 > 1 ? n - 1 : 1) / 2.0;
    *r0 = rr;
    *sigma = sqrt(s2 / sw);
    return AN_FIT_OK;
}

AN_MAYBE_UNUSED static int an_beam_centre(const double *p, const double *ranges, const double *sig, int n, double *cx, double *cy,
                          double *r0, double *sigma)
{
    double *block = an_scratch(4L * n);
    int rc;
    if (!block)
        return AN_FIT_RAISE;
    rc = an_beam_centre_in(p, ranges, sig, n, block, block + n, block + 2L * n, block + 3L * n, cx, cy, r0, sigma);
    free(block);
    return rc;
}

/* int(v) of a float: AN_FIT_RAISE where Python raises (NaN, infinite) or the value leaves long long */
AN_MAYBE_UNUSED static int an_pyint(double v, long long *out)
{
    if (!(fabs(v) < 9.2e18))
        return AN_FIT_RAISE;
    *out = (long long)v;
    return AN_FIT_OK;
}

AN_MAYBE_UNUSED static int an_fit_cluster_in(const an_learn_params *lp, const an_chart *chart, const double *p, long n, long long ping,
                             double *blk, an_feature *out)
{
    static const double radius_prior[2] = {AN_RADIUS_PRIOR_R0, AN_RADIUS_PRIOR_S0};
    double *x = blk, *y = blk + n, *ranges = blk + 2 * n, *sig = blk + 3 * n, *t = blk + 4 * n;
    double noise = lp->gate_range / 3.0, pmin, len, ends[3][2], best;
    long long first;
    an_circle_fit fit;
    an_segment_fit seg;
    long k;
    int rc;
    for (k = 0; k < n; k++) {
        const double *row = p + 5 * k;
        x[k] = row[0];
        y[k] = row[1];
        ranges[k] = hypot(row[0] - row[2], row[1] - row[3]);        /* np.hypot: the C library's */
    }
    pmin = p[4];                /* np.min: NaN propagates */
    for (k = 1; k < n; k++) {
        double v = p[5 * k + 4];
        if (isnan(v) || isnan(pmin))
            pmin = NAN;
        else if (v < pmin)
            pmin = v;
    }
    if (an_pyint(pmin, &first) != AN_FIT_OK)
        return AN_FIT_RAISE;
    if (an_point_sigma(ranges, n, noise, sig) != AN_FIT_OK)
        return AN_FIT_RAISE;
    rc = an_fit_circle(x, y, n, NULL, 12, sig, radius_prior, &fit);
    if (rc == AN_FIT_RAISE)
        return rc;
    if (rc == AN_FIT_OK) {
        double cx = fit.cx, cy = fit.cy, r = fit.r, sigma = an_centre_sigma((const double (*)[3])fit.cov);
        double beyond, scale;
        for (k = 0; k < n; k++)
            t[k] = hypot(cx - p[5 * k + 2], cy - p[5 * k + 3]) - ranges[k];
        beyond = an_np_median(t, n);
        for (k = 0; k < n; k++)
            t[k] = fabs(hypot(x[k] - cx, y[k] - cy) - r) / sig[k];
        scale = 1.4826 * an_np_median(t, n);
        if (beyond <= 0.0) {
            rc = an_beam_centre_in(p, ranges, sig, n, t, blk + 5 * n, blk + 6 * n, blk + 7 * n, &cx, &cy, &r,
                                   &sigma);
            if (rc != AN_FIT_OK)
                return rc;
            scale = 0.0;
            beyond = r;
        }
        if (scale <= lp->fit_tol && 0.0 < beyond && beyond <= r + lp->gate) {
            rc = an_plausible_circle(x, y, n, cx, cy, r, sigma, lp->radius_max);
            if (rc == AN_FIT_RAISE)
                return rc;
            if (rc && an_chart_distance(chart, cx, cy) > r + lp->gate) {
                if (an_feature_init(out, AN_KIND_CIRCLE, cx, cy, r, 0.0, sigma, x, y, ranges, n, noise, first,
                                    ping) != AN_FIT_OK)
                    return AN_FIT_RAISE;
                return AN_FIT_OK;
            }
        }
    }
    rc = an_fit_segment(x, y, n, sig, &seg);
    if (rc != AN_FIT_OK)
        return rc;
    if (seg.scale > lp->fit_tol)
        return AN_FIT_NONE;
    len = py_hypot(seg.x2 - seg.x1, seg.y2 - seg.y1);
    if (len < 4.0 * lp->link)
        return AN_FIT_NONE;     /* a small object's: wait for its circle */
    ends[0][0] = seg.x1, ends[0][1] = seg.y1;
    ends[1][0] = seg.x2, ends[1][1] = seg.y2;
    ends[2][0] = 0.5 * (seg.x1 + seg.x2), ends[2][1] = 0.5 * (seg.y1 + seg.y2);
    best = an_chart_distance(chart, ends[0][0], ends[0][1]);
    for (k = 1; k < 3; k++)
        best = an_pymin(best, an_chart_distance(chart, ends[k][0], ends[k][1]));
    if (best <= lp->gate)
        return AN_FIT_NONE;
    if (an_feature_init(out, AN_KIND_SEGMENT, seg.x1, seg.y1, seg.x2, seg.y2, seg.sigma, x, y, ranges, n, noise, first,
                        ping) != AN_FIT_OK)
        return AN_FIT_RAISE;
    return AN_FIT_OK;
}

AN_MAYBE_UNUSED static int an_fit_cluster(const an_learn_params *lp, const an_chart *chart, const double *p, int n, long long ping,
                          an_feature *out)
{
    double *blk;
    int rc;
    if (n < 1)
        return AN_FIT_RAISE;    /* p[:, 4].min() of an empty cluster: ValueError */
    blk = an_scratch(8L * n);
    if (!blk)
        return AN_FIT_RAISE;
    rc = an_fit_cluster_in(lp, chart, p, n, ping, blk, out);
    free(blk);
    return rc;
}

#endif
