/* Fixed-step classic RK4 over one communication step (docs/fmu-variables.md). */
#ifndef TWOLINKARM_INTEGRATOR_H
#define TWOLINKARM_INTEGRATOR_H

#include <stddef.h>
#include "model.h"

/* Number of equal sub-steps for a communication step h: the least n >= 1 with h / n <= h_max. */
long integrator_substeps(double h, double h_max);

/* model_do_step (model.h) is defined in integrator.c: it advances the state from t_start over
 * h (> 0) with the inputs held, in equal RK4 sub-steps of at most h_max; sub-step k starts at
 * t_start + k h / n, the last ends at exactly t_start + h. */

#endif
