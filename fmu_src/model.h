/* The two-link arm of docs/paper.md §1: variables, parameter checks and the equations of motion.
 * Knows nothing about FMI; both wrappers call only this API and the integrator's. */
#ifndef TWOLINKARM_MODEL_H
#define TWOLINKARM_MODEL_H

#include <stddef.h>
#include "config.h"

typedef struct {
    /* inputs, held constant over a communication step */
    double tau[2], d_ext[2];
    /* state: joint angles and velocities */
    double q[2], dq[2];
    /* outputs computed from the state, the inputs and the time */
    double ddq[2], tau_f[2], tau_d[2];
    /* what the controller measures (docs/fmu.md#the-measurement): made at each Co-Simulation communication
     * point by model_measure, the state itself in Model Exchange */
    double q_measured[2], dq_measured[2];
    /* parameters (docs/fmu-variables.md) */
    double m1, m2, l1, l2, lc1, lc2, I1, I2, g, m_load;
    double fv[2], fc[2], fs[2], v_s, v_t;
    double d_c[2], d_a[2], d_w[2], d_b[2], d_v[2];
    double q_start[2], dq_start[2];
    double h_max;
    double q_noise_std, dq_noise_std, q_resolution, dq_resolution;
    int noise_seed, measurement_delay;  /* Integer parameters */
    double tau_max[2];
    /* derived at initialisation: the parameter vector pi of docs/paper.md §1, payload folded */
    double pi[6];
    int has_stribeck;   /* some fc or fs is non-zero: the smoothed sign term must be evaluated */
    int has_sines;      /* some d_a or d_b is non-zero: the sine terms must be evaluated */
    int saturates;      /* some tau_max is non-zero: the torque the arm feels is clipped */
    int measures;       /* noise, quantisation or delay: the measured outputs differ from the state */
    int sampled;        /* Co-Simulation: the measured outputs are made at communication points (model_measure);
                         * else (Model Exchange) they are the state */
    /* The measurement's state, saved and restored with the FMU state: the communication step's index since
     * initialisation and the measurements of the last MAX_MEASUREMENT_DELAY + 1 steps (step k in slot k mod the
     * length), q1, q2, dq1, dq2 each. */
    long long measurement_step;
    double measurements[MAX_MEASUREMENT_DELAY + 1][4];
    double time;
    int initialized;    /* model_initialize ran: pi is valid */
    int outputs_valid;  /* 0 after an input or the state changed; outputs are recomputed on demand */
    /* One-entry caches of pure functions, keyed by their exact arguments (bit for bit), so a hit
     * changes no number: a step's outputs and the next step's first RK4 stage evaluate the same
     * angles, and the sine terms at the same time. Filled after initialisation only. */
    struct { double q[2], cs[4]; int valid; } angles;        /* cos q1, sin q1, cos q2, sin q2 */
    struct { double t, sines[2]; int valid; } disturbance;   /* the sine terms of each joint */
    struct { double h, h_max; long n; int valid; } substeps;
} Model;

typedef enum { VAR_INDEPENDENT, VAR_INPUT, VAR_OUTPUT, VAR_PARAMETER } VariableKind;
typedef enum { TYPE_REAL, TYPE_INTEGER } VariableType;

/* The start values of fmu_src/variables.py; the time is 0 and everything else 0. */
void model_set_defaults(Model *m);

/* Name and kind of a value reference; NULL / -1 when vr is unknown. */
const char *model_variable_name(unsigned int vr);
int model_variable_kind(unsigned int vr);
/* TYPE_REAL or TYPE_INTEGER; -1 when vr is unknown. */
int model_variable_type(unsigned int vr);

/* Read or write one variable; return 0, or -1 with the reason in msg for an unknown value reference or a
 * write to an output or the time. Writes do not check the value (see model_check_parameters): a non-finite
 * input ends the next step with an error (model_do_step). */
int model_get(Model *m, unsigned int vr, double *value, char *msg, size_t msg_size);
int model_set(Model *m, unsigned int vr, double value, char *msg, size_t msg_size);
/* The same for an Integer variable (model_get and model_set refuse one, these refuse a Real one). */
int model_get_integer(Model *m, unsigned int vr, int *value, char *msg, size_t msg_size);
int model_set_integer(Model *m, unsigned int vr, int value, char *msg, size_t msg_size);

/* Check every parameter; on the first bad one write "name = value: reason" into msg and return -1. */
int model_check_parameters(const Model *m, char *msg, size_t msg_size);

/* After a successful check: fold the payload, set the state to the start values at time t0. */
void model_initialize(Model *m, double t0);

/* Disturbance torque at time t, built-in plus external input (docs/fmu-variables.md). */
void model_disturbance(Model *m, double t, double d[2]);

/* Equations of motion, eq. (1): ddq = M^-1 (tau - C dq - G - f - d), for the state
 * x = (q1, q2, dq1, dq2) and the disturbance d. Writes ddq, and tau_f when not NULL. */
void model_accelerations(Model *m, const double x[4], const double d[2], double ddq[2], double tau_f[2]);

/* One communication step [t_start, t_start + h] with the inputs held (integrator.c). The outputs
 * are then those of the final state at the final time. Returns 0; or -1 when the state became
 * non-finite: the state and time are left at the last finite sub-step and msg says where. */
int model_do_step(Model *m, double t_start, double h, char *msg, size_t msg_size);

/* Recompute ddq, tau_f and tau_d from the current state, inputs and time (and, when not sampled, the measured
 * outputs: the state). */
void model_update_outputs(Model *m);

/* Co-Simulation: the measurement of the communication point just reached (the end of initialisation: step 0;
 * each successful step: the next one), docs/fmu.md#the-measurement. */
void model_measure(Model *m, int first);

/* Model Exchange: the importer's solver integrates the state x (NUMBER_OF_STATES values, in the order of
 * state_vrs of variable_table.h: q1, q2, dq1, dq2) with the derivatives eq. (1) gives at the time it sets. */
void model_get_states(Model *m, double x[]);
void model_set_states(Model *m, const double x[]);
void model_set_time(Model *m, double t);
/* dx/dt at the current state, inputs and time; -1 when it is not finite, msg saying where. */
int model_get_derivatives(Model *m, double dx[], char *msg, size_t msg_size);

#endif
