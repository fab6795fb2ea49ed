#!/usr/bin/env python3
"""Writes the malformed-input corpus tests/data/malformed/ (the output is committed; run again
after changing a case). Every case is a small file (or folder) that a reader must refuse with a
message naming the file and the problem, quickly and without allocating what a header claims.
The expectations (subcommand, exit code, message fragments) are in manifest.tsv, which this
script writes too; tests/apps/malformed_inputs_test.cpp runs the CLI on every line.

Usage: tests/data/malformed/make_malformed.py   (writes beside itself)
"""

import gzip
import os
import shutil
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
CASES = []  # (path, kind, exit code, fragments, what it is)


def case(path, kind, code, fragments, what):
    CASES.append((path, kind, code, fragments, what))


def write(path, data):
    full = os.path.join(HERE, path)
    os.makedirs(os.path.dirname(full), exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(full, "wb") as f:
        f.write(data)


# --- a minimal TIFF writer (classic, little endian, one strip) -------------------------------------

def tiff(width, height, bits, fmt, data, samples=1, strip_bytes=None, extra=()):
    """fmt: 1 uint, 2 int, 3 float. `data` are the strip's bytes; strip_bytes overrides the
    declared StripByteCounts (a lying header)."""
    entries = [
        (256, 4, 1, width), (257, 4, 1, height), (258, 3, 1, bits), (259, 3, 1, 1), (262, 3, 1, 1),
        (273, 4, 1, 0), (277, 3, 1, samples), (278, 4, 1, height),
        (279, 4, 1, len(data) if strip_bytes is None else strip_bytes), (339, 3, 1, fmt),
    ] + list(extra)
    entries.sort()
    ifd_size = 2 + 12 * len(entries) + 4
    data_offset = 8 + ifd_size
    out = bytearray(b"II*\x00" + struct.pack("<I", 8))
    out += struct.pack("<H", len(entries))
    for tag, typ, count, value in entries:
        if tag == 273:
            value = data_offset
        if typ == 3:
            out += struct.pack("<HHIHH", tag, typ, count, value, 0)
        else:
            out += struct.pack("<HHII", tag, typ, count, value)
    out += struct.pack("<I", 0)
    out += data
    return bytes(out)


def floats(values):
    return struct.pack("<%df" % len(values), *values)


def grid_planes(w, h, step=1.0, z0=10.0):
    xs, ys, zs = [], [], []
    for r in range(h):
        for c in range(w):
            xs.append(c * step)
            ys.append(r * step)
            zs.append(z0 + 0.1 * c)
    return xs, ys, zs


def tifxyz(folder, meta, xs, ys, zs, w, h, hy=None, skip=(), mask=None):
    if meta is not None:
        write(folder + "/meta.json", meta)
    planes = {"x.tif": (xs, w, h), "y.tif": (ys, w, hy or h), "z.tif": (zs, w, h)}
    for name, (values, pw, ph) in planes.items():
        if name in skip:
            continue
        write(folder + "/" + name, tiff(pw, ph, 32, 3, floats(values[: pw * ph])))
    if mask is not None:
        write(folder + "/mask.tif", mask)


META = '{"format": "tifxyz", "type": "seg", "uuid": "case", "scale": [1.0, 1.0]}\n'


def meshes():
    tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
    write("obj/empty.obj", "")
    case("obj/empty.obj", "mesh", 3, ["file is empty"], "an empty file")
    write("obj/truncated_vertex.obj", "v 0 0 0\nv 1 0 0\nv 0 1\nf 1 2 3\n")
    case("obj/truncated_vertex.obj", "mesh", 3, ["line 3", "vertex needs 3 coordinates"], "a vertex cut short")
    write("obj/nan_vertex.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    case("obj/nan_vertex.obj", "mesh", 3, ["line 2", "non-finite"], "a NaN coordinate")
    write("obj/index_out_of_range.obj", tri + "f 1 2 9\n")
    case("obj/index_out_of_range.obj", "mesh", 3, ["line 4", "vertex 9", "3 vertices"], "a face past the last vertex")
    write("obj/index_zero.obj", tri + "f 0 1 2\n")
    case("obj/index_zero.obj", "mesh", 3, ["line 4", "index 0"], "OBJ indices start at 1")
    write("obj/relative_before_first.obj", tri + "f -1 -2 -4\n")
    case("obj/relative_before_first.obj", "mesh", 3, ["line 4", "before the first"], "a relative index too far back")
    write("obj/huge_index.obj", tri + "f 1 2 99999999999\n")
    case("obj/huge_index.obj", "mesh", 3, ["line 4", "too large"], "an index beyond 32 bits")
    write("obj/no_faces.obj", tri + "vn 0 0 1\n")
    case("obj/no_faces.obj", "mesh", 3, ["without any face"], "vertices but no face")
    write("obj/binary_garbage.obj", bytes(range(256)) * 4)
    case("obj/binary_garbage.obj", "mesh", 3, ["line 1"], "binary bytes named .obj")

    ply_head = "ply\nformat %s 1.0\nelement vertex %s\nproperty float x\nproperty float y\nproperty float z\n" \
               "element face %s\nproperty list uchar int vertex_indices\nend_header\n"
    write("ply/huge_vertex_count.ply", ply_head % ("binary_little_endian", "1000000000000", "1") + "\0" * 64)
    case("ply/huge_vertex_count.ply", "mesh", 3, ["1000000000000"], "a header claiming 10^12 vertices")
    body = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B3i", 3, 0, 1, 2)
    write("ply/truncated_binary.ply", (ply_head % ("binary_little_endian", "3", "1")).encode() + body[:30])
    case("ply/truncated_binary.ply", "mesh", 3, ["3 entries", "only 30 bytes follow"], "binary data cut in a vertex")
    write("ply/face_index_out_of_range.ply", ply_head % ("ascii", "3", "1") + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    case("ply/face_index_out_of_range.ply", "mesh", 3, ["7", "3 vertices"], "a face past the last vertex")
    write("ply/nan_ascii.ply", ply_head % ("ascii", "3", "1") + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n")
    case("ply/nan_ascii.ply", "mesh", 3, ["non-finite"], "a NaN coordinate")
    write("ply/no_end_header.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n")
    case("ply/no_end_header.ply", "mesh", 3, ["end_header"], "a header that never ends")
    write("ply/huge_list_length.ply", (ply_head % ("binary_little_endian", "3", "1")).replace(
        "list uchar int", "list uint int").encode() + body[:36] + struct.pack("<I", 0xFFFFFFFF) + b"\0" * 12)
    case("ply/huge_list_length.ply", "mesh", 3, ["4294967295"], "a face list claiming 2^32 - 1 corners")

    write("off/lying_counts.off", "OFF\n10 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    case("off/lying_counts.off", "mesh", 3, ["10 vertices"], "a header that says 10 vertices for 3")
    write("off/huge_counts.off", "OFF\n1000000000000 1000000000000 0\n0 0 0\n")
    case("off/huge_counts.off", "mesh", 3, ["1000000000000", "truncated"], "a header claiming 10^12 vertices")
    write("off/negative_index.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n")
    case("off/negative_index.off", "mesh", 3, ["line 6"], "a negative vertex index")
    write("off/inf_vertex.off", "OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n")
    case("off/inf_vertex.off", "mesh", 3, ["line 4", "non-finite"], "an infinite coordinate")

    tri_bin = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    write("stl/truncated_binary.stl", b"\0" * 80 + struct.pack("<I", 1000) + tri_bin * 2)
    case("stl/truncated_binary.stl", "mesh", 3, ["1000 triangles"], "a count of 1000 triangles for 2")
    write("stl/huge_triangle_count.stl", b"\0" * 80 + struct.pack("<I", 0xFFFFFFFF))
    case("stl/huge_triangle_count.stl", "mesh", 3, ["4294967295"], "a count of 2^32 - 1 triangles, no data")
    nan = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, float("nan"), 0, 0, 0, 1, 0, 0)
    write("stl/nan_binary.stl", b"\0" * 80 + struct.pack("<I", 1) + nan)
    case("stl/nan_binary.stl", "mesh", 3, ["non-finite"], "a NaN corner")
    write("stl/ascii_unterminated.stl", "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n")
    case("stl/ascii_unterminated.stl", "mesh", 3, ["line"], "an ascii facet cut short")


def surfaces():
    xs, ys, zs = grid_planes(4, 3)
    tifxyz("tifxyz/mismatched_grid", META, xs, ys, zs, 4, 3, hy=2)
    case("tifxyz/mismatched_grid", "mesh", 3, ["y.tif", "4 x 2", "4 x 3"], "y.tif smaller than x.tif")
    # A scale the grid contradicts is only a warning (issue 16); a zero scale stays an error.
    tifxyz("tifxyz/zero_scale", META.replace("[1.0, 1.0]", "[0.0, 1.0]"), xs, ys, zs, 4, 3)
    case("tifxyz/zero_scale", "mesh", 3, ["meta.json", "scale"], "scale 0 along columns")
    nx = list(xs)
    nx[5] = float("nan")
    tifxyz("tifxyz/nan_coordinates", META, nx, ys, zs, 4, 3)
    case("tifxyz/nan_coordinates", "mesh", 3, ["x.tif", "NaN"], "a NaN cell")
    tifxyz("tifxyz/missing_z", META, xs, ys, zs, 4, 3, skip=("z.tif",))
    case("tifxyz/missing_z", "mesh", 4, ["z.tif", "no such file"], "no z.tif")
    write("tifxyz/zero_size/meta.json", META)
    for name in ("x.tif", "y.tif", "z.tif"):
        write("tifxyz/zero_size/" + name, tiff(0, 3, 32, 3, b""))
    case("tifxyz/zero_size", "mesh", 3, ["x.tif"], "0-pixel-wide TIFFs")
    tifxyz("tifxyz/bad_meta_json", '{"format": "tifxyz", "scale": [1, 1]', xs, ys, zs, 4, 3)
    case("tifxyz/bad_meta_json", "mesh", 3, ["meta.json", "not valid JSON"], "truncated JSON")
    tifxyz("tifxyz/mask_wrong_size", META, xs, ys, zs, 4, 3, mask=tiff(3, 3, 8, 1, b"\xff" * 9))
    case("tifxyz/mask_wrong_size", "mesh", 3, ["mask.tif", "3 x 3"], "a mask of another size")
    hx, hy_, hz = grid_planes(4, 3, step=1e6)
    tifxyz("tifxyz/huge_scale", META.replace("[1.0, 1.0]", "[1e-06, 1e-06]"), hx, hy_, hz, 4, 3)
    case("tifxyz/huge_scale", "render", 3, ["3000001 x 2000001", "exceeds the limit"],
         "a consistent scale of 1e-6 cells per voxel: a 3e6 x 2e6-pixel (12 TB) render")
    big = 30000  # 9 x 10^8 cells (21.6 GB as points), below the 2^30-cell limit: the data must be checked
    write("tifxyz/huge_grid/meta.json", META)
    for name in ("x.tif", "y.tif", "z.tif"):
        write("tifxyz/huge_grid/" + name, tiff(big, big, 32, 3, b"\0" * 64, strip_bytes=big * big * 4))
    case("tifxyz/huge_grid", "mesh", 3, ["x.tif", "30000 x 30000"], "TIFFs declaring 9 x 10^8 cells in 64 bytes")


def volumes():
    head = "NRRD0004\ntype: %s\ndimension: 3\nsizes: %s\nencoding: %s\n%s\n"
    write("nrrd/truncated_raw.nrrd", (head % ("uint16", "8 8 4", "raw", "endian: little\n")).encode() + b"\1" * 100)
    case("nrrd/truncated_raw.nrrd", "volume", 4, ["truncated"], "raw data cut short")
    write("nrrd/huge_sizes.nrrd", head % ("uint8", "100000 100000 100000", "raw", ""))
    case("nrrd/huge_sizes.nrrd", "volume", 3, ["100000 x 100000 x 100000"], "10^15 voxels declared")
    small = gzip.compress(b"\0" * 64, mtime=0)
    write("nrrd/lying_gzip.nrrd", (head % ("uint16", "20000 20000 50", "gzip", "endian: little\n")).encode() + small)
    case("nrrd/lying_gzip.nrrd", "volume", 4, ["40000000000 bytes", "compressed bytes can hold at most"], "gzip data of 64 bytes for 40 GB declared")
    write("nrrd/zero_size.nrrd", head % ("uint8", "0 4 4", "raw", ""))
    case("nrrd/zero_size.nrrd", "volume", 3, ["sizes"], "an axis of size 0")
    write("nrrd/unknown_encoding.nrrd", head % ("uint8", "2 2 2", "bzip2", "") + "x" * 8)
    case("nrrd/unknown_encoding.nrrd", "volume", 3, ["bzip2"], "an encoding unfurl does not read")
    write("nrrd/missing_data_file.nhdr", head % ("uint8", "2 2 2", "raw", "data file: nowhere.raw\n"))
    case("nrrd/missing_data_file.nhdr", "volume", 4, ["nowhere.raw"], "a detached data file that is missing")
    write("nrrd/not_nrrd.nrrd", "PK\x03\x04 this is a zip file\n")
    case("nrrd/not_nrrd.nrrd", "volume", 3, ["NRRD"], "no NRRD magic")

    mhd = "ObjectType = Image\nNDims = 3\nDimSize = %s\nElementType = %s\nElementDataFile = %s\n"
    write("metaimage/huge_dims.mha", mhd % ("4000000 4000000 4000000", "MET_UCHAR", "LOCAL"))
    case("metaimage/huge_dims.mha", "volume", 3, ["4000000 x 4000000 x 4000000"], "6.4 x 10^19 voxels declared")
    write("metaimage/truncated.mha", (mhd % ("8 8 8", "MET_SHORT", "LOCAL")).encode() + b"\0" * 10)
    case("metaimage/truncated.mha", "volume", 4, ["truncated"], "local data cut short")
    write("metaimage/bad_element_type.mha", (mhd % ("2 2 2", "MET_COMPLEX", "LOCAL")).encode() + b"\0" * 8)
    case("metaimage/bad_element_type.mha", "volume", 3, ["MET_COMPLEX"], "an element type unfurl does not read")
    write("metaimage/negative_dims.mhd", mhd % ("4 -4 4", "MET_UCHAR", "data.raw"))
    case("metaimage/negative_dims.mhd", "volume", 3, ["DimSize"], "a negative size")

    pixels = bytes(range(12))
    write("tiff/truncated.tif", tiff(4, 3, 8, 1, pixels[:5], strip_bytes=12))
    case("tiff/truncated.tif", "volume", 4, ["strip 0", "past the end of the file"], "a strip cut short")
    write("tiff/zero_width.tif", tiff(0, 3, 8, 1, b""))
    case("tiff/zero_width.tif", "volume", 4, ["scanline size is zero"], "a 0-pixel-wide image")
    write("tiff/huge_declared.tif", tiff(40000, 40000, 16, 1, b"\0" * 64, strip_bytes=40000 * 40000 * 2))
    case("tiff/huge_declared.tif", "volume", 4, ["40000 x 40000", "past the end of the file"],
         "a 40000 x 40000 uint16 slice (3.2 GB) declared in a 200-byte file")
    write("tiff/rgb.tif", tiff(2, 2, 8, 1, b"\0" * 12, samples=3))
    case("tiff/rgb.tif", "volume", 3, ["3 samples per pixel"], "colour instead of greyscale")
    write("tiff/not_a_tiff.tif", "II*\x00garbage")
    case("tiff/not_a_tiff.tif", "volume", 4, ["not a readable TIFF"], "a TIFF magic and nothing else")
    good = tiff(4, 3, 8, 1, pixels)
    write("tiff/stack_gap/slice_0000.tif", good)
    write("tiff/stack_gap/slice_0002.tif", good)
    case("tiff/stack_gap", "volume", 3, ["missing slice 1"], "a slice missing from a stack")
    write("tiff/stack_sizes/slice_0000.tif", good)
    write("tiff/stack_sizes/slice_0001.tif", tiff(3, 3, 8, 1, pixels[:9]))
    case("tiff/stack_sizes", "volume-data", 3, ["slice_0001.tif", "3 x 3"], "slices of different sizes")


def vdb_topology_offset(data):
    """The byte offset of the first grid's topology in a .vdb written by unfurl ingest: the walk
    of volume/src/vdb_layout.cpp, cut down to what that file holds."""
    def u32(at):
        return struct.unpack_from("<I", data, at)[0]
    pos = 8 + 4 + 8 + 1 + 36  # magic, format, library version, offsets flag, UUID
    pos += 4  # the file metadata map (empty)
    pos += 4  # the grid count
    for _ in range(3):  # unique name, type, instance parent
        pos += 4 + u32(pos)
    grid_pos = struct.unpack_from("<q", data, pos)[0]
    pos = grid_pos + 4  # the compression flags
    count = u32(pos)
    pos += 4
    for _ in range(count):
        pos += 4 + u32(pos)  # name
        pos += 4 + u32(pos)  # type
        pos += 4 + u32(pos)  # value
    map_type = data[pos + 4:pos + 4 + u32(pos)].decode()
    pos += 4 + u32(pos)  # the transform's map type, then its data
    return pos + {"UniformScaleMap": 120, "UniformScaleTranslateMap": 144, "AffineMap": 128}[map_type]


def vdbs():
    with open(os.path.join(HERE, "..", "..", "..", "fuzz", "corpus", "capi_volume", "small.vdb"), "rb") as f:
        good = f.read()
    write("vdb/truncated.vdb", good[:400])
    case("vdb/truncated.vdb", "vdb", 3, ["out of order or past the end of the file"], "a .vdb cut short")
    name = good.index(b"\x05\x00\x00\x00class")
    write("vdb/huge_metadata_string.vdb", good[:name] + struct.pack("<I", 0x7fffffff) + good[name + 4:])
    case("vdb/huge_metadata_string.vdb", "vdb", 3, ["a metadata name", "2147483647 bytes"],
         "a metadata name declaring 2 GB (OpenVDB would allocate it)")
    children = vdb_topology_offset(good) + 12  # after the buffer count, background and tile count
    write("vdb/root_children.vdb", good[:children] + struct.pack("<I", 10**9) + good[children + 4:])
    case("vdb/root_children.vdb", "vdb", 3, ["root child", "past the end of the grid's topology"],
         "a root claiming 10^9 children (OpenVDB would allocate a node for each)")
    write("vdb/not_vdb.vdb", "just some text, long enough for a header\n")
    case("vdb/not_vdb.vdb", "vdb", 3, ["not an OpenVDB file"], "a .vdb without the magic number")


def maps():
    head = "width: %s\nheight: %s\ndim: 6\nordered: true\ntype: double\nversion: 1\n<>\n"
    px = struct.pack("<6d", 1, 1, 1, 0, 0, 1)
    write("ppm/truncated.ppm", (head % (2, 2)).encode() + px * 3)
    case("ppm/truncated.ppm", "ppm", 4, ["truncated"], "3 of 4 pixels")
    write("ppm/huge_dims.ppm", (head % (16000000, 16000000)).encode() + px)
    case("ppm/huge_dims.ppm", "ppm", 4, ["16000000"], "a 16M x 16M map declared in one pixel")
    write("ppm/nan_value.ppm", (head % (1, 1)).encode() + struct.pack("<6d", 1, float("nan"), 1, 0, 0, 1))
    case("ppm/nan_value.ppm", "ppm", 3, ["pixel (0, 0)"], "a NaN coordinate")
    write("ppm/no_separator.ppm", "width: 1\nheight: 1\ndim: 6\nordered: true\ntype: double\nversion: 1\n")
    case("ppm/no_separator.ppm", "ppm", 3, ["<>"], "a header without its end line")
    write("ppm/zero_width.ppm", (head % (0, 4)).encode())
    case("ppm/zero_width.ppm", "ppm", 3, ["width"], "a map 0 pixels wide")


def main():
    for sub in ("obj", "ply", "off", "stl", "tifxyz", "nrrd", "metaimage", "tiff", "vdb", "ppm"):
        shutil.rmtree(os.path.join(HERE, sub), ignore_errors=True)
    meshes()
    surfaces()
    volumes()
    vdbs()
    maps()
    with open(os.path.join(HERE, "manifest.tsv"), "w") as f:
        f.write("# Written by make_malformed.py. One case per line, tab-separated:\n"
                "# path (relative to this folder)  kind (mesh: info + flatten; volume: info + ingest; volume-data:\n"
                "#   ingest only, the problem is in data info does not read; vdb: info + render with it; ppm: ppm\n"
                "#   import; render: render --flatten abfpp, the message names the output)\n"
                "# exit code  message fragments (|-separated; the path is always expected too)  what it is\n")
        for path, kind, code, fragments, what in CASES:
            f.write("%s\t%s\t%d\t%s\t%s\n" % (path, kind, code, "|".join(fragments), what))
    print("%d cases written to %s" % (len(CASES), HERE))


if __name__ == "__main__":
    main()
