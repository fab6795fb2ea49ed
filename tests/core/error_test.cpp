#include "unfurl/core/error.hpp"

#include <gtest/gtest.h>

#include <new>

using namespace unfurl;

TEST(Error, EveryStatusHasAStableName) {
  EXPECT_EQ(statusName(Status::Ok), "ok");
  EXPECT_EQ(statusName(Status::InvalidInput), "invalid_input");
  EXPECT_EQ(statusName(Status::Topology), "topology");
  EXPECT_EQ(statusName(Status::Solver), "solver");
  EXPECT_EQ(statusName(Status::Io), "io");
  EXPECT_EQ(statusName(Status::OutOfMemory), "out_of_memory");
  EXPECT_EQ(statusName(Status::Cancelled), "cancelled");
  EXPECT_EQ(statusName(Status::Internal), "internal");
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
