#!/usr/bin/env bash
# Runs the my_floor binary (built by `cargo test --workspace`) through its README's commands in
# a temporary folder: check, train, run, eval, replay. Used by .ci/run.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin="${CARGO_TARGET_DIR:-$here/../../target}/debug/my_floor"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cp "$here"/floor.ron "$here"/train.ron "$here"/compare.ron "$work"/
cd "$work"
"$bin" scenario check floor.ron
"$bin" train floor.ron --config train.ron --seed 0 --out runs/mlp > /dev/null
"$bin" run floor.ron --policy beeline --episodes 2 > /dev/null
"$bin" eval compare.ron --out runs/compare > /dev/null
# grep -m1, not grep | head -1: with pipefail, grep killed by SIGPIPE after head exits fails the script.
key="$(grep -m1 ',mlp,' runs/compare/episodes.csv | cut -d, -f1)"
"$bin" replay "$key" --from runs/compare > /dev/null
echo "my_floor: checked, trained, ran, evaluated and replayed ($key)"
