// TransformPointsRecorder: the point transform recorded into the caller's command buffer over
// device-resident buffers, with per-frame uniforms and descriptor sets in a ring made once.
#include <algorithm>
#include <cstring>
#include <numeric>
#include <string>

#include "transform_points_shader.hpp"
#include "vqm/gpu/transform_points.hpp"

namespace vqm::gpu {

namespace tps = transform_points_shader;

struct TransformPointsRecorder::Impl {
    const Context* ctx = nullptr;
    TransformPointsRecorderOptions options;
    ComputeLayout layout;
    tps::Pipelines pipelines;
    const ComputePipeline* pipe = nullptr;
    Buffer params;  // framesInFlight x maxDispatchesPerFrame blocks of paramStride bytes
    Buffer dummy;   // the normal binding, never accessed (no normals here)
    DescriptorSets sets;
    VkDeviceSize paramStride = 0;
    VkDeviceSize pointBytes = 0;
    std::size_t perChunk = 0;  // points per dispatch: one binding, one dispatch, aligned offsets

    std::size_t chunks(const DevicePointBatch& b) const {
        return (b.count + perChunk - 1) / perChunk;
    }
    Status check(VkCommandBuffer cb, std::span<const DevicePointBatch> batches) const;
    void recordCopies(VkCommandBuffer cb, std::span<const DevicePointBatch> batches) const;
    template <typename Fn>
    void forEachChunk(std::size_t slot, std::span<const DevicePointBatch> batches, Fn&& fn) const;
    // The frame's uniforms and descriptor sets, before any command is recorded.
    Status writeFrame(std::size_t slot, std::span<const DevicePointBatch> batches) const;
    void recordDispatches(VkCommandBuffer cb, std::size_t slot,
                          std::span<const DevicePointBatch> batches) const;
};

namespace {

VkDeviceSize roundUp(VkDeviceSize n, VkDeviceSize a) {
    return (n + a - 1) / a * a;
}

bool sameRange(const BufferBinding& a, const BufferBinding& b) {
    return a.buffer == b.buffer && a.offset == b.offset;
}

// Points per chunk: within one binding and one dispatch, and a whole number of the storage
// offset alignment so that every chunk's offset stays aligned. 0 when one point exceeds a binding.
std::size_t pointsPerChunk(const Context& ctx, VkDeviceSize pointBytes) {
    const VkDeviceSize align =
        std::max<VkDeviceSize>(1, ctx.limits().minStorageBufferOffsetAlignment);
    const VkDeviceSize step = std::lcm(align, pointBytes) / pointBytes;  // points per aligned step
    VkDeviceSize n =
        std::min<VkDeviceSize>(ctx.maxBindingBytes() / pointBytes,
                               VkDeviceSize(ctx.maxGroupsPerDispatch()) * ctx.workgroupSize());
    if (n >= step) n -= n % step;
    return static_cast<std::size_t>(n);
}

Error invalid(std::size_t batch, const std::string& why) {
    return makeError(Errc::invalid_argument,
                     "TransformPointsRecorder: batch " + std::to_string(batch) + ": " + why);
}

}  // namespace

Status TransformPointsRecorder::Impl::check(VkCommandBuffer cb,
                                            std::span<const DevicePointBatch> batches) const {
    if (cb == VK_NULL_HANDLE)
        return makeError(Errc::invalid_argument, "TransformPointsRecorder: null command buffer");
    const VkDeviceSize align =
        std::max<VkDeviceSize>(1, ctx->limits().minStorageBufferOffsetAlignment);
    std::size_t dispatches = 0;
    for (std::size_t i = 0; i < batches.size(); ++i) {
        const DevicePointBatch& b = batches[i];
        if (b.count == 0) continue;
        if (b.input.buffer == VK_NULL_HANDLE || b.output.buffer == VK_NULL_HANDLE)
            return invalid(i, "null buffer");
        if (b.output.offset % align != 0)
            return invalid(i, "output offset " + std::to_string(b.output.offset) +
                                  " is not a multiple of minStorageBufferOffsetAlignment " +
                                  std::to_string(align));
        const VkDeviceSize bytes = b.count * pointBytes;
        for (const BufferBinding* r : {&b.input, &b.output})
            if (r->range != VK_WHOLE_SIZE && r->range < bytes)
                return invalid(i, "a range of " + std::to_string(r->range) +
                                      " bytes holds fewer than " + std::to_string(b.count) +
                                      " records");
        if (b.input.buffer == b.output.buffer && !sameRange(b.input, b.output) &&
            b.input.offset < b.output.offset + bytes && b.output.offset < b.input.offset + bytes)
            return invalid(i, "input and output overlap without being the same range");
        dispatches += chunks(b);
    }
    if (dispatches > options.ring.maxDispatchesPerFrame)
        return makeError(Errc::invalid_argument,
                         "TransformPointsRecorder: the frame needs " + std::to_string(dispatches) +
                             " dispatches, the ring was made for " +
                             std::to_string(options.ring.maxDispatchesPerFrame));
    return {};
}

void TransformPointsRecorder::Impl::recordCopies(VkCommandBuffer cb,
                                                 std::span<const DevicePointBatch> batches) const {
    bool copied = false;
    for (const DevicePointBatch& b : batches) {
        if (b.count == 0 || sameRange(b.input, b.output)) continue;
        const VkBufferCopy region{b.input.offset, b.output.offset, b.count * pointBytes};
        vkCmdCopyBuffer(cb, b.input.buffer, b.output.buffer, 1, &region);
        copied = true;
    }
    // The copies' writes before the shader reads and overwrites them.
    if (copied)
        memoryBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                      VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
}

template <typename Fn>
void TransformPointsRecorder::Impl::forEachChunk(std::size_t slot,
                                                 std::span<const DevicePointBatch> batches,
                                                 Fn&& fn) const {
    std::size_t d = slot * options.ring.maxDispatchesPerFrame;
    for (const DevicePointBatch& b : batches)
        for (std::size_t first = 0; first < b.count; first += perChunk, ++d)
            fn(d, b, first, std::min(perChunk, b.count - first));
}

Status TransformPointsRecorder::Impl::writeFrame(std::size_t slot,
                                                 std::span<const DevicePointBatch> batches) const {
    forEachChunk(
        slot, batches,
        [&](std::size_t d, const DevicePointBatch& b, std::size_t first, std::size_t k) {
            const VkDeviceSize at = d * paramStride;
            const tps::ParamsStd430 p = tps::params(b.transform, false);
            std::memcpy(params.mapped() + at, &p, sizeof p);
            sets.write(d, {{params.handle(), at, sizeof(tps::ParamsStd430)},
                           {b.output.buffer, b.output.offset + first * pointBytes, k * pointBytes},
                           {dummy.handle(), 0, VK_WHOLE_SIZE}});
        });
    const std::size_t first = slot * options.ring.maxDispatchesPerFrame;
    return params.flush(first * paramStride, options.ring.maxDispatchesPerFrame * paramStride);
}

void TransformPointsRecorder::Impl::recordDispatches(
    VkCommandBuffer cb, std::size_t slot, std::span<const DevicePointBatch> batches) const {
    forEachChunk(slot, batches,
                 [&](std::size_t d, const DevicePointBatch&, std::size_t, std::size_t k) {
                     tps::recordDispatch(cb, *pipe, layout, sets[d], k, 1);
                 });
}

Result<TransformPointsRecorder> TransformPointsRecorder::create(
    Context& context, const TransformPointsRecorderOptions& options) {
    const FrameRingOptions& ring = options.ring;
    if (options.pointStride != 3 && options.pointStride != 4)
        return makeError(Errc::invalid_argument,
                         "TransformPointsRecorder: pointStride must be 3 or 4");
    if (options.form != TransformForm::quaternion && options.form != TransformForm::affine)
        return makeError(Errc::invalid_argument, "TransformPointsRecorder: unknown TransformForm");
    if (ring.framesInFlight == 0 || ring.maxDispatchesPerFrame == 0)
        return makeError(Errc::invalid_argument,
                         "TransformPointsRecorder: a ring of 0 frames or 0 dispatches");
    auto impl = std::make_unique<Impl>();
    impl->ctx = &context;
    impl->options = options;
    impl->pointBytes = options.pointStride * sizeof(float);
    impl->perChunk = pointsPerChunk(context, impl->pointBytes);
    if (impl->perChunk == 0)
        return makeError(Errc::unsupported, "the device's binding limit is below one point");
    auto layout = tps::createLayout(context);
    if (!layout) return layout.error();
    impl->layout = std::move(*layout);
    const tps::Variant v{options.pointStride, options.form == TransformForm::affine ? 1u : 0u, 0,
                         1};
    auto pipe = impl->pipelines.get(context, impl->layout, v);
    if (!pipe) return pipe.error();
    impl->pipe = *pipe;
    const std::size_t slots = std::size_t(ring.framesInFlight) * ring.maxDispatchesPerFrame;
    impl->paramStride =
        roundUp(sizeof(tps::ParamsStd430),
                std::max<VkDeviceSize>(1, context.limits().minUniformBufferOffsetAlignment));
    if (auto s = tps::createParamsAndDummy(context, slots * impl->paramStride, impl->params,
                                           impl->dummy);
        !s)
        return s.error();
    auto sets = DescriptorSets::create(context, impl->layout, static_cast<std::uint32_t>(slots));
    if (!sets) return sets.error();
    impl->sets = std::move(*sets);
    return TransformPointsRecorder(std::move(impl));
}

Status TransformPointsRecorder::record(VkCommandBuffer cb, std::uint64_t frame,
                                       std::span<const DevicePointBatch> batches) {
    if (auto s = impl_->check(cb, batches); !s) return s;
    const auto slot = static_cast<std::size_t>(frame % impl_->options.ring.framesInFlight);
    // The uniforms are written before any command, so a failure leaves `cb` untouched.
    if (auto s = impl_->writeFrame(slot, batches); !s) return s;
    impl_->recordCopies(cb, batches);
    impl_->recordDispatches(cb, slot, batches);
    return {};
}

std::size_t TransformPointsRecorder::dispatchesFor(
    std::span<const DevicePointBatch> batches) const {
    std::size_t n = 0;
    for (const DevicePointBatch& b : batches) n += b.count == 0 ? 0 : impl_->chunks(b);
    return n;
}

TransformPointsRecorder::TransformPointsRecorder(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
TransformPointsRecorder::TransformPointsRecorder(TransformPointsRecorder&&) noexcept = default;
TransformPointsRecorder& TransformPointsRecorder::operator=(TransformPointsRecorder&&) noexcept =
    default;
TransformPointsRecorder::~TransformPointsRecorder() = default;

}  // namespace vqm::gpu
