// Shared interface of the graphics shaders (mirrored by vkenv/renderer.py FRAME_BINDINGS,
// checked against SPIR-V reflection by tests/test_shaders.py):
//   set 0, binding 0: Frame uniform block (std140), per frame
//   set 0, binding 1: samplerCube env, the environment with its full mip chain
// Specialization constant 1: TONEMAP (tonemap.glsl), applied after exposure.
#ifndef VKENV_FRAME_GLSL
#define VKENV_FRAME_GLSL

layout(set = 0, binding = 0, std140) uniform Frame {
    mat4 view;       // world -> eye
    mat4 proj;       // eye -> Vulkan clip (y down, reversed depth)
    mat4 inv_view;   // eye -> world: turns eye-space reflections into lookup vectors
    mat4 inv_proj;
    vec4 exposure;   // x: exposure multiplier
    vec4 prefilter;  // the prefiltered map's levels (vkenv.ggx.PrefilterLayout.uniforms):
                     // level of roughness r in the stored map = r^y * x - z
    mat4 env_from_world;  // world direction -> where the environment data is read
                          // (vkenv.transforms.environment_matrix: rotation, up, mirror)
    vec4 environment;     // x: the environment's intensity
    vec4 box_min;         // a local environment (vkenv.prepare.box_uniforms): its box's
    vec4 box_max;         // lowest corner (w 1 when there is one), highest corner,
    vec4 capture;         // and the point it was captured from; all 0 when it is distant
} frame;

layout(set = 0, binding = 1) uniform samplerCube env;

// The direction the environment (and every map made from it) is read at for a world one.
vec3 env_lookup(vec3 world) {
    return mat3(frame.env_from_world) * world;
}

// Box projection (parallax correction, Lagarde & Zanuttini 2012): a ray from world point
// p along d meets the local environment's box where it leaves it; the environment holds
// what the capture point sees in that direction. A distant environment: d itself. A
// point outside the box looks from where it is (t clamped at 0).
vec3 box_project(vec3 p, vec3 d) {
    if (frame.box_min.w == 0.0) {
        return d;
    }
    vec3 safe = mix(vec3(1e-20), vec3(-1e-20), lessThan(d, vec3(0.0)));
    vec3 inv = 1.0 / mix(d, safe, lessThan(abs(d), vec3(1e-20)));
    vec3 far_t = max((frame.box_max.xyz - p) * inv, (frame.box_min.xyz - p) * inv);
    float t = max(min(min(far_t.x, far_t.y), far_t.z), 0.0);
    return p + d * t - frame.capture.xyz;
}

layout(constant_id = 1) const int TONEMAP = 0;

#include "tonemap.glsl"

vec3 tonemap(vec3 c) {
    return tonemap_exposed(c, frame.exposure.x);
}

#endif
