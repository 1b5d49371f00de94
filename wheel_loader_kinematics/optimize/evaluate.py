"""
Evaluation of a population of designs: figures, objectives and constraint margins.

:func:`evaluate` takes a population (one design vector per row) and returns
one :class:`Evaluation` with arrays over the designs: the SPEC's figures
(from :func:`~wheel_loader_kinematics.loader.metrics.design_metrics`, the
figures ``report --json`` prints), the margins of its ``constraints`` and of
the hand checks (:mod:`~wheel_loader_kinematics.optimize.checks`), and the
objectives.  A margin >= 0 is met.  A design that cannot be built (see
:func:`~wheel_loader_kinematics.optimize.design.linkage_of_vector`) has the
margin -1 in ``assembly`` and NaN elsewhere; a figure the design cannot
reach (``None`` in the report) is NaN and fails its constraint.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np
from wheel_loader_kinematics.compound import KinematicsError
from wheel_loader_kinematics.mechanism import MechanismError
from wheel_loader_kinematics.optimize.checks import CHECK_NAMES, default_stops, hand_checks
from wheel_loader_kinematics.optimize.design import linkage_of_vector
from wheel_loader_kinematics.optimize.spec import lookup, Spec

__all__ = ['Evaluation', 'constraint_names', 'evaluate', 'spec_stops', 'violations']


@dataclass(frozen=True)
class Evaluation:
    """Arrays over a population: ``figures`` (n, paths), ``margins`` (n, constraints)."""

    x: np.ndarray
    figures: np.ndarray
    margins: np.ndarray

    @property
    def feasible(self) -> np.ndarray:
        """Return, per design, whether every margin is met."""
        return np.all(np.nan_to_num(self.margins, nan=-1.0) >= 0.0, axis=1)


def figure_list(spec: Spec) -> list[str]:
    """Figures a SPEC reads: its objectives, then its constraints (each once)."""
    out: list[str] = []
    for path in [o.path for o in spec.objectives] + [b.path for b in spec.constraints]:
        if path not in out:
            out.append(path)
    return out


def constraint_names(spec: Spec) -> list[str]:
    """Names of the margins, in column order: assembly, the SPEC's, the hand checks."""
    return ['assembly', *(b.path for b in spec.constraints), *CHECK_NAMES]


def spec_stops(spec: Spec) -> dict[str, tuple[float, float]]:
    """Return the SPEC's limit stops, or the start design's at ``cushion`` inside its strokes."""
    return spec.stops if spec.stops is not None else default_stops(spec.linkage, spec.cushion)


def _bound_margin(value: float, low: float | None, high: float | None) -> float:
    if not math.isfinite(value):
        return math.nan
    margins = [value - low] if low is not None else []
    if high is not None:
        margins.append(high - value)
    return min(margins)


def evaluate_one(spec: Spec, x: Any, stops: dict[str, tuple[float, float]] | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Return (figures, margins) of one design vector: the batch of one of :func:`evaluate`."""
    from wheel_loader_kinematics.loader.metrics import design_metrics

    paths = figure_list(spec)
    names = constraint_names(spec)
    figures = np.full(len(paths), math.nan)
    margins = np.full(len(names), math.nan)
    try:
        linkage = linkage_of_vector(spec, x)
        metrics = design_metrics(linkage)
    except (MechanismError, KinematicsError, ValueError):
        margins[0] = -1.0
        return figures, margins
    for k, path in enumerate(paths):
        value = lookup(metrics, path)
        figures[k] = math.nan if value is None else float(value)
    margins[0] = 0.0
    column = dict(zip(paths, figures, strict=True))
    for k, bound in enumerate(spec.constraints, start=1):
        margins[k] = _bound_margin(column[bound.path], bound.low, bound.high)
    checks = hand_checks(linkage, spec.clearance, spec.dead_length,
                         stops or spec_stops(spec), spec.tyre_radius)
    margins[1 + len(spec.constraints):] = [checks[name] for name in CHECK_NAMES]
    return figures, margins


def evaluate(spec: Spec, population: Any) -> Evaluation:
    """Evaluate a population (rows of design vectors) as one batch."""
    x = np.atleast_2d(np.asarray(population, dtype=float))
    stops = spec_stops(spec)
    rows = [evaluate_one(spec, row, stops) for row in x]
    figures = np.array([r[0] for r in rows]).reshape(len(x), len(figure_list(spec)))
    margins = np.array([r[1] for r in rows]).reshape(len(x), len(constraint_names(spec)))
    return Evaluation(x, figures, margins)


def violations(spec: Spec, evaluation: Evaluation) -> np.ndarray:
    """
    Scaled constraint violations (n, constraints), > 0 violated, for the search.

    Each margin is divided by its scale (the bound's magnitude for a SPEC
    constraint, 1 m or 1 rad for a hand check) so that no unit dominates; an
    unknown margin (NaN: a design that does not assemble, a figure it
    cannot reach) counts as a violation of 1e3.
    """
    scales = [1.0] + [max(abs(b.low if b.low is not None else b.high), 1e-6)
                      for b in spec.constraints] + [1.0] * len(CHECK_NAMES)
    g = -evaluation.margins / np.array(scales)
    g = np.where(np.isinf(g) & (g < 0), -1.0, g)
    return np.nan_to_num(g, nan=1e3, posinf=1e3)
