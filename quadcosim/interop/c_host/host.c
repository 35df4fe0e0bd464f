/* A minimal FMI 2.0 co-simulation host in C: the proof that our FMUs run outside Python.
 *
 * usage: host FMU_DIR MODEL_IDENTIFIER GUID STEPS STEP_SIZE [-s VR=VALUE]... [-o NAME=VR]...
 *
 * FMU_DIR is an extracted FMU. The host dlopens FMU_DIR/binaries/linux64/MODEL_IDENTIFIER.so,
 * instantiates it (co-simulation, resource URI file://FMU_DIR/resources, logging on; warnings
 * and errors go to stderr), sets each Real `-s VR=VALUE` before initialization (inputs and
 * parameters), steps STEPS times by STEP_SIZE [s] from t = 0, and prints CSV to stdout: a header
 * `time,NAME,...` and one row per communication point (t = 0 included) with the Reals
 * `-o NAME=VR`, in %.17g.
 *
 * Exit status: 0 done, 1 the FMU failed (message on stderr), 2 bad command line.
 * Our pythonfmu FMUs load their Python themselves on the machine that built them (their shim,
 * quadcosim/fmus/shim/); other pythonfmu FMUs need libpython in the process: run the host with
 * LD_PRELOAD and PYTHONPATH as `quadcosim env` prints them.
 */
#include <dlfcn.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define MAX_VARS 64

typedef struct {
    void *library;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInitializationMode;
    fmi2ExitInitializationModeTYPE *exitInitializationMode;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *setReal;
    fmi2GetRealTYPE *getReal;
    fmi2DoStepTYPE *doStep;
} Fmu;

static const char *STATUS_NAMES[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
static fmi2Status worst = fmi2OK; /* the worst status any call returned */

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    if (status == fmi2OK) return; /* warnings and errors only: a container logs every call */
    fprintf(stderr, "[%s] %s %s: ", instance ? instance : "?",
            (unsigned)status <= fmi2Pending ? STATUS_NAMES[status] : "?", category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static int usage(const char *problem) {
    fprintf(stderr, "host: %s\nusage: host FMU_DIR MODEL_IDENTIFIER GUID STEPS STEP_SIZE "
                    "[-s VR=VALUE]... [-o NAME=VR]...\n", problem);
    return 2;
}

/* Resolve one fmi2 function by name; NULL (and a message) when the library lacks it. */
static void *resolve(void *library, const char *name) {
    void *symbol = dlsym(library, name);
    if (symbol == NULL) fprintf(stderr, "host: the FMU does not export %s\n", name);
    return symbol;
}

static int load(Fmu *fmu, const char *dir, const char *model_identifier) {
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, model_identifier);
    fmu->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (fmu->library == NULL) {
        fprintf(stderr, "host: cannot load %s: %s\n", path, dlerror());
        return 0;
    }
    fmu->instantiate = (fmi2InstantiateTYPE *)resolve(fmu->library, "fmi2Instantiate");
    fmu->freeInstance = (fmi2FreeInstanceTYPE *)resolve(fmu->library, "fmi2FreeInstance");
    fmu->setupExperiment = (fmi2SetupExperimentTYPE *)resolve(fmu->library, "fmi2SetupExperiment");
    fmu->enterInitializationMode =
        (fmi2EnterInitializationModeTYPE *)resolve(fmu->library, "fmi2EnterInitializationMode");
    fmu->exitInitializationMode =
        (fmi2ExitInitializationModeTYPE *)resolve(fmu->library, "fmi2ExitInitializationMode");
    fmu->terminate = (fmi2TerminateTYPE *)resolve(fmu->library, "fmi2Terminate");
    fmu->setReal = (fmi2SetRealTYPE *)resolve(fmu->library, "fmi2SetReal");
    fmu->getReal = (fmi2GetRealTYPE *)resolve(fmu->library, "fmi2GetReal");
    fmu->doStep = (fmi2DoStepTYPE *)resolve(fmu->library, "fmi2DoStep");
    return fmu->instantiate && fmu->freeInstance && fmu->setupExperiment &&
           fmu->enterInitializationMode && fmu->exitInitializationMode && fmu->terminate &&
           fmu->setReal && fmu->getReal && fmu->doStep;
}

/* file:// URI of DIR/resources, bytes outside RFC 3986's unreserved set and '/' percent-encoded. */
static void resource_uri_of(const char *dir, char *uri, size_t size) {
    static const char HEX[] = "0123456789ABCDEF";
    const char *p;
    size_t n = (size_t)snprintf(uri, size, "file://");
    for (p = dir; *p && n + 4 < size; p++) {
        unsigned char ch = (unsigned char)*p;
        if ((ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') ||
            strchr("-._~/", ch) != NULL) {
            uri[n++] = (char)ch;
        } else {
            uri[n++] = '%';
            uri[n++] = HEX[ch >> 4];
            uri[n++] = HEX[ch & 15];
        }
    }
    snprintf(uri + n, size - n, "/resources");
}

/* Parse "KEY=VALUE" with a numeric side; 1 on success. */
static int parse_set(const char *arg, fmi2ValueReference *vr, fmi2Real *value) {
    char *end;
    unsigned long number = strtoul(arg, &end, 10);
    if (end == arg || *end != '=') return 0;
    *vr = (fmi2ValueReference)number;
    *value = strtod(end + 1, &end);
    return end != arg && *end == '\0';
}

static int parse_out(const char *arg, const char **name, size_t *name_length, fmi2ValueReference *vr) {
    const char *equals = strrchr(arg, '=');
    char *end;
    if (equals == NULL || equals == arg) return 0;
    *name = arg;
    *name_length = (size_t)(equals - arg);
    *vr = (fmi2ValueReference)strtoul(equals + 1, &end, 10);
    return end != equals + 1 && *end == '\0';
}

/* 1 when the call succeeded (OK or Warning); otherwise names the call on stderr. */
static int ok(fmi2Status status, const char *call) {
    if (status > worst) worst = status;
    if (status <= fmi2Warning) return 1;
    fprintf(stderr, "host: %s returned fmi2%s\n", call,
            (unsigned)status <= fmi2Pending ? STATUS_NAMES[status] : "?");
    return 0;
}

static int print_row(Fmu *fmu, fmi2Component c, double time, const fmi2ValueReference *vrs, size_t n) {
    fmi2Real values[MAX_VARS];
    size_t i;
    if (n > 0 && !ok(fmu->getReal(c, vrs, n, values), "fmi2GetReal")) return 0;
    printf("%.17g", time);
    for (i = 0; i < n; i++) printf(",%.17g", values[i]);
    putchar('\n');
    return 1;
}

int main(int argc, char **argv) {
    fmi2ValueReference set_vrs[MAX_VARS], out_vrs[MAX_VARS];
    fmi2Real set_values[MAX_VARS];
    const char *out_names[MAX_VARS];
    size_t out_name_lengths[MAX_VARS], n_set = 0, n_out = 0, i;
    char resource_uri[3 * PATH_MAX + 32], real_dir[PATH_MAX];
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    Fmu fmu;
    fmi2Component c;
    long steps, k;
    double h, time = 0.0;
    char *end;
    int a, failed = 0;

    if (argc < 6) return usage("too few arguments");
    steps = strtol(argv[4], &end, 10);
    if (*end != '\0' || steps < 0) return usage("STEPS must be a whole number >= 0");
    h = strtod(argv[5], &end);
    if (*end != '\0' || !(h > 0.0)) return usage("STEP_SIZE must be a number > 0");
    for (a = 6; a < argc; a += 2) {
        if (a + 1 >= argc) return usage("an option without its value");
        if (strcmp(argv[a], "-s") == 0 && n_set < MAX_VARS) {
            if (!parse_set(argv[a + 1], &set_vrs[n_set], &set_values[n_set]))
                return usage("-s takes VR=VALUE (a number each)");
            n_set++;
        } else if (strcmp(argv[a], "-o") == 0 && n_out < MAX_VARS) {
            if (!parse_out(argv[a + 1], &out_names[n_out], &out_name_lengths[n_out], &out_vrs[n_out]))
                return usage("-o takes NAME=VR");
            n_out++;
        } else {
            return usage("unknown option, or more than 64 of one kind");
        }
    }
    if (realpath(argv[1], real_dir) == NULL) return usage("FMU_DIR does not exist");
    resource_uri_of(real_dir, resource_uri, sizeof resource_uri);

    memset(&fmu, 0, sizeof fmu);
    if (!load(&fmu, real_dir, argv[2])) {
        if (fmu.library) dlclose(fmu.library);
        return 1;
    }
    c = fmu.instantiate("instance", fmi2CoSimulation, argv[3], resource_uri, &callbacks, fmi2False, fmi2True);
    if (c == NULL) {
        fprintf(stderr, "host: fmi2Instantiate failed (the FMU's message, if any, is above)\n");
        dlclose(fmu.library);
        return 1;
    }
    for (i = 0; i < n_set && !failed; i++)
        failed = !ok(fmu.setReal(c, &set_vrs[i], 1, &set_values[i]), "fmi2SetReal");
    if (!failed) failed = !ok(fmu.setupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0),
                              "fmi2SetupExperiment");
    if (!failed) failed = !ok(fmu.enterInitializationMode(c), "fmi2EnterInitializationMode");
    if (!failed) failed = !ok(fmu.exitInitializationMode(c), "fmi2ExitInitializationMode");

    if (!failed) {
        printf("time");
        for (i = 0; i < n_out; i++) printf(",%.*s", (int)out_name_lengths[i], out_names[i]);
        putchar('\n');
        failed = !print_row(&fmu, c, time, out_vrs, n_out);
    }
    for (k = 0; k < steps && !failed; k++) {
        failed = !ok(fmu.doStep(c, time, h, fmi2True), "fmi2DoStep");
        time = (double)(k + 1) * h; /* no accumulated rounding over many steps */
        if (!failed) failed = !print_row(&fmu, c, time, out_vrs, n_out);
    }
    if (!failed) failed = !ok(fmu.terminate(c), "fmi2Terminate");
    /* After fmi2Fatal the instance must not be touched again (pythonfmu has released it). */
    if (worst != fmi2Fatal) fmu.freeInstance(c);
    dlclose(fmu.library);
    return failed ? 1 : 0;
}
