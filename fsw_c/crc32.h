/* CRC-32 (IEEE 802.3, reflected, as zlib.crc32) with a table built once in static storage. */
#ifndef ARESIM_FSW_CRC32_H
#define ARESIM_FSW_CRC32_H

#include <stddef.h>
#include <stdint.h>

uint32_t fsw_crc32(const uint8_t *buf, size_t len);

#endif
