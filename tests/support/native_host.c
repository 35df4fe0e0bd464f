/*
 * native_host: loads native FMI 2.0 co-simulation FMUs and runs each through its whole life
 * several times in one process, for valgrind (tests/fmus/test_native_sources.py).
 *
 *     native_host ROUNDS LIBRARY GUID [LIBRARY GUID ...]
 *
 * Per FMU and round: dlopen; instantiate; set up, initialize; a refused value (NaN into value
 * reference 0, a Real input of every native FMU) with its logged message; 100 steps with an
 * input rate; a state saved, steps, restored, serialized and deserialized; outputs read;
 * terminate, free, dlclose. Exit status 0 when every call answered as expected.
 */

#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env, (void)name, (void)status, (void)category, (void)message;
}

#define LOAD(type, name) type name = (type)dlsym(library, #name); if (name == NULL) return fail(#name)

static int fail(const char *what)
{
    fprintf(stderr, "native_host: %s failed\n", what);
    return 1;
}

static int run(const char *path, const char *guid)
{
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference vr0 = 0;
    fmi2Integer order = 1;
    fmi2Real nan = NAN, value, rate = 0.5, h = 0.001, t = 0.0;
    fmi2FMUstate state = NULL, restored = NULL;
    fmi2Byte *bytes;
    size_t size = 0;
    fmi2Component c;
    int k;
    if (library == NULL) return fail(dlerror());
    {
        LOAD(fmi2InstantiateTYPE *, fmi2Instantiate);
        LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment);
        LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode);
        LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode);
        LOAD(fmi2SetRealTYPE *, fmi2SetReal);
        LOAD(fmi2GetRealTYPE *, fmi2GetReal);
        LOAD(fmi2SetRealInputDerivativesTYPE *, fmi2SetRealInputDerivatives);
        LOAD(fmi2DoStepTYPE *, fmi2DoStep);
        LOAD(fmi2GetFMUstateTYPE *, fmi2GetFMUstate);
        LOAD(fmi2SetFMUstateTYPE *, fmi2SetFMUstate);
        LOAD(fmi2FreeFMUstateTYPE *, fmi2FreeFMUstate);
        LOAD(fmi2SerializedFMUstateSizeTYPE *, fmi2SerializedFMUstateSize);
        LOAD(fmi2SerializeFMUstateTYPE *, fmi2SerializeFMUstate);
        LOAD(fmi2DeSerializeFMUstateTYPE *, fmi2DeSerializeFMUstate);
        LOAD(fmi2TerminateTYPE *, fmi2Terminate);
        LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance);
        c = fmi2Instantiate("host", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2True);
        if (c == NULL) return fail("fmi2Instantiate");
        if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK
            || fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK) {
            return fail("initialization");
        }
        if (fmi2SetReal(c, &vr0, 1, &nan) != fmi2Error) return fail("refusing NaN");
        if (fmi2SetRealInputDerivatives(c, &vr0, 1, &order, &rate) != fmi2OK) return fail("a rate");
        for (k = 0; k < 100; k++, t += h) {
            if (fmi2DoStep(c, t, h, fmi2True) != fmi2OK) return fail("fmi2DoStep");
        }
        if (fmi2GetFMUstate(c, &state) != fmi2OK) return fail("fmi2GetFMUstate");
        for (k = 0; k < 10; k++) {
            if (fmi2DoStep(c, t + k * h, h, fmi2True) != fmi2OK) return fail("fmi2DoStep after the save");
        }
        if (fmi2SetFMUstate(c, state) != fmi2OK || fmi2SerializedFMUstateSize(c, state, &size) != fmi2OK) {
            return fail("restoring the state");
        }
        bytes = malloc(size);
        if (bytes == NULL || fmi2SerializeFMUstate(c, state, bytes, size) != fmi2OK
            || fmi2DeSerializeFMUstate(c, bytes, size, &restored) != fmi2OK
            || fmi2SetFMUstate(c, restored) != fmi2OK) {
            return fail("serializing the state");
        }
        free(bytes);
        if (fmi2FreeFMUstate(c, &state) != fmi2OK || fmi2FreeFMUstate(c, &restored) != fmi2OK) {
            return fail("fmi2FreeFMUstate");
        }
        if (fmi2DoStep(c, t, h, fmi2True) != fmi2OK || fmi2GetReal(c, &vr0, 1, &value) != fmi2OK) {
            return fail("stepping the restored state");
        }
        if (fmi2Terminate(c) != fmi2OK) return fail("fmi2Terminate");
        fmi2FreeInstance(c);
    }
    return dlclose(library) == 0 ? 0 : fail("dlclose");
}

int main(int argc, char **argv)
{
    int rounds, round, k;
    if (argc < 4 || argc % 2 != 0) {
        fprintf(stderr, "usage: native_host ROUNDS LIBRARY GUID [LIBRARY GUID ...]\n");
        return 2;
    }
    rounds = atoi(argv[1]);
    for (round = 0; round < rounds; round++) {
        for (k = 2; k + 1 < argc; k += 2) {
            if (run(argv[k], argv[k + 1]) != 0) return 1;
        }
    }
    return 0;
}
