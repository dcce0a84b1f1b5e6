// A session with a trained detector (OpenSessionRequest.detector_model / detector_model_file):
// no initial box; the session searches (SEARCHING, no box, no range) until the detector finds the
// target, then tracks it by itself; CancelTarget makes it search again; bad models are named.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "client/client.h"
#include "tests/service/in_process_server.h"
#include "kernels/cpu/backend_cpu.h"
#include "service/sequence/metrics.h"
#include "service/sequence/synthetic.h"
#include "service/tracker/detector.h"

namespace wingman {
namespace {

namespace v1 = wingman::v1;

// Frames [begin, end) of a sequence, as a sequence (the detector's training set).
class Range : public sequence::SequenceSource {
 public:
  Range(const sequence::SequenceSource& s, int begin, int end) : s_(s), begin_(begin), end_(end) {}
  const std::string& name() const override { return s_.name(); }
  int size() const override { return end_ - begin_; }
  absl::StatusOr<cv::Mat> Frame(int i) const override { return s_.Frame(begin_ + i); }
  sequence::GroundTruthBox GroundTruth(int i) const override { return s_.GroundTruth(begin_ + i); }

 private:
  const sequence::SequenceSource& s_;
  int begin_, end_;
};

class DetectorSessionTest : public testing::InProcessServerTest {
 protected:
  static void SetUpTestSuite() {
    sequence::SyntheticOptions o;
    o.distractors = false;
    auto seq = sequence::SyntheticSequence::Create(o);
    ASSERT_TRUE(seq.ok());
    seq_ = seq->release();
    Range train(*seq_, 0, 90);
    const sequence::SequenceSource* sources[] = {&train};
    DetectorTrainOptions to;
    to.every = 3;
    auto model = TrainDetector(sources, to, std::shared_ptr<kernels::Backend>(kernels::CreateCpuBackend(1)));
    ASSERT_TRUE(model.ok()) << model.status();
    auto bytes = SerializeDetectorModel(*model);
    ASSERT_TRUE(bytes.ok()) << bytes.status();
    model_ = new std::string(*std::move(bytes));
  }
  static void TearDownTestSuite() {
    delete seq_;
    delete model_;
  }

  static v1::OpenSessionRequest Request() {
    v1::OpenSessionRequest req;
    req.set_session_id("auto");
    req.set_image_width(640);
    req.set_image_height(480);
    auto* k = req.mutable_intrinsics();
    k->set_fx(640);
    k->set_fy(640);
    k->set_cx(319.5);
    k->set_cy(239.5);
    req.set_target_size_m(0.5);
    req.set_backend(v1::BACKEND_CPU);
    req.set_detector_model(*model_);
    return req;
  }

  static sequence::SyntheticSequence* seq_;
  static std::string* model_;
};

sequence::SyntheticSequence* DetectorSessionTest::seq_ = nullptr;
std::string* DetectorSessionTest::model_ = nullptr;

TEST_F(DetectorSessionTest, SearchesThenStartsByItselfAndSearchesAgainAfterACancel) {
  ASSERT_TRUE(client_->OpenSession(Request()).ok());
  auto stream = client_->StartTrack("auto");
  ASSERT_TRUE(stream.ok());
  // Frames the detector was not trained on (after 90; the pole hides the drone at 97-111), no
  // init box.
  auto run = [&](int from, int to) {
    std::optional<int> started;
    for (int i = from; i < to; ++i) {
      auto frame = seq_->Frame(i);
      EXPECT_TRUE(frame.ok());
      EXPECT_TRUE((*stream)->Send(*MakeRawFrame(*frame, i * 33'000'000LL), i).ok());
      auto r = (*stream)->Receive();
      EXPECT_TRUE(r.ok()) << r.status();
      if (!r.ok()) return started;
      if (std::getenv("WINGMAN_TEST_VERBOSE")) std::printf("%d %s\n", i, TrackStatusText(r->status()).c_str());
      if (!started) {
        if (r->status() == v1::TRACK_STATUS_SEARCHING) {
          EXPECT_FALSE(r->range_bearing().valid()) << i;  // no answer while searching
          continue;
        }
        started = i;
      }
      if (r->status() == v1::TRACK_STATUS_TRACKING) {
        const cv::Rect2f b(r->box().x(), r->box().y(), r->box().w(), r->box().h());
        EXPECT_GT(eval::IoU(b, *seq_->GroundTruth(i)), 0.5) << "frame " << i;
        EXPECT_TRUE(r->range_bearing().valid());
      }
    }
    return started;
  };
  const std::optional<int> first = run(115, 135);
  ASSERT_TRUE(first.has_value()) << "the detector never started the tracker";
  EXPECT_LE(*first - 115, 7);  // a search every 5 frames, a second look on the next
  ASSERT_TRUE(client_->CancelTarget("auto").ok());
  const std::optional<int> again = run(135, 160);
  ASSERT_TRUE(again.has_value());
  EXPECT_GE(*again, 136);  // it searched first
  ASSERT_TRUE((*stream)->Finish().ok());
}

TEST_F(DetectorSessionTest, BadModelsAreNamed) {
  v1::OpenSessionRequest req = Request();
  req.set_detector_model(model_->substr(0, model_->size() / 2));
  auto r = client_->OpenSession(req);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
  EXPECT_NE(r.status().message().find("detector_model"), std::string::npos) << r.status();
  req = Request();
  req.clear_detector_model();
  req.set_detector_model_file("/nonexistent/leader.wmdet");
  r = client_->OpenSession(req);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound) << r.status();
  EXPECT_NE(r.status().message().find("/nonexistent/leader.wmdet"), std::string::npos);
  req = Request();
  req.set_detector_model_file("/tmp/x");
  EXPECT_EQ(client_->OpenSession(req).status().code(), absl::StatusCode::kInvalidArgument);
  // A model file on the daemon's machine works as the bytes do.
  const std::string path =
      (std::filesystem::temp_directory_path() / ("wingman_det_" + std::to_string(getpid()))).string();
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fwrite(model_->data(), 1, model_->size(), f);
    std::fclose(f);
  }
  req = Request();
  req.clear_detector_model();
  req.set_detector_model_file(path);
  EXPECT_TRUE(client_->OpenSession(req).ok());
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace wingman
