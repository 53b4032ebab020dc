/* FMI 3.0 entry points of an FMU model (config.h, model.h): Co-Simulation, and Model Exchange when config.h defines
 * HAS_MODEL_EXCHANGE. Thin shells over the shared instance logic (instance.h) with FMI 3's signatures, status type,
 * callbacks and value-reference arrays. No physics here.
 * The names carry the prefix MODEL_FUNCTION_PREFIX (config.h) unless FMI3_OVERRIDE_FUNCTION_PREFIX is defined
 * (build.py and sources/buildDescription.xml define it, so the shared library exports plain names). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"
#ifndef FMI3_FUNCTION_PREFIX
#define FMI3_FUNCTION_PREFIX MODEL_FUNCTION_PREFIX
#endif
#include "fmi3Functions.h"
#include "instance.h"

typedef struct {
    Instance core;  /* first, so that the fmi3Instance points to both */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
} Fmi3Instance;

static void log_message(const Fmi3Instance *inst, fmi3Status status, const char *category, const char *fmt, ...) {
    char buffer[1024];
    va_list args;
    if (!inst || !inst->log) return;
    if (status == fmi3OK && !inst->core.logging_on) return;
    va_start(args, fmt);
    vsnprintf(buffer, sizeof(buffer), fmt, args);
    va_end(args);
    inst->log(inst->environment, status, category, buffer);
}

static void log_error(const Instance *inst, const char *message) {
    log_message((const Fmi3Instance *)inst, fmi3Error, "logStatusError", "%s", message);
}

static void *allocate(const Instance *inst, size_t size) {
    (void)inst;
    return malloc(size);
}

static void deallocate(const Instance *inst, void *p) {
    (void)inst;
    free(p);
}

static const InstanceHooks hooks = { log_error, allocate, deallocate };

/* The one error path: log the reason and leave the function with fmi3Error. */
#define FAIL(inst, ...) do { \
        instance_fail((inst), __VA_ARGS__); \
        return fmi3Error; \
    } while (0)

#define CHECK(cond, inst, ...) do { if (!(cond)) FAIL(inst, __VA_ARGS__); } while (0)

/* A shared function's result: it has logged any error already. */
#define STATUS(result) ((result) == 0 ? fmi3OK : fmi3Error)

/* Every function first checks that the instance may be called in its current state: `allowed` is what the FMI 3.0
 * state machine allows there (sections 2.3, 4.2). An fmi3Error enters Terminated: the state Error here, allowed
 * wherever Terminated is, except fmi3Terminate. Getters are also allowed before initialisation, to read start values. */
#define SETTABLE (Instantiated | InitializationMode | RUNNING)
#define ENTER(c, f, allowed) \
    Instance *inst = (Instance *)(c); \
    if (!inst) return fmi3Error; \
    if (instance_enter(inst, f, allowed) != 0) return fmi3Error

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]) {
    ENTER(instance, "fmi3SetDebugLogging", ANY_STATE);
    (void)nCategories; (void)categories;
    inst->logging_on = loggingOn;
    return fmi3OK;
}

/* A new instance of either interface, or NULL (with a logged reason) for another model's token. */
static Fmi3Instance *instantiate(fmi3String instantiationToken, fmi3Boolean loggingOn, int model_exchange,
                                 fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage) {
    Fmi3Instance *inst = (Fmi3Instance *)calloc(1, sizeof(Fmi3Instance));
    if (!inst) return NULL;
    inst->core.hooks = &hooks;
    inst->environment = instanceEnvironment;
    inst->log = logMessage;
    inst->core.logging_on = loggingOn;
    inst->core.model_exchange = model_exchange;
    if (!instantiationToken || strcmp(instantiationToken, INSTANTIATION_TOKEN) != 0) {
        log_message(inst, fmi3Error, "logStatusError", "wrong instantiationToken %s, expected %s",
                    instantiationToken ? instantiationToken : "(null)", INSTANTIATION_TOKEN);
        free(inst);
        return NULL;
    }
    instance_reset(&inst->core);
    return inst;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)instanceName; (void)resourcePath; (void)visible; (void)eventModeUsed; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    return instantiate(instantiationToken, loggingOn, 0, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                          fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)resourcePath; (void)visible;
#ifdef HAS_MODEL_EXCHANGE
    return instantiate(instantiationToken, loggingOn, 1, instanceEnvironment, logMessage);
#else
    (void)instantiationToken; (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", MODEL_IDENTIFIER_STRING " supports Co-Simulation only");
    return NULL;
#endif
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                               fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", MODEL_IDENTIFIER_STRING " supports Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    ENTER(instance, "fmi3EnterInitializationMode", Instantiated);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (instance_set_start_time(inst, "fmi3EnterInitializationMode", startTime) != 0) return fmi3Error;
    inst->state = InitializationMode;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ENTER(instance, "fmi3ExitInitializationMode", InitializationMode);
    return STATUS(instance_exit_initialization(inst));
}

/* Co-Simulation has no Event Mode (hasEventMode = false); Model Exchange enters it from Continuous-Time Mode. */
fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    ENTER(instance, "fmi3EnterEventMode", ContinuousTimeMode);
    inst->state = EventMode;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ENTER(instance, "fmi3Terminate", RUNNING);
    inst->state = Terminated;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    ENTER(instance, "fmi3Reset", ANY_STATE);
    instance_reset(inst);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    size_t i;
    ENTER(instance, "fmi3GetFloat64", ANY_STATE);
    CHECK(nValues == nValueReferences, inst, "fmi3GetFloat64: nValues = %lu, expected %lu (all scalars)",
          (unsigned long)nValues, (unsigned long)nValueReferences);
    CHECK(nValueReferences == 0 || (valueReferences && values), inst, "fmi3GetFloat64: NULL argument");
    for (i = 0; i < nValueReferences; i++)
        if (instance_get(inst, "fmi3GetFloat64", valueReferences[i], &values[i]) != 0) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    size_t i;
    ENTER(instance, "fmi3SetFloat64", SETTABLE);
    CHECK(nValues == nValueReferences, inst, "fmi3SetFloat64: nValues = %lu, expected %lu (all scalars)",
          (unsigned long)nValues, (unsigned long)nValueReferences);
    CHECK(nValueReferences == 0 || (valueReferences && values), inst, "fmi3SetFloat64: NULL argument");
    for (i = 0; i < nValueReferences; i++)
        if (instance_set(inst, "fmi3SetFloat64", valueReferences[i], values[i]) != 0) return fmi3Error;
    return fmi3OK;
}

#ifdef HAS_INTEGER_VARIABLES
/* The Integer parameters are Int32 (fmi3Int32 is int32_t, the model's int on every platform we build for). */
fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    size_t i;
    ENTER(instance, "fmi3GetInt32", ANY_STATE);
    CHECK(nValues == nValueReferences, inst, "fmi3GetInt32: nValues = %lu, expected %lu (all scalars)",
          (unsigned long)nValues, (unsigned long)nValueReferences);
    CHECK(nValueReferences == 0 || (valueReferences && values), inst, "fmi3GetInt32: NULL argument");
    for (i = 0; i < nValueReferences; i++) {
        int value;
        if (instance_get_integer(inst, "fmi3GetInt32", valueReferences[i], &value) != 0) return fmi3Error;
        values[i] = (fmi3Int32)value;
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    size_t i;
    ENTER(instance, "fmi3SetInt32", SETTABLE);
    CHECK(nValues == nValueReferences, inst, "fmi3SetInt32: nValues = %lu, expected %lu (all scalars)",
          (unsigned long)nValues, (unsigned long)nValueReferences);
    CHECK(nValueReferences == 0 || (valueReferences && values), inst, "fmi3SetInt32: NULL argument");
    for (i = 0; i < nValueReferences; i++)
        if (instance_set_integer(inst, "fmi3SetInt32", valueReferences[i], (int)values[i]) != 0) return fmi3Error;
    return fmi3OK;
}
#endif

/* No variables of the other types: only empty requests succeed. */
#define NO_GETTER(f, T) \
    fmi3Status f(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, T values[], size_t nValues) { \
        ENTER(instance, #f, ANY_STATE); (void)vr; (void)values; (void)nValues; \
        CHECK(nvr == 0, inst, #f ": " MODEL_IDENTIFIER_STRING " has no variables of this type"); \
        return fmi3OK; \
    }
#define NO_SETTER(f, T) \
    fmi3Status f(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const T values[], size_t nValues) { \
        ENTER(instance, #f, SETTABLE); (void)vr; (void)values; (void)nValues; \
        CHECK(nvr == 0, inst, #f ": " MODEL_IDENTIFIER_STRING " has no variables of this type"); \
        return fmi3OK; \
    }
NO_GETTER(fmi3GetFloat32, fmi3Float32)
NO_GETTER(fmi3GetInt8, fmi3Int8)
NO_GETTER(fmi3GetUInt8, fmi3UInt8)
NO_GETTER(fmi3GetInt16, fmi3Int16)
NO_GETTER(fmi3GetUInt16, fmi3UInt16)
#ifndef HAS_INTEGER_VARIABLES
NO_GETTER(fmi3GetInt32, fmi3Int32)
#endif
NO_GETTER(fmi3GetUInt32, fmi3UInt32)
NO_GETTER(fmi3GetInt64, fmi3Int64)
NO_GETTER(fmi3GetUInt64, fmi3UInt64)
NO_GETTER(fmi3GetBoolean, fmi3Boolean)
#ifndef HAS_STRING_VARIABLES
NO_GETTER(fmi3GetString, fmi3String)
#endif
NO_SETTER(fmi3SetFloat32, fmi3Float32)
NO_SETTER(fmi3SetInt8, fmi3Int8)
NO_SETTER(fmi3SetUInt8, fmi3UInt8)
NO_SETTER(fmi3SetInt16, fmi3Int16)
NO_SETTER(fmi3SetUInt16, fmi3UInt16)
#ifndef HAS_INTEGER_VARIABLES
NO_SETTER(fmi3SetInt32, fmi3Int32)
#endif
NO_SETTER(fmi3SetUInt32, fmi3UInt32)
NO_SETTER(fmi3SetInt64, fmi3Int64)
NO_SETTER(fmi3SetUInt64, fmi3UInt64)
NO_SETTER(fmi3SetBoolean, fmi3Boolean)
#ifndef HAS_STRING_VARIABLES
NO_SETTER(fmi3SetString, fmi3String)
#else
fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         fmi3String values[], size_t nValues) {
    size_t i;
    ENTER(instance, "fmi3GetString", ANY_STATE);
    CHECK(nValues == nValueReferences, inst, "fmi3GetString: nValues = %lu, expected %lu (all scalars)",
          (unsigned long)nValues, (unsigned long)nValueReferences);
    CHECK(nValueReferences == 0 || (valueReferences && values), inst, "fmi3GetString: NULL argument");
    for (i = 0; i < nValueReferences; i++)
        if (instance_get_string(inst, "fmi3GetString", valueReferences[i], &values[i]) != 0) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const fmi3String values[], size_t nValues) {
    size_t i;
    ENTER(instance, "fmi3SetString", SETTABLE);
    CHECK(nValues == nValueReferences, inst, "fmi3SetString: nValues = %lu, expected %lu (all scalars)",
          (unsigned long)nValues, (unsigned long)nValueReferences);
    CHECK(nValueReferences == 0 || (valueReferences && values), inst, "fmi3SetString: NULL argument");
    for (i = 0; i < nValueReferences; i++)
        if (instance_set_string(inst, "fmi3SetString", valueReferences[i], values[i]) != 0) return fmi3Error;
    return fmi3OK;
}
#endif

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    ENTER(instance, "fmi3GetBinary", ANY_STATE);
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    CHECK(nvr == 0, inst, "fmi3GetBinary: " MODEL_IDENTIFIER_STRING " has no variables of this type");
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    ENTER(instance, "fmi3SetBinary", SETTABLE);
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    CHECK(nvr == 0, inst, "fmi3SetBinary: " MODEL_IDENTIFIER_STRING " has no variables of this type");
    return fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    ENTER(instance, "fmi3GetClock", ANY_STATE);
    (void)vr; (void)values;
    CHECK(nvr == 0, inst, "fmi3GetClock: " MODEL_IDENTIFIER_STRING " has no clocks");
    return fmi3OK;
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    ENTER(instance, "fmi3SetClock", SETTABLE);
    (void)vr; (void)values;
    CHECK(nvr == 0, inst, "fmi3SetClock: " MODEL_IDENTIFIER_STRING " has no clocks");
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference, size_t *nDependencies) {
    ENTER(instance, "fmi3GetNumberOfVariableDependencies", ANY_STATE);
    (void)valueReference; (void)nDependencies;
    FAIL(inst, "fmi3GetNumberOfVariableDependencies is not supported");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    ENTER(instance, "fmi3GetVariableDependencies", ANY_STATE);
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    FAIL(inst, "fmi3GetVariableDependencies is not supported");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ENTER(instance, "fmi3GetFMUState", ANY_STATE);
    return STATUS(instance_get_fmu_state(inst, "fmi3GetFMUState", "FMUState", FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    ENTER(instance, "fmi3SetFMUState", ANY_STATE);
    return STATUS(instance_set_fmu_state(inst, "fmi3SetFMUState", "FMUState", FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ENTER(instance, "fmi3FreeFMUState", ANY_STATE);
    instance_free_fmu_state(inst, FMUState);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    ENTER(instance, "fmi3SerializedFMUStateSize", ANY_STATE);
    (void)FMUState;
    return STATUS(instance_serialized_size(inst, "fmi3SerializedFMUStateSize", size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    ENTER(instance, "fmi3SerializeFMUState", ANY_STATE);
    return STATUS(instance_serialize(inst, "fmi3SerializeFMUState", FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState *FMUState) {
    ENTER(instance, "fmi3DeserializeFMUState", ANY_STATE);
    return STATUS(instance_deserialize(inst, "fmi3DeserializeFMUState", serializedState, size, FMUState));
}

#define PARTIAL_DERIVATIVE(f) \
    fmi3Status f(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, \
                 const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
                 fmi3Float64 sensitivity[], size_t nSensitivity) { \
        ENTER(instance, #f, ANY_STATE); \
        (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; \
        (void)sensitivity; (void)nSensitivity; \
        FAIL(inst, #f " is not supported"); \
    }
PARTIAL_DERIVATIVE(fmi3GetDirectionalDerivative)
PARTIAL_DERIVATIVE(fmi3GetAdjointDerivative)

/* Functions of interfaces and features these models do not have: always an error. */
#define UNSUPPORTED(f) \
    fmi3Status f(fmi3Instance instance) { \
        ENTER(instance, #f, ANY_STATE); \
        FAIL(inst, #f " is not supported by " MODEL_IDENTIFIER_STRING); \
    }
UNSUPPORTED(fmi3EnterConfigurationMode)
UNSUPPORTED(fmi3ExitConfigurationMode)
UNSUPPORTED(fmi3EvaluateDiscreteStates)
#ifndef HAS_MODEL_EXCHANGE
UNSUPPORTED(fmi3EnterContinuousTimeMode)
#endif

#define UNSUPPORTED_ARGS(f, ...) \
    fmi3Status f(fmi3Instance instance, __VA_ARGS__) { \
        ENTER(instance, #f, ANY_STATE); \
        FAIL(inst, #f " is not supported by " MODEL_IDENTIFIER_STRING); \
    }
#if defined(__GNUC__)
#define U __attribute__((unused))
#else
#define U
#endif
UNSUPPORTED_ARGS(fmi3GetIntervalDecimal, const fmi3ValueReference vr[] U, size_t n U, fmi3Float64 i[] U, fmi3IntervalQualifier q[] U)
UNSUPPORTED_ARGS(fmi3GetIntervalFraction, const fmi3ValueReference vr[] U, size_t n U, fmi3UInt64 c[] U, fmi3UInt64 r[] U, fmi3IntervalQualifier q[] U)
UNSUPPORTED_ARGS(fmi3GetShiftDecimal, const fmi3ValueReference vr[] U, size_t n U, fmi3Float64 s[] U)
UNSUPPORTED_ARGS(fmi3GetShiftFraction, const fmi3ValueReference vr[] U, size_t n U, fmi3UInt64 c[] U, fmi3UInt64 r[] U)
UNSUPPORTED_ARGS(fmi3SetIntervalDecimal, const fmi3ValueReference vr[] U, size_t n U, const fmi3Float64 i[] U)
UNSUPPORTED_ARGS(fmi3SetIntervalFraction, const fmi3ValueReference vr[] U, size_t n U, const fmi3UInt64 c[] U, const fmi3UInt64 r[] U)
UNSUPPORTED_ARGS(fmi3SetShiftDecimal, const fmi3ValueReference vr[] U, size_t n U, const fmi3Float64 s[] U)
UNSUPPORTED_ARGS(fmi3SetShiftFraction, const fmi3ValueReference vr[] U, size_t n U, const fmi3UInt64 c[] U, const fmi3UInt64 r[] U)
#ifndef HAS_MODEL_EXCHANGE
UNSUPPORTED_ARGS(fmi3UpdateDiscreteStates, fmi3Boolean *a U, fmi3Boolean *b U, fmi3Boolean *c U, fmi3Boolean *d U,
                 fmi3Boolean *e U, fmi3Float64 *f U)
UNSUPPORTED_ARGS(fmi3CompletedIntegratorStep, fmi3Boolean a U, fmi3Boolean *b U, fmi3Boolean *c U)
UNSUPPORTED_ARGS(fmi3SetTime, fmi3Float64 t U)
UNSUPPORTED_ARGS(fmi3SetContinuousStates, const fmi3Float64 x[] U, size_t n U)
UNSUPPORTED_ARGS(fmi3GetContinuousStateDerivatives, fmi3Float64 dx[] U, size_t n U)
UNSUPPORTED_ARGS(fmi3GetEventIndicators, fmi3Float64 z[] U, size_t n U)
UNSUPPORTED_ARGS(fmi3GetContinuousStates, fmi3Float64 x[] U, size_t n U)
UNSUPPORTED_ARGS(fmi3GetNominalsOfContinuousStates, fmi3Float64 x[] U, size_t n U)
UNSUPPORTED_ARGS(fmi3GetNumberOfEventIndicators, size_t *n U)
UNSUPPORTED_ARGS(fmi3GetNumberOfContinuousStates, size_t *n U)
#endif
UNSUPPORTED_ARGS(fmi3ActivateModelPartition, fmi3ValueReference c U, fmi3Float64 t U)

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    ENTER(instance, "fmi3EnterStepMode", ANY_STATE);
    FAIL(inst, "fmi3EnterStepMode: " MODEL_IDENTIFIER_STRING " has no event mode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    ENTER(instance, "fmi3GetOutputDerivatives", ANY_STATE);
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    FAIL(inst, "fmi3GetOutputDerivatives is not supported");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    StepResult result;
    ENTER(instance, "fmi3DoStep", StepMode);
    (void)noSetFMUStatePriorToCurrentPoint;
    result = instance_do_step(inst, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    if (result == STEP_REFUSED) return fmi3Error;
    /* also after a failed step: the time reached is that of the last finite sub-step */
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = inst->model.time;
    return result == STEP_DONE ? fmi3OK : fmi3Error;
}

#ifdef HAS_MODEL_EXCHANGE
/* Model Exchange. The model has no event indicators and no time events: an event only lets the importer change
 * its inputs, and no discrete state ever needs an update. Event and Continuous-Time Mode are reached only by an
 * instance of this interface; the functions also allowed elsewhere refuse a Co-Simulation instance, which is why
 * StepMode is among their states: there they say so. */
#define GETTABLE_STATE (InitializationMode | EventMode | ContinuousTimeMode | Terminated | Error | StepMode)

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged, fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    ENTER(instance, "fmi3UpdateDiscreteStates", EventMode);
    /* every argument is optional to read: the importer may pass NULL for what it ignores */
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = fmi3False;
    if (nextEventTime) *nextEventTime = 0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    ENTER(instance, "fmi3EnterContinuousTimeMode", EventMode);
    inst->state = ContinuousTimeMode;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    ENTER(instance, "fmi3CompletedIntegratorStep", ContinuousTimeMode);
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(enterEventMode && terminateSimulation, inst, "fmi3CompletedIntegratorStep: NULL argument");
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    ENTER(instance, "fmi3SetTime", EventMode | ContinuousTimeMode);
    return STATUS(instance_set_time(inst, "fmi3SetTime", time));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
    ENTER(instance, "fmi3SetContinuousStates", ContinuousTimeMode);
    return STATUS(instance_set_states(inst, "fmi3SetContinuousStates", continuousStates, nContinuousStates));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates) {
    ENTER(instance, "fmi3GetContinuousStateDerivatives", GETTABLE_STATE);
    return STATUS(instance_get_derivatives(inst, "fmi3GetContinuousStateDerivatives", derivatives, nContinuousStates));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    ENTER(instance, "fmi3GetEventIndicators", GETTABLE_STATE);
    return STATUS(instance_get_event_indicators(inst, "fmi3GetEventIndicators", eventIndicators, nEventIndicators));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    ENTER(instance, "fmi3GetContinuousStates", GETTABLE_STATE);
    return STATUS(instance_get_states(inst, "fmi3GetContinuousStates", continuousStates, nContinuousStates));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
    ENTER(instance, "fmi3GetNominalsOfContinuousStates", ANY_STATE);
    return STATUS(instance_get_nominals(inst, "fmi3GetNominalsOfContinuousStates", nominals, nContinuousStates));
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    ENTER(instance, "fmi3GetNumberOfEventIndicators", ANY_STATE);
    CHECK(nEventIndicators, inst, "fmi3GetNumberOfEventIndicators: NULL argument");
    if (instance_check_model_exchange(inst, "fmi3GetNumberOfEventIndicators", 0, 0, NULL) != 0) return fmi3Error;
    *nEventIndicators = NUMBER_OF_EVENT_INDICATORS;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    ENTER(instance, "fmi3GetNumberOfContinuousStates", ANY_STATE);
    CHECK(nContinuousStates, inst, "fmi3GetNumberOfContinuousStates: NULL argument");
    if (instance_check_model_exchange(inst, "fmi3GetNumberOfContinuousStates", 0, 0, NULL) != 0) return fmi3Error;
    *nContinuousStates = NUMBER_OF_STATES;
    return fmi3OK;
}
#endif
