/* `evs info`: what a model file holds (frames used and lost, duration,
 * pose range, regions with K and energy kept, units per viseme class, file
 * size); `--frames` lists every kept frame's pose. */
#include "evs_cli.h"
#include "evs_model.h"

#include <math.h>
#include <stdlib.h>
#include <sys/stat.h>

static int run(int argc, char **argv)
{
    const char **pos = NULL;
    int npos = 0, rc, frames = 0;
    EvsOption opts[] = {{"frames", 0, EVS_OPT_FLAG, &frames, NULL,
                         "also list every kept frame: clip, index, time, residual, roll, scale, "
                         "yaw, pitch",
                         0, 0, 0},
                        {NULL, 0, 0, NULL, NULL, NULL, 0, 0, 0}};
    const EvsCommandSpec spec = {"info", "MODEL", "describe a model file", opts, 1, 1};
    if ((rc = evs_cli_parse(&spec, argc, argv, &pos, &npos)) != 0)
        return rc;
    EvsModel *m = NULL;
    struct stat st;
    if ((rc = evs_model_load(&m, pos[0])) < 0)
        goto end;
    stat(pos[0], &st);
    int total = m->nframes + m->lost_frames;
    printf("model:        %s (format %d, %.1f MB)\n", pos[0], m->version, st.st_size / 1e6);
    printf("videos:       %d at %dx%d, %.2f fps\n", m->nclips, m->src_width, m->src_height, m->fps);
    printf("frames:       %d used, %d lost (%.2f%%), %d total\n", m->nframes, m->lost_frames,
           total ? 100.0 * m->lost_frames / total : 0.0, total);
    printf("duration:     %.1f s of video\n", m->fps > 0 ? total / m->fps : 0.0);
    printf("face frame:   %dx%d, face box %.0fx%.0f at (%.0f, %.0f)\n", m->width, m->height,
           m->face_box[2], m->face_box[3], m->face_box[0], m->face_box[1]);
    EvsPoseStats ps;
    if (evs_model_pose_stats(m, &ps) == 0 && m->nframes > 0)
        printf(
            "pose:         tracking residual mean %.4f, 95th pct %.4f, max %.4f (%d above %.3f); "
            "roll %+.1f to %+.1f deg, scale x%.3f to x%.3f (2nd-98th pct, from the median); "
            "yaw %+.1f to %+.1f deg (+: nose to image right), pitch %+.1f to %+.1f deg from the "
            "median (+: down) (2nd-98th pct)\n",
            ps.residual_mean, ps.residual_p95, ps.residual_max, ps.high, EVS_MODEL_RESIDUAL_HIGH,
            ps.roll_lo, ps.roll_hi, ps.scale_lo, ps.scale_hi, ps.yaw_lo, ps.yaw_hi, ps.pitch_lo,
            ps.pitch_hi);
    printf("samples:      %.1f MB real samples (%.1f kB per frame), carrier %d frames %.1f MB\n",
           evs_samples_bytes(m->samples) / 1e6,
           m->nframes ? evs_samples_bytes(m->samples) / 1e3 / m->nframes : 0.0, m->ncarrier,
           evs_samples_bytes(m->carrier) / 1e6);
    printf("regions:      %d\n", m->nregions);
    for (int r = 0; r < m->nregions; r++) {
        const EvsRegion *R = &m->regions[r];
        printf("  %-10s %6d pixels  K = %-3d  energy kept %.2f%%%s\n", R->name, R->npix, R->rank,
               100 * R->energy, r == m->mouth ? "  (mouth)" : "");
    }
    printf("phone set:    %s, %d phones seen, %d occurrences\n",
           m->phoneset[0] ? m->phoneset : "(none: unlabelled)", m->nphones, m->nsegments);
    printf("units:        %d in %d viseme classes\n", m->nunits, m->nvisemes);
    int *cnt = calloc((size_t)m->nvisemes + 1, sizeof(int));
    if (!cnt) {
        rc = evs_fail(EVS_ERR_NOMEM, "info", "out of memory");
        goto end;
    }
    evs_model_unit_counts(m, cnt);
    for (int v = 0; v < m->nvisemes; v++)
        printf("  %-14s %6d%s\n", m->viseme_names[v], cnt[v], cnt[v] ? "" : "  (none!)");
    free(cnt);
    if (frames) {
        printf("frames (clip index time residual roll_deg scale yaw_deg pitch_deg):\n");
        for (int k = 0; k < m->nframes; k++) {
            const EvsFrame *f = &m->frames[k];
            printf("  %s %d %.3f %.4f %+.2f %.4f %+.2f %+.2f\n", m->clip_names[f->clip], f->index,
                   f->time, f->residual, atan2(f->warp[1], f->warp[0]) * 180 / M_PI,
                   hypot(f->warp[0], f->warp[1]), f->yaw, f->pitch);
        }
    }
end:
    evs_model_free(&m);
    free(pos);
    return rc;
}

const EvsCommand evs_cmd_info = {"info", "describe a model file", run};
