/* Calls the ArmController FMI 2 and FMI 3 functions directly, the way an importer written in C would:
 * every law, form and trajectory kind, state save/restore/serialise, reset, and what the FMU must
 * refuse (non-finite measurements, outputs or states the law cannot compute finitely, parameters
 * beyond their bounds, unknown strings, bad scheduler numbers, bad steps, calls after an error), then a
 * seeded random sequence of hostile calls, random schedulers among them. Built and run under AddressSanitizer and UndefinedBehaviorSanitizer by
 * test_controller_fmu_sanitizers.py. Exit status 0 and "driver: all N checks passed" when every
 * check holds. "driver --leak" leaks on purpose, so the test can see that leak detection is active. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"
#include "config.h"
#include "variables.h"

static int checks = 0, failures = 0;
static int errors_logged = 0;
static char last_message[1024];

#define EXPECT(cond) do { \
        checks++; \
        if (!(cond)) { failures++; fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); } \
    } while (0)

#define T 1e-4 /* run.period's default */

static const fmi2ValueReference MEASURED[4] = { VR_q1, VR_q2, VR_dq1, VR_dq2 };
static const fmi2ValueReference OUTPUTS[15] = { VR_tau1, VR_tau2, VR_qd1, VR_qd2, VR_e1, VR_e2, VR_alpha, VR_beta,
                                                VR_lambda, VR_b1, VR_omega_hat, VR_f_hat1, VR_f_hat2, VR_d_hat1,
                                                VR_d_hat2 };

/* ---------------------------------------------------------------- FMI 2 */

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...) {
    va_list args;
    (void)env; (void)name; (void)category;
    va_start(args, message);
    vsnprintf(last_message, sizeof(last_message), message, args);
    va_end(args);
    if (status == fmi2Error) errors_logged++;
}

static void *allocate2(size_t n, size_t size) { return calloc(n, size); }

static const fmi2CallbackFunctions callbacks2 = { logger2, allocate2, free, NULL, NULL };

static fmi2Component new2(void) {
    return fmi2Instantiate("ctrl2", fmi2CoSimulation, INSTANTIATION_TOKEN, "file:///nowhere", &callbacks2, fmi2False,
                           fmi2False);
}

/* Initialise with the strings law, form, friction gain, kind (NULL: the default). */
static fmi2Status init2(fmi2Component c, const char *law, const char *kind) {
    fmi2Status s = fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    if (s != fmi2OK) return s;
    if ((s = fmi2EnterInitializationMode(c)) != fmi2OK) return s;
    if (law) {
        const fmi2ValueReference vr = VR_controller_law;
        if ((s = fmi2SetString(c, &vr, 1, &law)) != fmi2OK) return s;
    }
    if (kind) {
        const fmi2ValueReference vr = VR_trajectory_kind;
        if ((s = fmi2SetString(c, &vr, 1, &kind)) != fmi2OK) return s;
    }
    return fmi2ExitInitializationMode(c);
}

static void measurement(int k, double y[4]) {
    y[0] = 1e-3 * sin(0.01 * k);
    y[1] = -2e-3 * cos(0.013 * k);
    y[2] = 0.1 * cos(0.01 * k);
    y[3] = -0.05;
}

/* Steps first .. first + n - 1 from the measurement above; the 15 outputs of each step. */
static void run2(fmi2Component c, int first, int n, double out[][15]) {
    int k;
    for (k = first; k < first + n; k++) {
        double y[4];
        measurement(k, y);
        EXPECT(fmi2SetReal(c, MEASURED, 4, y) == fmi2OK);
        EXPECT(fmi2GetReal(c, OUTPUTS, 15, out[k - first]) == fmi2OK);
        EXPECT(fmi2DoStep(c, k * T, T, fmi2True) == fmi2OK);
    }
}

static int has(const double out[15], int i) { return isfinite(out[i]); }

static void test_laws2(void) {
    static const char *laws[3] = { "robust", "adaptive", "fuzzy" }, *kinds[2] = { "cosine", "quintic" };
    static double out[50][15];
    int l, k, i;
    for (l = 0; l < 3; l++) {
        for (k = 0; k < 2; k++) {
            fmi2Component c = new2();
            EXPECT(c != NULL);
            EXPECT(init2(c, laws[l], kinds[k]) == fmi2OK);
            run2(c, 0, 50, out);
            /* what each law computes is finite; the robust law has no gains nor estimates */
            for (i = 0; i < 15; i++) EXPECT(has(out[49], i) == (l > 0 || i < 6));
            EXPECT(fmi2Terminate(c) == fmi2OK);
            fmi2FreeInstance(c);
        }
    }
}

static void bad_parameter2(fmi2ValueReference vr, double value, const char *name, const char *problem) {
    fmi2Component c = new2();
    EXPECT(c != NULL);
    EXPECT(fmi2SetReal(c, &vr, 1, &value) == fmi2OK);
    EXPECT(init2(c, NULL, NULL) == fmi2Error);
    EXPECT(strstr(last_message, name) != NULL && strstr(last_message, problem) != NULL);
    EXPECT(fmi2DoStep(c, 0.0, T, fmi2True) == fmi2Error);
    EXPECT(fmi2Reset(c) == fmi2OK);
    EXPECT(init2(c, NULL, NULL) == fmi2OK);
    fmi2FreeInstance(c);
}

static void bad_string2(fmi2ValueReference vr, const char *value, const char *expected) {
    fmi2Component c = new2();
    const fmi2String s = value;
    EXPECT(fmi2SetString(c, &vr, 1, &s) == fmi2Error);
    EXPECT(strstr(last_message, expected) != NULL);
    EXPECT(fmi2EnterInitializationMode(c) == fmi2Error); /* the error state */
    EXPECT(fmi2Reset(c) == fmi2OK);
    EXPECT(init2(c, NULL, NULL) == fmi2OK);
    fmi2FreeInstance(c);
}

/* The scheduler parameters: per input lo, hi; per output 8 centres; per output 8 x 8 sets (variables.h). */
#define SCHEDULER_FIRST VR_controller_scheduler_inputs_e1_1
#define N_SCHEDULER (VR_COUNT - SCHEDULER_FIRST)
#define N_SCHEDULER_INPUTS (2 * FUZZY_INPUTS)
#define N_SCHEDULER_NUMBERS (N_SCHEDULER_INPUTS + FUZZY_OUTPUTS * FUZZY_SETS)

static unsigned int next(void);

/* A valid scheduler drawn at random: universes around 0 of 1e-4 ... 0.1 rad, centres increasing by
 * uneven gaps within the gains' ranges, any sets. vr[] and value[] of all its parameters. */
static void random_scheduler(fmi2ValueReference vr[N_SCHEDULER], double value[N_SCHEDULER]) {
    int i, o, k;
    for (i = 0; i < N_SCHEDULER; i++) vr[i] = SCHEDULER_FIRST + (fmi2ValueReference)i;
    for (i = 0; i < FUZZY_INPUTS; i++) {
        value[2 * i] = -1e-4 * (1 + (double)(next() % 1000));
        value[2 * i + 1] = 1e-4 * (1 + (double)(next() % 1000));
    }
    for (o = 0; o < FUZZY_OUTPUTS; o++) {
        double c = -500.0 + (double)(next() % 500);
        for (k = 0; k < FUZZY_SETS; k++) {
            value[N_SCHEDULER_INPUTS + o * FUZZY_SETS + k] = c;
            c += 1.0 + (double)(next() % 100000) / 997.0;
        }
    }
    for (i = N_SCHEDULER_NUMBERS; i < N_SCHEDULER; i++) value[i] = 1 + (double)(next() % FUZZY_SETS);
}

static void test_scheduler2(void) {
    static double table1[50][15], other[50][15];
    fmi2ValueReference vr[N_SCHEDULER];
    double value[N_SCHEDULER];
    int i, differ = 0;
    fmi2Component c = new2(), d = new2();
    /* a random valid scheduler runs, finite, and gives other gains than Table 1 */
    random_scheduler(vr, value);
    EXPECT(fmi2SetReal(d, vr, N_SCHEDULER, value) == fmi2OK);
    EXPECT(init2(c, "fuzzy", NULL) == fmi2OK && init2(d, "fuzzy", NULL) == fmi2OK);
    run2(c, 0, 50, table1);
    run2(d, 0, 50, other);
    for (i = 0; i < 15; i++) EXPECT(isfinite(other[49][i]));
    for (i = 0; i < 50; i++) differ += table1[i][6] != other[i][6];
    EXPECT(differ > 0);
    fmi2FreeInstance(c);
    fmi2FreeInstance(d);
    /* each number refused by its own rule, naming it */
    bad_parameter2(VR_controller_scheduler_rules_alpha_2_3, 0.0, "controller.scheduler.rules.alpha[2,3]", "set number");
    bad_parameter2(VR_controller_scheduler_rules_b1_8_8, 9.0, "controller.scheduler.rules.b1[8,8]", "set number");
    bad_parameter2(VR_controller_scheduler_rules_beta_4_5, 2.5, "controller.scheduler.rules.beta[4,5]", "set number");
    bad_parameter2(VR_controller_scheduler_rules_lambda_1_1, NAN, "controller.scheduler.rules.lambda[1,1]", "finite");
    bad_parameter2(VR_controller_scheduler_rules_lambda_1_2, -1e300, "controller.scheduler.rules.lambda[1,2]", "set number");
    bad_parameter2(VR_controller_scheduler_centres_beta_3, INFINITY, "controller.scheduler.centres.beta[3]", "finite");
    bad_parameter2(VR_controller_scheduler_centres_alpha_8, 1e300, "controller.scheduler.centres.alpha[8]", "must be in");
    bad_parameter2(VR_controller_scheduler_inputs_e1_1, NAN, "controller.scheduler.inputs.e1[1]", "finite");
    /* and as a whole: a universe with lo >= hi, centres that do not increase */
    bad_parameter2(VR_controller_scheduler_inputs_e2_1, 0.05, "controller.scheduler.inputs.e2", "lo < hi");
    bad_parameter2(VR_controller_scheduler_inputs_e1_2, -0.06, "controller.scheduler.inputs.e1", "lo < hi");
    bad_parameter2(VR_controller_scheduler_centres_lambda_5, -1000.0, "controller.scheduler.centres.lambda[5]",
                   "strictly increasing");
    bad_parameter2(VR_controller_scheduler_centres_b1_1, 500.0, "controller.scheduler.centres.b1[2]",
                   "strictly increasing");
}

static void test_refusals2(void) {
    static double first[40][15], again[40][15];
    fmi2Component c = new2(), twin = new2();
    fmi2FMUstate state = NULL, copy = NULL;
    const fmi2ValueReference vr_q2 = VR_q2, vr_dq1 = VR_dq1, vr_tau1 = VR_tau1;
    const double q1_absurd = 1e300;
    double nan_value = NAN, inf_value = INFINITY, huge = 1e300, q2 = 0.0, tau1;
    size_t size = 0;
    fmi2Byte *bytes;

    EXPECT(init2(c, "fuzzy", NULL) == fmi2OK && init2(twin, "fuzzy", NULL) == fmi2OK);
    run2(c, 0, 20, first);
    run2(twin, 0, 20, again);
    EXPECT(memcmp(first, again, 20 * sizeof(first[0])) == 0);
    EXPECT(fmi2GetFMUstate(c, &state) == fmi2OK);

    /* a non-finite measurement: refused naming it, not stored, the run ended */
    EXPECT(fmi2SetReal(c, &vr_q2, 1, &nan_value) == fmi2Error);
    EXPECT(strstr(last_message, "q2") != NULL && strstr(last_message, "finite") != NULL);
    EXPECT(fmi2GetReal(c, &vr_q2, 1, &q2) == fmi2OK && isfinite(q2));
    EXPECT(fmi2SetReal(c, &vr_q2, 1, &q2) == fmi2Error);
    EXPECT(fmi2DoStep(c, 20 * T, T, fmi2True) == fmi2Error);
    EXPECT(fmi2Terminate(c) == fmi2Error);
    EXPECT(fmi2SetFMUstate(c, state) == fmi2OK);
    EXPECT(fmi2SetReal(c, &vr_dq1, 1, &inf_value) == fmi2Error);
    EXPECT(strstr(last_message, "dq1") != NULL);
    EXPECT(fmi2SetFMUstate(c, state) == fmi2OK);
    run2(c, 20, 20, first);
    run2(twin, 20, 20, again);
    EXPECT(memcmp(first, again, sizeof(first)) == 0); /* as if the refused calls had never been made */

    /* a finite but absurd measurement: refused when the law cannot compute it finitely, the state unchanged */
    EXPECT(fmi2GetFMUstate(c, &state) == fmi2OK);
    EXPECT(fmi2SetReal(c, MEASURED, 1, &huge) == fmi2OK);
    EXPECT(fmi2DoStep(c, 40 * T, T, fmi2True) == fmi2Error);
    EXPECT(strstr(last_message, "not be finite") != NULL || strstr(last_message, "not finite") != NULL);
    EXPECT(fmi2SetFMUstate(c, state) == fmi2OK);
    /* one whose torque itself is not finite: reading it is refused, naming it */
    huge = 1e308;
    EXPECT(fmi2SetReal(c, &vr_dq1, 1, &huge) == fmi2OK);
    EXPECT(fmi2GetReal(c, OUTPUTS, 15, first[0]) == fmi2Error);
    EXPECT(strstr(last_message, "tau1") != NULL && strstr(last_message, "not finite") != NULL);
    EXPECT(fmi2DoStep(c, 40 * T, T, fmi2True) == fmi2Error);
    EXPECT(fmi2SetFMUstate(c, state) == fmi2OK);
    run2(c, 40, 1, first);
    run2(twin, 40, 1, again);
    EXPECT(memcmp(first[0], again[0], sizeof(first[0])) == 0);

    /* the sequence: q1 = 1e300 rad gives 1.8e303 N.m (finite), and the next state would be inf */
    {
        fmi2Component fresh = new2();
        EXPECT(init2(fresh, NULL, NULL) == fmi2OK);
        EXPECT(fmi2SetReal(fresh, MEASURED, 1, &q1_absurd) == fmi2OK);
        EXPECT(fmi2GetReal(fresh, &vr_tau1, 1, &tau1) == fmi2OK && isfinite(tau1) && fabs(tau1) > 1e300);
        EXPECT(fmi2DoStep(fresh, 0.0, T, fmi2True) == fmi2Error);
        EXPECT(strstr(last_message, "omega_hat") != NULL);
        fmi2FreeInstance(fresh);
    }

    /* bad steps */
    {
        const double steps[6] = { 0.0, -T, NAN, INFINITY, 1e300, 2 * T };
        int i;
        for (i = 0; i < 6; i++) {
            EXPECT(fmi2SetFMUstate(c, state) == fmi2OK);
            EXPECT(fmi2DoStep(c, 40 * T, steps[i], fmi2True) == fmi2Error);
            EXPECT(fmi2DoStep(c, 40 * T, T, fmi2True) == fmi2Error);
        }
        EXPECT(fmi2SetFMUstate(c, state) == fmi2OK);
        EXPECT(fmi2DoStep(c, 41 * T, T, fmi2True) == fmi2Error); /* not the FMU's time */
    }

    /* serialised state: round trip, a wrong size and corrupted bytes refused */
    EXPECT(fmi2SerializedFMUstateSize(c, state, &size) == fmi2OK);
    bytes = (fmi2Byte *)malloc(size);
    EXPECT(fmi2SerializeFMUstate(c, state, bytes, size) == fmi2OK);
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size - 1, &copy) == fmi2Error && copy == NULL);
    bytes[size / 3] ^= 0x01;
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &copy) == fmi2Error && copy == NULL);
    bytes[size / 3] ^= 0x01;
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &copy) == fmi2OK);
    free(bytes);
    EXPECT(fmi2SetFMUstate(c, copy) == fmi2OK);
    run2(c, 40, 1, first);
    EXPECT(memcmp(first[0], again[0], sizeof(first[0])) == 0);
    EXPECT(fmi2FreeFMUstate(c, &copy) == fmi2OK && copy == NULL);
    EXPECT(fmi2FreeFMUstate(c, &state) == fmi2OK && state == NULL);
    EXPECT(fmi2Terminate(c) == fmi2OK);
    fmi2FreeInstance(c);
    fmi2FreeInstance(twin);

    /* the absurd parameters that once gave NaN torques, and the range check of each kind */
    bad_parameter2(VR_plant_g, 1e300, "plant.g", "must be in");
    bad_parameter2(VR_controller_eps_p_1, 1e300, "controller.eps_p[1]", "must be in");
    bad_parameter2(VR_controller_rho_2, 1e300, "controller.rho[2]", "must be in");
    bad_parameter2(VR_trajectory_amplitude_1, -1e300, "trajectory.amplitude[1]", "must be in");
    bad_parameter2(VR_trajectory_duration_1, 1e-300, "trajectory.duration[1]", "must be in");
    bad_parameter2(VR_controller_schedule_period, 1e300, "controller.schedule_period", "must be in");
    bad_parameter2(VR_run_period, NAN, "run.period", "finite");
    /* strings: refused when set, naming the value and the valid ones */
    bad_string2(VR_controller_law, "pid", "controller.law = 'pid': must be one of robust|adaptive|fuzzy");
    bad_string2(VR_controller_form, "", "controller.form = '': must be one of norm|elementwise");
    bad_string2(VR_controller_friction_gain, "eq22", "must be one of eq13|eq21");
    bad_string2(VR_trajectory_kind, "Cosine", "must be one of cosine|quintic");
    bad_string2(VR_trajectory_kind, "cosine-and-more-than-sixteen", "longer than");
    bad_string2(VR_trajectory_kind, NULL, "NULL");
    bad_string2(VR_controller_law, "2", "controller.law = '2': must be one of");
    /* a choice given as a number: refused by the real and integer setters, never run as a law */
    {
        const fmi2ValueReference vr = VR_controller_law;
        const double two = 2.0;
        const fmi2Integer one = 1;
        fmi2Component c = new2();
        EXPECT(fmi2SetReal(c, &vr, 1, &two) == fmi2Error);
        EXPECT(strstr(last_message, "controller.law = 2: a String parameter") != NULL);
        EXPECT(fmi2Reset(c) == fmi2OK);
        EXPECT(fmi2SetInteger(c, &vr, 1, &one) == fmi2Error);
        EXPECT(fmi2Reset(c) == fmi2OK);
        EXPECT(init2(c, NULL, NULL) == fmi2OK);
        fmi2FreeInstance(c);
    }
}

/* ---------------------------------------------------------------- FMI 3 */

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env; (void)category;
    snprintf(last_message, sizeof(last_message), "%s", message);
    if (status == fmi3Error) errors_logged++;
}

static fmi3Instance new3(void) {
    return fmi3InstantiateCoSimulation("ctrl3", INSTANTIATION_TOKEN, "/nowhere/", fmi3False, fmi3False, fmi3False,
                                       fmi3False, NULL, 0, NULL, logger3, NULL);
}

static fmi3Status init3(fmi3Instance c, const char *law) {
    fmi3Status s = fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    if (s != fmi3OK) return s;
    if (law) {
        const fmi3ValueReference vr = VR_controller_law;
        if ((s = fmi3SetString(c, &vr, 1, &law, 1)) != fmi3OK) return s;
    }
    return fmi3ExitInitializationMode(c);
}

static fmi3Status step3(fmi3Instance c, double t, double h) {
    fmi3Boolean event, terminate, early;
    fmi3Float64 last = -1.0;
    const fmi3Status s = fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &last);
    if (s == fmi3OK) EXPECT(!event && !terminate && !early && fabs(last - (t + h)) <= 1e-12);
    return s;
}

static void run3(fmi3Instance c, int first, int n, double out[][15]) {
    int k;
    for (k = first; k < first + n; k++) {
        double y[4];
        measurement(k, y);
        EXPECT(fmi3SetFloat64(c, MEASURED, 4, y, 4) == fmi3OK);
        EXPECT(fmi3GetFloat64(c, OUTPUTS, 15, out[k - first], 15) == fmi3OK);
        EXPECT(step3(c, k * T, T) == fmi3OK);
    }
}

static void test_fmi3(void) {
    static double first[30][15], again[30][15], two[30][15];
    const fmi3ValueReference vr_q1 = VR_q1, vr_law = VR_controller_law;
    const char *pid = "pid";
    double nan_value = NAN, huge = 1e300, q1 = 0.0;
    fmi3FMUState state = NULL;
    fmi3Instance c = new3();
    fmi2Component c2 = new2();

    EXPECT(c != NULL && c2 != NULL);
    EXPECT(fmi3SetString(c, &vr_law, 1, &pid, 1) == fmi3Error);
    EXPECT(strstr(last_message, "'pid'") != NULL && strstr(last_message, "robust|adaptive|fuzzy") != NULL);
    EXPECT(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) == fmi3Error); /* Terminated */
    EXPECT(fmi3Reset(c) == fmi3OK);
    EXPECT(init3(c, "adaptive") == fmi3OK);
    EXPECT(init2(c2, "adaptive", NULL) == fmi2OK);
    run3(c, 0, 30, first);
    run2(c2, 0, 30, two);
    EXPECT(memcmp(first, two, sizeof(first)) == 0); /* FMI 2 and FMI 3 give the same doubles */
    EXPECT(fmi3GetFMUState(c, &state) == fmi3OK);

    EXPECT(fmi3SetFloat64(c, &vr_q1, 1, &nan_value, 1) == fmi3Error);
    EXPECT(strstr(last_message, "q1") != NULL);
    EXPECT(fmi3GetFloat64(c, &vr_q1, 1, &q1, 1) == fmi3OK && isfinite(q1));
    EXPECT(fmi3SetFloat64(c, &vr_q1, 1, &q1, 1) == fmi3Error);
    EXPECT(step3(c, 30 * T, T) == fmi3Error);
    EXPECT(fmi3Terminate(c) == fmi3Error);
    EXPECT(fmi3SetFMUState(c, state) == fmi3OK);
    EXPECT(fmi3SetFloat64(c, &vr_q1, 1, &huge, 1) == fmi3OK);
    EXPECT(step3(c, 30 * T, T) == fmi3Error && strstr(last_message, "finite") != NULL);
    EXPECT(fmi3SetFMUState(c, state) == fmi3OK);
    run3(c, 30, 30, first);
    EXPECT(fmi3SetFMUState(c, state) == fmi3OK);
    run3(c, 30, 30, again);
    EXPECT(memcmp(first, again, sizeof(first)) == 0);
    EXPECT(fmi3FreeFMUState(c, &state) == fmi3OK && state == NULL);
    EXPECT(fmi3Terminate(c) == fmi3OK);
    EXPECT(fmi3Terminate(c) == fmi3Error);
    fmi3FreeInstance(c);
    fmi2FreeInstance(c2);
}

/* ---------------------------------------------------------------- seeded hostile calls (FMI 2) */

static unsigned int seed = 20221;

static unsigned int next(void) {
    seed = seed * 1103515245u + 12345u;
    return (seed >> 8) & 0xffffff;
}

static double hostile(void) {
    static const double values[12] = { 0.0, -0.0, 1e-3, -0.5, 3.0, 1e6, 1e300, -1e300, 1e308, NAN, INFINITY, -INFINITY };
    return values[next() % 12];
}

typedef enum { S_INSTANTIATED = 1, S_INIT = 2, S_STEP = 4, S_TERMINATED = 8, S_ERROR = 16 } Expected;
enum { SET_INPUT, SET_PARAMETER, SET_LAW, DO_STEP, GET_OUTPUTS, SETUP, ENTER_INIT, EXIT_INIT, TERMINATE, RESET,
       GET_STATE, SET_STATE, SET_SCHEDULER, N_CALLS };

/* Where the FMI 2.0 Co-Simulation state table (4.2.4) allows each call (getters also before initialisation). */
static const int allowed_in[N_CALLS] = {
    [SET_INPUT] = S_INSTANTIATED | S_INIT | S_STEP, [SET_PARAMETER] = S_INSTANTIATED | S_INIT,
    [SET_LAW] = S_INSTANTIATED | S_INIT, [DO_STEP] = S_STEP, [GET_OUTPUTS] = 31, [SETUP] = S_INSTANTIATED,
    [ENTER_INIT] = S_INSTANTIATED, [EXIT_INIT] = S_INIT, [TERMINATE] = S_STEP, [RESET] = 31, [GET_STATE] = 31,
    [SET_STATE] = 31, [SET_SCHEDULER] = S_INSTANTIATED | S_INIT,
};

/* 100000 calls in random order and state, with hostile values: no call succeeds where the state table forbids it
 * (in particular after an error), and every output the law computes is finite after an OK step. */
static void test_random2(void) {
    const char *laws[4] = { "robust", "adaptive", "fuzzy", "pid" };
    fmi2Component c = new2();
    fmi2FMUstate saved = NULL;
    int state = S_INSTANTIATED, saved_state = 0, law = 2, saved_law = 2, pending_law = 2, saved_pending = 2, i;
    int violations = 0, ok_steps = 0;
    double t = 0.0, saved_t = 0.0, out[15];
    for (i = 0; i < 100000; i++) {
        /* half the calls follow the usual path out of the current state, so that runs get far */
        static const int usual[5][2] = { { ENTER_INIT, SETUP }, { EXIT_INIT, SET_LAW }, { DO_STEP, SET_INPUT },
                                         { RESET, GET_OUTPUTS }, { SET_STATE, RESET } };
        const int from = state == S_INSTANTIATED ? 0 : state == S_INIT ? 1 : state == S_STEP ? 2
                         : state == S_TERMINATED ? 3 : 4;
        const int what = next() % 2 ? usual[from][next() % 2] : (int)(next() % N_CALLS);
        fmi2Status s = fmi2OK;
        switch (what) {
        case SET_INPUT: {
            const fmi2ValueReference vr = MEASURED[next() % 4];
            const double v = next() % 3 ? 1e-3 * (double)(next() % 100) : hostile();
            s = fmi2SetReal(c, &vr, 1, &v);
            break;
        }
        case SET_PARAMETER: {  /* a law's parameter (a string parameter's vr too: refused) or a scheduler number */
            const fmi2ValueReference vr = VR_run_period + next() % (VR_COUNT - VR_run_period);
            const double v = next() % 2 ? (vr >= SCHEDULER_FIRST + N_SCHEDULER_NUMBERS ? 1 + (double)(next() % 10)
                                           : vr >= SCHEDULER_FIRST ? 0.01 * (double)(next() % 5) : 1e-4)
                                        : hostile();
            s = fmi2SetReal(c, &vr, 1, &v);
            break;
        }
        case SET_SCHEDULER: {  /* a whole scheduler, valid or with one hostile number */
            fmi2ValueReference vr[N_SCHEDULER];
            double v[N_SCHEDULER];
            random_scheduler(vr, v);
            if (next() % 4 == 0) v[next() % N_SCHEDULER] = hostile();
            s = fmi2SetReal(c, vr, N_SCHEDULER, v);
            break;
        }
        case SET_LAW: {
            const fmi2ValueReference vr = VR_controller_law;
            const int l = (int)(next() % 4);
            const fmi2String value = laws[l];
            s = fmi2SetString(c, &vr, 1, &value);
            if (s == fmi2OK) pending_law = l;
            if (l == 3 && s == fmi2OK) violations++; /* no C code: must be refused */
            break;
        }
        case DO_STEP: {
            const double h = next() % 4 ? T : hostile();
            s = fmi2DoStep(c, next() % 8 ? t : t + 1.0, h, fmi2True);
            if (s == fmi2OK) {
                int j;
                ok_steps++;
                t += h;
                if (fmi2GetReal(c, OUTPUTS, 15, out) != fmi2OK) violations++;
                else
                    for (j = 0; j < 15; j++)
                        if ((law != 0 || j < 6) && !isfinite(out[j])) violations++;
            }
            break;
        }
        case GET_OUTPUTS:
            s = fmi2GetReal(c, OUTPUTS, 15, out);
            if (s == fmi2OK && state == S_STEP) {
                int j;
                for (j = 0; j < 15; j++)
                    if ((law != 0 || j < 6) && !isfinite(out[j])) violations++;
            }
            break;
        case SETUP:
            s = fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
            break;
        case ENTER_INIT:
            s = fmi2EnterInitializationMode(c);
            break;
        case EXIT_INIT:
            s = fmi2ExitInitializationMode(c);
            break;
        case TERMINATE:
            s = fmi2Terminate(c);
            break;
        case RESET:
            s = fmi2Reset(c);
            break;
        case GET_STATE:
            s = fmi2GetFMUstate(c, &saved);
            break;
        case SET_STATE:
            s = saved ? fmi2SetFMUstate(c, saved) : fmi2OK;
            break;
        }
        if (s == fmi2OK && !(allowed_in[what] & state)) violations++;
        if (s != fmi2OK) { state = S_ERROR; continue; }
        /* the state the standard says the FMU is in now */
        switch (what) {
        case ENTER_INIT: state = S_INIT; break;
        case EXIT_INIT: state = S_STEP; law = pending_law; t = 0.0; break;
        case TERMINATE: state = S_TERMINATED; break;
        case RESET: state = S_INSTANTIATED; pending_law = 2; break;
        case GET_STATE: saved_state = state; saved_t = t; saved_law = law; saved_pending = pending_law; break;
        case SET_STATE:
            if (saved) { state = saved_state; t = saved_t; law = saved_law; pending_law = saved_pending; }
            break;
        default: break;
        }
    }
    EXPECT(violations == 0);
    EXPECT(ok_steps > 100);
    printf("driver: %d random calls, %d OK steps, %d violations\n", i, ok_steps, violations);
    if (saved) fmi2FreeFMUstate(c, &saved);
    fmi2FreeInstance(c);
}

int main(int argc, char **argv) {
    if (argc > 1 && strcmp(argv[1], "--leak") == 0) {
        fmi2Component c = new2(); /* never freed */
        printf("driver: leaked an instance at %p\n", (void *)c);
        return 0;
    }
    test_laws2();
    test_refusals2();
    test_scheduler2();
    test_fmi3();
    test_random2();
    if (failures) {
        fprintf(stderr, "driver: %d of %d checks failed\n", failures, checks);
        return 1;
    }
    printf("driver: all %d checks passed (%d errors logged)\n", checks, errors_logged);
    return 0;
}
