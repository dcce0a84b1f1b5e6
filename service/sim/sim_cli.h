// Command line of wingman-sim, the flight-scene simulator:
//
//   wingman-sim --out DIR [--seed N] [--frames N] [--fps F] [--look day|thermal]
//               [--target-size WxH] [--width W] [--height H] [--fx F] [--fy F] [--cx X] [--cy Y]
//               [--distortion k1,k2,p1,p2,k3] [--path tandem|orbit|zigzag|climb]
//               [--range-min M] [--range-max M] [--speed MPS] [--altitude M]
//               [--occluders N] [--exit] [--camera-pitch DEG] [--camera-offset x,y,z]
//               [--noise S] [--quiet]
//
// Every flag that takes a value also accepts --flag=value. Writes the files of writer.h.
#ifndef WINGMAN_SERVICE_SIM_SIM_CLI_H_
#define WINGMAN_SERVICE_SIM_SIM_CLI_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "service/sim/simulator.h"

namespace wingman::sim {

// Exit codes of wingman-sim.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // a runtime error (a file cannot be written)
inline constexpr int kExitUsage = 2;    // a bad flag or value, invalid options

// A parsed command line.
struct SimCommandLine {
  bool help = false;    // --help / -h: print SimUsage() and exit 0; nothing else is checked
  std::string out_dir;  // --out (required)
  bool quiet = false;   // --quiet: no progress line
  SimOptions options;   // Validate()d by the parser
};

// Parses the arguments after the program name. INVALID_ARGUMENT naming the flag for an unknown
// flag or a positional argument, a missing or malformed value, a missing --out, and for options
// that fail SimOptions::Validate() (its message is passed through). Without --cx/--cy the
// principal point is the image center ((width - 1) / 2, (height - 1) / 2); without --fy, fy = fx.
absl::StatusOr<SimCommandLine> ParseSimCommandLine(absl::Span<const std::string> args);

// The --help text.
std::string SimUsage();

}  // namespace wingman::sim

#endif  // WINGMAN_SERVICE_SIM_SIM_CLI_H_
