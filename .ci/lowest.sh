#!/usr/bin/env bash
# CI's lowest-versions job (run by .ci/run): a second venv, .venv-lowest, with every dependency at
# its declared floor (.ci/lowest.txt; test tools current), and a quick subset of the tests in it,
# so the floors in pyproject.toml are versions rigid runs with. pytest's exit status passes
# through (set -e), so "no tests collected" (exit 5) fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS
rm -rf .venv-lowest
python3 -m venv .venv-lowest
.venv-lowest/bin/pip install -q -c .ci/lowest.txt '.[mdf,tdms]' pytest pytest-xdist hypothesis
# the subset: one or two files per stage and per floor-pinned library (loading every format at
# the floors of pyarrow, mcap, asammdf, nptdms; estimate with filterpy; control's state space;
# the history database with sqlalchemy and alembic; the report schema with jsonschema).
# tests/io last: its test modules import helpers from `conftest`, the last conftest.py loaded.
SUBSET=(
    tests/test_api.py tests/test_dependencies.py tests/model/test_modes.py
    tests/estimate/test_estimate_api.py tests/estimate/test_estimate_leakage.py
    tests/identify/test_identify_truth.py tests/diagnose/test_diagnose_bands.py
    tests/cli/test_cli_analyze.py tests/history/test_store.py
    tests/report/test_schema.py tests/report/test_output.py tests/report/test_build.py
    tests/io/test_io_samples.py tests/io/test_io_conformance.py
)
# the numba kernels compiled by numba 0.59 go to their own cache (not the main venv's __pycache__)
export NUMBA_CACHE_DIR="$PWD/.venv-lowest/numba-cache"
.venv-lowest/bin/python -m pytest -q -p no:cacheprovider -n 2 "${SUBSET[@]}"
# the CLI on a bundled sample, end to end
out=$(mktemp -d)
.venv-lowest/bin/rigid analyze data_samples/plant_heave_6mm.csv.gz --json "$out/report.json" --html "$out/report.html"
test -s "$out/report.json" && test -s "$out/report.html"
rm -rf "$out"
echo "ci: lowest versions took $((SECONDS - start)) s" >&2
