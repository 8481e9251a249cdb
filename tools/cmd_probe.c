/* `evs probe FILE...`: container, streams, exact frame count, fps (with a
 * variable-frame-rate flag), resolution, pixel format, audio format. */
#include "evs_cli.h"
#include "evs_media.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static EvsOption opts[] = {{NULL}};
static const EvsCommandSpec spec = {
    "probe", "FILE...", "describe a video, audio file or image sequence", opts, 1, -1};

static void print_info(const char *path, const EvsMediaInfo *m)
{
    printf("file: %s\n", path);
    printf("container: %s\n", m->container);
    printf("duration: %.3f s\n", m->duration);
    printf("streams: %d\n", m->nstreams);
    if (m->has_video) {
        printf("video: %s\n", m->vcodec);
        printf("resolution: %dx%d\n", m->width, m->height);
        if (m->rotation)
            printf("rotation: %d (frames are turned %d degrees clockwise for display)\n",
                   m->rotation, m->rotation);
        printf("pix_fmt: %s\n", m->pix_fmt);
        printf("fps: %.10g%s\n", m->fps, m->vfr ? " (variable frame rate)" : "");
        printf("frames: %lld\n", (long long)m->nframes);
    } else {
        printf("video: none\n");
    }
    if (m->has_audio) {
        printf("audio: %s\n", m->acodec);
        printf("audio_rate: %d Hz\n", m->audio_rate);
        printf("audio_channels: %d\n", m->audio_channels);
    } else {
        printf("audio: none\n");
    }
}

/* Every file is described, bad ones included: each bad file gets its one
 * `evs:` line (the last one printed by main), and the exit status is 1. */
static int run(int argc, char **argv)
{
    const char **pos = NULL;
    int npos = 0, rc = evs_cli_parse(&spec, argc, argv, &pos, &npos), bad = 0, shown = 0;
    char last[1024] = "";
    if (rc != 0)
        goto end;
    for (int i = 0; i < npos; i++) {
        EvsMediaInfo m;
        int r = evs_media_probe(&m, pos[i]);
        if (r < 0) {
            if (last[0])
                fprintf(stderr, "evs: %s\n", last);
            const char *msg = evs_error_message();
            snprintf(last, sizeof(last), "%s", msg ? msg : evs_strerror(r));
            evs_error_clear();
            bad = r;
            continue;
        }
        if (shown++)
            printf("\n");
        print_info(pos[i], &m);
    }
    if (bad) {
        fflush(stdout);
        char *sep = strstr(last, ": ");
        if (sep)
            *sep = 0;
        rc = evs_fail(bad, sep ? last : "probe", "%s", sep ? sep + 2 : last);
    }
end:
    free(pos);
    return rc;
}

const EvsCommand evs_cmd_probe = {"probe", "describe a video, audio file or image sequence", run};
