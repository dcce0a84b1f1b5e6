// wingman: the command-line client of wingmand.
//
//   wingman [--server ADDR] [--json] [--timeout-ms N] COMMAND [ARGS]
//   wingman track SOURCE [--init x,y,w,h] [--calibration FILE] [--target-size METRES]
//                 [--save-video FILE] [--session ID] [--keep] [--frames N] [--encode raw|jpg|png]
//                 [--fps F] [--realtime]
//   wingman range --session ID [--watch] [--count N] [--at TIMESTAMP_NS] [--max-age S]
//   wingman follow --session ID --pose x,y,z[,qw,qx,qy,qz] [--time NS] [--broadcast x,y,z]
//   wingman sessions | health | metrics --session ID | close --session ID
//
// SOURCE: a video file, a folder of images (or an OTB-layout sequence folder with img/ and
// groundtruth.txt, whose first box is the default --init and whose calibration.yaml the default
// --calibration), a camera index (0, 1, ...), or `synthetic[:day|thermal]` (the built-in
// synthetic sequence). The calibration file is read here and sent inline (intrinsics, target
// size, camera_to_body and fps when it gives them). Frame n carries the capture timestamp
// n / fps (--fps, else the calibration's or the video's, else 25); --realtime sends it at that
// time, as a camera would, instead of as fast as the daemon answers. Output: one line per
// frame, human-readable, or with --json one JSON object per line. Exit status: 0 ok, 1 runtime
// error (the daemon's status is printed), 2 bad usage.
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "client/client.h"
#include "service/geometry/camera.h"
#include "service/geometry/range_bearing.h"
#include "service/sequence/sequence.h"
#include "service/sequence/synthetic.h"

namespace {

namespace v1 = wingman::v1;
namespace fs = std::filesystem;

constexpr char kUsage[] =
    "usage: wingman [--server ADDR] [--json] [--timeout-ms N] COMMAND [ARGS]\n"
    "commands:\n"
    "  track SOURCE [--init x,y,w,h] [--calibration FILE] [--target-size METRES]\n"
    "               [--save-video FILE] [--session ID] [--keep] [--frames N]\n"
    "               [--encode raw|jpg|png] [--fps F] [--realtime] [--source-on-daemon]\n"
    "               [--second SOURCE [--second-calibration FILE]] [--detector MODEL]\n"
    "               [--size-reference larger|width|height|area]\n"
    "      SOURCE: video file | image folder | OTB sequence folder | camera index |\n"
    "              synthetic[:day|thermal]\n"
    "      --size-reference: which box size is l in range = f L / l; default area when the\n"
    "              calibration gives the target's width and height, else larger\n"
    "  range --session ID [--watch] [--count N] [--at TIMESTAMP_NS] [--max-age SECONDS]\n"
    "  follow --session ID --pose x,y,z[,qw,qx,qy,qz] [--time NS] [--broadcast x,y,z]\n"
    "  sessions\n"
    "  health\n"
    "  metrics --session ID\n"
    "  close --session ID\n"
    "--server defaults to 127.0.0.1:50151 (wingmand's default --listen).\n";

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::string> values;  // --name value / --name=value
  std::map<std::string, bool> switches;       // --json, --watch, --keep
};

const char* const kSwitches[] = {"json", "watch", "keep", "realtime", "source-on-daemon", "help"};

absl::StatusOr<Args> ParseArgs(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0 || arg.size() == 2) {
      a.positional.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2), value;
    const size_t eq = name.find('=');
    bool has_value = false;
    if (eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    bool is_switch = false;
    for (const char* s : kSwitches) is_switch |= name == s;
    if (is_switch) {
      a.switches[name] = !has_value || value == "true" || value == "1";
      continue;
    }
    if (!has_value) {
      if (i + 1 >= argc) return absl::InvalidArgumentError(absl::StrCat("--", name, " needs a value"));
      value = argv[++i];
    }
    a.values[name] = value;
  }
  return a;
}

absl::StatusOr<std::vector<double>> ParseList(const std::string& text, const std::string& flag,
                                              size_t min_n, size_t max_n) {
  std::vector<double> out;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    double v = 0.0;
    if (!absl::SimpleAtod(part, &v) || !std::isfinite(v)) {
      return absl::InvalidArgumentError(absl::StrCat("--", flag, ": '", text, "' is not a list of numbers"));
    }
    out.push_back(v);
  }
  if (out.size() < min_n || out.size() > max_n) {
    return absl::InvalidArgumentError(absl::StrCat("--", flag, ": expected ", min_n,
                                                   min_n == max_n ? "" : absl::StrCat(" to ", max_n),
                                                   " comma-separated numbers"));
  }
  return out;
}

std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  return absl::StrFormat("%.6g", v);
}

void FromBoxProto(const cv::Rect2f& b, v1::Box* p) {
  p->set_x(b.x);
  p->set_y(b.y);
  p->set_w(b.width);
  p->set_h(b.height);
}

std::string BoxJson(const v1::Box& b) {
  return absl::StrCat("[", Num(b.x()), ",", Num(b.y()), ",", Num(b.w()), ",", Num(b.h()), "]");
}

std::string RangeBearingJson(const v1::RangeBearing& rb) {
  const bool ok = rb.valid();
  auto val = [&](double v) { return ok ? Num(v) : std::string("null"); };
  return absl::StrCat(
      "\"session\":\"", rb.session_id(), "\",\"frame\":", rb.frame_index(), ",\"status\":\"",
      wingman::TrackStatusText(rb.status()), "\",\"valid\":", ok ? "true" : "false",
      ",\"timestamp_ns\":", rb.timestamp_ns(), ",\"age_s\":", Num(rb.age_s()),
      ",\"range_m\":", val(rb.range_m()), ",\"azimuth_rad\":", val(rb.azimuth_rad()),
      ",\"elevation_rad\":", val(rb.elevation_rad()), ",\"range_sigma_m\":", val(rb.range_sigma_m()),
      ",\"position_camera\":",
      ok ? absl::StrCat("[", Num(rb.position_camera().x()), ",", Num(rb.position_camera().y()), ",",
                        Num(rb.position_camera().z()), "]")
         : "null",
      ",\"position_body\":",
      ok ? absl::StrCat("[", Num(rb.position_body().x()), ",", Num(rb.position_body().y()), ",",
                        Num(rb.position_body().z()), "]")
         : "null");
}

std::string RangeBearingText(const v1::RangeBearing& rb) {
  if (!rb.valid()) {
    return absl::StrFormat("frame %d %-11s no estimate", rb.frame_index(),
                           wingman::TrackStatusText(rb.status()));
  }
  constexpr double kDeg = 180.0 / M_PI;
  return absl::StrFormat(
      "frame %d %-11s range %.2f m (+-%.2f)  az %+.2f deg  el %+.2f deg  body (%.2f, %.2f, %.2f) m  "
      "age %.3f s",
      rb.frame_index(), wingman::TrackStatusText(rb.status()), rb.range_m(), rb.range_sigma_m(),
      rb.azimuth_rad() * kDeg, rb.elevation_rad() * kDeg, rb.position_body().x(),
      rb.position_body().y(), rb.position_body().z(), rb.age_s());
}

int Fail(const absl::Status& s) {
  std::fprintf(stderr, "wingman: %s\n", std::string(s.message()).c_str());
  return s.code() == absl::StatusCode::kInvalidArgument && s.message().rfind("--", 0) == 0 ? 2 : 1;
}

int Usage(const std::string& why) {
  if (!why.empty()) std::fprintf(stderr, "wingman: %s\n", why.c_str());
  std::fputs(kUsage, stderr);
  return 2;
}

// ---------------------------------------------------------------------------------------------
// Frame sources for `track`

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame, or an empty Mat at the end.
  virtual absl::StatusOr<cv::Mat> Next() = 0;
  virtual double fps() const { return 25.0; }
  virtual std::optional<cv::Rect2f> first_box() const { return std::nullopt; }
  virtual std::string calibration() const { return ""; }
};

class SequenceFrames : public FrameSource {
 public:
  SequenceFrames(std::unique_ptr<wingman::sequence::SequenceSource> seq, std::string calibration)
      : seq_(std::move(seq)), calibration_(std::move(calibration)) {}
  absl::StatusOr<cv::Mat> Next() override {
    if (next_ >= seq_->size()) return cv::Mat();
    return seq_->Frame(next_++);
  }
  std::optional<cv::Rect2f> first_box() const override { return seq_->GroundTruth(0); }
  std::string calibration() const override { return calibration_; }

 private:
  std::unique_ptr<wingman::sequence::SequenceSource> seq_;
  std::string calibration_;
  int next_ = 0;
};

class FileFrames : public FrameSource {
 public:
  explicit FileFrames(std::vector<std::string> files) : files_(std::move(files)) {}
  absl::StatusOr<cv::Mat> Next() override {
    if (next_ >= files_.size()) return cv::Mat();
    return wingman::sequence::ReadFrameFile(files_[next_++]);
  }

 private:
  std::vector<std::string> files_;
  size_t next_ = 0;
};

class CaptureFrames : public FrameSource {
 public:
  explicit CaptureFrames(std::unique_ptr<cv::VideoCapture> cap) : cap_(std::move(cap)) {}
  absl::StatusOr<cv::Mat> Next() override {
    cv::Mat m;
    if (!cap_->read(m)) return cv::Mat();
    return m;
  }
  double fps() const override {
    const double f = cap_->get(cv::CAP_PROP_FPS);
    return f > 0.0 && f < 1000.0 ? f : 25.0;
  }

 private:
  std::unique_ptr<cv::VideoCapture> cap_;
};

absl::StatusOr<std::unique_ptr<FrameSource>> OpenSource(const std::string& source) {
  using wingman::sequence::SyntheticLook;
  if (source.rfind("synthetic", 0) == 0) {
    std::string look = "day";
    if (source.size() > 9) {
      if (source[9] != ':') return absl::InvalidArgumentError("--: source synthetic[:day|thermal]");
      look = source.substr(10);
    }
    auto l = wingman::sequence::ParseSyntheticLook(look);
    if (!l.ok()) return l.status();
    auto seq = wingman::sequence::MakeBuiltinSynthetic(*l);
    if (!seq.ok()) return seq.status();
    return std::unique_ptr<FrameSource>(new SequenceFrames(*std::move(seq), ""));
  }
  std::error_code ec;
  if (fs::is_directory(source, ec)) {
    const fs::path dir(source);
    std::string calibration;
    if (fs::is_regular_file(dir / "calibration.yaml", ec)) calibration = (dir / "calibration.yaml").string();
    if (fs::is_regular_file(dir / "groundtruth.txt", ec)) {
      auto seq = wingman::sequence::DiskSequence::Open(source);
      if (!seq.ok()) return seq.status();
      return std::unique_ptr<FrameSource>(new SequenceFrames(*std::move(seq), calibration));
    }
    auto files = wingman::sequence::ListFrameFiles(fs::is_directory(dir / "img", ec)
                                                       ? (dir / "img").string()
                                                       : source);
    if (!files.ok()) return files.status();
    return std::unique_ptr<FrameSource>(new FileFrames(*std::move(files)));
  }
  auto cap = std::make_unique<cv::VideoCapture>();
  int index = 0;
  const bool camera = absl::SimpleAtoi(source, &index);
  try {
    if (camera) {
      cap->open(index);
    } else {
      if (!fs::exists(source, ec) && source.find('!') == std::string::npos &&
          source.find('%') == std::string::npos) {
        return absl::NotFoundError(absl::StrCat("source '", source, "' not found"));
      }
      cap->open(source);
    }
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("source '", source, "': ", e.what()));
  }
  if (!cap->isOpened()) return absl::InvalidArgumentError(absl::StrCat("cannot open source '", source, "'"));
  return std::unique_ptr<FrameSource>(new CaptureFrames(std::move(cap)));
}

cv::Mat ForDisplay(const cv::Mat& image) {
  cv::Mat out;
  if (image.type() == CV_16UC1) {
    cv::Mat eight;
    cv::normalize(image, eight, 0, 255, cv::NORM_MINMAX, CV_8U);
    cv::cvtColor(eight, out, cv::COLOR_GRAY2BGR);
  } else if (image.type() == CV_8UC1) {
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  } else {
    out = image.clone();
  }
  return out;
}

void Annotate(cv::Mat* canvas, const v1::TrackResponse& r) {
  const bool box = r.has_box() && r.status() != v1::TRACK_STATUS_NO_TARGET &&
                   r.status() != v1::TRACK_STATUS_DROPPED;
  cv::Scalar color(0, 200, 0);
  if (r.status() == v1::TRACK_STATUS_UNCERTAIN) color = cv::Scalar(0, 200, 255);
  const bool predicted = r.status() == v1::TRACK_STATUS_LOST ||
                         r.status() == v1::TRACK_STATUS_REDETECTING ||
                         r.status() == v1::TRACK_STATUS_ABSENT;
  if (predicted) color = cv::Scalar(0, 0, 255);
  if (box) {
    cv::rectangle(*canvas, cv::Rect2f(r.box().x(), r.box().y(), r.box().w(), r.box().h()), color, 2);
  }
  std::string text = absl::StrCat("#", r.frame_index(), " ", wingman::TrackStatusText(r.status()));
  if (r.range_bearing().valid()) {
    absl::StrAppend(&text, absl::StrFormat("  %.2f m  az %+.1f  el %+.1f deg", r.range_bearing().range_m(),
                                           r.range_bearing().azimuth_rad() * 180.0 / M_PI,
                                           r.range_bearing().elevation_rad() * 180.0 / M_PI));
  }
  cv::putText(*canvas, text, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 3);
  cv::putText(*canvas, text, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1);
}

// Fills the session request's camera: intrinsics, target size, camera_to_body and the frame
// rate from --calibration (else `default_calibration`), else a pinhole guess for `size`;
// --target-size overrides. Returns the frame rate (the calibration's, else `fps`).
absl::StatusOr<double> FillCamera(const Args& a, const std::string& default_calibration,
                                  cv::Size size, double fps, v1::OpenSessionRequest* req) {
  std::string calibration = default_calibration;
  if (auto it = a.values.find("calibration"); it != a.values.end()) calibration = it->second;
  // --size-reference: which box dimension l is in d = f L / l. Without it, the daemon's rule
  // (geometry::DefaultSizeReference): the area scale when the calibration gives the target's
  // width and height and --target-size does not override them, else the larger side.
  using wingman::geometry::SizeReference;
  SizeReference reference = SizeReference::kLargerSide;
  const bool reference_given = a.values.count("size-reference") > 0;
  if (auto it = a.values.find("size-reference"); it != a.values.end()) {
    const std::map<std::string, std::pair<SizeReference, v1::SizeReference>> kinds = {
        {"larger", {SizeReference::kLargerSide, v1::SIZE_REFERENCE_LARGER_SIDE}},
        {"width", {SizeReference::kWidth, v1::SIZE_REFERENCE_WIDTH}},
        {"height", {SizeReference::kHeight, v1::SIZE_REFERENCE_HEIGHT}},
        {"area", {SizeReference::kArea, v1::SIZE_REFERENCE_AREA}}};
    auto k = kinds.find(it->second);
    if (k == kinds.end()) {
      return absl::InvalidArgumentError("--size-reference must be larger, width, height or area");
    }
    reference = k->second.first;
    req->mutable_geometry()->set_size_reference(k->second.second);
  }
  double target_size = 0.0;
  if (!calibration.empty()) {
    auto cal = wingman::geometry::LoadCalibration(calibration);
    if (!cal.ok()) return cal.status();
    auto* k = req->mutable_intrinsics();
    k->set_fx(cal->camera.fx);
    k->set_fy(cal->camera.fy);
    k->set_cx(cal->camera.cx);
    k->set_cy(cal->camera.cy);
    for (double d : cal->camera.distortion) k->add_distortion(d);
    if (cal->camera.image_size.area() > 0) {
      req->set_image_width(cal->camera.image_size.width);
      req->set_image_height(cal->camera.image_size.height);
    }
    if (!reference_given && a.values.count("target-size") == 0) {
      reference = wingman::geometry::DefaultSizeReference(*cal);
      if (reference == SizeReference::kArea) {
        req->mutable_geometry()->set_size_reference(v1::SIZE_REFERENCE_AREA);
      }
    }
    target_size = wingman::geometry::CalibrationTargetSize(*cal, reference);
    if (cal->has_camera_to_body) {
      const auto& t = cal->camera_to_body;
      auto* pose = req->mutable_camera_to_body();
      pose->set_qw(t.rotation.w());
      pose->set_qx(t.rotation.x());
      pose->set_qy(t.rotation.y());
      pose->set_qz(t.rotation.z());
      pose->set_tx(t.translation.x());
      pose->set_ty(t.translation.y());
      pose->set_tz(t.translation.z());
    }
    if (cal->fps > 0.0) fps = cal->fps;
  } else if (size.area() > 0) {
    // No calibration: a pinhole with f = image width (about 53 degrees horizontal field of view).
    auto* k = req->mutable_intrinsics();
    k->set_fx(size.width);
    k->set_fy(size.width);
    k->set_cx((size.width - 1) / 2.0);
    k->set_cy((size.height - 1) / 2.0);
    std::fprintf(stderr, "wingman: no --calibration: assuming fx = fy = %d px, center principal point\n",
                 size.width);
  } else {
    return absl::InvalidArgumentError(
        "--calibration FILE is needed: the source cannot be read here to guess the camera");
  }
  if (auto it = a.values.find("target-size"); it != a.values.end()) {
    if (!absl::SimpleAtod(it->second, &target_size) || !(target_size > 0.0)) {
      return absl::InvalidArgumentError("--target-size must be a positive number of metres");
    }
  }
  if (target_size == 0.0) {
    target_size = 0.5;
    std::fprintf(stderr, "wingman: no --target-size: assuming 0.5 m\n");
  }
  req->set_target_size_m(target_size);
  if (auto it = a.values.find("fps"); it != a.values.end()) {
    if (!absl::SimpleAtod(it->second, &fps) || !(fps > 0.0 && fps <= 1000.0)) {
      return absl::InvalidArgumentError("--fps must be a frame rate in (0, 1000]");
    }
  }
  return fps;
}

absl::StatusOr<std::optional<cv::Rect2f>> InitFlag(const Args& a) {
  auto it = a.values.find("init");
  if (it == a.values.end()) return std::optional<cv::Rect2f>();
  auto v = ParseList(it->second, "init", 4, 4);
  if (!v.ok()) return v.status();
  return std::optional<cv::Rect2f>(cv::Rect2f((*v)[0], (*v)[1], (*v)[2], (*v)[3]));
}

// The name of a camera type ("day", "thermal").
// A size reference as --size-reference names it: "larger", "width", "height", "area".
const char* SizeReferenceWord(v1::SizeReference r) {
  switch (r) {
    case v1::SIZE_REFERENCE_WIDTH:
      return "width";
    case v1::SIZE_REFERENCE_HEIGHT:
      return "height";
    case v1::SIZE_REFERENCE_AREA:
      return "area";
    default:
      return "larger";
  }
}

std::string CameraName(v1::CameraType t) { return t == v1::CAMERA_TYPE_THERMAL ? "thermal" : "day"; }

// One result line. `camera` / `active` name the frame's and the active camera of a two-camera
// session (empty otherwise).
void PrintResult(const v1::TrackStatus status, uint64_t frame, const v1::Box* box, float psr,
                 float apce, const v1::RangeBearing& rb, double latency_ms, int64_t timestamp_ns,
                 uint64_t dropped, bool json, const std::string& camera = "",
                 const std::string& active = "") {
  if (json) {
    const std::string cams =
        camera.empty() ? std::string()
                       : absl::StrCat("\"camera\":\"", camera, "\",\"active_camera\":\"", active, "\",");
    std::printf(
        "{\"frame\":%d,%s\"status\":\"%s\",\"box\":%s,\"psr\":%s,\"apce\":%s,\"range_m\":%s,"
        "\"range_sigma_m\":%s,\"azimuth_rad\":%s,\"elevation_rad\":%s,\"latency_ms\":%s,"
        "\"timestamp_ns\":%lld,\"dropped_frames\":%llu}\n",
        static_cast<int>(frame), cams.c_str(), wingman::TrackStatusText(status).c_str(),
        box ? BoxJson(*box).c_str() : "null", Num(psr).c_str(), Num(apce).c_str(),
        rb.valid() ? Num(rb.range_m()).c_str() : "null",
        rb.valid() ? Num(rb.range_sigma_m()).c_str() : "null",
        rb.valid() ? Num(rb.azimuth_rad()).c_str() : "null",
        rb.valid() ? Num(rb.elevation_rad()).c_str() : "null", Num(latency_ms).c_str(),
        static_cast<long long>(timestamp_ns), static_cast<unsigned long long>(dropped));
  } else {
    std::string line = absl::StrFormat("frame %4d %-11s", frame, wingman::TrackStatusText(status));
    if (!camera.empty()) {
      line = absl::StrFormat("frame %4d %-7s %-11s", frame, camera + (camera == active ? "*" : ""),
                             wingman::TrackStatusText(status));
    }
    if (box) {
      absl::StrAppend(&line, absl::StrFormat(" box %.1f,%.1f,%.1f,%.1f", box->x(), box->y(),
                                             box->w(), box->h()));
    }
    if (psr > 0.f) absl::StrAppend(&line, absl::StrFormat("  psr %5.2f", psr));
    if (rb.valid()) {
      absl::StrAppend(&line, absl::StrFormat("  range %6.2f m  az %+6.2f  el %+6.2f deg",
                                             rb.range_m(), rb.azimuth_rad() * 180.0 / M_PI,
                                             rb.elevation_rad() * 180.0 / M_PI));
    }
    if (latency_ms > 0.0) absl::StrAppend(&line, absl::StrFormat("  %.2f ms", latency_ms));
    std::printf("%s\n", line.c_str());
  }
  std::fflush(stdout);
}

// `track SOURCE --source-on-daemon`: the daemon opens SOURCE itself (a path on its machine, a
// camera index or a GStreamer pipeline); this client only watches the results.
int TrackOnDaemon(wingman::Client& client, const Args& a, bool json) {
  const std::string spec = a.positional[1];
  v1::OpenSessionRequest req;
  if (auto it = a.values.find("session"); it != a.values.end()) req.set_session_id(it->second);
  req.set_source(spec);
  // Where this machine can read the source too, it gives the image size, the first box and the
  // calibration.yaml of a sequence folder; otherwise --calibration and --init are needed.
  cv::Size size;
  std::string calibration;
  std::optional<cv::Rect2f> first_box;
  if (auto local = OpenSource(spec); local.ok()) {
    if (auto first = (*local)->Next(); first.ok() && !first->empty()) {
      size = first->size();
      req.set_camera_type(first->type() == CV_16UC1 ? v1::CAMERA_TYPE_THERMAL : v1::CAMERA_TYPE_DAY);
    }
    calibration = (*local)->calibration();
    first_box = (*local)->first_box();
  }
  auto fps = FillCamera(a, calibration, size, 0.0, &req);
  if (!fps.ok()) return Usage(std::string(fps.status().message()));
  if (*fps > 0.0) req.set_source_fps(*fps);
  auto init = InitFlag(a);
  if (!init.ok()) return Fail(init.status());
  if (*init) first_box = **init;
  if (!first_box) return Usage("track needs --init x,y,w,h for this source");
  FromBoxProto(*first_box, req.mutable_source_init_box());
  auto info = client.OpenSession(req);
  if (!info.ok()) return Fail(info.status());
  const std::string id = info->session_id();
  if (!json) {
    std::printf("session %s: the daemon reads '%s' (%ux%u), backend %s\n", id.c_str(), spec.c_str(),
                info->image_width(), info->image_height(), info->backend().c_str());
  }
  std::signal(SIGINT, OnSignal);
  int n = 0, tracking = 0;
  absl::Status s = client.WatchRangeBearing(id, [&](const v1::RangeBearing& rb) {
    PrintResult(rb.status(), rb.frame_index(), rb.has_box() ? &rb.box() : nullptr, 0.f, 0.f, rb,
                0.0, rb.timestamp_ns(), 0, json);
    ++n;
    tracking += rb.status() == v1::TRACK_STATUS_TRACKING;
    return !g_stop;
  });
  auto end = client.DescribeSession(id);
  if (!a.switches.count("keep") || !a.switches.at("keep")) client.CloseSession(id).IgnoreError();
  if (!s.ok()) return Fail(s);
  if (!json) {
    std::printf("summary: frames=%d tracking=%d source_state=%s session=%s\n", n, tracking,
                end.ok() ? end->source_state().c_str() : "?", id.c_str());
  }
  return 0;
}

int Track(wingman::Client& client, const Args& a, bool json) {
  if (a.positional.size() < 2) return Usage("track needs a SOURCE");
  if (a.switches.count("source-on-daemon") && a.switches.at("source-on-daemon")) {
    return TrackOnDaemon(client, a, json);
  }
  auto source = OpenSource(a.positional[1]);
  if (!source.ok()) return Fail(source.status());
  auto first = (*source)->Next();
  if (!first.ok()) return Fail(first.status());
  if (first->empty()) return Fail(absl::InvalidArgumentError("the source has no frames"));

  v1::OpenSessionRequest req;
  if (auto it = a.values.find("session"); it != a.values.end()) req.set_session_id(it->second);
  req.set_image_width(first->cols);
  req.set_image_height(first->rows);
  req.set_camera_type(first->type() == CV_16UC1 ? v1::CAMERA_TYPE_THERMAL : v1::CAMERA_TYPE_DAY);
  auto filled = FillCamera(a, (*source)->calibration(), first->size(), (*source)->fps(), &req);
  if (!filled.ok()) return Usage(std::string(filled.status().message()));
  const double fps = *filled;
  const double target_size = req.target_size_m();
  const bool realtime = a.switches.count("realtime") && a.switches.at("realtime");
  // --second SOURCE: the session's other camera (day + thermal), its frames interleaved with the
  // first source's, frame i of both with the same timestamp.
  std::unique_ptr<FrameSource> second;
  cv::Mat second_frame;
  v1::CameraType second_type = v1::CAMERA_TYPE_UNSPECIFIED;
  if (auto it = a.values.find("second"); it != a.values.end()) {
    auto s2 = OpenSource(it->second);
    if (!s2.ok()) return Fail(s2.status());
    second = *std::move(s2);
    auto f2 = second->Next();
    if (!f2.ok()) return Fail(f2.status());
    if (f2->empty()) return Fail(absl::InvalidArgumentError("--second: the source has no frames"));
    second_frame = *f2;
    second_type = req.camera_type() == v1::CAMERA_TYPE_DAY ? v1::CAMERA_TYPE_THERMAL : v1::CAMERA_TYPE_DAY;
    v1::OpenSessionRequest tmp;
    Args a2 = a;  // the second camera's calibration: --second-calibration, else its folder's
    a2.values.erase("calibration");
    a2.values.erase("target-size");
    a2.values.erase("fps");
    if (auto c = a.values.find("second-calibration"); c != a.values.end()) a2.values["calibration"] = c->second;
    auto f = FillCamera(a2, second->calibration(), second_frame.size(), fps, &tmp);
    if (!f.ok()) return Usage(absl::StrCat("--second: ", f.status().message()));
    auto* sc = req.mutable_second_camera();
    sc->set_camera_type(second_type);
    sc->set_image_width(second_frame.cols);
    sc->set_image_height(second_frame.rows);
    *sc->mutable_intrinsics() = tmp.intrinsics();
    if (tmp.has_camera_to_body()) *sc->mutable_camera_to_body() = tmp.camera_to_body();
  }

  // --detector FILE: a trained detector (wingman-train) finds the target; no box needed.
  const auto detector_flag = a.values.find("detector");
  if (detector_flag != a.values.end()) {
    std::ifstream in(detector_flag->second, std::ios::binary);
    if (!in) {
      return Fail(absl::NotFoundError(absl::StrCat("detector model '", detector_flag->second,
                                                   "' cannot be read")));
    }
    std::stringstream bytes;
    bytes << in.rdbuf();
    req.set_detector_model(bytes.str());
  }
  std::optional<cv::Rect2f> init;
  if (detector_flag == a.values.end()) init = (*source)->first_box();
  auto init_flag = InitFlag(a);
  if (!init_flag.ok()) return Fail(init_flag.status());
  if (*init_flag) init = *init_flag;
  if (!init && detector_flag == a.values.end()) {
    return Usage("track needs --init x,y,w,h (or --detector FILE) for this source");
  }
  int max_frames = -1;
  if (auto it = a.values.find("frames"); it != a.values.end() && !absl::SimpleAtoi(it->second, &max_frames)) {
    return Usage("--frames must be an integer");
  }
  std::string encode = "raw";
  if (auto it = a.values.find("encode"); it != a.values.end()) encode = it->second;
  if (encode != "raw" && encode != "jpg" && encode != "png") return Usage("--encode raw|jpg|png");

  auto info = client.OpenSession(req);
  if (!info.ok()) return Fail(info.status());
  const std::string id = info->session_id();
  if (!json) {
    std::printf("session %s: %dx%d, backend %s, target %.3g m (%s)\n", id.c_str(), first->cols,
                first->rows, info->backend().c_str(), target_size,
                SizeReferenceWord(info->size_reference()));
  }
  cv::VideoWriter video;
  if (auto it = a.values.find("save-video"); it != a.values.end()) {
    video.open(it->second, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
               first->size());
    if (!video.isOpened()) {
      client.CloseSession(id).IgnoreError();
      return Fail(absl::InvalidArgumentError(absl::StrCat("cannot write video '", it->second, "'")));
    }
  }
  auto stream = client.StartTrack(id);
  if (!stream.ok()) return Fail(stream.status());
  std::signal(SIGINT, OnSignal);
  const double period_ns = 1e9 / fps;
  const auto start = std::chrono::steady_clock::now();
  cv::Mat frame = *first;
  int n = 0, tracking = 0, lost = 0;
  std::vector<double> latencies;
  absl::Status failure;
  while (!frame.empty() && (max_frames < 0 || n < max_frames) && !g_stop) {
    const int64_t t = static_cast<int64_t>(n * period_ns);
    // --realtime: frame n leaves at start + n / fps, as from a camera.
    if (realtime) std::this_thread::sleep_until(start + std::chrono::nanoseconds(t));
    auto msg = encode == "raw" ? wingman::MakeRawFrame(frame, t)
                               : wingman::MakeEncodedFrame(frame, "." + encode, t);
    if (!msg.ok()) {
      failure = msg.status();
      break;
    }
    if (second) msg->set_camera(req.camera_type());
    if (auto s = (*stream)->Send(*std::move(msg), n, n == 0 ? init : std::nullopt); !s.ok()) break;
    auto r = (*stream)->Receive();
    if (!r.ok()) break;
    std::optional<v1::TrackResponse> r2;
    if (second) {
      if (second_frame.empty()) break;  // the shorter source ends the run
      auto m2 = encode == "raw" ? wingman::MakeRawFrame(second_frame, t)
                                : wingman::MakeEncodedFrame(second_frame, "." + encode, t);
      if (!m2.ok()) {
        failure = m2.status();
        break;
      }
      m2->set_camera(second_type);
      if (auto s = (*stream)->Send(*std::move(m2), n); !s.ok()) break;
      auto rr = (*stream)->Receive();
      if (!rr.ok()) break;
      r2 = *rr;
      auto next2 = second->Next();
      if (!next2.ok()) {
        failure = next2.status();
        break;
      }
      second_frame = *next2;
    }
    // The result of the camera that tracked (the active one) counts.
    const v1::TrackResponse& counted =
        r2 && r2->status() != v1::TRACK_STATUS_STANDBY ? *r2 : *r;
    tracking += counted.status() == v1::TRACK_STATUS_TRACKING;
    lost += counted.status() == v1::TRACK_STATUS_LOST ||
            counted.status() == v1::TRACK_STATUS_REDETECTING ||
            counted.status() == v1::TRACK_STATUS_ABSENT;
    latencies.push_back(counted.latency_ms());
    for (const v1::TrackResponse* x : {&*r, r2 ? &*r2 : nullptr}) {
      if (x == nullptr) continue;
      PrintResult(x->status(), x->frame_index(), x->has_box() ? &x->box() : nullptr, x->psr(),
                  x->apce(), x->range_bearing(), x->latency_ms(), x->timestamp_ns(),
                  x->dropped_frames(), json, second ? CameraName(x->camera()) : "",
                  second ? CameraName(x->active_camera()) : "");
    }
    if (video.isOpened()) {
      cv::Mat canvas = ForDisplay(frame);
      Annotate(&canvas, *r);
      video.write(canvas);
    }
    ++n;
    auto next = (*source)->Next();
    if (!next.ok()) {
      failure = next.status();
      break;
    }
    frame = *next;
  }
  absl::Status end = (*stream)->Finish();
  if (!a.switches.count("keep") || !a.switches.at("keep")) client.CloseSession(id).IgnoreError();
  if (!end.ok()) return Fail(end);
  if (!failure.ok()) return Fail(failure);
  std::sort(latencies.begin(), latencies.end());
  const double median = latencies.empty() ? 0.0 : latencies[latencies.size() / 2];
  if (!json) {
    std::printf("summary: frames=%d tracking=%d lost=%d median_latency_ms=%.3f session=%s%s\n", n,
                tracking, lost, median, id.c_str(),
                a.switches.count("keep") && a.switches.at("keep") ? " (kept open)" : "");
  }
  return 0;
}

int Range(wingman::Client& client, const Args& a, bool json) {
  auto it = a.values.find("session");
  if (it == a.values.end()) return Usage("range needs --session ID");
  const std::string id = it->second;
  const bool watch = a.switches.count("watch") && a.switches.at("watch");
  if (!watch) {
    int64_t at = 0;
    if (auto t = a.values.find("at"); t != a.values.end() && !absl::SimpleAtoi(t->second, &at)) {
      return Usage("--at must be a timestamp in nanoseconds");
    }
    double max_age = 0.0;
    if (auto m = a.values.find("max-age"); m != a.values.end() && !absl::SimpleAtod(m->second, &max_age)) {
      return Usage("--max-age must be a number of seconds");
    }
    auto rb = client.GetRangeBearing(id, at, max_age);
    if (!rb.ok()) return Fail(rb.status());
    std::printf("%s\n", json ? absl::StrCat("{", RangeBearingJson(*rb), "}").c_str()
                             : RangeBearingText(*rb).c_str());
    return 0;
  }
  int count = -1;
  if (auto c = a.values.find("count"); c != a.values.end() && !absl::SimpleAtoi(c->second, &count)) {
    return Usage("--count must be an integer");
  }
  std::signal(SIGINT, OnSignal);
  int seen = 0;
  absl::Status s = client.WatchRangeBearing(id, [&](const v1::RangeBearing& rb) {
    std::printf("%s\n", json ? absl::StrCat("{", RangeBearingJson(rb), "}").c_str()
                             : RangeBearingText(rb).c_str());
    std::fflush(stdout);
    ++seen;
    return !g_stop && (count < 0 || seen < count);
  });
  if (!s.ok()) return Fail(s);
  return 0;
}

int Follow(wingman::Client& client, const Args& a, bool json) {
  auto it = a.values.find("session");
  if (it == a.values.end()) return Usage("follow needs --session ID");
  auto p = a.values.find("pose");
  if (p == a.values.end()) return Usage("follow needs --pose x,y,z[,qw,qx,qy,qz]");
  auto pose = ParseList(p->second, "pose", 3, 7);
  if (!pose.ok()) return Fail(pose.status());
  if (pose->size() != 3 && pose->size() != 7) return Usage("--pose takes 3 or 7 numbers");
  v1::GetFollowWaypointRequest req;
  req.set_session_id(it->second);
  auto* fp = req.mutable_follower_pose();
  fp->mutable_position()->set_x((*pose)[0]);
  fp->mutable_position()->set_y((*pose)[1]);
  fp->mutable_position()->set_z((*pose)[2]);
  if (pose->size() == 7) {
    fp->set_qw((*pose)[3]);
    fp->set_qx((*pose)[4]);
    fp->set_qy((*pose)[5]);
    fp->set_qz((*pose)[6]);
  }
  int64_t t = 0;
  if (auto ts = a.values.find("time"); ts != a.values.end()) {
    if (!absl::SimpleAtoi(ts->second, &t)) return Usage("--time must be nanoseconds");
  } else {
    // Default: the time of the latest processed frame, so that vision counts as fresh.
    auto rb = client.GetRangeBearing(it->second);
    if (rb.ok()) t = rb->timestamp_ns();
  }
  fp->set_timestamp_ns(t);
  if (auto b = a.values.find("broadcast"); b != a.values.end()) {
    auto v = ParseList(b->second, "broadcast", 3, 3);
    if (!v.ok()) return Fail(v.status());
    req.mutable_leader_broadcast()->set_x((*v)[0]);
    req.mutable_leader_broadcast()->set_y((*v)[1]);
    req.mutable_leader_broadcast()->set_z((*v)[2]);
  }
  auto wp = client.GetFollowWaypoint(req);
  if (!wp.ok()) return Fail(wp.status());
  const char* source = wp->source() == v1::LEADER_SOURCE_VISION      ? "vision"
                       : wp->source() == v1::LEADER_SOURCE_BROADCAST ? "broadcast"
                                                                     : "none";
  const char* selection = wp->selection() == v1::WAYPOINT_SELECTION_TRAJECTORY ? "trajectory"
                          : wp->selection() == v1::WAYPOINT_SELECTION_MOTION_FALLBACK
                              ? "motion_fallback"
                              : "hold_fallback";
  if (json) {
    std::printf("{\"valid\":%s,\"waypoint\":[%s,%s,%s],\"leader\":[%s,%s,%s],\"source\":\"%s\","
                "\"selection\":\"%s\",\"difference_m\":%s,\"trajectory_size\":%u}\n",
                wp->valid() ? "true" : "false", Num(wp->waypoint().x()).c_str(),
                Num(wp->waypoint().y()).c_str(), Num(wp->waypoint().z()).c_str(),
                Num(wp->leader_position().x()).c_str(), Num(wp->leader_position().y()).c_str(),
                Num(wp->leader_position().z()).c_str(), source, selection,
                Num(wp->vision_broadcast_difference_m()).c_str(), wp->trajectory_size());
  } else if (!wp->valid()) {
    std::printf("no waypoint: neither a fresh vision estimate nor a broadcast\n");
  } else {
    std::printf("waypoint (%.2f, %.2f, %.2f) m  leader (%.2f, %.2f, %.2f) m  source %s  selection %s\n",
                wp->waypoint().x(), wp->waypoint().y(), wp->waypoint().z(),
                wp->leader_position().x(), wp->leader_position().y(), wp->leader_position().z(),
                source, selection);
  }
  return 0;
}

int Sessions(wingman::Client& client, bool json) {
  auto list = client.ListSessions();
  if (!list.ok()) return Fail(list.status());
  if (!json && list->empty()) std::printf("no sessions\n");
  for (const auto& s : *list) {
    if (json) {
      std::printf("{\"session\":\"%s\",\"width\":%u,\"height\":%u,\"backend\":\"%s\",\"target_set\":%s,"
                  "\"streaming\":%s,\"frames_processed\":%llu,\"target_size_m\":%g,"
                  "\"size_reference\":\"%s\"}\n",
                  s.session_id().c_str(), s.image_width(), s.image_height(), s.backend().c_str(),
                  s.target_set() ? "true" : "false", s.streaming() ? "true" : "false",
                  static_cast<unsigned long long>(s.frames_processed()), s.target_size_m(),
                  SizeReferenceWord(s.size_reference()));
    } else {
      std::printf("%-16s %ux%u  backend %-6s target %-3s streaming %-3s frames %llu  size %.3g m (%s)\n",
                  s.session_id().c_str(), s.image_width(), s.image_height(), s.backend().c_str(),
                  s.target_set() ? "yes" : "no", s.streaming() ? "yes" : "no",
                  static_cast<unsigned long long>(s.frames_processed()), s.target_size_m(),
                  SizeReferenceWord(s.size_reference()));
    }
  }
  return 0;
}

int Metrics(wingman::Client& client, const Args& a, bool json) {
  auto it = a.values.find("session");
  if (it == a.values.end()) return Usage("metrics needs --session ID");
  auto m = client.GetSessionMetrics(it->second);
  if (!m.ok()) return Fail(m.status());
  std::printf(json ? "{\"session\":\"%s\",\"received\":%llu,\"processed\":%llu,\"dropped\":%llu,"
                     "\"fps\":%.3f,\"latency_p50_ms\":%.3f,\"latency_p90_ms\":%.3f,"
                     "\"latency_p99_ms\":%.3f,\"tracking\":%llu,\"uncertain\":%llu,\"lost\":%llu}\n"
                   : "%s: received %llu processed %llu dropped %llu  fps %.1f  latency p50 %.2f "
                     "p90 %.2f p99 %.2f ms  tracking %llu uncertain %llu lost %llu\n",
              m->session_id().c_str(), static_cast<unsigned long long>(m->frames_received()),
              static_cast<unsigned long long>(m->frames_processed()),
              static_cast<unsigned long long>(m->frames_dropped()), m->fps(), m->latency_p50_ms(),
              m->latency_p90_ms(), m->latency_p99_ms(),
              static_cast<unsigned long long>(m->tracking()),
              static_cast<unsigned long long>(m->uncertain()),
              static_cast<unsigned long long>(m->lost()));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  auto args = ParseArgs(argc, argv);
  if (!args.ok()) return Usage(std::string(args.status().message()));
  const Args& a = *args;
  if (a.positional.empty() || (a.switches.count("help") && a.switches.at("help"))) return Usage("");
  const bool json = a.switches.count("json") && a.switches.at("json");
  wingman::ClientOptions options;
  if (auto it = a.values.find("server"); it != a.values.end()) options.address = it->second;
  if (auto it = a.values.find("timeout-ms"); it != a.values.end()) {
    int ms = 0;
    if (!absl::SimpleAtoi(it->second, &ms) || ms <= 0) return Usage("--timeout-ms must be > 0");
    options.deadline = std::chrono::milliseconds(ms);
  }
  auto client = wingman::Client::Connect(options);
  if (!client.ok()) return Fail(client.status());
  const std::string& cmd = a.positional[0];
  if (cmd == "track") return Track(**client, a, json);
  if (cmd == "range") return Range(**client, a, json);
  if (cmd == "follow") return Follow(**client, a, json);
  if (cmd == "sessions") return Sessions(**client, json);
  if (cmd == "metrics") return Metrics(**client, a, json);
  if (cmd == "close") {
    auto it = a.values.find("session");
    if (it == a.values.end()) return Usage("close needs --session ID");
    if (auto s = (*client)->CloseSession(it->second); !s.ok()) return Fail(s);
    if (!json) std::printf("closed %s\n", it->second.c_str());
    return 0;
  }
  if (cmd == "health") {
    auto h = (*client)->Health("");
    if (!h.ok()) return Fail(h.status());
    std::printf(json ? "{\"status\":\"%s\"}\n" : "%s\n", *h ? "SERVING" : "NOT_SERVING");
    return *h ? 0 : 1;
  }
  return Usage(absl::StrCat("unknown command '", cmd, "'"));
}
