/* The controller over a whole input sequence in one call, from flat arrays: the entry point of the
 * shared library that a host program calls (the tests, through ctypes). */
#ifndef ARESIM_FSW_BATCH_H
#define ARESIM_FSW_BATCH_H

#include <stddef.h>
#include <stdint.h>

/* n cycles from the reset state: t_s[n], imu[n][10] (q_meas_bi, omega_meas_b_rad_s, omega_aft_meas_b_rad_s), q_cmd[n][4];
 * out[n][8] receives delta_y, delta_z, t_rcs, q_err[4], held (aresim/models/layout.py's order).
 * Returns 0, or -1 when the parameter block is refused (its reason in why). */
int fsw_run_sequence(const uint8_t *block, size_t len, int n, const double *t_s, const double *imu,
                     const double *q_cmd, double *out, char *why, size_t why_cap);

#endif
