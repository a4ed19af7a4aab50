#include "params.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>

#include "bytes_le.h"
#include "crc32.h"

static int fail(char *why, size_t cap, const char *text, ...) {
    va_list ap;
    va_start(ap, text);
    vsnprintf(why, cap, text, ap);
    va_end(ap);
    return -1;
}

static void take(double *dst, int n, const uint8_t **at) {
    int i;
    for (i = 0; i < n; i++, *at += 8) dst[i] = le_f64(*at);
}

int fsw_params_parse(fsw_params *p, const uint8_t *buf, size_t len, char *why, size_t cap) {
    uint32_t ng, np, ny, nf, nb, payload, want, crc;
    const uint8_t *at;
    int i, k;
    if (len < FSW_PARAMS_HEADER_BYTES + 4u) return fail(why, cap, "%lu bytes, shorter than a header", (unsigned long)len);
    if (memcmp(buf, "AFSW", 4) != 0) return fail(why, cap, "not a parameter block (magic)");
    if (le_u16(buf + 4) != FSW_PARAMS_VERSION)
        return fail(why, cap, "version %lu, this program reads version %lu", (unsigned long)le_u16(buf + 4),
                    (unsigned long)FSW_PARAMS_VERSION);
    ng = le_u32(buf + 8);
    np = le_u32(buf + 12);
    ny = le_u32(buf + 16);
    nf = le_u32(buf + 20);
    nb = le_u32(buf + 24);
    payload = le_u32(buf + 28);
    if (len != (size_t)FSW_PARAMS_HEADER_BYTES + payload + 4u)
        return fail(why, cap, "length %lu, the header says %lu", (unsigned long)len,
                    (unsigned long)FSW_PARAMS_HEADER_BYTES + payload + 4ul);
    crc = le_u32(buf + FSW_PARAMS_HEADER_BYTES + payload);
    if (crc != fsw_crc32(buf, FSW_PARAMS_HEADER_BYTES + payload))
        return fail(why, cap, "checksum 0x%08lx, the data give 0x%08lx", (unsigned long)crc,
                    (unsigned long)fsw_crc32(buf, FSW_PARAMS_HEADER_BYTES + payload));
    if (ng < 1 || ng > FSW_MAX_GAINS) return fail(why, cap, "n_gains %lu outside 1..%d", (unsigned long)ng, FSW_MAX_GAINS);
    if (np < 1 || np > FSW_MAX_SECTIONS || ny < 1 || ny > FSW_MAX_SECTIONS)
        return fail(why, cap, "filter sections %lu / %lu outside 1..%d", (unsigned long)np, (unsigned long)ny,
                    FSW_MAX_SECTIONS);
    if (nf < 1 || nf > FSW_MAX_FILTER_SETS)
        return fail(why, cap, "n_filter_sets %lu outside 1..%d", (unsigned long)nf, FSW_MAX_FILTER_SETS);
    if (nb < 1 || nb > FSW_MAX_SECTIONS)
        return fail(why, cap, "rate-difference sections %lu outside 1..%d", (unsigned long)nb, FSW_MAX_SECTIONS);
    want = 8u * (4u + ng * 16u + nf + nf * (np + ny) * 6u + 1u + nb * 6u);
    if (payload != want) return fail(why, cap, "payload %lu bytes, the counts need %lu", (unsigned long)payload, (unsigned long)want);
    at = buf + FSW_PARAMS_HEADER_BYTES;
    p->n_gains = (int)ng;
    p->n_sos_pitch = (int)np;
    p->n_sos_yaw = (int)ny;
    p->n_filter_sets = (int)nf;
    p->n_sos_blend = (int)nb;
    take(&p->dt_s, 1, &at);
    take(&p->int_limit_rad_s, 1, &at);
    take(&p->delta_max_rad, 1, &at);
    take(&p->rcs_max_ftlbf, 1, &at);
    take(p->gain_t_s, (int)ng, &at);
    for (i = 0; i < (int)ng; i++) take(p->kp[i], FSW_AXES, &at);
    for (i = 0; i < (int)ng; i++) take(p->ki[i], FSW_AXES, &at);
    for (i = 0; i < (int)ng; i++) take(p->kd[i], FSW_AXES, &at);
    take(p->filter_t_s, (int)nf, &at);
    for (k = 0; k < (int)nf; k++)
        for (i = 0; i < (int)np; i++) take(p->sos_pitch[k][i], 6, &at);
    for (k = 0; k < (int)nf; k++)
        for (i = 0; i < (int)ny; i++) take(p->sos_yaw[k][i], 6, &at);
    for (i = 0; i < (int)ng; i++) take(p->blend_rate[i], FSW_AXES, &at);
    for (i = 0; i < (int)ng; i++) take(p->blend_att[i], FSW_AXES, &at);
    take(&p->blend_leak, 1, &at);
    for (i = 0; i < (int)nb; i++) take(p->sos_blend[i], 6, &at);
    if (!(p->dt_s > 0.0) || !isfinite(p->dt_s)) return fail(why, cap, "dt_s is not positive");
    for (i = 1; i < (int)ng; i++)
        if (!(p->gain_t_s[i] > p->gain_t_s[i - 1]))
            return fail(why, cap, "gain_t_s[%d] does not increase", i);
    for (i = 1; i < (int)nf; i++)
        if (!(p->filter_t_s[i] > p->filter_t_s[i - 1]))
            return fail(why, cap, "filter_t_s[%d] does not increase", i);
    return 0;
}
