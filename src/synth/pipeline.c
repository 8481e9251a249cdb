/* The synthesis pipeline of paper Fig. 1 (visual synthesis block): labels to
 * viseme classes, unit selection with emphasis (II-D, II-E) on the geodesic
 * graph of the mouth vectors (II-C), interpolation and rendering of each
 * frame. Writing video, PNG frames or a re-animated real video (--onto) is
 * the app family's (src/app/synth_run.c).
 */
#include "evs_synth.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "geodesic.h"
#include "interp.h"
#include "sample.h"
#include "select.h"

struct EvsSynth {
    const EvsModel *m;
    EvsSynthParams p;
    EvsGeoGraph *g;
    EvsPhoneSet *ps;
    int *cand_off, *cand; /* units per model viseme class */
    int *fixed;           /* VWS: one unit per class */
    int *run_lo, *run_hi, *edge_lo, *edge_hi;
    int walk_lo, walk_hi; /* real run that drives the upper face */
    int use_carrier;      /* full frames over the carrier (not the still frame) */
    EvsRenderer *r;
    EvsSampleRenderer *sr;    /* real pixels; NULL with eigen_render */
    float **stex;             /* scratch: one real-pixel texture per region */
    EvsSelectCache *cache;    /* lookahead distances per class */
    EvsGeoTable *table;       /* unit-pair geodesics, or NULL (too many units) */
    EvsSynthPlan *streaming;  /* a plan still being planned: it borrows the pools */
    unsigned rendered_look;   /* plan->look the renderer's cached textures are of */
    int64_t *keys;            /* scratch: 2 texture keys per region */
    float *tw;                /* scratch: blend weight per region */
    float **coef_a, **coef_b; /* scratch: the two vectors a region blends */
    int nnodes, *g2f, *f2g;   /* graph node <-> model frame (outliers are no node) */
    float *node_pose;         /* yaw, pitch per graph node */
    float **coef;             /* scratch: one vector per region */
    /* Per-recording appearance (docs/SYNTHESIS.md): off[r] is rank x nclips,
     * each recording's mean coefficients minus the corpus mean mu[r]; xn[r]
     * (rank x nframes) are the coefficients with their recording's offset
     * removed, what selection, interpolation and rendering work on. */
    float **xn, **off, **mu;
    int app_clip; /* recording whose appearance a plan shows by default */
    /* Context pools: the candidates of a phone are the units that share its
     * phone and neighbours (triphone), else its class and neighbouring
     * classes, else its class and left class, else its class (the paper's
     * set), whichever first has ctx_min units. ctx is 6 ints per unit:
     * phone, left phone, right phone, class, left class, right class
     * (CTX_EDGE at a recording's ends). Pools are kept (key, CSR of graph
     * nodes) and share one lookahead cache across sentences. */
    int *ctx;
    int npools, cap_pools, nnodes_pooled, cap_nodes;
    int *pool_key; /* 4 ints per pool: level, a, b, c */
    int *pool_off, *pool_nodes;
};

#define CTX_EDGE (-2)

/* Identifies a plan's appearance for the renderer's texture cache; shared
 * by all synthesisers, so two plans never look alike by chance. */
static _Atomic unsigned look_counter = 1;
/* Lookahead distances kept for at most this many bytes. */
#define POOL_CACHE_BYTES ((size_t)256 << 20)

void evs_synth_params_default(EvsSynthParams *p)
{
    *p = (EvsSynthParams){.beta = 2.0, .knn = -1};
}

const EvsGeoGraph *evs_synth_graph(const EvsSynth *self)
{
    return self->g;
}
int evs_synth_table_units(const EvsSynth *self)
{
    return evs_geotable_size(self->table);
}

EvsRenderer *evs_synth_renderer(EvsSynth *self)
{
    return self->r;
}

void evs_synth_free(EvsSynth **self)
{
    if (!self || !*self)
        return;
    EvsSynth *s = *self;
    evs_geograph_free(&s->g);
    evs_phoneset_free(&s->ps);
    evs_renderer_free(&s->r);
    evs_sample_renderer_free(&s->sr);
    for (int r = 0; s->stex && r < s->m->nregions; r++)
        free(s->stex[r]);
    free(s->stex);
    evs_select_cache_free(&s->cache);
    evs_geotable_free(&s->table);
    free(s->g2f);
    free(s->f2g);
    free(s->node_pose);
    free(s->cand_off);
    free(s->cand);
    free(s->fixed);
    free(s->run_lo);
    free(s->run_hi);
    free(s->edge_lo);
    free(s->edge_hi);
    for (int r = 0; r < s->m->nregions; r++) {
        if (s->coef)
            free(s->coef[r]);
        if (s->coef_a)
            free(s->coef_a[r]);
        if (s->coef_b)
            free(s->coef_b[r]);
        if (s->xn)
            free(s->xn[r]);
        if (s->off)
            free(s->off[r]);
        if (s->mu)
            free(s->mu[r]);
    }
    free(s->ctx);
    free(s->keys);
    free(s->tw);
    free(s->coef_a);
    free(s->coef_b);
    free(s->pool_key);
    free(s->pool_off);
    free(s->pool_nodes);
    free(s->coef);
    free(s->xn);
    free(s->off);
    free(s->mu);
    free(s);
    *self = NULL;
}

/* frames k and k+1 are consecutive in the same recording */
static int consecutive(const EvsModel *m, int k)
{
    return k + 1 < m->nframes && m->frames[k].clip == m->frames[k + 1].clip &&
           m->frames[k + 1].index == m->frames[k].index + 1;
}

/* Graph cache folder: $EVS_CACHE_DIR ("" or "off" disables it), else
 * $XDG_CACHE_HOME/evs, else ~/.cache/evs; only for models big enough that
 * building the graph takes longer than reading it. */
static void synth_cache_dir(char *buf, size_t size, int nframes)
{
    const char *e = getenv("EVS_CACHE_DIR"), *x = getenv("XDG_CACHE_HOME"), *h = getenv("HOME");
    buf[0] = 0;
    if (nframes < EVS_SYNTH_CACHE_MIN)
        return;
    if (e) {
        if (*e && strcmp(e, "off"))
            snprintf(buf, size, "%s", e);
    } else if (x && *x) {
        snprintf(buf, size, "%s/evs", x);
    } else if (h && *h) {
        char base[2048];
        snprintf(base, sizeof(base), "%s/.cache", h);
        mkdir(base, 0777);
        snprintf(buf, size, "%s/evs", base);
    }
}

/* The k-th smallest of a[0..n) (a is reordered): the value a sort would put
 * at k, in linear expected time; the medians below were a quarter of the
 * synthesiser's set-up as sorts. */
static double kth_smallest(double *a, int n, int k)
{
    int lo = 0, hi = n - 1;
    while (lo < hi) {
        double pivot = a[lo + (hi - lo) / 2];
        int i = lo, j = hi;
        while (i <= j) {
            while (a[i] < pivot)
                i++;
            while (a[j] > pivot)
                j--;
            if (i <= j) {
                double t = a[i];
                a[i] = a[j], a[j] = t;
                i++, j--;
            }
        }
        if (k <= j)
            hi = j;
        else if (k >= i)
            lo = i;
        else
            break;
    }
    return a[k];
}

/* Graph nodes: the kept frames whose (appearance-normalised) mouth vector is
 * not a gross outlier of the corpus (robust distance to the median vector
 * above median + 6 MAD: a bad registration, or with --raw-appearance another
 * recording session with other lighting). Hyper-articulated selection (alpha near 1) seeks the most
 * distant units and geodesics would pass through such frames, which shows as
 * colour flicker. When more than a quarter of the frames would go the corpus
 * is taken as it is. */
static int choose_nodes(EvsSynth *s)
{
    const EvsModel *m = s->m;
    const EvsRegion *R = &m->regions[m->mouth];
    const float *xn = s->xn[m->mouth];
    int n = m->nframes, K = R->rank, rc = 0, nout = 0;
    double *col = malloc(sizeof(double) * n), *d = malloc(sizeof(double) * n);
    double *med = malloc(sizeof(double) * K), *tmp = malloc(sizeof(double) * n);
    s->g2f = malloc(sizeof(int) * n);
    s->f2g = malloc(sizeof(int) * n);
    if (!col || !d || !med || !tmp || !s->g2f || !s->f2g) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int j = 0; j < K; j++) {
        for (int k = 0; k < n; k++)
            col[k] = xn[(size_t)k * K + j];
        med[j] = kth_smallest(col, n, n / 2);
    }
    for (int k = 0; k < n; k++) {
        double q = 0;
        for (int j = 0; j < K; j++) {
            double t = xn[(size_t)k * K + j] - med[j];
            q += t * t;
        }
        d[k] = tmp[k] = sqrt(q);
    }
    double md = kth_smallest(tmp, n, n / 2);
    for (int k = 0; k < n; k++)
        tmp[k] = fabs(d[k] - md);
    double thr = md + 6 * 1.4826 * kth_smallest(tmp, n, n / 2);
    for (int k = 0; k < n; k++)
        nout += d[k] > thr;
    if (s->p.keep_outliers || nout > n / 4)
        nout = 0, thr = INFINITY;
    /* frames whose registration failed (tracking residual above 3 times
     * the median, and above EVS_SYNTH_RESIDUAL_FAILED) would be drawn
     * misaligned, as doubled features, from real samples */
    for (int k = 0; k < n; k++)
        tmp[k] = m->frames[k].residual;
    double rthr = fmax(EVS_SYNTH_RESIDUAL_FAILED, 3 * kth_smallest(tmp, n, n / 2));
    int nfail = 0;
    for (int k = 0; k < n; k++)
        nfail += m->frames[k].residual > rthr && d[k] <= thr;
    if (s->p.keep_outliers || nfail > n / 4)
        nfail = 0, rthr = INFINITY;
    s->nnodes = 0;
    for (int k = 0; k < n; k++) {
        int out = d[k] > thr || m->frames[k].residual > rthr;
        s->f2g[k] = out ? -1 : s->nnodes;
        if (!out)
            s->g2f[s->nnodes++] = k;
    }
    if (nout)
        evs_info("synth: %d of %d frames left out of synthesis: their mouth appearance is far "
                 "outside the corpus (another session or lighting?)\n",
                 nout, n);
    if (nfail)
        evs_verbose("synth: %d of %d frames left out of synthesis: tracking residual above %.3f "
                    "(failed alignment)\n",
                    nfail, n, rthr);
end:
    free(col);
    free(d);
    free(med);
    free(tmp);
    return rc;
}

/* Yaw and pitch of every graph node, for the pose term of selection. */
static int node_poses(EvsSynth *s)
{
    if (!(s->node_pose = malloc(sizeof(float) * 2 * (size_t)(s->nnodes + 1))))
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    for (int g = 0; g < s->nnodes; g++) {
        const EvsFrame *f = &s->m->frames[s->g2f[g]];
        s->node_pose[2 * g] = f->yaw, s->node_pose[2 * g + 1] = f->pitch;
    }
    return 0;
}

/* Recordings made in different sessions differ in lighting, white balance
 * and make-up far more than in mouth shape: in a GRID model the leading
 * mouth coefficients mostly tell sessions apart. Each recording's mean
 * coefficient vector (over all its frames, so no labels are needed and a
 * video to be dubbed can be measured the same way) stands for its
 * appearance; removing it lets geodesics, selection and interpolation see
 * articulation only, and a plan then adds back one target appearance, so
 * frames from many sessions render with one lighting. A corpus recorded as
 * one video has a single offset and is unchanged. */
static int normalise(EvsSynth *s)
{
    const EvsModel *m = s->m;
    int n = m->nframes, nc = m->nclips > 0 ? m->nclips : 1;
    int *cnt = calloc((size_t)nc, sizeof(int));
    s->xn = calloc((size_t)m->nregions, sizeof(float *));
    s->off = calloc((size_t)m->nregions, sizeof(float *));
    s->mu = calloc((size_t)m->nregions, sizeof(float *));
    if (!cnt || !s->xn || !s->off || !s->mu)
        goto nomem;
    for (int q = 0; q < n; q++) {
        int c = m->frames[q].clip;
        if (c < 0 || c >= nc) {
            free(cnt);
            return evs_fail(EVS_ERR_FORMAT, "synth", "model frame %d names recording %d of %d", q,
                            c, nc);
        }
        cnt[c]++;
    }
    for (int r = 0; r < m->nregions; r++) {
        const EvsRegion *R = &m->regions[r];
        int K = R->rank;
        double *acc = calloc((size_t)K * (nc + 1), sizeof(double));
        s->xn[r] = malloc(sizeof(float) * (size_t)K * n + 1);
        s->off[r] = calloc((size_t)K * nc + 1, sizeof(float));
        s->mu[r] = calloc((size_t)K + 1, sizeof(float));
        if (!acc || !s->xn[r] || !s->off[r] || !s->mu[r]) {
            free(acc);
            goto nomem;
        }
        double *all = acc + (size_t)K * nc;
        for (int q = 0; q < n; q++) {
            const float *c = EVS_MODEL_COEFFS(R, q);
            double *a = acc + (size_t)m->frames[q].clip * K;
            for (int k = 0; k < K; k++)
                a[k] += c[k], all[k] += c[k];
        }
        for (int k = 0; k < K; k++)
            s->mu[r][k] = (float)(all[k] / n);
        for (int c = 0; c < nc && !s->p.raw_appearance; c++)
            for (int k = 0; k < K && cnt[c]; k++)
                s->off[r][(size_t)c * K + k] =
                    (float)(acc[(size_t)c * K + k] / cnt[c] - all[k] / n);
        for (int q = 0; q < n; q++) {
            const float *c = EVS_MODEL_COEFFS(R, q), *o = s->off[r] + (size_t)m->frames[q].clip * K;
            for (int k = 0; k < K; k++)
                s->xn[r][(size_t)q * K + k] = c[k] - o[k];
        }
        free(acc);
    }
    /* full-frame output pastes the face into the model's source frame, its
     * first kept frame: show that recording's appearance */
    s->app_clip = m->frames[0].clip;
    free(cnt);
    return 0;
nomem:
    free(cnt);
    return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
}

int evs_synth_frame_node(const EvsSynth *self, int frame)
{
    return frame >= 0 && frame < self->m->nframes ? self->f2g[frame] : -1;
}

/* The unit-pair table (evs_geotable_new) when it fits EVS_SYNTH_TABLE_BYTES.
 * Without a cache folder it is rebuilt every run, which pays only for small
 * models: a sentence needs about 2 Dijkstra runs per phone, the table one
 * per unit. */
static int unit_table(EvsSynth *s, const char *cache_dir)
{
    int nu = s->cand_off[s->m->nvisemes], m = 0, rc;
    int *nodes = malloc(sizeof(int) * (size_t)(nu + 1));
    unsigned char *seen = calloc((size_t)s->nnodes, 1);
    if (!nodes || !seen) {
        free(nodes);
        free(seen);
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    }
    for (int k = 0; k < nu; k++)
        if (!seen[s->cand[k]])
            seen[s->cand[k]] = 1, nodes[m++] = s->cand[k];
    free(seen);
    if ((size_t)m * m * sizeof(double) > EVS_SYNTH_TABLE_BYTES ||
        (!cache_dir[0] && m > EVS_SYNTH_TABLE_UNCACHED)) {
        free(nodes);
        return 0;
    }
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    rc = evs_geotable_new(&s->table, s->g, nodes, m, ncpu > 0 ? (int)ncpu : 1, cache_dir);
    free(nodes);
    if (rc < 0)
        return rc;
    evs_select_cache_set_table(s->cache, s->table);
    return 0;
}

int evs_synth_new(EvsSynth **out, const EvsModel *m, const EvsSynthParams *p)
{
    int rc = 0, n = m->nframes;
    EvsSynth *s = calloc(1, sizeof(*s));
    *out = NULL;
    if (!s)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    s->m = m;
    if (p)
        s->p = *p;
    else
        evs_synth_params_default(&s->p);
    if (n < 2 || m->mouth < 0 || m->mouth >= m->nregions || m->regions[m->mouth].rank <= 0) {
        rc = evs_fail(EVS_ERR_FORMAT, "synth", "the model has no usable mouth region (%d frames)",
                      n);
        goto end;
    }
    if (!m->phoneset[0] || m->nvisemes <= 0 || m->nunits <= 0) {
        rc = evs_fail(EVS_ERR_FORMAT, "synth",
                      "the model has no phone labels or units (build it with --labels)");
        goto end;
    }
    if ((rc = evs_phoneset_load(&s->ps, m->phoneset)) < 0)
        goto end;
    evs_model_pose_warn(m, "synth");

    const EvsRegion *R = &m->regions[m->mouth];
    if ((rc = normalise(s)) < 0 || (rc = choose_nodes(s)) < 0 || (rc = node_poses(s)) < 0)
        goto end;
    int nn = s->nnodes;

    /* candidates: the real units of each viseme class that are graph nodes */
    s->cand_off = calloc((size_t)m->nvisemes + 1, sizeof(int));
    s->cand = malloc(sizeof(int) * (size_t)m->nunits);
    s->fixed = malloc(sizeof(int) * (size_t)m->nvisemes);
    s->run_lo = malloc(sizeof(int) * nn), s->run_hi = malloc(sizeof(int) * nn);
    s->edge_lo = malloc(sizeof(int) * nn), s->edge_hi = malloc(sizeof(int) * nn);
    s->coef = calloc((size_t)m->nregions, sizeof(float *));
    s->keys = malloc(sizeof(int64_t) * 2 * (size_t)m->nregions);
    s->tw = malloc(sizeof(float) * (size_t)m->nregions);
    s->coef_a = calloc((size_t)m->nregions, sizeof(float *));
    s->coef_b = calloc((size_t)m->nregions, sizeof(float *));
    if (!s->keys || !s->tw || !s->coef_a || !s->coef_b || !s->cand_off || !s->cand || !s->fixed ||
        !s->run_lo || !s->run_hi || !s->edge_lo || !s->edge_hi || !s->coef) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int r = 0; r < m->nregions; r++)
        if (!(s->coef[r] = malloc(sizeof(float) * (size_t)(m->regions[r].rank + 1))) ||
            !(s->coef_a[r] = malloc(sizeof(float) * (size_t)(m->regions[r].rank + 1))) ||
            !(s->coef_b[r] = malloc(sizeof(float) * (size_t)(m->regions[r].rank + 1)))) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
    for (int u = 0; u < m->nunits; u++) {
        int v = m->units[u].viseme, f = m->units[u].frame;
        if (v < 0 || v >= m->nvisemes || f < 0 || f >= n) {
            rc = evs_fail(EVS_ERR_FORMAT, "synth", "model unit %d is inconsistent", u);
            goto end;
        }
        if (s->f2g[f] >= 0)
            s->cand_off[v + 1]++;
    }
    for (int v = 0; v < m->nvisemes; v++)
        s->cand_off[v + 1] += s->cand_off[v];
    {
        int *fill = calloc((size_t)m->nvisemes, sizeof(int));
        if (!fill) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
        for (int u = 0; u < m->nunits; u++) {
            int v = m->units[u].viseme, node = s->f2g[m->units[u].frame];
            if (node >= 0)
                s->cand[s->cand_off[v] + fill[v]++] = node;
        }
        free(fill);
    }

    if (!(s->ctx = malloc(sizeof(int) * 6 * (size_t)m->nunits))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int u = 0; u < m->nunits; u++) {
        int g = m->units[u].segment, *c = s->ctx + 6 * (size_t)u;
        const EvsSegment *sg = g >= 0 && g < m->nsegments ? &m->segments[g] : NULL;
        const EvsSegment *l = sg && g > 0 && m->segments[g - 1].clip == sg->clip ? sg - 1 : NULL;
        const EvsSegment *r =
            sg && g + 1 < m->nsegments && m->segments[g + 1].clip == sg->clip ? sg + 1 : NULL;
        c[0] = m->units[u].phone, c[3] = m->units[u].viseme;
        c[1] = l ? l->phone : CTX_EDGE, c[4] = l ? l->viseme : CTX_EDGE;
        c[2] = r ? r->phone : CTX_EDGE, c[5] = r ? r->viseme : CTX_EDGE;
    }

    /* runs of consecutive nodes (consecutive frames of one recording): the
     * phone occurrence (dwell of long phones) and the whole recording (edge
     * silences, upper-face walk) */
    /* the upper face prefers the longest run of the recording whose
     * appearance plans show (the source frame's), so by default it is
     * exactly real; another recording's only when that one is much shorter */
    int best_lo = 0, best_len = 0, app_lo = 0, app_len = 0;
    for (int k = 0; k < nn;) {
        int e = k;
        while (e + 1 < nn && consecutive(m, s->g2f[e]) && s->g2f[e + 1] == s->g2f[e] + 1)
            e++;
        for (int j = k; j <= e; j++)
            s->edge_lo[j] = k, s->edge_hi[j] = e;
        if (e - k + 1 > best_len)
            best_len = e - k + 1, best_lo = k;
        if (m->frames[s->g2f[k]].clip == s->app_clip && e - k + 1 > app_len)
            app_len = e - k + 1, app_lo = k;
        k = e + 1;
    }
    if (2 * app_len >= best_len)
        best_lo = app_lo, best_len = app_len;
    /* the walk is in frame indices: a run of consecutive nodes is one of
     * consecutive frames */
    s->walk_lo = s->g2f[best_lo], s->walk_hi = s->g2f[best_lo + best_len - 1];
    /* over the carrier the upper face is the carrier's own face: the walk
     * plays the carrier's frames, and each output frame shows the carrier
     * frame the walk is on */
    s->use_carrier = !s->p.still && m->ncarrier > 1 && m->carrier;
    if (s->use_carrier)
        s->walk_lo = m->carrier_frame[0], s->walk_hi = m->carrier_frame[m->ncarrier - 1];
    for (int k = 0; k < nn; k++) {
        int lo = k, hi = k, seg = m->frames[s->g2f[k]].segment;
        while (lo > s->edge_lo[k] && m->frames[s->g2f[lo - 1]].segment == seg && seg >= 0)
            lo--;
        while (hi < s->edge_hi[k] && m->frames[s->g2f[hi + 1]].segment == seg && seg >= 0)
            hi++;
        s->run_lo[k] = lo, s->run_hi[k] = hi;
    }

    int *clip_of = malloc(sizeof(int) * nn);
    float *x = malloc(sizeof(float) * (size_t)R->rank * nn);
    if (!clip_of || !x) {
        free(clip_of);
        free(x);
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int k = 0; k < nn; k++) {
        clip_of[k] = m->frames[s->g2f[k]].clip;
        memcpy(x + (size_t)k * R->rank, s->xn[m->mouth] + (size_t)s->g2f[k] * R->rank,
               sizeof(float) * R->rank);
    }
    char cache_dir[4096] = "";
    synth_cache_dir(cache_dir, sizeof(cache_dir), nn);
    EvsGeoOpts go = {.beta = s->p.beta > 0 ? s->p.beta : 2.0,
                     .knn = s->p.knn,
                     .gabriel = !s->p.no_gabriel,
                     .group = s->p.no_groups ? NULL : clip_of,
                     .cache_dir = cache_dir};
    if (go.knn < 0)
        go.knn = nn <= EVS_SYNTH_DENSE_MAX ? 0 : EVS_SYNTH_KNN;
    rc = evs_geograph_new(&s->g, x, R->rank, nn, R->rank, &go);
    free(clip_of);
    free(x);
    if (rc < 0)
        goto end;
    if ((rc = evs_select_fixed(s->fixed, s->g, s->cand_off, s->cand, m->nvisemes)) < 0 ||
        (rc = evs_select_cache_new(&s->cache, 0)) < 0)
        goto end;
    if (!s->p.no_selection && !s->p.no_table && (rc = unit_table(s, cache_dir)) < 0)
        goto end;
    EvsRenderOpts ro = {
        .no_blend = s->p.no_blend, .seamless = !s->p.feather_paste, .carrier = s->use_carrier};
    if ((rc = evs_renderer_new(&s->r, m, &ro)) < 0)
        goto end;
    if (!s->p.eigen_render) {
        if ((rc = evs_sample_renderer_new(&s->sr, m, (const float *const *)s->off)) < 0)
            goto end;
        if (!(s->stex = calloc((size_t)m->nregions, sizeof(float *)))) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
        for (int r = 0; r < m->nregions; r++)
            if (!(s->stex[r] = malloc(sizeof(float) * (size_t)m->regions[r].dim))) {
                rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
                goto end;
            }
    }
    evs_verbose("synth: graph over %d of %d frames (%s, beta %g), %d units in %d classes\n", nn, n,
                go.knn ? "k-NN" : "complete", go.beta, s->cand_off[m->nvisemes], m->nvisemes);
    evs_verbose("synth: upper face follows %s frames %d-%d\n",
                m->clip_names[m->frames[s->walk_lo].clip], m->frames[s->walk_lo].index,
                m->frames[s->walk_hi].index);
end:
    if (rc < 0)
        evs_synth_free(&s);
    *out = s;
    return rc;
}

/* Nearest stand-ins for viseme classes a small corpus may lack, by place
 * of articulation and lip shape (docs/SYNTHESIS.md). Chains are followed
 * until a class with units is found. */
static const char *const fallback_table[][2] = {
    /* arpabet, Neti et al. 2000 */
    {"V1", "V3"},
    {"V2", "V1"},
    {"V3", "V4"},
    {"V4", "V3"},
    {"A", "C"},
    {"B", "C"},
    {"C", "B"},
    {"D", "B"},
    {"E", "S"},
    {"F", "C"},
    {"G", "E"},
    {"H", "C"},
    /* Castilian, Table I */
    {"a", "e"},
    {"e", "i"},
    {"i", "e"},
    {"o", "u"},
    {"u", "o"},
    {"labiodental", "bilabial"},
    {"bilabial", "sil"},
    {"interdental", "alveolar"},
    {"alveolar", "interdental"},
    {"palatal", "alveolar"},
    {"velar", "alveolar"},
};

static int model_class(const EvsModel *m, const char *name)
{
    for (int v = 0; v < m->nvisemes; v++)
        if (!strcmp(m->viseme_names[v], name))
            return v;
    return -1;
}

static int class_with_units(const EvsSynth *s, int v, const char *sym, int line, const char *src)
{
    const EvsModel *m = s->m;
    int start = v;
    for (int hop = 0; hop < 8 && v >= 0; hop++) {
        if (s->cand_off[v + 1] > s->cand_off[v]) {
            if (v != start)
                evs_warn("synth",
                         "%s:%d: viseme class %s of '%s' has no units in the model; "
                         "using class %s",
                         src, line, m->viseme_names[start], sym, m->viseme_names[v]);
            return v;
        }
        const char *next = NULL;
        for (size_t k = 0; k < sizeof(fallback_table) / sizeof(fallback_table[0]); k++)
            if (!strcmp(fallback_table[k][0], m->viseme_names[v]))
                next = fallback_table[k][1];
        v = next ? model_class(m, next) : -1;
    }
    return evs_fail(EVS_ERR_NOTFOUND, "synth",
                    "%s:%d: viseme class %s of '%s' has no units in the model and no "
                    "stand-in class has any",
                    src, line, m->viseme_names[start], sym);
}

/* What a plan still being planned holds (evs_synth_plan_stream_new). */
struct EvsPlanStream {
    EvsSynth *owner;
    EvsSelector *sel; /* NULL with no_selection */
    EvsInterp *ip;
    int *pool; /* candidate pool per phone */
    int next;  /* phones whose unit is chosen */
};

static void stream_free(EvsSynthPlan *p)
{
    EvsPlanStream *st = p->stream;
    if (!st)
        return;
    if (st->owner->streaming == p)
        st->owner->streaming = NULL;
    evs_selector_free(&st->sel);
    evs_interp_free(&st->ip);
    free(st->pool);
    free(st);
    p->stream = NULL;
}

void evs_synth_plan_free(EvsSynthPlan **self)
{
    if (!self || !*self)
        return;
    EvsSynthPlan *p = *self;
    stream_free(p);
    free(p->start);
    free(p->end);
    free(p->cls);
    free(p->unit);
    if (p->traj)
        for (int r = 0; r < p->nregions; r++)
            free(p->traj[r]);
    free(p->traj);
    free(p->mouth);
    if (p->app)
        for (int r = 0; r < p->nregions; r++)
            free(p->app[r]);
    free(p->app);
    free(p);
    *self = NULL;
}

/* Pool of graph nodes for key (level, a, b, c), made on first use.
 * @return the pool id or a negative code. */
static int pool_get(EvsSynth *s, int level, int a, int b, int c)
{
    const EvsModel *m = s->m;
    for (int p = 0; p < s->npools; p++) {
        const int *k = s->pool_key + 4 * (size_t)p;
        if (k[0] == level && k[1] == a && k[2] == b && k[3] == c)
            return p;
    }
    /* Room for one more pool: its 4-int key and pool_off[npools + 1]. */
    int need = s->npools + 2, c1 = s->cap_pools, c2 = c1, grc;
    if ((grc = evs__array_grow(&s->pool_key, &c1, need, 4 * sizeof(int))) < 0 ||
        (grc = EVS_ARRAY_GROW(s->pool_off, c2, need)) < 0)
        return grc;
    s->cap_pools = c1;
    if (!s->npools)
        s->pool_off[0] = 0;
    for (int u = 0; u < m->nunits; u++) {
        const int *x = s->ctx + 6 * (size_t)u;
        int node = s->f2g[m->units[u].frame];
        int hit = level == 0   ? x[0] == a && x[1] == b && x[2] == c
                  : level == 1 ? x[3] == a && x[4] == b && x[5] == c
                  : level == 2 ? x[3] == a && x[4] == b
                               : x[3] == a;
        if (!hit || node < 0)
            continue;
        if ((grc = EVS_ARRAY_GROW(s->pool_nodes, s->cap_nodes, s->nnodes_pooled + 1)) < 0)
            return grc;
        s->pool_nodes[s->nnodes_pooled++] = node;
    }
    int *k = s->pool_key + 4 * (size_t)s->npools;
    k[0] = level, k[1] = a, k[2] = b, k[3] = c;
    s->pool_off[++s->npools] = s->nnodes_pooled;
    int rc = evs_select_cache_grow(s->cache, s->npools);
    return rc < 0 ? rc : s->npools - 1;
}

static int model_phone(const EvsModel *m, const char *sym)
{
    /* labels and corpus may spell a phone set in either case (SIL, sil) */
    for (int k = 0; k < m->nphones; k++)
        if (!strcasecmp(m->phone_names[k], sym))
            return k;
    return -1;
}

/* Candidate pool of every phone: the narrowest context with enough units. */
static int choose_pools(EvsSynth *s, const EvsLabels *phones, const int *cls, int *pool)
{
    const EvsModel *m = s->m;
    int n = phones->n, need = s->p.ctx_min > 0 ? s->p.ctx_min : EVS_SYNTH_CTX_MIN;
    int *id = malloc(sizeof(int) * (size_t)n);
    if (!id)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    for (int i = 0; i < n; i++)
        id[i] = model_phone(m, phones->v[i].sym);
    for (int i = 0; i < n; i++) {
        int ph = id[i], lp = i > 0 ? id[i - 1] : CTX_EDGE, rp = i + 1 < n ? id[i + 1] : CTX_EDGE;
        int lc = i > 0 ? cls[i - 1] : CTX_EDGE, rc_ = i + 1 < n ? cls[i + 1] : CTX_EDGE;
        int keys[4][4] = {
            {0, ph, lp, rp}, {1, cls[i], lc, rc_}, {2, cls[i], lc, 0}, {3, cls[i], 0, 0}};
        int first = s->p.no_context ? 3 : ph >= 0 && lp != -1 && rp != -1 ? 0 : 1;
        for (int lv = first; lv < 4; lv++) {
            int p = pool_get(s, keys[lv][0], keys[lv][1], keys[lv][2], keys[lv][3]);
            if (p < 0) {
                free(id);
                return p;
            }
            pool[i] = p;
            if (s->pool_off[p + 1] - s->pool_off[p] >= need)
                break;
        }
    }
    free(id);
    return 0;
}

/* the plan's mouth coefficients as rendered: trajectory plus appearance,
 * for frames [f0, f1) */
static void plan_mouth(const EvsSynth *self, EvsSynthPlan *p, int f0, int f1)
{
    int mo = self->m->mouth, K = p->mouth_rank;
    for (int f = f0; f < f1; f++) {
        float *c = p->mouth + (size_t)f * K;
        evs_traj_eval(c, &p->traj[mo][f], self->xn[mo], K);
        for (int k = 0; k < K; k++)
            c[k] += p->app[mo][k];
    }
}

int evs_synth_appearance_offset(const EvsSynth *self, float *off, int r, const float *mean)
{
    if (r < 0 || r >= self->m->nregions || !mean)
        return evs_fail(EVS_ERR_INVAL, "synth", "no region %d", r);
    /* with --raw-appearance the frames keep their own appearance */
    for (int k = 0; k < self->m->regions[r].rank; k++)
        off[k] = self->p.raw_appearance ? 0.0f : mean[k] - self->mu[r][k];
    return 0;
}

int evs_synth_plan_set_appearance(const EvsSynth *self, EvsSynthPlan *plan, int r,
                                  const float *mean)
{
    if (!plan || r < 0 || r >= self->m->nregions || !mean)
        return evs_fail(EVS_ERR_INVAL, "synth", "no region %d", r);
    int rc = evs_synth_appearance_offset(self, plan->app[r], r, mean);
    if (rc < 0)
        return rc;
    if (r == self->m->mouth)
        plan_mouth(self, plan, 0, plan->ready);
    plan->look = look_counter++;
    return 0;
}

const float *evs_synth_coeffs(const EvsSynth *self, int r)
{
    return r >= 0 && r < self->m->nregions ? self->xn[r] : NULL;
}

/* Output frame at the centre of phone i. */
static int phone_frame(const EvsSynthPlan *p, int i)
{
    long f = lround(0.5 * (p->start[i] + p->end[i]) * p->fps);
    return (int)(f < 0 ? 0 : f >= p->nframes ? p->nframes - 1 : f);
}

/* Tells the selector the pose each phone's unit should have: @p pose per
 * output frame (n of them), or, with NULL, the pose of the model frame the
 * upper face shows at the phone's centre (over the carrier, the carrier
 * frame the mouth is pasted into). */
static int set_target_pose(const EvsSynth *self, EvsSynthPlan *p, const float *pose, int n)
{
    const EvsModel *m = self->m;
    EvsPlanStream *st = p->stream;
    if (!st || !st->sel)
        return 0;
    float *t = malloc(sizeof(float) * 2 * (size_t)p->nphones);
    if (!t)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    int up = m->mouth == 0 && m->nregions > 1 ? 1 : 0;
    for (int i = 0; i < p->nphones; i++) {
        int f = phone_frame(p, i);
        if (pose) {
            f = f < n ? f : n - 1;
            t[2 * i] = pose[2 * f], t[2 * i + 1] = pose[2 * f + 1];
        } else {
            const EvsTrajPoint *q = &p->traj[up][f];
            const EvsFrame *fr = &m->frames[q->t < 0.5f ? q->a : q->b];
            t[2 * i] = fr->yaw, t[2 * i + 1] = fr->pitch;
        }
    }
    /* --no-pose keeps the targets for the verbose report, with no term */
    double w = self->p.no_pose           ? 0.0
               : self->p.pose_weight > 0 ? self->p.pose_weight
                                         : EVS_SYNTH_POSE_WEIGHT;
    int rc = evs_selector_set_pose(st->sel, self->node_pose, t, w);
    free(t);
    return rc;
}

int evs_synth_plan_set_target_pose(const EvsSynth *self, EvsSynthPlan *plan, const float *pose,
                                   int n)
{
    if (!pose || n <= 0)
        return evs_fail(EVS_ERR_INVAL, "synth", "target pose: no frames");
    if (plan->ready > 0 || (plan->stream && plan->stream->next > 0))
        return evs_fail(EVS_ERR_INVAL, "synth", "target pose: the plan has started");
    return set_target_pose(self, plan, pose, n);
}

int evs_synth_plan_advance(EvsSynth *self, EvsSynthPlan *plan, int frame)
{
    const EvsModel *m = self->m;
    EvsPlanStream *st = plan->stream;
    int rc = 0, mo = m->mouth;
    while (st && plan->ready <= frame) {
        int i = st->next, node;
        if (st->sel) {
            if ((rc = evs_selector_next(st->sel, &node, NULL)) < 0)
                break;
        } else {
            node = self->fixed[plan->cls[i]];
        }
        int ready = evs_interp_push(st->ip, node);
        if ((rc = ready) < 0)
            break;
        plan->unit[i] = self->g2f[node];
        st->next = i + 1;
        /* graph nodes back to model frames */
        for (int f = plan->ready; f < ready; f++) {
            EvsTrajPoint *t = &plan->traj[mo][f];
            t->a = self->g2f[t->a], t->b = self->g2f[t->b];
        }
        plan_mouth(self, plan, plan->ready, ready);
        plan->ready = ready;
        if (st->next == plan->nphones) {
            if (st->sel) {
                double e, dp;
                evs_selector_stats(st->sel, &e, &dp);
                evs_verbose("synth: selection: mean join cost %.4g, mean head-pose distance to "
                            "the target %.2f deg (%d phones)\n",
                            e, dp, plan->nphones);
            }
            if (ready != plan->nframes)
                rc = evs_fail(EVS_ERR_INVAL, "synth", "plan ended at frame %d of %d", ready,
                              plan->nframes);
            stream_free(plan);
            st = NULL;
        }
    }
    if (rc < 0) {
        /* a failed plan stays failed: nothing more is planned */
        stream_free(plan);
        return rc;
    }
    return 0;
}

int evs_synth_labels_check(const EvsLabels *labels)
{
    const char *src = labels && labels->source[0] ? labels->source : "labels";
    int rc, n = labels ? labels->n : 0;
    if (n <= 0)
        return evs_fail(EVS_ERR_FORMAT, "synth", "%s: no labels", src);
    if ((rc = evs_labels_validate(labels)) < 0)
        return rc;
    if (labels->v[n - 1].end > EVS_SYNTH_MAX_SECONDS)
        return evs_fail(EVS_ERR_RANGE, "synth",
                        "%s: labels span %.0f s; synthesis is limited to %.0f s per run (split "
                        "the text)",
                        src, labels->v[n - 1].end, EVS_SYNTH_MAX_SECONDS);
    return 0;
}

int evs_synth_plan_new(EvsSynth *self, EvsSynthPlan **out, const EvsLabels *phones, double alpha,
                       double fps, int nframes)
{
    int rc = evs_synth_plan_stream_new(self, out, phones, alpha, fps, nframes);
    if (rc >= 0 && (rc = evs_synth_plan_advance(self, *out, INT_MAX - 1)) < 0)
        evs_synth_plan_free(out);
    return rc;
}

int evs_synth_plan_stream_new(EvsSynth *self, EvsSynthPlan **out, const EvsLabels *phones,
                              double alpha, double fps, int nframes)
{
    const EvsModel *m = self->m;
    int rc = 0, n = phones ? phones->n : 0;
    int *pscls = NULL;
    EvsPhoneSet *lps = NULL;
    EvsSynthPlan *p = NULL;
    const char *src = phones && phones->source[0] ? phones->source : "labels";
    *out = NULL;
    if (!(alpha >= 0 && alpha <= 1))
        return evs_fail(EVS_ERR_RANGE, "synth", "alpha %g is outside [0, 1]", alpha);
    if (!(fps > 0 && fps <= 1000))
        return evs_fail(EVS_ERR_RANGE, "synth", "frame rate %g is outside (0, 1000]", fps);
    if ((rc = evs_synth_labels_check(phones)) < 0)
        return rc;
    double dur = phones->v[n - 1].end;
    if (phones->level == EVS_LEVEL_WORD)
        return evs_fail(EVS_ERR_FORMAT, "synth",
                        "%s: word-level labels need the speech (--audio or --onto) to derive "
                        "phones",
                        src);
    if (nframes <= 0)
        nframes = (int)lround(dur * fps);
    if (nframes <= 0)
        return evs_fail(EVS_ERR_FORMAT, "synth", "%s: labels last %.3f s, less than one frame", src,
                        dur);

    /* phones -> classes of a phone set -> the model's classes by name. The
     * model's own set is tried first (a phone set guessed from the symbols
     * may be wrong); labels in another set map through its class names. */
    const EvsPhoneSet *ps = self->ps;
    if (!(p = calloc(1, sizeof(*p))) || !(pscls = malloc(sizeof(int) * n))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    if ((rc = evs_labels_to_visemes(pscls, phones, ps, NULL)) < 0) {
        int rc2 = -1;
        if (phones->phoneset[0] && strcasecmp(phones->phoneset, m->phoneset) &&
            evs_phoneset_load(&lps, phones->phoneset) == 0)
            rc2 = evs_labels_to_visemes(pscls, phones, lps, NULL);
        if (rc2 < 0) {
            /* report against the model's set, where the first miss was */
            evs_error_clear();
            rc = evs_labels_to_visemes(pscls, phones, self->ps, NULL);
            goto end;
        }
        evs_error_clear();
        ps = lps;
        rc = 0;
    }
    p->nframes = nframes, p->fps = fps, p->nphones = n, p->nregions = m->nregions;
    p->start = malloc(sizeof(double) * n), p->end = malloc(sizeof(double) * n);
    p->cls = malloc(sizeof(int) * n), p->unit = malloc(sizeof(int) * n);
    p->traj = calloc((size_t)m->nregions, sizeof(EvsTrajPoint *));
    p->mouth_rank = m->regions[m->mouth].rank;
    p->mouth = malloc(sizeof(float) * (size_t)p->mouth_rank * nframes);
    p->app = calloc((size_t)m->nregions, sizeof(float *));
    if (!p->start || !p->end || !p->cls || !p->unit || !p->traj || !p->mouth || !p->app) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int i = 0; i < n; i++) {
        const EvsLabel *l = &phones->v[i];
        const char *cname = evs_phoneset_class_name(ps, pscls[i]);
        int v = cname ? model_class(m, cname) : -1;
        if (v < 0) {
            rc = evs_fail(EVS_ERR_NOTFOUND, "synth",
                          "%s:%d: '%s' is in viseme class %s, which model phone set %s lacks", src,
                          l->line, l->sym, cname ? cname : "?", m->phoneset);
            goto end;
        }
        if ((rc = class_with_units(self, v, l->sym, l->line, src)) < 0)
            goto end;
        p->cls[i] = rc;
        rc = 0;
        p->start[i] = l->start, p->end[i] = l->end;
    }

    /* an earlier plan still being planned borrows the pools, which this
     * one may grow: finish it first */
    if (self->streaming && (rc = evs_synth_plan_advance(self, self->streaming, INT_MAX - 1)) < 0)
        goto end;
    EvsPlanStream *st = p->stream = calloc(1, sizeof(*st));
    if (!st) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    st->owner = self;
    if (!self->p.no_selection) {
        if (!(st->pool = malloc(sizeof(int) * n))) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
        if ((size_t)self->npools * self->nnodes * sizeof(double) > POOL_CACHE_BYTES)
            evs_select_cache_clear(self->cache);
        if ((rc = choose_pools(self, phones, p->cls, st->pool)) < 0 ||
            (rc = evs_selector_new(&st->sel, self->g, st->pool, n, self->pool_off, self->pool_nodes,
                                   self->npools, alpha, self->cache)) < 0 ||
            (rc = evs_selector_set_typical(st->sel, self->p.no_typical    ? 1.0
                                                    : self->p.typical > 0 ? self->p.typical
                                                                          : EVS_SYNTH_TYPICAL)) < 0)
            goto end;
    }
    for (int r = 0; r < m->nregions; r++)
        if (!(p->traj[r] = malloc(sizeof(EvsTrajPoint) * (size_t)nframes))) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
    EvsInterpOpts io = {.fps = fps,
                        .nframes = nframes,
                        .corpus_fps = m->fps > 0 ? m->fps : EVS_FPS_FALLBACK,
                        .run_lo = self->run_lo,
                        .run_hi = self->run_hi,
                        .edge_lo = self->edge_lo,
                        .edge_hi = self->edge_hi,
                        .linear = self->p.linear};
    if ((rc = evs_interp_new(&st->ip, p->traj[m->mouth], self->g, p->start, p->end, n, &io)) < 0)
        goto end;
    /* eyes, brows and the rest of the face follow one real recording, so
     * blinks and small head-texture changes are real and never freeze */
    for (int r = 0; r < m->nregions; r++)
        if (r != m->mouth && (rc = evs_interp_walk(p->traj[r], self->walk_lo, self->walk_hi, fps,
                                                   io.corpus_fps, nframes)) < 0)
            goto end;
    /* each phone's unit near the pose of the head it will be shown on */
    if (m->nregions > 1 && (rc = set_target_pose(self, p, NULL, 0)) < 0)
        goto end;
    for (int r = 0; r < m->nregions; r++) {
        int K = m->regions[r].rank;
        if (!(p->app[r] = malloc(sizeof(float) * (size_t)K + 1))) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
        memcpy(p->app[r], self->off[r] + (size_t)self->app_clip * K, sizeof(float) * K);
    }
    p->look = look_counter++;
    self->streaming = p;
end:
    free(pscls);
    evs_phoneset_free(&lps);
    if (rc < 0)
        evs_synth_plan_free(&p);
    *out = p;
    return rc;
}

int evs_synth_frame_source(const EvsSynth *self, const EvsSynthPlan *plan, int f, int *k)
{
    const EvsModel *m = self->m;
    *k = -1;
    if (!self->use_carrier)
        return 0;
    if (f < 0 || f >= plan->ready)
        return evs_fail(EVS_ERR_INVAL, "synth", "frame %d is not planned", f);
    /* the carrier frame the upper face shows (the nearer of a blend) */
    int r = m->mouth == 0 && m->nregions > 1 ? 1 : 0;
    const EvsTrajPoint *t = &plan->traj[r][f];
    int n = t->t < 0.5f ? t->a : t->b;
    *k = n - m->carrier_frame[0];
    *k = *k < 0 ? 0 : *k >= m->ncarrier ? m->ncarrier - 1 : *k;
    return 0;
}

int evs_synth_frame_paste(EvsSynth *self, EvsImage *frame, int k, const EvsImage *canon, int has_bg)
{
    if (k < 0)
        return evs_renderer_frame_update(self->r, frame, canon, has_bg);
    return evs_renderer_carrier(self->r, frame, canon, k);
}

int evs_synth_frame(EvsSynth *self, EvsImage *frame, const EvsSynthPlan *plan, int f,
                    const EvsImage *canon, int has_bg)
{
    int k, rc = evs_synth_frame_source(self, plan, f, &k);
    return rc < 0 ? rc : evs_synth_frame_paste(self, frame, k, canon, has_bg);
}

int evs_synth_render_region(EvsSynth *self, float *tex, const EvsSynthPlan *plan, int f, int r)
{
    const EvsModel *m = self->m;
    if (f < 0 || f >= plan->ready || r < 0 || r >= m->nregions)
        return evs_fail(EVS_ERR_INVAL, "synth", "frame %d or region %d outside the plan", f, r);
    const EvsTrajPoint *t = &plan->traj[r][f];
    if (self->sr)
        return evs_sample_renderer_region(self->sr, tex, r, t, plan->app[r], plan->look);
    int K = m->regions[r].rank;
    evs_traj_eval(self->coef[r], t, self->xn[r], K);
    for (int k = 0; k < K; k++)
        self->coef[r][k] += plan->app[r][k];
    return evs_model_reconstruct_region(m, tex, r, self->coef[r]);
}

int evs_synth_render(EvsSynth *self, EvsImage *canon, const EvsSynthPlan *plan, int f)
{
    const EvsModel *m = self->m;
    if (f < 0 || f >= plan->nframes)
        return evs_fail(EVS_ERR_INVAL, "synth", "frame %d outside the plan", f);
    if (f >= plan->ready)
        return evs_fail(EVS_ERR_INVAL, "synth", "frame %d is not planned yet (%d are)", f,
                        plan->ready);
    if (self->sr) {
        int rc;
        for (int r = 0; r < m->nregions; r++)
            if ((rc = evs_sample_renderer_region(self->sr, self->stex[r], r, &plan->traj[r][f],
                                                 plan->app[r], plan->look)) < 0)
                return rc;
        return evs_renderer_face_textures(self->r, canon, (const float *const *)self->stex);
    }
    /* a region showing one real frame (t = 0: the upper-face walk at the
     * corpus rate) has that frame's texture each time: keyed by frame */
    int64_t *keys = self->keys, *keys_b = self->keys + m->nregions;
    float *tw = self->tw;
    if (plan->look != self->rendered_look) {
        evs_renderer_forget(self->r);
        self->rendered_look = plan->look;
    }
    /* and a region between two real frames is the blend of theirs: the
     * mouth's path visits each node for a few frames */
    for (int r = 0; r < m->nregions; r++) {
        int K = m->regions[r].rank;
        const EvsTrajPoint *t = &plan->traj[r][f];
        evs_traj_eval(self->coef[r], t, self->xn[r], K);
        const float *xa = self->xn[r] + (size_t)t->a * K, *xb = self->xn[r] + (size_t)t->b * K;
        for (int k = 0; k < K; k++) {
            self->coef[r][k] += plan->app[r][k];
            self->coef_a[r][k] = xa[k] + plan->app[r][k];
            self->coef_b[r][k] = xb[k] + plan->app[r][k];
        }
        keys[r] = t->a, keys_b[r] = t->b, tw[r] = t->t;
    }
    return evs_renderer_face_blend(self->r, canon, (const float *const *)self->coef,
                                   (const float *const *)self->coef_a,
                                   (const float *const *)self->coef_b, tw, keys, keys_b);
}
