// The HTTP Zarr store against a loopback server (tests/volume/zarr_http_server.py) that serves a
// folder with Range support and injects faults on demand.

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <thread>

#include "unfurl/core/error.hpp"
#include "zarr_http_server.hpp"
#include "zarr_store.hpp"

namespace fs = std::filesystem;
using namespace unfurl;
using namespace unfurl::volume::zarr;
using unfurl::test::ZarrHttpServer;

namespace {

Bytes pattern(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  Bytes b(n);
  for (auto& v : b) v = std::uint8_t(rng());
  return b;
}

void writeFile(const fs::path& p, const Bytes& b) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

// Options for fast tests: short backoff and stall detection.
HttpOptions fastOptions() {
  HttpOptions o;
  o.backoffInitialSeconds = 0.01;
  o.backoffMaxSeconds = 0.05;
  o.lowSpeedTimeSeconds = 1;
  o.connectTimeoutMs = 2000;
  return o;
}

class HttpStoreTest : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    s_root = fs::temp_directory_path() / ("unfurl_zarr_http_" + std::to_string(getpid()));
    fs::remove_all(s_root);
    for (int i = 0; i < 64; ++i)
      writeFile(s_root / "store" / "0" / ("0.0." + std::to_string(i)), pattern(1000 + 997 * i, i));
    writeFile(s_root / "store" / ".zarray", pattern(300, 1000));
    s_server = new ZarrHttpServer(s_root);
  }
  static void TearDownTestSuite() {
    delete s_server;
    s_server = nullptr;
    fs::remove_all(s_root);
  }
  void SetUp() override { s_server->configure({{"fault", "none"}}); }

  static Bytes expected(int i) { return pattern(1000 + 997 * i, i); }
  static std::string key(int i) { return "0/0.0." + std::to_string(i); }

  static inline fs::path s_root;
  static inline ZarrHttpServer* s_server = nullptr;
};

TEST_F(HttpStoreTest, ReadsWholeValuesRangesSuffixesAndMissingKeys) {
  auto store = openHttpStore(s_server->url("store"), fastOptions());
  const Bytes v = expected(5);
  std::vector<Request> rq = {{key(5)},
                             {key(5), Request::Kind::Range, 100, 50},
                             {key(5), Request::Kind::Suffix, 0, 16},
                             {"0/9.9.9"},
                             {key(5), Request::Kind::Range, 0, v.size()}};
  auto r = store->read(rq);
  ASSERT_EQ(r.size(), 5u);
  ASSERT_TRUE(r[0]);
  EXPECT_EQ(*r[0], v);
  ASSERT_TRUE(r[1]);
  EXPECT_EQ(*r[1], Bytes(v.begin() + 100, v.begin() + 150));
  ASSERT_TRUE(r[2]);
  EXPECT_EQ(*r[2], Bytes(v.end() - 16, v.end()));
  EXPECT_FALSE(r[3]);  // 404: a missing chunk
  ASSERT_TRUE(r[4]);
  EXPECT_EQ(*r[4], v);
  EXPECT_EQ(store->stats().requests, 5u);
  EXPECT_EQ(store->stats().retries, 0u);
}

TEST_F(HttpStoreTest, RangePastTheEndIsInvalidInputNamingTheKey) {
  auto store = openHttpStore(s_server->url("store"), fastOptions());
  const Request r{key(0), Request::Kind::Range, 990, 20};  // value has 1000 bytes
  try {
    store->read(std::span<const Request>(&r, 1));
    FAIL() << "no error";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find(s_server->url("store/" + key(0))), std::string::npos) << e.what();
  }
}

TEST_F(HttpStoreTest, ServerIgnoringRangeIsSliced) {
  s_server->configure({{"fault", "norange"}, {"count", -1}});
  auto store = openHttpStore(s_server->url("store"), fastOptions());
  const Bytes v = expected(7);
  std::vector<Request> rq = {{key(7), Request::Kind::Range, 10, 33}, {key(7), Request::Kind::Suffix, 0, 40}};
  auto r = store->read(rq);
  EXPECT_EQ(*r[0], Bytes(v.begin() + 10, v.begin() + 43));
  EXPECT_EQ(*r[1], Bytes(v.end() - 40, v.end()));
}

struct FaultCase {
  const char* fault;
  bool range;
};

class HttpStoreFaultTest : public HttpStoreTest, public ::testing::WithParamInterface<FaultCase> {};

TEST_P(HttpStoreFaultTest, TransientFaultsAreRetried) {
  const FaultCase c = GetParam();
  s_server->configure({{"fault", c.fault}, {"count", 2}, {"match", "0.0.3"}, {"delay", 2.5}});
  auto store = openHttpStore(s_server->url("store"), fastOptions());
  const Bytes v = expected(3);
  const Request r = c.range ? Request{key(3), Request::Kind::Range, 500, 1200} : Request{key(3)};
  auto out = store->read(std::span<const Request>(&r, 1));
  ASSERT_TRUE(out[0]);
  EXPECT_EQ(*out[0], c.range ? Bytes(v.begin() + 500, v.begin() + 1700) : v);
  EXPECT_EQ(store->stats().retries, 2u);
  EXPECT_EQ(s_server->stats()["faults"], 2);
}

INSTANTIATE_TEST_SUITE_P(Faults, HttpStoreFaultTest,
                         ::testing::Values(FaultCase{"500", false}, FaultCase{"reset", false},
                                           FaultCase{"truncate", false}, FaultCase{"truncate", true},
                                           FaultCase{"slow", false}, FaultCase{"badlength", true}),
                         [](const auto& info) {
                           return std::string(info.param.fault) + (info.param.range ? "Range" : "Whole");
                         });

TEST_F(HttpStoreTest, PersistentFaultFailsNamingUrlAndKeyWithoutCredentials) {
  s_server->configure({{"fault", "500"}, {"count", -1}});
  HttpOptions o = fastOptions();
  o.retries = 3;
  const std::string withCredentials =
      "http://reader:s3cretPa55@127.0.0.1:" + std::to_string(s_server->port()) + "/store";
  auto store = openHttpStore(withCredentials, o);
  EXPECT_EQ(store->describe(key(1)), s_server->url("store/" + key(1)));
  try {
    store->get(key(1));
    FAIL() << "no error";
  } catch (const IoError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(s_server->url("store/" + key(1))), std::string::npos) << m;
    EXPECT_NE(m.find("key '" + key(1) + "'"), std::string::npos) << m;
    EXPECT_NE(m.find("HTTP 500"), std::string::npos) << m;
    EXPECT_NE(m.find("4 attempts"), std::string::npos) << m;
    EXPECT_EQ(m.find("s3cretPa55"), std::string::npos) << m;
    EXPECT_EQ(m.find("reader"), std::string::npos) << m;
  }
  EXPECT_EQ(s_server->stats()["faults"], 4);  // 1 + 3 retries
}

TEST_F(HttpStoreTest, ProxyCredentialsFromTheEnvironmentStayOutOfMessages) {
  // A proxy (with credentials) that refuses connections: the read fails, naming the URL only.
  std::string saved[2];
  const char* names[2] = {"http_proxy", "no_proxy"};
  for (int i = 0; i < 2; ++i)
    if (const char* v = std::getenv(names[i])) saved[i] = v;
  setenv("http_proxy", "http://proxyuser:pr0xyPa55@127.0.0.1:1", 1);
  unsetenv("no_proxy");
  HttpOptions o = fastOptions();
  o.retries = 1;
  std::string message;
  try {
    openHttpStore(s_server->url("store"), o)->get(key(0));
  } catch (const IoError& e) {
    message = e.what();
  }
  for (int i = 0; i < 2; ++i) saved[i].empty() ? unsetenv(names[i]) : setenv(names[i], saved[i].c_str(), 1);
  ASSERT_FALSE(message.empty()) << "the proxy was not used";
  EXPECT_NE(message.find(s_server->url("store/" + key(0))), std::string::npos) << message;
  EXPECT_EQ(message.find("pr0xyPa55"), std::string::npos) << message;
  EXPECT_EQ(message.find("proxyuser"), std::string::npos) << message;
}

TEST_F(HttpStoreTest, OneAndSixteenTransfersInFlightGiveIdenticalBytes) {
  std::vector<Request> rq;
  for (int i = 0; i < 64; ++i) {
    rq.push_back({key(i)});
    rq.push_back({key(i), Request::Kind::Range, std::uint64_t(i), 700});
  }
  std::vector<std::vector<std::optional<Bytes>>> results;
  for (int inFlight : {1, 16}) {
    HttpOptions o = fastOptions();
    o.transfersInFlight = inFlight;
    auto store = openHttpStore(s_server->url("store"), o);
    results.push_back(store->read(rq));
  }
  ASSERT_EQ(results[0].size(), rq.size());
  EXPECT_EQ(results[0], results[1]);
  for (int i = 0; i < 64; ++i) {
    const Bytes v = expected(i);
    EXPECT_EQ(*results[1][2 * i], v);
    EXPECT_EQ(*results[1][2 * i + 1], Bytes(v.begin() + i, v.begin() + i + 700));
  }
}

TEST_F(HttpStoreTest, SeveralThreadsShareOneStore) {
  auto store = openHttpStore(s_server->url("store"), fastOptions());
  std::vector<std::thread> threads;
  std::atomic<int> good{0};
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int i = t; i < 64; i += 4) {
        std::vector<Request> rq = {{key(i)}, {key(i), Request::Kind::Suffix, 0, 10}};
        auto r = store->read(rq);
        const Bytes v = expected(i);
        if (r[0] && *r[0] == v && r[1] && *r[1] == Bytes(v.end() - 10, v.end())) ++good;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(good.load(), 64);
  EXPECT_EQ(store->stats().requests, 128u);
}

TEST_F(HttpStoreTest, KeysThatWouldChangeTheUrlAreRefused) {
  auto store = openHttpStore(s_server->url("store"), fastOptions());
  for (const char* bad : {"../secret", "/etc/passwd", "a//b", "0/./1", "a?x=1", "a#b", ""})
    EXPECT_THROW(store->get(bad), InvalidInputError) << bad;
}

std::vector<Request> cacheRequests() {
  std::vector<Request> rq;
  for (int i = 0; i < 20; ++i) rq.push_back({"0/0.0." + std::to_string(i)});
  for (int i = 20; i < 30; ++i) rq.push_back({"0/0.0." + std::to_string(i), Request::Kind::Range, 17, 400});
  rq.push_back({"0/0.0.31", Request::Kind::Suffix, 0, 64});
  rq.push_back({"0/7.7.7"});  // missing
  return rq;
}

void expectCacheResults(const std::vector<std::optional<Bytes>>& r) {
  ASSERT_EQ(r.size(), 32u);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(*r[i], pattern(1000 + 997 * i, i));
  for (int i = 20; i < 30; ++i) {
    const Bytes v = pattern(1000 + 997 * i, i);
    EXPECT_EQ(*r[i], Bytes(v.begin() + 17, v.begin() + 417));
  }
  const Bytes v31 = pattern(1000 + 997 * 31, 31);
  EXPECT_EQ(*r[30], Bytes(v31.end() - 64, v31.end()));
  EXPECT_FALSE(r[31]);
}

std::vector<fs::path> cacheFiles(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename() != "origin.txt") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

TEST_F(HttpStoreTest, CacheDirSecondRunFetchesNothingFromTheOrigin) {
  const fs::path cacheDir = s_root / "cache1";
  const auto rq = cacheRequests();
  {
    auto store = openCachedStore(openHttpStore(s_server->url("store"), fastOptions()), cacheDir);
    expectCacheResults(store->read(rq));
    EXPECT_EQ(store->stats().cacheHits, 0u);
    EXPECT_EQ(s_server->stats()["files"], 32);
  }
  s_server->configure({{"fault", "none"}});  // resets the counters
  {
    auto store = openCachedStore(openHttpStore(s_server->url("store"), fastOptions()), cacheDir);
    expectCacheResults(store->read(rq));
    EXPECT_EQ(store->stats().cacheHits, 32u);
    EXPECT_EQ(store->stats().requests, 32u);
    EXPECT_EQ(s_server->stats()["files"], 0);
  }
  // Names are hex digits (and the kind of read): no key becomes a path.
  const auto files = cacheFiles(cacheDir);
  EXPECT_EQ(files.size(), 32u);
  for (const auto& f : files) {
    EXPECT_EQ(f.string().rfind(cacheDir.string(), 0), 0u);
    EXPECT_EQ(f.filename().string().find_first_not_of("0123456789abcdef-wrsmising"), std::string::npos) << f;
  }
}

TEST_F(HttpStoreTest, CorruptOrTornCacheFilesAreRefetchedAndReplaced) {
  const fs::path cacheDir = s_root / "cache2";
  const auto rq = cacheRequests();
  openCachedStore(openHttpStore(s_server->url("store"), fastOptions()), cacheDir)->read(rq);
  auto files = cacheFiles(cacheDir);
  ASSERT_EQ(files.size(), 32u);
  {  // a flipped byte in the payload
    std::fstream f(files[3], std::ios::in | std::ios::out | std::ios::binary);
    char c = 0;
    f.seekg(100);
    f.get(c);
    f.seekp(100);
    f.put(char(~c));
  }
  fs::resize_file(files[7], fs::file_size(files[7]) / 2);  // torn
  fs::resize_file(files[11], 5);                           // shorter than the header
  s_server->configure({{"fault", "none"}});
  {
    auto store = openCachedStore(openHttpStore(s_server->url("store"), fastOptions()), cacheDir);
    expectCacheResults(store->read(rq));
    EXPECT_EQ(store->stats().cacheRejected, 3u);
    EXPECT_EQ(store->stats().cacheHits, 29u);
    EXPECT_EQ(s_server->stats()["files"], 3);
  }
  s_server->configure({{"fault", "none"}});
  {
    auto store = openCachedStore(openHttpStore(s_server->url("store"), fastOptions()), cacheDir);
    expectCacheResults(store->read(rq));
    EXPECT_EQ(store->stats().cacheRejected, 0u);  // replaced by good files
    EXPECT_EQ(s_server->stats()["files"], 0);
  }
}

TEST_F(HttpStoreTest, CacheDoesNotStoreAFailedFetch) {
  const fs::path cacheDir = s_root / "cache3";
  s_server->configure({{"fault", "500"}, {"count", -1}});
  HttpOptions o = fastOptions();
  o.retries = 1;
  auto store = openCachedStore(openHttpStore(s_server->url("store"), o), cacheDir);
  EXPECT_THROW(store->get(key(2)), IoError);
  EXPECT_TRUE(cacheFiles(cacheDir).empty());
  s_server->configure({{"fault", "none"}});
  EXPECT_EQ(*store->get(key(2)), expected(2));
}

// HTTPS against a loopback server with a self-signed certificate (made here with openssl): refused
// by default, accepted with the certificate as caFile or with the explicit insecure option.
TEST(HttpsStore, CertificatesAreVerifiedUnlessExplicitlyInsecure) {
  const fs::path dir = fs::temp_directory_path() / ("unfurl_zarr_https_" + std::to_string(getpid()));
  fs::remove_all(dir);
  writeFile(dir / "store" / "0" / "0.0.0", pattern(5000, 3));
  const std::string cert = (dir / "cert.pem").string(), key = (dir / "key.pem").string();
  const std::string cmd =
      "openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=127.0.0.1 "
      "-addext subjectAltName=IP:127.0.0.1 -keyout '" +
      key + "' -out '" + cert + "' >/dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0) {
    fs::remove_all(dir);
    GTEST_SKIP() << "openssl could not make a test certificate";
  }
  {
    ZarrHttpServer server(dir, "--tls=" + cert + "," + key);
    const std::string url = "https://127.0.0.1:" + std::to_string(server.port()) + "/store";
    HttpOptions o = fastOptions();
    try {
      openHttpStore(url, o)->get("0/0.0.0");
      ADD_FAILURE() << "a self-signed certificate was accepted by default";
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find(url + "/0/0.0.0"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("ertificate"), std::string::npos) << e.what();
    }
    o.caFile = cert;
    EXPECT_EQ(*openHttpStore(url, o)->get("0/0.0.0"), pattern(5000, 3));
    o.caFile.clear();
    o.insecure = true;
    EXPECT_EQ(*openHttpStore(url, o)->get("0/0.0.0"), pattern(5000, 3));
  }
  fs::remove_all(dir);
}

TEST(HttpUrl, S3MapsToItsHttpsForm) {
  EXPECT_EQ(httpUrlFor("s3://vesuvius-open/scroll1/volume.zarr"),
            "https://vesuvius-open.s3.amazonaws.com/scroll1/volume.zarr");
  EXPECT_EQ(httpUrlFor("s3://bucket"), "https://bucket.s3.amazonaws.com");
  EXPECT_EQ(httpUrlFor("https://host/a.zarr"), "https://host/a.zarr");
  EXPECT_THROW(httpUrlFor("s3:///key"), InvalidInputError);
  EXPECT_THROW(httpUrlFor("ftp://host/a.zarr"), InvalidInputError);
  EXPECT_THROW(httpUrlFor("file:///etc"), InvalidInputError);
}

TEST(HttpUrl, CredentialsAndQueriesAreRedacted) {
  EXPECT_EQ(redactUrl("https://user:pa55@host:8080/s.zarr"), "https://host:8080/s.zarr");
  EXPECT_EQ(redactUrl("https://user@host/s.zarr"), "https://host/s.zarr");
  EXPECT_EQ(redactUrl("https://host/s.zarr?X-Amz-Signature=abc"), "https://host/s.zarr?…");
  EXPECT_EQ(redactUrl("https://host/a@b/s.zarr"), "https://host/a@b/s.zarr");  // '@' in the path
  // No network: opening a store only parses the URL.
  auto store = openHttpStore("https://user:pa55@example.invalid/s.zarr?sig=SECRET");
  EXPECT_EQ(store->describe("0/1.2.3"), "https://example.invalid/s.zarr/0/1.2.3?…");
  EXPECT_THROW(openHttpStore("ftp://user:pa55@host/x"), InvalidInputError);
  try {
    openHttpStore("ftp://user:pa55@host/x");
  } catch (const InvalidInputError& e) {
    EXPECT_EQ(std::string(e.what()).find("pa55"), std::string::npos) << e.what();
  }
}

}  // namespace
