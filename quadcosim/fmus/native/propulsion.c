/*
 * PropulsionNative: the four switched DC motors of quadcosim as a native FMI 2.0 co-simulation
 * FMU, the twin of the pythonfmu Propulsion FMU (docs/fmu-variables.md, section Propulsion).
 *
 * Each motor is w' = -a w + K V: rotor speed w [rad/s], voltage V [V], gain K [rad/(s2.V)],
 * pole a [1/s]. At the start of every step from t to t+h each rotor picks its model (K, a) by
 * the switching rule ("phase", "speed" or "interpolated"), then advances exactly, V being
 * constant over the step:  V <- min(max(V, 0), V_max),  w_ss = K V / a,
 * w <- max(w_ss + (w - w_ss) exp(-a h), 0). These are the operations of
 * quadcosim/components/propulsion.py in the same order, so both give the same doubles.
 *
 * Input interpolation: given the rate dV of an input (fmi2SetRealInputDerivatives, order 1) the
 * voltage is the ramp V + dV (t - t_i) instead, clamped, and the step is exact under it (split
 * where the ramp crosses 0 or V_max: motor_ramp_step of quadcosim/components/propulsion.py); the input moves
 * along its ramp to V + dV h, and keeps its rate until another is set. A rate of 0 (the start
 * value, and after fmi2Reset) is the constant step, bit for bit.
 * Output derivatives: fmi2GetRealOutputDerivatives (order 1) gives w' = -a w + K clamp(V) at the
 * current time, from the current inputs and the model the next step starts with.
 *
 * propulsion_model.h is written by build.py from the variable table that also gives
 * modelDescription.xml: value references (VR_*), kinds, names, start values, enums, GUID.
 *
 * A call that cannot be honoured (bad value, unknown value reference, call in the wrong state)
 * returns fmi2Error, logs why under logStatusError, and changes nothing: the instance stays in
 * its state and goes on working once it gets good values.
 */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "propulsion_model.h"

/* Relative tolerance when comparing a communication point with the FMU's time [-]. */
#define TIME_TOLERANCE 1e-9

#define STRINGIFY(x) #x
#define TEXT(x) STRINGIFY(x)

/* States of the FMI 2.0 co-simulation state machine, as bits so that a call can allow several. */
typedef enum {
    MODE_INSTANTIATED = 1,
    MODE_INITIALIZATION = 2,
    MODE_STEP_COMPLETE = 4,
    MODE_TERMINATED = 8
} Mode;
#define N_MODES 4
#define ANY_MODE (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_TERMINATED)
#define SET_MODES (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE)
#define GET_MODES (MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_TERMINATED)
static const char *const MODE_NAMES[N_MODES] = {
    "Instantiated", "InitializationMode", "StepComplete", "Terminated"
};

/* Everything an FMU state holds: the clock and every variable. */
typedef struct {
    double time;              /* current communication point [s] */
    double real[N_REALS];     /* Real variables by value reference */
    int integer[N_INTEGERS];  /* Integer variables by value reference - VR_FIRST_INTEGER */
    int rule;                 /* the String parameter `switching`, a Rule */
    double rate[N_ROTORS];    /* dV/dt of V1..V4 [V/s], from fmi2SetRealInputDerivatives */
} ModelData;

#define INTEGER(data, vr) ((data)->integer[(vr) - VR_FIRST_INTEGER])

/* An FMU state, and its serialized form: the data tagged with the GUID of this build. */
typedef struct {
    char guid[sizeof MODEL_GUID];
    ModelData data;
} State;

typedef struct {
    fmi2CallbackFunctions functions;
    char *name;
    Mode mode;
    fmi2Boolean log[N_CATEGORIES];  /* which categories reach the logger */
    int stop_time_defined;
    double stop_time;  /* [s] */
    ModelData data;
} Instance;

/* The value references of one FMI type. */
typedef struct {
    fmi2ValueReference first;
    fmi2ValueReference count;
    const char *name;
} TypeRange;
static const TypeRange REALS = {0, N_REALS, "Real"};
static const TypeRange INTEGERS = {VR_FIRST_INTEGER, N_INTEGERS, "Integer"};
static const TypeRange STRINGS = {VR_SWITCHING, 1, "String"};
static const TypeRange BOOLEANS = {0, 0, "Boolean"};

/* ------------------------------------------------------------------------------- logging */

/* Sends a message to the logger when its category is on; returns `status`. */
static fmi2Status report(const Instance *inst, fmi2Status status, Category category,
                         const char *format, ...)
{
    char text[800];
    char escaped[2 * sizeof text];  /* the logger reads a printf format: '%' becomes "%%" */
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

#define FAIL(inst, ...) report(inst, fmi2Error, LOG_STATUS_ERROR, __VA_ARGS__)
#define EVENT(inst, ...) (void)report(inst, fmi2OK, LOG_EVENTS, __VA_ARGS__)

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

/* ------------------------------------------------------------------------- the physics */

static int in_group(fmi2ValueReference vr, fmi2ValueReference first, int count)
{
    return vr >= first && vr < first + (fmi2ValueReference)count;
}

/* Model of rotor i (0-based) in movement phase `phase` (1..N_PHASES), 1-based. */
static int phase_model(const ModelData *d, int phase, int i)
{
    return INTEGER(d, VR_PHASE_MODEL + (phase - 1) * N_ROTORS + i);
}

/* 1-based model whose operating speed is nearest w [rad/s]; the first one on a tie. */
static int nearest_model(const ModelData *d, double w)
{
    const double *speed = &d->real[VR_SPEED];
    int best = 0, m;
    for (m = 1; m < N_MODELS; m++) {
        if (fabs(speed[m] - w) < fabs(speed[best] - w)) best = m;
    }
    return best + 1;
}

/* The "speed" rule: keep `current` while w [rad/s] stays within its band, else the nearest. */
static int speed_rule(const ModelData *d, double w, int current)
{
    const double *speed = &d->real[VR_SPEED];
    double hysteresis = d->real[VR_HYSTERESIS];
    int j = current - 1;
    double low = j == 0 ? -INFINITY : 0.5 * (speed[j - 1] + speed[j]) - hysteresis;
    double high = j == N_MODELS - 1 ? INFINITY : 0.5 * (speed[j] + speed[j + 1]) + hysteresis;
    return (low <= w && w <= high) ? current : nearest_model(d, w);
}

/* The "interpolated" rule: K and a linear in w [rad/s] between the speeds, held outside. */
static void interpolate(const ModelData *d, double w, double *K, double *a)
{
    const double *speed = &d->real[VR_SPEED], *gain = &d->real[VR_K], *pole = &d->real[VR_A];
    int j = 1;
    double s;
    if (w <= speed[0]) {
        *K = gain[0];
        *a = pole[0];
    } else if (w >= speed[N_MODELS - 1]) {
        *K = gain[N_MODELS - 1];
        *a = pole[N_MODELS - 1];
    } else {
        while (speed[j] < w) j++;
        s = (w - speed[j - 1]) / (speed[j] - speed[j - 1]);
        *K = gain[j - 1] + s * (gain[j] - gain[j - 1]);
        *a = pole[j - 1] + s * (pole[j] - pole[j - 1]);
    }
}

/* Model (1-based), K [rad/(s2.V)] and a [1/s] of rotor i for the next step. */
static int select_model(const ModelData *d, int i, double *K, double *a)
{
    double w = d->real[VR_W + i];
    int model;
    switch (d->rule) {
    case RULE_PHASE:
        model = phase_model(d, INTEGER(d, VR_PHASE), i);
        break;
    case RULE_SPEED:
        model = speed_rule(d, w, INTEGER(d, VR_MODEL + i));
        break;
    default: /* RULE_INTERPOLATED: report the nearest model, use interpolated coefficients */
        interpolate(d, w, K, a);
        return nearest_model(d, w);
    }
    *K = d->real[VR_K + model - 1];
    *a = d->real[VR_A + model - 1];
    return model;
}

/* The voltage a motor gets from a command V [V]: clamped to [0, V_max]. */
static double clamp_voltage(double V, double V_max)
{
    return V < 0.0 ? 0.0 : (V > V_max ? V_max : V);
}

/* Exact solution of w' = -a w + K V after h [s] at constant V [rad/s]; never below 0. */
static double motor_step(double w, double V, double K, double a, double h)
{
    double w_ss = K * V / a;
    double w_new = w_ss + (w - w_ss) * exp(-a * h);
    return w_new > 0.0 ? w_new : 0.0;
}

/* Exact solution of w' = -a w + K (V + dV t) after h [s] [rad/s]; never below 0. */
static double linear_piece(double w, double V, double dV, double K, double a, double h)
{
    double rise = -expm1(-a * h); /* 1 - exp(-a h), exact for small a h */
    double w_new = w * exp(-a * h) + (K / a) * (V * rise + dV * (h - rise / a));
    return w_new > 0.0 ? w_new : 0.0;
}

/* Exact solution of w' = -a w + K clamp(V + dV t) after h [s] [rad/s]: the step split where the
   ramp crosses 0 or V_max; with dV = 0 the constant step. */
static double motor_ramp_step(double w, double V, double dV, double K, double a, double h, double V_max)
{
    double ends[3], low, high, start = 0.0;
    int n = 0, k;
    if (dV == 0.0) return motor_step(w, clamp_voltage(V, V_max), K, a, h);
    low = -V / dV;
    high = (V_max - V) / dV;
    if (0.0 < low && low < h) ends[n++] = low;
    if (0.0 < high && high < h) ends[n++] = high;
    if (n == 2 && ends[1] < ends[0]) {
        ends[1] = low;
        ends[0] = high;
    }
    ends[n++] = h;
    for (k = 0; k < n; k++) {
        double middle = V + dV * (0.5 * (start + ends[k]));
        if (0.0 < middle && middle < V_max) {
            w = linear_piece(w, clamp_voltage(V + dV * start, V_max), dV, K, a, ends[k] - start);
        } else {
            w = motor_step(w, clamp_voltage(middle, V_max), K, a, ends[k] - start);
        }
        start = ends[k];
    }
    return w;
}

/* w' [rad/s2] of rotor i (0-based) now: from its input and the model the next step starts with. */
static double speed_rate(const ModelData *d, int i)
{
    double K, a;
    (void)select_model(d, i, &K, &a);
    return -a * d->real[VR_W + i] + K * clamp_voltage(d->real[VR_V + i], d->real[VR_V_MAX]);
}

/* Outputs before the first step: w = w_0, and the models by phase or nearest the w_0. */
static void initialize_outputs(ModelData *d)
{
    int i;
    for (i = 0; i < N_ROTORS; i++) {
        double w0 = d->real[VR_W_0 + i];
        d->real[VR_W + i] = w0;
        INTEGER(d, VR_MODEL + i) = d->rule == RULE_PHASE ? phase_model(d, INTEGER(d, VR_PHASE), i)
                                                         : nearest_model(d, w0);
    }
}

/* One communication step of h [s] for the four rotors. */
static void step(Instance *inst, double h)
{
    ModelData *d = &inst->data;
    int i;
    for (i = 0; i < N_ROTORS; i++) {
        double K, a;
        int model = select_model(d, i, &K, &a);
        int *current = &INTEGER(d, VR_MODEL + i);
        if (model != *current) {
            EVENT(inst, "t = %.17g s: rotor %d switches from model %d to model %d", d->time, i + 1,
                  *current, model);
        }
        *current = model;
        d->real[VR_W + i] = motor_ramp_step(d->real[VR_W + i], d->real[VR_V + i], d->rate[i], K, a, h,
                                            d->real[VR_V_MAX]);
        if (d->rate[i] != 0.0) d->real[VR_V + i] += d->rate[i] * h; /* the input moves along its ramp */
    }
}

/* ---------------------------------------------------------------------- checking values */

/* Why `value` cannot be Real variable vr, or NULL when it can. */
static const char *real_problem(fmi2ValueReference vr, double value)
{
    if (!isfinite(value)) return "must be finite";
    if (in_group(vr, VR_SPEED, N_MODELS) || in_group(vr, VR_K, N_MODELS) || in_group(vr, VR_A, N_MODELS)) {
        return value > 0.0 ? NULL : "must be > 0";
    }
    if (in_group(vr, VR_W, N_ROTORS) || in_group(vr, VR_W_0, N_ROTORS) || vr == VR_V_MAX
        || vr == VR_HYSTERESIS) {
        return value >= 0.0 ? NULL : "must be >= 0";
    }
    return NULL; /* V1..V4: any finite voltage, clamped when used */
}

/* Why `value` cannot be Integer variable vr, or NULL when it can. */
static const char *integer_problem(fmi2ValueReference vr, int value)
{
    if (vr == VR_PHASE) {
        return value >= 1 && value <= N_PHASES ? NULL : "must be a movement phase 1.." TEXT(N_PHASES);
    }
    return value >= 1 && value <= N_MODELS ? NULL : "must be a model 1.." TEXT(N_MODELS);
}

/* The switching rule named `name`, or -1. */
static int rule_of(const char *name)
{
    int r;
    for (r = 0; name != NULL && r < N_RULES; r++) {
        if (strcmp(name, RULE_NAMES[r]) == 0) return r;
    }
    return -1;
}

/* Checks every value of `d` (a restored state, or the values at the end of initialization). */
static fmi2Status check_data(const Instance *inst, const char *function, const ModelData *d)
{
    fmi2ValueReference vr;
    int m;
    const char *problem;
    int i;
    if (!isfinite(d->time)) return FAIL(inst, "%s: time = %.17g s must be finite", function, d->time);
    for (i = 0; i < N_ROTORS; i++) {
        if (!isfinite(d->rate[i])) {
            return FAIL(inst, "%s: the rate of %s = %.17g V/s must be finite", function,
                        VARIABLE_NAMES[VR_V + i], d->rate[i]);
        }
    }
    for (vr = 0; vr < N_REALS; vr++) {
        if ((problem = real_problem(vr, d->real[vr])) != NULL) {
            return FAIL(inst, "%s: %s = %.17g: %s", function, VARIABLE_NAMES[vr], d->real[vr], problem);
        }
    }
    for (vr = VR_FIRST_INTEGER; vr < VR_FIRST_INTEGER + N_INTEGERS; vr++) {
        if ((problem = integer_problem(vr, INTEGER(d, vr))) != NULL) {
            return FAIL(inst, "%s: %s = %d: %s", function, VARIABLE_NAMES[vr], INTEGER(d, vr), problem);
        }
    }
    if (d->rule < 0 || d->rule >= N_RULES) return FAIL(inst, "%s: unknown switching rule %d", function, d->rule);
    for (m = 1; m < N_MODELS; m++) {
        const double *speed = &d->real[VR_SPEED];
        if (!(speed[m] > speed[m - 1])) {
            return FAIL(inst, "%s: %s = %.17g rad/s must be greater than %s = %.17g rad/s", function,
                        VARIABLE_NAMES[VR_SPEED + m], speed[m], VARIABLE_NAMES[VR_SPEED + m - 1],
                        speed[m - 1]);
        }
    }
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

/* After a successful set: before the first step the outputs follow the parameters and inputs. */
static void after_set(Instance *inst)
{
    if (inst->mode & (MODE_INSTANTIATED | MODE_INITIALIZATION)) initialize_outputs(&inst->data);
}

/* Start values, time 0, state Instantiated; logging stays as it was. */
static void reset_instance(Instance *inst)
{
    ModelData *d = &inst->data;
    inst->mode = MODE_INSTANTIATED;
    inst->stop_time_defined = 0;
    inst->stop_time = 0.0;
    d->time = 0.0;
    memcpy(d->real, REAL_START, sizeof d->real);
    memcpy(d->integer, INTEGER_START, sizeof d->integer);
    d->rule = RULE_START;
    memset(d->rate, 0, sizeof d->rate);
    initialize_outputs(d);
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
    (void)toleranceDefined; /* the step is exact: no tolerance to honour */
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
    const ModelData *d;
    if (!allowed(inst, "fmi2ExitInitializationMode", MODE_INITIALIZATION)) return fmi2Error;
    d = &inst->data;
    if (check_data(inst, "fmi2ExitInitializationMode", d) != fmi2OK) return fmi2Error;
    inst->mode = MODE_STEP_COMPLETE;
    EVENT(inst, "initialized at t = %.17g s: switching %s, phase %d, models %d %d %d %d", d->time,
          RULE_NAMES[d->rule], INTEGER(d, VR_PHASE), INTEGER(d, VR_MODEL), INTEGER(d, VR_MODEL + 1),
          INTEGER(d, VR_MODEL + 2), INTEGER(d, VR_MODEL + 3));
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
    if (!begin(inst, "fmi2GetBoolean", GET_MODES, nvr, vr, value)) return fmi2Error;
    return nvr == 0 ? fmi2OK : check_reference(inst, "fmi2GetBoolean", vr[0], BOOLEANS);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin(inst, "fmi2GetString", GET_MODES, nvr, vr, value)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (check_reference(inst, "fmi2GetString", vr[k], STRINGS) != fmi2OK) return fmi2Error;
        value[k] = RULE_NAMES[inst->data.rule];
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
    if (!begin(inst, "fmi2SetBoolean", SET_MODES, nvr, vr, value)) return fmi2Error;
    return nvr == 0 ? fmi2OK : check_reference(inst, "fmi2SetBoolean", vr[0], BOOLEANS);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    Instance *inst = c;
    size_t k;
    char list[NAME_LIST_SIZE];
    if (!begin(inst, "fmi2SetString", SET_MODES, nvr, vr, value)) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (check_settable(inst, "fmi2SetString", vr[k], STRINGS) != fmi2OK) return fmi2Error;
        if (rule_of(value[k]) < 0) {
            return FAIL(inst, "fmi2SetString: switching = \"%s\": must be one of %s",
                        value[k] ? value[k] : "NULL", name_list(list, RULE_NAMES, N_RULES, ~0u));
        }
    }
    for (k = 0; k < nvr; k++) inst->data.rule = rule_of(value[k]);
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
            return FAIL(inst, "fmi2SetRealInputDerivatives: the rate of %s = %.17g V/s must be finite",
                        VARIABLE_NAMES[vr[k]], value[k]);
        }
    }
    for (k = 0; k < nvr; k++) inst->data.rate[vr[k] - VR_V] = value[k];
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    Instance *inst = c;
    size_t k;
    if (!begin_derivatives(inst, "fmi2GetRealOutputDerivatives", nvr, vr, order, value, KIND_OUTPUT)) {
        return fmi2Error;
    }
    for (k = 0; k < nvr; k++) value[k] = speed_rate(&inst->data, (int)(vr[k] - VR_W));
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
    step(inst, h);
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
