#include "service/tools/track_cli.h"

#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"

namespace wingman::tools {
namespace {

// Flags that take no value.
constexpr const char* kSwitches[] = {"--quiet", "--no-video"};
// Flags of the tool itself that take a value (the tracker flags are in TrackerFlags()).
constexpr const char* kValueFlags[] = {"--synthetic", "--seq",     "--init",  "--frames",
                                       "--out",       "--backend", "--device"};

template <typename List>
bool Contains(const List& list, const std::string& flag) {
  for (const char* name : list) {
    if (flag == name) return true;
  }
  return false;
}

const TrackerFlag* FindTrackerFlag(const std::string& flag) {
  for (const TrackerFlag& f : TrackerFlags()) {
    if (flag == f.name) return &f;
  }
  return nullptr;
}

absl::Status BadValue(const std::string& flag, const std::string& value, const char* expected) {
  return absl::InvalidArgumentError(
      absl::StrCat(flag, ": bad value '", value, "' (expected ", expected, ")"));
}

absl::StatusOr<float> ParseFloat(const std::string& flag, const std::string& value) {
  float v = 0.f;
  if (!absl::SimpleAtof(value, &v) || !std::isfinite(v)) {
    return BadValue(flag, value, "a finite number");
  }
  return v;
}

absl::StatusOr<int> ParseInt(const std::string& flag, const std::string& value) {
  int v = 0;
  if (!absl::SimpleAtoi(value, &v)) return BadValue(flag, value, "an integer");
  return v;
}

// "x,y,w,h": four finite numbers, w and h > 0.
absl::StatusOr<cv::Rect2f> ParseBox(const std::string& flag, const std::string& value) {
  const std::vector<std::string> fields = absl::StrSplit(value, ',');
  if (fields.size() != 4) return BadValue(flag, value, "x,y,w,h");
  float v[4];
  for (int i = 0; i < 4; ++i) {
    if (!absl::SimpleAtof(fields[i], &v[i]) || !std::isfinite(v[i])) {
      return BadValue(flag, value, "x,y,w,h: four finite numbers");
    }
  }
  if (v[2] <= 0.f || v[3] <= 0.f) return BadValue(flag, value, "x,y,w,h with w > 0 and h > 0");
  return cv::Rect2f(v[0], v[1], v[2], v[3]);
}

// Applies one flag with its value to `cl`.
absl::Status ApplyValueFlag(const std::string& flag, const std::string& value,
                            TrackCommandLine& cl, bool& synthetic_given) {
  if (value.empty()) return absl::InvalidArgumentError(absl::StrCat(flag, " needs a value"));
  if (flag == "--synthetic") {
    absl::StatusOr<sequence::SyntheticLook> look = sequence::ParseSyntheticLook(value);
    if (!look.ok()) return BadValue(flag, value, "day or thermal");
    cl.synthetic = *look;
    synthetic_given = true;
  } else if (flag == "--seq") {
    cl.seq_dir = value;
  } else if (flag == "--init") {
    absl::StatusOr<cv::Rect2f> box = ParseBox(flag, value);
    if (!box.ok()) return box.status();
    cl.init = *box;
  } else if (flag == "--frames") {
    absl::StatusOr<int> n = ParseInt(flag, value);
    if (!n.ok()) return n.status();
    if (*n < 1) return BadValue(flag, value, "an integer >= 1");
    cl.max_frames = *n;
  } else if (flag == "--out") {
    cl.out_dir = value;
  } else if (flag == "--backend") {
    if (value != "auto" && value != "vulkan" && value != "cpu") {
      return BadValue(flag, value, "auto, vulkan or cpu");
    }
    cl.backend = value;
  } else if (flag == "--device") {
    absl::StatusOr<int> n = ParseInt(flag, value);
    if (!n.ok()) return n.status();
    if (*n < 0) return BadValue(flag, value, "a Vulkan device index >= 0");
    cl.device = *n;
  } else if (const TrackerFlag* tf = FindTrackerFlag(flag); tf != nullptr) {
    if (auto* f = std::get_if<float TrackerOptions::*>(&tf->field)) {
      absl::StatusOr<float> v = ParseFloat(flag, value);
      if (!v.ok()) return v.status();
      cl.tracker.*(*f) = *v;
    } else {
      absl::StatusOr<int> v = ParseInt(flag, value);
      if (!v.ok()) return v.status();
      cl.tracker.*std::get<int TrackerOptions::*>(tf->field) = *v;
    }
  } else {
    return absl::InternalError(absl::StrCat("unhandled flag ", flag));
  }
  return absl::OkStatus();
}

}  // namespace

const std::vector<TrackerFlag>& TrackerFlags() {
  using O = TrackerOptions;
  static const std::vector<TrackerFlag>* const kFlags = new std::vector<TrackerFlag>{
      {"--padding", &O::padding, "search window = target + padding x (w + h) / 2 per axis"},
      {"--cell-size", &O::cell_size, "fHOG cell size, working pixels"},
      {"--min-window-px", &O::min_window_px, "smallest sqrt(search window area), working px"},
      {"--max-window-px", &O::max_window_px, "largest sqrt(search window area), working px"},
      {"--learning-rate", &O::learning_rate, "translation filter learning rate (eta)"},
      {"--lambda", &O::lambda, "translation filter regularizer"},
      {"--histogram-weight", &O::histogram_weight, "Staple histogram merge weight; 0 = off"},
      {"--histogram-learning-rate", &O::histogram_learning_rate, "histogram learning rate"},
      {"--histogram-bins", &O::histogram_bins, "histogram bins per channel"},
      {"--num-scales", &O::num_scales, "scale samples S (odd); 1 = no scale estimation"},
      {"--scale-step", &O::scale_step, "scale step a between samples"},
      {"--scale-learning-rate", &O::scale_learning_rate, "scale filter learning rate"},
      {"--psr-lost", &O::psr_lost, "T_m: PSR <= T_m reports the target lost"},
      {"--psr-update", &O::psr_update, "T_t: PSR > T_t updates the filter"},
      {"--psr-redetector", &O::psr_redetector, "T_d: PSR > T_d marks a re-detector candidate"},
      {"--apce-update-ratio", &O::apce_update_ratio, "APCE gate vs running mean; 0 = off"},
      {"--apce-mean-frames", &O::apce_mean_frames, "running means over ~N learned frames; 0 = all"},
      {"--gated-learning-factor", &O::gated_learning_factor, "learning on APCE-gated frames, x rates; 0 = none"},
      {"--gated-learning-psr", &O::gated_learning_psr, "... only when PSR is above this too"},
      {"--weak-psr", &O::weak_psr, "PSR below it on an uncertain frame counts towards a drift"},
      {"--uncertain-lost-frames", &O::uncertain_lost_frames, "weak uncertain frames before a drift; 0 = off"},
      {"--redetect-candidate-psr", &O::redetect_candidate_psr, "re-detection candidate PSR"},
      {"--redetect-confirm-psr", &O::redetect_confirm_psr, "H_t PSR confirming a candidate"},
      {"--block-search-after", &O::block_search_after, "lost frames before the block search"},
      {"--block-search-interval", &O::block_search_interval, "frames between block searches"},
      {"--block-area-factor", &O::block_area_factor, "block search area / search window"},
      {"--block-grid", &O::block_grid, "block search grid (N x N blocks)"},
      {"--max-blocks-per-frame", &O::max_blocks_per_frame, "blocks per frame; 0 = by backend"},
      {"--loss-velocity-decay", &O::loss_velocity_decay, "prediction velocity factor per lost frame"},
      {"--redetect-confirm-apce-ratio", &O::redetect_confirm_apce_ratio,
       "H_t APCE confirming a candidate, vs running mean"},
      {"--redetect-probation", &O::redetect_probation, "frames on probation after a re-detection"},
      {"--redetect-distance-sigma", &O::redetect_distance_sigma,
       "candidate distance weight, in search window diagonals"},
  };
  return *kFlags;
}

absl::StatusOr<TrackCommandLine> ParseTrackCommandLine(absl::Span<const std::string> args) {
  TrackCommandLine cl;
  bool synthetic_given = false;
  for (size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i];
    if (flag == "--help" || flag == "-h") {
      cl.help = true;
      return cl;
    }
    if (!absl::StartsWith(flag, "-")) {
      return absl::InvalidArgumentError(absl::StrCat("unexpected argument '", flag, "'"));
    }
    // --flag=value or --flag value.
    std::string value;
    bool inline_value = false;
    if (const size_t eq = flag.find('='); absl::StartsWith(flag, "--") && eq != flag.npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
      inline_value = true;
    }
    if (Contains(kSwitches, flag)) {
      if (inline_value) return absl::InvalidArgumentError(absl::StrCat(flag, " takes no value"));
      if (flag == "--quiet") cl.quiet = true;
      if (flag == "--no-video") cl.video = false;
      continue;
    }
    if (!Contains(kValueFlags, flag) && FindTrackerFlag(flag) == nullptr) {
      return absl::InvalidArgumentError(absl::StrCat("unknown flag '", args[i], "'"));
    }
    if (!inline_value) {
      // A following flag is not taken as the value ("--out --quiet" is a mistake).
      if (i + 1 >= args.size() || absl::StartsWith(args[i + 1], "--")) {
        return absl::InvalidArgumentError(absl::StrCat(flag, " needs a value"));
      }
      value = args[++i];
    }
    if (absl::Status s = ApplyValueFlag(flag, value, cl, synthetic_given); !s.ok()) return s;
  }
  if (synthetic_given && !cl.seq_dir.empty()) {
    return absl::InvalidArgumentError("--synthetic and --seq are mutually exclusive");
  }
  if (absl::Status s = cl.tracker.Validate(); !s.ok()) {
    return absl::InvalidArgumentError(s.message());
  }
  return cl;
}

std::string TrackUsage() {
  std::string usage = absl::StrCat(
      "usage: wingman-track [--synthetic day|thermal | --seq DIR] [--init x,y,w,h]\n"
      "                     [--frames N] [--out DIR] [--quiet] [--no-video]\n"
      "                     [--backend auto|vulkan|cpu] [--device N] [tracker flags]\n"
      "\n"
      "Runs the wingman tracker over one sequence, prints a line per frame and a summary,\n"
      "and writes annotated outputs.\n"
      "\n"
      "  --synthetic LOOK   built-in 300-frame synthetic sequence, day (default) or thermal\n"
      "  --seq DIR          an OTB-layout sequence (DIR/img/*.jpg|png, DIR/groundtruth.txt)\n"
      "  --init x,y,w,h     initial box on frame 0 (0-based pixels); default: the first\n"
      "                     frame with ground truth, with its box\n"
      "  --frames N         process at most the first N frames\n"
      "  --out DIR          output directory (created if needed); default: ",
      kDefaultOutDir,
      "\n"
      "  --quiet            print the summary only\n"
      "  --no-video         do not write track.avi\n"
      "  --backend KIND     compute backend: auto (default; a Vulkan GPU if there is one,\n"
      "                     else the CPU), vulkan (any Vulkan device, lavapipe included), cpu\n"
      "  --device N         Vulkan device index (vulkaninfo order); default: the best GPU\n"
      "  --help             this text\n"
      "\n"
      "Tracker flags (TrackerOptions fields; default in brackets):\n");
  const TrackerOptions defaults;
  for (const TrackerFlag& f : TrackerFlags()) {
    std::string def;
    if (auto* fp = std::get_if<float TrackerOptions::*>(&f.field)) {
      def = absl::StrFormat("%g", defaults.*(*fp));
    } else {
      def = absl::StrCat(defaults.*std::get<int TrackerOptions::*>(f.field));
    }
    absl::StrAppendFormat(&usage, "  %-28s %s [%s]\n", absl::StrCat(f.name, " V"), f.help, def);
  }
  absl::StrAppend(
      &usage,
      "\n"
      "Outputs in --out: track.avi (MJPG, every frame annotated: tracker box green = tracking,\n"
      "amber = uncertain, red = lost (last box), blue = init; ground truth thin magenta),\n"
      "strip.png (contact sheet of 12 evenly spaced annotated frames) and boxes.txt (OTB format,\n"
      "1-based x,y,w,h per frame, NaN where lost or before init).\n"
      "\n"
      "Per-frame lines: frame, status (tracking, uncertain, lost, redetecting, absent), box\n"
      "x,y,w,h (0-based; without a measurement the predicted box, where the tracker searches),\n"
      "PSR, APCE, scale, Update ms, IoU with ground truth.\n"
      "\n"
      "Scoring: frames with absent ground truth are not scored; lost frames count as IoU 0 and\n"
      "infinite center error; success AUC = mean over IoU thresholds 0, 0.05, ..., 1 of the\n"
      "share of frames with IoU > threshold; fps counts tracker Update time only. The last\n"
      "line is 'summary: key=value ...'.\n"
      "\n"
      "Exit status: 0 ok, 1 runtime error, 2 bad usage or invalid tracker options.\n");
  return usage;
}

}  // namespace wingman::tools
