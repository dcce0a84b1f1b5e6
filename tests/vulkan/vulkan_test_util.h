// Shared fixture of the Vulkan tests: a context on the default device (lavapipe on a machine
// without a GPU), skipped with a message where no Vulkan device exists, and the validation
// layer's error count asserted to be zero at the end of every test (ctest runs these tests with
// WINGMAN_VK_VALIDATION=1).
#ifndef WINGMAN_TESTS_VULKAN_VULKAN_TEST_UTIL_H_
#define WINGMAN_TESTS_VULKAN_VULKAN_TEST_UTIL_H_

#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"

namespace wingman::kernels::vulkan {

class VulkanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Result<std::unique_ptr<VulkanContext>> context = VulkanContext::Create();
    if (context.status().code() == StatusCode::kUnavailable) {
      GTEST_SKIP() << "no Vulkan device: " << context.status().message();
    }
    ASSERT_TRUE(context.ok()) << context.status();
    context_ = *std::move(context);
    const char* env = std::getenv("WINGMAN_VK_VALIDATION");
    if (env != nullptr && std::strcmp(env, "1") == 0 && !context_->validation_enabled()) {
      std::cerr << "note: WINGMAN_VK_VALIDATION=1 but VK_LAYER_KHRONOS_validation is not "
                   "installed; running without validation\n";
    }
  }

  void TearDown() override {
    if (context_ == nullptr) return;
    EXPECT_EQ(context_->validation_error_count(), 0) << ValidationReport();
  }

  std::string ValidationReport() const {
    std::string report;
    for (const std::string& m : context_->validation_errors()) report += m + "\n";
    return report;
  }

  Buffer MakeBuffer(std::size_t bytes) {
    Result<Buffer> b = context_->CreateBuffer(bytes);
    EXPECT_TRUE(b.ok()) << b.status();
    return b.ok() ? *std::move(b) : Buffer();
  }

  std::unique_ptr<VulkanContext> context_;
};

}  // namespace wingman::kernels::vulkan

#endif  // WINGMAN_TESTS_VULKAN_VULKAN_TEST_UTIL_H_
