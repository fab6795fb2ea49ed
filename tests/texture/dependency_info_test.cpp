#include "unfurl/texture/dependency_info.hpp"

#include <gtest/gtest.h>

TEST(TextureDependencies, CreatesAnEmbree3DeviceAndReportsOpenExr3) {
  const auto deps = unfurl::texture::dependencyVersions();
  ASSERT_EQ(deps.size(), 2u);
  EXPECT_EQ(deps[0].name, "Embree");
  EXPECT_EQ(deps[0].version.rfind("3.", 0), 0u) << deps[0].version;
  EXPECT_EQ(deps[1].name, "OpenEXR");
  EXPECT_EQ(deps[1].version.rfind("3.", 0), 0u) << deps[1].version;
}
