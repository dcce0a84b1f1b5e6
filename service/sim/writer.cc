#include "service/sim/writer.h"

#include <filesystem>
#include <fstream>
#include <vector>

#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace wingman::sim {
namespace {

namespace fs = std::filesystem;

constexpr int kJpegQuality = 95;

std::string PoseFields(const Pose& pose) {
  const cv::Vec4d q = QuaternionOf(pose.rotation);
  const cv::Vec3d ypr = YawPitchRollOf(pose.rotation);
  return absl::StrFormat("%.6f,%.6f,%.6f,%.8f,%.8f,%.8f,%.8f,%.8f,%.8f,%.8f", pose.position[0],
                         pose.position[1], pose.position[2], q[0], q[1], q[2], q[3], ypr[0], ypr[1],
                         ypr[2]);
}

bool IsFrameFile(const fs::path& path) {
  const std::string ext = absl::AsciiStrToLower(path.extension().string());
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png";
}

}  // namespace

const char kPosesCsvHeader[] =
    "frame,timestamp,"
    "follower_x,follower_y,follower_z,follower_qw,follower_qx,follower_qy,follower_qz,"
    "follower_yaw,follower_pitch,follower_roll,"
    "leader_x,leader_y,leader_z,leader_qw,leader_qx,leader_qy,leader_qz,"
    "leader_yaw,leader_pitch,leader_roll";

std::string FrameFileName(int index, Look look) {
  return absl::StrFormat("%06d.%s", index, look == Look::kThermal ? "png" : "jpg");
}

absl::Status WriteCalibration(const SimOptions& options, const std::string& path) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) return absl::InternalError(absl::StrCat("cannot write ", path));
    fs.writeComment("wingman-sim camera calibration (OpenCV pinhole model, pixels)");
    fs << "camera_matrix" << options.camera.CameraMatrix();
    fs << "distortion_coefficients" << options.camera.DistortionCoefficients();
    fs << "image_width" << options.camera.image_size.width;
    fs << "image_height" << options.camera.image_size.height;
    fs << "target_size_m"
       << std::vector<double>{options.target_size_m.width, options.target_size_m.height};
    fs << "target_width_m" << options.target_size_m.width;
    fs << "target_height_m" << options.target_size_m.height;
    fs << "camera_type" << sequence::SyntheticLookName(options.look);
    fs << "fps" << options.fps;
    const Pose& t = options.camera_to_body;
    cv::Mat m = cv::Mat::eye(4, 4, CV_64F);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m.at<double>(r, c) = t.rotation(r, c);
      m.at<double>(r, 3) = t.position[r];
    }
    fs << "camera_to_body" << m;
    fs.release();
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("cannot write ", path, ": ", e.what()));
  }
  return absl::OkStatus();
}

absl::Status WriteFlight(const FlightSimulator& sim, const std::string& dir) {
  const fs::path root(dir);
  const fs::path img_dir = root / "img";
  std::error_code ec;
  fs::create_directories(img_dir, ec);
  if (ec) {
    return absl::InternalError(
        absl::StrCat("cannot create ", img_dir.string(), ": ", ec.message()));
  }
  for (const fs::directory_entry& entry : fs::directory_iterator(img_dir, ec)) {
    if (entry.is_regular_file(ec) && IsFrameFile(entry.path())) {
      return absl::InvalidArgumentError(absl::StrCat(
          img_dir.string(), " already holds frames; write into an empty or new directory"));
    }
  }
  const SimOptions& options = sim.options();
  const std::vector<int> jpeg = {cv::IMWRITE_JPEG_QUALITY, kJpegQuality};
  for (int i = 0; i < sim.size(); ++i) {
    absl::StatusOr<cv::Mat> frame = sim.Frame(i);
    if (!frame.ok()) return frame.status();
    const fs::path path = img_dir / FrameFileName(i, options.look);
    bool written = false;
    try {
      written = cv::imwrite(path.string(), *frame,
                            options.look == Look::kDay ? jpeg : std::vector<int>{});
    } catch (const cv::Exception& e) {
      return absl::InternalError(absl::StrCat("cannot write ", path.string(), ": ", e.what()));
    }
    if (!written) return absl::InternalError(absl::StrCat("cannot write ", path.string()));
  }
  if (absl::Status s =
          sequence::WriteGroundTruthFile((root / "groundtruth.txt").string(), sim.AllGroundTruth());
      !s.ok()) {
    return s;
  }
  const fs::path truth_path = root / "truth.csv", poses_path = root / "poses.csv";
  std::ofstream truth(truth_path), poses(poses_path);
  truth << kTruthCsvHeader << "\n";
  poses << kPosesCsvHeader << "\n";
  for (int i = 0; i < sim.size(); ++i) {
    const FrameTruth& t = sim.truth(i);
    truth << absl::StrFormat("%d,%.6f,%.6f,%.8f,%.8f,%d\n", i, t.timestamp_s,
                             t.range_bearing.range_m, t.range_bearing.azimuth_rad,
                             t.range_bearing.elevation_rad, t.visible ? 1 : 0);
    poses << absl::StrCat(i, ",", absl::StrFormat("%.6f", t.timestamp_s), ",",
                          PoseFields(t.follower), ",", PoseFields(t.leader), "\n");
  }
  truth.close();
  poses.close();
  if (!truth) return absl::InternalError(absl::StrCat("cannot write ", truth_path.string()));
  if (!poses) return absl::InternalError(absl::StrCat("cannot write ", poses_path.string()));
  return WriteCalibration(options, (root / "calibration.yaml").string());
}

}  // namespace wingman::sim
