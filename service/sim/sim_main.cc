// wingman-sim: writes a simulated tandem flight (frames, boxes, true range/bearing, poses,
// calibration) to a directory. See SimUsage() (sim_cli.cc) for the flags and writer.h for the
// files.
#include <chrono>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "service/sim/sim_cli.h"
#include "service/sim/simulator.h"
#include "service/sim/writer.h"

int main(int argc, char** argv) {
  using namespace wingman::sim;
  const std::vector<std::string> args(argv + 1, argv + argc);
  absl::StatusOr<SimCommandLine> cl = ParseSimCommandLine(args);
  if (!cl.ok()) {
    std::cerr << "wingman-sim: " << cl.status().message() << "\n";
    return kExitUsage;
  }
  if (cl->help) {
    std::cout << SimUsage();
    return kExitOk;
  }
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<std::unique_ptr<FlightSimulator>> sim = FlightSimulator::Create(cl->options);
  if (!sim.ok()) {
    std::cerr << "wingman-sim: " << sim.status().message() << "\n";
    return sim.status().code() == absl::StatusCode::kInvalidArgument ? kExitUsage : kExitFailure;
  }
  const auto built = std::chrono::steady_clock::now();
  if (absl::Status s = WriteFlight(**sim, cl->out_dir); !s.ok()) {
    std::cerr << "wingman-sim: " << s.message() << "\n";
    return s.code() == absl::StatusCode::kInvalidArgument ? kExitUsage : kExitFailure;
  }
  const auto done = std::chrono::steady_clock::now();
  if (!cl->quiet) {
    int visible = 0;
    double rmin = 1e300, rmax = 0;
    for (int i = 0; i < (*sim)->size(); ++i) {
      const FrameTruth& t = (*sim)->truth(i);
      visible += t.visible ? 1 : 0;
      rmin = std::min(rmin, t.range_bearing.range_m);
      rmax = std::max(rmax, t.range_bearing.range_m);
    }
    const double setup_s = std::chrono::duration<double>(built - start).count();
    const double write_s = std::chrono::duration<double>(done - built).count();
    std::cout << absl::StrFormat(
        "summary: out=%s frames=%d visible=%d occluders=%d range_m=%.2f..%.2f setup_s=%.2f "
        "frames_per_s=%.1f wall_s=%.2f\n",
        cl->out_dir, (*sim)->size(), visible, static_cast<int>((*sim)->occluders().size()), rmin,
        rmax, setup_s, (*sim)->size() / std::max(1e-9, write_s), setup_s + write_s);
  }
  return kExitOk;
}
