/* Private to the synth family: the membrane (harmonic) interpolation that a
 * gradient-domain paste needs (Pérez et al., "Poisson Image Editing", 2003).
 * A seamless paste of src into dst over a region O is f = src + h, h
 * harmonic in O with h = dst - src on O's border: the colour difference at
 * the border spread smoothly inside. It is solved by multigrid, so its cost
 * is a few passes over the region rather than OpenCV seamlessClone's
 * transforms of the whole bounding box.
 *
 *   EvsMembrane *mb = NULL;
 *   evs__membrane_new(&mb);
 *   // v: w x h pixels of 3 floats; mask: w x h bytes, nonzero = in O
 *   // (never on the grid's border); v holds dst - src at O's border
 *   evs__membrane_solve(mb, v, w, h, 3, mask);   // v inside O: h
 *   evs__membrane_free(&mb);
 *
 *   EvsMembranePlan *pl = NULL;                  // a mask used again and again
 *   evs__membrane_plan_new(&pl, w, h, mask);
 *   evs__membrane_solve_plan(mb, pl, v, 3);      // the same as above
 */
#ifndef EVS_SYNTH_POISSON_H
#define EVS_SYNTH_POISSON_H

#include <stdint.h>

typedef struct EvsMembrane EvsMembrane;

/** Scratch for membrane solves, kept between calls. @return 0 or < 0. */
int evs__membrane_new(EvsMembrane **out);
void evs__membrane_free(EvsMembrane **self);

/** Membrane interpolation on a @p w x @p h grid of @p nch floats a pixel
 *  (row-major, no padding): the pixels where @p mask is nonzero are
 *  unknown; the others are fixed (only those 4-adjacent to an unknown are
 *  read). On return each unknown pixel holds the discrete harmonic
 *  interpolation of the fixed values (5-point Laplacian zero), to a small
 *  fraction of their range. Unknowns on the grid border are taken as fixed.
 *  @param nch 1 to 4 @return 0 or < 0. */
int evs__membrane_solve(EvsMembrane *self, float *v, int w, int h, int nch, const uint8_t *mask);

/* The layout a mask gives the solve (its levels and their unknowns), made
 * once for a mask that recurs: the carrier paste's masks repeat with the
 * carrier frames, and remaking it was as costly as the smoothing. */
typedef struct EvsMembranePlan EvsMembranePlan;

/** The plan of a @p w x @p h mask (as evs__membrane_solve's).
 *  @return 0 or < 0. */
int evs__membrane_plan_new(EvsMembranePlan **out, int w, int h, const uint8_t *mask);
/** Make @p self the plan of another mask (its memory reused).
 *  @return 0 or < 0. */
int evs__membrane_plan_set(EvsMembranePlan *self, int w, int h, const uint8_t *mask);
void evs__membrane_plan_free(EvsMembranePlan **self);
/** evs__membrane_solve of the mask @p plan was made from (borrowed), with
 *  the same result. @return 0 or < 0. */
int evs__membrane_solve_plan(EvsMembrane *self, const EvsMembranePlan *plan, float *v, int nch);

/** The same solved to convergence by plain Gauss-Seidel: slow, for tests.
 *  @return the number of sweeps, or < 0. */
int evs__membrane_solve_exact(float *v, int w, int h, int nch, const uint8_t *mask);

#endif
