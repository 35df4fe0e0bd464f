/*
 * PropulsionNative: the four switched DC motors of quadcosim as a native FMI 2.0 co-simulation
 * FMU, the twin of the pythonfmu Propulsion FMU (docs/fmu-variables.md, section Propulsion).
 *
 * Each motor is w' = -a w + K V: rotor speed w [rad/s], voltage V [V], gain K [rad/(s2.V)],
 * pole a [1/s]. At the start of every step from t to t+h each rotor picks its model (K, a) by
 * the switching rule ("phase", "speed" or "interpolated"), then advances exactly, V being
 * constant over the step:  V <- min(max(V, 0), V_max),  w_ss = K V / a,
 * w <- max(w_ss + (w - w_ss) exp(-a h), 0). These are the operations of
 * quadcosim/components/propulsion.py in the same order, so both give the same doubles.
 *
 * Input interpolation: given the rate dV of an input (fmi2SetRealInputDerivatives, order 1) the
 * voltage is the ramp V + dV (t - t_i) instead, clamped, and the step is exact under it (split
 * where the ramp crosses 0 or V_max: motor_ramp_step of quadcosim/components/propulsion.py); the input moves
 * along its ramp to V + dV h, and keeps its rate until another is set. A rate of 0 (the start
 * value, and after fmi2Reset) is the constant step, bit for bit.
 * Output derivatives: fmi2GetRealOutputDerivatives (order 1) gives w' = -a w + K clamp(V) at the
 * current time, from the current inputs and the model the next step starts with.
 *
 * The FMI functions are core.c's, from the variable table build.py writes into model.h (value
 * references VR_*, names, start values, checks, the Rule enum, GUID); this file is the physics.
 */

#include <math.h>
#include <stdio.h>

#include "fmu.h"

/* ------------------------------------------------------------------------- the physics */

/* Model of rotor i (0-based) in movement phase `phase` (1..N_PHASES), 1-based. */
static int phase_model(const ModelData *d, int phase, int i)
{
    return INTEGER(d, VR_PHASE_MODEL + (phase - 1) * N_ROTORS + i);
}

/* 1-based model whose operating speed is nearest w [rad/s]; the first one on a tie. */
static int nearest_model(const ModelData *d, double w)
{
    const double *speed = &d->real[VR_SPEED];
    int best = 0, m;
    for (m = 1; m < N_MODELS; m++) {
        if (fabs(speed[m] - w) < fabs(speed[best] - w)) best = m;
    }
    return best + 1;
}

/* The "speed" rule: keep `current` while w [rad/s] stays within its band, else the nearest. */
static int speed_rule(const ModelData *d, double w, int current)
{
    const double *speed = &d->real[VR_SPEED];
    double hysteresis = d->real[VR_HYSTERESIS];
    int j = current - 1;
    double low = j == 0 ? -INFINITY : 0.5 * (speed[j - 1] + speed[j]) - hysteresis;
    double high = j == N_MODELS - 1 ? INFINITY : 0.5 * (speed[j] + speed[j + 1]) + hysteresis;
    return (low <= w && w <= high) ? current : nearest_model(d, w);
}

/* The "interpolated" rule: K and a linear in w [rad/s] between the speeds, held outside. */
static void interpolate(const ModelData *d, double w, double *K, double *a)
{
    const double *speed = &d->real[VR_SPEED], *gain = &d->real[VR_K], *pole = &d->real[VR_A];
    int j = 1;
    double s;
    if (w <= speed[0]) {
        *K = gain[0];
        *a = pole[0];
    } else if (w >= speed[N_MODELS - 1]) {
        *K = gain[N_MODELS - 1];
        *a = pole[N_MODELS - 1];
    } else {
        while (speed[j] < w) j++;
        s = (w - speed[j - 1]) / (speed[j] - speed[j - 1]);
        *K = gain[j - 1] + s * (gain[j] - gain[j - 1]);
        *a = pole[j - 1] + s * (pole[j] - pole[j - 1]);
    }
}

/* Model (1-based), K [rad/(s2.V)] and a [1/s] of rotor i for the next step. */
static int select_model(const ModelData *d, int i, double *K, double *a)
{
    double w = d->real[VR_W + i];
    int model;
    switch (STRING(d, VR_SWITCHING)) {
    case RULE_PHASE:
        model = phase_model(d, INTEGER(d, VR_PHASE), i);
        break;
    case RULE_SPEED:
        model = speed_rule(d, w, INTEGER(d, VR_MODEL + i));
        break;
    default: /* RULE_INTERPOLATED: report the nearest model, use interpolated coefficients */
        interpolate(d, w, K, a);
        return nearest_model(d, w);
    }
    *K = d->real[VR_K + model - 1];
    *a = d->real[VR_A + model - 1];
    return model;
}

/* The voltage a motor gets from a command V [V]: clamped to [0, V_max]. */
static double clamp_voltage(double V, double V_max)
{
    return V < 0.0 ? 0.0 : (V > V_max ? V_max : V);
}

/* Exact solution of w' = -a w + K V after h [s] at constant V [rad/s]; never below 0. */
static double motor_step(double w, double V, double K, double a, double h)
{
    double w_ss = K * V / a;
    double w_new = w_ss + (w - w_ss) * exp(-a * h);
    return w_new > 0.0 ? w_new : 0.0;
}

/* Exact solution of w' = -a w + K (V + dV t) after h [s] [rad/s]; never below 0. */
static double linear_piece(double w, double V, double dV, double K, double a, double h)
{
    double rise = -expm1(-a * h); /* 1 - exp(-a h), exact for small a h */
    double w_new = w * exp(-a * h) + (K / a) * (V * rise + dV * (h - rise / a));
    return w_new > 0.0 ? w_new : 0.0;
}

/* Exact solution of w' = -a w + K clamp(V + dV t) after h [s] [rad/s]: the step split where the
   ramp crosses 0 or V_max; with dV = 0 the constant step. */
static double motor_ramp_step(double w, double V, double dV, double K, double a, double h, double V_max)
{
    double ends[3], low, high, start = 0.0;
    int n = 0, k;
    if (dV == 0.0) return motor_step(w, clamp_voltage(V, V_max), K, a, h);
    low = -V / dV;
    high = (V_max - V) / dV;
    if (0.0 < low && low < h) ends[n++] = low;
    if (0.0 < high && high < h) ends[n++] = high;
    if (n == 2 && ends[1] < ends[0]) {
        ends[1] = low;
        ends[0] = high;
    }
    ends[n++] = h;
    for (k = 0; k < n; k++) {
        double middle = V + dV * (0.5 * (start + ends[k]));
        if (0.0 < middle && middle < V_max) {
            w = linear_piece(w, clamp_voltage(V + dV * start, V_max), dV, K, a, ends[k] - start);
        } else {
            w = motor_step(w, clamp_voltage(middle, V_max), K, a, ends[k] - start);
        }
        start = ends[k];
    }
    return w;
}

/* w' [rad/s2] of each rotor now: from its input and the model the next step starts with. */
void model_output_derivatives(const ModelData *d, double der[N_REALS])
{
    int i;
    for (i = 0; i < N_ROTORS; i++) {
        double K, a;
        (void)select_model(d, i, &K, &a);
        der[VR_W + i] = -a * d->real[VR_W + i] + K * clamp_voltage(d->real[VR_V + i], d->real[VR_V_MAX]);
    }
}

/* No state besides the variables. */
void model_reset(ModelData *d)
{
    (void)d;
}

/* Outputs before the first step: w = w_0, and the models by phase or nearest the w_0. */
void model_evaluate(ModelData *d)
{
    int i;
    for (i = 0; i < N_ROTORS; i++) {
        double w0 = d->real[VR_W_0 + i];
        d->real[VR_W + i] = w0;
        INTEGER(d, VR_MODEL + i) = STRING(d, VR_SWITCHING) == RULE_PHASE
                                       ? phase_model(d, INTEGER(d, VR_PHASE), i) : nearest_model(d, w0);
    }
}

/* One communication step of h [s] for the four rotors. */
void model_step(Instance *inst, double h)
{
    ModelData *d = &inst->data;
    int i;
    for (i = 0; i < N_ROTORS; i++) {
        double K, a;
        int model = select_model(d, i, &K, &a);
        int *current = &INTEGER(d, VR_MODEL + i);
        if (model != *current) {
            EVENT(inst, "t = %.17g s: rotor %d switches from model %d to model %d", d->time, i + 1,
                  *current, model);
        }
        *current = model;
        d->real[VR_W + i] = motor_ramp_step(d->real[VR_W + i], d->real[VR_V + i], d->rate[VR_V + i], K, a, h,
                                            d->real[VR_V_MAX]);
        if (d->rate[VR_V + i] != 0.0) d->real[VR_V + i] += d->rate[VR_V + i] * h; /* the input moves along its ramp */
    }
}

/* The operating speeds must increase with the model; the speeds (restored states) be >= 0. */
int model_problem(const ModelData *d, char *text, size_t size)
{
    const double *speed = &d->real[VR_SPEED];
    int m, i;
    for (i = 0; i < N_ROTORS; i++) {
        if (!(d->real[VR_W + i] >= 0.0)) {
            snprintf(text, size, "%s = %.17g: must be >= 0", VARIABLE_NAMES[VR_W + i], d->real[VR_W + i]);
            return 1;
        }
    }
    for (m = 1; m < N_MODELS; m++) {
        if (!(speed[m] > speed[m - 1])) {
            snprintf(text, size, "%s = %.17g rad/s must be greater than %s = %.17g rad/s",
                     VARIABLE_NAMES[VR_SPEED + m], speed[m], VARIABLE_NAMES[VR_SPEED + m - 1], speed[m - 1]);
            return 1;
        }
    }
    return 0;
}
