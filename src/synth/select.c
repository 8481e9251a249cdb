/* Visual unit selection of paper II-D (eq. 5) and emphasis of II-E: a greedy
 * left-to-right pass that, with c_{i-1} fixed, scores each candidate c_i by
 * its best continuation to phone i+1 and takes the alpha order statistic.
 * Both terms come from one Dijkstra each: single-source from c_{i-1}, and
 * multi-source from all candidates of phone i+1 (the graph is undirected, so
 * min over c_{i+1} of D(c_i, c_{i+1}) is the distance to that set).
 */
#include "select.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct Ranked {
    double e;
    int node;
} Ranked;

static int cmp_ranked(const void *a, const void *b)
{
    const Ranked *x = a, *y = b;
    if (x->e != y->e)
        return x->e < y->e ? -1 : 1;
    return (x->node > y->node) - (x->node < y->node);
}

struct EvsSelectCache {
    const EvsGeoTable *table; /* unit-pair distances, or NULL */
    int nclasses;
    double **dist; /* per class: n distances, or NULL until used twice */
    int *uses;     /* per class: lookahead queries so far */
};

int evs_select_cache_new(EvsSelectCache **out, int nclasses)
{
    EvsSelectCache *c = calloc(1, sizeof(*c));
    if (c && (!(c->dist = calloc((size_t)nclasses + 1, sizeof(double *))) ||
              !(c->uses = calloc((size_t)nclasses + 1, sizeof(int))))) {
        free(c->dist);
        free(c), c = NULL;
    }
    *out = c;
    if (!c)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    c->nclasses = nclasses;
    return 0;
}

void evs_select_cache_free(EvsSelectCache **self)
{
    if (!self || !*self)
        return;
    for (int k = 0; k < (*self)->nclasses; k++)
        free((*self)->dist[k]);
    free((*self)->dist);
    free((*self)->uses);
    free(*self);
    *self = NULL;
}

int evs_select_cache_grow(EvsSelectCache *self, int nclasses)
{
    if (nclasses <= self->nclasses)
        return 0;
    double **d = realloc(self->dist, sizeof(double *) * (size_t)nclasses);
    if (d)
        self->dist = d;
    int *u = realloc(self->uses, sizeof(int) * (size_t)nclasses);
    if (u)
        self->uses = u;
    if (!d || !u)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    memset(d + self->nclasses, 0, sizeof(double *) * (size_t)(nclasses - self->nclasses));
    memset(u + self->nclasses, 0, sizeof(int) * (size_t)(nclasses - self->nclasses));
    self->nclasses = nclasses;
    return 0;
}

void evs_select_cache_set_table(EvsSelectCache *self, const EvsGeoTable *table)
{
    self->table = table;
}

/* 1 when every node has a row in the table */
static int in_table(const EvsGeoTable *t, const int *nodes, int m)
{
    for (int j = 0; j < m; j++)
        if (evs_geotable_row(t, nodes[j]) < 0)
            return 0;
    return 1;
}

void evs_select_cache_clear(EvsSelectCache *self)
{
    for (int k = 0; k < self->nclasses; k++) {
        free(self->dist[k]);
        self->dist[k] = NULL;
    }
}

int evs_select_units(int *chosen, double *cost, const EvsGeoGraph *g, const int *cls, int nphones,
                     const int *cand_off, const int *cand, int nclasses, double alpha)
{
    return evs_select_units_cached(chosen, cost, g, cls, nphones, cand_off, cand, nclasses, alpha,
                                   NULL);
}

struct EvsSelector {
    const EvsGeoGraph *g;
    const int *cls, *cand_off, *cand;
    int nphones, nclasses, next, *chosen;
    int maxc; /* the largest candidate pool of the phones */
    double alpha;
    const float *node_pose; /* yaw, pitch per node (borrowed), or NULL: no pose term */
    float *target;          /* yaw, pitch per phone */
    double pose_w;
    double typical;          /* fraction of a pool kept as its typical units (1: all) */
    double *mu;              /* the pool's mean mouth vector */
    double *q;               /* the candidates' distances to it, and their sort */
    double *ev;              /* the candidates' E, for their median */
    double sum_e, sum_dpose; /* of the chosen units: E without the pose term, pose distance */
    EvsSelectCache *cache;
    double *dprev, *dnext, *vp, *vn;
    const double **rows;
    Ranked *rk;
};

void evs_selector_free(EvsSelector **self)
{
    if (!self || !*self)
        return;
    EvsSelector *s = *self;
    free(s->chosen);
    free(s->dprev);
    free(s->dnext);
    free(s->vp);
    free(s->vn);
    free(s->rows);
    free(s->rk);
    free(s->target);
    free(s->ev);
    free(s->mu);
    free(s->q);
    free(s);
    *self = NULL;
}

int evs_selector_new(EvsSelector **out, const EvsGeoGraph *g, const int *cls, int nphones,
                     const int *cand_off, const int *cand, int nclasses, double alpha,
                     EvsSelectCache *cache)
{
    int n = evs_geograph_nodes(g), maxc = 0;
    *out = NULL;
    if (!(alpha >= 0.0 && alpha <= 1.0))
        return evs_fail(EVS_ERR_RANGE, "synth", "alpha %g is outside [0, 1]", alpha);
    for (int i = 0; i < nphones; i++) {
        if (cls[i] < 0 || cls[i] >= nclasses)
            return evs_fail(EVS_ERR_INVAL, "synth", "phone %d: viseme class %d out of range", i,
                            cls[i]);
        int m = cand_off[cls[i] + 1] - cand_off[cls[i]];
        if (m <= 0)
            return evs_fail(EVS_ERR_NOTFOUND, "synth", "phone %d: viseme class %d has no units", i,
                            cls[i]);
        if (m > maxc)
            maxc = m;
    }
    EvsSelector *s = calloc(1, sizeof(*s));
    if (!s)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    *s = (EvsSelector){.g = g,
                       .cls = cls,
                       .cand_off = cand_off,
                       .cand = cand,
                       .nphones = nphones,
                       .nclasses = nclasses,
                       .maxc = maxc,
                       .alpha = alpha,
                       .cache = cache};
    s->chosen = malloc(sizeof(int) * (size_t)(nphones + 1));
    s->dprev = malloc(sizeof(double) * n);
    s->dnext = malloc(sizeof(double) * n);
    s->rk = malloc(sizeof(Ranked) * (size_t)(maxc + 1));
    s->vp = malloc(sizeof(double) * (size_t)(maxc + 1));
    s->vn = malloc(sizeof(double) * (size_t)(maxc + 1));
    s->rows = malloc(sizeof(*s->rows) * (size_t)(maxc + 1));
    if (!s->chosen || !s->dprev || !s->dnext || !s->rk || !s->vp || !s->vn || !s->rows) {
        evs_selector_free(&s);
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    }
    *out = s;
    return 0;
}

int evs_selector_set_pose(EvsSelector *self, const float *node_pose, const float *target,
                          double weight)
{
    if (self->next > 0)
        return evs_fail(EVS_ERR_INVAL, "synth",
                        "selection: the pose is set before the first phone");
    /* with weight 0 the poses are still kept, for evs_selector_stats */
    if (!node_pose || !target || !(weight >= 0)) {
        self->node_pose = NULL;
        return 0;
    }
    if (!self->target && !(self->target = malloc(sizeof(float) * 2 * (size_t)self->nphones)))
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    if (!self->ev && !(self->ev = malloc(sizeof(double) * (size_t)(self->maxc + 1))))
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    memcpy(self->target, target, sizeof(float) * 2 * (size_t)self->nphones);
    self->node_pose = node_pose, self->pose_w = weight;
    return 0;
}

int evs_selector_set_typical(EvsSelector *self, double fraction)
{
    if (self->next > 0)
        return evs_fail(EVS_ERR_INVAL, "synth",
                        "selection: the typical fraction is set before the first phone");
    if (!(fraction > 0 && fraction <= 1))
        return evs_fail(EVS_ERR_RANGE, "synth", "typical fraction %g is outside (0, 1]", fraction);
    self->typical = fraction;
    if (fraction >= 1)
        return 0;
    if ((!self->mu && !(self->mu = malloc(sizeof(double) * (size_t)evs_geograph_dim(self->g)))) ||
        (!self->q && !(self->q = malloc(sizeof(double) * 2 * (size_t)(self->maxc + 1)))))
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    return 0;
}

void evs_selector_stats(const EvsSelector *self, double *mean_e, double *mean_dpose)
{
    int n = self->next > 0 ? self->next : 1;
    *mean_e = self->sum_e / n;
    *mean_dpose = self->node_pose ? self->sum_dpose / n : NAN;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* |pose(node) - target of phone i|^2, in squared degrees */
static double pose_dist2(const EvsSelector *s, int i, int node)
{
    const float *p = s->node_pose + 2 * (size_t)node, *t = s->target + 2 * (size_t)i;
    double dy = p[0] - t[0], dp = p[1] - t[1];
    return dy * dy + dp * dp;
}

/* E(c) += w median(E) (|pose(c) - target| / EVS_SYNTH_POSE_SCALE)^2: a
 * candidate EVS_SYNTH_POSE_SCALE degrees off the target pose costs w times
 * the phone's typical join, whatever the scale of the model's mouth
 * vectors; one at the target's pose costs nothing more. */
static void add_pose_term(EvsSelector *s, int i, int m)
{
    for (int j = 0; j < m; j++)
        s->ev[j] = s->rk[j].e;
    qsort(s->ev, (size_t)m, sizeof(double), cmp_double);
    double med = s->ev[m / 2];
    if (!(med > 0))
        med = s->ev[m - 1] > 0 ? s->ev[m - 1] : 1.0;
    double k = s->pose_w * med / (EVS_SYNTH_POSE_SCALE * EVS_SYNTH_POSE_SCALE);
    for (int j = 0; j < m; j++)
        s->rk[j].e += k * pose_dist2(s, i, s->rk[j].node);
}

/* Keeps of the m ranked candidates the ceil(typical m) (at least 2) nearest
 * the mean mouth of the phone's pool (its mi units ci), and returns their
 * count. Join costs alone take the units whose paths are shortest, which
 * are the least articulated ones (a closed mouth in an open vowel); a unit
 * far from what its context usually looks like is a worse guess of the
 * unseen frame. A filter rather than a cost added to E, so that emphasis
 * still ranks by the paper's E alone: alpha 1 takes the longest path among
 * typical units, not the least typical unit. */
static int keep_typical(EvsSelector *s, int i, const int *ci, int mi, int m)
{
    int dim = evs_geograph_dim(s->g);
    double *dist = s->q, *sorted = s->q + m;
    for (int d = 0; d < dim; d++)
        s->mu[d] = 0.0;
    for (int j = 0; j < mi; j++) {
        const float *x = evs_geograph_point(s->g, ci[j]);
        for (int d = 0; d < dim; d++)
            s->mu[d] += x[d];
    }
    for (int d = 0; d < dim; d++)
        s->mu[d] /= mi;
    for (int j = 0; j < m; j++) {
        const float *x = evs_geograph_point(s->g, s->rk[j].node);
        double q = 0.0;
        for (int d = 0; d < dim; d++)
            q += (x[d] - s->mu[d]) * (x[d] - s->mu[d]);
        dist[j] = sorted[j] = q;
    }
    int keep = (int)ceil(s->typical * m);
    keep = keep < 2 ? 2 : keep > m ? m : keep;
    qsort(sorted, (size_t)m, sizeof(double), cmp_double);
    /* typical for the head it is shown on: the pose term's penalty, on the
     * scale of the pool's own spread, so that a small pool's typical units
     * are not all of the wrong pose */
    if (s->node_pose && s->pose_w > 0) {
        double med = sorted[m / 2] > 0 ? sorted[m / 2] : 1.0;
        double k = s->pose_w * med / (EVS_SYNTH_POSE_SCALE * EVS_SYNTH_POSE_SCALE);
        for (int j = 0; j < m; j++)
            dist[j] = sorted[j] = dist[j] + k * pose_dist2(s, i, s->rk[j].node);
        qsort(sorted, (size_t)m, sizeof(double), cmp_double);
    }
    double limit = sorted[keep - 1];
    int n = 0;
    for (int j = 0; j < m && n < keep; j++)
        if (dist[j] <= limit)
            s->rk[n++] = s->rk[j];
    return n;
}

int evs_selector_next(EvsSelector *self, int *unit, double *cost)
{
    EvsSelector *s = self;
    const EvsGeoGraph *g = s->g;
    const int *cls = s->cls, *cand_off = s->cand_off, *cand = s->cand, *chosen = s->chosen;
    int i = s->next, nphones = s->nphones, n = evs_geograph_nodes(g), rc;
    EvsSelectCache *cache = s->cache;
    const EvsGeoTable *T = cache ? cache->table : NULL;
    double *vp = s->vp, *vn = s->vn;
    if (i >= nphones)
        return evs_fail(EVS_ERR_INVAL, "synth", "selection: all %d phones are chosen", nphones);
    const int *ci = cand + cand_off[cls[i]];
    int mi = cand_off[cls[i] + 1] - cand_off[cls[i]];
    const int *cn = NULL;
    int mn = 0;
    if (i + 1 < nphones)
        cn = cand + cand_off[cls[i + 1]], mn = cand_off[cls[i + 1] + 1] - cand_off[cls[i + 1]];
    /* vp[j] = D(c_{i-1}, c_j), vn[j] = min over c_{i+1} of D(c_j, c_{i+1}) */
    if (T && in_table(T, ci, mi) && (i == 0 || evs_geotable_row(T, chosen[i - 1]) >= 0) &&
        in_table(T, cn, mn)) {
        const double *dp = i > 0 ? evs_geotable_dist(T, evs_geotable_row(T, chosen[i - 1])) : NULL;
        for (int k = 0; k < mn; k++)
            s->rows[k] = evs_geotable_dist(T, evs_geotable_row(T, cn[k]));
        for (int j = 0; j < mi; j++) {
            int cj = evs_geotable_row(T, ci[j]);
            vp[j] = dp ? dp[cj] : 0.0;
            double best = mn > 0 ? INFINITY : 0.0;
            /* from each c_{i+1}, as the multi-source run would sum it */
            for (int k = 0; k < mn; k++) {
                double d = s->rows[k][cj];
                if (d < best)
                    best = d;
            }
            vn[j] = best;
        }
    } else {
        if (i > 0 && (rc = evs_geograph_dijkstra(g, s->dprev, NULL, &chosen[i - 1], 1, ci, mi)) < 0)
            return rc;
        const double *next = s->dnext;
        if (i + 1 < nphones) {
            int k = cls[i + 1];
            /* a set queried once (a rare phone context) only needs the
             * distances to this phone's candidates, which stops early; one
             * queried again gets all its distances kept */
            if (cache && cache->nclasses == s->nclasses &&
                (cache->dist[k] || cache->uses[k]++ > 0)) {
                if (!cache->dist[k]) {
                    if (!(cache->dist[k] = malloc(sizeof(double) * n)))
                        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
                    if ((rc = evs_geograph_dijkstra(g, cache->dist[k], NULL, cn, mn, NULL, 0)) <
                        0) {
                        free(cache->dist[k]);
                        cache->dist[k] = NULL;
                        return rc;
                    }
                }
                next = cache->dist[k];
            } else if ((rc = evs_geograph_dijkstra(g, s->dnext, NULL, cn, mn, ci, mi)) < 0) {
                return rc;
            }
        }
        for (int j = 0; j < mi; j++) {
            vp[j] = i > 0 ? s->dprev[ci[j]] : 0.0;
            vn[j] = i + 1 < nphones ? next[ci[j]] : 0.0;
        }
    }
    int m = 0;
    for (int j = 0; j < mi; j++) {
        if (i > 0 && ci[j] == chosen[i - 1] && mi > 1)
            continue;
        s->rk[m++] = (Ranked){vp[j] + vn[j], ci[j]};
    }
    if (s->typical > 0 && s->typical < 1 && m > 2)
        m = keep_typical(s, i, ci, mi, m);
    if (s->node_pose && s->pose_w > 0 && m > 1)
        add_pose_term(s, i, m);
    qsort(s->rk, (size_t)m, sizeof(Ranked), cmp_ranked);
    int r = (int)lround(s->alpha * (m - 1));
    for (int j = 0; j < mi; j++)
        if (ci[j] == s->rk[r].node) {
            s->sum_e += vp[j] + vn[j];
            break;
        }
    if (s->node_pose)
        s->sum_dpose += sqrt(pose_dist2(s, i, s->rk[r].node));
    s->chosen[i] = s->rk[r].node;
    s->next = i + 1;
    *unit = s->rk[r].node;
    if (cost)
        *cost = s->rk[r].e;
    return i;
}

int evs_select_units_cached(int *chosen, double *cost, const EvsGeoGraph *g, const int *cls,
                            int nphones, const int *cand_off, const int *cand, int nclasses,
                            double alpha, EvsSelectCache *cache)
{
    EvsSelector *s = NULL;
    int rc = evs_selector_new(&s, g, cls, nphones, cand_off, cand, nclasses, alpha, cache);
    for (int i = 0; rc >= 0 && i < nphones; i++)
        rc = evs_selector_next(s, &chosen[i], cost ? &cost[i] : NULL);
    evs_selector_free(&s);
    return rc < 0 ? rc : 0;
}

int evs_select_fixed(int *fixed, const EvsGeoGraph *g, const int *cand_off, const int *cand,
                     int nclasses)
{
    int dim = evs_geograph_dim(g);
    double *mean = calloc((size_t)dim, sizeof(double));
    if (!mean)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    for (int c = 0; c < nclasses; c++) {
        int m = cand_off[c + 1] - cand_off[c];
        fixed[c] = -1;
        if (m <= 0)
            continue;
        memset(mean, 0, sizeof(double) * dim);
        for (int j = 0; j < m; j++) {
            const float *x = evs_geograph_point(g, cand[cand_off[c] + j]);
            for (int d = 0; d < dim; d++)
                mean[d] += x[d] / m;
        }
        double best = INFINITY;
        for (int j = 0; j < m; j++) {
            const float *x = evs_geograph_point(g, cand[cand_off[c] + j]);
            double s = 0;
            for (int d = 0; d < dim; d++)
                s += (x[d] - mean[d]) * (x[d] - mean[d]);
            if (s < best)
                best = s, fixed[c] = cand[cand_off[c] + j];
        }
    }
    free(mean);
    return 0;
}
