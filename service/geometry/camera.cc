// Camera model, transforms and calibration files (camera.h).
#include "service/geometry/camera.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>

#include "absl/strings/str_cat.h"

namespace wingman::geometry {
namespace {

bool Finite(double v) { return std::isfinite(v); }

bool AllZero(const std::vector<double>& v) {
  for (double x : v) {
    if (x != 0.0) return false;
  }
  return true;
}

// Reads a matrix node: an OpenCV matrix (!!opencv-matrix) or a ROS-style map with a `data`
// sequence (and rows/cols), or a plain sequence. Returns the values row-major.
absl::StatusOr<std::vector<double>> ReadMatrixValues(const cv::FileNode& node,
                                                     const std::string& what) {
  std::vector<double> values;
  if (node.empty() || node.isNone()) {
    return absl::InvalidArgumentError(absl::StrCat("missing entry '", what, "'"));
  }
  try {
    if (node.isMap() && !node["data"].empty() && node["dt"].empty()) {
      cv::FileNode data = node["data"];
      if (!data.isSeq()) {
        return absl::InvalidArgumentError(absl::StrCat("'", what, ".data' is not a sequence"));
      }
      for (const auto& v : data) values.push_back(static_cast<double>(v));
    } else if (node.isSeq()) {
      for (const auto& v : node) values.push_back(static_cast<double>(v));
    } else {
      cv::Mat m;
      node >> m;
      if (m.empty()) {
        return absl::InvalidArgumentError(absl::StrCat("'", what, "' is not a matrix"));
      }
      m.convertTo(m, CV_64F);
      m = m.reshape(1, 1);
      values.assign(m.begin<double>(), m.end<double>());
    }
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("'", what, "' unreadable: ", e.what()));
  }
  return values;
}

}  // namespace

absl::Status CameraModel::Validate() const {
  if (!Finite(fx) || fx <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("intrinsics: fx = ", fx, " must be finite and > 0"));
  }
  if (!Finite(fy) || fy <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("intrinsics: fy = ", fy, " must be finite and > 0"));
  }
  if (!Finite(cx) || !Finite(cy)) {
    return absl::InvalidArgumentError(
        absl::StrCat("intrinsics: principal point (", cx, ", ", cy, ") must be finite"));
  }
  const size_t n = distortion.size();
  if (n != 0 && n != 4 && n != 5 && n != 8) {
    return absl::InvalidArgumentError(absl::StrCat(
        "intrinsics: ", n, " distortion coefficients; expected 0, 4, 5 or 8"));
  }
  for (size_t i = 0; i < n; ++i) {
    if (!Finite(distortion[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat("intrinsics: distortion coefficient ", i, " is not finite"));
    }
  }
  if (image_size.width < 0 || image_size.height < 0) {
    return absl::InvalidArgumentError("image size must not be negative");
  }
  return absl::OkStatus();
}

cv::Matx33d CameraModel::CameraMatrix() const {
  return cv::Matx33d(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0);
}

cv::Point2d CameraModel::Project(const Eigen::Vector3d& point_camera) const {
  if (distortion.empty() || AllZero(distortion)) {
    return {fx * point_camera.x() / point_camera.z() + cx, fy * point_camera.y() / point_camera.z() + cy};
  }
  const std::vector<cv::Point3d> in{{point_camera.x(), point_camera.y(), point_camera.z()}};
  std::vector<cv::Point2d> out;
  cv::projectPoints(in, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(CameraMatrix()),
                    cv::Mat(distortion), out);
  return out[0];
}

cv::Point2d CameraModel::Normalize(const cv::Point2d& pixel) const {
  if (distortion.empty() || AllZero(distortion)) {
    return {(pixel.x - cx) / fx, (pixel.y - cy) / fy};
  }
  std::vector<cv::Point2d> in{pixel}, out;
  cv::undistortPoints(in, out, cv::Mat(CameraMatrix()), cv::Mat(distortion));
  return out[0];
}

Eigen::Matrix3d RigidTransform::ApplyToCovariance(const Eigen::Matrix3d& c) const {
  const Eigen::Matrix3d r = rotation.toRotationMatrix();
  return r * c * r.transpose();
}

absl::StatusOr<RigidTransform> MakeTransform(double qw, double qx, double qy, double qz,
                                             double tx, double ty, double tz) {
  for (double v : {qw, qx, qy, qz, tx, ty, tz}) {
    if (!Finite(v)) return absl::InvalidArgumentError("transform: a value is not finite");
  }
  RigidTransform t;
  const double norm = std::sqrt(qw * qw + qx * qx + qy * qy + qz * qz);
  if (norm > 0.0) t.rotation = Eigen::Quaterniond(qw / norm, qx / norm, qy / norm, qz / norm);
  t.translation = Eigen::Vector3d(tx, ty, tz);
  return t;
}

absl::StatusOr<Calibration> LoadCalibration(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat("calibration file '", path, "' not found"));
  }
  auto bad = [&](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("calibration file '", path, "': ", what));
  };
  cv::FileStorage fs;
  std::string first_error;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    first_error = e.what();
  }
  if (!fs.isOpened()) {
    // ROS camera_info files are YAML without OpenCV's "%YAML:1.0" directive: add it.
    std::ifstream in(path, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    if (text.str().rfind("%YAML", 0) != 0) {
      try {
        fs.open("%YAML:1.0\n" + text.str(),
                cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
      } catch (const cv::Exception& e) {
        first_error = e.what();
      }
    }
  }
  if (!fs.isOpened()) {
    return bad(absl::StrCat("not a YAML/XML file OpenCV can read", first_error.empty() ? "" : " (",
                            first_error, first_error.empty() ? "" : ")"));
  }
  Calibration out;
  auto k = ReadMatrixValues(fs["camera_matrix"], "camera_matrix");
  if (!k.ok()) return bad(std::string(k.status().message()));
  if (k->size() != 9) return bad(absl::StrCat("camera_matrix has ", k->size(), " values, expected 9"));
  out.camera.fx = (*k)[0];
  out.camera.cx = (*k)[2];
  out.camera.fy = (*k)[4];
  out.camera.cy = (*k)[5];
  cv::FileNode dnode = fs["distortion_coefficients"];
  if (!dnode.empty() && !dnode.isNone()) {
    auto d = ReadMatrixValues(dnode, "distortion_coefficients");
    if (!d.ok()) return bad(std::string(d.status().message()));
    out.camera.distortion = *d;
  }
  try {
    if (!fs["image_width"].empty()) out.camera.image_size.width = static_cast<int>(fs["image_width"]);
    if (!fs["image_height"].empty()) {
      out.camera.image_size.height = static_cast<int>(fs["image_height"]);
    }
    const cv::FileNode size = fs["target_size_m"];
    if (size.isSeq()) {
      if (size.size() != 2) {
        return bad(absl::StrCat("target_size_m has ", size.size(),
                                " values; expected one size or [width, height]"));
      }
      out.target_width_m = static_cast<double>(size[0]);
      out.target_height_m = static_cast<double>(size[1]);
    } else if (!size.empty() && !size.isNone()) {
      out.target_size_m = static_cast<double>(size);
    }
    if (!fs["target_width_m"].empty()) out.target_width_m = static_cast<double>(fs["target_width_m"]);
    if (!fs["target_height_m"].empty()) {
      out.target_height_m = static_cast<double>(fs["target_height_m"]);
    }
    if (!fs["fps"].empty()) out.fps = static_cast<double>(fs["fps"]);
  } catch (const cv::Exception& e) {
    return bad(absl::StrCat("bad scalar entry (", e.what(), ")"));
  }
  if (absl::Status s = out.camera.Validate(); !s.ok()) return bad(std::string(s.message()));
  for (const auto& [name, value] : {std::pair<const char*, double>{"target_size_m", out.target_size_m},
                                    {"target_width_m", out.target_width_m},
                                    {"target_height_m", out.target_height_m},
                                    {"fps", out.fps}}) {
    if (!Finite(value) || value < 0.0) return bad(absl::StrCat(name, " = ", value, " must be > 0"));
  }
  if (out.target_size_m == 0.0) out.target_size_m = std::max(out.target_width_m, out.target_height_m);
  const cv::FileNode pose = fs["camera_to_body"];
  if (!pose.empty() && !pose.isNone()) {
    auto m = ReadMatrixValues(pose, "camera_to_body");
    if (!m.ok()) return bad(std::string(m.status().message()));
    if (m->size() != 16) {
      return bad(absl::StrCat("camera_to_body has ", m->size(), " values, expected 16 (4x4)"));
    }
    Eigen::Matrix3d r;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r(i, j) = (*m)[4 * i + j];
    }
    const bool finite = std::all_of(m->begin(), m->end(), [](double v) { return Finite(v); });
    if (!finite || !r.isUnitary(1e-6) || r.determinant() < 0.0 || (*m)[12] != 0.0 ||
        (*m)[13] != 0.0 || (*m)[14] != 0.0 || (*m)[15] != 1.0) {
      return bad("camera_to_body is not a rigid transform [R t; 0 0 0 1] with R a rotation");
    }
    out.has_camera_to_body = true;
    out.camera_to_body.rotation = Eigen::Quaterniond(r).normalized();
    out.camera_to_body.translation = Eigen::Vector3d((*m)[3], (*m)[7], (*m)[11]);
  }
  return out;
}

}  // namespace wingman::geometry
