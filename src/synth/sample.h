/* Drawing regions from the model's real samples: a trajectory point
 * (a, b, t) is the morph of real frames a and b (morph.h), with the
 * per-recording registration and appearance correction applied in pixel
 * space. Private to the synth family.
 *
 *   EvsSampleRenderer *sr = NULL;
 *   evs_sample_renderer_new(&sr, model, off);
 *   evs_sample_renderer_region(sr, tex[r], r, &traj[r][f], app[r], look);
 *   evs_renderer_face_textures(renderer, canon, tex);
 */
#ifndef EVS_SYNTH_SAMPLE_H
#define EVS_SYNTH_SAMPLE_H

#include "evs_synth.h"

typedef struct EvsSampleRenderer EvsSampleRenderer;

/** @param model borrowed, with real samples @param off off[r]: region r's
 *  appearance offset of every recording (rank x nclips, column c = clip c;
 *  borrowed), the coefficient offsets the synthesiser removes per
 *  recording. @return 0 or a negative code. */
int evs_sample_renderer_new(EvsSampleRenderer **out, const EvsModel *model,
                            const float *const *off);
/** Region @p r of trajectory point @p p from real pixels: the samples of
 *  model frames p->a and p->b, each moved by its recording's registration
 *  G_c and morphed at p->t, plus the appearance correction
 *  D_c = smooth(M_app - M_c o G_c) of each frame's recording c (weights
 *  1 - t and t). M_app = m + U app and M_c = m + U off_c are the target's
 *  and the recording's mean faces rebuilt from the coefficient offsets;
 *  G_c is the shift that registers M_c onto M_app (fitted on the
 *  region's core), so a sample sits where the target's face does, and
 *  D_c is the low frequencies of the change of lighting left after the
 *  move. Both are exactly the identity and zero where app equals the
 *  recording's offset, so a model of one recording shows its
 *  samples unchanged. @p look identifies @p app (a new value drops the
 *  maps and corrections kept for the old one).
 *  @param tex 3 npix floats out, the layout of evs_model_reconstruct_region
 *  @return 0 or a negative code. */
int evs_sample_renderer_region(EvsSampleRenderer *self, float *tex, int r, const EvsTrajPoint *p,
                               const float *app, unsigned look);
/** Free; sets *self to NULL. */
void evs_sample_renderer_free(EvsSampleRenderer **self);

#endif
