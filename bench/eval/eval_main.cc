// wingman-eval: one-pass evaluation of trackers over OTB/UAV123-layout sequences (see cli.h for
// the command line, runner.h for the protocol, report.h for the outputs).
#include <iostream>
#include <string>
#include <vector>

#include "bench/eval/cli.h"
#include "bench/eval/runner.h"

int main(int argc, char** argv) {
  namespace eval = wingman::eval;
  const std::vector<std::string> args(argv + 1, argv + argc);
  absl::StatusOr<eval::CommandLine> cl = eval::ParseCommandLine(args);
  if (!cl.ok()) {
    std::cerr << "wingman-eval: " << cl.status().message() << " (see --help)\n";
    return eval::kExitUsage;
  }
  if (cl->help) {
    std::cout << eval::Usage();
    return eval::kExitOk;
  }
  // Names and the data directory are checked before anything runs, so that a typo fails fast.
  if (absl::StatusOr<std::vector<std::string>> names = eval::ResolveSequences(cl->options);
      !names.ok()) {
    std::cerr << "wingman-eval: " << names.status().message() << "\n";
    return eval::kExitUsage;
  }
  if (absl::Status s = eval::RunEvaluation(cl->options, std::cout); !s.ok()) {
    std::cerr << "wingman-eval: " << s.ToString() << "\n";
    return eval::kExitFailure;
  }
  return eval::kExitOk;
}
