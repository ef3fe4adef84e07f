// The Object push-constant block of reflect.vert and reflect.frag, one per draw
// (vkenv/uniforms.py object_push packs it; OBJECT_PUSH_BYTES is its size).
#ifndef VKENV_OBJECT_GLSL
#define VKENV_OBJECT_GLSL

layout(push_constant, std430) uniform Object {
    mat4 model;
    vec4 kr_roughness;  // rgb: Kr, a: roughness
    vec4 params;        // x: blurred mip level
} obj;

#endif
