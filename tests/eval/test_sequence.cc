#include "tests/eval/test_sequence.h"

#include <stdlib.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace wingman::eval::testing {
namespace {

namespace fs = std::filesystem;

constexpr int kTargetSide = 30;

// Random texture, blurred a little so that it has structure at a few pixels' scale.
cv::Mat Texture(int width, int height, uint64_t seed, int lo, int hi) {
  cv::RNG rng(seed);
  cv::Mat small(height / 3 + 1, width / 3 + 1, CV_8UC3);
  rng.fill(small, cv::RNG::UNIFORM, cv::Scalar::all(lo), cv::Scalar::all(hi));
  cv::Mat big;
  cv::resize(small, big, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
  return big;
}

}  // namespace

cv::Rect2f TargetBox(int index) {
  return cv::Rect2f(30.f + 2.f * index, 30.f + 1.f * index, kTargetSide, kTargetSide);
}

cv::Mat RenderFrame(int index) {
  static const cv::Mat background = Texture(kFrameWidth, kFrameHeight, 7, 60, 140);
  static const cv::Mat target = Texture(kTargetSide, kTargetSide, 11, 0, 255);
  cv::Mat frame = background.clone();
  const cv::Rect2f box = TargetBox(index);
  target.copyTo(frame(cv::Rect(cvRound(box.x), cvRound(box.y), kTargetSide, kTargetSide)));
  return frame;
}

absl::Status WriteTestSequence(const std::string& dir, int frames, const std::vector<int>& absent) {
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "img", ec);
  if (ec) return absl::InternalError("cannot create " + dir);
  std::ofstream gt(fs::path(dir) / "groundtruth.txt");
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%04d.png", i + 1);
    if (!cv::imwrite((fs::path(dir) / "img" / name).string(), RenderFrame(i))) {
      return absl::InternalError("cannot write frame");
    }
    if (std::find(absent.begin(), absent.end(), i) != absent.end()) {
      gt << "NaN,NaN,NaN,NaN\n";
    } else {
      const cv::Rect2f b = TargetBox(i);
      gt << b.x + 1 << "," << b.y + 1 << "," << b.width << "," << b.height << "\n";
    }
  }
  gt.close();
  if (!gt) return absl::InternalError("cannot write groundtruth.txt");
  return absl::OkStatus();
}

std::string MakeTempDir() {
  std::string tmpl = (fs::temp_directory_path() / "wingman_eval_test_XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) return "";
  return tmpl;
}

}  // namespace wingman::eval::testing
