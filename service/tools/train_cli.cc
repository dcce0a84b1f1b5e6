#include "service/tools/train_cli.h"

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

// The flags that take a value.
constexpr const char* kValueFlags[] = {"--out",
                                       "--images",
                                       "--boxes",
                                       "--every",
                                       "--template-cells",
                                       "--cell-size",
                                       "--padding",
                                       "--output-sigma-factor",
                                       "--lambda",
                                       "--scales",
                                       "--self-check",
                                       "--search-scales",
                                       "--search-scale-step",
                                       "--search-stride"};

bool IsValueFlag(const std::string& flag) {
  for (const char* name : kValueFlags) {
    if (flag == name) return true;
  }
  return false;
}

absl::Status BadValue(const std::string& flag, const std::string& value, const char* expected) {
  return absl::InvalidArgumentError(
      absl::StrCat(flag, ": bad value '", value, "' (expected ", expected, ")"));
}

absl::Status ParseFloat(const std::string& flag, const std::string& value, float* out) {
  if (!absl::SimpleAtof(value, out) || !std::isfinite(*out)) {
    return BadValue(flag, value, "a finite number");
  }
  return absl::OkStatus();
}

absl::Status ParseInt(const std::string& flag, const std::string& value, int* out) {
  if (!absl::SimpleAtoi(value, out)) return BadValue(flag, value, "an integer");
  return absl::OkStatus();
}

// "0.9,1,1.1": one or more finite numbers.
absl::Status ParseScales(const std::string& flag, const std::string& value,
                         std::vector<float>* out) {
  out->clear();
  for (absl::string_view field : absl::StrSplit(value, ',')) {
    float v = 0.f;
    if (!absl::SimpleAtof(field, &v) || !std::isfinite(v)) {
      return BadValue(flag, value, "comma-separated finite numbers, e.g. 0.9,1,1.1");
    }
    out->push_back(v);
  }
  return absl::OkStatus();
}

// Applies one flag with its value; `images` and `boxes` collect --images and --boxes in order.
absl::Status ApplyValueFlag(const std::string& flag, const std::string& value, TrainCommandLine& cl,
                            std::vector<std::string>& images, std::vector<std::string>& boxes) {
  if (value.empty()) return absl::InvalidArgumentError(absl::StrCat(flag, " needs a value"));
  DetectorTrainOptions& t = cl.train;
  if (flag == "--out") {
    cl.out = value;
  } else if (flag == "--images") {
    images.push_back(value);
  } else if (flag == "--boxes") {
    boxes.push_back(value);
  } else if (flag == "--every") {
    return ParseInt(flag, value, &t.every);
  } else if (flag == "--template-cells") {
    return ParseInt(flag, value, &t.template_cells);
  } else if (flag == "--cell-size") {
    return ParseInt(flag, value, &t.cell_size);
  } else if (flag == "--padding") {
    return ParseFloat(flag, value, &t.padding);
  } else if (flag == "--output-sigma-factor") {
    return ParseFloat(flag, value, &t.output_sigma_factor);
  } else if (flag == "--lambda") {
    return ParseFloat(flag, value, &t.lambda);
  } else if (flag == "--scales") {
    return ParseScales(flag, value, &t.scales);
  } else if (flag == "--self-check") {
    return ParseInt(flag, value, &t.self_check_searches);
  } else if (flag == "--search-scales") {
    return ParseInt(flag, value, &t.search.num_scales);
  } else if (flag == "--search-scale-step") {
    return ParseFloat(flag, value, &t.search.scale_step);
  } else if (flag == "--search-stride") {
    return ParseFloat(flag, value, &t.search.stride);
  } else {
    return absl::InternalError(absl::StrCat("unhandled flag ", flag));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<TrainCommandLine> ParseTrainCommandLine(absl::Span<const std::string> args) {
  TrainCommandLine cl;
  std::vector<std::string> images, boxes;
  for (size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i];
    if (flag == "--help" || flag == "-h") {
      cl.help = true;
      return cl;
    }
    if (!absl::StartsWith(flag, "-")) {
      cl.sequences.push_back(flag);
      continue;
    }
    if (flag == "--quiet") {
      cl.quiet = true;
      continue;
    }
    std::string value;
    bool inline_value = false;
    if (const size_t eq = flag.find('='); absl::StartsWith(flag, "--") && eq != flag.npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
      inline_value = true;
    }
    if (!IsValueFlag(flag)) {
      return absl::InvalidArgumentError(absl::StrCat("unknown flag '", args[i], "'"));
    }
    if (!inline_value) {
      // A following flag is not taken as the value ("--out --every 2" is a mistake).
      if (i + 1 >= args.size() || absl::StartsWith(args[i + 1], "--")) {
        return absl::InvalidArgumentError(absl::StrCat(flag, " needs a value"));
      }
      value = args[++i];
    }
    if (absl::Status s = ApplyValueFlag(flag, value, cl, images, boxes); !s.ok()) return s;
  }
  if (images.size() != boxes.size()) {
    return absl::InvalidArgumentError(absl::StrCat("every --images needs its --boxes (",
                                                   images.size(), " --images, ", boxes.size(),
                                                   " --boxes)"));
  }
  for (size_t i = 0; i < images.size(); ++i) cl.images.push_back({images[i], boxes[i]});
  if (cl.out.empty()) return absl::InvalidArgumentError("--out MODEL is required");
  if (cl.sequences.empty() && cl.images.empty()) {
    return absl::InvalidArgumentError(
        "no training data: give SEQ_DIR or --images DIR --boxes FILE");
  }
  if (absl::Status s = cl.train.Validate(); !s.ok()) {
    return absl::InvalidArgumentError(s.message());
  }
  return cl;
}

std::string TrainUsage() {
  const DetectorTrainOptions d;
  return absl::StrFormat(
      "usage: wingman-train --out MODEL [options] SEQ_DIR [SEQ_DIR...]\n"
      "       wingman-train --out MODEL [options] --images DIR --boxes FILE [...]\n"
      "\n"
      "Learns a correlation-filter detector of the target from annotated images and writes it\n"
      "to MODEL (a wingman.v1.DetectorModel protobuf, format '%s' version %d), for\n"
      "wingman-track --detector and Tracker::SetDetector: the tracker then finds the target\n"
      "by itself when it enters the view.\n"
      "\n"
      "Training data (any mix, at least one):\n"
      "  SEQ_DIR            an OTB-layout sequence: SEQ_DIR/img/*.jpg|png and\n"
      "                     SEQ_DIR/groundtruth.txt, one x,y,w,h line per frame (1-based,\n"
      "                     comma/tab/space separated; NaN,NaN,NaN,NaN where the target is\n"
      "                     absent)\n"
      "  --images DIR       a folder of images (.jpg, .jpeg, .png, in file-name order) ...\n"
      "  --boxes FILE       ... with their boxes, one line per image in the same format\n"
      "\n"
      "Options (default in brackets):\n"
      "  --out MODEL              the model file to write (required)\n"
      "  --every K                use every K-th annotated frame of each source [%d]\n"
      "  --template-cells N       template grid of about N x N cells, shaped like the mean\n"
      "                           window [%d]\n"
      "  --cell-size N            template pixels per feature cell [%d]\n"
      "  --padding P              window = box + P x (w + h) / 2 per axis [%g]\n"
      "  --output-sigma-factor F  label sigma = F x sqrt(target area in cells) [%g]\n"
      "  --lambda L               regularizer of the filter [%g]\n"
      "  --scales S[,S...]        sample each frame with its box scaled by each factor [1]\n"
      "  --self-check N           full-frame searches of the self-check on training frames [%d]\n"
      "  --search-scales N        box sizes of the self-check's search (odd) [%d]\n"
      "  --search-scale-step S    ratio between those sizes [%g]\n"
      "  --search-stride F        window spacing, fraction of the window [%g]\n"
      "  --quiet                  print the summary line only\n"
      "  --help                   this text\n"
      "\n"
      "Boxes that touch or cross the frame border (possibly clipped, their target cut) and\n"
      "boxes with a side under 4 px are skipped. The summary gives the samples used, the\n"
      "template, the training time and a self-check on the training frames: the mean PSR of\n"
      "the detector at the annotated boxes, and how many full-frame searches found the box,\n"
      "with the best PSR of a detection elsewhere (the margin to wingman-track's\n"
      "--detector-psr). The last line is 'summary: key=value ...'.\n"
      "\n"
      "Exit status: 0 ok, 1 unreadable data or a training/writing failure, 2 bad usage or\n"
      "no such source.\n",
      kDetectorFormat, kDetectorModelVersion, d.every, d.template_cells, d.cell_size, d.padding,
      d.output_sigma_factor, d.lambda, d.self_check_searches, d.search.num_scales,
      d.search.scale_step, d.search.stride);
}

}  // namespace wingman::tools
