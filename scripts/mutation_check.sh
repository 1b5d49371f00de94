#!/usr/bin/env bash
# Check that new tests kill surviving mutants: `bash scripts/mutation_check.sh PATTERN TEST...`.
#
# For every mutant that `mutmut results` lists as survived and whose name matches
# the PATTERN (a regular expression, e.g. 'motion' or 'loops.x_dyad'), runs the
# given test files (or single tests, FILE::NAME) against that mutant in .mutants/
# (where scripts/mutation.sh left the mutated copy) and prints `killed NAME` or
# `SURVIVES NAME`. Runs those tests only, not the whole selection, in a fork of
# one process that has imported them (scripts/mutation_check.py), and records
# the killed mutants in .mutants/ as mutmut does (scripts/mutation_score.py
# counts them). Not beside a run on the same module: both write its .meta file.
set -euo pipefail

top="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$top"
if [[ $# -lt 2 || ! -d .mutants/test ]]; then
    echo "usage: bash scripts/mutation_check.sh PATTERN TEST_FILE... (after scripts/mutation.sh)" >&2
    exit 2
fi
pattern=$1
shift
tests=()
for f in "$@"; do  # a test file, or one test of it (FILE::NAME)
    cp "${f%%::*}" .mutants/test/
    tests+=("test/${f#*test/}")
done

export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ${WLK_TEST_DOMAIN_BASE:-50} + 9 ))}"
ROS_LOG_DIR="$(mktemp -d "${TMPDIR:-/tmp}/wheel_loader_kinematics_roslog.XXXXXX")"
export ROS_LOG_DIR
export MPLBACKEND=Agg

cd .mutants
exec ../.venv/bin/python ../scripts/mutation_check.py "$pattern" "${tests[@]}"
