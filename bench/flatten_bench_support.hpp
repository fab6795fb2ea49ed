#pragma once
// What the flattening benchmarks share: the scroll-like test sheet and a run in a child process.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <type_traits>

#include "unfurl/phantom/sheet.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::bench {

/// The sheet of bench_flatten: `turns` of the phantom's spiral with gentle waviness and 1.5-voxel
/// bumps along the normal (so it is not developable: ABF++ has work to do), ~targetFaces faces.
/// `developable` drops the bumps (the material model's known answer: a fold-free sheet, L2 = 1).
inline segment::Mesh bumpySheet(double targetFaces, bool developable = false, double turns = 1.5) {
  phantom::SpiralSheetParams params;
  params.turns = turns;
  params.bumpAmplitude = developable ? 0.0 : 1.5;
  const phantom::SpiralSheet sheet(params);
  const double aspect = sheet.length() / params.height;
  const int rows = std::max(2, int(std::sqrt(targetFaces / (2.0 * aspect))) + 1);
  const int columns = std::max(2, int(targetFaces / (2.0 * (rows - 1))) + 1);
  return phantom::makeSheetMesh(sheet, 0.0, sheet.length(), 0.0, params.height, columns, rows);
}

/// Runs fill(row) in a child process (so peak RSS is the run's own) and returns the row it filled,
/// with the child's peak RSS (MB), user and system seconds from wait4. Row is trivially copyable
/// with the fields error (char array: an exception's message, or "child died"), rssMb,
/// userSeconds and systemSeconds.
template <typename Row, typename Fill>
Row runInChild(Fill&& fill) {
  static_assert(std::is_trivially_copyable_v<Row>);
  int fds[2];
  if (pipe(fds) != 0) std::abort();
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    Row row{};
    try {
      fill(row);
    } catch (const std::exception& e) {
      std::snprintf(row.error, sizeof row.error, "%s", e.what());
    }
    if (write(fds[1], &row, sizeof row) != ssize_t(sizeof row)) _exit(2);
    _exit(0);
  }
  close(fds[1]);
  Row row{};
  if (read(fds[0], &row, sizeof row) != ssize_t(sizeof row)) std::snprintf(row.error, sizeof row.error, "child died");
  close(fds[0]);
  int status = 0;
  rusage usage{};
  wait4(pid, &status, 0, &usage);
  row.rssMb = double(usage.ru_maxrss) / 1024.0;
  row.userSeconds = double(usage.ru_utime.tv_sec) + 1e-6 * double(usage.ru_utime.tv_usec);
  row.systemSeconds = double(usage.ru_stime.tv_sec) + 1e-6 * double(usage.ru_stime.tv_usec);
  return row;
}

}  // namespace unfurl::bench
