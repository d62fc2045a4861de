#version 450
// Linear blend skinning on the device: the GPU twin of vqm::SkinningJob<float>, driven by
// host/gpu/src/skinning.cpp. Invocation (x, y) skins vertex x of this chunk for instance y of it:
//   w_k = weight_k / sum(weights)              (divided on the host at upload, in float as the
//                                               CPU reference does; zero weights skipped)
//   position' = (sum w_k A_k) (position, 1)
//   normal'   = normalize((sum w_k N_k) normal), zero for a zero result (no NaN)
//   tangent'  = (normalize((sum w_k A3_k) tangent.xyz), tangent.w), zero xyz likewise
// where A_k, N_k are the palette rows of joint k of the instance (skin_palette.comp).
//
// Contract:
//   - workgroup size: specialization constant 0 (never 1) in x, 1 in y;
//   - INFLUENCES (constant 1) joints per vertex, 1..8 or more: the host validated every joint
//     index against the joint count and every weight (finite, >= 0, positive sum) when the mesh
//     was uploaded;
//   - NORMALS / TANGENTS (constants 2, 3): whether to skin them; when false their bindings are
//     bound to a dummy range and never accessed;
//   - invocations with x >= vertexCount or y >= instanceCount do nothing (bounds guard); the
//     host sizes each chunk to fit one dispatch and one binding, so there is no base offset;
//   - each binding starts `*Skip` elements (of its array's type) before the chunk's first
//     element, so that the host can bind at offsets rounded to minStorageBufferOffsetAlignment;
//   - output element of (x, y) is y * outStride + x (outStride = the mesh's vertex count when a
//     chunk spans instances).
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint INFLUENCES = 4;
layout(constant_id = 2) const bool NORMALS = false;
layout(constant_id = 3) const bool TANGENTS = false;
const uint GROUPS = (INFLUENCES + 3u) / 4u;  // joint and weight vec4s per vertex

// The mesh as SkinnedMesh stores it on the device (host/gpu/src/skinning.cpp): one vec4 per vertex
// for position, normal and tangent, and GROUPS uvec4 joints and vec4 weights per vertex, the
// weights already divided by their sum on the host (padding slots: joint 0, weight 0). Fewer,
// wider loads: lavapipe pays a loop over the SIMD lanes for every storage-buffer access. The
// palette is read straight from its buffer, not staged in shared memory, whose barrier costs
// more than the loads it saves (bench/NOTES.md, Skinning).
layout(std430, set = 0, binding = 0) readonly buffer Positions { vec4 p[]; } positions;
layout(std430, set = 0, binding = 1) readonly buffer Normals { vec4 n[]; } normals;
layout(std430, set = 0, binding = 2) readonly buffer Tangents { vec4 t[]; } tangents;
layout(std430, set = 0, binding = 3) readonly buffer Joints { uvec4 j[]; } joints;
layout(std430, set = 0, binding = 4) readonly buffer Weights { vec4 w[]; } weights;
layout(std430, set = 0, binding = 5) readonly buffer Palette { vec4 p[]; } palette;  // 6 a joint
// The caller's layout: packed float x, y, z (positions, normals) and x, y, z, w (tangents).
layout(std430, set = 0, binding = 6) writeonly buffer OutPositions { float f[]; } outPositions;
layout(std430, set = 0, binding = 7) writeonly buffer OutNormals { float f[]; } outNormals;
layout(std430, set = 0, binding = 8) writeonly buffer OutTangents { float f[]; } outTangents;

// Mirror: SkinPush in host/gpu/src/skinning.cpp.
layout(push_constant) uniform Push {
    uint vertexCount;      // offset  0: vertices in this chunk
    uint instanceCount;    // offset  4: instances in this chunk
    uint joints;           // offset  8: joints per instance (palette entries per instance)
    uint outStride;        // offset 12: output elements per instance
    uint positionSkip;     // offset 16: vec4s, binding 0
    uint normalSkip;       // offset 20: vec4s, binding 1
    uint tangentSkip;      // offset 24: vec4s, binding 2
    uint jointSkip;        // offset 28: uvec4s, binding 3 (weights use the same skip in vec4s)
    uint paletteSkip;      // offset 32: vec4s, binding 5
    uint outPositionSkip;  // offset 36: floats, binding 6
    uint outNormalSkip;    // offset 40: floats, binding 7
    uint outTangentSkip;   // offset 44: floats, binding 8
} pc;

vec3 normalizedOrZero(vec3 v) {
    float len = length(v);
    return len > 0.0 ? v / len : vec3(0.0);
}

void main() {
    uint x = gl_GlobalInvocationID.x;
    uint y = gl_GlobalInvocationID.y;
    if (x >= pc.vertexCount || y >= pc.instanceCount) return;
    uint pal = pc.paletteSkip + 6u * y * pc.joints;

    vec4 a0 = vec4(0.0), a1 = vec4(0.0), a2 = vec4(0.0);
    vec3 n0 = vec3(0.0), n1 = vec3(0.0), n2 = vec3(0.0);
    for (uint g = 0u; g < GROUPS; ++g) {
        uvec4 jj = joints.j[pc.jointSkip + x * GROUPS + g];
        vec4 ww = weights.w[pc.jointSkip + x * GROUPS + g];
        for (uint c = 0u; c < 4u; ++c) {
            float w = ww[c];
            if (w == 0.0) continue;
            uint e = pal + 6u * jj[c];
            a0 += w * palette.p[e];
            a1 += w * palette.p[e + 1u];
            a2 += w * palette.p[e + 2u];
            if (NORMALS) {
                n0 += w * palette.p[e + 3u].xyz;
                n1 += w * palette.p[e + 4u].xyz;
                n2 += w * palette.p[e + 5u].xyz;
            }
        }
    }

    uint o = y * pc.outStride + x;
    vec4 p = vec4(positions.p[pc.positionSkip + x].xyz, 1.0);
    uint po = pc.outPositionSkip + 3u * o;
    outPositions.f[po] = dot(a0, p);
    outPositions.f[po + 1u] = dot(a1, p);
    outPositions.f[po + 2u] = dot(a2, p);
    if (NORMALS) {
        vec3 n = normals.n[pc.normalSkip + x].xyz;
        vec3 r = normalizedOrZero(vec3(dot(n0, n), dot(n1, n), dot(n2, n)));
        uint no = pc.outNormalSkip + 3u * o;
        outNormals.f[no] = r.x;
        outNormals.f[no + 1u] = r.y;
        outNormals.f[no + 2u] = r.z;
    }
    if (TANGENTS) {
        vec4 t = tangents.t[pc.tangentSkip + x];
        vec3 r = normalizedOrZero(vec3(dot(a0.xyz, t.xyz), dot(a1.xyz, t.xyz), dot(a2.xyz, t.xyz)));
        uint to = pc.outTangentSkip + 4u * o;
        outTangents.f[to] = r.x;
        outTangents.f[to + 1u] = r.y;
        outTangents.f[to + 2u] = r.z;
        outTangents.f[to + 3u] = t.w;
    }
}
