#include "unfurl/core/log.hpp"

#include <atomic>
#include <cstdio>
#include <mutex>
#include <string>

namespace unfurl {
namespace {

std::mutex g_mutex;
LogSink g_sink;  // empty: default stderr sink
std::atomic<LogLevel> g_level{LogLevel::Warning};

const char* levelName(LogLevel level) {
  switch (level) {
    case LogLevel::Debug: return "debug";
    case LogLevel::Info: return "info";
    case LogLevel::Warning: return "warning";
    case LogLevel::Error: return "error";
    case LogLevel::Off: break;
  }
  return "log";
}

}  // namespace

void setLogSink(LogSink sink) {
  std::lock_guard lock(g_mutex);
  g_sink = std::move(sink);
}

void setLogLevel(LogLevel level) { g_level = level; }
LogLevel logLevel() noexcept { return g_level; }

void log(LogLevel level, std::string_view message) {
  if (level < g_level.load() || level == LogLevel::Off) return;
  std::lock_guard lock(g_mutex);
  if (g_sink) {
    g_sink(level, message);
  } else {
    std::fprintf(stderr, "unfurl: %s: %.*s\n", levelName(level), int(message.size()), message.data());
  }
}

}  // namespace unfurl
