// Linear blend skinning on a Vulkan device: vqm::SkinningJob<float> (vqm/skinning.hpp) run on
// the device for host arrays (gpu::run), and a device-resident API for a renderer (a mesh
// uploaded once, skinned into buffers that stay on the device).
//
// Per run, the device first computes the palette once per joint per instance from the joint
// globals (skin_palette.comp: toMatrix(global) * inverseBind, and the inverse transpose for
// normals, as vqm::makeSkinPalette), then skins every vertex of every instance
// (skin.comp), in one submission for all instances. Joint globals come from the host
// (skinInto, skin, gpu::run: e.g. a local-to-model job's output), or poseAndSkinInto poses
// the skeleton from local transforms on the device first, in the same submission.
//
// Limits: any vertex and instance count (chunked at maxStorageBufferRange and
// maxComputeWorkGroupCount, ContextOptions::maxBindingBytes / maxGroupsPerDispatch lower them for
// tests); up to kMaxSkinInfluences influences a vertex; one instance's palette (96 bytes a joint)
// and the inverse bind matrices (48 bytes a joint) must each fit one storage binding (1.3 million
// joints where a binding holds 128 MiB), otherwise Errc::unsupported. Everything else is bounded
// by device memory.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/record.hpp"
#include "vqm/gpu/vk.hpp"
#include "vqm/result.hpp"
#include "vqm/skinning.hpp"
#include "vqm/std430.hpp"
#include "vqm/vqm.hpp"

namespace vqm::gpu {

// A skinned mesh (and its skin's inverse bind matrices) uploaded to the device once. Validated
// on creation exactly as vqm::SkinningJob validates a mesh (joint indices, weights), so skinning
// it later checks nothing per vertex. Move-only; destroy before its Context.
class SkinnedMesh {
  public:
    // inverseBindMatrices.size() is the skin's joint count (affine: bottom row 0 0 0 1, finite).
    static Result<SkinnedMesh> create(Context& context, const SkinnedMeshView& mesh,
                                      std::span<const Mat4<float>> inverseBindMatrices);

    SkinnedMesh() = default;
    SkinnedMesh(SkinnedMesh&&) noexcept = default;
    SkinnedMesh& operator=(SkinnedMesh&&) noexcept = default;

    std::size_t vertexCount() const noexcept { return vertexCount_; }
    std::size_t jointCount() const noexcept { return jointCount_; }
    std::uint32_t influencesPerVertex() const noexcept { return influences_; }
    bool hasNormals() const noexcept { return hasNormals_; }
    bool hasTangents() const noexcept { return hasTangents_; }

    // Bytes one instance's skinned output takes in each target: positions and normals packed
    // float x, y, z (12 a vertex), tangents float x, y, z, w (16 a vertex).
    VkDeviceSize positionBytes() const noexcept { return 12 * VkDeviceSize(vertexCount_); }
    VkDeviceSize normalBytes() const noexcept { return 12 * VkDeviceSize(vertexCount_); }
    VkDeviceSize tangentBytes() const noexcept { return 16 * VkDeviceSize(vertexCount_); }

    struct Impl;  // the buffers, for host/gpu/src/skinning.cpp

  private:
    friend struct Impl;
    std::size_t vertexCount_ = 0, jointCount_ = 0;
    std::uint32_t influences_ = 0;
    bool hasNormals_ = false, hasTangents_ = false;
    // skin.comp's layout: a vec4 a vertex for positions, normals, tangents; joints (uvec4) and
    // weights (vec4, divided by their sum) in groups of 4; inverse binds as AffineStd430 rows;
    // the identity joint-to-node map of skin_palette.comp.
    Buffer positions_, normals_, tangents_, joints_, weights_, inverseBinds_, identity_;
};

// A skeleton uploaded once for posing on the device: the node hierarchy (parents[n] = -1 for a
// root, else a node index; any order, validated as a forest) and jointNodes[j], the node of skin
// joint j (glTF skin.joints). Move-only; destroy before its Context.
class SkinSkeleton {
  public:
    static Result<SkinSkeleton> create(Context& context, std::span<const std::int32_t> parents,
                                       std::span<const std::uint32_t> jointNodes);

    SkinSkeleton() = default;
    SkinSkeleton(SkinSkeleton&&) noexcept = default;
    SkinSkeleton& operator=(SkinSkeleton&&) noexcept = default;

    std::size_t nodeCount() const noexcept { return nodes_; }
    std::size_t jointCount() const noexcept { return joints_; }

    struct Impl;  // for host/gpu/src/skinning.cpp

  private:
    std::size_t nodes_ = 0, joints_ = 0;
    std::vector<std::uint32_t> levelStart_;  // vqm::HierarchyLevels::levelStart
    Buffer parents_, order_, jointNodes_;
};

// Where skinned output goes in a buffer the caller owns: created with
// VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, offset a multiple of 4, holding instances x
// SkinnedMesh::*Bytes() from `offset` on (refused when even the buffer's memory requirement
// cannot hold that; Vulkan does not tell the exact size, which stays the caller's contract).
// Instance i's vertex v lands at element i * vertexCount + v. A null buffer skips that output
// (positions are required).
struct SkinTarget {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceSize offset = 0;
};
struct SkinTargets {
    SkinTarget positions;
    SkinTarget normals;   // needs a mesh with normals
    SkinTarget tangents;  // needs a mesh with tangents
};

// Skins `instances` poses of `mesh` into the caller's buffers, in one submission, and waits for
// it. jointGlobals holds mesh.jointCount() model-space joint transforms per instance,
// instance-major (NaN or infinity refused, as by vqm::makeSkinPalette). On return the device is
// done; the writes are made visible to any later device access (and the host) by a barrier.
// Errors: size_mismatch (also a target too small), non_finite, invalid_argument (a target
// misaligned, missing positions, normals or tangents asked of a mesh without them), unsupported (a
// limit above), device.
Status skinInto(Context& context, const SkinnedMesh& mesh, std::span<const VQM> jointGlobals,
                std::size_t instances, const SkinTargets& targets);

// Poses and skins in one submission: the model transforms of every node of every instance from
// locals[i * nodeCount + n] (the levels of gpu::run for a LocalToModelJob, recorded by the same
// function, same shader and law), joint j's
// global = model of node jointNodes[j], then palette and skinning as skinInto. Nothing comes back
// to the host in between. Errors as skinInto, plus size_mismatch (locals, or a skeleton with
// another joint count than the mesh), non_finite (a local), unsupported (one instance of the
// skeleton larger than a storage binding, or instance chunks that cannot keep the device's
// offset alignment).
Status poseAndSkinInto(Context& context, const SkinnedMesh& mesh, const SkinSkeleton& skeleton,
                       std::span<const VQM> locals, std::size_t instances,
                       const SkinTargets& targets);

// The recording forms of skinInto and poseAndSkinInto, under the contract of vqm/gpu/record.hpp:
// the same validation, plan, inputs and commands (one implementation: the blocking calls record
// the same commands into their own submission), recorded into the caller's command buffer, the
// outputs written into the caller's SkinTargets. Per-frame inputs (the joint globals or locals)
// are written at record time into the buffers of frame slot frame % ring.framesInFlight; each
// slot keeps its own buffers and descriptor sets.
//
// Creation: the first frame of a slot at a given mesh, skeleton and instance count (or more
// instances than before, or new outputs) creates the slot's buffers, descriptor sets and the
// skinning pipeline of that variant; every later frame at no larger a size creates nothing
// (gpu::creationCount() unchanged). ring.maxDispatchesPerFrame is not used here.
//
// Errors: those of skinInto / poseAndSkinInto, Errc::invalid_argument for a null command buffer;
// on any error nothing is recorded.
class SkinRecorder {
  public:
    static Result<SkinRecorder> create(Context& context, const FrameRingOptions& ring);

    SkinRecorder(SkinRecorder&&) noexcept;
    SkinRecorder& operator=(SkinRecorder&&) noexcept;
    ~SkinRecorder();

    Status recordSkin(VkCommandBuffer cb, std::uint64_t frame, const SkinnedMesh& mesh,
                      std::span<const VQM> jointGlobals, std::size_t instances,
                      const SkinTargets& targets);
    Status recordPoseAndSkin(VkCommandBuffer cb, std::uint64_t frame, const SkinnedMesh& mesh,
                             const SkinSkeleton& skeleton, std::span<const VQM> locals,
                             std::size_t instances, const SkinTargets& targets);

    // The engine's form of recordPoseAndSkin, whose record time does not grow with the
    // instances: the caller writes the frame's locals straight into the slot's mapped memory
    // and record copies nothing.
    //
    // mapLocals(frame, skeleton, instances) returns the nodeCount x instances locals of slot
    // frame % framesInFlight (entry i * nodeCount + n, vqm::pack of the VQM), host-visible and
    // mapped; the caller writes every entry (after waiting for the slot's previous frame, as for
    // record), then recordMappedPoseAndSkin(cb, frame, ...) records the frame from them with the
    // same plan, commands and results as recordPoseAndSkin of the same locals. The span stays
    // valid until the slot's next mapLocals. A first map of a slot at a size (or a larger one)
    // creates its buffer; later ones create nothing.
    //
    // vqm does not read the mapped values on the host, so it cannot check them: a non-finite or
    // non-unit local gives non-finite or wrong vertices of that instance (never an access out of
    // bounds: every index comes from the mesh and the skeleton). Errors: those of
    // recordPoseAndSkin except non_finite, and Errc::invalid_argument when the slot was not
    // mapped for this skeleton and at least `instances` instances.
    Result<std::span<VQMStd430>> mapLocals(std::uint64_t frame, const SkinSkeleton& skeleton,
                                           std::size_t instances);
    Status recordMappedPoseAndSkin(VkCommandBuffer cb, std::uint64_t frame, const SkinnedMesh& mesh,
                                   const SkinSkeleton& skeleton, std::size_t instances,
                                   const SkinTargets& targets);

    struct Impl;

  private:
    explicit SkinRecorder(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

// The same into buffers the call creates and returns: device-local, and also host-visible and
// mapped on unified-memory devices (Buffer::mapped() non-null). Usage: storage, transfer src,
// vertex buffer. Normals (tangents) only when the mesh has them and `normals` (`tangents`) is set.
struct SkinnedBuffers {
    Buffer positions, normals, tangents;
};
Result<SkinnedBuffers> skin(Context& context, const SkinnedMesh& mesh,
                            std::span<const VQM> jointGlobals, std::size_t instances,
                            bool normals = true, bool tangents = true);

// Validates (job.validate()), then runs `job` on `context` and waits: the outputs equal the
// reference's up to float rounding (tests state the bounds). With a palette, it is uploaded as
// it is; with joint globals and inverse binds, the palette is made on the device. Each run
// uploads the mesh (SkinnedMesh) and downloads the results; a renderer keeps a SkinnedMesh and
// calls skinInto() instead. Errors: validate()'s (nothing written); unsupported (a limit above,
// or job.method dualQuaternion: the device kernel is linear blend skinning);
// a device error (Error::vkResult holds the failed call's VkResult), after which the outputs may
// hold partial results. On success lastRunStats() holds the kernel time.
Status run(Context& context, const SkinningJob<float>& job);

}  // namespace vqm::gpu
