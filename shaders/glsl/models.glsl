// Made by tools/compile_shaders.py from the material models (vkenv/models): set 2's
// texture slots beyond the glTF core's, the models' own GLSL, and the layers models of
// the pbr family put over the glTF material. Do not edit: edit the model's module
// (vkenv/models/) and its GLSL (shaders/glsl/models/).
#ifndef VKENV_MODELS_GLSL
#define VKENV_MODELS_GLSL

// The material models, by their MATERIAL id (vkenv/models):
//   0 mirror       Kr * texture(env, r)
//   1 lod          Kr * textureLod(env, r, lod)
//   2 blend        Kr * (texture * (1 - roughness) + textureLod(.., lod) * roughness)
//   3 mc           Kr * GGX lobe by per-pixel importance sampling
//   4 prefiltered  Kr * textureLod(GGX-prefiltered map, r, level of roughness) (+ bright sources per pixel with environment.prefilter = sun)
//   5 direction    the world-space reflected direction (diagnostic)
//   6 normal       the world-space normal (AOV)
//   7 depth        the view-space depth and object number (AOV)
//   8 pbr          glTF metallic-roughness: base colour, metallic, roughness (and the glTF file's textures, normal and occlusion maps); GGX specular from the prefiltered map with multiple scattering, diffuse from the irradiance (docs/pbr.md)
//   9 clearcoat    glTF metallic-roughness with KHR_materials_clearcoat: a clear GGX coat of its own strength, roughness and normal over the pbr material (split-sum, docs/pbr.md)

#ifdef PBR
layout(set = 2, binding = 6) uniform sampler2D clearcoat_map;
layout(set = 2, binding = 7) uniform sampler2D clearcoat_roughness_map;
layout(set = 2, binding = 8) uniform sampler2D clearcoat_normal_map;
#include "models/clearcoat.glsl"

// the light a model of the pbr family reflects, from the glTF material's
vec3 pbr_layers(vec3 light, PbrHit hit) {
    if (MATERIAL == 9) {  // clearcoat
        light = clearcoat_layer(light, hit);
    }
    return light;
}

#else
#include "models/mirror.glsl"
#include "models/lod.glsl"
#include "models/blend.glsl"
#include "models/mc.glsl"
#include "models/prefiltered.glsl"
#include "models/diagnostics.glsl"

// what the object's model draws, by its MATERIAL id
vec4 maps_shade(MapsHit hit) {
    if (MATERIAL == 0) {  // mirror
        return mirror_shade(hit);
    }
    if (MATERIAL == 1) {  // lod
        return lod_shade(hit);
    }
    if (MATERIAL == 2) {  // blend
        return blend_shade(hit);
    }
    if (MATERIAL == 3) {  // mc
        return mc_shade(hit);
    }
    if (MATERIAL == 4) {  // prefiltered
        return prefiltered_shade(hit);
    }
    if (MATERIAL == 5) {  // direction
        return direction_shade(hit);
    }
    if (MATERIAL == 6) {  // normal
        return normal_shade(hit);
    }
    if (MATERIAL == 7) {  // depth
        return depth_shade(hit);
    }
    return lit(vec3(1.0, 0.0, 1.0));  // no model has this id
}

#endif

#endif
