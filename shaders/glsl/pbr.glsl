// The glTF metallic-roughness material (the pbr model, vkenv/pbr.py is its CPU reference
// and says where each term comes from): the GGX lobe read from the prefiltered map (and the
// bright sources split off it) scaled by the split-sum table, Fdez-Aguera's
// multiple-scattering compensation, a Lambertian diffuse lit by the irradiance cube; the
// metal's and the dielectric's results mixed by metalness as glTF 2.0's BRDF mixes them.
#ifndef VKENV_PBR_GLSL
#define VKENV_PBR_GLSL

#include "math.glsl"
#include "material.glsl"
#include "material_records.glsl"


// single scattering F_ss E_ss (rgb) and multiple scattering F_ms E_ms of normal
// reflectance f0 from the table's A, B
void ggx_energy(vec3 f0, vec2 ab, out vec3 single, out vec3 multiple) {
    float ess = ab.x + ab.y;
    single = f0 * ab.x + ab.y;
    float ems = 1.0 - ess;
    vec3 f_avg = f0 + (1.0 - f0) / 21.0;
    multiple = material_vec4(2).a * ems * single * f_avg / (1.0 - ems * f_avg);
}

// The table's A, B at n.v and roughness: texel centres on the samples (the edges hold n.v
// 0 and 1, roughness 0 and 1), sqrt(n.v) across (vkenv/pbr.py table_coordinates).
vec2 split_sum_at(float nv, float rough) {
    float size = float(textureSize(split_sum, 0).x);
    vec2 x = vec2(sqrt(clamp(nv, 0.0, 1.0)), rough);
    return textureLod(split_sum, (x * (size - 1.0) + 0.5) / size, 0.0).rg;
}

// What a layer over the glTF material (shaders/glsl/models.glsl) is given: the eye-space
// point, the view vector, the interpolated normal facing the eye (before the normal map),
// the triangle's own normal (zero for none), the tangent and the texture coordinate.
struct PbrHit {
    vec3 p;
    vec3 v;
    vec3 n;
    vec3 ng;
    vec4 tangent;
    vec2 uv;
};

#include "models.glsl"

// Light reflected to the eye from eye-space point p with interpolated normal normal
// (front: the triangle faces the eye; ng its own normal, zero for none), tangent
// (xyz, w the bitangent's sign) and texture coordinate uv.
vec3 pbr_light(vec3 p, vec3 normal, bool front, vec3 ng, vec4 tangent, vec2 uv) {
    vec3 v = view_vector(p);
    vec3 n = facing_normal(v, normal, front);
    PbrHit hit = PbrHit(p, v, n, ng, tangent, uv);
    vec4 surface = material_vec4(3);
    n = pbr_normal(v, n, tangent, uv);
    vec3 base = material_vec4(2).rgb * texture(base_colour_map, uv).rgb;
    vec4 mr = texture(metallic_roughness_map, uv);
    float rough = clamp(material_vec4(0).a * mr.g, 0.0, 1.0);
    float metal = clamp(surface.x * mr.b, 0.0, 1.0);
    float ao = 1.0 + surface.z * (texture(occlusion_map, uv).r - 1.0);
    float nv = clamp(-dot(n, v), 1e-4, 1.0);
    // the GGX lobe's dominant direction: bent from the mirror direction towards the normal
    // as the lobe widens (Lagarde and de Rousiers 2014, their fit for alpha = rough^2)
    float a = rough * rough;
    float bend = (1.0 - a) * (sqrt(1.0 - a) + a);
    vec3 r = normalize(mix(n, reflect_above(v, n, ng), bend));
    vec3 str = env_direction(p, r);
    vec3 radiance = prefiltered_light(str, rough);  // reflect.frag's
    vec3 e = textureLod(irradiance, env_lookup(mat3(camera.inv_view) * n), 0.0).rgb;
    vec2 ab = split_sum_at(nv, rough);
    vec3 single, multiple;
    ggx_energy(base, ab, single, multiple);
    vec3 metal_light = single * radiance + multiple * e;
    ggx_energy(vec3(DIELECTRIC_F0), ab, single, multiple);
    vec3 dielectric = single * radiance + (multiple + base * (1.0 - single - multiple)) * e;
    return pbr_layers(ao * mix(dielectric, metal_light, metal), hit);
}

#endif
