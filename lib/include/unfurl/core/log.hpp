#pragma once
// Minimal logging: one process-wide sink (stderr by default), levels, no formatting library.

#include <functional>
#include <string_view>

namespace unfurl {

enum class LogLevel : int { Debug = 0, Info = 1, Warning = 2, Error = 3, Off = 4 };

using LogSink = std::function<void(LogLevel level, std::string_view message)>;

/// Replaces the sink (nullptr restores the default, which writes "unfurl: <level>: <message>" to
/// stderr). Thread safety: safe to call at any time; messages are serialized.
void setLogSink(LogSink sink);
/// Messages below this level are dropped (default: Warning).
void setLogLevel(LogLevel level);
LogLevel logLevel() noexcept;
void log(LogLevel level, std::string_view message);

inline void logDebug(std::string_view message) { log(LogLevel::Debug, message); }
inline void logInfo(std::string_view message) { log(LogLevel::Info, message); }
inline void logWarning(std::string_view message) { log(LogLevel::Warning, message); }

}  // namespace unfurl
