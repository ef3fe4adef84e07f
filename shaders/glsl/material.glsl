// Set 2 of the pbr model's pipelines (reflect.pbr.*; vkenv/passes/surfaces.py
// SURFACE_BINDINGS mirrors it): the object's glTF textures (a 1x1 white texture where it
// has none) and what every pbr object shares; the shading normal its normal map gives.
//   binding 0: sampler2D base colour (sRGB-encoded: decoded by its format), rgb
//   binding 1: sampler2D metallic-roughness (linear): b metallic, g roughness
//   binding 2: sampler2D normal map (linear, tangent space), read where the record's vec4 3 w is 1
//   binding 3: sampler2D occlusion (linear): r
//   binding 4: sampler2D the split-sum table (vkenv/pbr.py split_sum_table): at
//              (n.v, roughness), rg = A, B
//   binding 5: samplerCube the environment's irradiance over pi (vkenv/pbr.py
//              irradiance_cube), in the environment data's directions (env_lookup)
#ifndef VKENV_MATERIAL_GLSL
#define VKENV_MATERIAL_GLSL

layout(set = 2, binding = 0) uniform sampler2D base_colour_map;
layout(set = 2, binding = 1) uniform sampler2D metallic_roughness_map;
layout(set = 2, binding = 2) uniform sampler2D normal_map;
layout(set = 2, binding = 3) uniform sampler2D occlusion_map;
layout(set = 2, binding = 4) uniform sampler2D split_sum;
layout(set = 2, binding = 5) uniform samplerCube irradiance;

#include "material_records.glsl"
#include "reflection.glsl"

// n perturbed by the tangent-space normal m (a normal map's texel, 2 t - 1, its xy
// scaled) in the frame of tangent (w: the bitangent's sign), facing the eye along v; n
// where the tangent is degenerate
vec3 mapped_normal(vec3 v, vec3 n, vec4 tangent, vec3 m) {
    vec3 bent;
    return in_tangent_frame(n, tangent, m, bent) ? facing_normal(v, bent, true) : n;
}

// The pbr model's shading normal (eye space): n (unit, facing the eye along v) bent by the
// object's normal map at uv, where its record (vec4 3: y the scale, w 1 where a map is
// bound) has one. The picture's shading and the surfaces' normal (gbuffer.frag) both.
vec3 pbr_normal(vec3 v, vec3 n, vec4 tangent, vec2 uv) {
    vec4 surface = material_vec4(3);
    if (surface.w > 0.5) {
        vec3 m = texture(normal_map, uv).xyz * 2.0 - 1.0;
        m.xy *= surface.y;
        n = mapped_normal(v, n, tangent, m);
    }
    return n;
}

#endif
