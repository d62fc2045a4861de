#version 450
// An experiment for lavapipe (bench/NOTES.md, GPU section): the job's 8-points-per-invocation
// packed kernel (shaders/transform_points.comp, affine form), but reading the points through a
// uniform texel buffer (rgba32f, texelFetch) instead of the SSBO, writing them to a second
// buffer through an SSBO as before. Why: llvmpipe's SSBO loads loop over the 8 SIMD lanes with
// a bounds check and a branch per lane and component, while a texel fetch goes through
// gallivm's sampler code, which gathers the 8 lanes' texels without a branch per lane. The
// stores keep the lane loop: this halves the lane-loop passes per point (6 -> 3 per 8 points).
// With -DTEXEL_STORE=1 the output is a storage texel buffer (imageStore) too; -DPPI=4, 8 (the
// default) or 16 points per invocation; -DNO_GUARD=1 leaves out the bounds guard (the host pads
// the buffers to whole workgroups), so that no exec mask is live around the accesses.
layout(local_size_x_id = 0) in;

layout(std140, set = 0, binding = 0) uniform Params {
    vec4 rows[3];  // [R M | v], row r
} params;
#if TEXEL_STORE
layout(set = 0, binding = 1, rgba32f) writeonly uniform imageBuffer outTexels;
#define STORE(j, v) imageStore(outTexels, j, v)
#else
layout(std430, set = 0, binding = 1) writeonly buffer Out {
    vec4 xyzw[];  // points 4 j .. 4 j + 3 in xyzw[3 j .. 3 j + 2]
} outPoints;
#define STORE(j, v) outPoints.xyzw[j] = v
#endif
layout(set = 0, binding = 2) uniform samplerBuffer inPoints;  // the same layout, as texels
layout(push_constant) uniform Push {
    uint count;  // points in the buffers (a multiple of PPI: the host pads)
} pc;

vec3 tf(vec3 p) {
    vec4 h = vec4(p, 1.0);
    return vec3(dot(params.rows[0], h), dot(params.rows[1], h), dot(params.rows[2], h));
}

void quad(int j) {
    vec4 a = texelFetch(inPoints, j + 0);  // x0 y0 z0 x1
    vec4 b = texelFetch(inPoints, j + 1);  // y1 z1 x2 y2
    vec4 c = texelFetch(inPoints, j + 2);  // z2 x3 y3 z3
    vec3 o0 = tf(a.xyz);
    vec3 o1 = tf(vec3(a.w, b.xy));
    vec3 o2 = tf(vec3(b.zw, c.x));
    vec3 o3 = tf(c.yzw);
    STORE(j + 0, vec4(o0, o1.x));
    STORE(j + 1, vec4(o1.yz, o2.xy));
    STORE(j + 2, vec4(o2.z, o3));
}

#ifndef PPI
#define PPI 8
#endif

void main() {
    uint first = gl_GlobalInvocationID.x * PPI;
#if !NO_GUARD
    if (first >= pc.count) return;
#endif
    int j = int(3 * (first / 4));
    quad(j);
#if PPI >= 8
    quad(j + 3);
#endif
#if PPI >= 16
    quad(j + 6);
    quad(j + 9);
#endif
}
