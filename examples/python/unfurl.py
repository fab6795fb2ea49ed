"""unfurl: a small ctypes client of the unfurl C API (libunfurl.so, unfurl/unfurl.h).

No third-party packages needed: arrays go in as Python sequences (or anything ctypes accepts) and
come out as plain Python lists; when NumPy is importable, NumPy arrays are accepted without copies
(float64 / float32 / uint32, C-contiguous) and render_region returns NumPy arrays viewing its
buffers (no copy).
The library is found through $UNFURL_LIBRARY (a path), else ctypes.util.find_library("unfurl"),
else "libunfurl.so.0" on the loader's path.

    import unfurl
    ctx = unfurl.Context(threads=2)
    mesh = ctx.load_mesh("segment.obj")
    uv = mesh.flatten(method=unfurl.FLATTEN_ABFPP)  # oriented as the CLI: slice 0 at the top
    print(uv.metrics()["l2"])
    volume = ctx.open_volume("volume.vdb")
    values, mask, info = volume.render_region(uv, (0, 0, 256, 256), radius=4.0)

Every failing call raises UnfurlError with the C status code and the library's message. Handles are
released when their Python objects are collected (or on close()).
"""

import ctypes
import ctypes.util
import os

try:  # optional: zero-copy arrays in and out
    import numpy as _np
except ImportError:  # pragma: no cover - NumPy is optional
    _np = None

# Status codes (unfurl_status_t; append-only).
STATUS_OK = 0
STATUS_INVALID_ARGUMENT = 1
STATUS_INVALID_INPUT = 2
STATUS_TOPOLOGY = 3
STATUS_SOLVER = 4
STATUS_IO = 5
STATUS_OUT_OF_MEMORY = 6
STATUS_CANCELLED = 7
STATUS_INTERNAL = 8
STATUS_BUFFER_TOO_SMALL = 9
STATUS_UNSUPPORTED = 10

LOG_DEBUG, LOG_INFO, LOG_WARNING, LOG_ERROR, LOG_OFF = range(5)
INTERPOLATION_NEAREST, INTERPOLATION_TRILINEAR, INTERPOLATION_TRICUBIC = range(3)
SPACE_INDEX, SPACE_WORLD = range(2)
FLATTEN_ABF, FLATTEN_ABFPP, FLATTEN_LSCM, FLATTEN_MM, FLATTEN_ISOMETRIC = range(5)
UP_NONE, UP_POS_X, UP_NEG_X, UP_POS_Y, UP_NEG_Y, UP_POS_Z, UP_NEG_Z = range(7)  # flatten(up_axis=...)
FLIP_NONE, FLIP_HORIZONTAL, FLIP_VERTICAL = range(3)  # flatten(flip=...)
FACE_L2, FACE_LINF, FACE_AREA_ERROR, FACE_ANGLE_ERROR_DEG, FACE_AREA_RATIO = range(5)
RENDER_INTERSECTION, RENDER_COMPOSITE, RENDER_LAYERS = range(3)
FILTER_MAX, FILTER_MIN, FILTER_MEAN, FILTER_MEDIAN, FILTER_TRIMMED_MEAN, FILTER_INTEGRAL = range(6)
SAMPLE_DEFAULT, SAMPLE_UINT8, SAMPLE_UINT16, SAMPLE_FLOAT32, SAMPLE_HALF = range(5)

_c_size = ctypes.c_size_t
_i32 = ctypes.c_int32
_u64 = ctypes.c_uint64
_dbl = ctypes.c_double
_ptr = ctypes.c_void_p
_str = ctypes.c_char_p

PROGRESS_FN = ctypes.CFUNCTYPE(ctypes.c_int, _ptr, _dbl, _str)
LOG_FN = ctypes.CFUNCTYPE(None, _ptr, _i32, _str)


class UnfurlError(Exception):
    """A failed unfurl call: .status (UNFURL_STATUS_*), .message (the library's words)."""

    def __init__(self, status, message):
        super().__init__("%s: %s" % (_status_string(status), message))
        self.status = status
        self.message = message


# Struct mirrors of unfurl.h (same field order and types).
class _ContextOptions(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("threads", _i32), ("log_level", _i32),
                ("log_callback", LOG_FN), ("log_user", _ptr), ("progress_callback", PROGRESS_FN),
                ("progress_user", _ptr), ("error_callback", _ptr), ("error_user", _ptr)]


class _VolumeCreateOptions(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("voxel_size_um", _dbl), ("threshold", _dbl),
                ("has_threshold", _i32), ("index_min", _i32 * 3), ("background", _dbl), ("source", _str)]


class _SampleOptions(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("space", _i32), ("interpolation", _i32)]


class _FlattenOptions(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("method", _i32), ("fallback_to_lscm", _i32),
                ("orient_consistently", _i32), ("fill_holes", _i32), ("up", _dbl * 3),
                ("align_main_axis", _i32), ("abf_max_iterations", _i32), ("abf_gradient_tolerance", _dbl),
                ("isometric_max_iterations", _i32), ("reserved_", _i32), ("isometric_exponent", _dbl),
                ("component_gap", _dbl), ("up_axis", _i32), ("flip", _i32), ("flip_normals", _i32),
                ("look_along_normals", _i32)]


class _FlattenInfo(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("method", _i32), ("used_method", _i32), ("fell_back", _i32),
                ("converged", _i32), ("iterations", _i32), ("reserved_", _i32), ("components", _u64),
                ("reoriented_faces", _u64), ("gradient_norm", _dbl), ("energy", _dbl), ("seconds", _dbl),
                ("scale", _dbl), ("rotation", _dbl), ("uv_min", _dbl * 2), ("uv_max", _dbl * 2),
                ("fallback_reason", _str), ("up_applied", _i32), ("mirrored", _i32),
                ("orientation_rotation", _dbl)]


class _Metrics(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("scale", _dbl), ("l2", _dbl), ("linf", _dbl), ("f_deg", _dbl),
                ("f_abf", _dbl), ("e", _dbl), ("flips", _u64), ("degenerate", _u64),
                ("angle_error_mean_deg", _dbl), ("angle_error_max_deg", _dbl), ("area_ratio_p1", _dbl),
                ("area_ratio_p50", _dbl), ("area_ratio_p99", _dbl)]


class _RenderOptions(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("method", _i32), ("filter", _i32), ("radius", _dbl),
                ("interval", _dbl), ("layers", _i32), ("direction", _i32), ("offset", _dbl),
                ("interpolation", _i32), ("tile_size", _i32), ("scale", _dbl), ("flat_normals", _i32),
                ("clamp_to_neighbours", _i32), ("neighbour_margin", _dbl), ("neighbours", _ptr),
                ("neighbour_count", _c_size), ("sample_type", _i32), ("tiff_compression", _i32),
                ("exr_compression", _i32), ("reserved_", _i32), ("lo", _dbl), ("hi", _dbl),
                ("preview_path", _str), ("mask_path", _str), ("spacing_path", _str),
                ("spacing_back_path", _str), ("spacing_max_distance", _dbl), ("zarr_levels", _i32),
                ("reserved2_", _i32)]


class _RenderGrid(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("width", _i32), ("height", _i32), ("tile_size", _i32),
                ("tiles_x", _i32), ("tiles_y", _i32), ("layers", _i32), ("scale", _dbl),
                ("uv_min", _dbl * 2), ("uv_max", _dbl * 2)]


class _RenderInfo(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("width", _i32), ("height", _i32), ("covered_pixels", _u64),
                ("samples", _u64), ("spacing_hits", _u64), ("spacing_back_hits", _u64),
                ("min_value", _dbl), ("max_value", _dbl), ("seconds", _dbl)]


class _UnitPlan(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("units", _i32), ("tile_rows_per_unit", _i32), ("width", _i32),
                ("height", _i32), ("tile_size", _i32), ("tiles_x", _i32), ("tiles_y", _i32),
                ("units_complete", _i32)]


class _UnitInfo(ctypes.Structure):
    _fields_ = [("struct_size", _c_size), ("unit", _i32), ("tile_row0", _i32), ("tile_row1", _i32),
                ("skipped", _i32), ("covered_pixels", _u64), ("samples", _u64), ("bytes_fetched", _u64),
                ("min_value", _dbl), ("max_value", _dbl), ("seconds", _dbl)]


class _Region(ctypes.Structure):
    _fields_ = [("x0", _i32), ("y0", _i32), ("width", _i32), ("height", _i32)]


class _MeshDiagnostics(ctypes.Structure):
    _fields_ = ([("struct_size", _c_size)] +
                [(name, _u64) for name in ("vertices", "stored_vertices", "faces", "edges", "components",
                                           "boundary_loops", "longest_boundary_loop")] +
                [("euler_characteristic", ctypes.c_int64), ("genus", ctypes.c_int64)] +
                [(name, _u64) for name in ("non_manifold_edges", "non_manifold_vertices", "inconsistent_edges",
                                           "boundary_edges", "degenerate_faces", "duplicate_faces",
                                           "unreferenced_vertices", "nonfinite_vertices")] +
                [("bbox_min", _dbl * 3), ("bbox_max", _dbl * 3), ("area", _dbl), ("mean_edge_length", _dbl),
                 ("orientable", _i32), ("verdict", _i32)])


def _load():
    path = os.environ.get("UNFURL_LIBRARY") or ctypes.util.find_library("unfurl") or "libunfurl.so.0"
    return ctypes.CDLL(path)


_lib = _load()
_P = ctypes.POINTER


def _declare(name, restype, *argtypes):
    f = getattr(_lib, name)
    f.restype = restype
    f.argtypes = list(argtypes)
    return f


_status_string_fn = _declare("unfurl_status_string", _str, _i32)
_declare("unfurl_version", _str, _P(_i32), _P(_i32), _P(_i32))
_declare("unfurl_last_error", _str, _ptr)
for _kind in ("context", "volume", "mesh", "uvmap"):
    _declare("unfurl_%s_release" % _kind, None, _ptr)
_declare("unfurl_context_options_init", _i32, _P(_ContextOptions), _c_size)
_declare("unfurl_context_create", _i32, _P(_ContextOptions), _P(_ptr))
_declare("unfurl_context_set_progress_callback", _i32, _ptr, PROGRESS_FN, _ptr)
_declare("unfurl_context_get_threads", _i32, _ptr, _P(_i32))
_declare("unfurl_volume_open", _i32, _ptr, _str, _ptr, _P(_ptr))
_declare("unfurl_volume_create_options_init", _i32, _P(_VolumeCreateOptions), _c_size)
_declare("unfurl_volume_create", _i32, _ptr, _P(_i32), _P(ctypes.c_float), _P(_VolumeCreateOptions), _P(_ptr))
_declare("unfurl_sample_options_init", _i32, _P(_SampleOptions), _c_size)
_declare("unfurl_volume_sample", _i32, _ptr, _P(_SampleOptions), _c_size, _P(_dbl), _P(ctypes.c_float))
_declare("unfurl_mesh_load", _i32, _ptr, _str, _ptr, _P(_ptr))
_declare("unfurl_mesh_create", _i32, _ptr, _c_size, _P(_dbl), _c_size, _P(ctypes.c_uint32), _P(_dbl), _P(_ptr))
_declare("unfurl_mesh_get_counts", _i32, _ptr, _P(_c_size), _P(_c_size))
_declare("unfurl_mesh_diagnose", _i32, _ptr, _P(_MeshDiagnostics))
_declare("unfurl_verdict_string", _str, _i32)
_declare("unfurl_flatten_options_init", _i32, _P(_FlattenOptions), _c_size)
_declare("unfurl_flatten", _i32, _ptr, _P(_FlattenOptions), _P(_ptr))
_declare("unfurl_flatten_method_string", _str, _i32)
_declare("unfurl_uvmap_get_info", _i32, _ptr, _P(_FlattenInfo))
_declare("unfurl_uvmap_get_uvs", _i32, _ptr, _P(_P(_dbl)), _P(_c_size))
_declare("unfurl_uvmap_compute_metrics", _i32, _ptr, _P(_Metrics))
_declare("unfurl_uvmap_get_face_metric", _i32, _ptr, _i32, _P(_dbl), _c_size, _P(_c_size))
_declare("unfurl_uvmap_save", _i32, _ptr, _str)
_declare("unfurl_render_options_init", _i32, _P(_RenderOptions), _c_size)
_declare("unfurl_render_get_grid", _i32, _ptr, _P(_RenderOptions), _P(_RenderGrid))
_declare("unfurl_render_to_file", _i32, _ptr, _ptr, _P(_RenderOptions), _str, _P(_RenderInfo))
_declare("unfurl_render_units_begin", _i32, _ptr, _ptr, _P(_RenderOptions), _str, _i32, _P(_UnitPlan))
_declare("unfurl_render_unit", _i32, _ptr, _ptr, _P(_RenderOptions), _str, _i32, _P(_UnitInfo))
_declare("unfurl_render_units_finish", _i32, _ptr, _P(_RenderOptions), _str, _P(_RenderInfo))
_declare("unfurl_render_region", _i32, _ptr, _ptr, _P(_RenderOptions), _P(_Region), _P(ctypes.c_float), _c_size,
         _P(ctypes.c_uint8), _P(_RenderInfo))


def _status_string(status):
    return _status_string_fn(status).decode()


def _path(p):
    return os.fsencode(p)


def version():
    """The library's "major.minor.patch"."""
    return _lib.unfurl_version(None, None, None).decode()


def _plain(value):
    """ctypes arrays (fixed-size struct fields such as uv_min) as plain lists."""
    return list(value) if isinstance(value, ctypes.Array) else value


def _struct_dict(s):
    return {name: _plain(getattr(s, name)) for name, _ in s._fields_ if name not in ("struct_size", "reserved_")}


def _as_c_array(values, ctype, numpy_dtype):
    """A ctypes array over `values`: a NumPy array of the right dtype and layout is used in place (no
    copy), anything else is copied into a new ctypes array."""
    if _np is not None and isinstance(values, _np.ndarray):
        a = values if values.dtype == numpy_dtype and values.flags["C_CONTIGUOUS"] else \
            _np.ascontiguousarray(values, dtype=numpy_dtype)
        return (ctype * a.size).from_buffer(a) if a.flags["WRITEABLE"] else (ctype * a.size)(*a.ravel())
    flat = list(values)
    return (ctype * len(flat))(*flat)


def _options(cls, init, **fields):
    o = cls()
    init(ctypes.byref(o), ctypes.sizeof(o))
    for name, value in fields.items():
        if not hasattr(o, name) or name == "struct_size":
            raise TypeError("%s has no option %r" % (cls.__name__.strip("_"), name))
        if isinstance(getattr(o, name), ctypes.Array):
            getattr(o, name)[:] = value
        elif isinstance(value, str):
            setattr(o, name, value.encode())
        else:
            setattr(o, name, value)
    return o


def _result(cls):
    r = cls()
    r.struct_size = ctypes.sizeof(r)
    return r


class _Handle:
    _kind = None

    def __init__(self, ctx, raw):
        self._ctx = ctx  # keeps the Python context (and its callbacks) alive
        self._raw = raw

    def _check(self, status):
        self._ctx._check(status)

    def close(self):
        if self._raw:
            getattr(_lib, "unfurl_%s_release" % self._kind)(self._raw)
            self._raw = None

    def __del__(self):
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Context(_Handle):
    """Error state, worker threads and the progress callback (return False from it to cancel)."""
    _kind = "context"

    def __init__(self, threads=0, progress=None):
        o = _options(_ContextOptions, _lib.unfurl_context_options_init, threads=threads)
        raw = _ptr()
        status = _lib.unfurl_context_create(ctypes.byref(o), ctypes.byref(raw))
        if status != STATUS_OK:
            raise UnfurlError(status, _lib.unfurl_last_error(None).decode())
        self._ctx = None  # a context is its own (no self-reference: it is freed when the last handle is)
        self._raw = raw
        self._progress = None
        if progress is not None:
            self.set_progress(progress)

    def _check(self, status):
        if status != STATUS_OK:
            raise UnfurlError(status, _lib.unfurl_last_error(self._raw).decode())

    def close(self):
        _Handle.close(self)

    def set_progress(self, callback):
        """callback(fraction, stage) -> bool (False cancels); None removes it."""
        if callback is None:
            self._progress = PROGRESS_FN()
        else:
            self._progress = PROGRESS_FN(lambda user, fraction, stage: 1 if callback(fraction, stage.decode()) else 0)
        self._check(_lib.unfurl_context_set_progress_callback(self._raw, self._progress, None))

    @property
    def threads(self):
        n = _i32()
        self._check(_lib.unfurl_context_get_threads(self._raw, ctypes.byref(n)))
        return n.value

    def open_volume(self, path):
        raw = _ptr()
        self._check(_lib.unfurl_volume_open(self._raw, _path(path), None, ctypes.byref(raw)))
        return Volume(self, raw)

    def create_volume(self, dims, values, voxel_size_um=1.0):
        """A volume from dense values, x fastest: values[x + nx * (y + ny * z)]."""
        nx, ny, nz = dims
        count = values.size if _np is not None and isinstance(values, _np.ndarray) else len(values)
        if count != nx * ny * nz:
            raise ValueError("%d values for %d x %d x %d voxels" % (count, nx, ny, nz))
        data = _as_c_array(values, ctypes.c_float, _np.float32 if _np is not None else None)
        d = (_i32 * 3)(nx, ny, nz)
        o = _options(_VolumeCreateOptions, _lib.unfurl_volume_create_options_init, voxel_size_um=voxel_size_um)
        raw = _ptr()
        self._check(_lib.unfurl_volume_create(self._raw, d, data, ctypes.byref(o), ctypes.byref(raw)))
        return Volume(self, raw)

    def load_mesh(self, path):
        raw = _ptr()
        self._check(_lib.unfurl_mesh_load(self._raw, _path(path), None, ctypes.byref(raw)))
        return Mesh(self, raw)

    def create_mesh(self, positions, faces, uvs=None):
        """positions: (x, y, z) per vertex; faces: (a, b, c) per triangle; uvs: None or (u, v) per vertex."""
        numpy_in = _np is not None and isinstance(positions, _np.ndarray)
        p = _as_c_array(positions if numpy_in else [c for q in positions for c in q], _dbl,
                        _np.float64 if _np is not None else None)
        numpy_in = _np is not None and isinstance(faces, _np.ndarray)
        f = _as_c_array(faces if numpy_in else [i for t in faces for i in t], ctypes.c_uint32,
                        _np.uint32 if _np is not None else None)
        uv = None
        if uvs is not None:
            flat_uv = [c for t in uvs for c in t]
            uv = (_dbl * len(flat_uv))(*flat_uv)
        raw = _ptr()
        self._check(_lib.unfurl_mesh_create(self._raw, len(positions), p, len(faces), f, uv, ctypes.byref(raw)))
        return Mesh(self, raw)


class Volume(_Handle):
    _kind = "volume"

    def sample(self, points, space=SPACE_INDEX, interpolation=INTERPOLATION_TRILINEAR):
        """The values at a list of (x, y, z) points."""
        flat = [c for p in points for c in p]
        pts = (_dbl * len(flat))(*flat)
        out = (ctypes.c_float * len(points))()
        o = _options(_SampleOptions, _lib.unfurl_sample_options_init, space=space, interpolation=interpolation)
        self._check(_lib.unfurl_volume_sample(self._raw, ctypes.byref(o), len(points), pts, out))
        return list(out)

    def render_grid(self, uvmap, **options):
        """The output grid of a render of `uvmap` (width, height, tiles, layers, scale, uv box)."""
        o = _options(_RenderOptions, _lib.unfurl_render_options_init, **options)
        g = _result(_RenderGrid)
        self._check(_lib.unfurl_render_get_grid(uvmap._raw, ctypes.byref(o), ctypes.byref(g)))
        return _struct_dict(g)

    def render_to_file(self, uvmap, path, **options):
        """Renders into a TIFF / EXR (by extension); returns the render info."""
        o = _options(_RenderOptions, _lib.unfurl_render_options_init, **options)
        info = _result(_RenderInfo)
        self._check(_lib.unfurl_render_to_file(self._raw, uvmap._raw, ctypes.byref(o), _path(path),
                                               ctypes.byref(info)))
        return _struct_dict(info)

    def render_units_begin(self, uvmap, path, resume=False, **options):
        """Starts a render into the zarr store `path` cut into work units (see unfurl.h); returns the
        plan (units, tile_rows_per_unit, width, height, ..., units_complete)."""
        o = _options(_RenderOptions, _lib.unfurl_render_options_init, **options)
        plan = _result(_UnitPlan)
        self._check(_lib.unfurl_render_units_begin(self._raw, uvmap._raw, ctypes.byref(o), _path(path),
                                                   1 if resume else 0, ctypes.byref(plan)))
        return _struct_dict(plan)

    def render_unit(self, uvmap, path, unit, **options):
        """Renders unit `unit` of the render `path` (begun with the same uv map and options) into its
        chunks; a unit already complete is checked, not rendered again (skipped = 1). Returns its info."""
        o = _options(_RenderOptions, _lib.unfurl_render_options_init, **options)
        info = _result(_UnitInfo)
        self._check(_lib.unfurl_render_unit(self._raw, uvmap._raw, ctypes.byref(o), _path(path), unit,
                                            ctypes.byref(info)))
        return _struct_dict(info)

    def render_units_finish(self, uvmap, path, **options):
        """Publishes the store once every unit is complete; returns the whole render's info."""
        o = _options(_RenderOptions, _lib.unfurl_render_options_init, **options)
        info = _result(_RenderInfo)
        self._check(_lib.unfurl_render_units_finish(uvmap._raw, ctypes.byref(o), _path(path), ctypes.byref(info)))
        return _struct_dict(info)

    def render_region(self, uvmap, region=None, **options):
        """Renders a region (x0, y0, width, height) of the output grid (None: all of it) into memory.

        Returns (values, mask, info): values width * height (* layers) floats, row-major, and mask
        width * height bytes (1 = covered) — NumPy arrays (float32, uint8; no copy) when NumPy is
        importable, else a list and a bytes object; info a dict of plain values."""
        grid = self.render_grid(uvmap, **options)
        if region is None:
            region = (0, 0, grid["width"], grid["height"])
        r = _Region(*region)
        n = r.width * r.height
        values = (ctypes.c_float * (n * grid["layers"]))()
        mask = (ctypes.c_uint8 * n)()
        o = _options(_RenderOptions, _lib.unfurl_render_options_init, **options)
        info = _result(_RenderInfo)
        self._check(_lib.unfurl_render_region(self._raw, uvmap._raw, ctypes.byref(o), ctypes.byref(r), values,
                                              len(values), mask, ctypes.byref(info)))
        if _np is not None:
            return (_np.ctypeslib.as_array(values), _np.ctypeslib.as_array(mask), _struct_dict(info))
        return list(values), bytes(mask), _struct_dict(info)


class Mesh(_Handle):
    _kind = "mesh"

    @property
    def counts(self):
        v, f = _c_size(), _c_size()
        self._check(_lib.unfurl_mesh_get_counts(self._raw, ctypes.byref(v), ctypes.byref(f)))
        return v.value, f.value

    def diagnose(self):
        d = _result(_MeshDiagnostics)
        self._check(_lib.unfurl_mesh_diagnose(self._raw, ctypes.byref(d)))
        out = _struct_dict(d)
        out["verdict"] = _lib.unfurl_verdict_string(d.verdict).decode()
        out["bbox_min"], out["bbox_max"] = list(d.bbox_min), list(d.bbox_max)
        return out

    def flatten(self, method=FLATTEN_ABFPP, up=None, **options):
        if up is not None:
            options["up"] = up
        o = _options(_FlattenOptions, _lib.unfurl_flatten_options_init, method=method, **options)
        raw = _ptr()
        self._check(_lib.unfurl_flatten(self._raw, ctypes.byref(o), ctypes.byref(raw)))
        return UvMap(self._ctx, raw)


class UvMap(_Handle):
    _kind = "uvmap"

    def info(self):
        i = _result(_FlattenInfo)
        self._check(_lib.unfurl_uvmap_get_info(self._raw, ctypes.byref(i)))
        out = _struct_dict(i)
        for key in ("method", "used_method"):
            out[key] = _lib.unfurl_flatten_method_string(out[key]).decode()
        out["uv_min"], out["uv_max"] = list(i.uv_min), list(i.uv_max)
        out["fallback_reason"] = i.fallback_reason.decode()
        return out

    def uvs(self):
        """(u, v) per vertex (copied from the map's borrowed array)."""
        p, n = _P(_dbl)(), _c_size()
        self._check(_lib.unfurl_uvmap_get_uvs(self._raw, ctypes.byref(p), ctypes.byref(n)))
        return [(p[2 * i], p[2 * i + 1]) for i in range(n.value)]

    def metrics(self):
        m = _result(_Metrics)
        self._check(_lib.unfurl_uvmap_compute_metrics(self._raw, ctypes.byref(m)))
        return _struct_dict(m)

    def face_metric(self, which=FACE_L2):
        """One per-face metric as a list (size query, then the caller buffer)."""
        n = _c_size()
        self._check(_lib.unfurl_uvmap_get_face_metric(self._raw, which, None, 0, ctypes.byref(n)))
        buffer = (_dbl * n.value)()
        self._check(_lib.unfurl_uvmap_get_face_metric(self._raw, which, buffer, n.value, ctypes.byref(n)))
        return list(buffer)

    def save(self, path):
        self._check(_lib.unfurl_uvmap_save(self._raw, _path(path)))
