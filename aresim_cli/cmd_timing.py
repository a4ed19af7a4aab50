"""``aresim timing``: fly the node set in real time and report its timing (per node rate, period
jitter, overruns and compute time; per link latency and losses; end-to-end sensor -> actuator
latency; the machine's floor: raw Zenoh round trip and sleep wake-up lateness). See docs/hil.md."""
import json
import sys

from aresim.argtypes import positive, rt_priority
from aresim.cli.main import UserError, add_fault_options, make_parent, output_path
from aresim.outfile import write_whole


def register(sub):
    p = sub.add_parser("timing", help="real-time timing of the node set (jitter, latency, overruns)",
                       description="Fly the node set on the realtime clock and report its timing as a table "
                                   "(and JSON). Exit 0 when the flight completed, 1 when a node failed.")
    p.add_argument("--duration", type=positive, default=10.0, help="seconds of flight (default 10)")
    p.add_argument("--json", default=None, metavar="FILE", help="write the timing report to this JSON file")
    p.add_argument("--config", default=None, metavar="FILE", help="launch file (default launch/reference.toml)")
    p.add_argument("--port-base", default="auto", metavar="PORT",
                   help="first TCP port of the loopback mesh (default 'auto': a free range)")
    add_fault_options(p)
    p.add_argument("--rt-priority", type=rt_priority, default=None, metavar="N",
                   help="run the nodes SCHED_FIFO at priority N (1..99; 0 = off; default: the launch file's)")
    p.add_argument("--no-floor", action="store_true", help="skip the Zenoh ping-pong and sleep-loop floor")
    p.set_defaults(func=run)


def run(args):
    from aresim.launch.faults import FaultSpecError, check_times
    from aresim.launch.spec import LaunchError, apply_fault_options, check_graph, check_spec, load_spec, set_port_base
    from aresim.launch.timing import run_timing, table
    try:
        spec = load_spec(args.config, clock="realtime")
        spec.clock = "realtime"
        if args.duration > 600:
            raise LaunchError(f"--duration must be at most 600 s, got {args.duration:g}")
        spec.duration_s = args.duration
        if spec.router is None:
            set_port_base(spec, args.port_base)
        apply_fault_options(spec, args.fault, args.restart)
        if args.rt_priority is not None:
            spec.rt_priority = args.rt_priority
        check_spec(spec)
        from aresim.vehicle import check_duration
        from aresim.vehicle import load as load_vehicle
        veh = load_vehicle(spec.vehicle or None, wind=spec.wind)  # bad vehicle data: one line, before any process
        check_duration(veh, spec.duration_s)
        check_times(spec.faults, spec.duration_s, "--fault (or [[fault]])")
        check_graph(spec, veh)  # the graph, node options and prefixes, as launch --check
        if args.json:
            output_path(args.json, "--json", inputs=((spec.path, "the launch file"), (spec.vehicle or None, "the vehicle file")))
    except (LaunchError, OSError, FaultSpecError) as e:
        raise UserError(str(e)) from None
    try:
        code, rep, _summary = run_timing(spec, out=sys.stderr, floor=not args.no_floor)
    except LaunchError as e:
        raise UserError(str(e)) from None
    if rep is None:
        print("aresim timing: interrupted: no timing report" if code == 130 else
              "aresim timing: the flight failed: no timing report", file=sys.stderr)
        return code
    print(table(rep))
    if args.json:
        make_parent(args.json)
        write_whole(args.json, json.dumps(rep, indent=1))
    return code
