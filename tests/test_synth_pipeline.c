/* The synthesis engine on a synthetic model: emphasis raises the mouth's
 * path length with alpha at fixed timing, ablations change the frames but
 * not their count, a missing viseme class maps to its stand-in, and bad
 * labels are refused by the plan with the right code and message. */
#include "check.h"
#include "evs_synth.h"
#include "test_synth_fixture.h"

static const char *SENT = "0.00\t0.40\tsil\n0.40\t0.50\tB\n0.50\t0.70\tAA\n0.70\t0.80\tT\n"
                          "0.80\t0.95\tS\n0.95\t1.10\tIY\n1.10\t1.20\tM\n1.20\t1.60\tsil\n";

static EvsLabels *labels_of(const char *name, const char *text)
{
    EvsLabels *l = NULL;
    FILE *f = fopen(fx_tmp(name), "w");
    if (!f)
        return NULL;
    fputs(text, f);
    fclose(f);
    if (evs_labels_load(&l, fx_tmp(name), NULL) < 0)
        evs_error_clear();
    return l;
}

/* A plan refused with @p want_rc and a message containing @p want_msg. */
static int plan_bad(EvsSynth *s, const EvsLabels *l, int want_rc, const char *want_msg)
{
    EvsSynthPlan *p = NULL;
    evs_error_clear();
    int rc = evs_synth_plan_new(s, &p, l, 0.5, 25, 0);
    const char *msg = evs_error_message();
    int ok = rc == want_rc && p == NULL && msg && (!want_msg || strstr(msg, want_msg));
    if (!ok)
        fprintf(stderr, "plan: rc %d (want %d), message '%s'\n", rc, want_rc, msg ? msg : "");
    evs_synth_plan_free(&p);
    return ok;
}

int main(void)
{
    if (fx_dir_make("evs-test-synthp") < 0)
        EVS_SKIP("no temporary directory");
    evs_log_set_level(EVS_LOG_QUIET);
    EvsModel *m = fixture_model(6, 60, 6, -1);
    EVS_CHECK(m != NULL);
    if (!m)
        return EVS_CHECK_DONE();

    /* ---- emphasis: mouth path length rises with alpha (timing fixed) */
    EvsSynth *s = NULL;
    EvsLabels *lab = NULL;
    EVS_CHECK((lab = labels_of("sent.tsv", SENT)) != NULL);
    EVS_CHECK(evs_synth_new(&s, m, NULL) == 0);
    /* summed over a few seeded 30-phone sentences: one short sentence has
     * too few phones for the order statistics to separate reliably */
    double alphas[5] = {0, .25, .5, .75, 1}, len[5] = {0};
    for (int rep = 0; rep < 4; rep++) {
        EvsLabels *rl = NULL;
        evs_labels_new(&rl);
        double t = 0;
        evs_labels_add(rl, 0, 0.3, "sil", 1);
        t = 0.3;
        for (int i = 0; i < 30; i++) {
            double d = 0.06 + 0.1 * fx_urand();
            evs_labels_add(rl, t, t + d, fx_phones[1 + (int)(fx_urand() * 14)], i + 2);
            t += d;
        }
        evs_labels_add(rl, t, t + 0.3, "sil", 32);
        for (int a = 0; a < 5; a++) {
            EvsSynthPlan *p = NULL;
            EVS_CHECK(evs_synth_plan_new(s, &p, rl, alphas[a], 25, 0) == 0);
            EVS_CHECK(p && p->nframes == (int)lround((t + 0.3) * 25));
            if (p)
                len[a] += fx_path_length(p);
            evs_synth_plan_free(&p);
        }
        evs_labels_free(&rl);
    }
    for (int a = 0; a < 5; a++) {
        EvsSynthPlan *p = NULL;
        EVS_CHECK(evs_synth_plan_new(s, &p, lab, alphas[a], 25, 0) == 0);
        EVS_CHECK(p->nframes == 40); /* timing never depends on alpha */
        evs_synth_plan_free(&p);
    }
    fprintf(stderr, "mouth path length by alpha: %.2f %.2f %.2f %.2f %.2f\n", len[0], len[1],
            len[2], len[3], len[4]);
    double rho = fx_rho5(len);
    EVS_CHECK_MSG(rho >= 0.9, "Spearman %.2f", rho);
    /* ---- ablations change the output, keep the count */
    {
        EvsSynthParams ps[3];
        for (int k = 0; k < 3; k++)
            evs_synth_params_default(&ps[k]);
        ps[0].no_selection = 1, ps[1].linear = 1, ps[2].no_blend = 1;
        EvsSynthPlan *base = NULL;
        EVS_CHECK(evs_synth_plan_new(s, &base, lab, 0.5, 25, 0) == 0);
        EvsImage *c0 = NULL, *c1 = NULL;
        evs_image_alloc(&c0, m->width, m->height, EVS_PIX_RGBF);
        evs_image_alloc(&c1, m->width, m->height, EVS_PIX_RGBF);
        EVS_CHECK(evs_synth_render(s, c0, base, 12) == 0);
        for (int k = 0; k < 3; k++) {
            EvsSynth *s2 = NULL;
            EvsSynthPlan *p = NULL;
            EVS_CHECK(evs_synth_new(&s2, m, &ps[k]) == 0);
            EVS_CHECK(evs_synth_plan_new(s2, &p, lab, 0.5, 25, 0) == 0);
            EVS_CHECK(p->nframes == base->nframes);
            double diff = 0;
            for (int f = 0; f < p->nframes; f++) {
                EVS_CHECK(evs_synth_render(s2, c1, p, f) == 0);
                EVS_CHECK(evs_synth_render(s, c0, base, f) == 0);
                for (int y = 0; y < c0->height; y++)
                    for (int x = 0; x < 3 * c0->width; x++)
                        diff += fabs(((float *)EVS_IMG_ROW(c0, y))[x] -
                                     ((float *)EVS_IMG_ROW(c1, y))[x]);
            }
            EVS_CHECK_MSG(diff > 1.0, "ablation %d identical to the full method", k);
            if (k == 0) /* VWS: every phone of a class gets the same unit */
                EVS_CHECK(p->unit[1] == p->unit[6]); /* B and M are both class E */
            evs_synth_plan_free(&p);
            evs_synth_free(&s2);
        }
        evs_image_free(&c0);
        evs_image_free(&c1);
        evs_synth_plan_free(&base);
    }
    evs_synth_free(&s);

    /* ---- a viseme class the model lacks maps to its documented stand-in */
    {
        EvsModel *m2 = fixture_model(6, 60, 6, 9); /* no F (dental) units */
        EvsLabels *l2 = NULL;
        l2 = labels_of("th.tsv", "0\t0.3\tsil\n0.3\t0.45\tTH\n0.45\t0.6\tIY\n0.6\t0.9\tsil\n");
        EVS_CHECK(l2 != NULL);
        EVS_CHECK(evs_synth_new(&s, m2, NULL) == 0);
        EvsSynthPlan *p = NULL;
        EVS_CHECK(evs_synth_plan_new(s, &p, l2, 0, 25, 0) == 0);
        EVS_CHECK(p && p->cls[1] == 6); /* F -> C (alveolar) */
        evs_synth_plan_free(&p);
        evs_synth_free(&s);
        evs_labels_free(&l2);
        evs_model_free(&m2);
    }

    /* ---- bad labels: the plan is where they are checked */
    EVS_CHECK(evs_synth_new(&s, m, NULL) == 0);
    {
        EvsLabels *empty = NULL;
        EVS_CHECK(evs_labels_new(&empty) == 0);
        EVS_CHECK(plan_bad(s, empty, EVS_ERR_FORMAT, "no labels"));
        EVS_CHECK(evs_synth_labels_check(empty) == EVS_ERR_FORMAT);
        evs_labels_free(&empty);
        EVS_CHECK(evs_synth_labels_check(lab) == 0);
        EvsLabels *l =
            labels_of("unknown.tsv", "0\t0.3\tsil\n0.3\t0.5\tB\n0.5\t0.7\tXYZ\n0.7\t1\tsil\n");
        EVS_CHECK(l && plan_bad(s, l, EVS_ERR_NOTFOUND, "unknown.tsv:3"));
        evs_labels_free(&l);
        l = labels_of("long.tsv", "0\t0.3\tsil\n0.3\t5000\tAA\n");
        EVS_CHECK(l && plan_bad(s, l, EVS_ERR_RANGE, "limited"));
        EVS_CHECK(l && evs_synth_labels_check(l) == EVS_ERR_RANGE);
        evs_labels_free(&l);
        l = labels_of("words.align", "0 10000 sil\n10000 20000 bin\n20000 40000 sil\n");
        EVS_CHECK(l && plan_bad(s, l, EVS_ERR_FORMAT, "word-level"));
        evs_labels_free(&l);
    }
    evs_synth_free(&s);

    /* ---- head pose: clips 0-2 turned one way (yaw +20), 3-5 the other
     * (-20); the units follow the target pose, --onto's (per frame) or by
     * default the upper face's (the walk's frames) */
    {
        for (int k = 0; k < m->nframes; k++)
            m->frames[k].yaw = m->frames[k].clip < 3 ? 20.0f : -20.0f;
        EvsSynth *s2 = NULL, *s3 = NULL;
        EvsSynthParams sp;
        evs_synth_params_default(&sp);
        EVS_CHECK(evs_synth_new(&s2, m, &sp) == 0);
        sp.no_pose = 1;
        EVS_CHECK(evs_synth_new(&s3, m, &sp) == 0);
        EvsLabels *rl = NULL;
        evs_labels_new(&rl);
        double t = 0.3;
        evs_labels_add(rl, 0, 0.3, "sil", 1);
        for (int i = 0; i < 40; i++) {
            double d = 0.06 + 0.1 * fx_urand();
            evs_labels_add(rl, t, t + d, fx_phones[1 + (int)(fx_urand() * 14)], i + 2);
            t += d;
        }
        evs_labels_add(rl, t, t + 0.3, "sil", 42);
        int nf = (int)lround((t + 0.3) * 25);
        float *pose = calloc(2 * (size_t)nf, sizeof(float));
        double share[3];
        for (int k = 0; k < 3; k++) {
            /* k 0: target +20, 1: -20 (both --onto style), 2: no term */
            EvsSynthPlan *p = NULL;
            for (int f = 0; f < nf; f++)
                pose[2 * f] = k == 1 ? -20.0f : 20.0f;
            EVS_CHECK(evs_synth_plan_stream_new(k == 2 ? s3 : s2, &p, rl, 0, 25, 0) == 0);
            EVS_CHECK(p && evs_synth_plan_set_target_pose(k == 2 ? s3 : s2, p, pose, nf) == 0);
            EVS_CHECK(p && evs_synth_plan_advance(k == 2 ? s3 : s2, p, nf - 1) == 0);
            int plus = 0;
            for (int i = 0; p && i < p->nphones; i++)
                plus += m->frames[p->unit[i]].yaw > 0;
            share[k] = p ? (double)plus / p->nphones : -1;
            /* once planned, the target can no longer change */
            EVS_CHECK(p && evs_synth_plan_set_target_pose(s2, p, pose, nf) == EVS_ERR_INVAL);
            evs_synth_plan_free(&p);
        }
        evs_error_clear();
        fprintf(stderr, "units from the yaw +20 clips: target +20 %.2f, -20 %.2f, no term %.2f\n",
                share[0], share[1], share[2]);
        EVS_CHECK_MSG(share[0] >= 0.9, "target +20: %.2f of the units at +20", share[0]);
        EVS_CHECK_MSG(share[1] <= 0.1, "target -20: %.2f of the units at +20", share[1]);
        EVS_CHECK_MSG(share[2] > share[1] && share[2] < share[0], "no term: %.2f", share[2]);
        /* by default the target is the pose of the upper face's frames */
        EvsSynthPlan *p = NULL;
        EVS_CHECK(evs_synth_plan_new(s2, &p, rl, 0, 25, 0) == 0);
        int up = m->mouth == 0 ? 1 : 0, same = 0;
        for (int i = 0; p && i < p->nphones; i++) {
            int f = (int)lround(0.5 * (p->start[i] + p->end[i]) * 25);
            f = f >= p->nframes ? p->nframes - 1 : f;
            const EvsTrajPoint *q = &p->traj[up][f];
            float want = m->frames[q->t < 0.5f ? q->a : q->b].yaw;
            same += (m->frames[p->unit[i]].yaw > 0) == (want > 0);
        }
        EVS_CHECK_MSG(p && same >= 0.9 * p->nphones, "%d of %d units on the upper face's side",
                      same, p ? p->nphones : 0);
        evs_synth_plan_free(&p);
        free(pose);
        evs_labels_free(&rl);
        evs_synth_free(&s2);
        evs_synth_free(&s3);
    }

    evs_labels_free(&lab);
    evs_model_free(&m);
    fx_dir_remove();
    return EVS_CHECK_DONE();
}
