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

/// Opens pathOrUrl with volume::openAnyVolume and the options above.
/// \throw UsageError for a malformed option value.
volume::Volume openVolumeArg(const std::string& pathOrUrl, const Args& args);

}  // namespace unfurl::cli
