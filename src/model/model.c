/* The in-memory PSFAM (paper II-B): freeing, consistency checks, and the
 * texture algebra of eqs. 1-3 (reconstruct t = U c + m, project
 * c = U^T (t - m), compose the face from feathered region masks). */
#include "evs_model.h"
#include "model_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void evs__strv_free(char ***v, int n)
{
    if (!*v)
        return;
    for (int i = 0; i < n; i++)
        free((*v)[i]);
    free(*v);
    *v = NULL;
}

void evs__region_clear(EvsRegion *r)
{
    free(r->weight);
    free(r->pix);
    free(r->mean);
    free(r->basis);
    free(r->sv);
    free(r->coeffs);
    memset(r, 0, sizeof(*r));
}

void evs_model_free(EvsModel **self)
{
    EvsModel *m = *self;
    if (!m)
        return;
    for (int r = 0; r < m->nregions && m->regions; r++)
        evs__region_clear(&m->regions[r]);
    free(m->regions);
    free(m->face_mask);
    free(m->background);
    free(m->source_frame);
    free(m->frames);
    free(m->segments);
    free(m->units);
    evs__strv_free(&m->viseme_names, m->nvisemes);
    evs__strv_free(&m->phone_names, m->nphones);
    evs__strv_free(&m->clip_names, m->nclips);
    free(m->clip_frames);
    free(m->clip_lost);
    free(m->avis);
    evs_samples_free(&m->samples);
    evs_samples_free(&m->carrier);
    free(m->carrier_frame);
    evs_file_unmap(m->map, m->map_len);
    free(m);
    *self = NULL;
}

int evs_model_region_find(const EvsModel *self, const char *name)
{
    for (int r = 0; r < self->nregions; r++)
        if (!strcmp(self->regions[r].name, name))
            return r;
    return -1;
}

#define BAD(...) evs_fail(EVS_ERR_FORMAT, "model", __VA_ARGS__)

static int all_finite(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

int evs_model_validate(const EvsModel *m, const char *name)
{
    if (m->width <= 0 || m->height <= 0 || m->width > 4096 || m->height > 4096)
        return BAD("%s: bad canonical frame %dx%d", name, m->width, m->height);
    size_t npx = (size_t)m->width * m->height;
    if (m->nregions < 1 || m->nregions > EVS__MAX_REGIONS)
        return BAD("%s: bad region count %d", name, m->nregions);
    if (m->mouth < 0 || m->mouth >= m->nregions)
        return BAD("%s: bad mouth region index %d", name, m->mouth);
    if (m->nframes < 0 || m->nsegments < 0 || m->nunits < 0 || m->nclips < 0 || m->nphones < 0 ||
        m->nvisemes < 0)
        return BAD("%s: negative count", name);
    /* CRC-valid files can still hold values that render black patches. */
    if (!(m->fps >= 1 && m->fps <= 1000))
        return BAD("%s: frame rate %g outside [1, 1000]", name, m->fps);
    if (!all_finite(m->face_box, 4) || !all_finite(m->source_warp, 4))
        return BAD("%s: face box or source warp is not finite", name);
    if (!m->face_mask || !m->background)
        return BAD("%s: missing face mask or background", name);
    for (size_t i = 0; i < npx; i++)
        if (m->face_mask[i] != 0.0f && m->face_mask[i] != 1.0f)
            return BAD("%s: face mask is not binary at pixel %zu", name, i);
    for (int r = 0; r < m->nregions; r++) {
        const EvsRegion *R = &m->regions[r];
        if (R->npix < 1 || (size_t)R->npix > npx || R->dim != 3 * R->npix)
            return BAD("%s: region %d: bad support size %d", name, r, R->npix);
        if (R->rank < 0 || R->rank > R->dim || R->rank > EVS__MAX_RANK)
            return BAD("%s: region %d: bad rank %d", name, r, R->rank);
        if (!(R->energy >= 0 && R->energy <= 1.0 + 1e-6))
            return BAD("%s: region %d: bad retained energy %g", name, r, R->energy);
        if (!R->mean || (R->rank && (!R->basis || !R->sv)) || (R->rank && m->nframes && !R->coeffs))
            return BAD("%s: region %d: missing texture model", name, r);
        if (!all_finite(R->mean, (size_t)R->dim))
            return BAD("%s: region %d: mean texture holds NaN or Inf", name, r);
        /* orthonormal columns: no entry beyond 1 */
        for (size_t i = 0; i < (size_t)R->dim * R->rank; i++)
            if (!(fabsf(R->basis[i]) <= 1.0f + 1e-3f))
                return BAD("%s: region %d: basis entry %s at %zu", name, r,
                           isfinite(R->basis[i]) ? "beyond 1" : "NaN or Inf", i);
        for (int k = 0; k < R->rank; k++)
            if (!(R->sv[k] >= 0 && isfinite(R->sv[k])))
                return BAD("%s: region %d: singular value %d is %g", name, r, k, R->sv[k]);
        if (!all_finite(R->coeffs, (size_t)R->rank * m->nframes))
            return BAD("%s: region %d: coefficients hold NaN or Inf", name, r);
        for (int i = 0; i < R->npix; i++)
            if (R->pix[i] < 0 || (size_t)R->pix[i] >= npx || (i && R->pix[i] <= R->pix[i - 1]))
                return BAD("%s: region %d: support index %d out of order or range", name, r, i);
        for (size_t i = 0; i < npx; i++)
            if (!(R->weight[i] >= 0.0f && R->weight[i] <= 1.0f + 1e-6f))
                return BAD("%s: region %d: weight out of [0,1] at pixel %zu", name, r, i);
    }
    /* Eq. 1 with feathering: the weights must still add up to Pi. Pixels
     * with weight > 0 must lie in the support or the texture is undefined. */
    for (size_t i = 0; i < npx; i++) {
        double s = 0;
        for (int r = 0; r < m->nregions; r++)
            s += m->regions[r].weight[i];
        if (fabs(s - m->face_mask[i]) > 1e-4)
            return BAD("%s: region weights sum to %g, not %g, at pixel %zu", name, s,
                       m->face_mask[i], i);
    }
    for (int r = 0; r < m->nregions; r++) {
        const EvsRegion *R = &m->regions[r];
        int k = 0;
        for (size_t i = 0; i < npx; i++) {
            while (k < R->npix && (size_t)R->pix[k] < i)
                k++;
            int in = k < R->npix && (size_t)R->pix[k] == i;
            if (R->weight[i] > 0 && !in)
                return BAD("%s: region %d: weighted pixel %zu outside the support", name, r, i);
        }
    }
    if (!m->samples || m->samples->n != m->nframes || m->samples->width != m->width ||
        m->samples->height != m->height)
        return BAD("%s: the real samples do not match the %d kept %dx%d frames", name, m->nframes,
                   m->width, m->height);
    if (m->ncarrier < 0 ||
        (m->ncarrier && (!m->carrier || m->carrier->n != m->ncarrier ||
                         m->carrier->width != m->src_width || m->carrier->height != m->src_height)))
        return BAD("%s: the carrier frames do not match", name);
    for (int k = 0; k < m->ncarrier; k++)
        if (m->carrier_frame[k] < 0 || m->carrier_frame[k] >= m->nframes ||
            (k && m->carrier_frame[k] <= m->carrier_frame[k - 1]))
            return BAD("%s: carrier frame %d: bad model frame %d", name, k, m->carrier_frame[k]);
    for (int n = 0; n < m->nframes; n++) {
        const EvsFrame *f = &m->frames[n];
        if (!all_finite(f->warp, 4) || !isfinite(f->time) || !isfinite(f->residual))
            return BAD("%s: frame %d: warp, time or residual is not finite", name, n);
        if (f->clip < 0 || f->clip >= m->nclips)
            return BAD("%s: frame %d: bad clip %d", name, n, f->clip);
        if (f->phone < -1 || f->phone >= m->nphones || f->viseme < -1 || f->viseme >= m->nvisemes ||
            f->segment < -1 || f->segment >= m->nsegments)
            return BAD("%s: frame %d: bad phone/viseme/segment index", name, n);
    }
    for (int s = 0; s < m->nsegments; s++) {
        const EvsSegment *g = &m->segments[s];
        if (g->clip < 0 || g->clip >= m->nclips || g->phone < 0 || g->phone >= m->nphones ||
            g->viseme < 0 || g->viseme >= m->nvisemes || g->first < -1 || g->first >= m->nframes ||
            g->last < -1 || g->last >= m->nframes || g->last < g->first)
            return BAD("%s: phone occurrence %d: bad indices", name, s);
    }
    for (int u = 0; u < m->nunits; u++) {
        const EvsUnit *un = &m->units[u];
        if (un->frame < 0 || un->frame >= m->nframes || un->segment < 0 ||
            un->segment >= m->nsegments || un->phone < 0 || un->phone >= m->nphones ||
            un->viseme < 0 || un->viseme >= m->nvisemes)
            return BAD("%s: unit %d: bad indices", name, u);
    }
    for (int c = 0; c < m->nclips; c++)
        if (m->clip_frames[c] < 0 || m->clip_lost[c] < 0 || m->clip_lost[c] > m->clip_frames[c])
            return BAD("%s: clip %d: bad frame counts", name, c);
    return 0;
}

EVS_CLONES int evs_model_reconstruct_region(const EvsModel *self, float *out, int r, const float *c)
{
    if (r < 0 || r >= self->nregions)
        return evs_fail(EVS_ERR_INVAL, "model", "region %d out of range", r);
    const EvsRegion *R = &self->regions[r];
    /* Blocks of the output stay in registers/L1 while all K basis columns
     * stream past, instead of K read-modify-write passes over the whole
     * texture; each element still sums m + c_0 u_0 + c_1 u_1 + ... in
     * that order, so the result is bit-identical to the plain loop. */
    enum { BLOCK = 256 };
    size_t dim = (size_t)R->dim;
    for (size_t i0 = 0; i0 < dim; i0 += BLOCK) {
        size_t n = dim - i0 < BLOCK ? dim - i0 : BLOCK;
        float acc[BLOCK];
        memcpy(acc, R->mean + i0, sizeof(float) * n);
        for (int k = 0; k < R->rank; k++) {
            const float *u = R->basis + (size_t)k * dim + i0;
            float ck = c[k];
            if (n == BLOCK) /* a constant trip count, which GCC vectorises at -O2 */
                for (size_t i = 0; i < BLOCK; i++)
                    acc[i] += ck * u[i];
            else
                for (size_t i = 0; i < n; i++)
                    acc[i] += ck * u[i];
        }
        memcpy(out + i0, acc, sizeof(float) * n);
    }
    return 0;
}

int evs_model_project_region(const EvsModel *self, float *c, int r, const float *tex)
{
    if (r < 0 || r >= self->nregions)
        return evs_fail(EVS_ERR_INVAL, "model", "region %d out of range", r);
    const EvsRegion *R = &self->regions[r];
    for (int k = 0; k < R->rank; k++) {
        const float *u = R->basis + (size_t)k * R->dim;
        double s = 0;
        for (int i = 0; i < R->dim; i++)
            s += (double)u[i] * (tex[i] - R->mean[i]);
        c[k] = (float)s;
    }
    return 0;
}

int evs_model_project_image(const EvsModel *self, float *c, int r, const EvsImage *canon)
{
    if (r < 0 || r >= self->nregions)
        return evs_fail(EVS_ERR_INVAL, "model", "region %d out of range", r);
    if (!canon || canon->fmt != EVS_PIX_RGBF || canon->width != self->width ||
        canon->height != self->height)
        return evs_fail(EVS_ERR_INVAL, "model", "projection needs an RGBF %dx%d image", self->width,
                        self->height);
    const EvsRegion *R = &self->regions[r];
    int W = self->width;
    for (int k = 0; k < R->rank; k++) {
        const float *u = R->basis + (size_t)k * R->dim;
        double s = 0;
        for (int j = 0; j < R->npix; j++) {
            const float *px = &EVS_IMG_F(canon, R->pix[j] % W, R->pix[j] / W, 0);
            for (int ch = 0; ch < 3; ch++)
                s += (double)u[3 * j + ch] * (px[ch] - R->mean[3 * j + ch]);
        }
        c[k] = (float)s;
    }
    return 0;
}

int evs_model_render(const EvsModel *self, EvsImage *out, const float *const *coeffs)
{
    if (!out || out->fmt != EVS_PIX_RGBF || out->width != self->width ||
        out->height != self->height)
        return evs_fail(EVS_ERR_INVAL, "model", "render needs an RGBF %dx%d image", self->width,
                        self->height);
    int W = self->width, H = self->height, rc = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            float keep = 1.0f - self->face_mask[i];
            for (int ch = 0; ch < 3; ch++)
                EVS_IMG_F(out, x, y, ch) = keep * self->background[3 * i + ch] * (1.0f / 255.0f);
        }
    int maxdim = 0;
    for (int r = 0; r < self->nregions; r++)
        if (self->regions[r].dim > maxdim)
            maxdim = self->regions[r].dim;
    float *tex = malloc(sizeof(float) * (size_t)maxdim);
    if (!tex)
        return evs_fail(EVS_ERR_NOMEM, "model", "out of memory");
    for (int r = 0; r < self->nregions; r++) {
        const EvsRegion *R = &self->regions[r];
        if ((rc = evs_model_reconstruct_region(self, tex, r, coeffs[r])) < 0)
            goto end;
        for (int k = 0; k < R->npix; k++) {
            int p = R->pix[k], x = p % W, y = p / W;
            float w = R->weight[p];
            for (int ch = 0; ch < 3; ch++)
                EVS_IMG_F(out, x, y, ch) += w * tex[3 * k + ch];
        }
    }
end:
    free(tex);
    return rc;
}
