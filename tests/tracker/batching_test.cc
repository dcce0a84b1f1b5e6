// kernels::BackendGroup: trackers on several threads sharing one backend, their steps merged
// into calls over several frames. The trackers must answer exactly as on backends of their own,
// see only their own models, and fail alone on a bad request.
#include "kernels/batching.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <iostream>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <thread>
#include <vector>

#include "kernels/backend.h"
#include "kernels/opencv_interop.h"
#include "service/sequence/synthetic.h"
#include "service/tracker/tracker.h"

namespace wingman {
namespace {

using sequence::SyntheticLook;
using sequence::SyntheticOptions;
using sequence::SyntheticSequence;

// A reusable barrier for n threads (C++17 has none).
class Barrier {
 public:
  explicit Barrier(int n) : n_(n) {}
  void Wait() {
    std::unique_lock<std::mutex> lock(mu_);
    const int generation = generation_;
    if (++arrived_ == n_) {
      arrived_ = 0;
      ++generation_;
      cv_.notify_all();
      return;
    }
    cv_.wait(lock, [&] { return generation_ != generation; });
  }

 private:
  const int n_;
  int arrived_ = 0;
  int generation_ = 0;
  std::mutex mu_;
  std::condition_variable cv_;
};

constexpr int kFrames = 40;

std::vector<std::unique_ptr<SyntheticSequence>> Cameras() {
  std::vector<std::unique_ptr<SyntheticSequence>> cameras;
  for (int c = 0; c < 3; ++c) {
    SyntheticOptions o;
    o.seed = 40 + c;
    o.look = c == 2 ? SyntheticLook::kThermal : SyntheticLook::kDay;
    o.num_frames = kFrames;
    o.frame_size = {480, 360};
    auto seq = SyntheticSequence::Create(o);
    EXPECT_TRUE(seq.ok()) << seq.status();
    cameras.push_back(*std::move(seq));
  }
  return cameras;
}

// Tracks `seq` with `tracker`, waiting at `barrier` (if any) before every frame.
std::vector<TrackResult> Track(Tracker* tracker, const SyntheticSequence& seq, Barrier* barrier) {
  std::vector<TrackResult> out;
  const cv::Mat first = *seq.Frame(0);
  if (barrier != nullptr) barrier->Wait();
  EXPECT_TRUE(tracker->Init(first, *seq.GroundTruth(0)).ok());
  for (int i = 1; i < seq.size(); ++i) {
    const cv::Mat frame = *seq.Frame(i);
    if (barrier != nullptr) barrier->Wait();
    auto r = tracker->Update(frame);
    EXPECT_TRUE(r.ok()) << r.status();
    if (r.ok()) out.push_back(*r);
  }
  return out;
}

// On both backends (Vulkan: one submission per step for the three cameras; skipped where there
// is no Vulkan device or the build has no Vulkan).
class BackendGroupTrackingTest : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<kernels::Backend> NewBackend(bool profile = false) {
    kernels::BackendOptions o;
    o.kind = GetParam();
    o.profile = profile;
    auto b = kernels::CreateBackend(o);
    if (!b.ok()) {
      EXPECT_TRUE(b.status().code() == kernels::StatusCode::kUnavailable) << b.status();
      return nullptr;
    }
    return *std::move(b);
  }

  // The cameras together on `group`, one tracker and thread each, frames released together.
  static std::vector<std::vector<TrackResult>> TrackTogether(
      kernels::BackendGroup* group, const TrackerOptions& options,
      const std::vector<std::unique_ptr<SyntheticSequence>>& cameras) {
    std::vector<std::unique_ptr<Tracker>> trackers;
    for (size_t c = 0; c < cameras.size(); ++c) {
      auto tracker = Tracker::Create(options, group->NewMember());
      EXPECT_TRUE(tracker.ok()) << tracker.status();
      if (!tracker.ok()) return {};
      trackers.push_back(*std::move(tracker));
    }
    Barrier barrier(static_cast<int>(cameras.size()));
    std::vector<std::vector<TrackResult>> together(cameras.size());
    std::vector<std::thread> threads;
    for (size_t c = 0; c < cameras.size(); ++c) {
      threads.emplace_back(
          [&, c] { together[c] = Track(trackers[c].get(), *cameras[c], &barrier); });
    }
    for (std::thread& t : threads) t.join();
    return together;
  }
};

TEST_P(BackendGroupTrackingTest, TrackersInStepMatchTrackersOnTheirOwnBackends) {
  if (NewBackend() == nullptr) GTEST_SKIP() << "no " << GetParam() << " backend here";
  const auto cameras = Cameras();
  // Each camera alone, on a backend of its own.
  std::vector<std::vector<TrackResult>> alone;
  for (const auto& seq : cameras) {
    auto tracker = Tracker::Create(TrackerOptions{}, NewBackend());
    ASSERT_TRUE(tracker.ok()) << tracker.status();
    alone.push_back(Track(tracker->get(), *seq, nullptr));
  }
  // The three together on one shared backend.
  auto group = kernels::BackendGroup::Create(NewBackend(), {std::chrono::milliseconds(50)});
  const std::vector<std::vector<TrackResult>> together =
      TrackTogether(group.get(), TrackerOptions{}, cameras);
  ASSERT_EQ(together.size(), cameras.size());

  for (size_t c = 0; c < cameras.size(); ++c) {
    ASSERT_EQ(together[c].size(), alone[c].size());
    for (size_t i = 0; i < alone[c].size(); ++i) {
      const std::string what = "camera " + std::to_string(c) + " frame " + std::to_string(i + 1);
      EXPECT_EQ(together[c][i].status, alone[c][i].status) << what;
      EXPECT_EQ(together[c][i].box, alone[c][i].box) << what;
      EXPECT_EQ(together[c][i].psr, alone[c][i].psr) << what;
    }
  }
  // The steps were merged: fewer calls to the backend than steps, three frames at a time.
  const kernels::BackendGroupStats stats = group->stats();
  EXPECT_GT(stats.member_steps, 3 * kFrames);
  EXPECT_LT(stats.backend_calls, 0.6 * stats.member_steps) << stats.backend_calls;
  EXPECT_EQ(stats.max_frames, 3);
  std::cout << "3 trackers x " << kFrames << " frames: " << stats.member_steps << " steps in "
            << stats.backend_calls << " backend calls\n";
}

// A frame of every camera is one call per step, and on Vulkan one submission: each tracker's
// translation and scale at its peak, and the updates of the frames before, deferred into it
// (Backend::DetectTranslationAndScaleFrames). Short-term trackers: a long-term tracker's new
// memory template (every template_interval frames at most) uploads its label, which runs the
// deferred updates in a submission of their own.
TEST_P(BackendGroupTrackingTest, AFrameOfEveryCameraIsOneSubmission) {
  std::unique_ptr<kernels::Backend> shared = NewBackend(/*profile=*/true);
  if (shared == nullptr) GTEST_SKIP() << "no " << GetParam() << " backend here";
  kernels::Backend* backend = shared.get();
  auto group = kernels::BackendGroup::Create(std::move(shared), {std::chrono::milliseconds(50)});
  TrackerOptions options;
  options.long_term = false;
  const auto cameras = Cameras();
  const std::vector<std::vector<TrackResult>> together =
      TrackTogether(group.get(), options, cameras);
  ASSERT_EQ(together.size(), cameras.size());
  for (size_t c = 0; c < cameras.size(); ++c) {
    EXPECT_EQ(together[c].size(), static_cast<size_t>(kFrames - 1)) << "camera " << c;
  }
  const kernels::BackendProfile profile = backend->TakeProfile();
  const kernels::BackendGroupStats stats = group->stats();
  EXPECT_EQ(stats.max_frames, 3);
  // A tracked frame is three steps (the detection and the two updates), each one call for the
  // three cameras; the initializations are a few more.
  EXPECT_LE(stats.backend_calls, 3 * (kFrames - 1) + 6) << stats.backend_calls;
  std::cout << "3 short-term trackers x " << kFrames << " frames: " << stats.backend_calls
            << " backend calls";
  if (profile.measured) {  // the CPU backend counts no submissions
    // The tracked frames, and at most one more per camera for the initializations.
    EXPECT_LE(profile.calls, kFrames - 1 + 3);
    std::cout << ", " << profile.calls << " submissions";
  }
  std::cout << "\n";
}

INSTANTIATE_TEST_SUITE_P(Backends, BackendGroupTrackingTest, ::testing::Values("cpu", "vulkan"),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

kernels::TranslationSpec Spec() {
  kernels::TranslationSpec spec;
  spec.cells = {32, 32};
  spec.target_cells = {12.f, 12.f};
  return spec;
}

TEST(BackendGroupTest, MembersSeeOnlyTheirOwnModels) {
  auto group = kernels::BackendGroup::Create(*kernels::CreateBackend({"cpu"}));
  auto a = group->NewMember();
  auto b = group->NewMember();
  const kernels::Frame frame =
      kernels::FrameOf(cv::Mat(240, 320, CV_8UC1, cv::Scalar(90)), kernels::NewFrameId());
  const kernels::Window window{{160.f, 120.f}, {64.f, 64.f}};
  auto ma = a->CreateTranslationModel(Spec());
  ASSERT_TRUE(ma.ok()) << ma.status();
  ASSERT_TRUE(a->UpdateTranslation(frame, {{*ma, window, 1.f}}).ok());
  // b cannot use, copy, read or release a's model.
  std::vector<kernels::TranslationDetectResult> out;
  const kernels::TranslationDetectRequest req{*ma, window, false};
  kernels::Status s = b->DetectTranslation(frame, {&req, 1}, &out);
  EXPECT_EQ(s.code(), kernels::StatusCode::kNotFound) << s;
  EXPECT_NE(s.message().find(std::to_string(*ma)), std::string::npos) << s;
  EXPECT_EQ(b->UpdateTranslation(frame, {{*ma, window, 1.f}}).code(),
            kernels::StatusCode::kNotFound);
  kernels::TranslationFilterState state;
  EXPECT_EQ(b->ReadTranslationFilter(*ma, &state).code(), kernels::StatusCode::kNotFound);
  auto mb = b->CreateTranslationModel(Spec());
  ASSERT_TRUE(mb.ok());
  EXPECT_EQ(b->CopyModel(*ma, *mb).code(), kernels::StatusCode::kNotFound);
  EXPECT_EQ(b->ReleaseModel(*ma).code(), kernels::StatusCode::kNotFound);
  // Members going away release their models; the others' stay.
  b.reset();
  EXPECT_TRUE(a->DetectTranslation(frame, {&req, 1}, &out).ok());
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(a->ReleaseModel(*ma).ok());
  EXPECT_EQ(a->ReleaseModel(*ma).code(), kernels::StatusCode::kNotFound);
}

TEST(BackendGroupTest, ABadRequestFailsOnlyItsMember) {
  auto group = kernels::BackendGroup::Create(*kernels::CreateBackend({"cpu"}),
                                             {std::chrono::milliseconds(100)});
  auto good = group->NewMember();
  auto bad = group->NewMember();
  const kernels::Frame frame =
      kernels::FrameOf(cv::Mat(240, 320, CV_8UC1, cv::Scalar(90)), kernels::NewFrameId());
  const kernels::Window window{{160.f, 120.f}, {64.f, 64.f}};
  auto mg = good->CreateTranslationModel(Spec());
  auto mbad = bad->CreateTranslationModel(Spec());
  ASSERT_TRUE(mg.ok() && mbad.ok());
  // A first frame each, one after the other: both become running streams.
  for (auto [member, model] : {std::pair{good.get(), *mg}, std::pair{bad.get(), *mbad}}) {
    ASSERT_TRUE(member->UpdateTranslation(frame, {{model, window, 1.f}}).ok());
    member->FrameDone(frame.id);
  }
  // The next frame together: one call over both frames, of which one is bad.
  const kernels::Frame next =
      kernels::FrameOf(cv::Mat(240, 320, CV_8UC1, cv::Scalar(95)), kernels::NewFrameId());
  Barrier barrier(2);
  kernels::Status good_status, bad_status;
  std::thread t1([&] {
    barrier.Wait();
    good_status = good->UpdateTranslation(next, {{*mg, window, 0.5f}});
    good->FrameDone(next.id);
  });
  std::thread t2([&] {
    barrier.Wait();
    const kernels::Window nan{{NAN, 120.f}, {64.f, 64.f}};
    bad_status = bad->UpdateTranslation(next, {{*mbad, nan, 0.5f}});
    bad->FrameDone(next.id);
  });
  t1.join();
  t2.join();
  EXPECT_TRUE(good_status.ok()) << good_status;
  EXPECT_EQ(bad_status.code(), kernels::StatusCode::kInvalidArgument) << bad_status;
  EXPECT_EQ(group->stats().max_frames, 2);
  // The good member's model learned: it detects.
  std::vector<kernels::TranslationDetectResult> out;
  const kernels::TranslationDetectRequest req{*mg, window, false};
  EXPECT_TRUE(good->DetectTranslation(frame, {&req, 1}, &out).ok());
}

// A member alone runs at once, whatever max_wait is (the test would take minutes otherwise);
// so does a member whose partner sits between frames.
TEST(BackendGroupTest, NobodyWaitsForAMemberOutsideAFrame) {
  auto group = kernels::BackendGroup::Create(*kernels::CreateBackend({"cpu"}),
                                             {std::chrono::seconds(120)});
  auto a = group->NewMember();
  auto idle = group->NewMember();  // never steps: outside any frame
  const kernels::Frame frame =
      kernels::FrameOf(cv::Mat(240, 320, CV_8UC1, cv::Scalar(90)), kernels::NewFrameId());
  auto m = a->CreateTranslationModel(Spec());
  ASSERT_TRUE(m.ok());
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(a->UpdateTranslation(frame, {{*m, {{160.f, 120.f}, {64.f, 64.f}}, 0.5f}}).ok());
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(60));
  EXPECT_EQ(group->stats().backend_calls, 5);
}

}  // namespace
}  // namespace wingman
