// The one OpenCV adapter (C++17): Haar face detection, affine resampling
// and the filters the tracker needs, behind the plain C opencv_adapter.h.
// evs images are wrapped as cv::Mat headers, never copied.
#include "opencv_adapter.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <opencv2/photo.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace
{

int cv_type(const EvsImage *img)
{
    int depth = evs_pixfmt_bytes(img->fmt) == 1 ? CV_8U : CV_32F;
    return CV_MAKETYPE(depth, img->channels);
}

cv::Mat wrap(const EvsImage *img)
{
    return cv::Mat(img->height, img->width, cv_type(img), img->data, img->stride);
}

// OpenCV reports failures by exception; none may cross into C.
template <class F> int guarded(const char *what, F &&f)
{
    try {
        return f();
    } catch (const cv::Exception &e) {
        return evs_fail(EVS_ERR_INVAL, "vision", "%s: OpenCV: %s", what, e.msg.c_str());
    } catch (const std::bad_alloc &) {
        return evs_fail(EVS_ERR_NOMEM, "vision", "%s: out of memory", what);
    } catch (const std::exception &e) {
        return evs_fail(EVS_ERR_INVAL, "vision", "%s: %s", what, e.what());
    }
}

// detectMultiScale mutates the classifier, so one lock guards loading and
// detection; detection is rare (initialisation and recovery).
std::mutex cascade_lock;
std::map<std::string, std::unique_ptr<cv::CascadeClassifier>> cascades;

} // namespace

extern "C" int evs__cv_detect_faces(EvsRect *faces, int max, const EvsImage *gray, const char *path,
                                    int min_side, int max_side)
{
    if (gray->fmt != EVS_PIX_GRAY8)
        return evs_fail(EVS_ERR_INVAL, "vision", "face detection needs a GRAY8 image");
    return guarded("face detection", [&]() -> int {
        std::lock_guard<std::mutex> g(cascade_lock);
        auto &c = cascades[path];
        if (!c) {
            // OpenCV logs its own line for a missing file; keep errors to one.
            std::FILE *f = std::fopen(path, "rb");
            if (!f) {
                cascades.erase(path);
                return evs_fail(EVS_ERR_NOTFOUND, "vision",
                                "%s: cannot open Haar cascade: %s (install opencv-data or set "
                                "EVS_HAAR_CASCADE)",
                                path, std::strerror(errno));
            }
            std::fclose(f);
            auto fresh = std::make_unique<cv::CascadeClassifier>();
            if (!fresh->load(path) || fresh->empty()) {
                cascades.erase(path);
                return evs_fail(EVS_ERR_NOTFOUND, "vision",
                                "%s: cannot load Haar cascade (install opencv-data or set "
                                "EVS_HAAR_CASCADE)",
                                path);
            }
            c = std::move(fresh);
        }
        cv::Mat m = wrap(gray), eq;
        // Equalisation makes the cascade's fixed thresholds hold under the
        // dim or flat lighting of home recordings.
        cv::equalizeHist(m, eq);
        std::vector<cv::Rect> found;
        int lo = std::max(24, min_side);
        cv::Size hi = max_side > lo ? cv::Size(max_side, max_side) : cv::Size();
        c->detectMultiScale(eq, found, 1.1, 4, 0, cv::Size(lo, lo), hi);
        std::sort(found.begin(), found.end(),
                  [](const cv::Rect &a, const cv::Rect &b) { return a.area() > b.area(); });
        int n = std::min<int>(max, (int)found.size());
        for (int i = 0; i < n; i++)
            faces[i] = EvsRect{(double)found[i].x, (double)found[i].y, (double)found[i].width,
                               (double)found[i].height};
        return n;
    });
}

extern "C" int evs__cv_warp_affine(EvsImage *dst, const EvsImage *src, const double m[6])
{
    if (src->channels != dst->channels)
        return evs_fail(EVS_ERR_INVAL, "vision", "warp: %d-channel source into %d-channel image",
                        src->channels, dst->channels);
    return guarded("warp", [&]() -> int {
        cv::Mat M = (cv::Mat_<double>(2, 3) << m[0], m[1], m[2], m[3], m[4], m[5]);
        cv::Mat s = wrap(src), d = wrap(dst);
        int flags = cv::INTER_LINEAR | cv::WARP_INVERSE_MAP;
        if (cv_type(src) == cv_type(dst)) {
            cv::warpAffine(s, d, M, d.size(), flags, cv::BORDER_REPLICATE);
        } else {
            // Resample in float so an 8-bit source loses no sub-level detail.
            cv::Mat sf, tmp;
            if (s.depth() == CV_8U)
                s.convertTo(sf, CV_32F, 1.0 / 255.0);
            else
                sf = s;
            cv::warpAffine(sf, tmp, M, d.size(), flags, cv::BORDER_REPLICATE);
            tmp.convertTo(d, d.type(), d.depth() == CV_8U ? 255.0 : 1.0);
        }
        return 0;
    });
}

extern "C" int evs__cv_blur(EvsImage *dst, const EvsImage *src, double sigma)
{
    if (cv_type(src) != cv_type(dst) || src->width != dst->width || src->height != dst->height)
        return evs_fail(EVS_ERR_INVAL, "vision", "blur: destination differs from source");
    return guarded("blur", [&]() -> int {
        cv::Mat s = wrap(src), d = wrap(dst);
        cv::GaussianBlur(s, d, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
        return 0;
    });
}

extern "C" int evs__cv_pyr_down(EvsImage *dst, const EvsImage *src)
{
    if (cv_type(src) != cv_type(dst) || dst->width != (src->width + 1) / 2 ||
        dst->height != (src->height + 1) / 2)
        return evs_fail(EVS_ERR_INVAL, "vision", "pyramid: bad destination");
    return guarded("pyramid", [&]() -> int {
        cv::Mat s = wrap(src), d = wrap(dst);
        cv::pyrDown(s, d, d.size(), cv::BORDER_REPLICATE);
        return 0;
    });
}

extern "C" int evs__cv_resize(EvsImage *dst, const EvsImage *src)
{
    if (src->channels != dst->channels)
        return evs_fail(EVS_ERR_INVAL, "vision", "resize: channel counts differ");
    return guarded("resize", [&]() -> int {
        cv::Mat s = wrap(src), d = wrap(dst);
        bool shrink = dst->width < src->width || dst->height < src->height;
        int interp = shrink ? cv::INTER_AREA : cv::INTER_LINEAR;
        if (cv_type(src) == cv_type(dst)) {
            cv::resize(s, d, d.size(), 0, 0, interp);
        } else {
            cv::Mat sf, tmp;
            if (s.depth() == CV_8U)
                s.convertTo(sf, CV_32F, 1.0 / 255.0);
            else
                sf = s;
            cv::resize(sf, tmp, d.size(), 0, 0, interp);
            tmp.convertTo(d, d.type(), d.depth() == CV_8U ? 255.0 : 1.0);
        }
        return 0;
    });
}

extern "C" int evs__cv_scharr(EvsImage *gx, EvsImage *gy, const EvsImage *src)
{
    if (src->fmt != EVS_PIX_GRAYF || gx->fmt != EVS_PIX_GRAYF || gy->fmt != EVS_PIX_GRAYF ||
        gx->width != src->width || gy->width != src->width || gx->height != src->height ||
        gy->height != src->height)
        return evs_fail(EVS_ERR_INVAL, "vision", "gradient: needs GRAYF images of one size");
    return guarded("gradient", [&]() -> int {
        cv::Mat s = wrap(src), dx = wrap(gx), dy = wrap(gy);
        // Scharr's kernel sums to 32 across the derivative direction.
        cv::Scharr(s, dx, CV_32F, 1, 0, 1.0 / 32.0, 0, cv::BORDER_REPLICATE);
        cv::Scharr(s, dy, CV_32F, 0, 1, 1.0 / 32.0, 0, cv::BORDER_REPLICATE);
        return 0;
    });
}

extern "C" int evs__cv_to_gray(EvsImage *dst, const EvsImage *src)
{
    if (dst->channels != 1 || src->width != dst->width || src->height != dst->height)
        return evs_fail(EVS_ERR_INVAL, "vision", "gray: bad destination");
    return guarded("gray", [&]() -> int {
        cv::Mat s = wrap(src), d = wrap(dst), g;
        // evs images are RGB; OpenCV's RGB2GRAY uses the BT.601 weights.
        if (s.channels() == 3)
            cv::cvtColor(s, g, cv::COLOR_RGB2GRAY);
        else
            g = s;
        if (g.depth() == d.depth())
            g.copyTo(d);
        else if (g.depth() == CV_8U)
            g.convertTo(d, CV_32F, 1.0 / 255.0);
        else
            g.convertTo(d, CV_8U, 255.0);
        return 0;
    });
}

extern "C" int evs__cv_flow(EvsImage *fx, EvsImage *fy, const EvsImage *a, const EvsImage *b)
{
    if (a->fmt != EVS_PIX_GRAY8 || b->fmt != EVS_PIX_GRAY8 || fx->fmt != EVS_PIX_GRAYF ||
        fy->fmt != EVS_PIX_GRAYF || a->width != b->width || a->height != b->height ||
        fx->width != a->width || fx->height != a->height || fy->width != a->width ||
        fy->height != a->height)
        return evs_fail(EVS_ERR_INVAL, "vision", "flow: needs two GRAY8 and two GRAYF images");
    return guarded("optical flow", [&]() -> int {
        // One DIS instance per thread: creating one costs more than a
        // small flow field.
        thread_local cv::Ptr<cv::DISOpticalFlow> dis;
        if (!dis) {
            dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_FAST);
            dis->setUseMeanNormalization(true);
        }
        // the fields are small (a mouth box): OpenCV's worker threads cost
        // more in hand-offs than they save, and the cores are the encoder's
        cv::setNumThreads(0);
        cv::Mat flow, ch[2], ia = wrap(a), ib = wrap(b);
        // DIS wants continuous images; evs rows are padded
        if (!ia.isContinuous())
            ia = ia.clone();
        if (!ib.isContinuous())
            ib = ib.clone();
        dis->calc(ia, ib, flow);
        cv::split(flow, ch);
        cv::Mat dx = wrap(fx), dy = wrap(fy);
        ch[0].copyTo(dx);
        ch[1].copyTo(dy);
        return 0;
    });
}

extern "C" int evs__cv_remap(EvsImage *dst, const EvsImage *src, const EvsImage *mapx,
                             const EvsImage *mapy)
{
    if (mapx->fmt != EVS_PIX_GRAYF || mapy->fmt != EVS_PIX_GRAYF || cv_type(src) != cv_type(dst) ||
        mapx->width != dst->width || mapx->height != dst->height || mapy->width != dst->width ||
        mapy->height != dst->height)
        return evs_fail(EVS_ERR_INVAL, "vision", "remap: bad maps or destination");
    return guarded("remap", [&]() -> int {
        cv::Mat d = wrap(dst);
        // bicubic: a flow warp moves lip edges by fractions of a pixel,
        // where a bilinear tap averages two pixels and softens the edge
        cv::remap(wrap(src), d, wrap(mapx), wrap(mapy), cv::INTER_CUBIC, cv::BORDER_REPLICATE);
        return 0;
    });
}

// Gauss-Newton alignment (Lucas-Kanade, forward compositional, with a gain
// and a bias so that a change of lighting is not read as motion). OpenCV
// 4.6's findTransformECC missed 0.6 px shifts of a masked smooth texture
// by 0.2-0.4 px; this finds them within 0.03 px.
extern "C" int evs__cv_align(double m[6], const EvsImage *tmpl, const EvsImage *img,
                             const EvsImage *mask, int affine, int iters)
{
    if (tmpl->fmt != EVS_PIX_GRAYF || img->fmt != EVS_PIX_GRAYF || img->width != tmpl->width ||
        img->height != tmpl->height ||
        (mask && (mask->fmt != EVS_PIX_GRAY8 || mask->width != tmpl->width ||
                  mask->height != tmpl->height)))
        return evs_fail(EVS_ERR_INVAL, "vision", "align: needs two GRAYF images and a GRAY8 mask");
    return guarded("align", [&]() -> int {
        const int W = tmpl->width, H = tmpl->height;
        // the linear part is solved about the centre, where it is least
        // tied to the translation
        const double cx = (W - 1) / 2.0, cy = (H - 1) / 2.0;
        cv::Mat T = wrap(tmpl), I = wrap(img), mx(H, W, CV_32F), my(H, W, CV_32F), Iw, gx, gy;
        double A[6], gain = 1, bias = 0;
        static const int all8[8] = {0, 1, 2, 3, 4, 5, 6, 7}, shift4[4] = {2, 5, 6, 7};
        std::memcpy(A, m, sizeof(A));
        cv::setNumThreads(0);
        for (int it = 0; it < iters; it++) {
            for (int y = 0; y < H; y++)
                for (int x = 0; x < W; x++) {
                    mx.at<float>(y, x) = (float)(A[0] * x + A[1] * y + A[2]);
                    my.at<float>(y, x) = (float)(A[3] * x + A[4] * y + A[5]);
                }
            cv::remap(I, Iw, mx, my, cv::INTER_CUBIC, cv::BORDER_REPLICATE);
            cv::Scharr(Iw, gx, CV_32F, 1, 0, 1.0 / 32);
            cv::Scharr(Iw, gy, CV_32F, 0, 1, 1.0 / 32);
            cv::Matx<double, 8, 8> N = cv::Matx<double, 8, 8>::zeros();
            cv::Matx<double, 8, 1> r = cv::Matx<double, 8, 1>::zeros(), d;
            long n = 0;
            for (int y = 1; y < H - 1; y++)
                for (int x = 1; x < W - 1; x++) {
                    if (mask && !EVS_IMG_U8(mask, x, y, 0))
                        continue;
                    double u = x - cx, v = y - cy, iw = Iw.at<float>(y, x);
                    double ix = gain * gx.at<float>(y, x), iy = gain * gy.at<float>(y, x);
                    const double j[8] = {ix * u, ix * v, ix, iy * u, iy * v, iy, iw, 1};
                    double e = T.at<float>(y, x) - (gain * iw + bias);
                    // a shift needs only the entries of the shift, gain
                    // and bias (the others are overwritten below): the
                    // same sums, a quarter of the products
                    const int na = affine ? 8 : 4;
                    const int *use = affine ? all8 : shift4;
                    for (int ia = 0; ia < na; ia++) {
                        int a = use[ia];
                        r(a) += j[a] * e;
                        for (int ib = 0; ib < na; ib++)
                            N(a, use[ib]) += j[a] * j[use[ib]];
                    }
                    n++;
                }
            if (!affine) // translation only: the linear part is held
                for (int a : {0, 1, 3, 4}) {
                    for (int b = 0; b < 8; b++)
                        N(a, b) = N(b, a) = 0;
                    N(a, a) = 1, r(a) = 0;
                }
            if (n < 16 || !cv::solve(N, r, d, cv::DECOMP_CHOLESKY))
                return 1;
            // the step is in the template's frame: A := A (I + dA)
            const double L[6] = {1 + d(0), d(1),     d(2) - d(0) * cx - d(1) * cy,
                                 d(3),     1 + d(4), d(5) - d(3) * cx - d(4) * cy};
            const double C[6] = {
                A[0] * L[0] + A[1] * L[3],        A[0] * L[1] + A[1] * L[4],
                A[0] * L[2] + A[1] * L[5] + A[2], A[3] * L[0] + A[4] * L[3],
                A[3] * L[1] + A[4] * L[4],        A[3] * L[2] + A[4] * L[5] + A[5]};
            std::memcpy(A, C, sizeof(A));
            gain += d(6), bias += d(7);
            for (double a : A)
                if (!std::isfinite(a))
                    return 1;
            if (std::fabs(d(2)) < 1e-3 && std::fabs(d(5)) < 1e-3 && std::fabs(d(0)) < 1e-5 &&
                std::fabs(d(4)) < 1e-5)
                break;
        }
        std::memcpy(m, A, sizeof(A));
        return 0;
    });
}

extern "C" int evs__cv_seamless(EvsImage *dst, const EvsImage *src, const EvsImage *mask)
{
    if (src->fmt != EVS_PIX_RGB24 || dst->fmt != EVS_PIX_RGB24 || mask->fmt != EVS_PIX_GRAY8 ||
        src->width != dst->width || src->height != dst->height || mask->width != dst->width ||
        mask->height != dst->height)
        return evs_fail(EVS_ERR_INVAL, "vision", "seamless clone: needs RGB24 images and a mask");
    return guarded("seamless clone", [&]() -> int {
        cv::Mat m = wrap(mask);
        cv::Rect r = cv::boundingRect(m);
        if (r.empty())
            return 0;
        // solved on the mask's box only (with a margin for the boundary):
        // on the whole frame the solve cost as much as the H.264 encoding
        cv::Rect box = (r + cv::Size(4, 4) - cv::Point(2, 2)) & cv::Rect(0, 0, m.cols, m.rows);
        cv::Mat mb = m(box).clone(), sb = wrap(src)(box).clone(), d = wrap(dst)(box),
                db = d.clone();
        cv::Rect rb = cv::boundingRect(mb);
        // seamlessClone centres the mask's box on p: this p keeps it in place
        cv::Point p(rb.x + rb.width / 2, rb.y + rb.height / 2);
        cv::Mat out;
        cv::seamlessClone(sb, db, mb, p, out, cv::NORMAL_CLONE);
        out.copyTo(d);
        return 0;
    });
}
