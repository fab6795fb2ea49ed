#!/usr/bin/env bash
# unfurl-mpi render throughput on 1, 2 and 4 ranks (one TBB thread each) beside single-process
# `unfurl render --threads 1` (the baseline; --threads 2 shows what the two cores give one process),
# for a zarr output (every rank writes its chunks) and a TIFF (the tiles stream to rank 0), from the
# phantom's .vdb and from the same volume as an OME-Zarr store (64³ chunks: every rank fetches the
# chunks its units need). Per distributed run also: units, mean seconds per unit, rank 0's
# coordination time per unit (answering requests, taking in finished units) and the chunk bytes the
# ranks fetched per output pixel.
# Usage: bench/mpi_render_bench.sh [BUILD_DIR] [SCALE]
set -euo pipefail
scale=${2:-12}
source "$(dirname "${BASH_SOURCE[0]}")/mpi_bench_setup.sh"
"$unfurl" phantom --turns 1.5 --outer-radius 100 --height 80 -q -o "$work/p"
"$unfurl" ingest "$work/p/volume.vdb" -o "$work/p/volume.zarr" --chunks 64 -q
field() { grep "\"$1\"" | head -1 | sed 's/.*: //; s/,$//'; }
calc() { awk "BEGIN { print $1 }"; }  # numbers may come in exponent notation
printf "%-34s %9s %8s %7s %6s %8s %12s %8s\n" "run" "render_s" "Mpx/s" "vs_1" "units" "unit_s" "rank0_ms/unit" "B/px"
for vol in vdb zarr; do
  args=(--volume "$work/p/volume.$vol" --mesh "$work/p/segments/segment_00.obj" --scale "$scale" -r 8 --tile 128 -q --json)
  for ext in zarr tif; do
    out=$("$unfurl" render "${args[@]}" --threads 1 -o "$work/base.$ext")
    base=$(echo "$out" | field render_seconds)
    printf "%-34s %9.3f %8.2f %7s\n" "unfurl --threads 1 ($vol -> $ext)" "$base" \
      "$(echo "$out" | field megapixels_per_second)" "baseline"
    rm -rf "$work/base.$ext" "$work/base.$ext.json"
    out=$("$unfurl" render "${args[@]}" --threads 2 -o "$work/base.$ext")
    s=$(echo "$out" | field render_seconds)
    printf "%-34s %9.3f %8.2f %6.2fx\n" "unfurl --threads 2 ($vol -> $ext)" "$s" \
      "$(echo "$out" | field megapixels_per_second)" "$(calc "$base / $s")"
    rm -rf "$work/base.$ext" "$work/base.$ext.json"
    for np in 1 2 4; do
      out=$(mpirun $root --oversubscribe -np $np "$mpi" render "${args[@]}" --threads 1 -o "$work/m$np.$ext")
      s=$(echo "$out" | field render_seconds)
      pixels=$(( $(echo "$out" | field width) * $(echo "$out" | field height) ))
      printf "%-34s %9.3f %8.2f %6.2fx %6s %8.3f %12.3f %8.1f\n" "unfurl-mpi -np $np ($vol -> $ext)" "$s" \
        "$(echo "$out" | field megapixels_per_second)" "$(calc "$base / $s")" "$(echo "$out" | field units)" \
        "$(echo "$out" | field unit_seconds_mean)" "$(calc "$(echo "$out" | field coordinator_seconds_per_unit) * 1000")" \
        "$(calc "$(echo "$out" | field bytes_read) / $pixels")"
      rm -rf "$work/m$np.$ext" "$work/m$np.$ext.json"
    done
  done
done
