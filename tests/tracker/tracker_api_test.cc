// Tests of the tracker's API contract (service/tracker/tracker.h): option validation, Init and
// Update errors and their codes, recovery after a rejected frame, Reinit, and the sanity of every
// returned field.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <string>
#include <vector>

#include "service/tracker/tracker.h"

namespace wingman {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// True when `text` contains `word` as a whole identifier (so "learning_rate" is not matched by
// "scale_learning_rate").
bool NamesField(const std::string& text, const std::string& word) {
  const std::regex re("(^|[^A-Za-z0-9_])" + word + "([^A-Za-z0-9_]|$)");
  return std::regex_search(text, re);
}

// A smooth random texture, CV_8UC1 or CV_8UC3, values spread over [30, 225].
cv::Mat Texture(cv::Size size, int channels, std::uint64_t seed, double sigma = 2.0) {
  cv::RNG rng(seed);
  cv::Mat noise(size, CV_32FC(channels));
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), sigma);
  cv::normalize(noise, noise, 30.0, 225.0, cv::NORM_MINMAX);
  cv::Mat out;
  noise.convertTo(out, CV_8U);
  return out;
}

// A frame with a textured target pasted at integer position `tl` over a different texture.
cv::Mat Scene(cv::Size frame_size, cv::Size target_size, cv::Point tl, int channels = 1) {
  cv::Mat frame = Texture(frame_size, channels, 11, 5.0);
  const cv::Mat target = Texture(target_size, channels, 22, 1.5);
  const cv::Rect r = cv::Rect(tl, target_size) & cv::Rect(cv::Point(0, 0), frame_size);
  target(cv::Rect(r.tl() - tl, r.size())).copyTo(frame(r));
  return frame;
}

class ValidateTest : public ::testing::Test {
 protected:
  // Expects `options` to be rejected with INVALID_ARGUMENT naming every field in `fields`, and
  // Tracker::Create to refuse them the same way.
  void ExpectRejected(const TrackerOptions& options, const std::vector<std::string>& fields,
                      const std::string& what) {
    SCOPED_TRACE(what);
    const absl::Status s = options.Validate();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
    for (const auto& field : fields) {
      EXPECT_TRUE(NamesField(std::string(s.message()), field))
          << "message does not name '" << field << "': " << s;
    }
    auto tracker = Tracker::Create(options);
    EXPECT_EQ(tracker.status().code(), absl::StatusCode::kInvalidArgument) << tracker.status();
  }

  // Sets one field with `set` and expects the message to name `field`.
  void ExpectFieldRejected(const std::string& field,
                           const std::function<void(TrackerOptions&)>& set,
                           const std::string& what) {
    TrackerOptions options;
    set(options);
    ExpectRejected(options, {field}, field + " " + what);
  }
};

TEST_F(ValidateTest, AcceptsDefaults) {
  EXPECT_TRUE(TrackerOptions{}.Validate().ok()) << TrackerOptions{}.Validate();
  auto tracker = Tracker::Create(TrackerOptions{});
  ASSERT_TRUE(tracker.ok()) << tracker.status();
  EXPECT_FALSE((*tracker)->backend_name().empty());
}

TEST_F(ValidateTest, AcceptsBoundaryValues) {
  TrackerOptions o;
  o.padding = 0.f;
  o.learning_rate = 1.f;
  o.histogram_weight = 0.f;   // disables the histograms
  o.apce_update_ratio = 0.f;  // disables the gate
  o.num_scales = 1;           // disables scale estimation
  EXPECT_TRUE(o.Validate().ok()) << o.Validate();
  o.histogram_weight = 1.f;
  o.apce_update_ratio = 1.f;
  EXPECT_TRUE(o.Validate().ok()) << o.Validate();
}

TEST_F(ValidateTest, RejectsBadRanges) {
  ExpectFieldRejected(
      "padding", [](TrackerOptions& o) { o.padding = -0.5f; }, "< 0");
  ExpectFieldRejected(
      "cell_size", [](TrackerOptions& o) { o.cell_size = 0; }, "0");
  ExpectFieldRejected(
      "cell_size", [](TrackerOptions& o) { o.cell_size = -4; }, "< 0");
  ExpectFieldRejected(
      "learning_rate", [](TrackerOptions& o) { o.learning_rate = 0.f; }, "0");
  ExpectFieldRejected(
      "learning_rate", [](TrackerOptions& o) { o.learning_rate = 1.5f; }, "> 1");
  ExpectFieldRejected(
      "learning_rate", [](TrackerOptions& o) { o.learning_rate = -0.1f; }, "< 0");
  ExpectFieldRejected(
      "num_scales", [](TrackerOptions& o) { o.num_scales = 32; }, "even");
  ExpectFieldRejected(
      "num_scales", [](TrackerOptions& o) { o.num_scales = 0; }, "0");
  ExpectFieldRejected(
      "histogram_weight", [](TrackerOptions& o) { o.histogram_weight = 1.1f; }, "> 1");
  ExpectFieldRejected(
      "histogram_weight", [](TrackerOptions& o) { o.histogram_weight = -0.1f; }, "< 0");
  ExpectFieldRejected(
      "apce_update_ratio", [](TrackerOptions& o) { o.apce_update_ratio = 1.5f; }, "> 1");
  ExpectFieldRejected(
      "apce_update_ratio", [](TrackerOptions& o) { o.apce_update_ratio = -1.f; }, "< 0");
  ExpectFieldRejected(
      "scale_step", [](TrackerOptions& o) { o.scale_step = 1.f; }, "1");
  ExpectFieldRejected(
      "lambda", [](TrackerOptions& o) { o.lambda = 0.f; }, "0");
  ExpectFieldRejected(
      "histogram_bins", [](TrackerOptions& o) { o.histogram_bins = 1; }, "1");
  ExpectFieldRejected(
      "scale_learning_rate", [](TrackerOptions& o) { o.scale_learning_rate = 2.f; }, "> 1");
  ExpectFieldRejected(
      "max_window_px", [](TrackerOptions& o) { o.max_window_px = o.min_window_px - 1.f; },
      "< min_window_px");
}

TEST_F(ValidateTest, RejectsThresholdsOutOfOrder) {
  {
    TrackerOptions o;
    o.psr_lost = o.psr_update;  // T_m == T_t
    ExpectRejected(o, {"psr_lost", "psr_update"}, "psr_lost == psr_update");
  }
  {
    TrackerOptions o;
    o.psr_lost = o.psr_update + 1.f;  // T_m > T_t
    ExpectRejected(o, {"psr_lost", "psr_update"}, "psr_lost > psr_update");
  }
  {
    TrackerOptions o;
    o.psr_update = o.psr_redetector;  // T_t == T_d
    ExpectRejected(o, {"psr_update", "psr_redetector"}, "psr_update == psr_redetector");
  }
}

// NaN and infinity in the float fields that are range-checked one by one.
TEST_F(ValidateTest, RejectsNonFiniteValues) {
  struct Field {
    std::string name;
    float TrackerOptions::*member;
  };
  const std::vector<Field> fields = {
      {"padding", &TrackerOptions::padding},
      {"min_window_px", &TrackerOptions::min_window_px},
      {"output_sigma_factor", &TrackerOptions::output_sigma_factor},
      {"learning_rate", &TrackerOptions::learning_rate},
      {"lambda", &TrackerOptions::lambda},
      {"histogram_weight", &TrackerOptions::histogram_weight},
      {"histogram_learning_rate", &TrackerOptions::histogram_learning_rate},
      {"scale_step", &TrackerOptions::scale_step},
      {"scale_sigma_factor", &TrackerOptions::scale_sigma_factor},
      {"scale_learning_rate", &TrackerOptions::scale_learning_rate},
      {"scale_lambda", &TrackerOptions::scale_lambda},
      {"scale_model_max_area", &TrackerOptions::scale_model_max_area},
      {"scale_update_psr", &TrackerOptions::scale_update_psr},
      {"scale_apply_psr", &TrackerOptions::scale_apply_psr},
      {"min_scale", &TrackerOptions::min_scale},
      {"max_scale", &TrackerOptions::max_scale},
      {"apce_update_ratio", &TrackerOptions::apce_update_ratio},
  };
  for (const auto& f : fields) {
    for (float bad : {kNaN, kInf}) {
      TrackerOptions o;
      o.*(f.member) = bad;
      ExpectRejected(o, {f.name}, f.name + " = " + std::to_string(bad));
    }
  }
}

// The PSR thresholds are checked together; the message must still say which one is bad
// (tracker.h: "INVALID_ARGUMENT names the bad field").
TEST_F(ValidateTest, RejectsNonFiniteThresholdsNamingThem) {
  for (const std::string name : {"psr_lost", "psr_update", "psr_redetector"}) {
    TrackerOptions o;
    if (name == "psr_lost") o.psr_lost = kNaN;
    if (name == "psr_update") o.psr_update = kNaN;
    if (name == "psr_redetector") o.psr_redetector = kNaN;
    ExpectRejected(o, {name}, name + " = NaN");
  }
}

class TrackerApiTest : public ::testing::Test {
 protected:
  static constexpr int kW = 160;
  static constexpr int kH = 120;

  void SetUp() override {
    auto t = Tracker::Create(TrackerOptions{});
    ASSERT_TRUE(t.ok()) << t.status();
    tracker_ = *std::move(t);
  }

  static cv::Mat Frame(cv::Point tl, int channels = 1) {
    return Scene({kW, kH}, {24, 20}, tl, channels);
  }

  // Checks every field of a result for sanity.
  static void ExpectSane(const TrackResult& r, const TrackerOptions& o) {
    EXPECT_TRUE(std::isfinite(r.box.x) && std::isfinite(r.box.y) && std::isfinite(r.box.width) &&
                std::isfinite(r.box.height))
        << r.box;
    EXPECT_GT(r.box.width, 0.f);
    EXPECT_GT(r.box.height, 0.f);
    EXPECT_TRUE(std::isfinite(r.center.x) && std::isfinite(r.center.y)) << r.center;
    EXPECT_NEAR(r.center.x, r.box.x + 0.5f * r.box.width, 1e-3f);
    EXPECT_NEAR(r.center.y, r.box.y + 0.5f * r.box.height, 1e-3f);
    EXPECT_TRUE(std::isfinite(r.scale));
    EXPECT_GE(r.scale, o.min_scale);
    EXPECT_LE(r.scale, o.max_scale);
    EXPECT_TRUE(std::isfinite(r.psr));
    EXPECT_TRUE(std::isfinite(r.apce));
    EXPECT_GE(r.apce, 0.f);
    EXPECT_TRUE(std::isfinite(r.scale_psr));
    EXPECT_TRUE(std::isfinite(r.time_ms));
    EXPECT_GT(r.time_ms, 0.0);
  }

  std::unique_ptr<Tracker> tracker_;
};

TEST_F(TrackerApiTest, InitRejectsBadFrames) {
  const cv::Rect2f box(40, 30, 24, 20);
  const cv::Mat gray = Frame({40, 30});
  struct Case {
    std::string what;
    cv::Mat frame;
  };
  cv::Mat f32, f64, s16, u8c4, u16c3, u8c2;
  gray.convertTo(f32, CV_32F);
  gray.convertTo(f64, CV_64F);
  gray.convertTo(s16, CV_16S);
  cv::cvtColor(gray, u8c4, cv::COLOR_GRAY2BGRA);
  cv::Mat u8c3;
  cv::cvtColor(gray, u8c3, cv::COLOR_GRAY2BGR);
  u8c3.convertTo(u16c3, CV_16U);
  u8c2.create(gray.size(), CV_8UC2);
  u8c2.setTo(cv::Scalar(10, 20));
  const std::vector<Case> cases = {
      {"empty", cv::Mat()}, {"CV_32F", f32},     {"CV_64F", f64},   {"CV_16S", s16},
      {"CV_8UC4", u8c4},    {"CV_16UC3", u16c3}, {"CV_8UC2", u8c2},
  };
  for (const auto& c : cases) {
    const absl::Status s = tracker_->Init(c.frame, box);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << c.what << ": " << s;
    EXPECT_FALSE(s.message().empty()) << c.what;
  }
  // Nothing was initialized.
  EXPECT_EQ(tracker_->Update(gray).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(TrackerApiTest, InitRejectsBadBoxes) {
  const cv::Mat frame = Frame({40, 30});
  const std::vector<std::pair<std::string, cv::Rect2f>> cases = {
      {"NaN x", {kNaN, 30, 24, 20}},
      {"NaN y", {40, kNaN, 24, 20}},
      {"NaN width", {40, 30, kNaN, 20}},
      {"NaN height", {40, 30, 24, kNaN}},
      {"infinite width", {40, 30, kInf, 20}},
      {"-infinite x", {-kInf, 30, 24, 20}},
      {"zero width", {40, 30, 0, 20}},
      {"zero height", {40, 30, 24, 0}},
      {"negative width", {40, 30, -24, 20}},
      {"negative height", {40, 30, 24, -20}},
      {"side below 1 px", {40, 30, 0.5f, 20}},
      {"right of the frame", {kW + 10.f, 30, 24, 20}},
      {"below the frame", {40, kH + 1.f, 24, 20}},
      {"left of and above the frame", {-100, -100, 24, 20}},
      {"touching the left edge from outside", {-24, 30, 24, 20}},
      {"touching the bottom edge from outside", {40, kH, 24, 20}},
  };
  for (const auto& [what, box] : cases) {
    const absl::Status s = tracker_->Init(frame, box);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << what << ": " << s;
    EXPECT_FALSE(s.message().empty()) << what;
  }
  EXPECT_EQ(tracker_->Update(frame).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(TrackerApiTest, UpdateBeforeInitIsFailedPrecondition) {
  const auto r = tracker_->Update(Frame({40, 30}));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition) << r.status();
  EXPECT_FALSE(r.status().message().empty());
  // A bad frame before Init: either code is acceptable, but it must fail.
  EXPECT_FALSE(tracker_->Update(cv::Mat()).ok());
}

TEST_F(TrackerApiTest, UpdateRejectsBadFrameAndKeepsTracking) {
  ASSERT_TRUE(tracker_->Init(Frame({40, 30}), {40, 30, 24, 20}).ok());
  cv::Mat f32;
  Frame({41, 30}).convertTo(f32, CV_32F);
  cv::Mat u8c4;
  cv::cvtColor(Frame({41, 30}), u8c4, cv::COLOR_GRAY2BGRA);
  for (const cv::Mat& bad : {cv::Mat(), f32, u8c4}) {
    const auto r = tracker_->Update(bad);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
    EXPECT_FALSE(r.status().message().empty());
  }
  // The tracker still works and still has the target.
  for (int i = 1; i <= 8; ++i) {
    const auto r = tracker_->Update(Frame({40 + 2 * i, 30 + i}));
    ASSERT_TRUE(r.ok()) << r.status();
    ExpectSane(*r, tracker_->options());
    EXPECT_NE(r->status, TrackStatus::kLost) << "frame " << i << " psr " << r->psr;
    EXPECT_NEAR(r->center.x, 40 + 2 * i + 12, 2.0) << "frame " << i;
    EXPECT_NEAR(r->center.y, 30 + i + 10, 2.0) << "frame " << i;
  }
}

// The frame type may differ from the one Init saw (a camera switching between 8-bit gray and
// colour, or a 16-bit thermal stream): each is an accepted type, so Update must either track or
// return an error status, never throw or crash.
TEST_F(TrackerApiTest, UpdateWithAnotherAcceptedFrameTypeDoesNotThrow) {
  for (int init_channels : {1, 3}) {
    SCOPED_TRACE(init_channels == 1 ? "init on CV_8UC1" : "init on CV_8UC3");
    ASSERT_TRUE(tracker_->Init(Frame({40, 30}, init_channels), {40, 30, 24, 20}).ok());
    cv::Mat gray = Frame({41, 30}, 1);
    cv::Mat bgr = Frame({41, 30}, 3);
    cv::Mat thermal;
    gray.convertTo(thermal, CV_16U, 40.0, 2000.0);
    for (const cv::Mat& other : {init_channels == 1 ? bgr : gray, thermal}) {
      absl::StatusOr<TrackResult> r = absl::UnknownError("not run");
      EXPECT_NO_THROW(r = tracker_->Update(other)) << "frame type " << other.type();
      if (r.ok()) ExpectSane(*r, tracker_->options());
    }
  }
}

TEST_F(TrackerApiTest, AllFrameTypesGiveSaneResults) {
  for (int type : {CV_8UC1, CV_8UC3, CV_16UC1}) {
    SCOPED_TRACE(type);
    auto frame = [&](int i) {
      cv::Mat f = Frame({40 + 2 * i, 30 + i}, type == CV_8UC3 ? 3 : 1);
      if (type == CV_16UC1) f.convertTo(f, CV_16U, 40.0, 2000.0);
      return f;
    };
    ASSERT_TRUE(tracker_->Init(frame(0), {40, 30, 24, 20}).ok());
    for (int i = 1; i <= 10; ++i) {
      const auto r = tracker_->Update(frame(i));
      ASSERT_TRUE(r.ok()) << r.status();
      ExpectSane(*r, tracker_->options());
      EXPECT_NE(r->status, TrackStatus::kLost) << "frame " << i << " psr " << r->psr;
    }
  }
}

TEST_F(TrackerApiTest, FirstUpdateOnTheInitFrameIsConfident) {
  const cv::Mat frame = Frame({40, 30});
  const cv::Rect2f box(40, 30, 24, 20);
  ASSERT_TRUE(tracker_->Init(frame, box).ok());
  const auto r = tracker_->Update(frame);
  ASSERT_TRUE(r.ok()) << r.status();
  ExpectSane(*r, tracker_->options());
  EXPECT_EQ(r->status, TrackStatus::kTracking) << "psr " << r->psr;
  EXPECT_TRUE(r->model_updated);
  EXPECT_GT(r->psr, tracker_->options().psr_update);
  EXPECT_NEAR(r->box.x, box.x, 0.5f);
  EXPECT_NEAR(r->box.y, box.y, 0.5f);
  EXPECT_NEAR(r->box.width, box.width, 0.5f);
  EXPECT_NEAR(r->box.height, box.height, 0.5f);
  EXPECT_NEAR(r->scale, 1.f, 0.02f);
}

// gated_learning_factor: a frame that passes PSR > T_t but fails the APCE gate learns (slowly)
// only when the factor is > 0. A gate ratio of 1 makes about every other frame of a moving
// target fail it.
TEST_F(TrackerApiTest, GatedFramesLearnOnlyWithAGatedLearningFactor) {
  for (const float factor : {0.f, 0.2f}) {
    TrackerOptions o;
    o.apce_update_ratio = 1.f;
    o.gated_learning_factor = factor;
    o.long_term = false;
    auto t = Tracker::Create(o);
    ASSERT_TRUE(t.ok()) << t.status();
    ASSERT_TRUE((*t)->Init(Frame({40, 30}), cv::Rect2f(40, 30, 24, 20)).ok());
    int gated = 0, gated_learned = 0;
    for (int i = 1; i <= 30; ++i) {
      const auto r = (*t)->Update(Frame({40 + i, 30 + (i % 3)}));
      ASSERT_TRUE(r.ok()) << r.status();
      if (r->status != TrackStatus::kUncertain || r->psr <= o.psr_update) continue;
      ++gated;
      gated_learned += r->model_updated;
    }
    ASSERT_GT(gated, 0) << "no frame failed only the APCE gate";
    EXPECT_EQ(gated_learned, factor > 0.f ? gated : 0) << "factor " << factor;
  }
  TrackerOptions bad;
  bad.gated_learning_factor = -0.1f;
  EXPECT_EQ(Tracker::Create(bad).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(TrackerApiTest, ReinitMovesToTheNewBox) {
  ASSERT_TRUE(tracker_->Init(Frame({40, 30}), {40, 30, 24, 20}).ok());
  for (int i = 1; i <= 5; ++i) ASSERT_TRUE(tracker_->Update(Frame({40 + i, 30})).ok());
  // A new target elsewhere, of another size: the old state must be gone.
  const cv::Mat other = Scene({kW, kH}, {30, 36}, {100, 60});
  const cv::Rect2f new_box(100, 60, 30, 36);
  ASSERT_TRUE(tracker_->Reinit(other, new_box).ok());
  const auto r = tracker_->Update(other);
  ASSERT_TRUE(r.ok()) << r.status();
  ExpectSane(*r, tracker_->options());
  EXPECT_NE(r->status, TrackStatus::kLost);
  EXPECT_NEAR(r->center.x, 115.f, 1.f);
  EXPECT_NEAR(r->center.y, 78.f, 1.f);
  EXPECT_NEAR(r->box.width, 30.f, 1.f);
  EXPECT_NEAR(r->box.height, 36.f, 1.f);
  EXPECT_NEAR(r->scale, 1.f, 0.03f);
  // And it keeps tracking the new target.
  for (int i = 1; i <= 5; ++i) {
    const auto ri = tracker_->Update(Scene({kW, kH}, {30, 36}, {100 - 2 * i, 60 + i}));
    ASSERT_TRUE(ri.ok()) << ri.status();
    EXPECT_NEAR(ri->center.x, 115.f - 2 * i, 2.f) << "frame " << i;
    EXPECT_NEAR(ri->center.y, 78.f + i, 2.f) << "frame " << i;
  }
  // Reinit validates like Init.
  EXPECT_EQ(tracker_->Reinit(other, {kNaN, 0, 10, 10}).code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(TrackerApiTest, OptionsAreKept) {
  TrackerOptions o;
  o.learning_rate = 0.05f;
  o.num_scales = 17;
  auto t = Tracker::Create(o);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ((*t)->options().learning_rate, 0.05f);
  EXPECT_EQ((*t)->options().num_scales, 17);
}

TEST_F(TrackerApiTest, ScaleFilterDisabled) {
  TrackerOptions o;
  o.num_scales = 1;
  auto t = Tracker::Create(o);
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_TRUE((*t)->Init(Frame({40, 30}), {40, 30, 24, 20}).ok());
  for (int i = 1; i <= 5; ++i) {
    const auto r = (*t)->Update(Frame({40 + i, 30}));
    ASSERT_TRUE(r.ok()) << r.status();
    ExpectSane(*r, o);
    EXPECT_EQ(r->scale, 1.f);
    EXPECT_EQ(r->scale_psr, 0.f);
  }
}

TEST_F(TrackerApiTest, SharedBackendKeepsTrackersApart) {
  auto backend = kernels::CreateBackend({});
  ASSERT_TRUE(backend.ok()) << backend.status();
  std::shared_ptr<kernels::Backend> shared = *std::move(backend);
  auto a = Tracker::Create(TrackerOptions{}, shared);
  auto b = Tracker::Create(TrackerOptions{}, shared);
  ASSERT_TRUE(a.ok() && b.ok());
  // Two targets in the same frames, moving in opposite directions.
  auto frame = [](int i) {
    cv::Mat f = Scene({kW, kH}, {24, 20}, {30 + i, 20});
    const cv::Mat t2 = Texture({20, 24}, 1, 33, 1.5);
    t2.copyTo(f(cv::Rect(110 - i, 80, 20, 24)));
    return f;
  };
  ASSERT_TRUE((*a)->Init(frame(0), {30, 20, 24, 20}).ok());
  ASSERT_TRUE((*b)->Init(frame(0), {110, 80, 20, 24}).ok());
  for (int i = 1; i <= 8; ++i) {
    const cv::Mat f = frame(i);
    const auto ra = (*a)->Update(f);
    const auto rb = (*b)->Update(f);
    ASSERT_TRUE(ra.ok() && rb.ok());
    EXPECT_NEAR(ra->center.x, 42 + i, 2.f);
    EXPECT_NEAR(rb->center.x, 120 - i, 2.f);
  }
  // Destroying one leaves the other working.
  a->reset();
  const auto rb = (*b)->Update(frame(9));
  ASSERT_TRUE(rb.ok()) << rb.status();
  EXPECT_NEAR(rb->center.x, 111.f, 2.f);
}

}  // namespace
}  // namespace wingman
