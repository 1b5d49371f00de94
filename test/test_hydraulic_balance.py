"""
The circuit's balance (hydraulics.balance) against first principles.

``balance`` composes the laws into the flows, the pressure rates, the
cylinder forces, q'' and the powers, once for the Python model and the
compiled one.  The truths here are not the model: the power of the flow
network (every flow's pressure drop, the oil volumes and the pistons
account for all the pump delivers), the linear system M q'' = J^T F - h
solved by numpy, and the closed chamber's oil spring dp/dt = -beta A v / V.
"""

from __future__ import annotations

import numpy as np
import pytest
from wheel_loader_kinematics.hydraulics.balance import balance, parameters
from wheel_loader_kinematics.hydraulics.circuit import load_circuit
from wheel_loader_kinematics.hydraulics.cylinders import chamber_volumes

LINKAGE, CIRCUIT = load_circuit('loader_5t')
P = parameters(LINKAGE, CIRCUIT, 0.0, 9.81)
RNG = np.random.default_rng(20261225)


def _states(n: int) -> tuple[np.ndarray, tuple[np.ndarray, ...], np.ndarray]:
    """Return n states (14, n), linkage terms and spool commands over every regime."""
    y = np.zeros((14, n))
    y[2:4] = RNG.normal(0.0, 0.3, (2, n))
    y[4:8] = RNG.uniform(-1.2, 1.2, (4, n))            # spools beyond their travel too
    # from cavitation (below the tank) to above the reliefs
    y[8:14] = RNG.uniform(-0.2e6, 1.2 * P.relief_pressure + 2e6, (6, n))
    r3 = RNG.uniform(P.r3_min - 0.01, P.r3_max + 0.01, n)   # into the end stops
    r8 = RNG.uniform(P.r8_min - 0.01, P.r8_max + 0.01, n)
    a = RNG.uniform(0.5, 2.0, (2, 2, n))
    m11, m22 = a[0, 0] ** 2 + 0.3, a[1, 1] ** 2 + 0.3     # symmetric positive definite
    m12 = 0.5 * np.sqrt(m11 * m22) * RNG.uniform(-1.0, 1.0, n)
    terms = (m11 * 1e4, m12 * 1e4, m22 * 1e4, *RNG.normal(0.0, 1e4, (2, n)),
             *RNG.normal(0.0, 1.0, (4, n)), r3, r8, *RNG.normal(0.0, 0.3, (2, n)))
    commands = RNG.uniform(-1.0, 1.0, (2, n))
    return y, terms, commands


def _hydraulic_power(y: np.ndarray, terms: tuple[np.ndarray, ...]) -> np.ndarray:
    """Return (p_a A_a - p_b A_b) v summed over the two cylinders: the oil's work on them."""
    lift, bucket = P.lift_cylinder, P.bucket_cylinder
    v3, v8 = terms[11], terms[12]
    return ((y[10] * lift[0] - y[11] * lift[1]) * v3
            + (y[12] * bucket[0] - y[13] * bucket[1]) * v8)


def test_the_pump_power_is_every_loss_and_store_and_the_work_on_the_pistons():
    y, terms, (ub, ul) = _states(2000)
    b = balance(P, y, ub, ul, terms)
    spent = (b.w_throttle + b.w_relief + b.w_leak + b.e_compression + b.w_cavitation
             + b.w_tank + _hydraulic_power(y, terms))
    scale = np.abs(b.w_pump) + np.abs(b.w_throttle) + np.abs(b.e_compression) + 1.0
    assert np.max(np.abs(b.w_pump - spent) / scale) < 1e-12
    # the states reach every valve: make-up, port and main reliefs open somewhere
    assert np.max(b.q_make_up) > 0.0 and np.max(b.q_port_relief) > 0.0
    assert np.max(b.q_relief) > 0.0


def test_one_state_of_floats_is_its_column_of_the_arrays():
    y, terms, (ub, ul) = _states(40)
    columns = balance(P, y, ub, ul, terms)
    for k in range(40):
        one = balance(P, [float(v) for v in y[:, k]], float(ub[k]), float(ul[k]),
                      tuple(float(t[k]) for t in terms))
        for name, value in one._asdict().items():
            assert isinstance(value, float), name
            # numpy's ufuncs on an array and on a float may round differently: 1e-12
            assert value == pytest.approx(getattr(columns, name)[k], rel=1e-12, abs=1e-30), name


def test_the_accelerations_solve_the_equations_of_motion():
    y, terms, (ub, ul) = _states(500)
    b = balance(P, y, ub, ul, terms)
    m11, m12, m22, h1, h2, j11, j12, j21, j22 = terms[:9]
    mass = np.stack([np.stack([m11, m12], -1), np.stack([m12, m22], -1)], -2)
    forces = np.stack([b.f3, b.f8], -1)
    jac = np.stack([np.stack([j11, j12], -1), np.stack([j21, j22], -1)], -2)
    gen = np.einsum('nji,nj->ni', jac, forces) - np.stack([h1, h2], -1)
    np.testing.assert_allclose(np.stack([b.gen2, b.gen14], -1), gen, rtol=1e-13, atol=1e-9)
    solved = np.linalg.solve(mass, gen[..., None])[..., 0]
    np.testing.assert_allclose(np.stack([b.qdd2, b.qdd14], -1), solved, rtol=1e-9,
                               atol=1e-12 * np.max(np.abs(solved)))


@pytest.mark.parametrize('v3', [-0.2, 0.05, 0.3])
def test_a_closed_lift_chamber_is_an_oil_spring(v3):
    """Spools centred, no leakage, pressures between tank and relief: dp/dt = -beta A v / V."""
    p = P._replace(lift_cylinder=P.lift_cylinder.copy())
    p.lift_cylinder[4] = 0.0                     # no leakage across the piston
    r3 = 0.5 * (P.r3_min + P.r3_max)
    pla, plb = 12e6, 3e6
    y = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5e6, 4e6, pla, plb, 8e6, 2e6]
    terms = (1e4, 0.0, 1e4, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, r3, 0.5 * (P.r8_min + P.r8_max),
             v3, 0.0)
    b = balance(p, y, 0.0, 0.0, terms)
    lift = p.lift_cylinder
    va, vb = chamber_volumes(r3, p.r3_min, p.r3_max, lift[0], lift[1], lift[2], lift[3])
    assert (b.v_lift_piston, b.v_lift_annulus) == (va, vb)
    assert b.dp_lift_piston == pytest.approx(-p.bulk_modulus * lift[0] * v3 / va, rel=1e-9)
    assert b.dp_lift_annulus == pytest.approx(p.bulk_modulus * lift[1] * v3 / vb, rel=1e-9)
