/* Membrane interpolation for gradient-domain pastes (poisson.h; Pérez et
 * al. 2003, eq. 7 with a zero guidance field, solved for the correction
 * h = f - src): geometric multigrid on the masked grid. Each level halves
 * the grid; a coarse cell is unknown when all four of its children are
 * (with "any", the coarse region outgrows the fine one and the corrections
 * overshoot: the cycles diverged).
 * V-cycles of red-black Gauss-Seidel, residuals summed into the coarse cell
 * (the 5-point operator at twice the spacing is a quarter as strong), the
 * coarse correction interpolated bilinearly (zero outside the coarse
 * unknowns, as the error is at fixed pixels).
 */
#include "poisson.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "evs_core.h"

#define MAX_LEVELS 12
/* Smoothing sweeps before and after each coarse correction, and V-cycles:
 * each cycle cuts the error about fivefold; four leave it below 0.2 % of
 * the border values' range (tests/test_synth_poisson.c checks it). */
#define PRE_SWEEPS 3
#define POST_SWEEPS 3

#define CYCLES 4

typedef struct Level {
    int w, h, pw;      /* grid and padded row (w + 2) */
    uint8_t *m;        /* (w + 2) (h + 2): 1 unknown */
    float *u, *f;      /* nch floats a padded pixel: values, right-hand side */
    float *r;          /* residual */
    int *idx, nred, n; /* unknowns' padded indices, red (x + y even) first */
    size_t cap;        /* padded pixels allocated */
} Level;

struct EvsMembrane {
    Level lv[MAX_LEVELS];
    int nlv, nch;
};

static void level_release(Level *l)
{
    free(l->m), free(l->u), free(l->f), free(l->r), free(l->idx);
    memset(l, 0, sizeof(*l));
}

void evs__membrane_free(EvsMembrane **self)
{
    if (!self || !*self)
        return;
    for (int k = 0; k < MAX_LEVELS; k++)
        level_release(&(*self)->lv[k]);
    free(*self);
    *self = NULL;
}

int evs__membrane_new(EvsMembrane **out)
{
    if (!(*out = calloc(1, sizeof(**out))))
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    return 0;
}

static int level_size(Level *l, int w, int h, int nch)
{
    size_t n = (size_t)(w + 2) * (h + 2);
    l->w = w, l->h = h, l->pw = w + 2;
    if (n > l->cap) {
        free(l->m), free(l->u), free(l->f), free(l->r), free(l->idx);
        l->m = malloc(n);
        l->u = malloc(sizeof(float) * n * 4);
        l->f = malloc(sizeof(float) * n * 4);
        l->r = malloc(sizeof(float) * n * 4);
        l->idx = malloc(sizeof(int) * n);
        l->cap = n;
        if (!l->m || !l->u || !l->f || !l->r || !l->idx) {
            level_release(l);
            return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        }
    }
    memset(l->m, 0, n);
    memset(l->u, 0, sizeof(float) * n * nch);
    memset(l->f, 0, sizeof(float) * n * nch);
    return 0;
}

/* The unknowns' list, red then black, from the mask. */
static void level_list(Level *l)
{
    l->n = 0;
    for (int pass = 0; pass < 2; pass++) {
        for (int y = 0; y < l->h; y++)
            for (int x = (y + pass) & 1; x < l->w; x += 2) {
                int p = (y + 1) * l->pw + x + 1;
                if (l->m[p])
                    l->idx[l->n++] = p;
            }
        if (!pass)
            l->nred = l->n;
    }
}

/* Red-black Gauss-Seidel: u = (f + sum of the 4 neighbours) / 4. */
static void smooth(Level *l, int nch, int sweeps)
{
    int pw = l->pw;
    float *u = l->u;
    const float *f = l->f;
    for (int s = 0; s < sweeps; s++)
        for (int k = 0; k < l->n; k++) {
            int p = l->idx[k];
            for (int c = 0; c < nch; c++) {
                size_t i = (size_t)p * nch + c;
                u[i] = 0.25f * (f[i] + u[i - nch] + u[i + nch] + u[i - (size_t)pw * nch] +
                                u[i + (size_t)pw * nch]);
            }
        }
}

/* r = f - A u at the unknowns, summed into the coarse level's f. */
static void restrict_residual(Level *l, Level *c, int nch)
{
    int pw = l->pw;
    const float *u = l->u, *f = l->f;
    memset(c->f, 0, sizeof(float) * (size_t)(c->w + 2) * (c->h + 2) * nch);
    memset(c->u, 0, sizeof(float) * (size_t)(c->w + 2) * (c->h + 2) * nch);
    for (int k = 0; k < l->n; k++) {
        int p = l->idx[k], x = p % pw - 1, y = p / pw - 1;
        int q = (y / 2 + 1) * c->pw + x / 2 + 1;
        for (int ch = 0; ch < nch; ch++) {
            size_t i = (size_t)p * nch + ch;
            float r = f[i] - (4 * u[i] - u[i - nch] - u[i + nch] - u[i - (size_t)pw * nch] -
                              u[i + (size_t)pw * nch]);
            if (c->m[q])
                c->f[(size_t)q * nch + ch] += r;
        }
    }
}

/* u += the bilinear interpolation of the coarse correction. */
static void prolong(Level *l, const Level *c, int nch)
{
    int pw = l->pw, cpw = c->pw;
    for (int k = 0; k < l->n; k++) {
        int p = l->idx[k], x = p % pw - 1, y = p / pw - 1;
        /* fine x sits at coarse (x - 0.5) / 2: 3/4 of the nearer cell */
        int cx = x / 2 + 1, cy = y / 2 + 1, dx = x & 1 ? 1 : -1, dy = y & 1 ? 1 : -1;
        const float *a = c->u + ((size_t)cy * cpw + cx) * nch;
        const float *b = c->u + ((size_t)cy * cpw + cx + dx) * nch;
        const float *d = c->u + ((size_t)(cy + dy) * cpw + cx) * nch;
        const float *e = c->u + ((size_t)(cy + dy) * cpw + cx + dx) * nch;
        for (int ch = 0; ch < nch; ch++)
            l->u[(size_t)p * nch + ch] +=
                0.5625f * a[ch] + 0.1875f * (b[ch] + d[ch]) + 0.0625f * e[ch];
    }
}

static void vcycle(EvsMembrane *s, int k)
{
    Level *l = &s->lv[k];
    if (k == s->nlv - 1) {
        /* a few cells: plain sweeps converge */
        smooth(l, s->nch, 4 * (l->w + l->h) + 8);
        return;
    }
    smooth(l, s->nch, PRE_SWEEPS);
    restrict_residual(l, &s->lv[k + 1], s->nch);
    vcycle(s, k + 1);
    prolong(l, &s->lv[k + 1], s->nch);
    smooth(l, s->nch, POST_SWEEPS);
}

int evs__membrane_solve(EvsMembrane *self, float *v, int w, int h, int nch, const uint8_t *mask)
{
    EvsMembrane *s = self;
    int rc;
    if (w < 1 || h < 1 || nch < 1 || nch > 4)
        return evs_fail(EVS_ERR_INVAL, "synth", "membrane: bad grid %dx%dx%d", w, h, nch);
    s->nch = nch;
    /* levels down to a few cells across */
    s->nlv = 0;
    for (int lw = w, lh = h; s->nlv < MAX_LEVELS; lw = (lw + 1) / 2, lh = (lh + 1) / 2) {
        if ((rc = level_size(&s->lv[s->nlv], lw, lh, nch)) < 0)
            return rc;
        s->nlv++;
        if (lw <= 4 || lh <= 4)
            break;
    }
    Level *l0 = &s->lv[0];
    for (int y = 0; y < h; y++) {
        for (int x = 0; x < w; x++) {
            int p = (y + 1) * l0->pw + x + 1;
            l0->m[p] = mask[(size_t)y * w + x] && x > 0 && y > 0 && x < w - 1 && y < h - 1;
            /* unknowns start at zero; fixed pixels hold their values */
            for (int c = 0; c < nch && !l0->m[p]; c++)
                l0->u[(size_t)p * nch + c] = v[((size_t)y * w + x) * nch + c];
        }
    }
    for (int k = 1; k < s->nlv; k++) {
        Level *f = &s->lv[k - 1], *c = &s->lv[k];
        for (int y = 0; y < c->h; y++)
            for (int x = 0; x < c->w; x++) {
                int all = 1;
                for (int j = 0; j < 4; j++) {
                    int fx = 2 * x + (j & 1), fy = 2 * y + (j >> 1);
                    all &= fx < f->w && fy < f->h && f->m[(fy + 1) * f->pw + fx + 1];
                }
                c->m[(y + 1) * c->pw + x + 1] = all;
            }
    }
    for (int k = 0; k < s->nlv; k++)
        level_list(&s->lv[k]);
    /* a start near the answer: each unknown the mean of the fixed values
     * around the region makes the first cycle's job the shape alone */
    double mean[4] = {0, 0, 0, 0};
    int nb = 0;
    for (int k = 0; k < l0->n; k++) {
        int p = l0->idx[k];
        const int nbr[4] = {p - 1, p + 1, p - l0->pw, p + l0->pw};
        for (int j = 0; j < 4; j++)
            if (!l0->m[nbr[j]]) {
                for (int c = 0; c < nch; c++)
                    mean[c] += l0->u[(size_t)nbr[j] * nch + c];
                nb++;
            }
    }
    for (int k = 0; k < l0->n && nb; k++)
        for (int c = 0; c < nch; c++)
            l0->u[(size_t)l0->idx[k] * nch + c] = (float)(mean[c] / nb);
    for (int it = 0; it < CYCLES && l0->n; it++)
        vcycle(s, 0);
    for (int k = 0; k < l0->n; k++) {
        int p = l0->idx[k], x = p % l0->pw - 1, y = p / l0->pw - 1;
        for (int c = 0; c < nch; c++)
            v[((size_t)y * w + x) * nch + c] = l0->u[(size_t)p * nch + c];
    }
    return 0;
}

int evs__membrane_solve_exact(float *v, int w, int h, int nch, const uint8_t *mask)
{
    size_t n = (size_t)w * h * nch;
    double *d = malloc(sizeof(double) * (n + 1));
    if (!d)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    for (size_t i = 0; i < n; i++)
        d[i] = v[i];
    /* SOR in place, in double so that it can converge far below the
     * multigrid's error; the fixed pixels are v itself */
    int sweeps = 0;
    for (; sweeps < 100000; sweeps++) {
        double change = 0;
        for (int y = 1; y < h - 1; y++)
            for (int x = 1; x < w - 1; x++) {
                if (!mask[(size_t)y * w + x])
                    continue;
                for (int c = 0; c < nch; c++) {
                    double *p = d + ((size_t)y * w + x) * nch + c;
                    double g = 0.25 *
                               (p[-nch] + p[nch] + p[-(ptrdiff_t)w * nch] + p[(ptrdiff_t)w * nch]),
                           e = 1.9 * (g - *p);
                    *p += e;
                    change = fmax(change, fabs(e));
                }
            }
        if (change < 1e-7)
            break;
    }
    for (int y = 1; y < h - 1; y++)
        for (int x = 1; x < w - 1; x++)
            for (int c = 0; c < nch && mask[(size_t)y * w + x]; c++)
                v[((size_t)y * w + x) * nch + c] = (float)d[((size_t)y * w + x) * nch + c];
    free(d);
    return sweeps + 1;
}
