// Sessions that read their own frames (OpenSessionRequest.source) through the in-process daemon:
// a folder of images, an image pattern and a video file written here from the built-in synthetic
// sequence; the results reach a WatchRangeBearing subscriber, the watch ends with OK at the end
// of the file, queries still answer, Track is refused; and every bad source is answered with the
// right status and a message naming it.
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "absl/strings/str_format.h"
#include "client/client.h"
#include "tests/service/in_process_server.h"
#include "service/sequence/synthetic.h"

namespace wingman {
namespace {

namespace fs = std::filesystem;
namespace v1 = wingman::v1;

constexpr int kFrames = 40;

class SourceTest : public testing::InProcessServerTest {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("wingman_source_test_" + std::to_string(::getpid())));
    fs::create_directories(*dir_ / "img");
    auto seq = sequence::MakeBuiltinSynthetic(sequence::SyntheticLook::kDay);
    ASSERT_TRUE(seq.ok());
    init_ = new cv::Rect2f(*(*seq)->GroundTruth(0));
    cv::VideoWriter video((*dir_ / "flight.avi").string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                          25, cv::Size(640, 480));
    ASSERT_TRUE(video.isOpened());
    for (int i = 0; i < kFrames; ++i) {
      auto f = (*seq)->Frame(i);
      ASSERT_TRUE(f.ok());
      ASSERT_TRUE(cv::imwrite((*dir_ / "img" / absl::StrFormat("%06d.png", i)).string(), *f));
      video.write(*f);
    }
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete init_;
  }

  static v1::OpenSessionRequest Request(const std::string& id, const std::string& source) {
    v1::OpenSessionRequest req;
    req.set_session_id(id);
    req.set_source(source);
    auto* k = req.mutable_intrinsics();
    k->set_fx(640);
    k->set_fy(640);
    k->set_cx(319.5);
    k->set_cy(239.5);
    req.set_target_size_m(0.5);
    req.set_backend(v1::BACKEND_CPU);
    req.set_source_fps(60);
    auto* b = req.mutable_source_init_box();
    b->set_x(init_->x);
    b->set_y(init_->y);
    b->set_w(init_->width);
    b->set_h(init_->height);
    return req;
  }

  // Opens a source session and watches it to the end: the statuses in order. The file plays from
  // OpenSession on, so the watch may join a few frames late; from then on it sees every processed
  // frame, up to the last one.
  std::vector<v1::TrackStatus> WatchToTheEnd(const std::string& source) {
    std::vector<v1::TrackStatus> out;
    uint64_t last = 0;
    auto info = client_->OpenSession(Request("src", source));
    EXPECT_TRUE(info.ok()) << info.status();
    if (!info.ok()) return out;
    EXPECT_EQ(info->image_width(), 640u);  // from the source: the request gave no size
    EXPECT_EQ(info->source(), source);
    const absl::Status s = client_->WatchRangeBearing(
        "src", [&](const v1::RangeBearing& rb) {
          out.push_back(rb.status());
          last = rb.frame_index();
          return true;
        },
        std::chrono::seconds(60));
    EXPECT_TRUE(s.ok()) << s;  // the end of the file ends the watch with OK
    EXPECT_EQ(last, kFrames - 1u);
    auto m = client_->GetSessionMetrics("src");
    EXPECT_TRUE(m.ok());
    // Newest wins: a slow build (sanitizers) may drop some of the frames, never lose one.
    if (m.ok()) {
      EXPECT_EQ(m->frames_received(), static_cast<uint64_t>(kFrames));
      EXPECT_EQ(m->frames_processed() + m->frames_dropped(), static_cast<uint64_t>(kFrames));
    }
    return out;
  }

  static fs::path* dir_;
  static cv::Rect2f* init_;
};

fs::path* SourceTest::dir_ = nullptr;
cv::Rect2f* SourceTest::init_ = nullptr;

int Tracked(const std::vector<v1::TrackStatus>& s) {
  int n = 0;
  for (v1::TrackStatus x : s) n += x == v1::TRACK_STATUS_TRACKING || x == v1::TRACK_STATUS_UNCERTAIN;
  return n;
}

TEST_F(SourceTest, AFolderIsPlayedTrackedAndWatchedToItsEnd) {
  const std::vector<v1::TrackStatus> s = WatchToTheEnd(dir_->string());
  // The watch may subscribe after the first frames; every frame after that arrives, in order.
  ASSERT_GE(s.size(), 5u);
  EXPECT_GE(Tracked(s), static_cast<int>(s.size()) - 2);
  auto info = client_->DescribeSession("src");
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->source_state(), "ended");
  auto rb = client_->GetRangeBearing("src");
  ASSERT_TRUE(rb.ok()) << rb.status();
  EXPECT_EQ(rb->frame_index(), kFrames - 1u);
  EXPECT_TRUE(rb->valid());
  // A daemon-clock timestamp (Unix epoch ns, this century).
  EXPECT_GT(rb->timestamp_ns(), 1'600'000'000'000'000'000LL);
  // Watching an ended source ends at once; sending frames is refused.
  int late = 0;
  EXPECT_TRUE(client_->WatchRangeBearing("src", [&](const v1::RangeBearing&) { return ++late < 100; }).ok());
  EXPECT_EQ(late, 0);
  auto stream = client_->StartTrack("src");
  ASSERT_TRUE(stream.ok());
  (*stream)->Send(*MakeRawFrame(cv::Mat(480, 640, CV_8UC3, cv::Scalar(0)), 0)).IgnoreError();
  const absl::Status end = (*stream)->Finish();
  EXPECT_EQ(end.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(end.message().find("reads its own source"), std::string::npos) << end;
}

TEST_F(SourceTest, AnImagePatternAndAVideoFile) {
  const std::vector<v1::TrackStatus> pattern = WatchToTheEnd((*dir_ / "img" / "%06d.png").string());
  EXPECT_GE(pattern.size(), 5u);
  EXPECT_GE(Tracked(pattern), static_cast<int>(pattern.size()) - 2);
  ASSERT_TRUE(client_->CloseSession("src").ok());
  const std::vector<v1::TrackStatus> video = WatchToTheEnd((*dir_ / "flight.avi").string());
  EXPECT_GE(video.size(), 5u);
  EXPECT_GE(Tracked(video), static_cast<int>(video.size()) - 2);
}

TEST_F(SourceTest, ClosingTheSessionStopsTheSource) {
  v1::OpenSessionRequest req = Request("slow", dir_->string());
  req.set_source_fps(2);  // 20 s of frames
  ASSERT_TRUE(client_->OpenSession(req).ok());
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(client_->CloseSession("slow").ok());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
}

TEST_F(SourceTest, BadSourcesAreNamed) {
  auto expect = [&](v1::OpenSessionRequest req, absl::StatusCode code, const std::string& what) {
    auto r = client_->OpenSession(req);
    EXPECT_EQ(r.status().code(), code) << r.status();
    EXPECT_NE(r.status().message().find(what), std::string::npos) << r.status();
  };
  expect(Request("a", "/nonexistent/flight.mp4"), absl::StatusCode::kNotFound, "/nonexistent/flight.mp4");
  const std::string text = (*dir_ / "notes.txt").string();
  std::FILE* f = std::fopen(text.c_str(), "w");
  std::fputs("not a video\n", f);
  std::fclose(f);
  expect(Request("b", text), absl::StatusCode::kInvalidArgument, "notes.txt");
  expect(Request("c", "97"), absl::StatusCode::kInvalidArgument, "V4L2");
  expect(Request("d", (*dir_ / "none_%04d.png").string()), absl::StatusCode::kInvalidArgument, "pattern");
  v1::OpenSessionRequest size = Request("e", dir_->string());
  size.set_image_width(320);
  size.set_image_height(240);
  expect(size, absl::StatusCode::kInvalidArgument, "640x480");
  v1::OpenSessionRequest rate = Request("f", dir_->string());
  rate.set_source_fps(-3);
  expect(rate, absl::StatusCode::kInvalidArgument, "source_fps");
  v1::OpenSessionRequest box = Request("g", dir_->string());
  box.mutable_source_init_box()->set_x(700);
  expect(box, absl::StatusCode::kInvalidArgument, "source_init_box");
  v1::OpenSessionRequest orphan = Request("h", "");
  expect(orphan, absl::StatusCode::kInvalidArgument, "need a source");
  auto list = client_->ListSessions();
  ASSERT_TRUE(list.ok());
  EXPECT_TRUE(list->empty());  // nothing was left half-open
}

}  // namespace
}  // namespace wingman
