#version 450
#extension GL_GOOGLE_include_directive : require
// Formula (1) over one chunk of points, in place: p <- T(p), and optionally n <- N n / |N n|
// with N = R M^-T (MATH.md 3.10). The GPU twin of vqm::TransformPointsJob<float>; the host
// (host/src/transform_points.cpp) cuts an input of any size into chunks that fit one binding and
// one dispatch of at most maxComputeWorkGroupCount[0] groups, so the shader sees one chunk.
//
// Contract:
//   - workgroup size: specialization constant 0 (the host picks it; never 1);
//   - point and normal layout: specialization constants 1 and 3, stride 3 (packed x, y, z read
//     as float[]) or stride 4 (vec4; w is passed through unchanged);
//   - form: specialization constant 2, 0 = the quaternion form q (M r) q^-1 + v, 1 = the affine
//     rows [R M | v] computed once on the host;
//   - counts in push constants; invocations at or past `count` do nothing (bounds guard).
#include "vqm.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint POINT_STRIDE = 3;
layout(constant_id = 2) const uint FORM = 0;
layout(constant_id = 3) const uint NORMAL_STRIDE = 0;  // 0: no normals in this job

const uint FORM_QUATERNION = 0;
const uint FORM_AFFINE = 1;

// Mirror: TransformParamsStd430 in host/src/transform_points.cpp (std140 equals std430 here:
// every member is a vec4).
layout(std140, set = 0, binding = 0) uniform Params {
    VQM transform;          // offset   0
    Affine affine;          // offset  80
    vec4 normalMatrix[3];   // offset 128: columns of R M^-T, w unused
} params;

// The same chunk seen in each layout; only the one POINT_STRIDE selects is touched.
layout(std430, set = 0, binding = 1) buffer PointsPacked {
    float xyz[];  // offset 0: x, y, z of point i at 3 i + 0..2
} pointsPacked;
layout(std430, set = 0, binding = 1) buffer PointsVec4 {
    vec4 xyzw[];  // offset 0: point i at 16 i bytes
} pointsVec4;

layout(std430, set = 0, binding = 2) buffer NormalsPacked {
    float xyz[];
} normalsPacked;
layout(std430, set = 0, binding = 2) buffer NormalsVec4 {
    vec4 xyzw[];
} normalsVec4;

// Mirror: PushConstants in host/src/transform_points.cpp.
layout(push_constant) uniform Push {
    uint count;  // offset 0: points in the chunk
} pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) return;

    vec3 p;
    float w = 0.0;
    if (POINT_STRIDE == 4) {
        vec4 r = pointsVec4.xyzw[i];
        p = r.xyz;
        w = r.w;
    } else {
        p = vec3(pointsPacked.xyz[3 * i + 0], pointsPacked.xyz[3 * i + 1], pointsPacked.xyz[3 * i + 2]);
    }

    vec3 o;
    if (FORM == FORM_AFFINE) {
        o = affineTransformPoint(params.affine, p);
    } else {
        o = transformPoint(params.transform, p);
    }

    if (POINT_STRIDE == 4) {
        pointsVec4.xyzw[i] = vec4(o, w);
    } else {
        pointsPacked.xyz[3 * i + 0] = o.x;
        pointsPacked.xyz[3 * i + 1] = o.y;
        pointsPacked.xyz[3 * i + 2] = o.z;
    }

    if (NORMAL_STRIDE != 0) {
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
}
