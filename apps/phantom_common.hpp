#pragma once
// What `unfurl phantom` and `unfurl demo` share: the phantom options, the set-up from them, the
// phantom's --json and its summary lines.
#include <filesystem>
#include <string>
#include <vector>

#include "cli.hpp"
#include "unfurl/phantom/demo.hpp"

namespace unfurl::cli {

/// The phantom's options (both commands take them all).
std::vector<OptionSpec> phantomOptions();
/// The set-up the options ask for, placed in index space. \throw UsageError for a negative seed.
phantom::PhantomSetup phantomSetupFromArgs(const Args& args);
/// The --json of a phantom run (and of the demo's segments when `flat` is not empty).
Json phantomJson(const std::filesystem::path& dir, const phantom::PhantomRun& run,
                 const std::vector<phantom::FlattenedSegment>& flat, double seconds);
/// The sheet line, the segment table and (with a volume) the volume and ink lines.
void printPhantomSummary(const Output& out, const std::filesystem::path& dir, const phantom::PhantomRun& run);

}  // namespace unfurl::cli
