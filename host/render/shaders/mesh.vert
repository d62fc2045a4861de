#version 450
// The renderer's vertex shader. Vertex input: binding 0 = skinned positions, binding 1 = skinned
// normals, each packed float x, y, z (12-byte stride), as vqm's skinning writes them. Push
// constants: the Frame block below (host/render/src/pipeline.hpp mirrors it).

layout(location = 0) in vec3 inPosition;
layout(location = 1) in vec3 inNormal;

layout(push_constant, std430) uniform Frame {
    mat4 viewProjection;  // offset 0: scene space -> Vulkan clip space (y down, depth [0, 1])
    vec4 light;           // offset 64: unit direction towards the light
    vec4 colour;          // offset 80: base colour
} frame;

layout(location = 0) out vec3 outNormal;

void main() {
    gl_Position = frame.viewProjection * vec4(inPosition, 1.0);
    outNormal = inNormal;
}
