/* Visual unit selection (paper II-D, eq. 5) with emphatic control (II-E).
 * Private to the synth family.
 *
 *   // candidates of class c: cand[cand_off[c] .. cand_off[c+1]) (graph nodes)
 *   int chosen[nphones];
 *   evs_select_units(chosen, NULL, g, cls, nphones, cand_off, cand, nclasses, 0.5);
 */
#ifndef EVS_SYNTH_SELECT_H
#define EVS_SYNTH_SELECT_H

#include "geodesic.h"

/** Pick one real unit per phone. For phone i, with c_{i-1} already chosen,
 *  every candidate c of class cls[i] gets the cost
 *      E(c) = D(c_{i-1}, c) + min over c' of class cls[i+1] of D(c, c')
 *  (eq. 5 minimised over c_{i+1}: the Viterbi pass with a traceback of two);
 *  the candidates are ranked by E and the one at rank round(alpha (m - 1))
 *  of the m candidates is taken (alpha 0: first order statistic, the
 *  paper's rule; 1: the largest). The first phone has no D(c_{i-1}, .)
 *  term and the last no lookahead term. The unit chosen for phone i-1 is
 *  not a candidate for phone i when its class has another one, since
 *  repeating it would freeze the mouth.
 *  @param g geodesic graph over the model's frames
 *  @param cls viseme class of each phone (0 <= cls < nclasses)
 *  @param cand_off,cand CSR lists of candidate nodes per class; every class
 *         used by @p cls must have at least one
 *  @param alpha emphasis in [0, 1]
 *  @param chosen nphones nodes out
 *  @param cost nphones doubles out or NULL: E of the chosen unit
 *  @return 0 or a negative code (EVS_ERR_RANGE for alpha, EVS_ERR_NOTFOUND
 *          for a class without candidates). */
int evs_select_units(int *chosen, double *cost, const EvsGeoGraph *g, const int *cls, int nphones,
                     const int *cand_off, const int *cand, int nclasses, double alpha);

/** Distances from each class's candidate set to every node (the lookahead
 *  term of eq. 5 depends only on the next phone's class), filled on first
 *  use and reused across phones, sentences and alphas of one graph. */
typedef struct EvsSelectCache EvsSelectCache;
/** @param nclasses class count @return 0 or EVS_ERR_NOMEM. */
int evs_select_cache_new(EvsSelectCache **out, int nclasses);
/** Free; sets *self to NULL. */
void evs_select_cache_free(EvsSelectCache **self);
/** Make room for classes up to @p nclasses (kept distances stay valid).
 *  @return 0 or EVS_ERR_NOMEM. */
int evs_select_cache_grow(EvsSelectCache *self, int nclasses);
/** Forget every distance (to bound memory); the class count is kept. */
void evs_select_cache_clear(EvsSelectCache *self);
/** Answer queries whose nodes all have rows in @p table by lookup (the
 *  same distances as Dijkstra, see evs_geotable_new); NULL: Dijkstra only.
 *  The table is borrowed and must outlive the cache's use. */
void evs_select_cache_set_table(EvsSelectCache *self, const EvsGeoTable *table);
/** evs_select_units with a cache (may be NULL), same arguments otherwise.
 *  @return 0 or a negative code. */
int evs_select_units_cached(int *chosen, double *cost, const EvsGeoGraph *g, const int *cls,
                            int nphones, const int *cand_off, const int *cand, int nclasses,
                            double alpha, EvsSelectCache *cache);

/** The same selection one phone at a time, for rendering that starts
 *  before the sentence is planned (and, later, phones that arrive live):
 *  phone i needs only c_{i-1} and the class of phone i+1.
 *  The arrays (@p cls, @p cand_off, @p cand) and @p cache are borrowed. */
typedef struct EvsSelector EvsSelector;
/** @return 0 or a negative code, as evs_select_units. */
int evs_selector_new(EvsSelector **out, const EvsGeoGraph *g, const int *cls, int nphones,
                     const int *cand_off, const int *cand, int nclasses, double alpha,
                     EvsSelectCache *cache);
/* Pose differences, in degrees, that cost the selection weight times the
 * phone's median E (see evs_selector_set_pose). */
#define EVS_SYNTH_POSE_SCALE 5.0

/** Prefer candidates near a target head pose: before the first phone,
 *  every candidate c of phone i gets
 *      E(c) += weight * median_j E(c_j) * |pose(c) - target_i|^2 / EVS_SYNTH_POSE_SCALE^2
 *  (median over phone i's candidates, so the weight does not depend on the
 *  scale of the model's mouth vectors) before the ranking.
 *  @param node_pose yaw, pitch (degrees) per graph node, borrowed (must
 *         outlive the selector); NULL: no pose term; @p weight 0: no term
 *         either, but evs_selector_stats reports the pose distance
 *  @param target yaw, pitch per phone (copied)
 *  @return 0, EVS_ERR_INVAL once a phone is chosen, or EVS_ERR_NOMEM. */
int evs_selector_set_pose(EvsSelector *self, const float *node_pose, const float *target,
                          double weight);
/** Of the units chosen so far: their mean E without the pose term, and
 *  their mean distance to the target pose in degrees (NaN without one). */
/* Restricts each phone's candidates to the fraction @p fraction (in (0, 1];
 * 1: all, the paper's set) of its pool's units nearest the pool's mean
 * mouth, at least 2, before the alpha order statistic of E is taken. */
int evs_selector_set_typical(EvsSelector *self, double fraction);

void evs_selector_stats(const EvsSelector *self, double *mean_e, double *mean_dpose);
/** Choose the next phone's unit. @param unit node out @param cost its E, or NULL
 *  @return the phone's index, or a negative code (EVS_ERR_INVAL once all
 *          are chosen). */
int evs_selector_next(EvsSelector *self, int *unit, double *cost);
/** Free; sets *self to NULL. */
void evs_selector_free(EvsSelector **self);

/** The VWS baseline (--no-selection): one fixed unit per class, the
 *  candidate nearest (Euclidean) to the mean of its class's candidates.
 *  @param fixed nclasses nodes out (-1 for a class without candidates)
 *  @return 0 or a negative code. */
int evs_select_fixed(int *fixed, const EvsGeoGraph *g, const int *cand_off, const int *cand,
                     int nclasses);

#endif
