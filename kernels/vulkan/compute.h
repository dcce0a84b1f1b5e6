// The Vulkan compute layer's command side: compute pipelines built once from embedded SPIR-V,
// and a Recorder that records a chain of dispatches into ONE command buffer (pipeline barriers
// only between dependent dispatches), submits it once and waits on one fence.
//
// Shader convention: descriptor set 0 holds only storage buffers at bindings 0..n-1; sizes and
// scalars travel as push constants.
#ifndef WINGMAN_KERNELS_VULKAN_COMPUTE_H_
#define WINGMAN_KERNELS_VULKAN_COMPUTE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <vulkan/vulkan.h>

#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"

namespace wingman::kernels::vulkan {

// How a shader uses a storage-buffer binding; the Recorder derives barriers from it.
enum class Access { kRead, kWrite, kReadWrite };

class ComputePipeline {
 public:
  // `spirv`: the module's words (entry point "main"); `bindings[i]`: the use of binding i;
  // `push_constant_bytes`: size of the push-constant block (0 for none, at most 128).
  static Result<std::unique_ptr<ComputePipeline>> Create(const VulkanContext& context,
                                                         std::string name,
                                                         Span<const std::uint32_t> spirv,
                                                         std::vector<Access> bindings,
                                                         std::uint32_t push_constant_bytes);

  ComputePipeline(const ComputePipeline&) = delete;
  ComputePipeline& operator=(const ComputePipeline&) = delete;
  ~ComputePipeline();

  const std::string& name() const { return name_; }
  std::uint64_t id() const { return id_; }  // unique in the process (NextObjectId)
  const std::vector<Access>& bindings() const { return bindings_; }
  std::uint32_t push_constant_bytes() const { return push_constant_bytes_; }
  VkPipeline pipeline() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }

 private:
  ComputePipeline(VkDevice device, std::string name, std::vector<Access> bindings,
                  std::uint32_t push_constant_bytes);

  VkDevice device_;
  std::string name_;
  std::uint64_t id_;
  std::vector<Access> bindings_;
  std::uint32_t push_constant_bytes_;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
};

struct RecorderOptions {
  // Write a timestamp before and after each dispatch (ignored where the queue has none).
  bool timestamps = false;
  // Dispatches timed per submission; later ones in the same submission are not timed.
  int max_timed_dispatches = 256;
  // Descriptor sets kept for reuse (one per pipeline and buffer combination seen); beyond it
  // the least recently used ones not needed by the recording under way are freed.
  int max_cached_sets = 1024;
};

struct DispatchTiming {
  std::string label;
  double milliseconds = 0.0;
};

// Records dispatches into one command buffer; Submit() runs them with one vkQueueSubmit and one
// fence wait, then the Recorder is ready for the next chain. The buffers given to Dispatch must
// stay alive until Submit returns. A barrier is inserted before a dispatch that reads or writes
// a buffer written since the last barrier, or writes one read since it (RAW, WAW, WAR);
// independent dispatches run without one.
class Recorder {
 public:
  static Result<std::unique_ptr<Recorder>> Create(const VulkanContext& context,
                                                  const RecorderOptions& options = {});

  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;
  ~Recorder();

  // Records pipeline(buffers[0..n-1]) over groups_x * groups_y * groups_z workgroups.
  // `push_constants` must be exactly pipeline.push_constant_bytes() long.
  Status Dispatch(const ComputePipeline& pipeline, Span<const Buffer* const> buffers,
                  Span<const std::uint8_t> push_constants, std::uint32_t groups_x,
                  std::uint32_t groups_y = 1, std::uint32_t groups_z = 1, std::string label = "");

  // Typed push constants: Dispatch(pipeline, buffers, AsBytes(params), ...).
  template <typename T>
  static Span<const std::uint8_t> AsBytes(const T& value) {
    return Span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(&value), sizeof(T));
  }

  // Ends, submits and waits; afterwards device writes are visible to the host. A submission
  // with no dispatch is a no-op. On error the recorded work is discarded.
  Status Submit();

  // Of the last submission: per-dispatch GPU times (empty unless timestamps are on and
  // supported), and how many dispatches and barriers it had.
  const std::vector<DispatchTiming>& timings() const { return timings_; }
  int last_dispatch_count() const { return last_dispatches_; }
  int last_barrier_count() const { return last_barriers_; }
  // Descriptor sets allocated (and written) since the recorder was made, and those cached now.
  // A dispatch of a pipeline on buffers it has run on before reuses that set: a tracker's steady
  // frames, on the same workspace buffers, allocate and write none.
  std::uint64_t sets_allocated() const { return sets_allocated_; }
  std::size_t sets_cached() const { return sets_.size(); }

 private:
  Recorder(const VulkanContext& context, const RecorderOptions& options);
  Status Init();
  Status Begin();
  // The set of `pipeline` on `buffers`: the cached one, else a new one, written once.
  Result<VkDescriptorSet> SetFor(const ComputePipeline& pipeline,
                                 Span<const Buffer* const> buffers);
  Result<VkDescriptorSet> AllocateSet(const ComputePipeline& pipeline, VkDescriptorPool* pool);
  void EvictSets();
  void ResetRecording();

  static constexpr std::uint32_t kSetsPerPool = 256;
  static constexpr std::uint32_t kMaxBindings = 16;

  // Cached descriptor sets, keyed by the pipeline's and the buffers' object ids.
  struct SetKey {
    std::vector<std::uint64_t> ids;  // pipeline, then binding 0..n-1
    bool operator==(const SetKey& other) const { return ids == other.ids; }
  };
  struct SetKeyHash {
    std::size_t operator()(const SetKey& key) const;
  };
  struct CachedSet {
    VkDescriptorSet set = VK_NULL_HANDLE;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    std::uint64_t last_used = 0;  // the recording (submission number) that last bound it
  };

  const VulkanContext& context_;
  RecorderOptions options_;
  bool timestamps_ = false;
  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  VkCommandBuffer command_buffer_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  VkQueryPool query_pool_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorPool> descriptor_pools_;  // created with FREE_DESCRIPTOR_SET
  std::unordered_map<SetKey, CachedSet, SetKeyHash> sets_;
  std::uint64_t recording_number_ = 1;
  std::uint64_t sets_allocated_ = 0;

  bool recording_ = false;
  int dispatches_ = 0;
  int barriers_ = 0;
  std::vector<std::string> labels_;
  std::unordered_set<VkBuffer> written_since_barrier_;
  std::unordered_set<VkBuffer> read_since_barrier_;

  std::vector<DispatchTiming> timings_;
  int last_dispatches_ = 0;
  int last_barriers_ = 0;
};

}  // namespace wingman::kernels::vulkan

#endif  // WINGMAN_KERNELS_VULKAN_COMPUTE_H_
