// A generated test scene for the tracker tests: a smooth random texture target drawn at a
// sub-pixel position and scale over a smooth random background, with sensor noise, as CV_8UC1,
// CV_8UC3 or CV_16UC1 frames. Exact ground truth by construction.
#ifndef WINGMAN_TESTS_TRACKER_SCENE_H_
#define WINGMAN_TESTS_TRACKER_SCENE_H_

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace wingman::test_scene {

// A smooth random texture: uniform noise blurred with `sigma`, stretched to [lo, hi]. CV_32FC(ch).
inline cv::Mat SmoothTexture(cv::Size size, int channels, std::uint64_t seed, double sigma, float lo,
                      float hi) {
  cv::RNG rng(seed);
  cv::Mat m(size, CV_32FC(channels));
  rng.fill(m, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::GaussianBlur(m, m, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT);
  cv::normalize(m.reshape(1), m.reshape(1), lo, hi, cv::NORM_MINMAX);
  return m;
}

// Intersection over union of two boxes (0 for two empty boxes).
inline float IoU(const cv::Rect2f& a, const cv::Rect2f& b) {
  const float inter = (a & b).area();
  const float uni = a.area() + b.area() - inter;
  return uni > 0.f ? inter / uni : 0.f;
}

// The target's exact state in one frame.
struct TargetState {
  cv::Point2f center;  // frame px, box convention: center = top-left + size / 2
  float scale = 1.f;   // size relative to the base size
};

// A generated scene: the background stays, the target texture is drawn at a sub-pixel position
// and scale. Frames are CV_8UC1, CV_8UC3 or CV_16UC1 (thermal: 8-bit values * 40 + 2000).
class Scene {
 public:
  // `target_seed` (0: from `seed`) draws the target's texture alone: two scenes of one seed and
  // two target seeds share the background and differ in the target's look.
  Scene(cv::Size frame_size, cv::Size2f base_size, int type, std::uint64_t seed = 1,
        std::uint64_t target_seed = 0)
      : frame_size_(frame_size), base_size_(base_size), type_(type), seed_(seed) {
    const int ch = type == CV_8UC3 ? 3 : 1;
    background_ = SmoothTexture(frame_size, ch, seed * 7919 + 1, 4.0, 20.f, 235.f);
    const cv::Size tex(std::max(1, static_cast<int>(std::lround(base_size.width))),
                       std::max(1, static_cast<int>(std::lround(base_size.height))));
    // Blur relative to the target size so tiny targets still have texture.
    const double sigma = std::clamp(0.05 * std::min(tex.width, tex.height), 0.6, 2.5);
    target_ = SmoothTexture(tex, ch, (target_seed != 0 ? target_seed : seed) * 104729 + 2, sigma,
                            0.f, 255.f);
    ones_ = cv::Mat(target_.size(), CV_32FC1, cv::Scalar(1.f));
    cv::RNG rng(seed * 31 + 5);
    for (auto& n : noise_) {
      n.create(frame_size, background_.type());
      rng.fill(n, cv::RNG::NORMAL, 0.0, 1.5);
    }
  }

  cv::Rect2f Box(const TargetState& s) const {
    const cv::Size2f size = base_size_ * s.scale;
    return {s.center.x - 0.5f * size.width, s.center.y - 0.5f * size.height, size.width,
            size.height};
  }

  // Renders the frame with the target in state `s` (or without it), plus sensor noise (one of a
  // few fixed noise images, picked by `index`). One pass over the pixels, no big temporaries.
  cv::Mat Render(const TargetState& s, int index, bool draw_target = true) const {
    const cv::Rect2f box = Box(s);
    cv::Rect roi =
        cv::Rect(static_cast<int>(std::floor(box.x)) - 2, static_cast<int>(std::floor(box.y)) - 2,
                 static_cast<int>(std::ceil(box.width)) + 5,
                 static_cast<int>(std::ceil(box.height)) + 5) &
        cv::Rect(cv::Point(0, 0), frame_size_);
    if (!draw_target) roi = cv::Rect();
    if (!roi.empty()) {
      // Texture px u (centre u + 0.5) maps to frame x = box.x + (u + 0.5) * kx - 0.5.
      const float kx = box.width / target_.cols;
      const float ky = box.height / target_.rows;
      const cv::Matx23f m(kx, 0.f, box.x + 0.5f * kx - 0.5f - roi.x, 0.f, ky,
                          box.y + 0.5f * ky - 0.5f - roi.y);
      cv::warpAffine(target_, warped_, m, roi.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      cv::warpAffine(ones_, alpha_, m, roi.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                     cv::Scalar(0.f));
    }
    const cv::Mat& noise = noise_[static_cast<size_t>(index) % noise_.size()];
    const int ch = background_.channels();
    cv::Mat out(frame_size_, type_);
    for (int y = 0; y < frame_size_.height; ++y) {
      const float* bg = background_.ptr<float>(y);
      const float* nz = noise.ptr<float>(y);
      const bool in_rows = y >= roi.y && y < roi.y + roi.height;
      const float* tex = in_rows ? warped_.ptr<float>(y - roi.y) : nullptr;
      const float* al = in_rows ? alpha_.ptr<float>(y - roi.y) : nullptr;
      for (int x = 0; x < frame_size_.width; ++x) {
        const bool in = in_rows && x >= roi.x && x < roi.x + roi.width;
        const float a = in ? al[x - roi.x] : 0.f;
        for (int c = 0; c < ch; ++c) {
          const int i = x * ch + c;
          float v = bg[i];
          if (in) v += a * (tex[(x - roi.x) * ch + c] - v);
          v += nz[i];
          if (type_ == CV_16UC1) {
            out.ptr<std::uint16_t>(y)[i] = cv::saturate_cast<std::uint16_t>(v * 40.f + 2000.f);
          } else {
            out.ptr<std::uint8_t>(y)[i] = cv::saturate_cast<std::uint8_t>(v);
          }
        }
      }
    }
    return out;
  }

  cv::Size frame_size() const { return frame_size_; }

 private:
  cv::Size frame_size_;
  cv::Size2f base_size_;
  int type_;
  std::uint64_t seed_;
  cv::Mat background_;              // CV_32FC(ch), [20, 235]
  cv::Mat target_;                  // CV_32FC(ch), [0, 255]
  cv::Mat ones_;                    // CV_32FC1 ones of the texture size (warped into the alpha)
  std::array<cv::Mat, 5> noise_;    // sensor noise, sigma 1.5 gray levels
  mutable cv::Mat warped_, alpha_;  // scratch of Render
};

}  // namespace wingman::test_scene

#endif  // WINGMAN_TESTS_TRACKER_SCENE_H_
