/*
 * model3.h: what the FMI 3.0 skeleton (fmi3_cosimulation.c) and a model (terminator3.c, types3.c)
 * share. variables.h is written by tests/support/c_fmus3.py from the model's table: MODEL_NAME,
 * MODEL_TOKEN, N_VARIABLES and the table VARIABLES (a variable's value reference is its index;
 * value reference 0 is the independent variable `time`), for each variable VR_<NAME> and
 * AT_<NAME> (where its first element is in the array of its type), the counts N_FLOAT32 ..
 * N_BINARY of the elements of each type, START_VALUES(v), which sets every start value, and
 * MAX_OUTPUT_DERIVATIVE_ORDER, the model's maxOutputDerivativeOrder.
 */
#ifndef MODEL3_H
#define MODEL3_H

#include <math.h>
#include <string.h>

#include "fmi3Functions.h"

/* The FMI 3.0 value types; an Enumeration is an Int64 here (fmi3GetInt64 and fmi3SetInt64). */
typedef enum {
    T_FLOAT32, T_FLOAT64, T_INT8, T_UINT8, T_INT16, T_UINT16, T_INT32, T_UINT32, T_INT64, T_UINT64,
    T_BOOLEAN, T_STRING, T_BINARY
} Type;

/* What may set a variable, and when (FMI 3.0 causality and variability). */
typedef enum { KIND_INDEPENDENT, KIND_INPUT, KIND_OUTPUT, KIND_FIXED_PARAMETER, KIND_TUNABLE_PARAMETER } Kind;

/* One variable: its name, type, kind, first element in its type's array, number of elements (1
   for a scalar) and valid range (Floats and integers: what a double holds exactly, at most
   32 bits; a 64-bit integer has -INFINITY..INFINITY, its type's own range). */
typedef struct {
    const char *name;
    Type type;
    Kind kind;
    size_t at, size;
    double min, max;
} Variable;

/* Room for a String value, its final '\0' included, and for a Binary value. */
#define TEXT_SIZE 128

typedef struct {
    size_t size;
    fmi3Byte bytes[TEXT_SIZE];
} Bytes;

#include "variables.h"

/* Every value of an instance. Each array has one element more than the model has values of its
   type, so that it is a valid C array when there are none. */
typedef struct {
    double time;  /* the current communication point [s] */
    fmi3Float32 float32[N_FLOAT32 + 1];
    fmi3Float64 float64[N_FLOAT64 + 1];
    fmi3Int8 int8[N_INT8 + 1];
    fmi3UInt8 uint8[N_UINT8 + 1];
    fmi3Int16 int16[N_INT16 + 1];
    fmi3UInt16 uint16[N_UINT16 + 1];
    fmi3Int32 int32[N_INT32 + 1];
    fmi3UInt32 uint32[N_UINT32 + 1];
    fmi3Int64 int64[N_INT64 + 1];
    fmi3UInt64 uint64[N_UINT64 + 1];
    fmi3Boolean boolean[N_BOOLEAN + 1];
    char string[N_STRING + 1][TEXT_SIZE];
    Bytes binary[N_BINARY + 1];
} Values;

/* How a step ended: the model went on; it wants the simulation to end (terminateSimulation); it
   could not go on (fmi3Discard with terminateSimulation); it returned early without ending. */
typedef enum { GO_ON, TERMINATE, DISCARD, RETURN_EARLY } Ending;

/* The model's part. The skeleton checks every value against the table before a model sees it. */

/* The outputs that are states, from the parameters: in initialization mode, after every set. */
void model_start(Values *v);

/* The other outputs, from the inputs, the states and v->time: after every change of them. */
void model_outputs(Values *v);

/* Advances the states from v->time by h > 0 [s] with the inputs held; returns the time reached
   (v->time + h unless the step ended otherwise) and says how it ended in *ending. */
double model_step(Values *v, double h, fmi3Boolean early_return_allowed, Ending *ending);

#if MAX_OUTPUT_DERIVATIVE_ORDER > 0
/* The time derivative of order 1 .. MAX_OUTPUT_DERIVATIVE_ORDER of the Float64 output element
   v->float64[at] now, for fmi3GetOutputDerivatives. */
double model_derivative(const Values *v, size_t at, int order);
#endif

#endif
