/*
 * fmi2_cosimulation.c: the FMI 2.0 co-simulation API of the test FMUs of tests/support/c_fmus.py,
 * around one model (model.h). It never trusts its host: every pointer, value reference, value
 * and call order is checked. A call that cannot be honoured answers fmi2Error, logs why
 * (category logStatusError) and changes nothing, so the instance goes on in its state. A step
 * the model cuts short answers fmi2Discard: the model wants to end the simulation where it
 * stopped (FMI 2.0, section 4.2.3), fmi2GetBooleanStatus(fmi2Terminated) is then fmi2True and
 * fmi2GetRealStatus(fmi2LastSuccessfulTime) that time.
 * Errors and discards reach the logger whether logging is on or not (there is no debug output);
 * fmi2SetDebugLogging switches them by category.
 * FMU states: get, set and free; not serialization or asynchronous steps. Input and output
 * derivatives of order 1 where the model has them (MAX_OUTPUT_DERIVATIVE_ORDER 1; an input's rate
 * holds until it is set again), else fmi2Error.
 */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

/* Relative tolerance when comparing communication points [-]. */
#define TIME_TOLERANCE 1e-9

/* The states of FMI 2.0's co-simulation state machine, as bits: a call names those it allows. */
typedef enum {
    INSTANTIATED = 1, INITIALIZATION = 2, STEP_COMPLETE = 4, STEP_FAILED = 8, TERMINATED = 16
} Mode;
#define ANY_MODE (INSTANTIATED | INITIALIZATION | STEP_COMPLETE | STEP_FAILED | TERMINATED)
#define SETTABLE (INSTANTIATED | INITIALIZATION | STEP_COMPLETE)
#define READABLE (INITIALIZATION | STEP_COMPLETE | STEP_FAILED | TERMINATED)
#define STEPPED (STEP_COMPLETE | STEP_FAILED | TERMINATED)

typedef enum { LOG_ERROR, LOG_DISCARD, N_CATEGORIES } Category;
static const char *const CATEGORY_NAMES[N_CATEGORIES] = {"logStatusError", "logStatusDiscard"};

/* Everything that changes in an instance, and so what an FMU state holds. */
typedef struct {
    Mode mode;
    Values values;
    fmi2Boolean terminated;  /* the model ended the simulation at values.time */
} Snapshot;

typedef struct {
    fmi2CallbackFunctions callbacks;
    const char *name;
    fmi2Boolean log[N_CATEGORIES];
    fmi2Boolean stop_defined;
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
    case STEP_COMPLETE: return "StepComplete";
    case STEP_FAILED: return "StepFailed";
    default: return "Terminated";
    }
}

/* ------------------------------------------------------------------------------ logging */

#if defined __GNUC__
__attribute__((format(printf, 4, 5)))
#endif
static fmi2Status say(const Instance *inst, fmi2Status status, Category category, const char *format, ...)
{
    char text[600], escaped[2 * sizeof text];
    size_t i, j = 0;
    va_list args;
    if (!inst->log[category] || inst->callbacks.logger == NULL) return status;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    for (i = 0; text[i] != '\0'; i++) {  /* the logger reads a printf format: '%' is "%%" */
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->name, status,
                           CATEGORY_NAMES[category], escaped);
    return status;
}

#define REFUSE(inst, ...) say((inst), fmi2Error, LOG_ERROR, __VA_ARGS__)

/* The instance behind `c` when it is in one of `modes`, else NULL (logged when there is one). */
static Instance *instance(fmi2Component c, const char *function, unsigned modes)
{
    Instance *inst = (Instance *)c;
    if (inst == NULL || (inst->now.mode & modes)) return inst;
    REFUSE(inst, "%s: not allowed in state %s", function, mode_name(inst->now.mode));
    return NULL;
}

/* ------------------------------------------------------------------------------ values */

static void start_values(Values *v)
{
    int k;
    memset(v, 0, sizeof *v);
    for (k = 0; k < N_REALS; k++) v->real[k] = REALS[k].start;
    for (k = 0; k < N_INTEGERS; k++) v->integer[k] = (fmi2Integer)INTEGERS[k].start;
    for (k = 0; k < N_BOOLEANS; k++) v->boolean[k] = BOOLEANS[k].start != 0.0;
    for (k = 0; k < N_STRINGS; k++) strcpy(v->string[k], STRINGS[k].text);
}

/* The model's outputs after a change of its values. */
static void update(Instance *inst)
{
    if (inst->now.mode == INITIALIZATION) model_start(&inst->now.values);
    if (inst->now.mode != INSTANTIATED) model_outputs(&inst->now.values);
}

/* True when the arrays are there and every value reference names one of the `count` variables
   of `type`. */
static int references(Instance *inst, const char *function, const fmi2ValueReference vr[], size_t nvr,
                      const void *value, fmi2ValueReference count, const char *type)
{
    size_t k;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        REFUSE(inst, "%s: %s is NULL", function, vr == NULL ? "vr" : "value");
        return 0;
    }
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= count) {
            REFUSE(inst, "%s: value reference %u is not a %s variable of %s (%u of them)", function,
                   vr[k], type, MODEL_NAME, count);
            return 0;
        }
    }
    return 1;
}

/* True when `variable` may be set in the instance's state. */
static int settable(Instance *inst, const char *function, const Variable *variable)
{
    if (variable->kind == KIND_OUTPUT) {
        REFUSE(inst, "%s: %s is an output; only inputs and parameters can be set", function, variable->name);
        return 0;
    }
    if (variable->kind == KIND_FIXED_PARAMETER && !(inst->now.mode & (INSTANTIATED | INITIALIZATION))) {
        REFUSE(inst, "%s: %s is a fixed parameter, set only before fmi2ExitInitializationMode", function,
               variable->name);
        return 0;
    }
    return 1;
}

/* True when `value` is a valid value of the Real or Integer `variable`. */
static int in_range(Instance *inst, const char *function, const Variable *variable, double value)
{
    if (!isfinite(value)) {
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

static int is_boolean(Instance *inst, const char *function, const Variable *variable, fmi2Boolean value)
{
    if (value == fmi2True || value == fmi2False) return 1;
    REFUSE(inst, "%s: %s = %d is neither fmi2True (1) nor fmi2False (0)", function, variable->name, value);
    return 0;
}

/* True when `value` is a string that fits into a String variable. */
static int fits(Instance *inst, const char *function, const Variable *variable, fmi2String value)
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

static void store_real(Values *v, fmi2ValueReference vr, fmi2Real value) { v->real[vr] = value; }
static void store_integer(Values *v, fmi2ValueReference vr, fmi2Integer value) { v->integer[vr] = value; }
static void store_boolean(Values *v, fmi2ValueReference vr, fmi2Boolean value) { v->boolean[vr] = value; }
static void store_string(Values *v, fmi2ValueReference vr, fmi2String value) { strcpy(v->string[vr], value); }

/* fmi2Set<Type>: every value is checked (`valid`) before any is stored, so that a refused call
   changes nothing. */
#define SETTER(Type, table, count, valid, store)                                                       \
    fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,              \
                             const fmi2##Type value[])                                                 \
    {                                                                                                  \
        const char *function = "fmi2Set" #Type;                                                        \
        Instance *inst = instance(c, function, SETTABLE);                                              \
        size_t k;                                                                                      \
        if (inst == NULL || !references(inst, function, vr, nvr, value, count, #Type)) return fmi2Error; \
        for (k = 0; k < nvr; k++) {                                                                    \
            const Variable *variable = &table[vr[k]];                                                  \
            if (!settable(inst, function, variable) || !valid(inst, function, variable, value[k]))     \
                return fmi2Error;                                                                      \
        }                                                                                              \
        for (k = 0; k < nvr; k++) store(&inst->now.values, vr[k], value[k]);                           \
        update(inst);                                                                                  \
        return fmi2OK;                                                                                 \
    }

SETTER(Real, REALS, N_REALS, in_range, store_real)
SETTER(Integer, INTEGERS, N_INTEGERS, in_range, store_integer)
SETTER(Boolean, BOOLEANS, N_BOOLEANS, is_boolean, store_boolean)
SETTER(String, STRINGS, N_STRINGS, fits, store_string)

/* fmi2Get<Type>: the values of `field`, one of the arrays of Values. A String stays valid until
   the instance's next call. */
#define GETTER(Type, field, count)                                                                     \
    fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,              \
                             fmi2##Type value[])                                                       \
    {                                                                                                  \
        const char *function = "fmi2Get" #Type;                                                        \
        Instance *inst = instance(c, function, READABLE);                                              \
        size_t k;                                                                                      \
        if (inst == NULL || !references(inst, function, vr, nvr, value, count, #Type)) return fmi2Error; \
        for (k = 0; k < nvr; k++) value[k] = inst->now.values.field[vr[k]];                            \
        return fmi2OK;                                                                                 \
    }

GETTER(Real, real, N_REALS)
GETTER(Integer, integer, N_INTEGERS)
GETTER(Boolean, boolean, N_BOOLEANS)
GETTER(String, string, N_STRINGS)

/* ------------------------------------------------------------------ life of an instance */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    Instance draft, *inst;
    char *copy;
    size_t size;
    int k;
    (void)resources;
    (void)visible;
    (void)loggingOn;  /* errors and discards are logged anyway, and there is nothing else */
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    memset(&draft, 0, sizeof draft);
    draft.callbacks = *functions;
    draft.name = name == NULL ? "?" : name;
    for (k = 0; k < N_CATEGORIES; k++) draft.log[k] = fmi2True;
    if (name == NULL || name[0] == '\0') {
        REFUSE(&draft, "fmi2Instantiate: no instance name");
        return NULL;
    }
    if (type != fmi2CoSimulation) {
        REFUSE(&draft, "fmi2Instantiate: %s is a co-simulation FMU only, not for model exchange", MODEL_NAME);
        return NULL;
    }
    if (guid == NULL || strcmp(guid, MODEL_GUID) != 0) {
        REFUSE(&draft, "fmi2Instantiate: GUID %s is not the GUID of %s, %s", guid == NULL ? "NULL" : guid,
               MODEL_NAME, MODEL_GUID);
        return NULL;
    }
    size = strlen(name) + 1;
    inst = (Instance *)functions->allocateMemory(1, sizeof *inst);
    copy = (char *)functions->allocateMemory(size, 1);
    if (inst == NULL || copy == NULL) {
        if (inst != NULL) functions->freeMemory(inst);
        if (copy != NULL) functions->freeMemory(copy);
        REFUSE(&draft, "fmi2Instantiate: out of memory");
        return NULL;
    }
    memcpy(copy, name, size);
    *inst = draft;
    inst->name = copy;
    inst->now.mode = INSTANTIATED;
    start_values(&inst->now.values);
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (inst == NULL) return;
    inst->callbacks.freeMemory((void *)inst->name);
    inst->callbacks.freeMemory(inst);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *inst = instance(c, "fmi2SetDebugLogging", ANY_MODE);
    fmi2Boolean chosen[N_CATEGORIES] = {0};
    size_t k;
    int m;
    if (inst == NULL) return fmi2Error;
    if (nCategories > 0 && categories == NULL) return REFUSE(inst, "fmi2SetDebugLogging: categories is NULL");
    for (k = 0; k < nCategories; k++) {
        for (m = 0; m < N_CATEGORIES; m++) {
            if (categories[k] != NULL && strcmp(categories[k], CATEGORY_NAMES[m]) == 0) break;
        }
        if (m == N_CATEGORIES)
            return REFUSE(inst, "fmi2SetDebugLogging: %s is not a log category (logStatusError, "
                          "logStatusDiscard)", categories[k] == NULL ? "NULL" : categories[k]);
        chosen[m] = fmi2True;
    }
    for (m = 0; m < N_CATEGORIES; m++) {
        if (nCategories == 0 || chosen[m]) inst->log[m] = loggingOn != fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *inst = instance(c, "fmi2SetupExperiment", INSTANTIATED);
    if (inst == NULL) return fmi2Error;
    if (toleranceDefined && !(tolerance >= 0.0 && isfinite(tolerance)))
        return REFUSE(inst, "fmi2SetupExperiment: tolerance %g is not a number >= 0", tolerance);
    if (!isfinite(startTime))
        return REFUSE(inst, "fmi2SetupExperiment: startTime %g is not finite", startTime);
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime))
        return REFUSE(inst, "fmi2SetupExperiment: stopTime %g is not a time after startTime %g", stopTime,
                      startTime);
    inst->now.values.time = startTime;
    inst->stop_defined = stopTimeDefined != fmi2False;
    inst->stop_time = stopTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *inst = instance(c, "fmi2EnterInitializationMode", INSTANTIATED);
    if (inst == NULL) return fmi2Error;
    inst->now.mode = INITIALIZATION;
    update(inst);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *inst = instance(c, "fmi2ExitInitializationMode", INITIALIZATION);
    if (inst == NULL) return fmi2Error;
    update(inst);
    inst->now.mode = STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *inst = instance(c, "fmi2Terminate", STEP_COMPLETE | STEP_FAILED);
    if (inst == NULL) return fmi2Error;
    inst->now.mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *inst = instance(c, "fmi2Reset", ANY_MODE);
    if (inst == NULL) return fmi2Error;
    memset(&inst->now, 0, sizeof inst->now);
    inst->now.mode = INSTANTIATED;
    start_values(&inst->now.values);
    inst->stop_defined = fmi2False;
    return fmi2OK;
}

/* --------------------------------------------------------------------------------- steps */

static int same_time(double a, double b)
{
    return fabs(a - b) <= TIME_TOLERANCE * fmax(1.0, fabs(b));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *inst = instance(c, "fmi2DoStep", STEP_COMPLETE);
    double t = currentCommunicationPoint, h = communicationStepSize, end, reached;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) return fmi2Error;
    if (!isfinite(t) || !same_time(t, inst->now.values.time))
        return REFUSE(inst, "fmi2DoStep: currentCommunicationPoint %.15g is not the FMU's time %.15g", t,
                      inst->now.values.time);
    if (!(isfinite(h) && h > 0.0))
        return REFUSE(inst, "fmi2DoStep: communicationStepSize %g is not a finite number > 0", h);
    end = t + h;
    if (inst->stop_defined && end > inst->stop_time && !same_time(end, inst->stop_time))
        return REFUSE(inst, "fmi2DoStep: a step to %.15g goes past the stop time %.15g", end,
                      inst->stop_time);
    reached = model_step(&inst->now.values, h);
    if (same_time(reached, end)) {
        inst->now.values.time = end;
        model_outputs(&inst->now.values);
        return fmi2OK;
    }
    inst->now.values.time = reached;
    inst->now.terminated = fmi2True;
    inst->now.mode = STEP_FAILED;
    model_outputs(&inst->now.values);
    return say(inst, fmi2Discard, LOG_DISCARD, "fmi2DoStep: %s ended the simulation at t = %.15g s (step to "
               "%.15g s refused)", MODEL_NAME, reached, end);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    Instance *inst = instance(c, "fmi2CancelStep", ANY_MODE);
    return inst == NULL ? fmi2Error : REFUSE(inst, "fmi2CancelStep: not supported (no asynchronous steps)");
}

/* A status `kind` the function cannot deliver: fmi2Discard (FMI 2.0, section 4.2.3). */
static fmi2Status unavailable(Instance *inst, const char *function, fmi2StatusKind kind)
{
    return say(inst, fmi2Discard, LOG_DISCARD, "%s: status kind %d is not available from this function "
               "(no asynchronous steps)", function, (int)kind);
}

/* The instance for a status function, when it is allowed and `value` is there. */
static Instance *status_of(fmi2Component c, const char *function, const void *value)
{
    Instance *inst = instance(c, function, STEPPED);
    if (inst != NULL && value == NULL) {
        REFUSE(inst, "%s: value is NULL", function);
        return NULL;
    }
    return inst;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    Instance *inst = status_of(c, "fmi2GetStatus", value);
    return inst == NULL ? fmi2Error : unavailable(inst, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *inst = status_of(c, "fmi2GetRealStatus", value);
    if (inst == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return unavailable(inst, "fmi2GetRealStatus", s);
    *value = inst->now.values.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    Instance *inst = status_of(c, "fmi2GetIntegerStatus", value);
    return inst == NULL ? fmi2Error : unavailable(inst, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *inst = status_of(c, "fmi2GetBooleanStatus", value);
    if (inst == NULL) return fmi2Error;
    if (s != fmi2Terminated) return unavailable(inst, "fmi2GetBooleanStatus", s);
    *value = inst->now.terminated;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    Instance *inst = status_of(c, "fmi2GetStringStatus", value);
    return inst == NULL ? fmi2Error : unavailable(inst, "fmi2GetStringStatus", s);
}

/* ---------------------------------------------------------------------------- FMU states */

/* The state behind `state` when it is one of this instance's, else NULL (logged). */
static State *own_state(Instance *inst, const char *function, fmi2FMUstate state)
{
    State *own = (State *)state;
    if (own == NULL) REFUSE(inst, "%s: the FMU state is NULL", function);
    else if (own->owner != inst) REFUSE(inst, "%s: not an FMU state of instance %s", function, inst->name);
    else return own;
    return NULL;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *inst = instance(c, "fmi2GetFMUstate", ANY_MODE);
    State *state;
    if (inst == NULL) return fmi2Error;
    if (FMUstate == NULL) return REFUSE(inst, "fmi2GetFMUstate: FMUstate is NULL");
    if (*FMUstate == NULL) {
        state = (State *)inst->callbacks.allocateMemory(1, sizeof *state);
        if (state == NULL) return REFUSE(inst, "fmi2GetFMUstate: out of memory");
        state->owner = inst;
    } else if ((state = own_state(inst, "fmi2GetFMUstate", *FMUstate)) == NULL) {
        return fmi2Error;
    }
    state->snapshot = inst->now;
    *FMUstate = state;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Instance *inst = instance(c, "fmi2SetFMUstate", ANY_MODE);
    State *state;
    if (inst == NULL || (state = own_state(inst, "fmi2SetFMUstate", FMUstate)) == NULL) return fmi2Error;
    inst->now = state->snapshot;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *inst = instance(c, "fmi2FreeFMUstate", ANY_MODE);
    State *state;
    if (inst == NULL) return fmi2Error;
    if (FMUstate == NULL) return REFUSE(inst, "fmi2FreeFMUstate: FMUstate is NULL");
    if (*FMUstate == NULL) return fmi2OK;
    if ((state = own_state(inst, "fmi2FreeFMUstate", *FMUstate)) == NULL) return fmi2Error;
    state->owner = NULL;
    inst->callbacks.freeMemory(state);
    *FMUstate = NULL;
    return fmi2OK;
}

/* ------------------------------------------------------------------------ not supported */

static fmi2Status unsupported(fmi2Component c, const char *function)
{
    Instance *inst = instance(c, function, ANY_MODE);
    return inst == NULL ? fmi2Error : REFUSE(inst, "%s: not supported by %s", function, MODEL_NAME);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)FMUstate;
    (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* True when every order[k] is 1, the one order the models give. */
static int first_order(Instance *inst, const char *function, const fmi2Integer order[], size_t nvr)
{
    size_t k;
    if (MAX_OUTPUT_DERIVATIVE_ORDER == 0) {
        REFUSE(inst, "%s: %s declares no derivatives", function, MODEL_NAME);
        return 0;
    }
    if (nvr > 0 && order == NULL) {
        REFUSE(inst, "%s: order is NULL", function);
        return 0;
    }
    for (k = 0; k < nvr; k++) {
        if (order[k] != 1) {
            REFUSE(inst, "%s: order %d; only 1 is declared", function, (int)order[k]);
            return 0;
        }
    }
    return 1;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    const char *function = "fmi2SetRealInputDerivatives";
    Instance *inst = instance(c, function, INITIALIZATION | STEP_COMPLETE);
    size_t k;
    if (inst == NULL) return fmi2Error;
    if (!references(inst, function, vr, nvr, value, N_REALS, "Real") || !first_order(inst, function, order, nvr))
        return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (REALS[vr[k]].kind != KIND_INPUT)
            return REFUSE(inst, "%s: %s is not an input", function, REALS[vr[k]].name);
        if (!isfinite(value[k]))
            return REFUSE(inst, "%s: the rate of %s, %g, is not a finite number", function, REALS[vr[k]].name,
                          value[k]);
    }
    for (k = 0; k < nvr; k++) inst->now.values.rate[vr[k]] = value[k];
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    const char *function = "fmi2GetRealOutputDerivatives";
    Instance *inst = instance(c, function, STEP_COMPLETE | STEP_FAILED | TERMINATED);
    size_t k;
    if (inst == NULL) return fmi2Error;
    if (!references(inst, function, vr, nvr, value, N_REALS, "Real") || !first_order(inst, function, order, nvr))
        return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (REALS[vr[k]].kind != KIND_OUTPUT)
            return REFUSE(inst, "%s: %s is not an output", function, REALS[vr[k]].name);
    }
#if MAX_OUTPUT_DERIVATIVE_ORDER > 0
    for (k = 0; k < nvr; k++) value[k] = model_output_derivative(&inst->now.values, vr[k]);
#endif
    return fmi2OK;
}
