/* Internals of the model family shared across its files (not public). */
#ifndef EVS_MODEL_INTERNAL_H
#define EVS_MODEL_INTERNAL_H

#include "evs_media.h"
#include "evs_model.h"

#include <pthread.h>

#define EVS__MAX_REGIONS 16
#define EVS__MAX_RANK 512

/* A set of real samples (evs_model.h): packet i is data[off[i], off[i+1]). */
struct EvsSampleSet {
    int codec, width, height, n;
    uint8_t *extra; /* decoder set-up */
    size_t nextra;
    uint64_t *off; /* n + 1 */
    uint8_t *data;
    size_t size;       /* = off[n] */
    int data_borrowed; /* data points into the model's mapped file */
    /* decoding, behind the lock */
    pthread_mutex_t mu;
    int mu_init;
    EvsFrameDecoder *dec;
    uint8_t *cache;
    int *cache_key;
};

/** Make the lock of a zeroed set. @return 0 or a negative code. */
int evs__samples_init(EvsSampleSet *s);
/** Free what a set owns and zero it. */
void evs__samples_clear(EvsSampleSet *s);

/** Free an array of @p n strings; sets *v to NULL. */
void evs__strv_free(char ***v, int n);
/** Free what a region owns and zero it. */
void evs__region_clear(EvsRegion *r);

/** Fill m->face_mask and m->regions (weights and supports, no appearance)
 *  for the canonical frame m->width x m->height with the detector box
 *  m->face_box, from @p spec: NULL (models/regions/default.tsv), a template
 *  .tsv file, or a directory of PNG masks named <region>.png.
 *  @param feather Gaussian sigma of the seams in canonical pixels (<= 0: auto).
 *  @return 0 or a negative code with the message recorded. */
int evs__regions_make(EvsModel *m, const char *spec, double feather);

/** Rasterise a region template held in memory (used by evs__regions_make
 *  and the tests). Lines: `region kind params...` with kind `ellipse cx cy
 *  rx ry` or `poly x1 y1 x2 y2 ...` in face-box units (0,0 = top-left and
 *  1,1 = bottom-right of the detector box); region `face` defines Pi, later
 *  lines take precedence over earlier ones, and the pixels of Pi claimed by
 *  no named region go to `face` (the rest of the face).
 *  @param ind receives nregions binary indicator images (malloc'ed each).
 *  @return number of regions or a negative code. */
int evs__regions_parse(char names[][16], float **ind, float *face_mask, const char *text,
                       const char *name, int W, int H, const float box[4]);

/** Feather binary, disjoint indicators into weights that sum to Pi exactly.
 *  @param ind nreg W*H indicators, replaced in place by the weights. */
int evs__regions_feather(float **ind, int nreg, const float *face_mask, int W, int H, double sigma);

#endif
