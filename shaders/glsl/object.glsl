// The Object push-constant block of reflect.vert and reflect.frag, one per draw
// (vkenv/uniforms.py object_push packs it; OBJECT_PUSH_BYTES is its size).
#ifndef VKENV_OBJECT_GLSL
#define VKENV_OBJECT_GLSL

layout(push_constant, std430) uniform Object {
    mat4 model;
    vec4 kr_roughness;  // rgb: Kr, a: roughness
    vec4 params;        // x: blurred mip level, y: the object's number
    vec4 base_colour;   // the pbr model: rgb linear base colour, a 1 to add multiple
                        // scattering (0: the single-scattering lobe)
    vec4 surface;       // the pbr model: x metallic, y normal scale, z occlusion strength,
                        // w 1 where a normal map is bound
} obj;

#endif
