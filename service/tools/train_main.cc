// wingman-train: learns the detector H_d (service/tracker/detector.h) from annotated sequences or
// image folders, writes the model file and prints a summary with a self-check on the training
// frames. See TrainUsage() (train_cli.cc) for the flags. Training runs on the CPU backend: it
// runs once, and the model it writes loads into any backend.
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "kernels/backend.h"
#include "service/sequence/sequence.h"
#include "service/tools/train_cli.h"
#include "service/tracker/detector.h"

namespace wingman::tools {
namespace {

namespace fs = std::filesystem;

int Fail(int exit_code, const std::string& message) {
  std::cerr << "wingman-train: " << message << "\n";
  return exit_code;
}

// A source that cannot be opened: missing (NOT_FOUND) is a usage error, broken a data error.
int OpenFailure(const std::string& what, const absl::Status& status) {
  return Fail(status.code() == absl::StatusCode::kNotFound ? kTrainExitUsage : kTrainExitFailure,
              absl::StrCat(what, ": ", status.message()));
}

int Run(const TrainCommandLine& cl) {
  std::vector<std::unique_ptr<sequence::DiskSequence>> owned;
  for (const std::string& dir : cl.sequences) {
    absl::StatusOr<std::unique_ptr<sequence::DiskSequence>> seq = sequence::DiskSequence::Open(dir);
    if (!seq.ok()) return OpenFailure(dir, seq.status());
    owned.push_back(*std::move(seq));
  }
  for (const ImageSource& source : cl.images) {
    absl::StatusOr<std::unique_ptr<sequence::DiskSequence>> seq =
        sequence::DiskSequence::OpenImages(source.images, source.boxes);
    if (!seq.ok()) return OpenFailure(absl::StrCat("--images ", source.images), seq.status());
    owned.push_back(*std::move(seq));
  }
  std::vector<const sequence::SequenceSource*> sources;
  for (const auto& seq : owned) sources.push_back(seq.get());

  kernels::BackendOptions backend_options;
  backend_options.kind = "cpu";
  kernels::Result<std::unique_ptr<kernels::Backend>> backend =
      kernels::CreateBackend(backend_options);
  if (!backend.ok()) return Fail(kTrainExitFailure, backend.status().ToString());

  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<DetectorModel> model =
      TrainDetector(sources, cl.train, std::shared_ptr<kernels::Backend>(*std::move(backend)));
  const double train_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!model.ok()) return Fail(kTrainExitFailure, model.status().ToString());
  if (absl::Status s = WriteDetectorModel(*model, cl.out); !s.ok()) {
    return Fail(kTrainExitFailure, s.ToString());
  }
  std::error_code ec;
  const auto bytes = fs::file_size(cl.out, ec);

  const DetectorTrainingStats& st = model->stats;
  if (!cl.quiet) {
    std::vector<std::string> names;
    for (const auto& seq : owned) {
      names.push_back(absl::StrFormat("%s (%d frames)", seq->name(), seq->size()));
    }
    std::cout << absl::StrFormat(
        "sources: %s\n"
        "frames: %d annotated, %d used (every %d), scales %s\n"
        "samples: %d (%d skipped: box at the border or too small)\n"
        "template: %dx%d cells of %d px, target %.1fx%.1f cells; mean box %.1fx%.1f px, "
        "aspect %.2f\n"
        "training: %.2f s (self-check included)\n"
        "self-check on the training frames: PSR at the annotated boxes mean %.2f, min %.2f; "
        "full-frame search found the box on %d of %d frames (mean PSR %.2f), best PSR "
        "elsewhere %.2f\n"
        "wrote %s (%d bytes, %s version %d)\n",
        absl::StrJoin(names, ", "), st.annotated_frames, st.frames_used, st.every,
        absl::StrJoin(st.scales, ","), st.samples, st.skipped_samples, model->cells.width,
        model->cells.height, model->cell_size, model->target_cells.width,
        model->target_cells.height, model->mean_box.width, model->mean_box.height,
        model->mean_aspect, train_s, st.mean_psr, st.min_psr, st.search_hits, st.search_frames,
        st.search_mean_psr, st.search_background_psr, cl.out, ec ? 0 : bytes, kDetectorFormat,
        kDetectorModelVersion);
  }
  std::cout << absl::StrFormat(
      "summary: sources=%d annotated=%d frames_used=%d samples=%d skipped=%d cells=%dx%d "
      "mean_psr=%.2f min_psr=%.2f search_hits=%d search_frames=%d search_psr=%.2f "
      "background_psr=%.2f train_s=%.2f bytes=%d\n",
      st.sequences, st.annotated_frames, st.frames_used, st.samples, st.skipped_samples,
      model->cells.width, model->cells.height, st.mean_psr, st.min_psr, st.search_hits,
      st.search_frames, st.search_mean_psr, st.search_background_psr, train_s, ec ? 0 : bytes);
  return kTrainExitOk;
}

}  // namespace
}  // namespace wingman::tools

int main(int argc, char** argv) {
  namespace tools = wingman::tools;
  const std::vector<std::string> args(argv + 1, argv + argc);
  absl::StatusOr<tools::TrainCommandLine> cl = tools::ParseTrainCommandLine(args);
  if (!cl.ok()) {
    std::cerr << "wingman-train: " << cl.status().message() << " (see --help)\n";
    return tools::kTrainExitUsage;
  }
  if (cl->help) {
    std::cout << tools::TrainUsage();
    return tools::kTrainExitOk;
  }
  try {
    return tools::Run(*cl);
  } catch (const std::exception& e) {  // OpenCV throws cv::Exception on I/O trouble
    std::cerr << "wingman-train: " << e.what() << "\n";
    return tools::kTrainExitFailure;
  }
}
