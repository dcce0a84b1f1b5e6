// Several trackers sharing one backend, their steps merged into calls over several frames.
//
// A daemon serving several cameras or sessions can give each tracker a member of one
// BackendGroup instead of a backend of its own. A member's step (DetectTranslation, ...) waits
// a moment for the other members that are in the middle of a frame to reach a step too; then
// one call over all their frames per kind of step (Backend::DetectTranslationFrames and the
// others) serves them together: on the Vulkan backend, one submission for every camera, so
// that the cost per target falls with the number of targets where one frame leaves the device
// idle. A tracker's frame (DetectTranslationAndScale, its updates deferred into the next call)
// is then one submission for all the cameras' frames
// (Backend::DetectTranslationAndScaleFrames). Trackers need no change: a member is a Backend.
//
// Who waits for whom, never longer than `max_wait`: a step waits for the members inside a frame
// (their step is running, or they stepped on a frame not yet reported done, Backend::FrameDone,
// and their last step returned less than max_wait ago); the first step of a frame also waits
// for the other running streams (members that stepped within the last second) to start theirs,
// so that cameras triggered together run together. A lone stream runs without waiting; streams
// whose frames come at unrelated times pay at most max_wait at the start of a frame.
//
// Models live in the shared backend; a member sees only its own (another member's model id is
// NOT_FOUND), and releases them when it goes. A bad request fails its own member's step only
// (Backend's per-frame status). A member, like any backend, is used by one thread at a time;
// members may be used from different threads at once.
#ifndef WINGMAN_KERNELS_BATCHING_H_
#define WINGMAN_KERNELS_BATCHING_H_

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "kernels/backend.h"

namespace wingman::kernels {

struct BackendGroupOptions {
  // The longest a step waits for the other members' steps.
  std::chrono::microseconds max_wait{2000};
};

struct BackendGroupStats {
  std::int64_t member_steps = 0;   // steps the members asked for
  std::int64_t backend_calls = 0;  // step calls made to the shared backend for them
  std::int64_t max_frames = 0;     // the most frames one of those calls carried
};

class BackendGroup : public std::enable_shared_from_this<BackendGroup> {
 public:
  static std::shared_ptr<BackendGroup> Create(std::unique_ptr<Backend> backend,
                                              BackendGroupOptions options = {});

  BackendGroup(const BackendGroup&) = delete;
  BackendGroup& operator=(const BackendGroup&) = delete;

  // A backend for one tracker; it keeps the group alive.
  std::unique_ptr<Backend> NewMember();

  BackendGroupStats stats() const;
  // True once a step failed with UNAVAILABLE (the device failed): the shared backend cannot go
  // on, and new trackers belong on a new backend.
  bool failed() const;
  // The shared backend's name ("cpu", "vulkan").
  std::string_view backend_name() const { return backend_->name(); }

  // One member's pending step (batching.cc).
  struct Step;

 private:
  friend class GroupMember;
  BackendGroup(std::unique_ptr<Backend> backend, BackendGroupOptions options);

  int Join();
  void Leave(int member);
  // The member is done with `frame_id` (passed on to the shared backend at its next call).
  void FrameDone(int member, std::uint64_t frame_id);
  // Runs `step` together with the other members' steps; returns when it has run.
  void Run(Step* step);
  // Whether the pending steps should run now (mu_ held).
  bool ReadyLocked(std::chrono::steady_clock::time_point now) const;
  // Tells the shared backend of `done_frames`, then runs `steps` on it, one call per kind of
  // step (mu_ not held).
  void Execute(const std::vector<Step*>& steps, const std::vector<std::uint64_t>& done_frames);

  // Serializes the calls to the shared backend (a backend is not thread-safe).
  std::mutex backend_mu_;
  std::unique_ptr<Backend> backend_;
  const BackendGroupOptions options_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Step*> pending_;
  struct MemberState {
    bool running = false;   // its step is being executed
    bool in_frame = false;  // it has stepped on a frame not yet done
    std::chrono::steady_clock::time_point last_return;
  };
  std::vector<std::uint64_t> done_frames_;  // FrameDone ids for the shared backend
  std::map<int, MemberState> members_;
  int next_member_ = 1;
  BackendGroupStats stats_;
  bool failed_ = false;
};

}  // namespace wingman::kernels

#endif  // WINGMAN_KERNELS_BATCHING_H_
