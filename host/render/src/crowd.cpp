#include "vqm/render/crowd.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <span>
#include <string>

#include "vqm/render/camera.hpp"
#include "vqm/skinning.hpp"

namespace vqm::render {

Result<std::int32_t> findAnimation(const gltf::Model& model, std::string_view nameOrIndex) {
    if (nameOrIndex.empty()) return model.animations.empty() ? -1 : 0;
    for (std::size_t a = 0; a < model.animations.size(); ++a)
        if (model.animations[a].name == nameOrIndex) return std::int32_t(a);
    std::size_t index = 0;
    const char* end = nameOrIndex.data() + nameOrIndex.size();
    const auto [ptr, ec] = std::from_chars(nameOrIndex.data(), end, index);
    if (ec == std::errc() && ptr == end && index < model.animations.size())
        return std::int32_t(index);
    return makeError(Errc::invalid_argument, "--animation: no animation named or numbered \"" +
                                                 std::string(nameOrIndex) + "\" (the model has " +
                                                 std::to_string(model.animations.size()) + ")");
}

Vec3<double> gridOffset(std::size_t i, std::size_t instances, double spacing) {
    const auto n = std::size_t(std::ceil(std::sqrt(double(std::max<std::size_t>(instances, 1)))));
    const double mid = (double(n) - 1.0) / 2.0;
    return {(double(i % n) - mid) * spacing, 0.0, (double(i / n) - mid) * spacing};
}

namespace {

bool drawable(const gltf::SkinnedPrimitive& p) {
    return !p.indices.empty();
}

// Skins primitive `p` under `nodeModels` into positions/normals (p.vertexCount each).
Status skinPrimitive(const gltf::Model& model, const gltf::SkinnedPrimitive& p,
                     std::span<const VQMd> nodeModels, std::span<glm::vec3> positions,
                     std::span<glm::vec3> normals) {
    const gltf::Skin& skin = model.skins[std::size_t(p.skin)];
    std::vector<VQMd> globals(skin.joints.size());
    if (auto s = gltf::gatherJointGlobals<double>(model, p.skin, nodeModels, 1, globals); !s)
        return s;
    std::vector<SkinPaletteStd430> palette(skin.joints.size());
    if (auto s = makeSkinPalette<double>(globals, skin.inverseBindMatrices, 1, palette); !s)
        return s;
    SkinningJob<double> job;
    job.mesh = p.view();
    job.jointCount = skin.joints.size();
    job.palette = palette;
    job.positions = positions;
    if (!p.normals.empty()) job.normals = normals;
    return job.run();
}

// Skins one instance (all drawable primitives) at `request` into out[0, vertexCount).
Status skinInstance(const gltf::Model& model, gltf::PoseRequest request, gltf::TimeMode mode,
                    std::span<glm::vec3> positions, std::span<glm::vec3> normals) {
    auto pose = gltf::poseNodes(model, request, mode);
    if (!pose) return pose.error();
    std::size_t base = 0;
    for (const auto& p : model.primitives) {
        if (!drawable(p)) continue;
        if (auto s = skinPrimitive(model, p, pose->models, positions.subspan(base, p.vertexCount),
                                   normals.subspan(base, p.vertexCount));
            !s)
            return s;
        base += p.vertexCount;
    }
    return {};
}

double gridSpacing(std::span<const glm::vec3> instance0) {
    const Bounds b = boundsOf(instance0);
    const double extent = b.empty() ? 0.0 : std::max(b.hi.x - b.lo.x, b.hi.z - b.lo.z);
    return extent > 0.0 ? 1.25 * extent : 1.0;
}

}  // namespace

Result<Crowd> skinCrowdOnCpu(const gltf::Model& model, const CrowdOptions& options) {
    if (options.instances == 0)
        return makeError(Errc::invalid_argument, "--instances: at least one instance");
    Crowd c;
    c.instances = options.instances;
    for (const auto& p : model.primitives) {
        if (!drawable(p)) continue;
        for (std::uint32_t index : p.indices)
            c.indices.push_back(std::uint32_t(c.vertexCount) + index);
        c.vertexCount += p.vertexCount;
    }
    if (c.vertexCount == 0)
        return makeError(Errc::invalid_argument,
                         "the model has no skinned primitive with triangles");
    c.positions.assign(c.vertexCount * c.instances, glm::vec3(0.0f));
    c.normals.assign(c.vertexCount * c.instances, glm::vec3(0.0f));
    for (std::uint32_t i = 0; i < c.instances; ++i) {
        const gltf::PoseRequest request{options.animation, options.time + i * options.timeStep};
        const std::span<glm::vec3> pos(c.positions.data() + i * c.vertexCount, c.vertexCount);
        const std::span<glm::vec3> nrm(c.normals.data() + i * c.vertexCount, c.vertexCount);
        if (auto s = skinInstance(model, request, options.mode, pos, nrm); !s) return s.error();
        if (i == 0) c.spacing = gridSpacing(pos);
        const glm::vec3 offset(gridOffset(i, c.instances, c.spacing));
        for (auto& p : pos) p += offset;
    }
    return c;
}

}  // namespace vqm::render
