#include "fc_link.h"

#include "bytes_le.h"
#include "crc32.h"

int fcl_decode(fcl_packet *p, const uint8_t *buf, size_t len) {
    size_t body;
    if (len < FCL_HEADER_BYTES + 4u) return -1;
    if (le_u32(buf) != FCL_MAGIC || le_u16(buf + 4) != FCL_VERSION) return -1;
    p->len_a = le_u16(buf + 32);
    p->len_b = le_u16(buf + 34);
    body = FCL_HEADER_BYTES + p->len_a + p->len_b;
    if (len != body + 4u || le_u32(buf + body) != fsw_crc32(buf, body)) return -1;
    p->kind = le_u16(buf + 6);
    p->seq = le_u32(buf + 8);
    p->frame = (int64_t)le_u64(buf + 12);
    p->compute_ns = le_u32(buf + 20);
    p->rejected = le_u32(buf + 24);
    p->repeats = le_u32(buf + 28);
    p->a = buf + FCL_HEADER_BYTES;
    p->b = p->a + p->len_a;
    return 0;
}

int fcl_encode(const fcl_packet *p, uint8_t *buf, size_t cap) {
    size_t body = FCL_HEADER_BYTES + p->len_a + p->len_b;
    if (body + 4u > cap || p->len_a > 0xFFFFu || p->len_b > 0xFFFFu) return -1;
    put_u32(buf, FCL_MAGIC);
    put_u16(buf + 4, FCL_VERSION);
    put_u16(buf + 6, p->kind);
    put_u32(buf + 8, p->seq);
    put_u64(buf + 12, (uint64_t)p->frame);
    put_u32(buf + 20, p->compute_ns);
    put_u32(buf + 24, p->rejected);
    put_u32(buf + 28, p->repeats);
    put_u16(buf + 32, p->len_a);
    put_u16(buf + 34, p->len_b);
    if (p->len_a) memcpy(buf + FCL_HEADER_BYTES, p->a, p->len_a);
    if (p->len_b) memcpy(buf + FCL_HEADER_BYTES + p->len_a, p->b, p->len_b);
    put_u32(buf + body, fsw_crc32(buf, body));
    return (int)(body + 4u);
}
