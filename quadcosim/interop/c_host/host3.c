/* A minimal FMI 3.0 co-simulation host in C, the twin of host.c (FMI 2.0).
 *
 * usage: host3 FMU_DIR MODEL_IDENTIFIER INSTANTIATION_TOKEN STEPS STEP_SIZE [-s VR=VALUE]... [-o NAME=VR]...
 *
 * FMU_DIR is an extracted FMU. The host dlopens FMU_DIR/binaries/x86_64-linux/MODEL_IDENTIFIER.so,
 * instantiates it for co-simulation (resource path FMU_DIR/resources/, logging on, no event mode,
 * no early return; warnings and errors go to stderr), sets each Float64 `-s VR=VALUE` before
 * initialization (inputs and parameters), steps STEPS times by STEP_SIZE [s] from t = 0, and prints
 * CSV to stdout: a header `time,NAME,...` and one row per communication point (t = 0 included) with
 * the Float64s `-o NAME=VR`, in %.17g. A step that asks to terminate the simulation ends the run.
 *
 * Exit status: 0 done, 1 the FMU failed (message on stderr), 2 bad command line.
 */
#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"
#include "command_line.h"

#define FUNCTIONS(X)                                                                                    \
    X(fmi3InstantiateCoSimulation) X(fmi3FreeInstance) X(fmi3EnterInitializationMode)                  \
    X(fmi3ExitInitializationMode) X(fmi3Terminate) X(fmi3SetFloat64) X(fmi3GetFloat64) X(fmi3DoStep)

typedef struct {
    void *library;
#define FIELD(name) name##TYPE *name;
    FUNCTIONS(FIELD)
#undef FIELD
} Fmu;

static const char *STATUS_NAMES[] = {"OK", "Warning", "Discard", "Error", "Fatal"};
static fmi3Status worst = fmi3OK; /* the worst status any call returned */

static const char *status_name(fmi3Status status) {
    return (unsigned)status <= fmi3Fatal ? STATUS_NAMES[status] : "?";
}

/* FMI 3.0's logger has no instance name: the host's one instance is "instance". */
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    if (status == fmi3OK) return; /* warnings and errors only */
    fprintf(stderr, "[instance] %s %s: %s\n", status_name(status), category ? category : "",
            message ? message : "");
}

static int load(Fmu *fmu, const char *dir, const char *model_identifier) {
    char path[PATH_MAX + 64];
    int all = 1;
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", dir, model_identifier);
    fmu->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (fmu->library == NULL) {
        fprintf(stderr, "host: cannot load %s: %s\n", path, dlerror());
        return 0;
    }
#define RESOLVE(name) all &= (fmu->name = (name##TYPE *)resolve(fmu->library, #name)) != NULL;
    FUNCTIONS(RESOLVE)
#undef RESOLVE
    return all;
}

/* 1 when the call succeeded (OK or Warning); otherwise names the call on stderr. */
static int ok(fmi3Status status, const char *call) {
    if (status > worst) worst = status;
    if (status <= fmi3Warning) return 1;
    fprintf(stderr, "host: %s returned fmi3%s\n", call, status_name(status));
    return 0;
}

static int print_row(Fmu *fmu, fmi3Instance c, double time, const fmi3ValueReference *vrs, size_t n) {
    fmi3Float64 values[MAX_VARS];
    if (n > 0 && !ok(fmu->fmi3GetFloat64(c, vrs, n, values, n), "fmi3GetFloat64")) return 0;
    print_values(time, values, n);
    return 1;
}

int main(int argc, char **argv) {
    char resources[PATH_MAX + 16];
    Command command;
    Fmu fmu;
    fmi3Instance c;
    fmi3Boolean event_handling_needed, terminate = fmi3False, early_return;
    fmi3Float64 last_successful_time;
    long k;
    double time = 0.0;
    size_t i;
    int failed = 0, bad = parse_command(argc, argv, &command);

    if (bad) return bad;
    snprintf(resources, sizeof resources, "%s/resources/", command.dir);
    memset(&fmu, 0, sizeof fmu);
    if (!load(&fmu, command.dir, command.model_identifier)) {
        if (fmu.library) dlclose(fmu.library);
        return 1;
    }
    c = fmu.fmi3InstantiateCoSimulation("instance", command.guid, resources, fmi3False, fmi3True, fmi3False,
                                        fmi3False, NULL, 0, NULL, logger, NULL);
    if (c == NULL) {
        fprintf(stderr, "host: fmi3InstantiateCoSimulation failed (the FMU's message, if any, is above)\n");
        dlclose(fmu.library);
        return 1;
    }
    for (i = 0; i < command.n_set && !failed; i++)
        failed = !ok(fmu.fmi3SetFloat64(c, &command.set_vrs[i], 1, &command.set_values[i], 1), "fmi3SetFloat64");
    if (!failed) failed = !ok(fmu.fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0),
                              "fmi3EnterInitializationMode");
    if (!failed) failed = !ok(fmu.fmi3ExitInitializationMode(c), "fmi3ExitInitializationMode");

    if (!failed) {
        print_header(&command);
        failed = !print_row(&fmu, c, time, command.out_vrs, command.n_out);
    }
    for (k = 0; k < command.steps && !failed && !terminate; k++) {
        failed = !ok(fmu.fmi3DoStep(c, time, command.step_size, fmi3True, &event_handling_needed, &terminate,
                                    &early_return, &last_successful_time),
                     "fmi3DoStep");
        time = (double)(k + 1) * command.step_size; /* no accumulated rounding over many steps */
        if (!failed) failed = !print_row(&fmu, c, time, command.out_vrs, command.n_out);
    }
    if (!failed) failed = !ok(fmu.fmi3Terminate(c), "fmi3Terminate");
    /* After fmi3Fatal the instance must not be touched again. */
    if (worst != fmi3Fatal) fmu.fmi3FreeInstance(c);
    dlclose(fmu.library);
    return failed ? 1 : 0;
}
