#version 450
#extension GL_GOOGLE_include_directive : require
// Local to model space for many instances of one joint hierarchy: the GPU twin of
// vqm::LocalToModelJob<float>, driven by host/gpu/src/local_to_model.cpp. Transforms are stored
// instance-major (element i * joints + j); the parent array is per joint, shared by every
// instance. The host cuts the instances into chunks that fit one storage binding, so the shader
// sees one chunk: `instances` whole instances starting at element 0 of its bindings.
//
// Two modes (specialization constant 1):
//   MODE_LEVELS (0): one dispatch per depth level d >= 1, invocation g over (instance, k-th joint
//     of the level): data[e] = compose(data[parent element], data[e]), in place. The parent's
//     element is final (its level ran in an earlier dispatch) and data[e] still holds the local
//     transform; no other invocation of the dispatch reads or writes either.
//   MODE_JUMP (1): one round r of pointer jumping, invocation g over (instance, joint):
//     out[e] = P_r[j] < 0 ? in[e] : compose(in[instance, P_r[j]], in[e]). Valid because the law
//     is associative (MATH.md 3.5): after r rounds in[e] maps joint j's frame to the frame of
//     its ancestor P_r[j] (the 2^r-th, or -1 past the root), so it is final once P_r[j] = -1.
//     The pointers P_{r+1}[j] = P_r[P_r[j]] are per joint, shared by every instance, so the host
//     computes them once (O(joints log depth)) and hands all rounds in one read-only table;
//     every binding that several dispatches share is then read-only, and the dispatches of one
//     round (one per chunk) need no barrier between them.
//
// Contract:
//   - workgroup size: specialization constant 0 (the host picks it; never 1);
//   - counts in push constants; invocations at or past `count` do nothing (bounds guard);
//   - the host splits a dispatch of more than maxComputeWorkGroupCount[0] groups into pieces,
//     each with its first invocation in `base`.
//
// compose(), quatMul() and the rest come from vqm.glsl, which mirrors vqm::compose operation for
// operation.
#include "vqm.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint MODE = 0;

const uint MODE_LEVELS = 0;
const uint MODE_JUMP = 1;

// MODE_LEVELS: the transforms, in place. MODE_JUMP: the round's input (only read).
layout(std430, set = 0, binding = 0) buffer DataIn {
    VQM t[];  // offset 0: element e at 80 e bytes (vqm::gpu::VQMStd430)
} dataIn;

// MODE_JUMP: the round's output (the other ping-pong buffer). MODE_LEVELS: the host binds the
// chunk's binding-0 range here too; never accessed.
layout(std430, set = 0, binding = 1) writeonly buffer DataOut {
    VQM t[];  // offset 0: element e at 80 e bytes
} dataOut;

// MODE_LEVELS: the parent array. MODE_JUMP: the pointer table, round r's pointer of joint j at
// entry pointerFirst + j (pointerFirst = r joints), -1 for a root or past it.
layout(std430, set = 0, binding = 2) readonly buffer Pointers {
    int p[];  // offset 0: entry k at 4 k bytes
} pointers;

// MODE_LEVELS: the joints ordered by depth (vqm::HierarchyLevels::order). Unused by MODE_JUMP.
layout(std430, set = 0, binding = 3) readonly buffer Order {
    uint j[];  // offset 0: entry k at 4 k bytes
} order;

// Mirror: PushConstants in host/gpu/src/local_to_model.cpp.
layout(push_constant) uniform Push {
    uint base;          // offset  0: first invocation of this dispatch
    uint count;         // offset  4: invocations of the whole level or round in this chunk
    uint joints;        // offset  8: joints per instance
    uint levelFirst;    // offset 12: MODE_LEVELS: index into order.j of the level's first joint
    uint levelSize;     // offset 16: MODE_LEVELS: joints in the level; MODE_JUMP: = joints
    uint pointerFirst;  // offset 20: MODE_JUMP: index into pointers.p of round r's pointers
} pc;

void main() {
    uint g = pc.base + gl_GlobalInvocationID.x;
    if (g >= pc.count) return;

    uint instance = g / pc.levelSize;
    uint k = g - instance * pc.levelSize;
    uint first = instance * pc.joints;

    if (MODE == MODE_LEVELS) {
        uint j = order.j[pc.levelFirst + k];
        int p = pointers.p[j];  // >= 0: level 0 (the roots) is never dispatched
        uint e = first + j;
        dataIn.t[e] = compose(dataIn.t[first + uint(p)], dataIn.t[e]);
    } else {
        int p = pointers.p[pc.pointerFirst + k];
        uint e = first + k;
        if (p < 0) {
            dataOut.t[e] = dataIn.t[e];
        } else {
            dataOut.t[e] = compose(dataIn.t[first + uint(p)], dataIn.t[e]);
        }
    }
}
