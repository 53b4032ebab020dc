/* The laws' arithmetic (see law.h). Every expression keeps the operand order of the Python
 * kernels: floating-point addition is not associative, and the FMU promises the same doubles. */
#include <math.h>
#include "law.h"

#define N_SEG (FUZZY_SETS - 1)

/* Python's min/max on two floats: the first argument unless the second is strictly beyond it. */
static double py_min(double a, double b) { return b < a ? b : a; }
static double py_max(double a, double b) { return b > a ? b : a; }

/* --- the robust part: Y (pi0 + u) and sigma (eq. 4, 5, 36, 37) ------------------------- */

static double saturate(double w, double rho, double eps)
{
    /* -rho sgn(w) outside the boundary layer |w| <= eps, -rho w / eps inside (eq. 37) */
    if (w > eps) return -rho;
    if (w < -eps) return rho;
    return -rho * w / eps;
}

typedef struct {
    double yth[2], s[2], e[2];
} RobustPart;

/* 0, or -1 for a form of the robust term without C code */
static int robust_part(const LawParameters *p, const double q[2], const double dq[2],
                       const Desired *d, RobustPart *out)
{
    const double e1 = q[0] - d->q[0], e2 = q[1] - d->q[1];
    const double de1 = dq[0] - d->dq[0], de2 = dq[1] - d->dq[1];
    const double v1 = d->dq[0] - p->Lambda[0] * e1;   /* qr' */
    const double v2 = d->dq[1] - p->Lambda[1] * e2;
    const double a1 = d->ddq[0] - p->Lambda[0] * de1; /* qr'' */
    const double a2 = d->ddq[1] - p->Lambda[1] * de2;
    const double s1 = dq[0] - v1;                     /* sigma = e' + Lambda e */
    const double s2 = dq[1] - v2;
    /* the distinct entries of Y (eq. 7; docs/paper.md §2): y15 = y14, y26 = y16, y21 = y24 = y25 = 0 */
    const double c2 = cos(q[1]), sn2 = sin(q[1]);
    const double y11 = a1;
    const double y12 = a1 + a2;
    const double y13 = c2 * (2.0 * a1 + a2) - sn2 * (dq[1] * v1 + dq[0] * v2 + dq[1] * v2);
    const double y14 = p->g * cos(q[0]);
    const double y16 = p->g * cos(q[0] + q[1]);
    const double y22 = y12;
    const double y23 = c2 * a1 + sn2 * dq[0] * v1;
    double w[6], u[6], th[6];
    int i;
    /* w = Y^T sigma */
    w[0] = y11 * s1;
    w[1] = y12 * s1 + y22 * s2;
    w[2] = y13 * s1 + y23 * s2;
    w[3] = y14 * s1;
    w[4] = w[3];
    w[5] = y16 * s1 + y16 * s2;
    switch (p->form) {
    case FORM_ELEMENTWISE:
        for (i = 0; i < 6; i++) u[i] = saturate(w[i], p->rho[i], p->eps_p[i]);
        break;
    case FORM_NORM: {
        const double nw = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3]
                               + w[4] * w[4] + w[5] * w[5]);
        const double r = -p->rho_norm / py_max(nw, p->eps_p[0]);
        for (i = 0; i < 6; i++) u[i] = r * w[i];
        break;
    }
    default:
        return -1;
    }
    for (i = 0; i < 6; i++) th[i] = p->pi0[i] + u[i];
    out->yth[0] = y11 * th[0] + y12 * th[1] + y13 * th[2] + y14 * th[3] + y14 * th[4] + y16 * th[5];
    out->yth[1] = y22 * th[1] + y23 * th[2] + y16 * th[5];
    out->s[0] = s1;
    out->s[1] = s2;
    out->e[0] = e1;
    out->e[1] = e2;
    return 0;
}

/* --- the fuzzy scheduler (Table 1 or a file's; Mamdani min/max, centroid; docs/paper.md §7) */

static void trapezoid(double t1, double f1, double t2, double f2, double *i0, double *i1)
{
    /* (integral f dt, integral t f dt) of the line from (t1, f1) to (t2, f2) */
    const double h = t2 - t1;
    *i0 = 0.5 * h * (f1 + f2);
    *i1 = h * (t1 * (2.0 * f1 + f2) + t2 * (f1 + 2.0 * f2)) / 6.0;
}

static double clipped(double t, double a, double b)
{
    return py_max(py_min(a, 1.0 - t), py_min(b, t));
}

/* (integral f dt, integral t f dt) over one output segment, sampled as scikit-fuzzy samples it
 * with m cells (m = 0: exactly); controller/fuzzy/fast.py explains the three shapes and the
 * chord of the sample cell around the corner tc. */
static void segment_integrals(double a, double b, int m, double *r0, double *r1)
{
    double tc, i0, i1, j0 = 0.0, j1 = 0.0, k0, k1, l0, l1;
    if (a >= 0.5 && b >= 0.5) {
        tc = 0.5;
        trapezoid(0.0, a, 1.0 - a, a, &i0, &i1);
        trapezoid(1.0 - a, a, 0.5, 0.5, &j0, &j1);
        trapezoid(0.5, 0.5, b, b, &k0, &k1);
        trapezoid(b, b, 1.0, b, &l0, &l1);
    } else if (a <= b) {
        tc = a;
        trapezoid(0.0, a, a, a, &i0, &i1);
        trapezoid(a, a, b, b, &k0, &k1);
        trapezoid(b, b, 1.0, b, &l0, &l1);
    } else {
        tc = 1.0 - b;
        trapezoid(0.0, a, 1.0 - a, a, &i0, &i1);
        trapezoid(1.0 - a, a, tc, b, &k0, &k1);
        trapezoid(tc, b, 1.0, b, &l0, &l1);
    }
    i0 += j0 + k0 + l0;
    i1 += j1 + k1 + l1;
    *r0 = i0;
    *r1 = i1;
    if (m == 0 || !(0.0 < tc && tc < 1.0)) return;
    {
        const double j = floor(tc * m);
        const double cuts[2] = {1.0 - a, b};
        double tl = j / m, tr = (j + 1) / m, fl, fc, fr, c0, c1, ll0, ll1, rr0, rr1;
        int n;
        for (n = 0; n < 2; n++) {
            const double cut = cuts[n];
            if (0.0 < cut && cut < 1.0) {
                if (tl < cut && cut <= tc) tl = cut;
                if (tc <= cut && cut < tr) tr = cut;
            }
        }
        if (!(tl < tc && tc < tr)) return;
        fl = clipped(tl, a, b);
        fc = clipped(tc, a, b);
        fr = clipped(tr, a, b);
        trapezoid(tl, fl, tr, fr, &c0, &c1);
        trapezoid(tl, fl, tc, fc, &ll0, &ll1);
        trapezoid(tc, fc, tr, fr, &rr0, &rr1);
        *r0 = i0 + c0 - ll0 - rr0;
        *r1 = i1 + c1 - ll1 - rr1;
    }
}

static void memberships(double e, double lo, double width, int *seg, double *mu_a, double *mu_b)
{
    /* segment s, membership in set s and in set s + 1 of an input clipped to the universe */
    const double u = (e - lo) / width;
    int s;
    if (u <= 0.0) { *seg = 0; *mu_a = 1.0; *mu_b = 0.0; return; }
    if (u >= N_SEG) { *seg = N_SEG - 1; *mu_a = 0.0; *mu_b = 1.0; return; }
    s = (int)u;
    if (s > N_SEG - 1) s = N_SEG - 1;
    *seg = s;
    *mu_b = u - s;
    *mu_a = 1.0 - *mu_b;
}

void fuzzy_gains(const LawParameters *p, double e1, double e2, double out[4])
{
    double cut[FUZZY_OUTPUTS][FUZZY_SETS] = {{0.0}};
    double mu1[2], mu2[2];
    int s1, s2, di, dj, o, s;
    if (isnan(e1) || isnan(e2)) { /* a diverged run: no gains rather than made-up ones */
        for (o = 0; o < FUZZY_OUTPUTS; o++) out[o] = NAN;
        return;
    }
    memberships(e1, p->in_lo[0], p->in_width[0], &s1, &mu1[0], &mu1[1]);
    memberships(e2, p->in_lo[1], p->in_width[1], &s2, &mu2[0], &mu2[1]);
    for (di = 0; di < 2; di++) {
        for (dj = 0; dj < 2; dj++) {
            const double w = py_min(mu1[di], mu2[dj]);
            if (w > 0.0) {
                for (o = 0; o < FUZZY_OUTPUTS; o++) {
                    const int k = p->rules[s1 + di][s2 + dj][o];
                    if (w > cut[o][k]) cut[o][k] = w;
                }
            }
        }
    }
    for (o = 0; o < FUZZY_OUTPUTS; o++) {
        double area = 0.0, moment = 0.0;
        for (s = 0; s < N_SEG; s++) {
            const double a = cut[o][s], b = cut[o][s + 1];
            double i0, i1;
            if (a == 0.0 && b == 0.0) continue;
            segment_integrals(a, b, p->out_cells[o], &i0, &i1);
            if (p->out_even[o]) {  /* in units of the common width, as the expression below expects */
                area += i0;
                moment += s * i0 + i1;
            } else {               /* x = c_s + w t on segment s of width w: dx = w dt */
                const double c = p->out_centres[o][s], w = p->out_centres[o][s + 1] - c;
                area += w * i0;
                moment += w * (c * i0 + w * i1);
            }
        }
        out[o] = p->out_even[o] ? p->out_lo[o] + p->out_width[o] * moment / area : moment / area;
    }
}

int fuzzy_evenly_spaced(const double c[FUZZY_SETS])
{
    const double w = (c[N_SEG] - c[0]) / N_SEG;
    double worst = 0.0;
    int k;
    for (k = 0; k < FUZZY_SETS; k++) {
        const double d = fabs(c[k] - (c[0] + (double)k * w));
        if (d > worst || isnan(d)) worst = d;  /* numpy's max: a NaN wins */
    }
    return worst <= 1e-12 * (c[N_SEG] - c[0]);
}

/* --- the laws ---------------------------------------------------------------------------- */

void law_reset(const LawParameters *p, LawState *s)
{
    int i;
    (void)p;
    for (i = 0; i < 3; i++) s->x[i] = 0.0;        /* eq. 13: every state starts at zero */
    for (i = 0; i < 4; i++) s->held_gains[i] = NAN;
    s->step_index = 0;
}

int law_evaluate(const LawParameters *p, const LawState *s, const double q[2], const double dq[2],
                 const Desired *d, LawOutputs *out)
{
    double *sig = out->signals, gains[4], gain_f;
    RobustPart r;
    int i;
    /* each law and form by its own case; any other is an error, never one run as another */
    if (robust_part(p, q, dq, d, &r) != 0) return -1;
    for (i = 0; i < SIG_COUNT; i++) sig[i] = NAN;  /* NaN where the law has no such signal */
    sig[SIG_qd1] = d->q[0];
    sig[SIG_qd2] = d->q[1];
    sig[SIG_e1] = r.e[0];
    sig[SIG_e2] = r.e[1];
    out->dx[0] = out->dx[1] = out->dx[2] = 0.0;
    switch (p->law) {
    case LAW_ROBUST: /* tau = Y (pi0 + u) - K sigma (eq. 36) */
        out->tau[0] = r.yth[0] - p->K[0] * r.s[0];
        out->tau[1] = r.yth[1] - p->K[1] * r.s[1];
        return 0;
    case LAW_ADAPTIVE:
        gains[0] = p->alpha;
        gains[1] = p->beta;
        gains[2] = p->lambda;
        gains[3] = p->b1;
        break;
    case LAW_FUZZY:
        if (s->step_index % p->steps_per_schedule == 0) {
            fuzzy_gains(p, q[0] - d->q[0], q[1] - d->q[1], gains);
        } else {
            for (i = 0; i < 4; i++) gains[i] = s->held_gains[i];
        }
        break;
    default:
        return -1;
    }
    switch (p->friction_gain) {
    case FRICTION_EQ13:
        gain_f = gains[1] * gains[1] * gains[0];              /* beta^2 alpha (eq. 13) */
        break;
    case FRICTION_EQ21:
        gain_f = gains[1] * gains[1] * gains[0] * gains[0];   /* beta^2 alpha^2 (eq. 21, §A3) */
        break;
    default:
        return -1;
    }
    {
        /* the proposed law (eq. 8, 13, 14; docs/paper.md §5) from the state x_k */
        const double alpha = gains[0], beta = gains[1], lam = gains[2], b1 = gains[3];
        const double z1 = alpha * s->x[0], z2 = alpha * s->x[1];
        const double den1 = z1 * z1 + 1.0, den2 = z2 * z2 + 1.0;
        const double fh1 = gain_f * atan(z1) / den1, fh2 = gain_f * atan(z2) / den2;
        const double dh1 = lam / den1, dh2 = lam / den2;
        const double ns = sqrt(r.s[0] * r.s[0] + r.s[1] * r.s[1]);
        const double k = -s->x[2] / py_max(ns, p->eps_d); /* eq. 14: u_d = -omega_hat sigma / max(||sigma||, eps_d) */
        const double ud1 = k * r.s[0], ud2 = k * r.s[1];
        out->tau[0] = r.yth[0] - fh1 + dh1 + ud1 - p->K[0] * r.s[0];
        out->tau[1] = r.yth[1] - fh2 + dh2 + ud2 - p->K[1] * r.s[1];
        sig[SIG_alpha] = alpha;
        sig[SIG_beta] = beta;
        sig[SIG_lambda] = lam;
        sig[SIG_b1] = b1;
        sig[SIG_omega_hat] = s->x[2];
        sig[SIG_f_hat1] = fh1;
        sig[SIG_f_hat2] = fh2;
        sig[SIG_d_hat1] = dh1;
        sig[SIG_d_hat2] = dh2;
        /* dx/dt = (sigma1, sigma2, b1 ||sigma||) */
        out->dx[0] = r.s[0];
        out->dx[1] = r.s[1];
        out->dx[2] = b1 * ns;
    }
    return 0;
}

int law_commit(const LawParameters *p, LawState *s, const LawOutputs *out)
{
    const double h = p->period;
    if (p->law != LAW_ROBUST) {
        const double x[3] = { s->x[0] + h * out->dx[0], s->x[1] + h * out->dx[1], s->x[2] + h * out->dx[2] };
        int i;
        for (i = 0; i < 3; i++)
            if (!isfinite(x[i])) return i + 1;
        for (i = 0; i < 3; i++) s->x[i] = x[i];
        s->held_gains[0] = out->signals[SIG_alpha];
        s->held_gains[1] = out->signals[SIG_beta];
        s->held_gains[2] = out->signals[SIG_lambda];
        s->held_gains[3] = out->signals[SIG_b1];
    }
    s->step_index++;
    return 0;
}
