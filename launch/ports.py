"""Free loopback ports for a launch: a base with n consecutive ports free, below the ephemeral range."""
import secrets
import socket


class PortError(OSError):
    """No free range of ports."""


def bind_error(host, port):
    """Why nothing can listen on (host, port) of this machine (the OSError, whose errno says: the
    port taken, an address the machine does not have, ...), or None when something can."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as e:
            return e
    return None


def port_free(host, port):
    return bind_error(host, port) is None


def _ephemeral_range():
    try:
        lo, hi = (int(v) for v in open("/proc/sys/net/ipv4/ip_local_port_range").read().split())
        return lo, hi
    except (OSError, ValueError):
        return 32768, 60999  # Linux's default


def free_port_base(n, host="127.0.0.1"):
    """A base port with n free consecutive ports (for tests and concurrent runs), below the kernel's
    ephemeral range: the nodes' own outgoing connections take ports from that range, and one of them
    could take a listening port of the set before its node binds it."""
    lo, hi = _ephemeral_range()
    top, bottom = (lo, 10000) if lo - n > 10000 else (65535, hi + 1)
    for _ in range(200):
        base = bottom + secrets.randbelow(max(1, top - n - bottom))
        if all(port_free(host, base + i) for i in range(n)):
            return base
    raise PortError("no free port range found")
