/*
 * fmi3_cosimulation.c: the FMI 3.0 co-simulation API of the test FMUs of tests/support/c_fmus3.py,
 * around one model (model3.h). As the FMI 2.0 skeleton, it never trusts its host: every pointer,
 * value reference, type, number of values, value and call order is checked, and a call that
 * cannot be honoured answers fmi3Error, logs why (category logStatusError) and changes nothing.
 * A step ends as the model says (model3.h, Ending): on, with terminateSimulation (and earlyReturn
 * when the model stopped before the step's end), with fmi3Discard and terminateSimulation, or
 * returned early; lastSuccessfulTime is always the time the model reached.
 * Arrays: a variable of N elements takes N values of the values[] array, in row-major order.
 * FMU states: get, set and free. Output derivatives (fmi3GetOutputDerivatives) of the Float64
 * outputs up to the model's MAX_OUTPUT_DERIVATIVE_ORDER, when it is 1 or more (model3.h,
 * model_derivative). Not supported (fmi3Error): event mode, clocks, model exchange, scheduled
 * execution, configuration mode, other derivatives, serialization, dependencies at run time.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "model3.h"

/* Relative tolerance when comparing communication points [-]. */
#define TIME_TOLERANCE 1e-9

/* The states of FMI 3.0's co-simulation state machine, as bits; ENDED: the model ended the
   simulation (the host may read values, get or set an FMU state, and terminate). */
typedef enum { INSTANTIATED = 1, INITIALIZATION = 2, STEP = 4, ENDED = 8, TERMINATED = 16 } Mode;
#define ANY_MODE (INSTANTIATED | INITIALIZATION | STEP | ENDED | TERMINATED)
#define SETTABLE (INSTANTIATED | INITIALIZATION | STEP)
#define READABLE (INITIALIZATION | STEP | ENDED | TERMINATED)

typedef enum { LOG_ERROR, LOG_DISCARD, N_CATEGORIES } Category;
static const char *const CATEGORY_NAMES[N_CATEGORIES] = {"logStatusError", "logStatusDiscard"};

/* Everything that changes in an instance, and so what an FMU state holds. */
typedef struct {
    Mode mode;
    Values values;
} Snapshot;

typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback logger;
    char *name;
    fmi3Boolean log[N_CATEGORIES];
    fmi3Boolean early_return_allowed;
    fmi3Boolean stop_defined;
    double stop_time;  /* [s] */
    Snapshot now;
} Instance;

/* An FMU state: a snapshot and the instance it belongs to. */
typedef struct {
    const Instance *owner;
    Snapshot snapshot;
} State;

static const char *mode_name(Mode mode)
{
    switch (mode) {
    case INSTANTIATED: return "Instantiated";
    case INITIALIZATION: return "InitializationMode";
    case STEP: return "StepMode";
    case ENDED: return "StepMode (simulation ended)";
    default: return "Terminated";
    }
}

/* ------------------------------------------------------------------------------ logging */

#if defined __GNUC__
__attribute__((format(printf, 4, 5)))
#endif
static fmi3Status say(const Instance *inst, fmi3Status status, Category category, const char *format, ...)
{
    char text[600];
    va_list args;
    if (!inst->log[category] || inst->logger == NULL) return status;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    inst->logger(inst->environment, status, CATEGORY_NAMES[category], text);  /* FMI 3.0: plain text */
    return status;
}

#define REFUSE(inst, ...) say((inst), fmi3Error, LOG_ERROR, __VA_ARGS__)

/* The instance behind `instance` when it is in one of `modes`, else NULL (logged when there is one). */
static Instance *instance_in(fmi3Instance instance, const char *function, unsigned modes)
{
    Instance *inst = (Instance *)instance;
    if (inst == NULL || (inst->now.mode & modes)) return inst;
    REFUSE(inst, "%s: not allowed in state %s", function, mode_name(inst->now.mode));
    return NULL;
}

/* ------------------------------------------------------------------------------ values */

static void start_values(Values *v)
{
    memset(v, 0, sizeof *v);
    START_VALUES(v);
}

/* The model's outputs after a change of its values; `time` is the communication point. */
static void update(Instance *inst)
{
    Values *v = &inst->now.values;
    v->float64[AT_TIME] = v->time;
    if (inst->now.mode == INITIALIZATION) model_start(v);
    if (inst->now.mode != INSTANTIATED) model_outputs(v);
}

static const char *const TYPE_NAMES[] = {"Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32",
                                         "UInt32", "Int64", "UInt64", "Boolean", "String", "Binary"};

/* True when the arrays are there, every value reference names a variable of `type`, and their
   elements are nValues. */
static int access_ok(Instance *inst, const char *function, const fmi3ValueReference vr[], size_t nvr,
                     const void *values, size_t nValues, Type type)
{
    size_t k, total = 0;
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        REFUSE(inst, "%s: %s is NULL", function, vr == NULL ? "valueReferences" : "values");
        return 0;
    }
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= N_VARIABLES || VARIABLES[vr[k]].type != type) {
            REFUSE(inst, "%s: value reference %u is not a %s variable of %s", function, (unsigned)vr[k],
                   TYPE_NAMES[type], MODEL_NAME);
            return 0;
        }
        total += VARIABLES[vr[k]].size;
    }
    if (total != nValues) {
        REFUSE(inst, "%s: nValues is %lu, the variables have %lu values", function, (unsigned long)nValues,
               (unsigned long)total);
        return 0;
    }
    return 1;
}

/* True when `variable` may be set in the instance's state. */
static int settable(Instance *inst, const char *function, const Variable *variable)
{
    if (variable->kind == KIND_OUTPUT || variable->kind == KIND_INDEPENDENT) {
        REFUSE(inst, "%s: %s is not an input or a parameter, and cannot be set", function, variable->name);
        return 0;
    }
    if (variable->kind == KIND_FIXED_PARAMETER && !(inst->now.mode & (INSTANTIATED | INITIALIZATION))) {
        REFUSE(inst, "%s: %s is a fixed parameter, set only before fmi3ExitInitializationMode", function,
               variable->name);
        return 0;
    }
    return 1;
}

/* True when `value` is a valid value of the number `variable`. */
static int in_range(Instance *inst, const char *function, const Variable *variable, double value)
{
    if (!isfinite(value) && (variable->type == T_FLOAT32 || variable->type == T_FLOAT64)) {
        REFUSE(inst, "%s: %s = %g is not a finite number", function, variable->name, value);
        return 0;
    }
    if (value < variable->min || value > variable->max) {
        REFUSE(inst, "%s: %s = %.15g is outside [%.15g, %.15g]", function, variable->name, value,
               variable->min, variable->max);
        return 0;
    }
    return 1;
}

static int any_boolean(Instance *inst, const char *function, const Variable *variable, fmi3Boolean value)
{
    (void)inst, (void)function, (void)variable, (void)value;
    return 1;
}

/* True when `value` is a string that fits into a String variable. */
static int fits(Instance *inst, const char *function, const Variable *variable, fmi3String value)
{
    size_t length;
    if (value == NULL) {
        REFUSE(inst, "%s: the value of %s is NULL", function, variable->name);
        return 0;
    }
    for (length = 0; length < TEXT_SIZE && value[length] != '\0'; length++) continue;
    if (length < TEXT_SIZE) return 1;
    REFUSE(inst, "%s: the value of %s is longer than %d characters", function, variable->name, TEXT_SIZE - 1);
    return 0;
}

#define ASSIGN(target, value) ((target) = (value))
#define COPY_TEXT(target, value) strcpy((target), (value))

/* fmi3Get<Name> and fmi3Set<Name> of the values of `field`, one of the arrays of Values. Every
   value is checked (`valid`) before any is stored, so that a refused call changes nothing. A
   String stays valid until the instance's next call. */
#define ACCESSORS(Name, type, field, ctype, valid, store)                                                     \
    fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,            \
                             ctype values[], size_t nValues)                                              \
    {                                                                                                     \
        const char *function = "fmi3Get" #Name;                                                           \
        Instance *inst = instance_in(instance, function, READABLE);                                       \
        size_t k, e, n = 0;                                                                               \
        if (inst == NULL || !access_ok(inst, function, vr, nvr, values, nValues, type)) return fmi3Error; \
        for (k = 0; k < nvr; k++)                                                                         \
            for (e = 0; e < VARIABLES[vr[k]].size; e++)                                                   \
                values[n++] = inst->now.values.field[VARIABLES[vr[k]].at + e];                            \
        return fmi3OK;                                                                                    \
    }                                                                                                     \
    fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,            \
                             const ctype values[], size_t nValues)                                        \
    {                                                                                                     \
        const char *function = "fmi3Set" #Name;                                                           \
        Instance *inst = instance_in(instance, function, SETTABLE);                                       \
        size_t k, e, n = 0;                                                                               \
        if (inst == NULL || !access_ok(inst, function, vr, nvr, values, nValues, type)) return fmi3Error; \
        for (k = 0; k < nvr; k++) {                                                                       \
            if (!settable(inst, function, &VARIABLES[vr[k]])) return fmi3Error;                           \
            for (e = 0; e < VARIABLES[vr[k]].size; e++)                                                   \
                if (!valid(inst, function, &VARIABLES[vr[k]], values[n++])) return fmi3Error;             \
        }                                                                                                 \
        for (n = 0, k = 0; k < nvr; k++)                                                                  \
            for (e = 0; e < VARIABLES[vr[k]].size; e++)                                                   \
                store(inst->now.values.field[VARIABLES[vr[k]].at + e], values[n++]);                      \
        update(inst);                                                                                     \
        return fmi3OK;                                                                                    \
    }

ACCESSORS(Float32, T_FLOAT32, float32, fmi3Float32, in_range, ASSIGN)
ACCESSORS(Float64, T_FLOAT64, float64, fmi3Float64, in_range, ASSIGN)
ACCESSORS(Int8, T_INT8, int8, fmi3Int8, in_range, ASSIGN)
ACCESSORS(UInt8, T_UINT8, uint8, fmi3UInt8, in_range, ASSIGN)
ACCESSORS(Int16, T_INT16, int16, fmi3Int16, in_range, ASSIGN)
ACCESSORS(UInt16, T_UINT16, uint16, fmi3UInt16, in_range, ASSIGN)
ACCESSORS(Int32, T_INT32, int32, fmi3Int32, in_range, ASSIGN)
ACCESSORS(UInt32, T_UINT32, uint32, fmi3UInt32, in_range, ASSIGN)
ACCESSORS(Int64, T_INT64, int64, fmi3Int64, in_range, ASSIGN)
ACCESSORS(UInt64, T_UINT64, uint64, fmi3UInt64, in_range, ASSIGN)
ACCESSORS(Boolean, T_BOOLEAN, boolean, fmi3Boolean, any_boolean, ASSIGN)
ACCESSORS(String, T_STRING, string, fmi3String, fits, COPY_TEXT)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues)
{
    const char *function = "fmi3GetBinary";
    Instance *inst = instance_in(instance, function, READABLE);
    size_t k, e, n = 0;
    if (inst == NULL || !access_ok(inst, function, vr, nvr, values, nValues, T_BINARY)) return fmi3Error;
    if (nvr > 0 && valueSizes == NULL) return REFUSE(inst, "%s: valueSizes is NULL", function);
    for (k = 0; k < nvr; k++) {
        for (e = 0; e < VARIABLES[vr[k]].size; e++, n++) {
            const Bytes *b = &inst->now.values.binary[VARIABLES[vr[k]].at + e];
            valueSizes[n] = b->size;
            values[n] = b->bytes;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    const char *function = "fmi3SetBinary";
    Instance *inst = instance_in(instance, function, SETTABLE);
    size_t k, e, n = 0;
    if (inst == NULL || !access_ok(inst, function, vr, nvr, values, nValues, T_BINARY)) return fmi3Error;
    if (nvr > 0 && valueSizes == NULL) return REFUSE(inst, "%s: valueSizes is NULL", function);
    for (k = 0; k < nvr; k++) {
        if (!settable(inst, function, &VARIABLES[vr[k]])) return fmi3Error;
        for (e = 0; e < VARIABLES[vr[k]].size; e++, n++) {
            if (valueSizes[n] > TEXT_SIZE)
                return REFUSE(inst, "%s: the value of %s has %lu bytes, more than %d", function,
                              VARIABLES[vr[k]].name, (unsigned long)valueSizes[n], TEXT_SIZE);
            if (valueSizes[n] > 0 && values[n] == NULL)
                return REFUSE(inst, "%s: the value of %s is NULL", function, VARIABLES[vr[k]].name);
        }
    }
    for (n = 0, k = 0; k < nvr; k++) {
        for (e = 0; e < VARIABLES[vr[k]].size; e++, n++) {
            Bytes *b = &inst->now.values.binary[VARIABLES[vr[k]].at + e];
            b->size = valueSizes[n];
            if (b->size > 0) memcpy(b->bytes, values[n], b->size);
        }
    }
    update(inst);
    return fmi3OK;
}

/* ------------------------------------------------------------------ life of an instance */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    Instance draft, *inst;
    size_t size;
    int k;
    (void)resourcePath, (void)visible, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    (void)loggingOn;  /* errors and discards are logged anyway, and there is nothing else */
    memset(&draft, 0, sizeof draft);
    draft.environment = instanceEnvironment;
    draft.logger = logMessage;
    for (k = 0; k < N_CATEGORIES; k++) draft.log[k] = fmi3True;
    if (instanceName == NULL || instanceName[0] == '\0') {
        REFUSE(&draft, "fmi3InstantiateCoSimulation: no instance name");
        return NULL;
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_TOKEN) != 0) {
        REFUSE(&draft, "fmi3InstantiateCoSimulation: instantiation token %s is not that of %s, %s",
               instantiationToken == NULL ? "NULL" : instantiationToken, MODEL_NAME, MODEL_TOKEN);
        return NULL;
    }
    if (eventModeUsed) {
        REFUSE(&draft, "fmi3InstantiateCoSimulation: %s has no event mode", MODEL_NAME);
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        REFUSE(&draft, "fmi3InstantiateCoSimulation: %s has no intermediate update", MODEL_NAME);
        return NULL;
    }
    size = strlen(instanceName) + 1;
    inst = (Instance *)malloc(sizeof *inst);
    draft.name = (char *)malloc(size);
    if (inst == NULL || draft.name == NULL) {
        free(inst);
        free(draft.name);
        draft.name = NULL;
        REFUSE(&draft, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    memcpy(draft.name, instanceName, size);
    draft.early_return_allowed = earlyReturnAllowed;
    *inst = draft;
    inst->now.mode = INSTANTIATED;
    start_values(&inst->now.values);
    return inst;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    Instance *inst = (Instance *)instance;
    if (inst == NULL) return;
    free(inst->name);
    free(inst);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    Instance *inst = instance_in(instance, "fmi3SetDebugLogging", ANY_MODE);
    fmi3Boolean chosen[N_CATEGORIES] = {0};
    size_t k;
    int m;
    if (inst == NULL) return fmi3Error;
    if (nCategories > 0 && categories == NULL) return REFUSE(inst, "fmi3SetDebugLogging: categories is NULL");
    for (k = 0; k < nCategories; k++) {
        for (m = 0; m < N_CATEGORIES; m++) {
            if (categories[k] != NULL && strcmp(categories[k], CATEGORY_NAMES[m]) == 0) break;
        }
        if (m == N_CATEGORIES)
            return REFUSE(inst, "fmi3SetDebugLogging: %s is not a log category (logStatusError, "
                          "logStatusDiscard)", categories[k] == NULL ? "NULL" : categories[k]);
        chosen[m] = fmi3True;
    }
    for (m = 0; m < N_CATEGORIES; m++) {
        if (nCategories == 0 || chosen[m]) inst->log[m] = loggingOn;
    }
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    const char *function = "fmi3EnterInitializationMode";
    Instance *inst = instance_in(instance, function, INSTANTIATED);
    if (inst == NULL) return fmi3Error;
    if (toleranceDefined && !(tolerance >= 0.0 && isfinite(tolerance)))
        return REFUSE(inst, "%s: tolerance %g is not a number >= 0", function, tolerance);
    if (!isfinite(startTime)) return REFUSE(inst, "%s: startTime %g is not finite", function, startTime);
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime))
        return REFUSE(inst, "%s: stopTime %g is not a time after startTime %g", function, stopTime, startTime);
    inst->now.values.time = startTime;
    inst->stop_defined = stopTimeDefined;
    inst->stop_time = stopTime;
    inst->now.mode = INITIALIZATION;
    update(inst);
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    Instance *inst = instance_in(instance, "fmi3ExitInitializationMode", INITIALIZATION);
    if (inst == NULL) return fmi3Error;
    update(inst);
    inst->now.mode = STEP;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    Instance *inst = instance_in(instance, "fmi3Terminate", STEP | ENDED);
    if (inst == NULL) return fmi3Error;
    inst->now.mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    Instance *inst = instance_in(instance, "fmi3Reset", ANY_MODE);
    if (inst == NULL) return fmi3Error;
    memset(&inst->now, 0, sizeof inst->now);
    inst->now.mode = INSTANTIATED;
    start_values(&inst->now.values);
    inst->stop_defined = fmi3False;
    return fmi3OK;
}

/* --------------------------------------------------------------------------------- steps */

static int same_time(double a, double b)
{
    return fabs(a - b) <= TIME_TOLERANCE * fmax(1.0, fabs(b));
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    const char *function = "fmi3DoStep";
    Instance *inst = instance_in(instance, function, STEP);
    double t = currentCommunicationPoint, h = communicationStepSize, end, reached;
    Ending ending = GO_ON;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) return fmi3Error;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL ||
        lastSuccessfulTime == NULL)
        return REFUSE(inst, "%s: an output argument is NULL", function);
    if (!isfinite(t) || !same_time(t, inst->now.values.time))
        return REFUSE(inst, "%s: currentCommunicationPoint %.15g is not the FMU's time %.15g", function, t,
                      inst->now.values.time);
    if (!(isfinite(h) && h > 0.0))
        return REFUSE(inst, "%s: communicationStepSize %g is not a finite number > 0", function, h);
    end = t + h;
    if (inst->stop_defined && end > inst->stop_time && !same_time(end, inst->stop_time))
        return REFUSE(inst, "%s: a step to %.15g goes past the stop time %.15g", function, end, inst->stop_time);
    reached = model_step(&inst->now.values, h, inst->early_return_allowed, &ending);
    inst->now.values.time = ending == GO_ON ? end : reached;
    update(inst);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = ending == TERMINATE || ending == DISCARD;
    *earlyReturn = ending == RETURN_EARLY || (ending == TERMINATE && !same_time(reached, end));
    *lastSuccessfulTime = inst->now.values.time;
    if (*terminateSimulation) inst->now.mode = ENDED;
    if (ending != DISCARD) return fmi3OK;
    return say(inst, fmi3Discard, LOG_DISCARD, "%s: %s ended the simulation at t = %.15g s (step to %.15g s "
               "discarded)", function, MODEL_NAME, reached, end);
}

/* ---------------------------------------------------------------------------- FMU states */

/* The state behind `state` when it is one of this instance's, else NULL (logged). */
static State *own_state(Instance *inst, const char *function, fmi3FMUState state)
{
    State *own = (State *)state;
    if (own == NULL) REFUSE(inst, "%s: the FMU state is NULL", function);
    else if (own->owner != inst) REFUSE(inst, "%s: not an FMU state of instance %s", function, inst->name);
    else return own;
    return NULL;
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    Instance *inst = instance_in(instance, "fmi3GetFMUState", ANY_MODE);
    State *state;
    if (inst == NULL) return fmi3Error;
    if (FMUState == NULL) return REFUSE(inst, "fmi3GetFMUState: FMUState is NULL");
    if (*FMUState == NULL) {
        state = (State *)malloc(sizeof *state);
        if (state == NULL) return REFUSE(inst, "fmi3GetFMUState: out of memory");
        state->owner = inst;
    } else if ((state = own_state(inst, "fmi3GetFMUState", *FMUState)) == NULL) {
        return fmi3Error;
    }
    state->snapshot = inst->now;
    *FMUState = state;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    Instance *inst = instance_in(instance, "fmi3SetFMUState", ANY_MODE);
    State *state;
    if (inst == NULL || (state = own_state(inst, "fmi3SetFMUState", FMUState)) == NULL) return fmi3Error;
    inst->now = state->snapshot;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    Instance *inst = instance_in(instance, "fmi3FreeFMUState", ANY_MODE);
    State *state;
    if (inst == NULL) return fmi3Error;
    if (FMUState == NULL) return REFUSE(inst, "fmi3FreeFMUState: FMUState is NULL");
    if (*FMUState == NULL) return fmi3OK;
    if ((state = own_state(inst, "fmi3FreeFMUState", *FMUState)) == NULL) return fmi3Error;
    state->owner = NULL;
    free(state);
    *FMUState = NULL;
    return fmi3OK;
}

/* ------------------------------------------------------------------------ output derivatives */

#if MAX_OUTPUT_DERIVATIVE_ORDER > 0
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
{
    const char *function = "fmi3GetOutputDerivatives";
    Instance *inst = instance_in(instance, function, STEP | ENDED);
    size_t k, e, n = 0;
    if (inst == NULL || !access_ok(inst, function, vr, nvr, values, nValues, T_FLOAT64)) return fmi3Error;
    if (nvr > 0 && orders == NULL) return REFUSE(inst, "%s: orders is NULL", function);
    for (k = 0; k < nvr; k++) {
        if (VARIABLES[vr[k]].kind != KIND_OUTPUT)
            return REFUSE(inst, "%s: %s is not an output", function, VARIABLES[vr[k]].name);
        if (orders[k] < 1 || orders[k] > MAX_OUTPUT_DERIVATIVE_ORDER)
            return REFUSE(inst, "%s: order %d of %s is not 1 .. %d", function, (int)orders[k],
                          VARIABLES[vr[k]].name, MAX_OUTPUT_DERIVATIVE_ORDER);
    }
    for (k = 0; k < nvr; k++)
        for (e = 0; e < VARIABLES[vr[k]].size; e++)
            values[n++] = model_derivative(&inst->now.values, VARIABLES[vr[k]].at + e, orders[k]);
    return fmi3OK;
}
#endif

/* ------------------------------------------------------------------------ not supported */

static fmi3Status unsupported(fmi3Instance instance, const char *function)
{
    Instance *inst = instance_in(instance, function, ANY_MODE);
    return inst == NULL ? fmi3Error : REFUSE(inst, "%s: not supported by %s", function, MODEL_NAME);
}

/* The other functions of FMI 3.0 (compiled with -Wno-unused-parameter): fmi3Error, logged. */
#define NOT_SUPPORTED return unsupported(instance, __func__)

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                                       MODEL_NAME " is a co-simulation FMU only, not for model exchange");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                                       MODEL_NAME " is a co-simulation FMU only, not for scheduled execution");
    return NULL;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { NOT_SUPPORTED; }
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{ NOT_SUPPORTED; }
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[])
{ NOT_SUPPORTED; }
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) { NOT_SUPPORTED; }
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) { NOT_SUPPORTED; }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) { NOT_SUPPORTED; }
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) { NOT_SUPPORTED; }
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) { NOT_SUPPORTED; }
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity) { NOT_SUPPORTED; }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) { NOT_SUPPORTED; }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { NOT_SUPPORTED; }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { NOT_SUPPORTED; }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) { NOT_SUPPORTED; }
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) { NOT_SUPPORTED; }
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) { NOT_SUPPORTED; }
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) { NOT_SUPPORTED; }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) { NOT_SUPPORTED; }
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) { NOT_SUPPORTED; }
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) { NOT_SUPPORTED; }
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) { NOT_SUPPORTED; }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { NOT_SUPPORTED; }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) { NOT_SUPPORTED; }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { NOT_SUPPORTED; }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{ NOT_SUPPORTED; }
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) { NOT_SUPPORTED; }
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) { NOT_SUPPORTED; }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) { NOT_SUPPORTED; }
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{ NOT_SUPPORTED; }
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{ NOT_SUPPORTED; }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) { NOT_SUPPORTED; }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) { NOT_SUPPORTED; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) { NOT_SUPPORTED; }
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { NOT_SUPPORTED; }
#if MAX_OUTPUT_DERIVATIVE_ORDER == 0
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
{ NOT_SUPPORTED; }
#endif
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) { NOT_SUPPORTED; }
