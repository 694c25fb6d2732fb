#!/usr/bin/env bash
# Move the pinned dependency versions forward: install fsgl with every extra that CI
# installs into a throwaway virtual environment WITHOUT the pins, and write what pip chose
# to tools/constraints.txt. Then run `bash .ci/run` (which installs from the new pins) and
# commit the file if the suite passes. Usage: bash tools/update_constraints.sh
#
# Why pins: a test dependency's new release (hypothesis 6.177 refused a strategy that
# 6.1xx took) must not turn CI red on an unchanged checkout. tools/setup.sh and .ci/run
# install with `pip install -c tools/constraints.txt`, so a fresh clone installs the
# versions this file names, whatever PyPI holds that day.
set -euo pipefail
cd "$(dirname "$0")/.."
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/venv"
"$work/venv/bin/python" -m pip install -q --upgrade pip
"$work/venv/bin/python" -m pip install -q ".[test,docs]"
{
    echo "# Pinned versions for tools/setup.sh and .ci/run (pip install -c). Written by"
    echo "# tools/update_constraints.sh on $(date -u +%Y-%m-%d) with $("$work/venv/bin/python" --version);"
    echo "# move them forward with that script, then bash .ci/run."
    "$work/venv/bin/python" -m pip freeze --all --exclude fsgl | grep -v -E '^(-e |# Editable)' | LC_ALL=C sort -f
} > tools/constraints.txt.tmp
mv tools/constraints.txt.tmp tools/constraints.txt
echo "tools/constraints.txt: $(grep -vc '^#' tools/constraints.txt) pins; now run bash .ci/run"
