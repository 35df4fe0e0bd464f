/*
 * Ramp: y = a + b t (its derivative b), and z' = u from z(0) = 0, integrated exactly over a step
 * whether u is held or given as a ramp (fmi2SetRealInputDerivatives): z += u h + rate h^2 / 2.
 * A master that passes y through a connection as a ramp gives z exactly, whatever the step.
 */
#include "model.h"

void model_start(Values *v)
{
    v->real[VR_Z] = 0.0;
}

void model_outputs(Values *v)
{
    v->real[VR_Y] = v->real[VR_A] + v->real[VR_B] * v->time;
}

double model_step(Values *v, double h)
{
    v->real[VR_Z] += v->real[VR_U] * h + 0.5 * v->rate[VR_U] * h * h;
    return v->time + h;
}

double model_output_derivative(const Values *v, fmi2ValueReference vr)
{
    return vr == VR_Y ? v->real[VR_B] : v->real[VR_U];  /* z's: u as last set (exact while u is held) */
}
