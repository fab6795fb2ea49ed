# Sourced by the unfurl-mpi benchmarks: $build (first argument, default build), the two programs,
# mpirun's root flag and a work folder removed on exit.
build=${1:-build}
unfurl=$build/apps/unfurl
mpi=$build/apps/mpi/unfurl-mpi
root=""
[[ $(id -u) == 0 ]] && root="--allow-run-as-root"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
