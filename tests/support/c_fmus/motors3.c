/*
 * Motors3: Motors (motors.c) as an FMI 3.0 FMU that gives its outputs' first derivatives: four DC
 * motors w' = -a w + K V with (K, a) = (660, 19.24) and V clamped to [0, 12] V, exact for V held
 * over a step (components/propulsion.py's motor_step in the same operations), and
 * fmi3GetOutputDerivatives of w1..w4 (maxOutputDerivativeOrder 1): -a w + K clamp(V) of the
 * inputs set last. No output depends directly on an input. AT_V1.., AT_W1.. and AT_W1_0.. are
 * consecutive.
 */
#include "model3.h"

#define ROTORS 4
#define K 660.0     /* input gain [rad/(s2.V)] */
#define A 19.24     /* pole [1/s] */
#define V_MAX 12.0  /* supply voltage [V] */

static double clamped(double V)
{
    return V < 0.0 ? 0.0 : (V > V_MAX ? V_MAX : V);
}

void model_start(Values *v)
{
    int i;
    for (i = 0; i < ROTORS; i++) v->float64[AT_W1 + i] = v->float64[AT_W1_0 + i];
}

void model_outputs(Values *v)
{
    (void)v;
}

double model_step(Values *v, double h, fmi3Boolean early_return_allowed, Ending *ending)
{
    int i;
    (void)early_return_allowed, (void)ending;
    for (i = 0; i < ROTORS; i++) {
        double w = v->float64[AT_W1 + i], w_ss = K * clamped(v->float64[AT_V1 + i]) / A;
        w = w_ss + (w - w_ss) * exp(-A * h);
        v->float64[AT_W1 + i] = w > 0.0 ? w : 0.0;
    }
    return v->time + h;
}

double model_derivative(const Values *v, size_t at, int order)
{
    size_t i = at - AT_W1;  /* the outputs are w1..w4 only */
    (void)order;             /* 1: the skeleton asks no other */
    return -A * v->float64[at] + K * clamped(v->float64[AT_V1 + i]);
}
