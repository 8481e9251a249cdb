/* Unit selection (eq. 5) and emphasis (II-E) against an exhaustive search
 * over (c_i, c_{i+1}) pairs with Floyd-Warshall geodesics, on small seeded
 * problems. */
#include "check.h"
#include "evs_synth.h"
#include "geodesic.h" /* private to src/synth; on evs_synth's include path */
#include "select.h"   /* private to src/synth; on evs_synth's include path */
#include "test_synth_fixture.h"

#include <stdint.h>

typedef struct Problem {
    int n, dim, ncls, nph;
    float *x;
    int *node_cls, *off, *cand, *cls;
    double *D; /* all pairs, Floyd-Warshall */
} Problem;

static void problem_make(Problem *p, int n, int dim, int ncls, int nph)
{
    p->n = n, p->dim = dim, p->ncls = ncls, p->nph = nph;
    p->x = malloc(sizeof(float) * n * dim);
    p->node_cls = malloc(sizeof(int) * n);
    p->off = calloc(ncls + 1, sizeof(int));
    p->cand = malloc(sizeof(int) * n);
    p->cls = malloc(sizeof(int) * nph);
    for (int j = 0; j < n; j++) {
        /* class i's points lie around a class centre, like visemes */
        int c = j % ncls;
        p->node_cls[j] = c;
        for (int d = 0; d < dim; d++)
            p->x[j * dim + d] = (float)(3.0 * ((c >> (d % 3)) & 1) + fx_nrand());
    }
    for (int j = 0; j < n; j++)
        p->off[p->node_cls[j] + 1]++;
    for (int c = 0; c < ncls; c++)
        p->off[c + 1] += p->off[c];
    int *fill = calloc(ncls, sizeof(int));
    for (int j = 0; j < n; j++)
        p->cand[p->off[p->node_cls[j]] + fill[p->node_cls[j]]++] = j;
    free(fill);
    for (int i = 0; i < nph; i++)
        p->cls[i] = (int)(fx_urand() * ncls);
    p->D = malloc(sizeof(double) * n * n);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0;
            for (int d = 0; d < dim; d++) {
                double t = p->x[i * dim + d] - p->x[j * dim + d];
                s += t * t;
            }
            p->D[i * n + j] = s; /* beta = 2 */
        }
    for (int k = 0; k < n; k++)
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++)
                if (p->D[i * n + k] + p->D[k * n + j] < p->D[i * n + j])
                    p->D[i * n + j] = p->D[i * n + k] + p->D[k * n + j];
}

static void problem_free(Problem *p)
{
    free(p->x), free(p->node_cls), free(p->off), free(p->cand), free(p->cls), free(p->D);
}

/* Exhaustive: for every c_i enumerate every c_{i+1}, then rank. Returns the
 * cost of the chosen unit in cost[i]. */
static void exhaustive(const Problem *p, double alpha, int *chosen, double *cost)
{
    int n = p->n;
    for (int i = 0; i < p->nph; i++) {
        int c0 = p->off[p->cls[i]], m = p->off[p->cls[i] + 1] - c0, k = 0;
        double *e = malloc(sizeof(double) * m);
        int *who = malloc(sizeof(int) * m);
        for (int a = 0; a < m; a++) {
            int ci = p->cand[c0 + a];
            if (i > 0 && ci == chosen[i - 1] && m > 1)
                continue;
            double best = i + 1 < p->nph ? INFINITY : 0;
            if (i + 1 < p->nph) {
                int n0 = p->off[p->cls[i + 1]], mn = p->off[p->cls[i + 1] + 1] - n0;
                for (int b = 0; b < mn; b++) {
                    double ec =
                        (i > 0 ? p->D[chosen[i - 1] * n + ci] : 0) + p->D[ci * n + p->cand[n0 + b]];
                    best = fmin(best, ec);
                }
            } else {
                best = i > 0 ? p->D[chosen[i - 1] * n + ci] : 0;
            }
            e[k] = best, who[k] = ci, k++;
        }
        /* selection sort by (e, node) */
        for (int a = 0; a < k; a++)
            for (int b = a + 1; b < k; b++)
                if (e[b] < e[a] || (e[b] == e[a] && who[b] < who[a])) {
                    double t = e[a];
                    e[a] = e[b], e[b] = t;
                    int w = who[a];
                    who[a] = who[b], who[b] = w;
                }
        int r = (int)lround(alpha * (k - 1));
        chosen[i] = who[r];
        cost[i] = e[r];
        free(e);
        free(who);
    }
}

int main(void)
{
    fx_seed(0x2545f4914f6cdd1dull);
    double alphas[] = {0, 0.25, 0.5, 0.75, 1};
    int mismatches = 0, trials = 0, rule_bad = 0;
    double len_by_alpha[5] = {0};
    for (int t = 0; t < 30; t++) {
        Problem p;
        problem_make(&p, 36 + t % 7, 3 + t % 3, 3 + t % 4, 5 + t % 6);
        EvsGeoGraph *g = NULL;
        EvsGeoOpts o = {.beta = 2};
        EVS_CHECK(evs_geograph_new(&g, p.x, p.dim, p.n, p.dim, &o) == 0);
        for (int a = 0; a < 5; a++) {
            int got[16], want[16];
            double gc[16], wc[16];
            EVS_CHECK(
                evs_select_units(got, gc, g, p.cls, p.nph, p.off, p.cand, p.ncls, alphas[a]) == 0);
            exhaustive(&p, alphas[a], want, wc);
            {
                int cached[16];
                EvsSelectCache *cache = NULL;
                EVS_CHECK(evs_select_cache_new(&cache, p.ncls) == 0);
                for (int rep = 0; rep < 2; rep++) { /* cold, then warm cache */
                    EVS_CHECK(evs_select_units_cached(cached, NULL, g, p.cls, p.nph, p.off, p.cand,
                                                      p.ncls, alphas[a], cache) == 0);
                    EVS_CHECK(memcmp(cached, got, sizeof(int) * p.nph) == 0);
                }
                evs_select_cache_free(&cache);
                EVS_CHECK(cache == NULL);
                /* lookups in the unit-pair table pick the same units */
                EvsGeoTable *table = NULL;
                EVS_CHECK(evs_geotable_new(&table, g, p.cand, p.off[p.ncls], 2, NULL) == 0);
                EVS_CHECK(evs_select_cache_new(&cache, p.ncls) == 0);
                evs_select_cache_set_table(cache, table);
                EVS_CHECK(evs_select_units_cached(cached, NULL, g, p.cls, p.nph, p.off, p.cand,
                                                  p.ncls, alphas[a], cache) == 0);
                EVS_CHECK(memcmp(cached, got, sizeof(int) * p.nph) == 0);
                evs_select_cache_free(&cache);
                evs_geotable_free(&table);
            }
            trials++;
            for (int i = 0; i < p.nph; i++) {
                /* identical picks, or (with float-cached weights) an exact tie */
                if (got[i] != want[i] && !(fabs(gc[i] - wc[i]) <= 1e-5 * (1 + wc[i]))) {
                    mismatches++;
                    break;
                }
                if (got[i] != want[i])
                    break; /* a tie: later phones legitimately diverge */
            }
            for (int i = 1; i < p.nph; i++)
                len_by_alpha[a] += p.D[got[i - 1] * p.n + got[i]];
            if (a == 0) {
                /* the paper's rule: c_i is the first element of the pair
                 * (c_i, c_{i+1}) minimising E_c = D(c_{i-1},c_i) + D(c_i,c_{i+1}) */
                for (int i = 0; i + 1 < p.nph; i++) {
                    int c0 = p.off[p.cls[i]], m = p.off[p.cls[i] + 1] - c0;
                    int n0 = p.off[p.cls[i + 1]], mn = p.off[p.cls[i + 1] + 1] - n0;
                    double best = INFINITY;
                    for (int x = 0; x < m; x++) {
                        int ci = p.cand[c0 + x];
                        if (i > 0 && ci == got[i - 1] && m > 1)
                            continue;
                        for (int y = 0; y < mn; y++) {
                            double ec = (i > 0 ? p.D[got[i - 1] * p.n + ci] : 0) +
                                        p.D[ci * p.n + p.cand[n0 + y]];
                            best = fmin(best, ec);
                        }
                    }
                    if (!(fabs(gc[i] - best) <= 1e-5 * (1 + best)))
                        rule_bad++;
                }
            }
        }
        /* VWS baseline: nearest to the class mean, by brute force */
        int fixed[8];
        EVS_CHECK(evs_select_fixed(fixed, g, p.off, p.cand, p.ncls) == 0);
        for (int c = 0; c < p.ncls; c++) {
            double mean[8] = {0}, best = INFINITY;
            int m = p.off[c + 1] - p.off[c], who = -1;
            for (int j = 0; j < m; j++)
                for (int d = 0; d < p.dim; d++)
                    mean[d] += p.x[p.cand[p.off[c] + j] * p.dim + d] / m;
            for (int j = 0; j < m; j++) {
                double s = 0;
                for (int d = 0; d < p.dim; d++) {
                    double v = p.x[p.cand[p.off[c] + j] * p.dim + d] - mean[d];
                    s += v * v;
                }
                if (s < best)
                    best = s, who = p.cand[p.off[c] + j];
            }
            EVS_CHECK(fixed[c] == who);
        }
        /* bad input */
        int out[16];
        EVS_CHECK(evs_select_units(out, NULL, g, p.cls, p.nph, p.off, p.cand, p.ncls, 1.5) ==
                  EVS_ERR_RANGE);
        EVS_CHECK(evs_select_units(out, NULL, g, p.cls, p.nph, p.off, p.cand, p.ncls, -0.1) ==
                  EVS_ERR_RANGE);
        EVS_CHECK(evs_select_units(out, NULL, g, p.cls, p.nph, p.off, p.cand, p.ncls, NAN) ==
                  EVS_ERR_RANGE);
        evs_geograph_free(&g);
        problem_free(&p);
    }
    EVS_CHECK_MSG(mismatches == 0, "%d of %d selections differ from exhaustive search", mismatches,
                  trials);
    EVS_CHECK_MSG(rule_bad == 0, "%d alpha-0 picks break the paper's min-pair rule", rule_bad);
    fprintf(stderr, "summed geodesic join cost by alpha: %.1f %.1f %.1f %.1f %.1f\n",
            len_by_alpha[0], len_by_alpha[1], len_by_alpha[2], len_by_alpha[3], len_by_alpha[4]);
    for (int a = 1; a < 5; a++)
        EVS_CHECK(len_by_alpha[a] > len_by_alpha[a - 1]);

    /* a class with no candidates is refused */
    {
        float x[6] = {0, 0, 1, 0, 0, 1};
        int off[3] = {0, 3, 3}, cand[3] = {0, 1, 2}, cls[2] = {0, 1}, out[3];
        EvsGeoGraph *g = NULL;
        EVS_CHECK(evs_geograph_new(&g, x, 2, 3, 2, NULL) == 0);
        EVS_CHECK(evs_select_units(out, NULL, g, cls, 2, off, cand, 2, 0) == EVS_ERR_NOTFOUND);
        /* and a single-candidate class may repeat its only unit */
        int cls2[3] = {0, 0, 0};
        int off2[3] = {0, 1, 3}, cand2[3] = {1, 0, 2};
        EVS_CHECK(evs_select_units(out, NULL, g, cls2, 3, off2, cand2, 2, 0) == 0);
        EVS_CHECK(out[0] == 1 && out[1] == 1 && out[2] == 1);
        evs_geograph_free(&g);
    }
    /* the pose term: of two candidates with equal E the one nearer the
     * target pose is taken, whichever the target; a near-pose candidate
     * with a slightly higher E beats a far one; no term without poses */
    {
        /* phone 0: node 0 (class 0); phone 1: nodes 1 and 2 (class 1), at
         * the same distance from node 0 and from phone 2's node 3 */
        float x[8] = {0, 0, 1, 0, -1, 0, 0, 2};
        int off[4] = {0, 1, 3, 4}, cand[4] = {0, 1, 2, 3}, cls[3] = {0, 1, 2}, out[3];
        float pose[8] = {0, 0, 10, 0, -10, 0, 0, 0}; /* yaw, pitch per node */
        EvsGeoGraph *g = NULL;
        EvsSelector *sel = NULL;
        EVS_CHECK(evs_geograph_new(&g, x, 2, 4, 2, NULL) == 0);
        EVS_CHECK(evs_select_units(out, NULL, g, cls, 3, off, cand, 3, 0) == 0);
        EVS_CHECK_MSG(out[1] == 1, "without a pose the tie goes to the lower node (got %d)",
                      out[1]);
        for (int want = 1; want <= 2; want++) {
            float target[6] = {0, 0, want == 1 ? 9.0f : -9.0f, 0, 0, 0};
            EVS_CHECK(evs_selector_new(&sel, g, cls, 3, off, cand, 3, 0, NULL) == 0);
            EVS_CHECK(evs_selector_set_pose(sel, pose, target, 0.5) == 0);
            for (int i = 0; i < 3; i++)
                EVS_CHECK(evs_selector_next(sel, &out[i], NULL) == i);
            EVS_CHECK_MSG(out[1] == want, "target yaw %+.0f: got node %d, want %d", target[2],
                          out[1], want);
            /* too late once a phone is chosen */
            EVS_CHECK(evs_selector_set_pose(sel, pose, target, 0.5) == EVS_ERR_INVAL);
            evs_selector_free(&sel);
        }
        /* pitch counts the same way */
        float pose_p[8] = {0, 0, 0, -8, 0, 8, 0, 0}, target_p[6] = {0, 0, 0, 6, 0, 0};
        EVS_CHECK(evs_selector_new(&sel, g, cls, 3, off, cand, 3, 0, NULL) == 0);
        EVS_CHECK(evs_selector_set_pose(sel, pose_p, target_p, 0.5) == 0);
        for (int i = 0; i < 3; i++)
            EVS_CHECK(evs_selector_next(sel, &out[i], NULL) == i);
        EVS_CHECK_MSG(out[1] == 2, "target pitch +6: got node %d, want 2", out[1]);
        evs_selector_free(&sel);
        evs_geograph_free(&g);

        /* node 2 a little farther (E 6.42 against 6): without the pose term
         * node 1 wins; 20 degrees off the target costs it the choice */
        float x2[8] = {0, 0, 1, 0, -1.1f, 0, 0, 2};
        float target2[6] = {0, 0, -10, 0, 0, 0};
        EVS_CHECK(evs_geograph_new(&g, x2, 2, 4, 2, NULL) == 0);
        EVS_CHECK(evs_select_units(out, NULL, g, cls, 3, off, cand, 3, 0) == 0);
        EVS_CHECK(out[1] == 1);
        EVS_CHECK(evs_selector_new(&sel, g, cls, 3, off, cand, 3, 0, NULL) == 0);
        EVS_CHECK(evs_selector_set_pose(sel, pose, target2, 0.5) == 0);
        for (int i = 0; i < 3; i++)
            EVS_CHECK(evs_selector_next(sel, &out[i], NULL) == i);
        EVS_CHECK_MSG(out[1] == 2, "near-pose candidate with a slightly higher E: got %d", out[1]);
        evs_selector_free(&sel);
        /* weight 0 turns the term off */
        EVS_CHECK(evs_selector_new(&sel, g, cls, 3, off, cand, 3, 0, NULL) == 0);
        EVS_CHECK(evs_selector_set_pose(sel, pose, target2, 0) == 0);
        for (int i = 0; i < 3; i++)
            EVS_CHECK(evs_selector_next(sel, &out[i], NULL) == i);
        EVS_CHECK(out[1] == 1);
        evs_selector_free(&sel);
        evs_geograph_free(&g);
    }
    /* typical units: phone 1's pool has one unit near its neighbours
     * (node 1, the shortest path: a mouth that hardly moves) and three
     * like one another far from them (mean of the four: x 1.625). All
     * ranked, alpha 0 takes node 1 and alpha 1 the farthest, node 4; the
     * typical half (nodes 2, 3) gives node 2 at alpha 0 and node 3 at 1. */
    {
        float x[12] = {0, 0, 0.2f, 0, 2, 0, 2.1f, 0, 2.2f, 0, 0, 0.1f};
        int off[4] = {0, 1, 5, 6}, cand[6] = {0, 1, 2, 3, 4, 5}, cls[3] = {0, 1, 2}, out[3];
        EvsGeoGraph *g = NULL;
        EvsSelector *sel = NULL;
        EVS_CHECK(evs_geograph_new(&g, x, 2, 6, 2, NULL) == 0);
        const struct {
            double frac, alpha;
            int want;
        } cases[] = {{1, 0, 1}, {1, 1, 4}, {0.5, 0, 2}, {0.5, 1, 3}, {0.75, 1, 4}, {0.01, 1, 3}};
        for (int k = 0; k < (int)(sizeof(cases) / sizeof(cases[0])); k++) {
            EVS_CHECK(evs_selector_new(&sel, g, cls, 3, off, cand, 3, cases[k].alpha, NULL) == 0);
            EVS_CHECK(evs_selector_set_typical(sel, cases[k].frac) == 0);
            for (int i = 0; i < 3; i++)
                EVS_CHECK(evs_selector_next(sel, &out[i], NULL) == i);
            EVS_CHECK_MSG(out[1] == cases[k].want, "typical %g, alpha %g: got node %d, want %d",
                          cases[k].frac, cases[k].alpha, out[1], cases[k].want);
            EVS_CHECK(evs_selector_set_typical(sel, 0.5) == EVS_ERR_INVAL);
            evs_selector_free(&sel);
        }
        EVS_CHECK(evs_selector_new(&sel, g, cls, 3, off, cand, 3, 0, NULL) == 0);
        EVS_CHECK(evs_selector_set_typical(sel, 0) == EVS_ERR_RANGE);
        EVS_CHECK(evs_selector_set_typical(sel, 1.5) == EVS_ERR_RANGE);
        evs_selector_free(&sel);
        evs_geograph_free(&g);
    }
    return EVS_CHECK_DONE();
}
