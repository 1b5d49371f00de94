"""
The circuit's laws (hydraulics.valves, pump, cylinders) against closed forms.

Each law is written once and runs three ways: on a float, on an array, and
compiled inside hydraulics.kernel.  The tests check each against what its
docstring derives from (limits, continuity of value and slope, symmetry,
energy), and that the three ways give the same numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from wheel_loader_kinematics.hydraulics.cylinders import (
    CAVITATION_BAND,
    end_stop,
    pressure_rate,
    seal_friction,
)
from wheel_loader_kinematics.hydraulics.pump import CRACKING_BAND, Relief, relief_flow
from wheel_loader_kinematics.hydraulics.valves import (
    check_valve,
    CRACKING_PRESSURE,
    orifice,
    section_flows,
    Spool,
    spool_openings,
)

CD, RHO, DPL = 0.7, 870.0, 2.0e4          # the circuit defaults: Cd, oil density, laminar dp
AREA = 1.0e-4                              # m^2


def _slope(f, x, h):
    return (f(x + h) - f(x - h)) / (2.0 * h)


def test_an_orifice_is_turbulent_far_from_zero_and_laminar_near_it():
    # |dp| >> dp_l: Q = Cd A sqrt(2 |dp| / rho) sign(dp), to (1 + (dp_l / dp)^2)^(-1/4).
    for dp in (2.0e6, -2.0e6, 2.0e7):
        turbulent = math.copysign(CD * AREA * math.sqrt(2.0 * abs(dp) / RHO), dp)
        ratio = orifice(AREA, dp, CD, RHO, DPL) / turbulent
        assert ratio == pytest.approx((1.0 + (DPL / dp) ** 2) ** -0.25, rel=1e-12)
        assert ratio == pytest.approx(1.0, abs=1e-4)
    # dp -> 0: linear, of slope Cd A sqrt(2 / rho) / sqrt(dp_l) (laminar).
    slope = _slope(lambda dp: orifice(AREA, dp, CD, RHO, DPL), 0.0, 1.0)
    assert slope == pytest.approx(CD * AREA * math.sqrt(2.0 / RHO) / math.sqrt(DPL), rel=1e-8)
    assert orifice(AREA, 0.0, CD, RHO, DPL) == 0.0


def test_a_check_valve_passes_nothing_backwards_and_opens_smoothly():
    def q(dp):
        return check_valve(AREA, dp, CD, RHO, DPL)

    for dp in (-1.0e7, -1.0, 0.0):
        assert q(dp) == 0.0
    # Open beyond the cracking pressure: the orifice of the full area.
    for dp in (CRACKING_PRESSURE, 3.0e5, 2.0e7):
        assert q(dp) == pytest.approx(orifice(AREA, dp, CD, RHO, DPL), rel=1e-14)
    # Half open at half the cracking pressure (smoothstep 3 x^2 - 2 x^3 = 1/2).
    half = 0.5 * CRACKING_PRESSURE
    assert q(half) == pytest.approx(0.5 * orifice(AREA, half, CD, RHO, DPL), rel=1e-14)
    # Value and slope continuous at 0 and at the cracking pressure; monotone.
    h = 1e-3
    assert _slope(q, 0.0, h) == pytest.approx(0.0, abs=1e-12)
    dp = CRACKING_PRESSURE
    assert _slope(q, dp - 10 * h, h) == pytest.approx(_slope(q, dp + 10 * h, h), rel=1e-4)
    grid = np.linspace(-1e5, 1e6, 2001)
    assert np.all(np.diff(q(grid)) >= 0.0)


def test_a_relief_opens_over_its_band_then_follows_its_override():
    setting, override = 2.0e7, 1.0e9
    relief = Relief(setting, override)

    def q(p):
        return relief_flow(p, setting, override)

    assert q(setting) == 0.0 and q(0.0) == 0.0 and q(setting - 1e6) == 0.0
    x = 0.3 * CRACKING_BAND                  # in the band: x^2 / (2 d R)
    assert q(setting + x) == pytest.approx(x * x / (2.0 * CRACKING_BAND * override), rel=1e-12)
    x = 7.0 * CRACKING_BAND                  # beyond: (x - d / 2) / R
    assert q(setting + x) == pytest.approx((x - 0.5 * CRACKING_BAND) / override, rel=1e-12)
    # The two pieces meet with one slope (1 / R) at the end of the band.
    end = setting + CRACKING_BAND
    assert q(end) == pytest.approx(0.5 * CRACKING_BAND / override, rel=1e-12)
    assert _slope(q, end - 10.0, 1.0) == pytest.approx(_slope(q, end + 10.0, 1.0), rel=1e-3)
    assert _slope(q, end + 10.0, 1.0) == pytest.approx(1.0 / override, rel=1e-9)
    # The full-flow pressure is the law's inverse, in the band and beyond it.
    for flow in (1e-6, 4.9e-5, 1e-3):
        assert relief.flow(relief.full_flow_pressure(flow)) == pytest.approx(flow, rel=1e-9)


def test_spool_edges_open_beyond_the_overlap_and_the_centre_closes():
    overlap, closed = 0.15, 0.32
    s = np.linspace(-1.0, 1.0, 401)
    ext, ret, ctr = spool_openings(s, overlap, closed)
    assert np.array_equal(ext, spool_openings(-s, overlap, closed)[1])   # +u, -u mirror
    assert np.all(ext[np.abs(s) <= overlap] == 0.0) and ext[-1] == 1.0 and ret[0] == 1.0
    mid = overlap + 0.5 * (1.0 - overlap)
    assert spool_openings(mid, overlap, closed)[0] == pytest.approx(0.5, rel=1e-12)
    assert np.all(ctr[np.abs(s) >= closed] == 0.0) and spool_openings(0.0, overlap, closed)[2] \
        == 1.0
    assert spool_openings(0.5 * closed, overlap, closed)[2] == pytest.approx(0.5, rel=1e-12)
    # A section: P->A and B->T open together with s > 0, A->T and P->B with s < 0.
    spool = Spool(2e-4, 2e-4, 3e-4, 3e-4, 4e-4, overlap, closed)
    flows = section_flows(spool.row(), 0.8, 1.5e7, 1.0e7, 2.0e6, 0.0, 0.0, CD, RHO, DPL)
    assert flows[0] > 0.0 and flows[3] > 0.0 and flows[1] == 0.0 and flows[2] == 0.0
    assert flows[4] == 0.0
    assert flows[0] == pytest.approx(orifice(2e-4 * spool.openings(0.8)[0], 5.0e6, CD, RHO,
                                             DPL), rel=1e-14)


def test_a_falling_pressure_stops_at_the_vapour_pressure():
    beta, volume, vapour = 1.2e9, 2.0e-3, -0.095e6
    rising = beta / volume * 1e-4
    for p in (vapour, vapour + 0.5 * CAVITATION_BAND, 1e7):
        assert pressure_rate(p, volume, 1e-4, beta, vapour) == pytest.approx(rising, rel=1e-14)
    assert pressure_rate(vapour, volume, -1e-4, beta, vapour) == 0.0
    assert pressure_rate(vapour + 0.5 * CAVITATION_BAND, volume, -1e-4, beta, vapour) == \
        pytest.approx(-0.5 * rising, rel=1e-12)
    assert pressure_rate(vapour + CAVITATION_BAND, volume, -1e-4, beta, vapour) == \
        pytest.approx(-rising, rel=1e-14)


def test_an_end_stop_stores_what_it_pushes_with_and_dissipates_only():
    k, lam, r_min, r_max = 2.0e9, 2.0e10, 1.0, 2.0
    for r in (1.2, 1.5, 2.0, 1.0):
        assert end_stop(r, 0.3, r_min, r_max, k, lam) == (0.0, 0.0, 0.0)
    for r in (2.0 + 1e-4, 1.0 - 2e-4):
        force, elastic, _ = end_stop(r, 0.0, r_min, r_max, k, lam)
        # At rest the force is the elastic one: F = -dE/dr.
        de = _slope(lambda x: end_stop(x, 0.0, r_min, r_max, k, lam)[1], r, 1e-7)
        assert force == pytest.approx(-de, rel=1e-6)
        for v in (-0.2, 0.2):
            moving, _, dissipation = end_stop(r, v, r_min, r_max, k, lam)
            # The damping force's power is what the stop dissipates (>= 0).
            assert dissipation >= 0.0
            assert -(moving - force) * v == pytest.approx(dissipation, rel=1e-12)


def test_seal_friction_opposes_the_motion():
    fc, fs, vst, sigma, vw = 2.0e3, 1.0e3, 1.0e-2, 5.0e3, 1.0e-3
    v = np.linspace(-0.5, 0.5, 1001)
    f = seal_friction(v, fc, fs, vst, sigma, vw)
    assert np.all(f * v >= 0.0) and seal_friction(0.0, fc, fs, vst, sigma, vw) == 0.0
    assert np.allclose(f, -f[::-1], rtol=1e-14, atol=0.0)
    # Far beyond the Stribeck velocity: Coulomb plus viscous.
    fast = seal_friction(0.5, fc, fs, vst, sigma, vw)
    assert fast == pytest.approx(fc + sigma * 0.5, rel=1e-12)
    # Just past the smoothing: static friction F_c + F_s.
    slow = seal_friction(1e-2 * vst, fc, fs, vst, sigma, 1e-6)
    assert slow == pytest.approx(fc + fs, rel=1e-3)


LAW_CASES = [
    (orifice, lambda x: (AREA, x * 1e6, CD, RHO, DPL)),
    (check_valve, lambda x: (AREA, x * 3e4, CD, RHO, DPL)),
    (relief_flow, lambda x: (2e7 + x * 3e5, 2e7, 1e9)),
    (pressure_rate, lambda x: (-0.095e6 + 2e4 * (x + 1.0), 2e-3, 1e-4 * x, 1.2e9, -0.095e6)),
    (seal_friction, lambda x: (0.1 * x, 2e3, 1e3, 1e-2, 5e3, 1e-3)),
]


@pytest.mark.parametrize('law,args', LAW_CASES, ids=[c[0].__name__ for c in LAW_CASES])
def test_each_law_gives_the_same_number_on_floats_arrays_and_compiled(law, args):
    numba = pytest.importorskip('numba')
    pytest.importorskip('wheel_loader_kinematics.hydraulics.kernel')   # registers the laws
    compiled = numba.njit(law)
    xs = np.linspace(-1.0, 1.0, 41)
    on_array = law(*args(xs))
    for k, x in enumerate(xs):
        on_float = law(*args(float(x)))
        assert on_float == pytest.approx(on_array[k], rel=1e-15, abs=0.0)
        assert compiled(*args(float(x))) == pytest.approx(on_float, rel=1e-14, abs=1e-300)
