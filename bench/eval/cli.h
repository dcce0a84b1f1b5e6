// Command line of wingman-eval:
//
//   wingman-eval --data DIR [--seq NAME ...] [--trackers NAME,...] [--starts N] --out DIR
//
// --seq and --trackers take one name or a comma-separated list and may be repeated; every flag
// also accepts --flag=value.
#ifndef WINGMAN_BENCH_EVAL_CLI_H_
#define WINGMAN_BENCH_EVAL_CLI_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "bench/eval/runner.h"

namespace wingman::eval {

// Exit codes of wingman-eval.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // a run or a report failed
inline constexpr int kExitUsage = 2;    // bad command line, unknown tracker or sequence, no data

// A parsed command line.
struct CommandLine {
  bool help = false;    // --help / -h: print Usage() and exit 0; nothing else is checked
  EvalOptions options;  // trackers default to {"wingman"}
};

// Parses the arguments after the program name. INVALID_ARGUMENT for an unknown flag, a flag
// without its value, an empty name in a list, --starts not a whole number in [1, kMaxStarts],
// or a missing --data / --out. Tracker and sequence
// names are checked later, by ResolveSequences (runner.h).
absl::StatusOr<CommandLine> ParseCommandLine(absl::Span<const std::string> args);

// The --help text.
std::string Usage();

}  // namespace wingman::eval

#endif  // WINGMAN_BENCH_EVAL_CLI_H_
