/* FMI 2.0 entry points of an FMU model (config.h, model.h): Co-Simulation, and Model Exchange when config.h defines
 * HAS_MODEL_EXCHANGE. Thin shells over the shared instance logic (instance.h) with FMI 2's signatures, status type,
 * callbacks and value-reference arrays. No physics here. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "config.h"
#include "instance.h"

typedef struct {
    Instance core;  /* first, so that the fmi2Component points to both */
    char *name;
    fmi2CallbackFunctions callbacks;
} Fmi2Instance;

static void log_message(const Fmi2Instance *inst, fmi2Status status, const char *category, const char *fmt, ...) {
    char text[512], message[1024];
    size_t i, j;
    va_list args;
    if (!inst || !inst->callbacks.logger) return;
    if (status == fmi2OK && !inst->core.logging_on) return;
    va_start(args, fmt);
    vsnprintf(text, sizeof(text), fmt, args);
    va_end(args);
    /* the logger treats the message as a printf format (importers such as FMPy print it as is):
     * pass it formatted already, with any '%' doubled so that no importer reads it as a conversion */
    for (i = 0, j = 0; text[i] && j + 2 < sizeof(message); i++) {
        if (text[i] == '%') message[j++] = '%';
        message[j++] = text[i];
    }
    message[j] = '\0';
    inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->name, status, category, message);
}

static void log_error(const Instance *inst, const char *message) {
    log_message((const Fmi2Instance *)inst, fmi2Error, "logStatusError", "%s", message);
}

static void *allocate(const Instance *inst, size_t size) {
    return ((const Fmi2Instance *)inst)->callbacks.allocateMemory(1, size);
}

static void deallocate(const Instance *inst, void *p) {
    ((const Fmi2Instance *)inst)->callbacks.freeMemory(p);
}

static const InstanceHooks hooks = { log_error, allocate, deallocate };

/* The one error path: log the reason and leave the function with fmi2Error. */
#define FAIL(inst, ...) do { \
        instance_fail((inst), __VA_ARGS__); \
        return fmi2Error; \
    } while (0)

#define CHECK(cond, inst, ...) do { if (!(cond)) FAIL(inst, __VA_ARGS__); } while (0)

/* A shared function's result: it has logged any error already. */
#define STATUS(result) ((result) == 0 ? fmi2OK : fmi2Error)

/* Every function first checks that the instance may be called in its current state: `allowed` is its row of the
 * FMI 2.0 state tables (Model Exchange section 3.2.3, Co-Simulation section 4.2.4; Error is the tables' "error" state,
 * entered by any fmi2Error). Getters are also allowed before initialisation, to read start values. */
#define SETTABLE (Instantiated | InitializationMode | RUNNING)
#define ENTER(c, f, allowed) \
    Instance *inst = (Instance *)(c); \
    if (!inst) return fmi2Error; \
    if (instance_enter(inst, f, allowed) != 0) return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) {
    ENTER(c, "fmi2SetDebugLogging", ANY_STATE);
    (void)nCategories; (void)categories;
    inst->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Fmi2Instance *inst;
    (void)fmuResourceLocation; (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    if (!instanceName) instanceName = "";
    inst = (Fmi2Instance *)functions->allocateMemory(1, sizeof(Fmi2Instance));
    if (!inst) return NULL;
    memset(inst, 0, sizeof(*inst));
    inst->callbacks = *functions;
    inst->core.hooks = &hooks;
    inst->core.logging_on = loggingOn;
    inst->name = (char *)allocate(&inst->core, strlen(instanceName) + 1);
    if (!inst->name) { functions->freeMemory(inst); return NULL; }
    strcpy(inst->name, instanceName);
#ifdef HAS_MODEL_EXCHANGE
    inst->core.model_exchange = fmuType == fmi2ModelExchange;
#else
    if (fmuType != fmi2CoSimulation) {
        log_message(inst, fmi2Error, "logStatusError", MODEL_IDENTIFIER_STRING " supports Co-Simulation only");
        fmi2FreeInstance(inst);
        return NULL;
    }
#endif
    if (!fmuGUID || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        log_message(inst, fmi2Error, "logStatusError", "wrong GUID %s, expected %s",
                    fmuGUID ? fmuGUID : "(null)", INSTANTIATION_TOKEN);
        fmi2FreeInstance(inst);
        return NULL;
    }
    instance_reset(&inst->core);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Fmi2Instance *inst = (Fmi2Instance *)c;
    fmi2CallbackFreeMemory free_memory;
    if (!inst) return;
    free_memory = inst->callbacks.freeMemory;
    free_memory(inst->name);
    free_memory(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ENTER(c, "fmi2SetupExperiment", Instantiated);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    return STATUS(instance_set_start_time(inst, "fmi2SetupExperiment", startTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER(c, "fmi2EnterInitializationMode", Instantiated);
    inst->state = InitializationMode;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER(c, "fmi2ExitInitializationMode", InitializationMode);
    return STATUS(instance_exit_initialization(inst));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER(c, "fmi2Terminate", RUNNING);
    inst->state = Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTER(c, "fmi2Reset", ANY_STATE);
    instance_reset(inst);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    size_t i;
    ENTER(c, "fmi2GetReal", ANY_STATE);
    CHECK(nvr == 0 || (vr && value), inst, "fmi2GetReal: vr or value is NULL");
    for (i = 0; i < nvr; i++)
        if (instance_get(inst, "fmi2GetReal", vr[i], &value[i]) != 0) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    size_t i;
    ENTER(c, "fmi2SetReal", SETTABLE);
    CHECK(nvr == 0 || (vr && value), inst, "fmi2SetReal: vr or value is NULL");
    for (i = 0; i < nvr; i++)
        if (instance_set(inst, "fmi2SetReal", vr[i], value[i]) != 0) return fmi2Error;
    return fmi2OK;
}
/* No boolean variables (nor integers or strings, unless config.h says so): only empty requests succeed. */
#define NO_VARIABLES(f, T, allowed) \
    fmi2Status f(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, T value[]) { \
        ENTER(c, #f, allowed); (void)vr; (void)value; \
        CHECK(nvr == 0, inst, #f ": " MODEL_IDENTIFIER_STRING " has no variables of this type"); \
        return fmi2OK; \
    }
#ifndef HAS_INTEGER_VARIABLES
NO_VARIABLES(fmi2GetInteger, fmi2Integer, ANY_STATE)
NO_VARIABLES(fmi2SetInteger, const fmi2Integer, SETTABLE)
#else
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    size_t i;
    ENTER(c, "fmi2GetInteger", ANY_STATE);
    CHECK(nvr == 0 || (vr && value), inst, "fmi2GetInteger: vr or value is NULL");
    for (i = 0; i < nvr; i++)
        if (instance_get_integer(inst, "fmi2GetInteger", vr[i], &value[i]) != 0) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    size_t i;
    ENTER(c, "fmi2SetInteger", SETTABLE);
    CHECK(nvr == 0 || (vr && value), inst, "fmi2SetInteger: vr or value is NULL");
    for (i = 0; i < nvr; i++)
        if (instance_set_integer(inst, "fmi2SetInteger", vr[i], value[i]) != 0) return fmi2Error;
    return fmi2OK;
}
#endif
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean, ANY_STATE)
NO_VARIABLES(fmi2SetBoolean, const fmi2Boolean, SETTABLE)
#ifndef HAS_STRING_VARIABLES
NO_VARIABLES(fmi2GetString, fmi2String, ANY_STATE)
NO_VARIABLES(fmi2SetString, const fmi2String, SETTABLE)
#else
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    size_t i;
    ENTER(c, "fmi2GetString", ANY_STATE);
    CHECK(nvr == 0 || (vr && value), inst, "fmi2GetString: vr or value is NULL");
    for (i = 0; i < nvr; i++)
        if (instance_get_string(inst, "fmi2GetString", vr[i], &value[i]) != 0) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    size_t i;
    ENTER(c, "fmi2SetString", SETTABLE);
    CHECK(nvr == 0 || (vr && value), inst, "fmi2SetString: vr or value is NULL");
    for (i = 0; i < nvr; i++)
        if (instance_set_string(inst, "fmi2SetString", vr[i], value[i]) != 0) return fmi2Error;
    return fmi2OK;
}
#endif

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(c, "fmi2GetFMUstate", ANY_STATE);
    return STATUS(instance_get_fmu_state(inst, "fmi2GetFMUstate", "FMUstate", FMUstate));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER(c, "fmi2SetFMUstate", ANY_STATE);
    return STATUS(instance_set_fmu_state(inst, "fmi2SetFMUstate", "FMUstate", FMUstate));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(c, "fmi2FreeFMUstate", ANY_STATE);
    instance_free_fmu_state(inst, FMUstate);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER(c, "fmi2SerializedFMUstateSize", ANY_STATE);
    (void)FMUstate;
    return STATUS(instance_serialized_size(inst, "fmi2SerializedFMUstateSize", size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    ENTER(c, "fmi2SerializeFMUstate", ANY_STATE);
    return STATUS(instance_serialize(inst, "fmi2SerializeFMUstate", FMUstate, serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate) {
    ENTER(c, "fmi2DeSerializeFMUstate", ANY_STATE);
    return STATUS(instance_deserialize(inst, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    ENTER(c, "fmi2GetDirectionalDerivative", ANY_STATE);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    FAIL(inst, "fmi2GetDirectionalDerivative is not supported");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    ENTER(c, "fmi2SetRealInputDerivatives", ANY_STATE);
    (void)vr; (void)nvr; (void)order; (void)value;
    FAIL(inst, "fmi2SetRealInputDerivatives is not supported (inputs are held constant over a step)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    ENTER(c, "fmi2GetRealOutputDerivatives", ANY_STATE);
    (void)vr; (void)nvr; (void)order; (void)value;
    FAIL(inst, "fmi2GetRealOutputDerivatives is not supported");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    ENTER(c, "fmi2DoStep", StepMode);
    (void)noSetFMUStatePriorToCurrentPoint;
    return instance_do_step(inst, "fmi2DoStep", currentCommunicationPoint, communicationStepSize) == STEP_DONE
           ? fmi2OK : fmi2Error;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    ENTER(c, "fmi2CancelStep", ANY_STATE);
    FAIL(inst, "fmi2CancelStep: doStep never runs asynchronously");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    ENTER(c, "fmi2GetStatus", ANY_STATE);
    (void)s; (void)value;
    FAIL(inst, "fmi2GetStatus: doStep never runs asynchronously");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ENTER(c, "fmi2GetRealStatus", StepMode | Terminated);
    CHECK(s == fmi2LastSuccessfulTime && value, inst, "fmi2GetRealStatus: only fmi2LastSuccessfulTime is available");
    *value = inst->model.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    ENTER(c, "fmi2GetIntegerStatus", ANY_STATE);
    (void)s; (void)value;
    FAIL(inst, "fmi2GetIntegerStatus: no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ENTER(c, "fmi2GetBooleanStatus", StepMode | Terminated);
    CHECK(s == fmi2Terminated && value, inst, "fmi2GetBooleanStatus: only fmi2Terminated is available");
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    ENTER(c, "fmi2GetStringStatus", ANY_STATE);
    (void)s; (void)value;
    FAIL(inst, "fmi2GetStringStatus: no string status");
}

#ifdef HAS_MODEL_EXCHANGE
/* Model Exchange. The model has no event indicators and no time events: an event only lets the importer change
 * its inputs, and no discrete state ever needs an update. Event and Continuous-Time Mode are reached only by an
 * instance of this interface; the functions also allowed elsewhere refuse a Co-Simulation instance, which is why
 * StepMode is among their states: there they say so. */
#define GETTABLE_STATE (InitializationMode | EventMode | ContinuousTimeMode | Terminated | Error | StepMode)

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ENTER(c, "fmi2EnterEventMode", ContinuousTimeMode);
    inst->state = EventMode;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    ENTER(c, "fmi2NewDiscreteStates", EventMode);
    CHECK(eventInfo, inst, "fmi2NewDiscreteStates: eventInfo is NULL");
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ENTER(c, "fmi2EnterContinuousTimeMode", EventMode);
    inst->state = ContinuousTimeMode;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    ENTER(c, "fmi2CompletedIntegratorStep", ContinuousTimeMode);
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(enterEventMode && terminateSimulation, inst, "fmi2CompletedIntegratorStep: NULL argument");
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ENTER(c, "fmi2SetTime", EventMode | ContinuousTimeMode);
    return STATUS(instance_set_time(inst, "fmi2SetTime", time));
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    ENTER(c, "fmi2SetContinuousStates", ContinuousTimeMode);
    return STATUS(instance_set_states(inst, "fmi2SetContinuousStates", x, nx));
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    ENTER(c, "fmi2GetDerivatives", GETTABLE_STATE);
    return STATUS(instance_get_derivatives(inst, "fmi2GetDerivatives", derivatives, nx));
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    ENTER(c, "fmi2GetEventIndicators", GETTABLE_STATE);
    return STATUS(instance_get_event_indicators(inst, "fmi2GetEventIndicators", eventIndicators, ni));
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    ENTER(c, "fmi2GetContinuousStates", GETTABLE_STATE);
    return STATUS(instance_get_states(inst, "fmi2GetContinuousStates", x, nx));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    ENTER(c, "fmi2GetNominalsOfContinuousStates", ANY_STATE);
    return STATUS(instance_get_nominals(inst, "fmi2GetNominalsOfContinuousStates", x_nominal, nx));
}
#endif
