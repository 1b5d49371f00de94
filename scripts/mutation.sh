#!/usr/bin/env bash
# Mutation testing of the core and the per-tick code: `bash scripts/mutation.sh [MUTANT_GLOB...]`.
#
# Not part of CI (it takes far longer than the suite). Installs the pinned
# requirements-mutation.txt (mutmut) into .venv on top of scripts/setup.sh,
# then runs `mutmut run` with the [mutmut] section of setup.cfg: the modules
# to mutate and the in-process tests to run (no DDS, node, colcon, bag,
# subprocess or linter tests). Each mutant runs only the tests that call the
# mutated function. Arguments are mutant-name globs, e.g.
# 'wheel_loader_kinematics.loops.*' for one module; without arguments every
# mutant of every listed module. Results are kept in .mutants/ and a re-run
# tests only what changed; `rm -rf .mutants` starts afresh. Prints the score
# per module at the end. MUTATION_JOBS sets the number of parallel mutant
# runs (default 2, the cores of this machine).
set -euo pipefail

top="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$top"
bash scripts/setup.sh

stamp=.venv/.stamp-mutation
hash="$( { .venv/bin/python -VV; cat requirements-mutation.txt; } | sha256sum | cut -d' ' -f1)"
if [[ ! -f $stamp || "$(<"$stamp")" != "$hash" ]]; then
    echo "mutation.sh: installing requirements-mutation.txt into .venv"
    .venv/bin/python -m pip --disable-pip-version-check --no-input --quiet \
        install -r requirements-mutation.txt
    echo "$hash" >"$stamp"
fi

# The selected tests do not talk DDS, but keep any node that starts off the
# network and in a domain of its own, as scripts/test.sh does.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ${WLK_TEST_DOMAIN_BASE:-50} + 9 ))}"
ROS_LOG_DIR="$(mktemp -d "${TMPDIR:-/tmp}/wheel_loader_kinematics_roslog.XXXXXX")"
export ROS_LOG_DIR
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export MPLBACKEND=Agg

start=$SECONDS
status=0
.venv/bin/mutmut run --max-children "${MUTATION_JOBS:-2}" "$@" || status=$?
echo "mutation.sh: mutmut run took $(( SECONDS - start )) s (exit status $status)"
.venv/bin/python scripts/mutation_score.py "$@"
exit "$status"
