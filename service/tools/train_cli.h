// Command line of wingman-train, which learns the detector H_d (service/tracker/detector.h) from
// a user's annotated images:
//
//   wingman-train --out MODEL [options] SEQ_DIR [SEQ_DIR...]
//   wingman-train --out MODEL [options] --images DIR --boxes FILE [--images DIR --boxes FILE...]
//
// Sequence directories and image folders may be mixed; the i-th --images goes with the i-th
// --boxes. Every flag that takes a value also accepts --flag=value.
#ifndef WINGMAN_SERVICE_TOOLS_TRAIN_CLI_H_
#define WINGMAN_SERVICE_TOOLS_TRAIN_CLI_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "service/tracker/detector.h"

namespace wingman::tools {

// Exit codes of wingman-train.
inline constexpr int kTrainExitOk = 0;
inline constexpr int kTrainExitFailure = 1;  // unreadable data, training or writing failed
inline constexpr int kTrainExitUsage = 2;    // bad flag or value, no source, no such source

// One folder of images with its box file (DiskSequence::OpenImages).
struct ImageSource {
  std::string images;
  std::string boxes;
};

// A parsed command line.
struct TrainCommandLine {
  bool help = false;  // --help / -h: print TrainUsage() and exit 0; nothing else is checked
  std::string out;    // --out: the model file to write (required)
  std::vector<std::string> sequences;  // positional: OTB-layout sequence directories
  std::vector<ImageSource> images;     // --images DIR --boxes FILE pairs
  bool quiet = false;                  // --quiet: the summary line only
  DetectorTrainOptions train;          // defaults overridden by the training flags
};

// Parses the arguments after the program name. INVALID_ARGUMENT for an unknown flag, a missing
// or malformed value, no --out, no source, unpaired --images/--boxes, and options that fail
// DetectorTrainOptions::Validate() (its message is passed through). Whether the sources exist is
// checked when they are opened.
absl::StatusOr<TrainCommandLine> ParseTrainCommandLine(absl::Span<const std::string> args);

// The --help text (options with their defaults).
std::string TrainUsage();

}  // namespace wingman::tools

#endif  // WINGMAN_SERVICE_TOOLS_TRAIN_CLI_H_
