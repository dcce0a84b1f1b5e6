#include "bench/eval/cli.h"

#include <string>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "bench/eval/trackers.h"

namespace wingman::eval {
namespace {

// Appends the names of a comma-separated list to `names`. INVALID_ARGUMENT for an empty name.
absl::Status AppendNames(const std::string& flag, const std::string& list,
                         std::vector<std::string>& names) {
  for (absl::string_view name : absl::StrSplit(list, ',')) {
    if (name.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(flag, ": empty name in '", list, "'"));
    }
    names.emplace_back(name);
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<CommandLine> ParseCommandLine(absl::Span<const std::string> args) {
  CommandLine cl;
  bool trackers_given = false;
  for (size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i];
    if (flag == "--help" || flag == "-h") {
      cl.help = true;
      return cl;
    }
    // --flag=value or --flag value.
    std::string value;
    bool has_value = false;
    if (const size_t eq = flag.find('='); absl::StartsWith(flag, "--") && eq != flag.npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
      has_value = true;
    }
    if (flag != "--data" && flag != "--out" && flag != "--seq" && flag != "--trackers" &&
        flag != "--starts") {
      return absl::InvalidArgumentError(absl::StrCat("unknown argument '", args[i], "'"));
    }
    if (!has_value) {
      if (i + 1 >= args.size()) {
        return absl::InvalidArgumentError(absl::StrCat(flag, " needs a value"));
      }
      value = args[++i];
    }
    if (value.empty()) return absl::InvalidArgumentError(absl::StrCat(flag, " needs a value"));
    if (flag == "--data") {
      cl.options.data_dir = value;
    } else if (flag == "--out") {
      cl.options.out_dir = value;
    } else if (flag == "--starts") {
      int n = 0;
      if (!absl::SimpleAtoi(value, &n) || n < 1 || n > kMaxStarts) {
        return absl::InvalidArgumentError(
            absl::StrCat("--starts: '", value, "' is not a whole number in [1, ", kMaxStarts, "]"));
      }
      cl.options.starts = n;
    } else if (flag == "--seq") {
      if (absl::Status s = AppendNames(flag, value, cl.options.sequences); !s.ok()) return s;
    } else {
      trackers_given = true;
      if (absl::Status s = AppendNames(flag, value, cl.options.trackers); !s.ok()) return s;
    }
  }
  if (cl.options.data_dir.empty()) return absl::InvalidArgumentError("--data DIR is required");
  if (cl.options.out_dir.empty()) return absl::InvalidArgumentError("--out DIR is required");
  if (!trackers_given) cl.options.trackers = {"wingman"};
  return cl;
}

std::string Usage() {
  return absl::StrCat(
      "usage: wingman-eval --data DIR [--seq NAME ...] [--trackers NAME,...] [--starts N]\n"
      "                    --out DIR\n"
      "\n"
      "Runs trackers over OTB/UAV123-layout sequences (<seq>/img/*.jpg|png and\n"
      "<seq>/groundtruth.txt) in one-pass evaluation and writes the reports.\n"
      "\n"
      "  --data DIR         directory holding the sequences\n"
      "  --seq NAME[,NAME]  sequences to run (repeatable); default: all under --data\n"
      "  --trackers LIST    comma-separated, repeatable; default: wingman. Known: ",
      absl::StrJoin(TrackerNames(), ", "),
      "\n"
      "  --starts N         also run from N - 1 starting boxes moved by +0.001, -0.001,\n"
      "                     +0.002 px, ... in x and y (default 1: the ground truth only);\n"
      "                     starts.csv and the summary then give the spread and the mean\n"
      "                     over the starts, the measure to compare trackers or backends by\n"
      "                     (one run can sit at either end of a bifurcation)\n"
      "  --out DIR          output directory (created if needed)\n"
      "  --help             this text\n"
      "\n"
      "Outputs in --out: results.csv (tracker,sequence,frames,present_frames,success_auc,\n"
      "precision20,fps,lt_precision,lt_recall,lt_f; start 0), summary.md, success_plot.png,\n"
      "precision_plot.png, with --starts starts.csv (tracker,sequence,start,offset_px,\n"
      "success_auc,precision20,lt_f) and\n"
      "results/<tracker>/<sequence>.txt (OTB format, 1-based x,y,w,h; NaN where lost).\n"
      "Frames whose ground truth is NaN are not scored; lost frames count as IoU 0 and\n"
      "infinite center error; fps = tracker updates per second of tracker time only.\n"
      "\n"
      "Exit status: 0 ok, 1 a run or report failed, 2 bad usage, unknown tracker or\n"
      "sequence, or missing data directory.\n");
}

}  // namespace wingman::eval
