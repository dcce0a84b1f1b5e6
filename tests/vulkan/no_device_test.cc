// Without a Vulkan driver (ctest runs this with VK_ICD_FILENAMES=/nonexistent), creating a
// context fails with UNAVAILABLE and a clear message instead of crashing.
#include <cstdlib>

#include <gtest/gtest.h>

#include "kernels/backend.h"
#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"

namespace wingman::kernels::vulkan {
namespace {

TEST(VulkanNoDeviceTest, ContextCreationIsUnavailable) {
  if (std::getenv("VK_ICD_FILENAMES") == nullptr) {
    GTEST_SKIP() << "run with VK_ICD_FILENAMES=/nonexistent (ctest sets it)";
  }
  for (bool validation : {false, true}) {
    VulkanContextOptions options;
    options.validation = validation;
    auto context = VulkanContext::Create(options);
    ASSERT_FALSE(context.ok());
    EXPECT_EQ(context.status().code(), StatusCode::kUnavailable) << context.status();
    EXPECT_FALSE(context.status().message().empty());
    std::cout << context.status() << "\n";
  }
}

// The one place that chooses: "vulkan" fails clearly, "auto" falls back to the CPU.
TEST(VulkanNoDeviceTest, BackendChoiceFallsBackToCpu) {
  if (std::getenv("VK_ICD_FILENAMES") == nullptr) {
    GTEST_SKIP() << "run with VK_ICD_FILENAMES=/nonexistent (ctest sets it)";
  }
  auto vk = CreateBackend({"vulkan"});
  ASSERT_FALSE(vk.ok());
  EXPECT_EQ(vk.status().code(), StatusCode::kUnavailable) << vk.status();
  EXPECT_NE(std::string(vk.status().message()).find("vulkan"), std::string::npos) << vk.status();
  auto automatic = CreateBackend({"auto"});
  ASSERT_TRUE(automatic.ok()) << automatic.status();
  EXPECT_EQ((*automatic)->name(), "cpu");
}

}  // namespace
}  // namespace wingman::kernels::vulkan
