/* Region composition in the gradient domain (src/synth/render.c,
 * gradient_setup): inside the core of every region but the largest the
 * composite is the region's texture plus a harmonic correction, so the
 * texture's own detail is kept whole and the correction is smooth, and the
 * step at the core's edge is under 0.6 of the feathered blend's. The
 * carrier renderer (feathered regions, its paste being the gradient-domain
 * step) fails the harmonic check, so the check can fail. */
#include "check.h"
#include "evs_synth.h"
#include "test_synth_fixture.h"

/* largest |discrete Laplacian of canon - tex| over core pixels of region r
 * away from the face-mask edge (the point-spread blur), and the largest
 * step from a core pixel to a non-core neighbour less the texture's */
static void measure(const EvsModel *m, const EvsImage *canon, int r, float *const *tex, double *lap,
                    double *step, int *n)
{
    const EvsRegion *R = &m->regions[r];
    int W = m->width, H = m->height;
    int *k_of = malloc(sizeof(int) * (size_t)W * H);
    for (int i = 0; i < W * H; i++)
        k_of[i] = -1;
    for (int k = 0; k < R->npix; k++)
        k_of[R->pix[k]] = k;
    *lap = 0, *step = 0, *n = 0;
    for (int y = 5; y < H - 5; y++)
        for (int x = 5; x < W - 5; x++) {
            int p = y * W + x, far = 1;
            for (int dy = -4; dy <= 4 && far; dy++)
                for (int dx = -4; dx <= 4 && far; dx++)
                    far = m->face_mask[p + dy * W + dx] >= 1.0f;
            if (!far || R->weight[p] < 0.5f || k_of[p] < 0)
                continue;
            const int nb[4] = {p - 1, p + 1, p - W, p + W};
            int inner = 1;
            for (int j = 0; j < 4; j++)
                inner &= R->weight[nb[j]] >= 0.5f && k_of[nb[j]] >= 0;
            for (int c = 0; c < 3; c++) {
                double d0 = EVS_IMG_F(canon, x, y, c) - tex[r][3 * k_of[p] + c];
                if (inner) {
                    double s = 0;
                    for (int j = 0; j < 4; j++)
                        s +=
                            EVS_IMG_F(canon, nb[j] % W, nb[j] / W, c) - tex[r][3 * k_of[nb[j]] + c];
                    *lap = fmax(*lap, fabs(s - 4 * d0));
                    (*n)++;
                } else {
                    for (int j = 0; j < 4; j++) {
                        if (R->weight[nb[j]] >= 0.5f || k_of[nb[j]] < 0)
                            continue;
                        double g = tex[r][3 * k_of[p] + c] - tex[r][3 * k_of[nb[j]] + c];
                        *step = fmax(*step, fabs(EVS_IMG_F(canon, x, y, c) -
                                                 EVS_IMG_F(canon, nb[j] % W, nb[j] / W, c) - g));
                    }
                }
            }
        }
    free(k_of);
}

int main(void)
{
    evs_log_set_level(EVS_LOG_QUIET);
    EvsModel *m = fixture_model(6, 60, 6, -1);
    EVS_CHECK(m != NULL);
    if (!m)
        return EVS_CHECK_DONE();
    int base = 0;
    for (int r = 1; r < m->nregions; r++)
        if (m->regions[r].npix > m->regions[base].npix)
            base = r;
    /* the rest of the face one colour, each other region another, with a
     * fine pattern of its own */
    float **tex = calloc((size_t)m->nregions, sizeof(float *));
    for (int r = 0; r < m->nregions; r++) {
        const EvsRegion *R = &m->regions[r];
        tex[r] = malloc(sizeof(float) * 3 * (size_t)R->npix + 4);
        for (int k = 0; k < R->npix; k++) {
            int x = R->pix[k] % m->width, y = R->pix[k] / m->width;
            for (int c = 0; c < 3; c++)
                tex[r][3 * k + c] =
                    r == base
                        ? 0.45f + 0.05f * c
                        : 0.6f - 0.05f * c + 0.05f * (float)sin(x * 1.3) * (float)cos(y * 0.9);
        }
    }
    double *steps = calloc(2 * (size_t)m->nregions, sizeof(double));
    EvsImage *canon = NULL;
    EVS_CHECK(evs_image_alloc(&canon, m->width, m->height, EVS_PIX_RGBF) == 0);
    for (int variant = 0; variant < 2 && canon; variant++) {
        EvsRenderOpts ro = {.carrier = variant};
        EvsRenderer *rd = NULL;
        EVS_CHECK(evs_renderer_new(&rd, m, &ro) == 0);
        EVS_CHECK(rd && evs_renderer_face_textures(rd, canon, (const float *const *)tex) == 0);
        for (int r = 0; r < m->nregions; r++) {
            if (r == base)
                continue;
            double lap, step;
            int n;
            measure(m, canon, r, tex, &lap, &step, &n);
            printf("%s, region %s: %d core values, |laplacian of composite - texture| <= %.5f, "
                   "step at the core's edge <= %.4f\n",
                   variant ? "feathered (carrier)" : "gradient domain", m->regions[r].name, n, lap,
                   step);
            EVS_CHECK(n > 100);
            steps[2 * r + variant] = step;
            /* harmonic to the membrane solve's accuracy (the colours differ
             * by 0.15), where the feathered blend is not */
            if (!variant)
                EVS_CHECK(lap < 2e-3);
            else
                EVS_CHECK(lap > 5e-3);
        }
        evs_renderer_free(&rd);
        EVS_CHECK(rd == NULL);
    }
    /* the step left at the core's edge is the feather's slope outside it,
     * well under the feathered blend's */
    for (int r = 0; r < m->nregions; r++)
        if (r != base)
            EVS_CHECK(steps[2 * r] < 0.6 * steps[2 * r + 1]);
    free(steps);
    for (int r = 0; r < m->nregions; r++)
        free(tex[r]);
    free(tex);
    evs_image_free(&canon);
    evs_model_free(&m);
    return EVS_CHECK_DONE();
}
