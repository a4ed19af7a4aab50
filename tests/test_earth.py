"""Gravity (eq. 32-34), geodetic altitude (eq. 35-40 and exact), atmosphere (US76)."""
import math

import numpy as np
import pytest

from aresim.models import earth
from aresim.models.atmosphere import atmos
from aresim.models import layout as lo


def test_gravity_is_gradient_of_j2_j4_potential(veh):
    ep = veh.plant.earth
    rng = np.random.default_rng(3)
    for _ in range(20):
        r = rng.normal(size=3)
        r *= (ep.re_ft + rng.uniform(0, 2e6)) / np.linalg.norm(r)
        g = earth.gravity_eci(ep, r)
        num = np.zeros(3)
        for i in range(3):
            h = np.zeros(3)
            h[i] = 10.0
            num[i] = (earth.potential(ep, r + h) - earth.potential(ep, r - h)) / 20.0
        np.testing.assert_allclose(g, num, rtol=0, atol=2e-8 * np.linalg.norm(g))


def test_gravity_matches_paper_radial_factor(veh):
    # eq. 32: the radial part is mu/r^2 C1, C1 = -1 + 3 J2 (Re/r)^2 P2 + 4 J3 (Re/r)^3 P3 + 5 J4 (Re/r)^4 P4;
    # the C2 term of eq. 33-34 is along the latitude gradient, orthogonal to r
    ep = veh.plant.earth
    r = veh.x0[lo.X_R_ECI_FT]
    rn = np.linalg.norm(r)
    s = r[2] / rn
    u = ep.re_ft / rn
    c1 = (-1 + 3 * ep.j2 * u**2 * 0.5 * (3 * s * s - 1) + 4 * ep.j3 * u**3 * 0.5 * (5 * s**3 - 3 * s)
          + 5 * ep.j4 * u**4 * 0.125 * (35 * s**4 - 30 * s * s + 3))
    g = earth.gravity_eci(ep, r)
    assert g @ r / rn == pytest.approx(ep.mu_ft3_s2 / rn**2 * c1, rel=1e-12)
    assert np.linalg.norm(g) == pytest.approx(32.21, abs=0.01)  # gravitation alone, no centrifugal term


def _bowring_iterative(a, f, r):
    # independent geodetic conversion: fixed-point iteration on latitude (textbook)
    e2 = f * (2 - f)
    rho = math.hypot(r[0], r[1])
    lat = math.atan2(r[2], rho * (1 - e2))
    for _ in range(50):
        n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
        h = rho / math.cos(lat) - n
        lat = math.atan2(r[2], rho * (1 - e2 * n / (n + h)))
    n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
    return lat, rho / math.cos(lat) - n


@pytest.mark.parametrize("h_ft", [0.0, 1e3, 1.3e5, 4e5, 2e6])
@pytest.mark.parametrize("lat_deg", [0.0, 28.5, 60.0, 89.0])
def test_altitude_exact_and_paper_against_independent(veh, h_ft, lat_deg):
    ep = veh.plant.earth
    a, f = ep.re_ft, ep.flattening
    lat = math.radians(lat_deg)
    e2 = f * (2 - f)
    n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
    r = np.array([(n + h_ft) * math.cos(lat), 0.3, (n * (1 - e2) + h_ft) * math.sin(lat)])
    lat_x, _lon, h_x = earth.geodetic_exact(ep, r)
    lat_i, h_i = _bowring_iterative(a, f, r)
    assert h_x == pytest.approx(h_ft, abs=1e-4)
    assert h_i == pytest.approx(h_ft, abs=1e-4)
    assert lat_x == pytest.approx(lat, abs=1e-11)
    # the paper's eq. 35-40 uses the surface relation for latitude: under 1 ft below 500,000 ft
    if h_ft <= 5e5:
        assert earth.altitude_paper(ep, r) == pytest.approx(h_x, abs=1.0)


def test_launch_site_altitude_and_latitude(veh):
    ep = veh.plant.earth
    lat, lon, h = earth.geodetic_exact(ep, earth.eci_to_ecef(ep, veh.x0[lo.X_R_ECI_FT], 0.0))
    assert math.degrees(lon) == pytest.approx(-80.6, abs=1e-9)
    assert math.degrees(lat) == pytest.approx(28.6, abs=0.1)  # KSC, paper: 28.4 deg N
    assert abs(h) < 1000.0


def test_atmosphere_table_matches_ambiance(veh):
    import ambiance
    tab = veh.plant.atm
    h_m = np.random.default_rng(5).uniform(-500, 80000, 300)
    ref = ambiance.Atmosphere(h_m)
    got = np.array([atmos(tab, h / 0.3048) for h in h_m])
    np.testing.assert_allclose(got[:, 0], ref.density * 0.3048**3 / 14.59390293720636, rtol=3e-6)
    np.testing.assert_allclose(got[:, 1], ref.pressure / 47.88025898033584, rtol=3e-6)
    np.testing.assert_allclose(got[:, 2], ref.speed_of_sound / 0.3048, rtol=1e-6)


def test_sea_level_values_of_paper(veh):
    rho, p, a = atmos(veh.plant.atm, 0.0)
    assert rho == pytest.approx(0.002377, abs=1e-6)
    assert a == pytest.approx(1117.0, abs=1.0)
    assert p == pytest.approx(2116.2, abs=0.1)
