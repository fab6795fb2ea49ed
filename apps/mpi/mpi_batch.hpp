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
#include <optional>
#include <string>
#include <vector>

#include "cli.hpp"

namespace unfurl::cli::mpi {

struct BatchJob {
  std::string name;                    ///< "name", else "job N"
  std::vector<std::string> arguments;  ///< render's arguments
  std::filesystem::path output;        ///< "output", else "layers": what --resume looks for
  std::filesystem::path segment;       ///< "segment"
  double scale = 1.0;                  ///< options.scale: output pixels per voxel
  /// "split": true, every rank renders units of it; false, one rank renders it whole; absent
  /// (nullopt): decided by its estimated size (assignBatchJobs).
  std::optional<bool> split;
};

/// \throw IoError when unreadable; InvalidInputError naming the manifest, the job and the field.
std::vector<BatchJob> readManifest(const std::filesystem::path& path);

/// The rank that renders each job whole, or -1 for a job split into units over every rank. A job
/// is split when the manifest says so or, without "split", when its estimated output (the
/// segment's 3D area × scale², what a flattening that keeps area gives) is at least
/// `splitPixels`. The whole jobs go to the ranks largest first, each to the rank with the least
/// estimated work so far (longest processing time first); then, while it shortens the batch (the
/// busiest rank's whole jobs plus every split job's 1/ranks share), one whole job of the busiest
/// rank is split instead (never one the manifest says "split": false). `estimates` receives each
/// job's estimated pixels. \throw what reading a segment throws, naming the job.
std::vector<int> assignBatchJobs(const std::vector<BatchJob>& jobs, int ranks, double splitPixels,
                                 std::vector<double>& estimates);

/// One job's record in the batch summary, from its render --json summary: name, arguments, output,
/// sizes, covered pixels, bytes read, units, seconds, warnings.
Json batchJobRecord(const BatchJob& job, const Json& summary);

/// The human table of the records.
std::string batchTable(const Json& records);

}  // namespace unfurl::cli::mpi
