/* Fixed-step classic RK4 over one communication step (docs/fmu-variables.md). */
#ifndef TWOLINKARM_INTEGRATOR_H
#define TWOLINKARM_INTEGRATOR_H

#include <stddef.h>
#include "model.h"

/* A communication step takes at most this many sub-steps (at the default h_max = 1e-4 s, a step of 27.8 hours):
 * a longer one is refused before anything changes, rather than computed for hours or, for h = 1e300, forever. */
#define MAX_SUBSTEPS 1e9

/* Number of equal sub-steps for a communication step h: the least n >= 1 with h / n <= h_max;
 * 0 when that is more than MAX_SUBSTEPS. */
long integrator_substeps(double h, double h_max);

/* model_do_step (model.h) is defined in integrator.c: it advances the state from t_start over
 * h (> 0) with the inputs held, in equal RK4 sub-steps of at most h_max; sub-step k starts at
 * t_start + k h / n, the last ends at exactly t_start + h. A step of more than MAX_SUBSTEPS
 * sub-steps is refused with the state unchanged. */

#endif
