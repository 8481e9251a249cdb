/* State shared by the corpus builder (build.c) and its report (report.c). */
#ifndef EVS_BUILD_INTERNAL_H
#define EVS_BUILD_INTERNAL_H

#include "evs_linalg.h"
#include "evs_model.h"
#include "evs_phon.h"
#include "evs_track.h"
#include "model_internal.h"

typedef struct EvsClip {
    const char *path;
    char name[256];        /* base name, matched against label files */
    char label_path[4096]; /* "" when none */
    EvsLabels *words;      /* word-level labels awaiting alignment */
    char *transcript;      /* text to force-align over the whole clip, or NULL */
    int recognise;         /* label from the clip's own speech */
    EvsLabels *phones;     /* phone-level labels, NULL when none */
    int *classes;          /* viseme class per label */
    int *phone_id;         /* model phone index per label */
    int nframes, lost;
    double duration;
} EvsClip;

typedef struct EvsReport EvsReport;
typedef struct EvsLearner EvsLearner;
typedef struct EvsAlignWorker EvsAlignWorker;
typedef struct EvsBuilder EvsBuilder;

struct EvsBuilder {
    EvsBuildOpts o;
    EvsModel *m;
    EvsClip *clips;
    int nclips;
    int64_t total_frames; /* from the containers, for the progress bar */
    EvsPhoneSet *ps;
    EvsTracker *tracker;
    EvsFaceGeom geom;
    int have_geom;
    EvsIsvd *isvd[EVS__MAX_REGIONS];
    EvsMat *batch[EVS__MAX_REGIONS]; /* dim x batch textures */
    int nbatch;
    EvsImage *canon;    /* RGBF canonical frame */
    EvsImage *pose_ref; /* the first kept frame's canon, the reference of pitch */
    float *tex;         /* one region's texture, for evs_region_gather */
    int capframes;
    /* Every decoded frame, kept or lost, for the report. */
    float *all_resid;
    float *all_warp; /* 4 per frame */
    unsigned char *all_lost;
    int *all_clip;
    int nall, capall;
    int missing_labels, unlabelled_frames, missing_visemes;
    double seconds_track, seconds_project, seconds_align_wait, seconds_avmodel;
    /* Called for every frame decoded in the second pass when reporting. */
    void (*report_frame)(EvsBuilder *b, int clip, int index, const EvsImage *frame);
    EvsReport *report;
    EvsLearner *learner;
    EvsAlignWorker *aligner;
};

/** Start the learner thread (after the regions are known). */
int evs__learner_start(EvsBuilder *b);
/** Hand the filled batch (b->batch, b->nbatch columns) to the learner and
 *  give tracking an empty buffer. @return 0 or the learner's error. */
int evs__learner_submit(EvsBuilder *b);
/** Learn what is left, stop and join the thread. Safe when not started. */
int evs__learner_finish(EvsBuilder *b);
/** Align the clips with word labels (cl->words -> cl->phones) on a thread. */
int evs__aligner_start(EvsBuilder *b);
/** @return 1 when the aligner has already failed. */
int evs__aligner_failed(const EvsBuilder *b);
/** Wait for the aligner. @return 0 or its error, relayed to this thread. */
int evs__aligner_join(EvsBuilder *b);

/** Create the report directory and hook the second pass. */
int evs__report_begin(EvsBuilder *b);
/** Choose the contact-sheet frames after the first pass (needs b->nall). */
void evs__report_arm(EvsBuilder *b);
/** Write the PNGs and stats.json. */
int evs__report_finish(EvsBuilder *b);
void evs__report_free(EvsBuilder *b);

#endif
