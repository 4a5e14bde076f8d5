/*
 * The control laws of drill_controller, compiled: the one implementation of each law.
 *
 * drill_controller's law classes (base.py, constant.py, smc.py, industrial.py) hold the
 * validated parameters and call these kernels for a run of one (a controller node, a
 * test); the batched closed loop (closed_loop in _hybrid_core.c) calls them for every
 * run of a batch inside its compiled loop. The Python classes document each law; the
 * arithmetic below follows them term by term.
 *
 * Parameter vector p (law_parameters() of each class):
 *   p[0..2]  limits: max_torque, min_torque, max_rate [N m, N m, N m/s]
 *   constant     p[3] torque
 *   smc family   p[3] target_speed, p[4] surface_gain, p[5..12] estimates (J_t, k_p, c_p, c_rt,
 *                M_jt, M_kp, M_cp, M_crt), then smc1: eta; smc2: eta, delta, kappa;
 *                smc3: delta1, delta2, kappa, table_term (0 speed, 1 angle); baseline: W, delta
 *   speed PI     p[3] target_speed, p[4] proportional_gain, p[5] integral_gain, then
 *                soft_torque: inertia_compensation, acceleration_filter;
 *                z_torque: impedance, top_drive_inertia, wave_gain, encoder_filter,
 *                drive_filter, pipe_torque (0 drive estimate, 1 torque sub), torque_lowpass,
 *                torque_highpass, torque_sub_stiffness
 * State vector z (LAW_STATE_SIZE): z[0] time of the last update (NaN: never reset),
 *   z[1] last torque, then the law's integrals and filters.
 * Measurement mv: table_speed, table_twist, pipe_speed, bit_speed, table_angle.
 */
#ifndef DRILL_CONTROL_LAWS_H
#define DRILL_CONTROL_LAWS_H

#include <math.h>

enum {
    LAW_CONSTANT = 0, LAW_SMC1 = 1, LAW_SMC2 = 2, LAW_SMC3 = 3, LAW_BASELINE = 4,
    LAW_STIFF_PI = 5, LAW_SOFT_TORQUE = 6, LAW_Z_TORQUE = 7, LAW_COUNT = 8
};
#define LAW_PARAM_SIZE 24
#define LAW_STATE_SIZE 16

typedef struct {
    double torque, sliding_surface, equivalent, switching;
    int rejected;
} LawOutput;

static double law_lowpass(double prev, double value, double dt, double tau)
{
    if (tau <= 0.0 || dt <= 0.0)
        return (dt > 0.0 || tau <= 0.0) ? value : prev;
    double a = 1.0 - exp(-dt / tau);
    return prev + a * (value - prev);
}

static double sgn(double s) { return s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0); }

/* -- sliding-mode family: z[2] int (x1 - Od), z[3] int (x1 - xb), z[4..8] SMC-III fade integrals */
static void smc_compute(int kind, const double *p, double *z, const double *mv, double dt, LawOutput *out)
{
    double od = p[3], lam = p[4];
    double ej = p[5], ekp = p[6], ecp = p[7], ecrt = p[8], mj = p[9], mkp = p[10], mcp = p[11], mcrt = p[12];
    double x1 = mv[0], x2 = mv[1], x3 = mv[2], xb = mv[3];
    z[2] += dt * (x1 - od);
    z[3] += dt * (x1 - xb);
    double s = (x1 - od) + lam * z[2] + lam * z[3];
    double u_eq = (ecp + ecrt) * x1 - ecp * x3 + ekp * x2 - ej * lam * (x1 - od) - ej * lam * (x1 - xb);
    double u_sw;
    if (kind == LAW_SMC1 || kind == LAW_SMC2) {
        double sigma = mcp * fabs(x1 - x3) + mcrt * fabs(x1) + mkp * fabs(x2) + mj * lam * fabs(x1 - od)
            + mj * lam * fabs(x1 - xb) + p[13];
        if (kind == LAW_SMC1)
            u_sw = -sigma * sgn(s);
        else
            u_sw = -sigma * s / (fabs(s) + p[14]) - p[15] * s;
    } else if (kind == LAW_SMC3) {
        double delta1 = p[13], delta2 = p[14], kappa = p[15];
        double table = p[16] == 0.0 ? fabs(x1) : fabs(mv[4]);
        double terms[5] = {fabs(x1 - x3), table, fabs(x2), lam * fabs(x1 - od), lam * fabs(x1 - xb)};
        double bounds[5] = {mcp, mcrt, mkp, mj, mj};
        double ratio = s / (fabs(s) + delta1);
        u_sw = -kappa * s;
        for (int i = 0; i < 5; i++) {
            z[4 + i] += dt * terms[i];
            u_sw -= bounds[i] * terms[i] * ratio * exp(-delta2 * z[4 + i]);
        }
    } else { /* baseline */
        u_sw = -p[13] * s / (fabs(s) + p[14]);
    }
    out->torque = u_eq + u_sw;
    out->sliding_surface = s;
    out->equivalent = u_eq;
    out->switching = u_sw;
}

/* -- speed PI family: z[2] integral, z[3] saturated at the last update,
 *    soft_torque z[4] previous speed, z[5] filtered acceleration,
 *    z_torque z[4] filtered speed, z[5] previous raw speed, z[7] band-passed pipe torque,
 *    z[8] its slow part (the high-pass's low-pass) */

/*
 * The pipe torque at the top that Z-Torque feeds back [N m], before its band-pass.
 * Torque sub: the measured twist of the calibrated top link, k_1 (phi_t - phi_1).
 * Drive estimate: the drive torque held over the last period minus J_TD times the speed
 * change over the same period. Both terms span the same interval and pass the same
 * filter, so the drive's own command cancels (J_TD dw = (T - T_pipe) dt): what is fed
 * back is the pipe torque, not a loop through the law's own output.
 */
static double zt_pipe_torque(const double *p, const double *z, const double *mv, double dt)
{
    if (p[11] != 0.0)
        return p[14] * mv[1];
    return z[1] - p[7] * (mv[0] - z[5]) / dt;
}

static double pi_speed_error(int kind, const double *p, double *z, const double *mv, double dt)
{
    if (kind != LAW_Z_TORQUE)
        return p[3] - mv[0];
    double impedance = p[6], wave = p[8];
    if (dt > 0.0) {
        double pipe_torque = zt_pipe_torque(p, z, mv, dt);
        z[4] = law_lowpass(z[4], mv[0], dt, p[9]);
        z[5] = mv[0];
        z[8] = law_lowpass(z[8], pipe_torque, dt, p[13]);
        z[7] = law_lowpass(z[7], pipe_torque - z[8], dt, p[12]);
    }
    return p[3] - z[4] - wave * z[7] / impedance;
}

static void pi_reset(int kind, const double *p, double *z, const double *mv)
{
    z[3] = 0.0;
    if (kind == LAW_SOFT_TORQUE) {
        z[4] = mv[0];
        z[5] = 0.0;
    } else if (kind == LAW_Z_TORQUE) {
        z[4] = z[5] = mv[0];
        z[7] = 0.0;
        /* the pipe carries the torque acting (steady state) or what the sub reads */
        z[8] = p[11] != 0.0 ? p[14] * mv[1] : z[1];
    }
    double e = pi_speed_error(kind, p, z, mv, 0.0);
    z[2] = (z[1] - p[4] * e) / p[5];
}

static void pi_compute(int kind, const double *p, double *z, const double *mv, double dt, LawOutput *out)
{
    double e = pi_speed_error(kind, p, z, mv, dt);
    if (z[3] == 0.0)
        z[2] += dt * e;
    double p_part = p[4] * e, i_part = p[5] * z[2];
    double u = p_part + i_part, eq = p_part;
    if (kind == LAW_SOFT_TORQUE) {
        if (dt > 0.0) {
            double raw = (mv[0] - z[4]) / dt;
            z[5] = law_lowpass(z[5], raw, dt, p[7]);
        }
        z[4] = mv[0];
        double comp = p[6] * z[5];
        u += comp;
        eq += comp;
    } else if (kind == LAW_Z_TORQUE) {
        u = law_lowpass(z[1], u, dt, p[10]);
    }
    out->torque = u;
    out->sliding_surface = 0.0;
    out->equivalent = eq;
    out->switching = i_part;
}

/* Activate at time t: integrals restart there; the last torque is the one acting (bumpless). */
static void law_reset(int kind, const double *p, double *z, double t, const double *mv, double applied)
{
    for (int i = 2; i < LAW_STATE_SIZE; i++)
        z[i] = 0.0;
    z[0] = t;
    z[1] = isfinite(applied) ? applied : 0.0;
    if (kind >= LAW_STIFF_PI)
        pi_reset(kind, p, z, mv);
}

/*
 * One control instant: the shared rules of drill_controller.base.ControlLaw.update. A law
 * never reset starts at this instant; a non-finite measurement or result holds the last
 * torque and says so; the limits (rate, then saturation) come last.
 */
static void law_update(int kind, const double *p, double *z, double t, const double *mv, int finite,
                       LawOutput *out)
{
    if (isnan(z[0]))
        law_reset(kind, p, z, t, mv, 0.0);
    double held = z[1];
    if (!finite) {
        out->torque = held;
        out->sliding_surface = out->equivalent = out->switching = 0.0;
        out->rejected = 1;
        return;
    }
    double dt = t - z[0];
    if (dt < 0.0) dt = 0.0;
    if (kind == LAW_CONSTANT) {
        out->torque = p[3];
        out->sliding_surface = out->equivalent = out->switching = 0.0;
    } else if (kind <= LAW_BASELINE) {
        smc_compute(kind, p, z, mv, dt, out);
    } else {
        pi_compute(kind, p, z, mv, dt, out);
    }
    if (!(isfinite(out->torque) && isfinite(out->sliding_surface) && isfinite(out->equivalent)
          && isfinite(out->switching))) {
        out->torque = held;
        out->sliding_surface = out->equivalent = out->switching = 0.0;
        out->rejected = 1;
        return;
    }
    double u = out->torque, max_rate = p[2];
    if (isfinite(max_rate) && dt > 0.0) {
        double step = max_rate * dt;
        if (u < z[1] - step) u = z[1] - step;
        if (u > z[1] + step) u = z[1] + step;
    }
    if (u < p[1]) u = p[1];
    if (u > p[0]) u = p[0];
    z[0] = t;
    z[1] = u;
    if (kind >= LAW_STIFF_PI)
        z[3] = u != out->torque; /* conditional anti-windup */
    out->torque = u;
    out->rejected = 0;
}

#endif
