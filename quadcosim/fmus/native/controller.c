/*
 * ControllerNative: the PD attitude controller of quadcosim with the voltage mixing, as a native
 * FMI 2.0 co-simulation FMU, the twin of the pythonfmu Controller FMU (docs/fmu-variables.md,
 * section Controller).
 *
 * U1 = k (Kp1 (phi_ref - phi) - Kd1 phi_dot) + U1_ff, likewise U2 on theta and U3 on psi, k the
 * factor from radians to angle_unit; U4 = U4_trim + U4_ff; V = mix(U) clamped to [0, V_max]; the
 * phase is phase_cmd, or follows the references and offsets. U4_trim is a parameter: its start
 * value is 4 x the hover voltage of quadcosim/components/trim.py, computed by build.py, so the C
 * code needs no trim. The outputs depend directly on the inputs (FEEDTHROUGH): they are evaluated
 * after every set and every step. Given their rates (fmi2SetRealInputDerivatives, order 1) the
 * inputs move along their ramps over a step; fmi2GetRealOutputDerivatives (order 1) gives the
 * rates of V1..V4 and U1..U4.
 *
 * Every function follows its namesake in quadcosim/components/controller.py (and the slave
 * quadcosim/fmus/slaves/controller.py) operation for operation, in the same order.
 *
 * The FMI functions are core.c's, from the variable table build.py writes into model.h.
 */

#include "fmu.h"

/* The inputs in the order of Controller.outputs' arguments: consecutive from VR_PHI. */
#define N_INPUTS 9
#define INPUT(d, k) ((d)->real[VR_PHI + (k)])
typedef char inputs_are_consecutive[VR_PSI_REF - VR_PHI == N_INPUTS - 1 ? 1 : -1];
/* So are the outputs V1..V4 and U1..U4. */
typedef char outputs_are_consecutive[VR_V4 - VR_V1 == 3 && VR_U4 - VR_U1 == 3 ? 1 : -1];

/* Controller.virtual_inputs: U1..U4 [V] of the inputs `in` (N_INPUTS, in their order). */
static void virtual_inputs(const ModelData *d, const double in[N_INPUTS], double U[4])
{
    const double *v = d->real;
    double k = ANGLE_FACTOR[STRING(d, VR_ANGLE_UNIT)];
    U[0] = k * (v[VR_KP1] * (in[6] - in[0]) - v[VR_KD1] * in[3]) + v[VR_U_FF];
    U[1] = k * (v[VR_KP2] * (in[7] - in[1]) - v[VR_KD2] * in[4]) + v[VR_U_FF + 1];
    U[2] = k * (v[VR_KP3] * (in[8] - in[2]) - v[VR_KD3] * in[5]) + v[VR_U_FF + 2];
    U[3] = v[VR_U4_TRIM] + v[VR_U_FF + 3];
}

/* mix: the motor voltages V1..V4 [V] of the virtual inputs, before clamping. */
static void mix(const double U[4], double V[4])
{
    V[0] = (U[3] + 2.0 * U[0] + U[2]) / 4.0;
    V[1] = (U[3] - 2.0 * U[1] - U[2]) / 4.0;
    V[2] = (U[3] - 2.0 * U[0] + U[2]) / 4.0;
    V[3] = (U[3] + 2.0 * U[1] - U[2]) / 4.0;
}

/* clamp_voltage of components/propulsion.py: V clamped to [0, V_max] [V]. */
static double clamp_voltage(double V, double V_max)
{
    return V < 0.0 ? 0.0 : (V > V_max ? V_max : V);
}

/* voltage_rate of components/propulsion.py: the rate of clamp(V + dV t) at t = 0+ [V/s]. */
static double voltage_rate(double V, double dV, double V_max)
{
    if (V < 0.0 || V > V_max || (V == 0.0 && dV < 0.0) || (V == V_max && dV > 0.0)) return 0.0;
    return dV;
}

/* Controller.phase: phase_cmd, or the movement phase of the references and offsets. */
static int phase(const ModelData *d)
{
    const double *v = d->real, *U_ff = &d->real[VR_U_FF];
    if (INTEGER(d, VR_PHASE_CMD) != 0) return INTEGER(d, VR_PHASE_CMD);
    if (v[VR_THETA_REF] != 0.0) return PHASE_X_TRANSLATION;
    if (v[VR_PHI_REF] != 0.0) return PHASE_Y_TRANSLATION;
    if (U_ff[3] > 0.0) return PHASE_CLIMB;
    if (U_ff[3] < 0.0) return PHASE_DESCEND;
    if (U_ff[1] != 0.0) return PHASE_PITCH_ROTATION;
    if (U_ff[0] != 0.0) return PHASE_ROLL_ROTATION;
    if (U_ff[2] != 0.0 || v[VR_PSI_REF] != 0.0) return PHASE_YAW_ROTATION;
    return PHASE_HOVER;
}

void model_reset(ModelData *d)
{
    (void)d; /* no state besides the variables */
}

/* Controller.outputs: the clamped voltages, the virtual inputs and the phase of the inputs now. */
void model_evaluate(ModelData *d)
{
    double U[4], V[4];
    int i;
    virtual_inputs(d, &INPUT(d, 0), U);
    mix(U, V);
    for (i = 0; i < 4; i++) {
        d->real[VR_V1 + i] = clamp_voltage(V[i], d->real[VR_V_MAX]);
        d->real[VR_U1 + i] = U[i];
    }
    INTEGER(d, VR_PHASE) = phase(d);
}

/* The slave's advance: nothing to integrate; the inputs with rates move along their ramps (the
   glue then evaluates the outputs). */
void model_step(Instance *inst, double h)
{
    ModelData *d = &inst->data;
    int k;
    for (k = 0; k < N_INPUTS; k++) {
        double rate = d->rate[VR_PHI + k];
        if (rate != 0.0) INPUT(d, k) = INPUT(d, k) + rate * h;
    }
}

/* Controller.output_rates: V1'..V4', U1'..U4' [V/s] of the inputs and their rates now. */
void model_output_derivatives(const ModelData *d, double der[N_REALS])
{
    const double *v = d->real, *rate = &d->rate[VR_PHI];
    double k = ANGLE_FACTOR[STRING(d, VR_ANGLE_UNIT)], dU[4], U[4], V[4], dV[4];
    int i;
    dU[0] = k * (v[VR_KP1] * (rate[6] - rate[0]) - v[VR_KD1] * rate[3]);
    dU[1] = k * (v[VR_KP2] * (rate[7] - rate[1]) - v[VR_KD2] * rate[4]);
    dU[2] = k * (v[VR_KP3] * (rate[8] - rate[2]) - v[VR_KD3] * rate[5]);
    dU[3] = 0.0;
    virtual_inputs(d, &INPUT(d, 0), U);
    mix(U, V);
    mix(dU, dV);
    for (i = 0; i < 4; i++) {
        der[VR_V1 + i] = voltage_rate(V[i], dV[i], v[VR_V_MAX]);
        der[VR_U1 + i] = dU[i];
    }
}

/* Every value is checked on its own (the table's checks): nothing more to fit together. */
int model_problem(const ModelData *d, char *text, size_t size)
{
    (void)d, (void)text, (void)size;
    return 0;
}
