#version 450
#extension GL_GOOGLE_include_directive : require
// The lecture's reflection vertex shader, ported to Vulkan GLSL.
// Interface: frame.glsl (set 0), object.glsl (push constant Object: model, material).
// Inputs: location 0 position, location 1 normal (object space, 24-byte stride).
// Outputs: eye-space position and normal, as the lecture's frag_Position / frag_Normal.

#include "frame.glsl"
#include "object.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;

layout(location = 0) out vec3 eye_position;
layout(location = 1) out vec3 eye_normal;

void main() {
    mat4 model_view = camera.view * obj.model;
    vec4 p = model_view * vec4(in_position, 1.0);
    eye_position = p.xyz;
    // The lecture transforms normals by the model-view matrix itself; its inverse transpose
    // is the same for rotations and uniform scale and stays correct for non-uniform scale.
    eye_normal = transpose(inverse(mat3(model_view))) * in_normal;
    gl_Position = camera.proj * p;
    ROUTE_TO_LAYER();
}
