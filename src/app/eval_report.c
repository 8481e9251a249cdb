/* The `evs eval` report: per-system means over the scored clips,
 * lip-sync ratios, the emphasis fit against ln(alpha + 0.02) (the paper's
 * perceptual finding, Sec. IV), realism proxies, report.json (jansson),
 * report.md, and PNG plots drawn straight into EvsImage.
 */
#include "eval_report.h"
#include "evs_eval.h"
#include "evs_media.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* Field of EvsEvalScore by offset, so every metric goes through one loop. */
typedef struct Field {
    const char *key, *title;
    size_t off;
    int higher_better;
} Field;

#define F(k, t, hb)                                                                                \
    {                                                                                              \
#k, t, offsetof(EvsEvalScore, k), hb                                                       \
    }
static const Field fields[] = {
    F(mouth_rmse, "mouth RMSE", 0),
    F(mouth_psnr, "mouth PSNR dB", 1),
    F(mouth_ssim, "mouth SSIM", 1),
    F(face_rmse, "face RMSE", 0),
    F(face_psnr, "face PSNR dB", 1),
    F(face_ssim, "face SSIM", 1),
    F(coef_rmse, "coef RMSE", 0),
    F(coef_pearson, "Pearson c1", 1),
    F(gv_ratio, "GV ratio", 0),
    F(dtw, "DTW/step", 0),
    F(coef_rmse_centred, "centred coef RMSE", 0),
    F(coef_r_centred, "centred coef r", 1),
    F(mis_mouth_rmse, "mismatched mouth RMSE", 1),
    F(mis_coef_rmse, "mismatched coef RMSE", 1),
    F(mis_coef_rmse_centred, "mismatched centred coef RMSE", 1),
    F(path_per_s, "mouth path/s", 0),
    F(diff_energy, "mouth diff energy", 0),
    F(nn_dist, "NN dist to training", 0),
    F(residual, "off-basis residual", 0),
    F(mouth_sharp, "lip sharpness / real", 1),
    F(mouth_dark, "lip dark fraction", 1),
    F(seam, "seam step / real", 0),
};
#undef F
#define NFIELDS ((int)(sizeof(fields) / sizeof(fields[0])))

static double field(const EvsEvalScore *s, int k)
{
    return *(const double *)((const char *)s + fields[k].off);
}

static int field_index(const char *key)
{
    for (int k = 0; k < NFIELDS; k++)
        if (!strcmp(fields[k].key, key))
            return k;
    return -1;
}

/* Lip-sync ratio of one clip: error with its own labels over error with
 * other sentences' labels; below 1 means the mouth follows the speech. */
static double lipsync(const EvsEvalScore *s, int coef)
{
    return coef == 2 ? s->coef_rmse_centred / s->mis_coef_rmse_centred
           : coef    ? s->coef_rmse / s->mis_coef_rmse
                     : s->mouth_rmse / s->mis_mouth_rmse;
}

/* Field k of a clip's score or, for lip > 0, its lip-sync ratio of kind
 * lip - 1: the one selector the means and the paired tests share. */
static double clip_value(const EvsEvalScore *s, int k, int lip)
{
    return lip ? lipsync(s, lip - 1) : field(s, k);
}

/* Mean of clip_value over the scored clips of system s, NaN values skipped;
 * *n (if given) receives how many were averaged. */
static double clip_mean(const EvsEvalResult *r, int s, int k, int lip, int *n)
{
    double sum = 0;
    int c = 0;
    for (int i = 0; i < r->nclips; i++) {
        if (!r->clips[i].registered)
            continue;
        double v = clip_value(&r->clips[i].s[s], k, lip);
        if (isfinite(v))
            sum += v, c++;
    }
    if (n)
        *n = c;
    return c ? sum / c : NAN;
}

static double sys_mean(const EvsEvalResult *r, int s, int k, int *n)
{
    return clip_mean(r, s, k, 0, n);
}

static double lipsync_mean(const EvsEvalResult *r, int s, int coef)
{
    return clip_mean(r, s, 0, coef + 1, NULL);
}

/* Mean of field k of the oracle (the clips' own frames projected on the
 * model) over the scored clips. */
static double oracle_mean(const EvsEvalResult *r, int k)
{
    double sum = 0;
    int c = 0;
    for (int i = 0; i < r->nclips; i++) {
        double v = r->clips[i].registered ? field(&r->clips[i].oracle, k) : NAN;
        if (isfinite(v))
            sum += v, c++;
    }
    return c ? sum / c : NAN;
}

static double real_dark_mean(const EvsEvalResult *r)
{
    double sum = 0;
    int c = 0;
    for (int i = 0; i < r->nclips; i++)
        if (r->clips[i].registered && isfinite(r->clips[i].real_dark))
            sum += r->clips[i].real_dark, c++;
    return c ? sum / c : NAN;
}

static json_t *jnum(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

/* Per-clip paired values of a system (registered clips only). */
static int paired(const EvsEvalResult *r, int s, int k, int lip, double *out)
{
    int n = 0;
    for (int i = 0; i < r->nclips; i++)
        if (r->clips[i].registered)
            out[n++] = clip_value(&r->clips[i].s[s], k, lip);
    return n;
}

typedef struct Emph {
    double rho_path, rho_diff;   /* Spearman, pooled over clips */
    double slope, intercept, r2; /* mean path/s against ln(alpha + 0.02) */
    double slope_d, intercept_d, r2_d;
    double alpha_real; /* alpha whose fitted path/s equals the real clips' */
} Emph;

static void emphasis(const EvsEvalResult *r, Emph *e)
{
    int na = r->opts->nalphas, n = 0;
    e->rho_path = e->rho_diff = e->slope = e->intercept = e->r2 = NAN;
    e->slope_d = e->intercept_d = e->r2_d = e->alpha_real = NAN;
    double *a = malloc(sizeof(double) * (size_t)(na * r->nclips + 1));
    double *p = malloc(sizeof(double) * (size_t)(na * r->nclips + 1));
    double *d = malloc(sizeof(double) * (size_t)(na * r->nclips + 1));
    if (!a || !p || !d)
        goto end;
    for (int s = 0; s < na; s++)
        for (int i = 0; i < r->nclips; i++)
            if (r->clips[i].registered) {
                a[n] = r->sys_alpha[s], p[n] = r->clips[i].s[s].path_per_s;
                d[n] = r->clips[i].s[s].diff_energy, n++;
            }
    if (evs_eval_spearman(&e->rho_path, a, p, n) < 0)
        evs_error_clear(), e->rho_path = NAN;
    if (evs_eval_spearman(&e->rho_diff, a, d, n) < 0)
        evs_error_clear(), e->rho_diff = NAN;
    double x[EVS_EVAL_MAX_ALPHAS], y[EVS_EVAL_MAX_ALPHAS], yd[EVS_EVAL_MAX_ALPHAS];
    for (int s = 0; s < na; s++) {
        x[s] = log(r->sys_alpha[s] + 0.02);
        y[s] = sys_mean(r, s, field_index("path_per_s"), NULL);
        yd[s] = sys_mean(r, s, field_index("diff_energy"), NULL);
    }
    if (evs_eval_linfit(&e->slope, &e->intercept, &e->r2, x, y, na) < 0)
        evs_error_clear();
    if (evs_eval_linfit(&e->slope_d, &e->intercept_d, &e->r2_d, x, yd, na) < 0)
        evs_error_clear();
    /* the emphasis at which synthesis moves as much as the real speaker,
     * from the fit; reported only inside the range of alphas measured */
    double rp = 0;
    int nr = 0;
    for (int i = 0; i < r->nclips; i++)
        if (r->clips[i].registered)
            rp += r->clips[i].real_path_per_s, nr++;
    if (nr && e->slope > 0) {
        double lo = INFINITY, hi = -INFINITY, ar = exp((rp / nr - e->intercept) / e->slope) - 0.02;
        for (int s = 0; s < na; s++)
            lo = fmin(lo, r->sys_alpha[s]), hi = fmax(hi, r->sys_alpha[s]);
        if (ar >= lo && ar <= hi)
            e->alpha_real = ar;
    }
end:
    free(a), free(p), free(d);
}

/* ---------------------------------------------------------------- JSON */

static json_t *score_json(const EvsEvalScore *s)
{
    json_t *o = json_object();
    for (int k = 0; k < NFIELDS; k++)
        json_object_set_new(o, fields[k].key, jnum(field(s, k)));
    json_object_set_new(o, "lipsync_ratio", jnum(lipsync(s, 0)));
    json_object_set_new(o, "lipsync_ratio_coef", jnum(lipsync(s, 1)));
    json_object_set_new(o, "lipsync_ratio_centred", jnum(lipsync(s, 2)));
    return o;
}

static void quantiles(const double *v, int n, double q[5])
{
    static const double p[5] = {0.5, 0.9, 0.99, 1.0, 0.0};
    for (int k = 0; k < 4; k++)
        if (n < 1 || evs_eval_quantile(&q[k], v, n, p[k]) < 0)
            evs_error_clear(), q[k] = NAN;
    double m = 0;
    for (int i = 0; i < n; i++)
        m += v[i];
    q[4] = n ? m / n : NAN;
}

static int write_json(const EvsEvalResult *r, const Emph *e, const char *path)
{
    int rc = 0, nreg = 0;
    EvsAtomic *at = NULL;
    json_t *root = json_object(), *clips = json_array(), *sys = json_array();
    json_object_set_new(root, "evs_version", json_string(evs_version()));
    json_object_set_new(root, "model", json_string(r->model_path));
    json_t *al = json_array();
    for (int a = 0; a < r->opts->nalphas; a++)
        json_array_append_new(al, json_real(r->opts->alphas[a]));
    json_object_set_new(root, "alphas", al);
    json_object_set_new(root, "max_residual", json_real(r->opts->max_residual));
    json_object_set_new(root, "traj_coef", json_integer(r->traj_coef + 1));
    for (int i = 0; i < r->nclips; i++) {
        const EvsEvalClip *c = &r->clips[i];
        json_t *o = json_object();
        nreg += c->registered;
        json_object_set_new(o, "name", json_string(c->name));
        json_object_set_new(o, "path", json_string(c->path));
        json_object_set_new(o, "registered", json_boolean(c->registered));
        json_object_set_new(o, "reason", c->registered ? json_null() : json_string(c->reason));
        json_object_set_new(o, "frames", json_integer(c->nframes));
        json_object_set_new(o, "lost", json_integer(c->lost));
        json_object_set_new(o, "unexplained", jnum(c->unexplained));
        json_object_set_new(o, "residual", jnum(c->abs_residual));
        json_object_set_new(o, "mahalanobis", jnum(c->mahal));
        if (c->registered) {
            json_t *real = json_object();
            json_object_set_new(real, "path_per_s", jnum(c->real_path_per_s));
            json_object_set_new(real, "diff_energy", jnum(c->real_diff_energy));
            json_object_set_new(real, "nn_dist", jnum(c->real_nn_dist));
            json_object_set_new(real, "residual", jnum(c->real_residual));
            json_object_set_new(real, "lip_sharpness", jnum(c->real_sharp));
            json_object_set_new(real, "mouth_dark", jnum(c->real_dark));
            json_object_set_new(real, "seam_step", jnum(c->real_seam));
            json_object_set_new(real, "seam_step_lo", jnum(c->real_seam_lo));
            json_object_set_new(real, "seam_step_hi", jnum(c->real_seam_hi));
            json_object_set_new(o, "real", real);
            json_object_set_new(o, "oracle", score_json(&c->oracle));
            json_object_set_new(o, "in_model", json_boolean(c->in_model));
            if (c->in_model) {
                json_object_set_new(o, "model_coef_rmse", jnum(c->model_rmse));
                json_object_set_new(o, "model_coef1_r", jnum(c->model_r));
            }
            json_t *ss = json_object();
            for (int s = 0; s < r->nsys; s++)
                json_object_set_new(ss, r->sys_name[s], score_json(&c->s[s]));
            json_object_set_new(o, "systems", ss);
        }
        json_array_append_new(clips, o);
    }
    json_object_set_new(root, "clips_scored", json_integer(nreg));
    json_object_set_new(root, "clips", clips);
    double *va = malloc(sizeof(double) * (size_t)(r->nclips + 1));
    double *vb = malloc(sizeof(double) * (size_t)(r->nclips + 1));
    if (!va || !vb) {
        rc = evs_fail(EVS_ERR_NOMEM, "eval", "out of memory");
        goto end;
    }
    int ks = field_index("mouth_ssim");
    for (int s = 0; s < r->nsys; s++) {
        json_t *o = json_object();
        json_object_set_new(o, "name", json_string(r->sys_name[s]));
        json_object_set_new(o, "alpha", json_real(r->sys_alpha[s]));
        for (int k = 0; k < NFIELDS; k++)
            json_object_set_new(o, fields[k].key, jnum(sys_mean(r, s, k, NULL)));
        json_object_set_new(o, "lipsync_ratio", jnum(lipsync_mean(r, s, 0)));
        json_object_set_new(o, "lipsync_ratio_coef", jnum(lipsync_mean(r, s, 1)));
        json_object_set_new(o, "lipsync_ratio_centred", jnum(lipsync_mean(r, s, 2)));
        double q[5];
        quantiles(r->change[s], r->nchange[s], q);
        json_t *vr = json_object();
        json_object_set_new(vr, "median", jnum(q[0]));
        json_object_set_new(vr, "p90", jnum(q[1]));
        json_object_set_new(vr, "p99", jnum(q[2]));
        json_object_set_new(vr, "max", jnum(q[3]));
        json_object_set_new(vr, "mean", jnum(q[4]));
        json_t *jl = json_array();
        for (int j = 0; j < 5; j++) {
            const EvsEvalJump *jp = &r->jumps[s][j];
            if (jp->change <= 0)
                continue;
            json_t *jo = json_object();
            json_object_set_new(jo, "clip", json_string(r->clips[jp->clip].name));
            json_object_set_new(jo, "frame", json_integer(jp->frame));
            json_object_set_new(jo, "change", jnum(jp->change));
            json_object_set_new(jo, "at_unit_join", json_boolean(jp->at_join));
            json_array_append_new(jl, jo);
        }
        json_object_set_new(vr, "largest_jumps", jl);
        json_object_set_new(o, "frame_change", vr);
        /* paired test against the first full-method system */
        if (s > 0) {
            static const struct {
                const char *key;
                int lip; /* as clip_value */
            } tests[] = {{"mouth_ssim", 0}, {"lipsync_ratio", 1}, {"lipsync_centred", 3}};
            json_t *w = json_object();
            int n = 0;
            for (int t = 0; t < 3; t++) {
                double z = NAN, p = NAN;
                int nz = 0;
                char key[64];
                n = paired(r, 0, ks, tests[t].lip, va);
                paired(r, s, ks, tests[t].lip, vb);
                if (evs_eval_wilcoxon(&z, &p, &nz, va, vb, n) < 0)
                    evs_error_clear(), z = p = NAN;
                snprintf(key, sizeof(key), "%s_z", tests[t].key);
                json_object_set_new(w, key, jnum(z));
                snprintf(key, sizeof(key), "%s_p", tests[t].key);
                json_object_set_new(w, key, jnum(p));
            }
            json_object_set_new(w, "pairs", json_integer(n));
            json_object_set_new(o, "wilcoxon_vs_first", w);
        }
        json_array_append_new(sys, o);
    }
    json_object_set_new(root, "systems", sys);
    double q[5];
    quantiles(r->change[r->nsys], r->nchange[r->nsys], q);
    json_t *real = json_object();
    json_object_set_new(real, "frame_change_median", jnum(q[0]));
    json_object_set_new(real, "frame_change_p90", jnum(q[1]));
    json_object_set_new(real, "frame_change_p99", jnum(q[2]));
    json_object_set_new(real, "frame_change_max", jnum(q[3]));
    double rp = 0, rd = 0, rn = 0, rr = 0;
    for (int i = 0; i < r->nclips; i++)
        if (r->clips[i].registered)
            rp += r->clips[i].real_path_per_s, rd += r->clips[i].real_diff_energy,
                rn += r->clips[i].real_nn_dist, rr += r->clips[i].real_residual;
    json_object_set_new(real, "path_per_s", jnum(rp / nreg));
    json_object_set_new(real, "diff_energy", jnum(rd / nreg));
    json_object_set_new(real, "nn_dist", jnum(rn / nreg));
    json_object_set_new(real, "residual", jnum(rr / nreg));
    json_object_set_new(real, "mouth_dark", jnum(real_dark_mean(r)));
    json_object_set_new(root, "real", real);
    json_t *orc = json_object();
    for (int k = 0; k < NFIELDS; k++) {
        double v = oracle_mean(r, k);
        if (isfinite(v))
            json_object_set_new(orc, fields[k].key, json_real(v));
    }
    json_object_set_new(root, "oracle", orc);
    json_t *em = json_object();
    json_object_set_new(em, "spearman_path_per_s", jnum(e->rho_path));
    json_object_set_new(em, "spearman_diff_energy", jnum(e->rho_diff));
    json_object_set_new(em, "lnfit_path_slope", jnum(e->slope));
    json_object_set_new(em, "lnfit_path_intercept", jnum(e->intercept));
    json_object_set_new(em, "lnfit_path_r2", jnum(e->r2));
    json_object_set_new(em, "lnfit_diff_slope", jnum(e->slope_d));
    json_object_set_new(em, "lnfit_diff_intercept", jnum(e->intercept_d));
    json_object_set_new(em, "lnfit_diff_r2", jnum(e->r2_d));
    json_object_set_new(em, "alpha_matching_real_path", jnum(e->alpha_real));
    json_object_set_new(root, "emphasis", em);
    if ((rc = evs_atomic_new(&at, path, "eval")) < 0)
        goto end;
    if (json_dump_file(root, evs_atomic_path(at), JSON_INDENT(1) | JSON_REAL_PRECISION(6)) < 0) {
        rc = evs_fail(EVS_ERR_IO, "eval", "%s: cannot write", path);
        goto end;
    }
    rc = evs_atomic_commit(&at);
end:
    evs_atomic_abort(&at);
    free(va), free(vb);
    json_decref(root);
    return rc;
}

/* ------------------------------------------------------------ Markdown */

static int write_md(const EvsEvalResult *r, const Emph *e, const char *path)
{
    EvsAtomic *at = NULL;
    int rc = evs_atomic_new(&at, path, "eval"), nreg = 0;
    if (rc < 0)
        return rc;
    FILE *f;
    if ((rc = evs_atomic_file(at, &f, "w")) < 0)
        goto end;
    for (int i = 0; i < r->nclips; i++)
        nreg += r->clips[i].registered;
    fprintf(f, "# evs eval: %s\n\n%d held-out clips, %d scored (means over scored clips).\n\n",
            r->model_path, r->nclips, nreg);
    static const char *cols[] = {
        "mouth_ssim",   "mouth_psnr",     "mouth_rmse",  "face_ssim",  "face_psnr",  "coef_rmse",
        "coef_pearson", "coef_r_centred", "gv_ratio",    "dtw",        "path_per_s", "diff_energy",
        "nn_dist",      "residual",       "mouth_sharp", "mouth_dark", "seam"};
    int ncols = (int)(sizeof(cols) / sizeof(cols[0]));
    fprintf(f, "| system |");
    for (int c = 0; c < ncols; c++)
        fprintf(f, " %s |", fields[field_index(cols[c])].title);
    fprintf(f, " lip-sync ratio (image) | lip-sync ratio (coef) | lip-sync ratio (centred coef) "
               "| frame change p99 |\n|---|");
    for (int c = 0; c < ncols + 4; c++)
        fprintf(f, "---|");
    fprintf(f, "\n");
    for (int s = 0; s < r->nsys; s++) {
        fprintf(f, "| %s |", r->sys_name[s]);
        for (int c = 0; c < ncols; c++)
            fprintf(f, " %.4g |", sys_mean(r, s, field_index(cols[c]), NULL));
        double q[5];
        quantiles(r->change[s], r->nchange[s], q);
        fprintf(f, " %.4g | %.4g | %.4g | %.4g |\n", lipsync_mean(r, s, 0), lipsync_mean(r, s, 1),
                lipsync_mean(r, s, 2), q[2]);
    }
    double q[5], rp = 0, rd = 0, rn = 0, rr = 0;
    quantiles(r->change[r->nsys], r->nchange[r->nsys], q);
    for (int i = 0; i < r->nclips; i++)
        if (r->clips[i].registered)
            rp += r->clips[i].real_path_per_s, rd += r->clips[i].real_diff_energy,
                rn += r->clips[i].real_nn_dist, rr += r->clips[i].real_residual;
    fprintf(f, "| real (held-out) |");
    for (int c = 0; c < ncols; c++) {
        const char *k = cols[c];
        double v = !strcmp(k, "path_per_s")    ? rp / nreg
                   : !strcmp(k, "diff_energy") ? rd / nreg
                   : !strcmp(k, "nn_dist")     ? rn / nreg
                   : !strcmp(k, "residual")    ? rr / nreg
                   : !strcmp(k, "mouth_sharp") ? 1.0
                   : !strcmp(k, "mouth_dark")  ? real_dark_mean(r)
                   : !strcmp(k, "seam")        ? 1.0
                                               : NAN;
        if (isfinite(v))
            fprintf(f, " %.4g |", v);
        else
            fprintf(f, " |");
    }
    fprintf(f, " | | | %.4g |\n", q[2]);
    fprintf(f, "| oracle (own frames projected) |");
    for (int c = 0; c < ncols; c++) {
        double v = oracle_mean(r, field_index(cols[c]));
        if (isfinite(v))
            fprintf(f, " %.4g |", v);
        else
            fprintf(f, " |");
    }
    fprintf(f, " | | | |\n");
    {
        /* the real frames' own step across the mouth boundary, per frame
         * over its clip's mean: the range a seam-free paste stays in */
        double lo = INFINITY, hi = -INFINITY, sum = 0;
        int k = 0;
        for (int i = 0; i < r->nclips; i++) {
            const EvsEvalClip *c = &r->clips[i];
            if (!c->registered || !(c->real_seam > 0))
                continue;
            lo = fmin(lo, c->real_seam_lo / c->real_seam),
            hi = fmax(hi, c->real_seam_hi / c->real_seam);
            sum += c->real_seam, k++;
        }
        if (k)
            fprintf(
                f,
                "\nSeam: each system's mouth pasted into the real registered frames as --onto "
                "pastes it; \"seam step / real\" is the mean colour step across the paste "
                "boundary over the real frame's own step there (one scored frame in %d). The real "
                "frames' own step is %.3g levels on average, and from %.3g to %.3g of their "
                "clip's mean frame by frame.\n",
                3, sum / k, lo, hi);
    }
    fputc('\n', f);
    if (r->opts->nalphas < 2)
        fprintf(f, "Emphasis: one alpha scored; the fit over alpha needs two or more.\n\n");
    else
        fprintf(f,
                "Emphasis (full method over alpha): Spearman rho of mouth path/s %.3f, of mouth "
                "frame-difference energy %.3f (pooled over clips); mean path/s = %.4g + %.4g "
                "ln(alpha + 0.02), R^2 %.3f; diff energy = %.4g + %.4g ln(alpha + 0.02), "
                "R^2 %.3f.\n\n",
                e->rho_path, e->rho_diff, e->intercept, e->slope, e->r2, e->intercept_d, e->slope_d,
                e->r2_d);
    if (isfinite(e->alpha_real))
        fprintf(f,
                "By that fit the real clips' mouth motion (path/s) corresponds to alpha %.2f.\n\n",
                e->alpha_real);
    fprintf(f, "Largest frame-to-frame changes of the first system (%s):", r->sys_name[0]);
    for (int j = 0; j < 5; j++)
        if (r->jumps[0][j].change > 0)
            fprintf(f, " %s frame %d %.4f%s;", r->clips[r->jumps[0][j].clip].name,
                    r->jumps[0][j].frame, r->jumps[0][j].change,
                    r->jumps[0][j].at_join ? " (unit join)" : "");
    fprintf(f, "\n\nNot scored:");
    int none = 1;
    for (int i = 0; i < r->nclips; i++)
        if (!r->clips[i].registered)
            fprintf(f, "%s %s (%s)", none ? "" : ";", r->clips[i].name, r->clips[i].reason),
                none = 0;
    fprintf(
        f,
        "%s\n\nPlots: alpha.png (panels mouth SSIM, lip-sync ratio (centred coef), mouth path/s vs "
        "alpha; full method red dots, baselines as horizontal lines: VWS blue, linear "
        "green, PWB purple, mean-viseme orange, raw appearance brown, no context cyan, real "
        "black), traj.png (mouth "
        "coefficient %d, the one varying most within clips, over time, first scored clip: real "
        "black, full red, VWS blue, "
        "linear green, mean-viseme orange), strip.png (rows real, full, VWS, linear).\n",
        none ? " none" : "", r->traj_coef + 1);
    rc = evs_atomic_commit(&at);
end:
    evs_atomic_abort(&at);
    return rc;
}

/* ---------------------------------------------------------------- plots */

static const uint8_t RED[3] = {220, 30, 30}, BLUE[3] = {30, 60, 220}, GREEN[3] = {20, 150, 40},
                     PURPLE[3] = {140, 40, 170}, ORANGE[3] = {240, 140, 0}, BLACK[3] = {0, 0, 0},
                     GREY[3] = {200, 200, 200}, BROWN[3] = {140, 90, 40}, CYAN[3] = {0, 170, 190};

/* Curves use a 3-pixel round pen; baselines are dashed so they read apart
 * from the full method's curve at a glance. */
enum { PEN = 1, DASH = 6, DOT = 4 };

static const uint8_t *sys_colour(const EvsEvalResult *r, int s)
{
    int b = s - r->opts->nalphas;
    static const uint8_t *const base[] = {BLUE, GREEN, PURPLE, ORANGE, BROWN, CYAN};
    return b < 0 ? RED : base[b < 6 ? b : 5];
}

static void line(EvsImage *im, double x0, double y0, double x1, double y1, const uint8_t c[3],
                 int dashed)
{
    evs_draw_line_round(im, x0, y0, x1, y1, c, PEN, dashed ? DASH : 0);
}

typedef struct Panel {
    int x, y, w, h;
    double x0, x1, y0, y1;
} Panel;

static double px(const Panel *p, double x)
{
    return p->x + (x - p->x0) / (p->x1 - p->x0) * p->w;
}
static double py(const Panel *p, double y)
{
    return p->y + p->h - (y - p->y0) / (p->y1 - p->y0) * p->h;
}

static void frame_panel(EvsImage *im, const Panel *p)
{
    for (int k = 1; k < 4; k++) {
        double yy = p->y + p->h * k / 4.0;
        line(im, p->x, yy, p->x + p->w, yy, GREY, 0);
    }
    line(im, p->x, p->y, p->x + p->w, p->y, BLACK, 0);
    line(im, p->x, p->y + p->h, p->x + p->w, p->y + p->h, BLACK, 0);
    line(im, p->x, p->y, p->x, p->y + p->h, BLACK, 0);
    line(im, p->x + p->w, p->y, p->x + p->w, p->y + p->h, BLACK, 0);
}

static void range_pad(double *lo, double *hi)
{
    if (!isfinite(*lo) || !isfinite(*hi))
        *lo = 0, *hi = 1;
    double d = *hi - *lo;
    if (d <= 1e-12)
        d = fabs(*hi) > 0 ? fabs(*hi) * 0.1 : 1;
    *lo -= 0.08 * d, *hi += 0.08 * d;
}

static int new_canvas(EvsImage **im, int w, int h)
{
    int rc = evs_image_alloc(im, w, h, EVS_PIX_RGB24);
    if (rc < 0)
        return rc;
    memset((*im)->data, 255, (*im)->stride * (size_t)h);
    return 0;
}

/* Panels: mouth SSIM, lip-sync ratio (centred coefficients), mouth path/s against alpha. */
static int plot_alpha(const EvsEvalResult *r, const char *path)
{
    EvsImage *im = NULL;
    int rc = new_canvas(&im, 3 * 320 + 40, 300), na = r->opts->nalphas;
    if (rc < 0)
        return rc;
    for (int pnl = 0; pnl < 3; pnl++) {
        double v[EVS_EVAL_NSYS_MAX + 1];
        for (int s = 0; s < r->nsys; s++)
            v[s] = pnl == 0   ? sys_mean(r, s, field_index("mouth_ssim"), NULL)
                   : pnl == 1 ? lipsync_mean(r, s, 2)
                              : sys_mean(r, s, field_index("path_per_s"), NULL);
        int nv = r->nsys;
        if (pnl == 2) {
            double rp = 0;
            int n = 0;
            for (int i = 0; i < r->nclips; i++)
                if (r->clips[i].registered)
                    rp += r->clips[i].real_path_per_s, n++;
            v[nv++] = n ? rp / n : NAN;
        }
        double lo = INFINITY, hi = -INFINITY;
        for (int s = 0; s < nv; s++)
            if (isfinite(v[s]))
                lo = fmin(lo, v[s]), hi = fmax(hi, v[s]);
        range_pad(&lo, &hi);
        Panel p = {20 + pnl * 330, 20, 300, 260, -0.05, 1.05, lo, hi};
        frame_panel(im, &p);
        for (int s = na; s < nv; s++)
            if (isfinite(v[s]))
                line(im, p.x, py(&p, v[s]), p.x + p.w, py(&p, v[s]),
                     s < r->nsys ? sys_colour(r, s) : BLACK, 1);
        for (int s = 0; s + 1 < na; s++)
            if (isfinite(v[s]) && isfinite(v[s + 1]))
                line(im, px(&p, r->sys_alpha[s]), py(&p, v[s]), px(&p, r->sys_alpha[s + 1]),
                     py(&p, v[s + 1]), RED, 0);
        for (int s = 0; s < na; s++)
            if (isfinite(v[s]))
                evs_draw_disc(im, px(&p, r->sys_alpha[s]), py(&p, v[s]), DOT, RED);
    }
    rc = evs_image_write(path, im);
    evs_image_free(&im);
    return rc;
}

static int plot_traj(const EvsEvalResult *r, const char *path)
{
    EvsImage *im = NULL;
    int n = r->traj_n, na = r->opts->nalphas;
    if (n < 2 || !r->traj_real)
        return 0;
    int rc = new_canvas(&im, 900, 300);
    if (rc < 0)
        return rc;
    int show[4] = {0, na + 0, na + 1, na + 3};
    double lo = INFINITY, hi = -INFINITY;
    for (int f = 0; f < n; f++) {
        if (isfinite(r->traj_real[f]))
            lo = fmin(lo, r->traj_real[f]), hi = fmax(hi, r->traj_real[f]);
        for (int k = 0; k < 4; k++)
            if (r->traj_sys[show[k]])
                lo = fmin(lo, r->traj_sys[show[k]][f]), hi = fmax(hi, r->traj_sys[show[k]][f]);
    }
    range_pad(&lo, &hi);
    Panel p = {20, 20, 860, 260, 0, n - 1, lo, hi};
    frame_panel(im, &p);
    for (int k = 3; k >= 0; k--) {
        const double *t = r->traj_sys[show[k]];
        for (int f = 0; t && f + 1 < n; f++)
            line(im, px(&p, f), py(&p, t[f]), px(&p, f + 1), py(&p, t[f + 1]),
                 sys_colour(r, show[k]), 0);
    }
    for (int f = 0; f + 1 < n; f++)
        if (isfinite(r->traj_real[f]) && isfinite(r->traj_real[f + 1]))
            line(im, px(&p, f), py(&p, r->traj_real[f]), px(&p, f + 1), py(&p, r->traj_real[f + 1]),
                 BLACK, 0);
    rc = evs_image_write(path, im);
    evs_image_free(&im);
    return rc;
}

static int plot_strip(const EvsEvalResult *r, const char *path)
{
    EvsImage *im = NULL;
    const EvsImage *ref = r->strip[0][0];
    for (int k = 0; !ref && k < r->strip_n; k++)
        ref = r->strip[1][k];
    if (!ref || !r->strip_n)
        return 0;
    int W = ref->width, H = ref->height, g = 4;
    int rc = new_canvas(&im, r->strip_n * (W + g) - g, 4 * (H + g) - g);
    if (rc < 0)
        return rc;
    for (int row = 0; row < 4; row++)
        for (int k = 0; k < r->strip_n; k++) {
            const EvsImage *s = r->strip[row][k];
            if (!s)
                continue;
            for (int y = 0; y < H; y++)
                for (int x = 0; x < W; x++)
                    for (int c = 0; c < 3; c++) {
                        float v = EVS_IMG_F(s, x, y, c);
                        v = v < 0 ? 0 : v > 1 ? 1 : v;
                        EVS_IMG_U8(im, k * (W + g) + x, row * (H + g) + y, c) =
                            (uint8_t)lrintf(v * 255);
                    }
        }
    rc = evs_image_write(path, im);
    evs_image_free(&im);
    return rc;
}

int evs__eval_report_write(const EvsEvalResult *r, const char *dir)
{
    char p[4096];
    int rc;
    if (mkdir(dir, 0777) < 0 && errno != EEXIST)
        return evs_fail(EVS_ERROR(errno), "eval", "%s: %s", dir, strerror(errno));
    Emph e;
    emphasis(r, &e);
    snprintf(p, sizeof(p), "%s/report.json", dir);
    if ((rc = write_json(r, &e, p)) < 0)
        return rc;
    snprintf(p, sizeof(p), "%s/report.md", dir);
    if ((rc = write_md(r, &e, p)) < 0)
        return rc;
    snprintf(p, sizeof(p), "%s/alpha.png", dir);
    if ((rc = plot_alpha(r, p)) < 0)
        return rc;
    snprintf(p, sizeof(p), "%s/traj.png", dir);
    if ((rc = plot_traj(r, p)) < 0)
        return rc;
    snprintf(p, sizeof(p), "%s/strip.png", dir);
    if ((rc = plot_strip(r, p)) < 0)
        return rc;
    return 0;
}
