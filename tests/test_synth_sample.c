/* Real-pixel rendering: the motion-compensated morph of two real samples
 * that differ by a known shift lands on the image shifted part way (where
 * a cross-dissolve shows both edges), and the pixel-space appearance
 * correction leaves the samples of a one-recording model unchanged (and
 * changes those of another recording). */
#include "check.h"
#include "evs_media.h"
#include "evs_synth.h"
#include "morph.h" /* private to src/synth; on evs_synth's include path */
#include "test_synth_fixture.h"

/* A W x H RGBF crop of @p f with top-left (x0, y0). */
static EvsImage *crop(const EvsImage *f, int x0, int y0, int W, int H)
{
    EvsImage *c = NULL;
    if (evs_image_alloc(&c, W, H, EVS_PIX_RGBF) < 0)
        return NULL;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            for (int ch = 0; ch < 3; ch++)
                EVS_IMG_F(c, x, y, ch) = EVS_IMG_U8(f, x0 + x, y0 + y, ch) / 255.0f;
    return c;
}

/* RMS difference over the interior (a border of @p m pixels left out). */
static double rms(const EvsImage *a, const EvsImage *b, int m)
{
    double s = 0;
    long n = 0;
    for (int y = m; y < a->height - m; y++)
        for (int x = m; x < a->width - m; x++)
            for (int ch = 0; ch < 3; ch++) {
                double d = EVS_IMG_F(a, x, y, ch) - EVS_IMG_F(b, x, y, ch);
                s += d * d, n++;
            }
    return sqrt(s / n);
}

/* a copy of frame 40 of a bundled GRID s1 clip: the mouth open, teeth
 * showing */
static EvsImage *open_mouth_frame(void)
{
    const char *clip = evs_test_src("tests/data/grid_s1/video/bbaf2n.mpg");
    EvsVideoReader *rd = NULL;
    EvsImage *f = NULL, *copy = NULL;
    double pts;
    if (evs_video_open(&rd, clip, 0) < 0)
        EVS_SKIP("%s: %s", clip, evs_error_message());
    for (int k = 0; k <= 40; k++)
        EVS_CHECK(evs_video_read(rd, &f, &pts, EVS_PIX_RGB24) == 1);
    EVS_CHECK(evs_image_copy(&copy, f) == 0);
    evs_video_free(&rd);
    return copy;
}

static void check_morph(void)
{
    EvsImage *f = open_mouth_frame();
    /* the mouth of a GRID s1 frame, 96 x 64 around (180, 205) */
    const int W = 96, H = 64, X = 132, Y = 170;
    struct {
        int dx, dy;
        float t;
    } cases[] = {{4, 2, 0.5f}, {8, 4, 0.25f}, {-6, 4, 0.5f}}; /* t d whole pixels */
    EvsMorph *mo = NULL;
    EVS_CHECK(evs_morph_new(&mo, W, H) == 0);
    for (size_t i = 0; mo && i < sizeof(cases) / sizeof(cases[0]); i++) {
        int dx = cases[i].dx, dy = cases[i].dy;
        float t = cases[i].t;
        /* b is a moved by (dx, dy): b(x) = a(x - d); at t, a moved by t d */
        EvsImage *a = crop(f, X, Y, W, H), *b = crop(f, X - dx, Y - dy, W, H);
        EvsImage *want = crop(f, X - (int)lrintf(t * dx), Y - (int)lrintf(t * dy), W, H);
        EvsImage *got = NULL, *mix = NULL;
        EVS_CHECK(evs_image_alloc(&got, W, H, EVS_PIX_RGBF) == 0);
        EVS_CHECK(evs_image_alloc(&mix, W, H, EVS_PIX_RGBF) == 0);
        EVS_CHECK_MSG(evs_morph(mo, got, a, b, t, 2 * (int64_t)i, 2 * (int64_t)i + 1) == 0, "%s",
                      evs_error_message());
        for (int y = 0; y < H; y++)
            for (int x = 0; x < 3 * W; x++)
                ((float *)EVS_IMG_ROW(mix, y))[x] =
                    (1 - t) * ((float *)EVS_IMG_ROW(a, y))[x] + t * ((float *)EVS_IMG_ROW(b, y))[x];
        int border = 10;
        double em = rms(got, want, border), ed = rms(mix, want, border), e0 = rms(a, want, border);
        fprintf(stderr,
                "shift (%d, %d) at t %.2f: RMS to the shifted image: morph %.4f, cross-dissolve "
                "%.4f, no motion %.4f\n",
                dx, dy, t, em, ed, e0);
        /* the morph lands on the moved image: within a few levels, and far
         * nearer than the dissolve of the two */
        EVS_CHECK(em < 0.015);
        EVS_CHECK(em < 0.4 * ed);
        /* the same pair again comes from the kept flows, identically */
        EvsImage *again = NULL;
        EVS_CHECK(evs_image_alloc(&again, W, H, EVS_PIX_RGBF) == 0);
        EVS_CHECK(evs_morph(mo, again, a, b, t, 2 * (int64_t)i, 2 * (int64_t)i + 1) == 0);
        EVS_CHECK(rms(again, got, 0) == 0);
        /* t = 0 and 1 are the samples themselves */
        EVS_CHECK(evs_morph(mo, again, a, b, 0, -1, -1) == 0 && rms(again, a, 0) == 0);
        EVS_CHECK(evs_morph(mo, again, a, b, 1, -1, -1) == 0 && rms(again, b, 0) == 0);
        evs_image_free(&a), evs_image_free(&b), evs_image_free(&want);
        evs_image_free(&got), evs_image_free(&mix), evs_image_free(&again);
    }
    evs_morph_free(&mo);
    evs_image_free(&f);
}

/* evs_morph_moved from kept flows equals the morph made afresh (no keys):
 * the moves that feed the flow are skipped on a hit, and a sample of blend
 * weight 0 is not warped, neither of which may change a pixel. */
static void check_morph_kept(void)
{
    EvsImage *f = open_mouth_frame();
    const int W = 96, H = 64, X = 132, Y = 170;
    const double Aa[6] = {1, 0, 0.4, 0, 1, -0.3}, Ab[6] = {1, 0, -0.7, 0, 1, 0.6};
    EvsImage *a = crop(f, X, Y, W, H), *b = crop(f, X - 3, Y - 2, W, H);
    EvsImage *kept = NULL, *fresh = NULL;
    EvsMorph *mo = NULL, *m2 = NULL;
    EVS_CHECK(evs_morph_new(&mo, W, H) == 0 && evs_morph_new(&m2, W, H) == 0);
    EVS_CHECK(evs_image_alloc(&kept, W, H, EVS_PIX_RGBF) == 0 &&
              evs_image_alloc(&fresh, W, H, EVS_PIX_RGBF) == 0);
    /* 0.2 and 0.9: one sample alone; 0.48: both mixed */
    const float ts[] = {0.2f, 0.48f, 0.9f, 0.48f};
    for (int i = 0; mo && m2 && i < 4; i++) {
        EVS_CHECK(evs_morph_moved(mo, kept, a, b, Aa, Ab, ts[i], 7, 8) == 0);
        EVS_CHECK(evs_morph_moved(m2, fresh, a, b, Aa, Ab, ts[i], -1, -1) == 0);
        EVS_CHECK_MSG(rms(kept, fresh, 0) == 0, "t %.2f: kept flows differ by %g", ts[i],
                      rms(kept, fresh, 0));
        /* and the maps matter: the unmoved pair morphs elsewhere */
        EVS_CHECK(evs_morph_moved(m2, fresh, a, b, NULL, NULL, ts[i], -1, -1) == 0);
        EVS_CHECK(rms(kept, fresh, 2) > 1e-3);
    }
    evs_morph_free(&mo), evs_morph_free(&m2);
    evs_image_free(&a), evs_image_free(&b), evs_image_free(&kept), evs_image_free(&fresh);
    evs_image_free(&f);
}

/* The registration step: a real mouth crop and its copy moved by a known
 * sub-pixel shift (bicubic) are aligned by evs_image_align on a mask
 * within 0.05 px, and moving the copy back by the map found
 * (evs_morph_move) brings it nearer the crop. */
static void check_register(void)
{
    EvsImage *f = open_mouth_frame();
    const int W = 96, H = 64, X = 132, Y = 170;
    const double shifts[][2] = {{0.6, -0.4}, {-1.3, 0.7}, {0.25, 1.8}};
    EvsImage *a = crop(f, X, Y, W, H), *b = NULL, *back = NULL, *ga = NULL, *gb = NULL, *mk = NULL;
    EvsMorph *mo = NULL;
    EVS_CHECK(a && evs_morph_new(&mo, W, H) == 0);
    EVS_CHECK(evs_image_alloc(&b, W, H, EVS_PIX_RGBF) == 0 &&
              evs_image_alloc(&back, W, H, EVS_PIX_RGBF) == 0 &&
              evs_image_alloc(&ga, W, H, EVS_PIX_GRAYF) == 0 &&
              evs_image_alloc(&gb, W, H, EVS_PIX_GRAYF) == 0 &&
              evs_image_alloc(&mk, W, H, EVS_PIX_GRAY8) == 0);
    /* an elliptic core, as a region's is */
    for (int y = 0; mk && y < H; y++)
        for (int x = 0; x < W; x++) {
            double u = (x - W / 2.0) / (0.42 * W), v = (y - H / 2.0) / (0.42 * H);
            EVS_IMG_U8(mk, x, y, 0) = u * u + v * v <= 1 ? 255 : 0;
        }
    for (size_t i = 0; mo && b && back && ga && gb && mk && i < sizeof(shifts) / sizeof(shifts[0]);
         i++) {
        double dx = shifts[i][0], dy = shifts[i][1];
        /* b(x) = a(x - d) */
        const double S[6] = {1, 0, -dx, 0, 1, -dy};
        EVS_CHECK(evs_morph_move(mo, b, a, S) == 0);
        EVS_CHECK(evs_image_to_gray(ga, a) == 0 && evs_image_to_gray(gb, b) == 0);
        /* a(x) ~ b(A x): A is the translation by +d; a shift alone (what
         * the sample renderer fits) and the full affine map */
        for (int affine = 0; affine < 2; affine++) {
            double A[6] = {1, 0, 0, 0, 1, 0};
            int rc = evs_image_align(A, ga, gb, mk, affine, 30);
            EVS_CHECK_MSG(rc == 0, "align: %d %s", rc, evs_error_message());
            EVS_CHECK(evs_morph_move(mo, back, b, A) == 0);
            double e = rms(back, a, 12), e0 = rms(b, a, 12);
            fprintf(stderr,
                    "shift (%.2f, %.2f), %s: found (%.3f, %.3f) (linear part %.4f %.4f %.4f "
                    "%.4f); RMS to the crop moved back %.4f, unmoved %.4f\n",
                    dx, dy, affine ? "affine" : "shift", A[2], A[5], A[0], A[1], A[3], A[4], e, e0);
            EVS_CHECK(fabs(A[2] - dx) < 0.05 && fabs(A[5] - dy) < 0.05);
            EVS_CHECK(fabs(A[0] - 1) < 0.01 && fabs(A[4] - 1) < 0.01 && fabs(A[1]) < 0.01 &&
                      fabs(A[3]) < 0.01);
            /* moved back it is nearer the crop than unmoved (not equal: two
             * bicubic resamplings soften the noise) */
            EVS_CHECK(e < 0.5 * e0);
        }
    }
    evs_morph_free(&mo);
    evs_image_free(&a), evs_image_free(&b), evs_image_free(&back);
    evs_image_free(&ga), evs_image_free(&gb), evs_image_free(&mk);
    evs_image_free(&f);
}

/* Largest |rendered - stored sample| over the regions and frames that show
 * one real frame (t = 0) of recording @p clip (-1: any); *count of them. */
static double correction_change(int nclips, int clip, int *count)
{
    EvsModel *m = fixture_model(nclips, 60, 6, -1);
    EvsSynth *s = NULL;
    EvsSynthPlan *p = NULL;
    EvsLabels *l = fx_sentence_of(m, 0, 0.05, 0.1);
    EvsImage *rgb = NULL;
    float *tex = malloc(sizeof(float) * 3 * m->width * m->height);
    double worst = 0;
    *count = 0;
    EVS_CHECK(evs_synth_new(&s, m, NULL) == 0);
    EVS_CHECK(s && l && evs_synth_plan_new(s, &p, l, 0.5, 25, 0) == 0);
    EVS_CHECK(evs_image_alloc(&rgb, m->width, m->height, EVS_PIX_RGB24) == 0);
    /* with another recording asked for, every region of every frame shows
     * one real frame of it (the plan's points may be set freely) */
    for (int f = 0; p && clip >= 0 && f < p->nframes; f++)
        for (int r = 0; r < m->nregions; r++) {
            int k = clip * 60 + f % 60;
            p->traj[r][f] = (EvsTrajPoint){k, k, 0};
        }
    for (int f = 0; p && f < p->nframes; f++)
        for (int r = 0; r < m->nregions; r++) {
            const EvsTrajPoint *t = &p->traj[r][f];
            if (t->t != 0 || (clip >= 0 && m->frames[t->a].clip != clip))
                continue;
            const EvsRegion *R = &m->regions[r];
            EVS_CHECK(evs_synth_render_region(s, tex, p, f, r) == 0);
            EVS_CHECK(evs_samples_read(m->samples, rgb, t->a) == 0);
            for (int k = 0; k < R->npix; k++)
                for (int c = 0; c < 3; c++) {
                    float want = EVS_IMG_U8(rgb, R->pix[k] % m->width, R->pix[k] / m->width, c) *
                                 (1.0f / 255.0f);
                    worst = fmax(worst, fabs(tex[3 * k + c] - want));
                }
            (*count)++;
        }
    free(tex);
    evs_image_free(&rgb);
    evs_labels_free(&l);
    evs_synth_plan_free(&p);
    evs_synth_free(&s);
    evs_model_free(&m);
    return worst;
}

int main(void)
{
    check_morph();
    check_morph_kept();
    check_register();
    int n1, n2;
    double one = correction_change(1, -1, &n1);
    /* two recordings: the plan shows the first one's appearance, so frames
     * of the second get the correction */
    double other = correction_change(2, 1, &n2);
    fprintf(stderr,
            "appearance correction: one recording %d region frames, max change %.3g; another "
            "recording's frames %d, max change %.3g\n",
            n1, one, n2, other);
    EVS_CHECK(n1 > 0 && one == 0);
    EVS_CHECK(n2 > 0 && other > 1e-3);
    return EVS_CHECK_DONE();
}
