// Writing small glTF files for tests: a builder of buffer views and accessors over one binary
// buffer, written as .gltf (the buffer as a data URI or an external .bin) or .glb, and a skinned
// triangle whose parts the invalid-model tests break one at a time. Tests only.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vqm/result.hpp"
#include "vqm_file_test_support.hpp"

namespace vqm::test {

inline std::string base64(const std::string& bytes) {
    static const char* abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const auto at = [&bytes](std::size_t k) -> unsigned {
        return k < bytes.size() ? static_cast<unsigned char>(bytes[k]) : 0u;
    };
    std::string out;
    for (std::size_t i = 0; i < bytes.size(); i += 3) {
        const unsigned v = at(i) << 16 | at(i + 1) << 8 | at(i + 2);
        out += abc[v >> 18];
        out += abc[(v >> 12) & 63];
        out += i + 1 < bytes.size() ? abc[(v >> 6) & 63] : '=';
        out += i + 2 < bytes.size() ? abc[v & 63] : '=';
    }
    return out;
}

class GltfBuilder {
  public:
    nlohmann::json json = {{"asset", {{"version", "2.0"}}}};
    std::string bin;

    // A buffer view over `bytes` (4-byte aligned in the buffer); stride 0 leaves it out.
    int view(const std::string& bytes, int stride = 0) {
        while (bin.size() % 4 != 0) bin.push_back('\0');
        nlohmann::json v = {
            {"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes.size()}};
        if (stride != 0) v["byteStride"] = stride;
        bin += bytes;
        json["bufferViews"].push_back(v);
        return static_cast<int>(json["bufferViews"].size()) - 1;
    }
    template <typename T>
    static std::string bytesOf(const std::vector<T>& v) {
        return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    }
    // An accessor over a new view holding `values` tightly packed.
    template <typename T>
    int accessor(const std::vector<T>& values, int componentType, const char* type,
                 std::size_t components, bool normalized = false) {
        nlohmann::json a = {{"bufferView", view(bytesOf(values))},
                            {"componentType", componentType},
                            {"count", values.size() / components},
                            {"type", type}};
        if (normalized) a["normalized"] = true;
        json["accessors"].push_back(a);
        return static_cast<int>(json["accessors"].size()) - 1;
    }
    int floats(const std::vector<float>& v, const char* type, std::size_t components) {
        return accessor(v, 5126, type, components);
    }

    // The JSON with buffer 0 as a data URI (uri empty) or naming `uri`.
    std::string gltf(const std::string& uri = {}) const {
        nlohmann::json j = json;
        if (bin.empty()) return j.dump();
        j["buffers"] = nlohmann::json::array(
            {{{"byteLength", bin.size()},
              {"uri", uri.empty() ? "data:application/octet-stream;base64," + base64(bin) : uri}}});
        return j.dump();
    }
    std::string glb() const {
        nlohmann::json j = json;
        j["buffers"] = nlohmann::json::array({{{"byteLength", bin.size()}}});
        std::string js = j.dump(), b = bin;
        while (js.size() % 4 != 0) js.push_back(' ');
        while (b.size() % 4 != 0) b.push_back('\0');
        std::string out = "glTF";
        const auto u32 = [&out](std::uint32_t v) {
            out.append(reinterpret_cast<const char*>(&v), 4);
        };
        u32(2);
        u32(static_cast<std::uint32_t>(12 + 8 + js.size() + 8 + b.size()));
        u32(static_cast<std::uint32_t>(js.size()));
        u32(0x4E4F534A);
        out += js;
        u32(static_cast<std::uint32_t>(b.size()));
        u32(0x004E4942);
        out += b;
        return out;
    }
};

// A triangle skinned to a two-joint chain: node 0 (root joint, translated), node 1 (child joint,
// rotated 90 degrees about z, at (1, 0, 0)), node 2 the mesh node (its own transform, a large
// translation, must be ignored). Vertex 0 is bound to joint 0, vertex 1 to joint 1, vertex 2
// half and half. The inverse bind matrices are the inverses of the rest globals, so the rest
// pose and the clip at t = 0 skin to the rest positions. One animation: node 1's rotation,
// `interpolation`, keys at 0 and 1 s (identity-ish rest rotation, then 90 degrees more).
struct SkinnedTriangle {
    std::vector<float> positions{0, 0, 0, 1, 1, 0, 1, 0, 0.5f};
    std::vector<std::uint8_t> joints{0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0};
    std::vector<float> weights{1, 0, 0, 0, 1, 0, 0, 0, 0.5f, 0.5f, 0, 0};
    std::string interpolation = "LINEAR";
    int channelNode = 1;
    std::vector<std::uint16_t> indices{0, 1, 2};  // empty: an unindexed primitive
    int mode = 4;                                 // glTF primitive mode (4 triangles)

    GltfBuilder build() const {
        GltfBuilder g;
        const float s = 0.70710678118654752f;
        g.json["nodes"] = nlohmann::json::array(
            {{{"name", "root"}, {"translation", {0.0, 0.5, 0.0}}, {"children", {1}}},
             {{"name", "child"}, {"translation", {1.0, 0.0, 0.0}}, {"rotation", {0.0, 0.0, s, s}}},
             {{"name", "mesh"}, {"mesh", 0}, {"skin", 0}, {"translation", {100.0, 0.0, 0.0}}}});
        g.json["scenes"] = nlohmann::json::array({{{"nodes", {0, 2}}}});
        const int pos = g.floats(positions, "VEC3", 3);
        const int jn = g.accessor(joints, 5121, "VEC4", 4);
        const int wt = g.floats(weights, "VEC4", 4);
        nlohmann::json primitive = {
            {"attributes", {{"POSITION", pos}, {"JOINTS_0", jn}, {"WEIGHTS_0", wt}}}};
        if (!indices.empty()) primitive["indices"] = g.accessor(indices, 5123, "SCALAR", 1);
        if (mode != 4) primitive["mode"] = mode;
        g.json["meshes"] = nlohmann::json::array({{{"name", "tri"}, {"primitives", {primitive}}}});
        // Rest globals: root = T(0, .5, 0); child = T(0, .5, 0) T(1, 0, 0) Rz(90).
        // Inverses, column-major.
        const std::vector<float> ibm{1, 0,  0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0,     -0.5f, 0, 1,
                                     0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, -0.5f, 1,     0, 1};
        const int ib = g.floats(ibm, "MAT4", 16);
        g.json["skins"] = nlohmann::json::array({{{"name", "chain"},
                                                  {"joints", {0, 1}},
                                                  {"inverseBindMatrices", ib},
                                                  {"skeleton", 0}}});
        const int in = g.floats({0.0f, 1.0f}, "SCALAR", 1);
        const std::vector<float> rot = interpolation == "CUBICSPLINE"
                                           ? std::vector<float>{0, 0, 0, 0, 0, 0, s, s, 0, 0, 0, 0,
                                                                0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0}
                                           : std::vector<float>{0, 0, s, s, 0, 0, 1, 0};
        const int out = g.floats(rot, "VEC4", 4);
        g.json["animations"] = nlohmann::json::array(
            {{{"name", "bend"},
              {"samplers", {{{"input", in}, {"output", out}, {"interpolation", interpolation}}}},
              {"channels",
               {{{"sampler", 0}, {"target", {{"node", channelNode}, {"path", "rotation"}}}}}}}});
        return g;
    }
};

// Every kind of invalid model the loader must refuse, as file contents (.gltf text, or .glb bytes
// when they start with "glTF"), with the error code and a part of the message it must give.
struct BrokenModel {
    const char* name;
    std::string contents;  // .gltf text (or .glb bytes)
    vqm::Errc code;
    const char* says;  // a part of the message
};

inline std::vector<BrokenModel> brokenModels() {
    std::vector<BrokenModel> out;
    const auto tri = [] { return SkinnedTriangle{}.build(); };
    {
        auto g = tri();
        out.push_back(
            {"missing_buffer", g.gltf("no_such_file.bin"), vqm::Errc::parse, "no_such_file.bin"});
    }
    {
        auto g = tri();
        g.json["accessors"][0]["count"] = 1000;  // POSITION beyond its view
        out.push_back({"accessor_range", g.gltf(), vqm::Errc::index_out_of_range,
                       "lies outside its buffer view"});
    }
    {
        auto g = tri();
        g.json["bufferViews"][0]["byteLength"] = 100000;
        out.push_back(
            {"view_range", g.gltf(), vqm::Errc::index_out_of_range, "lies outside buffer 0"});
    }
    {
        auto g = tri();
        g.json["accessors"][0]["byteOffset"] = 4;  // the last element runs past the view
        out.push_back({"accessor_offset", g.gltf(), vqm::Errc::index_out_of_range, "accessor 0"});
    }
    {
        SkinnedTriangle t;
        t.joints[4] = 2;  // the skin has 2 joints
        out.push_back(
            {"joint_index", t.build().gltf(), vqm::Errc::index_out_of_range, "names joint 2"});
    }
    {
        SkinnedTriangle t;
        t.weights[8] = -0.5f;
        out.push_back(
            {"negative_weight", t.build().gltf(), vqm::Errc::invalid_argument, "negative weight"});
    }
    {
        SkinnedTriangle t;
        t.weights[4] = 0;
        out.push_back({"zero_weights", t.build().gltf(), vqm::Errc::invalid_argument,
                       "all weights are zero"});
    }
    {
        SkinnedTriangle t;
        t.channelNode = 7;
        out.push_back(
            {"channel_node", t.build().gltf(), vqm::Errc::index_out_of_range, "targets node 7"});
    }
    {
        SkinnedTriangle t;
        t.interpolation = "QUADRATIC";
        out.push_back({"interpolation", t.build().gltf(), vqm::Errc::unsupported,
                       "unsupported interpolation 'QUADRATIC'"});
    }
    {
        SkinnedTriangle t;
        t.interpolation = "LIN\nEAR";  // the file's text is escaped into one line
        out.push_back({"interpolation_newline", t.build().gltf(), vqm::Errc::unsupported,
                       "unsupported interpolation 'LIN\\x0aEAR'"});
    }
    {
        auto g = tri();
        g.json["nodes"][1]["children"] = {0};
        out.push_back({"cycle", g.gltf(), vqm::Errc::hierarchy_cycle, "cycle"});
    }
    {
        auto g = tri();
        g.json["nodes"][1]["children"] = {1};
        out.push_back({"self_child", g.gltf(), vqm::Errc::hierarchy_cycle, "its own child"});
    }
    {
        auto g = tri();
        // A sparse substitution of vertex 9 of 3.
        const std::vector<std::uint8_t> idx{9};
        const std::vector<float> val{1, 2, 3};
        const int iv = g.view(GltfBuilder::bytesOf(idx));
        const int vv = g.view(GltfBuilder::bytesOf(val));
        g.json["accessors"][0]["sparse"] = {
            {"count", 1},
            {"indices", {{"bufferView", iv}, {"componentType", 5121}}},
            {"values", {{"bufferView", vv}}}};
        out.push_back(
            {"sparse_index", g.gltf(), vqm::Errc::index_out_of_range, "targets element 9"});
    }
    {
        auto g = tri();
        g.json["skins"][0]["joints"] = {0, 12};
        out.push_back(
            {"skin_joint_node", g.gltf(), vqm::Errc::index_out_of_range, "joint node 12"});
    }
    {
        auto g = tri();
        g.json["accessors"][1]["componentType"] = 5126;  // float joints
        g.json["accessors"][1]["count"] = 0;
        out.push_back({"joint_type", g.gltf(), vqm::Errc::unsupported, "JOINTS_0"});
    }
    {
        auto g = tri();
        g.json["accessors"][1]["normalized"] = true;  // joints are indices, never normalized
        out.push_back({"normalized_joints", g.gltf(), vqm::Errc::unsupported, "JOINTS_0"});
    }
    {
        auto g = tri();
        const std::vector<std::uint8_t> w{255, 0, 0, 0, 255, 0, 0, 0, 128, 127, 0, 0};
        g.accessor(w, 5121, "VEC4", 4);  // unsigned byte weights, but not normalized
        g.json["meshes"][0]["primitives"][0]["attributes"]["WEIGHTS_0"] =
            static_cast<int>(g.json["accessors"].size()) - 1;
        out.push_back({"unnormalized_weights", g.gltf(), vqm::Errc::unsupported, "WEIGHTS_0"});
    }
    {
        auto g = tri();
        g.json["bufferViews"][0]["byteStride"] = 8;  // POSITION elements are 12 bytes
        out.push_back({"stride", g.gltf(), vqm::Errc::invalid_argument, "byte stride 8"});
    }
    {
        auto g = tri();
        g.json["accessors"][0].erase("bufferView");
        g.json["accessors"][0]["count"] = 1u << 25;  // zeros the file does not back
        out.push_back({"huge_count", g.gltf(), vqm::Errc::invalid_argument, "has no buffer view"});
    }
    {
        std::string glb = tri().glb();
        glb.resize(glb.size() - 40);  // the BIN chunk cut short
        out.push_back({"truncated_glb", glb, vqm::Errc::parse, ""});
    }
    return out;
}

// b written to dir/NAME.glb when its contents are GLB bytes, else dir/NAME.gltf; the path.
inline std::string writeBrokenModel(const std::string& dir, const BrokenModel& b) {
    const bool glb = b.contents.rfind("glTF", 0) == 0;
    const std::string path = dir + "/" + b.name + (glb ? ".glb" : ".gltf");
    writeBytes(path, b.contents);
    return path;
}

}  // namespace vqm::test
