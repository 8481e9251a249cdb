/* `evs synth` and `evs say MODEL` as one call (paper Fig. 1, visual
 * synthesis block, end to end): labels (aligned to the speech when they are
 * words), the synth engine's plan frame by frame, and output to H.264/AAC
 * video, PNG frames or a re-animated real video (--onto).
 */
#include "evs_app.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ahead.h"
#include "evs_media.h"
#include "evs_track.h"

void evs_app_synth_opts_default(EvsSynthOpts *o)
{
    memset(o, 0, sizeof(*o));
    o->alpha = EVS_SYNTH_ALPHA_DEFAULT;
    evs_synth_params_default(&o->params);
}

/* Canonical warp for a face detected in a frame of --onto: the model's
 * canonical box onto the detected box. */
static EvsWarp warp_from_box(const EvsModel *m, const EvsRect *det)
{
    double s = det->w / m->face_box[2];
    return (EvsWarp){s, 0, det->x - s * m->face_box[0], det->y - s * m->face_box[1]};
}

/* Tracker on the first frame of --onto, placed on the detected face. */
static int onto_tracker_start(const EvsModel *m, const EvsImage *vf, const char *path,
                              EvsTracker **tr, EvsWarp *w0)
{
    EvsTrackerOpts to;
    EvsRect det;
    int rc;
    evs_tracker_opts_default(&to);
    if ((rc = evs_face_detect(&det, vf)) < 0) {
        if (rc == EVS_ERR_NOFACE) {
            evs_error_clear();
            rc = evs_fail(EVS_ERR_NOFACE, "synth", "%s: no face found in the first frame", path);
        }
        return rc;
    }
    EvsFaceGeom geom = {.canon_w = m->width,
                        .canon_h = m->height,
                        .box = {m->face_box[0], m->face_box[1], m->face_box[2], m->face_box[3]}};
    *w0 = warp_from_box(m, &det);
    if ((rc = evs_tracker_new(tr, &to)) < 0 || (rc = evs_tracker_init(*tr, vf, w0, &geom)) < 0)
        return rc;
    return 0;
}

/* Frames of --onto measured for its appearance (2 s at 25 fps). */
#define ONTO_APPEARANCE_FRAMES 50

/* What the plan needs of the video being dubbed: the appearance (every
 * region's mean coefficients over its first tracked frames, so the new
 * mouth carries the video's own lighting rather than that of the corpus
 * recordings) and the head pose of every frame (so the units selected
 * look the way the head they are pasted into is turned). */
static int onto_measure(const EvsModel *m, EvsSynth *s, EvsSynthPlan *plan, const char *path)
{
    EvsVideoReader *vr = NULL;
    EvsTracker *tr = NULL;
    EvsImage *canon = NULL, *vf = NULL, *ref = NULL;
    double **acc = calloc((size_t)m->nregions, sizeof(double *)), pts;
    float *c = NULL, *pose = NULL, last[2] = {0, 0};
    int rc, used = 0, maxk = 0, nf = plan->nframes, npose = 0;
    for (int r = 0; r < m->nregions; r++)
        maxk = m->regions[r].rank > maxk ? m->regions[r].rank : maxk;
    if (!acc || !(c = malloc(sizeof(float) * (size_t)(maxk + 1))) ||
        !(pose = malloc(sizeof(float) * 2 * (size_t)(nf + 1)))) {
        rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        goto end;
    }
    for (int r = 0; r < m->nregions; r++)
        if (!(acc[r] = calloc((size_t)m->regions[r].rank + 1, sizeof(double)))) {
            rc = evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            goto end;
        }
    if ((rc = evs_video_open(&vr, path, 0)) < 0 ||
        (rc = evs_image_alloc(&canon, m->width, m->height, EVS_PIX_RGBF)) < 0)
        goto end;
    /* the model's pitch is relative to its first kept frame */
    if (m->samples && m->nframes > 0 &&
        ((rc = evs_image_alloc(&ref, m->width, m->height, EVS_PIX_RGB24)) < 0 ||
         (rc = evs_samples_read(m->samples, ref, 0)) < 0))
        goto end;
    for (int f = 0; f < nf; f++) {
        EvsTrackResult res;
        EvsWarp w0;
        if ((rc = evs_video_read(vr, &vf, &pts, EVS_PIX_RGB24)) <= 0)
            break;
        if (f == 0 && (rc = onto_tracker_start(m, vf, path, &tr, &w0)) < 0)
            goto end;
        if ((rc = evs_tracker_step(tr, &res, vf)) < 0)
            goto end;
        /* a lost frame keeps the last pose, as its paste keeps the last warp */
        if (!res.lost) {
            if ((rc = evs_warp_image(canon, vf, &res.warp)) < 0 ||
                (rc = evs_pose_estimate(&last[0], &last[1], canon, m->face_box, ref)) < 0)
                goto end;
        }
        pose[2 * f] = last[0], pose[2 * f + 1] = last[1], npose = f + 1;
        if (res.lost || f >= ONTO_APPEARANCE_FRAMES)
            continue;
        for (int r = 0; r < m->nregions; r++) {
            if ((rc = evs_model_project_image(m, c, r, canon)) < 0)
                goto end;
            for (int k = 0; k < m->regions[r].rank; k++)
                acc[r][k] += c[k];
        }
        used++;
    }
    if (rc < 0)
        goto end;
    rc = 0;
    for (int r = 0; r < m->nregions && used; r++) {
        for (int k = 0; k < m->regions[r].rank; k++)
            c[k] = (float)(acc[r][k] / used);
        if ((rc = evs_synth_plan_set_appearance(s, plan, r, c)) < 0)
            goto end;
    }
    if (npose > 0 && (rc = evs_synth_plan_set_target_pose(s, plan, pose, npose)) < 0)
        goto end;
    evs_verbose("synth: appearance of %s from %d tracked frames, head pose of %d\n", path, used,
                npose);
end:
    for (int r = 0; acc && r < m->nregions; r++)
        free(acc[r]);
    free(acc);
    free(c);
    free(pose);
    evs_image_free(&canon);
    evs_image_free(&ref);
    evs_tracker_free(&tr);
    evs_video_free(&vr);
    return rc;
}

static int check_opts(const EvsSynthOpts *o)
{
    if (!(o->alpha >= 0 && o->alpha <= 1))
        return evs_fail(EVS_ERR_RANGE, "synth", "alpha %g is outside [0, 1]", o->alpha);
    if (!o->output && !o->frames_dir)
        return evs_fail(EVS_ERR_USAGE, "synth", "no output: give -o OUT.mp4 or --frames DIR");
    if (!o->labels && !o->phones && !o->audio && !o->onto)
        return evs_fail(EVS_ERR_USAGE, "synth",
                        "no labels, and no speech (--audio, --onto) to "
                        "take them from");
    return 0;
}

/* One sentence with a loaded model and its synthesiser. */
static int run_one(const EvsSynthOpts *o, const EvsModel *m, EvsSynth *s, double *seconds)
{
    int rc = 0;
    EvsLabels *lab = NULL, *aligned = NULL, *shapes = NULL;
    EvsSynthPlan *plan = NULL;
    EvsImage *canon = NULL;
    EvsVideoWriter *w = NULL;
    EvsVideoReader *vr = NULL;
    EvsTracker *tr = NULL;
    EvsProgress *bar = NULL;
    EvsRenderAhead *ahead = NULL;
    float *pcm = NULL;
    int64_t npcm = 0;
    int pcm_rate = 44100;
    EvsOutDir *fd = NULL; /* --frames: written whole, moved into place at the end */
    const EvsLabels *phones = o->phones;

    if ((rc = check_opts(o)) < 0)
        return rc;
    double t_start = evs_seconds(), t_plan;
    if (o->labels) {
        if ((rc = evs_labels_load(&lab, o->labels, NULL)) < 0)
            goto end;
        phones = lab;
    } else if (!phones) {
        /* no labels: the speech itself says what the mouth does */
        EvsSpeechLabelOpts so = {.text = o->text,
                                 .phonetic = o->phonetic,
                                 .method = o->speech,
                                 .avis = m->avis,
                                 .navis = m->navis};
        /* decoded once at the muxing rate: all of it for the labels, then
         * as much as the video lasts for the sound */
        const char *src = o->audio ? o->audio : o->onto;
        float *pcm16 = NULL;
        int64_t n16 = 0;
        if ((rc = evs_audio_load(&pcm, &npcm, src, pcm_rate, 1)) < 0 ||
            (rc = evs_audio_resample_new(&pcm16, &n16, pcm, npcm, pcm_rate, EVS_ALIGN_RATE)) < 0)
            goto end;
        rc = evs_app_speech_labels_pcm_new(&lab, pcm16, n16, src, &so);
        free(pcm16);
        if (rc < 0)
            goto end;
        phones = lab;
    }
    /* Rhubarb mouth cues: each shape as a phone of the model's set */
    if (!strcasecmp(phones->phoneset, "rhubarb")) {
        if ((rc = evs_labels_from_cues_new(&shapes, phones, m->phoneset)) < 0)
            goto end;
        phones = shapes;
    }
    /* the plan checks its labels again; checked here too so that bad
     * labels fail before any speech or video is read or aligned */
    if ((rc = evs_synth_labels_check(phones)) < 0)
        goto end;
    /* word-level labels without speech are refused by the plan */
    const char *speech_file = o->audio ? o->audio : o->onto;
    if (phones->level == EVS_LEVEL_WORD && speech_file) {
        EvsAlignReport rep;
        if ((rc = evs_align_new(&aligned, &rep, speech_file, phones, NULL)) < 0)
            goto end;
        evs_verbose("synth: aligned %d words to %d phones\n", rep.nwords, rep.nphones);
        phones = aligned;
    }

    double fps = o->fps > 0 ? o->fps : (m->fps > 0 ? m->fps : EVS_FPS_FALLBACK);
    int nframes = 0;
    const EvsMediaInfo *vinfo = NULL;
    EvsMediaInfo onto_info;
    if (o->onto) {
        if ((rc = evs_video_open(&vr, o->onto, 0)) < 0)
            goto end;
        /* the reader's info may leave the frame count open; the probe counts */
        if ((rc = evs_media_probe(&onto_info, o->onto)) < 0)
            goto end;
        vinfo = &onto_info;
        if (!vinfo->has_video || vinfo->nframes <= 0) {
            rc = evs_fail(EVS_ERR_FORMAT, "synth", "%s: no video frames", o->onto);
            goto end;
        }
        fps = vinfo->fps > 0 ? vinfo->fps : fps;
        nframes = (int)vinfo->nframes;
    }

    /* speech: a file, or PCM in memory (evs say), or the --onto sound;
     * decoded only as far as the video will last */
    double lab_end = phones->n > 0 ? phones->v[phones->n - 1].end : 0;
    double span = o->onto ? nframes / fps : lab_end;
    int audio_cut = 0;
    if (pcm) {
        /* as evs_audio_load_span keeps it: one second past the span */
        int64_t keep = (int64_t)(span * pcm_rate) + pcm_rate;
        if (span > 0 && npcm > keep)
            npcm = keep, audio_cut = 1;
    } else if (o->audio) {
        if ((rc = evs_audio_load_span(&pcm, &npcm, &audio_cut, o->audio, pcm_rate, 1, span)) < 0)
            goto end;
    } else if (o->pcm && o->pcm_samples > 0) {
        pcm_rate = o->pcm_rate > 0 ? o->pcm_rate : 22050;
    } else if (o->onto && vinfo->has_audio) {
        if ((rc = evs_audio_load_span(&pcm, &npcm, &audio_cut, o->onto, pcm_rate, 1, span)) < 0)
            goto end;
    }
    const float *speech = pcm ? pcm : o->pcm;
    int64_t nspeech = pcm ? npcm : o->pcm_samples;

    t_plan = evs_seconds();
    evs_verbose("synth: labels and audio %.3f s\n", t_plan - t_start);
    /* planned frame by frame as rendering goes (evs_synth_plan_advance) */
    if ((rc = evs_synth_plan_stream_new(s, &plan, phones, o->alpha, fps, nframes)) < 0)
        goto end;
    t_plan = evs_seconds() - t_plan;
    nframes = plan->nframes;
    if (o->onto && (rc = onto_measure(m, s, plan, o->onto)) < 0)
        goto end;
    if (o->onto && lab_end > nframes / fps + 1.0 / fps)
        evs_warn("synth", "the labels last %.3f s and %s %.3f s; the labels after its end are cut",
                 lab_end, o->onto, nframes / fps);
    if (audio_cut)
        evs_warn("synth", "the audio lasts more than %.3f s and the video %.3f s; the audio is cut",
                 (double)nspeech / pcm_rate, nframes / fps);
    else if (speech && fabs((double)nspeech / pcm_rate - nframes / fps) > 1.0 / fps)
        evs_warn("synth", "the audio lasts %.3f s and the video %.3f s; the audio is %s",
                 (double)nspeech / pcm_rate, nframes / fps,
                 (double)nspeech / pcm_rate > nframes / fps ? "cut" : "padded with silence");

    int ow = o->onto ? vinfo->width : m->src_width, oh = o->onto ? vinfo->height : m->src_height;
    if ((rc = evs_image_alloc(&canon, m->width, m->height, EVS_PIX_RGBF)) < 0)
        goto end;
    if (o->output) {
        int num, den;
        if ((rc = evs_fps_rational(fps, &num, &den)) < 0)
            goto end;
        EvsWriterOpts wo = {.width = ow,
                            .height = oh,
                            .fps_num = num,
                            .fps_den = den,
                            .crf = o->crf > 0 ? o->crf : EVS_CRF_DEFAULT,
                            .audio_rate = speech ? pcm_rate : 0,
                            .audio_channels = 1};
        if ((rc = evs_video_writer_new(&w, o->output, &wo)) < 0)
            goto end;
        if (speech) {
            int64_t keep = (int64_t)llround(nframes / fps * pcm_rate);
            if ((rc = evs_video_writer_add_audio(w, speech, nspeech < keep ? nspeech : keep)) < 0)
                goto end;
        }
    }
    if (o->frames_dir && (rc = evs_outdir_new(&fd, o->frames_dir, "synth")) < 0)
        goto end;

    EvsWarp last = {0};
    int lost = 0;
    /* without --onto, frames are rendered on a second thread while this
     * one encodes them */
    if (!o->onto && (rc = evs__ahead_new(&ahead, s, m, plan)) < 0)
        goto end;
    bar = evs_progress_new("synth", nframes);
    for (int f = 0; f < nframes; f++) {
        const EvsImage *out = NULL;
        if (ahead) {
            if ((rc = evs__ahead_get(ahead, f, &out)) < 0)
                goto end;
        } else if ((rc = evs_synth_plan_advance(s, plan, f)) < 0 ||
                   (rc = evs_synth_render(s, canon, plan, f)) < 0) {
            goto end;
        }
        if (o->onto) {
            double pts;
            EvsImage *vf = NULL;
            if ((rc = evs_video_read(vr, &vf, &pts, EVS_PIX_RGB24)) < 0)
                goto end;
            if (rc == 0) {
                rc = evs_fail(EVS_ERR_TRUNCATED, "synth", "%s: ended at frame %d of %d", o->onto, f,
                              nframes);
                goto end;
            }
            if (f == 0 && (rc = onto_tracker_start(m, vf, o->onto, &tr, &last)) < 0)
                goto end;
            EvsTrackResult res;
            if ((rc = evs_tracker_step(tr, &res, vf)) < 0)
                goto end;
            if (res.lost)
                lost++;
            else
                last = res.warp;
            if ((rc = evs_renderer_onto(evs_synth_renderer(s), vf, canon, &last)) < 0)
                goto end;
            out = vf; /* owned by the reader */
        }
        if (w && ahead) {
            /* without --onto a frame differs from its carrier frame (or the
             * still frame) only where the mouth (the face) goes */
            int key, fx, fy, fw, fh;
            evs__ahead_changed(ahead, f, &key, &fx, &fy, &fw, &fh);
            rc = key >= 0 ? evs_video_writer_add_frame_over(w, out, key, fx, fy, fw, fh)
                 : f > 0  ? evs_video_writer_add_frame_changed(w, out, fx, fy, fw, fh)
                          : evs_video_writer_add_frame(w, out);
            if (rc < 0)
                goto end;
        } else if (w && (rc = evs_video_writer_add_frame(w, out)) < 0) {
            goto end;
        }
        if (o->frames_dir) {
            char path[8192];
            snprintf(path, sizeof(path), "%s/frame%05d.png", evs_outdir_path(fd), f);
            if ((rc = evs_image_write(path, out)) < 0)
                goto end;
        }
        if (ahead)
            evs__ahead_release(ahead, f);
        evs_progress_update(bar, f + 1);
    }
    evs_progress_free(&bar);
    if (lost)
        evs_warn("synth", "%s: face tracking lost in %d of %d frames (kept the last good pose)",
                 o->onto, lost, nframes);
    if (w && (rc = evs_video_writer_finish(&w)) < 0)
        goto end;
    if (o->frames_dir && (rc = evs_outdir_commit(&fd)) < 0)
        goto end;
    evs_verbose("synth: plan set-up %.3f s (units are chosen while rendering); sentence %.3f s\n",
                t_plan, evs_seconds() - t_start);
    if (seconds)
        *seconds = nframes / fps;
    evs_info("synth: %d frames at %g fps (%.3f s), %d phones, alpha %g%s%s\n", nframes, fps,
             nframes / fps, plan->nphones, o->alpha, o->output ? " -> " : "",
             o->output ? o->output : "");
end:
    evs__ahead_free(&ahead);
    evs_progress_free(&bar);
    evs_video_writer_free(&w);
    evs_outdir_abort(&fd);
    evs_image_free(&canon);
    evs_tracker_free(&tr);
    evs_video_free(&vr);
    evs_synth_plan_free(&plan);
    evs_labels_free(&aligned);
    evs_labels_free(&shapes);
    evs_labels_free(&lab);
    free(pcm);
    return rc;
}

/* model and synthesiser, timed for -v */
static int load_synth(const EvsSynthOpts *o, EvsModel **m, EvsSynth **s)
{
    double t0 = evs_seconds(), t1;
    int rc = evs_model_load(m, o->model);
    t1 = evs_seconds();
    if (rc >= 0 && (rc = evs_synth_new(s, *m, &o->params)) >= 0)
        evs_verbose("synth: model load %.3f s, set-up %.3f s\n", t1 - t0, evs_seconds() - t1);
    return rc;
}

int evs_app_synth_run(const EvsSynthOpts *o)
{
    EvsModel *m = NULL;
    EvsSynth *s = NULL;
    int rc = check_opts(o);
    if (rc >= 0 && (rc = load_synth(o, &m, &s)) >= 0)
        rc = run_one(o, m, s, NULL);
    evs_synth_free(&s);
    evs_model_free(&m);
    return rc;
}

int evs_app_synth_batch(const EvsSynthOpts *o, const char *const *labels, int n, const char *outdir,
                        const char *audio_dir)
{
    EvsModel *m = NULL;
    EvsSynth *s = NULL;
    struct stat st;
    int rc = 0, done = 0, made = 0;
    if (n <= 0)
        return evs_fail(EVS_ERR_USAGE, "synth", "batch: no label files");
    if (!outdir || !*outdir)
        return evs_fail(EVS_ERR_USAGE, "synth", "batch: give -o DIR");
    /* Outputs are named by base name: two label files of one name would
     * write one video over the other. */
    for (int i = 0; i < n; i++)
        for (int j = 0; j < i; j++) {
            char bi[1024], bj[1024];
            evs_path_base(bi, sizeof(bi), labels[i]);
            evs_path_base(bj, sizeof(bj), labels[j]);
            if (!strcmp(bi, bj))
                return evs_fail(EVS_ERR_USAGE, "synth",
                                "batch: %s and %s would both be %s/%s.mp4 (rename one)", labels[j],
                                labels[i], outdir, bi);
        }
    if (audio_dir && (stat(audio_dir, &st) != 0 || !S_ISDIR(st.st_mode)))
        return evs_fail(EVS_ERR_USAGE, "synth", "batch: --audio-dir '%s' is not a folder",
                        audio_dir);
    if (stat(outdir, &st) != 0) {
        if (mkdir(outdir, 0777) != 0)
            return evs_fail(EVS_ERROR(errno), "synth", "batch: cannot make folder %s: %s", outdir,
                            strerror(errno));
        made = 1;
    }
    if (stat(outdir, &st) != 0 || !S_ISDIR(st.st_mode))
        return evs_fail(EVS_ERR_USAGE, "synth", "batch: -o must name a folder, got '%s'", outdir);
    EvsSynthOpts one = *o;
    one.labels = labels[0], one.output = outdir, one.frames_dir = NULL;
    if ((rc = check_opts(&one)) < 0 || (rc = load_synth(o, &m, &s)) < 0)
        goto end;
    double t0 = evs_seconds(), seconds = 0;
    for (int i = 0; i < n; i++) {
        char base[1024], out[4096], audio[4096] = "";
        evs_path_base(base, sizeof(base), labels[i]);
        snprintf(out, sizeof(out), "%s/%s.mp4", outdir, base);
        if (audio_dir) {
            if ((rc = evs_dir_find_base(audio, sizeof(audio), audio_dir, base)) < 0)
                goto end;
            if (!rc) {
                rc = evs_fail(EVS_ERR_NOTFOUND, "synth", "batch: no speech for %s in %s (%s.*)",
                              labels[i], audio_dir, base);
                goto end;
            }
        }
        one = *o;
        one.labels = labels[i], one.phones = NULL, one.output = out, one.frames_dir = NULL;
        one.audio = audio[0] ? audio : NULL;
        one.pcm = NULL, one.pcm_samples = 0;
        double sec = 0;
        if ((rc = run_one(&one, m, s, &sec)) < 0)
            goto end;
        done++;
        seconds += sec;
    }
    evs_info("synth: batch of %d sentences (%.1f s of video) in %.2f s after loading the model\n",
             done, seconds, evs_seconds() - t0);
end:
    if (rc < 0 && done > 0)
        evs_warn("synth", "batch stopped after %d of %d sentences; their videos are complete", done,
                 n);
    /* a failure before the first video (a bad model) leaves no folder */
    if (rc < 0 && !done && made)
        rmdir(outdir);
    evs_synth_free(&s);
    evs_model_free(&m);
    return rc;
}
