// The planner example's flight mode: truth files, measures and the plot (flight_report.h).
#include "examples/planner/flight_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace wingman::planner {
namespace {

constexpr double kDeg = 180.0 / M_PI;

// A CSV file with a header line: rows of named columns.
struct Csv {
  std::map<std::string, int> columns;
  std::vector<std::vector<std::string>> rows;
};

absl::StatusOr<Csv> ReadCsv(const std::string& path, const std::vector<std::string>& required) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("'", path, "' not found"));
  Csv csv;
  std::string line;
  if (!std::getline(in, line)) return absl::InvalidArgumentError(absl::StrCat("'", path, "' is empty"));
  std::vector<std::string> header = absl::StrSplit(absl::StripAsciiWhitespace(line), ',');
  for (size_t i = 0; i < header.size(); ++i) csv.columns[header[i]] = static_cast<int>(i);
  for (const std::string& name : required) {
    if (!csv.columns.count(name)) {
      return absl::InvalidArgumentError(absl::StrCat("'", path, "': no column '", name, "'"));
    }
  }
  for (int n = 2; std::getline(in, line); ++n) {
    line = std::string(absl::StripAsciiWhitespace(line));
    if (line.empty()) continue;
    std::vector<std::string> row = absl::StrSplit(line, ',');
    if (row.size() != header.size()) {
      return absl::InvalidArgumentError(absl::StrCat("'", path, "' line ", n, ": ", row.size(),
                                                     " values, the header has ", header.size()));
    }
    csv.rows.push_back(std::move(row));
  }
  return csv;
}

absl::StatusOr<double> Number(const Csv& csv, size_t row, const std::string& column,
                              const std::string& path) {
  double v = 0;
  const std::string& text = csv.rows[row][csv.columns.at(column)];
  if (!absl::SimpleAtod(text, &v) || !std::isfinite(v)) {
    return absl::InvalidArgumentError(absl::StrCat("'", path, "' line ", row + 2, ": ", column,
                                                   " = '", text, "' is not a finite number"));
  }
  return v;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

double Iou(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double inter = (a & b).area();
  const double uni = a.area() + b.area() - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

cv::Scalar StatusColor(const std::string& status) {
  if (status == "tracking" || status == "initialized") return {60, 170, 40};
  if (status == "uncertain") return {0, 170, 255};
  if (status == "redetecting" || status == "searching") return {200, 120, 0};
  return {40, 40, 220};  // lost, absent, no_target
}

}  // namespace

absl::StatusOr<std::vector<FlightFrame>> LoadFlight(const std::string& dir) {
  const std::string truth_path = dir + "/truth.csv", poses_path = dir + "/poses.csv",
                    boxes_path = dir + "/groundtruth.txt";
  auto truth = ReadCsv(truth_path, {"frame", "timestamp", "range_m", "azimuth_rad",
                                    "elevation_rad", "visible"});
  if (!truth.ok()) return truth.status();
  auto poses = ReadCsv(poses_path, {"frame", "follower_x", "follower_y", "follower_z",
                                    "follower_qw", "follower_qx", "follower_qy", "follower_qz",
                                    "leader_x", "leader_y", "leader_z"});
  if (!poses.ok()) return poses.status();
  if (truth->rows.size() != poses->rows.size() || truth->rows.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(truth_path, " has ", truth->rows.size(),
                                                   " frames, ", poses_path, " ",
                                                   poses->rows.size(), " (need the same, > 0)"));
  }
  std::ifstream boxes(boxes_path);
  if (!boxes) return absl::NotFoundError(absl::StrCat("'", boxes_path, "' not found"));
  std::vector<FlightFrame> out(truth->rows.size());
  for (size_t i = 0; i < out.size(); ++i) {
    FlightFrame& f = out[i];
    f.frame = static_cast<int>(i);
    double v[6];
    const char* names[] = {"timestamp", "range_m", "azimuth_rad", "elevation_rad", "visible", "frame"};
    for (int k = 0; k < 6; ++k) {
      auto n = Number(*truth, i, names[k], truth_path);
      if (!n.ok()) return n.status();
      v[k] = *n;
    }
    if (static_cast<size_t>(v[5]) != i) {
      return absl::InvalidArgumentError(absl::StrCat("'", truth_path, "' line ", i + 2,
                                                     ": frame ", v[5], ", expected ", i));
    }
    f.timestamp_s = v[0];
    f.range_m = v[1];
    f.azimuth_rad = v[2];
    f.elevation_rad = v[3];
    f.visible = v[4] != 0.0;
    double p[10];
    const char* pose_names[] = {"follower_x", "follower_y", "follower_z", "follower_qw",
                                "follower_qx", "follower_qy", "follower_qz", "leader_x",
                                "leader_y", "leader_z"};
    for (int k = 0; k < 10; ++k) {
      auto n = Number(*poses, i, pose_names[k], poses_path);
      if (!n.ok()) return n.status();
      p[k] = *n;
    }
    f.follower_position = Eigen::Vector3d(p[0], p[1], p[2]);
    f.follower_rotation = Eigen::Quaterniond(p[3], p[4], p[5], p[6]).normalized();
    f.leader_position = Eigen::Vector3d(p[7], p[8], p[9]);
    std::string line;
    if (!std::getline(boxes, line)) {
      return absl::InvalidArgumentError(
          absl::StrCat("'", boxes_path, "' has fewer lines than ", truth_path, "'s ", out.size()));
    }
    std::vector<std::string> parts =
        absl::StrSplit(absl::StripAsciiWhitespace(line), absl::ByAnyChar(", \t"), absl::SkipEmpty());
    double b[4];
    bool finite = parts.size() == 4;
    for (int k = 0; finite && k < 4; ++k) {
      finite = absl::SimpleAtod(parts[k], &b[k]) && std::isfinite(b[k]);
    }
    if (finite) f.box = cv::Rect2d(b[0], b[1], b[2], b[3]);
  }
  return out;
}

bool FlightReport::Add(const Answer& answer) {
  if (answer.frame < 0 || answer.frame >= static_cast<int>(flight_.size())) return false;
  answers_.push_back(answer);
  return true;
}

FlightSummary FlightReport::Summarize() const {
  FlightSummary s;
  std::vector<double> range_err, az_err, el_err, bearing_err, path_d, leader_d;
  std::vector<const Answer*> by_frame(flight_.size(), nullptr);
  for (const Answer& a : answers_) {
    by_frame[a.frame] = &a;
    const FlightFrame& t = flight_[a.frame];
    ++s.frames_seen;
    if (t.visible) {
      ++s.visible_seen;
      if (a.valid) {
        ++s.measured_visible;
        range_err.push_back(std::abs(a.range_m - t.range_m) / t.range_m);
        az_err.push_back(std::abs(a.azimuth_rad - t.azimuth_rad) * kDeg);
        el_err.push_back(std::abs(a.elevation_rad - t.elevation_rad) * kDeg);
        bearing_err.push_back(std::max(az_err.back(), el_err.back()));
      }
    } else if (a.valid) {
      ++s.false_measurements;
    }
    if (a.waypoint) {
      ++s.waypoints;
      double nearest = std::numeric_limits<double>::infinity();
      for (int g = 0; g <= a.frame; ++g) {
        nearest = std::min(nearest, (*a.waypoint - flight_[g].leader_position).norm());
      }
      path_d.push_back(nearest);
      leader_d.push_back((*a.waypoint - t.leader_position).norm());
    }
  }
  s.range_error_median = Percentile(range_err, 0.5);
  s.range_error_p90 = Percentile(range_err, 0.9);
  s.azimuth_error_median_deg = Percentile(az_err, 0.5);
  s.elevation_error_median_deg = Percentile(el_err, 0.5);
  s.bearing_error_p90_deg = Percentile(bearing_err, 0.9);
  s.waypoint_path_distance_median_m = Percentile(path_d, 0.5);
  s.waypoint_leader_distance_median_m = Percentile(leader_d, 0.5);
  // Re-acquisitions: every visible run that follows an invisible frame and that the planner saw.
  const int n = static_cast<int>(flight_.size());
  for (int f = 1; f < n; ++f) {
    if (!flight_[f].visible || flight_[f - 1].visible) continue;
    int end = f;
    while (end < n && flight_[end].visible) ++end;
    bool seen = false;
    Reacquisition r{f, -1};
    for (int g = f; g < end; ++g) {
      const Answer* a = by_frame[g];
      if (!a) continue;
      seen = true;
      if (a->valid && a->box && flight_[g].box && Iou(*a->box, *flight_[g].box) > 0.5) {
        r.delay_frames = g - f;
        break;
      }
    }
    if (seen) s.reacquisitions.push_back(r);
    f = end - 1;
  }
  return s;
}

std::string FlightReport::RowHeader() {
  return "   t_s  frame  status        range_m true/est    azimuth_deg true/est  "
         "elevation_deg true/est  waypoint_m (world) source";
}

std::string FlightReport::Row(double t_s) const {
  const Answer* a = nullptr;       // the latest answer at or before t_s
  const Answer* with_wp = nullptr; // the latest one with a waypoint (asked at --rate-hz)
  for (const Answer& x : answers_) {
    if (flight_[x.frame].timestamp_s > t_s + 1e-9) break;
    a = &x;
    if (x.waypoint) with_wp = &x;
  }
  if (!a) return absl::StrFormat("%6.1f  (no answer yet)", t_s);
  const FlightFrame& t = flight_[a->frame];
  // An estimate, or "--" when the frame had no measurement.
  auto est = [&](double v, const char* fmt) {
    if (!a->valid) return std::string("     --");
    char text[32];
    std::snprintf(text, sizeof(text), fmt, v);
    return std::string(text);
  };
  std::string true_range = t.visible ? absl::StrFormat("%6.2f", t.range_m) : std::string(" (out)");
  std::string wp = with_wp ? absl::StrFormat("(%6.2f, %6.2f, %6.2f) %s", with_wp->waypoint->x(),
                                             with_wp->waypoint->y(), with_wp->waypoint->z(),
                                             with_wp->waypoint_source)
                           : std::string("--");
  return absl::StrFormat("%6.1f  %5d  %-12s %s / %s   %+7.2f / %s    %+7.2f / %s     %s", t_s,
                         a->frame, a->status, true_range, est(a->range_m, "%6.2f"),
                         t.azimuth_rad * kDeg, est(a->azimuth_rad * kDeg, "%+7.2f"),
                         t.elevation_rad * kDeg, est(a->elevation_rad * kDeg, "%+7.2f"), wp);
}

std::string FlightReport::SummaryText(const FlightSummary& s) {
  std::string out = absl::StrFormat(
      "summary: frames_seen=%d visible=%d measured=%d (%.1f%%) false_measurements=%d\n"
      "  range error (relative): median %.2f%%  p90 %.2f%%\n"
      "  bearing error: azimuth median %.3f deg  elevation median %.3f deg  p90 (worse of the two) "
      "%.3f deg\n",
      s.frames_seen, s.visible_seen, s.measured_visible,
      s.visible_seen > 0 ? 100.0 * s.measured_visible / s.visible_seen : 0.0,
      s.false_measurements, 100.0 * s.range_error_median, 100.0 * s.range_error_p90,
      s.azimuth_error_median_deg, s.elevation_error_median_deg, s.bearing_error_p90_deg);
  int found = 0;
  std::string delays;
  for (const Reacquisition& r : s.reacquisitions) {
    found += r.delay_frames >= 0;
    absl::StrAppend(&delays, delays.empty() ? "" : ", ", "frame ", r.reappeared_frame, ": ",
                    r.delay_frames >= 0 ? absl::StrCat(r.delay_frames, " frames")
                                        : std::string("not re-acquired"));
  }
  absl::StrAppend(&out, absl::StrFormat("  re-acquisitions: %d of %d reappearances%s%s%s\n", found,
                                        s.reacquisitions.size(), delays.empty() ? "" : " (",
                                        delays, delays.empty() ? "" : ")"));
  absl::StrAppend(&out, absl::StrFormat("  waypoints: %d; median distance to the true leader path "
                                        "%.2f m, to the true leader %.2f m\n",
                                        s.waypoints, s.waypoint_path_distance_median_m,
                                        s.waypoint_leader_distance_median_m));
  return out;
}

absl::Status FlightReport::WritePlot(const std::string& path) const {
  constexpr int kW = 1100, kLeft = 80, kRight = 20, kPanelH = 170, kGap = 34, kTop = 40;
  constexpr int kStripH = 14;
  const int height = kTop + 3 * (kPanelH + kGap) + 2 * kStripH + 50;
  cv::Mat canvas(height, kW, CV_8UC3, cv::Scalar(255, 255, 255));
  const double t_end = std::max(flight_.back().timestamp_s, 1e-3);
  auto x_of = [&](double t) { return kLeft + static_cast<int>((kW - kLeft - kRight) * t / t_end); };
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(canvas, "wingman: true (black) vs estimated (dots: green tracking, orange uncertain)",
              {kLeft, 24}, font, 0.55, {0, 0, 0}, 1, cv::LINE_AA);

  std::vector<const Answer*> by_frame(flight_.size(), nullptr);
  for (const Answer& a : answers_) by_frame[a.frame] = &a;
  struct Panel {
    const char* label;
    double (*truth)(const FlightFrame&);
    double (*est)(const Answer&);
  };
  const Panel panels[] = {
      {"range m", [](const FlightFrame& f) { return f.range_m; },
       [](const Answer& a) { return a.range_m; }},
      {"azimuth deg", [](const FlightFrame& f) { return f.azimuth_rad * kDeg; },
       [](const Answer& a) { return a.azimuth_rad * kDeg; }},
      {"elevation deg", [](const FlightFrame& f) { return f.elevation_rad * kDeg; },
       [](const Answer& a) { return a.elevation_rad * kDeg; }},
  };
  for (int p = 0; p < 3; ++p) {
    const int y0 = kTop + p * (kPanelH + kGap);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const FlightFrame& f : flight_) {
      if (!f.visible) continue;
      lo = std::min(lo, panels[p].truth(f));
      hi = std::max(hi, panels[p].truth(f));
    }
    for (const Answer& a : answers_) {
      if (!a.valid) continue;
      lo = std::min(lo, panels[p].est(a));
      hi = std::max(hi, panels[p].est(a));
    }
    if (!std::isfinite(lo)) lo = 0, hi = 1;
    const double pad = std::max(0.08 * (hi - lo), 0.5);
    lo -= pad;
    hi += pad;
    auto y_of = [&](double v) { return y0 + static_cast<int>(kPanelH * (hi - v) / (hi - lo)); };
    cv::rectangle(canvas, {kLeft, y0}, {kW - kRight, y0 + kPanelH}, {150, 150, 150}, 1);
    for (int k = 0; k <= 4; ++k) {
      const double v = lo + (hi - lo) * k / 4.0;
      const int y = y_of(v);
      cv::line(canvas, {kLeft, y}, {kW - kRight, y}, {230, 230, 230}, 1);
      cv::putText(canvas, absl::StrFormat("%.1f", v), {8, y + 4}, font, 0.4, {80, 80, 80}, 1,
                  cv::LINE_AA);
    }
    cv::putText(canvas, panels[p].label, {kLeft + 6, y0 + 16}, font, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    // Out-of-sight stretches shaded.
    for (size_t i = 0; i < flight_.size(); ++i) {
      if (flight_[i].visible) continue;
      const int xa = x_of(flight_[i].timestamp_s);
      const int xb = i + 1 < flight_.size() ? x_of(flight_[i + 1].timestamp_s) : kW - kRight;
      cv::rectangle(canvas, {xa, y0 + 1}, {std::max(xa, xb), y0 + kPanelH - 1}, {235, 235, 235},
                    cv::FILLED);
    }
    for (size_t i = 1; i < flight_.size(); ++i) {
      const FlightFrame &a = flight_[i - 1], &b = flight_[i];
      cv::line(canvas, {x_of(a.timestamp_s), y_of(panels[p].truth(a))},
               {x_of(b.timestamp_s), y_of(panels[p].truth(b))},
               a.visible && b.visible ? cv::Scalar(0, 0, 0) : cv::Scalar(170, 170, 170), 2,
               cv::LINE_AA);
    }
    for (const Answer& a : answers_) {
      if (!a.valid) continue;
      cv::circle(canvas, {x_of(flight_[a.frame].timestamp_s), y_of(panels[p].est(a))}, 2,
                 StatusColor(a.status), cv::FILLED, cv::LINE_AA);
    }
  }
  // Strips: the leader's visibility and the tracker's status per frame.
  const int ys = kTop + 3 * (kPanelH + kGap) - kGap + 10;
  cv::putText(canvas, "visible", {8, ys + 11}, font, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(canvas, "status", {8, ys + kStripH + 15}, font, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  for (size_t i = 0; i < flight_.size(); ++i) {
    const int xa = x_of(flight_[i].timestamp_s);
    const int xb = std::max(xa + 1, i + 1 < flight_.size() ? x_of(flight_[i + 1].timestamp_s)
                                                            : kW - kRight);
    cv::rectangle(canvas, {xa, ys}, {xb, ys + kStripH},
                  flight_[i].visible ? cv::Scalar(90, 90, 90) : cv::Scalar(225, 225, 225), cv::FILLED);
    const cv::Scalar status = by_frame[i] ? StatusColor(by_frame[i]->status) : cv::Scalar(255, 255, 255);
    cv::rectangle(canvas, {xa, ys + kStripH + 4}, {xb, ys + 2 * kStripH + 4}, status, cv::FILLED);
  }
  const int yt = ys + 2 * kStripH + 22;
  for (int s = 0; s <= static_cast<int>(t_end); ++s) {
    const int x = x_of(s);
    cv::line(canvas, {x, ys - 4}, {x, ys}, {0, 0, 0}, 1);
    if (t_end < 30 || s % 5 == 0) {
      cv::putText(canvas, absl::StrCat(s), {x - 4, yt}, font, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
    }
  }
  cv::putText(canvas, "time s  (status: green tracking, orange uncertain, blue re-detecting, red lost/absent)",
              {kLeft, yt + 18}, font, 0.42, {0, 0, 0}, 1, cv::LINE_AA);
  try {
    if (!cv::imwrite(path, canvas)) {
      return absl::InvalidArgumentError(absl::StrCat("cannot write plot '", path, "'"));
    }
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("cannot write plot '", path, "': ", e.what()));
  }
  return absl::OkStatus();
}

}  // namespace wingman::planner
