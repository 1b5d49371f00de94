"""
Accuracy of payload weighing on simulated lifts of loader_5t (prints figures, asserts nothing).

Truth: the package's hydraulic plant with the cylinder friction 1.5 x the
description's and the load's centre 0.2 m forward in the bucket; sensors:
pressure noise 0.25 % of 40 MPa with 0.1 MPa quantisation, 1 mm on the
lengths, 100 Hz.  The weigher knows the description and its calibration
lifts only (empty and 5000 kg, each at full and at part spool command).
Sweep: lift-spool command 0.3-1.0 x payload 0-6000 kg (0-120 % of the rated
load) x seeds.  Dynamic: each lift through the weighing window; static:
each hold of the arm (at the bottom before the lift, at the top after it).
Each lift's and each hold's sigma_kg against its error: the fraction within
2 sigma and the median sigma_kg.  70-160 s on a shared 2-core machine: run it under nice.

    PYTHONPATH=. nice .venv/bin/python bench/bench_weighing.py [--seeds N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from wheel_loader_kinematics.descriptions import load_description
from wheel_loader_kinematics.estimation.lifts import record_lift
from wheel_loader_kinematics.estimation.weighing import (
    calibrate,
    Calibration,
    machine_key,
    Samples,
    Settings,
    weigh,
)
from wheel_loader_kinematics.hydraulics.circuit import load_circuit
from wheel_loader_kinematics.hydraulics.coupling import load_compiled

COMMANDS = (0.3, 0.4, 0.5, 0.55, 0.6, 0.7, 0.8, 0.9, 1.0)
PAYLOADS = (0.0, 1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0)
CALIBRATION = ((0.0, 1.0), (0.0, 0.3), (5000.0, 1.0), (5000.0, 0.3))


def _figures(errors: list[float], limit: float) -> str:
    e = np.abs(np.asarray(errors))
    if not len(e):
        return 'none'
    return (f'n {len(e)}, mean {np.mean(errors):+.1f} kg, rms {np.sqrt(np.mean(e ** 2)):.1f} kg, '
            f'95th percentile |error| {np.percentile(e, 95):.1f} kg, max {np.max(e):.1f} kg, '
            f'within +-{limit:g} kg {np.mean(e <= limit) * 100:.1f} %')


def main() -> None:
    """Run the sweep and print the figures."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    p.add_argument('--seeds', type=int, default=2)
    args = p.parse_args()
    linkage, circuit = load_circuit('loader_5t')
    key = machine_key(load_description('loader_5t')[1])
    load_compiled(linkage, circuit)
    began = time.perf_counter()
    records = [(Samples.from_columns(record_lift(linkage, circuit, kg, u, seed=1000 + i),
                                     f'calibration {kg:g} kg at {u:g}'), kg)
               for i, (kg, u) in enumerate(CALIBRATION)]
    cal = calibrate(linkage, records, key, circuit=circuit)
    print(f'calibration: Coulomb {cal.lift_coulomb:.0f} N (truth '
          f'{1.5 * circuit.lift_cylinder.coulomb_friction:.0f}), viscous '
          f'{cal.lift_viscous:.0f} N s/m '
          f'(truth {1.5 * circuit.lift_cylinder.viscous_friction:.0f}), '
          f'lift offset {cal.lift_offset:.0f} N, bucket offset {cal.bucket_offset:.0f} N')
    plain = Calibration(linkage.name, key, Settings.default(linkage),
                        circuit.lift_cylinder.coulomb_friction,
                        circuit.lift_cylinder.viscous_friction, 0.0, 0.0,
                        circuit.bucket_cylinder.coulomb_friction,
                        circuit.bucket_cylinder.viscous_friction)
    dynamic, static, uncal, covered, sigmas = [], [], [], [], []
    held_covered: list[bool] = []
    held_sigmas: list[float] = []
    bottom: list[float] = []
    top: list[float] = []
    by_command: dict[float, list[float]] = {u: [] for u in COMMANDS}
    no_lift: dict[float, int] = dict.fromkeys(COMMANDS, 0)
    skipped: dict[str, int] = {}
    rated = linkage.bucket.rated_load
    for seed in range(args.seeds):
        for u in COMMANDS:
            for kg in PAYLOADS:
                cols = record_lift(linkage, circuit, kg, u,
                                   seed=seed * 100 + int(kg) + int(100 * u),
                                   rest_s=3.0, hold_s=4.0)
                samples = Samples.from_columns(cols, 'bench')
                done, skip = weigh(linkage, samples, cal, circuit=circuit)
                for w in skip:
                    reason = w.reason.split(':')[0] if not w.fatal else 'never reaches the window'
                    skipped[f'{w.kind}: {reason}'] = skipped.get(f'{w.kind}: {reason}', 0) + 1
                lifts = [e for e in done if e.kind == 'lift']
                if not lifts:
                    no_lift[u] += 1
                for e in lifts:
                    dynamic.append(e.payload_kg - kg)
                    by_command[u].append(e.payload_kg - kg)
                    covered.append(abs(e.payload_kg - kg) <= 2.0 * e.sigma_kg)
                    sigmas.append(e.sigma_kg)
                end = max((e.t_end for e in lifts), default=float('inf'))
                for e in done:
                    if e.kind == 'hold':
                        static.append(e.payload_kg - kg)
                        held_covered.append(abs(e.payload_kg - kg) <= 2.0 * e.sigma_kg)
                        held_sigmas.append(e.sigma_kg)
                        (top if e.t_start > end else bottom).append(e.payload_kg - kg)
                for e in weigh(linkage, samples, plain, circuit=circuit)[0]:
                    if e.kind == 'lift':
                        uncal.append(e.payload_kg - kg)
    print(f'rated load {rated:g} kg: dynamic target +-{0.01 * rated:g} kg (95 %), static '
          f'+-{0.005 * rated:g} kg')
    print(f'dynamic (lift window): {_figures(dynamic, 0.01 * rated)}')
    print(f'  within 2 sigma: {np.mean(covered) * 100:.1f} % of the lifts (median sigma_kg '
          f'{np.median(sigmas):.2f} kg)')
    for u in COMMANDS:
        print(f'  command {u:4.2f}: {_figures(by_command[u], 0.01 * rated)}; records without a '
              f'weighed lift {no_lift[u]}')
    print(f'static (holds): {_figures(static, 0.005 * rated)}')
    if held_sigmas:
        print(f'  within 2 sigma: {np.mean(held_covered) * 100:.1f} % of the holds (median '
              f'sigma_kg {np.median(held_sigmas):.2f} kg)')
    print(f'  before the lift: {_figures(bottom, 0.005 * rated)}')
    print(f'  after the lift: {_figures(top, 0.005 * rated)}')
    print(f"dynamic with the description's friction, no calibration: "
          f'{_figures(uncal, 0.01 * rated)}')
    print(f'windows not weighed: {skipped}')
    print(f'wall time {time.perf_counter() - began:.1f} s')


if __name__ == '__main__':
    main()
