#!/usr/bin/env bash
# unfurl-mpi batch of the phantom's segments (1.5 turns cut into 120-voxel segments: ~10 small jobs,
# as a real segmentation has many) on 2 ranks: every
# job split over both ranks one after another ("split": true, what a batch did before small jobs
# were scheduled whole) beside each job whole on one rank, several at once (the default), and the
# jobs one by one with `unfurl render` (the baseline). Usage: bench/mpi_batch_bench.sh [BUILD_DIR] [SCALE]
set -euo pipefail
scale=${2:-12}
source "$(dirname "${BASH_SOURCE[0]}")/mpi_bench_setup.sh"
"$unfurl" phantom --turns 1.5 --outer-radius 100 --height 80 --segment-width 120 --overlap 20 -q -o "$work/p"
count=$(ls "$work"/p/segments/*.obj | wc -l)
manifest() {  # $1: the jobs' "split" field (true, or empty for the default), $2: output folder
  local jobs="" sep=""
  for seg in "$work"/p/segments/segment_*.obj; do
    local name
    name=$(basename "$seg" .obj)
    jobs+="$sep{\"name\": \"$name\", \"volume\": \"$work/p/volume.vdb\", \"segment\": \"$seg\","
    jobs+=" \"output\": \"$2/$name.zarr\", \"options\": {\"scale\": $scale, \"threads\": 1}${1:+, \"split\": $1}}"
    sep=", "
  done
  echo "{\"jobs\": [$jobs]}"
}
now() { date +%s.%N; }
mkdir -p "$work/one" "$work/split" "$work/whole"
t0=$(now)
for seg in "$work"/p/segments/segment_*.obj; do
  "$unfurl" render --volume "$work/p/volume.vdb" --mesh "$seg" --scale "$scale" --threads 1 -q \
    -o "$work/one/$(basename "$seg" .obj).zarr"
done
t1=$(now)
manifest true "$work/split" > "$work/split.json"
mpirun $root --oversubscribe -np 2 "$mpi" batch "$work/split.json" -q
t2=$(now)
manifest "" "$work/whole" > "$work/whole.json"
mpirun $root --oversubscribe -np 2 "$mpi" batch "$work/whole.json" -q
t3=$(now)
one=$(echo "$t1 - $t0" | bc -l)
printf "%-58s %8s %8s\n" "$count segments at scale $scale, zarr outputs" "seconds" "vs one"
printf "%-58s %8.2f %8s\n" "unfurl render, one job after another (baseline)" "$one" "1"
printf "%-58s %8.2f %7.2fx\n" "unfurl-mpi -np 2 batch, every job split over both ranks" "$(echo "$t2 - $t1" | bc -l)" \
  "$(echo "$one / ($t2 - $t1)" | bc -l)"
printf "%-58s %8.2f %7.2fx\n" "unfurl-mpi -np 2 batch, small jobs whole on each rank" "$(echo "$t3 - $t2" | bc -l)" \
  "$(echo "$one / ($t3 - $t2)" | bc -l)"
for f in "$work"/one/*.zarr; do
  diff -r "$f/0" "$work/whole/$(basename "$f")/0" > /dev/null || { echo "$(basename "$f"): whole differs" >&2; exit 1; }
  diff -r "$f/0" "$work/split/$(basename "$f")/0" > /dev/null || { echo "$(basename "$f"): split differs" >&2; exit 1; }
done
echo "every store's chunks equal the one-by-one render's"
