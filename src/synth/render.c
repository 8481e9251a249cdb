/* Rendering of paper II-B/II-C: regions reconstructed as U c + m (eq. 2),
 * composed with the feathered masks (eq. 1, Fig. 3), the regions but the
 * largest then in the gradient domain over their cores, or with binary
 * masks (the PWB baseline); the face-mask boundary blurred to mimic the
 * point-spread function, then composited over a real background frame, or
 * the mouth pasted in the gradient domain into a real frame (--onto, the
 * carrier frames).
 */
#include "evs_synth.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "poisson.h"

typedef struct RegionMask {
    int npix;
    const int *pix;
    float *w; /* per support pixel */
    int *off; /* per support pixel: its first float in an RGBF image of
                 the canonical size (evs_image_alloc's stride) */
    /* gradient-domain composition (region_gradient): the support's box
     * with a pixel of margin, its core (weight >= 1/2), the support index
     * of each box pixel (-1 outside), the texture kept for the solve and
     * the solve's values; gw = 0: the region is composed by its mask only */
    int gx0, gy0, gw, gh;
    uint8_t *gcore;
    int *gk;
    float *gtex, *gval;
} RegionMask;

/* Where the gradient-domain mouth paste through one warp reads and writes
 * (evs_renderer_onto): its box in the frame, the core (the membrane's
 * unknowns), the pixels that take a cubic sample of the canonical face (the
 * core and its ring), and each one's cubic block and weights. The carrier
 * frames' warps never change, so theirs are made once: finding the core and
 * the taps was about a third of the paste. */
typedef struct PasteGeom {
    int made, fw, fh;        /* the frame size it was made for */
    int bx0, by0, bw, bh, n; /* box; sampled pixels */
    uint8_t *core, *has;     /* bw x bh */
    int *at;                 /* per sampled pixel: its index in the box */
    int *blk;                /* per sampled pixel: the block's top-left x, y */
    float *wxy;              /* per sampled pixel: 4 column, then 4 row weights */
    EvsMembranePlan *plan;   /* the membrane's layout of the core */
    size_t cap;              /* box pixels allocated */
} PasteGeom;

static void geom_release(PasteGeom *g)
{
    free(g->core), free(g->has), free(g->at), free(g->blk), free(g->wxy);
    evs__membrane_plan_free(&g->plan);
    memset(g, 0, sizeof(*g));
}

/* A horizontal run of listed pixels: the passes below work on runs so
 * that their inner loops are contiguous and vectorise. */
typedef struct Run {
    int y, x0, n;
} Run;

struct EvsRenderer {
    const EvsModel *m;
    EvsRenderOpts o;
    RegionMask *rm;
    float *tex;     /* scratch: largest region texture */
    float *tmix;    /* scratch: a blend of two cached textures */
    EvsImage *bg;   /* RGBF: background * (1 - Pi) */
    EvsImage *blur; /* RGBF scratch: the horizontal pass of the PSF blur */
    int nring;
    int *ring_pix;   /* pixels near the face-mask boundary */
    int *ring_off;   /* their float offsets, like RegionMask.off */
    float *ring_w;   /* how much of the blurred value they take */
    float *ring_val; /* scratch: the blurred value of each ring pixel */
    int nhrun, nring_run, psf_r;
    Run *hrun;             /* pixels whose horizontal pass the ring reads */
    Run *ring_run;         /* the ring pixels, as runs */
    float *psf_k;          /* 2 psf_r + 1 taps */
    EvsImage *alpha;       /* GRAYF: soft face mask for the full-frame paste */
    EvsImage *mouth_alpha; /* GRAYF: soft mouth mask for --onto */
    EvsImage *frame_bg;    /* RGB24 source frame */
    /* the mouth paste (--onto, carrier frames): the canonical box around
     * the mouth mask's support, and the scratch of the gradient-domain
     * paste over its box in the frame: the warped mouth, dst - src and then
     * the membrane, the core mask, whether a pixel has a warped value */
    double mbox[4]; /* x0, y0, x1, y1 */
    float *sc_src, *sc_val;
    size_t sc_cap;
    PasteGeom onto_geom; /* the paste's geometry for the warp of the call */
    PasteGeom *car_geom; /* the same per carrier frame, made once (its warp is fixed) */
    /* solve scratch of the composition and of the paste: the two share no
     * scratch, so a frame's paste may run while the next face is composed */
    EvsMembrane *membrane, *paste_membrane;
    /* decoded carrier frames (RGB24), kept: the head replays them */
    EvsImage **carrier;
    /* the paste into the source frame, precomputed: the warp never changes,
     * so each touched pixel keeps its four canonical taps and weights
     * (bilinear x alpha) and its own background weight */
    int npaste;
    int *paste_dst; /* byte offset of the pixel in the frame */
    int *paste_src; /* PASTE_TAPS canonical pixel indices per pixel */
    int *paste_off; /* the same taps as float offsets, like RegionMask.off */
    float *paste_w; /* PASTE_TAPS weights per pixel (sum = alpha) */
    /* the same taps, separably: when a pixel's 4 x 4 block lies inside the
     * canonical frame (no border clamp), the float offset of its top-left
     * tap, else -1; 4 column and 4 row weights (the rows times alpha) */
    int *paste_base;
    float *paste_wx, *paste_wy;
    float *paste_bg;                            /* 3 per pixel: (1 - alpha) x the frame's colour */
    int paste_x0, paste_y0, paste_x1, paste_y1; /* their bounding box, [x0, x1) */
    /* Textures of keyed vectors (evs_renderer_face_blend), direct-mapped by
     * key: the upper face replays real frames, each many times over */
    int tc_slots;
    float **tc_tex;   /* per region: tc_slots textures, or NULL */
    int64_t **tc_key; /* per region: the key held by each slot, -1 empty */
};

/* Memory for the texture cache, all regions together. */
#define TEX_CACHE_BYTES ((size_t)64 << 20)
#define TEX_CACHE_SLOTS 256

/* The Gaussian of evs_image_blur (OpenCV GaussianBlur on float images:
 * 2 round(4 sigma) + 1 taps, normalised in double, replicated border,
 * rows then columns), evaluated only at the pixels that use it: the
 * point-spread blur touches a thin ring around the face mask, about a
 * tenth of the canonical frame, so blurring the whole frame was wasted.
 * It matches evs_image_blur to float rounding, and keeps synthesis free
 * of OpenCV. */
static float *gauss_kernel(double sigma, int *radius)
{
    int n = (int)lrint(sigma * 8 + 1) | 1;
    float *k = malloc(sizeof(float) * (size_t)n);
    if (!k)
        return NULL;
    double sum = 0, s2 = -0.5 / (sigma * sigma);
    for (int i = 0; i < n; i++) {
        double x = i - (n - 1) * 0.5;
        k[i] = (float)exp(s2 * x * x);
        sum += k[i];
    }
    for (int i = 0; i < n; i++)
        k[i] = (float)(k[i] * (1 / sum));
    *radius = n / 2;
    return k;
}

static inline int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* Runs of @p pix (ascending; NULL: all @p npix pixels of a W-wide image). */
static Run *make_runs(const int *pix, int npix, int W, int *nruns)
{
    Run *run = malloc(sizeof(Run) * (size_t)(npix + 1));
    int nr = 0;
    for (int k = 0; run && k < npix; k++) {
        int p = pix ? pix[k] : k, x = p % W, y = p / W;
        if (nr && run[nr - 1].y == y && run[nr - 1].x0 + run[nr - 1].n == x)
            run[nr - 1].n++;
        else
            run[nr++] = (Run){y, x, 1};
    }
    *nruns = nr;
    return run;
}

/* o[j] = sum_i k[i] in[j + nch i], summed in i order like the per-pixel
 * form, over m floats. */
/* GCC -O2's "very cheap" vectoriser skips loops of unknown length */
EVS_CLONES_VECTORISE static void conv_span(const float *in, int step, const float *k, int taps,
                                           float *o, int m)
{
    for (int j = 0; j < m; j++)
        o[j] = 0;
    for (int i = 0; i < taps; i++) {
        const float *a = in + (size_t)i * step;
        float ki = k[i];
        for (int j = 0; j < m; j++)
            o[j] += ki * a[j];
    }
}

/* Horizontal pass of @p src (nch <= 3 channels) at the pixels of @p run
 * into the same pixels of @p dst; the border replicates. */
static void gauss_rows(const EvsImage *src, EvsImage *dst, const float *k, int r, const Run *run,
                       int nruns)
{
    int W = src->width, nch = src->channels;
    for (int q = 0; q < nruns; q++) {
        const float *row = (const float *)EVS_IMG_ROW(src, run[q].y);
        float *out = (float *)EVS_IMG_ROW(dst, run[q].y);
        int a = run[q].x0, b = a + run[q].n;
        int ia = a > r ? a : r, ib = b < W - r ? b : W - r; /* no clamping in [ia, ib) */
        if (ia < ib)
            conv_span(row + (size_t)(ia - r) * nch, nch, k, 2 * r + 1, out + (size_t)ia * nch,
                      (ib - ia) * nch);
        else
            ia = ib = b;
        for (int x = a; x < b; x++) {
            if (x == ia)
                x = ib;
            if (x >= b)
                break;
            float s[3] = {0, 0, 0};
            for (int i = 0; i <= 2 * r; i++) {
                const float *p = row + (size_t)clampi(x + i - r, 0, W - 1) * nch;
                for (int c = 0; c < nch; c++)
                    s[c] += k[i] * p[c];
            }
            for (int c = 0; c < nch; c++)
                out[(size_t)x * nch + c] = s[c];
        }
    }
}

/* Vertical pass over @p tmp (the rows pass) at the pixels of @p run, into
 * @p out (nch floats per pixel, in run order). */
static void gauss_cols(const EvsImage *tmp, const float *k, int r, const Run *run, int nruns,
                       float *out)
{
    int H = tmp->height, nch = tmp->channels, taps = 2 * r + 1;
    size_t step = tmp->stride / sizeof(float);
    for (int q = 0; q < nruns; q++) {
        int y = run[q].y, m = run[q].n * nch;
        const float *col = (const float *)tmp->data + (size_t)run[q].x0 * nch;
        if (y >= r && y + r < H) {
            conv_span(col + (size_t)(y - r) * step, (int)step, k, taps, out, m);
        } else {
            for (int j = 0; j < m; j++)
                out[j] = 0;
            for (int i = 0; i < taps; i++) {
                const float *a = col + (size_t)clampi(y + i - r, 0, H - 1) * step;
                for (int j = 0; j < m; j++)
                    out[j] += k[i] * a[j];
            }
        }
        out += m;
    }
}

/* Whole-image Gaussian (mask preparation, once per renderer). */
static int gauss_blur(const EvsImage *src, double sigma, EvsImage *dst)
{
    int rc = 0, r, nruns, W = src->width, H = src->height, n = W * H, nch = src->channels;
    EvsImage *tmp = NULL;
    float *k = gauss_kernel(sigma, &r), *out = malloc(sizeof(float) * (size_t)n * nch);
    Run *run = make_runs(NULL, n, W, &nruns);
    if (!k || !out || !run) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    if ((rc = evs_image_alloc(&tmp, W, H, src->fmt)) < 0)
        goto end;
    gauss_rows(src, tmp, k, r, run, nruns);
    gauss_cols(tmp, k, r, run, nruns, out);
    for (int i = 0; i < n; i++)
        for (int c = 0; c < nch; c++)
            EVS_IMG_F(dst, i % W, i / W, c) = out[(size_t)i * nch + c];
end:
    evs_image_free(&tmp);
    free(k);
    free(out);
    free(run);
    return rc;
}

/* The face is resampled from the canonical frame into the output frame
 * with Keys' cubic convolution (a = -1/2) on 4 x 4 taps, not bilinearly: a
 * real frame warped into the canonical frame (bilinear, as evs build does)
 * and pasted back at its sub-pixel warp kept 69 % of its lip box's gradient
 * energy with a bilinear paste, 78 % with this one (docs/SYNTHESIS.md,
 * "Mouth detail"). The masks stay bilinear: they are smooth, and cubic
 * overshoot would push them past 1. */
#define PASTE_TAPS 16

static double keys(double t)
{
    t = fabs(t);
    return t < 1 ? (1.5 * t - 2.5) * t * t + 1 : t < 2 ? ((-0.5 * t + 2.5) * t - 4) * t + 2 : 0;
}

/* Cubic taps of canonical point (u, v): the 4 x 4 pixels around it, the
 * border replicated; the weights sum to 1. */
static void cubic_taps(int W, int H, double u, double v, int idx[PASTE_TAPS], float w[PASTE_TAPS])
{
    u = u < 0 ? 0 : u > W - 1 ? W - 1 : u;
    v = v < 0 ? 0 : v > H - 1 ? H - 1 : v;
    int x0 = (int)floor(u), y0 = (int)floor(v);
    double wx[4], wy[4];
    for (int i = 0; i < 4; i++)
        wx[i] = keys(u - (x0 + i - 1)), wy[i] = keys(v - (y0 + i - 1));
    for (int j = 0; j < 4; j++)
        for (int i = 0; i < 4; i++) {
            int x = x0 + i - 1, y = y0 + j - 1;
            x = x < 0 ? 0 : x > W - 1 ? W - 1 : x;
            y = y < 0 ? 0 : y > H - 1 ? H - 1 : y;
            idx[4 * j + i] = y * W + x;
            w[4 * j + i] = (float)(wx[i] * wy[j]);
        }
}

/* Bilinear taps of canonical point (u, v), clamped like evs_warp_composite. */
static void taps(int W, int H, double u, double v, int idx[4], float w[4])
{
    if (u < 0)
        u = 0;
    if (v < 0)
        v = 0;
    if (u > W - 1)
        u = W - 1;
    if (v > H - 1)
        v = H - 1;
    int x0 = (int)u, y0 = (int)v, x1 = x0 + 1 < W ? x0 + 1 : x0, y1 = y0 + 1 < H ? y0 + 1 : y0;
    float fx = (float)(u - x0), fy = (float)(v - y0);
    idx[0] = y0 * W + x0, idx[1] = y0 * W + x1, idx[2] = y1 * W + x0, idx[3] = y1 * W + x1;
    w[0] = (1 - fx) * (1 - fy), w[1] = fx * (1 - fy), w[2] = (1 - fx) * fy, w[3] = fx * fy;
}

/* Offset of canonical pixel @p p's first float in an image laid out like
 * the renderer's own RGBF buffers (the caller's canon normally is: same
 * allocator, same size), so the per-frame loops need no division. */
static int canon_off(const EvsRenderer *r, int p)
{
    int W = r->m->width;
    return (int)((size_t)(p / W) * (r->bg->stride / sizeof(float)) + (size_t)(p % W) * 3);
}

/* The canonical point (u, v) that frame pixel (x, y) samples through the
 * inverse warp; 0 when it falls outside the W x H canonical crop. */
static int canon_point(double *u, double *v, const EvsWarp *inv, int x, int y, int W, int H)
{
    evs_warp_point(u, v, inv, x, y);
    return !(*u < -0.5 || *v < -0.5 || *u > W - 0.5 || *v > H - 0.5);
}

static int build_paste(EvsRenderer *r)
{
    const EvsModel *m = r->m;
    int W = m->width, H = m->height, FW = m->src_width, FH = m->src_height;
    EvsWarp w = {m->source_warp[0], m->source_warp[1], m->source_warp[2], m->source_warp[3]};
    if (!(evs_warp_scale(&w) > 0))
        return evs_fail(EVS_ERR_FORMAT, "synth", "the model's source warp is degenerate");
    EvsWarp inv = evs_warp_invert(&w);
    size_t cap = (size_t)FW * FH;
    r->paste_dst = malloc(sizeof(int) * cap);
    r->paste_src = malloc(sizeof(int) * PASTE_TAPS * cap);
    r->paste_w = malloc(sizeof(float) * PASTE_TAPS * cap);
    r->paste_off = malloc(sizeof(int) * PASTE_TAPS * cap);
    r->paste_bg = malloc(sizeof(float) * 3 * cap);
    r->paste_base = malloc(sizeof(int) * cap);
    r->paste_wx = malloc(sizeof(float) * 4 * cap);
    r->paste_wy = malloc(sizeof(float) * 4 * cap);
    if (!r->paste_dst || !r->paste_src || !r->paste_w || !r->paste_off || !r->paste_bg ||
        !r->paste_base || !r->paste_wx || !r->paste_wy)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    for (int y = 0; y < FH; y++)
        for (int x = 0; x < FW; x++) {
            double u, v;
            if (!canon_point(&u, &v, &inv, x, y, W, H))
                continue;
            int idx[4], ci[PASTE_TAPS];
            float tw[4], cw[PASTE_TAPS], a = 0;
            taps(W, H, u, v, idx, tw);
            for (int k = 0; k < 4; k++)
                a += tw[k] * EVS_IMG_F(r->alpha, idx[k] % W, idx[k] / W, 0);
            if (a <= 0)
                continue;
            if (a > 1)
                a = 1;
            cubic_taps(W, H, u, v, ci, cw);
            int q = r->npaste++;
            if (q == 0)
                r->paste_x0 = r->paste_x1 = x, r->paste_y0 = r->paste_y1 = y;
            r->paste_x0 = x < r->paste_x0 ? x : r->paste_x0;
            r->paste_y0 = y < r->paste_y0 ? y : r->paste_y0;
            r->paste_x1 = x + 1 > r->paste_x1 ? x + 1 : r->paste_x1;
            r->paste_y1 = y + 1 > r->paste_y1 ? y + 1 : r->paste_y1;
            size_t t0 = (size_t)q * PASTE_TAPS;
            r->paste_dst[q] = (int)((size_t)y * r->frame_bg->stride + (size_t)x * 3);
            for (int k = 0; k < PASTE_TAPS; k++)
                r->paste_src[t0 + k] = ci[k], r->paste_w[t0 + k] = a * cw[k],
                                  r->paste_off[t0 + k] = canon_off(r, ci[k]);
            {
                double uc = u < 0       ? 0
                            : u > W - 1 ? W - 1
                                        : u,
                       vc = v < 0       ? 0
                            : v > H - 1 ? H - 1
                                        : v;
                int bx = (int)floor(uc) - 1, by = (int)floor(vc) - 1;
                int inside = bx >= 0 && by >= 0 && bx + 3 <= W - 1 && by + 3 <= H - 1;
                r->paste_base[q] = inside ? canon_off(r, by * W + bx) : -1;
                for (int i = 0; i < 4; i++) {
                    r->paste_wx[4 * q + i] = (float)keys(uc - (bx + i));
                    r->paste_wy[4 * q + i] = (float)(a * keys(vc - (by + i)));
                }
            }
            const uint8_t *px = r->frame_bg->data + r->paste_dst[q];
            for (int c = 0; c < 3; c++)
                r->paste_bg[3 * q + c] = (1 - a) * px[c] * (1.0f / 255.0f);
        }
    return 0;
}

void evs_renderer_free(EvsRenderer **self)
{
    if (!self || !*self)
        return;
    EvsRenderer *r = *self;
    if (r->rm)
        for (int i = 0; i < r->m->nregions; i++)
            free(r->rm[i].w), free(r->rm[i].off), free(r->rm[i].gcore), free(r->rm[i].gk),
                free(r->rm[i].gtex), free(r->rm[i].gval);
    free(r->rm);
    free(r->tex);
    free(r->tmix);
    free(r->ring_pix);
    free(r->ring_w);
    free(r->ring_val);
    free(r->hrun);
    free(r->ring_run);
    free(r->psf_k);
    evs_image_free(&r->bg);
    evs_image_free(&r->blur);
    evs_image_free(&r->alpha);
    evs_image_free(&r->mouth_alpha);
    evs_image_free(&r->frame_bg);
    free(r->sc_src);
    free(r->sc_val);
    geom_release(&r->onto_geom);
    for (int k = 0; r->car_geom && k < r->m->ncarrier; k++)
        geom_release(&r->car_geom[k]);
    free(r->car_geom);
    evs__membrane_free(&r->membrane);
    evs__membrane_free(&r->paste_membrane);
    for (int k = 0; r->carrier && k < r->m->ncarrier; k++)
        evs_image_free(&r->carrier[k]);
    free(r->carrier);
    free(r->paste_dst);
    free(r->paste_src);
    free(r->paste_base);
    free(r->paste_wx);
    free(r->paste_wy);
    free(r->paste_w);
    free(r->paste_off);
    free(r->paste_bg);
    free(r->ring_off);
    if (r->tc_tex)
        for (int i = 0; i < r->m->nregions; i++)
            free(r->tc_tex[i]), free(r->tc_key[i]);
    free(r->tc_tex);
    free(r->tc_key);
    free(r);
    *self = NULL;
}

/* Regions other than the largest (the rest of the face) are composed in
 * the gradient domain: over its core (mask weight >= 1/2) a region shows
 * its own texture plus the membrane of the composite's difference from it
 * around the core (poisson.h), so a colour step between two regions'
 * samples is spread over the whole region instead of showing in the
 * feather. Not with binary masks (the PWB baseline), and not for carrier
 * frames: there only the mouth is pasted, itself in the gradient domain
 * over a core inside the mouth's, and a membrane added inside that core
 * would be undone by the paste's (the sum of two harmonic corrections with
 * the paste's border values is the paste's own). */
static int gradient_setup(EvsRenderer *r)
{
    const EvsModel *m = r->m;
    int W = m->width, H = m->height, base = 0;
    if (r->o.no_blend || r->o.carrier)
        return 0;
    for (int i = 1; i < m->nregions; i++)
        if (r->rm[i].npix > r->rm[base].npix)
            base = i;
    for (int i = 0; i < m->nregions; i++) {
        RegionMask *q = &r->rm[i];
        if (i == base || q->npix == 0)
            continue;
        int x0 = W, y0 = H, x1 = -1, y1 = -1;
        for (int k = 0; k < q->npix; k++) {
            int x = q->pix[k] % W, y = q->pix[k] / W;
            x0 = x < x0 ? x : x0, x1 = x > x1 ? x : x1;
            y0 = y < y0 ? y : y0, y1 = y > y1 ? y : y1;
        }
        /* a pixel of margin, so that the core's border is in the box */
        x0 = x0 > 0 ? x0 - 1 : 0, y0 = y0 > 0 ? y0 - 1 : 0;
        x1 = x1 < W - 1 ? x1 + 1 : W - 1, y1 = y1 < H - 1 ? y1 + 1 : H - 1;
        int bw = x1 - x0 + 1, bh = y1 - y0 + 1, ncore = 0;
        size_t n = (size_t)bw * bh;
        q->gcore = calloc(n, 1);
        q->gk = malloc(sizeof(int) * n);
        q->gtex = malloc(sizeof(float) * 3 * (size_t)q->npix);
        q->gval = malloc(sizeof(float) * 3 * n);
        if (!q->gcore || !q->gk || !q->gtex || !q->gval)
            return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        for (size_t j = 0; j < n; j++)
            q->gk[j] = -1;
        for (int k = 0; k < q->npix; k++) {
            int x = q->pix[k] % W - x0, y = q->pix[k] / W - y0;
            size_t j = (size_t)y * bw + x;
            q->gk[j] = k;
            if (q->w[k] >= 0.5f && x > 0 && y > 0 && x < bw - 1 && y < bh - 1)
                q->gcore[j] = 1, ncore++;
        }
        if (ncore)
            q->gx0 = x0, q->gy0 = y0, q->gw = bw, q->gh = bh;
    }
    return 0;
}

/* Region i in the gradient domain over the composite (gradient_setup). */
static int region_gradient(EvsRenderer *self, EvsImage *canon, int i)
{
    RegionMask *q = &self->rm[i];
    int bw = q->gw, bh = q->gh, rc;
    for (int y = 0; y < bh; y++) {
        const float *row = (const float *)EVS_IMG_ROW(canon, q->gy0 + y) + 3 * (size_t)q->gx0;
        for (int x = 0; x < bw; x++) {
            size_t j = (size_t)y * bw + x;
            int k = q->gk[j];
            for (int c = 0; c < 3; c++)
                q->gval[3 * j + c] =
                    q->gcore[j] || k < 0 ? 0 : row[3 * x + c] - q->gtex[3 * (size_t)k + c];
        }
    }
    if ((rc = evs__membrane_solve(self->membrane, q->gval, bw, bh, 3, q->gcore)) < 0)
        return rc;
    for (int y = 0; y < bh; y++) {
        float *row = (float *)EVS_IMG_ROW(canon, q->gy0 + y) + 3 * (size_t)q->gx0;
        for (int x = 0; x < bw; x++) {
            size_t j = (size_t)y * bw + x;
            if (!q->gcore[j])
                continue;
            const float *t = q->gtex + 3 * (size_t)q->gk[j];
            for (int c = 0; c < 3; c++)
                row[3 * x + c] = t[c] + q->gval[3 * j + c];
        }
    }
    return 0;
}

int evs_renderer_new(EvsRenderer **out, const EvsModel *m, const EvsRenderOpts *opts)
{
    int rc = 0, W = m->width, H = m->height, maxdim = 0;
    EvsImage *pi = NULL, *piblur = NULL, *mw = NULL;
    EvsRenderer *r = calloc(1, sizeof(*r));
    *out = NULL;
    if (!r)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    r->m = m;
    if (opts)
        r->o = *opts;
    if (!(r->o.psf_sigma > 0))
        r->o.psf_sigma = 1.0;
    if (!(r->rm = calloc((size_t)m->nregions, sizeof(RegionMask)))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int i = 0; i < m->nregions; i++) {
        const EvsRegion *R = &m->regions[i];
        RegionMask *q = &r->rm[i];
        q->npix = R->npix;
        q->pix = R->pix;
        if (R->dim > maxdim)
            maxdim = R->dim;
        if (!(q->w = malloc(sizeof(float) * (size_t)(R->npix + 1)))) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
        for (int k = 0; k < R->npix; k++) {
            int p = R->pix[k];
            float w = R->weight[p];
            if (r->o.no_blend) {
                /* binary: the pixel belongs wholly to its heaviest region
                 * (ties to the lower index), so the sum is still Pi */
                int own = 1;
                for (int j = 0; j < m->nregions && own; j++) {
                    float wj = m->regions[j].weight[p];
                    if (j != i && (wj > w || (wj == w && j < i)))
                        own = 0;
                }
                w = own && m->face_mask[p] > 0 ? 1.0f : 0.0f;
            }
            q->w[k] = w;
        }
    }
    if ((rc = gradient_setup(r)) < 0)
        goto end;
    if (!(r->tex = malloc(sizeof(float) * (size_t)(maxdim + 1))) ||
        !(r->tmix = malloc(sizeof(float) * (size_t)(maxdim + 1)))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    if ((rc = evs_image_alloc(&r->bg, W, H, EVS_PIX_RGBF)) < 0 ||
        (rc = evs_image_alloc(&r->blur, W, H, EVS_PIX_RGBF)) < 0 ||
        (rc = evs_image_alloc(&pi, W, H, EVS_PIX_GRAYF)) < 0 ||
        (rc = evs_image_alloc(&piblur, W, H, EVS_PIX_GRAYF)) < 0 ||
        (rc = evs_image_alloc(&r->alpha, W, H, EVS_PIX_GRAYF)) < 0 ||
        (rc = evs_image_alloc(&mw, W, H, EVS_PIX_GRAYF)) < 0 ||
        (rc = evs_image_alloc(&r->mouth_alpha, W, H, EVS_PIX_GRAYF)) < 0)
        goto end;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            float keep = 1.0f - m->face_mask[i];
            for (int c = 0; c < 3; c++)
                EVS_IMG_F(r->bg, x, y, c) = keep * m->background[3 * i + c] * (1.0f / 255.0f);
            EVS_IMG_F(pi, x, y, 0) = m->face_mask[i];
            EVS_IMG_F(mw, x, y, 0) = m->mouth >= 0 ? m->regions[m->mouth].weight[i] : 0;
        }
    /* ring: pixels whose neighbourhood straddles the face boundary; their
     * share of the blurred image peaks (1) right on the edge */
    if ((rc = gauss_blur(pi, 1.5, piblur)) < 0)
        goto end;
    r->ring_pix = malloc(sizeof(int) * (size_t)W * H);
    r->ring_w = malloc(sizeof(float) * (size_t)W * H);
    if (!r->ring_pix || !r->ring_w) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            float b = EVS_IMG_F(piblur, x, y, 0), ring = 4 * b * (1 - b);
            if (ring > 0.02f) {
                r->ring_pix[r->nring] = y * W + x;
                r->ring_w[r->nring++] = ring > 1 ? 1 : ring;
            }
            float a = 2 * b;
            EVS_IMG_F(r->alpha, x, y, 0) = a > 1 ? 1 : a;
        }
    for (int i = 0; i < m->nregions; i++) {
        RegionMask *q = &r->rm[i];
        if (!(q->off = malloc(sizeof(int) * (size_t)(q->npix + 1)))) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
        for (int k = 0; k < q->npix; k++)
            q->off[k] = canon_off(r, q->pix[k]);
    }
    if (!(r->ring_off = malloc(sizeof(int) * (size_t)(r->nring + 1)))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int k = 0; k < r->nring; k++)
        r->ring_off[k] = canon_off(r, r->ring_pix[k]);
    /* the rows pass is needed psf_r rows above and below each ring pixel */
    if (!(r->psf_k = gauss_kernel(r->o.psf_sigma, &r->psf_r))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    int *hpix = NULL;
    unsigned char *need = calloc((size_t)W * H, 1);
    if (need && (hpix = malloc(sizeof(int) * (size_t)W * H))) {
        int nh = 0;
        for (int k = 0; k < r->nring; k++) {
            int x = r->ring_pix[k] % W, y = r->ring_pix[k] / W;
            for (int d = -r->psf_r; d <= r->psf_r; d++)
                need[(size_t)clampi(y + d, 0, H - 1) * W + x] = 1;
        }
        for (int i = 0; i < W * H; i++)
            if (need[i])
                hpix[nh++] = i;
        r->hrun = make_runs(hpix, nh, W, &r->nhrun);
        r->ring_run = make_runs(r->ring_pix, r->nring, W, &r->nring_run);
    }
    free(need);
    free(hpix);
    if (!(r->ring_val = malloc(sizeof(float) * 3 * (size_t)(r->nring + 1))) || !r->hrun ||
        !r->ring_run) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    /* --onto pastes only the mouth: soften its outer (chin) edge too */
    if ((rc = gauss_blur(mw, 2.0, r->mouth_alpha)) < 0)
        goto end;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            float a = EVS_IMG_F(r->mouth_alpha, x, y, 0), w = EVS_IMG_F(mw, x, y, 0);
            EVS_IMG_F(r->mouth_alpha, x, y, 0) = a < w ? a : w;
        }
    /* a point whose bilinear taps miss the support has weight 0: the box
     * grows by a pixel (and half a pixel of rounding) */
    r->mbox[0] = W, r->mbox[1] = H, r->mbox[2] = -1, r->mbox[3] = -1;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            if (EVS_IMG_F(r->mouth_alpha, x, y, 0) > 0) {
                r->mbox[0] = fmin(r->mbox[0], x), r->mbox[1] = fmin(r->mbox[1], y);
                r->mbox[2] = fmax(r->mbox[2], x), r->mbox[3] = fmax(r->mbox[3], y);
            }
    if (r->mbox[2] < 0) {
        r->mbox[0] = r->mbox[1] = 0, r->mbox[2] = W - 1, r->mbox[3] = H - 1;
    }
    r->mbox[0] = fmax(-0.5, r->mbox[0] - 1.5), r->mbox[1] = fmax(-0.5, r->mbox[1] - 1.5);
    r->mbox[2] = fmin(W - 0.5, r->mbox[2] + 1.5), r->mbox[3] = fmin(H - 0.5, r->mbox[3] + 1.5);
    if ((rc = evs__membrane_new(&r->membrane)) < 0 ||
        (rc = evs__membrane_new(&r->paste_membrane)) < 0)
        goto end;
    if (m->source_frame && m->src_width > 0 && m->src_height > 0) {
        if ((rc = evs_image_alloc(&r->frame_bg, m->src_width, m->src_height, EVS_PIX_RGB24)) < 0)
            goto end;
        for (int y = 0; y < m->src_height; y++)
            memcpy(EVS_IMG_ROW(r->frame_bg, y), m->source_frame + (size_t)y * m->src_width * 3,
                   (size_t)m->src_width * 3);
        if ((rc = build_paste(r)) < 0)
            goto end;
    }
end:
    evs_image_free(&pi);
    evs_image_free(&piblur);
    evs_image_free(&mw);
    if (rc < 0)
        evs_renderer_free(&r);
    *out = r;
    return rc;
}

/* Region i's texture for coeffs: from the cache when key >= 0 names a
 * texture made before (the caller promises equal keys mean equal coeffs),
 * else reconstructed (and kept under key). */
static int region_texture(EvsRenderer *self, int i, const float *coeffs, int64_t key,
                          const float **tex)
{
    const EvsModel *m = self->m;
    if (key < 0 || !self->tc_tex || !self->tc_tex[i]) {
        *tex = self->tex;
        return evs_model_reconstruct_region(m, self->tex, i, coeffs);
    }
    int slot = (int)(key % self->tc_slots);
    float *t = self->tc_tex[i] + (size_t)slot * 3 * m->regions[i].npix;
    *tex = t;
    if (self->tc_key[i][slot] == key)
        return 0;
    self->tc_key[i][slot] = -1;
    int rc = evs_model_reconstruct_region(m, t, i, coeffs);
    if (rc >= 0)
        self->tc_key[i][slot] = key;
    return rc;
}

/* Region i's texture for the blend (1 - t) x_a + t x_b of two keyed
 * vectors: the same blend of their cached textures (U c + m is affine), so
 * a path through the same real frames reconstructs each of them once. c is
 * the blended vector itself, reconstructed when the keys cannot be used. */
static int region_blend(EvsRenderer *self, int i, const float *c, const float *ca, const float *cb,
                        float t, int64_t ka, int64_t kb, const float **tex)
{
    if (t == 0 || (ka >= 0 && ka == kb))
        return region_texture(self, i, ka >= 0 ? ca : c, ka, tex);
    if (ka < 0 || kb < 0 || !self->tc_tex || !self->tc_tex[i])
        return region_texture(self, i, c, -1, tex);
    const float *A, *B;
    int rc = region_texture(self, i, ca, ka, &A);
    if (rc < 0)
        return rc;
    if (kb % self->tc_slots == ka % self->tc_slots) {
        /* b would evict a: reconstruct it aside */
        B = self->tex;
        rc = evs_model_reconstruct_region(self->m, self->tex, i, cb);
    } else {
        rc = region_texture(self, i, cb, kb, &B);
    }
    if (rc < 0)
        return rc;
    size_t dim = 3 * (size_t)self->m->regions[i].npix;
    for (size_t d = 0; d < dim; d++)
        self->tmix[d] = (1 - t) * A[d] + t * B[d];
    *tex = self->tmix;
    return 0;
}

/* Room for keyed textures, made on first use; none (plain reconstruction)
 * for regions that would not fit. */
static void cache_init(EvsRenderer *self)
{
    const EvsModel *m = self->m;
    size_t per = 0;
    for (int i = 0; i < m->nregions; i++)
        per += sizeof(float) * 3 * (size_t)m->regions[i].npix;
    int slots = per ? (int)(TEX_CACHE_BYTES / per) : 0;
    if (slots > TEX_CACHE_SLOTS)
        slots = TEX_CACHE_SLOTS;
    if (slots < 8 || !(self->tc_tex = calloc((size_t)m->nregions, sizeof(float *))) ||
        !(self->tc_key = calloc((size_t)m->nregions, sizeof(int64_t *)))) {
        free(self->tc_tex);
        self->tc_tex = NULL;
        self->tc_slots = -1; /* do not try again */
        return;
    }
    self->tc_slots = slots;
    for (int i = 0; i < m->nregions; i++) {
        self->tc_tex[i] = malloc(sizeof(float) * 3 * (size_t)m->regions[i].npix * slots);
        self->tc_key[i] = malloc(sizeof(int64_t) * slots);
        if (!self->tc_tex[i] || !self->tc_key[i]) {
            free(self->tc_tex[i]), free(self->tc_key[i]);
            self->tc_tex[i] = NULL, self->tc_key[i] = NULL;
            continue;
        }
        for (int k = 0; k < slots; k++)
            self->tc_key[i][k] = -1;
    }
}

void evs_renderer_forget(EvsRenderer *self)
{
    if (self->tc_key)
        for (int i = 0; i < self->m->nregions; i++)
            for (int k = 0; self->tc_key[i] && k < self->tc_slots; k++)
                self->tc_key[i][k] = -1;
}

int evs_renderer_face(EvsRenderer *self, EvsImage *canon, const float *const *coeffs)
{
    return evs_renderer_face_blend(self, canon, coeffs, NULL, NULL, NULL, NULL, NULL);
}

/* Composition, eq. 1: the background, then each region's texture weighted
 * by its mask, clamped, then the point-spread blur of the face boundary. */
static int compose_begin(EvsRenderer *self, EvsImage *canon)
{
    const EvsModel *m = self->m;
    int W = m->width, H = m->height;
    if (!canon || canon->fmt != EVS_PIX_RGBF || canon->width != W || canon->height != H)
        return evs_fail(EVS_ERR_INVAL, "synth", "render needs an RGBF %dx%d image", W, H);
    for (int y = 0; y < H; y++)
        memcpy(EVS_IMG_ROW(canon, y), EVS_IMG_ROW(self->bg, y), sizeof(float) * 3 * W);
    return 0;
}

static void compose_region(EvsRenderer *self, EvsImage *canon, int i, const float *tex)
{
    const RegionMask *q = &self->rm[i];
    if (q->gw)
        memcpy(q->gtex, tex, sizeof(float) * 3 * (size_t)q->npix);
    int W = self->m->width, fast = canon->stride == self->bg->stride;
    float *cf = (float *)canon->data;
    for (int k = 0; k < q->npix; k++) {
        float w = q->w[k];
        if (w <= 0)
            continue;
        float *px = fast ? cf + q->off[k] : &EVS_IMG_F(canon, q->pix[k] % W, q->pix[k] / W, 0);
        px[0] += w * tex[3 * k];
        px[1] += w * tex[3 * k + 1];
        px[2] += w * tex[3 * k + 2];
    }
}

static int compose_end(EvsRenderer *self, EvsImage *canon)
{
    int W = self->m->width, H = self->m->height, fast = canon->stride == self->bg->stride, rc;
    float *cf = (float *)canon->data;
    for (int i = 0; i < self->m->nregions; i++)
        if (self->rm[i].gw && (rc = region_gradient(self, canon, i)) < 0)
            return rc;
    for (int y = 0; y < H; y++) {
        float *row = (float *)EVS_IMG_ROW(canon, y);
        for (int x = 0; x < 3 * W; x++)
            row[x] = row[x] < 0 ? 0 : row[x] > 1 ? 1 : row[x];
    }
    gauss_rows(canon, self->blur, self->psf_k, self->psf_r, self->hrun, self->nhrun);
    gauss_cols(self->blur, self->psf_k, self->psf_r, self->ring_run, self->nring_run,
               self->ring_val);
    for (int k = 0; k < self->nring; k++) {
        int p = self->ring_pix[k];
        float w = self->ring_w[k];
        float *a = fast ? cf + self->ring_off[k] : &EVS_IMG_F(canon, p % W, p / W, 0);
        const float *b = self->ring_val + 3 * (size_t)k;
        for (int c = 0; c < 3; c++)
            a[c] = (1 - w) * a[c] + w * b[c];
    }
    return 0;
}

int evs_renderer_face_blend(EvsRenderer *self, EvsImage *canon, const float *const *coeffs,
                            const float *const *ca, const float *const *cb, const float *t,
                            const int64_t *ka, const int64_t *kb)
{
    const EvsModel *m = self->m;
    int rc;
    if ((rc = compose_begin(self, canon)) < 0)
        return rc;
    if (ka && !self->tc_slots)
        cache_init(self);
    for (int i = 0; i < m->nregions; i++) {
        const float *tex;
        if (ca && cb && t && kb)
            rc = region_blend(self, i, coeffs[i], ca[i], cb[i], t[i], ka[i], kb[i], &tex);
        else
            rc = region_texture(self, i, coeffs[i], ka ? ka[i] : -1, &tex);
        if (rc < 0)
            return rc;
        compose_region(self, canon, i, tex);
    }
    return compose_end(self, canon);
}

int evs_renderer_face_textures(EvsRenderer *self, EvsImage *canon, const float *const *tex)
{
    int rc = compose_begin(self, canon);
    if (rc < 0)
        return rc;
    for (int i = 0; i < self->m->nregions; i++)
        compose_region(self, canon, i, tex[i]);
    return compose_end(self, canon);
}

/* The paste's inner loop, separably: four rows of 12 contiguous floats
 * (4 pixels x RGB) weighted into one, then the 4 columns. 60 multiply-adds
 * instead of 48, but on contiguous rows that vectorise, where the 16-tap
 * gather did not: the cubic paste was 14 % of a 30-s synthesis' CPU. */
EVS_CLONES_VECTORISE static void paste_separable(const EvsRenderer *self, const float *cf,
                                                 size_t cstride, uint8_t *out)
{
    for (int q = 0; q < self->npaste; q++) {
        const float *b = self->paste_bg + 3 * q;
        float v[3] = {b[0], b[1], b[2]};
        int base = self->paste_base[q];
        if (base >= 0) {
            const float *wx = self->paste_wx + 4 * q, *wy = self->paste_wy + 4 * q;
            float acc[12] = {0};
            for (int j = 0; j < 4; j++) {
                const float *row = cf + base + (size_t)j * cstride;
                for (int t = 0; t < 12; t++)
                    acc[t] += wy[j] * row[t];
            }
            for (int i = 0; i < 4; i++)
                v[0] += wx[i] * acc[3 * i], v[1] += wx[i] * acc[3 * i + 1],
                    v[2] += wx[i] * acc[3 * i + 2];
        } else {
            /* a block clamped at the frame border: the 16 taps as listed */
            const int *o = self->paste_off + (size_t)q * PASTE_TAPS;
            const float *w = self->paste_w + (size_t)q * PASTE_TAPS;
            for (int k = 0; k < PASTE_TAPS; k++) {
                const float *ck = cf + o[k];
                v[0] += w[k] * ck[0], v[1] += w[k] * ck[1], v[2] += w[k] * ck[2];
            }
        }
        uint8_t *px = out + self->paste_dst[q];
        for (int c = 0; c < 3; c++) {
            float t = v[c] * 255.0f + 0.5f;
            px[c] = (uint8_t)(t < 0 ? 0 : t > 255 ? 255 : t);
        }
    }
}

int evs_renderer_frame(EvsRenderer *self, EvsImage *frame, const EvsImage *canon)
{
    return evs_renderer_frame_update(self, frame, canon, 0);
}

void evs_renderer_frame_rect(const EvsRenderer *self, int *x, int *y, int *w, int *h)
{
    if (self->o.carrier && self->m->ncarrier > 0) {
        *x = *y = 0, *w = self->m->src_width, *h = self->m->src_height;
        return;
    }
    *x = self->paste_x0, *y = self->paste_y0;
    *w = self->paste_x1 - self->paste_x0, *h = self->paste_y1 - self->paste_y0;
}

int evs_renderer_frame_update(EvsRenderer *self, EvsImage *frame, const EvsImage *canon, int has_bg)
{
    const EvsModel *m = self->m;
    if (!self->frame_bg)
        return evs_fail(EVS_ERR_FORMAT, "synth",
                        "the model has no source frame for full-frame output");
    if (frame->width != m->src_width || frame->height != m->src_height || frame->channels != 3)
        return evs_fail(EVS_ERR_INVAL, "synth", "frame must be %dx%d RGB", m->src_width,
                        m->src_height);
    if (frame->fmt != EVS_PIX_RGB24)
        return evs_fail(EVS_ERR_INVAL, "synth", "frame must be RGB24");
    /* the paste rewrites every pixel it touches, so a frame that already
     * holds an output of this renderer keeps the right background */
    for (int y = 0; !has_bg && y < frame->height; y++)
        memcpy(EVS_IMG_ROW(frame, y), EVS_IMG_ROW(self->frame_bg, y), (size_t)frame->width * 3);
    const float *cf = (const float *)canon->data;
    size_t cstride = canon->stride / sizeof(float);
    int W = m->width;
    if (canon->stride == self->bg->stride) {
        /* the common case, with the taps' offsets precomputed; the sums
         * run in the same order as the general loop below */
        paste_separable(self, cf, cstride, frame->data);
        return 0;
    }
    for (int q = 0; q < self->npaste; q++) {
        const int *src = self->paste_src + (size_t)q * PASTE_TAPS;
        const float *w = self->paste_w + (size_t)q * PASTE_TAPS;
        uint8_t *px = frame->data + self->paste_dst[q];
        size_t off[PASTE_TAPS];
        for (int k = 0; k < PASTE_TAPS; k++)
            off[k] = (size_t)(src[k] / W) * cstride + (size_t)(src[k] % W) * 3;
        for (int c = 0; c < 3; c++) {
            float v = self->paste_bg[3 * q + c];
            for (int k = 0; k < PASTE_TAPS; k++)
                v += w[k] * cf[off[k] + c];
            v = v * 255.0f + 0.5f;
            px[c] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
        }
    }
    return 0;
}

/* Bilinear value of the GRAYF mask at canonical (u, v). */
static float mask_at(const EvsImage *a, double u, double v)
{
    int idx[4];
    float tw[4], s = 0;
    taps(a->width, a->height, u, v, idx, tw);
    for (int k = 0; k < 4; k++)
        s += tw[k] * EVS_IMG_F(a, idx[k] % a->width, idx[k] / a->width, 0);
    return s;
}

/* keys() at t + 1, t, 1 - t, 2 - t for t in [0, 1), as polynomials: the
 * paste's per-pixel weights, where the branches of keys() cost a tenth of
 * the default synthesis. */
static inline void keys4(float w[4], float t)
{
    w[0] = ((-0.5f * t + 1.0f) * t - 0.5f) * t;
    w[1] = (1.5f * t - 2.5f) * t * t + 1.0f;
    w[2] = ((-1.5f * t + 2.0f) * t + 0.5f) * t;
    w[3] = (0.5f * t - 0.5f) * t * t;
}

/* The Keys cubic block of canonical point (u, v) in a W x H image, the
 * border replicated: its top-left pixel (x0, y0) (before the clamp) and
 * cubic_taps' weights, 4 columns and 4 rows. */
static void cubic_block(int W, int H, double u, double v, int *bx, int *by, float wx[4],
                        float wy[4])
{
    u = u < 0 ? 0 : u > W - 1 ? W - 1 : u;
    v = v < 0 ? 0 : v > H - 1 ? H - 1 : v;
    int x0 = (int)floor(u) - 1, y0 = (int)floor(v) - 1;
    keys4(wx, (float)(u - (x0 + 1)));
    keys4(wy, (float)(v - (y0 + 1)));
    *bx = x0, *by = y0;
}

/* The cubic of a block (cubic_block) of the canonical RGBF image, applied
 * separably (4 rows of 12 contiguous floats). */
static void cubic_apply(const EvsImage *canon, int x0, int y0, const float wx[4], const float wy[4],
                        float s[3])
{
    int W = canon->width, H = canon->height;
    s[0] = s[1] = s[2] = 0;
    for (int j = 0; j < 4; j++) {
        const float *row = (const float *)EVS_IMG_ROW(canon, clampi(y0 + j, 0, H - 1));
        float r[3] = {0, 0, 0};
        if (x0 >= 0 && x0 + 3 < W) {
            const float *p = row + 3 * x0;
            for (int i = 0; i < 4; i++)
                r[0] += wx[i] * p[3 * i], r[1] += wx[i] * p[3 * i + 1],
                    r[2] += wx[i] * p[3 * i + 2];
        } else {
            for (int i = 0; i < 4; i++) {
                const float *p = row + 3 * clampi(x0 + i, 0, W - 1);
                r[0] += wx[i] * p[0], r[1] += wx[i] * p[1], r[2] += wx[i] * p[2];
            }
        }
        s[0] += wy[j] * r[0], s[1] += wy[j] * r[1], s[2] += wy[j] * r[2];
    }
}

/* Keys cubic of the canonical RGBF image at (u, v), the border replicated. */
static void cubic_at(const EvsImage *canon, double u, double v, float s[3])
{
    int x0, y0;
    float wx[4], wy[4];
    cubic_block(canon->width, canon->height, u, v, &x0, &y0, wx, wy);
    cubic_apply(canon, x0, y0, wx, wy, s);
}

/* The gradient-domain paste of the warped mouth (sc_src, 0-255) over its
 * box in the frame: inside the core, src plus the membrane of the frame's
 * difference from src around the core, so the mouth's own gradients are
 * kept and its colour meets the frame's on the edge (poisson.h). */
static int seamless_paste(EvsRenderer *self, EvsImage *frame, const PasteGeom *g)
{
    int bx0 = g->bx0, by0 = g->by0, bw = g->bw, bh = g->bh;
    size_t n = (size_t)bw * bh;
    float *src = self->sc_src, *val = self->sc_val;
    for (int y = 0; y < bh; y++) {
        const uint8_t *row = EVS_IMG_ROW(frame, by0 + y) + 3 * (size_t)bx0;
        for (int x = 0; x < bw; x++) {
            size_t i = (size_t)y * bw + x;
            for (int c = 0; c < 3; c++)
                val[3 * i + c] = g->core[i] || !g->has[i] ? 0 : row[3 * x + c] - src[3 * i + c];
        }
    }
    int rc = evs__membrane_solve_plan(self->paste_membrane, g->plan, val, 3);
    if (rc < 0)
        return rc;
    for (size_t i = 0; i < n; i++) {
        if (!g->core[i])
            continue;
        uint8_t *px = EVS_IMG_ROW(frame, by0 + (int)(i / bw)) + 3 * (bx0 + i % bw);
        for (int c = 0; c < 3; c++) {
            float t = src[3 * i + c] + val[3 * i + c] + 0.5f;
            px[c] = (uint8_t)(t < 0 ? 0 : t > 255 ? 255 : t);
        }
    }
    return 0;
}

/* The seamless paste's geometry (PasteGeom) for box (bx0, by0, bw, bh) of
 * a fw x fh frame, through the inverse warp @p inv. */
static int geom_make(const EvsRenderer *self, PasteGeom *g, const EvsWarp *inv, int bx0, int by0,
                     int bw, int bh, int fw, int fh)
{
    const EvsImage *al = self->mouth_alpha;
    int W = al->width, H = al->height;
    size_t n = (size_t)bw * bh;
    g->made = 0;
    if (n > g->cap) {
        free(g->core), free(g->has), free(g->at), free(g->blk), free(g->wxy);
        g->core = malloc(n), g->has = malloc(n);
        g->at = malloc(sizeof(int) * n), g->blk = malloc(sizeof(int) * 2 * n);
        g->wxy = malloc(sizeof(float) * 8 * n);
        g->cap = n;
        if (!g->core || !g->has || !g->at || !g->blk || !g->wxy) {
            geom_release(g);
            return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        }
    }
    /* the membrane reads the mouth only over the core and the pixels
     * next to it: the core first, from the mask alone, then the cubic
     * samples there (the feather beyond was a third of the paste) */
    memset(g->core, 0, n);
    memset(g->has, 0, n);
    for (int y = by0; y < by0 + bh; y++)
        for (int x = bx0; x < bx0 + bw; x++) {
            double u, v;
            if (!canon_point(&u, &v, inv, x, y, W, H))
                continue;
            g->has[(size_t)(y - by0) * bw + (x - bx0)] =
                mask_at(al, u, v) >= 0.5f && x > 0 && y > 0 && x < fw - 1 && y < fh - 1;
        }
    /* the core less its edge: the edge's pixels are the membrane's
     * border, so the colour there is the mouth's (dst - src with src the
     * mouth), not the canonical face's just outside the mouth, whose
     * step from the mouth (binary masks: a hard one) the border would
     * otherwise carry into the frame */
    for (int y = 1; y < bh - 1; y++)
        for (int x = 1; x < bw - 1; x++) {
            size_t i = (size_t)y * bw + x;
            const uint8_t *h = g->has;
            g->core[i] = h[i] && h[i - 1] && h[i + 1] && h[i - bw] && h[i + bw];
        }
    memset(g->has, 0, n);
    g->n = 0;
    for (int y = 0; y < bh; y++)
        for (int x = 0; x < bw; x++) {
            size_t i = (size_t)y * bw + x;
            const uint8_t *cr = g->core;
            if (!cr[i] && !(x > 0 && cr[i - 1]) && !(x < bw - 1 && cr[i + 1]) &&
                !(y > 0 && cr[i - bw]) && !(y < bh - 1 && cr[i + bw]))
                continue;
            double u, v;
            evs_warp_point(&u, &v, inv, bx0 + x, by0 + y);
            int k = g->n++;
            g->has[i] = 1;
            g->at[k] = (int)i;
            cubic_block(W, H, u, v, &g->blk[2 * k], &g->blk[2 * k + 1], g->wxy + 8 * k,
                        g->wxy + 8 * k + 4);
        }
    int rc = g->plan ? evs__membrane_plan_set(g->plan, bw, bh, g->core)
                     : evs__membrane_plan_new(&g->plan, bw, bh, g->core);
    if (rc < 0)
        return rc;
    g->bx0 = bx0, g->by0 = by0, g->bw = bw, g->bh = bh, g->fw = fw, g->fh = fh;
    g->made = 1;
    return 0;
}

/* The mouth pasted like evs_warp_composite (same pixels, same bilinear
 * mask) but with the cubic resampling of the full-frame paste; only the
 * frame pixels over the mouth mask's box are visited. @p g: where the
 * seamless paste's geometry for this warp is kept (made if not yet), or
 * NULL (made afresh). */
static int onto(EvsRenderer *self, EvsImage *frame, const EvsImage *canon, const EvsWarp *w,
                PasteGeom *g)
{
    const EvsImage *al = self->mouth_alpha;
    int W = al->width, H = al->height, rc;
    if (!canon || canon->fmt != EVS_PIX_RGBF || canon->width != W || canon->height != H)
        return evs_fail(EVS_ERR_INVAL, "synth", "onto needs an RGBF %dx%d face", W, H);
    if (frame->channels != 3 || (frame->fmt != EVS_PIX_RGB24 && frame->fmt != EVS_PIX_RGBF))
        return evs_fail(EVS_ERR_INVAL, "synth", "onto: frame must be RGB24 or RGBF");
    if (!(evs_warp_scale(w) > 0))
        return evs_fail(EVS_ERR_INVAL, "synth", "onto: degenerate warp");
    int u8 = frame->fmt == EVS_PIX_RGB24;
    /* gradient-domain paste: the mouth's pixels and its core go to scratch
     * over the box, then the membrane puts them in */
    int sc = self->o.seamless && u8;
    if (sc && g && g->made && g->fw == frame->width && g->fh == frame->height)
        goto paste;
    const double *mb = self->mbox;
    EvsRect box = {mb[0], mb[1], mb[2] - mb[0], mb[3] - mb[1]};
    double xy[8];
    evs_warp_rect_corners(xy, w, &box);
    double x0 = xy[0], x1 = xy[0], y0 = xy[1], y1 = xy[1];
    for (int k = 1; k < 4; k++) {
        x0 = fmin(x0, xy[2 * k]), x1 = fmax(x1, xy[2 * k]);
        y0 = fmin(y0, xy[2 * k + 1]), y1 = fmax(y1, xy[2 * k + 1]);
    }
    int bx0 = (int)fmax(0, floor(x0)), by0 = (int)fmax(0, floor(y0));
    int bx1 = (int)fmin(frame->width - 1, ceil(x1)), by1 = (int)fmin(frame->height - 1, ceil(y1));
    if (bx1 < bx0 || by1 < by0)
        return 0;
    int bw = bx1 - bx0 + 1, bh = by1 - by0 + 1;
    EvsWarp inv = evs_warp_invert(w);
    if (sc) {
        if (!g)
            g = &self->onto_geom;
        if ((rc = geom_make(self, g, &inv, bx0, by0, bw, bh, frame->width, frame->height)) < 0)
            return rc;
        goto paste;
    }
    for (int y = by0; y <= by1; y++)
        for (int x = bx0; x <= bx1; x++) {
            double u, v;
            if (!canon_point(&u, &v, &inv, x, y, W, H))
                continue;
            float a = mask_at(al, u, v);
            if (a <= 0)
                continue;
            a = a > 1 ? 1 : a;
            float s[3];
            cubic_at(canon, u, v, s);
            for (int c = 0; c < 3; c++) {
                float f =
                    u8 ? EVS_IMG_U8(frame, x, y, c) * (1.0f / 255.0f) : EVS_IMG_F(frame, x, y, c);
                float t = s[c] < 0 ? 0 : s[c] > 1 ? 1 : s[c];
                t = a * t + (1 - a) * f;
                if (u8) {
                    t = t * 255.0f + 0.5f;
                    EVS_IMG_U8(frame, x, y, c) = (uint8_t)(t < 0 ? 0 : t > 255 ? 255 : t);
                } else {
                    EVS_IMG_F(frame, x, y, c) = t;
                }
            }
        }
    return 0;
paste:;
    size_t n = (size_t)g->bw * g->bh;
    if (n > self->sc_cap) {
        free(self->sc_src), free(self->sc_val);
        self->sc_src = malloc(sizeof(float) * 3 * n);
        self->sc_val = malloc(sizeof(float) * 3 * n);
        self->sc_cap = n;
        if (!self->sc_src || !self->sc_val) {
            self->sc_cap = 0;
            return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        }
    }
    for (int k = 0; k < g->n; k++) {
        float s[3], *o = self->sc_src + 3 * (size_t)g->at[k];
        cubic_apply(canon, g->blk[2 * k], g->blk[2 * k + 1], g->wxy + 8 * k, g->wxy + 8 * k + 4, s);
        for (int c = 0; c < 3; c++)
            o[c] = (s[c] < 0 ? 0 : s[c] > 1 ? 1 : s[c]) * 255.0f;
    }
    return seamless_paste(self, frame, g);
}

int evs_renderer_onto(EvsRenderer *self, EvsImage *frame, const EvsImage *canon, const EvsWarp *w)
{
    return onto(self, frame, canon, w, NULL);
}

/* Carrier frames kept decoded for at most this many bytes. */
#define CARRIER_CACHE_BYTES ((size_t)128 << 20)

void evs_renderer_carrier_rect(const EvsRenderer *self, int k, int *x, int *y, int *w, int *h)
{
    const PasteGeom *g =
        self->car_geom && k >= 0 && k < self->m->ncarrier ? &self->car_geom[k] : NULL;
    if (g && g->made && self->o.seamless) {
        *x = g->bx0, *y = g->by0, *w = g->bw, *h = g->bh;
        return;
    }
    *x = *y = 0, *w = self->m->src_width, *h = self->m->src_height;
}

int evs_renderer_carrier(EvsRenderer *self, EvsImage *frame, const EvsImage *canon, int k)
{
    const EvsModel *m = self->m;
    int rc;
    if (k < 0 || k >= m->ncarrier)
        return evs_fail(EVS_ERR_INVAL, "synth", "no carrier frame %d of %d", k, m->ncarrier);
    /* the head replays a run of carrier frames: each is decoded once */
    size_t bytes = (size_t)m->ncarrier * frame->stride * frame->height;
    if (!self->carrier && bytes <= CARRIER_CACHE_BYTES)
        self->carrier = calloc((size_t)m->ncarrier, sizeof(EvsImage *));
    EvsImage *c = self->carrier ? self->carrier[k] : NULL;
    if (self->carrier && !c) {
        if ((rc = evs_image_alloc(&c, frame->width, frame->height, frame->fmt)) < 0)
            return rc;
        if ((rc = evs_samples_read(m->carrier, c, k)) < 0) {
            evs_image_free(&c);
            return rc;
        }
        self->carrier[k] = c;
    }
    if (c && c->width == frame->width && c->height == frame->height && c->fmt == frame->fmt) {
        for (int y = 0; y < frame->height; y++)
            memcpy(EVS_IMG_ROW(frame, y), EVS_IMG_ROW(c, y),
                   (size_t)frame->width * frame->channels * evs_pixfmt_bytes(frame->fmt));
    } else if ((rc = evs_samples_read(m->carrier, frame, k)) < 0) {
        return rc;
    }
    const float *w4 = m->frames[m->carrier_frame[k]].warp;
    EvsWarp w = {w4[0], w4[1], w4[2], w4[3]};
    if (!self->car_geom && !(self->car_geom = calloc((size_t)m->ncarrier, sizeof(PasteGeom))))
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    return onto(self, frame, canon, &w, &self->car_geom[k]);
}
