#version 450
#extension GL_GOOGLE_include_directive : require
// Skinning palettes on the device: the GPU twin of vqm::makeSkinPalette<float>, driven by
// host/gpu/src/skinning.cpp. One invocation per joint per instance (never per vertex):
//   A = toMatrix(global) * inverseBind        (glTF 2.0 Skins: joint matrix)
//   palette = { rows of A's top 3x4, rows of the inverse transpose of A's 3x3 }
// with the inverse transpose replaced by zero for a singular A (|det| <= FLT_EPSILON times the
// product of its column lengths), exactly as the CPU reference does.
//
// Contract:
//   - workgroup size: specialization constant 0 (never 1);
//   - invocation g < count handles palette entry g of this chunk (instance-major, joint
//     (first + g) mod joints); invocations past count do nothing (bounds guard);
//   - every array is a vec4 array and each binding starts `*Skip` vec4s before the chunk's first
//     element, so that the host can bind at offsets rounded to minStorageBufferOffsetAlignment.
#include "vqm.glsl"

layout(local_size_x_id = 0) in;

layout(std430, set = 0, binding = 0) readonly buffer Globals {
    vec4 g[];  // offset 0: joint global e at vec4s [5 e, 5 e + 5) (vqm::gpu::VQMStd430)
} globals;

layout(std430, set = 0, binding = 1) readonly buffer InverseBinds {
    vec4 b[];  // offset 0: joint j's inverse bind matrix, rows 0..2 of its 3x4, at [3 j, 3 j + 3)
} inverseBinds;

layout(std430, set = 0, binding = 2) writeonly buffer Palette {
    vec4 p[];  // offset 0: entry e at [6 e, 6 e + 6): affine rows 0..2, normal rows 0..2
} palette;

// The node whose global transform joint j uses: the identity map when binding 0 holds one
// transform per joint (nodes = joints), the skin's joint nodes when it holds every node of a
// posed skeleton (nodes transforms an instance, the output of the hierarchy stage).
layout(std430, set = 0, binding = 3) readonly buffer JointNodes {
    uint n[];  // offset 0: entry j at 4 j bytes
} jointNodes;

// Mirror: PalettePush in host/gpu/src/skinning.cpp.
layout(push_constant) uniform Push {
    uint count;        // offset  0: entries in this chunk
    uint joints;       // offset  4: joints per instance
    uint first;        // offset  8: joint of the chunk's first entry
    uint globalsSkip;  // offset 12: vec4s before the chunk's first global in binding 0
    uint paletteSkip;  // offset 16: vec4s before the chunk's first entry in binding 2
    uint nodes;        // offset 20: transforms an instance in binding 0
} pc;

void main() {
    uint g = gl_GlobalInvocationID.x;
    if (g >= pc.count) return;
    uint e = pc.first + g;  // entry within the chunk's instances, counted from their first joint
    uint instance = e / pc.joints;
    uint j = e - instance * pc.joints;

    // Binding 0 starts at the chunk's first entry (identity map, so the element is g) or at an
    // instance (first = 0, the element is the joint's node of that instance).
    uint gi = pc.globalsSkip + 5u * (instance * pc.nodes + jointNodes.n[j] - pc.first);
    VQM t;
    t.v = globals.g[gi];
    t.q = globals.g[gi + 1u];
    t.M[0] = globals.g[gi + 2u];
    t.M[1] = globals.g[gi + 3u];
    t.M[2] = globals.g[gi + 4u];
    // vqm::toMatrix: [R(q) M | v].
    mat3 L = quatToMat3(t.q) * vqmM(t);

    vec4 b0 = inverseBinds.b[3u * j];
    vec4 b1 = inverseBinds.b[3u * j + 1u];
    vec4 b2 = inverseBinds.b[3u * j + 2u];
    mat3 B = transpose(mat3(b0.xyz, b1.xyz, b2.xyz));  // columns from rows
    vec3 Bt = vec3(b0.w, b1.w, b2.w);

    mat3 A = L * B;
    vec3 At = L * Bt + t.v.xyz;

    float det = determinant(A);
    float scale = length(A[0]) * length(A[1]) * length(A[2]);
    mat3 N = mat3(0.0);
    if (abs(det) > 1.1920928955078125e-7 * scale) N = transpose(inverse(A));

    uint o = pc.paletteSkip + 6u * g;
    for (int r = 0; r < 3; ++r) {
        palette.p[o + uint(r)] = vec4(A[0][r], A[1][r], A[2][r], At[r]);
        palette.p[o + 3u + uint(r)] = vec4(N[0][r], N[1][r], N[2][r], 0.0);
    }
}
