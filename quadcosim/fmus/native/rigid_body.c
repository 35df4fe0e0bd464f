/*
 * RigidBodyNative: the Newton-Euler rigid body of the quadcosim quadrotor as a native FMI 2.0
 * co-simulation FMU, the twin of the pythonfmu RigidBody FMU (docs/fmu-variables.md, section
 * RigidBody).
 *
 * The state (13 doubles: x, y, z [m], vx, vy, vz [m/s] inertial, the quaternion q0..q3 body to
 * inertial, the body rates p, q, r [rad/s]) is integrated by RK4 substeps of at most max_substep;
 * the rotor speeds w1..w4 [rad/s] are held over a step, their jump since the last step giving the
 * reaction impulse on r, or, given their rates (fmi2SetRealInputDerivatives, order 1), are ramps
 * stopped at 0 within it. The outputs are the state with ZYX Euler angles (psi unwrapped) and
 * Euler rates in place of the quaternion, and the gyroscopic torque; fmi2GetRealOutputDerivatives
 * (order 1) gives the time derivative of each now.
 *
 * Every function follows its namesake in quadcosim/components/rigid_body.py (and the slave
 * quadcosim/fmus/slaves/rigid_body.py) operation for operation, in the same order; compiled
 * without fused multiply-add, both give the same doubles.
 *
 * The FMI functions are core.c's, from the variable table build.py writes into model.h.
 */

#include <math.h>

#include "fmu.h"

#define N_STATE 13
/* The model's own state in ModelData.extra: the body's state, and the rotor speeds of the last step. */
#define BODY_STATE(d) ((d)->extra)
#define W_PREV(d) ((d)->extra + N_STATE)

/* The body's parameters (components/parameters.py BODY_FIELDS). */
typedef struct {
    double m, l, b, d, Ix, Iy, Iz, Jr, t_ad, r_ad, g;
} Body;

static Body body_of(const ModelData *d)
{
    const double *v = d->real;
    Body P;
    P.m = v[VR_M], P.l = v[VR_L], P.b = v[VR_B], P.d = v[VR_D];
    P.Ix = v[VR_IX], P.Iy = v[VR_IY], P.Iz = v[VR_IZ], P.Jr = v[VR_JR];
    P.t_ad = v[VR_T_AD], P.r_ad = v[VR_R_AD], P.g = v[VR_G];
    return P;
}

/* The initial values x0..r0 are consecutive, in the order of state_from_euler's arguments. */
typedef char initial_values_are_consecutive[VR_R0 - VR_X0 == 11 ? 1 : -1];

/* state_from_euler: the state from position, ZYX Euler angles, velocity and body rates (the 12
   values from v[0], in that order). */
static void state_from_euler(const double *v, double s[N_STATE])
{
    double c1 = cos(0.5 * v[3]), s1 = sin(0.5 * v[3]);
    double c2 = cos(0.5 * v[4]), s2 = sin(0.5 * v[4]);
    double c3 = cos(0.5 * v[5]), s3 = sin(0.5 * v[5]);
    s[0] = v[0], s[1] = v[1], s[2] = v[2];
    s[3] = v[6], s[4] = v[7], s[5] = v[8];
    s[6] = c3 * c2 * c1 + s3 * s2 * s1;
    s[7] = c3 * c2 * s1 - s3 * s2 * c1;
    s[8] = c3 * s2 * c1 + s3 * c2 * s1;
    s[9] = s3 * c2 * c1 - c3 * s2 * s1;
    s[10] = v[9], s[11] = v[10], s[12] = v[11];
}

/* euler_angles: (phi, theta, psi) [rad] of a state; psi in (-pi, pi]. */
static void euler_angles(const double s[N_STATE], double angles[3])
{
    double q0 = s[6], q1 = s[7], q2 = s[8], q3 = s[9];
    double sin_theta = 2.0 * (q0 * q2 - q3 * q1);
    angles[0] = atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2));
    angles[1] = asin(sin_theta > 1.0 ? 1.0 : (sin_theta < -1.0 ? -1.0 : sin_theta));
    angles[2] = atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3));
}

/* _euler_terms: sin(phi), cos(phi), cos(theta) (kept from 0 by COS_THETA_MIN), tan(theta). */
static void euler_terms(double phi, double theta, double *sp, double *cp, double *ct, double *tt)
{
    double c = cos(theta);
    if (fabs(c) < COS_THETA_MIN) c = copysign(COS_THETA_MIN, c);
    *sp = sin(phi);
    *cp = cos(phi);
    *ct = c;
    *tt = sin(theta) / c;
}

/* euler_rates: (phi_dot, theta_dot, psi_dot) [rad/s] from the body rates (Eq. 22). */
static void euler_rates(const double s[N_STATE], const double angles[3], double rates[3])
{
    double p = s[10], q = s[11], r = s[12], sp, cp, ct, tt;
    euler_terms(angles[0], angles[1], &sp, &cp, &ct, &tt);
    rates[0] = p + (sp * q + cp * r) * tt;
    rates[1] = cp * q - sp * r;
    rates[2] = (sp * q + cp * r) / ct;
}

/* euler_accelerations: the time derivatives [rad/s2] of the Euler rates, from s and s_dot. */
static void euler_accelerations(const double s[N_STATE], const double s_dot[N_STATE], const double angles[3],
                                double out[3])
{
    double phi = angles[0], theta = angles[1], rates[3], plain[3];
    double q = s[11], r = s[12], p_dot = s_dot[10], q_dot = s_dot[11], r_dot = s_dot[12];
    double phi_dot, theta_dot, sp, cp, ct, tt, A, A_dot, sec2;
    plain[0] = phi, plain[1] = theta, plain[2] = 0.0;
    euler_rates(s, plain, rates);
    phi_dot = rates[0], theta_dot = rates[1];
    euler_terms(phi, theta, &sp, &cp, &ct, &tt);
    A = sp * q + cp * r;
    A_dot = phi_dot * theta_dot + sp * q_dot + cp * r_dot;
    sec2 = theta_dot / (ct * ct);
    out[0] = p_dot + A_dot * tt + A * sec2;
    out[1] = -phi_dot * A + cp * q_dot - sp * r_dot;
    out[2] = (A_dot + A * tt * theta_dot) / ct;
}

/* unwrap: psi [rad] shifted by whole turns to lie within pi of psi_prev. */
static double unwrap(double psi, double psi_prev)
{
    /* Python's round is to nearest, ties to even, and gives an int: never -0 (hence + 0.0) */
    double turns = nearbyint((psi_prev - psi) / (2.0 * PI)) + 0.0;
    return psi + 2.0 * PI * turns;
}

/* rotor_momentum_speed: Omega = w1 - w2 + w3 - w4 [rad/s]. */
static double rotor_momentum_speed(const double w[4])
{
    return w[0] - w[1] + w[2] - w[3];
}

/* rotor_ramp: speeds [rad/s] and rates [rad/s2] at t [s] on the ramps w + w_dot t, stopped at 0. */
static void rotor_ramp(const double w[4], const double w_dot[4], double t, double speeds[4], double rates[4])
{
    int i;
    for (i = 0; i < 4; i++) {
        double speed = w[i] + w_dot[i] * t, rate = w_dot[i];
        if (speed < 0.0 || (speed == 0.0 && rate < 0.0)) speed = 0.0, rate = 0.0;
        speeds[i] = speed;
        rates[i] = rate;
    }
}

/* RigidBody.derivatives: the time derivative of the state at rotor speeds w and Omega' [rad/s2]. */
static void derivatives(const Body *P, const double s[N_STATE], const double w[4], double Omega_dot,
                        double out[N_STATE])
{
    double vx = s[3], vy = s[4], vz = s[5], q0 = s[6], q1 = s[7], q2 = s[8], q3 = s[9];
    double p = s[10], q = s[11], r = s[12];
    double W1 = w[0] * w[0], W2 = w[1] * w[1], W3 = w[2] * w[2], W4 = w[3] * w[3];
    double T = P->b * (W1 + W2 + W3 + W4);
    /* thrust direction: third column of the rotation matrix (Eq. 15) */
    double ex = 2.0 * (q1 * q3 + q0 * q2);
    double ey = 2.0 * (q2 * q3 - q0 * q1);
    double ez = 1.0 - 2.0 * (q1 * q1 + q2 * q2);
    double tau_x = P->l * P->b * (W1 - W3);
    double tau_y = P->l * P->b * (W4 - W2);
    double tau_z = P->d * (-W1 + W2 - W3 + W4);
    double H_r = P->Jr * (w[0] - w[1] + w[2] - w[3]);
    out[0] = vx;
    out[1] = vy;
    out[2] = vz;
    out[3] = (T * ex - P->t_ad * vx) / P->m;
    out[4] = (T * ey - P->t_ad * vy) / P->m;
    out[5] = (T * ez - P->t_ad * vz) / P->m - P->g;
    out[6] = 0.5 * (-q1 * p - q2 * q - q3 * r);
    out[7] = 0.5 * (q0 * p + q2 * r - q3 * q);
    out[8] = 0.5 * (q0 * q - q1 * r + q3 * p);
    out[9] = 0.5 * (q0 * r + q1 * q - q2 * p);
    out[10] = (tau_x - P->r_ad * p - (P->Iz - P->Iy) * q * r - H_r * q) / P->Ix;
    out[11] = (tau_y - P->r_ad * q - (P->Ix - P->Iz) * p * r + H_r * p) / P->Iy;
    out[12] = (tau_z - P->r_ad * r - (P->Iy - P->Ix) * p * q - P->Jr * Omega_dot) / P->Iz;
}

/* RigidBody.rotor_reaction_impulse: r changes by -Jr dOmega / Iz when the speeds jump w_prev -> w. */
static void rotor_reaction_impulse(const Body *P, double s[N_STATE], const double w_prev[4], const double w[4])
{
    double dOmega = rotor_momentum_speed(w) - rotor_momentum_speed(w_prev);
    if (dOmega != 0.0) s[12] = s[12] - P->Jr * dOmega / P->Iz;
}

/* RigidBody._normalized: the quaternion made unit, and the inelastic ground when it is on. */
static void normalized(double s[N_STATE], int ground)
{
    double q0 = s[6], q1 = s[7], q2 = s[8], q3 = s[9];
    double n = 1.0 / sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3);
    s[6] = q0 * n, s[7] = q1 * n, s[8] = q2 * n, s[9] = q3 * n;
    if (ground && s[2] < 0.0) {
        s[2] = 0.0, s[3] = 0.0, s[4] = 0.0;
        s[5] = 0.0 > s[5] ? 0.0 : s[5]; /* Python's max(s[5], 0.0) */
    }
}

/* The (speeds, Omega') of RigidBody._stages at t [s] within the step. */
static double stage(const double w[4], const double *w_dot, int reaction, double t, double speeds[4])
{
    double rates[4];
    int i;
    if (w_dot == NULL) {
        for (i = 0; i < 4; i++) speeds[i] = w[i];
        return 0.0;
    }
    rotor_ramp(w, w_dot, t, speeds, rates);
    return reaction ? rotor_momentum_speed(rates) : 0.0;
}

/* RigidBody.advance: the state s after h [s] of RK4 substeps, speeds w held, or on the ramps
   w + w_dot t when w_dot is not NULL; the reaction impulse of w_prev -> w first. */
static void advance(const ModelData *d, double s[N_STATE], const double w[4], double h, const double w_prev[4],
                    const double *w_dot)
{
    Body P = body_of(d);
    int reaction = BOOLEAN(d, VR_ROTOR_REACTION), ground = BOOLEAN(d, VR_GROUND);
    double substeps = ceil(h / d->real[VR_MAX_SUBSTEP] - 1e-9);
    long n = substeps > 1.0 ? (long)substeps : 1, k;
    double dt = h / (double)n, half = 0.5 * dt, sixth = dt / 6.0;
    if (reaction) rotor_reaction_impulse(&P, s, w_prev, w);
    for (k = 0; k < n; k++) {
        double w1[4], w2[4], w4[4], o1, o2, o4, k1[N_STATE], k2[N_STATE], k3[N_STATE], k4[N_STATE], y[N_STATE];
        int j;
        o1 = stage(w, w_dot, reaction, (double)k * dt, w1);
        o2 = stage(w, w_dot, reaction, ((double)k + 0.5) * dt, w2);
        o4 = stage(w, w_dot, reaction, (double)(k + 1) * dt, w4);
        derivatives(&P, s, w1, o1, k1);
        for (j = 0; j < N_STATE; j++) y[j] = s[j] + half * k1[j];
        derivatives(&P, y, w2, o2, k2);
        for (j = 0; j < N_STATE; j++) y[j] = s[j] + half * k2[j];
        derivatives(&P, y, w2, o2, k3);
        for (j = 0; j < N_STATE; j++) y[j] = s[j] + dt * k3[j];
        derivatives(&P, y, w4, o4, k4);
        for (j = 0; j < N_STATE; j++) s[j] = s[j] + sixth * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
        normalized(s, ground);
    }
}

/* The rates of w1..w4 [rad/s2] (ramps() of the slave), or NULL when all are 0. */
static const double *ramps(const ModelData *d)
{
    const double *rate = &d->rate[VR_W];
    return rate[0] != 0.0 || rate[1] != 0.0 || rate[2] != 0.0 || rate[3] != 0.0 ? rate : NULL;
}

/* The slave's _outputs: outputs of state s at speeds w, psi unwrapped near psi_prev; s and w kept. */
static void set_outputs(ModelData *d, const double s[N_STATE], const double w[4], double psi_prev)
{
    double angles[3], rates[3], *v = d->real;
    int j;
    euler_angles(s, angles);
    euler_rates(s, angles, rates);
    v[VR_X] = s[0], v[VR_Y] = s[1], v[VR_Z] = s[2];
    v[VR_VX] = s[3], v[VR_VY] = s[4], v[VR_VZ] = s[5];
    v[VR_PHI] = angles[0], v[VR_THETA] = angles[1], v[VR_PSI] = unwrap(angles[2], psi_prev);
    v[VR_P] = s[10], v[VR_Q] = s[11], v[VR_R] = s[12];
    v[VR_PHI_DOT] = rates[0], v[VR_THETA_DOT] = rates[1], v[VR_PSI_DOT] = rates[2];
    v[VR_GYRO_TORQUE] = fabs(v[VR_JR] * rotor_momentum_speed(w)) * hypot(s[10], s[11]);
    for (j = 0; j < N_STATE; j++) BODY_STATE(d)[j] = s[j];
    for (j = 0; j < 4; j++) W_PREV(d)[j] = w[j];
}

void model_reset(ModelData *d)
{
    (void)d; /* model_evaluate sets the state from the initial values */
}

/* The slave's evaluate: the outputs of the initial state, psi unwrapped near psi0. */
void model_evaluate(ModelData *d)
{
    double s[N_STATE];
    state_from_euler(&d->real[VR_X0], s);
    set_outputs(d, s, &d->real[VR_W], d->real[VR_PSI0]);
}

/* The slave's advance: a step of h [s]; speeds with rates move along their ramps. */
void model_step(Instance *inst, double h)
{
    ModelData *d = &inst->data;
    double s[N_STATE], w[4], ends[4], rates[4];
    const double *w_dot = ramps(d);
    int i;
    for (i = 0; i < N_STATE; i++) s[i] = BODY_STATE(d)[i];
    for (i = 0; i < 4; i++) w[i] = d->real[VR_W + i];
    advance(d, s, w, h, W_PREV(d), w_dot);
    if (w_dot != NULL) {
        rotor_ramp(w, w_dot, h, ends, rates);
        for (i = 0; i < 4; i++) {
            if (w_dot[i] != 0.0) w[i] = ends[i];
            d->real[VR_W + i] = w[i];
        }
    }
    set_outputs(d, s, w, d->real[VR_PSI]);
}

/* The slave's _gyro_torque_rate: d/dt of |Jr Omega| hypot(p, q) [N m/s]. */
static double gyro_torque_rate(double Jr, const double s[N_STATE], const double s_dot[N_STATE],
                               const double w[4], double Omega_dot)
{
    double H = Jr * rotor_momentum_speed(w), H_dot = Jr * Omega_dot;
    double p = s[10], q = s[11], p_dot = s_dot[10], q_dot = s_dot[11];
    double B = hypot(p, q);
    double A_dot = H != 0.0 ? (H > 0.0 ? H_dot : -H_dot) : fabs(H_dot);
    double B_dot = B > 0.0 ? (p * p_dot + q * q_dot) / B : hypot(p_dot, q_dot);
    return A_dot * B + fabs(H) * B_dot;
}

/* The slave's output_derivatives: from the state the next step starts from (after the reaction
   impulse), the speeds and their rates. */
void model_output_derivatives(const ModelData *d, double der[N_REALS])
{
    Body P = body_of(d);
    int reaction = BOOLEAN(d, VR_ROTOR_REACTION);
    const double *w = &d->real[VR_W], *w_dot = ramps(d);
    double s[N_STATE], s_dot[N_STATE], speeds[4], rates[4] = {0.0, 0.0, 0.0, 0.0}, angles[3], out[3];
    double Omega_dot;
    int i;
    for (i = 0; i < N_STATE; i++) s[i] = BODY_STATE(d)[i];
    if (reaction) rotor_reaction_impulse(&P, s, W_PREV(d), w);
    if (w_dot == NULL) {
        for (i = 0; i < 4; i++) speeds[i] = w[i];
    } else {
        rotor_ramp(w, w_dot, 0.0, speeds, rates);
    }
    Omega_dot = rotor_momentum_speed(rates);
    derivatives(&P, s, speeds, reaction ? Omega_dot : 0.0, s_dot);
    if (BOOLEAN(d, VR_GROUND) && s[2] <= 0.0 && s[5] <= 0.0 && s_dot[5] < 0.0) { /* resting on the ground */
        s_dot[3] = 0.0, s_dot[4] = 0.0, s_dot[5] = 0.0;
    }
    euler_angles(s, angles);
    der[VR_X] = s_dot[0], der[VR_Y] = s_dot[1], der[VR_Z] = s_dot[2];
    euler_rates(s, angles, out);
    der[VR_PHI] = out[0], der[VR_THETA] = out[1], der[VR_PSI] = out[2];
    der[VR_VX] = s_dot[3], der[VR_VY] = s_dot[4], der[VR_VZ] = s_dot[5];
    der[VR_P] = s_dot[10], der[VR_Q] = s_dot[11], der[VR_R] = s_dot[12];
    euler_accelerations(s, s_dot, angles, out);
    der[VR_PHI_DOT] = out[0], der[VR_THETA_DOT] = out[1], der[VR_PSI_DOT] = out[2];
    der[VR_GYRO_TORQUE] = gyro_torque_rate(P.Jr, s, s_dot, speeds, Omega_dot);
}

/* Every value is checked on its own (the table's checks): nothing more to fit together. */
int model_problem(const ModelData *d, char *text, size_t size)
{
    (void)d, (void)text, (void)size;
    return 0;
}
