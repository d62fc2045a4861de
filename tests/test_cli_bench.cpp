// `vqm bench` run as a process: a smoke test of the JSON fields on every device of this machine
// (lavapipe under VQM_VALIDATION=1), and usage errors. Speed is never asserted.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "vqm_process_test_support.hpp"

namespace {

#ifndef VQM_TEST_GPU
#define VQM_TEST_GPU 0
#endif

using Outcome = vqm::test::CommandRun;

Outcome runVqm(const std::string& args) {
    return vqm::test::runCommand(std::string(VQM_CLI_PATH) + " " + args);
}

std::filesystem::path tempJson() {
    return std::filesystem::temp_directory_path() /
           ("vqm_bench_" + std::to_string(::getpid()) + ".json");
}

TEST(cli_bench, AllDevicesWriteEveryField) {
    const auto file = tempJson();
    const Outcome r =
        runVqm("bench --device all --size 4096 --repetitions 1 --json " + file.string());
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("machine: "), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("median ms"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("load average"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("2 warm-up, then 1 timed"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("driver: "), std::string::npos) << r.out;

    std::ifstream in(file);
    ASSERT_TRUE(in) << file;
    const nlohmann::json j = nlohmann::json::parse(in);
    std::filesystem::remove(file);

    ASSERT_TRUE(j.contains("machine"));
    EXPECT_TRUE(j["machine"]["cpu"].is_string());
    EXPECT_GE(j["machine"]["cores"].get<int>(), 1);
    EXPECT_GT(j["machine"]["memory_gib"].get<double>(), 0.0);
    for (const char* key : {"kernel", "load_average", "date", "description"})
        EXPECT_FALSE(j["machine"][key].get<std::string>().empty()) << key;
    EXPECT_GE(j["options"]["warmups"].get<int>(), 1);
    EXPECT_GE(j["host_memcpy"]["threads"].get<int>(), 1);
    EXPECT_EQ(j["options"]["size"].get<int>(), 4096);
    EXPECT_EQ(j["options"]["repetitions"].get<int>(), 1);
    EXPECT_EQ(j["host_memcpy"]["job"], "memcpy");

    std::set<std::string> kinds;
    for (const auto& d : j["devices"]) {
        for (const char* key : {"name", "kind", "driver", "details"})
            EXPECT_TRUE(d[key].is_string()) << key;
        EXPECT_GT(d["roofline_bytes_per_s"].get<double>(), 0.0);
        kinds.insert(d["kind"].get<std::string>());
    }
    EXPECT_TRUE(kinds.count("cpu"));
    if (VQM_TEST_GPU) {
        EXPECT_TRUE(kinds.count("vulkan")) << "lavapipe expected";
    }

    std::set<std::string> seen;
    for (const auto& row : j["rows"]) {
        for (const char* key : {"device", "job", "layout", "form", "timing", "unit"})
            EXPECT_TRUE(row[key].is_string()) << key;
        for (const char* key : {"size", "bytes", "median_s", "min_s", "max_s", "items_per_s",
                                "gb_per_s", "roofline_fraction", "memcpy_fraction"})
            EXPECT_TRUE(row[key].is_number()) << key;
        EXPECT_EQ(row["times_s"].size(), 1u);
        EXPECT_LE(row["min_s"].get<double>(), row["median_s"].get<double>());
        EXPECT_LE(row["median_s"].get<double>(), row["max_s"].get<double>());
        seen.insert(row["job"].get<std::string>() + "/" + row["layout"].get<std::string>() + "/" +
                    row["form"].get<std::string>() + "/" + row["timing"].get<std::string>());
    }
    for (const char* key : {"copy/-/-/wall", "transform_points/packed/-/wall",
                            "transform_points/vec4/-/wall", "local_to_model/tree64/-/wall",
                            "local_to_model/chain/-/wall", "skinning/lbs4/reference/wall"})
        EXPECT_TRUE(seen.count(key)) << key;
    if (VQM_TEST_GPU) {
        for (const char* layout : {"packed", "vec4"})
            for (const char* form : {"quaternion", "affine"})
                for (const char* timing : {"kernel", "e2e"})
                    EXPECT_TRUE(seen.count(std::string("transform_points/") + layout + "/" + form +
                                           "/" + timing))
                        << layout << form << timing;
        for (const char* key : {"local_to_model/tree64/-/kernel", "local_to_model/chain/-/e2e",
                                "skinning/lbs4/-/kernel", "skinning/lbs4/-/e2e"})
            EXPECT_TRUE(seen.count(key)) << key;
    }
}

TEST(cli_bench, BadOptionsExitTwoWithOneLine) {
    for (const char* args : {"--size 0", "--size x", "--repetitions 0", "--bogus", "--device",
                             "--device ''", "--json ''", "--size 4 --size 4"}) {
        const Outcome r = runVqm(std::string("bench ") + args);
        EXPECT_EQ(r.code, 2) << args << ": " << r.out;
        EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << args << ": " << r.out;
    }
}

TEST(cli_bench, Help) {
    const Outcome r = runVqm("bench --help");
    EXPECT_EQ(r.code, 0);
    EXPECT_NE(r.out.find("--repetitions"), std::string::npos);
}

}  // namespace
