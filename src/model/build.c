/* Building the PSFAM from a corpus (paper III-A, eqs. 2-3): one causal pass
 * tracks every video and feeds the registered region textures to one
 * incremental SVD per region; a second pass re-decodes, re-warps with the
 * stored warps and projects each kept frame onto the final bases. Frames are
 * then tied to phones and viseme classes, one unit per phone occurrence. */
#include "evs_linalg.h"
#include "evs_media.h"
#include "evs_model.h"
#include "evs_phon.h"
#include "evs_track.h"
#include "evs_vision.h"
#include "model_internal.h"
#include "build_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>
#include <sys/stat.h>
#include <time.h>

/* Extra directions kept inside the incremental SVD beyond K, so that
 * truncating after every batch does not bias the final K directions. */
#define ISVD_EXTRA 10
/* Frames tried for the first detection of a video before giving up. */
#define MAX_DETECT_TRIES 50

void evs_build_opts_default(EvsBuildOpts *o)
{
    memset(o, 0, sizeof(*o));
    o->rank = EVS_BUILD_RANK;
    o->mouth_rank = EVS_BUILD_MOUTH_RANK;
    o->batch = EVS_BUILD_BATCH;
}

/* Rank asked for region r: the mouth may have its own (--mouth-rank). */
static int region_rank(const EvsBuilder *b, int r)
{
    return r == b->m->mouth && b->o.mouth_rank > 0 ? b->o.mouth_rank : b->o.rank;
}

static int intern(char ***names, int *n, const char *s)
{
    for (int i = 0; i < *n; i++)
        if (!strcmp((*names)[i], s))
            return i;
    char **v = realloc(*names, sizeof(char *) * (size_t)(*n + 1));
    if (!v)
        return evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
    *names = v;
    if (!(v[*n] = strdup(s)))
        return evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
    return (*n)++;
}

/* ------------------------------------------------------------ labels */

/* The transcript of every clip: one file for one video, or a directory
 * searched by base name ("bbaf2n.txt"). */
static int match_transcripts(EvsBuilder *b)
{
    const char *spec = b->o.transcript;
    struct stat st;
    int rc, found = 0;
    if (stat(spec, &st) != 0)
        return evs_fail(EVS_ERROR(errno), "build", "%s: %s", spec, strerror(errno));
    for (int c = 0; c < b->nclips; c++) {
        EvsClip *cl = &b->clips[c];
        char path[4096];
        if (S_ISDIR(st.st_mode))
            snprintf(path, sizeof(path), "%s/%s.txt", spec, cl->name);
        else if (b->nclips == 1)
            snprintf(path, sizeof(path), "%s", spec);
        else
            return evs_fail(EVS_ERR_USAGE, "build",
                            "%s: one transcript file for %d videos; give a directory of "
                            "<name>.txt files",
                            spec, b->nclips);
        if (access(path, R_OK) != 0)
            continue;
        size_t n;
        if ((rc = evs_file_load(&cl->transcript, &n, path, "build")) < 0 ||
            (rc = evs_transcript_check(cl->transcript, n, path)) < 0)
            return rc;
        for (char *p = cl->transcript; *p; p++)
            if (*p == '\n' || *p == '\r' || *p == '\t')
                *p = ' ';
        found++;
    }
    if (!found)
        return evs_fail(EVS_ERR_NOTFOUND, "build",
                        "%s: no transcript <name>.txt for any video (e.g. %s)", spec,
                        b->clips[0].name);
    if (found < b->nclips)
        evs_warn("build", "transcripts missing for %d of %d videos: their frames get no phone",
                 b->nclips - found, b->nclips);
    return 0;
}

/* Find the label file of every clip: a directory is searched for a file of
 * the same base name (any extension; evs_dir_find_base's tie rule); a single
 * file serves one video, or the video with its base name. */
static int match_labels(EvsBuilder *b)
{
    const char *spec = b->o.labels;
    struct stat st;
    int rc = 0, missing = 0;
    if (!spec && b->o.transcript)
        return match_transcripts(b);
    if (!spec) {
        for (int c = 0; c < b->nclips; c++)
            b->clips[c].recognise = b->o.self_label;
        return 0;
    }
    if (stat(spec, &st) != 0)
        return evs_fail(EVS_ERROR(errno), "build", "%s: %s", spec, strerror(errno));
    int isdir = S_ISDIR(st.st_mode);
    for (int c = 0; c < b->nclips; c++) {
        EvsClip *cl = &b->clips[c];
        if (!isdir) {
            char bn[256];
            evs_path_base(bn, sizeof(bn), spec);
            if (b->nclips == 1 || !strcmp(bn, cl->name))
                snprintf(cl->label_path, sizeof(cl->label_path), "%s", spec);
        } else {
            int found = evs_dir_find_base(cl->label_path, sizeof(cl->label_path), spec, cl->name);
            if (found < 0)
                return found;
        }
        if (!cl->label_path[0])
            missing++;
    }
    if (missing == b->nclips) {
        rc = evs_fail(EVS_ERR_NOTFOUND, "build",
                      "%s: no label file matches any video by base name (e.g. %s)", spec,
                      b->clips[0].name);
    } else if (missing) {
        char list[512] = "";
        for (int c = 0, k = 0; c < b->nclips && k < 5; c++)
            if (!b->clips[c].label_path[0]) {
                size_t l = strlen(list);
                snprintf(list + l, sizeof(list) - l, "%s%.64s", k ? ", " : "", b->clips[c].name);
                k++;
            }
        evs_warn("build",
                 "labels missing for %d of %d videos (%s%s): their frames get no "
                 "phone and yield no units",
                 missing, b->nclips, list, missing > 5 ? ", ..." : "");
    }
    b->missing_labels = missing;
    return rc;
}

/* Read the labels of every clip; word-level ones wait for the aligner. */
static int read_labels(EvsBuilder *b)
{
    int rc = 0;
    for (int c = 0; c < b->nclips; c++) {
        EvsClip *cl = &b->clips[c];
        EvsLabels *lab = NULL;
        if (!cl->label_path[0])
            continue;
        if ((rc = evs_labels_load(&lab, cl->label_path, NULL)) < 0)
            return rc;
        /* Rhubarb mouth cues: each shape as an ARPAbet phone of its class,
         * so the model has the classes any phone labels map to. */
        if (!b->o.phoneset && !strcasecmp(lab->phoneset, "rhubarb")) {
            EvsLabels *ph = NULL;
            rc = evs_labels_from_cues_new(&ph, lab, "arpabet");
            evs_labels_free(&lab);
            if (rc < 0)
                return rc;
            lab = ph;
        }
        if (lab->level == EVS_LEVEL_WORD)
            cl->words = lab;
        else
            cl->phones = lab;
    }
    return 0;
}

/* Map every clip's phones to the phone set's viseme classes. */
static int map_labels(EvsBuilder *b)
{
    int rc = 0;
    for (int c = 0; c < b->nclips; c++) {
        EvsClip *cl = &b->clips[c];
        EvsLabels *lab = cl->phones;
        if (!lab || cl->classes)
            continue; /* none, or mapped before the aligner finished */
        if (!b->ps) {
            const char *name = b->o.phoneset ? b->o.phoneset : lab->phoneset;
            if (!name || !*name)
                return evs_fail(EVS_ERR_FORMAT, "build",
                                "%s: cannot tell the phone set of the labels; give --phoneset",
                                cl->label_path);
            if ((rc = evs_phoneset_load(&b->ps, name)) < 0)
                return rc;
        }
        if (!(cl->classes = malloc(sizeof(int) * (size_t)(lab->n + 1))) ||
            !(cl->phone_id = malloc(sizeof(int) * (size_t)(lab->n + 1))))
            return evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
        if ((rc = evs_labels_to_visemes(cl->classes, lab, b->ps, NULL)) < 0)
            return rc;
        for (int i = 0; i < lab->n; i++)
            if ((rc = cl->phone_id[i] = intern(&b->m->phone_names, &b->m->nphones, lab->v[i].sym)) <
                0)
                return rc;
    }
    return 0;
}

/* ------------------------------------------------------------ textures */

/* Region texture into column @p t of a double batch (the SVD's type). */
static void extract(EvsBuilder *b, const EvsRegion *R, double *t)
{
    evs_region_gather(R, b->tex, b->canon);
    for (int i = 0; i < R->dim; i++)
        t[i] = b->tex[i];
}

static int add_all(EvsBuilder *b, float resid, int lost, int clip, const EvsWarp *w)
{
    if (b->nall == b->capall) {
        /* Four parallel arrays: each grows from the same capacity to the same. */
        int need = b->nall + 1, c1 = b->capall, c2 = c1, c3 = c1, c4 = c1, rc;
        if ((rc = EVS_ARRAY_GROW(b->all_resid, c1, need)) < 0 ||
            (rc = EVS_ARRAY_GROW(b->all_lost, c2, need)) < 0 ||
            (rc = EVS_ARRAY_GROW(b->all_clip, c3, need)) < 0 ||
            (rc = evs__array_grow(&b->all_warp, &c4, need, 4 * sizeof(float))) < 0)
            return rc;
        b->capall = c1;
    }
    b->all_resid[b->nall] = resid;
    b->all_lost[b->nall] = (unsigned char)lost;
    b->all_clip[b->nall] = clip;
    float *o = b->all_warp + 4 * (size_t)b->nall;
    o[0] = w ? (float)w->a : 0, o[1] = w ? (float)w->b : 0;
    o[2] = w ? (float)w->tx : 0, o[3] = w ? (float)w->ty : 0;
    b->nall++;
    return 0;
}

static int add_frame(EvsBuilder *b, const EvsFrame *f)
{
    EvsModel *m = b->m;
    int rc = EVS_ARRAY_GROW(m->frames, b->capframes, m->nframes + 1);
    if (rc < 0)
        return rc;
    m->frames[m->nframes++] = *f;
    return 0;
}

/* The first video fixes the canonical frame of the whole model, so a false
 * detection there (e.g. on the grey, partly decoded frames of an MPEG stream
 * that starts without a key frame, as GRID s1 sran9s does) would misplace
 * every region. Tracking starts at the first frame whose detection the next
 * frame confirms (same size and place within 10 %). */
static int find_start(EvsBuilder *b, const char *path, int *start)
{
    EvsVideoReader *rd = NULL;
    EvsImage *f = NULL;
    EvsRect prev = {0, 0, 0, 0};
    double pts;
    int rc, idx = 0, have = 0;
    *start = -1;
    if ((rc = evs_video_open(&rd, path, b->o.seq_fps)) < 0)
        return rc;
    while (idx < MAX_DETECT_TRIES && (rc = evs_video_read(rd, &f, &pts, EVS_PIX_RGB24)) > 0) {
        EvsRect box;
        rc = evs_face_detect(&box, f);
        if (rc == EVS_ERR_NOFACE) {
            evs_error_clear();
            have = 0;
        } else if (rc < 0) {
            goto end;
        } else {
            double tol = 0.1 * prev.w;
            if (have && fabs(box.w - prev.w) <= tol &&
                hypot(box.x + box.w / 2 - prev.x - prev.w / 2,
                      box.y + box.h / 2 - prev.y - prev.h / 2) <= tol) {
                *start = idx - 1;
                break;
            }
            prev = box;
            have = 1;
        }
        idx++;
    }
    if (rc < 0)
        goto end;
    if (*start < 0 && have && idx < MAX_DETECT_TRIES)
        *start = idx - 1; /* a detection on the very last frame: nothing to confirm it */
    rc = *start < 0 ? evs_fail(EVS_ERR_NOFACE, "build",
                               "%s: no face found (confirmed on two consecutive frames) in "
                               "the first %d frames",
                               path, idx)
                    : 0;
end:
    evs_video_free(&rd);
    return rc;
}

/* First detection of a video: the frames before it are lost. */
static int init_tracker(EvsBuilder *b, const EvsImage *f)
{
    int rc;
    if (!b->have_geom) {
        rc = evs_tracker_init(b->tracker, f, NULL, NULL);
        if (rc < 0)
            return rc;
        b->geom = *evs_tracker_geom(b->tracker);
        b->have_geom = 1;
        return 0;
    }
    /* Later videos keep the first video's canonical frame (so the regions
     * stay put) and the tracker's learnt appearance, re-placed by the
     * detector on their first frame. */
    return evs_tracker_restart(b->tracker, f, NULL);
}

static int setup_model(EvsBuilder *b)
{
    EvsModel *m = b->m;
    int rc;
    m->width = b->geom.canon_w;
    m->height = b->geom.canon_h;
    m->face_box[0] = (float)b->geom.box.x;
    m->face_box[1] = (float)b->geom.box.y;
    m->face_box[2] = (float)b->geom.box.w;
    m->face_box[3] = (float)b->geom.box.h;
    if ((rc = evs__regions_make(m, b->o.regions, b->o.feather)) < 0)
        return rc;
    if ((rc = evs_image_alloc(&b->canon, m->width, m->height, EVS_PIX_RGBF)) < 0)
        return rc;
    int maxdim = 0;
    for (int r = 0; r < m->nregions; r++)
        maxdim = m->regions[r].dim > maxdim ? m->regions[r].dim : maxdim;
    if (!(b->tex = malloc(sizeof(float) * (size_t)maxdim)))
        return evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
    for (int r = 0; r < m->nregions; r++) {
        int dim = m->regions[r].dim, want = region_rank(b, r) + ISVD_EXTRA;
        if (want > dim)
            want = dim;
        if ((rc = evs_isvd_new(&b->isvd[r], dim, want, 1.0)) < 0 ||
            (rc = evs_mat_new(&b->batch[r], dim, b->o.batch)) < 0)
            return rc;
    }
    evs_info("canonical face frame %dx%d, face box %.0fx%.0f at (%.0f, %.0f); regions:\n", m->width,
             m->height, b->geom.box.w, b->geom.box.h, b->geom.box.x, b->geom.box.y);
    for (int r = 0; r < m->nregions; r++)
        evs_info("  %-8s %6d pixels\n", m->regions[r].name, m->regions[r].npix);
    return 0;
}

/* Pass 1: track and learn. */
static int pass_track(EvsBuilder *b)
{
    int rc = 0;
    EvsVideoReader *rd = NULL;
    EvsImage *f = NULL;
    EvsTrackerOpts to;
    evs_tracker_opts_default(&to);
    to.max_pixels = b->o.max_pixels;
    EvsProgress *pg = evs_progress_new("tracking", b->total_frames);
    int64_t done = 0;
    for (int c = 0; c < b->nclips; c++) {
        EvsClip *cl = &b->clips[c];
        double pts, t0 = 0;
        int inited = 0, idx = 0, start = 0;
        if (!b->have_geom && (rc = find_start(b, cl->path, &start)) < 0)
            goto end;
        if (evs__aligner_failed(b)) {
            rc = evs__aligner_join(b);
            goto end;
        }
        if (!b->tracker && (rc = evs_tracker_new(&b->tracker, &to)) < 0)
            goto end;
        if ((rc = evs_video_open(&rd, cl->path, b->o.seq_fps)) < 0)
            goto end;
        while ((rc = evs_video_read(rd, &f, &pts, EVS_PIX_RGB24)) > 0) {
            EvsTrackResult tr = {0};
            if (idx == 0)
                t0 = pts;
            if (!inited) {
                rc = idx < start              ? EVS_ERR_NOFACE
                     : idx < MAX_DETECT_TRIES ? init_tracker(b, f)
                                              : EVS_ERR_NOFACE;
                if (rc == EVS_ERR_NOFACE) {
                    evs_error_clear();
                    if (idx >= MAX_DETECT_TRIES) {
                        rc = evs_fail(EVS_ERR_NOFACE, "build",
                                      "%s: no face found in the first %d frames", cl->path,
                                      MAX_DETECT_TRIES);
                        goto end;
                    }
                    cl->lost++;
                    if ((rc = add_all(b, NAN, 1, c, NULL)) < 0)
                        goto end;
                    idx++;
                    continue;
                }
                if (rc < 0)
                    goto end;
                inited = 1;
                if (!b->m->regions &&
                    ((rc = setup_model(b)) < 0 || (rc = evs__learner_start(b)) < 0))
                    goto end;
            }
            if ((rc = evs_tracker_step(b->tracker, &tr, f)) < 0)
                goto end;
            if ((rc = add_all(b, (float)tr.residual, tr.lost, c, &tr.warp)) < 0)
                goto end;
            if (tr.lost) {
                cl->lost++;
            } else {
                EvsFrame fr = {.clip = c,
                               .index = idx,
                               .time = pts - t0,
                               .warp = {(float)tr.warp.a, (float)tr.warp.b, (float)tr.warp.tx,
                                        (float)tr.warp.ty},
                               .residual = (float)tr.residual,
                               .phone = -1,
                               .viseme = -1,
                               .segment = -1};
                if ((rc = evs_warp_image(b->canon, f, &tr.warp)) < 0)
                    goto end;
                /* out-of-plane pose, which the similarity warp cannot hold,
                 * measured on the registered face; pitch against the first
                 * kept frame's */
                if (!b->pose_ref &&
                    (rc = evs_image_convert_new(&b->pose_ref, b->canon, EVS_PIX_RGBF)) < 0)
                    goto end;
                if ((rc = evs_pose_estimate(&fr.yaw, &fr.pitch, b->canon, b->m->face_box,
                                            b->pose_ref)) < 0 ||
                    (rc = add_frame(b, &fr)) < 0)
                    goto end;
                for (int r = 0; r < b->m->nregions; r++)
                    extract(b, &b->m->regions[r], &EVS_M(b->batch[r], 0, b->nbatch));
                if (++b->nbatch == b->o.batch && (rc = evs__learner_submit(b)) < 0)
                    goto end;
            }
            idx++;
            evs_progress_update(pg, ++done);
        }
        if (rc < 0)
            goto end;
        if (!inited) {
            rc = evs_fail(EVS_ERR_NOFACE, "build", "%s: no face found in any of its %d frames",
                          cl->path, idx);
            goto end;
        }
        cl->nframes = idx;
        cl->duration = idx / b->m->fps;
        evs_video_free(&rd);
        if (cl->lost)
            evs_verbose("%s: %d of %d frames lost", cl->name, cl->lost, idx);
    }
    rc = evs__learner_finish(b);
end:
    evs_progress_free(&pg);
    evs_video_free(&rd);
    return rc;
}

/* Final bases from the incremental SVDs, truncated to K. */
static int take_bases(EvsBuilder *b)
{
    EvsModel *m = b->m;
    for (int r = 0; r < m->nregions; r++) {
        EvsRegion *R = &m->regions[r];
        const EvsMat *U = evs_isvd_basis(b->isvd[r]);
        const double *mean = evs_isvd_mean(b->isvd[r]), *sv = evs_isvd_sv(b->isvd[r]);
        int rank = evs_isvd_rank(b->isvd[r]);
        if (rank > region_rank(b, r))
            rank = region_rank(b, r);
        R->rank = rank;
        R->mean = malloc(sizeof(float) * (size_t)R->dim);
        R->basis = malloc(sizeof(float) * ((size_t)R->dim * rank + 1));
        R->sv = malloc(sizeof(float) * ((size_t)rank + 1));
        R->coeffs = calloc((size_t)rank * m->nframes + 1, sizeof(float));
        if (!R->mean || !R->basis || !R->sv || !R->coeffs)
            return evs_fail(EVS_ERR_NOMEM, "build", "out of memory for the %s eigenspace", R->name);
        for (int i = 0; i < R->dim; i++)
            R->mean[i] = (float)mean[i];
        for (int k = 0; k < rank; k++) {
            R->sv[k] = (float)sv[k];
            for (int i = 0; i < R->dim; i++)
                R->basis[(size_t)k * R->dim + i] = (float)EVS_M(U, i, k);
        }
    }
    return 0;
}

/* The real samples' H.264 quality: CRF 14 cost 0.013 of the lip sharpness
 * of synthesised mouths against lossless samples (docs/EVALUATION.md);
 * CRF 6 is 2.2 times the size (9.0 kB per 169 x 183 frame) and keeps it. */
#define SAMPLE_CRF 6

/* The real samples' codec: H.264 all-intra; EVS_SAMPLE_CODEC=ffv1 stores
 * them losslessly instead (for measurements; docs/MODEL_FORMAT.md). */
static int sample_codec(void)
{
    const char *e = getenv("EVS_SAMPLE_CODEC");
    return e && !strcmp(e, "ffv1") ? EVS_FRAME_FFV1 : EVS_MODEL_SAMPLE_CODEC;
}

/* Pass 2: re-decode, re-warp with the stored warps, project (eq. 3 columns)
 * and measure the retained energy against the final mean. */
static int pass_project(EvsBuilder *b)
{
    EvsModel *m = b->m;
    int rc = 0, n = 0, nb = 0, B = b->o.batch;
    EvsVideoReader *rd = NULL;
    EvsImage *f = NULL;
    EvsMat *Ud[EVS__MAX_REGIONS] = {0}, *C = NULL;
    double tot[EVS__MAX_REGIONS] = {0}, kept[EVS__MAX_REGIONS] = {0};
    int nbatch_frames[64];
    EvsProgress *pg = evs_progress_new("projecting", m->nframes);
    int maxrank = 1;
    EvsSampleWriter *sw = NULL, *cw = NULL;
    m->ncarrier = 0;
    if ((rc = evs_sample_writer_new(&sw, sample_codec(), m->width, m->height, SAMPLE_CRF)) < 0 ||
        !(m->carrier_frame = malloc(sizeof(int) * EVS_MODEL_CARRIER_MAX))) {
        rc = rc < 0 ? rc : evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
        goto end;
    }
    for (int r = 0; r < m->nregions; r++) {
        EvsRegion *R = &m->regions[r];
        if (R->rank > maxrank)
            maxrank = R->rank;
        if ((rc = evs_mat_new(&Ud[r], R->dim, R->rank > 0 ? R->rank : 1)) < 0)
            goto end;
        for (int k = 0; k < R->rank; k++)
            for (int i = 0; i < R->dim; i++)
                EVS_M(Ud[r], i, k) = R->basis[(size_t)k * R->dim + i];
    }
    if (B > 64)
        B = 64;
    if ((rc = evs_mat_new(&C, maxrank, B)) < 0)
        goto end;
    for (int c = 0; c < b->nclips && n < m->nframes; c++) {
        double pts;
        int idx = 0;
        if ((rc = evs_video_open(&rd, b->clips[c].path, b->o.seq_fps)) < 0)
            goto end;
        while (n < m->nframes && m->frames[n].clip == c &&
               (rc = evs_video_read(rd, &f, &pts, EVS_PIX_RGB24)) > 0) {
            if (b->report_frame)
                b->report_frame(b, c, idx, f);
            if (m->frames[n].index != idx) {
                idx++;
                continue;
            }
            const float *w4 = m->frames[n].warp;
            EvsWarp w = {w4[0], w4[1], w4[2], w4[3]};
            if ((rc = evs_warp_image(b->canon, f, &w)) < 0)
                goto end;
            if (!m->source_frame) {
                /* The first kept frame is the background for full-frame output. */
                size_t sz = (size_t)f->width * f->height * 3;
                if (!(m->source_frame = malloc(sz)) ||
                    !(m->background = malloc((size_t)m->width * m->height * 3))) {
                    rc = evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
                    goto end;
                }
                for (int y = 0; y < f->height; y++)
                    memcpy(m->source_frame + (size_t)y * f->width * 3, EVS_IMG_ROW(f, y),
                           (size_t)f->width * 3);
                memcpy(m->source_warp, w4, sizeof(m->source_warp));
                for (int y = 0; y < m->height; y++)
                    for (int x = 0; x < m->width; x++)
                        for (int ch = 0; ch < 3; ch++) {
                            float v = EVS_IMG_F(b->canon, x, y, ch) * 255.0f + 0.5f;
                            m->background[((size_t)y * m->width + x) * 3 + ch] =
                                (uint8_t)(v < 0     ? 0
                                          : v > 255 ? 255
                                                    : v);
                        }
            }
            if ((rc = evs_sample_writer_add(sw, b->canon)) < 0)
                goto end;
            if (n == m->ncarrier && n < EVS_MODEL_CARRIER_MAX && c == m->frames[0].clip &&
                idx == m->frames[0].index + n) {
                /* the carrier: whole frames of the source frame's recording,
                 * from it on while they are consecutive */
                if (!cw &&
                    (rc = evs_sample_writer_new(&cw, sample_codec(), f->width, f->height, 0)) < 0)
                    goto end;
                if ((rc = evs_sample_writer_add(cw, f)) < 0)
                    goto end;
                m->carrier_frame[m->ncarrier++] = n;
            }
            for (int r = 0; r < m->nregions; r++) {
                EvsRegion *R = &m->regions[r];
                double *t = &EVS_M(b->batch[r], 0, nb);
                extract(b, R, t);
                for (int i = 0; i < R->dim; i++) {
                    t[i] -= R->mean[i];
                    tot[r] += t[i] * t[i];
                }
            }
            nbatch_frames[nb++] = n;
            n++;
            idx++;
            if (nb == B || n == m->nframes || m->frames[n].clip != c) {
                for (int r = 0; r < m->nregions; r++) {
                    EvsRegion *R = &m->regions[r];
                    if (!R->rank)
                        continue;
                    EvsMat *X = NULL, *Cv = NULL, *Uv = NULL;
                    rc = evs_mat_view_cols_new(&X, b->batch[r], 0, nb);
                    if (rc >= 0)
                        rc = evs_mat_wrap_new(&Cv, C->data, R->rank, nb, C->ld);
                    if (rc >= 0)
                        rc = evs_mat_view_cols_new(&Uv, Ud[r], 0, R->rank);
                    if (rc >= 0)
                        rc = evs_gemm(EVS_TRANS, EVS_NOTRANS, 1.0, Uv, X, 0.0, Cv);
                    evs_mat_free(&X);
                    evs_mat_free(&Cv);
                    evs_mat_free(&Uv);
                    if (rc < 0)
                        goto end;
                    for (int j = 0; j < nb; j++)
                        for (int k = 0; k < R->rank; k++) {
                            double v = EVS_M(C, k, j);
                            kept[r] += v * v;
                            EVS_MODEL_COEFFS(R, nbatch_frames[j])[k] = (float)v;
                        }
                }
                nb = 0;
                evs_progress_update(pg, n);
            }
        }
        if (rc < 0)
            goto end;
        /* Let the report see the frames after the last kept one. */
        while (b->report_frame && (rc = evs_video_read(rd, &f, &pts, EVS_PIX_RGB24)) > 0)
            b->report_frame(b, c, idx++, f);
        if (rc < 0)
            goto end;
        evs_video_free(&rd);
    }
    if (n != m->nframes) {
        rc = evs_fail(EVS_ERR_IO, "build",
                      "second pass decoded %d of %d kept frames "
                      "(did a video change on disk?)",
                      n, m->nframes);
        goto end;
    }
    for (int r = 0; r < m->nregions; r++)
        m->regions[r].energy = tot[r] > 0 ? fmin(1.0, kept[r] / tot[r]) : 1.0;
    if ((rc = evs_sample_writer_finish(&sw, &m->samples)) < 0)
        goto end;
    if (cw && (rc = evs_sample_writer_finish(&cw, &m->carrier)) < 0)
        goto end;
    evs_verbose("build: real samples %.1f MB (%.1f kB per frame), carrier %d frames %.1f MB\n",
                evs_samples_bytes(m->samples) / 1e6,
                evs_samples_bytes(m->samples) / 1e3 / (m->nframes ? m->nframes : 1), m->ncarrier,
                evs_samples_bytes(m->carrier) / 1e6);
end:
    evs_sample_writer_free(&sw);
    evs_sample_writer_free(&cw);
    evs_progress_free(&pg);
    evs_video_free(&rd);
    for (int r = 0; r < EVS__MAX_REGIONS; r++)
        evs_mat_free(&Ud[r]);
    evs_mat_free(&C);
    return rc;
}

/* ------------------------------------------------------ frames <-> phones */

static int add_segment(EvsModel *m, int *cap, const EvsSegment *s)
{
    int rc = EVS_ARRAY_GROW(m->segments, *cap, m->nsegments + 1);
    if (rc < 0)
        return rc;
    m->segments[m->nsegments++] = *s;
    return 0;
}

/* A frame n covers [n/fps, (n+1)/fps); it takes the phone holding its
 * centre. The unit of a phone is the frame holding the phone's midpoint
 * (or, when that frame was lost, the kept frame of the phone nearest to it). */
static int label_frames(EvsBuilder *b)
{
    EvsModel *m = b->m;
    int rc, segcap = 0, n0 = 0, longer = 0, shorter = 0, nolab = 0;
    double fps = m->fps, maxover = 0, maxunder = 0;
    if (b->ps) {
        snprintf(m->phoneset, sizeof(m->phoneset), "%s", evs_phoneset_name(b->ps));
        m->nvisemes = evs_phoneset_nclasses(b->ps);
        if (!(m->viseme_names = calloc((size_t)m->nvisemes + 1, sizeof(char *))))
            return evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
        for (int v = 0; v < m->nvisemes; v++)
            if (!(m->viseme_names[v] = strdup(evs_phoneset_class_name(b->ps, v))))
                return evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
    }
    for (int c = 0; c < b->nclips; c++) {
        EvsClip *cl = &b->clips[c];
        int n1 = n0;
        while (n1 < m->nframes && m->frames[n1].clip == c)
            n1++;
        const EvsLabels *lab = cl->phones;
        if (lab && lab->n) {
            double end = lab->v[lab->n - 1].end, dur = cl->nframes / fps;
            /* Labels are allowed to end within a frame of the video's end. */
            if (end > dur + 1.0 / fps) {
                longer++;
                maxover = fmax(maxover, end - dur);
            } else if (end < dur - 1.0 / fps) {
                shorter++;
                maxunder = fmax(maxunder, dur - end);
            }
            for (int i = 0; i < lab->n; i++) {
                EvsSegment s = {.clip = c,
                                .start = lab->v[i].start,
                                .end = lab->v[i].end,
                                .phone = cl->phone_id[i],
                                .viseme = cl->classes[i],
                                .first = -1,
                                .last = -1};
                int si = m->nsegments;
                for (int n = n0; n < n1; n++) {
                    /* the frame's stored time (variable-rate video), at mid-frame,
                     * on a nanosecond grid so that constant-rate frames land
                     * exactly where (index + 0.5) / fps put them */
                    double t = round((m->frames[n].time + 0.5 / fps) * 1e9) / 1e9;
                    if (t >= s.start && t < s.end) {
                        if (s.first < 0)
                            s.first = n;
                        s.last = n;
                        m->frames[n].phone = s.phone;
                        m->frames[n].viseme = s.viseme;
                        m->frames[n].segment = si;
                    }
                }
                if ((rc = add_segment(m, &segcap, &s)) < 0)
                    return rc;
            }
        }
        for (int n = n0; n < n1; n++)
            nolab += m->frames[n].phone < 0;
        n0 = n1;
    }
    if (longer)
        evs_warn("build",
                 "labels run past the end of %d video(s) (by up to %.2f s); the "
                 "excess is ignored",
                 longer, maxover);
    if (shorter)
        evs_warn("build",
                 "labels end before the end of %d video(s) (by up to %.2f s); "
                 "those frames get no phone",
                 shorter, maxunder);
    b->unlabelled_frames = nolab;

    /* Units. */
    if (!(m->units = calloc((size_t)m->nsegments + 1, sizeof(EvsUnit))))
        return evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
    int nounit = 0;
    for (int s = 0; s < m->nsegments; s++) {
        const EvsSegment *g = &m->segments[s];
        double mid = 0.5 * (g->start + g->end);
        int want = (int)floor(mid * fps), best = -1;
        double bestd = 1e30;
        /* Search the kept frames of this clip near the midpoint. */
        int lo = g->first >= 0 ? g->first : 0, hi = g->last >= 0 ? g->last : -1;
        if (g->first < 0) {
            /* A phone shorter than a frame covers no frame centre: take the
             * frame whose interval holds its midpoint, if kept. */
            for (int n = 0; n < m->nframes; n++)
                if (m->frames[n].clip == g->clip && m->frames[n].index == want) {
                    lo = hi = n;
                    break;
                }
        }
        for (int n = lo; n <= hi; n++) {
            double d = abs(m->frames[n].index - want);
            if (d < bestd) {
                bestd = d;
                best = n;
            }
        }
        if (best < 0) {
            nounit++;
            continue;
        }
        m->units[m->nunits++] = (EvsUnit){best, s, g->phone, g->viseme};
    }
    if (nounit)
        evs_warn("build", "%d phone occurrence(s) fall on lost frames only and give no unit",
                 nounit);
    if (m->nvisemes) {
        int *cnt = calloc((size_t)m->nvisemes, sizeof(int));
        if (!cnt)
            return evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
        evs_model_unit_counts(m, cnt);
        char list[512] = "";
        int nmiss = 0;
        for (int v = 0; v < m->nvisemes; v++)
            if (!cnt[v]) {
                size_t l = strlen(list);
                snprintf(list + l, sizeof(list) - l, "%s%s", nmiss ? ", " : "", m->viseme_names[v]);
                nmiss++;
            }
        if (nmiss)
            evs_warn("build", "%d of %d viseme classes have no unit in this corpus: %s", nmiss,
                     m->nvisemes, list);
        b->missing_visemes = nmiss;
        free(cnt);
    }
    return 0;
}

void evs_model_unit_counts(const EvsModel *self, int *counts)
{
    for (int v = 0; v < self->nvisemes; v++)
        counts[v] = 0;
    for (int u = 0; u < self->nunits; u++)
        if (self->units[u].viseme >= 0 && self->units[u].viseme < self->nvisemes)
            counts[self->units[u].viseme]++;
}

/* ------------------------------------------------- speaker audio model */

/* The speaker's audio-to-viseme model from the clips that have both audio
 * and phone labels; none (and no message) when no clip has audio. */
static int train_speaker(EvsBuilder *b)
{
    int n = b->nclips, rc = 0, have = 0;
    float **pcm = calloc((size_t)n, sizeof(float *));
    int64_t *ns = calloc((size_t)n, sizeof(int64_t));
    const EvsLabels **lab = calloc((size_t)n, sizeof(EvsLabels *));
    EvsAvModel *av = NULL;
    if (!pcm || !ns || !lab) {
        rc = evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
        goto end;
    }
    double t0 = evs_seconds();
    for (int c = 0; c < n; c++) {
        if (!b->clips[c].phones || !b->ps)
            continue;
        if (evs_audio_load(&pcm[c], &ns[c], b->clips[c].path, EVS_ALIGN_RATE, 1) < 0) {
            evs_error_clear(); /* a silent video: nothing to learn from it */
            continue;
        }
        lab[c] = b->clips[c].phones;
        have++;
    }
    if (!have)
        goto end;
    if ((rc = evs_avmodel_train_new(&av, (const float *const *)pcm, ns, lab, n, b->ps)) < 0) {
        evs_warn("build", "no speaker audio model: %s", evs_error_message());
        evs_error_clear();
        rc = 0;
        goto end;
    }
    if ((rc = evs_avmodel_save_mem(av, &b->m->avis, &b->m->navis)) < 0)
        goto end;
    b->seconds_avmodel = evs_seconds() - t0;
    evs_verbose("build: speaker audio-to-viseme model from %d clips in %.2f s\n", have,
                b->seconds_avmodel);
end:
    for (int c = 0; pcm && c < n; c++)
        free(pcm[c]);
    free(pcm);
    free(ns);
    free(lab);
    evs_avmodel_free(&av);
    return rc;
}

/* ------------------------------------------------------------ driver */

static int open_clips(EvsBuilder *b, const char *const *videos, int nvideos)
{
    int rc = 0;
    EvsVideoReader *rd = NULL;
    if (!(b->clips = calloc((size_t)nvideos, sizeof(EvsClip))))
        return evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
    b->nclips = nvideos;
    for (int c = 0; c < nvideos; c++) {
        EvsClip *cl = &b->clips[c];
        cl->path = videos[c];
        evs_path_base(cl->name, sizeof(cl->name), videos[c]);
        for (int d = 0; d < c; d++)
            if (!strcmp(b->clips[d].name, cl->name))
                return evs_fail(EVS_ERR_USAGE, "build",
                                "%s and %s have the same base name; labels could not be told "
                                "apart",
                                b->clips[d].path, cl->path);
        if ((rc = evs_video_open(&rd, cl->path, b->o.seq_fps)) < 0)
            return rc;
        const EvsMediaInfo *in = evs_video_info(rd);
        if (c == 0) {
            b->m->src_width = in->width;
            b->m->src_height = in->height;
            b->m->fps = in->fps > 0 ? in->fps : EVS_FPS_FALLBACK;
        } else if (in->width != b->m->src_width || in->height != b->m->src_height) {
            rc = evs_fail(EVS_ERR_FORMAT, "build",
                          "%s: %dx%d, but %s is %dx%d; all videos of a corpus must have one "
                          "resolution",
                          cl->path, in->width, in->height, b->clips[0].path, b->m->src_width,
                          b->m->src_height);
            evs_video_free(&rd);
            return rc;
        } else if (in->fps > 0 && fabs(in->fps - b->m->fps) > 0.01) {
            evs_warn("build", "%s: %.3f fps, the corpus is %.3f fps", cl->path, in->fps, b->m->fps);
        }
        b->total_frames += in->nframes > 0 ? in->nframes : 0;
        evs_video_free(&rd);
    }
    return 0;
}

static void builder_clear(EvsBuilder *b)
{
    /* Threads first: they use the clips and eigenspaces freed below. */
    evs__learner_finish(b);
    evs__aligner_join(b);
    for (int c = 0; c < b->nclips && b->clips; c++) {
        evs_labels_free(&b->clips[c].phones);
        evs_labels_free(&b->clips[c].words);
        free(b->clips[c].transcript);
        free(b->clips[c].classes);
        free(b->clips[c].phone_id);
    }
    free(b->clips);
    for (int r = 0; r < EVS__MAX_REGIONS; r++) {
        evs_isvd_free(&b->isvd[r]);
        evs_mat_free(&b->batch[r]);
    }
    free(b->tex);
    evs_tracker_free(&b->tracker);
    evs_phoneset_free(&b->ps);
    evs_image_free(&b->canon);
    evs_image_free(&b->pose_ref);
    free(b->all_resid);
    free(b->all_lost);
    free(b->all_clip);
    free(b->all_warp);
    evs__report_free(b);
}

int evs_model_build_new(EvsModel **out, const char *const *videos, int nvideos,
                        const EvsBuildOpts *opts)
{
    EvsBuilder b = {0};
    int rc = 0;
    *out = NULL;
    if (opts)
        b.o = *opts;
    else
        evs_build_opts_default(&b.o);
    if (b.o.rank < 1 || b.o.rank > EVS__MAX_RANK)
        return evs_fail(EVS_ERR_RANGE, "build", "rank %d out of [1, %d]", b.o.rank, EVS__MAX_RANK);
    if (b.o.mouth_rank < 0 || b.o.mouth_rank > EVS__MAX_RANK)
        return evs_fail(EVS_ERR_RANGE, "build", "mouth rank %d out of [0, %d]", b.o.mouth_rank,
                        EVS__MAX_RANK);
    if (b.o.batch < 1)
        b.o.batch = EVS_BUILD_BATCH;
    if (nvideos < 1)
        return evs_fail(EVS_ERR_USAGE, "build", "no videos given");
    if (!(b.m = calloc(1, sizeof(EvsModel))))
        return evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
    b.m->version = EVS_MODEL_VERSION;
    EvsModel *m = b.m;
    /* Check everything cheap (resolutions, labels) before the long passes. */
    if ((rc = open_clips(&b, videos, nvideos)) < 0 || (rc = match_labels(&b)) < 0 ||
        (rc = read_labels(&b)) < 0 || (rc = map_labels(&b)) < 0 ||
        (rc = evs__aligner_start(&b)) < 0)
        goto end;
    if (b.o.report && (rc = evs__report_begin(&b)) < 0)
        goto end;
    double t0 = evs_seconds();
    if ((rc = pass_track(&b)) < 0)
        goto end;
    evs_model_pose_smooth(m);
    b.seconds_track = evs_seconds() - t0;
    evs__report_arm(&b);
    for (int c = 0; c < b.nclips; c++)
        m->lost_frames += b.clips[c].lost;
    if (m->nframes < 2) {
        rc = evs_fail(EVS_ERR_LOST, "build", "only %d frame(s) tracked; cannot learn a model",
                      m->nframes);
        goto end;
    }
    t0 = evs_seconds();
    if ((rc = take_bases(&b)) < 0 || (rc = pass_project(&b)) < 0)
        goto end;
    b.seconds_project = evs_seconds() - t0;
    evs_model_pose_warn(m, "build");
    t0 = evs_seconds();
    if ((rc = evs__aligner_join(&b)) < 0 || (rc = map_labels(&b)) < 0 ||
        (rc = label_frames(&b)) < 0)
        goto end;
    b.seconds_align_wait = evs_seconds() - t0;
    if (m->nunits > 0 && (rc = train_speaker(&b)) < 0)
        goto end;
    if (b.o.require_units && m->nunits == 0) {
        rc = evs_fail(EVS_ERR_FORMAT, "build",
                      "no units: no frame of the %d video(s) got a phone (%s)", b.nclips,
                      b.o.labels       ? "check that the labels match the videos"
                      : b.o.transcript ? "no transcript could be aligned to the speech"
                                       : "no speech was recognised; give --labels or --transcript");
        goto end;
    }
    m->nclips = b.nclips;
    m->clip_names = calloc((size_t)b.nclips, sizeof(char *));
    m->clip_frames = calloc((size_t)b.nclips, sizeof(int));
    m->clip_lost = calloc((size_t)b.nclips, sizeof(int));
    if (!m->clip_names || !m->clip_frames || !m->clip_lost) {
        rc = evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
        goto end;
    }
    for (int c = 0; c < b.nclips; c++) {
        if (!(m->clip_names[c] = strdup(b.clips[c].name))) {
            rc = evs_fail(EVS_ERR_NOMEM, "build", "out of memory");
            goto end;
        }
        m->clip_frames[c] = b.clips[c].nframes;
        m->clip_lost[c] = b.clips[c].lost;
    }
    if (m->lost_frames) {
        char list[512] = "";
        int nlossy = 0;
        for (int c = 0; c < b.nclips; c++)
            if (b.clips[c].lost && nlossy++ < 4) {
                size_t l = strlen(list);
                snprintf(list + l, sizeof(list) - l, "%s%.64s: %d", nlossy > 1 ? ", " : "",
                         b.clips[c].name, b.clips[c].lost);
            }
        evs_warn("build",
                 "%d of %d frames lost (no face found, or the tracker lost it) and excluded, in "
                 "%d video(s) (%s%s)",
                 m->lost_frames, m->lost_frames + m->nframes, nlossy, list,
                 nlossy > 4 ? ", ..." : "");
    }
    if ((rc = evs_model_validate(m, "built model")) < 0)
        goto end;
    if (b.o.report && (rc = evs__report_finish(&b)) < 0)
        goto end;
end:
    builder_clear(&b);
    if (rc < 0) {
        evs_model_free(&b.m);
        return rc;
    }
    *out = b.m;
    return 0;
}
