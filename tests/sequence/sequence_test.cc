// Tests of the OTB/UAV123 sequence layout: ground-truth parsing and formatting, frame files,
// DiskSequence::Open and WriteSequence.
#include "service/sequence/sequence.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace wingman::sequence {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// A fresh, empty directory under the test temp dir, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& name) {
    static int counter = 0;
    path_ = fs::path(::testing::TempDir()) /
            ("wingman_" + name + "_" + std::to_string(getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// An in-memory source of `frames` with the given ground truth.
class FakeSource : public SequenceSource {
 public:
  FakeSource(std::vector<cv::Mat> frames, std::vector<GroundTruthBox> gt)
      : frames_(std::move(frames)), gt_(std::move(gt)) {}
  const std::string& name() const override { return name_; }
  int size() const override { return static_cast<int>(frames_.size()); }
  absl::StatusOr<cv::Mat> Frame(int index) const override { return frames_.at(index); }
  GroundTruthBox GroundTruth(int index) const override { return gt_.at(index); }

 private:
  std::string name_ = "fake";
  std::vector<cv::Mat> frames_;
  std::vector<GroundTruthBox> gt_;
};

// Frames with distinct random content; 16-bit frames use values far above 255.
std::vector<cv::Mat> RandomFrames(int n, int type) {
  cv::RNG rng(17);
  std::vector<cv::Mat> frames;
  for (int i = 0; i < n; ++i) {
    cv::Mat m(24, 32, type);
    rng.fill(m, cv::RNG::UNIFORM, type == CV_16UC1 ? 1000 : 0, type == CV_16UC1 ? 60000 : 256);
    frames.push_back(m);
  }
  return frames;
}

void ExpectSameImage(const cv::Mat& a, const cv::Mat& b) {
  ASSERT_EQ(a.type(), b.type());
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
}

void ExpectSameBox(const GroundTruthBox& a, const GroundTruthBox& b) {
  ASSERT_EQ(a.has_value(), b.has_value());
  if (!a) return;
  EXPECT_NEAR(a->x, b->x, 1e-4);
  EXPECT_NEAR(a->y, b->y, 1e-4);
  EXPECT_NEAR(a->width, b->width, 1e-4);
  EXPECT_NEAR(a->height, b->height, 1e-4);
}

TEST(ParseGroundTruthTest, ConvertsOneBasedTopLeftToZeroBased) {
  auto boxes = ParseGroundTruth("11,21,30,40\n1.5,1,2.25,3\n", "gt.txt");
  ASSERT_TRUE(boxes.ok()) << boxes.status();
  ASSERT_EQ(boxes->size(), 2u);
  ExpectSameBox((*boxes)[0], cv::Rect2f(10, 20, 30, 40));
  ExpectSameBox((*boxes)[1], cv::Rect2f(0.5f, 0, 2.25f, 3));
}

TEST(ParseGroundTruthTest, AcceptsCommaTabAndSpaceRuns) {
  auto boxes = ParseGroundTruth("1\t2 3,4\n 5,, 6\t\t7  8 \n+9,10,11,12", "gt.txt");
  ASSERT_TRUE(boxes.ok()) << boxes.status();
  ASSERT_EQ(boxes->size(), 3u);
  ExpectSameBox((*boxes)[0], cv::Rect2f(0, 1, 3, 4));
  ExpectSameBox((*boxes)[1], cv::Rect2f(4, 5, 7, 8));
  ExpectSameBox((*boxes)[2], cv::Rect2f(8, 9, 11, 12));
}

TEST(ParseGroundTruthTest, NanAndEmptyBoxesAreAbsent) {
  auto boxes =
      ParseGroundTruth("NaN,NaN,NaN,NaN\nnan,NAN,nan,Nan\n0,0,0,0\n5,5,-1,4\n1,1,2,2\n", "gt.txt");
  ASSERT_TRUE(boxes.ok()) << boxes.status();
  ASSERT_EQ(boxes->size(), 5u);
  EXPECT_FALSE((*boxes)[0].has_value());
  EXPECT_FALSE((*boxes)[1].has_value());
  EXPECT_FALSE((*boxes)[2].has_value());
  EXPECT_FALSE((*boxes)[3].has_value());
  ExpectSameBox((*boxes)[4], cv::Rect2f(0, 0, 2, 2));
}

TEST(ParseGroundTruthTest, AcceptsWindowsLineEndsMissingNewlineAndTrailingBlankLines) {
  auto crlf = ParseGroundTruth("1,2,3,4\r\nNaN,NaN,NaN,NaN\r\n5,6,7,8\r\n\r\n\n", "gt.txt");
  ASSERT_TRUE(crlf.ok()) << crlf.status();
  ASSERT_EQ(crlf->size(), 3u);
  ExpectSameBox((*crlf)[0], cv::Rect2f(0, 1, 3, 4));
  EXPECT_FALSE((*crlf)[1].has_value());
  ExpectSameBox((*crlf)[2], cv::Rect2f(4, 5, 7, 8));

  auto no_newline = ParseGroundTruth("1,2,3,4\n5,6,7,8", "gt.txt");
  ASSERT_TRUE(no_newline.ok()) << no_newline.status();
  EXPECT_EQ(no_newline->size(), 2u);
}

TEST(ParseGroundTruthTest, BadLinesNameTheFileAndLine) {
  struct Case {
    std::string text;
    std::string where;
  };
  const std::vector<Case> cases = {
      {"1,2,3\n", "gt.txt:1:"},                        // too few fields
      {"1,2,3,4\n1,2,3,4,5\n", "gt.txt:2:"},           // too many fields
      {"1,2,3,4\n1,2,x,4\n", "gt.txt:2:"},             // not a number
      {"1,2,3,4\n1,2,3,4\n1,inf,3,4\n", "gt.txt:3:"},  // infinity
      {"NaN,2,3,4\n", "gt.txt:1:"},                    // partly NaN
      {"1,2,3,4\n\n1,2,3,4\n", "gt.txt:2:"},           // empty line before the end
      {"1,2,3,4\r\n1;2;3;4\r\n", "gt.txt:2:"},         // wrong separator
  };
  for (const Case& c : cases) {
    auto boxes = ParseGroundTruth(c.text, "gt.txt");
    ASSERT_FALSE(boxes.ok()) << c.text;
    EXPECT_EQ(boxes.status().code(), absl::StatusCode::kInvalidArgument) << c.text;
    EXPECT_THAT(std::string(boxes.status().message()), HasSubstr(c.where)) << c.text;
  }
}

TEST(ParseGroundTruthTest, EmptyTextHasNoFrames) {
  auto boxes = ParseGroundTruth("", "gt.txt");
  ASSERT_TRUE(boxes.ok()) << boxes.status();
  EXPECT_TRUE(boxes->empty());
}

TEST(FormatGroundTruthLineTest, WritesOneBasedAndNan) {
  EXPECT_EQ(FormatGroundTruthLine(cv::Rect2f(10, 20, 30, 40)), "11,21,30,40");
  EXPECT_EQ(FormatGroundTruthLine(cv::Rect2f(0.5f, -1, 2.25f, 3.125f)), "1.5,0,2.25,3.125");
  EXPECT_EQ(FormatGroundTruthLine(std::nullopt), "NaN,NaN,NaN,NaN");
}

TEST(GroundTruthFileTest, WriteThenReadRoundTrips) {
  TempDir dir("gt");
  const std::vector<GroundTruthBox> boxes = {cv::Rect2f(0, 0, 5, 6), std::nullopt,
                                             cv::Rect2f(100.25f, 7.5f, 12, 13)};
  const std::string path = (dir.path() / "groundtruth.txt").string();
  ASSERT_TRUE(WriteGroundTruthFile(path, boxes).ok());
  auto read = ReadGroundTruthFile(path);
  ASSERT_TRUE(read.ok()) << read.status();
  ASSERT_EQ(read->size(), boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) ExpectSameBox((*read)[i], boxes[i]);
}

TEST(GroundTruthFileTest, MissingFileIsNotFoundAndBadLineNamesThePath) {
  TempDir dir("gt_missing");
  EXPECT_EQ(ReadGroundTruthFile((dir.path() / "nope.txt").string()).status().code(),
            absl::StatusCode::kNotFound);
  const fs::path bad = dir.path() / "bad.txt";
  WriteText(bad, "1,2,3,4\n1,2,3\n");
  auto read = ReadGroundTruthFile(bad.string());
  ASSERT_EQ(read.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(read.status().message()), HasSubstr(bad.string() + ":2:"));
}

TEST(FrameFilesTest, ListsImagesSortedByNameAndSkipsOtherFiles) {
  TempDir dir("frames");
  const cv::Mat pixel(2, 2, CV_8UC3, cv::Scalar(1, 2, 3));
  for (const char* name : {"b.png", "a.jpg", "c.JPEG", "d.PNG"}) {
    ASSERT_TRUE(cv::imwrite((dir.path() / name).string(), pixel));
  }
  WriteText(dir.path() / "notes.txt", "x");
  fs::create_directory(dir.path() / "sub.png");  // a directory, not a frame
  auto files = ListFrameFiles(dir.path().string());
  ASSERT_TRUE(files.ok()) << files.status();
  std::vector<std::string> names;
  for (const std::string& f : *files) names.push_back(fs::path(f).filename().string());
  EXPECT_THAT(names, ElementsAre("a.jpg", "b.png", "c.JPEG", "d.PNG"));
}

TEST(FrameFilesTest, MissingOrEmptyDirectoryIsNotFound) {
  TempDir dir("frames_empty");
  EXPECT_EQ(ListFrameFiles((dir.path() / "none").string()).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(ListFrameFiles(dir.path().string()).status().code(), absl::StatusCode::kNotFound);
}

TEST(ReadFrameFileTest, NormalizesTypesAndReportsErrors) {
  TempDir dir("read_frame");
  const fs::path bgra = dir.path() / "bgra.png";
  ASSERT_TRUE(cv::imwrite(bgra.string(), cv::Mat(3, 4, CV_8UC4, cv::Scalar(10, 20, 30, 40))));
  auto color = ReadFrameFile(bgra.string());
  ASSERT_TRUE(color.ok()) << color.status();
  EXPECT_EQ(color->type(), CV_8UC3);
  EXPECT_EQ(color->at<cv::Vec3b>(1, 1), cv::Vec3b(10, 20, 30));

  const fs::path gray16 = dir.path() / "gray16.png";
  ASSERT_TRUE(cv::imwrite(gray16.string(), cv::Mat(3, 4, CV_16UC1, cv::Scalar(40000))));
  auto thermal = ReadFrameFile(gray16.string());
  ASSERT_TRUE(thermal.ok()) << thermal.status();
  EXPECT_EQ(thermal->type(), CV_16UC1);
  EXPECT_EQ(thermal->at<ushort>(2, 3), 40000);

  EXPECT_EQ(ReadFrameFile((dir.path() / "missing.png").string()).status().code(),
            absl::StatusCode::kNotFound);
  const fs::path garbage = dir.path() / "garbage.png";
  WriteText(garbage, "this is not a png");
  EXPECT_EQ(ReadFrameFile(garbage.string()).status().code(), absl::StatusCode::kDataLoss);
}

// Writes `source` with WriteSequence, opens it again and checks frames and boxes are unchanged.
void ExpectRoundTrip(const FakeSource& source, const fs::path& dir) {
  ASSERT_TRUE(WriteSequence(source, dir.string()).ok());
  EXPECT_TRUE(fs::is_regular_file(dir / "img" / "000001.png"));
  auto opened = DiskSequence::Open(dir.string());
  ASSERT_TRUE(opened.ok()) << opened.status();
  const DiskSequence& seq = **opened;
  EXPECT_EQ(seq.name(), dir.filename().string());
  ASSERT_EQ(seq.size(), source.size());
  for (int i = 0; i < seq.size(); ++i) {
    auto frame = seq.Frame(i);
    ASSERT_TRUE(frame.ok()) << frame.status();
    ExpectSameImage(*frame, *source.Frame(i));
    ExpectSameBox(seq.GroundTruth(i), source.GroundTruth(i));
  }
}

TEST(WriteSequenceTest, RoundTripsColorFramesAndBoxes) {
  TempDir root("roundtrip8");
  const std::vector<GroundTruthBox> gt = {cv::Rect2f(0, 0, 4, 5), std::nullopt,
                                          cv::Rect2f(3.25f, 2.5f, 10, 7.75f)};
  ExpectRoundTrip(FakeSource(RandomFrames(3, CV_8UC3), gt), root.path() / "seq_color");
}

TEST(WriteSequenceTest, RoundTripsSixteenBitFrames) {
  TempDir root("roundtrip16");
  const std::vector<GroundTruthBox> gt = {cv::Rect2f(1, 2, 3, 4), cv::Rect2f(5, 6, 7, 8)};
  ExpectRoundTrip(FakeSource(RandomFrames(2, CV_16UC1), gt), root.path() / "seq_thermal");
}

TEST(WriteSequenceTest, RefusesAnImgDirectoryThatHoldsFrames) {
  TempDir root("refuse");
  FakeSource source(RandomFrames(1, CV_8UC3), {cv::Rect2f(0, 0, 2, 2)});
  ASSERT_TRUE(WriteSequence(source, root.path().string()).ok());
  EXPECT_EQ(WriteSequence(source, root.path().string()).code(), absl::StatusCode::kInvalidArgument);
}

TEST(DiskSequenceTest, OpenErrors) {
  TempDir root("open_errors");
  const fs::path dir = root.path() / "seq";
  EXPECT_EQ(DiskSequence::Open(dir.string()).status().code(), absl::StatusCode::kNotFound);

  fs::create_directories(dir / "img");
  EXPECT_EQ(DiskSequence::Open(dir.string()).status().code(), absl::StatusCode::kNotFound)
      << "no groundtruth.txt";

  WriteText(dir / "groundtruth.txt", "1,1,2,2\n1,1,2,2\n");
  EXPECT_EQ(DiskSequence::Open(dir.string()).status().code(), absl::StatusCode::kNotFound)
      << "img/ has no frames";

  const cv::Mat pixel(4, 4, CV_8UC3, cv::Scalar::all(9));
  ASSERT_TRUE(cv::imwrite((dir / "img" / "0001.png").string(), pixel));
  auto mismatch = DiskSequence::Open(dir.string());
  ASSERT_EQ(mismatch.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(mismatch.status().message()), HasSubstr("1 frames"));
  EXPECT_THAT(std::string(mismatch.status().message()), HasSubstr("2 lines"));

  ASSERT_TRUE(cv::imwrite((dir / "img" / "0002.png").string(), pixel));
  WriteText(dir / "groundtruth.txt", "1,1,2,2\n1,1,two,2\n");
  auto bad_line = DiskSequence::Open(dir.string());
  ASSERT_EQ(bad_line.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad_line.status().message()), HasSubstr("groundtruth.txt:2:"));

  WriteText(dir / "groundtruth.txt", "1,1,2,2\nNaN,NaN,NaN,NaN\n");
  auto ok = DiskSequence::Open(dir.string());
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_EQ((*ok)->size(), 2);
  EXPECT_FALSE((*ok)->GroundTruth(1).has_value());
  EXPECT_EQ((*ok)->Frame(2).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ((*ok)->Frame(-1).status().code(), absl::StatusCode::kOutOfRange);
}

TEST(DiskSequenceTest, NameIsTheLastPathComponentEvenWithATrailingSlash) {
  TempDir root("name");
  const fs::path dir = root.path() / "otb_couple";
  ASSERT_TRUE(
      WriteSequence(FakeSource(RandomFrames(1, CV_8UC3), {std::nullopt}), dir.string()).ok());
  auto seq = DiskSequence::Open(dir.string() + "/");
  ASSERT_TRUE(seq.ok()) << seq.status();
  EXPECT_EQ((*seq)->name(), "otb_couple");
}

// A folder of images with a separate box file (a detector's training set): the boxes go with
// the files in name order; the folder's name is the source's name.
TEST(DiskSequenceTest, OpenImagesPairsFilesWithBoxLines) {
  TempDir root("open_images");
  const fs::path images = root.path() / "leader_shots";
  fs::create_directories(images);
  const std::vector<cv::Mat> frames = RandomFrames(3, CV_8UC3);
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(cv::imwrite((images / ("shot_" + std::to_string(i) + ".png")).string(), frames[i]));
  }
  const fs::path boxes = root.path() / "boxes.txt";
  WriteText(boxes, "1,1,4,4\nNaN,NaN,NaN,NaN\n3,2,5,6\n");
  auto seq = DiskSequence::OpenImages(images.string(), boxes.string());
  ASSERT_TRUE(seq.ok()) << seq.status();
  EXPECT_EQ((*seq)->name(), "leader_shots");
  EXPECT_EQ((*seq)->size(), 3);
  ExpectSameImage(*(*seq)->Frame(2), frames[2]);
  ExpectSameBox((*seq)->GroundTruth(2), cv::Rect2f(2, 1, 5, 6));
  EXPECT_FALSE((*seq)->GroundTruth(1).has_value());

  EXPECT_EQ(
      DiskSequence::OpenImages((root.path() / "none").string(), boxes.string()).status().code(),
      absl::StatusCode::kNotFound);
  EXPECT_EQ(DiskSequence::OpenImages(images.string(), (root.path() / "none.txt").string())
                .status()
                .code(),
            absl::StatusCode::kNotFound);
  WriteText(boxes, "1,1,4,4\n");
  auto mismatch = DiskSequence::OpenImages(images.string(), boxes.string());
  ASSERT_EQ(mismatch.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(mismatch.status().message()), HasSubstr("boxes.txt"));
}

TEST(ListSequencesTest, ListsOnlyDirectoriesWithImgAndGroundTruth) {
  TempDir root("list");
  FakeSource source(RandomFrames(1, CV_8UC3), {cv::Rect2f(0, 0, 2, 2)});
  ASSERT_TRUE(WriteSequence(source, (root.path() / "zeta").string()).ok());
  ASSERT_TRUE(WriteSequence(source, (root.path() / "alpha").string()).ok());
  fs::create_directories(root.path() / "no_gt" / "img");
  fs::create_directories(root.path() / "no_img");
  WriteText(root.path() / "no_img" / "groundtruth.txt", "1,1,2,2\n");
  WriteText(root.path() / "file.txt", "x");
  auto names = ListSequences(root.path().string());
  ASSERT_TRUE(names.ok()) << names.status();
  EXPECT_THAT(*names, ElementsAre("alpha", "zeta"));
}

TEST(ListSequencesTest, MissingDirectoryIsNotFoundAndEmptyDirectoryIsEmpty) {
  TempDir root("list_empty");
  EXPECT_EQ(ListSequences((root.path() / "none").string()).status().code(),
            absl::StatusCode::kNotFound);
  auto names = ListSequences(root.path().string());
  ASSERT_TRUE(names.ok()) << names.status();
  EXPECT_TRUE(names->empty());
}

}  // namespace
}  // namespace wingman::sequence
