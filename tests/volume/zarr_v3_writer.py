"""A small, independent Zarr v3 writer built from the core specification 3.0 (sections "Array
metadata", "Chunk key encoding", "Codecs": bytes, transpose, blosc, zstd, gzip, crc32c, and the
sharding_indexed codec's "Binary shard format"). numpy + numcodecs only (numcodecs for the
compressors). Used by the tests to produce v3 stores that unfurl did not write itself."""

import json
import os
import struct

import numpy as np

_CRC32C_TABLE = []
for _i in range(256):
    _c = _i
    for _ in range(8):
        _c = (_c >> 1) ^ 0x82F63B78 if _c & 1 else _c >> 1
    _CRC32C_TABLE.append(_c)


def crc32c(data: bytes) -> int:
    crc = 0xFFFFFFFF
    for b in data:
        crc = _CRC32C_TABLE[(crc ^ b) & 0xFF] ^ (crc >> 8)
    return crc ^ 0xFFFFFFFF


assert crc32c(b"123456789") == 0xE3069283

_DTYPES = {"uint8": "u1", "uint16": "u2", "int16": "i2", "float32": "f4", "float64": "f8"}


def _encode_bytes_to_bytes(codecs, data: bytes) -> bytes:
    import numcodecs
    for c in codecs:
        name, cfg = c["name"], c.get("configuration", {})
        if name == "blosc":
            shuffle = {"noshuffle": 0, "shuffle": 1, "bitshuffle": 2}[cfg.get("shuffle", "noshuffle")]
            data = numcodecs.Blosc(cname=cfg.get("cname", "zstd"), clevel=cfg.get("clevel", 5), shuffle=shuffle,
                                   blocksize=cfg.get("blocksize", 0)).encode(
                np.frombuffer(data, dtype="u%d" % cfg.get("typesize", 1)) if cfg.get("typesize", 1) in (1, 2, 4, 8)
                else data)
            data = bytes(data)
        elif name == "zstd":
            data = bytes(numcodecs.Zstd(level=cfg.get("level", 1)).encode(data))
        elif name == "gzip":
            data = bytes(numcodecs.GZip(level=cfg.get("level", 1)).encode(data))
        elif name == "crc32c":
            data = data + struct.pack("<I", crc32c(data))
        else:
            raise ValueError(name)
    return data


def encode_chunk(codecs, chunk: np.ndarray, dtype: str) -> bytes:
    """Runs a codec chain (array->array, array->bytes, bytes->bytes) on one chunk."""
    a = chunk
    i = 0
    while codecs[i]["name"] == "transpose":
        a = np.transpose(a, codecs[i]["configuration"]["order"])
        i += 1
    bytes_codec = codecs[i]
    assert bytes_codec["name"] == "bytes", bytes_codec
    endian = bytes_codec.get("configuration", {}).get("endian", "little")
    np_dtype = np.dtype(("<" if endian == "little" else ">") + _DTYPES[dtype])
    raw = np.ascontiguousarray(a).astype(np_dtype).tobytes(order="C")
    return _encode_bytes_to_bytes(codecs[i + 1:], raw)


def _key(encoding, sep, coords):
    parts = [str(c) for c in coords]
    if encoding == "default":
        return sep.join(["c"] + parts)
    return sep.join(parts)


def write_array(root, data, chunk_shape, dtype, codecs, fill_value=0, key_encoding="default", separator="/",
                sharding=None, dimension_names=None, skip_chunks=(), attributes=None):
    """Writes a v3 array at `root`. sharding: dict(chunk_shape=inner, codecs=[...], index_codecs=[...],
    index_location="end"|"start"); then chunk_shape is the shard shape. skip_chunks: grid
    coordinates (tuples) not written (read back as the fill value)."""
    os.makedirs(root, exist_ok=True)
    array_codecs = codecs
    if sharding is not None:
        array_codecs = [{"name": "sharding_indexed", "configuration": sharding}]
    meta = {
        "zarr_format": 3, "node_type": "array", "shape": list(data.shape), "data_type": dtype,
        "chunk_grid": {"name": "regular", "configuration": {"chunk_shape": list(chunk_shape)}},
        "chunk_key_encoding": {"name": key_encoding, "configuration": {"separator": separator}},
        "fill_value": fill_value, "codecs": array_codecs, "attributes": attributes or {},
    }
    if dimension_names is not None:
        meta["dimension_names"] = dimension_names
    with open(os.path.join(root, "zarr.json"), "w") as f:
        json.dump(meta, f, indent=2)
    grid = [-(-s // c) for s, c in zip(data.shape, chunk_shape)]
    for coords in np.ndindex(*grid):
        if tuple(coords) in skip_chunks:
            continue
        # Edge chunks are stored whole, padded with the fill value.
        chunk = np.full(chunk_shape, fill_value, dtype=_DTYPES[dtype])
        sl = tuple(slice(c * n, min((c + 1) * n, s)) for c, n, s in zip(coords, chunk_shape, data.shape))
        part = data[sl]
        chunk[tuple(slice(0, p) for p in part.shape)] = part
        if sharding is None:
            blob = encode_chunk(codecs, chunk, dtype)
        else:
            blob = encode_shard(chunk, dtype, sharding, fill_value)
        path = os.path.join(root, *_key(key_encoding, separator, coords).split("/"))
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "wb") as f:
            f.write(blob)


def encode_shard(shard, dtype, cfg, fill_value):
    """Binary shard format: inner chunks (C order of their grid) + the index of (offset, nbytes)
    uint64 pairs, 2^64-1 for an empty inner chunk, encoded by index_codecs, at start or end."""
    inner = cfg["chunk_shape"]
    per = [s // i for s, i in zip(shard.shape, inner)]
    index_codecs = cfg.get("index_codecs", [{"name": "bytes", "configuration": {"endian": "little"}}, {"name": "crc32c"}])
    crc = any(c["name"] == "crc32c" for c in index_codecs)
    index_size = 16 * int(np.prod(per)) + (4 if crc else 0)
    at_start = cfg.get("index_location", "end") == "start"
    blobs, entries = [], []
    offset = index_size if at_start else 0
    for coords in np.ndindex(*per):
        sl = tuple(slice(c * n, (c + 1) * n) for c, n in zip(coords, inner))
        chunk = shard[sl]
        if np.all(chunk == fill_value):
            entries.append((2**64 - 1, 2**64 - 1))
            continue
        b = encode_chunk(cfg["codecs"], chunk, dtype)
        entries.append((offset, len(b)))
        blobs.append(b)
        offset += len(b)
    endian = "<"
    for c in index_codecs:
        if c["name"] == "bytes" and c.get("configuration", {}).get("endian") == "big":
            endian = ">"
    index = b"".join(struct.pack(endian + "QQ", o, n) for o, n in entries)
    if crc:
        index += struct.pack("<I", crc32c(index))
    body = b"".join(blobs)
    return index + body if at_start else body + index


def write_group(root, attributes):
    os.makedirs(root, exist_ok=True)
    with open(os.path.join(root, "zarr.json"), "w") as f:
        json.dump({"zarr_format": 3, "node_type": "group", "attributes": attributes}, f, indent=2)
