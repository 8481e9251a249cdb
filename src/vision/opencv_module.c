/* The C side of the OpenCV adapter: opencv_adapter.cpp is built as the
 * module evs_opencv.so and opened on first use (see evs__module_load), so
 * commands that never warp, filter or detect do not load OpenCV. */
#include "opencv_adapter.h"

enum { DETECT, WARP, BLUR, PYR, RESIZE, SCHARR, GRAY, NFN };

static const char *const names[NFN] = {
    "evs__cv_detect_faces", "evs__cv_warp_affine", "evs__cv_blur",   "evs__cv_pyr_down",
    "evs__cv_resize",       "evs__cv_scharr",      "evs__cv_to_gray"};
static void *fn[NFN];
static EvsModule mod = {"evs_opencv.so", "OpenCV adapter", "vision", names, fn, NFN, 0, ""};

/* The module calls back into these; naming them here keeps their objects
 * in every program that can open it (see EVS_MODULE_EXPORTS in CMake). */
__attribute__((used)) static void *const exported[] = {(void *)evs_fail, (void *)evs_pixfmt_bytes};

typedef int (*DetectFn)(const EvsImage *, const char *, int, int, EvsRect *, int);
typedef int (*WarpFn)(const EvsImage *, const double[6], EvsImage *);
typedef int (*BlurFn)(const EvsImage *, double, EvsImage *);
typedef int (*UnaryFn)(const EvsImage *, EvsImage *);
typedef int (*ScharrFn)(const EvsImage *, EvsImage *, EvsImage *);

int evs__cv_detect_faces(const EvsImage *gray, const char *path, int min_side, int max_side,
                         EvsRect *faces, int max)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((DetectFn)fn[DETECT])(gray, path, min_side, max_side, faces, max);
}

int evs__cv_warp_affine(const EvsImage *src, const double m[6], EvsImage *dst)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((WarpFn)fn[WARP])(src, m, dst);
}

int evs__cv_blur(const EvsImage *src, double sigma, EvsImage *dst)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((BlurFn)fn[BLUR])(src, sigma, dst);
}

int evs__cv_pyr_down(const EvsImage *src, EvsImage *dst)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((UnaryFn)fn[PYR])(src, dst);
}

int evs__cv_resize(const EvsImage *src, EvsImage *dst)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((UnaryFn)fn[RESIZE])(src, dst);
}

int evs__cv_scharr(const EvsImage *src, EvsImage *gx, EvsImage *gy)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((ScharrFn)fn[SCHARR])(src, gx, gy);
}

int evs__cv_to_gray(const EvsImage *src, EvsImage *dst)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((UnaryFn)fn[GRAY])(src, dst);
}
