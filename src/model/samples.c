/* Real samples: the model keeps every kept frame's registered canonical
 * crop (and a carrier run of whole frames) as one independently decodable
 * packet each, so a renderer can draw real pixels instead of the
 * eigenspace reconstruction, in any order. Decoded frames are kept in a
 * small direct-mapped cache: a synthesised path visits each real frame for
 * several output frames. */
#include "evs_media.h"
#include "evs_model.h"
#include "model_internal.h"

#include <stdlib.h>
#include <string.h>

/* Decoded samples kept per set (64 crops of 170 x 180: 5.9 MB); a carrier
 * of up to this many whole frames is kept whole, since output replays it */
#define SAMPLE_CACHE_SLOTS 128

struct EvsSampleWriter {
    EvsFrameEncoder *enc;
    EvsSampleSet *s;
    size_t cap;    /* data bytes: a size_t, so not EVS_ARRAY_GROW's int capacity */
    int capn;      /* entries of s->off */
    EvsImage *rgb; /* conversion of float input */
};

void evs__samples_clear(EvsSampleSet *s)
{
    evs_frame_decoder_free(&s->dec);
    free(s->extra);
    free(s->off);
    if (!s->data_borrowed)
        free(s->data);
    free(s->cache);
    free(s->cache_key);
    if (s->mu_init)
        pthread_mutex_destroy(&s->mu);
    memset(s, 0, sizeof(*s));
}

void evs_samples_free(EvsSampleSet **self)
{
    if (!self || !*self)
        return;
    evs__samples_clear(*self);
    free(*self);
    *self = NULL;
}

int evs__samples_init(EvsSampleSet *s)
{
    if (pthread_mutex_init(&s->mu, NULL))
        return evs_fail(EVS_ERR_NOMEM, "model", "samples: cannot create a lock");
    s->mu_init = 1;
    return 0;
}

int evs_samples_count(const EvsSampleSet *self)
{
    return self ? self->n : 0;
}

size_t evs_samples_bytes(const EvsSampleSet *self)
{
    return self ? self->size + self->nextra + 8 * ((size_t)self->n + 1) + 20 : 0;
}

int evs_samples_read(const EvsSampleSet *cself, EvsImage *out, int i)
{
    EvsSampleSet *s = (EvsSampleSet *)cself; /* the cache is not the set's value */
    if (!s || i < 0 || i >= s->n)
        return evs_fail(EVS_ERR_INVAL, "model", "samples: no sample %d of %d", i, s ? s->n : 0);
    if (!out || out->fmt != EVS_PIX_RGB24 || out->width != s->width || out->height != s->height)
        return evs_fail(EVS_ERR_INVAL, "model", "samples: need an RGB24 %dx%d image", s->width,
                        s->height);
    size_t row = (size_t)s->width * 3, frame = row * s->height;
    int nslots = s->n < SAMPLE_CACHE_SLOTS ? s->n : SAMPLE_CACHE_SLOTS;
    int rc = 0, slot = i % nslots;
    pthread_mutex_lock(&s->mu);
    if (!s->cache) {
        s->cache = malloc(frame * nslots);
        s->cache_key = malloc(sizeof(int) * nslots);
        if (!s->cache || !s->cache_key) {
            free(s->cache), free(s->cache_key);
            s->cache = NULL, s->cache_key = NULL;
            rc = evs_fail(EVS_ERR_NOMEM, "model", "out of memory");
            goto end;
        }
        for (int k = 0; k < nslots; k++)
            s->cache_key[k] = -1;
    }
    uint8_t *px = s->cache + frame * slot;
    if (s->cache_key[slot] != i) {
        if (!s->dec && (rc = evs_frame_decoder_new(&s->dec, s->codec, s->width, s->height, s->extra,
                                                   s->nextra)) < 0)
            goto end;
        EvsImage view = {.width = s->width,
                         .height = s->height,
                         .channels = 3,
                         .fmt = EVS_PIX_RGB24,
                         .stride = row,
                         .data = px};
        s->cache_key[slot] = -1;
        if ((rc = evs_frame_decoder_decode(s->dec, &view, s->data + s->off[i],
                                           (size_t)(s->off[i + 1] - s->off[i]))) < 0)
            goto end;
        s->cache_key[slot] = i;
    }
    for (int y = 0; y < s->height; y++)
        memcpy(EVS_IMG_ROW(out, y), px + row * y, row);
end:
    pthread_mutex_unlock(&s->mu);
    return rc;
}

void evs_sample_writer_free(EvsSampleWriter **self)
{
    if (!self || !*self)
        return;
    EvsSampleWriter *w = *self;
    evs_frame_encoder_free(&w->enc);
    evs_samples_free(&w->s);
    evs_image_free(&w->rgb);
    free(w);
    *self = NULL;
}

int evs_sample_writer_new(EvsSampleWriter **out, int codec, int width, int height, int quality)
{
    int rc;
    *out = NULL;
    EvsSampleWriter *w = calloc(1, sizeof(*w));
    if (!w || !(w->s = calloc(1, sizeof(EvsSampleSet)))) {
        free(w);
        return evs_fail(EVS_ERR_NOMEM, "model", "out of memory");
    }
    if ((rc = evs__samples_init(w->s)) < 0 ||
        (rc = evs_frame_encoder_new(&w->enc, codec, width, height, quality)) < 0 ||
        (rc = evs_image_alloc(&w->rgb, width, height, EVS_PIX_RGB24)) < 0) {
        evs_sample_writer_free(&w);
        return rc;
    }
    w->s->codec = codec, w->s->width = width, w->s->height = height;
    size_t ne;
    const uint8_t *ex = evs_frame_encoder_extradata(w->enc, &ne);
    if (ne) {
        if (!(w->s->extra = malloc(ne))) {
            evs_sample_writer_free(&w);
            return evs_fail(EVS_ERR_NOMEM, "model", "out of memory");
        }
        memcpy(w->s->extra, ex, ne);
        w->s->nextra = ne;
    }
    *out = w;
    return 0;
}

int evs_sample_writer_add(EvsSampleWriter *self, const EvsImage *img)
{
    EvsSampleSet *s = self->s;
    const EvsImage *rgb = img;
    int rc;
    if (img->fmt == EVS_PIX_RGBF && img->width == s->width && img->height == s->height) {
        for (int y = 0; y < s->height; y++)
            for (int x = 0; x < 3 * s->width; x++) {
                float v = ((const float *)EVS_IMG_ROW(img, y))[x] * 255.0f + 0.5f;
                EVS_IMG_ROW(self->rgb, y)[x] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
            }
        rgb = self->rgb;
    }
    const uint8_t *pkt;
    size_t n;
    if ((rc = evs_frame_encoder_encode(self->enc, &pkt, &n, rgb)) < 0)
        return rc;
    if ((rc = EVS_ARRAY_GROW(s->off, self->capn, s->n + 2)) < 0)
        return rc;
    if (s->n == 0)
        s->off[0] = 0;
    if (s->size + n > self->cap) {
        size_t cap = self->cap ? self->cap : (size_t)1 << 20;
        while (cap < s->size + n)
            cap *= 2;
        uint8_t *d = realloc(s->data, cap);
        if (!d)
            return evs_fail(EVS_ERR_NOMEM, "model", "out of memory");
        s->data = d, self->cap = cap;
    }
    memcpy(s->data + s->size, pkt, n);
    s->size += n;
    s->off[++s->n] = s->size;
    return 0;
}

int evs_sample_writer_finish(EvsSampleWriter **self, EvsSampleSet **out)
{
    *out = NULL;
    if (!self || !*self)
        return evs_fail(EVS_ERR_INVAL, "model", "samples: no writer");
    EvsSampleWriter *w = *self;
    if (!w->s->off && !(w->s->off = calloc(1, sizeof(uint64_t)))) {
        evs_sample_writer_free(self);
        return evs_fail(EVS_ERR_NOMEM, "model", "out of memory");
    }
    *out = w->s;
    w->s = NULL;
    evs_sample_writer_free(self);
    return 0;
}
