// Made by tools/compile_shaders.py from the material models (vkenv/models): set 2's
// texture slots beyond the glTF core's, the models' own GLSL, and the layers models of
// the pbr family put over the glTF material. Do not edit: edit the model's module
// (vkenv/models/) and its GLSL (shaders/glsl/models/).
#ifndef VKENV_MODELS_GLSL
#define VKENV_MODELS_GLSL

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

#endif
