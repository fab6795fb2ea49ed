"""A render cut into work units, mapped over a pool of processes: what a scheduler does.

    python3 render_units.py VOLUME SEGMENT OUT.zarr [--workers N] [--scale S] [--check]

begin() once, one render_unit(k) per unit in any process (here a ProcessPoolExecutor; with Dask it
is the same map), finish() once. Each task opens the volume and flattens the segment itself
(flattening is deterministic, so every task has the same uv map) and writes only its own chunks, so
tasks need nothing from each other and a retried task finds its unit complete (skipped = 1). With
Dask the middle step reads:

    futures = client.map(render_unit_task, [args] * plan["units"], range(plan["units"]))
    infos = client.gather(futures)

--check renders the same store in one call (render_to_file) and compares every file, byte for byte.
UNFURL_LIBRARY names libunfurl.so when it is not found by the usual search.
"""

import argparse
import concurrent.futures
import filecmp
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import unfurl  # noqa: E402

_state = {}


def _open(volume_path, segment_path):
    """The volume and the flattened segment, once per worker process."""
    key = (volume_path, segment_path)
    if key not in _state:
        ctx = unfurl.Context(threads=1)
        volume = ctx.open_volume(volume_path)
        uvmap = ctx.load_mesh(segment_path).flatten()
        _state[key] = (ctx, volume, uvmap)
    return _state[key]


def render_unit_task(args, unit):
    """One task: render unit `unit` into its chunks; returns the unit's info."""
    volume_path, segment_path, out, options = args
    _, volume, uvmap = _open(volume_path, segment_path)
    return volume.render_unit(uvmap, out, unit, **options)


def same_files(a, b):
    """True when folders a and b hold the same files with the same bytes."""
    def files(root):
        return sorted(os.path.relpath(os.path.join(d, f), root) for d, _, names in os.walk(root) for f in names)
    return files(a) == files(b) and all(filecmp.cmp(os.path.join(a, f), os.path.join(b, f), shallow=False)
                                        for f in files(a))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("volume")
    parser.add_argument("segment")
    parser.add_argument("out", help="the zarr store to write (OUT.zarr)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scale", type=float, default=1.0)
    parser.add_argument("--check", action="store_true", help="compare with a one-call render")
    a = parser.parse_args()
    options = {"scale": a.scale, "tile_size": 64}

    _, volume, uvmap = _open(a.volume, a.segment)
    plan = volume.render_units_begin(uvmap, a.out, resume=True, **options)
    print("%d units of %d tile rows, %d x %d px, %d already complete"
          % (plan["units"], plan["tile_rows_per_unit"], plan["width"], plan["height"], plan["units_complete"]))
    task = (a.volume, a.segment, a.out, options)
    with concurrent.futures.ProcessPoolExecutor(max_workers=a.workers) as pool:
        infos = list(pool.map(render_unit_task, [task] * plan["units"], range(plan["units"])))
    info = volume.render_units_finish(uvmap, a.out, **options)
    print("%d units (%d skipped), %d covered pixels, %.0f bytes fetched"
          % (len(infos), sum(i["skipped"] for i in infos), info["covered_pixels"],
             sum(i["bytes_fetched"] for i in infos)))
    if a.check:
        with tempfile.TemporaryDirectory() as tmp:
            whole = os.path.join(tmp, os.path.basename(os.path.normpath(a.out)))  # the store's name is in its metadata
            volume.render_to_file(uvmap, whole, **options)
            if not same_files(whole, a.out):
                print("render_units: the store differs from a one-call render", file=sys.stderr)
                return 1
            print("same bytes as a one-call render")
    return 0


if __name__ == "__main__":
    sys.exit(main())
