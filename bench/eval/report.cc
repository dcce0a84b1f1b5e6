#include "bench/eval/report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "service/sequence/sequence.h"

namespace wingman::eval {
namespace {

namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const SequenceRun* FindRun(absl::Span<const SequenceRun> runs, const std::string& tracker,
                           const std::string& sequence) {
  for (const SequenceRun& run : runs) {
    if (run.tracker == tracker && run.sequence == sequence) return &run;
  }
  return nullptr;
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return kNaN;
  double sum = 0.0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

absl::Status WriteTextFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::InternalError(absl::StrCat("cannot open ", path, " for writing"));
  out << text;
  out.close();
  if (!out) return absl::InternalError(absl::StrCat("failed writing ", path));
  return absl::OkStatus();
}

absl::Status WritePng(const std::string& path, const cv::Mat& image) {
  try {
    if (!cv::imwrite(path, image)) return absl::InternalError(absl::StrCat("cannot write ", path));
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("cannot write ", path, ": ", e.what()));
  }
  return absl::OkStatus();
}

// --- markdown -------------------------------------------------------------------------------

// One per-sequence table: a row per sequence, a column per tracker, `value` of each run with
// `decimals` decimals ("failed" where the run is missing). With `bold_max`, the best value of a
// row with at least two runs is bold.
template <typename ValueFn>
std::string SequenceTable(absl::Span<const std::string> trackers,
                          absl::Span<const std::string> sequences,
                          absl::Span<const SequenceRun> runs, int decimals, bool bold_max,
                          ValueFn value) {
  std::string md = "| sequence | frames | present |";
  for (const std::string& t : trackers) absl::StrAppend(&md, " ", t, " |");
  absl::StrAppend(&md, "\n|---|---:|---:|");
  for (size_t i = 0; i < trackers.size(); ++i) absl::StrAppend(&md, "---:|");
  absl::StrAppend(&md, "\n");
  for (const std::string& s : sequences) {
    std::vector<const SequenceRun*> row;
    const SequenceRun* any = nullptr;
    int found = 0;
    double best = -std::numeric_limits<double>::infinity();
    for (const std::string& t : trackers) {
      row.push_back(FindRun(runs, t, s));
      if (row.back() == nullptr) continue;
      any = row.back();
      ++found;
      best = std::max(best, value(*row.back()));
    }
    if (any == nullptr) {
      absl::StrAppend(&md, "| ", s, " | | |");
    } else {
      absl::StrAppend(&md, "| ", s, " | ", any->score.frames, " | ", any->score.present_frames,
                      " |");
    }
    for (const SequenceRun* run : row) {
      if (run == nullptr) {
        absl::StrAppend(&md, " failed |");
        continue;
      }
      const double v = value(*run);
      const std::string cell = absl::StrFormat("%.*f", decimals, v);
      const bool bold = bold_max && found > 1 && v == best;
      absl::StrAppend(&md, " ", bold ? "**" : "", cell, bold ? "**" : "", " |");
    }
    absl::StrAppend(&md, "\n");
  }
  return md;
}

// --- plots ----------------------------------------------------------------------------------

struct Series {
  std::string label;
  std::vector<double> y;  // one value per x
};

struct PlotSpec {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<double> x;        // ascending
  std::vector<double> x_ticks;  // where to label the x axis
  bool legend_left = true;      // legend in the bottom left corner, else the bottom right one
};

const cv::Scalar kPalette[] = {
    {40, 40, 220}, {200, 110, 30},  {40, 160, 40}, {160, 40, 160},
    {0, 140, 230}, {120, 120, 120}, {180, 180, 0}, {0, 0, 0},
};

cv::Mat DrawPlot(const PlotSpec& spec, const std::vector<Series>& series) {
  constexpr int kWidth = 640, kHeight = 480;
  constexpr int kLeft = 70, kRight = 20, kTop = 55, kBottom = 60;
  constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
  const cv::Scalar kBlack(0, 0, 0), kGrid(225, 225, 225);
  cv::Mat image(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const int plot_w = kWidth - kLeft - kRight, plot_h = kHeight - kTop - kBottom;
  const double x_min = spec.x.empty() ? 0.0 : spec.x.front();
  const double x_max = spec.x.empty() ? 1.0 : spec.x.back();
  auto to_px = [&](double x, double y) {
    const double fx = x_max > x_min ? (x - x_min) / (x_max - x_min) : 0.0;
    return cv::Point2d(kLeft + fx * plot_w, kTop + (1.0 - std::clamp(y, 0.0, 1.0)) * plot_h);
  };
  // Fixed-point coordinates (4 fractional bits) keep the anti-aliased lines smooth.
  constexpr int kShift = 4;
  auto fixed = [](const cv::Point2d& p) {
    return cv::Point(cvRound(p.x * (1 << kShift)), cvRound(p.y * (1 << kShift)));
  };

  // Grid and tick labels.
  for (int i = 0; i <= 10; ++i) {
    const double y = i / 10.0;
    const cv::Point2d a = to_px(x_min, y), b = to_px(x_max, y);
    cv::line(image, fixed(a), fixed(b), kGrid, 1, cv::LINE_AA, kShift);
    if (i % 2 == 0) {
      cv::putText(image, absl::StrFormat("%.1f", y), cv::Point(kLeft - 35, cvRound(a.y) + 5), kFont,
                  0.4, kBlack, 1, cv::LINE_AA);
    }
  }
  for (double x : spec.x_ticks) {
    const cv::Point2d a = to_px(x, 0.0), b = to_px(x, 1.0);
    cv::line(image, fixed(a), fixed(b), kGrid, 1, cv::LINE_AA, kShift);
    cv::putText(image, absl::StrFormat("%g", x), cv::Point(cvRound(a.x) - 10, kTop + plot_h + 18),
                kFont, 0.4, kBlack, 1, cv::LINE_AA);
  }
  cv::rectangle(image, cv::Point(kLeft, kTop), cv::Point(kLeft + plot_w, kTop + plot_h), kBlack);

  // Labels.
  cv::putText(image, spec.title, cv::Point(kLeft, 22), kFont, 0.6, kBlack, 1, cv::LINE_AA);
  cv::putText(image, spec.x_label, cv::Point(kLeft + plot_w / 2 - 80, kHeight - 15), kFont, 0.5,
              kBlack, 1, cv::LINE_AA);
  cv::putText(image, spec.y_label, cv::Point(10, kTop - 14), kFont, 0.45, kBlack, 1, cv::LINE_AA);

  // Curves.
  for (size_t s = 0; s < series.size(); ++s) {
    const cv::Scalar& color = kPalette[s % std::size(kPalette)];
    const std::vector<double>& y = series[s].y;
    for (size_t i = 1; i < y.size() && i < spec.x.size(); ++i) {
      cv::line(image, fixed(to_px(spec.x[i - 1], y[i - 1])), fixed(to_px(spec.x[i], y[i])), color,
               2, cv::LINE_AA, kShift);
    }
  }

  // Legend, one line per series.
  constexpr int kLineH = 20, kLegendW = 190;
  const int legend_h = static_cast<int>(series.size()) * kLineH + 8;
  const int lx = spec.legend_left ? kLeft + 10 : kLeft + plot_w - kLegendW - 10;
  const int ly = kTop + plot_h - legend_h - 10;
  if (!series.empty()) {
    cv::rectangle(image, cv::Rect(lx, ly, kLegendW, legend_h), cv::Scalar(255, 255, 255),
                  cv::FILLED);
    cv::rectangle(image, cv::Rect(lx, ly, kLegendW, legend_h), kBlack);
  }
  for (size_t s = 0; s < series.size(); ++s) {
    const cv::Scalar& color = kPalette[s % std::size(kPalette)];
    const int y = ly + 4 + static_cast<int>(s) * kLineH + kLineH / 2;
    cv::line(image, cv::Point(lx + 8, y), cv::Point(lx + 38, y), color, 2, cv::LINE_AA);
    cv::putText(image, series[s].label, cv::Point(lx + 46, y + 5), kFont, 0.45, kBlack, 1,
                cv::LINE_AA);
  }
  return image;
}

std::string FormatScore(double v) { return std::isnan(v) ? "n/a" : absl::StrFormat("%.3f", v); }

}  // namespace

std::vector<TrackerSummary> Summarize(absl::Span<const std::string> trackers,
                                      absl::Span<const SequenceRun> runs) {
  std::vector<TrackerSummary> summaries;
  for (const std::string& tracker : trackers) {
    TrackerSummary summary;
    summary.tracker = tracker;
    std::vector<double> auc, p20, auc_all, p20_all, fps, ltp, ltr, ltf;
    std::vector<std::vector<double>> success, precision;
    for (const SequenceRun& run : runs) {
      if (run.tracker != tracker) continue;
      auc.push_back(run.score.success_auc);
      p20.push_back(run.score.precision20);
      auc_all.push_back(run.score.success_auc_all_frames);
      p20_all.push_back(run.score.precision20_all_frames);
      fps.push_back(run.fps);
      ltp.push_back(run.long_term.precision);
      ltr.push_back(run.long_term.recall);
      ltf.push_back(run.long_term.f);
      success.push_back(run.score.success_curve);
      precision.push_back(run.score.precision_curve);
    }
    summary.sequences = static_cast<int>(auc.size());
    summary.mean_success_auc = Mean(auc);
    summary.mean_precision20 = Mean(p20);
    summary.mean_success_auc_all_frames = Mean(auc_all);
    summary.mean_precision20_all_frames = Mean(p20_all);
    summary.median_fps = Median(fps);
    summary.mean_lt_precision = Mean(ltp);
    summary.mean_lt_recall = Mean(ltr);
    summary.mean_lt_f = Mean(ltf);
    // Curves come from ScoreSequence and so always have the same lengths.
    summary.success_curve = MeanCurve(success).value_or(std::vector<double>());
    summary.precision_curve = MeanCurve(precision).value_or(std::vector<double>());
    summaries.push_back(std::move(summary));
  }
  return summaries;
}

std::string FormatResultsCsv(absl::Span<const SequenceRun> runs) {
  std::string csv = absl::StrCat(kResultsCsvHeader, "\n");
  for (const SequenceRun& run : runs) {
    absl::StrAppendFormat(&csv, "%s,%s,%d,%d,%.4f,%.4f,%.1f,%.4f,%.4f,%.4f\n", run.tracker,
                          run.sequence, run.score.frames, run.score.present_frames,
                          run.score.success_auc, run.score.precision20, run.fps,
                          run.long_term.precision, run.long_term.recall, run.long_term.f);
  }
  return csv;
}

std::string FormatSummaryMarkdown(absl::Span<const std::string> trackers,
                                  absl::Span<const std::string> sequences,
                                  absl::Span<const SequenceRun> runs) {
  std::string md = "# wingman-eval summary\n\n";
  absl::StrAppend(
      &md,
      "One-pass evaluation (OPE): each tracker is initialized with the ground-truth box on the "
      "first frame whose ground truth is present and then runs to the end. Success AUC = mean "
      "over the overlap thresholds 0, 0.05, ..., 1 of the share of frames with IoU > threshold; "
      "P@20 = share of frames with center error <= 20 px. Frames whose ground truth is absent "
      "(NaN) are dropped (long-term protocol: UAV20L, LaSOT, got10k); the \"OTB\" columns keep "
      "them in the denominator as failures (OTB toolkit). A frame where the tracker reports the "
      "target lost counts as IoU 0 and infinite center error. fps = Update calls per second of "
      "tracker time (frames are decoded outside the timed span; Init is not timed). Means weight "
      "every sequence equally.\n\n");

  absl::StrAppend(&md, "## Mean over sequences\n\n");
  absl::StrAppend(&md,
                  "| tracker | sequences | mean AUC | mean P@20 | median fps | mean AUC (OTB) | "
                  "mean P@20 (OTB) | mean LT precision | mean LT recall | mean LT F |\n"
                  "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const TrackerSummary& s : Summarize(trackers, runs)) {
    absl::StrAppend(&md, "| ", s.tracker, " | ", s.sequences, " | ",
                    FormatScore(s.mean_success_auc), " | ", FormatScore(s.mean_precision20), " | ",
                    std::isnan(s.median_fps) ? "n/a" : absl::StrFormat("%.1f", s.median_fps), " | ",
                    FormatScore(s.mean_success_auc_all_frames), " | ",
                    FormatScore(s.mean_precision20_all_frames), " | ",
                    FormatScore(s.mean_lt_precision), " | ", FormatScore(s.mean_lt_recall), " | ",
                    FormatScore(s.mean_lt_f), " |\n");
  }

  absl::StrAppend(&md, "\n## Success AUC per sequence\n\n",
                  SequenceTable(trackers, sequences, runs, /*decimals=*/3, /*bold_max=*/true,
                                [](const SequenceRun& r) { return r.score.success_auc; }));
  absl::StrAppend(&md, "\n## Precision at 20 px per sequence\n\n",
                  SequenceTable(trackers, sequences, runs, /*decimals=*/3, /*bold_max=*/true,
                                [](const SequenceRun& r) { return r.score.precision20; }));
  absl::StrAppend(&md, "\n## fps per sequence\n\n",
                  SequenceTable(trackers, sequences, runs, /*decimals=*/1, /*bold_max=*/false,
                                [](const SequenceRun& r) { return r.fps; }));
  absl::StrAppend(
      &md, "\n## Long-term F-score per sequence\n\n",
      "VOT long-term style: a frame is predicted present when the tracker reports a box with "
      "confidence >= a threshold (wingman: the PSR of a measured box; OpenCV trackers: 1 for a "
      "box); precision = mean IoU over predicted-present frames (0 where the target is absent), "
      "recall = mean IoU over frames where it is present; F = max over thresholds of "
      "2 P R / (P + R). Frames after the init frame.\n\n",
      SequenceTable(trackers, sequences, runs, /*decimals=*/3, /*bold_max=*/true,
                    [](const SequenceRun& r) { return r.long_term.f; }));
  absl::StrAppend(&md, "\n## Re-detection delays\n\n",
                  "Frames from each reappearance of the target (ground truth present after an "
                  "absence) until the first reported box with IoU > 0.5; \"never\" when not "
                  "re-acquired before the next absence or the end.\n\n");
  bool any_reappearance = false;
  for (const SequenceRun& run : runs) any_reappearance |= !run.long_term.reappearances.empty();
  if (!any_reappearance) {
    absl::StrAppend(&md, "No sequence has a reappearance.\n");
  } else {
    absl::StrAppend(&md, "| sequence | reappears at frame (1-based) |");
    for (const std::string& t : trackers) absl::StrAppend(&md, " ", t, " |");
    absl::StrAppend(&md, "\n|---|---:|");
    for (size_t i = 0; i < trackers.size(); ++i) absl::StrAppend(&md, "---:|");
    absl::StrAppend(&md, "\n");
    for (const std::string& s : sequences) {
      const SequenceRun* any = nullptr;
      for (const std::string& t : trackers) {
        if (const SequenceRun* r = FindRun(runs, t, s); r != nullptr) any = r;
      }
      if (any == nullptr) continue;
      for (size_t k = 0; k < any->long_term.reappearances.size(); ++k) {
        absl::StrAppend(&md, "| ", s, " | ", any->long_term.reappearances[k] + 1, " |");
        for (const std::string& t : trackers) {
          const SequenceRun* r = FindRun(runs, t, s);
          if (r == nullptr || k >= r->long_term.redetection_delays.size()) {
            absl::StrAppend(&md, " failed |");
            continue;
          }
          const int d = r->long_term.redetection_delays[k];
          absl::StrAppend(&md, " ", d < 0 ? std::string("never") : absl::StrCat(d), " |");
        }
        absl::StrAppend(&md, "\n");
      }
    }
  }
  return md;
}

std::string FormatStartsCsv(absl::Span<const SequenceRun> start_runs) {
  std::string csv = absl::StrCat(kStartsCsvHeader, "\n");
  for (const SequenceRun& r : start_runs) {
    absl::StrAppend(&csv, absl::StrFormat("%s,%s,%d,%.3f,%.4f,%.4f,%.4f\n", r.tracker, r.sequence,
                                          r.start, r.start_offset_px, r.score.success_auc,
                                          r.score.precision20, r.long_term.f));
  }
  return csv;
}

std::string FormatStartsMarkdown(absl::Span<const std::string> trackers,
                                 absl::Span<const std::string> sequences,
                                 absl::Span<const SequenceRun> start_runs, int starts) {
  // auc[tracker][start][sequence]; NaN where that run is missing (it failed).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::vector<std::vector<double>>> auc(
      trackers.size(),
      std::vector<std::vector<double>>(starts, std::vector<double>(sequences.size(), nan)));
  for (const SequenceRun& r : start_runs) {
    const auto t = std::find(trackers.begin(), trackers.end(), r.tracker);
    const auto q = std::find(sequences.begin(), sequences.end(), r.sequence);
    if (t == trackers.end() || q == sequences.end() || r.start < 0 || r.start >= starts) continue;
    auc[t - trackers.begin()][r.start][q - sequences.begin()] = r.score.success_auc;
  }
  auto mean = [](const std::vector<double>& v) {
    double sum = 0.0;
    int n = 0;
    for (const double x : v) {
      if (std::isnan(x)) continue;
      sum += x;
      ++n;
    }
    return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
  };
  auto range = [](const std::vector<double>& v) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const double x : v) {
      if (std::isnan(x)) continue;
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
    return lo <= hi ? absl::StrFormat("%.3f-%.3f", lo, hi) : std::string("n/a");
  };

  std::string md = absl::StrFormat(
      "\n## Starting boxes\n\nEach tracker ran from %d starting boxes: the ground truth (start 0, "
      "the runs above) and the ground truth moved by",
      starts);
  for (int k = 1; k < starts; ++k) {
    absl::StrAppend(&md, k > 1 ? "," : "", absl::StrFormat(" %+.3f", StartOffsetPx(k)));
  }
  absl::StrAppend(&md,
                  " px in x and in y. A tracker that bifurcates (takes one of two near-equal "
                  "peaks, is lost or not) moves with such offsets; the mean over the starts is "
                  "the measure to compare two trackers, builds or backends by.\n\n");
  absl::StrAppend(&md, "| tracker |");
  for (int k = 0; k < starts; ++k) {
    absl::StrAppend(&md, absl::StrFormat(" %+.3f |", StartOffsetPx(k)));
  }
  absl::StrAppend(&md, " mean over starts | range |\n|---|");
  for (int k = 0; k < starts + 2; ++k) absl::StrAppend(&md, "---:|");
  absl::StrAppend(&md, "\n");
  for (size_t t = 0; t < trackers.size(); ++t) {
    std::vector<double> per_start(starts);
    for (int k = 0; k < starts; ++k) per_start[k] = mean(auc[t][k]);
    absl::StrAppend(&md, "| ", trackers[t], " |");
    for (const double v : per_start) absl::StrAppend(&md, " ", FormatScore(v), " |");
    absl::StrAppend(&md, " **", FormatScore(mean(per_start)), "** | ", range(per_start), " |\n");
  }
  absl::StrAppend(&md, "\nSuccess AUC per sequence, mean over the starts (range):\n\n| sequence |");
  for (const std::string& t : trackers) absl::StrAppend(&md, " ", t, " |");
  absl::StrAppend(&md, "\n|---|");
  for (size_t t = 0; t < trackers.size(); ++t) absl::StrAppend(&md, "---:|");
  absl::StrAppend(&md, "\n");
  for (size_t q = 0; q < sequences.size(); ++q) {
    absl::StrAppend(&md, "| ", sequences[q], " |");
    for (size_t t = 0; t < trackers.size(); ++t) {
      std::vector<double> v(starts);
      for (int k = 0; k < starts; ++k) v[k] = auc[t][k][q];
      absl::StrAppend(&md, " ", FormatScore(mean(v)), " (", range(v), ") |");
    }
    absl::StrAppend(&md, "\n");
  }
  return md;
}

cv::Mat DrawSuccessPlot(absl::Span<const TrackerSummary> summaries) {
  PlotSpec spec;
  spec.title = "Success plots of OPE";
  spec.x_label = "Overlap threshold";
  spec.y_label = "Success rate";
  spec.x = OverlapThresholds();
  spec.x_ticks = {0.0, 0.2, 0.4, 0.6, 0.8, 1.0};
  spec.legend_left = true;  // where the OTB toolkit puts it
  std::vector<Series> series;
  for (const TrackerSummary& s : summaries) {
    if (s.success_curve.empty()) continue;
    series.push_back(
        {absl::StrFormat("%s [%.3f]", s.tracker, Auc(s.success_curve)), s.success_curve});
  }
  return DrawPlot(spec, series);
}

cv::Mat DrawPrecisionPlot(absl::Span<const TrackerSummary> summaries) {
  PlotSpec spec;
  spec.title = "Precision plots of OPE";
  spec.x_label = "Location error threshold (px)";
  spec.y_label = "Precision";
  for (int t = 0; t <= kMaxLocationErrorPx; ++t) spec.x.push_back(t);
  spec.x_ticks = {0, 10, 20, 30, 40, 50};
  spec.legend_left = false;  // precision curves rise fastest on the left
  std::vector<Series> series;
  for (const TrackerSummary& s : summaries) {
    if (s.precision_curve.empty()) continue;
    const int at = static_cast<int>(kPrecisionThresholdPx);
    series.push_back(
        {absl::StrFormat("%s [%.3f]", s.tracker, s.precision_curve[at]), s.precision_curve});
  }
  return DrawPlot(spec, series);
}

absl::Status WriteOtbResultFile(const std::string& path, absl::Span<const OptionalBox> boxes) {
  return sequence::WriteGroundTruthFile(path, boxes);
}

absl::Status WriteReports(const std::string& out_dir, absl::Span<const std::string> trackers,
                          absl::Span<const std::string> sequences,
                          absl::Span<const SequenceRun> runs,
                          absl::Span<const SequenceRun> start_runs, int starts) {
  const fs::path out(out_dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot create ", out_dir, ": ", ec.message()));

  if (absl::Status s = WriteTextFile((out / "results.csv").string(), FormatResultsCsv(runs));
      !s.ok()) {
    return s;
  }
  std::string summary = FormatSummaryMarkdown(trackers, sequences, runs);
  if (starts > 1) {
    absl::StrAppend(&summary, FormatStartsMarkdown(trackers, sequences, start_runs, starts));
    if (absl::Status s = WriteTextFile((out / "starts.csv").string(), FormatStartsCsv(start_runs));
        !s.ok()) {
      return s;
    }
  }
  if (absl::Status s = WriteTextFile((out / "summary.md").string(), summary); !s.ok()) return s;
  const std::vector<TrackerSummary> summaries = Summarize(trackers, runs);
  if (absl::Status s = WritePng((out / "success_plot.png").string(), DrawSuccessPlot(summaries));
      !s.ok()) {
    return s;
  }
  if (absl::Status s =
          WritePng((out / "precision_plot.png").string(), DrawPrecisionPlot(summaries));
      !s.ok()) {
    return s;
  }
  for (const SequenceRun& run : runs) {
    const fs::path dir = out / "results" / run.tracker;
    fs::create_directories(dir, ec);
    if (ec) {
      return absl::InternalError(absl::StrCat("cannot create ", dir.string(), ": ", ec.message()));
    }
    if (absl::Status s = WriteOtbResultFile((dir / (run.sequence + ".txt")).string(), run.boxes);
        !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

}  // namespace wingman::eval
