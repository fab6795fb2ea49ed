// unfurl info FILE: diagnostics of a segment mesh.

#include <cctype>

#include "cli.hpp"
#include "unfurl/segment/diagnostics.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/volume/ingest.hpp"
#include "unfurl/volume/volume.hpp"
#include "volume_args.hpp"

namespace unfurl::cli {

Json diagnosticsJson(const segment::MeshDiagnostics& d) {
  Json j;
  j["vertices"] = d.vertices;
  j["faces"] = d.faces;
  j["components"] = d.components;
  j["boundary_loops"] = d.boundaryLoops;
  j["boundary_loop_lengths"] = d.boundaryLoopLengths;
  j["euler_characteristic"] = d.eulerCharacteristic;
  j["genus"] = d.genus;
  j["non_manifold_edges"] = d.nonManifoldEdges;
  j["non_manifold_vertices"] = d.nonManifoldVertices;
  j["inconsistent_edges"] = d.inconsistentEdges;
  j["degenerate_faces"] = d.degenerateFaces;
  j["duplicate_faces"] = d.duplicateFaces;
  j["unreferenced_vertices"] = d.unreferencedVertices;
  j["nonfinite_vertices"] = d.nonfiniteVertices;
  j["area"] = d.area;
  if (d.bbox.empty()) {
    j["bbox"] = nullptr;
  } else {
    j["bbox"] = {{d.bbox.min.x, d.bbox.min.y, d.bbox.min.z}, {d.bbox.max.x, d.bbox.max.y, d.bbox.max.z}};
  }
  j["verdict"] = segment::verdictName(d.verdict);
  // Additional keys (the contract allows adding, never renaming).
  j["orientable"] = d.orientable;
  j["edges"] = d.edges;
  j["boundary_edges"] = d.boundaryEdges;
  j["stored_vertices"] = d.storedVertices;
  j["mean_edge_length"] = d.meanEdgeLength;
  return j;
}

namespace {

// .vdb: the volume's header and metadata (leaf data is not loaded).
int volumeInfo(const std::filesystem::path& path, const Args& args, const Output& out) {
  volume::OpenOptions options;
  options.gridName = args.value("grid");
  const volume::Volume v = volume::openVolume(path, options);
  if (args.json()) {
    printJson(volumeInfoJson(v.info()));
  } else {
    out.say(path.string() + " (OpenVDB, grid '" + v.info().gridName + "')");
    out.say(describeVolume(v.info()));
  }
  return kExitOk;
}

// A zarr store (folder or URL): the level's array, the pyramid, the voxel size.
int zarrInfo(const std::string& pathOrUrl, const Args& args, const Output& out) {
  std::vector<std::string> warnings;
  const volume::Volume v = openVolumeArg(pathOrUrl, args, out, &warnings);
  const volume::VolumeInfo& info = v.info();
  if (args.json()) {
    Json j = volumeInfoJson(info);
    j["format"] = info.format;
    j["level"] = info.level;
    j["levels"] = info.levelCount;
    for (const auto& [key, value] : info.metadata) j["metadata"][key] = value;
    j["warnings"] = warnings;
    printJson(j);
  } else {
    const auto meta = [&](const char* key) {
      const auto it = info.metadata.find(key);
      return it == info.metadata.end() ? std::string() : it->second;
    };
    out.say(pathOrUrl + " (zarr v" + meta("zarr:format") + ", array '" + info.gridName + "', level " +
            std::to_string(info.level) + " of " + std::to_string(info.levelCount) + ", shape " + meta("zarr:shape") +
            ", chunks " + meta("zarr:chunks") + ")");
    out.say(describeVolume(info) + (info.voxelSizeFromMetadata ? " (voxel size from OME metadata)" : ""));
  }
  return kExitOk;
}

// Scanner data (NRRD / MetaImage headers, TIFF stacks): what ingest would read.
int sourceInfo(const std::filesystem::path& path, const Args& args, const Output& out) {
  const volume::SourceInfo s = volume::probeSource(path);
  for (const auto& w : s.warnings) out.warn(w);
  if (args.json()) {
    Json j;
    j["kind"] = "volume_source";
    j["path"] = path.string();
    j["format"] = s.format;
    j["dims"] = s.dims;
    j["voxel_size_um"] = s.voxelSizeUm ? Json(*s.voxelSizeUm) : Json(nullptr);
    j["source_dtype"] = s.dtype;
    j["warnings"] = s.warnings;
    printJson(j);
  } else {
    out.say(path.string() + " (" + s.format + ", " + s.dtype + "): " + std::to_string(s.dims[0]) + " x " +
            std::to_string(s.dims[1]) + " x " + std::to_string(s.dims[2]) + " voxels" +
            (s.voxelSizeUm ? ", " + std::to_string(*s.voxelSizeUm) + " um" : std::string(", voxel size unknown")));
  }
  return kExitOk;
}

bool isVolumeSource(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".nrrd" || ext == ".nhdr" || ext == ".mhd" || ext == ".mha") return true;
  std::error_code ec;
  // A folder of slices (a tifxyz folder has x.tif, y.tif, z.tif instead); a multi-page TIFF.
  if (std::filesystem::is_directory(path, ec)) return !std::filesystem::exists(path / "x.tif", ec);
  return ext == ".tif" || ext == ".tiff";
}

}  // namespace

int runInfo(const std::vector<std::string>& arguments) {
  std::vector<OptionSpec> specs = {{"grid", 0, "NAME", "grid of a .vdb file (default: the first scalar grid)"}};
  specs.insert(specs.end(), kVolumeOpenOptions.begin(), kVolumeOpenOptions.end());
  Args args("info", "FILE [--json]   (a mesh, a tifxyz folder, a .vdb volume, a zarr store, or scanner data)", specs);
  if (!args.parse(arguments, 1, 1)) return kExitOk;
  const Output out{args.json(), args.quiet()};
  const std::filesystem::path path = args.positional()[0];
  const std::string& text = args.positional()[0];
  if (volume::isZarrFolder(path) || text.rfind("http://", 0) == 0 || text.rfind("https://", 0) == 0 ||
      text.rfind("s3://", 0) == 0) {
    return zarrInfo(text, args, out);
  }
  if (path.extension() == ".vdb") return volumeInfo(path, args, out);
  if (isVolumeSource(path)) return sourceInfo(path, args, out);
  ProgressBar bar(!args.quiet());
  segment::ReadOptions options;
  options.progress = bar.progress();
  const segment::ReadResult read = segment::readMesh(path, options);
  bar.finish();
  for (const auto& w : read.warnings) out.warn(path.string() + ": " + w);
  const segment::MeshDiagnostics d = segment::diagnose(read.mesh);
  if (args.json()) {
    Json j;
    j["kind"] = "mesh";
    j["path"] = path.string();
    j["format"] = segment::formatName(read.format);
    const Json diagnostics = diagnosticsJson(d);
    for (const auto& [key, value] : diagnostics.items()) j[key] = value;
    j["source_faces"] = read.sourceFaces;
    j["has_normals"] = read.mesh.hasNormals();
    j["has_uvs"] = read.mesh.hasUvs();
    j["warnings"] = read.warnings;
    printJson(j);
  } else {
    std::string title = path.string() + " (" + segment::formatName(read.format) + ")";
    if (read.sourceFaces != read.mesh.faceCount()) {
      title += ": " + std::to_string(read.sourceFaces) + " polygons in the file, fan-triangulated";
    }
    out.say(title);
    out.say(segment::describe(d));
  }
  return kExitOk;
}

}  // namespace unfurl::cli
