"""
Benchmark kinematics_node's memory against a bare rclpy relay (bench/relay_node.py).

Prints, asserts nothing.  In one run, each process over real DDS (localhost
only, domain ``WLK_TEST_DOMAIN_BASE`` + 4), one after another, at the default
100 Hz and the default parameters but ``mechanism``:

* the relay, fed ``cylinder_command``;
* kinematics_node for each built-in machine (li2015, loader_5t) in each input
  mode ([Modes](../doc/node.md#modes)): ``cylinder`` (``cylinder_command``, a
  slow raise), ``trajectory`` (a ``bucket_trajectory`` of a slow raise) and, on
  loader_5t (a description with ``hydraulics:``), ``hydraulic``
  (``valve_command``, the lift spool open), a fresh process for each;
* kinematics_node of loader_5t in hydraulic mode with numba made unimportable
  (``sys.modules['numba'] = None``): the plant on the Python model, what the
  node needs but the compiled plant (numba and LLVM, loaded at start for a
  machine with ``hydraulics:`` so that no tick waits for them).

Each process is read twice: ``idle``, once it ticks (its first loop_state)
and has run a settling time with no input, and ``driven``, after its mode's
input for a few seconds and the settling time again (the node back at rest,
still ticking; the mode is taken from its diagnostics).  Read: RSS, PSS and
USS (private clean + dirty) from /proc/<pid>/smaps_rollup, and the ratio of
each RSS to the relay's of the same reading in this run.  PSS and USS split
a file's pages between the processes that map it, so they change with what
else runs from the same venv; RSS is the figure compared.

Which heavy modules each node process imported (numba, llvmlite, SciPy's
subpackages, matplotlib, yaml, dask...): the node runs as its console script
does (``wheel_loader_kinematics.ros.node.main()``) from ``python -c`` with one
``atexit`` hook more, which prints those of ``sys.modules`` when the node
exits after the readings; whether LLVM is mapped is read from /proc/<pid>/maps
of the same process.

Run: ``.venv/bin/python bench/bench_memory.py [--quick]`` (about 1.5 minutes;
``--quick`` settles 1 s and drives 2 s instead of 3 s and 5 s).
"""

import argparse
import json
import os
from pathlib import Path
import signal
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'test'))
sys.path.insert(0, str(REPO))

from rclpy.qos import QoSProfile  # noqa: E402
from ros_helpers import diag_values, domain_for, NodeProcess, Probe  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402
from wheel_loader_kinematics.descriptions import load_mechanism  # noqa: E402
from wheel_loader_kinematics.kinematics.compound import initial_state  # noqa: E402

DOMAIN_ID = domain_for('bench_memory')
WORK = Path(tempfile.mkdtemp(prefix='wlk_bench_memory_'))

#: The heavy packages looked for in each node's sys.modules (SciPy by subpackage).
HEAVY = ('numba', 'llvmlite', 'scipy', 'matplotlib', 'yaml', 'dask', 'distributed',
         'pandas', 'pymoo', 'jsonschema', 'rosbags', 'mcap', 'tqdm')

#: The node as its console script runs it, and a hook listing the heavy modules at exit.
NODE_CODE = f"""
import atexit, json, os, sys
if os.environ.get('WLK_BENCH_NO_NUMBA'):
    sys.modules['numba'] = None
def _listing():
    heavy = {HEAVY!r}
    names = sorted(m for m, module in sys.modules.items() if module is not None
                   and m.split('.')[0] in heavy
                   and (m.count('.') == 0 or (m.startswith('scipy.')
                                              and m.count('.') == 1
                                              and not m.split('.')[1].startswith('_'))))
    print('modules: ' + json.dumps({{'heavy': names, 'count': len(sys.modules)}}), flush=True)
atexit.register(_listing)
from wheel_loader_kinematics.ros.node import main
sys.exit(main())
"""

#: (machine, mode, numba importable) of every process; machine None: the relay.
CASES = ((None, 'cylinder', True), ('li2015', 'cylinder', True), ('li2015', 'trajectory', True),
         ('loader_5t', 'cylinder', True), ('loader_5t', 'trajectory', True),
         ('loader_5t', 'hydraulic', True), ('loader_5t', 'hydraulic', False))


def memory(pid: int) -> dict[str, float]:
    """Return RSS, PSS and USS (MB) of a running process (/proc/<pid>/smaps_rollup)."""
    kb: dict[str, int] = {}
    for line in Path(f'/proc/{pid}/smaps_rollup').read_text().splitlines()[1:]:
        key, value = line.split(':', 1)
        kb[key] = int(value.split()[0])
    return {'rss': kb['Rss'] / 1024, 'pss': kb['Pss'] / 1024,
            'uss': (kb['Private_Clean'] + kb['Private_Dirty']) / 1024}


def llvm_mapped(pid: int) -> bool:
    """Tell whether llvmlite's LLVM library is mapped into a running process."""
    return 'libllvmlite' in Path(f'/proc/{pid}/maps').read_text()


def trajectory(machine: str) -> JointTrajectory:
    """Return a bucket_trajectory of a slow raise from the machine's layout (2 s, then rest)."""
    start = initial_state(load_mechanism(machine))
    msg = JointTrajectory(joint_names=['lift_arm', 'bucket'])
    for t, lift, rate in ((1.0, 0.01, 0.01), (2.0, 0.02, 0.0)):
        point = JointTrajectoryPoint(positions=[start.theta2 + lift, start.theta14],
                                     velocities=[rate, 0.0])
        point.time_from_start.sec = int(t)
        msg.points.append(point)
    return msg


def drive(probe: Probe, valve_pub, machine: str | None, mode: str, seconds: float) -> None:
    """Feed ``mode``'s input for ``seconds`` (commands at 50 Hz; a trajectory once)."""
    start = initial_state(load_mechanism(machine or 'li2015'))
    if mode == 'trajectory':
        probe.trajectory_pub.publish(trajectory(machine))
    began = time.monotonic()
    while (elapsed := time.monotonic() - began) < seconds:
        if mode == 'cylinder':
            probe.cylinder_pub.publish(JointState(
                name=['lift_cylinder', 'bucket_cylinder'],
                position=[float(start.r3) + 0.02 * elapsed, float(start.r8)],
                velocity=[0.02, 0.0]))
        elif mode == 'hydraulic':
            valve_pub.publish(JointState(name=['lift_valve', 'bucket_valve'],
                                         position=[1.0, 0.0]))
        probe.spin(0.02)


def modes_seen(probe: Probe) -> list[str]:
    """Return the modes of the node's diagnostics received so far, in order, each once."""
    seen: list[str] = []
    for msg in probe.diagnostics:
        values = diag_values(msg)
        if values and values.get('mode') and values['mode'] not in seen:
            seen.append(values['mode'])
    return seen


def label(machine: str | None, mode: str, numba: bool) -> str:
    """Return the name of a case in the tables."""
    if machine is None:
        return 'relay'
    return f'{machine} {mode}' + ('' if numba else ' (no numba)')


def measure(machine: str | None, mode: str, numba: bool, probe: Probe, valve_pub,
            settle: float, seconds: float) -> dict:
    """Start one process, read it idle and driven; return the readings."""
    name = label(machine, mode, numba).replace(' ', '_').strip('()')
    if machine is None:
        command, args = [sys.executable, str(REPO / 'bench' / 'relay_node.py')], []
    else:
        command, args = [sys.executable, '-c', NODE_CODE], ['-p', f'mechanism:={machine}']
    if not numba:
        os.environ['WLK_BENCH_NO_NUMBA'] = '1'  # NodeProcess copies os.environ
    try:
        proc = NodeProcess(command, DOMAIN_ID, WORK / name, args, name=name)
    finally:
        os.environ.pop('WLK_BENCH_NO_NUMBA', None)
    out: dict = {}
    try:
        probe.loop_states.clear()
        probe.diagnostics.clear()
        if not probe.wait_for(lambda: probe.loop_states, 60.0):
            raise RuntimeError(f'{name} did not start:\n{proc.stderr()}')
        probe.wait_for(lambda: probe.cylinder_pub.get_subscription_count() > 0, 10.0)
        probe.spin(settle)
        out['idle'] = memory(proc.pid)
        drive(probe, valve_pub, machine, mode, seconds)
        probe.spin(settle)
        out['driven'] = memory(proc.pid)
        out['llvm'] = llvm_mapped(proc.pid)
        out['modes'] = modes_seen(probe)
    finally:
        code = proc.stop(signal.SIGINT)
        probe.spin(0.5)  # take what it sent last, so that the next process reads only its own
    out['exit'] = code
    for line in proc.stdout().splitlines():
        if line.startswith('modules: '):
            out['modules'] = json.loads(line.removeprefix('modules: '))
    return out


def main() -> int:
    """Run the processes one after another and print a table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true',
                        help='settle 1 s and drive 2 s (instead of 3 s and 5 s)')
    args = parser.parse_args()
    settle, seconds = (1.0, 2.0) if args.quick else (3.0, 5.0)
    os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_ID)
    probe = Probe(DOMAIN_ID)
    valve_pub = probe.node.create_publisher(JointState, 'valve_command', QoSProfile(depth=100))
    results = {}
    try:
        print(f'cores: {os.cpu_count()}, load average {os.getloadavg()[0]:.2f}; '
              f'settle {settle:g} s, drive {seconds:g} s', flush=True)
        for case in CASES:
            results[case] = r = measure(*case, probe, valve_pub, settle, seconds)
            print(f'{label(*case):>32}: RSS idle {r["idle"]["rss"]:6.1f} MB, '
                  f'driven {r["driven"]["rss"]:6.1f} MB', flush=True)
    finally:
        probe.close()

    relay = results[CASES[0]]
    print(f'\nload average at the end {os.getloadavg()[0]:.2f}; memory (MB) and RSS / the '
          "relay's RSS of the same reading (target <= 2.00)")
    print(f'{"process":>32} {"reading":>7} {"RSS":>7} {"PSS":>7} {"USS":>7} {"ratio":>6}')
    for case, r in results.items():
        for reading in ('idle', 'driven'):
            m = r[reading]
            print(f'{label(*case):>32} {reading:>7} {m["rss"]:7.1f} {m["pss"]:7.1f} '
                  f'{m["uss"]:7.1f} {m["rss"] / relay[reading]["rss"]:6.2f}')
    print('\nmodes seen in the diagnostics, LLVM mapped, heavy modules imported at exit:')
    for case, r in results.items():
        if case[0] is None:
            continue
        listing = r.get('modules', {'heavy': ['(no listing)'], 'count': 0})
        print(f'{label(*case):>32}: modes {"/".join(r["modes"]) or "none"}, '
              f'LLVM {"yes" if r["llvm"] else "no"}, exit {r["exit"]}, '
              f'{listing["count"]} modules; {", ".join(listing["heavy"]) or "none"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
