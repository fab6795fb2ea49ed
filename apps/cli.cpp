#include "cli.hpp"

#include <tbb/global_control.h>
#include <tbb/info.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "help.hpp"
#include "unfurl/core/stream_reader.hpp"

namespace unfurl::cli {

int exitCodeFor(Status status) noexcept {
  switch (status) {
    case Status::Ok: return kExitOk;
    case Status::InvalidInput:
    case Status::Topology: return kExitInvalidInput;
    case Status::Io: return kExitIo;
    case Status::Solver: return kExitSolver;
    case Status::Cancelled: return kExitCancelled;
    case Status::OutOfMemory:
    case Status::Internal: break;
  }
  return kExitOther;
}

Args::Args(std::string command, std::string synopsis, std::vector<OptionSpec> options)
    : m_command(std::move(command)), m_synopsis(std::move(synopsis)), m_options(std::move(options)) {
  m_options.push_back({"output", 'o', "PATH", "output file or folder"});
  m_options.push_back({"threads", 0, "N", "worker threads (default: all cores; results do not depend on it)"});
  m_options.push_back({"json", 0, "", "print one machine-readable JSON object on stdout"});
  m_options.push_back({"quiet", 'q', "", "no progress, no human output"});
  m_options.push_back({"help", 'h', "", "show this help"});
}

const OptionSpec* Args::find(const std::string& name, char shortName) const {
  for (const auto& o : m_options) {
    if ((!name.empty() && o.name == name) || (shortName && o.shortName == shortName)) return &o;
  }
  return nullptr;
}

namespace {

// Edit distance (insert, delete, substitute, swap of neighbours) between two option names.
std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    for (std::size_t j = 1; j <= b.size(); ++j) {
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  }
  return d[a.size()][b.size()];
}

// The positional arguments a synopsis names before its options ("MESH", "SEG1 SEG2", "A B").
std::vector<std::string> positionalNames(const std::string& synopsis) {
  std::vector<std::string> names;
  std::istringstream words(synopsis);
  for (std::string w; words >> w;) {
    if (w.empty() || w[0] == '-' || w[0] == '[' || w[0] == '(') break;
    if (w == "export" || w == "import") continue;
    names.push_back(w);
  }
  return names;
}

}  // namespace

std::string Args::closestOption(const std::string& name) const {
  std::string best;
  std::size_t bestDistance = 3;  // at most 2 edits away, or a prefix of a longer name
  for (const auto& o : m_options) {
    std::size_t d = editDistance(name, o.name);
    if (name.size() >= 3 && o.name.rfind(name, 0) == 0) d = std::min<std::size_t>(d, 1);
    if (d < bestDistance) {
      bestDistance = d;
      best = o.name;
    }
  }
  return best;
}

bool Args::parse(const std::vector<std::string>& arguments, std::size_t minPositional, std::size_t maxPositional) {
  // --help wins over every other problem of the command line.
  for (const std::string& a : arguments) {
    if (a == "--help" || a == "-h") {
      m_values["help"] = "";
      std::printf("%s", usage().c_str());
      return false;
    }
  }
  for (std::size_t i = 0; i < arguments.size(); ++i) {
    const std::string& a = arguments[i];
    const OptionSpec* spec = nullptr;
    std::string inlineValue;
    bool hasInline = false;
    if (a.rfind("--", 0) == 0 && a.size() > 2) {
      std::string name = a.substr(2);
      if (const auto eq = name.find('='); eq != std::string::npos) {
        inlineValue = name.substr(eq + 1);
        name = name.substr(0, eq);
        hasInline = true;
      }
      spec = find(name, 0);
      if (!spec) {
        for (const RenamedOption& r : renamedOptions()) {
          if (r.command == m_command && r.oldName == name) {
            spec = find(std::string(r.newName), 0);
            if (spec) {
              std::fprintf(stderr, "unfurl: warning: --%s is now --%s in unfurl %s (the old name will go away)\n",
                           name.c_str(), spec->name.c_str(), m_command.c_str());
            }
          }
        }
      }
      if (!spec) {
        const std::string near = closestOption(name);
        throw UsageError("unknown option '--" + name + "'" + (near.empty() ? "" : " (did you mean '--" + near + "'?)"));
      }
    } else if (a.size() == 2 && a[0] == '-' && a[1] != '-') {
      spec = find("", a[1]);
      if (!spec) throw UsageError("unknown option '" + a + "'");
    } else {
      m_positional.push_back(a);
      continue;
    }
    std::string value;
    if (!spec->valueName.empty()) {
      if (hasInline) {
        value = inlineValue;
      } else {
        if (i + 1 >= arguments.size()) {
          throw UsageError("option '--" + spec->name + "' needs a value (" + spec->valueName + ")");
        }
        value = arguments[++i];
      }
    } else if (hasInline) {
      throw UsageError("option '--" + spec->name + "' takes no value");
    }
    m_values[spec->name] = value;
  }
  if (m_positional.size() < minPositional) {
    const std::vector<std::string> names = positionalNames(m_synopsis);
    const std::size_t k = m_positional.size();
    throw UsageError("missing argument " + (k < names.size() ? names[k] : std::to_string(k + 1)) + " (usage: unfurl " +
                     m_command + " " + m_synopsis + ")");
  }
  if (m_positional.size() > maxPositional) {
    throw UsageError("unexpected argument '" + m_positional[maxPositional] + "'");
  }
  applyThreads(*this);
  return true;
}

std::string Args::value(const std::string& name, const std::string& fallback) const {
  const auto it = m_values.find(name);
  return it == m_values.end() ? fallback : it->second;
}

double Args::number(const std::string& name, double fallback) const {
  const auto it = m_values.find(name);
  if (it == m_values.end()) return fallback;
  double v = 0;
  if (!parseNumber(it->second, v) || !std::isfinite(v)) {
    throw UsageError("option '--" + name + "' needs a number, got " + quoteToken(it->second));
  }
  return v;
}

long long Args::integer(const std::string& name, long long fallback) const {
  const auto it = m_values.find(name);
  if (it == m_values.end()) return fallback;
  std::int64_t v = 0;
  if (!parseNumber(it->second, v)) {
    throw UsageError("option '--" + name + "' needs a whole number, got " + quoteToken(it->second));
  }
  return v;
}

namespace {

// Wraps `text` at `width` columns, each line indented by `indent` spaces.
std::string wrap(std::string_view text, std::size_t width, std::size_t indent) {
  std::string out, line;
  std::istringstream words{std::string(text)};
  for (std::string w; words >> w;) {
    if (!line.empty() && indent + line.size() + 1 + w.size() > width) {
      out += std::string(indent, ' ') + line + "\n";
      line.clear();
    }
    line += (line.empty() ? "" : " ") + w;
  }
  if (!line.empty()) out += std::string(indent, ' ') + line + "\n";
  return out;
}

}  // namespace

std::string Args::usage() const {
  std::ostringstream out;
  out << "usage: unfurl " << m_command << " " << m_synopsis << "\n";
  const CommandHelp& help = commandHelp(m_command);
  if (!help.description.empty()) out << "\n" << wrap(help.description, 100, 0);
  for (std::string_view group : kOptionGroups) {
    bool header = false;
    for (const auto& o : m_options) {
      if (optionGroup(o.name) != group) continue;
      if (!header) {
        out << "\n" << group << ":\n";
        header = true;
      }
      std::string left = "  ";
      left += o.shortName ? std::string("-") + o.shortName + ", " : "    ";
      left += "--" + o.name;
      if (!o.valueName.empty()) left += " " + o.valueName;
      if (left.size() < 30) left.resize(30, ' ');
      out << left << " " << o.help << "\n";
    }
  }
  if (!help.examples.empty()) {
    out << "\nexamples:\n";
    for (std::string_view e : help.examples) out << "  " << e << "\n";
  }
  return out.str();
}

void Output::say(const std::string& line) const {
  if (quiet) return;
  std::FILE* stream = json ? stderr : stdout;
  std::fprintf(stream, "%s\n", line.c_str());
}

void Output::warn(const std::string& line) const {
  if (!quiet) std::fprintf(stderr, "unfurl: warning: %s\n", line.c_str());
}

namespace {
std::atomic<bool> g_interrupted{false};
extern "C" void onSigint(int) {
  if (g_interrupted.exchange(true)) {
    std::signal(SIGINT, SIG_DFL);
    std::raise(SIGINT);
  }
}
}  // namespace

void installInterruptHandler() { std::signal(SIGINT, onSigint); }
bool interrupted() noexcept { return g_interrupted.load(); }

ProgressBar::ProgressBar(bool enabled) : m_enabled(enabled && ::isatty(STDERR_FILENO)) {}
ProgressBar::~ProgressBar() { finish(); }

Progress ProgressBar::progress() {
  return Progress([this](double fraction, std::string_view stage) {
    if (m_enabled) {
      const double now = nowSeconds();
      if (now - m_lastDraw >= 0.1 || fraction >= 1.0) {
        m_lastDraw = now;
        constexpr int width = 30;
        const int filled = int(fraction * width + 0.5);
        std::fprintf(stderr, "\r[%s%s] %3d%% %-40.*s", std::string(std::size_t(filled), '#').c_str(),
                     std::string(std::size_t(width - filled), ' ').c_str(), int(fraction * 100 + 0.5),
                     int(std::min<std::size_t>(stage.size(), 40)), stage.data());
        std::fflush(stderr);
        m_drawn = true;
      }
    }
    return !interrupted();
  });
}

void ProgressBar::finish() {
  if (m_drawn) {
    std::fprintf(stderr, "\r%80s\r", "");
    std::fflush(stderr);
    m_drawn = false;
  }
}

void applyThreads(const Args& args) {
  static std::unique_ptr<tbb::global_control> control;
  const long long n = args.integer("threads", 0);
  if (n < 0) throw UsageError("--threads must be ≥ 0");
  if (n > 0) {
    control = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(n));
  }
}

void printJson(const Json& object) { std::cout << object.dump(2) << std::endl; }

double nowSeconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

double peakRssMb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

}  // namespace unfurl::cli
