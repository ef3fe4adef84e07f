#version 450
#extension GL_GOOGLE_include_directive : require
// The lecture's reflection fragment shader: reflect the eye-space view vector about the
// normal, turn the result into a world-space lookup vector with the inverse view matrix,
// and read the environment. No (-1, -1, 1) flip: vkenv's cube map is addressed by the
// world direction itself (CONVENTIONS.md).
// Interface: frame.glsl (set 0), push constant Object as in reflect.vert.
// Specialization constant 0: MATERIAL, the lecture's models:
//   0 mirror  Kr * texture(env, r)
//   1 lod     Kr * textureLod(env, r, lod)
//   2 blend   Kr * (texture(env, r) * (1 - roughness) + textureLod(env, r, lod) * roughness)

#include "frame.glsl"

layout(constant_id = 0) const int MATERIAL = 0;

layout(push_constant, std430) uniform Object {
    mat4 model;
    vec4 kr_roughness;
    vec4 params;
} obj;

layout(location = 0) in vec3 eye_position;
layout(location = 1) in vec3 eye_normal;

layout(location = 0) out vec4 out_colour;

void main() {
    vec3 v = normalize(eye_position);
    vec3 n = normalize(eye_normal);
    // Back faces of open meshes are seen from inside: reflect about the side facing us.
    n = gl_FrontFacing ? n : -n;
    vec3 r = reflect(v, n);
    vec3 str = (frame.inv_view * vec4(r, 0.0)).xyz;

    vec3 c;
    if (MATERIAL == 0) {
        c = texture(env, str).rgb;
    } else if (MATERIAL == 1) {
        c = textureLod(env, str, obj.params.x).rgb;
    } else {
        float roughness = obj.kr_roughness.a;
        c = texture(env, str).rgb * (1.0 - roughness)
          + textureLod(env, str, obj.params.x).rgb * roughness;
    }
    out_colour = vec4(tonemap(obj.kr_roughness.rgb * c), 1.0);
}
