/* `evs align`: word timings (or a transcript) plus the recording -> phone
 * timings, for building a corpus (Sec. III) from a user's own video. */
#include "evs_cli.h"
#include "evs_media.h"
#include "evs_model.h"
#include "evs_phon.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>

typedef struct Totals {
    int files, failed, words, phones, shortp, fallback;
    double audio_s, dev_max, dec_dev_sum, dec_dev_max;
    int dec_n;
    EvsAlignMethod method;
} Totals;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void print_report(const char *name, const EvsAlignReport *r, FILE *out)
{
    fprintf(out,
            "%s: method %s, %d words, %d phones, word boundaries %s (max deviation %.3f s), "
            "%d phones shorter than 40 ms (%.1f%%)",
            name, evs_align_method_name(r->method_used), r->nwords, r->nphones,
            r->max_boundary_dev == 0 ? "preserved" : "MOVED", r->max_boundary_dev, r->nshort,
            r->nphones ? 100.0 * r->nshort / r->nphones : 0.0);
    if (r->method_used == EVS_ALIGN_SPHINX)
        fprintf(out, ", decoder vs given boundaries mean %.3f s max %.3f s, %d words by durations",
                r->decoder_dev_mean, r->decoder_dev_max, r->nfallback);
    fputc('\n', out);
}

/* Word labels for one recording: a label file, or a transcript spanning it. */
static int load_words(const char *path, const char *text, const char *tier, double dur,
                      EvsLabels **out)
{
    int rc;
    *out = NULL;
    if (text) {
        if ((rc = evs_labels_new(out)) < 0)
            return rc;
        (*out)->level = EVS_LEVEL_WORD;
        snprintf((*out)->source, sizeof((*out)->source), "--text");
        return evs_labels_add(*out, 0, dur, text, 0);
    }
    EvsLabelReadOpts ro = {.tier = tier ? tier : "words"};
    return evs_labels_load(out, path, &ro);
}

static int transcript_file(const char *path, char **text)
{
    size_t n;
    int rc = evs_file_load(text, &n, path, "align");
    if (rc < 0 || (rc = evs_transcript_check(*text, n, path)) < 0)
        return rc;
    for (char *c = *text; *c; c++)
        if (*c == '\n' || *c == '\r' || *c == '\t')
            *c = ' ';
    return 0;
}

static int align_one(EvsAligner *al, const char *media, const char *words_path, const char *text,
                     const char *tier, const char *out, const char *format, Totals *tot, int print)
{
    float *pcm = NULL;
    int64_t n = 0;
    EvsLabels *words = NULL, *ph = NULL;
    EvsAlignReport rep;
    int rc;
    if ((rc = evs_audio_load(&pcm, &n, media, EVS_ALIGN_RATE, 1)) < 0)
        goto end;
    if ((rc = load_words(words_path, text, tier, n / (double)EVS_ALIGN_RATE, &words)) < 0)
        goto end;
    if ((rc = evs_aligner_run_pcm_new(al, &ph, &rep, pcm, n, media, words)) < 0)
        goto end;
    if ((rc = evs_labels_save(out, ph, format)) < 0)
        goto end;
    if (print)
        print_report(out, &rep, stdout);
    else if (evs_log_level() >= EVS_LOG_VERBOSE)
        print_report(out, &rep, stderr);
    tot->audio_s += n / (double)EVS_ALIGN_RATE;
    tot->words += rep.nwords;
    tot->phones += rep.nphones;
    tot->shortp += rep.nshort;
    tot->fallback += rep.nfallback;
    tot->dev_max = fmax(tot->dev_max, rep.max_boundary_dev);
    tot->dec_dev_sum += rep.decoder_dev_mean;
    tot->dec_dev_max = fmax(tot->dec_dev_max, rep.decoder_dev_max);
    tot->dec_n++;
    tot->method = rep.method_used;
end:
    free(pcm);
    evs_labels_free(&words);
    evs_labels_free(&ph);
    return rc;
}

static const char *base_name(const char *path, char *buf, size_t size)
{
    const char *s = strrchr(path, '/');
    snprintf(buf, size, "%s", s ? s + 1 : path);
    char *dot = strrchr(buf, '.');
    if (dot && dot != buf)
        *dot = 0;
    return buf;
}

/* The label file in @p dir whose name without extension is @p base. */
static int find_words(const char *dir, const char *base, char *buf, size_t size)
{
    DIR *d = opendir(dir);
    int found = 0;
    if (!d)
        return evs_fail(EVS_ERROR(errno), "align", "%s: %s", dir, strerror(errno));
    size_t bl = strlen(base);
    for (struct dirent *e; (e = readdir(d));) {
        if (strncmp(e->d_name, base, bl) || e->d_name[bl] != '.' || strchr(e->d_name + bl + 1, '.'))
            continue;
        snprintf(buf, size, "%s/%s", dir, e->d_name);
        found++;
    }
    closedir(d);
    if (!found)
        return evs_fail(EVS_ERR_NOTFOUND, "align", "%s: no word labels named %s.* for it", dir,
                        base);
    if (found > 1)
        return evs_fail(EVS_ERR_FORMAT, "align", "%s: several label files named %s.*", dir, base);
    return 0;
}

/* Words with their confidences, "start<TAB>end<TAB>word<TAB>confidence". */
static int save_words_tsv(const char *path, const EvsLabels *w, const double *conf)
{
    EvsAtomic *at = NULL;
    FILE *fp = NULL;
    int rc;
    if ((rc = evs_atomic_new(&at, path, "align")) < 0)
        return rc;
    if ((rc = evs_atomic_file(at, &fp, "w")) < 0)
        goto end;
    fputs("# start\tend\tword\tconfidence\n", fp);
    for (int i = 0; i < w->n; i++)
        fprintf(fp, "%.6f\t%.6f\t%s\t%.3f\n", w->v[i].start, w->v[i].end, w->v[i].sym, conf[i]);
    rc = evs_atomic_commit(&at);
end:
    evs_atomic_abort(&at);
    return rc;
}

/* Labels from the audio alone: a TextGrid gets word, phone and confidence
 * tiers; other formats get the phones, and --words-out the words. */
static int recognise_one(const char *media, int phonetic, const char *dict, const char *out,
                         const char *format, const char *words_out)
{
    EvsRecogniser *r = NULL;
    EvsRecognition rec = {0};
    EvsLabels *cl = NULL;
    EvsRecogOpts ro = {.phonetic = phonetic, .dict = dict};
    int rc;
    double t0 = evs_seconds();
    if ((rc = evs_recogniser_new(&r, &ro)) < 0 || (rc = evs_recogniser_run(r, &rec, media)) < 0)
        goto end;
    double el = evs_seconds() - t0;
    const char *fmt = format ? format : evs_labels_format_for_path(out);
    const EvsLabels *conf_of = rec.words ? rec.words : rec.phones;
    if ((rc = evs_labels_new(&cl)) < 0)
        goto end;
    for (int i = 0; i < conf_of->n; i++) {
        char buf[32];
        snprintf(buf, sizeof(buf), "%.3f", rec.conf[i]);
        if ((rc = evs_labels_add(cl, conf_of->v[i].start, conf_of->v[i].end,
                                 strcmp(conf_of->v[i].sym, "sil") ? buf : "sil", 0)) < 0)
            goto end;
    }
    if (fmt && !strcasecmp(fmt, "textgrid")) {
        const EvsLabels *tiers[3] = {rec.words, rec.phones, cl};
        const char *names[3] = {"words", "phones", "confidence"};
        rc = rec.words ? evs_labels_save_textgrid(out, tiers, names, 3)
                       : evs_labels_save_textgrid(out, tiers + 1, names + 1, 2);
    } else {
        rc = evs_labels_save(out, rec.phones, format);
    }
    if (rc < 0)
        goto end;
    if (words_out && rec.words && (rc = save_words_tsv(words_out, rec.words, rec.conf)) < 0)
        goto end;
    double csum = 0;
    for (int i = 0; i < conf_of->n; i++)
        if (strcmp(conf_of->v[i].sym, "sil"))
            csum += rec.conf[i];
    double dur = rec.phones->n ? rec.phones->v[rec.phones->n - 1].end : 0;
    printf("%s: recognised %d %s (mean confidence %.2f), %d phones, %.1f s of speech in %.1f s; "
           "%.1f s in %.1f s (%.1fx real time)\n",
           out, rec.nspoken, phonetic ? "phones" : "words", rec.nspoken ? csum / rec.nspoken : 0.0,
           rec.phones->n, rec.speech_s, dur, dur, el, el > 0 ? dur / el : 0.0);
end:
    evs_labels_free(&cl);
    evs_recognition_clear(&rec);
    evs_recogniser_free(&r);
    return rc;
}

/* A transcript without times: placed by recognition, aligned per segment;
 * coverage and fallbacks are reported, and warned about when poor. */
static int transcript_one(EvsAligner *al, const char *media, const char *text, const char *out,
                          const char *format)
{
    EvsRecogniser *r = NULL;
    EvsLabels *ph = NULL;
    float *pcm = NULL;
    int64_t n = 0;
    EvsTranscriptReport rep;
    int rc;
    double t0 = evs_seconds();
    if ((rc = evs_audio_load(&pcm, &n, media, 16000, 1)) < 0 ||
        (rc = evs_recogniser_new(&r, NULL)) < 0 ||
        (rc = evs_transcript_align_pcm_new(al, r, &ph, &rep, pcm, n, media, text)) < 0 ||
        (rc = evs_labels_save(out, ph, format)) < 0)
        goto end;
    double el = evs_seconds() - t0, dur = n / 16000.0;
    print_report(out, &rep.align, stdout);
    printf("%s: transcript %d words, %d segments; covers %.0f%% of %.1f s of speech "
           "(%d recognised words outside it), %d words by durations; %.1fx real time\n",
           out, rep.nwords, rep.nsegments, 100 * rep.coverage, rep.speech_s, rep.nrecognised,
           rep.nfallback, el > 0 ? dur / el : 0.0);
    int nall = rep.align.nwords > 0 ? rep.align.nwords : 1;
    if (rep.coverage < 0.9 || rep.nfallback > 0.1 * nall)
        evs_warn("align",
                 "%s: the transcript covers %.0f%% of the speech and %d of %d words fell back to "
                 "durations; the uncovered %.1f s are labelled from recognition",
                 media, 100 * rep.coverage, rep.nfallback, nall, rep.uncovered_s);
end:
    free(pcm);
    evs_labels_free(&ph);
    evs_recogniser_free(&r);
    return rc;
}

/* Labels from the speaker's own audio-to-viseme model (the AVIS section of
 * a model built with audio), alone or refining recognition. */
static int speaker_one(const char *media, const char *model_path, int refine, double weight,
                       const char *out, const char *format)
{
    EvsModel *m = NULL;
    EvsAvModel *av = NULL;
    EvsPhoneSet *ps = NULL;
    EvsRecogniser *r = NULL;
    EvsRecognition rec = {0};
    EvsLabels *ph = NULL;
    float *pcm = NULL;
    int64_t n = 0;
    int rc;
    double t0 = evs_seconds();
    if ((rc = evs_model_load(&m, model_path)) < 0)
        goto end;
    if (!m->avis) {
        rc = evs_fail(EVS_ERR_NOTFOUND, "align",
                      "%s: no speaker audio model (build it from videos with sound and labels)",
                      model_path);
        goto end;
    }
    if ((rc = evs_avmodel_load_buffer(&av, m->avis, m->navis)) < 0 ||
        (rc = evs_phoneset_load(&ps, evs_avmodel_phoneset(av))) < 0 ||
        (rc = evs_audio_load(&pcm, &n, media, EVS_ALIGN_RATE, 1)) < 0)
        goto end;
    EvsSpan *sp = NULL;
    int nsp = 0;
    if ((rc = evs_vad_segments_new(&sp, &nsp, pcm, n, EVS_ALIGN_RATE, NULL)) < 0)
        goto end;
    free(sp);
    if (!nsp) {
        rc = evs_fail(EVS_ERR_FORMAT, "align", "%s: no speech in the audio", media);
        goto end;
    }
    if (refine && ((rc = evs_recogniser_new(&r, NULL)) < 0 ||
                   (rc = evs_recogniser_run_pcm(r, &rec, pcm, n, media)) < 0))
        goto end;
    if ((rc = evs_avmodel_decode_new(av, &ph, pcm, n, refine ? rec.phones : NULL, ps, weight)) <
            0 ||
        (rc = evs_labels_save(out, ph, format)) < 0)
        goto end;
    double el = evs_seconds() - t0, dur = n / (double)EVS_ALIGN_RATE;
    printf("%s: speaker model%s, %d phones over %.1f s in %.1f s (%.1fx real time)\n", out,
           refine ? " refining recognition" : "", ph->n, dur, el, el > 0 ? dur / el : 0.0);
end:
    evs_labels_free(&ph);
    evs_recognition_clear(&rec);
    evs_recogniser_free(&r);
    evs_phoneset_free(&ps);
    evs_avmodel_free(&av);
    evs_model_free(&m);
    free(pcm);
    return rc;
}

static int run(int argc, char **argv)
{
    const char *words = NULL, *text = NULL, *text_file = NULL, *out = NULL, *lang = "en";
    const char *method_s = "auto", *dict = NULL, *format = NULL, *tier = NULL, *words_dir = NULL;
    const char *words_out = NULL, *speaker = NULL;
    int batch = 0, phonetic = 0, refine = 0;
    double refine_weight = 3;
    EvsOption opts[] = {
        {"words", 'w', EVS_OPT_STRING, &words, "FILE",
         "word timings: GRID .align, TextGrid (word tier), TSV, HTK, ...", 0, 0, 0},
        {"text", 0, EVS_OPT_STRING, &text, "TEXT",
         "instead of --words: a transcript of the recording", 0, 0, 0},
        {"transcript", 0, EVS_OPT_STRING, &text_file, "FILE",
         "instead of --words: a transcript file", 0, 0, 0},
        {"output", 'o', EVS_OPT_STRING, &out, "PATH", "phone labels (with --batch: a folder)", 0, 0,
         0},
        {"lang", 0, EVS_OPT_STRING, &lang, "LANG", "language: en (PocketSphinx), es, ...", 0, 0, 0},
        {"method", 0, EVS_OPT_STRING, &method_s, "M",
         "auto (sphinx for English, else duration), sphinx or duration", 0, 0, 0},
        {"dict", 0, EVS_OPT_STRING, &dict, "FILE", "pronunciation dictionary (default: CMU, en-us)",
         0, 0, 0},
        {"format", 0, EVS_OPT_STRING, &format, "FMT",
         "output format: tsv, textgrid, rhubarb-json (default: from the extension)", 0, 0, 0},
        {"tier", 0, EVS_OPT_STRING, &tier, "NAME", "TextGrid word tier (default: words)", 0, 0, 0},
        {"batch", 0, EVS_OPT_FLAG, &batch, NULL, "align many MEDIA files, labels from --words-dir",
         0, 0, 0},
        {"words-dir", 0, EVS_OPT_STRING, &words_dir, "DIR",
         "with --batch: word labels named like each MEDIA (bbaf2n.mpg -> DIR/bbaf2n.align)", 0, 0,
         0},
        {"phonetic", 0, EVS_OPT_FLAG, &phonetic, NULL,
         "with neither --words nor --text: recognise phones (en-us phone loop, any language) "
         "instead of English words",
         0, 0, 0},
        {"words-out", 0, EVS_OPT_STRING, &words_out, "FILE",
         "recognition: also write the words with their confidence (TSV)", 0, 0, 0},
        {"speaker", 0, EVS_OPT_STRING, &speaker, "MODEL",
         "with neither --words nor --text: the speaker audio-to-viseme model of MODEL.evsm", 0, 0,
         0},
        {"refine", 0, EVS_OPT_FLAG, &refine, NULL,
         "with --speaker: recognition refined by the speaker model", 0, 0, 0},
        {"refine-weight", 0, EVS_OPT_DOUBLE, &refine_weight, "W",
         "with --refine: log-likelihood bonus of the recognised class (default 3)", 0, 100, 0},
        {NULL, 0, 0, NULL, NULL, NULL, 0, 0, 0},
    };
    const EvsCommandSpec spec = {"align",
                                 "MEDIA...",
                                 "phone timings from word timings, a transcript, or the "
                                 "recording alone (video or audio)",
                                 opts,
                                 1,
                                 -1};
    const char **pos = NULL;
    int npos = 0, rc;
    EvsAligner *al = NULL;
    EvsProgress *prog = NULL;
    char *tf = NULL;
    Totals tot = {0};
    EvsAlignMethod method;
    if ((rc = evs_cli_parse(&spec, argc, argv, &pos, &npos)) != 0)
        goto end;
    if ((rc = evs_align_method_parse(&method, method_s)) < 0)
        goto end;
    if (!out) {
        rc = evs_fail(EVS_ERR_USAGE, "align", "-o is required");
        goto end;
    }
    if (text_file) {
        if ((rc = transcript_file(text_file, &tf)) < 0)
            goto end;
        text = tf;
    } else if (text && (rc = evs_transcript_check(text, strlen(text), "--text")) < 0) {
        goto end;
    }
    int given = !!words + !!text + !!words_dir;
    if (!batch && !given && npos == 1 && speaker) {
        rc = speaker_one(pos[0], speaker, refine, refine_weight, out, format);
        goto end;
    }
    if (!batch && !given && npos == 1) {
        rc = recognise_one(pos[0], phonetic, dict, out, format, words_out);
        goto end;
    }
    if (batch ? !words_dir || words || text : given != 1 || npos != 1) {
        rc = evs_fail(EVS_ERR_USAGE, "align",
                      batch ? "--batch takes --words-dir DIR and MEDIA files"
                            : "give one MEDIA and at most one of --words, --text, --transcript "
                              "(or --batch --words-dir DIR MEDIA...)");
        goto end;
    }
    EvsAlignOpts ao = {.lang = lang, .method = method, .dict = dict};
    if ((rc = evs_aligner_new(&al, &ao)) < 0)
        goto end;
    if (!batch && text && evs_aligner_method(al) == EVS_ALIGN_SPHINX) {
        rc = transcript_one(al, pos[0], text, out, format);
        goto end;
    }
    if (!batch) {
        rc = align_one(al, pos[0], words, text, tier, out, format, &tot, 1);
        goto end;
    }

    if (mkdir(out, 0777) < 0 && errno != EEXIST) {
        rc = evs_fail(EVS_ERROR(errno), "align", "%s: %s", out, strerror(errno));
        goto end;
    }
    const char *ext = format && !strcasecmp(format, "textgrid") ? "TextGrid"
                      : format && strstr(format, "json")        ? "json"
                                                                : "tsv";
    double t0 = now_s();
    prog = evs_progress_new("align", npos);
    for (int i = 0; i < npos; i++) {
        char base[512], wpath[2048], opath[2048];
        base_name(pos[i], base, sizeof(base));
        snprintf(opath, sizeof(opath), "%s/%s.%s", out, base, ext);
        tot.files++;
        if ((rc = find_words(words_dir, base, wpath, sizeof(wpath))) < 0 ||
            (rc = align_one(al, pos[i], wpath, NULL, tier, opath, format, &tot, 0)) < 0) {
            tot.failed++;
            const char *msg = evs_error_message();
            fprintf(stderr, "evs: %s\n", msg ? msg : evs_strerror(rc));
            evs_error_clear();
        }
        evs_progress_update(prog, i + 1);
    }
    evs_progress_free(&prog);
    double el = now_s() - t0;
    int ok = tot.files - tot.failed;
    printf("aligned %d of %d files, method %s: %d words, %d phones, word boundaries %s "
           "(max deviation %.3f s), %d phones shorter than 40 ms (%.1f%%)",
           ok, tot.files, evs_align_method_name(ok ? tot.method : evs_aligner_method(al)),
           tot.words, tot.phones, tot.dev_max == 0 ? "preserved" : "MOVED", tot.dev_max, tot.shortp,
           tot.phones ? 100.0 * tot.shortp / tot.phones : 0.0);
    if (evs_aligner_method(al) == EVS_ALIGN_SPHINX)
        printf(", decoder vs given boundaries mean %.3f s max %.3f s, %d words by durations",
               tot.dec_n ? tot.dec_dev_sum / tot.dec_n : 0.0, tot.dec_dev_max, tot.fallback);
    printf("; %.1f s of audio in %.1f s (%.1fx real time)\n", tot.audio_s, el,
           el > 0 ? tot.audio_s / el : 0.0);
    rc = tot.failed ? evs_fail(EVS_ERR_IO, "align", "%d of %d files failed", tot.failed, tot.files)
                    : 0;
end:
    evs_progress_free(&prog);
    evs_aligner_free(&al);
    free(tf);
    free(pos);
    return rc;
}

const EvsCommand evs_cmd_align = {"align", "word timings + recording -> phone timings", run};
