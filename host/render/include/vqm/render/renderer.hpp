// An offscreen Vulkan renderer that behaves as an engine does: it opens its own instance and
// device (not through vqm::gpu::Context), with one queue from a family that supports graphics
// AND compute, owns the vertex buffers a skinning job writes and the index buffer, and renders
// frames into an RGBA8 image that it reads back.
//
// Frame contract (what renderFrame records into one command buffer, in this order):
//   1. the caller's hook (beforeDraw), e.g. vqm's pose + skin writing vertexBuffers() from
//      compute shaders;
//   2. one buffer memory barrier on each vertex buffer: srcStage COMPUTE_SHADER, srcAccess
//      SHADER_WRITE -> dstStage VERTEX_INPUT, dstAccess VERTEX_ATTRIBUTE_READ. It is the only
//      barrier a compute producer needs: writes must be recorded with that stage and access;
//   3. a render pass: clear to (0, 0, 0, 0) and depth 1, one indexed draw per instance (instance
//      i reads vertices [i * vertexCount, (i + 1) * vertexCount)), D32 depth test LESS, no
//      culling, diffuse shading of the interpolated normal (two-sided: |n . l|) with an ambient
//      term, alpha 255 wherever a triangle covers a pixel centre;
//   4. a copy of the image into a host-visible buffer, then the host reads it.
// The call submits, waits for the fence and returns the image (row 0 at the top): one frame at a
// time, so when the hook runs the previous frame's reads of the vertex buffers are complete and
// the hook needs no barrier before writing them. The hook records outside a render pass. Uploads
// (uploadVertices) are submitted and waited for separately, and end with a transfer write ->
// vertex attribute read barrier.
//
// Vertex buffers: two device-local VkBuffers (usage VERTEX_BUFFER | STORAGE_BUFFER |
// TRANSFER_DST), packed float x, y, z per vertex (12 bytes, the layout of gpu::SkinTarget's
// positions and normals: instance i's vertex v at element i * vertexCount + v), so that a skinning
// job can write them directly: gpu::SkinTargets{{positions, 0}, {normals, 0}}.
//
// Not thread-safe; move-only; every Vulkan object is destroyed in reverse order of creation,
// the device after a vkDeviceWaitIdle.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>

#include <volk.h>

#include "vqm/gpu/context.hpp"  // gpu::ValidationMessage
#include "vqm/render/camera.hpp"
#include "vqm/render/image.hpp"
#include "vqm/result.hpp"

namespace vqm::render {

struct RendererOptions {
    // "auto": the best device (discrete > integrated > virtual > cpu) with a graphics + compute
    // queue family; a decimal index into vkEnumeratePhysicalDevices; otherwise a
    // case-insensitive substring of the device name.
    std::string device = "auto";
    // VK_LAYER_KHRONOS_validation with a debug messenger (warnings and errors); create() fails
    // with Errc::unsupported when the layer is not installed.
    bool validation = false;
    bool synchronizationValidation = false;  // with validation
    // Called for every message, possibly from a driver thread. Must not throw.
    std::function<void(const gpu::ValidationMessage&)> onValidationMessage;
};

// Recorded into the frame's command buffer before the vertex barrier (see the frame contract).
// A failing hook ends the frame with its error; nothing is submitted.
using RecordHook = std::function<Status(VkCommandBuffer)>;

struct FrameTimes {
    std::chrono::nanoseconds record{0};  // host time to record the command buffer
    std::chrono::nanoseconds total{0};   // record + submit + wait + read back
    // Device time from the frame's first to its last command (timestamp queries, the hook
    // included); negative when the queue cannot write timestamps.
    std::chrono::nanoseconds device{-1};
};

class Renderer {
  public:
    // Opens the instance and the device. Errors: Errc::device (no Vulkan loader or device, no
    // device with a graphics + compute family, no device matching options.device, a failing
    // Vulkan call), Errc::unsupported (validation asked for but unavailable, no RGBA8 colour or
    // D32 depth attachment format).
    static Result<Renderer> create(const RendererOptions& options);

    Renderer();
    Renderer(Renderer&&) noexcept;
    Renderer& operator=(Renderer&&) noexcept;
    ~Renderer();

    // What an adopting library needs: the objects this renderer owns (valid while it lives).
    VkInstance instance() const noexcept;
    VkPhysicalDevice physicalDevice() const noexcept;
    VkDevice device() const noexcept;
    std::uint32_t queueFamily() const noexcept;  // graphics + compute
    VkQueue queue() const noexcept;
    PFN_vkGetInstanceProcAddr getInstanceProcAddr() const noexcept;
    std::uint32_t apiVersion() const noexcept;  // the instance's (1.1)
    const std::string& deviceName() const noexcept;

    // Allocates the vertex buffers for `instances` x `vertexCount` vertices and uploads the index
    // buffer (triangle list of one instance, each index < vertexCount). Replaces an earlier mesh.
    // Errors: Errc::invalid_argument (no vertices or instances, indices empty or not a multiple
    // of 3, an index out of range, instances x vertexCount above INT32_MAX), Errc::device.
    Status setMesh(std::size_t vertexCount, std::uint32_t instances,
                   std::span<const std::uint32_t> indices);

    struct VertexBuffers {
        VkBuffer positions = VK_NULL_HANDLE;
        VkBuffer normals = VK_NULL_HANDLE;
        VkDeviceSize bytes = 0;  // each: 12 x instances x vertexCount
    };
    VertexBuffers vertexBuffers() const noexcept;  // null handles before setMesh

    // The CPU path: copies instances x vertexCount positions and normals into the vertex
    // buffers and waits. Errors: Errc::invalid_argument (no mesh), Errc::size_mismatch,
    // Errc::device.
    Status uploadVertices(std::span<const glm::vec3> positions, std::span<const glm::vec3> normals);

    // Renders one frame under `camera` (its size may change between frames) and returns it.
    // Errors: Errc::invalid_argument (no mesh, or camera.size outside CameraOptions' limits), the
    // hook's error, Errc::device.
    Result<Image> renderFrame(const Camera& camera, const RecordHook& beforeDraw = {});
    FrameTimes lastFrameTimes() const noexcept;

    struct Impl;

  private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace vqm::render
