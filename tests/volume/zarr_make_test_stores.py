"""Writes the Zarr stores the zarr reader tests read: v2 stores by zarr-python (the reference
client) and v3 / sharded stores by zarr_v3_writer.py (independent of unfurl), each with its
expected values as raw little-endian float32 (C order, the array's own axis order) in NAME.f32.
cases.txt lists: NAME dims... (one line per store). Usage: zarr_make_test_stores.py OUT_DIR"""

import json
import os
import shutil
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import zarr_v3_writer as v3  # noqa: E402

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
cases = []
rng = np.random.default_rng(17)


def expected(name, values, fill_nan_as=0.0):
    e = np.asarray(values, dtype=np.float64).astype(np.float32)
    e[~np.isfinite(e)] = fill_nan_as
    e.astype("<f4").tofile(os.path.join(out, name + ".f32"))
    cases.append(name + " " + " ".join(str(s) for s in values.shape))


def data_of(dtype, shape):
    if dtype in ("<f4", "float32"):
        return rng.normal(100.0, 30.0, size=shape).astype(np.float32)
    if dtype in ("<i2",):
        return rng.integers(-30000, 30000, size=shape).astype(np.int16)
    hi = 255 if dtype in ("|u1",) else 65535
    return rng.integers(0, hi + 1, size=shape).astype(np.dtype(dtype))


def v2_case(name, dtype="<u2", shape=(13, 17, 19), chunks=(8, 8, 8), compressor=None, order="C", sep=".",
            fill=0, drop=(), consolidate=False):
    import zarr
    path = os.path.join(out, name + ".zarr")
    shutil.rmtree(path, ignore_errors=True)
    a = data_of(dtype, shape)
    z = zarr.open(path, mode="w", shape=shape, chunks=chunks, dtype=dtype, compressor=compressor, order=order,
                  dimension_separator=sep, fill_value=fill)
    z[:] = a
    # Missing chunks: removed from the store; they read back as the fill value.
    e = a.astype(np.float64)
    for c in drop:
        key = sep.join(str(i) for i in c)
        os.remove(os.path.join(path, *key.split("/")))
        sl = tuple(slice(i * n, (i + 1) * n) for i, n in zip(c, chunks))
        e[sl] = np.nan if fill is None or (isinstance(fill, float) and np.isnan(fill)) else fill
    if consolidate:
        zarr.consolidate_metadata(path)
    expected(name, e)


def main():
    import numcodecs
    from numcodecs import Blosc
    for cname in ("zstd", "lz4"):
        for shuffle in (0, 1, 2):
            v2_case(f"v2_blosc_{cname}_s{shuffle}", compressor=Blosc(cname=cname, clevel=5, shuffle=shuffle))
    v2_case("v2_zstd_u1", dtype="|u1", compressor=numcodecs.Zstd(level=3))
    v2_case("v2_gzip_u1", dtype="|u1", compressor=numcodecs.GZip(level=5))
    v2_case("v2_zlib_u1", dtype="|u1", compressor=numcodecs.Zlib(level=5))
    v2_case("v2_none_u2", compressor=None)
    v2_case("v2_slash_sep", sep="/", compressor=Blosc(cname="zstd", shuffle=2))
    v2_case("v2_order_f", order="F", compressor=Blosc(cname="lz4", shuffle=1))
    v2_case("v2_order_f_slash", order="F", sep="/", dtype="<f4", compressor=numcodecs.Zstd())
    v2_case("v2_f4_nan_fill_missing", dtype="<f4", fill=float("nan"), drop=[(0, 1, 0), (1, 2, 2)],
            compressor=Blosc(cname="zstd", shuffle=1))
    v2_case("v2_big_endian", dtype=">u2", compressor=numcodecs.GZip())
    v2_case("v2_i2", dtype="<i2", compressor=Blosc(cname="zstd", shuffle=1))
    v2_case("v2_missing_fill7", dtype="|u1", fill=7, drop=[(0, 0, 0), (1, 1, 1)], compressor=numcodecs.Zlib())
    v2_case("v2_consolidated", consolidate=True, compressor=Blosc(cname="zstd", shuffle=2))
    v2_case("v2_chunks_uneven", shape=(20, 9, 33), chunks=(7, 4, 16), compressor=Blosc(cname="zstd", shuffle=2))

    # v3 stores (independent writer).
    le = {"name": "bytes", "configuration": {"endian": "little"}}
    be = {"name": "bytes", "configuration": {"endian": "big"}}
    blosc = {"name": "blosc", "configuration": {"cname": "zstd", "clevel": 5, "shuffle": "bitshuffle", "typesize": 2,
                                                "blocksize": 0}}

    def v3_case(name, dtype="uint16", shape=(13, 17, 19), chunks=(8, 8, 8), **kw):
        path = os.path.join(out, name + ".zarr")
        shutil.rmtree(path, ignore_errors=True)
        a = data_of({"uint8": "|u1", "uint16": "<u2", "float32": "float32", "int16": "<i2"}[dtype], shape)
        fill = kw.pop("fill_value", 0)
        zero = kw.pop("zero_region", None)
        if zero is not None:
            a[zero] = fill
        skip = kw.get("skip_chunks", ())
        e = a.astype(np.float64)
        for c in skip:
            e[tuple(slice(i * n, (i + 1) * n) for i, n in zip(c, chunks))] = fill
        v3.write_array(path, a, chunks, dtype, kw.pop("codecs", [le]), fill_value=fill, **kw)
        expected(name, e)

    v3_case("v3_bytes_le", codecs=[le])
    v3_case("v3_bytes_be_crc", codecs=[be, {"name": "crc32c"}])
    v3_case("v3_blosc_crc", codecs=[le, blosc, {"name": "crc32c"}], skip_chunks=[(1, 0, 1)])
    v3_case("v3_zstd_v2keys", dtype="uint8", codecs=[le, {"name": "zstd", "configuration": {"level": 3}}],
            key_encoding="v2", separator=".")
    v3_case("v3_gzip_transpose", codecs=[{"name": "transpose", "configuration": {"order": [2, 0, 1]}}, le,
                                         {"name": "gzip", "configuration": {"level": 5}}])
    inner_chain = [le, blosc]
    for loc in ("end", "start"):
        v3_case(f"v3_shard_{loc}", shape=(20, 17, 23), chunks=(16, 16, 16), zero_region=np.s_[0:4, 0:4, 0:4],
                sharding={"chunk_shape": [4, 8, 8], "codecs": inner_chain,
                          "index_codecs": [le, {"name": "crc32c"}], "index_location": loc})
    v3_case("v3_shard_noindexcrc_f4", dtype="float32", shape=(9, 10, 11), chunks=(8, 8, 8),
            sharding={"chunk_shape": [4, 4, 4], "codecs": [le, {"name": "zstd", "configuration": {"level": 1}}],
                      "index_codecs": [le], "index_location": "end"})

    # OME-Zarr 0.4 (v2, zarr-python): levels 0, 1 with scale 7.91 µm / 15.82 µm, axes z, y, x.
    import zarr
    path = os.path.join(out, "ome04.zarr")
    shutil.rmtree(path, ignore_errors=True)
    g = zarr.open_group(path, mode="w")
    a0 = data_of("|u1", (16, 12, 20))
    a1 = a0[::2, ::2, ::2]
    g.create_dataset("0", data=a0, chunks=(8, 8, 8), compressor=Blosc(cname="zstd", shuffle=2))
    g.create_dataset("1", data=a1, chunks=(8, 8, 8), compressor=Blosc(cname="zstd", shuffle=2))
    g.attrs["multiscales"] = [{
        "version": "0.4", "name": "scan",
        "axes": [{"name": "z", "type": "space", "unit": "micrometer"}, {"name": "y", "type": "space", "unit": "micrometer"},
                 {"name": "x", "type": "space", "unit": "micrometer"}],
        "datasets": [{"path": "0", "coordinateTransformations": [{"type": "scale", "scale": [7.91, 7.91, 7.91]}]},
                     {"path": "1", "coordinateTransformations": [{"type": "scale", "scale": [15.82, 15.82, 15.82]},
                                                                 {"type": "translation", "translation": [3.955] * 3}]}]}]
    expected("ome04_level1", a1)

    # OME-Zarr 0.5 (v3): axes in x, y, z order (names decide), nanometre units.
    path = os.path.join(out, "ome05.zarr")
    shutil.rmtree(path, ignore_errors=True)
    b0 = data_of("<u2", (10, 12, 14))  # array axes (x, y, z)
    v3.write_group(path, {"ome": {"version": "0.5", "multiscales": [{
        "axes": [{"name": "x", "type": "space", "unit": "nanometer"}, {"name": "y", "type": "space", "unit": "nanometer"},
                 {"name": "z", "type": "space", "unit": "nanometer"}],
        "datasets": [{"path": "s0", "coordinateTransformations": [{"type": "scale", "scale": [500.0, 500.0, 500.0]}]}]}]}})
    v3.write_array(os.path.join(path, "s0"), b0, (8, 8, 8), "uint16", [le, blosc])
    expected("ome05_s0_xyz", b0)

    with open(os.path.join(out, "cases.txt"), "w") as f:
        f.write("\n".join(cases) + "\n")


main()
