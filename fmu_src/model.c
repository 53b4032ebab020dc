#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include "model.h"

typedef struct {
    const char *name;
    VariableKind kind;
    VariableType type;  /* the field is a double (TYPE_REAL) or an int (TYPE_INTEGER) */
    size_t offset;
} Variable;

#define VAR(vr, name, kind, type, field) [vr] = { name, kind, type, offsetof(Model, field) }

typedef struct { unsigned int vr; double start; } StartValue;
typedef enum { ANY_FINITE, POSITIVE, NON_NEGATIVE } Rule;
typedef struct { unsigned int vr; Rule rule; double maximum; } ParameterRule;

/* variables[], start_values[] and parameter_rules[], generated from fmu_src/variables.py */
#include "variable_table.h"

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

static double *field(Model *m, const Variable *v) {
    return (double *)((char *)m + v->offset);
}

static int *integer_field(Model *m, const Variable *v) {
    return (int *)((char *)m + v->offset);
}

/* A variable's value as a double, whatever its type (for the checks and the messages). */
static double value_of(const Model *m, const Variable *v) {
    const char *p = (const char *)m + v->offset;
    return v->type == TYPE_INTEGER ? (double)*(const int *)p : *(const double *)p;
}

/* The variable of vr if it is of type `type`, else NULL with the reason in msg. */
static const Variable *typed(unsigned int vr, VariableType type, char *msg, size_t msg_size) {
    const Variable *v = lookup(vr);
    if (!v) snprintf(msg, msg_size, "unknown value reference %u", vr);
    else if (v->type != type)
        snprintf(msg, msg_size, "%s is %s variable", v->name, v->type == TYPE_INTEGER ? "an Integer" : "a Real");
    return v && v->type == type ? v : NULL;
}

int model_get_integer(Model *m, unsigned int vr, int *value, char *msg, size_t msg_size) {
    const Variable *v = typed(vr, TYPE_INTEGER, msg, msg_size);
    if (!v) return -1;
    *value = *integer_field(m, v);
    return 0;
}

int model_set_integer(Model *m, unsigned int vr, int value, char *msg, size_t msg_size) {
    const Variable *v = typed(vr, TYPE_INTEGER, msg, msg_size);
    if (!v) return -1;
    if (v->kind != VAR_PARAMETER) {
        snprintf(msg, msg_size, "value reference %u is not an input or a parameter", vr);
        return -1;
    }
    *integer_field(m, v) = value;
    m->outputs_valid = 0;
    return 0;
}

int model_get(Model *m, unsigned int vr, double *value, char *msg, size_t msg_size) {
    const Variable *v = typed(vr, TYPE_REAL, msg, msg_size);
    if (!v) return -1;
    if (!m->outputs_valid && v->kind == VAR_OUTPUT && m->initialized) model_update_outputs(m);
    *value = *field(m, v);
    return 0;
}

int model_set(Model *m, unsigned int vr, double value, char *msg, size_t msg_size) {
    const Variable *v = lookup(vr);
    if (v && v->type != TYPE_REAL) return typed(vr, TYPE_REAL, msg, msg_size) ? 0 : -1;
    if (!v || v->kind == VAR_OUTPUT || v->kind == VAR_INDEPENDENT) {
        snprintf(msg, msg_size, "value reference %u is not an input or a parameter", vr);
        return -1;
    }
    *field(m, v) = value;
    m->outputs_valid = 0;
    return 0;
}

void model_set_defaults(Model *m) {
    static const Model zero;
    size_t i;
    *m = zero;
    for (i = 0; i < sizeof(start_values) / sizeof(start_values[0]); i++) {
        const Variable *v = &variables[start_values[i].vr];
        if (v->type == TYPE_INTEGER) *integer_field(m, v) = (int)start_values[i].start;
        else *field(m, v) = start_values[i].start;
    }
}

int model_check_parameters(const Model *m, char *msg, size_t msg_size) {
    size_t i;
    for (i = 0; i < sizeof(parameter_rules) / sizeof(parameter_rules[0]); i++) {
        const Variable *v = lookup(parameter_rules[i].vr);
        const double value = value_of(m, v), maximum = parameter_rules[i].maximum;
        const char *problem = NULL;
        if (!isfinite(value)) problem = "must be a finite number";
        else if (parameter_rules[i].rule == POSITIVE && !(value > 0)) problem = "must be > 0";
        else if (parameter_rules[i].rule == NON_NEGATIVE && !(value >= 0)) problem = "must be >= 0";
        else if (!(value <= maximum)) problem = "is above its maximum";
        if (problem) {
            if (problem[0] == 'i')
                snprintf(msg, msg_size, "parameter %s = %g: must be <= %g", v->name, value, maximum);
            else
                snprintf(msg, msg_size, "parameter %s = %g: %s", v->name, value, problem);
            return -1;
        }
    }
    return 0;
}

/* Fold the point payload into link 2 (docs/paper.md §1, docs/fmu.md), then form pi. */
static void fold_payload(Model *m) {
    const double m2 = m->m2 + m->m_load;
    const double lc2 = (m->m2 * m->lc2 + m->m_load * m->l2) / m2;
    const double I2 = m->I2 + m->m2 * (lc2 - m->lc2) * (lc2 - m->lc2)
                    + m->m_load * (m->l2 - lc2) * (m->l2 - lc2);
    m->pi[0] = m->m1 * m->lc1 * m->lc1 + m2 * m->l1 * m->l1 + m->I1;
    m->pi[1] = m2 * lc2 * lc2 + I2;
    m->pi[2] = m2 * m->l1 * lc2;
    m->pi[3] = m->m1 * m->lc1;
    m->pi[4] = m2 * m->l1;
    m->pi[5] = m2 * lc2;
}

void model_initialize(Model *m, double t0) {
    int i;
    fold_payload(m);
    m->has_stribeck = m->has_sines = m->saturates = 0;
    for (i = 0; i < 2; i++) {
        m->q[i] = m->q_start[i];
        m->dq[i] = m->dq_start[i];
        if (m->fc[i] != 0 || m->fs[i] != 0) m->has_stribeck = 1;
        if (m->d_a[i] != 0 || m->d_b[i] != 0) m->has_sines = 1;
        if (m->tau_max[i] != 0) m->saturates = 1;
        m->q_measured[i] = m->q[i];
        m->dq_measured[i] = m->dq[i];
    }
    m->measures = m->q_noise_std != 0 || m->dq_noise_std != 0 || m->q_resolution != 0 || m->dq_resolution != 0 ||
                  m->measurement_delay != 0;
    m->measurement_step = 0;
    m->time = t0;
    m->initialized = 1;
    m->outputs_valid = 0;
    m->angles.valid = m->disturbance.valid = m->substeps.valid = 0;
}

/* The same bits: a cache key matches only an argument that gives the same result (0.0 and -0.0 differ). */
static int same(const double *a, const double *b, size_t n) {
    return memcmp(a, b, n * sizeof(double)) == 0;
}

/* d_i = d_c + d_a sin(d_w t) + d_b sin(d_v t) + d_ext (docs/fmu-variables.md). */
void model_disturbance(Model *m, double t, double d[2]) {
    d[0] = m->d_c[0] + m->d_ext[0];
    d[1] = m->d_c[1] + m->d_ext[1];
    if (m->has_sines) {
        double *s = m->disturbance.sines;
        /* a step's outputs are at the time of its last sub-step, and the next step often starts there */
        if (!(m->disturbance.valid && same(&t, &m->disturbance.t, 1))) {
            const double sw1 = sin(m->d_w[0] * t), sv1 = sin(m->d_v[0] * t);
            /* the same frequency on both joints (the paper's case) needs one sine, not two */
            const double sw2 = m->d_w[1] == m->d_w[0] ? sw1 : sin(m->d_w[1] * t);
            const double sv2 = m->d_v[1] == m->d_v[0] ? sv1 : sin(m->d_v[1] * t);
            s[0] = m->d_a[0] * sw1 + m->d_b[0] * sv1;
            s[1] = m->d_a[1] * sw2 + m->d_b[1] * sv2;
            m->disturbance.t = t;
            m->disturbance.valid = m->initialized;
        }
        d[0] += s[0];
        d[1] += s[1];
    }
}

/* f_i = fv dq + (fc + (fs - fc) exp(-(dq/v_s)^2)) tanh(dq/v_t) (docs/fmu.md). */
static double friction(const Model *m, int i, double dq) {
    double f = m->fv[i] * dq;
    if (m->has_stribeck) {
        const double r = dq / m->v_s, x = dq / m->v_t;
        /* exp(-r^2) is exactly 0 beyond r^2 = 746 and tanh(x) exactly +-1 beyond |x| = 22 in
         * double precision: skipping the calls there changes no bit and saves most of the cost */
        const double stribeck = r * r > 746.0 ? 0.0 : exp(-r * r);
        const double sign = fabs(x) > 22.0 ? (x > 0 ? 1.0 : -1.0) : tanh(x);
        f += (m->fc[i] + (m->fs[i] - m->fc[i]) * stribeck) * sign;
    }
    return f;
}

/* Eq. (1) with M, C, G of docs/paper.md §1 (Appendix A), pi with the payload folded. */
/* cos and sin of both angles; a step's outputs and the next step's first RK4 stage are at the same angles */
static const double *angles(Model *m, const double q[2]) {
    double *cs = m->angles.cs;
    if (!(m->angles.valid && same(q, m->angles.q, 2))) {
        /* locals first: stores between them would keep the compiler from pairing each sin and cos into one sincos */
        const double c1 = cos(q[0]), s1 = sin(q[0]), c2 = cos(q[1]), s2 = sin(q[1]);
        cs[0] = c1;
        cs[1] = s1;
        cs[2] = c2;
        cs[3] = s2;
        m->angles.q[0] = q[0];
        m->angles.q[1] = q[1];
        m->angles.valid = m->initialized;
    }
    return cs;
}

/* The torque the arm feels: clip(tau, -limit, limit), or tau when limit is 0 (no limit). A NaN stays NaN, so that a
 * non-finite torque still ends the step with an error. */
static double saturated(double tau, double limit) {
    if (limit == 0) return tau;
    return tau > limit ? limit : tau < -limit ? -limit : tau;
}

void model_accelerations(Model *m, const double x[4], const double d[2], double ddq[2], double tau_f[2]) {
    const double *pi = m->pi;
    const double dq1 = x[2], dq2 = x[3];
    const double *cs = angles(m, x);
    const double c1 = cs[0], s1 = cs[1], c2 = cs[2], s2 = cs[3];
    const double c12 = c1 * c2 - s1 * s2; /* cos(q1 + q2) from the two sine-cosine pairs: two calls fewer */
    const double M11 = pi[0] + pi[1] + 2.0 * pi[2] * c2;
    const double M12 = pi[1] + pi[2] * c2;
    const double M22 = pi[1];
    const double h = pi[2] * s2;
    const double Cdq1 = -h * (2.0 * dq1 * dq2 + dq2 * dq2);
    const double Cdq2 = h * dq1 * dq1;
    const double G2 = pi[5] * m->g * c12;
    const double G1 = (pi[3] + pi[4]) * m->g * c1 + G2;
    const double f1 = friction(m, 0, dq1), f2 = friction(m, 1, dq2);
    const double tau1 = m->saturates ? saturated(m->tau[0], m->tau_max[0]) : m->tau[0];
    const double tau2 = m->saturates ? saturated(m->tau[1], m->tau_max[1]) : m->tau[1];
    const double r1 = tau1 - Cdq1 - G1 - f1 - d[0];
    const double r2 = tau2 - Cdq2 - G2 - f2 - d[1];
    const double det = M11 * M22 - M12 * M12;
    ddq[0] = (M22 * r1 - M12 * r2) / det;
    ddq[1] = (M11 * r2 - M12 * r1) / det;
    if (tau_f) { tau_f[0] = f1; tau_f[1] = f2; }
}

void model_update_outputs(Model *m) {
    const double x[4] = { m->q[0], m->q[1], m->dq[0], m->dq[1] };
    model_disturbance(m, m->time, m->tau_d);
    model_accelerations(m, x, m->tau_d, m->ddq, m->tau_f);
    if (!m->sampled) {  /* Model Exchange: no communication points, the measured outputs are the state */
        m->q_measured[0] = m->q[0]; m->q_measured[1] = m->q[1];
        m->dq_measured[0] = m->dq[0]; m->dq_measured[1] = m->dq[1];
    }
    m->outputs_valid = 1;
}

/* --- the measurement (docs/fmu.md#the-measurement) -------------------------------------------------------- */

/* splitmix64 (Steele, Lea and Flood 2014): its n-th output from the state `key` is mix(key + (n + 1) GAMMA), a
 * pure function of (key, n), so the noise of a step needs no generator state. */
#define SPLITMIX_GAMMA 0x9E3779B97F4A7C15ULL

static uint64_t splitmix_mix(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

/* Output n of the stream of `key` as a double in (0, 1]: its top 53 bits, plus one, times 2^-53. */
static double uniform(uint64_t key, uint64_t n) {
    return (double)((splitmix_mix(key + (n + 1) * SPLITMIX_GAMMA) >> 11) + 1) * (1.0 / 9007199254740992.0);
}

/* Two independent standard normal numbers from uniforms u1 in (0, 1] and u2 (Box and Muller 1958). */
static void box_muller(double u1, double u2, double z[2]) {
    const double r = sqrt(-2.0 * log(u1)), a = 6.283185307179586 * u2;
    z[0] = r * cos(a);
    z[1] = r * sin(a);
}

/* x rounded to the nearest multiple of `step` (0: x itself). */
static double quantised(double x, double step) {
    return step == 0 ? x : step * round(x / step);
}

void model_measure(Model *m, int first) {
    static const int L = MAX_MEASUREMENT_DELAY + 1;
    const double x[4] = { m->q[0], m->q[1], m->dq[0], m->dq[1] };
    double *slot, y[4], z[4] = { 0, 0, 0, 0 };
    long long k, source;
    int i;
    if (first) m->measurement_step = 0;
    else m->measurement_step++;
    if (!m->measures) {  /* the state itself, bit for bit */
        m->q_measured[0] = x[0]; m->q_measured[1] = x[1];
        m->dq_measured[0] = x[2]; m->dq_measured[1] = x[3];
        return;
    }
    k = m->measurement_step;
    if (m->q_noise_std != 0 || m->dq_noise_std != 0) {
        /* step k draws outputs 4k .. 4k + 3 of the seed's stream: the angles' pair, then the velocities' */
        const uint64_t key = splitmix_mix((uint64_t)m->noise_seed), n = 4 * (uint64_t)k;
        box_muller(uniform(key, n), uniform(key, n + 1), z);
        box_muller(uniform(key, n + 2), uniform(key, n + 3), z + 2);
    }
    for (i = 0; i < 4; i++) {
        const double std = i < 2 ? m->q_noise_std : m->dq_noise_std;
        y[i] = quantised(std != 0 ? x[i] + std * z[i] : x[i], i < 2 ? m->q_resolution : m->dq_resolution);
    }
    slot = m->measurements[k % L];
    for (i = 0; i < 4; i++) slot[i] = y[i];
    if (first)  /* before step 0 there is nothing: a delayed output shows step 0's measurement */
        for (source = 1; source < L; source++) memcpy(m->measurements[source], y, sizeof(y));
    source = k - m->measurement_delay;
    slot = m->measurements[(source < 0 ? 0 : source) % L];
    m->q_measured[0] = slot[0]; m->q_measured[1] = slot[1];
    m->dq_measured[0] = slot[2]; m->dq_measured[1] = slot[3];
}

void model_get_states(Model *m, double x[]) {
    int i;
    for (i = 0; i < NUMBER_OF_STATES; i++) x[i] = *field(m, &variables[state_vrs[i]]);
}

void model_set_states(Model *m, const double x[]) {
    int i;
    for (i = 0; i < NUMBER_OF_STATES; i++) *field(m, &variables[state_vrs[i]]) = x[i];
    m->outputs_valid = 0;
}

void model_set_time(Model *m, double t) {
    m->time = t;
    m->outputs_valid = 0;
}

int model_get_derivatives(Model *m, double dx[], char *msg, size_t msg_size) {
    int i;
    if (!m->outputs_valid) model_update_outputs(m);
    for (i = 0; i < NUMBER_OF_STATES; i++) {
        const Variable *v = &variables[derivative_vrs[i]];
        dx[i] = *field(m, v);
        if (!isfinite(dx[i])) {
            snprintf(msg, msg_size, "%s = %g at t = %.17g is not finite (q1 = %g, q2 = %g, dq1 = %g, dq2 = %g)",
                     v->name, dx[i], m->time, m->q[0], m->q[1], m->dq[0], m->dq[1]);
            return -1;
        }
    }
    return 0;
}
