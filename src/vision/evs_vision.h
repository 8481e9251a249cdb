/* evs vision: face detection (OpenCV Haar cascade), similarity warps
 * between the canonical face frame and video frames, and thin image
 * filters (blur, pyramid, resize, gradients) over OpenCV.
 *
 *   EvsRect face; EvsFaceGeom g; EvsWarp w;
 *   if ((rc = evs_face_detect(&face, frame)) < 0) goto end;   // EVS_ERR_NOFACE
 *   evs_face_geom(&g, &w, &face, 0);           // canonical frame + initial warp
 *   evs_image_alloc(&canon, g.canon_w, g.canon_h, EVS_PIX_RGBF);
 *   evs_warp_image(canon, frame, &w);          // canon(u) = frame(W(u))
 *   ...                                        // edit the face in canon
 *   evs_warp_composite(frame, canon, alpha, &w);   // paste it back (--onto)
 *
 * A warp maps canonical-frame pixel coordinates u (origin at the centre of
 * the top-left pixel) to image coordinates x = [a -b; b a] u + t, i.e.
 * scale hypot(a,b) and rotation atan2(b,a). Images may be GRAY8, RGB24,
 * GRAYF or RGBF unless a function says otherwise.
 */
#ifndef EVS_VISION_H
#define EVS_VISION_H

#include "evs_core.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------ geometry */

/** Axis-aligned box: top-left corner (x, y) and size, in pixels. */
typedef struct EvsRect {
    double x, y, w, h;
} EvsRect;

/** Similarity warp x = [a -b; b a] u + (tx, ty). Identity: {1, 0, 0, 0}. */
typedef struct EvsWarp {
    double a, b, tx, ty;
} EvsWarp;

/** @return the identity warp. */
EvsWarp evs_warp_identity(void);
/** Build a warp from scale @p s, rotation @p theta (radians, counter-
 *  clockwise in x-right/y-down pixel axes, i.e. clockwise on screen) and
 *  translation. @return the warp.
 *  Public for the tests, which build warps with it. */
EvsWarp evs_warp_make(double s, double theta, double tx, double ty);
/** @return scale hypot(a, b) of @p w. */
double evs_warp_scale(const EvsWarp *w);
/** @return rotation atan2(b, a) of @p w in radians. */
double evs_warp_angle(const EvsWarp *w);
/** Composition: result(u) = outer(inner(u)).
 *  @param outer applied second; @param inner applied first. @return it. */
EvsWarp evs_warp_compose(const EvsWarp *outer, const EvsWarp *inner);
/** Inverse warp. @param w must have non-zero scale. @return w^-1
 *  (the identity with a zero-scale input, which has no inverse). */
EvsWarp evs_warp_invert(const EvsWarp *w);
/** Apply to a point. @param ux,uy canonical coordinates; @param x,y out. */
void evs_warp_point(double *x, double *y, const EvsWarp *w, double ux, double uy);
/** Image-space corners of the canonical box @p r under @p w, in the order
 *  top-left, top-right, bottom-right, bottom-left. @param xy 8 doubles out. */
void evs_warp_rect_corners(double xy[8], const EvsWarp *w, const EvsRect *r);

/* ---------------------------------------------------------------- warps */

/** Resample: dst(u) = src(W(u)) for every pixel u of @p dst (bilinear,
 *  border pixels replicated). @p dst is preallocated; its size is the
 *  canonical frame and its format must have the channel count of @p src
 *  (u8 <-> float conversion is done on the fly, floats in [0,1]).
 *  @return 0 or EVS_ERR_INVAL. */
int evs_warp_image(EvsImage *dst, const EvsImage *src, const EvsWarp *w);
/** Resample through a general affine map: dst(u) = src(M u) with
 *  M = [m0 m1 m2; m3 m4 m5] (bilinear, replicated border); otherwise as
 *  evs_warp_image. Used with the anisotropic maps of resized pyramids.
 *  @return 0 or EVS_ERR_INVAL. */
int evs_warp_image_affine(EvsImage *dst, const EvsImage *src, const double m[6]);
/** The inverse resampling: dst(x) = src(W^-1(x)) for every pixel x of the
 *  frame @p dst, e.g. a canonical face put back into a video frame.
 *  Pixels whose preimage falls outside @p src keep their value in @p dst.
 *  @return 0 or EVS_ERR_INVAL.
 *  The inverse of evs_warp_image; only the tests call it. */
int evs_warp_image_back(EvsImage *dst, const EvsImage *src, const EvsWarp *w);
/** Composite a canonical-frame image into a frame with a soft mask:
 *  frame(x) = alpha(u) src(u) + (1 - alpha(u)) frame(x), u = W^-1(x),
 *  bilinear in src and alpha. Only the warped bounding box is touched.
 *  @param src canonical image (same channels as @p frame);
 *  @param alpha GRAYF mask of the size of @p src, values in [0,1], or NULL
 *         for an all-ones mask; @param w canonical->frame warp.
 *  @return 0 or EVS_ERR_INVAL. */
int evs_warp_composite(EvsImage *frame, const EvsImage *src, const EvsImage *alpha,
                       const EvsWarp *w);

/* -------------------------------------------------------------- filters */

/** Gaussian blur with standard deviation @p sigma (pixels), into
 *  preallocated @p dst of the same size and format (may equal @p src).
 *  @return 0 or EVS_ERR_INVAL. */
int evs_image_blur(EvsImage *dst, const EvsImage *src, double sigma);
/** One Gaussian pyramid level down (5x5 kernel, half size rounded up).
 *  @param out receives a new image of the format of @p src.
 *  @return 0 or a negative code. */
int evs_image_pyr_down_new(EvsImage **out, const EvsImage *src);
/** Resize (area when shrinking, bilinear when enlarging) into @p dst,
 *  whose size and format (same channel count) set the target.
 *  @return 0 or EVS_ERR_INVAL. */
int evs_image_resize(EvsImage *dst, const EvsImage *src);
/** Scharr derivatives d/dx and d/dy (per pixel, i.e. kernel sum 1) of a
 *  GRAYF image into preallocated GRAYF images of its size.
 *  @return 0 or EVS_ERR_INVAL. */
int evs_image_gradient(EvsImage *gx, EvsImage *gy, const EvsImage *src);

/** Luma (BT.601) of any format into preallocated GRAY8 or GRAYF @p dst
 *  of the same size (a copy or depth conversion for gray sources).
 *  @return 0 or EVS_ERR_INVAL. */
int evs_image_to_gray(EvsImage *dst, const EvsImage *src);

/** Dense optical flow from @p a to @p b (OpenCV's DIS, GRAY8 images of one
 *  size): a(x) ~ b(x + (fx(x), fy(x))), into preallocated GRAYF images.
 *  @return 0 or EVS_ERR_INVAL. */
int evs_image_flow(EvsImage *fx, EvsImage *fy, const EvsImage *a, const EvsImage *b);
/** dst(x) = src(mapx(x), mapy(x)) (absolute source coordinates, GRAYF maps
 *  of dst's size; bicubic, replicated border); src and dst of one format.
 *  @return 0 or EVS_ERR_INVAL. */
int evs_image_remap(EvsImage *dst, const EvsImage *src, const EvsImage *mapx, const EvsImage *mapy);
/** Affine alignment of @p img to @p tmpl (Gauss-Newton, with a gain and a
 *  bias for a change of lighting; GRAYF images of one size): on return
 *  tmpl(x) ~ g img(A x) + b with A = [m0 m1 m2; m3 m4 m5], starting from
 *  the A given. @p mask (GRAY8, may be NULL) selects the pixels that count.
 *  @p affine 0 fits the translation alone (the linear part is kept).
 *  @p iters bounds the iterations. @return 0, 1 when the fit broke down (m
 *  unchanged), or EVS_ERR_INVAL. */
int evs_image_align(double m[6], const EvsImage *tmpl, const EvsImage *img, const EvsImage *mask,
                    int affine, int iters);
/** Gradient-domain (Poisson) paste, OpenCV's seamlessClone: where the GRAY8
 *  @p mask is set, @p dst takes the gradients of @p src (RGB24, dst's size)
 *  with its own colours on the mask's edge. The mask must stay a pixel
 *  away from the border. @return 0 or EVS_ERR_INVAL. */
int evs_image_seamless(EvsImage *dst, const EvsImage *src, const EvsImage *mask);

/* ------------------------------------------------------- face detection */

/** Largest frontal face by opencv-data's Haar cascade
 *  (/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml,
 *  overridden by env EVS_HAAR_CASCADE). The cascade is loaded once and
 *  shared (thread-safe). @param face receives the box in pixels.
 *  @return 0, EVS_ERR_NOFACE ("vision: no face found"), or EVS_ERR_NOTFOUND
 *          when the cascade file cannot be loaded. */
int evs_face_detect(EvsRect *face, const EvsImage *img);
/** All frontal faces, largest first. @param faces array of @p max boxes.
 *  @return the number found (0 is not an error) or a negative code. */
int evs_face_detect_all(EvsRect *faces, int max, const EvsImage *img);
/** Faces within a region and a size range, largest first (much faster
 *  than a full search when the face is roughly known, as in tracking).
 *  @param roi region to search, clipped to the image, or NULL for all;
 *  @param min_side,max_side face side bounds in pixels (0: no bound);
 *  @param faces array of @p max boxes, in full-image coordinates.
 *  @return the number found (0 is not an error) or a negative code. */
int evs_face_detect_range(EvsRect *faces, int max, const EvsImage *img, const EvsRect *roi,
                          double min_side, double max_side);

/* Canonical face frame. The detected Haar box covers roughly brows to
 * upper chin; the canonical frame extends it by EVS_FACE_MARGIN_X of the
 * box width left and right, EVS_FACE_MARGIN_TOP above and
 * EVS_FACE_MARGIN_BOTTOM below (chin and jaw). Its size is that native
 * extent (rounded) when it has at most max_pixels pixels, else it is
 * scaled down to max_pixels (default 320x240 = 76800, the paper's face
 * texture size). `box` is where the detected box sits in canonical
 * pixels, the reference for region templates and the tracker's box. */
#define EVS_FACE_MARGIN_X 0.10
#define EVS_FACE_MARGIN_TOP 0.05
#define EVS_FACE_MARGIN_BOTTOM 0.25
#define EVS_FACE_MAX_PIXELS (320 * 240)

typedef struct EvsFaceGeom {
    int canon_w, canon_h; /* canonical frame size in pixels */
    EvsRect box;          /* detected face box in canonical coordinates */
} EvsFaceGeom;

/** Canonical geometry and initial warp for a detected face.
 *  @param face detected box in the frame; @param max_pixels cap on
 *  canon_w*canon_h (0: EVS_FACE_MAX_PIXELS); @param geom out;
 *  @param w0 out: canonical -> frame warp (may be NULL).
 *  @return 0 or EVS_ERR_INVAL for an empty box. */
int evs_face_geom(EvsFaceGeom *geom, EvsWarp *w0, const EvsRect *face, int max_pixels);

#ifdef __cplusplus
}
#endif
#endif
