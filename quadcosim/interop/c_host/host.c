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
#include "command_line.h"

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
    if (n > 0 && !ok(fmu->getReal(c, vrs, n, values), "fmi2GetReal")) return 0;
    print_values(time, values, n);
    return 1;
}

int main(int argc, char **argv) {
    char resource_uri[3 * PATH_MAX + 32];
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    Command command;
    Fmu fmu;
    fmi2Component c;
    long k;
    double time = 0.0;
    size_t i;
    int failed = 0, bad = parse_command(argc, argv, &command);

    if (bad) return bad;
    resource_uri_of(command.dir, resource_uri, sizeof resource_uri);

    memset(&fmu, 0, sizeof fmu);
    if (!load(&fmu, command.dir, command.model_identifier)) {
        if (fmu.library) dlclose(fmu.library);
        return 1;
    }
    c = fmu.instantiate("instance", fmi2CoSimulation, command.guid, resource_uri, &callbacks, fmi2False, fmi2True);
    if (c == NULL) {
        fprintf(stderr, "host: fmi2Instantiate failed (the FMU's message, if any, is above)\n");
        dlclose(fmu.library);
        return 1;
    }
    for (i = 0; i < command.n_set && !failed; i++)
        failed = !ok(fmu.setReal(c, &command.set_vrs[i], 1, &command.set_values[i]), "fmi2SetReal");
    if (!failed) failed = !ok(fmu.setupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0),
                              "fmi2SetupExperiment");
    if (!failed) failed = !ok(fmu.enterInitializationMode(c), "fmi2EnterInitializationMode");
    if (!failed) failed = !ok(fmu.exitInitializationMode(c), "fmi2ExitInitializationMode");

    if (!failed) {
        print_header(&command);
        failed = !print_row(&fmu, c, time, command.out_vrs, command.n_out);
    }
    for (k = 0; k < command.steps && !failed; k++) {
        failed = !ok(fmu.doStep(c, time, command.step_size, fmi2True), "fmi2DoStep");
        time = (double)(k + 1) * command.step_size; /* no accumulated rounding over many steps */
        if (!failed) failed = !print_row(&fmu, c, time, command.out_vrs, command.n_out);
    }
    if (!failed) failed = !ok(fmu.terminate(c), "fmi2Terminate");
    /* After fmi2Fatal the instance must not be touched again (pythonfmu has released it). */
    if (worst != fmi2Fatal) fmu.freeInstance(c);
    dlclose(fmu.library);
    return failed ? 1 : 0;
}
