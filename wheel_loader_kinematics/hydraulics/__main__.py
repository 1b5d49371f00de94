"""
Compile the hydraulic co-simulation's numba functions into numba's cache.

``python -m wheel_loader_kinematics.hydraulics``: the compiled integrator
and right-hand side of :func:`~wheel_loader_kinematics.hydraulics.coupling.
simulate` and the node's plant, compiled once (about half a minute) so
that neither the first ``cycle`` nor the first hydraulic tick of
``kinematics_node`` waits for them; ``scripts/setup.sh`` runs it.  Prints
one line; exit status 0, or 1 without numba.
"""

from __future__ import annotations

import sys
import time

from wheel_loader_kinematics.hydraulics import coupling, plant
from wheel_loader_kinematics.hydraulics.circuit import load_circuit


def main() -> int:
    """Compile (or load) every compiled function once on loader_5t."""
    began = time.perf_counter()
    linkage, circuit = load_circuit('loader_5t')
    if not (coupling.load_compiled(linkage, circuit) and plant.load_compiled(linkage, circuit)):
        print('wheel_loader_kinematics.hydraulics: numba is not installed: the co-simulation '
              'runs on solve_ivp', file=sys.stderr)
        return 1
    print(f'wheel_loader_kinematics.hydraulics: compiled functions ready in '
          f'{time.perf_counter() - began:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
