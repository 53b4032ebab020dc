/* Fixed-step classic RK4 over one communication step (contracts.md section 1). */
#ifndef TWOLINKARM_INTEGRATOR_H
#define TWOLINKARM_INTEGRATOR_H

#include <stddef.h>
#include "model.h"

/* Number of equal sub-steps for a communication step h: the least n >= 1 with h / n <= h_max. */
long integrator_substeps(double h, double h_max);

/* Advance the state from t_start over h (> 0) with the inputs held, in equal RK4 sub-steps of
 * at most h_max; sub-step k starts at t_start + k h / n, the last ends at exactly t_start + h.
 * The outputs are then those of the final state at the final time.
 * Returns 0; or -1 when the state became non-finite: the state and time are left at the last
 * finite sub-step and msg says where it happened. */
int integrator_advance(Model *m, double t_start, double h, char *msg, size_t msg_size);

#endif
