/* evs_media_probe: container and stream description, with an exact frame
 * count from a packet scan (one packet per frame after FFmpeg's parsers)
 * and variable-frame-rate detection from the packet timestamps. */
#include "media_priv.h"

#include <libavutil/display.h>
#include <math.h>

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/pixdesc.h>
#include <libavutil/rational.h>
#include <stdlib.h>
#include <string.h>

void evs__media_info_fill(EvsMediaInfo *info, const AVFormatContext *fmt, int vidx, int aidx)
{
    snprintf(info->container, sizeof(info->container), "%s", fmt->iformat->name);
    info->nstreams = (int)fmt->nb_streams;
    info->duration = fmt->duration > 0 ? fmt->duration / (double)AV_TIME_BASE : 0;
    if (vidx >= 0) {
        const AVStream *st = fmt->streams[vidx];
        const AVCodecParameters *p = st->codecpar;
        info->has_video = 1;
        snprintf(info->vcodec, sizeof(info->vcodec), "%s", avcodec_get_name(p->codec_id));
        info->width = p->width;
        info->height = p->height;
        const uint8_t *dm = av_stream_get_side_data(st, AV_PKT_DATA_DISPLAYMATRIX, NULL);
        if (dm) {
            /* counterclockwise angle -> clockwise quarter turns, as ffmpeg applies it */
            double a = -av_display_rotation_get((const int32_t *)dm);
            int q = isfinite(a) ? (int)lround(a / 90.0) : 0;
            info->rotation = ((q % 4) + 4) % 4 * 90;
        }
        if (info->rotation == 90 || info->rotation == 270)
            info->width = p->height, info->height = p->width;
        const char *pf = av_get_pix_fmt_name((enum AVPixelFormat)p->format);
        snprintf(info->pix_fmt, sizeof(info->pix_fmt), "%s", pf ? pf : "unknown");
        AVRational r = st->avg_frame_rate.num > 0 ? st->avg_frame_rate : st->r_frame_rate;
        info->fps = r.num > 0 && r.den > 0 ? av_q2d(r) : 0;
        info->nframes = st->nb_frames;
    }
    if (aidx >= 0) {
        const AVCodecParameters *p = fmt->streams[aidx]->codecpar;
        info->has_audio = 1;
        snprintf(info->acodec, sizeof(info->acodec), "%s", avcodec_get_name(p->codec_id));
        info->audio_rate = p->sample_rate;
        info->audio_channels = p->ch_layout.nb_channels;
    }
}

int evs__find_video(AVFormatContext *fmt)
{
    for (;;) {
        int i = av_find_best_stream(fmt, AVMEDIA_TYPE_VIDEO, -1, -1, NULL, 0);
        if (i < 0 || !(fmt->streams[i]->disposition & AV_DISPOSITION_ATTACHED_PIC))
            return i;
        /* Cover art is a single still, not the video. */
        fmt->streams[i]->discard = AVDISCARD_ALL;
        fmt->streams[i]->codecpar->codec_type = AVMEDIA_TYPE_ATTACHMENT;
    }
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return x < y ? -1 : x > y;
}

/* Scan the video packets: count them and look at the spacing of their
 * presentation times. */
static int scan_packets(const char *path, AVFormatContext *fmt, int vidx, EvsMediaInfo *info)
{
    int rc = 0;
    AVPacket *pkt = av_packet_alloc();
    int64_t *pts = NULL, n = 0, cap = 0;
    if (!pkt)
        return evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
    for (unsigned i = 0; i < fmt->nb_streams; i++)
        if ((int)i != vidx)
            fmt->streams[i]->discard = AVDISCARD_ALL;
    for (;;) {
        rc = av_read_frame(fmt, pkt);
        if (rc == AVERROR_EOF) {
            rc = 0;
            break;
        }
        if (rc < 0) {
            rc = evs__av_fail(rc == AVERROR_INVALIDDATA ? EVS_ERR_FORMAT : rc, rc, path,
                              "read error");
            goto end;
        }
        if (pkt->stream_index == vidx) {
            if (pkt->flags & AV_PKT_FLAG_CORRUPT) {
                rc = evs__bad_packet(path, fmt, "video", n);
                goto end;
            }
            /* int64 count: a frame index is int64 throughout media/. */
            if (n == cap) {
                cap = cap ? cap * 2 : 256;
                int64_t *np = realloc(pts, sizeof(*np) * (size_t)cap);
                if (!np) {
                    rc = evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
                    goto end;
                }
                pts = np;
            }
            pts[n++] = pkt->pts;
        }
        av_packet_unref(pkt);
    }
    info->nframes = n;
    if (n == 0) {
        rc = evs_fail(EVS_ERR_FORMAT, "media", "%s: video stream has no frames", path);
        goto end;
    }
    int64_t valid = 0;
    for (int64_t i = 0; i < n; i++)
        if (pts[i] != AV_NOPTS_VALUE)
            pts[valid++] = pts[i];
    if (valid >= 3) {
        qsort(pts, (size_t)valid, sizeof(*pts), cmp_i64);
        int64_t dmin = INT64_MAX, dmax = 0;
        for (int64_t i = 1; i < valid; i++) {
            int64_t d = pts[i] - pts[i - 1];
            dmin = d < dmin ? d : dmin;
            dmax = d > dmax ? d : dmax;
        }
        /* Rounded time bases jitter by a tick; real VFR differs by more. */
        info->vfr = dmax - dmin > 1 + dmax / 100;
        AVStream *st = fmt->streams[vidx];
        double tb = av_q2d(st->time_base);
        double span = (pts[valid - 1] - pts[0]) * tb;
        if (info->fps <= 0 && span > 0)
            info->fps = (valid - 1) / span;
        double fdur = info->fps > 0 ? 1 / info->fps : 0;
        double stated = st->duration > 0 ? st->duration * tb : 0;
        if (stated > 0 && span + fdur < stated - 1.5 * fdur) {
            rc = evs_fail(EVS_ERR_TRUNCATED, "media",
                          "%s: truncated: video stops at %.3f s of a stated %.3f s", path,
                          span + fdur, stated);
            goto end;
        }
        if (info->duration <= 0)
            info->duration = span + fdur;
    }
end:
    free(pts);
    av_packet_free(&pkt);
    return rc;
}

int evs_media_probe(EvsMediaInfo *info, const char *path)
{
    int rc;
    memset(info, 0, sizeof(*info));
    if (evs__seq_is(path)) {
        EvsVideoReader *r = NULL;
        if ((rc = evs_video_open(&r, path, 0)) < 0)
            return rc;
        *info = *evs_video_info(r);
        evs_video_free(&r);
        return 0;
    }
    AVFormatContext *fmt = NULL;
    if ((rc = evs__input_new(&fmt, path)) < 0)
        return rc;
    int vidx = evs__find_video(fmt);
    int aidx = av_find_best_stream(fmt, AVMEDIA_TYPE_AUDIO, -1, -1, NULL, 0);
    evs__media_info_fill(info, fmt, vidx, aidx);
    if (vidx < 0 && aidx < 0)
        rc = evs_fail(EVS_ERR_FORMAT, "media", "%s: no audio or video stream", path);
    else if (vidx >= 0)
        rc = scan_packets(path, fmt, vidx, info);
    avformat_close_input(&fmt);
    return rc;
}

int evs_fps_rational(double fps, int *num, int *den)
{
    if (!(fps > 0 && fps <= 1000))
        return evs_fail(EVS_ERR_RANGE, "media", "frame rate %g is outside (0, 1000]", fps);
    /* the continued fraction stops at the first convergent this close:
     * rates are typed or stored with a denominator of at most 1001 */
    AVRational q = av_d2q(fps, 1 << 20);
    *num = q.num, *den = q.den;
    return 0;
}
