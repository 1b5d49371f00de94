"""
Run test files against surviving mutants: ``python scripts/mutation_check.py PATTERN TEST...``.

Called by scripts/mutation_check.sh from inside ``.mutants/`` (the mutated
copy scripts/mutation.sh left there). Imports the package and the test
modules once, then for every survivor whose name matches PATTERN (a regular
expression, as grep reads it; a mutant of a function no selected test calls,
"no tests", counts as a survivor) forks, makes it the active mutant and runs the
test files in the child with ``pytest -x``, the way mutmut's own workers do:
the imports are paid once, not once per mutant. Prints ``killed NAME`` or
``SURVIVES NAME`` and records the killed ones in the ``.meta`` files as
mutmut records them (``scripts/mutation_focus.py``), so that
``scripts/mutation_score.py`` counts them and the next check skips them.
"""

import os
from pathlib import Path
import re
import subprocess
import sys
import time

from mutation_focus import KILLED, record
import pytest


def _survivors(pattern: str) -> list[str]:
    """Return the names of the survived mutants matching ``pattern``, and of those no test ran."""
    mutmut = Path(sys.executable).with_name('mutmut')
    listing = subprocess.run([str(mutmut), 'results'], capture_output=True, text=True,
                             check=False, cwd='..')
    names = []
    for line in listing.stdout.splitlines():
        name, _, status = line.strip().rpartition(': ')
        if status in ('survived', 'no tests') and re.search(pattern, name):
            names.append(name)
    return names


def _run(name: str, tests: list[str]) -> int:
    """Run ``tests`` in a fork with mutant ``name`` active ('' none); return pytest's code."""
    from mutmut.mutation.trampoline import set_mutant_under_test

    pid = os.fork()
    if pid == 0:
        set_mutant_under_test(name)
        with open(os.devnull, 'w') as devnull:
            os.dup2(devnull.fileno(), 1)
            os.dup2(devnull.fileno(), 2)
            code = pytest.main(['-x', '-q', '-p', 'no:cacheprovider', *tests])
        os._exit(int(code))
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


def main(pattern: str, tests: list[str]) -> int:
    """Print the verdict of ``tests`` on every matching survivor."""
    # The mutated copy in the working folder (.mutants/), not the installed package.
    sys.path[:0] = [os.getcwd(), str(Path('test').resolve())]
    import wheel_loader_kinematics
    if Path(wheel_loader_kinematics.__file__).parents[1] != Path.cwd():
        print(f'mutation_check: imports {wheel_loader_kinematics.__file__}, not the mutated '
              'copy', file=sys.stderr)
        return 1
    for test in tests:  # import the test modules (and the package) once, unmutated
        __import__(Path(test.split('::', 1)[0]).stem)
    # A test that fails without a mutant (the copy in .mutants/ is older than the
    # package's code) would "kill" every mutant: the tests must pass on the copy first.
    if _run('', tests) != 0:
        print('mutation_check: the tests fail on the unmutated copy in .mutants/ (older '
              'code?): run scripts/mutation.sh to bring it up to date', file=sys.stderr)
        return 1
    for name in _survivors(pattern):
        start = time.monotonic()
        survives = _run(name, tests) == 0
        if not survives:
            module = re.match(r'(.*)\.x[_\u01c1]', name).group(1)
            meta = Path(*module.split('.')).with_suffix('.py.meta')
            record(meta, name, KILLED, time.monotonic() - start)
        print(f'{"SURVIVES" if survives else "killed"} {name}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1], sys.argv[2:]))
