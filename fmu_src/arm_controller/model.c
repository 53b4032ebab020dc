#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "model.h"

/* RULE_SET: a whole number, a fuzzy set 1..FUZZY_SETS (its range is the variable's min, max) */
typedef enum { RULE_NONE, RULE_FINITE, RULE_POSITIVE, RULE_NON_NEGATIVE, RULE_SET } Rule;

typedef struct {
    const char *name;
    VariableKind kind;
    VariableType type;
    size_t offset;
    Rule rule;              /* real parameters and inputs: what a value must be */
    double min, max;        /* real parameters: the range that keeps the law finite (FMU_BOUNDS) */
    const char *choices;    /* string parameters: the names the Python registries give, separated by '|' */
} Variable;

#define REAL_ROW(vr, name, kind, field, start, rule, lo, hi) \
    [vr] = { name, kind, TYPE_REAL, offsetof(Model, field), rule, lo, hi, NULL },
#define STRING_ROW(vr, name, field, start, choices) \
    [vr] = { name, VAR_PARAMETER, TYPE_STRING, offsetof(Model, field), RULE_NONE, 0.0, 0.0, choices },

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

#define KIND_COSINE 1
#define KIND_QUINTIC 2

/* --- the string parameters: each name the C code computes, and its code ----------------- */

typedef struct { const char *name; int code; } Form;

/* Every form the C code has, under the name the Python registries give it. A value is accepted when
 * the registry (the generated *_CHOICES) names it and it has a row here: a law or kind added to a
 * registry without C code is refused, never run as another. */
static const Form LAWS[] = { {"robust", LAW_ROBUST}, {"adaptive", LAW_ADAPTIVE}, {"fuzzy", LAW_FUZZY}, {NULL, 0} };
static const Form FORMS[] = { {"norm", FORM_NORM}, {"elementwise", FORM_ELEMENTWISE}, {NULL, 0} };
static const Form FRICTION_GAINS[] = { {"eq13", FRICTION_EQ13}, {"eq21", FRICTION_EQ21}, {NULL, 0} };
static const Form TRAJECTORY_KINDS[] = { {"cosine", KIND_COSINE}, {"quintic", KIND_QUINTIC}, {NULL, 0} };

/* The C forms of each string parameter; a string parameter without a row accepts no value. */
static const Form *const forms_of[VR_COUNT] = {
    [VR_controller_law] = LAWS,
    [VR_controller_form] = FORMS,
    [VR_controller_friction_gain] = FRICTION_GAINS,
    [VR_trajectory_kind] = TRAJECTORY_KINDS,
};

/* value is one of "a|b|c" */
static int is_choice(const char *choices, const char *value) {
    const size_t n = strlen(value);
    const char *p = choices;
    while (*p) {
        const char *end = strchr(p, '|');
        const size_t len = end ? (size_t)(end - p) : strlen(p);
        if (len == n && strncmp(p, value, n) == 0) return 1;
        if (!end) break;
        p = end + 1;
    }
    return 0;
}

/* The C form of a value of string parameter v (vr), or NULL when the registry does not name it or
 * the C code has no form for it. */
static const Form *form_of(const Variable *v, unsigned int vr, const char *value) {
    const Form *f = forms_of[vr];
    if (!f || !is_choice(v->choices, value)) return NULL;
    for (; f->name; f++)
        if (strcmp(f->name, value) == 0) return f;
    return NULL;
}

/* "name = 'value': must be one of a|b", listing the registry's names that have a C form */
static void refuse_choice(const Variable *v, unsigned int vr, const char *value, char *msg, size_t msg_size) {
    char valid[128] = "";
    const Form *f;
    for (f = forms_of[vr]; f && f->name; f++) {
        if (!is_choice(v->choices, f->name)) continue;
        if (valid[0]) strncat(valid, "|", sizeof(valid) - strlen(valid) - 1);
        strncat(valid, f->name, sizeof(valid) - strlen(valid) - 1);
    }
    snprintf(msg, msg_size, "%s = '%s': must be one of %s%s", v->name, value, valid,
             is_choice(v->choices, value) ? " (the registry names it, but this FMU has no C code for it)" : "");
}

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

/* The expressions of controller/trajectories/, in their order, so the same doubles. 0, or -1 for a
 * kind without C code. */
static int desired(const Model *m, double t, Desired *d) {
    const Parameters *p = &m->parameters;
    int i;
    for (i = 0; i < 2; i++) {
        switch (m->trajectory_kind) {
        case KIND_QUINTIC:
            quintic_joint(t, p->trajectory_start[i], p->trajectory_end[i], p->trajectory_duration[i],
                          &d->q[i], &d->dq[i], &d->ddq[i]);
            break;
        case KIND_COSINE: { /* qd_i = a_i cos(w_i t) + c_i */
            const double a = p->trajectory_amplitude[i], w = p->trajectory_frequency[i];
            const double c = p->trajectory_offset[i];
            const double cs = cos(w * t), sn = sin(w * t);
            d->q[i] = a * cs + c;
            d->dq[i] = -a * w * sn;
            d->ddq[i] = -a * w * w * cs;
            break;
        }
        default:
            return -1;
        }
    }
    return 0;
}

/* Whether the law computes an output: the robust law has no gains nor estimates (NaN by design). */
static int law_computes(int law, unsigned int vr) {
    switch (law) {
    case LAW_ROBUST:
        return vr == VR_tau1 || vr == VR_tau2 || vr == VR_qd1 || vr == VR_qd2 || vr == VR_e1 || vr == VR_e2;
    case LAW_ADAPTIVE:
    case LAW_FUZZY:
        return 1;
    default:
        return 0;
    }
}

/* Step k's outputs from the inputs set now, the time t_k and the law's state x_k. 0; or -1 with the
 * first output the law computes that is not finite, the outputs left as they were. */
static int evaluate(Model *m, char *msg, size_t msg_size) {
    const LawOutputs before = m->out;
    Desired d;
    unsigned int vr;
    if (desired(m, m->time, &d) != 0
        || law_evaluate(&m->law_parameters, &m->law_state, m->q, m->dq, &d, &m->out) != 0) {
        m->out = before;
        snprintf(msg, msg_size, "%s / %s: no C code for this law or trajectory (refused at initialisation)",
                 m->parameters.controller_law, m->parameters.trajectory_kind);
        return -1;
    }
    for (vr = 0; vr < VR_COUNT; vr++) {
        const Variable *v = lookup(vr);
        if (v && v->kind == VAR_OUTPUT && law_computes(m->law_parameters.law, vr) && !isfinite(*real_field(m, v))) {
            snprintf(msg, msg_size, "%s = %g at t = %.17g: not finite for the measurement q1 = %g, q2 = %g, "
                     "dq1 = %g, dq2 = %g; refused, the law's state is unchanged",
                     v->name, *real_field(m, v), m->time, m->q[0], m->q[1], m->dq[0], m->dq[1]);
            m->out = before;
            return -1;
        }
    }
    m->outputs_valid = 1;
    m->outputs_step = m->law_state.step_index;
    return 0;
}

int model_get(Model *m, unsigned int vr, double *value, char *msg, size_t msg_size) {
    const Variable *v = lookup(vr);
    if (!v || v->type != TYPE_REAL) {
        snprintf(msg, msg_size, "unknown value reference %u (or not a real variable)", vr);
        return -1;
    }
    if (v->kind == VAR_OUTPUT && m->initialized && !m->outputs_valid && evaluate(m, msg, msg_size) != 0) return -1;
    *value = *real_field(m, v);
    return 0;
}

int model_set(Model *m, unsigned int vr, double value, char *msg, size_t msg_size) {
    const Variable *v = lookup(vr);
    if (v && v->type == TYPE_STRING) {  /* a law, form, gain or kind given as a number: no code means one */
        snprintf(msg, msg_size, "%s = %g: a String parameter, one of %s, set by its name (setString); not set",
                 v->name, value, v->choices);
        return -1;
    }
    if (!v || v->type != TYPE_REAL || v->kind == VAR_OUTPUT || v->kind == VAR_INDEPENDENT) {
        snprintf(msg, msg_size, "value reference %u is not a real input or parameter", vr);
        return -1;
    }
    if (v->kind == VAR_INPUT && !isfinite(value)) {
        snprintf(msg, msg_size, "input %s = %g: a measurement must be a finite number; not set", v->name, value);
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
    if (!v || v->type != TYPE_STRING) {
        snprintf(msg, msg_size, "value reference %u is not a string variable", vr);
        return -1;
    }
    if (!value) {
        snprintf(msg, msg_size, "%s: the value is NULL", v->name);
        return -1;
    }
    if (strlen(value) >= STRING_VALUE_SIZE) {
        snprintf(msg, msg_size, "%s: a value of %lu characters is longer than the %d this FMU keeps",
                 v->name, (unsigned long)strlen(value), STRING_VALUE_SIZE - 1);
        return -1;
    }
    if (!form_of(v, vr, value)) {
        refuse_choice(v, vr, value, msg, msg_size);
        return -1;
    }
    strcpy(string_field(m, v), value);
    return 0;
}

void model_set_defaults(Model *m) {
    static const Model zero;
    int i;
    *m = zero;
#define REAL_START(vr, name, kind, field, start, rule, lo, hi) m->field = start;
#define STRING_START(vr, name, field, start, choices) strcpy(m->field, start);
    REAL_VARIABLES(REAL_START)
    STRING_VARIABLES(STRING_START)
    /* no outputs before initialisation */
    m->out.tau[0] = m->out.tau[1] = NAN;
    for (i = 0; i < SIG_COUNT; i++) m->out.signals[i] = NAN;
}

/* schedule_period / period as a whole number of steps (1 ... INT_MAX), or 0 when it is not one */
static int whole_steps(double span, double period) {
    const double ratio = span / period;
    const double n = floor(ratio + 0.5);
    return (n >= 1 && n <= INT_MAX && fabs(n - ratio) <= 1e-9 * ratio) ? (int)n : 0;
}

/* What a scheduler file must be beyond each number's own rule (controller/fuzzy/scheduler_file.py):
 * each input's universe lo < hi, with segments of positive width, each output's centres strictly
 * increasing. 0, or -1 with the first problem in msg. */
static int scheduler_problem(const Parameters *q, char *msg, size_t msg_size) {
    static const char *const inputs[FUZZY_INPUTS] = { "e1", "e2" };
    static const char *const outputs[FUZZY_OUTPUTS] = { "alpha", "beta", "lambda", "b1" };
    int i, o, k;
    for (i = 0; i < FUZZY_INPUTS; i++) {
        const double lo = q->controller_scheduler_inputs[i][0], hi = q->controller_scheduler_inputs[i][1];
        if (!(lo < hi && (hi - lo) / (FUZZY_SETS - 1) > 0)) {
            snprintf(msg, msg_size, "parameter controller.scheduler.inputs.%s = [%.17g, %.17g]: must be [lo, hi] "
                     "with lo < hi", inputs[i], lo, hi);
            return -1;
        }
    }
    for (o = 0; o < FUZZY_OUTPUTS; o++)
        for (k = 1; k < FUZZY_SETS; k++)
            if (!(q->controller_scheduler_centres[o][k] > q->controller_scheduler_centres[o][k - 1])) {
                snprintf(msg, msg_size, "parameter controller.scheduler.centres.%s[%d] = %.17g: must be greater than "
                         "centres.%s[%d] = %.17g (the centres are strictly increasing)", outputs[o], k + 1,
                         q->controller_scheduler_centres[o][k], outputs[o], k, q->controller_scheduler_centres[o][k - 1]);
                return -1;
            }
    return 0;
}

int model_check_parameters(const Model *m, char *msg, size_t msg_size) {
    unsigned int vr;
    for (vr = 0; vr < VR_COUNT; vr++) {
        const Variable *v = lookup(vr);
        const char *problem = NULL;
        if (!v || v->kind != VAR_PARAMETER) continue;
        if (v->type == TYPE_STRING) {
            const char *value = (const char *)m + v->offset;
            if (!form_of(v, vr, value)) {
                char why[256];
                refuse_choice(v, vr, value, why, sizeof(why));
                snprintf(msg, msg_size, "parameter %s", why);
                return -1;
            }
            continue;
        }
        {
            const double value = *(const double *)((const char *)m + v->offset);
            if (!isfinite(value)) problem = "must be a finite number";
            else if (v->rule == RULE_POSITIVE && !(value > 0)) problem = "must be > 0";
            else if (v->rule == RULE_NON_NEGATIVE && !(value >= 0)) problem = "must be >= 0";
            else if (v->rule == RULE_SET && !(value == floor(value) && v->min <= value && value <= v->max))
                problem = "must be a set number, a whole number in 1..8";
            else if (!(v->min <= value && value <= v->max)) {
                snprintf(msg, msg_size, "parameter %s = %g: must be in [%g, %g], the range that keeps the law finite",
                         v->name, value, v->min, v->max);
                return -1;
            }
            if (problem) {
                snprintf(msg, msg_size, "parameter %s = %g: %s", v->name, value, problem);
                return -1;
            }
        }
    }
    if (m->parameters.controller_schedule_period != 0
        && !whole_steps(m->parameters.controller_schedule_period, m->parameters.run_period)) {
        snprintf(msg, msg_size, "parameter controller.schedule_period = %g: must be 0 (every step) or a whole "
                 "multiple of run.period = %g, at most %d periods", m->parameters.controller_schedule_period,
                 m->parameters.run_period, INT_MAX);
        return -1;
    }
    return scheduler_problem(&m->parameters, msg, msg_size);
}

void model_initialize(Model *m, double t0) {
    const Parameters *q = &m->parameters;
    LawParameters *p = &m->law_parameters;
    int i, j, o;
    /* model_check_parameters found a C form for each */
    p->law = form_of(lookup(VR_controller_law), VR_controller_law, q->controller_law)->code;
    p->form = form_of(lookup(VR_controller_form), VR_controller_form, q->controller_form)->code;
    p->friction_gain = form_of(lookup(VR_controller_friction_gain), VR_controller_friction_gain,
                               q->controller_friction_gain)->code;
    m->trajectory_kind = form_of(lookup(VR_trajectory_kind), VR_trajectory_kind, q->trajectory_kind)->code;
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
    /* the scheduler in fast.py's layout (pack_scale): sets 0-based, lo and width (hi - lo) / 7 */
    for (i = 0; i < FUZZY_SETS; i++)
        for (j = 0; j < FUZZY_SETS; j++)
            for (o = 0; o < FUZZY_OUTPUTS; o++)
                p->rules[i][j][o] = (int)q->controller_scheduler_rules[o][i][j] - 1;
    for (i = 0; i < FUZZY_INPUTS; i++) {
        const double lo = q->controller_scheduler_inputs[i][0], hi = q->controller_scheduler_inputs[i][1];
        p->in_lo[i] = lo;
        p->in_width[i] = (hi - lo) / (FUZZY_SETS - 1);
    }
    for (o = 0; o < FUZZY_OUTPUTS; o++) {
        const double *c = q->controller_scheduler_centres[o];
        p->out_lo[o] = c[0];
        p->out_width[o] = (c[FUZZY_SETS - 1] - c[0]) / (FUZZY_SETS - 1);
        p->out_even[o] = fuzzy_evenly_spaced(c);
        for (j = 0; j < FUZZY_SETS; j++) p->out_centres[o][j] = c[j];
        p->out_cells[o] = FUZZY_OUTPUT_CELLS;
    }
    p->steps_per_schedule = q->controller_schedule_period == 0
                            ? 1 : whole_steps(q->controller_schedule_period, q->run_period);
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
    static const char *const state_names[3] = { "the integral of sigma1", "the integral of sigma2", "omega_hat" };
    int bad;
    if (!(m->outputs_valid && m->outputs_step == m->law_state.step_index) && evaluate(m, msg, msg_size) != 0) return -1;
    bad = law_commit(&m->law_parameters, &m->law_state, &m->out);
    if (bad) {
        snprintf(msg, msg_size, "the law's state at t = %.17g would not be finite (%s); the step is refused, "
                 "the state unchanged", m->time + period, state_names[bad - 1]);
        return -1;
    }
    /* t_k = t0 + k T, counted, never summed */
    m->time = m->start_time + (double)m->law_state.step_index * period;
    /* the outputs stay those of the last measurement until the next one is set */
    return 0;
}
