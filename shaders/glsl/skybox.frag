#version 450
#extension GL_GOOGLE_include_directive : require
// The skybox: the environment seen in the direction through each pixel.
// Interface: frame.glsl (set 0). Input: location 0, clip-space xy.

#include "frame.glsl"

layout(location = 0) in vec2 ndc;
layout(location = 0) out vec4 out_colour;

void main() {
    // A point on the near plane (depth 1 with reversed depth), back to eye space.
    vec4 p = camera.inv_proj * vec4(ndc, 1.0, 1.0);
    vec3 dir = mat3(camera.inv_view) * (p.xyz / p.w);
    dir = box_project(camera.inv_view[3].xyz, dir);  // a local environment, seen from the eye
    out_colour = vec4(tonemap(texture(env, env_lookup(dir)).rgb * frame.environment.x), 1.0);
}
