/* Hold-out resynthesis (`evs eval`): register held-out clips into the model's
 * canonical face frame (tracker of paper III-A plus a similarity refinement
 * against the PSFAM, eq. 2-3), resynthesise each sentence (II-C..E) with the
 * full method at each alpha and the VWS / linear / PWB / mean-viseme
 * baselines, and score them against the real registered frames.
 */
#include "eval_report.h"
#include "evs_app.h"
#include "evs_eval.h"
#include "evs_media.h"
#include "evs_model.h"
#include "evs_phon.h"
#include "evs_synth.h"
#include "evs_track.h"
#include "evs_vision.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* Frames searched for the first detection, as evs build does. */
#define DETECT_TRIES 50
/* The off-basis residual of rendered mouths is sampled on every n-th frame
 * (a projection per frame costs as much as the render). */
#define RESID_EVERY 5
/* A clip with more lost frames than this fraction is not scored. */
#define MAX_LOST_FRACTION 0.5
/* The lip box, in face-box units (u across, v down from the detector box's
 * top): the part of the mouth mask that shows lips, teeth and the mouth
 * opening. The mouth region also holds jaw and chin, whose smooth skin
 * would dilute the detail measures. Checked on GRID s1 registered frames. */
static const double LIP_BOX[4] = {0.28, 0.72, 0.69, 0.97};
/* Dark (open mouth) pixels: luma below this fraction of the lip box's mean
 * luma. Relative, so a session's lighting moves the threshold with the
 * image; at 0.5 only the darkest core of GRID s1 openings counted (0.36 %
 * of the lip box against 1.2 % at 0.6, two held-out clips). */
#define DARK_REL 0.6

enum { SYS_VWS, SYS_LINEAR, SYS_PWB, SYS_MEANVIS, SYS_RAW, SYS_NOCTX, SYS_SNAP, SYS_EIGEN, NBASE };

void evs_app_eval_opts_default(EvsEvalOpts *o)
{
    static const double a[] = {0, 0.2, 0.5, 0.8, 1};
    memset(o, 0, sizeof(*o));
    o->nalphas = 5;
    memcpy(o->alphas, a, sizeof(a));
    o->mismatches = 1;
    o->max_residual = 0.045;
}

int evs_app_eval_alphas_parse(EvsEvalOpts *o, const char *list)
{
    const char *p = list;
    int n = 0;
    while (*p) {
        char *e;
        errno = 0;
        double v = strtod(p, &e);
        if (e == p || errno)
            return evs_fail(EVS_ERR_USAGE, "eval",
                            "--alpha: '%s' is not a comma-separated list "
                            "of numbers",
                            list);
        if (!(v >= 0 && v <= 1))
            return evs_fail(EVS_ERR_RANGE, "eval", "--alpha: %g is outside [0, 1]", v);
        if (n == EVS_EVAL_MAX_ALPHAS)
            return evs_fail(EVS_ERR_RANGE, "eval", "--alpha: more than %d values",
                            EVS_EVAL_MAX_ALPHAS);
        o->alphas[n++] = v;
        p = e;
        if (*p == ',')
            p++;
        else if (*p)
            return evs_fail(EVS_ERR_USAGE, "eval", "--alpha: unexpected '%c' in '%s'", *p, list);
    }
    if (!n)
        return evs_fail(EVS_ERR_USAGE, "eval", "--alpha: empty list");
    o->nalphas = n;
    return 0;
}

/* Label file of a clip: the file itself, or the entry of a directory with
 * the clip's base name (any extension), as evs build matches them. */
static int find_labels(const char *spec, const char *video, const char *name, char *out,
                       size_t size)
{
    struct stat st;
    if (stat(spec, &st) != 0)
        return evs_fail(EVS_ERROR(errno), "eval", "%s: %s", spec, strerror(errno));
    if (!S_ISDIR(st.st_mode)) {
        char bn[256];
        evs_path_base(bn, sizeof(bn), spec);
        if (strcmp(bn, name))
            return evs_fail(EVS_ERR_NOTFOUND, "eval", "%s: the only label file, %s, is for '%s'",
                            video, spec, bn);
        snprintf(out, size, "%s", spec);
        return 0;
    }
    int found = evs_dir_find_base(out, size, spec, name);
    if (found == 0)
        return evs_fail(EVS_ERR_NOTFOUND, "eval", "%s: no label file named %s.* in %s", video, name,
                        spec);
    return found < 0 ? found : 0;
}

/* ------------------------------------------------------- registration */

/* Registered frames kept in memory per clip: every frame of a GRID
 * sentence (75 at 169x183 take 28 MB), about 10 s at that size. */
#define CACHE_BYTES (96u << 20)

/* A held-out clip. Its first registered frames (up to CACHE_BYTES) are kept
 * once warped; the later ones are decoded again and warped on each pass
 * over them (clip_frame), so memory does not grow with the clip's length. */
typedef struct Clip {
    int n; /* frames decoded */
    double dur;
    EvsLabels *phones;
    const char *path;
    int width, height;   /* the model's canonical frame */
    EvsWarp *warp;       /* n frame -> canonical warps (NULL: not registered) */
    unsigned char *lost; /* n flags: frames the tracker lost */
    int ncache;
    EvsImage **cache; /* the first ncache registered frames, once warped */
    /* the stream: the reader, and the last two warped frames past the
     * cache in slots f & 1 */
    EvsVideoReader *rd;
    int at; /* index of the frame decoded last */
    int key[2];
    EvsImage *slot[2];
} Clip;

static void clip_stream_close(Clip *c)
{
    evs_video_free(&c->rd);
    for (int k = 0; k < 2; k++)
        evs_image_free(&c->slot[k]), c->key[k] = -1;
}

/* What is left of a scored clip: its labels (other clips' lip-sync). */
static void clip_drop_frames(Clip *c)
{
    clip_stream_close(c);
    for (int i = 0; c->cache && i < c->ncache; i++)
        evs_image_free(&c->cache[i]);
    free(c->cache), free(c->warp), free(c->lost);
    c->cache = NULL, c->warp = NULL, c->lost = NULL, c->ncache = 0;
}

static void clip_clear(Clip *c)
{
    clip_drop_frames(c);
    evs_labels_free(&c->phones);
    memset(c, 0, sizeof(*c));
}

/* Registered frame @p f of a clip into *out (NULL when the tracker lost
 * it). Past the cache, valid until a frame two or more later is asked
 * for: passes go in increasing order, and f - 1 stays at hand. An earlier
 * frame past the cache reopens the clip. */
static int clip_frame(Clip *c, int f, const EvsImage **out)
{
    int rc;
    *out = NULL;
    if (f < 0 || f >= c->n || !c->warp)
        return evs_fail(EVS_ERR_RANGE, "eval", "%s: no frame %d", c->path, f);
    if (c->lost[f])
        return 0;
    EvsImage **hit = f < c->ncache ? &c->cache[f] : c->key[f & 1] == f ? &c->slot[f & 1] : NULL;
    if (hit && *hit) {
        *out = *hit;
        return 0;
    }
    if (!c->rd || f <= c->at) {
        clip_stream_close(c);
        if ((rc = evs_video_open(&c->rd, c->path, 0)) < 0)
            return rc;
        c->at = -1;
    }
    while (c->at < f) {
        EvsImage *im = NULL, **dst;
        double pts;
        if ((rc = evs_video_read(c->rd, &im, &pts, EVS_PIX_RGB24)) < 0)
            return rc;
        if (rc == 0)
            return evs_fail(EVS_ERR_FORMAT, "eval", "%s: %d frames on a second reading, %d before",
                            c->path, c->at + 1, c->n);
        int i = ++c->at;
        if (c->lost[i])
            continue;
        if (i < c->ncache) {
            if (c->cache[i])
                continue;
            dst = &c->cache[i];
        } else if (i >= f - 1) {
            dst = &c->slot[i & 1];
            c->key[i & 1] = -1;
        } else
            continue;
        if (!*dst && (rc = evs_image_alloc(dst, c->width, c->height, EVS_PIX_RGBF)) < 0)
            return rc;
        if ((rc = evs_warp_image(*dst, im, &c->warp[i])) < 0)
            return rc;
        if (i >= c->ncache)
            c->key[i & 1] = i;
    }
    *out = f < c->ncache ? c->cache[f] : c->slot[f & 1];
    return 0;
}

/* Off-basis energy and centred energy of a texture in region r. */
static void region_energy(const EvsModel *m, int r, const float *tex, float *c, float *rec,
                          double *off, double *centred)
{
    const EvsRegion *R = &m->regions[r];
    evs_model_project_region(m, c, r, tex);
    evs_model_reconstruct_region(m, rec, r, c);
    double o = 0, z = 0;
    for (int i = 0; i < R->dim; i++) {
        double d = tex[i] - rec[i], q = tex[i] - R->mean[i];
        o += d * d, z += q * q;
    }
    *off += o, *centred += z;
}

typedef struct Scratch {
    float *tex, *c, *rec;
    EvsImage *canon;
} Scratch;

/* Texture energy (all regions) that the model's bases leave unexplained,
 * over frames @p f[] warped by w[i] o delta. Not normalised by the centred
 * energy: that would reward moving the face away from the model's mean. */
static double unexplained(const EvsModel *m, EvsImage **f, const EvsWarp *w, int nf,
                          const EvsWarp *delta, Scratch *s)
{
    double off = 0, cen = 0;
    for (int i = 0; i < nf; i++) {
        EvsWarp wi = evs_warp_compose(&w[i], delta);
        if (evs_warp_image(s->canon, f[i], &wi) < 0)
            return INFINITY;
        for (int r = 0; r < m->nregions; r++) {
            evs_region_gather(&m->regions[r], s->tex, s->canon);
            region_energy(m, r, s->tex, s->c, s->rec, &off, &cen);
        }
    }
    (void)cen;
    return off;
}

/* Absolute RMS residual off the bases (texture units) and the mean
 * squared coefficient in units of the training spread (about 1 for faces
 * like the training ones), over all regions. */
static void registration_stats(const EvsModel *m, EvsImage **f, const EvsWarp *w, int nf,
                               const EvsWarp *delta, Scratch *s, double *resid, double *mahal,
                               double *unexpl)
{
    double off = 0, cnt = 0, mh = 0, mc = 0, cen = 0;
    for (int i = 0; i < nf; i++) {
        EvsWarp wi = evs_warp_compose(&w[i], delta);
        if (evs_warp_image(s->canon, f[i], &wi) < 0)
            return;
        for (int r = 0; r < m->nregions; r++) {
            const EvsRegion *R = &m->regions[r];
            double o = 0, z = 0;
            evs_region_gather(R, s->tex, s->canon);
            region_energy(m, r, s->tex, s->c, s->rec, &o, &z);
            off += o, cnt += R->dim, cen += z;
            for (int k = 0; k < R->rank; k++) {
                double var = 0;
                for (int n = 0; n < m->nframes; n++) {
                    double v = EVS_MODEL_COEFFS(R, n)[k];
                    var += v * v;
                }
                var /= m->nframes > 0 ? m->nframes : 1;
                if (var > 0)
                    mh += s->c[k] * s->c[k] / var, mc++;
            }
        }
    }
    *resid = cnt ? sqrt(off / cnt) : NAN;
    *mahal = mc ? mh / mc : NAN;
    *unexpl = cen > 0 ? off / cen : NAN;
}

/* Canonical -> canonical similarity about the face-box centre. */
static EvsWarp delta_warp(const EvsModel *m, const double p[4])
{
    double cx = m->face_box[0] + m->face_box[2] / 2, cy = m->face_box[1] + m->face_box[3] / 2;
    double s = exp(p[2]), a = s * cos(p[3]), b = s * sin(p[3]);
    EvsWarp d = {a, b, cx - (a * cx - b * cy) + p[0], cy - (b * cx + a * cy) + p[1]};
    return d;
}

/* The tracker places the clip by its own detection, which differs from the
 * model's by a few pixels; one similarity for the whole clip, found by
 * coordinate descent on the model's reconstruction error, puts it in the
 * model's frame (the per-frame motion stays the tracker's). */
static double refine(const EvsModel *m, EvsImage **f, const EvsWarp *w, int nf, EvsWarp *best,
                     Scratch *s)
{
    double p[4] = {0, 0, 0, 0}, step[4] = {4, 4, 0.04, 0.04};
    EvsWarp d = delta_warp(m, p);
    double e = unexplained(m, f, w, nf, &d, s);
    for (int level = 0; level < 5; level++) {
        int improved = 1;
        for (int it = 0; improved && it < 12; it++) {
            improved = 0;
            for (int k = 0; k < 4; k++)
                for (int sg = -1; sg <= 1; sg += 2) {
                    double q[4] = {p[0], p[1], p[2], p[3]};
                    q[k] += sg * step[k];
                    EvsWarp dq = delta_warp(m, q);
                    double eq = unexplained(m, f, w, nf, &dq, s);
                    if (eq < e) {
                        e = eq, memcpy(p, q, sizeof(p)), improved = 1;
                        break;
                    }
                }
        }
        for (int k = 0; k < 4; k++)
            step[k] /= 2;
    }
    *best = delta_warp(m, p);
    evs_verbose("eval: refinement shift %.2f, %.2f px, scale %.3f, turn %.3f rad\n", p[0], p[1],
                exp(p[2]), p[3]);
    return e;
}

/* Frames kept for the refinement: every REFINE_EVERY-th tracked frame, at
 * most REFINE_MAX of them (the similarity is one per clip). */
#define REFINE_EVERY 15
#define REFINE_MAX 64

/* Decode and track @p path frame by frame, then refine the clip's
 * similarity on a few kept frames. Sets c->warp and c->lost; a clip that
 * cannot be registered returns 0 with @p reason filled and no warps. */
static int register_clip(const EvsModel *m, const char *path, const EvsEvalOpts *o, Clip *c,
                         EvsEvalClip *ec)
{
    int rc = 0, cap = 0, lcap = 0, first = -1, tried = 0, ns = 0, nlost = 0;
    EvsVideoReader *rd = NULL;
    EvsImage *f = NULL, *sf[REFINE_MAX] = {NULL};
    EvsTracker *t = NULL;
    EvsWarp *warps = NULL, sw[REFINE_MAX];
    unsigned char *lost = NULL;
    Scratch s = {0};
    double pts;
    EvsRect face;
    c->path = path, c->width = m->width, c->height = m->height, c->at = -1;
    c->key[0] = c->key[1] = -1;
    /* the model's canonical frame, placed on this clip's detection below */
    EvsFaceGeom g = {
        m->width, m->height, {m->face_box[0], m->face_box[1], m->face_box[2], m->face_box[3]}};
    if ((rc = evs_video_open(&rd, path, 0)) < 0)
        goto end;
    while ((rc = evs_video_read(rd, &f, &pts, EVS_PIX_RGB24)) > 0) {
        int i = c->n;
        if ((rc = EVS_ARRAY_GROW(warps, cap, i + 1)) < 0 ||
            (rc = EVS_ARRAY_GROW(lost, lcap, i + 1)) < 0)
            goto end;
        lost[i] = 1, warps[i] = evs_warp_identity();
        c->n++;
        if (i == 0 && (f->width != m->src_width || f->height != m->src_height))
            evs_verbose("eval: %s is %dx%d, the model's corpus %dx%d\n", path, f->width, f->height,
                        m->src_width, m->src_height);
        /* Every frame of the first DETECT_TRIES, then every 10th: real
         * clips can open with a broken GOP of grey frames. */
        if (first < 0 && (i < DETECT_TRIES || i % 10 == 0)) {
            tried++;
            rc = evs_face_detect(&face, f);
            if (rc == EVS_ERR_NOFACE) {
                evs_error_clear(), rc = 0;
                continue;
            }
            if (rc < 0)
                goto end;
            first = i;
            double sc = face.w / m->face_box[2];
            EvsWarp w0 = {sc, 0, face.x - sc * m->face_box[0], face.y - sc * m->face_box[1]};
            if ((rc = evs_tracker_new(&t, NULL)) < 0 || (rc = evs_tracker_init(t, f, &w0, &g)) < 0)
                goto end;
        }
        if (first < 0)
            continue;
        EvsTrackResult tr;
        if ((rc = evs_tracker_step(t, &tr, f)) < 0)
            goto end;
        warps[i] = tr.warp, lost[i] = tr.lost != 0;
        if (i % REFINE_EVERY == 0 && ns < REFINE_MAX && !lost[i]) {
            if ((rc = evs_image_copy(&sf[ns], f)) < 0)
                goto end;
            sw[ns++] = warps[i];
        }
    }
    if (rc < 0)
        goto end;
    ec->nframes = c->n;
    c->dur = c->n / (m->fps > 0 ? m->fps : EVS_FPS_FALLBACK);
    if (c->n < 2) {
        snprintf(ec->reason, sizeof(ec->reason), "fewer than 2 video frames");
        goto end;
    }
    if (first < 0) {
        snprintf(ec->reason, sizeof(ec->reason), "no face in any of %d frames searched", tried);
        goto end;
    }
    for (int i = 0; i < c->n; i++)
        nlost += lost[i];
    ec->lost = nlost;
    if (nlost > MAX_LOST_FRACTION * c->n) {
        snprintf(ec->reason, sizeof(ec->reason), "tracking lost on %d of %d frames", nlost, c->n);
        goto end;
    }
    int maxdim = 0;
    for (int r = 0; r < m->nregions; r++)
        if (m->regions[r].dim > maxdim)
            maxdim = m->regions[r].dim;
    s.tex = malloc(sizeof(float) * (size_t)maxdim);
    s.rec = malloc(sizeof(float) * (size_t)maxdim);
    s.c = malloc(sizeof(float) * 512);
    if (!s.tex || !s.rec || !s.c ||
        (rc = evs_image_alloc(&s.canon, m->width, m->height, EVS_PIX_RGBF)) < 0) {
        rc = rc < 0 ? rc : evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
        goto end;
    }
    EvsWarp delta;
    refine(m, sf, sw, ns, &delta, &s);
    ec->abs_residual = NAN, ec->mahal = NAN;
    registration_stats(m, sf, sw, ns, &delta, &s, &ec->abs_residual, &ec->mahal, &ec->unexplained);
    evs_verbose("eval: %s: unexplained %.3f, residual %.4f, mahalanobis %.2f\n", path,
                ec->unexplained, ec->abs_residual, ec->mahal);
    /* Another person (or a badly placed face) leaves several times the
     * texture error of the model's own person; see docs/EVALUATION.md for
     * the calibration of the default. */
    if (!(ec->abs_residual <= o->max_residual)) {
        snprintf(ec->reason, sizeof(ec->reason),
                 "the model cannot explain this face (RMS residual %.3f > %.3f, %.0f %% of "
                 "its texture variance unexplained): not the model's person, or misregistered",
                 ec->abs_residual, o->max_residual, 100 * ec->unexplained);
        goto end;
    }
    for (int i = 0; i < c->n; i++)
        if (!lost[i])
            warps[i] = evs_warp_compose(&warps[i], &delta);
    c->ncache = (int)(CACHE_BYTES / (sizeof(float) * 3 * (size_t)m->width * m->height));
    c->ncache = c->ncache < c->n ? c->ncache : c->n;
    if (!(c->cache = calloc((size_t)c->ncache + 1, sizeof(*c->cache)))) {
        rc = evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
        goto end;
    }
    c->warp = warps, c->lost = lost, warps = NULL, lost = NULL;
    ec->registered = 1;
end:
    for (int i = 0; i < ns; i++)
        evs_image_free(&sf[i]);
    free(warps);
    free(lost);
    free(s.tex), free(s.rec), free(s.c);
    evs_image_free(&s.canon);
    evs_tracker_free(&t);
    evs_video_free(&rd);
    return rc;
}

/* ------------------------------------------------------------- scoring */

typedef struct Ctx {
    const EvsModel *m;
    const EvsEvalOpts *o;
    EvsSynth *full, *vws, *lin, *pwb, *raw, *noctx, *eig;
    float **app; /* per region: the scored clip's mean coefficients (its appearance) */
    /* training mouth vectors for the nearest-neighbour distance, as doubles:
     * appearance-normalised (every system but one) and raw */
    double *train_norm, *train_raw;
    EvsImage *mouth_mask, *face_mask, *lip_mask;
    EvsImage *seam_alpha;           /* GRAYF: the mouth region's weight, the paste's mask */
    EvsImage *seam_real, *seam_out; /* RGB24 scratch: a real frame, the paste into it */
    float *class_mean;              /* mouth rank x nvisemes */
    int *class_n;
    float **coef; /* per region, for the mean-viseme renders */
    int K, dim;   /* mouth rank and texture size */
    int artic;    /* mouth coefficient with the largest within-clip variance */
    float *tex, *rec, *cbuf;
} Ctx;

/* Where system @p sys's synthesiser is kept, and its alpha. */
static EvsSynth **sys_slot(Ctx *x, int nalpha, int sys, double *alpha)
{
    *alpha = sys < nalpha ? x->o->alphas[sys] : 0;
    switch (sys - nalpha) {
    case SYS_VWS:
        return &x->vws;
    case SYS_LINEAR:
        return &x->lin;
    case SYS_PWB:
        return &x->pwb;
    case SYS_RAW:
        return &x->raw;
    case SYS_NOCTX:
        return &x->noctx;
    case SYS_EIGEN:
        return &x->eig;
    default:
        return &x->full; /* the alphas; mean-viseme and nearest node keep the full plan */
    }
}

static EvsSynth *sys_synth(Ctx *x, int nalpha, int sys, double *alpha)
{
    return *sys_slot(x, nalpha, sys, alpha);
}

/* A synthesiser holds caches of real samples and render tables (about 60 MB
 * at a 169x183 canonical frame). Only the full method's is needed all
 * through a run, so a baseline's is made when its system is scored and
 * freed after it. */
static int sys_make(Ctx *x, int sys)
{
    double alpha;
    EvsSynth **slot = sys_slot(x, x->o->nalphas, sys, &alpha);
    EvsSynthParams p;
    if (*slot)
        return 0;
    evs_synth_params_default(&p);
    p.pose_weight = x->o->pose_weight, p.no_pose = x->o->no_pose;
    p.typical = x->o->typical, p.no_typical = x->o->no_typical;
    switch (sys - x->o->nalphas) {
    case SYS_VWS:
        p.no_selection = 1;
        break;
    case SYS_LINEAR:
        p.linear = 1;
        break;
    case SYS_PWB:
        p.no_blend = 1;
        break;
    case SYS_RAW:
        p.raw_appearance = 1;
        break;
    case SYS_NOCTX:
        p.no_context = 1;
        break;
    case SYS_EIGEN:
        p.eigen_render = 1;
        break;
    default:
        break;
    }
    return evs_synth_new(slot, x->m, &p);
}

static void sys_drop(Ctx *x, int sys)
{
    double alpha;
    EvsSynth **slot = sys_slot(x, x->o->nalphas, sys, &alpha);
    if (slot != &x->full)
        evs_synth_free(slot);
}
/* Mean-viseme (Cohen-Massaro-like) mouth: each phone's class mean at the
 * phone's midpoint, straight lines between midpoints. */
static void meanvis_mouth(const Ctx *x, const EvsSynthPlan *p, float *mouth)
{
    int K = x->K;
    for (int f = 0; f < p->nframes; f++) {
        double t = f / p->fps;
        int j = 0;
        while (j + 1 < p->nphones && 0.5 * (p->start[j + 1] + p->end[j + 1]) <= t)
            j++;
        double mj = 0.5 * (p->start[j] + p->end[j]);
        const float *a = &x->class_mean[(size_t)p->cls[j] * K], *b = a, *app = p->app[x->m->mouth];
        double w = 0;
        if (t > mj && j + 1 < p->nphones) {
            double mk = 0.5 * (p->start[j + 1] + p->end[j + 1]);
            b = &x->class_mean[(size_t)p->cls[j + 1] * K];
            w = (t - mj) / (mk - mj > 1e-9 ? mk - mj : 1e-9);
        }
        for (int k = 0; k < K; k++)
            mouth[(size_t)f * K + k] = (float)((1 - w) * a[k] + w * b[k] + app[k]);
    }
}

static int render_frame(Ctx *x, EvsSynth *sy, const EvsSynthPlan *p, const float *mv, int f,
                        EvsImage *canon)
{
    if (!mv)
        return evs_synth_render(sy, canon, p, f);
    const EvsModel *m = x->m;
    for (int r = 0; r < m->nregions; r++) {
        if (r == m->mouth)
            memcpy(x->coef[r], mv + (size_t)f * x->K, sizeof(float) * x->K);
        else {
            evs_traj_eval(x->coef[r], &p->traj[r][f], evs_synth_coeffs(sy, r), m->regions[r].rank);
            for (int k = 0; k < m->regions[r].rank; k++)
                x->coef[r][k] += p->app[r][k];
        }
    }
    return evs_renderer_face(evs_synth_renderer(x->full), canon, (const float *const *)x->coef);
}

/* Labels of another sentence stretched onto this clip's duration. */
static int stretch_labels(const EvsLabels *src, double dur, EvsLabels **out)
{
    int rc;
    double end = src->v[src->n - 1].end, k = end > 0 ? dur / end : 1;
    if ((rc = evs_labels_new(out)) < 0)
        return rc;
    (*out)->level = src->level;
    memcpy((*out)->phoneset, src->phoneset, sizeof(src->phoneset));
    snprintf((*out)->source, sizeof((*out)->source), "%.1000s (stretched)", src->source);
    for (int i = 0; i < src->n; i++)
        if ((rc = evs_labels_add(*out, src->v[i].start * k, src->v[i].end * k, src->v[i].sym,
                                 src->v[i].line)) < 0)
            return rc;
    return 0;
}

/* RMSE of two trajectories after removing each one's temporal mean: the
 * motion error without the constant offset a small misregistration or a
 * change of session adds to every frame. Frames where valid[f] is 0 skip. */
/* Temporal means of both trajectories over the valid frames (K <= 512).
 * @return the number of valid frames. */
static int traj_means(const double *a, const float *b, const int *valid, int n, int K, double *ma,
                      double *mb)
{
    int c = 0;
    for (int k = 0; k < K; k++)
        ma[k] = mb[k] = 0;
    for (int f = 0; f < n; f++)
        if (valid[f]) {
            for (int k = 0; k < K; k++)
                ma[k] += a[(size_t)f * K + k], mb[k] += b[(size_t)f * K + k];
            c++;
        }
    for (int k = 0; k < K && c; k++)
        ma[k] /= c, mb[k] /= c;
    return c;
}

static double centred_rmse(const double *a, const float *b, const int *valid, int n, int K)
{
    double ma[512], mb[512], e = 0;
    int c = K > 512 ? 0 : traj_means(a, b, valid, n, K, ma, mb);
    if (!c)
        return NAN;
    for (int f = 0; f < n; f++)
        if (valid[f])
            for (int k = 0; k < K; k++) {
                double d = (a[(size_t)f * K + k] - ma[k]) - (b[(size_t)f * K + k] - mb[k]);
                e += d * d;
            }
    return sqrt(e / ((double)c * K));
}

/* Pearson r of the two trajectories after removing each one's temporal
 * mean, over all coefficients and frames: how well the motion agrees,
 * whatever the session offset. */
static double centred_r(const double *a, const float *b, const int *valid, int n, int K)
{
    double ma[512], mb[512], sab = 0, saa = 0, sbb = 0;
    int c = K > 512 ? 0 : traj_means(a, b, valid, n, K, ma, mb);
    if (c < 2)
        return NAN;
    for (int f = 0; f < n; f++)
        if (valid[f])
            for (int k = 0; k < K; k++) {
                double x = a[(size_t)f * K + k] - ma[k], y = b[(size_t)f * K + k] - mb[k];
                sab += x * y, saa += x * x, sbb += y * y;
            }
    return saa > 0 && sbb > 0 ? sab / sqrt(saa * sbb) : NAN;
}

static double rms_change(const EvsImage *a, const EvsImage *b, const EvsImage *mask)
{
    double rmse = 0;
    if (evs_eval_image_rmse(&rmse, a, b, mask) < 0)
        return NAN;
    return rmse;
}

static int plan_for(Ctx *x, int sys, int nalpha, const EvsLabels *ph, int nframes, EvsSynthPlan **p,
                    float **mv)
{
    double alpha;
    EvsSynth *sy = sys_synth(x, nalpha, sys, &alpha);
    int rc =
        evs_synth_plan_new(sy, p, ph, alpha, x->m->fps > 0 ? x->m->fps : EVS_FPS_FALLBACK, nframes);
    if (rc < 0)
        return rc;
    /* a diagnostic: each frame shows the nearer of its two path nodes, so
     * what blending neighbours costs in detail can be told apart (the
     * mouth coefficients are recomputed from the trajectory below) */
    if (sys == nalpha + SYS_SNAP)
        for (int f = 0; f < nframes; f++) {
            EvsTrajPoint *t = &(*p)->traj[x->m->mouth][f];
            t->t = t->t < 0.5f ? 0.0f : 1.0f;
        }
    /* every system shows the clip's own appearance, as when dubbing it */
    for (int r = 0; r < x->m->nregions; r++)
        if ((rc = evs_synth_plan_set_appearance(sy, *p, r, x->app[r])) < 0)
            return rc;
    if (sys == nalpha + SYS_MEANVIS) {
        *mv = malloc(sizeof(float) * (size_t)x->K * (size_t)nframes);
        if (!*mv)
            return evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
        meanvis_mouth(x, *p, *mv);
    }
    return 0;
}

static void push_jump(EvsEvalJump *j, EvsEvalJump v)
{
    for (int k = 0; k < 5; k++)
        if (v.change > j[k].change) {
            memmove(&j[k + 1], &j[k], sizeof(*j) * (size_t)(4 - k));
            j[k] = v;
            return;
        }
}

static int push_change(EvsEvalResult *res, int s, double v)
{
    if (!isfinite(v))
        return 0;
    double *a = realloc(res->change[s], sizeof(double) * (size_t)(res->nchange[s] + 1));
    if (!a)
        return evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
    res->change[s] = a;
    a[res->nchange[s]++] = v;
    return 0;
}

/* Lip-box sharpness and dark fraction of @p im, added to *sharp, *dark. */
static void detail(const Ctx *x, const EvsImage *im, double *sharp, double *dark)
{
    double a = NAN, b = NAN;
    evs_eval_image_sharpness(&a, im, x->lip_mask);
    evs_eval_image_dark(&b, im, x->lip_mask, DARK_REL);
    *sharp += a, *dark += b;
}

/* One frame's image scores against the real frame, added to acc: mouth
 * RMSE, PSNR, SSIM, face RMSE, PSNR, SSIM, lip sharpness, lip dark. */
static void score_frame(const Ctx *x, const EvsImage *real, const EvsImage *cur, double *acc)
{
    double v[6];
    evs_eval_image_rmse(&v[0], real, cur, x->mouth_mask);
    evs_eval_image_psnr(&v[1], real, cur, x->mouth_mask);
    evs_eval_image_ssim(&v[2], real, cur, x->mouth_mask);
    evs_eval_image_rmse(&v[3], real, cur, x->face_mask);
    evs_eval_image_psnr(&v[4], real, cur, x->face_mask);
    evs_eval_image_ssim(&v[5], real, cur, x->face_mask);
    for (int k = 0; k < 6; k++)
        acc[k] += v[k];
    detail(x, cur, &acc[6], &acc[7]);
}

/* The model's limit on this clip: every registered frame projected on
 * every region's basis (eq. 3) and rendered by the full method's renderer,
 * scored as the systems are. Separates what the eigenspaces lose from what
 * selection and interpolation lose. mouth_sharp is left absolute. */
static int score_oracle(Ctx *x, Clip *c, const int *valid, EvsEvalScore *sc, EvsImage *cur)
{
    const EvsModel *m = x->m;
    double acc[8] = {0};
    int nvs = 0, rc = 0;
    _Static_assert(sizeof(EvsEvalScore) == 22 * sizeof(double), "one NAN per score field");
    *sc = (EvsEvalScore){NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN,
                         NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN};
    for (int f = 0; f < c->n; f++) {
        const EvsImage *real;
        if (!valid[f])
            continue;
        if ((rc = clip_frame(c, f, &real)) < 0)
            return rc;
        for (int r = 0; r < m->nregions; r++)
            if ((rc = evs_model_project_image(m, x->coef[r], r, real)) < 0)
                return rc;
        if ((rc = evs_renderer_face(evs_synth_renderer(x->full), cur,
                                    (const float *const *)x->coef)) < 0)
            return rc;
        score_frame(x, real, cur, acc);
        nvs++;
    }
    sc->mouth_rmse = acc[0] / nvs, sc->mouth_psnr = acc[1] / nvs, sc->mouth_ssim = acc[2] / nvs;
    sc->face_rmse = acc[3] / nvs, sc->face_psnr = acc[4] / nvs, sc->face_ssim = acc[5] / nvs;
    sc->mouth_sharp = acc[6] / nvs, sc->mouth_dark = acc[7] / nvs;
    return 0;
}

/* Frames of a clip whose paste seam is measured (every SEAM_EVERY-th
 * scored one: a gradient-domain paste per frame and system is slow). */
#define SEAM_EVERY 3

static int seam_scratch(Ctx *x)
{
    int rc, W = x->m->width, H = x->m->height;
    if (x->seam_alpha)
        return 0;
    if ((rc = evs_image_alloc(&x->seam_alpha, W, H, EVS_PIX_GRAYF)) < 0 ||
        (rc = evs_image_alloc(&x->seam_real, W, H, EVS_PIX_RGB24)) < 0 ||
        (rc = evs_image_alloc(&x->seam_out, W, H, EVS_PIX_RGB24)) < 0)
        return rc;
    const float *w = x->m->regions[x->m->mouth].weight;
    for (int y = 0; y < H; y++)
        for (int i = 0; i < W; i++)
            EVS_IMG_F(x->seam_alpha, i, y, 0) = w[(size_t)y * W + i];
    return 0;
}

static void to_rgb24(EvsImage *o, const EvsImage *f)
{
    for (int y = 0; y < f->height; y++)
        for (int i = 0; i < 3 * f->width; i++) {
            float v = ((const float *)EVS_IMG_ROW(f, y))[i] * 255.0f + 0.5f;
            EVS_IMG_ROW(o, y)[i] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
        }
}

/* The real frames' own step across the mouth boundary (canonical frame). */
static int real_seam(Ctx *x, Clip *c, const int *valid, EvsEvalClip *ec)
{
    int rc = seam_scratch(x), n = 0;
    double s = 0, lo = INFINITY, hi = -INFINITY;
    for (int f = 0; rc >= 0 && f < c->n; f++) {
        double st;
        const EvsImage *real;
        if (!valid[f])
            continue;
        if ((rc = clip_frame(c, f, &real)) < 0)
            break;
        to_rgb24(x->seam_real, real);
        if ((rc = evs_eval_seam_step(&st, x->seam_real, x->seam_alpha)) < 0 || !isfinite(st))
            continue;
        s += st, n++, lo = fmin(lo, st), hi = fmax(hi, st);
    }
    ec->real_seam = n ? s / n : NAN, ec->real_seam_lo = n ? lo : NAN,
    ec->real_seam_hi = n ? hi : NAN;
    return rc;
}

/* A system's face @p cur with its mouth pasted into the real frame by the
 * system's own renderer (identity warp: both are canonical), and the step. */
static int paste_seam(Ctx *x, double *st, EvsSynth *sy, const EvsImage *real, const EvsImage *cur)
{
    int rc = seam_scratch(x);
    if (rc < 0)
        return rc;
    to_rgb24(x->seam_out, real);
    EvsWarp id = evs_warp_identity();
    if ((rc = evs_renderer_onto(evs_synth_renderer(sy), x->seam_out, cur, &id)) < 0)
        return rc;
    return evs_eval_seam_step(st, x->seam_out, x->seam_alpha);
}

/* What the steps of scoring one clip share: the real mouth coefficients of
 * its registered (valid) frames and two render buffers. */
typedef struct ClipWork {
    int n, nv;            /* frames of the clip; valid ones */
    int *valid;           /* n flags */
    double *real;         /* K x n real mouth coefficients (valid frames only) */
    double *rv, *sv;      /* K x nv real / a system's coefficients, valid frames packed */
    double *r1, *s1;      /* nv first real / system coefficient */
    double *nn;           /* n nearest-neighbour distances */
    EvsImage *prev, *cur; /* the previous and the current rendered frame */
    int want_traj;        /* this clip gives the trajectory plot */
    int want_strip, nm;   /* this clip gives the strip, at nm moments */
    int moments[8];
} ClipWork;

/* RMS texture residual of @p canon's mouth off the mouth basis; its
 * coefficients are left in x->cbuf. */
static double mouth_residual(Ctx *x, const EvsImage *canon)
{
    const EvsModel *m = x->m;
    evs_region_gather(&m->regions[m->mouth], x->tex, canon);
    evs_model_project_region(m, x->cbuf, m->mouth, x->tex);
    evs_model_reconstruct_region(m, x->rec, m->mouth, x->cbuf);
    double e = 0;
    for (int i = 0; i < x->dim; i++)
        e += (double)(x->tex[i] - x->rec[i]) * (x->tex[i] - x->rec[i]);
    return sqrt(e / x->dim);
}

/* The real clip: mouth coefficients of the valid frames and the reference
 * levels the systems are compared with (residual, detail, motion). */
static int score_real(Ctx *x, EvsEvalResult *res, Clip *c, ClipWork *w, EvsEvalClip *ec)
{
    int n = c->n, K = x->K, rc;
    double rres = 0, rdiff = 0, sh = 0, dk = 0;
    int ndiff = 0;
    for (int f = 0; f < n; f++) {
        const EvsImage *real, *prev = NULL;
        if ((rc = clip_frame(c, f, &real)) < 0)
            return rc;
        if (!real)
            continue;
        w->valid[f] = 1;
        rres += mouth_residual(x, real);
        for (int k = 0; k < K; k++)
            w->real[(size_t)f * K + k] = x->cbuf[k], w->rv[(size_t)w->nv * K + k] = x->cbuf[k];
        w->r1[w->nv] = x->cbuf[0];
        w->nv++;
        if (f > 0 && (rc = clip_frame(c, f - 1, &prev)) < 0)
            return rc;
        if (prev) {
            double d = rms_change(real, prev, x->mouth_mask);
            rdiff += d * d, ndiff++;
            if ((rc = push_change(res, res->nsys, rms_change(real, prev, x->face_mask))) < 0)
                return rc;
        }
        detail(x, real, &sh, &dk);
    }
    ec->real_residual = rres / w->nv;
    ec->real_sharp = sh / w->nv, ec->real_dark = dk / w->nv;
    if ((rc = real_seam(x, c, w->valid, ec)) < 0)
        return rc;
    ec->real_diff_energy = ndiff ? rdiff / ndiff : NAN;
    ec->real_path_per_s = evs_eval_path_length(w->rv, w->nv, K) / c->dur;
    return 0;
}

/* A clip that is in the model (evaluating on training data, or a check of
 * registration): its stored coefficients are what the registration should
 * reproduce. */
static void score_in_model(const Ctx *x, const ClipWork *w, EvsEvalClip *ec)
{
    const EvsModel *m = x->m;
    const EvsRegion *M = &m->regions[m->mouth];
    int n = w->n, K = x->K, mc = -1;
    ec->in_model = 0, ec->model_rmse = ec->model_r = NAN;
    for (int k = 0; k < m->nclips; k++)
        if (!strcmp(m->clip_names[k], ec->name))
            mc = k;
    if (mc < 0)
        return;
    double e = 0, *ma = malloc(sizeof(double) * n), *mb = malloc(sizeof(double) * n);
    int cnt = 0;
    for (int q = 0; ma && mb && q < m->nframes; q++) {
        const EvsFrame *fr = &m->frames[q];
        if (fr->clip != mc || fr->index < 0 || fr->index >= n || !w->valid[fr->index])
            continue;
        const float *cm = EVS_MODEL_COEFFS(M, q);
        for (int k = 0; k < K; k++) {
            double d = cm[k] - w->real[(size_t)fr->index * K + k];
            e += d * d;
        }
        ma[cnt] = cm[0], mb[cnt] = w->real[(size_t)fr->index * K], cnt++;
    }
    if (cnt > 1) {
        ec->in_model = 1;
        ec->model_rmse = sqrt(e / ((double)cnt * K));
        if (evs_eval_pearson(&ec->model_r, ma, mb, cnt) < 0)
            evs_error_clear(), ec->model_r = NAN;
    }
    free(ma), free(mb);
}

/* The first scored clip gives the report's trajectory plot and strip: its
 * real coefficient trajectory and real frames at a few moments. */
static int plots_real(const Ctx *x, EvsEvalResult *res, Clip *c, ClipWork *w)
{
    int n = c->n, K = x->K, rc;
    w->want_traj = !res->traj_real;
    if (w->want_traj) {
        res->traj_n = n;
        res->traj_real = malloc(sizeof(double) * n);
        for (int f = 0; f < n; f++)
            res->traj_real[f] = w->valid[f] ? w->real[(size_t)f * K + x->artic] : NAN;
    }
    w->want_strip = !res->strip_n;
    w->nm = 6;
    for (int k = 0; k < w->nm; k++)
        w->moments[k] = (int)(n * (0.15 + 0.7 * k / (w->nm - 1.0)));
    if (w->want_strip) {
        res->strip_n = w->nm;
        for (int k = 0; k < w->nm; k++) {
            int f = w->moments[k];
            while (f < n - 1 && !w->valid[f])
                f++;
            w->moments[k] = f;
            const EvsImage *real = NULL;
            if (w->valid[f] && ((rc = clip_frame(c, f, &real)) < 0 ||
                                (rc = evs_image_copy(&res->strip[0][k], real)) < 0))
                return rc;
        }
    }
    return 0;
}

/* Offset of region @p r's coefficients in an array of every region's
 * (rank + 1 each). */
static size_t region_offset(const EvsModel *m, int r)
{
    size_t o = 0;
    for (int q = 0; q < r; q++)
        o += (size_t)m->regions[q].rank + 1;
    return o;
}

/* The clip's appearance into x->app: mean coefficients of every region
 * over its registered frames (labels not needed, as for a video to be
 * dubbed); the mouth's are the real coefficients projected before. */
static int clip_appearance(Ctx *x, Clip *c, const ClipWork *w)
{
    const EvsModel *m = x->m;
    int K = x->K, rc = 0, total = 0;
    for (int r = 0; r < m->nregions; r++)
        total += m->regions[r].rank + 1;
    /* one pass over the frames, every region's sum apart (each in frame
     * order, as region by region) */
    double *acc = calloc((size_t)total, sizeof(double));
    if (!acc)
        return evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
    for (int i = 0; i < w->nv; i++)
        for (int k = 0; k < K; k++)
            acc[k + (size_t)region_offset(m, m->mouth)] += w->rv[(size_t)i * K + k];
    for (int f = 0; f < c->n && m->nregions > 1; f++) {
        const EvsImage *real;
        if (!w->valid[f])
            continue;
        if ((rc = clip_frame(c, f, &real)) < 0)
            goto end;
        for (int r = 0; r < m->nregions; r++) {
            if (r == m->mouth)
                continue;
            double *a = acc + region_offset(m, r);
            evs_model_project_image(m, x->coef[r], r, real);
            for (int k = 0; k < m->regions[r].rank; k++)
                a[k] += x->coef[r][k];
        }
    }
    for (int r = 0; r < m->nregions; r++)
        for (int k = 0; k < m->regions[r].rank; k++)
            x->app[r][k] = (float)(acc[region_offset(m, r) + k] / w->nv);
end:
    free(acc);
    return rc;
}

/* Photorealism of the real frames, judged with the lighting taken out:
 * each texture's appearance-normalised coefficients against the training
 * ones. */
static int real_nn(Ctx *x, ClipWork *w, EvsEvalClip *ec)
{
    const EvsModel *m = x->m;
    int K = x->K, nv = w->nv, rc;
    double *q = malloc(sizeof(double) * (size_t)K * nv + 1), sum = 0;
    float *off = malloc(sizeof(float) * (size_t)K + 1);
    if (!q || !off) {
        free(q), free(off);
        return evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
    }
    evs_synth_appearance_offset(x->full, off, m->mouth, x->app[m->mouth]);
    for (int i = 0; i < nv; i++)
        for (int k = 0; k < K; k++)
            q[(size_t)i * K + k] = w->rv[(size_t)i * K + k] - off[k];
    if ((rc = evs_eval_nearest(NULL, w->nn, q, nv, x->train_norm, m->nframes, K)) >= 0) {
        for (int i = 0; i < nv; i++)
            sum += w->nn[i];
        ec->real_nn_dist = sum / nv / sqrt(x->dim);
    }
    free(q), free(off);
    return rc < 0 ? rc : 0;
}

/* Emphasis and photorealism of a system's whole mouth trajectory: path
 * length per second and the nearest training vectors (appearance removed). */
static int score_motion(Ctx *x, const Clip *c, ClipWork *w, const EvsSynth *sy,
                        const EvsSynthPlan *p, const float *mouth, EvsEvalScore *sc)
{
    const EvsModel *m = x->m;
    int n = c->n, K = x->K, rc;
    double *allm = malloc(sizeof(double) * (size_t)K * n);
    if (!allm)
        return evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
    for (int f = 0; f < n; f++)
        for (int k = 0; k < K; k++)
            allm[(size_t)f * K + k] = mouth[(size_t)f * K + k] - p->app[m->mouth][k];
    sc->path_per_s = evs_eval_path_length(allm, n, K) / c->dur;
    const double *train = sy == x->raw ? x->train_raw : x->train_norm;
    if ((rc = evs_eval_nearest(NULL, w->nn, allm, n, train, m->nframes, K)) >= 0) {
        double sum = 0;
        for (int i = 0; i < n; i++)
            sum += w->nn[i];
        sc->nn_dist = sum / n / sqrt(x->dim);
    }
    free(allm);
    return rc < 0 ? rc : 0;
}

/* System @p s on clip @p ci from the clip's own labels: every frame
 * rendered and scored against the real one (image, coefficients, motion,
 * frame-to-frame jumps), and its frames for the plots. */
static int score_system(Ctx *x, EvsEvalResult *res, int ci, Clip *c, ClipWork *w, int s)
{
    int rc, n = c->n, K = x->K, nalpha = x->o->nalphas;
    EvsEvalClip *ec = &res->clips[ci];
    EvsEvalScore *sc = &ec->s[s];
    EvsSynthPlan *p = NULL;
    float *mv = NULL;
    double alpha;
    EvsSynth *sy = sys_synth(x, nalpha, s, &alpha);
    if ((rc = plan_for(x, s, nalpha, c->phones, n, &p, &mv)) < 0)
        goto end;
    const float *mouth = mv ? mv : p->mouth;
    double acc[8] = {0}, diff = 0, resid = 0, seam = 0;
    int nd = 0, nvs = 0, nres = 0, nseam = 0;
    for (int f = 0; f < n; f++) {
        EvsImage *t = w->prev;
        w->prev = w->cur, w->cur = t;
        if ((rc = render_frame(x, sy, p, mv, f, w->cur)) < 0)
            goto end;
        if (f % RESID_EVERY == 0)
            resid += mouth_residual(x, w->cur), nres++;
        if (f > 0) {
            double d = rms_change(w->cur, w->prev, x->mouth_mask);
            diff += d * d, nd++;
            double fc = rms_change(w->cur, w->prev, x->face_mask);
            if ((rc = push_change(res, s, fc)) < 0)
                goto end;
            int join = 0;
            for (int j = 1; j < p->nphones; j++)
                if (p->start[j] > (f - 1) / p->fps && p->start[j] <= f / p->fps)
                    join = 1;
            push_jump(res->jumps[s], (EvsEvalJump){ci, f, join, fc});
        }
        const EvsImage *real;
        if (!w->valid[f])
            continue;
        if ((rc = clip_frame(c, f, &real)) < 0)
            goto end;
        score_frame(x, real, w->cur, acc);
        if (nvs % SEAM_EVERY == 0) {
            double st = NAN;
            if ((rc = paste_seam(x, &st, sy, real, w->cur)) < 0)
                goto end;
            if (isfinite(st))
                seam += st, nseam++;
        }
        for (int k = 0; k < K; k++)
            w->sv[(size_t)nvs * K + k] = mouth[(size_t)f * K + k];
        w->s1[nvs] = mouth[(size_t)f * K];
        nvs++;
        if (w->want_strip) {
            int row = s == 0 ? 1 : s == nalpha + SYS_VWS ? 2 : s == nalpha + SYS_LINEAR ? 3 : 0;
            for (int k = 0; row && k < w->nm; k++)
                if (w->moments[k] == f && (rc = evs_image_copy(&res->strip[row][k], w->cur)) < 0)
                    goto end;
        }
    }
    sc->mouth_rmse = acc[0] / nvs, sc->mouth_psnr = acc[1] / nvs, sc->mouth_ssim = acc[2] / nvs;
    sc->face_rmse = acc[3] / nvs, sc->face_psnr = acc[4] / nvs, sc->face_ssim = acc[5] / nvs;
    sc->mouth_sharp = acc[6] / nvs / ec->real_sharp, sc->mouth_dark = acc[7] / nvs;
    sc->seam = nseam ? seam / nseam / ec->real_seam : NAN;
    sc->coef_rmse = evs_eval_rmse(w->rv, w->sv, (size_t)nvs * K);
    sc->coef_rmse_centred = centred_rmse(w->real, mouth, w->valid, n, K);
    sc->coef_r_centred = centred_r(w->real, mouth, w->valid, n, K);
    if (evs_eval_pearson(&sc->coef_pearson, w->r1, w->s1, nvs) < 0)
        evs_error_clear(), sc->coef_pearson = NAN;
    if (evs_eval_gv_ratio(&sc->gv_ratio, w->sv, nvs, w->rv, w->nv, K) < 0)
        evs_error_clear(), sc->gv_ratio = NAN;
    EvsDtw d;
    if (evs_eval_dtw(&d, w->rv, w->nv, w->sv, nvs, K) < 0)
        evs_error_clear(), d.norm_cost = NAN;
    sc->dtw = d.norm_cost;
    sc->diff_energy = nd ? diff / nd : NAN;
    sc->residual = resid / nres;
    if ((rc = score_motion(x, c, w, sy, p, mouth, sc)) < 0)
        goto end;
    if (w->want_traj) {
        res->traj_sys[s] = malloc(sizeof(double) * n);
        for (int f = 0; res->traj_sys[s] && f < n; f++)
            res->traj_sys[s][f] = mouth[(size_t)f * K + x->artic];
    }
end:
    evs_synth_plan_free(&p);
    free(mv);
    return rc;
}

/* Lip-sync of system @p s: the same system driven by other sentences'
 * labels, stretched onto this clip, against the real frames. */
static int score_mismatch(Ctx *x, Clip *c, ClipWork *w, int s, Clip **others, int nothers,
                          EvsEvalScore *sc)
{
    int rc = 0, n = c->n, K = x->K, nalpha = x->o->nalphas, nmis = 0;
    EvsSynthPlan *p = NULL;
    EvsLabels *mis = NULL;
    float *mv = NULL;
    double alpha, mis_img = 0, mis_coef = 0, mis_cen = 0;
    EvsSynth *sy = sys_synth(x, nalpha, s, &alpha);
    for (int o = 0; o < nothers && rc >= 0; o++) {
        if ((rc = stretch_labels(others[o]->phones, c->dur, &mis)) < 0 ||
            (rc = plan_for(x, s, nalpha, mis, n, &p, &mv)) < 0)
            break;
        const float *mm = mv ? mv : p->mouth;
        double ei = 0, ec2 = 0;
        int cnt = 0;
        for (int f = 0; f < n; f++) {
            const EvsImage *real;
            if (!w->valid[f])
                continue;
            if ((rc = render_frame(x, sy, p, mv, f, w->cur)) < 0 ||
                (rc = clip_frame(c, f, &real)) < 0)
                break;
            double v;
            evs_eval_image_rmse(&v, real, w->cur, x->mouth_mask);
            ei += v;
            for (int k = 0; k < K; k++) {
                double dd = w->real[(size_t)f * K + k] - mm[(size_t)f * K + k];
                ec2 += dd * dd;
            }
            cnt++;
        }
        mis_img += ei / cnt, mis_coef += sqrt(ec2 / ((double)cnt * K));
        mis_cen += centred_rmse(w->real, mm, w->valid, n, K);
        nmis++;
        evs_synth_plan_free(&p);
        free(mv), mv = NULL;
        evs_labels_free(&mis);
    }
    sc->mis_mouth_rmse = nmis ? mis_img / nmis : NAN;
    sc->mis_coef_rmse = nmis ? mis_coef / nmis : NAN;
    sc->mis_coef_rmse_centred = nmis ? mis_cen / nmis : NAN;
    evs_synth_plan_free(&p);
    evs_labels_free(&mis);
    free(mv);
    return rc;
}

/* Score every system on one registered clip. @p others: phone labels of
 * other held-out clips for lip-sync. */
static int score_clip(Ctx *x, EvsEvalResult *res, int ci, Clip *c, Clip **others, int nothers)
{
    const EvsModel *m = x->m;
    int rc = 0, n = c->n, K = x->K;
    EvsEvalClip *ec = &res->clips[ci];
    ClipWork w = {.n = n};
    w.real = malloc(sizeof(double) * (size_t)K * n);
    w.rv = malloc(sizeof(double) * (size_t)K * n), w.sv = malloc(sizeof(double) * (size_t)K * n);
    w.r1 = malloc(sizeof(double) * n), w.s1 = malloc(sizeof(double) * n);
    w.nn = malloc(sizeof(double) * n);
    w.valid = calloc((size_t)n, sizeof(int));
    if (!w.real || !w.rv || !w.sv || !w.r1 || !w.s1 || !w.nn || !w.valid) {
        rc = evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
        goto end;
    }
    if ((rc = evs_image_alloc(&w.prev, m->width, m->height, EVS_PIX_RGBF)) < 0 ||
        (rc = evs_image_alloc(&w.cur, m->width, m->height, EVS_PIX_RGBF)) < 0)
        goto end;
    if ((rc = score_real(x, res, c, &w, ec)) < 0)
        goto end;
    score_in_model(x, &w, ec);
    if ((rc = plots_real(x, res, c, &w)) < 0 || (rc = clip_appearance(x, c, &w)) < 0 ||
        (rc = score_oracle(x, c, w.valid, &ec->oracle, w.cur)) < 0)
        goto end;
    ec->oracle.mouth_sharp /= ec->real_sharp;
    if ((rc = real_nn(x, &w, ec)) < 0)
        goto end;
    for (int s = 0; s < res->nsys; s++) {
        if ((rc = sys_make(x, s)) < 0 || (rc = score_system(x, res, ci, c, &w, s)) < 0 ||
            (rc = score_mismatch(x, c, &w, s, others, nothers, &ec->s[s])) < 0)
            goto end;
        sys_drop(x, s);
    }
end:
    evs_image_free(&w.prev);
    evs_image_free(&w.cur);
    free(w.real), free(w.rv), free(w.sv), free(w.r1), free(w.s1), free(w.nn), free(w.valid);
    return rc;
}

static int mask_image(const EvsModel *m, const float *w, EvsImage **out)
{
    int rc = evs_image_alloc(out, m->width, m->height, EVS_PIX_GRAYF);
    if (rc < 0)
        return rc;
    for (int y = 0; y < m->height; y++)
        memcpy(EVS_IMG_ROW(*out, y), w + (size_t)y * m->width, sizeof(float) * m->width);
    return 0;
}

static int ctx_init(Ctx *x, const EvsModel *m, const EvsEvalOpts *o)
{
    int rc;
    EvsSynthParams p;
    x->m = m, x->o = o;
    const EvsRegion *M = &m->regions[m->mouth];
    x->K = M->rank, x->dim = M->dim;
    /* the full method's synthesiser; the baselines' are made as they are
     * scored (sys_make) */
    evs_synth_params_default(&p);
    p.pose_weight = o->pose_weight, p.no_pose = o->no_pose;
    p.typical = o->typical, p.no_typical = o->no_typical;
    if ((rc = evs_synth_new(&x->full, m, &p)) < 0)
        return rc;
    size_t nt = (size_t)x->K * m->nframes;
    const float *xn = evs_synth_coeffs(x->full, m->mouth);
    x->train_norm = malloc(sizeof(double) * nt + 1);
    x->train_raw = malloc(sizeof(double) * nt + 1);
    if (!x->train_norm || !x->train_raw)
        return evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
    for (size_t i = 0; i < nt; i++)
        x->train_norm[i] = xn[i], x->train_raw[i] = M->coeffs[i];
    if ((rc = mask_image(m, M->weight, &x->mouth_mask)) < 0 ||
        (rc = mask_image(m, m->face_mask, &x->face_mask)) < 0 ||
        (rc = mask_image(m, M->weight, &x->lip_mask)) < 0)
        return rc;
    {
        const float *fb = m->face_box;
        int nlip = 0;
        for (int y = 0; y < m->height; y++)
            for (int xx = 0; xx < m->width; xx++) {
                double u = (xx - fb[0]) / fb[2], v = (y - fb[1]) / fb[3];
                float *w = &EVS_IMG_F(x->lip_mask, xx, y, 0);
                if (u < LIP_BOX[0] || u > LIP_BOX[1] || v < LIP_BOX[2] || v > LIP_BOX[3])
                    *w = 0;
                nlip += *w > 0;
            }
        if (nlip < 16)
            return evs_fail(EVS_ERR_FORMAT, "eval",
                            "the model's mouth region does not cover the lips (%d pixels in the "
                            "lip box)",
                            nlip);
    }
    int maxdim = 0;
    for (int r = 0; r < m->nregions; r++)
        maxdim = m->regions[r].dim > maxdim ? m->regions[r].dim : maxdim;
    x->tex = malloc(sizeof(float) * (size_t)maxdim);
    x->rec = malloc(sizeof(float) * (size_t)maxdim);
    x->cbuf = malloc(sizeof(float) * (size_t)(x->K + 1));
    x->class_mean = calloc((size_t)x->K * (m->nvisemes + 1), sizeof(float));
    x->class_n = calloc((size_t)m->nvisemes + 1, sizeof(int));
    x->coef = calloc((size_t)m->nregions, sizeof(float *));
    x->app = calloc((size_t)m->nregions, sizeof(float *));
    if (!x->tex || !x->rec || !x->cbuf || !x->class_mean || !x->class_n || !x->coef || !x->app)
        return evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
    for (int r = 0; r < m->nregions; r++)
        if (!(x->coef[r] = malloc(sizeof(float) * (size_t)(m->regions[r].rank + 1))) ||
            !(x->app[r] = calloc((size_t)m->regions[r].rank + 1, sizeof(float))))
            return evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
    /* class means over the model's units (one per phone occurrence), of the
     * appearance-normalised coefficients the full method works on */
    for (int u = 0; u < m->nunits; u++) {
        int v = m->units[u].viseme;
        if (v < 0 || v >= m->nvisemes)
            continue;
        const float *c = xn + (size_t)m->units[u].frame * x->K;
        for (int k = 0; k < x->K; k++)
            x->class_mean[(size_t)v * x->K + k] += c[k];
        x->class_n[v]++;
    }
    for (int v = 0; v < m->nvisemes; v++)
        for (int k = 0; k < x->K; k++)
            x->class_mean[(size_t)v * x->K + k] /= x->class_n[v] ? x->class_n[v] : 1;
    /* The leading mouth coefficients of a multi-session corpus mostly tell
     * sessions apart (lighting, pose), not mouth shapes: plot the one whose
     * variance is largest within clips (around its clip's mean). */
    double *cm = calloc((size_t)x->K * (m->nclips + 1), sizeof(double)), best = -1;
    int *cn = calloc((size_t)m->nclips + 1, sizeof(int));
    if (!cm || !cn) {
        free(cm), free(cn);
        return evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
    }
    for (int q = 0; q < m->nframes; q++) {
        int c = m->frames[q].clip;
        for (int k = 0; k < x->K; k++)
            cm[(size_t)c * x->K + k] += EVS_MODEL_COEFFS(M, q)[k];
        cn[c]++;
    }
    for (int k = 0; k < x->K; k++) {
        double w = 0;
        for (int q = 0; q < m->nframes; q++) {
            int c = m->frames[q].clip;
            double d = EVS_MODEL_COEFFS(M, q)[k] - cm[(size_t)c * x->K + k] / cn[c];
            w += d * d;
        }
        if (w > best)
            best = w, x->artic = k;
    }
    free(cm), free(cn);
    return 0;
}

static void ctx_clear(Ctx *x)
{
    evs_synth_free(&x->full), evs_synth_free(&x->vws);
    evs_synth_free(&x->lin), evs_synth_free(&x->pwb), evs_synth_free(&x->raw),
        evs_synth_free(&x->noctx);
    evs_synth_free(&x->eig);
    evs_image_free(&x->mouth_mask), evs_image_free(&x->face_mask), evs_image_free(&x->lip_mask);
    evs_image_free(&x->seam_alpha), evs_image_free(&x->seam_real), evs_image_free(&x->seam_out);
    for (int r = 0; x->m && r < x->m->nregions; r++) {
        if (x->coef)
            free(x->coef[r]);
        if (x->app)
            free(x->app[r]);
    }
    free(x->train_norm), free(x->train_raw);
    free(x->coef), free(x->app), free(x->tex), free(x->rec), free(x->cbuf);
    free(x->class_mean), free(x->class_n);
}

static int load_phones(EvsAligner **al, const char *video, const char *label_path, EvsLabels **out)
{
    EvsLabels *lab = NULL;
    int rc = evs_labels_load(&lab, label_path, NULL);
    if (rc < 0)
        return rc;
    if (lab->n == 0) {
        evs_labels_free(&lab);
        return evs_fail(EVS_ERR_FORMAT, "eval", "%s: no labels", label_path);
    }
    if ((rc = evs_labels_validate(lab)) < 0 || lab->level != EVS_LEVEL_WORD) {
        if (rc < 0)
            evs_labels_free(&lab);
        else
            *out = lab;
        return rc;
    }
    if (!*al && (rc = evs_aligner_new(al, NULL)) < 0)
        goto end;
    rc = evs_aligner_run_new(*al, out, NULL, video, lab);
end:
    evs_labels_free(&lab);
    return rc;
}

int evs_app_eval_run(const char *model, const char *const *videos, int nvideos,
                     const EvsEvalOpts *o)
{
    int rc = 0;
    EvsModel *m = NULL;
    EvsAligner *al = NULL;
    Clip *clips = NULL;
    Ctx x = {0};
    EvsEvalResult res = {0};
    EvsOutDir *od = NULL;
    if (!o->labels)
        return evs_fail(EVS_ERR_USAGE, "eval",
                        "give --labels FILE|DIR (held-out sentences need "
                        "their labels)");
    if (!o->outdir)
        return evs_fail(EVS_ERR_USAGE, "eval", "give -o REPORT_DIR");
    if (nvideos < 1)
        return evs_fail(EVS_ERR_USAGE, "eval", "no held-out videos");
    for (int a = 0; a < o->nalphas; a++)
        if (!(o->alphas[a] >= 0 && o->alphas[a] <= 1))
            return evs_fail(EVS_ERR_RANGE, "eval", "alpha %g is outside [0, 1]", o->alphas[a]);
    clips = calloc((size_t)nvideos, sizeof(*clips));
    res.clips = calloc((size_t)nvideos, sizeof(*res.clips));
    if (!clips || !res.clips) {
        rc = evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
        goto end;
    }
    res.model_path = model, res.opts = o, res.nclips = nvideos;
    /* cheap checks first: every clip needs labels */
    char lp[4096];
    for (int i = 0; i < nvideos; i++) {
        evs_path_base(res.clips[i].name, sizeof(res.clips[i].name), videos[i]);
        res.clips[i].path = videos[i];
        if ((rc = find_labels(o->labels, videos[i], res.clips[i].name, lp, sizeof(lp))) < 0)
            goto end;
        /* labels are matched by base name: two clips of one name would be
         * scored against the same sentence */
        for (int j = 0; j < i; j++)
            if (!strcmp(res.clips[j].name, res.clips[i].name)) {
                rc = evs_fail(EVS_ERR_USAGE, "eval",
                              "%s and %s share the base name '%s' (labels are matched by it)",
                              videos[j], videos[i], res.clips[i].name);
                goto end;
            }
    }
    /* The report folder is set up before the run (minutes per clip), and
     * written whole at its end. */
    if ((rc = evs_outdir_new(&od, o->outdir, "eval")) < 0)
        goto end;
    if ((rc = evs_model_load(&m, model)) < 0)
        goto end;
    if (!m->nunits || m->mouth < 0) {
        rc = evs_fail(EVS_ERR_FORMAT, "eval", "%s: model has no phone-labelled units", model);
        goto end;
    }
    res.nsys = o->nalphas + NBASE;
    for (int a = 0; a < o->nalphas; a++) {
        snprintf(res.sys_name[a], sizeof(res.sys_name[a]), "full a=%.2g", o->alphas[a]);
        res.sys_alpha[a] = o->alphas[a];
    }
    static const char *bn[NBASE] = {"VWS",          "linear",         "PWB",
                                    "mean-viseme",  "raw appearance", "no context",
                                    "nearest node", "eigen-render"};
    for (int b = 0; b < NBASE; b++) {
        snprintf(res.sys_name[o->nalphas + b], 32, "%s", bn[b]);
        res.sys_alpha[o->nalphas + b] = 0;
    }
    /* Labels first (another sentence's labels drive the lip-sync check), then
     * one clip at a time: register, score, drop its frames, so memory does
     * not grow with the number of held-out clips. */
    EvsProgress *pg = evs_progress_new("labels", nvideos);
    for (int i = 0; i < nvideos; i++) {
        find_labels(o->labels, videos[i], res.clips[i].name, lp, sizeof(lp));
        if ((rc = load_phones(&al, videos[i], lp, &clips[i].phones)) < 0) {
            evs_progress_free(&pg);
            goto end;
        }
        evs_progress_update(pg, i + 1);
    }
    evs_progress_free(&pg);
    evs_aligner_free(&al); /* its acoustic model is not needed for the scoring */
    if ((rc = ctx_init(&x, m, o)) < 0)
        goto end;
    res.traj_coef = x.artic;
    int nreg = 0;
    pg = evs_progress_new("evaluating", nvideos);
    for (int i = 0; i < nvideos; i++) {
        if ((rc = register_clip(m, videos[i], o, &clips[i], &res.clips[i])) < 0) {
            evs_progress_free(&pg);
            goto end;
        }
        if (!res.clips[i].registered) {
            evs_warn("eval", "%s: not registered: %s; not scored", videos[i], res.clips[i].reason);
            evs_progress_update(pg, i + 1);
            continue;
        }
        nreg++;
        Clip *others[8];
        int no = 0;
        /* spread over the list: neighbours in a sorted GRID list are near
         * the same sentence ("bin blue at f two now" / "... three soon") */
        for (int j = 1; j <= o->mismatches && no < 8 && nvideos > 1; j++) {
            int k = (i + (j * nvideos) / (o->mismatches + 1)) % nvideos;
            if (k == i)
                k = (k + 1) % nvideos;
            others[no++] = &clips[k];
        }
        if ((rc = score_clip(&x, &res, i, &clips[i], others, no)) < 0) {
            evs_progress_free(&pg);
            goto end;
        }
        clip_drop_frames(&clips[i]);
        evs_progress_update(pg, i + 1);
    }
    if (!nreg) {
        evs_progress_free(&pg);
        rc = evs_fail(EVS_ERR_NOFACE, "eval",
                      "%s: none of the %d held-out clips could be registered to the model "
                      "(first: %s)",
                      videos[0], nvideos, res.clips[0].reason);
        goto end;
    }
    evs_progress_free(&pg);
    if ((rc = evs__eval_report_write(&res, evs_outdir_path(od))) >= 0 &&
        (rc = evs_outdir_commit(&od)) >= 0)
        evs_info("eval: report in %s (report.json, report.md, alpha.png, traj.png, strip.png)\n",
                 o->outdir);
end:
    evs_outdir_abort(&od);
    for (int i = 0; clips && i < nvideos; i++)
        clip_clear(&clips[i]);
    free(clips);
    free(res.clips);
    for (int s = 0; s <= EVS_EVAL_NSYS_MAX; s++)
        free(res.change[s]);
    free(res.traj_real);
    for (int s = 0; s < EVS_EVAL_NSYS_MAX; s++)
        free(res.traj_sys[s]);
    for (int r = 0; r < 4; r++)
        for (int k = 0; k < 8; k++)
            evs_image_free(&res.strip[r][k]);
    if (x.m)
        ctx_clear(&x);
    evs_aligner_free(&al);
    evs_model_free(&m);
    return rc;
}
