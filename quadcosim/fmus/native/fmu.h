/*
 * fmu.h: what the version-neutral core of the FMI glue (core.c), its front ends (fmi2.c: the
 * FMI 2.0 API; fmi3.c: the FMI 3.0 API) and a model's physics (propulsion.c, rigid_body.c,
 * controller.c) share. The core implements the co-simulation from the variable table that build.py
 * writes into model.h: instance data, checks, state, stepping through the model's functions. A
 * front end implements the three host_* functions and MODE_NAMES, and each FMI function as a call
 * of the core; a model implements the five functions declared at the end of this file.
 *
 * The table gives, by value reference (Reals, then Integers, Booleans, Strings): names, kinds,
 * start values, the checks a set value must pass (the rule texts of the interface table), the
 * derivative orders, and the model's own constants and value reference groups VR_*.
 */

#ifndef QUADCOSIM_FMU_H
#define QUADCOSIM_FMU_H

#include <stddef.h>

#include "model.h"

/* Everything an FMU state holds: the clock, every variable, the input rates, the model's own state. */
typedef struct {
    double time;                                           /* current communication point [s] */
    double real[N_REALS];                                  /* Real variables by value reference */
    int integer[N_INTEGERS > 0 ? N_INTEGERS : 1];          /* Integers by vr - VR_FIRST_INTEGER */
    int boolean[N_BOOLEANS > 0 ? N_BOOLEANS : 1];          /* Booleans (0 or 1) by vr - VR_FIRST_BOOLEAN */
    int string[N_STRINGS > 0 ? N_STRINGS : 1];             /* Strings: index of the choice, by vr - VR_FIRST_STRING */
    double rate[N_REALS];                                  /* rates of the interpolated inputs [unit/s], else 0 */
    double extra[N_EXTRA > 0 ? N_EXTRA : 1];               /* the model's own state (see its .c file) */
} ModelData;

#define INTEGER(data, vr) ((data)->integer[(vr) - VR_FIRST_INTEGER])
#define BOOLEAN(data, vr) ((data)->boolean[(vr) - VR_FIRST_BOOLEAN])
#define STRING(data, vr) ((data)->string[(vr) - VR_FIRST_STRING])

/* The status of a call: the values of fmi2Status and fmi3Status of the same meaning. */
typedef enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_DISCARD = 2, STATUS_ERROR = 3 } Status;

/* The states of the co-simulation state machine, as bits so that a call can allow several
   (FMI 3.0 calls StepComplete StepMode). */
typedef enum {
    MODE_INSTANTIATED = 1,
    MODE_INITIALIZATION = 2,
    MODE_STEP_COMPLETE = 4,
    MODE_TERMINATED = 8
} Mode;

#define N_MODES 4
#define ANY_MODE (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_TERMINATED)

/* One instance, the first member of the front end's own (which adds the host's callbacks). */
typedef struct {
    char *name;
    Mode mode;
    int log[N_CATEGORIES]; /* which categories reach the logger */
    int stop_time_defined;
    double stop_time; /* [s] */
    ModelData data;
} Instance;

/* The value references of one FMI type. */
typedef struct {
    unsigned first;
    unsigned count;
    const char *name;
} TypeRange;
extern const TypeRange REALS, INTEGERS, BOOLEANS, STRINGS;

/* Sends a message to the logger when its category is on; returns `status`. */
Status report(const Instance *inst, Status status, Category category, const char *format, ...);

#define FAIL(inst, ...) report(inst, STATUS_ERROR, LOG_STATUS_ERROR, __VA_ARGS__)
#define EVENT(inst, ...) (void)report(inst, STATUS_OK, LOG_EVENTS, __VA_ARGS__)

/* ------------------------------------------------------------ what each front end implements */

/* The names of the modes in the front end's FMI version, by bit number. */
extern const char *const MODE_NAMES[N_MODES];

/* Passes `message` (plain text) to the host's logger. */
void host_log(const Instance *inst, Status status, const char *category, const char *message);

/* `size` bytes of zeroed memory from the host, or NULL; and their release. */
void *host_allocate(const Instance *inst, size_t size);
void host_free(const Instance *inst, void *memory);

/* ------------------------------------------------------------ what the core gives the front ends
   Each takes the name of the FMI function it serves (for messages). A function returning int gives
   1 when the call may go on, else 0 after logging why. */

int core_allowed(const Instance *inst, const char *function, unsigned modes);
void core_reset(Instance *inst); /* start values, time 0, state Instantiated */
/* Checks the GUID (instantiation token) `token` the host passed as `argument`. */
int core_check_token(Instance *inst, const char *function, const char *argument, const char *token);
Status core_set_debug_logging(Instance *inst, const char *function, int on, size_t n,
                              const char *const categories[]);
Status core_setup(Instance *inst, const char *function, double start_time, int stop_time_defined,
                  double stop_time);
Status core_enter_initialization(Instance *inst, const char *function);
Status core_exit_initialization(Instance *inst, const char *function);
Status core_terminate(Instance *inst, const char *function);
Status core_reset_call(Instance *inst, const char *function);

/* Checks a get of nvr variables of `type` into `value` (then the front end copies them). */
int core_check_get(const Instance *inst, const char *function, const unsigned vr[], size_t nvr,
                   const void *value, TypeRange type);
/* Checks that nvr variables of `type` may be set now (values not checked). */
int core_check_set(const Instance *inst, const char *function, const unsigned vr[], size_t nvr,
                   const void *value, TypeRange type);
/* After a successful set: the outputs follow when they must. */
void core_after_set(Instance *inst);
/* Sets, all values checked first: nothing changes when one is refused. */
Status core_set_real(Instance *inst, const char *function, const unsigned vr[], size_t nvr, const double value[]);
Status core_set_integer(Instance *inst, const char *function, const unsigned vr[], size_t nvr, const int value[]);
Status core_set_string(Instance *inst, const char *function, const unsigned vr[], size_t nvr,
                       const char *const value[]);
const char *core_string(const Instance *inst, unsigned vr); /* the value of String vr */

Status core_set_input_derivatives(Instance *inst, const char *function, const unsigned vr[], size_t nvr,
                                  const int order[], const double value[]);
Status core_get_output_derivatives(const Instance *inst, const char *function, const unsigned vr[], size_t nvr,
                                   const int order[], double value[]);

Status core_get_state(Instance *inst, const char *function, void **state);
Status core_set_state(Instance *inst, const char *function, const void *state);
Status core_free_state(Instance *inst, const char *function, void **state);
Status core_state_size(const Instance *inst, const char *function, size_t *size);
Status core_serialize(const Instance *inst, const char *function, const void *state, void *bytes, size_t size);
Status core_deserialize(Instance *inst, const char *function, const void *bytes, size_t size, void **state);

Status core_do_step(Instance *inst, const char *function, double t, double h);

/* ---------------------------------------------------------- what each model implements */

/* The model's own state (`extra`) at the start, after the glue has set every start value. */
void model_reset(ModelData *d);

/* The outputs from the parameters and inputs, without advancing time: before the first step after
   every set (and, with FEEDTHROUGH, after every set and step). */
void model_evaluate(ModelData *d);

/* One communication step of h [s]: the state, the outputs, and the interpolated inputs along
   their ramps (d->rate). May log events. */
void model_step(Instance *inst, double h);

/* The time derivative now of every output with derivatives, into der[vr] [unit/s]. */
void model_output_derivatives(const ModelData *d, double der[N_REALS]);

/* Why the values of `d` do not fit together (checked at the end of initialization and on
   deserialization, after each value's own check), written into `text`; 0 when they do. */
int model_problem(const ModelData *d, char *text, size_t size);

#endif
