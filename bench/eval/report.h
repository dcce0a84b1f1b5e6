// Reports of an evaluation (runner.h): results.csv, summary.md, the OPE success and precision
// plots (PNG) and OTB-format result files, all under one output directory:
//
//   <out>/results.csv                    one row per tracker and sequence (kResultsCsvHeader)
//   <out>/summary.md                     per-sequence tables and per-tracker means
//   <out>/success_plot.png               success rate vs overlap threshold, AUC in the legend
//   <out>/precision_plot.png             precision vs location error threshold 0..50 px
//   <out>/results/<tracker>/<seq>.txt    per-frame boxes, OTB format (see WriteOtbResultFile)
//   <out>/starts.csv                     with several starts: one row per tracker, sequence and
//                                        start (kStartsCsvHeader); summary.md then ends with
//                                        the spread over the starts
//
// Curves and means per tracker are over the sequences it ran on, every sequence weighted equally.
#ifndef WINGMAN_BENCH_EVAL_REPORT_H_
#define WINGMAN_BENCH_EVAL_REPORT_H_

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "service/sequence/metrics.h"
#include "bench/eval/runner.h"

namespace wingman::eval {

// Header line of results.csv (no newline).
inline constexpr char kResultsCsvHeader[] =
    "tracker,sequence,frames,present_frames,success_auc,precision20,fps,lt_precision,lt_recall,"
    "lt_f";

// Header line of starts.csv (no newline).
inline constexpr char kStartsCsvHeader[] =
    "tracker,sequence,start,offset_px,success_auc,precision20,lt_f";

// One tracker's results averaged over the sequences it ran on.
struct TrackerSummary {
  std::string tracker;
  int sequences = 0;                         // runs that went into the means
  double mean_success_auc = 0.0;             // absent frames dropped
  double mean_precision20 = 0.0;             // absent frames dropped
  double mean_success_auc_all_frames = 0.0;  // OTB toolkit: absent frames kept as failures
  double mean_precision20_all_frames = 0.0;  // OTB toolkit: absent frames kept as failures
  double median_fps = 0.0;                   // median over sequences of the per-sequence fps
  double mean_lt_precision = 0.0;            // long-term measures (longterm_metrics.h)
  double mean_lt_recall = 0.0;
  double mean_lt_f = 0.0;
  std::vector<double> success_curve;         // mean of the per-sequence success curves
  std::vector<double> precision_curve;       // mean of the per-sequence precision curves
};

// Summaries of `trackers` (in that order) from `runs`; a tracker without runs has sequences = 0,
// NaN means and empty curves.
std::vector<TrackerSummary> Summarize(absl::Span<const std::string> trackers,
                                      absl::Span<const SequenceRun> runs);

// results.csv text: the header, then one row per run in the given order, each line ending in '\n'.
// success_auc, precision20 and the lt_ columns with 4 decimals, fps with 1.
std::string FormatResultsCsv(absl::Span<const SequenceRun> runs);

// summary.md text: per-sequence tables (rows: `sequences`, columns: `trackers`) of success AUC,
// precision at 20 px, fps and long-term F, the re-detection delays, then the per-tracker means.
std::string FormatSummaryMarkdown(absl::Span<const std::string> trackers,
                                  absl::Span<const std::string> sequences,
                                  absl::Span<const SequenceRun> runs);

// starts.csv text: the header, then one row per run (every start), in the given order.
std::string FormatStartsCsv(absl::Span<const SequenceRun> start_runs);

// The summary.md section on the starts: per tracker the mean AUC over sequences from each start,
// their mean and range; per sequence each tracker's mean over the starts and its range.
std::string FormatStartsMarkdown(absl::Span<const std::string> trackers,
                                 absl::Span<const std::string> sequences,
                                 absl::Span<const SequenceRun> start_runs, int starts);

// The success plot image (BGR, 8-bit): mean success curve per tracker, "name [AUC]" legend.
cv::Mat DrawSuccessPlot(absl::Span<const TrackerSummary> summaries);

// The precision plot image (BGR, 8-bit): mean precision curve per tracker over 0..50 px,
// "name [precision at 20 px]" legend.
cv::Mat DrawPrecisionPlot(absl::Span<const TrackerSummary> summaries);

// Writes one result box per frame in the OTB format: "x,y,w,h" 1-based top-left, one line per
// frame; frames without a box (lost, or before the tracker was initialized) are written as
// "NaN,NaN,NaN,NaN", which the OTB, pysot and got10k toolkits score as failures, as we do.
// INTERNAL when the file cannot be written.
absl::Status WriteOtbResultFile(const std::string& path, absl::Span<const OptionalBox> boxes);

// Writes all reports listed at the top of this file to `out_dir` (created as needed): the
// standard ones from `runs` (start 0), and with starts > 1 starts.csv and the summary's section
// on the starts from `start_runs` (every start). INTERNAL when a directory or file cannot be
// written.
absl::Status WriteReports(const std::string& out_dir, absl::Span<const std::string> trackers,
                          absl::Span<const std::string> sequences,
                          absl::Span<const SequenceRun> runs,
                          absl::Span<const SequenceRun> start_runs = {}, int starts = 1);

}  // namespace wingman::eval

#endif  // WINGMAN_BENCH_EVAL_REPORT_H_
