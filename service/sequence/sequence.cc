#include "service/sequence/sequence.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace wingman::sequence {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kImgDir = "img";
constexpr std::string_view kGroundTruthFile = "groundtruth.txt";

bool IsSeparator(char c) { return c == ',' || c == '\t' || c == ' '; }

// Splits a line into fields at runs of separators; leading and trailing separators are ignored.
std::vector<std::string_view> SplitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsSeparator(line[i])) ++i;
    if (i == line.size()) break;
    size_t j = i;
    while (j < line.size() && !IsSeparator(line[j])) ++j;
    fields.push_back(line.substr(i, j - i));
    i = j;
  }
  return fields;
}

// Parses one decimal number (std::from_chars, locale-independent; accepts a leading '+' and
// "nan"/"inf" in any case). False if the whole field is not a number.
bool ParseNumber(std::string_view field, double* value) {
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  if (field.empty()) return false;
  const char* end = field.data() + field.size();
  auto [ptr, ec] = std::from_chars(field.data(), end, *value);
  return ec == std::errc() && ptr == end;
}

bool IsFrameExtension(const fs::path& path) {
  const std::string ext = absl::AsciiStrToLower(path.extension().string());
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png";
}

}  // namespace

std::vector<GroundTruthBox> SequenceSource::AllGroundTruth() const {
  std::vector<GroundTruthBox> boxes;
  boxes.reserve(size());
  for (int i = 0; i < size(); ++i) boxes.push_back(GroundTruth(i));
  return boxes;
}

absl::StatusOr<std::vector<GroundTruthBox>> ParseGroundTruth(std::string_view text,
                                                             std::string_view file_name) {
  // Split into lines first so that trailing empty lines can be told from empty lines in between.
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    if (end == text.size()) break;
    start = end + 1;
  }
  auto is_blank = [](std::string_view line) {
    return std::all_of(line.begin(), line.end(),
                       [](char c) { return IsSeparator(c) || c == '\r'; });
  };
  while (!lines.empty() && is_blank(lines.back())) lines.pop_back();

  std::vector<GroundTruthBox> boxes;
  boxes.reserve(lines.size());
  for (size_t n = 0; n < lines.size(); ++n) {
    const std::string_view line = lines[n];
    auto error = [&](std::string_view what) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s:%d: %s in \"%s\" (expected x,y,w,h or NaN,NaN,NaN,NaN)", file_name,
                          n + 1, what, line));
    };
    const std::vector<std::string_view> fields = SplitFields(line);
    if (fields.empty()) return error("empty line");
    if (fields.size() != 4) {
      return error(absl::StrCat(fields.size(), " fields instead of 4"));
    }
    std::array<double, 4> v{};
    int nan_count = 0;
    for (int k = 0; k < 4; ++k) {
      if (!ParseNumber(fields[k], &v[k])) {
        return error(absl::StrCat("field ", k + 1, " \"", std::string(fields[k]), "\" is not a number"));
      }
      if (std::isnan(v[k])) {
        ++nan_count;
      } else if (!std::isfinite(v[k])) {
        return error(absl::StrCat("field ", k + 1, " is infinite"));
      }
    }
    if (nan_count == 4) {
      boxes.push_back(std::nullopt);
      continue;
    }
    if (nan_count > 0) return error("some but not all fields are NaN");
    if (v[2] <= 0 || v[3] <= 0) {
      boxes.push_back(std::nullopt);
      continue;
    }
    boxes.push_back(cv::Rect2f(static_cast<float>(v[0] - 1), static_cast<float>(v[1] - 1),
                               static_cast<float>(v[2]), static_cast<float>(v[3])));
  }
  return boxes;
}

absl::StatusOr<std::vector<GroundTruthBox>> ReadGroundTruthFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read ground truth file ", path));
  std::ostringstream text;
  text << in.rdbuf();
  return ParseGroundTruth(text.str(), path);
}

std::string FormatGroundTruthLine(const GroundTruthBox& box) {
  if (!box.has_value()) return "NaN,NaN,NaN,NaN";
  // %g-like output without trailing zeros: integers stay integers ("12"), fractions keep up to
  // four decimals ("12.25").
  auto num = [](double v) {
    std::string s = absl::StrFormat("%.4f", v);
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
    if (s == "-0") s = "0";
    return s;
  };
  return absl::StrCat(num(box->x + 1.0), ",", num(box->y + 1.0), ",", num(box->width), ",",
                      num(box->height));
}

absl::Status WriteGroundTruthFile(const std::string& path,
                                  absl::Span<const GroundTruthBox> boxes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::InternalError(absl::StrCat("cannot open ", path, " for writing"));
  for (const GroundTruthBox& box : boxes) out << FormatGroundTruthLine(box) << '\n';
  out.close();
  if (!out) return absl::InternalError(absl::StrCat("failed writing ", path));
  return absl::OkStatus();
}

absl::StatusOr<std::vector<std::string>> ListFrameFiles(const std::string& img_dir) {
  std::error_code ec;
  if (!fs::is_directory(img_dir, ec)) {
    return absl::NotFoundError(absl::StrCat("frame directory ", img_dir, " does not exist"));
  }
  std::vector<fs::path> paths;
  for (const fs::directory_entry& entry : fs::directory_iterator(img_dir, ec)) {
    if (entry.is_regular_file(ec) && IsFrameExtension(entry.path())) paths.push_back(entry.path());
  }
  if (ec) return absl::NotFoundError(absl::StrCat("cannot list ", img_dir, ": ", ec.message()));
  if (paths.empty()) {
    return absl::NotFoundError(absl::StrCat("no .jpg/.png frames in ", img_dir));
  }
  std::sort(paths.begin(), paths.end(), [](const fs::path& a, const fs::path& b) {
    return a.filename().string() < b.filename().string();
  });
  std::vector<std::string> files;
  files.reserve(paths.size());
  for (const fs::path& p : paths) files.push_back(p.string());
  return files;
}

absl::StatusOr<std::vector<std::string>> ListSequences(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return absl::NotFoundError(absl::StrCat("sequence directory ", dir, " does not exist"));
  }
  std::vector<std::string> names;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    std::error_code entry_ec;  // a missing img/ or groundtruth.txt is not a listing error
    if (!entry.is_directory(entry_ec)) continue;
    if (fs::is_directory(entry.path() / kImgDir, entry_ec) &&
        fs::is_regular_file(entry.path() / kGroundTruthFile, entry_ec)) {
      names.push_back(entry.path().filename().string());
    }
  }
  if (ec) return absl::NotFoundError(absl::StrCat("cannot list ", dir, ": ", ec.message()));
  std::sort(names.begin(), names.end());
  return names;
}

absl::StatusOr<cv::Mat> ReadFrameFile(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat("frame file ", path, " does not exist"));
  }
  cv::Mat image;
  try {
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return absl::DataLossError(absl::StrCat("cannot decode ", path, ": ", e.what()));
  }
  if (image.empty()) return absl::DataLossError(absl::StrCat("cannot decode ", path));
  const int depth = image.depth();
  const int channels = image.channels();
  if (depth != CV_8U && depth != CV_16U) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": unsupported pixel depth (only 8- and 16-bit frames)"));
  }
  cv::Mat out;
  switch (channels) {
    case 1:
      return image;
    case 2:  // gray + alpha
      cv::extractChannel(image, out, 0);
      return out;
    case 3:
      if (depth == CV_8U) return image;
      cv::cvtColor(image, out, cv::COLOR_BGR2GRAY);
      return out;
    case 4:
      cv::cvtColor(image, out, depth == CV_8U ? cv::COLOR_BGRA2BGR : cv::COLOR_BGRA2GRAY);
      return out;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": unsupported channel count ", channels));
  }
}

DiskSequence::DiskSequence(std::string dir, std::string name, std::vector<std::string> frame_files,
                           std::vector<GroundTruthBox> ground_truth)
    : dir_(std::move(dir)),
      name_(std::move(name)),
      frame_files_(std::move(frame_files)),
      ground_truth_(std::move(ground_truth)) {}

namespace {

// The last non-empty component of a path ("a/b/" -> "b").
std::string BaseName(const std::string& path) {
  const fs::path normalized = fs::path(path).lexically_normal();
  std::string name = normalized.filename().string();
  if (name.empty()) name = normalized.parent_path().filename().string();
  return name;
}

}  // namespace

absl::StatusOr<std::unique_ptr<DiskSequence>> DiskSequence::Open(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return absl::NotFoundError(absl::StrCat("sequence directory ", dir, " does not exist"));
  }
  const fs::path root(dir);
  const fs::path gt_path = root / kGroundTruthFile;
  if (!fs::is_regular_file(gt_path, ec)) {
    return absl::NotFoundError(absl::StrCat("sequence ", dir, " has no ", std::string(kGroundTruthFile)));
  }
  absl::StatusOr<std::vector<std::string>> frames = ListFrameFiles((root / kImgDir).string());
  if (!frames.ok()) return frames.status();
  absl::StatusOr<std::vector<GroundTruthBox>> gt = ReadGroundTruthFile(gt_path.string());
  if (!gt.ok()) return gt.status();
  if (gt->size() != frames->size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("sequence %s: %d frames in img/ but %d lines in %s", dir, frames->size(),
                        gt->size(), kGroundTruthFile));
  }
  return std::unique_ptr<DiskSequence>(
      new DiskSequence(dir, BaseName(dir), *std::move(frames), *std::move(gt)));
}

absl::StatusOr<std::unique_ptr<DiskSequence>> DiskSequence::OpenImages(
    const std::string& img_dir, const std::string& boxes_file) {
  std::error_code ec;
  if (!fs::is_directory(img_dir, ec)) {
    return absl::NotFoundError(absl::StrCat("image directory ", img_dir, " does not exist"));
  }
  if (!fs::is_regular_file(boxes_file, ec)) {
    return absl::NotFoundError(absl::StrCat("box file ", boxes_file, " does not exist"));
  }
  absl::StatusOr<std::vector<std::string>> frames = ListFrameFiles(img_dir);
  if (!frames.ok()) return frames.status();
  absl::StatusOr<std::vector<GroundTruthBox>> boxes = ReadGroundTruthFile(boxes_file);
  if (!boxes.ok()) return boxes.status();
  if (boxes->size() != frames->size()) {
    return absl::InvalidArgumentError(absl::StrFormat("%d image files in %s but %d lines in %s",
                                                      frames->size(), img_dir, boxes->size(),
                                                      boxes_file));
  }
  return std::unique_ptr<DiskSequence>(
      new DiskSequence(img_dir, BaseName(img_dir), *std::move(frames), *std::move(boxes)));
}

absl::StatusOr<cv::Mat> DiskSequence::Frame(int index) const {
  if (index < 0 || index >= size()) {
    return absl::OutOfRangeError(
        absl::StrFormat("%s: frame %d out of range [0, %d)", name_, index, size()));
  }
  return ReadFrameFile(frame_files_[index]);
}

GroundTruthBox DiskSequence::GroundTruth(int index) const { return ground_truth_.at(index); }

absl::Status WriteSequence(const SequenceSource& source, const std::string& dir) {
  const fs::path root(dir);
  const fs::path img_dir = root / kImgDir;
  std::error_code ec;
  fs::create_directories(img_dir, ec);
  if (ec) {
    return absl::InternalError(absl::StrCat("cannot create ", img_dir.string(), ": ", ec.message()));
  }
  for (const fs::directory_entry& entry : fs::directory_iterator(img_dir, ec)) {
    if (entry.is_regular_file(ec) && IsFrameExtension(entry.path())) {
      return absl::InvalidArgumentError(
          absl::StrCat(img_dir.string(), " already holds frames; write into an empty directory"));
    }
  }
  for (int i = 0; i < source.size(); ++i) {
    absl::StatusOr<cv::Mat> frame = source.Frame(i);
    if (!frame.ok()) return frame.status();
    const fs::path path = img_dir / absl::StrFormat("%06d.png", i + 1);
    bool written = false;
    try {
      written = cv::imwrite(path.string(), *frame);
    } catch (const cv::Exception& e) {
      return absl::InternalError(absl::StrCat("cannot write ", path.string(), ": ", e.what()));
    }
    if (!written) return absl::InternalError(absl::StrCat("cannot write ", path.string()));
  }
  return WriteGroundTruthFile((root / kGroundTruthFile).string(), source.AllGroundTruth());
}

}  // namespace wingman::sequence
