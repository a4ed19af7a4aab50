/* The C side of the contract, exercised by tests/test_contract_c.py:
 *
 *   contract_test STATE.bin COMMAND.bin
 *
 * decodes a vehicle/state payload (as recorded), prints some of its fields, checks that encoding the
 * struct again gives the same bytes, and writes a control/command payload computed from it. A
 * payload that breaks the contract prints the decoder's code and exits 3.
 */
#include <stdio.h>
#include <stdlib.h>

#include "aresim_msgs.h"

static long read_file(const char *path, uint8_t *buf, size_t cap) {
    FILE *f = fopen(path, "rb");
    size_t n;
    if (!f) return -1;
    n = fread(buf, 1, cap, f);
    fclose(f);
    return (long)n;
}

int main(int argc, char **argv) {
    static uint8_t in[65536], again[ARESIM_VEHICLESTATE_MAX_BYTES], out[ARESIM_CONTROLCOMMAND_MAX_BYTES];
    aresim_VehicleState s;
    aresim_ControlCommand c;
    long n;
    int rc, k;
    FILE *f;
    if (argc != 3) {
        fprintf(stderr, "usage: %s STATE.bin COMMAND.bin\n", argv[0]);
        return 2;
    }
    n = read_file(argv[1], in, sizeof in);
    if (n < 0) {
        fprintf(stderr, "%s: cannot read\n", argv[1]);
        return 2;
    }
    rc = aresim_VehicleState_decode(&s, in, (size_t)n);
    if (rc != ARESIM_OK) {
        printf("decode %d\n", rc);
        return 3;
    }
    printf("frame %lld\nseq %lld\nstamp_ns %lld\nt_s %.17g\n", (long long)s.frame, (long long)s.seq,
           (long long)s.stamp_ns, s.t_s);
    printf("r_eci_ft %.17g %.17g %.17g\n", s.r_eci_ft[0], s.r_eci_ft[1], s.r_eci_ft[2]);
    printf("q_bi %.17g %.17g %.17g %.17g\n", s.q_bi[0], s.q_bi[1], s.q_bi[2], s.q_bi[3]);
    printf("eta1 %.17g\ndelta_y %.17g\n", s.eta[0], s.delta_y_achieved_rad);
    k = aresim_VehicleState_encode(&s, again, sizeof again);
    printf("reencoded %s\n", (k == n && memcmp(again, in, (size_t)n) == 0) ? "identical" : "DIFFERENT");

    memset(&c, 0, sizeof c);
    c.t_s = s.t_s;
    c.frame = s.frame;
    c.seq = 7;
    c.stamp_ns = s.stamp_ns + 1000;
    c.delta_y_cmd_rad = -0.5 * s.omega_b_rad_s[1];
    c.delta_z_cmd_rad = 0.25 * s.omega_b_rad_s[2];
    c.t_rcs_cmd_ftlbf = -1.0e3 * s.omega_b_rad_s[0];
    c.q_err[0] = 0.0;
    c.q_err[1] = 0.0;
    c.q_err[2] = 0.0;
    c.q_err[3] = 1.0;
    c.held = 0;
    c.imu_frame = s.frame;
    k = aresim_ControlCommand_encode(&c, out, sizeof out);
    f = fopen(argv[2], "wb");
    if (k < 0 || !f || fwrite(out, 1, (size_t)k, f) != (size_t)k) {
        fprintf(stderr, "%s: cannot write\n", argv[2]);
        return 2;
    }
    fclose(f);
    printf("command %d bytes\n", k);
    return 0;
}
