#include "kernels/vulkan/compute.h"

#include <algorithm>
#include <cstring>
#include <utility>

namespace wingman::kernels::vulkan {

// ---------------------------------------------------------------- ComputePipeline

ComputePipeline::ComputePipeline(VkDevice device, std::string name, std::vector<Access> bindings,
                                 std::uint32_t push_constant_bytes)
    : device_(device),
      name_(std::move(name)),
      id_(NextObjectId()),
      bindings_(std::move(bindings)),
      push_constant_bytes_(push_constant_bytes) {}

ComputePipeline::~ComputePipeline() {
  if (pipeline_ != VK_NULL_HANDLE) vkDestroyPipeline(device_, pipeline_, nullptr);
  if (layout_ != VK_NULL_HANDLE) vkDestroyPipelineLayout(device_, layout_, nullptr);
  if (set_layout_ != VK_NULL_HANDLE) vkDestroyDescriptorSetLayout(device_, set_layout_, nullptr);
}

Result<std::unique_ptr<ComputePipeline>> ComputePipeline::Create(
    const VulkanContext& context, std::string name, Span<const std::uint32_t> spirv,
    std::vector<Access> bindings, std::uint32_t push_constant_bytes) {
  if (spirv.empty()) return InvalidArgumentError(Concat(name, ": empty SPIR-V"));
  if (bindings.size() > 16) {
    return InvalidArgumentError(Concat(name, ": more than 16 buffer bindings"));
  }
  if (push_constant_bytes % 4 != 0 || push_constant_bytes > context.limits().maxPushConstantsSize) {
    return InvalidArgumentError(Concat(name, ": push-constant block of ", push_constant_bytes,
                                       " bytes (multiple of 4, at most ",
                                       context.limits().maxPushConstantsSize, ")"));
  }
  const VkDevice device = context.device();
  std::unique_ptr<ComputePipeline> p(
      new ComputePipeline(device, std::move(name), std::move(bindings), push_constant_bytes));

  std::vector<VkDescriptorSetLayoutBinding> layout_bindings(p->bindings_.size());
  for (std::size_t i = 0; i < layout_bindings.size(); ++i) {
    layout_bindings[i].binding = static_cast<std::uint32_t>(i);
    layout_bindings[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    layout_bindings[i].descriptorCount = 1;
    layout_bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  }
  VkDescriptorSetLayoutCreateInfo set_info{};
  set_info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
  set_info.bindingCount = static_cast<std::uint32_t>(layout_bindings.size());
  set_info.pBindings = layout_bindings.data();
  WINGMAN_VK_RETURN_IF_ERROR(
      vkCreateDescriptorSetLayout(device, &set_info, nullptr, &p->set_layout_));

  VkPushConstantRange range{};
  range.stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  range.offset = 0;
  range.size = push_constant_bytes;
  VkPipelineLayoutCreateInfo layout_info{};
  layout_info.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
  layout_info.setLayoutCount = 1;
  layout_info.pSetLayouts = &p->set_layout_;
  layout_info.pushConstantRangeCount = push_constant_bytes > 0 ? 1 : 0;
  layout_info.pPushConstantRanges = &range;
  WINGMAN_VK_RETURN_IF_ERROR(vkCreatePipelineLayout(device, &layout_info, nullptr, &p->layout_));

  VkShaderModuleCreateInfo module_info{};
  module_info.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
  module_info.codeSize = spirv.size() * sizeof(std::uint32_t);
  module_info.pCode = spirv.data();
  VkShaderModule module = VK_NULL_HANDLE;
  WINGMAN_VK_RETURN_IF_ERROR(vkCreateShaderModule(device, &module_info, nullptr, &module));

  VkComputePipelineCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO;
  info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  info.stage.module = module;
  info.stage.pName = "main";
  info.layout = p->layout_;
  const VkResult result =
      vkCreateComputePipelines(device, VK_NULL_HANDLE, 1, &info, nullptr, &p->pipeline_);
  vkDestroyShaderModule(device, module, nullptr);
  if (result != VK_SUCCESS) {
    p->pipeline_ = VK_NULL_HANDLE;
    return InternalError(
        Concat("vkCreateComputePipelines failed for ", p->name_, ": ", VkResultName(result)));
  }
  return p;
}

// ---------------------------------------------------------------- Recorder

Recorder::Recorder(const VulkanContext& context, const RecorderOptions& options)
    : context_(context), options_(options) {}

Recorder::~Recorder() {
  const VkDevice device = context_.device();
  if (fence_ != VK_NULL_HANDLE) vkDestroyFence(device, fence_, nullptr);
  if (query_pool_ != VK_NULL_HANDLE) vkDestroyQueryPool(device, query_pool_, nullptr);
  for (VkDescriptorPool pool : descriptor_pools_) vkDestroyDescriptorPool(device, pool, nullptr);
  if (command_pool_ != VK_NULL_HANDLE) vkDestroyCommandPool(device, command_pool_, nullptr);
}

Result<std::unique_ptr<Recorder>> Recorder::Create(const VulkanContext& context,
                                                   const RecorderOptions& options) {
  std::unique_ptr<Recorder> recorder(new Recorder(context, options));
  Status status = recorder->Init();
  if (!status.ok()) return status;
  return recorder;
}

Status Recorder::Init() {
  const VkDevice device = context_.device();
  if (Status s = context_.CreateCommandBuffer(&command_pool_, &command_buffer_, &fence_); !s.ok()) {
    return s;
  }

  timestamps_ =
      options_.timestamps && context_.timestamps_supported() && options_.max_timed_dispatches > 0;
  if (timestamps_) {
    VkQueryPoolCreateInfo query_info{};
    query_info.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
    query_info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    query_info.queryCount = 2 * static_cast<std::uint32_t>(options_.max_timed_dispatches);
    WINGMAN_VK_RETURN_IF_ERROR(vkCreateQueryPool(device, &query_info, nullptr, &query_pool_));
  }
  return OkStatus();
}

Status Recorder::Begin() {
  VkCommandBufferBeginInfo begin{};
  begin.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  WINGMAN_VK_RETURN_IF_ERROR(vkBeginCommandBuffer(command_buffer_, &begin));
  recording_ = true;
  if (timestamps_) {
    vkCmdResetQueryPool(command_buffer_, query_pool_, 0,
                        2 * static_cast<std::uint32_t>(options_.max_timed_dispatches));
  }
  return OkStatus();
}

std::size_t Recorder::SetKeyHash::operator()(const SetKey& key) const {
  std::size_t h = 1469598103934665603ull;
  for (std::uint64_t id : key.ids) h = (h ^ static_cast<std::size_t>(id)) * 1099511628211ull;
  return h;
}

// A new set of the pipeline's layout from the first pool with room, a new pool if none has.
Result<VkDescriptorSet> Recorder::AllocateSet(const ComputePipeline& pipeline,
                                              VkDescriptorPool* pool) {
  const VkDevice device = context_.device();
  const VkDescriptorSetLayout layout = pipeline.set_layout();
  VkDescriptorSetAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
  alloc.descriptorSetCount = 1;
  alloc.pSetLayouts = &layout;
  VkDescriptorSet set = VK_NULL_HANDLE;
  for (VkDescriptorPool p : descriptor_pools_) {
    alloc.descriptorPool = p;
    const VkResult r = vkAllocateDescriptorSets(device, &alloc, &set);
    if (r == VK_SUCCESS) {
      *pool = p;
      return set;
    }
    if (r != VK_ERROR_OUT_OF_POOL_MEMORY && r != VK_ERROR_FRAGMENTED_POOL) {
      WINGMAN_VK_RETURN_IF_ERROR(r);
    }
  }
  VkDescriptorPoolSize size{};
  size.type = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
  size.descriptorCount = kSetsPerPool * kMaxBindings;
  VkDescriptorPoolCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
  info.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
  info.maxSets = kSetsPerPool;
  info.poolSizeCount = 1;
  info.pPoolSizes = &size;
  VkDescriptorPool created = VK_NULL_HANDLE;
  WINGMAN_VK_RETURN_IF_ERROR(vkCreateDescriptorPool(device, &info, nullptr, &created));
  descriptor_pools_.push_back(created);
  alloc.descriptorPool = created;
  WINGMAN_VK_RETURN_IF_ERROR(vkAllocateDescriptorSets(device, &alloc, &set));
  *pool = created;
  return set;
}

// Frees the least recently used sets that the recording under way does not bind until the
// cache is below its bound (sets of destroyed buffers are never looked up again: they age out).
void Recorder::EvictSets() {
  const std::size_t bound = static_cast<std::size_t>(std::max(1, options_.max_cached_sets));
  if (sets_.size() < bound) return;
  std::vector<std::pair<std::uint64_t, const SetKey*>> by_age;
  for (const auto& [key, cached] : sets_) {
    if (cached.last_used < recording_number_) by_age.push_back({cached.last_used, &key});
  }
  std::sort(by_age.begin(), by_age.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  // Down to three quarters of the bound, so that eviction is not paid on every new set.
  const std::size_t target = bound - bound / 4;
  std::vector<SetKey> evict;
  for (const auto& [age, key] : by_age) {
    if (sets_.size() - evict.size() <= target) break;
    evict.push_back(*key);
  }
  for (const SetKey& key : evict) {
    const auto it = sets_.find(key);
    vkFreeDescriptorSets(context_.device(), it->second.pool, 1, &it->second.set);
    sets_.erase(it);
  }
}

Result<VkDescriptorSet> Recorder::SetFor(const ComputePipeline& pipeline,
                                         Span<const Buffer* const> buffers) {
  SetKey key;
  key.ids.reserve(buffers.size() + 1);
  key.ids.push_back(pipeline.id());
  for (const Buffer* b : buffers) key.ids.push_back(b->id());
  if (const auto it = sets_.find(key); it != sets_.end()) {
    it->second.last_used = recording_number_;
    return it->second.set;
  }
  EvictSets();
  CachedSet cached;
  Result<VkDescriptorSet> set = AllocateSet(pipeline, &cached.pool);
  if (!set.ok()) return set.status();
  cached.set = *set;
  cached.last_used = recording_number_;
  ++sets_allocated_;

  std::vector<VkDescriptorBufferInfo> infos(buffers.size());
  std::vector<VkWriteDescriptorSet> writes(buffers.size());
  for (std::size_t i = 0; i < buffers.size(); ++i) {
    infos[i].buffer = buffers[i]->handle();
    infos[i].offset = 0;
    infos[i].range = VK_WHOLE_SIZE;
    writes[i].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    writes[i].dstSet = cached.set;
    writes[i].dstBinding = static_cast<std::uint32_t>(i);
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[i].pBufferInfo = &infos[i];
  }
  vkUpdateDescriptorSets(context_.device(), static_cast<std::uint32_t>(writes.size()),
                         writes.data(), 0, nullptr);
  sets_.emplace(std::move(key), cached);
  return cached.set;
}

Status Recorder::Dispatch(const ComputePipeline& pipeline, Span<const Buffer* const> buffers,
                          Span<const std::uint8_t> push_constants, std::uint32_t groups_x,
                          std::uint32_t groups_y, std::uint32_t groups_z, std::string label) {
  // Validate everything before recording anything.
  if (buffers.size() != pipeline.bindings().size()) {
    return InvalidArgumentError(Concat(pipeline.name(), ": ", buffers.size(), " buffers for ",
                                       pipeline.bindings().size(), " bindings"));
  }
  for (std::size_t i = 0; i < buffers.size(); ++i) {
    if (buffers[i] == nullptr || buffers[i]->handle() == VK_NULL_HANDLE) {
      return InvalidArgumentError(Concat(pipeline.name(), ": binding ", i, " has no buffer"));
    }
  }
  if (push_constants.size() != pipeline.push_constant_bytes()) {
    return InvalidArgumentError(Concat(pipeline.name(), ": ", push_constants.size(),
                                       " push-constant bytes, the pipeline takes ",
                                       pipeline.push_constant_bytes()));
  }
  const std::uint32_t* max_groups = context_.limits().maxComputeWorkGroupCount;
  if (groups_x > max_groups[0] || groups_y > max_groups[1] || groups_z > max_groups[2]) {
    return InvalidArgumentError(Concat(pipeline.name(), ": ", groups_x, "x", groups_y, "x",
                                       groups_z,
                                       " workgroups exceed the device's maxComputeWorkGroupCount ",
                                       max_groups[0], "x", max_groups[1], "x", max_groups[2]));
  }
  if (groups_x == 0 || groups_y == 0 || groups_z == 0) return OkStatus();  // nothing to do

  if (!recording_) {
    Status status = Begin();
    if (!status.ok()) return status;
  }
  Result<VkDescriptorSet> set = SetFor(pipeline, buffers);
  if (!set.ok()) return set.status();

  // Hazards against the dispatches since the last barrier.
  bool need_barrier = false;
  for (std::size_t i = 0; i < buffers.size() && !need_barrier; ++i) {
    const VkBuffer b = buffers[i]->handle();
    const bool writes_it = pipeline.bindings()[i] != Access::kRead;
    if (written_since_barrier_.count(b) > 0) need_barrier = true;            // RAW, WAW
    if (writes_it && read_since_barrier_.count(b) > 0) need_barrier = true;  // WAR
  }
  if (need_barrier) {
    VkMemoryBarrier barrier{};
    barrier.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
    barrier.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT;
    barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
    vkCmdPipelineBarrier(command_buffer_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                         VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &barrier, 0, nullptr, 0,
                         nullptr);
    ++barriers_;
    written_since_barrier_.clear();
    read_since_barrier_.clear();
  }
  for (std::size_t i = 0; i < buffers.size(); ++i) {
    const VkBuffer b = buffers[i]->handle();
    if (pipeline.bindings()[i] != Access::kWrite) read_since_barrier_.insert(b);
    if (pipeline.bindings()[i] != Access::kRead) written_since_barrier_.insert(b);
  }

  const bool timed = timestamps_ && dispatches_ < options_.max_timed_dispatches;
  const std::uint32_t query = 2 * static_cast<std::uint32_t>(dispatches_);
  if (timed) {
    vkCmdWriteTimestamp(command_buffer_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, query_pool_, query);
  }
  vkCmdBindPipeline(command_buffer_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.pipeline());
  vkCmdBindDescriptorSets(command_buffer_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout(), 0, 1,
                          &*set, 0, nullptr);
  if (!push_constants.empty()) {
    vkCmdPushConstants(command_buffer_, pipeline.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0,
                       static_cast<std::uint32_t>(push_constants.size()), push_constants.data());
  }
  vkCmdDispatch(command_buffer_, groups_x, groups_y, groups_z);
  if (timed) {
    vkCmdWriteTimestamp(command_buffer_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, query_pool_,
                        query + 1);
  }
  labels_.push_back(label.empty() ? pipeline.name() : std::move(label));
  ++dispatches_;
  return OkStatus();
}

void Recorder::ResetRecording() {
  const VkDevice device = context_.device();
  vkResetCommandPool(device, command_pool_, 0);
  ++recording_number_;  // the cached sets stay
  recording_ = false;
  last_dispatches_ = dispatches_;
  last_barriers_ = barriers_;
  dispatches_ = 0;
  barriers_ = 0;
  labels_.clear();
  written_since_barrier_.clear();
  read_since_barrier_.clear();
}

Status Recorder::Submit() {
  timings_.clear();
  if (!recording_) {
    ResetRecording();
    return OkStatus();
  }
  // Make the shaders' writes visible to the host once the fence signals.
  VkMemoryBarrier to_host{};
  to_host.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
  to_host.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
  to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(command_buffer_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0, nullptr);

  const VkDevice device = context_.device();
  Status status = VkCallStatus(vkEndCommandBuffer(command_buffer_), "vkEndCommandBuffer");
  if (status.ok()) status = context_.SubmitAndWait(command_buffer_, fence_);

  if (status.ok() && timestamps_) {
    const int timed = std::min(dispatches_, options_.max_timed_dispatches);
    std::vector<std::uint64_t> ticks(2 * static_cast<std::size_t>(timed));
    status =
        VkCallStatus(vkGetQueryPoolResults(
                         device, query_pool_, 0, static_cast<std::uint32_t>(ticks.size()),
                         ticks.size() * sizeof(std::uint64_t), ticks.data(), sizeof(std::uint64_t),
                         VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
                     "vkGetQueryPoolResults");
    if (status.ok()) {
      const double ns_per_tick = context_.timestamp_period_ns();
      for (int i = 0; i < timed; ++i) {
        const std::uint64_t d =
            ticks[2 * i + 1] >= ticks[2 * i] ? ticks[2 * i + 1] - ticks[2 * i] : 0;
        timings_.push_back({labels_[i], static_cast<double>(d) * ns_per_tick * 1e-6});
      }
    }
  }
  ResetRecording();
  return status;
}

}  // namespace wingman::kernels::vulkan
