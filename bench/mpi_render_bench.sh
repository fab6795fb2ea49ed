#!/usr/bin/env bash
# unfurl-mpi render throughput on 1, 2 and 4 ranks (one TBB thread each) beside single-process
# `unfurl render --threads 1` (the baseline; --threads 2 shows what the two cores give one process), for a zarr output (every rank writes its chunks) and a TIFF (the
# tiles stream to rank 0). Usage: bench/mpi_render_bench.sh [BUILD_DIR] [SCALE]
set -euo pipefail
build=${1:-build}
scale=${2:-12}
unfurl=$build/apps/unfurl
mpi=$build/apps/mpi/unfurl-mpi
root=""
[[ $(id -u) == 0 ]] && root="--allow-run-as-root"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$unfurl" phantom --turns 1.5 --outer-radius 100 --height 80 -q -o "$work/p"
args=(--volume "$work/p/volume.vdb" --mesh "$work/p/segments/segment_00.obj" --scale "$scale" -r 8 --tile 128 -q --json)
seconds() { grep '"render_seconds"' | tr -dc '0-9.\n'; }
field() { grep "\"$1\"" | head -1 | tr -dc '0-9.\n'; }
printf "%-28s %10s %10s %8s\n" "run" "render_s" "Mpx/s" "vs_1"
for ext in zarr tif; do
  out=$("$unfurl" render "${args[@]}" --threads 1 -o "$work/base.$ext")
  base=$(echo "$out" | seconds)
  mpx=$(echo "$out" | field megapixels_per_second)
  printf "%-28s %10.3f %10.2f %8s\n" "unfurl --threads 1 ($ext)" "$base" "$mpx" "baseline"
  rm -rf "$work/base.$ext" "$work/base.$ext.json"
  out=$("$unfurl" render "${args[@]}" --threads 2 -o "$work/base.$ext")
  s=$(echo "$out" | seconds)
  printf "%-28s %10.3f %10.2f %7.2fx\n" "unfurl --threads 2 ($ext)" "$s" "$(echo "$out" | field megapixels_per_second)" \
    "$(echo "$base / $s" | bc -l)"
  rm -rf "$work/base.$ext" "$work/base.$ext.json"
  for np in 1 2 4; do
    out=$(mpirun $root --oversubscribe -np $np "$mpi" render "${args[@]}" --threads 1 -o "$work/m$np.$ext")
    s=$(echo "$out" | seconds)
    mpx=$(echo "$out" | field megapixels_per_second)
    printf "%-28s %10.3f %10.2f %7.2fx\n" "unfurl-mpi -np $np ($ext)" "$s" "$mpx" "$(echo "$base / $s" | bc -l)"
    rm -rf "$work/m$np.$ext" "$work/m$np.$ext.json"
  done
done
