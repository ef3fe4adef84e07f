#version 450
#extension GL_GOOGLE_include_directive : require
// The ground truth: the GGX lobe around each given direction, integrated by brute-force
// randomised quasi-Monte Carlo (no filtering) against level 0 of the environment; two
// seeds give its own noise.
// Interface (mirrored by vkenv/gpu/reference.py REFERENCE_BINDINGS):
//   set 0, binding 0: buffer Directions { vec4 dir[]; }  xyz the lobe axis, w > 0 to compute
//   set 0, binding 1: samplerCube env
//   set 0, binding 2: buffer Radiance { vec4 out_rgb[]; }
//   push constant: uint count, uint samples, float roughness, uint seed

#include "ggx.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0, std430) readonly buffer Directions { vec4 dir[]; };
layout(set = 0, binding = 1) uniform samplerCube env;
layout(set = 0, binding = 2, std430) writeonly buffer Radiance { vec4 out_rgb[]; };

layout(push_constant) uniform Push {
    uint count;
    uint samples;
    float roughness;
    uint seed;
} push;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= push.count) {
        return;
    }
    vec4 d = dir[i];
    if (d.w <= 0.0) {
        out_rgb[i] = vec4(0.0);
        return;
    }
    vec3 R = normalize(d.xyz);
    if (push.roughness == 0.0) {
        out_rgb[i] = vec4(textureLod(env, R, 0.0).rgb, 1.0);
        return;
    }
    float alpha = push.roughness * push.roughness;
    // Randomised quasi-Monte Carlo: the Hammersley points shifted by one random offset per
    // direction and seed (Cranley-Patterson rotation). Unbiased, and on a small bright sun
    // far less noisy than independent samples; two seeds still measure the noise.
    vec2 shift = random2(uvec3(i, 0x9e3779b9u, push.seed));
    vec4 lobe = ggx_lobe(env, R, alpha, push.samples, GGX_SHIFTED, uvec2(0u), shift, 0.0);
    out_rgb[i] = vec4(lobe.rgb / max(lobe.a, 1e-30), 1.0);
}
