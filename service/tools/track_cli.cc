#include "service/tools/track_cli.h"

#include <cmath>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"

namespace wingman::tools {
namespace {

// Flags that take no value.
constexpr const char* kSwitches[] = {"--quiet", "--no-video", "--profile"};
// Flags of the tool itself that take a value (the tracker flags are in TrackerFlags()).
constexpr const char* kValueFlags[] = {"--synthetic", "--seq", "--init",    "--detector",
                                       "--frames",    "--out", "--backend", "--device"};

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

absl::StatusOr<double> ParseDouble(const std::string& flag, const std::string& value) {
  double v = 0.0;
  if (!absl::SimpleAtod(value, &v) || !std::isfinite(v)) {
    return BadValue(flag, value, "a finite number");
  }
  return v;
}

absl::StatusOr<bool> ParseOnOff(const std::string& flag, const std::string& value) {
  if (value == "on") return true;
  if (value == "off") return false;
  return BadValue(flag, value, "on or off");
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
  } else if (flag == "--detector") {
    cl.detector = value;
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
    } else if (auto* i = std::get_if<int TrackerOptions::*>(&tf->field)) {
      absl::StatusOr<int> v = ParseInt(flag, value);
      if (!v.ok()) return v.status();
      cl.tracker.*(*i) = *v;
    } else if (auto* d = std::get_if<double TrackerOptions::*>(&tf->field)) {
      absl::StatusOr<double> v = ParseDouble(flag, value);
      if (!v.ok()) return v.status();
      cl.tracker.*(*d) = *v;
    } else {
      absl::StatusOr<bool> v = ParseOnOff(flag, value);
      if (!v.ok()) return v.status();
      cl.tracker.*std::get<bool TrackerOptions::*>(tf->field) = *v;
    }
  } else {
    return absl::InternalError(absl::StrCat("unhandled flag ", flag));
  }
  return absl::OkStatus();
}

}  // namespace

const std::vector<TrackerFlag>& TrackerFlags() {
  using O = TrackerOptions;
  constexpr const char* kFilter = "translation filter (SPEC eqs. 4, 6, 7)";
  constexpr const char* kHistogram = "colour/intensity histograms (Staple)";
  constexpr const char* kScale = "scale filter";
  constexpr const char* kControl = "control flow (Algorithm 1), PSR thresholds T_m < T_t < T_d";
  constexpr const char* kStatus = "long-term: status recognizer (MPBTrack)";
  constexpr const char* kMotion = "long-term: motion model (Kalman)";
  constexpr const char* kRedetect = "long-term: re-detector H_rd and re-detection";
  constexpr const char* kBlocks = "long-term: block search";
  constexpr const char* kTemplates = "long-term: template memory";
  constexpr const char* kDetector = "trained detector H_d (with --detector)";
  static const std::vector<TrackerFlag>* const kFlags = new std::vector<TrackerFlag>{
      {"--padding", &O::padding, "search window = target + padding x (w + h) / 2 per axis",
       kFilter},
      {"--cell-size", &O::cell_size, "fHOG cell size, working pixels", kFilter},
      {"--min-window-px", &O::min_window_px, "smallest sqrt(search window area), working px",
       kFilter},
      {"--max-window-px", &O::max_window_px, "largest sqrt(search window area), working px",
       kFilter},
      {"--output-sigma-factor", &O::output_sigma_factor, "label sigma = factor x sqrt(target area)",
       kFilter},
      {"--learning-rate", &O::learning_rate, "translation filter learning rate (eta)", kFilter},
      {"--lambda", &O::lambda, "translation filter regularizer", kFilter},
      {"--psr-exclusion-cells", &O::psr_exclusion_cells,
       "PSR sidelobe excludes (2r+1)^2 cells around the peak", kFilter},
      {"--histogram-weight", &O::histogram_weight, "Staple histogram merge weight; 0 = off",
       kHistogram},
      {"--histogram-learning-rate", &O::histogram_learning_rate, "histogram learning rate",
       kHistogram},
      {"--histogram-bins", &O::histogram_bins, "histogram bins per channel", kHistogram},
      {"--num-scales", &O::num_scales, "scale samples S (odd); 1 = no scale estimation", kScale},
      {"--scale-step", &O::scale_step, "scale step a between samples", kScale},
      {"--scale-sigma-factor", &O::scale_sigma_factor, "scale label sigma = factor x sqrt(S)",
       kScale},
      {"--scale-learning-rate", &O::scale_learning_rate, "scale filter learning rate", kScale},
      {"--scale-lambda", &O::scale_lambda, "scale filter regularizer", kScale},
      {"--scale-model-max-area", &O::scale_model_max_area,
       "scale samples resampled to at most this many px", kScale},
      {"--scale-update-psr", &O::scale_update_psr, "T_s: scale filter learns when psr_s > T_s",
       kScale},
      {"--scale-apply-psr", &O::scale_apply_psr, "T_o: scale output applied when psr_s > T_o",
       kScale},
      {"--min-scale", &O::min_scale, "smallest scale relative to the initial box", kScale},
      {"--max-scale", &O::max_scale, "largest scale relative to the initial box", kScale},
      {"--psr-lost", &O::psr_lost, "T_m: PSR <= T_m reports the target lost", kControl},
      {"--psr-lost-ratio", &O::psr_lost_ratio, "also lost when PSR < ratio x mean PSR; 0 = off",
       kControl},
      {"--psr-update", &O::psr_update, "T_t: PSR > T_t updates the filter", kControl},
      {"--psr-redetector", &O::psr_redetector, "T_d: PSR > T_d marks a re-detector candidate",
       kControl},
      {"--apce-update-ratio", &O::apce_update_ratio, "APCE gate vs running mean; 0 = off",
       kControl},
      {"--apce-mean-frames", &O::apce_mean_frames,
       "running APCE/PSR means over ~N learned frames; 0 = all", kControl},
      {"--gated-learning-factor", &O::gated_learning_factor,
       "APCE-gated frames learn at this x the rates; 0 = not at all", kControl},
      {"--gated-learning-psr", &O::gated_learning_psr, "... and only with PSR above this",
       kControl},
      {"--motion-search-factor", &O::motion_search_factor,
       "search centred on last center + factor x velocity; 0 = off", kControl},
      {"--motion-redetect", &O::motion_redetect,
       "while lost, confirm what moves against the background", kStatus},
      {"--motion-candidates", &O::motion_candidates, "moving blobs confirmed per frame", kStatus},
      {"--motion-confirm-psr", &O::motion_confirm_psr, "H_t's PSR needed at a moving blob",
       kStatus},
      {"--motion-scale", &O::motion_scale, "motion analysis image size / frame size", kStatus},
      {"--motion-diff-threshold", &O::motion_diff_threshold,
       "gray levels of difference that count as motion", kStatus},
      {"--motion-acquire", &O::motion_acquire,
       "while lost, a moving track can become the target with a new look", kStatus},
      {"--motion-acquire-frames", &O::motion_acquire_frames, "analysed frames a moving track needs",
       kStatus},
      {"--motion-acquire-size-band", &O::motion_acquire_size_band,
       "its size within this x the target's, either way", kStatus},
      {"--motion-acquire-aspect-band", &O::motion_acquire_aspect_band,
       "its aspect within this x the target's, either way", kStatus},
      {"--motion-acquire-area-factor", &O::motion_acquire_area_factor,
       "target area = this x the track's (less its motion)", kStatus},
      {"--motion-acquire-resize-ratio", &O::motion_acquire_resize_ratio,
       "the track's size is taken when it differs more", kStatus},
      {"--motion-acquire-learning-rate", &O::motion_acquire_learning_rate,
       "H_t's rate for its look; 1 = learned anew", kStatus},
      {"--motion-acquire-size-psr", &O::motion_acquire_size_psr,
       "H_t's PSR at the track above which its best size is taken", kStatus},
      {"--motion-acquire-probation", &O::motion_acquire_probation,
       "frames it must go on moving before it is reported", kStatus},
      {"--motion-acquire-size-sigma", &O::motion_acquire_size_sigma,
       "relative std of an acquisition's size, added to the box's", kStatus},
      {"--long-term", &O::long_term, "the long-term machinery below; off = short-term tracker",
       kStatus},
      {"--apce-drift-ratio", &O::apce_drift_ratio, "drift rule: APCE < ratio x its mean", kStatus},
      {"--ts-quality", &O::ts_quality, "TS above it marks a high-quality frame", kStatus},
      {"--ts-penalty-k", &O::ts_penalty_k, "k of TS's scale/aspect change penalty", kStatus},
      {"--ts-window-weight", &O::ts_window_weight, "cosine window weight in TS", kStatus},
      {"--scr-band", &O::scr_band, "SCR outside [1/band, band] is a sudden size change", kStatus},
      {"--scr-history", &O::scr_history, "sizes of good frames kept for SCR", kStatus},
      {"--drift-needs-scr", &O::drift_needs_scr, "the joint drift rule includes SCR", kStatus},
      {"--uncertain-lost-frames", &O::uncertain_lost_frames,
       "more weak uncertain frames in a row: a loss; 0 = off", kStatus},
      {"--weak-psr", &O::weak_psr, "PSR below it makes an uncertain frame weak", kStatus},
      {"--kalman-process-noise", &O::kalman_process_noise, "Q = q I of the box Kalman filter",
       kMotion},
      {"--kalman-measurement-noise", &O::kalman_measurement_noise,
       "R = r I of the box Kalman filter", kMotion},
      {"--loss-velocity-decay", &O::loss_velocity_decay,
       "prediction velocity factor per lost frame", kMotion},
      {"--redetector-learning-rate", &O::redetector_learning_rate, "H_rd learning rate", kRedetect},
      {"--redetector-update-interval", &O::redetector_update_interval,
       "H_rd learns on every n-th frame with PSR > T_d", kRedetect},
      {"--redetect-candidate-psr", &O::redetect_candidate_psr,
       "a re-detection candidate needs PSR above it", kRedetect},
      {"--redetect-confirm-psr", &O::redetect_confirm_psr,
       "H_t confirms a candidate with PSR above it", kRedetect},
      {"--redetect-confirm-apce-ratio", &O::redetect_confirm_apce_ratio,
       "and APCE >= ratio x its mean", kRedetect},
      {"--redetect-probation", &O::redetect_probation,
       "frames a re-found target stays 'redetecting'", kRedetect},
      {"--redetect-distance-sigma", &O::redetect_distance_sigma,
       "candidate distance weight sigma, search diagonals", kRedetect},
      {"--redetect-confirm-candidates", &O::redetect_confirm_candidates,
       "best candidates H_t confirms per frame", kRedetect},
      {"--block-search-after", &O::block_search_after, "first block search, frames into a loss",
       kBlocks},
      {"--block-search-interval", &O::block_search_interval, "frames between block searches",
       kBlocks},
      {"--block-area-factor", &O::block_area_factor, "block search area / search window", kBlocks},
      {"--block-grid", &O::block_grid, "n x n blocks", kBlocks},
      {"--oov-area-factor", &O::oov_area_factor, "out of view: area / search window", kBlocks},
      {"--oov-block-grid", &O::oov_block_grid, "out of view: n x n blocks", kBlocks},
      {"--oov-interior-confirm-factor", &O::oov_interior_confirm_factor,
       "out of view: confirmation PSR x this deep inside the frame", kBlocks},
      {"--max-blocks-per-frame", &O::max_blocks_per_frame,
       "blocks per frame; 0 = by backend (5 CPU, all GPU)", kBlocks},
      {"--redetect-size-blend", &O::redetect_size_blend,
       "re-found size = (1-b) previous + b predicted", kBlocks},
      {"--block-search-growth", &O::block_search_growth,
       "area growth per repeated block search in one loss; 1 = fixed", kBlocks},
      {"--block-search-max-grid", &O::block_search_max_grid, "largest grown grid side", kBlocks},
      {"--redetect-num-scales", &O::redetect_num_scales,
       "re-detection search sizes (1 = the current only)", kBlocks},
      {"--redetect-scale-step", &O::redetect_scale_step, "ratio between re-detection sizes",
       kBlocks},
      {"--redetect-size-psr-penalty", &O::redetect_size_psr_penalty,
       "confirmation PSR x (1 + p |ln size factor|)", kBlocks},
      {"--trajectory-history", &O::trajectory_history,
       "centers kept for the out-of-view search center", kBlocks},
      {"--template-memory-size", &O::template_memory_size, "memory templates besides the initial",
       kTemplates},
      {"--template-interval", &O::template_interval, "frames between stored templates", kTemplates},
      {"--template-max-used", &O::template_max_used, "templates used per frame; 1 = off",
       kTemplates},
      {"--template-stride", &O::template_stride, "memory used on at most 1 frame in n", kTemplates},
      {"--template-sigmoid-center", &O::template_sigmoid_center,
       "APCE ratio at the sigmoid's midpoint", kTemplates},
      {"--template-sigmoid-slope", &O::template_sigmoid_slope, "the sigmoid's slope", kTemplates},
      {"--detector-interval", &O::detector_interval,
       "full-frame search every n-th frame while searching", kDetector},
      {"--detector-num-scales", &O::detector_num_scales, "box sizes searched (odd)", kDetector},
      {"--detector-scale-step", &O::detector_scale_step, "ratio between searched box sizes",
       kDetector},
      {"--detector-stride", &O::detector_stride, "window spacing, fraction of the window",
       kDetector},
      {"--detector-candidates", &O::detector_candidates,
       "best peaks looked at again on the next frame", kDetector},
      {"--detector-psr", &O::detector_psr, "second look accepted with PSR above it", kDetector},
      {"--detector-peak-ratio", &O::detector_peak_ratio,
       "and a peak >= ratio x the training mean peak", kDetector},
      {"--detector-redetect", &O::detector_redetect, "H_d also searches the lost target's blocks",
       kDetector},
  };
  return *kFlags;
}

std::string TrackerFlagDefault(const TrackerFlag& flag) {
  const TrackerOptions defaults;
  if (auto* f = std::get_if<float TrackerOptions::*>(&flag.field)) {
    return absl::StrFormat("%g", defaults.*(*f));
  }
  if (auto* i = std::get_if<int TrackerOptions::*>(&flag.field)) {
    return absl::StrCat(defaults.*(*i));
  }
  if (auto* d = std::get_if<double TrackerOptions::*>(&flag.field)) {
    return absl::StrFormat("%g", defaults.*(*d));
  }
  return defaults.*std::get<bool TrackerOptions::*>(flag.field) ? "on" : "off";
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
      if (flag == "--profile") cl.profile = true;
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
      "                     [--detector FILE] [--frames N] [--out DIR] [--quiet] [--no-video]\n"
      "                     [--backend auto|vulkan|cpu] [--device N] [--profile] [tracker flags]\n"
      "\n"
      "Runs the wingman tracker over one sequence, prints a line per frame and a summary,\n"
      "and writes annotated outputs.\n"
      "\n"
      "  --synthetic LOOK   built-in 300-frame synthetic sequence, day (default) or thermal\n"
      "  --seq DIR          an OTB-layout sequence (DIR/img/*.jpg|png, DIR/groundtruth.txt)\n"
      "  --init x,y,w,h     initial box on frame 0 (0-based pixels); default: the first\n"
      "                     frame with ground truth, with its box\n"
      "  --detector FILE    a trained detector (wingman-train): without --init the tracker\n"
      "                     searches the frames with it from frame 0 ('searching') and starts\n"
      "                     by itself when it finds the target; with --init it also serves\n"
      "                     the re-detection of a lost target (--detector-* flags below)\n"
      "  --frames N         process at most the first N frames\n"
      "  --out DIR          output directory (created if needed); default: ",
      kDefaultOutDir,
      "\n"
      "  --quiet            print the summary only\n"
      "  --no-video         do not write track.avi\n"
      "  --backend KIND     compute backend: auto (default; a Vulkan GPU if there is one,\n"
      "                     else the CPU), vulkan (any Vulkan device, lavapipe included), cpu\n"
      "  --device N         Vulkan device index (vulkaninfo order); default: the best GPU\n"
      "  --profile          report where the backend's time went, before the summary: per\n"
      "                     frame, the host's phases and each shader's device time\n"
      "                     (Vulkan, timestamp queries; the CPU backend measures nothing)\n"
      "  --help             this text\n"
      "\n"
      "Tracker flags (TrackerOptions fields, see its comments; default in brackets; V is a\n"
      "number, on|off for a switch):\n");
  const char* group = nullptr;
  for (const TrackerFlag& f : TrackerFlags()) {
    if (group == nullptr || std::string_view(group) != f.group) {
      group = f.group;
      absl::StrAppend(&usage, " ", group, ":\n");
    }
    const bool is_switch = std::holds_alternative<bool TrackerOptions::*>(f.field);
    absl::StrAppendFormat(&usage, "  %-32s %s [%s]\n",
                          absl::StrCat(f.name, is_switch ? " on|off" : " V"), f.help,
                          TrackerFlagDefault(f));
  }
  absl::StrAppend(
      &usage,
      "\n"
      "Outputs in --out: track.avi (MJPG, every frame annotated: tracker box green = tracking,\n"
      "amber = uncertain, red = lost (last box), blue = init; ground truth thin magenta),\n"
      "strip.png (contact sheet of 12 evenly spaced annotated frames) and boxes.txt (OTB format,\n"
      "1-based x,y,w,h per frame, NaN where lost, searching or before init).\n"
      "\n"
      "Per-frame lines: frame, status (tracking, uncertain, lost, redetecting, absent,\n"
      "searching), box x,y,w,h (0-based; without a measurement the predicted box, where the\n"
      "tracker searches; none while searching), PSR, APCE, scale, Update ms, IoU with ground\n"
      "truth. With --detector the frame the tracker started on is marked 'detected' at the end\n"
      "of its line.\n"
      "\n"
      "Scoring: frames with absent ground truth are not scored; lost frames count as IoU 0 and\n"
      "infinite center error; success AUC = mean over IoU thresholds 0, 0.05, ..., 1 of the\n"
      "share of frames with IoU > threshold; searching frames count as lost; fps counts\n"
      "tracker Update time only. The last line is 'summary: key=value ...' (detected_frame:\n"
      "the frame the detector started the tracker on, -1 if none).\n"
      "\n"
      "Exit status: 0 ok, 1 runtime error (an unreadable frame or a corrupt --detector\n"
      "file included), 2 bad usage, invalid tracker options, no such --seq or --detector.\n");
  return usage;
}

}  // namespace wingman::tools
