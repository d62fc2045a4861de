// `vqm skin MODEL OUT.ply|OUT.obj [--animation ...] [--time ...] [--loop] [--device D]` and
// `vqm skin MODEL --instances K [--time-step DT] ...`.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engines.hpp"
#include "gltf_commands.hpp"
#include "vqm/jobs.hpp"
#include "vqm/skinning.hpp"

#if VQM_CLI_GPU
#include "gpu_engine.hpp"
#include "vqm/gltf/gpu_pose.hpp"
#include "vqm/gpu/skinning.hpp"
#endif

namespace vqm::cli {
namespace {

// The skinned output of every primitive of one instance, concatenated.
struct SkinnedMesh {
    std::vector<glm::vec3> positions, normals;  // normals only when every primitive has them
    std::vector<std::uint32_t> triangles;       // indices into positions
};

void appendNumber(std::string& s, float v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    s.append(buf, r.ptr);
}

void appendTriple(std::string& s, const char* head, const glm::vec3& v) {
    s += head;
    for (int c = 0; c < 3; ++c) {
        if (c) s += ' ';
        appendNumber(s, v[c]);
    }
    s += '\n';
}

// PLY (ASCII) or OBJ text of the mesh.
std::string meshText(const SkinnedMesh& m, bool obj, const std::string& comment) {
    std::string s;
    const bool normals = !m.normals.empty();
    if (obj) {
        s += "# " + comment + "\n";
        for (const auto& p : m.positions) appendTriple(s, "v ", p);
        for (const auto& n : m.normals) appendTriple(s, "vn ", n);
        for (std::size_t t = 0; t + 2 < m.triangles.size(); t += 3) {
            s += 'f';
            for (int k = 0; k < 3; ++k) {
                const std::string i =
                    std::to_string(m.triangles[t + static_cast<std::size_t>(k)] + 1);
                s += ' ' + i + (normals ? "//" + i : "");
            }
            s += '\n';
        }
        return s;
    }
    s += "ply\nformat ascii 1.0\ncomment " + comment + "\nelement vertex " +
         std::to_string(m.positions.size()) +
         "\nproperty float x\nproperty float y\nproperty float z\n";
    if (normals) s += "property float nx\nproperty float ny\nproperty float nz\n";
    s += "element face " + std::to_string(m.triangles.size() / 3) +
         "\nproperty list uchar uint vertex_indices\nend_header\n";
    for (std::size_t v = 0; v < m.positions.size(); ++v) {
        std::string line;
        appendTriple(line, "", m.positions[v]);
        if (normals) {
            line.pop_back();
            appendTriple(line, " ", m.normals[v]);
        }
        s += line;
    }
    for (std::size_t t = 0; t + 2 < m.triangles.size(); t += 3)
        s += "3 " + std::to_string(m.triangles[t]) + ' ' + std::to_string(m.triangles[t + 1]) +
             ' ' + std::to_string(m.triangles[t + 2]) + '\n';
    return s;
}

// What is posed: one request an instance (instance-major), or with `layers` their blend, instance
// i sampling every layer i * timeStep later.
struct PoseSource {
    std::span<const gltf::PoseRequest> requests;
    gltf::TimeMode mode = gltf::TimeMode::clamp;
    std::span<const gltf::PoseLayer> layers;
    double timeStep = 0.0;
};

// Poses `src` (node model transforms, instance-major) on the device or the CPU (float).
Status poseAll(GltfDevice& d, const gltf::Model& model, const PoseSource& src,
               std::vector<VQM>& nodeModels) {
    const std::size_t instances = src.requests.size();
    std::vector<VQM> locals(instances * model.nodes.size());
    nodeModels.assign(locals.size(), VQM());
    const auto onCpu = [](const LocalToModelJob<float>& job) { return job.run(); };
#if VQM_CLI_GPU
    if (d.context)
        return src.layers.empty() ? gltf::poseNodesGpu(*d.context, model, src.requests, src.mode,
                                                       locals, nodeModels)
                                  : gltf::poseLayersGpu(*d.context, model, src.layers, instances,
                                                        src.timeStep, src.mode, locals, nodeModels);
#else
    (void)d;
#endif
    if (!src.layers.empty())
        return gltf::poseLayersWith(model, src.layers, instances, src.timeStep, src.mode, locals,
                                    nodeModels, onCpu);
    return gltf::poseNodesWith(model, src.requests, src.mode, locals, nodeModels, onCpu);
}

// Skins `instances` poses of primitive p (joint globals instance-major) into positions/normals.
Status skinPrimitive(GltfDevice& d, const gltf::Model& model, const gltf::SkinnedPrimitive& p,
                     SkinningMethod method, std::span<const VQM> jointGlobals,
                     std::size_t instances, std::span<glm::vec3> positions,
                     std::span<glm::vec3> normals) {
    const gltf::Skin& skin = model.skins[static_cast<std::size_t>(p.skin)];
    SkinningJob<float> job;  // the palette made from the joint globals, on either path
    job.mesh = p.view();
    job.jointCount = skin.joints.size();
    job.instances = instances;
    job.positions = positions;
    job.normals = normals;
    job.jointGlobals = jointGlobals;
    job.inverseBindMatrices = skin.inverseBindMatricesFloat;
    job.method = method;
#if VQM_CLI_GPU
    if (d.context) return gpu::run(*d.context, job);
#else
    (void)d;
#endif
    return job.run();
}

struct Timing {
    double pose = 0;         // seconds: sampling and the hierarchy, host wall time
    double skin = 0;         // seconds: skinning every primitive, host wall time (transfers in)
    double skinDevice = -1;  // seconds: the skinning dispatches on the device; < 0 unknown
};

// Poses and skins every skinned primitive for `requests`; calls `each(primitive index,
// positions, normals)` with instance-major results.
template <typename Each>
Result<Timing> poseAndSkin(GltfDevice& d, const gltf::Model& model, const PoseSource& src,
                           SkinningMethod method, bool wantNormals, Each each) {
    const std::span<const gltf::PoseRequest> requests = src.requests;
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    std::vector<VQM> nodeModels;
    if (auto s = poseAll(d, model, src, nodeModels); !s) return s.error();
    const auto t1 = Clock::now();
    Timing timing;
    timing.pose = std::chrono::duration<double>(t1 - t0).count();
    for (std::size_t k = 0; k < model.primitives.size(); ++k) {
        const gltf::SkinnedPrimitive& p = model.primitives[k];
        const std::size_t joints = model.skins[static_cast<std::size_t>(p.skin)].joints.size();
        std::vector<VQM> globals(joints * requests.size());
        if (auto s = gltf::gatherJointGlobals<float>(model, p.skin, nodeModels, requests.size(),
                                                     globals);
            !s)
            return s.error();
        std::vector<glm::vec3> positions(p.vertexCount * requests.size());
        std::vector<glm::vec3> normals(wantNormals && !p.normals.empty() ? positions.size() : 0);
        const auto s0 = Clock::now();
        if (auto s =
                skinPrimitive(d, model, p, method, globals, requests.size(), positions, normals);
            !s)
            return makeError(s.error().code, "mesh " + std::to_string(p.mesh) + " primitive " +
                                                 std::to_string(p.primitive) + ": " +
                                                 s.error().message);
        timing.skin += std::chrono::duration<double>(Clock::now() - s0).count();
#if VQM_CLI_GPU
        if (d.context && d.context->lastRunStats().timed)
            timing.skinDevice =
                std::max(0.0, timing.skinDevice) + d.context->lastRunStats().kernelSeconds;
#endif
        each(k, positions, normals);
    }
    if (auto s = d.validationStatus(); !s) return s.error();
    return timing;
}

}  // namespace

namespace {

// The comment line at the top of the PLY or OBJ: what was skinned, at which time, where.
std::string meshComment(const GltfCommandStart& start, const std::string& deviceName) {
    const GltfOptions& options = start.options;
    std::string comment = "vqm skin " + options.model + ", ";
    if (!start.layers.empty()) {
        comment += "layers";
        for (const gltf::PoseLayer& l : start.layers) {
            comment += " " + std::to_string(l.animation);
            if (l.animation >= 0)
                comment += " at " +
                           std::to_string(gltf::clipTime(
                               start.model.animations[static_cast<std::size_t>(l.animation)],
                               l.time, start.mode)) +
                           " s";
            comment += " x " + std::to_string(l.weight);
        }
    } else if (start.animation < 0) {
        comment += "rest pose";
    } else {
        const auto& a = start.model.animations[static_cast<std::size_t>(start.animation)];
        comment += "animation " + std::to_string(start.animation) +
                   (a.name.empty() ? "" : " '" + a.name + "'") + " at " +
                   std::to_string(gltf::clipTime(a, options.time, start.mode)) + " s";
    }
    if (options.method == SkinningMethod::dualQuaternion) comment += ", dual-quaternion skinning";
    comment += ", " + deviceName;
    for (char& c : comment)
        if (c == '\n' || c == '\r') c = ' ';
    return comment;
}

// The first form: one instance skinned into OUT.
ExitCode skinToFile(const GltfCommandStart& start, GltfDevice& device, const StreamFds& fds) {
    const GltfOptions& options = start.options;
    const gltf::Model& model = start.model;
    const gltf::PoseRequest request{start.animation, options.time};
    SkinnedMesh mesh;
    bool allNormals = true;
    for (const auto& p : model.primitives) allNormals &= !p.normals.empty();
    const PoseSource src{std::span(&request, 1), start.mode, start.layers, 0.0};
    auto done = poseAndSkin(
        device, model, src, options.method, allNormals,
        [&](std::size_t k, const std::vector<glm::vec3>& pos, const std::vector<glm::vec3>& nrm) {
            const auto base = static_cast<std::uint32_t>(mesh.positions.size());
            mesh.positions.insert(mesh.positions.end(), pos.begin(), pos.end());
            mesh.normals.insert(mesh.normals.end(), nrm.begin(), nrm.end());
            for (std::uint32_t i : model.primitives[k].indices) mesh.triangles.push_back(base + i);
        });
    if (!done) {
        reportError(fds.err, options.model + ": " + done.error().message);
        return ExitCode::failure;
    }
    const std::string text = meshText(mesh, options.obj, meshComment(start, device.name));
    if (auto s = writeFileAtomically(
            options.out,
            [&](int fd, const std::string&) -> Status {
                if (writeAll(fd, text)) return {};
                return makeError(Errc::io, options.out + ": write failed: " + std::strerror(errno));
            });
        !s) {
        reportError(fds.err, s.error().message);
        return ExitCode::failure;
    }
    return ExitCode::success;
}

// The --instances report line.
std::string instancesReport(const gltf::Model& model, std::size_t instances,
                            const std::string& deviceName, const Timing& t) {
    std::size_t vertices = 0;
    for (const auto& p : model.primitives) vertices += p.vertexCount;
    const double total = static_cast<double>(vertices) * static_cast<double>(instances);
    const double jointsPosed = static_cast<double>(model.nodes.size() * instances);
    char line[640];
    int n = std::snprintf(
        line, sizeof line,
        "vqm skin: %zu instances x %zu vertices (%zu primitive%s) = %.0f vertices on %s: posing "
        "%zu nodes x %zu instances %.4f s (%.3g joints/s); skinning %.4f s, %.3g vertices/s",
        instances, vertices, model.primitives.size(), model.primitives.size() == 1 ? "" : "s",
        total, deviceName.c_str(), model.nodes.size(), instances, t.pose,
        t.pose > 0 ? jointsPosed / t.pose : 0.0, t.skin, t.skin > 0 ? total / t.skin : 0.0);
    if (t.skinDevice > 0 && n > 0 && static_cast<std::size_t>(n) < sizeof line)
        n += std::snprintf(line + n, sizeof line - static_cast<std::size_t>(n),
                           " (device time %.4f s, %.3g vertices/s)", t.skinDevice,
                           total / t.skinDevice);
    return std::string(line) + "\n";
}

// The second form: K instances at 0, DT, 2 DT, ...: one pose submission, one skinning
// submission per primitive; results stay in memory (nothing is written).
ExitCode skinInstances(const GltfCommandStart& start, GltfDevice& device, const StreamFds& fds) {
    const GltfOptions& options = start.options;
    std::vector<gltf::PoseRequest> requests(options.instances);
    for (std::size_t i = 0; i < requests.size(); ++i)
        requests[i] = {start.animation, static_cast<double>(i) * options.timeStep};
    const auto ignore = [](std::size_t, const std::vector<glm::vec3>&,
                           const std::vector<glm::vec3>&) {};
    // One instance first, so that pipelines and shader compilation are not timed.
    const PoseSource one{std::span(requests.data(), 1), start.mode, start.layers, 0.0};
    const PoseSource all{requests, start.mode, start.layers, options.timeStep};
    auto warm = poseAndSkin(device, start.model, one, options.method, true, ignore);
    auto done = warm ? poseAndSkin(device, start.model, all, options.method, true, ignore) : warm;
    if (!done) {
        reportError(fds.err, options.model + ": " + done.error().message);
        return ExitCode::failure;
    }
    return writeText(fds, instancesReport(start.model, requests.size(), device.name, *done));
}

}  // namespace

ExitCode skinCommand(std::span<const std::string_view> args, const StreamFds& fds) {
    ExitCode code = ExitCode::success;
    auto start = startGltfCommand(args, true, fds, code);
    if (!start) return code;
    if (start->model.primitives.empty()) {
        reportError(fds.err, start->options.model + ": the model has no skinned mesh primitive");
        return ExitCode::failure;
    }
    for (const std::string& w : start->model.warnings) reportError(fds.err, "warning: " + w);
    auto device = openGltfDevice(start->plan, fds);
    if (!device) {
        reportError(fds.err, device.error().message);
        return ExitCode::failure;
    }
    return start->options.instances == 0 ? skinToFile(*start, *device, fds)
                                         : skinInstances(*start, *device, fds);
}

}  // namespace vqm::cli
