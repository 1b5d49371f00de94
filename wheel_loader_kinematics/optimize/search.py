"""
The search: pymoo's NSGA-II over the design vector, one population per batch.

NSGA-II (Deb et al. 2002, pymoo 0.6) handles one to three objectives and the
constraints as violations (constrained domination: a feasible design beats
an infeasible one; of two infeasible ones the smaller total violation
wins).  The first population is the start design and random designs in the
bounds (numpy's generator from the seed); pymoo's own random choices come
from the same seed, and every population is evaluated as one batch, in
order, by an :class:`Evaluator` (this process, local Dask workers, or a
Dask cluster), so a seed gives the same designs whatever evaluates them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import time

import numpy as np
from wheel_loader_kinematics.optimize.design import start_vector, variables
from wheel_loader_kinematics.optimize.evaluate import (
    constraint_names,
    evaluate,
    Evaluation,
    figure_list,
    violations,
)
from wheel_loader_kinematics.optimize.spec import Spec

__all__ = ['Archive', 'DaskEvaluator', 'LocalEvaluator', 'choice_order', 'chosen_index',
           'pareto_indices', 'run_search']


class LocalEvaluator:
    """Evaluate populations in this process."""

    workers = 1

    def __init__(self, spec: Spec) -> None:
        """Keep the SPEC."""
        self.spec = spec

    def __call__(self, x: np.ndarray) -> Evaluation:
        """Evaluate one population."""
        return evaluate(self.spec, x)

    def close(self) -> None:
        """Nothing to release."""


def _evaluate_part(spec: Spec, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    result = evaluate(spec, x)
    return result.figures, result.margins


class DaskEvaluator:
    """
    Evaluate each population on a Dask distributed cluster, split over its workers.

    ``jobs`` starts a LocalCluster of that many single-threaded worker
    processes bound to 127.0.0.1; ``scheduler`` connects to a running
    scheduler instead (:class:`~wheel_loader_kinematics.cluster.DaskCluster`).
    The parts come back in order, so the result is the same as one process's.
    """

    def __init__(self, spec: Spec, *, jobs: int | None = None,
                 scheduler: str | None = None) -> None:
        """Start or join the cluster and send the SPEC to every worker."""
        from wheel_loader_kinematics.cluster import DaskCluster

        self.dask = DaskCluster(jobs=jobs, scheduler=scheduler)
        self.workers = self.dask.workers
        self.spec = self.dask.scatter(spec)
        self.shape = (len(figure_list(spec)), len(constraint_names(spec)))

    def __call__(self, x: np.ndarray) -> Evaluation:
        """Evaluate one population, one part per worker."""
        parts = [p for p in np.array_split(x, self.workers) if len(p)]
        results = self.dask.map_ordered(_evaluate_part, [self.spec] * len(parts), parts)
        figures = np.concatenate([r[0] for r in results]).reshape(len(x), self.shape[0])
        margins = np.concatenate([r[1] for r in results]).reshape(len(x), self.shape[1])
        return Evaluation(x, figures, margins)

    def close(self) -> None:
        """Close the client and a cluster this evaluator started."""
        self.dask.close()


@dataclass
class Archive:
    """Every design evaluated, in order: vectors, figures, margins, generation."""

    x: list[np.ndarray] = field(default_factory=list)
    figures: list[np.ndarray] = field(default_factory=list)
    margins: list[np.ndarray] = field(default_factory=list)
    generation: list[int] = field(default_factory=list)
    generations: int = 0
    stopped_by_budget: bool = False
    seconds: float = 0.0

    def add(self, result: Evaluation, generation: int) -> None:
        """Append one evaluated population."""
        self.x += list(result.x)
        self.figures += list(result.figures)
        self.margins += list(result.margins)
        self.generation += [generation] * len(result.x)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (x, figures, margins) as 2-D arrays."""
        return np.array(self.x), np.array(self.figures), np.array(self.margins)


def objective_values(spec: Spec, figures: np.ndarray) -> np.ndarray:
    """Objectives to minimise (n, k): the figure times +1 (minimise) or -1 (maximise)."""
    paths = figure_list(spec)
    columns = [paths.index(o.path) for o in spec.objectives]
    return figures[:, columns] * np.array([o.sense for o in spec.objectives], dtype=float)


def pareto_indices(f: np.ndarray) -> np.ndarray:
    """Return the indices of the non-dominated rows of ``f`` (all minimised), duplicates once."""
    from wheel_loader_kinematics.pareto import non_dominated

    keep: list[int] = []
    for i in np.flatnonzero(non_dominated(f)):
        if not any(np.array_equal(f[i], f[j]) for j in keep):
            keep.append(int(i))
    return np.array(keep, dtype=int)


def choice_order(f: np.ndarray) -> np.ndarray:
    """
    Return the rows of a Pareto front (minimised objectives), the compromise first.

    Each objective is scaled to [0, 1] over the front; the rows in order of
    their distance from the ideal point (every objective at its best), ties
    in row order.
    """
    low, high = f.min(axis=0), f.max(axis=0)
    span = np.where(high > low, high - low, 1.0)
    return np.argsort(np.linalg.norm((f - low) / span, axis=1), kind='stable')


def chosen_index(f: np.ndarray) -> int:
    """Return the compromise design of a Pareto front: the nearest to the ideal point."""
    return int(choice_order(f)[0])


def _status(spec: Spec, archive: Archive) -> str:
    x, figures, margins = archive.arrays()
    ok = np.all(np.nan_to_num(margins, nan=-1.0) >= 0.0, axis=1)
    if not ok.any():
        worst = np.nan_to_num(-margins, nan=1e3).clip(min=0.0).sum(axis=1)
        return f'no feasible design yet (smallest total violation {worst.min():.3g})'
    f = objective_values(spec, figures[ok])
    front = f[pareto_indices(f)]
    best = front[chosen_index(front)] * np.array([o.sense for o in spec.objectives])
    shown = ', '.join(f'{o.path.split(".")[-1]} {v:.4g}'
                      for o, v in zip(spec.objectives, best, strict=True))
    return f'{int(ok.sum())} feasible; best {shown}'


def run_search(spec: Spec, evaluator: Callable[[np.ndarray], Evaluation], *, seed: int = 0,
               budget_s: float | None = None, progress: bool = True) -> Archive:
    """Run NSGA-II for ``spec.generations`` (or until ``budget_s``); return the archive."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.problem import Problem
    from pymoo.problems.static import StaticProblem
    from tqdm import tqdm

    variables_ = variables(spec)
    low = np.array([v.low for v in variables_])
    high = np.array([v.high for v in variables_])
    n_constr = len(constraint_names(spec))
    problem = Problem(n_var=len(variables_), n_obj=len(spec.objectives),
                      n_ieq_constr=n_constr, xl=low, xu=high)
    rng = np.random.default_rng(seed)
    first = low + (high - low) * rng.random((spec.population, len(variables_)))
    first[0] = start_vector(spec)
    algorithm = NSGA2(pop_size=spec.population, sampling=first, eliminate_duplicates=True)
    algorithm.setup(problem, termination=('n_gen', spec.generations), seed=seed,
                    verbose=False)
    archive = Archive()
    started = time.perf_counter()
    bar = tqdm(total=spec.generations, unit='gen', disable=not progress, leave=True,
               dynamic_ncols=True, desc='optimize')
    try:
        while algorithm.has_next():
            if budget_s is not None and archive.generations \
                    and time.perf_counter() - started > budget_s:
                archive.stopped_by_budget = True
                break
            population = algorithm.ask()
            x = population.get('X')
            result = evaluator(np.asarray(x, dtype=float))
            f = objective_values(spec, result.figures)
            f = np.where(np.isfinite(f), f, 1e30)
            Evaluator().eval(StaticProblem(problem, F=f, G=violations(spec, result)),
                             population)
            algorithm.tell(infills=population)
            archive.add(result, archive.generations)
            archive.generations += 1
            bar.set_postfix_str(_status(spec, archive), refresh=False)
            bar.update(1)
    finally:
        bar.close()
    archive.seconds = time.perf_counter() - started
    return archive
