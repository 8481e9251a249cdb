/* Picture comparison of two videos for speed work whose output must look
 * the same (docs/benchmarks/synth.md): the median and minimum over frames
 * of PSNR (RGB, 8-bit) and SSIM, over the whole frame and over a rectangle
 * (the mouth), frame by frame.
 *   bench_compare A.mp4 B.mp4 [X Y W H]
 */
#include "evs_eval.h"
#include "evs_media.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void report(const char *what, double *v, int n)
{
    qsort(v, (size_t)n, sizeof(double), cmp);
    printf("%-12s median %8.3f  min %8.3f  max %8.3f\n", what, v[n / 2], v[0], v[n - 1]);
}

int main(int argc, char **argv)
{
    if (argc != 3 && argc != 7) {
        fprintf(stderr, "usage: %s A B [X Y W H]\n", argv[0]);
        return 2;
    }
    EvsVideoReader *ra = NULL, *rb = NULL;
    EvsImage *fa = NULL, *fb = NULL, *mask = NULL; /* the frames are the readers' */
    double pts;
    int n = 0, cap = 100000, rc = 1;
    double *ps = malloc(sizeof(double) * cap), *ss = malloc(sizeof(double) * cap);
    double *pr = malloc(sizeof(double) * cap), *sr = malloc(sizeof(double) * cap);
    if (evs_video_open(&ra, argv[1], 0) < 0 || evs_video_open(&rb, argv[2], 0) < 0)
        goto end;
    while (n < cap && evs_video_read(ra, &fa, &pts, EVS_PIX_RGBF) > 0 &&
           evs_video_read(rb, &fb, &pts, EVS_PIX_RGBF) > 0) {
        if (!mask) {
            if (evs_image_alloc(&mask, fa->width, fa->height, EVS_PIX_GRAYF) < 0)
                goto end;
            int x0 = argc == 7 ? atoi(argv[3]) : 0, y0 = argc == 7 ? atoi(argv[4]) : 0;
            int w = argc == 7 ? atoi(argv[5]) : fa->width,
                h = argc == 7 ? atoi(argv[6]) : fa->height;
            for (int y = 0; y < fa->height; y++)
                for (int x = 0; x < fa->width; x++)
                    EVS_IMG_F(mask, x, y, 0) = x >= x0 && x < x0 + w && y >= y0 && y < y0 + h;
        }
        if (evs_eval_image_psnr(&ps[n], fa, fb, NULL) < 0 ||
            evs_eval_image_ssim(&ss[n], fa, fb, NULL) < 0 ||
            evs_eval_image_psnr(&pr[n], fa, fb, mask) < 0 ||
            evs_eval_image_ssim(&sr[n], fa, fb, mask) < 0)
            goto end;
        n++;
    }
    if (!n)
        goto end;
    printf("%d frames\n", n);
    report("PSNR frame", ps, n);
    report("SSIM frame", ss, n);
    report("PSNR rect", pr, n);
    report("SSIM rect", sr, n);
    rc = 0;
end:
    if (rc)
        fprintf(stderr, "bench_compare: %s\n", evs_error_message());
    evs_video_free(&ra);
    evs_video_free(&rb);
    evs_image_free(&mask);
    free(ps), free(ss), free(pr), free(sr);
    return rc;
}
