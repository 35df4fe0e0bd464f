/*
 * fmi3.c: the FMI 3.0 co-simulation API of quadcosim's native FMUs, each function a call of the
 * version-neutral core (core.c, fmu.h). Float64 variables are the core's Reals, Int32 its
 * Integers; Boolean and String are themselves. FMI 3.0 has no input derivatives: inputs are held
 * over a step (the core's rates stay 0), and fmi3GetOutputDerivatives gives the output
 * derivatives. No event mode, configuration mode, clocks, intermediate update or early return:
 * those calls are refused with fmi3Error and a message.
 */

#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu.h"

const char *const MODE_NAMES[N_MODES] = {"Instantiated", "InitializationMode", "StepMode", "Terminated"};

/* An FMI 3.0 instance: the core's, and the host's logger. */
typedef struct {
    Instance core; /* first: an fmi3Instance is also an Instance */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback logger;
} Fmi3Instance;

void host_log(const Instance *inst, Status status, const char *category, const char *message)
{
    const Fmi3Instance *host = (const Fmi3Instance *)inst;
    if (host->logger != NULL) host->logger(host->environment, (fmi3Status)status, category, message);
}

void *host_allocate(const Instance *inst, size_t size)
{
    (void)inst;
    return calloc(1, size);
}

void host_free(const Instance *inst, void *memory)
{
    (void)inst;
    free(memory);
}

/* Refuses `function`, which this FMU does not provide (`why`). */
static fmi3Status not_provided(fmi3Instance instance, const char *function, const char *why)
{
    if (!core_allowed(instance, function, ANY_MODE)) return fmi3Error;
    return (fmi3Status)FAIL((Instance *)instance, "%s: not provided (%s)", function, why);
}

/* True when as many values as value references are passed (every variable is a scalar). */
static int scalars(fmi3Instance instance, const char *function, size_t nValueReferences, size_t nValues)
{
    if (instance == NULL || nValues == nValueReferences) return 1;
    FAIL((Instance *)instance, "%s: nValues = %zu for %zu scalar variables", function, nValues, nValueReferences);
    return 0;
}

/* ------------------------------------------------------------- inquiry, logging, creation */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    return (fmi3Status)core_set_debug_logging(instance, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

static void free_instance(Fmi3Instance *inst)
{
    free(inst->core.name);
    free(inst);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    Fmi3Instance *inst;
    const char *name = instanceName != NULL ? instanceName : "";
    int category;
    (void)resourcePath;       /* the FMU has no resources */
    (void)visible;            /* nor a user interface */
    (void)earlyReturnAllowed; /* steps never return early */
    (void)requiredIntermediateVariables, (void)intermediateUpdate;
    inst = calloc(1, sizeof *inst);
    if (inst == NULL) return NULL;
    inst->environment = instanceEnvironment;
    inst->logger = logMessage;
    for (category = 0; category < N_CATEGORIES; category++) inst->core.log[category] = loggingOn;
    inst->core.name = malloc(strlen(name) + 1);
    if (inst->core.name == NULL) {
        free_instance(inst);
        return NULL;
    }
    strcpy(inst->core.name, name);
    if (instanceName == NULL) {
        FAIL(&inst->core, "fmi3InstantiateCoSimulation: instanceName is NULL");
    } else if (eventModeUsed) {
        FAIL(&inst->core, "fmi3InstantiateCoSimulation: eventModeUsed: this FMU has no event mode "
             "(hasEventMode = false)");
    } else if (nRequiredIntermediateVariables > 0) {
        FAIL(&inst->core, "fmi3InstantiateCoSimulation: %zu requiredIntermediateVariables: this FMU gives "
             "none (providesIntermediateUpdate = false)", nRequiredIntermediateVariables);
    } else if (core_check_token(&inst->core, "fmi3InstantiateCoSimulation", "instantiationToken",
                                instantiationToken)) {
        core_reset(&inst->core);
        return inst;
    }
    free_instance(inst);
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)instanceEnvironment, (void)logMessage;
    return NULL; /* co-simulation only */
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)instanceEnvironment, (void)logMessage, (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    return NULL; /* co-simulation only */
}

void fmi3FreeInstance(fmi3Instance instance)
{
    if (instance != NULL) free_instance(instance);
}

/* ------------------------------------------------------ initialization, termination, reset */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    const char *function = "fmi3EnterInitializationMode";
    (void)toleranceDefined; /* fixed-step or exact: no tolerance to honour */
    (void)tolerance;
    if (core_setup(instance, function, startTime, stopTimeDefined, stopTime) != STATUS_OK) return fmi3Error;
    return (fmi3Status)core_enter_initialization(instance, function);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    return (fmi3Status)core_exit_initialization(instance, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) { return (fmi3Status)core_terminate(instance, "fmi3Terminate"); }

fmi3Status fmi3Reset(fmi3Instance instance) { return (fmi3Status)core_reset_call(instance, "fmi3Reset"); }

/* ------------------------------------------------------------------ getting and setting */

/* The independent variable `time` FMI 3.0 requires: read-only, after the table's value references
   (build.py gives it this one in the modelDescription). */
#define VR_TIME N_VARIABLES

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    Instance *inst = instance;
    size_t k;
    if (!scalars(instance, "fmi3GetFloat64", nValueReferences, nValues)
        || !core_check_get(inst, "fmi3GetFloat64", valueReferences, 0, values, REALS)) { /* the state */
        return fmi3Error;
    }
    for (k = 0; k < nValueReferences; k++) { /* each, as `time` is not one of the core's Reals */
        const fmi3ValueReference *vr = valueReferences != NULL ? valueReferences + k : NULL;
        int time = vr != NULL && values != NULL && *vr == VR_TIME;
        if (!time && !core_check_get(inst, "fmi3GetFloat64", vr, 1, values, REALS)) return fmi3Error;
    }
    for (k = 0; k < nValueReferences; k++) {
        values[k] = valueReferences[k] == VR_TIME ? inst->data.time : inst->data.real[valueReferences[k]];
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues)
{
    Instance *inst = instance;
    size_t k;
    if (!scalars(instance, "fmi3GetInt32", nValueReferences, nValues)
        || !core_check_get(inst, "fmi3GetInt32", valueReferences, nValueReferences, values, INTEGERS)) {
        return fmi3Error;
    }
    for (k = 0; k < nValueReferences; k++) values[k] = INTEGER(&inst->data, valueReferences[k]);
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    Instance *inst = instance;
    size_t k;
    if (!scalars(instance, "fmi3GetBoolean", nValueReferences, nValues)
        || !core_check_get(inst, "fmi3GetBoolean", valueReferences, nValueReferences, values, BOOLEANS)) {
        return fmi3Error;
    }
    for (k = 0; k < nValueReferences; k++) values[k] = BOOLEAN(&inst->data, valueReferences[k]) != 0;
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         fmi3String values[], size_t nValues)
{
    Instance *inst = instance;
    size_t k;
    if (!scalars(instance, "fmi3GetString", nValueReferences, nValues)
        || !core_check_get(inst, "fmi3GetString", valueReferences, nValueReferences, values, STRINGS)) {
        return fmi3Error;
    }
    for (k = 0; k < nValueReferences; k++) values[k] = core_string(inst, valueReferences[k]);
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    if (!scalars(instance, "fmi3SetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)core_set_real(instance, "fmi3SetFloat64", valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues)
{
    if (!scalars(instance, "fmi3SetInt32", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)core_set_integer(instance, "fmi3SetInt32", valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    Instance *inst = instance;
    size_t k;
    if (!scalars(instance, "fmi3SetBoolean", nValueReferences, nValues)
        || !core_check_set(inst, "fmi3SetBoolean", valueReferences, nValueReferences, values, BOOLEANS)) {
        return fmi3Error;
    }
    for (k = 0; k < nValueReferences; k++) BOOLEAN(&inst->data, valueReferences[k]) = values[k] ? 1 : 0;
    core_after_set(inst);
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const fmi3String values[], size_t nValues)
{
    if (!scalars(instance, "fmi3SetString", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)core_set_string(instance, "fmi3SetString", valueReferences, nValueReferences, values);
}

/* The types this FMU has no variable of: any value reference is refused ("... is not a Float32
   variable"), an empty call is fine. */
static fmi3Status absent(fmi3Instance instance, const char *function, const char *type, int set,
                         const fmi3ValueReference valueReferences[], size_t nValueReferences, const void *values)
{
    const TypeRange none = {0, 0, type};
    if (set) return core_check_set(instance, function, valueReferences, nValueReferences, values, none) ? fmi3OK : fmi3Error;
    return core_check_get(instance, function, valueReferences, nValueReferences, values, none) ? fmi3OK : fmi3Error;
}

#define ABSENT_TYPE(Type)                                                                                  \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],            \
                             size_t nValueReferences, fmi3##Type values[], size_t nValues)                  \
    {                                                                                                       \
        (void)nValues;                                                                                      \
        return absent(instance, "fmi3Get" #Type, #Type, 0, valueReferences, nValueReferences, values);      \
    }                                                                                                       \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],            \
                             size_t nValueReferences, const fmi3##Type values[], size_t nValues)            \
    {                                                                                                       \
        (void)nValues;                                                                                      \
        return absent(instance, "fmi3Set" #Type, #Type, 1, valueReferences, nValueReferences, values);      \
    }

ABSENT_TYPE(Float32)
ABSENT_TYPE(Int8)
ABSENT_TYPE(UInt8)
ABSENT_TYPE(Int16)
ABSENT_TYPE(UInt16)
ABSENT_TYPE(UInt32)
ABSENT_TYPE(Int64)
ABSENT_TYPE(UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueSizes, (void)nValues;
    return absent(instance, "fmi3GetBinary", "Binary", 0, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes, (void)nValues;
    return absent(instance, "fmi3SetBinary", "Binary", 1, valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[])
{
    return absent(instance, "fmi3GetClock", "Clock", 0, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[])
{
    return absent(instance, "fmi3SetClock", "Clock", 1, valueReferences, nValueReferences, values);
}

/* ------------------------------------------------------------------------ output derivatives */

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    if (!scalars(instance, "fmi3GetOutputDerivatives", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)core_get_output_derivatives(instance, "fmi3GetOutputDerivatives", valueReferences,
                                                   nValueReferences, orders, values);
}

/* ---------------------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return (fmi3Status)core_get_state(instance, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    return (fmi3Status)core_set_state(instance, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return (fmi3Status)core_free_state(instance, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    (void)FMUState; /* every state has the same size */
    return (fmi3Status)core_state_size(instance, "fmi3SerializedFMUStateSize", size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    return (fmi3Status)core_serialize(instance, "fmi3SerializeFMUState", FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    return (fmi3Status)core_deserialize(instance, "fmi3DeserializeFMUState", serializedState, size, FMUState);
}

/* ------------------------------------------------------------------------------ stepping */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    Instance *inst = instance;
    Status status;
    (void)noSetFMUStatePriorToCurrentPoint; /* states are copies: nothing to release */
    if (!core_allowed(inst, "fmi3DoStep", ANY_MODE)) return fmi3Error;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL
        || lastSuccessfulTime == NULL) {
        return (fmi3Status)FAIL(inst, "fmi3DoStep: NULL output argument");
    }
    status = core_do_step(inst, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = inst->data.time;
    return (fmi3Status)status;
}

/* --------------------------------------------------------------- capabilities not offered */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference, (void)nDependencies;
    return not_provided(instance, "fmi3GetNumberOfVariableDependencies", "see ModelStructure");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    return not_provided(instance, "fmi3GetVariableDependencies", "see ModelStructure");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    return not_provided(instance, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives = false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    return not_provided(instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives = false");
}

#define NO_EVENTS "hasEventMode = false"
#define NO_CLOCKS "the FMU has no clocks"
#define NO_CONFIGURATION "the FMU has no structural parameters"
#define CO_SIMULATION "co-simulation only"

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return not_provided(instance, "fmi3EnterEventMode", NO_EVENTS); }

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return not_provided(instance, "fmi3EnterStepMode", NO_EVENTS); }

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return not_provided(instance, "fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates = false");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    return not_provided(instance, "fmi3UpdateDiscreteStates", NO_EVENTS);
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return not_provided(instance, "fmi3EnterConfigurationMode", NO_CONFIGURATION);
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return not_provided(instance, "fmi3ExitConfigurationMode", NO_CONFIGURATION);
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences, (void)nValueReferences, (void)intervals, (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions, (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    return not_provided(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences, (void)nValueReferences, (void)intervals;
    return not_provided(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    return not_provided(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference, (void)activationTime;
    return not_provided(instance, "fmi3ActivateModelPartition", CO_SIMULATION);
}

/* Model exchange: never instantiated (fmi3InstantiateModelExchange answers NULL). */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    return not_provided(instance, "fmi3EnterContinuousTimeMode", CO_SIMULATION);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return not_provided(instance, "fmi3CompletedIntegratorStep", CO_SIMULATION);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    return not_provided(instance, "fmi3SetTime", CO_SIMULATION);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates, (void)nContinuousStates;
    return not_provided(instance, "fmi3SetContinuousStates", CO_SIMULATION);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    (void)derivatives, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetContinuousStateDerivatives", CO_SIMULATION);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    (void)eventIndicators, (void)nEventIndicators;
    return not_provided(instance, "fmi3GetEventIndicators", CO_SIMULATION);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    (void)continuousStates, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetContinuousStates", CO_SIMULATION);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    (void)nominals, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetNominalsOfContinuousStates", CO_SIMULATION);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    return not_provided(instance, "fmi3GetNumberOfEventIndicators", CO_SIMULATION);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    return not_provided(instance, "fmi3GetNumberOfContinuousStates", CO_SIMULATION);
}
