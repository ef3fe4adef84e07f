// Converts an equirectangular image into the six faces of level 0 of a cube map; included
// by equirect_to_cube.comp (CUBE_FORMAT rgba16f) and equirect_to_cube_f32.comp (rgba32f,
// for HDR data past the half-float range).
// Interface (mirrored by vkenv/gpu/cube.py EQUIRECT_BINDINGS):
//   set 0, binding 0: sampler2D equirect (u repeats, v clamps, bilinear)
//   set 0, binding 1: image2DArray cube, CUBE_FORMAT, the six faces as layers
//   push constant: int size, the face size
// Face directions and (u, v) follow docs/conventions.md; vkenv/cubemap.py is the CPU
// reference.

#include "cube_faces.glsl"
#include "math.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0) uniform sampler2D equirect;
layout(set = 0, binding = 1, CUBE_FORMAT) uniform writeonly image2DArray cube;

layout(push_constant) uniform Push {
    int size;
} push;

void main() {
    ivec3 id = ivec3(gl_GlobalInvocationID);
    if (id.x >= push.size || id.y >= push.size) {
        return;
    }
    vec2 st = (vec2(id.xy) + 0.5) / float(push.size);
    vec3 d = normalize(face_direction(id.z, st));
    vec2 uv = vec2(0.5 + atan(d.x, -d.z) / (2.0 * PI), acos(clamp(d.y, -1.0, 1.0)) / PI);
    imageStore(cube, id, vec4(textureLod(equirect, uv, 0.0).rgb, 1.0));
}
