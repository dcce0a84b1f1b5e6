// Parity of the Vulkan batched FFT (kernels/vulkan/fft_vulkan.h, shaders/fft.comp) with cv::dft
// on seeded random data: every 2,3,5-smooth 1-D length up to max_length(), 2-D grids of the
// tracker's sizes and odd shapes, batches, both directions, round trips in one submission, a
// nonzero offset, hand-computed transforms, and the rejection of unsupported sizes and buffers.
// Runs with the validation layer and asserts that it reported no error.
//
// Tolerance: max |gpu - ref| / max(1, max |ref|) over all components, ref = cv::dft in double
// precision of the same float input. kTolerance = 1e-6, about 8 float epsilons: the measured
// worst over every case here is 3.6e-7 (lavapipe; 1024 x 6 and 128 x 128 at the top), and cv::dft
// in float precision is itself 1.4e-7 to 1.9e-7 off on such data. The round-off of a float FFT
// grows only like eps * sqrt(log n) relative to the spectrum's scale, which leaves room for
// devices that round differently (FMA contraction); only lavapipe has been measured.
#include "kernels/vulkan/fft_vulkan.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/status.h"
#include "tests/vulkan/vulkan_test_util.h"

namespace wingman::kernels::vulkan {
namespace {

constexpr double kTolerance = 1e-6;

bool IsSmooth(std::uint32_t n) {
  if (n == 0) return false;
  for (std::uint32_t p : {2u, 3u, 5u}) {
    while (n % p == 0) n /= p;
  }
  return n == 1;
}

// `count` complex values, components uniform in [-1, 1], interleaved.
std::vector<float> RandomComplex(std::size_t count, std::mt19937* rng) {
  std::uniform_real_distribution<float> dist(-1.f, 1.f);
  std::vector<float> v(2 * count);
  for (float& x : v) x = dist(*rng);
  return v;
}

// cv::dft in double precision of `batch` complex images of rows x cols (rows == 1 with
// `lines_1d` > 0: that many independent 1-D lines of cols points, DFT_ROWS).
std::vector<double> Reference(const std::vector<float>& x, int rows, int cols, int batch,
                              bool inverse, bool lines_1d = false) {
  const int flags = (inverse ? cv::DFT_INVERSE | cv::DFT_SCALE : 0) | cv::DFT_COMPLEX_OUTPUT |
                    (lines_1d ? cv::DFT_ROWS : 0);
  std::vector<double> out(x.size());
  const int images = lines_1d ? 1 : batch;
  const int image_rows = lines_1d ? batch : rows;
  const std::size_t floats = static_cast<std::size_t>(image_rows) * cols * 2;
  for (int b = 0; b < images; ++b) {
    cv::Mat in(image_rows, cols, CV_32FC2, const_cast<float*>(x.data()) + b * floats);
    cv::Mat in64, spectrum;
    in.convertTo(in64, CV_64FC2);
    cv::dft(in64, spectrum, flags);
    std::memcpy(out.data() + b * floats, spectrum.ptr<double>(), floats * sizeof(double));
  }
  return out;
}

// max |got - want| / max(1, max |want|), over components.
double Error(const float* got, const std::vector<double>& want) {
  double max_diff = 0.0, max_ref = 0.0;
  for (std::size_t i = 0; i < want.size(); ++i) {
    max_diff = std::max(max_diff, std::abs(static_cast<double>(got[i]) - want[i]));
    max_ref = std::max(max_ref, std::abs(want[i]));
  }
  return max_diff / std::max(1.0, max_ref);
}

class FftTest : public VulkanTest {
 protected:
  void SetUp() override {
    VulkanTest::SetUp();
    if (IsSkipped() || context_ == nullptr) return;
    auto kernels = FftKernels::Create(*context_);
    ASSERT_TRUE(kernels.ok()) << kernels.status();
    kernels_ = *std::move(kernels);
    auto recorder = Recorder::Create(*context_);
    ASSERT_TRUE(recorder.ok()) << recorder.status();
    recorder_ = *std::move(recorder);
  }

  // Uploads x at complex offset `offset` of a fresh buffer, records `record`, submits, and
  // returns the buffer.
  template <typename Record>
  Buffer Run(const std::vector<float>& x, std::size_t offset, Record record) {
    Buffer buffer = MakeBuffer((offset * 2 + x.size()) * sizeof(float));
    std::memcpy(static_cast<float*>(buffer.data()) + offset * 2, x.data(),
                x.size() * sizeof(float));
    const Status recorded = record(buffer);
    EXPECT_TRUE(recorded.ok()) << recorded;
    const Status submitted = recorder_->Submit();
    EXPECT_TRUE(submitted.ok()) << submitted;
    return buffer;
  }

  // Error of a batched 2-D transform against cv::dft.
  double Error2D(int rows, int cols, int batch, bool inverse, std::uint32_t seed) {
    std::mt19937 rng(seed);
    const std::vector<float> x = RandomComplex(std::size_t{1} * rows * cols * batch, &rng);
    const Buffer out = Run(x, 0, [&](const Buffer& b) {
      return kernels_->Record2D(recorder_.get(), b, rows, cols, batch, inverse);
    });
    return Error(static_cast<const float*>(out.data()), Reference(x, rows, cols, batch, inverse));
  }

  // Error of `lines` 1-D transforms of n points against cv::dft.
  double Error1D(int n, int lines, bool inverse, std::uint32_t seed) {
    std::mt19937 rng(seed);
    const std::vector<float> x = RandomComplex(std::size_t{1} * n * lines, &rng);
    const Buffer out = Run(x, 0, [&](const Buffer& b) {
      return kernels_->Record1D(recorder_.get(), b, n, lines, inverse);
    });
    return Error(static_cast<const float*>(out.data()), Reference(x, 1, n, lines, inverse, true));
  }

  std::unique_ptr<FftKernels> kernels_;
  std::unique_ptr<Recorder> recorder_;
};

TEST_F(FftTest, MaxLengthFollowsTheSharedMemoryLimit) {
  const std::uint32_t limit = context_->limits().maxComputeSharedMemorySize;
  EXPECT_EQ(kernels_->max_length(), std::min<std::uint32_t>(1024, limit / 16));
  EXPECT_TRUE(kernels_->Supports(kernels_->max_length()));
  std::cout << context_->device_name() << ": " << limit << " B of shared memory, max_length "
            << kernels_->max_length() << "\n";
}

TEST_F(FftTest, SupportsExactlyTheSmoothLengths) {
  for (std::uint32_t n = 0; n <= kernels_->max_length() + 64; ++n) {
    EXPECT_EQ(kernels_->Supports(n), IsSmooth(n) && n <= kernels_->max_length()) << n;
  }
  for (std::uint32_t n : {0u, 7u, 11u, 13u, 14u, 33u, 49u, 1001u}) {
    EXPECT_FALSE(kernels_->Supports(n));
  }
}

// Small transforms worked out by hand.
TEST_F(FftTest, MatchesHandComputedTransforms) {
  struct Case {
    std::vector<float> x, want;
  };
  const float h = std::sqrt(3.f) / 2.f;  // sin(pi / 3)
  const float r = std::sqrt(0.5f);       // sin(pi / 4)
  const std::vector<Case> cases = {
      {{5, -2}, {5, -2}},                               // n = 1: the identity
      {{1, 2, 3, -1}, {4, 1, -2, 3}},                   // n = 2: sum and difference
      {{1, 0, 2, 0, 3, 0}, {6, 0, -1.5, h, -1.5, -h}},  // n = 3: 1, 2, 3
      // n = 4: 1, 2, 3, 4 -> 10, -2 + 2i, -2, -2 - 2i
      {{1, 0, 2, 0, 3, 0, 4, 0}, {10, 0, -2, 2, -2, 0, -2, -2}},
      // n = 4: i delta_1 -> i w^k, w = -i: i, 1, -i, -1
      {{0, 0, 0, 1, 0, 0, 0, 0}, {0, 1, 1, 0, 0, -1, -1, 0}},
      // n = 5: delta_1 -> exp(-2 pi i k / 5)
      {{0, 0, 1, 0, 0, 0, 0, 0, 0, 0},
       {1, 0, 0.309016994f, -0.951056516f, -0.809016994f, -0.587785252f, -0.809016994f,
        0.587785252f, 0.309016994f, 0.951056516f}},
      // n = 6: 1, 1, 1, 1, 1, 1 -> 6 delta_0
      {{1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0}, {6, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}},
      // n = 8: delta_1 -> exp(-2 pi i k / 8)
      {{0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
       {1, 0, r, -r, 0, -1, -r, -r, -1, 0, -r, r, 0, 1, r, r}},
  };
  for (const Case& c : cases) {
    const std::uint32_t n = static_cast<std::uint32_t>(c.x.size() / 2);
    const Buffer forward = Run(c.x, 0, [&](const Buffer& b) {
      return kernels_->Record1D(recorder_.get(), b, n, 1, false);
    });
    const Buffer inverse = Run(c.want, 0, [&](const Buffer& b) {
      return kernels_->Record1D(recorder_.get(), b, n, 1, true);
    });
    for (std::size_t i = 0; i < c.x.size(); ++i) {
      EXPECT_NEAR(forward.as<float>()[i], c.want[i], 1e-6) << "n " << n << " component " << i;
      EXPECT_NEAR(inverse.as<float>()[i], c.x[i], 1e-6) << "n " << n << " component " << i;
    }
  }
  // 2 x 2: [[1, 2], [3, 4]] -> [[10, -2], [-4, 0]].
  const Buffer grid = Run({1, 0, 2, 0, 3, 0, 4, 0}, 0, [&](const Buffer& b) {
    return kernels_->Record2D(recorder_.get(), b, 2, 2, 1, false);
  });
  const std::vector<float> want = {10, 0, -2, 0, -4, 0, 0, 0};
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(grid.as<float>()[i], want[i], 1e-6);
}

// Every supported length, forward and inverse, with 1, 7 or 33 lines.
TEST_F(FftTest, EverySmoothLengthMatchesCvDft) {
  const int batches[] = {1, 7, 33};
  double worst = 0.0;
  int worst_n = 0, count = 0;
  for (std::uint32_t n = 1; n <= kernels_->max_length(); ++n) {
    if (!IsSmooth(n)) continue;
    const int lines = batches[count++ % 3];
    for (bool inverse : {false, true}) {
      const double e = Error1D(static_cast<int>(n), lines, inverse, 1000 + n);
      EXPECT_LT(e, kTolerance) << "n " << n << " x " << lines << (inverse ? " inverse" : "");
      if (e > worst) {
        worst = e;
        worst_n = static_cast<int>(n);
      }
    }
  }
  EXPECT_EQ(count, 87);  // the 2,3,5-smooth numbers up to 1024
  std::cout << "1-D: worst error " << worst << " at n = " << worst_n << "\n";
}

TEST_F(FftTest, LargeLengthsInBatches) {
  for (int n : {512, 625, 729, 768, 972, 1000, 1024}) {
    if (!kernels_->Supports(n)) continue;
    for (bool inverse : {false, true}) {
      EXPECT_LT(Error1D(n, 33, inverse, 7 * n), kTolerance) << n << (inverse ? " inverse" : "");
    }
  }
}

struct Grid {
  int rows, cols;
};

void PrintTo(const Grid& g, std::ostream* os) { *os << g.rows << "x" << g.cols; }

class Fft2DTest : public FftTest, public ::testing::WithParamInterface<Grid> {};

TEST_P(Fft2DTest, MatchesCvDftInBatches) {
  const Grid g = GetParam();
  double worst = 0.0;
  for (int batch : {1, 7, 33}) {
    for (bool inverse : {false, true}) {
      const double e = Error2D(g.rows, g.cols, batch, inverse, g.rows * 1000 + g.cols + batch);
      EXPECT_LT(e, kTolerance) << "batch " << batch << (inverse ? " inverse" : "");
      worst = std::max(worst, e);
    }
  }
  std::cout << g.rows << "x" << g.cols << ": worst error " << worst << "\n";
}

INSTANTIATE_TEST_SUITE_P(Grids, Fft2DTest,
                         ::testing::Values(Grid{32, 32}, Grid{36, 40}, Grid{40, 36}, Grid{45, 48},
                                           Grid{64, 64}, Grid{50, 75}, Grid{128, 128}, Grid{1, 64},
                                           Grid{1, 45}, Grid{1, 1000}, Grid{64, 1}, Grid{45, 1},
                                           Grid{1000, 1}, Grid{1, 1}, Grid{2, 3}, Grid{8, 1024},
                                           Grid{1024, 6}));

// The real use: 32 channels of several patches in one call.
TEST_F(FftTest, ThirtyTwoChannelsOfSeveralPatches) {
  EXPECT_LT(Error2D(32, 32, 32 * 5, false, 5), kTolerance);
  EXPECT_LT(Error2D(64, 64, 32 * 3, true, 6), kTolerance);
}

// Forward then inverse in one submission (the Recorder puts a barrier between dependent
// dispatches) gives the input back.
TEST_F(FftTest, RoundTripReturnsTheInput) {
  for (const Grid& g : {Grid{36, 40}, Grid{128, 128}, Grid{1, 75}, Grid{75, 1}}) {
    std::mt19937 rng(g.rows + g.cols);
    const int batch = 7;
    const std::vector<float> x = RandomComplex(std::size_t{1} * g.rows * g.cols * batch, &rng);
    const Buffer out = Run(x, 0, [&](const Buffer& b) {
      Status s = kernels_->Record2D(recorder_.get(), b, g.rows, g.cols, batch, false);
      if (!s.ok()) return s;
      return kernels_->Record2D(recorder_.get(), b, g.rows, g.cols, batch, true);
    });
    const int passes = (g.rows > 1) + (g.cols > 1);
    EXPECT_EQ(recorder_->last_dispatch_count(), 2 * passes);
    EXPECT_EQ(recorder_->last_barrier_count(), 2 * passes - 1);
    const std::vector<double> want(x.begin(), x.end());
    EXPECT_LT(Error(out.as<float>().data(), want), kTolerance) << g.rows << "x" << g.cols;
  }
  // 1-D: 33 lines of 1000.
  std::mt19937 rng(3);
  const std::vector<float> x = RandomComplex(33 * 1000, &rng);
  const Buffer out = Run(x, 0, [&](const Buffer& b) {
    Status s = kernels_->Record1D(recorder_.get(), b, 1000, 33, false);
    if (!s.ok()) return s;
    return kernels_->Record1D(recorder_.get(), b, 1000, 33, true);
  });
  EXPECT_LT(Error(out.as<float>().data(), std::vector<double>(x.begin(), x.end())), kTolerance);
}

// Data at a nonzero offset is transformed; the values around it stay bit-identical.
TEST_F(FftTest, TransformsAtAnOffsetAndTouchesNothingElse) {
  constexpr std::size_t kOffset = 123, kTail = 77;
  std::mt19937 rng(11);
  for (bool two_d : {true, false}) {
    const int rows = two_d ? 36 : 1, cols = 40, batch = 7;
    const std::size_t count = std::size_t{1} * rows * cols * batch;
    const std::vector<float> x = RandomComplex(count, &rng);
    std::vector<float> padded = RandomComplex(kOffset + count + kTail, &rng);
    std::copy(x.begin(), x.end(), padded.begin() + 2 * kOffset);
    const Buffer out = Run(padded, 0, [&](const Buffer& b) {
      return two_d ? kernels_->Record2D(recorder_.get(), b, rows, cols, batch, false, kOffset)
                   : kernels_->Record1D(recorder_.get(), b, cols, batch, false, kOffset);
    });
    const float* got = out.as<float>().data();
    EXPECT_LT(Error(got + 2 * kOffset, Reference(x, rows, cols, batch, false, !two_d)), kTolerance);
    EXPECT_EQ(0, std::memcmp(got, padded.data(), 2 * kOffset * sizeof(float)));
    EXPECT_EQ(0, std::memcmp(got + 2 * (kOffset + count), padded.data() + 2 * (kOffset + count),
                             2 * kTail * sizeof(float)));
  }
}

TEST_F(FftTest, RejectsUnsupportedSizesAndSmallBuffers) {
  Buffer buffer = MakeBuffer(64 * 64 * 8);
  const std::uint32_t too_long = kernels_->max_length() + 1;
  auto invalid = [](const Status& s) { return s.code() == StatusCode::kInvalidArgument; };
  Recorder* r = recorder_.get();
  for (std::uint32_t n : {7u, 11u, 0u, 14u, too_long, 2 * kernels_->max_length()}) {
    EXPECT_FALSE(kernels_->Supports(n)) << n;
    EXPECT_TRUE(invalid(kernels_->Record1D(r, buffer, n, 1, false))) << n;
    EXPECT_TRUE(invalid(kernels_->Record2D(r, buffer, n, 4, 1, false))) << n;
    EXPECT_TRUE(invalid(kernels_->Record2D(r, buffer, 4, n, 1, true))) << n;
  }
  const Status seven = kernels_->Record1D(r, buffer, 7, 1, false);
  EXPECT_NE(std::string(seven.message()).find("7 points"), std::string::npos) << seven;
  EXPECT_TRUE(invalid(kernels_->Record1D(r, buffer, 64, 0, false)));         // no lines
  EXPECT_TRUE(invalid(kernels_->Record2D(r, buffer, 8, 8, 0, false)));       // no images
  EXPECT_TRUE(invalid(kernels_->Record1D(r, buffer, 64, 65, false)));        // one line too many
  EXPECT_TRUE(invalid(kernels_->Record2D(r, buffer, 64, 64, 2, false)));     // two images
  EXPECT_TRUE(invalid(kernels_->Record2D(r, buffer, 64, 64, 1, false, 1)));  // shifted out
  EXPECT_TRUE(invalid(kernels_->Record1D(r, buffer, 4, 1, false, ~std::uint64_t{0})));
  EXPECT_TRUE(invalid(kernels_->Record1D(nullptr, buffer, 4, 1, false)));
  const Buffer none;
  EXPECT_TRUE(invalid(kernels_->Record2D(r, none, 4, 4, 1, false)));
  // Nothing was recorded.
  ASSERT_TRUE(recorder_->Submit().ok());
  EXPECT_EQ(recorder_->last_dispatch_count(), 0);
  // The exact fit is accepted.
  EXPECT_TRUE(kernels_->Record2D(r, buffer, 64, 64, 1, false).ok());
  EXPECT_TRUE(kernels_->Record1D(r, buffer, 64, 63, false, 64).ok());
  ASSERT_TRUE(recorder_->Submit().ok());
  EXPECT_EQ(recorder_->last_dispatch_count(), 3);
}

// Two real images per complex transform (RecordUnpackPairs after Record2D of a + i b): the
// spectra of a and b equal cv::dft of each alone, at the FFT's tolerance and about as closely as
// the device's transform of each image alone, for the tracker's
// grid sizes and odd shapes (the mirrored frequency of row or column 0 is itself), a batch of
// pairs as the backend sends them (16 per patch), in one submission.
TEST_F(FftTest, PairsOfRealImagesMatchCvDftOfEach) {
  struct Case {
    int rows, cols, pairs;
  };
  for (const Case c : {Case{32, 32, 16}, Case{64, 64, 32}, Case{128, 128, 16}, Case{36, 40, 3},
                       Case{15, 6, 5}, Case{1, 8, 2}, Case{8, 1, 2}, Case{1, 1, 1}}) {
    const std::string what = std::to_string(c.rows) + "x" + std::to_string(c.cols) + " x " +
                             std::to_string(c.pairs) + " pairs";
    const std::size_t plane = static_cast<std::size_t>(c.rows) * c.cols;
    std::mt19937 rng(40 + c.rows * 7 + c.cols);
    std::uniform_real_distribution<float> dist(-1.f, 1.f);
    std::vector<float> packed(2 * plane * c.pairs);  // (a, b) interleaved: a + i b
    for (float& v : packed) v = dist(rng);
    Buffer spectra = MakeBuffer(4 * plane * c.pairs * sizeof(float));
    const Buffer in = Run(packed, 0, [&](const Buffer& b) {
      const Status fft = kernels_->Record2D(recorder_.get(), b, c.rows, c.cols, c.pairs, false);
      if (!fft.ok()) return fft;
      return kernels_->RecordUnpackPairs(recorder_.get(), b, spectra, c.rows, c.cols, c.pairs);
    });
    EXPECT_EQ(recorder_->last_dispatch_count(), (c.rows > 1) + (c.cols > 1) + 1) << what;
    // The reference: each real image alone, as complex input with imaginary part 0.
    std::vector<float> separate(4 * plane * c.pairs, 0.f);
    for (std::size_t p = 0; p < static_cast<std::size_t>(c.pairs); ++p) {
      for (std::size_t at = 0; at < plane; ++at) {
        separate[2 * ((2 * p) * plane + at)] = packed[2 * (p * plane + at)];
        separate[2 * ((2 * p + 1) * plane + at)] = packed[2 * (p * plane + at) + 1];
      }
    }
    const double error = Error(static_cast<const float*>(spectra.data()),
                               Reference(separate, c.rows, c.cols, 2 * c.pairs, false));
    EXPECT_LE(error, kTolerance) << what;
    // As accurate as transforming each image on its own (measured on lavapipe: 0.7-1.6x its
    // error, 1.1e-7 to 2.9e-7).
    const Buffer direct = Run(separate, 0, [&](const Buffer& b) {
      return kernels_->Record2D(recorder_.get(), b, c.rows, c.cols, 2 * c.pairs, false);
    });
    const double direct_error = Error(static_cast<const float*>(direct.data()),
                                      Reference(separate, c.rows, c.cols, 2 * c.pairs, false));
    EXPECT_LE(error, std::max(2.0 * direct_error, 1e-7)) << what << ": alone " << direct_error;
  }
}

TEST_F(FftTest, UnpackPairsRejectsBadArguments) {
  Buffer packed = MakeBuffer(8 * 8 * 2 * 8), spectra = MakeBuffer(8 * 8 * 4 * 8);
  auto invalid = [](const Status& s) { return s.code() == StatusCode::kInvalidArgument; };
  Recorder* r = recorder_.get();
  EXPECT_TRUE(invalid(kernels_->RecordUnpackPairs(nullptr, packed, spectra, 8, 8, 2)));
  EXPECT_TRUE(invalid(kernels_->RecordUnpackPairs(r, packed, spectra, 0, 8, 2)));
  EXPECT_TRUE(invalid(kernels_->RecordUnpackPairs(r, packed, spectra, 8, 8, 0)));
  EXPECT_TRUE(invalid(kernels_->RecordUnpackPairs(r, packed, packed, 8, 8, 1)));
  const Status small = kernels_->RecordUnpackPairs(r, packed, spectra, 8, 8, 3);
  EXPECT_TRUE(invalid(small));
  EXPECT_NE(std::string(small.message()).find("3 pairs of 8 x 8"), std::string::npos) << small;
  EXPECT_TRUE(invalid(kernels_->RecordUnpackPairs(r, spectra, packed, 8, 8, 2)));  // out too small
  ASSERT_TRUE(recorder_->Submit().ok());
  EXPECT_EQ(recorder_->last_dispatch_count(), 0);
  EXPECT_TRUE(kernels_->RecordUnpackPairs(r, packed, spectra, 8, 8, 2).ok());  // the exact fit
  ASSERT_TRUE(recorder_->Submit().ok());
  EXPECT_EQ(recorder_->last_dispatch_count(), 1);
}

}  // namespace
}  // namespace wingman::kernels::vulkan
