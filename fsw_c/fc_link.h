/* The flight-computer link's datagram (docs/hil.md), little-endian:
 *
 *   0  u32 magic 0x4C434641 ("AFCL")   4  u16 version   6  u16 kind   8  u32 seq (per sender)
 *  12  i64 frame (the control cycle)  20  u32 compute_ns (command: the step's time on the computer)
 *  24  u32 rejected (command: bad datagrams the computer has refused so far)
 *  28  u32 repeats (command: duplicate or old cycles it has seen so far)
 *  32  u16 length of part a           34  u16 length of part b
 *  36  part a, part b: contract payloads (cycle: aresim.Imu, aresim.GuidanceCommand, either may be
 *      empty; command: aresim.ControlCommand)
 *  then u32 CRC-32 (zlib's) of every byte before it
 */
#ifndef ARESIM_FSW_FC_LINK_H
#define ARESIM_FSW_FC_LINK_H

#include <stddef.h>
#include <stdint.h>

#define FCL_MAGIC 0x4C434641u
#define FCL_VERSION 1u
#define FCL_HEADER_BYTES 36u
#define FCL_MAX_BYTES 512u
#define FCL_KIND_CYCLE 1u    /* bridge -> computer: the inputs of one cycle */
#define FCL_KIND_COMMAND 2u  /* computer -> bridge: the command of that cycle */
#define FCL_KIND_STOP 3u     /* bridge -> computer: leave */
#define FCL_KIND_START 4u    /* bridge -> computer: a flight begins (reset); answered with the same kind */

typedef struct {
    uint32_t kind, seq, compute_ns, rejected, repeats;
    int64_t frame;
    const uint8_t *a, *b;
    uint32_t len_a, len_b;
} fcl_packet;

/* 0, or -1 for a datagram that is not a whole, intact packet of this version */
int fcl_decode(fcl_packet *p, const uint8_t *buf, size_t len);

/* the datagram's length, or -1 when it does not fit in cap */
int fcl_encode(const fcl_packet *p, uint8_t *buf, size_t cap);

#endif
