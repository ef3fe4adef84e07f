// Directions drawn by the environment's light, and the density they are drawn with
// (vkenv/envlight.py builds the table and has the derivation): a texel by its share of
// the light (a cumulative table walked from its guide entry), then a point uniform in the
// texel's square on its cube face; density P_k S^2 / 4 |q|^3 per steradian.
// Set 1, binding 5 (vkenv/passes/trace.py TRACE_BINDINGS). Directions here are where the
// environment is read (env_lookup's), not the world's.
#ifndef VKENV_ENV_SAMPLING_GLSL
#define VKENV_ENV_SAMPLING_GLSL

#include "cube_faces.glsl"
#include "math.glsl"

layout(set = 1, binding = 5, std430) readonly buffer EnvironmentLight {
    uint size;    // S, the table's face size
    uint count;   // 6 S^2 texels; 0: no light to draw (a black environment)
    uint pad0;
    uint pad1;
    uint word[];  // the cumulative shares (float bits), then the guide
} env_light;

float env_cdf(uint i) {
    return uintBitsToFloat(env_light.word[i]);
}

// The density of directions through texel i, at q (the point on the unit cube's face).
float env_density(uint i, vec3 q) {
    float share = env_cdf(i) - (i > 0u ? env_cdf(i - 1u) : 0.0);
    float s = float(env_light.size);
    float l = length(q);
    return share * s * s * 0.25 * l * l * l;
}

// A unit direction drawn by the light for uniform xi, and its density (pdf, per sr).
vec3 sample_environment(vec3 xi, out float pdf) {
    uint n = env_light.count;
    float u = min(xi.x, ONE_BELOW);
    uint i = env_light.word[n + min(uint(u * float(n)), n - 1u)];
    while (i > 0u && env_cdf(i - 1u) > u) {
        --i;  // the product u n rounded up into the next guide entry
    }
    while (i < n - 1u && env_cdf(i) <= u) {
        ++i;
    }
    uint s = env_light.size;
    uint face = i / (s * s);
    uint k = i - face * s * s;
    vec2 st = (vec2(float(k % s), float(k / s)) + xi.yz) / float(s);
    vec3 q = face_direction(int(face), st);
    pdf = env_density(i, q);
    return normalize(q);
}

// The density sample_environment draws direction d (any length) with.
float environment_pdf(vec3 d) {
    vec3 a = abs(d);
    int face;
    vec2 c;  // face_direction's (2 st - 1)
    float m;
    if (a.x >= a.y && a.x >= a.z) {
        m = a.x;
        face = d.x > 0.0 ? 0 : 1;
        c = vec2(d.x > 0.0 ? -d.z : d.z, -d.y);
    } else if (a.y >= a.z) {
        m = a.y;
        face = d.y > 0.0 ? 2 : 3;
        c = vec2(d.x, d.y > 0.0 ? d.z : -d.z);
    } else {
        m = a.z;
        face = d.z > 0.0 ? 4 : 5;
        c = vec2(d.z > 0.0 ? d.x : -d.x, -d.y);
    }
    if (!(m > 0.0)) {
        return 0.0;
    }
    uint s = env_light.size;
    vec2 st = (c / m) * 0.5 + 0.5;
    uvec2 t = uvec2(clamp(st * float(s), vec2(0.0), vec2(float(s) - 0.5)));
    return env_density(uint(face) * s * s + t.y * s + t.x, d / m);
}

#endif
