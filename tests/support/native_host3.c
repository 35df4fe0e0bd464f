/*
 * native_host3: loads native FMI 3.0 co-simulation FMUs and runs each through its whole life
 * several times in one process, for valgrind (tests/fmus/test_native_fmi3.py); the FMI 3.0
 * counterpart of native_host.c.
 *
 *     native_host3 ROUNDS LIBRARY TOKEN [LIBRARY TOKEN ...]
 *
 * Per FMU and round: dlopen; instantiate; initialize; a refused value (NaN into value reference
 * 0, a Float64 input of every native FMU); 100 steps; output derivatives of none; a state saved,
 * steps, restored, serialized and deserialized; time and an input read; terminate, free, dlclose.
 * Exit status 0 when every call answered as expected.
 */

#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi3Functions.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env, (void)status, (void)category, (void)message;
}

#define LOAD(type, name) type name = (type)dlsym(library, #name); if (name == NULL) return fail(#name)

static int fail(const char *what)
{
    fprintf(stderr, "native_host3: %s failed\n", what);
    return 1;
}

static int run(const char *path, const char *token)
{
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    fmi3ValueReference vr0 = 0;
    fmi3Float64 nan = NAN, value, h = 0.001, t = 0.0, last;
    fmi3Boolean event, terminate, early;
    fmi3FMUState state = NULL, restored = NULL;
    fmi3Byte *bytes;
    size_t size = 0;
    fmi3Instance c;
    int k;
    if (library == NULL) return fail(dlerror());
    {
        LOAD(fmi3InstantiateCoSimulationTYPE *, fmi3InstantiateCoSimulation);
        LOAD(fmi3EnterInitializationModeTYPE *, fmi3EnterInitializationMode);
        LOAD(fmi3ExitInitializationModeTYPE *, fmi3ExitInitializationMode);
        LOAD(fmi3SetFloat64TYPE *, fmi3SetFloat64);
        LOAD(fmi3GetFloat64TYPE *, fmi3GetFloat64);
        LOAD(fmi3DoStepTYPE *, fmi3DoStep);
        LOAD(fmi3GetFMUStateTYPE *, fmi3GetFMUState);
        LOAD(fmi3SetFMUStateTYPE *, fmi3SetFMUState);
        LOAD(fmi3FreeFMUStateTYPE *, fmi3FreeFMUState);
        LOAD(fmi3SerializedFMUStateSizeTYPE *, fmi3SerializedFMUStateSize);
        LOAD(fmi3SerializeFMUStateTYPE *, fmi3SerializeFMUState);
        LOAD(fmi3DeserializeFMUStateTYPE *, fmi3DeserializeFMUState);
        LOAD(fmi3TerminateTYPE *, fmi3Terminate);
        LOAD(fmi3FreeInstanceTYPE *, fmi3FreeInstance);
        c = fmi3InstantiateCoSimulation("host", token, "", fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0,
                                        NULL, logger, NULL);
        if (c == NULL) return fail("fmi3InstantiateCoSimulation");
        if (fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) != fmi3OK
            || fmi3ExitInitializationMode(c) != fmi3OK) {
            return fail("initialization");
        }
        if (fmi3SetFloat64(c, &vr0, 1, &nan, 1) != fmi3Error) return fail("refusing NaN");
        for (k = 0; k < 100; k++, t += h) {
            if (fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &last) != fmi3OK) return fail("fmi3DoStep");
        }
        if (fmi3GetFMUState(c, &state) != fmi3OK) return fail("fmi3GetFMUState");
        for (k = 0; k < 10; k++) {
            if (fmi3DoStep(c, last, h, fmi3True, &event, &terminate, &early, &last) != fmi3OK) {
                return fail("fmi3DoStep after the save");
            }
        }
        if (fmi3SetFMUState(c, state) != fmi3OK || fmi3SerializedFMUStateSize(c, state, &size) != fmi3OK) {
            return fail("restoring the state");
        }
        bytes = malloc(size);
        if (bytes == NULL || fmi3SerializeFMUState(c, state, bytes, size) != fmi3OK
            || fmi3DeserializeFMUState(c, bytes, size, &restored) != fmi3OK
            || fmi3SetFMUState(c, restored) != fmi3OK) {
            return fail("serializing the state");
        }
        free(bytes);
        if (fmi3FreeFMUState(c, &state) != fmi3OK || fmi3FreeFMUState(c, &restored) != fmi3OK) {
            return fail("fmi3FreeFMUState");
        }
        if (fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &last) != fmi3OK
            || fmi3GetFloat64(c, &vr0, 1, &value, 1) != fmi3OK) {
            return fail("stepping the restored state");
        }
        if (fmi3Terminate(c) != fmi3OK) return fail("fmi3Terminate");
        fmi3FreeInstance(c);
    }
    return dlclose(library) == 0 ? 0 : fail("dlclose");
}

int main(int argc, char **argv)
{
    int rounds, round, k;
    if (argc < 4 || argc % 2 != 0) {
        fprintf(stderr, "usage: native_host3 ROUNDS LIBRARY TOKEN [LIBRARY TOKEN ...]\n");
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
