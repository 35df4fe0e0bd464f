/* The library of a quadcosim pythonfmu3 FMU (FMI 3.0, Linux): pythonfmu3's library, and the Python
 * runtime loaded first in a host that has none (python_runtime.c, shared with the FMI 2.0 shim).
 *
 * pythonfmu3's library, unchanged, lies beside this one as <modelIdentifier>_pythonfmu.so. It is
 * loaded at the first fmi3Instantiate* (after the recorded libpython, when the process has no
 * Python), and every fmi3 function is forwarded to it, its instance pointer passed through. When
 * it cannot be loaded, the instantiate logs why (fmi3Error, "logStatusError") and returns NULL;
 * a call before any instantiate answers fmi3Error.
 */
#include "python_runtime.c" /* load_error, fail; the Python runtime */

#include "fmi3Functions.h"

/* ------------------------------------------------------------------ pythonfmu3's library */

/* The Get and Set of the types with one signature each. */
#define VALUES(X, get_or_set, constness)                                                                    \
    VALUE(X, get_or_set, constness, Float32) VALUE(X, get_or_set, constness, Float64)                      \
    VALUE(X, get_or_set, constness, Int8) VALUE(X, get_or_set, constness, UInt8)                           \
    VALUE(X, get_or_set, constness, Int16) VALUE(X, get_or_set, constness, UInt16)                         \
    VALUE(X, get_or_set, constness, Int32) VALUE(X, get_or_set, constness, UInt32)                         \
    VALUE(X, get_or_set, constness, Int64) VALUE(X, get_or_set, constness, UInt64)                         \
    VALUE(X, get_or_set, constness, Boolean) VALUE(X, get_or_set, constness, String)
#define VALUE(X, get_or_set, constness, type)                                                               \
    X(fmi3##get_or_set##type, (fmi3Instance instance, const fmi3ValueReference valueReferences[],           \
      size_t nValueReferences, constness fmi3##type values[], size_t nValues),                             \
      (instance, valueReferences, nValueReferences, values, nValues))

/* Every fmi3 function that returns an fmi3Status: X(name, parameters, arguments). */
#define FORWARDED(X)                                                                                        \
    X(fmi3SetDebugLogging, (fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const          \
      fmi3String categories[]), (instance, loggingOn, nCategories, categories))                              \
    X(fmi3EnterInitializationMode, (fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64         \
      tolerance, fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime), (instance,       \
      toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime))                                    \
    X(fmi3ExitInitializationMode, (fmi3Instance instance), (instance))                                       \
    X(fmi3EnterEventMode, (fmi3Instance instance), (instance))                                               \
    X(fmi3Terminate, (fmi3Instance instance), (instance))                                                    \
    X(fmi3Reset, (fmi3Instance instance), (instance))                                                        \
    VALUES(X, Get, ) VALUES(X, Set, const)                                                                   \
    X(fmi3GetBinary, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t              \
      nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues), (instance,                \
      valueReferences, nValueReferences, valueSizes, values, nValues))                                       \
    X(fmi3GetClock, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t               \
      nValueReferences, fmi3Clock values[]), (instance, valueReferences, nValueReferences, values))          \
    X(fmi3SetBinary, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t              \
      nValueReferences, const size_t valueSizes[], const fmi3Binary values[], size_t nValues),               \
      (instance, valueReferences, nValueReferences, valueSizes, values, nValues))                            \
    X(fmi3SetClock, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t               \
      nValueReferences, const fmi3Clock values[]), (instance, valueReferences, nValueReferences,             \
      values))                                                                                               \
    X(fmi3GetNumberOfVariableDependencies, (fmi3Instance instance, fmi3ValueReference valueReference,        \
      size_t* nDependencies), (instance, valueReference, nDependencies))                                     \
    X(fmi3GetVariableDependencies, (fmi3Instance instance, fmi3ValueReference dependent, size_t              \
      elementIndicesOfDependent[], fmi3ValueReference independents[], size_t                                 \
      elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t nDependencies),           \
      (instance, dependent, elementIndicesOfDependent, independents, elementIndicesOfIndependents,           \
      dependencyKinds, nDependencies))                                                                       \
    X(fmi3GetFMUState, (fmi3Instance instance, fmi3FMUState* FMUState), (instance, FMUState))                \
    X(fmi3SetFMUState, (fmi3Instance instance, fmi3FMUState FMUState), (instance, FMUState))                 \
    X(fmi3FreeFMUState, (fmi3Instance instance, fmi3FMUState* FMUState), (instance, FMUState))               \
    X(fmi3SerializedFMUStateSize, (fmi3Instance instance, fmi3FMUState FMUState, size_t* size),              \
      (instance, FMUState, size))                                                                            \
    X(fmi3SerializeFMUState, (fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],      \
      size_t size), (instance, FMUState, serializedState, size))                                             \
    X(fmi3DeserializeFMUState, (fmi3Instance instance, const fmi3Byte serializedState[], size_t size,        \
      fmi3FMUState* FMUState), (instance, serializedState, size, FMUState))                                  \
    X(fmi3GetDirectionalDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t      \
      nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t         \
      nSeed, fmi3Float64 sensitivity[], size_t nSensitivity), (instance, unknowns, nUnknowns, knowns,        \
      nKnowns, seed, nSeed, sensitivity, nSensitivity))                                                      \
    X(fmi3GetAdjointDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t          \
      nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t         \
      nSeed, fmi3Float64 sensitivity[], size_t nSensitivity), (instance, unknowns, nUnknowns, knowns,        \
      nKnowns, seed, nSeed, sensitivity, nSensitivity))                                                      \
    X(fmi3EnterConfigurationMode, (fmi3Instance instance), (instance))                                       \
    X(fmi3ExitConfigurationMode, (fmi3Instance instance), (instance))                                        \
    X(fmi3GetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t     \
      nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]), (instance,             \
      valueReferences, nValueReferences, intervals, qualifiers))                                             \
    X(fmi3GetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[],           \
      size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier        \
      qualifiers[]), (instance, valueReferences, nValueReferences, counters, resolutions, qualifiers))       \
    X(fmi3GetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t        \
      nValueReferences, fmi3Float64 shifts[]), (instance, valueReferences, nValueReferences, shifts))        \
    X(fmi3GetShiftFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t       \
      nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]), (instance, valueReferences,        \
      nValueReferences, counters, resolutions))                                                              \
    X(fmi3SetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t     \
      nValueReferences, const fmi3Float64 intervals[]), (instance, valueReferences, nValueReferences,        \
      intervals))                                                                                            \
    X(fmi3SetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[],           \
      size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), (instance,      \
      valueReferences, nValueReferences, counters, resolutions))                                             \
    X(fmi3SetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t        \
      nValueReferences, const fmi3Float64 shifts[]), (instance, valueReferences, nValueReferences,           \
      shifts))                                                                                               \
    X(fmi3SetShiftFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t       \
      nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), (instance,             \
      valueReferences, nValueReferences, counters, resolutions))                                             \
    X(fmi3EvaluateDiscreteStates, (fmi3Instance instance), (instance))                                       \
    X(fmi3UpdateDiscreteStates, (fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,               \
      fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged, fmi3Boolean*         \
      valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime),       \
      (instance, discreteStatesNeedUpdate, terminateSimulation, nominalsOfContinuousStatesChanged,           \
      valuesOfContinuousStatesChanged, nextEventTimeDefined, nextEventTime))                                 \
    X(fmi3EnterContinuousTimeMode, (fmi3Instance instance), (instance))                                      \
    X(fmi3CompletedIntegratorStep, (fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,     \
      fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation), (instance,                             \
      noSetFMUStatePriorToCurrentPoint, enterEventMode, terminateSimulation))                                \
    X(fmi3SetTime, (fmi3Instance instance, fmi3Float64 time), (instance, time))                              \
    X(fmi3SetContinuousStates, (fmi3Instance instance, const fmi3Float64 continuousStates[], size_t          \
      nContinuousStates), (instance, continuousStates, nContinuousStates))                                   \
    X(fmi3GetContinuousStateDerivatives, (fmi3Instance instance, fmi3Float64 derivatives[], size_t           \
      nContinuousStates), (instance, derivatives, nContinuousStates))                                        \
    X(fmi3GetEventIndicators, (fmi3Instance instance, fmi3Float64 eventIndicators[], size_t                  \
      nEventIndicators), (instance, eventIndicators, nEventIndicators))                                      \
    X(fmi3GetContinuousStates, (fmi3Instance instance, fmi3Float64 continuousStates[], size_t                \
      nContinuousStates), (instance, continuousStates, nContinuousStates))                                   \
    X(fmi3GetNominalsOfContinuousStates, (fmi3Instance instance, fmi3Float64 nominals[], size_t              \
      nContinuousStates), (instance, nominals, nContinuousStates))                                           \
    X(fmi3GetNumberOfEventIndicators, (fmi3Instance instance, size_t* nEventIndicators), (instance,          \
      nEventIndicators))                                                                                     \
    X(fmi3GetNumberOfContinuousStates, (fmi3Instance instance, size_t* nContinuousStates), (instance,        \
      nContinuousStates))                                                                                    \
    X(fmi3EnterStepMode, (fmi3Instance instance), (instance))                                                \
    X(fmi3GetOutputDerivatives, (fmi3Instance instance, const fmi3ValueReference valueReferences[],          \
      size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues),              \
      (instance, valueReferences, nValueReferences, orders, values, nValues))                                \
    X(fmi3DoStep, (fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64                 \
      communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean*                      \
      eventHandlingNeeded, fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn, fmi3Float64*          \
      lastSuccessfulTime), (instance, currentCommunicationPoint, communicationStepSize,                      \
      noSetFMUStatePriorToCurrentPoint, eventHandlingNeeded, terminateSimulation, earlyReturn,               \
      lastSuccessfulTime))                                                                                   \
    X(fmi3ActivateModelPartition, (fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64     \
      activationTime), (instance, clockReference, activationTime))

#define INSTANTIATES(X)                                                                                     \
    X(fmi3InstantiateModelExchange) X(fmi3InstantiateCoSimulation) X(fmi3InstantiateScheduledExecution)

static struct {
#define FIELD(name, parameters, arguments) name##TYPE *name;
#define INSTANTIATE_FIELD(name) name##TYPE *name;
    FORWARDED(FIELD)
    INSTANTIATES(INSTANTIATE_FIELD)
    fmi3FreeInstanceTYPE *fmi3FreeInstance;
#undef FIELD
#undef INSTANTIATE_FIELD
} lib;

static void load(void)
{
    void *handle = open_pythonfmu((const void *)&lib);
    if (handle == NULL) return;
#define RESOLVE(name)                                                                                       \
    if ((lib.name = (name##TYPE *)dlsym(handle, #name)) == NULL) {                                          \
        fail("pythonfmu3's library has no %s", #name);                                                      \
        return;                                                                                             \
    }
#define RESOLVE3(name, parameters, arguments) RESOLVE(name)
    FORWARDED(RESOLVE3)
    INSTANTIATES(RESOLVE)
    RESOLVE(fmi3FreeInstance)
#undef RESOLVE3
#undef RESOLVE
}

/* 1 when pythonfmu3's library is loaded; else why not to the host's logger (from `function`), 0. */
static int loaded(const char *function, fmi3InstanceEnvironment environment, fmi3LogMessageCallback logMessage)
{
    static pthread_once_t once = PTHREAD_ONCE_INIT;
    char message[sizeof load_error + 100];
    pthread_once(&once, load);
    if (load_error[0] == '\0') return 1;
    if (logMessage != NULL) {
        snprintf(message, sizeof message, "%s: %s", function, load_error);
        logMessage(environment, fmi3Error, "logStatusError", message);
    }
    return 0;
}

/* ------------------------------------------------------------------------------ functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

/* pythonfmu3's instantiate, once its library is loaded; the first after this library loaded
   libpython starts the interpreter under the recorded environment. */
#define INSTANTIATE(name, parameters, arguments)                                                            \
    fmi3Instance name parameters                                                                            \
    {                                                                                                       \
        Start start;                                                                                        \
        fmi3Instance instance;                                                                              \
        if (!loaded(#name, instanceEnvironment, logMessage)) return NULL;                                   \
        if (!python_before_start(&start)) {                                                                 \
            if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logStatusError",           \
                                               #name ": out of memory");                                    \
            return NULL;                                                                                    \
        }                                                                                                   \
        instance = lib.name arguments;                                                                      \
        python_after_start(&start);                                                                         \
        return instance;                                                                                    \
    }

INSTANTIATE(fmi3InstantiateModelExchange,
            (fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
             fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
             fmi3LogMessageCallback logMessage),
            (instanceName, instantiationToken, resourcePath, visible, loggingOn, instanceEnvironment, logMessage))
INSTANTIATE(fmi3InstantiateCoSimulation,
            (fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
             fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
             const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
             fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
             fmi3IntermediateUpdateCallback intermediateUpdate),
            (instanceName, instantiationToken, resourcePath, visible, loggingOn, eventModeUsed, earlyReturnAllowed,
             requiredIntermediateVariables, nRequiredIntermediateVariables, instanceEnvironment, logMessage,
             intermediateUpdate))
INSTANTIATE(fmi3InstantiateScheduledExecution,
            (fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
             fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
             fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
             fmi3UnlockPreemptionCallback unlockPreemption),
            (instanceName, instantiationToken, resourcePath, visible, loggingOn, instanceEnvironment, logMessage,
             clockUpdate, lockPreemption, unlockPreemption))

void fmi3FreeInstance(fmi3Instance instance)
{
    if (lib.fmi3FreeInstance != NULL) lib.fmi3FreeInstance(instance);
}

/* The others: forwarded (fmi3Error before pythonfmu3's library is loaded: there is no instance yet). */
#define FORWARD(name, parameters, arguments)                                                                \
    fmi3Status name parameters { return lib.name != NULL ? lib.name arguments : fmi3Error; }
FORWARDED(FORWARD)
