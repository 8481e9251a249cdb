/* Media round trips: generated frames + tone -> H.264/AAC MP4 -> decode and
 * compare (frame count, PSNR, exact pts, A/V duration, audio SNR); PNG
 * sequences; WAV; the bundled GRID clips; bad input through the API. */
#define _XOPEN_SOURCE 700
#include "check.h"
#include "evs_media.h"

#include <ftw.h>
#include <libavformat/avformat.h>
#include <math.h>
#include <stdint.h>
#include <sys/stat.h>
#include <unistd.h>

static char tmpdir[256];

static const char *tmp(const char *name)
{
    static char buf[8][512];
    static int k;
    k = (k + 1) % 8;
    snprintf(buf[k], sizeof(buf[k]), "%s/%s", tmpdir, name);
    return buf[k];
}

static int rm_one(const char *p, const struct stat *s, int flag, struct FTW *f)
{
    (void)s, (void)flag, (void)f;
    return remove(p);
}

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static uint32_t rng(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 32);
}

/* A smooth moving scene: gradient, a drifting disk and a sinusoid with
 * seeded phases, so the codec sees motion but no incompressible noise. */
static void draw_frame(EvsImage *img, int t, const double *ph)
{
    double cx = img->width * (0.3 + 0.4 * (t % 50) / 50.0), cy = img->height * 0.5;
    for (int y = 0; y < img->height; y++)
        for (int x = 0; x < img->width; x++) {
            double d = hypot(x - cx, y - cy);
            double disk = d < 30 ? 1 : d < 34 ? (34 - d) / 4 : 0;
            for (int c = 0; c < 3; c++) {
                double v = 0.2 + 0.5 * x / img->width + 0.1 * sin(0.05 * y + ph[c] + 0.2 * t);
                v = v * (1 - disk) + disk * (c == 0 ? 0.9 : 0.2);
                int q = (int)lround(v * 255);
                EVS_IMG_U8(img, x, y, c) = (uint8_t)(q < 0 ? 0 : q > 255 ? 255 : q);
            }
        }
}

static double psnr_u8(const EvsImage *a, const EvsImage *b)
{
    double se = 0;
    size_t n = 0;
    for (int y = 0; y < a->height; y++)
        for (int x = 0; x < a->width * a->channels; x++) {
            double d = (double)EVS_IMG_ROW(a, y)[x] - EVS_IMG_ROW(b, y)[x];
            se += d * d;
            n++;
        }
    return se == 0 ? 99 : 10 * log10(255.0 * 255.0 / (se / n));
}

enum { W = 320, H = 240, FPS = 25, NF = 64, RATE = 44100, CH = 2 };

static void tone(float *pcm, int64_t n)
{
    for (int64_t i = 0; i < n; i++) {
        double t = (double)i / RATE;
        pcm[i * CH] = (float)(0.5 * sin(2 * M_PI * 440 * t));
        pcm[i * CH + 1] = (float)(0.3 * sin(2 * M_PI * 660 * t));
    }
}

static void test_roundtrip(void)
{
    const char *mp4 = tmp("rt.mp4");
    EvsVideoWriter *w = NULL;
    EvsImage *frames[NF] = {0};
    double ph[3];
    for (int c = 0; c < 3; c++)
        ph[c] = (rng() % 1000) / 1000.0 * 2 * M_PI;
    EvsWriterOpts o = {.width = W,
                       .height = H,
                       .fps_num = FPS,
                       .fps_den = 1,
                       .crf = 18,
                       .audio_rate = RATE,
                       .audio_channels = CH};
    EVS_CHECK(evs_video_writer_new(&w, mp4, &o) == 0);
    EVS_CHECK(access(mp4, F_OK) != 0); /* nothing under the final name yet */
    int64_t na = (int64_t)NF * RATE / FPS;
    float *pcm = malloc(sizeof(float) * (size_t)(na * CH));
    tone(pcm, na);
    /* Audio in uneven pieces between frames, as a synthesiser would. */
    int64_t given = 0;
    for (int i = 0; i < NF; i++) {
        EVS_CHECK(evs_image_alloc(&frames[i], W, H, EVS_PIX_RGB24) == 0);
        draw_frame(frames[i], i, ph);
        EVS_CHECK(evs_video_writer_add_frame(w, frames[i]) == 0);
        int64_t piece = i == NF - 1 ? na - given : 1500 + (rng() % 500);
        if (given + piece > na)
            piece = na - given;
        EVS_CHECK(evs_video_writer_add_audio(w, pcm + given * CH, piece) == 0);
        given += piece;
    }
    EVS_CHECK(evs_video_writer_finish(&w) == 0);
    EVS_CHECK(w == NULL);
    EVS_CHECK(access(mp4, F_OK) == 0);

    EvsMediaInfo m;
    EVS_CHECK(evs_media_probe(&m, mp4) == 0);
    EVS_CHECK(strstr(m.container, "mp4") != NULL);
    EVS_CHECK(m.nframes == NF);
    EVS_CHECK_NEAR(m.fps, FPS, 1e-9);
    EVS_CHECK(!m.vfr);
    EVS_CHECK(m.width == W && m.height == H);
    EVS_CHECK(!strcmp(m.vcodec, "h264") && !strcmp(m.pix_fmt, "yuv420p"));
    EVS_CHECK(m.has_audio && m.audio_rate == RATE && m.audio_channels == CH);
    EVS_CHECK(!strcmp(m.acodec, "aac"));

    EvsVideoReader *r = NULL;
    EVS_CHECK(evs_video_open(&r, mp4, 0) == 0);
    EvsImage *f;
    double pts, worst = 99, sum = 0;
    int n = 0, rc = -1;
    while (r && (rc = evs_video_read(r, &f, &pts, EVS_PIX_RGB24)) > 0) {
        if (n < NF) {
            double p = psnr_u8(frames[n], f);
            worst = p < worst ? p : worst;
            sum += p;
        }
        /* pts exactly n/fps: the MP4 time base 1/12800 represents it. */
        EVS_CHECK_MSG(fabs(pts * FPS - n) < 1e-9, "frame %d pts %.9f", n, pts);
        n++;
    }
    EVS_CHECK(rc == 0);
    EVS_CHECK(n == NF);
    fprintf(stderr, "round trip CRF 18 %dx%d: PSNR mean %.2f dB, worst %.2f dB\n", W, H, sum / NF,
            worst);
    /* Measured 42.2 dB mean, 41.6 dB worst (libx264, preset fast, CRF 18). */
    EVS_CHECK_MSG(worst > 38.0, "worst PSNR %.2f dB", worst);
    evs_video_free(&r);

    float *back = NULL;
    int64_t nb = 0;
    EVS_CHECK(evs_audio_load(&back, &nb, mp4, RATE, CH) == 0);
    double vdur = (double)NF / FPS, adur = (double)nb / RATE;
    fprintf(stderr, "audio %.4f s, video %.4f s\n", adur, vdur);
    EVS_CHECK_NEAR(adur, vdur, 1.0 / FPS);
    /* Sync: the decoded tone lines up with the original sample for sample
     * (AAC's encoder delay is undone by the MP4 edit list). */
    double se = 0, ss = 0;
    for (int64_t i = RATE / 10; i < na - RATE / 10 && i < nb; i++)
        for (int c = 0; c < CH; c++) {
            double d = back[i * CH + c] - pcm[i * CH + c];
            se += d * d;
            ss += (double)pcm[i * CH + c] * pcm[i * CH + c];
        }
    double snr = 10 * log10(ss / (se > 0 ? se : 1e-30));
    fprintf(stderr, "audio SNR %.2f dB\n", snr);
    /* Measured 36.2 dB (AAC 128 kb/s); a shift of even 1024 samples drops it below 0 dB. */
    EVS_CHECK_MSG(snr > 20, "audio SNR %.2f dB", snr);
    free(back);

    /* Mono 16 kHz conversion keeps the duration. */
    EVS_CHECK(evs_audio_load(&back, &nb, mp4, 16000, 1) == 0);
    EVS_CHECK_NEAR((double)nb / 16000, vdur, 1.0 / FPS);
    free(back);

    /* Gray float frames are in [0,1] and match swscale's gray within a level. */
    EVS_CHECK(evs_video_open(&r, mp4, 0) == 0);
    EvsImage *g = NULL;
    if (r && evs_video_read(r, &g, &pts, EVS_PIX_GRAYF) > 0) {
        float lo = 1, hi = 0;
        for (int y = 0; y < g->height; y++)
            for (int x = 0; x < g->width; x++) {
                float v = EVS_IMG_F(g, x, y, 0);
                lo = v < lo ? v : lo;
                hi = v > hi ? v : hi;
            }
        EVS_CHECK(g->fmt == EVS_PIX_GRAYF && g->channels == 1 && lo >= 0 && hi <= 1 && hi > lo);
    } else {
        EVS_CHECK(!"gray read");
    }
    evs_video_free(&r);
    EVS_CHECK(r == NULL);

    /* The MP4 cut at 60 %: moov is first (faststart), so the index promises
     * packets the file no longer has. */
    {
        char *data = NULL;
        size_t size = 0;
        EVS_CHECK(evs_file_load(&data, &size, mp4, "test") == 0);
        FILE *cut = fopen(tmp("cut.mp4"), "wb");
        fwrite(data, 1, size * 6 / 10, cut);
        fclose(cut);
        free(data);
        EVS_CHECK(evs_media_probe(&m, tmp("cut.mp4")) == EVS_ERR_TRUNCATED);
        rc = evs_video_open(&r, tmp("cut.mp4"), 0);
        int nread = 0;
        while (rc >= 0 && (rc = evs_video_read(r, &f, &pts, EVS_PIX_RGB24)) > 0)
            nread++;
        EVS_CHECK_MSG(rc == EVS_ERR_TRUNCATED, "rc %d after %d frames", rc, nread);
        evs_video_free(&r);
        EVS_CHECK(evs_audio_load(&back, &nb, tmp("cut.mp4"), 0, 0) == EVS_ERR_TRUNCATED);
    }

    /* A video-only file: audio requested is a clear NOTFOUND. */
    const char *vonly = tmp("vonly.mp4");
    EvsWriterOpts ov = o;
    ov.audio_rate = 0;
    EVS_CHECK(evs_video_writer_new(&w, vonly, &ov) == 0);
    for (int i = 0; i < 5; i++)
        EVS_CHECK(evs_video_writer_add_frame(w, frames[i]) == 0);
    EVS_CHECK(evs_video_writer_add_audio(w, pcm, 10) < 0);
    EVS_CHECK(evs_video_writer_finish(&w) == 0);
    evs_error_clear();
    EVS_CHECK(evs_audio_load(&back, &nb, vonly, RATE, 1) == EVS_ERR_NOTFOUND);
    EVS_CHECK(back == NULL && evs_error_message() && strstr(evs_error_message(), "no audio"));
    EVS_CHECK(evs_media_probe(&m, vonly) == 0 && !m.has_audio && m.nframes == 5);

    /* A writer freed before finish leaves nothing behind. */
    const char *gone = tmp("abandoned.mp4");
    EVS_CHECK(evs_video_writer_new(&w, gone, &ov) == 0);
    EVS_CHECK(evs_video_writer_add_frame(w, frames[0]) == 0);
    evs_video_writer_free(&w);
    EVS_CHECK(access(gone, F_OK) != 0);

    /* Odd sizes and wrong frame sizes are refused. */
    EvsWriterOpts odd = ov;
    odd.width = 321;
    EVS_CHECK(evs_video_writer_new(&w, tmp("odd.mp4"), &odd) == EVS_ERR_INVAL && !w);
    EVS_CHECK(evs_video_writer_new(&w, tmp("small.mp4"), &ov) == 0);
    EvsImage *small = NULL;
    EVS_CHECK(evs_image_alloc(&small, 16, 16, EVS_PIX_RGB24) == 0);
    EVS_CHECK(evs_video_writer_add_frame(w, small) == EVS_ERR_INVAL);
    EVS_CHECK(evs_video_writer_finish(&w) < 0); /* no frames */
    EVS_CHECK(access(tmp("small.mp4"), F_OK) != 0);
    evs_image_free(&small);

    free(pcm);
    for (int i = 0; i < NF; i++)
        evs_image_free(&frames[i]);
}

static void test_sequence(void)
{
    EvsImage *img[6] = {0};
    char name[64];
    mkdir(tmp("seq"), 0777);
    for (int i = 0; i < 6; i++) {
        EVS_CHECK(evs_image_alloc(&img[i], 40, 30, EVS_PIX_RGB24) == 0);
        for (int y = 0; y < 30; y++)
            for (int x = 0; x < 120; x++)
                EVS_IMG_ROW(img[i], y)[x] = (uint8_t)rng();
        /* 2..12 step 2: a folder's natural order must put 10 after 8. */
        snprintf(name, sizeof(name), "seq/f%d.png", 2 * (i + 1));
        EVS_CHECK(evs_image_write(tmp(name), img[i]) == 0);
    }
    const char *pat[2] = {tmp("seq"), NULL};
    char pattern[512];
    /* A zero-padded pattern over a second, consecutively numbered copy. */
    mkdir(tmp("seq2"), 0777);
    for (int i = 0; i < 6; i++) {
        snprintf(name, sizeof(name), "seq2/img%03d.png", i + 1);
        EVS_CHECK(evs_image_write(tmp(name), img[i]) == 0);
    }
    snprintf(pattern, sizeof(pattern), "%s", tmp("seq2/img%03d.png"));
    pat[1] = pattern;
    for (int k = 0; k < 2; k++) {
        EvsVideoReader *r = NULL;
        EVS_CHECK(evs_video_open(&r, pat[k], 10) == 0);
        if (!r)
            continue;
        const EvsMediaInfo *m = evs_video_info(r);
        EVS_CHECK(m->nframes == 6 && m->width == 40 && m->height == 30 && m->fps == 10);
        EvsImage *f;
        double pts;
        int n = 0, rc;
        while ((rc = evs_video_read(r, &f, &pts, EVS_PIX_RGB24)) > 0) {
            EVS_CHECK(n < 6 && psnr_u8(img[n], f) == 99); /* PNG is lossless */
            EVS_CHECK_NEAR(pts, n / 10.0, 1e-12);
            n++;
        }
        EVS_CHECK(rc == 0 && n == 6);
        evs_video_free(&r);
    }
    EvsMediaInfo mi;
    EVS_CHECK(evs_media_probe(&mi, pattern) == 0 && mi.nframes == 6);
    float *nopcm = NULL;
    int64_t nn = 0;
    EVS_CHECK(evs_audio_load(&nopcm, &nn, pattern, 0, 0) == EVS_ERR_NOTFOUND && !nopcm);
    EVS_CHECK(evs_audio_load(&nopcm, &nn, tmp("seq"), 0, 0) == EVS_ERR_NOTFOUND && !nopcm);

    /* Still image read with conversion to gray float. */
    EvsImage *g = NULL, *ref = NULL;
    EVS_CHECK(evs_image_load(&g, tmp("seq/f2.png"), EVS_PIX_GRAYF) == 0);
    EVS_CHECK(evs_image_convert_new(&ref, img[0], EVS_PIX_GRAYF) == 0);
    if (g && ref) {
        double md = 0;
        for (int y = 0; y < 30; y++)
            for (int x = 0; x < 40; x++)
                md = fmax(md, fabs(EVS_IMG_F(g, x, y, 0) - EVS_IMG_F(ref, x, y, 0)));
        EVS_CHECK(md < 1e-6);
    }
    evs_image_free(&g);
    evs_image_free(&ref);
    /* Gray PNG write/read round trip. */
    EvsImage *g8 = NULL, *g8b = NULL;
    EVS_CHECK(evs_image_convert_new(&g8, img[1], EVS_PIX_GRAY8) == 0);
    EVS_CHECK(evs_image_write(tmp("g.png"), g8) == 0);
    EVS_CHECK(evs_image_load(&g8b, tmp("g.png"), EVS_PIX_GRAY8) == 0);
    EVS_CHECK(g8b && g8b->channels == 1 && psnr_u8(g8, g8b) == 99);
    evs_image_free(&g8);
    evs_image_free(&g8b);
    /* Bad inputs. */
    EVS_CHECK(evs_image_load(&g, tmp("nope.png"), EVS_PIX_RGB24) < 0 && !g);
    EVS_CHECK(evs_image_write("/nonexistent-dir/x.png", img[0]) < 0);
    EVS_CHECK(evs_video_open(&(EvsVideoReader *){NULL}, tmp("seq2/none%04d.png"), 0) ==
              EVS_ERR_NOTFOUND);
    for (int i = 0; i < 6; i++)
        evs_image_free(&img[i]);
}

static void test_wav(void)
{
    enum { N = 8000 };
    float *pcm = malloc(sizeof(float) * N * 2);
    for (int i = 0; i < N * 2; i++)
        pcm[i] = (float)((int)(rng() % 60000) - 30000) / 32767.0f;
    EVS_CHECK(evs_audio_write_wav(tmp("a.wav"), pcm, N, 8000, 2) == 0);
    float *back = NULL;
    int64_t nb = 0;
    EVS_CHECK(evs_audio_load(&back, &nb, tmp("a.wav"), 8000, 2) == 0);
    EVS_CHECK(nb == N);
    double md = 0;
    for (int i = 0; back && i < N * 2 && nb == N; i++)
        md = fmax(md, fabs(back[i] - pcm[i]));
    EVS_CHECK_MSG(md <= 1.0 / 32767, "max diff %g", md);
    free(back);
    EVS_CHECK(evs_audio_write_wav("/nonexistent-dir/a.wav", pcm, N, 8000, 2) < 0);
    free(pcm);
}

/* A tone resampled in memory keeps its length and its phase. */
static void test_resample(void)
{
    enum { N = 44100 };
    float *pcm = malloc(sizeof(float) * N), *out = NULL;
    for (int i = 0; i < N; i++)
        pcm[i] = 0.5f * (float)sin(2 * M_PI * 1000.0 * i / 44100.0);
    int64_t n = 0;
    EVS_CHECK(evs_audio_resample_new(&out, &n, pcm, N, 44100, 16000) == 0);
    EVS_CHECK_MSG(llabs(n - 16000) <= 2, "%lld samples", (long long)n);
    double e = 0, p = 0;
    for (int i = 1000; out && i < 15000 && i < n; i++) {
        double want = 0.5 * sin(2 * M_PI * 1000.0 * i / 16000.0);
        e += (out[i] - want) * (out[i] - want), p += want * want;
    }
    EVS_CHECK_MSG(e < 1e-4 * p, "error power %g of %g", e, p);
    free(out);
    EVS_CHECK(evs_audio_resample_new(&out, &n, pcm, N, 0, 16000) == EVS_ERR_RANGE && !out);
    EVS_CHECK(evs_audio_resample_new(&out, &n, NULL, 10, 44100, 16000) == EVS_ERR_RANGE);
    free(pcm);
}

static void test_grid(void)
{
    const char *clip = evs_test_src("tests/data/grid_s1/video/bbaf2n.mpg");
    EvsMediaInfo m;
    EVS_CHECK(evs_media_probe(&m, clip) == 0);
    EVS_CHECK(m.nframes == 75 && m.fps == 25 && m.width == 360 && m.height == 288);
    EVS_CHECK(m.audio_rate == 44100 && m.audio_channels == 2 && !m.vfr);
    EVS_CHECK(!strcmp(m.container, "mpeg"));
    EvsVideoReader *r = NULL;
    EVS_CHECK(evs_video_open(&r, clip, 0) == 0);
    EvsImage *f;
    double pts;
    int n = 0, rc = -1;
    while (r && (rc = evs_video_read(r, &f, &pts, EVS_PIX_RGBF)) > 0) {
        EVS_CHECK_MSG(fabs(pts - n * 0.04) < 1e-9, "frame %d pts %.9f", n, pts);
        EVS_CHECK(f->fmt == EVS_PIX_RGBF && f->width == 360);
        n++;
    }
    EVS_CHECK(rc == 0 && n == 75);
    evs_video_free(&r);

    float *pcm = NULL;
    int64_t nb = 0;
    EVS_CHECK(evs_audio_load(&pcm, &nb, clip, 16000, 1) == 0);
    fprintf(stderr, "bbaf2n audio at 16 kHz mono: %lld samples, %.4f s\n", (long long)nb,
            nb / 16000.0);
    EVS_CHECK_NEAR(nb / 16000.0, 3.0, 0.04);
    double e = 0;
    for (int64_t i = 0; i < nb; i++)
        e += pcm[i] * pcm[i];
    EVS_CHECK(nb > 0 && e / nb > 1e-6); /* speech, not silence */
    free(pcm);

    /* The clip cut at half its size is an error, wherever it is noticed. */
    char *data = NULL;
    size_t size = 0;
    EVS_CHECK(evs_file_load(&data, &size, clip, "test") == 0);
    FILE *out = fopen(tmp("half.mpg"), "wb");
    fwrite(data, 1, size / 2, out);
    fclose(out);
    free(data);
    rc = evs_video_open(&r, tmp("half.mpg"), 0);
    while (rc >= 0 && (rc = evs_video_read(r, &f, &pts, EVS_PIX_RGB24)) > 0)
        ;
    EVS_CHECK(rc == EVS_ERR_TRUNCATED);
    evs_video_free(&r);
    EVS_CHECK(evs_media_probe(&m, tmp("half.mpg")) == EVS_ERR_TRUNCATED);
    EVS_CHECK(evs_audio_load(&pcm, &nb, tmp("half.mpg"), 16000, 1) == EVS_ERR_TRUNCATED);

    /* Random bytes, empty and missing files. */
    out = fopen(tmp("rand.bin"), "wb");
    for (int i = 0; i < 50000; i++)
        fputc((int)(rng() & 255), out);
    fclose(out);
    fclose(fopen(tmp("empty.mpg"), "wb"));
    const char *bad[3] = {tmp("rand.bin"), tmp("empty.mpg"), tmp("missing.mpg")};
    for (int i = 0; i < 3; i++) {
        evs_error_clear();
        EVS_CHECK(evs_video_open(&r, bad[i], 0) < 0 && !r);
        EVS_CHECK(evs_error_message() && strstr(evs_error_message(), bad[i]));
        EVS_CHECK(evs_media_probe(&m, bad[i]) < 0);
        EVS_CHECK(evs_audio_load(&pcm, &nb, bad[i], 0, 0) < 0 && !pcm);
    }
}

/* Frame i of the VFR file is shown at T(i) ms: 40 ms steps with every third
 * gap doubled (0, 40, 80, 160, 200, 240, 320, ...). */
static int64_t vfr_ms(int64_t i)
{
    return i < 0 ? 40 * i : 40 * i + 40 * (i / 3);
}

/* Remux the bundled H.264 sample (which has B-frames) onto the T(i)
 * timeline: a variable-frame-rate file for probe and read. */
static void test_vfr(void)
{
    const char *src = evs_test_src("tests/data/media/video_only.mp4");
    const char *dst = tmp("vfr.mp4");
    AVFormatContext *in = NULL, *out = NULL;
    AVPacket *pkt = av_packet_alloc();
    int64_t k = 0;
    EVS_CHECK(avformat_open_input(&in, src, NULL, NULL) == 0);
    EVS_CHECK(in && avformat_find_stream_info(in, NULL) >= 0);
    EVS_CHECK(avformat_alloc_output_context2(&out, NULL, "mp4", dst) >= 0);
    if (!in || !out)
        goto end;
    AVStream *is = in->streams[0], *os = avformat_new_stream(out, NULL);
    avcodec_parameters_copy(os->codecpar, is->codecpar);
    os->codecpar->codec_tag = 0;
    os->time_base = (AVRational){1, 1000};
    EVS_CHECK(avio_open(&out->pb, dst, AVIO_FLAG_WRITE) >= 0);
    EVS_CHECK(avformat_write_header(out, NULL) >= 0);
    /* The muxer may pick its own time base in write_header. */
    AVRational ms = {1, 1000};
    int64_t step = av_rescale_q(1, av_inv_q(is->avg_frame_rate), is->time_base);
    while (av_read_frame(in, pkt) >= 0) {
        int64_t pi = pkt->pts / step,
                di = pkt->dts >= 0 ? pkt->dts / step : -((-pkt->dts + step - 1) / step);
        pkt->pts = av_rescale_q(vfr_ms(pi), ms, os->time_base);
        pkt->dts = av_rescale_q(vfr_ms(di), ms, os->time_base);
        pkt->duration = av_rescale_q(40, ms, os->time_base);
        pkt->stream_index = 0;
        pkt->pos = -1;
        k++;
        EVS_CHECK(av_write_frame(out, pkt) >= 0);
        av_packet_unref(pkt);
    }
    av_write_trailer(out);
    avio_closep(&out->pb);
    EvsMediaInfo m;
    EVS_CHECK(evs_media_probe(&m, dst) == 0);
    EVS_CHECK(m.vfr == 1 && m.nframes == k);
    EvsVideoReader *r = NULL;
    EVS_CHECK(evs_video_open(&r, dst, 0) == 0);
    EvsImage *f;
    double pts;
    int n = 0;
    while (r && evs_video_read(r, &f, &pts, EVS_PIX_GRAY8) > 0) {
        EVS_CHECK_MSG(fabs(pts - vfr_ms(n) / 1000.0) < 1e-9, "frame %d pts %.6f want %.3f", n, pts,
                      vfr_ms(n) / 1000.0);
        n++;
    }
    EVS_CHECK(n == k);
    evs_video_free(&r);
    /* The constant-rate source is not flagged. */
    EVS_CHECK(evs_media_probe(&m, src) == 0 && m.vfr == 0 && m.nframes == 25);
end:
    av_packet_free(&pkt);
    avformat_close_input(&in);
    avformat_free_context(out);
}

/* Files 0 and 1 (whole frames, and the shortcut with the right rectangle)
 * are the same bytes; file 2 (a rectangle too small) is not. Frees them. */
static void same_then_differs(char *bytes[3], const size_t size[3])
{
    EVS_CHECK(bytes[0] && bytes[1] && size[0] == size[1] && !memcmp(bytes[0], bytes[1], size[0]));
    EVS_CHECK(bytes[2] && (size[0] != size[2] || memcmp(bytes[0], bytes[2], size[0])));
    for (int k = 0; k < 3; k++)
        free(bytes[k]);
}

/* A frame that changes only inside a rectangle: declaring the rectangle
 * (evs_video_writer_add_frame_changed, odd corners included) gives the
 * same file as whole frames; declaring too small a one does not. */
static void test_changed_rect(void)
{
    enum { RW = 64, RH = 48, RN = 12 };
    const int rx = 13, ry = 9, rw = 27, rh = 21; /* odd, to test the 2x2 widening */
    EvsImage *f = NULL;
    EVS_CHECK(evs_image_alloc(&f, RW, RH, EVS_PIX_RGB24) == 0);
    if (!f)
        return;
    char *bytes[3] = {0};
    size_t size[3] = {0};
    for (int mode = 0; mode < 3; mode++) {
        char name[32];
        snprintf(name, sizeof(name), "rect%d.mp4", mode);
        EvsWriterOpts o = {.width = RW, .height = RH, .fps_num = 25, .fps_den = 1, .crf = 18};
        EvsVideoWriter *w = NULL;
        EVS_CHECK(evs_video_writer_new(&w, tmp(name), &o) == 0);
        rng_state = 0x2545F4914F6CDD1Dull;
        for (int y = 0; y < RH; y++)
            for (int x = 0; x < 3 * RW; x++)
                EVS_IMG_ROW(f, y)[x] = (uint8_t)(rng() & 255);
        for (int i = 0; w && i < RN; i++) {
            for (int y = ry; i > 0 && y < ry + rh; y++)
                for (int x = 3 * rx; x < 3 * (rx + rw); x++)
                    EVS_IMG_ROW(f, y)[x] = (uint8_t)(rng() & 255);
            int rc = mode == 0 || i == 0 ? evs_video_writer_add_frame(w, f)
                     : mode == 1         ? evs_video_writer_add_frame_changed(w, f, rx, ry, rw, rh)
                                 : evs_video_writer_add_frame_changed(w, f, rx + 2, ry, rw - 2, rh);
            EVS_CHECK(rc == 0);
        }
        EVS_CHECK(evs_video_writer_finish(&w) == 0);
        EVS_CHECK(evs_file_load(&bytes[mode], &size[mode], tmp(name), "test") == 0);
    }
    same_then_differs(bytes, size);
    evs_image_free(&f);
}

/* Frames over keyed pictures (evs_video_writer_add_frame_over): three
 * random backgrounds taken in turn, each frame one of them with a new
 * rectangle (odd corners) drawn in, give the same file as whole frames;
 * declaring too small a rectangle does not. */
static void test_frame_over(void)
{
    enum { RW = 64, RH = 48, RN = 15, NB = 3 };
    const int rx = 13, ry = 9, rw = 27, rh = 21;
    EvsImage *bg[NB] = {NULL}, *f = NULL;
    int ok = evs_image_alloc(&f, RW, RH, EVS_PIX_RGB24) == 0;
    rng_state = 0x9E3779B97F4A7C15ull;
    for (int b = 0; b < NB; b++) {
        ok = ok && evs_image_alloc(&bg[b], RW, RH, EVS_PIX_RGB24) == 0;
        for (int y = 0; ok && y < RH; y++)
            for (int x = 0; x < 3 * RW; x++)
                EVS_IMG_ROW(bg[b], y)[x] = (uint8_t)(rng() & 255);
    }
    EVS_CHECK(ok);
    char *bytes[3] = {0};
    size_t size[3] = {0};
    for (int mode = 0; ok && mode < 3; mode++) {
        char name[32];
        snprintf(name, sizeof(name), "over%d.mp4", mode);
        EvsWriterOpts o = {.width = RW, .height = RH, .fps_num = 25, .fps_den = 1, .crf = 18};
        EvsVideoWriter *w = NULL;
        EVS_CHECK(evs_video_writer_new(&w, tmp(name), &o) == 0);
        rng_state = 0x2545F4914F6CDD1Dull;
        for (int i = 0; w && i < RN; i++) {
            int b = i % NB;
            for (int y = 0; y < RH; y++)
                memcpy(EVS_IMG_ROW(f, y), EVS_IMG_ROW(bg[b], y), 3 * RW);
            for (int y = ry; y < ry + rh; y++)
                for (int x = 3 * rx; x < 3 * (rx + rw); x++)
                    EVS_IMG_ROW(f, y)[x] = (uint8_t)(rng() & 255);
            int rc = mode == 0 ? evs_video_writer_add_frame(w, f)
                     : mode == 1
                         ? evs_video_writer_add_frame_over(w, f, 10 + b, rx, ry, rw, rh)
                         : evs_video_writer_add_frame_over(w, f, 10 + b, rx, ry, rw - 2, rh);
            EVS_CHECK(rc == 0);
        }
        EVS_CHECK(evs_video_writer_finish(&w) == 0);
        EVS_CHECK(evs_file_load(&bytes[mode], &size[mode], tmp(name), "test") == 0);
    }
    same_then_differs(bytes, size);
    for (int b = 0; b < NB; b++)
        evs_image_free(&bg[b]);
    evs_image_free(&f);
}

int main(void)
{
    snprintf(tmpdir, sizeof(tmpdir), "/tmp/evs_test_media_XXXXXX");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    evs_log_set_level(EVS_LOG_QUIET);
    test_roundtrip();
    test_sequence();
    test_wav();
    test_resample();
    test_grid();
    test_vfr();
    test_changed_rect();
    test_frame_over();
    nftw(tmpdir, rm_one, 16, FTW_DEPTH | FTW_PHYS);
    return EVS_CHECK_DONE();
}
