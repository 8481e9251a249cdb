/* `evs record`: a guided recording of the designed word corpus (paper
 * III-B): capture (libavdevice), a terminal prompter that shows one word
 * per slot, pre-flight checks, the prompt timeline and optional labels. */
#include "evs_app.h"
#include "evs_cli.h"
#include "evs_corpus.h"
#include "evs_media.h"
#include "evs_phon.h"
#include "evs_vision.h"

#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

static volatile sig_atomic_t interrupted;
static const int stop_signals[3] = {SIGINT, SIGTERM, SIGHUP};
static void on_sigint(int sig)
{
    (void)sig;
    interrupted = 1;
}

/* ------------------------------------------------------------ prompter */

typedef struct Prompter {
    const EvsCorpusWords *w;
    int *queue, nq, cap; /* word of each slot; a redo appends a slot */
    int k;               /* slots started so far */
    double lead, slot, pause;
    int tty_out, tty_in, raw;
    struct termios saved;
    int *done; /* takes per word */
    EvsLabels *timeline;
    double last_draw;
} Prompter;

static double slot_start(const Prompter *p, int k)
{
    return p->lead + k * (p->slot + p->pause);
}

static void key_mode(Prompter *p, int on)
{
    if (!p->tty_in)
        return;
    if (on && !p->raw && tcgetattr(0, &p->saved) == 0) {
        struct termios t = p->saved;
        t.c_lflag &= ~(tcflag_t)(ICANON | ECHO);
        t.c_cc[VMIN] = 0;
        t.c_cc[VTIME] = 0;
        p->raw = tcsetattr(0, TCSANOW, &t) == 0;
    } else if (!on && p->raw) {
        tcsetattr(0, TCSANOW, &p->saved);
        p->raw = 0;
    }
}

/* 'r' redoes the word on screen (or the one just said): it gets the next slot. */
static int poll_keys(Prompter *p)
{
    char c;
    if (!p->raw || p->k == 0)
        return 0;
    while (read(0, &c, 1) == 1) {
        if (c != 'r' && c != 'R')
            continue;
        int rc = EVS_ARRAY_GROW(p->queue, p->cap, p->nq + 1);
        if (rc < 0)
            return rc;
        memmove(p->queue + p->k + 1, p->queue + p->k, (size_t)(p->nq - p->k) * sizeof(int));
        p->queue[p->k] = p->queue[p->k - 1];
        p->nq++;
    }
    return 0;
}

/* The next word in double-height letters (DEC line attributes, which
 * xterm, VTE and most terminals draw), a countdown and the words done. */
static void draw(Prompter *p, double t)
{
    if (!p->tty_out || t - p->last_draw < 0.1)
        return;
    p->last_draw = t;
    int cur = -1;
    for (int k = 0; k < p->nq; k++)
        if (t >= slot_start(p, k) - p->pause && t < slot_start(p, k) + p->slot)
            cur = k;
    FILE *f = stderr;
    fprintf(f, "\033[H\033[2J");
    int ndone = 0;
    for (int i = 0; i < p->w->n; i++)
        ndone += p->done[i] > 0;
    fprintf(f, "evs record: %d of %d words done   ('r' redo the last word, Ctrl-C stop)\n\n", ndone,
            p->w->n);
    if (t < p->lead) {
        fprintf(f, "  pre-flight checks... first word in %.1f s\n", p->lead - t);
    } else if (cur >= 0) {
        const char *word = p->w->word[p->queue[cur]];
        double s = slot_start(p, cur);
        const char *state = t < s ? "get ready" : "SAY IT NOW";
        fprintf(f, "  %s  %.1f s\n\n", state, t < s ? s - t : s + p->slot - t);
        fprintf(f, "\033#3      %s\n\033#4      %s\n\n", word, word);
    } else {
        fprintf(f, "  (pause)\n\n\n\n");
    }
    fprintf(f, "  done:");
    for (int i = 0; i < p->w->n; i++)
        if (p->done[i])
            fprintf(f, " %s", p->w->word[i]);
    fputc('\n', f);
    fflush(f);
}

/* Start the slots whose time has come. @return 1 when all slots are over. */
static int prompt_step(Prompter *p, double t)
{
    while (p->k < p->nq && t >= slot_start(p, p->k)) {
        double s = slot_start(p, p->k);
        int w = p->queue[p->k];
        int rc = evs_labels_add(p->timeline, s, s + p->slot, p->w->word[w], 0);
        if (rc < 0)
            return rc;
        p->done[w]++;
        if (!p->tty_out)
            evs_verbose("record: %.2f s: %s\n", s, p->w->word[w]);
        p->k++;
    }
    draw(p, t);
    return p->k >= p->nq && t >= slot_start(p, p->nq - 1) + p->slot + p->pause;
}

/* ---------------------------------------------------------- pre-flight */

typedef struct Preflight {
    int nframes, ndet, nfaces, nmulti;
    double face_w, face_h, clip_hi, clip_lo, frame_dt_sum, frame_dt_sq, frame_dt_max, last_pts;
    int ndt;
    double audio_sq, audio_peak;
    int64_t audio_n;
    double speech_peak;
    int reported;
} Preflight;

static void preflight_frame(Preflight *pf, const EvsImage *img, double pts, double fps)
{
    if (pf->nframes > 0) {
        double dt = pts - pf->last_pts;
        pf->frame_dt_sum += dt;
        pf->frame_dt_sq += dt * dt;
        pf->frame_dt_max = fmax(pf->frame_dt_max, dt);
        pf->ndt++;
    }
    pf->last_pts = pts;
    /* A face search every ~0.4 s is enough to tell and costs little. */
    int every = (int)fmax(1, lrint(0.4 * fps));
    if (pf->nframes++ % every)
        return;
    EvsRect faces[4];
    int n = evs_face_detect_all(faces, 4, img);
    pf->ndet++;
    if (n <= 0) {
        evs_error_clear();
        return;
    }
    pf->nfaces++;
    pf->nmulti += n > 1;
    pf->face_w += faces[0].w;
    pf->face_h += faces[0].h;
    int x0 = (int)fmax(0, faces[0].x), y0 = (int)fmax(0, faces[0].y);
    int x1 = (int)fmin(img->width, faces[0].x + faces[0].w);
    int y1 = (int)fmin(img->height, faces[0].y + faces[0].h);
    int64_t hi = 0, lo = 0, all = 0;
    for (int y = y0; y < y1; y++)
        for (int x = x0; x < x1; x++) {
            const uint8_t *px = EVS_IMG_ROW(img, y) + 3 * x;
            int l = (299 * px[0] + 587 * px[1] + 114 * px[2]) / 1000;
            hi += l >= 250;
            lo += l <= 5;
            all++;
        }
    if (all) {
        pf->clip_hi = fmax(pf->clip_hi, (double)hi / all);
        pf->clip_lo = fmax(pf->clip_lo, (double)lo / all);
    }
}

static void preflight_audio(Preflight *pf, const float *pcm, int64_t n, int in_lead)
{
    for (int64_t i = 0; i < n; i++) {
        double a = fabs(pcm[i]);
        if (in_lead) {
            pf->audio_sq += a * a;
            pf->audio_peak = fmax(pf->audio_peak, a);
        } else {
            pf->speech_peak = fmax(pf->speech_peak, a);
        }
    }
    if (in_lead)
        pf->audio_n += n;
}

/* Plain-words verdicts. @return the number of problems found. */
static int preflight_report(const Preflight *pf, double fps, int max_pixels, int final)
{
    int bad = 0;
    if (!final) {
        if (!pf->ndet) {
            evs_warn("record", "pre-flight: no video frames arrived during the lead-in");
            return 1;
        }
        if (pf->nfaces * 2 < pf->ndet) {
            evs_warn("record",
                     "pre-flight: no frontal face found (%d of %d checks): sit facing the "
                     "camera, in the middle of the picture, in good light",
                     pf->nfaces, pf->ndet);
            bad++;
        } else {
            double w = pf->face_w / pf->nfaces, h = pf->face_h / pf->nfaces;
            /* The canonical texture covers the box plus margins (evs_vision.h). */
            double cw = w * (1 + 2 * EVS_FACE_MARGIN_X);
            double ch = h * (1 + EVS_FACE_MARGIN_TOP + EVS_FACE_MARGIN_BOTTOM);
            int mp = max_pixels > 0 ? max_pixels : EVS_FACE_MAX_PIXELS;
            if (cw * ch < 0.5 * mp) {
                evs_warn("record",
                         "pre-flight: the face is small (%.0fx%.0f pixels of face for a %d-pixel "
                         "model texture): move closer or use a higher camera resolution",
                         cw, ch, mp);
                bad++;
            } else {
                evs_info("record: pre-flight: frontal face found, %.0fx%.0f pixels: ok\n", w, h);
            }
            if (pf->nmulti * 2 > pf->nfaces) {
                evs_warn("record", "pre-flight: more than one face in view");
                bad++;
            }
            if (pf->clip_hi > 0.02 || pf->clip_lo > 0.02) {
                evs_warn("record",
                         "pre-flight: lighting is clipped (%.0f%% of the face is blown white, "
                         "%.0f%% is black): even out the light or lower the exposure",
                         100 * pf->clip_hi, 100 * pf->clip_lo);
                bad++;
            } else {
                evs_info("record: pre-flight: lighting not clipped: ok\n");
            }
        }
        if (pf->ndt > 2) {
            double m = pf->frame_dt_sum / pf->ndt;
            double sd = sqrt(fmax(0, pf->frame_dt_sq / pf->ndt - m * m));
            if (sd > 0.1 * m || pf->frame_dt_max > 2.5 / fps) {
                evs_warn("record",
                         "pre-flight: the frame rate is not steady (%.1f fps on average, gaps "
                         "up to %.0f ms): close other programs, use more light (cameras slow "
                         "down in the dark)",
                         1 / m, 1e3 * pf->frame_dt_max);
                bad++;
            } else {
                evs_info("record: pre-flight: steady %.2f fps: ok\n", 1 / m);
            }
        }
        double rms = pf->audio_n ? sqrt(pf->audio_sq / pf->audio_n) : 0;
        if (pf->audio_peak < 1e-4) {
            evs_warn("record", "pre-flight: the audio is silent: is the microphone muted?");
            bad++;
        } else if (20 * log10(rms) > -30) {
            evs_warn("record",
                     "pre-flight: the room is loud (%.0f dBFS while nobody speaks): the word "
                     "detection needs quiet pauses",
                     20 * log10(rms));
            bad++;
        } else {
            evs_info("record: pre-flight: room level %.0f dBFS: ok\n", 20 * log10(rms));
        }
        return bad;
    }
    if (pf->speech_peak >= 0.99) {
        evs_warn("record", "audio clipped while speaking: lower the microphone gain");
        bad++;
    } else if (pf->speech_peak > 0 && 20 * log10(pf->speech_peak) < -30) {
        evs_warn("record", "speech is very quiet (peak %.0f dBFS): raise the microphone gain",
                 20 * log10(pf->speech_peak));
        bad++;
    }
    return bad;
}

/* -------------------------------------------------------------- command */

static char *sibling(const char *path, const char *suffix)
{
    size_t n = strlen(path);
    const char *dot = strrchr(path, '.'), *slash = strrchr(path, '/');
    if (dot && (!slash || dot > slash))
        n = (size_t)(dot - path);
    char *s = malloc(n + strlen(suffix) + 1);
    if (s) {
        memcpy(s, path, n);
        strcpy(s + n, suffix);
    }
    return s;
}

static int run(int argc, char **argv)
{
    const char *words = NULL, *out = NULL, *input = NULL, *input_format = NULL;
    const char *audio_input = NULL, *audio_format = NULL, *labels_out = NULL, *timeline_out = NULL;
    const char *method = "auto";
    double pause = 0.6, slot = 1.2, lead = 2.0;
    int crf = EVS_CRF_DEFAULT, strict = 0, max_pixels = 0;
    EvsOption opts[] = {
        {"words", 'w', EVS_OPT_STRING, &words, "WORDS.txt",
         "the designed word list to prompt (`evs corpus design`) (required)", 0, 0, 0},
        {"output", 'o', EVS_OPT_STRING, &out, "corpus.mp4", "video to write (required)", 0, 0, 0},
        {"input", 'i', EVS_OPT_STRING, &input, "DEVICE_OR_URL",
         "camera (/dev/video0), file or lavfi graph (default /dev/video0)", 0, 0, 0},
        {"input-format", 'f', EVS_OPT_STRING, &input_format, "FMT",
         "v4l2, lavfi, ... (default: v4l2 for /dev/video*, else probed)", 0, 0, 0},
        {"audio-input", 0, EVS_OPT_STRING, &audio_input, "DEVICE",
         "microphone (e.g. default, hw:0) when the video input has no audio", 0, 0, 0},
        {"audio-format", 0, EVS_OPT_STRING, &audio_format, "FMT",
         "alsa, pulse, ... (default: pulse for --audio-input)", 0, 0, 0},
        {"pause", 0, EVS_OPT_DOUBLE, &pause, "S", "silence between word slots (default 0.6)", 0.2,
         10, 0},
        {"slot", 0, EVS_OPT_DOUBLE, &slot, "S", "time each word is shown (default 1.2)", 0.3, 10,
         0},
        {"lead", 0, EVS_OPT_DOUBLE, &lead, "S",
         "lead-in before the first word, for the pre-flight checks (default 2)", 0.5, 60, 0},
        {"timeline-out", 0, EVS_OPT_STRING, &timeline_out, "T.tsv",
         "prompt timeline (default: <output>.timeline.tsv)", 0, 0, 0},
        {"labels-out", 0, EVS_OPT_STRING, &labels_out, "corpus.tsv",
         "also label the recording (as `evs label-corpus --timeline`)", 0, 0, 0},
        {"method", 0, EVS_OPT_STRING, &method, "M", "phone split for --labels-out (auto)", 0, 0, 0},
        {"crf", 0, EVS_OPT_INT, &crf, "Q", "x264 quality, lower is better", 1, 18, 0},
        {"max-pixels", 0, EVS_OPT_INT, &max_pixels, "N",
         "model texture size the face is checked against (default 76800)", 0, 4194304, 0},
        {"strict", 0, EVS_OPT_FLAG, &strict, NULL, "stop when a pre-flight check fails", 0, 0, 0},
        {NULL, 0, 0, NULL, NULL, NULL, 0, 0, 0},
    };
    const EvsCommandSpec spec = {
        "record", "", "record the designed word corpus with a terminal prompter", opts, 0, 0};
    int rc, nitems_v = 0, preflight_done = 0, finished = 0;
    int64_t vframes = 0, asamples = 0;
    EvsCorpusWords *w = NULL;
    EvsCapture *cap = NULL;
    EvsVideoWriter *wr = NULL;
    EvsImage *last = NULL;
    char *tl_path = NULL;
    Prompter p = {0};
    Preflight pf = {0};
    struct sigaction sa = {0}, old_sa[3];
    int sig_set = 0;
    double t = 0;
    if ((rc = evs_cli_parse(&spec, argc, argv, NULL, NULL)) != 0)
        goto end;
    if (!words || !out) {
        rc = evs_fail(EVS_ERR_USAGE, "record", "--words and -o are required");
        goto end;
    }
    if (!input)
        input = "/dev/video0";
    if (!input_format && !strncmp(input, "/dev/video", 10))
        input_format = "v4l2";
    if (audio_input && !audio_format)
        audio_format = "pulse";
    if (!(tl_path = timeline_out ? strdup(timeline_out) : sibling(out, ".timeline.tsv"))) {
        rc = evs_fail(EVS_ERR_NOMEM, "record", "out of memory");
        goto end;
    }
    /* Three outputs of one take: none may be another, or the input. */
    const char *outs[3] = {out, tl_path, labels_out}, *ins[2] = {words, input};
    for (int i = 0; i < 3; i++)
        for (int j = 0; outs[i] && j < 5; j++) {
            const char *o2 = j < 3 ? outs[j] : ins[j - 3];
            if (j != i && o2 && evs_path_same(outs[i], o2)) {
                rc = evs_fail(EVS_ERR_USAGE, "record", "%s is both %s and %s", outs[i],
                              i == 0   ? "-o"
                              : i == 1 ? "--timeline-out"
                                       : "--labels-out",
                              j == 0   ? "-o"
                              : j == 1 ? "--timeline-out"
                              : j == 2 ? "--labels-out"
                              : j == 3 ? "--words"
                                       : "--input");
                goto end;
            }
        }
    if ((rc = evs_app_words_load(&w, words)) < 0)
        goto end;
    EvsCaptureOpts co = {.input = input,
                         .format = input_format,
                         .audio_input = audio_input,
                         .audio_format = audio_format,
                         .audio_rate = 48000,
                         .audio_channels = 1};
    if ((rc = evs_capture_open(&cap, &co)) < 0)
        goto end;
    int width, height, rate, channels;
    double fps;
    evs_capture_info(cap, &width, &height, &fps, &rate, &channels);
    EvsWriterOpts wo = {.width = width,
                        .height = height,
                        .crf = crf,
                        .audio_rate = rate,
                        .audio_channels = channels};
    if ((rc = evs_fps_rational(fps, &wo.fps_num, &wo.fps_den)) < 0 ||
        (rc = evs_video_writer_new(&wr, out, &wo)) < 0)
        goto end;
    /* After the writer: the atomic-output handler is installed by then, and
     * ours replaces it so Ctrl-C, a kill or a closed terminal finalise the
     * capture instead of deleting it. */
    sa.sa_handler = on_sigint;
    sigemptyset(&sa.sa_mask);
    interrupted = 0;
    for (int i = 0; i < 3; i++)
        sig_set |= (sigaction(stop_signals[i], &sa, &old_sa[i]) == 0) << i;

    p.w = w;
    p.lead = lead;
    p.slot = slot;
    p.pause = pause;
    p.cap = 2 * w->n + 8;
    p.nq = w->n;
    p.tty_out = isatty(2) && evs_log_level() >= EVS_LOG_NORMAL;
    p.tty_in = isatty(0);
    p.last_draw = -1;
    if (!(p.queue = malloc((size_t)p.cap * sizeof(int))) ||
        !(p.done = calloc((size_t)w->n, sizeof(int)))) {
        rc = evs_fail(EVS_ERR_NOMEM, "record", "out of memory");
        goto end;
    }
    for (int i = 0; i < w->n; i++)
        p.queue[i] = i;
    if ((rc = evs_labels_new(&p.timeline)) < 0)
        goto end;
    p.timeline->level = EVS_LEVEL_WORD;
    snprintf(p.timeline->phoneset, sizeof(p.timeline->phoneset), "words");
    key_mode(&p, 1);
    evs_info("record: %.60s%s: %dx%d at %.2f fps, audio %d Hz; %d words, %.1f s slots, %.1f s "
             "pauses (about %.0f s)\n",
             input, strlen(input) > 60 ? "..." : "", width, height, fps, rate, w->n, slot, pause,
             slot_start(&p, w->n) + 0.5);

    EvsCaptureItem it;
    while (!interrupted && (rc = evs_capture_read(cap, &it)) > 0) {
        if (it.frame) {
            /* Keep frame n at n/fps on the input's clock: repeat a frame for
             * one the device dropped, skip one that came early. */
            int64_t target = (int64_t)llrint(it.pts * fps);
            if (target < vframes)
                continue;
            while (last && vframes < target) {
                if ((rc = evs_video_writer_add_frame(wr, last)) < 0)
                    goto end;
                vframes++;
            }
            if ((rc = evs_video_writer_add_frame(wr, it.frame)) < 0)
                goto end;
            vframes++;
            nitems_v++;
            if (!last && (rc = evs_image_alloc(&last, width, height, EVS_PIX_RGB24)) < 0)
                goto end;
            for (int y = 0; y < height; y++)
                memcpy(EVS_IMG_ROW(last, y), EVS_IMG_ROW(it.frame, y), (size_t)width * 3);
            t = it.pts;
            if (it.pts < lead)
                preflight_frame(&pf, it.frame, it.pts, fps);
        } else {
            int64_t at = (int64_t)llrint(it.pts * rate);
            const float *pcm = it.pcm;
            int64_t n = it.nsamples;
            if (at > asamples + rate / 50) { /* a gap in the device's audio */
                float z[1024] = {0};
                while (asamples < at) {
                    int64_t k = at - asamples < 1024 / channels ? at - asamples : 1024 / channels;
                    if ((rc = evs_video_writer_add_audio(wr, z, k)) < 0)
                        goto end;
                    asamples += k;
                }
            }
            if ((rc = evs_video_writer_add_audio(wr, pcm, n)) < 0)
                goto end;
            asamples += n;
            preflight_audio(&pf, pcm, n * channels, it.pts < lead);
        }
        if (!preflight_done && t >= lead * 0.9) {
            preflight_done = 1;
            int bad = preflight_report(&pf, fps, max_pixels, 0);
            if (bad && strict) {
                rc = evs_fail(EVS_ERR_INVAL, "record",
                              "%d pre-flight check(s) failed (--strict); fix them and start again",
                              bad);
                goto end;
            }
        }
        if ((rc = poll_keys(&p)) < 0)
            goto end;
        if ((rc = prompt_step(&p, t)) < 0)
            goto end;
        if (rc == 1) {
            finished = 1;
            rc = 0;
            break;
        }
    }
    if (rc < 0)
        goto end;
    key_mode(&p, 0);
    preflight_report(&pf, fps, max_pixels, 1);
    if (!vframes) {
        rc = evs_fail(EVS_ERR_FORMAT, "record", "%s: no video frames captured", input);
        goto end;
    }
    /* Whatever happened, what was captured is kept: finish the file first. */
    if ((rc = evs_video_writer_finish(&wr)) < 0)
        goto end;
    if ((rc = evs_labels_save(tl_path, p.timeline, "tsv")) < 0)
        goto end;
    int nshown = 0;
    for (int i = 0; i < w->n; i++)
        nshown += p.done[i] > 0;
    if (interrupted) {
        rc = evs_fail(EVS_ERR_INTERRUPTED, "record",
                      "interrupted after %d of %d words; the %.1f s captured so far are kept in "
                      "%s (timeline %s)",
                      nshown, w->n, vframes / fps, out, tl_path);
        goto end;
    }
    evs_info("record: %s: %.1f s, %lld frames (%d captured), %d of %d words prompted, "
             "%d redone; timeline %s\n",
             out, vframes / fps, (long long)vframes, nitems_v, nshown, w->n, p.nq - w->n, tl_path);
    if (!finished)
        evs_warn("record", "the input ended after %d of %d words", nshown, w->n);
    if (labels_out)
        rc = evs_app_label_corpus(out, w, tl_path, method, labels_out, NULL, 0);
end:
    key_mode(&p, 0);
    for (int i = 0; i < 3; i++)
        if (sig_set & (1 << i))
            sigaction(stop_signals[i], &old_sa[i], NULL);
    if (wr && rc < 0 && vframes > 0) {
        /* A failure mid-capture still keeps what was captured. */
        EvsErrorSaved keep;
        evs_error_save(&keep);
        evs_error_clear();
        if (evs_video_writer_finish(&wr) == 0) {
            evs_labels_save(tl_path, p.timeline, "tsv");
            evs_warn("record", "the %.1f s captured before the error are kept in %s", vframes / fps,
                     out);
        }
        /* The original message, not the clean-up's, is the one main() prints. */
        evs_error_restore(&keep, rc);
    }
    evs_video_writer_free(&wr);
    evs_capture_free(&cap);
    evs_image_free(&last);
    evs_labels_free(&p.timeline);
    free(p.queue);
    free(p.done);
    free(tl_path);
    evs_corpus_words_free(&w);
    return rc;
}

const EvsCommand evs_cmd_record = {
    "record", "record the designed word corpus (prompter, capture, labels)", run};
