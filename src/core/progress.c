/* Terminal progress bar; invisible in pipes and under --quiet. */
#include "evs_core.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

struct EvsProgress {
    char label[48];
    int64_t total, done;
    int active;
    double last_draw, t0;
};

double evs_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

EvsProgress *evs_progress_new(const char *label, int64_t total)
{
    EvsProgress *p = calloc(1, sizeof(*p));
    if (!p)
        return NULL;
    snprintf(p->label, sizeof(p->label), "%s", label ? label : "");
    p->total = total;
    p->active = isatty(STDERR_FILENO) && evs_log_level() >= EVS_LOG_NORMAL;
    p->t0 = evs_seconds();
    p->last_draw = -1;
    return p;
}

static void draw(EvsProgress *p)
{
    const int width = 30;
    if (p->total > 0) {
        double f = (double)p->done / (double)p->total;
        if (f > 1)
            f = 1;
        int fill = (int)(f * width);
        char bar[64];
        for (int i = 0; i < width; i++)
            bar[i] = i < fill ? '#' : '.';
        bar[width] = 0;
        fprintf(stderr, "\r%-20s [%s] %3d%% %lld/%lld", p->label, bar, (int)(f * 100),
                (long long)p->done, (long long)p->total);
    } else {
        fprintf(stderr, "\r%-20s %lld", p->label, (long long)p->done);
    }
    fflush(stderr);
}

void evs_progress_update(EvsProgress *p, int64_t done)
{
    if (!p)
        return;
    p->done = done;
    if (!p->active)
        return;
    double t = evs_seconds();
    if (p->last_draw >= 0 && t - p->last_draw < 0.1 && done != p->total)
        return;
    p->last_draw = t;
    draw(p);
}

void evs_progress_free(EvsProgress **pp)
{
    if (!pp || !*pp)
        return;
    if ((*pp)->active && (*pp)->last_draw >= 0)
        fprintf(stderr, "\r\033[K");
    free(*pp);
    *pp = NULL;
}
