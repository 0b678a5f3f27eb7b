/* Map learning in C: the port of auvnav/mapping.py (MapLearner), auvnav/learned.py
 * (circle_factors, local_correction) and promotion.cluster / promotion.merge, operation for
 * operation (thesis Ch. VI.C, "real-time updating of the environment map"; the equations are in
 * auvnav/mapping.py's docstring). The learned features themselves, their fits and the chart's ray
 * cast (features.py, fitting.py, promotion._fit_cluster) are in the headers included first
 * (LM_ADAPTER below names what this file uses of them).
 *
 * Fixed-size storage: the evidence buffer holds at most LM_BUFFER_MAX points (learn_buffer's
 * maximum), the features at most LM_SLOTS (promotion.cluster adds none once there are SLOTS, a
 * merge only removes), each feature its FEATURE_POINTS kept points, the chart's border points
 * TIPS. The learner is one struct without pointers: an FMU state is a copy of it.
 */

#define LM_SLOTS 8                  /* features.SLOTS */
#define LM_BUFFER_MAX 4096          /* learn_buffer's maximum (mapping.PARAMETERS) */
#define LM_TIPS 1600                /* learned.TIPS */
#define LM_K_WINDOW 200             /* learned.K_WINDOW */
#define LM_CLUSTER_EVERY 40         /* mapping.CLUSTER_EVERY */
#define LM_REFIT_EVERY 32           /* mapping.REFIT_EVERY */
#define LM_SETTLE_WINDOW 100        /* mapping.SETTLE_WINDOW */
#define LM_SETTLE_CHI2 4.0
#define LM_SETTLE_CAP 16.0
#define LM_SETTLE_SPAN 0.1
#define LM_OFF_CHART (-2)           /* observe's answer for a return off the chart: no correction */
#define LM_NSLOT_VALUES (1 + 7 * LM_SLOTS)  /* learned_count, then kind, a, b, c, d, sigma, count per slot */

typedef struct {
    /* parameters (mapping.MapLearner.__init__) */
    double gate, gate_range, link, radius_max, fit_tol, spread;
    long long min_points, min_scans, scan_pings, memory, retire, warmup;
    int nbuf;                               /* learn_buffer */
    an_chart chart;                         /* the chart's casters (features._chart_casters) */
    /* the evidence buffer: x, y, viewpoint x, y, ping; ping -1 an empty slot */
    double ev[LM_BUFFER_MAX][5];
    long long ev_ping[LM_BUFFER_MAX];
    int ev_next;
    long long new_evidence, last_cluster, tried;
    int nfeat;
    an_feature features[LM_SLOTS];
    double k;                               /* the chart's slope |grad B| / lambda at its surfaces */
    long long k_n;
    double tips_x[LM_TIPS], tips_y[LM_TIPS];
    long long tips_n;
    /* circle_factors' cache: the circles' (a, b, c) it was computed for and its factors */
    int fcache, fkey_n, fout_n;
    double fkey[LM_SLOTS][3];
    double fout[LM_SLOTS][4];               /* a, b, r^2, s2 */
    double settle, sxx, sxy, syy;
    long long settle_n, settled;
    long long retired;
    double beam_d, beam_dx, beam_dy;        /* _beam: the latest return a learned circle explains */
    int dirty;                              /* the slots need recomputing (_dirty) */
} lm_learner;

/* ------------------------------------------------------------------ parameters */

typedef struct {
    const char *name;
    int is_int;                             /* a whole number (an Integer variable) */
    double lo, hi;
} lm_param;

/* mapping.PARAMETERS in its order */
static const lm_param LM_PARAMS[13] = {
    {"gate", 0, 0.0, 10.0}, {"gate_range", 0, 0.0, 1.0}, {"buffer", 1, 16, 4096}, {"memory", 1, 1, 1000},
    {"link", 0, 0.01, 10.0}, {"min_points", 1, 3, 4096}, {"min_scans", 1, 1, 100}, {"spread", 0, 0.0, 360.0},
    {"scan_pings", 1, 1, 100000}, {"radius_max", 0, 0.01, 100.0}, {"fit_tol", 0, 0.1, 100.0},
    {"warmup", 1, 0, 1000}, {"retire", 1, 1, 100000},
};

/* a bound as Python writes it in the message: 16 for an int, 0.0 for a float */
static const char *lm_bound(char *buf, size_t n, const lm_param *p, double x)
{
    if (p->is_int) {
        snprintf(buf, n, "%.0f", x);
        return buf;
    }
    return an_repr(buf, n, x);
}

/* MapLearner.__init__: the parameters' checks (the messages of the Python core) and the empty
 * learner; values[k] is parameter k of LM_PARAMS */
static int lm_setup(an_instance *inst, lm_learner *L, const an_environment *chart, const double values[13])
{
    int k;
    for (k = 0; k < 13; k++) {
        const lm_param *p = &LM_PARAMS[k];
        double v = values[k];
        if (!(isfinite(v) && p->lo <= v && v <= p->hi)) {
            char lo[40], hi[40], got[40];
            return an_fail(inst, "learn_%s must be in [%s, %s], got %s", p->name, lm_bound(lo, 40, p, p->lo),
                           lm_bound(hi, 40, p, p->hi), lm_bound(got, 40, p, v));
        }
        if (p->is_int && floor(v) != v)
            return an_fail(inst, "learn_%s must be a whole number, got %s", p->name, AN_REPR(v));
    }
    memset(L, 0, sizeof *L);
    L->gate = values[0];
    L->gate_range = values[1];
    L->nbuf = (int)values[2];
    L->memory = (long long)values[3];
    L->link = values[4];
    L->min_points = (long long)values[5];
    L->min_scans = (long long)values[6];
    L->spread = py_radians(values[7]);
    L->scan_pings = (long long)values[8];
    L->radius_max = values[9];
    L->fit_tol = values[10];
    L->warmup = (long long)values[11] * L->scan_pings;
    L->retire = (long long)values[12];
    an_chart_casters(chart, &L->chart);
    for (k = 0; k < L->nbuf; k++)
        L->ev_ping[k] = -1;
    L->tried = -1;
    return AN_OK;
}

/* ------------------------------------------------------------------ feature list */

static void lm_publish(lm_learner *L) { L->dirty = 1; }

static void lm_delete(lm_learner *L, int j)
{
    int i;
    for (i = j; i + 1 < L->nfeat; i++)
        L->features[i] = L->features[i + 1];
    L->nfeat--;
}

/* a fit or feature function raised where the Python core raises: the step fails */
static int lm_raised(an_instance *inst, const char *what)
{
    return an_fail(inst, "map learning: %s failed where the Python core raises (a non-finite or degenerate fit)", what);
}

/* f.px = (f.px + g.px)[-FEATURE_POINTS:], and py, pr the same */
static void lm_pool(an_feature *f, const an_feature *g)
{
    static const int cap = AN_FEATURE_POINTS;
    double px[2 * AN_FEATURE_POINTS], py[2 * AN_FEATURE_POINTS], pr[2 * AN_FEATURE_POINTS];
    int n = f->n + g->n, skip, k;
    memcpy(px, f->px, sizeof(double) * (size_t)f->n);
    memcpy(py, f->py, sizeof(double) * (size_t)f->n);
    memcpy(pr, f->pr, sizeof(double) * (size_t)f->n);
    memcpy(px + f->n, g->px, sizeof(double) * (size_t)g->n);
    memcpy(py + f->n, g->py, sizeof(double) * (size_t)g->n);
    memcpy(pr + f->n, g->pr, sizeof(double) * (size_t)g->n);
    skip = n > cap ? n - cap : 0;
    for (k = skip; k < n; k++) {
        f->px[k - skip] = px[k];
        f->py[k - skip] = py[k];
        f->pr[k - skip] = pr[k];
    }
    f->n = n - skip;
}

/* promotion.merge: features that overlap merged (points pooled, the older one stays, refitted);
 * *track is the index of one feature, followed through the deletions (-1: merged away) */
static int lm_merge(an_instance *inst, lm_learner *L, int *track)
{
    int i = 0;
    while (i < L->nfeat) {
        an_feature *f = &L->features[i];
        int j = i + 1;
        while (j < L->nfeat) {
            an_feature *g = &L->features[j];
            if (an_feature_overlaps(f, g, L->link)) {
                lm_pool(f, g);
                f->count += g->count;
                if (g->first_ping < f->first_ping)
                    f->first_ping = g->first_ping;
                lm_delete(L, j);
                if (track && *track == j)
                    *track = -1;
                else if (track && *track > j)
                    (*track)--;
                if (an_feature_refit(f, L->radius_max) == AN_FIT_RAISE)
                    return lm_raised(inst, "a merged feature's refit");
            } else {
                j++;
            }
        }
        i++;
    }
    lm_publish(L);
    return AN_OK;
}

/* ------------------------------------------------------------------ clustering (promotion.cluster) */

/* the scratch of one clustering, on the heap: too large for a stack */
typedef struct {
    int idx[LM_BUFFER_MAX];
    int labels[LM_BUFFER_MAX];
    int sizes[LM_BUFFER_MAX];
    int members[LM_BUFFER_MAX];
    double pts[LM_BUFFER_MAX][5];
    double p[LM_BUFFER_MAX][5];
    double col[LM_BUFFER_MAX];
} lm_scratch;

/* the scratch's work once the evidence is gathered: the clusters that qualify, promoted */
static int lm_promote(an_instance *inst, lm_learner *L, lm_scratch *s, int n, long long tried, long long ping,
                      int *changed)
{
    an_learn_params lp;
    int i, nl, label;
    lp.gate = L->gate;
    lp.gate_range = L->gate_range;
    lp.link = L->link;
    lp.radius_max = L->radius_max;
    lp.fit_tol = L->fit_tol;
    if (an_components(&s->pts[0][0], &s->pts[0][1], 5, n, L->link, s->labels, &nl) == AN_FIT_RAISE)
        return lm_raised(inst, "the evidence's clustering");
    for (label = 0; label < nl; label++)
        s->sizes[label] = 0;
    for (i = 0; i < n; i++)
        s->sizes[s->labels[i]]++;
    for (label = 0; label < nl; label++) {
        int nm = 0, k, sightings, rc;
        double pmax, cx, cy, spread;
        an_feature feature;
        if (s->sizes[label] < L->min_points)
            continue;
        for (i = 0; i < n; i++)
            if (s->labels[i] == label) {
                memcpy(s->p[nm], s->pts[i], sizeof s->p[nm]);
                s->members[nm++] = i;
            }
        pmax = s->p[0][4];
        for (k = 1; k < nm; k++)
            if (s->p[k][4] > pmax)
                pmax = s->p[k][4];
        if (pmax <= (double)tried)
            continue;                               /* no point since it was last tried */
        if (an_sightings(&s->p[0][4], 5, nm, (long)L->scan_pings, &sightings) == AN_FIT_RAISE)
            return lm_raised(inst, "the sightings' count");
        if (sightings < L->min_scans)
            continue;
        cx = an_np_mean(&s->p[0][0], nm, 5);
        cy = an_np_mean(&s->p[0][1], nm, 5);
        for (k = 0; k < nm; k++)                    /* np.arctan2: the C library's atan2 */
            s->col[k] = atan2(s->p[k][3] - cy, s->p[k][2] - cx);
        if (an_circular_spread(s->col, nm, &spread) == AN_FIT_RAISE)
            return lm_raised(inst, "the viewpoints' spread");
        if (spread < L->spread)
            continue;
        if (L->nfeat >= LM_SLOTS)
            break;
        rc = an_fit_cluster(&lp, &L->chart, &s->p[0][0], nm, ping, &feature);
        if (rc == AN_FIT_RAISE)
            return lm_raised(inst, "a cluster's fit");
        if (rc != AN_FIT_OK)
            continue;
        for (k = 0; k < nm; k++)
            L->ev_ping[s->idx[s->members[k]]] = -1;
        L->features[L->nfeat++] = feature;
        *changed = 1;
    }
    return AN_OK;
}

/* promotion.cluster: cluster the recent evidence, promote the clusters that qualify */
static int lm_cluster(an_instance *inst, lm_learner *L, long long ping)
{
    lm_scratch *s;
    long long tried = L->tried, cut = ping - L->memory * L->scan_pings;
    int n = 0, i, rc, changed = 0;
    L->tried = ping;
    L->last_cluster = ping;
    L->new_evidence = 0;
    for (i = 0; i < L->nbuf; i++)
        if (L->ev_ping[i] >= 0 && L->ev_ping[i] < cut)
            L->ev_ping[i] = -1;
    for (i = 0; i < L->nbuf; i++)
        if (L->ev_ping[i] >= 0)
            n++;
    if (n < L->min_points)
        return AN_OK;
    s = (lm_scratch *)malloc(sizeof *s);
    if (!s)
        return an_fail(inst, "map learning: cannot allocate the clustering's %lu bytes", (unsigned long)sizeof *s);
    n = 0;
    for (i = 0; i < L->nbuf; i++)
        if (L->ev_ping[i] >= 0) {
            s->idx[n] = i;
            memcpy(s->pts[n], L->ev[i], sizeof s->pts[n]);
            n++;
        }
    rc = lm_promote(inst, L, s, n, tried, ping, &changed);
    free(s);
    if (rc != AN_OK)
        return rc;
    if (changed) {
        if (lm_merge(inst, L, NULL) != AN_OK)
            return AN_FAIL;
        lm_publish(L);
    }
    return AN_OK;
}

/* ------------------------------------------------------------------ per ping (MapLearner.observe) */

/* MapLearner._miss: a miss on feature j; retire misses in a row spanning two sightings retire it */
static void lm_miss(lm_learner *L, int j, long long ping)
{
    an_feature *f = &L->features[j];
    if (f->misses == 0)
        f->miss_first = ping;
    f->misses += 1;
    if (f->misses >= L->retire && ping - f->miss_first > L->scan_pings / 2) {
        lm_delete(L, j);
        L->retired += 1;
        lm_publish(L);
    }
}

static void lm_add_evidence(lm_learner *L, long long ping, double x, double y, double ox, double oy)
{
    int i = L->ev_next;
    L->ev[i][0] = x;
    L->ev[i][1] = y;
    L->ev[i][2] = ox;
    L->ev[i][3] = oy;
    L->ev[i][4] = (double)ping;
    L->ev_ping[i] = ping;
    L->ev_next = (i + 1) % L->nbuf;
    L->new_evidence += 1;
}

/* MapLearner._settle: one return's chi2 and surface normal into the running means */
static void lm_settle(lm_learner *L, long long ping, double chi2, double gx, double gy)
{
    long long n = L->settle_n + 1;
    double a, g2, nxx, nxy, nyy;
    L->settle_n = n;
    a = 1.0 / (double)(n < LM_SETTLE_WINDOW ? n : LM_SETTLE_WINDOW);
    g2 = gx * gx + gy * gy;
    if (g2 > 0.0) {
        nxx = gx * gx / g2;
        nxy = gx * gy / g2;
        nyy = 1.0 - nxx;
    } else {
        nxx = nxy = nyy = 0.0;
    }
    L->settle += (chi2 - L->settle) * a;
    L->sxx = L->sxx + (nxx - L->sxx) * a;
    L->sxy = L->sxy + (nxy - L->sxy) * a;
    L->syy = L->syy + (nyy - L->syy) * a;
    if (n >= LM_SETTLE_WINDOW && L->settle <= LM_SETTLE_CHI2) {
        double small = 0.5 * (L->sxx + L->syy) - py_hypot(0.5 * (L->sxx - L->syy), L->sxy);
        if (small >= LM_SETTLE_SPAN)
            L->settled = ping;
    }
}

/* x ** 2 of Python floats: the C library's pow, never folded into a multiplication */
static double lm_square(double x)
{
    volatile double two = 2.0;
    return pow(x, two);
}

/* MapLearner._observe_unexplained: a return the chart's neighbourhood does not explain */
static int lm_observe_unexplained(an_instance *inst, lm_learner *L, long long ping, double ox, double oy, double dx,
                                  double dy, double rng, double tx, double ty, double g, int *correct_out)
{
    double t_m = an_chart_ray(&L->chart, ox, oy, dx, dy), best_t = INFINITY;
    int best_j = -1, central = 0, explained = -1, correct = -1, j;
    for (j = 0; j < L->nfeat; j++) {
        double t;
        int c;
        t = an_feature_ray(&L->features[j], ox, oy, dx, dy, &c);
        if (t < best_t) {
            best_t = t;
            best_j = j;
            central = c;
        }
    }
    if (best_j >= 0 && best_t < t_m) {
        if (fabs(rng - best_t) <= g) {
            explained = best_j;
            correct = central ? best_j : LM_OFF_CHART;
            L->beam_d = rng - best_t;
            L->beam_dx = dx;
            L->beam_dy = dy;
        } else if (rng > best_t + g && central) {
            lm_miss(L, best_j, ping);
        }
    }
    if (explained < 0 && rng < t_m - g) {
        double d = INFINITY;
        int jn = -1;
        for (j = 0; j < L->nfeat; j++) {            /* min((distance, j)): the first of the smallest */
            double dj = an_feature_distance(&L->features[j], tx, ty);
            if (jn < 0 || dj < d) {
                d = dj;
                jn = j;
            }
        }
        if (d <= g) {
            explained = jn;
            correct = LM_OFF_CHART;
        } else if ((L->settled || ping > L->warmup) && an_chart_distance(&L->chart, tx, ty) > g) {
            lm_add_evidence(L, ping, tx, ty, ox, oy);
            correct = LM_OFF_CHART;
        }
    }
    if (explained >= 0) {
        an_feature *f = &L->features[explained];
        an_feature_support(f, tx, ty, rng);
        L->dirty = 1;
        if (f->fresh >= LM_REFIT_EVERY) {
            int track = explained;
            if (an_feature_refit(f, L->radius_max) == AN_FIT_RAISE)
                return lm_raised(inst, "a feature's refit");
            if (lm_merge(inst, L, &track) != AN_OK)
                return AN_FAIL;
            if (correct >= 0)
                correct = track >= 0 ? track : LM_OFF_CHART;
        }
    }
    if (L->new_evidence && ping - L->last_cluster >= LM_CLUSTER_EVERY)
        if (lm_cluster(inst, L, ping) != AN_OK)
            return AN_FAIL;
    *correct_out = correct;
    return AN_OK;
}

/* MapLearner.observe: one ping with a return; *out: the index of the learned feature the
 * navigator corrects on, -1 the chart's (product map's) correction, LM_OFF_CHART none */
static int lm_observe(an_instance *inst, lm_learner *L, long long ping, double ox, double oy, double rng, double tx,
                      double ty, double v, double gx, double gy, double dx, double dy, int *out)
{
    double g = L->gate + L->gate_range * rng, den = 1.0 - v * v;
    if (den > 1e-12) {
        double slope = 2.0 * sqrt(gx * gx + gy * gy) / den;
        double zd = fabs(2.0 * atanh(v));
        if (slope > 0.0 && zd <= g * slope) {
            long long n;
            double k;
            int i;
            if (L->nfeat) {
                double chart_d = zd / slope;
                int j;
                for (j = 0; j < L->nfeat; j++) {
                    const an_feature *f = &L->features[j];
                    double t;
                    int central;
                    if (f->kind == AN_KIND_CIRCLE) {
                        double a = f->a, b = f->b, r = f->c, r2 = f->c * f->c, hr = 0.5 * f->c;
                        double wx = a - ox, wy = b - oy, tp = wx * dx + wy * dy, off, c;
                        if (tp <= 0.0)
                            continue;
                        off = wx * dy - wy * dx;
                        if (off >= r || -off >= r)
                            continue;
                        c = wx * wx + wy * wy - r2;
                        if (c <= 0.0)
                            continue;       /* the viewpoint inside the learned circle predicts nothing */
                        t = rng - (tp - sqrt(tp * tp - c));
                        if (t <= g && -t <= g && t < chart_d && -t < chart_d)
                            return lm_observe_unexplained(inst, L, ping, ox, oy, dx, dy, rng, tx, ty, g, out);
                        central = off < hr && -off < hr;
                    } else {
                        t = an_feature_ray(f, ox, oy, dx, dy, &central);
                    }
                    if (central && rng > t + g) {
                        lm_miss(L, j, ping);
                        break;
                    }
                }
            }
            if (!L->settled)
                lm_settle(L, ping, lm_square(zd / slope) / (0.0009 + lm_square(L->gate_range / 3.0 * rng)), gx, gy);
            n = L->k_n + 1;
            L->k_n = n;
            k = L->k;
            L->k = k + (slope - k) / (double)(n < LM_K_WINDOW ? n : LM_K_WINDOW);
            i = (int)(n % LM_TIPS);
            L->tips_x[i] = tx;
            L->tips_y[i] = ty;
            L->tips_n = n;
            *out = -1;
            return AN_OK;
        }
    }
    if (!L->settled)
        lm_settle(L, ping, LM_SETTLE_CAP, 0.0, 0.0);
    return lm_observe_unexplained(inst, L, ping, ox, oy, dx, dy, rng, tx, ty, g, out);
}

/* ------------------------------------------------------------------ corrections (auvnav/learned.py) */

/* a key value as circle_factors' tuple comparison sees it: equal, or the very same value */
static int lm_same(double a, double b) { return a == b || memcmp(&a, &b, sizeof a) == 0; }

/* circle_factors: the learned circles as factors (a, b, r^2, s2) of the product map; the count */
static int lm_factors(lm_learner *L, const double (**out)[4])
{
    double key[LM_SLOTS][3];
    int nk = 0, j, same;
    const double *tx, *ty;
    long long nt;
    double prev[LM_SLOTS][4];
    int nprev;
    for (j = 0; j < L->nfeat; j++)
        if (L->features[j].kind == AN_KIND_CIRCLE) {
            key[nk][0] = L->features[j].a;
            key[nk][1] = L->features[j].b;
            key[nk][2] = L->features[j].c;
            nk++;
        }
    *out = L->fout;
    same = L->fcache && L->fkey_n == nk;
    for (j = 0; same && j < nk; j++)
        same = lm_same(key[j][0], L->fkey[j][0]) && lm_same(key[j][1], L->fkey[j][1])
               && lm_same(key[j][2], L->fkey[j][2]);
    if (same)
        return L->fout_n;
    if (L->tips_n < LM_K_WINDOW)
        return 0;
    nprev = L->fcache ? L->fout_n : 0;
    memcpy(prev, L->fout, sizeof prev);
    if (L->tips_n >= LM_TIPS) {
        tx = L->tips_x;
        ty = L->tips_y;
        nt = LM_TIPS;
    } else {
        tx = L->tips_x + 1;
        ty = L->tips_y + 1;
        nt = L->tips_n;
    }
    L->fout_n = 0;
    for (j = 0; j < nk; j++) {
        double a = key[j][0], b = key[j][1], r = key[j][2], r2, s2;
        int q, found = -1;
        long long i;
        if (!(0.0 < r && r <= L->radius_max && isfinite(a) && isfinite(b)))
            continue;           /* a refit outside what the learning accepts as a circle is no marker */
        r2 = r * r;
        for (q = nprev - 1; q >= 0; q--)      /* the dict of the old factors: the last of equal keys */
            if (prev[q][0] == a && prev[q][1] == b && prev[q][2] == r2) {
                found = q;
                break;
            }
        if (found >= 0) {
            memcpy(L->fout[L->fout_n++], prev[found], sizeof prev[found]);
            continue;
        }
        s2 = 0.0;                               /* summed in order, as np.cumsum */
        for (i = 0; i < nt; i++) {
            double ex = tx[i] - a, ey = ty[i] - b;
            s2 += fabs(ex * ex + ey * ey - r2);
        }
        s2 = s2 / (double)nt;
        if (s2 > 0.0) {
            double *o = L->fout[L->fout_n++];
            o[0] = a;
            o[1] = b;
            o[2] = r2;
            o[3] = s2;
        }
    }
    memcpy(L->fkey, key, sizeof key);
    L->fkey_n = nk;
    L->fcache = 1;
    return L->fout_n;
}

/* local_correction: -mu F(k d) F'(k d) k n on learned feature j at the border point (x, y) */
static void lm_correction(const lm_learner *L, int j, double x, double y, double mu, double *cx, double *cy)
{
    const an_feature *f = &L->features[j];
    double d, nx, ny, k, val, s;
    if (L->k <= 0.0) {
        *cx = *cy = 0.0;
        return;
    }
    if (f->kind == AN_KIND_CIRCLE) {
        d = L->beam_d;
        nx = L->beam_dx;
        ny = L->beam_dy;
    } else {
        d = an_feature_signed_distance(f, x, y, &nx, &ny);
    }
    k = L->k;
    val = tanh(0.5 * k * d);
    s = -mu * val * 0.5 * (1.0 - val * val) * k;
    *cx = s * nx;
    *cy = s * ny;
}

/* MapLearner.slots: learned_count, then kind, a, b, c, d (0 for a circle), sigma, count per slot */
static void lm_slots(const lm_learner *L, double out[LM_NSLOT_VALUES])
{
    int j, n = L->nfeat < LM_SLOTS ? L->nfeat : LM_SLOTS;
    memset(out, 0, sizeof(double) * LM_NSLOT_VALUES);
    out[0] = (double)n;
    for (j = 0; j < n; j++) {
        const an_feature *f = &L->features[j];
        double *o = out + 1 + 7 * j;
        o[0] = (double)f->kind;
        o[1] = f->a;
        o[2] = f->b;
        o[3] = f->c;
        o[4] = f->kind == AN_KIND_SEGMENT ? f->d : 0.0;
        o[5] = f->sigma;
        o[6] = (double)f->count;
    }
}

/* ------------------------------------------------------------------ FMU state */

/* a learner from a host's (deserialized) state must keep every count and index in range */
static int lm_valid(const lm_learner *L)
{
    int j;
    if (L->nbuf < 16 || L->nbuf > LM_BUFFER_MAX || L->ev_next < 0 || L->ev_next >= L->nbuf || L->nfeat < 0
        || L->nfeat > LM_SLOTS || L->chart.n < 0 || L->chart.n > AN_SLOTS * 4 || L->k_n < 0 || L->tips_n < 0
        || L->scan_pings < 1 || L->fkey_n < 0 || L->fkey_n > LM_SLOTS || L->fout_n < 0 || L->fout_n > LM_SLOTS)
        return 0;
    for (j = 0; j < L->nfeat; j++) {
        const an_feature *f = &L->features[j];
        if ((f->kind != AN_KIND_CIRCLE && f->kind != AN_KIND_SEGMENT) || f->n < 0 || f->n > AN_FEATURE_POINTS
            || f->fitted < 0 || f->fitted > AN_FEATURE_POINTS)
            return 0;
    }
    return 1;
}

/* MapLearner.set_state: the state's learner, its factors' cache dropped (they are recomputed
 * from the restored border points, as the Python core's) */
static void lm_restored(lm_learner *L)
{
    L->fcache = 0;
    L->fkey_n = L->fout_n = 0;
    L->dirty = 1;
}
