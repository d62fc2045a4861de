#include "vqm/gpu/compute.hpp"

#include <algorithm>
#include <string>

namespace vqm::gpu {

Result<ComputeLayout> ComputeLayout::create(const Context& context,
                                            std::span<const VkDescriptorType> bindings,
                                            std::uint32_t pushConstantBytes) {
    if (pushConstantBytes > context.limits().maxPushConstantsSize || pushConstantBytes % 4 != 0)
        return makeError(Errc::invalid_argument,
                         "push constants of " + std::to_string(pushConstantBytes) +
                             " bytes: must be a multiple of 4 and at most " +
                             std::to_string(context.limits().maxPushConstantsSize));
    const VkDevice device = context.device();
    ComputeLayout l;
    l.bindings_.assign(bindings.begin(), bindings.end());
    l.pushBytes_ = pushConstantBytes;

    std::vector<VkDescriptorSetLayoutBinding> b(bindings.size());
    for (std::size_t i = 0; i < bindings.size(); ++i) {
        b[i].binding = static_cast<std::uint32_t>(i);
        b[i].descriptorType = bindings[i];
        b[i].descriptorCount = 1;
        b[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    }
    VkDescriptorSetLayoutCreateInfo setInfo{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    setInfo.bindingCount = static_cast<std::uint32_t>(b.size());
    setInfo.pBindings = b.data();
    VkDescriptorSetLayout setLayout = VK_NULL_HANDLE;
    if (auto s = check(vkCreateDescriptorSetLayout(device, &setInfo, nullptr, &setLayout),
                       "vkCreateDescriptorSetLayout");
        !s)
        return s.error();
    l.setLayout_ = UniqueDescriptorSetLayout(device, setLayout);

    VkPushConstantRange push{VK_SHADER_STAGE_COMPUTE_BIT, 0, pushConstantBytes};
    VkPipelineLayoutCreateInfo info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    info.setLayoutCount = 1;
    info.pSetLayouts = &setLayout;
    info.pushConstantRangeCount = pushConstantBytes != 0 ? 1 : 0;
    info.pPushConstantRanges = &push;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    if (auto s = check(vkCreatePipelineLayout(device, &info, nullptr, &layout),
                       "vkCreatePipelineLayout");
        !s)
        return s.error();
    l.layout_ = UniquePipelineLayout(device, layout);
    return l;
}

void ComputeLayout::push(VkCommandBuffer cb, const void* data, std::uint32_t bytes) const {
    vkCmdPushConstants(cb, layout_.get(), VK_SHADER_STAGE_COMPUTE_BIT, 0, bytes, data);
}

Result<ComputePipeline> ComputePipeline::create(const Context& context, const ComputeLayout& layout,
                                                std::span<const std::uint32_t> spirv,
                                                std::span<const SpecConstant> constants,
                                                const char* entry) {
    if (spirv.empty()) return makeError(Errc::invalid_argument, "empty SPIR-V module");
    countCreation();
    const VkDevice device = context.device();

    // Constant 0 is the workgroup size by convention; the caller's value wins.
    std::vector<SpecConstant> all(constants.begin(), constants.end());
    if (std::none_of(all.begin(), all.end(), [](const SpecConstant& c) { return c.id == 0; }))
        all.push_back({0, context.workgroupSize()});
    std::vector<VkSpecializationMapEntry> entries(all.size());
    std::vector<std::uint32_t> values(all.size());
    ComputePipeline p;
    for (std::size_t i = 0; i < all.size(); ++i) {
        entries[i] = {all[i].id, static_cast<std::uint32_t>(i * sizeof(std::uint32_t)),
                      sizeof(std::uint32_t)};
        values[i] = all[i].value;
        if (all[i].id == 0) p.workgroupSize_ = all[i].value;
    }
    VkSpecializationInfo spec{};
    spec.mapEntryCount = static_cast<std::uint32_t>(entries.size());
    spec.pMapEntries = entries.data();
    spec.dataSize = values.size() * sizeof(std::uint32_t);
    spec.pData = values.data();

    VkShaderModuleCreateInfo moduleInfo{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    moduleInfo.codeSize = spirv.size_bytes();
    moduleInfo.pCode = spirv.data();
    VkShaderModule module = VK_NULL_HANDLE;
    if (auto s = check(vkCreateShaderModule(device, &moduleInfo, nullptr, &module),
                       "vkCreateShaderModule");
        !s)
        return s.error();
    // The module is only needed while the pipeline is created.
    const UniqueShaderModule ownedModule(device, module);

    VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    info.stage.module = module;
    info.stage.pName = entry;
    info.stage.pSpecializationInfo = &spec;
    info.layout = layout.layout();
    VkPipeline pipeline = VK_NULL_HANDLE;
    if (auto s = check(
            vkCreateComputePipelines(device, context.pipelineCache(), 1, &info, nullptr, &pipeline),
            "vkCreateComputePipelines");
        !s)
        return s.error();
    p.pipeline_ = UniquePipeline(device, pipeline);
    return p;
}

void ComputePipeline::bind(VkCommandBuffer cb, const ComputeLayout& layout,
                           VkDescriptorSet set) const {
    vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_.get());
    vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_COMPUTE, layout.layout(), 0, 1, &set, 0,
                            nullptr);
}

Result<DescriptorSets> DescriptorSets::create(const Context& context, const ComputeLayout& layout,
                                              std::uint32_t count) {
    if (count == 0) return makeError(Errc::invalid_argument, "a pool of 0 descriptor sets");
    countCreation();
    const VkDevice device = context.device();
    DescriptorSets d;
    d.types_ = layout.bindings();
    std::vector<VkDescriptorPoolSize> sizes;
    for (VkDescriptorType t : d.types_) {
        auto it = std::find_if(sizes.begin(), sizes.end(),
                               [t](const VkDescriptorPoolSize& s) { return s.type == t; });
        if (it == sizes.end())
            sizes.push_back({t, count});
        else
            it->descriptorCount += count;
    }
    VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    info.maxSets = count;
    info.poolSizeCount = static_cast<std::uint32_t>(sizes.size());
    info.pPoolSizes = sizes.data();
    VkDescriptorPool pool = VK_NULL_HANDLE;
    if (auto s =
            check(vkCreateDescriptorPool(device, &info, nullptr, &pool), "vkCreateDescriptorPool");
        !s)
        return s.error();
    d.pool_ = UniqueDescriptorPool(device, pool);

    std::vector<VkDescriptorSetLayout> layouts(count, layout.setLayout());
    VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    alloc.descriptorPool = pool;
    alloc.descriptorSetCount = count;
    alloc.pSetLayouts = layouts.data();
    d.sets_.resize(count);
    if (auto s = check(vkAllocateDescriptorSets(device, &alloc, d.sets_.data()),
                       "vkAllocateDescriptorSets");
        !s)
        return s.error();
    return d;
}

void DescriptorSets::write(std::size_t set, std::span<const BufferBinding> bindings) const {
    const std::size_t n = std::min(bindings.size(), types_.size());
    std::vector<VkDescriptorBufferInfo> infos(n);
    std::vector<VkWriteDescriptorSet> writes(n);
    for (std::size_t i = 0; i < n; ++i) {
        infos[i] = {bindings[i].buffer, bindings[i].offset, bindings[i].range};
        writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
        writes[i].dstSet = sets_[set];
        writes[i].dstBinding = static_cast<std::uint32_t>(i);
        writes[i].descriptorCount = 1;
        writes[i].descriptorType = types_[i];
        writes[i].pBufferInfo = &infos[i];
    }
    vkUpdateDescriptorSets(pool_.parent(), static_cast<std::uint32_t>(n), writes.data(), 0,
                           nullptr);
}

Result<Submission> Submission::create(const Context& context) {
    countCreation();
    const VkDevice device = context.device();
    Submission s;
    s.queue_ = context.queue();
    s.timeoutNs_ = context.options().fenceTimeoutNs;
    VkCommandPoolCreateInfo poolInfo{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    poolInfo.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
    poolInfo.queueFamilyIndex = context.queueFamily();
    VkCommandPool pool = VK_NULL_HANDLE;
    if (auto st =
            check(vkCreateCommandPool(device, &poolInfo, nullptr, &pool), "vkCreateCommandPool");
        !st)
        return st.error();
    s.pool_ = UniqueCommandPool(device, pool);
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = pool;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    if (auto st =
            check(vkAllocateCommandBuffers(device, &alloc, &s.cb_), "vkAllocateCommandBuffers");
        !st)
        return st.error();
    VkFenceCreateInfo fenceInfo{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VkFence fence = VK_NULL_HANDLE;
    if (auto st = check(vkCreateFence(device, &fenceInfo, nullptr, &fence), "vkCreateFence"); !st)
        return st.error();
    s.fence_ = UniqueFence(device, fence);
    return s;
}

Submission::Submission(Submission&& o) noexcept {
    *this = std::move(o);
}
Submission& Submission::operator=(Submission&& o) noexcept {
    if (this != &o) {
        waitQuietly();
        fence_.reset();
        pool_ = std::move(o.pool_);
        fence_ = std::move(o.fence_);
        cb_ = std::exchange(o.cb_, VK_NULL_HANDLE);
        queue_ = std::exchange(o.queue_, VK_NULL_HANDLE);
        timeoutNs_ = std::exchange(o.timeoutNs_, 0);
        pending_ = std::exchange(o.pending_, false);
        recording_ = std::exchange(o.recording_, false);
    }
    return *this;
}
Submission::~Submission() {
    waitQuietly();
}

void Submission::waitQuietly() noexcept {
    // Destroying a command buffer the device still executes is undefined: wait, however long.
    if (pending_ && fence_) {
        const VkFence f = fence_.get();
        vkWaitForFences(fence_.parent(), 1, &f, VK_TRUE, UINT64_MAX);
    }
    pending_ = false;
}

Result<VkCommandBuffer> Submission::begin() {
    if (auto s = wait(); !s) return s.error();
    const VkDevice device = pool_.parent();
    if (auto s = check(vkResetCommandPool(device, pool_.get(), 0), "vkResetCommandPool"); !s)
        return s.error();
    VkCommandBufferBeginInfo info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    if (auto s = check(vkBeginCommandBuffer(cb_, &info), "vkBeginCommandBuffer"); !s)
        return s.error();
    recording_ = true;
    return cb_;
}

Status Submission::submit() {
    if (!recording_)
        return makeError(Errc::invalid_argument, "Submission::submit() without begin()");
    if (queue_ == VK_NULL_HANDLE) {
        recording_ = false;
        (void)vkEndCommandBuffer(cb_);
        return makeError(Errc::invalid_argument,
                         "the context has no queue (adopted without one): a blocking run needs "
                         "one; record into the caller's command buffer instead");
    }
    recording_ = false;
    if (auto s = check(vkEndCommandBuffer(cb_), "vkEndCommandBuffer"); !s) return s;
    const VkDevice device = pool_.parent();
    const VkFence f = fence_.get();
    if (auto s = check(vkResetFences(device, 1, &f), "vkResetFences"); !s) return s;
    VkSubmitInfo info{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    info.commandBufferCount = 1;
    info.pCommandBuffers = &cb_;
    if (auto s = check(vkQueueSubmit(queue_, 1, &info, f), "vkQueueSubmit"); !s) return s;
    pending_ = true;
    return {};
}

Status Submission::wait() {
    if (!pending_) return {};
    const VkFence f = fence_.get();
    const VkResult r = vkWaitForFences(fence_.parent(), 1, &f, VK_TRUE, timeoutNs_);
    if (r == VK_TIMEOUT)
        return makeError(Errc::device, "vkWaitForFences timed out after " +
                                           std::to_string(timeoutNs_ / 1000000) +
                                           " ms: the device did not finish the submission");
    if (auto s = check(r, "vkWaitForFences"); !s) return s;
    pending_ = false;
    return {};
}

Result<TimestampQueries> TimestampQueries::create(const Context& context, std::uint32_t count) {
    TimestampQueries t;
    const std::uint32_t bits = context.timestampValidBits();
    if (bits == 0 || count == 0) return t;
    countCreation();
    t.periodNs_ = context.limits().timestampPeriod;
    t.mask_ = bits >= 64 ? ~std::uint64_t(0) : ((std::uint64_t(1) << bits) - 1);
    VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    info.queryCount = count;
    VkQueryPool pool = VK_NULL_HANDLE;
    if (auto s =
            check(vkCreateQueryPool(context.device(), &info, nullptr, &pool), "vkCreateQueryPool");
        !s)
        return s.error();
    t.pool_ = UniqueQueryPool(context.device(), pool);
    return t;
}

void TimestampQueries::reset(VkCommandBuffer cb, std::uint32_t first, std::uint32_t count) const {
    if (pool_) vkCmdResetQueryPool(cb, pool_.get(), first, count);
}

void TimestampQueries::write(VkCommandBuffer cb, VkPipelineStageFlagBits stage,
                             std::uint32_t query) const {
    if (pool_) vkCmdWriteTimestamp(cb, stage, pool_.get(), query);
}

Result<double> TimestampQueries::elapsedSeconds(std::uint32_t begin, std::uint32_t end) const {
    if (!pool_) return makeError(Errc::unsupported, "the queue cannot write timestamps");
    std::uint64_t t[2] = {};
    for (int i = 0; i < 2; ++i) {
        const std::uint32_t q = i == 0 ? begin : end;
        if (auto s =
                check(vkGetQueryPoolResults(pool_.parent(), pool_.get(), q, 1,
                                            sizeof(std::uint64_t), &t[i], sizeof(std::uint64_t),
                                            VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
                      "vkGetQueryPoolResults");
            !s)
            return s.error();
    }
    const std::uint64_t ticks =
        ((t[1] & mask_) - (t[0] & mask_)) & mask_;  // wraps like the counter
    return static_cast<double>(ticks) * periodNs_ * 1e-9;
}

void memoryBarrier(VkCommandBuffer cb, VkPipelineStageFlags srcStage, VkAccessFlags srcAccess,
                   VkPipelineStageFlags dstStage, VkAccessFlags dstAccess) {
    VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    b.srcAccessMask = srcAccess;
    b.dstAccessMask = dstAccess;
    vkCmdPipelineBarrier(cb, srcStage, dstStage, 0, 1, &b, 0, nullptr, 0, nullptr);
}

}  // namespace vqm::gpu
