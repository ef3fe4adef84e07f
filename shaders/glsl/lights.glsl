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

// A cluster of bright texels counts as one light once the lobe's width and its distance
// from R together exceed this many times its radius.
const float CLUSTER_RATIO = 4.0;
// The near-lobe quadrature: rings inside the core and across its soft edge, points a ring,
// and the core's radius in texels.
const int EDGE_RINGS = 2;
// A light within this many footprint widths of R is averaged over its footprint by nine
// points; farther, its centre with a second-order correction.
const float TENT_REACH = 4.0;
const int RING_POINTS = 12;
const float RING_RATIO = 1.5;
const int MAX_TAIL_RINGS = 8;
const float CORE_TEXELS = 3.0;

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

// The near part of the lobe: the weight 1 - s(d) of the partition of unity whose far part
// s(d) the lights carry; d the angle from R, s rising from 0 at core - edge to 1 at
// core + edge (core = 0: no near part).
float far_part(float d, float core) {
    return core > 0.0 ? smoothstep(core * (2.0 / 3.0), core * (4.0 / 3.0), d) : 1.0;
}

// The lobe D(h) (R.l) / W at unit l, times its far part.
float lobe_at(vec3 R, vec3 l, float alpha, float core) {
    float rl = dot(R, l);
    if (rl <= 0.0) {
        return 0.0;
    }
    float far = far_part(sqrt(2.0 * (1.0 - rl)), core);
    return far > 0.0 ? ggx_d(sqrt((1.0 + rl) * 0.5), alpha) * rl / lobe_normaliser(alpha) * far
                     : 0.0;
}

// One light of energy E omega in direction d.xyz, spread with per-axis variance d.w (its
// bilinear footprint): the lobe averaged over that footprint, times its far part. Within
// TENT_REACH footprint widths of R (lobe width included), 3 x 3 points matching the
// footprint's moments to the fifth; beyond, the lobe at the centre
// corrected to second order (p + var / 2 laplacian p of the small-angle lobe).
vec3 light_term(vec3 R, vec4 d, vec3 energy, float alpha, float core, float h) {
    float rl = dot(R, d.xyz);
    if (rl <= 0.0) {
        return vec3(0.0);
    }
    float d2 = 2.0 * (1.0 - rl);  // the angle from R, squared (small angles)
    float b2 = 4.0 * alpha * alpha;  // the lobe's width in l, squared
    float u = b2 + d2;
    if (h > 0.0 && u < TENT_REACH * TENT_REACH * 6.0 * d.w) {
        // the footprint is the bilinear tent on the texel's cube face, of half-width h in
        // face coordinates on each axis: nodes 0 and +-0.632 h with weights 0.583 and 0.208
        // match its moments to the fifth; each node's solid angle goes as 1 / |q|^3
        vec3 ad = abs(d.xyz);
        int m = ad.x >= ad.y && ad.x >= ad.z ? 0 : (ad.y >= ad.z ? 1 : 2);
        vec3 P = d.xyz / ad[m];
        vec3 e1 = vec3(0.0);
        vec3 e2 = vec3(0.0);
        e1[(m + 1) % 3] = 0.63245553 * h;
        e2[(m + 2) % 3] = 0.63245553 * h;
        float n0 = length(P);
        const float w[3] = float[3](0.20833333, 0.58333333, 0.20833333);
        float p = 0.0;
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                vec3 q = P + float(i - 1) * e1 + float(j - 1) * e2;
                float nq = length(q);
                float jac = n0 / nq;
                p += w[i] * w[j] * jac * jac * jac * lobe_at(R, q / nq, alpha, core);
            }
        }
        return energy * p;
    }
    float far = far_part(sqrt(d2), core);
    if (far <= 0.0) {
        return vec3(0.0);
    }
    float spread = max(0.0, 1.0 - 4.0 * d.w * (b2 - 2.0 * d2) / (u * u));
    float ch = sqrt((1.0 + rl) * 0.5);
    return energy * (ggx_d(ch, alpha) * rl / lobe_normaliser(alpha) * spread * far);
}

vec3 texel_terms(vec3 R, uint first, uint n, float alpha, float core, float h) {
    vec3 sum = vec3(0.0);
    for (uint k = first; k < first + n; ++k) {
        vec4 e = lights.light[2u * k + 1u];
        sum += light_term(R, lights.light[2u * k], e.rgb * e.a, alpha, core, h);
    }
    return sum;
}

// The far part of the lobe over the lights: sum E omega p(l) s(d). A cluster counts as one
// light when it lies wholly in the far part and the lobe's width and distance together
// exceed CLUSTER_RATIO times its radius. `near` is set when a cluster reaches into the
// near part (or there are no clusters), so the near quadrature has something to find.
vec3 bright_far(vec3 R, float alpha, float core, float h, out bool near) {
    if (lights.clusters == 0u) {
        near = true;
        return texel_terms(R, 0u, lights.count, alpha, core, h);
    }
    near = false;
    float b2 = 4.0 * alpha * alpha;
    vec3 sum = vec3(0.0);
    for (uint c = 0u; c < lights.clusters; ++c) {
        uint base = 2u * lights.count + 3u * c;
        vec4 d = lights.light[base];
        vec4 e = lights.light[base + 1u];
        float dist = acos(clamp(dot(R, d.xyz), -1.0, 1.0));
        float reach = CLUSTER_RATIO * e.w;
        if (dist - e.w > core * (4.0 / 3.0) && b2 + dist * dist > reach * reach) {
            sum += light_term(R, d, e.rgb, alpha, 0.0, 0.0);
        } else {
            near = near || dist - e.w < core * (4.0 / 3.0);
            vec4 range = lights.light[base + 2u];
            sum += texel_terms(R, uint(range.x), uint(range.y), alpha, core, h);
        }
    }
    return sum;
}

// The bright sources' bilinear field at l: the environment's level 0 less the smooth
// remainder's (the prefiltered map's level 0).
vec3 bright_field(vec3 l) {
    return max(textureLod(env, l, 0.0).rgb - textureLod(prefiltered, l, 0.0).rgb, vec3(0.0));
}

// The mean of the bright field over RING_POINTS points of a ring of radius rho around R.
vec3 ring_mean(vec3 R, vec3 tx, vec3 ty, float rho, float phase) {
    vec3 sum = vec3(0.0);
    for (int k = 0; k < RING_POINTS; ++k) {
        float phi = phase + float(k) * (2.0 * PI / float(RING_POINTS));
        sum += bright_field(R + rho * (cos(phi) * tx + sin(phi) * ty));
    }
    return sum * (1.0 / float(RING_POINTS));
}

// A ring of the near quadrature: the band of squared radii u0..u1 of the small-angle lobe,
// sampled at the root of its mean squared radius (so a field quadratic around R comes out
// exact) and weighted by its mass F(u1) - F(u0), F(u) = u / (b^2 + u).
vec3 lobe_band(vec3 R, vec3 tx, vec3 ty, float b2, float u0, float u1, float phase) {
    float share = u1 / (b2 + u1) - u0 / (b2 + u0);
    if (share <= 0.0) {
        return vec3(0.0);
    }
    // integral of u dF = b^2 [ln(b^2 + u) + b^2 / (b^2 + u)]
    float m2 = b2 * (log((b2 + u1) / (b2 + u0)) + b2 / (b2 + u1) - b2 / (b2 + u0));
    return ring_mean(R, tx, ty, sqrt(max(m2 / share, 0.0)), phase) * share;
}

// The near part of the lobe, integrated over the bright field by rings of points around R.
// Inside 2/3 core, where the near part is whole: two rings of equal mass within the lobe's
// width b, then rings whose radii grow by RING_RATIO out to 2/3 core (the lobe's heavy tail
// meets a source's edge there). Across the soft edge, EDGE_RINGS rings weighted by their mass
// times 1 - s. A lobe far narrower than a texel makes this the bilinear lookup at R, which
// is the ground truth there.
vec3 bright_near(vec3 R, float alpha, float core) {
    vec3 up = abs(R.z) < 0.999 ? vec3(0.0, 0.0, 1.0) : vec3(1.0, 0.0, 0.0);
    vec3 tx = normalize(cross(up, R));
    vec3 ty = cross(R, tx);
    float b2 = 4.0 * alpha * alpha;
    float e0 = core * (2.0 / 3.0);
    float e1 = core * (4.0 / 3.0);
    float inner = clamp(sqrt(b2), e0 * pow(RING_RATIO, -float(MAX_TAIL_RINGS)), e0);
    float ui = inner * inner;
    float half_mass = 0.5 * ui / (b2 + ui);
    float um = b2 * half_mass / (1.0 - half_mass);
    vec3 sum = lobe_band(R, tx, ty, b2, 0.0, um, 0.0)
             + lobe_band(R, tx, ty, b2, um, ui, PI / 16.0);
    int rings = int(ceil(log(e0 / inner) / log(RING_RATIO) - 1e-3));
    float u0 = ui;
    for (int j = 1; j <= rings; ++j) {
        float r1 = inner * pow(e0 / inner, float(j) / float(rings));
        sum += lobe_band(R, tx, ty, b2, u0, r1 * r1, float(j + 1) * (PI / 16.0));
        u0 = r1 * r1;
    }
    for (int j = 0; j < EDGE_RINGS; ++j) {
        float r0 = mix(e0, e1, float(j) / float(EDGE_RINGS));
        float r1 = mix(e0, e1, float(j + 1) / float(EDGE_RINGS));
        float rho = 0.5 * (r0 + r1);
        float share = r1 * r1 / (b2 + r1 * r1) - r0 * r0 / (b2 + r0 * r0);
        float w = share * (1.0 - far_part(rho, core));
        sum += ring_mean(R, tx, ty, rho, float(j) * (PI / 8.0) + PI / 24.0) * w;
    }
    return sum;
}

// The bright sources' part of the lobe integral at R for a lobe of alpha. While the lobe is
// at most a texel wide (about 2 alpha), point lights would alias, so the integral is split
// by a partition of unity in the angle d from R: the far part (d beyond about CORE_TEXELS
// texels) by the light list, the near part by quadrature of the bilinear field. From a
// lobe 1.2 texels wide up, the light list alone (each light's footprint corrected to second
// order) is exact; between 0.8 and 1.2 texels the two are blended.
vec3 bright_sources_at(vec3 R, float alpha, float face_size) {
    R = normalize(R);
    // a mirror (roughness 0) as a lobe far narrower than any texel: at alpha 0 exactly the
    // near quadrature's band masses are 0 / 0, and every sun's reflection came out NaN
    alpha = max(alpha, 1e-4);
    float texel = 1.5707963 / face_size;  // a texel's angle at the face centre
    float h = 2.0 / face_size;            // a texel's width in face coordinates
    float t = smoothstep(0.8, 1.2, 2.0 * alpha / texel);
    bool near;
    vec3 split = vec3(0.0);
    if (t < 1.0) {
        float core = CORE_TEXELS * texel;
        split = bright_far(R, alpha, core, h, near);
        if (near) {
            split += bright_near(R, alpha, core);
        }
    }
    vec3 whole = t > 0.0 ? bright_far(R, alpha, 0.0, h, near) : vec3(0.0);
    return mix(split, whole, t);
}

#endif
