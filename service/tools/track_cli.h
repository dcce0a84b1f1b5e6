// Command line of wingman-track, the tracker's demo and inspection tool:
//
//   wingman-track [--synthetic day|thermal | --seq DIR] [--init x,y,w,h] [--detector FILE]
//                 [--frames N] [--out DIR] [--quiet] [--no-video] [--profile] [tracker flags...]
//
// Every flag that takes a value also accepts --flag=value. The tracker flags (--padding,
// --learning-rate, --long-term on|off, ...) map one-to-one onto wingman::TrackerOptions fields;
// see TrackerFlags().
#ifndef WINGMAN_SERVICE_TOOLS_TRACK_CLI_H_
#define WINGMAN_SERVICE_TOOLS_TRACK_CLI_H_

#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "service/sequence/synthetic.h"
#include "service/tracker/tracker.h"

namespace wingman::tools {

// Exit codes of wingman-track.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // a runtime error: unreadable frame, unwritable output
inline constexpr int kExitUsage = 2;    // bad flag or value, invalid tracker options, no such --seq

// Default output directory, relative to the current directory.
inline constexpr char kDefaultOutDir[] = "wingman-track-out";

// A parsed command line.
struct TrackCommandLine {
  bool help = false;  // --help / -h: print TrackUsage() and exit 0; nothing else is checked
  // Frame source: the built-in synthetic sequence of `synthetic`, unless `seq_dir` is set.
  sequence::SyntheticLook synthetic = sequence::SyntheticLook::kDay;
  std::string seq_dir;  // --seq: an OTB-layout sequence directory
  // --init: the initial box (0-based, frame pixels), used on frame 0. Without it (and without
  // --detector) the tracker starts on the first frame whose ground truth is present, with that
  // box.
  std::optional<cv::Rect2f> init;
  // --detector: a trained detector model file (wingman-train). Without --init the tracker
  // searches with it from frame 0 and starts by itself; with --init it serves the re-detection.
  std::string detector;
  int max_frames = 0;  // --frames: process at most this many frames from the start; 0 = all
  std::string out_dir = kDefaultOutDir;
  bool quiet = false;  // --quiet: print the summary only, no per-frame lines
  bool video = true;   // false with --no-video: skip track.avi (strip.png is still written)
  bool profile = false;  // --profile: measure the backend (BackendOptions::profile), report it
  std::string backend = "auto";  // --backend: kernels::BackendOptions::kind
  int device = -1;               // --device: Vulkan device index; -1 = automatic
  TrackerOptions tracker;  // defaults overridden by the tracker flags; Validate()d by the parser
};

// One command-line flag that sets a TrackerOptions field. A bool field takes on|off.
struct TrackerFlag {
  const char* name;  // "--padding"
  std::variant<float TrackerOptions::*, int TrackerOptions::*, double TrackerOptions::*,
               bool TrackerOptions::*>
      field;
  const char* help;   // one line for --help
  const char* group;  // the --help section it is listed under
};

// A field's default value as its flag takes it ("0.025", "20", "on").
std::string TrackerFlagDefault(const TrackerFlag& flag);

// The tracker flags, in --help order.
const std::vector<TrackerFlag>& TrackerFlags();

// Parses the arguments after the program name. INVALID_ARGUMENT for an unknown flag or a
// positional argument, a missing or malformed value (numbers must be finite; --init needs four
// comma-separated numbers with w, h > 0; --frames >= 1; a bool flag on or off), --synthetic
// together with --seq, an empty --seq, --out or --detector, and for tracker options that fail
// TrackerOptions::Validate() (its message is passed through). Whether --seq and --detector exist
// is checked later, when they are opened.
absl::StatusOr<TrackCommandLine> ParseTrackCommandLine(absl::Span<const std::string> args);

// The --help text (tracker flags listed with their defaults).
std::string TrackUsage();

}  // namespace wingman::tools

#endif  // WINGMAN_SERVICE_TOOLS_TRACK_CLI_H_
