"""
A sweep of loading simulations: the loading programme varied, in several materials.

Four parameters scale a programme physically, each relative to the
programme's own keyframes (so that a sweep keeps its meaning when the
keyframes are tuned).  The *breakout keyframe* is the first at which the
machine's travel reaches its largest (the machine stops in the pile: keyframe
3 of :data:`~wheel_loader_kinematics.digging.run.LOADING_PROGRAMME`); the
first keyframe is never changed, so the pile of
:func:`~wheel_loader_kinematics.digging.run.default_survey` is the same
for every point:

* ``penetration``: the machine's travel at every keyframe, from the first
  keyframe's, times the factor (how far the machine drives into the pile);
* ``crowd_time``: the duration of every interval from the first keyframe
  to the breakout keyframe times the factor, the later keyframes moved with
  the breakout (the same travel and lift, slower or faster: the approach,
  the penetration and the crowd);
* ``breakout_lift``: the cutting edge's rise from the first keyframe to
  the breakout keyframe times the factor, the keyframes between scaled
  alike (each one's rise over the first keyframe's height), the later
  keyframes unchanged (the lift height at breakout);
* ``rollback``: the floor's rollback after the breakout keyframe (each
  later keyframe's floor angle less the breakout keyframe's) times the
  factor (how far the bucket rolls back while it breaks out and lifts).

The points are a Latin hypercube (McKay, Beckman and Conover 1979,
Technometrics 21(2):239-245; ``scipy.stats.qmc.LatinHypercube``, seeded) or
a grid over the parameters' ranges.  Each point runs
:func:`~wheel_loader_kinematics.digging.run.digging_run` in each material,
then the short-loading cycle after it
(:func:`~wheel_loader_kinematics.digging.cycle.loading_cycle`: reverse,
truck, dump, return), and :func:`sweep_row` keeps the figures of
:func:`~wheel_loader_kinematics.digging.summary.dig_summary` and
:func:`~wheel_loader_kinematics.digging.summary.cycle_summary` a sweep
compares, or the reason the run failed (a keyframe out of the strokes, a
bucket that never cuts the pile or never fills, a cycle the machine cannot
drive): a failed run is a row, not an error.
:func:`~wheel_loader_kinematics.pareto.non_dominated` marks the Pareto set
of two figures.

SI units, angles in radians.  Manual: doc/digging.md, "A sweep of loading
simulations".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
import math
from typing import Any

import numpy as np
from wheel_loader_kinematics.digging.cycle import loading_cycle, ShortLoadingCycle
from wheel_loader_kinematics.digging.drive import Drive
from wheel_loader_kinematics.digging.material import DiggingError, Material
from wheel_loader_kinematics.digging.run import (
    default_survey,
    digging_run,
    DigProgramme,
    Keyframe,
    LOADING_PILE,
    PileSurvey,
)
from wheel_loader_kinematics.digging.summary import (
    CHAMBERS,
    cycle_summary,
    dig_summary,
    fill_problem,
)
from wheel_loader_kinematics.loader.hinge import Cylinder, Linkage

__all__ = ['breakout_index', 'grid_points', 'latin_hypercube', 'PARAMETERS',
           'parameter_ranges', 'scaled_programme', 'SweepCase', 'SweepParameter',
           'SWEEP_COLUMNS', 'sweep_row', 'sweep_rows']


@dataclass(frozen=True)
class SweepParameter:
    """One parameter of the sweep: its name, default range and what it scales (a factor)."""

    name: str
    low: float
    high: float
    what: str


#: The parameters of the sweep (module docstring), each a factor on the programme (1: as it is).
PARAMETERS: tuple[SweepParameter, ...] = (
    SweepParameter('penetration', 0.8, 1.2, "the machine's travel into the pile"),
    SweepParameter('crowd_time', 0.8, 1.5, 'the duration up to the breakout keyframe'),
    SweepParameter('breakout_lift', 0.8, 1.2, "the cutting edge's rise up to the breakout"),
    SweepParameter('rollback', 0.8, 1.1, "the floor's rollback after the breakout"),
)

#: The widest a range may be: every factor above 0 and at most this.
MAX_FACTOR = 3.0

#: The columns of a sweep's rows, in order (doc/digging.md, "The sweep's CSV").
SWEEP_COLUMNS = ('run', 'material', 'point', *(p.name for p in PARAMETERS), 'ok', 'reason',
                 'payload_kg', 'fill_factor', 'dig_time_s', 'cycle_time_s', 'energy_J',
                 'energy_per_tonne_J',
                 'traction_used_max', 'within_engine_power', 'within_relief',
                 *(f'{c}_max_Pa' for c in CHAMBERS), 'pareto_time', 'pareto_energy')


def parameter_ranges(overrides: Mapping[str, tuple[float, float]] | None = None
                     ) -> dict[str, tuple[float, float]]:
    """
    Return every parameter's range (low, high), the defaults with ``overrides`` applied.

    Raises ValueError (one line) for an unknown name, or a range whose ends
    are not finite, not 0 < low <= high <= :data:`MAX_FACTOR`.
    """
    ranges = {p.name: (p.low, p.high) for p in PARAMETERS}
    for name, (low, high) in (overrides or {}).items():
        if name not in ranges:
            raise ValueError(f'unknown sweep parameter {name!r}: expected one of '
                             f'{", ".join(ranges)}')
        if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low <= high <= MAX_FACTOR):
            raise ValueError(f'{name}={low:g},{high:g}: expected factors with 0 < LOW <= HIGH '
                             f'<= {MAX_FACTOR:g}')
        ranges[name] = (float(low), float(high))
    return ranges


def latin_hypercube(ranges: Mapping[str, tuple[float, float]], n: int, seed: int
                    ) -> np.ndarray:
    """Return n points (n, parameters) of a seeded Latin hypercube over the ranges."""
    from scipy.stats import qmc

    if n < 1:
        raise ValueError(f'a Latin hypercube needs at least 1 point, got {n}')
    unit = qmc.LatinHypercube(d=len(ranges), rng=np.random.default_rng(seed)).random(n)
    low = np.array([r[0] for r in ranges.values()])
    high = np.array([r[1] for r in ranges.values()])
    return low + unit * (high - low)


def grid_points(ranges: Mapping[str, tuple[float, float]], levels: int) -> np.ndarray:
    """Return the grid of ``levels`` evenly spaced values a parameter (one if low = high)."""
    if levels < 1:
        raise ValueError(f'a grid needs at least 1 level, got {levels}')
    axes = [np.linspace(low, high, levels) if high > low else np.array([low])
            for low, high in ranges.values()]
    mesh = np.meshgrid(*axes, indexing='ij')
    return np.column_stack([m.ravel() for m in mesh])


def breakout_index(programme: DigProgramme) -> int:
    """
    Return the breakout keyframe's index: the first at the programme's largest travel.

    Raises :class:`~wheel_loader_kinematics.digging.material.DiggingError`
    for a programme whose machine does not travel (no breakout to scale about).
    """
    travel = np.array([k.travel for k in programme.keyframes])
    span = float(travel.max() - travel[0])
    if not span > 0.0:
        raise DiggingError('programme: the machine does not travel, so it has no breakout '
                           'keyframe to scale the sweep about')
    return int(np.flatnonzero(travel >= travel.max() - 1e-12 * max(1.0, span))[0])


def scaled_programme(programme: DigProgramme, penetration: float = 1.0,
                     crowd_time: float = 1.0, breakout_lift: float = 1.0,
                     rollback: float = 1.0) -> DigProgramme:
    """Return the programme with the four factors applied (module docstring); 1 leaves it."""
    frames = programme.keyframes
    b = breakout_index(programme)
    first = frames[0]
    stretch = frames[b].t - first.t
    out = []
    for i, k in enumerate(frames):
        t = first.t + (k.t - first.t) * crowd_time if i <= b \
            else k.t + stretch * (crowd_time - 1.0)
        tip = first.tip_z + (k.tip_z - first.tip_z) * breakout_lift if i <= b else k.tip_z
        floor = frames[b].floor_angle + (k.floor_angle - frames[b].floor_angle) * rollback \
            if i > b else k.floor_angle
        travel = first.travel + (k.travel - first.travel) * penetration
        out.append(Keyframe(t, tip, floor, travel))
    return replace(programme, keyframes=tuple(out))


@dataclass(frozen=True)
class SweepCase:
    """
    What every run of a sweep shares: the machine, the programme, the pile's size.

    ``cylinders`` (lift, bucket) and ``relief_pressure`` (Pa) give the
    chamber pressures and their check (a description with a ``hydraulics:``
    section); ``drive`` puts the machine on the ground (its ``drive:``);
    ``cycle`` is the short-loading cycle run after each dig (the truck).
    """

    linkage: Linkage
    programme: DigProgramme
    drive: Drive | None = None
    cylinders: tuple[Cylinder, Cylinder] | None = None
    relief_pressure: float | None = None
    pile: tuple[float, float] = LOADING_PILE
    cycle: ShortLoadingCycle = ShortLoadingCycle()

    def survey(self, material: Material) -> PileSurvey:
        """Return the pile of every run in ``material`` (the programme's first keyframe's)."""
        return default_survey(self.linkage, material, self.programme, self.pile)


def _failed(reason: str) -> dict[str, Any]:
    return {'ok': False, 'reason': ' '.join(reason.split())}


def sweep_row(case: SweepCase, material: Material, values: Sequence[float]
              ) -> dict[str, Any]:
    """
    Run one point in one material; return its figures (:data:`SWEEP_COLUMNS`' from ``ok`` on).

    ``values`` are the factors in :data:`PARAMETERS`' order.  A run the
    programme or the pile refuses (a DiggingError or another ValueError), or
    in which the bucket never cuts or ends empty, is ``ok`` False with its
    ``reason``; the figures it has not are left out.
    """
    survey = case.survey(material)
    try:
        programme = scaled_programme(case.programme, *values)
        run = digging_run(case.linkage, material, programme, pile=survey, drive=case.drive)
        problem = fill_problem(run)
        if problem is not None:
            return _failed(problem)
        cycle = loading_cycle(case.linkage, run, programme, survey.toe, case.cycle, case.drive)
    except (ValueError, ArithmeticError) as exc:
        return _failed(str(exc))
    summary = dig_summary(case.linkage, run, case.cylinders, case.relief_pressure)
    cycle_summary(case.linkage, run, cycle, programme, case.cycle, summary, case.cylinders)
    energy = sum(ledger['cylinders'] + ledger.get('traction', 0.0)
                 for ledger in (summary['energy_J'], summary['cycle_energy_J']))
    row: dict[str, Any] = {
        'ok': True, 'reason': '', 'payload_kg': summary['payload_kg'],
        'fill_factor': summary['fill_factor'], 'dig_time_s': summary['dig_time_s'],
        'cycle_time_s': summary['cycle_time_s'], 'energy_J': energy,
        'energy_per_tonne_J': energy / (summary['payload_kg'] / 1000.0)}
    for key in ('traction_used_max', 'within_engine_power', 'within_relief'):
        if key in summary:
            row[key] = summary[key]
    for chamber, value in summary.get('max_pressures_Pa', {}).items():
        row[f'{chamber}_max_Pa'] = value
    return row


def sweep_rows(case: SweepCase, jobs: Sequence[tuple[Material, Sequence[float]]]
               ) -> list[dict[str, Any]]:
    """Return :func:`sweep_row` of each (material, values), in order: one part of a sweep."""
    return [sweep_row(case, material, values) for material, values in jobs]
