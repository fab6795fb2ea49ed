#pragma once
// Test helper: runs tests/volume/zarr_http_server.py (with /usr/bin/python3) on 127.0.0.1 serving
// a folder, and talks to its control endpoints (/__config, /__stats) with libcurl.

#include <curl/curl.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace unfurl::test {

class ZarrHttpServer {
public:
  static std::string script() { return UNFURL_ZARR_HTTP_SERVER; }

  /// Starts the server on `root`. Throws std::runtime_error if it does not start.
  /// `option`: one extra argument for the script (e.g. "--tls=cert.pem,key.pem").
  explicit ZarrHttpServer(const std::filesystem::path& root, const std::string& option = "") {
    int toChild[2], fromChild[2];
    if (pipe(toChild) != 0 || pipe(fromChild) != 0) throw std::runtime_error("pipe failed");
    m_pid = fork();
    if (m_pid < 0) throw std::runtime_error("fork failed");
    if (m_pid == 0) {
      dup2(toChild[0], 0);
      dup2(fromChild[1], 1);
      close(toChild[1]);
      close(fromChild[0]);
      if (option.empty())
        execl("/usr/bin/python3", "python3", script().c_str(), root.c_str(), (char*)nullptr);
      else
        execl("/usr/bin/python3", "python3", script().c_str(), root.c_str(), option.c_str(), (char*)nullptr);
      _exit(127);
    }
    close(toChild[0]);
    close(fromChild[1]);
    m_stdin = toChild[1];
    std::string line;
    char c;
    while (read(fromChild[0], &c, 1) == 1 && c != '\n') line += c;
    close(fromChild[0]);
    if (line.rfind("PORT ", 0) != 0) {
      stop();
      throw std::runtime_error("the test HTTP server did not start (got '" + line + "')");
    }
    m_port = std::stoi(line.substr(5));
  }
  ~ZarrHttpServer() { stop(); }
  ZarrHttpServer(const ZarrHttpServer&) = delete;
  ZarrHttpServer& operator=(const ZarrHttpServer&) = delete;

  int port() const { return m_port; }
  std::string url(const std::string& path = "") const {
    return "http://127.0.0.1:" + std::to_string(m_port) + (path.empty() ? "" : "/" + path);
  }

  /// Sets the fault (see the script) and resets the counters.
  void configure(const nlohmann::json& config) { request("/__config", config.dump()); }
  /// {"requests", "files", "faults", "by_path"}.
  nlohmann::json stats() { return nlohmann::json::parse(request("/__stats", "")); }

  /// Ends the server (the destructor does too): its URLs refuse connections from then on.
  void stop() {
    if (m_stdin >= 0) close(m_stdin), m_stdin = -1;
    if (m_pid > 0) {
      kill(m_pid, SIGTERM);
      waitpid(m_pid, nullptr, 0);
      m_pid = -1;
    }
  }

private:
  static size_t collect(char* data, size_t size, size_t n, void* user) {
    static_cast<std::string*>(user)->append(data, size * n);
    return size * n;
  }

  std::string request(const std::string& path, const std::string& postBody) {
    CURL* e = curl_easy_init();
    std::string out;
    const std::string u = url() + path;
    curl_easy_setopt(e, CURLOPT_URL, u.c_str());
    curl_easy_setopt(e, CURLOPT_WRITEFUNCTION, &collect);
    curl_easy_setopt(e, CURLOPT_WRITEDATA, &out);
    if (!postBody.empty()) curl_easy_setopt(e, CURLOPT_POSTFIELDS, postBody.c_str());
    const CURLcode code = curl_easy_perform(e);
    curl_easy_cleanup(e);
    if (code != CURLE_OK) throw std::runtime_error("control request " + path + " failed");
    return out;
  }

  pid_t m_pid = -1;
  int m_stdin = -1;
  int m_port = 0;
};

}  // namespace unfurl::test
