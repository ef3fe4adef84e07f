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
    // from the eye (eye-space origin); a local environment is box-projected from there
    vec3 str = env_direction(vec3(0.0), p.xyz / p.w);
    out_colour = target_colour(vec4(tonemap(texture(env, str).rgb), 1.0));
}
