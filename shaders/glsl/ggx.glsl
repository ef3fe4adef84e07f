// GGX (Trowbridge-Reitz) lobe sampling shared by the Monte Carlo material, the prefilter and
// the reference integrator. alpha = roughness^2. Split-sum assumption (Karis 2013): the
// normal and the view direction both equal the lobe's axis R, so a half vector h sampled
// with pdf D(h) (R.h) gives l = reflect(-R, h) with pdf D(h) / 4, and the lobe's estimate
// is sum(L(l) (R.l)) / sum(R.l) over samples with R.l > 0 (docs/accuracy.md has the integral).

#ifndef VKENV_GGX_GLSL
#define VKENV_GGX_GLSL

#include "math.glsl"

// PCG-style 3D hash (Jarzynski and Olano 2020): independent uniform 32-bit values.
uvec3 pcg3d(uvec3 v) {
    v = v * 1664525u + 1013904223u;
    v.x += v.y * v.z; v.y += v.z * v.x; v.z += v.x * v.y;
    v ^= v >> 16u;
    v.x += v.y * v.z; v.y += v.z * v.x; v.z += v.x * v.y;
    return v;
}

vec2 random2(uvec3 key) {
    return vec2(pcg3d(key).xy) * (1.0 / 4294967296.0);
}

vec3 random3(uvec3 key) {
    return vec3(pcg3d(key)) * (1.0 / 4294967296.0);
}

// Hammersley point i of n (van der Corput radical inverse in base 2).
vec2 hammersley(uint i, uint n) {
    return vec2(float(i) / float(n), float(bitfieldReverse(i)) * 2.3283064365386963e-10);
}

// GGX normal distribution D(h) for cos(theta_h) = c.
float ggx_d(float c, float alpha) {
    float a2 = alpha * alpha;
    float d = c * c * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

// Half vector around axis R for uniform xi, distributed as D(h) (R.h).
vec3 ggx_half_vector(vec2 xi, float alpha, vec3 R) {
    float phi = 2.0 * PI * xi.x;
    float c2 = (1.0 - xi.y) / (1.0 + (alpha * alpha - 1.0) * xi.y);
    float c = sqrt(c2);
    float s = sqrt(max(0.0, 1.0 - c2));
    vec3 up = abs(R.z) < 0.999 ? vec3(0.0, 0.0, 1.0) : vec3(1.0, 0.0, 0.0);
    vec3 tx = normalize(cross(up, R));
    vec3 ty = cross(R, tx);
    return normalize(tx * (s * cos(phi)) + ty * (s * sin(phi)) + R * c);
}

// Filtered importance sampling (Krivanek and Colbert 2008): the mip level whose texel
// covers the solid angle 1 / (n pdf) that one of n samples stands for.
float fis_lod(float c_h, float alpha, float n, float face_size) {
    float pdf = ggx_d(c_h, alpha) * 0.25;
    float omega_s = 1.0 / (n * pdf + 1e-30);
    float omega_p = 4.0 * PI / (6.0 * face_size * face_size);
    return max(0.5 * log2(omega_s / omega_p) + 1.0, 0.0);
}

// Sample sequences of ggx_lobe.
const int GGX_RANDOM = 0;       // independent hashes keyed by (key.xy, sample index)
const int GGX_HAMMERSLEY = 1;   // the Hammersley set of n points
const int GGX_SHIFTED = 2;      // the Hammersley set shifted by `shift` (Cranley-Patterson)

// The GGX lobe around R by n importance samples of `env`: rgb the sum of L(l) (R.l), a the
// sum of (R.l), over the samples with R.l > 0. Each sample reads its filtered-importance-
// sampling level for a source of face size fis_face, or level 0 where fis_face is 0. The
// Monte Carlo material, the prefilter and the reference integrator all sample through here.
vec4 ggx_lobe(samplerCube env, vec3 R, float alpha, uint n, int sequence, uvec2 key,
              vec2 shift, float fis_face) {
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    for (uint i = 0u; i < n; ++i) {
        vec2 xi = sequence == GGX_RANDOM ? random2(uvec3(key, i))
                : sequence == GGX_HAMMERSLEY ? hammersley(i, n)
                : fract(hammersley(i, n) + shift);
        vec3 h = ggx_half_vector(xi, alpha, R);
        float rh = dot(R, h);
        vec3 l = 2.0 * rh * h - R;
        float w = dot(R, l);
        if (w > 0.0) {
            float lod = fis_face > 0.0 ? fis_lod(rh, alpha, float(n), fis_face) : 0.0;
            sum += textureLod(env, l, lod).rgb * w;
            weight += w;
        }
    }
    return vec4(sum, weight);
}

#endif
