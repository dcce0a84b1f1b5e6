// Tracking sequences: the interface every frame source implements (disk or synthetic), the
// OTB/UAV123 on-disk layout (SPEC section 5) and its reader and writer.
//
// Layout of one sequence directory:
//   <seq>/img/*.jpg|*.png   frames, in file-name order (numbering need not start at 1)
//   <seq>/groundtruth.txt   one "x,y,w,h" line per frame, comma, tab or space separated,
//                           1-based top-left corner (OTB/MATLAB), "NaN,NaN,NaN,NaN" = absent
//
// Inside wingman boxes are 0-based cv::Rect2f in frame pixels; the +1/-1 happens only here, where
// files are read or written. Ground truth of a frame is a std::optional<cv::Rect2f>: nullopt means
// the target is absent (fully occluded or out of view).
//
//   auto seq = wingman::sequence::DiskSequence::Open("/data/sequences/otb_couple");
//   for (int i = 0; i < (*seq)->size(); ++i) {
//     absl::StatusOr<cv::Mat> frame = (*seq)->Frame(i);
//     std::optional<cv::Rect2f> gt = (*seq)->GroundTruth(i);
//   }
#ifndef WINGMAN_SERVICE_SEQUENCE_SEQUENCE_H_
#define WINGMAN_SERVICE_SEQUENCE_SEQUENCE_H_

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace wingman::sequence {

// Ground truth of one frame: a 0-based box in frame pixels, or nullopt when the target is absent.
using GroundTruthBox = std::optional<cv::Rect2f>;

// A sequence of frames with per-frame ground truth. Frames are produced on demand (decoded or
// rendered per call), so a source holds no pixels beyond what it needs to make them.
class SequenceSource {
 public:
  virtual ~SequenceSource() = default;

  // Short identifier used in reports and result file names (e.g. "otb_couple").
  virtual const std::string& name() const = 0;

  // Number of frames.
  virtual int size() const = 0;

  // Frame `index` (0-based): CV_8UC3 (BGR), CV_8UC1 (gray) or CV_16UC1 (16-bit thermal).
  // OUT_OF_RANGE for a bad index; NOT_FOUND / DATA_LOSS when a file is missing or undecodable.
  virtual absl::StatusOr<cv::Mat> Frame(int index) const = 0;

  // Ground truth of frame `index` (0-based, 0 <= index < size()), nullopt when absent.
  virtual GroundTruthBox GroundTruth(int index) const = 0;

  // All frames' ground truth, in frame order.
  std::vector<GroundTruthBox> AllGroundTruth() const;
};

// Parses groundtruth.txt text: one "x,y,w,h" line per frame, fields separated by any run of
// commas, tabs and spaces; 1-based top-left, converted to 0-based boxes (x-1, y-1). A line whose
// four fields are all NaN (any case) is absent, as is a box with w <= 0 or h <= 0 (some toolkits
// write 0,0,0,0). Windows line ends and a missing final newline are accepted; trailing empty lines
// are ignored. INVALID_ARGUMENT naming `file_name` and the 1-based line number for anything else
// (wrong field count, unparsable number, infinity, partly NaN, an empty line before the end).
absl::StatusOr<std::vector<GroundTruthBox>> ParseGroundTruth(std::string_view text,
                                                             std::string_view file_name);

// Reads and parses a groundtruth.txt file (see ParseGroundTruth). NOT_FOUND if it cannot be read.
absl::StatusOr<std::vector<GroundTruthBox>> ReadGroundTruthFile(const std::string& path);

// One OTB line for a box: 1-based "x,y,w,h" with up to 4 decimals, or "NaN,NaN,NaN,NaN" when
// absent. No newline.
std::string FormatGroundTruthLine(const GroundTruthBox& box);

// Writes boxes in the OTB format (one FormatGroundTruthLine per line, each ending in '\n').
// INTERNAL when the file cannot be written.
absl::Status WriteGroundTruthFile(const std::string& path, absl::Span<const GroundTruthBox> boxes);

// Frame files of an img/ directory (extensions .jpg, .jpeg, .png in any case), full paths sorted
// by file name. NOT_FOUND if the directory does not exist or holds no frame file.
absl::StatusOr<std::vector<std::string>> ListFrameFiles(const std::string& img_dir);

// Names of the subdirectories of `dir` that hold both img/ and groundtruth.txt, sorted.
// NOT_FOUND if `dir` is not a directory. An existing directory with no sequence gives an empty
// list.
absl::StatusOr<std::vector<std::string>> ListSequences(const std::string& dir);

// Reads a frame file with cv::IMREAD_UNCHANGED and normalizes the type: 8-bit 1- and 3-channel
// stay as they are (gray, BGR), 8-bit 4-channel becomes BGR, 16-bit 1-channel stays 16-bit,
// 16-bit 3/4-channel becomes 16-bit gray. NOT_FOUND if the file does not exist, DATA_LOSS if it
// does not decode, INVALID_ARGUMENT for other depths (float, signed).
absl::StatusOr<cv::Mat> ReadFrameFile(const std::string& path);

// A sequence in the OTB/UAV123 layout on disk. Frames are decoded lazily, one per Frame() call.
class DiskSequence : public SequenceSource {
 public:
  // Opens `dir` (its base name becomes name()). NOT_FOUND if the directory, img/ or
  // groundtruth.txt is missing or img/ has no frames; INVALID_ARGUMENT for a bad groundtruth line
  // or when the number of frames differs from the number of ground-truth lines (no truncation:
  // a mismatch usually means the wrong file, and scores over a prefix would silently mislead).
  static absl::StatusOr<std::unique_ptr<DiskSequence>> Open(const std::string& dir);

  // Opens a folder of frame files (.jpg, .jpeg, .png in any case, in file-name order) whose
  // boxes are in a separate file of the groundtruth.txt format, one line per frame file (e.g. a
  // detector's training images that are not a sequence directory); name() is the folder's base
  // name, dir() the folder. NOT_FOUND if the folder or the box file is missing or the folder has
  // no frames; INVALID_ARGUMENT for a bad box line or when the counts differ.
  static absl::StatusOr<std::unique_ptr<DiskSequence>> OpenImages(const std::string& img_dir,
                                                                  const std::string& boxes_file);

  const std::string& name() const override { return name_; }
  int size() const override { return static_cast<int>(frame_files_.size()); }
  absl::StatusOr<cv::Mat> Frame(int index) const override;
  GroundTruthBox GroundTruth(int index) const override;

  // Directory the sequence was opened from (OpenImages: the image folder).
  const std::string& dir() const { return dir_; }
  // Full path of frame `index`'s file (0 <= index < size()).
  const std::string& frame_file(int index) const { return frame_files_.at(index); }

 private:
  DiskSequence(std::string dir, std::string name, std::vector<std::string> frame_files,
               std::vector<GroundTruthBox> ground_truth);

  std::string dir_;
  std::string name_;
  std::vector<std::string> frame_files_;
  std::vector<GroundTruthBox> ground_truth_;
};

// Writes `source` to `dir` in the OTB layout: img/000001.png ... (PNG, lossless, 16-bit frames
// stay 16-bit) and groundtruth.txt (1-based, NaN when absent). Creates `dir` and img/ as needed;
// INVALID_ARGUMENT if img/ already holds frame files (no silent mixing of sequences), INTERNAL if
// a file cannot be written; frame errors of `source` are passed through.
absl::Status WriteSequence(const SequenceSource& source, const std::string& dir);

}  // namespace wingman::sequence

#endif  // WINGMAN_SERVICE_SEQUENCE_SEQUENCE_H_
