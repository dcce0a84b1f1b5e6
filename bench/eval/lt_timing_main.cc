// wingman-lt-timing: frame times of the long-term machinery on the CPU backend.
//
//   wingman-lt-timing [--width 1280 --height 720] [--reps 3] [--seq DIR ...]
//   wingman-lt-timing --trace DIR     (one line per frame of DIR: status, PSR, APCE, TS, IoU;
//                                      --trace-short-term DIR: the same with long_term off)
//   wingman-lt-timing [--width W --height H] --write-synthetic DIR   (synthetic day/thermal,
//       seeds 1-3, at --width x --height, in the OTB layout under DIR, for wingman-eval)
//
// (1) The synthetic day sequence rendered at the given size (target scaled with the frame, pole
//     occlusion, exit and re-entry): per-frame Update times, median and worst over all frames,
//     over the frames that ran a block search, and over the other frames without a measurement.
// (2) The cost of the long-term machinery where nothing is lost: the synthetic frames before the
//     occlusion (and each --seq sequence, all frames), long_term on and off in alternating runs,
//     the mean and the median over frames of the Update time, median over runs; the cost is the
//     ratio of the means (the throughput), the median's shown beside it. For a --seq sequence
//     with a loss, the frames that ran a block search too (median and worst over the runs).
// Frames are rendered or decoded outside the timed span (Update's own time_ms is used).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "service/sequence/metrics.h"
#include "service/sequence/sequence.h"
#include "service/sequence/synthetic.h"
#include "service/tracker/tracker.h"

namespace {

using wingman::TrackerOptions;
using wingman::TrackResult;
using wingman::TrackStatus;

struct Times {
  double init_ms = 0.0;  // Init on the first frame (a new frame size: the backend's buffers)
  std::vector<double> all, block, lost;
  std::vector<std::pair<double, std::string>> slowest;  // (ms, "frame N status"), worst first
  std::vector<std::pair<int, std::string>> changes;     // (frame, status) where the status changed
  std::vector<double> ious;                              // per present frame (0 without a box)
};

double Max(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }

// Runs the tracker over frames [0, end) of `seq` (init on frame 0's ground truth).
bool Run(const wingman::sequence::SequenceSource& seq, int end, const TrackerOptions& options,
         Times* times) {
  auto tracker = wingman::Tracker::Create(options);
  auto first = seq.Frame(0);
  const auto box = seq.GroundTruth(0);
  if (!tracker.ok() || !first.ok() || !box) return false;
  const auto t0 = std::chrono::steady_clock::now();
  if (!(*tracker)->Init(*first, *box).ok()) return false;
  times->init_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (int i = 1; i < end; ++i) {
    auto frame = seq.Frame(i);
    if (!frame.ok()) return false;
    auto r = (*tracker)->Update(*frame);
    if (!r.ok()) {
      std::fprintf(stderr, "frame %d: %s\n", i, r.status().ToString().c_str());
      return false;
    }
    times->all.push_back(r->time_ms);
    const std::string name = wingman::TrackStatusName(r->status);
    if (times->changes.empty() || times->changes.back().second != name) {
      times->changes.emplace_back(i, name);
    }
    if (const auto gt = seq.GroundTruth(i); gt) {
      times->ious.push_back(wingman::HasMeasurement(r->status) ? wingman::eval::IoU(r->box, *gt) : 0.0);
    }
    times->slowest.emplace_back(r->time_ms, "frame " + std::to_string(i) + " " +
                                                wingman::TrackStatusName(r->status) +
                                                (r->redetected ? " (re-detected)" : ""));
    if (r->blocks_searched > 0) {
      times->block.push_back(r->time_ms);
    } else if (!wingman::HasMeasurement(r->status)) {
      times->lost.push_back(r->time_ms);
    }
  }
  return true;
}

// Per-frame ms with long_term on and off, alternating runs: the median frame and the mean frame
// (total time / frames: what the machinery costs in throughput), each the median over runs. The
// cost is that of the mean: where a sequence's frames fall into two clusters (tracked frames,
// which learn, and uncertain ones, which do not: vottir2015_horse), the median frame jumps
// between the clusters when a few frames change status and says little about the work done.
void CompareOnOff(const std::string& name, const wingman::sequence::SequenceSource& seq, int end,
                  int reps) {
  std::vector<double> median_on, median_off, mean_on, mean_off, block;
  for (int rep = 0; rep < reps; ++rep) {
    for (bool lt : {true, false}) {
      TrackerOptions options;
      options.long_term = lt;
      Times t;
      if (!Run(seq, end, options, &t)) {
        std::fprintf(stderr, "%s: run failed\n", name.c_str());
        return;
      }
      double sum = 0.0;
      for (double v : t.all) sum += v;
      if (lt) block.insert(block.end(), t.block.begin(), t.block.end());
      (lt ? median_on : median_off).push_back(wingman::eval::Median(t.all));
      (lt ? mean_on : mean_off).push_back(t.all.empty() ? 0.0 : sum / static_cast<double>(t.all.size()));
    }
  }
  const double med_on = wingman::eval::Median(median_on), med_off = wingman::eval::Median(median_off);
  const double avg_on = wingman::eval::Median(mean_on), avg_off = wingman::eval::Median(mean_off);
  // Read as the long-term machinery's cost only on a sequence where nothing is lost.
  std::printf("on/off %-29s frames %4d  mean ms: long_term on %.3f off %.3f (fps %.1f vs %.1f)  "
              "median ms: on %.3f off %.3f  cost %.1f %% (mean), %.1f %% (median)\n",
              name.c_str(), end - 1, avg_on, avg_off, 1000.0 / avg_on, 1000.0 / avg_off, med_on,
              med_off, 100.0 * (avg_on / avg_off - 1.0), 100.0 * (med_on / med_off - 1.0));
  if (!block.empty()) {
    std::printf("  block-search frames (long_term on, all runs): %zu, median %.2f ms, worst %.2f ms\n",
                block.size(), wingman::eval::Median(block), Max(block));
  }
}

// One line per frame: the tracker's status and confidence values beside the ground truth.
int TraceSequence(const std::string& dir, bool long_term) {
  auto seq = wingman::sequence::DiskSequence::Open(dir);
  if (!seq.ok()) {
    std::fprintf(stderr, "%s\n", seq.status().ToString().c_str());
    return 1;
  }
  TrackerOptions options;
  options.long_term = long_term;
  auto tracker = wingman::Tracker::Create(options);
  auto first = (*seq)->Frame(0);
  const auto box = (*seq)->GroundTruth(0);
  if (!tracker.ok() || !first.ok() || !box || !(*tracker)->Init(*first, *box).ok()) return 1;
  for (int i = 1; i < (*seq)->size(); ++i) {
    auto frame = (*seq)->Frame(i);
    if (!frame.ok()) return 1;
    auto r = (*tracker)->Update(*frame);
    if (!r.ok()) return 1;
    const auto gt = (*seq)->GroundTruth(i);
    const double iou = !gt ? -1.0 : wingman::HasMeasurement(r->status) ? wingman::eval::IoU(r->box, *gt) : 0.0;
    const cv::Rect2f g = gt ? *gt : cv::Rect2f();
    std::printf("%d %s psr %.2f apce %.1f ts %.2f scr %.2f tmpl %d blocks %d iou %.2f box "
                "%.0f,%.0f,%.0f,%.0f gt %.0f,%.0f,%.0f,%.0f conf %.2f ms %.3f%s\n",
                i, wingman::TrackStatusName(r->status), r->psr, r->apce, r->ts, r->scr,
                r->templates_used, r->blocks_searched, iou, r->box.x, r->box.y, r->box.width,
                r->box.height, g.x, g.y, g.width, g.height, r->confirm_psr,
                r->time_ms, r->drift ? " drift" : "");
  }
  return 0;
}

// Writes the synthetic sequences with a pole occlusion and an exit and re-entry, day and thermal,
// seeds 1-3 (seed 1 = the built-in ones), as DIR/synthetic_<look>_s<seed>.
int WriteSynthetic(const std::string& dir, int width, int height) {
  for (auto look : {wingman::sequence::SyntheticLook::kDay, wingman::sequence::SyntheticLook::kThermal}) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      wingman::sequence::SyntheticOptions so;
      so.look = look;
      so.seed = seed;
      so.frame_size = {width, height};
      const float k = static_cast<float>(height) / 480.f;
      so.target_size = {56.f * k, 36.f * k};
      so.name = std::string("synthetic_") + wingman::sequence::SyntheticLookName(look) + "_s" +
                std::to_string(seed) + (height != 480 ? "_" + std::to_string(height) + "p" : "");
      auto seq = wingman::sequence::SyntheticSequence::Create(so);
      if (!seq.ok()) {
        std::fprintf(stderr, "%s\n", seq.status().ToString().c_str());
        return 1;
      }
      if (auto s = wingman::sequence::WriteSequence(**seq, dir + "/" + so.name); !s.ok()) {
        std::fprintf(stderr, "%s\n", s.ToString().c_str());
        return 1;
      }
      std::printf("wrote %s/%s (occlusion %d-%d, out of view %d-%d)\n", dir.c_str(),
                  so.name.c_str(), (*seq)->occlusion().begin, (*seq)->occlusion().end - 1,
                  (*seq)->out_of_view().begin, (*seq)->out_of_view().end - 1);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int width = 1280, height = 720, reps = 3;
  std::vector<std::string> seqs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--width" && i + 1 < argc) {
      width = std::atoi(argv[++i]);
    } else if (a == "--height" && i + 1 < argc) {
      height = std::atoi(argv[++i]);
    } else if (a == "--reps" && i + 1 < argc) {
      reps = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--write-synthetic" && i + 1 < argc) {
      return WriteSynthetic(argv[++i], width, height);
    } else if (a == "--trace" && i + 1 < argc) {
      return TraceSequence(argv[++i], true);
    } else if (a == "--trace-short-term" && i + 1 < argc) {
      return TraceSequence(argv[++i], false);
    } else if (a == "--seq" && i + 1 < argc) {
      seqs.push_back(argv[++i]);
    } else {
      std::fprintf(stderr,
                   "usage: wingman-lt-timing [--width W] [--height H] [--reps N] [--seq DIR]...\n");
      return 2;
    }
  }
  wingman::sequence::SyntheticOptions so;
  so.frame_size = {width, height};
  const float k = static_cast<float>(height) / 480.f;
  so.target_size = {56.f * k, 36.f * k};
  so.name = "synthetic_day_" + std::to_string(width) + "x" + std::to_string(height);
  auto seq = wingman::sequence::SyntheticSequence::Create(so);
  if (!seq.ok()) {
    std::fprintf(stderr, "%s\n", seq.status().ToString().c_str());
    return 1;
  }
  Times t;
  if (!Run(**seq, (*seq)->size(), TrackerOptions{}, &t)) return 1;
  std::printf("%s (%d frames): median %.2f ms, worst %.2f ms (Init %.1f ms)\n", so.name.c_str(),
              static_cast<int>(t.all.size()), wingman::eval::Median(t.all), Max(t.all), t.init_ms);
  std::printf("  block-search frames: %zu, median %.2f ms, worst %.2f ms\n", t.block.size(),
              t.block.empty() ? 0.0 : wingman::eval::Median(t.block), Max(t.block));
  std::printf("  other frames without a measurement: %zu, median %.2f ms, worst %.2f ms\n",
              t.lost.size(), t.lost.empty() ? 0.0 : wingman::eval::Median(t.lost), Max(t.lost));
  double mean_iou = 0.0;
  for (double v : t.ious) mean_iou += v / static_cast<double>(t.ious.size());
  std::printf("  AUC %.3f, mean IoU %.3f; status changes:", wingman::eval::Auc(wingman::eval::SuccessCurve(t.ious)), mean_iou);
  for (const auto& [frame, status] : t.changes) std::printf(" %d:%s", frame, status.c_str());
  std::printf("\n");
  std::sort(t.slowest.begin(), t.slowest.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  for (size_t i = 0; i < t.slowest.size() && i < 5; ++i) {
    std::printf("  slowest: %.2f ms, %s\n", t.slowest[i].first, t.slowest[i].second.c_str());
  }
  CompareOnOff(so.name + " 1-96", **seq, (*seq)->occlusion().begin, reps);
  for (const std::string& dir : seqs) {
    auto disk = wingman::sequence::DiskSequence::Open(dir);
    if (!disk.ok()) {
      std::fprintf(stderr, "%s\n", disk.status().ToString().c_str());
      return 1;
    }
    CompareOnOff((*disk)->name(), **disk, (*disk)->size(), reps);
  }
  return 0;
}
