"""Link faults of a launch: every Zenoh link of a faulted node goes through a delaying relay
process (``launch/linkem.py``), started before the nodes and stopped after them."""
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from .ports import free_port_base
from .spec import LaunchError


def start_relays(spec, n_children, nodes, say):
    """Start one relay per link-faulted node and rewrite the session specs ``nodes`` (name -> spec)
    so that its links pass through it; returns [(node, process, stats file)]."""
    relays = []
    used = set(range(spec.base_port, spec.base_port + n_children + 2))
    for name, f in spec.faults.items():
        if not {"link_delay_ms", "link_jitter_ms"} & f.keys():
            continue
        pairs = []

        def relay_for(ep):
            scheme, _, addr = ep.partition("/")
            host, _, port = addr.rpartition(":")
            rp = free_port_base(1, host)
            while rp in used:
                rp = free_port_base(1, host)
            used.add(rp)
            pairs.append((f"{host}:{rp}", f"{host}:{port}"))
            return f"{scheme}/{host}:{rp}"
        me = nodes[name]
        me["connect"] = [relay_for(ep) for ep in me["connect"]]   # the node's own connections
        if me["listen"]:                                          # and every connection to it
            inbound = relay_for(me["listen"][0])
            for other, ns in nodes.items():
                if other != name:
                    ns["connect"] = [inbound if ep == me["listen"][0] else ep for ep in ns["connect"]]
        stats = tempfile.NamedTemporaryFile(prefix=f"linkem-{name}-", suffix=".json", delete=False)
        stats.close()
        cmd = [sys.executable, "-m", "aresim.launch.linkem", "--delay-ms", repr(f.get("link_delay_ms", 0.0)),
               "--jitter-ms", repr(f.get("link_jitter_ms", 0.0)), "--seed", str(int(f.get("seed", 1))),
               "--stats", stats.name]
        for lis, to in pairs:
            cmd += ["--listen", lis, "--to", to]
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                env=dict(os.environ, ARESIM_PARENT_PID=str(os.getpid())), start_new_session=True)
        line = proc.stdout.readline().decode().strip()
        if line != "ready":
            err = proc.stderr.read().decode().strip() if proc.poll() is not None else "no ready line"
            proc.kill()
            stop_relays(relays)
            raise LaunchError(f"link fault of node '{name}': the relay did not start: {err}")
        relays.append((name, proc, stats.name))
        say(f"link fault: every Zenoh link of node '{name}' through a relay adding "
            f"{f.get('link_delay_ms', 0.0):g} +- {f.get('link_jitter_ms', 0.0):g} ms ({len(pairs)} links)")
    return relays


def stop_relays(relays):
    """Stop the relays; returns {node: the relay's statistics} of those that wrote them."""
    out = {}
    for name, proc, stats in relays:
        proc.terminate()
        try:
            proc.wait(5.0)
            out[name] = json.loads(Path(stats).read_text())
        except (subprocess.TimeoutExpired, ValueError, OSError):
            proc.kill()
        Path(stats).unlink(missing_ok=True)
    return out
