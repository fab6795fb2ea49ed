#include "unfurl/flatten/dependency_info.hpp"

#include <gtest/gtest.h>

TEST(FlattenDependencies, ReportsCholmodAndEigen34) {
  const auto deps = unfurl::flatten::dependencyVersions();
  ASSERT_EQ(deps.size(), 2u);
  EXPECT_EQ(deps[0].name, "CHOLMOD");
  EXPECT_NE(deps[0].version, "0.0.0");
  EXPECT_EQ(deps[1].name, "Eigen");
  EXPECT_EQ(deps[1].version.rfind("3.4", 0), 0u) << deps[1].version;
}
