/* Real pixels for synthesis (see sample.h). Decoded samples are kept as
 * float images in a direct-mapped cache keyed by frame; each region is
 * morphed inside its own bounding box only, which for the mouth is about a
 * fifth of the canonical frame. */
#include "sample.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "morph.h"

/* Decoded samples kept, as float images (0.37 MB each at 170 x 180): the
 * upper face replays a run of real frames (75 in a GRID clip) over and over.
 * Least recently used goes: direct-mapped by frame number, the mouth's
 * samples kept evicting the walk's, and a 30-s synthesis decoded about one
 * sample per output frame (750), 8 % of its CPU. */
#define FRAME_SLOTS 128
/* Room around a region's support for the flow to see the lip edges. */
#define BOX_MARGIN 6
/* Smoothing of the appearance correction, in face-box widths: lighting
 * and white balance change slowly across the face, lip and teeth detail
 * does not. */
#define CORRECTION_SIGMA 0.08

typedef struct RegionState {
    int x0, y0, w, h; /* bounding box (with margin) */
    EvsMorph *morph;
    EvsImage *ca, *cb, *co; /* RGBF crops */
    float **corr;           /* per clip: 3 npix floats, or NULL (not made or zero) */
    unsigned char *made;    /* per clip: 0 not made, 1 zero, 2 in corr */
} RegionState;

struct EvsSampleRenderer {
    const EvsModel *m;
    const float *const *off;
    RegionState *rs;
    EvsImage *rgb; /* decode scratch */
    EvsImage *frame[FRAME_SLOTS];
    int key[FRAME_SLOTS];
    unsigned used[FRAME_SLOTS], clock; /* last use of each slot */
    unsigned look;
    EvsImage *acc, *wt; /* correction scratch */
    float *d;           /* scratch: rank floats */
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
        for (int c = 0; q->corr && c < s->m->nclips; c++)
            free(q->corr[c]);
        free(q->corr);
        free(q->made);
    }
    free(s->rs);
    evs_image_free(&s->rgb);
    for (int k = 0; k < FRAME_SLOTS; k++)
        evs_image_free(&s->frame[k]);
    evs_image_free(&s->acc);
    evs_image_free(&s->wt);
    free(s->d);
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
    int rc = 0, W = m->width, H = m->height, maxrank = 1;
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
        if ((rc = evs_morph_new(&q->morph, q->w, q->h)) < 0 ||
            (rc = evs_image_alloc(&q->ca, q->w, q->h, EVS_PIX_RGBF)) < 0 ||
            (rc = evs_image_alloc(&q->cb, q->w, q->h, EVS_PIX_RGBF)) < 0 ||
            (rc = evs_image_alloc(&q->co, q->w, q->h, EVS_PIX_RGBF)) < 0)
            goto end;
        q->corr = calloc((size_t)m->nclips + 1, sizeof(float *));
        q->made = calloc((size_t)m->nclips + 1, 1);
        if (!q->corr || !q->made) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
    }
    if ((rc = evs_image_alloc(&s->rgb, W, H, EVS_PIX_RGB24)) < 0 ||
        (rc = evs_image_alloc(&s->acc, W, H, EVS_PIX_RGBF)) < 0 ||
        (rc = evs_image_alloc(&s->wt, W, H, EVS_PIX_GRAYF)) < 0)
        goto end;
    for (int k = 0; k < FRAME_SLOTS; k++) {
        s->key[k] = -1;
        if ((rc = evs_image_alloc(&s->frame[k], W, H, EVS_PIX_RGBF)) < 0)
            goto end;
    }
    if (!(s->d = malloc(sizeof(float) * (size_t)maxrank * 2 + 4096))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
end:
    if (rc < 0)
        evs_sample_renderer_free(&s);
    *out = s;
    return rc;
}

/* Model frame @p n as a float image (cached). */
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
    EvsImage *f = s->frame[slot];
    s->used[slot] = ++s->clock;
    if (s->key[slot] != n) {
        s->key[slot] = -1;
        if ((rc = evs_samples_read(s->m->samples, s->rgb, n)) < 0)
            return rc;
        for (int y = 0; y < f->height; y++) {
            const uint8_t *in = EVS_IMG_ROW(s->rgb, y);
            float *o = (float *)EVS_IMG_ROW(f, y);
            for (int x = 0; x < 3 * f->width; x++)
                o[x] = in[x] * (1.0f / 255.0f);
        }
        s->key[slot] = n;
    }
    *out = f;
    return 0;
}

static void crop(EvsImage *dst, const EvsImage *src, const RegionState *q)
{
    for (int y = 0; y < q->h; y++)
        memcpy(EVS_IMG_ROW(dst, y), (const float *)EVS_IMG_ROW(src, q->y0 + y) + 3 * q->x0,
               sizeof(float) * 3 * q->w);
}

/* D_c of region r (see sample.h): NULL when it is exactly zero. */
static int correction(EvsSampleRenderer *s, const float **out, int r, int c, const float *app)
{
    const EvsModel *m = s->m;
    const EvsRegion *R = &m->regions[r];
    RegionState *q = &s->rs[r];
    int K = R->rank, W = m->width, rc, zero = 1;
    *out = NULL;
    if (c < 0 || c >= m->nclips)
        return 0;
    if (q->made[c]) {
        *out = q->made[c] == 2 ? q->corr[c] : NULL;
        return 0;
    }
    const float *o = s->off[r] + (size_t)c * K;
    float *d = s->d;
    for (int k = 0; k < K; k++)
        zero &= (d[k] = app[k] - o[k]) == 0.0f;
    if (zero) {
        q->made[c] = 1;
        return 0;
    }
    if (!q->corr[c] && !(q->corr[c] = malloc(sizeof(float) * (size_t)R->dim)))
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    float *t = q->corr[c];
    /* U d: the reconstruction of d less the mean */
    if ((rc = evs_model_reconstruct_region(m, t, r, d)) < 0)
        return rc;
    for (int i = 0; i < R->dim; i++)
        t[i] -= R->mean[i];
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
    *out = t;
    return 0;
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
    const EvsImage *fa, *fb;
    if ((rc = sample_frame(s, &fa, p->a)) < 0)
        return rc;
    if (t <= 0 || p->a == p->b) {
        evs_region_gather(R, tex, fa);
        t = 0;
    } else {
        crop(q->ca, fa, q);
        if ((rc = sample_frame(s, &fb, p->b)) < 0)
            return rc;
        crop(q->cb, fb, q);
        if ((rc = evs_morph(q->morph, q->co, q->ca, q->cb, t, p->a, p->b)) < 0)
            return rc;
        for (int k = 0; k < R->npix; k++) {
            const float *px = &EVS_IMG_F(q->co, R->pix[k] % W - q->x0, R->pix[k] / W - q->y0, 0);
            tex[3 * k] = px[0], tex[3 * k + 1] = px[1], tex[3 * k + 2] = px[2];
        }
    }
    const float *da, *db = NULL;
    if ((rc = correction(s, &da, r, m->frames[p->a].clip, app)) < 0)
        return rc;
    if (t > 0 && (rc = correction(s, &db, r, m->frames[p->b].clip, app)) < 0)
        return rc;
    if (da)
        for (int i = 0; i < R->dim; i++)
            tex[i] += (1 - t) * da[i];
    if (db)
        for (int i = 0; i < R->dim; i++)
            tex[i] += t * db[i];
    return 0;
}
