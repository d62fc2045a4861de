// bench/chart.py on results made here: `vqm bench --json` at a tiny size and, where the suite is
// built, a short vqm_bench_cpu --benchmark_out. Checks that the markdown table has a row for
// every method of the inputs and a column for every size, and that the PNG is a PNG of a sensible
// size; bad input exits non-zero with one line. Speed is never asserted.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "vqm_file_test_support.hpp"
#include "vqm_process_test_support.hpp"

namespace {

using vqm::test::readBytes;
using vqm::test::runCommand;

const std::string kChart = std::string(VQM_SOURCE_DIR) + "/bench/chart.py";

std::string path(const char* name) {
    return vqm::test::tempDir("vqm_bench_chart") + "/" + name;
}

// The method chart.py names a `vqm bench` row by.
std::string vqmMethod(const nlohmann::json& row) {
    std::string m = row["device"].get<std::string>() + ":";
    for (const char* key : {"job", "layout", "form", "timing"}) {
        const std::string part = row[key].get<std::string>();
        if (part != "-") m += " " + part;
    }
    return m;
}

// The markdown table's first cells (after "| "), one per table row.
std::set<std::string> tableMethods(const std::string& md) {
    std::set<std::string> methods;
    std::size_t pos = 0;
    while ((pos = md.find("\n| ", pos)) != std::string::npos) {
        pos += 3;
        methods.insert(md.substr(pos, md.find(" |", pos) - pos));
    }
    return methods;
}

// The PNG's width and height from its IHDR chunk, or {0, 0} when it is not a PNG.
std::pair<std::uint32_t, std::uint32_t> pngSize(const std::string& png) {
    if (png.size() < 24 || png.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 ||
        png.compare(12, 4, "IHDR") != 0)
        return {0, 0};
    auto be32 = [&](std::size_t at) {
        std::uint32_t v = 0;
        for (std::size_t i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(png[at + i]);
        return v;
    };
    return {be32(16), be32(20)};
}

TEST(bench_chart, TableAndChartOfVqmBenchAndGoogleBenchmark) {
    const std::string bench = path("bench.json"), md = path("table.md"), png = path("chart.png");
    const auto b = runCommand(std::string(VQM_CLI_PATH) +
                              " bench --size 4096 --repetitions 1 --json " + bench);
    ASSERT_EQ(b.code, 0) << b.out;
    std::string inputs = bench;
    std::string gbench;
#ifdef VQM_BENCH_CPU_PATH
    gbench = path("gbench.json");
    const auto g = runCommand(std::string(VQM_BENCH_CPU_PATH) +
                              " --benchmark_filter='^(memcpy|glm_mat3)/1M/threads:[12]/'"
                              " --benchmark_min_time=0.01 --benchmark_out_format=json"
                              " --benchmark_out=" +
                              gbench);
    ASSERT_EQ(g.code, 0) << g.out;
    inputs += " " + gbench;
#endif
    const auto c = runCommand(kChart + " " + inputs + " --title 'chart test' --markdown " + md +
                              " --png " + png);
    ASSERT_EQ(c.code, 0) << c.out;

    const std::string table = readBytes(md);
    ASSERT_FALSE(table.empty()) << md;
    EXPECT_NE(table.find("# chart test"), std::string::npos) << table;
    const std::set<std::string> methods = tableMethods(table);
    EXPECT_TRUE(methods.count("host memcpy")) << table;

    std::ifstream in(bench);
    const nlohmann::json j = nlohmann::json::parse(in);
    ASSERT_FALSE(j["rows"].empty());
    for (const auto& row : j["rows"]) EXPECT_TRUE(methods.count(vqmMethod(row))) << vqmMethod(row);
    // The header has the size columns: 4K (vqm bench), 1M (the Google Benchmark rows).
    const std::string header = table.substr(table.find("| method |"));
    EXPECT_NE(header.find("| 4K |"), std::string::npos) << header.substr(0, 200);
    if (!gbench.empty()) {
        EXPECT_NE(header.find("| 1M |"), std::string::npos) << header.substr(0, 200);
        for (const char* m : {"memcpy/threads:1", "glm_mat3/threads:1"})
            EXPECT_TRUE(methods.count(m)) << m << "\n" << table;
        // The 2-thread memcpy is the roofline: its own fraction is 1.
        if (methods.count("memcpy/threads:2")) {
            EXPECT_NE(table.find("(1.00)"), std::string::npos) << table;
        }
    }

    const std::string image = readBytes(png);
    const auto [w, h] = pngSize(image);
    EXPECT_GE(w, 600u);
    EXPECT_GE(h, 400u);
    EXPECT_LT(image.size(), 200u * 1024u);
}

TEST(bench_chart, BadInputExitsNonZeroWithOneLine) {
    const std::string bad = path("bad.json"), md = path("bad.md");
    vqm::test::writeBytes(bad, "{\"neither\": 1}");
    for (const std::string& args :
         {bad + " --markdown " + md, path("missing.json") + " --markdown " + md}) {
        const auto r = runCommand(kChart + " " + args);
        EXPECT_EQ(r.code, 1) << args << ": " << r.out;
        EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
        EXPECT_TRUE(readBytes(md).empty()) << "no table from bad input";
    }
    const auto none = runCommand(kChart + " " + bad);  // no output asked for: a usage error
    EXPECT_EQ(none.code, 2) << none.out;
}

}  // namespace
