#include "cli.hpp"

#include <tbb/global_control.h>
#include <tbb/info.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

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

bool Args::parse(const std::vector<std::string>& arguments, std::size_t minPositional, std::size_t maxPositional) {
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
      if (!spec) throw UsageError("unknown option '--" + name + "'");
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
        if (i + 1 >= arguments.size()) throw UsageError("option '--" + spec->name + "' needs a value");
        value = arguments[++i];
      }
    } else if (hasInline) {
      throw UsageError("option '--" + spec->name + "' takes no value");
    }
    m_values[spec->name] = value;
  }
  if (helpRequested()) {
    std::printf("%s", usage().c_str());
    return false;
  }
  if (m_positional.size() < minPositional) throw UsageError("missing argument");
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

std::string Args::usage() const {
  std::ostringstream out;
  out << "usage: unfurl " << m_command << " " << m_synopsis << "\n\noptions:\n";
  for (const auto& o : m_options) {
    std::string left = "  ";
    left += o.shortName ? std::string("-") + o.shortName + ", " : "    ";
    left += "--" + o.name;
    if (!o.valueName.empty()) left += " " + o.valueName;
    if (left.size() < 30) left.resize(30, ' ');
    out << left << " " << o.help << "\n";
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
