/* The part of an FMU instance that does not depend on the FMI version or the model: state machine,
 * initialisation, variable checks, FMU state snapshots, the communication step, Model Exchange's access to the
 * continuous state, and reset.
 * Both wrappers are thin shells over these functions; nothing here knows which FMI version called.
 *
 * The functions are static and defined here, so each wrapper carries its own copy: a wrapper is
 * then one translation unit, which the FMI 2 SourceFiles list and any build that links both
 * wrappers together (tests/fmu/test_fmu_sanitizers.py) rely on.
 *
 * Functions returning int give 0, or -1 after reporting the reason through hooks->log_error.
 * `f` is the calling FMI function's name, the prefix of every message.
 *
 * Every error puts the instance in the state Error (FMI 2: "error"; FMI 3: Terminated, entered by an
 * fmi3Error): from there only the calls the standard allows after an error succeed (the wrappers' tables);
 * fmi*Reset, fmi*SetFMUState with a state saved before, or fmi*FreeInstance leave it. */
#ifndef TWOLINKARM_INSTANCE_H
#define TWOLINKARM_INSTANCE_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

typedef enum {
    Instantiated = 1 << 0,
    InitializationMode = 1 << 1,
    StepMode = 1 << 2,          /* FMI 2: stepComplete */
    Terminated = 1 << 3,
    Error = 1 << 4,
    EventMode = 1 << 5,         /* Model Exchange only */
    ContinuousTimeMode = 1 << 6 /* Model Exchange only */
} State;

#define ANY_STATE (Instantiated | InitializationMode | StepMode | Terminated | Error | EventMode | ContinuousTimeMode)
/* After initialisation, before termination: parameters are fixed, inputs may be set. */
#define RUNNING (StepMode | EventMode | ContinuousTimeMode)

typedef struct Instance Instance;

/* What differs between the FMI versions: how an error reaches the importer, and where memory comes from. */
typedef struct {
    void (*log_error)(const Instance *inst, const char *message);
    void *(*allocate)(const Instance *inst, size_t size);
    void (*deallocate)(const Instance *inst, void *p);
} InstanceHooks;

/* The first member of each wrapper's instance, so that a pointer to one is a pointer to the other. */
struct Instance {
    Model model;
    State state;
    int model_exchange; /* instantiated for Model Exchange: initialisation ends in EventMode, not StepMode */
    int logging_on;
    double start_time;
    const InstanceHooks *hooks;
};

/* FMU state: a copy of the model and the instance state; plain data, so serialisation is a copy of bytes. */
typedef struct {
    Model model;
    State state;
    double start_time;
} Snapshot;

#if defined(__GNUC__)
__attribute__((format(printf, 2, 3)))
#endif
static int instance_fail(Instance *inst, const char *fmt, ...) {
    char message[1024];
    va_list args;
    va_start(args, fmt);
    vsnprintf(message, sizeof(message), fmt, args);
    va_end(args);
    inst->state = Error;
    inst->hooks->log_error(inst, message);
    return -1;
}

/* After instantiation and in reset: defaults, start time 0, Instantiated. */
static void instance_reset(Instance *inst) {
    model_set_defaults(&inst->model);
    inst->start_time = 0;
    inst->state = Instantiated;
}

/* Every FMI function first checks that the instance may be called in its current state. */
static int instance_enter(Instance *inst, const char *f, int allowed) {
    if (!(inst->state & allowed)) return instance_fail(inst, "%s must not be called in the current state", f);
    return 0;
}

static int instance_set_start_time(Instance *inst, const char *f, double start_time) {
    if (!isfinite(start_time)) return instance_fail(inst, "%s: startTime = %g is not finite", f, start_time);
    inst->start_time = start_time;
    return 0;
}

static int instance_exit_initialization(Instance *inst) {
    char msg[256];
    if (model_check_parameters(&inst->model, msg, sizeof(msg)) != 0) return instance_fail(inst, "%s", msg);
    model_initialize(&inst->model, inst->start_time);
#ifdef HAS_MEASUREMENT
    /* Co-Simulation measures at its communication points, this one the first; Model Exchange has none */
    inst->model.sampled = !inst->model_exchange;
    if (inst->model.sampled) model_measure(&inst->model, 1);
#endif
    inst->state = inst->model_exchange ? EventMode : StepMode;
    return 0;
}

#ifdef HAS_MEASUREMENT
/* In Initialization Mode an output is what initialisation will make it (FMI's initial="calculated"): an importer
 * that exchanges values before it leaves that mode (libcosim) hands the controller the initial state and
 * measurement, as one that reads them after it does. The model of `vr` to read: a copy of the model initialised
 * there, or the model itself (any other variable or mode, or parameters that initialisation would refuse). */
static Model *instance_model_to_read(Instance *inst, unsigned int vr, Model *scratch) {
    char msg[256];
    if (inst->state != InitializationMode || model_variable_kind(vr) != VAR_OUTPUT) return &inst->model;
    if (model_check_parameters(&inst->model, msg, sizeof(msg)) != 0) return &inst->model;
    *scratch = inst->model;
    model_initialize(scratch, inst->start_time);
    scratch->sampled = !inst->model_exchange;
    if (scratch->sampled) model_measure(scratch, 1);
    return scratch;
}
#endif

static int instance_get(Instance *inst, const char *f, unsigned int vr, double *value) {
    char msg[256];
    Model *m = &inst->model;
#ifdef HAS_MEASUREMENT
    Model scratch;
    m = instance_model_to_read(inst, vr, &scratch);
#endif
    if (model_get(m, vr, value, msg, sizeof(msg)) != 0) return instance_fail(inst, "%s: %s", f, msg);
    return 0;
}

/* Inputs may be set in any state that allows setting; parameters only before initialisation ends. */
static int instance_may_set(Instance *inst, const char *f, unsigned int vr) {
    const int kind = model_variable_kind(vr);
    if (kind != VAR_INPUT && kind != VAR_PARAMETER)
        return instance_fail(inst, "%s: value reference %u is not an input or a parameter", f, vr);
    if (kind != VAR_INPUT && (inst->state & RUNNING))
        return instance_fail(inst, "%s: parameter %s is fixed after initialisation", f, model_variable_name(vr));
    return 0;
}

static int instance_set(Instance *inst, const char *f, unsigned int vr, double value) {
    char msg[256];
    if (instance_may_set(inst, f, vr) != 0) return -1;
    if (model_set(&inst->model, vr, value, msg, sizeof(msg)) != 0) return instance_fail(inst, "%s: %s", f, msg);
    return 0;
}

#ifdef HAS_INTEGER_VARIABLES
static int instance_get_integer(Instance *inst, const char *f, unsigned int vr, int *value) {
    char msg[256];
    if (model_get_integer(&inst->model, vr, value, msg, sizeof(msg)) != 0) return instance_fail(inst, "%s: %s", f, msg);
    return 0;
}

static int instance_set_integer(Instance *inst, const char *f, unsigned int vr, int value) {
    char msg[256];
    if (instance_may_set(inst, f, vr) != 0) return -1;
    if (model_set_integer(&inst->model, vr, value, msg, sizeof(msg)) != 0) return instance_fail(inst, "%s: %s", f, msg);
    return 0;
}
#endif

#ifdef HAS_STRING_VARIABLES
static int instance_get_string(Instance *inst, const char *f, unsigned int vr, const char **value) {
    if (model_get_string(&inst->model, vr, value) != 0)
        return instance_fail(inst, "%s: value reference %u is not a string variable", f, vr);
    return 0;
}

static int instance_set_string(Instance *inst, const char *f, unsigned int vr, const char *value) {
    char msg[512];
    if (instance_may_set(inst, f, vr) != 0) return -1;
    if (model_set_string(&inst->model, vr, value, msg, sizeof(msg)) != 0) return instance_fail(inst, "%s: %s", f, msg);
    return 0;
}
#endif

/* `name` is the FMU state argument's name, which the FMI versions spell differently. */
static int instance_get_fmu_state(Instance *inst, const char *f, const char *name, void **fmu_state) {
    Snapshot *s;
    if (!fmu_state) return instance_fail(inst, "%s: %s is NULL", f, name);
    s = (Snapshot *)*fmu_state;
    if (!s) {
        s = (Snapshot *)inst->hooks->allocate(inst, sizeof(Snapshot));
        if (!s) return instance_fail(inst, "%s: out of memory", f);
        *fmu_state = s;
    }
    s->model = inst->model;
    s->state = inst->state;
    s->start_time = inst->start_time;
    return 0;
}

static int instance_set_fmu_state(Instance *inst, const char *f, const char *name, const void *fmu_state) {
    const Snapshot *s = (const Snapshot *)fmu_state;
    if (!s) return instance_fail(inst, "%s: %s is NULL", f, name);
    if ((s->state == StepMode && inst->model_exchange) ||
        ((s->state & (EventMode | ContinuousTimeMode)) && !inst->model_exchange))
        return instance_fail(inst, "%s: %s was saved by an instance of the other interface", f, name);
    inst->model = s->model;
    inst->state = s->state;
    inst->start_time = s->start_time;
    return 0;
}

static void instance_free_fmu_state(const Instance *inst, void **fmu_state) {
    if (fmu_state && *fmu_state) {
        inst->hooks->deallocate(inst, *fmu_state);
        *fmu_state = NULL;
    }
}

/* Serialised, a snapshot is followed by a checksum of its bytes (FNV-1a, seeded with the instantiation token), so
 * that bytes that are not a state this model serialised are refused instead of loaded as a model. */
#define SERIALIZED_SIZE (sizeof(Snapshot) + sizeof(unsigned long long))

static unsigned long long snapshot_checksum(const void *bytes) {
    const unsigned char *b = (const unsigned char *)bytes;
    const char *token = INSTANTIATION_TOKEN;
    unsigned long long h = 14695981039346656037ULL;
    size_t i;
    for (i = 0; token[i]; i++) h = (h ^ (unsigned char)token[i]) * 1099511628211ULL;
    for (i = 0; i < sizeof(Snapshot); i++) h = (h ^ b[i]) * 1099511628211ULL;
    return h;
}

static int instance_serialized_size(Instance *inst, const char *f, size_t *size) {
    if (!size) return instance_fail(inst, "%s: size is NULL", f);
    *size = SERIALIZED_SIZE;
    return 0;
}

static int instance_check_serialized_size(Instance *inst, const char *f, size_t size) {
    if (size != SERIALIZED_SIZE)
        return instance_fail(inst, "%s: size %lu, expected %lu", f, (unsigned long)size, (unsigned long)SERIALIZED_SIZE);
    return 0;
}

static int instance_serialize(Instance *inst, const char *f, const void *fmu_state, void *bytes, size_t size) {
    unsigned long long sum;
    if (!fmu_state || !bytes) return instance_fail(inst, "%s: NULL argument", f);
    if (instance_check_serialized_size(inst, f, size) != 0) return -1;
    memcpy(bytes, fmu_state, sizeof(Snapshot));
    sum = snapshot_checksum(bytes);
    memcpy((char *)bytes + sizeof(Snapshot), &sum, sizeof(sum));
    return 0;
}

static int instance_deserialize(Instance *inst, const char *f, const void *bytes, size_t size, void **fmu_state) {
    Snapshot *s;
    unsigned long long sum;
    if (!bytes || !fmu_state) return instance_fail(inst, "%s: NULL argument", f);
    if (instance_check_serialized_size(inst, f, size) != 0) return -1;
    memcpy(&sum, (const char *)bytes + sizeof(Snapshot), sizeof(sum));
    if (sum != snapshot_checksum(bytes))
        return instance_fail(inst, "%s: the bytes are not a state serialised by this model (checksum differs)", f);
    s = (Snapshot *)inst->hooks->allocate(inst, sizeof(Snapshot));
    if (!s) return instance_fail(inst, "%s: out of memory", f);
    memcpy(s, bytes, sizeof(Snapshot));
    *fmu_state = s;
    return 0;
}

#ifdef HAS_MODEL_EXCHANGE
/* Model Exchange (config.h): the continuous state, its derivative and the time, through model.h. */

static int instance_check_model_exchange(Instance *inst, const char *f, size_t n, size_t expected, const void *array) {
    if (!inst->model_exchange) return instance_fail(inst, "%s: only for an instance of the Model Exchange interface", f);
    if (n != expected) return instance_fail(inst, "%s: %lu values, expected %lu", f, (unsigned long)n, (unsigned long)expected);
    if (n > 0 && !array) return instance_fail(inst, "%s: NULL argument", f);
    return 0;
}

/* The model whose state a getter reports. In Initialization Mode that is the state initialisation will give:
 * a copy of the model initialised with the parameters as they are now (which must pass their checks). */
static Model *instance_current_model(Instance *inst, const char *f, Model *scratch) {
    char msg[256];
    if (inst->state != InitializationMode) return &inst->model;
    if (model_check_parameters(&inst->model, msg, sizeof(msg)) != 0) {
        instance_fail(inst, "%s: %s", f, msg);
        return NULL;
    }
    *scratch = inst->model;
    model_initialize(scratch, inst->start_time);
    return scratch;
}

static int instance_get_states(Instance *inst, const char *f, double x[], size_t n) {
    Model scratch, *m;
    if (instance_check_model_exchange(inst, f, n, NUMBER_OF_STATES, x) != 0) return -1;
    if (!(m = instance_current_model(inst, f, &scratch))) return -1;
    model_get_states(m, x);
    return 0;
}

static int instance_set_states(Instance *inst, const char *f, const double x[], size_t n) {
    if (instance_check_model_exchange(inst, f, n, NUMBER_OF_STATES, x) != 0) return -1;
    model_set_states(&inst->model, x);
    return 0;
}

static int instance_get_derivatives(Instance *inst, const char *f, double dx[], size_t n) {
    char msg[256];
    Model scratch, *m;
    if (instance_check_model_exchange(inst, f, n, NUMBER_OF_STATES, dx) != 0) return -1;
    if (!(m = instance_current_model(inst, f, &scratch))) return -1;
    if (model_get_derivatives(m, dx, msg, sizeof(msg)) != 0) return instance_fail(inst, "%s: %s", f, msg);
    return 0;
}

/* No equation of the model switches (the friction's sign is a tanh): there is no event indicator to report. */
static int instance_get_event_indicators(Instance *inst, const char *f, double z[], size_t n) {
    return instance_check_model_exchange(inst, f, n, NUMBER_OF_EVENT_INDICATORS, z);
}

/* Angles in rad and velocities in rad/s of order 1: a nominal value of 1 for every state. */
static int instance_get_nominals(Instance *inst, const char *f, double nominals[], size_t n) {
    size_t i;
    if (instance_check_model_exchange(inst, f, n, NUMBER_OF_STATES, nominals) != 0) return -1;
    for (i = 0; i < n; i++) nominals[i] = 1.0;
    return 0;
}

/* Called in Event or Continuous-Time Mode only, which only a Model Exchange instance reaches. */
static int instance_set_time(Instance *inst, const char *f, double t) {
    if (!isfinite(t)) return instance_fail(inst, "%s: time = %g is not finite", f, t);
    model_set_time(&inst->model, t);
    return 0;
}

#endif

typedef enum {
    STEP_DONE,      /* the step was taken */
    STEP_REFUSED,   /* bad arguments: nothing changed, the instance in Error */
    STEP_FAILED     /* the model could not take the step; its state is left at the last finite one, the instance in Error */
} StepResult;

static StepResult instance_do_step(Instance *inst, const char *f, double t, double h) {
    char msg[512];
    if (!(isfinite(h) && h > 0)) { /* FMI 2.0 4.2.2, FMI 3.0 4.2.1: "must be > 0.0" */
        instance_fail(inst, "%s: communicationStepSize = %g must be > 0", f, h);
        return STEP_REFUSED;
    }
    if (!(isfinite(t) && fabs(t - inst->model.time) <= 1e-9 * (1.0 + fabs(t)))) {
        instance_fail(inst, "%s: currentCommunicationPoint = %.17g differs from the FMU's time %.17g",
                      f, t, inst->model.time);
        return STEP_REFUSED;
    }
    if (model_do_step(&inst->model, t, h, msg, sizeof(msg)) != 0) {
        instance_fail(inst, "%s", msg);
        return STEP_FAILED;
    }
#ifdef HAS_MEASUREMENT
    model_measure(&inst->model, 0);
#endif
    return STEP_DONE;
}

#endif
