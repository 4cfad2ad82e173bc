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
# At the end it prints mutmut's list of survivors and the kill rate:
#   killed / (killed + survived + timeout + suspicious), "no tests" counted apart.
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
mutmut results --all true > all.txt 2>&1 || true
python - "$@" <<'EOF'
"""Count the statuses of the mutants asked for (all, or those matching the arguments)."""
import collections
import fnmatch
import re
import sys

wanted = sys.argv[1:]
counts = collections.Counter()
with open("results.txt", "w") as out:
    for line in open("all.txt"):
        m = re.match(r"\s*(\S+): (.+)$", line)
        if not m or (wanted and not any(fnmatch.fnmatch(m.group(1), p) for p in wanted)):
            continue
        counts[m.group(2).strip()] += 1
        if m.group(2).strip() not in ("killed", "not checked"):
            out.write(line)
judged = sum(v for k, v in counts.items() if k not in ("not checked", "no tests", "skipped"))
print(", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
if judged:
    print(f"kill rate {counts['killed'] / judged:.1%}: {counts['killed']} killed of {judged} mutants "
          "that ran (not checked / no tests / skipped counted apart)")
EOF
echo "not killed: $WORK/results.txt; one mutant's diff: (cd $WORK && mutmut show NAME)"
