/* Little-endian fields of the parameter block and of the link's packets, byte by byte (no alignment
 * or host byte order assumed, as on a board of another architecture). */
#ifndef ARESIM_FSW_BYTES_LE_H
#define ARESIM_FSW_BYTES_LE_H

#include <stdint.h>
#include <string.h>

static inline uint32_t le_u16(const uint8_t *b) { return (uint32_t)b[0] | (uint32_t)b[1] << 8; }
static inline uint32_t le_u32(const uint8_t *b) {
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}
static inline uint64_t le_u64(const uint8_t *b) { return (uint64_t)le_u32(b) | (uint64_t)le_u32(b + 4) << 32; }
static inline double le_f64(const uint8_t *b) {
    uint64_t u = le_u64(b);
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}
static inline void put_u16(uint8_t *b, uint32_t v) { b[0] = (uint8_t)v; b[1] = (uint8_t)(v >> 8); }
static inline void put_u32(uint8_t *b, uint32_t v) { put_u16(b, v & 0xFFFFu); put_u16(b + 2, v >> 16); }
static inline void put_u64(uint8_t *b, uint64_t v) { put_u32(b, (uint32_t)v); put_u32(b + 4, (uint32_t)(v >> 32)); }

#endif
