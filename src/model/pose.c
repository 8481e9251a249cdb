/* Pose of the kept frames: from what tracking recorded, the RMS residual
 * of the registration (how well the model explains the registered face;
 * head turns out of the image plane and failed alignments raise it) and
 * the in-plane roll and scale of the similarity warp, relative to their
 * medians; and the out-of-plane yaw and pitch that evs build measures on
 * each registered crop (evs_pose_estimate, below), since a similarity warp
 * carries neither. */
#include "evs_model.h"

#include <math.h>
#include <stdlib.h>

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* the value at fraction q of sorted v[0..n) */
static double at(const double *v, int n, double q)
{
    int i = (int)floor(q * (n - 1) + 0.5);
    return v[i < 0 ? 0 : i >= n ? n - 1 : i];
}

int evs_model_pose_stats(const EvsModel *m, EvsPoseStats *st)
{
    int n = m->nframes;
    *st = (EvsPoseStats){0};
    if (n <= 0)
        return 0;
    double *r = malloc(sizeof(double) * n), *a = malloc(sizeof(double) * n),
           *s = malloc(sizeof(double) * n), *y = malloc(sizeof(double) * n),
           *p = malloc(sizeof(double) * n);
    if (!r || !a || !s || !y || !p) {
        free(r), free(a), free(s), free(y), free(p);
        return evs_fail(EVS_ERR_NOMEM, "model", "out of memory");
    }
    double sum = 0;
    for (int k = 0; k < n; k++) {
        const float *w = m->frames[k].warp;
        r[k] = m->frames[k].residual;
        a[k] = atan2(w[1], w[0]) * 180 / M_PI;
        s[k] = hypot(w[0], w[1]);
        y[k] = m->frames[k].yaw, p[k] = m->frames[k].pitch;
        sum += r[k];
        st->high += r[k] > EVS_MODEL_RESIDUAL_HIGH;
    }
    qsort(r, n, sizeof(double), cmp_d);
    qsort(a, n, sizeof(double), cmp_d);
    qsort(s, n, sizeof(double), cmp_d);
    qsort(y, n, sizeof(double), cmp_d);
    qsort(p, n, sizeof(double), cmp_d);
    st->residual_mean = sum / n;
    st->residual_p95 = at(r, n, 0.95);
    st->residual_max = r[n - 1];
    double am = at(a, n, 0.5), sm = at(s, n, 0.5);
    st->roll_lo = at(a, n, 0.02) - am, st->roll_hi = at(a, n, 0.98) - am;
    st->scale_lo = sm > 0 ? at(s, n, 0.02) / sm : 0,
    st->scale_hi = sm > 0 ? at(s, n, 0.98) / sm : 0;
    st->yaw_lo = at(y, n, 0.02), st->yaw_hi = at(y, n, 0.98);
    double pm = at(p, n, 0.5);
    st->pitch_lo = at(p, n, 0.02) - pm, st->pitch_hi = at(p, n, 0.98) - pm;
    free(r), free(a), free(s), free(y), free(p);
    return 0;
}

void evs_model_pose_warn(const EvsModel *m, const char *domain)
{
    EvsPoseStats st;
    if (evs_model_pose_stats(m, &st) < 0) {
        evs_error_clear();
        return;
    }
    if (st.residual_mean > EVS_MODEL_RESIDUAL_HIGH)
        evs_warn(domain,
                 "the model's tracking residual is high (mean %.3f, %d of %d frames above %.3f): "
                 "head turns or failed alignments; expect doubled features",
                 st.residual_mean, st.high, m->nframes, EVS_MODEL_RESIDUAL_HIGH);
}

/* ------------------------------------------------ out-of-plane estimate */

/* Bands of the canonical face box (fractions of its width and height) that
 * the estimate compares: the eyes and brows, and the nose between the eyes
 * and the mouth (the mouth moves with speech and is left out). */
static const float EYES_BAND[4] = {0.14f, 0.24f, 0.86f, 0.46f};
static const float NOSE_BAND[4] = {0.32f, 0.50f, 0.68f, 0.68f};

/* Luma of @p im with its slow variation removed (a box mean of radius r
 * subtracted), so lighting gradients across the face do not pull the
 * matches. */
static float *luma_highpass(const EvsImage *im, int r)
{
    int W = im->width, H = im->height;
    float *l = malloc(sizeof(float) * (size_t)W * H);
    double *ii = malloc(sizeof(double) * (size_t)(W + 1) * (H + 1));
    if (!l || !ii) {
        free(l), free(ii);
        return NULL;
    }
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            float v[3];
            for (int c = 0; c < 3; c++)
                v[c] = im->fmt == EVS_PIX_RGBF ? EVS_IMG_F(im, x, y, c)
                                               : EVS_IMG_U8(im, x, y, c) / 255.0f;
            l[(size_t)y * W + x] = 0.299f * v[0] + 0.587f * v[1] + 0.114f * v[2];
        }
    for (int x = 0; x <= W; x++)
        ii[x] = 0;
    for (int y = 0; y < H; y++) {
        double row = 0;
        ii[(size_t)(y + 1) * (W + 1)] = 0;
        for (int x = 0; x < W; x++) {
            row += l[(size_t)y * W + x];
            ii[(size_t)(y + 1) * (W + 1) + x + 1] = ii[(size_t)y * (W + 1) + x + 1] + row;
        }
    }
    float *o = malloc(sizeof(float) * (size_t)W * H);
    if (o)
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                int x0 = x - r < 0 ? 0 : x - r, x1 = x + r + 1 > W ? W : x + r + 1;
                int y0 = y - r < 0 ? 0 : y - r, y1 = y + r + 1 > H ? H : y + r + 1;
                double s = ii[(size_t)y1 * (W + 1) + x1] - ii[(size_t)y0 * (W + 1) + x1] -
                           ii[(size_t)y1 * (W + 1) + x0] + ii[(size_t)y0 * (W + 1) + x0];
                o[(size_t)y * W + x] = l[(size_t)y * W + x] - (float)(s / ((x1 - x0) * (y1 - y0)));
            }
    free(l), free(ii);
    return o;
}

static float sample_bilinear(const float *a, int W, int H, double x, double y)
{
    x = x < 0 ? 0 : x > W - 1 ? W - 1 : x;
    y = y < 0 ? 0 : y > H - 1 ? H - 1 : y;
    int x0 = (int)x, y0 = (int)y, x1 = x0 + 1 < W ? x0 + 1 : x0, y1 = y0 + 1 < H ? y0 + 1 : y0;
    float fx = (float)(x - x0), fy = (float)(y - y0);
    const float *r0 = a + (size_t)y0 * W, *r1 = a + (size_t)y1 * W;
    return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x1]);
}

typedef struct Band {
    int x0, y0, x1, y1; /* pixels [x0, x1) x [y0, y1) of the canonical frame */
} Band;

/* Normalised correlation of a(x + dx, y + dy) with b(x', y) over band @p bd,
 * where x' = x, or 2 mx - x when @p mirror (b mirrored about column mx). */
static double ncc(const float *a, const float *b, int W, int H, Band bd, double dx, double dy,
                  int mirror, double mx, int step)
{
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
    int n = 0;
    for (int y = bd.y0; y < bd.y1; y += step)
        for (int x = bd.x0; x < bd.x1; x += step) {
            double va = sample_bilinear(a, W, H, x + dx, y + dy);
            double vb = mirror ? sample_bilinear(b, W, H, 2 * mx - x, y) : b[(size_t)y * W + x];
            sa += va, sb += vb, saa += va * va, sbb += vb * vb, sab += va * vb, n++;
        }
    if (n < 2)
        return -1;
    double ca = saa - sa * sa / n, cb = sbb - sb * sb / n, cab = sab - sa * sb / n;
    return ca > 0 && cb > 0 ? cab / sqrt(ca * cb) : -1;
}

/* The shift along x (@p axis 0) or y (1) within c0 +- s pixels that best
 * matches a to b over the band, to a fraction of a pixel: every second
 * whole shift, then the best one's neighbours, then the parabola through
 * the best whole shift and its neighbours. @p other is the fixed shift on
 * the other axis. */
static double best_shift(const float *a, const float *b, int W, int H, Band bd, int axis, int c0,
                         int s, double other, int mirror, double mx)
{
#define NCC_AT(d)                                                                                  \
    (axis == 0 ? ncc(a, b, W, H, bd, (d), other, mirror, mx, 1)                                    \
               : ncc(a, b, W, H, bd, other, (d), mirror, mx, 1))
    double best = -2, v[3] = {0};
    int bi = c0, lo = c0 - s, hi = c0 + s;
    for (int d = lo; d <= hi; d += 2) {
        double c = NCC_AT(d);
        if (c > best)
            best = c, bi = d;
    }
    for (int d = bi - 1, b0 = bi; d <= b0 + 1; d += 2) {
        double c = d >= lo && d <= hi ? NCC_AT(d) : -2;
        if (c > best)
            best = c, bi = d;
    }
    if (bi <= lo || bi >= hi)
        return bi;
    for (int k = -1; k <= 1; k++)
        v[k + 1] = NCC_AT(bi + k);
    double den = v[0] - 2 * v[1] + v[2];
    return den < 0 ? bi + 0.5 * (v[0] - v[2]) / den : bi;
#undef NCC_AT
}

/* The shift (dx, dy) within +-s that best matches a to b over the band:
 * a coarse search over both (every third shift, every second pixel), so a
 * large shift on one axis cannot hide the other, then each axis refined
 * at the other's best shift. */
static void best_shift2(double *dx, double *dy, const float *a, const float *b, int W, int H,
                        Band bd, int s)
{
    double best = -2;
    int bx = 0, by = 0;
    for (int y = -s; y <= s; y += 3)
        for (int x = -s; x <= s; x += 3) {
            double c = ncc(a, b, W, H, bd, x, y, 0, 0, 2);
            if (c > best)
                best = c, bx = x, by = y;
        }
    *dy = best_shift(a, b, W, H, bd, 1, by, 3, bx, 0, 0);
    *dx = best_shift(a, b, W, H, bd, 0, bx, 3, *dy, 0, 0);
    *dy = best_shift(a, b, W, H, bd, 1, (int)lround(*dy), 2, *dx, 0, 0);
}

static Band band_of(const float f[4], const float box[4], int W, int H)
{
    Band b = {(int)lround(box[0] + f[0] * box[2]), (int)lround(box[1] + f[1] * box[3]),
              (int)lround(box[0] + f[2] * box[2]), (int)lround(box[1] + f[3] * box[3])};
    b.x0 = b.x0 < 0 ? 0 : b.x0, b.y0 = b.y0 < 0 ? 0 : b.y0;
    b.x1 = b.x1 > W ? W : b.x1, b.y1 = b.y1 > H ? H : b.y1;
    return b;
}

static double angle_of(double parallax, double depth)
{
    double s = parallax / depth;
    s = s < -1 ? -1 : s > 1 ? 1 : s;
    return asin(s) * 180 / M_PI;
}

int evs_pose_estimate(float *yaw, float *pitch, const EvsImage *face, const float box[4],
                      const EvsImage *ref)
{
    *yaw = 0, *pitch = 0;
    if (!face || (face->fmt != EVS_PIX_RGB24 && face->fmt != EVS_PIX_RGBF) || !(box[2] > 8) ||
        !(box[3] > 8))
        return evs_fail(EVS_ERR_INVAL, "model", "pose: needs an RGB face image and its box");
    if (ref && (ref->width != face->width || ref->height != face->height ||
                (ref->fmt != EVS_PIX_RGB24 && ref->fmt != EVS_PIX_RGBF)))
        return evs_fail(EVS_ERR_INVAL, "model", "pose: reference of another size");
    int W = face->width, H = face->height, rc = 0;
    /* the mirror shift is twice a band's axis offset from the box centre */
    int r = (int)lround(0.06 * box[2]), s = (int)lround(EVS_POSE_SEARCH * box[2]);
    r = r < 2 ? 2 : r, s = s < 2 ? 2 : s;
    float *a = luma_highpass(face, r), *b = ref ? luma_highpass(ref, r) : NULL;
    if (!a || (ref && !b)) {
        rc = evs_fail(EVS_ERR_NOMEM, "model", "out of memory");
        goto end;
    }
    Band eyes = band_of(EYES_BAND, box, W, H), nose = band_of(NOSE_BAND, box, W, H);
    double mx = box[0] + 0.5 * (box[2] - 1), depth = EVS_POSE_DEPTH * box[2];
    /* mirrored about the box's centre column, a band symmetric about column
     * c matches itself shifted by 2 (c - mx) */
    double de = best_shift(a, a, W, H, eyes, 0, 0, 2 * s, 0, 1, mx);
    double dn = best_shift(a, a, W, H, nose, 0, 0, 2 * s, 0, 1, mx);
    *yaw = (float)angle_of(0.5 * (dn - de), depth);
    if (b) {
        double ex, ey, nx, ny;
        best_shift2(&ex, &ey, a, b, W, H, eyes, s);
        best_shift2(&nx, &ny, a, b, W, H, nose, s);
        /* the nose sits in front of the eyes: looking down moves it down */
        *pitch = (float)angle_of(ny - ey, depth);
    }
end:
    free(a), free(b);
    return rc;
}

static float median3(float a, float b, float c)
{
    return a > b ? (b > c ? b : a > c ? c : a) : (a > c ? a : b > c ? c : b);
}

void evs_model_pose_smooth(EvsModel *m)
{
    float py = 0, pp = 0; /* frame k-1's values before smoothing */
    for (int k = 0; k < m->nframes; k++) {
        EvsFrame *f = &m->frames[k];
        float y = f->yaw, p = f->pitch;
        int prev =
            k > 0 && m->frames[k - 1].clip == f->clip && m->frames[k - 1].index == f->index - 1;
        int next = k + 1 < m->nframes && m->frames[k + 1].clip == f->clip &&
                   m->frames[k + 1].index == f->index + 1;
        if (prev && next) {
            f->yaw = median3(py, y, m->frames[k + 1].yaw);
            f->pitch = median3(pp, p, m->frames[k + 1].pitch);
        }
        py = y, pp = p;
    }
}
