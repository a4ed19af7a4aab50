#include "fc_cycle.h"

#include <string.h>

void fc_init(fc_computer *fc, const fsw_params *p, int stale_limit_cycles, int stale_zero) {
    memset(fc, 0, sizeof *fc);
    fc->params = *p;
    fsw_reset(&fc->state);
    fc->stale_limit_cycles = stale_limit_cycles;
    fc->stale_zero = stale_zero;
    fc->imu_frame = -1;
    fc->guidance_frame = -1;
}

void fc_take_imu(fc_computer *fc, const aresim_Imu *m) {
    if (m->frame <= fc->imu_frame) return;
    fc->imu_frame = m->frame;
    memcpy(fc->imu.q_meas_bi, m->q_meas_bi, sizeof fc->imu.q_meas_bi);
    memcpy(fc->imu.omega_meas_b_rad_s, m->omega_meas_b_rad_s, sizeof fc->imu.omega_meas_b_rad_s);
    if (m->has_omega_aft_meas_b_rad_s)
        memcpy(fc->imu.omega_aft_meas_b_rad_s, m->omega_aft_meas_b_rad_s, sizeof fc->imu.omega_aft_meas_b_rad_s);
    else  /* no aft-skirt gyros: a controller that reads them holds its command */
        fc->imu.omega_aft_meas_b_rad_s[0] = fc->imu.omega_aft_meas_b_rad_s[1] = fc->imu.omega_aft_meas_b_rad_s[2] = NAN;
}

void fc_take_guidance(fc_computer *fc, const aresim_GuidanceCommand *m) {
    if (m->frame <= fc->guidance_frame) return;
    fc->guidance_frame = m->frame;
    memcpy(fc->q_cmd, m->q_cmd, sizeof fc->q_cmd);
}

void fc_cycle(fc_computer *fc, int64_t k, aresim_ControlCommand *cmd) {
    fsw_output out;
    const fsw_imu *imu = fc->imu_frame >= 0 ? &fc->imu : NULL;
    int zero = 0;
    double t_s = (double)k * fc->params.dt_s;
    if (imu != NULL && k - fc->imu_frame > fc->stale_limit_cycles) {
        fc->stale_cycles++;
        zero = fc->stale_zero;
        imu = NULL;  /* the step holds its last command on no valid input */
    }
    fsw_step(&fc->params, &fc->state, t_s, imu, fc->guidance_frame >= 0 ? fc->q_cmd : NULL, &out);
    if (zero) {
        out.delta_y_cmd_rad = 0.0;
        out.delta_z_cmd_rad = 0.0;
        out.t_rcs_cmd_ftlbf = 0.0;
        memset(out.q_err, 0, sizeof out.q_err);
        out.q_err[3] = 1.0;
    }
    memset(cmd, 0, sizeof *cmd);
    cmd->t_s = t_s;
    cmd->frame = k;
    cmd->delta_y_cmd_rad = out.delta_y_cmd_rad;
    cmd->delta_z_cmd_rad = out.delta_z_cmd_rad;
    cmd->t_rcs_cmd_ftlbf = out.t_rcs_cmd_ftlbf;
    memcpy(cmd->q_err, out.q_err, sizeof cmd->q_err);
    cmd->held = out.held || zero;
    cmd->imu_frame = imu != NULL ? fc->imu_frame : -1;
}
