/* Ascent flight controller (eq. 45, 47-49) in C99: the same step as aresim/fsw/controller.py,
 * operation for operation, so that both give the same bits. Pure: no I/O, no clock, no allocation.
 *
 * Quaternion-error PID per axis with gains scheduled on flight time (linear interpolation as
 * numpy's interp), an integral on pitch only, a cascade of second-order sections (direct form II
 * transposed) on the pitch and yaw gimbal commands, their coefficients scheduled on flight time the
 * same way, then the gimbal and RCS limits. A blended controller (beyond the paper) also reads the
 * aft-skirt rate gyros: the filtered rate difference omega_aft - omega_iu, weighted, joins the rate,
 * and its leaky integral (the bending-slope estimate), weighted, joins the attitude error; the
 * paper's structure has both weights zero.
 */
#ifndef ARESIM_FSW_CONTROLLER_H
#define ARESIM_FSW_CONTROLLER_H

#include <stdint.h>

#define FSW_MAX_GAINS 64      /* breakpoints of the gain schedule */
#define FSW_MAX_SECTIONS 8    /* bending-filter sections per axis */
#define FSW_MAX_FILTER_SETS 16 /* breakpoints of the filter schedule */
#define FSW_AXES 3            /* roll, pitch, yaw */

typedef struct {
    double dt_s;
    double int_limit_rad_s;
    double delta_max_rad;
    double rcs_max_ftlbf;
    int n_gains;
    int n_sos_pitch;
    int n_sos_yaw;
    int n_filter_sets;
    double gain_t_s[FSW_MAX_GAINS];
    double kp[FSW_MAX_GAINS][FSW_AXES];   /* roll ft-lbf/rad, pitch and yaw rad/rad */
    double ki[FSW_MAX_GAINS][FSW_AXES];
    double kd[FSW_MAX_GAINS][FSW_AXES];   /* per rad/s */
    double filter_t_s[FSW_MAX_FILTER_SETS];
    double sos_pitch[FSW_MAX_FILTER_SETS][FSW_MAX_SECTIONS][6]; /* b0 b1 b2 a0 a1 a2, a0 = 1, per set */
    double sos_yaw[FSW_MAX_FILTER_SETS][FSW_MAX_SECTIONS][6];
    int n_sos_blend;
    double blend_rate[FSW_MAX_GAINS][FSW_AXES]; /* weight of the filtered rate difference in the fed-back rate */
    double blend_att[FSW_MAX_GAINS][FSW_AXES];  /* weight of the slope estimate in the attitude error */
    double blend_leak;            /* per-cycle factor of the slope estimate's leaky integral */
    double sos_blend[FSW_MAX_SECTIONS][6]; /* sections on the rate difference (pitch and yaw alike) */
} fsw_params;

typedef struct {
    double integral_rad_s;                   /* pitch integral of 2 q2e */
    double z_pitch[2 * FSW_MAX_SECTIONS];    /* two states per section */
    double z_yaw[2 * FSW_MAX_SECTIONS];
    double last_cmd[3];                      /* delta_y_rad, delta_z_rad, t_rcs_ftlbf: held on bad input */
    double slope_rad[2];                     /* bending-slope estimates, pitch and yaw */
    double diff_prev_rad_s[2];               /* filtered rate differences of the cycle before */
    double z_blend_pitch[2 * FSW_MAX_SECTIONS];
    double z_blend_yaw[2 * FSW_MAX_SECTIONS];
} fsw_state;

/* the measurement: attitude (scalar last) and body rates at the instrument unit, body rates at the
 * aft skirt */
typedef struct {
    double q_meas_bi[4];
    double omega_meas_b_rad_s[3];
    double omega_aft_meas_b_rad_s[3];
} fsw_imu;

typedef struct {
    double delta_y_cmd_rad;
    double delta_z_cmd_rad;
    double t_rcs_cmd_ftlbf;
    double q_err[4];
    int held;    /* 1: the inputs were not finite and the last command was held */
} fsw_output;

void fsw_reset(fsw_state *s);

/* numpy's interp of a scalar x (and numba's facsimile of it): the same bracket and formula */
double fsw_interp(double x, const double *xp, const double *fp, int n, int fp_stride);

/* whether the controller reads the aft-skirt rate gyros (a blend weight is not zero); the paper's
 * structure does not, and its imu's aft rates may then be anything */
int fsw_reads_aft_gyros(const fsw_params *p);

/* one control cycle at t_s; imu or q_cmd NULL, or holding a non-finite value it reads, holds the last command */
void fsw_step(const fsw_params *p, fsw_state *s, double t_s, const fsw_imu *imu, const double *q_cmd,
              fsw_output *out);

#endif
