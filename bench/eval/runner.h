// One-pass evaluation (OPE) runs: each tracker over each sequence, scored and written as reports.
//
// Protocol of one run (tracker x sequence):
//   - The tracker is initialized on the first frame whose ground truth is present, with that box.
//     Frames before it have absent ground truth, so they are not scored either way; their result
//     is "no box".
//   - The init frame's result is the init box (OTB convention: it is scored, with IoU 1).
//   - Every later frame is decoded first, then only the tracker's Update is timed. A frame where
//     the tracker reports the target lost has no result box (scored IoU 0, center error inf).
//   - fps = number of Update calls / wall time spent in them (Init is not timed: it is a one-off
//     training step, not per-frame work, and the sequences are short).
//   - Scoring: metrics.h ScoreSequence (frames with absent ground truth dropped), and the
//     long-term measures of longterm_metrics.h from the boxes and their confidences.
//   - With EvalOptions::starts = N > 1, each tracker also runs N - 1 more times on each sequence
//     from the init box moved by StartOffsetPx(1..N-1) in x and in y (sub-pixel: +0.001,
//     -0.001, +0.002 px, ...). The reports keep the standard run (start 0) and add the spread
//     over the starts (report.h, starts.csv): a tracker whose result moves with a thousandth of
//     a pixel bifurcates, and one run says little about it, or about two builds or backends.
#ifndef WINGMAN_BENCH_EVAL_RUNNER_H_
#define WINGMAN_BENCH_EVAL_RUNNER_H_

#include <ostream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "service/sequence/metrics.h"
#include "bench/eval/longterm_metrics.h"
#include "bench/eval/trackers.h"
#include "service/sequence/sequence.h"

namespace wingman::eval {

// What wingman-eval is asked to do.
struct EvalOptions {
  std::string data_dir;                // directory of OTB/UAV123-layout sequences
  std::vector<std::string> sequences;  // sequence names under data_dir; empty = all of them
  std::vector<std::string> trackers;   // tracker names (trackers.h TrackerNames())
  std::string out_dir;                 // where the reports go (created if needed)
  int starts = 1;                      // starting boxes per tracker and sequence (1..kMaxStarts)
};

inline constexpr int kMaxStarts = 99;

// The offset of start k, in pixels, added to the init box's x and y: 0 for k = 0, then +0.001,
// -0.001, +0.002, -0.002, ... (k = 1, 2, 3, 4, ...).
double StartOffsetPx(int k);

// One tracker run on one sequence.
struct SequenceRun {
  std::string tracker;
  std::string sequence;
  std::vector<OptionalBox> boxes;  // per frame: the result box, nullopt when lost / before init
  std::vector<float> confidences;  // per frame: the tracker's confidence (0 before init)
  SequenceScore score;
  LongTermScore long_term;         // longterm_metrics.h
  int start = 0;                   // which start (EvalOptions::starts); 0 = the ground-truth box
  double start_offset_px = 0.0;    // StartOffsetPx(start)
  int init_frame = 0;           // 0-based index of the frame the tracker was initialized on
  int updates = 0;              // Update calls
  double update_seconds = 0.0;  // wall time spent in them
  double fps = 0.0;             // updates / update_seconds (0 when there were none)
};

// Runs `tracker` over `sequence` (see the protocol above), initialized with the first ground-truth
// box moved by `start_offset_px` in x and in y (the init frame's result is that box).
// FAILED_PRECONDITION when no frame has ground truth; frame and tracker errors are passed
// through, prefixed with the frame index.
absl::StatusOr<SequenceRun> RunSequence(TrackerAdapter& tracker,
                                        const sequence::SequenceSource& sequence,
                                        double start_offset_px = 0.0);

// Checks `options` before anything runs: at least one tracker, every tracker name known, the data
// directory exists, each requested sequence is in it (or, with none requested, it holds at least
// one), starts in [1, kMaxStarts]. Returns the sequence names to run, in the order given
// (duplicates removed). NOT_FOUND for a missing data directory or sequence, INVALID_ARGUMENT for
// the rest.
absl::StatusOr<std::vector<std::string>> ResolveSequences(const EvalOptions& options);

// Runs every tracker over every sequence (from every start), printing one progress line per run
// to `progress`, then writes all reports (report.h WriteReports) to options.out_dir. A run that
// fails is reported on `progress` and left out of the reports; the first such error is returned
// after the reports are written. Errors of ResolveSequences are returned before anything runs.
absl::Status RunEvaluation(const EvalOptions& options, std::ostream& progress);

}  // namespace wingman::eval

#endif  // WINGMAN_BENCH_EVAL_RUNNER_H_
