#pragma once
// Internal: OME-Zarr (NGFF) "multiscales" metadata, 0.4 (v2 ".zattrs") and 0.5 (v3 "zarr.json"
// attributes.ome). No JSON library in this header.

#include <optional>
#include <string>
#include <vector>

namespace unfurl::volume::zarr {

struct OmeAxis {
  std::string name, type, unit;
};

struct OmeDataset {
  std::string path;
  /// Per array axis: world = index × scale + translation (the dataset's "coordinateTransformations"
  /// combined with the multiscale's own, as the spec orders them). Empty: not given (identity).
  std::vector<double> scale, translation;
};

struct OmeMultiscale {
  std::string version;
  std::vector<OmeAxis> axes;         ///< one per array axis (may be empty for pre-0.4 data)
  std::vector<OmeDataset> datasets;  ///< level 0 first (highest resolution)
};

/// `attributes` is the JSON object holding "multiscales" (v2 .zattrs, or v3 attributes.ome with
/// its "version"). Returns nullopt if it has no "multiscales"; uses the first multiscale.
/// \throw InvalidInputError naming `where` and the field on malformed metadata.
std::optional<OmeMultiscale> parseOmeMultiscales(const std::string& attributes, const std::string& where);

/// Micrometres per unit of an OME axis unit ("micrometer", "nanometer", "millimeter", ...);
/// nullopt for an unknown or empty unit.
std::optional<double> micrometresPerUnit(const std::string& unit);

}  // namespace unfurl::volume::zarr
