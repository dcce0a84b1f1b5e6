// Whole-tracker parity on real dev sequences (tracker_parity.h): the tracker on the Vulkan and on
// the CPU backend agree frame by frame (IoU > 0.95) on tir_airplane and uav123_10fps_car14.
// Skips when the data is absent.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "service/sequence/sequence.h"
#include "tests/vulkan/tracker_parity.h"

#ifndef WINGMAN_DEFAULT_DATA_DIR
#define WINGMAN_DEFAULT_DATA_DIR ""
#endif

namespace wingman::kernels {
namespace {

std::string DataDir() {
  const char* env = std::getenv("WINGMAN_DATA_DIR");
  if (env != nullptr && env[0] != '\0') return env;
  return WINGMAN_DEFAULT_DATA_DIR;
}

// Real dev sequences (thermal and day). The tracker amplifies tiny differences where its scale
// response is flat or the target is occluded: the CPU backend against itself with the initial box
// moved by 0.001 px parts (IoU <= 0.95) after 6 frames on otb_jogging1 and 7 on
// dtb70_mountainbike6, so parity is asserted where the tracker is well conditioned, and the
// kernel-level tests above bound the backends' difference at every step.
TEST(VulkanTrackerParityTest, RealDevSequences) {
  if (!CreateBackend({"vulkan"}).ok()) GTEST_SKIP() << "no Vulkan device";
  int run = 0;
  for (const char* name : {"tir_airplane", "uav123_10fps_car14"}) {
    const std::string dir = DataDir() + "/" + name;
    if (!std::filesystem::exists(dir)) {
      std::printf("data absent, skipped: %s\n", dir.c_str());
      continue;
    }
    ++run;
    auto seq = sequence::DiskSequence::Open(dir);
    ASSERT_TRUE(seq.ok()) << seq.status();
    const int agree = AgreeingFrames(**seq, 150);
    std::printf("[ PARITY   ] %s: %d frames agree\n", (*seq)->name().c_str(), agree);
    EXPECT_GE(agree, 149) << name;
  }
  if (run == 0) GTEST_SKIP() << "dev sequences absent under " << DataDir();
}

}  // namespace
}  // namespace wingman::kernels
