/* unfurl.h: the C API of unfurl (plain C99, one header), for lab tools in C, Python (ctypes),
 * MATLAB, Julia and anything else that can call C.
 *
 * Conventions (they hold for every function unless its comment says otherwise):
 *
 * - Status. Every function returns an unfurl_status_t (a fixed-size int32_t; the values of
 *   UNFURL_STATUS_* are append-only), except the queries unfurl_version, unfurl_status_string,
 *   unfurl_last_error, unfurl_last_status, the *_string name lookups and the retain/release pairs.
 *   No C++ exception ever crosses this boundary.
 * - Errors. A failing call records its status and a one-line message (naming the file, the
 *   element and the problem, as the C++ core words it) for the calling thread and the context the
 *   call ran with: the handle's context (every handle belongs to the context it was created with),
 *   or the context argument. Calls given no usable context (NULL handle) record under NULL.
 *   unfurl_last_error(ctx) returns that message; the context's error callback (if set) is called
 *   with it on the failing thread before the function returns. Successful calls do not clear it.
 *   UNFURL_STATUS_INVALID_ARGUMENT is this API refusing the call itself (NULL handle or out
 *   pointer, unknown enum value, bad struct_size, region outside the image, ...); the other codes
 *   come from the C++ core (a file's contents, an option value it refuses, I/O, a solver...).
 * - Handles are opaque and reference counted: created with one reference (out-parameter, set to
 *   NULL on failure), *_retain adds one, *_release drops one and frees the object with the last;
 *   release(NULL) and retain(NULL) do nothing. A handle keeps what it needs alive (its context, the
 *   mesh a uv map was computed for...), so handles may be released in any order. Handles other than
 *   the context are immutable once created.
 * - Thread safety. Unless stated, a function may be called from several threads at once, on the
 *   same or on distinct handles, with the same or distinct contexts: handles are immutable and
 *   reference counts are atomic. Releasing the last reference of a handle another thread is using
 *   is the caller's bug. Callbacks may be called from any thread the library uses (see each).
 * - Options structs start with `size_t struct_size`. Fill one with its *_options_init(&o, sizeof o)
 *   (defaults) and change fields; or pass NULL for the defaults. The library reads only the first
 *   struct_size bytes (a program built against an older, smaller struct gets the defaults for the
 *   fields it does not know); a larger struct_size than this library knows is accepted only when
 *   the extra bytes are all zero (else UNFURL_STATUS_UNSUPPORTED).
 * - Result structs (*_info_t, ...) also start with struct_size: set it to sizeof the struct before
 *   the call; the library writes at most struct_size bytes (and zeroes bytes it does not know).
 * - Arrays: "borrowed" pointers point into a handle and stay valid until its last release (never
 *   free them); "caller buffer" parameters (buffer, capacity, *count) write *count elements into
 *   buffer: buffer = NULL only sets *count (the size query); capacity < *count returns
 *   UNFURL_STATUS_BUFFER_TOO_SMALL with *count set and nothing written.
 * - Strings are UTF-8 and NUL-terminated; paths are UTF-8. Coordinates: meshes live in the
 *   volume's index space (voxels); uv maps are in voxels (1 uv unit = 1 voxel = 1 pixel at scale 1).
 * - Long operations report to the context's progress callback (fraction in [0, 1], a stage name)
 *   and stop when it returns 0: they then return UNFURL_STATUS_CANCELLED and leave no output file.
 *   They run on the context's thread count; results do not depend on it.
 */
#ifndef UNFURL_UNFURL_H
#define UNFURL_UNFURL_H

#include <stddef.h>
#include <stdint.h>

#define UNFURL_VERSION_MAJOR 0
#define UNFURL_VERSION_MINOR 1
#define UNFURL_VERSION_PATCH 0

#if defined(_WIN32)
#if defined(UNFURL_BUILDING_LIBRARY)
#define UNFURL_API __declspec(dllexport)
#else
#define UNFURL_API __declspec(dllimport)
#endif
#elif defined(__GNUC__)
#define UNFURL_API __attribute__((visibility("default")))
#else
#define UNFURL_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Status codes, errors, version
 * ------------------------------------------------------------------------------------------- */

typedef int32_t unfurl_status_t;

/* Append-only: values never change meaning, new ones go at the end. */
enum {
  UNFURL_STATUS_OK = 0,
  UNFURL_STATUS_INVALID_ARGUMENT = 1, /* this API refused the call: NULL, bad enum, bad size, ... */
  UNFURL_STATUS_INVALID_INPUT = 2,    /* bad file contents or option values (the core refused them) */
  UNFURL_STATUS_TOPOLOGY = 3,         /* the mesh's topology does not allow the operation */
  UNFURL_STATUS_SOLVER = 4,           /* a numerical solver failed */
  UNFURL_STATUS_IO = 5,               /* missing file, unreadable or unwritable path, disk full */
  UNFURL_STATUS_OUT_OF_MEMORY = 6,    /* an allocation failed or a declared size is beyond limits */
  UNFURL_STATUS_CANCELLED = 7,        /* the progress callback returned 0 */
  UNFURL_STATUS_INTERNAL = 8,         /* a bug: an invariant of the library did not hold */
  UNFURL_STATUS_BUFFER_TOO_SMALL = 9, /* a caller buffer is smaller than *count (which is set) */
  UNFURL_STATUS_UNSUPPORTED = 10      /* a struct from a newer unfurl.h sets fields this library lacks */
};

/* A static string naming the status ("ok", "invalid argument", ...); "unknown status" for a value
 * this library does not know. Never NULL. Thread safety: any thread. */
UNFURL_API const char* unfurl_status_string(unfurl_status_t status);

/* "major.minor.patch" of the library at run time (static string). Stores the three numbers in
 * the non-NULL pointers; compare them with UNFURL_VERSION_* of the header you compiled against
 * (the major number must agree: it is the shared library's SOVERSION). Thread safety: any thread. */
UNFURL_API const char* unfurl_version(int32_t* major, int32_t* minor, int32_t* patch);

typedef struct unfurl_context unfurl_context_t;
typedef struct unfurl_volume unfurl_volume_t;
typedef struct unfurl_mesh unfurl_mesh_t;
typedef struct unfurl_uvmap unfurl_uvmap_t;
typedef struct unfurl_phantom unfurl_phantom_t;
typedef struct unfurl_merge unfurl_merge_t;

/* The message of the last failed call on the calling thread with this context (NULL: calls that
 * had no usable context); "" if none failed yet. The pointer stays valid until the next failing
 * call on this thread with this context, or the context's destruction. Thread safety: any
 * thread; each thread sees its own. */
UNFURL_API const char* unfurl_last_error(const unfurl_context_t* ctx);
/* The status of that call (UNFURL_STATUS_OK if none failed yet). Thread safety: as above. */
UNFURL_API unfurl_status_t unfurl_last_status(const unfurl_context_t* ctx);

/* ---------------------------------------------------------------------------------------------
 * Context: error state, thread count, log / progress / error callbacks
 * ------------------------------------------------------------------------------------------- */

enum { UNFURL_LOG_DEBUG = 0, UNFURL_LOG_INFO = 1, UNFURL_LOG_WARNING = 2, UNFURL_LOG_ERROR = 3, UNFURL_LOG_OFF = 4 };

/* Progress: `fraction` of the whole call in [0, 1], `stage` names what runs ("read", "flatten",
 * "render 3/12 tiles, 8.1 tiles/s", ...; valid during the call only). Return 0 to cancel. Called
 * on any thread the call uses, but never by two threads at once for the same call; two calls
 * running at once on one context call it concurrently (each for its own call). */
typedef int (*unfurl_progress_fn)(void* user, double fraction, const char* stage);
/* Log: warnings and notes of a call (a mesh file's accepted oddities, a render's warnings, a
 * flattening's fallback, ...) and messages the core logs on the calling thread, at or above the
 * context's log level. Called on the calling thread (or a worker of the call); `message` is valid
 * during the callback only. Without a log callback, warnings go to stderr. */
typedef void (*unfurl_log_fn)(void* user, int32_t level, const char* message);
/* Error: called on the failing thread with the status and the message unfurl_last_error() then
 * returns (valid during the callback only), before the failing function returns. */
typedef void (*unfurl_error_fn)(void* user, unfurl_status_t status, const char* message);

typedef struct unfurl_context_options {
  size_t struct_size;
  int32_t threads;            /* worker threads for long calls; 0 (default): all cores */
  int32_t log_level;          /* UNFURL_LOG_*: messages below it are dropped (default UNFURL_LOG_WARNING) */
  unfurl_log_fn log_callback; /* NULL (default): warnings to stderr */
  void* log_user;
  unfurl_progress_fn progress_callback; /* NULL (default): no progress, never cancelled */
  void* progress_user;
  unfurl_error_fn error_callback; /* NULL (default): none */
  void* error_user;
} unfurl_context_options_t;

/* Fills the first struct_size bytes of *options with the defaults and sets options->struct_size.
 * INVALID_ARGUMENT for NULL or struct_size < sizeof(size_t). Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_context_options_init(unfurl_context_options_t* options, size_t struct_size);

/* Creates a context (options NULL: defaults). Failures record under NULL. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_context_create(const unfurl_context_options_t* options, unfurl_context_t** out);
/* Thread safety: any thread. A context lives until its last reference and every handle created with
 * it are released. */
UNFURL_API void unfurl_context_retain(unfurl_context_t* ctx);
UNFURL_API void unfurl_context_release(unfurl_context_t* ctx);

/* Replace the progress, log (with its level) or error callback (fn NULL removes it). Calls already
 * running keep the callbacks they started with. Thread safety: each of the three may be called from
 * any thread, also while other calls run on the context. */
UNFURL_API unfurl_status_t unfurl_context_set_progress_callback(unfurl_context_t* ctx, unfurl_progress_fn fn,
                                                                void* user);
UNFURL_API unfurl_status_t unfurl_context_set_log_callback(unfurl_context_t* ctx, unfurl_log_fn fn, void* user,
                                                           int32_t level);
UNFURL_API unfurl_status_t unfurl_context_set_error_callback(unfurl_context_t* ctx, unfurl_error_fn fn, void* user);

/* The number of worker threads long calls of this context use (the resolved count when created
 * with threads = 0). Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_context_get_threads(const unfurl_context_t* ctx, int32_t* threads);

/* ---------------------------------------------------------------------------------------------
 * Volumes: open / ingest / create, sample, write
 * ------------------------------------------------------------------------------------------- */

enum { UNFURL_INTERPOLATION_NEAREST = 0, UNFURL_INTERPOLATION_TRILINEAR = 1, UNFURL_INTERPOLATION_TRICUBIC = 2 };
/* Index space: voxel (i, j, k) is centred at (i, j, k), the space meshes live in. World space: the
 * file's transform (for volumes unfurl writes: index x voxel size, in micrometres). */
enum { UNFURL_SPACE_INDEX = 0, UNFURL_SPACE_WORLD = 1 };

typedef struct unfurl_volume_open_options {
  size_t struct_size;
  const char* grid_name; /* NULL or "" (default): the first scalar (float or double) grid */
  int32_t delayed_load;  /* 1 (default): read leaf data on demand (volumes larger than RAM) */
  int32_t reserved_;
  /* Zarr stores only (appended fields: callers built against older headers get the defaults). */
  int32_t zarr_level; /* 0 (default): the OME multiscale level sampled (index space stays level 0) */
  int32_t reserved2_;
  double zarr_voxel_size_um; /* 0 (default): from the OME scale, else 1 */
  uint64_t zarr_cache_bytes; /* 0 (default): 512 MiB decoded-chunk cache */
  /* 0 (default): the array sits at its level-0 OME translation (a store cropped from a scan keeps
   * the scan's coordinates; see index_min in unfurl_volume_info_t); 1: index 0 is the array's
   * first voxel whatever the metadata says (the CLI's --zarr-origin array). */
  int32_t zarr_origin_array;
  int32_t reserved3_;
} unfurl_volume_open_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_volume_open_options_init(unfurl_volume_open_options_t* options, size_t struct_size);

/* Opens a .vdb file, or a Zarr store (a local folder holding .zarray / .zgroup / .zattrs /
 * zarr.json; see the zarr_* options; grid_name and delayed_load apply to .vdb only). IO if unreadable or not a VDB
 * file; INVALID_INPUT naming the grids present if the grid is missing or not scalar, or naming the store and key on bad
 * zarr metadata. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_volume_open(unfurl_context_t* ctx, const char* path,
                                              const unfurl_volume_open_options_t* options, unfurl_volume_t** out);

typedef struct unfurl_ingest_options {
  size_t struct_size;
  double threshold;      /* with has_threshold: source voxels below it stay inactive (air) */
  int32_t has_threshold; /* 0 (default): every voxel is stored */
  int32_t downsample;    /* 1 (default), 2 or 4: each voxel the mean of a d x d x d block */
  int32_t crop[6];       /* with has_crop: x0, y0, z0, x1, y1, z1 in source voxels, [min, max) */
  int32_t has_crop;      /* 0 (default): the whole source */
  int32_t save_as_half;  /* 1: store 16-bit floats (refused for > 8-bit sources); default 0 */
  double voxel_size_um;  /* > 0: overrides the source's voxel size; 0 (default): the source's, else 1 */
  const char* grid_name; /* NULL (default): "intensity" */
} unfurl_ingest_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_ingest_options_init(unfurl_ingest_options_t* options, size_t struct_size);

/* Ingests scanner data (a TIFF stack folder or multi-page TIFF, .nrrd/.nhdr, .mhd/.mha) slice by
 * slice. With output_vdb (not NULL) the volume is written there atomically (a failed or cancelled
 * ingest leaves nothing) and *out (if out is not NULL) is that file opened; with output_vdb NULL the
 * volume is built in memory into *out (out required). Progress stages "read", "write".
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_volume_ingest(unfurl_context_t* ctx, const char* source_path, const char* output_vdb,
                                                const unfurl_ingest_options_t* options, unfurl_volume_t** out);

typedef struct unfurl_volume_create_options {
  size_t struct_size;
  double voxel_size_um;  /* default 1 */
  double threshold;      /* with has_threshold: voxels below it stay inactive (background) */
  int32_t has_threshold; /* default 0: every finite voxel is stored */
  int32_t index_min[3];  /* index of voxel (0, 0, 0) of `values`; default (0, 0, 0) */
  double background;     /* value of inactive and outside voxels; default 0 */
  const char* source;    /* free text recorded as the volume's source; NULL: "unfurl_volume_create" */
} unfurl_volume_create_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_volume_create_options_init(unfurl_volume_create_options_t* options,
                                                             size_t struct_size);

/* Builds a volume in memory from dense values: values[x + dims[0] * (y + dims[1] * z)] (x
 * fastest), dims[0] * dims[1] * dims[2] floats read during the call (not kept). NaN voxels stay
 * inactive. INVALID_ARGUMENT for dims < 1 or beyond 2^31 voxels per axis. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_volume_create(unfurl_context_t* ctx, const int32_t dims[3], const float* values,
                                                const unfurl_volume_create_options_t* options, unfurl_volume_t** out);

/* Reference counting: retain adds a reference, release drops one (freeing the handle with the
 * last); both do nothing for NULL. Thread safety: any thread (atomic counts). */
UNFURL_API void unfurl_volume_retain(unfurl_volume_t* volume);
UNFURL_API void unfurl_volume_release(unfurl_volume_t* volume);

typedef struct unfurl_volume_write_options {
  size_t struct_size;
  int32_t save_as_half; /* default 0; refused for volumes from > 8-bit data */
  int32_t compress;     /* Blosc compression, default 1 */
} unfurl_volume_write_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_volume_write_options_init(unfurl_volume_write_options_t* options, size_t struct_size);
/* Writes the volume (with its metadata) to a .vdb, under a temporary name renamed when complete.
 * Thread safety: any thread (distinct paths). */
UNFURL_API unfurl_status_t unfurl_volume_write(const unfurl_volume_t* volume, const char* path,
                                               const unfurl_volume_write_options_t* options);

typedef struct unfurl_volume_info {
  size_t struct_size;
  int32_t index_min[3]; /* first voxel of the extent (inclusive) */
  int32_t dims[3];      /* extent in voxels along x, y, z */
  double voxel_size_um;
  double background;
  uint64_t active_voxels;
  int32_t has_stats;      /* 1 when min / max / mean / percentiles are known */
  int32_t stored_as_half; /* the file holds 16-bit floats */
  double min, max, mean;
  double percentiles[7];    /* at 0.1, 1, 5, 50, 95, 99, 99.9 percent */
  const char* grid_name;    /* borrowed from the volume handle */
  const char* value_type;   /* "float" or "double"; borrowed */
  const char* source_dtype; /* "uint16", "float32", ...; borrowed */
  const char* path;         /* the .vdb file, "" for a volume in memory; borrowed */
} unfurl_volume_info_t;
/* Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_volume_get_info(const unfurl_volume_t* volume, unfurl_volume_info_t* info);

typedef struct unfurl_sample_options {
  size_t struct_size;
  int32_t space;         /* UNFURL_SPACE_INDEX (default) or UNFURL_SPACE_WORLD */
  int32_t interpolation; /* UNFURL_INTERPOLATION_*, default TRILINEAR */
} unfurl_sample_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_sample_options_init(unfurl_sample_options_t* options, size_t struct_size);

/* Samples `count` points: points[3i .. 3i+2] (x, y, z) → values[i] (caller buffer of count floats).
 * Outside and inactive voxels read as the background. INVALID_ARGUMENT for a non-finite point
 * (naming its index; nothing is written). Runs on the context's threads. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_volume_sample(const unfurl_volume_t* volume, const unfurl_sample_options_t* options,
                                                size_t count, const double* points, float* values);

/* ---------------------------------------------------------------------------------------------
 * Meshes: load / create, diagnose, clean, normals
 * ------------------------------------------------------------------------------------------- */

enum {
  UNFURL_MESH_FORMAT_AUTO = 0, /* by extension; a folder is tifxyz */
  UNFURL_MESH_FORMAT_OBJ = 1,
  UNFURL_MESH_FORMAT_PLY = 2,
  UNFURL_MESH_FORMAT_OFF = 3,
  UNFURL_MESH_FORMAT_STL = 4,
  UNFURL_MESH_FORMAT_TIFXYZ = 5
};

typedef struct unfurl_mesh_load_options {
  size_t struct_size;
  int32_t format; /* UNFURL_MESH_FORMAT_*, default AUTO */
  int32_t
      tifxyz_check_scale;    /* default 0: a meta.json scale the grid contradicts is a warning (logged); 1 refuses it */
  double stl_weld_tolerance; /* voxels; default 0 (bit-identical corners) */
  double tifxyz_scale_tolerance; /* default 2 */
} unfurl_mesh_load_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_mesh_load_options_init(unfurl_mesh_load_options_t* options, size_t struct_size);

/* Reads OBJ, PLY, OFF, STL or a tifxyz folder. Accepted oddities go to the log callback as
 * warnings. IO if missing or unreadable, INVALID_INPUT naming the file and line / byte for bad
 * contents. Progress stage: the core's reading stage. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_mesh_load(unfurl_context_t* ctx, const char* path,
                                            const unfurl_mesh_load_options_t* options, unfurl_mesh_t** out);

/* A mesh from arrays (copied during the call): positions 3 doubles per vertex, faces 3 vertex
 * indices per triangle (counter-clockwise seen from the front), uvs NULL or 2 doubles per vertex.
 * INVALID_INPUT naming the first bad face or vertex. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_mesh_create(unfurl_context_t* ctx, size_t vertex_count, const double* positions,
                                              size_t face_count, const uint32_t* faces, const double* uvs,
                                              unfurl_mesh_t** out);

/* Reference counting: retain adds a reference, release drops one (freeing the handle with the
 * last); both do nothing for NULL. Thread safety: any thread (atomic counts). */
UNFURL_API void unfurl_mesh_retain(unfurl_mesh_t* mesh);
UNFURL_API void unfurl_mesh_release(unfurl_mesh_t* mesh);

/* Writes by extension (.obj, .ply, .off, .stl; with the mesh's normals and uvs where the format
 * holds them), atomically. Thread safety: any thread (distinct paths). */
UNFURL_API unfurl_status_t unfurl_mesh_save(const unfurl_mesh_t* mesh, const char* path);

/* Either pointer may be NULL. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_mesh_get_counts(const unfurl_mesh_t* mesh, size_t* vertices, size_t* faces);
/* Borrowed arrays (valid until the mesh's last release): positions and normals 3 doubles per
 * vertex, uvs 2 per vertex, faces 3 uint32 per face. *normals / *uvs are NULL when the mesh has
 * none (status OK), every array NULL for an empty mesh. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_mesh_get_positions(const unfurl_mesh_t* mesh, const double** positions);
UNFURL_API unfurl_status_t unfurl_mesh_get_faces(const unfurl_mesh_t* mesh, const uint32_t** faces);
UNFURL_API unfurl_status_t unfurl_mesh_get_normals(const unfurl_mesh_t* mesh, const double** normals);
UNFURL_API unfurl_status_t unfurl_mesh_get_uvs(const unfurl_mesh_t* mesh, const double** uvs);

enum {
  UNFURL_VERDICT_EMPTY = 0,
  UNFURL_VERDICT_DISK = 1,
  UNFURL_VERDICT_DISK_WITH_HOLES = 2,
  UNFURL_VERDICT_CLOSED = 3,
  UNFURL_VERDICT_HIGHER_GENUS = 4,
  UNFURL_VERDICT_SEVERAL_COMPONENTS = 5,
  UNFURL_VERDICT_NON_MANIFOLD = 6
};
/* "empty", "disk", "disk_with_holes", "closed", "higher_genus", "several_components",
 * "non_manifold" (the CLI's --json names); "unknown" otherwise. Static string. Any thread. */
UNFURL_API const char* unfurl_verdict_string(int32_t verdict);

typedef struct unfurl_mesh_diagnostics {
  size_t struct_size;
  uint64_t vertices;        /* referenced vertices */
  uint64_t stored_vertices; /* all stored vertices */
  uint64_t faces;
  uint64_t edges; /* unique undirected edges */
  uint64_t components;
  uint64_t boundary_loops;
  uint64_t longest_boundary_loop; /* in edges; 0 without boundary */
  int64_t euler_characteristic;
  int64_t genus;
  uint64_t non_manifold_edges;
  uint64_t non_manifold_vertices;
  uint64_t inconsistent_edges;
  uint64_t boundary_edges;
  uint64_t degenerate_faces;
  uint64_t duplicate_faces;
  uint64_t unreferenced_vertices;
  uint64_t nonfinite_vertices;
  double bbox_min[3], bbox_max[3]; /* over referenced, finite vertices */
  double area;
  double mean_edge_length;
  int32_t orientable;
  int32_t verdict; /* UNFURL_VERDICT_* */
} unfurl_mesh_diagnostics_t;
/* Topology and geometry diagnostics (never fails for bad topology: that is what it reports).
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_mesh_diagnose(const unfurl_mesh_t* mesh, unfurl_mesh_diagnostics_t* diagnostics);

typedef struct unfurl_cleanup_options {
  size_t struct_size;
  double weld_tolerance;              /* voxels; default 0: identical positions only */
  int32_t weld_vertices;              /* default 1 */
  int32_t drop_degenerate_faces;      /* default 1 */
  int32_t drop_duplicate_faces;       /* default 1 */
  int32_t orient_consistently;        /* default 1 */
  int32_t keep_largest_component;     /* default 0 */
  int32_t drop_unreferenced_vertices; /* default 1 */
} unfurl_cleanup_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_cleanup_options_init(unfurl_cleanup_options_t* options, size_t struct_size);

typedef struct unfurl_cleanup_report {
  size_t struct_size;
  uint64_t welded_vertices;
  uint64_t dropped_degenerate_faces;
  uint64_t dropped_duplicate_faces;
  uint64_t flipped_faces;
  uint64_t non_orientable_components;
  uint64_t dropped_components;
  uint64_t dropped_component_faces;
  uint64_t dropped_unreferenced_vertices;
} unfurl_cleanup_report_t;

/* A cleaned copy of `mesh` in *out (the input is not changed); report may be NULL.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_mesh_clean(const unfurl_mesh_t* mesh, const unfurl_cleanup_options_t* options,
                                             unfurl_cleanup_report_t* report, unfurl_mesh_t** out);

enum { UNFURL_NORMALS_AREA = 0, UNFURL_NORMALS_ANGLE = 1 };
typedef struct unfurl_normal_options {
  size_t struct_size;
  double smoothing_radius;     /* voxels over the mesh; default 0 (none) */
  int32_t weighting;           /* UNFURL_NORMALS_*, default ANGLE */
  int32_t orient_consistently; /* default 1 */
} unfurl_normal_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_normal_options_init(unfurl_normal_options_t* options, size_t struct_size);
/* A copy of `mesh` with unit per-vertex normals in *out. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_mesh_compute_normals(const unfurl_mesh_t* mesh,
                                                       const unfurl_normal_options_t* options, unfurl_mesh_t** out);

/* ---------------------------------------------------------------------------------------------
 * Flattening and distortion metrics
 * ------------------------------------------------------------------------------------------- */

enum {
  UNFURL_FLATTEN_ABF = 0,      /* angle based flattening, full KKT Newton system */
  UNFURL_FLATTEN_ABFPP = 1,    /* ABF++ (default) */
  UNFURL_FLATTEN_LSCM = 2,     /* least squares conformal maps */
  UNFURL_FLATTEN_MM = 3,       /* the material model: a mass-spring sheet unfurled and relaxed */
  UNFURL_FLATTEN_ISOMETRIC = 4 /* ABF++ then flip-free isometric iterations (lowest stretch) */
};
/* "abf", "abfpp", "lscm", "mm", "isometric"; "unknown" otherwise. Static string. Any thread. */
UNFURL_API const char* unfurl_flatten_method_string(int32_t method);

/* The volume axis the top of the image points to (the CLI's --up). */
enum {
  UNFURL_UP_NONE = 0, /* the flattening's own frame: main axis horizontal (or the `up` vector below) */
  UNFURL_UP_POS_X = 1,
  UNFURL_UP_NEG_X = 2,
  UNFURL_UP_POS_Y = 3,
  UNFURL_UP_NEG_Y = 4,
  UNFURL_UP_POS_Z = 5,
  UNFURL_UP_NEG_Z = 6 /* the default: slice 0 at the top, as one pages through a TIFF stack */
};
/* A mirror of the image, applied last (the CLI's --flip): HORIZONTAL turns left and right, VERTICAL
 * top and bottom. */
enum { UNFURL_FLIP_NONE = 0, UNFURL_FLIP_HORIZONTAL = 1, UNFURL_FLIP_VERTICAL = 2 };

typedef struct unfurl_flatten_options {
  size_t struct_size;
  int32_t method;                   /* UNFURL_FLATTEN_*, default ABFPP */
  int32_t fallback_to_lscm;         /* default 1: an ABF/ABF++ that does not converge falls back to LSCM */
  int32_t orient_consistently;      /* default 1: inconsistently oriented faces are reoriented on a copy */
  int32_t fill_holes;               /* default 1 */
  double up[3];                     /* with up_axis = UNFURL_UP_NONE: non-zero turns this 3D direction to +v;
                                       default (0, 0, 0): main axis horizontal */
  int32_t align_main_axis;          /* default 1 */
  int32_t abf_max_iterations;       /* default 30 */
  double abf_gradient_tolerance;    /* default 1e-10 */
  int32_t isometric_max_iterations; /* default 50 */
  int32_t reserved_;
  double isometric_exponent; /* default 3 */
  double component_gap;      /* voxels between packed components; default 10 */
  /* The image's orientation (README, "Orientation"), applied after the flattening exactly as
   * `unfurl flatten` and `unfurl render` apply it; the defaults are the CLI's, so a scan's slice 0
   * reads at the top, upright and unmirrored. A caller whose struct_size ends before these fields
   * gets the defaults (its images turn upright: before 0.16 the map was seen from the side the
   * normals point to, with `up` only). */
  int32_t up_axis;            /* UNFURL_UP_*, default UNFURL_UP_NEG_Z */
  int32_t flip;               /* UNFURL_FLIP_*, default UNFURL_FLIP_NONE */
  int32_t flip_normals;       /* default 0; 1: view and sample from the other side of the sheet */
  int32_t look_along_normals; /* default 1: the sheet seen looking along its normals (as Volume
                                 Cartographer shows a segment); 0: seen from the side they point to */
} unfurl_flatten_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_flatten_options_init(unfurl_flatten_options_t* options, size_t struct_size);

/* Flattens the mesh into a uv map (area-preserving scale, orientation kept, normalized to start at
 * (0, 0)). TOPOLOGY for closed, non-manifold, non-orientable or higher-genus meshes (naming the
 * counts); INVALID_INPUT for empty meshes or degenerate faces. Progress: the method's stages.
 * Runs on the context's threads. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_flatten(const unfurl_mesh_t* mesh, const unfurl_flatten_options_t* options,
                                          unfurl_uvmap_t** out);

/* A uv map from given uvs (2 doubles per vertex of `mesh`, copied; voxel units, e.g. a mesh's own
 * physical texture coordinates). INVALID_INPUT for non-finite uvs or a zero-area box.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_uvmap_create(const unfurl_mesh_t* mesh, const double* uvs, unfurl_uvmap_t** out);

/* Reference counting: retain adds a reference, release drops one (freeing the handle with the
 * last); both do nothing for NULL. Thread safety: any thread (atomic counts). */
UNFURL_API void unfurl_uvmap_retain(unfurl_uvmap_t* uvmap);
UNFURL_API void unfurl_uvmap_release(unfurl_uvmap_t* uvmap);

typedef struct unfurl_flatten_info {
  size_t struct_size;
  int32_t method;      /* requested */
  int32_t used_method; /* actually used (differs after a fallback) */
  int32_t fell_back;
  int32_t converged;
  int32_t iterations;
  int32_t reserved_;
  uint64_t components;
  uint64_t reoriented_faces;
  double gradient_norm;
  double energy;
  double seconds;
  double scale;     /* uniform factor applied so the 2D area equals the 3D area */
  double rotation;  /* radians, counter-clockwise */
  double uv_min[2]; /* bounding box of the uvs */
  double uv_max[2];
  const char* fallback_reason; /* "" without fallback; borrowed from the uv map */
  /* The orientation applied (unfurl_flatten_options_t's up_axis ... look_along_normals). */
  int32_t up_applied;          /* 1: turned for up_axis; 0: none asked, or the sheet hardly changes along it */
  int32_t mirrored;            /* 1: the map was mirrored (its mesh's faces reversed to stay counter-clockwise) */
  double orientation_rotation; /* radians, counter-clockwise, turned for up_axis */
} unfurl_flatten_info_t;
/* For a map from unfurl_uvmap_create: method = used_method = -1, converged = 1, the rest 0 but the
 * box. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_uvmap_get_info(const unfurl_uvmap_t* uvmap, unfurl_flatten_info_t* info);
/* Borrowed: 2 doubles per vertex, *count = vertex count. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_uvmap_get_uvs(const unfurl_uvmap_t* uvmap, const double** uvs, size_t* count);
/* A new reference to the mesh the map belongs to: the input, with its faces as flattened (a
 * reoriented copy if faces were reoriented). Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_uvmap_get_mesh(const unfurl_uvmap_t* uvmap, unfurl_mesh_t** mesh);
/* Writes the flattened mesh as OBJ with vt normalized to [0, 1], its physical size in the header
 * and a JSON sidecar "<path>.json" (what `unfurl flatten -o` writes). Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_uvmap_save(const unfurl_uvmap_t* uvmap, const char* path);

typedef struct unfurl_metrics {
  size_t struct_size;
  double scale; /* factor applied to the uvs so the 2D area equals the 3D area before measuring */
  double l2;    /* Sander's L2 stretch; +inf with a degenerate face */
  double linf;  /* L-infinity stretch */
  double f_deg; /* F(M), angles in degrees (the paper's tables) */
  double f_abf; /* F(M) with ABF's weights, radians */
  double e;     /* E(M): mean Blender area error */
  uint64_t flips;
  uint64_t degenerate;
  double angle_error_mean_deg, angle_error_max_deg;
  double area_ratio_p1, area_ratio_p50, area_ratio_p99;
} unfurl_metrics_t;
/* The per-mesh distortion numbers of unfurl's docs/METRICS.md. Computed on the first call (with
 * the per-face arrays) and kept in the uv map: later calls and unfurl_uvmap_get_face_metric are
 * free. Thread safety: any thread (concurrent first calls compute once). */
UNFURL_API unfurl_status_t unfurl_uvmap_compute_metrics(const unfurl_uvmap_t* uvmap, unfurl_metrics_t* metrics);

enum {
  UNFURL_FACE_L2 = 0,              /* L2(T) */
  UNFURL_FACE_LINF = 1,            /* Gamma(T), the larger singular value */
  UNFURL_FACE_AREA_ERROR = 2,      /* E(T) */
  UNFURL_FACE_ANGLE_ERROR_DEG = 3, /* mean |alpha - beta| over the corners, degrees */
  UNFURL_FACE_AREA_RATIO = 4       /* A2 / A3 after scaling */
};
/* One per-face metric array (computing the metrics if needed) into a caller buffer of `capacity`
 * doubles; *count = face count. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_uvmap_get_face_metric(const unfurl_uvmap_t* uvmap, int32_t which, double* buffer,
                                                        size_t capacity, size_t* count);

/* ---------------------------------------------------------------------------------------------
 * Rendering: to a file (TIFF / EXR by extension) or a region into a caller buffer
 * ------------------------------------------------------------------------------------------- */

enum { UNFURL_RENDER_INTERSECTION = 0, UNFURL_RENDER_COMPOSITE = 1, UNFURL_RENDER_LAYERS = 2 };
enum {
  UNFURL_FILTER_MAX = 0,
  UNFURL_FILTER_MIN = 1,
  UNFURL_FILTER_MEAN = 2,
  UNFURL_FILTER_MEDIAN = 3,
  UNFURL_FILTER_TRIMMED_MEAN = 4,
  UNFURL_FILTER_INTEGRAL = 5 /* the plain sum of the samples */
};
enum {
  UNFURL_SAMPLE_DEFAULT = 0, /* uint16 for TIFF, half for EXR */
  UNFURL_SAMPLE_UINT8 = 1,
  UNFURL_SAMPLE_UINT16 = 2,
  UNFURL_SAMPLE_FLOAT32 = 3,
  UNFURL_SAMPLE_HALF = 4
};
enum { UNFURL_TIFF_NONE = 0, UNFURL_TIFF_LZW = 1, UNFURL_TIFF_DEFLATE = 2 };
enum { UNFURL_EXR_NONE = 0, UNFURL_EXR_ZIP = 1, UNFURL_EXR_PIZ = 2 };

typedef struct unfurl_render_options {
  size_t struct_size;
  int32_t method;              /* UNFURL_RENDER_*, default COMPOSITE */
  int32_t filter;              /* UNFURL_FILTER_*, default MAX */
  double radius;               /* voxels sampled along the normal on each side; default 8 */
  double interval;             /* sample spacing in voxels; default 1 */
  int32_t layers;              /* UNFURL_RENDER_LAYERS: layers, `interval` apart and centred; default 65 */
  int32_t direction;           /* 0 (default): both sides; +1 only along +normal; -1 only along -normal */
  double offset;               /* shift of every sample along +normal (voxels); default 0 */
  int32_t interpolation;       /* UNFURL_INTERPOLATION_*, default TRILINEAR */
  int32_t tile_size;           /* pixels (a multiple of 16 for TIFF); default 256 */
  double scale;                /* output pixels per voxel; default 1 */
  int32_t flat_normals;        /* face normals instead of interpolated vertex normals; default 0 */
  int32_t clamp_to_neighbours; /* stop samples before the next surface along the normal; default 0 */
  double neighbour_margin;     /* voxels kept from that surface; default 1 */
  /* Other surfaces the normal rays see (e.g. neighbouring wraps), read during the call. */
  const unfurl_mesh_t* const* neighbours;
  size_t neighbour_count;
  /* File outputs (unfurl_render_to_file only). */
  int32_t sample_type;      /* UNFURL_SAMPLE_*, default DEFAULT */
  int32_t tiff_compression; /* UNFURL_TIFF_*, default DEFLATE */
  int32_t exr_compression;  /* UNFURL_EXR_*, default ZIP */
  int32_t reserved_;
  double lo, hi;                 /* value range mapped onto uint8 / uint16; lo = hi = 0 (default): automatic */
  const char* preview_path;      /* also an 8-bit PNG preview; NULL (default): none */
  const char* mask_path;         /* also the validity mask (8-bit TIFF, 255 = covered); NULL: none */
  const char* spacing_path;      /* also the sheet spacing along +normal (float32, NaN = none) */
  const char* spacing_back_path; /* ... and along -normal */
  double spacing_max_distance;   /* reach of the spacing rays (voxels); default 256 */
  int32_t zarr_levels; /* .zarr outputs: pyramid levels, each the 2 x 2 mean of the one above (1-16); default 1 */
  int32_t reserved2_;
} unfurl_render_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_render_options_init(unfurl_render_options_t* options, size_t struct_size);

/* The output image grid: pixel (x, y) has its centre at u = uv_min[0] + (x + 0.5) / scale,
 * v = uv_max[1] - (y + 0.5) / scale; row 0 is the top (largest v). */
typedef struct unfurl_render_grid {
  size_t struct_size;
  int32_t width, height;
  int32_t tile_size;
  int32_t tiles_x, tiles_y;
  int32_t layers; /* planes per pixel: options' layers for UNFURL_RENDER_LAYERS, else 1 */
  double scale;
  double uv_min[2], uv_max[2];
} unfurl_render_grid_t;
/* The grid a render of this map with these options (scale, tile size, method) produces.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_render_get_grid(const unfurl_uvmap_t* uvmap, const unfurl_render_options_t* options,
                                                  unfurl_render_grid_t* grid);

typedef struct unfurl_render_info {
  size_t struct_size;
  int32_t width, height; /* of the rendered area (the region for unfurl_render_region) */
  uint64_t covered_pixels;
  uint64_t samples;
  uint64_t spacing_hits, spacing_back_hits;
  double min_value, max_value; /* over covered pixels (0 when none) */
  double seconds;
} unfurl_render_info_t;

/* Renders the map's mesh from the volume into a tiled TIFF (.tif, .tiff) or tiled EXR (.exr) by
 * the extension; UNFURL_RENDER_LAYERS writes a layer stack instead: a folder of TIFFs
 * (path/00.tif ...) or, for a .exr path, one multi-part EXR. Every file is written under a
 * temporary name and renamed when complete: a failed or cancelled render leaves nothing. The mesh
 * must lie in the volume's index bounds (INVALID_INPUT otherwise). info may be NULL. Progress
 * stage "render <done>/<tiles> tiles, <rate> tiles/s". Runs on the context's threads.
 * Thread safety: any thread (distinct paths). */
UNFURL_API unfurl_status_t unfurl_render_to_file(const unfurl_volume_t* volume, const unfurl_uvmap_t* uvmap,
                                                 const unfurl_render_options_t* options, const char* path,
                                                 unfurl_render_info_t* info);

/* A rectangle of pixels of the output grid: [x0, x0 + width) x [y0, y0 + height). */
typedef struct unfurl_region {
  int32_t x0, y0;
  int32_t width, height;
} unfurl_region_t;

/* Renders a region of the output grid (NULL: all of it) into caller buffers: values holds
 * region width x height floats row-major (x fastest; UNFURL_RENDER_LAYERS: `layers` such planes one
 * after the other, -normal first), `capacity` floats; mask (NULL: none) region width x height bytes,
 * 1 = covered. Values are the raw volume values filtered (uncovered pixels 0), identical to the
 * same pixels of a float32 file render. Only the tiles the region touches are rendered (with
 * clamp_to_neighbours: every tile of the image). The file-output fields of options are ignored.
 * INVALID_ARGUMENT for a region outside the grid or an empty one; BUFFER_TOO_SMALL when capacity <
 * width x height x planes (nothing written). On a later failure (cancel included) the buffers'
 * contents are unspecified. info may be NULL. Progress and threads as for unfurl_render_to_file.
 * Thread safety: any thread (distinct buffers). */
UNFURL_API unfurl_status_t unfurl_render_region(const unfurl_volume_t* volume, const unfurl_uvmap_t* uvmap,
                                                const unfurl_render_options_t* options, const unfurl_region_t* region,
                                                float* values, size_t capacity, uint8_t* mask,
                                                unfurl_render_info_t* info);

/* ---------------------------------------------------------------------------------------------
 * A render cut into work units, for a scheduler (Dask, Ray, a job array) to map over
 *
 * A render into a zarr store (path ends in .zarr; UNFURL_RENDER_LAYERS: a layer stack) cut into
 * units: bands of whole output tile rows that hold whole 128-pixel chunk rows, so every chunk
 * belongs to one unit. Call unfurl_render_units_begin once, unfurl_render_unit for every unit
 * 0 .. units-1 (any process on any machine that sees the folder, in any order, concurrently for
 * distinct units; each process with its own volume and uv map made the same way), then
 * unfurl_render_units_finish once: the store at `path` then has exactly the bytes
 * unfurl_render_to_file(path) writes. Until then it is built in path + ".partial-units"; each
 * finished unit leaves a record there (its chunks' sizes and checksums), so a unit that is run
 * again after it finished (a retried task) is checked, not rendered again. Only the store is
 * written: a mask, preview or spacing map in the options is INVALID_INPUT (they need every tile in
 * one process). examples/python/render_units.py maps the units over a process pool.
 * ------------------------------------------------------------------------------------------- */

typedef struct unfurl_unit_plan {
  size_t struct_size;
  int32_t units;              /* work units */
  int32_t tile_rows_per_unit; /* lcm(tile_size, 128) / tile_size */
  int32_t width, height;      /* of the image */
  int32_t tile_size, tiles_x, tiles_y;
  int32_t units_complete; /* with resume: units a stopped run finished (their records match) */
} unfurl_unit_plan_t;

/* Creates path + ".partial-units" with the store's metadata and fills *plan. resume = 0: a stale
 * partial store is removed first; resume = 1: the units a stopped run finished are kept. IO
 * if path exists. Thread safety: any thread, once per render. */
UNFURL_API unfurl_status_t unfurl_render_units_begin(const unfurl_volume_t* volume, const unfurl_uvmap_t* uvmap,
                                                     const unfurl_render_options_t* options, const char* path,
                                                     int32_t resume, unfurl_unit_plan_t* plan);

typedef struct unfurl_unit_info {
  size_t struct_size;
  int32_t unit;
  int32_t tile_row0, tile_row1; /* the unit's tile rows [tile_row0, tile_row1) */
  int32_t skipped;              /* 1: already complete (its record matched its chunks), not rendered */
  uint64_t covered_pixels, samples;
  uint64_t bytes_fetched;      /* chunk bytes fetched from a zarr volume's store (0 for a .vdb) */
  double min_value, max_value; /* over covered pixels (0 when none) */
  double seconds;
} unfurl_unit_info_t;

/* Renders unit `unit` (0 .. plan.units-1) into the partial store: every chunk written under a
 * temporary name and renamed into place, then the unit's record. The options, uv map and path
 * must be the ones given to unfurl_render_units_begin. INVALID_ARGUMENT for a unit outside the
 * plan; IO if the partial store is missing. On a failure (cancel included) the unit has no
 * record: run it again. info may be NULL. Runs on the context's threads.
 * Thread safety: any thread (distinct units). */
UNFURL_API unfurl_status_t unfurl_render_unit(const unfurl_volume_t* volume, const unfurl_uvmap_t* uvmap,
                                              const unfurl_render_options_t* options, const char* path, int32_t unit,
                                              unfurl_unit_info_t* info);

/* When every unit's record matches its chunks (each is read back and checked): removes the records
 * and renames the store to `path`; info (may be NULL) sums the units (seconds: the sum of the
 * units' own). INVALID_INPUT naming the units still missing (nothing renamed then).
 * Thread safety: any thread, once per render. */
UNFURL_API unfurl_status_t unfurl_render_units_finish(const unfurl_uvmap_t* uvmap,
                                                      const unfurl_render_options_t* options, const char* path,
                                                      unfurl_render_info_t* info);

/* ---------------------------------------------------------------------------------------------
 * Merging overlapping segments, with the seam report
 * ------------------------------------------------------------------------------------------- */

enum { UNFURL_ALIGN_TRANSLATION = 0, UNFURL_ALIGN_RIGID = 1, UNFURL_ALIGN_SIMILARITY = 2 };

typedef struct unfurl_merge_options {
  size_t struct_size;
  int32_t model;      /* UNFURL_ALIGN_*, default RIGID */
  int32_t seam_aware; /* re-flatten each segment with its overlap held to its placed partners; default 0 */
  int32_t warp;       /* fit a residual thin-plate spline per non-fixed segment; default 0; refused (invalid input)
                        together with seam_aware, whose re-flattening would not apply it */
  int32_t reserved_;
  uint64_t fixed_segment;      /* keeps its own frame (the canvas's); default 0 */
  double overlap_tolerance;    /* voxels between matched surface points; default 2 */
  double overlap_spacing;      /* voxels between overlap samples; default 1 */
  double max_normal_angle_deg; /* default 30 */
  double seam_weight;          /* seam-aware penalty per unit of overlap area; default 10 */
  double seam_band;            /* half-width of the seam line (voxels); default 1 */
  double huber_delta;          /* robust loss threshold (voxels); default 1 */
  double text_direction[2];    /* for the baseline shift; default (1, 0) */
} unfurl_merge_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_merge_options_init(unfurl_merge_options_t* options, size_t struct_size);

/* Merges `count` >= 2 flattened segments (each uv map with its mesh as flattened; read during the
 * call and kept alive by the result) into one canvas, in the frame of the fixed segment. names:
 * NULL or `count` strings (NULL entries: "segment_<i>"), copied. INVALID_INPUT for a pair whose
 * overlap is oppositely oriented; SOLVER when the overlaps do not determine the placement.
 * Progress stages "overlap", "align", "seam-aware". Runs on ctx's threads. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_merge_segments(unfurl_context_t* ctx, size_t count,
                                                 const unfurl_uvmap_t* const* segments, const char* const* names,
                                                 const unfurl_merge_options_t* options, unfurl_merge_t** out);
/* Reference counting: retain adds a reference, release drops one (freeing the handle with the
 * last); both do nothing for NULL. Thread safety: any thread (atomic counts). */
UNFURL_API void unfurl_merge_retain(unfurl_merge_t* merge);
UNFURL_API void unfurl_merge_release(unfurl_merge_t* merge);

typedef struct unfurl_merge_info {
  size_t struct_size;
  uint64_t segments;
  uint64_t pairs;             /* every pair (a < b) */
  uint64_t overlapping_pairs; /* pairs with correspondences */
  uint64_t unplaced;          /* segments without a chain of overlaps to the fixed one */
  double seam_rms;            /* RMS seam displacement over every overlapping pair (voxels) */
  double canvas_min[2], canvas_max[2];
  double seconds;
  int32_t alignment_converged;
  int32_t reserved_;
} unfurl_merge_info_t;
/* Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_merge_get_info(const unfurl_merge_t* merge, unfurl_merge_info_t* info);

/* The seam report as one JSON object (borrowed, valid until the merge's last release), in the
 * schema `unfurl merge` writes to seams.json (docs/FORMATS.md, "seam report"): {"unfurl_version",
 * "segments" (the names given), "model", "warp", "seam_aware", "canvas": {"min", "max"},
 * "placements": [{"name", "placed", "angle_deg", "scale", "translation", "L2", "independent_L2"
 * (+ seam-aware: "iterations", "converged", "constraint_rms")}], "pairs": [{"a", "b", "overlaps",
 * "overlap_area", "overlap_area_b", "fraction_a", "fraction_b", "correspondences" (+ overlapping:
 * "seam", "seam_line", "seam_held_out", "seam_before", "ncc_before", "ncc_after")}], "seam_rms", "alignment":
 * {"converged", "iterations", "rms", "rms_without_warp", "unplaced"}, "units", "output",
 * "seconds"}; "seam" (after merging, over the overlap) / "seam_line" / "seam_before" (the naive
 * translation-only merge) hold {"mean": [dx, dy], "rms", "p95", "max", "baseline_shift", "count"}
 * in voxels; NCCs not measured are null. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_merge_get_report_json(const unfurl_merge_t* merge, const char** json);
/* Borrowed: the canvas uv of segment `index`, 2 doubles per vertex of its mesh (the segment's own
 * uv when unplaced); *count = vertex count. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_merge_get_canvas_uvs(const unfurl_merge_t* merge, size_t index, const double** uvs,
                                                       size_t* count);

/* Rendering the merged canvas: every placed segment of `merge`, each through its canvas uvs,
 * composited into one image streamed by tiles (texture/composite.hpp). */
enum { UNFURL_COMPOSITE_FEATHER = 0, UNFURL_COMPOSITE_LOWER_STRETCH = 1 };

typedef struct unfurl_composite_options {
  size_t struct_size;
  int32_t mode; /* UNFURL_COMPOSITE_*: default FEATHER (blend across the seam by boundary distance) */
  int32_t reserved_;
  double feather_width;     /* voxels of blend across the seam (FEATHER); default 4; 0 picks the deepest segment */
  const char* sources_path; /* also an 8-bit TIFF of 1 + the segment each pixel came from (0: none); NULL: none */
} unfurl_composite_options_t;
/* Fills the first struct_size bytes with the defaults, sets struct_size. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_composite_options_init(unfurl_composite_options_t* options, size_t struct_size);

/* Renders the merged canvas from `volume` into `path` (TIFF or EXR by the extension, with the
 * render options' preview and mask; the method must be composite or intersection; no spacing maps,
 * layers or neighbour clamping), and measures the seam's image agreement: afterwards the merge's
 * report JSON (unfurl_merge_get_report_json; the previously returned pointer becomes invalid) holds
 * every overlapping pair's ncc_before / ncc_after of the two segments' renders. Written under a
 * temporary name and renamed when complete; a cancelled or failed render leaves nothing. info may
 * be NULL. Runs on the merge's context's threads. Thread safety: not with other calls on the same
 * merge (it updates its report). */
UNFURL_API unfurl_status_t unfurl_merge_render(unfurl_merge_t* merge, const unfurl_volume_t* volume,
                                               const unfurl_render_options_t* options,
                                               const unfurl_composite_options_t* composite, const char* path,
                                               unfurl_render_info_t* info);

/* ---------------------------------------------------------------------------------------------
 * The synthetic scroll phantom: segments with ground truth, CT volume, ground-truth ink
 * ------------------------------------------------------------------------------------------- */

typedef struct unfurl_phantom_options {
  size_t struct_size;
  double turns;         /* default 3 */
  double inner_radius;  /* voxels; default 40 */
  double outer_radius;  /* default 180 */
  double height;        /* sheet height; default 200 */
  double waviness;      /* radial waviness amplitude; default 1.5 */
  uint64_t seed;        /* default 1 */
  double segment_width; /* arc length of one segment; default 360 */
  double overlap;       /* arc length shared by neighbouring segments; default 60 */
  double edge_length;   /* mesh grid spacing; default 2 */
  double thickness;     /* sheet thickness; default 6 */
  double ink_thickness; /* default 1.5 */
  double noise_sigma;   /* CT noise in 16-bit units; default 1200 */
  double dot_size;      /* glyph dot size: glyphs are 5 x 7 dots; default 3 */
  double voxel_size_um; /* recorded in the volume; default 7.91 */
  const char* text;     /* text on the recto; NULL or "" (default): the built-in passage */
  int32_t with_volume;  /* default 1; 0: geometry only (fast) */
  int32_t reserved_;
} unfurl_phantom_options_t;
/* Fills the first struct_size bytes with the defaults (given per field above), sets struct_size.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_phantom_options_init(unfurl_phantom_options_t* options, size_t struct_size);

/* Generates the phantom (what `unfurl phantom` writes, in memory). Progress stage "phantom volume".
 * Runs on the context's threads. Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_phantom_create(unfurl_context_t* ctx, const unfurl_phantom_options_t* options,
                                                 unfurl_phantom_t** out);
/* Reference counting: retain adds a reference, release drops one (freeing the handle with the
 * last); both do nothing for NULL. Thread safety: any thread (atomic counts). */
UNFURL_API void unfurl_phantom_retain(unfurl_phantom_t* phantom);
UNFURL_API void unfurl_phantom_release(unfurl_phantom_t* phantom);

typedef struct unfurl_phantom_info {
  size_t struct_size;
  uint64_t segments;
  double sheet_length; /* arc length of the sheet (voxels) */
  double sheet_height;
  double wrap_spacing; /* distance between consecutive wraps */
  double ink_offset;   /* the ink layer's centre along the normal from the mid-surface (voxels) */
  int32_t has_volume;
  int32_t ink_width, ink_height; /* of the ground-truth ink image (0 without volume) */
  int32_t reserved_;
} unfurl_phantom_info_t;
/* Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_phantom_get_info(const unfurl_phantom_t* phantom, unfurl_phantom_info_t* info);
/* A new reference to segment `index`'s mesh (vertices in the volume's index space) and its name
 * ("segment_00", ...; borrowed). Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_phantom_get_segment(const unfurl_phantom_t* phantom, size_t index,
                                                      unfurl_mesh_t** mesh, const char** name);
/* Borrowed: the ground-truth sheet coordinates (s, h) of segment `index`, 2 doubles per vertex.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_phantom_get_sheet_coords(const unfurl_phantom_t* phantom, size_t index,
                                                           const double** coords, size_t* count);
/* A new reference to the CT volume (INVALID_ARGUMENT for a phantom made with with_volume = 0).
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_phantom_get_volume(const unfurl_phantom_t* phantom, unfurl_volume_t** volume);
/* Borrowed: the ground-truth ink image (255 = ink), width x height bytes row-major; pixel (x, y)
 * covers sheet s in [x, x + 1), h in [y, y + 1): row 0 (the first line) at the lowest slices, as
 * unfurl's default orientation reads it upright (README, "Orientation"). INVALID_ARGUMENT without volume.
 * Thread safety: any thread. */
UNFURL_API unfurl_status_t unfurl_phantom_get_ink_image(const unfurl_phantom_t* phantom, const uint8_t** pixels,
                                                        int32_t* width, int32_t* height);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* UNFURL_UNFURL_H */
