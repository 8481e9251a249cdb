/* Test fixture generator: a copy of a model file (.evsm) with one value
 * patched and the section's CRC-32 made valid again, so that only
 * evs_model_validate can refuse it (layout: docs/MODEL_FORMAT.md).
 *   mkmodel IN OUT WHAT
 * WHAT: fps0, fps-nan (GEOM's fps); nan-mean, inf-basis, nan-coeffs,
 * inf-sv (the first REGN's mean, basis, coefficients, singular values). */
#include <libavutil/crc.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void die(const char *what)
{
    fprintf(stderr, "mkmodel: %s\n", what);
    exit(1);
}

static uint32_t get_u32(const unsigned char *p)
{
    return p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t get_u64(const unsigned char *p)
{
    return get_u32(p) | (uint64_t)get_u32(p + 4) << 32;
}

static void put_u32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static void put_f32(unsigned char *p, float f)
{
    uint32_t v;
    memcpy(&v, &f, 4);
    put_u32(p, v);
}

static void put_f64(unsigned char *p, double d)
{
    uint64_t v;
    memcpy(&v, &d, 8);
    put_u32(p, (uint32_t)v), put_u32(p + 4, (uint32_t)(v >> 32));
}

int main(int argc, char **argv)
{
    if (argc != 4)
        die("usage: mkmodel IN OUT WHAT");
    const char *what = argv[3];
    FILE *f = fopen(argv[1], "rb");
    if (!f)
        die("cannot open the input");
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc((size_t)n);
    if (n < 16 || !b || fread(b, 1, (size_t)n, f) != (size_t)n || memcmp(b, "EVSMODEL", 8))
        die("not a model file");
    fclose(f);
    long npx = 0, nframes = 0, patched = 0;
    for (long at = 16; at + 16 <= n && !patched;) {
        const unsigned char *tag = b + at;
        uint64_t len = get_u64(b + at + 4);
        unsigned char *p = b + at + 12;
        if (len > (uint64_t)(n - at - 16))
            die("section runs past the end");
        if (!memcmp(tag, "END ", 4))
            break;
        if (!memcmp(tag, "GEOM", 4)) {
            npx = (long)get_u32(p) * (long)get_u32(p + 4);
            nframes = (long)get_u32(p + 48);
            if (!strcmp(what, "fps0"))
                put_f64(p + 24, 0), patched = 1;
            else if (!strcmp(what, "fps-nan"))
                put_f64(p + 24, NAN), patched = 1;
        } else if (!memcmp(tag, "REGN", 4)) {
            long npix = (long)get_u32(p + 16), K = (long)get_u32(p + 20), dim = 3 * npix;
            unsigned char *mean = p + 32 + 4 * (npx + npix), *sv = mean + 4 * dim,
                          *basis = sv + 4 * K, *coeffs = basis + 4 * dim * K;
            if (!strcmp(what, "nan-mean"))
                put_f32(mean + 4 * (dim / 2), NAN), patched = 1;
            else if (!strcmp(what, "inf-basis") && K > 0)
                put_f32(basis + 4 * (dim * K / 2), INFINITY), patched = 1;
            else if (!strcmp(what, "nan-coeffs") && K > 0 && nframes > 0)
                put_f32(coeffs + 4 * (K * nframes / 2), NAN), patched = 1;
            else if (!strcmp(what, "inf-sv") && K > 0)
                put_f32(sv, INFINITY), patched = 1;
        }
        if (patched) {
            const AVCRC *t = av_crc_get_table(AV_CRC_32_IEEE_LE);
            put_u32(p + len, av_crc(t, UINT32_MAX, b + at, 12 + len) ^ UINT32_MAX);
        }
        at += 16 + (long)len;
    }
    if (!patched)
        die("nothing to patch (unknown WHAT, or no such field)");
    if (!(f = fopen(argv[2], "wb")) || fwrite(b, 1, (size_t)n, f) != (size_t)n || fclose(f))
        die("cannot write the output");
    free(b);
    return 0;
}
