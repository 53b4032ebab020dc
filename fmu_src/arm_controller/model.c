#include <math.h>
#include <stdio.h>
#include <string.h>
#include "model.h"

typedef enum { RULE_NONE, RULE_FINITE, RULE_POSITIVE, RULE_NON_NEGATIVE } Rule;

typedef struct {
    const char *name;
    VariableKind kind;
    VariableType type;
    size_t offset;
    Rule rule;              /* real parameters: what a value must be */
    const char *choices;    /* string parameters: the allowed values, separated by '|' */
} Variable;

#define REAL_ROW(vr, name, kind, field, start, rule) [vr] = { name, kind, TYPE_REAL, offsetof(Model, field), rule, NULL },
#define STRING_ROW(vr, name, field, start, choices) [vr] = { name, VAR_PARAMETER, TYPE_STRING, offsetof(Model, field), RULE_NONE, choices },

/* One row per value reference of variables.h. */
static const Variable variables[VR_COUNT] = {
    REAL_VARIABLES(REAL_ROW)
    STRING_VARIABLES(STRING_ROW)
};

static const Variable *lookup(unsigned int vr) {
    if (vr >= VR_COUNT || variables[vr].name == NULL) return NULL;
    return &variables[vr];
}

const char *model_variable_name(unsigned int vr) {
    const Variable *v = lookup(vr);
    return v ? v->name : NULL;
}

int model_variable_kind(unsigned int vr) {
    const Variable *v = lookup(vr);
    return v ? (int)v->kind : -1;
}

int model_variable_type(unsigned int vr) {
    const Variable *v = lookup(vr);
    return v ? (int)v->type : -1;
}

static double *real_field(Model *m, const Variable *v) { return (double *)((char *)m + v->offset); }
static char *string_field(Model *m, const Variable *v) { return (char *)m + v->offset; }

/* --- the desired trajectory (docs/paper.md §6) ------------------------------------------- */

#define KIND_COSINE 1   /* positions in TRAJECTORY_KIND_CHOICES */
#define KIND_QUINTIC 2

static int choice_index(const char *choices, const char *value);

static void quintic_joint(double t, double q0, double q1, double T, double *q, double *dq, double *ddq) {
    double s, d;
    if (t <= 0.0) { *q = q0; *dq = 0.0; *ddq = 0.0; return; }
    if (t >= T) { *q = q1; *dq = 0.0; *ddq = 0.0; return; }
    s = t / T;
    d = q1 - q0;
    *q = q0 + d * (s * s * s) * (10.0 + s * (-15.0 + s * 6.0));
    *dq = d / T * (s * s) * (30.0 + s * (-60.0 + s * 30.0));
    *ddq = d / (T * T) * s * (60.0 + s * (-180.0 + s * 120.0));
}

/* The expressions of controller/trajectories/, in their order, so the same doubles. */
static void desired(const Model *m, double t, Desired *d) {
    const Parameters *p = &m->parameters;
    int i;
    for (i = 0; i < 2; i++) {
        if (m->trajectory_kind == KIND_QUINTIC) {
            quintic_joint(t, p->trajectory_start[i], p->trajectory_end[i], p->trajectory_duration[i],
                          &d->q[i], &d->dq[i], &d->ddq[i]);
        } else { /* qd_i = a_i cos(w_i t) + c_i */
            const double a = p->trajectory_amplitude[i], w = p->trajectory_frequency[i];
            const double c = p->trajectory_offset[i];
            const double cs = cos(w * t), sn = sin(w * t);
            d->q[i] = a * cs + c;
            d->dq[i] = -a * w * sn;
            d->ddq[i] = -a * w * w * cs;
        }
    }
}

/* Step k's outputs from the inputs set now, the time t_k and the law's state x_k. */
static void evaluate(Model *m) {
    Desired d;
    desired(m, m->time, &d);
    law_evaluate(&m->law_parameters, &m->law_state, m->q, m->dq, &d, &m->out);
    m->outputs_valid = 1;
    m->outputs_step = m->law_state.step_index;
}

int model_get(Model *m, unsigned int vr, double *value, char *msg, size_t msg_size) {
    const Variable *v = lookup(vr);
    if (!v || v->type != TYPE_REAL) {
        snprintf(msg, msg_size, "unknown value reference %u (or not a real variable)", vr);
        return -1;
    }
    if (v->kind == VAR_OUTPUT && m->initialized && !m->outputs_valid) evaluate(m);
    *value = *real_field(m, v);
    return 0;
}

int model_set(Model *m, unsigned int vr, double value, char *msg, size_t msg_size) {
    const Variable *v = lookup(vr);
    if (!v || v->type != TYPE_REAL || v->kind == VAR_OUTPUT || v->kind == VAR_INDEPENDENT) {
        snprintf(msg, msg_size, "value reference %u is not a real input or parameter", vr);
        return -1;
    }
    *real_field(m, v) = value;
    m->outputs_valid = 0;
    return 0;
}

int model_get_string(Model *m, unsigned int vr, const char **value) {
    const Variable *v = lookup(vr);
    if (!v || v->type != TYPE_STRING) return -1;
    *value = string_field(m, v);
    return 0;
}

int model_set_string(Model *m, unsigned int vr, const char *value, char *msg, size_t msg_size) {
    const Variable *v = lookup(vr);
    if (!v || v->type != TYPE_STRING || !value || strlen(value) >= STRING_VALUE_SIZE) {
        snprintf(msg, msg_size, "%s is not a string variable, or the value is NULL or longer than %d characters",
                 v ? v->name : "?", STRING_VALUE_SIZE - 1);
        return -1;
    }
    strcpy(string_field(m, v), value);
    return 0;
}

void model_set_defaults(Model *m) {
    static const Model zero;
    int i;
    *m = zero;
#define REAL_START(vr, name, kind, field, start, rule) m->field = start;
#define STRING_START(vr, name, field, start, choices) strcpy(m->field, start);
    REAL_VARIABLES(REAL_START)
    STRING_VARIABLES(STRING_START)
    /* no outputs before initialisation */
    m->out.tau[0] = m->out.tau[1] = NAN;
    for (i = 0; i < SIG_COUNT; i++) m->out.signals[i] = NAN;
}

/* 1-based position of value in "a|b|c", or 0 */
static int choice_index(const char *choices, const char *value) {
    size_t n = strlen(value);
    int index = 1;
    const char *p = choices;
    while (*p) {
        const char *end = strchr(p, '|');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        if (len == n && strncmp(p, value, n) == 0) return index;
        if (!end) break;
        p = end + 1;
        index++;
    }
    return 0;
}

/* schedule_period / period as a whole number of steps (>= 1), or 0 when it is not one */
static long whole_steps(double span, double period) {
    const double ratio = span / period;
    const double n = floor(ratio + 0.5);
    return (n >= 1 && fabs(n - ratio) <= 1e-9 * ratio) ? (long)n : 0;
}

int model_check_parameters(const Model *m, char *msg, size_t msg_size) {
    unsigned int vr;
    for (vr = 0; vr < VR_COUNT; vr++) {
        const Variable *v = lookup(vr);
        const char *problem = NULL;
        if (!v || v->kind != VAR_PARAMETER) continue;
        if (v->type == TYPE_STRING) {
            const char *value = (const char *)m + v->offset;
            if (!choice_index(v->choices, value)) {
                snprintf(msg, msg_size, "parameter %s = '%s': must be one of %s", v->name, value, v->choices);
                return -1;
            }
            continue;
        }
        {
            const double value = *(const double *)((const char *)m + v->offset);
            if (!isfinite(value)) problem = "must be a finite number";
            else if (v->rule == RULE_POSITIVE && !(value > 0)) problem = "must be > 0";
            else if (v->rule == RULE_NON_NEGATIVE && !(value >= 0)) problem = "must be >= 0";
            if (problem) {
                snprintf(msg, msg_size, "parameter %s = %g: %s", v->name, value, problem);
                return -1;
            }
        }
    }
    if (m->parameters.controller_schedule_period != 0
        && !whole_steps(m->parameters.controller_schedule_period, m->parameters.run_period)) {
        snprintf(msg, msg_size, "parameter controller.schedule_period = %g: must be 0 (every step) or a whole "
                 "multiple of run.period = %g", m->parameters.controller_schedule_period, m->parameters.run_period);
        return -1;
    }
    return 0;
}

void model_initialize(Model *m, double t0) {
    const Parameters *q = &m->parameters;
    LawParameters *p = &m->law_parameters;
    int i, j, o;
    p->law = choice_index(CONTROLLER_LAW_CHOICES, q->controller_law) - 1;  /* LAW_ROBUST, LAW_ADAPTIVE, LAW_FUZZY */
    p->elementwise = strcmp(q->controller_form, "elementwise") == 0;
    p->gain_squared = strcmp(q->controller_friction_gain, "eq21") == 0;
    m->trajectory_kind = choice_index(TRAJECTORY_KIND_CHOICES, q->trajectory_kind);
    for (i = 0; i < 2; i++) {
        p->Lambda[i] = q->controller_Lambda[i];
        p->K[i] = q->controller_K[i];
    }
    for (i = 0; i < 6; i++) {
        p->pi0[i] = q->controller_pi0[i];
        p->rho[i] = q->controller_rho[i];
        p->eps_p[i] = q->controller_eps_p[i];
    }
    /* ||rho|| summed in index order, as the Python law does */
    p->rho_norm = sqrt(p->rho[0] * p->rho[0] + p->rho[1] * p->rho[1] + p->rho[2] * p->rho[2]
                       + p->rho[3] * p->rho[3] + p->rho[4] * p->rho[4] + p->rho[5] * p->rho[5]);
    p->eps_d = q->controller_eps_d;
    p->g = q->plant_g;
    p->period = q->run_period;
    p->alpha = q->controller_alpha;
    p->beta = q->controller_beta;
    p->lambda = q->controller_lambda;
    p->b1 = q->controller_b1;
    for (i = 0; i < FUZZY_SETS; i++)
        for (j = 0; j < FUZZY_SETS; j++)
            for (o = 0; o < FUZZY_OUTPUTS; o++) p->rules[i][j][o] = FUZZY_RULES[i][j][o];
    p->in_lo = FUZZY_INPUT_LO;
    p->in_width = FUZZY_INPUT_WIDTH;
    for (o = 0; o < FUZZY_OUTPUTS; o++) {
        p->out_lo[o] = FUZZY_OUTPUT_LO[o];
        p->out_width[o] = FUZZY_OUTPUT_WIDTH[o];
        p->out_cells[o] = FUZZY_OUTPUT_CELLS;
    }
    p->steps_per_schedule = q->controller_schedule_period == 0
                            ? 1 : (int)whole_steps(q->controller_schedule_period, q->run_period);
    law_reset(p, &m->law_state);
    m->start_time = t0;
    m->time = t0;
    m->initialized = 1;
    m->outputs_valid = 0;
}

double model_time(const Model *m) { return m->time; }

int model_do_step(Model *m, double t, double h, char *msg, size_t msg_size) {
    (void)t; /* checked against the FMU's time by the caller */
    const double period = m->parameters.run_period;
    if (fabs(h - period) > 1e-9 * period) {
        snprintf(msg, msg_size, "communicationStepSize = %.17g differs from run.period = %.17g "
                 "(the control period is the communication step)", h, period);
        return -1;
    }
    if (!(m->outputs_valid && m->outputs_step == m->law_state.step_index)) evaluate(m);
    law_commit(&m->law_parameters, &m->law_state, &m->out);
    /* t_k = t0 + k T, counted, never summed */
    m->time = m->start_time + (double)m->law_state.step_index * period;
    /* the outputs stay those of the last measurement until the next one is set */
    return 0;
}
