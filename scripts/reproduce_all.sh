#!/bin/sh
# Every `robocon reproduce` experiment at full length, one after the other (not a test: CI runs
# only tests/reproduce's shortened runs). Each writes out/reproduce/NAME.{json,md,png} and keeps
# its runs in out/reproduce/NAME/runs/. On 2 cores (the real-time factor about 1.5 a worker):
#   table-4.2   6 runs of ~13 s                   about a minute
#   table-4.4   6 speeds x 5 runs of a minute     about 10 minutes
#   table-4.5   the same                          about 10 minutes
#   table-5.1   4 settings x 20 runs of 30 s      about 15 minutes
#   table-5.2   3 cases x 200 trials of 9 s       about 28 minutes
#   table-6.1   3 cases x 20 trials of 40 s       about 16 minutes
#   match-scores 10 whole matches of 201 s        about 15 minutes
#   gyro-drift  5 runs of 3 minutes               about 5 minutes
# (plus the gyro board's zeroing before each run, when the firmware has that setting).
# Usage: scripts/reproduce_all.sh [extra reproduce options, e.g. --seed 3 --workers 2]
# Every experiment runs even when one fails (a setting the firmware lacks is one line, exit 2);
# the script exits 1 if any did.
cd "$(dirname "$0")/.." || exit 1
ROBOCON=${ROBOCON:-.venv/bin/robocon}
failed=""
for name in $("$ROBOCON" reproduce --list | cut -d' ' -f1); do
    "$ROBOCON" reproduce "$name" "$@" || failed="$failed $name"
done
if [ -n "$failed" ]; then
    echo "reproduce_all: failed:$failed" >&2
    exit 1
fi
