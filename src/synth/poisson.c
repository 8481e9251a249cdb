/* Membrane interpolation for gradient-domain pastes (poisson.h; Pérez et
 * al. 2003, eq. 7 with a zero guidance field, solved for the correction
 * h = f - src): geometric multigrid on the masked grid. Each level halves
 * the grid; a coarse cell is unknown when all four of its children are
 * (with "any", the coarse region outgrows the fine one and the corrections
 * overshoot: the cycles diverged).
 * Full multigrid, then V-cycles of red-black Gauss-Seidel, residuals summed
 * into the coarse cell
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
/* Smoothing sweeps before and after each coarse correction, and V-cycles
 * on the finest grid after the full-multigrid start: together within 0.3 %
 * of the border values' range of the converged answer (0.1-0.2 % on the
 * test grids, tests/test_synth_poisson.c), while 1 cycle was 0.5-0.6 % and
 * 2 + 2 sweeps 0.4 %. */
#define PRE_SWEEPS 3
#define POST_SWEEPS 3

#define CYCLES 2

/* A level's layout, which depends on the mask alone (EvsMembranePlan). */
typedef struct Level {
    int w, h, pw;      /* grid and padded row (w + 2) */
    uint8_t *m;        /* (w + 2) (h + 2): 1 unknown */
    uint8_t *ok;       /* fixed cells whose value is border data */
    int *idx, nred, n; /* unknowns' padded indices, red (x + y even) first */
    int *par;          /* per unknown: its coarse cell's padded index */
    int *sx, *sy;      /* per unknown: step to the coarse neighbour it
                          interpolates from (+-1, +-coarse row) */
    size_t cap;        /* padded pixels allocated */
} Level;

/* The values of a level: nch floats a padded pixel. */
typedef struct Values {
    float *u, *f; /* values, right-hand side */
    size_t cap;   /* floats allocated, each */
} Values;

struct EvsMembranePlan {
    Level lv[MAX_LEVELS];
    int nlv, w, h;
};

struct EvsMembrane {
    EvsMembranePlan own; /* evs__membrane_solve's plan, remade per call */
    Values val[MAX_LEVELS];
    const EvsMembranePlan *p; /* the plan of the solve under way */
    int nch;
};

static void level_release(Level *l)
{
    free(l->m), free(l->ok), free(l->idx);
    free(l->par), free(l->sx), free(l->sy);
    memset(l, 0, sizeof(*l));
}

static void plan_release(EvsMembranePlan *p)
{
    for (int k = 0; k < MAX_LEVELS; k++)
        level_release(&p->lv[k]);
    p->nlv = 0;
}

void evs__membrane_free(EvsMembrane **self)
{
    if (!self || !*self)
        return;
    plan_release(&(*self)->own);
    for (int k = 0; k < MAX_LEVELS; k++)
        free((*self)->val[k].u), free((*self)->val[k].f);
    free(*self);
    *self = NULL;
}

int evs__membrane_new(EvsMembrane **out)
{
    if (!(*out = calloc(1, sizeof(**out))))
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    return 0;
}

void evs__membrane_plan_free(EvsMembranePlan **self)
{
    if (!self || !*self)
        return;
    plan_release(*self);
    free(*self);
    *self = NULL;
}

static int level_size(Level *l, int w, int h)
{
    size_t n = (size_t)(w + 2) * (h + 2);
    l->w = w, l->h = h, l->pw = w + 2;
    if (n > l->cap) {
        free(l->m), free(l->ok), free(l->idx);
        free(l->par), free(l->sx), free(l->sy);
        l->par = malloc(sizeof(int) * n);
        l->sx = malloc(sizeof(int) * n);
        l->sy = malloc(sizeof(int) * n);
        l->m = malloc(n);
        l->ok = malloc(n);
        l->idx = malloc(sizeof(int) * n);
        l->cap = n;
        if (!l->m || !l->ok || !l->idx || !l->par || !l->sx || !l->sy) {
            level_release(l);
            return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
        }
    }
    memset(l->m, 0, n);
    memset(l->ok, 0, n);
    return 0;
}

/* The unknowns' list, red then black, from the mask, with where each
 * sits on the coarser grid of row length cpw (fine x at coarse
 * (x - 0.5) / 2: 3/4 of the weight on its cell, the rest on the neighbour
 * on its side). */
static void level_list(Level *l, int cpw)
{
    l->n = 0;
    for (int pass = 0; pass < 2; pass++) {
        for (int y = 0; y < l->h; y++)
            for (int x = (y + pass) & 1; x < l->w; x += 2) {
                int p = (y + 1) * l->pw + x + 1;
                if (!l->m[p])
                    continue;
                l->par[l->n] = (y / 2 + 1) * cpw + x / 2 + 1;
                l->sx[l->n] = x & 1 ? 1 : -1;
                l->sy[l->n] = y & 1 ? cpw : -cpw;
                l->idx[l->n++] = p;
            }
        if (!pass)
            l->nred = l->n;
    }
}

/* Red-black Gauss-Seidel: u = (f + sum of the 4 neighbours) / 4. */
static inline void smooth_n(const Level *l, Values *d, int nch, int sweeps)
{
    size_t up = (size_t)l->pw * nch;
    float *u = d->u;
    const float *f = d->f;
    for (int s = 0; s < sweeps; s++)
        for (int k = 0; k < l->n; k++) {
            size_t i = (size_t)l->idx[k] * nch;
            for (int c = 0; c < nch; c++, i++)
                u[i] = 0.25f * (f[i] + u[i - nch] + u[i + nch] + u[i - up] + u[i + up]);
        }
}

/* with the channel count a constant for the common case (RGB) */
static void smooth(const Level *l, Values *d, int nch, int sweeps)
{
    if (nch == 3)
        smooth_n(l, d, 3, sweeps);
    else
        smooth_n(l, d, nch, sweeps);
}

/* r = f - A u at the unknowns, summed into the coarse level's f. */
static inline void restrict_n(const Level *l, const Values *d, const Level *c, Values *cd, int nch)
{
    size_t up = (size_t)l->pw * nch;
    const float *u = d->u, *f = d->f;
    memset(cd->f, 0, sizeof(float) * (size_t)(c->w + 2) * (c->h + 2) * nch);
    memset(cd->u, 0, sizeof(float) * (size_t)(c->w + 2) * (c->h + 2) * nch);
    for (int k = 0; k < l->n; k++) {
        int q = l->par[k];
        if (!c->m[q])
            continue;
        size_t i = (size_t)l->idx[k] * nch;
        float *cf = cd->f + (size_t)q * nch;
        for (int ch = 0; ch < nch; ch++, i++)
            cf[ch] += f[i] - (4 * u[i] - u[i - nch] - u[i + nch] - u[i - up] - u[i + up]);
    }
}

/* u += the bilinear interpolation of the coarse correction (zero outside
 * the coarse unknowns). */
static inline void prolong_n(const Level *l, Values *d, const Values *cd, int nch)
{
    for (int k = 0; k < l->n; k++) {
        const float *a = cd->u + (size_t)l->par[k] * nch;
        const float *b = a + (ptrdiff_t)l->sx[k] * nch, *e0 = a + (ptrdiff_t)l->sy[k] * nch;
        const float *e = e0 + (ptrdiff_t)l->sx[k] * nch;
        float *o = d->u + (size_t)l->idx[k] * nch;
        for (int ch = 0; ch < nch; ch++)
            o[ch] += 0.5625f * a[ch] + 0.1875f * (b[ch] + e0[ch]) + 0.0625f * e[ch];
    }
}

static void restrict_residual(const Level *l, const Values *d, const Level *c, Values *cd, int nch)
{
    if (nch == 3)
        restrict_n(l, d, c, cd, 3);
    else
        restrict_n(l, d, c, cd, nch);
}

static void prolong(const Level *l, Values *d, const Values *cd, int nch)
{
    if (nch == 3)
        prolong_n(l, d, cd, 3);
    else
        prolong_n(l, d, cd, nch);
}

static void vcycle(EvsMembrane *s, int k)
{
    const EvsMembranePlan *p = s->p;
    const Level *l = &p->lv[k];
    Values *d = &s->val[k];
    if (k == p->nlv - 1) {
        /* a few cells: plain sweeps converge */
        smooth(l, d, s->nch, 4 * (l->w + l->h) + 8);
        return;
    }
    smooth(l, d, s->nch, PRE_SWEEPS);
    restrict_residual(l, d, &p->lv[k + 1], &s->val[k + 1], s->nch);
    vcycle(s, k + 1);
    prolong(l, d, &s->val[k + 1], s->nch);
    smooth(l, d, s->nch, POST_SWEEPS);
}

/* The levels of a w x h mask into @p p (its allocations reused). */
static int plan_make(EvsMembranePlan *p, int w, int h, const uint8_t *mask)
{
    int rc;
    if (w < 1 || h < 1)
        return evs_fail(EVS_ERR_INVAL, "synth", "membrane: bad grid %dx%d", w, h);
    p->w = w, p->h = h;
    /* levels down to a few cells across */
    p->nlv = 0;
    for (int lw = w, lh = h; p->nlv < MAX_LEVELS; lw = (lw + 1) / 2, lh = (lh + 1) / 2) {
        if ((rc = level_size(&p->lv[p->nlv], lw, lh)) < 0)
            return rc;
        p->nlv++;
        if (lw <= 4 || lh <= 4)
            break;
    }
    Level *l0 = &p->lv[0];
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            l0->m[(y + 1) * l0->pw + x + 1] =
                mask[(size_t)y * w + x] && x > 0 && y > 0 && x < w - 1 && y < h - 1;
    for (int k = 1; k < p->nlv; k++) {
        Level *f = &p->lv[k - 1], *c = &p->lv[k];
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
    for (int k = 0; k < p->nlv; k++)
        level_list(&p->lv[k], k + 1 < p->nlv ? p->lv[k + 1].pw : 0);
    /* border data: the fixed pixels next to an unknown (the only ones
     * the answer depends on), and a coarse fixed cell with a child that
     * holds some */
    for (int k = 0; k < l0->n; k++) {
        int q = l0->idx[k];
        l0->ok[q - 1] = !l0->m[q - 1], l0->ok[q + 1] = !l0->m[q + 1];
        l0->ok[q - l0->pw] = !l0->m[q - l0->pw], l0->ok[q + l0->pw] = !l0->m[q + l0->pw];
    }
    for (int k = 1; k < p->nlv; k++) {
        Level *f = &p->lv[k - 1], *c = &p->lv[k];
        for (int y = 0; y < c->h; y++)
            for (int x = 0; x < c->w; x++) {
                int q = (y + 1) * c->pw + x + 1, cnt = 0;
                for (int j = 0; j < 4 && !c->m[q]; j++) {
                    int fx = 2 * x + (j & 1), fy = 2 * y + (j >> 1);
                    cnt += fx < f->w && fy < f->h && f->ok[(fy + 1) * f->pw + fx + 1];
                }
                c->ok[q] = cnt > 0;
            }
    }
    return 0;
}

int evs__membrane_plan_set(EvsMembranePlan *self, int w, int h, const uint8_t *mask)
{
    return plan_make(self, w, h, mask);
}

int evs__membrane_plan_new(EvsMembranePlan **out, int w, int h, const uint8_t *mask)
{
    EvsMembranePlan *p = calloc(1, sizeof(*p));
    *out = NULL;
    if (!p)
        return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
    int rc = plan_make(p, w, h, mask);
    if (rc < 0) {
        evs__membrane_plan_free(&p);
        return rc;
    }
    *out = p;
    return 0;
}

int evs__membrane_solve_plan(EvsMembrane *self, const EvsMembranePlan *plan, float *v, int nch)
{
    EvsMembrane *s = self;
    if (nch < 1 || nch > 4)
        return evs_fail(EVS_ERR_INVAL, "synth", "membrane: bad channel count %d", nch);
    s->nch = nch, s->p = plan;
    int w = plan->w;
    for (int k = 0; k < plan->nlv; k++) {
        const Level *l = &plan->lv[k];
        Values *d = &s->val[k];
        size_t n = (size_t)(l->w + 2) * (l->h + 2) * nch;
        if (n > d->cap) {
            free(d->u), free(d->f);
            d->u = malloc(sizeof(float) * n), d->f = malloc(sizeof(float) * n);
            d->cap = n;
            if (!d->u || !d->f) {
                free(d->u), free(d->f);
                memset(d, 0, sizeof(*d));
                return evs_fail(EVS_ERR_NOMEM, "synth", "out of memory");
            }
        }
        memset(d->u, 0, sizeof(float) * n);
        memset(d->f, 0, sizeof(float) * n);
    }
    const Level *l0 = &plan->lv[0];
    /* unknowns start at zero; fixed pixels hold their values */
    for (int y = 0; y < plan->h; y++)
        for (int x = 0; x < w; x++) {
            int q = (y + 1) * l0->pw + x + 1;
            for (int c = 0; c < nch && !l0->m[q]; c++)
                s->val[0].u[(size_t)q * nch + c] = v[((size_t)y * w + x) * nch + c];
        }
    /* Full multigrid: the border data carried down (each coarse fixed
     * cell the mean of its children holding border data), the coarsest
     * grid solved, and each finer level started from the coarser answer
     * interpolated, then given one cycle; the finest then gets CYCLES. */
    for (int k = 1; k < plan->nlv; k++) {
        const Level *f = &plan->lv[k - 1], *c = &plan->lv[k];
        const float *fu = s->val[k - 1].u;
        float *cu = s->val[k].u;
        for (int y = 0; y < c->h; y++)
            for (int x = 0; x < c->w; x++) {
                int q = (y + 1) * c->pw + x + 1, cnt = 0;
                if (!c->ok[q])
                    continue; /* unknown, or no border data: stays 0 */
                float acc[4] = {0, 0, 0, 0};
                for (int j = 0; j < 4; j++) {
                    int fx = 2 * x + (j & 1), fy = 2 * y + (j >> 1);
                    int p = (fy + 1) * f->pw + fx + 1;
                    if (fx >= f->w || fy >= f->h || !f->ok[p])
                        continue;
                    for (int ch = 0; ch < nch; ch++)
                        acc[ch] += fu[(size_t)p * nch + ch];
                    cnt++;
                }
                for (int ch = 0; ch < nch; ch++)
                    cu[(size_t)q * nch + ch] = acc[ch] / cnt;
            }
    }
    for (int k = plan->nlv - 1; k >= 0; k--) {
        const Level *l = &plan->lv[k];
        if (k + 1 < plan->nlv) {
            /* the coarser answer, values this time (not a correction) */
            for (int i = 0; i < l->n; i++)
                for (int ch = 0; ch < nch; ch++)
                    s->val[k].u[(size_t)l->idx[i] * nch + ch] = 0;
            prolong(l, &s->val[k], &s->val[k + 1], nch);
        }
        for (int it = 0; it < (k ? 1 : CYCLES) && l->n; it++)
            vcycle(s, k);
    }
    for (int k = 0; k < l0->n; k++) {
        int q = l0->idx[k], x = q % l0->pw - 1, y = q / l0->pw - 1;
        for (int c = 0; c < nch; c++)
            v[((size_t)y * w + x) * nch + c] = s->val[0].u[(size_t)q * nch + c];
    }
    s->p = NULL;
    return 0;
}

int evs__membrane_solve(EvsMembrane *self, float *v, int w, int h, int nch, const uint8_t *mask)
{
    if (w < 1 || h < 1 || nch < 1 || nch > 4)
        return evs_fail(EVS_ERR_INVAL, "synth", "membrane: bad grid %dx%dx%d", w, h, nch);
    int rc = plan_make(&self->own, w, h, mask);
    return rc < 0 ? rc : evs__membrane_solve_plan(self, &self->own, v, nch);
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
