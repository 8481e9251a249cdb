/* The membrane solve of the gradient-domain pastes (src/synth/poisson.c):
 * multigrid agrees with Gauss-Seidel run to convergence on irregular
 * regions with noisy border values, and the paste built on it
 * (src + membrane of dst - src) agrees with OpenCV's seamlessClone. */
#include "check.h"
#include "evs_synth.h"
#include "evs_vision.h"
#include "poisson.h"

#include <math.h>
#include <stdint.h>

static uint64_t rng = 0x2545f4914f6cdd1dull;
static double urand(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (rng >> 11) * (1.0 / 9007199254740992.0);
}

/* An ellipse with a wobbly edge, like a mouth mask. */
static void blob(uint8_t *m, int w, int h, double cx, double cy, double rx, double ry)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double a = atan2(y - cy, x - cx), d = hypot((x - cx) / rx, (y - cy) / ry);
            m[y * w + x] = d < 1 + 0.12 * sin(5 * a) + 0.05 * cos(11 * a);
        }
}

static void test_membrane(int w, int h, int nch)
{
    size_t n = (size_t)w * h * nch;
    float *a = malloc(sizeof(float) * n), *b = malloc(sizeof(float) * n);
    uint8_t *m = malloc((size_t)w * h);
    blob(m, w, h, w * 0.5, h * 0.5, w * 0.4, h * 0.38);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            for (int c = 0; c < nch; c++)
                a[((size_t)y * w + x) * nch + c] =
                    (float)(40 * sin(0.08 * x + c) + 0.5 * y + 10 * (urand() - 0.5));
    memcpy(b, a, sizeof(float) * n);
    float lo = a[0], hi = a[0];
    for (size_t i = 0; i < n; i++)
        lo = fminf(lo, a[i]), hi = fmaxf(hi, a[i]);
    EvsMembrane *mb = NULL;
    EVS_CHECK(evs__membrane_new(&mb) == 0);
    EVS_CHECK(evs__membrane_solve(mb, a, w, h, nch, m) == 0);
    EVS_CHECK(evs__membrane_solve_exact(b, w, h, nch, m) > 0);
    double err = 0;
    for (size_t i = 0; i < n; i++)
        err = fmax(err, fabs(a[i] - b[i]));
    /* within 0.3 % of the values' range */
    EVS_CHECK_MSG(err < 0.003 * (hi - lo), "%dx%dx%d: multigrid off by %g of %g", w, h, nch, err,
                  hi - lo);
    printf("membrane %dx%dx%d: max error %.4f of a range of %.1f\n", w, h, nch, err, hi - lo);
    /* a kept plan gives the solve's very values, for other values too, and
     * after a solve of another mask in between */
    EvsMembranePlan *pl = NULL;
    uint8_t *m2 = malloc((size_t)w * h);
    blob(m2, w, h, w * 0.45, h * 0.55, w * 0.3, h * 0.3);
    EVS_CHECK(evs__membrane_plan_new(&pl, w, h, m) == 0);
    for (int round = 0; pl && round < 3; round++) {
        for (size_t i = 0; i < n; i++)
            a[i] = b[i] = (float)(20 * cos(0.3 * (double)i + round) + round);
        EVS_CHECK(evs__membrane_solve(mb, a, w, h, nch, m) == 0);
        EVS_CHECK(evs__membrane_solve_plan(mb, pl, b, nch) == 0);
        EVS_CHECK_MSG(!memcmp(a, b, sizeof(float) * n), "%dx%dx%d round %d: plan differs", w, h,
                      nch, round);
        /* another mask's solve, through the same scratch */
        EVS_CHECK(evs__membrane_solve(mb, a, w, h, nch, m2) == 0);
    }
    /* the plan remade for the other mask is that mask's */
    memcpy(b, a, sizeof(float) * n);
    EVS_CHECK(pl && evs__membrane_plan_set(pl, w, h, m2) == 0);
    EVS_CHECK(evs__membrane_solve(mb, a, w, h, nch, m2) == 0);
    EVS_CHECK(pl && evs__membrane_solve_plan(mb, pl, b, nch) == 0);
    EVS_CHECK(!memcmp(a, b, sizeof(float) * n));
    evs__membrane_plan_free(&pl);
    EVS_CHECK(pl == NULL);
    free(m2);
    evs__membrane_free(&mb);
    EVS_CHECK(mb == NULL);
    free(a), free(b), free(m);
}

/* src + membrane(dst - src) against seamlessClone on a generated mouth:
 * a patterned patch with another colour cast pasted into a textured frame. */
static void test_against_opencv(void)
{
    int w = 160, h = 120, bw = 90, bh = 60, bx = 35, by = 30;
    EvsImage *dst = NULL, *src = NULL, *mask = NULL, *cv = NULL;
    if (evs_image_alloc(&dst, w, h, EVS_PIX_RGB24) < 0 ||
        evs_image_alloc(&src, w, h, EVS_PIX_RGB24) < 0 ||
        evs_image_alloc(&cv, w, h, EVS_PIX_RGB24) < 0 ||
        evs_image_alloc(&mask, w, h, EVS_PIX_GRAY8) < 0)
        abort();
    uint8_t *core = malloc((size_t)bw * bh);
    float *val = malloc(sizeof(float) * 3 * bw * bh), *sv = malloc(sizeof(float) * 3 * bw * bh);
    blob(core, bw, bh, bw * 0.5, bh * 0.5, bw * 0.38, bh * 0.34);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            EVS_IMG_U8(mask, x, y, 0) = 0;
            for (int c = 0; c < 3; c++) {
                double d = 120 + 40 * sin(0.05 * x + 0.03 * y + c) + 6 * (urand() - 0.5);
                double q = 60 + 25 * c + 30 * cos(0.4 * x) * sin(0.3 * y) + 6 * (urand() - 0.5);
                EVS_IMG_U8(dst, x, y, c) = (uint8_t)lrint(d);
                EVS_IMG_U8(src, x, y, c) = (uint8_t)lrint(q);
            }
        }
    for (int y = 0; y < bh; y++)
        for (int x = 0; x < bw; x++) {
            size_t i = (size_t)y * bw + x;
            EVS_IMG_U8(mask, bx + x, by + y, 0) = core[i] ? 255 : 0;
            for (int c = 0; c < 3; c++) {
                sv[3 * i + c] = EVS_IMG_U8(src, bx + x, by + y, c);
                val[3 * i + c] = core[i] ? 0 : EVS_IMG_U8(dst, bx + x, by + y, c) - sv[3 * i + c];
            }
        }
    for (int y = 0; y < h; y++)
        memcpy(EVS_IMG_ROW(cv, y), EVS_IMG_ROW(dst, y), (size_t)w * 3);
    int rc = evs_image_seamless(cv, src, mask);
    if (rc == EVS_ERR_UNSUPPORTED) {
        printf("no OpenCV module: seamlessClone comparison skipped\n");
    } else {
        EVS_CHECK(rc == 0);
        EvsMembrane *mb = NULL;
        EVS_CHECK(evs__membrane_new(&mb) == 0 &&
                  evs__membrane_solve(mb, val, bw, bh, 3, core) == 0);
        /* the result over the box: ours, and the clone's */
        EvsImage *ours = NULL;
        if (evs_image_alloc(&ours, w, h, EVS_PIX_RGB24) < 0)
            abort();
        for (int y = 0; y < h; y++)
            memcpy(EVS_IMG_ROW(ours, y), EVS_IMG_ROW(dst, y), (size_t)w * 3);
        for (int y = 0; y < bh; y++)
            for (int x = 0; x < bw; x++)
                for (int c = 0; c < 3 && core[y * bw + x]; c++) {
                    size_t i = (size_t)y * bw + x;
                    EVS_IMG_U8(ours, bx + x, by + y, c) =
                        (uint8_t)fmin(255, fmax(0, lrint(sv[3 * i + c] + val[3 * i + c])));
                }
        double sum = 0, step = 0, seam_ours = 0, seam_cv = 0, seam_cut = 0;
        int n = 0, ne = 0;
        for (int y = 1; y < bh - 1; y++)
            for (int x = 1; x < bw - 1; x++) {
                size_t i = (size_t)y * bw + x;
                if (!core[i])
                    continue;
                for (int c = 0; c < 3; c++, n++)
                    sum += fabs((double)EVS_IMG_U8(ours, bx + x, by + y, c) -
                                EVS_IMG_U8(cv, bx + x, by + y, c));
                step += fabs((double)EVS_IMG_U8(dst, bx + x, by + y, 1) -
                             EVS_IMG_U8(src, bx + x, by + y, 1));
                /* the seam: the step from each edge pixel to the frame
                 * outside it, less the patch's own step there */
                const int nb[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
                for (int k = 0; k < 4; k++) {
                    int ox = x + nb[k][0], oy = y + nb[k][1];
                    if (core[oy * bw + ox])
                        continue;
                    for (int c = 0; c < 3; c++) {
                        double g = (double)EVS_IMG_U8(src, bx + x, by + y, c) -
                                   EVS_IMG_U8(src, bx + ox, by + oy, c);
                        double o = EVS_IMG_U8(dst, bx + ox, by + oy, c);
                        seam_ours += fabs(EVS_IMG_U8(ours, bx + x, by + y, c) - o - g);
                        seam_cv += fabs(EVS_IMG_U8(cv, bx + x, by + y, c) - o - g);
                        seam_cut += fabs(EVS_IMG_U8(src, bx + x, by + y, c) - o - g);
                        ne++;
                    }
                }
            }
        printf("against seamlessClone: mean |diff| %.2f 8-bit levels inside (dst - src %.1f); "
               "seam step: ours %.2f, seamlessClone %.2f, a plain cut %.2f\n",
               sum / n, step / (n / 3), seam_ours / ne, seam_cv / ne, seam_cut / ne);
        /* OpenCV solves over the whole box with the patch zeroed outside
         * its mask, so it drifts from the textbook solution by a smooth
         * offset: close, not equal */
        EVS_CHECK(sum / n < 0.2 * step / (n / 3));
        /* and the seam is at least as clean as the clone's, far below a cut */
        EVS_CHECK(seam_ours <= seam_cv * 1.05);
        EVS_CHECK(seam_ours < 0.2 * seam_cut);
        evs_image_free(&ours);
        evs__membrane_free(&mb);
    }
    evs_image_free(&dst), evs_image_free(&src), evs_image_free(&cv), evs_image_free(&mask);
    free(core), free(val), free(sv);
}

int main(void)
{
    test_against_opencv();
    test_membrane(70, 48, 3);
    test_membrane(33, 97, 1);
    test_membrane(120, 90, 3);
    test_membrane(7, 6, 2);
    return EVS_CHECK_DONE();
}
