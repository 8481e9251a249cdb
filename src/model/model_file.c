/* The versioned model file: magic "EVSMODEL", u32 format version, then
 * typed sections (4-byte tag, u64 length, payload, CRC-32 of tag+length+
 * payload), little-endian, float32 data, terminated by an "END " section.
 * Unknown tags are skipped so later additions stay readable. The byte-level
 * description for readers of the file is docs/MODEL_FORMAT.md. */
#include "evs_model.h"
#include "model_internal.h"

#include <libavutil/crc.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#define MAGIC "EVSMODEL"

/* ------------------------------------------------------------ bytes out */

typedef struct Buf {
    uint8_t *p;
    size_t n, cap;
    int err;
} Buf;

/* A byte buffer (size_t length: a model of many frames can pass INT_MAX), so it grows
 * here rather than by EVS_ARRAY_GROW's int capacity. */
static void put(Buf *b, const void *src, size_t n)
{
    if (b->err)
        return;
    if (b->n + n > b->cap) {
        size_t cap = b->cap ? b->cap : 1 << 16;
        while (cap < b->n + n)
            cap *= 2;
        uint8_t *p = realloc(b->p, cap);
        if (!p) {
            b->err = 1;
            return;
        }
        b->p = p;
        b->cap = cap;
    }
    memcpy(b->p + b->n, src, n);
    b->n += n;
}

static void put_u32(Buf *b, uint32_t v)
{
    uint8_t x[4] = {v, v >> 8, v >> 16, v >> 24};
    put(b, x, 4);
}

static void put_u64(Buf *b, uint64_t v)
{
    put_u32(b, (uint32_t)v);
    put_u32(b, (uint32_t)(v >> 32));
}

/* ------------------------------------------------------------ layouts */

/* The fixed-layout records of the file, as tables of (type on disk, count,
 * offset in the struct). The writer and the reader walk the same table, so
 * the two cannot drift apart, and docs/MODEL_FORMAT.md mirrors them. */
typedef enum { T_I32, T_F32, T_F64, T_NAME } Type;

typedef struct Field {
    Type type;
    int count; /* elements; for T_NAME the bytes of the NUL-padded array */
    size_t off;
} Field;

// clang-format off
#define I32(S, f)    {T_I32, 1, offsetof(S, f)}
#define F32(S, f, n) {T_F32, n, offsetof(S, f)}
#define F64(S, f)    {T_F64, 1, offsetof(S, f)}
#define NAME(S, f)   {T_NAME, (int)sizeof(((S *)0)->f), offsetof(S, f)}
// clang-format on
#define LAYOUT(t) t, (int)(sizeof(t) / sizeof(t[0]))

static const Field geom_layout[] = {
    I32(EvsModel, width),     I32(EvsModel, height),    F32(EvsModel, face_box, 4),
    F64(EvsModel, fps),       I32(EvsModel, src_width), I32(EvsModel, src_height),
    I32(EvsModel, nregions),  I32(EvsModel, mouth),     I32(EvsModel, nframes),
    I32(EvsModel, nsegments), I32(EvsModel, nunits),    I32(EvsModel, nclips),
    I32(EvsModel, nphones),   I32(EvsModel, nvisemes),  I32(EvsModel, lost_frames),
    NAME(EvsModel, phoneset),
};
/* The head of a REGN section; its arrays follow (see serialise). */
static const Field region_layout[] = {
    NAME(EvsRegion, name),
    I32(EvsRegion, npix),
    I32(EvsRegion, rank),
    F64(EvsRegion, energy),
};
static const Field frame_layout[] = {
    I32(EvsFrame, clip),     I32(EvsFrame, index),       F64(EvsFrame, time),
    F32(EvsFrame, warp, 4),  F32(EvsFrame, residual, 1), F32(EvsFrame, yaw, 1),
    F32(EvsFrame, pitch, 1), I32(EvsFrame, phone),       I32(EvsFrame, viseme),
    I32(EvsFrame, segment),
};
static const Field segment_layout[] = {
    I32(EvsSegment, clip),   F64(EvsSegment, start), F64(EvsSegment, end),  I32(EvsSegment, phone),
    I32(EvsSegment, viseme), I32(EvsSegment, first), I32(EvsSegment, last),
};
static const Field unit_layout[] = {
    I32(EvsUnit, frame),
    I32(EvsUnit, segment),
    I32(EvsUnit, phone),
    I32(EvsUnit, viseme),
};
/* Plain arrays are records of one element. */
static const Field f32_layout[] = {{T_F32, 1, 0}};
static const Field i32_layout[] = {{T_I32, 1, 0}};

_Static_assert(sizeof(float) == 4 && sizeof(int) == 4,
               "the file's 32-bit words map onto float and int");

static size_t type_bytes(Type t)
{
    return t == T_F64 ? 8 : t == T_NAME ? 1 : 4;
}

/* Bytes of one record on disk. */
static size_t layout_bytes(const Field *f, int nf)
{
    size_t n = 0;
    for (int i = 0; i < nf; i++)
        n += type_bytes(f[i].type) * (size_t)f[i].count;
    return n;
}

/* ------------------------------------------------------------ writer */

static void put_record(Buf *b, const void *rec, const Field *f, int nf)
{
    for (int i = 0; i < nf; i++) {
        const char *p = (const char *)rec + f[i].off;
        if (f[i].type == T_NAME) {
            size_t len = strnlen(p, (size_t)f[i].count - 1);
            put(b, p, len);
            for (size_t k = len; k < (size_t)f[i].count; k++)
                put(b, "", 1);
            continue;
        }
        for (int k = 0; k < f[i].count; k++) {
            if (f[i].type == T_F64) {
                uint64_t v;
                memcpy(&v, p + 8 * k, 8);
                put_u64(b, v);
            } else {
                uint32_t v;
                memcpy(&v, p + 4 * k, 4);
                put_u32(b, v);
            }
        }
    }
}

/* n records of `size` bytes each, laid out as `f`. */
static void put_array(Buf *b, const void *v, size_t n, size_t size, const Field *f, int nf)
{
    for (size_t i = 0; i < n; i++)
        put_record(b, (const char *)v + i * size, f, nf);
}

static void put_f32v(Buf *b, const float *v, size_t n)
{
    put_array(b, v, n, sizeof(float), LAYOUT(f32_layout));
}

static void put_str(Buf *b, const char *s)
{
    size_t n = s ? strlen(s) : 0;
    put_u32(b, (uint32_t)n);
    put(b, s, n);
}

/* Sections are opened with a placeholder length, patched when closed. */
static size_t sec_open(Buf *b, const char tag[4])
{
    size_t at = b->n;
    put(b, tag, 4);
    put_u64(b, 0);
    return at;
}

static void sec_close(Buf *b, size_t at)
{
    if (b->err)
        return;
    uint64_t len = b->n - at - 12;
    for (int i = 0; i < 8; i++)
        b->p[at + 4 + i] = (uint8_t)(len >> (8 * i));
    uint32_t crc =
        av_crc(av_crc_get_table(AV_CRC_32_IEEE_LE), UINT32_MAX, b->p + at, b->n - at) ^ UINT32_MAX;
    put_u32(b, crc);
}

/* A sample set: codec, size, count, decoder set-up, packet offsets, packets. */
static void put_samples(Buf *b, const EvsSampleSet *q)
{
    put_u32(b, (uint32_t)q->codec);
    put_u32(b, (uint32_t)q->width);
    put_u32(b, (uint32_t)q->height);
    put_u32(b, (uint32_t)q->n);
    put_u32(b, (uint32_t)q->nextra);
    put(b, q->extra, q->nextra);
    for (int i = 0; i <= q->n; i++)
        put_u64(b, q->off[i]);
    put(b, q->data, q->size);
}

static void serialise(const EvsModel *m, Buf *b)
{
    size_t npx = (size_t)m->width * m->height, s;
    put(b, MAGIC, 8);
    put_u32(b, EVS_MODEL_VERSION);
    put_u32(b, 0);

    s = sec_open(b, "GEOM");
    put_record(b, m, LAYOUT(geom_layout));
    sec_close(b, s);

    s = sec_open(b, "MASK");
    put_f32v(b, m->face_mask, npx);
    sec_close(b, s);

    s = sec_open(b, "BKGD");
    put(b, m->background, npx * 3);
    put_f32v(b, m->source_warp, 4);
    if (m->source_frame)
        put(b, m->source_frame, (size_t)m->src_width * m->src_height * 3);
    sec_close(b, s);

    for (int r = 0; r < m->nregions; r++) {
        const EvsRegion *R = &m->regions[r];
        s = sec_open(b, "REGN");
        put_record(b, R, LAYOUT(region_layout));
        put_f32v(b, R->weight, npx);
        put_array(b, R->pix, (size_t)R->npix, sizeof(int), LAYOUT(i32_layout));
        put_f32v(b, R->mean, (size_t)R->dim);
        put_f32v(b, R->sv, (size_t)R->rank);
        put_f32v(b, R->basis, (size_t)R->dim * R->rank);
        put_f32v(b, R->coeffs, (size_t)R->rank * m->nframes);
        sec_close(b, s);
    }

    s = sec_open(b, "FRAM");
    put_array(b, m->frames, (size_t)m->nframes, sizeof(EvsFrame), LAYOUT(frame_layout));
    sec_close(b, s);

    s = sec_open(b, "SEGM");
    put_array(b, m->segments, (size_t)m->nsegments, sizeof(EvsSegment), LAYOUT(segment_layout));
    sec_close(b, s);

    s = sec_open(b, "UNIT");
    put_array(b, m->units, (size_t)m->nunits, sizeof(EvsUnit), LAYOUT(unit_layout));
    sec_close(b, s);

    s = sec_open(b, "CLIP");
    for (int c = 0; c < m->nclips; c++) {
        put_u32(b, (uint32_t)m->clip_frames[c]);
        put_u32(b, (uint32_t)m->clip_lost[c]);
        put_str(b, m->clip_names[c]);
    }
    sec_close(b, s);

    s = sec_open(b, "PHON");
    for (int i = 0; i < m->nphones; i++)
        put_str(b, m->phone_names[i]);
    sec_close(b, s);

    s = sec_open(b, "VISM");
    for (int i = 0; i < m->nvisemes; i++)
        put_str(b, m->viseme_names[i]);
    sec_close(b, s);

    if (m->avis && m->navis) { /* optional: readers before it skip it */
        s = sec_open(b, "AVIS");
        put(b, m->avis, m->navis);
        sec_close(b, s);
    }

    s = sec_open(b, "SMPL");
    put_samples(b, m->samples);
    sec_close(b, s);

    if (m->ncarrier) {
        s = sec_open(b, "CARR");
        put_u32(b, (uint32_t)m->ncarrier);
        put_array(b, m->carrier_frame, (size_t)m->ncarrier, sizeof(int), LAYOUT(i32_layout));
        put_samples(b, m->carrier);
        sec_close(b, s);
    }

    s = sec_open(b, "END ");
    sec_close(b, s);
}

int evs_model_save(const EvsModel *self, const char *path)
{
    Buf b = {0};
    EvsAtomic *at = NULL;
    FILE *f = NULL;
    int rc = evs_model_validate(self, path);
    if (rc < 0)
        return rc;
    serialise(self, &b);
    if (b.err) {
        rc = evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory serialising the model", path);
        goto end;
    }
    if ((rc = evs_atomic_new(&at, path, "model")) < 0)
        goto end;
    if ((rc = evs_atomic_file(at, &f, "wb")) < 0)
        goto end;
    fwrite(b.p, 1, b.n, f); /* a short write sets the error flag commit checks */
    rc = evs_atomic_commit(&at);
end:
    evs_atomic_abort(&at);
    free(b.p);
    return rc;
}

/* ------------------------------------------------------------ reader */

typedef struct Cur {
    const uint8_t *p;
    size_t n, off;
    const char *name; /* file, for messages */
    char tag[5];      /* current section */
    int borrow;       /* the bytes outlive the model: packets may point into them */
} Cur;

#define TRUNC(c)                                                                                   \
    evs_fail(EVS_ERR_FORMAT, "model", "%s: section %s: payload too short", (c)->name, (c)->tag)

static int need(Cur *c, size_t count, size_t size)
{
    if (size && count > (c->n - c->off) / size)
        return TRUNC(c);
    return 0;
}

static uint32_t rd_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static int get_u32(Cur *c, uint32_t *v)
{
    if (c->n - c->off < 4)
        return TRUNC(c);
    *v = rd_u32(c->p + c->off);
    c->off += 4;
    return 0;
}

static int get_bytes(Cur *c, void *dst, size_t n)
{
    if (c->n - c->off < n)
        return TRUNC(c);
    memcpy(dst, c->p + c->off, n);
    c->off += n;
    return 0;
}

static int get_str(Cur *c, char **s)
{
    uint32_t n = 0;
    int rc;
    *s = NULL;
    if ((rc = get_u32(c, &n)) < 0 || (rc = need(c, n, 1)) < 0)
        return rc;
    if (n > 4096)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: section %s: string too long", c->name,
                        c->tag);
    *s = malloc(n + 1);
    if (!*s)
        return evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory", c->name);
    get_bytes(c, *s, n);
    (*s)[n] = 0;
    if (memchr(*s, 0, n))
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: section %s: NUL in string", c->name, c->tag);
    return 0;
}

static int get_strv(Cur *c, char ***v, int n)
{
    int rc;
    if ((rc = need(c, (size_t)n, 4)) < 0)
        return rc;
    *v = calloc((size_t)n + 1, sizeof(char *));
    if (!*v)
        return evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory", c->name);
    for (int i = 0; i < n; i++)
        if ((rc = get_str(c, &(*v)[i])) < 0)
            return rc;
    return 0;
}

static int get_fixed(Cur *c, char *dst, size_t n)
{
    int rc = get_bytes(c, dst, n);
    if (rc < 0)
        return rc;
    if (!memchr(dst, 0, n))
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: section %s: unterminated name", c->name,
                        c->tag);
    return 0;
}

static int get_record(Cur *c, void *rec, const Field *f, int nf)
{
    int rc;
    /* One length check for the whole record keeps the loop below free of them. */
    if ((rc = need(c, 1, layout_bytes(f, nf))) < 0)
        return rc;
    for (int i = 0; i < nf; i++) {
        char *p = (char *)rec + f[i].off;
        if (f[i].type == T_NAME) {
            if ((rc = get_fixed(c, p, (size_t)f[i].count)) < 0)
                return rc;
            continue;
        }
        for (int k = 0; k < f[i].count; k++) {
            if (f[i].type == T_F64) {
                uint64_t v = rd_u32(c->p + c->off) | (uint64_t)rd_u32(c->p + c->off + 4) << 32;
                memcpy(p + 8 * k, &v, 8);
                c->off += 8;
            } else {
                uint32_t v = rd_u32(c->p + c->off);
                memcpy(p + 4 * k, &v, 4);
                c->off += 4;
            }
        }
    }
    return 0;
}

/* Allocate n zeroed records of `size` bytes (one spare, so that n = 0 still
 * gives a pointer) and read them. The length check comes first so a corrupt
 * count cannot make us allocate gigabytes. NULL with *rc set on failure. */
static void *get_array(Cur *c, size_t n, size_t size, const Field *f, int nf, int *rc)
{
    if ((*rc = need(c, n, layout_bytes(f, nf))) < 0)
        return NULL;
    char *v = calloc(n + 1, size);
    if (!v) {
        *rc = evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory", c->name);
        return NULL;
    }
    /* Plain word arrays, most of the file's bytes, skip the per-field walk
     * (it cost a fifth more load time). */
    if (nf == 1 && f[0].count == 1 && type_bytes(f[0].type) == 4 && size == 4) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
        /* the file's byte order is the host's: one copy */
        memcpy(v, c->p + c->off, 4 * n);
        c->off += 4 * n;
#else
        for (size_t i = 0; i < n; i++, c->off += 4) {
            uint32_t w = rd_u32(c->p + c->off);
            memcpy(v + 4 * i, &w, 4);
        }
#endif
        return v;
    }
    for (size_t i = 0; i < n; i++)
        if ((*rc = get_record(c, v + i * size, f, nf)) < 0) {
            free(v);
            return NULL;
        }
    return v;
}

static float *get_f32v(Cur *c, size_t n, int *rc)
{
    return get_array(c, n, sizeof(float), LAYOUT(f32_layout), rc);
}

static int count_ok(Cur *c, int v, const char *what)
{
    if (v < 0)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: negative %s count %d", c->name, what, v);
    return 0;
}

static int read_geom(Cur *c, EvsModel *m)
{
    int rc;
    if ((rc = get_record(c, m, LAYOUT(geom_layout))) < 0)
        return rc;
    if (m->width <= 0 || m->height <= 0 || m->width > 4096 || m->height > 4096)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: bad canonical frame %dx%d", c->name, m->width,
                        m->height);
    if (m->src_width < 0 || m->src_height < 0 || m->src_width > 16384 || m->src_height > 16384)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: bad source size %dx%d", c->name, m->src_width,
                        m->src_height);
    if (m->nregions < 1 || m->nregions > EVS__MAX_REGIONS)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: bad region count %d", c->name, m->nregions);
    if ((rc = count_ok(c, m->nframes, "frame")) < 0 ||
        (rc = count_ok(c, m->nsegments, "segment")) < 0 ||
        (rc = count_ok(c, m->nunits, "unit")) < 0 || (rc = count_ok(c, m->nclips, "clip")) < 0 ||
        (rc = count_ok(c, m->nphones, "phone")) < 0 ||
        (rc = count_ok(c, m->nvisemes, "viseme")) < 0)
        return rc;
    m->regions = calloc((size_t)m->nregions, sizeof(EvsRegion));
    if (!m->regions)
        return evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory", c->name);
    return 0;
}

static int read_bkgd(Cur *c, EvsModel *m)
{
    size_t npx = (size_t)m->width * m->height;
    int rc;
    if ((rc = need(c, npx, 3)) < 0)
        return rc;
    if (!(m->background = malloc(npx * 3)))
        return evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory", c->name);
    get_bytes(c, m->background, npx * 3);
    static const Field warp_layout[] = {F32(EvsModel, source_warp, 4)};
    if ((rc = get_record(c, m, LAYOUT(warp_layout))) < 0)
        return rc;
    size_t sn = (size_t)m->src_width * m->src_height * 3;
    if (sn && c->off < c->n) {
        if ((rc = need(c, sn, 1)) < 0)
            return rc;
        if (!(m->source_frame = malloc(sn)))
            return evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory", c->name);
        get_bytes(c, m->source_frame, sn);
    }
    return 0;
}

static int read_region(Cur *c, EvsModel *m, EvsRegion *R)
{
    size_t npx = (size_t)m->width * m->height;
    int rc;
    if ((rc = get_record(c, R, LAYOUT(region_layout))) < 0)
        return rc;
    if (R->npix < 1 || (size_t)R->npix > npx || R->rank < 0 || R->rank > EVS__MAX_RANK)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: region %s: bad size %d or rank %d", c->name,
                        R->name, R->npix, R->rank);
    R->dim = 3 * R->npix;
    if (!(R->weight = get_f32v(c, npx, &rc)) ||
        !(R->pix = get_array(c, (size_t)R->npix, sizeof(int), LAYOUT(i32_layout), &rc)) ||
        !(R->mean = get_f32v(c, (size_t)R->dim, &rc)) ||
        !(R->sv = get_f32v(c, (size_t)R->rank, &rc)) ||
        !(R->basis = get_f32v(c, (size_t)R->dim * R->rank, &rc)) ||
        !(R->coeffs = get_f32v(c, (size_t)R->rank * m->nframes, &rc)))
        return rc;
    return 0;
}

static int read_clips(Cur *c, EvsModel *m)
{
    int rc;
    if ((rc = need(c, (size_t)m->nclips, 12)) < 0)
        return rc;
    m->clip_frames = calloc((size_t)m->nclips + 1, sizeof(int));
    m->clip_lost = calloc((size_t)m->nclips + 1, sizeof(int));
    m->clip_names = calloc((size_t)m->nclips + 1, sizeof(char *));
    if (!m->clip_frames || !m->clip_lost || !m->clip_names)
        return evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory", c->name);
    for (int i = 0; i < m->nclips; i++)
        if ((rc = get_record(c, &m->clip_frames[i], LAYOUT(i32_layout))) < 0 ||
            (rc = get_record(c, &m->clip_lost[i], LAYOUT(i32_layout))) < 0 ||
            (rc = get_str(c, &m->clip_names[i])) < 0)
            return rc;
    return 0;
}

static int get_u64(Cur *c, uint64_t *v)
{
    uint32_t lo, hi;
    int rc;
    if ((rc = get_u32(c, &lo)) < 0 || (rc = get_u32(c, &hi)) < 0)
        return rc;
    *v = (uint64_t)hi << 32 | lo;
    return 0;
}

/* The packets are only checked for bounds here; a corrupt one is found
 * (and named) when it is decoded. */
static int read_samples(Cur *c, EvsSampleSet **out)
{
    uint32_t codec, w, h, n, ne;
    int rc;
    if ((rc = get_u32(c, &codec)) < 0 || (rc = get_u32(c, &w)) < 0 || (rc = get_u32(c, &h)) < 0 ||
        (rc = get_u32(c, &n)) < 0 || (rc = get_u32(c, &ne)) < 0)
        return rc;
    if (codec != EVS_FRAME_FFV1 && codec != EVS_FRAME_H264)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: section %s: unknown sample codec %u", c->name,
                        c->tag, (unsigned)codec);
    if (w < 1 || h < 1 || w > 16384 || h > 16384 || n > INT32_MAX - 1)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: section %s: bad sample size or count",
                        c->name, c->tag);
    if ((rc = need(c, ne, 1)) < 0 || (rc = need(c, (size_t)n + 1, 8)) < 0)
        return rc;
    EvsSampleSet *q = *out = calloc(1, sizeof(EvsSampleSet));
    if (!q)
        return evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory", c->name);
    if ((rc = evs__samples_init(q)) < 0)
        return rc;
    q->codec = (int)codec, q->width = (int)w, q->height = (int)h, q->n = (int)n;
    q->off = malloc(sizeof(uint64_t) * ((size_t)n + 1));
    q->extra = malloc((size_t)ne + 1);
    if (!q->off || !q->extra)
        return evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory", c->name);
    q->nextra = ne;
    get_bytes(c, q->extra, ne);
    for (uint32_t i = 0; i <= n; i++) {
        get_u64(c, &q->off[i]);
        if ((i == 0 && q->off[0] != 0) || (i > 0 && q->off[i] <= q->off[i - 1]))
            return evs_fail(EVS_ERR_FORMAT, "model", "%s: section %s: bad offset of sample %u",
                            c->name, c->tag, (unsigned)i);
    }
    q->size = (size_t)q->off[n];
    if ((rc = need(c, q->size, 1)) < 0)
        return rc;
    if (c->borrow) {
        /* 90 % of a model; copying it cost a tenth of a short synthesis */
        q->data = (uint8_t *)(c->p + c->off);
        q->data_borrowed = 1;
        c->off += q->size;
        return 0;
    }
    if (!(q->data = malloc(q->size + 1)))
        return evs_fail(EVS_ERR_NOMEM, "model", "%s: out of memory", c->name);
    get_bytes(c, q->data, q->size);
    return 0;
}

static int read_carrier(Cur *c, EvsModel *m)
{
    uint32_t n;
    int rc;
    if ((rc = get_u32(c, &n)) < 0)
        return rc;
    if (n < 1 || n > EVS_MODEL_CARRIER_MAX)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: bad carrier length %u", c->name, (unsigned)n);
    if (!(m->carrier_frame = get_array(c, n, sizeof(int), LAYOUT(i32_layout), &rc)))
        return rc;
    m->ncarrier = (int)n;
    return read_samples(c, &m->carrier);
}

enum { S_GEOM, S_MASK, S_BKGD, S_FRAM, S_SEGM, S_UNIT, S_CLIP, S_PHON, S_VISM, S_SMPL, S_N };
static const char *const required[S_N] = {"GEOM", "MASK", "BKGD", "FRAM", "SEGM",
                                          "UNIT", "CLIP", "PHON", "VISM", "SMPL"};

static int parse(const uint8_t *p, size_t size, const char *name, EvsModel *m, int borrow)
{
    Cur c = {.p = p, .n = size, .name = name, .borrow = borrow};
    int rc, seen[S_N] = {0}, nreg = 0, ended = 0;
    size_t mlen = size < 8 ? size : 8;
    if (memcmp(p, MAGIC, mlen) || size == 0)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: not an evs model file (bad magic)", name);
    if (size < 16)
        return evs_fail(EVS_ERR_TRUNCATED, "model", "%s: truncated in the file header", name);
    m->version = (int)rd_u32(p + 8);
    if (m->version > EVS_MODEL_VERSION)
        return evs_fail(EVS_ERR_VERSION, "model",
                        "%s: format version %u is newer than this evs reads (%d); upgrade evs",
                        name, (unsigned)rd_u32(p + 8), EVS_MODEL_VERSION);
    if (m->version < 1)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: bad format version %d", name, m->version);
    if (m->version < EVS_MODEL_VERSION)
        return evs_fail(EVS_ERR_VERSION, "model",
                        "%s: format version %d has no %s; rebuild with evs build", name, m->version,
                        m->version == 1 ? "real samples" : "head-pose estimates");
    size_t off = 16;
    const AVCRC *tab = av_crc_get_table(AV_CRC_32_IEEE_LE);
    while (!ended) {
        if (size - off < 12)
            return evs_fail(EVS_ERR_TRUNCATED, "model",
                            "%s: truncated at byte %zu (section header expected)", name, off);
        char tag[5] = {0};
        memcpy(tag, p + off, 4);
        uint64_t len = (uint64_t)rd_u32(p + off + 4) | (uint64_t)rd_u32(p + off + 8) << 32;
        if (len > size - off - 12 || size - off - 12 - len < 4)
            return evs_fail(EVS_ERR_TRUNCATED, "model",
                            "%s: truncated in section '%s' at byte %zu (%llu bytes declared, "
                            "%zu left)",
                            name, tag, off, (unsigned long long)len, size - off - 12);
        uint32_t want = rd_u32(p + off + 12 + len);
        uint32_t got = av_crc(tab, UINT32_MAX, p + off, 12 + len) ^ UINT32_MAX;
        if (want != got)
            return evs_fail(EVS_ERR_CRC, "model", "%s: section '%s' at byte %zu: bad CRC", name,
                            tag, off);
        c.p = p + off + 12;
        c.n = len;
        c.off = 0;
        memcpy(c.tag, tag, 5);
        int known = 1;
        if (strcmp(tag, "GEOM") && !seen[S_GEOM] && strcmp(tag, "END "))
            return evs_fail(EVS_ERR_FORMAT, "model", "%s: section '%s' before GEOM", name, tag);
        int idx = -1;
        for (int i = 0; i < S_N; i++)
            if (!strcmp(tag, required[i]))
                idx = i;
        if (idx >= 0 && seen[idx])
            return evs_fail(EVS_ERR_FORMAT, "model", "%s: duplicate section '%s'", name, tag);
        if (idx >= 0)
            seen[idx] = 1;
        size_t npx = (size_t)m->width * m->height;
        switch (idx) {
        case S_GEOM:
            rc = read_geom(&c, m);
            break;
        case S_MASK:
            m->face_mask = get_f32v(&c, npx, &rc);
            break;
        case S_BKGD:
            rc = read_bkgd(&c, m);
            break;
        case S_FRAM:
            m->frames =
                get_array(&c, (size_t)m->nframes, sizeof(EvsFrame), LAYOUT(frame_layout), &rc);
            break;
        case S_SEGM:
            m->segments = get_array(&c, (size_t)m->nsegments, sizeof(EvsSegment),
                                    LAYOUT(segment_layout), &rc);
            break;
        case S_UNIT:
            m->units = get_array(&c, (size_t)m->nunits, sizeof(EvsUnit), LAYOUT(unit_layout), &rc);
            break;
        case S_CLIP:
            rc = read_clips(&c, m);
            break;
        case S_PHON:
            rc = get_strv(&c, &m->phone_names, m->nphones);
            break;
        case S_VISM:
            rc = get_strv(&c, &m->viseme_names, m->nvisemes);
            break;
        case S_SMPL:
            rc = read_samples(&c, &m->samples);
            break;
        default:
            rc = 0;
            if (!strcmp(tag, "REGN")) {
                if (nreg >= m->nregions)
                    return evs_fail(EVS_ERR_FORMAT, "model", "%s: more regions than declared (%d)",
                                    name, m->nregions);
                /* REGN needs the frame count from GEOM, which comes first. */
                rc = read_region(&c, m, &m->regions[nreg++]);
            } else if (!strcmp(tag, "CARR")) {
                if (m->carrier_frame)
                    return evs_fail(EVS_ERR_FORMAT, "model", "%s: duplicate section 'CARR'", name);
                rc = read_carrier(&c, m);
            } else if (!strcmp(tag, "END ")) {
                ended = 1;
            } else if (!strcmp(tag, "AVIS") && !m->avis && c.n > c.off) {
                /* copied: the file may be a mapping that goes away */
                if (!(m->avis = malloc(c.n - c.off)))
                    return evs_fail(EVS_ERR_NOMEM, "model", "out of memory");
                memcpy(m->avis, c.p + c.off, c.n - c.off);
                m->navis = c.n - c.off;
                c.off = c.n;
            } else {
                known = 0; /* a later minor addition: skip */
            }
        }
        if (rc < 0)
            return rc;
        if (known && c.off != c.n && !ended)
            return evs_fail(EVS_ERR_FORMAT, "model", "%s: section '%s': %zu unexpected extra bytes",
                            name, tag, c.n - c.off);
        off += 12 + len + 4;
    }
    for (int i = 0; i < S_N; i++)
        if (!seen[i])
            return evs_fail(EVS_ERR_FORMAT, "model", "%s: required section '%s' missing", name,
                            required[i]);
    if (nreg != m->nregions)
        return evs_fail(EVS_ERR_FORMAT, "model", "%s: %d of %d region sections present", name, nreg,
                        m->nregions);
    return evs_model_validate(m, name);
}

/* evs_model_load_buffer; with @p borrow the samples' packets point into
 * @p data, which must outlive the model. */
static int load_buffer(EvsModel **out, const void *data, size_t size, const char *name, int borrow)
{
    *out = NULL;
    EvsModel *m = calloc(1, sizeof(*m));
    if (!m)
        return evs_fail(EVS_ERR_NOMEM, "model", "out of memory");
    int rc = parse(data, size, name, m, borrow);
    if (rc < 0) {
        /* Counts may not match what was allocated when parsing stopped early. */
        if (!m->regions)
            m->nregions = 0;
        if (!m->viseme_names)
            m->nvisemes = 0;
        if (!m->phone_names)
            m->nphones = 0;
        if (!m->clip_names)
            m->nclips = 0;
        evs_model_free(&m);
        return rc;
    }
    *out = m;
    return 0;
}

int evs_model_load_buffer(EvsModel **out, const void *data, size_t size, const char *name)
{
    return load_buffer(out, data, size, name, 0);
}

int evs_model_load(EvsModel **out, const char *path)
{
    char *data = NULL;
    size_t size = 0;
    *out = NULL;
    /* mapped when it can be: reading into a growing buffer cost a third
     * of the load in page faults and copies */
    const void *map;
    size_t len;
    if (evs_file_map(&map, &len, path) == 0) {
        /* the model keeps the map: its samples are read from it */
        int rc = load_buffer(out, map, len, path, 1);
        if (rc < 0) {
            evs_file_unmap(map, len);
            return rc;
        }
        (*out)->map = map, (*out)->map_len = len;
        return 0;
    }
    int rc = evs_file_load(&data, &size, path, "model");
    if (rc < 0)
        return rc;
    rc = evs_model_load_buffer(out, data, size, path);
    free(data);
    return rc;
}
