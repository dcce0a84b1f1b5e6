#include "kernels/batching.h"

#include <algorithm>
#include <set>
#include <string>
#include <utility>

namespace wingman::kernels {

using Clock = std::chrono::steady_clock;

// A member that stepped within this time is a running stream: a frame that starts waits (at most
// max_wait) for its frame to start too.
constexpr std::chrono::seconds kActive{1};

enum class StepKind {
  kDetectTranslation,
  kUpdateTranslation,
  kDetectScale,
  kUpdateScale,
  kDetectTranslationAndScale,
};

struct BackendGroup::Step {
  StepKind kind = StepKind::kDetectTranslation;
  int member = 0;
  const Frame* frame = nullptr;
  // The requests of `kind` (the others stay empty) and where detection results go.
  Span<const TranslationDetectRequest> detect_translation;
  Span<const TranslationUpdateRequest> update_translation;
  Span<const ScaleDetectRequest> detect_scale;
  Span<const ScaleUpdateRequest> update_scale;
  std::vector<TranslationDetectResult>* translation_out = nullptr;
  std::vector<ScaleDetectResult>* scale_out = nullptr;
  // kDetectTranslationAndScale: detect_translation, then the scale at its peak.
  ScaleAtPeakRequest scale_at_peak;
  ScaleDetectResult* scale_at_peak_out = nullptr;

  Clock::time_point enqueued;
  bool first_of_frame = false;  // its member's first step on this frame
  Status status;
  bool done = false;
};

namespace {

using Step = BackendGroup::Step;

// The steps of `kind` and their frames' requests (Step::*requests), as one call's work.
template <typename Request>
std::vector<FrameRequests<Request>> Collect(const std::vector<Step*>& steps, StepKind kind,
                                            Span<const Request> Step::*requests,
                                            std::vector<Step*>* of_kind) {
  std::vector<FrameRequests<Request>> work;
  for (Step* s : steps) {
    if (s->kind != kind) continue;
    of_kind->push_back(s);
    work.push_back({*s->frame, s->*requests});
  }
  return work;
}

// Runs the detection steps of `kind` as one call over their frames (`call`, one of Backend's
// calls over several frames); each step gets its frame's status and results (Step::*out).
// Returns the number of frames (0: none of this kind).
template <typename Request, typename Result>
int RunDetections(Backend& b, const std::vector<Step*>& steps, StepKind kind,
                  Span<const Request> Step::*requests, std::vector<Result>* Step::*out,
                  void (Backend::*call)(Span<const FrameRequests<Request>>,
                                        std::vector<FrameResults<Result>>*)) {
  std::vector<Step*> of_kind;
  const std::vector<FrameRequests<Request>> work = Collect(steps, kind, requests, &of_kind);
  if (work.empty()) return 0;
  std::vector<FrameResults<Result>> results;
  (b.*call)(work, &results);
  for (size_t i = 0; i < of_kind.size(); ++i) {
    of_kind[i]->status = results[i].status;
    *(of_kind[i]->*out) = std::move(results[i].results);
  }
  return static_cast<int>(work.size());
}

// The same for update steps (a status per frame).
template <typename Request>
int RunUpdates(Backend& b, const std::vector<Step*>& steps, StepKind kind,
               Span<const Request> Step::*requests,
               void (Backend::*call)(Span<const FrameRequests<Request>>, std::vector<Status>*)) {
  std::vector<Step*> of_kind;
  const std::vector<FrameRequests<Request>> work = Collect(steps, kind, requests, &of_kind);
  if (work.empty()) return 0;
  std::vector<Status> status;
  (b.*call)(work, &status);
  for (size_t i = 0; i < of_kind.size(); ++i) of_kind[i]->status = status[i];
  return static_cast<int>(work.size());
}

// The kDetectTranslationAndScale steps as one call over their frames.
int RunTranslationAndScale(Backend& b, const std::vector<Step*>& steps) {
  std::vector<Step*> of_kind;
  std::vector<TranslationAndScaleRequests> work;
  for (Step* s : steps) {
    if (s->kind != StepKind::kDetectTranslationAndScale) continue;
    of_kind.push_back(s);
    work.push_back({*s->frame, s->detect_translation, s->scale_at_peak});
  }
  if (work.empty()) return 0;
  std::vector<TranslationAndScaleResults> results;
  b.DetectTranslationAndScaleFrames(work, &results);
  for (size_t i = 0; i < of_kind.size(); ++i) {
    of_kind[i]->status = results[i].status;
    *of_kind[i]->translation_out = std::move(results[i].translation);
    *of_kind[i]->scale_at_peak_out = std::move(results[i].scale);
  }
  return static_cast<int>(work.size());
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// A member: the Backend one tracker sees.

class GroupMember final : public Backend {
 public:
  explicit GroupMember(std::shared_ptr<BackendGroup> group)
      : group_(std::move(group)), id_(group_->Join()) {}

  ~GroupMember() override {
    {
      std::lock_guard<std::mutex> lock(group_->backend_mu_);
      for (ModelId m : models_) (void)group_->backend_->ReleaseModel(m);
    }
    group_->Leave(id_);
  }

  std::string_view name() const override { return group_->backend_->name(); }
  void FrameDone(std::uint64_t frame_id) override { group_->FrameDone(id_, frame_id); }
  int preferred_windows_per_call() const override {
    return group_->backend_->preferred_windows_per_call();
  }

  Result<ModelId> CreateTranslationModel(const TranslationSpec& spec) override {
    std::lock_guard<std::mutex> lock(group_->backend_mu_);
    Result<ModelId> id = group_->backend_->CreateTranslationModel(spec);
    if (id.ok()) models_.insert(*id);
    return id;
  }
  Result<ModelId> CreateScaleModel(const ScaleSpec& spec) override {
    std::lock_guard<std::mutex> lock(group_->backend_mu_);
    Result<ModelId> id = group_->backend_->CreateScaleModel(spec);
    if (id.ok()) models_.insert(*id);
    return id;
  }
  Status ReleaseModel(ModelId model) override {
    if (auto s = Owns(model, "model"); !s.ok()) return s;
    std::lock_guard<std::mutex> lock(group_->backend_mu_);
    Status s = group_->backend_->ReleaseModel(model);
    if (s.ok()) models_.erase(model);
    return s;
  }
  Status CopyModel(ModelId from, ModelId to) override {
    if (auto s = Owns(from, "model"); !s.ok()) return s;
    if (auto s = Owns(to, "model"); !s.ok()) return s;
    std::lock_guard<std::mutex> lock(group_->backend_mu_);
    return group_->backend_->CopyModel(from, to);
  }
  Status Flush() override {
    std::lock_guard<std::mutex> lock(group_->backend_mu_);
    return group_->backend_->Flush();
  }
  Status ReadTranslationFilter(ModelId model, TranslationFilterState* state) override {
    if (auto s = Owns(model, "translation model"); !s.ok()) return s;
    std::lock_guard<std::mutex> lock(group_->backend_mu_);
    return group_->backend_->ReadTranslationFilter(model, state);
  }
  Status WriteTranslationFilter(ModelId model, const TranslationFilterState& state) override {
    if (auto s = Owns(model, "translation model"); !s.ok()) return s;
    std::lock_guard<std::mutex> lock(group_->backend_mu_);
    return group_->backend_->WriteTranslationFilter(model, state);
  }

  Status DetectTranslation(const Frame& frame, Span<const TranslationDetectRequest> requests,
                           std::vector<TranslationDetectResult>* out) override {
    if (auto s = OwnsAll(requests, "translation model"); !s.ok()) return s;
    BackendGroup::Step step;
    step.kind = StepKind::kDetectTranslation;
    step.detect_translation = requests;
    step.translation_out = out;
    return Run(frame, &step);
  }
  Status UpdateTranslation(const Frame& frame,
                           Span<const TranslationUpdateRequest> requests) override {
    if (auto s = OwnsAll(requests, "translation model"); !s.ok()) return s;
    BackendGroup::Step step;
    step.kind = StepKind::kUpdateTranslation;
    step.update_translation = requests;
    return Run(frame, &step);
  }
  Status DetectScale(const Frame& frame, Span<const ScaleDetectRequest> requests,
                     std::vector<ScaleDetectResult>* out) override {
    if (auto s = OwnsAll(requests, "scale model"); !s.ok()) return s;
    BackendGroup::Step step;
    step.kind = StepKind::kDetectScale;
    step.detect_scale = requests;
    step.scale_out = out;
    return Run(frame, &step);
  }
  Status UpdateScale(const Frame& frame, Span<const ScaleUpdateRequest> requests) override {
    if (auto s = OwnsAll(requests, "scale model"); !s.ok()) return s;
    BackendGroup::Step step;
    step.kind = StepKind::kUpdateScale;
    step.update_scale = requests;
    return Run(frame, &step);
  }
  Status DetectTranslationAndScale(const Frame& frame,
                                   Span<const TranslationDetectRequest> translation,
                                   const ScaleAtPeakRequest& scale,
                                   std::vector<TranslationDetectResult>* translation_out,
                                   ScaleDetectResult* scale_out) override {
    if (auto s = OwnsAll(translation, "translation model"); !s.ok()) return s;
    if (auto s = Owns(scale.model, "scale model"); !s.ok()) return s;
    BackendGroup::Step step;
    step.kind = StepKind::kDetectTranslationAndScale;
    step.detect_translation = translation;
    step.translation_out = translation_out;
    step.scale_at_peak = scale;
    step.scale_at_peak_out = scale_out;
    return Run(frame, &step);
  }

 private:
  // Another member's model is as unknown to this one as a model that does not exist.
  Status Owns(ModelId model, const char* what) const {
    if (models_.count(model) != 0) return OkStatus();
    return NotFoundError(Concat("no ", what, " ", model));
  }
  template <typename Request>
  Status OwnsAll(Span<const Request> requests, const char* what) const {
    for (const Request& r : requests) {
      if (auto s = Owns(r.model, what); !s.ok()) return s;
    }
    return OkStatus();
  }
  Status Run(const Frame& frame, BackendGroup::Step* step) {
    step->member = id_;
    step->frame = &frame;
    group_->Run(step);
    return step->status;
  }

  std::shared_ptr<BackendGroup> group_;
  const int id_;
  std::set<ModelId> models_;
};

// ---------------------------------------------------------------------------------------------
// The group

std::shared_ptr<BackendGroup> BackendGroup::Create(std::unique_ptr<Backend> backend,
                                                   BackendGroupOptions options) {
  return std::shared_ptr<BackendGroup>(new BackendGroup(std::move(backend), options));
}

BackendGroup::BackendGroup(std::unique_ptr<Backend> backend, BackendGroupOptions options)
    : backend_(std::move(backend)), options_(options) {}

std::unique_ptr<Backend> BackendGroup::NewMember() {
  return std::make_unique<GroupMember>(shared_from_this());
}

BackendGroupStats BackendGroup::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

bool BackendGroup::failed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return failed_;
}

int BackendGroup::Join() {
  std::lock_guard<std::mutex> lock(mu_);
  const int id = next_member_++;
  members_[id] = MemberState{};
  return id;
}

void BackendGroup::Leave(int member) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    members_.erase(member);
  }
  cv_.notify_all();  // a waiting step may have been waiting for it
}

void BackendGroup::FrameDone(int member, std::uint64_t frame_id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    members_[member].in_frame = false;
    done_frames_.push_back(frame_id);
  }
  cv_.notify_all();  // a waiting step may have been waiting for it
}

bool BackendGroup::ReadyLocked(Clock::time_point now) const {
  if (now - pending_.front()->enqueued >= options_.max_wait) return true;
  std::set<int> waiting;
  bool frame_starts = false;
  for (const Step* s : pending_) {
    waiting.insert(s->member);
    frame_starts = frame_starts || s->first_of_frame;
  }
  for (const auto& [id, m] : members_) {
    if (waiting.count(id) != 0) continue;
    // Inside a frame: its step is running, or it is between two steps (the tracker's host work
    // between steps is far shorter than max_wait).
    if (m.running || (m.in_frame && now - m.last_return < options_.max_wait)) return false;
    // A frame starts: the streams that are running (stepped within kActive) may be starting
    // theirs too (cameras triggered together).
    if (frame_starts && !m.in_frame && now - m.last_return < kActive) return false;
  }
  return true;
}

void BackendGroup::Run(Step* step) {
  std::unique_lock<std::mutex> lock(mu_);
  ++stats_.member_steps;
  MemberState& self = members_[step->member];
  step->first_of_frame = !self.in_frame;
  self.in_frame = true;
  step->enqueued = Clock::now();
  pending_.push_back(step);
  cv_.notify_all();  // a waiting step may now have all it waits for
  while (!step->done) {
    if (!pending_.empty() && ReadyLocked(Clock::now())) {
      std::vector<Step*> batch;
      batch.swap(pending_);
      std::vector<std::uint64_t> done;
      done.swap(done_frames_);
      for (Step* s : batch) members_[s->member].running = true;
      lock.unlock();
      Execute(batch, done);
      lock.lock();
      const Clock::time_point end = Clock::now();
      for (Step* s : batch) {
        s->done = true;
        MemberState& m = members_[s->member];
        m.running = false;
        m.last_return = end;
      }
      cv_.notify_all();
      continue;
    }
    if (pending_.empty()) {
      cv_.wait(lock);  // this step runs on another member's thread
    } else {
      cv_.wait_until(lock, pending_.front()->enqueued + options_.max_wait);
    }
  }
}

void BackendGroup::Execute(const std::vector<Step*>& steps,
                           const std::vector<std::uint64_t>& done_frames) {
  std::lock_guard<std::mutex> backend_lock(backend_mu_);
  Backend& b = *backend_;
  for (std::uint64_t id : done_frames) b.FrameDone(id);
  int calls = 0;
  int most = 0;
  const auto count = [&](int frames) {
    if (frames == 0) return;
    ++calls;
    most = std::max(most, frames);
  };
  count(RunTranslationAndScale(b, steps));
  count(RunDetections(b, steps, StepKind::kDetectTranslation, &Step::detect_translation,
                      &Step::translation_out, &Backend::DetectTranslationFrames));
  count(RunUpdates(b, steps, StepKind::kUpdateTranslation, &Step::update_translation,
                   &Backend::UpdateTranslationFrames));
  count(RunDetections(b, steps, StepKind::kDetectScale, &Step::detect_scale, &Step::scale_out,
                      &Backend::DetectScaleFrames));
  count(RunUpdates(b, steps, StepKind::kUpdateScale, &Step::update_scale,
                   &Backend::UpdateScaleFrames));
  const bool device_failed = std::any_of(steps.begin(), steps.end(), [](const Step* s) {
    return s->status.code() == StatusCode::kUnavailable;
  });
  std::lock_guard<std::mutex> lock(mu_);
  failed_ = failed_ || device_failed;
  stats_.backend_calls += calls;
  stats_.max_frames = std::max<std::int64_t>(stats_.max_frames, most);
}

}  // namespace wingman::kernels
