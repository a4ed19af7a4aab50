"""Events of an ascent found in its flight conditions (``ares/vehicle/condition``, 5 Hz) as they
stream past: lift-off, tower clear, max-Q and burnout, each once, with the sim time it happened at.

- lift-off: the first condition;
- tower clear: the cg TOWER_CLEAR_FT above its lift-off altitude (an assumed tower: the vehicle's
  aft end, 89 ft below the cg, then clears a 355 ft tower), at the time interpolated between the two
  conditions that bracket it (5 Hz would put it up to 0.2 s late);
- max-Q: the peak dynamic pressure, reported once qbar has fallen MAXQ_DROP below the peak (so a
  live run names it seconds after it passed, at the time of the peak);
- burnout: thrust below BURNOUT_FRACTION of its peak after that peak.
"""
TOWER_CLEAR_FT = 444.0
MAXQ_DROP = 0.05
BURNOUT_FRACTION = 0.05
NAMES = ("liftoff", "tower_clear", "max_q", "burnout")


class FlightEvents:
    def __init__(self):
        self.found = {}          # name -> (t_s, text)
        self._h0 = None
        self._last = None        # (t_s, height above lift-off) of the previous condition
        self._q_peak = (0.0, None)
        self._thrust_peak = 0.0

    def update(self, m):
        """Feed one flight condition (a decoded dict); returns the events it completes, [(name, t_s, text)]."""
        t = float(m["t_s"])
        new = []
        if self._h0 is None:
            self._h0 = m["altitude_ft"]
            new.append(("liftoff", t, f"lift-off at t = {t:.2f} s"))
        h = m["altitude_ft"] - self._h0
        if "tower_clear" not in self.found and h >= TOWER_CLEAR_FT:
            tc = t
            if self._last is not None and h > self._last[1]:
                t0, h0 = self._last
                tc = t0 + (TOWER_CLEAR_FT - h0) / (h - h0) * (t - t0)
            new.append(("tower_clear", tc, f"tower clear at t = {tc:.2f} s ({TOWER_CLEAR_FT:.0f} ft above lift-off)"))
        self._last = (t, h)
        q = m["qbar_psf"]
        if "max_q" not in self.found:
            if q > self._q_peak[0]:
                self._q_peak = (q, t)
            elif q < (1.0 - MAXQ_DROP) * self._q_peak[0]:
                qp, tp = self._q_peak
                new.append(("max_q", tp, f"max-Q {qp:.1f} psf at t = {tp:.2f} s"))
        thrust = m["thrust_lbf"]
        self._thrust_peak = max(self._thrust_peak, thrust)
        if "burnout" not in self.found and self._thrust_peak > 0 and thrust < BURNOUT_FRACTION * self._thrust_peak:
            new.append(("burnout", t, f"burnout at t = {t:.2f} s (thrust below {BURNOUT_FRACTION:.0%} of its peak)"))
        for name, te, text in new:
            self.found[name] = (te, text)
        return new
