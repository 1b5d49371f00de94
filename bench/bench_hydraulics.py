"""
Benchmark of the hydraulic co-simulation (prints figures, asserts nothing).

Run: ``python bench/bench_hydraulics.py``.  Measures, on loader_5t:

* one evaluation of the coupled right-hand side (one state): the Python
  model (``coupling._eval``), one ``equations_of_motion`` call, and the
  compiled kernel (``kernel.rates`` called from Python, and in a compiled
  loop, the cost inside the integrator);
* the ISO 7131 cycle (``run_cycle``) on the compiled integrator: the first
  run (compilation or loading the cache), then simulated seconds per
  wall-clock second (best of three; target 50) and the solver's steps and
  evaluations per simulated second;
* the same cycle on ``solve_ivp`` BDF (the Python model), once, and the
  ratio of the two measured in this run;
* the three motions (raise with the rated load, dump, lower empty, spools
  fully open, for the cycle's phase times) by the node's fixed-step plant
  (``hydraulics.plant``, L-stable SDIRK, 10 ms steps): simulated seconds per
  wall-clock second, the kinematics/dynamics solutions and circuit
  evaluations per step, and the ratio to the solve_ivp path.

Each single-call figure is the best of a few repeats (least disturbed by
other load).
"""

from __future__ import annotations

import time

import numpy as np
from wheel_loader_kinematics.hydraulics import balance, coupling
from wheel_loader_kinematics.hydraulics.circuit import load_circuit
from wheel_loader_kinematics.hydraulics.cycle import run_cycle
from wheel_loader_kinematics.hydraulics.plant import Plant
from wheel_loader_kinematics.kinematics.compound import initial_state, inverse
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


def _compiled_loop():
    """Return a compiled loop of n kernel evaluations (the cost inside the integrator)."""
    import numba
    from wheel_loader_kinematics.hydraulics import kernel

    @numba.njit
    def loop(n, y, flat):
        total = 0.0
        for _ in range(n):
            y[2] += 1e-12
            total += kernel.plant_rates(0.0, y, flat)[3]
        return total

    return loop


def _cycle(linkage, circuit, integrator):
    """Run the cycle; return it and (steps, evaluations) summed over the phases."""
    from wheel_loader_kinematics.hydraulics import stiff

    counts = []
    original_ivp, original_bdf = coupling.solve_ivp, stiff.integrate_cached

    def counting_ivp(*args, **kwargs):
        sol = original_ivp(*args, **kwargs)
        counts.append((len(sol.t), sol.nfev))
        return sol

    def counting_bdf(*args, **kwargs):
        out = original_bdf(*args, **kwargs)
        counts.append((len(out[1]), out[6]))
        return out

    coupling.solve_ivp, stiff.integrate_cached = counting_ivp, counting_bdf
    try:
        result = run_cycle(linkage, circuit, integrator=integrator)
    finally:
        coupling.solve_ivp, stiff.integrate_cached = original_ivp, original_bdf
    return result, np.sum(counts, axis=0)


def main() -> None:
    """Print the figures."""
    from wheel_loader_kinematics.hydraulics import kernel

    linkage, circuit = load_circuit('loader_5t')
    layout = initial_state(linkage.mechanism)
    q0 = (float(layout.theta2), float(layout.theta14))
    p0 = coupling.holding_pressures(linkage, circuit, q0, 5000.0)
    y = [q0[0], q0[1], 0.1, 0.0, 0.0, 0.0, 1.0, 0.0, *p0] + [0.0] * len(coupling.ENERGY_TERMS)
    g = 9.80665
    t_rhs = best(lambda: coupling._eval(linkage, circuit, y, (0.0, 1.0), 5000.0, g))
    state = inverse(linkage.mechanism, q0[0], q0[1], 0.1, 0.0, check_stroke=False)
    t_eom = best(lambda: equations_of_motion(linkage, state, 5000.0))
    p = balance.parameters(linkage, circuit, 5000.0, g)
    yy = np.array(y)
    table = np.array([[0.0, 0.0, 1.0]])
    kernel.rates(0.0, yy, p, table)
    t_kernel = best(lambda: kernel.rates(0.0, yy, p, table), number=2000)
    loop, flat = _compiled_loop(), kernel.flatten(p, table)
    loop(1, yy.copy(), flat)
    t_inside = best(lambda: loop(100_000, yy.copy(), flat), number=1) / 100_000
    print(f'coupled right-hand side, one state: Python model {t_rhs * 1e6:.0f} us '
          f'(equations of motion alone {t_eom * 1e6:.0f} us); compiled kernel '
          f'{t_kernel * 1e6:.1f} us called from Python, {t_inside * 1e6:.2f} us inside '
          f'compiled code ({t_rhs / t_inside:.0f} times faster than the Python model)')
    began = time.perf_counter()
    run_cycle(linkage, circuit, integrator='compiled')
    first = time.perf_counter() - began
    runs = [_cycle(linkage, circuit, 'compiled') for _ in range(3)]
    result, (n_steps, n_fev) = min(runs, key=lambda r: r[0].wall_time)
    simulated = sum(result.times.values())
    compiled = simulated / result.wall_time
    print(f'ISO 7131 cycle, compiled BDF: first run {first:.1f} s (compiling, or loading the '
          f'cache); then {simulated:.2f} s simulated in {result.wall_time * 1e3:.0f} ms wall: '
          f'{compiled:.0f} simulated s per wall s (target 50); {n_steps / simulated:.0f} steps '
          f'and {n_fev / simulated:.0f} evaluations per simulated s; energy residual '
          f'{result.energy["relative_residual"]:.2e}')
    result, (n_steps, n_fev) = _cycle(linkage, circuit, 'scipy')
    print(f'ISO 7131 cycle, solve_ivp BDF (Python model): {simulated:.2f} s simulated in '
          f'{result.wall_time:.1f} s wall: {simulated / result.wall_time:.2f} simulated s per '
          f'wall s; {n_steps / simulated:.0f} steps and {n_fev / simulated:.0f} evaluations '
          f'per simulated s; energy residual {result.energy["relative_residual"]:.2e}; the '
          f'compiled path is {compiled / (simulated / result.wall_time):.0f} times faster')
    bdf = simulated / result.wall_time  # the solve_ivp path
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
          f'wall: {fixed:.2f} simulated s per wall s, {fixed / bdf:.1f} times the solve_ivp path; '
          f'{plant.evaluations / plant.steps:.1f} kinematics + dynamics solutions, '
          f'{plant.circuit_evaluations / plant.steps:.1f} circuit evaluations and '
          f'{plant.jacobians / plant.steps:.2f} Jacobians per step; energy residual '
          f'{totals["residual"] / totals["pump"]:.2e} of the pump work (the scheme\'s '
          'truncation error)')


if __name__ == '__main__':
    main()
