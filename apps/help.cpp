#include "help.hpp"

#include <map>

namespace unfurl::cli {

const CommandHelp& commandHelp(std::string_view command) {
  static const std::map<std::string_view, CommandHelp> help = {
      {"demo",
       {"Runs the whole pipeline on the built-in scroll phantom: generates the segments and the CT volume "
        "with their ground truth, flattens every segment with ABF++, renders its recto and merges all "
        "segments into one canvas, measuring each stage against the ground truth.",
        {"unfurl demo", "unfurl demo -o /tmp/demo --threads 2", "unfurl demo --json > demo.json"}}},
      {"phantom",
       {"Generates the synthetic scroll phantom: an Archimedean spiral sheet cut into overlapping segments "
        "(OBJ) with ground-truth sheet coordinates, and (unless --no-volume) its CT volume (volume.vdb) and "
        "ground-truth ink image.",
        {"unfurl phantom -o phantom", "unfurl phantom -o small --turns 2 --height 120 --no-volume"}}},
      {"info",
       {"Describes a segment mesh (topology, geometry, verdict: disk, closed, non_manifold, ...), a volume "
        "(.vdb: dims, voxel size, statistics, without loading voxels) or scanner data (what ingest would "
        "read).",
        {"unfurl info segment.obj", "unfurl info volume.vdb --json", "unfurl info scan_tiffs/"}}},
      {"ingest",
       {"Converts scanner data (a TIFF stack folder or multi-page TIFF, NRRD, MetaImage) into an OpenVDB "
        "volume slice by slice, with voxel size and intensity statistics in its metadata.",
        {"unfurl ingest scan_tiffs/ -o scan.vdb --voxel-size 7.91",
         "unfurl ingest scan.nrrd -o crop.vdb --crop 0,0,0,512,512,256 --downsample 2"}}},
      {"render",
       {"Renders the texture of a segment from a volume: the segment is flattened (--method, default abfpp) "
        "or uses its own texture coordinates (--uv-from-mesh), then every output pixel samples the volume "
        "along the surface normal (--sampling, --filter) and the tiles stream into a tiled TIFF or OpenEXR.",
        {"unfurl render --volume scan.vdb --mesh segment.obj -o segment.tif --preview segment.png",
         "unfurl render --volume scan.vdb --mesh seg.obj --uv-from-mesh --sampling intersection -o seg.exr",
         "unfurl render --volume scan.vdb --mesh seg.obj --layers layers/ --layer-count 21"}}},
      {"ppm",
       {"ppm export writes a segment's per-pixel map (Volume Cartographer's .ppm) on the output grid of a "
        "flattening; ppm import renders such a map from a volume through the same pipeline as render.",
        {"unfurl ppm export segment.obj -o segment.ppm",
         "unfurl ppm import segment.ppm --volume scan.vdb -o segment.tif"}}},
      {"ppm export",
       {"Writes a segment's per-pixel map (Volume Cartographer's .ppm: 3D point and normal per output "
        "pixel) on the output grid of a flattening or of the mesh's own uv.",
        {"unfurl ppm export segment.obj -o segment.ppm", "unfurl ppm export flat.obj --uv-from-mesh -o flat.ppm"}}},
      {"ppm import",
       {"Renders a per-pixel map (.ppm) from a volume: the map's grid is the output grid, read by bands of "
        "tile rows; the sampling options are render's.",
        {"unfurl ppm import segment.ppm --volume scan.vdb -o segment.tif",
         "unfurl ppm import segment.ppm --volume scan.vdb --layers layers.exr"}}},
      {"flatten",
       {"Flattens a segment mesh into the plane with one method (ABF, ABF++, LSCM, the mass-spring model or "
        "the isometric solver), measures the distortion and writes an OBJ with texture coordinates in voxel "
        "units and a JSON sidecar. A method that does not converge falls back to LSCM and says so.",
        {"unfurl flatten segment.obj -o flat.obj",
         "unfurl flatten segment.ply --method isometric --images errors/ --json",
         "unfurl flatten segment.obj --method lscm --pins 0,120 -o flat.obj"}}},
      {"metrics",
       {"Measures the distortion of a mesh's own texture coordinates (Sander L2/Linf stretch, F(M), E(M), "
        "flips, ...) and optionally writes the error images.",
        {"unfurl metrics flat.obj", "unfurl metrics flat.obj --images errors/ --json"}}},
      {"compare",
       {"Runs every method on every mesh, each in its own process, and writes the paper's tables (tables.md, "
        "tables.csv), report.json and per mesh and method the flattened OBJ, error images and a wireframe.",
        {"unfurl compare a.obj b.off -o compare/", "unfurl compare seg.obj --methods abfpp,lscm -o out/"}}},
      {"overlap",
       {"Finds where two segments overlap (closest points within a distance tolerance, normals agreeing) and "
        "reports the overlap's area on each, its fraction of each segment and the distances.",
        {"unfurl overlap a.obj b.obj", "unfurl overlap a.obj b/ --distance-tolerance 3 --json"}}},
      {"merge",
       {"Places overlapping segments in one canvas from their overlaps (robust least squares, optionally "
        "seam-aware re-flattening) and reports the seam; with --volume also renders the merged canvas.",
        {"unfurl merge a.obj b.obj c.obj -o merged/",
         "unfurl merge a.obj b.obj --seam-aware -o merged/ --report seams.json",
         "unfurl merge a.obj b.obj --volume scan.vdb -o merged.tif --blend feather --preview merged.png"}}},
  };
  static const CommandHelp none;
  const auto it = help.find(command);
  return it == help.end() ? none : it->second;
}

std::string_view optionGroup(std::string_view option) {
  static const std::map<std::string_view, std::string_view> groups = {
      // inputs
      {"volume", "inputs"},
      {"mesh", "inputs"},
      {"neighbours", "inputs"},
      {"uv-from-mesh", "inputs"},
      {"grid", "inputs"},
      {"crop", "inputs"},
      {"voxel-size", "inputs"},
      {"tifxyz-scale", "inputs"},
      {"level", "inputs"},
      {"axis", "inputs"},
      // method
      {"method", "method"},
      {"methods", "method"},
      {"sampling", "method"},
      {"filter", "method"},
      {"radius", "method"},
      {"interval", "method"},
      {"direction", "method"},
      {"offset", "method"},
      {"interpolation", "method"},
      {"max-iterations", "method"},
      {"gradient-tolerance", "method"},
      {"uniform-weights", "method"},
      {"pins", "method"},
      {"no-fallback", "method"},
      {"no-upright", "method"},
      {"no-align", "method"},
      {"clamp-to-neighbours", "method"},
      {"margin", "method"},
      {"spacing-max", "method"},
      {"seam-aware", "method"},
      {"seam-weight", "method"},
      {"model", "method"},
      {"warp", "method"},
      {"fixed", "method"},
      {"distance-tolerance", "method"},
      {"sample-spacing", "method"},
      {"max-angle", "method"},
      {"blend", "method"},
      {"feather-width", "method"},
      {"threshold", "method"},
      {"downsample", "method"},
      {"up", "method"},
      {"flip", "method"},
      {"flip-normals", "method"},
      {"orient-normals", "method"},
      {"repair", "method"},
      // output
      {"output", "output"},
      {"json", "output"},
      {"quiet", "output"},
      {"preview", "output"},
      {"mask", "output"},
      {"layers", "output"},
      {"layer-count", "output"},
      {"bit-depth", "output"},
      {"compression", "output"},
      {"exr-compression", "output"},
      {"spacing-map", "output"},
      {"spacing-back-map", "output"},
      {"images", "output"},
      {"report", "output"},
      {"sources", "output"},
      {"scale", "output"},
      {"half", "output"},
      {"no-compress", "output"},
      {"levels", "output"},
      {"chunks", "output"},
      {"compressor", "output"},
      // performance
      {"threads", "performance"},
      {"blas-threads", "performance"},
      {"tile", "performance"},
      {"cache-mb", "performance"},
      {"cache-dir", "performance"},
      {"transfers", "performance"},
      {"insecure", "inputs"},
      {"zarr-array", "inputs"},
      {"zarr-origin", "inputs"},
  };
  const auto it = groups.find(option);
  return it == groups.end() ? "other" : it->second;
}

const std::vector<RenamedOption>& renamedOptions() {
  static const std::vector<RenamedOption> renamed = {
      {"render", "flatten", "method"},
      {"ppm export", "flatten", "method"},
      {"merge", "flatten", "method"},
      {"ppm import", "method", "sampling"},
      {"render", "spacing", "spacing-map"},
      {"render", "spacing-back", "spacing-back-map"},
      {"flatten", "tolerance", "gradient-tolerance"},
      {"overlap", "tolerance", "distance-tolerance"},
      {"merge", "tolerance", "distance-tolerance"},
      {"overlap", "spacing", "sample-spacing"},
      {"merge", "spacing", "sample-spacing"},
      {"merge", "composite", "blend"},
      {"merge", "feather", "feather-width"},
  };
  return renamed;
}

}  // namespace unfurl::cli
