#!/bin/sh
# Runs examples/python/render_units.py on the phantom's first segment with 2 worker processes and
# --check (the store it publishes must equal a one-call render, file for file); a second run over
# the published store must fail naming it.
# usage: render_units_example.sh UNFURL_CLI PYTHON3 EXAMPLE
set -eu
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$1" phantom --turns 1.5 --outer-radius 100 --height 80 -q -o "$dir/p"
"$2" "$3" "$dir/p/volume.vdb" "$dir/p/segments/segment_00.obj" "$dir/out.zarr" --workers 2 --scale 2 --check
test -d "$dir/out.zarr"
test ! -e "$dir/out.zarr.partial-units"
if "$2" "$3" "$dir/p/volume.vdb" "$dir/p/segments/segment_00.obj" "$dir/out.zarr" 2> "$dir/err"; then
  echo "a second run over an existing store succeeded" >&2
  exit 1
fi
grep -q "out.zarr" "$dir/err"
