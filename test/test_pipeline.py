"""
The main job end to end: node, recorder and commander as processes, report from the bag.

One short run (time_scale 9: the 18 s case study in 2 s). Truth: the exact
method's case-study figures (r3 2.17706 -> 2.81742 at 9 s, r8 minimum
2.19905 m at the bucket's dead point, 14.56 s), the loop errors being
round-off, and the offline replay of the recorded bag.
"""

from pathlib import Path
import re
import subprocess
import sys

import pytest
from ros_helpers import domain_for, ros_env
from wheel_loader_kinematics import pipeline
from wheel_loader_kinematics.bag import replay
from wheel_loader_kinematics.mechanism import li2015
from wheel_loader_kinematics.simulate import case_times, simulate_exact

DOMAIN_ID = domain_for('pipeline')
#: The exact method's case study, the reference of the node's recorded run.
EXACT = simulate_exact(li2015(), case_times(0.01))
DEAD_POINT_TIME = float(EXACT.t[int(EXACT.state.transmission_bucket.argmin())])


@pytest.fixture(scope='module')
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp('demo')
    env = ros_env(DOMAIN_ID)
    env['ROS_LOG_DIR'] = str(out / 'test_ros_log')
    result = subprocess.run([sys.executable, '-m', 'wheel_loader_kinematics.pipeline',
                             '--out', str(out), '--time-scale', '9'], env=env,
                            capture_output=True, text=True, timeout=300)
    return out, result


def number(pattern: str, text: str) -> float:
    """Return the first number captured by ``pattern`` in ``text``."""
    match = re.search(pattern, text)
    assert match, f'{pattern!r} not in:\n{text}'
    return float(match.group(1))


def test_demo_runs_and_writes_everything(demo):
    out, result = demo
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'Traceback' not in result.stderr
    assert (out / 'run' / 'metadata.yaml').is_file() and list((out / 'run').glob('*.mcap'))
    for name in ('fig8_inputs.png', 'fig9_cylinders.png', 'fig10_error.png'):
        assert (out / name).read_bytes().startswith(b'\x89PNG'), name
    assert (out / 'summary.txt').read_text().strip() == result.stdout.strip()


def test_demo_summary_is_the_case_study(demo):
    _, result = demo
    text = result.stdout
    assert number(r'e_total (\S+)', text) < 1e-12
    r3 = re.search(r'lift cylinder r3: min (\S+) m at t = (\S+) s, max (\S+) m at t = (\S+) s',
                   text)
    assert r3, text
    # Extremes of the published ticks: loose, a node starved by a loaded machine
    # publishes fewer ticks (up to 2 s of case time apart seen); the per-tick
    # comparison with the exact method below is the strict check.
    r3_max = int(EXACT.state.r3.argmax())
    r8_min = int(EXACT.state.r8.argmin())
    assert float(r3.group(1)) == pytest.approx(EXACT.state.r3[0], abs=1e-4)
    assert float(r3.group(3)) == pytest.approx(EXACT.state.r3[r3_max], abs=5e-3)
    assert float(r3.group(4)) == pytest.approx(EXACT.t[r3_max], abs=2.0)
    r8 = re.search(r'bucket cylinder r8: min (\S+) m at t = (\S+) s', text)
    assert float(r8.group(1)) == pytest.approx(EXACT.state.r8[r8_min], abs=5e-3)
    assert float(r8.group(2)) == pytest.approx(EXACT.t[r8_min], abs=2.0)
    # The node samples the trajectory from waypoints 0.1 s apart (quintic Hermite): exact
    # for the cubic pieces of the profile, ~1e-5 m off in the interval holding the kink of
    # the lift acceleration at 9 s.
    assert number(r'exact method at the recorded ticks: r3 (\S+) m', text) < 1e-4
    assert number(r'exact method at the recorded ticks: r3 \S+ m, r8 (\S+) m', text) < 1e-4
    # The flagged stretch lasts about 1 s of case time (4 diagnostics at 25 Hz): a
    # starved node might miss it, the transmission angle of the ticks is there anyway.
    if 'dead point: none flagged' not in text:
        dead = number(r'dead point flagged by the node \(diagnostics dead_point\) at '
                      r't = (\d+\.\d+)', text)
        assert 12.0 < dead < DEAD_POINT_TIME
    assert number(r'recorded ticks: smallest (\S+) deg', text) < 5.0
    assert number(r'recorded ticks: smallest \S+ deg at t = (\S+) s', text) == \
        pytest.approx(DEAD_POINT_TIME, abs=2.0)
    assert 'offline replay through the Solver: OK' in text


def test_demo_bag_replays(demo):
    out, _ = demo
    report = replay(out / 'run')
    assert report.ok and report.inputs['bucket_trajectory'] == 1


def test_demo_rejects_bad_arguments(tmp_path, capsys):
    assert pipeline.main(['--out', str(tmp_path), '--mechanism',
                          str(tmp_path / 'none.yaml')]) == 2
    assert pipeline.main(['--time-scale', '0']) == 2
    assert pipeline.main(['--bogus']) == 2
    assert 'Traceback' not in capsys.readouterr().err
    assert not list(Path(tmp_path).iterdir())
