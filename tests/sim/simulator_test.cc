// The simulator's truth and rendering: a hand-placed leader's range/azimuth/elevation, the box
// of a leader straight ahead (f L / d), the rendered pixels inside that box, occlusion by a
// pillar, exit and re-entry, seeded occluders, distortion, both looks, determinism, bad options.
#include "service/sim/simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include <opencv2/imgproc.hpp>

namespace wingman::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The follower at (0, 0, 12) looking east (body = world axes); its camera 0.1 m ahead, so the
// camera center is at (0.1, 0, 12).
Pose FollowerAtOrigin() {
  Pose p;
  p.position = {0, 0, 12};
  return p;
}

// The leader at `position`, facing east like the follower.
Pose LeaderAt(const cv::Vec3d& position) {
  Pose p;
  p.position = position;
  return p;
}

SimOptions SmallOptions() {
  SimOptions o;
  o.num_frames = 30;
  return o;
}

std::unique_ptr<FlightSimulator> Make(const SimOptions& o) {
  absl::StatusOr<std::unique_ptr<FlightSimulator>> sim = FlightSimulator::Create(o);
  EXPECT_TRUE(sim.ok()) << sim.status();
  return sim.ok() ? std::move(*sim) : nullptr;
}

TEST(SimSimulatorTest, HandPlacedLeaderHasTheTrueRangeAndBearing) {
  auto sim = Make(SmallOptions());
  ASSERT_NE(sim, nullptr);
  // 4 m ahead of the camera, 1 m to the left (world +y), 0.5 m up: camera (-1, -0.5, 4).
  const FrameTruth t = sim->TruthForPoses(FollowerAtOrigin(), LeaderAt({4.1, 1, 12.5}), 0, 0);
  EXPECT_NEAR(t.leader_in_camera[0], -1, 1e-9);
  EXPECT_NEAR(t.leader_in_camera[1], -0.5, 1e-9);
  EXPECT_NEAR(t.leader_in_camera[2], 4, 1e-9);
  EXPECT_NEAR(t.range_bearing.range_m, std::sqrt(1 + 0.25 + 16), 1e-9);
  EXPECT_NEAR(t.range_bearing.azimuth_rad, std::atan(-1 / 4.0), 1e-9);   // left: negative
  EXPECT_NEAR(t.range_bearing.elevation_rad, std::atan(0.5 / 4), 1e-9);  // up: positive
  EXPECT_TRUE(t.visible);
  ASSERT_TRUE(t.box.has_value());
  // The box center is near the projection of the center (u = 319.5 - 500 / 4 = 194.5,
  // v = 239.5 - 500 * 0.5 / 4 = 177), in box coordinates (+0.5).
  EXPECT_NEAR(t.box->x + t.box->width / 2, 195.0, 3.0);
  EXPECT_NEAR(t.box->y + t.box->height / 2, 177.5, 3.0);
}

TEST(SimSimulatorTest, BoxOfALeaderStraightAheadIsFLOverD) {
  SimOptions o = SmallOptions();
  o.target_size_m = {0.6, 0.25};
  auto sim = Make(o);
  ASSERT_NE(sim, nullptr);
  for (double d : {3.0, 5.0, 8.0}) {
    const FrameTruth t = sim->TruthForPoses(FollowerAtOrigin(), LeaderAt({0.1 + d, 0, 12}), 0, 0);
    ASSERT_TRUE(t.box.has_value()) << d;
    EXPECT_NEAR(t.range_bearing.range_m, d, 1e-9);
    EXPECT_NEAR(t.range_bearing.azimuth_rad, 0, 1e-12);
    EXPECT_NEAR(t.range_bearing.elevation_rad, 0, 1e-12);
    EXPECT_NEAR(t.box->width, 500 * 0.6 / d, 1.0) << "d=" << d;
    EXPECT_NEAR(t.box->height, 500 * 0.25 / d, 1.0) << "d=" << d;
    // Centered on the principal point (319.5, 239.5) + 0.5.
    EXPECT_NEAR(t.box->x + t.box->width / 2, 320.0, 0.5);
    EXPECT_NEAR(t.box->y + t.box->height / 2, 240.0, 1.0);
    EXPECT_DOUBLE_EQ(t.visible_fraction, 1.0);
  }
}

TEST(SimSimulatorTest, LeaderPixelsFillItsBox) {
  SimOptions o = SmallOptions();
  o.noise_scale = 0;
  auto sim = Make(o);
  ASSERT_NE(sim, nullptr);
  const Pose follower = FollowerAtOrigin();
  absl::StatusOr<SimFrame> with = sim->RenderPoses(follower, LeaderAt({5.1, 0.3, 12.2}), 3, 0);
  // The same frame with the leader behind the camera.
  absl::StatusOr<SimFrame> without = sim->RenderPoses(follower, LeaderAt({-5, 0, 12}), 3, 0);
  ASSERT_TRUE(with.ok() && without.ok());
  ASSERT_TRUE(with->truth.box.has_value());
  EXPECT_FALSE(without->truth.visible);
  cv::Mat diff, gray, changed;
  cv::absdiff(with->image, without->image, diff);
  cv::transform(diff, gray, cv::Matx13f(1, 1, 1));
  changed = gray > 30;
  const cv::Rect2f box = *with->truth.box;
  const cv::Rect inside(cvFloor(box.x) - 2, cvFloor(box.y) - 2, cvCeil(box.width) + 5,
                        cvCeil(box.height) + 5);
  const int total = cv::countNonZero(changed);
  const int in_box = cv::countNonZero(changed(inside));
  EXPECT_EQ(total, in_box) << "the leader changed pixels outside its box";
  EXPECT_GT(in_box, 0.3 * box.area()) << "the leader should cover much of its box";
  // The changed pixels reach the box's sides (it is tight) to within 2 pixels.
  cv::Rect bounds = cv::boundingRect(changed);
  EXPECT_NEAR(bounds.x, box.x, 2.0);
  EXPECT_NEAR(bounds.x + bounds.width, box.x + box.width, 2.0);
  EXPECT_NEAR(bounds.y, box.y, 2.0);
  EXPECT_NEAR(bounds.y + bounds.height, box.y + box.height, 2.0);
}

TEST(SimSimulatorTest, PillarHidesTheLeader) {
  SimOptions o = SmallOptions();
  Occluder pillar;
  pillar.x_m = 2.6;  // halfway between the camera (0.1) and the leader (5.1)
  pillar.y_m = 0;
  pillar.radius_m = 0.3;
  o.occluders = {pillar};
  auto sim = Make(o);
  ASSERT_NE(sim, nullptr);
  absl::StatusOr<SimFrame> f = sim->RenderPoses(FollowerAtOrigin(), LeaderAt({5.1, 0, 12}), 0, 0);
  ASSERT_TRUE(f.ok());
  EXPECT_FALSE(f->truth.visible);
  EXPECT_FALSE(f->truth.box.has_value());
  EXPECT_DOUBLE_EQ(f->truth.visible_fraction, 0.0);
  EXPECT_DOUBLE_EQ(f->truth.in_view_fraction, 1.0);
  EXPECT_TRUE(f->truth.projected_box.has_value());
  EXPECT_NEAR(f->truth.range_bearing.range_m, 5.0, 1e-9);  // the truth is still known
  // A pillar beyond the leader does not hide it.
  o.occluders[0].x_m = 8;
  auto behind = Make(o);
  const FrameTruth t = behind->TruthForPoses(FollowerAtOrigin(), LeaderAt({5.1, 0, 12}), 0, 0);
  EXPECT_TRUE(t.visible);
  EXPECT_DOUBLE_EQ(t.visible_fraction, 1.0);
  // A thin pole in front hides part of it only: still visible, full box.
  o.occluders[0] = pillar;
  o.occluders[0].radius_m = 0.02;
  auto thin = Make(o);
  const FrameTruth p = thin->TruthForPoses(FollowerAtOrigin(), LeaderAt({5.1, 0, 12}), 0, 0);
  EXPECT_TRUE(p.visible);
  EXPECT_LT(p.visible_fraction, 1.0);
  EXPECT_GT(p.visible_fraction, 0.6);
  ASSERT_TRUE(p.box.has_value());
  EXPECT_NEAR(p.box->width, 500 * 0.6 / 5, 1.0);
}

TEST(SimSimulatorTest, ExitAndReentryGiveInvisibleFramesThenVisibleOnes) {
  SimOptions o;
  o.num_frames = 240;
  o.exit_and_reentry = true;
  o.seed = 4;
  auto sim = Make(o);
  ASSERT_NE(sim, nullptr);
  const double half_fov = std::atan(320 / 500.0);
  int first_gap = -1, last_gap = -1;
  for (int i = 0; i < sim->size(); ++i) {
    const FrameTruth& t = sim->truth(i);
    EXPECT_EQ(t.box.has_value(), t.visible);
    EXPECT_EQ(sim->GroundTruth(i).has_value(), t.visible);
    if (!t.visible) {
      if (first_gap < 0) first_gap = i;
      last_gap = i;
      EXPECT_DOUBLE_EQ(t.visible_fraction, t.in_view_fraction) << "no occluder here";
    }
  }
  ASSERT_GE(first_gap, 0) << "the leader never left the view";
  // Visible before and after the gap; out of view in the middle, well outside the field of view.
  EXPECT_GT(first_gap, 0.3 * o.num_frames);
  EXPECT_LT(last_gap, 0.7 * o.num_frames);
  EXPECT_GT(last_gap - first_gap, 10);
  for (int i = 0; i < 0.3 * o.num_frames; ++i) EXPECT_TRUE(sim->truth(i).visible) << i;
  for (int i = static_cast<int>(0.7 * o.num_frames); i < o.num_frames; ++i) {
    EXPECT_TRUE(sim->truth(i).visible) << i;
  }
  const FrameTruth& mid = sim->truth(o.num_frames / 2);
  EXPECT_FALSE(mid.visible);
  EXPECT_GT(std::abs(mid.range_bearing.azimuth_rad), half_fov);
  EXPECT_DOUBLE_EQ(mid.in_view_fraction, 0.0);
}

TEST(SimSimulatorTest, SeededOccludersCrossTheLineOfSightWithoutCollisions) {
  SimOptions o;
  o.num_frames = 300;
  o.num_occluders = 3;
  o.seed = 2;
  auto sim = Make(o);
  ASSERT_NE(sim, nullptr);
  ASSERT_EQ(sim->occluders().size(), 3u);
  int occluded = 0;
  for (int i = 0; i < sim->size(); ++i) {
    const FrameTruth& t = sim->truth(i);
    if (!t.visible && t.in_view_fraction >= kMinVisibleFraction) ++occluded;
    for (const Occluder& oc : sim->occluders()) {
      const cv::Vec3d c = t.camera.position;
      EXPECT_GT(std::hypot(c[0] - oc.x_m, c[1] - oc.y_m), oc.radius_m + 0.3) << i;
      const cv::Vec3d l = t.leader.position;
      EXPECT_GT(std::hypot(l[0] - oc.x_m, l[1] - oc.y_m), oc.radius_m + 0.3) << i;
    }
  }
  EXPECT_GE(occluded, 3) << "each occluder should hide the leader at least once";
}

TEST(SimSimulatorTest, DistortedBoxSurroundsTheDistortedCenter) {
  SimOptions o = SmallOptions();
  o.camera.distortion = {-0.25, 0.06, 0.0005, -0.0008, 0};
  auto sim = Make(o);
  ASSERT_NE(sim, nullptr);
  // Far off-axis (right and down), where distortion moves it by several pixels.
  const FrameTruth t = sim->TruthForPoses(FollowerAtOrigin(), LeaderAt({5.1, -2.2, 10.6}), 0, 0);
  ASSERT_TRUE(t.box.has_value());
  const cv::Point2d center = ProjectPoint(o.camera, t.leader_in_camera);
  const cv::Point2d ideal(319.5 + 500 * t.leader_in_camera[0] / t.leader_in_camera[2],
                          239.5 + 500 * t.leader_in_camera[1] / t.leader_in_camera[2]);
  EXPECT_GT(cv::norm(center - ideal), 5.0) << "the case should exercise the distortion";
  EXPECT_TRUE(t.box->contains(cv::Point2f(center.x + 0.5, center.y + 0.5)));
  // Undistorting the box center gives the bearing to within the box's asymmetry.
  const cv::Point2d box_center(t.box->x + t.box->width / 2 - 0.5,
                               t.box->y + t.box->height / 2 - 0.5);
  const cv::Point2d n = UndistortToNormalized(o.camera, {box_center})[0];
  EXPECT_NEAR(std::atan(n.x), t.range_bearing.azimuth_rad, 0.01);
  EXPECT_NEAR(std::atan(-n.y), t.range_bearing.elevation_rad, 0.01);
}

TEST(SimSimulatorTest, LooksHaveTheirPixelTypes) {
  SimOptions o = SmallOptions();
  auto day = Make(o);
  o.look = Look::kThermal;
  o.camera.image_size = {320, 240};
  o.camera.cx = 159.5;
  o.camera.cy = 119.5;
  o.camera.fx = o.camera.fy = 250;
  auto thermal = Make(o);
  ASSERT_TRUE(day && thermal);
  absl::StatusOr<cv::Mat> d = day->Frame(0), t = thermal->Frame(0);
  ASSERT_TRUE(d.ok() && t.ok());
  EXPECT_EQ(d->type(), CV_8UC3);
  EXPECT_EQ(d->size(), cv::Size(640, 480));
  EXPECT_EQ(t->type(), CV_16UC1);
  EXPECT_EQ(t->size(), cv::Size(320, 240));
  // Thermal: the leader (motors, hub) is warmer than the scene around it.
  ASSERT_TRUE(thermal->truth(0).box.has_value());
  const cv::Rect2f b = *thermal->truth(0).box;
  const cv::Rect box(cvRound(b.x), cvRound(b.y), cvRound(b.width), cvRound(b.height));
  double in_max = 0, around_median = 0;
  cv::minMaxLoc((*t)(box), nullptr, &in_max);
  const cv::Rect ring =
      cv::Rect(box.x - box.width, box.y - box.height, 3 * box.width, 3 * box.height) &
      cv::Rect(0, 0, 320, 240);
  cv::Mat around = (*t)(ring).clone().reshape(1, 1);
  cv::sort(around, around, cv::SORT_ASCENDING);
  around_median = around.at<ushort>(0, around.cols / 2);
  EXPECT_GT(in_max, around_median + 3000);
}

TEST(SimSimulatorTest, SameSeedSameBytesOtherSeedOtherPixels) {
  SimOptions o = SmallOptions();
  o.num_occluders = 1;
  o.seed = 7;
  auto a = Make(o), b = Make(o);
  o.seed = 8;
  auto c = Make(o);
  ASSERT_TRUE(a && b && c);
  for (int i : {0, 17}) {
    absl::StatusOr<cv::Mat> fa = a->Frame(i), fb = b->Frame(i), fc = c->Frame(i);
    ASSERT_TRUE(fa.ok() && fb.ok() && fc.ok());
    ASSERT_EQ(fa->total() * fa->elemSize(), fb->total() * fb->elemSize());
    EXPECT_EQ(std::memcmp(fa->data, fb->data, fa->total() * fa->elemSize()), 0) << i;
    EXPECT_GT(cv::norm(*fa, *fc, cv::NORM_L1), 0) << i;
    EXPECT_EQ(a->truth(i).range_bearing.range_m, b->truth(i).range_bearing.range_m);
    EXPECT_EQ(a->GroundTruth(i), b->GroundTruth(i));
  }
}

TEST(SimSimulatorTest, DayAndThermalShareTheGeometry) {
  // The same seed flies the same flight in both looks (a day and a thermal camera side by side).
  SimOptions o = SmallOptions();
  o.num_occluders = 1;
  o.seed = 9;
  auto day = Make(o);
  o.look = Look::kThermal;
  auto thermal = Make(o);
  ASSERT_TRUE(day && thermal);
  ASSERT_EQ(day->occluders().size(), thermal->occluders().size());
  for (int i = 0; i < day->size(); ++i) {
    EXPECT_EQ(day->truth(i).range_bearing.range_m, thermal->truth(i).range_bearing.range_m);
    EXPECT_EQ(day->GroundTruth(i), thermal->GroundTruth(i));
  }
}

TEST(SimSimulatorTest, BadOptionsAndIndicesAreErrors) {
  SimOptions o = SmallOptions();
  o.fps = 0;
  absl::StatusOr<std::unique_ptr<FlightSimulator>> s = FlightSimulator::Create(o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("fps"), std::string::npos);
  o = SmallOptions();
  o.target_size_m = {0.6, -1};
  EXPECT_NE(FlightSimulator::Create(o).status().message().find("target_size_m"), std::string::npos);
  o = SmallOptions();
  o.range_min_m = 9;  // above range_max_m
  EXPECT_NE(FlightSimulator::Create(o).status().message().find("range"), std::string::npos);
  o = SmallOptions();
  o.path = FlightPath::kOrbit;
  o.range_max_m = 30;  // farther than the orbit is wide
  EXPECT_NE(FlightSimulator::Create(o).status().message().find("orbit"), std::string::npos);
  o = SmallOptions();
  o.camera.fy = std::nan("");
  EXPECT_NE(FlightSimulator::Create(o).status().message().find("fy"), std::string::npos);
  auto sim = Make(SmallOptions());
  ASSERT_NE(sim, nullptr);
  EXPECT_EQ(sim->Render(-1).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(sim->Render(30).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(sim->name(), "sim_tandem_day");
}

TEST(SimSimulatorTest, LeaderAtTheFrameEdgeIsClippedThenDropped) {
  auto sim = Make(SmallOptions());
  ASSERT_NE(sim, nullptr);
  // Center 10 px inside the right edge (u = 629.5 at Z = 5: X = 310 / 500 * 5 = 3.1): most of
  // the silhouette in view, the box clipped at x = 640.
  const FrameTruth in = sim->TruthForPoses(FollowerAtOrigin(), LeaderAt({5.1, -3.1, 12}), 0, 0);
  EXPECT_GT(in.in_view_fraction, 0.5);
  EXPECT_LT(in.in_view_fraction, 0.9);
  ASSERT_TRUE(in.visible);
  ASSERT_TRUE(in.box.has_value() && in.projected_box.has_value());
  EXPECT_FLOAT_EQ(in.box->x + in.box->width, 640.f);
  EXPECT_GT(in.projected_box->x + in.projected_box->width, 640.f);
  // Center 10 px outside: less than half in view, no box.
  const FrameTruth out = sim->TruthForPoses(FollowerAtOrigin(), LeaderAt({5.1, -3.3, 12}), 0, 0);
  EXPECT_LT(out.in_view_fraction, 0.5);
  EXPECT_GT(out.in_view_fraction, 0.1);
  EXPECT_FALSE(out.visible);
  EXPECT_FALSE(out.box.has_value());
}

TEST(SimSimulatorTest, LeaderBehindTheCameraIsNotVisible) {
  auto sim = Make(SmallOptions());
  ASSERT_NE(sim, nullptr);
  const FrameTruth t = sim->TruthForPoses(FollowerAtOrigin(), LeaderAt({-4, 0, 12}), 0, 0);
  EXPECT_FALSE(t.visible);
  EXPECT_FALSE(t.projected_box.has_value());
  EXPECT_GT(std::abs(t.range_bearing.azimuth_rad), kPi / 2);
}

}  // namespace
}  // namespace wingman::sim
