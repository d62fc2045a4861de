#include "vqm/gltf/model.hpp"

#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <string_view>

#include "vqm/hierarchy.hpp"

namespace vqm::gltf {

// By table, in the enumerators' order; "?" for a value outside the enumeration.
template <std::size_t N>
const char* nameOf(const char* const (&names)[N], std::size_t i) noexcept {
    return i < N ? names[i] : "?";
}

const char* pathName(Path p) noexcept {
    static const char* const names[] = {"translation", "rotation", "scale"};
    return nameOf(names, static_cast<std::size_t>(p));
}

const char* interpolationName(Interpolation i) noexcept {
    static const char* const names[] = {"LINEAR", "STEP", "CUBICSPLINE"};
    return nameOf(names, static_cast<std::size_t>(i));
}

std::vector<std::int32_t> Model::parents() const {
    std::vector<std::int32_t> p(nodes.size());
    for (std::size_t i = 0; i < nodes.size(); ++i) p[i] = nodes[i].parent;
    return p;
}

std::vector<VQMd> Model::restLocals() const {
    std::vector<VQMd> l(nodes.size());
    for (std::size_t i = 0; i < nodes.size(); ++i) l[i] = nodes[i].local;
    return l;
}

namespace {

// One line: tinygltf's messages may hold several.
std::string oneLine(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
    for (char& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    return s;
}

// A string from the file, fit for a one-line message: control characters escaped, long ones cut.
std::string printable(const std::string& text) {
    std::string out;
    for (unsigned char c : text.substr(0, 60)) {
        if (c < 0x20 || c == 0x7f) {
            static const char* hex = "0123456789abcdef";
            out += "\\x";
            out += hex[c >> 4];
            out += hex[c & 15];
        } else {
            out += static_cast<char>(c);
        }
    }
    return text.size() > 60 ? out + "..." : out;
}

// Images are not needed for skinning: keep them undecoded (and never fail on them).
bool skipImage(tinygltf::Image*, const int, std::string*, std::string*, int, int,
               const unsigned char*, int, void*) {
    return true;
}

std::uint32_t componentSize(int componentType) {
    switch (componentType) {
        case TINYGLTF_COMPONENT_TYPE_BYTE:
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return 1;
        case TINYGLTF_COMPONENT_TYPE_SHORT:
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
            return 2;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
        case TINYGLTF_COMPONENT_TYPE_FLOAT:
            return 4;
        default:
            return 0;
    }
}

std::uint32_t componentCount(int type) {
    switch (type) {
        case TINYGLTF_TYPE_SCALAR:
            return 1;
        case TINYGLTF_TYPE_VEC2:
            return 2;
        case TINYGLTF_TYPE_VEC3:
            return 3;
        case TINYGLTF_TYPE_VEC4:
            return 4;
        case TINYGLTF_TYPE_MAT4:
            return 16;  // MAT2/MAT3 need column padding; no vqm use reads them
        default:
            return 0;
    }
}

const char* componentTypeName(int componentType) {
    switch (componentType) {
        case TINYGLTF_COMPONENT_TYPE_BYTE:
            return "byte";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return "unsigned byte";
        case TINYGLTF_COMPONENT_TYPE_SHORT:
            return "short";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
            return "unsigned short";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
            return "unsigned int";
        case TINYGLTF_COMPONENT_TYPE_FLOAT:
            return "float";
        default:
            return "unknown";
    }
}

// An integer component; normalized: c / max, at least -1 for signed types (glTF 2.0, 3.11).
template <typename I>
double readInteger(const unsigned char* p, bool normalized) {
    I v;
    std::memcpy(&v, p, sizeof v);
    if (!normalized) return static_cast<double>(v);
    return std::max(static_cast<double>(v) / static_cast<double>(std::numeric_limits<I>::max()),
                    -1.0);
}

double readComponent(const unsigned char* p, int componentType, bool normalized) {
    switch (componentType) {
        case TINYGLTF_COMPONENT_TYPE_BYTE:
            return readInteger<std::int8_t>(p, normalized);
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return readInteger<std::uint8_t>(p, normalized);
        case TINYGLTF_COMPONENT_TYPE_SHORT:
            return readInteger<std::int16_t>(p, normalized);
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
            return readInteger<std::uint16_t>(p, normalized);
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
            return readInteger<std::uint32_t>(p, false);
        default: {
            float v;
            std::memcpy(&v, p, 4);
            return v;
        }
    }
}

// A decoded accessor: count elements of `components` values each, as double (exact for every
// component type glTF allows).
struct Decoded {
    std::size_t count = 0;
    std::uint32_t components = 0;
    int componentType = 0;
    bool normalized = false;
    std::vector<double> values;
    double at(std::size_t i, std::uint32_t c) const { return values[i * components + c]; }
};

class Reader {
  public:
    Reader(const tinygltf::Model& m, std::string name) : m_(m), name_(std::move(name)) {}

    // One line whatever the file's strings hold (names, paths: a "\n" in one split the message;
    // fuzz_gltf).
    Error fail(Errc code, const std::string& what) const {
        return makeError(code, oneLine(name_ + ": " + what));
    }

    // The byte range [offset, offset + length) of buffer view `index`, checked against its
    // buffer's bytes. `what` names the user for the message.
    Result<std::span<const unsigned char>> view(int index, const std::string& what) const {
        if (index < 0 || static_cast<std::size_t>(index) >= m_.bufferViews.size())
            return fail(Errc::index_out_of_range, what + ": buffer view " + std::to_string(index) +
                                                      " does not exist (the file has " +
                                                      std::to_string(m_.bufferViews.size()) + ")");
        const tinygltf::BufferView& bv = m_.bufferViews[static_cast<std::size_t>(index)];
        const std::string bvName = "buffer view " + std::to_string(index);
        if (bv.buffer < 0 || static_cast<std::size_t>(bv.buffer) >= m_.buffers.size())
            return fail(Errc::index_out_of_range, what + ": " + bvName + " names buffer " +
                                                      std::to_string(bv.buffer) +
                                                      ", which does not exist (the file has " +
                                                      std::to_string(m_.buffers.size()) + ")");
        const tinygltf::Buffer& b = m_.buffers[static_cast<std::size_t>(bv.buffer)];
        if (b.data.empty() && bv.byteLength > 0)
            return fail(Errc::parse, what + ": buffer " + std::to_string(bv.buffer) +
                                         " is missing (no data was loaded for it)");
        const std::uint64_t offset = bv.byteOffset, length = bv.byteLength;
        if (offset > b.data.size() || length > b.data.size() - offset)
            return fail(Errc::index_out_of_range,
                        what + ": " + bvName + " (bytes " + std::to_string(offset) + ".." +
                            std::to_string(offset + length) + ") lies outside buffer " +
                            std::to_string(bv.buffer) + " (" + std::to_string(b.data.size()) +
                            " bytes)");
        return std::span<const unsigned char>(b.data.data() + offset,
                                              static_cast<std::size_t>(length));
    }

    // Decodes accessor `index`, every range checked here (tinygltf's checks are not relied on).
    Result<Decoded> accessor(int index, const std::string& what) const {
        if (index < 0 || static_cast<std::size_t>(index) >= m_.accessors.size())
            return fail(Errc::index_out_of_range, what + ": accessor " + std::to_string(index) +
                                                      " does not exist (the file has " +
                                                      std::to_string(m_.accessors.size()) + ")");
        const tinygltf::Accessor& a = m_.accessors[static_cast<std::size_t>(index)];
        const std::string accName = what + ": accessor " + std::to_string(index);
        Decoded d;
        d.components = componentCount(a.type);
        const std::uint32_t cs = componentSize(a.componentType);
        if (d.components == 0 || cs == 0)
            return fail(Errc::unsupported, accName + " has an unsupported type or component type");
        d.count = static_cast<std::size_t>(a.count);
        d.componentType = a.componentType;
        d.normalized = a.normalized;
        if (d.count > (std::uint64_t(1) << 32) / (std::uint64_t(d.components) * cs))
            return fail(Errc::invalid_argument, accName + " is too large");
        // Every range is checked before anything is allocated, so that a count the file does not
        // back cannot allocate beyond it.
        auto dense = locate(a, accName, d);
        if (!dense) return dense.error();
        d.values.assign(d.count * d.components, 0.0);
        if (a.bufferView >= 0)
            for (std::size_t i = 0; i < d.count; ++i)
                readElement(dense->bytes.data() + dense->offset + i * dense->stride, d, i);
        if (a.sparse.isSparse)
            if (auto s = applySparse(a, accName, d); !s) return s.error();
        return d;
    }

    // An accessor of `components` components of one of `types`, with `count` elements when
    // count is given.
    Result<Decoded> accessor(int index, const std::string& what, std::uint32_t components,
                             std::initializer_list<int> types, bool allowNormalized,
                             std::optional<std::size_t> count = std::nullopt) const {
        auto d = accessor(index, what);
        if (!d) return d;
        if (d->components != components)
            return fail(Errc::invalid_argument, what + ": accessor " + std::to_string(index) +
                                                    " has " + std::to_string(d->components) +
                                                    " components, expected " +
                                                    std::to_string(components));
        const bool typeOk = std::find(types.begin(), types.end(), d->componentType) != types.end();
        const bool normOk = d->componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
                            (allowNormalized ? d->normalized : !d->normalized);
        if (!typeOk || !normOk)
            return fail(Errc::unsupported, what + ": accessor " + std::to_string(index) +
                                               " has component type " +
                                               componentTypeName(d->componentType) +
                                               (d->normalized ? " (normalized)" : "") +
                                               ", which glTF does not allow here");
        if (count && d->count != *count)
            return fail(Errc::size_mismatch, what + ": accessor " + std::to_string(index) +
                                                 " has " + std::to_string(d->count) +
                                                 " elements, expected " + std::to_string(*count));
        for (double v : d->values)
            if (!std::isfinite(v))
                return fail(Errc::non_finite, what + ": accessor " + std::to_string(index) +
                                                  " holds a NaN or infinite value");
        return d;
    }

  private:
    // Where an accessor's dense elements lie: element i at bytes[offset + i * stride].
    struct Dense {
        std::span<const unsigned char> bytes;
        std::uint64_t stride = 0, offset = 0;
    };

    static std::uint64_t elementBytes(const Decoded& d) {
        return std::uint64_t(d.components) * componentSize(d.componentType);
    }

    // Element i of d from its components at p.
    static void readElement(const unsigned char* p, Decoded& d, std::size_t i) {
        const std::uint32_t cs = componentSize(d.componentType);
        for (std::uint32_t c = 0; c < d.components; ++c)
            d.values[i * d.components + c] =
                readComponent(p + c * cs, d.componentType, d.normalized);
    }

    // The buffer view, stride and offset of accessor a's elements, checked to hold all of them;
    // without a buffer view (zeros, and sparse substitutions), a credible count.
    Result<Dense> locate(const tinygltf::Accessor& a, const std::string& accName,
                         const Decoded& d) const {
        Dense dense;
        dense.stride = elementBytes(d);
        if (a.bufferView < 0) {
            if (d.count > (std::size_t(1) << 24))  // a count this large is no model
                return fail(Errc::invalid_argument, accName + " has no buffer view and " +
                                                        std::to_string(d.count) + " elements");
            return dense;
        }
        auto v = view(a.bufferView, accName);
        if (!v) return v.error();
        dense.bytes = *v;
        const tinygltf::BufferView& bv = m_.bufferViews[static_cast<std::size_t>(a.bufferView)];
        if (bv.byteStride != 0) dense.stride = bv.byteStride;
        if (dense.stride < elementBytes(d) || dense.stride > 252)
            return fail(Errc::invalid_argument, accName + ": byte stride " +
                                                    std::to_string(dense.stride) + " is outside " +
                                                    std::to_string(elementBytes(d)) +
                                                    "..252 (one element to the glTF maximum)");
        dense.offset = a.byteOffset;
        const std::uint64_t span =
            d.count == 0 ? 0 : (std::uint64_t(d.count) - 1) * dense.stride + elementBytes(d);
        if (dense.offset > dense.bytes.size() || span > dense.bytes.size() - dense.offset)
            return fail(Errc::index_out_of_range,
                        accName + " (" + std::to_string(d.count) + " elements, bytes " +
                            std::to_string(dense.offset) + ".." +
                            std::to_string(dense.offset + span) +
                            ") lies outside its buffer view " + std::to_string(a.bufferView) +
                            " (" + std::to_string(dense.bytes.size()) + " bytes)");
        return dense;
    }

    // Accessor a's sparse substitutions into d, their indices and values checked first.
    Status applySparse(const tinygltf::Accessor& a, const std::string& accName, Decoded& d) const {
        const std::string sp = accName + " (sparse)";
        if (a.sparse.count < 0 || static_cast<std::size_t>(a.sparse.count) > d.count)
            return fail(Errc::index_out_of_range, sp + ": " + std::to_string(a.sparse.count) +
                                                      " substitutions for " +
                                                      std::to_string(d.count) + " elements");
        const std::size_t n = static_cast<std::size_t>(a.sparse.count);
        const int ict = a.sparse.indices.componentType;
        if (ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
            ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
            ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
            return fail(Errc::unsupported, sp + ": indices must be unsigned integers");
        const std::uint32_t ics = componentSize(ict);
        auto ib = view(a.sparse.indices.bufferView, sp + " indices");
        if (!ib) return ib.error();
        auto vb = view(a.sparse.values.bufferView, sp + " values");
        if (!vb) return vb.error();
        const std::uint64_t io = std::uint64_t(std::max(0, a.sparse.indices.byteOffset));
        const std::uint64_t vo = std::uint64_t(std::max(0, a.sparse.values.byteOffset));
        if (io > ib->size() || n * ics > ib->size() - io)
            return fail(Errc::index_out_of_range, sp + ": the indices lie outside buffer view " +
                                                      std::to_string(a.sparse.indices.bufferView));
        if (vo > vb->size() || n * elementBytes(d) > vb->size() - vo)
            return fail(Errc::index_out_of_range, sp + ": the values lie outside buffer view " +
                                                      std::to_string(a.sparse.values.bufferView));
        for (std::size_t k = 0; k < n; ++k) {
            const double target = readComponent(ib->data() + io + k * ics, ict, false);
            if (!(target < static_cast<double>(d.count)))
                return fail(Errc::index_out_of_range,
                            sp + ": substitution " + std::to_string(k) + " targets element " +
                                std::to_string(static_cast<std::uint64_t>(target)) + " of " +
                                std::to_string(d.count));
            readElement(vb->data() + vo + k * elementBytes(d), d, static_cast<std::size_t>(target));
        }
        return {};
    }

    const tinygltf::Model& m_;
    std::string name_;
};

constexpr int kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;
constexpr int kU8 = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
constexpr int kU16 = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
constexpr int kU32 = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
constexpr int kI8 = TINYGLTF_COMPONENT_TYPE_BYTE;
constexpr int kI16 = TINYGLTF_COMPONENT_TYPE_SHORT;

Mat4<double> matrixAt(const Decoded& d, std::size_t i) {
    Mat4<double> m(1.0);
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) m[c][r] = d.at(i, static_cast<std::uint32_t>(4 * c + r));
    return m;
}

// Node s's references and rest transform into d (what names it).
Status readNode(const tinygltf::Model& g, const tinygltf::Node& s, const std::string& what,
                const Reader& rd, Node& d) {
    d.name = s.name;
    if (s.mesh >= 0 && static_cast<std::size_t>(s.mesh) >= g.meshes.size())
        return rd.fail(Errc::index_out_of_range,
                       what + " names mesh " + std::to_string(s.mesh) + ", which does not exist");
    if (s.skin >= 0 && static_cast<std::size_t>(s.skin) >= g.skins.size())
        return rd.fail(Errc::index_out_of_range,
                       what + " names skin " + std::to_string(s.skin) + ", which does not exist");
    d.mesh = s.mesh < 0 ? -1 : s.mesh;
    d.skin = s.skin < 0 ? -1 : s.skin;
    if (!s.matrix.empty()) {
        if (s.matrix.size() != 16)
            return rd.fail(Errc::parse, what + ": matrix must have 16 numbers");
        Mat4<double> m;
        for (int c = 0; c < 4; ++c)
            for (int r = 0; r < 4; ++r) m[c][r] = s.matrix[static_cast<std::size_t>(4 * c + r)];
        auto v = vqm::fromMatrix(m);
        if (!v) return rd.fail(v.error().code, what + ": matrix: " + v.error().message);
        d.local = *v;
        d.fromMatrix = true;
        d.matrix = m;
        d.translation = v->v();
        d.rotation = v->q();
        d.scale = Vec3<double>(v->M()[0][0], v->M()[1][1], v->M()[2][2]);
        return {};
    }
    if (!s.translation.empty()) {
        if (s.translation.size() != 3)
            return rd.fail(Errc::parse, what + ": translation must have 3 numbers");
        d.translation = Vec3<double>(s.translation[0], s.translation[1], s.translation[2]);
    }
    if (!s.rotation.empty()) {
        if (s.rotation.size() != 4)
            return rd.fail(Errc::parse, what + ": rotation must have 4 numbers");
        d.rotation = quatWXYZ(s.rotation[3], s.rotation[0], s.rotation[1], s.rotation[2]);
    }
    if (!s.scale.empty()) {
        if (s.scale.size() != 3) return rd.fail(Errc::parse, what + ": scale must have 3 numbers");
        d.scale = Vec3<double>(s.scale[0], s.scale[1], s.scale[2]);
    }
    auto v = VQMd::fromTRS(d.translation, d.rotation, d.scale);
    if (!v) return rd.fail(v.error().code, what + ": " + v.error().message);
    d.local = *v;
    d.rotation = v->q();
    return {};
}

// Parents from the children lists: each node at most one parent, and a forest.
Status linkChildren(const tinygltf::Model& g, const Reader& rd, Model& out) {
    const std::size_t n = out.nodes.size();
    for (std::size_t i = 0; i < n; ++i) {
        for (int c : g.nodes[i].children) {
            if (c < 0 || static_cast<std::size_t>(c) >= n)
                return rd.fail(Errc::index_out_of_range, "node " + std::to_string(i) +
                                                             " has child " + std::to_string(c) +
                                                             ", which does not exist");
            Node& child = out.nodes[static_cast<std::size_t>(c)];
            if (static_cast<std::size_t>(c) == i)
                return rd.fail(Errc::hierarchy_cycle,
                               "node " + std::to_string(i) + " is its own child (a cycle)");
            if (child.parent >= 0)
                return rd.fail(Errc::hierarchy_cycle,
                               "node " + std::to_string(c) + " is a child of both node " +
                                   std::to_string(child.parent) + " and node " + std::to_string(i) +
                                   " (the node tree must be a forest)");
            child.parent = static_cast<std::int32_t>(i);
            out.nodes[i].children.push_back(c);
        }
    }
    const std::vector<std::int32_t> parents = out.parents();
    if (auto levels = analyzeHierarchy(parents); !levels)
        return rd.fail(levels.error().code, "the node tree: " + levels.error().message);
    return {};
}

Status readNodes(const tinygltf::Model& g, const Reader& rd, Model& out) {
    out.nodes.resize(g.nodes.size());
    for (std::size_t i = 0; i < g.nodes.size(); ++i)
        if (auto s = readNode(g, g.nodes[i], "node " + std::to_string(i), rd, out.nodes[i]); !s)
            return s;
    return linkChildren(g, rd, out);
}

Status readSkins(const tinygltf::Model& g, const Reader& rd, Model& out) {
    for (std::size_t k = 0; k < g.skins.size(); ++k) {
        const tinygltf::Skin& s = g.skins[k];
        const std::string what = "skin " + std::to_string(k);
        Skin d;
        d.name = s.name;
        if (s.joints.empty()) return rd.fail(Errc::invalid_argument, what + " has no joints");
        for (int j : s.joints) {
            if (j < 0 || static_cast<std::size_t>(j) >= out.nodes.size())
                return rd.fail(Errc::index_out_of_range,
                               what + " names joint node " + std::to_string(j) +
                                   ", which does not exist (the file has " +
                                   std::to_string(out.nodes.size()) + " nodes)");
            d.joints.push_back(j);
        }
        if (s.skeleton >= 0 && static_cast<std::size_t>(s.skeleton) >= out.nodes.size())
            return rd.fail(Errc::index_out_of_range, what + " names skeleton node " +
                                                         std::to_string(s.skeleton) +
                                                         ", which does not exist");
        d.skeleton = s.skeleton < 0 ? -1 : s.skeleton;
        d.inverseBindMatrices.assign(d.joints.size(), Mat4<double>(1.0));
        if (s.inverseBindMatrices >= 0) {
            auto m = rd.accessor(s.inverseBindMatrices, what + " inverseBindMatrices", 16, {kFloat},
                                 false);
            if (!m) return m.error();
            if (m->count < d.joints.size())
                return rd.fail(Errc::size_mismatch, what + ": " + std::to_string(m->count) +
                                                        " inverse bind matrices for " +
                                                        std::to_string(d.joints.size()) +
                                                        " joints");
            for (std::size_t j = 0; j < d.joints.size(); ++j) {
                Mat4<double> ibm = matrixAt(*m, j);
                if (ibm[0][3] != 0.0 || ibm[1][3] != 0.0 || ibm[2][3] != 0.0 || ibm[3][3] != 1.0)
                    return rd.fail(Errc::projective_matrix,
                                   what + ": inverse bind matrix " + std::to_string(j) +
                                       " is not affine (its last row is not 0 0 0 1)");
                d.inverseBindMatrices[j] = ibm;
            }
        }
        for (const auto& m : d.inverseBindMatrices) d.inverseBindMatricesFloat.emplace_back(m);
        out.skins.push_back(std::move(d));
    }
    return {};
}

// Sampler ss, read for the first channel that uses it (its path decides the output's type).
Status readSampler(const tinygltf::AnimationSampler& ss, const std::string& sw, Path path,
                   const Reader& rd, Sampler& sd) {
    if (ss.interpolation == "LINEAR" || ss.interpolation.empty())
        sd.interpolation = Interpolation::linear;
    else if (ss.interpolation == "STEP")
        sd.interpolation = Interpolation::step;
    else if (ss.interpolation == "CUBICSPLINE")
        sd.interpolation = Interpolation::cubicSpline;
    else
        return rd.fail(Errc::unsupported, sw + ": unsupported interpolation '" +
                                              printable(ss.interpolation) +
                                              "' (LINEAR, STEP and CUBICSPLINE are)");
    auto in = rd.accessor(ss.input, sw + " input", 1, {kFloat}, false);
    if (!in) return in.error();
    if (in->count == 0) return rd.fail(Errc::invalid_argument, sw + " has no keys");
    for (std::size_t i = 0; i < in->count; ++i) {
        if (i > 0 && !(in->values[i] > in->values[i - 1]))
            return rd.fail(
                Errc::invalid_argument,
                sw + ": key times are not strictly increasing (key " + std::to_string(i) + ")");
        sd.times.push_back(static_cast<float>(in->values[i]));
    }
    sd.components = path == Path::rotation ? 4 : 3;
    const std::size_t keys = in->count * (sd.interpolation == Interpolation::cubicSpline ? 3 : 1);
    auto outAcc =
        path == Path::rotation
            ? rd.accessor(ss.output, sw + " output", 4, {kFloat, kI8, kU8, kI16, kU16}, true, keys)
            : rd.accessor(ss.output, sw + " output", 3, {kFloat}, false, keys);
    if (!outAcc) return outAcc.error();
    for (double v : outAcc->values) sd.values.push_back(static_cast<float>(v));
    return {};
}

// The path of channel ch (cw names it); nullopt for a morph-target weights channel, which is
// ignored with a warning.
Result<std::optional<Path>> channelPath(const tinygltf::AnimationChannel& ch, const std::string& cw,
                                        const Reader& rd, Model& out) {
    if (ch.target_path == "translation") return std::optional<Path>(Path::translation);
    if (ch.target_path == "rotation") return std::optional<Path>(Path::rotation);
    if (ch.target_path == "scale") return std::optional<Path>(Path::scale);
    if (ch.target_path == "weights") {
        out.warnings.push_back(cw + ": morph target weights are not supported; ignored");
        return std::optional<Path>();
    }
    return rd.fail(Errc::unsupported,
                   cw + ": unsupported target path '" + printable(ch.target_path) + "'");
}

// Channel c of animation s into d, with its sampler when no earlier channel used it.
// samplerPath: the path each sampler has been read for.
Status readChannel(const tinygltf::Animation& s, std::size_t c, const std::string& what,
                   const Reader& rd, Model& out, Animation& d,
                   std::vector<std::optional<Path>>& samplerPath) {
    const tinygltf::AnimationChannel& ch = s.channels[c];
    const std::string cw = what + " channel " + std::to_string(c);
    if (ch.sampler < 0 || static_cast<std::size_t>(ch.sampler) >= s.samplers.size())
        return rd.fail(
            Errc::index_out_of_range,
            cw + " names sampler " + std::to_string(ch.sampler) + ", which does not exist");
    if (ch.target_node < 0) return {};  // no target node: ignored (glTF 2.0, 5.8)
    if (static_cast<std::size_t>(ch.target_node) >= out.nodes.size())
        return rd.fail(Errc::index_out_of_range, cw + " targets node " +
                                                     std::to_string(ch.target_node) +
                                                     ", which does not exist (the file has " +
                                                     std::to_string(out.nodes.size()) + " nodes)");
    if (out.nodes[static_cast<std::size_t>(ch.target_node)].fromMatrix &&
        ch.target_path != "weights")
        return rd.fail(Errc::invalid_argument,
                       cw + " targets node " + std::to_string(ch.target_node) +
                           ", which has a matrix (an animated node must use TRS)");
    auto path = channelPath(ch, cw, rd, out);
    if (!path) return path.error();
    if (!*path) return {};
    const std::size_t si = static_cast<std::size_t>(ch.sampler);
    if (samplerPath[si] && ((*samplerPath[si] == Path::rotation) != (**path == Path::rotation)))
        return rd.fail(Errc::invalid_argument, cw + ": sampler " + std::to_string(si) +
                                                   " drives both rotation and a vec3 path");
    d.channels.push_back({ch.target_node, **path, ch.sampler});
    if (samplerPath[si]) return {};
    samplerPath[si] = **path;
    Sampler& sd = d.samplers[si];
    const std::string sw = what + " sampler " + std::to_string(si);
    if (auto st = readSampler(s.samplers[si], sw, **path, rd, sd); !st) return st;
    const bool first = d.channels.size() == 1;
    d.start = first ? sd.times.front() : std::min<double>(d.start, sd.times.front());
    d.end = first ? sd.times.back() : std::max<double>(d.end, sd.times.back());
    return {};
}

Status readAnimations(const tinygltf::Model& g, const Reader& rd, Model& out) {
    for (std::size_t k = 0; k < g.animations.size(); ++k) {
        const tinygltf::Animation& s = g.animations[k];
        const std::string what = "animation " + std::to_string(k) +
                                 (s.name.empty() ? std::string() : " '" + s.name + "'");
        Animation d;
        d.name = s.name;
        d.samplers.resize(s.samplers.size());
        std::vector<std::optional<Path>> samplerPath(s.samplers.size());
        for (std::size_t c = 0; c < s.channels.size(); ++c)
            if (auto st = readChannel(s, c, what, rd, out, d, samplerPath); !st) return st;
        out.animations.push_back(std::move(d));
    }
    return {};
}

// The accessor index of attribute `name` of p, or -1.
int attribute(const tinygltf::Primitive& p, const std::string& name) {
    auto it = p.attributes.find(name);
    return it == p.attributes.end() ? -1 : it->second;
}

// POSITION (required), NORMAL and TANGENT (when present) into d.
Status readVertices(const tinygltf::Primitive& p, const std::string& what, const Reader& rd,
                    SkinnedPrimitive& d) {
    if (attribute(p, "POSITION") < 0)
        return rd.fail(Errc::invalid_argument, what + " has no POSITION");
    auto pos = rd.accessor(attribute(p, "POSITION"), what + " POSITION", 3, {kFloat}, false);
    if (!pos) return pos.error();
    d.vertexCount = pos->count;
    const std::size_t n = d.vertexCount;
    for (std::size_t i = 0; i < n; ++i)
        d.positions.emplace_back(pos->at(i, 0), pos->at(i, 1), pos->at(i, 2));
    if (attribute(p, "NORMAL") >= 0) {
        auto a = rd.accessor(attribute(p, "NORMAL"), what + " NORMAL", 3, {kFloat}, false, n);
        if (!a) return a.error();
        for (std::size_t i = 0; i < n; ++i)
            d.normals.emplace_back(a->at(i, 0), a->at(i, 1), a->at(i, 2));
    }
    if (attribute(p, "TANGENT") >= 0) {
        auto a = rd.accessor(attribute(p, "TANGENT"), what + " TANGENT", 4, {kFloat}, false, n);
        if (!a) return a.error();
        for (std::size_t i = 0; i < n; ++i)
            d.tangents.emplace_back(a->at(i, 0), a->at(i, 1), a->at(i, 2), a->at(i, 3));
    }
    return {};
}

// JOINTS_set and WEIGHTS_set into slots 4 x set .. 4 x set + 3 of every vertex of d, each joint
// checked against the skin and each weight non-negative.
Status readInfluenceSet(const tinygltf::Primitive& p, const std::string& what, int set,
                        const Skin& skin, const Reader& rd, SkinnedPrimitive& d) {
    const std::size_t n = d.vertexCount, slots = d.influencesPerVertex;
    const std::string js = "JOINTS_" + std::to_string(set);
    const std::string ws = "WEIGHTS_" + std::to_string(set);
    auto j = rd.accessor(attribute(p, js), what + " " + js, 4, {kU8, kU16}, false, n);
    if (!j) return j.error();
    auto w = rd.accessor(attribute(p, ws), what + " " + ws, 4, {kFloat, kU8, kU16}, true, n);
    if (!w) return w.error();
    for (std::size_t i = 0; i < n; ++i)
        for (std::uint32_t c = 0; c < 4; ++c) {
            const double ji = j->at(i, c), wi = w->at(i, c);
            if (ji >= static_cast<double>(skin.joints.size()))
                return rd.fail(Errc::index_out_of_range,
                               what + " vertex " + std::to_string(i) + ": " + js + " names joint " +
                                   std::to_string(static_cast<std::uint64_t>(ji)) + ", but skin " +
                                   std::to_string(d.skin) + " has " +
                                   std::to_string(skin.joints.size()) + " joints");
            if (wi < 0.0)
                return rd.fail(Errc::invalid_argument, what + " vertex " + std::to_string(i) +
                                                           ": " + ws + " has a negative weight");
            const std::size_t slot = i * slots + 4u * static_cast<std::uint32_t>(set) + c;
            d.joints[slot] = static_cast<std::uint32_t>(ji);
            d.weights[slot] = static_cast<float>(wi);
        }
    return {};
}

// The joints and weights of every vertex (4, or 8 with JOINTS_1 and WEIGHTS_1), not all zero.
Status readInfluences(const tinygltf::Primitive& p, const std::string& what, const Skin& skin,
                      const Reader& rd, SkinnedPrimitive& d, Model& out) {
    const bool second = attribute(p, "JOINTS_1") >= 0,
               secondWeights = attribute(p, "WEIGHTS_1") >= 0;
    const int sets = second && secondWeights ? 2 : 1;
    if (second != secondWeights)
        return rd.fail(Errc::invalid_argument, what + " has only one of JOINTS_1 and WEIGHTS_1");
    if (attribute(p, "JOINTS_2") >= 0 || attribute(p, "WEIGHTS_2") >= 0)
        out.warnings.push_back(what +
                               ": JOINTS_2/WEIGHTS_2 and above are not supported "
                               "(at most 8 influences); ignored");
    d.influencesPerVertex = 4u * static_cast<std::uint32_t>(sets);
    const std::size_t n = d.vertexCount, slots = d.influencesPerVertex;
    d.joints.assign(n * slots, 0);
    d.weights.assign(n * slots, 0.0f);
    for (int set = 0; set < sets; ++set)
        if (auto s = readInfluenceSet(p, what, set, skin, rd, d); !s) return s;
    for (std::size_t i = 0; i < n; ++i) {
        float sum = 0.0f;
        for (std::size_t c = 0; c < slots; ++c) sum += d.weights[i * slots + c];
        if (!(sum > 0.0f))
            return rd.fail(Errc::invalid_argument,
                           what + " vertex " + std::to_string(i) + ": all weights are zero");
    }
    return {};
}

// The primitive's vertex sequence: its indices (each checked against its n vertices), or
// 0..n-1 when it has none.
Result<std::vector<std::uint32_t>> readIndexSequence(const tinygltf::Primitive& p,
                                                     const std::string& what, const Reader& rd,
                                                     std::size_t n) {
    std::vector<std::uint32_t> seq;
    if (p.indices < 0) {
        for (std::size_t i = 0; i < n; ++i) seq.push_back(static_cast<std::uint32_t>(i));
        return seq;
    }
    auto ix = rd.accessor(p.indices, what + " indices", 1, {kU8, kU16, kU32}, false);
    if (!ix) return ix.error();
    for (double v : ix->values) {
        if (v >= static_cast<double>(n))
            return rd.fail(Errc::index_out_of_range,
                           what + ": index " + std::to_string(static_cast<std::uint64_t>(v)) +
                               " is beyond its " + std::to_string(n) + " vertices");
        seq.push_back(static_cast<std::uint32_t>(v));
    }
    return seq;
}

// The primitive's triangles as a list (glTF 2.0, 3.7.2.1): TRIANGLES as given (a count that is a
// multiple of 3), TRIANGLE_STRIP triangle i = (s_i, s_i+1+i%2, s_i+2-i%2) so that every triangle
// keeps the first one's winding, TRIANGLE_FAN triangle i = (s_i+1, s_i+2, s_0). Points and lines
// get none, with a warning.
Status readTriangles(const tinygltf::Primitive& p, const std::string& what, const Reader& rd,
                     SkinnedPrimitive& d, Model& out) {
    if (d.mode != TINYGLTF_MODE_TRIANGLES && d.mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
        d.mode != TINYGLTF_MODE_TRIANGLE_FAN) {
        out.warnings.push_back(what + ": mode " + std::to_string(d.mode) +
                               " is not a triangle list; skinned without faces");
        return {};
    }
    auto seq = readIndexSequence(p, what, rd, d.vertexCount);
    if (!seq) return seq.error();
    const std::vector<std::uint32_t>& s = *seq;
    if (d.mode == TINYGLTF_MODE_TRIANGLES) {
        if (s.size() % 3 != 0)
            return rd.fail(Errc::invalid_argument,
                           what + ": " + std::to_string(s.size()) +
                               (p.indices < 0 ? " unindexed vertices" : " triangle indices") +
                               ", not a multiple of 3");
        d.indices = s;
        return {};
    }
    for (std::size_t i = 0; i + 2 < s.size(); ++i) {
        const std::array<std::uint32_t, 3> t =
            d.mode == TINYGLTF_MODE_TRIANGLE_STRIP
                ? std::array<std::uint32_t, 3>{s[i], s[i + 1 + i % 2], s[i + 2 - i % 2]}
                : std::array<std::uint32_t, 3>{s[i + 1], s[i + 2], s[0]};
        d.indices.insert(d.indices.end(), t.begin(), t.end());
    }
    return {};
}

// Primitive pi of node ni's mesh, when it has joints and weights and the node a skin.
Status readPrimitive(const tinygltf::Model& g, std::size_t ni, std::size_t pi, const Reader& rd,
                     Model& out) {
    const Node& node = out.nodes[ni];
    const tinygltf::Mesh& mesh = g.meshes[static_cast<std::size_t>(node.mesh)];
    const tinygltf::Primitive& p = mesh.primitives[pi];
    const std::string what =
        "mesh " + std::to_string(node.mesh) + " primitive " + std::to_string(pi);
    if (attribute(p, "JOINTS_0") < 0 || attribute(p, "WEIGHTS_0") < 0) return {};
    if (node.skin < 0) {
        out.warnings.push_back(what + " has joints and weights but node " + std::to_string(ni) +
                               " has no skin; not skinned");
        return {};
    }
    SkinnedPrimitive d;
    d.node = static_cast<std::int32_t>(ni);
    d.mesh = node.mesh;
    d.primitive = static_cast<std::int32_t>(pi);
    d.skin = node.skin;
    d.meshName = mesh.name;
    d.mode = p.mode < 0 ? TINYGLTF_MODE_TRIANGLES : p.mode;
    const Skin& skin = out.skins[static_cast<std::size_t>(node.skin)];
    if (auto s = readVertices(p, what, rd, d); !s) return s;
    if (auto s = readInfluences(p, what, skin, rd, d, out); !s) return s;
    if (auto s = readTriangles(p, what, rd, d, out); !s) return s;
    if (!p.targets.empty())
        out.warnings.push_back(what + ": morph targets are not supported; ignored");
    out.primitives.push_back(std::move(d));
    return {};
}

Status readPrimitives(const tinygltf::Model& g, const Reader& rd, Model& out) {
    for (std::size_t ni = 0; ni < out.nodes.size(); ++ni) {
        if (out.nodes[ni].mesh < 0) continue;
        const tinygltf::Mesh& mesh = g.meshes[static_cast<std::size_t>(out.nodes[ni].mesh)];
        for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi)
            if (auto s = readPrimitive(g, ni, pi, rd, out); !s) return s;
    }
    return {};
}

// tinygltf turns JSON into its Value recursively (extras, extensions), so a deep enough document
// overflows the stack; glTF itself nests fewer than 10 levels (test_faults holds the case).
constexpr std::size_t kMaxJsonDepth = 512;

// The deepest nesting of arrays and objects in `json` (strings skipped).
std::size_t jsonDepth(std::string_view json) {
    std::size_t depth = 0, deepest = 0;
    bool inString = false, escape = false;
    for (const char c : json) {
        if (inString) {
            if (escape)
                escape = false;
            else if (c == '\\')
                escape = true;
            else if (c == '"')
                inString = false;
        } else if (c == '"') {
            inString = true;
        } else if (c == '[' || c == '{') {
            deepest = std::max(deepest, ++depth);
        } else if ((c == ']' || c == '}') && depth > 0) {
            --depth;
        }
    }
    return deepest;
}

}  // namespace

Result<Model> loadFromMemory(std::span<const unsigned char> bytes, const std::string& name,
                             const std::filesystem::path& baseDir) {
    if (bytes.size() > std::numeric_limits<unsigned int>::max())
        return makeError(Errc::unsupported, name + ": file too large");
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(skipImage, nullptr);
    tinygltf::Model g;
    std::string err, warn;
    const bool glb = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
    // The JSON: all of a .gltf, the first chunk of a .glb (its length checked by tinygltf later).
    std::string_view json(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    if (glb) {
        std::uint32_t length = 0;
        if (bytes.size() >= 20) std::memcpy(&length, bytes.data() + 12, 4);
        json = json.substr(std::min<std::size_t>(20, json.size()), length);
    }
    if (jsonDepth(json) > kMaxJsonDepth)
        return makeError(Errc::parse, name + ": JSON nested deeper than " +
                                          std::to_string(kMaxJsonDepth) + " levels");
    const auto size = static_cast<unsigned int>(bytes.size());
    bool ok = false;
    try {
        ok =
            glb ? loader.LoadBinaryFromMemory(&g, &err, &warn, bytes.data(), size, baseDir.string())
                : loader.LoadASCIIFromString(&g, &err, &warn,
                                             reinterpret_cast<const char*>(bytes.data()), size,
                                             baseDir.string());
    } catch (const std::exception& e) {
        return makeError(Errc::parse, name + ": " + oneLine(e.what()));
    }
    if (!ok)
        return makeError(
            Errc::parse,
            name + ": " + (err.empty() ? std::string("not a valid glTF file") : oneLine(err)));
    for (const std::string& ext : g.extensionsRequired)
        return makeError(Errc::unsupported, name + ": requires extension " + printable(ext) +
                                                ", which vqm does not support");
    Reader rd(g, name);
    Model model;
    if (auto s = readNodes(g, rd, model); !s) return s.error();
    if (auto s = readSkins(g, rd, model); !s) return s.error();
    if (auto s = readAnimations(g, rd, model); !s) return s.error();
    if (auto s = readPrimitives(g, rd, model); !s) return s.error();
    if (!warn.empty()) model.warnings.push_back(oneLine(warn));
    return model;
}

Result<Model> load(const std::filesystem::path& file) {
    const std::string name = file.string();
    std::ifstream in(file, std::ios::binary);
    if (!in) return makeError(Errc::io, name + ": cannot open: " + std::strerror(errno));
    std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                     std::istreambuf_iterator<char>());
    if (in.bad()) return makeError(Errc::io, name + ": read failed");
    return loadFromMemory(bytes, name, file.parent_path());
}

}  // namespace vqm::gltf
