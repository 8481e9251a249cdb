/* Video out: H.264 (libx264, yuv420p, CRF) in MP4 with optional AAC audio.
 * Audio is buffered as PCM and encoded only up to the current video time,
 * so packets reach the muxer already interleaved; at the end the audio is
 * padded or trimmed to the video's duration. Output goes to an evs_atomic
 * temporary that is renamed into place by evs_video_writer_finish(). */
#include "media_priv.h"

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct EvsVideoWriter {
    EvsWriterOpts o;
    char *path;
    EvsAtomic *atomic;
    AVFormatContext *oc;
    AVCodecContext *venc, *aenc;
    AVStream *vst, *ast;
    AVFrame *vframe, *aframe;
    AVPacket *pkt;
    struct SwsContext *sws;
    int64_t nframes;
    /* PCM not yet encoded, interleaved, from sample pcm_off of the buffer;
     * asent counts samples given to AAC. */
    float *pcm;
    int64_t pcm_off, pcm_n, pcm_cap, asent, audio_in;
    /* swscale's SIMD loads may read past the last pixel, so the caller's
     * frame is copied into a buffer with slack first. */
    uint8_t *scratch;
    size_t scratch_stride;
    /* the vframe buffer still holds the previous frame's conversion (our
     * RGB path), so a frame that changed only inside a rectangle needs
     * only that converted */
    const uint8_t *yuv_of;
    /* the YUV (3 planes, packed) of each keyed picture
     * (evs_video_writer_add_frame_over), made from its first frame */
    uint8_t **base;
    int nbase;
    size_t base_bytes;
    /* AAC on its own thread: FFmpeg's encoder costs about as much CPU as
     * x264's frame submission, and on the encoding thread it held the whole
     * run back (docs/benchmarks/synth.md). mu guards the PCM buffer, the
     * muxer and the fields below; the worker encodes up to auntil. */
    int athread, astop, arc, mu_init;
    int64_t auntil;
    pthread_t ath;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    AVPacket *apkt;
    char amsg[512];
};

static void *audio_main(void *arg);

static int fail_av(EvsVideoWriter *w, int averr, const char *what)
{
    return evs__av_fail(averr == AVERROR(ENOMEM) ? EVS_ERR_NOMEM : EVS_ERR_IO, averr, w->path,
                        what);
}

/* Drain an encoder into the muxer. */
static int drain(EvsVideoWriter *w, AVCodecContext *enc, AVStream *st)
{
    AVPacket *pkt = enc == w->aenc && w->apkt ? w->apkt : w->pkt;
    for (;;) {
        int rc = avcodec_receive_packet(enc, pkt);
        if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF)
            return 0;
        if (rc < 0)
            return fail_av(w, rc, "encoder error");
        av_packet_rescale_ts(pkt, enc->time_base, st->time_base);
        pkt->stream_index = st->index;
        if (w->athread)
            pthread_mutex_lock(&w->mu);
        rc = av_interleaved_write_frame(w->oc, pkt);
        if (w->athread)
            pthread_mutex_unlock(&w->mu);
        if (rc < 0)
            return fail_av(w, rc, "write error");
    }
}

static int open_video(EvsVideoWriter *w)
{
    const AVCodec *c = avcodec_find_encoder_by_name("libx264");
    if (!c)
        return evs_fail(EVS_ERR_UNSUPPORTED, "media", "%s: FFmpeg was built without libx264",
                        w->path);
    AVCodecContext *e = w->venc = avcodec_alloc_context3(c);
    if (!e || !(w->vst = avformat_new_stream(w->oc, NULL)))
        return evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
    e->width = w->o.width;
    e->height = w->o.height;
    e->pix_fmt = AV_PIX_FMT_YUV420P;
    e->time_base = (AVRational){w->o.fps_den, w->o.fps_num};
    e->framerate = (AVRational){w->o.fps_num, w->o.fps_den};
    e->gop_size = 2 * w->o.fps_num / w->o.fps_den + 1;
    /* Say what swscale's default RGB->YUV conversion actually produced. */
    e->color_range = AVCOL_RANGE_MPEG;
    e->colorspace = AVCOL_SPC_SMPTE170M;
    e->color_primaries = AVCOL_PRI_SMPTE170M;
    e->color_trc = AVCOL_TRC_SMPTE170M;
    if (w->oc->oformat->flags & AVFMT_GLOBALHEADER)
        e->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    char crf[16];
    snprintf(crf, sizeof(crf), "%d", w->o.crf);
    av_opt_set(e->priv_data, "crf", crf, 0);
    /* ultrafast with the deblocking filter put back: the whole frame moves
     * with the carrier head, and encoding it at veryfast was about 40 % of
     * a 30-s synthesis' CPU. On that clip at CRF 18 it cost 1.5 CPU s less
     * than veryfast, with 1.8 dB more PSNR in the mouth against a CRF-1
     * encode (40.1 against 38.3 dB), about 1.1 Mbit/s. CAVLC, not CABAC:
     * ultrafast makes no rate-distortion choices, so the entropy coder
     * leaves every decoded pixel as it is, and CAVLC cost 0.18 CPU s less
     * on that clip for an 8 % larger file (docs/benchmarks/synth.md).
     * EVS_X264_PRESET and EVS_X264_PARAMS override both for such
     * measurements. */
    const char *preset = getenv("EVS_X264_PRESET"), *params = getenv("EVS_X264_PARAMS");
    av_opt_set(e->priv_data, "preset", preset && *preset ? preset : "ultrafast", 0);
    av_opt_set(e->priv_data, "x264-params", params ? params : "cabac=0:deblock=1,0,0", 0);
    int rc = avcodec_open2(e, c, NULL);
    if (rc < 0)
        return fail_av(w, rc, "cannot open the H.264 encoder");
    if ((rc = avcodec_parameters_from_context(w->vst->codecpar, e)) < 0)
        return fail_av(w, rc, "codec parameters");
    w->vst->time_base = e->time_base;
    w->vst->avg_frame_rate = e->framerate;
    if (!(w->vframe = av_frame_alloc()))
        return evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
    w->vframe->format = e->pix_fmt;
    w->vframe->width = e->width;
    w->vframe->height = e->height;
    if ((rc = av_frame_get_buffer(w->vframe, 0)) < 0)
        return fail_av(w, rc, "frame buffer");
    return 0;
}

static int open_audio(EvsVideoWriter *w)
{
    const AVCodec *c = avcodec_find_encoder(AV_CODEC_ID_AAC);
    if (!c)
        return evs_fail(EVS_ERR_UNSUPPORTED, "media", "%s: no AAC encoder", w->path);
    AVCodecContext *e = w->aenc = avcodec_alloc_context3(c);
    if (!e || !(w->ast = avformat_new_stream(w->oc, NULL)))
        return evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
    e->sample_fmt = AV_SAMPLE_FMT_FLTP;
    e->sample_rate = w->o.audio_rate;
    av_channel_layout_default(&e->ch_layout, w->o.audio_channels);
    e->bit_rate = 64000 * (w->o.audio_channels < 2 ? 1 : 2);
    e->time_base = (AVRational){1, w->o.audio_rate};
    if (w->oc->oformat->flags & AVFMT_GLOBALHEADER)
        e->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    const char *coder = getenv("EVS_AAC_CODER");
    if (coder && *coder)
        av_opt_set(e->priv_data, "aac_coder", coder, 0);
    int rc = avcodec_open2(e, c, NULL);
    if (rc < 0)
        return fail_av(w, rc, "cannot open the AAC encoder");
    if ((rc = avcodec_parameters_from_context(w->ast->codecpar, e)) < 0)
        return fail_av(w, rc, "codec parameters");
    w->ast->time_base = e->time_base;
    if (!(w->aframe = av_frame_alloc()))
        return evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
    w->aframe->format = e->sample_fmt;
    w->aframe->sample_rate = e->sample_rate;
    w->aframe->nb_samples = e->frame_size;
    if ((rc = av_channel_layout_copy(&w->aframe->ch_layout, &e->ch_layout)) < 0 ||
        (rc = av_frame_get_buffer(w->aframe, 0)) < 0)
        return fail_av(w, rc, "audio frame buffer");
    return 0;
}

int evs_video_writer_new(EvsVideoWriter **out, const char *path, const EvsWriterOpts *opts)
{
    int rc = 0;
    *out = NULL;
    evs__media_init();
    EvsWriterOpts o = *opts;
    if (o.crf <= 0) /* 0 would be x264's lossless mode, which few players decode */
        o.crf = EVS_CRF_DEFAULT;
    if (o.fps_den <= 0)
        o.fps_den = 1;
    if (o.width <= 0 || o.height <= 0 || o.width % 2 || o.height % 2 || o.width > 16384 ||
        o.height > 16384)
        return evs_fail(EVS_ERR_INVAL, "media", "%s: frame size %dx%d must be even (yuv420p)", path,
                        o.width, o.height);
    if (o.fps_num <= 0 || o.crf > 51)
        return evs_fail(EVS_ERR_RANGE, "media", "%s: bad frame rate %d/%d or CRF %d", path,
                        o.fps_num, o.fps_den, o.crf);
    if (o.audio_rate < 0 || o.audio_rate > 96000 ||
        (o.audio_rate > 0 && (o.audio_channels < 1 || o.audio_channels > 8)))
        return evs_fail(EVS_ERR_RANGE, "media", "%s: bad audio format %d Hz, %d channels", path,
                        o.audio_rate, o.audio_channels);
    EvsVideoWriter *w = calloc(1, sizeof(*w));
    if (!w || !(w->path = strdup(path)) || !(w->pkt = av_packet_alloc())) {
        if (w)
            free(w->path);
        free(w);
        return evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
    }
    w->o = o;
    if ((rc = evs_atomic_new(&w->atomic, path, "media")) < 0)
        goto end;
    /* The container comes from the final name; the bytes go to the temporary. */
    const AVOutputFormat *of = av_guess_format(NULL, path, NULL);
    if (!of || avformat_query_codec(of, AV_CODEC_ID_H264, FF_COMPLIANCE_NORMAL) != 1)
        of = av_guess_format("mp4", NULL, NULL);
    const char *tmp = evs_atomic_path(w->atomic);
    rc = avformat_alloc_output_context2(&w->oc, of, NULL, tmp);
    if (rc < 0) {
        rc = fail_av(w, rc, "cannot set up the container");
        goto end;
    }
    if ((rc = open_video(w)) < 0)
        goto end;
    if (o.audio_rate > 0 && (rc = open_audio(w)) < 0)
        goto end;
    if ((rc = avio_open(&w->oc->pb, tmp, AVIO_FLAG_WRITE)) < 0) {
        rc = fail_av(w, rc, "cannot write");
        goto end;
    }
    AVDictionary *mux = NULL;
    /* Index first, so players can start before the whole file arrives. */
    av_dict_set(&mux, "movflags", "+faststart", 0);
    rc = avformat_write_header(w->oc, &mux);
    av_dict_free(&mux);
    if (rc < 0) {
        rc = fail_av(w, rc, "cannot write the header");
        goto end;
    }
    if (w->aenc && !getenv("EVS_AUDIO_INLINE")) {
        pthread_mutex_init(&w->mu, NULL);
        pthread_cond_init(&w->cv, NULL);
        w->mu_init = 1;
        if (!(w->apkt = av_packet_alloc())) {
            rc = evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
            goto end;
        }
        /* set first: the thread reads it; without a thread the audio is
         * encoded inline, as before */
        w->athread = 1;
        if (pthread_create(&w->ath, NULL, audio_main, w) != 0)
            w->athread = 0;
    }
end:
    if (rc < 0)
        evs_video_writer_free(&w);
    *out = w;
    return rc;
}

/* Encode one AAC frame of @p n samples from the head of the PCM buffer
 * (with the audio thread running, called with mu held; it is released
 * while the frame is encoded). */
static int encode_audio_frame(EvsVideoWriter *w, int n)
{
    int ch = w->o.audio_channels, rc;
    if ((rc = av_frame_make_writable(w->aframe)) < 0)
        return fail_av(w, rc, "audio frame");
    w->aframe->nb_samples = n;
    const float *src = w->pcm + (size_t)w->pcm_off * ch;
    for (int c = 0; c < ch; c++) {
        float *d = (float *)w->aframe->data[c];
        for (int i = 0; i < n; i++)
            d[i] = src[(size_t)i * ch + c];
    }
    w->aframe->pts = w->asent;
    w->asent += n;
    /* consumed from the head; the buffer is compacted when audio is added
     * (moving the rest down per AAC frame made a 30-s track cost 3 GB of
     * copies) */
    w->pcm_off += n;
    w->pcm_n -= n;
    int threaded = w->athread;
    if (threaded)
        pthread_mutex_unlock(&w->mu);
    if ((rc = avcodec_send_frame(w->aenc, w->aframe)) < 0)
        rc = fail_av(w, rc, "audio encoder error");
    else
        rc = drain(w, w->aenc, w->ast);
    if (threaded)
        pthread_mutex_lock(&w->mu);
    return rc;
}

static void *audio_main(void *arg)
{
    EvsVideoWriter *w = arg;
    int fs = w->aenc->frame_size;
    pthread_mutex_lock(&w->mu);
    for (;;) {
        if (w->pcm_n >= fs && w->asent + fs <= w->auntil) {
            int rc = encode_audio_frame(w, fs);
            if (rc < 0) {
                const char *m = evs_error_message();
                snprintf(w->amsg, sizeof(w->amsg), "%s", m ? m : evs_strerror(rc));
                w->arc = rc;
                break;
            }
            continue;
        }
        if (w->astop)
            break;
        pthread_cond_wait(&w->cv, &w->mu);
    }
    pthread_cond_broadcast(&w->cv);
    pthread_mutex_unlock(&w->mu);
    return NULL;
}

/* Tell the audio thread how far the video is. */
static void audio_until(EvsVideoWriter *w, int64_t until)
{
    pthread_mutex_lock(&w->mu);
    w->auntil = until;
    pthread_cond_signal(&w->cv);
    pthread_mutex_unlock(&w->mu);
}

/* Stop the audio thread once it has encoded what it may; @return its error,
 * its message recorded in this thread. */
static int audio_stop(EvsVideoWriter *w)
{
    if (!w->athread)
        return 0;
    pthread_mutex_lock(&w->mu);
    w->astop = 1;
    pthread_cond_signal(&w->cv);
    pthread_mutex_unlock(&w->mu);
    pthread_join(w->ath, NULL);
    w->athread = 0;
    if (w->arc < 0)
        return evs_fail(w->arc, "media", "%s", w->amsg);
    return 0;
}

/* Encode the buffered audio that lies before @p until (in samples). */
static int pump_audio(EvsVideoWriter *w, int64_t until)
{
    int fs = w->aenc->frame_size;
    while (w->pcm_n >= fs && w->asent + fs <= until) {
        int rc = encode_audio_frame(w, fs);
        if (rc < 0)
            return rc;
    }
    return 0;
}

static int64_t video_time_in_samples(const EvsVideoWriter *w, int64_t frames)
{
    return av_rescale(frames, (int64_t)w->o.audio_rate * w->o.fps_den, w->o.fps_num);
}

/* RGB24 -> yuv420p in BT.601 limited range (what the stream is tagged
 * as), 16-bit fixed point, chroma from the mean of each 2x2 block. It
 * replaces swscale's bicubic path for the common RGB input: on a 30-s
 * GRID sentence that conversion was a tenth of the whole run's CPU time
 * (docs/benchmarks/synth.md). */
/* GCC -O2's "very cheap" vectoriser skips loops of unknown length */
EVS_CLONES_VECTORISE static void rgb_to_yuv420(const EvsImage *src, AVFrame *dst, int x0, int y0,
                                               int x1, int y1)
{
    /* [x0, x1) x [y0, y1), x0 and y0 even */
    for (int y = y0; y < y1; y++) {
        const uint8_t *s = EVS_IMG_ROW(src, y);
        uint8_t *Y = dst->data[0] + (size_t)y * dst->linesize[0];
        for (int x = x0; x < x1; x++) {
            int r = s[3 * x], g = s[3 * x + 1], b = s[3 * x + 2];
            Y[x] = (uint8_t)((16829 * r + 33039 * g + 6416 * b + (16 << 16) + (1 << 15)) >> 16);
        }
    }
    for (int y = y0 / 2; y < y1 / 2; y++) {
        const uint8_t *a = EVS_IMG_ROW(src, 2 * y), *c = EVS_IMG_ROW(src, 2 * y + 1);
        uint8_t *U = dst->data[1] + (size_t)y * dst->linesize[1];
        uint8_t *V = dst->data[2] + (size_t)y * dst->linesize[2];
        for (int x = x0 / 2; x < x1 / 2; x++) {
            const uint8_t *p = a + 6 * x, *q = c + 6 * x;
            int r = p[0] + p[3] + q[0] + q[3], g = p[1] + p[4] + q[1] + q[4];
            int b = p[2] + p[5] + q[2] + q[5];
            U[x] = (uint8_t)((-9714 * r - 19070 * g + 28784 * b + (128 << 18) + (1 << 17)) >> 18);
            V[x] = (uint8_t)((28784 * r - 24103 * g - 4681 * b + (128 << 18) + (1 << 17)) >> 18);
        }
    }
}

/* Rectangle (cx, cy, cw, ch) clipped to the W x H frame and widened to
 * whole 2x2 chroma blocks, as [x0, x1) x [y0, y1). */
static void chroma_rect(int W, int H, int cx, int cy, int cw, int ch, int *x0, int *y0, int *x1,
                        int *y1)
{
    *x0 = cx < 0 ? 0 : cx & ~1, *y0 = cy < 0 ? 0 : cy & ~1;
    int ex = cx + cw > W ? W : cx + cw, ey = cy + ch > H ? H : cy + ch;
    ex += ex & 1, ey += ey & 1;
    *x1 = ex > W ? W : ex, *y1 = ey > H ? H : ey;
}

/* Send the converted frame to the encoder, and the audio up to its time. */
static int submit(EvsVideoWriter *w)
{
    int rc;
    w->vframe->pts = w->nframes++;
    if ((rc = avcodec_send_frame(w->venc, w->vframe)) < 0)
        return fail_av(w, rc, "video encoder error");
    if ((rc = drain(w, w->venc, w->vst)) < 0)
        return rc;
    if (w->athread)
        audio_until(w, video_time_in_samples(w, w->nframes));
    else if (w->aenc)
        rc = pump_audio(w, video_time_in_samples(w, w->nframes));
    return rc;
}

/* Copy the vframe's planes to or from a packed buffer. */
static void planes_copy(EvsVideoWriter *w, uint8_t *buf, int to_buf)
{
    for (int p = 0; p < 3; p++) {
        int pw = p ? (w->o.width + 1) / 2 : w->o.width,
            ph = p ? (w->o.height + 1) / 2 : w->o.height;
        for (int y = 0; y < ph; y++) {
            uint8_t *row = w->vframe->data[p] + (size_t)y * w->vframe->linesize[p];
            if (to_buf)
                memcpy(buf, row, (size_t)pw);
            else
                memcpy(row, buf, (size_t)pw);
            buf += pw;
        }
    }
}

/* Pictures kept for evs_video_writer_add_frame_over (a GRID carrier: 75,
 * 12 MB); keys beyond are converted whole. */
#define BASE_KEYS 1024
#define BASE_BYTES ((size_t)128 << 20)

int evs_video_writer_add_frame_over(EvsVideoWriter *self, const EvsImage *frame, int key, int x,
                                    int y, int cw, int ch)
{
    EvsVideoWriter *w = self;
    int W = w->o.width, H = w->o.height, rc;
    size_t bytes = (size_t)W * H + 2 * (size_t)((W + 1) / 2) * ((H + 1) / 2);
    if (key < 0 || key >= BASE_KEYS || frame->fmt != EVS_PIX_RGB24 || frame->width != W ||
        frame->height != H || getenv("EVS_SWSCALE"))
        return evs_video_writer_add_frame(w, frame);
    if (key >= w->nbase) {
        uint8_t **nb = realloc(w->base, sizeof(uint8_t *) * (size_t)(key + 1));
        if (!nb)
            return evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
        memset(nb + w->nbase, 0, sizeof(uint8_t *) * (size_t)(key + 1 - w->nbase));
        w->base = nb, w->nbase = key + 1;
    }
    if (!w->base[key]) {
        /* the first frame of a key: converted whole, and kept */
        if ((rc = evs_video_writer_add_frame(w, frame)) < 0)
            return rc;
        if (w->base_bytes + bytes <= BASE_BYTES && (w->base[key] = malloc(bytes))) {
            planes_copy(w, w->base[key], 1);
            w->base_bytes += bytes;
        }
        return 0;
    }
    if ((rc = av_frame_make_writable(w->vframe)) < 0)
        return fail_av(w, rc, "frame buffer");
    planes_copy(w, w->base[key], 0);
    int x0, y0, x1, y1;
    chroma_rect(W, H, x, y, cw, ch, &x0, &y0, &x1, &y1);
    if (x1 > x0 && y1 > y0)
        rgb_to_yuv420(frame, w->vframe, x0, y0, x1, y1);
    w->yuv_of = w->vframe->data[0];
    return submit(w);
}

int evs_video_writer_add_frame(EvsVideoWriter *self, const EvsImage *frame)
{
    return evs_video_writer_add_frame_changed(self, frame, 0, 0, -1, -1);
}

int evs_video_writer_add_frame_changed(EvsVideoWriter *self, const EvsImage *frame, int cx, int cy,
                                       int cw, int ch)
{
    EvsVideoWriter *w = self;
    EvsImage *tmp = NULL;
    int rc;
    if (frame->width != w->o.width || frame->height != w->o.height)
        return evs_fail(EVS_ERR_INVAL, "media", "%s: frame %lld is %dx%d, the video is %dx%d",
                        w->path, (long long)w->nframes, frame->width, frame->height, w->o.width,
                        w->o.height);
    const EvsImage *src = frame;
    if (frame->fmt != EVS_PIX_RGB24 && frame->fmt != EVS_PIX_GRAY8) {
        if ((rc = evs_image_convert_new(&tmp, frame, EVS_PIX_RGB24)) < 0)
            return rc;
        src = tmp;
    }
    if ((rc = av_frame_make_writable(w->vframe)) < 0) {
        rc = fail_av(w, rc, "frame buffer");
        goto end;
    }
    if (src->fmt == EVS_PIX_RGB24 && !getenv("EVS_SWSCALE")) {
        int W = src->width, H = src->height, x0 = 0, y0 = 0, x1 = W, y1 = H;
        if (cw >= 0 && ch >= 0 && w->yuv_of == w->vframe->data[0])
            chroma_rect(W, H, cx, cy, cw, ch, &x0, &y0, &x1, &y1);
        if (x1 > x0 && y1 > y0)
            rgb_to_yuv420(src, w->vframe, x0, y0, x1, y1);
        w->yuv_of = w->vframe->data[0];
        goto encode;
    }
    w->yuv_of = NULL;
    enum AVPixelFormat sf = src->fmt == EVS_PIX_GRAY8 ? AV_PIX_FMT_GRAY8 : AV_PIX_FMT_RGB24;
    w->sws = sws_getCachedContext(w->sws, src->width, src->height, sf, w->o.width, w->o.height,
                                  AV_PIX_FMT_YUV420P, SWS_BICUBIC, NULL, NULL, NULL);
    if (!w->sws) {
        rc =
            evs_fail(EVS_ERR_UNSUPPORTED, "media", "%s: cannot convert frames to yuv420p", w->path);
        goto end;
    }
    size_t row = (size_t)src->width * src->channels;
    if (!w->scratch || w->scratch_stride < row) {
        free(w->scratch);
        w->scratch_stride = (row + 63) & ~(size_t)63;
        if (!(w->scratch = calloc(w->scratch_stride * (size_t)src->height + 256, 1))) {
            rc = evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
            goto end;
        }
    }
    for (int y = 0; y < src->height; y++)
        memcpy(w->scratch + (size_t)y * w->scratch_stride, EVS_IMG_ROW(src, y), row);
    const uint8_t *sp[4] = {w->scratch};
    int sl[4] = {(int)w->scratch_stride};
    sws_scale(w->sws, sp, sl, 0, src->height, w->vframe->data, w->vframe->linesize);
encode:
    rc = submit(w);
end:
    evs_image_free(&tmp);
    return rc;
}

int evs_video_writer_add_audio(EvsVideoWriter *self, const float *pcm, int64_t nsamples)
{
    EvsVideoWriter *w = self;
    if (!w->aenc)
        return evs_fail(EVS_ERR_INVAL, "media", "%s: writer was opened without audio", w->path);
    if (nsamples <= 0)
        return 0;
    int ch = w->o.audio_channels, rc = 0;
    if (w->athread)
        pthread_mutex_lock(&w->mu);
    if (w->pcm_off > 0) {
        memmove(w->pcm, w->pcm + (size_t)w->pcm_off * ch, sizeof(float) * (size_t)(w->pcm_n * ch));
        w->pcm_off = 0;
    }
    if (w->pcm_n + nsamples > w->pcm_cap) {
        /* int64 sample counts, as in audio.c: not EVS_ARRAY_GROW's int. */
        int64_t nc = w->pcm_cap ? w->pcm_cap : 1 << 15;
        while (nc < w->pcm_n + nsamples)
            nc *= 2;
        float *np = realloc(w->pcm, sizeof(float) * (size_t)(nc * ch));
        if (!np) {
            rc = evs_fail(EVS_ERR_NOMEM, "media", "out of memory for audio");
            goto end;
        }
        w->pcm = np;
        w->pcm_cap = nc;
    }
    memcpy(w->pcm + w->pcm_n * ch, pcm, sizeof(float) * (size_t)(nsamples * ch));
    w->pcm_n += nsamples;
    w->audio_in += nsamples;
end:
    if (w->athread) {
        pthread_cond_signal(&w->cv);
        pthread_mutex_unlock(&w->mu);
        return rc;
    }
    return rc < 0 ? rc : pump_audio(w, video_time_in_samples(w, w->nframes));
}

/* Make the audio exactly as long as the video, then encode all of it. */
static int finish_audio(EvsVideoWriter *w)
{
    int64_t target = video_time_in_samples(w, w->nframes);
    int64_t have = w->asent + w->pcm_n;
    int ch = w->o.audio_channels, fs = w->aenc->frame_size, rc;
    if (have > target) {
        int64_t extra = have - target;
        if (extra > video_time_in_samples(w, 1))
            evs_warn("media", "%s: dropping %.3f s of audio past the end of the video", w->path,
                     (double)extra / w->o.audio_rate);
        w->pcm_n = w->pcm_n > extra ? w->pcm_n - extra : 0;
    } else if (have < target) {
        int64_t pad = target - have;
        float *z = calloc((size_t)(pad * ch), sizeof(float));
        if (!z)
            return evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
        int64_t before = w->audio_in;
        rc = evs_video_writer_add_audio(w, z, pad);
        free(z);
        w->audio_in = before;
        if (rc < 0)
            return rc;
    }
    if ((rc = pump_audio(w, INT64_MAX)) < 0)
        return rc;
    if (w->pcm_n > 0 && (rc = encode_audio_frame(w, (int)(w->pcm_n < fs ? w->pcm_n : fs))) < 0)
        return rc;
    if ((rc = avcodec_send_frame(w->aenc, NULL)) < 0)
        return fail_av(w, rc, "audio encoder flush");
    return drain(w, w->aenc, w->ast);
}

int evs_video_writer_finish(EvsVideoWriter **self)
{
    EvsVideoWriter *w = *self;
    int rc;
    if (!w)
        return evs_fail(EVS_ERR_INVAL, "media", "no video writer");
    if (w->nframes == 0) {
        rc = evs_fail(EVS_ERR_INVAL, "media", "%s: no frames were written", w->path);
        goto end;
    }
    if ((rc = avcodec_send_frame(w->venc, NULL)) < 0) {
        rc = fail_av(w, rc, "video encoder flush");
        goto end;
    }
    if ((rc = drain(w, w->venc, w->vst)) < 0)
        goto end;
    /* the rest of the audio (padding, the last frame, the flush) here */
    if ((rc = audio_stop(w)) < 0)
        goto end;
    if (w->aenc && (rc = finish_audio(w)) < 0)
        goto end;
    if ((rc = av_write_trailer(w->oc)) < 0) {
        rc = fail_av(w, rc, "cannot write the trailer");
        goto end;
    }
    if ((rc = avio_closep(&w->oc->pb)) < 0) {
        rc = fail_av(w, rc, "write error");
        goto end;
    }
    rc = evs_atomic_commit(&w->atomic);
end:
    evs_video_writer_free(self);
    return rc;
}

void evs_video_writer_free(EvsVideoWriter **self)
{
    if (!self || !*self)
        return;
    EvsVideoWriter *w = *self;
    if (w->athread) {
        audio_stop(w);
        evs_error_clear();
    }
    if (w->mu_init) {
        pthread_mutex_destroy(&w->mu);
        pthread_cond_destroy(&w->cv);
    }
    av_packet_free(&w->apkt);
    if (w->oc) {
        avio_closep(&w->oc->pb);
        avformat_free_context(w->oc);
    }
    avcodec_free_context(&w->venc);
    avcodec_free_context(&w->aenc);
    av_frame_free(&w->vframe);
    av_frame_free(&w->aframe);
    av_packet_free(&w->pkt);
    sws_freeContext(w->sws);
    evs_atomic_abort(&w->atomic);
    free(w->pcm);
    free(w->scratch);
    for (int k = 0; k < w->nbase; k++)
        free(w->base[k]);
    free(w->base);
    free(w->path);
    free(w);
    *self = NULL;
}
