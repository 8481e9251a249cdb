/* Audio in (FFmpeg decode + libswresample to float at any rate/channel
 * count, aligned so sample 0 is the time of the first video frame) and
 * 16-bit PCM WAV out. */
#include "media_priv.h"

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/opt.h>
#include <libswresample/swresample.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct PcmBuf {
    float *v;
    int64_t n, cap; /* in samples per channel */
    int channels;
} PcmBuf;

/* Sample counts are int64 (an hour at 48 kHz is near INT_MAX / 10), so
 * this does not use EVS_ARRAY_GROW's int capacity. */
static int pcm_reserve(PcmBuf *b, int64_t more)
{
    if (b->n + more <= b->cap)
        return 0;
    int64_t nc = b->cap ? b->cap : 1 << 16;
    while (nc < b->n + more)
        nc *= 2;
    float *nv = realloc(b->v, sizeof(float) * (size_t)nc * (size_t)b->channels);
    if (!nv)
        return evs_fail(EVS_ERR_NOMEM, "media", "out of memory for audio");
    b->v = nv;
    b->cap = nc;
    return 0;
}

/* Push @p nin samples of @p in (NULL to flush) through the resampler into
 * @p b. */
static int resample_data(SwrContext *swr, PcmBuf *b, const uint8_t **in, int nin)
{
    int64_t room = swr_get_out_samples(swr, nin);
    if (room < 0)
        return evs_fail(EVS_ERR_FORMAT, "media", "resampler error");
    int rc = pcm_reserve(b, room + 16);
    if (rc < 0)
        return rc;
    uint8_t *out = (uint8_t *)(b->v + b->n * b->channels);
    int got = swr_convert(swr, &out, (int)(room + 16), in, in ? nin : 0);
    if (got < 0)
        return evs_fail(EVS_ERR_FORMAT, "media", "resampler error");
    b->n += got;
    return 0;
}

/* Push frame @p in (NULL to flush) through the resampler into @p b. */
static int resample(SwrContext *swr, PcmBuf *b, const AVFrame *in)
{
    return in ? resample_data(swr, b, (const uint8_t **)in->extended_data, in->nb_samples)
              : resample_data(swr, b, NULL, 0);
}

int evs_audio_load(float **pcm, int64_t *nsamples, const char *path, int rate, int channels)
{
    return evs_audio_load_span(pcm, nsamples, NULL, path, rate, channels, 0);
}

int evs_audio_load_span(float **pcm, int64_t *nsamples, int *cut, const char *path, int rate,
                        int channels, double max_seconds)
{
    int rc = 0;
    AVFormatContext *fmt = NULL;
    AVCodecContext *dec = NULL;
    AVPacket *pkt = NULL;
    AVFrame *frm = NULL;
    SwrContext *swr = NULL;
    PcmBuf b = {0};
    int64_t first_pts = AV_NOPTS_VALUE, npkt = -1, cap = 0;
    *pcm = NULL;
    *nsamples = 0;
    if (cut)
        *cut = 0;
    if (rate < 0 || rate > 768000 || channels < 0 || channels > 16)
        return evs_fail(EVS_ERR_RANGE, "media", "%s: bad audio format %d Hz, %d channels", path,
                        rate, channels);
    if (evs__seq_is(path))
        return evs_fail(EVS_ERR_NOTFOUND, "media", "%s: no audio stream (image sequence)", path);
    if ((rc = evs__input_new(&fmt, path)) < 0)
        return rc;
    int aidx = av_find_best_stream(fmt, AVMEDIA_TYPE_AUDIO, -1, -1, NULL, 0);
    if (aidx < 0) {
        rc = evs_fail(EVS_ERR_NOTFOUND, "media", "%s: no audio stream", path);
        goto end;
    }
    AVStream *st = fmt->streams[aidx];
    const AVCodec *codec = avcodec_find_decoder(st->codecpar->codec_id);
    if (!codec) {
        rc = evs_fail(EVS_ERR_UNSUPPORTED, "media", "%s: no decoder for %s", path,
                      avcodec_get_name(st->codecpar->codec_id));
        goto end;
    }
    dec = avcodec_alloc_context3(codec);
    pkt = av_packet_alloc();
    frm = av_frame_alloc();
    if (!dec || !pkt || !frm) {
        rc = evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
        goto end;
    }
    if ((rc = avcodec_parameters_to_context(dec, st->codecpar)) < 0) {
        rc = evs__av_fail(rc, rc, path, "bad audio codec parameters");
        goto end;
    }
    dec->err_recognition = AV_EF_EXPLODE | AV_EF_CRCCHECK;
    dec->pkt_timebase = st->time_base;
    if ((rc = avcodec_open2(dec, codec, NULL)) < 0) {
        rc = evs__av_fail(rc, rc, path, "cannot open audio decoder");
        goto end;
    }
    if (!rate)
        rate = dec->sample_rate;
    if (!channels)
        channels = dec->ch_layout.nb_channels;
    if (rate <= 0 || channels <= 0) {
        rc = evs_fail(EVS_ERR_FORMAT, "media", "%s: audio stream has no rate or channels", path);
        goto end;
    }
    b.channels = channels;
    /* Decoding stops one second past the span asked for (plus the lead the
     * A/V shift below may drop): an hour of speech is not held for 30 s of
     * labels. */
    if (max_seconds > 0)
        cap = (int64_t)((max_seconds + 1.0) * rate) + rate;
    for (unsigned i = 0; i < fmt->nb_streams; i++)
        if ((int)i != aidx)
            fmt->streams[i]->discard = AVDISCARD_ALL;

    int eof = 0, capped = 0;
    while (!eof) {
        if (cap && b.n >= cap) {
            capped = 1;
            break;
        }
        rc = av_read_frame(fmt, pkt);
        if (rc == AVERROR_EOF) {
            eof = 1;
            rc = avcodec_send_packet(dec, NULL);
        } else if (rc < 0) {
            rc = evs__av_fail(rc == AVERROR_INVALIDDATA ? EVS_ERR_FORMAT : rc, rc, path,
                              "read error");
            goto end;
        } else if (pkt->stream_index != aidx) {
            av_packet_unref(pkt);
            continue;
        } else {
            npkt++;
            if (pkt->flags & AV_PKT_FLAG_CORRUPT) {
                rc = evs__bad_packet(path, fmt, "audio", npkt);
                goto end;
            }
            rc = avcodec_send_packet(dec, pkt);
            av_packet_unref(pkt);
        }
        if (rc < 0 && rc != AVERROR_EOF) {
            rc = evs__av_fail(EVS_ERR_FORMAT, rc, path, "corrupt audio");
            goto end;
        }
        for (;;) {
            rc = avcodec_receive_frame(dec, frm);
            if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF)
                break;
            if (rc < 0) {
                rc = evs__av_fail(EVS_ERR_FORMAT, rc, path, "corrupt audio");
                goto end;
            }
            if (frm->decode_error_flags || (frm->flags & AV_FRAME_FLAG_CORRUPT)) {
                rc = evs_fail(EVS_ERR_FORMAT, "media", "%s: corrupt audio frame", path);
                goto end;
            }
            if (first_pts == AV_NOPTS_VALUE)
                first_pts = frm->best_effort_timestamp;
            if (!swr) {
                AVChannelLayout out_layout;
                av_channel_layout_default(&out_layout, channels);
                AVChannelLayout in_layout = {0}; /* av_channel_layout_copy uninits dst first */
                if (frm->ch_layout.order == AV_CHANNEL_ORDER_UNSPEC)
                    av_channel_layout_default(&in_layout, frm->ch_layout.nb_channels);
                else
                    av_channel_layout_copy(&in_layout, &frm->ch_layout);
                rc = swr_alloc_set_opts2(&swr, &out_layout, AV_SAMPLE_FMT_FLT, rate, &in_layout,
                                         (enum AVSampleFormat)frm->format, frm->sample_rate, 0,
                                         NULL);
                av_channel_layout_uninit(&in_layout);
                av_channel_layout_uninit(&out_layout);
                if (rc < 0 || (rc = swr_init(swr)) < 0) {
                    rc = evs__av_fail(EVS_ERR_UNSUPPORTED, rc, path, "cannot set up resampling");
                    goto end;
                }
            }
            rc = resample(swr, &b, frm);
            av_frame_unref(frm);
            if (rc < 0)
                goto end;
        }
    }
    rc = 0;
    if (!swr) {
        rc = evs_fail(EVS_ERR_FORMAT, "media", "%s: no decodable audio", path);
        goto end;
    }
    if ((rc = resample(swr, &b, NULL)) < 0)
        goto end;

    /* A stream that ends well before its stated duration was cut short. */
    double stated = st->duration > 0 ? st->duration * av_q2d(st->time_base) : 0;
    double got = (double)b.n / rate;
    if (!capped && stated > 0 && got < stated - 0.05) {
        rc = evs_fail(EVS_ERR_TRUNCATED, "media",
                      "%s: truncated: audio stops at %.3f s of a stated %.3f s", path, got, stated);
        goto end;
    }

    /* Put sample 0 at the first video frame's time so A/V stay in sync. */
    int vidx = evs__find_video(fmt);
    if (vidx >= 0 && first_pts != AV_NOPTS_VALUE) {
        AVStream *vs = fmt->streams[vidx];
        double v0 = vs->start_time != AV_NOPTS_VALUE ? vs->start_time * av_q2d(vs->time_base) : 0;
        double a0 = first_pts * av_q2d(st->time_base);
        int64_t shift = llround((a0 - v0) * rate);
        if (shift > 0) {
            if ((rc = pcm_reserve(&b, shift)) < 0)
                goto end;
            memmove(b.v + shift * channels, b.v, sizeof(float) * (size_t)(b.n * channels));
            memset(b.v, 0, sizeof(float) * (size_t)(shift * channels));
            b.n += shift;
        } else if (shift < 0) {
            int64_t drop = -shift < b.n ? -shift : b.n;
            memmove(b.v, b.v + drop * channels, sizeof(float) * (size_t)((b.n - drop) * channels));
            b.n -= drop;
        }
    }
    if (capped && b.n > (int64_t)(max_seconds * rate) + rate) {
        b.n = (int64_t)(max_seconds * rate) + rate;
        float *v = realloc(b.v, sizeof(float) * (size_t)(b.n * channels));
        if (v)
            b.v = v;
    }
    if (cut)
        *cut = capped;
    *pcm = b.v;
    *nsamples = b.n;
    b.v = NULL;
end:
    free(b.v);
    swr_free(&swr);
    av_frame_free(&frm);
    av_packet_free(&pkt);
    avcodec_free_context(&dec);
    avformat_close_input(&fmt);
    return rc;
}

int evs_audio_resample_new(float **out, int64_t *nout, const float *pcm, int64_t n, int rate,
                           int to_rate)
{
    SwrContext *swr = NULL;
    PcmBuf b = {.channels = 1};
    *out = NULL;
    *nout = 0;
    if (rate <= 0 || to_rate <= 0 || rate > 768000 || to_rate > 768000 || n < 0 || (n && !pcm))
        return evs_fail(EVS_ERR_RANGE, "media", "bad resampling %d Hz to %d Hz", rate, to_rate);
    AVChannelLayout mono = AV_CHANNEL_LAYOUT_MONO;
    int rc = swr_alloc_set_opts2(&swr, &mono, AV_SAMPLE_FMT_FLT, to_rate, &mono, AV_SAMPLE_FMT_FLT,
                                 rate, 0, NULL);
    if (rc < 0 || (rc = swr_init(swr)) < 0) {
        rc = evs__av_fail(EVS_ERR_UNSUPPORTED, rc, "audio", "cannot set up resampling");
        goto end;
    }
    /* in pieces, so that the resampler's own buffer stays small */
    for (int64_t at = 0; at < n; at += 1 << 16) {
        const uint8_t *in = (const uint8_t *)(pcm + at);
        if ((rc = resample_data(swr, &b, &in, (int)(n - at < (1 << 16) ? n - at : 1 << 16))) < 0)
            goto end;
    }
    if ((rc = resample_data(swr, &b, NULL, 0)) < 0)
        goto end;
    if (!b.v && (rc = pcm_reserve(&b, 1)) < 0)
        goto end;
    *out = b.v;
    *nout = b.n;
    b.v = NULL;
    rc = 0;
end:
    free(b.v);
    swr_free(&swr);
    return rc;
}

static void put16(uint8_t *p, unsigned v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}
static void put32(uint8_t *p, uint32_t v)
{
    put16(p, v & 0xffff);
    put16(p + 2, v >> 16);
}

static int write_fail(const char *path)
{
    return evs_fail(EVS_ERR_IO, "media", "%s: write error: %s", path, strerror(errno));
}

int evs_audio_write_wav(const char *path, const float *pcm, int64_t nsamples, int rate,
                        int channels)
{
    int rc = 0;
    EvsAtomic *a = NULL;
    FILE *f = NULL;
    int16_t *buf = NULL;
    if (rate <= 0 || channels <= 0 || channels > 16 || nsamples < 0)
        return evs_fail(EVS_ERR_INVAL, "media", "%s: bad WAV format %d Hz, %d channels", path, rate,
                        channels);
    uint64_t bytes = (uint64_t)nsamples * (uint64_t)channels * 2;
    if (bytes > 0xFFFFFFFFu - 36)
        return evs_fail(EVS_ERR_RANGE, "media", "%s: too much audio for a WAV file", path);
    if ((rc = evs_atomic_new(&a, path, "media")) < 0)
        return rc;
    if ((rc = evs_atomic_file(a, &f, "wb")) < 0)
        goto end;
    uint8_t h[44];
    memcpy(h, "RIFF", 4);
    put32(h + 4, (uint32_t)(36 + bytes));
    memcpy(h + 8, "WAVEfmt ", 8);
    put32(h + 16, 16);
    put16(h + 20, 1); /* PCM */
    put16(h + 22, (unsigned)channels);
    put32(h + 24, (uint32_t)rate);
    put32(h + 28, (uint32_t)(rate * channels * 2));
    put16(h + 32, (unsigned)(channels * 2));
    put16(h + 34, 16);
    memcpy(h + 36, "data", 4);
    put32(h + 40, (uint32_t)bytes);
    size_t chunk = 65536;
    if (!(buf = malloc(chunk * sizeof(*buf)))) {
        rc = evs_fail(EVS_ERR_NOMEM, "media", "out of memory");
        goto end;
    }
    if (fwrite(h, 1, sizeof(h), f) != sizeof(h)) {
        rc = write_fail(path);
        goto end;
    }
    size_t total = (size_t)nsamples * (size_t)channels;
    for (size_t i = 0; i < total; i += chunk) {
        size_t n = total - i < chunk ? total - i : chunk;
        for (size_t k = 0; k < n; k++) {
            float v = pcm[i + k];
            v = v > 1 ? 1 : v < -1 ? -1 : v;
            /* Little-endian samples: WAV is LE, so are our targets; keep it
             * explicit all the same. */
            int16_t s = (int16_t)lrintf(v * 32767.0f);
            put16((uint8_t *)&buf[k], (uint16_t)s);
        }
        if (fwrite(buf, sizeof(*buf), n, f) != n) {
            rc = write_fail(path);
            goto end;
        }
    }
    rc = evs_atomic_commit(&a);
end:
    free(buf);
    evs_atomic_abort(&a);
    return rc;
}
