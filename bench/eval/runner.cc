#include "bench/eval/runner.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "bench/eval/report.h"

namespace wingman::eval {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

absl::Status Annotate(const absl::Status& status, const std::string& context) {
  return absl::Status(status.code(), absl::StrCat(context, ": ", status.message()));
}

}  // namespace

double StartOffsetPx(int k) {
  if (k <= 0) return 0.0;
  const double step = 0.001 * ((k + 1) / 2);
  return k % 2 == 1 ? step : -step;
}

absl::StatusOr<SequenceRun> RunSequence(TrackerAdapter& tracker,
                                        const sequence::SequenceSource& sequence,
                                        double start_offset_px) {
  const std::vector<OptionalBox> ground_truth = sequence.AllGroundTruth();
  const auto first_present = std::find_if(ground_truth.begin(), ground_truth.end(),
                                          [](const OptionalBox& b) { return b.has_value(); });
  if (first_present == ground_truth.end()) {
    return absl::FailedPreconditionError(
        absl::StrCat(sequence.name(), ": no frame has ground truth to initialize on"));
  }

  SequenceRun run;
  run.tracker = tracker.name();
  run.sequence = sequence.name();
  run.start_offset_px = start_offset_px;
  run.init_frame = static_cast<int>(first_present - ground_truth.begin());
  run.boxes.assign(ground_truth.size(), std::nullopt);
  run.confidences.assign(ground_truth.size(), 0.f);

  const std::string where = absl::StrCat(tracker.name(), " on ", sequence.name(), " frame ");
  {
    absl::StatusOr<cv::Mat> frame = sequence.Frame(run.init_frame);
    if (!frame.ok()) return Annotate(frame.status(), absl::StrCat(where, run.init_frame));
    cv::Rect2f box = **first_present;
    box.x += static_cast<float>(start_offset_px);
    box.y += static_cast<float>(start_offset_px);
    const absl::Status init = tracker.Init(*frame, box);
    if (!init.ok()) return Annotate(init, absl::StrCat(where, run.init_frame, " (init)"));
    run.boxes[run.init_frame] = box;
    run.confidences[run.init_frame] = 1.f;
  }

  Clock::duration tracker_time{0};
  for (int i = run.init_frame + 1; i < sequence.size(); ++i) {
    absl::StatusOr<cv::Mat> frame = sequence.Frame(i);  // decoded outside the timed span
    if (!frame.ok()) return Annotate(frame.status(), absl::StrCat(where, i));
    const Clock::time_point start = Clock::now();
    absl::StatusOr<TrackerOutput> output = tracker.Update(*frame);
    tracker_time += Clock::now() - start;
    if (!output.ok()) return Annotate(output.status(), absl::StrCat(where, i));
    run.boxes[i] = output->box;
    run.confidences[i] = output->confidence;
    ++run.updates;
  }
  run.update_seconds = std::chrono::duration<double>(tracker_time).count();
  run.fps = run.update_seconds > 0.0 ? run.updates / run.update_seconds : 0.0;

  absl::StatusOr<SequenceScore> score = ScoreSequence(run.boxes, ground_truth);
  if (!score.ok()) return score.status();
  run.score = *std::move(score);
  absl::StatusOr<LongTermScore> long_term =
      ScoreLongTerm(run.boxes, run.confidences, ground_truth, run.init_frame);
  if (!long_term.ok()) return long_term.status();
  run.long_term = *std::move(long_term);
  return run;
}

absl::StatusOr<std::vector<std::string>> ResolveSequences(const EvalOptions& options) {
  if (options.trackers.empty()) return absl::InvalidArgumentError("no tracker given");
  for (const std::string& name : options.trackers) {
    if (!IsKnownTracker(name)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unknown tracker '", name, "' (known: ", absl::StrJoin(TrackerNames(), ", "), ")"));
    }
  }
  if (options.out_dir.empty()) return absl::InvalidArgumentError("no output directory given");
  if (options.starts < 1 || options.starts > kMaxStarts) {
    return absl::InvalidArgumentError(
        absl::StrCat("starts must be in [1, ", kMaxStarts, "], got ", options.starts));
  }
  absl::StatusOr<std::vector<std::string>> available = sequence::ListSequences(options.data_dir);
  if (!available.ok()) return available.status();
  if (options.sequences.empty()) {
    if (available->empty()) {
      return absl::NotFoundError(
          absl::StrCat("no sequence (img/ + groundtruth.txt) in ", options.data_dir));
    }
    return *available;
  }
  std::vector<std::string> names;
  for (const std::string& name : options.sequences) {
    if (std::find(available->begin(), available->end(), name) == available->end()) {
      return absl::NotFoundError(absl::StrCat("unknown sequence '", name, "' in ", options.data_dir,
                                              " (available: ", absl::StrJoin(*available, ", "),
                                              ")"));
    }
    if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  }
  return names;
}

absl::Status RunEvaluation(const EvalOptions& options, std::ostream& progress) {
  absl::StatusOr<std::vector<std::string>> names = ResolveSequences(options);
  if (!names.ok()) return names.status();

  std::vector<std::string> trackers;  // duplicates removed, order kept
  for (const std::string& t : options.trackers) {
    if (std::find(trackers.begin(), trackers.end(), t) == trackers.end()) trackers.push_back(t);
  }

  std::vector<SequenceRun> runs;        // start 0: the standard one-pass evaluation
  std::vector<SequenceRun> start_runs;  // every start, when options.starts > 1
  absl::Status first_error;
  const int total = static_cast<int>(trackers.size() * names->size()) * options.starts;
  const int width = static_cast<int>(absl::StrCat(total).size());  // aligns the progress lines
  int done = 0;
  for (const std::string& name : *names) {
    absl::StatusOr<std::unique_ptr<sequence::DiskSequence>> seq =
        sequence::DiskSequence::Open((fs::path(options.data_dir) / name).string());
    for (const std::string& tracker_name : trackers) {
      for (int start = 0; start < options.starts; ++start) {
        ++done;
        const double offset = StartOffsetPx(start);
        absl::StatusOr<SequenceRun> run = absl::UnknownError("not run");
        if (!seq.ok()) {
          run = seq.status();
        } else if (absl::StatusOr<std::unique_ptr<TrackerAdapter>> tracker =
                       CreateTrackerAdapter(tracker_name);
                   !tracker.ok()) {
          run = tracker.status();
        } else {
          run = RunSequence(**tracker, **seq, offset);
        }
        const std::string label =
            options.starts > 1 ? absl::StrFormat("%s %+.3f px", name, offset) : name;
        if (!run.ok()) {
          progress << absl::StrFormat("[%*d/%d] %-8s %-26s FAILED: %s\n", width, done, total,
                                      tracker_name, label, run.status().ToString());
          if (first_error.ok()) first_error = run.status();
          continue;
        }
        run->start = start;
        progress << absl::StrFormat(
            "[%*d/%d] %-8s %-26s %5d frames  AUC %.3f  P@20 %.3f  %8.1f fps  LT F %.3f\n", width,
            done, total, tracker_name, label, run->score.frames, run->score.success_auc,
            run->score.precision20, run->fps, run->long_term.f);
        progress.flush();
        if (options.starts > 1) start_runs.push_back(*run);
        if (start == 0) runs.push_back(*std::move(run));
      }
    }
  }

  const absl::Status written =
      WriteReports(options.out_dir, trackers, *names, runs, start_runs, options.starts);
  if (!written.ok()) return written;
  progress << "reports written to " << options.out_dir << "\n";
  return first_error;
}

}  // namespace wingman::eval
