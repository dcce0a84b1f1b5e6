// A day + thermal session through the in-process daemon: one simulated flight filmed by both
// cameras (the same seed and path; the thermal camera has its own intrinsics and distortion),
// frames of both streamed interleaved. The day frames go dark in the middle of the flight (dusk,
// by scaling them): the session must switch to the thermal camera after hold_frames dark day
// frames, hand the target over through the 3-D estimate (the thermal tracker's first box overlaps
// the thermal truth), keep answering range and bearing from the thermal camera, and switch back
// to the day camera when the light returns. Also: bad dual-camera requests.
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "client/client.h"
#include "tests/service/in_process_server.h"
#include "service/sequence/metrics.h"
#include "service/sim/simulator.h"

namespace wingman {
namespace {

namespace v1 = wingman::v1;

void SetIntrinsics(const sim::CameraModel& c, v1::CameraIntrinsics* k) {
  k->set_fx(c.fx);
  k->set_fy(c.fy);
  k->set_cx(c.cx);
  k->set_cy(c.cy);
  for (double d : c.distortion) k->add_distortion(d);
}

class DualCameraTest : public testing::InProcessServerTest {
 protected:
  v1::OpenSessionRequest DualRequest(const sim::SimOptions& day, const sim::SimOptions& thermal) {
    v1::OpenSessionRequest req;
    req.set_session_id("dual");
    req.set_image_width(day.camera.image_size.width);
    req.set_image_height(day.camera.image_size.height);
    req.set_camera_type(v1::CAMERA_TYPE_DAY);
    SetIntrinsics(day.camera, req.mutable_intrinsics());
    req.set_target_size_m(day.target_size_m.width);
    req.set_backend(v1::BACKEND_CPU);
    auto* second = req.mutable_second_camera();
    second->set_camera_type(v1::CAMERA_TYPE_THERMAL);
    second->set_image_width(thermal.camera.image_size.width);
    second->set_image_height(thermal.camera.image_size.height);
    SetIntrinsics(thermal.camera, second->mutable_intrinsics());
    req.mutable_camera_selection()->set_hold_frames(5);
    return req;
  }

};

TEST_F(DualCameraTest, SwitchesToThermalAtDuskAndBackWithTheTargetHandedOver) {
  sim::SimOptions day;
  day.seed = 31;
  day.num_frames = 100;
  sim::SimOptions thermal = day;
  thermal.look = sim::Look::kThermal;
  thermal.camera.image_size = {512, 384};
  thermal.camera.fx = thermal.camera.fy = 400;
  thermal.camera.cx = 255.5;
  thermal.camera.cy = 191.5;
  thermal.camera.distortion = {-0.1, 0.01, 0, 0, 0};
  auto day_sim = sim::FlightSimulator::Create(day);
  auto thermal_sim = sim::FlightSimulator::Create(thermal);
  ASSERT_TRUE(day_sim.ok() && thermal_sim.ok());
  // The same flight: the cameras differ, the UAVs' poses do not.
  ASSERT_LT(cv::norm((*day_sim)->truth(50).leader.position - (*thermal_sim)->truth(50).leader.position),
            1e-9);

  ASSERT_TRUE(client_->OpenSession(DualRequest(day, thermal)).ok());
  auto stream = client_->StartTrack("dual");
  ASSERT_TRUE(stream.ok());
  constexpr int kDuskFrom = 30, kDawnFrom = 65;
  std::vector<v1::TrackResponse> day_r, thermal_r;
  std::vector<double> thermal_range_err;
  int thermal_init_frame = -1, day_reinit_frame = -1;
  double thermal_init_iou = 0, day_reinit_iou = 0;
  for (int i = 0; i < day.num_frames; ++i) {
    auto d = (*day_sim)->Render(i);
    auto t = (*thermal_sim)->Render(i);
    ASSERT_TRUE(d.ok() && t.ok());
    cv::Mat day_image = d->image;
    if (i >= kDuskFrom && i < kDawnFrom) day_image = d->image * 0.12;  // dusk
    const int64_t ts = static_cast<int64_t>(std::llround(d->truth.timestamp_s * 1e9));
    auto df = MakeRawFrame(day_image, ts);
    df->set_camera(v1::CAMERA_TYPE_DAY);
    ASSERT_TRUE((*stream)->Send(*df, 2 * i, i == 0 ? std::optional<cv::Rect2f>(*d->truth.box)
                                                   : std::nullopt).ok());
    auto dr = (*stream)->Receive();
    ASSERT_TRUE(dr.ok()) << dr.status();
    auto tf = MakeRawFrame(t->image, ts);
    tf->set_camera(v1::CAMERA_TYPE_THERMAL);
    ASSERT_TRUE((*stream)->Send(*tf, 2 * i + 1).ok());
    auto tr = (*stream)->Receive();
    ASSERT_TRUE(tr.ok()) << tr.status();
    EXPECT_EQ(dr->camera(), v1::CAMERA_TYPE_DAY);
    EXPECT_EQ(tr->camera(), v1::CAMERA_TYPE_THERMAL);
    EXPECT_GT(dr->illumination(), 0.f);
    EXPECT_EQ(tr->illumination(), -1.f);
    if (tr->status() == v1::TRACK_STATUS_INITIALIZED && thermal_init_frame < 0) {
      thermal_init_frame = i;
      const cv::Rect2f b(tr->box().x(), tr->box().y(), tr->box().w(), tr->box().h());
      thermal_init_iou = eval::IoU(b, *t->truth.box);
    }
    if (i > 0 && dr->status() == v1::TRACK_STATUS_INITIALIZED && day_reinit_frame < 0) {
      day_reinit_frame = i;
      const cv::Rect2f b(dr->box().x(), dr->box().y(), dr->box().w(), dr->box().h());
      day_reinit_iou = eval::IoU(b, *d->truth.box);
    }
    if (tr->status() == v1::TRACK_STATUS_TRACKING && tr->range_bearing().valid() && t->truth.visible) {
      thermal_range_err.push_back(std::abs(tr->range_bearing().range_m() -
                                           t->truth.range_bearing.range_m) /
                                  t->truth.range_bearing.range_m);
      EXPECT_EQ(tr->range_bearing().camera(), v1::CAMERA_TYPE_THERMAL);
    }
    day_r.push_back(*dr);
    thermal_r.push_back(*tr);
  }
  ASSERT_TRUE((*stream)->Finish().ok());

  // Before dusk: the day camera tracks, thermal frames are on standby.
  for (int i = 1; i < kDuskFrom; ++i) {
    EXPECT_EQ(thermal_r[i].status(), v1::TRACK_STATUS_STANDBY) << i;
    EXPECT_EQ(day_r[i].active_camera(), v1::CAMERA_TYPE_DAY) << i;
  }
  // The switch after 5 dark day frames, on the 5th: the thermal tracker starts on its next frame
  // from the handed-over box.
  EXPECT_EQ(day_r[kDuskFrom + 4].active_camera(), v1::CAMERA_TYPE_THERMAL);
  EXPECT_EQ(day_r[kDuskFrom + 3].active_camera(), v1::CAMERA_TYPE_DAY);
  EXPECT_EQ(thermal_init_frame, kDuskFrom + 4);
  EXPECT_GT(thermal_init_iou, 0.5);
  for (int i = kDuskFrom + 5; i < kDawnFrom; ++i) {
    EXPECT_EQ(day_r[i].status(), v1::TRACK_STATUS_STANDBY) << i;
    EXPECT_TRUE(thermal_r[i].status() == v1::TRACK_STATUS_TRACKING ||
                thermal_r[i].status() == v1::TRACK_STATUS_UNCERTAIN)
        << i << " " << thermal_r[i].status();
  }
  ASSERT_FALSE(thermal_range_err.empty());
  std::sort(thermal_range_err.begin(), thermal_range_err.end());
  EXPECT_LT(thermal_range_err[thermal_range_err.size() / 2], 0.10);
  // Dawn: back to the day camera after 5 lit frames, its tracker restarted from the thermal one.
  EXPECT_EQ(day_reinit_frame, kDawnFrom + 4);
  EXPECT_GT(day_reinit_iou, 0.5);
  for (int i = kDawnFrom + 5; i < day.num_frames; ++i) {
    EXPECT_EQ(thermal_r[i].status(), v1::TRACK_STATUS_STANDBY) << i;
  }
  auto m = client_->GetSessionMetrics("dual");
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->camera_switches(), 2u);
  EXPECT_GT(m->standby(), 0u);
  auto info = client_->DescribeSession("dual");
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->active_camera(), v1::CAMERA_TYPE_DAY);
  EXPECT_EQ(info->second_camera().camera_type(), v1::CAMERA_TYPE_THERMAL);
  EXPECT_EQ(info->second_camera().image_width(), 512u);
  // The latest answer comes from the active (day) camera, not a standby thermal frame.
  auto rb = client_->GetRangeBearing("dual");
  ASSERT_TRUE(rb.ok());
  EXPECT_EQ(rb->camera(), v1::CAMERA_TYPE_DAY);
}

TEST_F(DualCameraTest, BadRequestsNameTheProblem) {
  sim::SimOptions day;
  sim::SimOptions thermal = day;
  auto expect_invalid = [&](const v1::OpenSessionRequest& req, const std::string& what) {
    auto r = client_->OpenSession(req);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << what;
    EXPECT_NE(r.status().message().find(what), std::string::npos) << r.status();
  };
  v1::OpenSessionRequest same = DualRequest(day, thermal);
  same.mutable_second_camera()->set_camera_type(v1::CAMERA_TYPE_DAY);
  expect_invalid(same, "must differ");
  v1::OpenSessionRequest gap = DualRequest(day, thermal);
  gap.mutable_camera_selection()->set_dark_threshold(80);
  expect_invalid(gap, "bright_threshold");
  v1::OpenSessionRequest no_intrinsics = DualRequest(day, thermal);
  no_intrinsics.mutable_second_camera()->clear_intrinsics();
  expect_invalid(no_intrinsics, "second_camera: intrinsics or calibration_file");
  v1::OpenSessionRequest lonely = DualRequest(day, thermal);
  lonely.clear_second_camera();
  expect_invalid(lonely, "camera_selection needs a second_camera");

  // A single-camera session refuses frames of a camera it does not have.
  v1::OpenSessionRequest single = DualRequest(day, thermal);
  single.clear_second_camera();
  single.clear_camera_selection();
  ASSERT_TRUE(client_->OpenSession(single).ok());
  auto stream = client_->StartTrack("dual");
  ASSERT_TRUE(stream.ok());
  auto f = MakeRawFrame(cv::Mat(480, 640, CV_16UC1, cv::Scalar(3000)), 0);
  f->set_camera(v1::CAMERA_TYPE_THERMAL);
  (*stream)->Send(*f).IgnoreError();
  const absl::Status end = (*stream)->Finish();
  EXPECT_EQ(end.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(end.message().find("has no such camera"), std::string::npos) << end;
}

}  // namespace
}  // namespace wingman
