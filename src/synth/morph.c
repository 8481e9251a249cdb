/* Motion-compensated morph between two real samples: dense optical flow
 * both ways (DIS), each sample warped part way along it and the two
 * blended, so lips and teeth move between the samples instead of fading
 * one into the other (a cross-dissolve shows both lip edges at once). The
 * flow at the in-between time t is approximated from the two flows as in
 * Jiang et al., "Super SloMo" (CVPR 2018):
 *   F_t0 = -(1 - t) t F_01 + t^2 F_10,   F_t1 = (1 - t)^2 F_01 - t (1 - t) F_10,
 * which is exact for a uniform motion. Flows are kept per pair of samples:
 * a path stays between the same two real frames for several output frames.
 */
#include "morph.h"

#include <stdlib.h>
#include <string.h>

/* Flows kept, least recently used going: a sentence's mouth path visits a
 * few dozen pairs, and a repeated phrase visits them again (a 30-s run of
 * one 3-s sentence ten times: 35-67 pairs a sentence, 184 in all, and with
 * 64 slots 364 flows were computed, with 128 189; 17 MB for GRID's mouth
 * box). A slot's images are made on first use, so a region that never
 * morphs costs nothing. */
#define PAIR_SLOTS 128

typedef struct Pair {
    int64_t ka, kb;
    EvsImage *fx01, *fy01, *fx10, *fy10;
    unsigned used;
} Pair;

struct EvsMorph {
    int w, h;
    EvsImage *ga, *gb; /* GRAY8 */
    EvsImage *mx, *my; /* remap coordinates */
    EvsImage *wa, *wb; /* warped samples */
    EvsImage *pa, *pb; /* samples moved by their affine (flow input only) */
    Pair pair[PAIR_SLOTS];
    unsigned clock;
};

void evs_morph_free(EvsMorph **self)
{
    if (!self || !*self)
        return;
    EvsMorph *m = *self;
    evs_image_free(&m->ga), evs_image_free(&m->gb);
    evs_image_free(&m->mx), evs_image_free(&m->my);
    evs_image_free(&m->wa), evs_image_free(&m->wb);
    evs_image_free(&m->pa), evs_image_free(&m->pb);
    for (int k = 0; k < PAIR_SLOTS; k++) {
        Pair *p = &m->pair[k];
        evs_image_free(&p->fx01), evs_image_free(&p->fy01);
        evs_image_free(&p->fx10), evs_image_free(&p->fy10);
    }
    free(m);
    *self = NULL;
}

int evs_morph_new(EvsMorph **out, int width, int height)
{
    *out = NULL;
    if (width < 1 || height < 1)
        return evs_fail(EVS_ERR_INVAL, "synth", "morph: bad size %dx%d", width, height);
    EvsMorph *m = calloc(1, sizeof(*m));
    if (!m)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    m->w = width, m->h = height;
    int rc = 0;
    if ((rc = evs_image_alloc(&m->ga, width, height, EVS_PIX_GRAY8)) < 0 ||
        (rc = evs_image_alloc(&m->gb, width, height, EVS_PIX_GRAY8)) < 0 ||
        (rc = evs_image_alloc(&m->mx, width, height, EVS_PIX_GRAYF)) < 0 ||
        (rc = evs_image_alloc(&m->my, width, height, EVS_PIX_GRAYF)) < 0 ||
        (rc = evs_image_alloc(&m->wa, width, height, EVS_PIX_RGBF)) < 0 ||
        (rc = evs_image_alloc(&m->wb, width, height, EVS_PIX_RGBF)) < 0 ||
        (rc = evs_image_alloc(&m->pa, width, height, EVS_PIX_RGBF)) < 0 ||
        (rc = evs_image_alloc(&m->pb, width, height, EVS_PIX_RGBF)) < 0)
        goto fail;
    for (int k = 0; k < PAIR_SLOTS; k++)
        m->pair[k].ka = m->pair[k].kb = -1;
    *out = m;
    return 0;
fail:
    evs_morph_free(&m);
    return rc;
}

static const double IDENTITY[6] = {1, 0, 0, 0, 1, 0};

static int is_identity(const double *A)
{
    return !A || memcmp(A, IDENTITY, sizeof(IDENTITY)) == 0;
}

/* Coordinates A (x, y) into mx, my. */
static void affine_map(EvsMorph *m, const double *A)
{
    for (int y = 0; y < m->h; y++) {
        float *mx = (float *)EVS_IMG_ROW(m->mx, y), *my = (float *)EVS_IMG_ROW(m->my, y);
        for (int x = 0; x < m->w; x++) {
            mx[x] = (float)(A[0] * x + A[1] * y + A[2]);
            my[x] = (float)(A[3] * x + A[4] * y + A[5]);
        }
    }
}

int evs_morph_move(EvsMorph *self, EvsImage *out, const EvsImage *src, const double A[6])
{
    EvsMorph *m = self;
    if (src->fmt != EVS_PIX_RGBF || out->fmt != EVS_PIX_RGBF || src->width != m->w ||
        out->width != m->w || src->height != m->h || out->height != m->h)
        return evs_fail(EVS_ERR_INVAL, "synth", "morph: needs RGBF %dx%d images", m->w, m->h);
    if (is_identity(A)) {
        for (int y = 0; y < m->h; y++)
            memcpy(EVS_IMG_ROW(out, y), EVS_IMG_ROW(src, y), sizeof(float) * 3 * m->w);
        return 0;
    }
    affine_map(m, A);
    return evs_image_remap(out, src, m->mx, m->my);
}

/* The flows of pair (ka, kb) (keys < 0: never kept), computed when not
 * kept between a and b, each first moved by its map (NULL: as it is): the
 * moves are made only for a flow that is computed. */
static int pair_flows(EvsMorph *m, Pair **out, const EvsImage *a, const EvsImage *b,
                      const double *Aa, const double *Ab, int64_t ka, int64_t kb)
{
    Pair *p = NULL;
    m->clock++;
    for (int k = 0; k < PAIR_SLOTS && ka >= 0 && kb >= 0; k++)
        if (m->pair[k].ka == ka && m->pair[k].kb == kb)
            p = &m->pair[k];
    if (p) {
        p->used = m->clock;
        *out = p;
        return 0;
    }
    p = &m->pair[0];
    for (int k = 1; k < PAIR_SLOTS; k++)
        if (m->pair[k].used < p->used)
            p = &m->pair[k];
    p->ka = p->kb = -1;
    int rc, W = m->w, H = m->h;
    if (!p->fx01 && ((rc = evs_image_alloc(&p->fx01, W, H, EVS_PIX_GRAYF)) < 0 ||
                     (rc = evs_image_alloc(&p->fy01, W, H, EVS_PIX_GRAYF)) < 0 ||
                     (rc = evs_image_alloc(&p->fx10, W, H, EVS_PIX_GRAYF)) < 0 ||
                     (rc = evs_image_alloc(&p->fy10, W, H, EVS_PIX_GRAYF)) < 0))
        return rc;
    if ((Aa && (rc = evs_morph_move(m, m->pa, a, Aa)) < 0) ||
        (Ab && (rc = evs_morph_move(m, m->pb, b, Ab)) < 0) ||
        (rc = evs_image_to_gray(m->ga, Aa ? m->pa : a)) < 0 ||
        (rc = evs_image_to_gray(m->gb, Ab ? m->pb : b)) < 0 ||
        (rc = evs_image_flow(p->fx01, p->fy01, m->ga, m->gb)) < 0 ||
        (rc = evs_image_flow(p->fx10, p->fy10, m->gb, m->ga)) < 0)
        return rc;
    p->ka = ka, p->kb = kb, p->used = m->clock;
    *out = p;
    return 0;
}

int evs_morph(EvsMorph *self, EvsImage *out, const EvsImage *a, const EvsImage *b, float t,
              int64_t ka, int64_t kb)
{
    return evs_morph_moved(self, out, a, b, NULL, NULL, t, ka, kb);
}

int evs_morph_moved(EvsMorph *self, EvsImage *out, const EvsImage *a, const EvsImage *b,
                    const double Aa[6], const double Ab[6], float t, int64_t ka, int64_t kb)
{
    EvsMorph *m = self;
    int W = m->w, H = m->h, rc;
    if (a->fmt != EVS_PIX_RGBF || b->fmt != EVS_PIX_RGBF || out->fmt != EVS_PIX_RGBF ||
        a->width != W || b->width != W || out->width != W || a->height != H || b->height != H ||
        out->height != H)
        return evs_fail(EVS_ERR_INVAL, "synth", "morph: needs RGBF %dx%d images", W, H);
    if (t <= 0 || t >= 1)
        return evs_morph_move(m, out, t <= 0 ? a : b, t <= 0 ? Aa : Ab);
    if (is_identity(Aa))
        Aa = NULL;
    if (is_identity(Ab))
        Ab = NULL;
    /* the flow is between the moved samples; the warps below go back to
     * the unmoved ones through the affine, so each pixel is resampled once */
    Pair *p;
    if ((rc = pair_flows(m, &p, a, b, Aa, Ab, ka, kb)) < 0)
        return rc;
    /* both are warped to time t; the blend leans on the nearer sample and
     * mixes the two only around the middle, since whatever the flow gets
     * wrong shows as softness where they mix */
    float wb = 0.5f + EVS_MORPH_BLEND_SLOPE * (t - 0.5f);
    wb = wb < 0 ? 0 : wb > 1 ? 1 : wb;
    float c00 = -(1 - t) * t, c01 = t * t;             /* F_t0 */
    float c10 = (1 - t) * (1 - t), c11 = -t * (1 - t); /* F_t1 */
    for (int pass = 0; pass < 2; pass++) {
        /* a sample of weight 0 is not warped (most frames show one alone) */
        if (pass ? wb == 0 : wb == 1)
            continue;
        float u = pass ? c10 : c00, v = pass ? c11 : c01;
        for (int y = 0; y < H; y++) {
            const float *ax = (const float *)EVS_IMG_ROW(p->fx01, y);
            const float *ay = (const float *)EVS_IMG_ROW(p->fy01, y);
            const float *bx = (const float *)EVS_IMG_ROW(p->fx10, y);
            const float *by = (const float *)EVS_IMG_ROW(p->fy10, y);
            float *mx = (float *)EVS_IMG_ROW(m->mx, y), *my = (float *)EVS_IMG_ROW(m->my, y);
            const double *A = pass ? Ab : Aa;
            for (int x = 0; x < W; x++) {
                float px = x + u * ax[x] + v * bx[x], py = y + u * ay[x] + v * by[x];
                if (A)
                    mx[x] = (float)(A[0] * px + A[1] * py + A[2]),
                    my[x] = (float)(A[3] * px + A[4] * py + A[5]);
                else
                    mx[x] = px, my[x] = py;
            }
        }
        /* one sample alone goes straight to out (what the blend gives) */
        const EvsImage *src = pass ? b : a;
        EvsImage *dst = (wb == 0 || wb == 1) && out != a && out != b ? out : pass ? m->wb : m->wa;
        if ((rc = evs_image_remap(dst, src, m->mx, m->my)) < 0)
            return rc;
        if (dst == out)
            return 0;
    }
    for (int y = 0; y < H; y++) {
        const float *pa = (const float *)EVS_IMG_ROW(m->wa, y);
        const float *pb = (const float *)EVS_IMG_ROW(m->wb, y);
        float *o = (float *)EVS_IMG_ROW(out, y);
        /* one sample alone: its warp as it is (what the blend gives) */
        if (wb == 0 || wb == 1)
            memcpy(o, wb == 0 ? pa : pb, sizeof(float) * 3 * W);
        else
            for (int x = 0; x < 3 * W; x++)
                o[x] = (1 - wb) * pa[x] + wb * pb[x];
    }
    return 0;
}
