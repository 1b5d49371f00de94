"""
Payload weighing from the lift and bucket cylinder pressures.

Inputs are what a machine senses: the sample times ``t``, the cylinder
lengths ``r3``, ``r8`` and the four chamber pressures (:data:`SENSOR_COLUMNS`);
the machine is its description (hinge points, ``bodies:``, cylinder bores,
rods and counts).

Model.  The equations of motion of the front end
(:mod:`~wheel_loader_kinematics.loader.dynamics`, virtual power):
M(q) q'' + h(q, q') = J(q)^T F, q = (th2, th14), J = d(r3, r8)/dq, F the
mechanical cylinder forces.  The sensed hydraulic force of a cylinder is
F_hyd = p_piston A_piston - p_annulus A_annulus (the plant's Eq. in
:mod:`~wheel_loader_kinematics.hydraulics.coupling`), and
F = F_hyd - F_l(r') - F_f(r') - delta with the hose lines' loss F_l of the
description's circuit (the pressures are the chambers' at the valve's end of
the lines: ``Chambers.line_force``), the friction F_f = F_c tanh(r'/v_w) + c_v r'
(:mod:`~wheel_loader_kinematics.hydraulics.cylinders`) and a force offset
delta from the calibration.  A payload of mass m, a point at p = (u, v) in
the bucket frame (origin the bucket pivot O5), adds to the generalised
force Q_j = m (a_p + g e_z) . dp/dq_j.  With p = O5 + R(psi) (u, v) this is
linear in the load's inertial parameters theta = (m, m u, m v, m (u^2 + v^2))
(Atkeson, An & Hollerbach 1986, the load's parameters of a manipulator):

    Q_j = m Q0_j + m u A_j + m v B_j + m (u^2 + v^2) alpha_psi dpsi/dq_j,

Q0 the term of a unit mass at O5, A and B those of unit moments along the
bucket axes (their u^2, v^2 parts taken out), alpha_psi the bucket's
absolute angular acceleration.  In the cylinders' forces, per sample,

    F_hyd - F_f - delta - J^-T (M0 q'' + h0) = J^-T Q(theta),

M0, h0 the front end without payload.  The last parameter is the load's
second moment, taken as m rho^2 with rho the distance of the centre from
O5 (iterated from the estimate), so that the unknowns (m, m u, m v) enter
linearly and a weighing window is one weighted least-squares fit.  Its
standard deviation propagates the sensors' noise through the fit and adds
the calibration's covariance (JCGM 100:2008, the GUM, Eq. 10 and 13:
:func:`_sensor_cov`, :func:`_fit_window`).  The lengths' rates and
accelerations come from a Savitzky-Golay differentiator (Savitzky & Golay
1964, ``scipy.signal.savgol_filter``, cubic over ``smoothing_s``), the
pressures through the kernel whose second difference is the accelerations'
(``_smooth_pressures``), so that both sides carry the same inertia.  A hold
is found from the length's rate and, with the circuit, from the rates that
the closed chambers' pressures tell (:func:`oil_rates`).

At rest the bucket-pivot equation gives m g (x_p - x_O5) and the lift-arm
equation m g (x_p - x_A): the mass is identified from one pose, the
horizontal place of the centre with it; its height only from a motion that
turns the bucket.  A weak prior (the centre within about 0.5 m of
``bucket.load_point``) keeps the fit defined where the centre is not.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import hashlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from wheel_loader_kinematics.estimation.columns import checked_columns, smoothing_span
from wheel_loader_kinematics.hydraulics.cylinders import chamber_volumes
from wheel_loader_kinematics.kinematics.compound import forward, inverse, State
from wheel_loader_kinematics.loader.dynamics import (
    inverse_dynamics,
    payload_local,
    require_bodies,
)
from wheel_loader_kinematics.loader.geometry import bucket_point
from wheel_loader_kinematics.loader.hinge import gravity, Linkage

__all__ = ['Calibration', 'calibrate', 'CalibrationError', 'COVARIANCE_ORDER', 'machine_key',
           'Samples', 'oil_rates', 'SENSOR_COLUMNS', 'Settings', 'weigh', 'weigh_window',
           'Weighing', 'WeighingError', 'Window', 'windows']

#: The columns of a sensor record, as the ``hydraulic`` subcommand names them.
SENSOR_COLUMNS = ('t', 'r3', 'r8', 'p_lift_piston', 'p_lift_annulus', 'p_bucket_piston',
                  'p_bucket_annulus')
_PRESSURES = SENSOR_COLUMNS[3:]
#: Version of the calibration file's layout.
CALIBRATION_FORMAT = 1
#: The calibrated parameters of the calibration's ``covariance``, in its order.
COVARIANCE_ORDER = ('lift_cylinder.coulomb_friction', 'lift_cylinder.viscous_friction',
                    'lift_cylinder.force_offset', 'bucket_cylinder.force_offset')


class WeighingError(ValueError):
    """Input the weigher cannot use; the message is one line naming what is wrong."""


class CalibrationError(WeighingError):
    """A calibration that does not fit the machine, or that cannot be read."""


def machine_key(data: Any) -> str:
    """
    Return the key of a machine description: SHA-256 of its data, canonical JSON.

    ``data`` is the parsed description (``descriptions.load_description``);
    the free-text ``description`` field does not count.  Any change of a
    hinge point, a mass, a bore or the circuit changes the key.
    """
    if isinstance(data, dict):
        data = {k: v for k, v in data.items() if k != 'description'}
    text = json.dumps(data, sort_keys=True, separators=(',', ':'), default=str)
    return hashlib.sha256(text.encode('utf-8')).hexdigest()[:16]


@dataclass(frozen=True)
class Settings:
    """
    How windows are found and fitted.

    ``window`` (r3 low, high in m): the lift-cylinder lengths of the
    weighing window (default: 30 % to 75 % of the stroke); ``smoothing_s``
    the Savitzky-Golay span (s); ``friction_velocity`` v_w (m/s) of the
    weigher's friction law (wider than the plant's: rates from noisy
    lengths); ``min_speed`` (m/s) a lift slower than this in the window
    has stopped; ``hold_speed`` (m/s) and ``hold_s`` (s) an arm held
    (static weighing); ``stop_margin`` (m) a cylinder closer to a stroke end
    is against its stop; ``relief_fraction`` a chamber pressure at or above
    this fraction of the relief setting means the relief is open;
    ``lift_rise`` (m) the rise that makes a lift; ``oil_rate_s`` (s) the
    span of the pressures' differentiator of the cylinders' rates by the
    oil (:func:`oil_rates`), which a hold keeps below ``hold_speed`` too.
    """

    window: tuple[float, float]
    smoothing_s: float = 0.5
    friction_velocity: float = 0.01
    min_speed: float = 0.01
    hold_speed: float = 0.004
    hold_s: float = 1.0
    stop_margin: float = 0.003
    relief_fraction: float = 0.95
    lift_rise: float = 0.03
    oil_rate_s: float = 0.1

    @classmethod
    def default(cls, linkage: Linkage) -> Settings:
        """Return the settings with the window at 30-75 % of the lift-cylinder stroke."""
        m = linkage.mechanism
        stroke = m.r3_max - m.r3_min
        return cls(window=(round(m.r3_min + 0.30 * stroke, 3),
                           round(m.r3_min + 0.75 * stroke, 3)))


@dataclass(frozen=True)
class Samples:
    """A sensor record on a uniform time grid (s, m, Pa): ``p`` (n, 4) as _PRESSURES."""

    t: np.ndarray
    r3: np.ndarray
    r8: np.ndarray
    p: np.ndarray
    source: str = '<samples>'

    @classmethod
    def from_columns(cls, columns: dict[str, np.ndarray], source: str = '<samples>'
                     ) -> Samples:
        """
        Check the sensor columns and put them on a uniform grid (linear interpolation).

        Raises :class:`WeighingError` for a missing column, a sample that is
        not finite, time that does not increase, or a gap of more than ten
        median steps.
        """
        data = checked_columns(columns, SENSOR_COLUMNS, source, WeighingError, least=10,
                               what='a sensor record', purpose='to weigh')
        t = data['t']
        n = len(t)
        steps = np.diff(t)
        if np.any(steps <= 0.0):
            k = int(np.flatnonzero(steps <= 0.0)[0]) + 1
            raise WeighingError(f'{source}: t does not increase at sample {k} '
                                f'(t = {t[k]!r} after {t[k - 1]!r})')
        dt = float(np.median(steps))
        if np.max(steps) > 10.0 * dt:
            k = int(np.argmax(steps))
            raise WeighingError(f'{source}: a gap of {steps[k]:.3g} s in t after '
                                f't = {t[k]:.6g} s (the median step is {dt:.3g} s)')
        grid = t[0] + dt * np.arange(int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
        if len(grid) == n and np.allclose(grid, t, rtol=0.0, atol=1e-6 * dt):
            grid = t

            def at(x: np.ndarray) -> np.ndarray:
                return x
        else:

            def at(x: np.ndarray) -> np.ndarray:
                return np.interp(grid, t, x)
        return cls(t=grid, r3=at(data['r3']), r8=at(data['r8']),
                   p=np.stack([at(data[c]) for c in _PRESSURES], -1), source=source)

    @property
    def dt(self) -> float:
        """Return the sample step (s)."""
        return float(self.t[1] - self.t[0])


@dataclass(frozen=True)
class Window:
    """
    A stretch of a record to weigh: ``kind`` 'lift', 'lower' or 'hold'.

    ``start``, ``stop`` sample indices (stop exclusive); ``reason`` None for
    a valid window, else why it is skipped; ``fatal`` True for a lift that
    never reaches the window (bad input, not a skipped window).
    """

    kind: str
    start: int
    stop: int
    t_start: float
    t_end: float
    reason: str | None = None
    fatal: bool = False


@dataclass(frozen=True)
class Weighing:
    """One window's estimate: payload (kg) and its standard deviation, centre (m)."""

    kind: str
    t_start: float
    t_end: float
    payload_kg: float
    sigma_kg: float
    centre: tuple[float, float]
    samples: int

    def as_dict(self) -> dict[str, Any]:
        """Return the JSON record of the estimate."""
        return {'t_start': self.t_start, 't_end': self.t_end,
                'payload_kg': self.payload_kg, 'sigma_kg': self.sigma_kg}


@dataclass(frozen=True)
class Calibration:
    """
    What calibration lifts tell: friction and force offsets of the cylinders.

    ``lift_coulomb`` (N), ``lift_viscous`` (N s/m) the lift cylinders'
    friction F_c tanh(r3'/v_w) + c_v r3'; ``lift_offset``, ``bucket_offset``
    (N) constant force offsets (sensor offsets, what the model misses);
    the bucket cylinders' friction is the description's.  ``machine`` and
    ``machine_key`` (:func:`machine_key`) say which machine it belongs to;
    ``lifts`` the calibration windows with the known and the re-estimated
    payload (kg).  ``covariance`` (4 x 4, SI units, :data:`COVARIANCE_ORDER`)
    is that of the fitted friction and offsets by the calibration lifts'
    sensor noise; empty for none known (a weighing's ``sigma_kg`` then
    leaves the calibration out).
    """

    machine: str
    machine_key: str
    settings: Settings
    lift_coulomb: float
    lift_viscous: float
    lift_offset: float
    bucket_offset: float
    bucket_coulomb: float = 0.0
    bucket_viscous: float = 0.0
    lifts: tuple[dict[str, Any], ...] = field(default=(), compare=False)
    covariance: tuple[tuple[float, ...], ...] = field(default=(), compare=False)

    def to_dict(self) -> dict[str, Any]:
        """Return the calibration file's content."""
        s = self.settings
        return {
            'weighing_calibration': CALIBRATION_FORMAT,
            'machine': self.machine,
            'machine_key': self.machine_key,
            'window': {'r3_low': s.window[0], 'r3_high': s.window[1]},
            'smoothing_s': s.smoothing_s,
            'friction_velocity': s.friction_velocity,
            'lift_cylinder': {'coulomb_friction': self.lift_coulomb,
                              'viscous_friction': self.lift_viscous,
                              'force_offset': self.lift_offset},
            'bucket_cylinder': {'coulomb_friction': self.bucket_coulomb,
                                'viscous_friction': self.bucket_viscous,
                                'force_offset': self.bucket_offset},
            'covariance': [list(row) for row in self.covariance],
            'lifts': [dict(x) for x in self.lifts],
        }

    def write(self, path: str | Path) -> None:
        """Write the calibration YAML (replaced whole)."""
        import yaml

        path = Path(path)
        tmp = path.with_name(path.name + '.tmp')
        text = '# payload weighing calibration (wheel-loader-kinematics calibrate-weigh)\n'
        text += yaml.safe_dump(self.to_dict(), sort_keys=False)
        tmp.write_text(text, encoding='utf-8')
        tmp.replace(path)

    @classmethod
    def read(cls, path: str | Path) -> Calibration:
        """Read a calibration YAML; :class:`CalibrationError` names what is wrong."""
        import yaml

        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text(encoding='utf-8'))
        except FileNotFoundError:
            raise CalibrationError(f'{path}: no such calibration file') from None
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            reason = ' '.join(str(exc).split())
            raise CalibrationError(f'{path}: cannot read the calibration: {reason}') from None
        if not isinstance(data, dict) or data.get('weighing_calibration') != CALIBRATION_FORMAT:
            raise CalibrationError(f'{path}: not a weighing calibration (expected '
                                   f'weighing_calibration: {CALIBRATION_FORMAT})')

        def number(where: dict[str, Any], key: str, label: str) -> float:
            value = where.get(key) if isinstance(where, dict) else None
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise CalibrationError(f'{path}: {label} must be a finite number, '
                                       f'got {value!r}')
            return float(value)

        lift, bucket = data.get('lift_cylinder'), data.get('bucket_cylinder')
        window = data.get('window')
        low = number(window, 'r3_low', 'window.r3_low')
        high = number(window, 'r3_high', 'window.r3_high')
        if not low < high:
            raise CalibrationError(f'{path}: window.r3_low {low} must be below r3_high {high}')
        settings = Settings(window=(low, high),
                            smoothing_s=number(data, 'smoothing_s', 'smoothing_s'),
                            friction_velocity=number(data, 'friction_velocity',
                                                     'friction_velocity'))
        for key in ('machine', 'machine_key'):
            if not isinstance(data.get(key), str):
                raise CalibrationError(f'{path}: {key} must be a string, '
                                       f'got {data.get(key)!r}')
        covariance = data.get('covariance') or []
        if not isinstance(covariance, list) or len(covariance) not in (0, 4) or any(
                not isinstance(row, list) or len(row) != 4 for row in covariance):
            raise CalibrationError(f'{path}: covariance must be 4 rows of 4 numbers '
                                   f'({", ".join(COVARIANCE_ORDER)}), got {covariance!r}')
        covariance = [[number({'v': x}, 'v', 'covariance') for x in row] for row in covariance]
        return cls(machine=data['machine'], machine_key=data['machine_key'],
                   settings=settings,
                   lift_coulomb=number(lift, 'coulomb_friction', 'lift_cylinder.coulomb_friction'),
                   lift_viscous=number(lift, 'viscous_friction', 'lift_cylinder.viscous_friction'),
                   lift_offset=number(lift, 'force_offset', 'lift_cylinder.force_offset'),
                   bucket_coulomb=number(bucket, 'coulomb_friction',
                                         'bucket_cylinder.coulomb_friction'),
                   bucket_viscous=number(bucket, 'viscous_friction',
                                         'bucket_cylinder.viscous_friction'),
                   bucket_offset=number(bucket, 'force_offset', 'bucket_cylinder.force_offset'),
                   lifts=tuple(data.get('lifts') or ()),
                   covariance=tuple(tuple(row) for row in covariance))

    def check_machine(self, name: str, key: str, source: str = 'the calibration') -> None:
        """Raise :class:`CalibrationError` unless the calibration is of this machine."""
        if self.machine_key != key:
            raise CalibrationError(
                f'{source} is of machine {self.machine!r} (key {self.machine_key}), not of '
                f'{name!r} (key {key}): calibrate this machine with calibrate-weigh')


# --------------------------------------------------------------------------
# Kinematics and the regressors.


@dataclass(frozen=True)
class _Model:
    """Per sample: the sensed forces, the model without payload, the payload's regressors."""

    state: State
    v: np.ndarray        # (n, 2) cylinder rates r3', r8' (m/s)
    r: np.ndarray        # (n, 2) smoothed lengths (m)
    hydraulic: np.ndarray  # (n, 2) F_hyd (N)
    empty: np.ndarray    # (n, 2) J^-T (M0 q'' + h0) (N)
    basis: np.ndarray    # (n, 2, 4) J^-T Q for theta = (m, m u, m v, m rho^2)
    t: np.ndarray        # (n,) sample times (s)
    kin: tuple[np.ndarray, ...]   # the smoothed (r3, r3', r3'', r8, r8', r8'') it is of
    p: np.ndarray        # (n, 4) the smoothed pressures it is of (Pa)


def _savgol_coeffs(*args: Any, **kwargs: Any) -> np.ndarray:
    """
    Return ``scipy.signal.savgol_coeffs(*args, **kwargs)``.

    scipy.signal is imported at the first call: it brings scipy.stats,
    scipy.optimize and more, much of the memory of a process that imports
    them, and kinematics_node needs it only once it weighs (a weighing
    calibration set; doc/profile.md).
    """
    from scipy.signal import savgol_coeffs

    return savgol_coeffs(*args, **kwargs)


def _savgol_filter(*args: Any, **kwargs: Any) -> np.ndarray:
    """Return ``scipy.signal.savgol_filter(*args, **kwargs)`` (see :func:`_savgol_coeffs`)."""
    from scipy.signal import savgol_filter

    return savgol_filter(*args, **kwargs)


def _length_kernels(span: int, dt: float) -> tuple[np.ndarray, ...]:
    """Return the convolution kernels c0, c1, c2 of the lengths, rates and accelerations."""
    return tuple(_savgol_coeffs(span, 3, deriv=k, delta=dt, use='conv') for k in range(3))


def _pressure_kernel(span: int, dt: float) -> np.ndarray:
    """Return K = dt^2 sum sum c2 (span - 2 samples), the pressures' filter (_smooth_pressures)."""
    c2 = _savgol_coeffs(span, 3, deriv=2, delta=dt, use='conv')
    return dt ** 2 * np.cumsum(np.cumsum(c2))[:-2]


def _smooth(samples: Samples, settings: Settings) -> tuple[np.ndarray, ...]:
    """Savitzky-Golay lengths, rates and accelerations (cubic over smoothing_s)."""
    span = smoothing_span(len(samples.t), samples.dt, settings.smoothing_s)
    out = []
    for r in (samples.r3, samples.r8):
        out.append(tuple(_savgol_filter(r, span, 3, deriv=k, delta=samples.dt, mode='interp')
                         for k in range(3)))
    return out[0] + out[1]


def _smooth_pressures(samples: Samples, settings: Settings) -> np.ndarray:
    """
    Return the pressures through the filter matched to the accelerations (same span, no lag).

    The accelerations are the Savitzky-Golay second derivative of the
    lengths, a kernel c2 over ``smoothing_s`` (:func:`_smooth`); the
    pressures go through K = dt^2 sum sum c2, the kernel whose second
    difference is c2 dt^2 (Savitzky & Golay 1964's convolution, summed
    twice; c2 annuls constants and lines, so K is finite, 2 samples
    shorter, sums to 1 and keeps cubics).  Then K * (m r'') = m (c2 * r)
    for any motion: the inertia in the filtered pressures is that of the
    filtered accelerations, in and beyond the pass band.  The lengths'
    own smoothing kernel c0 does not do that: at loader_5t's 4.5 Hz lift
    resonance after a part-lever lift (held, the spool closed) c0 passes
    -0.24 of the pressures' swing and c2 -0.04 of the acceleration
    (doc/estimation.md, "Holds after a part-lever lift").  The first and last (span - 3) / 2
    samples keep c0 (the record's ends, outside any window).
    """
    n = len(samples.t)
    span = smoothing_span(len(samples.t), samples.dt, settings.smoothing_s)
    out = _savgol_filter(samples.p, span, 3, axis=0, mode='interp')
    kernel = _pressure_kernel(span, samples.dt)
    half = len(kernel) // 2
    for k in range(samples.p.shape[1]):
        out[half:n - half, k] = np.convolve(samples.p[:, k], kernel, mode='valid')
    return out


def _model(linkage: Linkage, samples: Samples, settings: Settings,
           sl: slice = slice(None), circuit: Any = None) -> _Model:
    """
    Kinematics, sensed forces and regressors of the samples ``sl``.

    The sensed force is the pressures' force less, with the description's
    ``circuit``, its hose lines' loss at the smoothed rates
    (:meth:`~wheel_loader_kinematics.hydraulics.cylinders.Chambers.line_force`):
    the pressures are the chambers' at the valve's end of the lines, the
    force at the pistons is smaller by the lines' drop, which grows as about
    v^1.75 and which the friction law, a straight line in the speed, cannot
    follow.
    """
    kin = tuple(x[sl] for x in _smooth(samples, settings))
    return _model_of(linkage, kin, _smooth_pressures(samples, settings)[sl], samples.t[sl],
                     circuit)


def _model_of(linkage: Linkage, kin: tuple[np.ndarray, ...], p: np.ndarray, t: np.ndarray,
              circuit: Any) -> _Model:
    """Return the :class:`_Model` of smoothed (r3, r3', r3'', r8, r8', r8'') and pressures."""
    m = linkage.mechanism
    r3, v3, a3, r8, v8, a8 = kin
    r3 = np.clip(r3, m.r3_min, m.r3_max)
    r8 = np.clip(r8, m.r8_min, m.r8_max)
    state = forward(m, r3, r8, v3, v8, a3, a8)
    f3, f8 = inverse_dynamics(linkage, state, 0.0)
    empty = np.stack([np.atleast_1d(f3), np.atleast_1d(f8)], -1)
    lift, bucket = linkage.cylinders()
    hyd = np.stack([p[:, 0] * lift.piston_area - p[:, 1] * lift.annulus_area,
                    p[:, 2] * bucket.piston_area - p[:, 3] * bucket.annulus_area], -1)
    if circuit is not None:
        rho, nu = circuit.oil_density, circuit.oil_viscosity
        hyd = hyd - np.stack([
            circuit.lift_cylinder.line_force(v3, lift.piston_area, lift.annulus_area, rho, nu)[0],
            circuit.bucket_cylinder.line_force(v8, bucket.piston_area, bucket.annulus_area, rho,
                                               nu)[0]], -1)
    return _Model(state, np.stack([v3, v8], -1), np.stack([r3, r8], -1), hyd, empty,
                  _basis(linkage, state), t, tuple(kin), p)


def _basis(linkage: Linkage, state: State) -> np.ndarray:
    """J^-T of the payload's generalised forces per inertial parameter (n, 2, 4)."""
    g = gravity()
    m = linkage.mechanism
    one = np.ones_like(np.asarray(state.theta2, dtype=float))
    s2 = inverse(m, state.theta2, state.theta14, one, 0.0 * one, check_stroke=False)
    s14 = inverse(m, state.theta2, state.theta14, 0.0 * one, one, check_stroke=False)

    def q(local: tuple[float, float]) -> np.ndarray:
        """Generalised force (n, 2) of a unit mass at a bucket point."""
        _, _, (ax, az) = bucket_point(linkage, state, local)
        out = []
        for partial in (s2, s14):
            _, (vx, vz), _ = bucket_point(linkage, partial, local)
            out.append(ax * vx + (az + g) * vz)
        return np.stack(np.broadcast_arrays(*out), -1)

    q0, q1, q2 = q((0.0, 0.0)), q((1.0, 0.0)), q((0.0, 1.0))
    alpha = np.asarray(state.alpha2 + state.alpha14, dtype=float)
    c = np.stack([alpha, alpha], -1)          # alpha_psi dpsi/dq_j, dpsi/dq = (1, 1)
    gen = np.stack([q0, q1 - q0 - c, q2 - q0 - c, c], -1)   # (n, 2 [j], 4)
    jac = np.stack([np.stack(np.broadcast_arrays(s2.r3_dot, s14.r3_dot), -1),
                    np.stack(np.broadcast_arrays(s2.r8_dot, s14.r8_dot), -1)], -2)
    return np.linalg.solve(np.swapaxes(jac, -1, -2), gen)


# --------------------------------------------------------------------------
# Windows.


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(int), [0]))))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _extremes(r: np.ndarray, rise: float) -> list[int]:
    """Alternating valley and peak indices of r (hysteresis ``rise``), first and last."""
    marks = [0]
    direction = 0
    best = 0
    for i in range(1, len(r)):
        if direction >= 0 and r[i] > r[best] or direction < 0 and r[i] < r[best]:
            best = i
        if direction >= 0 and r[i] < r[best] - rise:
            if direction > 0 or best != 0:
                marks.append(best)
            direction, best = -1, i
        elif direction <= 0 and r[i] > r[best] + rise:
            if direction < 0 or best != 0:
                marks.append(best)
            direction, best = 1, i
    if marks[-1] != best:
        marks.append(best)
    if marks[-1] != len(r) - 1:
        marks.append(len(r) - 1)
    return sorted(set(marks))


def oil_rates(linkage: Linkage, circuit: Any, samples: Samples, settings: Settings
              ) -> np.ndarray:
    """
    Return the cylinders' length rates (n, 2; m/s) told by the oil's compression.

    With the spool centred the chambers are closed and the chamber equation
    (:mod:`~wheel_loader_kinematics.hydraulics.cylinders`: dp/dt = beta / V
    (Q_in - A v - Q_leak), Q_in = 0) gives, piston chamber a and annulus b,
    p_b' - p_a' = beta (A_a / V_a + A_b / V_b) v + beta Q_leak (1 / V_a +
    1 / V_b), V_a = V_a0 + A_a (r - r_min), V_b = V_b0 + A_b (r_max - r)
    (the circuit's dead volumes and bulk modulus); the leakage's term is
    left out (on loader_5t 0.03 mm/s at 10 MPa).  The pressure rates are
    a quadratic Savitzky-Golay derivative over ``oil_rate_s``.  Where a
    spool is open the rate is the flow's, not the piston's: a hold also
    needs the length's rate.  A hydraulic resonance that a length sensor's
    1 mm noise hides (loader_5t's 4.5 Hz lift mode swings r3 by +-1 mm at
    +-25 mm/s) swings the closed chambers by MPa.
    """
    span = smoothing_span(len(samples.t), samples.dt, settings.oil_rate_s)
    rates = _savgol_filter(samples.p, span, 2, deriv=1, delta=samples.dt, axis=0, mode='interp')
    m = linkage.mechanism
    lift, bucket = linkage.cylinders()
    out = []
    for k, (cyl, chambers, r, lo, hi) in enumerate((
            (lift, circuit.lift_cylinder, samples.r3, m.r3_min, m.r3_max),
            (bucket, circuit.bucket_cylinder, samples.r8, m.r8_min, m.r8_max))):
        va, vb = chamber_volumes(np.clip(r, lo, hi), lo, hi, cyl.piston_area,
                                 cyl.annulus_area, chambers.dead_volume_piston,
                                 chambers.dead_volume_annulus)
        stiffness = circuit.bulk_modulus * (cyl.piston_area / va + cyl.annulus_area / vb)
        out.append((rates[:, 2 * k + 1] - rates[:, 2 * k]) / stiffness)
    return np.stack(out, -1)


def windows(linkage: Linkage, samples: Samples, settings: Settings, circuit: Any = None
            ) -> list[Window]:
    """
    Find the weighing windows of a record: lifts, lowerings and holds.

    A lift is a rise of r3 (by ``lift_rise`` or more, between a valley and a
    peak of the smoothed length); its window is where r3 passes from
    ``window[0]`` to ``window[1]``.  A lift whose peak stays below the
    window never reaches it (fatal); one that turns back inside it, or slows
    below ``min_speed``, or goes back, is skipped (``reversal``).  A hold is
    a stretch of ``hold_s`` or longer with abs(r3') below ``hold_speed``,
    r3' the slope of a linear fit over ``hold_s``; with the description's
    ``circuit``, also both cylinders' rates by the oil (:func:`oil_rates`)
    at every sample, which see the lift resonance that the length's slope
    averages out.  Any window is skipped when a chamber pressure is at the
    relief setting (relief open) or a cylinder is within ``stop_margin`` of
    a stroke end (against a stop).
    """
    r3, v3, _, r8, _, _ = _smooth(samples, settings)
    t = samples.t
    low, high = settings.window
    out: list[Window] = []
    marks = _extremes(r3, settings.lift_rise)
    for a, b in zip(marks[:-1], marks[1:], strict=True):
        sense = 1.0 if r3[b] > r3[a] else -1.0
        if abs(r3[b] - r3[a]) < settings.lift_rise:
            continue
        kind = 'lift' if sense > 0 else 'lower'
        seg = slice(a, b + 1)
        first, last = (low, high) if sense > 0 else (high, low)
        if sense * (r3[a] - first) > 0.0:
            if sense * (r3[a] - last) < 0.0:
                out.append(Window(kind, a, b + 1, float(t[a]), float(t[b]),
                                  f'the {kind} starts inside the window (r3 = {r3[a]:.3f} m)'))
            continue
        if sense * (r3[b] - first) < 0.0:
            out.append(Window(kind, a, b + 1, float(t[a]), float(t[b]),
                              f'the {kind} from t = {t[a]:.3f} s never reaches the weighing '
                              f'window (r3 {"up" if sense > 0 else "down"} to {r3[b]:.3f} m, '
                              f'the window {low:g}..{high:g} m)', fatal=kind == 'lift'))
            continue
        rr = r3[seg]
        i0 = a + int(np.argmax(sense * (rr - first) >= 0.0))
        if sense * (r3[b] - last) < 0.0:
            out.append(Window(kind, i0, b + 1, float(t[i0]), float(t[b]),
                              f'reversal: the {kind} turns back inside the window at '
                              f'r3 = {r3[b]:.3f} m'))
            continue
        i1 = a + int(np.argmax(sense * (rr - last) >= 0.0)) + 1
        w = Window(kind, i0, i1, float(t[i0]), float(t[i1 - 1]))
        speed = sense * v3[i0:i1]
        if np.min(speed) < settings.min_speed:
            k = i0 + int(np.argmin(speed))
            w = replace(w, reason=f'reversal: the {kind} stops or goes back in the window at '
                                  f"t = {t[k]:.3f} s (r3' = {v3[k]:.3g} m/s)")
        out.append(_checked(linkage, samples, settings, w, r3, r8))
    span = smoothing_span(len(samples.t), samples.dt, settings.hold_s)
    still = _savgol_filter(samples.r3, span, 1, deriv=1, delta=samples.dt, mode='interp')
    calm = np.abs(still) < settings.hold_speed
    if circuit is not None:   # the arm still: no resonance in the closed chambers
        calm &= np.all(np.abs(oil_rates(linkage, circuit, samples, settings))
                       < settings.hold_speed, axis=1)
    if linkage.relief_pressure > 0.0:   # a hold ends where a chamber reaches the relief
        calm &= np.max(samples.p, axis=1) < settings.relief_fraction * linkage.relief_pressure
    for a, b in _runs(calm):
        trim = int(round(settings.smoothing_s / samples.dt))
        a, b = a + trim, b - trim
        if (b - a) * samples.dt < settings.hold_s:
            continue
        w = Window('hold', a, b, float(t[a]), float(t[b - 1]))
        out.append(_checked(linkage, samples, settings, w, r3, r8))
    return sorted(out, key=lambda w: (w.t_start, w.kind))


def _checked(linkage: Linkage, samples: Samples, settings: Settings, w: Window,
             r3: np.ndarray, r8: np.ndarray) -> Window:
    """Return the window, its reason set if the relief is open or a cylinder on a stop."""
    if w.reason:
        return w
    m = linkage.mechanism
    sl = slice(w.start, w.stop)
    relief = linkage.relief_pressure
    if relief > 0.0:
        top = np.max(samples.p[sl], axis=0)
        k = int(np.argmax(top))
        if top[k] >= settings.relief_fraction * relief:
            return replace(w, reason=f'relief open: {_PRESSURES[k]} at {top[k] / 1e6:.2f} MPa, '
                                     f'the relief setting {relief / 1e6:.2f} MPa')
    margin = settings.stop_margin
    for name, r, lo, hi in (('lift', r3[sl], m.r3_min, m.r3_max),
                            ('bucket', r8[sl], m.r8_min, m.r8_max)):
        if np.min(r) <= lo + margin or np.max(r) >= hi - margin:
            end = 'retracted' if np.min(r) <= lo + margin else 'extended'
            return replace(w, reason=f'against a stop: the {name} cylinder is at its '
                                     f'{end} end')
    return w


# --------------------------------------------------------------------------
# Fits.


def _friction(c: Calibration, v: np.ndarray) -> np.ndarray:
    vw = c.settings.friction_velocity
    return np.stack([c.lift_coulomb * np.tanh(v[:, 0] / vw) + c.lift_viscous * v[:, 0]
                     + c.lift_offset,
                     c.bucket_coulomb * np.tanh(v[:, 1] / vw) + c.bucket_viscous * v[:, 1]
                     + c.bucket_offset], -1)


def _prior_scale(linkage: Linkage) -> float:
    """Return the sd (kg m) of the centre's first moments about m * load_point."""
    return 0.5 * max(linkage.bucket.rated_load or 0.0, 1000.0)


#: Difference steps of the smoothed r3, r3', r3'', r8, r8', r8'' (m, m/s, m/s^2).
_KIN_STEPS = (1e-5, 1e-5, 1e-3, 1e-5, 1e-5, 1e-3)


def _noise_sd(x: np.ndarray) -> np.ndarray:
    """
    Return the white-noise standard deviation of each column of x (n, k) sampled evenly.

    The pseudo-residuals of Gasser, Sroka & Jennen-Steinmetz (1986) at
    equal spacing, x_i - (x_(i-1) + x_(i+1)) / 2 with variance 3/2 s^2: s^2 =
    mean((x_(i-1) - 2 x_i + x_(i+1))^2) / 6.  A smooth signal hardly reaches
    the second difference (a lift's 0.1 m/s^2 at 100 Hz adds 0.01 mm to it,
    against 2.4 mm of a 1 mm noise; a 4.5 Hz swing keeps 0.08 of its
    amplitude).
    """
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    return np.sqrt(np.mean(d2 * d2, axis=0) / 6.0)


def _sensor_cov(linkage: Linkage, samples: Samples, settings: Settings, sl: slice,
                model: _Model, circuit: Any, weights: np.ndarray, residual: Any) -> np.ndarray:
    """
    Return the covariance (k, k) by the sensors' noise of k estimates from the samples ``sl``.

    An estimate is x = sum_t sum_j weights[t, j] e_tj + const, e (n, 2) the
    fit's residual equations, ``residual(model)`` that of a :class:`_Model`
    of the window.  The inputs are the raw samples, each sensor's noise
    white, of the standard deviation :func:`_noise_sd` tells over the
    window and its kernel's reach (quantisation included).  The law of
    propagation of uncertainty (JCGM 100:2008, the GUM, Eq. 10, independent
    inputs): cov = sum_s d_s d_s^T u_s^2, d_s = dx/d(raw sample s).  The
    pressures enter e linearly through the kernel K (:func:`_pressure_kernel`,
    both chambers' areas); the lengths through the Savitzky-Golay kernels
    c0, c1, c2 of the lengths, rates and accelerations, whose per-sample
    sensitivities de/d(r, r', r'') come from forward differences of the
    model (:data:`_KIN_STEPS`).  Each raw sample reaches a kernel's span of
    filtered ones: the filtered residuals are correlated, and the window
    holds about n / 34 independent pressure samples where it holds n
    filtered ones (sum K = 1, sum K^2 = 0.029), which is what this counts.
    """
    dt = samples.dt
    span = smoothing_span(len(samples.t), samples.dt, settings.smoothing_s)
    half = span // 2
    lo, hi = max(sl.start - half, 0), min(sl.stop + half, len(samples.t))
    sd_p = _noise_sd(samples.p[lo:hi])
    sd_r = _noise_sd(np.stack([samples.r3[lo:hi], samples.r8[lo:hi]], -1))
    k = weights.shape[-1]
    cov = np.zeros((k, k))

    def spread(h: np.ndarray, kernel: np.ndarray) -> np.ndarray:
        """Return d (n + len(kernel) - 1, k): the weights h (n, k) on the raw samples."""
        return np.stack([np.convolve(h[:, i], kernel[::-1]) for i in range(k)], -1)

    kernel = _pressure_kernel(span, dt)
    for j, cyl in enumerate(linkage.cylinders()):
        d = spread(weights[:, j, :], kernel)
        u2 = (cyl.piston_area * sd_p[2 * j]) ** 2 + (cyl.annulus_area * sd_p[2 * j + 1]) ** 2
        cov += u2 * d.T @ d
    kernels = _length_kernels(span, dt)

    def shifted(i: int, step: float) -> _Model:     # the window's model, one input moved
        moved = list(model.kin)
        moved[i] = moved[i] + step
        return _model_of(linkage, tuple(moved), model.p, model.t, circuit)

    here = residual(shifted(0, 0.0))
    for c in range(2):
        d = 0.0
        for order in range(3):
            i = 3 * c + order
            step = _KIN_STEPS[i]
            h = np.einsum('nj,njk->nk', (residual(shifted(i, step)) - here) / step, weights)
            d = d + spread(h, kernels[order])
        cov += sd_r[c] ** 2 * d.T @ d
    return cov


def _solve(a: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least squares a x = y; return x and (a^T a)^-1 (pseudo-inverse)."""
    x, *_ = np.linalg.lstsq(a, y, rcond=None)
    cov = np.linalg.pinv(a.T @ a)
    return x, cov


def _fit_window(linkage: Linkage, samples: Samples, sl: slice, circuit: Any, model: _Model,
                cal: Calibration) -> tuple[float, float, tuple[float, float]]:
    """
    Payload (kg), its standard deviation and centre (u, v) of the window ``sl``.

    The standard deviation combines (JCGM 100:2008, the GUM, Eq. 13) the
    sensors' noise through the fit (:func:`_sensor_cov`) and the
    calibration's own uncertainty (``cal.covariance`` through the friction
    and offsets, d m / d(F_c, c_v, delta_lift, delta_bucket)).
    """
    y = model.hydraulic - _friction(cal, model.v) - model.empty     # (n, 2)
    u0, v0 = payload_local(linkage)
    sd = _prior_scale(linkage)
    sigma = _nominal_sigma(linkage)
    rho2 = u0 * u0 + v0 * v0
    theta = np.zeros(3)
    for _ in range(3):
        b = model.basis
        fit_rho2 = rho2
        phi = np.stack([b[..., 0] + rho2 * b[..., 3], b[..., 1], b[..., 2]], -1)   # (n, 2, 3)
        for _ in range(2):
            rows = (phi / sigma[None, :, None]).reshape(-1, 3)
            rhs = (y / sigma[None, :]).reshape(-1)
            prior = np.array([[-u0, 1.0, 0.0], [-v0, 0.0, 1.0]]) / sd
            theta, _ = _solve(np.vstack([rows, prior]), np.concatenate([rhs, [0.0, 0.0]]))
            used = sigma
            res = y - phi @ theta
            sigma = np.sqrt(np.mean(res * res, axis=0)) + 1e-9
        if abs(theta[0]) > 1.0:
            rho2 = float(np.clip((theta[1] ** 2 + theta[2] ** 2) / theta[0] ** 2, 0.0, 4.0))
    # The last solve's weights: theta = H^-1 (sum phi_tj y_tj / sigma_j^2 + prior's), so
    # the mass weighs e_tj by (H^-1 phi_tj)_0 / sigma_j^2.
    w = phi / used[None, :, None]
    hess_inv = np.linalg.pinv(np.einsum('ncj,nck->jk', w, w) + prior.T @ prior)
    gain = np.einsum('j,ncj,c->nc', hess_inv[0], phi, 1.0 / used ** 2)[..., None]

    def residual(m: _Model) -> np.ndarray:
        b = m.basis
        f = np.stack([b[..., 0] + fit_rho2 * b[..., 3], b[..., 1], b[..., 2]], -1)
        return m.hydraulic - _friction(cal, m.v) - m.empty - f @ theta

    var = float(_sensor_cov(linkage, samples, cal.settings, sl, model, circuit, gain,
                            residual)[0, 0])
    if cal.covariance:
        # e depends on the calibration through - F_f - delta (_friction)
        g = -np.einsum('nc,nck->k', gain[..., 0], _calibration_regressors(cal, model.v))
        var += float(g @ np.asarray(cal.covariance) @ g)
    sigma_m = math.sqrt(max(var, 0.0))
    mass = float(theta[0])
    centre = ((float(theta[1] / mass), float(theta[2] / mass)) if abs(mass) > 1.0
              else (float(u0), float(v0)))
    return mass, sigma_m, centre


def _calibration_regressors(cal: Calibration, v: np.ndarray) -> np.ndarray:
    """
    Return d(F_f + delta)/d(F_c, c_v, delta_lift, delta_bucket) per sample (n, 2, 4).

    The columns of :data:`COVARIANCE_ORDER`: :func:`_friction` is linear in them.
    """
    out = np.zeros((len(v), 2, 4))
    out[:, 0, 0] = np.tanh(v[:, 0] / cal.settings.friction_velocity)
    out[:, 0, 1] = v[:, 0]
    out[:, 0, 2] = 1.0
    out[:, 1, 3] = 1.0
    return out


def _nominal_sigma(linkage: Linkage) -> np.ndarray:
    """First-pass force noise (N) of each cylinder: 0.1 MPa in each chamber."""
    lift, bucket = linkage.cylinders()
    return 1e5 * np.array([math.hypot(lift.piston_area, lift.annulus_area),
                           math.hypot(bucket.piston_area, bucket.annulus_area)])


def weigh(linkage: Linkage, samples: Samples, cal: Calibration, *, circuit: Any = None
          ) -> tuple[list[Weighing], list[Window]]:
    """
    Weigh every valid lift and hold of a record; return (estimates, windows not weighed).

    Lowerings are not weighed (the manual's "Limits" says why).  The second list holds the skipped
    windows with their reasons, and the lifts that never reach the window.  ``circuit``:
    the description's circuit, whose lines' loss comes off the sensed force (:func:`calibrate`
    takes the same).
    """
    require_bodies(linkage)
    found = windows(linkage, samples, cal.settings, circuit)
    done, skipped = [], []
    for w in found:
        if w.kind == 'lower':
            continue
        if w.reason:
            skipped.append(w)
            continue
        done.append(weigh_window(linkage, samples, cal, w, circuit=circuit))
    return done, skipped


def weigh_window(linkage: Linkage, samples: Samples, cal: Calibration, w: Window, *,
                 circuit: Any = None) -> Weighing:
    """
    Weigh one valid window of a record (found by :func:`windows`): the fit of the module.

    The record must reach ``smoothing_s`` past the window's end, so that the
    Savitzky-Golay rates in the window are those of the whole record (an
    on-board weigher calls it as a window closes).
    """
    sl = slice(w.start, w.stop)
    model = _model(linkage, samples, cal.settings, sl, circuit)
    mass, sigma, centre = _fit_window(linkage, samples, sl, circuit, model, cal)
    return Weighing(w.kind, w.t_start, w.t_end, mass, sigma, centre, w.stop - w.start)


def calibrate(linkage: Linkage, records: list[tuple[Samples, float]], key: str,
              settings: Settings | None = None, *, circuit: Any = None) -> Calibration:
    """
    Fit the friction and the force offsets from lifts of known payloads.

    ``records``: (record, known payload kg) pairs, empty bucket (0) and
    known loads.  One least-squares fit over every valid lift window: the
    lift cylinders' Coulomb and viscous friction, the force offsets of both
    cylinders and each loaded record's centre (first moments), with weak
    priors (the description's friction, zero offsets) for what the lifts do
    not tell apart: raising alone, the Coulomb friction and the lift offset
    act as their sum, so the lift offset is held at zero (a constant force
    while raising is friction, zero at rest); at one lift speed the viscous
    friction acts with them.
    Lowering windows are found but not fitted (the manual, doc/estimation.md,
    "Limits", says why).  ``circuit``: the description's circuit, whose friction is the
    prior (and the bucket cylinders' friction) and whose lines' loss comes off the sensed
    force (:func:`_model`): weigh with the same circuit.
    """
    require_bodies(linkage)
    settings = settings or Settings.default(linkage)
    fc = circuit.lift_cylinder.coulomb_friction if circuit else 0.0
    fv = circuit.lift_cylinder.viscous_friction if circuit else 0.0
    bc = circuit.bucket_cylinder.coulomb_friction if circuit else 0.0
    bv = circuit.bucket_cylinder.viscous_friction if circuit else 0.0
    u0, v0 = payload_local(linkage)
    blocks = []
    loaded = []
    for k, (samples, known) in enumerate(records):
        found = [w for w in windows(linkage, samples, settings, circuit)
                 if w.kind == 'lift' and not w.reason]
        for w in found:
            model = _model(linkage, samples, settings, slice(w.start, w.stop), circuit)
            blocks.append((k, w, model, float(known)))
        if known > 0.0 and found:
            loaded.append(k)
    if not blocks:
        raise WeighingError('calibration: no valid lift window in the calibration records '
                            f'(the window is r3 {settings.window[0]:g}..{settings.window[1]:g} m)')
    if not any(kg > 0.0 for *_, kg in blocks):
        raise WeighingError('calibration: needs a lift with a known load (--known above 0), '
                            'besides the empty ones')
    col = {k: 4 + 2 * i for i, k in enumerate(loaded)}
    nx = 4 + 2 * len(loaded)
    base = Calibration(linkage.name, key, settings, 0.0, 0.0, 0.0, 0.0, bc, bv)
    sigma = _nominal_sigma(linkage)
    rho2 = dict.fromkeys(loaded, u0 * u0 + v0 * v0)
    x = np.zeros(nx)
    for _ in range(3):
        used = dict(rho2)
        for _ in range(2):
            rows, rhs, parts = [], [], []
            for k, _w, model, known in blocks:
                n = len(model.v)
                b = model.basis
                y = model.hydraulic - model.empty - _friction(base, model.v) \
                    - known * (b[..., 0] + rho2.get(k, 0.0) * b[..., 3])
                a = np.zeros((n, 2, nx))
                a[:, 0, 0] = np.tanh(model.v[:, 0] / settings.friction_velocity)
                a[:, 0, 1] = model.v[:, 0]
                a[:, 0, 2] = 1.0
                a[:, 1, 3] = 1.0
                if k in col:
                    a[:, :, col[k]] = b[..., 1]
                    a[:, :, col[k] + 1] = b[..., 2]
                rows.append((a / sigma[None, :, None]).reshape(-1, nx))
                rhs.append((y / sigma[None, :]).reshape(-1))
                parts.append((a, y))
            prior = np.zeros((4 + 2 * len(loaded), nx))
            target = np.zeros(len(prior))
            # The lift offset: raising alone cannot tell it from the Coulomb friction, so
            # it is held at zero (1 N); a constant force while raising is taken as friction.
            scales = (max(fc, 500.0), max(fv, 2000.0), 1.0, 2000.0)
            for i, (value, s) in enumerate(zip((fc, fv, 0.0, 0.0), scales, strict=True)):
                prior[i, i] = 1.0 / s
                target[i] = value / s
            for i, k in enumerate(loaded):
                kg = records[k][1]
                for j, c0 in enumerate((u0, v0)):
                    prior[4 + 2 * i + j, col[k] + j] = 1.0 / (0.5 * kg)
                    target[4 + 2 * i + j] = c0 / 0.5
            x, _ = _solve(np.vstack(rows + [prior]), np.concatenate(rhs + [target]))
            whitened, weight = np.vstack(rows + [prior]), 1.0 / sigma ** 2
            res = np.concatenate([y - a @ x for a, y in parts])
            sigma = np.sqrt(np.mean(res * res, axis=0)) + 1e-9
        for k in loaded:
            kg = records[k][1]
            rho2[k] = float(np.clip((x[col[k]] ** 2 + x[col[k] + 1] ** 2) / kg ** 2, 0.0, 4.0))
    cal = replace(base, lift_coulomb=float(x[0]), lift_viscous=float(x[1]),
                  lift_offset=float(x[2]), bucket_offset=float(x[3]))
    # The covariance of (F_c, c_v, delta_lift, delta_bucket) by the lifts' sensor noise
    # (_sensor_cov): x = H^-1 (sum a_tj y_tj / sigma_j^2 + prior's), so each block weighs
    # its equations by H^-1 a_tj / sigma_j^2, its residual e = y - a x at the fit.
    hess_inv = np.linalg.pinv(whitened.T @ whitened)
    cov = np.zeros((4, 4))
    for (k, w, model_k, known), (a, _) in zip(blocks, parts, strict=True):
        gain = np.einsum('lk,nck,c->ncl', hess_inv[:4], a, weight)

        def residual(m: _Model, k: int = k, known: float = known) -> np.ndarray:
            b = m.basis
            e = m.hydraulic - m.empty - _friction(base, m.v) \
                - known * (b[..., 0] + used.get(k, 0.0) * b[..., 3])
            e = e - np.einsum('ncl,l->nc', _calibration_regressors(base, m.v), x[:4])
            if k in col:
                e = e - b[..., 1] * x[col[k]] - b[..., 2] * x[col[k] + 1]
            return e

        cov += _sensor_cov(linkage, records[k][0], settings, slice(w.start, w.stop), model_k,
                           circuit, gain, residual)
    cal = replace(cal, covariance=tuple(tuple(float(v) for v in row) for row in cov))
    checks = []
    for k, w, model, known in blocks:
        if w.kind != 'lift':
            continue
        sl = slice(w.start, w.stop)
        mass, sigma_m, _ = _fit_window(linkage, records[k][0], sl, circuit, model, cal)
        checks.append({'record': records[k][0].source, 't_start': round(w.t_start, 4),
                       't_end': round(w.t_end, 4), 'known_kg': known,
                       'estimated_kg': round(mass, 2), 'sigma_kg': round(sigma_m, 2)})
    return replace(cal, lifts=tuple(checks))
