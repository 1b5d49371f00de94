"""
Material estimation from a digging run: unit weight, friction angle, cohesion.

Inputs are what a machine senses while it digs: the cylinder lengths ``r3``,
``r8``, the four chamber pressures and the machine's travel ``machine_x``
(odometry) (:data:`~wheel_loader_kinematics.estimation.digs.DIG_COLUMNS`),
and the pile as surveyed before the dig
(:class:`~wheel_loader_kinematics.digging.run.PileSurvey`: toe, height,
top, face slope).  The machine is its description.

Inferred forces.  The lengths are smoothed and differentiated by a
Savitzky-Golay filter (Savitzky & Golay 1964); the cylinders' mechanical
forces that hold the bucket's load are

    y_k = F_hyd,k - F_f(r'_k) - F_w(q_k),    F_hyd = p_a A_a - p_b A_b,

F_f the description's friction
(:meth:`~wheel_loader_kinematics.hydraulics.cylinders.Chambers.friction`)
and F_w the forces that hold the front end's own weight
(:func:`~wheel_loader_kinematics.loader.statics.member_weight_forces`);
quasi-static, the inertia left out.

Predicted forces.  The dig is replayed on the sensed path: the bucket's
section at each pose (:func:`~wheel_loader_kinematics.digging.bucket.bucket_section`
with ``machine_x`` and its rate), the pile carried from step to step and the
contents filled by :func:`~wheel_loader_kinematics.digging.resistance.dig_step`
(their areas depend on the geometry and the repose angle only, which is the
surveyed face's slope).  For parameters theta = (gamma, phi, c) the wrench
on the bucket is :func:`~wheel_loader_kinematics.digging.resistance.digging_wrench`:
the Fundamental Earthmoving Equation (Reece 1964; McKyes 1985, Ch. 4, in
the wedge form of :mod:`~wheel_loader_kinematics.digging.earthmoving`:
F = w (gamma d^2 N_gamma + c d N_c + c_a d N_ca + q d N_q), the rupture
angle minimising F), the lip and the floor, plus the contents'
weight gamma A w at their centre (the loose unit weight; the contents are
loose material); and its cylinder forces h_k(theta) by virtual work
(:func:`~wheel_loader_kinematics.digging.run.wrench_cylinder_forces`).
The soil-metal friction and the adhesion are not estimated: delta = 0.68 phi
and c_a = 0.3 c, the ratios of the built-in presets (Potyondy 1961 measured
delta/phi of 0.5-0.8 for steel).  Online estimation of the FEE's parameters
from the forces of a loading cycle is that of Abdolmohammadi, Mojahed,
Ravani and Nazari (2025, "Data-efficient excavation force estimation for
wheel loaders", arXiv:2506.22579: the FEE's soil parameters fitted to the
previous cycle's forces by a multi-stage optimisation); here offline, on
one record, all three parameters at once, by bounded nonlinear least squares
(``scipy.optimize.least_squares``, trust-region reflective):

    min_theta  sum_k ((y_k - h_k(theta)) / sigma)^2,

sigma per cylinder from the pressure noise.  The covariance of the estimate
is s^2 (J^T J)^-1 at the solution, s^2 the residuals' sum of squares over
(2n - 3), J the Jacobian of the whitened residuals; the correlations tell
what trades (unit weight and cohesion when the depth barely varies: the
gamma term grows as d^2, the c term as d).

SI units, angles in radians.  Manual: doc/estimation.md, "Material estimation".
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import savgol_filter
from wheel_loader_kinematics.digging.bucket import bucket_section, Contents
from wheel_loader_kinematics.digging.material import DiggingError, GRAVITY, Material
from wheel_loader_kinematics.digging.resistance import dig_step, digging_wrench
from wheel_loader_kinematics.digging.run import PileSurvey, wrench_cylinder_forces
from wheel_loader_kinematics.estimation.columns import checked_columns, smoothing_span
from wheel_loader_kinematics.estimation.digs import DIG_COLUMNS
from wheel_loader_kinematics.estimation.lifts import SensorNoise
from wheel_loader_kinematics.hydraulics.circuit import Circuit
from wheel_loader_kinematics.kinematics.compound import forward
from wheel_loader_kinematics.loader.hinge import Linkage
from wheel_loader_kinematics.loader.statics import member_weight_forces

__all__ = [
    'ADHESION_RATIO',
    'BOUNDS',
    'DELTA_RATIO',
    'DigRecord',
    'estimate_material',
    'MaterialEstimate',
    'MaterialEstimationError',
    'PARAMETERS',
    'predicted_resistance',
    'relative_rmse',
]

#: The estimated parameters, in order: unit weight (N/m^3), friction angle (rad), cohesion (Pa).
PARAMETERS = ('unit_weight', 'friction_angle', 'cohesion')
#: Bounds of the fit: unit weight 5-30 kN/m^3, phi from the pile's slope to 60 deg, c 0-100 kPa
#: (phi's lower bound None: the surveyed slope, a heap stands no steeper than phi).
BOUNDS = ((5.0e3, 30.0e3), (None, math.radians(60.0)), (0.0, 100.0e3))
#: delta / phi and c_a / c assumed (the presets' ratios: 24/35, 27/40, 19/28; 3/10).
DELTA_RATIO = 0.68
ADHESION_RATIO = 0.3
#: The fit's scales of the parameters (N/m^3, rad, Pa).
_SCALE = np.array([1.0e3, 0.05, 1.0e3])
#: Density (kg/m^3) of the replay's geometry material: only areas are used from it.
_REPLAY_DENSITY = 1000.0
#: A correlation above this in magnitude: the two parameters trade.
TRADE = 0.95
_NOISE = SensorNoise()


class MaterialEstimationError(ValueError):
    """Data the material estimation cannot use; the message is one line naming the reason."""


@dataclass(frozen=True)
class DigRecord:
    """A sensed dig: t (s), r3, r8 (m), p (n, 4) (Pa, as the columns' order), machine_x (m)."""

    t: np.ndarray
    r3: np.ndarray
    r8: np.ndarray
    p: np.ndarray
    machine_x: np.ndarray
    source: str = '<record>'

    @classmethod
    def from_columns(cls, columns: dict[str, np.ndarray], source: str = '<record>'
                     ) -> DigRecord:
        """
        Check the columns of :data:`DIG_COLUMNS`; return the record.

        Raises :class:`MaterialEstimationError` for a missing column, columns
        of different lengths, a sample that is not finite, fewer than 20
        samples, or time that does not increase at a uniform step (within
        1 %).
        """
        data = checked_columns(columns, DIG_COLUMNS, source, MaterialEstimationError,
                               least=20, what='a dig', purpose='to estimate from')
        steps = np.diff(data['t'])
        dt = float(np.median(steps))
        if np.any(steps <= 0.0) or np.max(np.abs(steps - dt)) > 0.01 * dt:
            k = int(np.argmax(np.abs(steps - dt))) + 1
            raise MaterialEstimationError(f'{source}: t is not on a uniform increasing grid at '
                                          f'sample {k} (t = {data["t"][k]!r}, median step '
                                          f'{dt:.3g} s)')
        p = np.stack([data[c] for c in DIG_COLUMNS[3:7]], -1)
        return cls(t=data['t'], r3=data['r3'], r8=data['r8'], p=p,
                   machine_x=data['machine_x'], source=source)

    @property
    def dt(self) -> float:
        """Return the sample step (s)."""
        return float(self.t[1] - self.t[0])


@dataclass(frozen=True)
class _Replay:
    """The dig replayed on the sensed path: per sample its section, pile, contents, state."""

    sections: list
    piles: list
    contents: list
    states: list
    cutting: np.ndarray
    depth: np.ndarray
    measured: np.ndarray      # (n, 2) inferred mechanical cylinder forces of the bucket's load
    used: np.ndarray          # (n,) samples in the fit (not against a stroke end)


@dataclass(frozen=True)
class MaterialEstimate:
    """
    The estimate: parameters (SI), their standard deviations, the fit, what does not identify.

    ``values`` and ``sigmas`` map :data:`PARAMETERS` to floats;
    ``correlation`` (3, 3); ``rmse`` the fit's RMS residual per cylinder (N,
    lift, bucket) and ``relative_rmse`` over the RMS of the inferred forces;
    ``noise_scale`` s; ``at_bound`` the parameters ending on a bound;
    ``notes`` what is not identifiable; ``samples``, ``cutting`` counts;
    ``resistance`` (n, 3) the predicted resistance (fx, fz, moment about O5,
    without the contents' weight) at the estimate; ``fitted``, ``measured``
    (n, 2) the cylinder forces predicted and inferred.
    """

    values: dict[str, float]
    sigmas: dict[str, float]
    correlation: np.ndarray
    rmse: tuple[float, float]
    relative_rmse: float
    noise_scale: float
    at_bound: tuple[str, ...]
    notes: tuple[str, ...]
    samples: int
    cutting: int
    resistance: np.ndarray
    fitted: np.ndarray
    measured: np.ndarray

    def as_dict(self) -> dict[str, Any]:
        """Return the JSON record of the estimate."""
        return {'parameters': {k: {'value': self.values[k], 'sigma': self.sigmas[k]}
                               for k in PARAMETERS},
                'correlation': [[float(v) for v in row] for row in self.correlation],
                'rmse_n': list(self.rmse), 'relative_rmse': self.relative_rmse,
                'noise_scale': self.noise_scale, 'at_bound': list(self.at_bound),
                'not_identifiable': list(self.notes), 'samples': self.samples,
                'cutting_samples': self.cutting}


def material_of(values: np.ndarray | tuple[float, float, float], repose: float,
                name: str = 'estimate') -> Material:
    """
    Return the material of parameters (gamma, phi, c): delta and c_a by the assumed ratios.

    The loose and bank densities are gamma / g (the dug material as loose),
    the repose angle the pile's slope.
    """
    gamma, phi, c = (float(v) for v in values)
    rho = gamma / GRAVITY
    return Material(name=name, kind='cohesive' if c > 0.0 else 'granular', unit_weight=gamma,
                    friction_angle=phi, metal_friction_angle=DELTA_RATIO * phi, cohesion=c,
                    adhesion=ADHESION_RATIO * c, repose_angle=min(repose, phi),
                    loose_density=rho, bank_density=rho)


def _replay(linkage: Linkage, circuit: Circuit | None, record: DigRecord, survey: PileSurvey,
            smoothing_s: float, stop_margin: float) -> _Replay:
    m = linkage.mechanism
    n, dt = len(record.t), record.dt
    span = smoothing_span(n, dt, smoothing_s)
    r3, v3 = (savgol_filter(record.r3, span, 3, deriv=k, delta=dt, mode='interp') for k in (0, 1))
    r8, v8 = (savgol_filter(record.r8, span, 3, deriv=k, delta=dt, mode='interp') for k in (0, 1))
    speed = savgol_filter(record.machine_x, span, 3, deriv=1, delta=dt, mode='interp')
    outside = (r3 < m.r3_min - 0.02) | (r3 > m.r3_max + 0.02) | (r8 < m.r8_min - 0.02) \
        | (r8 > m.r8_max + 0.02)
    if np.any(outside):
        k = int(np.flatnonzero(outside)[0])
        raise MaterialEstimationError(
            f'{record.source}: sample {k}: r3 = {record.r3[k]:.4g} m, r8 = {record.r8[k]:.4g} m '
            f'outside the strokes of {linkage.name} ([{m.r3_min:g}, {m.r3_max:g}], '
            f'[{m.r8_min:g}, {m.r8_max:g}] m): another machine?')
    r3c, r8c = np.clip(r3, m.r3_min, m.r3_max), np.clip(r8, m.r8_min, m.r8_max)
    used = (r3 > m.r3_min + stop_margin) & (r3 < m.r3_max - stop_margin) \
        & (r8 > m.r8_min + stop_margin) & (r8 < m.r8_max - stop_margin)
    states = [forward(m, float(a), float(b), float(c), float(d))
              for a, b, c, d in zip(r3c, r8c, v3, v8, strict=True)]
    sections = [bucket_section(linkage, s, float(x), float(v))
                for s, x, v in zip(states, record.machine_x, speed, strict=True)]
    geometry = Material(name='survey', kind='granular', unit_weight=_REPLAY_DENSITY * GRAVITY,
                        friction_angle=survey.slope, metal_friction_angle=0.0, cohesion=0.0,
                        adhesion=0.0, repose_angle=survey.slope,
                        loose_density=_REPLAY_DENSITY, bank_density=_REPLAY_DENSITY)
    try:
        pile = survey.pile(geometry, linkage.bucket.width, sections[0].o5[0])
    except DiggingError as exc:
        raise MaterialEstimationError(f'pile: {" ".join(str(exc).split())}') from None
    piles, contents = [], []
    cutting, depth = np.zeros(n, dtype=bool), np.zeros(n)
    area = 0.0
    for k in range(n):
        piles.append(pile)
        held = None
        if k > 0:
            step = dig_step(pile, area, sections[k - 1], sections[k], geometry)
            pile, area, held = step.pile, step.contents.area, step.contents
        contents.append(held)
        cut = digging_wrench(sections[k], piles[k], geometry).cut
        cutting[k], depth[k] = cut.cutting, cut.depth
    lift, bucket = linkage.cylinders()
    p = record.p
    hyd = np.stack([p[:, 0] * lift.piston_area - p[:, 1] * lift.annulus_area,
                    p[:, 2] * bucket.piston_area - p[:, 3] * bucket.annulus_area], -1)
    if circuit is not None:
        hyd = hyd - np.stack([circuit.lift_cylinder.friction(v3),
                              circuit.bucket_cylinder.friction(v8)], -1)
    weights = np.array([[float(v) for v in member_weight_forces(linkage, s)] for s in states])
    return _Replay(sections, piles, contents, states, cutting, depth, hyd - weights, used)


def _forces(linkage: Linkage, replay: _Replay, material: Material,
            resistance: bool = False) -> np.ndarray:
    """Return the predicted cylinder forces (n, 2), or the resistance (n, 3) without weight."""
    n = len(replay.sections)
    out = np.zeros((n, 3 if resistance else 2))
    for k in range(n):
        held: Contents | None = replay.contents[k]
        if held is not None and held.mass > 0.0:
            held = replace(held, mass=material.loose_density * held.volume)
        if not (replay.cutting[k] or (held is not None and held.mass > 0.0)):
            continue
        w = digging_wrench(replay.sections[k], replay.piles[k], material,
                           None if resistance else held)
        if resistance:
            out[k] = (*w.force, w.moment)
        else:
            out[k] = wrench_cylinder_forces(linkage, replay.sections[k], replay.states[k], w)
    return out


def _sigma(linkage: Linkage, noise: SensorNoise) -> np.ndarray:
    """Return the force noise (N) of each cylinder from the pressure noise of its chambers."""
    p = math.sqrt(noise.pressure_sd ** 2 + noise.pressure_step ** 2 / 12.0)
    return np.array([p * math.hypot(c.piston_area, c.annulus_area) for c in linkage.cylinders()])


def estimate_material(linkage: Linkage, record: DigRecord, survey: PileSurvey,
                      circuit: Circuit | None = None, *, noise: SensorNoise = _NOISE,
                      smoothing_s: float = 1.5, stop_margin: float = 0.003,
                      start: tuple[float, float, float] | None = None) -> MaterialEstimate:
    """
    Estimate (gamma, phi, c) from a sensed dig (module docstring).

    ``circuit`` gives the cylinders' friction (None: no friction is taken
    out); ``noise`` the pressure noise that weighs the residuals; ``start``
    the first guess (default 15 kN/m^3, the slope + 3 deg, 5 kPa).  Raises
    :class:`MaterialEstimationError` for a record in which the edge never
    cuts the pile, or lengths outside the machine's strokes.
    """
    replay = _replay(linkage, circuit, record, survey, smoothing_s, stop_margin)
    if not np.any(replay.cutting & replay.used):
        raise MaterialEstimationError(
            f'{record.source}: no cut: the cutting edge never goes into the pile while leading '
            'the motion (is the pile surveyed where the machine dug?)')
    low_phi = survey.slope
    lows = np.array([BOUNDS[0][0], low_phi, BOUNDS[2][0]])
    highs = np.array([BOUNDS[0][1], BOUNDS[1][1], BOUNDS[2][1]])
    if not low_phi < highs[1]:
        raise MaterialEstimationError(f'pile slope {low_phi!r} rad: expected below 60 deg')
    x0 = np.array(start if start is not None else (15.0e3, low_phi + math.radians(3.0), 5.0e3))
    x0 = np.clip(x0, lows + 1e-9 * _SCALE, highs - 1e-9 * _SCALE)
    sigma = _sigma(linkage, noise)
    used = replay.used
    y = replay.measured[used]

    def residual(z: np.ndarray) -> np.ndarray:
        h = _forces(linkage, replay, material_of(z * _SCALE, survey.slope))[used]
        return ((y - h) / sigma).ravel()

    fit = least_squares(residual, x0 / _SCALE, bounds=(lows / _SCALE, highs / _SCALE),
                        method='trf', diff_step=1e-4, x_scale=1.0)
    z = fit.x
    values = z * _SCALE
    dof = max(y.size - 3, 1)
    s2 = float(fit.fun @ fit.fun) / dof
    jac = fit.jac / _SCALE
    try:
        cov = s2 * np.linalg.pinv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((3, 3), math.inf)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid='ignore', divide='ignore'):
        corr = cov / np.outer(sd, sd)
    material = material_of(values, survey.slope)
    fitted = _forces(linkage, replay, material)
    res = (replay.measured - fitted)[used]
    rmse = tuple(float(v) for v in np.sqrt(np.mean(res * res, axis=0)))
    rel = float(np.sqrt(np.mean(res * res)) / np.sqrt(np.mean(y * y)))
    edges = [PARAMETERS[i] for i in range(3)
             if abs(values[i] - lows[i]) <= 1e-6 * _SCALE[i]
             or abs(values[i] - highs[i]) <= 1e-6 * _SCALE[i]]
    notes = _notes(corr, replay)
    return MaterialEstimate(
        values=dict(zip(PARAMETERS, (float(v) for v in values), strict=True)),
        sigmas=dict(zip(PARAMETERS, (float(v) for v in sd), strict=True)),
        correlation=corr, rmse=rmse, relative_rmse=rel, noise_scale=math.sqrt(s2),
        at_bound=tuple(edges), notes=notes, samples=int(np.sum(used)),
        cutting=int(np.sum(replay.cutting & used)),
        resistance=_forces(linkage, replay, material, resistance=True), fitted=fitted,
        measured=replay.measured)


def _notes(corr: np.ndarray, replay: _Replay) -> tuple[str, ...]:
    """Name what the record does not identify."""
    notes = ['metal_friction_angle and adhesion: not estimated (delta = 0.68 phi, c_a = 0.3 c '
             'assumed; delta trades with phi, c_a with c)',
             'repose_angle: not estimated (the surveyed face slope)']
    names = PARAMETERS
    for i in range(3):
        for j in range(i + 1, 3):
            if np.isfinite(corr[i, j]) and abs(corr[i, j]) > TRADE:
                notes.append(f'{names[i]} and {names[j]} trade (correlation '
                             f'{corr[i, j]:+.3f}): the record does not tell them apart')
    d = replay.depth[replay.cutting]
    if d.size and float(np.max(d) - np.min(d)) < 0.5 * float(np.max(d)):
        notes.append(f'the cut depth varies little ({np.min(d):.2f}-{np.max(d):.2f} m): the '
                     'gamma d^2 and c d terms of the FEE are hard to tell apart')
    return tuple(notes)


def predicted_resistance(linkage: Linkage, record: DigRecord, survey: PileSurvey,
                         values: tuple[float, float, float], *, smoothing_s: float = 1.5
                         ) -> np.ndarray:
    """Return the resistance (n, 3) a parameter set predicts on a record's replayed path."""
    replay = _replay(linkage, None, record, survey, smoothing_s, 0.0)
    return _forces(linkage, replay, material_of(values, survey.slope), resistance=True)


def relative_rmse(predicted: np.ndarray, truth: np.ndarray) -> float:
    """
    Return the relative RMSE sqrt(mean norm(F_p - F_t)^2) / sqrt(mean norm(F_t)^2).

    The force (fx, fz) columns of (n, 3) arrays, over the samples where
    either is nonzero.
    """
    p, t = np.asarray(predicted)[:, :2], np.asarray(truth)[:, :2]
    on = np.any(p != 0.0, axis=1) | np.any(t != 0.0, axis=1)
    if not np.any(on):
        return math.nan
    e = p[on] - t[on]
    return float(math.sqrt(np.mean(np.sum(e * e, axis=1)) / np.mean(np.sum(t[on] ** 2, axis=1))))
