/* `evs eval`: objective hold-out evaluation of a personal model against real
 * video: resynthesis scores, lip-sync discrimination, emphasis,
 * realism proxies and the paper's baselines side by side. */
#include "evs_cli.h"
#include "evs_app.h"

#include <stdlib.h>

static int run(int argc, char **argv)
{
    EvsEvalOpts o;
    evs_app_eval_opts_default(&o);
    const char *alphas = NULL;
    EvsOption opts[] = {
        {"output", 'o', EVS_OPT_STRING, &o.outdir, "DIR",
         "report directory (report.json, report.md, PNG plots)", 0, 0, 0},
        {"labels", 'l', EVS_OPT_STRING, &o.labels, "FILE|DIR",
         "labels of the held-out clips, matched by base name (word-level GRID labels are "
         "aligned to phones)",
         0, 0, 0},
        {"alpha", 'a', EVS_OPT_STRING, &alphas, "LIST",
         "emphasis values of the full method, each in [0,1] (default 0,0.2,0.5,0.8,1)", 0, 0, 0},
        {"mismatches", 0, EVS_OPT_INT, &o.mismatches, "N",
         "other sentences' labels per clip for lip-sync discrimination (default 1)", 0, 8, 0},
        {"max-residual", 0, EVS_OPT_DOUBLE, &o.max_residual, "R",
         "registration check: largest RMS texture residual off the model (default 0.045; "
         "other people score above it)",
         0, 1, 0},
        {"pose-weight", 0, EVS_OPT_DOUBLE, &o.pose_weight, "W",
         "weight of the head-pose term of unit selection in every system (default 0.5)", 0.001,
         1000, 0},
        {"no-pose", 0, EVS_OPT_FLAG, &o.no_pose, NULL, "ablation: no head-pose term in any system",
         0, 0, 0},
        {"typical", 0, EVS_OPT_DOUBLE, &o.typical, "F",
         "fraction of each phone context's units, nearest its mean mouth, that every system's "
         "selection ranks (default 0.5; 1: all)",
         0.01, 1, 0},
        {"no-typical", 0, EVS_OPT_FLAG, &o.no_typical, NULL,
         "ablation: every system ranks all units of the phone context, as the paper", 0, 0, 0},
        {NULL, 0, 0, NULL, NULL, NULL, 0, 0, 0},
    };
    const EvsCommandSpec spec = {"eval",
                                 "MODEL VIDEO...",
                                 "score a model on held-out real clips against the paper's "
                                 "baselines",
                                 opts,
                                 2,
                                 -1};
    const char **pos = NULL;
    int npos = 0, rc;
    if ((rc = evs_cli_parse(&spec, argc, argv, &pos, &npos)) != 0)
        goto end;
    if (alphas && (rc = evs_app_eval_alphas_parse(&o, alphas)) < 0)
        goto end;
    rc = evs_app_eval_run(pos[0], pos + 1, npos - 1, &o);
end:
    free(pos);
    return rc;
}

const EvsCommand evs_cmd_eval = {"eval",
                                 "score a model on held-out clips (baselines, lip-sync, "
                                 "emphasis, realism)",
                                 run};
