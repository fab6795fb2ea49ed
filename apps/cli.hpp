#pragma once
// Shared plumbing of the CLI subcommands: argument parsing with the common flags, the progress
// bar (on a terminal only), JSON output and the mapping of errors to exit codes.

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "unfurl/core/error.hpp"
#include "unfurl/core/progress.hpp"

namespace unfurl::cli {

using Json = nlohmann::ordered_json;

/// Exit codes (docs/FORMATS.md).
enum ExitCode : int {
  kExitOk = 0,
  kExitOther = 1,
  kExitUsage = 2,
  kExitInvalidInput = 3,
  kExitIo = 4,
  kExitSolver = 5,
  kExitCancelled = 6,
};
int exitCodeFor(Status status) noexcept;

/// A bad command line: printed with the usage, exit code 2.
class UsageError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

struct OptionSpec {
  std::string name;       ///< long name without dashes ("turns")
  char shortName = 0;     ///< single-letter alias or 0
  std::string valueName;  ///< empty for a flag without value
  std::string help;
};

/// Parsed command line of one subcommand. Every subcommand accepts the common flags
/// -o/--output PATH, --threads N, --json, --quiet, -h/--help.
class Args {
public:
  Args(std::string command, std::string synopsis, std::vector<OptionSpec> options);
  /// Parses and applies --threads. Returns false when --help was given: the usage is then printed
  /// on stdout and the command returns kExitOk.
  /// \throw UsageError for unknown options, missing values or (with maxPositional) extra arguments.
  bool parse(const std::vector<std::string>& arguments, std::size_t minPositional, std::size_t maxPositional);

  bool has(const std::string& name) const { return m_values.count(name) > 0; }
  std::string value(const std::string& name, const std::string& fallback = "") const;
  double number(const std::string& name, double fallback) const;
  long long integer(const std::string& name, long long fallback) const;
  const std::vector<std::string>& positional() const { return m_positional; }
  bool json() const { return has("json"); }
  bool quiet() const { return has("quiet"); }
  bool helpRequested() const { return has("help"); }
  std::string usage() const;

private:
  const OptionSpec* find(const std::string& name, char shortName) const;
  /// The option whose name is nearest to `name` (a typo or a prefix), or "" when none is near.
  std::string closestOption(const std::string& name) const;

  std::string m_command, m_synopsis;
  std::vector<OptionSpec> m_options;
  std::map<std::string, std::string> m_values;
  std::vector<std::string> m_positional;
};

/// Human output of a subcommand: goes to stdout unless --json (then stderr) and never with --quiet.
struct Output {
  bool json = false;
  bool quiet = false;
  /// Prints a human line (suppressed by --quiet; on stderr when stdout carries JSON).
  void say(const std::string& line) const;
  /// Prints a warning on stderr (suppressed by --quiet).
  void warn(const std::string& line) const;
};

/// A progress bar on stderr when it is a terminal (and not --quiet); silent otherwise. SIGINT
/// (Ctrl-C) cancels the operation through the returned Progress.
class ProgressBar {
public:
  explicit ProgressBar(bool enabled);
  ~ProgressBar();
  Progress progress();
  void finish();

private:
  bool m_enabled;
  bool m_drawn = false;
  double m_lastDraw = -1.0;
};

/// Installs the SIGINT handler (first Ctrl-C cancels, the second one kills).
void installInterruptHandler();
bool interrupted() noexcept;

/// Applies --threads (0 or absent = all cores) for the rest of the process.
void applyThreads(const Args& args);

/// Prints a JSON object on stdout (one line per key for readability, stable key order).
void printJson(const Json& object);

/// Wall-clock seconds since an arbitrary epoch.
double nowSeconds();
/// Peak resident set size of this process in MB (VmHWM).
double peakRssMb();

// Subcommands: each returns the exit code.
int runInfo(const std::vector<std::string>& arguments);
int runPhantom(const std::vector<std::string>& arguments);
int runDemo(const std::vector<std::string>& arguments);
int runFlatten(const std::vector<std::string>& arguments);
int runMetrics(const std::vector<std::string>& arguments);
int runCompare(const std::vector<std::string>& arguments);
int runIngest(const std::vector<std::string>& arguments);
int runRender(const std::vector<std::string>& arguments);
int runPpm(const std::vector<std::string>& arguments);
int runOverlap(const std::vector<std::string>& arguments);
int runMerge(const std::vector<std::string>& arguments);

}  // namespace unfurl::cli

namespace unfurl::segment {
struct MeshDiagnostics;
}
namespace unfurl::cli {
/// The keys of `unfurl info MESH --json` (FORMATS.md) for a diagnosed mesh, without kind/path.
Json diagnosticsJson(const segment::MeshDiagnostics& d);
}  // namespace unfurl::cli

namespace unfurl::volume {
struct VolumeInfo;
}

namespace unfurl::cli {
/// The keys of `unfurl info VOLUME --json` (FORMATS.md), kind and path included.
Json volumeInfoJson(const volume::VolumeInfo& v);
/// Two human lines about a volume.
std::string describeVolume(const volume::VolumeInfo& v);
}  // namespace unfurl::cli
