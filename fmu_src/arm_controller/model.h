/* The controller FMU's model: the paper's laws as a sampled controller whose outputs at t_k are a
 * direct feedthrough of the measurements set at t_k, and whose doStep(t_k, T) ends step k. After
 * the step the outputs stay the response to that measurement until a new one is set, so an
 * engine that exchanges values only after stepping every FMU (Jacobi) applies the torque of t_k
 * over the next period: one period of delay, not a torque mixed from two instants.
 * Knows nothing about FMI; both wrappers call only this API. */
#ifndef ARM_CONTROLLER_MODEL_H
#define ARM_CONTROLLER_MODEL_H

#include <stddef.h>
#include "config.h"
#include "law.h"

typedef struct {
    /* inputs: the measured joint state at t_k */
    double q[2], dq[2];
    /* parameters, named as the scenario keys they are (variables.h) */
    Parameters parameters;
    /* derived at initialisation, and the law's state */
    LawParameters law_parameters;
    LawState law_state;
    int trajectory_kind;   /* KIND_COSINE or KIND_QUINTIC (model.c) */
    /* the law's response to the last measurement set: the outputs of step outputs_step. Setting
     * an input makes them stale; they are evaluated again when read or when the step ends. */
    LawOutputs out;
    long outputs_step;
    double start_time, time;
    int initialized;
    int outputs_valid;
} Model;

typedef enum { VAR_INDEPENDENT, VAR_INPUT, VAR_OUTPUT, VAR_PARAMETER } VariableKind;
typedef enum { TYPE_REAL, TYPE_STRING } VariableType;

void model_set_defaults(Model *m);

/* Name, kind and type of a value reference; NULL / -1 when vr is unknown. */
const char *model_variable_name(unsigned int vr);
int model_variable_kind(unsigned int vr);
int model_variable_type(unsigned int vr);

/* Read or write one variable of its type; return 0, or -1 with the reason in msg for an unknown value
 * reference, a variable of another type, or a write to an output or the time. Refused as well, with
 * nothing changed: a non-finite input, a string that does not fit or that is not a value with C code
 * (a law, form, friction gain or trajectory kind), and reading outputs the law cannot compute finitely
 * for the measurement set. Real parameters are checked at initialisation (model_check_parameters). */
int model_get(Model *m, unsigned int vr, double *value, char *msg, size_t msg_size);
int model_set(Model *m, unsigned int vr, double value, char *msg, size_t msg_size);
int model_get_string(Model *m, unsigned int vr, const char **value);
int model_set_string(Model *m, unsigned int vr, const char *value, char *msg, size_t msg_size);

/* Check every parameter; on the first bad one write "name = value: reason" into msg and return -1. */
int model_check_parameters(const Model *m, char *msg, size_t msg_size);

/* After a successful check: derive the law's parameters, reset its state at time t0. */
void model_initialize(Model *m, double t0);

double model_time(const Model *m);

/* End the control step [t, t + h]: h must be the control period, the outputs and the next state of the
 * law finite. 0, or -1 with a message and nothing changed. */
int model_do_step(Model *m, double t, double h, char *msg, size_t msg_size);

#endif
