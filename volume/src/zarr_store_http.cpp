// Zarr store over HTTP(S) with libcurl: whole-value GETs and range GETs ("Range: bytes=a-b",
// suffix "bytes=-N") run through one curl multi handle per read() call, up to transfersInFlight
// at once. Connections, DNS and TLS sessions live in a curl share handle owned by the store, so
// keep-alive connections are reused across read() calls and threads. Transient failures
// (timeouts, resets, truncated bodies, 5xx, 408, 429, a 206 of the wrong length) are retried
// with exponential backoff; then an IoError names the URL (credentials removed) and the key.

#include <curl/curl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <random>
#include <thread>

#include "unfurl/core/error.hpp"
#include "zarr_store.hpp"

namespace unfurl::volume::zarr {

namespace {

void ensureCurlGlobal() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (curl_global_init(CURL_GLOBAL_DEFAULT) != CURLE_OK) throw IoError("libcurl: global initialization failed");
  });
}

bool startsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// Splits "scheme://[userinfo@]host[:port]/path[?query]" at the authority.
struct UrlParts {
  std::string scheme;    // "https"
  std::string userinfo;  // "user:pass" or empty
  std::string hostPath;  // "host:port/path"
  std::string query;     // without '?'
};

UrlParts splitUrl(const std::string& url) {
  UrlParts p;
  const auto schemeEnd = url.find("://");
  if (schemeEnd == std::string::npos) {
    p.hostPath = url;
    return p;
  }
  p.scheme = url.substr(0, schemeEnd);
  std::string rest = url.substr(schemeEnd + 3);
  const auto q = rest.find('?');
  if (q != std::string::npos) {
    p.query = rest.substr(q + 1);
    rest.resize(q);
  }
  const auto fragment = rest.find('#');
  if (fragment != std::string::npos) rest.resize(fragment);
  const auto slash = rest.find('/');
  const auto at = rest.rfind('@', slash == std::string::npos ? std::string::npos : slash);
  if (at != std::string::npos && (slash == std::string::npos || at < slash)) {
    p.userinfo = rest.substr(0, at);
    rest = rest.substr(at + 1);
  }
  p.hostPath = rest;
  return p;
}

}  // namespace

std::string redactUrl(const std::string& url) {
  const UrlParts p = splitUrl(url);
  if (p.scheme.empty()) return url;
  return p.scheme + "://" + p.hostPath + (p.query.empty() ? "" : "?…");
}

std::string httpUrlFor(const std::string& url) {
  if (startsWith(url, "http://") || startsWith(url, "https://")) return url;
  if (startsWith(url, "s3://")) {
    const std::string rest = url.substr(5);
    const auto slash = rest.find('/');
    const std::string bucket = rest.substr(0, slash);
    if (bucket.empty() || bucket.find('@') != std::string::npos)
      throw InvalidInputError(redactUrl(url) + ": an s3:// URL needs a bucket (s3://bucket/key)");
    const std::string key = slash == std::string::npos ? "" : rest.substr(slash);
    return "https://" + bucket + ".s3.amazonaws.com" + key;
  }
  throw InvalidInputError(redactUrl(url) + ": not an http://, https:// or s3:// URL");
}

namespace {

using Clock = std::chrono::steady_clock;

// One transfer of one request, repeated on transient failures.
struct Transfer {
  std::size_t index = 0;  // into the requests
  const Request* request = nullptr;
  std::string url;
  int attempt = 0;  // attempts made
  Clock::time_point notBefore{};
  CURL* easy = nullptr;
  Bytes body;
  std::string contentRange;  // the Content-Range header of the last response
  char errorBuffer[CURL_ERROR_SIZE] = {};
};

size_t onBody(char* data, size_t size, size_t count, void* user) {
  auto* t = static_cast<Transfer*>(user);
  const size_t n = size * count;
  t->body.insert(t->body.end(), reinterpret_cast<std::uint8_t*>(data), reinterpret_cast<std::uint8_t*>(data) + n);
  return n;
}

size_t onHeader(char* data, size_t size, size_t count, void* user) {
  auto* t = static_cast<Transfer*>(user);
  const size_t n = size * count;
  std::string line(data, n);
  if (startsWith(line, "HTTP/")) t->contentRange.clear();  // a new response (after a redirect)
  static const char kName[] = "content-range:";
  if (line.size() > sizeof kName - 1) {
    std::string name = line.substr(0, sizeof kName - 1);
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (name == kName) {
      std::string value = line.substr(sizeof kName - 1);
      while (!value.empty() && (value.back() == '\r' || value.back() == '\n' || value.back() == ' ')) value.pop_back();
      while (!value.empty() && value.front() == ' ') value.erase(value.begin());
      t->contentRange = value;
    }
  }
  return n;
}

// How one attempt ended.
struct Outcome {
  enum class Kind { Done, Missing, Retry, Fail, FailInput } kind = Kind::Fail;
  std::string problem;  // for Retry / Fail
  std::optional<Bytes> value;
};

// "bytes a-b/total" → a, b, total (total 0 when "*"). False when it does not parse.
bool parseContentRange(const std::string& text, std::uint64_t& first, std::uint64_t& last, std::uint64_t& total) {
  unsigned long long a = 0, b = 0, t = 0;
  if (std::sscanf(text.c_str(), "bytes %llu-%llu/%llu", &a, &b, &t) == 3) {
    first = a, last = b, total = t;
    return b >= a;
  }
  if (std::sscanf(text.c_str(), "bytes %llu-%llu/*", &a, &b) == 2) {
    first = a, last = b, total = 0;
    return b >= a;
  }
  return false;
}

// Same rule as checkKey (zarr_store.hpp) for the local store: no empty segment, ".", "..",
// backslash or leading "/"; here also no '?' or '#' (they would change the URL's meaning).
void checkUrlKey(const std::string& key) {
  bool bad = key.empty() || key.front() == '/' || key.find_first_of("\\?#") != std::string::npos;
  for (std::size_t begin = 0; !bad && begin <= key.size();) {
    const auto end = std::min(key.find('/', begin), key.size());
    const std::string segment = key.substr(begin, end - begin);
    bad = segment.empty() || segment == "." || segment == "..";
    begin = end + 1;
  }
  for (unsigned char c : key) bad = bad || c < 0x20 || c == ' ';
  if (bad)
    throw InvalidInputError(
        "Zarr key '" + key +
        "': not a valid key (empty segment, '.', '..', a leading '/', or a character not allowed in a URL path)");
}

class HttpStore final : public Store {
public:
  HttpStore(const std::string& baseUrl, const HttpOptions& options) : m_options(options) {
    ensureCurlGlobal();
    if (m_options.transfersInFlight < 1) throw InvalidInputError("HTTP store: transfersInFlight must be ≥ 1");
    if (m_options.retries < 0) throw InvalidInputError("HTTP store: retries must be ≥ 0");
    const std::string url = httpUrlFor(baseUrl);
    const UrlParts p = splitUrl(url);
    if (p.hostPath.empty() || p.hostPath.front() == '/')
      throw InvalidInputError(redactUrl(url) + ": the URL has no host");
    if (!p.userinfo.empty()) m_secrets.push_back(p.userinfo);
    // libcurl takes proxies from the environment; their credentials must not reach a message either.
    for (const char* name : {"http_proxy", "https_proxy", "HTTPS_PROXY", "all_proxy", "ALL_PROXY"}) {
      if (const char* value = std::getenv(name)) {
        const std::string info = splitUrl(std::strstr(value, "://") ? value : std::string("http://") + value).userinfo;
        if (!info.empty()) m_secrets.push_back(info);
      }
    }
    m_prefix = p.scheme + "://" + (p.userinfo.empty() ? "" : p.userinfo + "@") + p.hostPath;
    while (!m_prefix.empty() && m_prefix.back() == '/') m_prefix.pop_back();
    m_query = p.query;
    m_public = p.scheme + "://" + p.hostPath;
    while (!m_public.empty() && m_public.back() == '/') m_public.pop_back();
    if (!m_query.empty()) m_public += "?…";

    m_share = curl_share_init();
    if (!m_share) throw IoError("libcurl: curl_share_init failed");
    curl_share_setopt(m_share, CURLSHOPT_LOCKFUNC, &HttpStore::lock);
    curl_share_setopt(m_share, CURLSHOPT_UNLOCKFUNC, &HttpStore::unlock);
    curl_share_setopt(m_share, CURLSHOPT_USERDATA, this);
    curl_share_setopt(m_share, CURLSHOPT_SHARE, CURL_LOCK_DATA_DNS);
    curl_share_setopt(m_share, CURLSHOPT_SHARE, CURL_LOCK_DATA_SSL_SESSION);
    curl_share_setopt(m_share, CURLSHOPT_SHARE, CURL_LOCK_DATA_CONNECT);
  }

  ~HttpStore() override {
    for (CURL* e : m_idle) curl_easy_cleanup(e);
    curl_share_cleanup(m_share);
  }

  std::string describe(const std::string& key) const override {
    if (m_query.empty()) return m_public + "/" + key;
    return m_public.substr(0, m_public.size() - std::strlen("?…")) + "/" + key + "?…";
  }

  StoreStats stats() const override {
    StoreStats s;
    s.requests = m_requests.load();
    s.bytesFetched = m_bytes.load();
    s.retries = m_retries.load();
    return s;
  }

  std::vector<std::optional<Bytes>> read(std::span<const Request> requests) override {
    std::vector<std::optional<Bytes>> results(requests.size());
    if (requests.empty()) return results;
    for (const Request& r : requests) checkUrlKey(r.key);

    std::deque<Transfer> transfers;  // stable addresses
    for (std::size_t i = 0; i < requests.size(); ++i) {
      Transfer& t = transfers.emplace_back();
      t.index = i;
      t.request = &requests[i];
      t.url = m_prefix + "/" + requests[i].key + (m_query.empty() ? "" : "?" + m_query);
    }
    std::vector<Transfer*> waiting;  // not started yet or waiting for a retry
    for (Transfer& t : transfers) waiting.push_back(&t);

    CURLM* multi = curl_multi_init();
    if (!multi) throw IoError("libcurl: curl_multi_init failed");
    int running = 0;
    std::vector<Transfer*> active;
    try {
      while (!waiting.empty() || !active.empty()) {
        // Start what may start.
        const auto now = Clock::now();
        for (auto it = waiting.begin(); it != waiting.end() && int(active.size()) < m_options.transfersInFlight;) {
          if ((*it)->notBefore <= now) {
            start(**it, multi);
            active.push_back(*it);
            it = waiting.erase(it);
          } else {
            ++it;
          }
        }
        if (curl_multi_perform(multi, &running) != CURLM_OK) throw IoError("libcurl: curl_multi_perform failed");
        int queued = 0;
        while (CURLMsg* msg = curl_multi_info_read(multi, &queued)) {
          if (msg->msg != CURLMSG_DONE) continue;
          Transfer* t = nullptr;
          curl_easy_getinfo(msg->easy_handle, CURLINFO_PRIVATE, reinterpret_cast<char**>(&t));
          const CURLcode code = msg->data.result;
          curl_multi_remove_handle(multi, t->easy);
          active.erase(std::find(active.begin(), active.end(), t));
          Outcome o = finish(*t, code);
          release(t->easy);
          t->easy = nullptr;
          if (o.kind == Outcome::Kind::Retry && t->attempt <= m_options.retries) {
            m_retries.fetch_add(1);
            const double wait = std::min(m_options.backoffMaxSeconds,
                                         m_options.backoffInitialSeconds * double(1u << std::min(t->attempt - 1, 20)));
            t->notBefore =
                Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait));
            t->body.clear();
            waiting.push_back(t);
            continue;
          }
          if (o.kind == Outcome::Kind::Retry || o.kind == Outcome::Kind::Fail) {
            throw IoError(describe(t->request->key) + ": key '" + t->request->key + "': " + scrub(o.problem) +
                          (t->attempt > 1 ? " (after " + std::to_string(t->attempt) + " attempts)" : ""));
          }
          if (o.kind == Outcome::Kind::FailInput) {
            throw InvalidInputError(describe(t->request->key) + ": key '" + t->request->key + "': " + scrub(o.problem));
          }
          m_requests.fetch_add(1);
          if (o.value) m_bytes.fetch_add(o.value->size());
          results[t->index] = std::move(o.value);
        }
        if (!waiting.empty() || !active.empty()) {
          int timeoutMs = 100;
          if (active.empty() && !waiting.empty()) {
            auto next = waiting.front()->notBefore;
            for (Transfer* w : waiting) next = std::min(next, w->notBefore);
            const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(next - Clock::now()).count();
            timeoutMs = int(std::clamp<long long>(ms, 0, 1000));
            if (timeoutMs > 0) std::this_thread::sleep_for(std::chrono::milliseconds(timeoutMs));
          } else {
            curl_multi_poll(multi, nullptr, 0, timeoutMs, nullptr);
          }
        }
      }
    } catch (...) {
      for (Transfer* t : active) {
        curl_multi_remove_handle(multi, t->easy);
        release(t->easy);
      }
      curl_multi_cleanup(multi);
      throw;
    }
    curl_multi_cleanup(multi);
    return results;
  }

private:
  static void lock(CURL*, curl_lock_data data, curl_lock_access, void* user) {
    static_cast<HttpStore*>(user)->m_shareLocks[std::size_t(data) % kLocks].lock();
  }
  static void unlock(CURL*, curl_lock_data data, void* user) {
    static_cast<HttpStore*>(user)->m_shareLocks[std::size_t(data) % kLocks].unlock();
  }

  CURL* acquire() {
    {
      std::lock_guard lock(m_idleMutex);
      if (!m_idle.empty()) {
        CURL* e = m_idle.back();
        m_idle.pop_back();
        return e;
      }
    }
    CURL* e = curl_easy_init();
    if (!e) throw IoError("libcurl: curl_easy_init failed");
    return e;
  }

  void release(CURL* e) {
    if (!e) return;
    std::lock_guard lock(m_idleMutex);
    m_idle.push_back(e);
  }

  void start(Transfer& t, CURLM* multi) {
    ++t.attempt;
    t.body.clear();
    t.contentRange.clear();
    t.errorBuffer[0] = 0;
    CURL* e = acquire();
    curl_easy_reset(e);  // keeps the connection; clears options
    t.easy = e;
    curl_easy_setopt(e, CURLOPT_URL, t.url.c_str());
    curl_easy_setopt(e, CURLOPT_SHARE, m_share);
    curl_easy_setopt(e, CURLOPT_PRIVATE, &t);
    curl_easy_setopt(e, CURLOPT_WRITEFUNCTION, &onBody);
    curl_easy_setopt(e, CURLOPT_WRITEDATA, &t);
    curl_easy_setopt(e, CURLOPT_HEADERFUNCTION, &onHeader);
    curl_easy_setopt(e, CURLOPT_HEADERDATA, &t);
    curl_easy_setopt(e, CURLOPT_ERRORBUFFER, t.errorBuffer);
    curl_easy_setopt(e, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(e, CURLOPT_FOLLOWLOCATION, 1L);
    curl_easy_setopt(e, CURLOPT_MAXREDIRS, 5L);
    curl_easy_setopt(e, CURLOPT_PROTOCOLS_STR, "http,https");
    curl_easy_setopt(e, CURLOPT_REDIR_PROTOCOLS_STR, "http,https");
    curl_easy_setopt(e, CURLOPT_CONNECTTIMEOUT_MS, m_options.connectTimeoutMs);
    curl_easy_setopt(e, CURLOPT_LOW_SPEED_LIMIT, m_options.lowSpeedBytesPerSecond);
    curl_easy_setopt(e, CURLOPT_LOW_SPEED_TIME, std::max(1L, m_options.lowSpeedTimeSeconds));
    if (m_options.transferTimeoutMs > 0) curl_easy_setopt(e, CURLOPT_TIMEOUT_MS, m_options.transferTimeoutMs);
    curl_easy_setopt(e, CURLOPT_TCP_KEEPALIVE, 1L);
    curl_easy_setopt(e, CURLOPT_USERAGENT, m_options.userAgent.c_str());
    curl_easy_setopt(e, CURLOPT_SSL_VERIFYPEER, m_options.insecure ? 0L : 1L);
    curl_easy_setopt(e, CURLOPT_SSL_VERIFYHOST, m_options.insecure ? 0L : 2L);
    if (!m_options.caFile.empty()) curl_easy_setopt(e, CURLOPT_CAINFO, m_options.caFile.c_str());
    const Request& r = *t.request;
    std::string range;
    if (r.kind == Request::Kind::Range) {
      if (r.length == 0) {
        range = "0-0";  // nothing to fetch, but whether the key exists must be known
      } else {
        range = std::to_string(r.offset) + "-" + std::to_string(r.offset + r.length - 1);
      }
    } else if (r.kind == Request::Kind::Suffix) {
      range = "-" + std::to_string(std::max<std::uint64_t>(r.length, 1));
    }
    if (!range.empty()) curl_easy_setopt(e, CURLOPT_RANGE, range.c_str());
    if (curl_multi_add_handle(multi, e) != CURLM_OK) {
      release(e);
      t.easy = nullptr;
      throw IoError("libcurl: curl_multi_add_handle failed");
    }
  }

  Outcome finish(Transfer& t, CURLcode code) {
    Outcome o;
    if (code != CURLE_OK) {
      o.problem =
          std::string(curl_easy_strerror(code)) + (t.errorBuffer[0] ? std::string(" (") + t.errorBuffer + ")" : "");
      switch (code) {
        case CURLE_OPERATION_TIMEDOUT:
        case CURLE_COULDNT_CONNECT:
        case CURLE_COULDNT_RESOLVE_HOST:
        case CURLE_PARTIAL_FILE:
        case CURLE_RECV_ERROR:
        case CURLE_SEND_ERROR:
        case CURLE_GOT_NOTHING:
        case CURLE_HTTP2:
        case CURLE_HTTP2_STREAM:
        case CURLE_WEIRD_SERVER_REPLY:
        case CURLE_SSL_CONNECT_ERROR: o.kind = Outcome::Kind::Retry; break;
        default: o.kind = Outcome::Kind::Fail;
      }
      return o;
    }
    long status = 0;
    curl_easy_getinfo(t.easy, CURLINFO_RESPONSE_CODE, &status);
    const Request& r = *t.request;
    if (status == 404 || status == 403) {
      o.kind = Outcome::Kind::Missing;
      return o;
    }
    if (status >= 500 || status == 408 || status == 429) {
      o.kind = Outcome::Kind::Retry;
      o.problem = "HTTP " + std::to_string(status);
      return o;
    }
    if (status == 416) {
      o.kind = Outcome::Kind::FailInput;
      o.problem = "the requested range is past the end of the value (HTTP 416)";
      return o;
    }
    if (status != 200 && status != 206) {
      o.kind = Outcome::Kind::Fail;
      o.problem = "unexpected HTTP " + std::to_string(status);
      return o;
    }
    // The body is complete (curl reports CURLE_PARTIAL_FILE when Content-Length is not met).
    if (r.kind == Request::Kind::Whole) {
      if (status == 206) {
        o.kind = Outcome::Kind::Fail;
        o.problem = "the server answered a whole-value GET with 206 Partial Content";
        return o;
      }
      o.kind = Outcome::Kind::Done;
      o.value = std::move(t.body);
      return o;
    }
    const std::uint64_t wanted = r.length;
    if (status == 200) {
      // The server ignored the Range header and sent the whole value: slice it.
      const std::uint64_t size = t.body.size();
      std::uint64_t begin = 0;
      if (r.kind == Request::Kind::Range) {
        if (r.offset + r.length > size) return pastEnd(o, r, size);
        begin = r.offset;
      } else {
        if (r.length > size) return pastEnd(o, r, size);
        begin = size - r.length;
      }
      o.kind = Outcome::Kind::Done;
      o.value = Bytes(t.body.begin() + std::ptrdiff_t(begin), t.body.begin() + std::ptrdiff_t(begin + wanted));
      return o;
    }
    if (r.length == 0) {  // an empty range of an existing value (bytes 0-0 or -1 was fetched)
      o.kind = Outcome::Kind::Done;
      o.value = Bytes();
      return o;
    }
    // 206: check Content-Range and the body length against what was asked.
    std::uint64_t first = 0, last = 0, total = 0;
    if (!parseContentRange(t.contentRange, first, last, total)) {
      o.kind = Outcome::Kind::Retry;
      o.problem = "206 reply without a valid Content-Range ('" + t.contentRange + "')";
      return o;
    }
    if (t.body.size() != last - first + 1) {
      o.kind = Outcome::Kind::Retry;
      o.problem = "206 reply of " + std::to_string(t.body.size()) + " bytes for Content-Range '" + t.contentRange + "'";
      return o;
    }
    if (r.kind == Request::Kind::Range) {
      if (first != r.offset || last + 1 != r.offset + r.length) {
        if (first == r.offset && total != 0 && last + 1 == total && r.offset + r.length > total)
          return pastEnd(o, r, total);
        o.kind = Outcome::Kind::Retry;
        o.problem = "206 reply for bytes " + std::to_string(first) + "-" + std::to_string(last) + ", asked " +
                    std::to_string(r.offset) + "-" + std::to_string(r.offset + r.length - 1);
        return o;
      }
    } else {
      if (total != 0 && r.length > total) return pastEnd(o, r, total);
      if (t.body.size() != r.length || (total != 0 && last + 1 != total)) {
        o.kind = Outcome::Kind::Retry;
        o.problem = "206 reply of " + std::to_string(t.body.size()) + " bytes (" + t.contentRange + ") for the last " +
                    std::to_string(r.length) + " bytes";
        return o;
      }
    }
    o.kind = Outcome::Kind::Done;
    o.value = std::move(t.body);
    return o;
  }

  static Outcome& pastEnd(Outcome& o, const Request& r, std::uint64_t size) {
    o.kind = Outcome::Kind::FailInput;
    o.problem = (r.kind == Request::Kind::Range
                     ? "bytes " + std::to_string(r.offset) + "-" + std::to_string(r.offset + r.length) + " (exclusive)"
                     : "the last " + std::to_string(r.length) + " bytes") +
                " requested, but the value has " + std::to_string(size) + " bytes";
    return o;
  }

  // Removes the credentials (the URL's, a proxy's) from a message in case libcurl quoted them.
  std::string scrub(std::string text) const {
    for (const std::string& secret : m_secrets)
      for (std::size_t at; (at = text.find(secret)) != std::string::npos;) text.replace(at, secret.size(), "***");
    return text;
  }

  static constexpr std::size_t kLocks = 8;
  HttpOptions m_options;
  std::string m_prefix;  // with credentials: for curl only
  std::string m_query;
  std::string m_public;  // for messages
  std::vector<std::string> m_secrets;
  CURLSH* m_share = nullptr;
  std::mutex m_shareLocks[kLocks];
  std::mutex m_idleMutex;
  std::vector<CURL*> m_idle;
  std::atomic<std::uint64_t> m_requests{0}, m_bytes{0}, m_retries{0};
};

}  // namespace

std::unique_ptr<Store> openHttpStore(const std::string& baseUrl, const HttpOptions& options) {
  return std::make_unique<HttpStore>(baseUrl, options);
}

}  // namespace unfurl::volume::zarr
