/* Private C interface to the OpenCV calls evs uses (the only C++ in the
 * vision family). All functions take evs images as views, never allocate
 * evs images, and return 0 or a negative code with the message recorded. */
#ifndef EVS_OPENCV_ADAPTER_H
#define EVS_OPENCV_ADAPTER_H

/* evs_core.h has no C++ guards of its own. */
#ifdef __cplusplus
extern "C" {
#endif

#include "evs_core.h"
#include "evs_vision.h"

/* Haar-cascade faces in a GRAY8 image with sides in [min_side, max_side]
 * (max_side <= min_side: no upper bound), largest first; the cascade at
 * @p path is loaded once per distinct path. @return count or < 0. */
int evs__cv_detect_faces(EvsRect *faces, int max, const EvsImage *gray, const char *path,
                         int min_side, int max_side);
/* dst(u) = src(M u) with M = [m0 m1 m2; m3 m4 m5] (bilinear, replicated
 * border); converts depth to dst's when they differ (channels must match). */
int evs__cv_warp_affine(EvsImage *dst, const EvsImage *src, const double m[6]);
int evs__cv_blur(EvsImage *dst, const EvsImage *src, double sigma);
/* Output size ((w+1)/2, (h+1)/2), allocated by the caller. */
int evs__cv_pyr_down(EvsImage *dst, const EvsImage *src);
int evs__cv_resize(EvsImage *dst, const EvsImage *src);
int evs__cv_scharr(EvsImage *gx, EvsImage *gy, const EvsImage *src);
/* Any format into a GRAYF or GRAY8 image of the same size (BT.601 luma). */
int evs__cv_to_gray(EvsImage *dst, const EvsImage *src);

/* Dense optical flow a -> b (DIS): b(x + f(x)) ~ a(x); fx, fy GRAYF. */
int evs__cv_flow(EvsImage *fx, EvsImage *fy, const EvsImage *a, const EvsImage *b);
/* dst(x) = src(mapx(x), mapy(x)), bicubic, replicated border. */
int evs__cv_remap(EvsImage *dst, const EvsImage *src, const EvsImage *mapx, const EvsImage *mapy);
/* Affine alignment (Gauss-Newton with gain and bias): tmpl(x) ~ img(A x),
 * A row-major in m (start and result; affine 0: its translation alone); 1
 * when the fit broke down. GRAYF images, GRAY8 mask or NULL. */
int evs__cv_align(double m[6], const EvsImage *tmpl, const EvsImage *img, const EvsImage *mask,
                  int affine, int iters);
/* Poisson (gradient-domain) paste of src into dst where mask (GRAY8, the
 * mask must not touch the border) is set, in place. */
int evs__cv_seamless(EvsImage *dst, const EvsImage *src, const EvsImage *mask);

#ifdef __cplusplus
}
#endif
#endif
