#include "service/sim/sim_cli.h"

#include <cmath>
#include <optional>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace wingman::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

constexpr const char* kSwitches[] = {"--exit", "--quiet"};
constexpr const char* kValueFlags[] = {"--out",        "--seed",         "--frames",
                                       "--fps",        "--look",         "--target-size",
                                       "--width",      "--height",       "--fx",
                                       "--fy",         "--cx",           "--cy",
                                       "--distortion", "--path",         "--range-min",
                                       "--range-max",  "--speed",        "--altitude",
                                       "--occluders",  "--camera-pitch", "--camera-offset",
                                       "--noise"};

template <typename List>
bool Contains(const List& list, const std::string& flag) {
  for (const char* name : list) {
    if (flag == name) return true;
  }
  return false;
}

absl::Status BadValue(const std::string& flag, const std::string& value, const char* expected) {
  return absl::InvalidArgumentError(
      absl::StrCat(flag, ": bad value '", value, "' (expected ", expected, ")"));
}

absl::StatusOr<double> ParseNumber(const std::string& flag, const std::string& value) {
  double v = 0;
  if (!absl::SimpleAtod(value, &v) || !std::isfinite(v)) {
    return BadValue(flag, value, "a finite number");
  }
  return v;
}

absl::StatusOr<int> ParseInt(const std::string& flag, const std::string& value) {
  int v = 0;
  if (!absl::SimpleAtoi(value, &v)) return BadValue(flag, value, "an integer");
  return v;
}

// `count` finite numbers separated by `sep`.
absl::StatusOr<std::vector<double>> ParseList(const std::string& flag, const std::string& value,
                                              char sep, size_t count, const char* expected) {
  const std::vector<std::string> fields = absl::StrSplit(value, sep);
  if (fields.size() != count) return BadValue(flag, value, expected);
  std::vector<double> out;
  for (const std::string& f : fields) {
    double v = 0;
    if (!absl::SimpleAtod(f, &v) || !std::isfinite(v)) return BadValue(flag, value, expected);
    out.push_back(v);
  }
  return out;
}

// The values of the flags that need the others first (principal point, fy, camera pose).
struct Pending {
  std::optional<double> cx, cy, fy;
  double camera_pitch_deg = 0;
  cv::Vec3d camera_offset{0.1, 0, 0};
};

absl::Status Apply(const std::string& flag, const std::string& value, SimCommandLine& cl,
                   Pending& pending) {
  if (value.empty()) return absl::InvalidArgumentError(absl::StrCat(flag, " needs a value"));
  SimOptions& o = cl.options;
  auto number = [&](double* field) -> absl::Status {
    absl::StatusOr<double> v = ParseNumber(flag, value);
    if (!v.ok()) return v.status();
    *field = *v;
    return absl::OkStatus();
  };
  auto integer = [&](int* field) -> absl::Status {
    absl::StatusOr<int> v = ParseInt(flag, value);
    if (!v.ok()) return v.status();
    *field = *v;
    return absl::OkStatus();
  };
  if (flag == "--out") {
    cl.out_dir = value;
  } else if (flag == "--seed") {
    std::uint64_t seed = 0;
    if (!absl::SimpleAtoi(value, &seed)) return BadValue(flag, value, "an unsigned integer");
    o.seed = seed;
  } else if (flag == "--frames") {
    return integer(&o.num_frames);
  } else if (flag == "--fps") {
    return number(&o.fps);
  } else if (flag == "--look") {
    absl::StatusOr<Look> look = sequence::ParseSyntheticLook(value);
    if (!look.ok()) return BadValue(flag, value, "day or thermal");
    o.look = *look;
  } else if (flag == "--target-size") {
    absl::StatusOr<std::vector<double>> v =
        ParseList(flag, value, 'x', 2, "WxH in metres, e.g. 0.6x0.25");
    if (!v.ok()) return v.status();
    o.target_size_m = {(*v)[0], (*v)[1]};
  } else if (flag == "--width") {
    return integer(&o.camera.image_size.width);
  } else if (flag == "--height") {
    return integer(&o.camera.image_size.height);
  } else if (flag == "--fx") {
    return number(&o.camera.fx);
  } else if (flag == "--fy") {
    pending.fy.emplace();
    return number(&*pending.fy);
  } else if (flag == "--cx") {
    pending.cx.emplace();
    return number(&*pending.cx);
  } else if (flag == "--cy") {
    pending.cy.emplace();
    return number(&*pending.cy);
  } else if (flag == "--distortion") {
    absl::StatusOr<std::vector<double>> v =
        ParseList(flag, value, ',', 5, "k1,k2,p1,p2,k3: five finite numbers");
    if (!v.ok()) return v.status();
    for (int k = 0; k < 5; ++k) o.camera.distortion[k] = (*v)[k];
  } else if (flag == "--path") {
    absl::StatusOr<FlightPath> path = ParseFlightPath(value);
    if (!path.ok()) return BadValue(flag, value, "tandem, orbit, zigzag or climb");
    o.path = *path;
  } else if (flag == "--range-min") {
    return number(&o.range_min_m);
  } else if (flag == "--range-max") {
    return number(&o.range_max_m);
  } else if (flag == "--speed") {
    return number(&o.speed_mps);
  } else if (flag == "--altitude") {
    return number(&o.altitude_m);
  } else if (flag == "--occluders") {
    return integer(&o.num_occluders);
  } else if (flag == "--camera-pitch") {
    return number(&pending.camera_pitch_deg);
  } else if (flag == "--camera-offset") {
    absl::StatusOr<std::vector<double>> v =
        ParseList(flag, value, ',', 3, "x,y,z in metres, body frame");
    if (!v.ok()) return v.status();
    pending.camera_offset = {(*v)[0], (*v)[1], (*v)[2]};
  } else if (flag == "--noise") {
    double v = 0;
    if (absl::Status s = number(&v); !s.ok()) return s;
    o.noise_scale = static_cast<float>(v);
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<SimCommandLine> ParseSimCommandLine(absl::Span<const std::string> args) {
  SimCommandLine cl;
  Pending pending;
  for (const std::string& arg : args) {
    if (arg == "--help" || arg == "-h") {
      cl.help = true;
      return cl;
    }
  }
  for (size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i], value;
    bool has_value = false;
    if (const size_t eq = flag.find('='); flag.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
      has_value = true;
    }
    if (Contains(kSwitches, flag)) {
      if (has_value) return absl::InvalidArgumentError(absl::StrCat(flag, " takes no value"));
      if (flag == "--exit") cl.options.exit_and_reentry = true;
      if (flag == "--quiet") cl.quiet = true;
      continue;
    }
    if (!Contains(kValueFlags, flag)) {
      if (flag.rfind("-", 0) == 0) {
        return absl::InvalidArgumentError(
            absl::StrCat("unknown flag '", flag, "' (see wingman-sim --help)"));
      }
      return absl::InvalidArgumentError(absl::StrCat("unexpected argument '", flag, "'"));
    }
    if (!has_value) {
      if (i + 1 >= args.size())
        return absl::InvalidArgumentError(absl::StrCat(flag, " needs a value"));
      value = args[++i];
    }
    if (absl::Status s = Apply(flag, value, cl, pending); !s.ok()) return s;
  }
  if (cl.out_dir.empty()) {
    return absl::InvalidArgumentError(
        "--out DIR is required (the directory to write the flight to)");
  }
  CameraModel& cam = cl.options.camera;
  cam.fy = pending.fy.value_or(cam.fx);
  cam.cx = pending.cx.value_or((cam.image_size.width - 1) / 2.0);
  cam.cy = pending.cy.value_or((cam.image_size.height - 1) / 2.0);
  if (!std::isfinite(pending.camera_pitch_deg) || std::abs(pending.camera_pitch_deg) > 60) {
    return BadValue("--camera-pitch", absl::StrCat(pending.camera_pitch_deg),
                    "degrees in [-60, 60]");
  }
  cl.options.camera_to_body =
      CameraToBody(pending.camera_pitch_deg * kPi / 180, pending.camera_offset);
  if (absl::Status s = cl.options.Validate(); !s.ok()) return s;
  return cl;
}

std::string SimUsage() {
  const SimOptions d;
  return absl::StrCat(
      "usage: wingman-sim --out DIR [--seed N] [options]\n"
      "\n"
      "Simulates a follower UAV filming a leader quadrotor in tandem flight and writes\n"
      "DIR/img/NNNNNN.jpg (day) or .png (thermal, 16-bit), DIR/groundtruth.txt (OTB, NaN where\n"
      "the leader is not visible), DIR/truth.csv (frame,timestamp,range_m,azimuth_rad,\n"
      "elevation_rad,visible), DIR/poses.csv and DIR/calibration.yaml.\n"
      "\n"
      "  --out DIR              output directory (required; img/ must hold no frames yet)\n"
      "  --seed N               seed of everything random (default ",
      d.seed,
      ")\n"
      "  --frames N             number of frames (default ",
      d.num_frames,
      ")\n"
      "  --fps F                frame rate (default ",
      d.fps,
      ")\n"
      "  --look day|thermal     camera look (default day)\n"
      "  --target-size WxH      leader width x height, metres (default ",
      d.target_size_m.width, "x", d.target_size_m.height,
      ")\n"
      "  --width W --height H   image size, pixels (default ",
      d.camera.image_size.width, "x", d.camera.image_size.height,
      ")\n"
      "  --fx F --fy F          focal lengths, pixels (default ",
      d.camera.fx,
      "; fy = fx)\n"
      "  --cx X --cy Y          principal point, pixels (default the image center)\n"
      "  --distortion k1,k2,p1,p2,k3  OpenCV distortion (default none)\n"
      "  --path NAME            tandem (gentle turns, default), orbit, zigzag, climb\n"
      "  --range-min M --range-max M  follower-leader distance limits (default ",
      d.range_min_m, "..", d.range_max_m,
      " m)\n"
      "  --speed MPS            leader speed (default ",
      d.speed_mps,
      " m/s)\n"
      "  --altitude M           leader's starting altitude (default ",
      d.altitude_m,
      " m)\n"
      "  --occluders N          pillars / tree trunks crossing the line of sight (default 0)\n"
      "  --exit                 the follower looks away mid-flight: the leader leaves the view\n"
      "                         and re-enters it\n"
      "  --camera-pitch DEG     camera tilt up (negative: down) on the follower (default 0)\n"
      "  --camera-offset x,y,z  camera center in the follower's body frame, m (default 0.1,0,0)\n"
      "  --noise S              sensor noise multiplier (default 1; 0 = none)\n"
      "  --quiet                no summary line\n"
      "\n"
      "Exit status: 0 ok, 1 a file could not be written, 2 bad usage or invalid options.\n");
}

}  // namespace wingman::sim
