#pragma once
// unfurl-mpi batch: the manifest (docs/FORMATS.md, "unfurl-mpi batch") and the summary's records.
//
//   {"jobs": [{"name": "seg0", "volume": "scan.zarr", "segment": "seg0.obj", "output": "seg0.tif",
//              "options": {"scale": 2, "method": "lscm"}}, ...]}
//
// Each job is `unfurl render --volume VOLUME --mesh SEGMENT -o OUTPUT [--layers LAYERS] OPTIONS`
// (options: render's, as an object — true adds a flag — or as a list of arguments); paths are
// taken as given (relative to the working directory, like the command line's).

#include <filesystem>
#include <string>
#include <vector>

#include "cli.hpp"

namespace unfurl::cli::mpi {

struct BatchJob {
  std::string name;                    ///< "name", else "job N"
  std::vector<std::string> arguments;  ///< render's arguments
  std::filesystem::path output;        ///< "output", else "layers": what --resume looks for
};

/// \throw IoError when unreadable; InvalidInputError naming the manifest, the job and the field.
std::vector<BatchJob> readManifest(const std::filesystem::path& path);

/// One job's record in the batch summary, from its render --json summary: name, arguments, output,
/// sizes, covered pixels, bytes read, units, seconds, warnings.
Json batchJobRecord(const BatchJob& job, const Json& summary);

/// The human table of the records.
std::string batchTable(const Json& records);

}  // namespace unfurl::cli::mpi
