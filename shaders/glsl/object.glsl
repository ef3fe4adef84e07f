// The Object push-constant block of reflect.vert and reflect.frag, one per draw
// (vkenv/uniforms.py object_push packs it; OBJECT_PUSH_BYTES is its size): where the
// object is and which it is. What its material holds is its record (material_records.glsl).
#ifndef VKENV_OBJECT_GLSL
#define VKENV_OBJECT_GLSL

layout(push_constant, std430) uniform Object {
    mat4 model;
    vec4 params;        // x: the object's number, y: its material record's first vec4
} obj;

#endif
