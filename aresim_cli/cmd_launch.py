"""``aresim launch``: run the distributed node set (one OS process per node, over Zenoh)."""
import sys
from pathlib import Path

from aresim.argtypes import positive, seed
from aresim.cli.foxglove_opts import add_foxglove_options, foxglove_endpoint
from aresim.cli.main import UserError, add_fault_options, output_path, rerun_save_path


def register(sub):
    p = sub.add_parser("launch", help="run the node set (dynamics, sensors, guidance, controller) over Zenoh",
                       description="Start the node set of a launch file, fly, stop every process. "
                                   "Exit 0 when the flight completed, 1 when a node failed, 130 on Ctrl-C.")
    p.add_argument("--clock", choices=("realtime", "lockstep"), default=None,
                   help="realtime: fixed rates on wall time; lockstep: frame by frame, as fast as possible "
                        "and bit-identical to 'aresim run' (default: the launch file's)")
    p.add_argument("--duration", type=positive, default=None, help="seconds of flight (default: the vehicle file's)")
    p.add_argument("--record", default=None, metavar="PATH", help="record every message to this MCAP file")
    p.add_argument("--config", default=None, metavar="FILE",
                   help="launch file (TOML; default launch/reference.toml)")
    p.add_argument("--port-base", default=None, metavar="PORT",
                   help="first TCP port of the loopback mesh (default: the launch file's; 'auto' picks free ones)")
    p.add_argument("--rerun", default="off", metavar="MODE",
                   help="Rerun view of the flight: spawn (native viewer), serve (web viewer on localhost), "
                        "save:PATH (.rrd file) or off (default)")
    p.add_argument("--summary", default=None, metavar="JSON", help="write the run summary to this JSON file")
    p.add_argument("--vehicle", default=None, help="vehicle data file (default: the launch file's)")
    p.add_argument("--wind", default=None, help="wind profile: none, design or gust")
    p.add_argument("--controller", default=None,
                   help="flight controller: paper (the paper's structure) or blended (beyond the paper: IU and "
                        "aft-skirt rate gyros blended); default the launch file's, else the vehicle file's")
    p.add_argument("--sensor-noise", action="store_true",
                   help="the instrument unit's noise and bias of the vehicle file, as 'aresim run --sensor-noise'")
    p.add_argument("--noise-seed", type=seed, default=None, help="seed of the sensor noise")
    p.add_argument("--check", action="store_true",
                   help="check the launch file whole (modules, graph, rates, ports, vehicle data), print the "
                        "graph and exit without starting anything")
    add_foxglove_options(p)
    add_fault_options(p)
    p.set_defaults(func=run)


def run(args):
    from aresim.launch.faults import FaultSpecError, check_times
    from aresim.launch.launcher import run_launch
    from aresim.launch.spec import (
        LaunchError,
        NodeSpec,
        apply_fault_options,
        check_graph,
        check_outputs,
        check_ports,
        check_spec,
        load_spec,
        num,
        recorder_node,
        set_port_base,
        viewer_node,
    )

    try:
        spec = load_spec(args.config, clock=args.clock or None)
        if args.clock:
            spec.clock = args.clock
        if args.duration is not None:
            if args.duration > 600:
                raise LaunchError(f"--duration must be at most 600 s, got {num(args.duration)}")
            spec.duration_s = args.duration
        if args.vehicle:
            if not Path(args.vehicle).exists():
                raise LaunchError(f"vehicle data file {args.vehicle} does not exist")
            spec.vehicle = args.vehicle
        if args.wind:
            from aresim.vehicle import WIND_PROFILES
            if args.wind not in WIND_PROFILES:
                raise LaunchError(f"--wind must be one of {', '.join(WIND_PROFILES)}")
            spec.wind = args.wind
        if args.controller is not None:
            from aresim.vehicle import CONTROLLERS
            if args.controller not in CONTROLLERS:
                raise LaunchError(f"--controller must be one of {', '.join(CONTROLLERS)}, got {args.controller!r}")
            spec.controller = args.controller
        if args.sensor_noise:
            spec.sensor_noise = True
        if args.noise_seed is not None:
            spec.noise_seed = args.noise_seed
        mine = ((spec.path, "the launch file"), (spec.vehicle or None, "the vehicle file"))
        if args.summary:
            rrd = args.rerun[len("save:"):] if args.rerun.startswith("save:") else None
            output_path(args.summary, "--summary", inputs=(*mine, (args.record, "the --record recording"),
                                                            (rrd, "the --rerun file")))
        if args.record:
            out = output_path(args.record, "--record", inputs=mine)
            if any(n.name == "recorder" for n in spec.nodes):
                raise LaunchError("--record: the launch file already has a node named 'recorder'")
            spec.nodes.append(recorder_node(spec, out))
        if args.rerun != "off":
            rerun_save_path(args.rerun, inputs=(*mine, (args.record, "the --record recording")))
            spec.nodes.append(viewer_node(args.rerun))
        fox = foxglove_endpoint(args)
        if fox is not None:
            from aresim.nodes.foxglove_bridge import MODULE, bridge_node_args
            # a sink like the Rerun viewer: it sends no status, so exit and token only
            spec.nodes.append(NodeSpec(name="foxglove", module=MODULE, args=bridge_node_args(fox[1], fox[0]),
                                       ready="stdout", sink=True, heartbeat_timeout_s=0.0, option="--foxglove"))
        if args.port_base is not None:  # once every node is in: one port each
            set_port_base(spec, args.port_base, avoid=(fox[1],) if fox is not None and fox[1] else ())
        apply_fault_options(spec, args.fault, args.restart)
        check_spec(spec)
        check_outputs(spec, ((args.summary, "--summary"),))
        # bad vehicle data: one line naming the field (VehicleDataError, exit 2) before any process starts
        from aresim.vehicle import check_duration
        from aresim.vehicle import load as load_vehicle
        veh = load_vehicle(spec.vehicle or None, wind=spec.wind)
        if spec.duration_s is not None:
            check_duration(veh, spec.duration_s, "--duration (or duration_s)")
        check_times(spec.faults, spec.duration_s or veh.duration_s, "--fault (or [[fault]])")
        lines = check_graph(spec, veh)
        check_ports(spec)
    except (LaunchError, OSError, FaultSpecError) as e:
        raise UserError(str(e)) from None
    if args.check:
        print(f"{Path(spec.path).name}: {len(spec.nodes)} nodes, clock {spec.clock}; every check passed")
        print("\n".join(lines))
        return 0
    try:
        code, _summary = run_launch(spec, out=sys.stderr, summary_path=args.summary)
    except LaunchError as e:
        raise UserError(str(e)) from None
    return code

