/* The run loop renders on a second thread (src/app/ahead.c): its PNG
 * frames must equal, byte for byte, the frames of the same plan rendered
 * serially through the synth engine's API, and an error on that thread
 * reaches the caller. */
#include "check.h"
#include "evs_app.h"
#include "evs_media.h"
#include "test_synth_fixture.h"

#include <unistd.h>

static char dir[256];

/* A path under the test directory; kept until exit (the options hold it). */
static const char *tmp(const char *name)
{
    static char buf[16][600];
    static int i;
    char *b = buf[i++ % 16];
    snprintf(b, sizeof(buf[0]), "%s/%s", dir, name);
    return b;
}

int main(void)
{
    snprintf(dir, sizeof(dir), "/tmp/evs-test-render-XXXXXX");
    if (!mkdtemp(dir))
        EVS_SKIP("no temporary directory");
    evs_log_set_level(EVS_LOG_QUIET);
    EvsModel *m = fixture_model(6, 60, 6, -1);
    /* the carrier's head moves by sub-pixel steps, so that each carrier
     * frame's paste has its own geometry */
    for (int k = 0; k < m->ncarrier; k++) {
        float *w4 = m->frames[m->carrier_frame[k]].warp;
        w4[2] = 0.37f * (k % 5), w4[3] = -0.29f * (k % 3);
    }
    EVS_CHECK(evs_model_save(m, tmp("tiny.evsm")) == 0);
    FILE *f = fopen(tmp("sent.tsv"), "w");
    EVS_CHECK(f != NULL);
    if (f) {
        fputs("0.00\t0.40\tsil\n0.40\t0.50\tB\n0.50\t0.70\tAA\n0.70\t0.80\tT\n0.80\t1.00\tIY\n"
              "1.00\t1.60\tsil\n",
              f);
        fclose(f);
    }

    EvsSynthOpts o;
    evs_app_synth_opts_default(&o);
    o.model = tmp("tiny.evsm");
    o.labels = tmp("sent.tsv");
    o.frames_dir = tmp("frames");
    o.output = tmp("out.mp4");
    o.alpha = 0.5;
    int rc = evs_app_synth_run(&o);
    EVS_CHECK_MSG(rc == 0, "run: %s", evs_error_message());

    EvsModel *mm = NULL;
    EvsLabels *lab = NULL;
    EvsSynth *s = NULL;
    EvsSynthPlan *plan = NULL;
    EvsImage *canon = NULL, *frame = NULL, *png = NULL;
    EVS_CHECK(evs_model_load(&mm, tmp("tiny.evsm")) == 0);
    EVS_CHECK(evs_labels_load(&lab, tmp("sent.tsv"), NULL) == 0);
    EVS_CHECK(mm && lab && evs_synth_new(&s, mm, &o.params) == 0);
    EVS_CHECK(s && evs_synth_plan_new(s, &plan, lab, o.alpha, mm->fps > 0 ? mm->fps : 25, 0) == 0);
    int nframes = plan ? plan->nframes : 0, same = 0, checked = 0, fresh = 0, carried = 0;
    EvsImage *ref = NULL;
    EVS_CHECK(evs_image_alloc(&ref, mm->src_width, mm->src_height, EVS_PIX_RGB24) == 0);
    const char *frames = tmp("frames");
    EVS_CHECK(nframes == 40);
    if (plan && evs_image_alloc(&canon, mm->width, mm->height, EVS_PIX_RGBF) == 0 &&
        evs_image_alloc(&frame, mm->src_width, mm->src_height, EVS_PIX_RGB24) == 0)
        for (int k = 0; k < nframes; k++) {
            char p[700];
            snprintf(p, sizeof(p), "%s/frame%05d.png", frames, k);
            if (evs_synth_render(s, canon, plan, k) < 0 ||
                evs_synth_frame(s, frame, plan, k, canon, 0) < 0 ||
                evs_image_load(&png, p, EVS_PIX_RGB24) < 0)
                break;
            checked++;
            int eq = png->width == frame->width && png->height == frame->height;
            for (int y = 0; eq && y < frame->height; y++)
                eq = !memcmp(EVS_IMG_ROW(png, y), EVS_IMG_ROW(frame, y), (size_t)frame->width * 3);
            same += eq;
            evs_image_free(&png);
            /* the carrier paste keeps each carrier frame's paste geometry:
             * the paste through its warp made afresh gives the same frame */
            int c;
            if (evs_synth_frame_source(s, plan, k, &c) < 0 || c < 0 ||
                evs_samples_read(mm->carrier, ref, c) < 0)
                continue;
            const float *w4 = mm->frames[mm->carrier_frame[c]].warp;
            EvsWarp w = {w4[0], w4[1], w4[2], w4[3]};
            if (evs_renderer_onto(evs_synth_renderer(s), ref, canon, &w) < 0)
                continue;
            carried++;
            eq = 1;
            for (int y = 0; eq && y < frame->height; y++)
                eq = !memcmp(EVS_IMG_ROW(ref, y), EVS_IMG_ROW(frame, y), (size_t)frame->width * 3);
            fresh += eq;
        }
    EVS_CHECK_MSG(checked == nframes && same == nframes, "%d of %d frames equal (%d read)", same,
                  nframes, checked);
    EVS_CHECK_MSG(carried == nframes && fresh == nframes,
                  "%d of %d carrier frames equal to a fresh paste (%d made)", fresh, nframes,
                  carried);
    evs_image_free(&ref);

    /* a model without a source frame fails in the render thread: the
     * message reaches the caller, and no output is left behind */
    free(m->source_frame);
    m->source_frame = NULL;
    /* (and no carrier, whose moving frames would stand in for it) */
    evs_samples_free(&m->carrier);
    free(m->carrier_frame);
    m->carrier_frame = NULL;
    m->ncarrier = 0;
    EVS_CHECK(evs_model_save(m, tmp("noframe.evsm")) == 0);
    o.model = tmp("noframe.evsm");
    o.frames_dir = NULL;
    o.output = tmp("bad.mp4");
    evs_error_clear();
    rc = evs_app_synth_run(&o);
    const char *msg = evs_error_message();
    EVS_CHECK(rc < 0);
    EVS_CHECK_MSG(msg && strstr(msg, "synth: the model has no source frame"), "message: %s",
                  msg ? msg : "(none)");
    EVS_CHECK(access(tmp("bad.mp4"), F_OK) != 0);

    evs_image_free(&canon);
    evs_image_free(&frame);
    evs_synth_plan_free(&plan);
    evs_synth_free(&s);
    evs_labels_free(&lab);
    evs_model_free(&mm);
    evs_model_free(&m);
    char cmd[700];
    snprintf(cmd, sizeof(cmd), "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return EVS_CHECK_DONE();
}
