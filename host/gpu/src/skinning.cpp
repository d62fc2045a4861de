#include "vqm/gpu/skinning.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <map>
#include <new>
#include <numeric>
#include <optional>
#include <string>
#include <utility>

#include "job_buffers.hpp"
#include "local_to_model_shader.hpp"
#include "shaders.hpp"
#include "vqm/hierarchy.hpp"

#include "vqm/gpu/compute.hpp"
#include "vqm/std430.hpp"

namespace vqm::gpu {

// The mesh's buffers, for the runner below.
struct SkinnedMesh::Impl {
    static const Buffer& positions(const SkinnedMesh& m) { return m.positions_; }
    static const Buffer& normals(const SkinnedMesh& m) { return m.normals_; }
    static const Buffer& tangents(const SkinnedMesh& m) { return m.tangents_; }
    static const Buffer& joints(const SkinnedMesh& m) { return m.joints_; }
    static const Buffer& weights(const SkinnedMesh& m) { return m.weights_; }
    static const Buffer& inverseBinds(const SkinnedMesh& m) { return m.inverseBinds_; }
    static const Buffer& identity(const SkinnedMesh& m) { return m.identity_; }
    static Status create(Context& ctx, SkinnedMesh& m, const SkinnedMeshView& view,
                         std::span<const AffineStd430> inverseBinds);
};

// The skeleton's buffers and levels, for the runner below.
struct SkinSkeleton::Impl {
    static const Buffer& parents(const SkinSkeleton& k) { return k.parents_; }
    static const Buffer& order(const SkinSkeleton& k) { return k.order_; }
    static const Buffer& jointNodes(const SkinSkeleton& k) { return k.jointNodes_; }
    static const std::vector<std::uint32_t>& levelStart(const SkinSkeleton& k) {
        return k.levelStart_;
    }
    static Status create(Context& ctx, SkinSkeleton& k, std::span<const std::int32_t> parents,
                         std::span<const std::uint32_t> jointNodes, const HierarchyLevels& lv);
};

namespace {

// Mirror of the `Push` block of shaders/skin_palette.comp.
struct PalettePush {
    std::uint32_t count = 0;        // offset  0
    std::uint32_t joints = 0;       // offset  4
    std::uint32_t first = 0;        // offset  8
    std::uint32_t globalsSkip = 0;  // offset 12
    std::uint32_t paletteSkip = 0;  // offset 16
    std::uint32_t nodes = 0;        // offset 20
};
static_assert(sizeof(PalettePush) == 24);
static_assert(offsetof(PalettePush, nodes) == 20);
static_assert(offsetof(PalettePush, paletteSkip) == 16);

// Mirror of the `Push` block of shaders/skin.comp.
struct SkinPush {
    std::uint32_t vertexCount = 0;      // offset  0
    std::uint32_t instanceCount = 0;    // offset  4
    std::uint32_t joints = 0;           // offset  8
    std::uint32_t outStride = 0;        // offset 12
    std::uint32_t positionSkip = 0;     // offset 16
    std::uint32_t normalSkip = 0;       // offset 20
    std::uint32_t tangentSkip = 0;      // offset 24
    std::uint32_t jointSkip = 0;        // offset 28
    std::uint32_t paletteSkip = 0;      // offset 32
    std::uint32_t outPositionSkip = 0;  // offset 36
    std::uint32_t outNormalSkip = 0;    // offset 40
    std::uint32_t outTangentSkip = 0;   // offset 44
};
static_assert(sizeof(SkinPush) == 48);
static_assert(offsetof(SkinPush, paletteSkip) == 32);
static_assert(offsetof(SkinPush, outTangentSkip) == 44);

// Specialization constants of skin.comp (0 is the workgroup size).
constexpr std::uint32_t kSpecInfluences = 1;
constexpr std::uint32_t kSpecNormals = 2;
constexpr std::uint32_t kSpecTangents = 3;

constexpr VkDeviceSize kPaletteBytes = sizeof(SkinPaletteStd430);  // 96
constexpr VkDeviceSize kGlobalBytes = sizeof(VQMStd430);           // 80
constexpr VkDeviceSize kInverseBindBytes = sizeof(AffineStd430);   // 48
constexpr VkBufferUsageFlags kShaderUsage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                            VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                            VK_BUFFER_USAGE_TRANSFER_DST_BIT;

MemoryUse shaderMemory(const Context& ctx) {
    return ctx.directMemory() ? MemoryUse::shared : MemoryUse::device;
}

// A buffer of `bytes` for the job's state, grown (never shrunk) on demand.
struct Held {
    Buffer buffer;
    MemoryUse use{};

    Status ensure(const Context& ctx, VkDeviceSize bytes, VkBufferUsageFlags usage, MemoryUse u) {
        return job_buffers::grow(ctx, buffer, std::max<VkDeviceSize>(bytes, 16), usage, u, use);
    }
};

class SkinningState final : public Context::JobState {
  public:
    static Result<std::unique_ptr<SkinningState>> create(Context& ctx) {
        auto s = std::make_unique<SkinningState>();
        constexpr VkDescriptorType S = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        auto pl = ComputeLayout::create(ctx, {S, S, S, S}, sizeof(PalettePush));
        if (!pl) return pl.error();
        s->paletteLayout = std::move(*pl);
        auto sl = ComputeLayout::create(ctx, {S, S, S, S, S, S, S, S, S}, sizeof(SkinPush));
        if (!sl) return sl.error();
        s->skinLayout = std::move(*sl);
        auto pp = ComputePipeline::create(ctx, s->paletteLayout, shaders::skinPalette(), {});
        if (!pp) return pp.error();
        s->palettePipe.emplace(std::move(*pp));
        auto hl =
            ComputeLayout::create(ctx, {S, S, S, S}, sizeof(local_to_model_shader::PushConstants));
        if (!hl) return hl.error();
        s->hierarchyLayout = std::move(*hl);
        const std::array<SpecConstant, 1> mode{
            {{local_to_model_shader::kSpecMode, local_to_model_shader::kModeLevels}}};
        auto hp = ComputePipeline::create(ctx, s->hierarchyLayout, shaders::localToModel(), mode);
        if (!hp) return hp.error();
        s->hierarchyPipe.emplace(std::move(*hp));
        auto ts = TimestampQueries::create(ctx, 2);
        if (!ts) return ts.error();
        s->timestamps = std::move(*ts);
        auto sub = Submission::create(ctx);
        if (!sub) return sub.error();
        s->submission = std::move(*sub);
        if (auto st = s->dummy.ensure(ctx, 16, kShaderUsage, MemoryUse::device); !st)
            return st.error();
        return s;
    }

    Result<const ComputePipeline*> skinPipeline(const Context& ctx, std::uint32_t influences,
                                                bool normals, bool tangents) {
        const std::uint32_t key = influences * 4 + (normals ? 1 : 0) + (tangents ? 2 : 0);
        auto it = skinPipes.find(key);
        if (it == skinPipes.end()) {
            const std::array<SpecConstant, 3> constants{{{kSpecInfluences, influences},
                                                         {kSpecNormals, normals ? 1u : 0u},
                                                         {kSpecTangents, tangents ? 1u : 0u}}};
            auto p = ComputePipeline::create(ctx, skinLayout, shaders::skin(), constants);
            if (!p) return p.error();
            it = skinPipes.emplace(key, std::move(*p)).first;
        }
        return &it->second;
    }

    ComputeLayout paletteLayout, skinLayout, hierarchyLayout;
    std::optional<ComputePipeline> palettePipe;
    std::optional<ComputePipeline> hierarchyPipe;  // local_to_model.comp, levels mode
    std::map<std::uint32_t, ComputePipeline> skinPipes;
    Held globals;   // joint globals (VQMStd430) or, with a host palette, nothing
    Held palette;   // the palette (SkinPaletteStd430)
    Held upload;    // staging path: the run's inputs, copied to globals or palette
    Held readback;  // staging path, host outputs: the results copied back
    Held dummy;     // bound where a shader binding is unused
    TimestampQueries timestamps;
    DescriptorSets paletteSets, skinSets, hierarchySets;
    Submission submission;  // destroyed first: it waits for the device
};

// A binding of [offset, offset + bytes) of `buffer` at an offset rounded down to the device's
// minStorageBufferOffsetAlignment (and to `unit`), and the `unit`-sized elements the shader skips
// to reach `offset`. `unit` and the alignment are powers of two, `offset` a multiple of `unit`.
struct Bound {
    BufferBinding binding;
    std::uint32_t skip = 0;
};
Bound bindAt(const Context& ctx, VkBuffer buffer, VkDeviceSize offset, VkDeviceSize bytes,
             VkDeviceSize unit) {
    const VkDeviceSize align =
        std::max<VkDeviceSize>(unit, ctx.limits().minStorageBufferOffsetAlignment);
    const VkDeviceSize base = offset / align * align;
    return {{buffer, base, offset - base + std::max<VkDeviceSize>(bytes, unit)},
            static_cast<std::uint32_t>((offset - base) / unit)};
}
// The largest rounding bindAt() adds to a range.
VkDeviceSize bindSlack(const Context& ctx) {
    return std::max<VkDeviceSize>(16, ctx.limits().minStorageBufferOffsetAlignment);
}

// Host arrays to fill from the targets after the run (SkinningJob::run), or none.
struct HostOutputs {
    const Buffer* buffers[3] = {nullptr, nullptr, nullptr};  // positions, normals, tangents
    void* data[3] = {nullptr, nullptr, nullptr};
};

// Where the palette comes from: joint globals (computed on the device), a host palette, or the
// locals of a skeleton posed on the device first.
struct PaletteSource {
    std::span<const VQM> globals;
    std::span<const SkinPaletteStd430> palette;
    const SkinSkeleton* skeleton = nullptr;
    std::span<const VQM> locals;  // with a skeleton: nodes x instances
};

// Every transform finite; the message names the element ("joint 2 of instance 1: joint global
// has ...").
Status checkGlobals(std::span<const VQM> globals, std::size_t perInstance,
                    const char* element = "joint", const char* what = "joint global") {
    for (std::size_t e = 0; e < globals.size(); ++e) {
        const VQM& g = globals[e];
        if (!detail::finite(g.v()) || !detail::finite(g.q()) || !detail::finite(g.M()))
            return makeError(Errc::non_finite,
                             std::string(element) + " " + std::to_string(e % perInstance) +
                                 " of instance " + std::to_string(e / perInstance) + ": " + what +
                                 " has a NaN or infinite entry");
    }
    return {};
}

// One run: palette (unless given) and skinning of every instance, in one submission.
Status runSkinning(Context& ctx, SkinningState& st, const SkinnedMesh& mesh, PaletteSource src,
                   std::size_t instances, const SkinTargets& targets, const HostOutputs* host,
                   RunStats& stats) {
    using I = SkinnedMesh::Impl;
    const std::uint64_t V = mesh.vertexCount(), J = mesh.jointCount(),
                        K = mesh.influencesPerVertex();
    const bool doN = targets.normals.buffer != VK_NULL_HANDLE;
    const bool doT = targets.tangents.buffer != VK_NULL_HANDLE;
    stats.staged = !ctx.directMemory();
    if (V == 0 || instances == 0) return {};

    const std::uint64_t maxBinding = ctx.maxBindingBytes();
    const std::uint64_t slack = bindSlack(ctx);
    if (maxBinding <= 2 * slack)
        return makeError(Errc::unsupported, "storage bindings are too small for skinning");
    const std::uint64_t L = maxBinding - slack;  // what a chunk may use of one binding
    if (J * kPaletteBytes > L || J * kInverseBindBytes > maxBinding)
        return makeError(Errc::unsupported,
                         "one instance's palette of " + std::to_string(J) +
                             " joints does not fit one storage binding of the device (" +
                             std::to_string(maxBinding) + " bytes)");
    const std::uint32_t wg = ctx.workgroupSize();
    const std::uint64_t maxGroupsX = ctx.maxGroupsPerDispatch();
    const std::uint64_t maxGroupsY =
        std::min<std::uint64_t>(maxGroupsX, ctx.limits().maxComputeWorkGroupCount[1]);

    // Palette chunks: entries within one binding of globals and of palette, and one dispatch;
    // with a skeleton, whole instances (binding 0 holds all their nodes).
    using SK = SkinSkeleton::Impl;
    const SkinSkeleton* sk = src.skeleton;
    const std::uint64_t N = sk ? sk->nodeCount() : J;  // transforms an instance in `globals`
    const std::uint64_t entries = J * instances;
    const bool onDevice = src.palette.empty();
    std::uint64_t perPalette = std::max<std::uint64_t>(
        1, std::min({L / kPaletteBytes, L / kGlobalBytes, maxGroupsX * wg}));
    if (sk) {
        const std::uint64_t perInstances =
            std::min({L / (N * kGlobalBytes), L / (J * kPaletteBytes), maxGroupsX * wg / J});
        if (perInstances == 0)
            return makeError(Errc::unsupported, "one instance of the skeleton (" +
                                                    std::to_string(N) +
                                                    " nodes) does not fit one storage binding");
        perPalette = perInstances * J;
    }
    const std::size_t paletteChunks = onDevice ? (entries + perPalette - 1) / perPalette : 0;

    // Hierarchy chunks (skeleton only): whole instances within one binding, at offsets that keep
    // minStorageBufferOffsetAlignment (local_to_model.comp indexes from its binding's start).
    std::uint64_t perHierarchy = instances;
    if (sk) {
        const std::uint64_t instanceBytes = N * kGlobalBytes;
        const std::uint64_t fit = maxBinding / instanceBytes;
        if (fit == 0)
            return makeError(Errc::unsupported, "one instance of the skeleton (" +
                                                    std::to_string(N) +
                                                    " nodes) does not fit one storage binding");
        if (instances > fit) {
            const std::uint64_t align =
                std::max<VkDeviceSize>(1, ctx.limits().minStorageBufferOffsetAlignment);
            const std::uint64_t step = align / std::gcd(align, instanceBytes);
            if (fit < step)
                return makeError(Errc::unsupported,
                                 "skeleton instances cannot be chunked at the device's offset "
                                 "alignment; pose fewer instances a call");
            perHierarchy = fit / step * step;
        }
    }
    const std::size_t hierarchyChunks =
        sk ? static_cast<std::size_t>((instances + perHierarchy - 1) / perHierarchy) : 0;

    // Skin chunks: a vertex range of the mesh within one binding per attribute and per output
    // and one dispatch row; whole-mesh chunks then take as many instances as fit.
    const std::uint64_t G = (K + 3) / 4;  // joint and weight vec4s a vertex on the device
    const std::uint64_t inVertex = 16 * G;
    const std::uint64_t outVertex = doT ? 16 : 12;
    const std::uint64_t Vc = std::min({V, L / inVertex, L / outVertex, maxGroupsX * wg});
    std::uint64_t Ic = 1;
    if (Vc == V)
        Ic = std::max<std::uint64_t>(1, std::min({std::uint64_t(instances), L / (V * outVertex),
                                                  L / (J * kPaletteBytes), maxGroupsY}));
    const std::uint64_t vertexChunks = (V + Vc - 1) / Vc;
    const std::uint64_t instanceChunks = (instances + Ic - 1) / Ic;
    const std::size_t skinChunks = static_cast<std::size_t>(vertexChunks * instanceChunks);

    // Inputs of this run: the globals (or the palette) into shader memory, directly or staged.
    const VkDeviceSize paletteBytes = entries * kPaletteBytes;
    const VkDeviceSize inputBytes =
        sk ? N * instances * kGlobalBytes : (onDevice ? entries * kGlobalBytes : paletteBytes);
    const MemoryUse use = shaderMemory(ctx);
    if (auto s =
            st.palette.ensure(ctx, paletteBytes, kShaderUsage, onDevice ? MemoryUse::device : use);
        !s)
        return s;
    if (onDevice)
        if (auto s = st.globals.ensure(ctx, inputBytes, kShaderUsage, use); !s) return s;
    const Buffer& inputTarget = onDevice ? st.globals.buffer : st.palette.buffer;
    if (stats.staged)
        if (auto s = st.upload.ensure(ctx, inputBytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                                      MemoryUse::upload);
            !s)
            return s;
    const Buffer& inputHost = stats.staged ? st.upload.buffer : inputTarget;
    if (sk) {
        auto* packed = reinterpret_cast<VQMStd430*>(inputHost.mapped());
        for (std::size_t e = 0; e < src.locals.size(); ++e) packed[e] = pack(src.locals[e]);
    } else if (onDevice) {
        auto* packed = reinterpret_cast<VQMStd430*>(inputHost.mapped());
        for (std::size_t e = 0; e < entries; ++e) packed[e] = pack(src.globals[e]);
    } else {
        std::memcpy(inputHost.mapped(), src.palette.data(), inputBytes);
    }
    if (auto s = inputHost.flush(0, inputBytes); !s) return s;

    // Host outputs on the staging path: copied into one readback buffer.
    std::array<VkDeviceSize, 3> outBytes{V * instances * 12, doN ? V * instances * 12 : 0,
                                         doT ? V * instances * 16 : 0};
    std::array<VkDeviceSize, 3> readOffset{0, outBytes[0], outBytes[0] + outBytes[1]};
    const bool copyBack = host != nullptr && stats.staged;
    if (copyBack)
        if (auto s = st.readback.ensure(ctx, readOffset[2] + outBytes[2],
                                        VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::readback);
            !s)
            return s;

    if (auto s = st.submission.wait(); !s) return s;
    if (auto s = job_buffers::growSets(ctx, st.paletteSets, st.paletteLayout, paletteChunks); !s)
        return s;
    if (auto s = job_buffers::growSets(ctx, st.skinSets, st.skinLayout, skinChunks); !s) return s;
    if (auto s = job_buffers::growSets(ctx, st.hierarchySets, st.hierarchyLayout, hierarchyChunks);
        !s)
        return s;
    auto pipe = st.skinPipeline(ctx, static_cast<std::uint32_t>(K), doN, doT);
    if (!pipe) return pipe.error();

    auto cbr = st.submission.begin();
    if (!cbr) return cbr.error();
    VkCommandBuffer cb = *cbr;
    const bool timed = st.timestamps.supported();
    if (timed) st.timestamps.reset(cb, 0, 2);
    if (stats.staged) {
        VkBufferCopy c{0, 0, inputBytes};
        vkCmdCopyBuffer(cb, st.upload.buffer.handle(), inputTarget.handle(), 1, &c);
        // Makes the uploaded globals, locals or palette visible to the dispatches (the posing
        // stage also overwrites the locals in place).
        memoryBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                      VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
    }
    if (timed) st.timestamps.write(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0);

    if (sk) {
        // Posing: local_to_model.comp's levels, in place in `globals`, as gpu::LocalToModelJob.
        const std::vector<std::uint32_t>& levelStart = SK::levelStart(*sk);
        const VkDeviceSize instanceBytes = N * kGlobalBytes;
        for (std::size_t c = 0; c < hierarchyChunks; ++c) {
            const std::uint64_t ni = std::min(perHierarchy, instances - c * perHierarchy);
            const BufferBinding data{st.globals.buffer.handle(), c * perHierarchy * instanceBytes,
                                     ni * instanceBytes};
            // Binding 1 is unused by the levels mode: the chunk's own range, as in
            // local_to_model.cpp.
            st.hierarchySets.write(c, {data,
                                       data,
                                       {SK::parents(*sk).handle(), 0, VK_WHOLE_SIZE},
                                       {SK::order(*sk).handle(), 0, VK_WHOLE_SIZE}});
        }
        const std::uint64_t maxInvocations = maxGroupsX * wg;
        for (std::size_t d = 1; d + 1 < levelStart.size(); ++d) {
            if (d > 1)
                // Orders one level's writes before the next level reads its parents.
                memoryBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                              VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                              VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
            local_to_model_shader::PushConstants push;
            push.joints = static_cast<std::uint32_t>(N);
            push.levelFirst = levelStart[d];
            push.levelSize = levelStart[d + 1] - levelStart[d];
            for (std::size_t c = 0; c < hierarchyChunks; ++c) {
                const std::uint64_t ni = std::min(perHierarchy, instances - c * perHierarchy);
                const std::uint64_t n = ni * push.levelSize;
                st.hierarchyPipe->bind(cb, st.hierarchyLayout, st.hierarchySets[c]);
                push.count = static_cast<std::uint32_t>(n);
                for (std::uint64_t base = 0; base < n; base += maxInvocations) {
                    push.base = static_cast<std::uint32_t>(base);
                    st.hierarchyLayout.push(cb, push);
                    vkCmdDispatch(cb,
                                  static_cast<std::uint32_t>(
                                      groupCount(std::min(maxInvocations, n - base), wg)),
                                  1, 1);
                    ++stats.dispatches;
                }
            }
        }
        // Makes the model transforms visible to the palette dispatches.
        memoryBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
    }

    if (onDevice) {
        const BufferBinding ib{I::inverseBinds(mesh).handle(), 0, J * kInverseBindBytes};
        const BufferBinding map{sk ? SK::jointNodes(*sk).handle() : I::identity(mesh).handle(), 0,
                                std::max<VkDeviceSize>(16, J * 4)};
        for (std::size_t c = 0; c < paletteChunks; ++c) {
            const std::uint64_t first = c * perPalette;
            const std::uint64_t n = std::min(perPalette, entries - first);
            // Binding 0: the chunk's entries (first = its first entry's joint), or with a
            // skeleton its instances' nodes (chunks are whole instances, first = 0).
            const Bound g = sk ? bindAt(ctx, st.globals.buffer.handle(),
                                        first / J * N * kGlobalBytes, n / J * N * kGlobalBytes, 16)
                               : bindAt(ctx, st.globals.buffer.handle(), first * kGlobalBytes,
                                        n * kGlobalBytes, 16);
            const Bound p = bindAt(ctx, st.palette.buffer.handle(), first * kPaletteBytes,
                                   n * kPaletteBytes, 16);
            st.paletteSets.write(c, {g.binding, ib, p.binding, map});
            st.palettePipe->bind(cb, st.paletteLayout, st.paletteSets[c]);
            PalettePush push;
            push.count = static_cast<std::uint32_t>(n);
            push.joints = static_cast<std::uint32_t>(J);
            push.first = static_cast<std::uint32_t>(first % J);  // the joint of entry 0
            push.globalsSkip = g.skip;
            push.paletteSkip = p.skip;
            push.nodes = static_cast<std::uint32_t>(N);
            st.paletteLayout.push(cb, push);
            vkCmdDispatch(cb, static_cast<std::uint32_t>(groupCount(n, wg)), 1, 1);
            ++stats.dispatches;
        }
        // Makes the palette visible to the skinning dispatches that read it.
        memoryBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
    }

    const VkBuffer dummy = st.dummy.buffer.handle();
    const BufferBinding none{dummy, 0, 16};
    std::size_t set = 0;
    for (std::uint64_t ic = 0; ic < instanceChunks; ++ic) {
        const std::uint64_t i0 = ic * Ic;
        const std::uint64_t ni = std::min(Ic, instances - i0);
        for (std::uint64_t vc = 0; vc < vertexChunks; ++vc, ++set) {
            const std::uint64_t v0 = vc * Vc;
            const std::uint64_t nv = std::min(Vc, V - v0);
            const std::uint64_t o0 = i0 * V + v0;        // first output element
            const std::uint64_t no = (ni - 1) * V + nv;  // output elements spanned
            const Bound pos = bindAt(ctx, I::positions(mesh).handle(), v0 * 16, nv * 16, 16);
            const Bound nrm = mesh.hasNormals() && doN
                                  ? bindAt(ctx, I::normals(mesh).handle(), v0 * 16, nv * 16, 16)
                                  : Bound{none, 0};
            const Bound tan = mesh.hasTangents() && doT
                                  ? bindAt(ctx, I::tangents(mesh).handle(), v0 * 16, nv * 16, 16)
                                  : Bound{none, 0};
            const Bound jnt = bindAt(ctx, I::joints(mesh).handle(), v0 * G * 16, nv * G * 16, 16);
            const Bound wts = bindAt(ctx, I::weights(mesh).handle(), v0 * G * 16, nv * G * 16, 16);
            const Bound pal = bindAt(ctx, st.palette.buffer.handle(), i0 * J * kPaletteBytes,
                                     ni * J * kPaletteBytes, 16);
            const Bound op = bindAt(ctx, targets.positions.buffer,
                                    targets.positions.offset + o0 * 12, no * 12, 4);
            const Bound on = doN ? bindAt(ctx, targets.normals.buffer,
                                          targets.normals.offset + o0 * 12, no * 12, 4)
                                 : Bound{none, 0};
            const Bound ot = doT ? bindAt(ctx, targets.tangents.buffer,
                                          targets.tangents.offset + o0 * 16, no * 16, 4)
                                 : Bound{none, 0};
            st.skinSets.write(set, {pos.binding, nrm.binding, tan.binding, jnt.binding, wts.binding,
                                    pal.binding, op.binding, on.binding, ot.binding});
            (*pipe)->bind(cb, st.skinLayout, st.skinSets[set]);
            SkinPush push;
            push.vertexCount = static_cast<std::uint32_t>(nv);
            push.instanceCount = static_cast<std::uint32_t>(ni);
            push.joints = static_cast<std::uint32_t>(J);
            push.outStride = static_cast<std::uint32_t>(V);
            push.positionSkip = pos.skip;
            push.normalSkip = nrm.skip;
            push.tangentSkip = tan.skip;
            push.jointSkip = jnt.skip;
            push.paletteSkip = pal.skip;
            push.outPositionSkip = op.skip;
            push.outNormalSkip = on.skip;
            push.outTangentSkip = ot.skip;
            st.skinLayout.push(cb, push);
            vkCmdDispatch(cb, static_cast<std::uint32_t>(groupCount(nv, wg)),
                          static_cast<std::uint32_t>(ni), 1);
            ++stats.dispatches;
        }
    }
    if (timed) st.timestamps.write(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 1);
    if (copyBack) {
        // Orders the skinning writes before the copies out of the targets.
        memoryBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                      VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
        for (int k = 0; k < 3; ++k) {
            if (outBytes[k] == 0) continue;
            VkBufferCopy c{0, readOffset[k], outBytes[k]};
            vkCmdCopyBuffer(cb, host->buffers[k]->handle(), st.readback.buffer.handle(), 1, &c);
        }
        // Makes the copied results visible to the host reads after the fence.
        memoryBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    } else {
        // Makes the skinned vertices visible to whatever reads them next: the caller's later
        // submissions (vertex input, shaders, copies) or the host after the fence.
        memoryBarrier(
            cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
            VK_PIPELINE_STAGE_ALL_COMMANDS_BIT | VK_PIPELINE_STAGE_HOST_BIT,
            VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT | VK_ACCESS_HOST_READ_BIT);
    }
    ++stats.submissions;
    stats.chunks = hierarchyChunks + paletteChunks + skinChunks;
    if (auto s = st.submission.submit(); !s) return s;
    if (auto s = st.submission.wait(); !s) return s;
    if (timed) {
        auto t = st.timestamps.elapsedSeconds(0, 1);
        if (!t) return t.error();
        stats.kernelSeconds = *t;
        stats.timed = true;
    }
    if (host != nullptr) {
        for (int k = 0; k < 3; ++k) {
            if (outBytes[k] == 0) continue;
            const Buffer& from = copyBack ? st.readback.buffer : *host->buffers[k];
            const VkDeviceSize off = copyBack ? readOffset[k] : 0;
            if (auto s = from.invalidate(off, outBytes[k]); !s) return s;
            std::memcpy(host->data[k], from.mapped() + off, outBytes[k]);
        }
    }
    return {};
}

Status checkTargetBuffers(const Context& ctx, const SkinnedMesh& mesh, std::size_t instances,
                          const SkinTargets& t) {
    if (t.positions.buffer == VK_NULL_HANDLE)
        return makeError(Errc::invalid_argument, "skinning needs a position target buffer");
    if (t.normals.buffer != VK_NULL_HANDLE && !mesh.hasNormals())
        return makeError(Errc::invalid_argument,
                         "normal target given, but the mesh has no normals");
    if (t.tangents.buffer != VK_NULL_HANDLE && !mesh.hasTangents())
        return makeError(Errc::invalid_argument,
                         "tangent target given, but the mesh has no tangents");
    const std::array<std::pair<const SkinTarget*, VkDeviceSize>, 3> all{
        {{&t.positions, mesh.positionBytes()},
         {&t.normals, mesh.normalBytes()},
         {&t.tangents, mesh.tangentBytes()}}};
    for (const auto& [s, perInstance] : all) {
        if (s->buffer == VK_NULL_HANDLE) continue;
        if (s->offset % 4 != 0)
            return makeError(Errc::invalid_argument,
                             "a skinning target offset is not a multiple of 4");
        // Vulkan cannot say a buffer's size; its memory requirement is at least that size, so a
        // target that does not fit even that is certainly too small (the exact size is the
        // caller's contract).
        VkMemoryRequirements req{};
        vkGetBufferMemoryRequirements(ctx.device(), s->buffer, &req);
        const VkDeviceSize need = perInstance * instances;
        if (s->offset > req.size || need > req.size - s->offset)
            return makeError(Errc::size_mismatch,
                             "a skinning target buffer of at most " + std::to_string(req.size) +
                                 " bytes cannot hold " + std::to_string(need) +
                                 " bytes at offset " + std::to_string(s->offset));
    }
    return {};
}

Status checkTargets(const Context& ctx, const SkinnedMesh& mesh, std::span<const VQM> jointGlobals,
                    std::size_t instances, const SkinTargets& t) {
    std::size_t n = 0;
    if (__builtin_mul_overflow(mesh.jointCount(), instances, &n))
        return makeError(Errc::invalid_argument, "joint count times instances overflows");
    if (jointGlobals.size() != n)
        return makeError(Errc::size_mismatch, "joint globals hold " +
                                                  std::to_string(jointGlobals.size()) +
                                                  " entries, expected " + std::to_string(n));
    if (auto s = checkTargetBuffers(ctx, mesh, instances, t); !s) return s;
    return checkGlobals(jointGlobals, mesh.jointCount());
}

std::vector<AffineStd430> packInverseBinds(std::span<const Mat4<float>> m) {
    std::vector<AffineStd430> out(m.size());
    for (std::size_t j = 0; j < m.size(); ++j)
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) out[j].rows[r][c] = m[j][c][r];
    return out;
}

// A buffer holding `bytes` from `data`, for the shaders: written in place on unified memory,
// else staged through a temporary upload buffer and one copy (waited for).
Result<Buffer> uploadOnce(Context& ctx, SkinningState& st, const void* data, VkDeviceSize bytes) {
    const VkDeviceSize size = std::max<VkDeviceSize>(bytes, 16);
    auto b = Buffer::create(ctx, size, kShaderUsage, shaderMemory(ctx));
    if (!b) return b.error();
    if (bytes == 0) return b;
    if (ctx.directMemory()) {
        std::memcpy(b->mapped(), data, bytes);
        if (auto s = b->flush(0, bytes); !s) return s.error();
        return b;
    }
    auto up = Buffer::create(ctx, size, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::upload);
    if (!up) return up.error();
    std::memcpy(up->mapped(), data, bytes);
    if (auto s = up->flush(0, bytes); !s) return s.error();
    auto cb = st.submission.begin();
    if (!cb) return cb.error();
    VkBufferCopy c{0, 0, bytes};
    vkCmdCopyBuffer(*cb, up->handle(), b->handle(), 1, &c);
    // Makes the mesh visible to the skinning dispatches of later submissions.
    memoryBarrier(*cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                  VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
    if (auto s = st.submission.submit(); !s) return s.error();
    if (auto s = st.submission.wait(); !s) return s.error();
    return b;
}

Status validateGpuJob(const SkinningJob& job) {
    if (!job.palette.empty()) {
        if (!job.jointGlobals.empty() || !job.inverseBindMatrices.empty())
            return makeError(Errc::invalid_argument,
                             "give either a palette or joint globals with inverse binds, not both");
        return job.cpu().validate();
    }
    // The CPU twin's checks with a stand-in palette of the right size (never read).
    if (job.inverseBindMatrices.size() != job.jointCount)
        return makeError(Errc::size_mismatch, "inverse bind matrices hold " +
                                                  std::to_string(job.inverseBindMatrices.size()) +
                                                  " entries, expected " +
                                                  std::to_string(job.jointCount));
    if (auto s = validateInverseBindMatrices<float>(job.inverseBindMatrices); !s) return s;
    std::size_t n = 0;
    if (__builtin_mul_overflow(job.jointCount, job.instances, &n))
        return makeError(Errc::invalid_argument, "joint count times instances overflows");
    if (job.jointGlobals.size() != n)
        return makeError(Errc::size_mismatch, "joint globals hold " +
                                                  std::to_string(job.jointGlobals.size()) +
                                                  " entries, expected " + std::to_string(n));
    if (auto s = checkGlobals(job.jointGlobals, job.jointCount); !s) return s;
    return job.cpu().validateWithoutPalette();
}

}  // namespace

Status SkinnedMesh::Impl::create(Context& ctx, SkinnedMesh& m, const SkinnedMeshView& view,
                                 std::span<const AffineStd430> inverseBinds) {
    auto state = ctx.jobState<SkinningState>();
    if (!state) return state.error();
    SkinningState& st = **state;
    const auto up = [&](Buffer& b, const void* data, VkDeviceSize bytes) -> Status {
        auto r = uploadOnce(ctx, st, data, bytes);
        if (!r) return r.error();
        b = std::move(*r);
        return {};
    };
    // The device layout (skin.comp): vec4 per vertex attribute, joints and weights in groups of
    // 4 (padding: joint 0, weight 0), weights divided by their sum here, in float, in the order
    // of the CPU reference (sum over k, then each weight over the sum).
    const std::size_t V = view.vertexCount, K = view.influencesPerVertex, G = (K + 3) / 4;
    std::vector<glm::vec4> pos(V), nrm(view.normals.size());
    for (std::size_t v = 0; v < V; ++v) pos[v] = glm::vec4(view.positions[v], 0.0f);
    for (std::size_t v = 0; v < nrm.size(); ++v) nrm[v] = glm::vec4(view.normals[v], 0.0f);
    std::vector<glm::uvec4> jnt(V * G, glm::uvec4(0));
    std::vector<glm::vec4> wts(V * G, glm::vec4(0.0f));
    for (std::size_t v = 0; v < V; ++v) {
        float sum = 0.0f;
        for (std::size_t k = 0; k < K; ++k) sum += view.weights[v * K + k];
        for (std::size_t k = 0; k < K; ++k) {
            jnt[v * G + k / 4][int(k % 4)] = view.joints[v * K + k];
            wts[v * G + k / 4][int(k % 4)] = view.weights[v * K + k] / sum;
        }
    }
    if (auto s = up(m.positions_, pos.data(), V * 16); !s) return s;
    if (auto s = up(m.normals_, nrm.data(), nrm.size() * 16); !s) return s;
    if (auto s = up(m.tangents_, view.tangents.data(), view.tangents.size() * 16); !s) return s;
    if (auto s = up(m.joints_, jnt.data(), jnt.size() * 16); !s) return s;
    if (auto s = up(m.weights_, wts.data(), wts.size() * 16); !s) return s;
    std::vector<std::uint32_t> identity(inverseBinds.size());
    std::iota(identity.begin(), identity.end(), 0u);
    if (auto s = up(m.identity_, identity.data(), identity.size() * 4); !s) return s;
    if (auto s = up(m.inverseBinds_, inverseBinds.data(), inverseBinds.size() * kInverseBindBytes);
        !s)
        return s;
    m.vertexCount_ = view.vertexCount;
    m.jointCount_ = inverseBinds.size();
    m.influences_ = view.influencesPerVertex;
    m.hasNormals_ = !view.normals.empty();
    m.hasTangents_ = !view.tangents.empty();
    return {};
}

Result<SkinnedMesh> SkinnedMesh::create(Context& context, const SkinnedMeshView& mesh,
                                        std::span<const Mat4<float>> inverseBindMatrices) {
    if (auto s = mesh.validate(inverseBindMatrices.size()); !s) return s.error();
    if (auto s = validateInverseBindMatrices<float>(inverseBindMatrices); !s) return s.error();
    try {
        SkinnedMesh m;
        if (auto s = Impl::create(context, m, mesh, packInverseBinds(inverseBindMatrices)); !s)
            return s.error();
        return m;
    } catch (const std::bad_alloc&) {
        return makeError(Errc::device, "out of host memory while uploading a skinned mesh");
    }
}

namespace {

// runSkinning into device targets, then the run's stats (wall time from `start`); on failure no
// submission is left pending.
Status runOnDevice(Context& context, const SkinnedMesh& mesh, PaletteSource src,
                   std::size_t instances, const SkinTargets& targets,
                   std::chrono::steady_clock::time_point start) {
    auto state = context.jobState<SkinningState>();
    if (!state) return state.error();
    RunStats stats;
    if (auto s = runSkinning(context, **state, mesh, src, instances, targets, nullptr, stats); !s) {
        (void)(*state)->submission.wait();
        return s;
    }
    stats.wallSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    context.setLastRunStats(stats);
    return {};
}

}  // namespace

Status SkinSkeleton::Impl::create(Context& ctx, SkinSkeleton& k,
                                  std::span<const std::int32_t> parents,
                                  std::span<const std::uint32_t> jointNodes,
                                  const HierarchyLevels& lv) {
    auto state = ctx.jobState<SkinningState>();
    if (!state) return state.error();
    const auto up = [&](Buffer& b, const void* data, VkDeviceSize bytes) -> Status {
        auto r = uploadOnce(ctx, **state, data, bytes);
        if (!r) return r.error();
        b = std::move(*r);
        return {};
    };
    if (auto s = up(k.parents_, parents.data(), parents.size() * 4); !s) return s;
    if (auto s = up(k.order_, lv.order.data(), lv.order.size() * 4); !s) return s;
    if (auto s = up(k.jointNodes_, jointNodes.data(), jointNodes.size() * 4); !s) return s;
    k.levelStart_ = lv.levelStart;
    k.nodes_ = parents.size();
    k.joints_ = jointNodes.size();
    return {};
}

Result<SkinSkeleton> SkinSkeleton::create(Context& context, std::span<const std::int32_t> parents,
                                          std::span<const std::uint32_t> jointNodes) {
    auto lv = analyzeHierarchy(parents);
    if (!lv) return lv.error();
    for (std::size_t j = 0; j < jointNodes.size(); ++j)
        if (jointNodes[j] >= parents.size())
            return makeError(Errc::index_out_of_range,
                             "joint " + std::to_string(j) + " names node " +
                                 std::to_string(jointNodes[j]) + ", but the skeleton has " +
                                 std::to_string(parents.size()) + " nodes");
    try {
        SkinSkeleton k;
        if (auto s = Impl::create(context, k, parents, jointNodes, *lv); !s) return s.error();
        return k;
    } catch (const std::bad_alloc&) {
        return makeError(Errc::device, "out of host memory while uploading a skeleton");
    }
}

Status poseAndSkinInto(Context& context, const SkinnedMesh& mesh, const SkinSkeleton& skeleton,
                       std::span<const VQM> locals, std::size_t instances,
                       const SkinTargets& targets) {
    const auto start = std::chrono::steady_clock::now();
    if (skeleton.jointCount() != mesh.jointCount())
        return makeError(Errc::size_mismatch,
                         "the skeleton has " + std::to_string(skeleton.jointCount()) +
                             " joints, the mesh's skin " + std::to_string(mesh.jointCount()));
    std::size_t n = 0;
    if (__builtin_mul_overflow(skeleton.nodeCount(), instances, &n) || locals.size() != n)
        return makeError(Errc::size_mismatch, "locals hold " + std::to_string(locals.size()) +
                                                  " transforms, expected " +
                                                  std::to_string(skeleton.nodeCount()) +
                                                  " nodes x " + std::to_string(instances));
    if (auto s = checkGlobals(locals, skeleton.nodeCount(), "node", "local transform"); !s)
        return s;
    if (auto s = checkTargetBuffers(context, mesh, instances, targets); !s) return s;
    PaletteSource src;
    src.skeleton = &skeleton;
    src.locals = locals;
    return runOnDevice(context, mesh, src, instances, targets, start);
}

Status skinInto(Context& context, const SkinnedMesh& mesh, std::span<const VQM> jointGlobals,
                std::size_t instances, const SkinTargets& targets) {
    const auto start = std::chrono::steady_clock::now();
    if (auto s = checkTargets(context, mesh, jointGlobals, instances, targets); !s) return s;
    return runOnDevice(context, mesh, {jointGlobals, {}}, instances, targets, start);
}

namespace {

Result<SkinnedBuffers> makeOutputs(Context& ctx, const SkinnedMesh& mesh, std::size_t instances,
                                   bool normals, bool tangents) {
    SkinnedBuffers out;
    const VkBufferUsageFlags usage = kShaderUsage | VK_BUFFER_USAGE_VERTEX_BUFFER_BIT;
    const auto make = [&](Buffer& b, VkDeviceSize perInstance) -> Status {
        auto r = Buffer::create(ctx, std::max<VkDeviceSize>(16, perInstance * instances), usage,
                                shaderMemory(ctx));
        if (!r) return r.error();
        b = std::move(*r);
        return {};
    };
    if (auto s = make(out.positions, mesh.positionBytes()); !s) return s.error();
    if (normals && mesh.hasNormals())
        if (auto s = make(out.normals, mesh.normalBytes()); !s) return s.error();
    if (tangents && mesh.hasTangents())
        if (auto s = make(out.tangents, mesh.tangentBytes()); !s) return s.error();
    return out;
}

SkinTargets targetsOf(const SkinnedBuffers& b) {
    return {{b.positions.handle(), 0}, {b.normals.handle(), 0}, {b.tangents.handle(), 0}};
}

}  // namespace

Result<SkinnedBuffers> skin(Context& context, const SkinnedMesh& mesh,
                            std::span<const VQM> jointGlobals, std::size_t instances, bool normals,
                            bool tangents) {
    auto out = makeOutputs(context, mesh, instances, normals, tangents);
    if (!out) return out.error();
    if (auto s = skinInto(context, mesh, jointGlobals, instances, targetsOf(*out)); !s)
        return s.error();
    return out;
}

Status SkinningJob::validate() const {
    return validateGpuJob(*this);
}

Status SkinningJob::run(Context& context) const {
    const auto start = std::chrono::steady_clock::now();
    if (auto s = validate(); !s) return s;
    if (mesh.vertexCount == 0 || instances == 0) {
        context.setLastRunStats(RunStats{});
        return {};
    }
    try {
        // With a host palette the inverse binds are not needed: the identity stands in.
        std::vector<Mat4<float>> identities;
        std::span<const Mat4<float>> binds = inverseBindMatrices;
        if (!palette.empty()) {
            identities.assign(jointCount, Mat4<float>(1.0f));
            binds = identities;
        }
        auto gm = SkinnedMesh::create(context, mesh, binds);
        if (!gm) return gm.error();
        auto out = makeOutputs(context, *gm, instances, !normals.empty(), !tangents.empty());
        if (!out) return out.error();
        HostOutputs host;
        host.buffers[0] = &out->positions;
        host.buffers[1] = &out->normals;
        host.buffers[2] = &out->tangents;
        host.data[0] = positions.data();
        host.data[1] = normals.data();
        host.data[2] = tangents.data();
        auto state = context.jobState<SkinningState>();
        if (!state) return state.error();
        RunStats stats;
        if (auto s = runSkinning(context, **state, *gm, {jointGlobals, palette}, instances,
                                 targetsOf(*out), &host, stats);
            !s) {
            (void)(*state)->submission.wait();
            return s;
        }
        stats.wallSeconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        context.setLastRunStats(stats);
    } catch (const std::bad_alloc&) {
        return makeError(Errc::device, "out of host memory while running the GPU skinning job");
    }
    return {};
}

}  // namespace vqm::gpu
