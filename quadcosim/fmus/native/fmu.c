/*
 * fmu.c: the FMI 2.0 co-simulation functions of quadcosim's native FMUs, generic over the
 * variable table of model.h (written by build.py from the FMU's interface table) and the five
 * functions of the model's physics (fmu.h).
 *
 * A call that cannot be honoured (bad value, unknown value reference, call in the wrong state)
 * returns fmi2Error, logs why under logStatusError, and changes nothing: the instance stays in
 * its state and goes on working once it gets good values. A value is refused when not finite
 * (Reals) or when it breaks its interface-table check, with that check's rule as the message.
 *
 * Input interpolation: the rate of an input with derivatives (fmi2SetRealInputDerivatives,
 * order 1) stays until another is set; a rate of 0 (the start value, and after fmi2Reset) is the
 * constant step, bit for bit. The rates are part of the FMU state.
 */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmu.h"

/* Relative tolerance when comparing a communication point with the FMU's time [-]. */
#define TIME_TOLERANCE 1e-9

#define N_MODES 4
#define ANY_MODE (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_TERMINATED)
#define SET_MODES (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE)
#define GET_MODES (MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_TERMINATED)
static const char *const MODE_NAMES[N_MODES] = {
    "Instantiated", "InitializationMode", "StepComplete", "Terminated"
};

/* An FMU state, and its serialized form: the data tagged with the GUID of this build. */
typedef struct {
    char guid[sizeof MODEL_GUID];
    ModelData data;
} State;

/* The value references of one FMI type. */
typedef struct {
    fmi2ValueReference first;
    fmi2ValueReference count;
    const char *name;
} TypeRange;
static const TypeRange REALS = {0, N_REALS, "Real"};
static const TypeRange INTEGERS = {VR_FIRST_INTEGER, N_INTEGERS, "Integer"};
static const TypeRange BOOLEANS = {VR_FIRST_BOOLEAN, N_BOOLEANS, "Boolean"};
static const TypeRange STRINGS = {VR_FIRST_STRING, N_STRINGS, "String"};

/* ------------------------------------------------------------------------------- logging */

fmi2Status report(const Instance *inst, fmi2Status status, Category category, const char *format, ...)
{
    char text[800];
    char escaped[2 * sizeof text]; /* the logger reads a printf format: '%' becomes "%%" */
    size_t i, j = 0;
    va_list args;
    if (!inst->log[category] || inst->functions.logger == NULL) return status;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    for (i = 0; text[i] != '\0'; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    inst->functions.logger(inst->functions.componentEnvironment, inst->name, status,
                           CATEGORY_NAMES[category], escaped);
    return status;
}

/* Names whose bit is set in `mask`, joined by ", " into `list` (for messages). */
#define NAME_LIST_SIZE 100
static const char *name_list(char list[NAME_LIST_SIZE], const char *const names[], int count, unsigned mask)
{
    int k;
    list[0] = '\0';
    for (k = 0; k < count; k++) {
        if (!(mask & (1u << k))) continue;
        if (list[0] != '\0') strncat(list, ", ", NAME_LIST_SIZE - strlen(list) - 1);
        strncat(list, names[k], NAME_LIST_SIZE - strlen(list) - 1);
    }
    return list;
}

/* True when the instance is in one of `modes`; otherwise logs which states allow `function`. */
static int allowed(const Instance *inst, const char *function, unsigned modes)
{
    char list[NAME_LIST_SIZE];
    int k;
    if (inst == NULL) return 0;
    if (inst->mode & modes) return 1;
    for (k = 0; k < N_MODES - 1 && (1u << k) != (unsigned)inst->mode; k++) continue;
    FAIL(inst, "%s: not allowed in state %s (only in %s)", function, MODE_NAMES[k],
         name_list(list, MODE_NAMES, N_MODES, modes));
    return 0;
}

/* ---------------------------------------------------------------------- checking values */

/* Why `value` cannot be Real variable vr, or NULL when it can. */
static const char *real_problem(fmi2ValueReference vr, double value)
{
    if (!isfinite(value)) return "must be finite";
    switch (REAL_CHECK[vr]) {
    case CHECK_POSITIVE:
        return value > 0.0 ? NULL : CHECK_RULE[vr];
    case CHECK_NON_NEGATIVE:
        return value >= 0.0 ? NULL : CHECK_RULE[vr];
    default:
        return NULL;
    }
}

/* Why `value` cannot be Integer variable vr, or NULL when it can. */
static const char *integer_problem(fmi2ValueReference vr, int value)
{
    int k = (int)(vr - VR_FIRST_INTEGER);
    return value >= INTEGER_LOW[k] && value <= INTEGER_HIGH[k] ? NULL : CHECK_RULE[vr];
}

/* The index of choice `name` of String variable vr, or -1. */
static int choice_of(fmi2ValueReference vr, const char *name)
{
    int k = (int)(vr - VR_FIRST_STRING), c;
    for (c = 0; name != NULL && c < N_CHOICES[k]; c++) {
        if (strcmp(name, STRING_CHOICES[k][c]) == 0) return c;
    }
    return -1;
}

/* Checks every value of `d` (a restored state, or the values at the end of initialization). */
static fmi2Status check_data(const Instance *inst, const char *function, const ModelData *d)
{
    fmi2ValueReference vr;
    const char *problem;
    char text[400];
    if (!isfinite(d->time)) return FAIL(inst, "%s: time = %.17g s must be finite", function, d->time);
    for (vr = 0; vr < N_REALS; vr++) {
        if (!isfinite(d->rate[vr]) || (DERIVATIVE_ORDER[vr] == 0 && d->rate[vr] != 0.0)) {
            return FAIL(inst, "%s: the rate of %s = %.17g %s must be finite", function, VARIABLE_NAMES[vr],
                        d->rate[vr], RATE_UNIT[vr]);
        }
        if ((problem = real_problem(vr, d->real[vr])) != NULL) {
            return FAIL(inst, "%s: %s = %.17g: %s", function, VARIABLE_NAMES[vr], d->real[vr], problem);
        }
    }
    for (vr = VR_FIRST_INTEGER; vr < VR_FIRST_INTEGER + N_INTEGERS; vr++) {
        if ((problem = integer_problem(vr, INTEGER(d, vr))) != NULL) {
            return FAIL(inst, "%s: %s = %d: %s", function, VARIABLE_NAMES[vr], INTEGER(d, vr), problem);
        }
    }
    for (vr = VR_FIRST_BOOLEAN; vr < VR_FIRST_BOOLEAN + N_BOOLEANS; vr++) {
        if (BOOLEAN(d, vr) != 0 && BOOLEAN(d, vr) != 1) {
            return FAIL(inst, "%s: %s = %d: must be 0 or 1", function, VARIABLE_NAMES[vr], BOOLEAN(d, vr));
        }
    }
    for (vr = VR_FIRST_STRING; vr < VR_FIRST_STRING + N_STRINGS; vr++) {
        int choice = STRING(d, vr);
        if (choice < 0 || choice >= N_CHOICES[vr - VR_FIRST_STRING]) {
            return FAIL(inst, "%s: %s: unknown choice %d", function, VARIABLE_NAMES[vr], choice);
        }
    }
    if (model_problem(d, text, sizeof text)) return FAIL(inst, "%s: %s", function, text);
    return fmi2OK;
}

/* fmi2OK when value reference vr exists and is of `type`. */
static fmi2Status check_reference(const Instance *inst, const char *function, fmi2ValueReference vr,
                                  TypeRange type)
{
    if (vr >= N_VARIABLES) {
        return FAIL(inst, "%s: unknown value reference %u (this FMU has 0..%d)", function, vr,
                    N_VARIABLES - 1);
    }
    if (vr < type.first || vr >= type.first + type.count) {
        return FAIL(inst, "%s: %s (value reference %u) is not a %s variable", function, VARIABLE_NAMES[vr],
                    vr, type.name);
    }
    return fmi2OK;
}

/* fmi2OK when variable vr exists, is of `type` and may be set in the current state. */
static fmi2Status check_settable(const Instance *inst, const char *function, fmi2ValueReference vr,
                                 TypeRange type)
{
    if (check_reference(inst, function, vr, type) != fmi2OK) return fmi2Error;
    if (VARIABLE_KIND[vr] == KIND_OUTPUT) {
        return FAIL(inst, "%s: %s is an output and cannot be set", function, VARIABLE_NAMES[vr]);
    }
    if (inst->mode == MODE_STEP_COMPLETE && VARIABLE_KIND[vr] == KIND_FIXED_PARAMETER) {
        return FAIL(inst, "%s: %s is a fixed parameter and cannot be set after initialization", function,
                    VARIABLE_NAMES[vr]);
    }
    return fmi2OK;
}

/* Common checks of a get or set call: the state, and arrays present when nvr > 0. */
static int begin(const Instance *inst, const char *function, unsigned modes, size_t nvr,
                 const void *vr, const void *value)
{
    if (!allowed(inst, function, modes)) return 0;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        FAIL(inst, "%s: NULL array for %zu values", function, nvr);
        return 0;
    }
    return 1;
}

/* After a successful set: before the first step (or always, with feedthrough) the outputs follow
   the parameters and inputs. */
static void after_set(Instance *inst)
{
    if (FEEDTHROUGH || (inst->mode & (MODE_INSTANTIATED | MODE_INITIALIZATION))) model_evaluate(&inst->data);
}

/* Start values, time 0, state Instantiated; logging stays as it was. */
static void reset_instance(Instance *inst)
{
    ModelData *d = &inst->data;
    inst->mode = MODE_INSTANTIATED;
    inst->stop_time_defined = 0;
    inst->stop_time = 0.0;
    memset(d, 0, sizeof *d);
    memcpy(d->real, REAL_START, sizeof d->real);
    memcpy(d->integer, INTEGER_START, sizeof d->integer);
    memcpy(d->boolean, BOOLEAN_START, sizeof d->boolean);
    memcpy(d->string, STRING_START, sizeof d->string);
    model_reset(d);
    model_evaluate(d);
}

/* ------------------------------------------------------------- inquiry, logging, creation */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *inst = c;
    size_t k;
    int category;
    char list[NAME_LIST_SIZE];
    if (!allowed(inst, "fmi2SetDebugLogging", ANY_MODE)) return fmi2Error;
    if (nCategories > 0 && categories == NULL) {
        return FAIL(inst, "fmi2SetDebugLogging: NULL array for %zu categories", nCategories);
    }
    for (k = 0; k < nCategories; k++) { /* check all names before changing anything */
        int known = categories[k] != NULL && strcmp(categories[k], "logAll") == 0;
        for (category = 0; !known && categories[k] != NULL && category < N_CATEGORIES; category++) {
            known = strcmp(categories[k], CATEGORY_NAMES[category]) == 0;
        }
        if (!known) {
            return FAIL(inst, "fmi2SetDebugLogging: unknown log category \"%s\" (known: %s, logAll)",
                        categories[k] ? categories[k] : "NULL",
                        name_list(list, CATEGORY_NAMES, N_CATEGORIES, ~0u));
        }
    }
    for (category = 0; category < N_CATEGORIES; category++) {
        int listed = nCategories == 0;
        for (k = 0; !listed && k < nCategories; k++) {
            listed = strcmp(categories[k], "logAll") == 0 || strcmp(categories[k], CATEGORY_NAMES[category]) == 0;
        }
        if (listed) inst->log[category] = loggingOn;
    }
    return fmi2OK;
}

static void free_instance(Instance *inst)
{
    fmi2CallbackFreeMemory free_memory = inst->functions.freeMemory;
    if (inst->name != NULL) free_memory(inst->name);
    free_memory(inst);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Instance *inst;
    const char *name = instanceName != NULL ? instanceName : "";
    int category;
    (void)fmuResourceLocation; /* the FMU has no resources */
    (void)visible;             /* nor a user interface */
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    inst = functions->allocateMemory(1, sizeof *inst);
    if (inst == NULL) return NULL;
    inst->functions = *functions;
    for (category = 0; category < N_CATEGORIES; category++) inst->log[category] = loggingOn;
    inst->name = functions->allocateMemory(strlen(name) + 1, 1);
    if (inst->name == NULL) {
        free_instance(inst);
        return NULL;
    }
    strcpy(inst->name, name);
    if (instanceName == NULL) {
        FAIL(inst, "fmi2Instantiate: instanceName is NULL");
    } else if (fmuType != fmi2CoSimulation) {
        FAIL(inst, "fmi2Instantiate: fmuType = %d: this FMU supports co-simulation only (fmi2CoSimulation = %d)",
             (int)fmuType, (int)fmi2CoSimulation);
    } else if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        FAIL(inst, "fmi2Instantiate: fmuGUID = %s does not match this FMU's %s", fmuGUID ? fmuGUID : "NULL",
             MODEL_GUID);
    } else {
        reset_instance(inst);
        return inst;
    }
    free_instance(inst);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c != NULL) free_instance(c);
}

/* ------------------------------------------------------ initialization, termination, reset */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *inst = c;
    (void)toleranceDefined; /* fixed-step or exact: no tolerance to honour */
    (void)tolerance;
    if (!allowed(inst, "fmi2SetupExperiment", MODE_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) return FAIL(inst, "fmi2SetupExperiment: startTime = %.17g s must be finite", startTime);
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) {
        return FAIL(inst, "fmi2SetupExperiment: stopTime = %.17g s must be finite and >= startTime = %.17g s",
                    stopTime, startTime);
    }
    inst->data.time = startTime;
    inst->stop_time_defined = stopTimeDefined != fmi2False;
    inst->stop_time = stopTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *inst = c;
    if (!allowed(inst, "fmi2EnterInitializationMode", MODE_INSTANTIATED)) return fmi2Error;
    inst->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *inst = c;
    if (!allowed(inst, "fmi2ExitInitializationMode", MODE_INITIALIZATION)) return fmi2Error;
    if (check_data(inst, "fmi2ExitInitializationMode", &inst->data) != fmi2OK) return fmi2Error;
    inst->mode = MODE_STEP_COMPLETE;
    EVENT(inst, "initialized at t = %.17g s", inst->data.time);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *inst = c;
    if (!allowed(inst, "fmi2Terminate", MODE_STEP_COMPLETE)) return fmi2Error;
    inst->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *inst = c;
    if (!allowed(inst, "fmi2Reset", ANY_MODE)) return fmi2Error;
    reset_instance(inst);
    EVENT(inst, "reset to the start values");
    return fmi2OK;
}

/* ------------------------------------------------------------------ getting and setting */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin(inst, "fmi2GetReal", GET_MODES, nvr, vr, value)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (check_reference(inst, "fmi2GetReal", vr[k], REALS) != fmi2OK) return fmi2Error;
        value[k] = inst->data.real[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin(inst, "fmi2GetInteger", GET_MODES, nvr, vr, value)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (check_reference(inst, "fmi2GetInteger", vr[k], INTEGERS) != fmi2OK) return fmi2Error;
        value[k] = INTEGER(&inst->data, vr[k]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin(inst, "fmi2GetBoolean", GET_MODES, nvr, vr, value)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (check_reference(inst, "fmi2GetBoolean", vr[k], BOOLEANS) != fmi2OK) return fmi2Error;
        value[k] = BOOLEAN(&inst->data, vr[k]) ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin(inst, "fmi2GetString", GET_MODES, nvr, vr, value)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (check_reference(inst, "fmi2GetString", vr[k], STRINGS) != fmi2OK) return fmi2Error;
        value[k] = STRING_CHOICES[vr[k] - VR_FIRST_STRING][STRING(&inst->data, vr[k])];
    }
    return fmi2OK;
}

/* Every set checks all its values first and changes nothing when one is rejected. */

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin(inst, "fmi2SetReal", SET_MODES, nvr, vr, value)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        const char *problem;
        if (check_settable(inst, "fmi2SetReal", vr[k], REALS) != fmi2OK) return fmi2Error;
        if ((problem = real_problem(vr[k], value[k])) != NULL) {
            return FAIL(inst, "fmi2SetReal: %s = %.17g: %s", VARIABLE_NAMES[vr[k]], value[k], problem);
        }
    }
    for (k = 0; k < nvr; k++) inst->data.real[vr[k]] = value[k];
    after_set(inst);
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin(inst, "fmi2SetInteger", SET_MODES, nvr, vr, value)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        const char *problem;
        if (check_settable(inst, "fmi2SetInteger", vr[k], INTEGERS) != fmi2OK) return fmi2Error;
        if ((problem = integer_problem(vr[k], value[k])) != NULL) {
            return FAIL(inst, "fmi2SetInteger: %s = %d: %s", VARIABLE_NAMES[vr[k]], value[k], problem);
        }
    }
    for (k = 0; k < nvr; k++) INTEGER(&inst->data, vr[k]) = value[k];
    after_set(inst);
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin(inst, "fmi2SetBoolean", SET_MODES, nvr, vr, value)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (check_settable(inst, "fmi2SetBoolean", vr[k], BOOLEANS) != fmi2OK) return fmi2Error;
    }
    for (k = 0; k < nvr; k++) BOOLEAN(&inst->data, vr[k]) = value[k] != fmi2False;
    after_set(inst);
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin(inst, "fmi2SetString", SET_MODES, nvr, vr, value)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (check_settable(inst, "fmi2SetString", vr[k], STRINGS) != fmi2OK) return fmi2Error;
        if (choice_of(vr[k], value[k]) < 0) {
            return FAIL(inst, "fmi2SetString: %s = \"%s\": %s", VARIABLE_NAMES[vr[k]],
                        value[k] ? value[k] : "NULL", CHECK_RULE[vr[k]]);
        }
    }
    for (k = 0; k < nvr; k++) STRING(&inst->data, vr[k]) = choice_of(vr[k], value[k]);
    after_set(inst);
    return fmi2OK;
}

/* ------------------------------------------------------------------ input and output derivatives */

/* Common checks of a derivative call: the state, the arrays, and each (vr, order) one that is
   offered for variables of `kind` (KIND_INPUT: set; KIND_OUTPUT: get) by DERIVATIVE_ORDER. */
static int begin_derivatives(const Instance *inst, const char *function, size_t nvr, const fmi2ValueReference vr[],
                             const fmi2Integer order[], const void *value, Kind kind)
{
    size_t k;
    if (!begin(inst, function, kind == KIND_INPUT ? SET_MODES : GET_MODES, nvr, vr, value)) return 0;
    if (nvr > 0 && order == NULL) {
        FAIL(inst, "%s: NULL order array", function);
        return 0;
    }
    for (k = 0; k < nvr; k++) {
        if (check_reference(inst, function, vr[k], REALS) != fmi2OK) return 0;
        if (VARIABLE_KIND[vr[k]] != kind || DERIVATIVE_ORDER[vr[k]] == 0) {
            FAIL(inst, "%s: %s has no derivatives here (only the %s %s)", function, VARIABLE_NAMES[vr[k]],
                 kind == KIND_INPUT ? "inputs" : "outputs", kind == KIND_INPUT ? INTERPOLATED : DIFFERENTIATED);
            return 0;
        }
        if (order[k] < 1 || order[k] > DERIVATIVE_ORDER[vr[k]]) {
            FAIL(inst, "%s: order %d of %s: must be 1..%d", function, (int)order[k], VARIABLE_NAMES[vr[k]],
                 DERIVATIVE_ORDER[vr[k]]);
            return 0;
        }
    }
    return 1;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin_derivatives(inst, "fmi2SetRealInputDerivatives", nvr, vr, order, value, KIND_INPUT)) {
        return fmi2Error;
    }
    for (k = 0; k < nvr; k++) {
        if (!isfinite(value[k])) {
            return FAIL(inst, "fmi2SetRealInputDerivatives: the rate of %s = %.17g %s must be finite",
                        VARIABLE_NAMES[vr[k]], value[k], RATE_UNIT[vr[k]]);
        }
    }
    for (k = 0; k < nvr; k++) inst->data.rate[vr[k]] = value[k];
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    Instance *inst = c;
    double der[N_REALS];
    size_t k;
    if (!begin_derivatives(inst, "fmi2GetRealOutputDerivatives", nvr, vr, order, value, KIND_OUTPUT)) {
        return fmi2Error;
    }
    if (nvr == 0) return fmi2OK;
    model_output_derivatives(&inst->data, der);
    for (k = 0; k < nvr; k++) value[k] = der[vr[k]];
    return fmi2OK;
}

/* ---------------------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *inst = c;
    State *state;
    if (!allowed(inst, "fmi2GetFMUstate", ANY_MODE)) return fmi2Error;
    if (FMUstate == NULL) return FAIL(inst, "fmi2GetFMUstate: FMUstate is NULL");
    state = *FMUstate != NULL ? *FMUstate : inst->functions.allocateMemory(1, sizeof *state);
    if (state == NULL) return FAIL(inst, "fmi2GetFMUstate: out of memory");
    memcpy(state->guid, MODEL_GUID, sizeof state->guid);
    state->data = inst->data;
    *FMUstate = state;
    return fmi2OK;
}

/* fmi2OK when `state` carries this build's GUID. */
static fmi2Status check_tag(const Instance *inst, const char *function, const State *state)
{
    if (memcmp(state->guid, MODEL_GUID, sizeof state->guid) != 0) {
        return FAIL(inst, "%s: not a state of this FMU (GUID %s)", function, MODEL_GUID);
    }
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Instance *inst = c;
    const State *state = FMUstate;
    if (!allowed(inst, "fmi2SetFMUstate", ANY_MODE)) return fmi2Error;
    if (state == NULL) return FAIL(inst, "fmi2SetFMUstate: FMUstate is NULL");
    if (check_tag(inst, "fmi2SetFMUstate", state) != fmi2OK) return fmi2Error;
    inst->data = state->data;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *inst = c;
    if (!allowed(inst, "fmi2FreeFMUstate", ANY_MODE)) return fmi2Error;
    if (FMUstate != NULL && *FMUstate != NULL) {
        inst->functions.freeMemory(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *inst = c;
    (void)FMUstate; /* every state has the same size */
    if (!allowed(inst, "fmi2SerializedFMUstateSize", ANY_MODE)) return fmi2Error;
    if (size == NULL) return FAIL(inst, "fmi2SerializedFMUstateSize: size is NULL");
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    Instance *inst = c;
    if (!allowed(inst, "fmi2SerializeFMUstate", ANY_MODE)) return fmi2Error;
    if (FMUstate == NULL || serializedState == NULL) {
        return FAIL(inst, "fmi2SerializeFMUstate: FMUstate or serializedState is NULL");
    }
    if (size != sizeof(State)) {
        return FAIL(inst, "fmi2SerializeFMUstate: size = %zu bytes, expected %zu", size, sizeof(State));
    }
    if (check_tag(inst, "fmi2SerializeFMUstate", FMUstate) != fmi2OK) return fmi2Error;
    memcpy(serializedState, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    Instance *inst = c;
    State copy, *state;
    if (!allowed(inst, "fmi2DeSerializeFMUstate", ANY_MODE)) return fmi2Error;
    if (serializedState == NULL || FMUstate == NULL) {
        return FAIL(inst, "fmi2DeSerializeFMUstate: serializedState or FMUstate is NULL");
    }
    if (size != sizeof(State)) {
        return FAIL(inst, "fmi2DeSerializeFMUstate: size = %zu bytes, expected %zu", size, sizeof(State));
    }
    memcpy(&copy, serializedState, sizeof copy);
    if (check_tag(inst, "fmi2DeSerializeFMUstate", &copy) != fmi2OK
        || check_data(inst, "fmi2DeSerializeFMUstate", &copy.data) != fmi2OK) {
        return fmi2Error;
    }
    state = *FMUstate != NULL ? *FMUstate : inst->functions.allocateMemory(1, sizeof *state);
    if (state == NULL) return FAIL(inst, "fmi2DeSerializeFMUstate: out of memory");
    *state = copy;
    *FMUstate = state;
    return fmi2OK;
}

/* --------------------------------------------------------------- capabilities not offered */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    Instance *inst = c;
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    if (!allowed(inst, "fmi2GetDirectionalDerivative", ANY_MODE)) return fmi2Error;
    return FAIL(inst, "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative = false)");
}


fmi2Status fmi2CancelStep(fmi2Component c)
{
    Instance *inst = c;
    if (!allowed(inst, "fmi2CancelStep", ANY_MODE)) return fmi2Error;
    return FAIL(inst, "fmi2CancelStep: steps are never asynchronous (canRunAsynchronuously = false)");
}

/* ------------------------------------------------------------------------------ stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *inst = c;
    double t = currentCommunicationPoint, h = communicationStepSize, time;
    (void)noSetFMUStatePriorToCurrentPoint; /* states are copies: nothing to release */
    if (!allowed(inst, "fmi2DoStep", MODE_STEP_COMPLETE)) return fmi2Error;
    time = inst->data.time;
    if (!(isfinite(h) && h > 0.0)) {
        return FAIL(inst, "fmi2DoStep: communicationStepSize = %.17g s must be > 0", h);
    }
    if (!(isfinite(t) && fabs(t - time) <= TIME_TOLERANCE * fmax(1.0, fabs(time)))) {
        return FAIL(inst, "fmi2DoStep: currentCommunicationPoint = %.17g s does not match the FMU's time %.17g s",
                    t, time);
    }
    if (inst->stop_time_defined
        && t + h > inst->stop_time + TIME_TOLERANCE * fmax(1.0, fabs(inst->stop_time))) {
        return FAIL(inst, "fmi2DoStep: the step to t = %.17g s ends after stopTime = %.17g s", t + h,
                    inst->stop_time);
    }
    model_step(inst, h);
    if (FEEDTHROUGH) model_evaluate(&inst->data);
    inst->data.time = t + h;
    return fmi2OK;
}

/* Status inquiry: steps never pend and the slave never asks to terminate, so only the time of
   the last step (fmi2GetRealStatus) and "not terminated" (fmi2GetBooleanStatus) are known. */

/* Logs that status `kind` is not available from `function`; returns fmi2Discard. */
static fmi2Status unavailable(const Instance *inst, const char *function, fmi2StatusKind kind)
{
    if (!allowed(inst, function, ANY_MODE)) return fmi2Error;
    return report(inst, fmi2Discard, LOG_STATUS_DISCARD, "%s: status kind %d is not available (known: "
                  "fmi2LastSuccessfulTime from fmi2GetRealStatus, fmi2Terminated from fmi2GetBooleanStatus)",
                  function, (int)kind);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)value;
    return unavailable(c, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *inst = c;
    if (inst == NULL || s != fmi2LastSuccessfulTime || value == NULL) return unavailable(inst, "fmi2GetRealStatus", s);
    *value = inst->data.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)value;
    return unavailable(c, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (c == NULL || s != fmi2Terminated || value == NULL) return unavailable(c, "fmi2GetBooleanStatus", s);
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)value;
    return unavailable(c, "fmi2GetStringStatus", s);
}
