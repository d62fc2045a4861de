#version 450
// Diffuse shading, two-sided (|n . l|, the meshes are drawn without culling), with an ambient
// term; a vertex without a normal (zero) gets a flat mid shade. Alpha is 1 on every drawn pixel.

layout(push_constant, std430) uniform Frame {
    mat4 viewProjection;  // offset 0
    vec4 light;           // offset 64: unit direction towards the light
    vec4 colour;          // offset 80: base colour
} frame;

layout(location = 0) in vec3 normal;
layout(location = 0) out vec4 outColour;

void main() {
    const float len = length(normal);
    const float diffuse = len > 1e-6 ? abs(dot(normal / len, frame.light.xyz)) : 0.5;
    outColour = vec4(frame.colour.rgb * (0.2 + 0.8 * diffuse), 1.0);
}
