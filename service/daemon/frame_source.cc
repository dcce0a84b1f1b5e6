// Frames a session reads itself (frame_source.h).
#include "service/daemon/frame_source.h"

#include <algorithm>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "service/sequence/sequence.h"

namespace wingman::daemon {
namespace {

bool AllDigits(const std::string& s) {
  return !s.empty() && s.size() <= 3 && std::all_of(s.begin(), s.end(), [](char c) {
    return c >= '0' && c <= '9';
  });
}

// BGRA and 16-bit colour from VideoCapture are brought to the tracker's types, as ReadFrameFile
// does for files.
cv::Mat Normalize(const cv::Mat& m) {
  if (m.type() == CV_8UC4) {
    cv::Mat bgr;
    cv::cvtColor(m, bgr, cv::COLOR_BGRA2BGR);
    return bgr;
  }
  if (m.depth() == CV_16U && m.channels() > 1) {
    cv::Mat gray;
    cv::cvtColor(m, gray, m.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
    return gray;
  }
  return m;
}

}  // namespace

absl::StatusOr<std::unique_ptr<FrameSource>> FrameSource::Open(const std::string& spec) {
  namespace fs = std::filesystem;
  std::unique_ptr<FrameSource> s(new FrameSource());
  s->spec_ = spec;
  auto cannot = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("source '", spec, "': ", why));
  };
  std::error_code ec;
  if (spec.empty()) return cannot("empty");
  if (AllDigits(spec)) {
    s->live_ = true;
    s->capture_ = std::make_unique<cv::VideoCapture>(std::stoi(spec), cv::CAP_V4L2);
    if (!s->capture_->isOpened()) return cannot("no V4L2 camera with this index");
  } else if (spec.find('!') != std::string::npos) {
    s->live_ = true;
    s->capture_ = std::make_unique<cv::VideoCapture>(spec, cv::CAP_GSTREAMER);
    if (!s->capture_->isOpened()) {
      return cannot("GStreamer cannot run this pipeline (it must end in an appsink)");
    }
  } else if (fs::is_directory(spec, ec)) {
    const fs::path img = fs::path(spec) / "img";
    auto files = sequence::ListFrameFiles(fs::is_directory(img, ec) ? img.string() : spec);
    if (!files.ok()) return cannot(std::string(files.status().message()));
    s->files_ = *std::move(files);
  } else if (spec.find('%') != std::string::npos) {
    s->capture_ = std::make_unique<cv::VideoCapture>(spec, cv::CAP_IMAGES);
    if (!s->capture_->isOpened()) return cannot("no image matches this pattern");
  } else {
    if (!fs::exists(spec, ec)) {
      return absl::NotFoundError(absl::StrCat("source '", spec, "': no such file or folder"));
    }
    // FFmpeg reads video files; probing every backend (CAP_ANY) would also wake camera
    // libraries (libdc1394 / libusb) that leak.
    s->capture_ = std::make_unique<cv::VideoCapture>(spec, cv::CAP_FFMPEG);
    if (!s->capture_->isOpened()) return cannot("FFmpeg cannot open it as a video");
    const double fps = s->capture_->get(cv::CAP_PROP_FPS);
    if (fps > 0.0 && fps < 1000.0) s->native_fps_ = fps;
  }
  auto first = s->Next();
  if (!first.ok()) return cannot(std::string(first.status().message()));
  if (first->empty()) return cannot("it has no frame");
  s->first_ = *first;
  s->first_taken_ = false;
  return s;
}

absl::StatusOr<cv::Mat> FrameSource::Next() {
  if (!first_.empty() && !first_taken_) {
    first_taken_ = true;
    return first_;
  }
  if (capture_) {
    cv::Mat m;
    if (!capture_->read(m) || m.empty()) {
      if (live_) return absl::UnavailableError(absl::StrCat("source '", spec_, "' stopped delivering"));
      return cv::Mat();
    }
    return Normalize(m);
  }
  if (next_file_ >= files_.size()) return cv::Mat();
  return sequence::ReadFrameFile(files_[next_file_++]);
}

}  // namespace wingman::daemon
