/* Minimal raster drawing on RGB24 images for the report plots (GA fitness,
 * tracking residuals, eval curves, contact sheets): clipped pixels, filled
 * discs and Bresenham lines with a square or round pen, solid or dashed. */
#include "evs_core.h"

#include <math.h>
#include <stdlib.h>

void evs_draw_pixel(EvsImage *img, int x, int y, const uint8_t rgb[3])
{
    if (img->fmt != EVS_PIX_RGB24 || x < 0 || y < 0 || x >= img->width || y >= img->height)
        return;
    for (int c = 0; c < 3; c++)
        EVS_IMG_U8(img, x, y, c) = rgb[c];
}

/* Pens put at each step of the line walk; `size` is the square's side or
 * the disc's radius. */
typedef void (*Pen)(EvsImage *img, int x, int y, int size, const uint8_t rgb[3]);

static void pen_square(EvsImage *img, int x, int y, int size, const uint8_t rgb[3])
{
    for (int j = 0; j < size; j++)
        for (int i = 0; i < size; i++)
            evs_draw_pixel(img, x + i, y + j, rgb);
}

static void pen_disc(EvsImage *img, int x, int y, int r, const uint8_t rgb[3])
{
    for (int dy = -r; dy <= r; dy++)
        for (int dx = -r; dx <= r; dx++)
            if (dx * dx + dy * dy <= r * r)
                evs_draw_pixel(img, x + dx, y + dy, rgb);
}

/* A pen wider than any report image is a caller's slip; bounding it keeps a
 * garbage size from spinning through billions of clipped pixels. */
static int pen_size(int size, int lo)
{
    return size < lo ? lo : size > 256 ? 256 : size;
}

static void walk(EvsImage *img, double x0d, double y0d, double x1d, double y1d,
                 const uint8_t rgb[3], Pen pen, int size, int dash)
{
    int x0 = (int)lround(x0d), y0 = (int)lround(y0d), x1 = (int)lround(x1d), y1 = (int)lround(y1d);
    int dx = abs(x1 - x0), sx = x0 < x1 ? 1 : -1, dy = -abs(y1 - y0), sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    /* The step bound keeps a NaN-born huge coordinate from looping for ever. */
    for (int step = 0; step <= 1 << 16; step++) {
        if (dash <= 0 || (step / dash) % 2 == 0)
            pen(img, x0, y0, size, rgb);
        if (x0 == x1 && y0 == y1)
            break;
        int e2 = 2 * err;
        if (e2 >= dy) {
            err += dy;
            x0 += sx;
        }
        if (e2 <= dx) {
            err += dx;
            y0 += sy;
        }
    }
}

void evs_draw_line(EvsImage *img, double x0, double y0, double x1, double y1, const uint8_t rgb[3],
                   int pen)
{
    walk(img, x0, y0, x1, y1, rgb, pen_square, pen_size(pen, 1), 0);
}

void evs_draw_line_round(EvsImage *img, double x0, double y0, double x1, double y1,
                         const uint8_t rgb[3], int radius, int dash)
{
    walk(img, x0, y0, x1, y1, rgb, pen_disc, pen_size(radius, 0), dash);
}

void evs_draw_disc(EvsImage *img, double x, double y, int radius, const uint8_t rgb[3])
{
    pen_disc(img, (int)lround(x), (int)lround(y), pen_size(radius, 0), rgb);
}
