// Fuzzes the transform-option parser (host/cli/transform_options): the input is an argument list,
// one argument per line. Invariant: parsing never crashes; a chain that parses resolves to a VQM
// whose v, q and M are finite with a unit quaternion, or fails with a message; an error
// message is one line. The first line also goes to parseNumberList.
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_support.hpp"
#include "transform_options.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace vqm;
    using namespace vqm::fuzz;
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    std::vector<std::string_view> args;
    for (std::size_t i = 0; i <= text.size();) {
        const std::size_t j = std::min(text.find('\n', i), text.size());
        args.push_back(text.substr(i, j - i));
        i = j + 1;
    }
    auto oneLine = [](const Error& e) {
        check(!e.message.empty() && e.message.find('\n') == std::string::npos,
              "an error message is not one line", e.message);
    };
    if (auto nums = cli::parseNumberList(args[0], 3, "--fuzz"); nums) {
        check(nums->size() == 3, "parseNumberList count");
        for (double v : *nums) check(std::isfinite(v), "parseNumberList gave a non-finite number");
    } else {
        oneLine(nums.error());
    }

    auto chain = cli::parseTransformChain(args);
    if (!chain) {
        oneLine(chain.error());
        return 0;
    }
    auto t = cli::resolve(*chain);
    if (!t) {
        oneLine(t.error());
        return 0;
    }
    const VQMd& m = *t;
    for (int k = 0; k < 3; ++k) {
        check(std::isfinite(m.v()[k]), "a resolved translation is not finite");
        for (int r = 0; r < 3; ++r) check(std::isfinite(m.M()[k][r]), "a resolved M is not finite");
    }
    const auto& q = m.q();
    const double len = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    check(std::abs(len - 1.0) < 1e-9, "a resolved quaternion is not unit", std::to_string(len));
    return 0;
}
