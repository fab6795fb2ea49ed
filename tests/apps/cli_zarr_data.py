"""Writes the same uint16 volume as an OME-Zarr 0.4 store (zarr-python, two levels, blosc zstd)
and as a raw NRRD (for `unfurl ingest` to make the .vdb), plus a wavy plane segment (OBJ).
Usage: cli_zarr_data.py OUT_DIR"""
import os
import sys

import numcodecs
import numpy as np
import zarr

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
rng = np.random.default_rng(3)
z, y, x = np.mgrid[0:40, 0:48, 0:56]
a = (1000 + 500 * np.sin(x / 5.0) + 300 * np.cos(y / 7.0) + 20 * z + rng.integers(0, 50, size=x.shape)).astype("<u2")
g = zarr.open_group(os.path.join(out, "scan.zarr"), mode="w")
g.create_dataset("0", data=a, chunks=(16, 16, 16), compressor=numcodecs.Blosc("zstd", 5, 2))
g.create_dataset("1", data=a[::2, ::2, ::2], chunks=(16, 16, 16), compressor=numcodecs.Blosc("zstd", 5, 2))
axes = [{"name": n, "type": "space", "unit": "micrometer"} for n in "zyx"]
g.attrs["multiscales"] = [{"version": "0.4", "axes": axes, "datasets": [
    {"path": "0", "coordinateTransformations": [{"type": "scale", "scale": [7.91] * 3}]},
    {"path": "1", "coordinateTransformations": [{"type": "scale", "scale": [15.82] * 3},
                                                {"type": "translation", "translation": [3.955] * 3}]}]}]
hdr = "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 56 48 40\nendian: little\nencoding: raw\nspacings: 7.91 7.91 7.91\n\n"
with open(os.path.join(out, "scan.nrrd"), "wb") as f:
    f.write(hdr.encode() + a.tobytes())
n = 10
with open(os.path.join(out, "plane.obj"), "w") as f:
    for j in range(n + 1):
        for i in range(n + 1):
            f.write("v %f %f %f\n" % (5 + 45 * i / n, 5 + 37 * j / n, 20.3 + 3 * np.sin(i / 3.0)))
    for j in range(n):
        for i in range(n):
            a0 = j * (n + 1) + i + 1
            f.write("f %d %d %d\nf %d %d %d\n" % (a0, a0 + 1, a0 + n + 2, a0, a0 + n + 2, a0 + n + 1))
