#pragma once
// The machinery behind the C API (unfurl/unfurl.h): reference-counted handles, the catch-all
// entry guard that turns exceptions into status codes and per-thread messages, size-tagged
// option and result structs, and the context's callbacks, threads and log routing.

#include <tbb/task_arena.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "unfurl/core/progress.hpp"
#include "unfurl/unfurl.h"

namespace unfurl::capi {

/// The C API refusing a call (NULL, unknown enum, bad size, ...): UNFURL_STATUS_INVALID_ARGUMENT.
class ArgumentError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};
/// A caller buffer smaller than the result: UNFURL_STATUS_BUFFER_TOO_SMALL.
class BufferTooSmallError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};
/// A struct from a newer header setting fields this library lacks: UNFURL_STATUS_UNSUPPORTED.
class UnsupportedError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

/// What kind of handle an Object is (checked on every use: a wrong or released pointer of another
/// kind is an INVALID_ARGUMENT, not a crash, as far as the memory is still readable).
enum class Kind : std::uint32_t {
  Released = 0,
  Context = 0x75c7c001,
  Volume = 0x75c7c002,
  Mesh = 0x75c7c003,
  UvMap = 0x75c7c004,
  Phantom = 0x75c7c005,
  Merge = 0x75c7c006,
};

/// Base of every handle: its kind and an atomic reference count (created with one reference).
struct Object {
  explicit Object(Kind k) : kind(k) {}
  virtual ~Object() { kind = Kind::Released; }
  Object(const Object&) = delete;
  Object& operator=(const Object&) = delete;

  Kind kind;
  std::atomic<std::int64_t> refs{1};
};

void retainObject(Object* object) noexcept;
/// Drops one reference; deletes the object with the last.
void releaseObject(Object* object) noexcept;

/// An owning reference to a handle (retains on copy, releases on destruction).
template <typename T>
class Ref {
public:
  Ref() = default;
  /// Takes a new reference to `p` (retains it).
  explicit Ref(T* p) : m_p(p) {
    if (m_p) retainObject(m_p);
  }
  Ref(const Ref& o) : Ref(o.m_p) {}
  Ref& operator=(Ref o) noexcept {
    std::swap(m_p, o.m_p);
    return *this;
  }
  ~Ref() {
    if (m_p) releaseObject(m_p);
  }
  T* get() const noexcept { return m_p; }
  T* operator->() const noexcept { return m_p; }
  T& operator*() const noexcept { return *m_p; }

private:
  T* m_p = nullptr;
};

}  // namespace unfurl::capi

/// The callbacks of a context, copied at the start of each call.
struct UnfurlCallbacks {
  unfurl_progress_fn progress = nullptr;
  void* progressUser = nullptr;
  unfurl_log_fn log = nullptr;
  void* logUser = nullptr;
  int logLevel = UNFURL_LOG_WARNING;
  unfurl_error_fn error = nullptr;
  void* errorUser = nullptr;
};

struct unfurl_context : unfurl::capi::Object {
  static constexpr unfurl::capi::Kind kKind = unfurl::capi::Kind::Context;
  explicit unfurl_context(int threadCount);
  ~unfurl_context() override;

  /// The callbacks as they are now (a call uses the ones it started with).
  UnfurlCallbacks callbacks() const;
  void setCallbacks(const UnfurlCallbacks& callbacks);
  /// Runs `f` with this context's thread count.
  template <typename F>
  void run(F&& f) const {
    m_arena->execute(std::forward<F>(f));
  }
  int threads() const { return m_arena->max_concurrency(); }

  const std::uint64_t serial;  ///< identifies the context's per-thread error slots (never reused)

private:
  std::unique_ptr<tbb::task_arena> m_arena;
  mutable std::mutex m_mutex;
  UnfurlCallbacks m_callbacks;
};

namespace unfurl::capi {

using ContextRef = Ref<unfurl_context>;

/// Records the exception being handled (inside a catch block) as the failure of the current call
/// for `ctx` (may be null) on this thread, calls the error callback, returns the status.
unfurl_status_t recordCurrentException(const unfurl_context* ctx) noexcept;

/// Marks the calling thread as running a call of `ctx` (routes the core's log messages to it).
class CallScope {
public:
  explicit CallScope(const unfurl_context* ctx) noexcept;
  ~CallScope();
  CallScope(const CallScope&) = delete;
  CallScope& operator=(const CallScope&) = delete;

private:
  const unfurl_context* m_previous;
};

/// The body of every C entry point: `body()` under a catch-all; OK, or the status of what it threw.
template <typename Body>
unfurl_status_t entry(const unfurl_context* ctx, Body&& body) noexcept {
  try {
    CallScope scope(ctx);
    body();
    return UNFURL_STATUS_OK;
  } catch (...) {
    return recordCurrentException(ctx);
  }
}

/// Throws ArgumentError("<function>: <what> is NULL") for a null pointer.
template <typename T>
T* notNull(T* p, const char* function, const char* what) {
  if (p == nullptr) throw ArgumentError(std::string(function) + ": " + what + " is NULL");
  return p;
}

/// The handle behind `p`, checked: not NULL and of its kind (not released).
template <typename T>
const T& handle(const T* p, const char* function, const char* what) {
  notNull(p, function, what);
  if (p->kind != T::kKind) {
    throw ArgumentError(std::string(function) + ": " + what + " is not a live " + what +
                        " handle (released, or another kind of handle)");
  }
  return *p;
}

/// The context of a handle for error reporting (null for a null or foreign pointer).
template <typename T>
const unfurl_context* contextOf(const T* p) noexcept {
  return (p != nullptr && p->kind == T::kKind) ? p->ctx.get() : nullptr;
}

/// Largest struct_size believed (anything larger is an uninitialized field).
inline constexpr std::size_t kMaxStructSize = 4096;

/// Checks a struct_size read from a caller's struct; `known` = this library's sizeof.
void checkStructSize(std::size_t size, const char* function, const char* what);

/// The caller's options over `defaults`: the first struct_size bytes of *in (NULL: the defaults);
/// bytes beyond what this library knows must be zero.
void readStruct(const void* in, std::size_t known, void* out, const char* function, const char* what);
template <typename T>
T readOptions(const T* in, const T& defaults, const char* function, const char* what) {
  T out = defaults;
  if (in != nullptr) readStruct(in, sizeof(T), &out, function, what);
  out.struct_size = sizeof(T);
  return out;
}

/// Writes `value` into the caller's result struct: at most out->struct_size bytes (the rest beyond
/// what this library knows zeroed); out->struct_size is kept.
void writeStruct(void* out, const void* value, std::size_t known, const char* function, const char* what);
template <typename T>
void writeResult(T* out, const T& value, const char* function, const char* what) {
  writeStruct(out, &value, sizeof(T), function, what);
}

/// *_options_init: the defaults into the first struct_size bytes, struct_size set.
template <typename T>
unfurl_status_t initOptions(T* options, std::size_t structSize, T defaults, const char* function) noexcept {
  return entry(nullptr, [&] {
    notNull(options, function, "options");
    checkStructSize(structSize, function, "struct_size");
    defaults.struct_size = structSize;
    std::memcpy(options, &defaults, std::min(structSize, sizeof(T)));
    if (structSize > sizeof(T)) std::memset(reinterpret_cast<char*>(options) + sizeof(T), 0, structSize - sizeof(T));
  });
}

/// Puts a new handle into *out (which the caller checked): ownership passes to the caller.
template <typename T>
void giveOut(T** out, std::unique_ptr<T> object) {
  *out = object.release();
}

/// A Progress reporting to the callback (nothing without one).
Progress progressOf(const UnfurlCallbacks& callbacks);
/// Sends a message to the context's log callback (if at or above its level), else warnings and
/// errors to stderr.
void logMessage(const unfurl_context& ctx, int level, const std::string& message);

/// "<function>: <what> is <value>, not one of <accepted>".
[[noreturn]] void badEnum(const char* function, const char* what, long long value, const char* accepted);

/// True (1) / false (0) flags of the structs: anything else is an INVALID_ARGUMENT.
bool flag(std::int32_t value, const char* function, const char* what);

}  // namespace unfurl::capi
