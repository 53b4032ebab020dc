#include <math.h>
#include <stdio.h>
#include "integrator.h"

long integrator_substeps(double h, double h_max) {
    double estimate = ceil(h / h_max);
    long n;
    if (!(estimate >= 1.0)) return 1;
    if (!(estimate <= MAX_SUBSTEPS)) return 0;
    n = (long)estimate;
    /* ceil of a rounded quotient can be one off either way: settle on exact comparisons */
    while (n > 1 && h / (double)(n - 1) <= h_max) n--;
    while (h / (double)n > h_max) n++;
    return n;
}

static void derivative(Model *m, const double x[4], const double d[2], double dx[4]) {
    dx[0] = x[2];
    dx[1] = x[3];
    model_accelerations(m, x, d, dx + 2, NULL);
}

static int all_finite(const double x[4]) {
    return isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]) && isfinite(x[3]);
}

int model_do_step(Model *m, double t_start, double h, char *msg, size_t msg_size) {
    long n;
    double hs;
    double x[4] = { m->q[0], m->q[1], m->dq[0], m->dq[1] };
    double d0[2], dmid[2], d1[2];
    long k;
    int i;

    /* the master's steps are all of one size: count their sub-steps once */
    if (!(m->substeps.valid && h == m->substeps.h && m->h_max == m->substeps.h_max)) {
        m->substeps.n = integrator_substeps(h, m->h_max);
        m->substeps.h = h;
        m->substeps.h_max = m->h_max;
        m->substeps.valid = 1;
    }
    n = m->substeps.n;
    if (n == 0) {
        snprintf(msg, msg_size, "communicationStepSize = %g needs more than %.0f sub-steps of h_max = %g; "
                 "the step is refused", h, MAX_SUBSTEPS, m->h_max);
        return -1;
    }
    hs = h / (double)n;
    model_disturbance(m, t_start, d0);
    for (k = 0; k < n; k++) {
        /* times from the step count, so they never drift; the last one is the communication point */
        const double t1 = (k + 1 == n) ? t_start + h : t_start + (double)(k + 1) * hs;
        double k1[4], k2[4], k3[4], k4[4], xs[4];
        model_disturbance(m, t_start + ((double)k + 0.5) * hs, dmid);
        model_disturbance(m, t1, d1);

        derivative(m, x, d0, k1);
        for (i = 0; i < 4; i++) xs[i] = x[i] + 0.5 * hs * k1[i];
        derivative(m, xs, dmid, k2);
        for (i = 0; i < 4; i++) xs[i] = x[i] + 0.5 * hs * k2[i];
        derivative(m, xs, dmid, k3);
        for (i = 0; i < 4; i++) xs[i] = x[i] + hs * k3[i];
        derivative(m, xs, d1, k4);
        for (i = 0; i < 4; i++) xs[i] = x[i] + hs / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);

        if (!all_finite(xs)) {
            snprintf(msg, msg_size,
                     "state became non-finite in the sub-step from t = %.17g to t = %.17g "
                     "(q1 = %g, q2 = %g, dq1 = %g, dq2 = %g before it); the step is abandoned",
                     t_start + (double)k * hs, t1, x[0], x[1], x[2], x[3]);
            m->q[0] = x[0]; m->q[1] = x[1]; m->dq[0] = x[2]; m->dq[1] = x[3];
            m->time = t_start + (double)k * hs;
            m->outputs_valid = 0;
            return -1;
        }
        for (i = 0; i < 4; i++) x[i] = xs[i];
        d0[0] = d1[0]; d0[1] = d1[1];
    }
    {
        const double q0[2] = { m->q[0], m->q[1] }, dq0[2] = { m->dq[0], m->dq[1] }, time0 = m->time;
        double out[6];
        m->q[0] = x[0]; m->q[1] = x[1]; m->dq[0] = x[2]; m->dq[1] = x[3];
        m->time = t_start + h;
        model_update_outputs(m);
        out[0] = m->ddq[0]; out[1] = m->ddq[1];
        out[2] = m->tau_f[0]; out[3] = m->tau_f[1];
        out[4] = m->tau_d[0]; out[5] = m->tau_d[1];
        for (i = 0; i < 6; i++) {
            if (!isfinite(out[i])) {
                static const char *const names[6] = { "ddq1", "ddq2", "tau_f1", "tau_f2", "tau_d1", "tau_d2" };
                snprintf(msg, msg_size, "output %s = %g at t = %.17g is not finite (the state is); the step is "
                         "refused, the state left at t = %.17g", names[i], out[i], m->time, time0);
                m->q[0] = q0[0]; m->q[1] = q0[1]; m->dq[0] = dq0[0]; m->dq[1] = dq0[1];
                m->time = time0;
                m->outputs_valid = 0;
                return -1;
            }
        }
    }
    return 0;
}
