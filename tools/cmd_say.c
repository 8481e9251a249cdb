/* `evs say`: text to phone labels and speech with espeak-ng (the paper's
 * audio generation block, Fig. 1); with a model the same labels and
 * waveform drive synthesis (II-C..E) into a video. */
#include "evs_cli.h"
#include "evs_media.h"
#include "evs_phon.h"
#include "evs_app.h"

#include <stdlib.h>
#include <string.h>

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), k = strlen(suffix);
    return n >= k && !strcasecmp(s + n - k, suffix);
}

static int print_table(const EvsLabels *lab)
{
    printf("# phoneset %s\n", lab->phoneset);
    for (int i = 0; i < lab->n; i++)
        printf("%.3f\t%.3f\t%s\n", lab->v[i].start, lab->v[i].end, lab->v[i].sym);
    return 0;
}

static int run(int argc, char **argv)
{
    const char *voice = "en", *out = NULL, *wav = NULL, *format = NULL, *frames = NULL,
               *labels_out = NULL;
    double alpha = EVS_SYNTH_ALPHA_DEFAULT, fps = 0;
    int still = 0, no_pose = 0, no_typical = 0;
    EvsOption opts[] = {
        {"voice", 0, EVS_OPT_STRING, &voice, "NAME",
         "espeak-ng voice: es (Castilian), en, en-us, ...", 0, 0, 0},
        {"output", 'o', EVS_OPT_STRING, &out, "FILE",
         "phone labels (TSV; .TextGrid/.json by extension); with MODEL: the video", 0, 0, 0},
        {"wav", 0, EVS_OPT_STRING, &wav, "FILE", "write the speech as 16-bit WAV", 0, 0, 0},
        {"format", 0, EVS_OPT_STRING, &format, "FMT", "labels format: tsv, textgrid, rhubarb-json",
         0, 0, 0},
        {"alpha", 'a', EVS_OPT_DOUBLE, &alpha, "A",
         "with MODEL: emphasis, 0 hypo- to 1 hyper-articulated", 0, 1, 0},
        {"fps", 0, EVS_OPT_DOUBLE, &fps, "F", "with MODEL: output frame rate (0: the model's)", 0,
         240, 0},
        {"frames", 0, EVS_OPT_STRING, &frames, "DIR", "with MODEL: also write PNG frames", 0, 0, 0},
        {"labels-out", 0, EVS_OPT_STRING, &labels_out, "FILE",
         "with MODEL: also write the TTS phone labels", 0, 0, 0},
        {"no-pose", 0, EVS_OPT_FLAG, &no_pose, NULL,
         "with MODEL: ablation: select units without regard to head pose", 0, 0, 0},
        {"no-typical", 0, EVS_OPT_FLAG, &no_typical, NULL,
         "with MODEL: ablation: rank every unit of the phone context, as the paper", 0, 0, 0},
        {"still", 0, EVS_OPT_FLAG, &still, NULL,
         "with MODEL: one still frame with the face pasted, not the model's moving carrier", 0, 0,
         0},
        {NULL, 0, 0, NULL, NULL, NULL, 0, 0, 0},
    };
    const EvsCommandSpec spec = {"say",
                                 "[MODEL.evsm] TEXT",
                                 "speak TEXT: phone labels with timings and a WAV (espeak-ng); "
                                 "without -o the labels are printed",
                                 opts,
                                 1,
                                 2};
    const char **pos = NULL;
    int npos = 0, rc;
    EvsLabels *lab = NULL;
    float *pcm = NULL;
    int64_t n = 0;
    int rate = 0;
    if ((rc = evs_cli_parse(&spec, argc, argv, &pos, &npos)) != 0)
        goto end;
    if (ends_with(pos[0], ".evsm")) {
        if (npos != 2) {
            rc = evs_fail(EVS_ERR_USAGE, "say", "usage: evs say MODEL.evsm TEXT -o out.mp4");
            goto end;
        }
        if (!out && !frames) {
            rc = evs_fail(EVS_ERR_USAGE, "say",
                          "with a model, -o OUT.mp4 or --frames DIR is needed");
            goto end;
        }
        if (!*pos[1]) {
            rc = evs_fail(EVS_ERR_USAGE, "say", "empty text");
            goto end;
        }
        if ((rc = evs_tts_new(&lab, &pcm, &n, &rate, pos[1], voice)) < 0)
            goto end;
        if (wav && (rc = evs_audio_write_wav(wav, pcm, n, rate, 1)) < 0)
            goto end;
        if (labels_out && (rc = evs_labels_save(labels_out, lab, format)) < 0)
            goto end;
        EvsSynthOpts o;
        evs_app_synth_opts_default(&o);
        o.model = pos[0];
        o.phones = lab;
        o.pcm = pcm;
        o.pcm_samples = n;
        o.pcm_rate = rate;
        o.output = out;
        o.frames_dir = frames;
        o.alpha = alpha;
        o.fps = fps;
        o.params.still = still;
        o.params.no_pose = no_pose;
        o.params.no_typical = no_typical;
        if ((rc = evs_app_synth_run(&o)) < 0)
            goto end;
        evs_info("say: %s, voice %s, %d phones, %.3f s, alpha %.2f -> %s\n", pos[0], voice, lab->n,
                 lab->n ? lab->v[lab->n - 1].end : 0.0, alpha, out ? out : frames);
        goto end;
    }
    if (npos != 1) {
        rc = evs_fail(EVS_ERR_USAGE, "say", "expected one TEXT (quote it), or MODEL.evsm TEXT");
        goto end;
    }
    if (!*pos[0]) {
        rc = evs_fail(EVS_ERR_USAGE, "say", "empty text");
        goto end;
    }
    if ((rc = evs_tts_new(&lab, wav ? &pcm : NULL, &n, &rate, pos[0], voice)) < 0)
        goto end;
    if (wav && (rc = evs_audio_write_wav(wav, pcm, n, rate, 1)) < 0)
        goto end;
    if (out)
        rc = evs_labels_save(out, lab, format);
    else
        rc = print_table(lab);
    if (rc < 0)
        goto end;
    evs_info("say: voice %s, %d phones (%s), %.3f s%s%s\n", voice, lab->n, lab->phoneset,
             lab->n ? lab->v[lab->n - 1].end : 0.0, wav ? ", audio in " : "", wav ? wav : "");
end:
    evs_labels_free(&lab);
    free(pcm);
    free(pos);
    return rc;
}

const EvsCommand evs_cmd_say = {"say", "text to phone labels and speech (espeak-ng)", run};
