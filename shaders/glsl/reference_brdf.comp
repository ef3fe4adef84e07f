#version 450
#extension GL_GOOGLE_include_directive : require
// The full-BRDF ground truth: for each pixel's normal n and view direction v, the GGX
// microfacet reflection with Smith shadowing and F = 1 (a white metal),
//     L(v) = integral of L(l) D(h) G(v, l) / (4 (n.v)) dl  over n.l > 0,
// by randomised quasi-Monte Carlo: h drawn with density D(h) (n.h) around n, so each sample
// weighs L(l) G(v, l) (v.h) / ((n.v) (n.h)). Unlike the split-sum lobe it depends on n and
// v apart (stretched at grazing views) and loses the energy Smith's G takes away.
// Interface (mirrored by vkenv/gpu/reference.py BRDF_BINDINGS):
//   set 0, binding 0: buffer Normals { vec4 normal[]; }  xyz n (unit), w > 0 to compute
//   set 0, binding 1: samplerCube env
//   set 0, binding 2: buffer Radiance { vec4 out_rgb[]; }
//   set 0, binding 3: buffer Views { vec4 view[]; }  xyz the unit direction to the eye
//   push constant: uint count, uint samples, float roughness, uint seed

#include "ggx.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0, std430) readonly buffer Normals { vec4 normal[]; };
layout(set = 0, binding = 1) uniform samplerCube env;
layout(set = 0, binding = 2, std430) writeonly buffer Radiance { vec4 out_rgb[]; };
layout(set = 0, binding = 3, std430) readonly buffer Views { vec4 view[]; };

layout(push_constant) uniform Push {
    uint count;
    uint samples;
    float roughness;
    uint seed;
} push;

// Smith's masking of one direction for GGX (separable form).
float smith_g1(float c, float alpha) {
    float a2 = alpha * alpha;
    return 2.0 * c / (c + sqrt(a2 + (1.0 - a2) * c * c));
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= push.count) {
        return;
    }
    vec4 nw = normal[i];
    if (nw.w <= 0.0) {
        out_rgb[i] = vec4(0.0);
        return;
    }
    vec3 n = normalize(nw.xyz);
    vec3 v = normalize(view[i].xyz);
    float nv = max(dot(n, v), 1e-4);
    if (push.roughness == 0.0) {
        out_rgb[i] = vec4(textureLod(env, reflect(-v, n), 0.0).rgb, 1.0);
        return;
    }
    float alpha = push.roughness * push.roughness;
    vec2 shift = random2(uvec3(i, 0x85ebca6bu, push.seed));
    vec3 sum = vec3(0.0);
    for (uint k = 0u; k < push.samples; ++k) {
        vec3 h = ggx_half_vector(fract(hammersley(k, push.samples) + shift), alpha, n);
        float vh = dot(v, h);
        vec3 l = 2.0 * vh * h - v;
        float nl = dot(n, l);
        if (nl > 0.0 && vh > 0.0) {
            float g = smith_g1(nv, alpha) * smith_g1(nl, alpha);
            sum += textureLod(env, l, 0.0).rgb * (g * vh / (nv * dot(n, h)));
        }
    }
    out_rgb[i] = vec4(sum / float(push.samples), 1.0);
}
