"""
Offline replay speed of the committed case-study bag (prints, asserts nothing).

``python bench/bench_replay.py [BAG] [--repeat N]`` replays the bag (default
test/data/li2015_case.mcap: the paper's 18 s case study recorded from the node
at 50 Hz with time_scale 6) through messages.Solver N times and prints the
best time: messages/s (every message of the bag read, the needed ones
deserialized and compared) and the multiple of real time, both of the bag's
own span and of the 18 s the case study stands for. The read/deserialize part
and the per-tick part are timed separately.
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
import sys
import time

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from wheel_loader_kinematics.bag import read_bag, replay  # noqa: E402
from wheel_loader_kinematics.motion import LI2015_CASE  # noqa: E402


def main() -> int:
    """Run the benchmark and print the results."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', nargs='?', default=str(REPO / 'test/data/li2015_case.mcap'))
    parser.add_argument('--repeat', type=int, default=5)
    args = parser.parse_args()
    # The package's `replay` is the function; the module holds the loading steps.
    replay_module = importlib.import_module('wheel_loader_kinematics.bag.replay')
    contents = read_bag(args.bag)
    messages = len(contents.messages)
    span = (contents.messages[-1].log_time - contents.messages[0].log_time) * 1e-9
    load_times, total_times = [], []
    report = None
    for _ in range(args.repeat):
        start = time.perf_counter()
        data = replay_module._load(args.bag, None)
        replay_module._ticks(data)
        load_times.append(time.perf_counter() - start)
        start = time.perf_counter()
        report = replay(args.bag)
        total_times.append(time.perf_counter() - start)
    best, load = min(total_times), min(load_times)
    ticks = report.ticks
    print(f'bag: {args.bag}')
    print(f'  {messages} messages, {ticks} ticks, {report.diagnostics} diagnostics, '
          f'span {span:.2f} s (case study {LI2015_CASE.duration:g} s)')
    print(f'replay (best of {args.repeat}): {best * 1e3:.1f} ms total = '
          f'{load * 1e3:.1f} ms read + deserialize, {(best - load) * 1e3:.1f} ms ticks '
          f'({(best - load) / ticks * 1e6:.0f} us/tick)')
    print(f'  {messages / best:,.0f} messages/s, {ticks / best:,.0f} ticks/s')
    print(f'  {span / best:,.0f}x real time of the recording ({span:.2f} s), '
          f'{LI2015_CASE.duration / best:,.0f}x the case study ({LI2015_CASE.duration:g} s)')
    print(f'  result: {"OK" if report.ok else "FAIL"} '
          f'(largest difference {report.max_difference():.3e})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
