// unfurl-mpi batch's assignment of jobs to ranks (apps/mpi/mpi_batch.cpp, no MPI needed): small
// jobs whole, largest first to the least loaded rank; a job split instead when that shortens the
// batch; the manifest's "split" obeyed; estimates from the segments' 3D area × scale².

#include "mpi_batch.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::cli::mpi {
namespace {

namespace fs = std::filesystem;

// A flat nx × ny grid of unit squares (area nx · ny) written as OBJ.
fs::path writeGrid(const test::TempDir& dir, const std::string& name, int nx, int ny) {
  const fs::path path = dir / (name + ".obj");
  segment::writeMesh(path, test::makeGrid(nx, ny, 1.0));
  return path;
}

BatchJob job(const fs::path& segment, double scale, std::optional<bool> split = std::nullopt) {
  BatchJob j;
  j.name = segment.stem().string();
  j.segment = segment;
  j.scale = scale;
  j.split = split;
  return j;
}

TEST(MpiBatch, SmallJobsGoWholeLargestFirstToTheLeastLoadedRank) {
  const test::TempDir dir;
  const fs::path big = writeGrid(dir, "big", 20, 10), mid = writeGrid(dir, "mid", 10, 10),
                 small = writeGrid(dir, "small", 10, 5);
  // Estimates 800, 400, 400, 200 px (area × 2²); 2 ranks: 800 | 400 + 400, then 200 to rank 0:
  // 1000 | 800. Splitting the 200 job instead gives 800 + 100 = 900 < 1000: it is split.
  const std::vector<BatchJob> jobs = {job(big, 2), job(mid, 2), job(mid, 2), job(small, 2)};
  std::vector<double> estimates;
  const std::vector<int> owner = assignBatchJobs(jobs, 2, 1e9, estimates);
  EXPECT_EQ(estimates, (std::vector<double>{800, 400, 400, 200}));
  EXPECT_EQ(owner, (std::vector<int>{0, 1, 1, -1}));
}

TEST(MpiBatch, EqualJobsThatBalanceStayWholeAndLargeOnesAreSplit) {
  const test::TempDir dir;
  const fs::path grid = writeGrid(dir, "g", 10, 10);
  std::vector<double> estimates;
  // Four equal jobs on 2 ranks: 2 each, nothing to gain by splitting.
  EXPECT_EQ(assignBatchJobs({job(grid, 1), job(grid, 1), job(grid, 1), job(grid, 1)}, 2, 1e9, estimates),
            (std::vector<int>{0, 1, 0, 1}));
  // A job at or above the threshold (100 px here) is split; the two small ones balance.
  EXPECT_EQ(assignBatchJobs({job(grid, 1), job(grid, 0.5), job(grid, 0.5)}, 2, 100, estimates),
            (std::vector<int>{-1, 0, 1}));
}

TEST(MpiBatch, TheManifestsSplitIsObeyed) {
  const test::TempDir dir;
  const fs::path grid = writeGrid(dir, "g", 10, 10), small = writeGrid(dir, "s", 10, 5);
  std::vector<double> estimates;
  // "split": false stays whole above the threshold and is never the one split to balance;
  // "split": true is split without reading its segment.
  const std::vector<BatchJob> jobs = {job(grid, 1, false), job(grid, 1), job(small, 1, false),
                                      job(dir / "missing.obj", 1, true)};
  EXPECT_EQ(assignBatchJobs(jobs, 2, 10, estimates), (std::vector<int>{0, -1, 1, -1}));
  EXPECT_EQ(estimates[3], 0.0);
  // An unreadable segment names its job.
  try {
    assignBatchJobs({job(grid, 1), job(dir / "missing.obj", 1)}, 2, 1e9, estimates);
    FAIL() << "a missing segment was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("job 1 (missing)"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace unfurl::cli::mpi
