#version 450
#extension GL_GOOGLE_include_directive : require
// Formula (1) over one chunk of points, in place: p <- T(p), and optionally n <- N n / |N n|
// with N = R M^-T (MATH.md 3.10). The GPU twin of vqm::TransformPointsJob<float>; the host
// (host/gpu/src/transform_points.cpp) cuts an input of any size into chunks that fit one binding and
// one dispatch of at most maxComputeWorkGroupCount[0] groups, so the shader sees one chunk.
//
// Contract:
//   - workgroup size: specialization constant 0 (the host picks it; never 1);
//   - point and normal layout: specialization constants 1 and 3, stride 3 (packed x, y, z read
//     as float[]) or stride 4 (vec4; w is passed through unchanged);
//   - form: specialization constant 2, 0 = the quaternion form q (M r) q^-1 + v, 1 = the affine
//     rows [R M | v] computed once on the host;
//   - points per invocation: specialization constant 4, 1 or a multiple of 4 (at most 16).
//     With 4 k points an invocation of a packed chunk reads and writes 3 k whole vec4 (4 points
//     are 48 bytes) instead of 12 k single floats, and a vec4 chunk 4 k contiguous records. Why:
//     lavapipe (llvmpipe) turns every SSBO access whose address differs between SIMD lanes into
//     a loop over the 8 lanes with a bounds check and a branch per component, so the cost goes
//     with the number of load/store instructions far more than with the bytes; one vec4 access
//     pays that loop once for four floats (bench/NOTES.md, GPU section). With P > 1 the chunk
//     buffers hold a whole number of invocations' points, ceil(count / P) P: the last
//     invocation transforms the padding past `count` too (garbage in, garbage out, never read);
//   - counts in push constants; invocations whose first point is at or past `count` do nothing
//     (bounds guard).
#include "vqm.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint POINT_STRIDE = 3;
layout(constant_id = 2) const uint FORM = 0;
layout(constant_id = 3) const uint NORMAL_STRIDE = 0;  // 0: no normals in this job
layout(constant_id = 4) const uint POINTS_PER_INVOCATION = 1;

const uint FORM_QUATERNION = 0;
const uint FORM_AFFINE = 1;

// Mirror: TransformParamsStd430 in host/gpu/src/transform_points.cpp (std140 equals std430 here:
// every member is a vec4).
layout(std140, set = 0, binding = 0) uniform Params {
    VQM transform;          // offset   0
    Affine affine;          // offset  80
    vec4 normalMatrix[3];   // offset 128: columns of R M^-T, w unused
} params;

// The same chunk seen as floats and as vec4; only the views POINT_STRIDE and
// POINTS_PER_INVOCATION select are touched. A packed chunk starts at offset 0 of its buffer, so
// 4 points (48 bytes) are 3 whole, aligned vec4.
layout(std430, set = 0, binding = 1) buffer PointsPacked {
    float xyz[];  // offset 0: x, y, z of point i at 3 i + 0..2
} pointsPacked;
layout(std430, set = 0, binding = 1) buffer PointsVec4 {
    vec4 xyzw[];  // offset 0: stride 4: point i at 16 i bytes; stride 3: points 4 j .. 4 j + 3
                  // in xyzw[3 j .. 3 j + 2]
} pointsVec4;

layout(std430, set = 0, binding = 2) buffer NormalsPacked {
    float xyz[];
} normalsPacked;
layout(std430, set = 0, binding = 2) buffer NormalsVec4 {
    vec4 xyzw[];
} normalsVec4;

// Mirror: PushConstants in host/gpu/src/transform_points.cpp.
layout(push_constant) uniform Push {
    uint count;  // offset 0: points in the chunk
} pc;

vec3 transformOne(vec3 p) {
    if (FORM == FORM_AFFINE) return affineTransformPoint(params.affine, p);
    return transformPoint(params.transform, p);
}

void transformNormalAt(uint i) {
    mat3 N = mat3(params.normalMatrix[0].xyz, params.normalMatrix[1].xyz, params.normalMatrix[2].xyz);
    if (NORMAL_STRIDE == 4) {
        vec4 n = normalsVec4.xyzw[i];
        normalsVec4.xyzw[i] = vec4(transformNormal(N, n.xyz), n.w);
    } else {
        vec3 n = vec3(normalsPacked.xyz[3 * i + 0], normalsPacked.xyz[3 * i + 1], normalsPacked.xyz[3 * i + 2]);
        vec3 m = transformNormal(N, n);
        normalsPacked.xyz[3 * i + 0] = m.x;
        normalsPacked.xyz[3 * i + 1] = m.y;
        normalsPacked.xyz[3 * i + 2] = m.z;
    }
}

// Point i (and its normal) alone: the one-point-per-invocation kernel, and the tail.
void transformAt(uint i) {
    if (POINT_STRIDE == 4) {
        vec4 r = pointsVec4.xyzw[i];
        pointsVec4.xyzw[i] = vec4(transformOne(r.xyz), r.w);
    } else {
        vec3 p = vec3(pointsPacked.xyz[3 * i + 0], pointsPacked.xyz[3 * i + 1], pointsPacked.xyz[3 * i + 2]);
        vec3 o = transformOne(p);
        pointsPacked.xyz[3 * i + 0] = o.x;
        pointsPacked.xyz[3 * i + 1] = o.y;
        pointsPacked.xyz[3 * i + 2] = o.z;
    }
    if (NORMAL_STRIDE != 0) transformNormalAt(i);
}

// Points first .. first + 3 of a packed chunk: three vec4 in, three vec4 out.
void transformPackedQuad(uint first) {
    uint j = 3 * (first / 4);
    vec4 a = pointsVec4.xyzw[j + 0];  // x0 y0 z0 x1
    vec4 b = pointsVec4.xyzw[j + 1];  // y1 z1 x2 y2
    vec4 c = pointsVec4.xyzw[j + 2];  // z2 x3 y3 z3
    vec3 o0 = transformOne(a.xyz);
    vec3 o1 = transformOne(vec3(a.w, b.xy));
    vec3 o2 = transformOne(vec3(b.zw, c.x));
    vec3 o3 = transformOne(c.yzw);
    pointsVec4.xyzw[j + 0] = vec4(o0, o1.x);
    pointsVec4.xyzw[j + 1] = vec4(o1.yz, o2.xy);
    pointsVec4.xyzw[j + 2] = vec4(o2.z, o3);
}

void main() {
    if (POINTS_PER_INVOCATION == 1) {
        uint i = gl_GlobalInvocationID.x;
        if (i >= pc.count) return;
        transformAt(i);
        return;
    }
    // Invocation g owns points [g P, g P + P), P = POINTS_PER_INVOCATION (a multiple of 4), and
    // transforms all P even past `count`: the host sizes every chunk buffer to a whole number of
    // invocations and never reads the points past `count` back. No tail branch: llvmpipe runs
    // both sides of a branch under a lane mask, so a per-point tail path would cost every
    // invocation its (masked) loads and stores.
    uint first = gl_GlobalInvocationID.x * POINTS_PER_INVOCATION;
    if (first >= pc.count) return;
    if (POINT_STRIDE == 4) {
        for (uint k = 0; k < POINTS_PER_INVOCATION; ++k) {
            vec4 r = pointsVec4.xyzw[first + k];
            pointsVec4.xyzw[first + k] = vec4(transformOne(r.xyz), r.w);
        }
    } else {
        for (uint k = 0; k < POINTS_PER_INVOCATION; k += 4) transformPackedQuad(first + k);
    }
    if (NORMAL_STRIDE != 0)
        for (uint k = 0; k < POINTS_PER_INVOCATION; ++k) transformNormalAt(first + k);
}
