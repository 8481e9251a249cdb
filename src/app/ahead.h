/* Private to the app family: frames rendered ahead on two threads, one
 * drawing the canonical faces (evs_synth_render), one pasting them into
 * their frames (evs_synth_frame_paste), so that drawing, pasting and
 * encoding each get a core (docs/benchmarks/synth.md).
 *
 *   EvsRenderAhead *ah = NULL;
 *   evs__ahead_new(&ah, synth, model, plan);
 *   for (f = 0; f < plan->nframes; f++) {
 *       const EvsImage *frame;
 *       if ((rc = evs__ahead_get(ah, f, &frame)) < 0) break;  // message relayed
 *       ... encode frame ...
 *       evs__ahead_release(ah, f);                          // its buffer may be reused
 *   }
 *   evs__ahead_free(&ah);                                     // stops and joins
 */
#ifndef EVS_APP_AHEAD_H
#define EVS_APP_AHEAD_H

#include "evs_synth.h"

typedef struct EvsRenderAhead EvsRenderAhead;

/** Start rendering the full frames of @p plan for @p model (all borrowed;
 *  the caller must not use @p synth or @p plan until evs__ahead_free). A
 *  plan from evs_synth_plan_stream_new is planned on the render thread, each
 *  phone just before its frames. @return 0 or < 0. */
int evs__ahead_new(EvsRenderAhead **out, EvsSynth *synth, const EvsModel *model,
                   EvsSynthPlan *plan);
/** Wait for frame @p f (frames in order, each released before the next
 *  asked for). @return 0, or the render thread's error, its message
 *  recorded in this thread. */
int evs__ahead_get(EvsRenderAhead *self, int f, const EvsImage **frame);
/** What frame @p f (between get and release) is drawn over: *key the
 *  carrier frame (evs_video_writer_add_frame_over's key), or -1 for the
 *  still source frame, and the rectangle outside which it is that picture
 *  unchanged. */
void evs__ahead_changed(const EvsRenderAhead *self, int f, int *key, int *x, int *y, int *w,
                        int *h);
/** The caller is done with frame @p f. */
void evs__ahead_release(EvsRenderAhead *self, int f);
/** Stop the thread (if running), join it and free; sets *self to NULL. */
void evs__ahead_free(EvsRenderAhead **self);

#endif
