/* Model file round trip (save -> load -> identical arrays), refusal of
 * truncated, corrupted, newer-version and incomplete files, and the texture
 * algebra of eqs. 1-3 on a small generated model.
 * `test_model --write-seed PATH` writes the fuzz seed model instead. */
#include "check.h"
#include "check_samples.h"
#include "evs_model.h"

#include <stdint.h>
#include <unistd.h>

static uint64_t rng = 0x9E3779B97F4A7C15ull;
static float frand(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (float)((rng >> 11) * (1.0 / 9007199254740992.0));
}

static char *sdup(const char *s)
{
    char *d = malloc(strlen(s) + 1);
    strcpy(d, s);
    return d;
}

/* A small model built by hand: 3 vertical-strip regions of a 12x10 frame. */
static EvsModel *make_model(int nframes, int rank)
{
    EvsModel *m = calloc(1, sizeof(*m));
    int W = 12, H = 10, npx = W * H;
    m->version = EVS_MODEL_VERSION;
    m->width = W;
    m->height = H;
    m->face_box[0] = 1, m->face_box[1] = 1, m->face_box[2] = 10, m->face_box[3] = 7;
    m->fps = 25;
    m->src_width = 8, m->src_height = 6;
    m->face_mask = calloc(npx, sizeof(float));
    m->background = malloc((size_t)npx * 3);
    m->source_frame = malloc(8 * 6 * 3);
    for (int i = 0; i < 8 * 6 * 3; i++)
        m->source_frame[i] = (uint8_t)(i * 7);
    for (int i = 0; i < npx * 3; i++)
        m->background[i] = (uint8_t)(i * 13);
    m->source_warp[0] = 0.5f, m->source_warp[3] = 2.0f;
    for (int y = 1; y < H - 1; y++)
        for (int x = 1; x < W - 1; x++)
            m->face_mask[y * W + x] = 1;
    m->nregions = 3;
    m->mouth = 2;
    m->regions = calloc(3, sizeof(EvsRegion));
    const char *names[3] = {"face", "eyes", "mouth"};
    for (int r = 0; r < 3; r++) {
        EvsRegion *R = &m->regions[r];
        snprintf(R->name, sizeof(R->name), "%s", names[r]);
        R->weight = calloc(npx, sizeof(float));
        R->pix = malloc(sizeof(int) * npx);
        for (int i = 0; i < npx; i++) {
            int x = i % W;
            /* strips x<5, 5..7, >7 with a half/half seam column at x=4 */
            float w = 0;
            if (m->face_mask[i] > 0) {
                if (r == 0)
                    w = x < 4 ? 1 : x == 4 ? 0.5f : 0;
                else if (r == 1)
                    w = x == 4 ? 0.5f : (x >= 5 && x <= 7) ? 1 : 0;
                else
                    w = x > 7 ? 1 : 0;
            }
            R->weight[i] = w;
            if (w > 0)
                R->pix[R->npix++] = i;
        }
        R->dim = 3 * R->npix;
        R->rank = rank;
        R->mean = malloc(sizeof(float) * R->dim);
        for (int i = 0; i < R->dim; i++)
            R->mean[i] = frand();
        R->sv = malloc(sizeof(float) * (rank + 1));
        R->basis = calloc((size_t)R->dim * rank + 1, sizeof(float));
        for (int k = 0; k < rank; k++) {
            R->sv[k] = (float)(rank - k);
            R->basis[(size_t)k * R->dim + k] = 1; /* orthonormal: unit vectors */
        }
        R->energy = 0.75;
        R->coeffs = malloc(sizeof(float) * ((size_t)rank * nframes + 1));
        for (int i = 0; i < rank * nframes; i++)
            R->coeffs[i] = frand() - 0.5f;
    }
    m->nclips = 2;
    m->clip_names = malloc(2 * sizeof(char *));
    m->clip_names[0] = sdup("bbaf2n");
    m->clip_names[1] = sdup("lgaz6n");
    m->clip_frames = malloc(2 * sizeof(int));
    m->clip_lost = malloc(2 * sizeof(int));
    m->clip_frames[0] = nframes / 2 + 1, m->clip_lost[0] = 1;
    m->clip_frames[1] = nframes - nframes / 2, m->clip_lost[1] = 0;
    m->lost_frames = 1;
    snprintf(m->phoneset, sizeof(m->phoneset), "arpabet");
    m->nphones = 2;
    m->phone_names = malloc(2 * sizeof(char *));
    m->phone_names[0] = sdup("sil");
    m->phone_names[1] = sdup("B");
    m->nvisemes = 2;
    m->viseme_names = malloc(2 * sizeof(char *));
    m->viseme_names[0] = sdup("silence");
    m->viseme_names[1] = sdup("bilabial");
    m->nframes = nframes;
    m->frames = calloc(nframes, sizeof(EvsFrame));
    m->nsegments = 2;
    m->segments = calloc(2, sizeof(EvsSegment));
    m->segments[0] = (EvsSegment){0, 0.0, 0.2, 0, 0, 0, nframes / 2 - 1};
    m->segments[1] = (EvsSegment){1, 0.0, 0.5, 1, 1, nframes / 2, nframes - 1};
    for (int n = 0; n < nframes; n++) {
        EvsFrame *f = &m->frames[n];
        f->clip = n < nframes / 2 ? 0 : 1;
        f->index = n;
        f->time = n / 25.0;
        f->warp[0] = 1 + frand(), f->warp[1] = frand(), f->warp[2] = 100 * frand(), f->warp[3] = 50;
        f->residual = frand();
        f->yaw = 30 * frand() - 15, f->pitch = 20 * frand() - 10;
        f->segment = f->clip;
        f->phone = f->clip;
        f->viseme = f->clip;
    }
    m->nunits = 2;
    m->units = calloc(2, sizeof(EvsUnit));
    m->units[0] = (EvsUnit){1, 0, 0, 0};
    m->units[1] = (EvsUnit){nframes - 2, 1, 1, 1};
    if (check_add_samples(m) < 0)
        abort();
    return m;
}

static int same_f(const float *a, const float *b, size_t n)
{
    return !memcmp(a, b, n * sizeof(float));
}

static void check_equal(const EvsModel *a, const EvsModel *b)
{
    size_t npx = (size_t)a->width * a->height;
    EVS_CHECK(a->width == b->width && a->height == b->height);
    EVS_CHECK(same_f(a->face_box, b->face_box, 4));
    EVS_CHECK(a->fps == b->fps && a->src_width == b->src_width && a->src_height == b->src_height);
    EVS_CHECK(a->nregions == b->nregions && a->mouth == b->mouth);
    EVS_CHECK(same_f(a->face_mask, b->face_mask, npx));
    EVS_CHECK(!memcmp(a->background, b->background, npx * 3));
    EVS_CHECK(!memcmp(a->source_frame, b->source_frame, (size_t)a->src_width * a->src_height * 3));
    EVS_CHECK(same_f(a->source_warp, b->source_warp, 4));
    for (int r = 0; r < a->nregions && r < b->nregions; r++) {
        const EvsRegion *A = &a->regions[r], *B = &b->regions[r];
        EVS_CHECK(!strcmp(A->name, B->name));
        EVS_CHECK(A->npix == B->npix && A->dim == B->dim && A->rank == B->rank);
        EVS_CHECK(A->energy == B->energy);
        EVS_CHECK(same_f(A->weight, B->weight, npx));
        EVS_CHECK(!memcmp(A->pix, B->pix, sizeof(int) * A->npix));
        EVS_CHECK(same_f(A->mean, B->mean, A->dim));
        EVS_CHECK(same_f(A->sv, B->sv, A->rank));
        EVS_CHECK(same_f(A->basis, B->basis, (size_t)A->dim * A->rank));
        EVS_CHECK(same_f(A->coeffs, B->coeffs, (size_t)A->rank * a->nframes));
    }
    EVS_CHECK(a->nframes == b->nframes);
    for (int n = 0; n < a->nframes && n < b->nframes; n++) {
        const EvsFrame *f = &a->frames[n], *g = &b->frames[n];
        EVS_CHECK(f->clip == g->clip && f->index == g->index && f->time == g->time &&
                  same_f(f->warp, g->warp, 4) && f->residual == g->residual && f->yaw == g->yaw &&
                  f->pitch == g->pitch && f->phone == g->phone && f->viseme == g->viseme &&
                  f->segment == g->segment);
    }
    EVS_CHECK(a->nsegments == b->nsegments && a->nunits == b->nunits);
    EVS_CHECK(!memcmp(a->segments, b->segments, sizeof(EvsSegment) * a->nsegments));
    EVS_CHECK(!memcmp(a->units, b->units, sizeof(EvsUnit) * a->nunits));
    EVS_CHECK(a->nclips == b->nclips && a->lost_frames == b->lost_frames);
    for (int c = 0; c < a->nclips && c < b->nclips; c++)
        EVS_CHECK(!strcmp(a->clip_names[c], b->clip_names[c]) &&
                  a->clip_frames[c] == b->clip_frames[c] && a->clip_lost[c] == b->clip_lost[c]);
    EVS_CHECK(!strcmp(a->phoneset, b->phoneset));
    EVS_CHECK(a->nphones == b->nphones && a->nvisemes == b->nvisemes);
    for (int i = 0; i < a->nphones && i < b->nphones; i++)
        EVS_CHECK(!strcmp(a->phone_names[i], b->phone_names[i]));
    for (int i = 0; i < a->nvisemes && i < b->nvisemes; i++)
        EVS_CHECK(!strcmp(a->viseme_names[i], b->viseme_names[i]));
}

static char *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    *n = (size_t)ftell(f);
    fseek(f, 0, SEEK_SET);
    char *p = malloc(*n + 1);
    if (fread(p, 1, *n, f) != *n) {
        free(p);
        p = NULL;
    }
    fclose(f);
    return p;
}

/* Expect evs_model_load_buffer to fail with @p code and a message containing @p what. */
static void expect_refused(const char *data, size_t n, int code, const char *what)
{
    EvsModel *m = NULL;
    evs_error_clear();
    int rc = evs_model_load_buffer(&m, data, n, "t.evsm");
    const char *msg = evs_error_message();
    EVS_CHECK_MSG(rc == code, "got %d (%s), want %d", rc, msg ? msg : "", code);
    EVS_CHECK(m == NULL);
    EVS_CHECK_MSG(msg && strstr(msg, what), "message '%s' lacks '%s'", msg ? msg : "(none)", what);
}

static uint32_t rd32(const uint8_t *p)
{
    return p[0] | p[1] << 8 | p[2] << 16 | (uint32_t)p[3] << 24;
}

int main(int argc, char **argv)
{
    if (argc == 3 && !strcmp(argv[1], "--write-seed")) {
        EvsModel *m = make_model(4, 2);
        int rc = evs_model_save(m, argv[2]);
        evs_model_free(&m);
        return rc < 0;
    }
    char path[] = "test_model_XXXXXX.evsm";
    int fd = mkstemps(path, 5);
    EVS_CHECK(fd >= 0);
    close(fd);

    /* Round trip. */
    EvsModel *m = make_model(10, 3), *l = NULL;
    EVS_CHECK(evs_model_validate(m, "made") == 0);
    EVS_CHECK(evs_model_save(m, path) == 0);
    EVS_CHECK(evs_model_load(&l, path) == 0);
    if (l)
        check_equal(m, l);
    EVS_CHECK(l && l->version == EVS_MODEL_VERSION);

    /* eq. 2/3: projecting a reconstructed texture returns its coefficients. */
    float tex[3 * 120], c[3], c2[3] = {0.3f, -0.2f, 0.1f};
    EVS_CHECK(evs_model_reconstruct_region(m, tex, 1, c2) == 0);
    EVS_CHECK(evs_model_project_region(m, c, 1, tex) == 0);
    for (int k = 0; k < 3; k++)
        EVS_CHECK_NEAR(c[k], c2[k], 1e-6);
    EVS_CHECK(evs_model_reconstruct_region(m, tex, 3, c2) == EVS_ERR_INVAL);
    EVS_CHECK(evs_model_region_find(m, "mouth") == 2 && evs_model_region_find(m, "nose") == -1);

    /* eq. 1: with zero coefficients the face is sum_r weight * mean, and
     * outside Pi the background shows. */
    EvsImage *img = NULL;
    evs_image_alloc(&img, 12, 10, EVS_PIX_RGBF);
    float zero[3] = {0, 0, 0};
    const float *cs[3] = {zero, zero, zero};
    EVS_CHECK(evs_model_render(m, img, cs) == 0);
    {
        int x = 4, y = 3, p = y * 12 + x; /* a seam pixel shared by regions 0 and 1 */
        int k0 = 0, k1 = 0;
        while (m->regions[0].pix[k0] != p)
            k0++;
        while (m->regions[1].pix[k1] != p)
            k1++;
        float want = 0.5f * m->regions[0].mean[3 * k0] + 0.5f * m->regions[1].mean[3 * k1];
        EVS_CHECK_NEAR(EVS_IMG_F(img, x, y, 0), want, 1e-6);
        EVS_CHECK_NEAR(EVS_IMG_F(img, 0, 0, 1), m->background[1] / 255.0, 1e-6);
    }
    evs_image_free(&img);

    /* Refusals. */
    size_t n = 0;
    char *data = slurp(path, &n);
    EVS_CHECK(data != NULL && n > 100);
    if (data) {
        expect_refused(data, n / 2, EVS_ERR_TRUNCATED, "truncated");
        expect_refused(data, n - 1, EVS_ERR_TRUNCATED, "truncated");
        expect_refused(data, 12, EVS_ERR_TRUNCATED, "truncated");
        expect_refused(data, 0, EVS_ERR_FORMAT, "not an evs model");
        char *bad = malloc(n);
        memcpy(bad, data, n);
        bad[n / 2] ^= 0x40; /* a bit flip in some payload */
        expect_refused(bad, n, EVS_ERR_CRC, "bad CRC");
        memcpy(bad, data, n);
        bad[8] = EVS_MODEL_VERSION + 1;
        expect_refused(bad, n, EVS_ERR_VERSION, "newer");
        memcpy(bad, data, n);
        bad[0] = 'X';
        expect_refused(bad, n, EVS_ERR_FORMAT, "bad magic");
        /* Drop the whole FRAM section: sections are tag, u64 length, payload, crc. */
        size_t off = 16, cut = 0, cutlen = 0;
        while (off + 12 <= n) {
            uint64_t len = rd32((uint8_t *)data + off + 4);
            if (!memcmp(data + off, "FRAM", 4)) {
                cut = off;
                cutlen = 12 + len + 4;
                break;
            }
            off += 12 + len + 4;
        }
        EVS_CHECK(cutlen > 0);
        memcpy(bad, data, cut);
        memcpy(bad + cut, data + cut + cutlen, n - cut - cutlen);
        expect_refused(bad, n - cutlen, EVS_ERR_FORMAT, "required section 'FRAM' missing");
        free(bad);
        free(data);
    }

    /* Saving a model whose weights do not sum to Pi is refused. */
    m->regions[0].weight[13] = 0.25f;
    evs_error_clear();
    EVS_CHECK(evs_model_save(m, path) == EVS_ERR_FORMAT);
    EVS_CHECK(evs_error_message() && strstr(evs_error_message(), "sum"));

    /* An unwritable destination gives an error and leaves nothing. */
    m->regions[0].weight[13] = 1.0f;
    evs_error_clear();
    EVS_CHECK(evs_model_save(m, "/nonexistent-dir/x.evsm") < 0);
    EVS_CHECK(evs_error_message() != NULL);

    evs_model_free(&m);
    evs_model_free(&l);
    EVS_CHECK(m == NULL && l == NULL);
    unlink(path);
    return EVS_CHECK_DONE();
}
