#!/usr/bin/env bash
# Checks that two revisions of gearc give byte-identical run outputs on every shipped
# model and example (a refactor must not change a number).
#
#   bash scripts/compare-revisions.sh OLD NEW [T_END]
#
# Builds each revision's `gearc` (in a temporary worktree, sharing one target folder so
# the dependencies build once), then runs `gearc simulate` on every .gear file under
# models/ and examples/ of NEW (and Cases 1, 3 and 8 of models/uofa_stage2.gear) for
# T_END (default 0.05s) with each binary, and compares outputs.csv byte for byte.
# Prints one line per run and exits 1 if any output differs.
set -euo pipefail
cd "$(dirname "$0")/.."
old=$1
new=$2
t_end=${3:-0.05s}
work=$(mktemp -d)
target=${COMPARE_TARGET_DIR:-$work/target}
trap 'for w in "$work"/src-*; do git worktree remove --force "$w" 2>/dev/null || true; done; rm -rf "$work"' EXIT

build() {
    local rev=$1
    local dir="$work/src-$rev"
    git worktree add --detach --quiet "$dir" "$rev"
    (cd "$dir" && CARGO_TARGET_DIR="$target" cargo build --quiet --bin gearc)
    cp "$target/debug/gearc" "$work/gearc-$rev"
}
build "$old"
build "$new"

models_dir="$work/src-$new"
runs=()
for f in "$models_dir"/models/*.gear "$models_dir"/examples/*.gear; do
    runs+=("$f|")
done
for c in 1 3 8; do
    runs+=("$models_dir/models/uofa_stage2.gear|$c")
done

status=0
for r in "${runs[@]}"; do
    file=${r%|*}
    case=${r#*|}
    name=$(basename "$file" .gear)${case:+-case$case}
    args=(simulate "$file" --t-end "$t_end" -q --no-plots)
    [ -n "$case" ] && args+=(--case "$case")
    for rev in "$old" "$new"; do
        (cd "$models_dir" && "$work/gearc-$rev" "${args[@]}" -o "$work/out-$rev/$name" >/dev/null 2>"$work/err-$rev-$name") || true
    done
    a="$work/out-$old/$name/outputs.csv"
    b="$work/out-$new/$name/outputs.csv"
    if [ ! -f "$a" ] && [ ! -f "$b" ]; then
        echo "both fail   $name: $(head -c 200 "$work/err-$new-$name" | tr '\n' ' ')"
    elif [ ! -f "$a" ] || [ ! -f "$b" ]; then
        echo "ONE FAILS   $name"
        status=1
    elif cmp -s "$a" "$b"; then
        echo "identical   $name ($(wc -l <"$b") rows)"
    else
        echo "DIFFERENT   $name"
        status=1
    fi
done
exit $status
