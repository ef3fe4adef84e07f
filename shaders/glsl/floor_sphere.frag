#version 450
#extension GL_GOOGLE_include_directive : require
// A yardstick, not a renderer's shader: benchmarks/bench_render.py's floor for a mirror
// sphere with its skybox. One full-screen pass (skybox.vert) in which every pixel casts
// its ray at the unit sphere at the world's origin and reads the environment once: at
// the reflected direction where the ray meets the sphere, at the ray's own direction
// where it does not. No triangles, no depth, no second draw: the least a frame of the
// lecture's sphere and its background can cost on a device.
// Interface: frame.glsl (set 0). Input: location 0, clip-space xy.

#include "frame.glsl"

layout(location = 0) in vec2 ndc;
layout(location = 0) out vec4 out_colour;

void main() {
    // in the eye's frame: the ray from the origin along d, the sphere's centre at c
    vec4 p = camera.inv_proj * vec4(ndc, 1.0, 1.0);
    vec3 d = normalize(p.xyz / p.w);
    vec3 c = camera.view[3].xyz;
    float b = dot(c, d);
    vec3 q = b * d - c;
    float h2 = 1.0 - dot(q, q);
    float t = b - sqrt(max(h2, 0.0));
    vec3 dir = h2 > 0.0 && t > 0.0 ? reflect(d, t * d - c) : d;
    out_colour = target_colour(vec4(tonemap(texture(env, mat3(camera.env_from_eye) * dir).rgb), 1.0));
}
