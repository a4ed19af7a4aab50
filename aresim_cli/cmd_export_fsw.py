"""``aresim export-fsw``: the C flight computer's parameter block from a vehicle data file."""
import os

from aresim.outfile import write_whole

from .main import UserError, make_parent, output_path


def register(sub):
    p = sub.add_parser("export-fsw", help="write the C flight software's parameter block (gains, filters, limits)")
    p.add_argument("--out", required=True, metavar="F", help="the block to write (fsw_c/params.h describes it)")
    p.add_argument("--vehicle", default=None, metavar="F", help="vehicle data file (default: the Ares-I reference)")
    p.set_defaults(func=run)


def run(args):
    from aresim import vehicle
    from aresim.fsw.export_c import param_block
    output_path(args.out, "--out", inputs=((args.vehicle, "the vehicle file"),))
    veh = vehicle.load(args.vehicle)
    try:
        data = param_block(veh.controller)
        make_parent(args.out)  # a missing folder is made, as every command's output folder is
        write_whole(args.out, data)
    except OSError as e:
        raise UserError(f"--out {args.out}: {e.strerror}") from None
    print(f"aresim export-fsw: {args.out} ({len(data)} bytes, from {os.path.basename(veh.path)})")
    return 0
