"""The launch's summary: what each node reported when it finished, the real-time factor of the
flight and, in realtime, the statistics of every data channel; printed and returned as data."""
from .channel_stats import channel_stats


def summarize(spec, heard, failed, wall_s, restarts, injected, say):
    """The summary entries of a finished launch (``heard``: the launcher's ``ControlPlane``;
    ``wall_s``: seconds from the clock's start to the last flight node done, None if it failed)."""
    out = {"failed": failed, "pids": {n: sorted(p) for n, p in heard.pids.items()}, "nodes": {},
           "restarts": restarts, "faults_injected": injected, "faults": spec.faults}
    for name, rep in heard.done.items():
        out["nodes"][name] = {k: v for k, v in rep.items() if not k.startswith("_")}
    dyn = next((r for r in heard.done.values() if "n_frames" in r), None)
    if not failed and dyn is not None and wall_s is not None:
        sim = dyn["n_frames"] * dyn["dt_s"]
        out.update({"frames": dyn["n_frames"], "sim_s": sim, "wall_s": wall_s, "real_time_factor": sim / wall_s})
        say(f"flew {dyn['n_frames']} frames ({sim:.2f} s) in {wall_s:.2f} s wall: "
            f"{sim / wall_s:.2f}x real time ({spec.clock})")
    for name, rep in sorted(out["nodes"].items()):
        lat = "; ".join(f"{k.split('/', 1)[1]} latency p50 {v['p50']:.0f} us p99 {v['p99']:.0f} us"
                        for k, v in rep.get("hop_latency_us", {}).items() if v.get("n"))
        extra = ""
        if "wake_late_us" in rep and rep["wake_late_us"].get("n"):
            extra = f", wake late p50 {rep['wake_late_us']['p50']:.0f} us p99 {rep['wake_late_us']['p99']:.0f} us"
        say(f"  {name:<10} pid {rep['pid']:>7} cycles {rep['cycles']:>6} overruns {rep['overruns']} "
            f"rejected {sum(rep['rejected'].values())} stale {rep.get('stale_inputs', 0)} cpu {rep.get('cpu_s', 0):.2f} s{extra}"
            f"{'; ' + lat if lat else ''}")
    if heard.monitor and not failed:
        from .graph import published_key
        out["channels"] = channel_stats(heard.monitor, heard.done, heard.monitor_rejected,
                                        dyn["n_frames"] if dyn is not None else None,
                                        dyn["dt_s"] if dyn is not None else None,
                                        keys={k: published_key(spec, k) for k in heard.monitor})
        for k, st in out["channels"].items():
            if st.get("n", 0) > 1:
                nominal = (f"nominal {st['nominal_hz']:g}, {st['rate_error_pct']:+.3f} %" if st["nominal_hz"]
                           else "nominal unknown")
                say(f"  {k:<22} {st['n']:>6} msgs {st['rate_hz']:.3f} Hz ({nominal}), period jitter std "
                    f"{st['jitter_std_us']:.0f} us p99 {st['jitter_p99_us']:.0f} us max {st['jitter_max_us']:.0f} us, "
                    f"missing frames {st['missing_frames']}")
    out["distinct_pids"] = len({p for ps in heard.pids.values() for p in ps})
    return out
