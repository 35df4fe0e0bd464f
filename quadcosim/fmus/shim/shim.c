/* The library of a quadcosim pythonfmu FMU: pythonfmu 0.7.0's library, plus the two FMI 2.0
 * derivative calls it answers with fmi2Error, and (Linux) the Python runtime loaded first in a
 * host that has none (below, the Python runtime).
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
#else
#define _GNU_SOURCE /* dladdr, dl_iterate_phdr, RTLD_DEFAULT */
#include <dlfcn.h>
#include <errno.h>
#include <link.h>
#include <pthread.h>
#include <sys/stat.h>
#endif

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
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
static char load_error[5000]; /* why pythonfmu's library could not be loaded; "" when it was */

/* Say why the library cannot be used (load_error); returns 0. */
static int fail(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(load_error, sizeof load_error, format, args);
    va_end(args);
    return 0;
}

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
int __cxa_atexit(void (*function)(void *), void *argument, void *dso_handle);

/* pythonfmu 0.7.0's library holds its interpreter state in a global std::shared_ptr and resets it
 * in an __attribute__((destructor)), finalizePythonInterpreter. The library is never unloaded
 * (its C++ symbols are STB_GNU_UNIQUE, so dlclose leaves it), and at the process's exit the
 * exit handlers destroy the shared_ptr first, then the destructor assigns to the destroyed one:
 * it decrements a count in freed memory, which now and then corrupts the heap ("corrupted
 * double-linked list", SIGABRT after the host's last line). Registered here, after the library
 * has registered its globals' destructors, finalizePythonInterpreter runs at exit before them,
 * so that both later steps find an empty pointer. Registered with no DSO, since this library
 * may be unloaded before the exit and pythonfmu's, where the function lives, is not; the call
 * through a one-argument type is how every atexit implementation calls void(void) functions. */
static void finalize_at_exit(void *handle)
{
    void (*finalize)(void) = (void (*)(void))dlsym(handle, "finalizePythonInterpreter");
    if (finalize != NULL)
        __cxa_atexit((void (*)(void *))finalize, NULL, NULL);
}

/* ------------------------------------------------------- the Python runtime, when the host has none */

/* pythonfmu's library calls Python's C API without linking libpython: in a host that is not Python
 * it would not load ("undefined symbol: _Py_NoneStruct"). This library then loads the Python the
 * FMU was built with, as the build recorded it in FMU_DIR/resources/shim_python.txt
 * (quadcosim/fmus/shim/python.py): libpython with its symbols global, checked to be that Python's
 * major.minor, after checking that its standard library and the slave's site-packages are there.
 * pythonfmu's library starts the interpreter in its first fmi2Instantiate, which runs here with
 * PYTHONHOME the recorded home and the recorded folders first on PYTHONPATH; the host's own values
 * are back when it returns. A host with Python in its global scope (fmpy in a Python process, a
 * host under `quadcosim env`) has Py_IsInitialized there: then none of this happens. A libpython
 * the host has loaded without global symbols is used if it is the recorded file, and refused if
 * it is another: a process never gets a second libpython. */
#define RECORD "shim_python.txt"
#define FIX "rebuild the FMU on this machine with `quadcosim build`, or start the host under `quadcosim env`"
#define MAX_PATHS 64

static const char *const KEYS[] = {"version", "library", "home", "stdlib", "unavailable"};
enum { VERSION, LIBRARY, HOME, STDLIB, UNAVAILABLE, N_KEYS };

static struct {
    char record[4200];   /* FMU_DIR/resources/shim_python.txt */
    char text[16384];    /* its contents, each line cut at its '\n' */
    const char *value[N_KEYS];
    const char *paths[MAX_PATHS];
    size_t n_paths;
    int (*is_initialized)(void);
    int own;   /* this library loaded libpython */
    int start; /* the interpreter is still to start, under the recorded environment */
} python;

/* python.record from this library's path FMU_DIR/binaries/linux64/<model>.so; 0 when it has none. */
static int find_record(const char *self)
{
    char *slash;
    int k;
    if (strlen(self) + sizeof "/resources/" RECORD > sizeof python.record)
        return fail("this library's path is too long: %s", self);
    strcpy(python.record, self);
    for (k = 0; k < 3; k++) {
        if ((slash = strrchr(python.record, '/')) != NULL) {
            *slash = '\0';
        } else if (k == 2) {
            strcpy(python.record, ".");
        } else {
            return fail("%s is not in an FMU's binaries/<platform>/", self);
        }
    }
    strcat(python.record, "/resources/" RECORD);
    return 1;
}

/* Read and parse python.record: 0 (and load_error) when it does not name a usable Python. */
static int read_record(void)
{
    FILE *file = fopen(python.record, "r");
    char *line, *next, *value;
    size_t n;
    int number = 0, key;
    if (file == NULL) return fail("cannot read %s: %s; %s", python.record, strerror(errno), FIX);
    n = fread(python.text, 1, sizeof python.text - 1, file);
    fclose(file);
    if (n == sizeof python.text - 1) return fail("%s is longer than %lu bytes", python.record, (unsigned long)n);
    python.text[n] = '\0';
    for (line = python.text; *line != '\0'; line = next) {
        number++;
        next = line + strcspn(line, "\n");
        if (*next != '\0') *next++ = '\0';
        if (*line == '#' || *line == '\0') continue;
        if ((value = strchr(line, ' ')) == NULL) return fail("%s, line %d: no value", python.record, number);
        *value++ = '\0';
        if (strcmp(line, "path") == 0) {
            if (python.n_paths == MAX_PATHS) return fail("%s: more than %d paths", python.record, MAX_PATHS);
            python.paths[python.n_paths++] = value;
            continue;
        }
        for (key = 0; key < N_KEYS && strcmp(line, KEYS[key]) != 0; key++) continue;
        if (key == N_KEYS) return fail("%s, line %d: unknown entry '%s'", python.record, number, line);
        python.value[key] = value;
    }
    if (python.value[UNAVAILABLE] != NULL)
        return fail("no Python in this process, and the FMU's build recorded none: %s", python.value[UNAVAILABLE]);
    for (key = 0; key < UNAVAILABLE; key++) {
        if (python.value[key] == NULL) return fail("%s has no '%s' line; %s", python.record, KEYS[key], FIX);
    }
    return 1;
}

/* 1 when `path` exists; else 0, and load_error names it. */
static int present(const char *path)
{
    struct stat status;
    if (stat(path, &status) == 0) return 1;
    return fail("the Python this FMU was built with is gone: %s: %s (recorded in %s); %s", path, strerror(errno),
                python.record, FIX);
}

/* 1 when the folders of the recorded home (prefix[:exec_prefix]) exist: a PYTHONHOME that is not
   there would make the interpreter exit the host at its start. */
static int homes_present(void)
{
    char home[4200];
    const char *part = python.value[HOME];
    for (;;) {
        size_t n = strcspn(part, ":");
        snprintf(home, sizeof home, "%.*s", (int)n, part);
        if (!present(home)) return 0;
        if (part[n] == '\0') return 1;
        part += n + 1;
    }
}

/* dl_iterate_phdr's callback: the first libpython mapped into the process, into `found`
   (libpython3.so, the stable ABI's stub, is not one: it only links to one). */
static int mapped_libpython(struct dl_phdr_info *info, size_t size, void *found)
{
    const char *base = strrchr(info->dlpi_name, '/');
    (void)size;
    base = base != NULL ? base + 1 : info->dlpi_name;
    if (strncmp(base, "libpython", 9) != 0 || strcmp(base, "libpython3.so") == 0) return 0;
    snprintf(found, 4096, "%s", info->dlpi_name);
    return 1;
}

/* 1 when `a` and `b` are one file. */
static int same_file(const char *a, const char *b)
{
    struct stat x, y;
    return stat(a, &x) == 0 && stat(b, &y) == 0 && x.st_dev == y.st_dev && x.st_ino == y.st_ino;
}

/* When the process has no Python in its global scope: load the recorded one. 0 when it cannot. */
static int load_python(const char *self)
{
    char stdlib_landmark[4200], mapped[4096] = "";
    const char *(*get_version)(void), *version;
    size_t k, n;
    void *handle;
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL) return 1;
    if (!find_record(self) || !read_record()) return 0;
    snprintf(stdlib_landmark, sizeof stdlib_landmark, "%s/os.py", python.value[STDLIB]);
    if (!present(python.value[LIBRARY]) || !present(stdlib_landmark) || !homes_present()) return 0;
    for (k = 0; k < python.n_paths; k++) {
        if (!present(python.paths[k])) return 0;
    }
    dl_iterate_phdr(mapped_libpython, mapped);
    if (mapped[0] != '\0' && !same_file(mapped, python.value[LIBRARY]))
        return fail("this process has loaded another libpython, %s, not the FMU's %s (one Python per process)",
                    mapped, python.value[LIBRARY]);
    if ((handle = dlopen(python.value[LIBRARY], RTLD_NOW | RTLD_GLOBAL)) == NULL)
        return fail("cannot load the FMU's Python: %s; %s", dlerror(), FIX);
    get_version = (const char *(*)(void))dlsym(handle, "Py_GetVersion");
    python.is_initialized = (int (*)(void))dlsym(handle, "Py_IsInitialized");
    version = get_version != NULL ? get_version() : "";
    n = strlen(python.value[VERSION]);
    if (python.is_initialized == NULL || strncmp(version, python.value[VERSION], n) != 0 || version[n] != '.') {
        fail("the Python this FMU was built with has changed: %s is Python %.*s, the build's was %s; %s",
             python.value[LIBRARY], (int)strcspn(version, " "), version, python.value[VERSION], FIX);
        dlclose(handle); /* after the message: `version` lies in it */
        return 0;
    }
    python.own = 1;
    python.start = !python.is_initialized();
    return 1;
}

/* setenv(name, value), or unsetenv(name) when value is NULL. */
static void put_environment(const char *name, const char *value)
{
    if (value != NULL) setenv(name, value, 1);
    else unsetenv(name);
}

/* PYTHONHOME and PYTHONPATH for the interpreter: the recorded ones, the host's PYTHONPATH after
   them. The host's two values are saved in saved[0..1] (NULL: unset), malloc'ed. 0: no memory. */
static int set_python_environment(char *saved[2])
{
    const char *old[2] = {getenv("PYTHONHOME"), getenv("PYTHONPATH")};
    size_t k, size = old[1] != NULL ? strlen(old[1]) + 1 : 1;
    char *path;
    for (k = 0; k < python.n_paths; k++) size += strlen(python.paths[k]) + 1;
    for (k = 0; k < 2; k++) saved[k] = old[k] != NULL ? strdup(old[k]) : NULL;
    path = malloc(size);
    if (path == NULL || (old[0] != NULL && saved[0] == NULL) || (old[1] != NULL && saved[1] == NULL)) {
        free(path);
        free(saved[0]);
        free(saved[1]);
        return 0;
    }
    path[0] = '\0';
    for (k = 0; k < python.n_paths; k++) strcat(strcat(path, k > 0 ? ":" : ""), python.paths[k]);
    if (old[1] != NULL) strcat(strcat(path, python.n_paths > 0 ? ":" : ""), old[1]);
    setenv("PYTHONHOME", python.value[HOME], 1);
    setenv("PYTHONPATH", path, 1);
    free(path);
    return 1;
}

static void load(void)
{
    char path[4096];
    Dl_info info;
    char *dot;
    void *handle;
    if (dladdr((const void *)&lib, &info) == 0 || info.dli_fname == NULL ||
        strlen(info.dli_fname) + sizeof "_pythonfmu.so" > sizeof path) {
        fail("cannot find this library's own path");
        return;
    }
    if (!load_python(info.dli_fname)) return;
    strcpy(path, info.dli_fname);
    dot = strrchr(path, '.');
    strcpy(dot != NULL && strchr(dot, '/') == NULL ? dot : path + strlen(path), "_pythonfmu.so");
    handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (handle == NULL) {
        fail("cannot load %s: %s", path, dlerror());
        return;
    }
#define SYMBOL(name) (name##TYPE *)dlsym(handle, #name)
#endif
#define RESOLVE(name)                                                                                    \
    if ((lib.name = SYMBOL(name)) == NULL) {                                                             \
        fail("pythonfmu's library has no %s", #name);                                                    \
        return;                                                                                          \
    }
    FUNCTIONS(RESOLVE)
#ifndef _WIN32
    finalize_at_exit(handle);
#endif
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
    static pthread_mutex_t starting = PTHREAD_MUTEX_INITIALIZER;
    fmi2Component inner;
    char *saved[2];
    int starts;
    if (python.own) {
        pthread_mutex_lock(&starting);
        if ((starts = python.start) && !set_python_environment(saved)) {
            pthread_mutex_unlock(&starting);
            say(inst, "fmi2Instantiate: out of memory");
            return NULL;
        }
        inner = lib.fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible,
                                    loggingOn);
        if (starts) {
            put_environment("PYTHONHOME", saved[0]);
            put_environment("PYTHONPATH", saved[1]);
            free(saved[0]);
            free(saved[1]);
            python.start = !python.is_initialized();
        }
        pthread_mutex_unlock(&starting);
        return inner;
    }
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
