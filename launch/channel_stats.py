"""The data channels of a launch as its monitor saw them: rates, jitter, gaps and latency."""
import numpy as np


def channel_stats(monitor, done, rejected, n_frames=None, frame_s=None, keys=None):
    """Per data topic the launcher watched: rate against the publisher's configured one, period
    jitter, missing frames, rejected samples and publish-to-receipt latency.

    monitor: topic -> [(publish stamp ns, frame, receipt ns), ...]; done: node -> its final report
    (``rate_hz``, ``published``); rejected: topic -> samples the monitor refused; n_frames: the
    flight's frames (frames 0 .. n_frames - 1 are due on every topic at its own step), None when
    unknown (then only the frames between the first and the last heard are); frame_s: the frame
    period, from which each topic's step follows (its publisher's rate; the condition's 5 Hz),
    None when unknown (then the least step between two frames heard); keys: the key each topic of
    the contract takes in the run (its publisher's remap), by which the result and the publishers'
    reports name it."""
    from aresim.messages.from_model import condition_every
    from aresim.messages.types import VEHICLE_CONDITION, type_for_key
    nominal = {}
    for name, rep in done.items():
        rate = rep.get("rate_hz")
        for k in rep.get("published", {}):
            if rate:
                nominal[k] = rate
    res = {}
    for k, buf in monitor.items():
        key = (keys or {}).get(k, k)
        if len(buf) < 2:
            res[key] = {"n": len(buf)}
            continue
        a = np.array(buf, dtype=np.int64)
        stamps, frames, rx = a[:, 0], a[:, 1], a[:, 2]
        nom = nominal.get(key, 0.0)
        rate = (len(a) - 1) / ((stamps[-1] - stamps[0]) * 1e-9)
        d = np.diff(stamps) * 1e-3
        per = 1e6 / nom if nom else float(np.median(d))
        dev = np.abs(d - per)
        # the topic's own frame step: from its schedule, else the least between two frames heard (a
        # median would grow with the losses and scale them away; the least too, where most are lost)
        gaps = np.diff(np.unique(frames))
        if frame_s and type_for_key(k) is VEHICLE_CONDITION:
            step = condition_every(frame_s)
        elif frame_s and nom:
            step = max(1, round(1.0 / (nom * frame_s)))
        else:
            step = int(gaps.min()) if gaps.size else 1
        lo, hi = (0, n_frames) if n_frames else (int(frames.min()), int(frames.max()) + 1)
        due = np.arange(lo - lo % step + (step if lo % step else 0), hi, step)
        missing = int(np.setdiff1d(due, frames).size)
        rx_rate = (len(a) - 1) / ((rx[-1] - rx[0]) * 1e-9)
        res[key] = {"n": int(len(a)), "rate_hz": rate, "rx_rate_hz": rx_rate, "nominal_hz": nom,
                    "rate_error_pct": (rate / nom - 1.0) * 100 if nom else 0.0,
                    "jitter_std_us": float(np.std(d)), "jitter_p99_us": float(np.percentile(dev, 99)),
                    "jitter_max_us": float(dev.max()), "missing_frames": missing,
                    "rejected": rejected.get(k, 0),
                    "latency_p50_us": float(np.percentile((rx - stamps) * 1e-3, 50)),
                    "latency_p99_us": float(np.percentile((rx - stamps) * 1e-3, 99))}
    return res
