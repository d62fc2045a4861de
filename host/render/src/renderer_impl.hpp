// Renderer's state, shared by renderer.cpp (creation, mesh, uploads) and frame.cpp (frames).
#pragma once

#include <chrono>
#include <span>

#include "device.hpp"
#include "pipeline.hpp"
#include "resources.hpp"
#include "vqm/render/renderer.hpp"

namespace vqm::render {

// Declared parent first: members are destroyed newest first, the device (in `device`) last.
struct Renderer::Impl {
    detail::Device device;
    detail::Pipeline pipeline;
    detail::Commands commands;

    std::size_t vertexCount = 0;
    std::uint32_t instances = 0;
    std::uint32_t indexCount = 0;
    detail::OwnedBuffer positions, normals, indices;

    ImageSize size{0, 0};
    detail::OwnedImage colour, depth;
    detail::UniqueFramebuffer framebuffer;
    detail::OwnedBuffer readback;
    FrameTimes times;

    Impl() = default;
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;
    ~Impl() {
        if (device.device) vkDeviceWaitIdle(device.device.get());
    }

    Status upload(std::span<const std::span<const std::byte>> data,
                  std::span<const VkBuffer> targets, VkPipelineStageFlags dstStage,
                  VkAccessFlags dstAccess);
    Status ensureTargets(ImageSize wanted);
    Status record(const Camera& camera, const RecordHook& beforeDraw);
    void recordVertexBarrier() const;
    void recordPass(const Camera& camera) const;
    void recordReadback() const;
    Result<std::chrono::nanoseconds> deviceTime() const;
};

}  // namespace vqm::render
