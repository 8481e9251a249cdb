/* evs media: video/audio/image I/O through FFmpeg (libav*) and OpenImageIO.
 *
 *   EvsVideoReader *r = NULL; EvsImage *f = NULL; double pts;
 *   if ((rc = evs_video_open(&r, "clip.mpg", 0)) < 0) goto end;
 *   while ((rc = evs_video_read(r, &f, &pts, EVS_PIX_RGB24)) > 0) { ... }
 *   // f is reused between calls and freed by evs_video_free
 *   end: evs_video_free(&r);
 *
 *   EvsVideoWriter *w = NULL;
 *   EvsWriterOpts o = {.width = 360, .height = 288, .fps_num = 25, .fps_den = 1,
 *                      .crf = 18, .audio_rate = 44100, .audio_channels = 1};
 *   evs_video_writer_new(&w, "out.mp4", &o);        // writes to a temporary
 *   evs_video_writer_add_frame(w, img); evs_video_writer_add_audio(w, pcm, n);
 *   evs_video_writer_finish(&w);                     // renames into place
 */
#ifndef EVS_MEDIA_H
#define EVS_MEDIA_H

#include "evs_core.h"

typedef struct EvsMediaInfo {
    char container[64]; /* e.g. "mpeg", "mov,mp4,m4a,3gp,3g2,mj2", "image2" */
    double duration;    /* seconds, 0 if unknown */
    int nstreams;
    int has_video;
    char vcodec[32];
    int width, height; /* as displayed: after the rotation below */
    int rotation;      /* degrees clockwise the stored frames are turned for display
                          (0, 90, 180, 270: a phone's display matrix); readers apply it */
    char pix_fmt[32];
    double fps;      /* average frame rate */
    int vfr;         /* 1 when timestamps show a variable frame rate */
    int64_t nframes; /* exact count (decoded if the container doesn't say) */
    int has_audio;
    char acodec[32];
    int audio_rate, audio_channels;
} EvsMediaInfo;

/** Describe a video/audio file or image sequence. Counts video frames
 *  exactly by a packet scan and flags variable frame rate from the packet
 *  times. MPEG program streams are also walked unit by unit, so a file cut
 *  inside a pack is EVS_ERR_TRUNCATED (a cut exactly on a pack boundary is
 *  indistinguishable from a shorter file: MPEG-PS carries no total size).
 *  @param path file, folder of images, or printf pattern ("f%04d.png")
 *  @param info filled on success (zeroed first)
 *  @return 0, or a negative code with "media: <path>: <what>" recorded */
int evs_media_probe(EvsMediaInfo *info, const char *path);
/** A frame rate as the fraction a writer stores: the nearest with small
 *  terms, so 30000/1001 comes back from its double (29.970029...), 2997/100
 *  from 29.97 and 25/2 from 12.5 (frame n is then at exactly n / fps).
 *  @return 0, or EVS_ERR_RANGE for a rate outside (0, 1000] */
int evs_fps_rational(double fps, int *num, int *den);

typedef struct EvsVideoReader EvsVideoReader;
/** Open a video file, a folder of images (natural name order: f2 before
 *  f10), or a printf pattern such as "frame%04d.png" (numbered
 *  consecutively from the first that exists); sequences are read through
 *  OpenImageIO at @p seq_fps.
 *  @param out receives the reader, NULL on failure
 *  @param seq_fps frame rate of an image sequence; 0 means 25
 *  @return 0 or a negative code (missing/empty/unreadable/truncated file,
 *          no video stream: EVS_ERR_NOTFOUND) with the message recorded */
int evs_video_open(EvsVideoReader **out, const char *path, double seq_fps);
/** Container and stream parameters as read at open (nframes is 0 when the
 *  container does not store it; evs_media_probe counts it).
 *  @return info owned by the reader */
const EvsMediaInfo *evs_video_info(const EvsVideoReader *self);
/** Decode the next frame converted to @p fmt (via libswscale, BT.601;
 *  float formats are the 8-bit values / 255). *frame is owned by the
 *  reader and valid until the next call.
 *  @param pts presentation time in seconds from the stream's time base,
 *         relative to the video stream's start (first frame of a GRID clip
 *         is 0, frame n is n/25 exactly); sequences give n / seq_fps
 *  @return 1 for a frame, 0 at end of stream, negative on error: decoder
 *          errors are not concealed (EVS_ERR_FORMAT), and a stream ending
 *          more than 1.5 frames before its stated duration is
 *          EVS_ERR_TRUNCATED, never a silent EOF */
int evs_video_read(EvsVideoReader *self, EvsImage **frame, double *pts, EvsPixFmt fmt);
/** Close the reader and free its frame; sets *self to NULL; safe on NULL. */
void evs_video_free(EvsVideoReader **self);

/** Decode the audio track resampled (libswresample) to @p rate Hz and
 *  @p channels, interleaved float in [-1,1]. When the file has video,
 *  sample 0 is the time of the first video frame (silence is prepended or
 *  leading audio dropped), so sample k lies at k / rate on the frame clock.
 *  @param rate output rate, 0 for the source's (see evs_media_probe)
 *  @param channels output channels (down/up-mixed), 0 for the source's
 *  @param pcm receives malloc'ed samples (free()), NULL on failure
 *  @param nsamples receives samples per channel
 *  @return 0; EVS_ERR_NOTFOUND "no audio stream"; EVS_ERR_TRUNCATED when
 *          the audio stops > 50 ms before its stated duration; other
 *          negative codes for unreadable or corrupt input */
int evs_audio_load(float **pcm, int64_t *nsamples, const char *path, int rate, int channels);
/** The first @p max_seconds (plus one) of the audio, as evs_audio_load
 *  (0: all of it); *cut (or NULL) is set to 1 when the file goes on. */
int evs_audio_load_span(float **pcm, int64_t *nsamples, int *cut, const char *path, int rate,
                        int channels, double max_seconds);
/** Mono samples at @p rate resampled to @p to_rate (libswresample).
 *  @param out receives malloc'ed samples (free()), NULL on failure
 *  @return 0 or a negative code */
int evs_audio_resample_new(float **out, int64_t *nout, const float *pcm, int64_t n, int rate,
                           int to_rate);
/** Write 16-bit PCM WAV atomically (samples clipped to [-1,1]).
 *  @param pcm interleaved, @p nsamples per channel
 *  @return 0 or a negative code (nothing left under @p path on failure) */
int evs_audio_write_wav(const char *path, const float *pcm, int64_t nsamples, int rate,
                        int channels);

/* x264 quality when none is asked for (1..51, lower is better; 0 would be
 * lossless, which few players decode). */
#define EVS_CRF_DEFAULT 18

typedef struct EvsWriterOpts {
    int width, height;
    int fps_num, fps_den;
    int crf;        /* x264 CRF 1..51 (lower is better); <= 0 means EVS_CRF_DEFAULT */
    int audio_rate; /* 0: no audio track; else AAC at this rate (<= 96000) */
    int audio_channels;
} EvsWriterOpts;

typedef struct EvsVideoWriter EvsVideoWriter;
/** H.264 (libx264, yuv420p BT.601, preset fast) in MP4 (or the container
 *  @p path's extension names, if it takes H.264) with optional AAC audio,
 *  written to a temporary beside @p path.
 *  @param opts width and height must be even (yuv420p)
 *  @return 0 or a negative code (e.g. unwritable directory) */
int evs_video_writer_new(EvsVideoWriter **out, const char *path, const EvsWriterOpts *opts);
/** Append one frame of the configured size, any EvsPixFmt (gray is
 *  replicated, floats are rounded to 8 bits). Frame n is shown at n/fps.
 *  @return 0 or a negative code */
int evs_video_writer_add_frame(EvsVideoWriter *self, const EvsImage *frame);
/** evs_video_writer_add_frame for a frame that differs from the previous
 *  one only inside the rectangle (x, y, w, h) (w < 0: anywhere), so that
 *  only that part is converted to YUV. Same output as add_frame. */
int evs_video_writer_add_frame_changed(EvsVideoWriter *self, const EvsImage *frame, int x, int y,
                                       int w, int h);
/** evs_video_writer_add_frame for a frame that equals picture @p key (>= 0;
 *  the caller promises that one key always means one picture) outside the
 *  rectangle (x, y, w, h): the YUV of the first frame of each key is kept,
 *  and a later frame of that key has only the rectangle converted (a
 *  synthesised frame is a carrier frame with the mouth pasted in). Same
 *  output as add_frame. @return 0 or a negative code */
int evs_video_writer_add_frame_over(EvsVideoWriter *self, const EvsImage *frame, int key, int x,
                                    int y, int w, int h);
/** Append interleaved float audio (audio_channels per sample), in pieces of
 *  any size at any time before finish; sample k plays at k / audio_rate.
 *  Audio is encoded only up to the current video time, so the file comes
 *  out interleaved whatever the call order.
 *  @return 0 or a negative code (EVS_ERR_INVAL if opened without audio) */
int evs_video_writer_add_audio(EvsVideoWriter *self, const float *pcm, int64_t nsamples);
/** Flush encoders, pad with silence or trim the audio to the video's
 *  duration (warning when more than a frame is dropped), write the trailer
 *  and rename into place. Frees *self (NULL afterwards) in every case.
 *  @return 0, or a negative code with nothing left under the final name */
int evs_video_writer_finish(EvsVideoWriter **self);
/** Abandon: deletes the temporary. Safe on NULL. */
void evs_video_writer_free(EvsVideoWriter **self);

/** Read a still image (PNG, JPEG, ...) through OpenImageIO, converted to
 *  @p fmt (alpha dropped; gray <-> RGB by BT.601 luma / replication).
 *  @param out receives a new image (evs_image_free), NULL on failure
 *  @return 0 or a negative code */
int evs_image_load(EvsImage **out, const char *path, EvsPixFmt fmt);
/** Write an image atomically, format from the extension (e.g. ".png");
 *  float images are stored as 8-bit unless the format holds floats.
 *  @return 0 or a negative code (nothing left under @p path on failure) */
int evs_image_write(const char *path, const EvsImage *img);

/* ------------------------------------------------ capture (record)
 * Live or file input through libavdevice: a camera (v4l2), a microphone
 * (alsa, pulse) or any FFmpeg input (file, lavfi graph), decoded in the
 * order the input delivers it.
 *
 *   EvsCaptureOpts co = {.input = "/dev/video0", .format = "v4l2",
 *                        .audio_input = "default", .audio_format = "pulse"};
 *   EvsCapture *cap = NULL; EvsCaptureItem it;
 *   if ((rc = evs_capture_open(&cap, &co)) < 0) goto end;
 *   while ((rc = evs_capture_read(cap, &it)) > 0)
 *       if (it.frame) ... else ... it.pcm, it.nsamples ...
 *   end: evs_capture_free(&cap);
 */

typedef struct EvsCaptureOpts {
    const char *input;        /* device or URL; required */
    const char *format;       /* "v4l2", "lavfi", ...; NULL: probe */
    const char *audio_input;  /* separate audio device/URL; NULL: audio of @p input */
    const char *audio_format; /* "alsa", "pulse", ...; NULL: probe */
    int audio_rate;           /* delivered rate (0: 48000) */
    int audio_channels;       /* delivered channels (0: 1) */
    double max_seconds;       /* stop after this much input time (0: until the end) */
} EvsCaptureOpts;

typedef struct EvsCaptureItem {
    const EvsImage *frame; /* RGB24 video frame (borrowed until the next read), or NULL */
    const float *pcm;      /* else interleaved audio (borrowed), audio_channels per sample */
    int64_t nsamples;
    double pts; /* seconds since the first item of the capture */
} EvsCaptureItem;

typedef struct EvsCapture EvsCapture;
/** Open the input(s) (avdevice_register_all is called once).
 *  @return 0, or a negative code: "capture: <input>: no such device" for a
 *          missing one, "... device busy" for one in use, EVS_ERR_NOTFOUND
 *          ("... no video stream" / "... no audio stream"). */
int evs_capture_open(EvsCapture **out, const EvsCaptureOpts *opts);
/** Frame size, frame rate (nominal, 25 when unknown) and audio format.
 *  @return 0. */
int evs_capture_info(const EvsCapture *self, int *width, int *height, double *fps, int *audio_rate,
                     int *audio_channels);
/** Next decoded item. @return 1 with @p item filled, 0 at the end of input
 *  (or max_seconds), or a negative code. */
int evs_capture_read(EvsCapture *self, EvsCaptureItem *item);
/** Close; sets *self to NULL; safe on NULL. */
void evs_capture_free(EvsCapture **self);

/* ----------------------------------------------- still-frame packets */

/* Codecs of evs_frame_encoder_new (values stored in model files). */
#define EVS_FRAME_FFV1 1 /* lossless, planar RGB */
#define EVS_FRAME_H264 2 /* H.264 all-intra, 4:4:4 full-range YUV */
/* Default CRF of EVS_FRAME_H264 (docs/MODEL_FORMAT.md, "Real samples"). */
#define EVS_FRAME_H264_CRF 14

/** Encoder of RGB24 frames into packets that each decode on their own
 *  (every frame a keyframe), for random access without a container. */
typedef struct EvsFrameEncoder EvsFrameEncoder;
/** @param codec EVS_FRAME_FFV1 or EVS_FRAME_H264 @param quality H.264 CRF
 *  (<= 0: EVS_FRAME_H264_CRF; ignored by FFV1) @return 0 or a negative code */
int evs_frame_encoder_new(EvsFrameEncoder **out, int codec, int width, int height, int quality);
/** Codec set-up the decoder needs (may be empty). Owned by the encoder. */
const uint8_t *evs_frame_encoder_extradata(const EvsFrameEncoder *self, size_t *size);
/** Encode one RGB24 frame. @param data,size the packet, owned by the
 *  encoder and valid until the next call @return 0 or a negative code */
int evs_frame_encoder_encode(EvsFrameEncoder *self, const uint8_t **data, size_t *size,
                             const EvsImage *rgb);
void evs_frame_encoder_free(EvsFrameEncoder **self);

/** Decoder of evs_frame_encoder packets, in any order. Not thread-safe. */
typedef struct EvsFrameDecoder EvsFrameDecoder;
/** @return 0, or EVS_ERR_FORMAT for an unknown codec or bad size */
int evs_frame_decoder_new(EvsFrameDecoder **out, int codec, int width, int height,
                          const uint8_t *extradata, size_t extrasize);
/** Decode one packet into preallocated RGB24 @p rgb of the coded size.
 *  @return 0 or EVS_ERR_FORMAT (a corrupt packet) */
int evs_frame_decoder_decode(EvsFrameDecoder *self, EvsImage *rgb, const uint8_t *data,
                             size_t size);
void evs_frame_decoder_free(EvsFrameDecoder **self);

#endif
