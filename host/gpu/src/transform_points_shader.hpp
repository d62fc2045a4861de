// The host side of shaders/transform_points.comp shared by the blocking run (transform_points.cpp)
// and the recording form (transform_points_record.cpp): its uniform and push-constant mirrors,
// specialization constants, layout, pipelines and the recording of one chunk's dispatch.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <utility>
#include <vector>

#include "shaders.hpp"
#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/compute.hpp"
#include "vqm/std430.hpp"
#include "vqm/vqm.hpp"

namespace vqm::gpu::transform_points_shader {

// Mirror of the `Params` uniform block of shaders/transform_points.comp.
struct alignas(16) ParamsStd430 {
    VQMStd430 transform;       // offset   0
    AffineStd430 affine;       // offset  80
    float normalMatrix[3][4];  // offset 128: columns of R M^-T, w unused
};
static_assert(sizeof(ParamsStd430) == 176);
static_assert(alignof(ParamsStd430) == 16);
static_assert(offsetof(ParamsStd430, transform) == 0);
static_assert(offsetof(ParamsStd430, affine) == 80);
static_assert(offsetof(ParamsStd430, normalMatrix) == 128);

// Mirror of the `Push` push-constant block.
struct PushConstants {
    std::uint32_t count = 0;  // offset 0: points in the chunk
};
static_assert(sizeof(PushConstants) == 4);
static_assert(offsetof(PushConstants, count) == 0);

// Specialization constants 1-4 of the shader, in order (0 is the workgroup size).
struct Variant {
    std::uint32_t pointStride = 3, form = 0, normalStride = 0, pointsPerInvocation = 1;
    bool operator==(const Variant&) const = default;
};

// Bindings: 0 the Params uniform, 1 the points, 2 the normals.
inline Result<ComputeLayout> createLayout(const Context& ctx) {
    return ComputeLayout::create(
        ctx,
        {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
         VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
        sizeof(PushConstants));
}

// The pipelines of the variants used so far, created on first use.
class Pipelines {
  public:
    Result<const ComputePipeline*> get(const Context& ctx, const ComputeLayout& layout, Variant v) {
        for (const auto& [key, p] : pipelines_)
            if (key == v) return &p;
        const std::array<SpecConstant, 4> constants{
            {{1, v.pointStride}, {2, v.form}, {3, v.normalStride}, {4, v.pointsPerInvocation}}};
        auto p = ComputePipeline::create(ctx, layout, shaders::transformPoints(), constants);
        if (!p) return p.error();
        pipelines_.emplace_back(v, std::move(*p));
        return &pipelines_.back().second;
    }

  private:
    std::vector<std::pair<Variant, ComputePipeline>> pipelines_;
};

// The uniform buffer of `bytes` (host-visible: the host writes it at record time) and the 16-byte
// buffer bound to the normal binding of runs without normals (never accessed).
inline Status createParamsAndDummy(const Context& ctx, VkDeviceSize bytes, Buffer& params,
                                   Buffer& dummy) {
    auto p = Buffer::create(ctx, bytes, VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                            ctx.directMemory() ? MemoryUse::shared : MemoryUse::upload);
    if (!p) return p.error();
    params = std::move(*p);
    auto d = Buffer::create(ctx, 16, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryUse::device);
    if (!d) return d.error();
    dummy = std::move(*d);
    return {};
}

// The uniform block for `transform`; the normal matrix only `withNormals` (M then invertible).
inline ParamsStd430 params(const VQM& transform, bool withNormals) {
    ParamsStd430 p{};
    p.transform = pack(transform);
    p.affine = packAffine(transform);
    Mat3<float> N(1.0f);
    if (withNormals) N = normalMatrix(transform).value();
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) p.normalMatrix[c][r] = N[c][r];
    return p;
}

// Writes `p` at `offset` of the mapped `buffer` and flushes it.
inline Status writeParams(const Buffer& buffer, VkDeviceSize offset, const ParamsStd430& p) {
    std::memcpy(buffer.mapped() + offset, &p, sizeof p);
    return buffer.flush(offset, sizeof p);
}

// Records the dispatch of one chunk of `count` points over descriptor set `set`.
inline void recordDispatch(VkCommandBuffer cb, const ComputePipeline& pipe,
                           const ComputeLayout& layout, VkDescriptorSet set, std::size_t count,
                           std::uint32_t pointsPerInvocation) {
    pipe.bind(cb, layout, set);
    PushConstants push;
    push.count = static_cast<std::uint32_t>(count);
    layout.push(cb, push);
    const std::size_t invocations = (count + pointsPerInvocation - 1) / pointsPerInvocation;
    vkCmdDispatch(cb, static_cast<std::uint32_t>(groupCount(invocations, pipe.workgroupSize())), 1,
                  1);
}

}  // namespace vqm::gpu::transform_points_shader
