/* The C side of the OpenCV adapter: opencv_adapter.cpp is built as the
 * module evs_opencv.so and opened on first use (see evs__module_load), so
 * commands that never warp, filter or detect do not load OpenCV. */
#include "opencv_adapter.h"

enum { DETECT, WARP, BLUR, PYR, RESIZE, SCHARR, GRAY, FLOW, REMAP, SEAMLESS, ALIGN, NFN };

static const char *const names[NFN] = {
    "evs__cv_detect_faces", "evs__cv_warp_affine", "evs__cv_blur",    "evs__cv_pyr_down",
    "evs__cv_resize",       "evs__cv_scharr",      "evs__cv_to_gray", "evs__cv_flow",
    "evs__cv_remap",        "evs__cv_seamless",    "evs__cv_align"};
static void *fn[NFN];
static EvsModule mod = {"evs_opencv.so", "OpenCV adapter", "vision", names, fn, NFN, 0, ""};

/* The module calls back into these; naming them here keeps their objects
 * in every program that can open it (see EVS_MODULE_EXPORTS in CMake). */
__attribute__((used)) static void *const exported[] = {(void *)evs_fail, (void *)evs_pixfmt_bytes};

typedef int (*DetectFn)(EvsRect *, int, const EvsImage *, const char *, int, int);
typedef int (*WarpFn)(EvsImage *, const EvsImage *, const double[6]);
typedef int (*BlurFn)(EvsImage *, const EvsImage *, double);
typedef int (*UnaryFn)(EvsImage *, const EvsImage *);
typedef int (*ScharrFn)(EvsImage *, EvsImage *, const EvsImage *);
typedef int (*FlowFn)(EvsImage *, EvsImage *, const EvsImage *, const EvsImage *);
typedef int (*RemapFn)(EvsImage *, const EvsImage *, const EvsImage *, const EvsImage *);
typedef int (*AlignFn)(double[6], const EvsImage *, const EvsImage *, const EvsImage *, int, int);
typedef int (*SeamlessFn)(EvsImage *, const EvsImage *, const EvsImage *);

int evs__cv_detect_faces(EvsRect *faces, int max, const EvsImage *gray, const char *path,
                         int min_side, int max_side)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((DetectFn)fn[DETECT])(faces, max, gray, path, min_side, max_side);
}

int evs__cv_warp_affine(EvsImage *dst, const EvsImage *src, const double m[6])
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((WarpFn)fn[WARP])(dst, src, m);
}

int evs__cv_blur(EvsImage *dst, const EvsImage *src, double sigma)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((BlurFn)fn[BLUR])(dst, src, sigma);
}

int evs__cv_pyr_down(EvsImage *dst, const EvsImage *src)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((UnaryFn)fn[PYR])(dst, src);
}

int evs__cv_resize(EvsImage *dst, const EvsImage *src)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((UnaryFn)fn[RESIZE])(dst, src);
}

int evs__cv_scharr(EvsImage *gx, EvsImage *gy, const EvsImage *src)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((ScharrFn)fn[SCHARR])(gx, gy, src);
}

int evs__cv_to_gray(EvsImage *dst, const EvsImage *src)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((UnaryFn)fn[GRAY])(dst, src);
}

int evs__cv_flow(EvsImage *fx, EvsImage *fy, const EvsImage *a, const EvsImage *b)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((FlowFn)fn[FLOW])(fx, fy, a, b);
}

int evs__cv_remap(EvsImage *dst, const EvsImage *src, const EvsImage *mapx, const EvsImage *mapy)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((RemapFn)fn[REMAP])(dst, src, mapx, mapy);
}

int evs__cv_seamless(EvsImage *dst, const EvsImage *src, const EvsImage *mask)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((SeamlessFn)fn[SEAMLESS])(dst, src, mask);
}

int evs__cv_align(double m[6], const EvsImage *tmpl, const EvsImage *img, const EvsImage *mask,
                  int affine, int iters)
{
    int rc = evs__module_load(&mod);
    return rc < 0 ? rc : ((AlignFn)fn[ALIGN])(m, tmpl, img, mask, affine, iters);
}
