"""
Speed of the sweep of loading simulations on Dask (prints, asserts nothing).

``python bench/bench_sweep.py [--points 667] [--seed 0]``

The ``dig-sweep`` command's runs (loader_5t, the loading programme, the
three presets; ``--points`` points of the Latin hypercube in each, 2001 runs
by default) as ``dig-sweep`` runs them (:func:`~wheel_loader_kinematics.dig_sweep.run_sweep`):
with 1 worker (``--jobs 1``: in this process) and then with 2 (``--jobs 2``:
a Dask LocalCluster of 2 worker processes on 127.0.0.1, its start-up
counted), measured in one run as wall-clock time: runs/s of each, their
ratio, and whether the two gave the same rows; and this process's CPU time
(with 1 worker, the runs' own CPU time, which other users of the cores
change little).  The machine it runs on may
be shared: run it under ``nice``, and read the ratio with the load in mind.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from wheel_loader_kinematics.descriptions import load_machine  # noqa: E402
from wheel_loader_kinematics.dig_sweep import run_sweep  # noqa: E402
from wheel_loader_kinematics.digging.material import load_material  # noqa: E402
from wheel_loader_kinematics.digging.run import LOADING_PROGRAMME  # noqa: E402
from wheel_loader_kinematics.digging.sweep import (  # noqa: E402
    latin_hypercube,
    parameter_ranges,
    SweepCase,
)


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--points', type=int, default=667,
                        help='points of the Latin hypercube, each run in 3 materials')
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args()
    machine = load_machine('loader_5t')
    linkage = machine.linkage
    case = SweepCase(linkage, LOADING_PROGRAMME, drive=machine.drive,
                     cylinders=linkage.cylinders(),
                     relief_pressure=machine.hydraulics.relief.pressure)
    points = latin_hypercube(parameter_ranges(), args.points, args.seed)
    materials = [load_material(m) for m in ('dry_sand', 'gravel', 'clay_loam')]
    jobs = [(m, [float(v) for v in p]) for m in materials for p in points]
    print(f'{len(jobs)} loading simulations ({args.points} points x 3 materials), loader_5t')
    results = {}
    for workers in (1, 2):
        started, cpu = time.perf_counter(), time.process_time()
        rows, used = run_sweep(case, jobs, workers=workers)
        seconds, cpu = time.perf_counter() - started, time.process_time() - cpu
        results[workers] = rows
        ok = sum(row['ok'] for row in rows)
        print(f'  {used} worker{"s" if used > 1 else " "}: {seconds:8.1f} s, '
              f'{len(jobs) / seconds:6.2f} runs/s ({ok} ok); the CPU here {cpu:.1f} s',
              flush=True)
        results[f's{workers}'] = seconds
    print(f'ratio 2 workers / 1: {results["s1"] / results["s2"]:.2f}x; same rows: '
          f'{results[1] == results[2]}')


if __name__ == '__main__':
    main()
