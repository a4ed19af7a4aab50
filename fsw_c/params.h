/* The controller's parameter block, written by aresim (aresim/fsw/export_c.py) from the vehicle data
 * file. Little-endian:
 *
 *   0  magic "AFSW"          4  u16 version          6  u16 zero
 *   8  u32 n_gains          12  u32 n_sos_pitch     16  u32 n_sos_yaw     20  u32 n_filter_sets
 *  24  u32 n_sos_blend      28  u32 payload bytes
 *  32  payload, doubles: dt_s, integral_limit_rad_s, delta_max_rad, rcs_max_ftlbf, gain_t_s[n],
 *      kp[n][3], ki[n][3], kd[n][3], filter_t_s[m], sos_pitch[m][np][6], sos_yaw[m][ny][6],
 *      blend_rate[n][3], blend_att[n][3], blend_leak, sos_blend[nb][6]
 *  32 + payload: u32 CRC-32 (zlib's) of every byte before it
 */
#ifndef ARESIM_FSW_PARAMS_H
#define ARESIM_FSW_PARAMS_H

#include <stddef.h>
#include <stdint.h>

#include "controller.h"

#define FSW_PARAMS_VERSION 4u
#define FSW_PARAMS_HEADER_BYTES 32u

/* 0, or -1 with a reason in why (the field that is wrong) */
int fsw_params_parse(fsw_params *p, const uint8_t *buf, size_t len, char *why, size_t why_cap);

#endif
