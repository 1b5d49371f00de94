"""
kinematics_node imports only what its ticks use (its memory: bench/bench_memory.py).

Each case runs in a clean interpreter (a subprocess, so that no other test's
imports count): it imports the node's module, builds the node's Solver for a
built-in machine as the node does (the machine's description, its hydraulic
circuit if any) and runs ticks in each mode the machine has, then lists the
heavy packages in ``sys.modules``.  SciPy's integrators, filters,
optimisers, statistics and splines, the plots and the cluster are used
offline (``simulate``, ``weigh``, ``optimize``...), never by a tick, and are
imported where they are called (the node's memory with and without them:
doc/validation.md, the benchmarks).  numba (and LLVM) is loaded at start for
a machine with a hydraulic circuit, so that no tick waits for it
(doc/hydraulics.md, the node's plant), and for no other.
"""

from importlib.util import find_spec
import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]

#: Never imported by the node's start-up or ticks (deferred to their callers).
DEFERRED = ('scipy.integrate', 'scipy.signal', 'scipy.optimize', 'scipy.stats',
            'scipy.interpolate', 'scipy.sparse', 'scipy.ndimage', 'matplotlib', 'pandas',
            'dask', 'distributed', 'pymoo', 'jsonschema')

#: The compiled plant's packages: loaded at start only for a machine with hydraulics.
COMPILED = ('numba', 'llvmlite')

SCRIPT = """
import json, sys

from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
import wheel_loader_kinematics.ros.node  # noqa: F401 - what the node imports
from wheel_loader_kinematics.descriptions import load_machine
from wheel_loader_kinematics.ros.messages import Solver, SolverParams

machine = load_machine(sys.argv[1])
solver = Solver(machine.linkage, SolverParams(), machine.hydraulics)
start = solver.state
ms = 1_000_000
now = 0
modes = []


def ticks(n):
    global now
    for _ in range(n):
        now += 10 * ms
        solver.tick(now)
    modes.append(solver.mode)


solver.submit('cylinder_command', JointState(name=['lift_cylinder', 'bucket_cylinder'],
                                             position=[start.r3 + 1e-3, start.r8],
                                             velocity=[0.01, 0.0]), now + 1)
ticks(5)
point = JointTrajectoryPoint(positions=[start.theta2 + 0.01, start.theta14],
                             velocities=[0.0, 0.0])
point.time_from_start.nanosec = 200_000_000
solver.on_bucket_trajectory(JointTrajectory(joint_names=['lift_arm', 'bucket'],
                                            points=[point]), now + 1)
ticks(30)
if machine.hydraulics is not None:
    solver.submit('valve_command', JointState(name=['lift_valve', 'bucket_valve'],
                                              position=[1.0, 0.0]), now + 1)
    ticks(10)
print(json.dumps({'modes': modes, 'plant': solver.plant_model,
                  'modules': sorted(sys.modules)}))
"""


def _imported(machine: str) -> dict:
    """Return the modes, the plant model and sys.modules of the script for ``machine``."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(REPO), env.get('PYTHONPATH')) if p)
    done = subprocess.run([sys.executable, '-c', SCRIPT, machine], env=env, cwd=REPO,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def _present(modules: list[str], packages: tuple[str, ...]) -> list[str]:
    """Return the packages of ``packages`` that ``modules`` holds (or holds a module of)."""
    return [p for p in packages if any(m == p or m.startswith(p + '.') for m in modules)]


def test_the_paper_machine_ticks_without_scipy_or_numba():
    found = _imported('li2015')
    assert found['modes'] == ['cylinder', 'trajectory']
    assert found['plant'] is None
    assert _present(found['modules'], DEFERRED + COMPILED) == []


@pytest.mark.skipif(find_spec('numba') is None,
                    reason='numba is not installed: the plant runs the Python model')
def test_the_hydraulic_machine_loads_its_compiled_plant_and_no_offline_module():
    found = _imported('loader_5t')
    assert found['modes'] == ['cylinder', 'trajectory', 'hydraulic']
    assert found['plant'] == 'compiled'
    assert _present(found['modules'], COMPILED) == list(COMPILED)
    assert _present(found['modules'], DEFERRED) == []
