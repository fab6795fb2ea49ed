#!/usr/bin/env python3
"""Reference check of a store written by unfurl's OME-Zarr writer, with zarr-python (v2 API).

Usage: zarr_check_store.py SPEC.json
SPEC: {"store": path, "axes": ["z", "y", "x"] (default), "attributes": {key: value} (optional; dicts: these keys at least), "dtype": "uint8"|"uint16"|"float32", "chunks": [z, y, x],
       "compressor": {...} or null, "voxel_size": um,
       "levels": [{"path": "0", "shape": [z, y, x], "scale": [...] (optional), "raw": path of the expected values (C order, LE),
                  "translation": [...] (optional)}]}
Exit 0: every level equals its expected values, value for value; 1: a mismatch (printed);
77: zarr or numpy is not installed (the test then skips).
"""
import json
import sys

try:
    import numpy as np
    import zarr
except ImportError as e:  # pragma: no cover
    print("SKIP: %s" % e)
    sys.exit(77)


def fail(msg):
    print("MISMATCH: " + msg)
    sys.exit(1)


spec = json.load(open(sys.argv[1]))
group = zarr.open_group(spec["store"], mode="r")
ms = group.attrs["multiscales"]
if len(ms) != 1 or ms[0]["version"] != "0.4":
    fail("multiscales: %r" % ms)
ms = ms[0]
axes = [(a["name"], a.get("type"), a.get("unit")) for a in ms["axes"]]
names = spec.get("axes", ["z", "y", "x"])
if axes != [(n, "space", "micrometer") for n in names]:
    fail("axes %r" % axes)
def contains(have, want):
    """want ⊆ have for dicts (recursively), equality otherwise."""
    if isinstance(want, dict):
        return isinstance(have, dict) and all(k in have and contains(have[k], v) for k, v in want.items())
    return have == want


for key, value in spec.get("attributes", {}).items():
    if not contains(group.attrs.get(key), value):
        fail("attribute %r = %r, expected (at least) %r" % (key, group.attrs.get(key), value))
if len(ms["datasets"]) != len(spec["levels"]):
    fail("%d datasets, expected %d" % (len(ms["datasets"]), len(spec["levels"])))
dtype = np.dtype({"uint8": "u1", "uint16": "<u2", "float32": "<f4"}[spec["dtype"]])
for k, (ds, level) in enumerate(zip(ms["datasets"], spec["levels"])):
    if ds["path"] != level["path"]:
        fail("dataset %d path %r" % (k, ds["path"]))
    scale = ds["coordinateTransformations"][0]
    want = level.get("scale", [spec.get("voxel_size", 1.0) * 2 ** k] * len(names))
    if scale["type"] != "scale" or not np.allclose(scale["scale"], want):
        fail("level %d scale %r, expected %r" % (k, scale, want))
    if "translation" in level:
        t = ds["coordinateTransformations"][1:]
        if len(t) != 1 or t[0]["type"] != "translation" or not np.allclose(t[0]["translation"], level["translation"]):
            fail("level %d translation %r, expected %r" % (k, t, level["translation"]))
    arr = group[level["path"]]
    if list(arr.shape) != level["shape"]:
        fail("level %d shape %r, expected %r" % (k, arr.shape, level["shape"]))
    if arr.dtype != dtype:
        fail("level %d dtype %r" % (k, arr.dtype))
    if list(arr.chunks) != spec["chunks"]:
        fail("level %d chunks %r" % (k, arr.chunks))
    comp = arr.compressor.get_config() if arr.compressor is not None else None
    if spec["compressor"] is None:
        if comp is not None:
            fail("level %d compressor %r, expected none" % (k, comp))
    else:
        for key, value in spec["compressor"].items():
            if comp is None or comp.get(key) != value:
                fail("level %d compressor %r, expected %r" % (k, comp, spec["compressor"]))
    data = arr[:]
    expected = np.fromfile(level["raw"], dtype=dtype).reshape(level["shape"])
    if dtype.kind == "f":
        same = np.allclose(data, expected, rtol=1e-6, atol=0)
    else:
        same = np.array_equal(data, expected)
    if not same:
        bad = np.argwhere(data != expected)
        z, y, x = bad[0]
        fail("level %d: %d voxels differ; first at z=%d y=%d x=%d: %r, expected %r"
             % (k, len(bad), z, y, x, data[z, y, x], expected[z, y, x]))
print("OK %d levels" % len(spec["levels"]))
