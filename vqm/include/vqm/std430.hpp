// C++ mirrors of the std430 structs the shaders read (shaders/vqm.glsl), with the layout
// checked at compile time. glm::vec3 and glm::mat3 are packed (12 and 36 bytes) while std430
// aligns a vec3 and each mat3 column to 16, so the mirrors use plain float arrays.
#pragma once

#include <cstddef>
#include <cstdint>

#include "vqm/vqm.hpp"

namespace vqm::gpu {

// struct VQM { vec4 v; vec4 q; vec4 M[3]; }: v.w = 0 (the paper's pure quaternion), q as
// (x, y, z, w), M as three columns (w unused).
struct alignas(16) VQMStd430 {
    float v[4];     // offset 0
    float q[4];     // offset 16
    float M[3][4];  // offset 32: M[c][r], column c, row r
};
static_assert(sizeof(VQMStd430) == 80);
static_assert(alignof(VQMStd430) == 16);
static_assert(offsetof(VQMStd430, v) == 0);
static_assert(offsetof(VQMStd430, q) == 16);
static_assert(offsetof(VQMStd430, M) == 32);

// struct Affine { vec4 rows[3]; }: the rows of [R M | v], so a point is three dot products.
struct alignas(16) AffineStd430 {
    float rows[3][4];  // offset 0: rows[r] = ((R M)[r][0..2], v[r])
};
static_assert(sizeof(AffineStd430) == 48);
static_assert(offsetof(AffineStd430, rows) == 0);

VQMStd430 pack(const VQM& t);
// Unpacks and renormalises q; fails on a zero or non-finite result (a broken device result).
Result<VQM> unpack(const VQMStd430& g);
AffineStd430 packAffine(const VQM& t);

}  // namespace vqm::gpu
