// Made by tools/compile_shaders.py from the material models (vkenv/models): set 2's
// texture slots beyond the glTF core's, the models' own GLSL, and the layers models of
// the pbr family put over the glTF material. Do not edit: edit the model's module
// (vkenv/models/) and its GLSL (shaders/glsl/models/).
#ifndef VKENV_MODELS_GLSL
#define VKENV_MODELS_GLSL


// the light a model of the pbr family reflects, from the glTF material's
vec3 pbr_layers(vec3 light, PbrHit hit) {
    return light;
}

#endif
