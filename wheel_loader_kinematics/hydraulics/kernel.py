"""
The coupled right-hand side compiled (numba): the same model as :mod:`.coupling`.

:func:`coupling.circuit_rates <wheel_loader_kinematics.hydraulics.coupling.circuit_rates>`
with :func:`~wheel_loader_kinematics.hydraulics.coupling.geometry` is the
model in Python, written once for floats and arrays.  This module is the
same model for one state, in the subset of Python that numba compiles, so
that the stiff integrator (:mod:`.stiff`) runs without the interpreter:
one evaluation takes about 0.9 us inside compiled code, against about 300
us for the Python model.

* The linkage (Li, Liu & Frimpong 2015): loop 3 (Eqs. 12-15) from the
  bucket angle th14 by the dyad of the link and bellcrank; the bellcrank
  and lift arm rigid; loop 2 (Eqs. 8-11) gives r8, th8; loop 1 (Eqs. 4-7)
  r3, th3; the rates and accelerations of each loop as in
  :func:`~wheel_loader_kinematics.kinematics.compound.inverse` (the reverse problem,
  exact: no tables, no iterations).  Angles are carried as unit vectors.
* The pins as sums of rotating vectors (Eq. 3), the bodies' centres of
  mass fixed to their pins (:mod:`~wheel_loader_kinematics.loader.
  dynamics`), and the equations of motion M q'' + h = J^T F by virtual
  power: M from the partial velocities (unit rates), h from the
  accelerations at q'' = 0.
* The circuit of :func:`~wheel_loader_kinematics.hydraulics.coupling.
  circuit_rates`: tilt-priority valve block, load checks, make-up and port
  relief valves, main relief, chambers with the cavitation floor,
  seal friction (the Stribeck curve), the lines' losses and end stops,
  the spools' second-order dynamics, and the power of every loss for the
  energy accumulators.  Each of those laws is written once, in
  :mod:`.valves`, :mod:`.pump` and :mod:`.cylinders`, on numpy's ufuncs,
  and so is their composition, :func:`~.balance.balance`; both are
  compiled here from the same functions (:data:`LAWS`) and called for one
  state.

:func:`~.balance.parameters` packs a Linkage, Circuit and payload into the tuple
the compiled functions read, :func:`flatten` into one float64 array with
the spool commands or the event rows, for the integrator's function
signature (:func:`plant_rates`, :func:`plant_events`).  The node's plant
(:mod:`~wheel_loader_kinematics.hydraulics.plant`) takes the linkage's
terms and the circuit apart, as its scheme freezes them
(:func:`linkage_terms`, :func:`frozen_rates`, :func:`frozen_jacobian`).
test/test_hydraulic_kernel.py checks every compiled function against the
Python model at states over the whole stroke and beyond.
"""

from __future__ import annotations

import math

import numba
from numba.extending import register_jitable
import numpy as np
from wheel_loader_kinematics.hydraulics.balance import (
    balance,
    cylinder_friction,
    cylinder_lines,
    cylinder_stop,
    Parameters,
)
from wheel_loader_kinematics.hydraulics.cylinders import (
    chamber_volumes,
    end_stop,
    line_force,
    line_loss,
    pressure_rate,
    seal_friction,
)
from wheel_loader_kinematics.hydraulics.pump import relief_flow
from wheel_loader_kinematics.hydraulics.valves import (
    check_valve,
    orifice,
    section_flows,
    spool_acceleration,
    spool_openings,
)

__all__ = ['equations_of_motion', 'events', 'flatten', 'frozen_jacobian', 'frozen_rates',
           'linkage_terms', 'plant_events', 'plant_rates', 'rates', 'SIZE']

# --------------------------------------------------------------------------
# Linkage: positions (unit vectors), rates, pins and bodies.

_jit = numba.njit(cache=True, nogil=True)
#: The functions that take the parameters and run several times per evaluation,
#: inlined in numba's IR (a call would copy the parameter tuple each time).
_inline = numba.njit(cache=True, nogil=True, inline='always')


@_inline
def _pose(p: Parameters, th2: float, th14: float) -> tuple[float, ...]:
    """
    Lengths and unit vectors of a pose (th2, th14): loops 3, 2, 1 (Eqs. 12-13, 8-9, 4-5).

    Returns (r3, r8, c2, s2, c3, s3, c8, s8, c9, s9, c10, s10, c12, s12, c13,
    s13, c14, s14); th12, th13, th14 in the lift-arm frame.
    """
    c14, s14 = math.cos(th14), math.sin(th14)
    cx = -(p.r14 * c14 + p.r15x)
    cy = -(p.r14 * s14 + p.r15y)
    # The dyad of loops.dyad: r12 e^(i th12) + r13 e^(i th13) = c.
    d2 = cx * cx + cy * cy
    d = math.sqrt(d2)
    ux, uy = cx / d, cy / d
    cg = (p.r12 * p.r12 + d2 - p.r13 * p.r13) / (2.0 * p.r12 * d)
    cg = min(max(cg, -1.0), 1.0)
    sg = p.link_branch * math.sqrt(1.0 - cg * cg)
    c12 = ux * cg + uy * sg
    s12 = uy * cg - ux * sg
    bx, by = cx - p.r12 * c12, cy - p.r12 * s12
    lb = math.sqrt(bx * bx + by * by)
    c13, s13 = bx / lb, by / lb
    c2, s2 = math.cos(th2), math.sin(th2)
    c10 = c2 * p.lift_arm_c - s2 * p.lift_arm_s
    s10 = s2 * p.lift_arm_c + c2 * p.lift_arm_s
    cb = c12 * p.bellcrank_c - s12 * p.bellcrank_s
    sb = s12 * p.bellcrank_c + c12 * p.bellcrank_s
    c9, s9 = cb * c2 - sb * s2, sb * c2 + cb * s2
    px = -(p.r9 * c9 + p.r10 * c10 + p.r11x)
    py = -(p.r9 * s9 + p.r10 * s10 + p.r11y)
    r8 = math.sqrt(px * px + py * py)
    c8, s8 = px / r8, py / r8
    px = -(p.r1x + p.r2 * c2)
    py = -(p.r1y + p.r2 * s2)
    r3 = math.sqrt(px * px + py * py)
    c3, s3 = px / r3, py / r3
    return (r3, r8, c2, s2, c3, s3, c8, s8, c9, s9, c10, s10, c12, s12, c13, s13, c14, s14)


@_jit
def _dyad_rates(ra: float, ca: float, sa: float, rb: float, cb: float, sb: float,
                vx: float, vy: float) -> tuple[float, float]:
    sine = ca * sb - sa * cb
    return -(vx * cb + vy * sb) / (ra * sine), (vx * ca + vy * sa) / (rb * sine)


@_jit
def _vector_rates(r: float, c: float, s: float, vx: float, vy: float) -> tuple[float, float]:
    return -(vx * c + vy * s), (vx * s - vy * c) / r


@_inline
def _motion(p: Parameters, x: tuple[float, ...], w2: float, w14: float, a2: float,
            a14: float) -> tuple[float, ...]:
    """
    Rates and accelerations of a pose (Eqs. 14-15, 10-11, 6-7).

    Returns (w3, w8, w9, w12, w13, a3, a8, a9, a12, a13, r3', r8', r3'', r8'').
    """
    r3, r8, c2, s2, c3, s3, c8, s8, c9, s9, c10, s10, c12, s12, c13, s13, c14, s14 = x
    # Loop 3: the crank r14 drives the dyad r12, r13 (loops.crank_dyad_rates).
    vc = p.r14 * w14
    w12, w13 = _dyad_rates(p.r12, c12, s12, p.r13, c13, s13, -vc * s14, vc * c14)
    radial_c, tangential_c = -vc * w14, p.r14 * a14
    radial_a, radial_b = -p.r12 * w12 * w12, -p.r13 * w13 * w13
    a12, a13 = _dyad_rates(p.r12, c12, s12, p.r13, c13, s13,
                           radial_c * c14 - tangential_c * s14 + radial_a * c12 + radial_b * c13,
                           radial_c * s14 + tangential_c * c14 + radial_a * s12 + radial_b * s13)
    w9, a9 = w12 + w2, a12 + a2
    v9, v10 = p.r9 * w9, p.r10 * w2
    r8d, w8 = _vector_rates(r8, c8, s8, -v9 * s9 - v10 * s10, v9 * c9 + v10 * c10)
    radial8, tangential8 = -r8 * w8 * w8, 2.0 * r8d * w8
    radial9, tangential9 = -v9 * w9, p.r9 * a9
    radial10, tangential10 = -v10 * w2, p.r10 * a2
    r8dd, a8 = _vector_rates(
        r8, c8, s8,
        radial8 * c8 - tangential8 * s8 + radial9 * c9 - tangential9 * s9
        + radial10 * c10 - tangential10 * s10,
        radial8 * s8 + tangential8 * c8 + radial9 * s9 + tangential9 * c9
        + radial10 * s10 + tangential10 * c10)
    v2 = p.r2 * w2
    r3d, w3 = _vector_rates(r3, c3, s3, -v2 * s2, v2 * c2)
    radial3, tangential3 = -r3 * w3 * w3, 2.0 * r3d * w3
    radial2, tangential2 = -v2 * w2, p.r2 * a2
    r3dd, a3 = _vector_rates(r3, c3, s3,
                             radial3 * c3 - tangential3 * s3 + radial2 * c2 - tangential2 * s2,
                             radial3 * s3 + tangential3 * c3 + radial2 * s2 + tangential2 * c2)
    return (w3, w8, w9, w12, w13, a3, a8, a9, a12, a13, r3d, r8d, r3dd, r8dd)


@_jit
def _term(base: tuple[float, ...], length: float, c: float, s: float, w: float,
          a: float) -> tuple[float, ...]:
    """Return base + length e^(i th): (x, z, vx, vz, ax, az) of a rotating vector (Eq. 3)."""
    return (base[0] + length * c, base[1] + length * s, base[2] - length * w * s,
            base[3] + length * w * c, base[4] - length * (a * s + w * w * c),
            base[5] + length * (a * c - w * w * s))


@_jit
def _rot(c: float, s: float, ca: float, sa: float) -> tuple[float, float]:
    return c * ca - s * sa, s * ca + c * sa


@_inline
def _frames(p: Parameters, x: tuple[float, ...], w2: float, w14: float, a2: float,
            a14: float) -> tuple[tuple[float, ...], tuple[float, float, float, float]]:
    """
    Return the frame of every body at rates (w2, w14) and accelerations (a2, a14).

    Returns, in BODIES order, (x, z, vx, vz, ax, az of the body's pin, cos phi,
    sin phi, phi', phi''), and (r3', r8', r3'', r8'').
    """
    r3, r8, c2, s2, c3, s3, c8, s8, c9, s9, c10, s10, c12, s12, c13, s13, c14, s14 = x
    w3, w8, w9, w12, w13, a3, a8, a9, a12, a13, r3d, r8d, r3dd, r8dd = _motion(
        p, x, w2, w14, a2, a14)
    cx4, sx4 = _rot(c2, s2, p.x4_c, p.x4_s)           # phi4 = th2 + x4_offset
    pin_a = (p.origin_x, p.origin_z, 0.0, 0.0, 0.0, 0.0)
    pin_b = (p.pin_b_x, p.pin_b_z, 0.0, 0.0, 0.0, 0.0)
    pin_c = _term(pin_a, p.r2, c2, s2, w2, a2)
    if p.arm_pivot > 0.5:
        cp, sp = _rot(c2, s2, p.pivot_c, p.pivot_s)
        pin_f = _term(pin_a, p.pivot_length, cp, sp, w2, a2)
        pin_d = _term(pin_f, p.r10, c10, s10, w2, a2)
    else:
        pin_f = _term(pin_a, -p.r10, c10, s10, w2, a2)
        pin_d = (p.pin_d_x, p.pin_d_z, 0.0, 0.0, 0.0, 0.0)
    pin_e = _term(pin_f, -p.r9, c9, s9, w9, a9)
    c12x, s12x = _rot(c12, s12, cx4, sx4)
    pin_g = _term(pin_f, p.r12, c12x, s12x, w12 + w2, a12 + a2)
    c15, s15 = _rot(c2, s2, p.arm15_c, p.arm15_s)
    pin_o5 = _term(pin_f, -p.r15, c15, s15, w2, a2)
    c13x, s13x = _rot(c13, s13, cx4, sx4)
    c14x, s14x = _rot(c14, s14, cx4, sx4)
    bucket = (c14x, s14x, w14 + w2, a14 + a2)
    frames = (pin_a + (c2, s2, w2, a2), pin_f + (c9, s9, w9, a9),
              pin_g + (c13x, s13x, w13 + w2, a13 + a2), pin_o5 + bucket,
              pin_b + (c3, s3, w3, a3), pin_c + (c3, s3, w3, a3),
              pin_d + (c8, s8, w8, a8), pin_e + (c8, s8, w8, a8), pin_o5 + bucket)
    return frames, (r3d, r8d, r3dd, r8dd)


@_jit
def _body(frame: tuple[float, ...], u: float, v: float) -> tuple[float, ...]:
    """Return the centre of mass (x, z, vx, vz, ax, az) of a body at (u, v) in its frame."""
    c, s, w, a = frame[6], frame[7], frame[8], frame[9]
    rx, rz = c * u - s * v, s * u + c * v
    return (frame[0] + rx, frame[1] + rz, frame[2] - w * rz, frame[3] + w * rx,
            frame[4] - a * rz - w * w * rx, frame[5] + a * rx - w * w * rz)


@_jit
def equations_of_motion(p: Parameters, th2: float, th14: float, w2: float, w14: float
                        ) -> tuple[float, ...]:
    """
    M, h and J at (q, q'): the equations of motion M q'' + h = J^T F (virtual power).

    Returns (m11, m12, m22, h1, h2, j11, j12, j21, j22, r3, r8, r3', r8');
    J's rows are d(r3, r8)/dq, as
    :func:`~wheel_loader_kinematics.loader.dynamics.equations_of_motion`:
    the partial velocities are the velocities at unit rates, h the
    accelerations at q'' = 0 with the weights.
    """
    x = _pose(p, th2, th14)
    f1, (j11, j21, _, _) = _frames(p, x, 1.0, 0.0, 0.0, 0.0)
    f2, (j12, j22, _, _) = _frames(p, x, 0.0, 1.0, 0.0, 0.0)
    fq, (v3, v8, _, _) = _frames(p, x, w2, w14, 0.0, 0.0)
    m11 = m12 = m22 = h1 = h2 = 0.0
    for k in range(len(f1)):
        mk, ik = p.mass[k], p.inertia[k]
        u, v = p.local_u[k], p.local_v[k]
        b1, b2, bq = _body(f1[k], u, v), _body(f2[k], u, v), _body(fq[k], u, v)
        o1, o2, oq = f1[k][8], f2[k][8], fq[k][9]
        m11 += mk * (b1[2] * b1[2] + b1[3] * b1[3]) + ik * o1 * o1
        m12 += mk * (b1[2] * b2[2] + b1[3] * b2[3]) + ik * o1 * o2
        m22 += mk * (b2[2] * b2[2] + b2[3] * b2[3]) + ik * o2 * o2
        ax, az = bq[4], bq[5] + p.g
        h1 += mk * (ax * b1[2] + az * b1[3]) + ik * oq * o1
        h2 += mk * (ax * b2[2] + az * b2[3]) + ik * oq * o2
    return (m11, m12, m22, h1, h2, j11, j12, j21, j22, x[0], x[1], v3, v8)


# --------------------------------------------------------------------------
# Circuit (coupling.circuit_rates, one state).  The laws of the valves, the
# pump's relief and the cylinders, and balance.balance that composes them, are
# the Python model's own functions: numba
# compiles them where the code below calls them (their constants and code are
# frozen into this module's cache, which `python -m
# wheel_loader_kinematics.hydraulics` rebuilds when any source changes).

#: The laws the compiled circuit calls, in the modules that write them.
LAWS = (orifice, check_valve, spool_openings, section_flows, spool_acceleration, relief_flow,
        chamber_volumes, pressure_rate, seal_friction, end_stop, line_loss, line_force,
        cylinder_friction, cylinder_stop, cylinder_lines)
for _law in LAWS:
    register_jitable(_law)
#: The composition of the laws (inlined: a call would copy the parameter tuple).
register_jitable(inline='always')(balance)


@_jit
def rates(t: float, y: np.ndarray, p: Parameters, commands: np.ndarray) -> np.ndarray:
    """
    Return d/dt of the state and energy accumulators (coupling.STATE, then ENERGY_TERMS).

    ``commands`` (k, 3): rows (t, bucket, lift), the spool commands
    linear in t between the rows and held beyond the first and last.
    """
    if commands.shape[0] == 1:
        ub, ul = commands[0, 1], commands[0, 2]
    else:
        ub = np.interp(t, commands[:, 0], commands[:, 1])
        ul = np.interp(t, commands[:, 0], commands[:, 2])
    return _circuit(p, y, ub, ul, equations_of_motion(p, y[0], y[1], y[2], y[3]))


@_inline
def _circuit(p: Parameters, y: np.ndarray, ub: float, ul: float,
             terms: tuple[float, ...]) -> np.ndarray:
    """
    Return the rates and powers (24,) of :func:`~.balance.balance` at y, spools (ub, ul).

    ``terms``: the linkage's (m11, m12, m22, h1, h2, j11, j12, j21, j22, r3,
    r8, r3', r8'), as :func:`equations_of_motion` gives them.  The order is
    coupling.STATE's rates, then coupling.ENERGY_TERMS.
    """
    b = balance(p, y, ub, ul, terms)
    out = np.empty(24)
    out[0], out[1], out[2], out[3] = y[2], y[3], b.qdd2, b.qdd14
    out[4], out[5], out[6], out[7] = y[5], b.spool_acc_bucket, y[7], b.spool_acc_lift
    out[8], out[9], out[10] = b.dp_supply, b.dp_carry_over, b.dp_lift_piston
    out[11], out[12], out[13] = b.dp_lift_annulus, b.dp_bucket_piston, b.dp_bucket_annulus
    out[14], out[15], out[16], out[17] = b.w_pump, b.w_throttle, b.w_relief, b.w_leak
    out[18], out[19], out[20] = b.w_friction, b.w_stop, b.e_compression
    out[21], out[22], out[23] = b.w_cavitation, b.w_tank, b.w_lines
    return out


@_jit
def events(t: float, y: np.ndarray, args: tuple[Parameters, np.ndarray]) -> np.ndarray:
    """
    Return the value of every terminal event at (t, y): LengthReached, Stall rows.

    ``args`` = (parameters, rows); a row (0, cylinder, target, direction, ...)
    is r - target, a row (1, cylinder, sense, direction, relief, speed, after)
    is max(sense r' - speed, relief - p_supply, after - t).
    """
    p, rows = args
    out = np.empty(rows.shape[0])
    if rows.shape[0] == 0:
        return out
    x = _pose(p, y[0], y[1])
    moving = _motion(p, x, y[2], y[3], 0.0, 0.0)
    for i in range(rows.shape[0]):
        k = int(rows[i, 1])
        if rows[i, 0] == 0.0:
            out[i] = x[k] - rows[i, 2]
        else:
            rate = moving[10 + k]
            out[i] = max(rows[i, 2] * rate - rows[i, 5], rows[i, 4] - y[8], rows[i, 6] - t)
    return out


# --------------------------------------------------------------------------
# Flat form: the parameters, spool commands and event rows in one float64 array,
# for the integrator's function-pointer signature (stiff.FUNCTION_TYPE).

#: Length of the flattened :class:`Parameters` (its floats, then its arrays in order).
SIZE = 137


def flatten(p: Parameters, table: np.ndarray) -> np.ndarray:
    """
    Return ``p`` and a table (k, columns) as one array: SIZE values, k, the rows.

    The table is the spool commands (t, bucket, lift) for :func:`plant_rates`
    or the event rows for :func:`plant_events`.
    """
    values = [np.atleast_1d(np.asarray(v, dtype=float)).ravel() for v in p]
    flat = np.concatenate(values)
    if flat.size != SIZE:
        raise ValueError(f'Parameters flatten to {flat.size} values, not {SIZE}')
    table = np.asarray(table, dtype=float)
    return np.concatenate([flat, [float(len(table))], table.ravel()])


@_jit
def _unpack(flat: np.ndarray) -> Parameters:
    """Return the parameters of a flat array (the inverse of :func:`flatten`; views)."""
    return Parameters(flat[0], flat[1], flat[2], flat[3], flat[4], flat[5], flat[6], flat[7],
                      flat[8], flat[9], flat[10], flat[11], flat[12], flat[13], flat[14], flat[15],
                      flat[16], flat[17], flat[18], flat[19], flat[20], flat[21], flat[22],
                      flat[23], flat[24], flat[25], flat[26], flat[27], flat[28], flat[29],
                      flat[30], flat[31], flat[32], flat[33], flat[34], flat[35], flat[36],
                      flat[37], flat[38], flat[39], flat[40], flat[41], flat[42], flat[43],
                      flat[44], flat[45], flat[46], flat[47], flat[48], flat[49], flat[50],
                      flat[51], flat[52], flat[53], flat[54], flat[55:64], flat[64:73],
                      flat[73:82], flat[82:91], flat[91:98], flat[98:105], flat[105:121],
                      flat[121:137])


_SIGNATURE = numba.float64[::1](numba.float64, numba.float64[::1], numba.float64[::1])


@numba.njit(_SIGNATURE, cache=True, nogil=True)
def plant_rates(t: float, y: np.ndarray, flat: np.ndarray) -> np.ndarray:
    """Return :func:`rates` of the flat form (parameters and spool commands)."""
    k = int(flat[SIZE])
    commands = np.ascontiguousarray(flat[SIZE + 1:SIZE + 1 + 3 * k]).reshape((k, 3))
    return rates(t, y, _unpack(flat), commands)


@numba.njit(_SIGNATURE, cache=True, nogil=True)
def plant_events(t: float, y: np.ndarray, flat: np.ndarray) -> np.ndarray:
    """Return :func:`events` of the flat form (parameters and event rows)."""
    k = int(flat[SIZE])
    rows = np.ascontiguousarray(flat[SIZE + 1:SIZE + 1 + 7 * k]).reshape((k, 7))
    return events(t, y, (_unpack(flat), rows))


# --------------------------------------------------------------------------
# The node's plant (hydraulics.plant): the circuit with the linkage's terms given.

@numba.njit(cache=True, nogil=True)
def linkage_terms(q: np.ndarray, flat: np.ndarray) -> np.ndarray:
    """
    Return :func:`equations_of_motion` at q = (th2, th14, th2', th14') as an array.

    (m11, m12, m22, h1, h2, j11, j12, j21, j22, r3, r8, r3', r8').
    """
    return np.array(equations_of_motion(_unpack(flat), q[0], q[1], q[2], q[3]))


@numba.njit(cache=True, nogil=True)
def frozen_rates(y: np.ndarray, ub: float, ul: float, terms: np.ndarray, flat: np.ndarray,
                 theta: np.ndarray) -> np.ndarray:
    """
    Return the rates and powers (24,) at y with the linkage's ``terms`` frozen.

    The terms solved at the pose ``theta`` = (th2, th14), carried to y as
    the plant carries them (:func:`_shifted`): exact at y's pose = theta.
    """
    return _circuit(_unpack(flat), y, ub, ul, _shifted(terms, y, theta))


@numba.njit(cache=True, nogil=True)
def frozen_jacobian(y: np.ndarray, ub: float, ul: float, terms: np.ndarray,
                    flat: np.ndarray, delta: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """
    Return d(rates)/dy (14, 14) by forward differences of ``delta``, the terms frozen.

    The linkage's terms follow q as the plant's frozen pose does: r = r0 + J
    (q - q0), v = J q' with ``theta`` = q0 (th2, th14) the pose they were
    solved at (M and h are held).
    """
    p = _unpack(flat)
    n = 14
    out = np.empty((n, n))
    base = _circuit(p, y, ub, ul, _shifted(terms, y, theta))
    z = y.copy()
    for j in range(n):
        z[j] = y[j] + delta[j]
        f = _circuit(p, z, ub, ul, _shifted(terms, z, theta))
        for i in range(n):
            out[i, j] = (f[i] - base[i]) / delta[j]
        z[j] = y[j]
    return out


@_inline
def _shifted(terms: np.ndarray, y: np.ndarray, theta: np.ndarray) -> tuple[float, ...]:
    """Return the terms with r = r0 + J (q - q0) and v = J q' at y (the plant's freezing)."""
    j11, j12, j21, j22 = terms[5], terms[6], terms[7], terms[8]
    d2, d14 = y[0] - theta[0], y[1] - theta[1]
    return (terms[0], terms[1], terms[2], terms[3], terms[4], j11, j12, j21, j22,
            terms[9] + j11 * d2 + j12 * d14, terms[10] + j21 * d2 + j22 * d14,
            j11 * y[2] + j12 * y[3], j21 * y[2] + j22 * y[3])
