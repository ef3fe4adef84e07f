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
    vec4 p = camera.inv_proj * vec4(ndc, 1.0, 1.0);
    vec3 eye = camera.inv_view[3].xyz;
    vec3 d = normalize(mat3(camera.inv_view) * (p.xyz / p.w));
    float b = dot(eye, d);
    vec3 q = eye - b * d;
    float h2 = 1.0 - dot(q, q);
    float t = -b - sqrt(max(h2, 0.0));
    vec3 dir = h2 > 0.0 && t > 0.0 ? reflect(d, eye + t * d) : d;
    out_colour = vec4(tonemap(texture(env, env_lookup(dir)).rgb * frame.environment.x), 1.0);
}
