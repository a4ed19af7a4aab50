#include "batch.h"

#include <string.h>

#include "params.h"

int fsw_run_sequence(const uint8_t *block, size_t len, int n, const double *t_s, const double *imu,
                     const double *q_cmd, double *out, char *why, size_t why_cap) {
    static fsw_params p;
    fsw_state s;
    fsw_imu m;
    fsw_output o;
    double *row;
    int k;
    if (fsw_params_parse(&p, block, len, why, why_cap) != 0) return -1;
    fsw_reset(&s);
    for (k = 0; k < n; k++) {
        memcpy(m.q_meas_bi, imu + 10 * k, sizeof m.q_meas_bi);
        memcpy(m.omega_meas_b_rad_s, imu + 10 * k + 4, sizeof m.omega_meas_b_rad_s);
        memcpy(m.omega_aft_meas_b_rad_s, imu + 10 * k + 7, sizeof m.omega_aft_meas_b_rad_s);
        fsw_step(&p, &s, t_s[k], &m, q_cmd + 4 * k, &o);
        row = out + 8 * k;
        row[0] = o.delta_y_cmd_rad;
        row[1] = o.delta_z_cmd_rad;
        row[2] = o.t_rcs_cmd_ftlbf;
        memcpy(row + 3, o.q_err, sizeof o.q_err);
        row[7] = (double)o.held;
    }
    return 0;
}
