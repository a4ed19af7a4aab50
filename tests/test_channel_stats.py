"""The launcher's channel statistics from a monitor's samples: rate, jitter, gaps and latency."""
import pytest

from aresim.launch.channel_stats import channel_stats


def test_a_100_hz_channel_with_a_gap_and_one_late_sample():
    t0 = 1_700_000_000_000_000_000
    frames = [k for k in range(201) if k not in (50, 51, 52)]  # three frames never arrived
    buf = []
    for k in frames:
        stamp = t0 + k * 10_000_000 + (400_000 if k == 100 else 0)  # frame 100 published 0.4 ms late
        buf.append((stamp, k, stamp + 250_000))                    # 250 us publish to receipt
    st = channel_stats({"ares/sensors/imu": buf, "ares/x": [(t0, 0, t0)]},
                       {"sensors": {"rate_hz": 100.0, "published": {"ares/sensors/imu": 201}}},
                       {"ares/sensors/imu": 2})["ares/sensors/imu"]
    assert st["n"] == 198 and st["missing_frames"] == 3 and st["rejected"] == 2
    assert st["nominal_hz"] == 100.0
    assert st["rate_hz"] == pytest.approx(197 / 2.0, rel=1e-12)  # 198 samples over frames 0-200
    assert st["rate_error_pct"] == pytest.approx((197 / 2.0 / 100.0 - 1.0) * 100, rel=1e-9)
    # periods: 10 ms, the gap (40 ms: 30 ms off) and 10.4 / 9.6 ms either side of the late sample
    assert st["jitter_max_us"] == pytest.approx(30_000.0)
    assert st["latency_p50_us"] == st["latency_p99_us"] == 250.0


def test_a_channel_of_one_sample_says_only_its_count():
    assert channel_stats({"k": [(1, 0, 2)]}, {}, {}) == {"k": {"n": 1}}


def test_heavy_loss_and_losses_at_the_ends_are_counted_against_the_flight():
    """90 % of a 100 Hz channel lost, and a 10 Hz channel heard only from frame 100: the frames due
    are those of the flight (0 .. n - 1 at the topic's own step), not those between the first and
    last heard, and a median period grown with the losses does not scale them away."""
    import numpy as np
    t0 = 1_700_000_000_000_000_000
    rng = np.random.default_rng(3)
    kept = sorted(set(rng.choice(200, 20, replace=False).tolist()) | {10, 11})  # two neighbours: the step
    late = list(range(100, 200, 10))
    mon = {"ares/sensors/imu": [(t0 + k * 10_000_000, k, t0 + k * 10_000_000 + 1) for k in kept],
           "ares/guidance/command": [(t0 + k * 10_000_000, k, t0 + k * 10_000_000 + 1) for k in late]}
    st = channel_stats(mon, {}, {}, n_frames=200)
    assert st["ares/sensors/imu"]["missing_frames"] == 200 - len(kept)
    assert st["ares/guidance/command"]["missing_frames"] == 10  # frames 0, 10, ..., 90 never came
    # without the flight's length, only the frames between the first and the last heard are due
    assert channel_stats(mon, {}, {})["ares/guidance/command"]["missing_frames"] == 0


def test_the_step_comes_from_the_schedule_when_the_frame_period_is_known():
    """A command every 100 frames (a controller 1 s late every tick) and every 20th condition heard
    of 100 frames: with the frame period each topic's step is its schedule's (the publisher's rate,
    the condition's 5 Hz), so nearly every command is missing, and no condition."""
    t0 = 1_700_000_000_000_000_000
    mon = {"ares/control/command": [(t0 + k * 10_000_000, k, t0 + k * 10_000_000 + 1) for k in (0, 100, 200)],
           "ares/vehicle/condition": [(t0 + k * 10_000_000, k, t0 + k * 10_000_000 + 1) for k in range(0, 300, 20)]}
    done = {"controller": {"rate_hz": 100.0, "published": {"ares/control/command": 3}},
            "dynamics": {"rate_hz": 100.0, "published": {"ares/vehicle/condition": 15}}}
    st = channel_stats(mon, done, {}, n_frames=300, frame_s=0.01)
    assert st["ares/control/command"]["missing_frames"] == 297
    assert st["ares/vehicle/condition"]["missing_frames"] == 0
    # without it, the least step heard: the losses spread evenly are not seen
    assert channel_stats(mon, done, {}, n_frames=300)["ares/control/command"]["missing_frames"] == 0
