#version 450
#extension GL_GOOGLE_include_directive : require
// The lecture's reflection vertex shader, ported to Vulkan GLSL.
// Interface: frame.glsl (set 0), object.glsl (push constant Object: model, material).
// Inputs: location 0 position, location 1 normal (object space, 24-byte stride).
// Outputs: eye-space position and normal, as the lecture's frag_Position / frag_Normal.

#include "frame.glsl"
#include "object.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;

layout(location = 0) out vec3 eye_position;
layout(location = 1) out vec3 eye_normal;

#ifdef PBR
// reflect.pbr.vert: a second vertex buffer (binding 1, 24 bytes a vertex) with the
// texture coordinate and the tangent (w: the bitangent's sign), passed on in eye space.
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_tangent;
layout(location = 2) out vec2 surface_uv;
layout(location = 3) out vec4 eye_tangent;
#endif

#ifdef ANALYTIC
// reflect.analytic.vert: the hull around the unit sphere (analytic.glsl); each fragment
// gets the ray from the eye through the hull in the object's frame, and the normal matrix.
layout(location = 2) out vec3 obj_point;
layout(location = 3) flat out vec3 obj_eye;
layout(location = 4) flat out vec3 normal_x;
layout(location = 5) flat out vec3 normal_y;
layout(location = 6) flat out vec3 normal_z;
#endif

void main() {
    mat4 model_view = camera.view * obj.model;
    vec4 p = model_view * vec4(in_position, 1.0);
    eye_position = p.xyz;
    // The lecture transforms normals by the model-view matrix itself; its inverse transpose
    // is the same for rotations and uniform scale and stays correct for non-uniform scale.
#ifdef ANALYTIC
    mat3 normal_matrix = transpose(inverse(mat3(model_view)));
    eye_normal = vec3(0.0);  // the fragment stage takes its normal from the hit
    obj_point = in_position;
    obj_eye = (inverse(model_view) * vec4(0.0, 0.0, 0.0, 1.0)).xyz;
    normal_x = normal_matrix[0];
    normal_y = normal_matrix[1];
    normal_z = normal_matrix[2];
#else
    eye_normal = transpose(inverse(mat3(model_view))) * in_normal;
#endif
#ifdef PBR
    surface_uv = in_uv;
    // a tangent lies in the surface: it turns with the model-view matrix itself
    // (a mirroring placement turns the bitangent's side)
    float handed = determinant(mat3(model_view)) < 0.0 ? -1.0 : 1.0;
    eye_tangent = vec4(mat3(model_view) * in_tangent.xyz, in_tangent.w * handed);
#endif
    gl_Position = camera.proj * p;
    ROUTE_TO_LAYER();
}
