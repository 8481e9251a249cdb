/* Image filters for the coarse-to-fine tracker (Gaussian pyramid and
 * gradients of III-A's Lucas-Kanade) as thin calls into OpenCV. */
#include "evs_vision.h"
#include "opencv_adapter.h"

int evs_image_blur(EvsImage *dst, const EvsImage *src, double sigma)
{
    if (!(sigma > 0))
        return evs_fail(EVS_ERR_INVAL, "vision", "blur: sigma %g must be positive", sigma);
    return evs__cv_blur(dst, src, sigma);
}

int evs_image_pyr_down_new(EvsImage **out, const EvsImage *src)
{
    int rc = evs_image_alloc(out, (src->width + 1) / 2, (src->height + 1) / 2, src->fmt);
    if (rc < 0)
        return rc;
    if ((rc = evs__cv_pyr_down(*out, src)) < 0)
        evs_image_free(out);
    return rc;
}

int evs_image_resize(EvsImage *dst, const EvsImage *src)
{
    return evs__cv_resize(dst, src);
}

int evs_image_gradient(EvsImage *gx, EvsImage *gy, const EvsImage *src)
{
    return evs__cv_scharr(gx, gy, src);
}

int evs_image_to_gray(EvsImage *dst, const EvsImage *src)
{
    return evs__cv_to_gray(dst, src);
}

int evs_image_flow(EvsImage *fx, EvsImage *fy, const EvsImage *a, const EvsImage *b)
{
    return evs__cv_flow(fx, fy, a, b);
}

int evs_image_remap(EvsImage *dst, const EvsImage *src, const EvsImage *mapx, const EvsImage *mapy)
{
    return evs__cv_remap(dst, src, mapx, mapy);
}

int evs_image_align(double m[6], const EvsImage *tmpl, const EvsImage *img, const EvsImage *mask,
                    int affine, int iters)
{
    return evs__cv_align(m, tmpl, img, mask, affine, iters);
}

int evs_image_seamless(EvsImage *dst, const EvsImage *src, const EvsImage *mask)
{
    return evs__cv_seamless(dst, src, mask);
}
