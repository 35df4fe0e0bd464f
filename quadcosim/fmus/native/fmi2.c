/*
 * fmi2.c: the FMI 2.0 co-simulation API of quadcosim's native FMUs, each function a call of the
 * version-neutral core (core.c, fmu.h) with the host's callbacks (fmi2CallbackFunctions).
 */

#include <string.h>

#include "fmi2Functions.h"
#include "fmu.h"

const char *const MODE_NAMES[N_MODES] = {"Instantiated", "InitializationMode", "StepComplete", "Terminated"};

/* An FMI 2.0 instance: the core's, and the host's callbacks. */
typedef struct {
    Instance core; /* first: an fmi2Component is also an Instance */
    fmi2CallbackFunctions functions;
} Fmi2Instance;

void host_log(const Instance *inst, Status status, const char *category, const char *message)
{
    const Fmi2Instance *host = (const Fmi2Instance *)inst;
    char escaped[1600]; /* the logger reads a printf format: '%' becomes "%%" */
    size_t i, j = 0;
    if (host->functions.logger == NULL) return;
    for (i = 0; message[i] != '\0' && j < sizeof escaped - 2; i++) {
        if (message[i] == '%') escaped[j++] = '%';
        escaped[j++] = message[i];
    }
    escaped[j] = '\0';
    host->functions.logger(host->functions.componentEnvironment, inst->name, (fmi2Status)status, category,
                           escaped);
}

void *host_allocate(const Instance *inst, size_t size)
{
    return ((const Fmi2Instance *)inst)->functions.allocateMemory(1, size);
}

void host_free(const Instance *inst, void *memory)
{
    ((const Fmi2Instance *)inst)->functions.freeMemory(memory);
}

/* ------------------------------------------------------------- inquiry, logging, creation */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    return (fmi2Status)core_set_debug_logging(c, "fmi2SetDebugLogging", loggingOn, nCategories, categories);
}

static void free_instance(Fmi2Instance *inst)
{
    fmi2CallbackFreeMemory free_memory = inst->functions.freeMemory;
    if (inst->core.name != NULL) free_memory(inst->core.name);
    free_memory(inst);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Fmi2Instance *inst;
    const char *name = instanceName != NULL ? instanceName : "";
    int category;
    (void)fmuResourceLocation; /* the FMU has no resources */
    (void)visible;             /* nor a user interface */
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    inst = functions->allocateMemory(1, sizeof *inst);
    if (inst == NULL) return NULL;
    inst->functions = *functions;
    for (category = 0; category < N_CATEGORIES; category++) inst->core.log[category] = loggingOn;
    inst->core.name = functions->allocateMemory(strlen(name) + 1, 1);
    if (inst->core.name == NULL) {
        free_instance(inst);
        return NULL;
    }
    strcpy(inst->core.name, name);
    if (instanceName == NULL) {
        FAIL(&inst->core, "fmi2Instantiate: instanceName is NULL");
    } else if (fmuType != fmi2CoSimulation) {
        FAIL(&inst->core, "fmi2Instantiate: fmuType = %d: this FMU supports co-simulation only "
             "(fmi2CoSimulation = %d)", (int)fmuType, (int)fmi2CoSimulation);
    } else if (core_check_token(&inst->core, "fmi2Instantiate", "fmuGUID", fmuGUID)) {
        core_reset(&inst->core);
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
    (void)toleranceDefined; /* fixed-step or exact: no tolerance to honour */
    (void)tolerance;
    return (fmi2Status)core_setup(c, "fmi2SetupExperiment", startTime, stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return (fmi2Status)core_enter_initialization(c, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return (fmi2Status)core_exit_initialization(c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)core_terminate(c, "fmi2Terminate"); }

fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)core_reset_call(c, "fmi2Reset"); }

/* ------------------------------------------------------------------ getting and setting */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *inst = c;
    size_t k;
    if (!core_check_get(inst, "fmi2GetReal", vr, nvr, value, REALS)) return fmi2Error;
    for (k = 0; k < nvr; k++) value[k] = inst->data.real[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    Instance *inst = c;
    size_t k;
    if (!core_check_get(inst, "fmi2GetInteger", vr, nvr, value, INTEGERS)) return fmi2Error;
    for (k = 0; k < nvr; k++) value[k] = INTEGER(&inst->data, vr[k]);
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    Instance *inst = c;
    size_t k;
    if (!core_check_get(inst, "fmi2GetBoolean", vr, nvr, value, BOOLEANS)) return fmi2Error;
    for (k = 0; k < nvr; k++) value[k] = BOOLEAN(&inst->data, vr[k]) ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    Instance *inst = c;
    size_t k;
    if (!core_check_get(inst, "fmi2GetString", vr, nvr, value, STRINGS)) return fmi2Error;
    for (k = 0; k < nvr; k++) value[k] = core_string(inst, vr[k]);
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return (fmi2Status)core_set_real(c, "fmi2SetReal", vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return (fmi2Status)core_set_integer(c, "fmi2SetInteger", vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    Instance *inst = c;
    size_t k;
    if (!core_check_set(inst, "fmi2SetBoolean", vr, nvr, value, BOOLEANS)) return fmi2Error;
    for (k = 0; k < nvr; k++) BOOLEAN(&inst->data, vr[k]) = value[k] != fmi2False;
    core_after_set(inst);
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    return (fmi2Status)core_set_string(c, "fmi2SetString", vr, nvr, value);
}

/* ------------------------------------------------------------------ input and output derivatives */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    return (fmi2Status)core_set_input_derivatives(c, "fmi2SetRealInputDerivatives", vr, nvr, order, value);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    return (fmi2Status)core_get_output_derivatives(c, "fmi2GetRealOutputDerivatives", vr, nvr, order, value);
}

/* ---------------------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    return (fmi2Status)core_get_state(c, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    return (fmi2Status)core_set_state(c, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    return (fmi2Status)core_free_state(c, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)FMUstate; /* every state has the same size */
    return (fmi2Status)core_state_size(c, "fmi2SerializedFMUstateSize", size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    return (fmi2Status)core_serialize(c, "fmi2SerializeFMUstate", FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    return (fmi2Status)core_deserialize(c, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate);
}

/* --------------------------------------------------------------- capabilities not offered */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    if (!core_allowed(c, "fmi2GetDirectionalDerivative", ANY_MODE)) return fmi2Error;
    return (fmi2Status)FAIL((Instance *)c, "fmi2GetDirectionalDerivative: not provided "
                            "(providesDirectionalDerivative = false)");
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    if (!core_allowed(c, "fmi2CancelStep", ANY_MODE)) return fmi2Error;
    return (fmi2Status)FAIL((Instance *)c, "fmi2CancelStep: steps are never asynchronous "
                            "(canRunAsynchronuously = false)");
}

/* ------------------------------------------------------------------------------ stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint; /* states are copies: nothing to release */
    return (fmi2Status)core_do_step(c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

/* Status inquiry: steps never pend and the slave never asks to terminate, so only the time of
   the last step (fmi2GetRealStatus) and "not terminated" (fmi2GetBooleanStatus) are known. */

/* Logs that status `kind` is not available from `function`; returns fmi2Discard. */
static fmi2Status unavailable(const Instance *inst, const char *function, fmi2StatusKind kind)
{
    if (!core_allowed(inst, function, ANY_MODE)) return fmi2Error;
    return (fmi2Status)report(inst, STATUS_DISCARD, LOG_STATUS_DISCARD, "%s: status kind %d is not available "
                              "(known: fmi2LastSuccessfulTime from fmi2GetRealStatus, fmi2Terminated from "
                              "fmi2GetBooleanStatus)", function, (int)kind);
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
