// A smooth random texture for the kernel tests, 8-bit (gray by default, or BGR).
#ifndef WINGMAN_TESTS_KERNELS_TEXTURE_H_
#define WINGMAN_TESTS_KERNELS_TEXTURE_H_

#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "kernels/opencv_interop.h"

namespace wingman::testing {

inline cv::Mat Texture(int w, int h, std::uint64_t seed, int type = CV_8UC1) {
  cv::Mat f(h, w, CV_32FC(CV_MAT_CN(type)));
  cv::RNG rng(seed);
  rng.fill(f, cv::RNG::NORMAL, 128.0, 60.0);
  cv::GaussianBlur(f, f, {0, 0}, 2.0);
  cv::normalize(f, f, 0, 255, cv::NORM_MINMAX);
  cv::Mat out;
  f.convertTo(out, type);
  return out;
}

}  // namespace wingman::testing

#endif  // WINGMAN_TESTS_KERNELS_TEXTURE_H_
