/* Rendering of synthetic faces (paper II-B eq. 1-2 and the point-spread
 * step of II-C). Part of the synth family; included by evs_synth.h.
 *
 *   EvsRenderOpts ro = {.no_blend = 0};
 *   EvsRenderer *r = NULL;
 *   evs_renderer_new(&r, model, &ro);
 *   evs_renderer_face(r, coeffs, canon);           // canonical RGBF face over the background
 *   evs_renderer_frame(r, canon, frame);           // into the model's full source frame
 *   evs_renderer_free(&r);
 */
#ifndef EVS_SYNTH_RENDER_H
#define EVS_SYNTH_RENDER_H

#include "evs_core.h"
#include "evs_model.h"
#include "evs_vision.h"

typedef struct EvsRenderOpts {
    int no_blend;     /* 1: binary region masks (each pixel to its heaviest
                         region), the paper's PWB baseline */
    double psf_sigma; /* Gaussian blur of the face-boundary pixels (<= 0: 1.0 px) */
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
int evs_renderer_face(EvsRenderer *self, const float *const *coeffs, EvsImage *canon);
/** evs_renderer_face where region r is the blend (1 - t[r]) ca[r] + t[r] cb[r]
 *  (= coeffs[r]) of two vectors with keys ka[r], kb[r]: a key >= 0 says the
 *  vector is the same whenever the key comes again (e.g. the model frame
 *  shown), until evs_renderer_forget. Drawn as the same blend of their
 *  textures, kept in a bounded cache, which U c + m being affine makes
 *  equal up to float rounding. A region with key -1 is reconstructed from
 *  coeffs[r]; ca, cb, t, kb NULL (and ka too, or not) keys one vector per
 *  region, coeffs[r] under ka[r]. */
int evs_renderer_face_blend(EvsRenderer *self, const float *const *coeffs, const float *const *ca,
                            const float *const *cb, const float *t, const int64_t *ka,
                            const int64_t *kb, EvsImage *canon);
/** Drop every keyed texture (the vectors behind the keys changed). */
void evs_renderer_forget(EvsRenderer *self);
/** Paste a canonical face into the model's real source frame (its own
 *  warp), softly masked by the face mask: the full-resolution output.
 *  @param frame RGB24 of src_width x src_height, overwritten
 *  @return 0 or a negative code. */
int evs_renderer_frame(EvsRenderer *self, const EvsImage *canon, EvsImage *frame);
/** evs_renderer_frame into a frame that already holds one of this
 *  renderer's full frames (@p has_bg = 1): only the pasted face pixels are
 *  written, the background copy is skipped. @p has_bg = 0 is
 *  evs_renderer_frame. */
int evs_renderer_frame_update(EvsRenderer *self, const EvsImage *canon, EvsImage *frame,
                              int has_bg);
/** The rectangle of the full frame evs_renderer_frame writes the face into
 *  (outside it every frame is the background). */
void evs_renderer_frame_rect(const EvsRenderer *self, int *x, int *y, int *w, int *h);
/** Paste the mouth region of a canonical face into a video frame through
 *  the tracked warp @p w (--onto), with the feathered mouth mask.
 *  @param frame RGB24 or RGBF, modified in place @return 0 or a negative code. */
int evs_renderer_onto(EvsRenderer *self, const EvsImage *canon, const EvsWarp *w, EvsImage *frame);
/** Free; sets *self to NULL. */
void evs_renderer_free(EvsRenderer **self);

#endif
