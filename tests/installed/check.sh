#!/usr/bin/env bash
# The layout check (issue 17): build the wheel, install it into a fresh venv
# outside the checkout, and use it from a directory that is not the checkout.
#   tests/installed/check.sh [PYTHON]      (make check-package)
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
python=${1:-python3}
work=$(mktemp -d /tmp/hmgen-package.XXXXXX)
trap 'rm -rf "$work"' EXIT

if [ -n "${HMGEN_WHEEL:-}" ]; then
    wheel=$HMGEN_WHEEL   # a wheel built already (iterating on this script)
else
    echo "building the wheel (compiles and verifies the C; a few minutes)..."
    "$python" -m pip wheel --quiet --no-deps --wheel-dir "$work/dist" "$repo"
    wheel=$(ls "$work"/dist/hmgen-*.whl)
fi
echo "wheel: $(basename "$wheel")"

"$python" -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check "$wheel"

cd "$work"   # nothing of the checkout is importable from here
# No generic top-level module: every installed file is under hmgen/, its
# dist-info, or the console script.
"$work/venv/bin/pip" show -f hmgen | sed -n '/^Files:/,$p' | tail -n +2 | sed 's/^ *//' \
    | grep -vE '^(hmgen/|hmgen-[^/]*\.dist-info/|\.\./\.\./\.\./bin/hmgen$)' > "$work/stray" || true
if [ -s "$work/stray" ]; then
    echo "FAIL: files outside the hmgen namespace:"; head "$work/stray"; exit 1
fi
for top in sim derive tests bench crosscheck codegen verify runtime ident design studies fmi; do
    if "$work/venv/bin/python" -c "import $top" 2>/dev/null; then
        echo "FAIL: 'import $top' works in the installed environment"; exit 1
    fi
done

"$work/venv/bin/hmgen" --help > "$work/help"
grep "^  sim " "$work/help" > /dev/null || { echo "FAIL: hmgen --help lists no sim"; exit 1; }
"$work/venv/bin/hmgen" sim run --help > /dev/null
"$work/venv/bin/python" "$repo/tests/installed/use_api.py"
"$work/venv/bin/hmgen" sim run paper --out "$work/paper" --no-figures > "$work/run.log"
test -s "$work/paper/metrics.json" || { echo "FAIL: sim run wrote no metrics.json"; cat "$work/run.log"; exit 1; }
set +e; "$work/venv/bin/hmgen" sim run no_such_scenario --out "$work/x" 2> "$work/err"; rc=$?; set -e
[ "$rc" = 2 ] && grep -q "no_such_scenario" "$work/err" || { echo "FAIL: a missing scenario gave rc=$rc"; cat "$work/err"; exit 1; }
# The smallest real invocation of the commands that write files (each once
# failed only when installed): derive a mechanism from the packaged
# description, list the packaged inputs.
"$work/venv/bin/hmgen" derive --mechanism slidercrank --out "$work/derived" --quiet
test -s "$work/derived/slidercrank.h" || { echo "FAIL: hmgen derive wrote no header"; exit 1; }
cmp -s "$work/derived/slidercrank.h" "$repo/generated/slidercrank/slidercrank.h" \
    || { echo "FAIL: the installed derive differs from the committed generated/slidercrank"; exit 1; }
"$work/venv/bin/hmgen" scenarios > "$work/scenarios"
grep -q "^paper" "$work/scenarios" || { echo "FAIL: hmgen scenarios lists no paper"; exit 1; }
echo "package check passed: $(basename "$wheel") installs, imports and simulates outside the checkout"
