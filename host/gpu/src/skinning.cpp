#include "vqm/gpu/skinning.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <limits>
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
        auto hl = local_to_model_shader::createLayout(ctx);
        if (!hl) return hl.error();
        s->hierarchyLayout = std::move(*hl);
        auto hp = local_to_model_shader::createPipeline(ctx, s->hierarchyLayout,
                                                        local_to_model_shader::kModeLevels);
        if (!hp) return hp.error();
        s->hierarchyPipe.emplace(std::move(*hp));
        if (auto st = job_buffers::createSubmission(ctx, s->timestamps, s->submission); !st)
            return st.error();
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
    bool localsMapped = false;  // with a skeleton: the caller wrote them (SkinRecorder::mapLocals)
};

// The buffer the host writes a run's input into, made large enough for `bytes`: `globals`
// (shader memory) when the palette is made on the device, else the palette itself; on the
// staging path the upload buffer that is copied into it.
Result<const Buffer*> ensureInputBuffer(const Context& ctx, SkinningState& st, VkDeviceSize bytes,
                                        bool onDevice) {
    if (onDevice)
        if (auto s = st.globals.ensure(ctx, bytes, kShaderUsage, shaderMemory(ctx)); !s)
            return s.error();
    if (!ctx.directMemory()) {
        if (auto s =
                st.upload.ensure(ctx, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::upload);
            !s)
            return s.error();
        return &st.upload.buffer;
    }
    return onDevice ? &st.globals.buffer : &st.palette.buffer;
}

// One run: posing (with a skeleton), palette (unless given) and skinning of every instance, in
// one submission. run() reads as its steps: plan the chunks, upload the inputs, record posing,
// palette and skinning, submit, and copy host outputs back.
class SkinRunner {
  public:
    SkinRunner(Context& ctx, SkinningState& st, const SkinnedMesh& mesh, PaletteSource src,
               std::size_t instances, const SkinTargets& targets, const HostOutputs* host,
               RunStats& stats)
        : ctx_(ctx),
          st_(st),
          mesh_(mesh),
          src_(src),
          sk_(src.skeleton),
          instances_(instances),
          targets_(targets),
          host_(host),
          stats_(stats) {}

    // The recording form: plans, writes the inputs into the state's buffers and records
    // everything into the caller's `cb`, without timestamps or a final barrier (the caller's).
    Status recordInto(VkCommandBuffer cb) {
        if (auto s = prepare(); !s) return s;
        if (V_ != 0 && instances_ != 0) record(cb, false);
        return {};
    }

    // The blocking form: the recording form into the state's own submission, submitted and
    // waited for, then the timestamps and the host outputs.
    Status run() {
        if (auto s = prepare(); !s) return s;
        if (V_ == 0 || instances_ == 0) return {};
        auto cbr = st_.submission.begin();
        if (!cbr) return cbr.error();
        const bool timed = st_.timestamps.supported();
        if (timed) st_.timestamps.reset(*cbr, 0, 2);
        record(*cbr, timed);
        recordOutputs(*cbr);
        ++stats_.submissions;
        if (auto s = st_.submission.submit(); !s) return s;
        if (auto s = st_.submission.wait(); !s) return s;
        if (timed) {
            auto t = st_.timestamps.elapsedSeconds(0, 1);
            if (!t) return t.error();
            stats_.kernelSeconds = *t;
            stats_.timed = true;
        }
        return readHostOutputs();
    }

  private:
    using I = SkinnedMesh::Impl;
    using SK = SkinSkeleton::Impl;

    // The plan, the inputs in the state's buffers, its descriptor sets and pipeline.
    Status prepare() {
        stats_.staged = !ctx_.directMemory();
        if (V_ == 0 || instances_ == 0) return {};
        if (auto s = planLimits(); !s) return s;
        if (auto s = planPalette(); !s) return s;
        if (auto s = planHierarchy(); !s) return s;
        planSkin();
        if (auto s = uploadInputs(); !s) return s;
        return prepareState();
    }

    // The upload (staging path), posing, palette and skinning, with the barriers between them.
    void record(VkCommandBuffer cb, bool timed) {
        if (stats_.staged) recordUpload(cb);
        if (timed) st_.timestamps.write(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0);
        if (sk_) recordPose(cb);
        if (onDevice_) recordPalette(cb);
        recordSkin(cb);
        if (timed) st_.timestamps.write(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 1);
        stats_.chunks = hierarchyChunks_ + paletteChunks_ + skinChunks_;
    }

    Error skeletonTooLarge() const {
        return makeError(Errc::unsupported, "one instance of the skeleton (" + std::to_string(N_) +
                                                " nodes) does not fit one storage binding");
    }

    // The binding, dispatch and palette limits every chunk keeps.
    Status planLimits() {
        maxBinding_ = ctx_.maxBindingBytes();
        const std::uint64_t slack = bindSlack(ctx_);
        if (maxBinding_ <= 2 * slack)
            return makeError(Errc::unsupported, "storage bindings are too small for skinning");
        L_ = maxBinding_ - slack;  // what a chunk may use of one binding
        if (J_ * kPaletteBytes > L_ || J_ * kInverseBindBytes > maxBinding_)
            return makeError(Errc::unsupported,
                             "one instance's palette of " + std::to_string(J_) +
                                 " joints does not fit one storage binding of the device (" +
                                 std::to_string(maxBinding_) + " bytes)");
        wg_ = ctx_.workgroupSize();
        maxGroupsX_ = ctx_.maxGroupsPerDispatch();
        maxGroupsY_ =
            std::min<std::uint64_t>(maxGroupsX_, ctx_.limits().maxComputeWorkGroupCount[1]);
        return {};
    }

    // Palette chunks: entries within one binding of globals and of palette, and one dispatch;
    // with a skeleton, whole instances (binding 0 holds all their nodes).
    Status planPalette() {
        perPalette_ = std::max<std::uint64_t>(
            1, std::min({L_ / kPaletteBytes, L_ / kGlobalBytes, maxGroupsX_ * wg_}));
        if (sk_) {
            const std::uint64_t perInstances = std::min(
                {L_ / (N_ * kGlobalBytes), L_ / (J_ * kPaletteBytes), maxGroupsX_ * wg_ / J_});
            if (perInstances == 0) return skeletonTooLarge();
            perPalette_ = perInstances * J_;
        }
        paletteChunks_ = onDevice_ ? (entries_ + perPalette_ - 1) / perPalette_ : 0;
        return {};
    }

    // Hierarchy chunks (skeleton only): whole instances within one binding, at offsets that keep
    // minStorageBufferOffsetAlignment (local_to_model.comp indexes from its binding's start).
    Status planHierarchy() {
        perHierarchy_ = instances_;
        if (!sk_) return {};
        const std::uint64_t instanceBytes = N_ * kGlobalBytes;
        const std::uint64_t fit = maxBinding_ / instanceBytes;
        if (fit == 0) return skeletonTooLarge();
        if (instances_ > fit) {
            const std::uint64_t align =
                std::max<VkDeviceSize>(1, ctx_.limits().minStorageBufferOffsetAlignment);
            const std::uint64_t step = align / std::gcd(align, instanceBytes);
            if (fit < step)
                return makeError(Errc::unsupported,
                                 "skeleton instances cannot be chunked at the device's offset "
                                 "alignment; pose fewer instances a call");
            perHierarchy_ = fit / step * step;
        }
        hierarchyChunks_ =
            static_cast<std::size_t>((instances_ + perHierarchy_ - 1) / perHierarchy_);
        return {};
    }

    // Skin chunks: a vertex range of the mesh within one binding per attribute and per output
    // and one dispatch row; whole-mesh chunks then take as many instances as fit.
    void planSkin() {
        const std::uint64_t inVertex = 16 * G_;
        const std::uint64_t outVertex = doT_ ? 16 : 12;
        Vc_ = std::min({V_, L_ / inVertex, L_ / outVertex, maxGroupsX_ * wg_});
        Ic_ = 1;
        if (Vc_ == V_)
            Ic_ = std::max<std::uint64_t>(
                1, std::min({std::uint64_t(instances_), L_ / (V_ * outVertex),
                             L_ / (J_ * kPaletteBytes), maxGroupsY_}));
        vertexChunks_ = (V_ + Vc_ - 1) / Vc_;
        instanceChunks_ = (instances_ + Ic_ - 1) / Ic_;
        skinChunks_ = static_cast<std::size_t>(vertexChunks_ * instanceChunks_);
    }

    // The run's inputs (the locals, the globals or the palette) into shader memory, directly or
    // into the upload buffer; and the readback buffer of host outputs on the staging path.
    Status uploadInputs() {
        const VkDeviceSize paletteBytes = entries_ * kPaletteBytes;
        inputBytes_ = sk_ ? N_ * instances_ * kGlobalBytes
                          : (onDevice_ ? entries_ * kGlobalBytes : paletteBytes);
        if (auto s = st_.palette.ensure(ctx_, paletteBytes, kShaderUsage,
                                        onDevice_ ? MemoryUse::device : shaderMemory(ctx_));
            !s)
            return s;
        auto input = ensureInputBuffer(ctx_, st_, inputBytes_, onDevice_);
        if (!input) return input.error();
        const Buffer& inputHost = **input;
        auto* packed = reinterpret_cast<VQMStd430*>(inputHost.mapped());
        if (sk_) {
            if (!src_.localsMapped)
                for (std::size_t e = 0; e < src_.locals.size(); ++e)
                    packed[e] = pack(src_.locals[e]);
        } else if (onDevice_)
            for (std::size_t e = 0; e < entries_; ++e) packed[e] = pack(src_.globals[e]);
        else
            std::memcpy(inputHost.mapped(), src_.palette.data(), inputBytes_);
        if (auto s = inputHost.flush(0, inputBytes_); !s) return s;

        // Host outputs on the staging path: copied into one readback buffer.
        outBytes_ = {V_ * instances_ * 12, doN_ ? V_ * instances_ * 12 : 0,
                     doT_ ? V_ * instances_ * 16 : 0};
        readOffset_ = {0, outBytes_[0], outBytes_[0] + outBytes_[1]};
        copyBack_ = host_ != nullptr && stats_.staged;
        if (copyBack_)
            return st_.readback.ensure(ctx_, readOffset_[2] + outBytes_[2],
                                       VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::readback);
        return {};
    }

    const Buffer& inputTarget() const {
        return onDevice_ ? st_.globals.buffer : st_.palette.buffer;
    }

    // Descriptor sets for every chunk and the skinning pipeline, once the last run is done.
    Status prepareState() {
        if (auto s = st_.submission.wait(); !s) return s;
        if (auto s =
                job_buffers::growSets(ctx_, st_.paletteSets, st_.paletteLayout, paletteChunks_);
            !s)
            return s;
        if (auto s = job_buffers::growSets(ctx_, st_.skinSets, st_.skinLayout, skinChunks_); !s)
            return s;
        if (auto s = job_buffers::growSets(ctx_, st_.hierarchySets, st_.hierarchyLayout,
                                           hierarchyChunks_);
            !s)
            return s;
        auto pipe = st_.skinPipeline(ctx_, static_cast<std::uint32_t>(K_), doN_, doT_);
        if (!pipe) return pipe.error();
        skinPipe_ = *pipe;
        return {};
    }

    void recordUpload(VkCommandBuffer cb) {
        VkBufferCopy c{0, 0, inputBytes_};
        vkCmdCopyBuffer(cb, st_.upload.buffer.handle(), inputTarget().handle(), 1, &c);
        // Makes the uploaded globals, locals or palette visible to the dispatches (the posing
        // stage also overwrites the locals in place).
        memoryBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                      VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
    }

    // Posing: the levels of the local-to-model job, recorded by its own function, in place in
    // `globals` (chunk c: its instances' nodes).
    void recordPose(VkCommandBuffer cb) {
        const VkDeviceSize instanceBytes = N_ * kGlobalBytes;
        for (std::size_t c = 0; c < hierarchyChunks_; ++c) {
            const std::uint64_t ni = std::min(perHierarchy_, instances_ - c * perHierarchy_);
            const BufferBinding data{st_.globals.buffer.handle(), c * perHierarchy_ * instanceBytes,
                                     ni * instanceBytes};
            // Binding 1 is unused by the levels mode: the chunk's own range, as in
            // local_to_model.cpp.
            st_.hierarchySets.write(c, {data,
                                        data,
                                        {SK::parents(*sk_).handle(), 0, VK_WHOLE_SIZE},
                                        {SK::order(*sk_).handle(), 0, VK_WHOLE_SIZE}});
        }
        local_to_model_shader::Recording r;
        r.pipeline = &*st_.hierarchyPipe;
        r.layout = &st_.hierarchyLayout;
        r.sets = &st_.hierarchySets;
        r.joints = static_cast<std::uint32_t>(N_);
        r.instances = instances_;
        r.perChunk = static_cast<std::size_t>(perHierarchy_);
        r.maxInvocations = maxGroupsX_ * wg_;
        stats_.dispatches += local_to_model_shader::recordLevels(cb, r, SK::levelStart(*sk_));
        // Makes the model transforms visible to the palette dispatches.
        memoryBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
    }

    void recordPalette(VkCommandBuffer cb) {
        const BufferBinding ib{I::inverseBinds(mesh_).handle(), 0, J_ * kInverseBindBytes};
        const BufferBinding map{sk_ ? SK::jointNodes(*sk_).handle() : I::identity(mesh_).handle(),
                                0, std::max<VkDeviceSize>(16, J_ * 4)};
        const VkBuffer globals = st_.globals.buffer.handle();
        for (std::size_t c = 0; c < paletteChunks_; ++c) {
            const std::uint64_t first = c * perPalette_;
            const std::uint64_t n = std::min(perPalette_, entries_ - first);
            // Binding 0: the chunk's entries (first = its first entry's joint), or with a
            // skeleton its instances' nodes (chunks are whole instances, first = 0).
            const Bound g = sk_ ? bindAt(ctx_, globals, first / J_ * N_ * kGlobalBytes,
                                         n / J_ * N_ * kGlobalBytes, 16)
                                : bindAt(ctx_, globals, first * kGlobalBytes, n * kGlobalBytes, 16);
            const Bound p = bindAt(ctx_, st_.palette.buffer.handle(), first * kPaletteBytes,
                                   n * kPaletteBytes, 16);
            st_.paletteSets.write(c, {g.binding, ib, p.binding, map});
            st_.palettePipe->bind(cb, st_.paletteLayout, st_.paletteSets[c]);
            PalettePush push;
            push.count = static_cast<std::uint32_t>(n);
            push.joints = static_cast<std::uint32_t>(J_);
            push.first = static_cast<std::uint32_t>(first % J_);  // the joint of entry 0
            push.globalsSkip = g.skip;
            push.paletteSkip = p.skip;
            push.nodes = static_cast<std::uint32_t>(N_);
            st_.paletteLayout.push(cb, push);
            vkCmdDispatch(cb, static_cast<std::uint32_t>(groupCount(n, wg_)), 1, 1);
            ++stats_.dispatches;
        }
        // Makes the palette visible to the skinning dispatches that read it.
        memoryBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
    }

    void recordSkin(VkCommandBuffer cb) {
        std::size_t set = 0;
        for (std::uint64_t ic = 0; ic < instanceChunks_; ++ic)
            for (std::uint64_t vc = 0; vc < vertexChunks_; ++vc, ++set)
                recordSkinChunk(cb, set, ic * Ic_, std::min(Ic_, instances_ - ic * Ic_), vc * Vc_,
                                std::min(Vc_, V_ - vc * Vc_));
    }

    // Instances [i0, i0 + ni) of vertices [v0, v0 + nv), on descriptor set `set`.
    void recordSkinChunk(VkCommandBuffer cb, std::size_t set, std::uint64_t i0, std::uint64_t ni,
                         std::uint64_t v0, std::uint64_t nv) {
        const BufferBinding none{st_.dummy.buffer.handle(), 0, 16};
        const std::uint64_t o0 = i0 * V_ + v0;        // first output element
        const std::uint64_t no = (ni - 1) * V_ + nv;  // output elements spanned
        const auto in = [&](const Buffer& b, std::uint64_t perVertex) {
            return bindAt(ctx_, b.handle(), v0 * perVertex, nv * perVertex, 16);
        };
        const auto out = [&](const SkinTarget& t, std::uint64_t perVertex) {
            return bindAt(ctx_, t.buffer, t.offset + o0 * perVertex, no * perVertex, 4);
        };
        const Bound pos = in(I::positions(mesh_), 16);
        const Bound nrm = mesh_.hasNormals() && doN_ ? in(I::normals(mesh_), 16) : Bound{none, 0};
        const Bound tan = mesh_.hasTangents() && doT_ ? in(I::tangents(mesh_), 16) : Bound{none, 0};
        const Bound jnt = in(I::joints(mesh_), G_ * 16);
        const Bound wts = in(I::weights(mesh_), G_ * 16);
        const Bound pal = bindAt(ctx_, st_.palette.buffer.handle(), i0 * J_ * kPaletteBytes,
                                 ni * J_ * kPaletteBytes, 16);
        const Bound op = out(targets_.positions, 12);
        const Bound on = doN_ ? out(targets_.normals, 12) : Bound{none, 0};
        const Bound ot = doT_ ? out(targets_.tangents, 16) : Bound{none, 0};
        st_.skinSets.write(set, {pos.binding, nrm.binding, tan.binding, jnt.binding, wts.binding,
                                 pal.binding, op.binding, on.binding, ot.binding});
        skinPipe_->bind(cb, st_.skinLayout, st_.skinSets[set]);
        SkinPush push;
        push.vertexCount = static_cast<std::uint32_t>(nv);
        push.instanceCount = static_cast<std::uint32_t>(ni);
        push.joints = static_cast<std::uint32_t>(J_);
        push.outStride = static_cast<std::uint32_t>(V_);
        push.positionSkip = pos.skip;
        push.normalSkip = nrm.skip;
        push.tangentSkip = tan.skip;
        push.jointSkip = jnt.skip;
        push.paletteSkip = pal.skip;
        push.outPositionSkip = op.skip;
        push.outNormalSkip = on.skip;
        push.outTangentSkip = ot.skip;
        st_.skinLayout.push(cb, push);
        vkCmdDispatch(cb, static_cast<std::uint32_t>(groupCount(nv, wg_)),
                      static_cast<std::uint32_t>(ni), 1);
        ++stats_.dispatches;
    }

    void recordOutputs(VkCommandBuffer cb) {
        if (copyBack_) {
            // Orders the skinning writes before the copies out of the targets.
            memoryBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                          VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
            for (int k = 0; k < 3; ++k) {
                if (outBytes_[k] == 0) continue;
                VkBufferCopy c{0, readOffset_[k], outBytes_[k]};
                vkCmdCopyBuffer(cb, host_->buffers[k]->handle(), st_.readback.buffer.handle(), 1,
                                &c);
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
    }

    Status readHostOutputs() {
        if (host_ == nullptr) return {};
        for (int k = 0; k < 3; ++k) {
            if (outBytes_[k] == 0) continue;
            const Buffer& from = copyBack_ ? st_.readback.buffer : *host_->buffers[k];
            const VkDeviceSize off = copyBack_ ? readOffset_[k] : 0;
            if (auto s = from.invalidate(off, outBytes_[k]); !s) return s;
            std::memcpy(host_->data[k], from.mapped() + off, outBytes_[k]);
        }
        return {};
    }

    Context& ctx_;
    SkinningState& st_;
    const SkinnedMesh& mesh_;
    PaletteSource src_;
    const SkinSkeleton* sk_;
    std::uint64_t instances_;
    const SkinTargets& targets_;
    const HostOutputs* host_;
    RunStats& stats_;

    const std::uint64_t V_ = mesh_.vertexCount(), J_ = mesh_.jointCount(),
                        K_ = mesh_.influencesPerVertex();
    const std::uint64_t G_ = (K_ + 3) / 4;  // joint and weight vec4s a vertex on the device
    const std::uint64_t N_ = sk_ ? sk_->nodeCount() : J_;  // transforms an instance in `globals`
    const std::uint64_t entries_ = J_ * instances_;
    const bool onDevice_ = src_.palette.empty();
    const bool doN_ = targets_.normals.buffer != VK_NULL_HANDLE;
    const bool doT_ = targets_.tangents.buffer != VK_NULL_HANDLE;

    std::uint64_t maxBinding_ = 0, L_ = 0, maxGroupsX_ = 0, maxGroupsY_ = 0;
    std::uint32_t wg_ = 0;
    std::uint64_t perPalette_ = 0, perHierarchy_ = 0, Vc_ = 0, Ic_ = 0;
    std::uint64_t vertexChunks_ = 0, instanceChunks_ = 0;
    std::size_t paletteChunks_ = 0, hierarchyChunks_ = 0, skinChunks_ = 0;
    VkDeviceSize inputBytes_ = 0;
    std::array<VkDeviceSize, 3> outBytes_{}, readOffset_{};
    bool copyBack_ = false;
    const ComputePipeline* skinPipe_ = nullptr;
};

// One run: posing, palette and skinning of every instance, in one submission.
Status runSkinning(Context& ctx, SkinningState& st, const SkinnedMesh& mesh, PaletteSource src,
                   std::size_t instances, const SkinTargets& targets, const HostOutputs* host,
                   RunStats& stats) {
    return SkinRunner(ctx, st, mesh, src, instances, targets, host, stats).run();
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
    return validateFinite<float>(jointGlobals, mesh.jointCount(), "joint", "joint global");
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

// runSkinning into device targets (and from them into `host`, when given), then the run's stats
// (wall time from `start`); on failure no submission is left pending.
Status runOnDevice(Context& context, const SkinnedMesh& mesh, PaletteSource src,
                   std::size_t instances, const SkinTargets& targets, const HostOutputs* host,
                   std::chrono::steady_clock::time_point start) {
    auto state = context.jobState<SkinningState>();
    if (!state) return state.error();
    RunStats stats;
    if (auto s = runSkinning(context, **state, mesh, src, instances, targets, host, stats); !s) {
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

namespace {

// The skeleton against the mesh, and nodes x instances; the node-instance count, or an error.
Result<std::size_t> checkPoseShape(const SkinnedMesh& mesh, const SkinSkeleton& skeleton,
                                   std::size_t instances) {
    if (skeleton.jointCount() != mesh.jointCount())
        return makeError(Errc::size_mismatch,
                         "the skeleton has " + std::to_string(skeleton.jointCount()) +
                             " joints, the mesh's skin " + std::to_string(mesh.jointCount()));
    std::size_t n = 0;
    if (__builtin_mul_overflow(skeleton.nodeCount(), instances, &n))
        return makeError(Errc::size_mismatch, "node count times instances overflows");
    return n;
}

Status checkPose(const Context& context, const SkinnedMesh& mesh, const SkinSkeleton& skeleton,
                 std::span<const VQM> locals, std::size_t instances, const SkinTargets& targets) {
    auto n = checkPoseShape(mesh, skeleton, instances);
    if (!n) return n.error();
    if (locals.size() != *n)
        return makeError(Errc::size_mismatch, "locals hold " + std::to_string(locals.size()) +
                                                  " transforms, expected " +
                                                  std::to_string(skeleton.nodeCount()) +
                                                  " nodes x " + std::to_string(instances));
    if (auto s = validateFinite<float>(locals, skeleton.nodeCount(), "node", "local transform"); !s)
        return s;
    return checkTargetBuffers(context, mesh, instances, targets);
}

PaletteSource poseSource(const SkinSkeleton& skeleton, std::span<const VQM> locals) {
    PaletteSource src;
    src.skeleton = &skeleton;
    src.locals = locals;
    return src;
}

}  // namespace

Status poseAndSkinInto(Context& context, const SkinnedMesh& mesh, const SkinSkeleton& skeleton,
                       std::span<const VQM> locals, std::size_t instances,
                       const SkinTargets& targets) {
    const auto start = std::chrono::steady_clock::now();
    if (auto s = checkPose(context, mesh, skeleton, locals, instances, targets); !s) return s;
    return runOnDevice(context, mesh, poseSource(skeleton, locals), instances, targets, nullptr,
                       start);
}

struct SkinRecorder::Impl {
    Context* ctx = nullptr;
    FrameRingOptions ring;
    std::vector<std::unique_ptr<SkinningState>> slots;
    std::vector<std::size_t> mappedNodes;  // per slot: locals its last mapLocals made room for

    Status record(VkCommandBuffer cb, std::uint64_t frame, const SkinnedMesh& mesh,
                  PaletteSource src, std::size_t instances, const SkinTargets& targets) {
        if (cb == VK_NULL_HANDLE)
            return makeError(Errc::invalid_argument, "SkinRecorder: null command buffer");
        SkinningState& st = *slots[static_cast<std::size_t>(frame % slots.size())];
        RunStats stats;
        try {
            return SkinRunner(*ctx, st, mesh, src, instances, targets, nullptr, stats)
                .recordInto(cb);
        } catch (const std::bad_alloc&) {
            return makeError(Errc::device, "out of host memory while recording skinning");
        }
    }
};

Result<SkinRecorder> SkinRecorder::create(Context& context, const FrameRingOptions& ring) {
    if (ring.framesInFlight == 0)
        return makeError(Errc::invalid_argument, "SkinRecorder: a ring of 0 frames");
    auto impl = std::make_unique<Impl>();
    impl->ctx = &context;
    impl->ring = ring;
    for (std::uint32_t i = 0; i < ring.framesInFlight; ++i) {
        auto st = SkinningState::create(context);
        if (!st) return st.error();
        impl->slots.push_back(std::move(*st));
    }
    impl->mappedNodes.assign(ring.framesInFlight, 0);
    return SkinRecorder(std::move(impl));
}

Status SkinRecorder::recordSkin(VkCommandBuffer cb, std::uint64_t frame, const SkinnedMesh& mesh,
                                std::span<const VQM> jointGlobals, std::size_t instances,
                                const SkinTargets& targets) {
    if (auto s = checkTargets(*impl_->ctx, mesh, jointGlobals, instances, targets); !s) return s;
    return impl_->record(cb, frame, mesh, {jointGlobals, {}}, instances, targets);
}

Status SkinRecorder::recordPoseAndSkin(VkCommandBuffer cb, std::uint64_t frame,
                                       const SkinnedMesh& mesh, const SkinSkeleton& skeleton,
                                       std::span<const VQM> locals, std::size_t instances,
                                       const SkinTargets& targets) {
    if (auto s = checkPose(*impl_->ctx, mesh, skeleton, locals, instances, targets); !s) return s;
    return impl_->record(cb, frame, mesh, poseSource(skeleton, locals), instances, targets);
}

Result<std::span<VQMStd430>> SkinRecorder::mapLocals(std::uint64_t frame,
                                                     const SkinSkeleton& skeleton,
                                                     std::size_t instances) {
    std::size_t n = 0;
    if (__builtin_mul_overflow(skeleton.nodeCount(), instances, &n) ||
        n > std::numeric_limits<std::size_t>::max() / kGlobalBytes)
        return makeError(Errc::size_mismatch, "node count times instances overflows");
    const std::size_t slot = static_cast<std::size_t>(frame % impl_->slots.size());
    impl_->mappedNodes[slot] = 0;
    try {
        auto buffer = ensureInputBuffer(*impl_->ctx, *impl_->slots[slot], n * kGlobalBytes, true);
        if (!buffer) return buffer.error();
        impl_->mappedNodes[slot] = n;
        return std::span<VQMStd430>(reinterpret_cast<VQMStd430*>((*buffer)->mapped()), n);
    } catch (const std::bad_alloc&) {
        return makeError(Errc::device, "out of host memory while mapping locals");
    }
}

Status SkinRecorder::recordMappedPoseAndSkin(VkCommandBuffer cb, std::uint64_t frame,
                                             const SkinnedMesh& mesh, const SkinSkeleton& skeleton,
                                             std::size_t instances, const SkinTargets& targets) {
    auto n = checkPoseShape(mesh, skeleton, instances);
    if (!n) return n.error();
    const std::size_t mapped =
        impl_->mappedNodes[static_cast<std::size_t>(frame % impl_->slots.size())];
    if (*n > mapped)
        return makeError(Errc::invalid_argument,
                         "frame " + std::to_string(frame) + " needs " + std::to_string(*n) +
                             " mapped locals, but its slot's mapLocals made room for " +
                             std::to_string(mapped));
    if (auto s = checkTargetBuffers(*impl_->ctx, mesh, instances, targets); !s) return s;
    PaletteSource src = poseSource(skeleton, {});
    src.localsMapped = true;
    return impl_->record(cb, frame, mesh, src, instances, targets);
}

SkinRecorder::SkinRecorder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SkinRecorder::SkinRecorder(SkinRecorder&&) noexcept = default;
SkinRecorder& SkinRecorder::operator=(SkinRecorder&&) noexcept = default;
SkinRecorder::~SkinRecorder() = default;

Status skinInto(Context& context, const SkinnedMesh& mesh, std::span<const VQM> jointGlobals,
                std::size_t instances, const SkinTargets& targets) {
    const auto start = std::chrono::steady_clock::now();
    if (auto s = checkTargets(context, mesh, jointGlobals, instances, targets); !s) return s;
    return runOnDevice(context, mesh, {jointGlobals, {}}, instances, targets, nullptr, start);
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

Status run(Context& context, const SkinningJob<float>& job) {
    const auto start = std::chrono::steady_clock::now();
    if (auto s = job.validate(); !s) return s;
    if (job.method != SkinningMethod::linear)
        return makeError(Errc::unsupported,
                         "dual-quaternion skinning runs on the CPU reference only; the device "
                         "kernel is linear blend skinning");
    if (job.mesh.vertexCount == 0 || job.instances == 0) {
        context.setLastRunStats(RunStats{});
        return {};
    }
    try {
        // With a host palette the inverse binds are not needed: the identity stands in.
        std::vector<Mat4<float>> identities;
        std::span<const Mat4<float>> binds = job.inverseBindMatrices;
        if (!job.palette.empty()) {
            identities.assign(job.jointCount, Mat4<float>(1.0f));
            binds = identities;
        }
        auto gm = SkinnedMesh::create(context, job.mesh, binds);
        if (!gm) return gm.error();
        auto out =
            makeOutputs(context, *gm, job.instances, !job.normals.empty(), !job.tangents.empty());
        if (!out) return out.error();
        HostOutputs host;
        host.buffers[0] = &out->positions;
        host.buffers[1] = &out->normals;
        host.buffers[2] = &out->tangents;
        host.data[0] = job.positions.data();
        host.data[1] = job.normals.data();
        host.data[2] = job.tangents.data();
        return runOnDevice(context, *gm, {job.jointGlobals, job.palette}, job.instances,
                           targetsOf(*out), &host, start);
    } catch (const std::bad_alloc&) {
        return makeError(Errc::device, "out of host memory while running the GPU skinning job");
    }
}

}  // namespace vqm::gpu
