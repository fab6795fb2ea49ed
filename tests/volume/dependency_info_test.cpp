#include "unfurl/volume/dependency_info.hpp"

#include <gtest/gtest.h>

TEST(VolumeDependencies, ReportsOpenVdb10) {
  const auto deps = unfurl::volume::dependencyVersions();
  ASSERT_EQ(deps.size(), 1u);
  EXPECT_EQ(deps[0].name, "OpenVDB");
  EXPECT_EQ(deps[0].version.rfind("10.", 0), 0u) << deps[0].version;
}
