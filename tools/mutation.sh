#!/usr/bin/env bash
# Mutation testing of hpsl/psl and hpsl/layers with mutmut (the `dev` extra), not run by CI.
#
#   tools/mutation.sh                          # every mutant of hpsl/psl and hpsl/layers
#   tools/mutation.sh 'hpsl.psl.fuzzy.*'       # only the mutants whose names match (mutmut globs)
#   MUTATE='hpsl/psl/recognition.py' tools/mutation.sh
#   JOBS=1 WORK=/tmp/hpsl-mutation tools/mutation.sh
#
# mutmut needs its own configuration and writes a `mutants/` copy of the sources, so the
# run happens in a scratch copy of this working tree ($WORK, default a new temporary
# folder; reused when given, so that `mutmut` there resumes and keeps its results). The
# tests are the fast ones of the learners and the layers: tests/psl and tests/layers; each
# mutant runs only the tests that call the mutated function (mutmut's own stats run).
# At the end it prints, per module, the killed share
#   killed / (killed + survived + timeout + suspicious), "no tests" counted apart
#   (a mutant whose test run crashed, mutmut's "segfault", counts as killed: its tests failed),
# and the same share with the untested mutants counted as survivors. RETRY_TIMEOUTS=1
# first runs the timed-out mutants again (on a loaded machine a slow mutant times out).
# TIMEOUT_MULTIPLIER (default mutmut's 15): a mutant times out after this many times its
# tests' clean-run duration; a lower one stops mutants that only slow the tests down sooner.
# docs/testing.md says what a run measured and which survivors are harmless.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$PWD
command -v mutmut >/dev/null || { echo "mutmut is not installed: pip install -e '.[dev]'" >&2; exit 2; }
MUTATE=${MUTATE:-"hpsl/psl/* hpsl/layers/*"}
TESTS=${TESTS:-"tests/psl tests/layers"}
JOBS=${JOBS:-2}
WORK=${WORK:-$(mktemp -d /tmp/hpsl-mutation.XXXXXX)}
mkdir -p "$WORK"
echo "mutation testing in $WORK (mutating: $MUTATE; tests: $TESTS; $JOBS at a time)"

# the tracked and the new (not ignored) files of this working tree, nothing else
git ls-files -z --cached --others --exclude-standard -- hpsl tests pyproject.toml \
    | tar --null -T - -cf - | tar -xf - -C "$WORK"

set -f  # the patterns are mutmut's globs, not the shell's
{
    echo "[mutmut]"
    echo "source_paths = hpsl"
    echo "only_mutate ="
    for m in $MUTATE; do echo "    $m"; done
    echo "pytest_add_cli_args_test_selection ="
    for t in $TESTS; do echo "    $t"; done
    echo "timeout_multiplier = ${TIMEOUT_MULTIPLIER:-15}"
    echo "pytest_add_cli_args ="
    echo "    -p"
    echo "    no:cacheprovider"
    echo "    -q"
} > "$WORK/setup.cfg"
set +f

cd "$WORK"
# the copy's own hpsl, not an installed or $PYTHONPATH one
unset PYTHONPATH
nice -n 19 mutmut run --max-children "$JOBS" "$@" || true
if [ "${RETRY_TIMEOUTS:-0}" = 1 ]; then
    # a mutant that timed out on a loaded machine may be a slow survivor: run those again
    mapfile -t again < <(mutmut results 2>/dev/null | awk -F': ' '$2 ~ /timeout|suspicious/ {gsub(/^ +/, "", $1); print $1}')
    if [ "${#again[@]}" -gt 0 ]; then
        echo "running the ${#again[@]} timed-out or suspicious mutants again"
        nice -n 19 mutmut run --max-children "$JOBS" "${again[@]}" || true
    fi
fi
mutmut results --all true > all.txt 2>&1 || true
python - "$@" <<'EOF'
"""Count the statuses of the mutants asked for (all, or those matching the arguments), per module."""
import collections
import fnmatch
import re
import sys

wanted = sys.argv[1:]
counts = collections.defaultdict(collections.Counter)
with open("results.txt", "w") as out:
    for line in open("all.txt"):
        m = re.match(r"\s*(\S+): (.+)$", line)
        if not m or (wanted and not any(fnmatch.fnmatch(m.group(1), p) for p in wanted)):
            continue
        module = re.split(r"\.x[_\u01c1]", m.group(1), maxsplit=1)[0]
        status = m.group(2).strip()
        if status == "segfault":  # the test process crashed under the mutant: the tests failed
            status = "killed"
        counts[module][status] += 1
        if status not in ("killed", "not checked"):
            out.write(line)


def row(name, c):
    judged = c["killed"] + c["survived"] + c["timeout"] + c["suspicious"]
    share = f"{c['killed'] / judged:.1%}" if judged else "-"
    untested = judged + c["no tests"]
    share2 = f"{c['killed'] / untested:.1%}" if untested else "-"
    print(f"{name:24s} {c['killed']:6d} {c['survived']:6d} {c['timeout'] + c['suspicious']:6d} "
          f"{c['no tests']:6d} {c['not checked']:6d}  {share:>7s}  {share2:>7s}")


print("killed share = killed / (killed + survived + timeout); 'with untested' counts 'no tests' as survived")
print(f"{'module':24s} {'killed':>6s} {'surv.':>6s} {'t/o':>6s} {'no t.':>6s} {'n.ch.':>6s}  {'share':>7s}  "
      "with untested")
total = collections.Counter()
for module in sorted(counts):
    row(module, counts[module])
    total += counts[module]
for prefix in ("hpsl.psl", "hpsl.layers"):
    part = sum((c for mod, c in counts.items() if mod.startswith(prefix + ".")), collections.Counter())
    if part:
        row(prefix + " (all)", part)
row("all", total)
EOF
echo "not killed: $WORK/results.txt; one mutant's diff: (cd $WORK && mutmut show NAME)"
