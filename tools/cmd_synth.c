/* `evs synth`: a personal model plus time-labelled phones (and emphasis
 * alpha) to a talking-head video, paper II-C..E. */
#include "evs_cli.h"
#include "evs_media.h"
#include "evs_app.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* `evs synth strip`: the same moments of several videos side by side (rows
 * = videos, columns = moments), e.g. one synthesis at three alphas. */
static int run_strip(int argc, char **argv)
{
    const char *out = NULL, *crop_s = NULL;
    int cols = 8;
    EvsOption opts[] = {
        {"output", 'o', EVS_OPT_STRING, &out, "STRIP.png", "image to write", 0, 0, 0},
        {"columns", 'n', EVS_OPT_INT, &cols, "N", "moments per video (default 8)", 1, 64, 0},
        {"crop", 0, EVS_OPT_STRING, &crop_s, "X,Y,W,H", "part of each frame to show", 0, 0, 0},
        {NULL, 0, 0, NULL, NULL, NULL, 0, 0, 0},
    };
    const EvsCommandSpec spec = {
        "synth strip", "VIDEO...", "side-by-side PNG of the same moments of several videos",
        opts,          1,          16};
    const char **pos = NULL;
    int npos = 0, rc, cx = 0, cy = 0, cw = 0, ch = 0;
    EvsImage *strip = NULL;
    EvsVideoReader *r = NULL;
    if ((rc = evs_cli_parse(&spec, argc, argv, &pos, &npos)) != 0)
        goto end;
    if (!out) {
        rc = evs_fail(EVS_ERR_USAGE, "synth", "strip: give -o STRIP.png");
        goto end;
    }
    if (crop_s && (sscanf(crop_s, "%d,%d,%d,%d", &cx, &cy, &cw, &ch) != 4 || cw <= 0 || ch <= 0 ||
                   cx < 0 || cy < 0)) {
        rc = evs_fail(EVS_ERR_USAGE, "synth", "strip: --crop wants X,Y,W,H, got '%s'", crop_s);
        goto end;
    }
    const int gap = 2;
    for (int v = 0; v < npos; v++) {
        EvsMediaInfo info;
        if ((rc = evs_media_probe(&info, pos[v])) < 0)
            goto end;
        if (!info.has_video || info.nframes <= 0) {
            rc = evs_fail(EVS_ERR_FORMAT, "synth", "%s: no video frames", pos[v]);
            goto end;
        }
        /* The cells are sized once, from the first video (or --crop). */
        if (!crop_s && v == 0)
            cw = info.width, ch = info.height;
        if (!crop_s && (info.width != cw || info.height != ch)) {
            rc = evs_fail(EVS_ERR_FORMAT, "synth",
                          "%s: frames are %dx%d, the first video's %dx%d (give --crop)", pos[v],
                          info.width, info.height, cw, ch);
            goto end;
        }
        /* written so that no sum can overflow */
        if (cx > info.width - cw || cy > info.height - ch) {
            rc = evs_fail(EVS_ERR_RANGE, "synth", "%s: crop %d,%d,%d,%d outside %dx%d", pos[v], cx,
                          cy, cw, ch, info.width, info.height);
            goto end;
        }
        if (!strip) {
            if ((rc = evs_image_alloc(&strip, cols * cw + (cols - 1) * gap,
                                      npos * ch + (npos - 1) * gap, EVS_PIX_RGB24)) < 0)
                goto end;
            memset(strip->data, 255, strip->stride * strip->height);
        }
        if ((rc = evs_video_open(&r, pos[v], 0)) < 0)
            goto end;
        EvsImage *f = NULL;
        double pts;
        int col = 0;
        for (int64_t k = 0; col < cols && (rc = evs_video_read(r, &f, &pts, EVS_PIX_RGB24)) > 0;
             k++) {
            /* evenly spaced moments, skipping the first and last tenth (silence) */
            int64_t want = (int64_t)(info.nframes * (0.1 + 0.8 * (col + 0.5) / cols));
            if (k != want)
                continue;
            if (f->width - cw < cx || f->height - ch < cy) {
                rc = evs_fail(EVS_ERR_FORMAT, "synth",
                              "%s: frame %lld is %dx%d, smaller than stated", pos[v], (long long)k,
                              f->width, f->height);
                goto end;
            }
            for (int y = 0; y < ch; y++)
                memcpy(EVS_IMG_ROW(strip, v * (ch + gap) + y) + (size_t)col * (cw + gap) * 3,
                       EVS_IMG_ROW(f, cy + y) + (size_t)cx * 3, (size_t)cw * 3);
            col++;
        }
        if (rc < 0)
            goto end;
        evs_video_free(&r);
    }
    if ((rc = evs_image_write(out, strip)) < 0)
        goto end;
    evs_info("synth strip: %d videos x %d moments -> %s\n", npos, cols, out);
end:
    evs_video_free(&r);
    evs_image_free(&strip);
    free(pos);
    return rc;
}

static int run(int argc, char **argv)
{
    if (argc >= 2 && !strcmp(argv[1], "strip"))
        return run_strip(argc - 1, argv + 1);
    EvsSynthOpts o;
    evs_app_synth_opts_default(&o);
    /* the values the library takes for "unset" (0), spelled out for --help */
    o.crf = EVS_CRF_DEFAULT;
    o.params.ctx_min = EVS_SYNTH_CTX_MIN;
    const char *audio_dir = NULL, *speech = "auto";
    int batch = 0;
    EvsSynthParams *sp = &o.params;
    EvsOption opts[] = {
        {"output", 'o', EVS_OPT_STRING, &o.output, "OUT.mp4", "H.264/AAC video to write", 0, 0, 0},
        {"alpha", 'a', EVS_OPT_DOUBLE, &o.alpha, "A",
         "emphasis: 0 hypo-articulated (paper's rule), 1 hyper-articulated", 0, 1, 0},
        {"audio", 0, EVS_OPT_STRING, &o.audio, "FILE", "speech to mux (any FFmpeg-readable file)",
         0, 0, 0},
        {"batch", 0, EVS_OPT_FLAG, &batch, NULL,
         "many LABELS files in one run (the model is loaded once): each to -o DIR/<name>.mp4", 0, 0,
         0},
        {"audio-dir", 0, EVS_OPT_STRING, &audio_dir, "DIR",
         "with --batch: the speech of each LABELS file, DIR/<name>.* (wav, mpg, ...)", 0, 0, 0},
        {"onto", 0, EVS_OPT_STRING, &o.onto, "VIDEO",
         "re-animate the mouth of a real video of the same person", 0, 0, 0},
        {"text", 0, EVS_OPT_STRING, &o.text, "TEXT",
         "no LABELS: transcript of the speech (else it is recognised)", 0, 0, 0},
        {"phonetic", 0, EVS_OPT_FLAG, &o.phonetic, NULL,
         "no LABELS: recognise phones (any language) instead of English words", 0, 0, 0},
        {"speech-labels", 0, EVS_OPT_STRING, &speech, "M",
         "no LABELS: auto (the speaker model if the model has one, else recognition), recognition, "
         "speaker or refined",
         0, 0, 0},
        {"fps", 0, EVS_OPT_DOUBLE, &o.fps, "F", "output frame rate (default: the model's)", 1, 240,
         0},
        {"frames", 0, EVS_OPT_STRING, &o.frames_dir, "DIR", "also (or only) write PNG frames", 0, 0,
         0},
        {"beta", 0, EVS_OPT_DOUBLE, &sp->beta, "B", "geodesic edge exponent of eq. 4 (default 2)",
         0.5, 8, 0},
        {"knn", 0, EVS_OPT_INT, &sp->knn, "K",
         "neighbours per frame in the geodesic graph (0: complete graph; default auto)", 0, 100000,
         0},
        {"crf", 0, EVS_OPT_INT, &o.crf, "Q", "x264 quality, lower is better", 1, 51, 0},
        {"no-selection", 0, EVS_OPT_FLAG, &sp->no_selection, NULL,
         "ablation: one fixed unit per viseme (VWS baseline)", 0, 0, 0},
        {"linear", 0, EVS_OPT_FLAG, &sp->linear, NULL,
         "ablation: straight-line instead of geodesic interpolation", 0, 0, 0},
        {"no-blend", 0, EVS_OPT_FLAG, &sp->no_blend, NULL,
         "ablation: binary region masks (PWB baseline)", 0, 0, 0},
        {"raw-appearance", 0, EVS_OPT_FLAG, &sp->raw_appearance, NULL,
         "ablation: keep each recording's own lighting (no per-recording normalisation)", 0, 0, 0},
        {"context-min", 0, EVS_OPT_INT, &sp->ctx_min, "N",
         "units a phone-context candidate pool needs before it is used", 1, 100000, 0},
        {"no-context", 0, EVS_OPT_FLAG, &sp->no_context, NULL,
         "ablation: every unit of the viseme class is a candidate (no phone-context pools)", 0, 0,
         0},
        {"pose-weight", 0, EVS_OPT_DOUBLE, &sp->pose_weight, "W",
         "weight of the head-pose term of unit selection: 5 degrees off the target pose costs W "
         "times a typical join (default 0.5)",
         0.001, 1000, 0},
        {"typical", 0, EVS_OPT_DOUBLE, &sp->typical, "F",
         "unit selection ranks the fraction F of each phone context's units nearest its mean "
         "mouth (default 0.5; 1: all)",
         0.01, 1, 0},
        {"no-typical", 0, EVS_OPT_FLAG, &sp->no_typical, NULL,
         "ablation: rank every unit of the phone context, as the paper", 0, 0, 0},
        {"no-pose", 0, EVS_OPT_FLAG, &sp->no_pose, NULL,
         "ablation: select units without regard to head pose", 0, 0, 0},
        {"still", 0, EVS_OPT_FLAG, &sp->still, NULL,
         "one still frame with the face pasted (no real head motion from the model's carrier)", 0,
         0, 0},
        {"feather-paste", 0, EVS_OPT_FLAG, &sp->feather_paste, NULL,
         "ablation: paste the mouth with its feathered mask only (no gradient-domain blending)", 0,
         0, 0},
        {"eigen-render", 0, EVS_OPT_FLAG, &sp->eigen_render, NULL,
         "ablation: draw the face from the eigenspaces, t = U c + m (the paper's rendering), not "
         "from the model's real samples",
         0, 0, 0},
        {"no-unit-table", 0, EVS_OPT_FLAG, &sp->no_table, NULL,
         "Dijkstra per query instead of the cached unit-pair distance table (same output; for "
         "benchmarks)",
         0, 0, 0},
        {NULL, 0, 0, NULL, NULL, NULL, 0, 0, 0},
    };
    const EvsCommandSpec spec = {"synth",
                                 "MODEL [LABELS] (or --batch MODEL LABELS...)",
                                 "synthesise a talking-head video from a model and phone labels "
                                 "(`evs synth strip --help`: compare videos side by side)",
                                 opts,
                                 1,
                                 100000};
    const char **pos = NULL;
    int npos = 0, rc;
    if ((rc = evs_cli_parse(&spec, argc, argv, &pos, &npos)) != 0)
        goto end;
    if (!batch && npos > 2) {
        rc = evs_fail(EVS_ERR_USAGE, "synth",
                      "%d label files given: one per run, or --batch with -o DIR", npos - 1);
        goto end;
    }
    if (!batch && audio_dir) {
        rc = evs_fail(EVS_ERR_USAGE, "synth", "--audio-dir needs --batch (one sentence: --audio)");
        goto end;
    }
    if (batch && (o.audio || o.frames_dir)) {
        rc = evs_fail(EVS_ERR_USAGE, "synth", "--batch takes --audio-dir, not %s",
                      o.audio ? "--audio" : "--frames");
        goto end;
    }
    if (!o.output && !o.frames_dir) {
        rc = evs_fail(EVS_ERR_USAGE, "synth", "give -o OUT.mp4 and/or --frames DIR");
        goto end;
    }
    if (npos < 2 && (batch || (!o.audio && !o.onto))) {
        rc = evs_fail(EVS_ERR_USAGE, "synth",
                      "give LABELS, or the speech to take them from (--audio or --onto)");
        goto end;
    }
    if ((rc = evs_app_speech_method_parse(&o.speech, speech)) < 0)
        goto end;
    o.model = pos[0];
    o.labels = npos > 1 ? pos[1] : NULL;
    rc = batch ? evs_app_synth_batch(&o, pos + 1, npos - 1, o.output, audio_dir)
               : evs_app_synth_run(&o);
end:
    free(pos);
    return rc;
}

const EvsCommand evs_cmd_synth = {"synth", "talking-head video from a model and phone labels", run};
