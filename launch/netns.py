"""Simulated hosts on one Linux machine: network namespaces on a bridge, for multi-host launches.

    sudo python -m aresim.launch.netns up [N]    # N namespaces aresim_h1..N on bridge aresim_br0 (default 2)
    sudo python -m aresim.launch.netns down

Layout (``launch/multihost.toml`` uses it): the bridge ``aresim_br0`` holds 10.77.0.1/24 in the root
namespace (where the launcher and its Zenoh router run); namespace ``aresim_hI`` has ``eth0`` =
10.77.0.(10 + I)/24 and its own loopback, so a node inside reaches the others only through the
router at tcp/10.77.0.1:7447, as on separate machines. Needs root (CAP_NET_ADMIN).
"""
import subprocess
import sys

BRIDGE = "aresim_br0"
PREFIX = "aresim_h"
SUBNET = "10.77.0"
ROUTER_IP = f"{SUBNET}.1"


def _ip(*args, check=True):
    r = subprocess.run(["ip", *args], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")
    return r


def namespaces():
    r = _ip("netns", "list", check=False)
    return sorted(line.split()[0] for line in r.stdout.splitlines() if line.startswith(PREFIX))


def up(n=2):
    """Create (or recreate) the bridge and n namespaces; returns their names."""
    down()
    _ip("link", "add", BRIDGE, "type", "bridge")
    _ip("addr", "add", f"{ROUTER_IP}/24", "dev", BRIDGE)
    _ip("link", "set", BRIDGE, "up")
    names = []
    for i in range(1, n + 1):
        ns, host_if = f"{PREFIX}{i}", f"aresim_v{i}"
        _ip("netns", "add", ns)
        _ip("link", "add", host_if, "type", "veth", "peer", "name", "eth0", "netns", ns)
        _ip("link", "set", host_if, "master", BRIDGE)
        _ip("link", "set", host_if, "up")
        _ip("-n", ns, "addr", "add", f"{SUBNET}.{10 + i}/24", "dev", "eth0")
        _ip("-n", ns, "link", "set", "eth0", "up")
        _ip("-n", ns, "link", "set", "lo", "up")
        names.append(ns)
    return names


def down():
    for ns in namespaces():
        _ip("netns", "del", ns, check=False)
    for i in range(1, 17):
        _ip("link", "del", f"aresim_v{i}", check=False)
    _ip("link", "del", BRIDGE, check=False)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    usage = "usage: python -m aresim.launch.netns up [N] | down"
    if not argv or argv[0] not in ("up", "down") or len(argv) > (2 if argv[0] == "up" else 1):
        print(usage, file=sys.stderr)
        return 2
    n = 2
    if len(argv) == 2:
        if not argv[1].isdigit() or not 1 <= int(argv[1]) <= 16:
            print(f"python -m aresim.launch.netns: error: N must be a whole number from 1 to 16, got {argv[1]!r}",
                  file=sys.stderr)
            return 2
        n = int(argv[1])
    try:
        if argv[0] == "up":
            names = up(n)
            print(f"bridge {BRIDGE} {ROUTER_IP}/24; namespaces: {', '.join(names)}")
        else:
            down()
    except RuntimeError as e:
        print(f"aresim.launch.netns: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
