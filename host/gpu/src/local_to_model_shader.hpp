// The host side of shaders/local_to_model.comp that more than one job needs: its push constants
// and specialization constants (host/gpu/src/local_to_model.cpp, and the posing stage of
// host/gpu/src/skinning.cpp, which records the same levels dispatches into its own submission).
#pragma once

#include <cstddef>
#include <cstdint>

namespace vqm::gpu::local_to_model_shader {

// Mirror of the `Push` push-constant block of shaders/local_to_model.comp.
struct PushConstants {
    std::uint32_t base = 0;          // offset  0: first invocation of this dispatch
    std::uint32_t count = 0;         // offset  4: invocations of the level/round in the chunk
    std::uint32_t joints = 0;        // offset  8: joints per instance
    std::uint32_t levelFirst = 0;    // offset 12: levels: first index into the order
    std::uint32_t levelSize = 0;     // offset 16: levels: joints in the level; jump: joints
    std::uint32_t pointerFirst = 0;  // offset 20: jump: round r's pointers in the table
};
static_assert(sizeof(PushConstants) == 24);
static_assert(offsetof(PushConstants, base) == 0);
static_assert(offsetof(PushConstants, count) == 4);
static_assert(offsetof(PushConstants, joints) == 8);
static_assert(offsetof(PushConstants, levelFirst) == 12);
static_assert(offsetof(PushConstants, levelSize) == 16);
static_assert(offsetof(PushConstants, pointerFirst) == 20);

// Specialization constant 1 of local_to_model.comp (0 is the workgroup size).
constexpr std::uint32_t kSpecMode = 1;
constexpr std::uint32_t kModeLevels = 0;
constexpr std::uint32_t kModeJump = 1;

}  // namespace vqm::gpu::local_to_model_shader
