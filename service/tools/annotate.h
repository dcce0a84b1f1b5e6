// Rendering helpers of wingman-track: frames to 8-bit BGR for display, the per-frame annotation
// (tracker box coloured by status, ground truth, a text line) and a contact sheet of frames.
#ifndef WINGMAN_SERVICE_TOOLS_ANNOTATE_H_
#define WINGMAN_SERVICE_TOOLS_ANNOTATE_H_

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace wingman::tools {

// What the tracker said about one frame, for drawing.
enum class FrameState {
  kBeforeInit,  // before the init frame: nothing drawn but the ground truth
  kInit,        // the init frame: the init box
  kTracking,
  kUncertain,
  kLost,       // the box is the last good one, where the tracker keeps searching
  kSearching,  // the detector searches the frame for a target not found yet: no box
};

// Short name of a state: "skip", "init", "tracking", "uncertain", "lost", "searching".
const char* FrameStateName(FrameState state);

// Box colour of a state (BGR): init blue, tracking green, uncertain amber, lost red; grey for
// the states without a box.
cv::Scalar StateColor(FrameState state);

// Colour of the ground-truth box (BGR magenta).
inline const cv::Scalar kGroundTruthColor(255, 0, 255);

// A frame as 8-bit BGR for display: CV_8UC3 is copied, CV_8UC1 expanded to three channels, and
// CV_16UC1 (thermal) stretched linearly from its 1st to its 99.5th percentile onto 0..255 (robust
// to hot pixels and the sensor's slow offset drift). Other types are converted with
// cv::Mat::convertTo after a min-max normalization. Empty in, empty out.
cv::Mat ToDisplayBgr(const cv::Mat& frame);

// Draws onto `image` (CV_8UC3, modified in place): the ground-truth box thin in
// kGroundTruthColor when present, the tracker box in StateColor(state) (2 px; 1 px when lost)
// when given, and `text` at the top left on a dark band.
void AnnotateFrame(cv::Mat& image, const std::optional<cv::Rect2f>& tracker_box, FrameState state,
                   const std::optional<cv::Rect2f>& ground_truth, const std::string& text);

// Indices of `count` frames spread evenly over [0, num_frames): the first, the last and
// equally spaced ones in between, rounded, without duplicates (fewer when num_frames < count).
std::vector<int> EvenlySpaced(int num_frames, int count);

// A contact sheet: `tiles` (CV_8UC3) resized to `tile_width` (height kept in proportion to the
// first tile) and laid out row by row, `columns` per row, on a dark grey background with a 4-px
// gap. Empty when there are no tiles.
cv::Mat ContactSheet(const std::vector<cv::Mat>& tiles, int columns, int tile_width);

}  // namespace wingman::tools

#endif  // WINGMAN_SERVICE_TOOLS_ANNOTATE_H_
