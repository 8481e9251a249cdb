/* The .evsm byte layout of docs/MODEL_FORMAT.md, read here by a decoder
 * written from that page alone (its own CRC-32 and little-endian reads) and
 * compared with what evs_model_load makes of the committed sample
 * tests/fuzz/corpus/fuzz_model_load/small.evsm. Saving the loaded model
 * must give the same bytes back, and the loader must accept or refuse the
 * variants the page lists, each rebuilt here with valid CRCs so that the
 * check under test is the one that fires. */
#include "check.h"
#include "evs_model.h"

#include <stdint.h>
#include <unistd.h>

static uint32_t crc32_ieee(const uint8_t *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++)
            c = c & 1 ? (c >> 1) ^ 0xEDB88320u : c >> 1;
    }
    return c ^ 0xFFFFFFFFu;
}

static uint32_t u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t u64(const uint8_t *p)
{
    return u32(p) | (uint64_t)u32(p + 4) << 32;
}
static int32_t i32(const uint8_t *p)
{
    return (int32_t)u32(p);
}
static float f32(const uint8_t *p)
{
    uint32_t v = u32(p);
    float f;
    memcpy(&f, &v, 4);
    return f;
}
static double f64(const uint8_t *p)
{
    uint64_t v = u64(p);
    double d;
    memcpy(&d, &v, 8);
    return d;
}

typedef struct Sec {
    char tag[5];
    const uint8_t *pay;
    size_t len;
} Sec;

/* Split a file into its sections, checking each CRC; -1 when malformed. */
static int split(const uint8_t *p, size_t n, Sec *s, int max)
{
    size_t off = 16;
    for (int k = 0; k < max; k++) {
        if (n - off < 16)
            return -1;
        uint64_t len = u64(p + off + 4);
        if (len > n - off - 16)
            return -1;
        memcpy(s[k].tag, p + off, 4);
        s[k].tag[4] = 0;
        s[k].pay = p + off + 12;
        s[k].len = (size_t)len;
        EVS_CHECK_MSG(u32(p + off + 12 + len) == crc32_ieee(p + off, 12 + len), "CRC of %s",
                      s[k].tag);
        off += 12 + len + 4;
        if (!strcmp(s[k].tag, "END ")) {
            EVS_CHECK_MSG(off == n, "END at byte %zu of %zu", off, n);
            return k + 1;
        }
    }
    return -1;
}

/* A file from sections, CRCs computed; section `bad_crc` (or -1) gets a wrong one. */
static uint8_t *assemble(const Sec *s, int ns, uint32_t version, int bad_crc, size_t *size)
{
    size_t n = 16;
    for (int k = 0; k < ns; k++)
        n += 16 + s[k].len;
    uint8_t *b = malloc(n), *q = b + 16;
    memcpy(b, "EVSMODEL", 8);
    for (int i = 0; i < 4; i++)
        b[8 + i] = (uint8_t)(version >> (8 * i)), b[12 + i] = 0;
    for (int k = 0; k < ns; k++) {
        memcpy(q, s[k].tag, 4);
        for (int i = 0; i < 8; i++)
            q[4 + i] = (uint8_t)((uint64_t)s[k].len >> (8 * i));
        if (s[k].len)
            memcpy(q + 12, s[k].pay, s[k].len);
        uint32_t c = crc32_ieee(q, 12 + s[k].len) ^ (k == bad_crc ? 1u : 0u);
        for (int i = 0; i < 4; i++)
            q[12 + s[k].len + i] = (uint8_t)(c >> (8 * i));
        q += 16 + s[k].len;
    }
    *size = n;
    return b;
}

/* Parse sections assembled as above; the result code must be `want` and
 * the message (on failure) must hold `msg`. */
static void expect(const char *what, const Sec *s, int ns, uint32_t version, int bad_crc, int want,
                   const char *msg)
{
    size_t n;
    uint8_t *b = assemble(s, ns, version, bad_crc, &n);
    EvsModel *m = NULL;
    evs_error_clear();
    int rc = evs_model_load_buffer(&m, b, n, "v.evsm");
    const char *e = evs_error_message();
    EVS_CHECK_MSG(rc == want && (rc == 0) == (m != NULL), "%s: rc %d, want %d (%s)", what, rc, want,
                  e ? e : "no message");
    if (msg)
        EVS_CHECK_MSG(e && strstr(e, msg), "%s: message '%s' lacks '%s'", what, e ? e : "", msg);
    evs_model_free(&m);
    free(b);
}

static int same_f32(const uint8_t *p, const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (memcmp(&(float){f32(p + 4 * i)}, &v[i], 4))
            return 0;
    return 1;
}

static int same_i32(const uint8_t *p, const int *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (i32(p + 4 * i) != v[i])
            return 0;
    return 1;
}

/* A length-prefixed string at p; returns the bytes it takes. */
static size_t same_str(const uint8_t *p, const char *s, int *ok)
{
    uint32_t n = u32(p);
    *ok = *ok && n == strlen(s) && !memcmp(p + 4, s, n);
    return 4 + n;
}

/* A sample set: codec, width, height, count n, extradata length e, the e
 * bytes, n + 1 u64 offsets from 0, then exactly off[n] packet bytes. */
static void check_samples(const uint8_t *p, size_t len, int w, int h, int n)
{
    EVS_CHECK(len >= 20);
    if (len < 20)
        return;
    uint32_t codec = u32(p), ne = u32(p + 16);
    EVS_CHECK(codec == 1 || codec == 2);
    EVS_CHECK(i32(p + 4) == w && i32(p + 8) == h && i32(p + 12) == n);
    EVS_CHECK(len >= 20 + ne + 8 * ((size_t)n + 1));
    if (len < 20 + ne + 8 * ((size_t)n + 1))
        return;
    const uint8_t *o = p + 20 + ne;
    uint64_t prev = 0;
    for (int i = 0; i <= n; i++) {
        uint64_t v = (uint64_t)u32(o + 8 * i) | (uint64_t)u32(o + 8 * i + 4) << 32;
        EVS_CHECK_MSG(i == 0 ? v == 0 : v > prev, "sample offset %d", i);
        prev = v;
    }
    EVS_CHECK(len == 20 + ne + 8 * ((size_t)n + 1) + prev);
}

static void check_layout(const uint8_t *file, size_t size, const Sec *s, int ns, const EvsModel *m)
{
    static const char *order[] = {"GEOM", "MASK", "BKGD", "FRAM", "SEGM", "UNIT",
                                  "CLIP", "PHON", "VISM", "SMPL", "CARR", "END "};
    size_t npx = (size_t)m->width * m->height;
    EVS_CHECK(size > 16 && !memcmp(file, "EVSMODEL", 8) && u32(file + 8) == 3 &&
              u32(file + 12) == 0);
    EVS_CHECK(ns == 12 + m->nregions);
    for (int k = 0, o = 0; k < ns; k++) {
        if (k >= 3 && k < 3 + m->nregions) {
            EVS_CHECK_MSG(!strcmp(s[k].tag, "REGN"), "section %d is %s", k, s[k].tag);
            continue;
        }
        EVS_CHECK_MSG(!strcmp(s[k].tag, order[o]), "section %d is %s, want %s", k, s[k].tag,
                      order[o]);
        o++;
    }
    if (ns != 12 + m->nregions)
        return;

    const uint8_t *g = s[0].pay;
    EVS_CHECK(s[0].len == 108);
    EVS_CHECK(i32(g) == m->width && i32(g + 4) == m->height);
    EVS_CHECK(same_f32(g + 8, m->face_box, 4) && f64(g + 24) == m->fps);
    EVS_CHECK(i32(g + 32) == m->src_width && i32(g + 36) == m->src_height);
    EVS_CHECK(i32(g + 40) == m->nregions && i32(g + 44) == m->mouth);
    EVS_CHECK(i32(g + 48) == m->nframes && i32(g + 52) == m->nsegments && i32(g + 56) == m->nunits);
    EVS_CHECK(i32(g + 60) == m->nclips && i32(g + 64) == m->nphones && i32(g + 68) == m->nvisemes);
    EVS_CHECK(i32(g + 72) == m->lost_frames);
    EVS_CHECK(!strcmp((const char *)g + 76, m->phoneset) && g[76 + 31] == 0);

    EVS_CHECK(s[1].len == 4 * npx && same_f32(s[1].pay, m->face_mask, npx));

    size_t sn = (size_t)m->src_width * m->src_height * 3;
    EVS_CHECK(m->source_frame && s[2].len == 3 * npx + 16 + sn);
    EVS_CHECK(!memcmp(s[2].pay, m->background, 3 * npx));
    EVS_CHECK(same_f32(s[2].pay + 3 * npx, m->source_warp, 4));
    if (m->source_frame && s[2].len == 3 * npx + 16 + sn)
        EVS_CHECK(!memcmp(s[2].pay + 3 * npx + 16, m->source_frame, sn));

    for (int r = 0; r < m->nregions; r++) {
        const EvsRegion *R = &m->regions[r];
        const uint8_t *p = s[3 + r].pay;
        size_t dim = 3 * (size_t)R->npix, K = (size_t)R->rank, N = (size_t)m->nframes;
        EVS_CHECK_MSG(s[3 + r].len == 32 + 4 * (npx + R->npix + dim + K + dim * K + K * N),
                      "REGN %d length %zu", r, s[3 + r].len);
        if (s[3 + r].len != 32 + 4 * (npx + R->npix + dim + K + dim * K + K * N))
            continue;
        EVS_CHECK(!strcmp((const char *)p, R->name) && p[15] == 0);
        EVS_CHECK(i32(p + 16) == R->npix && i32(p + 20) == R->rank && f64(p + 24) == R->energy);
        p += 32;
        EVS_CHECK(same_f32(p, R->weight, npx));
        p += 4 * npx;
        EVS_CHECK(same_i32(p, R->pix, (size_t)R->npix));
        p += 4 * (size_t)R->npix;
        EVS_CHECK(same_f32(p, R->mean, dim));
        p += 4 * dim;
        EVS_CHECK(same_f32(p, R->sv, K));
        p += 4 * K;
        EVS_CHECK(same_f32(p, R->basis, dim * K)); /* column k = basis vector k */
        p += 4 * dim * K;
        EVS_CHECK(same_f32(p, R->coeffs, K * N)); /* column n = frame n */
    }

    const Sec *fr = &s[3 + m->nregions], *sg = fr + 1, *un = fr + 2, *cl = fr + 3, *ph = fr + 4,
              *vi = fr + 5, *sm = fr + 6, *ca = fr + 7, *end = fr + 8;
    EVS_CHECK(fr->len == 56 * (size_t)m->nframes);
    for (int n = 0; n < m->nframes && fr->len == 56 * (size_t)m->nframes; n++) {
        const uint8_t *p = fr->pay + 56 * (size_t)n;
        const EvsFrame *f = &m->frames[n];
        EVS_CHECK_MSG(i32(p) == f->clip && i32(p + 4) == f->index && f64(p + 8) == f->time &&
                          same_f32(p + 16, f->warp, 4) && f32(p + 32) == f->residual &&
                          f32(p + 36) == f->yaw && f32(p + 40) == f->pitch &&
                          i32(p + 44) == f->phone && i32(p + 48) == f->viseme &&
                          i32(p + 52) == f->segment,
                      "frame %d", n);
    }
    EVS_CHECK(sg->len == 36 * (size_t)m->nsegments);
    for (int i = 0; i < m->nsegments && sg->len == 36 * (size_t)m->nsegments; i++) {
        const uint8_t *p = sg->pay + 36 * (size_t)i;
        const EvsSegment *e = &m->segments[i];
        EVS_CHECK_MSG(i32(p) == e->clip && f64(p + 4) == e->start && f64(p + 12) == e->end &&
                          i32(p + 20) == e->phone && i32(p + 24) == e->viseme &&
                          i32(p + 28) == e->first && i32(p + 32) == e->last,
                      "segment %d", i);
    }
    EVS_CHECK(un->len == 16 * (size_t)m->nunits);
    for (int i = 0; i < m->nunits && un->len == 16 * (size_t)m->nunits; i++) {
        const uint8_t *p = un->pay + 16 * (size_t)i;
        const EvsUnit *u = &m->units[i];
        EVS_CHECK_MSG(i32(p) == u->frame && i32(p + 4) == u->segment && i32(p + 8) == u->phone &&
                          i32(p + 12) == u->viseme,
                      "unit %d", i);
    }
    int ok = 1;
    size_t at = 0;
    for (int c = 0; c < m->nclips; c++) {
        ok = ok && i32(cl->pay + at) == m->clip_frames[c] &&
             i32(cl->pay + at + 4) == m->clip_lost[c];
        at += 8 + same_str(cl->pay + at + 8, m->clip_names[c], &ok);
    }
    EVS_CHECK(ok && at == cl->len);
    at = 0;
    for (int i = 0; i < m->nphones; i++)
        at += same_str(ph->pay + at, m->phone_names[i], &ok);
    EVS_CHECK(ok && at == ph->len);
    at = 0;
    for (int i = 0; i < m->nvisemes; i++)
        at += same_str(vi->pay + at, m->viseme_names[i], &ok);
    EVS_CHECK(ok && at == vi->len);
    check_samples(sm->pay, sm->len, m->width, m->height, m->nframes);
    EVS_CHECK(ca->len > 4 && i32(ca->pay) == m->ncarrier &&
              same_i32(ca->pay + 4, m->carrier_frame, (size_t)m->ncarrier));
    if (ca->len > 4 + 4 * (size_t)m->ncarrier)
        check_samples(ca->pay + 4 + 4 * (size_t)m->ncarrier, ca->len - 4 - 4 * (size_t)m->ncarrier,
                      m->src_width, m->src_height, m->ncarrier);
    EVS_CHECK(end->len == 0);
}

static void check_variants(const Sec *s, int ns, const EvsModel *m)
{
    Sec v[80];
    int R = m->nregions, fram = 3 + R;
    static const uint8_t extra[5] = {1, 2, 3, 4, 5};
    const Sec xtra = {"XTRA", extra, sizeof(extra)};

    expect("as read", s, ns, 3, -1, 0, NULL);
    /* An unknown section is skipped wherever it stands after GEOM ... */
    memcpy(v, s, sizeof(Sec) * 1), v[1] = xtra, memcpy(v + 2, s + 1, sizeof(Sec) * (ns - 1));
    expect("unknown section skipped", v, ns + 1, 3, -1, 0, NULL);
    /* ... but its CRC is still checked, */
    expect("unknown section, bad CRC", v, ns + 1, 3, 1, EVS_ERR_CRC, "bad CRC");
    /* and nothing but END may come before GEOM. */
    v[0] = xtra, memcpy(v + 1, s, sizeof(Sec) * ns);
    expect("section before GEOM", v, ns + 1, 3, -1, EVS_ERR_FORMAT, "before GEOM");
    expect("bad CRC in a known section", s, ns, 3, fram, EVS_ERR_CRC, "'FRAM'");
    expect("version 4", s, ns, 4, -1, EVS_ERR_VERSION, "newer");
    /* version 1 files have no real samples: refused with what to do */
    expect("version 1", s, ns, 1, -1, EVS_ERR_VERSION, "rebuild with evs build");
    /* version 2 files have no head pose per frame: refused the same way */
    expect("version 2", s, ns, 2, -1, EVS_ERR_VERSION,
           "no head-pose estimates; rebuild with evs build");
    expect("version 0", s, ns, 0, -1, EVS_ERR_FORMAT, "bad format version");

    memcpy(v, s, sizeof(Sec) * 2), v[2] = s[1], memcpy(v + 3, s + 2, sizeof(Sec) * (ns - 2));
    expect("duplicate MASK", v, ns + 1, 3, -1, EVS_ERR_FORMAT, "duplicate section 'MASK'");
    memcpy(v, s, sizeof(Sec) * 4), v[4] = s[3], memcpy(v + 5, s + 4, sizeof(Sec) * (ns - 4));
    expect("one REGN too many", v, ns + 1, 3, -1, EVS_ERR_FORMAT, "more regions than declared");
    memcpy(v, s, sizeof(Sec) * 3), memcpy(v + 3, s + 4, sizeof(Sec) * (ns - 4));
    expect("one REGN missing", v, ns - 1, 3, -1, EVS_ERR_FORMAT, "region sections present");
    for (int k = 1; k < ns - 1; k++) {
        if (!strcmp(s[k].tag, "REGN") || !strcmp(s[k].tag, "CARR"))
            continue;
        char want[64];
        snprintf(want, sizeof(want), "required section '%s' missing", s[k].tag);
        memcpy(v, s, sizeof(Sec) * k), memcpy(v + k, s + k + 1, sizeof(Sec) * (ns - k - 1));
        expect(want, v, ns - 1, 3, -1, EVS_ERR_FORMAT, want);
    }

    /* The carrier is optional: without it the model still loads. */
    memcpy(v, s, sizeof(Sec) * (ns - 2)), v[ns - 2] = s[ns - 1];
    expect("no carrier", v, ns - 1, 3, -1, 0, NULL);

    /* Payload sizes: one byte more or four less than the counts imply. */
    static uint8_t buf[8192];
    memcpy(v, s, sizeof(Sec) * ns);
    EVS_CHECK(s[0].len + 1 <= sizeof(buf));
    memcpy(buf, s[0].pay, s[0].len), buf[s[0].len] = 0, v[0].pay = buf, v[0].len = s[0].len + 1;
    expect("GEOM one byte long", v, ns, 3, -1, EVS_ERR_FORMAT, "1 unexpected extra bytes");
    memcpy(v, s, sizeof(Sec) * ns), v[fram].len -= 4;
    expect("FRAM four bytes short", v, ns, 3, -1, EVS_ERR_FORMAT, "payload too short");
    /* The source frame in BKGD is optional: without it the model still loads. */
    memcpy(v, s, sizeof(Sec) * ns), v[2].len = 3 * (size_t)m->width * m->height + 16;
    expect("BKGD without the source frame", v, ns, 3, -1, 0, NULL);

    /* GEOM fields the loader refuses. */
    memcpy(v, s, sizeof(Sec) * ns), v[0].pay = buf;
    memcpy(buf, s[0].pay, 108), memset(buf, 0, 4);
    expect("width 0", v, ns, 3, -1, EVS_ERR_FORMAT, "bad canonical frame");
    memcpy(buf, s[0].pay, 108), memset(buf + 76, 'a', 32);
    expect("phone set name without NUL", v, ns, 3, -1, EVS_ERR_FORMAT, "unterminated name");
    memcpy(buf, s[0].pay, 108), buf[40] = 17;
    expect("17 regions", v, ns, 3, -1, EVS_ERR_FORMAT, "bad region count");
    memcpy(buf, s[0].pay, 108), memset(buf + 56, 0xff, 4);
    expect("negative unit count", v, ns, 3, -1, EVS_ERR_FORMAT, "negative unit count");

    /* Strings: at most 4096 bytes, no NUL inside. */
    memcpy(v, s, sizeof(Sec) * ns);
    int phon = fram + 4;
    memset(buf, 'a', sizeof(buf));
    buf[0] = 0x01, buf[1] = 0x10, buf[2] = buf[3] = 0; /* 4097 */
    v[phon].pay = buf, v[phon].len = 4 + 4097;
    expect("phone name of 4097 bytes", v, ns, 3, -1, EVS_ERR_FORMAT, "string too long");
    memcpy(buf, s[phon].pay, s[phon].len), buf[4] = 0;
    v[phon].len = s[phon].len;
    expect("NUL in a phone name", v, ns, 3, -1, EVS_ERR_FORMAT, "NUL in string");
}

/* The sample repeats values (phone = viseme = clip, five counts of 2), so a
 * writer and reader that swapped two such fields alike would still pass;
 * this gives neighbouring fields different values. */
static int distinct(EvsModel *m)
{
    static const char *more[] = {"AA", "IY", "UW", "M", "x", "y", "z"};
    char **ph = realloc(m->phone_names, sizeof(char *) * 6);
    char **vi = realloc(m->viseme_names, sizeof(char *) * 7);
    EvsSegment *sg = realloc(m->segments, sizeof(EvsSegment) * 3);
    EvsUnit *un = realloc(m->units, sizeof(EvsUnit) * 5);
    if (ph)
        m->phone_names = ph;
    if (vi)
        m->viseme_names = vi;
    if (sg)
        m->segments = sg;
    if (un)
        m->units = un;
    if (!ph || !vi || !sg || !un || m->nphones != 2 || m->nvisemes != 2 || m->nsegments != 2 ||
        m->nunits != 2 || m->nframes != 4)
        return -1;
    for (int i = 2; i < 6; i++)
        m->phone_names[m->nphones++] = strdup(more[i - 2]);
    for (int i = 2; i < 7; i++)
        m->viseme_names[m->nvisemes++] = strdup(more[i]);
    m->segments[m->nsegments++] = (EvsSegment){1, 0.5, 0.625, 3, 0, -1, -1};
    for (int i = 0; i < m->nsegments; i++)
        m->segments[i].viseme = m->segments[i].phone + 3;
    for (int n = 0; n < m->nframes; n++) {
        EvsFrame *f = &m->frames[n];
        f->phone = 2 + f->clip, f->viseme = 4 + f->clip, f->segment = f->clip;
    }
    while (m->nunits < 5) {
        int u = m->nunits++;
        m->units[u] = (EvsUnit){u % 4, u % 3, 0, 0};
    }
    for (int u = 0; u < m->nunits; u++)
        m->units[u].phone = 2 + m->units[u].segment, m->units[u].viseme = 6 - u % 2;
    m->mouth = 1, m->lost_frames = 9;
    return evs_model_validate(m, "distinct");
}

int main(void)
{
    const char *path = evs_test_src("tests/fuzz/corpus/fuzz_model_load/small.evsm");
    char *data = NULL;
    size_t size = 0;
    if (evs_file_load(&data, &size, path, "test") < 0)
        EVS_SKIP("sample model missing: %s", path);
    const uint8_t *file = (const uint8_t *)data;
    EvsModel *m = NULL;
    EVS_CHECK(evs_model_load(&m, path) == 0);
    Sec s[64];
    int ns = split(file, size, s, 64);
    EVS_CHECK(ns > 0);
    if (m && ns > 0) {
        check_layout(file, size, s, ns, m);
        check_variants(s, ns, m);

        /* Values a CRC cannot vouch for: each one patched in turn is refused
         * by the validation every load runs, then restored. */
        {
            EvsRegion *R = &m->regions[m->mouth];
            float *fields[] = {&R->mean[0],
                               R->rank ? &R->basis[R->rank * R->dim - 1] : NULL,
                               R->rank ? &R->sv[0] : NULL,
                               R->rank && m->nframes ? &R->coeffs[0] : NULL,
                               m->nframes ? &m->frames[0].warp[2] : NULL,
                               &m->face_box[1]};
            const float bad[] = {NAN, INFINITY, -INFINITY};
            for (int i = 0; i < 6; i++)
                for (int b = 0; fields[i] && b < 3; b++) {
                    float keep = *fields[i];
                    *fields[i] = bad[b];
                    evs_error_clear();
                    EVS_CHECK_MSG(evs_model_validate(m, "patched") == EVS_ERR_FORMAT,
                                  "field %d = %g accepted", i, bad[b]);
                    *fields[i] = keep;
                }
            EVS_CHECK(fields[1] && fields[3]); /* the sample has a basis and frames */
            double fps = m->fps;
            const double bad_fps[] = {0, -25, NAN, INFINITY, 1e9};
            for (int b = 0; b < 5; b++) {
                m->fps = bad_fps[b];
                evs_error_clear();
                EVS_CHECK_MSG(evs_model_validate(m, "patched") == EVS_ERR_FORMAT &&
                                  strstr(evs_error_message(), "frame rate"),
                              "fps %g accepted", bad_fps[b]);
            }
            m->fps = fps;
            evs_error_clear();
            EVS_CHECK(evs_model_validate(m, "restored") == 0);
        }

        /* Bytes after END are not read. */
        uint8_t *tail = malloc(size + 7);
        memcpy(tail, file, size);
        memset(tail + size, 0x5a, 7);
        EvsModel *t = NULL;
        EVS_CHECK(evs_model_load_buffer(&t, tail, size + 7, "tail.evsm") == 0);
        evs_model_free(&t);
        free(tail);

        /* The writer gives back the sample byte for byte. */
        char out[] = "test_model_format_XXXXXX.evsm";
        int fd = mkstemps(out, 5);
        EVS_CHECK(fd >= 0);
        if (fd >= 0) {
            close(fd);
            char *back = NULL;
            size_t nback = 0;
            EVS_CHECK(evs_model_save(m, out) == 0);
            EVS_CHECK(evs_file_load(&back, &nback, out, "test") == 0);
            EVS_CHECK_MSG(back && nback == size && !memcmp(back, data, size),
                          "re-saved sample differs (%zu bytes, want %zu)", nback, size);
            free(back);

            /* The same layout with every neighbouring field telling apart. */
            EVS_CHECK(distinct(m) == 0);
            EVS_CHECK(evs_model_save(m, out) == 0);
            EVS_CHECK(evs_file_load(&back, &nback, out, "test") == 0);
            Sec s2[64];
            int ns2 = back ? split((const uint8_t *)back, nback, s2, 64) : -1;
            EVS_CHECK(ns2 == ns);
            if (ns2 == ns)
                check_layout((const uint8_t *)back, nback, s2, ns2, m);
            EvsModel *l = NULL;
            EVS_CHECK(back && evs_model_load_buffer(&l, back, nback, out) == 0);
            EVS_CHECK(l && l->nunits == 5 && l->units[4].viseme == 6 && l->frames[3].viseme == 5 &&
                      l->segments[2].viseme == 6);
            evs_model_free(&l);
            free(back);
            unlink(out);
        }
    }
    evs_model_free(&m);
    free(data);
    return EVS_CHECK_DONE();
}
