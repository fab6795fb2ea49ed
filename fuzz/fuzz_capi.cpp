// libFuzzer harness of the C API's file-parsing entry points (UNFURL_FUZZ_CAPI = Mesh or Volume),
// called as a lab tool calls them, through libunfurl's status codes:
//   Mesh:   unfurl_mesh_load of one file, its format recognised from its first bytes ("ply",
//           "OFF"/"COFF", an ascii "solid" or a binary STL's size, else OBJ); an input made of
//           fuzz::kSeparator-joined parts is a tifxyz folder (meta.json, x.tif, y.tif, z.tif, mask.tif).
//   Volume: unfurl_volume_open of a .vdb (OpenVDB's magic first; delayed loading on and off), else
//           unfurl_volume_ingest in memory of NRRD ("NRRD"), TIFF (a byte-order mark, or a stack's
//           meta.json) or MetaImage, laid out by fuzz::writeVolumeInput (attached or detached data,
//           slice folders); then every accepted volume's info and (unless delay-loaded) samples.
// A refusal must be INVALID_INPUT, IO or (meshes) TOPOLOGY, with a message naming the input;
// INVALID_ARGUMENT, INTERNAL, OUT_OF_MEMORY or an empty message abort. What is accepted must hold
// the API's promises (faces index existing vertices, every array finite; a volume of non-zero
// size whose info and samples can be queried).

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <string_view>

#include "fuzz_support.hpp"
#include "unfurl/unfurl.h"

namespace {

namespace fs = std::filesystem;
enum class Kind { Mesh, Volume };
constexpr Kind kKind = Kind::UNFURL_FUZZ_CAPI;

unfurl_context_t* context() {
  static unfurl_context_t* const ctx = [] {
    unfurl_context_options_t options;
    unfurl_context_options_init(&options, sizeof options);
    options.threads = 1;
    options.log_level = UNFURL_LOG_OFF;  // accepted oddities are warnings: not this harness's business
    unfurl_context_t* c = nullptr;
    if (unfurl_context_create(&options, &c) != UNFURL_STATUS_OK) unfurl::fuzz::fail("unfurl_context_create failed");
    return c;
  }();
  return ctx;
}

void checkRefusal(unfurl_status_t status, const fs::path& input) {
  const bool expected = status == UNFURL_STATUS_INVALID_INPUT || status == UNFURL_STATUS_IO ||
                        (kKind == Kind::Mesh && status == UNFURL_STATUS_TOPOLOGY);
  if (!expected) {
    std::fprintf(stderr, "status %s: %s\n", unfurl_status_string(status), unfurl_last_error(context()));
    unfurl::fuzz::fail("a malformed input got a status other than INVALID_INPUT, IO or TOPOLOGY");
  }
  const std::string message = unfurl_last_error(context());
  if (message.find(input.filename().string()) == std::string::npos) {
    std::fprintf(stderr, "message: %s\n", message.c_str());
    unfurl::fuzz::fail("the error message does not name the input");
  }
}

fs::path writeMeshInput(std::string_view input) {
  if (input.find(unfurl::fuzz::kSeparator) != std::string_view::npos) return unfurl::fuzz::writeTifxyzInput(input);
  const bool binaryStl = input.size() >= 84 && (input.size() - 84) % 50 == 0;
  const char* ext = input.starts_with("ply")                                       ? "ply"
                    : input.starts_with("OFF") || input.starts_with("COFF")        ? "off"
                    : input.starts_with("solid") || (binaryStl && input[0] != 'v') ? "stl"
                                                                                   : "obj";
  unfurl::fuzz::clearScratch();
  const fs::path path = unfurl::fuzz::scratchDir() / (std::string("mesh.") + ext);
  unfurl::fuzz::writeFile(path, input);
  return path;
}

void fuzzMesh(std::string_view input) {
  const fs::path path = writeMeshInput(input);
  unfurl_mesh_load_options_t options;
  unfurl_mesh_load_options_init(&options, sizeof options);
  options.tifxyz_check_scale = input.size() % 2 == 0;
  options.stl_weld_tolerance = input.size() % 3 == 0 ? 0.01 : 0.0;
  unfurl_mesh_t* mesh = nullptr;
  const unfurl_status_t status = unfurl_mesh_load(context(), path.c_str(), &options, &mesh);
  if (status != UNFURL_STATUS_OK) {
    if (mesh != nullptr) unfurl::fuzz::fail("a failed load returned a mesh");
    checkRefusal(status, path);
    return;
  }
  std::size_t vertices = 0, faces = 0;
  const double *positions = nullptr, *normals = nullptr, *uvs = nullptr;
  const std::uint32_t* indices = nullptr;
  if (unfurl_mesh_get_counts(mesh, &vertices, &faces) != UNFURL_STATUS_OK ||
      unfurl_mesh_get_positions(mesh, &positions) != UNFURL_STATUS_OK ||
      unfurl_mesh_get_faces(mesh, &indices) != UNFURL_STATUS_OK ||
      unfurl_mesh_get_normals(mesh, &normals) != UNFURL_STATUS_OK ||
      unfurl_mesh_get_uvs(mesh, &uvs) != UNFURL_STATUS_OK)
    unfurl::fuzz::fail("a query of a loaded mesh failed");
  if (faces == 0 || vertices == 0) unfurl::fuzz::fail("a mesh without faces was loaded");
  for (std::size_t i = 0; i < 3 * faces; ++i)
    if (indices[i] >= vertices) unfurl::fuzz::fail("a face indexes a missing vertex");
  for (std::size_t i = 0; i < 3 * vertices; ++i) {
    if (!std::isfinite(positions[i]) || (normals != nullptr && !std::isfinite(normals[i])))
      unfurl::fuzz::fail("a non-finite position or normal");
  }
  for (std::size_t i = 0; uvs != nullptr && i < 2 * vertices; ++i)
    if (!std::isfinite(uvs[i])) unfurl::fuzz::fail("a non-finite uv");
  unfurl_mesh_release(mesh);
}

void fuzzVolume(std::string_view input) {
  // The format from the first part's first bytes; the readers' inputs laid out as fuzz_volume's.
  using unfurl::fuzz::VolumeFormat;
  const bool vdb = input.starts_with(std::string_view("\x20\x42\x44\x56", 4));
  fs::path path;
  if (vdb) {
    unfurl::fuzz::clearScratch();
    path = unfurl::fuzz::scratchDir() / "volume.vdb";
    unfurl::fuzz::writeFile(path, input);
  } else {
    const VolumeFormat format = input.starts_with("NRRD") ? VolumeFormat::Nrrd
                                : input.starts_with("II") || input.starts_with("MM") || input.starts_with("{")
                                    ? VolumeFormat::Tiff
                                    : VolumeFormat::MetaImage;
    path = unfurl::fuzz::writeVolumeInput(input, format);
  }
  unfurl_volume_t* volume = nullptr;
  unfurl_status_t status;
  // Delayed loading: the open checks the topology; a leaf's data is read when first sampled, and
  // OpenVDB 10 is not exception-safe there (a corrupt chunk leaves the leaf half-loaded), so only
  // fully loaded volumes are sampled (docs/RELIABILITY.md).
  bool sample = true;
  if (vdb) {
    unfurl_volume_open_options_t options;
    unfurl_volume_open_options_init(&options, sizeof options);
    options.delayed_load = input.size() % 2;
    sample = options.delayed_load == 0;
    status = unfurl_volume_open(context(), path.c_str(), &options, &volume);
  } else {
    status = unfurl_volume_ingest(context(), path.c_str(), nullptr, nullptr, &volume);
  }
  if (status != UNFURL_STATUS_OK) {
    if (volume != nullptr) unfurl::fuzz::fail("a failed open returned a volume");
    checkRefusal(status, path);
    return;
  }
  unfurl_volume_info_t info;
  info.struct_size = sizeof info;
  if (unfurl_volume_get_info(volume, &info) != UNFURL_STATUS_OK) unfurl::fuzz::fail("unfurl_volume_get_info failed");
  // Every size at least 1, or an empty volume (a grid without active voxels): all 0.
  const bool empty = info.dims[0] == 0 && info.dims[1] == 0 && info.dims[2] == 0;
  if (!empty && (info.dims[0] < 1 || info.dims[1] < 1 || info.dims[2] < 1))
    unfurl::fuzz::fail("a volume whose extent is not a box");
  if (!sample) return unfurl_volume_release(volume);
  // The corners and the centre of the extent, and a point outside.
  double points[3 * 4];
  for (int a = 0; a < 3; ++a) {
    points[a] = info.index_min[a];
    points[3 + a] = info.index_min[a] + info.dims[a] - 1.0;
    points[6 + a] = info.index_min[a] + 0.5 * info.dims[a];
    points[9 + a] = info.index_min[a] - 10.0;
  }
  float values[4];
  if (unfurl_volume_sample(volume, nullptr, 4, points, values) != UNFURL_STATUS_OK) {
    std::fprintf(stderr, "%s\n", unfurl_last_error(context()));
    unfurl::fuzz::fail("sampling an opened volume failed");
  }
  unfurl_volume_release(volume);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  if (kKind == Kind::Mesh) {
    fuzzMesh(input);
  } else {
    fuzzVolume(input);
  }
  return 0;
}
