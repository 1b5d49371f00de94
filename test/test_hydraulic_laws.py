"""
The circuit's laws (hydraulics.valves, pump, cylinders) against closed forms.

Each law is written once and runs three ways: on a float, on an array, and
compiled inside hydraulics.kernel.  The tests check each against what its
docstring derives from (limits, continuity of value and slope, symmetry,
energy), and that the three ways give the same numbers.
"""

from __future__ import annotations

from dataclasses import replace
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from wheel_loader_kinematics.hydraulics.cylinders import (
    CAVITATION_BAND,
    chamber_volumes,
    Chambers,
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
    spool_acceleration,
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
    laminar = CD * AREA * math.sqrt(2.0 / RHO) / math.sqrt(DPL)
    assert slope == pytest.approx(laminar, rel=1e-8, abs=0.0)
    assert orifice(AREA, 0.0, CD, RHO, DPL) == 0.0


def test_a_check_valve_passes_nothing_backwards_and_opens_smoothly():
    def q(dp):
        return check_valve(AREA, dp, CD, RHO, DPL)

    for dp in (-1.0e7, -1.0, 0.0):
        assert q(dp) == 0.0
    # Below a pascal the smoothstep of the opening still applies to dp itself.
    x = 0.5 / CRACKING_PRESSURE
    opened = orifice(AREA * x * x * (3.0 - 2.0 * x), 0.5, CD, RHO, DPL)
    assert q(0.5) == pytest.approx(opened, rel=1e-14, abs=0.0)
    # Open beyond the cracking pressure: the orifice of the full area.
    for dp in (CRACKING_PRESSURE, 3.0e5, 2.0e7):
        assert q(dp) == pytest.approx(orifice(AREA, dp, CD, RHO, DPL), rel=1e-14, abs=0.0)
    # Half open at half the cracking pressure (smoothstep 3 x^2 - 2 x^3 = 1/2).
    half = 0.5 * CRACKING_PRESSURE
    assert q(half) == pytest.approx(0.5 * orifice(AREA, half, CD, RHO, DPL), rel=1e-14,
                                    abs=0.0)
    # Value and slope continuous at 0 and at the cracking pressure; monotone.
    h = 1e-3
    assert _slope(q, 0.0, h) == pytest.approx(0.0, abs=1e-18)
    dp = CRACKING_PRESSURE
    below, above = _slope(q, dp - 10 * h, h), _slope(q, dp + 10 * h, h)
    assert below == pytest.approx(above, rel=1e-4, abs=0.0)
    grid = np.linspace(-1e5, 1e6, 2001)
    assert np.all(np.diff(q(grid)) >= 0.0)


def test_a_relief_opens_over_its_band_then_follows_its_override():
    setting, override = 2.0e7, 1.0e9
    relief = Relief(setting, override)

    def q(p):
        return relief_flow(p, setting, override)

    assert q(setting) == 0.0 and q(0.0) == 0.0 and q(setting - 1e6) == 0.0
    x = 0.3 * CRACKING_BAND                  # in the band: x^2 / (2 d R)
    band = x * x / (2.0 * CRACKING_BAND * override)
    assert q(setting + x) == pytest.approx(band, rel=1e-12, abs=0.0)
    x = 7.0 * CRACKING_BAND                  # beyond: (x - d / 2) / R
    beyond = (x - 0.5 * CRACKING_BAND) / override
    assert q(setting + x) == pytest.approx(beyond, rel=1e-12, abs=0.0)
    # The two pieces meet with one slope (1 / R) at the end of the band.
    end = setting + CRACKING_BAND
    assert q(end) == pytest.approx(0.5 * CRACKING_BAND / override, rel=1e-12, abs=0.0)
    below, above = _slope(q, end - 10.0, 1.0), _slope(q, end + 10.0, 1.0)
    assert below == pytest.approx(above, rel=1e-3, abs=0.0)
    assert _slope(q, end + 10.0, 1.0) == pytest.approx(1.0 / override, rel=1e-9, abs=0.0)
    # The full-flow pressure is the law's inverse, in the band and beyond it.
    for flow in (1e-6, 4.9e-5, 1e-4, 1e-3):
        back = relief.flow(relief.full_flow_pressure(flow))
        assert back == pytest.approx(flow, rel=1e-9, abs=0.0)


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
    # A spool that overshoots its stroke opens no edge beyond full.
    for beyond in (1.05, -1.05):
        assert max(spool_openings(beyond, overlap, closed)[:2]) == 1.0


@pytest.mark.parametrize('s', [0.8, -0.6, 0.2])
def test_a_section_meters_each_edge_by_its_own_area_and_pressure_drop(s):
    """P->A and B->T open with s > 0, P->B and A->T with s < 0, the centre near s = 0."""
    overlap, closed = 0.15, 0.32
    areas = {'supply_a': 2e-4, 'supply_b': 3e-4, 'return_a': 5e-4, 'return_b': 7e-4,
             'centre': 11e-4}
    spool = Spool(**areas, overlap=overlap, centre_closed=closed)
    p_in, pa, pb, p_next, pt = 1.5e7, 1.0e7, 2.0e6, 4.0e5, 1.5e5
    span = 1.0 - overlap
    extend = min(max((s - overlap) / span, 0.0), 1.0)
    retract = min(max((-s - overlap) / span, 0.0), 1.0)
    centre = min(max(1.0 - abs(s) / closed, 0.0), 1.0)

    def edge(area, dp, one_way=False):
        if one_way and dp <= 0.0:
            return 0.0
        return math.copysign(CD * area * math.sqrt(2.0 * abs(dp) / RHO), dp) \
            * (1.0 + (DPL / dp) ** 2) ** -0.25 if area > 0.0 and dp != 0.0 else 0.0

    expected = (edge(areas['supply_a'] * extend, p_in - pa, True),
                edge(areas['supply_b'] * retract, p_in - pb, True),
                edge(areas['return_a'] * retract, pa - pt),
                edge(areas['return_b'] * extend, pb - pt),
                edge(areas['centre'] * centre, p_in - p_next))
    flows = section_flows(spool.row(), s, p_in, pa, pb, p_next, pt, CD, RHO, DPL)
    assert flows == pytest.approx(expected, rel=1e-12, abs=1e-18)
    assert sum(f != 0.0 for f in flows) == (3 if s == 0.2 else 2)


def test_a_falling_pressure_stops_at_the_vapour_pressure():
    beta, volume, vapour = 1.2e9, 2.0e-3, -0.095e6
    rising = beta / volume * 1e-4
    for p in (vapour, vapour + 0.5 * CAVITATION_BAND, 1e7):
        rate = pressure_rate(p, volume, 1e-4, beta, vapour)
        assert rate == pytest.approx(rising, rel=1e-14, abs=0.0)
    assert pressure_rate(vapour, volume, -1e-4, beta, vapour) == 0.0
    assert pressure_rate(vapour + 0.5 * CAVITATION_BAND, volume, -1e-4, beta, vapour) == \
        pytest.approx(-0.5 * rising, rel=1e-12, abs=0.0)
    assert pressure_rate(vapour + CAVITATION_BAND, volume, -1e-4, beta, vapour) == \
        pytest.approx(-rising, rel=1e-14, abs=0.0)


def test_an_end_stop_stores_what_it_pushes_with_and_dissipates_only():
    k, lam, r_min, r_max = 2.0e9, 2.0e10, 1.0, 2.0
    for r in (1.2, 1.5, 2.0, 1.0):
        assert end_stop(r, 0.3, r_min, r_max, k, lam) == (0.0, 0.0, 0.0)
    for r in (2.0 + 1e-4, 1.0 - 2e-4):
        force, elastic, _ = end_stop(r, 0.0, r_min, r_max, k, lam)
        # At rest the force is the elastic one: F = -dE/dr.
        de = _slope(lambda x: end_stop(x, 0.0, r_min, r_max, k, lam)[1], r, 1e-7)
        assert force == pytest.approx(-de, rel=1e-6, abs=0.0)
        for v in (-0.2, 0.2):
            moving, _, dissipation = end_stop(r, v, r_min, r_max, k, lam)
            # The damping force's power is what the stop dissipates (>= 0).
            assert dissipation >= 0.0
            assert -(moving - force) * v == pytest.approx(dissipation, rel=1e-12, abs=0.0)


def test_the_lines_drop_hagen_poiseuille_at_creep_and_dissipate_their_work():
    # Creeping flow: both ports laminar, F = 128 mu L v (A_a^2 + A_b^2) / (n pi d^4).
    a_a, a_b, length, bore, nu = 2.0e-2, 1.2e-2, 3.5, 0.025, 46e-6
    chambers = Chambers(1e-3, 1e-3, line_length=length, line_bore=bore, line_fittings=4.0,
                        line_count=2.0)
    for v in (1e-5, -2e-5):
        force, power = chambers.line_force(v, a_a, a_b, RHO, nu)
        laminar = 128.0 * RHO * nu * length * v * (a_a ** 2 + a_b ** 2) / (
            2.0 * math.pi * bore ** 4)
        assert force == pytest.approx(laminar, rel=1e-3, abs=0.0)
        assert power == pytest.approx(force * v, rel=1e-14, abs=0.0) and power > 0.0
    # Fast: each line passes 1 / n of the flow, so one line of the pair drops more.
    one = replace(chambers, line_count=1.0).line_force(0.3, a_a, a_b, RHO, nu)[0]
    two = chambers.line_force(0.3, a_a, a_b, RHO, nu)[0]
    assert one > 2.0 * two > 0.0
    assert replace(chambers, line_length=0.0, line_fittings=0.0).line_force(
        0.3, a_a, a_b, RHO, nu) == (0.0, 0.0)


def test_a_chambers_end_stop_has_its_stiffness_and_damping():
    chambers = Chambers(1e-3, 1e-3, stop_stiffness=3.0e9, stop_damping=1.0e10)
    # d = 1e-4 m beyond an end: k d at rest, (k - lambda v) d moving out of the stop.
    assert chambers.stop(2.0 + 1e-4, 0.0, 1.0, 2.0)[0] == pytest.approx(-3.0e5, rel=1e-9)
    assert chambers.stop(1.0 - 1e-4, 0.1, 1.0, 2.0)[0] == pytest.approx(2.0e5, rel=1e-9)
    assert chambers.stop(1.5, 0.3, 1.0, 2.0) == (0.0, 0.0, 0.0)


def test_a_spool_steps_as_a_second_order_system():
    """The step response's overshoot exp(-zeta pi / sqrt(1 - zeta^2)) and peak time."""
    frequency, zeta = 8.0, 0.3
    omega = 2.0 * math.pi * frequency
    run = solve_ivp(lambda t, y: (y[1], spool_acceleration(1.0, y[0], y[1], frequency, zeta)),
                    (0.0, 0.2), (0.0, 0.0), rtol=1e-10, atol=1e-12, dense_output=True)
    t = np.linspace(0.0, 0.2, 20001)
    s = run.sol(t)[0]
    peak = int(np.argmax(s))
    damped = omega * math.sqrt(1.0 - zeta ** 2)
    assert s[peak] - 1.0 == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)),
                                          rel=1e-5)
    assert t[peak] == pytest.approx(math.pi / damped, abs=2e-5)
    assert spool_acceleration(0.4, 0.4, 0.0, frequency, zeta) == 0.0


def test_seal_friction_opposes_the_motion():
    fc, fs, vst, sigma, vw = 2.0e3, 1.0e3, 1.0e-2, 5.0e3, 1.0e-3
    v = np.linspace(-0.5, 0.5, 1001)
    f = seal_friction(v, fc, fs, vst, sigma, vw)
    assert np.all(f * v >= 0.0) and seal_friction(0.0, fc, fs, vst, sigma, vw) == 0.0
    assert np.allclose(f, -f[::-1], rtol=1e-14, atol=0.0)
    # Far beyond the Stribeck velocity: Coulomb plus viscous.
    fast = seal_friction(0.5, fc, fs, vst, sigma, vw)
    assert fast == pytest.approx(fc + sigma * 0.5, rel=1e-12, abs=0.0)
    # Just past the smoothing: static friction F_c + F_s.
    slow = seal_friction(1e-2 * vst, fc, fs, vst, sigma, 1e-6)
    assert slow == pytest.approx(fc + fs, rel=1e-3, abs=0.0)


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


def test_the_chambers_fill_and_empty_by_their_areas_over_the_stroke():
    a_a, a_b, dead_a, dead_b, r_min, r_max = 2.0e-2, 1.2e-2, 1e-3, 2e-3, 1.0, 2.2
    assert chamber_volumes(r_min, r_min, r_max, a_a, a_b, dead_a, dead_b) == pytest.approx(
        (dead_a, dead_b + a_b * 1.2), rel=1e-14, abs=0.0)
    assert chamber_volumes(r_max, r_min, r_max, a_a, a_b, dead_a, dead_b) == pytest.approx(
        (dead_a + a_a * 1.2, dead_b), rel=1e-14, abs=0.0)
    # Extending by dr takes A_a dr into the piston side and pushes A_b dr out of the annulus.
    va, vb = chamber_volumes(np.array([1.5, 1.5 + 1e-3]), r_min, r_max, a_a, a_b, dead_a,
                             dead_b)
    assert np.diff(va)[0] == pytest.approx(a_a * 1e-3, rel=1e-9, abs=0.0)
    assert np.diff(vb)[0] == pytest.approx(-a_b * 1e-3, rel=1e-9, abs=0.0)
