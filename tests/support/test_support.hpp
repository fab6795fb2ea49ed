#pragma once
// Helpers shared by the test suites.

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <string_view>

#include "unfurl/core/error.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::test {

/// ../shared/data when it exists, otherwise nullopt (tests then GTEST_SKIP with a message).
std::optional<std::filesystem::path> sharedDataDir();

/// Skips the current test with a visible message when ../shared/data is missing.
#define UNFURL_REQUIRE_SHARED_DATA(var)                                                  \
  const auto var##_opt = ::unfurl::test::sharedDataDir();                                \
  if (!var##_opt) GTEST_SKIP() << "../shared/data not found: skipping shared-data test"; \
  const std::filesystem::path var = *var##_opt

/// Runs `f`, expects an unfurl::Error with `status` whose message contains every part.
template <typename F>
void expectError(F&& f, Status status, std::initializer_list<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "no exception thrown";
  } catch (const Error& e) {
    EXPECT_EQ(e.status(), status) << e.what();
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << "'" << part << "' not in: " << e.what();
    }
  }
}

/// Runs fn, expects an unfurl::Error with `status`, returns its message ("" if nothing was thrown).
template <typename Fn>
std::string errorOf(Fn&& fn, Status status = Status::InvalidInput) {
  try {
    fn();
  } catch (const Error& e) {
    EXPECT_EQ(e.status(), status) << e.what();
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "unexpected exception type: " << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no exception thrown";
  return "";
}

/// Runs run(progress) once with a progress that counts its reports (at least `minReports`), then 4
/// times with one that stops at a report chosen at random among them: each of those runs must end
/// with Cancelled and report nothing after the one that stopped it.
template <typename Run>
void expectCancelledAtAnyReport(Run&& run, std::mt19937& random, int minReports) {
  std::atomic<int> reports{0};
  run(Progress([&](double, std::string_view) {
    ++reports;
    return true;
  }));
  const int total = reports.load();
  ASSERT_GE(total, minReports);
  for (int trial = 0; trial < 4; ++trial) {
    const int stopAt = std::uniform_int_distribution<int>(1, total)(random);
    std::atomic<int> seen{0};
    const Progress stop([&](double, std::string_view) { return ++seen < stopAt; });
    expectError([&] { run(stop); }, Status::Cancelled, {});
    EXPECT_EQ(seen.load(), stopAt) << "went on reporting after the cancel";
  }
}

/// A fresh temporary folder, removed with everything in it on destruction.
class TempDir {
public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return m_path; }
  std::filesystem::path operator/(std::string_view name) const { return m_path / name; }

private:
  std::filesystem::path m_path;
};

/// Writes bytes to a file (overwrites).
void writeFile(const std::filesystem::path& path, std::string_view bytes);
std::string readFile(const std::filesystem::path& path);
/// Every regular file under `root` (e.g. a zarr store), by path relative to it, with its bytes.
/// The VmFlags line of /proc/self/smaps for the mapping that holds address p ("" if none or not
/// Linux): e.g. "rd wr mr mw me ac hg" — "hg" marks memory advised for huge pages.
std::string vmFlagsAt(const void* p);

/// Whether the mapping that holds p is advised for transparent huge pages (VmFlags "hg").
bool advisedForHugePages(const void* p);

std::map<std::string, std::string> storeFiles(const std::filesystem::path& root);

/// A planar grid in z = 0 over [0, nx·h] × [0, ny·h] with (nx+1)(ny+1) vertices, 2·nx·ny
/// counter-clockwise faces (normal +z). Vertex (i, j) has index j·(nx+1) + i.
segment::Mesh makeGrid(int nx, int ny, double h = 1.0);
/// A grid on z = curvature-free cylinder x = r sin θ, z = r (1 − cos θ) over θ ∈ [0, angle],
/// y ∈ [0, height]: developable. nu × nv quads, counter-clockwise seen from outside.
segment::Mesh makeCylinderPatch(int nu, int nv, double radius, double angle, double height);
/// A grid on the sphere of radius r over the square [−e, e]² (z = sqrt(r² − x² − y²)): not
/// developable. n × n quads.
segment::Mesh makeSphericalCap(int n, double radius, double extent);
/// The faces of `mesh` whose centroid passes `keep`, with their vertices renumbered in order of
/// first use (positions only).
segment::Mesh submesh(const segment::Mesh& mesh, const std::function<bool(const Vec3d&)>& keep);
/// A closed tetrahedron (4 vertices, 4 consistently oriented faces).
segment::Mesh makeTetrahedron();
/// A Möbius strip of n quads (2n triangles) around the z axis (radius 2, width 1); the last quad
/// closes the strip with a half twist.
segment::Mesh makeMoebiusStrip(int n);

/// Expects run(mesh) to refuse a 1 × 1 grid given a third face {0, 1, vertex} (past its 4 vertices)
/// with InvalidInput naming face 2 and the vertex.
template <typename Run>
void expectFaceIndexOutOfRangeRejected(Run&& run, std::uint32_t vertex) {
  segment::Mesh mesh = makeGrid(1, 1);
  mesh.faces.push_back({0, 1, vertex});
  expectError([&] { run(mesh); }, Status::InvalidInput, {"face 2 references vertex " + std::to_string(vertex)});
}

}  // namespace unfurl::test
