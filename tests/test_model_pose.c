/* The out-of-plane head pose estimate (evs_pose_estimate) on a real GRID
 * face: a mirrored face gives the opposite yaw; generated out-of-plane
 * turns and nods of known angle (the nose rows moved against the eye rows
 * by the parallax EVS_POSE_DEPTH sin(angle), with the cos(angle)
 * foreshortening for a turn) move the estimate in the right direction by
 * about the right amount; a single-frame miss is smoothed away; and on
 * real bundled clips evs build stores a yaw that orders a visibly turned
 * head above a frontal one and follows a head that turns back towards the
 * camera over a sentence. */
#include "check.h"
#include "evs_media.h"
#include "evs_model.h"
#include "evs_vision.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static EvsImage *first_frame(const char *clip)
{
    EvsVideoReader *rd = NULL;
    EvsImage *f = NULL, *out = NULL;
    double pts;
    char path[512];
    snprintf(path, sizeof(path), "%s/%s.mpg", evs_test_src("tests/data/grid_s1/video"), clip);
    /* the first frames of an MPEG stream may be grey: take frame 5 */
    if (evs_video_open(&rd, path, 0) == 0)
        for (int i = 0; i < 6 && evs_video_read(rd, &f, &pts, EVS_PIX_RGB24) > 0; i++)
            if (i == 5 && evs_image_convert_new(&out, f, EVS_PIX_RGBF) < 0)
                out = NULL;
    evs_video_free(&rd);
    return out;
}

/* @p src seen after a head turn of @p yaw or a nod of @p pitch degrees:
 * rows of the nose (below 0.50 of the box) are @p depth in front of those
 * of the eyes (above 0.46), with a linear ramp between; a turn moves each
 * row by its depth times sin(yaw) and compresses the face about the box's
 * centre column by cos(yaw); a nod moves the nose rows down by depth
 * times sin(pitch). */
static void turn(EvsImage *dst, const EvsImage *src, const float box[4], double depth, double yaw,
                 double pitch)
{
    int W = src->width, H = src->height;
    double cx = box[0] + 0.5 * (box[2] - 1), sy = sin(yaw * M_PI / 180), cy = cos(yaw * M_PI / 180),
           sp = sin(pitch * M_PI / 180);
    for (int y = 0; y < H; y++) {
        double v = (y - box[1]) / box[3];
        double z = v <= 0.46 ? 0 : v >= 0.50 ? depth : depth * (v - 0.46) / 0.04;
        for (int x = 0; x < W; x++) {
            double xs = cx + (x - z * sy - cx) / cy, ys = y - z * sp;
            xs = xs < 0 ? 0 : xs > W - 1 ? W - 1 : xs;
            ys = ys < 0 ? 0 : ys > H - 1 ? H - 1 : ys;
            int x0 = (int)xs, y0 = (int)ys, x1 = x0 + 1 < W ? x0 + 1 : x0,
                y1 = y0 + 1 < H ? y0 + 1 : y0;
            double fx = xs - x0, fy = ys - y0;
            for (int c = 0; c < 3; c++)
                EVS_IMG_F(dst, x, y, c) = (float)((1 - fy) * ((1 - fx) * EVS_IMG_F(src, x0, y0, c) +
                                                              fx * EVS_IMG_F(src, x1, y0, c)) +
                                                  fy * ((1 - fx) * EVS_IMG_F(src, x0, y1, c) +
                                                        fx * EVS_IMG_F(src, x1, y1, c)));
        }
    }
}

static double clip_yaw(const EvsModel *m, int first, int last)
{
    double s = 0;
    int n = 0;
    for (int k = 0; k < m->nframes; k++)
        if (m->frames[k].index >= first && m->frames[k].index <= last)
            s += m->frames[k].yaw, n++;
    return n ? s / n : NAN;
}

static EvsModel *build(const char *clip)
{
    char path[512];
    snprintf(path, sizeof(path), "%s/%s.mpg", evs_test_src("tests/data/grid_s1/video"), clip);
    const char *videos[1] = {path};
    EvsBuildOpts o;
    evs_build_opts_default(&o);
    o.self_label = 0;
    EvsModel *m = NULL;
    int rc = evs_model_build_new(&m, videos, 1, &o);
    EVS_CHECK_MSG(rc == 0, "build %s: %s", clip, evs_error_message());
    return rc == 0 ? m : NULL;
}

int main(void)
{
    EvsImage *face = first_frame("bbaf2n"), *w = NULL, *mir = NULL;
    EVS_CHECK(face != NULL);
    if (!face)
        return EVS_CHECK_DONE();
    EvsRect r;
    EVS_CHECK(evs_face_detect(&r, face) == 0);
    const float box[4] = {(float)r.x, (float)r.y, (float)r.w, (float)r.h};
    double depth = EVS_POSE_DEPTH * box[2];
    float y0, p0;
    EVS_CHECK(evs_pose_estimate(&y0, &p0, face, box, face) == 0);
    fprintf(stderr, "bbaf2n frame 5: yaw %+.2f, pitch against itself %+.3f (box %.0f px)\n", y0, p0,
            box[2]);
    EVS_CHECK_MSG(fabsf(p0) < 0.05f, "pitch of a face against itself: %g", p0);

    /* a mirrored face (about the box's centre column) turns the other way */
    EVS_CHECK(evs_image_alloc(&mir, face->width, face->height, EVS_PIX_RGBF) == 0);
    double cx = box[0] + 0.5 * (box[2] - 1);
    for (int y = 0; y < face->height; y++)
        for (int x = 0; x < face->width; x++) {
            int xs = (int)lround(2 * cx - x);
            xs = xs < 0 ? 0 : xs >= face->width ? face->width - 1 : xs;
            for (int c = 0; c < 3; c++)
                EVS_IMG_F(mir, x, y, c) = EVS_IMG_F(face, xs, y, c);
        }
    float ym, pm;
    EVS_CHECK(evs_pose_estimate(&ym, &pm, mir, box, NULL) == 0);
    fprintf(stderr, "mirrored: yaw %+.2f\n", ym);
    EVS_CHECK_MSG(fabsf(ym + y0) < 0.5f, "mirrored yaw %+.2f, want %+.2f", ym, -y0);
    EVS_CHECK_MSG(pm == 0, "no reference, no pitch");

    /* known out-of-plane turns and nods */
    EVS_CHECK(evs_image_alloc(&w, face->width, face->height, EVS_PIX_RGBF) == 0);
    double prev = -INFINITY;
    for (int a = -20; a <= 20; a += 5) {
        float yy, pp;
        turn(w, face, box, depth, a, 0);
        EVS_CHECK(evs_pose_estimate(&yy, &pp, w, box, face) == 0);
        fprintf(stderr, "turn %+3d deg: yaw %+6.2f (change %+6.2f), pitch %+5.2f\n", a, yy, yy - y0,
                pp);
        EVS_CHECK_MSG(fabs(yy - y0 - a) <= 1.5 + 0.1 * abs(a), "turn %+d: yaw changed by %+.2f", a,
                      yy - y0);
        EVS_CHECK_MSG(yy > prev, "turn %+d: yaw not increasing (%.2f after %.2f)", a, yy, prev);
        EVS_CHECK_MSG(fabsf(pp) < 1.5f, "turn %+d: pitch %+.2f", a, pp);
        prev = yy;
    }
    prev = -INFINITY;
    for (int a = -15; a <= 15; a += 5) {
        float yy, pp;
        turn(w, face, box, depth, 0, a);
        EVS_CHECK(evs_pose_estimate(&yy, &pp, w, box, face) == 0);
        fprintf(stderr, "nod %+3d deg: pitch %+6.2f, yaw change %+5.2f\n", a, pp, yy - y0);
        EVS_CHECK_MSG(fabs(pp - a) <= 1.5 + 0.1 * abs(a), "nod %+d: pitch %+.2f", a, pp);
        EVS_CHECK_MSG(pp > prev, "nod %+d: pitch not increasing", a);
        EVS_CHECK_MSG(fabs(yy - y0) < 1.5, "nod %+d: yaw moved by %+.2f", a, yy - y0);
        prev = pp;
    }
    /* bad input */
    float yy, pp;
    const float tiny[4] = {0, 0, 4, 4};
    EVS_CHECK(evs_pose_estimate(&yy, &pp, face, tiny, NULL) == EVS_ERR_INVAL);
    EvsImage *small = NULL;
    EVS_CHECK(evs_image_alloc(&small, 8, 8, EVS_PIX_RGBF) == 0);
    EVS_CHECK(evs_pose_estimate(&yy, &pp, face, box, small) == EVS_ERR_INVAL);
    evs_error_clear();
    evs_image_free(&small);
    evs_image_free(&w);
    evs_image_free(&mir);
    evs_image_free(&face);

    /* smoothing: a single-frame miss goes, a steady turn and the edges of
     * a video (and of a gap of lost frames) stay */
    {
        EvsFrame fr[8] = {{0}};
        const float yin[8] = {10, 11, 1, 13, 14, 15, 30, 31};
        const int idx[8] = {0, 1, 2, 3, 4, 5, 9, 10};
        for (int k = 0; k < 8; k++)
            fr[k].clip = 0, fr[k].index = idx[k], fr[k].yaw = yin[k], fr[k].pitch = -yin[k];
        EvsModel mm = {.nframes = 8, .frames = fr};
        evs_model_pose_smooth(&mm);
        const float want[8] = {10, 10, 11, 13, 14, 15, 30, 31};
        for (int k = 0; k < 8; k++)
            EVS_CHECK_MSG(fr[k].yaw == want[k] && fr[k].pitch == -want[k],
                          "frame %d: yaw %g pitch %g, want %g", k, fr[k].yaw, fr[k].pitch, want[k]);
    }

    /* real clips, built as evs build does: in lwir4p the speaker's head is
     * turned, nose to image right (seen in its frames), in swbczn he faces
     * the camera; in bgwo2n he turns back towards it over the sentence */
    EvsModel *turned = build("lwir4p"), *frontal = build("swbczn"), *back = build("bgwo2n");
    if (turned && frontal && back) {
        double yt = clip_yaw(turned, 0, 74), yf = clip_yaw(frontal, 0, 74);
        double b0 = clip_yaw(back, 0, 14), b1 = clip_yaw(back, 60, 74);
        fprintf(stderr,
                "mean yaw: lwir4p %+.1f, swbczn %+.1f; bgwo2n frames 0-14 %+.1f, 60-74 %+.1f\n", yt,
                yf, b0, b1);
        EVS_CHECK_MSG(yt > yf + 5, "turned %+.1f, frontal %+.1f", yt, yf);
        EVS_CHECK_MSG(b0 > b1 + 3, "bgwo2n: %+.1f then %+.1f", b0, b1);
        EvsPoseStats st;
        EVS_CHECK(evs_model_pose_stats(back, &st) == 0);
        EVS_CHECK(st.yaw_lo < st.yaw_hi && st.yaw_hi - st.yaw_lo > 3);
    }
    evs_model_free(&turned);
    evs_model_free(&frontal);
    evs_model_free(&back);
    return EVS_CHECK_DONE();
}
