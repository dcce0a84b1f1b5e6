// A tiny synthetic tracking sequence for the eval tests: a textured square moving over a
// textured background, rendered in memory or written to disk in the OTB layout.
#ifndef WINGMAN_TESTS_EVAL_TEST_SEQUENCE_H_
#define WINGMAN_TESTS_EVAL_TEST_SEQUENCE_H_

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace wingman::eval::testing {

// Frame size of the synthetic sequence, in pixels.
inline constexpr int kFrameWidth = 200;
inline constexpr int kFrameHeight = 150;

// The target's box in frame `index` (0-based top-left, 30x30 px, moving 2 px right and 1 px down
// per frame).
cv::Rect2f TargetBox(int index);

// Frame `index`: CV_8UC3, a fixed random background with the target's fixed random texture
// pasted at TargetBox(index).
cv::Mat RenderFrame(int index);

// Writes `frames` frames to `dir` in the OTB layout (img/0001.png..., groundtruth.txt 1-based);
// the ground truth of the frames in `absent` is written as NaN,NaN,NaN,NaN.
absl::Status WriteTestSequence(const std::string& dir, int frames,
                               const std::vector<int>& absent = {});

// Creates a fresh empty directory under the system temp directory and returns its path.
std::string MakeTempDir();

}  // namespace wingman::eval::testing

#endif  // WINGMAN_TESTS_EVAL_TEST_SEQUENCE_H_
