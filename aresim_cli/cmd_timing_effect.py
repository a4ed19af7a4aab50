"""``aresim timing-effect``: peak attitude error and gimbal against injected loop delay and loss."""
import json

from aresim.argtypes import positive, seed
from aresim.cli.main import UserError, make_parent, output_path
from aresim.outfile import write_whole


def register(sub):
    p = sub.add_parser("timing-effect", help="closed-loop effect of command delay and message loss")
    p.add_argument("--duration", type=positive, default=128.0, help="seconds of flight per case (default 128)")
    p.add_argument("--wind", default="gust", help="wind profile (default gust: the design wind with its gust)")
    p.add_argument("--seed", type=seed, default=1, help="seed of the message-loss draws")
    p.add_argument("--json", default=None, metavar="FILE", help="also write the table as JSON")
    p.set_defaults(func=run, precheck=precheck)


def precheck(args):
    """The options alone, before any compiled code."""
    from aresim import vehicle
    from aresim.analysis.timing_effect import T_FROM_S
    if not T_FROM_S + 1.0 <= args.duration:
        raise UserError(f"--duration must be at least {T_FROM_S + 1:g} s: the peaks are taken from "
                        f"{T_FROM_S:g} s on (after the roll and the pitch-over kick), got {args.duration:g}")
    if args.duration > 600.0:
        raise UserError(f"--duration {args.duration:g} s is longer than any flight (the vehicle data end before 600 s)")
    if args.wind not in vehicle.WIND_PROFILES:
        raise UserError(f"--wind must be one of {', '.join(vehicle.WIND_PROFILES)}, got {args.wind!r}")
    if args.json:
        output_path(args.json, "--json")


def run(args):
    from aresim import vehicle
    from aresim.analysis.timing_effect import T_FROM_S, T_TO_S, effect_table
    veh = vehicle.load(wind=args.wind)
    vehicle.check_duration(veh, args.duration)
    # the loop the prediction linearizes: 60 s, or the flight's last instant if it ends before
    t_margin = min(60.0, args.duration)
    rows, m = effect_table(veh, args.duration, t_margin_s=t_margin, seed=args.seed)
    print(f"closed-loop effect of loop timing ({args.wind} wind, {args.duration:g} s); predicted phase-margin "
          f"loss = omega_c * added delay, omega_c = {m.wc_rad_s:.2f} rad/s at {t_margin:g} s (PM there {m.pm_deg:.1f} deg), "
          f"both of the pitch loop linearized on this {args.wind}-wind flight (aresim margins uses the nominal one)")
    print(f"peaks over {T_FROM_S:g}-{min(T_TO_S, args.duration):g} s (after the roll and the pitch-over kick, "
          f"before the thrust tail-off)")
    print(f"{'impairment':>14} {'peak att. err (deg)':>20} {'peak gimbal (deg)':>18} {'peak eta (in)':>14} "
          f"{'predicted PM loss (deg)':>24}")
    for kind, val, att, gim, eta, dpm in rows:
        label = f"delay +{val:g} ms" if kind == "delay_ms" else f"loss {val * 100:g} %"
        print(f"{label:>14} {att:20.3f} {gim:18.3f} {eta:14.2f} {dpm:24.2f}")
    if args.json:
        write_whole(make_parent(args.json), json.dumps(
            {"t_margin_s": t_margin, "wc_rad_s": m.wc_rad_s, "pm_deg": m.pm_deg,
             "rows": [dict(kind=k, value=v, att_err_max_deg=a, gimbal_max_deg=g, eta_max_in=e,
                           predicted_pm_loss_deg=p) for k, v, a, g, e, p in rows]}, indent=1))
    return 0
