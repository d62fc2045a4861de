#include "vqm/gpu/local_to_model.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstddef>
#include <cstring>
#include <new>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "job_buffers.hpp"
#include "local_to_model_shader.hpp"
#include "shaders.hpp"
#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/compute.hpp"
#include "vqm/std430.hpp"

namespace vqm::gpu {
namespace {

// The shader's push constants and modes, shared with the skinning job's posing stage.
using local_to_model_shader::kModeJump;
using local_to_model_shader::kModeLevels;
using local_to_model_shader::kSpecMode;
using local_to_model_shader::PushConstants;

constexpr VkDeviceSize kTransformBytes = sizeof(VQMStd430);  // 80

// The cost of one dispatch (with the barrier after it) in units of one compose of one joint.
// Levels cost (levelCount - 1) dispatches + n composes, pointer jumping r dispatches + r n
// composes (n = instances x joints, r = ceil(log2 levelCount)), so pointer jumping wins when
// (levelCount - 1 - r) D > (r - 1) n. D comes from lavapipe (bench/NOTES.md, GPU hierarchy cost
// model); a discrete GPU, where a dispatch costs far more composes, only favours jumping more.
constexpr double kDispatchCostInComposes = 250.0;
// Past this many levels pointer jumping is used whatever the cost model says, so that no
// hierarchy ever costs a number of dispatches linear in its depth (a 100,000-deep chain takes 17
// rounds, however many instances). The price, on a device where dispatches are cheap: many
// instances of a very deep chain would run faster by levels (bench/NOTES.md, same section).
constexpr std::size_t kMaxLevelDispatches = 16384;

// A submission holds at most this many chunk-buffer budgets of transforms (in each ping-pong
// buffer); larger jobs take several submissions in a row, reusing the buffers.
constexpr std::size_t kBatchChunkBudgets = 8;

using job_buffers::align16;

class LocalToModelState final : public Context::JobState {
  public:
    static Result<std::unique_ptr<LocalToModelState>> create(Context& ctx) {
        auto s = std::make_unique<LocalToModelState>();
        auto layout = local_to_model_shader::createLayout(ctx);
        if (!layout) return layout.error();
        s->layout = std::move(*layout);
        if (auto st = job_buffers::createSubmission(ctx, s->timestamps, s->submission); !st)
            return st.error();
        return s;
    }

    Result<const ComputePipeline*> pipeline(const Context& ctx, std::uint32_t mode) {
        auto& slot = pipelines[mode];
        if (!slot) {
            auto p = local_to_model_shader::createPipeline(ctx, layout, mode);
            if (!p) return p.error();
            slot.emplace(std::move(*p));
        }
        return &*slot;
    }

    ComputeLayout layout;
    std::array<std::optional<ComputePipeline>, 2> pipelines;
    // The shader's buffers: shared memory (direct) or device-local (staging). data[1] only for
    // pointer jumping; index[0] the parent array (levels) or the pointer table (jumping),
    // index[1] the order (levels).
    std::array<Buffer, 2> data;
    std::array<Buffer, 2> index;
    std::array<MemoryUse, 4> use{};
    Buffer staging;  // staging path: transforms at 0, then index[0], index[1] at 16-byte offsets
    MemoryUse stagingUse{};
    TimestampQueries timestamps;
    DescriptorSets sets;
    Submission submission;  // destroyed first: it waits for the device
};

// The pointer table of pointer jumping: rounds blocks of `joints` entries, block r holding
// P_r (P_0 = parents, P_{r+1}[j] = P_r[P_r[j]], -1 past a root).
std::vector<std::int32_t> pointerTable(std::span<const std::int32_t> parents,
                                       std::uint32_t rounds) {
    const std::size_t n = parents.size();
    std::vector<std::int32_t> table(n * rounds);
    if (rounds == 0) return table;
    std::copy(parents.begin(), parents.end(), table.begin());
    for (std::uint32_t r = 1; r < rounds; ++r) {
        const std::int32_t* prev = table.data() + (r - 1) * n;
        std::int32_t* next = table.data() + r * n;
        for (std::size_t j = 0; j < n; ++j) next[j] = prev[j] < 0 ? -1 : prev[prev[j]];
    }
    return table;
}

// A result unpack() refuses (a NaN or infinity, which only a non-finite input leads to): as it
// is, so that non-finite values pass through as on the CPU, whose compose propagates them.
VQM raw(const VQMStd430& g) {
    Mat3<float> M;
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) M[c][r] = g.M[c][r];
    return VQM(VQM::Unchecked{}, Vec3<float>(g.v[0], g.v[1], g.v[2]),
               quatWXYZ(g.q[3], g.q[0], g.q[1], g.q[2]), M);
}

// One run's plan and its bookkeeping.
class Runner {
  public:
    Runner(Context& ctx, LocalToModelState& st, const LocalToModelJob<float>& job,
           const HierarchyLevels& lv, HierarchyStrategy strategy, RunStats& stats)
        : ctx_(ctx),
          st_(st),
          job_(job),
          lv_(lv),
          jump_(strategy == HierarchyStrategy::pointerJumping),
          stats_(stats) {}

    Status run() {
        joints_ = job_.parents.size();
        staged_ = !ctx_.directMemory();
        const VkDeviceSize instanceBytes = joints_ * kTransformBytes;
        const std::uint64_t maxBinding = ctx_.maxBindingBytes();
        if (instanceBytes > maxBinding)
            return makeError(Errc::unsupported,
                             "one instance of " + std::to_string(joints_) + " joints (" +
                                 std::to_string(instanceBytes) +
                                 " bytes) does not fit one storage binding of the device (" +
                                 std::to_string(maxBinding) + " bytes)");
        rounds_ = jump_ ? pointerJumpingRounds(lv_.levelCount()) : 0;
        if (jump_) {
            table_ = pointerTable(job_.parents, rounds_);
            if (table_.size() * sizeof(std::int32_t) > maxBinding)
                return makeError(Errc::unsupported,
                                 "the pointer-jumping table of " + std::to_string(rounds_) +
                                     " rounds of " + std::to_string(joints_) +
                                     " joints does not fit one storage binding; use levels");
        }

        // Instances per submission: within the batch budget. Instances per chunk: whole
        // instances within one binding; when a submission holds several chunks, their offsets
        // keep minStorageBufferOffsetAlignment (a power of two; 80 = 16 x 5 bytes a transform).
        const std::uint64_t budget = kBatchChunkBudgets * ctx_.options().chunkBytes;
        std::uint64_t perBatch = std::min<std::uint64_t>(
            job_.instances, std::max<std::uint64_t>(1, budget / instanceBytes));
        std::uint64_t perChunk = perBatch;
        if (const std::uint64_t fit = maxBinding / instanceBytes; perBatch > fit) {
            const std::uint64_t align =
                std::max<VkDeviceSize>(1, ctx_.limits().minStorageBufferOffsetAlignment);
            const std::uint64_t step = align / std::gcd(align, instanceBytes);
            if (fit >= step) {
                perChunk = fit / step * step;
                // Whole chunks per submission, except the last submission's tail.
                if (perBatch < job_.instances) perBatch = perBatch / perChunk * perChunk;
            } else {
                perChunk = perBatch = fit;  // one chunk per submission, at offset 0
            }
        }
        perChunk_ = static_cast<std::size_t>(perChunk);
        perBatch_ = static_cast<std::size_t>(perBatch);
        const std::size_t batches = (job_.instances + perBatch_ - 1) / perBatch_;
        const std::size_t chunks = (perBatch_ + perChunk_ - 1) / perChunk_;

        if (auto s = prepare(perBatch_ * instanceBytes, chunks); !s) return s;
        stats_.staged = staged_;
        stats_.chunks = chunks * batches;
        stats_.timed = st_.timestamps.supported();
        for (std::size_t b = 0; b < batches; ++b) {
            const std::size_t first = b * perBatch_;
            if (auto s = runBatch(first, std::min(perBatch_, job_.instances - first), b == 0); !s)
                return s;
        }
        if (stats_.dispatches == 0) stats_.timed = false;
        return {};
    }

  private:
    std::size_t chunkInstances(std::size_t batchInstances, std::size_t c) const {
        return std::min(perChunk_, batchInstances - c * perChunk_);
    }

    Status prepare(VkDeviceSize dataBytes, std::size_t chunks) {
        constexpr VkBufferUsageFlags kShaderUsage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                                    VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                                    VK_BUFFER_USAGE_TRANSFER_DST_BIT;
        const MemoryUse use = staged_ ? MemoryUse::device : MemoryUse::shared;
        indexBytes_[0] =
            jump_ ? table_.size() * sizeof(std::int32_t) : joints_ * sizeof(std::int32_t);
        indexBytes_[1] = jump_ ? 0 : joints_ * sizeof(std::uint32_t);
        for (std::size_t i = 0; i < 2; ++i) {
            if (i == 0 || jump_) {
                if (auto s = job_buffers::grow(ctx_, st_.data[i], dataBytes, kShaderUsage, use,
                                               st_.use[i]);
                    !s)
                    return s;
            }
            // A binding needs a buffer even when the table is empty (a forest of roots): >= 16.
            const VkDeviceSize ib = std::max<VkDeviceSize>(16, indexBytes_[i]);
            if (auto s =
                    job_buffers::grow(ctx_, st_.index[i], ib, kShaderUsage, use, st_.use[2 + i]);
                !s)
                return s;
        }
        indexOffset_[0] = align16(dataBytes);
        indexOffset_[1] = indexOffset_[0] + align16(indexBytes_[0]);
        if (staged_) {
            const VkDeviceSize need = indexOffset_[1] + std::max<VkDeviceSize>(16, indexBytes_[1]);
            if (auto s = job_buffers::grow(
                    ctx_, st_.staging, need,
                    VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                    MemoryUse::readback, st_.stagingUse);
                !s)
                return s;
        }
        if (auto s = job_buffers::growSets(ctx_, st_.sets, st_.layout, jump_ ? 2 * chunks : chunks);
            !s)
            return s;
        auto pipe = st_.pipeline(ctx_, jump_ ? kModeJump : kModeLevels);
        if (!pipe) return pipe.error();
        pipe_ = *pipe;

        // The index buffers are the same for every batch: written once.
        std::byte* dst0 = staged_ ? st_.staging.mapped() + indexOffset_[0] : st_.index[0].mapped();
        const VkDeviceSize off0 = staged_ ? indexOffset_[0] : 0;
        // No copy of 0 bytes: memcpy from an empty span's null data() is undefined (UBSan).
        if (indexBytes_[0] != 0) {
            if (jump_)
                std::memcpy(dst0, table_.data(), indexBytes_[0]);
            else
                std::memcpy(dst0, job_.parents.data(), indexBytes_[0]);
        }
        const Buffer& b0 = staged_ ? st_.staging : st_.index[0];
        if (auto s = b0.flush(off0, std::max<VkDeviceSize>(1, indexBytes_[0])); !s) return s;
        if (!jump_) {
            std::byte* dst1 =
                staged_ ? st_.staging.mapped() + indexOffset_[1] : st_.index[1].mapped();
            const VkDeviceSize off1 = staged_ ? indexOffset_[1] : 0;
            if (indexBytes_[1] != 0) std::memcpy(dst1, lv_.order.data(), indexBytes_[1]);
            const Buffer& b1 = staged_ ? st_.staging : st_.index[1];
            if (auto s = b1.flush(off1, std::max<VkDeviceSize>(1, indexBytes_[1])); !s) return s;
        }
        return {};
    }

    void writeSets(std::size_t batchInstances, std::size_t chunks) {
        const VkDeviceSize instanceBytes = joints_ * kTransformBytes;
        for (std::size_t c = 0; c < chunks; ++c) {
            const VkDeviceSize offset = c * perChunk_ * instanceBytes;
            const VkDeviceSize range = chunkInstances(batchInstances, c) * instanceBytes;
            const BufferBinding a{st_.data[0].handle(), offset, range};
            const BufferBinding i0{st_.index[0].handle(), 0, VK_WHOLE_SIZE};
            if (!jump_) {
                // Binding 1 is unused by the levels mode: the chunk's own range, so that no two
                // dispatches share a writable binding.
                st_.sets.write(c, {a, a, i0, {st_.index[1].handle(), 0, VK_WHOLE_SIZE}});
            } else {
                const BufferBinding b{st_.data[1].handle(), offset, range};
                st_.sets.write(2 * c, {a, b, i0, i0});      // even rounds: data[0] -> data[1]
                st_.sets.write(2 * c + 1, {b, a, i0, i0});  // odd rounds: data[1] -> data[0]
            }
        }
    }

    local_to_model_shader::Recording recording(std::size_t batchInstances) const {
        local_to_model_shader::Recording r;
        r.pipeline = pipe_;
        r.layout = &st_.layout;
        r.sets = &st_.sets;
        r.joints = static_cast<std::uint32_t>(joints_);
        r.instances = batchInstances;
        r.perChunk = perChunk_;
        r.maxInvocations = std::uint64_t(ctx_.maxGroupsPerDispatch()) * pipe_->workgroupSize();
        return r;
    }

    // One submission: instances [firstInstance, + batchInstances) packed in, composed, read back.
    Status runBatch(std::size_t firstInstance, std::size_t batchInstances, bool firstBatch) {
        const std::size_t chunks = (batchInstances + perChunk_ - 1) / perChunk_;
        const std::size_t n = batchInstances * joints_;
        const VkDeviceSize bytes = n * kTransformBytes;
        if (auto s = st_.submission.wait(); !s) return s;
        writeSets(batchInstances, chunks);

        // Inputs: packed straight into the shader's memory (direct) or the staging buffer.
        const Buffer& in = staged_ ? st_.staging : st_.data[0];
        auto* packed = reinterpret_cast<VQMStd430*>(in.mapped());
        const VQM* locals = job_.locals.data() + firstInstance * joints_;
        for (std::size_t e = 0; e < n; ++e) packed[e] = pack(locals[e]);
        if (auto s = in.flush(0, bytes); !s) return s;

        auto cbr = st_.submission.begin();
        if (!cbr) return cbr.error();
        const std::size_t dispatchesBefore = stats_.dispatches;
        recordBatch(*cbr, batchInstances, bytes, firstBatch);
        ++stats_.submissions;
        if (auto s = st_.submission.submit(); !s) return s;
        if (auto s = st_.submission.wait(); !s) return s;
        if (st_.timestamps.supported() && stats_.dispatches > dispatchesBefore) {
            auto t = st_.timestamps.elapsedSeconds(0, 1);
            if (!t) return t.error();
            stats_.kernelSeconds += *t;
        }
        return readResults(firstInstance, n);
    }

    // The batch's commands: the upload (staging), the dispatches between two timestamps, and
    // what makes the results visible to the host.
    void recordBatch(VkCommandBuffer cb, std::size_t batchInstances, VkDeviceSize bytes,
                     bool firstBatch) {
        const bool timed = st_.timestamps.supported();
        if (timed) st_.timestamps.reset(cb, 0, 2);
        if (staged_) recordUpload(cb, bytes, firstBatch);
        // BOTTOM_OF_PIPE: "begin" once the copies before it are done, "end" once the dispatches.
        if (timed) st_.timestamps.write(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0);
        const auto rec = recording(batchInstances);
        stats_.dispatches += jump_ ? local_to_model_shader::recordJumps(cb, rec, rounds_)
                                   : local_to_model_shader::recordLevels(cb, rec, lv_.levelStart);
        if (timed) st_.timestamps.write(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 1);
        if (staged_) {
            // Orders the last level's writes (or, with no dispatch, the upload) before the copy
            // out, and the upload's read of the staging buffer before the copy out overwrites it.
            memoryBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                          VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT,
                          VK_PIPELINE_STAGE_TRANSFER_BIT,
                          VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT);
            VkBufferCopy out{0, 0, bytes};
            vkCmdCopyBuffer(cb, result().handle(), st_.staging.handle(), 1, &out);
            // Makes the copied-out transforms visible to the host reads after the fence.
            memoryBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                          VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        } else {
            // Makes the shader's writes visible to the host reads after the fence.
            memoryBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                          VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        }
    }

    // Staging path: the batch's transforms (and, in the first batch, the index arrays) copied in.
    void recordUpload(VkCommandBuffer cb, VkDeviceSize bytes, bool firstBatch) {
        VkBufferCopy data{0, 0, bytes};
        vkCmdCopyBuffer(cb, st_.staging.handle(), st_.data[0].handle(), 1, &data);
        if (firstBatch) {
            for (std::size_t i = 0; i < 2; ++i) {
                if (indexBytes_[i] == 0) continue;
                VkBufferCopy idx{indexOffset_[i], 0, indexBytes_[i]};
                vkCmdCopyBuffer(cb, st_.staging.handle(), st_.index[i].handle(), 1, &idx);
            }
        }
        // Makes the uploaded transforms and index arrays visible to the dispatches.
        memoryBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                      VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
    }

    // The buffer the last round or level wrote.
    const Buffer& result() const { return st_.data[jump_ ? rounds_ % 2 : 0]; }

    Status readResults(std::size_t firstInstance, std::size_t n) {
        const Buffer& out = staged_ ? st_.staging : result();
        if (auto s = out.invalidate(0, n * kTransformBytes); !s) return s;
        const auto* results = reinterpret_cast<const VQMStd430*>(out.mapped());
        VQM* models = job_.models.data() + firstInstance * joints_;
        for (std::size_t e = 0; e < n; ++e) {
            if (auto t = unpack(results[e]))
                models[e] = *t;
            else
                models[e] = raw(results[e]);
        }
        return {};
    }

    Context& ctx_;
    LocalToModelState& st_;
    const LocalToModelJob<float>& job_;
    const HierarchyLevels& lv_;
    bool jump_ = false;
    RunStats& stats_;
    bool staged_ = false;
    std::size_t joints_ = 0;
    std::uint32_t rounds_ = 0;
    std::vector<std::int32_t> table_;
    std::size_t perChunk_ = 0, perBatch_ = 0;
    std::array<VkDeviceSize, 2> indexBytes_{};
    std::array<VkDeviceSize, 2> indexOffset_{};
    const ComputePipeline* pipe_ = nullptr;
};

}  // namespace

namespace local_to_model_shader {

Result<ComputeLayout> createLayout(const Context& ctx) {
    constexpr VkDescriptorType S = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    return ComputeLayout::create(ctx, {S, S, S, S}, sizeof(PushConstants));
}

Result<ComputePipeline> createPipeline(const Context& ctx, const ComputeLayout& layout,
                                       std::uint32_t mode) {
    const std::array<SpecConstant, 1> constants{{{kSpecMode, mode}}};
    return ComputePipeline::create(ctx, layout, shaders::localToModel(), constants);
}

namespace {

// Dispatches `invocations` invocations in pieces of at most r.maxInvocations.
std::size_t dispatch(VkCommandBuffer cb, const Recording& r, PushConstants push,
                     std::uint64_t invocations) {
    const std::uint32_t wg = r.pipeline->workgroupSize();
    push.count = static_cast<std::uint32_t>(invocations);
    std::size_t dispatches = 0;
    for (std::uint64_t base = 0; base < invocations; base += r.maxInvocations) {
        push.base = static_cast<std::uint32_t>(base);
        r.layout->push(cb, push);
        const std::uint64_t n = std::min(r.maxInvocations, invocations - base);
        vkCmdDispatch(cb, static_cast<std::uint32_t>(groupCount(n, wg)), 1, 1);
        ++dispatches;
    }
    return dispatches;
}

// Orders one level (or round) before the next: the next reads what this one wrote (a
// parent's model transform, or the round's output), and in pointer jumping it overwrites
// the buffer this one read (the ping-pong input of two rounds ago is the next output).
void levelBarrier(VkCommandBuffer cb) {
    memoryBarrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                  VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                  VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
}

}  // namespace

std::size_t recordLevels(VkCommandBuffer cb, const Recording& r,
                         std::span<const std::uint32_t> levelStart) {
    std::size_t dispatches = 0;
    for (std::size_t d = 1; d + 1 < levelStart.size(); ++d) {
        if (d > 1) levelBarrier(cb);
        PushConstants push;
        push.joints = r.joints;
        push.levelFirst = levelStart[d];
        push.levelSize = levelStart[d + 1] - levelStart[d];
        for (std::size_t c = 0; c < r.chunks(); ++c) {
            r.pipeline->bind(cb, *r.layout, (*r.sets)[c]);
            dispatches +=
                dispatch(cb, r, push, std::uint64_t(r.chunkInstances(c)) * push.levelSize);
        }
    }
    return dispatches;
}

std::size_t recordJumps(VkCommandBuffer cb, const Recording& r, std::uint32_t rounds) {
    std::size_t dispatches = 0;
    for (std::uint32_t round = 0; round < rounds; ++round) {
        if (round > 0) levelBarrier(cb);
        PushConstants push;
        push.joints = r.joints;
        push.levelSize = r.joints;
        push.pointerFirst = round * r.joints;
        for (std::size_t c = 0; c < r.chunks(); ++c) {
            r.pipeline->bind(cb, *r.layout, (*r.sets)[2 * c + (round % 2)]);
            dispatches += dispatch(cb, r, push, std::uint64_t(r.chunkInstances(c)) * r.joints);
        }
    }
    return dispatches;
}

}  // namespace local_to_model_shader

const char* hierarchyStrategyName(HierarchyStrategy strategy) noexcept {
    switch (strategy) {
        case HierarchyStrategy::automatic:
            return "automatic";
        case HierarchyStrategy::levels:
            return "levels";
        case HierarchyStrategy::pointerJumping:
            return "pointer-jumping";
    }
    return "unknown";
}

std::uint32_t pointerJumpingRounds(std::size_t levelCount) noexcept {
    std::uint32_t r = 0;
    while (r < 64 && (std::uint64_t(1) << r) < levelCount) ++r;
    return r;
}

HierarchyStrategy chooseHierarchyStrategy(std::size_t levelCount, std::size_t joints,
                                          std::size_t instances) noexcept {
    const std::uint32_t r = pointerJumpingRounds(levelCount);
    if (levelCount <= 1 + r) return HierarchyStrategy::levels;  // no dispatch to save
    if (levelCount - 1 > kMaxLevelDispatches) return HierarchyStrategy::pointerJumping;
    const double saved = double(levelCount - 1 - r) * kDispatchCostInComposes;
    const double extra = double(r - 1) * double(joints) * double(instances);
    return saved > extra ? HierarchyStrategy::pointerJumping : HierarchyStrategy::levels;
}

Status validate(const LocalToModelJob<float>& job, const LocalToModelOptions& options) {
    if (options.strategy != HierarchyStrategy::automatic &&
        options.strategy != HierarchyStrategy::levels &&
        options.strategy != HierarchyStrategy::pointerJumping)
        return makeError(Errc::unsupported, "unknown HierarchyStrategy");
    return job.validate();
}

namespace {

// The strategy a run takes: the asked one, or automatic's choice where its pointer table fits
// one binding (past that, levels still work).
HierarchyStrategy strategyFor(const Context& context, const LocalToModelJob<float>& job,
                              const HierarchyLevels& lv, HierarchyStrategy asked) {
    if (asked != HierarchyStrategy::automatic) return asked;
    const HierarchyStrategy chosen =
        chooseHierarchyStrategy(lv.levelCount(), job.parents.size(), job.instances);
    const std::uint64_t tableBytes = std::uint64_t(pointerJumpingRounds(lv.levelCount())) *
                                     job.parents.size() * sizeof(std::int32_t);
    return tableBytes > context.maxBindingBytes() ? HierarchyStrategy::levels : chosen;
}

}  // namespace

Status run(Context& context, const LocalToModelJob<float>& job,
           const LocalToModelOptions& options) {
    const auto start = std::chrono::steady_clock::now();
    if (auto s = validate(job, options); !s) return s;
    return job_buffers::runTimed(
        context, start, "the GPU local-to-model job", [&](RunStats& stats) -> Status {
            if (job.locals.empty()) return {};
            std::optional<HierarchyLevels> own;
            const HierarchyLevels* lv = job.levels;
            if (lv == nullptr) {
                own = analyzeHierarchy(job.parents).value();  // validate() proved it succeeds
                lv = &*own;
            }
            const HierarchyStrategy chosen = strategyFor(context, job, *lv, options.strategy);
            auto state = context.jobState<LocalToModelState>();
            if (!state) return state.error();
            Runner runner(context, **state, job, *lv, chosen, stats);
            if (auto s = runner.run(); !s) {
                (void)(*state)->submission.wait();  // leave no submission pending on failure
                return s;
            }
            return {};
        });
}

}  // namespace vqm::gpu
