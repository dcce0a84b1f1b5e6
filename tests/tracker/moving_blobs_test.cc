// The moving-object cue (service/tracker/motion.h) on hand-made frame pairs: a textured scene
// seen by a camera that moves (a known translation, then a rotation with a zoom) with and
// without an object that moves on its own. The background's motion must be compensated (no blob
// where only the camera moved), the object found where it is now, and frames without texture
// must give nothing rather than a guess.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "service/tracker/motion.h"

namespace wingman::motion {
namespace {

// A smooth random texture (blurred noise), 8-bit, with enough corners for the flow.
cv::Mat Texture(cv::Size size, int seed) {
  cv::Mat noise(size, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 2.0);
  cv::Mat out;
  cv::normalize(noise, out, 20, 235, cv::NORM_MINMAX, CV_8U);
  return out;
}

// The scene seen through a camera moved by `camera` (a 2x3 affine from scene to image), with a
// dark 12x12 object pasted at `object` (its top-left corner, image px) when given.
cv::Mat View(const cv::Mat& scene, const cv::Mat& camera, cv::Size size, const cv::Point* object) {
  cv::Mat image;
  cv::warpAffine(scene, image, camera, size, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  if (object != nullptr) image(cv::Rect(*object, cv::Size(12, 12))).setTo(cv::Scalar(5));
  return image;
}

cv::Mat Shift(double dx, double dy) { return (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy); }

TEST(MovingBlobsTest, CameraMotionAloneLeavesNoBlob) {
  const cv::Mat scene = Texture({420, 300}, 1);
  const cv::Size size(400, 280);
  const cv::Mat a = View(scene, Shift(0, 0), size, nullptr);
  // The camera pans 7 px right and 4 px down: the image content moves by (-7, -4).
  const cv::Mat b = View(scene, Shift(-7, -4), size, nullptr);
  MotionOptions options;
  options.scale = 1.f;
  cv::Mat h;
  const std::vector<MovingBlob> blobs = MovingBlobs(a, b, options, &h);
  ASSERT_FALSE(h.empty()) << "the background motion was not found";
  EXPECT_NEAR(h.at<double>(0, 2), -7.0, 0.3);
  EXPECT_NEAR(h.at<double>(1, 2), -4.0, 0.3);
  EXPECT_TRUE(blobs.empty()) << blobs.size() << " blobs, the first at " << blobs[0].center;
}

TEST(MovingBlobsTest, AnObjectMovingAgainstAPanningCameraIsFoundWhereItIsNow) {
  const cv::Mat scene = Texture({420, 300}, 2);
  const cv::Size size(400, 280);
  const cv::Point before(150, 120), after(168, 112);  // the object moves on its own
  const cv::Mat a = View(scene, Shift(0, 0), size, &before);
  const cv::Mat b = View(scene, Shift(-5, 3), size, &after);
  MotionOptions options;
  options.scale = 1.f;
  const std::vector<MovingBlob> blobs = MovingBlobs(a, b, options);
  ASSERT_FALSE(blobs.empty());
  // The object left its old place (now background, seen where the camera moved it) and is at its
  // new one: the two differences are 18 px apart, and the strongest blobs are at them.
  const cv::Point2f now(after.x + 5.5f, after.y + 5.5f);
  const cv::Point2f was(before.x - 5.f + 5.5f, before.y + 3.f + 5.5f);
  bool found_now = false;
  for (size_t i = 0; i < std::min<size_t>(2, blobs.size()); ++i) {
    const float d_now = std::hypot(blobs[i].center.x - now.x, blobs[i].center.y - now.y);
    const float d_was = std::hypot(blobs[i].center.x - was.x, blobs[i].center.y - was.y);
    EXPECT_LT(std::min(d_now, d_was), 3.f) << "blob " << i << " at " << blobs[i].center;
    found_now = found_now || d_now < 3.f;
    EXPECT_GT(blobs[i].area, 50.f);
    EXPECT_LT(blobs[i].area, 400.f);
  }
  EXPECT_TRUE(found_now);
  // Nothing else moved.
  for (size_t i = 2; i < blobs.size(); ++i) {
    EXPECT_LT(blobs[i].strength, 0.1f * blobs[0].strength)
        << "blob " << i << " at " << blobs[i].center;
  }
}

TEST(MovingBlobsTest, RotationAndZoomAreCompensatedAtHalfResolution) {
  const cv::Mat scene = Texture({700, 500}, 3);
  const cv::Size size(640, 480);
  // 2 degrees of roll and 3 % zoom about the image center between the frames.
  const cv::Mat second = cv::getRotationMatrix2D(cv::Point2f(320.f, 240.f), 2.0, 1.03);
  const cv::Point at(400, 300);
  const cv::Mat a = View(scene, Shift(0, 0), size, nullptr);
  cv::Mat b = View(scene, second, size, nullptr);
  b(cv::Rect(at, cv::Size(12, 12))).setTo(cv::Scalar(5));  // appears on the second frame only
  MotionOptions options;  // the tracker's: the analysis at half size
  const cv::Mat pa = AnalysisImage(a, options.scale), pb = AnalysisImage(b, options.scale);
  ASSERT_EQ(pa.size(), cv::Size(320, 240));
  const std::vector<MovingBlob> blobs = MovingBlobs(pa, pb, options);
  ASSERT_FALSE(blobs.empty());
  // Frame px: the center of the object's pixels, 405.5 - 0.5 in the analysis image's mapping.
  EXPECT_NEAR(blobs[0].center.x, at.x + 5.5f, 2.f);
  EXPECT_NEAR(blobs[0].center.y, at.y + 5.5f, 2.f);
  EXPECT_NEAR(blobs[0].box.x + 0.5f * blobs[0].box.width, at.x + 6.f, 4.f);
  for (size_t i = 1; i < blobs.size(); ++i) {
    EXPECT_LT(blobs[i].strength, 0.1f * blobs[0].strength)
        << "blob " << i << " at " << blobs[i].center;
  }
}

TEST(MovingBlobsTest, NoTextureNoGuess) {
  const cv::Mat flat(240, 320, CV_8UC1, cv::Scalar(128));
  cv::Mat other = flat.clone();
  other(cv::Rect(100, 100, 12, 12)).setTo(cv::Scalar(10));
  cv::Mat h = cv::Mat::eye(3, 3, CV_64F);
  EXPECT_TRUE(MovingBlobs(flat, other, MotionOptions{}, &h).empty());
  EXPECT_TRUE(h.empty());
  // Mismatched sizes or types are not compared.
  const cv::Mat texture = Texture({320, 240}, 4);
  EXPECT_TRUE(
      MovingBlobs(texture, texture(cv::Rect(0, 0, 300, 240)).clone(), MotionOptions{}).empty());
  cv::Mat as_float;
  texture.convertTo(as_float, CV_32F);
  EXPECT_TRUE(MovingBlobs(texture, as_float, MotionOptions{}).empty());
}

TEST(MovingBlobsTest, AFrameThatDiffersEverywhereGivesNoBlobs) {
  const cv::Mat scene = Texture({420, 300}, 7);
  const cv::Size size(400, 280);
  const cv::Point object(150, 120);
  const cv::Mat a = View(scene, Shift(0, 0), size, nullptr);
  cv::Mat b = View(scene, Shift(-3, 0), size, &object);
  MotionOptions options;
  options.scale = 1.f;
  EXPECT_FALSE(MovingBlobs(a, b, options).empty());
  // The same frame in a flash (40 gray levels brighter): everything differs, and nothing there
  // can be told moving (strong sensor noise, a shake the homography missed do the same).
  cv::Mat flash;
  cv::add(b, cv::Scalar(40), flash);
  cv::Mat h;
  EXPECT_TRUE(MovingBlobs(a, flash, options, &h).empty());
  EXPECT_FALSE(h.empty()) << "the background's motion is still found";
  options.max_moving_fraction = 1.f;
  EXPECT_FALSE(MovingBlobs(a, flash, options).empty()) << "the rule, not the flash, left none";
}

TEST(AnalysisImageTest, GrayOfEveryFrameKindAtTheRequestedSize) {
  cv::Mat bgr(100, 160, CV_8UC3, cv::Scalar(10, 20, 200));
  const cv::Mat g = AnalysisImage(bgr, 0.5f);
  EXPECT_EQ(g.type(), CV_8UC1);
  EXPECT_EQ(g.size(), cv::Size(80, 50));
  // BT.601 luma of (B, G, R) = (10, 20, 200): 0.114 x 10 + 0.587 x 20 + 0.299 x 200 = 72.7.
  EXPECT_NEAR(g.at<uchar>(10, 10), 73, 1);
  // 16-bit thermal: stretched from its own range.
  cv::Mat thermal(100, 160, CV_16UC1, cv::Scalar(3000));
  thermal(cv::Rect(0, 0, 80, 100)).setTo(cv::Scalar(5000));
  const cv::Mat t = AnalysisImage(thermal, 1.f);
  EXPECT_EQ(t.type(), CV_8UC1);
  EXPECT_EQ(t.at<uchar>(50, 10), 255);
  EXPECT_EQ(t.at<uchar>(50, 150), 0);
}

TEST(MotionDetectorTest, ComparesConsecutiveFramesOfOneSize) {
  const cv::Mat scene = Texture({420, 300}, 5);
  const cv::Size size(400, 280);
  const cv::Point p0(100, 100), p1(115, 100), p2(130, 100);
  MotionOptions options;
  options.scale = 1.f;
  MotionDetector detector(options);
  EXPECT_FALSE(detector.has_previous());
  EXPECT_TRUE(detector.Step(View(scene, Shift(0, 0), size, &p0)).empty());  // nothing to compare
  EXPECT_TRUE(detector.has_previous());
  EXPECT_FALSE(detector.Step(View(scene, Shift(-3, 0), size, &p1)).empty());
  // A frame of another size starts over.
  cv::Mat larger;
  cv::resize(View(scene, Shift(-6, 0), size, &p2), larger, cv::Size(480, 336));
  EXPECT_TRUE(detector.Step(larger).empty());
  detector.Reset();
  EXPECT_FALSE(detector.has_previous());
  detector.Remember(View(scene, Shift(0, 0), size, &p0));
  EXPECT_FALSE(detector.Step(View(scene, Shift(-3, 0), size, &p1)).empty());
}

TEST(MotionDetectorTest, GivesTheBackgroundMotionInFramePixels) {
  const cv::Mat scene = Texture({860, 620}, 6);
  const cv::Size size(800, 560);
  MotionOptions options;  // analysis at half size
  MotionDetector detector(options);
  detector.Step(View(scene, Shift(0, 0), size, nullptr));
  EXPECT_TRUE(detector.homography().empty());  // nothing compared yet
  // The camera pans: the image content moves by (-12, 6) frame px, (-6, 3) analysis px.
  detector.Step(View(scene, Shift(-12, 6), size, nullptr));
  const cv::Mat& h = detector.homography();
  ASSERT_FALSE(h.empty());
  const cv::Point2f p = Transform(h, {400.f, 280.f});
  EXPECT_NEAR(p.x, 388.f, 0.8f);
  EXPECT_NEAR(p.y, 286.f, 0.8f);
  EXPECT_NEAR(Transform(h, {40.f, 500.f}).x, 28.f, 0.8f);
  detector.Reset();
  EXPECT_TRUE(detector.homography().empty());
}

TEST(TransformTest, AppliesAHomographyOrNone) {
  const cv::Mat h = (cv::Mat_<double>(3, 3) << 2, 0, 10, 0, 1, -5, 0, 0, 1);
  const cv::Point2f p = Transform(h, {3.f, 4.f});
  EXPECT_FLOAT_EQ(p.x, 16.f);
  EXPECT_FLOAT_EQ(p.y, -1.f);
  // Projective: divided by w = 0.5 x + 1.
  const cv::Mat g = (cv::Mat_<double>(3, 3) << 1, 0, 0, 0, 1, 0, 0.5, 0, 1);
  EXPECT_FLOAT_EQ(Transform(g, {2.f, 6.f}).y, 3.f);
  EXPECT_EQ(Transform(cv::Mat(), {7.f, 8.f}), cv::Point2f(7.f, 8.f));
}

MovingBlob Blob(cv::Point2f c, float half, float strength) {
  MovingBlob b;
  b.center = c;
  b.box = {c.x - half, c.y - half, 2.f * half, 2.f * half};
  b.area = 4.f * half * half;
  b.strength = strength;
  return b;
}

cv::Mat Translation(double dx, double dy) {
  return (cv::Mat_<double>(3, 3) << 1, 0, dx, 0, 1, dy, 0, 0, 1);
}

// An object moving 4 px a step to the right while the camera pans the image 20 px a step to the
// left: beyond the gate (10 px) in image terms, within it once the background's motion is
// carried along. Its two blobs (front and back) are one track.
TEST(MovingTracksTest, FollowsAnObjectThroughTheCameraMotion) {
  MovingTracks tracks;
  cv::Point2f object(200.f, 100.f);
  const float gate = 10.f;
  tracks.Step({Blob(object, 3.f, 100.f)}, cv::Mat(), gate);
  ASSERT_EQ(tracks.tracks().size(), 1u);
  const int id = tracks.tracks()[0].id;
  EXPECT_EQ(tracks.tracks()[0].first_step, 1);
  for (int step = 2; step <= 6; ++step) {
    object += cv::Point2f(-20.f + 4.f, 0.f);
    tracks.Step({Blob(object + cv::Point2f(-4.f, 0.f), 3.f, 60.f),
                 Blob(object + cv::Point2f(4.f, 0.f), 3.f, 60.f)},
                Translation(-20, 0), gate);
    ASSERT_EQ(tracks.tracks().size(), 1u) << "step " << step;
    const MovingTrack& t = tracks.tracks()[0];
    EXPECT_EQ(t.id, id);
    EXPECT_EQ(t.hits, step);
    EXPECT_EQ(t.misses, 0);
    EXPECT_NEAR(t.center.x, object.x, 1e-3f);
    EXPECT_NEAR(t.box.width, 14.f, 1e-3f);  // both blobs: 8 px apart, 6 px wide each
    EXPECT_FLOAT_EQ(t.strength, 120.f);
    EXPECT_NEAR(t.velocity.x, 4.f, 1e-3f) << "its own motion, without the camera's";
    EXPECT_EQ(t.first_center, cv::Point2f(200.f, 100.f));
  }
  EXPECT_EQ(tracks.steps(), 6);
  // Without the homography the same blobs would start a new track every step.
  MovingTracks plain;
  cv::Point2f p(200.f, 100.f);
  for (int step = 1; step <= 3; ++step, p.x -= 16.f)
    plain.Step({Blob(p, 3.f, 100.f)}, cv::Mat(), gate);
  EXPECT_EQ(plain.tracks().size(), 3u);
  EXPECT_EQ(plain.tracks()[0].hits, 1);
}

TEST(MovingTracksTest, NewTracksMissesAndOrder) {
  MovingTracks tracks(/*max_misses=*/2);
  const float gate = 10.f;
  tracks.Step({Blob({50.f, 50.f}, 2.f, 10.f), Blob({300.f, 50.f}, 2.f, 50.f)}, cv::Mat(), gate);
  ASSERT_EQ(tracks.tracks().size(), 2u);
  EXPECT_FLOAT_EQ(tracks.tracks()[0].strength, 50.f) << "strongest first";
  const int weak = tracks.tracks()[1].id;
  // The strong one is not seen for 3 steps: kept with misses 1 and 2 (after the seen ones),
  // dropped on the third.
  for (int miss = 1; miss <= 3; ++miss) {
    tracks.Step({Blob({50.f, 50.f}, 2.f, 10.f)}, cv::Mat(), gate);
    ASSERT_EQ(tracks.tracks().size(), miss <= 2 ? 2u : 1u) << "miss " << miss;
    EXPECT_EQ(tracks.tracks()[0].id, weak);
    EXPECT_EQ(tracks.tracks()[0].misses, 0);
    if (miss <= 2) {
      EXPECT_EQ(tracks.tracks()[1].misses, miss);
    }
  }
  EXPECT_EQ(tracks.tracks()[0].hits, 4);
  // Two new blobs within the gate of each other start one track; a third beyond it, another.
  tracks.Step({Blob({50.f, 50.f}, 2.f, 10.f), Blob({200.f, 200.f}, 2.f, 30.f),
               Blob({206.f, 200.f}, 2.f, 10.f), Blob({240.f, 200.f}, 2.f, 5.f)},
              cv::Mat(), gate);
  ASSERT_EQ(tracks.tracks().size(), 3u);
  EXPECT_FLOAT_EQ(tracks.tracks()[0].strength, 40.f);
  EXPECT_NEAR(tracks.tracks()[0].center.x, 201.5f, 1e-3f);  // strength-weighted
  EXPECT_EQ(tracks.tracks()[0].first_step, 5);
  tracks.Reset();
  EXPECT_TRUE(tracks.tracks().empty());
  EXPECT_EQ(tracks.steps(), 0);
}

}  // namespace
}  // namespace wingman::motion
