#version 450
// An experiment for lavapipe (bench/NOTES.md, GPU section): packed points transformed in place
// by the affine form, one invocation per workgroup (local size 1), 4 QUADS points per workgroup,
// every address computed from gl_WorkGroupID and push constants only and no control flow at
// all. Why: llvmpipe's SSBO loads and stores loop over the 8 SIMD lanes (bounds check, branch,
// one scalar access per component each) when the address is divergent, but do a single scalar
// access when NIR's divergence analysis proves the address uniform and no exec mask is active
// (outside any if or loop). A workgroup of one invocation makes every address uniform; the
// arithmetic then runs 8 wide with one useful lane, which costs less than the lane loops.
//
// The host sizes the buffer to a whole number of workgroups' points (no bounds guard: a guard
// is an `if`, and inside it the exec mask would send every access back to the lane loop), and
// dispatches at most maxComputeWorkGroupCount[0] groups at a time with the first group in the
// push constants. QUADS is a preprocessor constant (-DQUADS=8 or 16), so the body is unrolled
// in the source rather than by NIR.
layout(local_size_x_id = 0) in;

layout(std140, set = 0, binding = 0) uniform Params {
    vec4 rows[3];  // [R M | v], row r
} params;
layout(std430, set = 0, binding = 1) buffer Points {
    vec4 xyzw[];  // points 4 j .. 4 j + 3 in xyzw[3 j .. 3 j + 2]
} points;
layout(push_constant) uniform Push {
    uint firstGroup;
} pc;

vec3 tf(vec3 p) {
    vec4 h = vec4(p, 1.0);
    return vec3(dot(params.rows[0], h), dot(params.rows[1], h), dot(params.rows[2], h));
}

void quad(uint j) {
    vec4 a = points.xyzw[j + 0];  // x0 y0 z0 x1
    vec4 b = points.xyzw[j + 1];  // y1 z1 x2 y2
    vec4 c = points.xyzw[j + 2];  // z2 x3 y3 z3
    vec3 o0 = tf(a.xyz);
    vec3 o1 = tf(vec3(a.w, b.xy));
    vec3 o2 = tf(vec3(b.zw, c.x));
    vec3 o3 = tf(c.yzw);
    points.xyzw[j + 0] = vec4(o0, o1.x);
    points.xyzw[j + 1] = vec4(o1.yz, o2.xy);
    points.xyzw[j + 2] = vec4(o2.z, o3);
}

#define Q4(j) quad(j); quad(j + 3); quad(j + 6); quad(j + 9);
#define Q8(j) Q4(j) Q4(j + 12)

void main() {
    uint base = (pc.firstGroup + gl_WorkGroupID.x) * (3 * QUADS);
#if QUADS == 8
    Q8(base)
#elif QUADS == 16
    Q8(base) Q8(base + 24)
#else
#error QUADS must be 8 or 16
#endif
}
