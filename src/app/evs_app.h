/* evs app: the use cases above the stage families, one call each, for the
 * `evs` subcommands and whoever embeds them: synthesis to video or frames
 * (`evs synth`, `evs say MODEL`), hold-out evaluation (`evs eval`) and the
 * labelling of an isolated-word corpus recording (`evs label-corpus`).
 *
 *   EvsSynthOpts o;
 *   evs_app_synth_opts_default(&o);
 *   o.model = "s1.evsm"; o.labels = "bbaf2n.align"; o.audio = "bbaf2n.mpg";
 *   o.output = "out.mp4"; o.alpha = 0.5;
 *   if ((rc = evs_app_synth_run(&o)) < 0) goto end;     // message recorded
 *
 *   EvsEvalOpts e;
 *   evs_app_eval_opts_default(&e);
 *   e.labels = "align/"; e.outdir = "rep";
 *   if ((rc = evs_app_eval_run("s1.evsm", videos, n, &e)) < 0) goto end;
 */
#ifndef EVS_APP_H
#define EVS_APP_H

#include "evs_core.h"
#include "evs_corpus.h"
#include "evs_synth.h"

/* ------------------------------------------------ synthesis (synth_run.c) */

typedef enum {
    EVS_SPEECH_AUTO = 0,    /* the speaker model when there is one, else recognition */
    EVS_SPEECH_RECOGNITION, /* PocketSphinx words (or the phone loop) */
    EVS_SPEECH_SPEAKER,     /* the speaker audio-to-viseme model alone */
    EVS_SPEECH_REFINED,     /* recognition refined by the speaker model */
} EvsSpeechMethod;

/** Everything `evs synth` / `evs say MODEL` does, as one call. */
typedef struct EvsSynthOpts {
    const char *model;       /* model file */
    const char *labels;      /* label file (any readable format), or NULL ... */
    const EvsLabels *phones; /* ... phone labels in memory (e.g. from evs_tts_new) */
    const char *output;      /* .mp4 (H.264 + AAC); NULL when only frames_dir */
    const char *frames_dir;  /* PNG frames frame00000.png ... , or NULL */
    const char *audio;       /* speech to mux (any FFmpeg-readable file), or NULL */
    const float *pcm;        /* ... or mono float speech in memory */
    int64_t pcm_samples;
    int pcm_rate;
    const char *onto; /* real video of the person to re-animate, or NULL */
    double alpha;     /* emphasis, [0, 1] */
    double fps;       /* output rate (<= 0: the model's, or --onto's) */
    int crf;          /* x264 CRF (<= 0: EVS_CRF_DEFAULT) */
    EvsSynthParams params;
    /* with neither labels nor phones: labels from the speech of audio/onto */
    const char *text;       /* its transcript (English), or NULL: recognition */
    int phonetic;           /* recognise phones (any language) rather than English words */
    EvsSpeechMethod speech; /* without text: how (auto: by measurement, docs/ALIGN.md) */
} EvsSynthOpts;

/** Defaults: alpha EVS_SYNTH_ALPHA_DEFAULT, model fps, CRF 18, default
 *  params. @param o out. */
void evs_app_synth_opts_default(EvsSynthOpts *o);
/** Load, select, interpolate, render and write. Word-level labels are
 *  aligned to phones with the speech of --audio or --onto first. Nothing
 *  is left under the output names on failure.
 *  @return 0 or a negative code with the message recorded. */
int evs_app_synth_run(const EvsSynthOpts *o);
/** evs_app_synth_run for many label files with one model load and set-up:
 *  labels[i] (its base name B) goes to @p outdir/B.mp4 (the folder is made
 *  if missing), with the speech
 *  @p audio_dir/B.* when @p audio_dir is given (else no sound, or o->onto's).
 *  o->labels, o->output and o->audio are ignored. Stops at the first
 *  failure; the videos written before it are complete.
 *  @return 0 or a negative code with the message recorded. */
int evs_app_synth_batch(const EvsSynthOpts *o, const char *const *labels, int n, const char *outdir,
                        const char *audio_dir);

/* --------------------------------------- labels from speech (speech_labels.c) */

typedef struct EvsSpeechLabelOpts {
    const char *text; /* transcript to align (English), or NULL: recognition */
    int phonetic;     /* phone loop (any language) instead of English words */
    EvsSpeechMethod method;
    const unsigned char *avis; /* the model's speaker model (EvsModel.avis), or NULL */
    size_t navis;
} EvsSpeechLabelOpts;

/** Parse "auto", "recognition", "speaker" or "refined".
 *  @return 0 or EVS_ERR_USAGE with a message. */
int evs_app_speech_method_parse(EvsSpeechMethod *out, const char *name);

/** Phone labels for @p media from its speech alone: recognition (English
 *  words, or phones with @p opts->phonetic), or its transcript aligned.
 *  @param opts NULL: recognition of English words.
 *  @return 0, or a negative code (no speech, transcript of other speech...). */
int evs_app_speech_labels_new(EvsLabels **phones, const char *media,
                              const EvsSpeechLabelOpts *opts);
/** The same from speech already decoded: mono @p pcm at EVS_ALIGN_RATE;
 *  @p media names it in messages. */
int evs_app_speech_labels_pcm_new(EvsLabels **phones, const float *pcm, int64_t n,
                                  const char *media, const EvsSpeechLabelOpts *opts);

/* ------------------------------------------- hold-out evaluation (eval_run.c) */
/* `evs eval MODEL -o DIR VIDEO...`: register held-out clips of the
 * model's person into its canonical face frame, resynthesise each sentence
 * from its own labels with the full method (each alpha) and the paper's
 * baselines, score them with evs_eval.h's metrics, and write report.json,
 * report.md and PNG plots. */

#define EVS_EVAL_MAX_ALPHAS 16

typedef struct EvsEvalOpts {
    const char *labels; /* label file or directory, matched by base name (required) */
    const char *outdir; /* report directory (created; files written atomically) */
    int nalphas;        /* emphasis values of the full method */
    double alphas[EVS_EVAL_MAX_ALPHAS];
    int mismatches;      /* other sentences' labels per clip for lip-sync (default 1) */
    double max_residual; /* registration check: largest RMS texture residual
                            off the model's bases, [0,1] units (default 0.045) */
    double pose_weight;  /* every system's head-pose selection weight (<= 0:
                            EVS_SYNTH_POSE_WEIGHT) */
    int no_pose;         /* 1: no head-pose term in any system (ablation) */
    double typical;      /* every system's typical fraction (<= 0: default) */
    int no_typical;      /* 1: every unit of the pool in every system (ablation) */
} EvsEvalOpts;

/** Defaults: alphas {0, .2, .5, .8, 1}, 1 mismatch, max_residual 0.045. @param o out. */
void evs_app_eval_opts_default(EvsEvalOpts *o);

/** Parse a comma-separated alpha list ("0,0.2,1") into @p o, each in [0,1].
 *  @return 0 or EVS_ERR_RANGE / EVS_ERR_USAGE with a message. */
int evs_app_eval_alphas_parse(EvsEvalOpts *o, const char *list);

/** Evaluate a model on held-out clips and write the report (see above).
 *  Clips the tracker cannot register (no face, a different person) are
 *  listed in the report and not scored; when none registers it fails.
 *  @param model model file @param videos held-out clips @param nvideos count
 *  @param o options @return 0 or a negative code with the message recorded. */
int evs_app_eval_run(const char *model, const char *const *videos, int nvideos,
                     const EvsEvalOpts *o);

/* --------------------------------------- corpus labelling (label_corpus.c) */
/* `evs label-corpus`: phone labels for an isolated-word corpus recording
 * (paper III-B) without hand labelling: VAD segments matched to the
 * prompted words, split into phones by evs_align_new. */

/** Load a word list and check it is a designed one: every word read back
 *  as a designed word of its language's syllable inventory, so that the
 *  corpus covers what the model needs.
 *  @param out the words (caller frees) @return 0 or a negative code. */
int evs_app_words_load(EvsCorpusWords **out, const char *path);

/** Label the recording @p media of the words @p w: the phone labels go to
 *  @p out (atomically), every mismatch is printed with its time.
 *  @param timeline_path prompt timeline of `evs record`, or NULL (words in order)
 *  @param method_s phone split: "auto", "sphinx" or "duration"
 *  @param report_path TSV of the word matching, or NULL
 *  @param partial 1: write the labels even with mismatches
 *  @return 0 or a negative code with the message recorded. */
int evs_app_label_corpus(const char *media, const EvsCorpusWords *w, const char *timeline_path,
                         const char *method_s, const char *out, const char *report_path,
                         int partial);

#endif
