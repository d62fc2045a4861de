// The building blocks of a GPU job: a pipeline layout of N buffer bindings plus push constants, a
// compute pipeline from embedded SPIR-V with specialization constants, descriptor sets, a
// reusable command buffer with its fence, and timestamp queries.
//
// A job typically keeps, in its Context::jobState():
//   ComputeLayout layout = ComputeLayout::create(ctx, {storage, storage, ...}, sizeof(Push));
//   ComputePipeline pipe = ComputePipeline::create(ctx, layout, spirv, {{1, variant}, ...});
//   DescriptorSets sets  = DescriptorSets::create(ctx, layout, slots);
//   Submission sub       = Submission::create(ctx);
// and per batch:
//   sets.write(0, {{params.handle()}, {points.handle()}});
//   VkCommandBuffer cb = sub.begin().value();
//   pipe.bind(cb, layout, sets[0]); layout.push(cb, push);
//   vkCmdDispatch(cb, groupCount(n, ctx.workgroupSize()), 1, 1);
//   sub.submit(); sub.wait();
// Convention: specialization constant 0 is the workgroup size (layout(local_size_x_id = 0));
// ComputePipeline::create sets it to Context::workgroupSize() unless the caller gives it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <vector>

#include "vqm/gpu/context.hpp"
#include "vqm/gpu/vk.hpp"
#include "vqm/result.hpp"

namespace vqm::gpu {

// Descriptor set 0 with bindings 0..N-1 of the given types (compute stage), and one push-constant
// range [0, pushConstantBytes) (0: none; at most the device's maxPushConstantsSize).
class ComputeLayout {
  public:
    static Result<ComputeLayout> create(const Context& context,
                                        std::span<const VkDescriptorType> bindings,
                                        std::uint32_t pushConstantBytes);
    static Result<ComputeLayout> create(const Context& context,
                                        std::initializer_list<VkDescriptorType> bindings,
                                        std::uint32_t pushConstantBytes) {
        return create(context, std::span<const VkDescriptorType>(bindings.begin(), bindings.size()),
                      pushConstantBytes);
    }

    VkDescriptorSetLayout setLayout() const noexcept { return setLayout_.get(); }
    VkPipelineLayout layout() const noexcept { return layout_.get(); }
    const std::vector<VkDescriptorType>& bindings() const noexcept { return bindings_; }
    std::uint32_t pushConstantBytes() const noexcept { return pushBytes_; }

    // vkCmdPushConstants of `bytes` at offset 0 (bytes <= pushConstantBytes()).
    void push(VkCommandBuffer cb, const void* data, std::uint32_t bytes) const;
    template <typename T>
    void push(VkCommandBuffer cb, const T& data) const {
        push(cb, &data, static_cast<std::uint32_t>(sizeof(T)));
    }

  private:
    UniqueDescriptorSetLayout setLayout_;
    UniquePipelineLayout layout_;
    std::vector<VkDescriptorType> bindings_;
    std::uint32_t pushBytes_ = 0;
};

// One 32-bit specialization constant (uint, int, bool as 0/1, or float bits).
struct SpecConstant {
    std::uint32_t id = 0;
    std::uint32_t value = 0;
};

class ComputePipeline {
  public:
    // Builds the pipeline through the context's pipeline cache. `spirv` is the embedded module
    // (host/gpu/src/shaders.hpp); constant 0 defaults to context.workgroupSize().
    static Result<ComputePipeline> create(const Context& context, const ComputeLayout& layout,
                                          std::span<const std::uint32_t> spirv,
                                          std::span<const SpecConstant> constants,
                                          const char* entry = "main");

    VkPipeline handle() const noexcept { return pipeline_.get(); }
    std::uint32_t workgroupSize() const noexcept { return workgroupSize_; }
    // Binds the pipeline and descriptor set 0.
    void bind(VkCommandBuffer cb, const ComputeLayout& layout, VkDescriptorSet set) const;

  private:
    UniquePipeline pipeline_;
    std::uint32_t workgroupSize_ = 0;
};

// A buffer range for one binding. Offsets must respect minStorageBufferOffsetAlignment (or
// minUniformBufferOffsetAlignment), and range must not exceed maxStorageBufferRange.
struct BufferBinding {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceSize offset = 0;
    VkDeviceSize range = VK_WHOLE_SIZE;
};

// `count` descriptor sets of one layout, from a pool of their own; freed together.
class DescriptorSets {
  public:
    static Result<DescriptorSets> create(const Context& context, const ComputeLayout& layout,
                                         std::uint32_t count);

    VkDescriptorSet operator[](std::size_t i) const { return sets_[i]; }
    std::size_t size() const noexcept { return sets_.size(); }
    // Points binding k of set `set` at bindings[k], with the layout's descriptor types. Only
    // while no submission using the set is pending.
    void write(std::size_t set, std::span<const BufferBinding> bindings) const;
    void write(std::size_t set, std::initializer_list<BufferBinding> bindings) const {
        write(set, std::span<const BufferBinding>(bindings.begin(), bindings.size()));
    }

  private:
    UniqueDescriptorPool pool_;
    std::vector<VkDescriptorSet> sets_;
    std::vector<VkDescriptorType> types_;
};

// A command buffer (with a pool of its own) and a fence, recorded and submitted over and over.
class Submission {
  public:
    static Result<Submission> create(const Context& context);

    Submission() = default;
    Submission(Submission&&) noexcept;
    Submission& operator=(Submission&&) noexcept;
    ~Submission();  // waits for a pending submission first (errors ignored)

    // Waits for the previous submission, resets the command buffer and begins recording.
    Result<VkCommandBuffer> begin();
    // Ends recording and submits to the context's queue, signalling the fence;
    // Errc::invalid_argument on a context adopted without a queue.
    Status submit();
    // Waits for the fence (the context's fenceTimeoutNs; a timeout is Errc::device). No-op when
    // nothing is pending.
    Status wait();
    bool pending() const noexcept { return pending_; }

  private:
    void waitQuietly() noexcept;

    UniqueCommandPool pool_;
    UniqueFence fence_;
    VkCommandBuffer cb_ = VK_NULL_HANDLE;  // freed with the pool
    VkQueue queue_ = VK_NULL_HANDLE;
    std::uint64_t timeoutNs_ = 0;
    bool pending_ = false;
    bool recording_ = false;
};

// Timestamp queries: GPU time between two points of a command buffer.
class TimestampQueries {
  public:
    // Returns an empty (unsupported()) object when the queue cannot write timestamps.
    static Result<TimestampQueries> create(const Context& context, std::uint32_t count);

    bool supported() const noexcept { return static_cast<bool>(pool_); }
    // Record before writing queries [first, first + count) in a command buffer.
    void reset(VkCommandBuffer cb, std::uint32_t first, std::uint32_t count) const;
    void write(VkCommandBuffer cb, VkPipelineStageFlagBits stage, std::uint32_t query) const;
    // Seconds between queries `begin` and `end`, once the submission that wrote them completed.
    Result<double> elapsedSeconds(std::uint32_t begin, std::uint32_t end) const;

  private:
    UniqueQueryPool pool_;
    double periodNs_ = 1.0;
    std::uint64_t mask_ = ~std::uint64_t(0);
};

// A global memory barrier: writes by `srcStage`/`srcAccess` made visible to `dstStage`/`dstAccess`.
void memoryBarrier(VkCommandBuffer cb, VkPipelineStageFlags srcStage, VkAccessFlags srcAccess,
                   VkPipelineStageFlags dstStage, VkAccessFlags dstAccess);

// Workgroups that cover `count` invocations at `workgroupSize` each.
constexpr std::uint64_t groupCount(std::uint64_t count, std::uint32_t workgroupSize) {
    return (count + workgroupSize - 1) / workgroupSize;
}

}  // namespace vqm::gpu
