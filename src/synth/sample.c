/* Real pixels for synthesis (see sample.h). Decoded samples are kept as
 * float images in a direct-mapped cache keyed by frame; each region is
 * morphed inside its own bounding box only, which for the mouth is about a
 * fifth of the canonical frame. */
#include "sample.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "morph.h"

/* Decoded samples kept, as RGB24 (93 kB each at 170 x 180; a region
 * converts only its own pixels to float): the upper face replays a run of
 * real frames (75 in a GRID clip) over and over, and a sentence's mouth
 * visits a few dozen more. Least recently used goes: direct-mapped by frame
 * number, the mouth's samples kept evicting the walk's; and 128 slots were
 * fewer than the walk and the mouth of one repeated 3-s sentence together,
 * so LRU evicted each frame just before its next use (696 decodes for 750
 * output frames, 213 mouth and 75 walk frames in all). */
#define FRAME_SLOTS 512
/* Room around a region's support for the flow to see the lip edges. */
#define BOX_MARGIN 6
/* Smoothing of the appearance correction, in face-box widths (2.8 px on
 * GRID): lighting and white balance change slowly across the face, lip and
 * teeth detail does not. Once the mean faces are registered their
 * difference holds little structure, and 0.02 kept 0.965 of the real lip
 * sharpness where 0.08 blurred the correction of the skin around the lips
 * (docs/EVALUATION.md). */
#define CORRECTION_SIGMA 0.02
/* Largest shift (pixels) accepted from the registration of one
 * recording's mean face onto another's: the trackers of GRID s1
 * recordings put the mouth up to about 8 pixels apart in the 141-pixel
 * face box (a head turned a little); more is taken for a failed fit. */
#define REGISTER_MAX_MOVE 12.0
/* Core of a region (feathered weight at least this) that the registration
 * compares: near the support's edge the moved mean would read outside it. */
#define REGISTER_CORE 0.5

typedef struct RegionState {
    int x0, y0, w, h; /* bounding box (with margin) */
    EvsMorph *morph;
    EvsImage *ca, *cb, *co; /* RGBF crops */
    EvsImage *gt, *gc, *mk; /* registration: target and recording means (GRAYF), core (GRAY8) */
    EvsImage *mc, *mw;      /* the recording's mean (RGBF box) and moved */
    float **corr;           /* per clip: 3 npix floats, or NULL (not made or zero) */
    double (*geo)[6];       /* per clip: affine map of the box, target -> recording */
    unsigned char *made;    /* per clip: 0 not made, 1 zero, 2 in corr and geo */
} RegionState;

struct EvsSampleRenderer {
    const EvsModel *m;
    const float *const *off;
    RegionState *rs;
    EvsImage *frame[FRAME_SLOTS]; /* RGB24 */
    int key[FRAME_SLOTS];
    unsigned used[FRAME_SLOTS], clock; /* last use of each slot */
    unsigned look;
    EvsImage *acc, *wt; /* correction scratch */
    float *d;           /* scratch: rank floats */
    float *ta, *tc;     /* scratch: the target's and a recording's mean texture */
};

void evs_sample_renderer_free(EvsSampleRenderer **self)
{
    if (!self || !*self)
        return;
    EvsSampleRenderer *s = *self;
    for (int r = 0; s->rs && r < s->m->nregions; r++) {
        RegionState *q = &s->rs[r];
        evs_morph_free(&q->morph);
        evs_image_free(&q->ca), evs_image_free(&q->cb), evs_image_free(&q->co);
        evs_image_free(&q->gt), evs_image_free(&q->gc), evs_image_free(&q->mk);
        evs_image_free(&q->mc), evs_image_free(&q->mw);
        free(q->geo);
        for (int c = 0; q->corr && c < s->m->nclips; c++)
            free(q->corr[c]);
        free(q->corr);
        free(q->made);
    }
    free(s->rs);
    for (int k = 0; k < FRAME_SLOTS; k++)
        evs_image_free(&s->frame[k]);
    evs_image_free(&s->acc);
    evs_image_free(&s->wt);
    free(s->d);
    free(s->ta), free(s->tc);
    free(s);
    *self = NULL;
}

int evs_sample_renderer_new(EvsSampleRenderer **out, const EvsModel *m, const float *const *off)
{
    *out = NULL;
    if (!m->samples || evs_samples_count(m->samples) != m->nframes)
        return evs_fail(EVS_ERR_FORMAT, "synth", "the model has no real samples");
    EvsSampleRenderer *s = calloc(1, sizeof(*s));
    if (!s)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    s->m = m, s->off = off;
    int rc = 0, W = m->width, H = m->height, maxrank = 1, maxdim = 1;
    if (!(s->rs = calloc((size_t)m->nregions, sizeof(RegionState)))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int r = 0; r < m->nregions; r++) {
        const EvsRegion *R = &m->regions[r];
        RegionState *q = &s->rs[r];
        int x0 = W, y0 = H, x1 = -1, y1 = -1;
        for (int k = 0; k < R->npix; k++) {
            int x = R->pix[k] % W, y = R->pix[k] / W;
            x0 = x < x0 ? x : x0, x1 = x > x1 ? x : x1;
            y0 = y < y0 ? y : y0, y1 = y > y1 ? y : y1;
        }
        x0 = x0 - BOX_MARGIN < 0 ? 0 : x0 - BOX_MARGIN;
        y0 = y0 - BOX_MARGIN < 0 ? 0 : y0 - BOX_MARGIN;
        x1 = x1 + BOX_MARGIN >= W ? W - 1 : x1 + BOX_MARGIN;
        y1 = y1 + BOX_MARGIN >= H ? H - 1 : y1 + BOX_MARGIN;
        q->x0 = x0, q->y0 = y0, q->w = x1 - x0 + 1, q->h = y1 - y0 + 1;
        if (R->rank > maxrank)
            maxrank = R->rank;
        if (R->dim > maxdim)
            maxdim = R->dim;
        if ((rc = evs_morph_new(&q->morph, q->w, q->h)) < 0 ||
            (rc = evs_image_alloc(&q->ca, q->w, q->h, EVS_PIX_RGBF)) < 0 ||
            (rc = evs_image_alloc(&q->cb, q->w, q->h, EVS_PIX_RGBF)) < 0 ||
            (rc = evs_image_alloc(&q->co, q->w, q->h, EVS_PIX_RGBF)) < 0 ||
            (rc = evs_image_alloc(&q->gt, q->w, q->h, EVS_PIX_GRAYF)) < 0 ||
            (rc = evs_image_alloc(&q->gc, q->w, q->h, EVS_PIX_GRAYF)) < 0 ||
            (rc = evs_image_alloc(&q->mk, q->w, q->h, EVS_PIX_GRAY8)) < 0 ||
            (rc = evs_image_alloc(&q->mc, q->w, q->h, EVS_PIX_RGBF)) < 0 ||
            (rc = evs_image_alloc(&q->mw, q->w, q->h, EVS_PIX_RGBF)) < 0)
            goto end;
        q->corr = calloc((size_t)m->nclips + 1, sizeof(float *));
        q->geo = calloc((size_t)m->nclips + 1, sizeof(*q->geo));
        q->made = calloc((size_t)m->nclips + 1, 1);
        if (!q->corr || !q->geo || !q->made) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
    }
    if ((rc = evs_image_alloc(&s->acc, W, H, EVS_PIX_RGBF)) < 0 ||
        (rc = evs_image_alloc(&s->wt, W, H, EVS_PIX_GRAYF)) < 0)
        goto end;
    for (int k = 0; k < FRAME_SLOTS; k++)
        s->key[k] = -1; /* the images are made on first use */
    if (!(s->d = malloc(sizeof(float) * (size_t)maxrank * 2 + 4096)) ||
        !(s->ta = malloc(sizeof(float) * (size_t)maxdim)) ||
        !(s->tc = malloc(sizeof(float) * (size_t)maxdim))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
end:
    if (rc < 0)
        evs_sample_renderer_free(&s);
    *out = s;
    return rc;
}

/* Model frame @p n, RGB24 (cached). */
static int sample_frame(EvsSampleRenderer *s, const EvsImage **out, int n)
{
    int slot = 0, rc;
    for (int k = 0; k < FRAME_SLOTS; k++) {
        if (s->key[k] == n) {
            slot = k;
            break;
        }
        if (s->used[k] < s->used[slot])
            slot = k;
    }
    s->used[slot] = ++s->clock;
    if (s->key[slot] != n) {
        s->key[slot] = -1;
        if (!s->frame[slot] &&
            (rc = evs_image_alloc(&s->frame[slot], s->m->width, s->m->height, EVS_PIX_RGB24)) < 0)
            return rc;
        if ((rc = evs_samples_read(s->m->samples, s->frame[slot], n)) < 0)
            return rc;
        s->key[slot] = n;
    }
    *out = s->frame[slot];
    return 0;
}

/* A sample's level as a float, as everywhere in rendering. */
static inline float unit(uint8_t v)
{
    return v * (1.0f / 255.0f);
}

/* The region's box of RGB24 @p src into RGBF @p dst. */
static void crop(EvsImage *dst, const EvsImage *src, const RegionState *q)
{
    for (int y = 0; y < q->h; y++) {
        const uint8_t *in = EVS_IMG_ROW(src, q->y0 + y) + 3 * q->x0;
        float *o = (float *)EVS_IMG_ROW(dst, y);
        for (int x = 0; x < 3 * q->w; x++)
            o[x] = unit(in[x]);
    }
}

/* evs_region_gather of an RGB24 image. */
static void gather_u8(float *tex, const EvsRegion *R, const EvsImage *im)
{
    int W = im->width;
    for (int k = 0; k < R->npix; k++) {
        const uint8_t *px = EVS_IMG_ROW(im, R->pix[k] / W) + 3 * (R->pix[k] % W);
        tex[3 * k] = unit(px[0]), tex[3 * k + 1] = unit(px[1]), tex[3 * k + 2] = unit(px[2]);
    }
}

static const double IDENTITY[6] = {1, 0, 0, 0, 1, 0};

/* The box's texture of region r into RGBF @p dst from 3 npix floats @p t;
 * pixels of the box outside the support take a smooth continuation (a
 * normalised blur) so that a moved image reads plausible values there. */
static int box_texture(EvsSampleRenderer *s, EvsImage *dst, int r, const float *t)
{
    const EvsRegion *R = &s->m->regions[r];
    const RegionState *q = &s->rs[r];
    int W = s->m->width, rc;
    EvsImage *acc = s->acc, *wt = s->wt;
    memset(acc->data, 0, acc->stride * acc->height);
    memset(wt->data, 0, wt->stride * wt->height);
    for (int k = 0; k < R->npix; k++) {
        int x = R->pix[k] % W, y = R->pix[k] / W;
        for (int ch = 0; ch < 3; ch++)
            EVS_IMG_F(acc, x, y, ch) = t[3 * k + ch];
        EVS_IMG_F(wt, x, y, 0) = 1;
    }
    for (int y = 0; y < q->h; y++)
        for (int x = 0; x < q->w; x++)
            for (int ch = 0; ch < 3; ch++)
                EVS_IMG_F(dst, x, y, ch) = EVS_IMG_F(acc, q->x0 + x, q->y0 + y, ch);
    if ((rc = evs_image_blur(acc, acc, 3.0)) < 0 || (rc = evs_image_blur(wt, wt, 3.0)) < 0)
        return rc;
    for (int y = 0; y < q->h; y++)
        for (int x = 0; x < q->w; x++) {
            float w = EVS_IMG_F(wt, q->x0 + x, q->y0 + y, 0);
            if (R->weight[(size_t)(q->y0 + y) * W + q->x0 + x] > 0)
                continue;
            for (int ch = 0; ch < 3; ch++)
                EVS_IMG_F(dst, x, y, ch) =
                    w > 1e-6f ? EVS_IMG_F(acc, q->x0 + x, q->y0 + y, ch) / w : 0.5f;
        }
    return 0;
}

static void box_gray(EvsImage *g, const EvsImage *rgb)
{
    for (int y = 0; y < g->height; y++)
        for (int x = 0; x < g->width; x++) {
            const float *p = &EVS_IMG_F(rgb, x, y, 0);
            EVS_IMG_F(g, x, y, 0) = 0.299f * p[0] + 0.587f * p[1] + 0.114f * p[2];
        }
}

/* Registration of recording c's mean face of region r onto the target's
 * (both rebuilt from the coefficient offsets): a shift fitted on the
 * region's core into q->geo[c]; the identity when the fit fails or moves
 * too far. A shift, not an affine map: the mean mouths of two recordings
 * differ in shape as well (what was said), and an affine fit on them
 * stretched by 3-5% where a shift is what the trackers disagree on. q->mc
 * holds the recording's mean, q->gt the target's (gray). */
static int register_means(EvsSampleRenderer *s, int r, int c)
{
    RegionState *q = &s->rs[r];
    const EvsRegion *R = &s->m->regions[r];
    int W = s->m->width, rc;
    double *A = q->geo[c];
    memcpy(A, IDENTITY, sizeof(IDENTITY));
    if ((rc = box_texture(s, q->mw, r, s->ta)) < 0)
        return rc;
    box_gray(q->gt, q->mw);
    if ((rc = box_texture(s, q->mc, r, s->tc)) < 0)
        return rc;
    box_gray(q->gc, q->mc);
    for (int y = 0; y < q->h; y++)
        for (int x = 0; x < q->w; x++)
            EVS_IMG_U8(q->mk, x, y, 0) =
                R->weight[(size_t)(q->y0 + y) * W + q->x0 + x] >= REGISTER_CORE ? 255 : 0;
    double B[6];
    memcpy(B, IDENTITY, sizeof(B));
    if ((rc = evs_image_align(B, q->gt, q->gc, q->mk, 0, 30)) < 0)
        return rc;
    if (rc > 0)
        return 0;
    double move = hypot(B[2], B[5]);
    if (isfinite(move) && move <= REGISTER_MAX_MOVE)
        memcpy(A, B, sizeof(B));
    return 0;
}

/* Recording c's fix for region r (see sample.h): *geo the map (a shift)
 * that moves its samples onto the target's registration, *out the low-passed
 * colour correction D_c left after the move; NULL both when the plan's
 * appearance is the recording's own. */
static int correction(EvsSampleRenderer *s, const float **out, const double **geo, int r, int c,
                      const float *app)
{
    const EvsModel *m = s->m;
    const EvsRegion *R = &m->regions[r];
    RegionState *q = &s->rs[r];
    int K = R->rank, W = m->width, rc, zero = 1;
    *out = NULL, *geo = NULL;
    if (c < 0 || c >= m->nclips)
        return 0;
    if (q->made[c]) {
        *out = q->made[c] == 2 ? q->corr[c] : NULL;
        *geo = q->made[c] == 2 ? q->geo[c] : NULL;
        return 0;
    }
    const float *o = s->off[r] + (size_t)c * K;
    for (int k = 0; k < K; k++)
        zero &= app[k] == o[k];
    if (zero) {
        q->made[c] = 1;
        return 0;
    }
    if (!q->corr[c] && !(q->corr[c] = malloc(sizeof(float) * (size_t)R->dim)))
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    float *t = q->corr[c];
    /* the two mean faces, m + U app and m + U off_c */
    if ((rc = evs_model_reconstruct_region(m, s->ta, r, app)) < 0 ||
        (rc = evs_model_reconstruct_region(m, s->tc, r, o)) < 0 ||
        (rc = register_means(s, r, c)) < 0)
        return rc;
    /* what is left between the target's mean and the moved recording's */
    if ((rc = evs_morph_move(q->morph, q->mw, q->mc, q->geo[c])) < 0)
        return rc;
    for (int k = 0; k < R->npix; k++) {
        int x = R->pix[k] % W - q->x0, y = R->pix[k] / W - q->y0;
        for (int ch = 0; ch < 3; ch++)
            t[3 * k + ch] = s->ta[3 * k + ch] - EVS_IMG_F(q->mw, x, y, ch);
    }
    /* low-pass over the support alone (normalised convolution), so the
     * correction near the region's edge is not pulled towards zero */
    memset(s->acc->data, 0, s->acc->stride * s->acc->height);
    memset(s->wt->data, 0, s->wt->stride * s->wt->height);
    for (int k = 0; k < R->npix; k++) {
        int x = R->pix[k] % W, y = R->pix[k] / W;
        for (int ch = 0; ch < 3; ch++)
            EVS_IMG_F(s->acc, x, y, ch) = t[3 * k + ch];
        EVS_IMG_F(s->wt, x, y, 0) = 1;
    }
    double sigma = CORRECTION_SIGMA * (m->face_box[2] > 0 ? m->face_box[2] : W);
    if ((rc = evs_image_blur(s->acc, s->acc, sigma)) < 0 ||
        (rc = evs_image_blur(s->wt, s->wt, sigma)) < 0)
        return rc;
    for (int k = 0; k < R->npix; k++) {
        int x = R->pix[k] % W, y = R->pix[k] / W;
        float w = EVS_IMG_F(s->wt, x, y, 0);
        for (int ch = 0; ch < 3; ch++)
            t[3 * k + ch] = w > 1e-6f ? EVS_IMG_F(s->acc, x, y, ch) / w : 0;
    }
    q->made[c] = 2;
    *out = t, *geo = q->geo[c];
    return 0;
}

static int is_identity(const double *A)
{
    return !A || memcmp(A, IDENTITY, sizeof(IDENTITY)) == 0;
}

static void gather_box(float *tex, const EvsRegion *R, const RegionState *q, const EvsImage *im,
                       int W)
{
    for (int k = 0; k < R->npix; k++) {
        const float *px = &EVS_IMG_F(im, R->pix[k] % W - q->x0, R->pix[k] / W - q->y0, 0);
        tex[3 * k] = px[0], tex[3 * k + 1] = px[1], tex[3 * k + 2] = px[2];
    }
}

int evs_sample_renderer_region(EvsSampleRenderer *self, float *tex, int r, const EvsTrajPoint *p,
                               const float *app, unsigned look)
{
    EvsSampleRenderer *s = self;
    const EvsModel *m = s->m;
    if (r < 0 || r >= m->nregions || p->a < 0 || p->a >= m->nframes || p->b < 0 ||
        p->b >= m->nframes)
        return evs_fail(EVS_ERR_INVAL, "synth", "sample render: bad region %d or frames", r);
    if (look != s->look) {
        for (int i = 0; i < m->nregions; i++)
            memset(s->rs[i].made, 0, (size_t)m->nclips + 1);
        s->look = look;
    }
    const EvsRegion *R = &m->regions[r];
    RegionState *q = &s->rs[r];
    int W = m->width, rc;
    float t = p->t;
    if (t <= 0 || p->a == p->b)
        t = 0;
    const float *da, *db = NULL;
    const double *ga, *gb = NULL;
    if ((rc = correction(s, &da, &ga, r, m->frames[p->a].clip, app)) < 0)
        return rc;
    if (t > 0 && (rc = correction(s, &db, &gb, r, m->frames[p->b].clip, app)) < 0)
        return rc;
    const EvsImage *fa, *fb;
    if ((rc = sample_frame(s, &fa, p->a)) < 0)
        return rc;
    if (t == 0 && is_identity(ga)) {
        gather_u8(tex, R, fa);
    } else if (t == 0) {
        crop(q->ca, fa, q);
        if ((rc = evs_morph_move(q->morph, q->co, q->ca, ga)) < 0)
            return rc;
        gather_box(tex, R, q, q->co, W);
    } else {
        crop(q->ca, fa, q);
        if ((rc = sample_frame(s, &fb, p->b)) < 0)
            return rc;
        crop(q->cb, fb, q);
        /* the moves depend on the plan's appearance: keys of one look */
        int64_t ka = ((int64_t)s->look << 32) | (uint32_t)p->a;
        int64_t kb = ((int64_t)s->look << 32) | (uint32_t)p->b;
        if ((rc = evs_morph_moved(q->morph, q->co, q->ca, q->cb, ga, gb, t, ka, kb)) < 0)
            return rc;
        gather_box(tex, R, q, q->co, W);
    }
    if (da)
        for (int i = 0; i < R->dim; i++)
            tex[i] += (1 - t) * da[i];
    if (db)
        for (int i = 0; i < R->dim; i++)
            tex[i] += t * db[i];
    return 0;
}
