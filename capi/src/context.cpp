// C API: status strings, version, per-thread errors, contexts (threads, callbacks, log routing).

#include <cstdio>
#include <filesystem>
#include <new>
#include <unordered_map>

#include "capi_internal.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/log.hpp"

static_assert(UNFURL_VERSION_MAJOR == UNFURL_PROJECT_VERSION_MAJOR &&
                  UNFURL_VERSION_MINOR == UNFURL_PROJECT_VERSION_MINOR &&
                  UNFURL_VERSION_PATCH == UNFURL_PROJECT_VERSION_PATCH,
              "unfurl.h's UNFURL_VERSION_* must match the project version in CMakeLists.txt");
static_assert(sizeof(unfurl_status_t) == 4, "unfurl_status_t is a fixed-size 32-bit code");

namespace unfurl::capi {
namespace {

struct ErrorSlot {
  unfurl_status_t status = UNFURL_STATUS_OK;
  std::string message;
};

// The last failure per context (by serial; 0 = no context), per thread.
thread_local std::unordered_map<std::uint64_t, ErrorSlot> t_errors;
// The context whose call runs on this thread (for the core's log messages).
thread_local const unfurl_context* t_current = nullptr;

std::atomic<std::uint64_t> g_nextSerial{1};

std::uint64_t serialOf(const unfurl_context* ctx) noexcept {
  return (ctx != nullptr && ctx->kind == Kind::Context) ? ctx->serial : 0;
}

unfurl_status_t statusFor(Status status) noexcept {
  switch (status) {
    case Status::Ok: return UNFURL_STATUS_OK;
    case Status::InvalidInput: return UNFURL_STATUS_INVALID_INPUT;
    case Status::Topology: return UNFURL_STATUS_TOPOLOGY;
    case Status::Solver: return UNFURL_STATUS_SOLVER;
    case Status::Io: return UNFURL_STATUS_IO;
    case Status::OutOfMemory: return UNFURL_STATUS_OUT_OF_MEMORY;
    case Status::Cancelled: return UNFURL_STATUS_CANCELLED;
    case Status::Internal: break;
  }
  return UNFURL_STATUS_INTERNAL;
}

void writeStderr(int level, const std::string& message) {
  const char* name = level >= UNFURL_LOG_ERROR ? "error" : level == UNFURL_LOG_WARNING ? "warning" : "info";
  std::fprintf(stderr, "unfurl: %s: %s\n", name, message.c_str());
}

// The core's log sink inside this library: messages go to the context of the call running on the
// thread (workers of a call's parallel loops have none: warnings from them go to stderr).
void installLogRouting() {
  static std::once_flag once;
  std::call_once(once, [] {
    setLogLevel(LogLevel::Debug);  // the contexts filter by their own level
    setLogSink([](LogLevel level, std::string_view message) {
      if (level == LogLevel::Off) return;
      const std::string text(message);
      if (t_current != nullptr) {
        logMessage(*t_current, int(level), text);
      } else if (level >= LogLevel::Warning) {
        writeStderr(int(level), text);
      }
    });
  });
}

}  // namespace

void retainObject(Object* object) noexcept {
  if (object != nullptr) object->refs.fetch_add(1, std::memory_order_relaxed);
}

void releaseObject(Object* object) noexcept {
  if (object != nullptr && object->refs.fetch_sub(1, std::memory_order_acq_rel) == 1) delete object;
}

unfurl_status_t recordCurrentException(const unfurl_context* ctx) noexcept {
  unfurl_status_t status = UNFURL_STATUS_INTERNAL;
  std::string message;
  try {
    try {
      throw;
    } catch (const ArgumentError& e) {
      status = UNFURL_STATUS_INVALID_ARGUMENT;
      message = e.what();
    } catch (const BufferTooSmallError& e) {
      status = UNFURL_STATUS_BUFFER_TOO_SMALL;
      message = e.what();
    } catch (const UnsupportedError& e) {
      status = UNFURL_STATUS_UNSUPPORTED;
      message = e.what();
    } catch (const Error& e) {
      status = statusFor(e.status());
      message = e.what();
    } catch (const std::bad_alloc&) {
      status = UNFURL_STATUS_OUT_OF_MEMORY;
      message = "out of memory";
    } catch (const std::filesystem::filesystem_error& e) {
      status = UNFURL_STATUS_IO;
      message = e.what();
    } catch (const std::exception& e) {
      status = UNFURL_STATUS_INTERNAL;
      message = std::string("internal error: ") + e.what();
    } catch (...) {
      status = UNFURL_STATUS_INTERNAL;
      message = "internal error: an unknown exception";
    }
    ErrorSlot& slot = t_errors[serialOf(ctx)];
    slot.status = status;
    slot.message = std::move(message);
    if (serialOf(ctx) != 0) {
      const UnfurlCallbacks callbacks = ctx->callbacks();
      if (callbacks.error != nullptr) callbacks.error(callbacks.errorUser, status, slot.message.c_str());
    }
  } catch (...) {
    // Recording failed (no memory for the message): the status alone still gets out.
  }
  return status;
}

CallScope::CallScope(const unfurl_context* ctx) noexcept : m_previous(t_current) {
  if (ctx != nullptr) t_current = ctx;
}
CallScope::~CallScope() { t_current = m_previous; }

void checkStructSize(std::size_t size, const char* function, const char* what) {
  if (size < sizeof(std::size_t) || size > kMaxStructSize) {
    throw ArgumentError(std::string(function) + ": " + what + " " + std::to_string(size) +
                        " is not a struct size (set it with the struct's *_init or to sizeof the struct)");
  }
}

void readStruct(const void* in, std::size_t known, void* out, const char* function, const char* what) {
  std::size_t size = 0;
  std::memcpy(&size, in, sizeof size);
  checkStructSize(size, function, (std::string(what) + ".struct_size").c_str());
  const auto* bytes = static_cast<const unsigned char*>(in);
  for (std::size_t i = known; i < size; ++i) {
    if (bytes[i] != 0) {
      throw UnsupportedError(std::string(function) + ": " + what + " has " + std::to_string(size) +
                             " bytes and sets fields beyond the " + std::to_string(known) + " this library (unfurl " +
                             unfurl_version(nullptr, nullptr, nullptr) + ") knows: built against a newer unfurl.h?");
    }
  }
  std::memcpy(out, in, std::min(size, known));
}

void writeStruct(void* out, const void* value, std::size_t known, const char* function, const char* what) {
  notNull(out, function, what);
  std::size_t size = 0;
  std::memcpy(&size, out, sizeof size);
  checkStructSize(size, function, (std::string(what) + "->struct_size").c_str());
  std::memcpy(static_cast<char*>(out) + sizeof size, static_cast<const char*>(value) + sizeof size,
              std::min(size, known) - sizeof size);
  if (size > known) std::memset(static_cast<char*>(out) + known, 0, size - known);
}

Progress progressOf(const UnfurlCallbacks& callbacks) {
  if (callbacks.progress == nullptr) return {};
  const unfurl_progress_fn fn = callbacks.progress;
  void* user = callbacks.progressUser;
  return Progress([fn, user](double fraction, std::string_view stage) {
    const std::string text(stage);
    return fn(user, fraction, text.c_str()) != 0;
  });
}

void logMessage(const unfurl_context& ctx, int level, const std::string& message) {
  const UnfurlCallbacks callbacks = ctx.callbacks();
  if (callbacks.log != nullptr) {
    if (level >= callbacks.logLevel) callbacks.log(callbacks.logUser, level, message.c_str());
  } else if (level >= UNFURL_LOG_WARNING && level >= callbacks.logLevel) {
    writeStderr(level, message);
  }
}

void badEnum(const char* function, const char* what, long long value, const char* accepted) {
  throw ArgumentError(std::string(function) + ": " + what + " is " + std::to_string(value) + ", not one of " +
                      accepted);
}

bool flag(std::int32_t value, const char* function, const char* what) {
  if (value != 0 && value != 1) badEnum(function, what, value, "0, 1");
  return value == 1;
}

}  // namespace unfurl::capi

using namespace unfurl::capi;

unfurl_context::unfurl_context(int threadCount)
    : Object(Kind::Context),
      serial(g_nextSerial.fetch_add(1)),
      m_arena(std::make_unique<tbb::task_arena>(threadCount > 0 ? threadCount : int(tbb::task_arena::automatic))) {
  m_arena->initialize();
}

unfurl_context::~unfurl_context() { t_errors.erase(serial); }

UnfurlCallbacks unfurl_context::callbacks() const {
  std::lock_guard lock(m_mutex);
  return m_callbacks;
}

void unfurl_context::setCallbacks(const UnfurlCallbacks& callbacks) {
  std::lock_guard lock(m_mutex);
  m_callbacks = callbacks;
}

extern "C" {

const char* unfurl_status_string(unfurl_status_t status) {
  switch (status) {
    case UNFURL_STATUS_OK: return "ok";
    case UNFURL_STATUS_INVALID_ARGUMENT: return "invalid argument";
    case UNFURL_STATUS_INVALID_INPUT: return "invalid input";
    case UNFURL_STATUS_TOPOLOGY: return "unsupported mesh topology";
    case UNFURL_STATUS_SOLVER: return "solver failure";
    case UNFURL_STATUS_IO: return "input/output error";
    case UNFURL_STATUS_OUT_OF_MEMORY: return "out of memory";
    case UNFURL_STATUS_CANCELLED: return "cancelled";
    case UNFURL_STATUS_INTERNAL: return "internal error";
    case UNFURL_STATUS_BUFFER_TOO_SMALL: return "buffer too small";
    case UNFURL_STATUS_UNSUPPORTED: return "unsupported struct version";
    default: break;
  }
  return "unknown status";
}

const char* unfurl_version(int32_t* major, int32_t* minor, int32_t* patch) {
  if (major != nullptr) *major = UNFURL_VERSION_MAJOR;
  if (minor != nullptr) *minor = UNFURL_VERSION_MINOR;
  if (patch != nullptr) *patch = UNFURL_VERSION_PATCH;
  return UNFURL_PROJECT_VERSION_STRING;
}

const char* unfurl_last_error(const unfurl_context_t* ctx) {
  const auto it = t_errors.find(serialOf(ctx));
  return it == t_errors.end() ? "" : it->second.message.c_str();
}

unfurl_status_t unfurl_last_status(const unfurl_context_t* ctx) {
  const auto it = t_errors.find(serialOf(ctx));
  return it == t_errors.end() ? UNFURL_STATUS_OK : it->second.status;
}

unfurl_status_t unfurl_context_options_init(unfurl_context_options_t* options, size_t struct_size) {
  unfurl_context_options_t d{};
  d.threads = 0;
  d.log_level = UNFURL_LOG_WARNING;
  return initOptions(options, struct_size, d, "unfurl_context_options_init");
}

unfurl_status_t unfurl_context_create(const unfurl_context_options_t* options, unfurl_context_t** out) {
  constexpr const char* fn = "unfurl_context_create";
  return entry(nullptr, [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    unfurl_context_options_t d{};
    unfurl_context_options_init(&d, sizeof d);
    const unfurl_context_options_t o = readOptions(options, d, fn, "options");
    if (o.threads < 0 || o.threads > 4096) {
      throw ArgumentError(std::string(fn) + ": threads is " + std::to_string(o.threads) + ", not in [0, 4096]");
    }
    if (o.log_level < UNFURL_LOG_DEBUG || o.log_level > UNFURL_LOG_OFF) {
      badEnum(fn, "log_level", o.log_level, "UNFURL_LOG_DEBUG .. UNFURL_LOG_OFF");
    }
    installLogRouting();
    auto ctx = std::make_unique<unfurl_context>(o.threads);
    UnfurlCallbacks callbacks;
    callbacks.progress = o.progress_callback;
    callbacks.progressUser = o.progress_user;
    callbacks.log = o.log_callback;
    callbacks.logUser = o.log_user;
    callbacks.logLevel = o.log_level;
    callbacks.error = o.error_callback;
    callbacks.errorUser = o.error_user;
    ctx->setCallbacks(callbacks);
    giveOut(out, std::move(ctx));
  });
}

void unfurl_context_retain(unfurl_context_t* ctx) {
  if (ctx != nullptr && ctx->kind == Kind::Context) retainObject(ctx);
}
void unfurl_context_release(unfurl_context_t* ctx) {
  if (ctx != nullptr && ctx->kind == Kind::Context) releaseObject(ctx);
}

unfurl_status_t unfurl_context_set_progress_callback(unfurl_context_t* ctx, unfurl_progress_fn fn, void* user) {
  return entry(serialOf(ctx) ? ctx : nullptr, [&] {
    handle<unfurl_context>(ctx, "unfurl_context_set_progress_callback", "ctx");
    UnfurlCallbacks callbacks = ctx->callbacks();
    callbacks.progress = fn;
    callbacks.progressUser = user;
    ctx->setCallbacks(callbacks);
  });
}

unfurl_status_t unfurl_context_set_log_callback(unfurl_context_t* ctx, unfurl_log_fn fn, void* user, int32_t level) {
  constexpr const char* name = "unfurl_context_set_log_callback";
  return entry(serialOf(ctx) ? ctx : nullptr, [&] {
    handle<unfurl_context>(ctx, name, "ctx");
    if (level < UNFURL_LOG_DEBUG || level > UNFURL_LOG_OFF) {
      badEnum(name, "level", level, "UNFURL_LOG_DEBUG .. UNFURL_LOG_OFF");
    }
    UnfurlCallbacks callbacks = ctx->callbacks();
    callbacks.log = fn;
    callbacks.logUser = user;
    callbacks.logLevel = level;
    ctx->setCallbacks(callbacks);
  });
}

unfurl_status_t unfurl_context_set_error_callback(unfurl_context_t* ctx, unfurl_error_fn fn, void* user) {
  return entry(serialOf(ctx) ? ctx : nullptr, [&] {
    handle<unfurl_context>(ctx, "unfurl_context_set_error_callback", "ctx");
    UnfurlCallbacks callbacks = ctx->callbacks();
    callbacks.error = fn;
    callbacks.errorUser = user;
    ctx->setCallbacks(callbacks);
  });
}

unfurl_status_t unfurl_context_get_threads(const unfurl_context_t* ctx, int32_t* threads) {
  return entry(serialOf(ctx) ? ctx : nullptr, [&] {
    const unfurl_context& c = handle<unfurl_context>(ctx, "unfurl_context_get_threads", "ctx");
    notNull(threads, "unfurl_context_get_threads", "threads");
    *threads = c.threads();
  });
}

}  // extern "C"
