#include "bench/eval/trackers.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/tracking.hpp>
#include <opencv2/tracking/tracking_legacy.hpp>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "kernels/absl_interop.h"
#include "service/tracker/tracker.h"

namespace wingman::eval {
namespace {

// The OpenCV trackers want 8-bit BGR: gray is expanded, 16-bit thermal scaled by 1/256 (a fixed
// scale, so appearance does not change from frame to frame as it would with per-frame min-max).
cv::Mat ToBgr8(const cv::Mat& frame) {
  cv::Mat eight = frame;
  if (frame.depth() == CV_16U) frame.convertTo(eight, CV_8U, 1.0 / 256.0);
  if (eight.channels() == 1) {
    cv::Mat bgr;
    cv::cvtColor(eight, bgr, cv::COLOR_GRAY2BGR);
    return bgr;
  }
  return eight;
}

absl::Status CheckFrame(const cv::Mat& frame) {
  if (frame.empty()) return absl::InvalidArgumentError("empty frame");
  const int type = frame.type();
  if (type != CV_8UC1 && type != CV_8UC3 && type != CV_16UC1) {
    return absl::InvalidArgumentError(absl::StrCat("unsupported frame type ", type));
  }
  return absl::OkStatus();
}

absl::Status CheckBox(const cv::Rect2f& box) {
  if (!std::isfinite(box.x) || !std::isfinite(box.y) || !std::isfinite(box.width) ||
      !std::isfinite(box.height) || box.width < 1.f || box.height < 1.f) {
    return absl::InvalidArgumentError("init box must be finite with sides >= 1 px");
  }
  return absl::OkStatus();
}

// An integer box for the OpenCV 4 API: rounded corner, sides at least 1 px.
cv::Rect ToIntRect(const cv::Rect2f& box) {
  return cv::Rect(cvRound(box.x), cvRound(box.y), std::max(1, cvRound(box.width)),
                  std::max(1, cvRound(box.height)));
}

TrackerOutput Found(const cv::Rect2f& box) { return TrackerOutput{box, 1.f}; }
TrackerOutput Lost() { return TrackerOutput{std::nullopt, 0.f}; }

// wingman::Tracker: a box when the result is a measurement (tracking, uncertain), confidence =
// translation PSR; no box and confidence 0 otherwise (lost, re-detecting, absent).
class WingmanAdapter : public TrackerAdapter {
 public:
  WingmanAdapter(std::string name, std::unique_ptr<Tracker> tracker)
      : name_(std::move(name)), tracker_(std::move(tracker)) {}

  const std::string& name() const override { return name_; }

  absl::Status Init(const cv::Mat& frame, const cv::Rect2f& box) override {
    return tracker_->Init(frame, box);
  }

  absl::StatusOr<TrackerOutput> Update(const cv::Mat& frame) override {
    absl::StatusOr<TrackResult> result = tracker_->Update(frame);
    if (!result.ok()) return result.status();
    // Only a measurement is a box; a predicted box while lost or absent is not reported.
    if (!HasMeasurement(result->status)) return TrackerOutput{std::nullopt, 0.f};
    return TrackerOutput{result->box, result->psr};
  }

 private:
  const std::string name_;
  std::unique_ptr<Tracker> tracker_;
};

// An OpenCV 4 tracker (cv::Tracker: CSRT, KCF), created anew on every Init.
class OpenCvAdapter : public TrackerAdapter {
 public:
  using Factory = cv::Ptr<cv::Tracker> (*)();

  OpenCvAdapter(std::string name, Factory factory) : name_(std::move(name)), factory_(factory) {}

  const std::string& name() const override { return name_; }

  absl::Status Init(const cv::Mat& frame, const cv::Rect2f& box) override {
    if (absl::Status s = CheckFrame(frame); !s.ok()) return s;
    if (absl::Status s = CheckBox(box); !s.ok()) return s;
    try {
      tracker_ = factory_();
      tracker_->init(ToBgr8(frame), ToIntRect(box));
    } catch (const cv::Exception& e) {
      tracker_.reset();
      return absl::InternalError(absl::StrCat(name_, " init: ", e.what()));
    }
    return absl::OkStatus();
  }

  absl::StatusOr<TrackerOutput> Update(const cv::Mat& frame) override {
    if (tracker_.empty()) return absl::FailedPreconditionError(name_ + ": Update before Init");
    if (absl::Status s = CheckFrame(frame); !s.ok()) return s;
    cv::Rect box;
    bool found = false;
    try {
      found = tracker_->update(ToBgr8(frame), box);
    } catch (const cv::Exception& e) {
      return absl::InternalError(absl::StrCat(name_, " update: ", e.what()));
    }
    if (!found || box.width <= 0 || box.height <= 0) return Lost();
    return Found(cv::Rect2f(box));
  }

 private:
  std::string name_;
  Factory factory_;
  cv::Ptr<cv::Tracker> tracker_;
};

// An OpenCV legacy tracker (cv::legacy::Tracker: MOSSE, TLD), created anew on every Init.
class LegacyOpenCvAdapter : public TrackerAdapter {
 public:
  using Factory = cv::Ptr<cv::legacy::Tracker> (*)();

  LegacyOpenCvAdapter(std::string name, Factory factory)
      : name_(std::move(name)), factory_(factory) {}

  const std::string& name() const override { return name_; }

  absl::Status Init(const cv::Mat& frame, const cv::Rect2f& box) override {
    if (absl::Status s = CheckFrame(frame); !s.ok()) return s;
    if (absl::Status s = CheckBox(box); !s.ok()) return s;
    bool ok = false;
    try {
      tracker_ = factory_();
      ok = tracker_->init(ToBgr8(frame), cv::Rect2d(box));
    } catch (const cv::Exception& e) {
      tracker_.reset();
      return absl::InternalError(absl::StrCat(name_, " init: ", e.what()));
    }
    if (!ok) {
      tracker_.reset();
      return absl::InternalError(absl::StrCat(name_, " init failed"));
    }
    return absl::OkStatus();
  }

  absl::StatusOr<TrackerOutput> Update(const cv::Mat& frame) override {
    if (tracker_.empty()) return absl::FailedPreconditionError(name_ + ": Update before Init");
    if (absl::Status s = CheckFrame(frame); !s.ok()) return s;
    cv::Rect2d box;
    bool found = false;
    try {
      found = tracker_->update(ToBgr8(frame), box);
    } catch (const cv::Exception& e) {
      return absl::InternalError(absl::StrCat(name_, " update: ", e.what()));
    }
    if (!found || !(box.width > 0) || !(box.height > 0)) return Lost();
    return Found(cv::Rect2f(box));
  }

 private:
  std::string name_;
  Factory factory_;
  cv::Ptr<cv::legacy::Tracker> tracker_;
};

cv::Ptr<cv::Tracker> MakeCsrt() { return cv::TrackerCSRT::create(); }
cv::Ptr<cv::Tracker> MakeKcf() { return cv::TrackerKCF::create(); }
cv::Ptr<cv::legacy::Tracker> MakeMosse() { return cv::legacy::TrackerMOSSE::create(); }
cv::Ptr<cv::legacy::Tracker> MakeTld() { return cv::legacy::TrackerTLD::create(); }

}  // namespace

const std::vector<std::string>& TrackerNames() {
  static const auto* const kNames =
      new std::vector<std::string>{"wingman", "wingman-cpu", "wingman-vulkan", "csrt",
                                   "kcf", "mosse", "tld"};
  return *kNames;
}

bool IsKnownTracker(std::string_view name) {
  const std::vector<std::string>& names = TrackerNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

absl::StatusOr<std::unique_ptr<TrackerAdapter>> CreateTrackerAdapter(std::string_view name) {
  // wingman on the backend "auto" chooses; wingman-cpu / wingman-vulkan force one (the
  // Vulkan one fails clearly where there is no Vulkan device).
  if (name == "wingman" || name == "wingman-cpu" || name == "wingman-vulkan") {
    kernels::BackendOptions backend_options;
    backend_options.kind = name == "wingman" ? "auto" : std::string(name.substr(8));
    auto backend = kernels::CreateBackend(backend_options);
    if (!backend.ok()) return kernels::ToAbsl(backend.status());
    absl::StatusOr<std::unique_ptr<Tracker>> tracker =
        Tracker::Create(TrackerOptions{}, std::shared_ptr<kernels::Backend>(*std::move(backend)));
    if (!tracker.ok()) return tracker.status();
    return std::make_unique<WingmanAdapter>(std::string(name), *std::move(tracker));
  }
  if (name == "csrt") return std::make_unique<OpenCvAdapter>("csrt", &MakeCsrt);
  if (name == "kcf") return std::make_unique<OpenCvAdapter>("kcf", &MakeKcf);
  if (name == "mosse") return std::make_unique<LegacyOpenCvAdapter>("mosse", &MakeMosse);
  if (name == "tld") return std::make_unique<LegacyOpenCvAdapter>("tld", &MakeTld);
  return absl::InvalidArgumentError(absl::StrCat("unknown tracker '", std::string(name),
                                                 "' (known: ", absl::StrJoin(TrackerNames(), ", "),
                                                 ")"));
}

}  // namespace wingman::eval
