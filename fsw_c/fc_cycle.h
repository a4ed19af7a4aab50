/* One cycle of the flight computer: the newest inputs held (sample and hold, as the Python
 * controller node), the stale-sensor policy, the controller step and the command message. Pure. */
#ifndef ARESIM_FSW_FC_CYCLE_H
#define ARESIM_FSW_FC_CYCLE_H

#include "../messages/c/aresim_msgs.h"
#include "controller.h"

typedef struct {
    fsw_params params;
    fsw_state state;
    int stale_limit_cycles;  /* a sample older than this many cycles triggers the policy */
    int stale_zero;          /* policy: 1 centres the gimbal, 0 holds the last command */
    int64_t imu_frame;       /* frame of the sample held, -1: none yet */
    fsw_imu imu;
    int64_t guidance_frame;  /* -1: no attitude command yet */
    double q_cmd[4];
    uint32_t stale_cycles;   /* cycles the policy acted on */
} fc_computer;

void fc_init(fc_computer *fc, const fsw_params *p, int stale_limit_cycles, int stale_zero);
void fc_take_imu(fc_computer *fc, const aresim_Imu *m);
void fc_take_guidance(fc_computer *fc, const aresim_GuidanceCommand *m);

/* the command of cycle k (header fields t_s and frame set; seq and stamp_ns are the sender's) */
void fc_cycle(fc_computer *fc, int64_t k, aresim_ControlCommand *cmd);

#endif
