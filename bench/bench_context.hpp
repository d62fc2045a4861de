// The Vulkan context of a benchmark binary: the default device (ContextOptions{}), opened on
// first use and kept for the whole run, or null (the reason printed once) where there is none.
// Benchmarks only.
#pragma once

#include <cstdio>
#include <memory>
#include <utility>

#include "vqm/gpu/context.hpp"

namespace vqm::bench {

inline vqm::gpu::Context* defaultContext() {
    static std::unique_ptr<vqm::gpu::Context> ctx = [] {
        auto c = vqm::gpu::Context::create({});
        if (!c) {
            std::fprintf(stderr, "no Vulkan context: %s\n", c.error().message.c_str());
            return std::unique_ptr<vqm::gpu::Context>();
        }
        return std::make_unique<vqm::gpu::Context>(std::move(*c));
    }();
    return ctx.get();
}

}  // namespace vqm::bench
