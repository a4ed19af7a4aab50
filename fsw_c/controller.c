#include "controller.h"

#include <math.h>
#include <string.h>

void fsw_reset(fsw_state *s) {
    memset(s, 0, sizeof *s);
}

double fsw_interp(double x, const double *xp, const double *fp, int n, int fp_stride) {
    int j;
    double slope, y;
    if (n == 1) return fp[0];
    if (isnan(x)) return x;
    if (x > xp[n - 1]) return fp[(n - 1) * fp_stride];
    if (x < xp[0]) return fp[0];
    /* the largest j with xp[j] <= x: what numpy's guessed binary search finds */
    j = 0;
    while (j + 1 < n && x >= xp[j + 1]) j++;
    if (j == n - 1 || xp[j] == x) return fp[j * fp_stride];
    slope = (fp[(j + 1) * fp_stride] - fp[j * fp_stride]) / (xp[j + 1] - xp[j]);
    y = slope * (x - xp[j]) + fp[j * fp_stride];
    if (isnan(y)) {
        y = slope * (x - xp[j + 1]) + fp[(j + 1) * fp_stride];
        if (isnan(y) && fp[j * fp_stride] == fp[(j + 1) * fp_stride]) y = fp[j * fp_stride];
    }
    return y;
}

static double gain(const fsw_params *p, double t, const double (*tab)[FSW_AXES], int axis) {
    return fsw_interp(t, p->gain_t_s, &tab[0][axis], p->n_gains, FSW_AXES);
}

/* Python's min(hi, max(lo, v)) for finite values */
static double clamp(double v, double lo, double hi) {
    double m = v > lo ? v : lo;
    return hi < m ? hi : m;
}

/* one coefficient of section s at t: numpy's interp over the filter schedule */
static double coef(const fsw_params *p, const double (*sos)[FSW_MAX_SECTIONS][6], double t, int s, int c) {
    return fsw_interp(t, p->filter_t_s, &sos[0][s][c], p->n_filter_sets, FSW_MAX_SECTIONS * 6);
}

static double sos_run(const fsw_params *p, const double (*sos)[FSW_MAX_SECTIONS][6], int n, double t, double *z,
                      double x) {
    double y = x, out, b0, b1, b2, a1, a2;
    int s;
    for (s = 0; s < n; s++) {
        b0 = coef(p, sos, t, s, 0);
        b1 = coef(p, sos, t, s, 1);
        b2 = coef(p, sos, t, s, 2);
        a1 = coef(p, sos, t, s, 4);
        a2 = coef(p, sos, t, s, 5);
        out = b0 * y + z[2 * s];
        z[2 * s] = b1 * y - a1 * out + z[2 * s + 1];
        z[2 * s + 1] = b2 * y - a2 * out;
        y = out;
    }
    return y;
}

/* the rate-difference sections: one fixed set, as aresim's single-breakpoint schedule */
static double blend_run(const fsw_params *p, double *z, double x) {
    double y = x, out;
    int s;
    for (s = 0; s < p->n_sos_blend; s++) {
        const double *c = p->sos_blend[s];
        out = c[0] * y + z[2 * s];
        z[2 * s] = c[1] * y - c[4] * out + z[2 * s + 1];
        z[2 * s + 1] = c[2] * y - c[5] * out;
        y = out;
    }
    return y;
}

int fsw_reads_aft_gyros(const fsw_params *p) {
    int j, i;
    for (j = 0; j < p->n_gains; j++)
        for (i = 1; i < FSW_AXES; i++)
            if (p->blend_rate[j][i] != 0.0 || p->blend_att[j][i] != 0.0) return 1;
    return 0;
}

static int finite_inputs(const fsw_params *p, const fsw_imu *imu, const double *q_cmd) {
    int i, aft = fsw_reads_aft_gyros(p);
    if (imu == NULL || q_cmd == NULL) return 0;
    for (i = 0; i < 4; i++)
        if (!isfinite(imu->q_meas_bi[i]) || !isfinite(q_cmd[i])) return 0;
    for (i = 0; i < 3; i++)
        if (!isfinite(imu->omega_meas_b_rad_s[i]) || (aft && !isfinite(imu->omega_aft_meas_b_rad_s[i]))) return 0;
    return 1;
}

/* the attitude-error quaternion of eq. 45, as aresim/models/quat.py's qerr */
static void qerr(const double *qc, const double *q, double *out) {
    double q1c = qc[0], q2c = qc[1], q3c = qc[2], q4c = qc[3];
    out[0] = q4c * q[0] + q3c * q[1] - q2c * q[2] - q1c * q[3];
    out[1] = -q3c * q[0] + q4c * q[1] + q1c * q[2] - q2c * q[3];
    out[2] = q2c * q[0] - q1c * q[1] + q4c * q[2] - q3c * q[3];
    out[3] = q1c * q[0] + q2c * q[1] + q3c * q[2] + q4c * q[3];
}

void fsw_step(const fsw_params *p, fsw_state *s, double t_s, const fsw_imu *imu, const double *q_cmd,
              fsw_output *out) {
    double qe[4], e1, e2, e3, pr, qr, rr, dq, dr, half, s_y, s_z, ki, integ, t_rcs, dy, dz;
    int i;
    memset(out, 0, sizeof *out);
    if (!finite_inputs(p, imu, q_cmd)) {
        out->delta_y_cmd_rad = s->last_cmd[0];
        out->delta_z_cmd_rad = s->last_cmd[1];
        out->t_rcs_cmd_ftlbf = s->last_cmd[2];
        out->q_err[3] = 1.0;  /* the identity: no error was measured */
        out->held = 1;
        return;
    }
    qerr(q_cmd, imu->q_meas_bi, qe);
    if (qe[3] < 0.0)  /* the same rotation, the short way round */
        for (i = 0; i < 4; i++) qe[i] = -qe[i];
    e1 = 2.0 * qe[0];
    e2 = 2.0 * qe[1];
    e3 = 2.0 * qe[2];
    pr = imu->omega_meas_b_rad_s[0];
    qr = imu->omega_meas_b_rad_s[1];
    rr = imu->omega_meas_b_rad_s[2];
    /* the two stations' rate difference (bending only), filtered; its leaky trapezoidal integrals are
     * the bending-slope estimates (the paper's structure reads no aft-skirt gyro) */
    if (fsw_reads_aft_gyros(p)) {
        dq = blend_run(p, s->z_blend_pitch, imu->omega_aft_meas_b_rad_s[1] - qr);
        dr = blend_run(p, s->z_blend_yaw, imu->omega_aft_meas_b_rad_s[2] - rr);
        half = 0.5 * p->dt_s;
        s_y = p->blend_leak * s->slope_rad[0] + half * (dq + s->diff_prev_rad_s[0]);
        s_z = p->blend_leak * s->slope_rad[1] + half * (dr + s->diff_prev_rad_s[1]);
        s->slope_rad[0] = s_y;
        s->slope_rad[1] = s_z;
        s->diff_prev_rad_s[0] = dq;
        s->diff_prev_rad_s[1] = dr;
        e2 = e2 + gain(p, t_s, p->blend_att, 1) * s_y;
        e3 = e3 + gain(p, t_s, p->blend_att, 2) * s_z;
        qr = qr + gain(p, t_s, p->blend_rate, 1) * dq;
        rr = rr + gain(p, t_s, p->blend_rate, 2) * dr;
    }
    /* eq. 47-49 */
    ki = gain(p, t_s, p->ki, 1);
    integ = s->integral_rad_s + e2 * p->dt_s;
    if (ki > 0.0) integ = clamp(integ, -p->int_limit_rad_s, p->int_limit_rad_s);
    s->integral_rad_s = integ;
    t_rcs = -gain(p, t_s, p->kp, 0) * e1 - gain(p, t_s, p->kd, 0) * pr;
    dy = -gain(p, t_s, p->kp, 1) * e2 - ki * integ - gain(p, t_s, p->kd, 1) * qr;
    dz = -gain(p, t_s, p->kp, 2) * e3 - gain(p, t_s, p->kd, 2) * rr;
    dy = sos_run(p, p->sos_pitch, p->n_sos_pitch, t_s, s->z_pitch, dy);
    dz = sos_run(p, p->sos_yaw, p->n_sos_yaw, t_s, s->z_yaw, dz);
    dy = clamp(dy, -p->delta_max_rad, p->delta_max_rad);
    dz = clamp(dz, -p->delta_max_rad, p->delta_max_rad);
    t_rcs = clamp(t_rcs, -p->rcs_max_ftlbf, p->rcs_max_ftlbf);
    out->delta_y_cmd_rad = dy;
    out->delta_z_cmd_rad = dz;
    out->t_rcs_cmd_ftlbf = t_rcs;
    for (i = 0; i < 4; i++) out->q_err[i] = qe[i];
    s->last_cmd[0] = dy;
    s->last_cmd[1] = dz;
    s->last_cmd[2] = t_rcs;
}
