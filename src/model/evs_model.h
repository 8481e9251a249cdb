/* evs model: the person-specific facial appearance model (PSFAM, paper
 * II-B and III-A), its region masks and the versioned model file.
 *
 *   EvsModel *m = NULL;
 *   if ((rc = evs_model_load(&m, "s1.evsm")) < 0) goto end;   // message recorded
 *   const EvsRegion *mouth = &m->regions[m->mouth];
 *   for (int u = 0; u < m->nunits; u++) {
 *       const EvsUnit *un = &m->units[u];                       // one per phone occurrence
 *       const float *c = EVS_MODEL_COEFFS(mouth, un->frame);    // rank floats, eq. 3
 *       evs_model_reconstruct_region(m, tex, m->mouth, c);      // tex = mean + U c (eq. 2)
 *   }
 *   evs_model_render(m, canvas, coeffs_per_region);             // eq. 1 with feathered masks
 *   end: evs_model_free(&m);                                    // m is NULL afterwards
 *
 * Canonical face frame: width x height pixels, row-major. A texture vector of
 * region r holds, for each support pixel pix[i] (= y*width + x), the RGB
 * values in [0,1] at 3*i+0..2. Region weights sum to the binary face mask
 * face_mask exactly at every pixel (smooth seams of Fig. 3).
 *
 * Warps (EvsFrame.warp, source_warp) map canonical to source-image pixels:
 *   x_img = a*x - b*y + tx,   y_img = b*x + a*y + ty     (warp = {a, b, tx, ty})
 * with pixel centres at integer coordinates.
 */
#ifndef EVS_MODEL_H
#define EVS_MODEL_H

#include "evs_core.h"
#include "evs_media.h"

/* Default eigenspace rank of the mouth region (the other regions: 20). At
 * rank 20 a held-out mouth projected on the model keeps 73 % of the real lip
 * box's gradient energy, at 60 85 % (docs/SYNTHESIS.md, "Mouth detail"). */
#define EVS_BUILD_MOUTH_RANK 60
#define EVS_BUILD_RANK 20  /* every other region */
#define EVS_BUILD_BATCH 25 /* frames per eigenspace update */

/* Current model file format version; files with a larger one are refused,
 * and so are version 1 files, which lack the real samples, and version 2
 * files, which lack the per-frame head pose (yaw, pitch). */
#define EVS_MODEL_VERSION 3

/* Codec of the real samples evs build stores (docs/MODEL_FORMAT.md, "Real
 * samples", has the measurements behind the choice). */
#define EVS_MODEL_SAMPLE_CODEC EVS_FRAME_H264
/* Carrier: at most this many whole frames of one recording. */
#define EVS_MODEL_CARRIER_MAX 250

/** Real images stored as independently decodable packets (src/model/samples.c). */
typedef struct EvsSampleSet EvsSampleSet;

typedef struct EvsRegion {
    char name[16]; /* "mouth", "eyes", "face", ... */
    float *weight; /* width*height feathered mask in [0,1] */
    int npix;      /* support size: pixels with weight > 0 */
    int *pix;      /* npix indices into width*height, ascending */
    int dim;       /* 3 * npix */
    int rank;      /* K actually kept (<= requested, <= frames) */
    float *mean;   /* dim: m^r */
    float *basis;  /* dim x rank, column-major, orthonormal columns: U^r */
    float *sv;     /* rank singular values of the centred textures */
    double energy; /* fraction of the centred texture energy kept by rank, in [0,1] */
    float *coeffs; /* rank x nframes, column-major: c_n^r of every kept frame */
} EvsRegion;

/* Column of projected texture coefficients of kept frame n in region R. */
#define EVS_MODEL_COEFFS(R, n) ((R)->coeffs + (size_t)(n) * (size_t)(R)->rank)

/* One kept (tracked, not lost) frame of the corpus. */
typedef struct EvsFrame {
    int clip;       /* index into clip_names */
    int index;      /* 0-based frame number within its video */
    double time;    /* presentation time in seconds within its video */
    float warp[4];  /* canonical -> source image: a, b, tx, ty */
    float residual; /* tracking residual (RMS over the face, [0,1] units) */
    float yaw;      /* out-of-plane head turn, degrees, + nose to image right (evs_pose_estimate) */
    float pitch;    /* nod, degrees from the model's first kept frame, + looking down */
    int phone;      /* index into phone_names covering the frame, -1 when unlabelled */
    int viseme;     /* viseme class covering the frame, -1 when unlabelled */
    int segment;    /* index into segments, -1 when unlabelled */
} EvsFrame;

/* One phone occurrence in the labels of a clip. */
typedef struct EvsSegment {
    int clip;
    double start, end; /* seconds */
    int phone;         /* index into phone_names */
    int viseme;        /* class id of the phone set */
    int first, last;   /* kept frames covered [first, last], -1 when none kept */
} EvsSegment;

/* A real visual unit: one per phone occurrence that has a kept frame. By
 * default the frame at the middle of the phone (the kept frame whose time
 * is nearest (start+end)/2). */
typedef struct EvsUnit {
    int frame;   /* kept frame index */
    int segment; /* phone occurrence */
    int phone;
    int viseme;
} EvsUnit;

typedef struct EvsModel {
    int version;
    int width, height;         /* canonical face frame */
    float face_box[4];         /* detector face box in canonical coordinates: x, y, w, h */
    double fps;                /* corpus frame rate */
    int src_width, src_height; /* resolution of the corpus videos */

    int nregions;
    EvsRegion *regions;
    int mouth;           /* index of the mouth (with jaw and chin) region */
    float *face_mask;    /* Pi: width*height, values in {0,1} */
    uint8_t *background; /* RGB24 width*height*3: canonical-frame background: source_frame warped to
                            the canonical frame */
    uint8_t *source_frame; /* RGB24 src_width*src_height*3: one real corpus frame ... */
    float source_warp[4];  /* ... and its warp, for full-frame output */

    int nframes; /* kept frames */
    EvsFrame *frames;
    /* Real pixels: samples[n] is kept frame n's registered canonical crop
     * (width x height); the carrier holds whole source frames
     * (src_width x src_height) of kept frames carrier_frame[0..ncarrier),
     * consecutive frames of one recording, for output with a moving head. */
    EvsSampleSet *samples;
    EvsSampleSet *carrier;
    int ncarrier;
    int *carrier_frame;
    int nsegments;
    EvsSegment *segments;
    int nunits;
    EvsUnit *units;

    char phoneset[32]; /* phone set name, "" when unlabelled */
    int nvisemes;
    char **viseme_names; /* nvisemes */
    int nphones;
    char **phone_names; /* nphones distinct phone symbols seen */

    int nclips;
    char **clip_names; /* base names, e.g. "bbaf2n" */
    int *clip_frames;  /* frames decoded per clip */
    int *clip_lost;    /* frames lost (excluded) per clip */
    int lost_frames;   /* total lost */
    /* the speaker's audio-to-viseme model (evs_avmodel_load_buffer), or NULL:
     * optional section AVIS, written when the corpus had audio and labels */
    unsigned char *avis;
    size_t navis;
    /* the mapped model file the samples' packets point into (evs_model_load
     * keeps it rather than copying them), or NULL */
    const void *map;
    size_t map_len;
} EvsModel;

/** Read a model file. Refuses a truncated file, a bad section CRC, a newer
 *  format version or missing required sections, with a message.
 *  @param path model file @param out receives the model
 *  @return 0 or a negative EVS_ERR_* code */
int evs_model_load(EvsModel **out, const char *path);
/** Parse a model file held in memory (what evs_model_load uses).
 *  @param data bytes @param size their count @param name used in messages
 *  @param out receives the model @return 0 or a negative code */
int evs_model_load_buffer(EvsModel **out, const void *data, size_t size, const char *name);
/** Write the model atomically (temporary file + rename).
 *  @param self model @param path destination @return 0 or a negative code */
int evs_model_save(const EvsModel *self, const char *path);
/** Check internal consistency (sizes, indices, mask sums).
 *  @param self model @param name used in messages @return 0 or EVS_ERR_FORMAT */
int evs_model_validate(const EvsModel *self, const char *name);
/** Free the model and everything it owns; sets *self to NULL. */
void evs_model_free(EvsModel **self);

/** Texture of region @p r from coefficients (eq. 2): out = mean + U c.
 *  @param self model @param r region @param c rank coefficients
 *  @param out dim floats @return 0 or EVS_ERR_INVAL */
int evs_model_reconstruct_region(const EvsModel *self, float *out, int r, const float *c);
/** Coefficients of a texture (eq. 3 column): c = U^T (tex - mean).
 *  @param self model @param r region @param tex dim floats @param c rank floats out
 *  @return 0 or EVS_ERR_INVAL */
int evs_model_project_region(const EvsModel *self, float *c, int r, const float *tex);
/** Gather the texture vector of region @p self (its support pixels' RGB, the
 *  layout above) from a canonical frame.
 *  @param tex receives self->dim floats @param canon RGBF, model width x height */
void evs_region_gather(const EvsRegion *self, float *tex, const EvsImage *canon);
/** Coefficients of region @p r of a registered canonical image (its texture
 *  read at the region's support, then eq. 3).
 *  @param canon RGBF image of width x height @param c rank floats out
 *  @return 0 or EVS_ERR_INVAL */
int evs_model_project_image(const EvsModel *self, float *c, int r, const EvsImage *canon);
/** Compose a canonical-frame image (eq. 1): sum over regions of weight *
 *  reconstructed texture, plus (1 - Pi) * background.
 *  @param self model @param coeffs coeffs[r] is region r's rank coefficients
 *  @param out RGBF image of width x height, overwritten @return 0 or EVS_ERR_INVAL
 *  Eq. 1 without the renderer's caches; only the tests call it. */
int evs_model_render(const EvsModel *self, EvsImage *out, const float *const *coeffs);
/** @return the region index named @p name, or -1.
 *  Public for the tests and callers that name a region ("mouth"). */
int evs_model_region_find(const EvsModel *self, const char *name);

/* ------------------------------------------------------------ building */

typedef struct EvsBuildOpts {
    const char *labels;     /* label file or directory matched by base name; NULL: none */
    const char *phoneset;   /* NULL: the one the labels imply (GRID/aligned: "arpabet") */
    const char *regions;    /* NULL: models/regions/default.tsv; a .tsv template,
                               a template name in models/regions/, or a directory
                               of <region>.png masks at the canonical frame size */
    const char *report;     /* directory for the report, NULL: none */
    int rank;               /* K per region (default 20) */
    int mouth_rank;         /* K of the mouth region (default EVS_BUILD_MOUTH_RANK;
                               0: rank). The mouth carries the speech: teeth, the
                               dark opening and the lip edges need more directions
                               than the rest of the face (docs/SYNTHESIS.md,
                               "Mouth detail") */
    int batch;              /* frames per eigenspace update (default 25) */
    int max_pixels;         /* canonical frame cap (0: 320x240) */
    double seq_fps;         /* frame rate of image sequences (0: 25) */
    double feather;         /* seam blur sigma in canonical pixels (0: 3 % of the face box) */
    const char *transcript; /* with no labels: transcript file, or directory of them
                               matched by base name, force-aligned to each clip */
    int self_label;         /* with no labels or transcript: recognise each clip's speech */
    int require_units;      /* a build that ends with no units is an error */
} EvsBuildOpts;

/** Fill @p o with the defaults above. */
void evs_build_opts_default(EvsBuildOpts *o);
/** Build a PSFAM from videos of one person (paper III-A): detect, track and
 *  learn the region eigenspaces in one pass, then project every kept frame
 *  onto the final bases; label frames with phones and visemes and pick one
 *  unit per phone occurrence (the frame holding the phone's midpoint).
 *  Lost frames are excluded and reported.
 *  @param videos paths @param nvideos count @param opts NULL for defaults
 *  @param out receives the model @return 0 or a negative code */
int evs_model_build_new(EvsModel **out, const char *const *videos, int nvideos,
                        const EvsBuildOpts *opts);

/* ---------------------------------------------------------------- pose */

/* A tracking residual above this says a frame is not well registered
 * (head turned out of the image plane, failed alignment). The 60 bundled
 * GRID s1 clips, frontal throughout, have a mean of 0.048 and a 95th
 * percentile of 0.081; a model whose mean is above that is warned about. */
#define EVS_MODEL_RESIDUAL_HIGH 0.08

typedef struct EvsPoseStats {
    double residual_mean, residual_p95, residual_max;
    int high;                  /* frames with residual above EVS_MODEL_RESIDUAL_HIGH */
    double roll_lo, roll_hi;   /* in-plane rotation, degrees from the median (2nd, 98th pct) */
    double scale_lo, scale_hi; /* warp scale over the median (2nd, 98th percentile) */
    double yaw_lo, yaw_hi;     /* head turn, degrees (2nd, 98th percentile; not from the median) */
    double pitch_lo, pitch_hi; /* nod, degrees from the median (2nd, 98th percentile) */
} EvsPoseStats;

/** Pose range of the kept frames (tracking residual, in-plane roll and
 *  scale of the warps). @return 0 or EVS_ERR_NOMEM. */
int evs_model_pose_stats(const EvsModel *self, EvsPoseStats *st);
/** One warning line (domain @p domain) when the mean residual is above
 *  EVS_MODEL_RESIDUAL_HIGH. */
void evs_model_pose_warn(const EvsModel *self, const char *domain);

/* Depth of the nose in front of the eyes and brows, in face-box widths:
 * the parallax between the two over a head turn of angle t is this depth
 * times sin t. Anthropometric (about 4 cm on a 16-cm detector box), not
 * fitted; it sets the scale of the degrees, not their sign or order. */
#define EVS_POSE_DEPTH 0.25
/* Largest shift searched between two bands, in face-box widths (+-0.12
 * is a parallax of about 29 degrees at EVS_POSE_DEPTH; a band's mirror
 * axis is searched over twice that). */
#define EVS_POSE_SEARCH 0.12

/** Out-of-plane head pose of a registered face image (a canonical crop, or
 *  any image with @p box the face's detector box), from the parallax of
 *  the nose against the eyes (the similarity warp of tracking carries no
 *  yaw or pitch). Yaw: the mirror-symmetry axis of the nose band against
 *  that of the eye band, absolute (0 for a face symmetric about one
 *  column); positive when the nose moves to image right. Pitch: the
 *  vertical shift of the nose band against that of the eye band between
 *  @p face and @p ref (the same person's reference crop, e.g. the model's
 *  first frame), so relative to @p ref; positive looking down; 0 without
 *  a reference. Both in degrees, asin(parallax / (EVS_POSE_DEPTH box w)).
 *  @param face RGB24 or RGBF @param box x, y, w, h in @p face's pixels
 *  @param ref NULL, or an image of @p face's size
 *  @return 0 or a negative code (EVS_ERR_INVAL, EVS_ERR_NOMEM). */
int evs_pose_estimate(float *yaw, float *pitch, const EvsImage *face, const float box[4],
                      const EvsImage *ref);
/** Replace every kept frame's yaw and pitch by the median of its own and
 *  its two neighbours' in the same video (consecutive frame indices): a
 *  head turns smoothly at video rates, and a single-frame miss of the
 *  mirror match (a jump to another correlation peak) is removed. */
void evs_model_pose_smooth(EvsModel *self);

/* ------------------------------------------------------ real samples */

/** @return the number of samples in @p self (0 for NULL). */
int evs_samples_count(const EvsSampleSet *self);
/** @return the bytes the set takes in a model file (0 for NULL). */
size_t evs_samples_bytes(const EvsSampleSet *self);
/** Decode sample @p i into preallocated RGB24 @p out of the set's size.
 *  Thread-safe; recently decoded samples come from a cache.
 *  @return 0 or a negative code */
int evs_samples_read(const EvsSampleSet *self, EvsImage *out, int i);
void evs_samples_free(EvsSampleSet **self);

/** Collects samples in order (evs build). */
typedef struct EvsSampleWriter EvsSampleWriter;
/** @param codec EVS_FRAME_FFV1 or EVS_FRAME_H264 @param quality H.264 CRF
 *  (<= 0: default) @return 0 or a negative code */
int evs_sample_writer_new(EvsSampleWriter **out, int codec, int width, int height, int quality);
/** Append one RGB24 or RGBF image of the writer's size. @return 0 or < 0 */
int evs_sample_writer_add(EvsSampleWriter *self, const EvsImage *img);
/** Hand over the set and free the writer (*self NULL). @return 0 or < 0 */
int evs_sample_writer_finish(EvsSampleWriter **self, EvsSampleSet **out);
void evs_sample_writer_free(EvsSampleWriter **self);

/** Units per viseme class. @param counts nvisemes ints out. */
void evs_model_unit_counts(const EvsModel *self, int *counts);

#endif
