/* Render-ahead threads for the synthesis run (paper II-C rendering, ahead
 * of the H.264 encoder): one thread plans and draws each canonical face,
 * a second pastes it into its full frame (the carrier's mouth paste: the
 * warp, the membrane solve), and the caller encodes. The stages share
 * only the finished canonical faces and frames, each in a ring of slots,
 * so on two cores the three (and x264's own threads) keep both busy: with
 * the paste on the drawing thread, that thread alone took two thirds of a
 * 30-s run's CPU and set its wall time (docs/benchmarks/synth.md). */
#include "ahead.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* Canonical faces and frames in flight. Two would do if every stage took
 * the same time for every frame; they do not, and with only two each side
 * waited for the other about once a frame (futex wake-ups were 2 % of the
 * run's CPU). */
#define SLOTS 6

struct EvsRenderAhead {
    EvsSynth *s;
    EvsSynthPlan *plan; /* planned here, just ahead of rendering */
    int nframes;
    EvsImage *canon[SLOTS], *frame[SLOTS];
    int source[SLOTS];  /* evs_synth_frame_source of the face in canon[] */
    int key[SLOTS];     /* the carrier frame under frame[], or -1 */
    int rect[SLOTS][4]; /* where frame[] differs from it (x, y, w, h) */
    pthread_mutex_t mu;
    pthread_cond_t cv;
    pthread_t th, tp;
    int started, pasting;
    /* guarded by mu: faces drawn, frames pasted, frames released by the
     * caller; the first error and its message (the caller's to report) */
    int drawn, pasted, used, stop, rc;
    EvsErrorSaved err;
};

/* Record a stage's failure (the first one wins) and wake everyone. */
static void ahead_fail(EvsRenderAhead *a, int rc)
{
    pthread_mutex_lock(&a->mu);
    if (!a->rc) {
        evs_error_save(&a->err);
        a->rc = rc;
    }
    a->stop = 1;
    pthread_cond_broadcast(&a->cv);
    pthread_mutex_unlock(&a->mu);
}

/* Stage 1: plan and draw the canonical faces. */
static void *draw_main(void *arg)
{
    EvsRenderAhead *a = arg;
    for (int f = 0; f < a->nframes; f++) {
        pthread_mutex_lock(&a->mu);
        /* canon[f % SLOTS] is free once the paste of f - SLOTS is done */
        while (!a->stop && f - a->pasted >= SLOTS)
            pthread_cond_wait(&a->cv, &a->mu);
        int stop = a->stop;
        pthread_mutex_unlock(&a->mu);
        if (stop)
            break;
        /* a no-op once frame f is planned */
        int rc = evs_synth_plan_advance(a->s, a->plan, f);
        if (rc >= 0)
            rc = evs_synth_render(a->s, a->canon[f % SLOTS], a->plan, f);
        if (rc >= 0)
            rc = evs_synth_frame_source(a->s, a->plan, f, &a->source[f % SLOTS]);
        if (rc < 0) {
            ahead_fail(a, rc);
            break;
        }
        pthread_mutex_lock(&a->mu);
        a->drawn = f + 1;
        pthread_cond_broadcast(&a->cv);
        pthread_mutex_unlock(&a->mu);
    }
    return NULL;
}

/* Stage 2: paste each face into its frame. */
static void *paste_main(void *arg)
{
    EvsRenderAhead *a = arg;
    for (int f = 0; f < a->nframes; f++) {
        pthread_mutex_lock(&a->mu);
        /* frame[f % SLOTS] is free once the caller released f - SLOTS */
        while (!a->stop && (a->drawn <= f || f - a->used >= SLOTS))
            pthread_cond_wait(&a->cv, &a->mu);
        int stop = a->stop;
        pthread_mutex_unlock(&a->mu);
        if (stop)
            break;
        int k = f % SLOTS;
        /* from its second use a buffer holds a frame: only the face changes */
        int rc = evs_synth_frame_paste(a->s, a->frame[k], a->source[k], a->canon[k], f >= SLOTS);
        if (rc < 0) {
            ahead_fail(a, rc);
            break;
        }
        int *r = a->rect[k];
        a->key[k] = a->source[k];
        if (a->key[k] >= 0)
            evs_renderer_carrier_rect(evs_synth_renderer(a->s), a->key[k], &r[0], &r[1], &r[2],
                                      &r[3]);
        else
            evs_renderer_frame_rect(evs_synth_renderer(a->s), &r[0], &r[1], &r[2], &r[3]);
        pthread_mutex_lock(&a->mu);
        a->pasted = f + 1;
        pthread_cond_broadcast(&a->cv);
        pthread_mutex_unlock(&a->mu);
    }
    return NULL;
}

void evs__ahead_free(EvsRenderAhead **self)
{
    EvsRenderAhead *a = *self;
    if (!a)
        return;
    if (a->started || a->pasting) {
        pthread_mutex_lock(&a->mu);
        a->stop = 1;
        pthread_cond_broadcast(&a->cv);
        pthread_mutex_unlock(&a->mu);
        if (a->started)
            pthread_join(a->th, NULL);
        if (a->pasting)
            pthread_join(a->tp, NULL);
    }
    pthread_mutex_destroy(&a->mu);
    pthread_cond_destroy(&a->cv);
    for (int k = 0; k < SLOTS; k++) {
        evs_image_free(&a->canon[k]);
        evs_image_free(&a->frame[k]);
    }
    free(a);
    *self = NULL;
}

int evs__ahead_new(EvsRenderAhead **out, EvsSynth *synth, const EvsModel *m, EvsSynthPlan *plan)
{
    int rc;
    EvsRenderAhead *a = calloc(1, sizeof(*a));
    *out = NULL;
    if (!a)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    pthread_mutex_init(&a->mu, NULL);
    pthread_cond_init(&a->cv, NULL);
    a->s = synth;
    a->plan = plan;
    a->nframes = plan->nframes;
    for (int k = 0; k < SLOTS; k++)
        if ((rc = evs_image_alloc(&a->canon[k], m->width, m->height, EVS_PIX_RGBF)) < 0 ||
            (rc = evs_image_alloc(&a->frame[k], m->src_width, m->src_height, EVS_PIX_RGB24)) < 0)
            goto end;
    if ((rc = pthread_create(&a->th, NULL, draw_main, a)) != 0) {
        rc = evs_fail(EVS_ERROR(rc), "synth", "cannot start the render thread");
        goto end;
    }
    a->started = 1;
    if ((rc = pthread_create(&a->tp, NULL, paste_main, a)) != 0) {
        rc = evs_fail(EVS_ERROR(rc), "synth", "cannot start the paste thread");
        goto end;
    }
    a->pasting = 1;
end:
    if (rc < 0)
        evs__ahead_free(&a);
    *out = a;
    return rc < 0 ? rc : 0;
}

int evs__ahead_get(EvsRenderAhead *self, int f, const EvsImage **frame)
{
    EvsRenderAhead *a = self;
    pthread_mutex_lock(&a->mu);
    while (a->pasted <= f && a->rc == 0)
        pthread_cond_wait(&a->cv, &a->mu);
    int rc = a->pasted > f ? 0 : a->rc;
    pthread_mutex_unlock(&a->mu);
    if (rc < 0) /* the message was recorded in the failing thread */
        return evs_error_restore(&a->err, rc);
    *frame = a->frame[f % SLOTS];
    return 0;
}

void evs__ahead_changed(const EvsRenderAhead *self, int f, int *key, int *x, int *y, int *w, int *h)
{
    const int *r = self->rect[f % SLOTS];
    *key = self->key[f % SLOTS];
    *x = r[0], *y = r[1], *w = r[2], *h = r[3];
}

void evs__ahead_release(EvsRenderAhead *self, int f)
{
    pthread_mutex_lock(&self->mu);
    self->used = f + 1;
    pthread_cond_broadcast(&self->cv);
    pthread_mutex_unlock(&self->mu);
}
