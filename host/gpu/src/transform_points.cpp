#include "vqm/gpu/transform_points.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstddef>
#include <cstring>
#include <exception>
#include <new>
#include <string>
#include <vector>

#include "job_buffers.hpp"
#include "transform_points_shader.hpp"
#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/compute.hpp"
#include "vqm/std430.hpp"

namespace vqm::gpu {
namespace {

using transform_points_shader::Variant;

// Ring sizes. Direct: the host fills chunk k+1 while the device transforms chunk k and the host
// drains k-1. Staging: chunk k+1 is copied in while k is transformed and k-1 copied out (three
// slots busy at once), and a fourth lets the host work on one slot while two steps are queued.
constexpr std::size_t kDirectSlots = 3;
constexpr std::size_t kStagingSlots = 4;
constexpr std::size_t kMaxSlots = 4;

using job_buffers::align16;

class TransformPointsState final : public Context::JobState {
  public:
    struct Slot {
        Buffer points;   // the shader's buffers: shared memory (direct) or device-local (staging)
        Buffer normals;  // empty when no run so far had normals
        Buffer staging;  // staging path: points at 0, normals at normalOffset
        VkDeviceSize pointBytes = 0, normalBytes = 0, normalOffset = 0;
        bool staged = false;
    };

    static Result<std::unique_ptr<TransformPointsState>> create(Context& ctx) {
        auto s = std::make_unique<TransformPointsState>();
        auto layout = transform_points_shader::createLayout(ctx);
        if (!layout) return layout.error();
        s->layout = std::move(*layout);
        if (auto st = transform_points_shader::createParamsAndDummy(
                ctx, sizeof(transform_points_shader::ParamsStd430), s->params, s->dummy);
            !st)
            return st.error();
        auto ts = TimestampQueries::create(ctx, 2 * kMaxSlots);
        if (!ts) return ts.error();
        s->timestamps = std::move(*ts);
        auto sets = DescriptorSets::create(ctx, s->layout, kMaxSlots);
        if (!sets) return sets.error();
        s->sets = std::move(*sets);
        for (std::size_t i = 0; i < kMaxSlots; ++i) {
            auto sub = Submission::create(ctx);
            if (!sub) return sub.error();
            s->submissions[i] = std::move(*sub);
        }
        return s;
    }

    Result<const ComputePipeline*> pipeline(const Context& ctx, Variant v) {
        return pipelines.get(ctx, layout, v);
    }

    // Makes the first `count` slots hold chunks of `pointBytes` (+ `normalBytes`) on the path
    // asked for, reusing buffers that are large enough.
    Status ensureSlots(const Context& ctx, std::size_t count, VkDeviceSize pointBytes,
                       VkDeviceSize normalBytes, bool staged) {
        constexpr VkBufferUsageFlags kShaderUsage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                                    VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                                    VK_BUFFER_USAGE_TRANSFER_DST_BIT;
        const MemoryUse use = staged ? MemoryUse::device : MemoryUse::shared;
        for (std::size_t i = 0; i < count; ++i) {
            Slot& s = slots[i];
            if (s.staged != staged) s = Slot{};
            s.staged = staged;
            if (s.pointBytes < pointBytes) {
                s.points = {};  // free before allocating: memory stays bounded by one ring
                auto b = Buffer::create(ctx, pointBytes, kShaderUsage, use);
                if (!b) return b.error();
                s.points = std::move(*b);
                s.pointBytes = pointBytes;
            }
            if (s.normalBytes < normalBytes) {
                s.normals = {};
                auto b = Buffer::create(ctx, normalBytes, kShaderUsage, use);
                if (!b) return b.error();
                s.normals = std::move(*b);
                s.normalBytes = normalBytes;
            }
            if (staged) {
                const VkDeviceSize offset = align16(s.pointBytes);
                const VkDeviceSize need = offset + s.normalBytes;
                if (!s.staging || s.staging.size() < need) {
                    s.staging = {};
                    auto b = Buffer::create(
                        ctx, need,
                        VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                        MemoryUse::readback);
                    if (!b) return b.error();
                    s.staging = std::move(*b);
                }
                s.normalOffset = offset;
            }
        }
        return {};
    }

    Status waitAll() {
        for (auto& sub : submissions)
            if (auto s = sub.wait(); !s) return s;
        return {};
    }

    ComputeLayout layout;
    transform_points_shader::Pipelines pipelines;
    Buffer params;
    Buffer dummy;  // bound to the normal binding of runs without normals; never accessed
    TimestampQueries timestamps;
    DescriptorSets sets;
    std::array<Slot, kMaxSlots> slots;
    std::array<Submission, kMaxSlots> submissions;  // destroyed first: they wait for the device
    std::array<bool, kMaxSlots> timed{};            // submission i wrote timestamps 2i, 2i+1
};

// Points [first, first + count) of `src` into `dst` with stride `ds` (3 or 4): a memcpy when
// the strides agree, else a gather of x, y, z. The last record's w is not read (it may lie past
// the end of the caller's array).
void gather(const StridedPoints<const float>& src, std::size_t first, std::size_t count, float* dst,
            std::uint32_t ds) {
    const float* s = src.data + first * src.stride;
    if (src.stride == ds) {
        std::memcpy(dst, s, ((count - 1) * ds + 3) * sizeof(float));
        if (ds == 4) dst[(count - 1) * 4 + 3] = 0.0f;
        return;
    }
    for (std::size_t i = 0; i < count; ++i) {
        const float* p = s + i * src.stride;
        float* o = dst + i * ds;
        o[0] = p[0];
        o[1] = p[1];
        o[2] = p[2];
        if (ds == 4) o[3] = 0.0f;
    }
}

// The inverse: x, y, z of each record into `dst`, leaving the rest of its records alone. A
// memcpy when the strides agree and the device's extra components are the caller's own
// (`wholeRecords`: stride 3, or in place where the shader passed w through).
void scatter(const float* src, std::uint32_t ds, const StridedPoints<float>& dst, std::size_t first,
             std::size_t count, bool wholeRecords) {
    float* d = dst.data + first * dst.stride;
    if (dst.stride == ds && (ds == 3 || wholeRecords)) {
        std::memcpy(d, src, ((count - 1) * ds + 3) * sizeof(float));
        return;
    }
    for (std::size_t i = 0; i < count; ++i) {
        const float* p = src + i * ds;
        float* o = d + i * dst.stride;
        o[0] = p[0];
        o[1] = p[1];
        o[2] = p[2];
    }
}

// One run's plan and its bookkeeping.
class Runner {
  public:
    Runner(Context& ctx, TransformPointsState& st, const TransformPointsJob<float>& job,
           const TransformPointsOptions& options, RunStats& stats)
        : ctx_(ctx), st_(st), job_(job), options_(options), stats_(stats) {}

    Status run() {
        const std::size_t n = job_.input.count;
        staged_ = !ctx_.directMemory();
        ps_ = job_.input.stride == 4 ? 4u : 3u;
        ns_ = job_.normalsIn.count == 0 ? 0u : (job_.normalsIn.stride == 4 ? 4u : 3u);
        ppi_ = options_.pointsPerInvocation != 0 ? options_.pointsPerInvocation
                                                 : defaultPointsPerInvocation(ctx_.deviceInfo());
        const std::uint64_t pb = ps_ * sizeof(float), nb = ns_ * sizeof(float);

        // Points per chunk: within one binding, one dispatch and the chunk budget.
        std::uint64_t perChunk = n;
        perChunk = std::min<std::uint64_t>(perChunk, ctx_.maxBindingBytes() / pb);
        if (nb != 0) perChunk = std::min<std::uint64_t>(perChunk, ctx_.maxBindingBytes() / nb);
        perChunk = std::min<std::uint64_t>(
            perChunk, std::max<std::uint64_t>(1, ctx_.options().chunkBytes / (pb + nb)));
        perChunk = std::min<std::uint64_t>(
            perChunk, std::uint64_t(ctx_.maxGroupsPerDispatch()) * ctx_.workgroupSize() * ppi_);
        if (perChunk == 0)
            return makeError(Errc::unsupported, "the device's binding limit is below one point");
        // A kernel of P > 1 points per invocation transforms whole runs of P points, past the
        // chunk's count in its last invocation: chunks of a whole number of runs, so that the
        // chunk buffers (perChunk points) hold the padding. Where a binding holds fewer than P
        // points, one point per invocation.
        if (perChunk < ppi_) ppi_ = 1;
        perChunk -= perChunk % ppi_;
        perChunk_ = static_cast<std::size_t>(perChunk);
        chunks_ = (n + perChunk_ - 1) / perChunk_;
        slots_ = std::min(staged_ ? kStagingSlots : kDirectSlots, chunks_);
        // Without slot reuse the host never has to step in between: one submission does it all.
        single_ = chunks_ <= slots_;

        if (auto s = st_.waitAll(); !s) return s;
        if (auto s = st_.ensureSlots(ctx_, slots_, perChunk_ * pb, perChunk_ * nb, staged_); !s)
            return s;
        auto pipe =
            st_.pipeline(ctx_, {ps_, options_.form == TransformForm::affine ? 1u : 0u, ns_, ppi_});
        if (!pipe) return pipe.error();
        pipe_ = *pipe;
        if (auto s = writeParams(); !s) return s;
        for (std::size_t i = 0; i < slots_; ++i) {
            const auto& slot = st_.slots[i];
            st_.sets.write(i, {{st_.params.handle()},
                               {slot.points.handle()},
                               {ns_ != 0 ? slot.normals.handle() : st_.dummy.handle()}});
        }
        st_.timed.fill(false);

        stats_.staged = staged_;
        stats_.chunks = chunks_;
        stats_.timed = st_.timestamps.supported();
        return staged_ ? runStaged() : runDirect();
    }

  private:
    std::size_t first(std::size_t c) const { return c * perChunk_; }
    std::size_t count(std::size_t c) const {
        return std::min(perChunk_, job_.input.count - first(c));
    }

    Status writeParams() {
        // validate() proved M invertible when there are normals.
        return transform_points_shader::writeParams(
            st_.params, 0, transform_points_shader::params(job_.transform, ns_ != 0));
    }

    // Host side of chunk c: inputs into the slot's mapped memory (staging buffer or, on the
    // direct path, the shader's own buffers).
    Status writeInput(std::size_t c) {
        const auto& slot = st_.slots[c % slots_];
        const std::size_t f = first(c), k = count(c);
        const Buffer& pts = staged_ ? slot.staging : slot.points;
        gather(job_.input, f, k, reinterpret_cast<float*>(pts.mapped()), ps_);
        if (auto s = pts.flush(0, k * ps_ * sizeof(float)); !s) return s;
        if (ns_ != 0) {
            const Buffer& nrm = staged_ ? slot.staging : slot.normals;
            const VkDeviceSize off = staged_ ? slot.normalOffset : 0;
            gather(job_.normalsIn, f, k, reinterpret_cast<float*>(nrm.mapped() + off), ns_);
            if (auto s = nrm.flush(off, k * ns_ * sizeof(float)); !s) return s;
        }
        return {};
    }

    Status readOutput(std::size_t c) {
        const auto& slot = st_.slots[c % slots_];
        const std::size_t f = first(c), k = count(c);
        const Buffer& pts = staged_ ? slot.staging : slot.points;
        if (auto s = pts.invalidate(0, k * ps_ * sizeof(float)); !s) return s;
        scatter(reinterpret_cast<const float*>(pts.mapped()), ps_, job_.output, f, k,
                sameArray(job_.input, job_.output));
        if (ns_ != 0) {
            const Buffer& nrm = staged_ ? slot.staging : slot.normals;
            const VkDeviceSize off = staged_ ? slot.normalOffset : 0;
            if (auto s = nrm.invalidate(off, k * ns_ * sizeof(float)); !s) return s;
            scatter(reinterpret_cast<const float*>(nrm.mapped() + off), ns_, job_.normalsOut, f, k,
                    sameArray(job_.normalsIn, job_.normalsOut));
        }
        return {};
    }

    // Records the dispatch of chunk c, with timestamps around it when `first`/`last` of the
    // submission's dispatches.
    void recordDispatch(VkCommandBuffer cb, std::size_t c, std::size_t sub, bool firstInSub,
                        bool lastInSub) {
        const auto q = static_cast<std::uint32_t>(2 * sub);
        // BOTTOM_OF_PIPE: "begin" once all earlier work (the barrier's copies included) is done,
        // "end" once the dispatch is.
        if (firstInSub) st_.timestamps.write(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, q);
        transform_points_shader::recordDispatch(cb, *pipe_, st_.layout, st_.sets[c % slots_],
                                                count(c), ppi_);
        ++stats_.dispatches;
        if (lastInSub) {
            st_.timestamps.write(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, q + 1);
            st_.timed[sub] = st_.timestamps.supported();
        }
    }

    Result<VkCommandBuffer> begin(std::size_t sub) {
        if (auto s = finish(sub); !s) return s.error();
        auto cb = st_.submissions[sub].begin();
        if (!cb) return cb.error();
        st_.timestamps.reset(*cb, static_cast<std::uint32_t>(2 * sub), 2);
        return *cb;
    }

    Status submit(std::size_t sub) {
        ++stats_.submissions;
        return st_.submissions[sub].submit();
    }

    // Waits for submission `sub` and adds its kernel time.
    Status finish(std::size_t sub) {
        if (auto s = st_.submissions[sub].wait(); !s) return s;
        if (st_.timed[sub]) {
            st_.timed[sub] = false;
            const auto q = static_cast<std::uint32_t>(2 * sub);
            auto t = st_.timestamps.elapsedSeconds(q, q + 1);
            if (!t) return t.error();
            stats_.kernelSeconds += *t;
        }
        return {};
    }

    Status finishAll() {
        for (std::size_t i = 0; i < slots_; ++i)
            if (auto s = finish(i); !s) return s;
        return {};
    }

    // Direct path: step k dispatches chunk k on slot k % S, whose memory the host filled.
    Status runDirect() {
        if (single_) {
            for (std::size_t c = 0; c < chunks_; ++c)
                if (auto s = writeInput(c); !s) return s;
            auto cb = begin(0);
            if (!cb) return cb.error();
            for (std::size_t c = 0; c < chunks_; ++c)
                recordDispatch(*cb, c, 0, c == 0, c + 1 == chunks_);
            // Makes the shader's writes visible to the host reads after the fence.
            memoryBarrier(*cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                          VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
            if (auto s = submit(0); !s) return s;
            if (auto s = finish(0); !s) return s;
            for (std::size_t c = 0; c < chunks_; ++c)
                if (auto s = readOutput(c); !s) return s;
            return {};
        }
        std::size_t retired = 0;
        for (std::size_t c = 0; c < chunks_; ++c) {
            const std::size_t sub = c % slots_;
            if (c >= slots_) {
                // Slot c % S still holds chunk c - S: wait for it and drain it before refilling.
                if (auto s = finish(sub); !s) return s;
                if (auto s = readOutput(retired++); !s) return s;
            }
            if (auto s = writeInput(c); !s) return s;
            auto cb = begin(sub);
            if (!cb) return cb.error();
            recordDispatch(*cb, c, sub, true, true);
            // Makes the shader's writes visible to the host reads after the fence.
            memoryBarrier(*cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                          VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
            if (auto s = submit(sub); !s) return s;
        }
        for (; retired < chunks_; ++retired) {
            if (auto s = finish(retired % slots_); !s) return s;
            if (auto s = readOutput(retired); !s) return s;
        }
        return {};
    }

    void recordCopies(VkCommandBuffer cb, std::size_t c, bool toDevice) {
        const auto& slot = st_.slots[c % slots_];
        const VkDeviceSize k = count(c);
        VkBufferCopy pts{0, 0, k * ps_ * sizeof(float)};
        if (toDevice)
            vkCmdCopyBuffer(cb, slot.staging.handle(), slot.points.handle(), 1, &pts);
        else
            vkCmdCopyBuffer(cb, slot.points.handle(), slot.staging.handle(), 1, &pts);
        if (ns_ != 0) {
            if (toDevice) {
                VkBufferCopy nrm{slot.normalOffset, 0, k * ns_ * sizeof(float)};
                vkCmdCopyBuffer(cb, slot.staging.handle(), slot.normals.handle(), 1, &nrm);
            } else {
                VkBufferCopy nrm{0, slot.normalOffset, k * ns_ * sizeof(float)};
                vkCmdCopyBuffer(cb, slot.normals.handle(), slot.staging.handle(), 1, &nrm);
            }
        }
    }

    // Staging step s (s = -1 .. chunks): copy chunk s+1 in, transform chunk s, copy chunk s-1
    // out. The three touch three different slots, so nothing orders them within the step and
    // the device may overlap the copies with the dispatch.
    void recordStagingStep(VkCommandBuffer cb, std::ptrdiff_t s, std::size_t sub) {
        const auto n = static_cast<std::ptrdiff_t>(chunks_);
        if (s >= 0 && s < n) {
            const auto c = static_cast<std::size_t>(s);
            recordDispatch(cb, c, sub, !single_ || c == 0, !single_ || c + 1 == chunks_);
        }
        if (s + 1 < n) recordCopies(cb, static_cast<std::size_t>(s + 1), true);
        if (s >= 1 && s - 1 < n) recordCopies(cb, static_cast<std::size_t>(s - 1), false);
        // Orders this step before the next: a chunk copied in before the dispatch that reads
        // it, a chunk's dispatch before the copy that takes it out, and every read of a slot
        // before the copy or dispatch that reuses it.
        memoryBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                      VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_SHADER_WRITE_BIT,
                      VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                      VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT |
                          VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
        if (s >= 1 && s - 1 < n) {
            // Makes the copied-out chunk visible to the host reads after the fence.
            memoryBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                          VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        }
    }

    Status runStaged() {
        const auto n = static_cast<std::ptrdiff_t>(chunks_);
        if (single_) {
            for (std::size_t c = 0; c < chunks_; ++c)
                if (auto s = writeInput(c); !s) return s;
            auto cb = begin(0);
            if (!cb) return cb.error();
            for (std::ptrdiff_t s = -1; s <= n; ++s) recordStagingStep(*cb, s, 0);
            if (auto s = submit(0); !s) return s;
            if (auto s = finish(0); !s) return s;
            for (std::size_t c = 0; c < chunks_; ++c)
                if (auto s = readOutput(c); !s) return s;
            return {};
        }
        // Step s runs on submission (s + 1) % S. Chunk c is finished by step c + 1.
        const auto subOf = [this](std::ptrdiff_t s) {
            return static_cast<std::size_t>(s + 1) % slots_;
        };
        std::size_t retired = 0;
        for (std::ptrdiff_t s = -1; s <= n; ++s) {
            const std::ptrdiff_t in = s + 1;  // the chunk this step copies in
            if (in < n) {
                const auto c = static_cast<std::size_t>(in);
                if (c >= slots_) {
                    // Slot c % S still holds chunk c - S: wait for the step that copied it out.
                    const std::size_t old = c - slots_;
                    if (auto st = finish(subOf(static_cast<std::ptrdiff_t>(old) + 1)); !st)
                        return st;
                    if (auto st = readOutput(old); !st) return st;
                    retired = old + 1;
                }
                if (auto st = writeInput(c); !st) return st;
            }
            const std::size_t sub = subOf(s);
            auto cb = begin(sub);
            if (!cb) return cb.error();
            recordStagingStep(*cb, s, sub);
            if (auto st = submit(sub); !st) return st;
        }
        for (; retired < chunks_; ++retired) {
            if (auto st = finish(subOf(static_cast<std::ptrdiff_t>(retired) + 1)); !st) return st;
            if (auto st = readOutput(retired); !st) return st;
        }
        return finishAll();
    }

    Context& ctx_;
    TransformPointsState& st_;
    const TransformPointsJob<float>& job_;
    const TransformPointsOptions& options_;
    RunStats& stats_;
    bool staged_ = false;
    bool single_ = false;
    std::uint32_t ps_ = 3, ns_ = 0, ppi_ = 1;
    std::size_t perChunk_ = 0, chunks_ = 0, slots_ = 0;
    const ComputePipeline* pipe_ = nullptr;
};

}  // namespace

std::uint32_t defaultPointsPerInvocation(const DeviceInfo& device) noexcept {
    return device.type == DeviceType::cpu ? 8u : 1u;
}

Status validate(const TransformPointsJob<float>& job, const TransformPointsOptions& options) {
    if (options.form != TransformForm::quaternion && options.form != TransformForm::affine)
        return makeError(Errc::invalid_argument, "unknown TransformForm");
    const std::uint32_t ppi = options.pointsPerInvocation;
    if (ppi != 0 && ppi != 1 && ppi != 4 && ppi != 8 && ppi != 16)
        return makeError(Errc::invalid_argument,
                         "pointsPerInvocation must be 0 (default), 1, 4, 8 or 16");
    return job.validate();
}

Status run(Context& context, const TransformPointsJob<float>& job,
           const TransformPointsOptions& options) {
    const auto start = std::chrono::steady_clock::now();
    if (auto s = validate(job, options); !s) return s;
    return job_buffers::runTimed(
        context, start, "the GPU point transform", [&](RunStats& stats) -> Status {
            if (job.input.count == 0) return {};
            auto state = context.jobState<TransformPointsState>();
            if (!state) return state.error();
            Runner runner(context, **state, job, options, stats);
            if (auto s = runner.run(); !s) {
                (void)(*state)->waitAll();  // leave no submission pending on failure
                return s;
            }
            return {};
        });
}

}  // namespace vqm::gpu
