#pragma once
// The one way CLI commands open a volume: a .vdb, a zarr folder or a zarr URL, with the zarr
// options --level, --voxel-size, --cache-mb and --zarr-array (ignored for a .vdb).

#include <string>
#include <vector>

#include "cli.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::cli {

/// --level N, --voxel-size UM, --cache-mb MB, --zarr-array PATH.
extern const std::vector<OptionSpec> kVolumeOpenOptions;

/// Opens pathOrUrl with volume::openAnyVolume and the options above. The volume's warnings
/// (VolumeInfo::warnings) are printed through `out`, named by the volume (a zarr store by its
/// name without the credentials a URL may hold), and appended to `warnings` when given (the
/// command's --json "warnings").
/// \throw UsageError for a malformed option value.
volume::Volume openVolumeArg(const std::string& pathOrUrl, const Args& args, const Output& out,
                             std::vector<std::string>* warnings = nullptr);

}  // namespace unfurl::cli
