/* The library of a quadcosim pythonfmu FMU: pythonfmu 0.7.0's library, plus the two FMI 2.0
 * derivative calls it answers with fmi2Error, and (Linux) the Python runtime loaded first in a
 * host that has none (python_runtime.c, shared with the FMI 3.0 shim, shim3.c).
 *
 * pythonfmu's library, unchanged, lies beside this one as <modelIdentifier>_pythonfmu.so
 * (_pythonfmu.dll on Windows). Every fmi2 function is forwarded to it, but
 *   fmi2SetRealInputDerivatives (order 1): checked here, then fmi2SetReal of each input's partner,
 *     the Python slave's variable of that input's rate;
 *   fmi2GetRealOutputDerivatives (order 1): checked here, then fmi2GetReal of each output's
 *     partner, the variable of that output's derivative.
 * The slave declares the partners after the variables of the modelDescription, which does not
 * list them (quadcosim/fmus/runtime/derivatives.py). shim_model.h, written by quadcosim/fmus/shim/build.py from the
 * same interface table, gives each variable's name, derivative kind and order, and partner.
 *
 * After pythonfmu answers fmi2Fatal it has released the Python slave of that instance, and any
 * later call of it would crash the host: this library refuses them (fmi2Error), and
 * fmi2FreeInstance frees only what it allocated itself.
 */
#ifdef _WIN32
#define _WIN32_WINNT 0x0600 /* InitOnceExecuteOnce */
#include <windows.h>
#endif
#include "python_runtime.c" /* load_error, fail; the Python runtime */

#include <math.h>
#include <wchar.h>

#include "fmi2Functions.h"
#include "shim_model.h"

/* ------------------------------------------------------------------ pythonfmu's library */

#define FUNCTIONS(X)                                                                                     \
    X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetDebugLogging) X(fmi2SetupExperiment)                 \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset)          \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal)                  \
    X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate)          \
    X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate)                          \
    X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative) X(fmi2DoStep) X(fmi2CancelStep)         \
    X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) X(fmi2GetBooleanStatus)               \
    X(fmi2GetStringStatus)

static struct {
#define FIELD(name) name##TYPE *name;
    FUNCTIONS(FIELD)
#undef FIELD
} lib;

#ifdef _WIN32
static void load(void)
{
    static wchar_t path[32768];
    HMODULE self, handle;
    wchar_t *dot;
    DWORD n;
    if (!GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCWSTR)(void *)&lib, &self) ||
        (n = GetModuleFileNameW(self, path, 32000)) == 0 || n >= 32000) {
        fail("cannot find this library's own path (Windows error %lu)", (unsigned long)GetLastError());
        return;
    }
    dot = wcsrchr(path, L'.');
    wcscpy(dot != NULL ? dot : path + n, L"_pythonfmu.dll");
    handle = LoadLibraryExW(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
    if (handle == NULL) {
        fail("cannot load %s_pythonfmu.dll beside this library (Windows error %lu)", MODEL_IDENTIFIER,
             (unsigned long)GetLastError());
        return;
    }
#define SYMBOL(name) (name##TYPE *)(void (*)(void))GetProcAddress(handle, #name)
#else
static void load(void)
{
    void *handle = open_pythonfmu((const void *)&lib);
    if (handle == NULL) return;
#define SYMBOL(name) (name##TYPE *)dlsym(handle, #name)
#endif
#define RESOLVE(name)                                                                                    \
    if ((lib.name = SYMBOL(name)) == NULL) {                                                             \
        fail("pythonfmu's library has no %s", #name);                                                    \
        return;                                                                                          \
    }
    FUNCTIONS(RESOLVE)
}

#ifdef _WIN32
static BOOL CALLBACK load_once(PINIT_ONCE once, PVOID parameter, PVOID *context)
{
    (void)once, (void)parameter, (void)context;
    load();
    return TRUE;
}

static int loaded(void)
{
    static INIT_ONCE once = INIT_ONCE_STATIC_INIT;
    InitOnceExecuteOnce(&once, load_once, NULL, NULL);
    return load_error[0] == '\0';
}
#else
static int loaded(void)
{
    static pthread_once_t once = PTHREAD_ONCE_INIT;
    pthread_once(&once, load);
    return load_error[0] == '\0';
}
#endif

/* --------------------------------------------------------------------------- instances */

typedef struct {
    fmi2Component inner; /* pythonfmu's instance */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    char *name;
    int logging; /* this library's error messages go to the logger (loggingOn, logStatusError) */
    int fatal;   /* pythonfmu answered fmi2Fatal: its instance is gone */
} Instance;

/* An error message to the host's logger, when logging is on. */
static void say(const Instance *inst, const char *format, ...)
{
    char text[800];
    char escaped[2 * sizeof text]; /* the logger reads a printf format: '%' becomes "%%" */
    size_t i, j = 0;
    va_list args;
    if (!inst->logging || inst->logger == NULL) return;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    for (i = 0; text[i] != '\0'; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    inst->logger(inst->environment, inst->name, fmi2Error, "logStatusError", escaped);
}

/* The instance, or NULL (refused) when there is none or pythonfmu has released it. */
static Instance *live(fmi2Component c, const char *function)
{
    Instance *inst = c;
    if (inst != NULL && inst->fatal) {
        say(inst, "%s refused: this instance answered fmi2Fatal before, and pythonfmu has released it", function);
        return NULL;
    }
    return inst;
}

static fmi2Status kept(Instance *inst, fmi2Status status)
{
    if (status == fmi2Fatal) inst->fatal = 1;
    return status;
}

static void free_instance(Instance *inst)
{
    free(inst->name);
    free(inst);
}

/* pythonfmu's fmi2Instantiate. The first after this library loaded libpython starts the interpreter:
   it runs under the recorded PYTHONHOME and PYTHONPATH, and the host's come back after it. */
static fmi2Component instantiate(const Instance *inst, fmi2String instanceName, fmi2Type fmuType,
                                 fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                 const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn)
{
#ifndef _WIN32
    Start start;
    fmi2Component inner;
    if (!python_before_start(&start)) {
        say(inst, "fmi2Instantiate: out of memory");
        return NULL;
    }
    inner = lib.fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
    python_after_start(&start);
    return inner;
#else
    (void)inst;
#endif
    return lib.fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    const char *name = instanceName != NULL ? instanceName : "";
    Instance *inst;
    if (functions == NULL || (inst = calloc(1, sizeof *inst)) == NULL) return NULL;
    inst->logger = functions->logger;
    inst->environment = functions->componentEnvironment;
    inst->logging = 1; /* a library that does not load is told whatever loggingOn says */
    if ((inst->name = malloc(strlen(name) + 1)) == NULL) {
        free_instance(inst);
        return NULL;
    }
    strcpy(inst->name, name);
    if (!loaded()) {
        say(inst, "fmi2Instantiate: %s", load_error);
        free_instance(inst);
        return NULL;
    }
    inst->logging = loggingOn;
    inst->inner = instantiate(inst, instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible,
                              loggingOn);
    if (inst->inner == NULL) {
        free_instance(inst);
        return NULL;
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *inst = c;
    if (inst == NULL) return;
    if (!inst->fatal) lib.fmi2FreeInstance(inst->inner);
    free_instance(inst);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *inst = live(c, "fmi2SetDebugLogging");
    fmi2Status status;
    size_t k;
    int listed = nCategories == 0;
    if (inst == NULL) return fmi2Error;
    status = kept(inst, lib.fmi2SetDebugLogging(inst->inner, loggingOn, nCategories, categories));
    for (k = 0; status <= fmi2Warning && categories != NULL && k < nCategories; k++) {
        listed |= categories[k] != NULL &&
                  (strcmp(categories[k], "logAll") == 0 || strcmp(categories[k], "logStatusError") == 0);
    }
    if (status <= fmi2Warning && listed) inst->logging = loggingOn;
    return status;
}

/* The other functions of an instance: forwarded. */
#define FORWARD(name, parameters, ...)                                                                   \
    fmi2Status name parameters                                                                           \
    {                                                                                                    \
        Instance *inst = live(c, #name);                                                                 \
        return inst == NULL ? fmi2Error : kept(inst, lib.name(inst->inner, __VA_ARGS__));                \
    }
#define FORWARD0(name)                                                                                   \
    fmi2Status name(fmi2Component c)                                                                     \
    {                                                                                                    \
        Instance *inst = live(c, #name);                                                                 \
        return inst == NULL ? fmi2Error : kept(inst, lib.name(inst->inner));                             \
    }
#define VALUES(type, get_or_set, constness)                                                              \
    FORWARD(fmi2##get_or_set##type, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr,         \
                                     constness fmi2##type value[]), vr, nvr, value)

FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                              fmi2Boolean stopTimeDefined, fmi2Real stopTime),
        toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)
FORWARD0(fmi2EnterInitializationMode)
FORWARD0(fmi2ExitInitializationMode)
FORWARD0(fmi2Terminate)
FORWARD0(fmi2Reset)
FORWARD0(fmi2CancelStep)
VALUES(Real, Get, ) VALUES(Integer, Get, ) VALUES(Boolean, Get, ) VALUES(String, Get, )
VALUES(Real, Set, const) VALUES(Integer, Set, const) VALUES(Boolean, Set, const) VALUES(String, Set, const)
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *FMUstate), FMUstate)
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate FMUstate), FMUstate)
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *FMUstate), FMUstate)
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate FMUstate, size_t *size), FMUstate, size)
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size),
        FMUstate, serializedState, size)
FORWARD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                  fmi2FMUstate *FMUstate), serializedState, size, FMUstate)
FORWARD(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                       const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                       const fmi2Real dvKnown[], fmi2Real dvUnknown[]),
        vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown)
FORWARD(fmi2DoStep, (fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                     fmi2Boolean noSetFMUStatePriorToCurrentPoint),
        currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint)
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *value), s, value)
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Real *value), s, value)
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *value), s, value)
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value), s, value)
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *value), s, value)

/* ------------------------------------------------------------------ input and output derivatives */

#define CHUNK 64 /* partners passed to pythonfmu per call */

/* 1 when each (vr, order) of a derivative call names a variable of `kind` ('i' an input, 'o' an
   output) with derivatives of that order; else 0, and the first problem logged. */
static int offered(const Instance *inst, const char *function, const fmi2ValueReference vr[], size_t nvr,
                   const fmi2Integer order[], const void *value, char kind)
{
    size_t k;
    if (nvr > 0 && (vr == NULL || order == NULL || value == NULL)) {
        say(inst, "%s: NULL array for %lu value references", function, (unsigned long)nvr);
        return 0;
    }
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= N_VARIABLES) {
            say(inst, "%s: unknown value reference %u", function, (unsigned)vr[k]);
            return 0;
        }
        if (DERIVATIVE_KIND[vr[k]] != kind) {
            say(inst, "%s: %s has no derivatives here (only the %s %s)", function, VARIABLE_NAMES[vr[k]],
                kind == 'i' ? "inputs" : "outputs", kind == 'i' ? INTERPOLATED : DIFFERENTIATED);
            return 0;
        }
        if (order[k] < 1 || order[k] > DERIVATIVE_ORDER[vr[k]]) {
            say(inst, "%s: order %d of %s: must be 1..%d", function, (int)order[k], VARIABLE_NAMES[vr[k]],
                DERIVATIVE_ORDER[vr[k]]);
            return 0;
        }
    }
    return 1;
}

/* fmi2SetReal of the partners of vr[0..nvr) to `rates`, or (rates NULL) fmi2GetReal of them into
   `derivatives`, CHUNK at a time. */
static fmi2Status partners(Instance *inst, const fmi2ValueReference vr[], size_t nvr, const fmi2Real rates[],
                           fmi2Real derivatives[])
{
    fmi2ValueReference partner[CHUNK];
    fmi2Status status = fmi2OK;
    size_t start, n, k;
    for (start = 0; start < nvr && status <= fmi2Warning; start += n) {
        n = nvr - start < CHUNK ? nvr - start : CHUNK;
        for (k = 0; k < n; k++) partner[k] = PARTNER[vr[start + k]];
        status = kept(inst, rates != NULL ? lib.fmi2SetReal(inst->inner, partner, n, rates + start)
                                          : lib.fmi2GetReal(inst->inner, partner, n, derivatives + start));
    }
    return status;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    static const char function[] = "fmi2SetRealInputDerivatives";
    Instance *inst = live(c, function);
    size_t k;
    if (inst == NULL || !offered(inst, function, vr, nvr, order, value, 'i')) return fmi2Error;
    for (k = 0; k < nvr; k++) { /* all or nothing */
        if (!isfinite(value[k])) {
            say(inst, "%s: the rate of %s = %.17g must be finite", function, VARIABLE_NAMES[vr[k]], value[k]);
            return fmi2Error;
        }
    }
    return partners(inst, vr, nvr, value, NULL);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    static const char function[] = "fmi2GetRealOutputDerivatives";
    Instance *inst = live(c, function);
    fmi2Status status;
    size_t k;
    if (inst == NULL || !offered(inst, function, vr, nvr, order, value, 'o')) return fmi2Error;
    status = partners(inst, vr, nvr, NULL, value);
    for (k = 0; status <= fmi2Warning && k < nvr; k++) {
        if (!isfinite(value[k])) { /* the slave has logged why */
            say(inst, "%s: the derivative of %s = %.17g is not finite", function, VARIABLE_NAMES[vr[k]], value[k]);
            return fmi2Error;
        }
    }
    return status;
}
