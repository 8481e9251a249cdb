/* Motion-compensated morph between two real images (dense optical flow
 * both ways, each warped part way, then blended). Part of the synth
 * family; included by evs_synth.h.
 *
 *   EvsMorph *mo = NULL;
 *   evs_morph_new(&mo, w, h);
 *   evs_morph(mo, out, a, b, 0.25f, ka, kb);   // a quarter of the way from a to b
 *   evs_morph_free(&mo);
 */
#ifndef EVS_SYNTH_MORPH_H
#define EVS_SYNTH_MORPH_H

#include "evs_core.h"
#include "evs_vision.h"

/* Blend weight of b at time t: 1/2 + slope (t - 1/2), clamped to [0, 1], so
 * for t below 0.44 or above 0.56 one warped sample is shown alone. On 10
 * held-out GRID s1 clips at alpha 0.1, slope 8 kept 0.942 of the real lip
 * sharpness where 2.5 kept 0.932, for 0.002 of mouth SSIM
 * (docs/EVALUATION.md). */
#define EVS_MORPH_BLEND_SLOPE 8.0f
typedef struct EvsMorph EvsMorph;

/** @param width,height the size of every image given to evs_morph.
 *  @return 0 or a negative code. */
int evs_morph_new(EvsMorph **out, int width, int height);
/** The image a fraction @p t of the way from @p a (t = 0) to @p b (t = 1):
 *  both warped along the flow between them to time t and blended (weight
 *  of b: EVS_MORPH_BLEND_SLOPE). t <= 0 or >= 1 copies a or b. The two flows are
 *  kept for a few pairs under keys (ka, kb) (>= 0; the caller promises
 *  equal keys mean equal images); keys < 0 keep nothing.
 *  @param a,b,out RGBF images of the morph's size @return 0 or < 0. */
int evs_morph(EvsMorph *self, EvsImage *out, const EvsImage *a, const EvsImage *b, float t,
              int64_t ka, int64_t kb);
/** evs_morph of @p a and @p b first moved by the affine maps @p Aa, @p Ab
 *  (moved a at x = a(Aa (x, y, 1)), Aa = [a0 a1 a2; a3 a4 a5]; NULL is the
 *  identity): the flow is computed between the moved images and each
 *  output pixel is resampled once from a or b. The keys must also tell
 *  the maps apart. @return 0 or a negative code. */
int evs_morph_moved(EvsMorph *self, EvsImage *out, const EvsImage *a, const EvsImage *b,
                    const double Aa[6], const double Ab[6], float t, int64_t ka, int64_t kb);
/** @p src moved by the affine map @p A (out(x) = src(A (x, y, 1)),
 *  bicubic; NULL or the identity copies). @return 0 or a negative code. */
int evs_morph_move(EvsMorph *self, EvsImage *out, const EvsImage *src, const double A[6]);
/** Free; sets *self to NULL. */
void evs_morph_free(EvsMorph **self);

#endif
