/* aresim_fc: the flight computer on the link of docs/hil.md.
 *
 *   aresim_fc --params FILE [--listen HOST:PORT] [--stale-limit N] [--stale-policy hold|zero]
 *             [--allow-network]
 *
 * Loads and checks the parameter block (aresim export-fsw), binds a UDP socket (loopback unless
 * --allow-network), prints "aresim_fc: listening HOST:PORT" and answers every cycle datagram with
 * the command of that cycle, to the address it came from. A repeated cycle gets the same reply
 * again (the bridge resends when a reply is lost); an older one is ignored. A start datagram resets
 * it for a new flight, a stop one ends it. Bad input: one line, exit 2.
 */
#define _POSIX_C_SOURCE 200809L
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>
#ifdef __linux__
#include <signal.h>
#include <sys/prctl.h>
#endif

#include "fc_cycle.h"
#include "fc_link.h"
#include "params.h"

#define PARAMS_MAX_BYTES 65536

static int usage_error(const char *text, const char *value) {
    fprintf(stderr, "aresim_fc: %s%s\n", text, value ? value : "");
    return 2;
}

static int64_t now_ns(clockid_t clock) {
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static int load_params(const char *path, fsw_params *p) {
    static uint8_t buf[PARAMS_MAX_BYTES];
    char why[160];
    size_t n;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "aresim_fc: --params %s: cannot read (%s)\n", path, strerror(errno));
        return 2;
    }
    n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    if (fsw_params_parse(p, buf, n, why, sizeof why) != 0) {
        fprintf(stderr, "aresim_fc: --params %s: %s\n", path, why);
        return 2;
    }
    return 0;
}

static int parse_address(const char *text, struct sockaddr_in *a, int allow_network) {
    char host[64];
    const char *colon = strrchr(text, ':');
    char *end;
    long port;
    if (colon == NULL || (size_t)(colon - text) >= sizeof host) return -1;
    memcpy(host, text, (size_t)(colon - text));
    host[colon - text] = '\0';
    port = strtol(colon + 1, &end, 10);
    if (*end != '\0' || end == colon + 1 || port < 0 || port > 65535) return -1;
    memset(a, 0, sizeof *a);
    a->sin_family = AF_INET;
    a->sin_port = htons((uint16_t)port);
    if (inet_pton(AF_INET, host, &a->sin_addr) != 1) return -1;
    if (!allow_network && (ntohl(a->sin_addr.s_addr) >> 24) != 127u) return -2;
    return 0;
}

typedef struct {
    int sock;
    fsw_params params;
    int stale_limit, stale_zero;
    fc_computer fc;
    uint32_t seq, rejected, repeats;
    int64_t last_frame;
    uint8_t reply[FCL_MAX_BYTES];
    int reply_len;
} fc_loop;

static void answer(fc_loop *L, const fcl_packet *in, int64_t rx_mono_ns) {
    aresim_Imu imu;
    aresim_GuidanceCommand g;
    aresim_ControlCommand cmd;
    uint8_t payload[ARESIM_CONTROLCOMMAND_MAX_BYTES];
    fcl_packet out;
    int n;
    if ((in->len_a && aresim_Imu_decode(&imu, in->a, in->len_a) != ARESIM_OK) ||
        (in->len_b && aresim_GuidanceCommand_decode(&g, in->b, in->len_b) != ARESIM_OK)) {
        L->rejected++;
        return;
    }
    if (in->len_a) fc_take_imu(&L->fc, &imu);
    if (in->len_b) fc_take_guidance(&L->fc, &g);
    fc_cycle(&L->fc, in->frame, &cmd);
    cmd.seq = L->seq;
    cmd.stamp_ns = now_ns(CLOCK_REALTIME);
    n = aresim_ControlCommand_encode(&cmd, payload, sizeof payload);
    memset(&out, 0, sizeof out);
    out.kind = FCL_KIND_COMMAND;
    out.seq = L->seq++;
    out.frame = in->frame;
    out.rejected = L->rejected;
    out.repeats = L->repeats;
    out.a = payload;
    out.len_a = (uint32_t)n;
    out.compute_ns = (uint32_t)(now_ns(CLOCK_MONOTONIC) - rx_mono_ns);
    L->reply_len = fcl_encode(&out, L->reply, sizeof L->reply);
    L->last_frame = in->frame;
}

/* a new flight (the bridge says so before its first cycle): the state of the last one is dropped,
 * so that a computer left running serves the next run from its first frame */
static void start_flight(fc_loop *L, const struct sockaddr_in *to, socklen_t to_len) {
    uint8_t ack[FCL_HEADER_BYTES + 4];
    fcl_packet out;
    int n;
    fc_init(&L->fc, &L->params, L->stale_limit, L->stale_zero);
    L->last_frame = -1;
    L->reply_len = 0;
    memset(&out, 0, sizeof out);
    out.kind = FCL_KIND_START;
    out.seq = L->seq++;
    out.frame = -1;
    out.rejected = L->rejected;
    out.repeats = L->repeats;
    n = fcl_encode(&out, ack, sizeof ack);
    sendto(L->sock, ack, (size_t)n, 0, (const struct sockaddr *)to, to_len);
}

static int serve(fc_loop *L) {
    static uint8_t buf[FCL_MAX_BYTES];
    struct sockaddr_in from;
    socklen_t from_len;
    fcl_packet in;
    ssize_t n;
    int64_t rx;
    for (;;) {
        from_len = sizeof from;
        n = recvfrom(L->sock, buf, sizeof buf, 0, (struct sockaddr *)&from, &from_len);
        rx = now_ns(CLOCK_MONOTONIC);
        if (n < 0) {
            if (errno == EINTR) continue;
            perror("aresim_fc: recvfrom");
            return 1;
        }
        if (fcl_decode(&in, buf, (size_t)n) != 0 || in.kind < FCL_KIND_CYCLE || in.kind > FCL_KIND_START ||
            in.kind == FCL_KIND_COMMAND) {
            L->rejected++;
            continue;
        }
        if (in.kind == FCL_KIND_STOP) return 0;
        if (in.kind == FCL_KIND_START) {
            start_flight(L, &from, from_len);
            continue;
        }
        if (in.frame <= L->last_frame) {
            L->repeats++;
            if (in.frame != L->last_frame) continue;
        } else {
            answer(L, &in, rx);
        }
        if (L->reply_len > 0)
            sendto(L->sock, L->reply, (size_t)L->reply_len, 0, (struct sockaddr *)&from, from_len);
    }
}

int main(int argc, char **argv) {
    static fc_loop L;
    const char *params_path = NULL, *listen_at = "127.0.0.1:0";
    long stale_limit = 5;
    int stale_zero = 0, allow_network = 0, i, rc;
    struct sockaddr_in addr;
    socklen_t addr_len = sizeof addr;
    char *end;
    for (i = 1; i < argc; i++) {
        const char *arg = argv[i], *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(arg, "--allow-network") == 0) {
            allow_network = 1;
            continue;
        }
        if (val == NULL) return usage_error("missing value after ", arg);
        i++;
        if (strcmp(arg, "--params") == 0) {
            params_path = val;
        } else if (strcmp(arg, "--listen") == 0) {
            listen_at = val;
        } else if (strcmp(arg, "--stale-limit") == 0) {
            stale_limit = strtol(val, &end, 10);
            if (*end != '\0' || stale_limit < 1 || stale_limit > 1000000)
                return usage_error("--stale-limit must be a whole number of cycles >= 1, got ", val);
        } else if (strcmp(arg, "--stale-policy") == 0) {
            if (strcmp(val, "hold") != 0 && strcmp(val, "zero") != 0)
                return usage_error("--stale-policy must be hold or zero, got ", val);
            stale_zero = strcmp(val, "zero") == 0;
        } else {
            return usage_error("unknown option ", arg);
        }
    }
    if (params_path == NULL) return usage_error("--params FILE is required", NULL);
    rc = parse_address(listen_at, &addr, allow_network);
    if (rc == -2) return usage_error("--listen is not on loopback (add --allow-network for a real link): ", listen_at);
    if (rc != 0) return usage_error("--listen must be IPV4:PORT, got ", listen_at);
    if (load_params(params_path, &L.params) != 0) return 2;
#ifdef __linux__
    prctl(PR_SET_PDEATHSIG, SIGTERM);  /* a computer started by the bridge leaves with it */
#endif
    L.sock = socket(AF_INET, SOCK_DGRAM, 0);
    if (L.sock < 0 || bind(L.sock, (struct sockaddr *)&addr, sizeof addr) != 0) {
        fprintf(stderr, "aresim_fc: --listen %s: cannot bind (%s)\n", listen_at, strerror(errno));
        return 2;
    }
    getsockname(L.sock, (struct sockaddr *)&addr, &addr_len);
    L.stale_limit = (int)stale_limit;
    L.stale_zero = stale_zero;
    fc_init(&L.fc, &L.params, L.stale_limit, L.stale_zero);
    L.last_frame = -1;
    {
        char host[INET_ADDRSTRLEN];
        inet_ntop(AF_INET, &addr.sin_addr, host, sizeof host);
        printf("aresim_fc: listening %s:%u\n", host, (unsigned)ntohs(addr.sin_port));
        fflush(stdout);
    }
    rc = serve(&L);
    close(L.sock);
    return rc;
}
