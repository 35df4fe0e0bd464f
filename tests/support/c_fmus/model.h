/*
 * model.h: what the FMI 2.0 skeleton (fmi2_cosimulation.c) and a model (terminator.c, types.c,
 * motors.c) share. variables.h is written by tests/support/c_fmus.py from the model's table: the
 * counts N_REALS, N_INTEGERS, N_BOOLEANS, N_STRINGS, a VR_<NAME> for each variable (value
 * references count from 0 within each base type; an Enumeration is an Integer), MODEL_NAME,
 * MODEL_GUID, MAX_OUTPUT_DERIVATIVE_ORDER (0 or 1; with 1 the model takes input ramps,
 * canInterpolateInputs, and gives model_output_derivative), and the tables REALS, INTEGERS, BOOLEANS, STRINGS.
 */
#ifndef MODEL_H
#define MODEL_H

#include <math.h>

#include "fmi2Functions.h"

/* What may set a variable, and when (FMI 2.0 causality and variability). */
typedef enum { KIND_INPUT, KIND_OUTPUT, KIND_FIXED_PARAMETER, KIND_TUNABLE_PARAMETER } Kind;

/* One variable: its name, kind, valid range (Real and Integer) and start value. */
typedef struct {
    const char *name;
    Kind kind;
    double min, max;
    double start;       /* Real, Integer and Boolean (0 or 1) */
    const char *text;   /* String */
} Variable;

/* Room for a String value, its final '\0' included. */
#define TEXT_SIZE 128

#include "variables.h"

/* Every value of an instance. Each array has one element more than the model has variables of
   its type, so that it is a valid C array when there are none. */
typedef struct {
    double time;  /* the current communication point [s] */
    fmi2Real real[N_REALS + 1];
    fmi2Real rate[N_REALS + 1];  /* an input's first time derivative over the next step */
    fmi2Integer integer[N_INTEGERS + 1];
    fmi2Boolean boolean[N_BOOLEANS + 1];
    char string[N_STRINGS + 1][TEXT_SIZE];
} Values;

/* The model's part. The skeleton checks every value against the tables before a model sees it. */

/* The outputs that are states, from the parameters: in initialization mode, after every set. */
void model_start(Values *v);

/* The other outputs, from the inputs, the states and v->time: after every change of them. */
void model_outputs(Values *v);

/* Advances the states from v->time by h > 0 [s] with the inputs held (or, for a model with
   derivatives, as ramps of slope v->rate); returns the time reached: v->time + h, or less when the
   model ends the simulation there. */
double model_step(Values *v, double h);

#if MAX_OUTPUT_DERIVATIVE_ORDER > 0
/* The first time derivative of the Real output `vr` at v->time. */
double model_output_derivative(const Values *v, fmi2ValueReference vr);
#endif

#endif
