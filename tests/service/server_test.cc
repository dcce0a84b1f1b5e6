// The gRPC API against an in-process wingmand server on a loopback port, through
// wingman::Client: sessions, streaming results, queries, the watch stream, follow waypoints, two
// sessions at once, a client cancelled mid-stream, every bad input answered with its status
// while another session keeps tracking, health and reflection.
#include "service/daemon/server.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/dynamic_message.h>
#include <grpcpp/create_channel.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/impl/codegen/client_unary_call.h>
#include <grpcpp/impl/codegen/sync_stream.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/byte_buffer.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "client/client.h"
#include "service/daemon/log.h"
#include "service/daemon/scheduling.h"
#include "service/sequence/metrics.h"
#include "tests/service/in_process_server.h"
#include "tests/service/test_frames.h"

namespace wingman {
namespace {

namespace v1 = wingman::v1;
using sequence::SyntheticLook;
using testing::Frames;
using testing::SessionRequest;

void ExpectStatus(const absl::Status& s, absl::StatusCode code, const std::string& words) {
  EXPECT_EQ(s.code(), code) << s;
  EXPECT_TRUE(absl::StrContains(s.message(), words)) << "'" << s.message() << "' lacks '" << words
                                                     << "'";
}

class ServerTest : public testing::InProcessServerTest {
 protected:
  daemon::ServerOptions Options() const override {
    daemon::ServerOptions o;
    o.service.max_sessions = 4;
    o.service.max_frame_pixels = 2048 * 2048;
    o.max_message_bytes = 8 << 20;
    return o;
  }

  // Streams frames [0, n) of `look` into `id` in lockstep, initializing on frame 0 from the
  // ground truth; returns the responses.
  std::vector<v1::TrackResponse> StreamLockstep(Client& client, const std::string& id,
                                                SyntheticLook look, int n) {
    const auto& f = Frames(look);
    std::vector<v1::TrackResponse> out;
    auto stream = client.StartTrack(id);
    EXPECT_TRUE(stream.ok());
    if (!stream.ok()) return out;
    for (int i = 0; i < n && i < static_cast<int>(f.images.size()); ++i) {
      auto frame = MakeRawFrame(f.images[i], 1'000'000'000LL + i * 40'000'000LL);
      EXPECT_TRUE(frame.ok());
      std::optional<cv::Rect2f> init;
      if (i == 0) init = *f.truth[0];
      EXPECT_TRUE((*stream)->Send(*frame, i, init).ok());
      auto r = (*stream)->Receive();
      EXPECT_TRUE(r.ok()) << r.status();
      if (!r.ok()) break;
      out.push_back(*r);
    }
    EXPECT_TRUE((*stream)->Finish().ok());
    return out;
  }
};

TEST_F(ServerTest, OpenListDescribeClose) {
  auto info = client_->OpenSession(SessionRequest("cam-a"));
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->session_id(), "cam-a");
  EXPECT_EQ(info->backend(), "cpu");
  EXPECT_EQ(info->image_width(), 320u);
  auto auto_named = client_->OpenSession(SessionRequest(""));
  ASSERT_TRUE(auto_named.ok());
  EXPECT_FALSE(auto_named->session_id().empty());
  auto list = client_->ListSessions();
  ASSERT_TRUE(list.ok());
  EXPECT_EQ(list->size(), 2u);
  auto d = client_->DescribeSession("cam-a");
  ASSERT_TRUE(d.ok());
  EXPECT_DOUBLE_EQ(d->intrinsics().fx(), 300.0);
  EXPECT_DOUBLE_EQ(d->target_size_m(), 0.5);
  EXPECT_EQ(client_->OpenSession(SessionRequest("cam-a")).status().code(),
            absl::StatusCode::kAlreadyExists);
  ASSERT_TRUE(client_->CloseSession("cam-a").ok());
  EXPECT_EQ(client_->DescribeSession("cam-a").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(client_->CloseSession("cam-a").code(), absl::StatusCode::kNotFound);
}

// Writes an OpenCV calibration file for SessionRequest's 320x240 camera; `target` is written as
// target_size_m (one number, or [W, H]).
std::string WriteCalibration(const std::string& name, const std::vector<double>& target) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("wingman_server_test_" + name + ".yaml")).string();
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  fs << "camera_matrix" << (cv::Mat_<double>(3, 3) << 300, 0, 159.5, 0, 300, 119.5, 0, 0, 1);
  fs << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F);
  fs << "image_width" << 320 << "image_height" << 240;
  if (target.size() == 1) {
    fs << "target_size_m" << target[0];
  } else {
    fs << "target_size_m" << target;
  }
  return path;
}

TEST_F(ServerTest, SizeReferenceDefaultsToAreaWhenTheCalibrationGivesWidthAndHeight) {
  const std::string both = WriteCalibration("both", {0.6, 0.25});
  const std::string one = WriteCalibration("one", {0.45});
  auto from_file = [&](const std::string& id, const std::string& file) {
    v1::OpenSessionRequest req = SessionRequest(id);
    req.set_calibration_file(file);
    req.set_target_size_m(0.0);
    return req;
  };
  // Opens the session and closes it again (the fixture allows 4 at once), returning its info.
  auto opened = [&](const v1::OpenSessionRequest& req) {
    auto info = client_->OpenSession(req);
    if (info.ok()) {
      EXPECT_TRUE(client_->CloseSession(info->session_id()).ok());
    }
    return info;
  };
  // [W, H] in the file and nothing asked: the area scale, L = sqrt(W H).
  auto area = opened(from_file("area", both));
  ASSERT_TRUE(area.ok()) << area.status();
  EXPECT_EQ(area->size_reference(), v1::SIZE_REFERENCE_AREA);
  EXPECT_NEAR(area->target_size_m(), std::sqrt(0.6 * 0.25), 1e-9);
  // Asked for the larger side: L = max(W, H).
  v1::OpenSessionRequest larger = from_file("larger", both);
  larger.mutable_geometry()->set_size_reference(v1::SIZE_REFERENCE_LARGER_SIDE);
  auto l = opened(larger);
  ASSERT_TRUE(l.ok()) << l.status();
  EXPECT_EQ(l->size_reference(), v1::SIZE_REFERENCE_LARGER_SIDE);
  EXPECT_NEAR(l->target_size_m(), 0.6, 1e-9);
  // An inline size overrides the file's and is one number: the larger side.
  v1::OpenSessionRequest inline_size = from_file("inline", both);
  inline_size.set_target_size_m(0.5);
  auto i = opened(inline_size);
  ASSERT_TRUE(i.ok()) << i.status();
  EXPECT_EQ(i->size_reference(), v1::SIZE_REFERENCE_LARGER_SIDE);
  EXPECT_NEAR(i->target_size_m(), 0.5, 1e-9);
  // A file with one size: the larger side.
  auto single = opened(from_file("single", one));
  ASSERT_TRUE(single.ok()) << single.status();
  EXPECT_EQ(single->size_reference(), v1::SIZE_REFERENCE_LARGER_SIDE);
  EXPECT_NEAR(single->target_size_m(), 0.45, 1e-9);
  // An unknown value is named.
  v1::OpenSessionRequest bad = from_file("bad", both);
  bad.mutable_geometry()->set_size_reference(static_cast<v1::SizeReference>(9));
  ExpectStatus(opened(bad).status(), absl::StatusCode::kInvalidArgument, "geometry.size_reference");
  std::filesystem::remove(both);
  std::filesystem::remove(one);
}

TEST_F(ServerTest, StreamsOneResultPerFrameAndAnswersQueries) {
  ASSERT_TRUE(client_->OpenSession(SessionRequest("s")).ok());
  const auto& f = Frames(SyntheticLook::kDay);
  ASSERT_EQ(f.images.size(), 40u);
  auto r = StreamLockstep(*client_, "s", SyntheticLook::kDay, 30);
  ASSERT_EQ(r.size(), 30u);
  EXPECT_EQ(r[0].status(), v1::TRACK_STATUS_INITIALIZED);
  int tracking = 0;
  for (size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i].frame_index(), i);
    EXPECT_EQ(r[i].sequence(), i);
    EXPECT_EQ(r[i].timestamp_ns(), 1'000'000'000LL + static_cast<int64_t>(i) * 40'000'000LL);
    if (r[i].status() == v1::TRACK_STATUS_TRACKING) ++tracking;
    EXPECT_GE(r[i].latency_ms(), 0.0);
  }
  EXPECT_GE(tracking, 25);
  const auto& last = r.back();
  const cv::Rect2f box(last.box().x(), last.box().y(), last.box().w(), last.box().h());
  EXPECT_GT(eval::IoU(box, *f.truth[29]), 0.5);
  ASSERT_TRUE(last.range_bearing().valid());
  EXPECT_GT(last.range_bearing().range_m(), 0.5);
  EXPECT_LT(last.range_bearing().range_m(), 20.0);
  EXPECT_EQ(last.range_bearing().covariance_camera_size(), 9);

  auto latest = client_->GetRangeBearing("s");
  ASSERT_TRUE(latest.ok()) << latest.status();
  EXPECT_EQ(latest->frame_index(), 29u);
  EXPECT_TRUE(latest->valid());
  EXPECT_NEAR(latest->range_m(), last.range_bearing().range_m(), 1e-9);
  EXPECT_GE(latest->age_s(), 0.0);
  // A caller that refuses stale answers: fresh enough now, refused once it has aged.
  EXPECT_TRUE(client_->GetRangeBearing("s", 0, 30.0).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  ExpectStatus(client_->GetRangeBearing("s", 0, 0.05).status(),
               absl::StatusCode::kFailedPrecondition, "old");
  EXPECT_EQ(client_->GetRangeBearing("s", 0, -1.0).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto near = client_->GetRangeBearing("s", 1'000'000'000LL + 10 * 40'000'000LL + 5'000'000LL);
  ASSERT_TRUE(near.ok());
  EXPECT_EQ(near->frame_index(), 10u);

  auto m = client_->GetSessionMetrics("s");
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->frames_received(), 30u);
  EXPECT_EQ(m->frames_processed(), 30u);
  EXPECT_EQ(m->initialized(), 1u);
  EXPECT_EQ(m->tracking() + m->uncertain() + m->lost(), 29u);
  EXPECT_GT(m->latency_p50_ms(), 0.0);
}

TEST_F(ServerTest, InitTargetAppliesToTheNextFrameAndCancelStops) {
  ASSERT_TRUE(client_->OpenSession(SessionRequest("s")).ok());
  const auto& f = Frames(SyntheticLook::kDay);
  auto stream = client_->StartTrack("s");
  ASSERT_TRUE(stream.ok());
  ASSERT_TRUE((*stream)->Send(*MakeRawFrame(f.images[0], 1)).ok());
  EXPECT_EQ((*stream)->Receive()->status(), v1::TRACK_STATUS_NO_TARGET);
  ASSERT_TRUE(client_->InitTarget("s", *f.truth[1]).ok());
  ASSERT_TRUE((*stream)->Send(*MakeRawFrame(f.images[1], 2)).ok());
  EXPECT_EQ((*stream)->Receive()->status(), v1::TRACK_STATUS_INITIALIZED);
  ASSERT_TRUE((*stream)->Send(*MakeRawFrame(f.images[2], 3)).ok());
  EXPECT_EQ((*stream)->Receive()->status(), v1::TRACK_STATUS_TRACKING);
  ASSERT_TRUE(client_->CancelTarget("s").ok());
  ASSERT_TRUE((*stream)->Send(*MakeRawFrame(f.images[3], 4)).ok());
  auto r = (*stream)->Receive();
  EXPECT_EQ(r->status(), v1::TRACK_STATUS_NO_TARGET);
  EXPECT_FALSE(r->range_bearing().valid());
  EXPECT_TRUE((*stream)->Finish().ok());
  // The latest answer says there is no target; it is not a stale estimate.
  EXPECT_EQ(client_->GetRangeBearing("s").status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(ServerTest, WatchStreamPushesOneEstimatePerFrame) {
  ASSERT_TRUE(client_->OpenSession(SessionRequest("w")).ok());
  std::vector<v1::RangeBearing> seen;
  std::atomic<bool> subscribed{false};
  std::thread watcher([&] {
    subscribed = true;
    absl::Status s = client_->WatchRangeBearing(
        "w",
        [&](const v1::RangeBearing& rb) {
          seen.push_back(rb);
          return seen.size() < 10;
        },
        std::chrono::seconds(20));
    EXPECT_TRUE(s.ok()) << s;
  });
  while (!subscribed) std::this_thread::yield();
  // The watch call must be registered before frames flow: wait until the server has it.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  StreamLockstep(*client_, "w", SyntheticLook::kDay, 12);
  watcher.join();
  ASSERT_EQ(seen.size(), 10u);
  for (size_t i = 1; i < seen.size(); ++i) {
    EXPECT_GT(seen[i].frame_index(), seen[i - 1].frame_index());
  }
  EXPECT_TRUE(seen.back().valid());
}

TEST_F(ServerTest, TwoSessionsTrackAtOnce) {
  auto day = SessionRequest("day");
  auto thermal = SessionRequest("thermal");
  thermal.set_camera_type(v1::CAMERA_TYPE_THERMAL);
  ASSERT_TRUE(client_->OpenSession(day).ok());
  ASSERT_TRUE(client_->OpenSession(thermal).ok());
  std::vector<v1::TrackResponse> a, b;
  std::thread ta([&] { a = StreamLockstep(*client_, "day", SyntheticLook::kDay, 25); });
  std::thread tb([&] { b = StreamLockstep(*client_, "thermal", SyntheticLook::kThermal, 25); });
  ta.join();
  tb.join();
  ASSERT_EQ(a.size(), 25u);
  ASSERT_EQ(b.size(), 25u);
  EXPECT_NE(a.back().status(), v1::TRACK_STATUS_LOST);
  EXPECT_NE(b.back().status(), v1::TRACK_STATUS_LOST);
  EXPECT_EQ(a.back().session_id(), "day");
  EXPECT_EQ(b.back().session_id(), "thermal");
}

// wingmand --share_backend: the sessions' trackers run on members of one backend, their steps
// merged (kernels/batching.h). Two sessions streaming at once answer exactly as each alone.
class SharedBackendServerTest : public ServerTest {
 protected:
  daemon::ServerOptions Options() const override {
    daemon::ServerOptions o = ServerTest::Options();
    o.service.share_backend = true;
    o.service.batch_wait = std::chrono::milliseconds(5);
    return o;
  }
};

TEST_F(SharedBackendServerTest, SessionsTrackTogetherAsTheyDoAlone) {
  auto day = SessionRequest("day");
  auto thermal = SessionRequest("thermal");
  thermal.set_camera_type(v1::CAMERA_TYPE_THERMAL);
  ASSERT_TRUE(client_->OpenSession(day).ok());
  ASSERT_TRUE(client_->OpenSession(thermal).ok());
  // Each alone first (the other session idle), then both at once.
  const std::vector<v1::TrackResponse> day_alone =
      StreamLockstep(*client_, "day", SyntheticLook::kDay, 20);
  const std::vector<v1::TrackResponse> thermal_alone =
      StreamLockstep(*client_, "thermal", SyntheticLook::kThermal, 20);
  for (const char* id : {"day", "thermal"}) ASSERT_TRUE(client_->CloseSession(id).ok());
  ASSERT_TRUE(client_->OpenSession(day).ok());
  ASSERT_TRUE(client_->OpenSession(thermal).ok());
  std::vector<v1::TrackResponse> a, b;
  std::thread ta([&] { a = StreamLockstep(*client_, "day", SyntheticLook::kDay, 20); });
  std::thread tb([&] { b = StreamLockstep(*client_, "thermal", SyntheticLook::kThermal, 20); });
  ta.join();
  tb.join();
  ASSERT_EQ(a.size(), day_alone.size());
  ASSERT_EQ(b.size(), thermal_alone.size());
  for (auto [together, alone] : {std::pair{&a, &day_alone}, std::pair{&b, &thermal_alone}}) {
    for (size_t i = 0; i < alone->size(); ++i) {
      const v1::TrackResponse& x = (*together)[i];
      const v1::TrackResponse& y = (*alone)[i];
      EXPECT_EQ(x.status(), y.status()) << x.session_id() << " frame " << i;
      EXPECT_EQ(x.box().x(), y.box().x()) << x.session_id() << " frame " << i;
      EXPECT_EQ(x.box().y(), y.box().y()) << x.session_id() << " frame " << i;
      EXPECT_EQ(x.box().w(), y.box().w()) << x.session_id() << " frame " << i;
    }
  }
  EXPECT_NE(a.back().status(), v1::TRACK_STATUS_LOST);
  EXPECT_NE(b.back().status(), v1::TRACK_STATUS_LOST);
  auto info = client_->DescribeSession("day");
  ASSERT_TRUE(info.ok());
  EXPECT_FALSE(info->backend().empty());
}

TEST_F(ServerTest, ClientCancelledMidStreamFreesTheStream) {
  ASSERT_TRUE(client_->OpenSession(SessionRequest("c")).ok());
  const auto& f = Frames(SyntheticLook::kDay);
  {
    auto stream = client_->StartTrack("c");
    ASSERT_TRUE(stream.ok());
    ASSERT_TRUE((*stream)->Send(*MakeRawFrame(f.images[0], 1), 0, *f.truth[0]).ok());
    ASSERT_TRUE((*stream)->Receive().ok());
    for (int i = 1; i < 5; ++i) ASSERT_TRUE((*stream)->Send(*MakeRawFrame(f.images[i], i)).ok());
    (*stream)->Cancel();
  }  // the stream is gone without Finish
  bool freed = false;
  for (int i = 0; i < 100 && !freed; ++i) {
    auto d = client_->DescribeSession("c");
    ASSERT_TRUE(d.ok());
    freed = !d->streaming();
    if (!freed) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(freed);
  // The session takes a new stream and keeps its target.
  auto stream = client_->StartTrack("c");
  ASSERT_TRUE(stream.ok());
  ASSERT_TRUE((*stream)->Send(*MakeRawFrame(f.images[5], 6)).ok());
  auto r = (*stream)->Receive();
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_NE(r->status(), v1::TRACK_STATUS_NO_TARGET);
  EXPECT_TRUE((*stream)->Finish().ok());
}

// Sends one frame on a new stream and returns the stream's final status.
absl::Status SendOne(Client& client, const std::string& id, v1::Frame frame,
                     std::optional<cv::Rect2f> init = std::nullopt) {
  auto stream = client.StartTrack(id);
  if (!stream.ok()) return stream.status();
  (*stream)->Send(std::move(frame), 0, init).IgnoreError();
  return (*stream)->Finish();
}


TEST_F(ServerTest, BadInputsAreRejectedWhileAnotherSessionKeepsTracking) {
  ASSERT_TRUE(client_->OpenSession(SessionRequest("good")).ok());
  ASSERT_TRUE(client_->OpenSession(SessionRequest("bad")).ok());
  std::vector<v1::TrackResponse> good;
  std::thread tracker([&] { good = StreamLockstep(*client_, "good", SyntheticLook::kDay, 40); });

  const cv::Mat& img = Frames(SyntheticLook::kDay).images[0];
  // Unknown session.
  ExpectStatus(client_->GetRangeBearing("nope").status(), absl::StatusCode::kNotFound, "nope");
  ExpectStatus(SendOne(*client_, "nope", *MakeRawFrame(img, 1)), absl::StatusCode::kNotFound,
               "unknown session");
  // Wrong order of calls.
  ExpectStatus(client_->GetRangeBearing("bad").status(), absl::StatusCode::kFailedPrecondition,
               "no frame");
  ExpectStatus(client_->CancelTarget("bad"), absl::StatusCode::kFailedPrecondition, "no target");
  // Bad intrinsics and target sizes.
  auto req = SessionRequest("x");
  req.mutable_intrinsics()->set_fx(std::nan(""));
  ExpectStatus(client_->OpenSession(req).status(), absl::StatusCode::kInvalidArgument, "fx");
  req = SessionRequest("x");
  req.mutable_intrinsics()->set_fy(-300.0);
  ExpectStatus(client_->OpenSession(req).status(), absl::StatusCode::kInvalidArgument, "fy");
  req = SessionRequest("x");
  req.set_target_size_m(-0.5);
  ExpectStatus(client_->OpenSession(req).status(), absl::StatusCode::kInvalidArgument,
               "target_size_m");
  req.set_target_size_m(std::nan(""));
  ExpectStatus(client_->OpenSession(req).status(), absl::StatusCode::kInvalidArgument,
               "target_size_m");
  req = SessionRequest("x");
  req.set_target_size_m(0.0);
  ExpectStatus(client_->OpenSession(req).status(), absl::StatusCode::kInvalidArgument,
               "target_size_m");
  req = SessionRequest("x");
  req.mutable_intrinsics()->add_distortion(0.1);
  ExpectStatus(client_->OpenSession(req).status(), absl::StatusCode::kInvalidArgument,
               "distortion");
  req = SessionRequest("x");
  req.set_calibration_file("/nonexistent/calibration.yaml");
  ExpectStatus(client_->OpenSession(req).status(), absl::StatusCode::kInvalidArgument, "not found");
  // Out-of-range options name their field: the short-term ones, the long-term ones, the
  // moving-object cue's, re-acquisition by motion's and the geometry's are all in the API.
  const std::vector<std::pair<std::function<void(v1::OpenSessionRequest*)>, std::string>> options =
      {
          {[](auto* r) { r->mutable_tracker()->set_learning_rate(2.f); }, "learning_rate"},
          {[](auto* r) { r->mutable_tracker()->set_block_grid(0); }, "block_grid"},
          {[](auto* r) { r->mutable_tracker()->set_gated_learning_factor(1.5f); },
           "gated_learning_factor"},
          {[](auto* r) { r->mutable_tracker()->set_motion_scale(0.f); }, "motion_scale"},
          {[](auto* r) { r->mutable_tracker()->set_motion_acquire_frames(1); },
           "motion_acquire_frames"},
          {[](auto* r) { r->mutable_tracker()->set_motion_acquire_aspect_band(0.5f); },
           "motion_acquire_aspect_band"},
          {[](auto* r) { r->mutable_tracker()->set_oov_interior_confirm_factor(0.5f); },
           "oov_interior_confirm_factor"},
          {[](auto* r) { r->mutable_tracker()->set_motion_acquire_size_sigma(-1.f); },
           "motion_acquire_size_sigma"},
          {[](auto* r) { r->mutable_geometry()->set_size_sigma_frac(-0.1); }, "size_sigma_frac"},
      };
  for (const auto& [set, field] : options) {
    req = SessionRequest("x");
    set(&req);
    ExpectStatus(client_->OpenSession(req).status(), absl::StatusCode::kInvalidArgument, field);
  }
  req = SessionRequest("x");
  req.set_image_width(5000);
  req.set_image_height(5000);
  ExpectStatus(client_->OpenSession(req).status(), absl::StatusCode::kResourceExhausted,
               "max-frame-pixels");
  // Malformed frames.
  v1::Frame f = *MakeRawFrame(img, 1);
  f.mutable_data()->resize(f.data().size() / 2);
  ExpectStatus(SendOne(*client_, "bad", f), absl::StatusCode::kInvalidArgument, "truncated");
  f = *MakeRawFrame(img, 1);
  f.set_width(300);
  ExpectStatus(SendOne(*client_, "bad", f), absl::StatusCode::kInvalidArgument, "differs");
  f = *MakeRawFrame(img, 1);
  f.set_stride_bytes(100);
  ExpectStatus(SendOne(*client_, "bad", f), absl::StatusCode::kInvalidArgument, "stride");
  f = *MakeRawFrame(img, 1);
  f.set_format(v1::PIXEL_FORMAT_UNSPECIFIED);
  ExpectStatus(SendOne(*client_, "bad", f), absl::StatusCode::kInvalidArgument, "pixel format");
  f = *MakeEncodedFrame(img, ".jpg", 1);
  f.mutable_data()->resize(f.data().size() / 2);
  ExpectStatus(SendOne(*client_, "bad", f), absl::StatusCode::kInvalidArgument, "truncated");
  f.set_data(std::string(5000, 'x'));
  ExpectStatus(SendOne(*client_, "bad", f), absl::StatusCode::kInvalidArgument, "not a JPEG");
  f = *MakeEncodedFrame(img, ".png", 1);
  f.mutable_data()->resize(f.data().size() - 30);
  ExpectStatus(SendOne(*client_, "bad", f), absl::StatusCode::kInvalidArgument, "truncated");
  cv::Mat small;
  cv::resize(img, small, {160, 120});
  ExpectStatus(SendOne(*client_, "bad", *MakeEncodedFrame(small, ".png", 1)),
               absl::StatusCode::kInvalidArgument, "160x120");
  // Boxes outside the image or of zero size.
  ExpectStatus(client_->InitTarget("bad", {330.f, 200.f, 50.f, 50.f}),
               absl::StatusCode::kInvalidArgument, "outside");
  ExpectStatus(client_->InitTarget("bad", {10.f, 10.f, 0.f, 20.f}),
               absl::StatusCode::kInvalidArgument, "zero size");
  ExpectStatus(SendOne(*client_, "bad", *MakeRawFrame(img, 1), cv::Rect2f(-25.f, 0.f, 20.f, 20.f)),
               absl::StatusCode::kInvalidArgument, "init_box");
  // An oversized message (the test server allows 8 MB).
  f = *MakeRawFrame(img, 1);
  f.mutable_data()->resize(9 << 20);
  EXPECT_EQ(SendOne(*client_, "bad", f).code(), absl::StatusCode::kResourceExhausted);
  // A second stream on a session that has one.
  {
    auto first = client_->StartTrack("bad");
    ASSERT_TRUE(first.ok());
    ASSERT_TRUE((*first)->Send(*MakeRawFrame(img, 1)).ok());
    ASSERT_TRUE((*first)->Receive().ok());
    ExpectStatus(SendOne(*client_, "bad", *MakeRawFrame(img, 2)),
                 absl::StatusCode::kFailedPrecondition, "already has a Track stream");
    EXPECT_TRUE((*first)->Finish().ok());
  }
  // A later frame of another pixel type than the session's first.
  cv::Mat gray;
  cv::cvtColor(img, gray, cv::COLOR_BGR2GRAY);
  ExpectStatus(SendOne(*client_, "bad", *MakeRawFrame(gray, 3)), absl::StatusCode::kInvalidArgument,
               "differs from the session");
  // Too many sessions (the test server allows 4: good, bad, and two more).
  ASSERT_TRUE(client_->OpenSession(SessionRequest("x3")).ok());
  ASSERT_TRUE(client_->OpenSession(SessionRequest("x4")).ok());
  ExpectStatus(client_->OpenSession(SessionRequest("x5")).status(),
               absl::StatusCode::kResourceExhausted, "too many sessions");

  tracker.join();
  ASSERT_EQ(good.size(), 40u);
  int tracking = 0;
  for (const auto& r : good) tracking += r.status() == v1::TRACK_STATUS_TRACKING;
  EXPECT_GE(tracking, 30);
  // The session that got the bad inputs still works.
  auto r = StreamLockstep(*client_, "bad", SyntheticLook::kDay, 3);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0].status(), v1::TRACK_STATUS_INITIALIZED);
}

TEST_F(ServerTest, EveryFrameIsAnsweredProcessedOrDropped) {
  auto req = SessionRequest("q");
  req.set_queue_capacity(1);
  ASSERT_TRUE(client_->OpenSession(req).ok());
  const auto& f = Frames(SyntheticLook::kDay);
  auto stream = client_->StartTrack("q");
  ASSERT_TRUE(stream.ok());
  for (int i = 0; i < 30; ++i) {
    std::optional<cv::Rect2f> init;
    if (i == 0) init = *f.truth[0];
    ASSERT_TRUE((*stream)->Send(*MakeRawFrame(f.images[i], i), i, init).ok());
  }
  std::vector<v1::TrackResponse> all;
  ASSERT_TRUE((*stream)->Finish(&all).ok());
  ASSERT_EQ(all.size(), 30u);
  uint64_t dropped = 0;
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].frame_index(), i);
    dropped += all[i].status() == v1::TRACK_STATUS_DROPPED;
  }
  auto m = client_->GetSessionMetrics("q");
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->frames_dropped(), dropped);
  EXPECT_EQ(m->frames_processed() + m->frames_dropped(), 30u);
  EXPECT_EQ(all.back().dropped_frames(), dropped);
}

TEST_F(ServerTest, FollowWaypointFusesVisionAndBroadcast) {
  ASSERT_TRUE(client_->OpenSession(SessionRequest("f")).ok());
  auto r = StreamLockstep(*client_, "f", SyntheticLook::kDay, 10);
  ASSERT_EQ(r.size(), 10u);
  ASSERT_TRUE(r.back().range_bearing().valid());
  const auto& p = r.back().range_bearing().position_body();
  v1::GetFollowWaypointRequest req;
  req.set_session_id("f");
  auto* pose = req.mutable_follower_pose();
  pose->mutable_position()->set_x(10.0);
  pose->set_timestamp_ns(r.back().timestamp_ns());
  auto wp = client_->GetFollowWaypoint(req);
  ASSERT_TRUE(wp.ok()) << wp.status();
  EXPECT_TRUE(wp->valid());
  EXPECT_EQ(wp->source(), v1::LEADER_SOURCE_VISION);
  // Identity orientation: the leader is at the follower's position plus the body-frame vector.
  EXPECT_NEAR(wp->leader_position().x(), 10.0 + p.x(), 1e-9);
  EXPECT_NEAR(wp->leader_position().z(), p.z(), 1e-9);
  EXPECT_EQ(wp->selection(), v1::WAYPOINT_SELECTION_HOLD_FALLBACK);

  // A broadcast 5 m away from vision: the broadcast wins.
  req.mutable_leader_broadcast()->set_x(10.0 + p.x() + 5.0);
  req.mutable_leader_broadcast()->set_y(p.y());
  req.mutable_leader_broadcast()->set_z(p.z());
  wp = client_->GetFollowWaypoint(req);
  ASSERT_TRUE(wp.ok());
  EXPECT_EQ(wp->source(), v1::LEADER_SOURCE_BROADCAST);
  EXPECT_NEAR(wp->vision_broadcast_difference_m(), 5.0, 1e-9);
  // Vision too old (pose 2 s after the frame) and no broadcast: no waypoint.
  req.clear_leader_broadcast();
  pose->set_timestamp_ns(r.back().timestamp_ns() + 2'000'000'000LL);
  wp = client_->GetFollowWaypoint(req);
  ASSERT_TRUE(wp.ok());
  EXPECT_FALSE(wp->valid());
  EXPECT_EQ(wp->source(), v1::LEADER_SOURCE_NONE);
  // Missing pose.
  req.clear_follower_pose();
  EXPECT_EQ(client_->GetFollowWaypoint(req).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(ServerTest, HealthServiceAnswers) {
  auto all = client_->Health("");
  ASSERT_TRUE(all.ok()) << all.status();
  EXPECT_TRUE(*all);
  auto wingman = client_->Health("wingman.v1.Wingman");
  ASSERT_TRUE(wingman.ok()) << wingman.status();
  EXPECT_TRUE(*wingman);
  EXPECT_EQ(client_->Health("no.such.Service").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ServerTest, ReflectionListsTheServices) {
  namespace pb = google::protobuf;
  const pb::DescriptorPool* pool = pb::DescriptorPool::generated_pool();
  const pb::Descriptor* req_type =
      pool->FindMessageTypeByName("grpc.reflection.v1alpha.ServerReflectionRequest");
  const pb::Descriptor* resp_type =
      pool->FindMessageTypeByName("grpc.reflection.v1alpha.ServerReflectionResponse");
  ASSERT_NE(req_type, nullptr);
  ASSERT_NE(resp_type, nullptr);
  pb::DynamicMessageFactory factory(pool);
  std::unique_ptr<pb::Message> req(factory.GetPrototype(req_type)->New());
  req->GetReflection()->SetString(req.get(), req_type->FindFieldByName("list_services"), "*");
  std::string bytes;
  ASSERT_TRUE(req->SerializeToString(&bytes));

  auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  const grpc::internal::RpcMethod method(
      "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
      grpc::internal::RpcMethod::BIDI_STREAMING);
  std::unique_ptr<grpc::ClientReaderWriter<grpc::ByteBuffer, grpc::ByteBuffer>> rw(
      grpc::internal::ClientReaderWriterFactory<grpc::ByteBuffer, grpc::ByteBuffer>::Create(
          channel.get(), method, &ctx));
  grpc::Slice slice(bytes);
  ASSERT_TRUE(rw->Write(grpc::ByteBuffer(&slice, 1)));
  rw->WritesDone();
  grpc::ByteBuffer answer;
  ASSERT_TRUE(rw->Read(&answer));
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(answer.Dump(&slices).ok());
  std::string out;
  for (const auto& s : slices) out.append(reinterpret_cast<const char*>(s.begin()), s.size());
  std::unique_ptr<pb::Message> resp(factory.GetPrototype(resp_type)->New());
  ASSERT_TRUE(resp->ParseFromString(out));
  const std::string text = resp->DebugString();
  EXPECT_TRUE(absl::StrContains(text, "wingman.v1.Wingman")) << text;
  EXPECT_TRUE(absl::StrContains(text, "grpc.reflection.v1alpha.ServerReflection")) << text;
  EXPECT_TRUE(rw->Finish().ok());
}

TEST_F(ServerTest, CloseSessionEndsItsStreams) {
  ASSERT_TRUE(client_->OpenSession(SessionRequest("z")).ok());
  absl::Status watch_status;
  std::thread watcher([&] {
    watch_status = client_->WatchRangeBearing("z", [](const v1::RangeBearing&) { return true; },
                                              std::chrono::seconds(20));
  });
  auto stream = client_->StartTrack("z");
  ASSERT_TRUE(stream.ok());
  ASSERT_TRUE((*stream)->Send(*MakeRawFrame(Frames(SyntheticLook::kDay).images[0], 1)).ok());
  ASSERT_TRUE((*stream)->Receive().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_TRUE(client_->CloseSession("z").ok());
  EXPECT_EQ((*stream)->Finish().code(), absl::StatusCode::kCancelled);
  watcher.join();
  EXPECT_EQ(watch_status.code(), absl::StatusCode::kCancelled) << watch_status;
}

}  // namespace
// The scheduling of the tracking threads (wingmand --worker_nice, --worker_idle) as the kernel
// sees it: some thread of this process runs at the nice and under SCHED_IDLE once a session
// tracks.
// Each thread of this process: its name (comm), nice value and scheduling policy.
struct ThreadSched {
  std::string name;
  int nice = 0;
  int policy = 0;  // 0 SCHED_OTHER, 1 SCHED_FIFO, 2 SCHED_RR, 5 SCHED_IDLE
};
std::vector<ThreadSched> Threads() {
  std::vector<ThreadSched> out;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream in(entry.path() / "stat");
    std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t open = stat.find('('), close = stat.rfind(')');
    if (open == std::string::npos || close == std::string::npos) continue;
    std::istringstream fields(stat.substr(close + 2));  // from field 3 (state) on
    std::vector<std::string> f((std::istream_iterator<std::string>(fields)),
                               std::istream_iterator<std::string>());
    // Field 19 is the nice value, field 41 the policy.
    if (f.size() > 38) {
      out.push_back({stat.substr(open + 1, close - open - 1), std::stoi(f[16]), std::stoi(f[38])});
    }
  }
  return out;
}

// Opens session `id` on `server` and tracks 3 frames through it.
void TrackThreeFrames(const daemon::Server& server, const std::string& id) {
  ClientOptions co;
  co.address = server.address();
  auto client = Client::Connect(co);
  ASSERT_TRUE(client.ok());
  ASSERT_TRUE((*client)->OpenSession(SessionRequest(id)).ok());
  const auto& f = Frames(SyntheticLook::kDay);
  auto stream = (*client)->StartTrack(id);
  ASSERT_TRUE(stream.ok());
  for (int i = 0; i < 3; ++i) {
    auto frame = MakeRawFrame(f.images[i], i);
    ASSERT_TRUE(frame.ok());
    ASSERT_TRUE((*stream)->Send(*frame, i, i == 0 ? std::optional<cv::Rect2f>(*f.truth[0]) : std::nullopt).ok());
    auto r = (*stream)->Receive();
    ASSERT_TRUE(r.ok()) << r.status();
  }
  EXPECT_TRUE((*stream)->Finish().ok());
}

TEST(ServerWorkerSchedulingTest, WorkerThreadsRunNicedUnderSchedIdle) {
  daemon::SetLogLevel(daemon::LogLevel::kWarn);
  daemon::ServerOptions o;
  o.service.worker_nice = 3;
  o.service.worker_idle = true;
  daemon::Server server(o);
  ASSERT_TRUE(server.Start("127.0.0.1:0").ok());
  TrackThreeFrames(server, "s");
  int workers = 0;
  for (const ThreadSched& t : Threads()) {
    if (t.name != "track:s") continue;
    ++workers;
    EXPECT_GE(t.nice, 3);
    EXPECT_EQ(t.policy, 5);  // SCHED_IDLE
  }
  EXPECT_EQ(workers, 1);
  server.Shutdown();
}

// wingmand --realtime_priority: the threads started after EnterRealtime (gRPC's: reception and
// queries) run under SCHED_FIFO, the session's tracking thread at SCHED_OTHER.
TEST(ServerWorkerSchedulingTest, RealtimeDaemonKeepsTrackingAtNormalPriority) {
  daemon::SetLogLevel(daemon::LogLevel::kWarn);
  EXPECT_EQ(daemon::EnterRealtime(0).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(daemon::EnterRealtime(100).code(), absl::StatusCode::kInvalidArgument);
  absl::Status entered;
  std::vector<ThreadSched> threads;
  // A thread of its own, so that this test's main thread keeps its policy.
  std::thread([&] {
    entered = daemon::EnterRealtime(1);
    if (!entered.ok()) return;
    daemon::ServerOptions o;
    o.service.worker_nice = 2;
    daemon::Server server(o);
    ASSERT_TRUE(server.Start("127.0.0.1:0").ok());
    TrackThreeFrames(server, "rt");
    threads = Threads();
    server.Shutdown();
  }).join();
  if (entered.code() == absl::StatusCode::kPermissionDenied) {
    GTEST_SKIP() << "no permission for SCHED_FIFO here: " << entered;
  }
  ASSERT_TRUE(entered.ok()) << entered;
  int workers = 0, realtime = 0;
  for (const ThreadSched& t : threads) {
    realtime += t.policy == 1;
    if (t.name != "track:rt") continue;
    ++workers;
    EXPECT_EQ(t.policy, 0);  // SCHED_OTHER
    EXPECT_GE(t.nice, 2);
  }
  EXPECT_EQ(workers, 1);
  EXPECT_GE(realtime, 2);  // the test's own thread and the server's
}

}  // namespace wingman
