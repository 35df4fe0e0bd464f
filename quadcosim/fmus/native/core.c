/*
 * core.c: the version-neutral core of quadcosim's native co-simulation FMUs, generic over the
 * variable table of model.h (written by build.py from the FMU's interface table) and the five
 * functions of the model's physics (fmu.h). The FMI 2.0 and FMI 3.0 APIs (fmi2.c, fmi3.c) are thin
 * front ends over it.
 *
 * A call that cannot be honoured (bad value, unknown value reference, call in the wrong state)
 * returns an error, logs why under logStatusError, and changes nothing: the instance stays in
 * its state and goes on working once it gets good values. A value is refused when not finite
 * (Reals) or when it breaks its interface-table check, with that check's rule as the message.
 *
 * Input interpolation (FMI 2.0): the rate of an input with derivatives (order 1) stays until
 * another is set; a rate of 0 (the start value, and after a reset) is the constant step, bit for
 * bit. The rates are part of the FMU state.
 */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmu.h"

/* Relative tolerance when comparing a communication point with the FMU's time [-]. */
#define TIME_TOLERANCE 1e-9

#define SET_MODES (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE)
#define GET_MODES (MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_TERMINATED)

/* An FMU state, and its serialized form: the data tagged with the GUID of this build. */
typedef struct {
    char guid[sizeof MODEL_GUID];
    ModelData data;
} State;

const TypeRange REALS = {0, N_REALS, "Real"};
const TypeRange INTEGERS = {VR_FIRST_INTEGER, N_INTEGERS, "Integer"};
const TypeRange BOOLEANS = {VR_FIRST_BOOLEAN, N_BOOLEANS, "Boolean"};
const TypeRange STRINGS = {VR_FIRST_STRING, N_STRINGS, "String"};

/* ------------------------------------------------------------------------------- logging */

Status report(const Instance *inst, Status status, Category category, const char *format, ...)
{
    char text[800];
    va_list args;
    if (!inst->log[category]) return status;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    host_log(inst, status, CATEGORY_NAMES[category], text);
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

int core_allowed(const Instance *inst, const char *function, unsigned modes)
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
static const char *real_problem(unsigned vr, double value)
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
static const char *integer_problem(unsigned vr, int value)
{
    int k = (int)(vr - VR_FIRST_INTEGER);
    return value >= INTEGER_LOW[k] && value <= INTEGER_HIGH[k] ? NULL : CHECK_RULE[vr];
}

/* The index of choice `name` of String variable vr, or -1. */
static int choice_of(unsigned vr, const char *name)
{
    int k = (int)(vr - VR_FIRST_STRING), c;
    for (c = 0; name != NULL && c < N_CHOICES[k]; c++) {
        if (strcmp(name, STRING_CHOICES[k][c]) == 0) return c;
    }
    return -1;
}

/* Checks every value of `d` (a restored state, or the values at the end of initialization). */
static Status check_data(const Instance *inst, const char *function, const ModelData *d)
{
    unsigned vr;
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
    return STATUS_OK;
}

/* STATUS_OK when value reference vr exists and is of `type`. */
static Status check_reference(const Instance *inst, const char *function, unsigned vr,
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
    return STATUS_OK;
}

/* STATUS_OK when variable vr exists, is of `type` and may be set in the current state. */
static Status check_settable(const Instance *inst, const char *function, unsigned vr,
                                 TypeRange type)
{
    if (check_reference(inst, function, vr, type) != STATUS_OK) return STATUS_ERROR;
    if (VARIABLE_KIND[vr] == KIND_OUTPUT) {
        return FAIL(inst, "%s: %s is an output and cannot be set", function, VARIABLE_NAMES[vr]);
    }
    if (inst->mode == MODE_STEP_COMPLETE && VARIABLE_KIND[vr] == KIND_FIXED_PARAMETER) {
        return FAIL(inst, "%s: %s is a fixed parameter and cannot be set after initialization", function,
                    VARIABLE_NAMES[vr]);
    }
    return STATUS_OK;
}

/* Common checks of a get or set call: the state, and arrays present when nvr > 0. */
static int begin(const Instance *inst, const char *function, unsigned modes, size_t nvr,
                 const void *vr, const void *value)
{
    if (!core_allowed(inst, function, modes)) return 0;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        FAIL(inst, "%s: NULL array for %zu values", function, nvr);
        return 0;
    }
    return 1;
}

/* After a successful set: before the first step (or always, with feedthrough) the outputs follow
   the parameters and inputs. */
void core_after_set(Instance *inst)
{
    if (FEEDTHROUGH || (inst->mode & (MODE_INSTANTIATED | MODE_INITIALIZATION))) model_evaluate(&inst->data);
}

void core_reset(Instance *inst)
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

int core_check_token(Instance *inst, const char *function, const char *argument, const char *token)
{
    if (token != NULL && strcmp(token, MODEL_GUID) == 0) return 1;
    FAIL(inst, "%s: %s = %s does not match this FMU's %s", function, argument, token ? token : "NULL", MODEL_GUID);
    return 0;
}

/* ------------------------------------------------------------- logging, initialization */

Status core_set_debug_logging(Instance *inst, const char *function, int on, size_t n,
                              const char *const categories[])
{
    size_t k;
    int category;
    char list[NAME_LIST_SIZE];
    if (!core_allowed(inst, function, ANY_MODE)) return STATUS_ERROR;
    if (n > 0 && categories == NULL) return FAIL(inst, "%s: NULL array for %zu categories", function, n);
    for (k = 0; k < n; k++) { /* check all names before changing anything */
        int known = categories[k] != NULL && strcmp(categories[k], "logAll") == 0;
        for (category = 0; !known && categories[k] != NULL && category < N_CATEGORIES; category++) {
            known = strcmp(categories[k], CATEGORY_NAMES[category]) == 0;
        }
        if (!known) {
            return FAIL(inst, "%s: unknown log category \"%s\" (known: %s, logAll)", function,
                        categories[k] ? categories[k] : "NULL",
                        name_list(list, CATEGORY_NAMES, N_CATEGORIES, ~0u));
        }
    }
    for (category = 0; category < N_CATEGORIES; category++) {
        int listed = n == 0;
        for (k = 0; !listed && k < n; k++) {
            listed = strcmp(categories[k], "logAll") == 0 || strcmp(categories[k], CATEGORY_NAMES[category]) == 0;
        }
        if (listed) inst->log[category] = on;
    }
    return STATUS_OK;
}

Status core_setup(Instance *inst, const char *function, double start_time, int stop_time_defined,
                  double stop_time)
{
    if (!core_allowed(inst, function, MODE_INSTANTIATED)) return STATUS_ERROR;
    if (!isfinite(start_time)) return FAIL(inst, "%s: startTime = %.17g s must be finite", function, start_time);
    if (stop_time_defined && !(isfinite(stop_time) && stop_time >= start_time)) {
        return FAIL(inst, "%s: stopTime = %.17g s must be finite and >= startTime = %.17g s", function,
                    stop_time, start_time);
    }
    inst->data.time = start_time;
    inst->stop_time_defined = stop_time_defined != 0;
    inst->stop_time = stop_time;
    return STATUS_OK;
}

Status core_enter_initialization(Instance *inst, const char *function)
{
    if (!core_allowed(inst, function, MODE_INSTANTIATED)) return STATUS_ERROR;
    inst->mode = MODE_INITIALIZATION;
    return STATUS_OK;
}

Status core_exit_initialization(Instance *inst, const char *function)
{
    if (!core_allowed(inst, function, MODE_INITIALIZATION)) return STATUS_ERROR;
    if (check_data(inst, function, &inst->data) != STATUS_OK) return STATUS_ERROR;
    inst->mode = MODE_STEP_COMPLETE;
    EVENT(inst, "initialized at t = %.17g s", inst->data.time);
    return STATUS_OK;
}

Status core_terminate(Instance *inst, const char *function)
{
    if (!core_allowed(inst, function, MODE_STEP_COMPLETE)) return STATUS_ERROR;
    inst->mode = MODE_TERMINATED;
    return STATUS_OK;
}

Status core_reset_call(Instance *inst, const char *function)
{
    if (!core_allowed(inst, function, ANY_MODE)) return STATUS_ERROR;
    core_reset(inst);
    EVENT(inst, "reset to the start values");
    return STATUS_OK;
}

/* ------------------------------------------------------------------ getting and setting */

int core_check_get(const Instance *inst, const char *function, const unsigned vr[], size_t nvr,
                   const void *value, TypeRange type)
{
    size_t k;
    if (!begin(inst, function, GET_MODES, nvr, vr, value)) return 0;
    for (k = 0; k < nvr; k++) {
        if (check_reference(inst, function, vr[k], type) != STATUS_OK) return 0;
    }
    return 1;
}

int core_check_set(const Instance *inst, const char *function, const unsigned vr[], size_t nvr,
                   const void *value, TypeRange type)
{
    size_t k;
    if (!begin(inst, function, SET_MODES, nvr, vr, value)) return 0;
    for (k = 0; k < nvr; k++) {
        if (check_settable(inst, function, vr[k], type) != STATUS_OK) return 0;
    }
    return 1;
}

const char *core_string(const Instance *inst, unsigned vr)
{
    return STRING_CHOICES[vr - VR_FIRST_STRING][STRING(&inst->data, vr)];
}

Status core_set_real(Instance *inst, const char *function, const unsigned vr[], size_t nvr, const double value[])
{
    size_t k;
    if (!begin(inst, function, SET_MODES, nvr, vr, value)) return STATUS_ERROR;
    for (k = 0; k < nvr; k++) {
        const char *problem;
        if (check_settable(inst, function, vr[k], REALS) != STATUS_OK) return STATUS_ERROR;
        if ((problem = real_problem(vr[k], value[k])) != NULL) {
            return FAIL(inst, "%s: %s = %.17g: %s", function, VARIABLE_NAMES[vr[k]], value[k], problem);
        }
    }
    for (k = 0; k < nvr; k++) inst->data.real[vr[k]] = value[k];
    core_after_set(inst);
    return STATUS_OK;
}

Status core_set_integer(Instance *inst, const char *function, const unsigned vr[], size_t nvr, const int value[])
{
    size_t k;
    if (!begin(inst, function, SET_MODES, nvr, vr, value)) return STATUS_ERROR;
    for (k = 0; k < nvr; k++) {
        const char *problem;
        if (check_settable(inst, function, vr[k], INTEGERS) != STATUS_OK) return STATUS_ERROR;
        if ((problem = integer_problem(vr[k], value[k])) != NULL) {
            return FAIL(inst, "%s: %s = %d: %s", function, VARIABLE_NAMES[vr[k]], value[k], problem);
        }
    }
    for (k = 0; k < nvr; k++) INTEGER(&inst->data, vr[k]) = value[k];
    core_after_set(inst);
    return STATUS_OK;
}

Status core_set_string(Instance *inst, const char *function, const unsigned vr[], size_t nvr,
                       const char *const value[])
{
    size_t k;
    if (!begin(inst, function, SET_MODES, nvr, vr, value)) return STATUS_ERROR;
    for (k = 0; k < nvr; k++) {
        if (check_settable(inst, function, vr[k], STRINGS) != STATUS_OK) return STATUS_ERROR;
        if (choice_of(vr[k], value[k]) < 0) {
            return FAIL(inst, "%s: %s = \"%s\": %s", function, VARIABLE_NAMES[vr[k]],
                        value[k] ? value[k] : "NULL", CHECK_RULE[vr[k]]);
        }
    }
    for (k = 0; k < nvr; k++) STRING(&inst->data, vr[k]) = choice_of(vr[k], value[k]);
    core_after_set(inst);
    return STATUS_OK;
}

/* ------------------------------------------------------------------ input and output derivatives */

/* Common checks of a derivative call: the state, the arrays, and each (vr, order) one that is
   offered for variables of `kind` (KIND_INPUT: set; KIND_OUTPUT: get) by DERIVATIVE_ORDER. */
static int begin_derivatives(const Instance *inst, const char *function, size_t nvr, const unsigned vr[],
                             const int order[], const void *value, Kind kind)
{
    size_t k;
    if (!begin(inst, function, kind == KIND_INPUT ? SET_MODES : GET_MODES, nvr, vr, value)) return 0;
    if (nvr > 0 && order == NULL) {
        FAIL(inst, "%s: NULL order array", function);
        return 0;
    }
    for (k = 0; k < nvr; k++) {
        if (check_reference(inst, function, vr[k], REALS) != STATUS_OK) return 0;
        if (VARIABLE_KIND[vr[k]] != kind || DERIVATIVE_ORDER[vr[k]] == 0) {
            FAIL(inst, "%s: %s has no derivatives here (only the %s %s)", function, VARIABLE_NAMES[vr[k]],
                 kind == KIND_INPUT ? "inputs" : "outputs", kind == KIND_INPUT ? INTERPOLATED : DIFFERENTIATED);
            return 0;
        }
        if (order[k] < 1 || order[k] > DERIVATIVE_ORDER[vr[k]]) {
            FAIL(inst, "%s: order %d of %s: must be 1..%d", function, order[k], VARIABLE_NAMES[vr[k]],
                 DERIVATIVE_ORDER[vr[k]]);
            return 0;
        }
    }
    return 1;
}

Status core_set_input_derivatives(Instance *inst, const char *function, const unsigned vr[], size_t nvr,
                                  const int order[], const double value[])
{
    size_t k;
    if (!begin_derivatives(inst, function, nvr, vr, order, value, KIND_INPUT)) return STATUS_ERROR;
    for (k = 0; k < nvr; k++) {
        if (!isfinite(value[k])) {
            return FAIL(inst, "%s: the rate of %s = %.17g %s must be finite", function, VARIABLE_NAMES[vr[k]],
                        value[k], RATE_UNIT[vr[k]]);
        }
    }
    for (k = 0; k < nvr; k++) inst->data.rate[vr[k]] = value[k];
    return STATUS_OK;
}

Status core_get_output_derivatives(const Instance *inst, const char *function, const unsigned vr[], size_t nvr,
                                   const int order[], double value[])
{
    double der[N_REALS];
    size_t k;
    if (!begin_derivatives(inst, function, nvr, vr, order, value, KIND_OUTPUT)) return STATUS_ERROR;
    if (nvr == 0) return STATUS_OK;
    model_output_derivatives(&inst->data, der);
    for (k = 0; k < nvr; k++) value[k] = der[vr[k]];
    return STATUS_OK;
}

/* ---------------------------------------------------------------------------- FMU state */

Status core_get_state(Instance *inst, const char *function, void **state)
{
    State *copy;
    if (!core_allowed(inst, function, ANY_MODE)) return STATUS_ERROR;
    if (state == NULL) return FAIL(inst, "%s: FMUstate is NULL", function);
    copy = *state != NULL ? *state : host_allocate(inst, sizeof *copy);
    if (copy == NULL) return FAIL(inst, "%s: out of memory", function);
    memcpy(copy->guid, MODEL_GUID, sizeof copy->guid);
    copy->data = inst->data;
    *state = copy;
    return STATUS_OK;
}

/* STATUS_OK when `state` carries this build's GUID. */
static Status check_tag(const Instance *inst, const char *function, const State *state)
{
    if (memcmp(state->guid, MODEL_GUID, sizeof state->guid) != 0) {
        return FAIL(inst, "%s: not a state of this FMU (GUID %s)", function, MODEL_GUID);
    }
    return STATUS_OK;
}

Status core_set_state(Instance *inst, const char *function, const void *state)
{
    if (!core_allowed(inst, function, ANY_MODE)) return STATUS_ERROR;
    if (state == NULL) return FAIL(inst, "%s: FMUstate is NULL", function);
    if (check_tag(inst, function, state) != STATUS_OK) return STATUS_ERROR;
    inst->data = ((const State *)state)->data;
    return STATUS_OK;
}

Status core_free_state(Instance *inst, const char *function, void **state)
{
    if (!core_allowed(inst, function, ANY_MODE)) return STATUS_ERROR;
    if (state != NULL && *state != NULL) {
        host_free(inst, *state);
        *state = NULL;
    }
    return STATUS_OK;
}

Status core_state_size(const Instance *inst, const char *function, size_t *size)
{
    if (!core_allowed(inst, function, ANY_MODE)) return STATUS_ERROR;
    if (size == NULL) return FAIL(inst, "%s: size is NULL", function);
    *size = sizeof(State);
    return STATUS_OK;
}

Status core_serialize(const Instance *inst, const char *function, const void *state, void *bytes, size_t size)
{
    if (!core_allowed(inst, function, ANY_MODE)) return STATUS_ERROR;
    if (state == NULL || bytes == NULL) return FAIL(inst, "%s: FMUstate or serializedState is NULL", function);
    if (size != sizeof(State)) {
        return FAIL(inst, "%s: size = %zu bytes, expected %zu", function, size, sizeof(State));
    }
    if (check_tag(inst, function, state) != STATUS_OK) return STATUS_ERROR;
    memcpy(bytes, state, sizeof(State));
    return STATUS_OK;
}

Status core_deserialize(Instance *inst, const char *function, const void *bytes, size_t size, void **state)
{
    State copy, *target;
    if (!core_allowed(inst, function, ANY_MODE)) return STATUS_ERROR;
    if (bytes == NULL || state == NULL) return FAIL(inst, "%s: serializedState or FMUstate is NULL", function);
    if (size != sizeof(State)) {
        return FAIL(inst, "%s: size = %zu bytes, expected %zu", function, size, sizeof(State));
    }
    memcpy(&copy, bytes, sizeof copy);
    if (check_tag(inst, function, &copy) != STATUS_OK || check_data(inst, function, &copy.data) != STATUS_OK) {
        return STATUS_ERROR;
    }
    target = *state != NULL ? *state : host_allocate(inst, sizeof *target);
    if (target == NULL) return FAIL(inst, "%s: out of memory", function);
    *target = copy;
    *state = target;
    return STATUS_OK;
}

/* ------------------------------------------------------------------------------ stepping */

Status core_do_step(Instance *inst, const char *function, double t, double h)
{
    double time;
    if (!core_allowed(inst, function, MODE_STEP_COMPLETE)) return STATUS_ERROR;
    time = inst->data.time;
    if (!(isfinite(h) && h > 0.0)) {
        return FAIL(inst, "%s: communicationStepSize = %.17g s must be > 0", function, h);
    }
    if (!(isfinite(t) && fabs(t - time) <= TIME_TOLERANCE * fmax(1.0, fabs(time)))) {
        return FAIL(inst, "%s: currentCommunicationPoint = %.17g s does not match the FMU's time %.17g s",
                    function, t, time);
    }
    if (inst->stop_time_defined
        && t + h > inst->stop_time + TIME_TOLERANCE * fmax(1.0, fabs(inst->stop_time))) {
        return FAIL(inst, "%s: the step to t = %.17g s ends after stopTime = %.17g s", function, t + h,
                    inst->stop_time);
    }
    model_step(inst, h);
    if (FEEDTHROUGH) model_evaluate(&inst->data);
    inst->data.time = t + h;
    return STATUS_OK;
}
