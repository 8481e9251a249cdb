/* evs synth: the visual speech synthesis engine, from a personal model and
 * time-labelled phones (paper II-C..E): unit selection with emphasis over
 * geodesic distances, geodesic interpolation, rendering of each frame.
 *
 *   EvsSynth *s = NULL;
 *   EvsSynthPlan *plan = NULL;
 *   if ((rc = evs_synth_new(&s, model, NULL)) < 0 ||
 *       (rc = evs_synth_plan_new(s, &plan, phones, 0.5, 25, 0)) < 0)
 *       goto end;                                     // message recorded
 *   for (int f = 0; f < plan->nframes; f++)
 *       if ((rc = evs_synth_render(s, canon, plan, f)) < 0 ||
 *           (rc = evs_synth_frame(s, frame, plan, f, canon, 0)) < 0)
 *           goto end;
 *
 * Writing videos and frame folders (`evs synth`, `evs say`) is the app
 * family's (evs_app.h). The stages behind the synthesiser (geodesic.h,
 * select.h, interp.h, and the real-pixel drawing morph.h, sample.h) are
 * private to src/synth; only the renderer and the trajectory point, which
 * plans and callers share, are declared here.
 */
#ifndef EVS_SYNTH_H
#define EVS_SYNTH_H

#include "evs_core.h"
#include "evs_model.h"
#include "evs_phon.h"
#include "evs_vision.h"

/* Above this many kept frames the default graph is the k-NN one. */
#define EVS_SYNTH_DENSE_MAX 1000
/* Candidate neighbours per frame of the default sparse graph. */
#define EVS_SYNTH_KNN 64
/* From this many frames the sparse graph is cached on disk (EVS_CACHE_DIR,
 * default ~/.cache/evs; "off" disables). */
#define EVS_SYNTH_CACHE_MIN 2000
/* The unit-pair geodesic table (evs_geotable_new) is built when it takes at
 * most this many bytes (2896 units), and without a cache folder only up to
 * EVS_SYNTH_TABLE_UNCACHED units. */
#define EVS_SYNTH_TABLE_BYTES ((size_t)64 << 20)
#define EVS_SYNTH_TABLE_UNCACHED 600
/* Units a phone's context pool (same neighbours) needs to be used. */
#define EVS_SYNTH_CTX_MIN 4
/* Default emphasis of `evs synth` and `evs say`: the alpha whose mouth
 * motion (frame-difference energy of the mouth) matches the real speaker's
 * on sentences held out of the model, by evs eval's fit, with typical
 * units (GRID s1, 60-clip model, ten tuning clips: 0.2; docs/EVALUATION.md,
 * "Typical units"). */
#define EVS_SYNTH_ALPHA_DEFAULT 0.2
/* Frames whose tracking residual is above this and above 3 times the
 * model's median are failed alignments and are not graph nodes (60
 * bundled GRID s1 clips: median 0.046, 99th percentile 0.115; 25 of 4500
 * frames go). */
#define EVS_SYNTH_RESIDUAL_FAILED 0.12
/* Weight of the head-pose term of unit selection: a candidate
 * EVS_SYNTH_POSE_SCALE (5) degrees of yaw/pitch away from the target pose
 * (the carrier's or the --onto frame's at the phone's centre) costs this
 * times the phone's median join cost (docs/SYNTHESIS.md, "Pose"). */
#define EVS_SYNTH_POSE_WEIGHT 0.5
/* Fraction of each phone's candidate pool, nearest the pool's mean mouth,
 * that unit selection ranks by the alpha order statistic: join costs alone
 * take the least articulated units (docs/SYNTHESIS.md, "Typical units";
 * chosen on tuning clips apart from the held-out ones). */
#define EVS_SYNTH_TYPICAL 0.5
/* Labels longer than this are refused rather than rendered for hours. */
#define EVS_SYNTH_MAX_SECONDS 3600.0

/* The geodesic graph over the model's mouth vectors (paper II-C); its
 * functions are private to the family (geodesic.h). */
typedef struct EvsGeoGraph EvsGeoGraph;

/** One output frame as a blend of two real frames (graph nodes). */
typedef struct EvsTrajPoint {
    int a, b;
    float t; /* weight of b, in [0, 1] */
} EvsTrajPoint;

/** Coefficients of a trajectory point: (1 - t) x_a + t x_b.
 *  @param x dim x n column-major points @param out dim floats. */
void evs_traj_eval(float *out, const EvsTrajPoint *p, const float *x, int dim);

/* ------------------------------------------------ rendering (render.c) */
/* Rendering of synthetic faces (paper II-B eq. 1-2 and the point-spread
 * step of II-C):
 *
 *   EvsRenderOpts ro = {.no_blend = 0};
 *   EvsRenderer *r = NULL;
 *   evs_renderer_new(&r, model, &ro);
 *   evs_renderer_face(r, canon, coeffs);           // canonical RGBF face over the background
 *   evs_renderer_frame(r, frame, canon);           // into the model's full source frame
 *   evs_renderer_free(&r);
 */
typedef struct EvsRenderOpts {
    int no_blend;     /* 1: binary region masks (each pixel to its heaviest
                         region), the paper's PWB baseline */
    double psf_sigma; /* Gaussian blur of the face-boundary pixels (<= 0: 1.0 px) */
    int seamless;     /* 1: the mouth paste (evs_renderer_onto) is blended in the
                         gradient domain (Poisson: src plus the membrane of the
                         border difference, src/synth/poisson.c) so its
                         colour meets the target frame's on the mask edge */
    int carrier;      /* 1: full frames are the model's carrier frames (real
                         head motion) with the mouth pasted (evs_renderer_carrier) */
} EvsRenderOpts;

typedef struct EvsRenderer EvsRenderer;

/** Precompute masks for @p model (borrowed; must outlive the renderer).
 *  @param opts NULL for defaults. @return 0 or a negative code. */
int evs_renderer_new(EvsRenderer **out, const EvsModel *model, const EvsRenderOpts *opts);
/** The face in the canonical frame: each region reconstructed as U c + m,
 *  weighted by its (feathered or binary) mask, over the model background,
 *  with the boundary of the face mask blurred.
 *  @param coeffs coeffs[r]: rank floats of region r
 *  @param canon RGBF image of the canonical size, overwritten
 *  @return 0 or a negative code. */
int evs_renderer_face(EvsRenderer *self, EvsImage *canon, const float *const *coeffs);
/** evs_renderer_face where region r is the blend (1 - t[r]) ca[r] + t[r] cb[r]
 *  (= coeffs[r]) of two vectors with keys ka[r], kb[r]: a key >= 0 says the
 *  vector is the same whenever the key comes again (e.g. the model frame
 *  shown), until evs_renderer_forget. Drawn as the same blend of their
 *  textures, kept in a bounded cache, which U c + m being affine makes
 *  equal up to float rounding. A region with key -1 is reconstructed from
 *  coeffs[r]; ca, cb, t, kb NULL (and ka too, or not) keys one vector per
 *  region, coeffs[r] under ka[r]. */
int evs_renderer_face_blend(EvsRenderer *self, EvsImage *canon, const float *const *coeffs,
                            const float *const *ca, const float *const *cb, const float *t,
                            const int64_t *ka, const int64_t *kb);
/** evs_renderer_face from ready textures: @p tex[r] holds region r's RGB
 *  values at its support pixels (3 npix floats, the layout of
 *  evs_model_reconstruct_region), e.g. real samples (sample.h). */
int evs_renderer_face_textures(EvsRenderer *self, EvsImage *canon, const float *const *tex);
/** Drop every keyed texture (the vectors behind the keys changed). */
void evs_renderer_forget(EvsRenderer *self);
/** Paste a canonical face into the model's real source frame (its own
 *  warp), softly masked by the face mask: the full-resolution output.
 *  @param frame RGB24 of src_width x src_height, overwritten
 *  @return 0 or a negative code. */
int evs_renderer_frame(EvsRenderer *self, EvsImage *frame, const EvsImage *canon);
/** evs_renderer_frame into a frame that already holds one of this
 *  renderer's full frames (@p has_bg = 1): only the pasted face pixels are
 *  written, the background copy is skipped. @p has_bg = 0 is
 *  evs_renderer_frame. */
int evs_renderer_frame_update(EvsRenderer *self, EvsImage *frame, const EvsImage *canon,
                              int has_bg);
/** The rectangle of the full frame evs_renderer_frame writes the face into
 *  (outside it every frame is the background); the whole frame when the
 *  renderer draws over the carrier (which moves). */
void evs_renderer_frame_rect(const EvsRenderer *self, int *x, int *y, int *w, int *h);
/** Paste the mouth region of a canonical face into a video frame through
 *  the tracked warp @p w (--onto), with the feathered mouth mask.
 *  @param frame RGB24 or RGBF, modified in place @return 0 or a negative code. */
int evs_renderer_onto(EvsRenderer *self, EvsImage *frame, const EvsImage *canon, const EvsWarp *w);
/** A full output frame over the model's carrier: whole real frame @p k of
 *  the carrier (0 <= k < ncarrier) with the mouth region of @p canon pasted
 *  through that frame's tracked warp, as evs_renderer_onto.
 *  @param frame RGB24 of src_width x src_height, overwritten
 *  @return 0 or a negative code. */
int evs_renderer_carrier(EvsRenderer *self, EvsImage *frame, const EvsImage *canon, int k);
/** The rectangle outside which evs_renderer_carrier's frames of carrier
 *  frame @p k are that carrier frame as stored: the box of its mouth paste,
 *  or the whole frame (before its first paste, or with a paste that is not
 *  the gradient-domain one). Call where the pastes are made. */
void evs_renderer_carrier_rect(const EvsRenderer *self, int k, int *x, int *y, int *w, int *h);
/** Free; sets *self to NULL. */
void evs_renderer_free(EvsRenderer **self);

/* ------------------------------------------------ synthesis (pipeline.c) */

typedef struct EvsSynthParams {
    double beta;        /* eq. 4 exponent (<= 0: 2) */
    int knn;            /* < 0: auto (complete graph up to EVS_SYNTH_DENSE_MAX
                           frames, else EVS_SYNTH_KNN candidates); 0: complete
                           graph; k > 0: k-NN candidates */
    int no_gabriel;     /* 1: keep every k-NN edge (no Gabriel pruning) */
    int no_groups;      /* 1: no links to the nearest frame of every other clip */
    int keep_outliers;  /* 1: keep frames whose mouth vector is a gross outlier */
    int raw_appearance; /* 1: no per-recording appearance normalisation
                           (ablation; the paper's single-session setting) */
    int no_context;     /* 1: every unit of the class is a candidate (the
                           paper's II-D; ablation) */
    int ctx_min;        /* units a context pool needs before it is used
                           (<= 0: EVS_SYNTH_CTX_MIN) */
    int no_selection;   /* one fixed unit per viseme class (VWS baseline) */
    int linear;         /* straight-line interpolation (ablation) */
    int no_blend;       /* binary region masks (PWB baseline) */
    int no_table;       /* 1: Dijkstra per query, no unit-pair table (same
                           selection; for tests and benchmarks) */
    int still;          /* 1: full frames are one still source frame with the
                           face pasted (no carrier head motion) */
    int feather_paste;  /* 1: paste the mouth with its feathered mask only, not
                           in the gradient domain (ablation) */
    int eigen_render;   /* 1: draw regions from the eigenspace, t = U c + m
                           (the paper's II-B rendering; ablation), not from
                           the model's real samples */
    double pose_weight; /* weight of the head-pose term of selection (<= 0:
                           EVS_SYNTH_POSE_WEIGHT) */
    int no_pose;        /* 1: no head-pose term (ablation) */
    double typical;     /* fraction of each candidate pool kept as its typical
                           units (<= 0: EVS_SYNTH_TYPICAL; 1: all) */
    int no_typical;     /* 1: every unit of the pool, as the paper (ablation) */
} EvsSynthParams;

/** Defaults: beta 2, auto graph, full method. @param p out. */
void evs_synth_params_default(EvsSynthParams *p);

/** A synthesiser bound to one model: the geodesic graph over its mouth
 *  vectors, the candidate units per viseme class and the renderer, built
 *  once and reused for any number of sentences and alphas. */
typedef struct EvsSynth EvsSynth;

/** @param model borrowed, must outlive the synthesiser; needs phone labels
 *  @param p NULL for defaults @return 0 or a negative code. */
int evs_synth_new(EvsSynth **out, const EvsModel *model, const EvsSynthParams *p);
/** @return the geodesic graph. Its nodes are the model's kept frames minus
 *  gross outliers of the mouth appearance; see evs_synth_frame_node.
 *  Public for bench/bench_synth and test_synth_stream. */
const EvsGeoGraph *evs_synth_graph(const EvsSynth *self);
/** @return units in the unit-pair geodesic table (0: selection runs
 *  Dijkstra per query; see EVS_SYNTH_TABLE_BYTES).
 *  Public for test_synth_corpus. */
int evs_synth_table_units(const EvsSynth *self);
/** @return the graph node of model frame @p frame, or -1 when it is left out.
 *  Public for bench/bench_synth. */
int evs_synth_frame_node(const EvsSynth *self, int frame);
/** Free; sets *self to NULL. */
void evs_synth_free(EvsSynth **self);

typedef struct EvsPlanStream EvsPlanStream;

/** What to show in every output frame, before any pixel is drawn. */
typedef struct EvsSynthPlan {
    int nframes; /* exactly lround(duration * fps) unless given */
    double fps;
    int nphones;
    double *start, *end; /* phone times, seconds */
    int *cls;            /* model viseme class per phone (after fallback) */
    int *unit;           /* model frame chosen per phone */
    int nregions;
    EvsTrajPoint **traj; /* traj[r][f]: region r at frame f (model frame indices) */
    int mouth_rank;
    float *mouth;          /* mouth_rank x nframes mouth coefficients, as rendered */
    float **app;           /* app[r]: appearance offset added to region r (rank floats);
                              by default that of the model's source-frame recording */
    int ready;             /* leading frames planned: traj, mouth and the units of their
                              phones are final (nframes once planned) */
    EvsPlanStream *stream; /* private: the rest of the planning, or NULL */
    unsigned look;         /* private: changes with the plan's appearance (app) */
} EvsSynthPlan;

/** The checks every plan makes of its labels: some labels, valid
 *  (evs_labels_validate), no longer than EVS_SYNTH_MAX_SECONDS.
 *  @return 0 or a negative code with the message recorded. */
int evs_synth_labels_check(const EvsLabels *labels);
/** Select units and interpolate for phone-level @p phones (validated, in
 *  the model's phone set or mapping to its viseme classes by name).
 *  @param alpha emphasis in [0,1] @param fps output rate (> 0)
 *  @param nframes output frames, or 0 for lround(end of last label * fps)
 *  @return 0 or a negative code (unknown phone: EVS_ERR_NOTFOUND naming
 *          file:line; a class the model lacks maps to a documented nearer
 *          class with a warning, or fails when none has units). */
int evs_synth_plan_new(EvsSynth *self, EvsSynthPlan **out, const EvsLabels *phones, double alpha,
                       double fps, int nframes);
/** The same plan made as it is rendered: checks and maps the labels and
 *  returns with no frame planned (ready = 0); evs_synth_plan_advance then
 *  selects units phone by phone (each needs only the next phone's class)
 *  and extends the trajectory. Frames, units and coefficients come out
 *  exactly as evs_synth_plan_new's. Starting another plan on the same
 *  synthesiser first completes this one (they share its candidate pools).
 *  @return 0 or a negative code, as evs_synth_plan_new. */
int evs_synth_plan_stream_new(EvsSynth *self, EvsSynthPlan **out, const EvsLabels *phones,
                              double alpha, double fps, int nframes);
/** Plan until frame @p frame is ready (or the plan is complete); returns at
 *  once when it already is.
 *  @return 0 or a negative code; after a failure nothing more is planned. */
int evs_synth_plan_advance(EvsSynth *self, EvsSynthPlan *plan, int frame);
void evs_synth_plan_free(EvsSynthPlan **self);
/** Render a plan in the appearance (lighting, colour) of another recording
 *  of the person, e.g. the video being dubbed (--onto) or a held-out clip.
 *  @param mean region @p r's mean coefficients over that recording's frames
 *         (its registered textures projected on the model's basis, eq. 3)
 *  @return 0 or EVS_ERR_INVAL for a bad region. */
int evs_synth_plan_set_appearance(const EvsSynth *self, EvsSynthPlan *plan, int r,
                                  const float *mean);
/** Select units near the head pose of the frames they will be shown with,
 *  e.g. those of the video being dubbed (--onto): by default a plan's target
 *  is the pose of the carrier frame (upper face) each phone's centre shows.
 *  Call before any frame is planned.
 *  @param pose yaw, pitch (degrees, evs_pose_estimate with the model's first
 *         sample as reference) of each of @p n output frames; frames beyond
 *         n take the last
 *  @return 0, or EVS_ERR_INVAL when the plan has started. */
int evs_synth_plan_set_target_pose(const EvsSynth *self, EvsSynthPlan *plan, const float *pose,
                                   int n);
/** The offset evs_synth_plan_set_appearance adds for a recording whose
 *  region @p r has mean coefficients @p mean (zero with raw_appearance).
 *  @param off rank floats out @return 0 or EVS_ERR_INVAL. */
int evs_synth_appearance_offset(const EvsSynth *self, float *off, int r, const float *mean);
/** @return region @p r's coefficients with each recording's appearance
 *  offset removed (rank x nframes, model frame order), or NULL. */
const float *evs_synth_coeffs(const EvsSynth *self, int r);
/** Draw frame @p f of a plan in the canonical face frame.
 *  @param canon RGBF of the model's canonical size @return 0 or a negative code. */
int evs_synth_render(EvsSynth *self, EvsImage *canon, const EvsSynthPlan *plan, int f);
/** Region @p r of frame @p f as drawn, before composition: 3 npix floats
 *  (evs_model_reconstruct_region's layout) from the real samples (morph
 *  and pixel-space appearance correction, sample.h), or U c + m with
 *  eigen_render. @return 0 or a negative code. */
int evs_synth_render_region(EvsSynth *self, float *tex, const EvsSynthPlan *plan, int f, int r);
/** Full output frame @p f (after evs_synth_render drew @p canon): by
 *  default the model's carrier frame that the upper face shows at f (real
 *  head and body motion, blinks) with the mouth pasted through its tracked
 *  warp; with `still`, or a model without a carrier, the face pasted into
 *  the one source frame (evs_renderer_frame_update, @p has_bg as there).
 *  @param frame RGB24 of src_width x src_height @return 0 or < 0. */
int evs_synth_frame(EvsSynth *self, EvsImage *frame, const EvsSynthPlan *plan, int f,
                    const EvsImage *canon, int has_bg);
/** evs_synth_frame in two steps, for a pipeline: the source of frame @p f
 *  (it reads the plan, so call it where the plan is advanced), then the
 *  paste. The paste touches neither the plan nor any state that
 *  evs_synth_render uses, so it may run on another thread while the next
 *  frames are rendered (one paste at a time).
 *  @param k out: the carrier frame, or -1 for the still source frame
 *  @return 0 or a negative code. */
int evs_synth_frame_source(const EvsSynth *self, const EvsSynthPlan *plan, int f, int *k);
/** The paste of evs_synth_frame, from evs_synth_frame_source's @p k.
 *  @return 0 or a negative code. */
int evs_synth_frame_paste(EvsSynth *self, EvsImage *frame, int k, const EvsImage *canon,
                          int has_bg);
/** @return the renderer (for full-frame or --onto pasting). */
EvsRenderer *evs_synth_renderer(EvsSynth *self);

#endif
