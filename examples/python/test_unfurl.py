"""Tests of the ctypes client (run by ctest with the system python3; UNFURL_LIBRARY names the library).

A plane at z = 10 over [5, 25] x [5, 20] in a volume whose value is 100 + z + x / 2: its flattening
is an isometry (L2 = 1), and every pixel of an intersection render reads 110 + x / 2 at its surface
point, so neighbouring pixels differ by 1 / (2 * scale).
"""

import math
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import unfurl  # noqa: E402


def plane(z=10.0, nx=20, ny=15):
    positions = [(5.0 + i, 5.0 + j, z) for j in range(ny + 1) for i in range(nx + 1)]
    faces = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            faces += [(a, a + 1, a + nx + 2), (a, a + nx + 2, a + nx + 1)]
    return positions, faces


def field_volume(ctx):
    nx, ny, nz = 40, 30, 24
    values = [100.0 + z + 0.5 * x for z in range(nz) for y in range(ny) for x in range(nx)]
    return ctx.create_volume((nx, ny, nz), values)


class ClientTest(unittest.TestCase):
    def test_version_is_major_minor_patch(self):
        parts = unfurl.version().split(".")
        self.assertEqual(len(parts), 3)
        self.assertTrue(all(p.isdigit() for p in parts))

    def test_flattens_a_mesh_reads_the_metrics_and_renders_a_region_into_a_buffer(self):
        ctx = unfurl.Context(threads=2)
        self.assertEqual(ctx.threads, 2)
        mesh = ctx.create_mesh(*plane())
        self.assertEqual(mesh.counts, (21 * 16, 20 * 15 * 2))
        self.assertEqual(mesh.diagnose()["verdict"], "disk")
        uv = mesh.flatten(method=unfurl.FLATTEN_LSCM)
        info = uv.info()
        self.assertEqual(info["used_method"], "lscm")
        self.assertAlmostEqual(info["uv_max"][0] - info["uv_min"][0], 20.0, places=6)
        self.assertAlmostEqual(info["uv_max"][1] - info["uv_min"][1], 15.0, places=6)
        metrics = uv.metrics()
        self.assertAlmostEqual(metrics["l2"], 1.0, places=9)
        self.assertAlmostEqual(metrics["linf"], 1.0, places=9)
        self.assertEqual(metrics["flips"], 0)
        face_l2 = uv.face_metric(unfurl.FACE_L2)
        self.assertEqual(len(face_l2), 600)
        self.assertTrue(all(abs(v - 1.0) < 1e-9 for v in face_l2))

        volume = field_volume(ctx)
        options = dict(method=unfurl.RENDER_INTERSECTION, scale=2.0, tile_size=16)
        grid = volume.render_grid(uv, **options)
        width = math.ceil((info["uv_max"][0] - info["uv_min"][0]) * 2.0)  # 40 (41 if LSCM's box is a hair over 20)
        height = math.ceil((info["uv_max"][1] - info["uv_min"][1]) * 2.0)
        self.assertEqual((grid["width"], grid["height"]), (width, height))
        region = (5, 4, 20, 10)
        values, mask, rinfo = volume.render_region(uv, region, **options)
        self.assertEqual(len(values), 200)
        self.assertEqual(bytes(mask), bytes([1]) * 200)
        self.assertEqual(rinfo["covered_pixels"], 200)
        for y in range(10):
            row = values[20 * y:20 * y + 20]
            for v in row:
                self.assertTrue(110.0 + 2.5 < v < 110.0 + 12.5, v)
            for a, b in zip(row, row[1:]):
                self.assertAlmostEqual(abs(b - a), 0.25, places=3)  # x changes by 1/2 voxel per pixel
        # The region is the same pixels as the whole image.
        whole, _, _ = volume.render_region(uv, None, **options)
        for y in range(10):
            start = width * (y + 4) + 5
            self.assertEqual(list(values[20 * y:20 * y + 20]), list(whole[start:start + 20]))

    def test_array_fields_are_plain_lists_and_numpy_arrays_go_both_ways_without_copies(self):
        ctx = unfurl.Context(threads=1)
        uv = ctx.create_mesh(*plane()).flatten(method=unfurl.FLATTEN_LSCM)
        info = uv.info()
        self.assertIsInstance(info["uv_min"], list)  # not a ctypes array
        self.assertIsInstance(info["uv_max"], list)
        volume = field_volume(ctx)
        values, mask, rinfo = volume.render_region(uv, (0, 0, 8, 4), method=unfurl.RENDER_INTERSECTION)
        self.assertFalse(any(type(v).__module__ == "ctypes" for v in rinfo.values()))
        try:
            import numpy
        except ImportError:
            self.assertIsInstance(values, list)
            self.assertIsInstance(mask, bytes)
            print("numpy is not importable: the NumPy paths were not exercised")
            return
        self.assertIsInstance(values, numpy.ndarray)
        self.assertEqual(values.dtype, numpy.float32)
        self.assertEqual(values.shape, (32,))
        self.assertEqual(mask.dtype, numpy.uint8)
        # A NumPy volume and mesh go in without a copy and give the same render as lists.
        dims = (40, 30, 12)
        grid = numpy.fromfunction(lambda z, y, x: 100.0 + x + 0.5 * y + 0.25 * z, dims[::-1], dtype=numpy.float32)
        from_numpy = ctx.create_volume(dims, grid)
        from_list = ctx.create_volume(dims, grid.ravel().tolist())
        positions, faces = plane()
        mesh = ctx.create_mesh(numpy.asarray(positions, dtype=numpy.float64), numpy.asarray(faces, dtype=numpy.uint32))
        flat = mesh.flatten(method=unfurl.FLATTEN_LSCM)
        a, _, _ = from_numpy.render_region(flat, (0, 0, 8, 4), method=unfurl.RENDER_INTERSECTION)
        b, _, _ = from_list.render_region(flat, (0, 0, 8, 4), method=unfurl.RENDER_INTERSECTION)
        self.assertEqual(a.tolist(), b.tolist())

    def test_failures_raise_with_the_status_and_the_libraries_message(self):
        ctx = unfurl.Context(threads=1)
        missing = os.path.join(tempfile.gettempdir(), "unfurl-python-test-missing.obj")
        with self.assertRaises(unfurl.UnfurlError) as e:
            ctx.load_mesh(missing)
        self.assertEqual(e.exception.status, unfurl.STATUS_IO)
        self.assertIn(missing, e.exception.message)
        mesh = ctx.create_mesh(*plane())
        uv = mesh.flatten(method=unfurl.FLATTEN_ABFPP)
        volume = field_volume(ctx)
        grid = volume.render_grid(uv)
        with self.assertRaises(unfurl.UnfurlError) as e:
            volume.render_region(uv, (grid["width"] - 5, 0, 10, 4))
        self.assertEqual(e.exception.status, unfurl.STATUS_INVALID_ARGUMENT)
        self.assertIn("not inside the %d x %d pixel image" % (grid["width"], grid["height"]), e.exception.message)
        with self.assertRaises(unfurl.UnfurlError) as e:
            ctx.create_mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 1)], [(0, 1, 2), (0, 2, 3), (0, 1, 3), (1, 2, 3)]).flatten()
        self.assertEqual(e.exception.status, unfurl.STATUS_TOPOLOGY)

    def test_cancel_from_the_progress_callback_leaves_no_file(self):
        stages = []

        def progress(fraction, stage):
            stages.append(stage)
            return False

        ctx = unfurl.Context(threads=2)
        mesh = ctx.create_mesh(*plane())
        uv = mesh.flatten(method=unfurl.FLATTEN_LSCM)
        volume = field_volume(ctx)
        ctx.set_progress(progress)
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "out.tif")
            with self.assertRaises(unfurl.UnfurlError) as e:
                volume.render_to_file(uv, path, tile_size=16)
            self.assertEqual(e.exception.status, unfurl.STATUS_CANCELLED)
            self.assertEqual(os.listdir(folder), [])
            self.assertEqual(len(stages), 1)
            self.assertTrue(stages[0].startswith("render"), stages[0])
            ctx.set_progress(None)
            info = volume.render_to_file(uv, path, tile_size=16, sample_type=unfurl.SAMPLE_FLOAT32)
            self.assertEqual(os.listdir(folder), ["out.tif"])
            self.assertEqual(info["covered_pixels"], 300)


if __name__ == "__main__":
    unittest.main(verbosity=2)
