// Whole-tracker parity between the Vulkan and the CPU backend (backend_vulkan_test.cc,
// tracker_parity_test.cc): the same tracker on both, frame by frame.
#ifndef WINGMAN_TESTS_VULKAN_TRACKER_PARITY_H_
#define WINGMAN_TESTS_VULKAN_TRACKER_PARITY_H_

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include <opencv2/core.hpp>

#include "kernels/backend.h"
#include "kernels/cpu/backend_cpu.h"
#include "service/sequence/synthetic.h"
#include "service/tracker/tracker.h"

namespace wingman::kernels {

inline double IoU(const cv::Rect2f& a, const cv::Rect2f& b) {
  const float inter = (a & b).area();
  const float uni = a.area() + b.area() - inter;
  return uni > 0.f ? inter / uni : 0.0;
}

// Tracks `frames` frames of `seq` with both backends; returns how many leading frames agree
// (both report a box with IoU > 0.95, or both report lost).
inline int AgreeingFrames(const sequence::SequenceSource& seq, int frames) {
  auto vk = CreateBackend({"vulkan"});
  if (!vk.ok()) return -1;
  auto tv = Tracker::Create(TrackerOptions{}, std::shared_ptr<Backend>(*std::move(vk)));
  auto tc = Tracker::Create(TrackerOptions{}, std::shared_ptr<Backend>(CreateCpuBackend(1)));
  EXPECT_TRUE(tv.ok() && tc.ok());
  auto first = seq.Frame(0);
  EXPECT_TRUE(first.ok());
  const auto box = seq.GroundTruth(0);
  EXPECT_TRUE(box.has_value());
  EXPECT_TRUE((*tv)->Init(*first, *box).ok());
  EXPECT_TRUE((*tc)->Init(*first, *box).ok());
  for (int i = 1; i < std::min(frames, seq.size()); ++i) {
    auto frame = seq.Frame(i);
    EXPECT_TRUE(frame.ok());
    auto rv = (*tv)->Update(*frame);
    auto rc = (*tc)->Update(*frame);
    EXPECT_TRUE(rv.ok()) << rv.status();
    EXPECT_TRUE(rc.ok()) << rc.status();
    if (!rv.ok() || !rc.ok()) return i - 1;
    const bool both_lost =
        rv->status == TrackStatus::kLost && rc->status == TrackStatus::kLost;
    const double iou = IoU(rv->box, rc->box);
    if (std::getenv("WINGMAN_PARITY_VERBOSE") != nullptr) {
      std::printf("%3d iou %.4f  vk (%.5f,%.5f %.5fx%.5f) psr %.5f apce %.2f s %.6f  cpu (%.5f,%.5f "
                  "%.5fx%.5f) psr %.5f apce %.2f s %.6f\n",
                  i, iou, rv->box.x, rv->box.y, rv->box.width, rv->box.height, rv->psr, rv->apce,
                  rv->scale_psr, rc->box.x, rc->box.y, rc->box.width, rc->box.height, rc->psr,
                  rc->apce, rc->scale_psr);
    }
    if (!both_lost && iou <= 0.95) {
      std::printf("%s: frame %d differs: IoU %.3f, psr %.2f vs %.2f\n", seq.name().c_str(), i, iou,
                  rv->psr, rc->psr);
      return i - 1;
    }
  }
  return std::min(frames, seq.size()) - 1;
}

}  // namespace wingman::kernels

#endif  // WINGMAN_TESTS_VULKAN_TRACKER_PARITY_H_
