// Fuzzes the glTF loader (host/gltf: tinygltf, then every accessor, view and sparse range checked
// by vqm_gltf), .gltf JSON and .glb alike (chosen by content). External URIs resolve in an empty
// directory. Invariant: a model that loads has a node tree that analyzeHierarchy accepts, one
// rest local per node, and an error is one line.
#include <unistd.h>

#include <filesystem>
#include <span>
#include <string>

#include "fuzz_support.hpp"
#include "vqm/gltf/model.hpp"
#include "vqm/hierarchy.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace vqm;
    using namespace vqm::fuzz;
    static const std::filesystem::path empty = [] {
        std::string templ = "/tmp/vqm_fuzz_gltf_XXXXXX";
        if (::mkdtemp(templ.data()) == nullptr) fail("mkdtemp");
        return std::filesystem::path(templ);
    }();
    auto model =
        gltf::loadFromMemory(std::span<const unsigned char>(data, size), "fuzz.gltf", empty);
    if (!model) {
        check(model.error().message.find('\n') == std::string::npos, "a multi-line error",
              model.error().message);
        return 0;
    }
    const auto parents = model->parents();
    auto levels = analyzeHierarchy(parents);
    check(bool(levels), "a loaded model's node tree is not a forest",
          levels ? "" : levels.error().message);
    check(model->restLocals().size() == parents.size(), "rest locals per node");
    return 0;
}
