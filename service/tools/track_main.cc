// wingman-track: runs the tracker over one sequence (the built-in synthetic one by default, or an
// OTB-layout directory), prints a line per frame and a summary, and writes an annotated video, a
// contact sheet and the boxes in OTB format. See TrackUsage() (track_cli.cc) for the flags.
//
// Protocol (as wingman-eval's runner): the tracker is initialized on the first frame with ground
// truth (or frame 0 with --init); that frame's result is the init box. Later frames go through
// Tracker::Update; a lost frame has no result box (IoU 0, NaN in boxes.txt). With --detector and
// no --init nothing is initialized: every frame goes through Update, searching until the
// detector finds the target (searching frames have no box either).
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "service/sequence/sequence.h"
#include "service/sequence/synthetic.h"
#include "service/tools/annotate.h"
#include "service/tools/track_cli.h"
#include "service/tools/track_stats.h"
#include "service/tracker/detector.h"
#include "service/tracker/tracker.h"

namespace wingman::tools {
namespace {

namespace fs = std::filesystem;

// Frames in the contact sheet, its columns and the tile width cap (pixels).
constexpr int kSheetFrames = 12;
constexpr int kSheetColumns = 4;
constexpr int kMaxTileWidth = 320;
// Frame rate written into track.avi.
constexpr double kVideoFps = 30.0;

// Prints an error and returns `exit_code`.
int Fail(int exit_code, const std::string& message) {
  std::cerr << "wingman-track: " << message << "\n";
  return exit_code;
}

// "x,y,w,h" with one decimal.
std::string FormatBox(const cv::Rect2f& b) {
  return absl::StrFormat("%.1f,%.1f,%.1f,%.1f", b.x, b.y, b.width, b.height);
}

FrameState StateOf(TrackStatus status) {
  switch (status) {
    case TrackStatus::kTracking:
      return FrameState::kTracking;
    case TrackStatus::kUncertain:
      return FrameState::kUncertain;
    case TrackStatus::kLost:
    case TrackStatus::kRedetecting:
    case TrackStatus::kAbsent:
      return FrameState::kLost;
    case TrackStatus::kSearching:
      return FrameState::kSearching;
  }
  return FrameState::kLost;
}

// The column header of the per-frame lines, and one line.
constexpr char kFrameHeader[] =
    "frame status             x        y       w       h     psr     apce  scale     ms  iou";

std::string FrameLine(int index, FrameState state, const std::optional<cv::Rect2f>& box,
                      const std::optional<TrackResult>& result,
                      const std::optional<double>& iou) {
  // The tracker's own status where there is one: lost, redetecting and absent are one state of
  // the drawing but tell apart why the tracker has no measurement.
  const char* name = result.has_value() ? TrackStatusName(result->status) : FrameStateName(state);
  std::string line = absl::StrFormat("%5d %-11s", index, name);
  if (box.has_value()) {
    absl::StrAppendFormat(&line, " %8.1f %8.1f %7.1f %7.1f", box->x, box->y, box->width,
                          box->height);
  } else {
    absl::StrAppendFormat(&line, " %8s %8s %7s %7s", "-", "-", "-", "-");
  }
  if (result.has_value()) {
    absl::StrAppendFormat(&line, " %7.2f %8.2f %6.3f %6.2f", result->psr, result->apce,
                          result->scale, result->time_ms);
  } else {
    absl::StrAppendFormat(&line, " %7s %8s %6s %6s", "-", "-", "-", "-");
  }
  absl::StrAppend(&line, "  ", iou.has_value() ? absl::StrFormat("%.3f", *iou) : "absent");
  return line;
}

// Opens the frame source of the command line. On failure prints the error and sets `exit_code`.
std::unique_ptr<sequence::SequenceSource> OpenSource(const TrackCommandLine& cl, int& exit_code) {
  if (!cl.seq_dir.empty()) {
    std::error_code ec;
    if (!fs::is_directory(cl.seq_dir, ec)) {
      exit_code = Fail(kExitUsage, absl::StrCat("--seq: no such directory '", cl.seq_dir, "'"));
      return nullptr;
    }
    absl::StatusOr<std::unique_ptr<sequence::DiskSequence>> disk =
        sequence::DiskSequence::Open(cl.seq_dir);
    if (!disk.ok()) {
      // Not a sequence directory at all (no img/ or groundtruth.txt) is a usage error; a broken
      // one (bad ground truth, frame count mismatch) a runtime error.
      const bool usage = disk.status().code() == absl::StatusCode::kNotFound;
      exit_code = Fail(usage ? kExitUsage : kExitFailure,
                       absl::StrCat("--seq: ", disk.status().ToString()));
      return nullptr;
    }
    return std::move(*disk);
  }
  absl::StatusOr<std::unique_ptr<sequence::SyntheticSequence>> synthetic =
      sequence::MakeBuiltinSynthetic(cl.synthetic);
  if (!synthetic.ok()) {
    exit_code = Fail(kExitFailure, synthetic.status().ToString());
    return nullptr;
  }
  return std::move(*synthetic);
}

// Runs the whole tool on a parsed command line; returns the exit code.
int Run(const TrackCommandLine& cl) {
  const auto wall_start = std::chrono::steady_clock::now();

  int exit_code = kExitOk;
  std::unique_ptr<sequence::SequenceSource> source = OpenSource(cl, exit_code);
  if (source == nullptr) return exit_code;
  const int num_frames = cl.max_frames > 0 ? std::min(cl.max_frames, source->size())
                                           : source->size();
  if (num_frames < 1) return Fail(kExitFailure, "the sequence has no frames");

  // The detector: a missing file is a usage error, a broken one a runtime error.
  std::shared_ptr<const DetectorModel> detector;
  if (!cl.detector.empty()) {
    absl::StatusOr<DetectorModel> model = ReadDetectorModel(cl.detector);
    if (!model.ok()) {
      const bool usage = model.status().code() == absl::StatusCode::kNotFound;
      return Fail(usage ? kExitUsage : kExitFailure,
                  absl::StrCat("--detector: ", model.status().message()));
    }
    detector = std::make_shared<const DetectorModel>(*std::move(model));
  }

  // The init frame and box (none when the detector starts the tracker: init_frame -1).
  std::vector<sequence::GroundTruthBox> ground_truth(num_frames);
  for (int i = 0; i < num_frames; ++i) ground_truth[i] = source->GroundTruth(i);
  int init_frame = 0;
  cv::Rect2f init_box;
  if (cl.init.has_value()) {
    init_box = *cl.init;
  } else if (detector != nullptr) {
    init_frame = -1;
  } else {
    while (init_frame < num_frames && !ground_truth[init_frame].has_value()) ++init_frame;
    if (init_frame == num_frames) {
      return Fail(kExitUsage, absl::StrCat("no ground truth in the first ", num_frames,
                                           " frames to start from; give --init x,y,w,h"));
    }
    init_box = *ground_truth[init_frame];
  }

  kernels::BackendOptions backend_options;
  backend_options.kind = cl.backend;
  backend_options.device_index = cl.device;
  backend_options.profile = cl.profile;
  kernels::Result<std::unique_ptr<kernels::Backend>> backend =
      kernels::CreateBackend(backend_options);
  if (!backend.ok()) return Fail(kExitFailure, backend.status().ToString());
  const std::shared_ptr<kernels::Backend> shared_backend(*std::move(backend));
  absl::StatusOr<std::unique_ptr<Tracker>> tracker = Tracker::Create(cl.tracker, shared_backend);
  if (!tracker.ok()) return Fail(kExitFailure, tracker.status().ToString());
  if (detector != nullptr) {
    if (absl::Status s = (*tracker)->SetDetector(detector); !s.ok()) {
      return Fail(kExitFailure, absl::StrCat("--detector: ", s.ToString()));
    }
  }

  std::error_code ec;
  fs::create_directories(cl.out_dir, ec);
  if (ec) {
    return Fail(kExitFailure, absl::StrCat("cannot create --out '", cl.out_dir, "': ",
                                           ec.message()));
  }
  const std::string video_path = (fs::path(cl.out_dir) / "track.avi").string();
  const std::string strip_path = (fs::path(cl.out_dir) / "strip.png").string();
  const std::string boxes_path = (fs::path(cl.out_dir) / "boxes.txt").string();
  cv::VideoWriter video;
  bool video_failed = !cl.video;  // true once we gave up on the video (or never wanted it)
  cv::Size video_size;

  const std::vector<int> sheet_frames = EvenlySpaced(num_frames, kSheetFrames);
  std::vector<cv::Mat> tiles;
  std::vector<std::optional<cv::Rect2f>> results(num_frames);
  std::vector<double> update_ms;
  int num_tracking = 0, num_uncertain = 0, num_lost = 0, num_searching = 0;
  int detected_frame = -1;  // the frame the detector started the tracker on
  cv::Size frame_size;

  if (!cl.quiet) std::cout << kFrameHeader << "\n";
  for (int i = 0; i < num_frames; ++i) {
    absl::StatusOr<cv::Mat> frame = source->Frame(i);
    if (!frame.ok()) {
      return Fail(kExitFailure, absl::StrCat("frame ", i, ": ", frame.status().ToString()));
    }
    if (i == 0) frame_size = frame->size();

    FrameState state = FrameState::kBeforeInit;
    std::optional<cv::Rect2f> drawn_box;  // what the annotation shows (the last box when lost)
    std::optional<TrackResult> result;
    if (i == init_frame) {
      if (absl::Status s = (*tracker)->Init(*frame, init_box); !s.ok()) {
        return Fail(cl.init.has_value() ? kExitUsage : kExitFailure,
                    absl::StrCat(cl.init.has_value() ? "--init: " : "", "init on frame ", i,
                                 " with box ", FormatBox(init_box), ": ", s.ToString()));
      }
      state = FrameState::kInit;
      drawn_box = results[i] = init_box;
    } else if (i > init_frame) {
      absl::StatusOr<TrackResult> r = (*tracker)->Update(*frame);
      if (!r.ok()) {
        return Fail(kExitFailure, absl::StrCat("frame ", i, ": ", r.status().ToString()));
      }
      result = *r;
      state = StateOf(r->status);
      if (r->status != TrackStatus::kSearching) drawn_box = r->box;  // searching: no box
      if (HasMeasurement(r->status)) results[i] = r->box;
      update_ms.push_back(r->time_ms);
      if (r->detected && detected_frame < 0) {
        detected_frame = i;
        init_box = r->box;
      }
      if (r->status == TrackStatus::kTracking) {
        ++num_tracking;
      } else if (r->status == TrackStatus::kUncertain) {
        ++num_uncertain;
      } else if (r->status == TrackStatus::kSearching) {
        ++num_searching;
      } else {
        ++num_lost;
      }
    }

    std::optional<double> iou;
    if (ground_truth[i].has_value()) {
      iou = results[i].has_value() ? eval::IoU(*results[i], *ground_truth[i]) : 0.0;
    }
    if (!cl.quiet) {
      std::cout << FrameLine(i, state, drawn_box, result, iou)
                << (result.has_value() && result->detected ? "  detected" : "") << "\n";
    }

    // Annotated frame, when the video or the contact sheet needs it.
    const bool sheet_frame =
        std::find(sheet_frames.begin(), sheet_frames.end(), i) != sheet_frames.end();
    if (video_failed && !sheet_frame) continue;
    cv::Mat display = ToDisplayBgr(*frame);
    std::string text = absl::StrCat("frame ", i, "  ", FrameStateName(state));
    if (result.has_value()) absl::StrAppend(&text, absl::StrFormat("  PSR %.2f", result->psr));
    if (result.has_value() && result->detected) absl::StrAppend(&text, " (detected)");
    if (state == FrameState::kBeforeInit) absl::StrAppend(&text, " (before init)");
    if (!ground_truth[i].has_value()) absl::StrAppend(&text, "  (gt absent)");
    AnnotateFrame(display, drawn_box, state, ground_truth[i], text);
    if (!video_failed) {
      if (!video.isOpened()) {
        video_size = display.size();
        video.open(video_path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), kVideoFps,
                   video_size, /*isColor=*/true);
        if (!video.isOpened()) {
          std::cerr << "wingman-track: warning: cannot open a MJPG writer for " << video_path
                    << "; continuing without the video\n";
          video_failed = true;
        }
      }
      if (video.isOpened()) {
        if (display.size() == video_size) {
          video.write(display);
        } else {  // a sequence whose frame size changes: keep the video's size
          cv::Mat resized;
          cv::resize(display, resized, video_size, 0, 0, cv::INTER_AREA);
          video.write(resized);
        }
      }
    }
    if (sheet_frame) {
      const int tile_width = std::min(kMaxTileWidth, display.cols);
      const int tile_height =
          std::max(1, static_cast<int>(std::lround(display.rows * tile_width /
                                                   static_cast<double>(display.cols))));
      cv::Mat tile;
      cv::resize(display, tile, cv::Size(tile_width, tile_height), 0, 0, cv::INTER_AREA);
      tiles.push_back(tile);
    }
  }
  const bool wrote_video = video.isOpened();
  video.release();

  // Outputs.
  if (absl::Status s = sequence::WriteGroundTruthFile(boxes_path, results); !s.ok()) {
    return Fail(kExitFailure, s.ToString());
  }
  if (!tiles.empty()) {
    const cv::Mat sheet = ContactSheet(tiles, kSheetColumns, tiles[0].cols);
    bool written = false;
    try {
      written = cv::imwrite(strip_path, sheet);
    } catch (const cv::Exception& e) {
      return Fail(kExitFailure, absl::StrCat("cannot write ", strip_path, ": ", e.what()));
    }
    if (!written) return Fail(kExitFailure, absl::StrCat("cannot write ", strip_path));
  }

  // Summary.
  const RunScore score = ScoreRun(results, ground_truth);
  const double median_ms = Percentile(update_ms, 50.0);
  const double p90_ms = Percentile(update_ms, 90.0);
  double total_ms = 0.0;
  for (double ms : update_ms) total_ms += ms;
  const double fps = total_ms > 0.0 ? update_ms.size() * 1000.0 / total_ms : 0.0;
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (update_ms.empty()) {
    std::cout << "note: no Update ran (the init frame is the last frame)\n";
  }
  std::string start;
  if (init_frame >= 0) {
    start = absl::StrFormat("init frame %d box %s", init_frame, FormatBox(init_box));
  } else if (detected_frame >= 0) {
    start = absl::StrFormat("detected on frame %d, box %s", detected_frame, FormatBox(init_box));
  } else {
    start = "the detector did not find the target";
  }
  std::cout << absl::StrFormat("sequence: %s, %d of %d frames, %dx%d; %s\n", source->name(),
                               num_frames, source->size(), frame_size.width, frame_size.height,
                               start);
  std::cout << "backend: " << (*tracker)->backend_name() << "\n";
  std::cout << absl::StrFormat(
      "frames: %d (ground truth present in %d)\n"
      "mean IoU: %.3f   success AUC: %.3f   precision@20px: %.3f\n"
      "status: init %d, tracking %d, uncertain %d, lost %d, searching %d\n"
      "update: median %.2f ms, p90 %.2f ms, %.1f fps (tracker time only); wall %.2f s\n",
      score.frames, score.present_frames, score.mean_iou, score.success_auc, score.precision20,
      init_frame >= 0 ? 1 : 0, num_tracking, num_uncertain, num_lost, num_searching,
      update_ms.empty() ? 0.0 : median_ms, update_ms.empty() ? 0.0 : p90_ms, fps, wall_s);
  std::cout << "outputs:" << (wrote_video ? " " + video_path : "")
            << (tiles.empty() ? "" : " " + strip_path) << " " << boxes_path << "\n";
  if (cl.profile) {
    for (const std::string& line : ProfileLines(shared_backend->TakeProfile(),
                                                (*tracker)->backend_name(), num_frames)) {
      std::cout << line << "\n";
    }
  }
  std::cout << absl::StrFormat(
      "summary: frames=%d present=%d mean_iou=%.3f auc=%.3f precision20=%.3f tracking=%d "
      "uncertain=%d lost=%d searching=%d detected_frame=%d median_ms=%.2f p90_ms=%.2f fps=%.1f "
      "wall_s=%.2f\n",
      score.frames, score.present_frames, score.mean_iou, score.success_auc, score.precision20,
      num_tracking, num_uncertain, num_lost, num_searching, detected_frame,
      update_ms.empty() ? 0.0 : median_ms, update_ms.empty() ? 0.0 : p90_ms, fps, wall_s);
  return kExitOk;
}

}  // namespace
}  // namespace wingman::tools

int main(int argc, char** argv) {
  namespace tools = wingman::tools;
  const std::vector<std::string> args(argv + 1, argv + argc);
  absl::StatusOr<tools::TrackCommandLine> cl = tools::ParseTrackCommandLine(args);
  if (!cl.ok()) {
    std::cerr << "wingman-track: " << cl.status().message() << " (see --help)\n";
    return tools::kExitUsage;
  }
  if (cl->help) {
    std::cout << tools::TrackUsage();
    return tools::kExitOk;
  }
  try {
    return tools::Run(*cl);
  } catch (const std::exception& e) {  // OpenCV throws cv::Exception on I/O trouble
    std::cerr << "wingman-track: " << e.what() << "\n";
    return tools::kExitFailure;
  }
}
