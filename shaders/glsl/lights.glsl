// Bright sources split off the environment, evaluated per pixel with the GGX lobe of the
// pixel's own roughness (vkenv/lights.py has the derivation and packs the buffer).
// Interface: set 0, binding 3 of the frame set, std430; reads env (frame.glsl) and the
// prefiltered map (binding 2, declared here).
#ifndef VKENV_LIGHTS_GLSL
#define VKENV_LIGHTS_GLSL

#include "ggx.glsl"

const int NORMALISER_STEPS = 256;

// The GGX-prefiltered map (set 0, binding 2): its level 0 is the smooth remainder.
layout(set = 0, binding = 2) uniform samplerCube prefiltered;

// A lobe this many times wider than a cluster of bright texels sees it as one light.
const float CLUSTER_RATIO = 4.0;

layout(set = 0, binding = 3, std430) readonly buffer Lights {
    uint count;     // bright texels: rows 0 .. 2 count - 1
    uint clusters;  // then 3 rows a cluster
    uint pad1;
    uint pad2;
    float normaliser[NORMALISER_STEPS];  // W(alpha) at alpha = i / (NORMALISER_STEPS - 1)
    // texel: (direction, (r / 2)^2), (excess rgb, omega)
    // cluster: (direction, (r / 2)^2), (excess x omega rgb, r), (first texel, texels, 0, 0)
    vec4 light[];
} lights;

// W(alpha), the lobe's integral, interpolated from the table.
float lobe_normaliser(float alpha) {
    float x = clamp(alpha, 0.0, 1.0) * float(NORMALISER_STEPS - 1);
    int i = min(int(x), NORMALISER_STEPS - 2);
    return mix(lights.normaliser[i], lights.normaliser[i + 1], x - float(i));
}

// One light of energy E omega in direction d.xyz, its lobe widened by d.w = (r / 2)^2.
vec3 light_term(vec3 R, vec4 d, vec3 energy, float a2) {
    float rl = dot(R, d.xyz);
    if (rl <= 0.0) {
        return vec3(0.0);
    }
    float ak = min(sqrt(a2 + d.w), 1.0);
    float ch = sqrt((1.0 + rl) * 0.5);
    return energy * (ggx_d(ch, ak) * rl / lobe_normaliser(ak));
}

vec3 texel_terms(vec3 R, uint first, uint n, float a2) {
    vec3 sum = vec3(0.0);
    for (uint k = first; k < first + n; ++k) {
        vec4 e = lights.light[2u * k + 1u];
        sum += light_term(R, lights.light[2u * k], e.rgb * e.a, a2);
    }
    return sum;
}

// The sum over the lights of E omega D(h) (R.l) / W, each lobe widened by its texel's disc;
// a cluster of texels counts as one light once the lobe is CLUSTER_RATIO times wider.
vec3 bright_sources(vec3 R, float alpha) {
    float a2 = alpha * alpha;
    if (lights.clusters == 0u) {
        return texel_terms(R, 0u, lights.count, a2);
    }
    vec3 sum = vec3(0.0);
    for (uint c = 0u; c < lights.clusters; ++c) {
        uint base = 2u * lights.count + 3u * c;
        vec4 e = lights.light[base + 1u];
        if (alpha > CLUSTER_RATIO * e.w) {
            sum += light_term(R, lights.light[base], e.rgb, a2);
        } else {
            vec4 range = lights.light[base + 2u];
            sum += texel_terms(R, uint(range.x), uint(range.y), a2);
        }
    }
    return sum;
}

// The bright sources around R for a lobe of alpha. Where the lobe is far narrower than a
// texel, the lobe integral of the (bilinearly interpolated) environment is its bilinear
// lookup: the sources' part of it is the environment's level 0 less the smooth
// remainder's (the prefiltered map's level 0), exact at alpha = 0. From a lobe (about
// 2 alpha wide) as wide as a texel up, the per-light sum; from a quarter texel to one, a
// linear blend (the weakest range: see docs/accuracy.md).
vec3 bright_sources_at(vec3 R, float alpha, float face_size) {
    float texel = 1.5707963 / face_size;  // a texel's angle at the face centre
    float t = clamp((2.0 * alpha / texel - 0.25) / 0.75, 0.0, 1.0);
    vec3 sum = t > 0.0 ? bright_sources(normalize(R), alpha) : vec3(0.0);
    if (t < 1.0) {
        vec3 lookup = textureLod(env, R, 0.0).rgb - textureLod(prefiltered, R, 0.0).rgb;
        sum = mix(max(lookup, vec3(0.0)), sum, t);
    }
    return sum;
}

#endif
