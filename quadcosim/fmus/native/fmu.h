/*
 * fmu.h: what the FMI 2.0 co-simulation glue (fmu.c) and a model's physics (propulsion.c,
 * rigid_body.c, controller.c) share. The glue implements every fmi2 function from the variable
 * table that build.py writes into model.h; a model implements the five functions declared at the
 * end of this file.
 *
 * The table gives, by value reference (Reals, then Integers, Booleans, Strings): names, kinds,
 * start values, the checks a set value must pass (the rule texts of the interface table), the
 * derivative orders, and the model's own constants and value reference groups VR_*.
 */

#ifndef QUADCOSIM_FMU_H
#define QUADCOSIM_FMU_H

#include <stddef.h>

#include "fmi2Functions.h"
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

/* States of the FMI 2.0 co-simulation state machine, as bits so that a call can allow several. */
typedef enum {
    MODE_INSTANTIATED = 1,
    MODE_INITIALIZATION = 2,
    MODE_STEP_COMPLETE = 4,
    MODE_TERMINATED = 8
} Mode;

typedef struct {
    fmi2CallbackFunctions functions;
    char *name;
    Mode mode;
    fmi2Boolean log[N_CATEGORIES]; /* which categories reach the logger */
    int stop_time_defined;
    double stop_time; /* [s] */
    ModelData data;
} Instance;

/* Sends a message to the logger when its category is on; returns `status`. */
fmi2Status report(const Instance *inst, fmi2Status status, Category category, const char *format, ...);

#define FAIL(inst, ...) report(inst, fmi2Error, LOG_STATUS_ERROR, __VA_ARGS__)
#define EVENT(inst, ...) (void)report(inst, fmi2OK, LOG_EVENTS, __VA_ARGS__)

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
