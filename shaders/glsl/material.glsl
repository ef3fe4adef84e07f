// Set 2 of the pbr model's pipelines (reflect.pbr.*; vkenv/passes/surfaces.py
// SURFACE_BINDINGS mirrors it): the object's glTF textures (a 1x1 white texture where it
// has none) and what every pbr object shares.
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

#endif
