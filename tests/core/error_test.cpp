#include "unfurl/core/error.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <iterator>
#include <new>

using namespace unfurl;

TEST(Error, EveryStatusHasAStableName) {
  // By code, Status::Ok = 0 to Status::Internal = 7 (the values are stable: the C API and the CLI's
  // exit codes are derived from them).
  const char* const names[] = {"ok", "invalid_input", "topology",  "solver",
                               "io", "out_of_memory", "cancelled", "internal"};
  static_assert(std::size(names) == std::size_t(Status::Internal) + 1);
  for (std::size_t code = 0; code < std::size(names); ++code)
    EXPECT_EQ(statusName(static_cast<Status>(code)), names[code]) << "code " << code;
  EXPECT_EQ(statusName(static_cast<Status>(99)), "unknown");
}

TEST(Error, SubclassesCarryTheirStatus) {
  EXPECT_EQ(InvalidInputError("x").status(), Status::InvalidInput);
  EXPECT_EQ(TopologyError("x").status(), Status::Topology);
  EXPECT_EQ(SolverError("x").status(), Status::Solver);
  EXPECT_EQ(IoError("x").status(), Status::Io);
  EXPECT_EQ(OutOfMemoryError("x").status(), Status::OutOfMemory);
  EXPECT_EQ(CancelledError("x").status(), Status::Cancelled);
  EXPECT_EQ(InternalError("x").status(), Status::Internal);
}

TEST(Error, MessagesNameTheFileAndTheLocation) {
  EXPECT_EQ(fileMessage("a/b.obj", "empty file"), "a/b.obj: empty file");
  EXPECT_EQ(lineMessage("b.obj", 12, "bad face"), "b.obj: line 12: bad face");
  EXPECT_EQ(byteMessage("c.ply", 84, "truncated"), "c.ply: byte 84: truncated");
}

TEST(Error, StatusOfMapsStandardExceptions) {
  EXPECT_EQ(statusOf(IoError("x")), Status::Io);
  EXPECT_EQ(statusOf(std::bad_alloc()), Status::OutOfMemory);
  EXPECT_EQ(statusOf(std::filesystem::filesystem_error("x", std::error_code())), Status::Io);
  EXPECT_EQ(statusOf(std::runtime_error("x")), Status::Internal);
}
