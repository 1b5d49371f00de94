"""
Print the mutation score per module from the results mutmut keeps in .mutants/.

Usage: ``python scripts/mutation_score.py [--pending] [MUTANT_GLOB...]`` (the
globs of ``mutmut run``; none: every module). Reads ``mutmut results --all
true``. A module's score is (killed + timeout) / mutants run, where a mutant
no test calls ("no tests") counts as run and not killed; mutants not yet run
are counted apart and left out of the score.

With ``--pending``, prints instead the names of the mutants matching the
globs that have no verdict yet (never run, or reset by mutmut after a change
of their function or of the tests that cover it), one a line: given names or
globs, ``mutmut run`` runs every match again, verdict or not, so
scripts/mutation.sh passes it these names only.
"""

from collections import Counter, defaultdict
import fnmatch
from pathlib import Path
import subprocess
import sys

MUTMUT = Path(sys.executable).with_name('mutmut')

#: mutmut's statuses of a mutant that has no verdict (left out of the score).
NOT_RUN = ('not checked', 'skipped', 'check was interrupted by user')


def _results(globs: list[str]) -> list[tuple[str, str]]:
    """Return (mutant name, status) of every mutant matching ``globs`` (all if none)."""
    listing = subprocess.run([str(MUTMUT), 'results', '--all', 'true'], capture_output=True,
                             text=True, check=False)
    results = []
    for line in listing.stdout.splitlines():
        name, sep, status = line.strip().rpartition(': ')
        if not sep or '__mutmut_' not in name:
            continue
        if globs and not any(fnmatch.fnmatch(name, g) for g in globs):
            continue
        results.append((name, status))
    return results


def main(args: list[str]) -> int:
    """Print one line per mutated module (killed, survived, timeout, not run, score)."""
    pending = args[:1] == ['--pending']
    results = _results(args[1:] if pending else args)
    if pending:
        for name, status in results:
            if status in NOT_RUN:
                print(name)
        return 0
    counts: dict[str, Counter] = defaultdict(Counter)
    for name, status in results:
        module = name.split('__mutmut_')[0].rpartition('.')[0]
        counts[module][status] += 1
    if not counts:
        print('mutation_score: no mutants found (run scripts/mutation.sh first)', file=sys.stderr)
        return 1
    print(f'{"module":40} {"killed":>6} {"timeout":>7} {"survived":>8} {"no tests":>8} '
          f'{"not run":>7} {"score":>7}')
    for module in sorted(counts):
        c = counts[module]
        rest = sum(c[status] for status in NOT_RUN)
        tried = sum(c.values()) - rest
        killed = c['killed'] + c['timeout']
        score = f'{100.0 * killed / tried:.1f} %' if tried else '-'
        print(f'{module:40} {c["killed"]:6} {c["timeout"]:7} {c["survived"]:8} '
              f'{c["no tests"]:8} {rest:7} {score:>7}')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
