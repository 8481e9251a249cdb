/* Phone labels from a recording alone, for synthesis driven by speech
 * (`evs synth MODEL --audio speech.wav`, `--onto VIDEO` whose own speech is
 * the audio): recognition, or the transcript force-aligned when one is
 * given; the labels come out in the phone set of the recogniser (ARPAbet),
 * which the synthesiser maps to the model's classes by class name. */
#include "evs_app.h"
#include "evs_media.h"

#include <stdlib.h>
#include <string.h>

int evs_app_speech_method_parse(EvsSpeechMethod *out, const char *name)
{
    static const char *const names[] = {"auto", "recognition", "speaker", "refined"};
    for (int i = 0; i < 4; i++)
        if (name && !strcmp(name, names[i])) {
            *out = (EvsSpeechMethod)i;
            return 0;
        }
    return evs_fail(EVS_ERR_USAGE, "synth",
                    "unknown speech labelling '%s' (auto, recognition, speaker, refined)",
                    name ? name : "");
}

int evs_app_speech_labels_new(EvsLabels **phones, const char *media, const EvsSpeechLabelOpts *opts)
{
    float *pcm = NULL;
    int64_t n = 0;
    *phones = NULL;
    int rc = evs_audio_load(&pcm, &n, media, EVS_ALIGN_RATE, 1);
    if (rc >= 0)
        rc = evs_app_speech_labels_pcm_new(phones, pcm, n, media, opts);
    free(pcm);
    return rc;
}

int evs_app_speech_labels_pcm_new(EvsLabels **phones, const float *pcm, int64_t n,
                                  const char *media, const EvsSpeechLabelOpts *opts)
{
    EvsSpeechLabelOpts def = {0};
    EvsRecogniser *rec = NULL;
    EvsAligner *al = NULL;
    EvsRecognition r = {0};
    int rc = 0;
    *phones = NULL;
    if (!opts)
        opts = &def;
    double t0 = evs_seconds();
    /* By measurement (docs/EVALUATION.md): the speaker's own model alone
     * drives synthesis as well as recognition refined by it (same mouth
     * SSIM and trajectory correlation, viseme frames 1 point lower) at 40x
     * the speed, so it is the default; recognition serves models without
     * one, and a transcript or --phonetic asks for recognition. */
    EvsSpeechMethod how = opts->method;
    if (how == EVS_SPEECH_AUTO)
        how = opts->avis && !opts->text && !opts->phonetic ? EVS_SPEECH_SPEAKER
                                                           : EVS_SPEECH_RECOGNITION;
    if ((how == EVS_SPEECH_SPEAKER || how == EVS_SPEECH_REFINED) && !opts->avis) {
        rc = evs_fail(EVS_ERR_NOTFOUND, "synth",
                      "the model has no speaker audio model (build it from videos with sound "
                      "and labels)");
        goto end;
    }
    EvsRecogOpts ro = {.phonetic = opts->phonetic && !opts->text};
    if (how != EVS_SPEECH_SPEAKER && (rc = evs_recogniser_new(&rec, &ro)) < 0)
        goto end;
    if (how == EVS_SPEECH_SPEAKER || how == EVS_SPEECH_REFINED) {
        EvsAvModel *av = NULL;
        EvsPhoneSet *ps = NULL;
        if ((rc = evs_avmodel_load_buffer(&av, opts->avis, opts->navis)) >= 0 &&
            (rc = evs_phoneset_load(&ps, evs_avmodel_phoneset(av))) >= 0 &&
            (how == EVS_SPEECH_SPEAKER ||
             (rc = evs_recogniser_run_pcm(rec, &r, pcm, n, media)) >= 0)) {
            EvsSpan *sp = NULL;
            int nsp = 0;
            if ((rc = evs_vad_segments_new(&sp, &nsp, pcm, n, EVS_ALIGN_RATE, NULL)) >= 0 && !nsp)
                rc = evs_fail(EVS_ERR_FORMAT, "synth", "%s: no speech in the audio", media);
            free(sp);
            if (rc >= 0)
                rc = evs_avmodel_decode_new(av, phones, pcm, n, r.phones, ps, 3);
        }
        evs_phoneset_free(&ps);
        evs_avmodel_free(&av);
        if (rc < 0)
            goto end;
    } else if (opts->text) {
        EvsAlignOpts ao = {.lang = "en"};
        EvsTranscriptReport rep;
        if ((rc = evs_aligner_new(&al, &ao)) < 0 ||
            (rc = evs_transcript_align_pcm_new(al, rec, phones, &rep, pcm, n, media, opts->text)) <
                0)
            goto end;
        if (rep.coverage < 0.9)
            evs_warn("synth",
                     "%s: the transcript covers %.0f%% of the speech; the rest is "
                     "labelled from recognition",
                     media, 100 * rep.coverage);
    } else {
        if ((rc = evs_recogniser_run_pcm(rec, &r, pcm, n, media)) < 0)
            goto end;
        *phones = r.phones;
        r.phones = NULL;
    }
    evs_verbose("synth: %s labelled from its speech in %.2f s (%d phones)\n", media,
                evs_seconds() - t0, (*phones)->n);
end:
    evs_recognition_clear(&r);
    evs_recogniser_free(&rec);
    evs_aligner_free(&al);
    return rc;
}
