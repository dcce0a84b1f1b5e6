// Frames for the service tests: short synthetic sequences (service/sequence/synthetic.h),
// rendered once and shared, and the OpenSession request that matches them.
#ifndef WINGMAN_TESTS_SERVICE_TEST_FRAMES_H_
#define WINGMAN_TESTS_SERVICE_TEST_FRAMES_H_

#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "service/sequence/synthetic.h"
#include "wingman/v1/wingman.pb.h"

namespace wingman::testing {

struct TestFrames {
  std::vector<cv::Mat> images;
  std::vector<sequence::GroundTruthBox> truth;
};

// The first 40 frames of a 300-frame 320x240 sequence (the motion of the built-in sequences,
// before any occlusion or exit): day (BGR8) or thermal (GRAY16).
inline TestFrames MakeFrames(sequence::SyntheticLook look) {
  sequence::SyntheticOptions o;
  o.look = look;
  o.num_frames = 300;
  o.frame_size = {320, 240};
  o.target_size = {40.f, 26.f};
  o.occlusion = false;
  o.exit_and_reentry = false;
  o.distractors = false;
  auto seq = sequence::SyntheticSequence::Create(o);
  TestFrames f;
  if (seq.ok()) {
    for (int i = 0; i < 40; ++i) {
      auto img = (*seq)->Frame(i);
      if (!img.ok()) break;
      f.images.push_back(*img);
      f.truth.push_back((*seq)->GroundTruth(i));
    }
  }
  return f;
}

// The first 40 frames of a small synthetic flight of `look`, made once per process.
inline const TestFrames& Frames(sequence::SyntheticLook look) {
  if (look == sequence::SyntheticLook::kDay) {
    static const TestFrames day = MakeFrames(look);
    return day;
  }
  static const TestFrames thermal = MakeFrames(look);
  return thermal;
}

// A session for the test frames: fx = fy = 300, principal point at the center, 0.5 m target.
inline wingman::v1::OpenSessionRequest SessionRequest(const std::string& id) {
  wingman::v1::OpenSessionRequest req;
  req.set_session_id(id);
  req.set_image_width(320);
  req.set_image_height(240);
  auto* k = req.mutable_intrinsics();
  k->set_fx(300.0);
  k->set_fy(300.0);
  k->set_cx(160.0);
  k->set_cy(120.0);
  req.set_target_size_m(0.5);
  req.set_backend(wingman::v1::BACKEND_CPU);
  return req;
}

}  // namespace wingman::testing

#endif  // WINGMAN_TESTS_SERVICE_TEST_FRAMES_H_
