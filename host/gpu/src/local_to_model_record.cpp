// LocalToModelRecorder: local to model space recorded into the caller's command buffer, the
// locals of each frame packed into a ring, the model transforms composed in the caller's buffer
// by the levels of local_to_model.comp (recorded by the function the blocking run uses).
#include <algorithm>
#include <cstring>
#include <numeric>
#include <optional>
#include <string>

#include "local_to_model_shader.hpp"
#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/local_to_model.hpp"
#include "vqm/std430.hpp"

namespace vqm::gpu {

namespace lms = local_to_model_shader;

struct LocalToModelRecorder::Impl {
    const Context* ctx = nullptr;
    LocalToModelRecorderOptions options;
    std::size_t joints = 0;
    std::vector<std::uint32_t> levelStart;
    ComputeLayout layout;
    std::optional<ComputePipeline> pipe;
    Buffer parents, order;             // the hierarchy, written once
    Buffer ring;                       // framesInFlight slots of maxInstances x joints locals
    std::vector<DescriptorSets> sets;  // per slot: one set per chunk
    VkDeviceSize slotBytes = 0;
    std::size_t perChunk = 0;  // whole instances a binding holds, at aligned offsets

    Status check(VkCommandBuffer cb, std::span<const VQM> locals, std::size_t instances,
                 const BufferBinding& models) const;
    void writeSets(std::size_t slot, std::size_t instances, const BufferBinding& models) const;
};

namespace {

Error invalid(const std::string& why) {
    return makeError(Errc::invalid_argument, "LocalToModelRecorder: " + why);
}

// Host-visible memory the shaders read directly (shared on unified memory, else upload).
Result<Buffer> hostBuffer(const Context& ctx, VkDeviceSize bytes, VkBufferUsageFlags usage) {
    return Buffer::create(ctx, std::max<VkDeviceSize>(16, bytes), usage,
                          ctx.directMemory() ? MemoryUse::shared : MemoryUse::upload);
}

// Instances a chunk holds: within one binding, a whole number of the offset alignment.
std::size_t instancesPerChunk(const Context& ctx, VkDeviceSize instanceBytes) {
    const VkDeviceSize align =
        std::max<VkDeviceSize>(1, ctx.limits().minStorageBufferOffsetAlignment);
    const VkDeviceSize step = align / std::gcd(align, instanceBytes);
    VkDeviceSize n = ctx.maxBindingBytes() / instanceBytes;
    if (n >= step)
        n -= n % step;
    else if (n > 0)
        n = 0;  // one chunk would not keep the next one's offset aligned
    return static_cast<std::size_t>(n);
}

}  // namespace

Status LocalToModelRecorder::Impl::check(VkCommandBuffer cb, std::span<const VQM> locals,
                                         std::size_t instances, const BufferBinding& models) const {
    if (cb == VK_NULL_HANDLE) return invalid("null command buffer");
    if (instances > options.maxInstances)
        return invalid(std::to_string(instances) + " instances, the ring was made for " +
                       std::to_string(options.maxInstances));
    if (locals.size() != instances * joints)
        return makeError(Errc::size_mismatch,
                         "LocalToModelRecorder: " + std::to_string(locals.size()) +
                             " locals, expected " + std::to_string(instances * joints));
    if (instances == 0) return {};
    if (models.buffer == VK_NULL_HANDLE) return invalid("null models buffer");
    const VkDeviceSize align =
        std::max<VkDeviceSize>(1, ctx->limits().minStorageBufferOffsetAlignment);
    if (models.offset % align != 0)
        return invalid("models offset " + std::to_string(models.offset) +
                       " is not a multiple of minStorageBufferOffsetAlignment " +
                       std::to_string(align));
    const VkDeviceSize bytes = locals.size() * sizeof(VQMStd430);
    if (models.range != VK_WHOLE_SIZE && models.range < bytes)
        return invalid("a models range of " + std::to_string(models.range) + " bytes, " +
                       std::to_string(bytes) + " needed");
    return {};
}

void LocalToModelRecorder::Impl::writeSets(std::size_t slot, std::size_t instances,
                                           const BufferBinding& models) const {
    const VkDeviceSize instanceBytes = joints * sizeof(VQMStd430);
    for (std::size_t c = 0; c * perChunk < instances; ++c) {
        const std::size_t n = std::min(perChunk, instances - c * perChunk);
        const BufferBinding a{models.buffer, models.offset + c * perChunk * instanceBytes,
                              n * instanceBytes};
        // Binding 1 is unused by the levels mode: the chunk's own range, as in local_to_model.cpp.
        sets[slot].write(
            c, {a, a, {parents.handle(), 0, VK_WHOLE_SIZE}, {order.handle(), 0, VK_WHOLE_SIZE}});
    }
}

Result<LocalToModelRecorder> LocalToModelRecorder::create(
    Context& context, std::span<const std::int32_t> parents,
    const LocalToModelRecorderOptions& options) {
    if (options.ring.framesInFlight == 0) return invalid("a ring of 0 frames");
    auto lv = analyzeHierarchy(parents);
    if (!lv) return lv.error();
    auto impl = std::make_unique<Impl>();
    impl->ctx = &context;
    impl->options = options;
    impl->joints = parents.size();
    impl->levelStart = lv->levelStart;
    const VkDeviceSize instanceBytes = std::max<std::size_t>(1, impl->joints) * sizeof(VQMStd430);
    impl->perChunk = instancesPerChunk(context, instanceBytes);
    if (impl->perChunk == 0)
        return makeError(Errc::unsupported, "one instance of " + std::to_string(impl->joints) +
                                                " joints does not fit one storage binding");
    auto layout = lms::createLayout(context);
    if (!layout) return layout.error();
    impl->layout = std::move(*layout);
    auto pipe = lms::createPipeline(context, impl->layout, lms::kModeLevels);
    if (!pipe) return pipe.error();
    impl->pipe.emplace(std::move(*pipe));
    constexpr VkBufferUsageFlags kStorage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    auto p = hostBuffer(context, parents.size_bytes(), kStorage);
    auto o = hostBuffer(context, lv->order.size() * sizeof(std::uint32_t), kStorage);
    if (!p) return p.error();
    if (!o) return o.error();
    if (!parents.empty()) std::memcpy(p->mapped(), parents.data(), parents.size_bytes());
    if (!lv->order.empty()) std::memcpy(o->mapped(), lv->order.data(), lv->order.size() * 4);
    if (auto s = p->flush(0, VK_WHOLE_SIZE); !s) return s.error();
    if (auto s = o->flush(0, VK_WHOLE_SIZE); !s) return s.error();
    impl->parents = std::move(*p);
    impl->order = std::move(*o);
    impl->slotBytes = options.maxInstances * instanceBytes;
    auto ring = hostBuffer(context, options.ring.framesInFlight * impl->slotBytes,
                           VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
    if (!ring) return ring.error();
    impl->ring = std::move(*ring);
    const std::size_t chunks =
        std::max<std::size_t>(1, (options.maxInstances + impl->perChunk - 1) / impl->perChunk);
    for (std::uint32_t i = 0; i < options.ring.framesInFlight; ++i) {
        auto sets =
            DescriptorSets::create(context, impl->layout, static_cast<std::uint32_t>(chunks));
        if (!sets) return sets.error();
        impl->sets.push_back(std::move(*sets));
    }
    return LocalToModelRecorder(std::move(impl));
}

Status LocalToModelRecorder::record(VkCommandBuffer cb, std::uint64_t frame,
                                    std::span<const VQM> locals, std::size_t instances,
                                    const BufferBinding& models) {
    Impl& m = *impl_;
    if (auto s = m.check(cb, locals, instances, models); !s) return s;
    if (instances == 0) return {};
    const auto slot = static_cast<std::size_t>(frame % m.options.ring.framesInFlight);
    const VkDeviceSize at = slot * m.slotBytes, bytes = locals.size() * sizeof(VQMStd430);
    auto* packed = reinterpret_cast<VQMStd430*>(m.ring.mapped() + at);
    for (std::size_t e = 0; e < locals.size(); ++e) packed[e] = pack(locals[e]);
    if (auto s = m.ring.flush(at, bytes); !s) return s;
    m.writeSets(slot, instances, models);
    const VkBufferCopy region{at, models.offset, bytes};
    vkCmdCopyBuffer(cb, m.ring.handle(), models.buffer, 1, &region);
    // The locals in the models buffer before the levels compose them there, in place. Also
    // chains the copy to the caller's barrier from the compute stage when there is no level.
    memoryBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                  VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                  VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
    lms::Recording r;
    r.pipeline = &*m.pipe;
    r.layout = &m.layout;
    r.sets = &m.sets[slot];
    r.joints = static_cast<std::uint32_t>(m.joints);
    r.instances = instances;
    r.perChunk = m.perChunk;
    r.maxInvocations = std::uint64_t(m.ctx->maxGroupsPerDispatch()) * m.pipe->workgroupSize();
    lms::recordLevels(cb, r, m.levelStart);
    return {};
}

LocalToModelRecorder::LocalToModelRecorder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LocalToModelRecorder::LocalToModelRecorder(LocalToModelRecorder&&) noexcept = default;
LocalToModelRecorder& LocalToModelRecorder::operator=(LocalToModelRecorder&&) noexcept = default;
LocalToModelRecorder::~LocalToModelRecorder() = default;

}  // namespace vqm::gpu
