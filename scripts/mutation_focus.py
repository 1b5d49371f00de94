"""
Run the mutants without a verdict against their covering tests in given files only.

Usage (from the top of the repository, after ``scripts/mutation.sh`` made ``.mutants/``)::

    .venv/bin/python scripts/mutation_focus.py GLOB [GLOB...] --tests FILE [FILE...]
        [--extra FILE...] [--timeout S]

For every mutant matching a GLOB (mutmut's mutant names) that has no
verdict, runs the tests mutmut recorded as calling the mutated function
(``.mutants/mutmut-stats.json``) that lie in the ``--tests`` files,
file by file in the order given (the module's own tests first) and
fastest first in each file, stopping at the first failure, then the ``--extra`` files
whole (test files outside mutmut's selection, whose coverage mutmut has not
recorded; files or test ids). It does what mutmut's workers do (the test modules imported
once, one fork per mutant, the mutant made active by mutmut's trampoline),
with fewer tests: a mutant that only a test outside the files would kill is
recorded as survived, so the score it gives is a lower bound of mutmut's.
A mutant none of the files' tests calls is run against mutmut's whole
covering set instead. Verdicts are written to the ``.meta`` files, as
mutmut writes them, so ``scripts/mutation_score.py`` and
``scripts/mutation_check.sh`` read them; do not run it beside ``mutmut run``
on the same module. A child still running after ``--timeout`` seconds
(default: 20 s plus ten times its tests' recorded duration) is killed and
the mutant recorded as timed out, which mutmut counts as killed.
"""

from __future__ import annotations

import argparse
import fcntl
import fnmatch
import json
import os
from pathlib import Path
import signal
import sys
import time

import pytest

KILLED, SURVIVED, TIMEOUT = 1, 0, 36  # mutmut's exit codes (mutmut.stats)


def _meta_files() -> list[Path]:
    return sorted(Path('wheel_loader_kinematics').rglob('*.py.meta'))


def _pending(globs: list[str]) -> list[tuple[Path, str]]:
    """Return (meta file, mutant name) of every matching mutant without a verdict."""
    found = []
    for meta in _meta_files():
        codes = json.loads(meta.read_text())['exit_code_by_key']
        for name, code in codes.items():
            if code is None and any(fnmatch.fnmatch(name, g) for g in globs):
                found.append((meta, name))
    return found


def record(meta: Path, name: str, code: int, duration: float) -> None:
    """Write mutant ``name``'s exit code and duration into its ``.meta`` file."""
    with open(meta, 'r+', encoding='utf-8') as f:  # locked: another run may record too
        fcntl.flock(f, fcntl.LOCK_EX)
        data = json.load(f)
        data['exit_code_by_key'][name] = code
        data['durations_by_key'][name] = duration
        f.seek(0)
        f.write(json.dumps(data, indent=4))
        f.truncate()


class _Select:
    """
    pytest plugin: keep the collected tests named, in that order.

    A name is a test id, a test function (every parametrization of it) or a
    whole file.
    """

    def __init__(self, tests: list[str]) -> None:
        self.order = {t: k for k, t in enumerate(tests)}

    def pytest_collection_modifyitems(self, config: pytest.Config,
                                      items: list[pytest.Item]) -> None:
        def rank(item: pytest.Item) -> int:
            for name in (item.nodeid, item.nodeid.partition('[')[0],
                         item.nodeid.split('::', 1)[0]):
                if name in self.order:
                    return self.order[name]
            return -1

        kept = [item for item in items if rank(item) >= 0]
        kept.sort(key=rank)
        items[:] = kept


def _run(name: str, tests: list[str], timeout: float) -> int:
    """Run ``tests`` with mutant ``name`` active in a fork; return mutmut's exit code."""
    from mutmut.mutation.trampoline import set_mutant_under_test

    pid = os.fork()
    if pid == 0:
        set_mutant_under_test(name)
        with open(os.devnull, 'w') as devnull:
            os.dup2(devnull.fileno(), 1)
            os.dup2(devnull.fileno(), 2)
            code = pytest.main(['-x', '-q', '-p', 'no:cacheprovider',
                                *sorted({t.split('::', 1)[0] for t in tests})],
                               plugins=[_Select(tests)])
        os._exit(int(code))
    deadline = time.monotonic() + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            code = os.waitstatus_to_exitcode(status)
            return SURVIVED if code == 0 else KILLED
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return TIMEOUT
        time.sleep(0.01)


def main(argv: list[str]) -> int:
    """Run and record every pending mutant matching the globs."""
    parser = argparse.ArgumentParser(prog='mutation_focus.py', description=__doc__.split('\n')[1])
    parser.add_argument('globs', nargs='+')
    parser.add_argument('--tests', nargs='+', required=True)
    parser.add_argument('--extra', nargs='*', default=[], help='test files or test ids')
    parser.add_argument('--timeout', type=float, default=None)
    args = parser.parse_args(argv)
    os.chdir('.mutants')
    sys.path[:0] = [os.getcwd(), str(Path('test').resolve())]
    import wheel_loader_kinematics
    if Path(wheel_loader_kinematics.__file__).parents[1] != Path.cwd():
        print('mutation_focus: not the mutated copy', file=sys.stderr)
        return 1
    stats = json.loads(Path('mutmut-stats.json').read_text())
    covering = stats['tests_by_mangled_function_name']
    duration = stats['duration_by_test']
    files = {str(Path('test') / Path(f).name) for f in args.tests}
    priority = {str(Path('test') / Path(f).name): k for k, f in enumerate(args.tests)}
    extra = [str(Path('test') / Path(f).name) for f in args.extra]  # files or test ids
    for test in sorted(files | {t.split('::', 1)[0] for t in extra}):  # imported once
        __import__(Path(test).stem)
    pending = _pending(args.globs)
    print(f'mutation_focus: {len(pending)} mutants without a verdict', flush=True)
    counts = {KILLED: 0, SURVIVED: 0, TIMEOUT: 0}
    for meta, name in pending:
        function = name.partition('__mutmut_')[0]
        tests = covering.get(function, [])
        chosen = [t for t in tests if t.split('::', 1)[0] in files] or list(tests)
        # The files in the order given (the module's own tests first), fastest first in each.
        chosen.sort(key=lambda t: (priority.get(t.split('::', 1)[0], len(priority)),
                                   duration.get(t, 1.0)))
        if not chosen and not extra:
            record(meta, name, 33, 0.0)  # no tests
            print(f'no-tests {name}', flush=True)
            continue
        budget = args.timeout or 20.0 + 10.0 * sum(duration.get(t, 1.0) for t in chosen)
        start = time.monotonic()
        code = _run(name, chosen + extra, budget + (60.0 if extra else 0.0))
        record(meta, name, code, time.monotonic() - start)
        counts[code] += 1
        word = {KILLED: 'killed', SURVIVED: 'SURVIVES', TIMEOUT: 'timeout'}[code]
        print(f'{word} {name}', flush=True)
    print(f'mutation_focus: killed {counts[KILLED]}, timeout {counts[TIMEOUT]}, '
          f'survived {counts[SURVIVED]}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
