// A kernels::Backend for tracker tests: forwards every call to another backend (by default the
// CPU backend) and records what the tracker asked of it.
#ifndef WINGMAN_TESTS_TRACKER_RECORDING_BACKEND_H_
#define WINGMAN_TESTS_TRACKER_RECORDING_BACKEND_H_

#include <memory>
#include <string_view>
#include <utility>
#include <vector>

#include "kernels/backend.h"

namespace wingman::testing {

class RecordingBackend final : public kernels::Backend {
 public:
  RecordingBackend() : RecordingBackend(*kernels::CreateBackend({"cpu"})) {}
  explicit RecordingBackend(std::unique_ptr<kernels::Backend> inner) : inner_(std::move(inner)) {}

  std::string_view name() const override { return inner_->name(); }
  int preferred_windows_per_call() const override { return inner_->preferred_windows_per_call(); }
  kernels::Result<kernels::ModelId> CreateTranslationModel(
      const kernels::TranslationSpec& spec) override {
    return inner_->CreateTranslationModel(spec);
  }
  kernels::Result<kernels::ModelId> CreateScaleModel(const kernels::ScaleSpec& spec) override {
    return inner_->CreateScaleModel(spec);
  }
  kernels::Status ReleaseModel(kernels::ModelId model) override {
    return inner_->ReleaseModel(model);
  }
  kernels::Status CopyModel(kernels::ModelId from, kernels::ModelId to) override {
    return inner_->CopyModel(from, to);
  }
  kernels::Status ReadTranslationFilter(kernels::ModelId model,
                                        kernels::TranslationFilterState* state) override {
    return inner_->ReadTranslationFilter(model, state);
  }
  kernels::Status WriteTranslationFilter(kernels::ModelId model,
                                         const kernels::TranslationFilterState& state) override {
    return inner_->WriteTranslationFilter(model, state);
  }
  kernels::Status DetectTranslation(const kernels::Frame& frame,
                                    kernels::Span<const kernels::TranslationDetectRequest> requests,
                                    std::vector<kernels::TranslationDetectResult>* out) override {
    detect_batches.push_back(static_cast<int>(requests.size()));
    return inner_->DetectTranslation(frame, requests, out);
  }
  kernels::Status UpdateTranslation(
      const kernels::Frame& frame,
      kernels::Span<const kernels::TranslationUpdateRequest> requests) override {
    translation_updates += static_cast<int>(requests.size());
    return inner_->UpdateTranslation(frame, requests);
  }
  kernels::Status DetectScale(const kernels::Frame& frame,
                              kernels::Span<const kernels::ScaleDetectRequest> requests,
                              std::vector<kernels::ScaleDetectResult>* out) override {
    return inner_->DetectScale(frame, requests, out);
  }
  kernels::Status UpdateScale(const kernels::Frame& frame,
                              kernels::Span<const kernels::ScaleUpdateRequest> requests) override {
    scale_updates += static_cast<int>(requests.size());
    return inner_->UpdateScale(frame, requests);
  }

  std::vector<int> detect_batches;  // requests per DetectTranslation call
  int translation_updates = 0;      // windows passed to UpdateTranslation
  int scale_updates = 0;            // requests passed to UpdateScale

 private:
  std::unique_ptr<kernels::Backend> inner_;
};

}  // namespace wingman::testing

#endif  // WINGMAN_TESTS_TRACKER_RECORDING_BACKEND_H_
