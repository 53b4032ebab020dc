/* The control laws of the paper, one sampled step at a time, in plain C99 (no FMI here).
 *
 * The same arithmetic, in the same order, as the Numba kernels of controller/laws/_kernels.py
 * and the fuzzy evaluator of controller/fuzzy/fast.py, so that a step gives the same doubles:
 * Spong's robust law (eq. 36, 37), the proposed adaptive law (eq. 8, 13, 14) and its gains
 * from a fuzzy scheduler given as data, Table 1 by default (docs/paper.md §4, §5, §7). */
#ifndef ARM_CONTROLLER_LAW_H
#define ARM_CONTROLLER_LAW_H

/* The laws, robust terms and friction gains the C code computes (model.c maps the registry's names to these). */
#define LAW_ROBUST 0
#define LAW_ADAPTIVE 1
#define LAW_FUZZY 2
#define FORM_NORM 0
#define FORM_ELEMENTWISE 1
#define FRICTION_EQ13 0
#define FRICTION_EQ21 1

#include "variables.h"  /* SIG_*: the logged signals; FUZZY_SETS, FUZZY_INPUTS, FUZZY_OUTPUTS */

typedef struct {
    int law;               /* LAW_ROBUST, LAW_ADAPTIVE or LAW_FUZZY */
    double Lambda[2], K[2];
    double pi0[6], rho[6];
    double rho_norm;       /* ||rho||, computed once by the caller */
    double eps_p[6];       /* per element; the norm form uses eps_p[0] */
    double eps_d;
    double g;
    double period;         /* control period T = communication step */
    int form;              /* FORM_NORM or FORM_ELEMENTWISE: the robust term (eq. 37) */
    int friction_gain;     /* FRICTION_EQ13: beta^2 alpha (eq. 13), FRICTION_EQ21: beta^2 alpha^2 (eq. 21) */
    /* fixed gains of the adaptive law */
    double alpha, beta, lambda, b1;
    /* the fuzzy scheduler, in the layout of controller/fuzzy/fast.py's pack_scale: output set
     * per (e1 set, e2 set, output), 0-based; per input its lo and segment width; per output its
     * lo, segment width, whether its centres are evenly spaced (then the centroid is taken in
     * units of the common width, else over each segment's own) and its centres; grid cells per
     * output segment (0: the exact centroid) */
    int rules[FUZZY_SETS][FUZZY_SETS][FUZZY_OUTPUTS];
    double in_lo[FUZZY_INPUTS], in_width[FUZZY_INPUTS];
    double out_lo[FUZZY_OUTPUTS], out_width[FUZZY_OUTPUTS];
    int out_even[FUZZY_OUTPUTS];
    double out_centres[FUZZY_OUTPUTS][FUZZY_SETS];
    int out_cells[FUZZY_OUTPUTS];
    int steps_per_schedule; /* re-evaluate the fuzzy gains every N control steps (N >= 1) */
} LawParameters;

/* The law's sampled state x_k, the gains held since the last scheduler evaluation and k. */
typedef struct {
    double x[3];           /* integral sigma1, integral sigma2, omega_hat */
    double held_gains[4];  /* alpha, beta, lambda, b1 of the last evaluation */
    long step_index;       /* k */
} LawState;

/* What step k gives from (q, dq) at t_k: the torque, the logged signals (NaN where the law has
 * none) and dx/dt, which law_commit applies. Computing it changes nothing, so an importer may
 * set the inputs and read the outputs any number of times within a step. */
typedef struct {
    double tau[2];
    double signals[SIG_COUNT];  /* by the names of controller/signals.py: signals[SIG_e1] */
    double dx[3];
} LawOutputs;

/* Desired trajectory sample: qd, qd', qd'' per joint. */
typedef struct {
    double q[2], dq[2], ddq[2];
} Desired;

void law_reset(const LawParameters *p, LawState *s);

/* Step k from measured (q, dq) and the desired sample at t_k: the torque to hold over
 * [t_k, t_k + T) and the signals, from the state x_k. 0, or -1 for a law or form without C code
 * (out is then undefined). Outputs are not checked for finiteness here (model.c does). */
int law_evaluate(const LawParameters *p, const LawState *s, const double q[2], const double dq[2],
                 const Desired *d, LawOutputs *out);

/* End of step k: x_{k+1} = x_k + T dx/dt (forward Euler), the gains used are held, k + 1.
 * 0; or, when a component of x_{k+1} would not be finite, its index + 1 and s is left unchanged. */
int law_commit(const LawParameters *p, LawState *s, const LawOutputs *out);

/* (alpha, beta, lambda, b1) of the fuzzy scheduler for errors (e1, e2). */
void fuzzy_gains(const LawParameters *p, double e1, double e2, double out[4]);

/* Whether 8 centres are c0 + k (c7 - c0) / 7 to 1e-12 of c7 - c0: controller/fuzzy/scheduler_file.py's
 * evenly_spaced, the same operations. */
int fuzzy_evenly_spaced(const double c[FUZZY_SETS]);

#endif
