"""
Mechanical-hydraulic co-simulation: the circuit drives the linkage.

State (one vector, integrated together): the linkage's q = (th2, th14) and
q', the two spools (position, rate), the pressures of the supply gallery,
the carry-over passage to the lift section and the four cylinder chambers,
and the energy accumulators.  At every evaluation the positions and rates
of every body come from the closed-form kinematics
(:func:`~wheel_loader_kinematics.kinematics.compound.inverse`), the cylinder lengths
r3, r8 and rates with them; the cylinder forces F = p_a A_a - p_b A_b -
F_friction - F_lines + F_stop (seal friction and the lines' losses of
:mod:`~wheel_loader_kinematics.hydraulics.cylinders`) drive M(q) q'' + h(q, q') = J(q)^T F
(:func:`~wheel_loader_kinematics.loader.dynamics.equations_of_motion`),
and the cylinder rates feed the chamber equations
(:mod:`~wheel_loader_kinematics.hydraulics.cylinders`).

The system is stiff (oil springs of small volumes, fast spools, stiff end
stops), so the integrator is implicit: the variable-order BDF of
:mod:`~wheel_loader_kinematics.hydraulics.stiff` on the compiled
right-hand side of :mod:`~wheel_loader_kinematics.hydraulics.kernel` (the
same equations, checked against these to rounding), or
``scipy.integrate.solve_ivp`` with BDF on the Python functions here, its
Jacobian by vectorised finite differences (every evaluation broadcasts
over columns of states).  :func:`simulate` takes the compiled path
whenever it can (numba installed, the commands a :class:`SpoolCommands`
table and the events :class:`LengthReached` or :class:`Stall`).

Energy balance (every term integrated with the state)::

    W_pump = dE_kin + dE_pot + W_throttle + W_relief + W_leak + W_friction
             + W_stop + dE_stop + E_compression + W_cavitation + W_tank + W_lines

W_pump = int (p_s - p_t) Q_pump dt; the throttling losses sum dp Q over
every metering edge, open centre, load check and make-up valve; the
compression energy is int sum p V/beta dp over the six oil volumes; the
cavitation term is the work at the floor; W_tank = int p_t (Q to tank -
Q from tank) dt (zero with the tank at atmospheric pressure); W_lines =
int (dp(Q_a) Q_a + dp(Q_b) Q_b) dt over every cylinder's lines; E_kin and
E_pot come from :func:`~wheel_loader_kinematics.loader.dynamics.energy`
(payload included).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math
from typing import Any

import numpy as np
from wheel_loader_kinematics.hydraulics.circuit import Circuit
from wheel_loader_kinematics.hydraulics.cylinders import chamber_volumes, pressure_rate
from wheel_loader_kinematics.hydraulics.valves import (
    check_valve,
    section_flows,
    spool_acceleration,
)
from wheel_loader_kinematics.kinematics.compound import inverse, State
from wheel_loader_kinematics.loader.dynamics import (
    energy,
    equations_of_motion,
    inverse_dynamics,
    require_bodies,
)
from wheel_loader_kinematics.loader.hinge import gravity, Linkage

__all__ = ['compiled_available', 'ENERGY_TERMS', 'HydraulicRun', 'holding_pressures',
           'INTEGRATORS', 'LengthReached', 'load_compiled', 'PRESSURES', 'simulate',
           'SpoolCommands', 'Stall', 'STATE']

#: Names of the integrated state, in order.
STATE = ('theta2', 'theta14', 'omega2', 'omega14', 'bucket_spool', 'bucket_spool_rate',
         'lift_spool', 'lift_spool_rate', 'p_supply', 'p_carry_over', 'p_lift_piston',
         'p_lift_annulus', 'p_bucket_piston', 'p_bucket_annulus')
#: The six pressures of the state (Pa).
PRESSURES = STATE[8:]
#: Accumulated energies (J) after the state.
ENERGY_TERMS = ('pump', 'throttling', 'relief', 'leakage', 'friction', 'stop_dissipation',
                'compression', 'cavitation', 'tank', 'lines')
_N = len(STATE)
Commands = Callable[[float], tuple[float, float]]


def solve_ivp(*args: Any, **kwargs: Any) -> Any:
    """
    Call ``scipy.integrate.solve_ivp`` (the ``scipy`` integrator of :func:`simulate`).

    Imported at the first call: scipy.integrate is much of the memory of a
    process that imports it, and kinematics_node's plant (:mod:`.plant`) never
    integrates with it (doc/profile.md).
    """
    from scipy.integrate import solve_ivp as scipy_solve_ivp

    return scipy_solve_ivp(*args, **kwargs)


@dataclass(frozen=True)
class Geometry:
    """
    The linkage's part of the right-hand side at one q, q'.

    Cylinder lengths ``r`` (r3, r8; m) and rates ``v`` (m/s) from the
    closed-form kinematics, and the equations of motion M q'' + h = J^T F
    (:func:`~wheel_loader_kinematics.loader.dynamics.equations_of_motion`):
    ``mass`` (..., 2, 2), ``h`` (..., 2), ``jac`` (..., 2, 2) = d(r3, r8)/dq.
    """

    state: State
    r: tuple[Any, Any]
    v: tuple[Any, Any]
    mass: Any
    h: Any
    jac: Any


def geometry(linkage: Linkage, y: Any, payload: float, g: float) -> Geometry:
    """Return the :class:`Geometry` at states y (th2, th14, th2', th14' first)."""
    th2, th14, w2, w14 = y[:4]
    state = inverse(linkage.mechanism, th2, th14, w2, w14, check_stroke=False)
    mass, h, jac, _ = equations_of_motion(linkage, state, payload, g=g)
    return Geometry(state, (state.r3, state.r8), (state.r3_dot, state.r8_dot), mass, h, jac)


def _eval(linkage: Linkage, c: Circuit, y: Any, commands: tuple[Any, Any],
          payload: float, g: float) -> dict[str, Any]:
    """Every rate and flow at states y (n, k): the right-hand side and the record."""
    geo = geometry(linkage, y, payload, g)
    out = circuit_rates(linkage, c, y, commands, geo.r, geo.v, geo.mass, geo.h, geo.jac)
    out['state'] = geo.state
    return out


def circuit_rates(linkage: Linkage, c: Circuit, y: Any, commands: tuple[Any, Any],
                  r: tuple[Any, Any], v: tuple[Any, Any], mass: Any, h: Any, jac: Any
                  ) -> dict[str, Any]:
    """
    Return the rates, powers and flows of states y given lengths, rates and M, h, J.

    The hydraulic part of the right-hand side: the six pressure rates, the
    spools, the cylinder forces and q'' = M^-1 (J^T F - h).  One state of
    plain floats (``mass``, ``h``, ``jac`` as nested pairs or arrays) takes
    scalar arithmetic; arrays broadcast over columns of states.
    """
    m = linkage.mechanism
    th2, th14, w2, w14, sb, vb, sl, vl, ps, pn, pla, plb, pba, pbb = y[:_N]
    lift, bucket = linkage.cylinders()
    rho, cd, dpl = c.oil_density, c.discharge_coefficient, c.laminar_pressure
    pt = c.tank_pressure

    def one_way(area: Any, dp: Any) -> Any:
        return check_valve(area, dp, cd, rho, dpl)

    out: dict[str, Any] = {}
    qp = c.pump.flow
    qr = c.relief.flow(ps - pt)

    def section(spool: Any, x: Any, p_in: Any, pa: Any, pb: Any, p_next: Any
                ) -> tuple[Any, Any, Any, Any, Any]:
        return section_flows(spool.row(), x, p_in, pa, pb, p_next, pt, cd, rho, dpl)

    # Tilt (bucket) section, fed from the supply gallery; its open centre feeds
    # the carry-over passage to the lift section, whose open centre goes to tank.
    q_s_ba, q_s_bb, q_ba_t, q_bb_t, q_s_n = section(c.bucket_spool, sb, ps, pba, pbb, pn)
    q_n_la, q_n_lb, q_la_t, q_lb_t, q_n_t = section(c.lift_spool, sl, pn, pla, plb, pt)
    # Anti-cavitation (make-up) valves from tank and leakage across the pistons.
    mk = {name: one_way(c.anti_cavitation_area, pt - p)
          for name, p in (('la', pla), ('lb', plb), ('ba', pba), ('bb', pbb))}
    # Port relief valves, each cylinder port to tank (the port's pressure above its setting).
    port = c.port_relief
    pr = {name: (0.0 * p if port is None else port.flow(p - pt))
          for name, p in (('la', pla), ('lb', plb), ('ba', pba), ('bb', pbb))}
    leak_l = c.lift_cylinder.leakage * (pla - plb)
    leak_b = c.bucket_cylinder.leakage * (pba - pbb)

    (r3, r8), (v3, v8) = r, v
    fr3 = c.lift_cylinder.friction(v3)
    fr8 = c.bucket_cylinder.friction(v8)
    ln3, wl3 = c.lift_cylinder.line_force(v3, lift.piston_area, lift.annulus_area, rho,
                                          c.oil_viscosity)
    ln8, wl8 = c.bucket_cylinder.line_force(v8, bucket.piston_area, bucket.annulus_area, rho,
                                            c.oil_viscosity)
    st3, el3, ds3 = c.lift_cylinder.stop(r3, v3, m.r3_min, m.r3_max)
    st8, el8, ds8 = c.bucket_cylinder.stop(r8, v8, m.r8_min, m.r8_max)
    f3 = pla * lift.piston_area - plb * lift.annulus_area - fr3 - ln3 + st3
    f8 = pba * bucket.piston_area - pbb * bucket.annulus_area - fr8 - ln8 + st8

    volumes = (c.supply_volume + 0.0 * ps, c.carry_over_volume + 0.0 * ps,
               *chamber_volumes(r3, m.r3_min, m.r3_max, lift.piston_area, lift.annulus_area,
                                c.lift_cylinder.dead_volume_piston,
                                c.lift_cylinder.dead_volume_annulus),
               *chamber_volumes(r8, m.r8_min, m.r8_max, bucket.piston_area,
                                bucket.annulus_area, c.bucket_cylinder.dead_volume_piston,
                                c.bucket_cylinder.dead_volume_annulus))
    net = (qp - qr - q_s_ba - q_s_bb - q_s_n,
           q_s_n - q_n_la - q_n_lb - q_n_t,
           q_n_la - q_la_t + mk['la'] - pr['la'] - leak_l - lift.piston_area * v3,
           q_n_lb - q_lb_t + mk['lb'] - pr['lb'] + leak_l + lift.annulus_area * v3,
           q_s_ba - q_ba_t + mk['ba'] - pr['ba'] - leak_b - bucket.piston_area * v8,
           q_s_bb - q_bb_t + mk['bb'] - pr['bb'] + leak_b + bucket.annulus_area * v8)
    pressures = (ps, pn, pla, plb, pba, pbb)
    rates = [pressure_rate(p, v, n, c.bulk_modulus, c.vapour_pressure)
             for p, v, n in zip(pressures, volumes, net, strict=True)]

    if type(ps) is float:  # one state: q'' of the 2 x 2 system by Cramer's rule
        (j11, j12), (j21, j22) = jac
        (m11, m12), (m21, m22) = mass
        g1 = j11 * f3 + j21 * f8 - h[0]
        g2 = j12 * f3 + j22 * f8 - h[1]
        det = m11 * m22 - m12 * m21
        qdd = ((m22 * g1 - m12 * g2) / det, (m11 * g2 - m21 * g1) / det)
    else:
        forces = np.stack(np.broadcast_arrays(f3, f8), -1)
        gen = np.einsum('...ji,...j->...i', jac, forces) - h
        solved = np.linalg.solve(mass, gen[..., None])[..., 0]
        qdd = (solved[..., 0], solved[..., 1])
    ub, ul = commands
    accel_b = spool_acceleration(ub, sb, vb, c.spool_frequency, c.spool_damping)
    accel_l = spool_acceleration(ul, sl, vl, c.spool_frequency, c.spool_damping)

    throttled = ((ps - pba) * q_s_ba + (ps - pbb) * q_s_bb + (pba - pt) * q_ba_t
                 + (pbb - pt) * q_bb_t + (ps - pn) * q_s_n + (pn - pla) * q_n_la
                 + (pn - plb) * q_n_lb + (pla - pt) * q_la_t + (plb - pt) * q_lb_t
                 + (pn - pt) * q_n_t + (pt - pla) * mk['la'] + (pt - plb) * mk['lb']
                 + (pt - pba) * mk['ba'] + (pt - pbb) * mk['bb'])
    compression = sum(p * v / c.bulk_modulus * r
                      for p, v, r in zip(pressures, volumes, rates, strict=True))
    cavitation = sum(p * (n - v / c.bulk_modulus * r)
                     for p, v, n, r in zip(pressures, volumes, net, rates, strict=True))
    q_port = pr['la'] + pr['lb'] + pr['ba'] + pr['bb']
    to_tank = qr + q_ba_t + q_bb_t + q_la_t + q_lb_t + q_n_t + q_port
    from_tank = qp + mk['la'] + mk['lb'] + mk['ba'] + mk['bb']
    port_loss = ((pla - pt) * pr['la'] + (plb - pt) * pr['lb'] + (pba - pt) * pr['ba']
                 + (pbb - pt) * pr['bb'])
    powers = ((ps - pt) * qp, throttled, (ps - pt) * qr + port_loss, leak_l * (pla - plb)
              + leak_b * (pba - pbb), fr3 * v3 + fr8 * v8, ds3 + ds8, compression, cavitation,
              pt * (to_tank - from_tank), wl3 + wl8)
    out.update(
        rates=(w2, w14, qdd[0], qdd[1], vb, accel_b, vl, accel_l, *rates),
        powers=powers, forces=(f3, f8), stop_forces=(st3, st8), stop_energy=el3 + el8,
        friction=(fr3, fr8), line_forces=(ln3, ln8), volumes=volumes,
        flows={'pump': qp + 0.0 * ps, 'relief': qr, 'bucket_supply': q_s_ba + q_s_bb,
               'bucket_return': q_ba_t + q_bb_t, 'carry_over': q_s_n,
               'lift_supply': q_n_la + q_n_lb, 'lift_return': q_la_t + q_lb_t,
               'lift_centre': q_n_t, 'make_up': mk['la'] + mk['lb'] + mk['ba'] + mk['bb'],
               'port_relief': q_port,
               'to_tank': to_tank})
    return out


def holding_pressures(linkage: Linkage, circuit: Circuit, q0: tuple[float, float],
                      payload: float = 0.0, g: float | None = None) -> tuple[float, ...]:
    """
    Chamber pressures that hold the linkage at rest at q0 (Pa, the six of PRESSURES).

    The static cylinder forces (:func:`inverse_dynamics` at rest) are
    carried by the piston side of a pushing cylinder (the annulus at tank
    pressure) or the annulus of a pulling one; the gallery and the
    carry-over passage start at tank pressure.
    """
    g = gravity() if g is None else g
    state = inverse(linkage.mechanism, q0[0], q0[1], 0.0, 0.0, 0.0, 0.0, check_stroke=False)
    f3, f8 = inverse_dynamics(linkage, state, payload, g=g)
    pt = circuit.tank_pressure
    out = [pt, pt]
    for force, cyl in zip((f3, f8), linkage.cylinders(), strict=True):
        if force >= 0.0:
            out += [(force + pt * cyl.annulus_area) / cyl.piston_area, pt]
        else:
            out += [pt, (-force + pt * cyl.piston_area) / cyl.annulus_area]
    return tuple(out)


@dataclass(frozen=True)
class HydraulicRun:
    """
    Result of :func:`simulate` at its samples.

    ``t`` (n,), ``y`` (n, len(STATE) + len(ENERGY_TERMS)), ``state`` the
    closed-form State (with the accelerations of the equations of motion),
    ``forces`` (n, 2) cylinder forces (N, + push), ``flows`` name -> (n,)
    (m^3/s), ``commands`` (n, 2) (bucket, lift), ``events`` the times of
    the terminal events that ended the run (empty if it reached the end),
    ``mechanical`` (n, 2) kinetic and potential energy, ``stop_energy``
    (n,) elastic energy of the end stops, ``powers`` name -> (n,) (W).
    """

    t: np.ndarray
    y: np.ndarray
    state: State
    forces: np.ndarray
    flows: dict[str, np.ndarray]
    commands: np.ndarray
    events: tuple[float, ...]
    mechanical: np.ndarray
    stop_energy: np.ndarray
    powers: dict[str, np.ndarray]
    payload: float

    def column(self, name: str) -> np.ndarray:
        """Return a state variable or an accumulated energy by name."""
        if name in STATE:
            return self.y[:, STATE.index(name)]
        return self.y[:, _N + ENERGY_TERMS.index(name)]

    def energy_balance(self) -> dict[str, float]:
        """Energy terms (J) from the first to the last sample and the residual."""
        out = {name: float(self.column(name)[-1] - self.column(name)[0])
               for name in ENERGY_TERMS}
        out['kinetic'] = float(self.mechanical[-1, 0] - self.mechanical[0, 0])
        out['potential'] = float(self.mechanical[-1, 1] - self.mechanical[0, 1])
        out['stop_elastic'] = float(self.stop_energy[-1] - self.stop_energy[0])
        out['residual'] = out['pump'] - sum(v for k, v in out.items() if k != 'pump')
        out['relative_residual'] = out['residual'] / out['pump'] if out['pump'] else math.nan
        return out


@dataclass(frozen=True)
class SpoolCommands:
    """
    Spool commands (bucket, lift) in [-1, 1], linear in time between rows.

    ``rows`` (k, 3): t (s, increasing), bucket, lift; held beyond the first
    and last row (``numpy.interp``).  Callable as ``commands(t) -> (bucket,
    lift)``, and readable by the compiled right-hand side.
    """

    rows: np.ndarray

    @classmethod
    def constant(cls, bucket: float, lift: float) -> SpoolCommands:
        """Return commands held at (bucket, lift) for all time."""
        return cls(np.array([[0.0, float(bucket), float(lift)]]))

    @classmethod
    def table(cls, t: Any, bucket: Any, lift: Any) -> SpoolCommands:
        """Return commands linear between the samples (t, bucket, lift)."""
        return cls(np.column_stack([np.asarray(t, dtype=float), np.asarray(bucket, dtype=float),
                                    np.asarray(lift, dtype=float)]))

    def __call__(self, t: float) -> tuple[float, float]:
        """Return (bucket, lift) at time t."""
        r = self.rows
        if len(r) == 1:
            return float(r[0, 1]), float(r[0, 2])
        return float(np.interp(t, r[:, 0], r[:, 1])), float(np.interp(t, r[:, 0], r[:, 2]))


@dataclass(frozen=True)
class LengthReached:
    """
    Terminal event: a cylinder's length reaches ``target`` (m).

    ``cylinder`` 0 is the lift cylinder r3, 1 the bucket cylinder r8; the
    value is r - target, which changes sign when the length passes the
    target (``direction``: +1 lengthening, -1 shortening, 0 either, as
    ``solve_ivp`` reads it).
    """

    linkage: Linkage
    cylinder: int
    target: float
    direction: float = 0.0
    terminal = True

    def __call__(self, t: float, y: np.ndarray) -> float:
        """Return r - target at state y."""
        s = inverse(self.linkage.mechanism, float(y[0]), float(y[1]), check_stroke=False)
        return float(s.r3 if self.cylinder == 0 else s.r8) - self.target


@dataclass(frozen=True)
class Stall:
    """
    Terminal event: a cylinder stalls against the relief.

    The value max(sense r' - speed, relief - p_supply, after - t) falls
    through zero when, later than ``after`` (s), the cylinder's rate in the
    commanded ``sense`` (+1 extending, -1 retracting) is below ``speed``
    (m/s) and the supply gallery is above ``relief`` (Pa).
    """

    linkage: Linkage
    cylinder: int
    sense: float
    relief: float
    speed: float
    after: float
    terminal = True
    direction = -1.0

    def __call__(self, t: float, y: np.ndarray) -> float:
        """Return the stall function at (t, y)."""
        s = inverse(self.linkage.mechanism, float(y[0]), float(y[1]), float(y[2]),
                    float(y[3]), check_stroke=False)
        rate = float(s.r3_dot if self.cylinder == 0 else s.r8_dot)
        return max(self.sense * rate - self.speed, self.relief - float(y[8]), self.after - t)


def _event_rows(events: Any, linkage: Linkage) -> np.ndarray | None:
    """
    Return the rows of the compiled event function (kernel.events).

    None if an event is not declarative, or is of another linkage than the
    simulated one.
    """
    rows = []
    for e in events or ():
        if type(e) not in (LengthReached, Stall):
            return None
        if e.linkage is not linkage and e.linkage != linkage:
            return None
        if type(e) is LengthReached:
            rows.append((0.0, float(e.cylinder), e.target, e.direction, 0.0, 0.0, 0.0))
        else:
            rows.append((1.0, float(e.cylinder), e.sense, e.direction, e.relief, e.speed,
                         e.after))
    return np.array(rows, dtype=float).reshape(len(rows), 7)


#: The integrators of :func:`simulate`.
INTEGRATORS = ('auto', 'compiled', 'scipy')
#: Most steps of the compiled integrator in one run (the ISO 7131 cycle takes about 6400).
MAX_STEPS = 1_000_000


def _atol(circuit: Circuit) -> np.ndarray:
    scale = np.array([1e-9, 1e-9, 1e-8, 1e-8, 1e-9, 1e-7, 1e-9, 1e-7] + [1.0] * 6
                     + [1e-4] * len(ENERGY_TERMS))
    return scale


def simulate(linkage: Linkage, circuit: Circuit, commands: Commands,
             q0: tuple[float, float], t_span: tuple[float, float], *,
             qd0: tuple[float, float] = (0.0, 0.0),
             spools0: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
             pressures0: tuple[float, ...] | None = None, payload: float = 0.0,
             t_eval: Any = None, events: Any = None, rtol: float = 1e-8,
             max_step: float = 0.05, g: float | None = None,
             energies0: tuple[float, ...] | None = None,
             integrator: str = 'auto') -> HydraulicRun:
    """
    Integrate the coupled circuit and linkage from q0 over ``t_span``.

    ``commands(t) -> (bucket, lift)`` spool commands in [-1, 1].  Without
    ``pressures0`` the chambers start at :func:`holding_pressures`.
    ``events``: functions ``(t, y) -> float`` on the full state vector
    (terminal, any direction unless set), e.g. :class:`LengthReached`.
    ``integrator``: ``compiled`` (:mod:`.stiff` on :mod:`.kernel`; needs
    numba, :class:`SpoolCommands` and events of :class:`LengthReached` and
    :class:`Stall`), ``scipy`` (``solve_ivp`` BDF on the Python model), or
    ``auto``: compiled where it can be, else scipy.
    """
    require_bodies(linkage)
    if integrator not in INTEGRATORS:
        raise ValueError(f'integrator must be one of {", ".join(INTEGRATORS)}, '
                         f'got {integrator!r}')
    g = gravity() if g is None else g
    if pressures0 is None:
        pressures0 = holding_pressures(linkage, circuit, q0, payload, g)
    y0 = np.array([q0[0], q0[1], qd0[0], qd0[1], *spools0, *pressures0,
                   *(energies0 or (0.0,) * len(ENERGY_TERMS))], dtype=float)
    bad = [name for name, value in zip((*STATE, *ENERGY_TERMS), y0, strict=True)
           if not math.isfinite(value)]
    if bad:
        raise ValueError(f'the initial state is not finite: {", ".join(bad)}')
    rows = _event_rows(events, linkage)
    compiled = (isinstance(commands, SpoolCommands) and rows is not None
                and compiled_available())
    if integrator == 'compiled' and not compiled:
        raise ValueError('the compiled integrator needs numba, SpoolCommands and events of '
                         'LengthReached or Stall')
    if compiled and integrator != 'scipy':
        tt, yy, hit = _integrate_compiled(linkage, circuit, commands, y0, t_span, payload,
                                          g, t_eval, rows, rtol, max_step)
        return record(linkage, circuit, tt, _finite(tt, yy), commands, payload, hit, g)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        u = commands(t)
        if y.shape[1] == 1:
            # One state: plain floats take the kinematics' fast scalar path.
            res = _eval(linkage, circuit, [float(v) for v in y[:, 0]], u, payload, g)
            return np.array([float(v) for v in (*res['rates'], *res['powers'])])[:, None]
        res = _eval(linkage, circuit, y, u, payload, g)
        rates = np.broadcast_arrays(*res['rates'], *res['powers'])
        return np.stack(rates, 0)

    sol = solve_ivp(rhs, t_span, y0, method='BDF', rtol=rtol, atol=_atol(circuit),
                    vectorized=True, t_eval=t_eval, events=events, max_step=max_step)
    if sol.status == -1:
        raise RuntimeError(f'hydraulic simulation failed at t = {sol.t[-1]:.6g} s: '
                           f'{sol.message}')
    tt, yy = sol.t, sol.y
    hit = tuple(float(te[0]) for te in (sol.t_events or ()) if len(te))
    if hit and (t_eval is not None):
        tt = np.append(tt, hit[0])
        yy = np.concatenate([yy, sol.y_events[[len(te) > 0 for te in sol.t_events].index(
            True)][0][:, None]], axis=1)
    return record(linkage, circuit, tt, _finite(tt, yy), commands, payload, hit, g)


def _finite(tt: np.ndarray, yy: np.ndarray) -> np.ndarray:
    """Return yy (states, samples) if every value is finite, else raise RuntimeError."""
    bad = ~np.all(np.isfinite(yy), axis=0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise RuntimeError(f'hydraulic simulation reached a state that is not finite at '
                           f't = {float(tt[k]):.6g} s')
    return yy


def compiled_available() -> bool:
    """Tell whether the compiled integrator can run (numba imports)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def load_compiled(linkage: Linkage, circuit: Circuit) -> bool:
    """
    Compile, or load from numba's cache, the compiled integrator and kernel.

    Runs it over an empty span (one evaluation), so that a timed run that
    follows measures the integration, not the loading.  Returns whether the
    compiled path is available.
    """
    if not compiled_available():
        return False
    y0 = np.zeros(_N + len(ENERGY_TERMS))
    y0[:2] = linkage.mechanism.initial.theta2, linkage.mechanism.initial.theta14
    rows = _event_rows([LengthReached(linkage, 0, linkage.mechanism.r3_max)], linkage)
    assert rows is not None
    _integrate_compiled(linkage, circuit, SpoolCommands.constant(0.0, 0.0), y0, (0.0, 0.0),
                        0.0, gravity(), None, rows, 1e-6, 0.05)
    return True


def _integrate_compiled(linkage: Linkage, circuit: Circuit, commands: SpoolCommands,
                        y0: np.ndarray, t_span: tuple[float, float], payload: float,
                        g: float, t_eval: Any, rows: np.ndarray, rtol: float,
                        max_step: float) -> tuple[np.ndarray, np.ndarray, tuple[float, ...]]:
    """Integrate with the compiled BDF; return (t, y (states, samples), event times)."""
    from wheel_loader_kinematics.hydraulics import kernel, stiff

    p = kernel.parameters(linkage, circuit, payload, g)
    result = stiff.integrate_cached(
        kernel.plant_rates, float(t_span[0]), float(t_span[1]), y0,
        kernel.flatten(p, commands.rows), rtol, _atol(circuit), max_step,
        kernel.plant_events, kernel.flatten(p, rows), MAX_STEPS, rows[:, 3], t_eval)
    status, ts, ys, t_event, y_event = result[:5]
    if status == -1:
        raise RuntimeError(f'hydraulic simulation failed at t = {ts[-1]:.6g} s: the step '
                           f'size fell below 10 ulp of t, or {MAX_STEPS} steps did not reach '
                           'the end')
    hit = (float(t_event),) if status == 1 else ()
    if t_eval is not None:
        ts, ys = result[9], result[10]
        if hit:
            ts = np.append(ts, t_event)
            ys = np.vstack([ys, y_event[None, :]])
    return np.asarray(ts), np.asarray(ys).T, hit


def record(linkage: Linkage, circuit: Circuit, tt: np.ndarray, yy: np.ndarray,
           commands: Commands, payload: float, events: tuple[float, ...] = (),
           g: float | None = None) -> HydraulicRun:
    """Evaluate every derived quantity at samples (t, y) of an integration."""
    g = gravity() if g is None else g
    u = np.array([commands(float(t)) for t in tt], dtype=float).reshape(len(tt), 2)
    res = _eval(linkage, circuit, yy, (u[:, 0], u[:, 1]), payload, g)
    st = res['state']
    state = inverse(linkage.mechanism, yy[0], yy[1], yy[2], yy[3],
                    np.asarray(res['rates'][2]), np.asarray(res['rates'][3]),
                    check_stroke=False)
    kin, pot = energy(linkage, st, payload, g=g)
    n = len(tt)
    mech = np.stack(np.broadcast_arrays(kin, pot), -1).reshape(n, 2)
    return HydraulicRun(
        t=np.asarray(tt), y=yy.T.copy(), state=state,
        forces=np.stack(np.broadcast_arrays(*res['forces']), -1).reshape(n, 2),
        flows={k: np.broadcast_to(v, (n,)).copy() for k, v in res['flows'].items()},
        commands=u, events=events, mechanical=mech,
        stop_energy=np.broadcast_to(res['stop_energy'], (n,)).copy(),
        powers={k: np.broadcast_to(v, (n,)).copy()
                for k, v in zip(ENERGY_TERMS, res['powers'], strict=True)},
        payload=payload)
