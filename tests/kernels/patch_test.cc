// Patch sampling: region extraction with decimation, bilinear resampling, border replication,
// colour conversion and histogram bins, against hand-computed values.
#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "kernels/cpu/patch_cpu.h"
#include "tests/kernels/cv_kernels.h"

namespace wingman::kernels::cpu {
namespace {

// Frame with value 2x + 3y (exactly representable), 8-bit.
cv::Mat RampFrame(int w, int h) {
  cv::Mat f(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) f.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(2 * x + 3 * y);
  }
  return f;
}

TEST(ExtractRegionTest, GrayConversionOfEachFrameType) {
  cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(10, 20, 30));
  SourceRegion r;
  ExtractRegion(bgr, {0, 0, 4, 4}, 1, false, &r);
  EXPECT_NEAR(r.gray.at(1, 1), 0.114f * 10 + 0.587f * 20 + 0.299f * 30, 1e-4f);
  EXPECT_TRUE(r.color.empty());
  ExtractRegion(bgr, {0, 0, 4, 4}, 1, true, &r);
  ASSERT_FALSE(r.color.empty());
  EXPECT_EQ(ColorOf(r).at<cv::Vec3f>(2, 2), cv::Vec3f(10, 20, 30));

  cv::Mat thermal(4, 4, CV_16UC1, cv::Scalar(256 * 100));
  ExtractRegion(thermal, {0, 0, 4, 4}, 1, true, &r);
  EXPECT_FLOAT_EQ(r.gray.at(0, 0), 100.f);
  EXPECT_TRUE(r.color.empty());  // no colour for single-channel frames
}

TEST(ExtractRegionTest, DecimationAveragesBlocks) {
  const cv::Mat f = RampFrame(16, 16);
  SourceRegion r;
  ExtractRegion(f, {4, 4, 8, 8}, 2, false, &r);
  ASSERT_EQ(r.gray.size(), Size(4, 4));
  // Region pixel (0, 0) averages frame pixels x in {4, 5}, y in {4, 5}: 2 * 4.5 + 3 * 4.5.
  EXPECT_FLOAT_EQ(r.gray.at(0, 0), 2 * 4.5f + 3 * 4.5f);
  EXPECT_FLOAT_EQ(r.gray.at(3, 1), 2 * 6.5f + 3 * 10.5f);
}

TEST(ExtractRegionTest, ReplicatesBorderOutsideFrame) {
  const cv::Mat f = RampFrame(8, 8);
  SourceRegion r;
  ExtractRegion(f, {-3, -2, 6, 5}, 1, false, &r);
  EXPECT_FLOAT_EQ(r.gray.at(0, 0), 0.f);                // clamped to pixel (0, 0)
  EXPECT_FLOAT_EQ(r.gray.at(4, 5), 2 * 2.f + 3 * 2.f);  // frame pixel (2, 2)
}

// Bilinear sampling of a linear ramp reproduces the ramp at sub-pixel positions.
TEST(SampleBilinearTest, ExactOnLinearRamp) {
  const cv::Mat f = RampFrame(64, 64);
  SourceRegion r;
  ExtractRegion(f, {0, 0, 64, 64}, 1, false, &r);
  const Window w{{30.25f, 20.5f}, {16.f, 8.f}};
  cv::Mat out;
  SampleBilinear(r, w, {8, 4}, {8, 4}, &out);
  // Output (u, v) samples X = cx + (u + .5 - 4) * 2, Y = cy + (v + .5 - 2) * 2; pixel i's
  // center is at i + 0.5, so the ramp value there is 2 (X - .5) + 3 (Y - .5).
  for (int v = 0; v < 4; ++v) {
    for (int u = 0; u < 8; ++u) {
      const float X = 30.25f + (u + 0.5f - 4.f) * 2.f;
      const float Y = 20.5f + (v + 0.5f - 2.f) * 2.f;
      EXPECT_NEAR(out.at<float>(v, u), 2 * (X - 0.5f) + 3 * (Y - 0.5f), 1e-3f) << u << "," << v;
    }
  }
}

// The samples do not depend on which region serves the window: regions of other extents and
// origins (aligned to k, as RegionCache makes them) give bit-identical patches, at k = 1 and 3.
TEST(SampleBilinearTest, AnyCoveringRegionGivesTheSameSamples) {
  cv::Mat frame(200, 300, CV_8UC1);
  cv::randu(frame, 0, 255);
  const Window window{{151.37f, 97.81f}, {47.3f, 33.9f}};
  for (int k : {1, 3}) {
    SourceRegion small, large;
    ExtractRegion(frame, {120, 75, 66, 48}, k, false, &small);
    ExtractRegion(frame, {-30, -15, 330, 230}, k, false, &large);
    cv::Mat a, b;
    SampleBilinear(small, window, {24, 16}, {24, 16}, &a);
    SampleBilinear(large, window, {24, 16}, {24, 16}, &b);
    EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << "k " << k;
    cv::Mat bins_a, bins_b;
    int na = 0, nb = 0;
    SampleBins(small, window, {24, 16}, 16, &bins_a, &na);
    SampleBins(large, window, {24, 16}, 16, &bins_b, &nb);
    EXPECT_EQ(cv::norm(bins_a, bins_b, cv::NORM_INF), 0.0) << "k " << k;
  }
}

TEST(SampleBilinearTest, WindowPastTheBorderReplicates) {
  cv::Mat f(10, 10, CV_8UC1, cv::Scalar(0));
  f.col(0).setTo(200);
  SourceRegion r;
  const Window w{{-20.f, 5.f}, {10.f, 10.f}};  // entirely left of the frame
  ExtractRegion(f, WindowFootprint(w, 1), 1, false, &r);
  cv::Mat out;
  SampleBilinear(r, w, {5, 5}, {5, 5}, &out);
  for (int v = 0; v < 5; ++v) {
    for (int u = 0; u < 5; ++u) EXPECT_FLOAT_EQ(out.at<float>(v, u), 200.f);
  }
}

TEST(SampleBinsTest, GrayAndColourBins) {
  cv::Mat gray(8, 8, CV_8UC1, cv::Scalar(200));
  SourceRegion r;
  ExtractRegion(gray, {0, 0, 8, 8}, 1, true, &r);
  cv::Mat bins;
  int n = 0;
  SampleBins(r, {{4.f, 4.f}, {8.f, 8.f}}, {4, 4}, 32, &bins, &n);
  EXPECT_EQ(n, 32);
  EXPECT_EQ(bins.at<std::uint16_t>(1, 1), 200 * 32 / 256);

  cv::Mat bgr(8, 8, CV_8UC3, cv::Scalar(255, 0, 130));
  ExtractRegion(bgr, {0, 0, 8, 8}, 1, true, &r);
  SampleBins(r, {{4.f, 4.f}, {8.f, 8.f}}, {4, 4}, 32, &bins, &n);
  EXPECT_EQ(n, 32 * 32 * 32);
  EXPECT_EQ(bins.at<std::uint16_t>(2, 3), (31 * 32 + 0) * 32 + 130 / 8);
}

TEST(DecimationTest, IntegerFactorOfDownsampling) {
  EXPECT_EQ(DecimationFor({100.f, 100.f}, {100, 100}), 1);
  EXPECT_EQ(DecimationFor({50.f, 50.f}, {100, 100}), 1);   // upsampling never decimates
  EXPECT_EQ(DecimationFor({399.f, 600.f}, {100, 100}), 3);  // the smaller factor, floored
}

// A BGR frame with texture everywhere (so that any misplaced pixel shows).
cv::Mat TexturedBgr(int w, int h) {
  cv::Mat f(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      f.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<std::uint8_t>((x * 7 + y * 3) % 251),
                                        static_cast<std::uint8_t>((x * x + y) % 253),
                                        static_cast<std::uint8_t>((x + y * y * 5) % 241));
    }
  }
  return f;
}

cv::Mat Sample(const SourceRegion& r, const Window& w, cv::Size out) {
  cv::Mat m;
  SampleBilinear(r, w, out, out, &m);
  return m;
}

std::vector<RegionCache::Need> Needs(const std::vector<cv::Rect>& rects, bool with_color) {
  std::vector<RegionCache::Need> out;
  for (const cv::Rect& r : rects) out.push_back({r, 1, with_color});
  return out;
}

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}
bool Identical(const Plane& a, const Plane& b) {
  return a.size() == b.size() && (a.empty() || Identical(MatOf(a), MatOf(b)));
}

TEST(ExtractRegionTest, ParallelRowsEqualSerial) {
  const cv::Mat f = TexturedBgr(300, 260);
  for (int k : {1, 2, 3}) {
    SourceRegion serial, parallel;
    ExtractRegion(f, {-7, -5, 290, 270}, k, true, &serial, false);
    ExtractRegion(f, {-7, -5, 290, 270}, k, true, &parallel, true);
    EXPECT_TRUE(Identical(serial.gray, parallel.gray)) << k;
    EXPECT_TRUE(Identical(serial.color, parallel.color)) << k;
  }
}

TEST(ExtractRegionTest, ReusesLargeEnoughStorage) {
  const cv::Mat f = TexturedBgr(64, 48);
  SourceRegion r;
  ExtractRegion(f, {0, 0, 64, 48}, 1, true, &r);
  const float* gray = r.gray.data();
  const float* color = r.color.data();
  ExtractRegion(f, {10, 5, 30, 20}, 1, true, &r);  // smaller: the same memory
  EXPECT_EQ(r.gray.data(), gray);
  EXPECT_EQ(r.color.data(), color);
  ASSERT_EQ(r.gray.size(), Size(30, 20));
  ASSERT_EQ(r.color.size(), Size(90, 20));
  SourceRegion fresh;
  ExtractRegion(f, {10, 5, 30, 20}, 1, true, &fresh);
  EXPECT_TRUE(Identical(r.gray, fresh.gray));
  EXPECT_TRUE(Identical(r.color, fresh.color));
}

TEST(RegionCacheTest, PaddingStaysInsideTheFrame) {
  const cv::Size frame(100, 80);
  // Inside the frame: padded by 15% of the larger side (6 px), clipped to the frame.
  EXPECT_EQ(RegionCache::PaddedRect({10, 10, 40, 30}, 1, frame), cv::Rect(4, 4, 52, 42));
  EXPECT_EQ(RegionCache::PaddedRect({2, 70, 40, 8}, 1, frame), cv::Rect(0, 64, 48, 16));
  // A need hanging out of the frame keeps its outside part (and no padding beyond it).
  EXPECT_EQ(RegionCache::PaddedRect({-20, 60, 40, 40}, 1, frame), cv::Rect(-20, 54, 46, 46));
  // Decimation: the origin aligned down to a multiple of k.
  EXPECT_EQ(RegionCache::PaddedRect({9, 9, 40, 30}, 4, frame), cv::Rect(0, 0, 65, 55));  // pad 4k
}

TEST(RegionCacheTest, ReusesItsMemoryFromFrameToFrame) {
  const cv::Mat f = TexturedBgr(200, 150);
  RegionCache cache;
  const cv::Rect need(40, 30, 60, 50);
  const float* first = nullptr;
  for (std::uint64_t id = 1; id <= 3; ++id) {
    const Frame frame = FrameOf(f, id);
    auto r = cache.Get(frame, need, 1, true);
    if (id == 1) {
      first = r->gray.data();
    } else {
      EXPECT_EQ(r->gray.data(), first) << "frame " << id << " extracted into fresh memory";
    }
    SourceRegion fresh;
    ExtractRegion(f, RegionCache::PaddedRect(need, 1, f.size()), 1, true, &fresh);
    EXPECT_TRUE(Identical(r->gray, fresh.gray));
    EXPECT_TRUE(Identical(r->color, fresh.color));
  }
}

TEST(RegionCacheTest, HeldRegionsAreNotOverwritten) {
  const cv::Mat a = TexturedBgr(120, 90);
  cv::Mat b;
  cv::flip(a, b, 1);
  RegionCache cache;
  const cv::Rect need(10, 10, 50, 40);
  auto held = cache.Get(FrameOf(a, 1), need, 1, false);
  const Plane copy = held->gray;
  auto next = cache.Get(FrameOf(b, 2), need, 1, false);  // a new frame while `held` is in use
  EXPECT_NE(next->gray.data(), held->gray.data());
  EXPECT_TRUE(Identical(held->gray, copy));
}

TEST(RegionCacheTest, SpreadBatchSharesOneWholeFrameRegion) {
  const cv::Mat f = TexturedBgr(320, 240);
  const Frame frame = FrameOf(f, 7);
  RegionCache cache;
  // A 3x3 block search over most of the frame, one block hanging out of it.
  std::vector<cv::Rect> needs;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) needs.push_back({-20 + 110 * c, -10 + 85 * r, 120, 90});
  }
  cache.Prepare(frame, Needs(needs, true));
  std::shared_ptr<const SourceRegion> first;
  for (const cv::Rect& need : needs) {
    auto r = cache.Get(frame, need, 1, true);
    EXPECT_TRUE(r->whole_frame);
    if (first == nullptr) first = r;
    EXPECT_EQ(r.get(), first.get());
    // Sampling through the whole frame gives what a region of the need's own gives, border
    // replication included, up to the float rounding of the positions (the regions' origins
    // differ); the nearest-neighbour bins exactly, away from pixel boundaries (step 6 px, every
    // position a quarter pixel off the grid).
    SourceRegion own;
    ExtractRegion(f, RegionCache::PaddedRect(need, 1, f.size()), 1, true, &own);
    const Window w{{need.x + 0.5f * need.width + 0.25f, need.y + 0.5f * need.height + 0.25f},
                   {120.f, 96.f}};
    EXPECT_LE(cv::norm(Sample(*r, w, {37, 29}), Sample(own, w, {37, 29}), cv::NORM_INF), 1e-3)
        << need;
    cv::Mat bins_whole, bins_own;
    int n1 = 0, n2 = 0;
    SampleBins(*r, w, {20, 16}, 16, &bins_whole, &n1);
    SampleBins(own, w, {20, 16}, 16, &bins_own, &n2);
    EXPECT_EQ(cv::countNonZero(bins_whole != bins_own), 0) << need;
  }
  // At another decimation the whole frame is not used.
  EXPECT_FALSE(cache.Get(frame, needs[4], 2, false)->whole_frame);
}

TEST(RegionCacheTest, OverlappingWindowsKeepTheirOwnRegion) {
  const cv::Mat f = TexturedBgr(320, 240);
  const Frame frame = FrameOf(f, 9);
  RegionCache cache;
  // A local search: several sizes around one place, together larger than half the frame.
  std::vector<cv::Rect> needs;
  for (int s : {150, 170, 190, 210}) needs.push_back({160 - s / 2, 120 - s / 2, s, s * 3 / 4});
  cache.Prepare(frame, Needs(needs, false));
  EXPECT_FALSE(cache.Get(frame, needs[0], 1, false)->whole_frame);
}

// RegionCaches: a frame keeps its cache across its steps whatever frames come between; a done
// frame's cache serves the next frame; frames in flight get caches of their own, at most
// kMaxCaches, after which the least recently used one is taken.
TEST(RegionCachesTest, OneCachePerFrameInFlight) {
  RegionCaches caches;
  const cv::Mat f = TexturedBgr(120, 90);
  RegionCache& a = caches.For(FrameOf(f, 11));
  RegionCache& b = caches.For(FrameOf(f, 12));  // another stream's frame, while 11 is in flight
  EXPECT_NE(&a, &b);
  EXPECT_EQ(&caches.For(FrameOf(f, 11)), &a);  // 11's next step finds its own cache
  EXPECT_EQ(&caches.For(FrameOf(f, 12)), &b);
  EXPECT_EQ(caches.size(), 2u);
  // One stream reporting its frames done keeps using one cache.
  caches.Done(11);
  EXPECT_EQ(&caches.For(FrameOf(f, 13)), &a);
  caches.Done(13);
  EXPECT_EQ(&caches.For(FrameOf(f, 14)), &a);
  EXPECT_EQ(caches.size(), 2u);
  // Frames never reported done: new caches up to the limit, then the least recently used.
  for (std::uint64_t id = 100; id < 98 + RegionCaches::kMaxCaches; ++id) caches.For(FrameOf(f, id));
  EXPECT_EQ(caches.size(), RegionCaches::kMaxCaches);
  EXPECT_EQ(&caches.For(FrameOf(f, 200)), &b);  // 12 was used least recently
}

}  // namespace
}  // namespace wingman::kernels::cpu
