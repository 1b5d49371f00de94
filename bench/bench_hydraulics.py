"""
Benchmark of the hydraulic co-simulation (prints figures, asserts nothing).

Run: ``python bench/bench_hydraulics.py``.  Measures, on loader_5t:

* one evaluation of the coupled right-hand side (one state, floats) against
  one ``equations_of_motion`` call (ratio: what the hydraulics add);
* the ISO 7131 cycle (``run_cycle``): simulated seconds per wall-clock
  second, and the number of solver steps per simulated second;
* the same three motions (raise with the rated load, dump, lower empty,
  spools fully open, for the cycle's phase times) by the node's fixed-step
  plant (``hydraulics.plant``, L-stable SDIRK, 10 ms steps): simulated
  seconds per wall-clock second, the kinematics/dynamics solutions and
  circuit evaluations per step, and the ratio to the BDF path measured in
  this run.

Each single-call figure is the best of a few repeats (least disturbed by
other load).
"""

from __future__ import annotations

import time

import numpy as np
from wheel_loader_kinematics.compound import initial_state, inverse
from wheel_loader_kinematics.hydraulics import coupling
from wheel_loader_kinematics.hydraulics.circuit import load_circuit
from wheel_loader_kinematics.hydraulics.cycle import run_cycle
from wheel_loader_kinematics.hydraulics.plant import Plant
from wheel_loader_kinematics.loader.dynamics import equations_of_motion


def best(function, repeat: int = 5, number: int = 200) -> float:
    """Return the best time per call over ``repeat`` runs of ``number`` calls (s)."""
    out = float('inf')
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            function()
        out = min(out, (time.perf_counter() - start) / number)
    return out


def main() -> None:
    """Print the figures."""
    linkage, circuit = load_circuit('loader_5t')
    layout = initial_state(linkage.mechanism)
    q0 = (float(layout.theta2), float(layout.theta14))
    p0 = coupling.holding_pressures(linkage, circuit, q0, 5000.0)
    y = [q0[0], q0[1], 0.1, 0.0, 0.0, 0.0, 1.0, 0.0, *p0] + [0.0] * len(coupling.ENERGY_TERMS)
    g = 9.80665
    t_rhs = best(lambda: coupling._eval(linkage, circuit, y, (0.0, 1.0), 5000.0, g))
    state = inverse(linkage.mechanism, q0[0], q0[1], 0.1, 0.0, check_stroke=False)
    t_eom = best(lambda: equations_of_motion(linkage, state, 5000.0))
    print(f'coupled right-hand side, one state: {t_rhs * 1e6:.0f} us; equations of motion '
          f'alone {t_eom * 1e6:.0f} us (ratio {t_rhs / t_eom:.2f})')
    steps = []
    original = coupling.solve_ivp

    def counting(*args, **kwargs):
        sol = original(*args, **kwargs)
        steps.append((len(sol.t), sol.nfev, sol.njev))
        return sol

    coupling.solve_ivp = counting
    try:
        result = run_cycle(linkage, circuit)
    finally:
        coupling.solve_ivp = original
    simulated = sum(result.times.values())
    n_steps = int(np.sum([s[0] for s in steps]))
    n_fev = int(np.sum([s[1] for s in steps]))
    print(f'ISO 7131 cycle: {simulated:.2f} s simulated in {result.wall_time:.1f} s wall: '
          f'{simulated / result.wall_time:.2f} simulated s per wall s (target 50); '
          f'{n_steps / simulated:.0f} steps and {n_fev / simulated:.0f} evaluations per '
          f'simulated s; energy residual {result.energy["relative_residual"]:.2e}')
    bdf = simulated / result.wall_time
    rated = linkage.bucket.rated_load or 0.0
    plant = Plant(linkage, circuit, q0, payload=rated, max_step=0.01)
    wall = 0.0
    totals: dict[str, float] = {}
    for name, command in (('raise', (0.0, 1.0)), ('dump', (-1.0, 0.0)),
                          ('lower', (0.0, -1.0))):
        payload = 0.0 if name == 'lower' else rated
        plant.set_payload(payload)
        rows = [np.concatenate([plant.y, plant.energies])]
        began = time.perf_counter()
        plant.advance(result.times[name], command)
        wall += time.perf_counter() - began
        rows.append(np.concatenate([plant.y, plant.energies]))
        phase = coupling.record(linkage, circuit, np.array([0.0, result.times[name]]),
                                np.array(rows).T, lambda t, u=command: u, payload)
        for key, value in phase.energy_balance().items():
            totals[key] = totals.get(key, 0.0) + value
    fixed = plant.time / wall
    print(f'fixed-step plant (SDIRK, 10 ms): {plant.time:.2f} s simulated in {wall:.1f} s '
          f'wall: {fixed:.2f} simulated s per wall s, {fixed / bdf:.1f} times the BDF path; '
          f'{plant.evaluations / plant.steps:.1f} kinematics + dynamics solutions, '
          f'{plant.circuit_evaluations / plant.steps:.1f} circuit evaluations and '
          f'{plant.jacobians / plant.steps:.2f} Jacobians per step; energy residual '
          f'{totals["residual"] / totals["pump"]:.2e} of the pump work (the scheme\'s '
          'truncation error)')


if __name__ == '__main__':
    main()
